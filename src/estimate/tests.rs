//! Unit tests of the estimates: topology and fading creases, exact normals,
//! `estimate` on small grids, welding and its helpers, the scratch pools' stamp
//! set, the angle sums and the Cholesky inverse.
use super::curvature::AngleSum;
use super::jets::cholesky_inverse_pivot;
use super::scratch::StampSet;
use super::welding::{duplicate_triangles, floor_i64, has_close_pair, weld_with};
use super::*;
use crate::mesh::grid;

/// The sphericon of radius 1 with `n` triangles a half-cone fan (as
/// scripts/make_mesh_classes.py writes it): rims `upper` (x = 0) and `lower`
/// (y = 0), each ending in the other half's apexes.
fn sphericon(n: usize) -> (Mesh, Vec<u32>, Vec<u32>) {
    use std::f64::consts::PI;
    let mut m = Mesh::default();
    let mut push = |p: [f64; 3]| {
        m.positions.push(p);
        (m.positions.len() - 1) as u32
    };
    let lower: Vec<u32> = (0..=n).map(|k| push([(PI * k as f64 / n as f64).cos(), 0.0, -(PI * k as f64 / n as f64).sin()])).collect();
    let (ax_p, ax_m) = (lower[0], lower[n]);
    let mut upper = vec![0u32; n + 1];
    upper[0] = push([0.0, 1.0, 0.0]);
    for (k, u) in upper.iter_mut().enumerate().take(n).skip(1) {
        *u = push([0.0, (PI * k as f64 / n as f64).cos(), (PI * k as f64 / n as f64).sin()]);
    }
    upper[n] = push([0.0, -1.0, 0.0]);
    let (ay_p, ay_m) = (upper[0], upper[n]);
    for k in 0..n {
        let (a, b) = (upper[k], upper[k + 1]);
        m.triangles.push([ax_p, a, b]);
        m.triangles.push([ax_m, b, a]);
        let (a, b) = (lower[k], lower[k + 1]);
        m.triangles.push([ay_p, b, a]);
        m.triangles.push([ay_m, a, b]);
    }
    (m, upper, lower)
}

#[test]
fn fading_creases_are_followed_to_their_ends() {
    // a sphericon's 90° rims end in the other half's apexes, where the crease
    // chain's pruning cuts their last edges: continued, every rim edge is a crease
    let (mesh, upper, lower) = sphericon(12);
    let sharp_cos = 30f64.to_radians().cos();
    let mut topo = Topology::build(&mesh, sharp_cos, false);
    let kind = |topo: &Topology, a: u32, b: u32| {
        mesh.triangles
            .iter()
            .enumerate()
            .find_map(|(t, tri)| (0..3).find(|&k| tri[k] == a && tri[(k + 1) % 3] == b || tri[k] == b && tri[(k + 1) % 3] == a).map(|k| topo.edge_kind[t][k]))
    };
    let rim_edges = |rim: &[u32]| rim.windows(2).map(|w| (w[0], w[1])).collect::<Vec<_>>();
    let all: Vec<(u32, u32)> = rim_edges(&upper).into_iter().chain(rim_edges(&lower)).collect();
    let sharp = |topo: &Topology| all.iter().filter(|&&(a, b)| kind(topo, a, b) == Some(EdgeKind::Sharp)).count();
    // pruned: the last edge at each of the four rim ends
    assert_eq!(sharp(&topo), all.len() - 4);
    topo.extend_fading_creases(&mesh);
    assert_eq!(sharp(&topo), all.len());
    // and nothing else: the rulings and the cut plane's shared generators stay smooth
    let total: usize = topo.edge_kind.iter().flatten().filter(|k| **k == EdgeKind::Sharp).count();
    assert_eq!(total, 2 * all.len(), "each crease edge is seen from both its triangles");
}

