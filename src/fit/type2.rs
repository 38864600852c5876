//! Type-(2) fits: `U(t) = (u₀, u₁, u₂, −1)` to planes with measures, with parameter
//! correction (Hoschek): each plane's parameter moves to its foot point in the d_μ
//! metric, then the surface is refitted, until the parameters settle.
use super::banded::BandedSym;
use crate::bspline::SplineSpace;
use crate::dual::DevelopableType2;
use crate::error::{Error, Result};
use crate::metric::PlaneMetric;

/// A given plane `z = v₀ + v₁x + v₂y` with its measure, for type (2).
#[derive(Clone, Copy, Debug)]
pub struct Type2Datum {
    /// `(v₀, v₁, v₂)`
    pub plane: [f64; 3],
    /// the measure μᵢ (full 3×3 moments)
    pub metric: PlaneMetric,
    /// weight
    pub weight: f64,
}

/// Result of a type-(2) fit.
#[derive(Clone, Debug)]
pub struct Type2Report {
    /// the surface
    pub surface: DevelopableType2,
    /// final parameters of the data
    pub params: Vec<f64>,
    /// F1 objective
    pub objective: f64,
    /// correction passes run
    pub passes: usize,
    /// largest parameter move in the last pass
    pub last_move: f64,
}

fn solve(data: &[Type2Datum], params: &[f64], space: &SplineSpace) -> Result<(DevelopableType2, f64)> {
    let n = space.dim();
    let k = space.degree();
    let mut a = BandedSym::zeros(3 * n, 3 * k + 2);
    let mut rhs = vec![0.0; 3 * n];
    let mut c0 = 0.0;
    for (d, &t) in data.iter().zip(params) {
        let (first, b) = space.basis_ders(t, 0);
        let m = d.metric.m;
        let mv: Vec<f64> = (0..3).map(|q| (0..3).map(|r| m[q][r] * d.plane[r]).sum()).collect();
        for (jj, nj) in b[0].iter().enumerate() {
            for q in 0..3 {
                let gi = 3 * (first + jj) + q;
                rhs[gi] += d.weight * nj * mv[q];
                for (ll, nl) in b[0].iter().enumerate() {
                    for r in 0..3 {
                        let gl = 3 * (first + ll) + r;
                        if gi >= gl {
                            a.add(gi, gl, d.weight * nj * nl * m[q][r]);
                        }
                    }
                }
            }
        }
        c0 += d.weight * (0..3).map(|q| d.plane[q] * mv[q]).sum::<f64>();
    }
    let (x, _) = a.solve(&rhs)?;
    let ax = a.mul(&x);
    let obj = x.iter().zip(&ax).map(|(p, q)| p * q).sum::<f64>() - 2.0 * x.iter().zip(&rhs).map(|(p, q)| p * q).sum::<f64>() + c0;
    let c = |o: usize| (0..n).map(|i| x[3 * i + o]).collect::<Vec<f64>>();
    Ok((DevelopableType2::try_new(space.clone(), c(0), c(1), c(2))?, obj.max(0.0)))
}

/// Foot parameter of datum `d` on `s`: minimises `d_μ(V, U(t))²` over t by damped Newton.
fn foot(s: &DevelopableType2, d: &Type2Datum, t0: f64) -> f64 {
    let sp = s.space();
    let (lo, hi) = sp.domain();
    let g = |t: f64| -> (f64, f64) {
        let e: Vec<Vec<f64>> = s.coeffs().iter().map(|c| sp.eval_ders(c, t, 2)).collect();
        let delta = [e[0][0] - d.plane[0], e[1][0] - d.plane[1], e[2][0] - d.plane[2]];
        let d1 = [e[0][1], e[1][1], e[2][1]];
        let d2 = [e[0][2], e[1][2], e[2][2]];
        let m = d.metric.m;
        let q = |a: &[f64; 3], b: &[f64; 3]| (0..3).map(|i| (0..3).map(|j| a[i] * m[i][j] * b[j]).sum::<f64>()).sum::<f64>();
        (2.0 * q(&delta, &d1), 2.0 * (q(&d1, &d1) + q(&delta, &d2)))
    };
    let mut t = t0;
    for _ in 0..20 {
        let (g1, g2) = g(t);
        if !(g2 > 0.0) {
            break;
        }
        let tn = (t - g1 / g2).clamp(lo, hi);
        if (tn - t).abs() < 1e-14 * (hi - lo) {
            t = tn;
            break;
        }
        t = tn;
    }
    t
}

/// Fits a type-(2) surface to planes with measures, starting from `params`
/// (e.g. chord lengths of the dual points `(v₁, v₂)`), with at most `max_passes`
/// of parameter correction, stopping when no parameter moves by more than
/// `1e-10` of the range.
///
/// # Errors
/// [`Error::DegenerateRegion`] (Lemma 4) for a degenerate measure, [`Error::Singular`],
/// [`Error::DimensionMismatch`].
pub fn fit_type2(data: &[Type2Datum], params: &[f64], space: &SplineSpace, max_passes: usize) -> Result<Type2Report> {
    if data.len() != params.len() {
        return Err(Error::DimensionMismatch { what: "parameters", expected: data.len(), got: params.len() });
    }
    for (i, d) in data.iter().enumerate() {
        d.metric.check(i)?;
    }
    let mut p: Vec<f64> = params.to_vec();
    for t in &p {
        space.check_param(*t)?;
    }
    let (mut s, mut obj) = solve(data, &p, space)?;
    let (lo, hi) = space.domain();
    let mut passes = 0;
    let mut last_move = 0.0;
    for _ in 0..max_passes {
        let mut moved = 0.0f64;
        for (i, d) in data.iter().enumerate() {
            let t = foot(&s, d, p[i]);
            moved = moved.max((t - p[i]).abs());
            p[i] = t;
        }
        let r = solve(data, &p, space)?;
        s = r.0;
        obj = r.1;
        passes += 1;
        last_move = moved;
        if moved <= 1e-10 * (hi - lo) {
            break;
        }
    }
    Ok(Type2Report { surface: s, params: p, objective: obj, passes, last_move })
}
