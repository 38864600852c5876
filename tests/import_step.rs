//! STEP import: surface kinds, sampling accuracy, placements, units and bad input.
//!
//! Reference values marked "OpenCASCADE" were obtained by reading the same files with
//! OpenCASCADE 7 (`STEPControl_Reader`, `BRepBndLib`, `BRepGProp`, via
//! `scripts/occ_check.py`), an independent STEP reader.
mod common;

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use torse::geom::{cross, dot, norm, sub};
use torse::io::step_in::{read_step, read_step_bytes, CadFace, CadModel, StepLimits, StepReadOptions, SurfaceKind};
use torse::mesh::LengthUnit;
use torse::Error;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/step").join(name)
}

fn read(name: &str) -> CadModel {
    match read_step(&fixture(name), &StepReadOptions::default()) {
        Ok(m) => m,
        Err(e) => panic!("{name}: {e}"),
    }
}

/// The total face area OpenCASCADE measures of a fixture (`scripts/occ_check.py`,
/// at test time), in the unit torse reads the file in (the file's, or millimetres
/// for a centimetre file).
fn occ_area(name: &str) -> f64 {
    // (third-party files may break the schema in small ways OpenCASCADE flags, a
    // description that is not a string, an unresolved reference: its verdict may be
    // "not ok", but it reads and measures the faces)
    let (_, r) = common::run_script("occ_check.py", &[&fixture(name)]);
    assert_eq!(r["readable"], true, "{name}: {r}");
    assert!(r["roots_transferred"].as_u64().unwrap_or(0) > 0, "{name}: OpenCASCADE transferred nothing: {r}");
    let a = r["total_area"].as_f64().unwrap_or_else(|| panic!("{name}: no total_area: {r}"));
    match r["unit"].as_str() {
        Some("cm") => a * 100.0,
        _ => a,
    }
}

fn read_err(path: &Path, opts: &StepReadOptions) -> String {
    match read_step(path, opts) {
        Ok(m) => panic!("{}: expected an error, got {} faces", path.display(), m.faces.len()),
        Err(e) => {
            assert!(matches!(e, Error::Input { .. }), "not an Input error: {e:?}");
            e.to_string()
        }
    }
}

/// Distance of `p` from the line through `o` with unit direction `d`.
fn axis_distance(p: [f64; 3], o: [f64; 3], d: [f64; 3]) -> f64 {
    let v = sub(p, o);
    norm(cross(v, d))
}

fn count_kind(m: &CadModel, pred: fn(&SurfaceKind) -> bool) -> usize {
    m.faces.iter().filter(|f| pred(&f.kind)).count()
}
fn is_plane(k: &SurfaceKind) -> bool {
    matches!(k, SurfaceKind::Plane { .. })
}
fn is_cylinder(k: &SurfaceKind) -> bool {
    matches!(k, SurfaceKind::Cylinder { .. })
}

/// Largest gap between consecutive distinct values of the first parameter.
fn max_u_step(f: &CadFace) -> f64 {
    let mut us: Vec<f64> = f.samples.uv.iter().map(|p| p[0]).collect();
    us.sort_by(f64::total_cmp);
    us.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    us.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max)
}

