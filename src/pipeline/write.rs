//! The outputs of a fit: the development of the pieces joined along their shared
//! rulings, surface.step, the tessellations, the DXF/SVG and the HTML report.
use super::import::Input;
use super::planar::densify_smooth_runs;
use super::report::{write_json, FitRunReport, StageTime, Stopwatch};
use super::run::{Outputs, SegmentResult};
use super::samples::{SegmentSamples, SharedChain};
use crate::dual::dot3;
use crate::error::Result;
use crate::io::step_out::StepFace;
use crate::mesh::Mesh;
use std::path::Path;

/// Largest angle (radians) between the two pieces' normals at the middle of a join
/// for the pieces to meet tangentially (a seam on layer `SEAM`, or the edge of a
/// bend zone on `BEND_ZONE`) rather than at a fold (a bend line on `BEND`).
pub const SEAM_MAX_ANGLE: f64 = 2.0 * std::f64::consts::PI / 180.0;

/// The steps between consecutive samples of the CAD model's curved edges (circles,
/// B-splines that are not straight), both ways, as [`step_key`]s.
fn curved_edge_steps(cad: &crate::cad::CadModel) -> std::collections::HashSet<[u64; 6]> {
    let mut steps = std::collections::HashSet::new();
    for e in &cad.edges {
        let straight = match &e.curve {
            crate::cad::CadCurve::Circle { .. } => false,
            crate::cad::CadCurve::BSpline { poles, .. } => {
                poles.len() < 2
                    || poles.iter().all(|p| {
                        crate::geom::dist_to_segment(p, poles[0], poles[poles.len() - 1]) <= 1e-12 * crate::geom::dist(poles[0], poles[poles.len() - 1])
                    })
            }
        };
        if !straight {
            for w in e.points.windows(2) {
                steps.insert(step_key(w[0], w[1]));
                steps.insert(step_key(w[1], w[0]));
            }
        }
    }
    steps
}

/// A step from `p` to `q`, bit for bit (a shared edge's samples are the same points
/// in both faces and in the model's edges).
fn step_key(p: [f64; 3], q: [f64; 3]) -> [u64; 6] {
    [p[0].to_bits(), p[1].to_bits(), p[2].to_bits(), q[0].to_bits(), q[1].to_bits(), q[2].to_bits()]
}

