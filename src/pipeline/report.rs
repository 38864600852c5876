//! What `torse fit` reports: the data of report.json (per segment, per ruling join,
//! per stage), how it is built from the fits, and the refusal of a whole run.
use super::import::Input;
use super::planar::exact_face_report;
use super::run::SegmentResult;
use super::samples::SegmentSamples;
use crate::dual::{cross3, norm3, sub3};
use crate::error::{Error, Result};
pub use crate::report::{write_json, FitRunReport, RulingJoinReport, SegmentReport, SheetMetalHint, StageTime, ToleranceSource};
use std::path::Path;

/// Lengths to 4 significant digits, each distinct figure once (three solids of one
/// thickness: "0.002286").
pub fn distinct_figures(values: &[f64]) -> String {
    let mut out: Vec<String> = Vec::new();
    for v in values {
        let s = crate::figures::figure(*v);
        if !out.contains(&s) {
            out.push(s);
        }
    }
    out.join(", ")
}

/// Whether every solid of a CAD model is a sheet-metal part with at least one bend
/// ([`crate::sheet::analyse_solid`]).
pub(crate) fn sheet_metal_hint(input: &Input) -> Option<SheetMetalHint> {
    let cad = input.cad.as_ref()?;
    let opts = crate::sheet::SheetOptions::default();
    let mut hint = SheetMetalHint { thickness: Vec::new(), bends: 0 };
    for s in crate::sheet::solids(cad) {
        let sh = crate::sheet::analyse_solid(cad, s, &opts).ok()?;
        hint.thickness.push(sh.thickness);
        hint.bends += sh.bends.len();
    }
    (hint.bends > 0).then_some(hint)
}

/// Collects [`StageTime`]s: each `lap` closes the stage begun at the previous one.
#[derive(Debug)]
pub(crate) struct Stopwatch {
    pub(crate) last: std::time::Instant,
    pub(crate) laps: Vec<StageTime>,
    /// the spinner on a terminal, told each next stage
    pub(crate) progress: crate::progress::Progress,
}

/// What a run does after each timed stage, for the progress line.
pub(crate) fn next_activity(done: &str) -> &'static str {
    match done {
        "read" => "welding and estimating tangent planes and rulings",
        "weld" => "estimating tangent planes and rulings",
        "estimate" => "segmenting at creases and inflection generators",
        "segment" => "collecting the segments' samples",
        "samples" => "fitting developable surfaces",
        "fit" => "writing the report",
        "report" => "developing and writing surface.step",
        "develop" | "tessellate" => "writing the files",
        _ => "working",
    }
}

impl Stopwatch {
    pub(crate) fn new() -> Self {
        Self { last: std::time::Instant::now(), laps: Vec::new(), progress: crate::progress::Progress::hidden() }
    }
    /// A stopwatch that shows each stage on a terminal (see [`crate::progress`]).
    pub(crate) fn with_progress(enabled: bool, what: &str) -> Self {
        let progress = crate::progress::Progress::new(enabled, what);
        progress.stage("reading the input");
        Self { last: std::time::Instant::now(), laps: Vec::new(), progress }
    }
    /// Starts the next stage now (after stages timed on their own).
    pub(crate) fn restart(&mut self) {
        self.last = std::time::Instant::now();
    }
    pub(crate) fn lap(&mut self, stage: &str) {
        let now = std::time::Instant::now();
        self.laps.push(StageTime { stage: stage.into(), seconds: (now - self.last).as_secs_f64() });
        self.last = now;
        self.progress.stage(next_activity(stage));
    }
}

