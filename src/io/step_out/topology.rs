//! Stage: the shell topology. Takes the faces' boundary [`Segment`]s and returns
//! the model: vertices merged within the tolerance, edges shared between faces that
//! have the same geometry (one `EDGE_CURVE` used both ways), each edge's `PCURVE`s
//! on ruled faces, the loops of each face ([`Builder`]), and from them the truck
//! shell truck-stepio writes ([`truck_shell`]); [`components`] groups the faces into
//! connected sets (one `OPEN_SHELL` each).
use super::entities::homogenize;
use super::entities::{EdgeCurve, FaceSurface, StepPoint};
use super::geom::{dist, dot, pt};
use super::segments::{spline_parts, EdgeGeom, Segment};
use crate::error::{Error, Result};
use std::collections::{BTreeMap, HashMap};
use truck_modeling::{BSplineCurve, Curve, KnotVec, Line, NurbsCurve};

// ---------------------------------------------------------------------------
// model: vertices, edges with their pcurves, faces

/// A parameter-space curve of an edge on one ruled face: the line from `a` to `b`
/// in `(s, t)` over the edge curve's parameter range `range`.
#[derive(Clone, Debug)]
pub(super) struct PCurve {
    pub(super) face: usize,
    pub(super) range: (f64, f64),
    pub(super) a: [f64; 2],
    pub(super) b: [f64; 2],
}

#[derive(Clone, Debug)]
pub(super) struct EdgeRec {
    pub(super) v: (usize, usize),
    pub(super) geom: EdgeGeom,
    /// faces using the edge (in order)
    pub(super) faces: Vec<usize>,
    pub(super) pcurves: Vec<PCurve>,
}

#[derive(Clone, Debug)]
pub(super) struct FaceRec {
    pub(super) surface: FaceSurface,
    /// (edge index, traversed from front to back)
    pub(super) loop_: Vec<(usize, bool)>,
    /// inner loops (holes), same form
    pub(super) holes: Vec<Vec<(usize, bool)>>,
}

#[derive(Clone, Debug)]
pub(super) struct Model {
    pub(super) tol: f64,
    pub(super) edges: Vec<EdgeRec>,
    /// candidates compared by vertex merging and edge sharing ([`Builder::probes`]);
    /// read by the growth test
    #[cfg_attr(not(test), allow(dead_code))]
    pub(super) probes: usize,
    /// the shell compressed by truck-topology (the order truck-stepio writes)
    pub(super) shell: truck_topology::compress::CompressedShell<StepPoint, EdgeCurve, FaceSurface>,
}

pub(super) struct Builder {
    pub(super) tol: f64,
    pub(super) points: Vec<[f64; 3]>,
    pub(super) edges: Vec<EdgeRec>,
    pub(super) faces: Vec<FaceRec>,
    /// vertices by grid cell of size 2 tol
    pub(super) grid: HashMap<[i64; 3], Vec<usize>>,
    /// edges by unordered vertex pair
    pub(super) by_pair: HashMap<(usize, usize), Vec<usize>>,
    /// candidates compared so far (vertices in the neighbouring cells, edges on the
    /// same vertex pair): linear in the size of the model when the lookups are
    /// local, the operation count the growth test compares
    pub(super) probes: std::cell::Cell<usize>,
    /// the solid each face belongs to (by face index): an edge is shared only
    /// within one solid, so that solids touching along an edge stay shells of their
    /// own; empty: all one
    pub(super) solids: Vec<usize>,
}

impl Builder {
    pub(super) fn new(tol: f64) -> Self {
        Builder {
            tol,
            points: Vec::new(),
            edges: Vec::new(),
            faces: Vec::new(),
            grid: HashMap::new(),
            by_pair: HashMap::new(),
            probes: std::cell::Cell::new(0),
            solids: Vec::new(),
        }
    }

