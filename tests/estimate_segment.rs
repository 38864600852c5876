//! Normal/ruling estimation and segmentation on generated developables (cones,
//! cylinders, a helix's tangent surface, a wavy cylinder, a sheet-metal bracket, a
//! box) and on non-developable controls (a hyperbolic paraboloid), plus the real
//! models under /work/shared/models where the importers read them.
use std::collections::HashSet;
use std::f64::consts::PI;
use torse::estimate::{estimate, weld, EstimateOptions, Estimates, RulingMethod, WELD_REL_TOL};
use torse::geom::{cross, dot, norm, sub, unit};
use torse::mesh::Mesh;
use torse::segment::{point_data, segment, PointDataOptions, SegmentKind, SegmentOptions, Segmentation};

// ---------------------------------------------------------------------------
// helpers
// ---------------------------------------------------------------------------

fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm(cross(a, b)).atan2(dot(a, b)).to_degrees()
}
/// Angle between two lines (unsigned directions).
fn line_angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let x = angle_deg(a, b);
    x.min(180.0 - x)
}

/// A triangulated `(nu+1) × (nv+1)` grid over `[0,1]²` mapped by `f`, with
/// alternating diagonals; `periodic_u` closes it in u. Returns the mesh and the
/// grid parameters of every vertex.
fn grid(nu: usize, nv: usize, periodic_u: bool, f: impl Fn(f64, f64) -> [f64; 3]) -> (Mesh, Vec<[f64; 2]>) {
    let cols = if periodic_u { nu } else { nu + 1 };
    let mut m = Mesh::default();
    let mut params = Vec::new();
    for j in 0..=nv {
        for i in 0..cols {
            let (u, v) = (i as f64 / nu as f64, j as f64 / nv as f64);
            m.positions.push(f(u, v));
            params.push([u, v]);
        }
    }
    let id = |i: usize, j: usize| (j * cols + (i % cols)) as u32;
    for j in 0..nv {
        for i in 0..nu {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if (i + j) % 2 == 0 {
                m.triangles.push([a, b, c]);
                m.triangles.push([a, c, d]);
            } else {
                m.triangles.push([a, b, d]);
                m.triangles.push([b, c, d]);
            }
        }
    }
    (m, params)
}

/// Deterministic pseudo-random numbers in [-1, 1].
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

fn add_noise(m: &mut Mesh, rel: f64, seed: u64) {
    let a = rel * m.bbox_diagonal();
    let mut rng = Rng(seed);
    for p in m.positions.iter_mut() {
        for x in p.iter_mut() {
            *x += a * rng.next();
        }
    }
}

/// (mean, max) angle in degrees between estimated and exact vertex normals, with the
/// exact normals' global sign fitted (so an inconsistent orientation shows as ~180°).
fn normal_errors(est: &Estimates, exact: &[[f64; 3]]) -> (f64, f64) {
    let n = exact.len();
    let agree = (0..n).filter(|&v| dot(est.normals[v], exact[v]) > 0.0).count();
    let s = if 2 * agree >= n { 1.0 } else { -1.0 };
    let errs: Vec<f64> = (0..n).map(|v| angle_deg(est.normals[v], [s * exact[v][0], s * exact[v][1], s * exact[v][2]])).collect();
    (errs.iter().sum::<f64>() / n as f64, errs.iter().cloned().fold(0.0, f64::max))
}

/// (decided fraction, mean, max) angle in degrees between decided rulings and exact rulings.
fn ruling_errors(est: &Estimates, exact: &[[f64; 3]]) -> (f64, f64, f64) {
    let errs: Vec<f64> = (0..exact.len()).filter_map(|v| est.rulings[v].map(|r| line_angle_deg(r, exact[v]))).collect();
    let frac = errs.len() as f64 / exact.len() as f64;
    let mean = if errs.is_empty() { f64::NAN } else { errs.iter().sum::<f64>() / errs.len() as f64 };
    (frac, mean, errs.iter().cloned().fold(0.0, f64::max))
}

/// Area-weighted face normals (the naive estimate the module replaces).
fn area_weighted_normals(m: &Mesh) -> Vec<[f64; 3]> {
    let mut n = vec![[0.0; 3]; m.positions.len()];
    for t in &m.triangles {
        let [a, b, c] = [m.positions[t[0] as usize], m.positions[t[1] as usize], m.positions[t[2] as usize]];
        let f = cross(sub(b, a), sub(c, a));
        for &v in t {
            for k in 0..3 {
                n[v as usize][k] += f[k];
            }
        }
    }
    n.into_iter().map(|v| unit(v).unwrap()).collect()
}