#[test]
fn exact_normals_give_the_curvature_sign_and_ruling_of_a_narrow_strip() {
    // a narrow strip of an S-shaped general cylinder y = sin(3x), z ∈ [0, 0.05],
    // sampled coarsely across its rulings: the curvature changes sign at x = 0
    let f = |u: f64, v: f64| {
        let x = -1.0 + 2.0 * u;
        [x, (3.0 * x).sin(), 0.05 * v]
    };
    let g = grid(40, 1, f);
    let normals: Vec<[f64; 3]> = g.positions.iter().map(|p| unit([-3.0 * (3.0 * p[0]).cos(), 1.0, 0.0]).unwrap()).collect();
    let mut e = estimate(&g, &EstimateOptions::default()).unwrap();
    use_exact_normals(&g, &mut e, &normals);
    for s in 0..e.slot_vertex.len() {
        let p = g.positions[e.slot_vertex[s] as usize];
        let x = p[0];
        // curvature of y = sin 3x with normal (−y', 1): κ = y''/(1 + y'²)^{3/2}
        let (d1, d2) = (3.0 * (3.0 * x).cos(), -9.0 * (3.0 * x).sin());
        let k = d2 / (1.0 + d1 * d1).powf(1.5);
        let [kmaj, kmin] = e.curvatures[s];
        if k.abs() > 0.5 {
            assert_eq!(kmaj.signum(), k.signum(), "x {x}: {kmaj} vs {k}");
            assert!((kmaj - k).abs() < 0.2 * k.abs(), "x {x}: {kmaj} vs {k}");
            assert!(kmin.abs() < 1e-6 * k.abs().max(1.0), "{kmin}");
            let r = e.rulings[s].unwrap();
            assert!(r[2].abs() > 1.0 - 1e-9, "ruling {r:?}");
        }
    }
}

#[test]
fn estimate_rejects_empty_and_nan() {
    let m = Mesh::default();
    assert!(matches!(estimate(&m, &EstimateOptions::default()), Err(Error::Geometry(s)) if s == "empty mesh"));
    let mut g = grid(3, 3, |u, v| [u, v, 0.0]);
    g.positions[2][1] = f64::NAN;
    assert!(matches!(estimate(&g, &EstimateOptions::default()), Err(Error::NonFinite(_))));
    let mut g = grid(3, 3, |u, v| [u, v, 0.0]);
    g.triangles[0][0] = 1000;
    assert!(matches!(estimate(&g, &EstimateOptions::default()), Err(Error::Geometry(_))));
}

#[test]
fn estimate_plane_is_exact_and_flat() {
    let g = grid(6, 6, |u, v| [u, v, 0.3 * u - 0.2 * v]);
    let e = estimate(&g, &EstimateOptions::default()).unwrap();
    let exact = unit([-0.3, 0.2, 1.0]).unwrap();
    for n in &e.normals {
        assert!(angle_between(*n, exact) < 1e-9, "{n:?}");
    }
    assert!(e.rulings.iter().all(|r| r.is_none()));
    assert!(e.summary.total_abs_defect < 1e-9);
    assert_eq!(e.summary.sharp_edges, 0);
}

#[test]
fn estimate_orientation_is_made_consistent() {
    let mut g = grid(4, 4, |u, v| [u, v, 0.0]);
    g.triangles[5].swap(1, 2);
    let e = estimate(&g, &EstimateOptions::default()).unwrap();
    assert_eq!(e.summary.reoriented_triangles, 1);
    assert_eq!(e.summary.sharp_edges, 0);
    assert!(e.normals.iter().all(|n| n[2] > 0.999));
}

#[test]
fn estimate_weld_merges_and_drops() {
    let mut g = grid(2, 1, |u, v| [u, v, 0.0]);
    // split vertex 1 (duplicate), a duplicate triangle, a degenerate one, an invalid one
    g.positions.push([0.5, 0.0, 1e-12]);
    let last = (g.positions.len() - 1) as u32;
    g.triangles[0][1] = last;
    g.triangles.push(g.triangles[1]);
    g.triangles.push([0, 0, 1]);
    g.triangles.push([0, 1, 99]);
    g.positions.push([5.0, 5.0, 5.0]);
    let (w, st) = weld(&g, 1e-9);
    assert_eq!(st.merged_vertices, 1);
    assert_eq!(st.duplicate_triangles, 1);
    assert_eq!(st.degenerate_triangles, 1);
    assert_eq!(st.invalid_triangles, 1);
    assert_eq!(st.unreferenced_vertices, 1);
    assert_eq!(w.positions.len(), 6);
    assert_eq!(w.triangles.len(), 4);
}

#[test]
fn estimate_close_pairs_are_found_across_cells() {
    let tol = 1e-3;
    // 16·tol cells: a pair on either side of a cell border, and one just too far
    let near = [[0.016 - 4e-4, 0.0, 0.0], [0.016 + 5e-4, 0.0, 0.0], [1.0, 1.0, 1.0]];
    assert!(has_close_pair(&near, tol));
    let far = [[0.016 - 6e-4, 0.0, 0.0], [0.016 + 5e-4, 0.0, 0.0], [f64::NAN, 0.0, 0.0], [f64::NAN, 0.0, 0.0]];
    assert!(!has_close_pair(&far, tol));
    assert!(has_close_pair(&[[0.0, -0.0, 1.0], [0.0, 0.0, 1.0]], 0.0));
    assert!(!has_close_pair(&[[0.0, 0.0, 1.0], [0.0, 1e-300, 1.0]], 0.0));
}

