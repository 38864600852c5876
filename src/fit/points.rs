//! Assembly of the point terms of F3 (eq. 12) into the normal equations: the hot
//! loop of every fit on mesh samples.
//!
//! Each point adds two rank-one terms `w c cᵀ` (value row and derivative row,
//! `c = (N_j, N_j p₁)` interleaved over the k + 1 non-zero functions) to one
//! `2(k+1) × 2(k+1)` diagonal block of the band. With the band stored by rows of
//! width `2k + 2` (see [`BandedSym`]) that block is one contiguous run of the
//! storage, so the loop writes through a fixed-size window: no per-entry band
//! test, no bounds checks once the window is taken. The degree is a compile-time
//! constant for `k ≤ MAX_FAST_DEGREE`, the basis comes from the same fixed-degree
//! kernel as [`SplineSpace::basis_ders2`] (bit for bit the values of `basis_ders`),
//! and the span of each sample is looked up from the previous one
//! ([`SplineSpace::span_near`]), which is O(1) for sorted samples.
//!
//! Large inputs are cut into chunks whose size depends only on the number of
//! samples; the chunks are assembled on all cores into their own accumulators and
//! these are added in chunk order, so the result does not depend on the number of
//! threads or on their scheduling. An input of one chunk is summed exactly as the
//! serial loop sums it.
use super::banded::BandedSym;
use super::PointDatum;
use crate::bspline::{SplineSpace, FAST_LEN, MAX_FAST_DEGREE};
use crate::error::{Error, Result};
use rayon::prelude::*;

/// Fewest samples per chunk of the parallel assembly (below this, a chunk's own
/// accumulator costs more than its points).
const MIN_CHUNK: usize = 4096;
/// Most chunks (bounds the memory of the per-chunk accumulators).
const MAX_CHUNKS: usize = 64;

/// Samples per chunk for `m` samples: a function of `m` only, for determinism.
pub(crate) fn chunk_len(m: usize) -> usize {
    MIN_CHUNK.max(m.div_ceil(MAX_CHUNKS))
}

/// Adds the point terms of `points` to `a`, `rhs` and `c0` (the constant term).
///
/// # Errors
/// [`Error::NonFinite`] for a point with a non-finite coordinate or parameter,
/// [`Error::ParameterOutOfRange`] for a parameter outside the domain; the error is
/// that of the first such point, as in a serial loop.
pub(crate) fn add_points(a: &mut BandedSym, rhs: &mut [f64], c0: &mut f64, points: &[PointDatum], space: &SplineSpace) -> Result<()> {
    macro_rules! fixed {
        ($k:literal, $w:literal) => {
            add_points_fixed::<$k, $w>(a, rhs, c0, points, space)
        };
    }
    match space.degree() {
        2 => fixed!(2, 6),
        3 => fixed!(3, 8),
        4 => fixed!(4, 10),
        5 => fixed!(5, 12),
        6 => fixed!(6, 14),
        7 => fixed!(7, 16),
        _ => add_points_general(a, rhs, c0, points, space),
    }
}

/// One chunk's accumulators: band storage, right-hand side, constant term.
type Sums = (Vec<f64>, Vec<f64>, f64);

/// The chunked, parallel assembly for degree `K` (`W = 2K + 2`, the band's row width).
fn add_points_fixed<const K: usize, const W: usize>(
    a: &mut BandedSym,
    rhs: &mut [f64],
    c0: &mut f64,
    points: &[PointDatum],
    space: &SplineSpace,
) -> Result<()> {
    debug_assert!(W == 2 * K + 2 && K <= MAX_FAST_DEGREE && space.degree() == K);
    debug_assert!(a.bandwidth() + 1 == W && a.n() == 2 * space.dim() && rhs.len() == a.n());
    let chunk = chunk_len(points.len());
    let polys = SpanPolys::<K>::new(space);
    if points.len() <= chunk {
        return accumulate::<K, W>(a.band_mut(), rhs, c0, points, 0, space, &polys);
    }
    let n = a.n();
    let parts: Vec<Result<Sums>> = points
        .par_chunks(chunk)
        .enumerate()
        .map(|(ci, pts)| {
            let mut band = vec![0.0; n * W];
            let mut r = vec![0.0; n];
            let mut c = 0.0;
            accumulate::<K, W>(&mut band, &mut r, &mut c, pts, ci * chunk, space, &polys)?;
            Ok((band, r, c))
        })
        .collect();
    // in chunk order: the first error is that of the first bad point, and the sums
    // do not depend on which thread did what
    let dst = a.band_mut();
    for part in parts {
        let (band, r, c) = part?;
        for (x, y) in dst.iter_mut().zip(&band) {
            *x += y;
        }
        for (x, y) in rhs.iter_mut().zip(&r) {
            *x += y;
        }
        *c0 += c;
    }
    Ok(())
}

