//! `torse fit --sheet-metal` end to end: the kcl hat bracket and OpenCASCADE-built
//! L-brackets develop with bend allowances `(r + K·T)·θ`, measured on the written
//! DXF; solids that are not sheets of constant thickness are refused.
mod common;
use serde_json::Value;
use std::f64::consts::FRAC_PI_2;
use std::path::Path;

const INCH: f64 = 0.0254;

fn fixture(rel: &str) -> String {
    common::manifest().join("fixtures").join(rel).to_string_lossy().into_owned()
}

/// Runs `torse fit IN -o OUT --sheet-metal [--k-factor K]`; returns the report and the DXF.
fn sheet_fit(rel: &str, k: Option<f64>, out: &Path) -> (Value, Dxf) {
    let inp = fixture(rel);
    let ks = k.map(|k| k.to_string());
    let mut args = vec!["fit", inp.as_str(), "-o", out.to_str().unwrap(), "--sheet-metal"];
    if let Some(ks) = &ks {
        args.extend(["--k-factor", ks.as_str()]);
    }
    let (code, stdout, stderr) = common::torse(&args);
    assert_eq!(code, 0, "{rel}: {stderr}");
    assert!(stdout.contains("--sheet-metal: thickness"), "{stdout}");
    let r: Value = serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(r["status"], "ok");
    (r, read_dxf(&out.join("development.dxf")))
}

/// Polylines (vertices and bulges) and circles on OUTLINE and lines on BEND of a DXF
/// file, read from its group codes.
#[derive(Debug, Default)]
struct Dxf {
    polylines: Vec<Vec<[f64; 2]>>,
    /// per polyline, the bulge of each vertex
    bulges: Vec<Vec<f64>>,
    /// (centre, radius)
    circles: Vec<([f64; 2], f64)>,
    bends: Vec<[[f64; 2]; 2]>,
}

fn read_dxf(path: &Path) -> Dxf {
    let text = std::fs::read_to_string(path).unwrap();
    let lines: Vec<&str> = text.lines().map(|l| l.trim()).collect();
    let mut out = Dxf::default();
    let mut in_entities = false;
    let (mut kind, mut layer) = (String::new(), String::new());
    let mut pts: Vec<f64> = Vec::new();
    let mut bulges: Vec<f64> = Vec::new();
    let mut radius = 0.0;
    let flush = |kind: &str, layer: &str, pts: &mut Vec<f64>, bulges: &mut Vec<f64>, radius: f64, out: &mut Dxf| {
        match (kind, layer) {
            ("LWPOLYLINE", "OUTLINE") => {
                out.polylines.push(pts.chunks(2).map(|c| [c[0], c[1]]).collect());
                out.bulges.push(std::mem::take(bulges));
            }
            ("CIRCLE", "OUTLINE") => out.circles.push(([pts[0], pts[1]], radius)),
            ("LINE", "BEND_ZONE") => out.bends.push([[pts[0], pts[1]], [pts[2], pts[3]]]),
            _ => {}
        }
        pts.clear();
        bulges.clear();
    };
    for pair in lines.chunks(2) {
        let [code, value] = pair else { break };
        match *code {
            "0" => {
                if in_entities {
                    flush(&kind, &layer, &mut pts, &mut bulges, radius, &mut out);
                }
                kind = value.to_string();
                layer.clear();
            }
            "2" if kind == "SECTION" => in_entities = *value == "ENTITIES",
            "8" => layer = value.to_string(),
            "10" | "20" | "11" | "21" if in_entities => {
                pts.push(value.parse().unwrap());
                if *code == "20" {
                    bulges.push(0.0);
                }
            }
            "42" if in_entities && kind == "LWPOLYLINE" => {
                if let Some(b) = bulges.last_mut() {
                    *b = value.parse().unwrap();
                }
            }
            "40" if in_entities && kind == "CIRCLE" => radius = value.parse().unwrap(),
            _ => {}
        }
    }
    out
}

fn area(p: &[[f64; 2]]) -> f64 {
    (0..p.len()).map(|i| p[i][0] * p[(i + 1) % p.len()][1] - p[(i + 1) % p.len()][0] * p[i][1]).sum::<f64>() * 0.5
}

/// The signed area of a polyline with bulges: its polygon plus, per bulge `b`, the
/// circular segment `r²(θ − sin θ)/2` of the arc of sweep `θ = 4 atan b` on its chord.
fn bulged_area(p: &[[f64; 2]], bulges: &[f64]) -> f64 {
    let n = p.len();
    area(p)
        + (0..n)
            .filter(|&i| bulges[i] != 0.0)
            .map(|i| {
                let (a, b) = (p[i], p[(i + 1) % n]);
                let th = 4.0 * bulges[i].atan();
                let r = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt() / (2.0 * (0.5 * th).sin());
                0.5 * r * r * (th - th.sin())
            })
            .sum::<f64>()
}

/// Bend lines parallel to one direction: the unit normal across them and their
/// sorted offsets along it.
fn across(bends: &[[[f64; 2]; 2]]) -> ([f64; 2], Vec<f64>) {
    let [a, b] = bends[0];
    let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    let d = [(b[0] - a[0]) / l, (b[1] - a[1]) / l];
    let m = [-d[1], d[0]];
    let mut off = Vec::new();
    for s in bends {
        let e = [s[1][0] - s[0][0], s[1][1] - s[0][1]];
        let le = (e[0].powi(2) + e[1].powi(2)).sqrt();
        assert!((d[0] * e[1] - d[1] * e[0]).abs() < 1e-12 * le, "bend lines not parallel: {bends:?}");
        let o0 = m[0] * s[0][0] + m[1] * s[0][1];
        let o1 = m[0] * s[1][0] + m[1] * s[1][1];
        assert!((o0 - o1).abs() < 1e-12 * le);
        off.push(o0);
    }
    off.sort_by(f64::total_cmp);
    (m, off)
}

