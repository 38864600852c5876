//! Fitting one developable segment given as world-space samples with normals:
//! choose its frame, express the data in type-(3) form, fit to a tolerance, and
//! map the segment's boundary onto the fitted surface (the trim).
use crate::dual::{dot3, norm3, DevelopableType3};
use crate::error::{Error, Result};
use crate::fit::{
    fit_type3_adaptive, foot_point, AdaptiveOptions, DeviationStats, EndCondition, FitData, FitOptions, FitReport, KnotPlacement, PointDatum, Smoothing,
};
use crate::patch::RuledPatch;
use crate::segment::Frame;

/// Options for fitting one segment.
#[derive(Clone, Debug)]
pub struct SegmentFitOptions {
    /// spline degree (default 3)
    pub degree: usize,
    /// required max point-to-surface distance (model units)
    pub tolerance: f64,
    /// largest number of control planes to try
    pub max_control_planes: usize,
    /// half-angle γ₀ of the normal cone around the frame's z axis (radians)
    pub max_normal_angle: f64,
    /// weight of the generator residual relative to the plane residual (≈ 0.01:
    /// the generator residual follows normal error fully)
    pub generator_weight: f64,
    /// parameter-correction passes (each sample's t replaced by its foot parameter)
    pub correction_passes: usize,
    /// keep the curve of regression out of the data's region (paper §4.4); on by default
    pub keep_cuspidal_edge_out: bool,
    /// a wavelet level of detail (§4.5 (a)): the fit is projected on dyadic knots and
    /// truncated to `2^lod` spans; the deviation reported is that of the truncation
    pub lod: Option<usize>,
    /// segments with more samples are fitted on an evenly spread subset of this many
    /// (plus every boundary sample); the deviation is then measured over all samples
    /// and, if it misses the tolerance, the fit is redone on all of them. A spline of
    /// at most `max_control_planes` planes is fixed by far fewer samples than this.
    pub max_fit_samples: usize,
    /// rulings shared with already-fitted or jointly decided neighbours: the fit ends
    /// on each of them with the given tangent plane (a G1 join by fixed boundary
    /// planes, §4.2), so neighbouring faces meet along the same line to rounding
    pub joins: Vec<RulingJoin>,
    /// the apex (world) of a cone whose every ruling runs through it, a corner of
    /// the data (a fan of a square-to-round transition): the fit is held to planes
    /// through it ([`FitOptions::through_origin`] in a frame with its origin there),
    /// so its curve of regression is that one point, on the data's boundary and out
    /// of its interior (§4.4 asks no more of it). The data must lie on one side of it
    /// along the rulings; the patch then reaches it (`C_a` is the apex) and the trim
    /// runs through it between its two end rulings.
    pub apex: Option<[f64; 3]>,
}

/// A ruling this segment shares with a neighbour, and the tangent plane along it
/// (world coordinates). The segment's fit ends on it: with `U(t) = (u₀, u₁, t, −1)`
/// the plane gives `U(t_e)` and the line gives the derivative plane
/// `U'(t_e) = (u₀', u₁', 1, 0)` (the ruling is `U ∩ U'`, eq. 4), which fix the two end
/// control planes ([`EndCondition`]).
#[derive(Clone, Debug, PartialEq)]
pub struct RulingJoin {
    /// one end of the shared ruling segment
    pub p: [f64; 3],
    /// the other end
    pub q: [f64; 3],
    /// unit normal of the common tangent plane (either orientation; made ⟂ `q − p`)
    pub normal: [f64; 3],
    /// this segment's samples on the shared chain (indices into its points): their
    /// run of the boundary becomes the one edge `p q`, so that both faces' trims end
    /// on the same two points
    pub samples: Vec<usize>,
    /// only the plane is imposed: the fit ends tangent to it along the ruling the data
    /// ask for, and `p q` moves onto that ruling (a curved face meeting a planar one,
    /// whose outline then follows; see [`JoinOutcome::lines`])
    pub plane_only: bool,
}

/// What became of the joins asked for in [`SegmentFitOptions::joins`].
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct JoinOutcome {
    /// index into the requested joins of each join the fit ends on
    pub applied: Vec<usize>,
    /// the shared line of each applied join (world, in `applied` order): the join's
    /// `p q`, or for a plane-only join the fitted end ruling between the points over `p`
    /// and `q` (they lie in the join's plane to rounding)
    pub lines: Vec<([f64; 3], [f64; 3])>,
    /// joins not used, and why
    pub skipped: Vec<(usize, String)>,
}

impl RulingJoin {
    /// The end condition this join sets in `frame`, with the plane's parameter `t_e`.
    ///
    /// # Errors
    /// [`Error::Geometry`] when the plane is perpendicular to the frame's tangent
    /// planes (`n_z ≈ 0`) or the ruling runs across `e_x` (`|Δx| < 0.1 |q − p|`: the
    /// derivative plane is then ill-determined).
    pub fn end_condition(&self, frame: &Frame, at_end: bool) -> Result<(EndCondition, f64)> {
        let (p, q) = (frame.to_local(self.p), frame.to_local(self.q));
        let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
        let len = norm3(d);
        let mut n = frame.normal_to_local(self.normal);
        // the plane contains the ruling
        let k = dot3(n, d) / (len * len).max(1e-300);
        n = [n[0] - k * d[0], n[1] - k * d[1], n[2] - k * d[2]];
        let nl = norm3(n);
        if !(len > 0.0) || !(nl > 0.0) || (n[2] / nl).abs() < 0.1 {
            return Err(Error::Geometry("the joint's tangent plane is steep in the segment's frame".into()));
        }
        if d[0].abs() < 0.1 * len {
            return Err(Error::Geometry("the joint's ruling runs across the segment's ruling axis".into()));
        }
        // z = u0 + u1 x + t y with normal ∝ (u1, t, −1)
        let (u1, te) = (-n[0] / n[2], -n[1] / n[2]);
        let m = [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1]), 0.5 * (p[2] + q[2])];
        let u0 = m[2] - u1 * m[0] - te * m[1];
        // derivative plane u0' + u1' x + y = 0 through both ends of the ruling
        let du1 = -(q[1] - p[1]) / (q[0] - p[0]);
        let du0 = -p[1] - du1 * p[0];
        let derivative = (!self.plane_only).then_some([du0, du1]);
        Ok((EndCondition { at_end, plane: [u0, u1], derivative }, te))
    }
}