/// The non-zero basis functions of degree `K` on each non-empty span as polynomials
/// in `x = t − m_s` about the span's midpoint `m_s`: values and first derivatives
/// by Horner's rule, no division per sample.
///
/// The coefficients are the Taylor coefficients `N_j⁽ᵐ⁾(m_s)/m!` from the
/// Cox–de Boor recursion at the midpoint (exact to rounding), and `|x| ≤ h/2` on the
/// span, so each Horner term is of the size of the basis values and the result
/// agrees with the recursion to a few units of rounding.
struct SpanPolys<const K: usize> {
    /// per span index: `[m_s, C[0][0..=K], …, C[K][0..=K], D[0][0..=K], …, D[K−1][0..=K]]`
    /// with `C[m][j] = N_j⁽ᵐ⁾/m!`, `D[m][j] = (m + 1) C[m + 1][j]`
    table: Vec<f64>,
}

impl<const K: usize> SpanPolys<K> {
    const STRIDE: usize = 1 + (K + 1) * (K + 1) + K * (K + 1);

    fn new(space: &SplineSpace) -> Self {
        let u = space.knots();
        let mut table = vec![0.0; space.dim() * Self::STRIDE];
        for s in space.spans() {
            let m = 0.5 * (u[s] + u[s + 1]);
            let mut b = [[0.0; FAST_LEN]; FAST_LEN];
            crate::bspline::basis_fixed::<K, K, FAST_LEN>(u, s, m, &mut b);
            let row = &mut table[s * Self::STRIDE..(s + 1) * Self::STRIDE];
            row[0] = m;
            let mut fact = 1.0;
            for (d, bd) in b.iter().enumerate().take(K + 1) {
                if d > 0 {
                    fact *= d as f64;
                }
                for j in 0..=K {
                    row[1 + d * (K + 1) + j] = bd[j] / fact;
                }
            }
            for d in 0..K {
                for j in 0..=K {
                    row[1 + (K + 1) * (K + 1) + d * (K + 1) + j] = (d + 1) as f64 * row[1 + (d + 1) * (K + 1) + j];
                }
            }
        }
        Self { table }
    }

    /// `(N_j(t), N_j'(t))` for `j = 0..=K` on span `span` (the functions `span − K + j`).
    #[inline(always)]
    fn eval(&self, span: usize, t: f64) -> ([f64; FAST_LEN], [f64; FAST_LEN]) {
        let row = &self.table[span * Self::STRIDE..(span + 1) * Self::STRIDE];
        let x = t - row[0];
        let c = &row[1..1 + (K + 1) * (K + 1)];
        let dc = &row[1 + (K + 1) * (K + 1)..];
        let mut v = [0.0; FAST_LEN];
        let mut d = [0.0; FAST_LEN];
        v[..=K].copy_from_slice(&c[K * (K + 1)..(K + 1) * (K + 1)]);
        for m in (0..K).rev() {
            for j in 0..=K {
                v[j] = v[j] * x + c[m * (K + 1) + j];
            }
        }
        d[..=K].copy_from_slice(&dc[(K - 1) * (K + 1)..K * (K + 1)]);
        for m in (0..K - 1).rev() {
            for j in 0..=K {
                d[j] = d[j] * x + dc[m * (K + 1) + j];
            }
        }
        (v, d)
    }
}