#[test]
fn estimate_weld_in_parallel_matches_the_search() {
    // with and without split vertices, bit-identical positions and not
    let g = grid(60, 40, |u, v| [u, v, 0.1 * u * v]);
    let mut split = g.clone();
    split.positions.push(split.positions[70]);
    split.positions.push(add(split.positions[75], [1e-12, 0.0, 0.0]));
    let n = split.positions.len() as u32;
    for (t, (v, new)) in [(70u32, n - 2), (75, n - 1)].into_iter().enumerate() {
        let k = split.triangles.iter().position(|tri| tri.contains(&v)).unwrap_or(0) + t;
        split.triangles[k] = split.triangles[k].map(|u| if u == v { new } else { u });
    }
    for m in [&g, &split] {
        for tol in [0.0, 1e-9] {
            let (a, sa) = weld_with(m, tol, false);
            let (b, sb) = weld_with(m, tol, true);
            assert_eq!(sa, sb);
            assert_eq!((&a.positions, &a.triangles), (&b.positions, &b.triangles));
        }
    }
    assert_eq!(weld_with(&split, 1e-9, true).1.merged_vertices, 2);
    assert_eq!(weld_with(&split, 0.0, true).1.merged_vertices, 1);
}

#[test]
fn estimate_stamp_set_behaves_like_a_set() {
    let mut s = StampSet::new(7000);
    s.clear();
    for k in 0..1000u32 {
        assert!(s.insert(k * 7));
    }
    for k in 0..1000u32 {
        assert!(!s.insert(k * 7));
    }
    s.clear();
    assert!(s.insert(7));
    assert!(!s.insert(7));
    assert!(s.insert(14));
    // the epoch wrapping round empties the set too
    s.epoch = u32::MAX;
    s.stamp[21] = u32::MAX;
    assert!(!s.insert(21));
    s.clear();
    assert!(s.insert(21));
    assert!(s.insert(7));
}

#[test]
fn estimate_floor_i64_is_floor() {
    let big = i64::MAX as f64;
    for x in [
        0.0,
        -0.0,
        0.5,
        -0.5,
        1.0,
        -1.0,
        2.5,
        -2.5,
        1e-300,
        -1e-300,
        4503599627370495.5,
        -4503599627370497.0,
        big,
        -big,
        1e19,
        -1e19,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
    ] {
        assert_eq!(floor_i64(x), x.floor() as i64, "{x}");
    }
}

#[test]
fn estimate_duplicates_by_smallest_vertex_match_a_sort() {
    // a fan of 40 triangles at vertex 0 (a large bucket) and small buckets,
    // with repeats in both orientations
    let mut mapped: Vec<([u32; 3], u8)> = Vec::new();
    for i in 1..41u32 {
        mapped.push(([0, i, i + 1], 0));
    }
    for i in (1..41u32).step_by(3) {
        mapped.push(([i + 1, i, 0], 0));
        mapped.push(([0, i, i + 1], 2));
    }
    for i in 50..60u32 {
        mapped.push(([i, i + 1, i + 2], 0));
        if i % 2 == 0 {
            mapped.push(([i + 2, i, i + 1], 0));
            mapped.push(([i + 1, i + 2, i], 0));
        }
    }
    let nv = 70;
    let mut want: Vec<u32> = Vec::new();
    let mut keys: Vec<([u32; 3], u32)> = mapped
        .iter()
        .enumerate()
        .filter(|(_, m)| m.1 == 0)
        .map(|(i, m)| {
            let mut k = m.0;
            k.sort_unstable();
            (k, i as u32)
        })
        .collect();
    keys.sort_unstable();
    want.extend(keys.windows(2).filter(|w| w[0].0 == w[1].0).map(|w| w[1].1));
    want.sort_unstable();
    assert!(want.len() > 15);
    for parallel in [false, true] {
        let mut got = duplicate_triangles(&mapped, nv, parallel);
        got.sort_unstable();
        assert_eq!(got, want);
    }
}

