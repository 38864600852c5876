//! Stage 2 and 3, the per-slot passes. Pass 1 ([`run_pass1`]) takes the mesh, its
//! topology and slots and returns per slot the adaptive local fit ([`Pass1s`]:
//! normal, curvatures, predicted errors, residual and the neighbourhood used); pass 2
//! ([`run_pass2`]) takes those normals and returns the rulings, their signal and
//! the normals' spread ([`Pass2s`]). Every slot is computed on its own, on rayon's
//! threads above the parallel threshold, with the same result.
use super::eigen2::sym2_eigen;
use super::jets::{local_fit, pca_normal, LocalFit};
use super::scratch::{Scratch, ScratchPool};
use super::slots::{Rings, Slots};
use super::topology::Topology;
use super::{EstimateOptions, RulingMethod};
use crate::geom::{add, any_orthogonal, cross, dot, norm, scale, sub, unit};
use crate::mesh::Mesh;
use rayon::prelude::*;

/// The local fit is repeated in the frame of its normal while that moves by more
/// than 0.2° (the cosine of that angle).
const REFIT_COS: f64 = 0.999_993_907;

/// Below this resultant length `|Σ A n| / Σ A` of the face normals around a vertex
/// (normals spread by more than ~45°) the vertex is singular.
const SINGULAR_RESULTANT: f64 = 0.7;

/// Read-only context of the per-slot work.
pub(super) struct Ctx<'a> {
    pub(super) mesh: &'a Mesh,
    pub(super) topo: &'a Topology,
    pub(super) slot_vertex: &'a [u32],
    /// triangles of each slot's sheet at its vertex
    pub(super) slot_tri_offsets: &'a [usize],
    pub(super) slot_tris: &'a [u32],
    pub(super) rings: &'a Rings,
    pub(super) opts: &'a EstimateOptions,
}

/// What pass 1 yields per slot: the fit, the neighbourhood radius, its size and ring
/// count, and whether the sheet's faces spread too far for a tangent plane.
type Pass1 = (LocalFit, f64, u32, u8, bool);