/// The outline that holds the bend lines, and its extent along `m`.
fn extent_of_bent_piece(dxf: &Dxf, m: [f64; 2]) -> (usize, f64, f64) {
    let mid = [0.5 * (dxf.bends[0][0][0] + dxf.bends[0][1][0]), 0.5 * (dxf.bends[0][0][1] + dxf.bends[0][1][1])];
    let k = dxf
        .polylines
        .iter()
        .position(|p| {
            let (lo, hi) = p
                .iter()
                .fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), q| ([lo[0].min(q[0]), lo[1].min(q[1])], [hi[0].max(q[0]), hi[1].max(q[1])]));
            area(p) > 0.0 && (lo[0]..=hi[0]).contains(&mid[0]) && (lo[1]..=hi[1]).contains(&mid[1])
        })
        .expect("an outline around the bend lines");
    let s: Vec<f64> = dxf.polylines[k].iter().map(|p| m[0] * p[0] + m[1] * p[1]).collect();
    (k, s.iter().copied().fold(f64::INFINITY, f64::min), s.iter().copied().fold(f64::NEG_INFINITY, f64::max))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn kcl_hat_bracket_bends_match_the_k_factor_formula() {
    // sheet-metal-bracket.main.kcl: thickness 0.090 in, bend radius 0.08 in, outside
    // radius 0.17 in, flange 0.5, hat height 3, hat width 5 (outer dimensions); the
    // file is in metres
    let (t, r) = (0.090 * INCH, 0.08 * INCH);
    let ro = r + t;
    // the two flange plates (solids 1 and 2, 1.5 in long) touch the hat's flanges
    // face to face at their ends and continue them: one sheet
    let plate = 1.5 * INCH;
    let straight = [plate + 0.5 * INCH - r, 3.0 * INCH - r - ro, 5.0 * INCH - 2.0 * ro, 3.0 * INCH - r - ro, 0.5 * INCH - r + plate];
    for k in [None, Some(0.33)] {
        let kf = k.unwrap_or(0.5);
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let (rep, dxf) = sheet_fit("step/sheet-metal-bracket.step", k, &out);
        let sm = &rep["sheet_metal"];
        assert_eq!(rep["units"], "m");
        assert_eq!(sm["k_factor"].as_f64(), Some(kf));
        assert_eq!(sm["k_factor_source"], if k.is_none() { "default" } else { "option" });
        assert!(rel(sm["thickness"].as_f64().unwrap(), t) < 1e-9, "{}", sm["thickness"]);
        let solids = sm["solids"].as_array().unwrap();
        assert_eq!(solids.len(), 1, "the hat and its two flange plates are one sheet");
        assert_eq!(solids.iter().map(|s| s["bends"].as_u64().unwrap()).collect::<Vec<_>>(), vec![4]);
        assert_eq!(solids.iter().map(|s| s["hole_wall_faces"].as_u64().unwrap()).collect::<Vec<_>>(), vec![4]);
        assert!(rep["notes"].as_array().unwrap().iter().any(|n| n.as_str().unwrap().contains("solids 0, 1, 2 touch face to face")), "{}", rep["notes"]);
        for s in solids {
            assert!(rel(s["thickness"].as_f64().unwrap(), t) < 1e-9);
            assert!(s["neutral_offset_error"].as_f64().unwrap() < 1e-9 * t, "{s}");
        }
        let radii = sm["inner_radii"].as_array().unwrap();
        assert_eq!(radii.len(), 1);
        assert!(rel(radii[0].as_f64().unwrap(), r) < 1e-9);
        let allowance = (r + kf * t) * FRAC_PI_2;
        let bends = sm["bends"].as_array().unwrap();
        assert_eq!(bends.len(), 4);
        for b in bends {
            assert!(rel(b["angle"].as_f64().unwrap(), FRAC_PI_2) < 1e-9, "{b}");
            assert!(rel(b["neutral_length"].as_f64().unwrap(), allowance) < 1e-6, "{b}");
        }
        // measured on the DXF: eight parallel bend lines; between each pair the bend
        // strip, between pairs and to the outline's ends the flats
        assert_eq!(dxf.bends.len(), 8, "{:?}", dxf.bends);
        let (m, off) = across(&dxf.bends);
        let (_, lo, hi) = extent_of_bent_piece(&dxf, m);
        for i in 0..4 {
            let w = off[2 * i + 1] - off[2 * i];
            assert!(rel(w, allowance) < 1e-6, "K {kf}: bend {i}: {w} vs {allowance}");
        }
        let mut cuts = vec![lo];
        cuts.extend(&off);
        cuts.push(hi);
        for (i, s) in straight.iter().enumerate() {
            let w = cuts[2 * i + 1] - cuts[2 * i];
            assert!(rel(w, *s) < 1e-6, "K {kf}: flat {i}: {w} vs {s}");
        }
        let flat = hi - lo;
        let expect = straight.iter().sum::<f64>() + 4.0 * allowance;
        assert!(rel(flat, expect) < 1e-6, "K {kf}: flat length {flat} vs {expect}");
        let fl = &sm["flat_lengths"][0];
        assert!(rel(fl["flat_length"].as_f64().unwrap(), expect) < 1e-6, "{fl}");
        assert!(rel(fl["flat_length_formula"].as_f64().unwrap(), expect) < 1e-9, "{fl}");
        // one outline (the hat with its flange plates), four bolt holes (circles of
        // the plates' CAD edges)
        assert_eq!(dxf.polylines.len(), 1);
        assert_eq!(dxf.polylines.iter().filter(|p| area(p) < 0.0).count(), 0);
        assert_eq!(dxf.circles.len(), 4, "{:?}", dxf.circles);
        let dev = &rep["development"];
        assert!(dev["max_length_error_rel"].as_f64().unwrap() < 1e-12, "{dev}");
        assert!(dev["area_error_rel"].as_f64().unwrap() < 1e-12, "{dev}");
        // the neutral surface and the pattern read back in OpenCASCADE and ezdxf
        let occ = common::occ_check(&out.join("surface.step"));
        assert_eq!(occ["ok"], true, "{occ}");
        assert!(common::fails(&occ).is_empty(), "{occ}");
        let ez = common::dxf_check(&out.join("development.dxf"));
        assert_eq!(ez["ok"], true, "{ez}");
        // one centre line per bend, its two tangent lines as the zone's edges
        assert_eq!(ez["bend_lines"], 0, "{ez}");
        assert_eq!(ez["marking_lines"]["BEND_ZONE"], 8, "{ez}");
        assert_eq!(ez["marking_lines"]["BEND_UP"].as_u64().unwrap_or(0) + ez["marking_lines"]["BEND_DOWN"].as_u64().unwrap_or(0), 4, "{ez}");
    }
}

