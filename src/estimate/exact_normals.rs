//! Stage 5 (optional), exact normals: [`use_exact_normals`] takes the mesh, its
//! [`Estimates`] and one exact normal per vertex (e.g. from CAD surfaces) and
//! replaces the normals, and the curvatures and rulings derived from them, in place.
use super::Estimates;
use crate::geom::{add, any_orthogonal, cross, dot, norm, scale, sub, unit};
use crate::mesh::Mesh;

/// Replaces the normals of `est` by exact ones (one per mesh vertex, e.g. from CAD
/// surfaces) and derives the curvatures and rulings from them instead of from the
/// neighbourhood fits.
///
/// Per triangle, the Weingarten map is the least-squares solution of
/// `dn = −W dp` over its edges (in the triangle's plane, symmetrised); each vertex
/// takes the area-weighted mean of its triangles' maps, projected to its tangent plane.
/// Its eigenvalues are the signed principal curvatures (positive where the surface
/// bends towards its normal), the eigenvector of the smaller one the ruling. With
/// exact normals this is accurate on narrow faces and coarse samplings, where a
/// quadric fit over a neighbourhood sees too few points across the rulings. The
/// predicted curvature error is set from the normals' rounding.
pub fn use_exact_normals(mesh: &Mesh, est: &mut Estimates, normals: &[[f64; 3]]) {
    let ns = est.slot_vertex.len();
    for s in 0..ns {
        if let Some(n) = normals.get(est.slot_vertex[s] as usize).and_then(|n| unit(*n)) {
            est.normals[s] = n;
        }
    }
    // accumulate 3×3 tensors Σ A W per slot
    let mut acc = vec![[[0.0f64; 3]; 3]; ns];
    let mut wsum = vec![0.0f64; ns];
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let slots = est.corner_slots[t];
        let p = tri.map(|v| mesh.positions[v as usize]);
        let n = slots.map(|s| est.normals[s as usize]);
        if slots.iter().any(|&s| est.singular[s as usize]) {
            continue;
        }
        let Some((basis, coef, area)) = triangle_weingarten(p, n) else { continue };
        for &s in &slots {
            let s = s as usize;
            for i in 0..2 {
                for j in 0..2 {
                    let c = area * coef[i][j];
                    for a in 0..3 {
                        for b in 0..3 {
                            acc[s][a][b] += c * basis[i][a] * basis[j][b];
                        }
                    }
                }
            }
            wsum[s] += area;
        }
    }
    for s in 0..ns {
        if !(wsum[s] > 0.0) || est.singular[s] {
            continue;
        }
        let n = est.normals[s];
        let Some(([kmaj, kmin], major)) = slot_principal(n, &acc[s], wsum[s]) else { continue };
        est.curvatures[s] = [kmaj, kmin];
        est.major_directions[s] = major;
        est.rulings[s] = if kmaj.abs() > 0.0 { Some(cross(n, major)) } else { None };
        est.ruling_signal[s] = if kmaj.abs() > 0.0 { 1.0 - (kmin / kmaj).abs() } else { 0.0 };
        // exact normals: the curvature is as good as the rounding of the differences
        est.curvature_sigma[s] = 1e-9 * kmaj.abs() + f64::EPSILON / est.radius[s].max(1e-300);
    }
}

/// A triangle's Weingarten map: the basis `[u, v]` of its plane, the map's
/// (symmetric) coefficients in that basis, and the triangle's area.
type TriangleMap = ([[f64; 3]; 2], [[f64; 2]; 2], f64);

