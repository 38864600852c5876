//! The region growing's machinery: the breadth-first [`Grower`] over the smooth
//! edges (planar regions, facets, curved regions with a running or a fixed axis),
//! the acceptance [`Criteria`] of a curved region and the [`RegionSums`] kept while
//! it grows.
//!
//! The stages in [`super::grow`] drive it; each method takes a seed and tolerances
//! and returns the region's triangles (and sums), reading the assignment so far in
//! `seg_of` and marking what it visits in `mark`.
use super::frame::Moments;
use super::par::{prefetch, prefetch_neighbours, PREFETCH_AHEAD};
use super::records::TriData;
use super::{PLANAR_CORE_FRACTION, UNSET};
use crate::estimate::{add, dot, scale, sub, unit, Estimates, NO_TRIANGLE};
use crate::mesh::Mesh;

/// Running state of a curved region.
#[derive(Clone, Copy)]
pub(super) struct Criteria {
    pub(super) axis: [f64; 3],
    pub(super) cos_gamma: f64,
    pub(super) sign: i8,
    pub(super) ruling: Option<[f64; 3]>,
    pub(super) cos_ruling: f64,
}

impl Criteria {
    // the triangle's own record is tested before its corners (the tests are
    // independent; so the loads of both are under way together)
    #[inline]
    pub(super) fn accepts(&self, d: &TriData, t: usize) -> bool {
        let s = d.sign(t);
        if self.sign != 0 && s != 0 && s != self.sign {
            return false;
        }
        let ruling_ok = match (d.ruling(t), self.ruling) {
            (Some(r), Some(m)) => dot(r, m).abs() >= self.cos_ruling,
            _ => true,
        };
        ruling_ok && d.within(t, self.axis, self.cos_gamma)
    }
}

pub(super) struct Grower<'a> {
    pub(super) mesh: &'a Mesh,
    pub(super) est: &'a Estimates,
    pub(super) d: &'a TriData<'a>,
    pub(super) area: &'a [f64],
    pub(super) seg_of: &'a mut Vec<u32>,
    pub(super) mark: Vec<u32>,
    pub(super) stamp: u32,
    pub(super) queue: Vec<u32>,
    pub(super) rejected: Vec<u32>,
}