/// The L-bracket of `fixtures/step/make_sheet_fixtures.py`.
const T: f64 = 1.5;
const R: f64 = 2.0;
const L1: f64 = 20.0;
const L2: f64 = 30.0;
const W: f64 = 25.0;

#[test]
fn occ_l_bracket_develops_to_legs_plus_bend_allowance() {
    for k in [0.5, 0.4] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let (rep, dxf) = sheet_fit("step/occ_l_bracket.step", Some(k), &out);
        let sm = &rep["sheet_metal"];
        assert_eq!(rep["units"], "mm");
        assert!(rel(sm["thickness"].as_f64().unwrap(), T) < 1e-12);
        let allowance = (R + k * T) * FRAC_PI_2;
        assert_eq!(dxf.bends.len(), 2);
        let (m, off) = across(&dxf.bends);
        assert!(rel(off[1] - off[0], allowance) < 1e-6, "K {k}: {} vs {allowance}", off[1] - off[0]);
        let (piece, lo, hi) = extent_of_bent_piece(&dxf, m);
        assert!(rel(hi - lo, L1 + L2 + allowance) < 1e-6, "K {k}: {}", hi - lo);
        let a = area(&dxf.polylines[piece]);
        assert!(rel(a, W * (L1 + L2 + allowance)) < 1e-9, "{a}");
        // the hole of diameter 6 in the first leg, carried to the pattern: the circle
        // of its CAD edge, exactly
        assert!(dxf.polylines.iter().all(|p| area(p) > 0.0));
        assert_eq!(dxf.circles.len(), 1);
        assert!(rel(dxf.circles[0].1, 3.0) < 1e-12, "{:?}", dxf.circles);
        let ez = common::dxf_check(&out.join("development.dxf"));
        let want = W * (L1 + L2 + allowance) - 9.0 * std::f64::consts::PI;
        assert!(rel(ez["total_area"].as_f64().unwrap(), want) < 1e-9, "{} vs {want}", ez["total_area"]);
        assert!(rel(rep["area_flat"].as_f64().unwrap(), want) < 1e-9, "{} vs {want}", rep["area_flat"]);
        let b = &sm["bends"][0];
        assert!(rel(b["inner_radius"].as_f64().unwrap(), R) < 1e-12 && rel(b["angle"].as_f64().unwrap(), FRAC_PI_2) < 1e-12);
        assert!(rel(b["neutral_length"].as_f64().unwrap(), allowance) < 1e-6);
        let occ = common::occ_check(&out.join("surface.step"));
        assert_eq!(occ["ok"], true, "{occ}");
    }
}

#[test]
fn a_bracket_modelled_leg_bend_leg_unfolds_as_one_sheet() {
    // the L-bracket as three solids touching face to face at its tangent lines: one
    // pattern, the same as the bracket modelled in one piece, to rounding
    let k = 0.47;
    let allowance = (R + k * T) * FRAC_PI_2;
    let mut figures = Vec::new();
    for rel_path in ["step/occ_l_bracket.step", "step/occ_l_bracket_3solids.step"] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let (rep, dxf) = sheet_fit(rel_path, Some(k), &out);
        let sm = &rep["sheet_metal"];
        assert_eq!(sm["solids"].as_array().unwrap().len(), 1, "{rel_path}: one sheet: {}", sm["solids"]);
        assert_eq!(sm["bends"].as_array().unwrap().len(), 1, "{rel_path}");
        assert_eq!(dxf.bends.len(), 2, "{rel_path}: both tangent lines, where the bend meets its legs");
        let ez = common::dxf_check(&out.join("development.dxf"));
        assert_eq!(ez["pieces"].as_array().unwrap().len(), 1, "{rel_path}: {ez}");
        let want = W * (L1 + L2 + allowance) - 9.0 * std::f64::consts::PI;
        let flat = rep["area_flat"].as_f64().unwrap();
        assert!(rel(flat, want) < 1e-9, "{rel_path}: {flat} vs {want}");
        assert!(rel(ez["total_area"].as_f64().unwrap(), want) < 1e-9, "{rel_path}: {}", ez["total_area"]);
        let length = sm["flat_lengths"][0]["flat_length"].as_f64().unwrap();
        assert!(rel(length, L1 + L2 + allowance) < 1e-12, "{rel_path}: {length}");
        let merged = rep["notes"].as_array().unwrap().iter().any(|n| n.as_str().unwrap().contains("touch face to face"));
        assert_eq!(merged, rel_path.contains("3solids"), "{rel_path}: {}", rep["notes"]);
        figures.push((flat, length));
    }
    assert!(rel(figures[0].0, figures[1].0) < 1e-12 && rel(figures[0].1, figures[1].1) < 1e-12, "{figures:?}");
}

