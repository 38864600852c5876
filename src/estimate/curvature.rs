//! Stage 4, curvature: angle defects and the mesh-wide figures. Takes the mesh and
//! its [`Topology`] (and pass 1's curvatures), returns per vertex the corner-angle
//! sums, barycentric areas and boundary flags, the angle defects and discrete
//! Gaussian curvatures, the fits' Gaussian curvature per slot, and the edge counts
//! and lengths of the [`EstimateSummary`]. [`AngleSum`] adds a vertex's corner
//! angles with one `atan2`.
use super::topology::{map_range, EdgeKind, Topology, NO_TRIANGLE};
use super::EstimateSummary;
use crate::geom::{cross, dot, norm, sub};
use crate::mesh::Mesh;
use rayon::prelude::*;
use std::f64::consts::PI;

/// Interior angle of triangle `t` at corner `c`.
pub(super) fn corner_angle(mesh: &Mesh, t: usize, c: usize) -> f64 {
    let (a, b) = corner_vectors(mesh, t, c);
    norm(cross(a, b)).atan2(dot(a, b))
}

/// The edge vectors of triangle `t` from its corner `c`: to the next corner, to the
/// one after.
#[inline]
fn corner_vectors(mesh: &Mesh, t: usize, c: usize) -> ([f64; 3], [f64; 3]) {
    let tri = mesh.triangles[t];
    let p = mesh.positions[tri[c] as usize];
    (sub(mesh.positions[tri[(c + 1) % 3] as usize], p), sub(mesh.positions[tri[(c + 2) % 3] as usize], p))
}

/// The sum of corner angles `θₖ = atan2(|aₖ × bₖ|, aₖ · bₖ) ∈ [0, π]` at a vertex,
/// with one `atan2` in all instead of one per corner: the complex numbers
/// `zₖ = aₖ · bₖ + i |aₖ × bₖ|` (argument θₖ) are multiplied, and the turns the
/// product's argument completes are counted. A factor turns the product by at most
/// π, so a turn is completed exactly when it moves from the lower half-plane
/// (argument in [π, 2π)) to the upper one (argument in [0, π)).
#[derive(Clone, Copy)]
pub(super) struct AngleSum {
    re: f64,
    im: f64,
    turns: u32,
}

impl Default for AngleSum {
    fn default() -> Self {
        AngleSum { re: 1.0, im: 0.0, turns: 0 }
    }
}

impl AngleSum {
    /// Whether the argument of `re + i im` lies in [π, 2π).
    #[inline]
    fn lower(re: f64, im: f64) -> bool {
        im < 0.0 || (im == 0.0 && re < 0.0)
    }

    /// Adds the angle `atan2(|a × b|, a · b)` between `a` and `b`.
    #[inline]
    pub(super) fn add(&mut self, (a, b): ([f64; 3], [f64; 3])) {
        let (mut c, mut s) = (dot(a, b), norm(cross(a, b)));
        let mz = c.abs().max(s);
        if mz == 0.0 {
            // a zero edge: atan2(0, ±0) is 0 or π by the sign of the zero
            if c.is_sign_positive() {
                return;
            }
            (c, s) = (-1.0, 0.0);
        } else if !(1e-100..=1e100).contains(&mz) {
            (c, s) = (c / mz, s / mz);
        }
        let was_lower = Self::lower(self.re, self.im);
        let (re, im) = (self.re * c - self.im * s, self.re * s + self.im * c);
        // kept near unit size (the factors' sizes are |a||b|, far from 1 for models
        // in small or large units)
        let m = re.abs().max(im.abs());
        (self.re, self.im) = if (1e-100..=1e100).contains(&m) { (re, im) } else { (re / m, im / m) };
        if was_lower && !Self::lower(self.re, self.im) {
            self.turns += 1;
        }
    }