/// The flat development of all segments: one piece per segment, laid out by
/// [`crate::develop::connect`].
pub(crate) fn develop_segments(
    input: &Input,
    segments: &[SegmentSamples],
    chains: &[SharedChain],
    exact_lines: &[Option<([f64; 3], [f64; 3])>],
    results: &[SegmentResult],
    match_tol: f64,
    notes: &mut Vec<String>,
) -> Result<crate::develop::ConnectedPattern> {
    use crate::develop::{connect, ConnectOptions, DevelopOptions, Development, InFrame, PieceDevelopment, PlanarDevelopment, Region};
    let mut pieces: Vec<PieceDevelopment> = Vec::new();
    for (i, (seg, r)) in segments.iter().zip(results).enumerate() {
        let label = format!("segment {i}");
        match r {
            SegmentResult::Planar { outline, holes, origin, normal, .. } => {
                // a CAD face's smooth curved edges (not lines, not circles) as the STEP
                // writer's cubics through their samples, to the area
                let (outline, holes) = if input.cad.is_some() {
                    (densify_smooth_runs(outline, *origin, *normal), holes.iter().map(|h| densify_smooth_runs(h, *origin, *normal)).collect())
                } else {
                    (outline.clone(), holes.clone())
                };
                pieces.push(PlanarDevelopment::new(outline, holes, 1e-6)?.with_label(&label).with_exact_arcs(input.cad.is_some()).into());
            }
            SegmentResult::Curved(f) => {
                let surf = InFrame::new(f.surface().clone(), f.frame.rotation_to_world(), f.frame.origin)?;
                let (t0, t1) = f.surface().space().domain();
                let region = match f.trim_tx.split_first() {
                    Some((outer, holes)) => Region::polygon(outer.clone(), holes.to_vec()),
                    None => Region::slab(t0, t1, f.slab.0, f.slab.1),
                };
                let region = match region {
                    Ok(r) => r,
                    Err(e) => {
                        notes.push(format!("{}: trim outline not usable ({e}); developing the whole slab", seg.name));
                        Region::slab(t0, t1, f.slab.0, f.slab.1)?
                    }
                };
                let opts = DevelopOptions { label: label.clone(), ..DevelopOptions::default() };
                pieces.push(Development::new(surf, region, opts)?.into());
            }
            SegmentResult::Circular(c) => {
                pieces.push(crate::develop::CircularDevelopment::new(c.face.clone()).with_label(&label).into());
            }
            SegmentResult::RuledCad(c) => {
                // the face's own development (integrated once, when the face was taken)
                pieces.push(c.face.development.clone().with_label(&label).into());
            }
        }
    }
    // straight shared chains (rulings, polygon edges) join pieces into one pattern
    // (a ruling both fits end on is joined along that line itself)
    let on_curved_edge = input.cad.as_ref().map(curved_edge_steps);
    let joins: Vec<crate::develop::Join> = chains
        .iter()
        .enumerate()
        .filter_map(|(ci, c)| {
            if let Some(Some((p, q))) = exact_lines.get(ci) {
                return Some(crate::develop::Join { a: c.a, b: c.b, p: *p, q: *q, marking: None });
            }
            let (p, q) = (*c.points.first()?, *c.points.last()?);
            // on a CAD cylinder, cone or ruled face a straight chain must be one of its
            // rulings: two samples of a rim that a cap shares (a chord of the circle)
            // are a straight chain too, but a line neither piece has
            let m = [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1]), 0.5 * (p[2] + q[2])];
            let near = 1e-6 * crate::geom::dist(p, q);
            let on_face = |k: usize| match results.get(k) {
                Some(SegmentResult::Circular(r)) => r.face.surface.distance(&m).abs() <= near,
                Some(SegmentResult::RuledCad(r)) => r.face.distance(&m) <= near,
                _ => true,
            };
            // nor is a run of a CAD face's curved edge (a circle's or a spline's
            // samples): its chord is on neither piece
            let curved = on_curved_edge.as_ref().is_some_and(|steps| c.points.windows(2).any(|w| steps.contains(&step_key(w[0], w[1]))));
            (c.is_straight(1e-6) && !curved && on_face(c.a) && on_face(c.b)).then_some(crate::develop::Join { a: c.a, b: c.b, p, q, marking: None })
        })
        .map(|mut j| {
            // a crease is a fold line (BEND); where the pieces meet tangentially, a
            // flat beside a curved piece is where a bend zone starts (BEND_ZONE), and
            // two curved or two flat pieces are one smooth surface cut apart (SEAM)
            let m = [0.5 * (j.p[0] + j.q[0]), 0.5 * (j.p[1] + j.q[1]), 0.5 * (j.p[2] + j.q[2])];
            if let (Some(da), Some(db)) = (pieces.get(j.a), pieces.get(j.b)) {
                if let (Some(na), Some(nb)) = (da.normal_at(&m), db.normal_at(&m)) {
                    if (na[0] * nb[0] + na[1] * nb[1] + na[2] * nb[2]).abs() >= SEAM_MAX_ANGLE.cos() {
                        let flat = |d: &PieceDevelopment| matches!(d, PieceDevelopment::Planar(_));
                        j.marking = Some(if flat(da) != flat(db) { crate::pattern::MarkingKind::BendZone } else { crate::pattern::MarkingKind::Seam });
                    }
                }
            }
            j
        })
        .collect();
    // separately fitted neighbours meet within the fit tolerance, not to rounding
    let copts = ConnectOptions { unit: input.unit, match_tol, ..ConnectOptions::default() };
    // a join that cannot be made is dropped on its own; the others stand
    let connected = connect(pieces, &joins, &copts)?;
    // (one note a pair of pieces and reason: two pieces may meet along many chains)
    let mut said = std::collections::HashSet::new();
    for (k, why) in &connected.dropped_joins {
        if let Some(j) = joins.get(*k) {
            let note = format!("the join of segments {} and {} was not made ({why}); the other joins stand", j.a, j.b);
            if said.insert(note.clone()) {
                notes.push(note);
            }
        }
    }
    Ok(connected)
}

