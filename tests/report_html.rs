//! `report.html` of `torse fit`: written next to report.json, self-contained, its
//! header numbers are report.json's, and headless Chromium renders every picture
//! with content (`scripts/render_check.py`, `scripts/browser.sh`). The screenshots
//! are kept in `target/report-screenshots/`.
mod common;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn fixture(rel: &str) -> String {
    common::manifest().join("fixtures").join(rel).to_string_lossy().into_owned()
}

fn read_json(p: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(p).unwrap_or_else(|e| panic!("{p:?}: {e}"))).unwrap_or_else(|e| panic!("{p:?}: {e}"))
}

/// Every value of `attr` on elements whose opening tag contains `marker`.
fn attr_values(html: &str, marker: &str, attr: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(i) = html[from..].find(marker) {
        let at = from + i;
        let tag_start = html[..at].rfind('<').unwrap_or(0);
        let tag_end = at + html[at..].find('>').unwrap_or(0);
        let tag = &html[tag_start..tag_end];
        let key = format!(" {attr}=\"");
        if let Some(j) = tag.find(&key) {
            let v = &tag[j + key.len()..];
            out.push(v[..v.find('"').unwrap_or(v.len())].to_string());
        }
        from = at + marker.len();
    }
    out
}

/// Renders the report in headless Chromium; returns the checker's JSON and the
/// screenshot's copy under target/report-screenshots/.
fn render(html: &Path, name: &str) -> (Value, PathBuf) {
    let png = html.with_extension("png");
    let out = Command::new(common::python())
        .arg(common::manifest().join("scripts/render_check.py"))
        .arg(html)
        .arg(&png)
        .output()
        .expect("cannot run render_check.py");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "render_check.py failed on {html:?}:\n{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("render_check.py printed no JSON ({e}):\n{stdout}"));
    let dir = common::manifest().join("target/report-screenshots");
    std::fs::create_dir_all(&dir).expect("target/report-screenshots");
    let keep = dir.join(format!("{name}.png"));
    std::fs::copy(&png, &keep).expect("copy screenshot");
    println!("screenshot of {name}: {}", keep.display());
    (v, keep)
}

/// The report's number for a header key (`development.x` reads a nested field).
fn json_at<'a>(r: &'a Value, key: &str) -> &'a Value {
    key.split('.').fold(r, |v, k| &v[k])
}

