//! Stage 0b, records: the per-slot and per-triangle records the growing and
//! merging read: each slot's flatness and curvature sign, and each triangle's
//! [`Tri`] record (normal, mean ruling, area, sign) packed with its smooth
//! neighbours in a [`TriData`].
//!
//! Takes the [`Estimates`] and the [`Params`]; returns plain vectors and the
//! [`TriData`] (whose triangle records are built apart, see [`tri_record`], side by
//! side with the planar faces that do not read them).
use super::frame::Moments;
use super::par::per_tri;
use super::validate::Params;
use crate::estimate::{add, dot, scale, unit, EdgeKind, Estimates, NO_TRIANGLE};
use crate::mesh::Mesh;
use rayon::prelude::*;

/// What the region growing reads of a triangle, in one cache line: the growing
/// visits triangles in breadth-first order, far from index order.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
pub(super) struct Tri {
    pub(super) normal: [f64; 3],
    pub(super) ruling: [f64; 3],
    /// the triangle's area
    pub(super) area: f64,
    pub(super) has_ruling: bool,
    pub(super) sign: i8,
}

/// Per-triangle inputs of the region growing.
pub(super) struct TriData<'a> {
    pub(super) tri: Vec<Tri>,
    pub(super) flat: Vec<bool>,
    /// the neighbours across smooth edges, [`NO_TRIANGLE`] across the others
    pub(super) smooth: Vec<[u32; 3]>,
    /// per slot, the normal and (last) 1 if singular, 0 if not
    pub(super) slot: Vec<[f64; 4]>,
    pub(super) corner_slots: &'a [[u32; 3]],
}

impl TriData<'_> {
    #[inline]
    pub(super) fn normal(&self, t: usize) -> [f64; 3] {
        self.tri[t].normal
    }

    #[inline]
    pub(super) fn ruling(&self, t: usize) -> Option<[f64; 3]> {
        let x = &self.tri[t];
        x.has_ruling.then_some(x.ruling)
    }

    #[inline]
    pub(super) fn sign(&self, t: usize) -> i8 {
        self.tri[t].sign
    }

    /// [`within`] from the packed slot normals.
    #[inline]
    pub(super) fn within(&self, t: usize, axis: [f64; 3], cos: f64) -> bool {
        self.corner_slots[t].iter().all(|&s| {
            let x = &self.slot[s as usize];
            x[3] != 0.0 || dot([x[0], x[1], x[2]], axis) >= cos
        })
    }

    /// [`Moments::add_triangle`] from the packed slot normals.
    pub(super) fn add_moments(&self, m: &mut Moments, t: usize) {
        self.add_moments_with(m, t, self.tri[t].area);
    }

    /// [`TriData::add_moments`] with the triangle's area `a` given (from the dense
    /// area array, not the record).
    #[inline]
    pub(super) fn add_moments_with(&self, m: &mut Moments, t: usize, a: f64) {
        let w = a.max(1e-300) / 3.0;
        for &c in &self.corner_slots[t] {
            let x = &self.slot[c as usize];
            if x[3] != 0.0 {
                continue;
            }
            m.add_normal([x[0], x[1], x[2]], w);
        }
    }
}

impl<'a> TriData<'a> {
    /// The records of the triangles but their [`Tri`]s (left empty, see [`tri_record`]):
    /// flatness from the slots' `slot_flat`, the smooth neighbours, the packed slot normals.
    pub(super) fn without_records(est: &'a Estimates, slot_flat: &[bool], par: bool) -> TriData<'a> {
        let nt = est.corner_slots.len();
        let nslots = est.normals.len();
        let topo = &est.topology;
        TriData {
            tri: Vec::new(),
            flat: per_tri(nt, par, |t| est.corner_slots[t].iter().all(|&s| slot_flat[s as usize])),
            smooth: per_tri(nt, par, |t| std::array::from_fn(|k| if topo.edge_kind[t][k] == EdgeKind::Smooth { topo.adjacent[t][k] } else { NO_TRIANGLE })),
            slot: per_tri(nslots, par, |s| {
                let n = est.normals[s];
                [n[0], n[1], n[2], if est.singular[s] { 1.0 } else { 0.0 }]
            }),
            corner_slots: &est.corner_slots,
        }
    }
}

/// Per slot, whether it is flat and its curvature `κ` across the rulings where the
/// curvature has a sign (0 elsewhere).
pub(super) fn classify_slots(est: &Estimates, p: &Params) -> (Vec<bool>, Vec<f64>) {
    let (par, ksig, kappa_floor, tol, planar_angle) = (p.par, p.ksig, p.kappa_floor, p.tol, p.planar_angle);
    let nslots = est.normals.len();
    // (flat, κ where the curvature has a sign) per slot
    let per_slot: Vec<(bool, f64)> = per_tri(nslots, par, |s| {
        let [k1, k2] = est.curvatures[s];
        let sk = est.curvature_sigma[s];
        if sk.is_finite() {
            let thr = (ksig * sk).max(kappa_floor);
            if k1.abs() > thr && k2.abs() <= 0.5 * k1.abs() {
                (false, k1)
            } else {
                (k1.abs() <= thr, 0.0)
            }
        } else {
            // only a plane could be fitted: flat if enough points lie on it
            (est.neighbour_count[s] >= 4 && est.fit_residual[s] <= tol / 3.0 && est.normal_spread[s] <= planar_angle, 0.0)
        }
    });
    let (slot_flat, slot_kappa): (Vec<bool>, Vec<f64>) =
        if par { per_slot.par_iter().with_min_len(4096).copied().unzip() } else { per_slot.iter().copied().unzip() };
    drop(per_slot);
    (slot_flat, slot_kappa)
}

/// The record of triangle `t` (wanted from the curved growing on; built while the
/// planar faces and smooth components are found): its normal, the sign-aligned sum
/// of its corners' rulings, its area and the sign of its corners' `κ`.
pub(super) fn tri_record(mesh: &Mesh, est: &Estimates, slot_kappa: &[f64], t: usize) -> Tri {
    let area = &est.topology.areas;
    let mut rsum: Option<[f64; 3]> = None;
    for &s in &est.corner_slots[t] {
        if let Some(r) = est.rulings[s as usize] {
            rsum = Some(match rsum {
                Some(q) => add(q, scale(r, dot(r, q).signum())),
                None => r,
            });
        }
    }
    let ruling = rsum.and_then(unit);
    let ks: f64 = est.corner_slots[t].iter().map(|&s| slot_kappa[s as usize]).sum();
    let sign = if ks > 0.0 {
        1
    } else if ks < 0.0 {
        -1
    } else {
        0
    };
    Tri { normal: est.triangle_normal(mesh, t), ruling: ruling.unwrap_or([0.0; 3]), area: area[t], has_ruling: ruling.is_some(), sign }
}

/// Whether every non-singular corner normal of triangle `t` lies within the cone
/// `dot(n, axis) ≥ cos` (a triangle with only singular corners imposes nothing).
pub(super) fn within(est: &Estimates, t: usize, axis: [f64; 3], cos: f64) -> bool {
    est.corner_slots[t].iter().all(|&s| est.singular[s as usize] || dot(est.normals[s as usize], axis) >= cos)
}

/// Whether every corner of triangle `t` is singular (the triangle says nothing reliable about normals).
pub(super) fn all_singular(est: &Estimates, t: usize) -> bool {
    est.corner_slots[t].iter().all(|&s| est.singular[s as usize])
}
