use super::*;
use crate::cad::FaceSamples;
use crate::develop::{DevelopOptions, Development, Region};
use crate::mesh::LengthUnit;
use std::f64::consts::{FRAC_PI_2, PI};

/// A planar face over the polygon `corners` (counter-clockwise about `normal`),
/// sampled at its corners and centroid.
fn plane_face(id: &str, corners: &[[f64; 3]], normal: [f64; 3]) -> CadFace {
    let n = corners.len();
    let c = scale(corners.iter().fold([0.0; 3], add), 1.0 / n as f64);
    let mut points = corners.to_vec();
    points.push(c);
    let triangles = (0..n).map(|i| [n as u32, i as u32, ((i + 1) % n) as u32]).collect();
    CadFace {
        id: id.into(),
        solid: 0,
        kind: SurfaceKind::Plane { origin: corners[0], normal },
        samples: FaceSamples { normals: vec![normal; n + 1], uv: vec![[0.0; 2]; n + 1], points, triangles },
        boundary: vec![corners.to_vec()],
        neighbours: Vec::new(),
        ruled: None,
    }
}

/// A hexahedron from its 8 corners (bottom 0–3 counter-clockwise seen from above,
/// top 4–7 above them), faces with outward normals, all neighbours of each other
/// except the opposite face.
fn hexahedron(c: [[f64; 3]; 8]) -> CadModel {
    let quads: [([usize; 4], &str); 6] = [
        ([0, 3, 2, 1], "#bottom"),
        ([4, 5, 6, 7], "#top"),
        ([0, 1, 5, 4], "#front"),
        ([1, 2, 6, 5], "#right"),
        ([2, 3, 7, 6], "#back"),
        ([3, 0, 4, 7], "#left"),
    ];
    let mut faces: Vec<CadFace> = quads
        .iter()
        .map(|(q, id)| {
            let p: Vec<[f64; 3]> = q.iter().map(|&i| c[i]).collect();
            let nrm = unit(cross(sub(p[1], p[0]), sub(p[2], p[0]))).unwrap();
            plane_face(id, &p, nrm)
        })
        .collect();
    let opposite = [1, 0, 4, 5, 2, 3];
    for (i, f) in faces.iter_mut().enumerate() {
        f.neighbours = (0..6).filter(|&j| j != i && j != opposite[i]).collect();
    }
    CadModel { unit: LengthUnit::Millimetre, faces, notes: Vec::new(), validation: Vec::new(), edges: Vec::new() }
}

fn slab(a: f64, b: f64, t0: f64, t1: f64) -> CadModel {
    hexahedron([[0.0, 0.0, 0.0], [a, 0.0, 0.0], [a, b, 0.0], [0.0, b, 0.0], [0.0, 0.0, t0], [a, 0.0, t1], [a, b, t1], [0.0, b, t0]])
}

#[test]
fn a_plate_pairs_its_large_faces() {
    let m = slab(10.0, 8.0, 1.0, 1.0);
    let s = analyse_solid(&m, 0, &SheetOptions::default()).unwrap();
    assert!((s.thickness - 1.0).abs() < 1e-15, "{}", s.thickness);
    assert_eq!(s.flats.len(), 1);
    assert!(s.bends.is_empty());
    let skins: Vec<&str> = s.roles.iter().filter(|r| matches!(r.1, FaceRole::Skin(_))).map(|r| m.faces[r.0].id.as_str()).collect();
    assert_eq!(skins, vec!["#bottom", "#top"]);
    assert_eq!(s.roles.iter().filter(|r| r.1 == FaceRole::ThicknessEdge).count(), 4);
    // the flat's partner is the other skin face
    let f = &s.flats[0];
    assert_eq!(f.partners.len(), 1);
    assert_ne!(f.partners[0], f.face);
}

#[test]
fn a_tapered_plate_is_refused_with_its_thickness_range() {
    let m = slab(20.0, 10.0, 1.0, 2.0);
    match analyse_solid(&m, 0, &SheetOptions::default()) {
        Err(SheetError::NonConstantThickness { min, max, faces, .. }) => {
            // the corners of each face measured from the other face's plane: 2 at
            // the thick end, just under 1 at the thin end across the tilted plane
            assert!((max - 2.0).abs() < 1e-12, "{max}");
            assert!(min < 1.0 && min > 0.99, "{min}");
            assert!(faces.contains("#top") && faces.contains("#bottom"), "{faces}");
        }
        other => panic!("expected NonConstantThickness, got {other:?}"),
    }
}

#[test]
fn a_cube_is_not_a_sheet() {
    let m = slab(5.0, 5.0, 5.0, 5.0);
    match analyse_solid(&m, 0, &SheetOptions::default()) {
        Err(SheetError::NotThin { thickness, ratio, .. }) => {
            assert!((thickness - 5.0).abs() < 1e-12);
            assert!((ratio - 1.0).abs() < 1e-9, "{ratio}");
        }
        other => panic!("expected NotThin, got {other:?}"),
    }
}