impl Grower<'_> {
    pub(super) fn next_stamp(&mut self) -> u32 {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.mark.iter_mut().for_each(|m| *m = 0);
            self.stamp = 1;
        }
        self.stamp
    }

    /// The normal of triangle `t` (its record's, computed afresh: the planar faces
    /// are found before the records are built).
    pub(super) fn tri_normal(&self, t: usize) -> [f64; 3] {
        self.est.triangle_normal(self.mesh, t)
    }

    pub(super) fn centroid(&self, t: usize) -> [f64; 3] {
        let tri = self.mesh.triangles[t];
        let c = add(add(self.mesh.positions[tri[0] as usize], self.mesh.positions[tri[1] as usize]), self.mesh.positions[tri[2] as usize]);
        scale(c, 1.0 / 3.0)
    }

    /// Prefetches what examining the neighbours of the queue's entries after
    /// `head` will read: their neighbour lists, then the neighbours' own records
    /// and marks, then their corners' slot records (each stage loaded by the one
    /// before, at a shorter distance).
    #[inline(always)]
    pub(super) fn prefetch_ahead(&self, head: usize) {
        let (q, d) = (&self.queue, self.d);
        prefetch_neighbours(q, head, &d.smooth, |u| {
            prefetch(&d.tri, u);
            prefetch(d.corner_slots, u);
            prefetch(&self.mark, u);
            prefetch(self.seg_of, u);
        });
        if let Some(&t) = q.get(head + PREFETCH_AHEAD / 2) {
            for u in d.smooth[t as usize] {
                if let Some(c) = d.corner_slots.get(u as usize) {
                    for &s in c {
                        prefetch(&d.slot, s as usize);
                    }
                }
            }
        }
    }

    pub(super) fn smooth_neighbours(&self, t: usize) -> impl Iterator<Item = usize> {
        self.d.smooth[t].into_iter().filter(|&u| u != NO_TRIANGLE).map(|u| u as usize)
    }

    /// Planar region from a flat seed; `None` if it is too small (then its flat
    /// triangles are marked tried).
    pub(super) fn planar(&mut self, seed: usize, cos_a: f64, tol: f64, min_tris: usize, min_area: f64, tried: &mut [bool]) -> Vec<u32> {
        let st = self.next_stamp();
        let mut region = vec![seed as u32];
        self.mark[seed] = st;
        let mut nsum = scale(self.tri_normal(seed), self.area[seed].max(1e-300));
        let mut csum = scale(self.centroid(seed), self.area[seed].max(1e-300));
        let mut asum = self.area[seed].max(1e-300);
        self.queue.clear();
        self.queue.push(seed as u32);
        // phase 1: flat triangles, running plane
        let mut head = 0;
        while head < self.queue.len() {
            let t = self.queue[head] as usize;
            head += 1;
            let nb = self.smooth_neighbours(t);
            for u in nb {
                if self.mark[u] == st || self.seg_of[u] != UNSET || !self.d.flat[u] || tried[u] {
                    continue;
                }
                let n = unit(nsum).unwrap_or(self.tri_normal(seed));
                let c = scale(csum, 1.0 / asum);
                if self.fits_plane(u, n, c, cos_a, tol) {
                    self.mark[u] = st;
                    region.push(u as u32);
                    self.queue.push(u as u32);
                    let a = self.area[u];
                    nsum = add(nsum, scale(self.tri_normal(u), a));
                    csum = add(csum, scale(self.centroid(u), a));
                    asum += a;
                }
            }
        }
        let core_len = region.len();
        let core_area: f64 = region.iter().map(|&t| self.area[t as usize]).sum();
        // phase 2: absorb any neighbouring triangle on the frozen plane
        let n = unit(nsum).unwrap_or(self.tri_normal(seed));
        let c = scale(csum, 1.0 / asum);
        self.absorb_on_plane(st, &mut region, n, c, cos_a, tol);
        // the flat core must make the face, not the absorbed rim: a strip of a
        // gently curved surface fits a plane within tolerance too
        let area: f64 = region.iter().map(|&t| self.area[t as usize]).sum();
        if core_len < min_tris || core_area < min_area || core_area < PLANAR_CORE_FRACTION * area {
            for &t in &region {
                if self.d.flat[t as usize] {
                    tried[t as usize] = true;
                }
            }
            region.clear();
        }
        region
    }

    /// Phase 2 of [`Grower::planar`]: adds to `region` (stamped `st`) every unassigned
    /// triangle reached over smooth edges that fits the plane through `c` with normal `n`.
    fn absorb_on_plane(&mut self, st: u32, region: &mut Vec<u32>, n: [f64; 3], c: [f64; 3], cos_a: f64, tol: f64) {
        let mut head = 0;
        self.queue.clear();
        self.queue.extend_from_slice(region);
        while head < self.queue.len() {
            let t = self.queue[head] as usize;
            head += 1;
            let nb = self.smooth_neighbours(t);
            for u in nb {
                if self.mark[u] == st || self.seg_of[u] != UNSET {
                    continue;
                }
                if self.fits_plane(u, n, c, cos_a, tol) {
                    self.mark[u] = st;
                    region.push(u as u32);
                    self.queue.push(u as u32);
                }
            }
        }
    }

    /// A planar facet from `seed` over smooth edges, among the unassigned triangles of
    /// `mask`: a neighbour joins if its own face normal is within the planar angle of
    /// the seed's and its vertices lie within `tol` of the seed triangle's plane (a
    /// fixed plane: a running one could creep along a gently crumpled sheet). Judged
    /// on the triangles' planes only, so a facet needs no interior vertex.
    pub(super) fn facet(&mut self, seed: usize, mask: &[bool], cos_a: f64, tol: f64) -> Vec<u32> {
        let st = self.next_stamp();
        let topo = &self.est.topology;
        let mut region = vec![seed as u32];
        self.mark[seed] = st;
        let c0 = self.centroid(seed);
        let mut head = 0;
        while head < region.len() {
            let t = region[head] as usize;
            head += 1;
            for u in self.smooth_neighbours(t) {
                if self.mark[u] == st || self.seg_of[u] != UNSET || !mask[u] || topo.degenerate[u] {
                    continue;
                }
                let (n, c) = (topo.face_normal(self.mesh, seed), c0);
                let normal_ok = dot(topo.face_normal(self.mesh, u), n) >= cos_a;
                if normal_ok && self.mesh.triangles[u].iter().all(|&v| dot(sub(self.mesh.positions[v as usize], c), n).abs() <= tol) {
                    self.mark[u] = st;
                    region.push(u as u32);
                }
            }
        }
        region
    }

    pub(super) fn fits_plane(&self, t: usize, n: [f64; 3], c: [f64; 3], cos_a: f64, tol: f64) -> bool {
        if dot(self.tri_normal(t), n) < cos_a {
            return false;
        }
        self.mesh.triangles[t].iter().all(|&v| dot(sub(self.mesh.positions[v as usize], c), n).abs() <= tol)
    }

    /// Grows a curved region from `seed` with a running axis; the neighbours it
    /// turned down are left in `self.rejected`. Also returns the region's sums
    /// (see [`RegionSums`]).
    pub(super) fn grow_running(&mut self, seed: usize, cos_g: f64, cos_r: f64) -> (Vec<u32>, RegionSums) {
        self.rejected.clear();
        let st = self.next_stamp();
        let mut region = vec![seed as u32];
        self.mark[seed] = st;
        let mut sums = RegionSums::default();
        sums.add(self.d, seed);
        let a0 = self.area[seed].max(1e-300);
        let mut nsum = scale(self.d.normal(seed), a0);
        let mut crit = Criteria { axis: self.d.normal(seed), cos_gamma: cos_g, sign: self.d.sign(seed), ruling: self.d.ruling(seed), cos_ruling: cos_r };
        self.queue.clear();
        self.queue.push(seed as u32);
        let mut head = 0;
        while head < self.queue.len() {
            self.prefetch_ahead(head);
            let t = self.queue[head] as usize;
            head += 1;
            let nb = self.smooth_neighbours(t);
            for u in nb {
                if self.mark[u] == st || self.seg_of[u] != UNSET {
                    continue;
                }
                if !crit.accepts(self.d, u) {
                    self.rejected.push(u as u32);
                    continue;
                }
                self.mark[u] = st;
                region.push(u as u32);
                self.queue.push(u as u32);
                let a = self.d.tri[u].area.max(1e-300);
                nsum = add(nsum, scale(self.d.normal(u), a));
                crit.axis = unit(nsum).unwrap_or(crit.axis);
                if crit.sign == 0 {
                    crit.sign = self.d.sign(u);
                }
                // the running mean ruling is the region's ruling sum so far
                sums.add(self.d, u);
                if self.d.ruling(u).is_some() {
                    crit.ruling = sums.rsum.and_then(unit).or(crit.ruling);
                }
            }
        }
        (region, sums)
    }

    /// Flood fill from `start` with fixed criteria; also returns the region's sums.
    pub(super) fn fill(&mut self, start: usize, crit: &Criteria) -> (Vec<u32>, RegionSums) {
        let st = self.next_stamp();
        let mut region = vec![start as u32];
        self.mark[start] = st;
        let mut sums = RegionSums::default();
        sums.add(self.d, start);
        self.queue.clear();
        self.queue.push(start as u32);
        let mut head = 0;
        while head < self.queue.len() {
            self.prefetch_ahead(head);
            let t = self.queue[head] as usize;
            head += 1;
            let nb = self.smooth_neighbours(t);
            for u in nb {
                if self.mark[u] == st || self.seg_of[u] != UNSET || !crit.accepts(self.d, u) {
                    continue;
                }
                self.mark[u] = st;
                region.push(u as u32);
                self.queue.push(u as u32);
                sums.add(self.d, u);
            }
        }
        (region, sums)
    }
}