#[test]
fn estimate_angle_sum_matches_the_sum_of_atan2() {
    // fans of 1..12 corners around a vertex, at scales from 1e-120 to 1e70,
    // with degenerate corners (zero edges, angles 0 and π) among them
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for case in 0..4000 {
        let scale = 10f64.powi((case % 20) * 10 - 120);
        let n = 1 + case as usize % 12;
        let (mut sum, mut fast) = (0.0, AngleSum::default());
        for k in 0..n {
            let mut a = [rnd(), rnd(), rnd()].map(|x| x * scale);
            let mut b = [rnd(), rnd(), rnd()].map(|x| x * scale);
            match (case + k as i32) % 17 {
                0 => a = [0.0; 3],
                1 => b = scale_by(a, 2.5),
                2 => b = scale_by(a, -0.5),
                _ => {}
            }
            sum += norm(cross(a, b)).atan2(dot(a, b));
            fast.add((a, b));
        }
        let got = fast.total();
        assert!((got - sum).abs() <= 1e-13 * (1.0 + sum), "case {case}: {got} against {sum}");
    }
}

fn scale_by(a: [f64; 3], f: f64) -> [f64; 3] {
    a.map(|x| x * f)
}

#[test]
fn estimate_cholesky_inverse() {
    let m = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
    let (inv, _) = cholesky_inverse_pivot(&m).unwrap();
    for i in 0..3 {
        for j in 0..3 {
            let s: f64 = (0..3).map(|k| m[i][k] * inv[k][j]).sum();
            assert!((s - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
        }
    }
    assert!(cholesky_inverse_pivot(&[[1.0, 1.0], [1.0, 1.0]]).is_none());
}

/// A clean mesh is borrowed, not copied, whatever its vertex order; one with
/// something to merge, drop or renumber is copied.
#[test]
fn weld_borrows_a_clean_mesh_and_copies_one_it_changes() {
    let g = grid(6, 5, |x, y| [x, y, 0.1 * x * y]);
    let (w, st) = weld_or_borrow(&g, 1e-9);
    assert!(matches!(w, std::borrow::Cow::Borrowed(_)), "nothing to weld");
    assert_eq!((st.vertices_out, st.triangles_out, st.merged_vertices), (g.positions.len(), g.triangles.len(), 0));
    // the same as the copy up to the vertex numbering: the copy's positions are the
    // mesh's in order of first appearance
    let (c, sc) = weld(&g, 1e-9);
    assert_eq!(st, sc);
    let mut a: Vec<[u64; 3]> = w.positions.iter().map(|p| p.map(f64::to_bits)).collect();
    let mut b: Vec<[u64; 3]> = c.positions.iter().map(|p| p.map(f64::to_bits)).collect();
    a.sort_unstable();
    b.sort_unstable();
    assert_eq!(a, b);
    // a split vertex: merged, so copied
    let mut split = g.clone();
    split.positions.push(split.positions[7]);
    let k = split.triangles.iter().position(|t| t.contains(&7)).unwrap_or(0);
    split.triangles[k] = split.triangles[k].map(|v| if v == 7 { split.positions.len() as u32 - 1 } else { v });
    let (w, st) = weld_or_borrow(&split, 1e-9);
    assert!(matches!(w, std::borrow::Cow::Owned(_)));
    assert_eq!(st.merged_vertices, 1);
    // an unused vertex: dropped, so copied
    let mut spare = g.clone();
    spare.positions.push([9.0, 9.0, 9.0]);
    assert!(matches!(weld_or_borrow(&spare, 1e-9).0, std::borrow::Cow::Owned(_)));
}

/// The face normals computed again after they were freed are the stored ones, bit
/// for bit, also on a mesh whose triangles had to be reoriented.
#[test]
fn face_normals_shed_come_back_the_same() {
    let mut g = grid(7, 6, |x, y| [x, y, (0.3 * x).sin() + 0.2 * y * y]);
    // reverse every third triangle: the topology flips them back
    for t in g.triangles.iter_mut().step_by(3) {
        t.swap(1, 2);
    }
    let mut est = estimate(&g, &EstimateOptions::default()).expect("estimates");
    assert!(est.topology.flipped.iter().any(|&f| f));
    let stored = est.topology.face_normals.clone();
    let normals: Vec<[f64; 3]> = (0..g.triangles.len()).map(|t| est.triangle_normal(&g, t)).collect();
    est.shed_diagnostics();
    assert!(est.topology.face_normals.is_empty() && est.major_directions.is_empty() && est.radius.is_empty());
    for (t, n) in stored.iter().enumerate() {
        assert_eq!(est.topology.face_normal(&g, t), *n, "triangle {t}");
        assert_eq!(est.triangle_normal(&g, t), normals[t], "triangle {t}");
    }
}
