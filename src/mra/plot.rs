//! A figure in the manner of the paper's figure 9: for each approximation level and for
//! the original, an oblique view of the surface between the two planes, the support
//! functions `f₀, f₁` and the curvature radii `f₀ + f₀'', f₁ + f₁''` over `φ ∈ [0, 2π]`.
//! Hand-written, self-contained SVG.
use super::cone_spline::ConeSpline;
use super::trig::SupportFunction;
use std::f64::consts::TAU;
use std::fmt::Write as _;

const PANEL_W: f64 = 300.0;
const PANEL_H: f64 = 200.0;
const PAD: f64 = 24.0;
const BOTTOM_COLOUR: &str = "#1f5fbf";
const TOP_COLOUR: &str = "#c0392b";

struct Row<'a> {
    title: String,
    f0: &'a dyn SupportFunction,
    f1: &'a dyn SupportFunction,
    /// breakpoints to draw rulings at (empty for the original)
    breaks: Vec<f64>,
    /// draw the curvature radii as steps (arc splines) or as curves
    steps: Option<(Vec<f64>, Vec<f64>)>,
}

/// Renders the figure: one row per approximation (in the given order, e.g. fine then
/// coarse) and a last row for the original surface given by the support functions
/// `f0` (contour on `z = 0`) and `f1` (on `z = H`, `H` taken from the first
/// approximation, else 1). Colours: blue for `z = 0`, red for `z = H`; approximations
/// solid, the original dashed in the graphs of every row.
pub fn figure9_svg(f0: &dyn SupportFunction, f1: &dyn SupportFunction, approximations: &[&ConeSpline]) -> String {
    let height = approximations.first().map_or(1.0, |c| c.height);
    let mut rows: Vec<Row> = approximations
        .iter()
        .map(|cs| {
            let n = cs.bottom.len();
            let radii = |s: &super::trig::TrigSpline| (0..n).map(|i| s.global(i)[0]).collect::<Vec<_>>();
            Row {
                title: format!("level {} ({} cones)", cs.level, n),
                f0: &cs.bottom as &dyn SupportFunction,
                f1: &cs.top as &dyn SupportFunction,
                breaks: (0..n).map(|i| cs.bottom.breakpoint(i)).collect(),
                steps: Some((radii(&cs.bottom), radii(&cs.top))),
            }
        })
        .collect();
    rows.push(Row { title: "original".into(), f0, f1, breaks: Vec::new(), steps: None });

    // common scales
    let samples = 720;
    let phis: Vec<f64> = (0..=samples).map(|i| TAU * i as f64 / samples as f64).collect();
    let (mut smin, mut smax, mut rmin, mut rmax) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, f64::NEG_INFINITY);
    let mut view = Bounds::default();
    for r in &rows {
        for &p in &phis {
            for f in [r.f0, r.f1] {
                let v = f.support(p);
                smin = smin.min(v);
                smax = smax.max(v);
                if r.steps.is_none() {
                    let c = f.curvature_radius(p);
                    if c.is_finite() {
                        rmin = rmin.min(c);
                        rmax = rmax.max(c);
                    }
                }
            }
            for (k, f) in [r.f0, r.f1].into_iter().enumerate() {
                let c = f.contour_point(p);
                view.add(project([c[0], c[1], k as f64 * height]));
            }
        }
        if let Some((a, b)) = &r.steps {
            for v in a.iter().chain(b) {
                rmin = rmin.min(*v);
                rmax = rmax.max(*v);
            }
        }
    }
    if !(rmax > rmin) {
        rmax = rmin + 1.0;
    }
    if !(smax > smin) {
        smax = smin + 1.0;
    }
    // 5 % headroom
    let (dr, ds) = (0.05 * (rmax - rmin), 0.05 * (smax - smin));
    let (rmin, rmax, smin, smax) = (rmin - dr, rmax + dr, smin - ds, smax + ds);

    let width = 3.0 * PANEL_W + 4.0 * PAD;
    let total_h = rows.len() as f64 * (PANEL_H + 2.0 * PAD) + PAD;
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{total_h}" viewBox="0 0 {width} {total_h}" font-family="sans-serif" font-size="11">"#
    );
    let _ = writeln!(out, r#"<rect x="0" y="0" width="{width}" height="{total_h}" fill="white"/>"#);
    let _ = writeln!(
        out,
        r#"<text x="{}" y="16" font-size="13">support functions (blue: z = 0, red: z = {height}; dashed: original) and curvature radii</text>"#,
        PAD
    );
    for (ri, r) in rows.iter().enumerate() {
        let y0 = PAD + ri as f64 * (PANEL_H + 2.0 * PAD) + PAD;
        let _ = writeln!(out, r#"<text x="{PAD}" y="{}" font-size="12">{}</text>"#, y0 - 6.0, r.title);
        // panel 1: oblique view
        let x0 = PAD;
        frame(&mut out, x0, y0);
        let map = |q: [f64; 2]| view.map_to_panel(q, x0, y0);
        let rulings: Vec<f64> = if r.breaks.is_empty() {
            (0..48).map(|i| TAU * i as f64 / 48.0).collect()
        } else {
            let n = r.breaks.len();
            let mut v = r.breaks.clone();
            // two thin rulings inside each piece
            for i in 0..n {
                let (a, b) = (r.breaks[i], if i + 1 < n { r.breaks[i + 1] } else { TAU });
                v.push(a + (b - a) / 3.0);
                v.push(a + 2.0 * (b - a) / 3.0);
            }
            v
        };
        for (k, &p) in rulings.iter().enumerate() {
            let (c0, c1) = (r.f0.contour_point(p), r.f1.contour_point(p));
            let (a, b) = (map(project([c0[0], c0[1], 0.0])), map(project([c1[0], c1[1], height])));
            let strong = !r.breaks.is_empty() && k < r.breaks.len();
            let _ = writeln!(
                out,
                r##"<line x1="{:.3}" y1="{:.3}" x2="{:.3}" y2="{:.3}" stroke="#555" stroke-width="{}"/>"##,
                a[0],
                a[1],
                b[0],
                b[1],
                if strong { 0.9 } else { 0.35 }
            );
        }
        for (k, (f, col)) in [(r.f0, BOTTOM_COLOUR), (r.f1, TOP_COLOUR)].into_iter().enumerate() {
            let pts: Vec<[f64; 2]> = phis
                .iter()
                .map(|&p| {
                    let c = f.contour_point(p);
                    map(project([c[0], c[1], k as f64 * height]))
                })
                .collect();
            polyline(&mut out, &pts, col, 1.4, false);
        }
        // panel 2: support functions
        let x1 = 2.0 * PAD + PANEL_W;
        frame(&mut out, x1, y0);
        axis_labels(&mut out, x1, y0, smin, smax, "support functions");
        let gmap = |p: f64, v: f64, lo: f64, hi: f64, xo: f64| [xo + PANEL_W * p / TAU, y0 + PANEL_H * (1.0 - (v - lo) / (hi - lo))];
        for (f, col) in [(f0, BOTTOM_COLOUR), (f1, TOP_COLOUR)] {
            let pts: Vec<[f64; 2]> = phis.iter().map(|&p| gmap(p, f.support(p), smin, smax, x1)).collect();
            polyline(&mut out, &pts, col, 0.8, r.steps.is_some());
        }
        if r.steps.is_some() {
            for (f, col) in [(r.f0, BOTTOM_COLOUR), (r.f1, TOP_COLOUR)] {
                let pts: Vec<[f64; 2]> = phis.iter().map(|&p| gmap(p, f.support(p), smin, smax, x1)).collect();
                polyline(&mut out, &pts, col, 1.3, false);
            }
        }
        // panel 3: curvature radii
        let x2 = 3.0 * PAD + 2.0 * PANEL_W;
        frame(&mut out, x2, y0);
        axis_labels(&mut out, x2, y0, rmin, rmax, "curvature radii");
        for (f, col) in [(f0, BOTTOM_COLOUR), (f1, TOP_COLOUR)] {
            let pts: Vec<[f64; 2]> = phis.iter().map(|&p| gmap(p, f.curvature_radius(p).clamp(rmin, rmax), rmin, rmax, x2)).collect();
            polyline(&mut out, &pts, col, 0.8, r.steps.is_some());
        }
        if let Some((a, b)) = &r.steps {
            let n = a.len();
            for (vals, col) in [(a, BOTTOM_COLOUR), (b, TOP_COLOUR)] {
                let mut pts = Vec::with_capacity(2 * n);
                for (i, v) in vals.iter().enumerate() {
                    pts.push(gmap(TAU * i as f64 / n as f64, *v, rmin, rmax, x2));
                    pts.push(gmap(TAU * (i + 1) as f64 / n as f64, *v, rmin, rmax, x2));
                }
                polyline(&mut out, &pts, col, 1.3, false);
            }
        }
    }
    out.push_str("</svg>\n");
    out
}

/// Oblique parallel view: rotate by 30° about z, tilt so that z stays vertical.
fn project(p: [f64; 3]) -> [f64; 2] {
    let (a, b) = (30f64.to_radians(), 20f64.to_radians());
    let u = p[0] * a.cos() + p[1] * a.sin();
    let v = -p[0] * a.sin() + p[1] * a.cos();
    [u, p[2] * b.cos() + v * b.sin()]
}

#[derive(Clone, Copy, Debug)]
struct Bounds {
    lo: [f64; 2],
    hi: [f64; 2],
}

impl Default for Bounds {
    fn default() -> Self {
        Self { lo: [f64::INFINITY; 2], hi: [f64::NEG_INFINITY; 2] }
    }
}

impl Bounds {
    fn add(&mut self, p: [f64; 2]) {
        if p[0].is_finite() && p[1].is_finite() {
            for k in 0..2 {
                self.lo[k] = self.lo[k].min(p[k]);
                self.hi[k] = self.hi[k].max(p[k]);
            }
        }
    }
    fn map_to_panel(&self, p: [f64; 2], x0: f64, y0: f64) -> [f64; 2] {
        let w = (self.hi[0] - self.lo[0]).max(1e-300);
        let h = (self.hi[1] - self.lo[1]).max(1e-300);
        let s = (0.9 * PANEL_W / w).min(0.9 * PANEL_H / h);
        let cx = 0.5 * (self.lo[0] + self.hi[0]);
        let cy = 0.5 * (self.lo[1] + self.hi[1]);
        [x0 + 0.5 * PANEL_W + s * (p[0] - cx), y0 + 0.5 * PANEL_H - s * (p[1] - cy)]
    }
}

fn frame(out: &mut String, x: f64, y: f64) {
    let _ = writeln!(out, r##"<rect x="{x}" y="{y}" width="{PANEL_W}" height="{PANEL_H}" fill="none" stroke="#999" stroke-width="0.6"/>"##);
}

fn axis_labels(out: &mut String, x: f64, y: f64, lo: f64, hi: f64, name: &str) {
    let _ = writeln!(out, r#"<text x="{}" y="{}" font-size="9">{:.4}</text>"#, x + 2.0, y + 10.0, hi);
    let _ = writeln!(out, r#"<text x="{}" y="{}" font-size="9">{:.4}</text>"#, x + 2.0, y + PANEL_H - 3.0, lo);
    let _ = writeln!(out, r#"<text x="{}" y="{}" font-size="9" text-anchor="end">{name}, φ ∈ [0, 2π]</text>"#, x + PANEL_W - 2.0, y + PANEL_H + 12.0);
    if lo < 0.0 && hi > 0.0 {
        let zy = y + PANEL_H * (1.0 - (0.0 - lo) / (hi - lo));
        let _ = writeln!(out, r##"<line x1="{x}" y1="{zy:.3}" x2="{}" y2="{zy:.3}" stroke="#bbb" stroke-width="0.5"/>"##, x + PANEL_W);
    }
}

fn polyline(out: &mut String, pts: &[[f64; 2]], colour: &str, width: f64, dashed: bool) {
    let mut d = String::new();
    for p in pts.iter().filter(|p| p[0].is_finite() && p[1].is_finite()) {
        let _ = write!(d, "{:.3},{:.3} ", p[0], p[1]);
    }
    let dash = if dashed { r#" stroke-dasharray="4 3""# } else { "" };
    let _ = writeln!(out, r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="{width}"{dash}/>"#, d.trim_end());
}