/// Largest span of the first surface parameter over one triangle's corners: the
/// angular width of the widest triangle on a cylinder or cone (its chord error bound).
fn max_triangle_u_span(f: &CadFace) -> f64 {
    f.samples
        .triangles
        .iter()
        .map(|t| {
            let us = t.map(|v| f.samples.uv[v as usize][0]);
            us.iter().copied().fold(f64::NEG_INFINITY, f64::max) - us.iter().copied().fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

/// Distance from a sample point to the face's surface, for the analytic kinds.
fn surface_distance(k: &SurfaceKind, p: [f64; 3]) -> Option<f64> {
    match k {
        SurfaceKind::Plane { origin, normal } => Some(dot(sub(p, *origin), *normal).abs()),
        SurfaceKind::Cylinder { origin, axis, radius } => Some((axis_distance(p, *origin, *axis) - radius).abs()),
        SurfaceKind::Cone { origin, axis, radius, semi_angle } => {
            let z = dot(sub(p, *origin), *axis);
            let rho = axis_distance(p, *origin, *axis);
            Some(((rho - (radius + z * semi_angle.tan())) * semi_angle.cos()).abs())
        }
        SurfaceKind::Sphere { center, radius } => Some((norm(sub(p, *center)) - radius).abs()),
        SurfaceKind::Torus { center, axis, major_radius, minor_radius } => {
            let z = dot(sub(p, *center), *axis);
            let rho = axis_distance(p, *center, *axis);
            Some(((rho - major_radius).hypot(z) - minor_radius).abs())
        }
        _ => None,
    }
}

/// Checks every face of a model: valid indices, unit normals, triangles wound with
/// the normals, points on the analytic surface, symmetric neighbours.
fn check_consistency(name: &str, m: &CadModel) {
    let (lo, hi) = match m.bbox() {
        Some(b) => b,
        None => panic!("{name}: empty model"),
    };
    let size = norm(sub(hi, lo));
    for (i, f) in m.faces.iter().enumerate() {
        let s = &f.samples;
        assert_eq!(s.points.len(), s.normals.len(), "{name} {}", f.id);
        assert_eq!(s.points.len(), s.uv.len(), "{name} {}", f.id);
        assert!(!s.triangles.is_empty(), "{name} {}: no triangles", f.id);
        for n in &s.normals {
            assert!((norm(*n) - 1.0).abs() < 1e-9, "{name} {}: normal {n:?} is not unit", f.id);
        }
        for t in &s.triangles {
            for &k in t {
                assert!((k as usize) < s.points.len(), "{name} {}: bad index", f.id);
            }
            let (a, b, c) = (s.points[t[0] as usize], s.points[t[1] as usize], s.points[t[2] as usize]);
            let tn = cross(sub(b, a), sub(c, a));
            let sn = [
                s.normals[t[0] as usize][0] + s.normals[t[1] as usize][0] + s.normals[t[2] as usize][0],
                s.normals[t[0] as usize][1] + s.normals[t[1] as usize][1] + s.normals[t[2] as usize][1],
                s.normals[t[0] as usize][2] + s.normals[t[1] as usize][2] + s.normals[t[2] as usize][2],
            ];
            assert!(dot(tn, sn) >= 0.0, "{name} {}: triangle wound against the normals", f.id);
        }
        // samples are evaluated on the surface; boundary points come from the edge
        // curves, which a CAD system only keeps within its tolerance of the surface
        // (sliced_cylinder.step: 0.01 cm)
        for p in &s.points {
            if let Some(d) = surface_distance(&f.kind, *p) {
                assert!(d <= 1e-9 * size.max(1.0), "{name} {} ({:?}): sample {p:?} is {d} off the surface", f.id, f.kind);
            }
        }
        for p in f.boundary.iter().flatten() {
            if let Some(d) = surface_distance(&f.kind, *p) {
                assert!(d <= 1e-4 * size.max(1.0), "{name} {} ({:?}): boundary point {p:?} is {d} off the surface", f.id, f.kind);
            }
        }
        if let SurfaceKind::Plane { normal, .. } = f.kind {
            for n in &s.normals {
                assert!(dot(*n, normal) > 1.0 - 1e-9, "{name} {}: plane normal not oriented as the face", f.id);
            }
        }
        for &j in &f.neighbours {
            assert_ne!(i, j);
            assert!(m.faces[j].neighbours.contains(&i), "{name}: neighbours of {} and {} are not symmetric", f.id, m.faces[j].id);
            assert_eq!(m.faces[j].solid, f.solid);
        }
    }
}

/// Signed volume enclosed by the triangles of one solid (positive when they face outwards).
fn signed_volume(m: &CadModel, solid: usize) -> f64 {
    let mut v = 0.0;
    for f in m.faces.iter().filter(|f| f.solid == solid) {
        for t in &f.samples.triangles {
            let (a, b, c) = (f.samples.points[t[0] as usize], f.samples.points[t[1] as usize], f.samples.points[t[2] as usize]);
            v += dot(a, cross(b, c)) / 6.0;
        }
    }
    v
}

fn total_area(m: &CadModel) -> f64 {
    m.faces.iter().map(|f| f.samples.area()).sum()
}

const ALL_READABLE: &[&str] = &[
    "occt-cylinder.step",
    "occt-cone.step",
    "occt-sphere.step",
    "occt-torus.step",
    "featuretype.STEP",
    "box_sides.STEP",
    "base_interface_AP203.STEP",
    "sheet-metal-bracket.step",
    "pipe-with-bend.step",
    "sliced_cylinder.step",
    "revolved_sphere.step",
    "offset_surface.step",
    "metre_cylinder.step",
    "bspline_cylinder.step",
    "bspline_cylinder_noseam.step",
    "cone_degrees.step",
    "mapped_assembly.step",
    "occ_pointed_cone.step",
    "occ_hemisphere.step",
    "occ_sphere_lune.step",
    "occ_extrusion.step",
    "occ_revolution.step",
];

/// Fixtures that are single open faces (no enclosed volume).
const OPEN_FACES: &[&str] = &["occ_extrusion.step", "occ_revolution.step"];

#[test]
fn every_fixture_is_consistent_and_outward() {
    for name in ALL_READABLE {
        let m = read(name);
        check_consistency(name, &m);
        let solids = m.faces.iter().map(|f| f.solid).max().map_or(0, |s| s + 1);
        for s in 0..solids {
            if !OPEN_FACES.contains(name) {
                assert!(signed_volume(&m, s) > 0.0, "{name}: solid {s} is not oriented outwards");
            }
        }
        assert!(m.notes.iter().any(|n| n.contains("sampling: the triangles cover")), "{name}: no coverage note");
    }
}

/// Gap 1 of truck-stepio: faces must never disappear. Without instancing, the faces
/// returned are exactly the ADVANCED_FACE instances of the file.
#[test]
fn no_face_is_dropped() {
    for name in ALL_READABLE {
        if *name == "box_sides.STEP" || *name == "mapped_assembly.step" {
            continue; // assemblies place parts more than once
        }
        let text = match std::fs::read_to_string(fixture(name)) {
            Ok(t) => t,
            Err(e) => panic!("{name}: {e}"),
        };
        let in_file = text.matches("ADVANCED_FACE").count();
        let m = read(name);
        assert_eq!(m.faces.len(), in_file, "{name}");
        let mut ids: Vec<&str> = m.faces.iter().map(|f| f.id.as_str()).collect();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), in_file, "{name}: face ids not distinct");
    }
}

#[test]
fn occt_cylinder() {
    let m = read("occt-cylinder.step");
    assert_eq!(m.unit, LengthUnit::Millimetre);
    assert_eq!(m.faces.len(), 3);
    assert_eq!(count_kind(&m, is_plane), 2);
    let cyl: Vec<&CadFace> = m.faces.iter().filter(|f| is_cylinder(&f.kind)).collect();
    assert_eq!(cyl.len(), 1);
    let c = cyl[0];
    let SurfaceKind::Cylinder { origin, axis, radius } = c.kind else { unreachable!() };
    assert!((radius - 2.0).abs() < 1e-12, "radius {radius}");
    assert!((dot(axis, [0.0, 0.0, 1.0]).abs() - 1.0).abs() < 1e-12);
    // The triangles are inscribed in the cylinder: over an angular width Δ a chord
    // spans r·2 sin(Δ/2) instead of r·Δ, so the sampled area lies in
    // [A·(1 − Δ²/24), A] with A = 2π·r·h and Δ the widest triangle's (the triangles
    // tile the whole face).
    let exact = 2.0 * PI * 2.0 * 10.0;
    let du = max_triangle_u_span(c);
    assert!(max_u_step(c) <= du);
    let area = c.samples.area();
    assert!(du > 0.0 && du < 0.2, "angular step {du}");
    let lower = exact * (1.0 - du * du / 24.0) - 1e-9;
    assert!(area <= exact + 1e-9 && area >= lower, "area {area} outside [{lower}, {exact}] (Δ = {du})");
    for (p, n) in c.samples.points.iter().zip(&c.samples.normals) {
        assert!((norm(*n) - 1.0).abs() < 1e-12);
        assert!(dot(*n, axis).abs() < 1e-12, "normal {n:?} not perpendicular to the axis");
        // outwards: along the radial direction of the point
        let v = sub(*p, origin);
        let radial = sub(v, [axis[0] * dot(v, axis), axis[1] * dot(v, axis), axis[2] * dot(v, axis)]);
        assert!(dot(radial, *n) > 0.0);
        assert!((axis_distance(*p, origin, axis) - 2.0).abs() < 1e-12);
    }
    assert!(c.samples.points.len() >= 1500 && c.samples.points.len() <= 4000, "{} samples", c.samples.points.len());
    // the two discs: 4π each; the grid loses only slivers at the rim
    for f in m.faces.iter().filter(|f| is_plane(&f.kind)) {
        let a = f.samples.area();
        assert!(a <= 4.0 * PI * (1.0 + 1e-9) && a > 0.97 * 4.0 * PI, "disc area {a}");
        assert_eq!(f.neighbours.len(), 1);
    }
    assert_eq!(c.neighbours.len(), 2);
    assert_eq!(c.boundary.len(), 1);
}

#[test]
fn occt_cone() {
    let m = read("occt-cone.step");
    assert_eq!(m.faces.len(), 3);
    let cones: Vec<&CadFace> = m.faces.iter().filter(|f| matches!(f.kind, SurfaceKind::Cone { .. })).collect();
    assert_eq!(cones.len(), 1);
    let SurfaceKind::Cone { radius, semi_angle, .. } = cones[0].kind else { unreachable!() };
    assert!((semi_angle - 0.19740).abs() < 1e-5, "semi-angle {semi_angle}");
    assert!((radius - 2.0).abs() < 1e-12);
    // lateral area of the frustum r 2 → 4, h 10: π (r1 + r2) · slant height. A
    // triangle spanning Δ between rulings is part of a planar trapezoid whose parallel sides are
    // chords (factor sin(Δ/2)/(Δ/2) ≥ 1 − Δ²/24) and whose height is the slant height
    // shortened by at most a factor 1 − sin²α·Δ²/8.
    let exact = PI * 6.0 * (100.0f64 + 4.0).sqrt();
    let du = max_triangle_u_span(cones[0]);
    let area = cones[0].samples.area();
    let bound = du * du / 24.0 + semi_angle.sin().powi(2) * du * du / 8.0;
    assert!(area <= exact + 1e-9 && area >= exact * (1.0 - bound) - 1e-9, "area {area} vs {exact} (Δ = {du})");
    // the same cone with its semi-angle written in degrees
    let d = read("cone_degrees.step");
    let Some(SurfaceKind::Cone { semi_angle: deg_read, .. }) = d.faces.iter().map(|f| f.kind.clone()).find(|k| matches!(k, SurfaceKind::Cone { .. })) else {
        panic!("no cone in cone_degrees.step")
    };
    assert!((deg_read - 0.2f64.atan()).abs() < 1e-12, "{deg_read}");
}

#[test]
fn featuretype_has_one_ruled_bspline() {
    let m = read("featuretype.STEP");
    assert_eq!(m.unit, LengthUnit::Inch);
    assert_eq!(m.faces.len(), 96);
    assert_eq!(count_kind(&m, is_plane), 49);
    assert_eq!(count_kind(&m, is_cylinder), 46);
    let bs: Vec<&CadFace> = m.faces.iter().filter(|f| matches!(f.kind, SurfaceKind::BSpline { .. })).collect();
    assert_eq!(bs.len(), 1);
    let SurfaceKind::BSpline { degree_u, degree_v, ruled_direction, .. } = bs[0].kind else { unreachable!() };
    assert!((degree_u, degree_v) == (3, 1) || (degree_u, degree_v) == (1, 3), "degrees {degree_u} {degree_v}");
    assert_eq!(ruled_direction, Some(if degree_u == 1 { 0 } else { 1 }));
    // the face is a spline profile extruded 0.1875 in along z: its samples span that
    // height and its normals are horizontal
    let zs: Vec<f64> = bs[0].samples.points.iter().map(|p| p[2]).collect();
    let (zlo, zhi) = zs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &z| (l.min(z), h.max(z)));
    assert!((zhi - zlo - 0.1875).abs() < 1e-9, "height {}", zhi - zlo);
    for n in &bs[0].samples.normals {
        assert!(n[2].abs() < 1e-9, "normal {n:?}");
    }
    assert!(bs[0].samples.points.len() > 1000);
    // total area: OpenCASCADE's (53.837 in²), less the chords of the curved edges
    let (a, occ) = (total_area(&m), occ_area("featuretype.STEP"));
    assert!((a - occ).abs() <= 1e-3 * occ, "area {a} vs OpenCASCADE's {occ}");
}

