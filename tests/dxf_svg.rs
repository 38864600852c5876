//! DXF and SVG export of a hand-built flat pattern, cross-checked with ezdxf
//! (scripts/dxf_check.py in the project's Python venv) and an XML parser.
//!
//! The venv is required: when `scripts/pyenv.sh` cannot set it up, these tests fail.
mod common;
use std::path::{Path, PathBuf};
use std::process::Command;
use torse::io::dxf::{write_dxf, DxfOptions};
use torse::io::svg::{svg_string, write_svg, SvgOptions};
use torse::mesh::LengthUnit;
use torse::pattern::{FlatPattern, FlatPiece};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Rectangle 120×60 with a 64-gon hole and a bend line; an annular sector
/// (radii 10.198 / 20.396) sampled at 400 points.
fn pattern() -> FlatPattern {
    let tau = std::f64::consts::TAU;
    let hole: Vec<[f64; 2]> = (0..64)
        .rev()
        .map(|i| {
            let a = tau * i as f64 / 64.0;
            [90.0 + 15.0 * a.cos(), 30.0 + 15.0 * a.sin()]
        })
        .collect();
    let rect = FlatPiece {
        outline: vec![[0.0, 0.0], [120.0, 0.0], [120.0, 60.0], [0.0, 60.0]],
        holes: vec![hole],
        bend_lines: vec![[[40.0, 0.0], [40.0, 60.0]]],
        label: "A".to_string(),
        exact_arcs: false,
        markings: Vec::new(),
    };
    let (r0, r1, phi) = (10.198, 20.396, 2.4);
    let (cx, cy) = (150.0, 5.0);
    let m = 200;
    let arc = |r: f64, i: usize| {
        let a = phi * i as f64 / (m - 1) as f64;
        [cx + r * a.cos(), cy + r * a.sin()]
    };
    let mut outline: Vec<[f64; 2]> = (0..m).map(|i| arc(r1, i)).collect();
    outline.extend((0..m).rev().map(|i| arc(r0, i)));
    let sector = FlatPiece { outline, holes: vec![], bend_lines: vec![], label: "B & <sector> ü".to_string(), exact_arcs: false, markings: vec![] };
    FlatPattern { pieces: vec![rect, sector], unit: LengthUnit::Millimetre }
}

fn python() -> String {
    common::python().to_string_lossy().into_owned()
}