    pub(super) fn cell(&self, p: [f64; 3]) -> [i64; 3] {
        // saturating casts: far-away coordinates share cells, which is only slower
        p.map(|x| (x / (2.0 * self.tol)).floor() as i64)
    }

    /// The vertex at `p`: an existing one within the tolerance, or a new one.
    pub(super) fn vertex(&mut self, p: [f64; 3]) -> usize {
        let c = self.cell(p);
        let mut best: Option<(f64, usize)> = None;
        for dx in -1..=1i64 {
            for dy in -1..=1i64 {
                for dz in -1..=1i64 {
                    let key = [c[0].saturating_add(dx), c[1].saturating_add(dy), c[2].saturating_add(dz)];
                    for &i in self.grid.get(&key).into_iter().flatten() {
                        self.probes.set(self.probes.get() + 1);
                        let d = dist(self.points[i], p);
                        if d <= self.tol && best.is_none_or(|(bd, bi)| d < bd || (d == bd && i < bi)) {
                            best = Some((d, i));
                        }
                    }
                }
            }
        }
        if let Some((_, i)) = best {
            return i;
        }
        self.points.push(p);
        let i = self.points.len() - 1;
        self.grid.entry(c).or_default().push(i);
        i
    }

    /// An existing edge of another face with the same geometry: (index, same direction).
    ///
    /// Left whole: one lookup whose length is the match over the pairs of geometries
    /// (straight, circle, B-spline), each case short and using the candidate's
    /// direction flags.
    pub(super) fn find_shared(&self, v: (usize, usize), geom: &EdgeGeom, face: usize) -> Option<(usize, bool)> {
        let same_knots = |a: &[f64], b: &[f64], rev: bool| {
            if a.len() != b.len() {
                return false;
            }
            let (a0, a1) = (a[0], a[a.len() - 1]);
            let (b0, b1) = (b[0], b[b.len() - 1]);
            (0..a.len()).all(|i| {
                let x = (a[i] - a0) / (a1 - a0);
                let j = if rev { b.len() - 1 - i } else { i };
                let y = if rev { (b1 - b[j]) / (b1 - b0) } else { (b[j] - b0) / (b1 - b0) };
                (x - y).abs() <= 1e-12
            })
        };
        let key = (v.0.min(v.1), v.0.max(v.1));
        self.by_pair.get(&key).into_iter().flatten().find_map(|&i| {
            self.probes.set(self.probes.get() + 1);
            let e = &self.edges[i];
            if e.faces.len() != 1 || self.solids.get(e.faces[0]) != self.solids.get(face) {
                return None;
            }
            // within one face only a straight seam (the ruling where a closed patch
            // meets itself) is shared
            let seam = e.faces[0] == face;
            let fwd = e.v == v;
            let rev = e.v == (v.1, v.0);
            if !fwd && !rev {
                return None;
            }
            match (&e.geom, geom) {
                (EdgeGeom::Straight, EdgeGeom::Straight) => Some((i, fwd)),
                _ if seam => None,
                (EdgeGeom::Circle(c1), EdgeGeom::Circle(c2)) if dist(c1.centre, c2.centre) <= self.tol && (c1.radius - c2.radius).abs() <= self.tol => {
                    // the same arc: the same way round from the same start, or the
                    // opposite way from the other end (a whole circle: either)
                    let same_axis = dot(c1.axis, c2.axis) > 0.0;
                    if fwd && same_axis {
                        Some((i, true))
                    } else if rev && !same_axis {
                        Some((i, false))
                    } else {
                        None
                    }
                }
                (a, b) if spline_parts(a).is_some() && spline_parts(b).is_some() => {
                    // the same B-spline (rational or not), either way round
                    let ((k1, p1, w1), (k2, p2, w2)) = (spline_parts(a)?, spline_parts(b)?);
                    if k1.len() != k2.len() || p1.len() != p2.len() || w1.is_some() != w2.is_some() {
                        return None;
                    }
                    let n = p1.len();
                    let try_dir = |r: bool| {
                        same_knots(k1, k2, r)
                            && (0..n).all(|j| {
                                let jj = if r { n - 1 - j } else { j };
                                let same_weight = match (w1, w2) {
                                    (Some(w1), Some(w2)) => (w1[j] - w2[jj]).abs() <= 1e-12 * w1[j].abs(),
                                    _ => true,
                                };
                                dist(p1[j], p2[jj]) <= self.tol && same_weight
                            })
                    };
                    if fwd && try_dir(false) {
                        Some((i, true))
                    } else if rev && try_dir(true) {
                        Some((i, false))
                    } else {
                        None
                    }
                }
                _ => None,
            }
        })
    }