#[test]
fn box_sides_assembly_placements() {
    let m = read("box_sides.STEP");
    assert_eq!(m.unit, LengthUnit::Inch);
    // 6 parts (310 ADVANCED_FACEs) placed by 10 NEXT_ASSEMBLY_USAGE_OCCURRENCEs:
    // 417 faces in 10 occurrences (OpenCASCADE: 417 faces, 10 solids)
    let mut ids: Vec<&str> = m.faces.iter().map(|f| f.id.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), 310);
    assert_eq!(m.faces.len(), 417);
    let solids = m.faces.iter().map(|f| f.solid).max().map_or(0, |s| s + 1);
    assert_eq!(solids, 10);
    assert_eq!(count_kind(&m, is_plane), 390);
    assert_eq!(count_kind(&m, is_cylinder), 27);
    // bounding box of the placed assembly, from OpenCASCADE (mm / 25.4)
    let Some((lo, hi)) = m.bbox() else { panic!("empty") };
    let occ_lo = [-18.44637 / 25.4, 46.71843 / 25.4, 112.56542 / 25.4];
    let occ_hi = [165.70363 / 25.4, 161.01843 / 25.4, 207.81542 / 25.4];
    for k in 0..3 {
        assert!((lo[k] - occ_lo[k]).abs() < 1e-4, "min {lo:?} vs {occ_lo:?}");
        assert!((hi[k] - occ_hi[k]).abs() < 1e-4, "max {hi:?} vs {occ_hi:?}");
    }
    // the occurrences are spread out, not stacked at the origin
    let mut centres: Vec<[f64; 3]> = Vec::new();
    for s in 0..solids {
        let pts: Vec<[f64; 3]> = m.faces.iter().filter(|f| f.solid == s).flat_map(|f| f.samples.points.iter().copied()).collect();
        let n = pts.len() as f64;
        centres.push([pts.iter().map(|p| p[0]).sum::<f64>() / n, pts.iter().map(|p| p[1]).sum::<f64>() / n, pts.iter().map(|p| p[2]).sum::<f64>() / n]);
    }
    for i in 0..centres.len() {
        for j in 0..i {
            assert!(norm(sub(centres[i], centres[j])) > 0.05, "occurrences {i} and {j} coincide");
        }
    }
    // total area: OpenCASCADE's (293.77 in²), up to the chords of the curved edges
    // (a hole's chords add area, an outline's take it away)
    let (a, occ) = (total_area(&m), occ_area("box_sides.STEP"));
    assert!((a - occ).abs() <= 1e-3 * occ, "area {a} vs OpenCASCADE's {occ}");
}