fn dxf_check(_py: &str, file: &Path) -> serde_json::Value {
    common::dxf_check(file)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

#[test]
fn dxf_reads_in_ezdxf_with_exact_areas() {
    let p = pattern();
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("pattern.dxf");
    write_dxf(&file, &p, &DxfOptions::default()).expect("write dxf");
    let py = python();
    let r = dxf_check(&py, &file);

    assert_eq!(r["ok"], true, "{r:#}");
    assert_eq!(r["audit_errors"].as_array().map(Vec::len), Some(0), "{r:#}");
    assert_eq!(r["audit_fixes"].as_array().map(Vec::len), Some(0), "{r:#}");
    let version = r["dxfversion"].as_str().expect("dxfversion");
    assert!(version.len() == 6 && version >= "AC1015", "version {version}");
    assert_eq!(r["insunits"], 4);
    assert_eq!(r["measurement"], 1);
    let layers: Vec<&str> = r["layers"].as_array().expect("layers").iter().filter_map(|l| l.as_str()).collect();
    for l in ["OUTLINE", "BEND", "LABEL"] {
        assert!(layers.contains(&l), "layer {l} missing: {layers:?}");
    }

    let pieces = r["pieces"].as_array().expect("pieces");
    assert_eq!(pieces.len(), 3, "{r:#}");
    for (pc, n) in pieces.iter().zip([4, 64, 400]) {
        assert_eq!(pc["layer"], "OUTLINE");
        assert_eq!(pc["closed"], true);
        assert_eq!(pc["has_bulges"], false);
        assert_eq!(pc["n_vertices"], n);
    }
    let area = |i: usize| pieces[i]["area"].as_f64().expect("area");
    // outline counter-clockwise (positive), hole clockwise (negative)
    assert!(area(0) > 0.0 && area(1) < 0.0 && area(2) > 0.0);
    let a0 = p.pieces[0].area();
    let a1 = p.pieces[1].area();
    assert!(rel(area(0) + area(1), a0) <= 1e-12, "{} vs {a0}", area(0) + area(1));
    assert!(rel(area(2), a1) <= 1e-12, "{} vs {a1}", area(2));
    // sanity against the exact annular sector: the 400-point polygon is close to it
    let exact_sector = 0.5 * 2.4 * (20.396f64.powi(2) - 10.198f64.powi(2));
    assert!(rel(a1, exact_sector) < 1e-4);
    let total = r["total_area"].as_f64().expect("total_area");
    assert!(rel(total, a0 + a1) <= 1e-12);
    let perim = pieces[0]["perimeter"].as_f64().expect("perimeter");
    assert!(rel(perim, 360.0) <= 1e-12);

    assert_eq!(r["bend_lines"], 1);
    let texts: Vec<&str> = r["texts"].as_array().expect("texts").iter().filter_map(|t| t["text"].as_str()).collect();
    assert_eq!(texts, vec!["A", "B & <sector> ü"]);
}

/// The rectangle with its 64-gon hole as exact samples of a circle of a CAD face (at
/// 96 points a turn) and a slot (two half circles joined by lines) beside it.
fn exact_pattern() -> FlatPattern {
    let tau = std::f64::consts::TAU;
    let arc = |c: [f64; 2], r: f64, t0: f64, t1: f64, n: usize| -> Vec<[f64; 2]> {
        (0..=n)
            .map(|i| {
                let t = t0 + (t1 - t0) * i as f64 / n as f64;
                [c[0] + r * t.cos(), c[1] + r * t.sin()]
            })
            .collect()
    };
    let mut hole = arc([90.0, 30.0], 15.0, tau, 0.0, 96);
    hole.pop();
    let rect = FlatPiece {
        outline: vec![[0.0, 0.0], [60.0, 0.0], [120.0, 0.0], [120.0, 60.0], [0.0, 60.0]],
        holes: vec![hole],
        label: "A".into(),
        exact_arcs: true,
        ..Default::default()
    };
    let mut slot = arc([170.0, 30.0], 10.0, -0.25 * tau, 0.25 * tau, 48);
    slot.extend(arc([140.0, 30.0], 10.0, 0.25 * tau, 0.75 * tau, 48));
    let slot = FlatPiece { outline: slot, label: "B".into(), exact_arcs: true, ..Default::default() };
    FlatPattern { pieces: vec![rect, slot], unit: LengthUnit::Millimetre }
}

#[test]
fn dxf_arcs_read_in_ezdxf_with_exact_areas() {
    let pi = std::f64::consts::PI;
    let p = exact_pattern();
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("arcs.dxf");
    write_dxf(&file, &p, &DxfOptions::default()).expect("write dxf");
    let r = dxf_check(&python(), &file);
    assert_eq!(r["ok"], true, "{r:#}");
    assert_eq!(r["audit_fixes"].as_array().map(Vec::len), Some(0), "{r:#}");
    // the hole is a CIRCLE, the slot four vertices with two half-circle bulges, the
    // rectangle four corners (its collinear point merged)
    assert_eq!(r["n_circles"], 1, "{r:#}");
    assert_eq!(r["circles"][0]["hole"], true);
    assert!(rel(r["circles"][0]["radius"].as_f64().unwrap(), 15.0) < 1e-14);
    let pieces = r["pieces"].as_array().expect("pieces");
    let shape: Vec<(u64, u64)> = pieces.iter().map(|p| (p["n_vertices"].as_u64().unwrap(), p["n_bulges"].as_u64().unwrap())).collect();
    assert_eq!(shape, vec![(4, 0), (4, 2)]);
    let hole_area = pi * 225.0;
    let slot_area = pi * 100.0 + 20.0 * 30.0;
    assert!(rel(p.pieces[0].area(), 7200.0 - hole_area) < 1e-14, "{}", p.pieces[0].area());
    assert!(rel(p.pieces[1].area(), slot_area) < 1e-14, "{}", p.pieces[1].area());
    let total = r["total_area"].as_f64().expect("total_area");
    assert!(rel(total, p.pieces[0].area() + p.pieces[1].area()) <= 1e-12, "{total}");
    assert!(rel(pieces[1]["perimeter"].as_f64().unwrap(), 2.0 * pi * 10.0 + 60.0) < 1e-12);
    assert!(rel(r["total_perimeter"].as_f64().unwrap(), 360.0 + 30.0 * pi + 20.0 * pi + 60.0) < 1e-12);
}

#[test]
fn dxf_without_bend_lines_and_labels() {
    let p = pattern();
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("plain.dxf");
    write_dxf(&file, &p, &DxfOptions { bend_layer: false, labels: false }).expect("write dxf");
    let r = dxf_check(&python(), &file);
    assert_eq!(r["ok"], true, "{r:#}");
    assert_eq!(r["bend_lines"], 0);
    assert_eq!(r["texts"].as_array().map(Vec::len), Some(0));
    assert_eq!(r["pieces"].as_array().map(Vec::len), Some(3));
    let layers: Vec<&str> = r["layers"].as_array().expect("layers").iter().filter_map(|l| l.as_str()).collect();
    assert!(layers.contains(&"OUTLINE") && !layers.contains(&"BEND"), "{layers:?}");
}

#[test]
fn dxf_checker_fails_on_garbage() {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("junk.dxf");
    std::fs::write(&file, "this is not a DXF file\n").expect("write");
    let out = Command::new(python()).arg(root().join("scripts/dxf_check.py")).arg(&file).output().expect("run");
    assert!(!out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON even on failure");
    assert_eq!(v["ok"], false);
}

/// Minimal XML well-formedness check: prolog, comments, balanced and properly
/// nested tags, quoted attributes, known entities. Returns the root element name.
fn check_xml(s: &str) -> Result<String, String> {
    let mut stack: Vec<String> = Vec::new();
    let mut root: Option<String> = None;
    let mut rest = s;
    let check_text = |t: &str| -> Result<(), String> {
        let mut it = t.split('&');
        it.next();
        for part in it {
            let ent = part.split(';').next().unwrap_or("");
            let ok = matches!(ent, "amp" | "lt" | "gt" | "quot" | "apos") || (ent.starts_with('#') && part.contains(';'));
            if !ok {
                return Err(format!("bad entity &{ent}"));
            }
        }
        Ok(())
    };
    while let Some(i) = rest.find('<') {
        let text = &rest[..i];
        if stack.is_empty() && !text.trim().is_empty() {
            return Err(format!("text outside the root element: {text:?}"));
        }
        check_text(text)?;
        rest = &rest[i..];
        if let Some(r) = rest.strip_prefix("<?") {
            let end = r.find("?>").ok_or("unclosed <?")?;
            rest = &r[end + 2..];
            continue;
        }
        if let Some(r) = rest.strip_prefix("<!--") {
            let end = r.find("-->").ok_or("unclosed comment")?;
            if r[..end].contains("--") {
                return Err("-- inside a comment".into());
            }
            rest = &r[end + 3..];
            continue;
        }
        let end = rest.find('>').ok_or("unclosed tag")?;
        let tag = &rest[1..end];
        rest = &rest[end + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack.pop().ok_or(format!("</{name}> without an open tag"))?;
            if open != name.trim() {
                return Err(format!("</{name}> closes <{open}>"));
            }
            continue;
        }
        let self_closing = tag.ends_with('/');
        let tag = tag.trim_end_matches('/');
        let name: String = tag.chars().take_while(|c| !c.is_whitespace()).collect();
        if name.is_empty() || !name.chars().all(|c| c.is_alphanumeric() || c == '-' || c == ':' || c == '_') {
            return Err(format!("bad tag name {name:?}"));
        }
        // attributes: name="value" pairs
        let mut attrs = tag[name.len()..].trim();
        while !attrs.is_empty() {
            let eq = attrs.find('=').ok_or(format!("attribute without value in <{name}>"))?;
            let after = attrs[eq + 1..].trim_start();
            let q = after.chars().next().ok_or("missing quote")?;
            if q != '"' && q != '\'' {
                return Err(format!("unquoted attribute in <{name}>"));
            }
            let close = after[1..].find(q).ok_or("unclosed attribute")?;
            let value = &after[1..1 + close];
            if value.contains('<') {
                return Err("< in attribute".into());
            }
            check_text(value)?;
            attrs = after[close + 2..].trim_start();
        }
        if stack.is_empty() {
            if root.is_some() {
                return Err("two root elements".into());
            }
            root = Some(name.clone());
        }
        if !self_closing {
            stack.push(name);
        }
    }
    if !rest.trim().is_empty() {
        return Err("trailing text".into());
    }
    if !stack.is_empty() {
        return Err(format!("unclosed tags {stack:?}"));
    }
    root.ok_or_else(|| "no root element".into())
}

fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let i = tag.find(&key)? + key.len();
    let j = tag[i..].find('"')?;
    Some(&tag[i..i + j])
}

#[test]
fn svg_is_well_formed_true_size_and_has_a_scale_bar() {
    let p = pattern();
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("pattern.svg");
    write_svg(&file, &p, &SvgOptions::default()).expect("write svg");
    let s = std::fs::read_to_string(&file).expect("read svg");
    assert_eq!(s, svg_string(&p, &SvgOptions::default()));

    assert_eq!(check_xml(&s), Ok("svg".to_string()));
    assert!(check_xml("<a><b></a></b>").is_err() && check_xml("<a x=1/>").is_err() && check_xml("<a>&bad;</a>").is_err());

    // a real XML parser agrees (Python's standard library, in the venv)
    let py = python();
    let out = Command::new(&py)
        .args(["-c", "import sys, xml.etree.ElementTree as ET; r = ET.parse(sys.argv[1]).getroot(); print(r.tag)"])
        .arg(&file)
        .output()
        .expect("run python");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), "{http://www.w3.org/2000/svg}svg");

    // labels escaped, one evenodd path per piece, bend line dashed
    assert!(s.contains("B &amp; &lt;sector&gt; ü"));
    assert_eq!(s.matches("<path id=\"piece-").count(), 2);
    assert!(s.contains("fill-rule=\"evenodd\""));
    assert!(s.contains("stroke-dasharray="));

    // viewBox holds every point (y flipped), width/height in mm match it
    let svg_tag = s.lines().find(|l| l.starts_with("<svg")).expect("svg tag");
    let vb: Vec<f64> = attr(svg_tag, "viewBox").expect("viewBox").split_whitespace().map(|v| v.parse().expect("number")).collect();
    assert_eq!(vb.len(), 4);
    assert!(vb.iter().all(|v| v.is_finite()) && vb[2] > 0.0 && vb[3] > 0.0);
    for piece in &p.pieces {
        for q in &piece.outline {
            assert!(q[0] > vb[0] && q[0] < vb[0] + vb[2] && -q[1] > vb[1] && -q[1] < vb[1] + vb[3], "{q:?} outside {vb:?}");
        }
    }
    // pattern bbox is 170.396 × 60: a margin, not a blown-up box
    assert!(vb[2] < 1.2 * 170.396 && vb[3] < 60.0 + 0.4 * 170.396, "viewBox too large: {vb:?}");
    let w = attr(svg_tag, "width").expect("width");
    let h = attr(svg_tag, "height").expect("height");
    let w: f64 = w.strip_suffix("mm").expect("width in mm").parse().expect("number");
    let h: f64 = h.strip_suffix("mm").expect("height in mm").parse().expect("number");
    assert!(rel(w, vb[2]) < 1e-12 && rel(h, vb[3]) < 1e-12);

    // scale bar: a 1-2-5 length in mm
    let bar = &s[s.find("<g id=\"scale-bar\"").expect("scale bar group")..];
    let text_start = bar.find("<text").expect("scale bar text");
    let text = &bar[text_start..];
    let label = &text[text.find('>').expect(">") + 1..text.find("</text>").expect("</text>")];
    let len: f64 = label.strip_suffix(" mm").expect("unit mm").parse().expect("number");
    let mantissa = len / 10f64.powf(len.log10().floor());
    assert!([1.0, 2.0, 5.0].iter().any(|m| (mantissa - m).abs() < 1e-9), "scale bar {label}");
    assert!(len > 0.05 * vb[2] && len < 0.5 * vb[2], "scale bar {label} for width {}", vb[2]);
}

#[test]
fn svg_in_inches_and_unitless() {
    let mut p = pattern();
    p.unit = LengthUnit::Inch;
    let s = svg_string(&p, &SvgOptions::default());
    let svg_tag = s.lines().find(|l| l.starts_with("<svg")).expect("svg tag");
    assert!(attr(svg_tag, "width").is_some_and(|w| w.ends_with("in")));
    assert!(s.contains(" in</text>"));
    p.unit = LengthUnit::Unitless;
    let s = svg_string(&p, &SvgOptions { scale_bar: false, ..Default::default() });
    let svg_tag = s.lines().find(|l| l.starts_with("<svg")).expect("svg tag");
    assert!(attr(svg_tag, "width").is_none());
    assert!(!s.contains("scale-bar"));
    assert_eq!(check_xml(&s), Ok("svg".to_string()));
}
