//! Stage 6a, frames: the local frame of a segment (MATH.md §7) and the normal
//! [`Moments`] its axis comes from.
//!
//! Takes a segment's triangles and vertices (with their slots and weights) and, for a
//! curved one, the moments of its corner normals if already summed; returns its
//! [`FrameFigures`]: area, mean normal, kind, [`Frame`] and (planar faces) deviation.
use super::build::Vertices;
use super::{Frame, SegmentKind};
use crate::error::{Error, Result};
use crate::estimate::{add, any_orthogonal, cross, dot, norm, scale, sub, unit, Estimates};
use crate::mesh::Mesh;

/// Second moments `Σ w n nᵀ` and first moments `Σ w n` of the non-singular corner
/// normals of a set of triangles, each corner weighted by a third of its triangle's
/// area (so each vertex by its area within the set).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Moments {
    m: [[f64; 3]; 3],
    s: [f64; 3],
}

impl Moments {
    pub(super) fn of(est: &Estimates, area: &[f64], tris: &[u32]) -> Moments {
        let mut m = Moments::default();
        for &t in tris {
            m.add_triangle(est, area, t as usize);
        }
        m
    }

    pub(super) fn add_triangle(&mut self, est: &Estimates, area: &[f64], t: usize) {
        let w = area[t].max(1e-300) / 3.0;
        for &c in &est.corner_slots[t] {
            let c = c as usize;
            if est.singular[c] {
                continue;
            }
            self.add_normal(est.normals[c], w);
        }
    }

    pub(super) fn add_normal(&mut self, n: [f64; 3], w: f64) {
        outer_add(&mut self.m, n, w);
        self.s = add(self.s, scale(n, w));
    }

    pub(super) fn merge(&mut self, o: &Moments) {
        for i in 0..3 {
            for j in 0..3 {
                self.m[i][j] += o.m[i][j];
            }
        }
        self.s = add(self.s, o.s);
    }

    /// The principal eigenvector, oriented with the mean normal (MATH.md §7).
    pub(super) fn axis(&self) -> [f64; 3] {
        let (e, _) = principal(self.m);
        let mean = unit(self.s).unwrap_or([0.0, 0.0, 1.0]);
        match unit(e) {
            Some(e) if dot(e, mean) < 0.0 => scale(e, -1.0),
            Some(e) => e,
            None => mean,
        }
    }
}

/// Principal eigenvector (largest eigenvalue) of a symmetric 3×3 matrix, and all eigenvalues.
pub(super) fn principal(m: [[f64; 3]; 3]) -> ([f64; 3], [f64; 3]) {
    let mat = nalgebra::Matrix3::from_fn(|i, j| m[i][j]);
    let eig = mat.symmetric_eigen();
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let v = eig.eigenvectors.column(idx[0]);
    ([v[0], v[1], v[2]], [eig.eigenvalues[idx[0]], eig.eigenvalues[idx[1]], eig.eigenvalues[idx[2]]])
}

pub(super) fn outer_add(m: &mut [[f64; 3]; 3], a: [f64; 3], w: f64) {
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] += w * a[i] * a[j];
        }
    }
}

/// Makes the largest-magnitude component of `v` positive (a deterministic sign).
fn canonical_sign(v: [f64; 3]) -> [f64; 3] {
    let i = (0..3).fold(0, |b, i| if v[i].abs() > v[b].abs() { i } else { b });
    if v[i] < 0.0 {
        scale(v, -1.0)
    } else {
        v
    }
}

/// The weight of each of a segment's vertices: its area within the segment, or 1
/// for all when those areas sum to 0.
#[derive(Clone, Copy)]
pub(super) struct Weights<'a> {
    areas: &'a [f64],
    by_area: bool,
}

impl<'a> Weights<'a> {
    /// The weights of the vertices with areas `vareas`.
    pub(super) fn new(vareas: &'a [f64]) -> Self {
        let wsum: f64 = vareas.iter().sum();
        Weights { areas: vareas, by_area: wsum > 0.0 }
    }

    /// The weight of vertex `i`.
    #[inline]
    pub(super) fn at(&self, i: usize) -> f64 {
        if self.by_area {
            self.areas[i]
        } else {
            1.0
        }
    }
}

/// What [`segment_frame`] finds of a segment.
pub(super) struct FrameFigures {
    /// the segment's area
    pub(super) area: f64,
    /// the weight of the vertices with a (non-singular) normal
    pub(super) wn: f64,
    /// their weighted mean normal (not normalised)
    pub(super) nmean: [f64; 3],
    pub(super) kind: SegmentKind,
    pub(super) frame: Frame,
    /// planar faces: the largest distance of a vertex from the plane (else 0)
    pub(super) dev: f64,
}

