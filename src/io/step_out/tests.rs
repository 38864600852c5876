//! Unit tests of the STEP writer: the raw truck-stepio text and the post-pass, the
//! header, units, references, exact poles and edges, rational and circular faces,
//! shared edges, arcs, growth, and typed errors.
use super::analytic::circular_ring;
use super::bspline::{eval_curve, eval_patch};
use super::build::build_model;
use super::geom::{dist, PointSet};
use super::records::{complex_parts, parse_data, simple};
use super::rewrite::truck_text;
use super::ruled::{prepare_trim, ruled_segments};
use super::segments::{EdgeGeom, Segment};
use super::text::{iso8601_utc, real, step_escape};
use super::*;
use truck_stepio::r#in::ruststep;

fn patch() -> RuledPatch {
    let poles_a: Vec<[f64; 3]> = (0..6).map(|i| [0.0, i as f64, (i as f64 * 0.7).sin()]).collect();
    let poles_b: Vec<[f64; 3]> = (0..6).map(|i| [2.0, i as f64 * 1.1, 0.3 + (i as f64 * 0.5).cos()]).collect();
    RuledPatch { degree: 3, knots: vec![0.0, 0.0, 0.0, 0.0, 0.4, 0.7, 1.0, 1.0, 1.0, 1.0], poles_a, poles_b }
}

fn faces() -> Vec<StepFace> {
    vec![
        StepFace::Ruled { patch: patch(), name: "ruled 'A'".into() },
        StepFace::Planar {
            outline: vec![[0.0, 0.0, -3.0], [4.0, 0.0, -3.0], [4.0, 5.0, -3.0], [0.0, 5.0, -3.0]],
            holes: vec![vec![[1.0, 1.0, -3.0], [2.0, 1.0, -3.0], [2.0, 2.0, -3.0], [1.0, 2.0, -3.0]]],
            arcs: false,
            name: "floor".into(),
        },
    ]
}

fn records(text: &str) -> Vec<(usize, String)> {
    parse_data(text).map(|m| m.into_iter().collect()).unwrap_or_default()
}

fn names(text: &str) -> Vec<String> {
    records(text).into_iter().filter_map(|(_, b)| simple(&b).map(|(n, _)| n.to_string())).collect()
}

#[test]
fn raw_truck_output_has_the_known_defects() {
    // what the post-processing repairs: documents truck-stepio 0.3's text
    let model = build_model(&faces()).unwrap();
    let raw = truck_text(&model).unwrap();
    assert!(raw.contains("FILE_NAME('', '', (('')), (('')), 'truck', '', '')"), "{raw}");
    assert!(raw.contains("FILE_SCHEMA(('ISO-10303-042'))"));
    assert!(raw.contains("FACE_SURFACE("));
    assert!(raw.contains("SI_UNIT(.MILLI.,.METRE.)"));
    assert!(raw.contains("ADVANCED_BREP_SHAPE_REPRESENTATION"));
}

#[test]
fn header_is_clean() {
    let s = step_string_at(&faces(), LengthUnit::Millimetre, "part.step", 1_700_000_000).unwrap();
    assert!(s.starts_with("ISO-10303-21;\nHEADER;\n"));
    assert!(s.contains("FILE_NAME('part.step','2023-11-14T22:13:20Z',('torse'),('torse'),'torse "), "{s}");
    assert!(s.contains("FILE_SCHEMA(('AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }'));"));
    assert!(s.contains("'automotive_design'"));
    assert!(!s.contains("('')"));
    assert!(!s.contains("ISO-10303-042"));
    assert!(s.ends_with("ENDSEC;\nEND-ISO-10303-21;\n"));
}

