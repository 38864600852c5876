//! End to end: `torse fit` lays the development's pieces out for cutting (`torse::nest`):
//! a roughly square packing instead of one row, short labels `P<n>` with a legend,
//! each piece's overall dimensions, identical pieces counted, and with `--sheet WxH`
//! the pieces on stock sheets. The DXF is read by ezdxf (`scripts/dxf_check.py` and
//! the loops' extents, arcs included, below).
mod common;

use serde_json::Value;
use std::path::Path;
use std::process::Command;

/// A STEP part of 74 faces, planar and cylindrical, with holes and repeated features:
/// its development was the one long row of the issue (99 × 21 in for 74 pieces).
const MANY: &str = "fixtures/step/featuretype.STEP";

/// ezdxf's view of the layout: each closed loop on OUTLINE with its extent (the arcs'
/// bulges and circles included), the outer loops (those not inside another's extent:
/// the pieces), the SHEET frames' extents and the TEXTs by layer.
const LAYOUT_PY: &str = r#"
import json, re, sys
import ezdxf
from ezdxf import bbox
doc = ezdxf.readfile(sys.argv[1])
msp = doc.modelspace()
loops, sheet, texts = [], [], {}
for e in msp:
    layer = e.dxf.get("layer", "0")
    t = e.dxftype()
    if layer == "OUTLINE" and t in ("LWPOLYLINE", "CIRCLE"):
        b = bbox.extents([e])
        loops.append([b.extmin.x, b.extmin.y, b.extmax.x, b.extmax.y])
    elif layer == "SHEET" and t == "LINE":
        sheet.append([e.dxf.start.x, e.dxf.start.y, e.dxf.end.x, e.dxf.end.y])
    elif t == "TEXT":
        # DXF R2000 keeps non-ASCII characters (×, —) as \U+XXXX
        texts.setdefault(layer, []).append(re.sub(r"\\U\+([0-9A-Fa-f]{4})", lambda m: chr(int(m.group(1), 16)), e.dxf.text))
def within(a, b):
    return a is not b and a[0] >= b[0] and a[1] >= b[1] and a[2] <= b[2] and a[3] <= b[3]
outer = [a for a in loops if not any(within(a, b) for b in loops)]
print(json.dumps({"outer": outer, "sheet_lines": sheet, "texts": texts}))
"#;