    /// The sum `Σ θₖ`.
    pub(super) fn total(&self) -> f64 {
        let arg = self.im.atan2(self.re);
        let arg = if Self::lower(self.re, self.im) && arg < 0.0 { arg + 2.0 * PI } else { arg };
        arg + 2.0 * PI * self.turns as f64
    }
}

/// The corner-angle sum ([`AngleSum`]), barycentric area and boundary flag (on a
/// boundary or non-manifold edge) of every vertex, `(angle_sum, vertex_area,
/// on_boundary)`.
pub(super) fn vertex_angle_sums(mesh: &Mesh, topo: &Topology, parallel: bool) -> (Vec<f64>, Vec<f64>, Vec<bool>) {
    let nv = mesh.positions.len();
    // per vertex over its (non-degenerate) triangles in increasing order: the sums
    // of a loop over the triangles; every corner's angle is computed once, here
    let per_vertex = |v: usize| -> (f64, (f64, bool)) {
        let (mut angle, mut area, mut boundary) = (AngleSum::default(), 0.0, false);
        for &t in topo.triangles_of(v) {
            let t = t as usize;
            let tri = mesh.triangles[t];
            let c = tri.iter().position(|&u| u as usize == v).unwrap_or(0);
            angle.add(corner_vectors(mesh, t, c));
            area += topo.areas[t] / 3.0;
            // the edges at v: c (from v) and c + 2 (to v)
            for k in [c, (c + 2) % 3] {
                boundary |= matches!(topo.edge_kind[t][k], EdgeKind::Boundary | EdgeKind::NonManifold);
            }
        }
        (angle.total(), (area, boundary))
    };
    type Sums = (Vec<f64>, (Vec<f64>, Vec<bool>));
    let (angle_sum, (vertex_area, on_boundary)): Sums =
        if parallel { (0..nv).into_par_iter().with_min_len(4096).map(per_vertex).unzip() } else { (0..nv).map(per_vertex).unzip() };
    (angle_sum, vertex_area, on_boundary)
}

/// The edges of the mesh by kind, `[all, sharp, boundary, non-manifold]`.
pub(super) fn edge_kind_counts(topo: &Topology, parallel: bool) -> [usize; 4] {
    let nt = topo.adjacent.len();
    // each edge once (from its lower triangle, or its only one): the kinds counted
    // on all threads, the lengths summed in order
    let kinds_of = |t: usize| -> [usize; 4] {
        let mut count = [0usize; 4];
        if topo.degenerate[t] {
            return count;
        }
        for c in 0..3 {
            let u = topo.adjacent[t][c];
            if u == NO_TRIANGLE || (u as usize) > t {
                count[0] += 1;
                match topo.edge_kind[t][c] {
                    EdgeKind::Sharp => count[1] += 1,
                    EdgeKind::Boundary => count[2] += 1,
                    EdgeKind::NonManifold => count[3] += 1,
                    EdgeKind::Smooth => {}
                }
            }
        }
        count
    };
    let plus = |a: [usize; 4], b: [usize; 4]| std::array::from_fn(|k| a[k] + b[k]);
    if parallel {
        (0..nt).into_par_iter().with_min_len(4096).map(kinds_of).reduce(|| [0; 4], plus)
    } else {
        (0..nt).map(kinds_of).fold([0; 4], plus)
    }
}