#[test]
fn faces_are_advanced() {
    let s = step_string_at(&faces(), LengthUnit::Millimetre, "x", 0).unwrap();
    let n = names(&s);
    assert_eq!(n.iter().filter(|x| *x == "ADVANCED_FACE").count(), 2);
    assert!(!n.iter().any(|x| x == "FACE_SURFACE"));
    assert_eq!(n.iter().filter(|x| *x == "FACE_OUTER_BOUND").count(), 2);
    // the floor's hole is an inner bound
    assert_eq!(n.iter().filter(|x| *x == "FACE_BOUND").count(), 1);
    assert!(n.iter().any(|x| x == "MANIFOLD_SURFACE_SHAPE_REPRESENTATION"));
    assert!(!n.iter().any(|x| x == "ADVANCED_BREP_SHAPE_REPRESENTATION"));
    assert!(s.contains("ADVANCED_FACE('ruled ''A''', "));
    assert!(s.contains("ADVANCED_FACE('floor', "));
    // four edges of the ruled face carry pcurves, the planar ones do not
    assert_eq!(n.iter().filter(|x| *x == "SURFACE_CURVE").count(), 4);
    assert_eq!(n.iter().filter(|x| *x == "PCURVE").count(), 4);
    // the floor's outline and its hole: four lines each
    assert_eq!(n.iter().filter(|x| *x == "LINE").count(), 8);
}

#[test]
fn units() {
    let mm = step_string_at(&faces(), LengthUnit::Millimetre, "x", 0).unwrap();
    assert!(mm.contains("( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) )"));
    let un = step_string_at(&faces(), LengthUnit::Unitless, "x", 0).unwrap();
    assert!(un.contains("SI_UNIT(.MILLI.,.METRE.)"));
    let m = step_string_at(&faces(), LengthUnit::Metre, "x", 0).unwrap();
    assert!(m.contains("( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT($,.METRE.) )"));
    assert!(!m.contains(".MILLI."));
    let inch = step_string_at(&faces(), LengthUnit::Inch, "x", 0).unwrap();
    assert!(inch.contains("CONVERSION_BASED_UNIT('INCH', #"));
    assert!(inch.contains("LENGTH_MEASURE_WITH_UNIT(LENGTH_MEASURE(25.4), #"));
    assert!(inch.contains("DIMENSIONAL_EXPONENTS(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)"));
    for s in [&mm, &m, &inch] {
        assert!(s.contains("UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE("));
        // exactly one length unit in the context
        let n = names(s);
        assert_eq!(n.iter().filter(|x| *x == "UNCERTAINTY_MEASURE_WITH_UNIT").count(), 1);
    }
}

#[test]
fn parses_with_ruststep_and_references_resolve() {
    for unit in [LengthUnit::Millimetre, LengthUnit::Metre, LengthUnit::Inch] {
        // ruststep 0.4 cannot tokenize a doubled quote inside a string, which STEP allows
        let mut fs = faces();
        fs[0] = StepFace::Ruled { patch: patch(), name: "ruled A".into() };
        let p = patch();
        fs.push(StepFace::RuledTrimmed { patch: p, boundary_st: vec![[0.1, 0.05], [0.9, 0.2], [0.6, 0.9], [0.2, 0.9]], name: "trim".into() });
        let s = step_string_at(&fs, unit, "x", 0).unwrap();
        ruststep::parser::parse(&s).unwrap_or_else(|e| panic!("{e}\n{s}"));
        let recs = records(&s);
        let ids: std::collections::BTreeSet<usize> = recs.iter().map(|r| r.0).collect();
        for (id, body) in &recs {
            let mut rest = body.as_str();
            while let Some(p) = rest.find('#') {
                let digits: String = rest[p + 1..].chars().take_while(char::is_ascii_digit).collect();
                if !digits.is_empty() && !body.contains("'Context #") {
                    let r: usize = digits.parse().unwrap();
                    assert!(ids.contains(&r), "#{id} refers to missing #{r}");
                }
                rest = &rest[p + 1..];
            }
        }
    }
}

#[test]
fn poles_and_knots_exact() {
    let mut p = patch();
    p.poles_a[2] = [0.001_234_567_890_123_4, 1e-17, 123_456_789.123_456_78];
    p.knots = vec![0.0, 0.0, 0.0, 0.0, 0.4, 0.400_000_000_1, 1.0, 1.0, 1.0, 1.0];
    let s = step_string_at(&[StepFace::Ruled { patch: p, name: "x".into() }], LengthUnit::Metre, "x", 0).unwrap();
    assert!(s.contains("(0.0012345678901234, 1.0E-17, 123456789.12345678)"), "{s}");
    assert!(s.contains("(0.0, 0.4, 0.4000000001, 1.0)"));
}