/// Checks every property a segmentation must have; returns the number of curved segments.
fn check_partition(m: &Mesh, est: &Estimates, s: &Segmentation, gamma0: f64) {
    let nt = m.triangles.len();
    assert_eq!(s.segment_of_triangle.len(), nt);
    let mut seen = vec![false; nt];
    for (i, seg) in s.segments.iter().enumerate() {
        assert!(!seg.triangles.is_empty(), "segment {i} is empty");
        for &t in &seg.triangles {
            assert!(!seen[t as usize], "triangle {t} in two segments");
            seen[t as usize] = true;
            assert_eq!(s.segment_of_triangle[t as usize] as usize, i);
        }
        assert!(seg.frame.orthonormality_error() < 1e-9, "segment {i}: frame not orthonormal");
        assert_eq!(seg.vertices.len(), seg.vertex_slots.len());
        let vs: HashSet<u32> = seg.triangles.iter().flat_map(|&t| m.triangles[t as usize]).collect();
        assert_eq!(vs.len(), seg.vertices.len());
        assert!(!seg.boundary_loops.is_empty() || seg.stats.interior_vertices == seg.vertices.len());
        if !seg.is_planar() {
            // γ₀, stretched by at most the 5° margin where a fragment merged in
            assert!(seg.stats.max_normal_angle_deg <= gamma0 + 5.0 + 1e-9, "segment {i}: normal at {}° from the axis", seg.stats.max_normal_angle_deg);
            let pd = point_data(m, est, seg, &PointDataOptions::default()).unwrap();
            let regular = seg.vertex_slots.iter().filter(|&&s| !est.singular[s as usize]).count();
            assert_eq!(pd.len(), regular);
            for p in &pd {
                assert!(p.t.is_finite() && p.w_plane > 0.0);
                assert!((p.w_generator - 0.01 * p.w_plane).abs() < 1e-15);
            }
            let (lo, hi) = seg.t_range.unwrap();
            assert!(pd.iter().all(|p| p.t >= lo - 1e-12 && p.t <= hi + 1e-12));
        }
        for nb in &seg.neighbours {
            assert!(nb.segment < s.segments.len() && nb.segment != i);
            assert!(s.segments[nb.segment].neighbours.iter().any(|x| x.segment == i));
            assert!(nb.chains.iter().all(|c| c.len() >= 2));
        }
    }
    assert!(seen.iter().all(|&x| x), "a triangle is in no segment");
}

/// Along each transversal row (vertex lists crossing the rulings in order) and
/// within each curved segment, `t` must be monotone. (Sorting by the local y instead
/// of the crossing order is not enough: on the tangent surface of a helix the
/// transversals fold back in y.) Returns the worst reversal (largest step against
/// the row's trend) relative to the segment's t range, over all rows and segments.
fn worst_reversal(est: &Estimates, s: &Segmentation, rows: &[Vec<u32>]) -> f64 {
    worst_reversal_cyclic(est, s, rows, false)
}

/// [`worst_reversal`] for rows that close on themselves (a full turn of a tube):
/// each row is read from a vertex outside the segment.
fn worst_reversal_cyclic(est: &Estimates, s: &Segmentation, rows: &[Vec<u32>], cyclic: bool) -> f64 {
    let mut worst: f64 = 0.0;
    for seg in s.segments.iter().filter(|g| !g.is_planar()) {
        let (lo, hi) = seg.t_range.unwrap();
        let range = (hi - lo).max(1e-300);
        for row in rows {
            let mut row = row.clone();
            if cyclic {
                if let Some(k) = row.iter().position(|v| seg.vertices.binary_search(v).is_err()) {
                    row.rotate_left(k);
                }
            }
            let ts: Vec<f64> = row
                .iter()
                .filter_map(|v| seg.vertices.binary_search(v).ok())
                .map(|i| seg.frame.slope(est.normals[seg.vertex_slots[i] as usize]).unwrap())
                .collect();
            if ts.len() < 3 {
                continue;
            }
            let trend = (ts[ts.len() - 1] - ts[0]).signum();
            for w in ts.windows(2) {
                let step = (w[1] - w[0]) * trend;
                if step < 0.0 {
                    worst = worst.max(-step / range);
                }
            }
        }
    }
    worst
}

fn rows_of(params: &[[f64; 2]], along_u: bool) -> Vec<Vec<u32>> {
    // rows of constant v (if along_u) as lists of vertex ids in order of u
    let mut map: std::collections::BTreeMap<i64, Vec<(f64, u32)>> = Default::default();
    for (i, p) in params.iter().enumerate() {
        let (key, ord) = if along_u { (p[1], p[0]) } else { (p[0], p[1]) };
        map.entry((key * 1e9).round() as i64).or_default().push((ord, i as u32));
    }
    map.into_values()
        .map(|mut r| {
            r.sort_by(|a, b| a.0.total_cmp(&b.0));
            r.into_iter().map(|x| x.1).collect()
        })
        .collect()
}

fn curved(s: &Segmentation) -> usize {
    s.segments.iter().filter(|g| !g.is_planar()).count()
}
fn planar(s: &Segmentation) -> usize {
    s.segments.iter().filter(|g| g.is_planar()).count()
}

const ALPHA: f64 = 20.0 * PI / 180.0;

/// A test surface: mesh, grid parameters, exact normals, exact rulings.
type Sample = (Mesh, Vec<[f64; 2]>, Vec<[f64; 3]>, Vec<[f64; 3]>);