    pub(super) fn add_face_with_holes(&mut self, name: &str, surface: FaceSurface, segments: Vec<Segment>, holes: Vec<Vec<Segment>>) -> Result<()> {
        let loop_ = self.add_loop(name, segments)?;
        let holes = holes.into_iter().map(|h| self.add_loop(name, h)).collect::<Result<Vec<_>>>()?;
        self.faces.push(FaceRec { surface, loop_, holes });
        Ok(())
    }

    /// The edges of one closed loop of the next face (shared with earlier faces where
    /// they coincide).
    pub(super) fn add_loop(&mut self, name: &str, segments: Vec<Segment>) -> Result<Vec<(usize, bool)>> {
        let face = self.faces.len();
        let mut loop_ = Vec::with_capacity(segments.len());
        for seg in segments {
            let v = (self.vertex(seg.front), self.vertex(seg.back));
            let degenerate = match &seg.geom {
                EdgeGeom::Straight => v.0 == v.1,
                EdgeGeom::Spline { poles, .. } | EdgeGeom::Rational { poles, .. } => v.0 == v.1 && poles.iter().all(|p| dist(*p, self.points[v.0]) <= self.tol),
                EdgeGeom::Circle(c) => c.radius <= self.tol,
            };
            if degenerate {
                continue;
            }
            let (index, same) = match self.find_shared(v, &seg.geom, face) {
                Some(found) => found,
                None => {
                    let key = (v.0.min(v.1), v.0.max(v.1));
                    self.by_pair.entry(key).or_default().push(self.edges.len());
                    self.edges.push(EdgeRec { v, geom: seg.geom, faces: Vec::new(), pcurves: Vec::new() });
                    (self.edges.len() - 1, true)
                }
            };
            let edge = &mut self.edges[index];
            edge.faces.push(face);
            if let Some([a, b]) = seg.pcurve {
                let range = match &edge.geom {
                    EdgeGeom::Straight | EdgeGeom::Circle(_) => (0.0, 1.0),
                    EdgeGeom::Spline { knots, .. } | EdgeGeom::Rational { knots, .. } => (knots[0], knots[knots.len() - 1]),
                };
                let (a, b) = if same { (a, b) } else { (b, a) };
                edge.pcurves.push(PCurve { face, range, a, b });
            }
            loop_.push((index, seg.forward == same));
        }
        if loop_.len() < 2 && !loop_.iter().any(|&(e, _)| self.edges[e].v.0 == self.edges[e].v.1) {
            return Err(Error::Geometry(format!("face '{name}' collapses to fewer than two edges")));
        }
        // the loop must close
        let ends = |&(e, fwd): &(usize, bool)| {
            let v = self.edges[e].v;
            if fwd {
                v
            } else {
                (v.1, v.0)
            }
        };
        for i in 0..loop_.len() {
            let (_, b) = ends(&loop_[i]);
            let (a, _) = ends(&loop_[(i + 1) % loop_.len()]);
            if a != b {
                return Err(Error::Geometry(format!("face '{name}': boundary does not close at edge {i}")));
            }
        }
        Ok(loop_)
    }
}