#[test]
fn a_hole_through_the_bend_is_carried_radially() {
    // drilled radially through the bend's middle, diameter 1.5: on the inner skin
    // (radius R) its trim is r²·sin²φ + x² = 0.75²; carried radially to the neutral
    // radius R + K·T it spans 1.5 along the bend axis and 2(R + K·T)·asin(0.75/R) across
    let k = 0.4;
    let dir = tempfile::tempdir().unwrap();
    let (_, dxf) = sheet_fit("step/occ_l_bracket_bend_hole.step", Some(k), &dir.path().join("out"));
    let (m, off) = across(&dxf.bends);
    assert!(rel(off[1] - off[0], (R + k * T) * FRAC_PI_2) < 1e-6);
    let d = [m[1], -m[0]];
    let holes: Vec<&Vec<[f64; 2]>> = dxf.polylines.iter().filter(|p| area(p) < 0.0).collect();
    // the hole in the leg is its circle, the one in the bend a polygon (its trim on
    // the cylinder is no circle)
    assert_eq!((holes.len(), dxf.circles.len()), (1, 1), "a hole in the leg and one in the bend");
    let ext = |p: &[[f64; 2]], v: [f64; 2]| {
        let s: Vec<f64> = p.iter().map(|q| v[0] * q[0] + v[1] * q[1]).collect();
        (s.iter().copied().fold(f64::INFINITY, f64::min), s.iter().copied().fold(f64::NEG_INFINITY, f64::max))
    };
    let bend_hole = holes.iter().find(|h| {
        let (a, b) = ext(h, m);
        a > off[0] - 1e-9 && b < off[1] + 1e-9
    });
    let h = bend_hole.expect("a hole between the bend lines");
    let (a, b) = ext(h, m);
    let across_expected = 2.0 * (R + k * T) * (0.75 / R).asin();
    assert!(rel(b - a, across_expected) < 2e-3, "{} vs {across_expected}", b - a);
    let (a, b) = ext(h, d);
    assert!(rel(b - a, 1.5) < 2e-3, "{}", b - a);
}

fn refused(rel: &str, extra: &[&str]) -> String {
    ended_with(rel, extra, 1)
}

/// A call that is bad input (exit code 2): a K-factor outside [0, 1], a mesh.
fn rejected(rel: &str, extra: &[&str]) -> String {
    ended_with(rel, extra, 2)
}

fn ended_with(rel: &str, extra: &[&str], exit: i32) -> String {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let inp = fixture(rel);
    let mut args = vec!["fit", inp.as_str(), "-o", out.to_str().unwrap(), "--sheet-metal"];
    args.extend_from_slice(extra);
    let (code, _, stderr) = common::torse(&args);
    assert_eq!(code, exit, "{rel}: {stderr}");
    assert!(!out.join("development.dxf").exists() && !out.join("surface.step").exists());
    assert!(stderr.contains(rel.rsplit('/').next().unwrap()), "the message names the file: {stderr}");
    stderr
}

#[test]
fn solids_that_are_not_sheets_are_refused() {
    let e = refused("step/occ_tapered_plate.step", &[]);
    assert!(e.contains("the thickness is not constant"), "{e}");
    // the plate is 1 thick at one end and 2 at the other
    assert!(e.contains("0.9988 mm to 2 mm apart"), "{e}");
    let e = refused("step/occ_block.step", &[]);
    assert!(e.contains("not a sheet: thickness 10 mm"), "{e}");
    let e = rejected("step/occ_l_bracket.step", &["--k-factor", "1.5"]);
    assert!(e.contains("--k-factor 1.5: the K-factor must lie between 0 and 1"), "{e}");
    let e = rejected("models/trimesh/tube.obj", &[]);
    assert!(e.contains("reads STEP B-rep solids"), "{e}");
    // a torus elbow: faces of a type sheet-metal analysis does not read
    let e = refused("step/pipe-with-bend.step", &[]);
    assert!(e.contains("torus surface"), "{e}");
}

#[test]
fn analysis_of_the_kcl_hat_pairs_alternating_bends() {
    use torse::io::step_in::{read_step, StepReadOptions};
    use torse::sheet::{analyse_solid, FaceRole, SheetOptions};
    let m = read_step(Path::new(&fixture("step/sheet-metal-bracket.step")), &StepReadOptions::default()).unwrap();
    let s = analyse_solid(&m, 0, &SheetOptions::default()).unwrap();
    assert_eq!((s.flats.len(), s.bends.len()), (5, 4));
    let skins = |k: u8| s.roles.iter().filter(|r| r.1 == FaceRole::Skin(k)).count();
    assert_eq!((skins(0), skins(1)), (9, 9));
    assert_eq!(s.roles.iter().filter(|r| r.1 == FaceRole::ThicknessEdge).count(), 4);
    // a hat: two bends have their inner side on each skin; the walls lie between
    // bends of opposite sense, the top and the flanges do not
    assert_eq!(s.bends.iter().filter(|b| b.inner_skin == 0).count(), 2);
    assert_eq!(s.flats.iter().filter(|f| f.conflicting_bends).count(), 2);
    for b in &s.bends {
        assert!((b.outer_radius - b.inner_radius - s.thickness).abs() < 1e-12 * s.thickness);
    }
}

