//! Tests of the segmentation (the frame, planar and curved strips, foreign
//! estimates, the edge chains).
use super::build::chain_directed;
use super::neighbours::chain_edges;
use super::*;
use crate::error::Error;
use crate::estimate::{estimate, unit, EstimateOptions};
use crate::mesh::grid;

#[test]
fn segment_frame_roundtrip() {
    let ex = unit([1.0, 1.0, 0.0]).unwrap();
    let ez = [0.0, 0.0, 1.0];
    let f = Frame { origin: [1.0, 2.0, 3.0], axes: [ex, cross(ez, ex), ez] };
    assert!(f.orthonormality_error() < 1e-15);
    let p = [0.3, -2.0, 7.0];
    let q = f.to_world(f.to_local(p));
    assert!(norm(sub(p, q)) < 1e-14);
    assert!((f.slope([0.0, 0.0, 1.0]).unwrap()).abs() < 1e-15);
    assert!(f.slope(ex).is_none());
}

#[test]
fn segment_plane_is_one_planar_face() {
    let m = grid(8, 8, |u, v| [u, v, 0.1 * u]);
    let e = estimate(&m, &EstimateOptions::default()).unwrap();
    let s = segment(&m, &e, &SegmentOptions::default()).unwrap();
    assert_eq!(s.segments.len(), 1);
    assert!(s.segments[0].is_planar());
    assert_eq!(s.segments[0].boundary_loops.len(), 1);
    assert_eq!(s.segments[0].boundary_loops[0].len(), 32);
    assert!(point_data(&m, &e, &s.segments[0], &PointDataOptions::default()).is_err());
}

#[test]
fn segment_cylinder_strip_is_curved_with_monotone_t() {
    let m = grid(20, 6, |u, v| {
        let a = u * 1.5;
        [4.0 * v, a.sin(), -a.cos()]
    });
    let e = estimate(&m, &EstimateOptions::default()).unwrap();
    let s = segment(&m, &e, &SegmentOptions::default()).unwrap();
    assert_eq!(s.segments.len(), 1, "{:?}", s.summary);
    let seg = &s.segments[0];
    assert!(!seg.is_planar());
    assert!(seg.stats.t_reversal_fraction < 1e-9);
    assert!(seg.frame.orthonormality_error() < 1e-12);
    let pd = point_data(&m, &e, seg, &PointDataOptions::default()).unwrap();
    assert_eq!(pd.len(), m.positions.len());
    let mean: f64 = pd.iter().map(|p| p.w_plane).sum::<f64>() / pd.len() as f64;
    assert!((mean - 1.0).abs() < 1e-12);
}

#[test]
fn segment_rejects_foreign_estimates() {
    let m = grid(4, 4, |u, v| [u, v, 0.0]);
    let m2 = grid(5, 4, |u, v| [u, v, 0.0]);
    let e = estimate(&m2, &EstimateOptions::default()).unwrap();
    assert!(matches!(segment(&m, &e, &SegmentOptions::default()), Err(Error::DimensionMismatch { .. })));
    assert!(matches!(segment(&Mesh::default(), &e, &SegmentOptions::default()), Err(Error::Geometry(_))));
}

#[test]
fn segment_chains() {
    let c = chain_edges(&[(1, 2), (3, 2), (3, 4)]);
    assert_eq!(c.len(), 1);
    assert_eq!(c[0].len(), 4);
    let l = chain_directed(&[(1, 2), (2, 3), (3, 1)]);
    assert_eq!(l, vec![vec![1, 2, 3]]);
}