#[test]
fn bracket_in_metres() {
    let m = read("sheet-metal-bracket.step");
    assert_eq!(m.unit, LengthUnit::Metre);
    assert_eq!(m.faces.len(), 42);
    assert_eq!(count_kind(&m, is_plane), 26);
    assert_eq!(count_kind(&m, is_cylinder), 16);
    assert_eq!(m.faces.iter().map(|f| f.solid).max(), Some(2));
    // coordinates stay in metres: the bracket is about 0.23 m long
    let Some((lo, hi)) = m.bbox() else { panic!("empty") };
    let d = norm(sub(hi, lo));
    assert!(d > 0.1 && d < 1.0, "diagonal {d}");
    // bends of radius 0.08 in (0.002032 m) plus the 0.090 in stock
    assert!(m.faces.iter().any(|f| matches!(f.kind, SurfaceKind::Cylinder { radius, .. } if (radius - 0.002032).abs() < 1e-9)));
    // OpenCASCADE's area (0.097989 m²)
    let (a, occ) = (total_area(&m), occ_area("sheet-metal-bracket.step"));
    assert!(a <= occ * (1.0 + 1e-6) && a > 0.98 * occ, "area {a} vs OpenCASCADE's {occ}");
}

#[test]
fn metre_fixture_keeps_its_unit() {
    let m = read("metre_cylinder.step");
    assert_eq!(m.unit, LengthUnit::Metre);
    let Some(SurfaceKind::Cylinder { radius, .. }) = m.faces.iter().map(|f| f.kind.clone()).find(is_cylinder) else { panic!("no cylinder") };
    assert!((radius - 0.02).abs() < 1e-15, "radius {radius} (must not be scaled)");
    let Some((_, hi)) = m.bbox() else { panic!("empty") };
    assert!((hi[2] - 0.1).abs() < 1e-12);
}

#[test]
fn centimetre_file_is_converted_to_millimetres() {
    let m = read("sliced_cylinder.step");
    assert_eq!(m.unit, LengthUnit::Millimetre);
    assert!(m.notes.iter().any(|n| n.contains("centimetre")), "{:?}", m.notes);
    assert_eq!(m.faces.len(), 5);
    assert_eq!(count_kind(&m, is_cylinder), 2);
    assert_eq!(count_kind(&m, is_plane), 3);
    for f in &m.faces {
        if let SurfaceKind::Cylinder { radius, .. } = f.kind {
            assert!((radius - 100.0).abs() < 1e-3, "radius {radius} mm");
        }
    }
    // OpenCASCADE's area (899.05 cm², read here in mm²)
    let (a, occ) = (total_area(&m), occ_area("sliced_cylinder.step"));
    assert!(a <= occ * (1.0 + 1e-6) && a > 0.97 * occ, "area {a} vs OpenCASCADE's {occ}");
}

#[test]
fn sphere_and_torus_kinds() {
    for name in ["occt-sphere.step", "revolved_sphere.step"] {
        let m = read(name);
        assert_eq!(m.faces.len(), 1);
        let SurfaceKind::Sphere { radius, .. } = m.faces[0].kind else { panic!("{name}: {:?}", m.faces[0].kind) };
        assert!((radius - 5.0).abs() < 1e-12);
        let a = m.faces[0].samples.area();
        assert!(a < 4.0 * PI * 25.0 && a > 0.99 * 4.0 * PI * 25.0, "{name}: area {a}");
        assert!(m.faces[0].boundary.is_empty(), "a vertex loop is not a boundary curve");
    }
    let m = read("occt-torus.step");
    assert_eq!(m.faces.len(), 1);
    let SurfaceKind::Torus { major_radius, minor_radius, .. } = m.faces[0].kind else { panic!("{:?}", m.faces[0].kind) };
    assert!((major_radius - 10.0).abs() < 1e-12 && (minor_radius - 2.0).abs() < 1e-12);
    let a = m.faces[0].samples.area();
    let exact = 4.0 * PI * PI * 10.0 * 2.0;
    assert!(a < exact && a > 0.99 * exact, "torus area {a}");
}

#[test]
fn pipe_elbow_torus_faces() {
    let m = read("pipe-with-bend.step");
    assert_eq!(m.unit, LengthUnit::Metre);
    assert_eq!(m.faces.len(), 4);
    assert_eq!(count_kind(&m, |k| matches!(k, SurfaceKind::Torus { .. })), 2);
    assert_eq!(count_kind(&m, is_plane), 2);
    // each torus face is a quarter turn bounded by two meridian circles: the inside
    // must be the quarter, not the three-quarter complement
    for f in &m.faces {
        if let SurfaceKind::Torus { major_radius, minor_radius, .. } = f.kind {
            let quarter = 2.0 * PI * minor_radius * (PI / 2.0) * major_radius;
            let a = f.samples.area();
            assert!(a < quarter && a > 0.99 * quarter, "area {a} vs {quarter}");
            assert_eq!(f.boundary.len(), 2);
        }
    }
    // OpenCASCADE's area (3.1694 m²)
    let (a, occ) = (total_area(&m), occ_area("pipe-with-bend.step"));
    assert!(a <= occ * (1.0 + 1e-6) && a > 0.99 * occ, "area {a} vs OpenCASCADE's {occ}");
}

