//! What a refusal says: numbers to the digits that matter (4 significant at most),
//! with their unit, the place in model coordinates, the reason in words, and, where
//! a looser tolerance would pass, which one (fitted again to check, and the check
//! repeated here).
mod common;

use std::path::{Path, PathBuf};

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures").join(rel)
}

/// Runs `torse fit INPUT -o (temp) ARGS…`: exit code and stderr without the input's path.
fn refusal(input: &Path, args: &[&str]) -> (i32, String) {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let mut all = vec!["fit", "--quiet", input.to_str().expect("path"), "-o", out.to_str().expect("path")];
    all.extend_from_slice(args);
    let (code, _, err) = common::torse(&all);
    (code, err.replace(input.to_str().expect("path"), "INPUT"))
}

#[test]
fn refusals_give_figures_with_units_and_the_reason_in_words() {
    let cases: &[(&str, &[&str], &str, &str)] = &[
        ("made/hypar.obj", &[], "units", "around ("),
        ("made/classes/domed_box.obj", &[], "units", "around ("),
        // (its worst piece is a curved one: the words say no developable fits it)
        ("models/crane-crumpled-developable/CrumpledDevelopable.obj", &[], "units", "no developable surface fits its samples"),
        ("step/occt-sphere.step", &[], "mm", "sphere r 5 mm"),
        ("step/occt-torus.step", &[], "mm", "torus R 10 mm r 2 mm"),
        ("step/occ_tapered_plate.step", &["--sheet-metal"], "mm", "the thickness is not constant"),
        ("step/occ_block.step", &["--sheet-metal"], "mm", "not a sheet"),
    ];
    for (rel, args, unit, words) in cases {
        let (code, err) = refusal(&fixture(rel), args);
        assert_eq!(code, 1, "{rel}: {err}");
        assert!(err.contains(&format!(" {unit}")), "{rel}: no unit {unit}: {err}");
        assert!(err.contains(words), "{rel}: {err}");
        let long = common::long_numbers(&err, 4);
        assert!(long.is_empty(), "{rel}: figures with more than 4 significant digits {long:?}: {err}");
        assert!(!err.contains("control planes") && !err.contains("data point"), "{rel}: internals in the message: {err}");
    }
    // the checker itself catches what it must
    assert_eq!(common::long_numbers("within 0.0003046548099427039 at #12345 segment 12", 4), ["0.0003046548099427039"]);
    assert!(common::long_numbers("worst deviation 2.747 mm at (0.6813, -3.428, 0) mm, 1.035e-6, face #2173", 4).is_empty());
}

#[test]
fn a_refusal_that_a_looser_tolerance_passes_names_it_and_it_passes() {
    let input = fixture("made/noisy_cone.obj");
    let (code, err) = refusal(&input, &["--tolerance", "0.002"]);
    assert_eq!(code, 1, "{err}");
    let at = err.find("`--tolerance ").unwrap_or_else(|| panic!("no tolerance suggested: {err}"));
    let figure: String = err[at + "`--tolerance ".len()..].chars().take_while(|c| *c != '`').collect();
    let t: f64 = figure.parse().unwrap_or_else(|_| panic!("{figure:?} in {err}"));
    assert!(t > 0.002);
    // the figure suggested passes
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let (code, _, err2) = common::torse(&["fit", "--quiet", input.to_str().expect("path"), "-o", out.to_str().expect("path"), "--tolerance", &figure]);
    assert_eq!(code, 0, "--tolerance {figure}: {err2}");
    let r = common::report_of(&out);
    assert_eq!(r["status"], "ok");
    assert!(r["max_deviation"].as_f64().expect("max_deviation") <= t);
    // a shape curved in two directions is not offered a tolerance
    let (_, err) = refusal(&fixture("step/occt-sphere.step"), &[]);
    assert!(!err.contains("--tolerance"), "{err}");
}

#[test]
fn verbose_says_the_notes_and_the_stages_quiet_says_neither() {
    let input = fixture("made/cylinder.obj");
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let (code, _, err) = common::torse(&["fit", "--verbose", input.to_str().expect("path"), "-o", out.to_str().expect("path")]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("torse: note: segmentation:"), "{err}");
    assert!(err.contains("torse: stages: read ") && err.contains(" s, "), "{err}");
    let (code, _, err) = common::torse(&["fit", "--quiet", input.to_str().expect("path"), "-o", out.to_str().expect("path")]);
    assert_eq!(code, 0);
    assert!(!err.contains("torse: note:") && !err.contains("stages"), "{err}");
    // the two contradict each other
    let (code, _, err) = common::torse(&["fit", "--quiet", "--verbose", input.to_str().expect("path"), "-o", out.to_str().expect("path")]);
    assert_eq!(code, 2, "{err}");
}
