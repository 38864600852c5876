//! Planar segments: their plane, outline and holes (snapped to the curved
//! neighbours' rulings, or the CAD face's own loops), refused beyond the tolerance.
use super::import::Input;
use super::report::SegmentReport;
use super::run::{is_refusal, place, triangles_area, FitPass, SegmentResult};
use super::samples::SegmentSamples;
use super::segment_fit::RulingJoin;
use crate::dual::{cross3, dot3, norm3, sub3};
use crate::error::{Error, Result};

/// How far a segment's flat facets lie from a smooth surface through their vertices
/// with their normals: per edge of chord `L` whose end normals differ by `θ`, the
/// sagitta `(L/2) tan(θ/4)` of the circular arc between them; the 90th percentile over
/// the edges (a few noisy normals do not decide it). A tolerance well below this
/// cannot be met by any surface, developable or not.
/// Fraction of the sphere (4π sr) the Gauss image of a CAD face must cover for the
/// refusal to call the face curved in two directions.
pub(crate) const GAUSS_IMAGE_CURVED: f64 = 1e-4;

/// The area on the unit sphere covered by the segment's sample normals, triangle by
/// triangle: `Σ |E(n₀, n₁, n₂)|` with the spherical excess
/// `tan(E/2) = |n₀·(n₁ × n₂)| / (1 + n₀·n₁ + n₁·n₂ + n₂·n₀)` (Van Oosterom and
/// Strackee), which tends to `∫|K| dA` as the triangles shrink; a cylinder's normals
/// lie on a great circle and give 0, a cone's on a small circle and give a term of
/// the order of the triangles' angular size cubed.
pub(crate) fn gauss_image_area(seg: &SegmentSamples) -> f64 {
    seg.triangles
        .iter()
        .filter_map(|t| {
            let [a, b, c] = [seg.normals.get(t[0] as usize)?, seg.normals.get(t[1] as usize)?, seg.normals.get(t[2] as usize)?];
            let num = dot3(a, cross3(b, c)).abs();
            let den = 1.0 + dot3(a, b) + dot3(b, c) + dot3(c, a);
            Some(2.0 * num.atan2(den))
        })
        .filter(|e| e.is_finite())
        .sum()
}

pub(crate) fn facet_sagitta(seg: &SegmentSamples) -> f64 {
    let mut sag: Vec<f64> = Vec::with_capacity(3 * seg.triangles.len());
    for t in &seg.triangles {
        for (i, j) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let (Some(p), Some(q), Some(n), Some(m)) =
                (seg.points.get(i as usize), seg.points.get(j as usize), seg.normals.get(i as usize), seg.normals.get(j as usize))
            else {
                continue;
            };
            let theta = dot3(n, m).abs().clamp(0.0, 1.0).acos();
            sag.push(0.5 * norm3(sub3(q, p)) * (0.25 * theta).tan());
        }
    }
    if sag.is_empty() {
        return 0.0;
    }
    let k = (sag.len() * 9 / 10).min(sag.len() - 1);
    *sag.select_nth_unstable_by(k, f64::total_cmp).1
}

/// The centroid of `points` and the unit eigenvector of their scatter matrix with the
/// largest (`largest`) or smallest eigenvalue: a least-squares line's direction or
/// plane's normal.
pub(super) fn principal_axis(points: &[[f64; 3]], largest: bool) -> ([f64; 3], [f64; 3]) {
    let n = points.len().max(1) as f64;
    let c = points.iter().fold([0.0; 3], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n, a[2] + p[2] / n]);
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    for p in points {
        let d = nalgebra::Vector3::new(p[0] - c[0], p[1] - c[1], p[2] - c[2]);
        m += d * d.transpose();
    }
    let e = m.symmetric_eigen();
    let by = |a: &usize, b: &usize| e.eigenvalues[*a].total_cmp(&e.eigenvalues[*b]);
    let i = if largest { (0..3).max_by(by) } else { (0..3).min_by(by) }.unwrap_or(0);
    (c, [e.eigenvectors[(0, i)], e.eigenvectors[(1, i)], e.eigenvectors[(2, i)]])
}