#[test]
fn k_factor_out_of_range_is_refused() {
    let m = slab(10.0, 8.0, 1.0, 1.0);
    assert_eq!(analyse_solid(&m, 0, &SheetOptions::default().with_k_factor(1.5)), Err(SheetError::KFactor(1.5)));
    let s = analyse_solid(&m, 0, &SheetOptions::default()).unwrap();
    assert_eq!(NeutralSurface::build(&m, &s, -0.1), Err(SheetError::KFactor(-0.1)));
}

#[test]
fn neutral_plane_depth_follows_the_inner_skin() {
    let (k, t) = (0.33, 0.09);
    assert_eq!(neutral_depth(0, k, t), k * t);
    assert!((neutral_depth(1, k, t) - 0.67 * 0.09).abs() < 1e-17);
    // the plate's neutral plane lies K·T below skin 0 and keeps the outline
    let m = slab(10.0, 8.0, 1.0, 1.0);
    let s = analyse_solid(&m, 0, &SheetOptions::default()).unwrap();
    let ns = NeutralSurface::build(&m, &s, 0.25).unwrap();
    let NeutralPiece::Flat(_, pl) = &ns.pieces[0] else { panic!() };
    let skin0 = &m.faces[s.flats[0].face];
    let SurfaceKind::Plane { origin, normal } = skin0.kind else { panic!() };
    for (p, q) in pl.outline.iter().zip(&skin0.boundary[0]) {
        assert!((dot(normal, sub(p, origin)) + 0.25).abs() < 1e-15);
        let d = sub(p, q);
        assert!(norm(axpy(d, -dot(d, normal), normal)) < 1e-15);
    }
}

#[test]
fn radial_map_keeps_angle_and_axial_position() {
    let c = [1.0, -2.0, 0.5];
    let a = unit([1.0, 1.0, 1.0]).unwrap();
    let (u, _) = plane_frame(&a);
    let v = cross(a, u);
    for (th, x) in [(0.3, 0.0), (2.0, -1.5), (-1.2, 4.0)] {
        let (s, co) = f64::sin_cos(th);
        let p = add(add(c, scale(add(scale(u, co), scale(v, s)), 2.0)), scale(a, x));
        let q = map_radially(&p, &c, &a, 2.0 + 0.33 * 0.9);
        let d = sub(q, c);
        assert!((dot(d, a) - x).abs() < 1e-14);
        assert!((dot(d, v).atan2(dot(d, u)) - th).abs() < 1e-14);
        assert!((norm(radial(&q, &c, &a)) - (2.0 + 0.297)).abs() < 1e-14);
    }
}

#[test]
fn neutral_cylinder_develops_to_its_arc_length() {
    for (r, t0, t1) in [(2.0 + 0.5 * 1.5, -FRAC_PI_2 / 2.0, FRAC_PI_2 / 2.0), (0.08 + 0.33 * 0.09, 0.1, 2.1), (5.0, -PI * 0.9, PI * 0.9)] {
        let a = unit([0.0, 1.0, 0.2]).unwrap();
        let (u, _) = plane_frame(&a);
        let cyl = NeutralCylinder {
            origin: [0.3, 0.0, -1.0],
            axis: a,
            u,
            radius: r,
            semi_angle: 0.0,
            theta: (t0, t1),
            loops: vec![vec![[t0, 0.0], [t1, 0.0], [t1, 3.0], [t0, 3.0]]],
        };
        // the Ruled contract: the normal is orthogonal to X_t and to the ruling
        let f = cyl.frame(0.5 * (t0 + t1), 1.0);
        assert!(dot(f.normal, f.point_dt).abs() < 1e-15 && dot(f.normal, f.ruling).abs() < 1e-15);
        assert_eq!(cyl.ruling_extent(t0), Some((0.0, 3.0)));
        let region = Region::polygon(cyl.loops[0].clone(), vec![]).unwrap();
        let dev = Development::new(cyl.clone(), region, DevelopOptions::default()).unwrap();
        let (p0, p1) = (dev.uv_of(t0, 1.5), dev.uv_of(t1, 1.5));
        let w = ((p1[0] - p0[0]).powi(2) + (p1[1] - p0[1]).powi(2)).sqrt();
        assert!((w - r * (t1 - t0)).abs() <= 1e-14 * r * (t1 - t0), "{w} vs {}", r * (t1 - t0));
        let rep = dev.report();
        assert!(rep.max_length_error_rel < 1e-13 && rep.area_error_rel < 1e-13, "{rep:?}");
    }
}
