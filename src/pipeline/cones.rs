//! `torse cones`: a cone spline (paper §4.5) between the two boundary contours of an
//! open tube-like mesh, written as exact STEP, a flat development and a report.
//!
//! The two contour loops are the two longest boundary loops of the triangle mesh
//! (edges used by one triangle, chained). They must lie in parallel planes; the frame
//! is chosen from them ([`Frame::from_loops`]) unless one is given. Each cone of the
//! spline becomes one rational degree-(1, 2) STEP face, the cones are developed into
//! one chained flat piece, and the report gives the true distance of every input
//! vertex to the cone-spline surface.
use super::import::read_any;
use crate::dual::{norm3, sub3};
use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;
use crate::io::dxf::DxfOptions;
use crate::io::limits::ImportLimits;
use crate::io::step_in::StepReadOptions;
use crate::io::step_out::{write_step, StepFace};
use crate::io::svg::SvgOptions;
use crate::mesh::Mesh;
use crate::mra::cone_spline::{ConeKind, ConePiece, ConeSpline, DevelopOptions, DeviationForm, Frame};
use crate::mra::{figure9_svg, ConvexPolygon};
use std::collections::{HashMap, HashSet};
use std::path::Path;

/// Options of [`run_cones`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConesOptions {
    /// level `j` of the cone spline (`2^j` cones)
    pub level: usize,
    /// the deviation form (15) or (16)
    pub form: DeviationForm,
    /// local frame whose z axis is normal to the contour planes; `None` = chosen from
    /// the two boundary loops ([`Frame::from_loops`]). Only its axes are used: the
    /// origin is moved into the plane of the first loop.
    pub frame: Option<Frame>,
    /// mesh reader limits
    pub limits: ImportLimits,
    /// STEP reader options (and limits)
    pub step: StepReadOptions,
}

impl Default for ConesOptions {
    fn default() -> Self {
        Self { level: 4, form: DeviationForm::Integrated, frame: None, limits: ImportLimits::default(), step: StepReadOptions::default() }
    }
}

/// Closed boundary loops of a triangle mesh, as vertex indices (first not repeated),
/// longest first. Vertices at the same position (within 1e-9 of the bounding-box
/// diagonal) are merged first, so meshes with split vertices give the same loops.
///
/// Boundary edges are the undirected edges used by exactly one triangle; they are
/// chained in the direction of their triangle. Chains that do not close are dropped.
pub fn boundary_loops(mesh: &Mesh) -> Vec<Vec<usize>> {
    let diag = bbox_diagonal(&mesh.positions);
    let eps = if diag > 0.0 { 1e-9 * diag } else { 1e-12 };
    let mut ids: HashMap<[i64; 3], usize> = HashMap::new();
    let weld: Vec<usize> = mesh.positions.iter().enumerate().map(|(i, p)| *ids.entry(p.map(|x| (x / eps).round() as i64)).or_insert(i)).collect();
    let mut count: HashMap<(usize, usize), usize> = HashMap::new();
    let mut directed = Vec::new();
    for t in &mesh.triangles {
        let v = t.map(|i| weld.get(i as usize).copied().unwrap_or(i as usize));
        for k in 0..3 {
            let (a, b) = (v[k], v[(k + 1) % 3]);
            if a == b {
                continue;
            }
            *count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            directed.push((a, b));
        }
    }
    let mut next: HashMap<usize, Vec<usize>> = HashMap::new();
    for &(a, b) in &directed {
        if count.get(&(a.min(b), a.max(b))) == Some(&1) {
            next.entry(a).or_default().push(b);
        }
    }
    let mut starts: Vec<usize> = next.keys().copied().collect();
    starts.sort_unstable();
    let mut used: HashSet<(usize, usize)> = HashSet::new();
    let mut loops = Vec::new();
    for s in starts {
        while let Some(&first) = next.get(&s).and_then(|v| v.iter().find(|&&b| !used.contains(&(s, b)))) {
            used.insert((s, first));
            let mut chain = vec![s];
            let mut cur = first;
            let mut closed = false;
            while chain.len() <= directed.len() {
                if cur == s {
                    closed = true;
                    break;
                }
                chain.push(cur);
                let Some(&n) = next.get(&cur).and_then(|v| v.iter().find(|&&b| !used.contains(&(cur, b)))) else {
                    break;
                };
                used.insert((cur, n));
                cur = n;
            }
            if closed && chain.len() >= 3 {
                loops.push(chain);
            }
        }
    }
    let length = |l: &Vec<usize>| -> f64 { (0..l.len()).map(|i| norm3(sub3(mesh.positions[l[(i + 1) % l.len()]], mesh.positions[l[i]]))).sum() };
    loops.sort_by(|a, b| length(b).total_cmp(&length(a)));
    loops
}