/// A cone with apex at the origin, axis z, half-angle 20°, over `turn` radians of
/// the circle, s ∈ [1, 4] from the apex.
fn cone(turn: f64, nu: usize, nv: usize) -> Sample {
    let (m, params) = grid(nu, nv, false, |u, v| {
        let (phi, s) = (u * turn, 1.0 + 3.0 * v);
        [s * ALPHA.sin() * phi.cos(), s * ALPHA.sin() * phi.sin(), s * ALPHA.cos()]
    });
    let normals = params.iter().map(|p| {
        let phi = p[0] * turn;
        [ALPHA.cos() * phi.cos(), ALPHA.cos() * phi.sin(), -ALPHA.sin()]
    });
    let rulings = params.iter().map(|p| {
        let phi = p[0] * turn;
        [ALPHA.sin() * phi.cos(), ALPHA.sin() * phi.sin(), ALPHA.cos()]
    });
    (m, params.clone(), normals.collect(), rulings.collect())
}

fn report(name: &str, est: &Estimates, s: &Segmentation, nerr: (f64, f64), rerr: (f64, f64, f64)) {
    println!(
        "{name}: normals mean {:.4}° max {:.4}°; rulings decided {:.0}% mean {:.4}° max {:.3}°; segments {} ({} planar, {} curved); noise {:.2e}; Σ|defect| {:.3e}; ∫|K_fit| {:.3e}",
        nerr.0,
        nerr.1,
        100.0 * rerr.0,
        rerr.1,
        rerr.2,
        s.segments.len(),
        planar(s),
        curved(s),
        est.summary.noise_level,
        est.summary.total_abs_defect,
        est.summary.fit_abs_curvature
    );
}

// ---------------------------------------------------------------------------
// generated developables
// ---------------------------------------------------------------------------

#[test]
fn cone_180_degrees() {
    let (m, params, normals, rulings) = cone(PI, 72, 24);
    let est = estimate(&m, &EstimateOptions::default()).unwrap();
    let nerr = normal_errors(&est, &normals);
    let rerr = ruling_errors(&est, &rulings);
    let s = segment(&m, &est, &SegmentOptions::default()).unwrap();
    report("cone 180°", &est, &s, nerr, rerr);
    assert!(nerr.0 < 0.05 && nerr.1 < 0.5, "{nerr:?}");
    assert!(rerr.0 > 0.95 && rerr.1 < 0.2 && rerr.2 < 2.0, "{rerr:?}");
    assert!(est.summary.total_abs_defect < 1e-9);
    check_partition(&m, &est, &s, 60.0);
    assert_eq!(planar(&s), 0);
    // 169° of Gauss-image arc cannot sit in one 60° cone: two pieces
    assert!((1..=3).contains(&curved(&s)), "{:?}", s.summary);
    let rows = rows_of(&params, true);
    let rev = worst_reversal(&est, &s, &rows);
    assert!(rev < 1e-9, "t reverses by {rev}");
    for g in &s.segments {
        assert!(g.stats.t_reversal_fraction < 1e-9);
        assert!(g.stats.integrated_abs_defect < 1e-9);
    }
}

#[test]
fn cone_217_degrees_splits() {
    let turn = 217f64.to_radians();
    let (m, params, normals, _) = cone(turn, 86, 24);
    let est = estimate(&m, &EstimateOptions::default()).unwrap();
    let nerr = normal_errors(&est, &normals);
    let s = segment(&m, &est, &SegmentOptions::default()).unwrap();
    report("cone 217°", &est, &s, nerr, (0.0, 0.0, 0.0));
    check_partition(&m, &est, &s, 60.0);
    assert!(curved(&s) >= 2 && curved(&s) <= 4, "{:?}", s.summary);
    let rev = worst_reversal(&est, &s, &rows_of(&params, true));
    assert!(rev < 1e-9, "t reverses by {rev}");
    // neighbouring pieces share a ruling: a chain running from s = 1 to s = 4
    let seg0 = &s.segments[0];
    assert!(!seg0.neighbours.is_empty());
    let chain = &seg0.neighbours[0].chains[0];
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &v in chain {
        lo = lo.min(params[v as usize][1]);
        hi = hi.max(params[v as usize][1]);
    }
    assert!(lo < 1e-9 && hi > 1.0 - 1e-9, "shared chain covers v in [{lo}, {hi}]");
}

#[test]
fn closed_cylinder() {
    let (m, params) = grid(64, 12, true, |u, v| {
        let a = 2.0 * PI * u;
        [a.cos(), a.sin(), 4.0 * v]
    });
    let normals: Vec<[f64; 3]> = params.iter().map(|p| [(2.0 * PI * p[0]).cos(), (2.0 * PI * p[0]).sin(), 0.0]).collect();
    let rulings = vec![[0.0, 0.0, 1.0]; params.len()];
    let est = estimate(&m, &EstimateOptions::default()).unwrap();
    let nerr = normal_errors(&est, &normals);
    let rerr = ruling_errors(&est, &rulings);
    let s = segment(&m, &est, &SegmentOptions::default()).unwrap();
    report("cylinder", &est, &s, nerr, rerr);
    assert!(nerr.1 < 0.01, "{nerr:?}");
    assert!(rerr.0 > 0.99 && rerr.2 < 0.01, "{rerr:?}");
    check_partition(&m, &est, &s, 60.0);
    assert_eq!(planar(&s), 0);
    assert!((4..=6).contains(&curved(&s)), "{:?}", s.summary);
    assert!(worst_reversal_cyclic(&est, &s, &rows_of(&params, true), true) < 1e-9);
    // every piece meets two others along full rulings
    for g in &s.segments {
        assert_eq!(g.neighbours.len(), 2);
        assert_eq!(g.boundary_loops.len(), 1);
    }
}