/// A trim vertex during the join snapping: (sample index, `(s, t)`, `(t, x)`).
type TrimEntry = (Option<usize>, [f64; 2], [f64; 2], Option<[f64; 3]>);

/// How far behind a cone's apex (relative to the piece's extent along the rulings)
/// a sample may lie, and how near it counts as at the apex.
const APEX_SIDE_REL: f64 = 1e-9;

/// A trim loop in `(s, t)` and `(t, x)` with each run of entries at the apex
/// (`x ≤ at`) replaced by two: at the `t` of the entry before the run and of the one
/// after it, so the loop runs up one end ruling to the apex, along `s = 0` (one
/// point in space, a zero-length edge) and down the other.
fn through_apex(st: &[[f64; 2]], tx: &[[f64; 2]], at: f64) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let n = tx.len();
    let apex = |k: usize| tx[k][1] <= at;
    if n < 3 || (0..n).all(apex) || !(0..n).any(apex) {
        return (st.to_vec(), tx.to_vec());
    }
    let (mut out_st, mut out_tx): (Vec<[f64; 2]>, Vec<[f64; 2]>) = (Vec::with_capacity(n + 1), Vec::with_capacity(n + 1));
    let mut push = |s: [f64; 2], x: [f64; 2]| {
        if out_st.last() != Some(&s) {
            out_st.push(s);
            out_tx.push(x);
        }
    };
    for k in 0..n {
        if !apex(k) {
            push(st[k], tx[k]);
            continue;
        }
        let (prev, next) = ((k + n - 1) % n, (k + 1) % n);
        if !apex(prev) {
            push([0.0, tx[prev][0]], [tx[prev][0], 0.0]);
        }
        if !apex(next) {
            push([0.0, tx[next][0]], [tx[next][0], 0.0]);
        }
    }
    if out_st.len() > 1 && out_st.first() == out_st.last() {
        out_st.pop();
        out_tx.pop();
    }
    (out_st, out_tx)
}

/// The one cyclic run of true entries of `inside`: (start position, length); `None`
/// when they form no run, more than one, or the whole loop.
pub(crate) fn single_run(inside: &[bool]) -> Option<(usize, usize)> {
    let n = inside.len();
    let count = inside.iter().filter(|b| **b).count();
    if count == 0 || count == n {
        return None;
    }
    let starts: Vec<usize> = (0..n).filter(|&k| inside[k] && !inside[(k + n - 1) % n]).collect();
    (starts.len() == 1).then(|| (starts[0], count))
}

/// Default of [`SegmentFitOptions::max_fit_samples`].
pub const MAX_FIT_SAMPLES: usize = 1 << 15;

impl Default for SegmentFitOptions {
    fn default() -> Self {
        Self {
            degree: 3,
            tolerance: 1e-3,
            max_control_planes: 130,
            max_normal_angle: 80f64.to_radians(),
            generator_weight: 0.01,
            correction_passes: 3,
            keep_cuspidal_edge_out: true,
            lod: None,
            max_fit_samples: MAX_FIT_SAMPLES,
            joins: Vec::new(),
            apex: None,
        }
    }
}

/// The samples a large segment is fitted on: every `⌈n/cap⌉`-th one and the
/// boundary, with weights scaled by `n / m` so that the objective keeps its size.
fn fit_subset(data: &FitData, boundary: &[Vec<usize>], cap: usize) -> FitData {
    let n = data.points.len();
    let stride = n.div_ceil(cap.max(1));
    let mut keep = vec![false; n];
    for i in (0..n).step_by(stride.max(1)) {
        keep[i] = true;
    }
    for &i in boundary.iter().flatten() {
        if let Some(k) = keep.get_mut(i) {
            *k = true;
        }
    }
    let m = keep.iter().filter(|k| **k).count().max(1);
    let scale = n as f64 / m as f64;
    let points = data
        .points
        .iter()
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(p, _)| PointDatum { w_plane: p.w_plane * scale, w_generator: p.w_generator * scale, ..*p })
        .collect();
    FitData { points, ..FitData::default() }
}

/// One fitted segment.
#[derive(Clone, Debug)]
pub struct FittedSegment {
    /// the segment's frame
    pub frame: Frame,
    /// the fit (surface in the local frame, deviations in model units)
    pub fit: FitReport,
    /// the slab `x ∈ [a, b]` (local) covered by the data
    pub slab: (f64, f64),
    /// the exact (1,k) patch of the slab, in world coordinates
    pub patch_world: RuledPatch,
    /// the boundary loops mapped to the patch's `(s, t)` parameters
    pub trim_st: Vec<Vec<[f64; 2]>>,
    /// the boundary loops in the surface's `(t, x)` parameters (for the development)
    pub trim_tx: Vec<Vec<[f64; 2]>>,
    /// every sample's foot point on the surface as patch parameters `(s, t)`
    pub samples_st: Vec<[f64; 2]>,
    /// where the curve of regression lies relative to the data, and what keeping it out cost
    pub regression: Option<crate::fit::regression::RegressionCheck>,
    /// which of the requested ruling joins the fit ends on
    pub joins: JoinOutcome,
    /// each sample's distance to the faces as written (trimmed), once measured
    /// ([`super::trimmed::measure_to_trimmed_faces`]); the deviation stated is theirs
    pub written_deviation: Option<Vec<f64>>,
}