fn bbox_diagonal(points: &[[f64; 3]]) -> f64 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if points.is_empty() {
        0.0
    } else {
        norm3(sub3(hi, lo))
    }
}

/// Distance from the local point `p` to the ruling of `cone` at normal angle `phi`.
fn ruling_distance(cone: &ConePiece, p: &[f64; 3], phi: f64) -> f64 {
    crate::geom::dist_to_segment(p, cone.contour_point(0, phi), cone.contour_point(1, phi))
}

/// Distance from the local point `p` to one cone piece: the ruling through the
/// nearest point is found over the piece's angle range by sampling (32 rulings)
/// and golden-section refinement to 1e-12 of the range.
fn cone_distance(cone: &ConePiece, p: &[f64; 3]) -> f64 {
    let [a, b] = cone.phi;
    crate::minimize::sampled_min(&|phi| ruling_distance(cone, p, phi), a, b, 32).1
}

/// Distance from the local point `p` to the cone-spline surface (all pieces).
fn surface_distance(cs: &ConeSpline, p: &[f64; 3]) -> f64 {
    // a coarse pass ranks the pieces; the closest few are refined
    let mut coarse: Vec<(f64, usize)> = cs
        .cones
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let d = (0..=4).map(|k| ruling_distance(c, p, c.phi[0] + (c.phi[1] - c.phi[0]) * k as f64 / 4.0)).fold(f64::INFINITY, f64::min);
            (d, i)
        })
        .collect();
    coarse.sort_by(|x, y| x.0.total_cmp(&y.0));
    let bound = coarse.first().map_or(f64::INFINITY, |c| c.0);
    // a piece can only hold a nearer point if its coarse distance is within its
    // sampling error of the bound; refine the 4 best and every piece below the bound
    coarse.iter().enumerate().filter(|(rank, (d, _))| *rank < 4 || *d <= bound).map(|(_, &(_, i))| cone_distance(&cs.cones[i], p)).fold(f64::INFINITY, f64::min)
}

fn level_entries(cs: &ConeSpline) -> Vec<serde_json::Value> {
    cs.levels
        .iter()
        .map(|l| {
            serde_json::json!({
                "level": l.level,
                "cones": l.pieces,
                "deviation": l.deviation_bottom.max(l.deviation_top),
                "deviation_bottom": l.deviation_bottom,
                "deviation_top": l.deviation_top,
                "support_deviation_bottom": l.support_deviation_bottom,
                "support_deviation_top": l.support_deviation_top,
                "distance17": l.distance17,
            })
        })
        .collect()
}

