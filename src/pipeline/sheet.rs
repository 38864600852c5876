//! `torse fit --sheet-metal`: a STEP solid of constant thickness to its neutral
//! surface (K-factor), the surface's exact development and a report.
use crate::error::{Error, Result};
use crate::io::step_in::{read_step, CadModel, StepReadOptions};
use crate::io::step_out::StepFace;
use crate::sheet::{analyse_solid, solids, NeutralPiece, NeutralSurface, SheetDevelopment, SheetOptions, SheetSolid};
use std::path::{Path, PathBuf};

/// Options of [`run_sheet_metal`].
#[derive(Clone, Debug, Default)]
pub struct SheetRunOptions {
    /// K-factor and thickness tolerance
    pub sheet: SheetOptions,
    /// STEP reader options (with `unit`, the results' length unit: `--output-units`)
    pub step: StepReadOptions,
    /// the length unit of a STEP file that declares none (`--units`)
    pub units: Option<crate::mesh::LengthUnit>,
    /// stock sheet `[W, H]` (model units) to nest the pieces on (`--sheet WxH`);
    /// `None`: one roughly square layout ([`crate::nest`])
    pub sheet_size: Option<[f64; 2]>,
    /// which files to write besides report.json (`--outputs`; glb and obj are not
    /// made for sheet metal)
    pub outputs: super::run::Outputs,
    /// show the stage at work on a terminal (stderr; nothing when it is not one)
    pub progress: bool,
}

/// The rational quadratic arc of radius `r` about `c` in the plane `(u, v)` from
/// angle `t0` to `t1`, in `n` segments of at most 90°: (knots, weights, poles).
fn arc_nurbs(c: [f64; 3], u: [f64; 3], v: [f64; 3], r: f64, t0: f64, t1: f64) -> (Vec<f64>, Vec<f64>, Vec<[f64; 3]>) {
    let n = ((t1 - t0) / std::f64::consts::FRAC_PI_2).ceil().max(1.0) as usize;
    let d = (t1 - t0) / n as f64;
    let at = |t: f64, s: f64| {
        let (sn, cs) = t.sin_cos();
        [0, 1, 2].map(|k| c[k] + s * r * (cs * u[k] + sn * v[k]))
    };
    let mut knots = vec![t0; 3];
    let mut weights = vec![1.0];
    let mut poles = vec![at(t0, 1.0)];
    for i in 0..n {
        let a = t0 + d * i as f64;
        let w = (0.5 * d).cos();
        poles.push(at(a + 0.5 * d, 1.0 / w));
        weights.push(w);
        poles.push(at(a + d, 1.0));
        weights.push(1.0);
        if i + 1 < n {
            knots.extend([a + d, a + d]);
        }
    }
    knots.extend([t1; 3]);
    (knots, weights, poles)
}

/// The neutral faces as STEP faces (flats with their outline and holes; bends as exact
/// rational ruled patches over their angle and axial extent, holes in bends not
/// trimmed).
fn step_faces(model: &CadModel, sheet: &SheetSolid, ns: &NeutralSurface) -> Vec<StepFace> {
    let mut faces = Vec::new();
    for piece in &ns.pieces {
        match piece {
            NeutralPiece::Flat(fi, pl) => faces.push(StepFace::Planar {
                outline: pl.outline.clone(),
                holes: pl.holes.clone(),
                arcs: true,
                name: format!("neutral flat {} (solid {})", model.faces[sheet.flats[*fi].face].id, sheet.solid),
            }),
            NeutralPiece::Bend(bi, cyl) => {
                let (x0, x1) = cyl.loops[0].iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p[1]), b.max(p[1])));
                let v = [
                    cyl.axis[1] * cyl.u[2] - cyl.axis[2] * cyl.u[1],
                    cyl.axis[2] * cyl.u[0] - cyl.axis[0] * cyl.u[2],
                    cyl.axis[0] * cyl.u[1] - cyl.axis[1] * cyl.u[0],
                ];
                let (sa, ca) = cyl.semi_angle.sin_cos();
                let c0 = [0, 1, 2].map(|k| cyl.origin[k] + x0 * ca * cyl.axis[k]);
                let c1 = [0, 1, 2].map(|k| cyl.origin[k] + x1 * ca * cyl.axis[k]);
                let (knots, weights, poles_a) = arc_nurbs(c0, cyl.u, v, cyl.radius + x0 * sa, cyl.theta.0, cyl.theta.1);
                let (_, _, poles_b) = arc_nurbs(c1, cyl.u, v, cyl.radius + x1 * sa, cyl.theta.0, cyl.theta.1);
                faces.push(StepFace::RationalRuled {
                    degree: 2,
                    knots,
                    weights,
                    poles_a,
                    poles_b,
                    name: format!("neutral bend {} (solid {})", model.faces[sheet.bends[*bi].inner_face].id, sheet.solid),
                });
            }
        }
    }
    faces
}