/// Sums over a region in the order its triangles joined it: what
/// [`RegionSums::criteria`] turns into the region's criteria (axis, majority
/// sign, mean ruling) and the moments of its corner normals, kept while the
/// region grows so that neither needs another pass over it. Each sum adds the
/// same terms in the same order as a pass over the finished region would.
#[derive(Clone, Copy, Default)]
pub(super) struct RegionSums {
    pub(super) nsum: [f64; 3],
    pub(super) signed: f64,
    pub(super) rsum: Option<[f64; 3]>,
    pub(super) moments: Moments,
}

impl RegionSums {
    pub(super) fn add(&mut self, d: &TriData, t: usize) {
        let x = &d.tri[t];
        let a = x.area.max(1e-300);
        self.nsum = add(self.nsum, scale(x.normal, a));
        self.signed += a * x.sign as f64;
        if let Some(r) = d.ruling(t) {
            self.rsum = Some(match self.rsum {
                Some(s) => add(s, scale(r, a * dot(r, s).signum())),
                None => scale(r, a),
            });
        }
        d.add_moments(&mut self.moments, t);
    }

    /// The criteria the region defines (axis, majority sign, mean ruling); `first`
    /// is the region's first triangle.
    pub(super) fn criteria(&self, d: &TriData, first: usize, cos_g: f64, cos_r: f64) -> Criteria {
        let sign = if self.signed > 0.0 {
            1
        } else if self.signed < 0.0 {
            -1
        } else {
            0
        };
        Criteria { axis: unit(self.nsum).unwrap_or(d.normal(first)), cos_gamma: cos_g, sign, ruling: self.rsum.and_then(unit), cos_ruling: cos_r }
    }
}