#[test]
fn helix_tangent_surface() {
    // c(θ) = (cos θ, sin θ, 0.5 θ); X = c + v c'/|c'| away from the edge of regression
    let lead = 0.5f64;
    let cl = (1.0 + lead * lead).sqrt();
    let (m, params) = grid(60, 16, false, |u, v| {
        let th = PI * u;
        let w = 0.3 + 1.2 * v;
        [th.cos() - w * th.sin() / cl, th.sin() + w * th.cos() / cl, lead * th + w * lead / cl]
    });
    let normals: Vec<[f64; 3]> = params
        .iter()
        .map(|p| {
            let th = PI * p[0];
            unit([lead * th.sin(), -lead * th.cos(), 1.0]).unwrap()
        })
        .collect();
    let rulings: Vec<[f64; 3]> = params
        .iter()
        .map(|p| {
            let th = PI * p[0];
            [-th.sin(), th.cos(), lead]
        })
        .collect();
    let est = estimate(&m, &EstimateOptions::default()).unwrap();
    let nerr = normal_errors(&est, &normals);
    let rerr = ruling_errors(&est, &rulings);
    let s = segment(&m, &est, &SegmentOptions::default()).unwrap();
    report("helix tangent surface", &est, &s, nerr, rerr);
    assert!(nerr.0 < 0.1 && nerr.1 < 1.0, "{nerr:?}");
    assert!(rerr.0 > 0.9 && rerr.1 < 0.5, "{rerr:?}");
    assert!(est.summary.smooth_abs_defect < 1e-3 * est.summary.total_area.max(1.0));
    check_partition(&m, &est, &s, 60.0);
    assert_eq!(planar(&s), 0);
    assert!(curved(&s) <= 3, "{:?}", s.summary);
    let rev = worst_reversal(&est, &s, &rows_of(&params, true));
    assert!(rev < 1e-6, "t reverses by {rev}");
}

#[test]
fn wavy_cylinder_splits_at_inflections() {
    // z = 0.3 sin y extruded along x; inflection generators at y = π, 2π, 3π
    let (m, params) = grid(20, 160, false, |u, v| {
        let y = 4.0 * PI * v;
        [5.0 * u, y, 0.3 * y.sin()]
    });
    let normals: Vec<[f64; 3]> = m.positions.iter().map(|p| unit([0.0, -0.3 * p[1].cos(), 1.0]).unwrap()).collect();
    let est = estimate(&m, &EstimateOptions::default()).unwrap();
    let nerr = normal_errors(&est, &normals);
    let rerr = ruling_errors(&est, &vec![[1.0, 0.0, 0.0]; normals.len()]);
    let s = segment(&m, &est, &SegmentOptions::default()).unwrap();
    report("wavy cylinder", &est, &s, nerr, rerr);
    assert!(nerr.1 < 0.2, "{nerr:?}");
    check_partition(&m, &est, &s, 60.0);
    assert!(curved(&s) >= 4, "{:?}", s.summary);
    // no curved piece reaches across an inflection line by more than two grid rows
    let h = 4.0 * PI / 160.0;
    for g in s.segments.iter().filter(|g| !g.is_planar()) {
        let ys: Vec<f64> = g.vertices.iter().map(|&v| m.positions[v as usize][1]).collect();
        let (lo, hi) = ys.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| (a.min(y), b.max(y)));
        for k in 1..4 {
            let yk = k as f64 * PI;
            assert!(!(lo < yk - 2.0 * h && hi > yk + 2.0 * h), "a segment spans y in [{lo}, {hi}] across the inflection at {yk}");
        }
    }
    let rev = worst_reversal(&est, &s, &rows_of(&params, false));
    assert!(rev < 1e-6, "t reverses by {rev}");
}

#[test]
fn noisy_cone() {
    let (mut m, params, normals, rulings) = cone(PI, 72, 24);
    add_noise(&mut m, 1e-3, 12345);
    let naive = normal_errors_of(&area_weighted_normals(&m), &normals);
    let est = estimate(&m, &EstimateOptions::default()).unwrap();
    let nerr = normal_errors(&est, &normals);
    let rerr = ruling_errors(&est, &rulings);
    let s = segment(&m, &est, &SegmentOptions::default()).unwrap();
    report("noisy cone", &est, &s, nerr, rerr);
    for method in [RulingMethod::NormalCovariance, RulingMethod::Curvature] {
        let e2 = estimate(&m, &EstimateOptions { ruling_method: method, ..Default::default() }).unwrap();
        let r2 = ruling_errors(&e2, &rulings);
        println!("noisy cone, {method:?}: rulings decided {:.0}% mean {:.3}° max {:.3}°", 100.0 * r2.0, r2.1, r2.2);
    }
    println!("noisy cone: area-weighted face normals mean {:.3}° max {:.3}°", naive.0, naive.1);
    assert!(nerr.0 < 1.5, "{nerr:?}");
    assert!(nerr.0 < 0.5 * naive.0, "plane-fit normals {nerr:?} not better than area-weighted {naive:?}");
    assert!(rerr.1 < 5.0, "{rerr:?}");
    check_partition(&m, &est, &s, 60.0);
    assert!(s.segments.len() <= 4, "{:?}", s.summary);
    for g in s.segments.iter().filter(|g| !g.is_planar()) {
        assert!(g.stats.t_reversal_fraction < 0.05, "{:?}", g.stats);
    }
    let rev = worst_reversal(&est, &s, &rows_of(&params, true));
    println!("noisy cone: worst t reversal {rev:.4} of the t range");
    assert!(rev < 0.1);
    // noise inflates the angle defect, not the significant quadric curvature
    println!("noisy cone: Σ|defect| {:.3}, ∫|K_fit| {:.4}", est.summary.total_abs_defect, est.summary.fit_abs_curvature);
    assert!(est.summary.fit_abs_curvature < 0.1);
}