/// Faces grouped by shared edges, each group in face order, groups by first face.
pub(super) fn components(n: usize, edges: &[EdgeRec]) -> Vec<Vec<usize>> {
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for e in edges {
        for w in e.faces.windows(2) {
            let (a, b) = (root(&mut parent, w[0]), root(&mut parent, w[1]));
            if a != b {
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let mut groups: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    for f in 0..n {
        let r = root(&mut parent, f);
        groups.entry(r).or_default().push(f);
    }
    groups.into_values().collect()
}

/// The truck shell of the model's vertices `points`, `edges` and faces (the order
/// truck-stepio writes, compressed by truck-topology): each edge on its curve (a
/// `LINE` or, where it carries `PCURVE`s, a degree-1 B-spline; a circle in
/// [`EdgeCurve::circle`]), each face on its surface with its outer loop first.
pub(super) fn truck_shell(
    points: &[[f64; 3]],
    edges: &[EdgeRec],
    face_recs: &[FaceRec],
) -> Result<truck_topology::compress::CompressedShell<StepPoint, EdgeCurve, FaceSurface>> {
    // truck topology
    let vertices: Vec<truck_topology::Vertex<StepPoint>> = points.iter().map(|p| truck_topology::Vertex::new(StepPoint(*p))).collect();
    let tedges: Vec<truck_topology::Edge<StepPoint, EdgeCurve>> = edges
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let circle = match &e.geom {
                EdgeGeom::Circle(c) => Some(*c),
                _ => None,
            };
            let curve = match &e.geom {
                // (a circle is written from `circle`; the chord only fills the slot)
                EdgeGeom::Straight | EdgeGeom::Circle(_) if e.pcurves.is_empty() => Curve::Line(Line(pt(points[e.v.0]), pt(points[e.v.1]))),
                EdgeGeom::Circle(_) => return Err(Error::Geometry("a circular edge on a ruled face".into())),
                EdgeGeom::Straight => {
                    Curve::BSplineCurve(BSplineCurve::new_unchecked(KnotVec::from(vec![0.0, 0.0, 1.0, 1.0]), vec![pt(points[e.v.0]), pt(points[e.v.1])]))
                }
                EdgeGeom::Spline { knots, poles, .. } => {
                    Curve::BSplineCurve(BSplineCurve::new_unchecked(KnotVec::from(knots.clone()), poles.iter().map(|p| pt(*p)).collect()))
                }
                EdgeGeom::Rational { knots, poles, weights } => Curve::NurbsCurve(NurbsCurve::new(BSplineCurve::new_unchecked(
                    KnotVec::from(knots.clone()),
                    poles.iter().zip(weights).map(|(p, w)| homogenize(*p, *w)).collect(),
                ))),
            };
            // front == back is allowed for closed curves (checked in add_face)
            Ok(truck_topology::Edge::new_unchecked(&vertices[e.v.0], &vertices[e.v.1], EdgeCurve { edge: i, curve, circle }))
        })
        .collect::<Result<_>>()?;
    let tfaces: Vec<truck_topology::Face<StepPoint, EdgeCurve, FaceSurface>> = face_recs
        .iter()
        .map(|f| {
            let wire: truck_topology::Wire<StepPoint, EdgeCurve> =
                f.loop_.iter().map(|&(e, fwd)| if fwd { tedges[e].clone() } else { tedges[e].inverse() }).collect();
            let wire_of = |l: &[(usize, bool)]| -> truck_topology::Wire<StepPoint, EdgeCurve> {
                l.iter().map(|&(e, fwd)| if fwd { tedges[e].clone() } else { tedges[e].inverse() }).collect()
            };
            let mut wires = vec![wire];
            wires.extend(f.holes.iter().map(|h| wire_of(h)));
            truck_topology::Face::new_unchecked(wires, f.surface.clone())
        })
        .collect();
    let shell: truck_topology::Shell<StepPoint, EdgeCurve, FaceSurface> = tfaces.into_iter().collect();
    Ok(shell.compress())
}
