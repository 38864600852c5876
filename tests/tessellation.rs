//! The tessellation `torse fit` writes (`surface.obj`, `surface.glb`): sized by the
//! chord tolerance (a quarter of the fit tolerance), not by the input's sampling;
//! every vertex on the surfaces of `surface.step` (OpenCASCADE), the faces of
//! `surface.step` within the chord tolerance of the triangles, the triangles' area
//! the faces' and the texture coordinates the development, triangle by triangle.
mod common;
use serde_json::Value;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use torse::geom::{cross, dot, norm, sub};

fn fixture(rel: &str) -> PathBuf {
    common::manifest().join("fixtures").join(rel)
}

/// `surface.obj` as written: positions, texture coordinates and normals (one of each
/// per vertex), triangles, and each triangle's part (`o` name).
struct Obj {
    v: Vec<[f64; 3]>,
    vt: Vec<[f64; 2]>,
    vn: Vec<[f64; 3]>,
    tris: Vec<[usize; 3]>,
    part: Vec<String>,
}

fn read_obj(path: &Path) -> Obj {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let mut o = Obj { v: Vec::new(), vt: Vec::new(), vn: Vec::new(), tris: Vec::new(), part: Vec::new() };
    let mut cur = String::new();
    let nums = |l: &str| l.split_whitespace().map(|x| x.parse::<f64>().unwrap()).collect::<Vec<f64>>();
    for l in text.lines() {
        if let Some(r) = l.strip_prefix("v ") {
            let c = nums(r);
            o.v.push([c[0], c[1], c[2]]);
        } else if let Some(r) = l.strip_prefix("vt ") {
            let c = nums(r);
            o.vt.push([c[0], c[1]]);
        } else if let Some(r) = l.strip_prefix("vn ") {
            let c = nums(r);
            o.vn.push([c[0], c[1], c[2]]);
        } else if let Some(r) = l.strip_prefix("o ") {
            cur = r.trim().to_string();
        } else if let Some(r) = l.strip_prefix("f ") {
            let idx: Vec<usize> = r
                .split_whitespace()
                .map(|w| {
                    let k: Vec<usize> = w.split('/').map(|x| x.parse().unwrap()).collect();
                    // one index for position, texture and normal: one vertex each
                    assert!(k.len() == 3 && k[0] == k[1] && k[1] == k[2], "{path:?}: face vertex {w}");
                    k[0] - 1
                })
                .collect();
            assert_eq!(idx.len(), 3, "{path:?}: {l}");
            o.tris.push([idx[0], idx[1], idx[2]]);
            o.part.push(cur.clone());
        }
    }
    assert!(o.vt.len() == o.v.len() && o.vn.len() == o.v.len(), "{path:?}: {} v, {} vt, {} vn", o.v.len(), o.vt.len(), o.vn.len());
    o
}

impl Obj {
    fn area(&self) -> f64 {
        self.tris.iter().map(|t| 0.5 * norm(cross(sub(self.v[t[1]], self.v[t[0]]), sub(self.v[t[2]], self.v[t[0]])))).sum()
    }
    fn uv_area(&self) -> f64 {
        self.tris
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vt[i]);
                0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).abs()
            })
            .sum()
    }
    /// Edges used by one triangle only.
    fn boundary_edges(&self) -> Vec<(usize, usize)> {
        let mut count: HashMap<(usize, usize), usize> = HashMap::new();
        for t in &self.tris {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *count.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        count.into_iter().filter(|(_, c)| *c == 1).map(|(e, _)| e).collect()
    }
    fn boundary_length(&self) -> f64 {
        self.boundary_edges().iter().map(|&(a, b)| norm(sub(self.v[a], self.v[b]))).sum()
    }
    /// Number of boundary loops of one part.
    fn loops_of(&self, part: &str) -> usize {
        let mut count: HashMap<(usize, usize), usize> = HashMap::new();
        for (t, p) in self.tris.iter().zip(&self.part) {
            if p == part {
                for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                    *count.entry((a.min(b), a.max(b))).or_default() += 1;
                }
            }
        }
        let mut adj: HashMap<usize, Vec<usize>> = HashMap::new();
        for (&(a, b), _) in count.iter().filter(|(_, c)| **c == 1) {
            adj.entry(a).or_default().push(b);
            adj.entry(b).or_default().push(a);
        }
        let mut seen = std::collections::HashSet::new();
        let mut loops = 0;
        for &v in adj.keys() {
            if !seen.insert(v) {
                continue;
            }
            loops += 1;
            let mut stack = vec![v];
            while let Some(x) = stack.pop() {
                for &y in &adj[&x] {
                    if seen.insert(y) {
                        stack.push(y);
                    }
                }
            }
        }
        loops
    }
}