#[test]
fn noisy_fine_cone() {
    // twice the resolution at the same noise: face normals get twice as noisy
    let (mut m, params, normals, _) = cone(PI, 144, 48);
    // near the apex the noise reaches half the edge length: triangles fold
    add_noise(&mut m, 1e-3, 777);
    let naive = normal_errors_of(&area_weighted_normals(&m), &normals);
    let est = estimate(&m, &EstimateOptions::default()).unwrap();
    let nerr = normal_errors(&est, &normals);
    let s = segment(&m, &est, &SegmentOptions::default()).unwrap();
    report("noisy fine cone", &est, &s, nerr, (0.0, 0.0, 0.0));
    println!("noisy fine cone: area-weighted face normals mean {:.3}° max {:.3}°", naive.0, naive.1);
    assert!(nerr.0 < 1.5, "{nerr:?}");
    check_partition(&m, &est, &s, 60.0);
    assert!(s.segments.len() <= 4, "{:?}", s.summary);
    // single steps may reverse by the noise (a 5° normal error moves t by ~0.1), but
    // t keeps its direction across the rulings
    let rev = worst_reversal(&est, &s, &rows_of(&params, true));
    println!("noisy fine cone: worst t reversal {rev:.4} of the t range");
    for g in s.segments.iter().filter(|g| !g.is_planar()) {
        println!("noisy fine cone: curved segment of {} triangles, t reversal fraction {:.4}", g.triangles.len(), g.stats.t_reversal_fraction);
        assert!(g.stats.t_reversal_fraction < 0.05, "{:?}", g.stats);
    }
    let big: f64 = s.segments.iter().filter(|g| !g.is_planar() && g.stats.area > 0.1 * est.summary.total_area).map(|g| g.stats.area).sum();
    assert!(big > 0.95 * est.summary.total_area, "the two main pieces hold {big} of {}", est.summary.total_area);
}

fn normal_errors_of(n: &[[f64; 3]], exact: &[[f64; 3]]) -> (f64, f64) {
    let errs: Vec<f64> = n.iter().zip(exact).map(|(a, b)| angle_deg(*a, *b).min(180.0 - angle_deg(*a, *b))).collect();
    (errs.iter().sum::<f64>() / errs.len() as f64, errs.iter().cloned().fold(0.0, f64::max))
}

#[test]
fn bracket_plane_bend_plane() {
    // flange (20) + 90° bend of radius 8 + flange (20), width 30 along x
    let r = 8.0;
    let arc = r * PI / 2.0;
    let total = 20.0 + arc + 20.0;
    let (m, _) = grid(30, 53, false, |u, v| {
        let x = 30.0 * u;
        let s = total * v;
        if s <= 20.0 {
            [x, s - 20.0, 0.0]
        } else if s <= 20.0 + arc {
            let th = (s - 20.0) / r;
            [x, r * th.sin(), r - r * th.cos()]
        } else {
            [x, r, r + (s - 20.0 - arc)]
        }
    });
    let est = estimate(&m, &EstimateOptions::default()).unwrap();
    let s = segment(&m, &est, &SegmentOptions::default()).unwrap();
    report("bracket", &est, &s, (0.0, 0.0), (0.0, 0.0, 0.0));
    check_partition(&m, &est, &s, 60.0);
    assert_eq!(s.segments.len(), 3, "{:?}", s.summary);
    assert_eq!(planar(&s), 2);
    assert_eq!(curved(&s), 1);
    let mut normals: Vec<[f64; 3]> = s
        .segments
        .iter()
        .filter_map(|g| match g.kind {
            SegmentKind::Planar { normal, .. } => Some(normal),
            SegmentKind::Curved => None,
        })
        .collect();
    normals.sort_by(|a, b| a[2].abs().total_cmp(&b[2].abs()));
    assert!(line_angle_deg(normals[0], [0.0, 1.0, 0.0]) < 1e-6);
    assert!(line_angle_deg(normals[1], [0.0, 0.0, 1.0]) < 1e-6);
    for g in &s.segments {
        if g.is_planar() {
            assert!(g.stats.plane_max_deviation <= s.summary.plane_tol);
        } else {
            let (lo, hi) = g.t_range.unwrap();
            // the bend turns the normals by (almost) 90°
            let turn = (hi.atan() - lo.atan()).to_degrees();
            assert!(turn > 80.0 && turn <= 90.0 + 1e-6, "bend turns {turn}°");
            assert_eq!(g.neighbours.len(), 2);
            assert!(g.neighbours.iter().all(|n| !n.sharp && n.chains.len() == 1 && n.chains[0].len() >= 31));
        }
    }
}