#[test]
fn base_interface_ap203() {
    let m = read("base_interface_AP203.STEP");
    assert_eq!(m.unit, LengthUnit::Inch);
    assert_eq!(m.faces.len(), 30);
    assert_eq!(count_kind(&m, is_plane), 8);
    assert_eq!(count_kind(&m, is_cylinder), 22);
    // OpenCASCADE's area (839.97 in²)
    let (a, occ) = (total_area(&m), occ_area("base_interface_AP203.STEP"));
    assert!(a <= occ * (1.0 + 1e-6) && a > 0.98 * occ, "area {a} vs OpenCASCADE's {occ}");
}

/// Gap 1: a face on an OFFSET_SURFACE is read (truck-stepio 0.3 drops it).
#[test]
fn offset_surface_face_is_read() {
    let m = read("offset_surface.step");
    assert_eq!(m.faces.len(), 3);
    // OFFSET_SURFACE of a cylinder r 1.5 at distance 0.5 is a cylinder r 2
    let lat: Vec<&CadFace> = m.faces.iter().filter(|f| is_cylinder(&f.kind)).collect();
    assert_eq!(lat.len(), 1);
    let SurfaceKind::Cylinder { origin, axis, radius } = lat[0].kind else { unreachable!() };
    assert!((radius - 2.0).abs() < 1e-12);
    for p in &lat[0].samples.points {
        assert!((axis_distance(*p, origin, axis) - 2.0).abs() < 1e-9);
    }
    let exact = 2.0 * PI * 2.0 * 10.0;
    let a = lat[0].samples.area();
    assert!(a <= exact && a > 0.999 * exact, "area {a}");
}

/// The same file through truck-stepio 0.3: the offset face is silently missing.
#[test]
fn truck_stepio_drops_the_offset_face() {
    use truck_stepio::r#in::{ruststep, Table};
    let text = match std::fs::read_to_string(fixture("offset_surface.step")) {
        Ok(t) => t,
        Err(e) => panic!("{e}"),
    };
    let exchange = match ruststep::parser::parse(&text) {
        Ok(x) => x,
        Err(e) => panic!("{e:?}"),
    };
    let table = Table::from_data_section(&exchange.data[0]);
    let faces: usize = table.shell.values().map(|s| table.to_compressed_shell(s).map_or(0, |c| c.faces.len())).sum();
    assert_eq!(faces, 2, "truck-stepio now reads the offset face: the workaround note in step_in can be revisited");
}

/// Gap 4: a closed rational B-spline cylinder is evaluated directly.
#[test]
fn closed_rational_bspline_cylinder() {
    for name in ["bspline_cylinder.step", "bspline_cylinder_noseam.step"] {
        let m = read(name);
        assert_eq!(m.faces.len(), 3);
        let bs: Vec<&CadFace> = m.faces.iter().filter(|f| matches!(f.kind, SurfaceKind::BSpline { .. })).collect();
        assert_eq!(bs.len(), 1, "{name}");
        assert_eq!(bs[0].kind, SurfaceKind::BSpline { degree_u: 2, degree_v: 1, rational: true, ruled_direction: Some(1) });
        for (p, n) in bs[0].samples.points.iter().zip(&bs[0].samples.normals) {
            let rho = p[0].hypot(p[1]);
            assert!((rho - 2.0).abs() < 1e-12, "{name}: point off the circle by {}", rho - 2.0);
            assert!(n[2].abs() < 1e-12 && (n[0] * p[0] + n[1] * p[1]) / rho > 1.0 - 1e-12, "{name}: normal {n:?} not radial");
        }
        // the u parameter is not the angle: bound the chord error by the widest
        // angle a triangle spans instead
        let angle = |v: u32| {
            let p = bs[0].samples.points[v as usize];
            p[1].atan2(p[0])
        };
        let step = bs[0]
            .samples
            .triangles
            .iter()
            .map(|t| {
                let a = t.map(angle);
                let d = |x: f64, y: f64| ((x - y).rem_euclid(2.0 * PI)).min((y - x).rem_euclid(2.0 * PI));
                d(a[0], a[1]).max(d(a[1], a[2])).max(d(a[0], a[2]))
            })
            .fold(0.0, f64::max);
        let exact = 2.0 * PI * 2.0 * 10.0;
        let a = bs[0].samples.area();
        assert!(a <= exact + 1e-9 && a >= exact * (1.0 - step * step / 24.0) - 1e-9, "{name}: area {a}, step {step}");
    }
    // a dense sampling stays bounded
    let opts = StepReadOptions { samples_per_face: 50_000, ..StepReadOptions::default() };
    let m = match read_step(&fixture("bspline_cylinder.step"), &opts) {
        Ok(m) => m,
        Err(e) => panic!("{e}"),
    };
    let n = m.faces[0].samples.points.len();
    assert!(n > 40_000 && n < 80_000, "{n} samples");
}

#[test]
fn mapped_item_placements() {
    let m = read("mapped_assembly.step");
    assert_eq!(m.faces.len(), 6);
    assert_eq!(m.faces.iter().map(|f| f.solid).max(), Some(1));
    // OpenCASCADE: bbox (0, -2, -2) – (102, 102, 10)
    let Some((lo, hi)) = m.bbox() else { panic!("empty") };
    for (a, b) in lo.iter().chain(&hi).zip([0.0, -2.0, -2.0, 102.0, 102.0, 10.0]) {
        assert!((a - b).abs() < 1e-9, "bbox {lo:?} {hi:?}");
    }
    let axes: Vec<[f64; 3]> = m.faces.iter().filter_map(|f| if let SurfaceKind::Cylinder { axis, .. } = f.kind { Some(axis) } else { None }).collect();
    assert_eq!(axes.len(), 2);
    assert!((axes[0][2].abs() - 1.0).abs() < 1e-12, "first occurrence keeps z: {:?}", axes[0]);
    assert!((axes[1][0].abs() - 1.0).abs() < 1e-12, "second occurrence turns z to x: {:?}", axes[1]);
}