/// The serial loop over `points` (global indices from `offset`, for error messages)
/// into band storage `band` (rows of width `W`), `rhs` and `c0`.
#[inline(always)]
fn accumulate<const K: usize, const W: usize>(
    band: &mut [f64],
    rhs: &mut [f64],
    c0: &mut f64,
    points: &[PointDatum],
    offset: usize,
    space: &SplineSpace,
    polys: &SpanPolys<K>,
) -> Result<()> {
    let (lo, hi) = space.domain();
    let mut span = K;
    for (i, pd) in points.iter().enumerate() {
        if pd.p.iter().any(|v| !v.is_finite()) || !pd.t.is_finite() {
            return Err(Error::NonFinite(format!("data point {}", offset + i)));
        }
        space.check_param(pd.t)?;
        let t = pd.t.clamp(lo, hi);
        span = space.span_near(t, span);
        let (nv, nd) = polys.eval(span, t);
        let first = span - K;
        let p1 = pd.p[0];
        // residual rows: value row c = (N_j, N_j p1) with target p3 − t p2, weight
        // w_plane; derivative row e = (N'_j, N'_j p1) with target −p2, weight
        // w_generator. Kept reversed (index W − 1 − r) so that row r of the block
        // reads them forwards.
        let (tv, tg, wv, wg) = (pd.p[2] - t * pd.p[1], -pd.p[1], pd.w_plane, pd.w_generator);
        let mut c = [0.0; W];
        let mut e = [0.0; W];
        for jj in 0..=K {
            c[W - 1 - 2 * jj] = nv[jj];
            c[W - 2 - 2 * jj] = nv[jj] * p1;
            e[W - 1 - 2 * jj] = nd[jj];
            e[W - 2 - 2 * jj] = nd[jj] * p1;
        }
        // the block of rows and columns 2·first .. 2·first + W: rows of width W, so
        // entry (r, r − d) of the block is at r·W + d from its start
        let base = 2 * first * W;
        let blk = &mut band[base..base + W * W];
        let rb = &mut rhs[2 * first..2 * first + W];
        for r in 0..W {
            let (wc, we) = (wv * c[W - 1 - r], wg * e[W - 1 - r]);
            rb[r] += wc * tv + we * tg;
            let out = &mut blk[r * W..r * W + r + 1];
            let (cs, es) = (&c[W - 1 - r..], &e[W - 1 - r..]);
            for ((o, x), y) in out.iter_mut().zip(cs).zip(es) {
                *o += wc * x + we * y;
            }
        }
        *c0 += wv * tv * tv + wg * tg * tg;
    }
    Ok(())
}