#[test]
fn box_six_planar_faces() {
    // each face generated on its own (split vertices along the edges), then welded
    let (a, b, c) = (2.0, 3.0, 4.0);
    let mut m = Mesh::default();
    let faces: [([f64; 3], [f64; 3], [f64; 3]); 6] = [
        ([0.0, 0.0, 0.0], [0.0, b, 0.0], [a, 0.0, 0.0]),
        ([0.0, 0.0, c], [a, 0.0, 0.0], [0.0, b, 0.0]),
        ([0.0, 0.0, 0.0], [a, 0.0, 0.0], [0.0, 0.0, c]),
        ([0.0, b, 0.0], [0.0, 0.0, c], [a, 0.0, 0.0]),
        ([0.0, 0.0, 0.0], [0.0, 0.0, c], [0.0, b, 0.0]),
        ([a, 0.0, 0.0], [0.0, b, 0.0], [0.0, 0.0, c]),
    ];
    for (o, du, dv) in faces {
        let (f, _) = grid(8, 8, false, |u, v| [o[0] + u * du[0] + v * dv[0], o[1] + u * du[1] + v * dv[1], o[2] + u * du[2] + v * dv[2]]);
        let base = m.positions.len() as u32;
        m.positions.extend(f.positions);
        m.triangles.extend(f.triangles.iter().map(|t| [t[0] + base, t[1] + base, t[2] + base]));
    }
    let n_in = m.positions.len();
    let (w, st) = weld(&m, WELD_REL_TOL * m.bbox_diagonal());
    println!("box weld: {st:?}");
    // 6·81 vertices; the 12 edges hold 7 interior vertices each twice, the 8 corners thrice
    assert_eq!(n_in - st.vertices_out, 12 * 7 + 8 * 2);
    assert_eq!(w.positions.len(), 6 * 81 - (12 * 7 + 8 * 2));
    assert_eq!(st.degenerate_triangles + st.duplicate_triangles + st.invalid_triangles, 0);
    let est = estimate(&w, &EstimateOptions::default()).unwrap();
    assert_eq!(est.summary.sharp_edges, 12 * 8);
    assert_eq!(est.summary.boundary_edges, 0);
    assert_eq!(est.summary.reoriented_triangles, 0);
    // the corners hold 8 × π/2 = 4π, nothing else
    assert!((est.summary.total_defect - 4.0 * PI).abs() < 1e-9);
    assert!(est.summary.smooth_abs_defect < 1e-9);
    let s = segment(&w, &est, &SegmentOptions::default()).unwrap();
    report("box", &est, &s, (0.0, 0.0), (0.0, 0.0, 0.0));
    check_partition(&w, &est, &s, 60.0);
    assert_eq!(s.segments.len(), 6, "{:?}", s.summary);
    assert_eq!(planar(&s), 6);
    let centre = [a / 2.0, b / 2.0, c / 2.0];
    for g in &s.segments {
        assert_eq!(g.triangles.len(), 128);
        assert_eq!(g.neighbours.len(), 4);
        assert!(g.neighbours.iter().all(|n| n.sharp && n.shared_edges == 8));
        assert!(g.stats.integrated_abs_defect < 1e-12);
        assert!(g.stats.max_normal_angle_deg < 1e-9);
        assert_eq!(g.boundary_loops.len(), 1);
        assert_eq!(g.boundary_loops[0].len(), 32);
        if let SegmentKind::Planar { normal, offset } = g.kind {
            // outward normals
            assert!(dot(normal, sub(g.frame.origin, centre)) > 0.0);
            assert!((dot(normal, g.frame.origin) - offset).abs() < 1e-12);
        }
    }
}