#[test]
fn conical_bend_develops_to_an_annular_sector_and_its_flange() {
    // make_sheet_fixtures.py: semi-angle 20°, inner skin radius 10 at z = 0, slant
    // length 20, T 1, 90° about z, flange 15. The neutral cone lies K·T off the inner
    // skin along the normal: it develops to an annular sector of angle (π/2)·sin α
    // between the slant distances s₀ = (10 + K·T·cos α)/sin α and s₀ + 20 from the
    // apex, and the flange to a 20 × 15 rectangle joined along the end ruling
    let (a, rho, ls, t, fl) = (20f64.to_radians(), 10.0, 20.0, 1.0, 15.0);
    for k in [0.5, 0.4] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let (rep, dxf) = sheet_fit("step/occ_conical_bend.step", Some(k), &out);
        let sm = &rep["sheet_metal"];
        assert!(rel(sm["thickness"].as_f64().unwrap(), t) < 1e-9);
        let b = &sm["bends"][0];
        assert!(rel(b["semi_angle"].as_f64().unwrap(), a) < 1e-9, "{b}");
        let mid_arc = (rho + k * t * a.cos() + 0.5 * ls * a.sin()) * FRAC_PI_2;
        assert!(rel(b["neutral_length"].as_f64().unwrap(), mid_arc) < 1e-6, "{b}");
        let s0 = (rho + k * t * a.cos()) / a.sin();
        let area = 0.5 * FRAC_PI_2 * a.sin() * ((s0 + ls).powi(2) - s0 * s0) + ls * fl;
        let dev = &rep["development"];
        assert!(rel(dev["area_flat"].as_f64().unwrap(), area) < 1e-9, "{dev} vs {area}");
        assert!(dev["max_length_error_rel"].as_f64().unwrap() < 1e-12, "{dev}");
        // one piece, with the flange's CAD edges and the sector's developed rims as
        // arcs (the neutral cone develops exactly); the tangent line is the one bend
        // line, of the slant length
        assert_eq!(dxf.polylines.len(), 1);
        assert!(dxf.bulges[0].iter().any(|b| *b != 0.0), "{:?}", dxf.bulges);
        assert!(rel(bulged_area(&dxf.polylines[0], &dxf.bulges[0]), area) < 1e-9, "{} vs {area}", bulged_area(&dxf.polylines[0], &dxf.bulges[0]));
        assert_eq!(dxf.bends.len(), 1);
        let [p, q] = dxf.bends[0];
        assert!(rel(((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt(), ls) < 1e-9);
        assert!(sm["solids"][0]["neutral_offset_error"].as_f64().unwrap() < 1e-9, "{sm}");
    }
}

/// The three SolidWorks 2017 sheet-metal parts of the openAMR robot against
/// SolidWorks' own flat patterns beside them (`*.sw.dxf`, K = 0.47 in the project's
/// BOM): both DXFs are read by ezdxf (`scripts/flat_profile.py`: LINE/ARC/CIRCLE and
/// polylines flattened, chained into loops); the smallest rectangle around the
/// pattern (so the orientation does not matter) within 0.05 mm, the cut area within
/// 0.1 %, the same number of holes and one outline. support and cover_flange carry
/// degree-(1,3) B-spline cut walls where cuts cross bends; cover_flange has three
/// 180° hems of inner radius 0.05 mm and bends in four directions.
#[test]
fn openamr_parts_match_solidworks_flat_patterns() {
    // (part, bends, B-spline thickness faces)
    for (part, n_bends, n_bspline) in [("motor_bracket", 4, 0), ("support", 4, 4), ("cover_flange", 8, 8)] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let (rep, _) = sheet_fit(&format!("step/openamr/{part}.step"), Some(0.47), &out);
        let sm = &rep["sheet_metal"];
        assert_eq!(sm["bends"].as_array().unwrap().len(), n_bends, "{part}: {}", sm["bends"]);
        let notes: Vec<&str> = rep["notes"].as_array().unwrap().iter().filter_map(|n| n.as_str()).collect();
        let walls = notes.iter().find(|n| n.contains("only bound the pattern"));
        if n_bspline > 0 {
            let w = walls.unwrap_or_else(|| panic!("{part}: no note on the B-spline walls: {notes:?}"));
            assert_eq!(w.matches("(B-spline)").count(), n_bspline, "{w}");
        } else {
            assert!(walls.is_none(), "{walls:?}");
        }
        let sw_path = common::manifest().join(format!("fixtures/step/openamr/{part}.sw.dxf"));
        let (c1, ours) = common::run_script("flat_profile.py", &[&out.join("development.dxf")]);
        let (c2, sw) = common::run_script("flat_profile.py", &[&sw_path]);
        assert_eq!((c1, c2), (0, 0), "{ours} {sw}");
        let f = |v: &Value, k: &str| v[k].as_f64().unwrap();
        let ext = |v: &Value| [v["extents"][0].as_f64().unwrap(), v["extents"][1].as_f64().unwrap()];
        let (eo, es) = (ext(&ours), ext(&sw));
        let cut_rel = (f(&ours, "cut_area") - f(&sw, "cut_area")).abs() / f(&sw, "cut_area");
        println!(
            "{part}: extents {:.6} x {:.6} (SolidWorks {:.6} x {:.6}), cut area {:.4} ({:.4}, rel {cut_rel:.2e}), holes {} ({})",
            eo[0],
            eo[1],
            es[0],
            es[1],
            f(&ours, "cut_area"),
            f(&sw, "cut_area"),
            ours["holes"],
            sw["holes"]
        );
        assert!((eo[0] - es[0]).abs() <= 0.05 && (eo[1] - es[1]).abs() <= 0.05, "{part}: extents {eo:?} against {es:?}");
        assert!(cut_rel <= 1e-3, "{part}: cut area {} against {}", ours["cut_area"], sw["cut_area"]);
        assert_eq!(ours["holes"], sw["holes"], "{part}");
        assert_eq!(ours["loops"].as_u64().unwrap() - ours["holes"].as_u64().unwrap(), 1, "{part}: one outline: {ours}");
        assert_eq!(ours["open_chains"], 0, "{part}");
        // the pattern's own figures: the exact development of the neutral surface
        let d = &rep["development"];
        assert!(d["max_length_error_rel"].as_f64().unwrap() < 1e-9, "{part}: {d}");
        assert_eq!(d["folds"], false, "{part}");
    }
}

