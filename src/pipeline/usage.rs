//! Checks of a command's arguments made before any work: a mistake in the call is
//! answered at once (exit code 2), not after the input has been read and fitted.
use crate::error::{Error, Result};
use std::path::Path;

/// The input is a file of a format torse reads (see
/// [`super::import::sniff_format`]).
///
/// # Errors
/// [`Error::Input`] naming the file and the problem.
pub fn check_input(input: &Path) -> Result<()> {
    super::import::sniff_format(input).map(|_| ())
}

/// A tolerance, when given, is a positive finite length.
///
/// # Errors
/// [`Error::Input`] naming the input and the value.
pub fn check_tolerance(input: &Path, tolerance: Option<f64>) -> Result<()> {
    match tolerance {
        Some(t) if !(t.is_finite() && t > 0.0) => {
            Err(Error::Input { path: input.to_path_buf(), reason: format!("--tolerance {t}: the tolerance must be a positive length in model units") })
        }
        _ => Ok(()),
    }
}

/// A K-factor lies in [0, 1] (the neutral fibre's depth as a fraction of the
/// thickness, from the inner skin).
///
/// # Errors
/// [`Error::Input`] naming the input and the value.
pub fn check_k_factor(input: &Path, k: f64) -> Result<()> {
    if (0.0..=1.0).contains(&k) {
        Ok(())
    } else {
        Err(Error::Input { path: input.to_path_buf(), reason: format!("--k-factor {k}: the K-factor must lie between 0 and 1") })
    }
}

/// The output folder exists or can be made, and takes files: made if missing, and
/// written to once (a probe file, removed at once).
///
/// # Errors
/// [`Error::Output`] naming the folder: a file of that name, or a folder that cannot
/// be made or written.
pub fn check_output_folder(outdir: &Path) -> Result<()> {
    let bad = |reason: String| Error::Output { path: outdir.to_path_buf(), reason };
    if outdir.exists() && !outdir.is_dir() {
        return Err(bad("exists and is not a folder (-o names the folder the results go to)".into()));
    }
    std::fs::create_dir_all(outdir).map_err(|e| bad(format!("cannot make the output folder: {e}")))?;
    let probe = outdir.join(format!(".torse-probe-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| bad(format!("cannot write in the output folder: {e}")))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tolerance_and_k_factor_bounds() {
        let p = Path::new("part.step");
        assert!(check_tolerance(p, None).is_ok());
        assert!(check_tolerance(p, Some(1e-3)).is_ok());
        for t in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = check_tolerance(p, Some(t)).unwrap_err();
            assert_eq!(e.exit_code(), crate::error::EXIT_BAD_INPUT);
            assert!(e.to_string().contains("part.step") && e.to_string().contains("--tolerance"), "{e}");
        }
        assert!(check_k_factor(p, 0.0).is_ok() && check_k_factor(p, 1.0).is_ok() && check_k_factor(p, 0.47).is_ok());
        assert!(check_k_factor(p, 1.5).is_err() && check_k_factor(p, -0.1).is_err() && check_k_factor(p, f64::NAN).is_err());
    }

    #[test]
    fn output_folder_must_take_files() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("afile");
        std::fs::write(&file, b"x").unwrap();
        let e = check_output_folder(&file).unwrap_err();
        assert!(e.to_string().contains("afile") && e.to_string().contains("not a folder"), "{e}");
        let made = dir.path().join("a/b");
        check_output_folder(&made).unwrap();
        assert!(made.is_dir());
        assert_eq!(std::fs::read_dir(&made).unwrap().count(), 0, "the probe file stays behind");
    }
}