#[test]
fn hyperbolic_paraboloid_is_reported_non_developable() {
    let (m, params) = grid(40, 40, false, |u, v| {
        let (x, y) = (2.0 * u - 1.0, 2.0 * v - 1.0);
        [x, y, x * y]
    });
    let est = estimate(&m, &EstimateOptions::default()).unwrap();
    let normals: Vec<[f64; 3]> = m.positions.iter().map(|p| unit([-p[1], -p[0], 1.0]).unwrap()).collect();
    let nerr = normal_errors(&est, &normals);
    let s = segment(&m, &est, &SegmentOptions::default()).unwrap();
    report("hypar z = xy", &est, &s, nerr, (0.0, 0.0, 0.0));
    check_partition(&m, &est, &s, 60.0);
    // ∫|K| dA over the interior: ∫∫ (1 + x² + y²)^(-3/2) dx dy
    let mut exact = 0.0;
    let n = 400;
    let lim = 1.0 - 1.0 / 40.0; // the boundary ring of vertices carries no defect
    for i in 0..n {
        for j in 0..n {
            let x = -lim + 2.0 * lim * (i as f64 + 0.5) / n as f64;
            let y = -lim + 2.0 * lim * (j as f64 + 0.5) / n as f64;
            exact += (1.0 + x * x + y * y).powf(-1.5) * (2.0 * lim / n as f64).powi(2);
        }
    }
    let measured = est.summary.total_abs_defect;
    println!("hypar: Σ|defect| {measured:.4} vs ∫|K| dA {exact:.4}; segments' Σ {:.4}", s.summary.integrated_abs_defect);
    assert!((measured / exact - 1.0).abs() < 0.05, "{measured} vs {exact}");
    assert!(est.summary.total_defect < -2.0);
    println!("hypar: ∫|K_fit| {:.4}", est.summary.fit_abs_curvature);
    assert!((est.summary.fit_abs_curvature / exact - 1.0).abs() < 0.1);
    assert!(s.summary.integrated_abs_defect > 1.0);
    assert!(nerr.0 < 0.1);
    // the saddle has no ruling field: most rulings stay undecided
    let decided = est.rulings[..params.len()].iter().filter(|r| r.is_some()).count();
    assert!((decided as f64) < 0.5 * params.len() as f64, "{decided} rulings decided on a saddle");
}

#[test]
fn curvature_ruling_method_agrees() {
    let (m, _, _, rulings) = cone(PI / 2.0, 40, 20);
    let opts = EstimateOptions { ruling_method: RulingMethod::Curvature, ..Default::default() };
    let est = estimate(&m, &opts).unwrap();
    let rerr = ruling_errors(&est, &rulings);
    println!("cone, curvature rulings: decided {:.0}% mean {:.4}° max {:.4}°", 100.0 * rerr.0, rerr.1, rerr.2);
    assert!(rerr.0 > 0.95 && rerr.1 < 0.5, "{rerr:?}");
}

#[test]
fn split_seams_are_welded() {
    // a cylinder whose seam vertices are duplicated, as glTF/STL exporters do
    let (mut m, _) = grid(32, 6, false, |u, v| {
        let a = 2.0 * PI * u;
        [a.cos(), a.sin(), 2.0 * v]
    });
    // make the seam exact (sin 2π is not exactly 0)
    for j in 0..=6 {
        let (first, last) = (j * 33, j * 33 + 32);
        m.positions[last] = m.positions[first];
    }
    let before = estimate(&m, &EstimateOptions::default()).unwrap();
    assert_eq!(before.summary.boundary_edges, 2 * 32 + 2 * 6);
    let (w, st) = weld(&m, WELD_REL_TOL * m.bbox_diagonal());
    assert_eq!(st.merged_vertices, 7);
    let est = estimate(&w, &EstimateOptions::default()).unwrap();
    assert_eq!(est.summary.boundary_edges, 2 * 32);
    let s = segment(&w, &est, &SegmentOptions::default()).unwrap();
    check_partition(&w, &est, &s, 60.0);
}

#[test]
fn bad_input_is_a_typed_error() {
    let m = Mesh::default();
    assert!(matches!(estimate(&m, &EstimateOptions::default()), Err(torse::Error::Geometry(ref s)) if s == "empty mesh"));
    let (mut g, _) = grid(4, 4, false, |u, v| [u, v, 0.0]);
    g.positions[3][2] = f64::NAN;
    assert!(matches!(estimate(&g, &EstimateOptions::default()), Err(torse::Error::NonFinite(_))));
    let (w, st) = weld(&g, 1e-9);
    assert_eq!(st.vertices_in, g.positions.len());
    assert!(w.positions.len() <= g.positions.len());
    let (g2, _) = grid(4, 4, false, |u, v| [u, v, 0.0]);
    let est = estimate(&g2, &EstimateOptions::default()).unwrap();
    let bad = SegmentOptions { gamma0_deg: 95.0, ..Default::default() };
    assert!(matches!(segment(&g2, &est, &bad), Err(torse::Error::Geometry(_))));
}

#[test]
fn parallel_path_matches_serial() {
    let (m, _, _, _) = cone(PI / 2.0, 300, 200);
    assert!(m.positions.len() > 50_000);
    let par = estimate(&m, &EstimateOptions::default()).unwrap();
    let ser = estimate(&m, &EstimateOptions { parallel_threshold: usize::MAX, ..Default::default() }).unwrap();
    assert_eq!(par.normals, ser.normals);
    assert_eq!(par.rulings, ser.rulings);
}

// ---------------------------------------------------------------------------
// real models
// ---------------------------------------------------------------------------

fn model(rel: &str) -> Mesh {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/models").join(rel);
    assert!(path.exists(), "{rel}: fixture missing at {}", path.display());
    let limits = torse::io::limits::ImportLimits::default();
    let imported = if rel.ends_with(".obj") { torse::io::obj::read_obj(&path, &limits) } else { torse::io::gltf::read_gltf(&path, &limits) };
    let m = imported.unwrap_or_else(|e| panic!("{rel}: {e}")).mesh;
    let (w, _) = weld(&m, WELD_REL_TOL * m.bbox_diagonal());
    w
}