impl Ctx<'_> {
    fn slot_triangles(&self, s: usize) -> &[u32] {
        &self.slot_tris[self.slot_tri_offsets[s]..self.slot_tri_offsets[s + 1]]
    }

    /// Starts the neighbourhood of slot `s` (ring 0: the vertex itself).
    fn gather_start(&self, s: usize, sc: &mut Scratch) {
        let v = self.slot_vertex[s];
        sc.verts.clear();
        sc.pts.clear();
        sc.frontier.clear();
        sc.verts.insert(v);
        sc.pts.push((v, s as u32, 0.0));
        sc.frontier.push(s as u32);
        sc.rings = 0;
    }

    /// Adds the next topological ring: the corners of the sheets of the current
    /// frontier. Sheets never cross a crease, so neither does the neighbourhood.
    /// Returns false if nothing was added.
    fn gather_ring(&self, s: usize, sc: &mut Scratch) -> bool {
        let pv = self.mesh.positions[self.slot_vertex[s] as usize];
        let cap = self.opts.max_neighbours.max(3);
        sc.next.clear();
        let before = sc.pts.len();
        'rings: for i in 0..sc.frontier.len() {
            let f = sc.frontier[i] as usize;
            for &(u, su) in self.rings.of(f) {
                if sc.pts.len() >= cap {
                    break 'rings;
                }
                if sc.verts.insert(u) {
                    let d = sub(self.mesh.positions[u as usize], pv);
                    sc.pts.push((u, su, dot(d, d)));
                    sc.next.push(su);
                }
            }
        }
        std::mem::swap(&mut sc.frontier, &mut sc.next);
        sc.rings += 1;
        sc.pts.len() > before
    }

    /// The weighted world points of the neighbourhood and its radius.
    fn weighted_points(&self, sc: &mut Scratch) -> f64 {
        let r2max = sc.pts.iter().fold(0.0f64, |m, p| m.max(p.2));
        let big_r2 = 1.5625 * r2max;
        sc.wpts.clear();
        for &(u, _, d2) in &sc.pts {
            let w = if big_r2 > 0.0 { (1.0 - d2 / big_r2).powi(2) } else { 1.0 };
            sc.wpts.push((self.mesh.positions[u as usize], w));
        }
        r2max.sqrt()
    }

    /// Area-weighted oriented face normal of slot `s`'s sheet, and whether the
    /// sheet's face normals spread too far for a tangent plane (their resultant
    /// below [`SINGULAR_RESULTANT`] of the area).
    fn sheet_normal(&self, s: usize) -> ([f64; 3], bool) {
        let (mut n, mut a) = ([0.0; 3], 0.0);
        for &t in self.slot_triangles(s) {
            let tu = t as usize;
            n = add(n, scale(self.topo.face_normals[tu], self.topo.areas[tu]));
            a += self.topo.areas[tu];
        }
        (unit(n).unwrap_or([0.0; 3]), a > 0.0 && norm(n) < SINGULAR_RESULTANT * a)
    }

    /// Pass 1 for slot `s`: normal and curvature by the adaptive local fit.
    fn pass1(&self, s: usize, sc: &mut Scratch) -> Pass1 {
        let none = LocalFit { normal: [0.0; 3], kappa: [0.0; 2], major_dir: [0.0; 3], kappa_sigma: f64::INFINITY, normal_sigma: f64::INFINITY, residual: 0.0 };
        let (n_face, spread) = self.sheet_normal(s);
        let pv = self.mesh.positions[self.slot_vertex[s] as usize];
        let target = self.opts.target_normal_error_deg.to_radians();
        let max_rings = self.opts.max_rings.max(self.opts.rings).max(1);
        self.gather_start(s, sc);
        let mut more = true;
        for _ in 0..self.opts.rings.max(1) {
            more = self.gather_ring(s, sc);
        }
        let mut best: Option<Pass1> = None;
        loop {
            let count = sc.pts.len();
            let can_grow = more && sc.rings < max_rings && count < self.opts.max_neighbours;
            if count < self.opts.min_neighbours && can_grow {
                more = self.gather_ring(s, sc);
                continue;
            }
            let r = self.weighted_points(sc);
            if !(r > 0.0) {
                break;
            }
            let mut n0 = n_face;
            if dot(n0, n0) == 0.0 {
                n0 = pca_normal(&sc.wpts).unwrap_or([0.0, 0.0, 1.0]);
            }
            // refit in the frame of the fitted normal while it moves (a tilted frame
            // biases the quadric by the surface's cubic terms)
            let mut fit = local_fit(pv, n0, r, &sc.wpts, &mut sc.buf);
            let mut frame = n0;
            for _ in 0..3 {
                let Some(f) = fit else { break };
                if dot(f.normal, frame) >= REFIT_COS {
                    break;
                }
                frame = f.normal;
                match local_fit(pv, frame, r, &sc.wpts, &mut sc.buf) {
                    Some(f2) => fit = Some(f2),
                    None => break,
                }
            }
            match fit {
                Some(mut f) => {
                    if dot(f.normal, n_face) < 0.0 {
                        f.normal = scale(f.normal, -1.0);
                        f.major_dir = scale(f.major_dir, -1.0);
                        f.kappa = [-f.kappa[0], -f.kappa[1]];
                    }
                    // keep the best determined fit: a quadric over a plane, then the
                    // smaller predicted normal error; stop growing once a ring makes it
                    // worse (model error, not noise, dominates the residual)
                    let better = match &best {
                        None => true,
                        Some((b, ..)) => {
                            let (fq, bq) = (f.kappa_sigma.is_finite(), b.kappa_sigma.is_finite());
                            (fq && !bq) || (fq == bq && f.normal_sigma < b.normal_sigma)
                        }
                    };
                    if better {
                        best = Some((f, r, count as u32, sc.rings as u8, spread));
                    }
                    if better && f.normal_sigma > target && can_grow {
                        more = self.gather_ring(s, sc);
                        continue;
                    }
                }
                None => {
                    if can_grow {
                        more = self.gather_ring(s, sc);
                        continue;
                    }
                }
            }
            break;
        }
        best.unwrap_or((LocalFit { normal: n_face, ..none }, 0.0, sc.pts.len() as u32, sc.rings as u8, spread))
    }

    /// Pass 2 for slot `s`: covariance of the neighbourhood normals.
    /// Returns `(ruling or None, signal, spread)`.
    fn pass2(&self, s: usize, rings: u8, normals: &[[f64; 3]], sigma: f64, sc: &mut Scratch) -> (Option<[f64; 3]>, f64, f64) {
        let ns = normals[s];
        if dot(ns, ns) == 0.0 {
            return (None, 0.0, 0.0);
        }
        self.gather_start(s, sc);
        for _ in 0..rings.max(1) {
            if !self.gather_ring(s, sc) {
                break;
            }
        }
        let r2max = sc.pts.iter().fold(0.0f64, |m, p| m.max(p.2));
        let big_r2 = 1.5625 * r2max;
        let mut sw = 0.0;
        let mut mean = [0.0; 3];
        sc.wpts.clear();
        for &(_, slot, d2) in &sc.pts {
            let mut n = normals[slot as usize];
            if dot(n, ns) < 0.0 {
                n = scale(n, -1.0);
            }
            let w = if big_r2 > 0.0 { (1.0 - d2 / big_r2).powi(2) } else { 1.0 };
            sc.wpts.push((n, w));
            mean = add(mean, scale(n, w));
            sw += w;
        }
        if sw <= 0.0 {
            return (None, 0.0, 0.0);
        }
        mean = scale(mean, 1.0 / sw);
        let a = any_orthogonal(ns);
        let b = cross(ns, a);
        let (mut caa, mut cab, mut cbb, mut cnn) = (0.0, 0.0, 0.0, 0.0);
        for &(n, w) in &sc.wpts {
            let d = sub(n, mean);
            let (da, db, dn) = (dot(d, a), dot(d, b), dot(d, ns));
            caa += w * da * da;
            cab += w * da * db;
            cbb += w * db * db;
            cnn += w * dn * dn;
        }
        let (caa, cab, cbb, cnn) = (caa / sw, cab / sw, cbb / sw, cnn / sw);
        let spread = (caa + cbb + cnn).sqrt();
        let (l1, l2, v) = sym2_eigen(caa, cab, cbb);
        let signal = if l1 > 0.0 { (1.0 - l2.max(0.0) / l1).clamp(0.0, 1.0) } else { 0.0 };
        let d1 = add(scale(a, v[0]), scale(b, v[1]));
        let floor = self.opts.min_ruling_spread_deg.to_radians().max(3.0 * sigma);
        let ruling = if l1.max(0.0).sqrt() >= floor && signal >= self.opts.min_ruling_signal { unit(cross(ns, d1)) } else { None };
        (ruling, signal, spread)
    }
}