/// A quarter of the frustum of the right circular cone with radius 2 at z = 0 and
/// 1 at z = 3, as a rational degree-(1, 2) face.
fn quarter_cone() -> StepFace {
    let w = std::f64::consts::FRAC_1_SQRT_2;
    let arc = |r: f64, z: f64| vec![[r, 0.0, z], [r, r, z], [0.0, r, z]];
    StepFace::RationalRuled {
        degree: 2,
        knots: vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
        weights: vec![1.0, w, 1.0],
        poles_a: arc(2.0, 0.0),
        poles_b: arc(1.0, 3.0),
        name: "quarter cone".into(),
    }
}

#[test]
fn rational_faces_are_complex_entities() {
    let s = step_string_at(&[quarter_cone()], LengthUnit::Millimetre, "x", 0).unwrap();
    ruststep::parser::parse(&s).unwrap_or_else(|e| panic!("{e}\n{s}"));
    let recs = records(&s);
    let surf: Vec<&String> = recs.iter().map(|r| &r.1).filter(|b| b.contains("RATIONAL_B_SPLINE_SURFACE")).collect();
    assert_eq!(surf.len(), 1, "{s}");
    let parts = complex_parts(surf[0]).unwrap();
    let part_names: Vec<&str> = parts.iter().map(|p| p.0.as_str()).collect();
    assert_eq!(
        part_names,
        [
            "BOUNDED_SURFACE",
            "B_SPLINE_SURFACE",
            "B_SPLINE_SURFACE_WITH_KNOTS",
            "GEOMETRIC_REPRESENTATION_ITEM",
            "RATIONAL_B_SPLINE_SURFACE",
            "REPRESENTATION_ITEM",
            "SURFACE"
        ]
    );
    assert!(parts[1].1.starts_with("1, 2, ((#"), "{}", parts[1].1);
    assert_eq!(parts[2].1, "(2, 2), (3, 3), (0.0, 1.0), (0.0, 1.0), .UNSPECIFIED.");
    assert_eq!(parts[4].1, "((1.0, 0.7071067811865476, 1.0), (1.0, 0.7071067811865476, 1.0))");
    // two rational arcs, two rulings (degree-1 B-splines, since they carry pcurves)
    let curves = recs.iter().filter(|r| r.1.contains("RATIONAL_B_SPLINE_CURVE")).count();
    assert_eq!(curves, 2);
    let n = names(&s);
    assert_eq!(n.iter().filter(|x| *x == "PCURVE").count(), 4);
    assert_eq!(n.iter().filter(|x| *x == "ADVANCED_FACE").count(), 1);
    // bad weights are typed errors
    let StepFace::RationalRuled { degree, knots, poles_a, poles_b, .. } = quarter_cone() else { unreachable!() };
    for weights in [vec![1.0, 0.0, 1.0], vec![1.0, 1.0], vec![1.0, f64::NAN, 1.0]] {
        let f = StepFace::RationalRuled { degree, knots: knots.clone(), weights, poles_a: poles_a.clone(), poles_b: poles_b.clone(), name: "w".into() };
        assert!(matches!(step_string(&[f], LengthUnit::Metre, "x"), Err(Error::Geometry(_) | Error::NonFinite(_))));
    }
}

#[test]
fn reals_are_step_reals() {
    assert_eq!(real(1.0), "1.0");
    assert_eq!(real(-0.0), "0.0");
    assert_eq!(real(1e-7), "1.0E-7");
    assert_eq!(real(-2.5e20), "-2.5E20");
    assert_eq!(real(0.1), "0.1");
    assert_eq!(step_escape("a'b\\c"), "a''b\\\\c");
    assert_eq!(step_escape("Maß"), "Ma\\X2\\00DF\\X0\\");
    assert_eq!(iso8601_utc(0), "1970-01-01T00:00:00Z");
    assert_eq!(iso8601_utc(951_782_400), "2000-02-29T00:00:00Z");
}