/// Writes the refusal of a whole run (a stage failed on the geometry):
/// `report.json` and `report.html` with status "refused" and the reason first in
/// the notes; returns the error to report, naming the reason.
#[allow(clippy::too_many_arguments)]
pub(crate) fn refuse_whole(
    input: &Input,
    outdir: &Path,
    diag: f64,
    tol: f64,
    mut notes: Vec<String>,
    segments: &[SegmentSamples],
    results: &[SegmentResult],
    mut sw: Stopwatch,
    e: Error,
) -> Result<FitRunReport> {
    let why = match e {
        Error::Geometry(m) => m,
        other => other.to_string(),
    };
    notes.insert(0, format!("refused: {why}"));
    std::fs::create_dir_all(outdir).map_err(|err| Error::Output { path: outdir.to_path_buf(), reason: err.to_string() })?;
    let mut report = build_report(input, diag, tol, segments, results, &[], notes, false);
    report.status = "refused".into();
    report.area_3d = f64::NAN;
    // no output surface: the file's figures without torse's
    report.validation = super::validation::checks(input, segments, &report.segments);
    for v in &mut report.validation {
        v.torse_value = None;
        v.relative_difference = None;
    }
    sw.lap("report");
    report.timings = sw.laps;
    let html = super::report_view::report_input(&report, segments, results, &[], None);
    crate::report_html::write_report_html(&outdir.join("report.html"), &html)?;
    write_json(&outdir.join("report.json"), &report)?;
    Err(Error::Geometry(format!("{why} (the input was refused; report.json and report.html say why)")))
}

/// The report of a run. `results` holds the fitted segments in order, skipping the
/// `refused` ones (index, best deviation reached, reason): those are reported with
/// their deviation (`null` where no fit could be made at all), and count in the
/// overall maximum, so a refusal never reports a smaller deviation than it met.
#[allow(clippy::too_many_arguments)]
pub(crate) fn build_report(
    input: &Input,
    diag: f64,
    tol: f64,
    segments: &[SegmentSamples],
    results: &[SegmentResult],
    refused: &[(usize, f64, String)],
    notes: Vec<String>,
    triangle_areas: bool,
) -> FitRunReport {
    let mut segs = Vec::new();
    let (mut maxd, mut ss, mut cnt, mut area) = (0.0f64, 0.0, 0usize, 0.0);
    let mut fitted = results.iter();
    for (i, seg) in segments.iter().enumerate() {
        if let Some((_, dev, why)) = refused.iter().find(|r| r.0 == i) {
            maxd = maxd.max(*dev);
            segs.push(SegmentReport {
                index: i,
                name: seg.name.clone(),
                kind: "refused".into(),
                degree: 0,
                control_planes: 0,
                t_range: (0.0, 0.0),
                max_deviation: *dev,
                rms_deviation: f64::NAN,
                samples: seg.points.len(),
                area_3d: 0.0,
                frame: None,
                regression: None,
                cuspidal_edge_in_part: false,
                refusal: Some(why.clone()),
            });
            continue;
        }
        let Some(r) = fitted.next() else { break };
        let sr = match r {
            SegmentResult::Planar { deviation, area: a, .. } => SegmentReport {
                index: i,
                name: seg.name.clone(),
                kind: "planar".into(),
                degree: 0,
                control_planes: 0,
                t_range: (0.0, 0.0),
                max_deviation: deviation.0,
                rms_deviation: deviation.1,
                samples: seg.points.len(),
                area_3d: *a,
                frame: None,
                regression: None,
                cuspidal_edge_in_part: false,
                refusal: None,
            },
            SegmentResult::Curved(f) => SegmentReport {
                index: i,
                name: seg.name.clone(),
                kind: "developable".into(),
                degree: f.surface().space().degree(),
                control_planes: f.surface().space().dim(),
                t_range: f.surface().space().domain(),
                max_deviation: f.deviation().max,
                rms_deviation: f.deviation().rms,
                samples: f.deviation().count,
                // with outputs, replaced by the trimmed face's area (`write_outputs`);
                // without (a refusal), the fitted surface over the input's triangles
                area_3d: if triangle_areas { area_over_triangles(&f.patch_world, &f.samples_st, &seg.triangles) } else { 0.0 },
                frame: Some(f.frame),
                cuspidal_edge_in_part: f.regression.as_ref().is_some_and(|r| r.meets_region && !r.constrained),
                regression: f.regression.clone(),
                refusal: None,
            },
            SegmentResult::Circular(c) => {
                let kind = if c.face.surface.is_cone() { "cone" } else { "cylinder" };
                exact_face_report(i, seg, kind, 0, (0.0, 0.0), &c.deviation, c.face.area())
            }
            SegmentResult::RuledCad(c) => {
                let t_range = crate::develop::Ruled::t_domain(&c.face.surface);
                exact_face_report(i, seg, "ruled", c.face.patch().degree, t_range, &c.deviation, c.face.area())
            }
        };
        maxd = maxd.max(sr.max_deviation);
        ss += sr.rms_deviation.powi(2) * sr.samples as f64;
        cnt += sr.samples;
        area += sr.area_3d;
        segs.push(sr);
    }
    FitRunReport {
        status: "ok".into(),
        input: input.path.clone(),
        units: input.unit.short_name().into(),
        bbox_diagonal: diag,
        tolerance: tol,
        tolerance_source: ToleranceSource::Diagonal,
        noise_estimate: 0.0,
        sheet_metal: None,
        max_deviation: maxd,
        rms_deviation: if cnt > 0 { (ss / cnt as f64).sqrt() } else { 0.0 },
        area_3d: area,
        area_flat: 0.0,
        development: None,
        segments: segs,
        ruling_joins: Vec::new(),
        files: vec![],
        notes,
        validation: Vec::new(),
        timings: Vec::new(),
        layout: None,
    }
}