/// Bend directions against the 3D part: a bend is "up" when the viewer of the
/// pattern sees its concave side, i.e. when the bend's axis lies on the viewer's side
/// of a flat it joins (the flat's normal, reversed if its placement is mirrored).
/// This uses the flats' placements, not the bend pieces' own, so it checks the
/// writer's rule independently; the DXF carries one centre line per bend on
/// BEND_UP / BEND_DOWN, the tangent lines on BEND_ZONE and the label along it.
#[test]
fn bend_directions_follow_the_part_and_are_labelled_in_the_dxf() {
    use torse::develop::PieceDevelopment;
    use torse::io::step_in::{read_step, StepReadOptions};
    use torse::sheet::{analyse_solid, NeutralPiece, NeutralSurface, SheetDevelopment, SheetOptions};
    // (file, K, expected ups, downs)
    for (rel, k, ups, downs) in
        [("step/sheet-metal-bracket.step", 0.5, 2, 2), ("step/openamr/motor_bracket.step", 0.47, 2, 2), ("step/openamr/cover_flange.step", 0.47, 0, 8)]
    {
        let m = read_step(Path::new(&fixture(rel)), &StepReadOptions::default()).unwrap();
        let s = analyse_solid(&m, 0, &SheetOptions::default().with_k_factor(k)).unwrap();
        let ns = NeutralSurface::build(&m, &s, k).unwrap();
        let dev = SheetDevelopment::new(&m, &[(&s, &ns)], m.unit).unwrap();
        let mut checked = 0;
        for j in &ns.joins {
            let (flat, bend) = match (&ns.pieces[j.a], &ns.pieces[j.b]) {
                (NeutralPiece::Flat(..), NeutralPiece::Bend(bi, c)) => (j.a, (*bi, c)),
                (NeutralPiece::Bend(bi, c), NeutralPiece::Flat(..)) => (j.b, (*bi, c)),
                _ => continue,
            };
            let PieceDevelopment::Planar(f) = &dev.connected.pieces[flat] else { panic!("{rel}: flat piece {flat} is not planar") };
            let n = f.normal();
            let view = if f.placement().is_mirrored() { n.map(|x| -x) } else { n };
            let NeutralPiece::Flat(_, pl) = &ns.pieces[flat] else { unreachable!() };
            let d: f64 = (0..3).map(|i| (bend.1.origin[i] - pl.origin[i]) * view[i]).sum();
            let want = if d > 0.0 { "up" } else { "down" };
            let inner = &m.faces[s.bends[bend.0].inner_face].id;
            let got = dev.bends.iter().find(|b| &b.faces[0] == inner).unwrap();
            assert_eq!(got.direction, want, "{rel}: bend {inner} (axis {d:+.3e} along the viewer's normal of the flat)");
            assert!(got.label.starts_with(&want.to_uppercase()), "{}", got.label);
            checked += 1;
        }
        assert!(checked >= 2 * s.bends.len() - 1, "{rel}: {checked} flat–bend joins checked");
        let n_up = dev.bends.iter().filter(|b| b.direction == "up").count();
        assert_eq!((n_up, dev.bends.len() - n_up), (ups, downs), "{rel}");
        // the DXF: one labelled centre line per bend, two zone lines
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let (rep, _) = sheet_fit(rel, Some(k), &out);
        let v = common::dxf_check(&out.join("development.dxf"));
        let texts: Vec<&str> = v["texts"].as_array().unwrap().iter().filter_map(|t| t["text"].as_str()).collect();
        let bends = rep["sheet_metal"]["bends"].as_array().unwrap();
        for b in bends {
            let label = b["label"].as_str().unwrap();
            assert!(texts.contains(&label), "{rel}: {label} not in {texts:?}");
            // "UP 90° R2.4 K0.47": the radius to 4 significant digits
            let r = b["inner_radius"].as_f64().unwrap();
            let r_text: f64 = label.split(" R").nth(1).and_then(|t| t.split(' ').next()).and_then(|t| t.parse().ok()).unwrap_or(f64::NAN);
            assert!((r_text - r).abs() <= 5e-4 * r, "{label}: radius {r}");
            assert!(label.ends_with(&format!(" K{k}")), "{label}");
            let deg: f64 = label.split(' ').nth(1).and_then(|t| t.trim_end_matches('°').parse().ok()).unwrap_or(f64::NAN);
            assert!((deg - b["angle_deg"].as_f64().unwrap()).abs() <= 0.005, "{label}");
        }
        let lines_on = |layer: &str| std::fs::read_to_string(out.join("development.dxf")).unwrap().matches(&format!("\r\n  8\r\n{layer}\r\n")).count();
        assert_eq!(lines_on("BEND_UP") + lines_on("BEND_DOWN"), bends.len(), "{rel}");
        assert_eq!(lines_on("BEND_UP"), ups, "{rel}");
        assert_eq!(lines_on("BEND_ZONE"), 2 * bends.len(), "{rel}");
        assert_eq!(lines_on("BEND"), 0, "{rel}: the tangent lines are not on the BEND layer");
        // report.html: the bend table carries report.json's figures at full precision
        let html = std::fs::read_to_string(out.join("report.html")).unwrap();
        assert!(html.contains("id=\"bends\""), "{rel}");
        assert_eq!(html.matches("<tr data-bend=").count(), bends.len(), "{rel}");
        for b in bends {
            let ba = b["bend_allowance"].as_f64().unwrap();
            assert!(html.contains(&format!("data-key=\"bend_allowance\" data-value=\"{ba}\"")), "{rel}: {ba}");
        }
        assert!(html.contains(&format!("data-key=\"k_factor\" data-value=\"{k}\"")), "{rel}");
        assert!(rep["files"].as_array().unwrap().iter().any(|f| f.as_str().is_some_and(|f| f.ends_with("report.html"))), "{rel}");
    }
}

