//! B-rep topology: solids → shells → faces → loops → edges, sampled in the
//! coordinates of the solid's representation.
use super::build::{Reader, R};
use super::geom::{dist, ellipse_arc, norm, BsCurve, Curve, Surface, V3};
use super::sample::{aligned_plane, sample_face, LoopIn, Sampled};
use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

/// A face read from the file, in representation coordinates.
pub(crate) struct LocalFace {
    /// entity id of the ADVANCED_FACE / FACE_SURFACE
    pub id: u64,
    pub surface: Surface,
    /// entity type of the face geometry (for messages and `Other` kinds)
    pub surface_type: String,
    pub samples: Sampled,
    /// boundary loops, outer first, oriented with the interior on the left seen
    /// from the side the sample normals point to
    pub boundary: Vec<Vec<V3>>,
    /// EDGE_CURVE ids used by the face
    pub edges: Vec<u64>,
    /// +1 when the face normal is the surface normal, -1 otherwise
    pub normal_sign: f64,
}

/// Reads faces with shared edge samples.
pub(crate) struct Topo<'r, 'a> {
    pub rd: &'r Reader<'a>,
    edges: RefCell<HashMap<u64, Rc<Vec<V3>>>>,
    /// each edge's exact curve where the samples do not say it ([`exact_edge`])
    exact: RefCell<HashMap<u64, Rc<ExactCurve>>>,
}

fn tol_for(p: V3, q: V3) -> f64 {
    1e-7 * (1.0 + norm(p).max(norm(q)))
}

impl<'r, 'a> Topo<'r, 'a> {
    pub(crate) fn new(rd: &'r Reader<'a>) -> Self {
        Topo { rd, edges: RefCell::new(HashMap::new()), exact: RefCell::new(HashMap::new()) }
    }

    /// The exact curve of edge `edge` (an EDGE_CURVE id) from its start vertex, when
    /// it was read and is a B-spline, an ellipse or a circle ([`exact_edge`]), with
    /// its samples.
    pub(crate) fn exact_edge(&self, edge: u64) -> Option<(Rc<Vec<V3>>, Rc<ExactCurve>)> {
        let c = self.exact.borrow().get(&edge).cloned()?;
        let p = self.edges.borrow().get(&edge).cloned()?;
        Some((p, c))
    }

    /// Face entity ids of a solid-like item (with the orientation of each face in it).
    pub(crate) fn solid_faces(&self, solid: u64) -> R<Vec<(u64, bool)>> {
        let rd = self.rd;
        let a = rd.simple(solid, 0)?;
        let mut shells: Vec<(u64, bool)> = Vec::new();
        match a.name {
            "MANIFOLD_SOLID_BREP" | "FACETED_BREP" => shells.push((a.reference(1, "outer")?, true)),
            "BREP_WITH_VOIDS" => {
                shells.push((a.reference(1, "outer")?, true));
                for v in a.refs(2, "voids")? {
                    shells.push((v, true));
                }
            }
            "SHELL_BASED_SURFACE_MODEL" => {
                for s in a.refs(1, "sbsm_boundary")? {
                    shells.push((s, true));
                }
            }
            "FACE_BASED_SURFACE_MODEL" => {
                for s in a.refs(1, "fbsm_faces")? {
                    shells.push((s, true));
                }
            }
            "CLOSED_SHELL" | "OPEN_SHELL" => shells.push((solid, true)),
            other => return Err(format!("{}: {other} is not a B-rep solid", a.ctx())),
        }
        let mut faces = Vec::new();
        for (sh, ori) in shells {
            let _g = rd.enter(sh)?;
            let s = rd.simple(sh, solid)?;
            let (shell, ori) = match s.name {
                "ORIENTED_CLOSED_SHELL" | "ORIENTED_OPEN_SHELL" => {
                    let inner = s.reference(2, "shell_element")?;
                    (rd.simple(inner, sh)?, ori == s.boolean(3, "orientation")?)
                }
                "CLOSED_SHELL" | "OPEN_SHELL" | "CONNECTED_FACE_SET" => (s, ori),
                other => return Err(format!("{} refers to {}: {other} is not a shell", rd.describe(solid), s.ctx())),
            };
            for f in shell.refs(1, "cfs_faces")? {
                if faces.len() >= rd.limits.max_entities {
                    return Err(format!("{}: too many faces", shell.ctx()));
                }
                faces.push((f, ori));
            }
        }
        Ok(faces)
    }