/// The least-squares plane of a segment's samples: (centroid, unit normal oriented
/// with the samples' normals).
///
/// The samples' mean normal is the other candidate, and the one the samples lie
/// nearer to is taken: nalgebra's symmetric eigensolver returned a normal in the
/// plane for a CAD face's samples lying exactly on `y = −3.75` (base_interface_AP203,
/// "samples 0.094 off their plane"), and a CAD face's exact normals give its plane.
pub(crate) fn plane_of(seg: &SegmentSamples) -> ([f64; 3], [f64; 3]) {
    let (c, mut normal) = principal_axis(&seg.points, false);
    let avg = seg.normals.iter().fold([0.0; 3], |a, n| [a[0] + n[0], a[1] + n[1], a[2] + n[2]]);
    if dot3(normal, avg) < 0.0 {
        normal = normal.map(|x| -x);
    }
    let worst = |n: &[f64; 3]| seg.points.iter().map(|p| dot3(sub3(p, c), n).abs()).fold(0.0f64, f64::max);
    let extent = seg.points.iter().map(|p| norm3(sub3(p, c))).fold(0.0f64, f64::max);
    let len = norm3(avg);
    let off = worst(&normal);
    if len > 0.0 && len.is_finite() && off > 1e-9 * extent {
        let mean = avg.map(|x| x / len);
        if worst(&mean) < 0.5 * off {
            return (c, mean);
        }
    }
    (c, normal)
}

/// A planar segment's face. `snaps` are the rulings a curved neighbour's fit ends on:
/// the run of each boundary loop along such a chain becomes the edge between the
/// line's two ends (which lie in this plane), so both faces share it.
///
/// `cad_loops`, for a segment that is one whole CAD face, are that face's boundary
/// loops sampled along its edges ([`crate::io::step_in::CadFace::boundary`]): the
/// outline and holes then follow the edges themselves (a circle at 96 points a
/// turn), not the sampled mesh's boundary, whose vertices are grid nodes near the
/// trim (the kcl bracket's holes came out as 16-gons 1.2e-4 m into the holes, a
/// frustum's caps 1.1 % short). Where a snap's run cannot be found on them, the
/// mesh's boundary is used.
/// One boundary loop of a planar segment: the area it encloses, its points
/// projected to the plane, and the same points where they were.
pub(crate) type PlanarLoop = (f64, Vec<[f64; 3]>, Vec<[f64; 3]>);

pub(crate) fn fit_planar(seg: &SegmentSamples, snaps: &[&RulingJoin], cad_loops: Option<&[Vec<[f64; 3]>]>) -> Result<SegmentResult> {
    let n = seg.points.len() as f64;
    let (c, normal) = plane_of(seg);
    let dists: Vec<f64> = seg.points.iter().map(|p| dot3(sub3(p, c), normal).abs()).collect();
    let max = dists.iter().fold(0.0f64, |a, &b| a.max(b));
    let rms = (dists.iter().map(|d| d * d).sum::<f64>() / n).sqrt();
    // every boundary loop projected to the plane; the one enclosing the most area is
    // the outline, the others are holes (bolt holes, cut-outs)
    let from_mesh =
        planar_loops(seg, snaps, seg.boundary.iter().map(|lp| lp.iter().map(|&i| (Some(i), seg.points[i])).collect()).collect(), c, normal).unwrap_or_default();
    // the edges' loops where they enclose what the face's triangles cover (a loop the
    // reader could not close, or a seam walked twice, encloses something else)
    let net = |l: &[PlanarLoop]| {
        let outer = l.iter().map(|x| x.0).fold(0.0f64, f64::max);
        2.0 * outer - l.iter().map(|x| x.0).sum::<f64>()
    };
    let covered = triangles_area(seg);
    let strip_loop = seg.strip.as_ref().filter(|o| o.len() >= 3).map(|o| vec![o.clone()]);
    let from_cad = strip_loop
        .as_deref()
        .or(cad_loops)
        .and_then(|l| planar_loops(seg, snaps, l.iter().map(|lp| lp.iter().map(|&p| (None, p)).collect()).collect(), c, normal))
        .filter(|l| {
            // (a strip's outline is its face's own edges and the lines between its
            // cuts; its triangles, taken by their centroids, may cover another share)
            let a = net(l);
            a > 0.0 && (strip_loop.is_some() || (a >= 0.9 * covered && a <= 1.1 * covered.max(net(&from_mesh))))
        });
    let mut loops = from_cad.unwrap_or(from_mesh);
    let outer = (0..loops.len())
        .max_by(|&a, &b| loops[a].0.total_cmp(&loops[b].0))
        .ok_or_else(|| Error::Geometry(format!("{}: planar segment without a boundary", seg.name)))?;
    let (outer_area, outline, outline_raw) = loops.swap_remove(outer);
    let holes_area: f64 = loops.iter().map(|l| l.0).sum();
    // a strip's outline at its samples (the face's edges, up to `offset` off the
    // plane): the face as written is the plane inside edges through those samples,
    // and a sample's distance to it the nearer of the plane and the edges
    let lifted = seg.strip.as_ref().map(|_| {
        let holes: Vec<Vec<[f64; 3]>> = loops.iter().map(|l| l.2.clone()).collect();
        let off = |l: &[[f64; 3]]| l.iter().map(|p| dot3(sub3(p, c), normal).abs()).fold(0.0f64, f64::max);
        let offset = holes.iter().map(|l| off(l)).fold(off(&outline_raw), f64::max);
        // the face's normal (its outline's order) is the samples' side of the plane
        let mut outline_raw = outline_raw;
        if dot3(crate::develop::newell(&outline_raw), normal) < 0.0 {
            outline_raw.reverse();
        }
        (outline_raw, holes, offset)
    });
    let (max, rms) = match &lifted {
        Some((o, h, _)) => {
            let edges: Vec<Vec<[f64; 3]>> = std::iter::once(o).chain(h).cloned().collect();
            let d: Vec<f64> = seg.points.iter().zip(&dists).map(|(p, &d)| d.min(super::trimmed::loops_distance(p, &edges))).collect();
            (d.iter().fold(0.0f64, |a, &b| a.max(b)), (d.iter().map(|x| x * x).sum::<f64>() / n).sqrt())
        }
        None => (max, rms),
    };
    let holes = loops.into_iter().map(|l| l.1).collect();
    Ok(SegmentResult::Planar { origin: c, normal, outline, holes, deviation: (max, rms), area: outer_area - holes_area, lifted })
}