/// Any degree (the reference loop): for degrees above [`MAX_FAST_DEGREE`] and degree 1.
fn add_points_general(a: &mut BandedSym, rhs: &mut [f64], c0: &mut f64, points: &[PointDatum], space: &SplineSpace) -> Result<()> {
    let k = space.degree();
    for (i, pd) in points.iter().enumerate() {
        if pd.p.iter().any(|v| !v.is_finite()) || !pd.t.is_finite() {
            return Err(Error::NonFinite(format!("data point {i}")));
        }
        space.check_param(pd.t)?;
        let t = pd.t.clamp(space.domain().0, space.domain().1);
        let (first, b) = space.basis_ders(t, 1);
        let p1 = pd.p[0];
        for (row, target, w) in [(&b[0], pd.p[2] - t * pd.p[1], pd.w_plane), (&b[1], -pd.p[1], pd.w_generator)] {
            if w == 0.0 {
                continue;
            }
            let coef = |jj: usize, q: usize| if q == 0 { row[jj] } else { row[jj] * p1 };
            for jj in 0..=k {
                for q in 0..2 {
                    let gi = 2 * (first + jj) + q;
                    let ci = coef(jj, q);
                    rhs[gi] += w * ci * target;
                    for ll in 0..=k {
                        for r in 0..2 {
                            let gl = 2 * (first + ll) + r;
                            if gi >= gl {
                                a.add(gi, gl, w * ci * coef(ll, r));
                            }
                        }
                    }
                }
            }
            *c0 += w * target * target;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Uneven knots (a double one where the degree allows) and `m` samples, sorted
    /// or shuffled, some with zero generator weight, some at the ends of the domain.
    fn case(k: usize, m: usize, sorted: bool, seed: u64) -> (SplineSpace, Vec<PointDatum>) {
        let mut r = Lcg(seed);
        let mut interior: Vec<f64> = (0..9).map(|i| -0.9 + 2.2 * (i as f64 + 0.3 + 0.4 * r.next()) / 9.0).collect();
        if k >= 2 {
            interior.insert(4, interior[4]);
        }
        let sp = SplineSpace::from_interior(k, -1.0, 1.5, &interior).unwrap();
        let mut pts: Vec<PointDatum> = (0..m)
            .map(|i| {
                let t = match i {
                    0 => -1.0,
                    1 => 1.5,
                    _ => -1.0 + 2.5 * r.next(),
                };
                let p = [4.0 * r.next() - 2.0, 3.0 * r.next() - 1.0, 10.0 * r.next() - 5.0];
                PointDatum { p, t, w_plane: 0.5 + r.next(), w_generator: if i % 7 == 0 { 0.0 } else { 0.01 + r.next() } }
            })
            .collect();
        if sorted {
            pts.sort_by(|a, b| a.t.total_cmp(&b.t));
        }
        (sp, pts)
    }

    type AddPoints = fn(&mut BandedSym, &mut [f64], &mut f64, &[PointDatum], &SplineSpace) -> Result<()>;

    fn assemble_with(f: AddPoints, sp: &SplineSpace, pts: &[PointDatum]) -> (BandedSym, Vec<f64>, f64) {
        let n = 2 * sp.dim();
        let mut a = BandedSym::zeros(n, 2 * sp.degree() + 1);
        let mut rhs = vec![0.0; n];
        let mut c0 = 0.0;
        f(&mut a, &mut rhs, &mut c0, pts, sp).unwrap();
        (a, rhs, c0)
    }

    #[test]
    fn fast_assembly_matches_the_reference_loop_to_rounding() {
        for k in 2..=MAX_FAST_DEGREE {
            for (m, sorted) in [(500, true), (3000, false), (3 * MIN_CHUNK + 17, true), (2 * MIN_CHUNK + 5, false)] {
                let (sp, pts) = case(k, m, sorted, 17 + k as u64 + m as u64);
                let (a1, r1, c1) = assemble_with(add_points, &sp, &pts);
                let (a2, r2, c2) = assemble_with(add_points_general, &sp, &pts);
                let n = a1.n();
                for i in 0..n {
                    for j in i.saturating_sub(a1.bandwidth())..=i {
                        // relative to the diagonal (the entry's Cauchy–Schwarz bound)
                        let s = (a2.get(i, i) * a2.get(j, j)).sqrt();
                        assert!((a1.get(i, j) - a2.get(i, j)).abs() <= 1e-13 * s, "k={k} m={m} ({i},{j}): {} vs {}", a1.get(i, j), a2.get(i, j));
                    }
                    let s = r2.iter().fold(0.0f64, |x, v| x.max(v.abs()));
                    assert!((r1[i] - r2[i]).abs() <= 1e-13 * s, "k={k} m={m} rhs {i}");
                }
                assert!((c1 - c2).abs() <= 1e-13 * c2.abs(), "k={k} m={m}: {c1} vs {c2}");
            }
        }
    }

    #[test]
    fn parallel_assembly_does_not_depend_on_the_thread_count() {
        let (sp, pts) = case(3, 5 * MIN_CHUNK + 3, false, 99);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| assemble_with(add_points, &sp, &pts))
        };
        let (a1, r1, c1) = run(1);
        for threads in [2, 3, 5] {
            let (a2, r2, c2) = run(threads);
            let bits = |a: &BandedSym| {
                (0..a.n()).flat_map(|i| (i.saturating_sub(a.bandwidth())..=i).map(move |j| (i, j))).map(|(i, j)| a.get(i, j).to_bits()).collect::<Vec<_>>()
            };
            assert_eq!(bits(&a1), bits(&a2), "{threads} threads");
            assert_eq!(r1.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), r2.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
            assert_eq!(c1.to_bits(), c2.to_bits());
        }
    }

    #[test]
    fn first_bad_point_is_reported_as_by_a_serial_loop() {
        let (sp, mut pts) = case(3, 4 * MIN_CHUNK, true, 5);
        pts[3 * MIN_CHUNK + 1].p[1] = f64::NAN;
        pts[2 * MIN_CHUNK + 9].t = 7.0;
        let n = 2 * sp.dim();
        let mut a = BandedSym::zeros(n, 7);
        let mut rhs = vec![0.0; n];
        let mut c0 = 0.0;
        match add_points(&mut a, &mut rhs, &mut c0, &pts, &sp) {
            Err(Error::ParameterOutOfRange { t, .. }) => assert_eq!(t, 7.0),
            other => panic!("{other:?}"),
        }
        pts[2 * MIN_CHUNK + 9].t = 0.0;
        match add_points(&mut a, &mut rhs, &mut c0, &pts, &sp) {
            Err(Error::NonFinite(msg)) => assert_eq!(msg, format!("data point {}", 3 * MIN_CHUNK + 1)),
            other => panic!("{other:?}"),
        }
    }
}