    /// Samples an edge from its start to its end vertex.
    fn edge_points(&self, edge: u64, from: u64) -> R<Rc<Vec<V3>>> {
        if let Some(p) = self.edges.borrow().get(&edge) {
            return Ok(Rc::clone(p));
        }
        let rd = self.rd;
        let a = rd.simple(edge, from)?;
        if a.name != "EDGE_CURVE" {
            return Err(format!("{} refers to {}, expected an EDGE_CURVE", rd.describe(from), a.ctx()));
        }
        let vertex = |i: usize, what: &str| -> R<V3> {
            let v = rd.simple(a.reference(i, what)?, edge)?;
            if v.name != "VERTEX_POINT" {
                return Err(format!("{}: {what} {} is not a VERTEX_POINT", a.ctx(), v.ctx()));
            }
            rd.point(v.reference(1, "vertex_geometry")?, v.id)
        };
        let ps = vertex(1, "edge_start")?;
        let pe = vertex(2, "edge_end")?;
        let curve = rd.curve(a.reference(3, "edge_geometry")?, edge).map_err(|e| format!("edge {}: {e}", a.ctx()))?;
        let same = a.boolean_or(4, true);
        let pts = sample_edge(&curve, ps, pe, same);
        if let Some(c) = exact_edge(&curve, ps, pe, same) {
            let finite = match &c {
                ExactCurve::BSpline(b) => b.poles.iter().flatten().all(|x| x.is_finite()),
                ExactCurve::Circle { centre, axis, radius } => centre.iter().chain(axis).chain([radius]).all(|x| x.is_finite()),
            };
            if finite {
                self.exact.borrow_mut().insert(edge, Rc::new(c));
            }
        }
        if pts.iter().any(|p| !(p[0].is_finite() && p[1].is_finite() && p[2].is_finite())) {
            return Err(format!("edge {}: its curve evaluates to non-finite points", a.ctx()));
        }
        let rc = Rc::new(pts);
        self.edges.borrow_mut().insert(edge, Rc::clone(&rc));
        Ok(rc)
    }