/// Largest difference between the neutral surface's distance from the inner skin
/// and `K·T`, measured at the inner skin faces' samples (model units).
fn offset_error(model: &CadModel, sheet: &SheetSolid, ns: &NeutralSurface) -> f64 {
    let kt = ns.k_factor * ns.thickness;
    let mut worst = 0.0f64;
    for piece in &ns.pieces {
        match piece {
            NeutralPiece::Flat(fi, pl) => {
                let f = &sheet.flats[*fi];
                let inner: Vec<usize> = if f.inner_skin == 0 { vec![f.face] } else { f.partners.clone() };
                for p in inner.iter().flat_map(|&i| model.faces[i].samples.points.iter()) {
                    let d = (0..3).map(|k| (p[k] - pl.origin[k]) * pl.normal[k]).sum::<f64>().abs();
                    worst = worst.max((d - kt).abs());
                }
            }
            NeutralPiece::Bend(bi, cyl) => {
                let b = &sheet.bends[*bi];
                for p in &model.faces[b.inner_face].samples.points {
                    let d = [0, 1, 2].map(|k| p[k] - cyl.origin[k]);
                    let ax = (0..3).map(|k| d[k] * cyl.axis[k]).sum::<f64>();
                    let rad = (0..3).map(|k| (d[k] - ax * cyl.axis[k]).powi(2)).sum::<f64>().sqrt();
                    // distance to the neutral cylinder or cone along its normal
                    let want = cyl.radius + ax * cyl.semi_angle.tan();
                    worst = worst.max(((want - rad) * cyl.semi_angle.cos() - kt).abs());
                }
            }
        }
    }
    worst
}