/// `occ_zigzag.step` (`make_sheet_fixtures.py`): 12 flats of 12 and 11 bends of
/// both senses (90, −90, 45, −45, 120, −120, 30, −60, 90, −45, 30 degrees), T 1.5,
/// inner radius 2, width 25. One piece whose length is the flats plus the bend
/// allowances `(r + K·T)·|θ|`; bends turning one way are all UP and the others all
/// DOWN (which way round depends only on the side the pattern is seen from).
#[test]
fn zigzag_of_eleven_bends_unfolds_to_one_strip_with_directions() {
    let angles = [90.0f64, -90.0, 45.0, -45.0, 120.0, -120.0, 30.0, -60.0, 90.0, -45.0, 30.0];
    let (t, r, l, w, k) = (1.5, 2.0, 12.0, 25.0, 0.4);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let (rep, dxf) = sheet_fit("step/occ_zigzag.step", Some(k), &out);
    let sm = &rep["sheet_metal"];
    let bends = sm["bends"].as_array().unwrap();
    assert_eq!(bends.len(), angles.len());
    let length = 12.0 * l + angles.iter().map(|a| (r + k * t) * a.abs().to_radians()).sum::<f64>();
    let fl = &sm["flat_lengths"][0];
    assert!(rel(fl["flat_length"].as_f64().unwrap(), length) < 1e-12, "{fl} vs {length}");
    // directions: the sorted (angle, direction) pairs are the input's with one
    // orientation for left turns and the other for right turns
    let mut got: Vec<(i64, String)> =
        bends.iter().map(|b| (b["angle_deg"].as_f64().unwrap().round() as i64, b["direction"].as_str().unwrap().to_string())).collect();
    got.sort();
    let want = |left: &str, right: &str| {
        let mut v: Vec<(i64, String)> = angles.iter().map(|a| (a.abs().round() as i64, if *a > 0.0 { left } else { right }.to_string())).collect();
        v.sort();
        v
    };
    assert!(got == want("up", "down") || got == want("down", "up"), "{got:?}");
    for b in bends {
        assert!(rel(b["bend_allowance"].as_f64().unwrap(), b["neutral_length"].as_f64().unwrap()) < 1e-12, "{b}");
    }
    // one strip with its hole, as long as the formula, as wide as the part
    assert_eq!(dxf.polylines.len(), 1);
    assert_eq!(dxf.circles.len(), 1);
    assert!((dxf.circles[0].1 - 2.5).abs() < 1e-12);
    let (_, ext) = common::run_script("flat_profile.py", &[&out.join("development.dxf")]);
    let e = [ext["extents"][0].as_f64().unwrap(), ext["extents"][1].as_f64().unwrap()];
    assert!(rel(e[0], length) < 1e-12 && rel(e[1], w) < 1e-12, "{e:?} vs {length} x {w}");
    assert_eq!(dxf.bends.len(), 2 * angles.len(), "tangent lines on BEND_ZONE");
}