/// The solid occurrence each segment of a CAD model belongs to (that of the face its
/// first sample comes from; a segment never spans two faces of different solids,
/// which share no mesh vertex).
pub(crate) fn solids_of(mesh: &Mesh, cad: &crate::io::step_in::CadModel, segments: &[SegmentSamples]) -> Vec<usize> {
    let mut part = vec![u32::MAX; mesh.positions.len()];
    for (t, &p) in mesh.triangles.iter().zip(&mesh.part_of_triangle) {
        for &v in t {
            part[v as usize] = p;
        }
    }
    segments
        .iter()
        .map(|s| s.source_vertex.first().and_then(|&v| part.get(v as usize)).and_then(|&p| cad.faces.get(p as usize)).map_or(0, |f| f.solid))
        .collect()
}

/// The input's edges with those that strips of a twisted face run along
/// ([`super::strips::twisted_face_strips`]) cut where two strips meet on them, so that each strip's
/// run along the edge is a whole edge of its own, shared with the neighbour face
/// beyond (which the writer cuts at the same points).
pub(crate) fn edges_cut_at_strips(edges: &[crate::io::step_in::CadEdge], results: &[SegmentResult]) -> Vec<crate::io::step_in::CadEdge> {
    use std::collections::{HashMap, HashSet};
    // each outline point of a strip, with how many strips have it
    let mut count: HashMap<[u64; 3], usize> = HashMap::new();
    for r in results {
        if let SegmentResult::Planar { lifted: Some((outline, holes, _)), .. } = r {
            let mut own: HashSet<[u64; 3]> = HashSet::new();
            for p in outline.iter().chain(holes.iter().flatten()) {
                own.insert(p.map(f64::to_bits));
            }
            for k in own {
                *count.entry(k).or_default() += 1;
            }
        }
    }
    let shared: HashSet<[u64; 3]> = count.into_iter().filter(|&(_, n)| n >= 2).map(|(k, _)| k).collect();
    if shared.is_empty() {
        return edges.to_vec();
    }
    edges.iter().flat_map(|e| e.split_at(&shared)).collect()
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn write_outputs(
    input: &Input,
    outdir: &Path,
    segments: &[SegmentSamples],
    chains: &[SharedChain],
    exact_lines: &[Option<([f64; 3], [f64; 3])>],
    results: &[SegmentResult],
    report: &mut FitRunReport,
    sw: &mut Stopwatch,
    outputs: Outputs,
    sheet: Option<[f64; 2]>,
) -> Result<()> {
    let mut notes = Vec::new();
    // the STEP faces need only the fits: written while the development is made
    let mut faces = Vec::new();
    for (i, (seg, r)) in segments.iter().zip(results).enumerate() {
        let name = format!("segment {i}: {}", seg.name);
        match r {
            SegmentResult::Planar { lifted: Some((outline, holes, offset)), origin, normal, .. } => {
                faces.push(StepFace::TolerantPlanar {
                    origin: *origin,
                    normal: *normal,
                    outline: outline.clone(),
                    holes: holes.clone(),
                    max_offset: *offset,
                    name,
                });
            }
            SegmentResult::Planar { outline, holes, .. } => {
                faces.push(StepFace::Planar { outline: outline.clone(), holes: holes.clone(), arcs: input.cad.is_some(), name });
            }
            SegmentResult::Curved(f) => {
                // the trim as the development has it; where it is not a simple
                // polygon or turns straight back on itself, without its repeated points
                // and spikes (an apex on the boundary; points clamped onto the domain's
                // end ruling that turn back along it), which enclose nothing
                let raw = f.trim_st.first().cloned().unwrap_or_default();
                let n = raw.len();
                let turns_back = (0..n).any(|i| {
                    let (a, b, c) = (raw[(i + n - 1) % n], raw[i], raw[(i + 1) % n]);
                    let (u, w) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
                    a == b || (u[0] * w[1] - u[1] * w[0] == 0.0 && u[0] * w[0] + u[1] * w[1] < 0.0)
                });
                let boundary = if !turns_back && crate::develop::self_intersections(&raw, 1e-12).is_empty() {
                    raw
                } else {
                    crate::io::step_out::clean_trim(&f.patch_world, &raw)
                };
                let simple = crate::develop::self_intersections(&boundary, 1e-12).is_empty();
                if boundary.len() >= 3 && !simple {
                    notes.push(format!("{name}: the input's outline folds on the fitted surface; the face is written untrimmed"));
                }
                if boundary.len() >= 3 && simple {
                    // a CAD face's fit faces the way the input face does (its samples'
                    // normals): the patch is written with its sides swapped where
                    // S_s × S_t points the other way, so that the shell closes
                    // consistently oriented
                    let mean_t = boundary.iter().map(|p| p[1]).sum::<f64>() / boundary.len() as f64;
                    let m = seg.normals.iter().fold([0.0; 3], |a, n| [a[0] + n[0], a[1] + n[1], a[2] + n[2]]);
                    let facing =
                        crate::ruled_face::RuledPatchSurface::new(f.patch_world.clone(), false).ok().and_then(|sf| sf.normal(mean_t)).map(|n| dot3(n, m));
                    if input.cad.is_some() && facing.is_some_and(|d| d < 0.0) {
                        let mut patch = f.patch_world.clone();
                        std::mem::swap(&mut patch.poles_a, &mut patch.poles_b);
                        let boundary_st = boundary.iter().map(|p| [1.0 - p[0], p[1]]).collect();
                        faces.push(StepFace::RuledTrimmed { patch, boundary_st, name });
                    } else {
                        faces.push(StepFace::RuledTrimmed { patch: f.patch_world.clone(), boundary_st: boundary, name });
                    }
                } else {
                    faces.push(StepFace::Ruled { patch: f.patch_world.clone(), name });
                }
            }
            SegmentResult::Circular(c) => {
                let f = &c.face;
                faces.push(StepFace::Circular { surface: f.surface, same_sense: f.same_sense, loops: f.loops.clone(), loops_uv: f.loops_uv.clone(), name });
            }
            SegmentResult::RuledCad(c) => {
                faces.push(StepFace::RuledTrimmed { patch: c.face.patch().clone(), boundary_st: c.face.outer_trim(), name });
            }
        }
    }
    let timed = |f: &dyn Fn() -> Result<()>| -> (Result<()>, f64) {
        let t0 = std::time::Instant::now();
        let r = f();
        (r, t0.elapsed().as_secs_f64())
    };
    let step = outdir.join("surface.step");
    let unit = input.unit;
    let match_tol = (4.0 * report.tolerance / report.bbox_diagonal).max(1e-7);
    type Developed = (crate::develop::ConnectedPattern, Vec<String>, f64);
    let (developed, r_step) = rayon::join(
        || -> Result<Developed> {
            let mut dnotes = Vec::new();
            let t0 = std::time::Instant::now();
            let connected = develop_segments(input, segments, chains, exact_lines, results, match_tol, &mut dnotes)?;
            Ok((connected, dnotes, t0.elapsed().as_secs_f64()))
        },
        || {
            // a CAD model's B-spline and ellipse edges go back as they were read, cut
            // where the strips of a twisted face meet them
            let edges = input.cad.as_ref().map_or(Vec::new(), |c| edges_cut_at_strips(&c.edges, results));
            let solids = input.cad.as_ref().map_or(Vec::new(), |c| solids_of(&input.mesh, c, segments));
            if outputs.step {
                timed(&|| crate::io::step_out::write_step_with_edges(&step, &faces, &edges, &solids, unit))
            } else {
                (Ok(()), 0.0)
            }
        },
    );
    // no surface file without its development
    let (connected, dnotes, t_develop) = match developed {
        Ok(d) => d,
        Err(e) => {
            let _ = std::fs::remove_file(&step);
            return Err(e);
        }
    };
    let (step_written, t_step) = r_step;
    step_written?;
    notes.extend(dnotes);
    // `develop` is its own time (the STEP file overlapped it)
    sw.restart();
    sw.laps.push(StageTime { stage: "develop".into(), seconds: t_develop });
    // the tessellation: each fitted face triangulated to a quarter of the fit
    // tolerance (rulings are straight, so a ruled face needs few triangles), its
    // vertices on the fitted surface with its normals and the development as texture
    // coordinates, the faces made on all threads (crate::tessellate)
    // (no tessellation when neither surface.glb nor surface.obj is asked for)
    let tess = if outputs.glb || outputs.obj {
        super::tessellation::fitted_faces(segments, results, &connected.pieces, report.tolerance / 4.0)
    } else {
        Mesh::default()
    };
    sw.lap("tessellate");
    let glb = outdir.join("surface.glb");
    let obj = outdir.join("surface.obj");
    let dxf = outdir.join("development.dxf");
    let svg = outdir.join("development.svg");
    let html = outdir.join("report.html");
    report.files = [(outputs.step, &step), (outputs.glb, &glb), (outputs.obj, &obj), (outputs.dxf, &dxf), (outputs.svg, &svg), (outputs.html, &html)]
        .into_iter()
        .filter(|(w, _)| *w)
        .map(|(_, p)| p.clone())
        .collect();
    let skip = || (Ok(()), 0.0);
    // the files are independent: written side by side (the tessellations' formatting
    // and every file's fsync overlap), each timed on its own; `write` is their wall
    // time. The surfaces need only the tessellation, so the development's isometry
    // check (`develop_check`, its own time) and the report it completes are made
    // beside them, while the disk takes the large files
    let pattern = &connected.pattern;
    // the pieces laid out for cutting (the DXF and SVG); the HTML report keeps the development's own
    let nested = crate::nest::nest(pattern, &crate::nest::NestOptions { sheet, gap: None })?;
    report.layout = Some(nested.report());
    let ((t_check, r_dxf, r_svg, r_html), (r_glb, r_obj)) = rayon::join(
        || {
            let t0 = std::time::Instant::now();
            let piece_reports = connected.piece_reports();
            let t_check = t0.elapsed().as_secs_f64();
            let dev_report = connected.report_from(&piece_reports);
            // the areas of the faces as written: each piece's quadrature over its trimmed
            // region (what OpenCASCADE measures of surface.step), pieces in segment order
            for (sr, pr) in report.segments.iter_mut().filter(|s| s.refusal.is_none()).zip(&piece_reports) {
                sr.area_3d = pr.area_3d;
            }
            report.area_3d = report.segments.iter().map(|s| s.area_3d).sum();
            if dev_report.folds || dev_report.area_error_rel > 1e-6 {
                notes.push(format!(
                    "the development is not isometric (length error {:.3e}, area error {:.3e} relative{}): the fitted surface {}; a smaller tolerance or a finer mesh avoids it",
                    dev_report.max_length_error_rel,
                    dev_report.area_error_rel,
                    if dev_report.folds { ", folds" } else { "" },
                    if dev_report.folds { "folds over the part (its curve of regression crosses it)" } else { "could not be integrated to rounding" }
                ));
            }
            report.area_flat = connected.pattern.pieces.iter().map(|p| p.area()).sum();
            report.development = Some(dev_report);
            report.notes.extend(std::mem::take(&mut notes));
            let report_ref: &FitRunReport = report;
            let r_dxf = if outputs.dxf {
                timed(&|| crate::io::dxf::write_dxf_annotated(&dxf, &nested.pattern, &nested.annotations, &crate::io::dxf::DxfOptions::default()))
            } else {
                skip()
            };
            let r_svg = if outputs.svg {
                timed(&|| crate::io::svg::write_svg_annotated(&svg, &nested.pattern, &nested.annotations, &crate::io::svg::SvgOptions::default()))
            } else {
                skip()
            };
            let r_html = if outputs.html {
                timed(&|| {
                    let view = super::report_view::report_input(report_ref, segments, results, &[], Some(pattern));
                    crate::report_html::write_report_html(&html, &view)
                })
            } else {
                skip()
            };
            (t_check, r_dxf, r_svg, r_html)
        },
        || {
            rayon::join(
                || if outputs.glb { timed(&|| crate::io::mesh_out::write_glb(&glb, &tess, unit.short_name())) } else { skip() },
                || if outputs.obj { timed(&|| crate::io::mesh_out::write_obj(&obj, &tess)) } else { skip() },
            )
        },
    );
    sw.lap("write");
    sw.laps.push(StageTime { stage: "develop_check".into(), seconds: t_check });
    for (stage, (r, secs)) in
        [("write_step", (Ok(()), t_step)), ("write_glb", r_glb), ("write_obj", r_obj), ("write_dxf", r_dxf), ("write_svg", r_svg), ("write_html", r_html)]
    {
        r?;
        sw.laps.push(StageTime { stage: stage.into(), seconds: secs });
    }
    report.validation = super::validation::checks(input, segments, &report.segments);
    let rp = outdir.join("report.json");
    report.files.push(rp.clone());
    // the report's own writing is the last stage; its time cannot be inside it
    report.timings = sw.laps.clone();
    write_json(&rp, report)
}