/// Reads a STEP file, takes every solid as a sheet-metal part of constant thickness,
/// builds the neutral surfaces for the K-factor, develops them and writes
/// `surface.step` (the neutral surface), `development.dxf` (bend centre lines on
/// BEND_UP / BEND_DOWN with their labels, tangent lines on BEND_ZONE),
/// `development.svg`, `report.json` (with a `sheet_metal` object) and `report.html`
/// (the pattern and the bend table) into `outdir`. Returns the report.
///
/// # Errors
/// [`Error::Input`] for a file that is not STEP or cannot be read;
/// [`Error::Sheet`] naming the file when a solid is not a sheet of constant
/// thickness (nothing is written then); development and output errors.
pub fn run_sheet_metal(input: &Path, outdir: &Path, opts: &SheetRunOptions) -> Result<serde_json::Value> {
    // the call's mistakes before any work
    super::usage::check_k_factor(input, opts.sheet.k_factor)?;
    super::usage::check_input(input)?;
    let ext = input.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    if ext != "step" && ext != "stp" {
        return Err(Error::Input { path: input.to_path_buf(), reason: "sheet-metal analysis reads STEP B-rep solids (.step, .stp)".into() });
    }
    super::usage::check_output_folder(outdir)?;
    if (opts.outputs.glb || opts.outputs.obj) && opts.outputs != super::run::Outputs::default() {
        return Err(Error::Input {
            path: input.to_path_buf(),
            reason: "--sheet-metal writes step, dxf, svg and html (and report.json); it makes no glb or obj tessellation".into(),
        });
    }
    let name = input.file_name().map_or_else(|| input.display().to_string(), |n| n.to_string_lossy().into_owned());
    let progress = crate::progress::Progress::new(opts.progress, &format!("torse fit --sheet-metal {name}"));
    progress.stage("reading the STEP file");
    let mut model = read_step(input, &opts.step)?;
    progress.stage("finding the skins, thickness and bends");
    if let Some(u) = opts.units.filter(|&u| u != model.unit) {
        if model.unit != crate::mesh::LengthUnit::Unitless {
            return Err(Error::Input {
                path: input.to_path_buf(),
                reason: format!(
                    "the STEP file declares its length unit ({}); --units is for input without one (use --output-units {} to convert)",
                    model.unit.short_name(),
                    u.short_name()
                ),
            });
        }
        model.unit = u;
    }
    // solids that touch face to face across the sheet (leg / bend / leg) are one
    // sheet: where the touching face is a thickness face of both, of one thickness
    let alone: Vec<Option<SheetSolid>> = solids(&model).iter().map(|&s| analyse_solid(&model, s, &opts.sheet).ok()).collect();
    let thickness_face = |f: usize| -> Option<f64> {
        let sh = alone.iter().flatten().find(|sh| sh.solid == model.faces[f].solid)?;
        sh.roles.iter().any(|&(g, role)| g == f && role == crate::sheet::FaceRole::ThicknessEdge).then_some(sh.thickness)
    };
    let continues = |a: usize, b: usize| match (thickness_face(a), thickness_face(b)) {
        (Some(ta), Some(tb)) => (ta - tb).abs() <= opts.sheet.thickness_rel_tol * ta.max(tb),
        _ => false,
    };
    let (model, merged) = crate::sheet::merge_touching_solids(&model, continues);
    let sheet_err = |problem| Error::Sheet { path: input.to_path_buf(), problem };
    let k = opts.sheet.k_factor;
    let mut sheets = Vec::new();
    let mut surfaces = Vec::new();
    let mut notes = model.notes.clone();
    notes.extend(merged);
    for s in solids(&model) {
        let sh = analyse_solid(&model, s, &opts.sheet).map_err(sheet_err)?;
        let ns = NeutralSurface::build(&model, &sh, k).map_err(sheet_err)?;
        notes.extend(sh.notes.iter().cloned());
        notes.extend(ns.notes.iter().cloned());
        sheets.push(sh);
        surfaces.push(ns);
    }
    let pairs: Vec<(&SheetSolid, &NeutralSurface)> = sheets.iter().zip(&surfaces).collect();
    progress.stage("unfolding the neutral surface");
    let dev = SheetDevelopment::new(&model, &pairs, model.unit)?;
    notes.extend(dev.notes.iter().cloned());
    // the files are swapped in together once all are written (an error or an
    // interruption leaves the folder's earlier set)
    let set = crate::io::atomic::OutputSet::begin(outdir, &SHEET_OUTPUTS, Some(input))?;
    let faces: Vec<StepFace> = pairs.iter().flat_map(|(sh, ns)| step_faces(&model, sh, ns)).collect();
    if pairs.iter().any(|(sh, _)| sh.bends.iter().any(|b| b.loops.len() > 1)) {
        notes.push("surface.step: holes inside bends are not trimmed in the neutral bend faces".into());
    }
    // the pieces laid out for cutting; refused (a piece larger than the sheet) before any file is written
    let nested = crate::nest::nest(&dev.connected.pattern, &crate::nest::NestOptions { sheet: opts.sheet_size, gap: None })?;
    progress.stage("writing");
    let out = opts.outputs;
    let mut files: Vec<PathBuf> = Vec::new();
    if out.step {
        let step = outdir.join("surface.step");
        crate::io::step_out::write_step(&step, &faces, model.unit)?;
        files.push(step);
    }
    if out.dxf {
        let dxf = outdir.join("development.dxf");
        crate::io::dxf::write_dxf_annotated(&dxf, &nested.pattern, &nested.annotations, &crate::io::dxf::DxfOptions::default())?;
        files.push(dxf);
    }
    if out.svg {
        let svg = outdir.join("development.svg");
        crate::io::svg::write_svg_annotated(&svg, &nested.pattern, &nested.annotations, &crate::io::svg::SvgOptions::default())?;
        files.push(svg);
    }
    let rp = outdir.join("report.json");
    let html = outdir.join("report.html");
    files.push(rp.clone());
    if out.html {
        files.push(html.clone());
    }
    let offset_errors: Vec<f64> = pairs.iter().map(|(sh, ns)| offset_error(&model, sh, ns)).collect();
    let solids_json: Vec<serde_json::Value> = pairs
        .iter()
        .zip(&offset_errors)
        .map(|((sh, _), &offset_err)| {
            serde_json::json!({
                "solid": sh.solid,
                "thickness": sh.thickness,
                "thickness_range": [sh.thickness_range.0, sh.thickness_range.1],
                "opposite_pairs": sh.pairs,
                "flats": sh.flats.len(),
                "bends": sh.bends.len(),
                "neutral_offset_error": offset_err,
                "thickness_edge_faces": sh.roles.iter().filter(|r| r.1 == crate::sheet::FaceRole::ThicknessEdge).count(),
                "hole_wall_faces": sh.roles.iter().filter(|r| r.1 == crate::sheet::FaceRole::HoleWall).count(),
            })
        })
        .collect();
    let thickness = sheets.iter().map(|s| s.thickness).fold(f64::NAN, f64::max);
    let mut radii: Vec<f64> = dev.bends.iter().map(|b| b.inner_radius).collect();
    radii.sort_by(f64::total_cmp);
    radii.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * b.abs());
    let development = dev.connected.report();
    let report = serde_json::json!({
        "status": "ok",
        "input": input,
        "units": model.unit.short_name(),
        "bbox_diagonal": model.bbox().map(|(lo, hi)| ((hi[0]-lo[0]).powi(2) + (hi[1]-lo[1]).powi(2) + (hi[2]-lo[2]).powi(2)).sqrt()),
        // the neutral surface against the solid: its largest distance from the exact
        // offset K·T of the inner skin, at the inner skin's samples (for K = 0.5, the
        // mid-surface); the area of the neutral surface's faces
        "max_deviation": offset_errors.iter().copied().fold(0.0, f64::max),
        "area_3d": development.area_3d,
        "area_flat": dev.connected.pattern.pieces.iter().map(|p| p.area()).sum::<f64>(),
        "development": development,
        "sheet_metal": {
            "detection": "requested (--sheet-metal)",
            "k_factor": k,
            "k_factor_source": if (k - crate::sheet::DEFAULT_K_FACTOR).abs() == 0.0 { "default" } else { "option" },
            "thickness": thickness,
            "solids": solids_json,
            "inner_radii": radii,
            "bends": dev.bends,
            "flat_lengths": dev.flat_lengths,
            "joins": dev.connected.joins,
            "seams": dev.connected.seams.len(),
        },
        "layout": nested.report(),
        "files": files,
        "notes": notes,
    });
    let bytes = serde_json::to_vec_pretty(&report).map_err(|e| Error::Output { path: rp.clone(), reason: e.to_string() })?;
    crate::io::atomic::write_atomic(&rp, &bytes)?;
    if out.html {
        crate::report_html::write_sheet_report_html(&html, &report, &dev.connected.pattern)?;
    }
    set.commit()?;
    Ok(report)
}