#[test]
fn real_tube_obj() {
    let m = model("trimesh/tube.obj");
    let est = estimate(&m, &EstimateOptions::default()).unwrap();
    let s = segment(&m, &est, &SegmentOptions::default()).unwrap();
    report("tube.obj", &est, &s, (0.0, 0.0), (0.0, 0.0, 0.0));
    check_partition(&m, &est, &s, 60.0);
    // two annular ends are planar; the walls are curved and carry no defect
    assert!(planar(&s) >= 2, "{:?}", s.summary);
    for g in s.segments.iter().filter(|g| !g.is_planar()) {
        assert!(g.stats.integrated_abs_defect < 1e-6, "{:?}", g.stats);
    }
}

#[test]
fn real_capsule_caps_hold_the_curvature() {
    let m = model("trimesh/capsule.obj");
    let est = estimate(&m, &EstimateOptions::default()).unwrap();
    let s = segment(&m, &est, &SegmentOptions::default()).unwrap();
    report("capsule.obj", &est, &s, (0.0, 0.0), (0.0, 0.0, 0.0));
    check_partition(&m, &est, &s, 60.0);
    println!("capsule: max per-vertex |defect| {:.4}, total {:.4} (4π = {:.4})", est.summary.max_abs_defect, est.summary.total_abs_defect, 4.0 * PI);
    assert!(est.summary.max_abs_defect < 0.01);
    assert!((est.summary.total_defect - 4.0 * PI).abs() < 1e-6);
    // per region: the pieces of the caps hold (nearly) all of it
    let held: f64 = s.segments.iter().map(|g| g.stats.integrated_abs_defect).sum();
    let worst = s.segments.iter().map(|g| g.stats.integrated_abs_defect).fold(0.0, f64::max);
    println!("capsule: segments hold Σ|defect| {held:.4}, the largest piece {worst:.4}; {} segments", s.segments.len());
    assert!(worst > 0.3);
}

#[test]
fn real_torus_magnitude_not_sum() {
    let m = model("openmaterial/torus_gold.gltf");
    let est = estimate(&m, &EstimateOptions::default()).unwrap();
    println!("torus: Σ defect {:.2e}, Σ|defect| {:.3}", est.summary.total_defect, est.summary.total_abs_defect);
    assert!(est.summary.total_defect.abs() < 1e-6);
    assert!(est.summary.total_abs_defect > 5.0);
    let s = segment(&m, &est, &SegmentOptions::default()).unwrap();
    check_partition(&m, &est, &s, 60.0);
    assert!(s.summary.integrated_abs_defect > 1.0);
}

#[test]
fn real_cone_gltf() {
    let m = model("openmaterial/cone_gold.gltf");
    let est = estimate(&m, &EstimateOptions::default()).unwrap();
    let s = segment(&m, &est, &SegmentOptions::default()).unwrap();
    report("cone_gold.gltf", &est, &s, (0.0, 0.0), (0.0, 0.0, 0.0));
    check_partition(&m, &est, &s, 60.0);
    // the base disk is one planar face; the side is curved
    assert_eq!(planar(&s), 1, "{:?}", s.summary);
    assert!(curved(&s) >= 2);
}

#[test]
fn real_open_box_obj() {
    let m = model("odedstein-meshes/cube_no_bottom.obj");
    let est = estimate(&m, &EstimateOptions::default()).unwrap();
    let s = segment(&m, &est, &SegmentOptions::default()).unwrap();
    report("cube_no_bottom.obj", &est, &s, (0.0, 0.0), (0.0, 0.0, 0.0));
    check_partition(&m, &est, &s, 60.0);
    assert_eq!(s.segments.len(), 5);
    assert_eq!(planar(&s), 5);
}

// ---------------------------------------------------------------------------
// arbitrary input never panics
// ---------------------------------------------------------------------------

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
    #[test]
    fn arbitrary_meshes_do_not_panic(
        pts in proptest::collection::vec((-3i32..3, -3i32..3, -3i32..3), 3..40),
        tris in proptest::collection::vec((0u32..45, 0u32..45, 0u32..45), 1..60),
    ) {
        // coarse integer coordinates give duplicates, collinear and non-manifold cases
        let mesh = Mesh {
            positions: pts.iter().map(|&(x, y, z)| [x as f64 * 0.5, y as f64 * 0.5, z as f64 * 0.5]).collect(),
            triangles: tris.iter().map(|&(a, b, c)| [a, b, c]).collect(),
            ..Default::default()
        };
        let (w, st) = weld(&mesh, 1e-9);
        proptest::prop_assert_eq!(st.triangles_out, w.triangles.len());
        if let Ok(est) = estimate(&w, &EstimateOptions::default()) {
            let s = segment(&w, &est, &SegmentOptions::default()).unwrap();
            let mut count = vec![0; w.triangles.len()];
            for g in &s.segments {
                for &t in &g.triangles {
                    count[t as usize] += 1;
                }
                if !g.is_planar() {
                    let _ = point_data(&w, &est, g, &PointDataOptions::default());
                }
            }
            proptest::prop_assert!(count.iter().all(|&c| c == 1));
        }
        // the unwelded mesh either fails with a typed error or works
        if let Ok(est) = estimate(&mesh, &EstimateOptions::default()) {
            let _ = segment(&mesh, &est, &SegmentOptions::default());
        }
    }
}
