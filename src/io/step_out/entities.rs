//! Stage: the geometric entities written through truck-stepio. Wrappers around
//! plain geometry (a vertex point, an edge curve with its optional circle, a face
//! surface: truck's, or a circular cylinder or cone) whose `DisplayByStep` writes
//! each as its STEP records (`CARTESIAN_POINT`, `LINE`, `CIRCLE`,
//! `B_SPLINE_CURVE_WITH_KNOTS`, the rational complex entities, `PLANE`,
//! `CYLINDRICAL_SURFACE`, `CONICAL_SURFACE`, …) at the record id truck-stepio gives,
//! with `StepLength` the number of records each takes.
use super::geom::p3;
use super::text::{ints, knots_mults, logical, real, reals, refs};
use std::fmt::{self, Formatter};
use truck_modeling::{BSplineCurve, Curve, InnerSpace, Line, NurbsCurve, NurbsSurface, Point3, Surface, Vector4};
use truck_stepio::out::{DisplayByStep, StepCurve, StepLength, StepSurface};

// ---------------------------------------------------------------------------
// geometry wrappers written by truck-stepio's shell writer

/// A vertex point, written with round-trip precision.
#[derive(Clone, Copy, Debug)]
pub(super) struct StepPoint(pub(super) [f64; 3]);

impl DisplayByStep for StepPoint {
    fn fmt(&self, idx: usize, f: &mut Formatter<'_>) -> fmt::Result {
        writeln!(f, "#{idx} = CARTESIAN_POINT('', {});", reals(&self.0))
    }
}

impl StepLength for StepPoint {
    fn step_length(&self) -> usize {
        1
    }
}

/// An edge curve (a truck-modeling curve: `Line` or `BSplineCurve`, or a circle)
/// with the index of the edge it belongs to.
#[derive(Clone, Debug)]
pub(super) struct EdgeCurve {
    pub(super) edge: usize,
    pub(super) curve: Curve,
    /// a `CIRCLE` instead of `curve`
    pub(super) circle: Option<Circle3>,
}

/// A circle in space: `centre + r (cos φ · xdir + sin φ · (axis × xdir))`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Circle3 {
    pub(super) centre: [f64; 3],
    /// unit normal of the circle's plane; the curve runs counter-clockwise about it
    pub(super) axis: [f64; 3],
    /// unit direction from the centre to the point at parameter 0
    pub(super) xdir: [f64; 3],
    pub(super) radius: f64,
}

fn fmt_bspline_curve(c: &BSplineCurve<Point3>, idx: usize, f: &mut Formatter<'_>) -> fmt::Result {
    let poles = c.control_points();
    let (k, m) = knots_mults(c.knot_vec());
    let closed = match (poles.first(), poles.last()) {
        (Some(a), Some(b)) => a == b,
        _ => false,
    };
    writeln!(
        f,
        "#{idx} = B_SPLINE_CURVE_WITH_KNOTS('', {deg}, {pts}, .UNSPECIFIED., {closed}, .U., {mults}, {knots}, .UNSPECIFIED.);",
        deg = c.degree(),
        pts = refs(idx + 1..=idx + poles.len()),
        closed = logical(Some(closed)),
        mults = ints(&m),
        knots = reals(&k),
    )?;
    for (i, p) in poles.iter().enumerate() {
        DisplayByStep::fmt(&StepPoint(p3(*p)), idx + 1 + i, f)?;
    }
    Ok(())
}

/// A homogeneous pole `(w x, w y, w z, w)` as the point and its weight.
fn dehomogenize(v: &Vector4) -> ([f64; 3], f64) {
    ([v.x / v.w, v.y / v.w, v.z / v.w], v.w)
}

/// A homogeneous pole of the point `p` with weight `w`.
pub(super) fn homogenize(p: [f64; 3], w: f64) -> Vector4 {
    Vector4::new(p[0] * w, p[1] * w, p[2] * w, w)
}

/// A rational B-spline curve as the complex entity of `B_SPLINE_CURVE_WITH_KNOTS` and
/// `RATIONAL_B_SPLINE_CURVE` (partial entities in alphabetical order, ISO 10303-21 §12.2.5).
fn fmt_nurbs_curve(c: &NurbsCurve<Vector4>, idx: usize, f: &mut Formatter<'_>) -> fmt::Result {
    let poles: Vec<([f64; 3], f64)> = c.control_points().iter().map(dehomogenize).collect();
    let (k, m) = knots_mults(c.knot_vec());
    let closed = match (poles.first(), poles.last()) {
        (Some(a), Some(b)) => a.0 == b.0,
        _ => false,
    };
    let weights: Vec<f64> = poles.iter().map(|p| p.1).collect();
    writeln!(
        f,
        "#{idx} = ( BOUNDED_CURVE() B_SPLINE_CURVE({deg}, {pts}, .UNSPECIFIED., {closed}, .U.) \
B_SPLINE_CURVE_WITH_KNOTS({mults}, {knots}, .UNSPECIFIED.) CURVE() GEOMETRIC_REPRESENTATION_ITEM() \
RATIONAL_B_SPLINE_CURVE({w}) REPRESENTATION_ITEM('') );",
        deg = c.degree(),
        pts = refs(idx + 1..=idx + poles.len()),
        closed = logical(Some(closed)),
        mults = ints(&m),
        knots = reals(&k),
        w = reals(&weights),
    )?;
    for (i, p) in poles.iter().enumerate() {
        DisplayByStep::fmt(&StepPoint(p.0), idx + 1 + i, f)?;
    }
    Ok(())
}