#[test]
fn sampling_density_follows_the_option() {
    let path = fixture("occt-cylinder.step");
    let few = match read_step(&path, &StepReadOptions { samples_per_face: 200, ..StepReadOptions::default() }) {
        Ok(m) => m,
        Err(e) => panic!("{e}"),
    };
    let many = match read_step(&path, &StepReadOptions { samples_per_face: 8000, ..StepReadOptions::default() }) {
        Ok(m) => m,
        Err(e) => panic!("{e}"),
    };
    let mut curved = 0;
    for (a, b) in few.faces.iter().zip(&many.faces) {
        let (na, nb) = (a.samples.points.len(), b.samples.points.len());
        if matches!(a.kind, SurfaceKind::Plane { .. }) {
            // a plane is converted on its own edges: its grid stays small (its
            // edges' samples come on top), whatever the option
            assert_eq!(na, nb, "a plane's samples do not follow the option");
            assert!(na <= 400, "{na}");
            continue;
        }
        curved += 1;
        assert!((150..=600).contains(&na), "{na}");
        assert!((6000..=12000).contains(&nb), "{nb}");
    }
    assert_eq!(curved, 1, "the cylinder's side");
    // reading is deterministic
    assert_eq!(read("occt-cylinder.step"), read("occt-cylinder.step"));
}

// ---------------------------------------------------------------------------
// bad input

#[test]
fn truncated_file() {
    let e = read_err(&fixture("truncated.step"), &StepReadOptions::default());
    assert!(e.contains("truncated.step") && e.contains("#52") && e.contains("truncated"), "{e}");
}

#[test]
fn dangling_reference() {
    let e = read_err(&fixture("dangling_reference.step"), &StepReadOptions::default());
    assert!(e.contains("dangling_reference.step") && e.contains("#999") && e.contains("#22") && e.contains("dangling"), "{e}");
    // with skip_unreadable_faces the face is left out and named in the notes
    let opts = StepReadOptions { skip_unreadable_faces: true, ..StepReadOptions::default() };
    let m = match read_step(&fixture("dangling_reference.step"), &opts) {
        Ok(m) => m,
        Err(e) => panic!("{e}"),
    };
    assert_eq!(m.faces.len(), 2);
    assert!(m.notes.iter().any(|n| n.starts_with("skipped") && n.contains("#29") && n.contains("#999")), "{:?}", m.notes);
}

#[test]
fn reference_cycles() {
    let e = read_err(&fixture("reference_cycle.step"), &StepReadOptions::default());
    assert!(e.contains("reference_cycle.step") && e.contains("cycle") && e.contains("#21") && e.contains("#22"), "{e}");
    // a cycle of SURFACE_CURVEs (truck-stepio / ruststep overflow the stack on it)
    let text = match std::fs::read_to_string(fixture("reference_cycle.step")) {
        Ok(t) => t,
        Err(e) => panic!("{e}"),
    };
    let text = text
        .replace("#21 = TRIMMED_CURVE('',#22,(PARAMETER_VALUE(0.)),(PARAMETER_VALUE(1.)),.T.,.PARAMETER.);", "#21 = SURFACE_CURVE('',#22,(#22),.CURVE_3D.);")
        .replace("#22 = TRIMMED_CURVE('',#21,(PARAMETER_VALUE(0.)),(PARAMETER_VALUE(1.)),.T.,.PARAMETER.);", "#22 = SURFACE_CURVE('',#21,(#21),.CURVE_3D.);");
    assert!(text.contains("SURFACE_CURVE('',#22"));
    let r = read_step_bytes(text.as_bytes(), Path::new("surface_curve_cycle.step"), &StepReadOptions::default());
    let e = match r {
        Ok(_) => panic!("cycle accepted"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("surface_curve_cycle.step") && e.contains("cycle") && e.contains("#21"), "{e}");
}

#[test]
fn assembly_cycle() {
    // the mapped assembly, with the part mapping the assembly back into itself
    let text = match std::fs::read_to_string(fixture("mapped_assembly.step")) {
        Ok(t) => t,
        Err(e) => panic!("{e}"),
    };
    let asm_line = match text.lines().find(|l| l.contains("SHAPE_REPRESENTATION('assembly'")) {
        Some(l) => l.to_string(),
        None => panic!("no assembly representation"),
    };
    let asm_id = asm_line.split(' ').next().unwrap_or("");
    let part_line = match text.lines().find(|l| l.contains("ADVANCED_BREP_SHAPE_REPRESENTATION('cylinder'")) {
        Some(l) => l.to_string(),
        None => panic!("no part representation"),
    };
    let part_id = part_line.split(' ').next().unwrap_or("");
    // #900 maps the assembly into the part
    let cyc_part = part_line.replace("),#", ",#900),#");
    let extra = format!("#900 = MAPPED_ITEM('back',#901,#902);\n#901 = REPRESENTATION_MAP(#902,{asm_id});\n#902 = AXIS2_PLACEMENT_3D('',#903,$,$);\n#903 = CARTESIAN_POINT('',(0.,0.,0.));\nENDSEC;");
    let text = text.replace(&part_line, &cyc_part).replacen("ENDSEC;\nEND-ISO", &format!("{extra}\nEND-ISO"), 1);
    assert!(text.contains("#900),#"), "{part_id}");
    let e = match read_step_bytes(text.as_bytes(), Path::new("assembly_cycle.step"), &StepReadOptions::default()) {
        Ok(m) => panic!("cycle accepted: {} faces", m.faces.len()),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("assembly_cycle.step") && e.contains("cycl"), "{e}");
}

#[test]
fn garbage_empty_and_missing() {
    let dir = match tempfile::tempdir() {
        Ok(d) => d,
        Err(e) => panic!("{e}"),
    };
    let garbage = dir.path().join("garbage.step");
    let bytes: Vec<u8> = (0..4096u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8).collect();
    if let Err(e) = std::fs::write(&garbage, &bytes) {
        panic!("{e}");
    }
    let e = read_err(&garbage, &StepReadOptions::default());
    assert!(e.contains("garbage.step") && e.contains("not a STEP"), "{e}");

    let empty = dir.path().join("empty.step");
    if let Err(e) = std::fs::write(&empty, b"") {
        panic!("{e}");
    }
    let e = read_err(&empty, &StepReadOptions::default());
    assert!(e.contains("empty.step") && e.contains("empty"), "{e}");

    let e = read_err(&dir.path().join("missing.step"), &StepReadOptions::default());
    assert!(e.contains("missing.step") && e.contains("cannot open"), "{e}");

    // a valid file with no B-rep
    let nobrep = b"ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n#1 = CARTESIAN_POINT('',(0.,0.,0.));\nENDSEC;\nEND-ISO-10303-21;\n";
    let e = match read_step_bytes(nobrep, Path::new("points.step"), &StepReadOptions::default()) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("points.step") && e.contains("no B-rep"), "{e}");
}