    /// Reads and samples one face referenced by a shell.
    pub(crate) fn face(&self, face_ref: u64, shell_orientation: bool, from: u64, target: usize) -> R<LocalFace> {
        let rd = self.rd;
        let _g = rd.enter(face_ref)?;
        let mut fa = rd.simple(face_ref, from)?;
        let mut flip = !shell_orientation;
        let mut hops = 0;
        while fa.name == "ORIENTED_FACE" {
            let inner = fa.reference(2, "face_element")?;
            if !fa.boolean(3, "orientation")? {
                flip = !flip;
            }
            hops += 1;
            if hops > 8 || inner == fa.id {
                return Err(format!("{}: ORIENTED_FACE chain does not end in a face", fa.ctx()));
            }
            fa = rd.simple(inner, fa.id)?;
        }
        if !matches!(fa.name, "ADVANCED_FACE" | "FACE_SURFACE") {
            return Err(format!("{}: faces of type {} are not supported (expected ADVANCED_FACE or FACE_SURFACE)", fa.ctx(), fa.name));
        }
        let fid = fa.id;
        let fctx = fa.ctx();
        let bounds = fa.refs(1, "bounds")?;
        let geom = fa.reference(2, "face_geometry")?;
        let same_sense = fa.boolean_or(3, true);
        let surface_type = rd.entity(geom, fid).map(super::build::type_name)?;
        let mut surface = rd.surface(geom, fid).map_err(|e| format!("face {fctx}: {e}"))?;

        // loops
        let mut loops: Vec<LoopIn> = Vec::new();
        let mut edges: Vec<u64> = Vec::new();
        for b in bounds {
            let ba = rd.simple(b, fid)?;
            let outer = match ba.name {
                "FACE_OUTER_BOUND" => true,
                "FACE_BOUND" => false,
                other => return Err(format!("face {fctx}: bound {} is a {other}, expected FACE_BOUND", ba.ctx())),
            };
            let lp = rd.simple(ba.reference(1, "bound")?, b)?;
            let bound_ori = ba.boolean_or(2, true);
            let mut pts: Vec<V3> = Vec::new();
            match lp.name {
                "EDGE_LOOP" => {
                    for oe in lp.refs(1, "edge_list")? {
                        let oa = rd.simple(oe, lp.id)?;
                        let (edge, forward) = match oa.name {
                            "ORIENTED_EDGE" => {
                                let mut e = oa.reference(3, "edge_element")?;
                                let mut fwd = oa.boolean(4, "orientation")?;
                                // an oriented edge of an oriented edge
                                let mut hops = 0;
                                while let Ok(inner) = rd.simple(e, oe) {
                                    if inner.name != "ORIENTED_EDGE" {
                                        break;
                                    }
                                    hops += 1;
                                    if hops > 8 {
                                        return Err(format!("{}: ORIENTED_EDGE chain does not end in an edge", inner.ctx()));
                                    }
                                    if !inner.boolean(4, "orientation")? {
                                        fwd = !fwd;
                                    }
                                    e = inner.reference(3, "edge_element")?;
                                }
                                (e, fwd)
                            }
                            "EDGE_CURVE" => (oe, true),
                            other => return Err(format!("{}: loop member {} is a {other}, expected ORIENTED_EDGE", lp.ctx(), oa.ctx())),
                        };
                        let ep = self.edge_points(edge, oe)?;
                        edges.push(edge);
                        let seq: Vec<V3> = if forward { ep.to_vec() } else { ep.iter().rev().copied().collect() };
                        for p in seq {
                            if let Some(&last) = pts.last() {
                                if dist(last, p) <= tol_for(last, p) {
                                    continue;
                                }
                            }
                            pts.push(p);
                        }
                    }
                    if pts.len() > 1 {
                        if let (Some(&f), Some(&l)) = (pts.first(), pts.last()) {
                            if dist(f, l) <= tol_for(f, l) {
                                pts.pop();
                            }
                        }
                    }
                }
                "VERTEX_LOOP" => {
                    // a degenerate loop (sphere pole, cone apex): no boundary curve
                    let v = rd.simple(lp.reference(1, "loop_vertex")?, lp.id)?;
                    rd.point(v.reference(1, "vertex_geometry")?, v.id)?;
                }
                "POLY_LOOP" => {
                    for p in lp.refs(1, "polygon")? {
                        pts.push(rd.point(p, lp.id)?);
                    }
                }
                other => return Err(format!("face {fctx}: loop {} of type {other} is not supported", lp.ctx())),
            }
            if !bound_ori {
                pts.reverse();
            }
            loops.push(LoopIn { pts, outer });
        }
        if let Surface::Plane { f } = &surface {
            let all: Vec<V3> = loops.iter().flat_map(|l| l.pts.iter().copied()).collect();
            surface = Surface::Plane { f: aligned_plane(*f, &all) };
        }
        let sense = if same_sense { 1.0 } else { -1.0 };
        let normal_sign = if flip { -sense } else { sense };
        // a plane is converted as it is, on its own edges: its interior samples only
        // tell the segmentation that it is flat and carry the deviation map, so a few
        // suffice whatever the face's size (box_sides: 390 planes, 780 000 of its
        // 889 000 samples before)
        let target = if matches!(surface, Surface::Plane { .. }) { target.min(PLANE_SAMPLES_PER_FACE) } else { target };
        let samples = sample_face(&surface, &loops, sense, normal_sign, target).map_err(|e| format!("face {fctx} on {}: {e}", rd.describe(geom)))?;

        // boundary output: outer first
        let mut order: Vec<usize> = (0..loops.len()).filter(|&i| loops[i].pts.len() >= 2).collect();
        let outer_idx = order.iter().position(|&i| loops[i].outer).or_else(|| {
            // no FACE_OUTER_BOUND: the loop with the largest parameter-space extent
            let ext = |i: usize| -> f64 {
                let uv = samples.loops_uv.get(i).map_or(&[][..], |v| v.as_slice());
                let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
                for p in uv {
                    for k in 0..2 {
                        lo[k] = lo[k].min(p[k]);
                        hi[k] = hi[k].max(p[k]);
                    }
                }
                (hi[0] - lo[0]).max(0.0) * (hi[1] - lo[1]).max(0.0)
            };
            (0..order.len()).max_by(|&a, &b| ext(order[a]).total_cmp(&ext(order[b])))
        });
        if let Some(k) = outer_idx {
            let o = order.remove(k);
            order.insert(0, o);
        }
        let boundary: Vec<Vec<V3>> = order
            .iter()
            .map(|&i| {
                let mut l = loops[i].pts.clone();
                if flip {
                    l.reverse();
                }
                l
            })
            .collect();
        edges.sort_unstable();
        edges.dedup();
        Ok(LocalFace { id: fid, surface, surface_type, samples, boundary, edges, normal_sign })
    }
}