/// Slots per job of [`Pass1s::run`] and [`Pass2s::run`].
const SLOT_CHUNK: usize = 2048;

/// Pass 1 over all slots, one array per figure (written in place by the workers,
/// which hand these arrays on to [`Estimates`](super::Estimates) without further copies).
pub(super) struct Pass1s {
    pub(super) normal: Vec<[f64; 3]>,
    pub(super) kappa: Vec<[f64; 2]>,
    pub(super) major_dir: Vec<[f64; 3]>,
    pub(super) kappa_sigma: Vec<f64>,
    pub(super) normal_sigma: Vec<f64>,
    pub(super) residual: Vec<f64>,
    /// the neighbourhood radius
    pub(super) radius: Vec<f64>,
    /// the neighbourhood size
    pub(super) count: Vec<u32>,
    /// the neighbourhood's rings
    pub(super) rings: Vec<u8>,
    /// whether the sheet's faces spread too far for a tangent plane
    pub(super) spread: Vec<bool>,
}

impl Pass1s {
    /// [`Ctx::pass1`] of every slot, in parallel if asked (the same result: every
    /// slot is computed on its own, the scratch carries nothing from one to the next).
    fn run(ctx: &Ctx, n: usize, nv: usize, parallel: bool) -> Pass1s {
        let mut out = Pass1s {
            normal: vec![[0.0; 3]; n],
            kappa: vec![[0.0; 2]; n],
            major_dir: vec![[0.0; 3]; n],
            kappa_sigma: vec![0.0; n],
            normal_sigma: vec![0.0; n],
            residual: vec![0.0; n],
            radius: vec![0.0; n],
            count: vec![0; n],
            rings: vec![0; n],
            spread: vec![false; n],
        };
        type Chunk<'a> = (
            &'a mut [[f64; 3]],
            &'a mut [[f64; 2]],
            &'a mut [[f64; 3]],
            &'a mut [f64],
            &'a mut [f64],
            &'a mut [f64],
            &'a mut [f64],
            &'a mut [u32],
            &'a mut [u8],
            &'a mut [bool],
        );
        let fill = |start: usize, c: Chunk, sc: &mut Scratch| {
            for i in 0..c.0.len() {
                let (f, r, count, rings, spread) = ctx.pass1(start + i, sc);
                c.0[i] = f.normal;
                c.1[i] = f.kappa;
                c.2[i] = f.major_dir;
                c.3[i] = f.kappa_sigma;
                c.4[i] = f.normal_sigma;
                c.5[i] = f.residual;
                c.6[i] = r;
                c.7[i] = count;
                c.8[i] = rings;
                c.9[i] = spread;
            }
        };
        let o = &mut out;
        if parallel {
            let pool = ScratchPool { nv, free: std::sync::Mutex::new(Vec::new()) };
            (
                o.normal.par_chunks_mut(SLOT_CHUNK),
                o.kappa.par_chunks_mut(SLOT_CHUNK),
                o.major_dir.par_chunks_mut(SLOT_CHUNK),
                o.kappa_sigma.par_chunks_mut(SLOT_CHUNK),
                o.normal_sigma.par_chunks_mut(SLOT_CHUNK),
                o.residual.par_chunks_mut(SLOT_CHUNK),
                o.radius.par_chunks_mut(SLOT_CHUNK),
                o.count.par_chunks_mut(SLOT_CHUNK),
                o.rings.par_chunks_mut(SLOT_CHUNK),
                o.spread.par_chunks_mut(SLOT_CHUNK),
            )
                .into_par_iter()
                .enumerate()
                // one chunk per job: a job is not split once it runs, and the last
                // ones would otherwise leave a core idle for tens of milliseconds
                .with_max_len(1)
                .for_each_init(|| pool.lease(), |sc, (k, c)| fill(k * SLOT_CHUNK, c, sc.get()));
        } else {
            let mut sc = Scratch::new(nv);
            let c = (
                &mut o.normal[..],
                &mut o.kappa[..],
                &mut o.major_dir[..],
                &mut o.kappa_sigma[..],
                &mut o.normal_sigma[..],
                &mut o.residual[..],
                &mut o.radius[..],
                &mut o.count[..],
                &mut o.rings[..],
                &mut o.spread[..],
            );
            fill(0, c, &mut sc);
        }
        out
    }
}