#[test]
fn trimmed_edges_are_exact() {
    let p = patch();
    let st = prepare_trim(&p, &[[0.1, 0.05], [0.9, 0.2], [0.9, 0.8], [0.3, 0.8], [0.3, 0.5]], "t").unwrap();
    let segs = ruled_segments(&p, &st).unwrap();
    for seg in &segs {
        let Some([pa, pb]) = seg.pcurve else { panic!() };
        let (a, b) = match &seg.geom {
            EdgeGeom::Straight => (0.0, 1.0),
            EdgeGeom::Spline { knots, .. } | EdgeGeom::Rational { knots, .. } => (knots[0], knots[knots.len() - 1]),
            EdgeGeom::Circle(_) => panic!("a ruled face gave a circular edge"),
        };
        for i in 0..=20 {
            let u = a + (b - a) * i as f64 / 20.0;
            let l = (u - a) / (b - a);
            let (s, t) = (pa[0] + l * (pb[0] - pa[0]), pa[1] + l * (pb[1] - pa[1]));
            let want = eval_patch(&p, s, t);
            let got = match &seg.geom {
                EdgeGeom::Straight => [0, 1, 2].map(|k| seg.front[k] + l * (seg.back[k] - seg.front[k])),
                EdgeGeom::Spline { degree, knots, poles } => eval_curve(*degree, knots, poles, u),
                EdgeGeom::Rational { .. } | EdgeGeom::Circle(_) => panic!("polynomial patch gave a rational edge"),
            };
            assert!(dist(want, got) < 1e-12, "{want:?} vs {got:?}");
        }
    }
    // the slanted segment has degree k + 1
    assert!(segs.iter().any(|s| matches!(&s.geom, EdgeGeom::Spline { degree: 4, .. })));
}

#[test]
fn untrimmed_boundary_is_the_input() {
    let p = patch();
    let rect = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let segs = ruled_segments(&p, &rect).unwrap();
    let spl: Vec<_> = segs
        .iter()
        .filter_map(|s| match &s.geom {
            EdgeGeom::Spline { knots, poles, .. } => Some((knots.clone(), poles.clone())),
            EdgeGeom::Straight | EdgeGeom::Rational { .. } | EdgeGeom::Circle(_) => None,
        })
        .collect();
    assert_eq!(spl.len(), 2);
    assert_eq!(spl[0], (p.knots.clone(), p.poles_b.clone()));
    assert_eq!(spl[1], (p.knots.clone(), p.poles_a.clone()));
}

#[test]
fn neighbours_share_edges_and_cones_collapse() {
    let p = patch();
    let mut q = patch();
    q.poles_a = p.poles_b.clone();
    q.poles_b = p.poles_b.iter().map(|x| [x[0] + 1.0, x[1], x[2] - 0.5]).collect();
    let m = build_model(&[StepFace::Ruled { patch: p.clone(), name: "a".into() }, StepFace::Ruled { patch: q, name: "b".into() }]).unwrap();
    assert_eq!(m.edges.len(), 7);
    assert_eq!(m.edges.iter().filter(|e| e.pcurves.len() == 2).count(), 1);
    assert_eq!(m.shell.edges.len(), 7);
    // a cone: C_b is one point
    let mut c = patch();
    c.poles_b = vec![[5.0, 5.0, 5.0]; 6];
    let m = build_model(&[StepFace::Ruled { patch: c, name: "cone".into() }]).unwrap();
    assert_eq!(m.shell.faces[0].boundaries[0].len(), 3);
    assert!(step_string_at(&[StepFace::Ruled { patch: patch(), name: "c".into() }], LengthUnit::Millimetre, "x", 0).is_ok());
}