/// Runs `torse fit` on a fixture and checks report.html against report.json and
/// the browser. Returns (report.json, checker output).
fn check(rel: &str, extra: &[&str], expect_ok: bool) -> (Value, Value) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let inp = fixture(rel);
    let mut args = vec!["fit", inp.as_str(), "-o", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let (code, _, stderr) = common::torse(&args);
    assert_eq!(code == 0, expect_ok, "{rel}: exit {code}: {stderr}");
    let html_path = out.join("report.html");
    assert!(html_path.exists(), "{rel}: no report.html");
    let r = read_json(&out.join("report.json"));
    if expect_ok {
        let files: Vec<&str> = r["files"].as_array().unwrap().iter().filter_map(|f| f.as_str()).collect();
        assert!(files.iter().any(|f| f.ends_with("report.html")), "{rel}: report.json does not list report.html: {files:?}");
    }
    let html = std::fs::read_to_string(&html_path).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"), "{rel}: not a whole HTML document");
    assert!(html.len() < 8 << 20, "{rel}: report.html is {} bytes", html.len());

    let name = Path::new(rel).file_stem().unwrap().to_string_lossy().into_owned();
    let (v, shot) = render(&html_path, &name);
    assert!(shot.exists());
    // self-contained, well formed, no script
    assert_eq!(v["external"].as_array().unwrap().len(), 0, "{rel}: external references {}", v["external"]);
    assert_eq!(v["scripts"], 0, "{rel}: the report has scripts");
    assert!(
        v["unclosed"].as_array().unwrap().is_empty() && v["mismatched"].as_array().unwrap().is_empty(),
        "{rel}: tags {} {}",
        v["unclosed"],
        v["mismatched"]
    );

    // the header holds report.json's numbers (full precision in data-value)
    let header = &v["header"];
    for key in ["status", "units"] {
        assert_eq!(header[key], r[key], "{rel}: header {key}");
    }
    let mut numeric = vec!["bbox_diagonal", "tolerance", "max_deviation", "rms_deviation", "area_3d", "area_flat"];
    if expect_ok {
        numeric.extend(["development.max_length_error_rel", "development.area_error_rel"]);
    }
    for key in numeric {
        let shown: f64 = header[key].as_str().unwrap_or_else(|| panic!("{rel}: header lacks {key}")).parse().unwrap();
        let want = json_at(&r, key).as_f64().unwrap_or_else(|| panic!("{rel}: report.json lacks {key}"));
        assert_eq!(shown, want, "{rel}: header {key} {shown} vs report.json {want}");
    }
    // on a refusal report.json lists only the segments that were fitted; the report draws all
    let shown_segments: usize = header["segments"].as_str().unwrap().parse().unwrap();
    let json_segments = r["segments"].as_array().unwrap().len();
    if expect_ok {
        assert_eq!(shown_segments, json_segments, "{rel}: segments");
    } else {
        assert!(shown_segments >= json_segments && shown_segments > 0, "{rel}: {shown_segments} segments drawn, {json_segments} reported");
    }

    // the colour map's scale is the largest per-point deviation drawn: on success
    // it is the reported maximum (the same point-to-surface distances)
    let dev_max: f64 = attr_values(&html, "id=\"deviation-scale\"", "data-max")[0].parse().unwrap();
    let tol = r["tolerance"].as_f64().unwrap();
    if expect_ok {
        let want = r["max_deviation"].as_f64().unwrap();
        assert!((dev_max - want).abs() <= 1e-12 * want.max(tol), "{rel}: colour map max {dev_max} vs max_deviation {want}");
    }

    // which pictures there must be
    let ids: Vec<String> = v["svgs"].as_array().unwrap().iter().map(|s| s["id"].as_str().unwrap_or("").to_string()).collect();
    assert_eq!(v["svg_count_layout"].as_u64().unwrap() as usize, ids.len(), "{rel}: the browser saw another number of pictures");
    let mut want_ids: Vec<String> = ["surface-0", "surface-1", "deviation-0", "deviation-1"].iter().map(|s| s.to_string()).collect();
    if expect_ok {
        want_ids.push("pattern".into());
        for (i, s) in r["segments"].as_array().unwrap().iter().enumerate() {
            if s["kind"] == "developable" && s["degree"].as_u64().unwrap() >= 2 {
                want_ids.push(format!("regression-{i}"));
                want_ids.push(format!("wedges-{i}"));
            }
        }
    }
    for id in &want_ids {
        assert!(ids.contains(id), "{rel}: no picture {id} in {ids:?}");
    }
    // every picture has drawable content, a non-empty bounding box in the browser,
    // and shows several colours in the screenshot
    for s in v["svgs"].as_array().unwrap() {
        let id = s["id"].as_str().unwrap_or("?");
        assert!(s["drawable"].as_u64().unwrap() > 0, "{rel}: {id} has nothing to draw");
        let bb = s["bbox"].as_array().unwrap();
        assert!(bb.iter().all(|x| x.as_f64().unwrap() > 1.0), "{rel}: {id} content box {bb:?}");
        assert!(s["colours"].as_u64().unwrap() >= 6, "{rel}: {id} shows {} colours", s["colours"]);
        assert!(s["coverage"].as_f64().unwrap() >= 0.01, "{rel}: {id} is blank ({})", s["coverage"]);
    }
    // the flat pattern's overall dimensions enclose its area
    if expect_ok {
        let dims: Vec<f64> = attr_values(&html, "class=\"dim\"", "data-value").iter().map(|s| s.parse().unwrap()).collect();
        assert_eq!(dims.len(), 2, "{rel}: dimensions {dims:?}");
        let flat = r["area_flat"].as_f64().unwrap();
        assert!(dims[0] > 0.0 && dims[1] > 0.0 && dims[0] * dims[1] >= flat * (1.0 - 1e-9), "{rel}: {dims:?} vs area {flat}");
    }
    (r, v)
}

#[test]
fn cone_report_renders_with_its_numbers() {
    let (r, v) = check("made/cone.obj", &[], true);
    assert!(r["segments"].as_array().unwrap().iter().any(|s| s["kind"] == "developable"));
    assert!(v["svgs"].as_array().unwrap().len() >= 7);
}

#[test]
fn bracket_report_shows_planar_faces_and_the_bend() {
    let (r, _) = check("made/bracket.obj", &[], true);
    let kinds: Vec<&str> = r["segments"].as_array().unwrap().iter().filter_map(|s| s["kind"].as_str()).collect();
    assert!(kinds.contains(&"planar") && kinds.contains(&"developable"), "{kinds:?}");
}

#[test]
fn wavy_cylinder_report_has_both_segments() {
    check("made/wavy_cylinder.obj", &[], true);
}

#[test]
fn helix_tangent_report_draws_its_curve_of_regression() {
    // the tangent surface's curve of regression runs beside the data: the top view
    // draws it (a path with points inside the picture)
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let (code, _, stderr) = common::torse(&["fit", &fixture("made/helix_tangent.obj"), "-o", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("class=\"regression\"") && html.contains("curve of regression (blue)"), "no curve of regression drawn");
    check("made/helix_tangent.obj", &[], true);
}

#[test]
fn refused_input_gets_a_report_marking_where_it_fails() {
    let (r, _) = check("made/hypar.obj", &[], false);
    assert_eq!(r["status"], "not developable");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let (code, _, _) = common::torse(&["fit", &fixture("made/hypar.obj"), "-o", out.to_str().unwrap()]);
    assert_ne!(code, 0);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("not fitted") && html.contains("-hatch)"), "the failing segments are not marked");
    assert!(html.contains("not developable within"), "the reason is missing");
    assert!(!out.join("surface.step").exists());
}

#[test]
fn metre_sheet_metal_report_carries_its_unit() {
    let (r, _) = check("step/sheet-metal-bracket.step", &[], true);
    assert_eq!(r["units"], "m");
}