/// The names of the files [`run_sheet_metal`] writes into its output folder.
pub const SHEET_OUTPUTS: [&str; 5] = ["surface.step", "development.dxf", "development.svg", "report.json", "report.html"];

#[cfg(test)]
mod tests {
    use super::arc_nurbs;

    #[test]
    fn rational_arcs_lie_on_their_circle() {
        let (c, u, v, r) = ([1.0, 2.0, 3.0], [0.0, 0.6, 0.8], [1.0, 0.0, 0.0], 0.7);
        for (t0, t1) in [(-0.4, 0.4), (0.0, std::f64::consts::FRAC_PI_2), (0.1, 2.9)] {
            let (knots, w, p) = arc_nurbs(c, u, v, r, t0, t1);
            assert_eq!(knots.len(), p.len() + 3);
            assert_eq!((knots[0], knots[knots.len() - 1]), (t0, t1));
            // each quadratic segment at its parameter midpoint, and its end points
            for s in 0..(p.len() - 1) / 2 {
                let (a, b, e) = (p[2 * s], p[2 * s + 1], p[2 * s + 2]);
                let (wa, wb, we) = (w[2 * s], w[2 * s + 1], w[2 * s + 2]);
                let den = 0.25 * wa + 0.5 * wb + 0.25 * we;
                let m: Vec<f64> = (0..3).map(|k| (0.25 * wa * a[k] + 0.5 * wb * b[k] + 0.25 * we * e[k]) / den - c[k]).collect();
                let rad = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
                assert!((rad - r).abs() < 1e-14, "{rad}");
                for q in [a, e] {
                    let d: f64 = (0..3).map(|k| (q[k] - c[k]).powi(2)).sum::<f64>().sqrt();
                    assert!((d - r).abs() < 1e-14);
                }
            }
        }
    }
}