/// Pass 2 over all slots: rulings, their signal and the normals' spread.
pub(super) struct Pass2s {
    pub(super) ruling: Vec<Option<[f64; 3]>>,
    pub(super) signal: Vec<f64>,
    pub(super) spread: Vec<f64>,
}

impl Pass2s {
    /// `f(slot, scratch)` of every slot, in parallel if asked (the same result).
    fn run<F: Fn(usize, &mut Scratch) -> (Option<[f64; 3]>, f64, f64) + Sync>(n: usize, nv: usize, parallel: bool, f: F) -> Pass2s {
        let mut out = Pass2s { ruling: vec![None; n], signal: vec![0.0; n], spread: vec![0.0; n] };
        type Chunk<'a> = (&'a mut [Option<[f64; 3]>], &'a mut [f64], &'a mut [f64]);
        let fill = |start: usize, c: Chunk, sc: &mut Scratch| {
            for i in 0..c.0.len() {
                (c.0[i], c.1[i], c.2[i]) = f(start + i, sc);
            }
        };
        let o = &mut out;
        if parallel {
            let pool = ScratchPool { nv, free: std::sync::Mutex::new(Vec::new()) };
            (o.ruling.par_chunks_mut(SLOT_CHUNK), o.signal.par_chunks_mut(SLOT_CHUNK), o.spread.par_chunks_mut(SLOT_CHUNK))
                .into_par_iter()
                .enumerate()
                // one chunk per job: a job is not split once it runs, and the last
                // ones would otherwise leave a core idle for tens of milliseconds
                .with_max_len(1)
                .for_each_init(|| pool.lease(), |sc, (k, c)| fill(k * SLOT_CHUNK, c, sc.get()));
        } else {
            let mut sc = Scratch::new(nv);
            fill(0, (&mut o.ruling[..], &mut o.signal[..], &mut o.spread[..]), &mut sc);
        }
        out
    }
}