/// The Weingarten map of one triangle with corners `p` and exact normals `n`: the
/// least-squares solution of `dn = −W dp` over its three edges in the triangle's
/// plane, symmetrised. Returns the plane's basis `[u, v]`, the map's coefficients
/// in it and the triangle's area; `None` for a zero-area or ill-conditioned triangle.
fn triangle_weingarten(p: [[f64; 3]; 3], n: [[f64; 3]; 3]) -> Option<TriangleMap> {
    let (e1, e2) = (sub(p[1], p[0]), sub(p[2], p[0]));
    let fnrm = cross(e1, e2);
    let area2 = norm(fnrm);
    if !(area2 > 0.0) {
        return None;
    }
    let u = unit(e1)?;
    let w = unit(fnrm)?;
    let v = cross(w, u);
    // edges in the (u, v) basis and the normal changes along them
    let d = [(e1, sub(n[1], n[0])), (e2, sub(n[2], n[0])), (sub(p[2], p[1]), sub(n[2], n[1]))];
    // least squares for the 2×2 map M with M·[a, b] = −[dn·u, dn·v]
    let (mut ata, mut atb) = ([[0.0f64; 2]; 2], [[0.0f64; 2]; 2]);
    for (e, dn) in d {
        let (a, b) = (dot(e, u), dot(e, v));
        let (cu, cv) = (-dot(dn, u), -dot(dn, v));
        ata[0][0] += a * a;
        ata[0][1] += a * b;
        ata[1][1] += b * b;
        atb[0][0] += a * cu;
        atb[1][0] += b * cu;
        atb[0][1] += a * cv;
        atb[1][1] += b * cv;
    }
    ata[1][0] = ata[0][1];
    let det = ata[0][0] * ata[1][1] - ata[0][1] * ata[0][1];
    if !(det.abs() > 1e-30 * (ata[0][0] * ata[1][1]).max(1e-300)) {
        return None;
    }
    let inv = [[ata[1][1] / det, -ata[0][1] / det], [-ata[0][1] / det, ata[0][0] / det]];
    // rows of Mᵀ: m[i][j] = M_ji, M = (ata⁻¹ atb)ᵀ
    let mut m = [[0.0f64; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            m[j][i] = inv[i][0] * atb[0][j] + inv[i][1] * atb[1][j];
        }
    }
    let off = 0.5 * (m[0][1] + m[1][0]);
    let (w00, w11) = (m[0][0], m[1][1]);
    let area = 0.5 * area2;
    let basis = [u, v];
    let coef = [[w00, off], [off, w11]];
    Some((basis, coef, area))
}

/// The signed principal curvatures `[κ_major, κ_minor]` (|κ_major| ≥ |κ_minor|) and
/// the unit direction of `κ_major` at a slot with normal `n`, from the sum `acc` of
/// its triangles' area-weighted maps and the sum `wsum` of their areas (the mean
/// map, projected to the tangent plane); `None` where no direction results.
fn slot_principal(n: [f64; 3], acc: &[[f64; 3]; 3], wsum: f64) -> Option<([f64; 2], [f64; 3])> {
    let t1 = any_orthogonal(n);
    let t2 = cross(n, t1);
    let apply = |x: [f64; 3]| -> [f64; 3] { [0, 1, 2].map(|a| (0..3).map(|b| acc[a][b] * x[b]).sum::<f64>() / wsum) };
    let (a11, a12, a22) = (dot(t1, apply(t1)), 0.5 * (dot(t1, apply(t2)) + dot(t2, apply(t1))), dot(t2, apply(t2)));
    // eigen-decomposition of the symmetric 2×2 map
    let mean = 0.5 * (a11 + a22);
    let rad = (0.25 * (a11 - a22) * (a11 - a22) + a12 * a12).sqrt();
    let (l1, l2) = (mean + rad, mean - rad);
    let (kmaj, kmin) = if l1.abs() >= l2.abs() { (l1, l2) } else { (l2, l1) };
    // eigenvector of kmaj
    let (ex, ey) = if a12.abs() > 1e-300 {
        (kmaj - a22, a12)
    } else if (a11 - kmaj).abs() <= (a22 - kmaj).abs() {
        (1.0, 0.0)
    } else {
        (0.0, 1.0)
    };
    let major = unit(add(scale(t1, ex), scale(t2, ey)))?;
    Some(([kmaj, kmin], major))
}