/// A plate 10 × 8 at z = 1 with rounded corners (radius 2, each quarter sampled
/// at 24 steps, the straight sides at 4) and a round hole of radius 1 (96 steps).
fn rounded_plate(arcs: bool) -> StepFace {
    use std::f64::consts::{FRAC_PI_2, TAU};
    let (w, h, r) = (10.0, 8.0, 2.0);
    let mut outline = Vec::new();
    let corners = [[w - r, r], [w - r, h - r], [r, h - r], [r, r]];
    for (k, c) in corners.iter().enumerate() {
        let t0 = -FRAC_PI_2 + FRAC_PI_2 * k as f64;
        for i in 0..24 {
            let t = t0 + FRAC_PI_2 * i as f64 / 24.0;
            outline.push([c[0] + r * t.cos(), c[1] + r * t.sin(), 1.0]);
        }
        // the straight side to the next corner
        let a = [c[0] + r * (t0 + FRAC_PI_2).cos(), c[1] + r * (t0 + FRAC_PI_2).sin()];
        let n = corners[(k + 1) % 4];
        let t1 = t0 + FRAC_PI_2;
        let b = [n[0] + r * t1.cos(), n[1] + r * t1.sin()];
        for i in 0..4 {
            let u = i as f64 / 4.0;
            outline.push([a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1]), 1.0]);
        }
    }
    let hole = (0..96)
        .map(|i| {
            let t = TAU * i as f64 / 96.0;
            [4.0 + t.cos(), 4.0 + t.sin(), 1.0]
        })
        .collect();
    StepFace::Planar { outline, holes: vec![hole], arcs, name: "plate".into() }
}

#[test]
fn planar_arcs_are_circle_edges() {
    let s = step_string_at(&[rounded_plate(true)], LengthUnit::Millimetre, "x", 0).unwrap();
    let n = names(&s);
    let count = |k: &str| n.iter().filter(|x| *x == k).count();
    // four fillets and the hole on CIRCLEs, four straight sides on LINEs
    assert_eq!(count("CIRCLE"), 5, "{s}");
    assert_eq!(count("LINE"), 4, "{s}");
    assert_eq!(count("EDGE_CURVE"), 9, "{s}");
    // the hole is one closed edge on one vertex
    assert_eq!(count("VERTEX_POINT"), 9, "{s}");
    for (_, b) in records(&s) {
        if let Some(("CIRCLE", args)) = simple(&b) {
            let r: f64 = args[2].parse().unwrap();
            assert!((r - 2.0).abs() < 1e-12 || (r - 1.0).abs() < 1e-12, "{b}");
        }
    }
    assert!(ruststep::parser::parse(&s).is_ok());
    // without arcs: one straight edge per sample
    let s = step_string_at(&[rounded_plate(false)], LengthUnit::Millimetre, "x", 0).unwrap();
    let n = names(&s);
    assert_eq!(n.iter().filter(|x| *x == "CIRCLE").count(), 0);
    assert_eq!(n.iter().filter(|x| *x == "EDGE_CURVE").count(), 4 * 28 + 96);
}

#[test]
fn large_outlines_grow_linearly() {
    // an n-gon and a 4n-gon: vertex merging and edge sharing compare a bounded
    // number of candidates per vertex and edge, so four times the edges cost four
    // times the comparisons (a quadratic search would cost sixteen), and the file
    // grows by four
    let disc = |n: usize| {
        let outline: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                [a.cos(), a.sin(), 0.0]
            })
            .collect();
        vec![StepFace::Planar { outline, holes: Vec::new(), arcs: false, name: "disc".into() }]
    };
    let measure = |n: usize| {
        let faces = disc(n);
        let m = build_model(&faces).unwrap();
        assert_eq!(m.edges.len(), n);
        let s = step_string_at(&faces, LengthUnit::Millimetre, "x", 0).unwrap();
        assert_eq!(names(&s).iter().filter(|x| *x == "EDGE_CURVE").count(), n);
        (m.probes as f64, s.len() as f64)
    };
    let (p1, s1) = measure(1_250);
    let (p4, s4) = measure(5_000);
    assert!(p1 >= 1_250.0, "{p1} comparisons for 1250 edges: the count is not counting");
    assert!(p4 / p1 < 4.5, "comparisons grow {:.2}× for 4× the edges ({p1} → {p4})", p4 / p1);
    assert!(s4 / s1 < 4.5, "the file grows {:.2}× for 4× the edges", s4 / s1);
}

/// A cylinder of radius 2 about the z axis, or a cone with its apex at the origin.
fn circ(semi_angle: f64) -> crate::circular::Circular {
    let radius = if semi_angle > 0.0 { 0.0 } else { 2.0 };
    crate::circular::Circular { origin: [0.0; 3], axis: [0.0, 0.0, 1.0], xdir: [1.0, 0.0, 0.0], radius, semi_angle }
}