/// Pass 1 (normals and curvatures) over all slots.
pub(super) fn run_pass1(mesh: &Mesh, topo: &Topology, slots: &Slots, opts: &EstimateOptions, parallel: bool) -> Pass1s {
    let ctx =
        Ctx { mesh, topo, slot_vertex: &slots.slot_vertex, slot_tri_offsets: slots.sheets(topo).0, slot_tris: slots.sheets(topo).1, rings: &slots.rings, opts };
    Pass1s::run(&ctx, slots.slot_vertex.len(), mesh.positions.len(), parallel)
}

/// Pass 2 over all slots (rulings, their signal and spread) by the options'
/// [`RulingMethod`], from pass 1 and its normals and normal errors (taken out of
/// `p1` by the caller, which hands them on to the [`Estimates`](super::Estimates)).
pub(super) fn run_pass2(ctx: &Ctx, p1: &Pass1s, normals: &[[f64; 3]], normal_sigma: &[f64], nv: usize, parallel: bool) -> Pass2s {
    let (opts, nslots) = (ctx.opts, ctx.slot_vertex.len());
    match opts.ruling_method {
        RulingMethod::NormalCovariance => Pass2s::run(nslots, nv, parallel, |s, sc| ctx.pass2(s, p1.rings[s], normals, normal_sigma[s].min(1.0), sc)),
        RulingMethod::Curvature => curvature_rulings(p1, normals, normal_sigma, opts),
    }
}

/// Pass 2 by [`RulingMethod::Curvature`]: the ruling of every slot from its local
/// quadric's principal curvatures (no second pass over the neighbourhoods).
fn curvature_rulings(p1: &Pass1s, normals: &[[f64; 3]], normal_sigma: &[f64], opts: &EstimateOptions) -> Pass2s {
    let nslots = normals.len();
    let mut p2 = Pass2s { ruling: Vec::with_capacity(nslots), signal: Vec::with_capacity(nslots), spread: Vec::with_capacity(nslots) };
    for s in 0..nslots {
        let (k1, k2) = (p1.kappa[s][0].abs(), p1.kappa[s][1].abs());
        let signal = if k1 > 0.0 { 1.0 - k2 / k1 } else { 0.0 };
        let spread = k1 * p1.radius[s];
        let floor = opts.min_ruling_spread_deg.to_radians().max(3.0 * normal_sigma[s].min(1.0));
        let decided = spread >= floor && signal >= opts.min_ruling_signal && k1 > 3.0 * p1.kappa_sigma[s];
        let ruling = if decided { unit(cross(normals[s], p1.major_dir[s])) } else { None };
        p2.ruling.push(ruling);
        p2.signal.push(signal);
        p2.spread.push(spread);
    }
    p2
}