fn layout_of(dxf: &Path) -> Value {
    let out = Command::new(common::python()).arg("-c").arg(LAYOUT_PY).arg(dxf).output().expect("python");
    assert!(out.status.success(), "layout script: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("json")
}

fn fit(out: &Path, extra: &[&str]) -> std::process::Output {
    let _ = std::fs::remove_dir_all(out);
    Command::new(env!("CARGO_BIN_EXE_torse"))
        .args(["fit", &common::manifest().join(MANY).to_string_lossy(), "-o", &out.to_string_lossy(), "-q", "--outputs", "dxf,svg"])
        .args(extra)
        .output()
        .expect("run torse")
}

fn boxes(v: &Value) -> Vec<[f64; 4]> {
    v.as_array().expect("array").iter().map(|b| [0, 1, 2, 3].map(|k| b[k].as_f64().expect("number"))).collect()
}

/// Outer loops' extents pairwise apart (the packing keeps a gap between boxes).
fn assert_no_overlaps(outer: &[[f64; 4]]) {
    for i in 0..outer.len() {
        for j in i + 1..outer.len() {
            let (a, b) = (outer[i], outer[j]);
            let apart = a[2] <= b[0] || b[2] <= a[0] || a[3] <= b[1] || b[3] <= a[1];
            assert!(apart, "pieces {a:?} and {b:?} overlap");
        }
    }
}

fn extent(outer: &[[f64; 4]]) -> [f64; 4] {
    outer
        .iter()
        .fold([f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY], |e, b| [e[0].min(b[0]), e[1].min(b[1]), e[2].max(b[2]), e[3].max(b[3])])
}

#[test]
fn many_pieces_are_packed_square_with_short_labels_a_legend_and_dimensions() {
    let out = std::env::temp_dir().join("torse-nesting-square");
    let o = fit(&out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: Value = serde_json::from_slice(&std::fs::read(out.join("report.json")).expect("report")).expect("json");
    let layout = &r["layout"];
    let placed = layout["pieces"].as_array().expect("layout.pieces");
    assert!(placed.len() > 50, "{} pieces", placed.len());

    // ezdxf: a clean file, the area cut is the report's
    let dxf = common::dxf_check(&out.join("development.dxf"));
    let (area, flat) = (dxf["total_area"].as_f64().expect("area"), r["area_flat"].as_f64().expect("area_flat"));
    assert!((area - flat).abs() <= 1e-9 * flat, "DXF area {area} against area_flat {flat}");
    for l in ["OUTLINE", "LABEL", "LEGEND", "DIMENSIONS"] {
        assert!(dxf["layers"].as_array().expect("layers").iter().any(|x| x == l), "no layer {l}: {}", dxf["layers"]);
    }
    assert!(!dxf["layers"].as_array().expect("layers").iter().any(|x| x == "SHEET"), "a sheet frame without --sheet");

    // one outer loop per piece, none overlapping, the whole far from one row
    let lay = layout_of(&out.join("development.dxf"));
    let outer = boxes(&lay["outer"]);
    assert_eq!(outer.len(), placed.len(), "outer loops against the report's pieces");
    assert_no_overlaps(&outer);
    let e = extent(&outer);
    let (w, h) = (e[2] - e[0], e[3] - e[1]);
    assert!(w / h < 2.0 && h / w < 2.0, "layout {w} x {h}: not roughly square");

    // labels P<n>, one per piece; identical pieces share theirs and the legend counts them
    let texts = &lay["texts"];
    let labels: Vec<&str> = texts["LABEL"].as_array().expect("labels").iter().filter_map(Value::as_str).collect();
    assert_eq!(labels.len(), placed.len());
    assert!(labels.iter().all(|l| l.len() >= 2 && l.starts_with('P') && l[1..].parse::<usize>().is_ok()), "{labels:?}");
    let legend: Vec<&str> = texts["LEGEND"].as_array().expect("legend").iter().filter_map(Value::as_str).collect();
    let kinds = layout["legend"].as_array().expect("layout.legend");
    assert_eq!(legend.len(), kinds.len() + 1, "a heading and a line per kind: {legend:?}");
    assert!(kinds.len() < placed.len(), "repeated features counted as quantities");
    let total: u64 = kinds.iter().map(|k| k["quantity"].as_u64().expect("quantity")).sum();
    assert_eq!(total as usize, placed.len());
    for k in kinds {
        let (label, q) = (k["label"].as_str().expect("label"), k["quantity"].as_u64().expect("q"));
        assert!(legend.iter().any(|l| l.starts_with(&format!("{label} ×{q}")) && l.ends_with(" in")), "{label} ×{q} not in {legend:?}");
        assert_eq!(labels.iter().filter(|l| **l == label).count() as u64, q, "{label}");
    }
    // two dimensions a piece, 4 figures and the unit, matching the placed box
    let dims: Vec<&str> = texts["DIMENSIONS"].as_array().expect("dimensions").iter().filter_map(Value::as_str).collect();
    assert_eq!(dims.len(), 2 * placed.len(), "{dims:?}");
    assert!(dims.iter().all(|d| d.ends_with(" in") && d.trim_end_matches(" in").parse::<f64>().is_ok()), "{dims:?}");
    let p0 = &placed[0];
    let w0 = p0["width"].as_f64().expect("width");
    assert!(dims.iter().any(|d| d.trim_end_matches(" in").parse::<f64>().is_ok_and(|v| (v - w0).abs() <= 5e-4 * w0)), "{w0} in {dims:?}");

    // the SVG: the same layout with its legend and dimensions
    let svg = std::fs::read_to_string(out.join("development.svg")).expect("svg");
    assert!(svg.contains("<g id=\"legend\"") && svg.contains("<g id=\"dimensions\""), "no legend or dimensions in the SVG");
    assert!(!svg.contains(">segment 0<"), "a long label on a piece");
}

#[test]
fn with_a_sheet_the_pieces_fill_stock_sheets_and_a_piece_too_big_is_refused() {
    let out = std::env::temp_dir().join("torse-nesting-sheet");
    // (7 in: the longest piece, three faces joined along their straight edges, is
    // 6.25 in long)
    let o = fit(&out, &["--sheet", "7x4"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: Value = serde_json::from_slice(&std::fs::read(out.join("report.json")).expect("report")).expect("json");
    let layout = &r["layout"];
    assert_eq!(layout["sheet"], serde_json::json!([7.0, 4.0]));
    let n_sheets = layout["sheets"].as_u64().expect("sheets") as usize;
    assert!(n_sheets >= 2, "{n_sheets} sheets");
    let dxf = common::dxf_check(&out.join("development.dxf"));
    let (area, flat) = (dxf["total_area"].as_f64().expect("area"), r["area_flat"].as_f64().expect("area_flat"));
    assert!((area - flat).abs() <= 1e-9 * flat, "DXF area {area} against area_flat {flat}");

    let lay = layout_of(&out.join("development.dxf"));
    let outer = boxes(&lay["outer"]);
    assert_no_overlaps(&outer);
    // the frames: four lines each, 7 × 4
    let lines = boxes(&lay["sheet_lines"]);
    assert_eq!(lines.len(), 4 * n_sheets);
    let frames: Vec<[f64; 4]> = lines
        .chunks(4)
        .map(|c| {
            let xs = c.iter().flat_map(|l| [l[0], l[2]]);
            let ys = c.iter().flat_map(|l| [l[1], l[3]]);
            let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
            let (y0, y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
            [x0, y0, x1, y1]
        })
        .collect();
    for f in &frames {
        assert!((f[2] - f[0] - 7.0).abs() < 1e-9 && (f[3] - f[1] - 4.0).abs() < 1e-9, "frame {f:?}");
    }
    // every piece inside a sheet (to the arcs' rounding), every sheet used
    let eps = 1e-9;
    let mut used = vec![false; frames.len()];
    for b in &outer {
        let k = frames.iter().position(|f| b[0] >= f[0] - eps && b[1] >= f[1] - eps && b[2] <= f[2] + eps && b[3] <= f[3] + eps);
        let k = k.unwrap_or_else(|| panic!("piece {b:?} on no sheet of {frames:?}"));
        used[k] = true;
    }
    assert!(used.iter().all(|u| *u), "an empty sheet: {used:?}");
    // the report says the same: sheets in order, rotation a quarter turn or none
    for p in layout["pieces"].as_array().expect("pieces") {
        assert!(p["sheet"].as_u64().is_some_and(|s| (s as usize) < n_sheets), "{p}");
        assert!(p["rotation_deg"] == 0.0 || p["rotation_deg"] == 90.0, "{p}");
    }

    // a sheet smaller than the largest piece: bad input, the piece named
    let o = fit(&out, &["--sheet", "3x3"]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("larger than the sheet 3.000 × 3.000 in") && err.contains("piece P"), "{err}");
    // a malformed size: a usage error from the command line
    let o = fit(&out, &["--sheet", "6 by 4"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("WIDTHxHEIGHT"), "{}", String::from_utf8_lossy(&o.stderr));
}