/// The frame of a segment from its sorted triangles `tris` and vertices `vs`
/// (weighted by `weight`): a plane's least-squares frame, or the type-(3) frame of
/// a curved segment (`moments`: those of its corner normals if already summed over
/// `tris` in order). Serial sums throughout.
pub(super) fn segment_frame(
    mesh: &Mesh,
    est: &Estimates,
    tris: &[u32],
    vs: &Vertices,
    weight: Weights,
    planar: bool,
    moments: Option<Moments>,
) -> FrameFigures {
    let topo = &est.topology;
    let (verts, slots) = (&vs.verts[..], &vs.slots[..]);
    let area: f64 = tris.iter().map(|&t| topo.areas[t as usize]).sum();
    let ws: f64 = (0..verts.len()).map(|i| weight.at(i)).sum::<f64>().max(1e-300);
    // centroid and normal moments
    let mut centroid = [0.0; 3];
    let mut nsum = [0.0; 3];
    let mut wn = 0.0;
    for (i, &v) in verts.iter().enumerate() {
        let w = weight.at(i);
        centroid = add(centroid, scale(mesh.positions[v as usize], w));
        if est.singular[slots[i] as usize] {
            continue;
        }
        let n = est.normals[slots[i] as usize];
        nsum = add(nsum, scale(n, w));
        wn += w;
    }
    centroid = scale(centroid, 1.0 / ws);
    let nmean = if wn > 0.0 { scale(nsum, 1.0 / wn) } else { tris.first().map_or([0.0, 0.0, 1.0], |&t| topo.face_normal(mesh, t as usize)) };
    // frame
    let (kind, frame, dev) = if planar {
        planar_frame(mesh, verts, centroid, nmean, weight)
    } else {
        let ez = moments.unwrap_or_else(|| Moments::of(est, &topo.areas, tris)).axis();
        (SegmentKind::Curved, curved_frame(est, slots, centroid, nmean, ez, ws, weight), 0.0)
    };
    FrameFigures { area, wn, nmean, kind, frame, dev }
}

/// A planar face's frame: `e_z` the least-variance direction of its vertices (oriented
/// with the mean normal `nmean`), `e_x` the largest-variance one, origin the centroid;
/// also its plane and the largest distance of a vertex from it.
fn planar_frame(mesh: &Mesh, verts: &[u32], centroid: [f64; 3], nmean: [f64; 3], weight: Weights) -> (SegmentKind, Frame, f64) {
    let mut cov = [[0.0; 3]; 3];
    for (i, &v) in verts.iter().enumerate() {
        outer_add(&mut cov, sub(mesh.positions[v as usize], centroid), weight.at(i));
    }
    let mat = nalgebra::Matrix3::from_fn(|i, j| cov[i][j]);
    let eig = mat.symmetric_eigen();
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let col = |k: usize| {
        let c = eig.eigenvectors.column(idx[k]);
        [c[0], c[1], c[2]]
    };
    let mut ez = unit(col(2)).unwrap_or_else(|| unit(nmean).unwrap_or([0.0, 0.0, 1.0]));
    if dot(ez, nmean) < 0.0 {
        ez = scale(ez, -1.0);
    }
    // a degenerate (collinear) point set: fall back on the mean normal
    if eig.eigenvalues[idx[1]] <= 1e-24 * eig.eigenvalues[idx[0]].max(1e-300) {
        ez = unit(nmean).unwrap_or(ez);
    }
    let ex0 = col(0);
    let ex = unit(sub(ex0, scale(ez, dot(ex0, ez)))).unwrap_or_else(|| any_orthogonal(ez));
    let ex = canonical_sign(ex);
    let ey = cross(ez, ex);
    let offset = dot(ez, centroid);
    let mut dev: f64 = 0.0;
    for &v in verts {
        dev = dev.max((dot(ez, mesh.positions[v as usize]) - offset).abs());
    }
    (SegmentKind::Planar { normal: ez, offset }, Frame { origin: centroid, axes: [ex, ey, ez] }, dev)
}

