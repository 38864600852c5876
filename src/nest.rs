//! Nesting: a flat pattern's pieces laid out for cutting.
//!
//! The developments place their pieces side by side along +u, which for a model of
//! many faces is one long row (74 pieces on a 99 × 21 in canvas). [`nest`] moves each
//! piece by a rigid motion into a compact packing, labels it with a short `P<n>` and
//! collects what the writers draw besides ([`Annotations`]): a legend of the long
//! descriptions, each piece's overall dimensions and, with stock sheets, their frames.
//!
//! * **Packing**: skyline (bottom-left) packing of the pieces' bounding boxes, tallest
//!   first, with a gap between boxes ([`NestOptions::gap`], by default 2 % of the
//!   largest piece dimension and at least 1 mm) in which the dimension lines sit.
//!   Without a sheet the strip's width is chosen among a few multiples of the square
//!   root of the boxes' total area, keeping the one whose layout fits the smallest
//!   square (so the result is roughly square, not one row); pieces are not turned.
//!   With a sheet `W × H` the pieces fill sheet 1, then sheet 2, … (first fit: each
//!   piece goes on the first sheet it fits on), turned by 90° where that places it
//!   lower; the sheets are drawn side by side, each with its frame.
//! * **Rigid motions only**: a translation and a quarter turn counter-clockwise,
//!   never a mirror, since a bend's UP/DOWN depends on the side of the sheet shown.
//!   The quarter turn `(x, y) → (−y, x)` and the translations are exact or rounded
//!   once per coordinate, so circles stay circles to rounding ([`crate::arcs`] finds
//!   them again) and areas stay the same.
//! * **Quantities**: pieces congruent by a proper rigid motion ([`congruence_groups`])
//!   share a label; the legend says how many there are. All copies stay drawn.
//!
//! A single piece without a sheet stays where it is.
use crate::error::{Error, Result};
use crate::geom::dist2;
use crate::mesh::LengthUnit;
use crate::pattern::{Annotations, FlatPattern, FlatPiece, LegendEntry};
use std::path::PathBuf;

/// How to nest.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NestOptions {
    /// stock sheet width and height (model units); `None`: one roughly square layout
    pub sheet: Option<[f64; 2]>,
    /// the gap between pieces (model units); `None`: 2 % of the largest piece
    /// dimension, at least 1 mm ([`default_gap`])
    pub gap: Option<f64>,
}

/// Where one piece went: the motion `p → R·p + offset` that took it from the
/// development to the layout (`R` the rotation by `rotation_deg` about the origin).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Placement {
    /// the piece's index in the pattern
    pub piece: usize,
    /// its short label (`P3`), shared by identical pieces
    pub label: String,
    /// its kind: index of its congruence group (0 for `P1`)
    pub group: usize,
    /// how many pieces share the label
    pub quantity: usize,
    /// the sheet it is on (0 for the first), `None` without sheets
    pub sheet: Option<usize>,
    /// 0 or 90 (counter-clockwise)
    pub rotation_deg: f64,
    /// the translation after the rotation (model units)
    pub offset: [f64; 2],
    /// lower corner of its bounding box after the motion (model units)
    pub lo: [f64; 2],
    /// width of its bounding box as placed
    pub width: f64,
    /// height of its bounding box as placed
    pub height: f64,
}

/// The layout as `report.json` lists it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LayoutReport {
    /// the stock sheet `[W, H]`, or `None`
    pub sheet: Option<[f64; 2]>,
    /// number of sheets used (0 without sheets)
    pub sheets: usize,
    /// the gap kept between pieces
    pub gap: f64,
    /// width and height of the whole layout's pieces (model units)
    pub extent: [f64; 2],
    /// each piece's placement, in the pattern's order
    pub pieces: Vec<Placement>,
    /// one line per kind of piece
    pub legend: Vec<LegendEntry>,
}

/// A nested pattern: the pieces moved and relabelled, with what the writers draw
/// besides them and where each piece went.
#[derive(Clone, Debug)]
pub struct Nested {
    /// the pieces at their places, labelled `P<n>`
    pub pattern: FlatPattern,
    /// legend, dimensions and sheet frames for the writers
    pub annotations: Annotations,
    /// per piece (pattern order), where it went
    pub placements: Vec<Placement>,
    /// the sheet size nested into, if any
    pub sheet: Option<[f64; 2]>,
}