impl FittedSegment {
    /// The fitted surface (local frame).
    pub fn surface(&self) -> &DevelopableType3 {
        &self.fit.surface
    }
    /// Deviation statistics of the data from the surface (model units).
    pub fn deviation(&self) -> DeviationStats {
        self.fit.deviation
    }
}

/// Fits a developable to world-space samples with unit normals, optional per-sample
/// weights (e.g. vertex areas), and boundary loops given as indices into `points`.
///
/// # Errors
/// [`Error::Geometry`] when the normals leave the cone of half-angle γ₀ (the caller
/// must segment first); [`Error::NotDevelopable`] when the tolerance cannot be met;
/// fit errors.
pub fn fit_segment(
    points: &[[f64; 3]],
    normals: &[[f64; 3]],
    weights: Option<&[f64]>,
    boundary: &[Vec<usize>],
    opts: &SegmentFitOptions,
) -> Result<FittedSegment> {
    if points.len() != normals.len() {
        return Err(Error::DimensionMismatch { what: "normals", expected: points.len(), got: normals.len() });
    }
    if points.iter().chain(normals).flatten().any(|v| !v.is_finite()) {
        return Err(Error::NonFinite("segment samples".into()));
    }
    let mut frame = Frame::from_normals(points, normals)?;
    if let Some(apex) = opts.apex {
        if !apex.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFinite("cone apex".into()));
        }
        // the apex at the origin, x pointing from it into the data (turning the
        // frame half a turn about ez keeps it right-handed)
        frame.origin = apex;
        let mean_x: f64 = points.iter().map(|p| frame.to_local(p)[0]).sum();
        if mean_x < 0.0 {
            frame.axes[0] = frame.axes[0].map(|v| -v);
            frame.axes[1] = frame.axes[1].map(|v| -v);
        }
    }
    let cos_max = opts.max_normal_angle.cos();
    let mean_w = weights.map_or(1.0, |w| w.iter().sum::<f64>() / w.len().max(1) as f64);
    // the sample's normal in the frame, turned to +z
    let local_normal = |n: &[f64; 3]| {
        let nl = frame.normal_to_local(n);
        if nl[2] < 0.0 {
            nl.map(|v| -v)
        } else {
            nl
        }
    };
    use rayon::prelude::*;
    if normals.par_iter().with_min_len(1 << 14).any(|n| local_normal(n)[2] < cos_max) {
        if let Some((i, nl)) = normals.iter().map(local_normal).enumerate().find(|(_, nl)| nl[2] < cos_max) {
            return Err(Error::Geometry(format!(
                "sample {i}: its normal is {:.1}° from the segment's axis (limit {:.1}°); segment the input first",
                nl[2].clamp(-1.0, 1.0).acos().to_degrees(),
                opts.max_normal_angle.to_degrees()
            )));
        }
    }
    let datum = |i: usize| {
        let nl = local_normal(&normals[i]);
        // tangent plane z = u0 + u1 x + t y has normal ∝ (u1, t, −1), so t = −n_y/n_z
        // (either orientation of n)
        let t = -nl[1] / nl[2];
        let w = weights.map_or(1.0, |w| w[i] / mean_w);
        // the plane residual is vertical; sin²γ = 1/(1 + u₁² + t²) turns it into the
        // normal distance (§4.2), with u₁ = −n_x/n_z from the sample's normal. The
        // generator residual is a horizontal offset in the plane z = 0; within the
        // tangent plane it is longer by √(1 + t²).
        let u1 = -nl[0] / nl[2];
        let sin2 = 1.0 / (1.0 + u1 * u1 + t * t);
        PointDatum { p: frame.to_local(points[i]), t, w_plane: w * sin2, w_generator: opts.generator_weight * w * (1.0 + t * t) * sin2 }
    };
    let mut data = FitData { points: (0..points.len()).into_par_iter().with_min_len(1 << 12).map(datum).collect(), ..FitData::default() };
    let mut base = FitOptions {
        degree: opts.degree,
        control_planes: opts.degree + 2,
        knots: KnotPlacement::UniformAngle,
        smoothing: Smoothing::Auto,
        correction_passes: opts.correction_passes,
        through_origin: opts.apex.is_some(),
        ..FitOptions::default()
    };
    // The surface must reach past the data's end rulings: a fit whose domain ends at
    // the data's extreme slopes stops short of the corner samples wherever its
    // parametrisation differs slightly from theirs (boundary samples have one-sided
    // normals, so their slopes are biased). So extend the domain by 3 %.
    let (tlo, thi) = data.points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.t), b.max(p.t)));
    let (mut lo, mut hi) = (tlo - 0.03 * (thi - tlo), thi + 0.03 * (thi - tlo));
    // joins: the domain ends exactly at the shared ruling's plane, which lies at an
    // end of the data's slopes (within a tenth of their range)
    let mut outcome = JoinOutcome::default();
    let mut ends: [Option<(EndCondition, f64, usize)>; 2] = [None, None];
    if opts.lod.is_none() {
        for (ji, j) in opts.joins.iter().enumerate() {
            let near = |te: f64| (te - tlo).abs() <= (te - thi).abs();
            let probe = j.end_condition(&frame, false).and_then(|(_, te)| {
                let at_end = !near(te);
                let edge = if at_end { thi } else { tlo };
                if (te - edge).abs() > 0.1 * (thi - tlo) {
                    return Err(Error::Geometry(format!("its plane (t = {te:.6}) is not at an end of the segment's slopes [{tlo:.6}, {thi:.6}]")));
                }
                j.end_condition(&frame, at_end)
            });
            match probe {
                Ok((ec, te)) => {
                    let slot = usize::from(ec.at_end);
                    if ends[slot].is_some() {
                        outcome.skipped.push((ji, "another join already ends the segment on that side".into()));
                    } else {
                        ends[slot] = Some((ec, te, ji));
                    }
                }
                Err(e) => outcome.skipped.push((ji, e.to_string())),
            }
        }
        if let Some((_, te, _)) = ends[0] {
            lo = te;
        }
        if let Some((_, te, _)) = ends[1] {
            hi = te;
        }
        if !(hi > lo) {
            for e in ends.iter_mut() {
                if let Some((_, _, ji)) = e.take() {
                    outcome.skipped.push((ji, "the joins at both ends leave no domain".into()));
                }
            }
            (lo, hi) = (tlo - 0.03 * (thi - tlo), thi + 0.03 * (thi - tlo));
        }
        for (ec, _, ji) in ends.iter().flatten() {
            base.ends.push(*ec);
            outcome.applied.push(*ji);
        }
        outcome.applied.sort_unstable();
        // samples whose slopes overshoot a joined end start their foot search there
        for pd in &mut data.points {
            pd.t = pd.t.clamp(lo, hi);
        }
    }
    base.t_range = Some((lo, hi));
    let subset = (data.points.len() > opts.max_fit_samples).then(|| fit_subset(&data, boundary, opts.max_fit_samples));
    let fit_data = subset.as_ref().unwrap_or(&data);
    let mut fit =
        fit_type3_adaptive(fit_data, &AdaptiveOptions { base: base.clone(), tolerance: opts.tolerance, max_control_planes: opts.max_control_planes })?;
    let mut regression = None;
    if opts.keep_cuspidal_edge_out && opts.apex.is_some() {
        // a cone's point of regression is its apex, held on the data's boundary by
        // the planes through it; its sections must not turn back (u₁'' of one sign,
        // Lemma 6 with u₀'' = 0), or the development folds along the ruling there
        use crate::fit::regression::{fit_type3_clear_in, RegressionOptions};
        let corrected = FitData { points: fit.points.clone(), ..FitData::default() };
        let far = fit.points.iter().fold(0.0f64, |m, p| m.max(p.p[0]));
        let ropts = RegressionOptions::slab(0.5 * far, far);
        let copts = FitOptions { correction_passes: 1, ..base.clone() };
        let space = fit.surface.space().clone();
        match fit_type3_clear_in(&corrected, &space, &copts, &ropts) {
            Ok((r, check)) => {
                if check.constrained {
                    fit = r;
                }
                regression = Some(check);
            }
            Err(Error::RegressionInfeasible { .. }) => {}
            Err(Error::Singular(_)) => {}
            Err(e) => return Err(e),
        }
    }
    if opts.keep_cuspidal_edge_out && opts.apex.is_none() {
        // §4.4: keep the regression curve out of the x-range the data cover on each
        // span; refine when the constraint costs the tolerance
        use crate::fit::regression::{fit_type3_clear_in, RegressionOptions};
        let mut space = fit.surface.space().clone();
        let corrected = FitData { points: fit.points.clone(), ..FitData::default() };
        let ropts = RegressionOptions::data_band(0.02);
        let copts = FitOptions { correction_passes: 1, ..base.clone() };
        let mut last_check = None;
        for _ in 0..3 {
            match fit_type3_clear_in(&corrected, &space, &copts, &ropts) {
                Ok((r, check)) => {
                    let ok = r.deviation.max <= opts.tolerance;
                    let constrained = check.constrained;
                    last_check = Some(check.clone());
                    if ok {
                        if constrained {
                            fit = r;
                        }
                        regression = Some(check);
                        break;
                    }
                }
                // infeasible in this space, or the solver could not settle: refine
                Err(Error::RegressionInfeasible { .. }) => {}
                Err(Error::Singular(_)) => {}
                Err(e) => return Err(e),
            }
            let (lo, hi) = space.domain();
            let n = space.dim();
            let next = crate::fit::choose_space(
                &corrected,
                &FitOptions { control_planes: space.degree() + 2 * (n - space.degree()), t_range: Some((lo, hi)), ..base.clone() },
            )?;
            if next.dim() > opts.max_control_planes {
                break;
            }
            space = next;
        }
        if regression.is_none() {
            // the edge could not be kept out within the tolerance: keep the fit, say so
            regression = last_check;
        }
    }
    // the shared lines: as asked, or the fitted end ruling over the asked ends
    let (dlo, dhi) = fit.surface.space().domain();
    outcome.lines = outcome
        .applied
        .iter()
        .map(|&ji| {
            let j = &opts.joins[ji];
            if !j.plane_only {
                return (j.p, j.q);
            }
            let te = if ends[1].as_ref().is_some_and(|e| e.2 == ji) { dhi } else { dlo };
            let on_ruling = |e: &[f64; 3]| frame.to_world(fit.surface.point(te, frame.to_local(e)[0]));
            (on_ruling(&j.p), on_ruling(&j.q))
        })
        .collect();
    // the samples' x is not changed by the fit: the slab is that of all of them
    let (mut a, mut b) = data.points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.p[0]), hi.max(p.p[0])));
    // and the ends of the shared lines it ends on (they may lie a little beyond the
    // samples: the line is fitted to the chain)
    for line in &outcome.lines {
        for e in [line.0, line.1] {
            let x = frame.to_local(e)[0];
            (a, b) = (a.min(x), b.max(x));
        }
    }
    if !(b > a) {
        return Err(Error::Geometry("the samples have no extent along the rulings".into()));
    }
    if opts.apex.is_some() {
        // the rulings run from the apex one way: samples behind it would put the
        // apex inside the piece
        if a < -APEX_SIDE_REL * b {
            return Err(Error::Geometry(format!("the cone's apex lies inside the piece (samples {:.3e} behind it along the rulings, {:.3e} ahead)", -a, b)));
        }
        a = 0.0;
    }
    if let Some(level) = opts.lod {
        // multiresolution of the dual curve: project on the finest dyadic space that
        // holds the fit, decompose, keep the coarse part of level `lod`
        use crate::mra::wavelet::Multires;
        let spans = fit.surface.space().dim() - fit.surface.space().degree();
        let finest = (spans as f64).log2().ceil().max(level as f64) as usize;
        let metric = crate::metric::PlaneMetric::polygon(&[[a, 0.0], [b, 0.0], [b, 1.0], [a, 1.0]]);
        let (m, _) = Multires::decompose_projected(&fit.surface, finest, level.min(finest), &metric, (a, b))?;
        let surf = m.reconstruct(level)?;
        fit.deviation = crate::fit::point_deviations(&surf, &fit.points);
        fit.surface = surf;
    }
    // every sample's foot point (parameter and distance), in parallel; for a fit on
    // a subset these give the deviation over all samples
    let (t0, t1) = fit.surface.space().domain();
    let feet: Vec<(f64, f64)> = if subset.is_some() {
        data.points.par_iter().with_min_len(1024).with_max_len(1 << 13).map(|pd| foot_point(&fit.surface, &pd.p, pd.t)).collect()
    } else {
        fit.points.par_iter().with_min_len(1024).with_max_len(1 << 13).map(|pd| foot_point(&fit.surface, &pd.p, pd.t)).collect()
    };
    if subset.is_some() {
        let dev = crate::fit::DeviationStats::of_distances(&feet.iter().map(|f| f.1).collect::<Vec<f64>>());
        if dev.max > opts.tolerance && opts.lod.is_none() {
            // the subset missed something: fit on everything
            return fit_segment(points, normals, weights, boundary, &SegmentFitOptions { max_fit_samples: usize::MAX, ..opts.clone() });
        }
        fit.points = data.points.par_iter().zip(&feet).with_min_len(1 << 12).map(|(pd, &(t, _))| PointDatum { t: t.clamp(t0, t1), ..*pd }).collect();
        fit.deviation = dev;
    }
    let local_patch = fit.surface.to_patch(a, b)?;
    let patch_world = local_patch.transformed(&frame.rotation_to_world(), &frame.origin);
    let mut trim_st = Vec::new();
    let mut trim_tx = Vec::new();
    for lp in boundary {
        let mut st = Vec::with_capacity(lp.len());
        let mut tx = Vec::with_capacity(lp.len());
        for &i in lp {
            let Some(pd) = fit.points.get(i) else {
                return Err(Error::DimensionMismatch { what: "boundary index", expected: points.len(), got: i });
            };
            let t = feet[i].0.clamp(t0, t1);
            let x = pd.p[0];
            st.push([((x - a) / (b - a)).clamp(0.0, 1.0), t]);
            tx.push([t, x]);
        }
        trim_st.push(st);
        trim_tx.push(tx);
    }
    // the chain of each applied join becomes the single edge between the shared
    // line's ends, at the domain's end parameter: both neighbours' trims then end on
    // the same two points of the same ruling
    if !outcome.applied.is_empty() {
        let (lo_t, hi_t) = fit.surface.space().domain();
        // per loop: (sample index, (s, t), (t, x), where a line's end is); the line's
        // ends carry no sample
        let mut loops: Vec<Vec<TrimEntry>> = boundary
            .iter()
            .zip(trim_st.iter().zip(&trim_tx))
            .map(|(lp, (st, tx))| lp.iter().zip(st.iter().zip(tx)).map(|(&i, (a, b))| (Some(i), *a, *b, None)).collect())
            .collect();
        let near = (b - a) * 1e-9;
        for (&ji, &(jp, jq)) in outcome.applied.iter().zip(&outcome.lines) {
            let j = &opts.joins[ji];
            let te = if ends[1].as_ref().is_some_and(|e| e.2 == ji) { hi_t } else { lo_t };
            let on_chain: std::collections::HashSet<usize> = j.samples.iter().copied().collect();
            // a line's end counts where it is one of the chain's samples (a cone's
            // apex ends both of its end rulings: the first join's line takes it)
            let at_sample = |e: &[f64; 3]| j.samples.iter().any(|&i| points.get(i).is_some_and(|p| norm3(crate::dual::sub3(p, e)) <= near));
            for lp in loops.iter_mut() {
                let inside: Vec<bool> = lp.iter().map(|e| e.0.map_or_else(|| e.3.as_ref().is_some_and(at_sample), |i| on_chain.contains(&i))).collect();
                let Some((start, len)) = single_run(&inside) else { continue };
                if len < 2 {
                    continue;
                }
                let Some(first) = lp[start].0.map(|i| points[i]).or(lp[start].3) else { continue };
                let (pa, pb) = if norm3(crate::dual::sub3(first, jp)) <= norm3(crate::dual::sub3(first, jq)) { (jp, jq) } else { (jq, jp) };
                let n = lp.len();
                let mut next = Vec::with_capacity(n - len + 2);
                for end in [pa, pb] {
                    let x = frame.to_local(end)[0];
                    next.push((None, [((x - a) / (b - a)).clamp(0.0, 1.0), te], [te, x], Some(end)));
                }
                next.extend((start + len..start + n).map(|k| lp[k % n]));
                *lp = next;
            }
        }
        trim_st = loops.iter().map(|l| l.iter().map(|e| e.1).collect()).collect();
        trim_tx = loops.iter().map(|l| l.iter().map(|e| e.2).collect()).collect();
    }
    if opts.apex.is_some() {
        // the apex is one point of the surface but a segment `s = 0` of its
        // parameters: the trim runs along it from the ruling it came in on to the one
        // it leaves on (else the trim's edges to and from the apex cross the rulings)
        for (st, tx) in trim_st.iter_mut().zip(trim_tx.iter_mut()) {
            (*st, *tx) = through_apex(st, tx, APEX_SIDE_REL * (b - a));
        }
    }
    let samples_st =
        fit.points.par_iter().zip(&feet).with_min_len(1 << 12).map(|(pd, &(t, _))| [((pd.p[0] - a) / (b - a)).clamp(0.0, 1.0), t.clamp(t0, t1)]).collect();
    Ok(FittedSegment { frame, fit, slab: (a, b), patch_world, trim_st, trim_tx, samples_st, regression, joins: outcome, written_deviation: None })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dual::cross3;

    #[test]
    fn a_cone_fan_is_fitted_through_its_apex_and_trimmed_through_it() {
        // an oblique cone from the apex (2, −1, 3) over a quarter of the circle of
        // radius 1.2 in the plane z = 0 centred at the origin, rotated: the samples
        // on rulings from the apex (the apex itself one of them), the boundary the
        // apex, the first ruling, the arc and the last ruling back
        let apex = [2.0, -1.0, 3.0];
        let (rot, off) = ([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [5.0, -3.0, 12.0]);
        let place = |p: [f64; 3]| [0, 1, 2].map(|i| off[i] + (0..3).map(|j| rot[i][j] * p[j]).sum::<f64>());
        let turn = |n: [f64; 3]| [0, 1, 2].map(|i| (0..3).map(|j| rot[i][j] * n[j]).sum::<f64>());
        let circle = |phi: f64| [1.2 * phi.cos(), 1.2 * phi.sin(), 0.0];
        let (mut pts, mut nrm) = (vec![place(apex)], vec![[0.0; 3]]);
        let (m, rows) = (24, 6);
        for j in 0..=m {
            let phi = 0.3 + 1.5 * j as f64 / m as f64;
            let c = circle(phi);
            let dc = [-1.2 * phi.sin(), 1.2 * phi.cos(), 0.0];
            let n = cross3(crate::dual::sub3(c, apex), dc);
            let n = n.map(|v| v / norm3(n));
            for i in 1..=rows {
                let s = i as f64 / rows as f64;
                pts.push(place([0, 1, 2].map(|k| apex[k] + s * (c[k] - apex[k]))));
                nrm.push(turn(n));
            }
        }
        // the apex carries the mean normal (it has them all)
        let mean = nrm.iter().skip(1).fold([0.0; 3], |a, n| [a[0] + n[0], a[1] + n[1], a[2] + n[2]]);
        nrm[0] = mean.map(|v| v / norm3(mean));
        let at = |j: usize, i: usize| 1 + j * rows + (i - 1);
        let mut lp = vec![0];
        lp.extend((1..=rows).map(|i| at(0, i)));
        lp.extend((1..=m).map(|j| at(j, rows)));
        lp.extend((1..rows).rev().map(|i| at(m, i)));
        let mut w = vec![1.0; pts.len()];
        w[0] = 0.0;
        let opts = SegmentFitOptions { tolerance: 1e-6, apex: Some(place(apex)), ..Default::default() };
        let seg = fit_segment(&pts, &nrm, Some(&w), &[lp], &opts).unwrap();
        assert!(seg.deviation().max <= 1e-6, "{:?}", seg.deviation());
        // every plane holds the apex: u₀ ≡ 0 in the frame on it, and the patch's
        // s = 0 side is the apex
        assert_eq!(seg.frame.origin, place(apex));
        assert!(seg.surface().u0().iter().all(|&v| v == 0.0), "{:?}", seg.surface().u0());
        assert_eq!(seg.slab.0, 0.0);
        for p in &seg.patch_world.poles_a {
            assert!(norm3(crate::dual::sub3(p, place(apex))) < 1e-12, "{p:?}");
        }
        // the trim runs up the first ruling to the apex, along s = 0 and down the
        // last: two entries at s = 0, at the t of their neighbours
        let st = &seg.trim_st[0];
        let n = st.len();
        let at_apex: Vec<usize> = (0..n).filter(|&k| st[k][0] == 0.0).collect();
        assert_eq!(at_apex.len(), 2, "{st:?}");
        let (k0, k1) = (at_apex[0], at_apex[1]);
        assert_eq!((k0 + 1) % n, k1 % n, "{st:?}");
        assert_eq!(st[k0][1], st[(k0 + n - 1) % n][1]);
        assert_eq!(st[k1][1], st[(k1 + 1) % n][1]);
        // the development is the cone's: no fold, the rulings' lengths kept
        let d = crate::develop::Development::new(
            crate::develop::InFrame::new(seg.surface().clone(), seg.frame.rotation_to_world(), seg.frame.origin).unwrap(),
            crate::develop::Region::polygon(seg.trim_tx[0].clone(), vec![]).unwrap(),
            crate::develop::DevelopOptions::default(),
        )
        .unwrap();
        assert!(!d.folds());
        let rep = d.report();
        assert!(rep.max_length_error_rel < 1e-9 && rep.area_error_rel < 1e-9, "{rep:?}");
    }

    #[test]
    fn a_trim_through_an_apex_runs_along_its_two_end_rulings() {
        // (s, t) and (t, x) of a loop that touches the apex x = 0 once, and twice in a row
        let tx = vec![[0.5, 0.0], [-0.5, 2.0], [0.0, 2.1], [0.5, 2.0]];
        let st: Vec<[f64; 2]> = tx.iter().map(|p| [p[1] / 2.1, p[0]]).collect();
        let (s2, t2) = through_apex(&st, &tx, 1e-12);
        assert_eq!(t2, vec![[0.5, 0.0], [-0.5, 0.0], [-0.5, 2.0], [0.0, 2.1], [0.5, 2.0]]);
        assert_eq!(s2[0], [0.0, 0.5]);
        assert_eq!(s2[1], [0.0, -0.5]);
        let tx = vec![[0.5, 0.0], [0.1, 0.0], [-0.5, 2.0], [0.5, 2.0]];
        let st: Vec<[f64; 2]> = tx.iter().map(|p| [p[1] / 2.0, p[0]]).collect();
        let (_, t2) = through_apex(&st, &tx, 1e-12);
        assert_eq!(t2, vec![[0.5, 0.0], [-0.5, 0.0], [-0.5, 2.0], [0.5, 2.0]]);
        // a loop away from the apex is kept as it is
        let tx = vec![[0.0, 1.0], [1.0, 1.0], [1.0, 2.0]];
        let (_, t2) = through_apex(&tx, &tx, 1e-12);
        assert_eq!(t2, tx);
    }

    #[test]
    fn cone_samples_fit_within_tolerance_in_any_placement() {
        // a cone (apex at origin, axis x, half-angle 20°), rotated and moved
        let (rot, off) = ([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [5.0, -3.0, 12.0]);
        let place = |p: [f64; 3]| [0, 1, 2].map(|i| off[i] + (0..3).map(|j| rot[i][j] * p[j]).sum::<f64>());
        let (mut pts, mut nrm) = (Vec::new(), Vec::new());
        let th = 20f64.to_radians();
        for i in 0..=20 {
            for j in 0..=40 {
                let x = 40.0 + 60.0 * i as f64 / 20.0;
                let phi = 0.2 + 2.2 * j as f64 / 40.0;
                let r = x * th.tan();
                pts.push(place([x, r * phi.cos(), r * phi.sin()]));
                let n = [-th.sin(), th.cos() * phi.cos(), th.cos() * phi.sin()];
                nrm.push([0, 1, 2].map(|i| (0..3).map(|j| rot[i][j] * n[j]).sum::<f64>()));
            }
        }
        let boundary = vec![(0..=40).chain((1..=20).map(|i| i * 41 + 40)).collect::<Vec<usize>>()];
        let seg = fit_segment(&pts, &nrm, None, &boundary, &SegmentFitOptions { tolerance: 1e-4, ..Default::default() }).unwrap();
        assert!(seg.deviation().max <= 1e-4, "{:?}", seg.deviation());
        // the world patch passes through the samples
        for (p, _) in pts.iter().zip(&nrm).step_by(37) {
            let l = seg.frame.to_local(p);
            let (t, d) = foot_point(seg.surface(), &l, 0.0);
            assert!(d < 1e-4, "{t} {d}");
        }
        assert!(seg.trim_st[0].iter().all(|st| (0.0..=1.0).contains(&st[0])));
        // fitted on a subset, measured on all: the deviation counts every sample and
        // matches the samples' own foot points
        let sub = fit_segment(&pts, &nrm, None, &boundary, &SegmentFitOptions { tolerance: 1e-4, max_fit_samples: 200, ..Default::default() }).unwrap();
        assert_eq!(sub.deviation().count, pts.len());
        assert_eq!(sub.samples_st.len(), pts.len());
        assert!(sub.deviation().max <= 1e-4, "{:?}", sub.deviation());
        let worst = pts
            .iter()
            .zip(&sub.samples_st)
            .map(|(p, st)| {
                // distance to the ruling of the foot parameter (the line through the patch's ends)
                let (q0, q1) = (sub.patch_world.eval(0.0, st[1]), sub.patch_world.eval(1.0, st[1]));
                let r = crate::dual::sub3(q1, q0);
                norm3(cross3(crate::dual::sub3(p, q0), r)) / norm3(r)
            })
            .fold(0.0f64, f64::max);
        assert!((worst - sub.deviation().max).abs() <= 1e-9 * (1.0 + worst), "{worst} {:?}", sub.deviation());
        assert!((sub.deviation().max - seg.deviation().max).abs() <= 0.5 * seg.deviation().max.max(1e-9), "{:?} {:?}", sub.deviation(), seg.deviation());
    }

    /// Samples of the cylinder `z = a sin y` over `x ∈ [0, 10]`, `y ∈ [y0, y1]`, with
    /// exact normals, and the boundary loop of the grid.
    type Samples = (Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<Vec<usize>>);

    fn wave(y0: f64, y1: f64, a: f64) -> Samples {
        let (ni, nj) = (11, 41);
        let (mut pts, mut nrm) = (Vec::new(), Vec::new());
        for i in 0..ni {
            for j in 0..nj {
                let x = 10.0 * i as f64 / (ni - 1) as f64;
                let y = y0 + (y1 - y0) * j as f64 / (nj - 1) as f64;
                pts.push([x, y, a * y.sin()]);
                let n = [0.0, -a * y.cos(), 1.0];
                let l = norm3(n);
                nrm.push(n.map(|v| v / l));
            }
        }
        let mut lp: Vec<usize> = (0..nj).collect();
        lp.extend((1..ni).map(|i| i * nj + nj - 1));
        lp.extend((0..nj - 1).rev().map(|j| (ni - 1) * nj + j));
        lp.extend((1..ni - 1).rev().map(|i| i * nj));
        (pts, nrm, vec![lp])
    }

    #[test]
    fn a_plane_only_join_ends_on_the_plane_along_the_ruling_the_data_ask_for() {
        // z = 0.8 sin y on y ∈ [0.3, 1.4], ending tangent to its plane at y = 0.3; the
        // line handed in lies in that plane but 0.05 off the true ruling (a chain a row
        // of facets off), so the fit must find the ruling itself
        let (a, y0) = (0.8, 0.3);
        let (pts, nrm, bd) = wave(y0, 1.4, a);
        let n = [0.0, -a * y0.cos(), 1.0];
        let normal = n.map(|v| v / norm3(n));
        let along = {
            let d = [0.0, 1.0, a * y0.cos()];
            d.map(|v| 0.05 * v / norm3(d))
        };
        let on = |x: f64| [x + along[0], y0 + along[1], a * y0.sin() + along[2]];
        let on_chain: Vec<usize> = (0..pts.len()).filter(|&i| pts[i][1] == y0).collect();
        let tol = 1e-4;
        let join = RulingJoin { p: on(0.0), q: on(10.0), normal, samples: on_chain, plane_only: true };
        let opts = SegmentFitOptions { tolerance: tol, joins: vec![join.clone()], ..Default::default() };
        let f = fit_segment(&pts, &nrm, None, &bd, &opts).unwrap();
        assert_eq!(f.joins.applied, vec![0], "{:?}", f.joins);
        assert!(f.deviation().max <= tol, "{:?}", f.deviation());
        let (lp, lq) = f.joins.lines[0];
        let origin = [0.0, y0, a * y0.sin()];
        for e in [lp, lq] {
            // in the plane to rounding, on the true ruling to the fit's accuracy
            assert!(dot3(crate::dual::sub3(e, origin), normal).abs() < 1e-9, "{e:?} off the plane");
            assert!((e[1] - y0).abs() < 1e-3, "{e:?} not on the ruling y = {y0}");
        }
        assert!((lp[0] - 0.0).abs() < 1e-9 && (lq[0] - 10.0).abs() < 1e-9, "{lp:?} {lq:?}");
        // the trim runs along the fitted ruling, from one of its ends to the other
        let (t0, t1) = f.surface().space().domain();
        let (_, te) = join.end_condition(&f.frame, false).unwrap();
        let te = if (te - t0).abs() < (te - t1).abs() { t0 } else { t1 };
        let xs: Vec<f64> = f.trim_tx[0].iter().filter(|tx| tx[0] == te).map(|tx| tx[1]).collect();
        let want = [f.frame.to_local(lp)[0], f.frame.to_local(lq)[0]];
        assert_eq!(xs.len(), 2, "{:?}", f.trim_tx[0]);
        assert!(want.iter().all(|w| xs.iter().any(|x| (x - w).abs() < 1e-12)), "{xs:?} vs {want:?}");
    }

    #[test]
    fn halves_of_a_wave_joined_at_the_inflection_share_the_ruling_and_plane() {
        // z = 0.8 sin y: inflection generator on y = 0 (the slope 0.8 cos y is extreme there)
        let a = 0.8;
        let join = RulingJoin {
            p: [0.0, 0.0, 0.0],
            q: [10.0, 0.0, 0.0],
            normal: {
                let l = (1.0f64 + a * a).sqrt();
                [0.0, -a / l, 1.0 / l]
            },
            samples: Vec::new(),
            plane_only: false,
        };
        let tol = 1e-4;
        let mut fits = Vec::new();
        for (y0, y1) in [(-1.4, 0.0), (0.0, 1.4)] {
            let (pts, nrm, bd) = wave(y0, y1, a);
            // the shared chain: the grid's row at y = 0 (the first or last of each column)
            let on_chain: Vec<usize> = (0..pts.len()).filter(|&i| pts[i][1] == 0.0).collect();
            let opts = SegmentFitOptions { tolerance: tol, joins: vec![RulingJoin { samples: on_chain, ..join.clone() }], ..Default::default() };
            let f = fit_segment(&pts, &nrm, None, &bd, &opts).unwrap();
            assert_eq!(f.joins.applied, vec![0], "{:?}", f.joins);
            assert!(f.deviation().max <= tol, "{:?}", f.deviation());
            fits.push(f);
        }
        for f in &fits {
            // the surface's end ruling is the shared line: both of its ends lie on it to rounding
            let (t0, t1) = f.surface().space().domain();
            let (lp, lq) = (f.frame.to_local(join.p), f.frame.to_local(join.q));
            let (_, te) = join.end_condition(&f.frame, false).unwrap();
            assert!((te - t0).abs().min((te - t1).abs()) <= 1e-12 * (1.0 + te.abs()), "{te} not an end of [{t0}, {t1}]");
            for lpt in [lp, lq] {
                // distance from the ruling at t_e: the line through surface points at x = 0, 10
                let (s0, s1) = (f.surface().point(te, lp[0]), f.surface().point(te, lq[0]));
                let r = crate::dual::sub3(s1, s0);
                let d = norm3(cross3(crate::dual::sub3(lpt, s0), r)) / norm3(r);
                assert!(d < 1e-9, "end ruling is {d} from the shared line");
            }
            // the trim runs along the shared line from one of its ends to the other
            let on_line: Vec<&[f64; 2]> = f.trim_tx[0].iter().filter(|tx| tx[0] == te).collect();
            assert_eq!(on_line.len(), 2, "{:?}", f.trim_tx[0]);
            let xs: Vec<f64> = on_line.iter().map(|tx| tx[1]).collect();
            let (xp, xq) = (lp[0], lq[0]);
            assert!(xs.iter().any(|x| (x - xp).abs() < 1e-12) && xs.iter().any(|x| (x - xq).abs() < 1e-12), "{xs:?} vs {xp} {xq}");
            // the tangent plane along it is the shared plane
            let n = f.surface().normal(te);
            let nw = [0, 1, 2].map(|k| f.frame.axes[0][k] * n[0] + f.frame.axes[1][k] * n[1] + f.frame.axes[2][k] * n[2]);
            let c = dot3(nw, join.normal).abs() / norm3(nw);
            assert!((1.0 - c).abs() < 1e-12, "normals differ: cos = {c}");
        }
        // a join whose plane is not at an end of the slopes is skipped, with the reason
        let (pts, nrm, bd) = wave(0.0, 1.4, a);
        let mid = RulingJoin {
            p: [0.0, 0.7, a * 0.7f64.sin()],
            q: [10.0, 0.7, a * 0.7f64.sin()],
            normal: {
                let n = [0.0, -a * 0.7f64.cos(), 1.0];
                n.map(|v| v / norm3(n))
            },
            samples: Vec::new(),
            plane_only: false,
        };
        let f = fit_segment(&pts, &nrm, None, &bd, &SegmentFitOptions { tolerance: tol, joins: vec![mid], ..Default::default() }).unwrap();
        assert!(f.joins.applied.is_empty() && f.joins.skipped.len() == 1, "{:?}", f.joins);
    }
}