/// The loops of a planar face, each with the snaps' runs replaced by their lines and
/// projected to the plane `(c, normal)`, with its enclosed area. A loop entry is
/// (sample index, point); entries without a sample (CAD edge points) are on a snap's
/// chain when they lie on its line as closely as the chain's own samples do. `None`
/// when a snap's run is not one piece of a loop on CAD points.
pub(crate) fn planar_loops(
    seg: &SegmentSamples,
    snaps: &[&RulingJoin],
    raw: Vec<Vec<(Option<usize>, [f64; 3])>>,
    c: [f64; 3],
    normal: [f64; 3],
) -> Option<Vec<PlanarLoop>> {
    let mut out = Vec::with_capacity(raw.len());
    for mut entries in raw {
        if entries.len() < 3 {
            continue;
        }
        for j in snaps {
            let on: std::collections::HashSet<usize> = j.samples.iter().copied().collect();
            let inside: Vec<bool> = if entries.iter().all(|e| e.0.is_none()) {
                // the chain's samples lie on the CAD edge; the edge's points within
                // their spread of the line (and along its extent) are the run
                let d = sub3(j.q, j.p);
                let len2 = dot3(d, d).max(1e-300);
                let off = |p: &[f64; 3]| {
                    let t = dot3(sub3(p, j.p), d) / len2;
                    let foot = [j.p[0] + t * d[0], j.p[1] + t * d[1], j.p[2] + t * d[2]];
                    (t, norm3(sub3(p, foot)))
                };
                let spread = j.samples.iter().filter_map(|&i| seg.points.get(i)).map(|p| off(p).1).fold(0.0f64, f64::max);
                let eps = 2.0 * spread + 1e-9 * len2.sqrt();
                let (lo, hi) = j
                    .samples
                    .iter()
                    .filter_map(|&i| seg.points.get(i))
                    .map(|p| off(p).0)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| (a.min(t), b.max(t)));
                let margin = eps / len2.sqrt();
                entries
                    .iter()
                    .map(|e| {
                        let (t, o) = off(&e.1);
                        o <= eps && t >= lo.min(0.0) - margin && t <= hi.max(1.0) + margin
                    })
                    .collect()
            } else {
                entries.iter().map(|e| e.0.is_some_and(|i| on.contains(&i))).collect()
            };
            let run = super::segment_fit::single_run(&inside);
            let Some((start, len)) = run else {
                if entries.iter().all(|e| e.0.is_none()) && inside.iter().any(|&b| b) {
                    return None;
                }
                continue;
            };
            if len < 2 {
                continue;
            }
            let first = entries[start].1;
            let (pa, pb) = if norm3(sub3(first, j.p)) <= norm3(sub3(first, j.q)) { (j.p, j.q) } else { (j.q, j.p) };
            let k = entries.len();
            let mut next = vec![(None, pa), (None, pb)];
            next.extend((start + len..start + k).map(|m| entries[m % k]));
            entries = next;
        }
        let pts: Vec<[f64; 3]> = entries
            .iter()
            .map(|&(_, p)| {
                let d = dot3(sub3(p, c), normal);
                [p[0] - d * normal[0], p[1] - d * normal[1], p[2] - d * normal[2]]
            })
            .collect();
        let mut area_v = [0.0; 3];
        for i in 0..pts.len() {
            let cr = cross3(pts[i], pts[(i + 1) % pts.len()]);
            for k in 0..3 {
                area_v[k] += 0.5 * cr[k];
            }
        }
        let raw = entries.into_iter().map(|(_, p)| p).collect();
        out.push((dot3(area_v, normal).abs(), pts, raw));
    }
    Some(out)
}