#[test]
fn limits_are_enforced() {
    let path = fixture("occt-cylinder.step");
    let small = StepReadOptions { limits: StepLimits { max_file_bytes: 1000, ..StepLimits::default() }, ..StepReadOptions::default() };
    let e = read_err(&path, &small);
    assert!(e.contains("occt-cylinder.step") && e.contains("limit"), "{e}");
    let few = StepReadOptions { limits: StepLimits { max_entities: 50, ..StepLimits::default() }, ..StepReadOptions::default() };
    let e = read_err(&path, &few);
    assert!(e.contains("#") && e.contains("limit of 50"), "{e}");
    // deep nesting: bounded, named, no stack overflow
    let mut s = String::from("ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n#7 = CARTESIAN_POINT('',");
    s.push_str(&"(".repeat(200_000));
    let e = match read_step_bytes(s.as_bytes(), Path::new("deep.step"), &StepReadOptions::default()) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("deep.step") && e.contains("#7") && e.contains("nested"), "{e}");
    // deep reference chains: a long chain of offset surfaces stops at the depth limit
    let mut s = String::from("ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n");
    s.push_str("#1 = CARTESIAN_POINT('',(0.,0.,0.));\n#2 = AXIS2_PLACEMENT_3D('',#1,$,$);\n#3 = PLANE('',#2);\n");
    for i in 0..500 {
        s.push_str(&format!("#{} = OFFSET_SURFACE('',#{},0.1,.F.);\n", 10 + i, if i == 0 { 3 } else { 9 + i }));
    }
    s.push_str("#1000 = VERTEX_POINT('',#1);\n#1001 = VERTEX_LOOP('',#1000);\n#1002 = FACE_BOUND('',#1001,.T.);\n");
    s.push_str("#1003 = ADVANCED_FACE('',(#1002),#509,.T.);\n#1004 = OPEN_SHELL('',(#1003));\nENDSEC;\nEND-ISO-10303-21;\n");
    let e = match read_step_bytes(s.as_bytes(), Path::new("chain.step"), &StepReadOptions::default()) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("chain.step") && e.contains("#1003") && e.contains("deeper than the limit"), "{e}");
}

#[test]
fn unsupported_surface_names_face_and_entity() {
    let text = match std::fs::read_to_string(fixture("offset_surface.step")) {
        Ok(t) => t,
        Err(e) => panic!("{e}"),
    };
    let text = text.replace("OFFSET_SURFACE(", "SWEPT_DISK_SURFACE(");
    let e = match read_step_bytes(text.as_bytes(), Path::new("odd_surface.step"), &StepReadOptions::default()) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("odd_surface.step") && e.contains("face #34") && e.contains("SWEPT_DISK_SURFACE") && e.contains("not supported"), "{e}");
}

/// Mutated copies of valid files (truncated, entities deleted, references re-pointed,
/// numbers mangled) give `Ok` or a typed error, never a panic (which the reader would
/// report as an "internal error").
#[test]
fn mutated_files_never_panic() {
    let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move |n: usize| -> usize {
        seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        ((seed >> 33) as usize) % n.max(1)
    };
    let opts = StepReadOptions { samples_per_face: 100, ..StepReadOptions::default() };
    let mut outcomes = (0usize, 0usize);
    for name in ["occt-cylinder.step", "occt-cone.step", "bspline_cylinder.step", "mapped_assembly.step", "pipe-with-bend.step", "sliced_cylinder.step"] {
        let text = match std::fs::read_to_string(fixture(name)) {
            Ok(t) => t,
            Err(e) => panic!("{e}"),
        };
        let lines: Vec<&str> = text.lines().collect();
        for round in 0..60 {
            let mutated = match round % 4 {
                0 => text[..next(text.len())].to_string(),
                1 => {
                    // delete one entity line
                    let k = next(lines.len());
                    lines.iter().enumerate().filter(|&(i, _)| i != k).map(|(_, l)| *l).collect::<Vec<_>>().join("\n")
                }
                2 => {
                    // re-point one reference to another entity (possibly creating cycles)
                    let refs: Vec<usize> = text.match_indices('#').map(|(i, _)| i).collect();
                    let at = refs[next(refs.len())];
                    let end = text[at + 1..].find(|c: char| !c.is_ascii_digit()).map_or(text.len(), |e| at + 1 + e);
                    format!("{}#{}{}", &text[..at], 1 + next(lines.len()), &text[end..])
                }
                _ => {
                    // mangle a number
                    let digits: Vec<usize> = text.char_indices().filter(|(_, c)| c.is_ascii_digit()).map(|(i, _)| i).collect();
                    let at = digits[next(digits.len())];
                    let repl = ["-", "0", "9999999", "1.E308", "-0.", "."][next(6)];
                    format!("{}{}{}", &text[..at], repl, &text[at + 1..])
                }
            };
            match read_step_bytes(mutated.as_bytes(), Path::new(name), &opts) {
                Ok(_) => outcomes.0 += 1,
                Err(e) => {
                    let e = e.to_string();
                    assert!(!e.contains("internal error"), "{name} round {round}: {e}");
                    outcomes.1 += 1;
                }
            }
        }
    }
    assert!(outcomes.0 > 0 && outcomes.1 > 0, "{outcomes:?}");
}

