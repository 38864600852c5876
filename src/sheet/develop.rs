//! The development of neutral surfaces, and what is measured on it.
use super::{add, dot, norm, scale, sub, NeutralPiece, NeutralSurface, SheetSolid};
use crate::cad::CadModel;
use crate::develop::point_in_polygon;
use crate::develop::{connect, ConnectOptions, ConnectedPattern, DevelopOptions, Development, Join, PieceDevelopment, PlanarDevelopment, Region};
use crate::error::Result;
use crate::figures::{short, significant};
use crate::mesh::LengthUnit;
use crate::pattern::{Marking, MarkingKind};

fn seg_len(s: &[[f64; 2]; 2]) -> f64 {
    ((s[1][0] - s[0][0]).powi(2) + (s[1][1] - s[0][1]).powi(2)).sqrt()
}

/// One bend as measured on the development.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BendResult {
    /// solid occurrence index
    pub solid: usize,
    /// face ids of the inner and outer skin faces
    pub faces: [String; 2],
    /// inner radius `r` (model units)
    pub inner_radius: f64,
    /// bend angle `θ` (radians)
    pub angle: f64,
    /// bend angle in degrees
    pub angle_deg: f64,
    /// neutral radius `r + K·T` (of a cone: at mid-width)
    pub neutral_radius: f64,
    /// semi-angle of a conical bend (0 for a cylinder)
    pub semi_angle: f64,
    /// width of the developed bend strip: distance in the placed flat pattern between
    /// the images of the two end rulings (tangent lines), at mid-width; for a cone
    /// the length of the developed arc at mid-width (by 4096 chords)
    pub neutral_length: f64,
    /// the bend allowance `(r + K·T)·θ` from the model's radius and angle (of a cone,
    /// with the radius at mid-width)
    pub bend_allowance: f64,
    /// `|neutral_length − bend_allowance| / bend_allowance`
    pub rel_error: f64,
    /// "up" when the flanges rise towards the viewer of the pattern (the drawing
    /// shows the bend's concave side), "down" otherwise
    pub direction: &'static str,
    /// the text written along the bend's centre line, e.g. "UP 90° R2.4 K0.47"
    pub label: String,
    /// the centre line in the placed pattern: the developed ruling at the middle
    /// angle, one segment per stretch of material it crosses
    pub centre_line: Vec<[[f64; 2]; 2]>,
}

/// The stretches `(x₀, x₁)` of the ruling `θ = t` inside the region bounded by
/// `loops` (parameter plane `(θ, x)`): the crossings of the loops' edges with the
/// line, sorted and paired.
fn ruling_stretches(loops: &[Vec<[f64; 2]>], t: f64) -> Vec<(f64, f64)> {
    let mut xs: Vec<f64> = Vec::new();
    for l in loops {
        for i in 0..l.len() {
            let (p, q) = (l[i], l[(i + 1) % l.len()]);
            if (p[0] <= t) != (q[0] <= t) {
                xs.push(p[1] + (q[1] - p[1]) * (t - p[0]) / (q[0] - p[0]));
            }
        }
    }
    xs.sort_by(f64::total_cmp);
    xs.chunks_exact(2).map(|c| (c[0], c[1])).filter(|(a, b)| b > a).collect()
}

/// Flat length of one solid whose bends are all parallel.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FlatLength {
    /// solid occurrence index
    pub solid: usize,
    /// extent of the solid's developed pieces across the bend lines (measured on the pattern)
    pub flat_length: f64,
    /// lengths of the flats across the bend axis between their edges and tangent
    /// lines (measured on the 3D neutral flats)
    pub straight_lengths: Vec<f64>,
    /// sum of the straight lengths plus the bend allowances
    pub flat_length_formula: f64,
    /// `|flat_length − flat_length_formula| / flat_length_formula`
    pub rel_error: f64,
}

/// The development of the neutral surfaces of one or more sheet-metal solids.
#[derive(Clone, Debug)]
pub struct SheetDevelopment {
    /// the laid out pattern (pieces with their placements, joins, seams)
    pub connected: ConnectedPattern,
    /// per bend, in the order of the solids and their bends
    pub bends: Vec<BendResult>,
    /// per solid with bends about parallel axes
    pub flat_lengths: Vec<FlatLength>,
    /// what the layout noticed
    pub notes: Vec<String>,
}