/// A fit written with status "ok" and its output folder.
fn fit(input: &Path, extra: &[&str]) -> (tempfile::TempDir, PathBuf, Value) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let mut args = vec!["fit", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"];
    args.extend_from_slice(extra);
    let (code, _, stderr) = common::torse(&args);
    assert_eq!(code, 0, "{input:?}: {stderr}");
    let r = common::report_of(&out);
    assert_eq!(r["status"], "ok", "{input:?}: {}", r["notes"]);
    (dir, out, r)
}

fn num(r: &Value, key: &str) -> f64 {
    r[key].as_f64().unwrap_or_else(|| panic!("report has no number {key}"))
}

/// The checks every tessellation passes (OpenCASCADE measuring at most `budget`
/// vertices, evenly spread, each way); returns the OBJ. `step_holes` says whether
/// surface.step's faces have the holes the tessellation has (a ruled face is written
/// with its outer trim only, so its hole is covered there, not in the tessellation
/// or the development).
fn check_tessellation(what: &str, out: &Path, r: &Value, budget: usize, step_holes: bool) -> Obj {
    let diag = num(r, "bbox_diagonal");
    let delta = num(r, "tolerance") / 4.0;
    let obj = read_obj(&out.join("surface.obj"));
    assert!(!obj.tris.is_empty(), "{what}: no triangles");
    // one part per written segment, named as the report's segments
    let written: Vec<u64> = r["segments"].as_array().unwrap().iter().filter(|s| s["kind"] != "refused").map(|s| s["index"].as_u64().unwrap()).collect();
    let mut parts: Vec<String> = obj.part.clone();
    parts.dedup();
    assert_eq!(parts.len(), written.len(), "{what}: parts {parts:?}");
    assert!(parts.iter().all(|p| p.starts_with("segment_")), "{what}: {parts:?}");
    // every vertex on a surface of surface.step, to rounding (OpenCASCADE's projection
    // on the faces' surfaces), and on the trimmed faces within the chord tolerance (the
    // trims are thinned to it)
    let step = out.join("surface.step");
    let obj_path = out.join("surface.obj");
    let measured = obj.v.len().min(budget);
    let all = measured.to_string();
    let (code, on) = common::run_script("occ_deviation.py", &[&obj_path, &step, Path::new("--max-points"), Path::new(&all), Path::new("--untrimmed")]);
    assert_eq!(code, 0, "{what}: {on:#}");
    let counted = on["input_points"].as_u64().unwrap() as usize;
    assert!(counted >= measured, "{what}: OpenCASCADE measured {counted} of {measured} vertices");
    let off = on["input_to_surface"]["max"].as_f64().unwrap();
    assert!(off <= 1e-10 * diag, "{what}: a vertex is {off:e} from the surfaces written (diagonal {diag})");
    let (code, tr) = common::run_script("occ_deviation.py", &[&obj_path, &step, Path::new("--max-points"), Path::new(&all)]);
    assert_eq!(code, 0, "{what}: {tr:#}");
    let off_trim = tr["input_to_surface"]["max"].as_f64().unwrap();
    assert!(off_trim <= delta * (1.0 + 1e-6) + 1e-10 * diag, "{what}: a vertex is {off_trim:e} from the trimmed faces, chord tolerance {delta:e}");
    // and the faces lie within the chord tolerance of the triangles (the chord error
    // between rulings, and the thinned trims)
    let back = tr["surface_to_input"]["max"].as_f64().unwrap();
    if step_holes {
        assert!(back <= 2.0 * delta, "{what}: the faces lie {back:e} from the triangles, chord tolerance {delta:e}");
    }
    // the triangles' area is the faces' (OpenCASCADE's, which the report states) to the
    // chord tolerance's effect: the boundary moves by at most δ, the chords between
    // rulings cut area of second order
    let (a, a3) = (obj.area(), num(r, "area_3d"));
    let bl = obj.boundary_length();
    assert!((a - a3).abs() <= bl * delta + 1e-9 * a3, "{what}: triangles' area {a} vs area_3d {a3} (boundary {bl}, δ {delta:e})");
    // the texture is the development: its area the pattern's to the same effect, and
    // triangle by triangle an isometry: an edge of length L in 3D is the chord of the
    // surface between its ends, the texture's edge their distance along the surface,
    // never shorter and longer by at most (8/3)(s/L)² with s ≤ δ its sagitta
    let (uva, af) = (obj.uv_area(), num(r, "area_flat"));
    assert!((uva - af).abs() <= bl * delta + 1e-9 * af, "{what}: texture area {uva} vs area_flat {af}");
    let mut worst: f64 = 0.0;
    for t in &obj.tris {
        for (i, j) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let l3 = norm(sub(obj.v[i], obj.v[j]));
            let l2 = ((obj.vt[i][0] - obj.vt[j][0]).powi(2) + (obj.vt[i][1] - obj.vt[j][1]).powi(2)).sqrt();
            assert!(l3 > 0.0, "{what}: a degenerate edge");
            let rel = (l2 - l3) / l3;
            let bound = 8.0 / 3.0 * (delta / l3).powi(2) * 1.01 + 1e-9;
            assert!(rel >= -1e-9 && rel <= bound, "{what}: an edge of {l3} is {l2} in the texture ({rel:e}, bound {bound:e})");
            worst = worst.max(rel);
        }
    }
    assert!(worst < 1e-2, "{what}: texture edges up to {worst:e} longer");
    // unit normals, the triangles counter-clockwise about them
    for (k, t) in obj.tris.iter().enumerate() {
        let g = cross(sub(obj.v[t[1]], obj.v[t[0]]), sub(obj.v[t[2]], obj.v[t[0]]));
        for &i in t {
            assert!((norm(obj.vn[i]) - 1.0).abs() < 1e-12, "{what}: normal {:?}", obj.vn[i]);
            assert!(dot(g, obj.vn[i]) > 0.0, "{what}: triangle {k} turns against its normals");
        }
    }
    // the GLB holds the same triangles (f32 positions, as pygltflib reads them)
    let g = common::run_checker("glb_check.py", &out.join("surface.glb"));
    assert_eq!(g["positions"].as_u64().unwrap() as usize, obj.v.len(), "{what}: {g}");
    assert_eq!(g["triangles"].as_u64().unwrap() as usize, obj.tris.len(), "{what}: {g}");
    let (ga, guv) = (g["area_3d"].as_f64().unwrap(), g["area_uv"].as_f64().unwrap());
    assert!((ga - a).abs() <= 1e-5 * a && (guv - uva).abs() <= 1e-5 * uva, "{what}: GLB areas {ga} / {guv} vs OBJ {a} / {uva}");
    // the files' sizes follow from the counts: at most 32 bytes a vertex and 12 a
    // triangle in the GLB (plus its JSON), and the OBJ's text lines
    let glb_size = std::fs::metadata(out.join("surface.glb")).unwrap().len() as usize;
    assert!(glb_size <= 32 * obj.v.len() + 12 * obj.tris.len() + 4096, "{what}: surface.glb of {glb_size} bytes");
    let obj_size = std::fs::metadata(out.join("surface.obj")).unwrap().len() as usize;
    assert!(obj_size <= 200 * obj.v.len() + 60 * obj.tris.len() + 64 * parts.len() + 64, "{what}: surface.obj of {obj_size} bytes");
    obj
}