/// Plain `fit` (no `--sheet-metal`) on the openAMR support and cover flange: their
/// eight B-spline cut walls are ruled but not developable (rulings across the
/// 1.2 mm and 0.8 mm sheet, the tangent plane turning by 0.19–0.36 rad along them:
/// OpenCASCADE's Gaussian curvature −2e-3 … −0.17 mm⁻²), so no one developable fits
/// a wall (0.043–0.28 mm against tolerances of 0.053 and 0.116 mm). Each wall is cut
/// along its rulings into strips short enough to be planar within the tolerance;
/// every other face converts exactly. OpenCASCADE measures the result both ways
/// within the tolerance, and the hint still points to `--sheet-metal`.
#[test]
fn plain_fit_of_a_sheet_with_twisted_cut_walls_cuts_them_into_strips() {
    // (part, twisted walls, surface.step size bound, free edges allowed in OpenCASCADE)
    for (part, walls, size_bound, free) in [("support", 4usize, 1, 0), ("cover_flange", 4, 1, 0)] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let inp = fixture(&format!("step/openamr/{part}.step"));
        let (code, _, stderr) = common::torse(&["fit", inp.as_str(), "-o", out.to_str().unwrap(), "-q"]);
        assert_eq!(code, 0, "{part}: {stderr}");
        assert!(stderr.contains("--sheet-metal"), "{part}: {stderr}");
        let r = common::report_of(&out);
        assert_eq!(r["status"], "ok", "{part}: {}", r["notes"]);
        let tol = r["tolerance"].as_f64().unwrap();
        let segs = r["segments"].as_array().unwrap();
        let strips: Vec<&serde_json::Value> = segs.iter().filter(|s| s["name"].as_str().unwrap().contains(" strip ")).collect();
        // at least two strips a wall, each planar and within the tolerance
        assert!(strips.len() >= 2 * walls, "{part}: {} strips", strips.len());
        assert!(strips.iter().all(|s| s["kind"] == "planar" && s["max_deviation"].as_f64().unwrap() <= tol), "{part}: {strips:?}");
        let note = r["notes"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|n| n.as_str())
            .find(|n| n.contains("twisted ruled face"))
            .unwrap_or_else(|| panic!("{part}: {}", r["notes"]));
        assert!(note.starts_with(&format!("{walls} twisted ruled face(s) cut along their rulings into {} strips", strips.len())), "{part}: {note}");
        // the rest converts as it is: the input's cylinders stay cylinders
        let occ_in = common::occ_check(std::path::Path::new(&inp));
        let occ = common::occ_check(&out.join("surface.step"));
        assert!(common::fails(&occ).is_empty(), "{part}: {occ}");
        let cylinders = |o: &serde_json::Value| o["faces"].as_array().unwrap().iter().filter(|f| f["type"] == "Cylinder").count();
        assert_eq!(cylinders(&occ), cylinders(&occ_in), "{part}");
        // one closed shell: the strips' outlines run on the wall's own edges and
        // share them with the bends beside and with each other, and the fitted walls'
        // trims are the input's edges too (before: 741 and 854 edges free)
        let n_free = occ["free_edges"].as_u64().unwrap();
        println!("{part}: {n_free} free edges of {}", occ["edges"]);
        assert!(n_free <= free, "{part}: {n_free} free edges");
        // honest both ways: OpenCASCADE's distances within the tolerance and the
        // report's figure the measured one
        let diag = r["bbox_diagonal"].as_f64().unwrap();
        let d = common::occ_deviation(std::path::Path::new(&inp), &out.join("surface.step"));
        let (to, back) = (d["input_to_surface"]["max"].as_f64().unwrap(), d["surface_to_input"]["max"].as_f64().unwrap());
        assert!(to <= tol && back <= tol, "{part}: {to} and {back} against {tol}");
        common::assert_deviation_measured(part, r["max_deviation"].as_f64().unwrap(), to, diag, 2.0);
        // the area written is the area reported, and the development keeps it
        let (a3, af, occ_area) = (r["area_3d"].as_f64().unwrap(), r["area_flat"].as_f64().unwrap(), occ["total_area"].as_f64().unwrap());
        assert!((a3 - occ_area).abs() <= 1e-6 * a3, "{part}: {a3} vs OpenCASCADE's {occ_area}");
        assert!((a3 - af).abs() <= 1e-9 * a3, "{part}: flat {af} vs {a3}");
        // the strips cost the part 1e-5 of its area at most
        let a_in = occ_in["total_area"].as_f64().unwrap();
        assert!((a3 - a_in).abs() <= 2e-5 * a_in, "{part}: {a3} vs the input's {a_in}");
        // surface.step: the exact faces, the strips and cover_flange's four fitted
        // walls on the input's own edge curves, no larger than the input (before the
        // fitted walls' trims ran through each of their boundary samples: 5.9x)
        let (n_in, n_out) = (std::fs::metadata(&inp).unwrap().len(), std::fs::metadata(out.join("surface.step")).unwrap().len());
        println!("{part}: surface.step {n_out} bytes, input {n_in} ({:.2}x)", n_out as f64 / n_in as f64);
        assert!(n_out <= size_bound * n_in, "{part}: surface.step {n_out} bytes for an input of {n_in}");
    }
}

#[test]
fn sheet_metal_writes_the_outputs_asked_for() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let inp = fixture("step/occ_l_bracket.step");
    let (code, _, stderr) = common::torse(&["fit", &inp, "-o", out.to_str().unwrap(), "--sheet-metal", "--outputs", "dxf"]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(common::files_in(&out), ["development.dxf", "report.json"]);
    let r = common::report_of(&out);
    assert_eq!(r["files"].as_array().unwrap().len(), 2, "{}", r["files"]);
    // no tessellation is made for sheet metal: asking for one is a mistake of the call
    let (code, _, stderr) = common::torse(&["fit", &inp, "-o", dir.path().join("o2").to_str().unwrap(), "--sheet-metal", "--outputs", "dxf,glb"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("no glb or obj"), "{stderr}");
}

#[test]
fn every_made_part_is_one_pattern_with_labelled_bend_lines() {
    // (fixture, bends, bend ends joined to a flat): a hole across a bend, leg / bend /
    // leg solids, eleven bends of both senses, a conical bend with a flange on one side
    for (rel_path, n, joined_ends) in [
        ("step/occ_l_bracket_bend_hole.step", 1usize, 2usize),
        ("step/occ_l_bracket_3solids.step", 1, 2),
        ("step/occ_zigzag.step", 11, 22),
        ("step/occ_conical_bend.step", 1, 1),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let (rep, _) = sheet_fit(rel_path, Some(0.44), &out);
        let v = common::dxf_check(&out.join("development.dxf"));
        // (the polylines with a positive area are outlines, the others holes)
        let outlines = v["pieces"].as_array().unwrap().iter().filter(|p| p["area"].as_f64().unwrap() > 0.0).count();
        assert_eq!(outlines, 1, "{rel_path}: one pattern: {v}");
        let bends = rep["sheet_metal"]["bends"].as_array().unwrap();
        assert_eq!(bends.len(), n, "{rel_path}");
        let lines = &v["marking_lines"];
        let centre = lines["BEND_UP"].as_u64().unwrap_or(0) + lines["BEND_DOWN"].as_u64().unwrap_or(0);
        // one centre line per bend, drawn where there is material: the hole across
        // the bend's middle splits its line in two
        let stretches = if rel_path.contains("bend_hole") { 2 } else { 1 };
        assert_eq!(centre as usize, n * stretches, "{rel_path}: one centre line per bend: {lines}");
        // a zone edge where a bend meets a flat
        assert_eq!(lines["BEND_ZONE"].as_u64().unwrap_or(0) as usize, joined_ends, "{rel_path}: {lines}");
        let texts: Vec<&str> = v["texts"].as_array().unwrap().iter().filter_map(|t| t["text"].as_str()).collect();
        for b in bends {
            let label = b["label"].as_str().unwrap();
            assert!(texts.contains(&label) && label.ends_with(" K0.44"), "{rel_path}: {label} not in {texts:?}");
        }
    }
}