impl DisplayByStep for EdgeCurve {
    fn fmt(&self, idx: usize, f: &mut Formatter<'_>) -> fmt::Result {
        if let Some(c) = &self.circle {
            writeln!(f, "#{idx} = CIRCLE('', #{}, {});", idx + 1, real(c.radius))?;
            writeln!(f, "#{} = AXIS2_PLACEMENT_3D('', #{}, #{}, #{});", idx + 1, idx + 2, idx + 3, idx + 4)?;
            DisplayByStep::fmt(&StepPoint(c.centre), idx + 2, f)?;
            writeln!(f, "#{} = DIRECTION('', {});", idx + 3, reals(&c.axis))?;
            return writeln!(f, "#{} = DIRECTION('', {});", idx + 4, reals(&c.xdir));
        }
        match &self.curve {
            Curve::Line(Line(a, b)) => {
                let d = *b - *a;
                let len = d.magnitude();
                if len == 0.0 {
                    return Err(fmt::Error);
                }
                let u = d / len;
                writeln!(f, "#{idx} = LINE('', #{}, #{});", idx + 1, idx + 2)?;
                DisplayByStep::fmt(&StepPoint(p3(*a)), idx + 1, f)?;
                writeln!(f, "#{} = VECTOR('', #{}, {});", idx + 2, idx + 3, real(len))?;
                writeln!(f, "#{} = DIRECTION('', {});", idx + 3, reals(&[u.x, u.y, u.z]))
            }
            Curve::BSplineCurve(c) => fmt_bspline_curve(c, idx, f),
            Curve::NurbsCurve(c) => fmt_nurbs_curve(c, idx, f),
            _ => Err(fmt::Error),
        }
    }
}

impl StepLength for EdgeCurve {
    fn step_length(&self) -> usize {
        if self.circle.is_some() {
            return 5;
        }
        match &self.curve {
            Curve::Line(_) => 4,
            Curve::BSplineCurve(c) => 1 + c.control_points().len(),
            Curve::NurbsCurve(c) => 1 + c.control_points().len(),
            _ => 1,
        }
    }
}

impl StepCurve for EdgeCurve {}

/// A face surface: a truck-modeling surface (`Plane`, `BSplineSurface` or
/// `NurbsSurface`), or a circular cylinder or cone with the sense of the face on it.
#[derive(Clone, Debug)]
pub(super) enum FaceSurface {
    Truck(Surface),
    Circular { surface: crate::circular::Circular, same_sense: bool },
}

/// `CYLINDRICAL_SURFACE` (α = 0) or `CONICAL_SURFACE` on its `AXIS2_PLACEMENT_3D`; the
/// semi-angle in radians, the plane angle unit of the representation context.
fn fmt_circular_surface(c: &crate::circular::Circular, idx: usize, f: &mut Formatter<'_>) -> fmt::Result {
    if c.is_cone() {
        writeln!(f, "#{idx} = CONICAL_SURFACE('', #{}, {}, {});", idx + 1, real(c.radius), real(c.semi_angle))?;
    } else {
        writeln!(f, "#{idx} = CYLINDRICAL_SURFACE('', #{}, {});", idx + 1, real(c.radius))?;
    }
    writeln!(f, "#{} = AXIS2_PLACEMENT_3D('', #{}, #{}, #{});", idx + 1, idx + 2, idx + 3, idx + 4)?;
    DisplayByStep::fmt(&StepPoint(c.origin), idx + 2, f)?;
    writeln!(f, "#{} = DIRECTION('', {});", idx + 3, reals(&c.axis))?;
    writeln!(f, "#{} = DIRECTION('', {});", idx + 4, reals(&c.xdir))
}

