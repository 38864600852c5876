//! Atomic output: write to a temporary file in the target folder, then rename,
//! so an error midway never leaves a partial file.
use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

/// Write `bytes` to `path` atomically (temp file in the same folder, fsync, rename).
///
/// # Errors
/// [`Error::Output`] naming the file when the folder is not writable or the disk is full.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Write to `path` atomically what `fill` writes into the temporary file (for
/// outputs produced piece by piece, so they need not be held in memory whole).
/// The file appears under its name only after `fill` succeeded and the data is on
/// disk; on any error the temporary file is removed.
///
/// # Errors
/// [`Error::Output`] naming the file when the folder is not writable, the disk is
/// full, or `fill` fails.
pub fn write_atomic_with<F>(path: &Path, fill: F) -> Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    let err = |e: std::io::Error| Error::Output { path: path.to_path_buf(), reason: e.to_string() };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        fill(&mut f)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(err)
}