/// Reads the mesh `input`, fits a cone spline of `opts.level` between its two
/// boundary contours and writes into `outdir` (created if missing):
///
/// * `cones.step` — one exact rational face per cone (STEP AP214);
/// * `development.dxf`, `development.svg` — the cones developed into one flat piece;
/// * `plots.svg` — figure 9: contours and support functions at `level` and a coarser
///   level (`level − 1`, at least 2);
/// * `report.json` — returned as well: `units`, `bbox_diagonal`, `max_deviation` and
///   `rms_deviation` (distances of the input vertices to the cone-spline surface),
///   `flat_area`, `surface_area`, one entry per level (`cones`, `deviation` = contour
///   deviation), the cone spline's own report and the files written.
///
/// # Errors
/// * [`Error::Input`] naming `input` when it cannot be read or has fewer than two
///   closed boundary loops, or the loops are not usable contours (not planar,
///   parallel or convex);
/// * [`Error::InvalidSpace`] for a level outside the supported range;
/// * [`Error::Geometry`] when a cone has its apex between the planes (no development);
/// * [`Error::Output`] naming the file that cannot be written.
pub fn run_cones(input: &Path, outdir: &Path, opts: &ConesOptions) -> Result<serde_json::Value> {
    let inp = read_any(input, &opts.limits, &opts.step)?;
    let mesh = &inp.mesh;
    let bad_input = |reason: String| Error::Input { path: input.to_path_buf(), reason };
    let loops = boundary_loops(mesh);
    if loops.len() < 2 {
        return Err(bad_input(format!("cone splines need an open tube-like mesh with two boundary loops (the contours), found {}", loops.len())));
    }
    let pts = |l: &Vec<usize>| l.iter().map(|&i| mesh.positions[i]).collect::<Vec<[f64; 3]>>();
    let (loop0, loop1) = (pts(&loops[0]), pts(&loops[1]));
    let contour_err = |e: Error| bad_input(format!("the two boundary loops are not usable contours: {e}"));

    // local frame and the contours in it
    let (frame, c0, c1, height) = match opts.frame {
        None => {
            let lf = Frame::from_loops(&loop0, &loop1).map_err(contour_err)?;
            (lf.frame, lf.contour0, lf.contour1, lf.height)
        }
        Some(f) => {
            let mean_z = |l: &[[f64; 3]]| l.iter().map(|p| f.to_local(p)[2]).sum::<f64>() / l.len() as f64;
            let (mut l0, mut l1) = (&loop0, &loop1);
            if mean_z(l1) < mean_z(l0) {
                std::mem::swap(&mut l0, &mut l1);
            }
            let (z0, z1) = (mean_z(l0), mean_z(l1));
            let origin = f.to_world(&[0.0, 0.0, z0]);
            let frame = Frame { origin, axes: f.axes };
            let flat = |l: &[[f64; 3]]| l.iter().map(|p| f.to_local(p)).map(|q| [q[0], q[1]]).collect::<Vec<_>>();
            (frame, flat(l0), flat(l1), z1 - z0)
        }
    };
    let f0 = ConvexPolygon::new(&c0).map_err(contour_err)?;
    let f1 = ConvexPolygon::new(&c1).map_err(contour_err)?;
    let mut cs = ConeSpline::approximate(&f0, &f1, height, opts.level, opts.form)?;
    cs.frame = frame;
    let coarse_level = opts.level.saturating_sub(1).max(2);
    let coarse = if coarse_level < opts.level {
        let mut c = ConeSpline::approximate(&f0, &f1, height, coarse_level, opts.form)?;
        c.frame = frame;
        Some(c)
    } else {
        None
    };

    // the files are swapped in together once all are written (an error or an
    // interruption leaves the folder's earlier set)
    let set = crate::io::atomic::OutputSet::begin(outdir, &["cones.step", "development.dxf", "development.svg", "plots.svg", "report.json"], Some(input))?;
    let mut files = Vec::new();

    // exact STEP: one rational face per non-degenerate piece
    let faces: Vec<StepFace> = cs
        .cones
        .iter()
        .filter(|c| !matches!(c.kind, ConeKind::Degenerate))
        .map(|c| {
            let p = c.rational_patch().transformed(&frame);
            StepFace::RationalRuled {
                degree: p.degree,
                knots: p.knots,
                weights: p.weights,
                poles_a: p.poles_a,
                poles_b: p.poles_b,
                name: format!("cone {}", c.index),
            }
        })
        .collect();
    // the development first: if a cone cannot be developed (apex between the
    // planes), nothing is written
    let dev = cs.develop(&DevelopOptions::default())?;
    let pattern = dev.pattern(inp.unit);
    let step_path = outdir.join("cones.step");
    write_step(&step_path, &faces, inp.unit)?;
    files.push(step_path);
    // laid out for cutting as `fit`'s patterns are: nested, short labels, a legend
    let nested = crate::nest::nest(&pattern, &crate::nest::NestOptions { sheet: None, gap: None })?;
    let dxf_path = outdir.join("development.dxf");
    crate::io::dxf::write_dxf_annotated(&dxf_path, &nested.pattern, &nested.annotations, &DxfOptions::default())?;
    files.push(dxf_path);
    let svg_path = outdir.join("development.svg");
    crate::io::svg::write_svg_annotated(&svg_path, &nested.pattern, &nested.annotations, &SvgOptions::default())?;
    files.push(svg_path);

    // figure 9
    let mut shown: Vec<&ConeSpline> = Vec::new();
    if let Some(c) = &coarse {
        shown.push(c);
    }
    shown.push(&cs);
    let plots_path = outdir.join("plots.svg");
    write_atomic(&plots_path, figure9_svg(&f0, &f1, &shown).as_bytes())?;
    files.push(plots_path);

    // true deviation of the input vertices from the surface
    let used: HashSet<usize> = mesh.triangles.iter().flatten().map(|&i| i as usize).collect();
    let mut dmax = 0.0f64;
    let mut sum2 = 0.0;
    let mut worst = [0.0; 3];
    for &i in &used {
        let p = mesh.positions[i];
        let d = surface_distance(&cs, &frame.to_local(&p));
        if d > dmax {
            dmax = d;
            worst = p;
        }
        sum2 += d * d;
    }
    let rms = if used.is_empty() { 0.0 } else { (sum2 / used.len() as f64).sqrt() };
    let used_points: Vec<[f64; 3]> = used.iter().map(|&i| mesh.positions[i]).collect();

    let report_path = outdir.join("report.json");
    files.push(report_path.clone());
    let report = serde_json::json!({
        "input": input.display().to_string(),
        "units": inp.unit.short_name(),
        "level": opts.level,
        "form": opts.form,
        "cones": cs.cones.len(),
        "step_faces": faces.len(),
        "bbox_diagonal": bbox_diagonal(&used_points),
        "max_deviation": dmax,
        "max_deviation_at": worst,
        "rms_deviation": rms,
        "vertices": used.len(),
        "contour_points": [loop0.len(), loop1.len()],
        "boundary_loops": loops.len(),
        "height": height,
        "flat_area": dev.flat_area,
        "surface_area": dev.surface_area,
        "levels": level_entries(&cs),
        "cone_spline": cs.report(),
        "files": files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
    });
    let text = serde_json::to_vec_pretty(&report).map_err(|e| Error::Output { path: report_path.clone(), reason: e.to_string() })?;
    write_atomic(&report_path, &text)?;
    set.commit()?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tube(n: usize, m: usize) -> Mesh {
        let mut positions = Vec::new();
        for j in 0..=m {
            let z = j as f64 / m as f64;
            for i in 0..n {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                positions.push([(2.0 - z) * a.cos(), (2.0 - z) * a.sin(), 3.0 * z]);
            }
        }
        let mut triangles = Vec::new();
        for j in 0..m {
            for i in 0..n {
                let v = |i: usize, j: usize| (j * n + i % n) as u32;
                triangles.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
                triangles.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
            }
        }
        Mesh { positions, triangles, ..Default::default() }
    }

    #[test]
    fn loops_of_a_tube() {
        let m = tube(16, 3);
        let l = boundary_loops(&m);
        assert_eq!(l.len(), 2);
        assert_eq!(l[0].len(), 16);
        assert!(l[0].iter().all(|&i| i < 16));
        assert_eq!(l[1].len(), 16);
    }

    #[test]
    fn distance_to_a_right_cone_is_exact() {
        let m = tube(64, 4);
        let l = boundary_loops(&m);
        let pts = |l: &Vec<usize>| l.iter().map(|&i| m.positions[i]).collect::<Vec<_>>();
        let lf = Frame::from_loops(&pts(&l[0]), &pts(&l[1])).unwrap();
        let f0 = ConvexPolygon::new(&lf.contour0).unwrap();
        let f1 = ConvexPolygon::new(&lf.contour1).unwrap();
        let cs = ConeSpline::approximate(&f0, &f1, lf.height, 4, DeviationForm::Integrated).unwrap();
        // a point on the outside normal of the (nearly exact) cone at distance 0.5
        let slant = (1.0f64 + 9.0).sqrt();
        let (nr, nz) = (3.0 / slant, 1.0 / slant);
        let q = [1.5 + 0.5 * nr, 0.0, 1.5 + 0.5 * nz];
        let d = surface_distance(&cs, &lf.frame.to_local(&q));
        assert!((d - 0.5).abs() < 2e-3, "{d}");
    }
}