impl Nested {
    /// The layout for `report.json`.
    pub fn report(&self) -> LayoutReport {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in &self.placements {
            lo = [lo[0].min(p.lo[0]), lo[1].min(p.lo[1])];
            hi = [hi[0].max(p.lo[0] + p.width), hi[1].max(p.lo[1] + p.height)];
        }
        let extent = if self.placements.is_empty() { [0.0, 0.0] } else { [hi[0] - lo[0], hi[1] - lo[1]] };
        LayoutReport {
            sheet: self.sheet,
            sheets: self.annotations.sheets.len(),
            gap: self.annotations.gap,
            extent,
            pieces: self.placements.clone(),
            legend: self.annotations.legend.clone(),
        }
    }
}

/// Parses a `--sheet` size `WxH` (`1000x2000`, `48X96`, `1000×2000`) into `[W, H]`.
///
/// # Errors
/// A message when it is not two positive finite numbers joined by `x`.
pub fn parse_sheet_size(s: &str) -> std::result::Result<[f64; 2], String> {
    let t = s.trim().replace(['X', '×', '*'], "x");
    let mut parts = t.split('x');
    let (Some(a), Some(b), None) = (parts.next(), parts.next(), parts.next()) else {
        return Err(format!("sheet size '{s}' is not WIDTHxHEIGHT (e.g. 1000x2000, in the model's units)"));
    };
    let num = |v: &str| v.trim().parse::<f64>().ok().filter(|x| x.is_finite() && *x > 0.0);
    match (num(a), num(b)) {
        (Some(w), Some(h)) => Ok([w, h]),
        _ => Err(format!("sheet size '{s}': width and height must be positive numbers (e.g. 1000x2000)")),
    }
}

/// The default gap between pieces: 2 % of the largest piece dimension `largest`, at
/// least 1 mm in `unit` (room for a cutting head and for the dimension lines); for a
/// pattern without a physical unit 2 % alone (1 when that is 0).
pub fn default_gap(largest: f64, unit: LengthUnit) -> f64 {
    // (an inch is 0.04 in: 1.016 mm)
    let floor = match unit {
        LengthUnit::Inch => 0.04,
        LengthUnit::Foot => 0.04 / 12.0,
        u => u.millimetres().map_or(0.0, |mm| 1.0 / mm),
    };
    let g = (0.02 * largest).max(floor);
    if g > 0.0 && g.is_finite() {
        g
    } else {
        1.0
    }
}

/// `piece` moved by the rigid motion `p → R·p + t`, `R` the rotation by
/// `quarter_turns` × 90° counter-clockwise: outline, holes, bend lines and markings
/// together (a marking's text follows its line). Orientation is kept (a proper
/// motion), so outlines stay counter-clockwise and holes clockwise.
pub fn move_piece(piece: &FlatPiece, quarter_turns: u8, t: [f64; 2]) -> FlatPiece {
    let f = |p: [f64; 2]| {
        // exact: a quarter turn only swaps and negates
        let r = match quarter_turns % 4 {
            0 => p,
            1 => [-p[1], p[0]],
            2 => [-p[0], -p[1]],
            _ => [p[1], -p[0]],
        };
        [r[0] + t[0], r[1] + t[1]]
    };
    let ring = |r: &Vec<[f64; 2]>| r.iter().map(|p| f(*p)).collect::<Vec<_>>();
    let mut out = piece.clone();
    out.outline = ring(&piece.outline);
    out.holes = piece.holes.iter().map(ring).collect();
    out.bend_lines = piece.bend_lines.iter().map(|b| [f(b[0]), f(b[1])]).collect();
    for m in &mut out.markings {
        m.line = [f(m.line[0]), f(m.line[1])];
    }
    out
}

/// The group of each piece: pieces congruent by a proper rigid motion (rotation and
/// translation, no mirror) share a group; groups are numbered in the order of their
/// first piece.
///
/// Two pieces are congruent when they have the same kind of loops (exact arcs or
/// not), the same numbers of outline points, holes (of the same sizes), bend lines
/// and markings, areas and perimeters within 1e-6 relative, and one rigid motion
/// maps the outline's points onto the other's in cyclic order, each hole onto a
/// hole, each bend line and each marking (of the same kind and text) onto one,
/// all within 1e-6 of the piece's size. The outline in cyclic order (not its sorted
/// edge lengths) is what tells a mirror image apart: mirrored, the edges come in the
/// reverse order. Pieces sampled differently are not grouped (a safe miss).
pub fn congruence_groups(pieces: &[FlatPiece]) -> Vec<usize> {
    let mut group = vec![usize::MAX; pieces.len()];
    let mut reps: Vec<usize> = Vec::new();
    let sig: Vec<Signature> = pieces.iter().map(Signature::of).collect();
    for i in 0..pieces.len() {
        let found = reps.iter().position(|&r| sig[r].matches(&sig[i]) && congruent(&pieces[r], &pieces[i], sig[r].tol.max(sig[i].tol)));
        group[i] = match found {
            Some(g) => g,
            None => {
                reps.push(i);
                reps.len() - 1
            }
        };
    }
    group
}