#[test]
fn a_cone_is_tessellated_by_its_rulings_whatever_its_sampling() {
    // the made cone (2821 samples) and the same cone sampled 300 × 300: a few hundred
    // vertices each, about the same number, set by the chord tolerance
    let (_d, out, r) = fit(&fixture("made/cone.obj"), &[]);
    let obj = check_tessellation("made/cone.obj", &out, &r, usize::MAX, true);
    assert!(obj.v.len() <= 800 && obj.v.len() * 5 <= 2821, "made/cone.obj: {} vertices", obj.v.len());
    let dir = tempfile::tempdir().unwrap();
    let dense = dir.path().join("cone_300.obj");
    let th = 20f64.to_radians();
    common::write_grid_obj(&dense, 299, 299, |u, v| {
        let x = 40.0 + 60.0 * u;
        let phi = -1.5 + 3.0 * v;
        [x, x * th.tan() * phi.cos(), x * th.tan() * phi.sin()]
    });
    let (_d2, out2, r2) = fit(&dense, &[]);
    let obj2 = check_tessellation("cone 300 × 300", &out2, &r2, usize::MAX, true);
    assert!(obj2.v.len() <= 800, "cone 300 × 300: {} vertices for 90000 samples", obj2.v.len());
    let (n1, n2) = (obj.v.len() as f64, obj2.v.len() as f64);
    assert!(n2 <= 2.0 * n1 && n1 <= 2.0 * n2, "vertices {n1} vs {n2}: the sampling decides");
    // a cone of radius 14.6 to 36.4 over 3 rad within δ: about 3 √(r / 8δ) strips at
    // the outer rim, two vertices each, and the rims' own points at the chord
    // tolerance, as many again on the outer rim and 3 √(14.6 / 8δ) on the inner one
    let delta = num(&r2, "tolerance") / 4.0;
    let (outer, inner) = (3.0 * (36.4f64 / (8.0 * delta)).sqrt(), 3.0 * (14.6f64 / (8.0 * delta)).sqrt());
    let bound = 2.0 * (1.5 * outer + 40.0) + 1.5 * (outer + inner);
    assert!(n2 <= bound, "{n2} vertices for about {outer} strips (bound {bound})");
    for f in ["surface.glb", "surface.obj"] {
        let size = std::fs::metadata(out2.join(f)).unwrap().len();
        assert!(size < 100_000, "{f}: {size} bytes for the 90000-sample cone");
    }
}