/// The area of `patch` over triangles in its `(s, t)` parameters: the rule of
/// [`crate::patch::RuledPatch::area_over_triangles`] (Dunavant, degree 5), with the
/// spline space built once and the triangles summed on all cores in fixed chunks
/// (so the sum does not depend on the number of threads).
pub(crate) fn area_over_triangles(patch: &crate::patch::RuledPatch, st: &[[f64; 2]], triangles: &[[u32; 3]]) -> f64 {
    use rayon::prelude::*;
    let Ok(space) = crate::bspline::SplineSpace::try_new(patch.degree, patch.knots.clone()) else {
        return patch.area_over_triangles(st, triangles);
    };
    if patch.degree > crate::bspline::MAX_FAST_DEGREE || patch.poles_a.len() != space.dim() || patch.poles_b.len() != space.dim() {
        return patch.area_over_triangles(st, triangles);
    }
    const RULE: [([f64; 3], f64); 7] = crate::patch::DUNAVANT_7;
    let k = patch.degree;
    // |S_s × S_t| with S_s = C_b − C_a and S_t = (1 − s) C_a' + s C_b'
    let element = |s: f64, t: f64, hint: &mut usize| -> f64 {
        let span = space.span_near(t, *hint);
        *hint = span;
        let mut b: crate::bspline::Basis2 = [[0.0; crate::bspline::FAST_LEN]; 3];
        let first = space.basis_ders2_at(t, span, 1, &mut b);
        let (mut ca, mut cb, mut da, mut db) = ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
        for j in 0..=k {
            let (pa, pb) = (patch.poles_a[first + j], patch.poles_b[first + j]);
            for c in 0..3 {
                ca[c] += b[0][j] * pa[c];
                cb[c] += b[0][j] * pb[c];
                da[c] += b[1][j] * pa[c];
                db[c] += b[1][j] * pb[c];
            }
        }
        let ss = sub3(cb, ca);
        let stv = [0, 1, 2].map(|c| (1.0 - s) * da[c] + s * db[c]);
        norm3(cross3(ss, stv))
    };
    let chunk_area = |tris: &[[u32; 3]]| -> f64 {
        let mut total = 0.0;
        // neighbouring triangles lie on the same span: start each search there
        let mut hint = k;
        for tri in tris {
            let (Some(p0), Some(p1), Some(p2)) = (st.get(tri[0] as usize), st.get(tri[1] as usize), st.get(tri[2] as usize)) else { continue };
            let jac = ((p1[0] - p0[0]) * (p2[1] - p0[1]) - (p2[0] - p0[0]) * (p1[1] - p0[1])).abs() * 0.5;
            if jac == 0.0 {
                continue;
            }
            for (bc, w) in &RULE {
                let s = bc[0] * p0[0] + bc[1] * p1[0] + bc[2] * p2[0];
                let t = bc[0] * p0[1] + bc[1] * p1[1] + bc[2] * p2[1];
                total += w * jac * element(s, t, &mut hint);
            }
        }
        total
    };
    let parts: Vec<f64> = triangles.par_chunks(4096).map(chunk_area).collect();
    parts.iter().sum()
}