/// What two congruent pieces must share, cheap to compare.
struct Signature {
    arcs: bool,
    n_outline: usize,
    holes: Vec<usize>,
    n_bends: usize,
    n_markings: usize,
    area: f64,
    perimeter: f64,
    /// 1e-6 of the bounding box's diagonal
    tol: f64,
}

impl Signature {
    fn of(p: &FlatPiece) -> Self {
        let mut holes: Vec<usize> = p.holes.iter().map(Vec::len).collect();
        holes.sort_unstable();
        let tol = p.bbox().map_or(0.0, |(lo, hi)| 1e-6 * (hi[0] - lo[0]).hypot(hi[1] - lo[1]));
        Signature {
            arcs: p.exact_arcs,
            n_outline: p.outline.len(),
            holes,
            n_bends: p.bend_lines.len(),
            n_markings: p.markings.len(),
            area: p.area(),
            perimeter: p.perimeter(),
            tol,
        }
    }
    fn matches(&self, o: &Signature) -> bool {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * a.abs().max(b.abs());
        self.arcs == o.arcs
            && self.n_outline == o.n_outline
            && self.n_outline >= 3
            && self.holes == o.holes
            && self.n_bends == o.n_bends
            && self.n_markings == o.n_markings
            && close(self.area, o.area)
            && close(self.perimeter, o.perimeter)
            && self.tol > 0.0
            && o.tol > 0.0
    }
}

/// A rotation by angle `(c, s) = (cos, sin)` about `ca` then a move to `cb`.
#[derive(Clone, Copy)]
struct Motion {
    c: f64,
    s: f64,
    ca: [f64; 2],
    cb: [f64; 2],
}

impl Motion {
    fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (x, y) = (p[0] - self.ca[0], p[1] - self.ca[1]);
        [self.c * x - self.s * y + self.cb[0], self.s * x + self.c * y + self.cb[1]]
    }
}

fn mean(p: &[[f64; 2]]) -> [f64; 2] {
    let n = p.len().max(1) as f64;
    let s = p.iter().fold([0.0, 0.0], |s, q| [s[0] + q[0], s[1] + q[1]]);
    [s[0] / n, s[1] / n]
}

/// Whether a proper rigid motion maps all of `a` onto `b` within `tol`
/// (see [`congruence_groups`]).
fn congruent(a: &FlatPiece, b: &FlatPiece, tol: f64) -> bool {
    let n = a.outline.len();
    if n < 3 || b.outline.len() != n {
        return false;
    }
    let (ca, cb) = (mean(&a.outline), mean(&b.outline));
    let e0 = dist2(a.outline[0], a.outline[1]);
    for shift in 0..n {
        let bj = |i: usize| b.outline[(i + shift) % n];
        if (dist2(bj(0), bj(1)) - e0).abs() > 2.0 * tol {
            continue;
        }
        // the best rotation for this correspondence (2-D Kabsch): the angle of
        // Σ (a_i − ca)·(b_i − cb) as a complex product
        let (mut sc, mut ss) = (0.0, 0.0);
        for i in 0..n {
            let (u, v) = (a.outline[i], bj(i));
            let (ux, uy, vx, vy) = (u[0] - ca[0], u[1] - ca[1], v[0] - cb[0], v[1] - cb[1]);
            sc += ux * vx + uy * vy;
            ss += ux * vy - uy * vx;
        }
        let norm = sc.hypot(ss);
        if !(norm > 0.0) {
            continue;
        }
        let m = Motion { c: sc / norm, s: ss / norm, ca, cb };
        if (0..n).all(|i| dist2(m.apply(a.outline[i]), bj(i)) <= tol) && rest_matches(a, b, &m, tol) {
            return true;
        }
    }
    false
}