fn kinds(segs: &[Segment]) -> String {
    segs.iter()
        .map(|s| match &s.geom {
            EdgeGeom::Straight => 'L',
            EdgeGeom::Circle(_) => 'C',
            EdgeGeom::Spline { degree: 3, .. } => 'S',
            EdgeGeom::Spline { .. } | EdgeGeom::Rational { .. } => '?',
        })
        .collect()
}

#[test]
fn circular_loops_split_into_exact_runs() {
    use std::f64::consts::TAU;
    let c = circ(0.0);
    let ring = |uv: &[[f64; 2]]| {
        let pts: Vec<[f64; 3]> = uv.iter().map(|q| c.point(q[0], q[1])).collect();
        circular_ring(&c, &pts, uv, 1e-9, &PointSet::new(1e-9)).unwrap()
    };
    // a full turn with its seam: circle, seam, circle back, seam back
    let mut uv: Vec<[f64; 2]> = (0..96).map(|i| [TAU * i as f64 / 96.0, 0.0]).collect();
    uv.extend((0..3).map(|j| [TAU, j as f64]));
    uv.extend((0..96).map(|i| [TAU - TAU * i as f64 / 96.0, 3.0]));
    uv.extend((0..3).map(|j| [0.0, 3.0 - j as f64]));
    let segs = ring(&uv);
    assert_eq!(kinds(&segs), "CLCL");
    let EdgeGeom::Circle(bottom) = &segs[0].geom else { unreachable!() };
    assert_eq!(bottom.axis, [0.0, 0.0, 1.0]);
    assert!(dist(segs[0].front, segs[0].back) < 1e-12 && (bottom.radius - 2.0).abs() < 1e-15);
    let EdgeGeom::Circle(top) = &segs[2].geom else { unreachable!() };
    assert_eq!(top.axis, [0.0, 0.0, -1.0]);
    // a whole circle, and one starting anywhere, with u jumping back by 2π at the
    // closing step
    let uv: Vec<[f64; 2]> = (0..96).map(|i| [TAU * i as f64 / 96.0, 1.0]).collect();
    assert_eq!(kinds(&ring(&uv)), "C");
    // a closed smooth curve: two splines; an extremum between two samples at one
    // height does not break it
    let uv: Vec<[f64; 2]> = (0..95)
        .map(|i| {
            let t = TAU * (i as f64 + 0.5) / 95.0;
            [1.0 + 0.3 * t.cos(), 1.0 + 0.5 * t.sin()]
        })
        .collect();
    assert_eq!(kinds(&ring(&uv)), "SS");
    // a pointed cone: apex, seam, base circle, seam
    let k = circ(0.4);
    let mut uv = vec![[0.0, 0.0]];
    uv.extend((1..4).map(|j| [TAU, j as f64]));
    uv.extend((0..96).map(|i| [TAU - TAU * i as f64 / 96.0, 4.0]));
    uv.extend((0..4).map(|j| [0.0, 4.0 - j as f64]));
    let pts: Vec<[f64; 3]> = uv.iter().map(|q| k.point(q[0], q[1])).collect();
    let segs = circular_ring(&k, &pts, &uv, 1e-9, &PointSet::new(1e-9)).unwrap();
    assert_eq!(kinds(&segs), "LCL");
    assert_eq!(segs[0].front, [0.0; 3]);
    assert_eq!(segs[2].back, [0.0; 3]);
    // a corner in a free run breaks it
    let mut uv: Vec<[f64; 2]> = (0..=20).map(|i| [0.1 * i as f64, 0.1 * i as f64]).collect();
    uv.extend((1..20).map(|i| [2.0 - 0.1 * i as f64, 2.0 + 0.05 * i as f64]));
    uv.push([0.0, 2.5]);
    uv.push([0.0, 1.0]);
    let segs = ring(&uv);
    assert_eq!(kinds(&segs), "SSLL", "{:?}", segs.iter().map(|s| s.front).collect::<Vec<_>>());
}