/// The sum of the lengths of all edges (each once), in triangle order whether or
/// not it runs in parallel (the same sum).
pub(super) fn edge_length_sum(mesh: &Mesh, topo: &Topology, parallel: bool) -> f64 {
    let nt = mesh.triangles.len();
    // the edge lengths of triangles `range`, in order
    let edge_lengths = |range: std::ops::Range<usize>, out: &mut Vec<f64>| {
        for t in range {
            if topo.degenerate[t] {
                continue;
            }
            let tri = mesh.triangles[t];
            for c in 0..3 {
                let u = topo.adjacent[t][c];
                if u == NO_TRIANGLE || (u as usize) > t {
                    out.push(norm(sub(mesh.positions[tri[(c + 1) % 3] as usize], mesh.positions[tri[c] as usize])));
                }
            }
        }
    };
    // measured on all threads a round of blocks at a time, summed in order
    let mut edge_len_sum = 0.0;
    const BLOCK: usize = 8192;
    let round = if parallel { 64 * BLOCK } else { nt.max(1) };
    for start in (0..nt).step_by(round) {
        let end = (start + round).min(nt);
        let lengths: Vec<Vec<f64>> = if parallel {
            (start..end)
                .into_par_iter()
                .step_by(BLOCK)
                .map(|b| {
                    let mut out = Vec::with_capacity(3 * BLOCK);
                    edge_lengths(b..(b + BLOCK).min(end), &mut out);
                    out
                })
                .collect()
        } else {
            let mut out = Vec::new();
            edge_lengths(start..end, &mut out);
            vec![out]
        };
        for l in lengths.iter().flatten() {
            edge_len_sum += l;
        }
    }
    edge_len_sum
}

/// Marks the vertices of degenerate triangles as boundary vertices; returns the
/// number of degenerate triangles.
pub(super) fn mark_degenerate(mesh: &Mesh, topo: &Topology, on_boundary: &mut [bool]) -> usize {
    let mut degenerate_triangles = 0;
    for (t, tri) in mesh.triangles.iter().enumerate() {
        if topo.degenerate[t] {
            degenerate_triangles += 1;
            for &v in tri {
                on_boundary[v as usize] = true;
            }
        }
    }
    degenerate_triangles
}

/// The angle defect `2π − Σθ` and discrete Gaussian curvature (defect / area) of
/// every interior vertex, `(angle_defect, gaussian_curvature)` (0 elsewhere);
/// counts the isolated vertices and sums the defects into `summary`
/// (`total_defect`, `total_abs_defect`, `max_abs_defect`, `smooth_abs_defect`:
/// vertices with one slot, `slot_vertex[nv..]` being the extra ones).
pub(super) fn angle_defects(
    topo: &Topology,
    slot_vertex: &[u32],
    (angle_sum, vertex_area, on_boundary): (&[f64], &[f64], &[bool]),
    summary: &mut EstimateSummary,
) -> (Vec<f64>, Vec<f64>) {
    let nv = angle_sum.len();
    let mut angle_defect = vec![0.0; nv];
    let mut gaussian_curvature = vec![0.0; nv];
    let mut multi_slot = vec![false; nv];
    for &v in &slot_vertex[nv..] {
        multi_slot[v as usize] = true;
    }
    for v in 0..nv {
        if topo.triangles_of(v).is_empty() {
            summary.isolated_vertices += 1;
            continue;
        }
        if on_boundary[v] {
            continue;
        }
        let d = 2.0 * PI - angle_sum[v];
        angle_defect[v] = d;
        if vertex_area[v] > 0.0 {
            gaussian_curvature[v] = d / vertex_area[v];
        }
        summary.total_defect += d;
        summary.total_abs_defect += d.abs();
        summary.max_abs_defect = summary.max_abs_defect.max(d.abs());
        if !multi_slot[v] {
            summary.smooth_abs_defect += d.abs();
        }
    }
    (angle_defect, gaussian_curvature)
}

/// The Gaussian curvature `κ_major κ_minor` of every slot's local quadric, 0 unless
/// both curvatures differ from 0 by more than three predicted standard deviations,
/// and 0 on singular slots (see [`Estimates::fit_gaussian_curvature`](super::Estimates::fit_gaussian_curvature)).
pub(super) fn fit_gaussian_curvature(kappa: &[[f64; 2]], kappa_sigma: &[f64], singular: &[bool], parallel: bool) -> Vec<f64> {
    map_range(kappa.len(), parallel, |s| {
        let [k1, k2] = kappa[s];
        let sig = 3.0 * kappa_sigma[s];
        if !singular[s] && sig.is_finite() && k1.abs() > sig && k2.abs() > sig {
            k1 * k2
        } else {
            0.0
        }
    })
}