/// Whether `m` maps `a`'s holes, bend lines and markings onto `b`'s (each used once).
fn rest_matches(a: &FlatPiece, b: &FlatPiece, m: &Motion, tol: f64) -> bool {
    let mut used = vec![false; b.holes.len()];
    for h in &a.holes {
        let Some(first) = h.first() else { continue };
        let p0 = m.apply(*first);
        let found = b.holes.iter().enumerate().position(|(j, g)| {
            if used[j] || g.len() != h.len() {
                return false;
            }
            // the hole's own cyclic shift: the point nearest the image of its first point
            let Some(k) = (0..g.len()).find(|&k| dist2(g[k], p0) <= tol) else { return false };
            (0..h.len()).all(|i| dist2(m.apply(h[i]), g[(i + k) % g.len()]) <= tol)
        });
        match found {
            Some(j) => used[j] = true,
            None => return false,
        }
    }
    let same_line = |p: [[f64; 2]; 2], q: [[f64; 2]; 2]| {
        let (p0, p1) = (m.apply(p[0]), m.apply(p[1]));
        (dist2(p0, q[0]) <= tol && dist2(p1, q[1]) <= tol) || (dist2(p0, q[1]) <= tol && dist2(p1, q[0]) <= tol)
    };
    let mut used = vec![false; b.bend_lines.len()];
    for l in &a.bend_lines {
        match (0..b.bend_lines.len()).find(|&j| !used[j] && same_line(*l, b.bend_lines[j])) {
            Some(j) => used[j] = true,
            None => return false,
        }
    }
    let mut used = vec![false; b.markings.len()];
    for mk in &a.markings {
        let hit = (0..b.markings.len()).find(|&j| {
            let o = &b.markings[j];
            !used[j] && o.kind == mk.kind && o.text == mk.text && same_line(mk.line, o.line)
        });
        match hit {
            Some(j) => used[j] = true,
            None => return false,
        }
    }
    true
}

/// A skyline: the top of what is packed so far, as segments `(x, y, width)` covering
/// the strip from 0 to its width, left to right.
struct Skyline {
    segs: Vec<[f64; 3]>,
    width: f64,
}

impl Skyline {
    fn new(width: f64) -> Self {
        Skyline { segs: vec![[0.0, 0.0, width]], width }
    }
    /// The bottom-left place for a box `w × h` (gap included): the lowest position,
    /// leftmost among equals, whose top stays within `max_top`; `None` when it fits
    /// nowhere.
    fn find(&self, w: f64, h: f64, max_top: f64) -> Option<[f64; 2]> {
        let eps = 1e-9 * self.width.max(w);
        let mut best: Option<[f64; 2]> = None;
        for i in 0..self.segs.len() {
            let x = self.segs[i][0];
            if x + w > self.width + eps {
                break;
            }
            let y = self.segs[i..].iter().take_while(|s| s[0] < x + w - eps).map(|s| s[1]).fold(f64::NEG_INFINITY, f64::max);
            if y + h > max_top + eps {
                continue;
            }
            if best.is_none_or(|b| y < b[1] - eps) {
                best = Some([x, y]);
            }
        }
        best
    }
    /// Puts a box `w × h` at `at` (a place from [`Skyline::find`]).
    fn place(&mut self, at: [f64; 2], w: f64, h: f64) {
        let (x0, x1, top) = (at[0], at[0] + w, at[1] + h);
        let mut out: Vec<[f64; 3]> = Vec::with_capacity(self.segs.len() + 2);
        for s in &self.segs {
            let (a, b) = (s[0], s[0] + s[2]);
            if b <= x0 || a >= x1 {
                out.push(*s);
                continue;
            }
            if a < x0 {
                out.push([a, s[1], x0 - a]);
            }
            if b > x1 {
                out.push([x1, s[1], b - x1]);
            }
        }
        out.push([x0, top, x1.min(self.width) - x0]);
        out.sort_by(|p, q| p[0].total_cmp(&q[0]));
        // neighbours of one height are one segment
        let mut merged: Vec<[f64; 3]> = Vec::with_capacity(out.len());
        for s in out.into_iter().filter(|s| s[2] > 0.0) {
            match merged.last_mut() {
                Some(l) if l[1] == s[1] => l[2] = s[0] + s[2] - l[0],
                _ => merged.push(s),
            }
        }
        self.segs = merged;
    }
}

/// One piece to pack: its index and its box before any turn.
#[derive(Clone, Copy)]
struct Item {
    piece: usize,
    lo: [f64; 2],
    w: f64,
    h: f64,
}

/// Packs `items` (in order) into one strip of `width` (boxes padded by `gap`),
/// unturned: each item's lower corner. The layout's extent is returned too.
fn pack_strip(items: &[Item], width: f64, gap: f64) -> (Vec<[f64; 2]>, [f64; 2]) {
    let mut sky = Skyline::new(width + gap);
    let mut at = Vec::with_capacity(items.len());
    let mut ext = [0.0f64, 0.0f64];
    for it in items {
        let (w, h) = (it.w + gap, it.h + gap);
        // an unbounded strip: every box fits somewhere (the strip is at least as wide as the widest)
        let p = sky.find(w, h, f64::INFINITY).unwrap_or([0.0, sky.segs.iter().map(|s| s[1]).fold(0.0, f64::max)]);
        sky.place(p, w, h);
        ext = [ext[0].max(p[0] + it.w), ext[1].max(p[1] + it.h)];
        at.push(p);
    }
    (at, ext)
}