impl DisplayByStep for FaceSurface {
    fn fmt(&self, idx: usize, f: &mut Formatter<'_>) -> fmt::Result {
        let surface = match self {
            FaceSurface::Truck(s) => s,
            FaceSurface::Circular { surface, .. } => return fmt_circular_surface(surface, idx, f),
        };
        match surface {
            Surface::Plane(p) => {
                let n = p.normal();
                let x = p.u_axis().normalize();
                writeln!(f, "#{idx} = PLANE('', #{});", idx + 1)?;
                writeln!(f, "#{} = AXIS2_PLACEMENT_3D('', #{}, #{}, #{});", idx + 1, idx + 2, idx + 3, idx + 4)?;
                DisplayByStep::fmt(&StepPoint(p3(p.origin())), idx + 2, f)?;
                writeln!(f, "#{} = DIRECTION('', {});", idx + 3, reals(&[n.x, n.y, n.z]))?;
                writeln!(f, "#{} = DIRECTION('', {});", idx + 4, reals(&[x.x, x.y, x.z]))
            }
            Surface::BSplineSurface(s) => {
                let rows = s.control_points();
                let (uk, um) = knots_mults(s.uknot_vec());
                let (vk, vm) = knots_mults(s.vknot_vec());
                let lists = pole_lists(idx + 1, rows.iter().map(Vec::len));
                let v_closed = rows.iter().all(|row| row.first() == row.last());
                writeln!(
                    f,
                    "#{idx} = B_SPLINE_SURFACE_WITH_KNOTS('', {ud}, {vd}, ({lists}), .UNSPECIFIED., .F., {vc}, .U., {um}, {vm}, {uk}, {vk}, .UNSPECIFIED.);",
                    ud = s.udegree(),
                    vd = s.vdegree(),
                    lists = lists.join(", "),
                    vc = logical(Some(v_closed)),
                    um = ints(&um),
                    vm = ints(&vm),
                    uk = reals(&uk),
                    vk = reals(&vk),
                )?;
                let mut i = idx + 1;
                for row in rows {
                    for p in row {
                        DisplayByStep::fmt(&StepPoint(p3(*p)), i, f)?;
                        i += 1;
                    }
                }
                Ok(())
            }
            Surface::NurbsSurface(s) => fmt_nurbs_surface(s, idx, f),
            _ => Err(fmt::Error),
        }
    }
}

/// The reference lists `(#a, #a+1, …)` of a surface's rows of poles, the poles
/// numbered from `first` row by row.
fn pole_lists(first: usize, row_lens: impl Iterator<Item = usize>) -> Vec<String> {
    let mut next = first;
    row_lens
        .map(|n| {
            let r = refs(next..next + n);
            next += n;
            r
        })
        .collect()
}

/// A rational B-spline surface as the complex entity of `B_SPLINE_SURFACE_WITH_KNOTS`
/// and `RATIONAL_B_SPLINE_SURFACE` (partial entities in alphabetical order).
fn fmt_nurbs_surface(s: &NurbsSurface<Vector4>, idx: usize, f: &mut Formatter<'_>) -> fmt::Result {
    let rows: Vec<Vec<([f64; 3], f64)>> = s.control_points().iter().map(|row| row.iter().map(dehomogenize).collect()).collect();
    let (uk, um) = knots_mults(s.uknot_vec());
    let (vk, vm) = knots_mults(s.vknot_vec());
    let lists = pole_lists(idx + 1, rows.iter().map(Vec::len));
    let wlists: Vec<String> = rows.iter().map(|row| reals(&row.iter().map(|p| p.1).collect::<Vec<_>>())).collect();
    let v_closed = rows.iter().all(|row| row.first().map(|p| p.0) == row.last().map(|p| p.0));
    let (ud, vd) = s.degrees();
    writeln!(
        f,
        "#{idx} = ( BOUNDED_SURFACE() B_SPLINE_SURFACE({ud}, {vd}, ({lists}), .UNSPECIFIED., .F., {vc}, .U.) \
B_SPLINE_SURFACE_WITH_KNOTS({um}, {vm}, {uk}, {vk}, .UNSPECIFIED.) GEOMETRIC_REPRESENTATION_ITEM() \
RATIONAL_B_SPLINE_SURFACE(({w})) REPRESENTATION_ITEM('') SURFACE() );",
        lists = lists.join(", "),
        vc = logical(Some(v_closed)),
        um = ints(&um),
        vm = ints(&vm),
        uk = reals(&uk),
        vk = reals(&vk),
        w = wlists.join(", "),
    )?;
    let mut i = idx + 1;
    for row in &rows {
        for p in row {
            DisplayByStep::fmt(&StepPoint(p.0), i, f)?;
            i += 1;
        }
    }
    Ok(())
}

impl StepLength for FaceSurface {
    fn step_length(&self) -> usize {
        let surface = match self {
            FaceSurface::Truck(s) => s,
            FaceSurface::Circular { .. } => return 5,
        };
        match surface {
            Surface::Plane(_) => 5,
            Surface::BSplineSurface(s) => 1 + s.control_points().iter().map(Vec::len).sum::<usize>(),
            Surface::NurbsSurface(s) => 1 + s.control_points().iter().map(Vec::len).sum::<usize>(),
            _ => 1,
        }
    }
}

impl StepSurface for FaceSurface {
    /// `ADVANCED_FACE`'s `same_sense` (truck writes a face's orientation, always
    /// forward here, against this).
    fn same_sense(&self) -> bool {
        match self {
            FaceSurface::Truck(_) => true,
            FaceSurface::Circular { same_sense, .. } => *same_sense,
        }
    }
}