/// Singular points: a cone apex and sphere poles reached by seam edges, as
/// OpenCASCADE writes them. Areas below the exact value by at most the grid's loss.
#[test]
fn apex_and_poles() {
    let m = read("occ_pointed_cone.step");
    assert_eq!(m.faces.len(), 2);
    let Some(cone) = m.faces.iter().find(|f| matches!(f.kind, SurfaceKind::Cone { .. })) else { panic!("no cone") };
    let SurfaceKind::Cone { radius, semi_angle, .. } = cone.kind else { unreachable!() };
    assert!((radius - 2.0).abs() < 1e-12 && (semi_angle - 0.4f64.atan()).abs() < 1e-9);
    let exact = PI * 2.0 * 29.0f64.sqrt();
    let a = cone.samples.area();
    assert!(a < exact && a > 0.995 * exact, "cone area {a} vs {exact}");

    let m = read("occ_hemisphere.step");
    let Some(cap) = m.faces.iter().find(|f| matches!(f.kind, SurfaceKind::Sphere { .. })) else { panic!("no sphere") };
    let exact = 2.0 * PI * 25.0;
    let a = cap.samples.area();
    assert!(a < exact && a > 0.995 * exact, "hemisphere area {a} vs {exact}");
    assert!(cap.samples.points.iter().all(|p| p[2] >= -1e-9), "samples below the equator");

    // a lune through both poles: a quarter of the sphere, not three quarters
    let m = read("occ_sphere_lune.step");
    assert_eq!(m.faces.len(), 3);
    let Some(lune) = m.faces.iter().find(|f| matches!(f.kind, SurfaceKind::Sphere { .. })) else { panic!("no sphere") };
    let exact = PI * 25.0;
    let a = lune.samples.area();
    assert!(a < exact && a > 0.99 * exact, "lune area {a} vs {exact}");
}

#[test]
fn swept_surfaces() {
    let m = read("occ_extrusion.step");
    assert_eq!(m.faces.len(), 1);
    let SurfaceKind::LinearExtrusion { direction } = m.faces[0].kind else { panic!("{:?}", m.faces[0].kind) };
    assert!((direction[2].abs() - 1.0).abs() < 1e-12);
    for n in &m.faces[0].samples.normals {
        assert!(n[2].abs() < 1e-9, "an extrusion along z has horizontal normals: {n:?}");
    }
    let (a, occ) = (m.faces[0].samples.area(), occ_area("occ_extrusion.step"));
    assert!(a < occ * (1.0 + 1e-6) && a > 0.995 * occ, "extrusion area {a} vs OpenCASCADE's {occ}");
    let m = read("occ_revolution.step");
    assert_eq!(m.faces.len(), 1);
    assert_eq!(m.faces[0].kind, SurfaceKind::Other("SURFACE_OF_REVOLUTION".to_string()));
    let (a, occ) = (m.faces[0].samples.area(), occ_area("occ_revolution.step"));
    assert!(a < occ * (1.0 + 1e-6) && a > 0.995 * occ, "revolution area {a} vs OpenCASCADE's {occ}");
}

#[test]
fn faces_are_sampled_up_to_their_edges() {
    // The samples' triangles reach every edge of every face: each face's sampled area
    // is OpenCASCADE's area of that face up to the chords of its curved edges (a
    // circle sampled at 96 points a turn encloses 7.1e-4 less than the circle; a
    // hole's chords add area). A grid alone left strips wherever an edge ran nearly
    // but not exactly along its columns: Rhino's sliced cylinder was sampled to 94 %
    // of its area, and faces of box_sides were 3.6 % short or 4.2 % over, the errors
    // cancelling in the total. Faces are compared by their sorted areas.
    for name in [
        "sliced_cylinder.step",
        "base_interface_AP203.STEP",
        "box_sides.STEP",
        "featuretype.STEP",
        "frustum_mm.step",
        "sheet-metal-bracket.step",
        "occ_l_bracket_bend_hole.step",
        "occ_tapered_plate.step",
        "drill_point.step",
        "pipe-with-bend.step",
    ] {
        let m = read(name);
        let (_, r) = common::run_script("occ_check.py", &[&fixture(name)]);
        let scale = if r["unit"] == "cm" { 100.0 } else { 1.0 };
        let mut occ: Vec<f64> = r["faces"].as_array().unwrap().iter().map(|f| f["area"].as_f64().unwrap() * scale).collect();
        let mut ours: Vec<f64> = m.faces.iter().map(|f| f.samples.area()).collect();
        assert_eq!(ours.len(), occ.len(), "{name}: {} faces, OpenCASCADE reads {}", ours.len(), occ.len());
        occ.sort_by(f64::total_cmp);
        ours.sort_by(f64::total_cmp);
        let total: f64 = occ.iter().sum();
        let worst = ours.iter().zip(&occ).map(|(a, b)| (a - b).abs() / (b + 1e-6 * total)).fold(0.0, f64::max);
        eprintln!("{name}: {} faces, worst relative area difference {worst:.3e}", ours.len());
        for (a, b) in ours.iter().zip(&occ) {
            assert!((a - b).abs() <= 2e-3 * b + 1e-6 * total, "{name}: a face sampled to {a}, OpenCASCADE's nearest is {b}");
        }
    }
}

/// A plane gets few samples (it is converted on its own edges), and they still cover
/// it: its triangles' area is the area of its boundary polygon, on long thin walls
/// (occ_zigzag: one grid cell across left 10 % of a side face bare), plates with
/// holes and assemblies; and at most a thousand grid points besides its edges'
/// (a thin diagonal face spans a large grid: the cap counts the points inside).
#[test]
fn planar_faces_are_covered_by_their_few_samples() {
    for name in ["occ_zigzag.step", "featuretype.STEP", "box_sides.STEP", "i_beam.step", "occ_plate_holes.step", "circular/pipe_oblique.step"] {
        let m = read(name);
        let mut planes = 0;
        for f in &m.faces {
            if !matches!(f.kind, SurfaceKind::Plane { .. }) {
                continue;
            }
            planes += 1;
            let polygon: f64 = f.boundary.iter().enumerate().map(|(i, l)| if i == 0 { 0.5 } else { -0.5 } * norm(torse::geom::newell_sum(l))).sum();
            let area = f.samples.area();
            assert!((area - polygon).abs() <= 1e-9 * polygon, "{name} {}: triangles {area} against the polygon's {polygon}", f.id);
            let on_edges: usize = f.boundary.iter().map(Vec::len).sum();
            assert!(f.samples.points.len() <= on_edges + 1000, "{name} {}: {} samples for {on_edges} edge points", f.id, f.samples.points.len());
        }
        assert!(planes > 0, "{name}");
    }
}
