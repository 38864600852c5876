//! Stage 1c, settling the creases: takes the mesh and the first topology, slots and
//! pass 1 (creases by the dihedral angle alone) and returns them after the two
//! refinements that need pass 1 ([`Settled`]): creases that the position noise
//! explains turn smooth, and creases that fade out are continued
//! ([`Topology::extend_fading_creases`]); slots and pass 1 are redone after each
//! change. Also the mesh's noise level, the median residual of the healthy fits.
use super::passes::{run_pass1, Pass1s};
use super::slots::Slots;
use super::topology::{EdgeKind, Topology, NO_TRIANGLE};
use super::{median, EstimateOptions};
use crate::geom::{norm, sub};
use crate::mesh::Mesh;
use rayon::prelude::*;

/// Largest noise level (the local fits' median residual), relative to the mean
/// longest edge of the triangles, at which fading creases are continued
/// (`Topology::extend_fading_creases`): a scan's noise of a few per cent of its
/// edges gives every vertex an angle defect of that order.
pub const FADING_CREASE_NOISE_REL: f64 = 0.01;

/// The largest share of vertices off the creases and the boundary at which a mesh
/// counts as hull-like (its vertices on its edge curves, see `estimate`): an oloid's
/// hull has a few such vertices near each end of its edge arcs.
pub const HULL_LIKE_OFF_CREASE_SHARE: f64 = 0.25;

/// The mean over the (non-degenerate) triangles of their longest edge.
fn mean_longest_edge(mesh: &Mesh, topo: &Topology) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (t, tri) in mesh.triangles.iter().enumerate() {
        if topo.degenerate[t] {
            continue;
        }
        let p = tri.map(|v| mesh.positions[v as usize]);
        sum += norm(sub(p[1], p[0])).max(norm(sub(p[2], p[1]))).max(norm(sub(p[0], p[2])));
        n += 1;
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// What [`settle_creases`] returns: the final topology, slots and pass 1, and the
/// noise level (the median residual of the well-determined first-pass fits).
pub(super) struct Settled {
    pub(super) topo: Topology,
    pub(super) slots: Slots,
    pub(super) p1: Pass1s,
    pub(super) sigma: f64,
}

/// Settles the creases of `first` (the topology from the dihedral angles, its slots
/// and pass 1), see the module documentation. `sharp_cos` is the cosine of the
/// sharp-edge angle; `parallel` runs the parts on rayon (the same result).
pub(super) fn settle_creases(mesh: &Mesh, opts: &EstimateOptions, sharp_cos: f64, parallel: bool, first: (Topology, Slots, Pass1s)) -> Settled {
    let (mut topo, mut slots, mut p1) = first;
    // creases that position noise explains are not creases: with the noise level of
    // this first pass, classify again and redo the pass if anything changed
    // (the noise at an edge: the median residual over the mesh, unless a
    // well-determined fit at one of its endpoints is exact, far below that: an exact
    // plane on one side keeps a crease however coarse the other side is)
    let healthy = |p1: &Pass1s, s: usize| p1.count[s] as usize >= opts.min_neighbours.max(9) && p1.kappa_sigma[s].is_finite();
    let healthy_residuals: Vec<f64> = if parallel {
        (0..p1.count.len()).into_par_iter().with_min_len(4096).filter(|&s| healthy(&p1, s)).map(|s| p1.residual[s]).collect()
    } else {
        (0..p1.count.len()).filter(|&s| healthy(&p1, s)).map(|s| p1.residual[s]).collect()
    };
    let sigma = median(healthy_residuals);
    let edge_sigma = |t: usize, k: usize| {
        let tri = mesh.triangles[t];
        let ends = [tri[k], tri[(k + 1) % 3]];
        let mut best = f64::INFINITY;
        let u = topo.adjacent[t][k];
        for tt in [t as u32, u] {
            if tt == NO_TRIANGLE {
                continue;
            }
            let tt = tt as usize;
            for c in 0..3 {
                if ends.contains(&mesh.triangles[tt][c]) {
                    let x = slots.corner_slots[tt][c] as usize;
                    if healthy(&p1, x) {
                        best = best.min(p1.residual[x]);
                    }
                }
            }
        }
        // a side far below the mesh's noise level is exact (a plane of a CAD
        // model): noise would show on both sides, so the crease is real
        if best < 0.1 * sigma {
            best
        } else {
            sigma
        }
    };
    // (noise only turns creases smooth: without any there is nothing to redo)
    let any_sharp = if parallel {
        topo.edge_kind.par_iter().with_min_len(4096).any(|k| k.contains(&EdgeKind::Sharp))
    } else {
        topo.edge_kind.iter().any(|k| k.contains(&EdgeKind::Sharp))
    };
    // a mesh whose vertices nearly all lie on its creases or its boundary (a hull of
    // points on edge curves, a coarse faceted band) has no smooth region for noise to
    // show in: its local fits' residuals measure its facets, and its creases stay as
    // found
    let hull_like = !opts.noise_free && topo.off_crease_share(mesh) <= HULL_LIKE_OFF_CREASE_SHARE;
    if sigma > 0.0 && any_sharp && !opts.noise_free && !hull_like {
        let refined = topo.classify_creases(mesh, sharp_cos, &edge_sigma, parallel);
        if refined != topo.edge_kind {
            topo.edge_kind = refined;
            slots = Slots::build(mesh, &topo, parallel);
            p1 = run_pass1(mesh, &topo, &slots, opts, parallel);
        }
    }
    // creases that fade out, continued where the mesh is clean: noise puts angle
    // defects at every vertex, and a crease would wander along them (a CAD model's
    // faces meet along their edges, which its samples carry already)
    if !opts.noise_free && (hull_like || sigma < FADING_CREASE_NOISE_REL * mean_longest_edge(mesh, &topo)) {
        let before = topo.edge_kind.clone();
        topo.extend_fading_creases(mesh);
        if topo.edge_kind != before {
            slots = Slots::build(mesh, &topo, parallel);
            p1 = run_pass1(mesh, &topo, &slots, opts, parallel);
        }
    }
    Settled { topo, slots, p1, sigma }
}