#[test]
fn circular_faces_write_their_surface_and_sense() {
    use std::f64::consts::TAU;
    let k = crate::circular::Circular { semi_angle: 0.25, radius: 1.0, ..circ(0.0) };
    let mut uv: Vec<[f64; 2]> = (0..96).map(|i| [TAU * i as f64 / 96.0, 0.0]).collect();
    uv.extend((0..2).map(|j| [TAU, 2.0 * j as f64]));
    uv.extend((0..96).map(|i| [TAU - TAU * i as f64 / 96.0, 4.0]));
    uv.extend((0..2).map(|j| [0.0, 4.0 - 2.0 * j as f64]));
    uv.reverse();
    let loops = vec![uv.iter().map(|q| k.point(q[0], q[1])).collect()];
    let face = StepFace::Circular { surface: k, same_sense: false, loops, loops_uv: vec![uv], name: "hole".into() };
    let s = step_string_at(&[face], LengthUnit::Millimetre, "x", 0).unwrap();
    ruststep::parser::parse(&s).unwrap_or_else(|e| panic!("{e}\n{s}"));
    assert!(s.contains("CONICAL_SURFACE('', #") && s.contains(", 1.0, 0.25);"), "{s}");
    assert!(s.contains("PLANE_ANGLE_UNIT() SI_UNIT($,.RADIAN.)"), "{s}");
    let n = names(&s);
    assert_eq!(n.iter().filter(|x| *x == "EDGE_CURVE").count(), 3, "{s}");
    assert_eq!(n.iter().filter(|x| *x == "ORIENTED_EDGE").count(), 4, "{s}");
    let face = records(&s).into_iter().find(|r| r.1.starts_with("ADVANCED_FACE")).unwrap().1;
    assert!(face.ends_with(".F.)"), "{face}");
}

#[test]
fn bad_input_is_a_typed_error() {
    let mut p = patch();
    p.knots[5] = 0.1;
    assert!(matches!(step_string(&[StepFace::Ruled { patch: p, name: "x".into() }], LengthUnit::Metre, "x"), Err(Error::Geometry(_))));
    let mut p = patch();
    p.poles_a[0][1] = f64::NAN;
    assert!(matches!(step_string(&[StepFace::Ruled { patch: p, name: "x".into() }], LengthUnit::Metre, "x"), Err(Error::NonFinite(_))));
    assert!(matches!(step_string(&[], LengthUnit::Metre, "x"), Err(Error::Geometry(_))));
    let bow = StepFace::RuledTrimmed { patch: patch(), boundary_st: vec![[0.1, 0.1], [0.9, 0.9], [0.9, 0.1], [0.1, 0.9]], name: "bow".into() };
    assert!(matches!(step_string(&[bow], LengthUnit::Metre, "x"), Err(Error::Geometry(_))));
    let spike = StepFace::RuledTrimmed { patch: patch(), boundary_st: vec![[0.1, 0.1], [0.5, 0.1], [0.3, 0.1], [0.3, 0.5]], name: "spike".into() };
    let err = step_string(&[spike], LengthUnit::Metre, "x");
    assert!(matches!(&err, Err(Error::Geometry(m)) if m.contains("folds back")), "{err:?}");
    // the same spike, cleaned, is the triangle it surrounds
    let cleaned = clean_trim(&patch(), &[[0.1, 0.1], [0.5, 0.1], [0.3, 0.1], [0.3, 0.1], [0.3, 0.5]]);
    assert_eq!(cleaned, vec![[0.1, 0.1], [0.3, 0.1], [0.3, 0.5]]);
    let spike = StepFace::RuledTrimmed { patch: patch(), boundary_st: cleaned, name: "cleaned".into() };
    assert!(step_string(&[spike], LengthUnit::Metre, "x").is_ok());
    let outside = StepFace::RuledTrimmed { patch: patch(), boundary_st: vec![[0.1, 0.1], [1.5, 0.1], [0.3, 0.5]], name: "outside".into() };
    let err = step_string(&[outside], LengthUnit::Metre, "x");
    assert!(matches!(&err, Err(Error::Geometry(m)) if m.contains("outside")), "{err:?}");
    let off = StepFace::Planar { outline: vec![[0.0; 3], [1.0, 0.0, 0.0], [1.0, 1.0, 0.5], [0.0, 1.0, 0.0]], holes: Vec::new(), arcs: false, name: "p".into() };
    assert!(matches!(step_string(&[off], LengthUnit::Metre, "x"), Err(Error::Geometry(_))));
}