/// The parameter ranges of `curve` an edge from `ps` to `pe` runs over, in order
/// (two when it crosses the end of a closed B-spline); `None` for a degenerate edge
/// (zero length).
fn edge_pieces(curve: &Curve, ps: V3, pe: V3, same_sense: bool) -> Option<Vec<(f64, f64)>> {
    let closed_edge = dist(ps, pe) <= tol_for(ps, pe);
    let ts = curve.project(ps);
    let te = curve.project(pe);
    let mut pieces: Vec<(f64, f64)> = Vec::new();
    if let Some(per) = curve.period() {
        let mut d = if same_sense { (te - ts).rem_euclid(per) } else { (ts - te).rem_euclid(per) };
        if closed_edge && (d < 1e-9 * per || d > per * (1.0 - 1e-9)) {
            d = per;
        }
        pieces.push((ts, if same_sense { ts + d } else { ts - d }));
    } else {
        let (a, b) = curve.domain();
        let closed_curve = a.is_finite() && b.is_finite() && curve.closed_bounded();
        if closed_curve && closed_edge {
            // a full closed B-spline, starting at the vertex
            if same_sense {
                pieces.push((ts, b));
                pieces.push((a, ts));
            } else {
                pieces.push((ts, a));
                pieces.push((b, ts));
            }
        } else if closed_curve && same_sense && ts > te {
            pieces.push((ts, b));
            pieces.push((a, te));
        } else if closed_curve && !same_sense && ts < te {
            pieces.push((ts, a));
            pieces.push((b, te));
        } else if closed_edge {
            // degenerate edge (zero length)
            return None;
        } else {
            pieces.push((ts, te));
        }
    }
    Some(pieces)
}

/// The exact curve of an edge from `ps` to `pe`, running from `ps`: a B-spline
/// curve (the part the edge uses), an ellipse arc (as a rational quadratic
/// B-spline) or a circle's arc. Lines are left to the samples (`None`; their ends
/// say them), as are edges across a closed B-spline's end.
pub(crate) fn exact_edge(curve: &Curve, ps: V3, pe: V3, same_sense: bool) -> Option<ExactCurve> {
    let mut pieces = edge_pieces(curve, ps, pe, same_sense)?;
    // a closed B-spline edge on the curve's own start is one piece (and an empty one)
    if let (Curve::BSpline(c), [_, _]) = (curve, &pieces[..]) {
        let (a, b) = c.domain();
        pieces.retain(|&(t0, t1)| (t1 - t0).abs() > 1e-12 * (b - a));
    }
    // a closed B-spline edge from a vertex inside the curve: its two pieces, from
    // the vertex to the curve's end and on from the start, as one curve
    if let (Curve::BSpline(c), [(a0, a1), (b0, b1)]) = (curve, &pieces[..]) {
        let part = |t0: f64, t1: f64| c.restricted(t0.min(t1), t0.max(t1)).map(|r| if t1 < t0 { r.reversed() } else { r });
        return part(*a0, *a1).zip(part(*b0, *b1)).and_then(|(x, y)| x.joined(&y, 10.0 * tol_for(ps, pe))).map(ExactCurve::BSpline);
    }
    let [(t0, t1)] = pieces[..] else { return None };
    match curve {
        Curve::BSpline(c) => {
            let sub = c.restricted(t0.min(t1), t0.max(t1))?;
            Some(ExactCurve::BSpline(if t1 < t0 { sub.reversed() } else { sub }))
        }
        Curve::Ellipse { f, a, b } => ellipse_arc(f, *a, *b, t0, t1).map(ExactCurve::BSpline),
        Curve::Circle { f, r } => Some(ExactCurve::Circle { centre: f.o, axis: if t1 >= t0 { f.z } else { f.z.map(|c| -c) }, radius: *r }),
        _ => None,
    }
}

/// An edge's exact curve from its start vertex (representation coordinates).
#[derive(Clone, Debug)]
pub(crate) enum ExactCurve {
    /// the arc of the circle from the start vertex the positive way about `axis`
    Circle { centre: V3, axis: V3, radius: f64 },
    /// a B-spline from the start vertex
    BSpline(BsCurve),
}

/// Grid samples a planar face gets at most (the face's edges' own samples come on
/// top): see [`Topo::face`].
pub(crate) const PLANE_SAMPLES_PER_FACE: usize = 100;

/// Points along an edge from `ps` to `pe`.
pub(crate) fn sample_edge(curve: &Curve, ps: V3, pe: V3, same_sense: bool) -> Vec<V3> {
    let Some(pieces) = edge_pieces(curve, ps, pe, same_sense) else { return vec![ps, pe] };
    let mut pts: Vec<V3> = Vec::new();
    for (t0, t1) in pieces {
        if (t1 - t0).abs() <= 0.0 {
            continue;
        }
        let n = curve.segments(t0.min(t1), t0.max(t1));
        for i in 0..=n {
            let t = t0 + (t1 - t0) * i as f64 / n as f64;
            let p = curve.eval(t);
            if let Some(&last) = pts.last() {
                if dist(last, p) <= tol_for(last, p) * 1e-3 {
                    continue;
                }
            }
            pts.push(p);
        }
    }
    if pts.is_empty() {
        return vec![ps, pe];
    }
    // the vertices are exact
    pts[0] = ps;
    let last = pts.len() - 1;
    if last > 0 {
        pts[last] = pe;
    } else {
        pts.push(pe);
    }
    pts
}