#[test]
fn a_cylinder_is_tessellated_by_its_rulings() {
    let (_d, out, r) = fit(&fixture("made/cylinder.obj"), &[]);
    let obj = check_tessellation("made/cylinder.obj", &out, &r, usize::MAX, true);
    assert!(obj.v.len() <= 400 && obj.v.len() * 5 <= 3116, "made/cylinder.obj: {} vertices", obj.v.len());
    // unrolls to 2π·20·(150/360) × 80
    let flat = 2.0 * std::f64::consts::PI * 20.0 * 150.0 / 360.0 * 80.0;
    assert!((obj.uv_area() - flat).abs() <= 1e-3 * flat, "texture area {} vs {flat}", obj.uv_area());
}

#[test]
fn a_curved_face_with_a_hole_keeps_the_hole() {
    // a cylinder sector (r = 20, 90°, length 80) with a round hole of radius 8 (on
    // the developed surface) in the middle: one curved segment with a hole
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("holed_cylinder.obj");
    let (n, m) = (120usize, 100usize);
    let (len, r, arc) = (80.0, 20.0, 90f64.to_radians());
    let at = |i: usize, j: usize| {
        let (x, phi) = (len * i as f64 / n as f64, arc * (j as f64 / m as f64 - 0.5));
        [x, r * phi.sin(), -r * phi.cos()]
    };
    let flat = |i: f64, j: f64| [len * i / n as f64 - 40.0, r * arc * (j / m as f64 - 0.5)];
    let mut s = String::new();
    for i in 0..=n {
        for j in 0..=m {
            let p = at(i, j);
            s.push_str(&format!("v {:e} {:e} {:e}\n", p[0], p[1], p[2]));
        }
    }
    let id = |i: usize, j: usize| i * (m + 1) + j + 1;
    for i in 0..n {
        for j in 0..m {
            let c = flat(i as f64 + 0.5, j as f64 + 0.5);
            if c[0].hypot(c[1]) < 8.0 {
                continue;
            }
            s.push_str(&format!("f {} {} {}\nf {} {} {}\n", id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j), id(i + 1, j + 1), id(i, j + 1)));
        }
    }
    std::fs::write(&input, s).unwrap();
    let (_d, out, rep) = fit(&input, &[]);
    let obj = check_tessellation("holed cylinder", &out, &rep, usize::MAX, false);
    let parts: std::collections::BTreeSet<&String> = obj.part.iter().collect();
    assert_eq!(parts.len(), 1, "{parts:?}");
    assert_eq!(obj.loops_of(parts.iter().next().unwrap()), 2, "the outline and the hole");
    // no triangle over the hole: their centroids, developed, lie outside its circle
    // (the texture is the development up to a rigid motion: the hole's centre is the
    // middle of the texture's bounding box)
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for uv in &obj.vt {
        for k in 0..2 {
            lo[k] = lo[k].min(uv[k]);
            hi[k] = hi[k].max(uv[k]);
        }
    }
    let mid = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
    for t in &obj.tris {
        let c = t.iter().fold([0.0; 2], |c, &i| [c[0] + obj.vt[i][0] / 3.0, c[1] + obj.vt[i][1] / 3.0]);
        let d = (c[0] - mid[0]).hypot(c[1] - mid[1]);
        assert!(d > 7.0, "a triangle at {d} from the hole's centre");
    }
    // far fewer vertices than the 12000 samples, the hole's circle at the chord
    // tolerance included
    assert!(obj.v.len() < 1500, "{} vertices", obj.v.len());
}

#[test]
fn cad_faces_are_tessellated_from_their_fits_not_from_the_samples() {
    // featuretype.STEP: 139 faces, planes with round holes and narrow curved strips; the
    // samples' tessellation was 54 MB of OBJ
    let (_d, out, r) = fit(&fixture("step/featuretype.STEP"), &[]);
    let obj = check_tessellation("featuretype.STEP", &out, &r, 1500, true);
    let samples: u64 = r["segments"].as_array().unwrap().iter().filter_map(|s| s["samples"].as_u64()).sum();
    assert!((obj.v.len() as u64) * 10 <= samples, "{} vertices for {samples} samples", obj.v.len());
    for (f, cap) in [("surface.obj", 4_000_000), ("surface.glb", 1_000_000)] {
        let size = std::fs::metadata(out.join(f)).unwrap().len();
        assert!(size < cap, "{f}: {size} bytes");
    }
}