/// A curved segment's type-(3) frame about the axis `ez` (MATH.md §7): `e_y` the
/// principal direction of the normals' variation projected ⟂ `ez` (else ⟂ the mean
/// ruling), `e_x = e_y × e_z`, origin the centroid. `ws`: the vertices' total weight.
fn curved_frame(est: &Estimates, slots: &[u32], centroid: [f64; 3], nmean: [f64; 3], ez: [f64; 3], ws: f64, weight: Weights) -> Frame {
    // covariance of the normals, projected ⟂ ez
    let mut cov = [[0.0; 3]; 3];
    let mut rsum: Option<[f64; 3]> = None;
    for (i, &s) in slots.iter().enumerate() {
        let s = s as usize;
        if est.singular[s] {
            continue;
        }
        let dn = sub(est.normals[s], nmean);
        let dp = sub(dn, scale(ez, dot(dn, ez)));
        outer_add(&mut cov, dp, weight.at(i));
        if let Some(r) = est.rulings[s] {
            let w = weight.at(i);
            rsum = Some(match rsum {
                Some(q) => add(q, scale(r, w * dot(r, q).signum())),
                None => scale(r, w),
            });
        }
    }
    let (ymaj, ev) = principal(cov);
    let yproj = sub(ymaj, scale(ez, dot(ymaj, ez)));
    let ey = if ev[0] > 1e-18 * ws { unit(yproj) } else { None };
    let ey = match ey {
        Some(y) => canonical_sign(y),
        None => {
            let ex = rsum.and_then(|r| unit(sub(r, scale(ez, dot(r, ez))))).unwrap_or_else(|| any_orthogonal(ez));
            cross(ez, canonical_sign(ex))
        }
    };
    let ex = cross(ey, ez);
    Frame { origin: centroid, axes: [ex, ey, ez] }
}

impl Frame {
    /// The rotation `Rᵀ` (local → world) as a matrix, for [`RuledPatch::transformed`](crate::patch::RuledPatch::transformed).
    pub fn rotation_to_world(&self) -> [[f64; 3]; 3] {
        [0, 1, 2].map(|i| [self.axes[0][i], self.axes[1][i], self.axes[2][i]])
    }

    /// The frame of MATH.md §7 from unit normals: `ez` maximises `Σ (nᵢ·e)²`
    /// (principal eigenvector of `Σ nᵢnᵢᵀ`), `ey` is the direction in which the
    /// normals turn (principal direction of their components ⟂ `ez`), `ex = ey × ez`
    /// lies along the rulings. Normals are flipped to `n·ez > 0` first.
    ///
    /// # Errors
    /// [`Error::Geometry`] for no normals or normals that do not turn (a plane).
    pub fn from_normals(points: &[[f64; 3]], normals: &[[f64; 3]]) -> Result<Frame> {
        if normals.is_empty() {
            return Err(Error::Geometry("no samples".into()));
        }
        // each sum in sample order; independent sums side by side
        let n = points.len().max(1) as f64;
        let (m, origin) = rayon::join(
            || {
                let mut m = nalgebra::Matrix3::<f64>::zeros();
                for n in normals {
                    let v = nalgebra::Vector3::new(n[0], n[1], n[2]);
                    m += v * v.transpose();
                }
                m
            },
            || points.iter().fold([0.0; 3], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n, a[2] + p[2] / n]),
        );
        let eig = m.symmetric_eigen();
        let imax = (0..3).max_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b])).unwrap_or(0);
        let e = eig.eigenvectors.column(imax);
        let mut ez = [e[0], e[1], e[2]];
        // the spread of the normals' tangential parts (the same for ±ez, bit for bit),
        // and the majority orientation of the normals, which ez then takes
        let (c, s) = rayon::join(
            || {
                let mut c = nalgebra::Matrix3::<f64>::zeros();
                for n in normals {
                    let d = dot(n, ez);
                    let t = [n[0] - d * ez[0], n[1] - d * ez[1], n[2] - d * ez[2]];
                    let v = nalgebra::Vector3::new(t[0], t[1], t[2]);
                    c += v * v.transpose();
                }
                c
            },
            || normals.iter().map(|n| dot(n, ez)).sum::<f64>(),
        );
        if s < 0.0 {
            ez = ez.map(|v| -v);
        }
        let ce = c.symmetric_eigen();
        let jmax = (0..3).max_by(|&a, &b| ce.eigenvalues[a].total_cmp(&ce.eigenvalues[b])).unwrap_or(0);
        if ce.eigenvalues[jmax] <= 1e-20 * normals.len() as f64 {
            return Err(Error::Geometry("the normals do not turn: the samples are planar".into()));
        }
        let v = ce.eigenvectors.column(jmax);
        let mut ey = [v[0], v[1], v[2]];
        let d = dot(ey, ez);
        ey = [ey[0] - d * ez[0], ey[1] - d * ez[1], ey[2] - d * ez[2]];
        let l = norm(ey);
        ey = ey.map(|x| x / l);
        let ex = cross(ey, ez);
        Ok(Frame { origin, axes: [ex, ey, ez] })
    }
}