/// The report of a CAD face converted as it is (no fit): its kind, degree and
/// parameter range, its samples' deviation and its area.
pub(crate) fn exact_face_report(
    index: usize,
    seg: &SegmentSamples,
    kind: &str,
    degree: usize,
    t_range: (f64, f64),
    deviation: &crate::fit::DeviationStats,
    area_3d: f64,
) -> SegmentReport {
    SegmentReport {
        index,
        name: seg.name.clone(),
        kind: kind.into(),
        degree,
        control_planes: 0,
        t_range,
        max_deviation: deviation.max,
        rms_deviation: deviation.rms,
        samples: deviation.count,
        area_3d,
        frame: None,
        regression: None,
        cuspidal_edge_in_part: false,
        refusal: None,
    }
}

/// Points of the cubic through each smooth run of a planar CAD loop
/// ([`crate::arcs::smooth_runs`]: an ellipse, a neighbour's B-spline edge) between its
/// samples: `k − 1` a step, `k` the fewest (at most [`SMOOTH_RUN_DENSITY`]) that bring
/// the net area between the run's chords and the cubic, `|Σ ±⅔·sagitta·chord| / k²`,
/// within 1e-8 of the loop's area. The polygon then has the area of the cubic the STEP
/// writer makes of the run; a run sampled densely already is left alone (more poles
/// would only grow the file). Lines and arcs are left as they are.
pub(super) fn densify_smooth_runs(pts: &[[f64; 3]], c: [f64; 3], normal: [f64; 3]) -> Vec<[f64; 3]> {
    let seed = if normal[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let x = cross3(normal, seed);
    let x = x.map(|v| v / norm3(x));
    let y = cross3(normal, x);
    let local: Vec<[f64; 2]> = pts
        .iter()
        .map(|p| {
            let d = sub3(p, c);
            [dot3(d, x), dot3(d, y)]
        })
        .collect();
    let mag = pts.iter().map(norm3).fold(0.0, f64::max);
    let contour = crate::arcs::recognize(&local, mag);
    let runs = crate::arcs::smooth_runs(&contour, pts.len());
    if runs.is_empty() {
        return pts.to_vec();
    }
    let target = 1e-8 * crate::arcs::polygon_signed_area(&local).abs();
    // the points to insert after each input point
    let mut extra: Vec<Vec<[f64; 3]>> = vec![Vec::new(); pts.len()];
    for run in &runs {
        let mut idx: Vec<usize> = run.iter().map(|&k| contour.spans[k].from).collect();
        idx.push(contour.spans[run[run.len() - 1]].to);
        let rp: Vec<[f64; 3]> = idx.iter().map(|&i| pts[i]).collect();
        let Some((knots, poles, t)) = crate::io::step_out::chord_length_cubic(&rp) else { continue };
        let at = |u: f64| crate::io::step_out::eval_curve(3, &knots, &poles, u);
        // the net area between the cubic and the chords: ⅔·sagitta·chord each, signed
        // by the side of the chord the cubic bulges to (an S-shaped run's lobes cancel)
        let between: f64 = (0..rp.len() - 1)
            .map(|j| {
                let chord = sub3(rp[j + 1], rp[j]);
                let off = sub3(at(0.5 * (t[j] + t[j + 1])), rp[j]);
                2.0 / 3.0 * dot3(cross3(chord, off), normal)
            })
            .sum::<f64>()
            .abs();
        let k = if target > 0.0 { (between / target).sqrt().ceil().clamp(1.0, SMOOTH_RUN_DENSITY as f64) as usize } else { 1 };
        for j in 0..rp.len() - 1 {
            extra[idx[j]] = (1..k).map(|i| at(t[j] + (t[j + 1] - t[j]) * i as f64 / k as f64)).collect();
        }
    }
    let mut out = Vec::with_capacity(pts.len() * 2);
    for (i, p) in pts.iter().enumerate() {
        out.push(*p);
        out.extend(extra[i].iter().copied());
    }
    out
}

/// Most points per sample step along a planar CAD loop's smooth runs ([`densify_smooth_runs`]).
pub(crate) const SMOOTH_RUN_DENSITY: usize = 16;

/// For each segment of a CAD input, the face it covers whole (all the face's
/// triangles and nothing else), if any: `None` throughout for a mesh.
pub(crate) fn whole_cad_faces(input: &Input, segments: &[SegmentSamples]) -> Vec<Option<usize>> {
    let Some(cad) = input.cad.as_ref() else { return vec![None; segments.len()] };
    let m = &input.mesh;
    let mut part_of_vertex = vec![u32::MAX; m.positions.len()];
    let mut triangles_of_part = vec![0usize; cad.faces.len()];
    for (t, tri) in m.triangles.iter().enumerate() {
        let p = m.part_of_triangle.get(t).copied().unwrap_or(0);
        if let Some(c) = triangles_of_part.get_mut(p as usize) {
            *c += 1;
        }
        for &v in tri {
            if let Some(x) = part_of_vertex.get_mut(v as usize) {
                *x = p;
            }
        }
    }
    segments
        .iter()
        .map(|seg| {
            let p = *part_of_vertex.get(*seg.source_vertex.first()? as usize)?;
            let whole = seg.source_vertex.iter().all(|&v| part_of_vertex.get(v as usize) == Some(&p))
                && triangles_of_part.get(p as usize) == Some(&seg.triangles.len());
            whole.then_some(p as usize).filter(|&f| f < cad.faces.len())
        })
        .collect()
}

/// Fits the planar segments of a pass (after its curved ones, whose ruling joins
/// they snap to), refusing a plane beyond the tolerance like any other piece.
pub(crate) fn fit_planes(input: &Input, segments: &[SegmentSamples], pass: &mut FitPass, tol: f64) -> Result<()> {
    let FitPass { joins, slots, lines, refused, failure, joined_sides, needed, .. } = pass;
    let holds = |ci: usize| needed[ci] > 0 && joined_sides[ci] == needed[ci];
    let whole_faces = whole_cad_faces(input, segments);
    for (si, seg) in segments.iter().enumerate() {
        if seg.planar {
            let snapped: Vec<RulingJoin> = joins[si]
                .iter()
                .filter(|(ci, _)| holds(*ci))
                .map(|(ci, j)| {
                    let (p, q) = lines[*ci].unwrap_or((j.p, j.q));
                    RulingJoin { p, q, ..j.clone() }
                })
                .collect();
            let snaps: Vec<&RulingJoin> = snapped.iter().collect();
            let planar = match fit_planar(seg, &snaps, whole_faces[si].and_then(|f| input.cad.as_ref().map(|c| c.faces[f].boundary.as_slice()))) {
                Ok(r) => r,
                Err(e) if is_refusal(&e) => {
                    let msg = format!("no plane could be fitted: {e}");
                    refused.push((si, f64::INFINITY, msg.clone()));
                    *failure = Some(Error::NotDevelopable {
                        tolerance: tol,
                        deviation: f64::INFINITY,
                        location: format!("{} around {}: {msg}", seg.name, place(seg, input.unit.short_name())),
                        unit: input.unit.short_name().into(),
                    });
                    continue;
                }
                Err(e) => return Err(e),
            };
            // a plane beyond the tolerance is refused like any other piece
            if let SegmentResult::Planar { deviation: (dev, _), .. } = &planar {
                if *dev > tol {
                    let why = format!("not developable within {tol:e}: its samples lie up to {dev:e} from their plane");
                    refused.push((si, *dev, why));
                    let worse = match &*failure {
                        Some(Error::NotDevelopable { deviation: d, .. }) => *dev > *d,
                        _ => true,
                    };
                    if worse {
                        *failure = Some(Error::NotDevelopable {
                            tolerance: tol,
                            deviation: *dev,
                            location: format!("{} around {}: a planar face's samples lie off its plane", seg.name, place(seg, input.unit.short_name())),
                            unit: input.unit.short_name().into(),
                        });
                    }
                    continue;
                }
            }
            slots[si] = Some(planar);
        }
    }
    Ok(())
}
