//! `torse fit` on CAD solids and sheets of circular cylinders and cones
//! (`fixtures/step/circular/`, made by `scripts/make_circular_fixtures.py`): every
//! cylinder and cone face is converted as it is, checked against OpenCASCADE's reading
//! of the input and of surface.step, and ezdxf's of the pattern.
mod common;

use serde_json::Value;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/step/circular").join(name)
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// The faces by type, each type's areas sorted.
fn faces_by_type(occ: &Value) -> Vec<(String, Vec<f64>)> {
    let mut map: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    for f in occ["faces"].as_array().unwrap() {
        map.entry(f["type"].as_str().unwrap().to_string()).or_default().push(num(&f["area"]));
    }
    map.into_iter()
        .map(|(k, mut v)| {
            v.sort_by(f64::total_cmp);
            (k, v)
        })
        .collect()
}

/// How closely a fixture's output must reproduce its input: faces bounded by
/// circles and lines are exact; faces cut by a plane carry a curved trim sampled by
/// the reader (chords of the samples' cubic on the curved faces, polygons on the
/// planar cut faces).
struct Expect {
    name: &'static str,
    /// relative error allowed on the curved faces' areas, and on the total against
    /// the report's and the pattern's
    curved: f64,
    /// on the planar faces' areas
    planar: f64,
    /// edges bounding one face, as in the input (open sheets) or more (a curved
    /// trim's neighbours do not share its edges)
    free_edges_as_input: bool,
}

const CASES: [Expect; 10] = [
    Expect { name: "pin_small.step", curved: 1e-9, planar: 1e-9, free_edges_as_input: true },
    Expect { name: "tank_m.step", curved: 1e-9, planar: 1e-9, free_edges_as_input: true },
    Expect { name: "frustum_in.step", curved: 1e-9, planar: 1e-9, free_edges_as_input: true },
    Expect { name: "spike.step", curved: 1e-9, planar: 1e-9, free_edges_as_input: true },
    Expect { name: "block_hole.step", curved: 1e-9, planar: 1e-9, free_edges_as_input: true },
    Expect { name: "half_shell.step", curved: 1e-9, planar: 1e-9, free_edges_as_input: true },
    Expect { name: "cone_sheet.step", curved: 1e-9, planar: 1e-9, free_edges_as_input: true },
    // measured: the curved faces 1e-8 (cone) and 1e-9 (cylinder) off the input, the
    // elliptic cut faces 7e-4 short (polygons), the report against OpenCASCADE 8e-6
    Expect { name: "pipe_oblique.step", curved: 2e-5, planar: 2e-3, free_edges_as_input: false },
    Expect { name: "cone_oblique.step", curved: 2e-5, planar: 2e-3, free_edges_as_input: false },
    Expect { name: "tee.step", curved: 2e-5, planar: 2e-3, free_edges_as_input: false },
];

#[test]
fn cylinders_and_cones_convert_as_they_are() {
    for case in &CASES {
        let name = case.name;
        let input = fixture(name);
        let run = common::fit_cad_ok(&input);
        let (out, r, occ_in, occ) = (&run.out, &run.report, &run.occ_in, &run.occ);
        // every cylinder and cone face is written as one, with the input's area
        let (fin, fout) = (faces_by_type(occ_in), faces_by_type(occ));
        let names = |f: &[(String, Vec<f64>)]| f.iter().map(|x| (x.0.clone(), x.1.len())).collect::<Vec<_>>();
        assert_eq!(names(&fin), names(&fout), "{name}: face types in and out");
        for ((ty, a_in), (_, a_out)) in fin.iter().zip(&fout) {
            let allowed = if ty == "Plane" { case.planar } else { case.curved };
            for (a, b) in a_in.iter().zip(a_out) {
                assert!(rel(*b, *a) <= allowed, "{name}: a {ty} face of {b} against the input's {a} ({:.2e})", rel(*b, *a));
            }
        }
        let segs = r["segments"].as_array().unwrap();
        let kinds = |k: &str| segs.iter().filter(|s| s["kind"] == k).count();
        let types = |t: &str| fout.iter().find(|x| x.0 == t).map_or(0, |x| x.1.len());
        assert_eq!(kinds("cylinder"), types("Cylinder"), "{name}");
        assert_eq!(kinds("cone"), types("Cone"), "{name}");
        assert_eq!(kinds("developable"), 0, "{name}: nothing fitted");
        // the faces as the input has them: its edges on them to rounding (these
        // writers keep edges on their faces), the samples on the exact surfaces; where
        // a planar cut face is written as a polygon, the report counts half the gap
        // between its chords and the curved edge it shares
        let diag = num(&r["bbox_diagonal"]);
        let bound = if case.free_edges_as_input { 1e-9 * diag } else { num(&r["tolerance"]) };
        assert!(num(&r["max_deviation"]) <= bound, "{name}: max deviation {} (bound {bound:e})", r["max_deviation"]);
        // shared edges: a closed solid stays closed
        if case.free_edges_as_input {
            assert_eq!(occ["free_edges"], occ_in["free_edges"], "{name}: {}", occ["edge_types"]);
        }
        // the report's areas: OpenCASCADE's of surface.step, and the pattern's
        // (ezdxf), which the development makes equal to rounding
        let (a3, af, a_occ) = (num(&r["area_3d"]), num(&r["area_flat"]), num(&occ["total_area"]));
        assert!(rel(a3, a_occ) <= case.curved.max(1e-9), "{name}: report area_3d {a3} vs OpenCASCADE's {a_occ}");
        let dev = &r["development"];
        assert!(num(&dev["max_length_error_rel"]) < 1e-12, "{name}: {dev}");
        assert!(num(&dev["area_error_rel"]) < 1e-12, "{name}: {dev}");
        let dxf = common::dxf_check(&out.join("development.dxf"));
        assert_eq!(dxf["ok"], true, "{name}: {dxf}");
        // open smooth CAD cylinders and cones are whole pieces: nothing on a bend layer
        if name.starts_with("cone_") || name == "half_shell.step" {
            assert_eq!(dxf["bend_lines"], 0, "{name}: {dxf}");
            assert!(["BEND_UP", "BEND_DOWN", "BEND_ZONE"].iter().all(|l| dxf["marking_lines"][*l].is_null()), "{name}: {}", dxf["marking_lines"]);
        }
        let a_dxf = num(&dxf["total_area"]).abs();
        assert!(rel(a_dxf, af) <= 1e-9, "{name}: DXF area {a_dxf} vs area_flat {af}");
        assert!(rel(a_dxf, a_occ) <= case.curved.max(1e-9), "{name}: DXF area {a_dxf} vs OpenCASCADE's {a_occ}");
        // a cone's circles develop to arcs about its apex, and stay arcs
        if types("Cone") > 0 {
            assert!(num(&dxf["n_bulges"]) + num(&dxf["n_circles"]) > 0.0, "{name}: {}", dxf["entity_counts"]);
        }
    }
}