impl SheetDevelopment {
    /// Develops the neutral surfaces `surfaces` (each with the solid it was built
    /// from) into one flat pattern; pieces are joined along their tangent lines, which
    /// become the pattern's bend lines.
    ///
    /// # Errors
    /// Errors of the development and layout ([`crate::develop`]).
    pub fn new(model: &CadModel, surfaces: &[(&SheetSolid, &NeutralSurface)], unit: LengthUnit) -> Result<Self> {
        let mut pieces: Vec<PieceDevelopment> = Vec::new();
        let mut joins: Vec<Join> = Vec::new();
        let mut index: Vec<Vec<usize>> = Vec::new();
        let mut notes = Vec::new();
        let mut labels: Vec<String> = Vec::new();
        for (sheet, ns) in surfaces {
            let tau = ns.layout_translations();
            let base = pieces.len();
            let mut idx = Vec::new();
            for (k, piece) in ns.pieces.iter().enumerate() {
                idx.push(pieces.len());
                match piece {
                    NeutralPiece::Flat(fi, pl) => {
                        let pl = pl.translated(&tau[k]);
                        let label = format!("solid {} flat {}", sheet.solid, model.faces[sheet.flats[*fi].face].id);
                        labels.push(label.clone());
                        pieces.push(PlanarDevelopment::new(pl.outline, pl.holes, 1e-9)?.with_normal(pl.normal).with_label(label).with_exact_arcs(true).into());
                    }
                    NeutralPiece::Bend(bi, cyl) => {
                        let cyl = cyl.translated(&tau[k]);
                        let label = format!("solid {} bend {}", sheet.solid, model.faces[sheet.bends[*bi].inner_face].id);
                        labels.push(label.clone());
                        let region = Region::polygon(cyl.loops[0].clone(), cyl.loops[1..].to_vec())?;
                        let opts = DevelopOptions { label, ..DevelopOptions::default() };
                        pieces.push(Development::new(cyl, region, opts)?.into());
                    }
                }
            }
            for j in &ns.joins {
                let Some(seg) = ns.join_segment(j, j.a) else { continue };
                let (p, q) = (add(seg[0], tau[j.a]), add(seg[1], tau[j.a]));
                if let Some(sb) = ns.join_segment(j, j.b) {
                    let mis = norm(sub(add(sb[0], tau[j.b]), p)).max(norm(sub(add(sb[1], tau[j.b]), q)));
                    if mis > 1e-9 * norm(sub(q, p)) {
                        notes.push(format!("solid {}: a join closing a cycle misses by {mis:.3e}; left open", sheet.solid));
                        continue;
                    }
                }
                joins.push(Join { a: base + j.a, b: base + j.b, p, q, marking: None });
            }
            index.push(idx);
        }
        // tangent lines are marked per bend below (zone edges), not per join
        let opts = ConnectOptions { unit, match_tol: 1e-9, mark_joins: false, ..ConnectOptions::default() };
        let mut connected = connect(pieces, &joins, &opts)?;
        // a join that cannot be made drops only itself: the part still unfolds, in
        // more than one piece, and the report says which pieces were left apart
        for (k, why) in &connected.dropped_joins {
            let j = &joins[*k];
            notes.push(format!("sheet-metal pattern: {} and {} could not be joined ({why}); laid out apart, the other joins stand", labels[j.a], labels[j.b]));
        }
        let mut bends = Vec::new();
        let mut flat_lengths = Vec::new();
        let mut marks: Vec<Marking> = Vec::new();
        for ((sheet, ns), idx) in surfaces.iter().zip(&index) {
            let mut dirs: Vec<[f64; 2]> = Vec::new();
            let mut allowance_sum = 0.0;
            for (k, piece) in ns.pieces.iter().enumerate() {
                let NeutralPiece::Bend(bi, cyl) = piece else { continue };
                let PieceDevelopment::Ruled(dev) = &connected.pieces[idx[k]] else { continue };
                let b = &sheet.bends[*bi];
                let (t0, t1) = cyl.theta;
                let Some((x0, x1)) = cyl.ruling_extent(t0) else { continue };
                let xm = 0.5 * (x0 + x1);
                let (p0, p1) = (dev.uv_of(t0, xm), dev.uv_of(t1, xm));
                let (sa, _) = cyl.semi_angle.sin_cos();
                let measured = if cyl.semi_angle == 0.0 {
                    // the developed strip between parallel tangent lines
                    ((p1[0] - p0[0]).powi(2) + (p1[1] - p0[1]).powi(2)).sqrt()
                } else {
                    // a cone's rulings converge: the length of the developed mid-width arc
                    let n = 4096;
                    (0..n)
                        .map(|i| {
                            let a = dev.uv_of(t0 + (t1 - t0) * i as f64 / n as f64, xm);
                            let b = dev.uv_of(t0 + (t1 - t0) * (i + 1) as f64 / n as f64, xm);
                            ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt()
                        })
                        .sum()
                };
                let (a0, a1) = (dev.uv_of(t0, x0), dev.uv_of(t0, x1));
                let l = ((a1[0] - a0[0]).powi(2) + (a1[1] - a0[1]).powi(2)).sqrt().max(1e-300);
                dirs.push([(a1[0] - a0[0]) / l, (a1[1] - a0[1]) / l]);
                let formula = (cyl.radius + xm * sa) * b.angle();
                allowance_sum += formula;
                // the development is seen from the side its normal points to, which
                // for a neutral bend is the convex one; a mirrored placement shows
                // the concave side, towards which the flanges rise
                let up = dev.placement().is_mirrored();
                let direction = if up { "up" } else { "down" };
                let label = format!(
                    "{} {}° R{} K{}",
                    direction.to_uppercase(),
                    short(b.angle().to_degrees(), 2),
                    significant(b.inner_radius, 4),
                    short(ns.k_factor, 3)
                );
                let tm = 0.5 * (t0 + t1);
                let centre_line: Vec<[[f64; 2]; 2]> = ruling_stretches(&cyl.loops, tm).into_iter().map(|(a, c)| [dev.uv_of(tm, a), dev.uv_of(tm, c)]).collect();
                let eps = 1e-9 * (t1 - t0);
                let mut zone: Vec<[[f64; 2]; 2]> = Vec::new();
                // zone edges where the bend meets another piece (a free end is the outline)
                let joined: Vec<f64> = ns
                    .joins
                    .iter()
                    .filter_map(|j| {
                        if j.a == k {
                            j.theta.0
                        } else if j.b == k {
                            j.theta.1
                        } else {
                            None
                        }
                    })
                    .collect();
                let at_end = |t: f64| joined.iter().any(|e| (e - t).abs() <= eps.max(1e-12));
                for (t, inside) in [(t0, t0 + eps), (t1, t1 - eps)].into_iter().filter(|(t, _)| at_end(*t)) {
                    zone.extend(ruling_stretches(&cyl.loops, inside).into_iter().map(|(a, c)| [dev.uv_of(t, a), dev.uv_of(t, c)]));
                }
                let kind = if up { MarkingKind::BendUp } else { MarkingKind::BendDown };
                let longest = centre_line.iter().enumerate().max_by(|a, b| seg_len(a.1).total_cmp(&seg_len(b.1))).map(|(i, _)| i);
                for (i, line) in centre_line.iter().enumerate() {
                    let text = if Some(i) == longest { label.clone() } else { String::new() };
                    marks.push(Marking { kind, line: *line, text });
                }
                marks.extend(zone.into_iter().map(|line| Marking { kind: MarkingKind::BendZone, line, text: String::new() }));
                bends.push(BendResult {
                    solid: sheet.solid,
                    faces: [model.faces[b.inner_face].id.clone(), model.faces[b.outer_face].id.clone()],
                    inner_radius: b.inner_radius,
                    angle: b.angle(),
                    angle_deg: b.angle().to_degrees(),
                    neutral_radius: cyl.radius + xm * sa,
                    semi_angle: cyl.semi_angle,
                    neutral_length: measured,
                    bend_allowance: formula,
                    rel_error: (measured - formula).abs() / formula.abs().max(1e-300),
                    direction,
                    label,
                    centre_line,
                });
            }
            let Some(d) = dirs.first().copied() else { continue };
            if sheet.bends.iter().any(|b| b.semi_angle != 0.0) {
                notes.push(format!("solid {}: conical bends; no flat length", sheet.solid));
                continue;
            }
            if dirs.iter().any(|e| (d[0] * e[1] - d[1] * e[0]).abs() > 1e-9) {
                notes.push(format!("solid {}: bends are not parallel; no flat length", sheet.solid));
                continue;
            }
            // across the bend lines in the pattern
            let m = [-d[1], d[0]];
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for &pi in idx {
                for p in connected.pieces[pi].flat_piece().outline {
                    let s = m[0] * p[0] + m[1] * p[1];
                    lo = lo.min(s);
                    hi = hi.max(s);
                }
            }
            // the flats across the bend axis, in 3D
            let axis = sheet.bends[0].axis;
            let mut straight = Vec::new();
            for piece in &ns.pieces {
                let NeutralPiece::Flat(_, pl) = piece else { continue };
                let s = super::cross(pl.normal, axis);
                let s = scale(s, 1.0 / norm(s).max(1e-300));
                let (a, b) = pl.outline.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(dot(p, s)), b.max(dot(p, s))));
                straight.push(b - a);
            }
            let formula = straight.iter().sum::<f64>() + allowance_sum;
            let measured = hi - lo;
            flat_lengths.push(FlatLength {
                solid: sheet.solid,
                flat_length: measured,
                straight_lengths: straight,
                flat_length_formula: formula,
                rel_error: (measured - formula).abs() / formula.max(1e-300),
            });
        }
        // each marking on the pattern piece it lies on
        for m in marks {
            let mid = [0.5 * (m.line[0][0] + m.line[1][0]), 0.5 * (m.line[0][1] + m.line[1][1])];
            let pieces = &mut connected.pattern.pieces;
            let k = pieces.iter().position(|p| point_in_polygon(&p.outline, mid)).unwrap_or(0);
            if let Some(p) = pieces.get_mut(k) {
                p.markings.push(m);
            }
        }
        Ok(Self { connected, bends, flat_lengths, notes })
    }
}