/// Nests `pattern`: each piece moved by a rigid motion into a compact packing (see
/// the module documentation), labelled `P<n>` (identical pieces share a label), with
/// the legend, dimensions and sheet frames the writers draw and each piece's
/// placement. A pattern of one piece without a sheet is left where it is.
///
/// # Errors
/// [`Error::NonFinite`] for a NaN or infinite coordinate; [`Error::Input`] (on
/// `--sheet`, bad input) for a sheet size that is not positive and finite, or a
/// piece that does not fit on the sheet either way round, naming the piece and both
/// sizes.
pub fn nest(pattern: &FlatPattern, opts: &NestOptions) -> Result<Nested> {
    crate::io::svg::check_finite(pattern)?;
    let unit = pattern.unit;
    let sheet_err = |reason: String| Error::Input { path: PathBuf::from("--sheet"), reason };
    if let Some([w, h]) = opts.sheet {
        if !(w > 0.0 && h > 0.0 && w.is_finite() && h.is_finite()) {
            return Err(sheet_err(format!("sheet size {w} x {h}: width and height must be positive")));
        }
    }
    let n = pattern.pieces.len();
    // short labels: one per kind, numbered in the order of the kinds' first pieces
    let group = congruence_groups(&pattern.pieces);
    let n_groups = group.iter().copied().max().map_or(0, |g| g + 1);
    let mut quantity = vec![0usize; n_groups];
    for &g in &group {
        quantity[g] += 1;
    }
    let label = |i: usize| format!("P{}", group[i] + 1);
    let boxes: Vec<Option<([f64; 2], [f64; 2])>> = pattern.pieces.iter().map(FlatPiece::bbox).collect();
    let largest = boxes.iter().flatten().map(|(lo, hi)| (hi[0] - lo[0]).max(hi[1] - lo[1])).fold(0.0, f64::max);
    let gap = opts.gap.filter(|g| *g > 0.0 && g.is_finite()).unwrap_or_else(|| default_gap(largest, unit));

    // (quarter turns, translation, sheet) per piece
    let mut motion: Vec<(u8, [f64; 2], Option<usize>)> = vec![(0, [0.0, 0.0], None); n];
    let mut items: Vec<Item> =
        boxes.iter().enumerate().filter_map(|(i, b)| b.map(|(lo, hi)| Item { piece: i, lo, w: hi[0] - lo[0], h: hi[1] - lo[1] })).collect();
    // tallest first (then widest): the skyline stays flat
    items.sort_by(|a, b| b.h.total_cmp(&a.h).then(b.w.total_cmp(&a.w)).then(a.piece.cmp(&b.piece)));
    let mut frames: Vec<[[f64; 2]; 2]> = Vec::new();
    match opts.sheet {
        None if items.len() <= 1 => {}
        None => {
            // the strip's width: the candidate whose layout fits the smallest square
            let area: f64 = items.iter().map(|it| (it.w + gap) * (it.h + gap)).sum();
            let widest = items.iter().map(|it| it.w).fold(0.0, f64::max);
            let origin = items.iter().fold([f64::INFINITY; 2], |o, it| [o[0].min(it.lo[0]), o[1].min(it.lo[1])]);
            let mut best: Option<(f64, f64, Vec<[f64; 2]>)> = None;
            for f in [0.7, 0.85, 1.0, 1.15, 1.3, 1.5, 1.75, 2.0, 2.5] {
                let width = (f * area.sqrt() - gap).max(widest);
                let (at, ext) = pack_strip(&items, width, gap);
                let (side, a) = (ext[0].max(ext[1]), ext[0] * ext[1]);
                if best.as_ref().is_none_or(|b| side < b.0 * (1.0 - 1e-9) || (side <= b.0 * (1.0 + 1e-9) && a < b.1)) {
                    best = Some((side, a, at));
                }
            }
            if let Some((_, _, at)) = best {
                for (it, p) in items.iter().zip(at) {
                    motion[it.piece] = (0, [origin[0] + p[0] - it.lo[0], origin[1] + p[1] - it.lo[1]], None);
                }
            }
        }
        Some([sw, sh]) => {
            for it in &items {
                let fits = |w: f64, h: f64| w <= sw * (1.0 + 1e-12) && h <= sh * (1.0 + 1e-12);
                if !fits(it.w, it.h) && !fits(it.h, it.w) {
                    // the description as far as it stays readable in one message
                    let long = &pattern.pieces[it.piece].label;
                    let desc = if long.chars().count() > 60 { format!("{}…", long.chars().take(59).collect::<String>()) } else { long.clone() };
                    let u = crate::pattern::unit_name(unit);
                    return Err(sheet_err(format!(
                        "piece {}{} is {} × {} {u}, larger than the sheet {} × {} {u} either way round",
                        label(it.piece),
                        if desc.is_empty() { String::new() } else { format!(" ({desc})") },
                        crate::figures::dimension(it.w),
                        crate::figures::dimension(it.h),
                        crate::figures::dimension(sw),
                        crate::figures::dimension(sh),
                    )));
                }
            }
            // the sheets side by side, a tenth of a sheet's width apart
            let pitch = sw + (0.1 * sw).max(4.0 * gap);
            let mut skies: Vec<Skyline> = Vec::new();
            for it in &items {
                let turns: &[u8] = if it.w == it.h { &[0] } else { &[0, 1] };
                let mut placed = None;
                for s in 0..=skies.len() {
                    if s == skies.len() {
                        skies.push(Skyline::new(sw + gap));
                    }
                    // the lower place of the two ways round, unturned among equals
                    let mut best: Option<(u8, [f64; 2])> = None;
                    for &q in turns {
                        let (w, h) = if q == 0 { (it.w, it.h) } else { (it.h, it.w) };
                        if let Some(p) = skies[s].find(w + gap, h + gap, sh + gap) {
                            if best.is_none_or(|(_, b)| p[1] < b[1] - 1e-9 * sh) {
                                best = Some((q, p));
                            }
                        }
                    }
                    if let Some((q, p)) = best {
                        placed = Some((s, q, p));
                        break;
                    }
                }
                // an empty sheet takes every piece that fits it (checked above)
                let Some((s, q, p)) = placed else {
                    return Err(sheet_err(format!("piece {} could not be placed on a sheet", label(it.piece))));
                };
                let (w, h) = if q == 0 { (it.w, it.h) } else { (it.h, it.w) };
                skies[s].place(p, w + gap, h + gap);
                // the turned box's lower corner: (x, y) → (−y, x) maps lo to (−hi_y, lo_x)
                let turned_lo = if q == 0 { it.lo } else { [-(it.lo[1] + it.h), it.lo[0]] };
                motion[it.piece] = (q, [s as f64 * pitch + p[0] - turned_lo[0], p[1] - turned_lo[1]], Some(s));
            }
            frames = (0..skies.len()).map(|s| [[s as f64 * pitch, 0.0], [s as f64 * pitch + sw, sh]]).collect();
        }
    }

    let mut pieces = Vec::with_capacity(n);
    let mut placements = Vec::with_capacity(n);
    for (i, piece) in pattern.pieces.iter().enumerate() {
        let (q, t, sheet) = motion[i];
        let mut moved = if q == 0 && t == [0.0, 0.0] { piece.clone() } else { move_piece(piece, q, t) };
        moved.label = label(i);
        let (lo, w, h) = moved.bbox().map_or(([0.0, 0.0], 0.0, 0.0), |(lo, hi)| (lo, hi[0] - lo[0], hi[1] - lo[1]));
        placements.push(Placement {
            piece: i,
            label: label(i),
            group: group[i],
            quantity: quantity[group[i]],
            sheet,
            rotation_deg: 90.0 * f64::from(q),
            offset: t,
            lo,
            width: w,
            height: h,
        });
        pieces.push(moved);
    }
    // the legend: per kind its pieces' distinct long descriptions
    let mut legend: Vec<LegendEntry> = Vec::with_capacity(n_groups);
    for g in 0..n_groups {
        let members: Vec<usize> = (0..n).filter(|&i| group[i] == g).collect();
        let mut names: Vec<&str> = Vec::new();
        for &i in &members {
            let l = pattern.pieces[i].label.as_str();
            if !l.is_empty() && !names.contains(&l) {
                names.push(l);
            }
        }
        // a long list of copies' names would make the legend line unreadable
        let description = if names.len() > 4 { format!("{} (+{} more)", names[..3].join(", "), names.len() - 3) } else { names.join(", ") };
        let first = members.first().map(|&i| &placements[i]);
        legend.push(LegendEntry {
            label: format!("P{}", g + 1),
            quantity: members.len(),
            description,
            size: first.map_or([0.0, 0.0], |p| [p.width, p.height]),
        });
    }
    let annotations = Annotations { legend, dimensions: n > 0, gap, sheets: frames };
    Ok(Nested { pattern: FlatPattern { pieces, unit }, annotations, placements, sheet: opts.sheet })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pattern::{Marking, MarkingKind};

    fn rect(w: f64, h: f64, at: [f64; 2], label: &str) -> FlatPiece {
        let [x, y] = at;
        FlatPiece { outline: vec![[x, y], [x + w, y], [x + w, y + h], [x, y + h]], label: label.to_string(), ..Default::default() }
    }

    /// An L-shaped piece (no mirror symmetry) with a marking, at `at`.
    fn ell(at: [f64; 2], mirrored: bool) -> FlatPiece {
        let mut pts: Vec<[f64; 2]> = vec![[0.0, 0.0], [30.0, 0.0], [30.0, 10.0], [10.0, 10.0], [10.0, 25.0], [0.0, 25.0]];
        let mut line = [[5.0, 2.0], [5.0, 20.0]];
        if mirrored {
            for p in pts.iter_mut().chain(line.iter_mut()) {
                p[0] = -p[0];
            }
            pts.reverse(); // counter-clockwise again
        }
        let mut p = FlatPiece {
            outline: pts,
            markings: vec![Marking { kind: MarkingKind::BendUp, line, text: "UP 90° R2 K0.5".into() }],
            label: "ell".into(),
            ..Default::default()
        };
        p = move_piece(&p, 0, at);
        p
    }

    fn row(pieces: Vec<FlatPiece>) -> FlatPattern {
        FlatPattern { pieces, unit: LengthUnit::Millimetre }
    }

    fn boxes_disjoint(n: &Nested) {
        let g = n.annotations.gap;
        let b: Vec<([f64; 2], [f64; 2])> = n.pattern.pieces.iter().filter_map(FlatPiece::bbox).collect();
        for i in 0..b.len() {
            for j in i + 1..b.len() {
                let (p, q) = (b[i], b[j]);
                let apart = p.1[0] + 0.999 * g <= q.0[0] || q.1[0] + 0.999 * g <= p.0[0] || p.1[1] + 0.999 * g <= q.0[1] || q.1[1] + 0.999 * g <= p.0[1];
                assert!(apart, "boxes {i} {p:?} and {j} {q:?} closer than the gap {g}");
            }
        }
    }

    fn many() -> FlatPattern {
        // 30 rectangles of assorted sizes in one row, as the developments lay them out
        let mut x = 0.0;
        let mut pieces = Vec::new();
        for i in 0..30 {
            let (w, h) = (20.0 + (i * 37 % 50) as f64, 10.0 + (i * 17 % 40) as f64);
            pieces.push(rect(w, h, [x, 0.0], &format!("segment {i}")));
            x += w + 5.0;
        }
        row(pieces)
    }

    #[test]
    fn packing_is_compact_and_without_overlaps() -> Result<()> {
        let p = many();
        let n = nest(&p, &NestOptions::default())?;
        boxes_disjoint(&n);
        let r = n.report();
        assert!(r.extent[0] / r.extent[1] < 2.0 && r.extent[1] / r.extent[0] < 2.0, "{:?}", r.extent);
        // moved rigidly: the same areas and perimeters, the labels short
        for (a, b) in p.pieces.iter().zip(&n.pattern.pieces) {
            assert!((a.area() - b.area()).abs() <= 1e-12 * a.area());
            assert!((a.perimeter() - b.perimeter()).abs() <= 1e-12 * a.perimeter());
            assert!(b.label.starts_with('P'));
        }
        assert_eq!(n.annotations.legend.len(), n.annotations.legend.iter().map(|l| l.label.clone()).collect::<std::collections::BTreeSet<_>>().len());
        Ok(())
    }

    #[test]
    fn one_piece_stays_where_it_is() -> Result<()> {
        let p = row(vec![ell([3.0, 4.0], false)]);
        let n = nest(&p, &NestOptions::default())?;
        assert_eq!(n.pattern.pieces[0].outline, p.pieces[0].outline);
        assert_eq!(n.pattern.pieces[0].markings, p.pieces[0].markings);
        assert_eq!(n.pattern.pieces[0].label, "P1");
        assert_eq!(n.annotations.legend[0].text(LengthUnit::Millimetre), "P1 ×1: ell — 30.00 × 25.00 mm");
        Ok(())
    }

    #[test]
    fn sheets_are_filled_in_order_and_hold_their_pieces() -> Result<()> {
        let p = many();
        let sheet = [120.0, 90.0];
        let n = nest(&p, &NestOptions { sheet: Some(sheet), gap: None })?;
        boxes_disjoint(&n);
        assert!(n.annotations.sheets.len() >= 2, "{:?}", n.annotations.sheets);
        let eps = 1e-9;
        for (pl, piece) in n.placements.iter().zip(&n.pattern.pieces) {
            let s = pl.sheet.expect("on a sheet");
            let [lo, hi] = n.annotations.sheets[s];
            let (a, b) = piece.bbox().expect("bbox");
            assert!(a[0] >= lo[0] - eps && a[1] >= lo[1] - eps && b[0] <= hi[0] + eps && b[1] <= hi[1] + eps, "{pl:?} outside sheet {s}");
        }
        // every sheet used
        for s in 0..n.annotations.sheets.len() {
            assert!(n.placements.iter().any(|p| p.sheet == Some(s)));
        }
        Ok(())
    }

    #[test]
    fn a_piece_larger_than_the_sheet_is_refused() {
        let p = row(vec![rect(10.0, 10.0, [0.0, 0.0], "a"), rect(300.0, 20.0, [20.0, 0.0], "long strip")]);
        match nest(&p, &NestOptions { sheet: Some([100.0, 200.0]), gap: None }) {
            Err(e @ Error::Input { .. }) => {
                let m = e.to_string();
                assert!(m.contains("P2") && m.contains("long strip") && m.contains("300.0 × 20.00") && m.contains("100.0 × 200.0"), "{m}");
                assert_eq!(e.exit_code(), crate::error::EXIT_BAD_INPUT);
            }
            other => panic!("{other:?}"),
        }
        // turned, it fits
        assert!(nest(&p, &NestOptions { sheet: Some([30.0, 400.0]), gap: None }).is_ok());
    }

    #[test]
    fn a_turned_piece_keeps_its_geometry_and_arcs() -> Result<()> {
        // a square 40 × 10 with a round hole sampled as the STEP reader does
        let hole: Vec<[f64; 2]> = (0..96)
            .rev()
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / 96.0;
                [5.0 + 3.0 * a.cos(), 5.0 + 3.0 * a.sin()]
            })
            .collect();
        let mut piece = rect(40.0, 10.0, [0.0, 0.0], "plate");
        piece.holes = vec![hole];
        piece.exact_arcs = true;
        let moved = move_piece(&piece, 1, [12345.678, -9876.5]);
        assert!((moved.area() - piece.area()).abs() <= 1e-9 * piece.area());
        let (_, holes) = moved.contours();
        let c = holes[0].circle().expect("still a circle");
        assert!((c.radius - 3.0).abs() < 1e-9);
        // on a sheet 20 wide it must turn
        let p = row(vec![piece.clone(), rect(5.0, 5.0, [50.0, 0.0], "tab")]);
        let n = nest(&p, &NestOptions { sheet: Some([20.0, 100.0]), gap: None })?;
        assert_eq!(n.placements[0].rotation_deg, 90.0);
        let (_, holes) = n.pattern.pieces[0].contours();
        assert!(holes[0].circle().is_some());
        Ok(())
    }

    #[test]
    fn identical_pieces_share_a_label_and_mirrors_with_markings_do_not() -> Result<()> {
        let a = ell([0.0, 0.0], false);
        // the same piece turned by 30° and moved: congruent
        let (s, c) = (0.5f64, 0.75f64.sqrt());
        let mut b = a.clone();
        let f = |p: [f64; 2]| [c * p[0] - s * p[1] + 100.0, s * p[0] + c * p[1] + 7.0];
        b.outline = a.outline.iter().map(|p| f(*p)).collect();
        b.markings[0].line = [f(a.markings[0].line[0]), f(a.markings[0].line[1])];
        b.outline.rotate_left(2); // starting elsewhere on the loop
        b.label = "other".into();
        let m = ell([200.0, 0.0], true);
        let p = row(vec![a, rect(5.0, 5.0, [300.0, 0.0], "tab"), b, m]);
        assert_eq!(congruence_groups(&p.pieces), vec![0, 1, 0, 2]);
        let n = nest(&p, &NestOptions::default())?;
        let labels: Vec<&str> = n.pattern.pieces.iter().map(|p| p.label.as_str()).collect();
        assert_eq!(labels, vec!["P1", "P2", "P1", "P3"]);
        assert_eq!(n.annotations.legend[0].quantity, 2);
        assert!(n.annotations.legend[0].text(LengthUnit::Millimetre).starts_with("P1 ×2: ell, other — "));
        // a marking in another place: not the same piece
        let mut d = p.pieces[0].clone();
        d.markings[0].line[0][1] += 1.0;
        assert_ne!(congruence_groups(&[p.pieces[0].clone(), d]), vec![0, 0]);
        Ok(())
    }

    #[test]
    fn sheet_sizes_parse() {
        assert_eq!(parse_sheet_size("1000x2000"), Ok([1000.0, 2000.0]));
        assert_eq!(parse_sheet_size(" 48X96 "), Ok([48.0, 96.0]));
        assert_eq!(parse_sheet_size("1.5×2.5"), Ok([1.5, 2.5]));
        assert!(parse_sheet_size("1000").is_err());
        assert!(parse_sheet_size("0x10").is_err());
        assert!(parse_sheet_size("axb").is_err());
        assert!(parse_sheet_size("1x2x3").is_err());
    }
}
