//! Typed access to entity instances and conversion of STEP geometry entities into
//! [`Curve`]s and [`Surface`]s. Every failure names the entity (`#id`, type, line).
use super::geom::{bspline_closed, expand_knots, BsCurve, BsSurface, Curve, Frame, Surface, V3};
use super::parse::{Entity, Param, Record, StepFile};
use super::StepLimits;
use std::cell::{Cell, OnceCell, RefCell};

pub(crate) type R<T> = std::result::Result<T, String>;

/// Entity lookup with reference-cycle and depth guards.
pub(crate) struct Reader<'a> {
    pub file: &'a StepFile,
    pub limits: StepLimits,
    stack: RefCell<Vec<u64>>,
    /// radians per plane-angle unit of the representation being read
    pub angle_factor: Cell<f64>,
}

/// Pops the reference stack when dropped.
pub(crate) struct Guard<'r> {
    stack: &'r RefCell<Vec<u64>>,
}

impl Drop for Guard<'_> {
    fn drop(&mut self) {
        if let Ok(mut s) = self.stack.try_borrow_mut() {
            s.pop();
        }
    }
}

/// The parameters of one record, with the entity they belong to (for messages).
#[derive(Clone, Copy)]
pub(crate) struct Args<'a> {
    pub id: u64,
    pub name: &'a str,
    pub line: u32,
    pub p: &'a [Param],
    /// attributes skipped before `p[0]` (for 1-based attribute numbers in messages)
    pub off: usize,
}

fn param_kind(p: &Param) -> &'static str {
    match p {
        Param::Ref(_) => "a reference",
        Param::Int(_) => "an integer",
        Param::Real(_) => "a real",
        Param::Str(_) => "a string",
        Param::Enum(_) => "an enumeration",
        Param::Binary(_) => "a binary",
        Param::Null => "'$' (unset)",
        Param::Derived => "'*'",
        Param::List(_) => "a list",
        Param::Typed(_, _) => "a typed value",
    }
}

/// A number from a parameter (integers and typed measures accepted).
pub(crate) fn param_real(p: &Param) -> Option<f64> {
    match p {
        Param::Real(r) => Some(*r),
        Param::Int(i) => Some(*i as f64),
        Param::Typed(_, inner) if inner.len() == 1 => param_real(&inner[0]),
        _ => None,
    }
}

impl<'a> Args<'a> {
    pub(crate) fn ctx(&self) -> String {
        format!("#{} ({}, line {})", self.id, self.name, self.line)
    }
    pub(crate) fn get(&self, i: usize, what: &str) -> R<&'a Param> {
        self.p.get(i).ok_or_else(|| {
            format!("{}: attribute {} ({what}) is missing (the record has {} attributes)", self.ctx(), i + 1 + self.off, self.p.len() + self.off)
        })
    }
    fn bad(&self, i: usize, what: &str, want: &str) -> String {
        let found = self.p.get(i).map_or("nothing", param_kind);
        format!("{}: attribute {} ({what}) should be {want}, found {found}", self.ctx(), i + 1 + self.off)
    }
    pub(crate) fn real(&self, i: usize, what: &str) -> R<f64> {
        let p = self.get(i, what)?;
        match param_real(p) {
            Some(v) if v.is_finite() => Ok(v),
            _ => Err(self.bad(i, what, "a number")),
        }
    }
    pub(crate) fn int(&self, i: usize, what: &str) -> R<i64> {
        match self.get(i, what)? {
            Param::Int(v) => Ok(*v),
            Param::Real(r) if r.fract() == 0.0 && r.abs() < 1e15 => Ok(*r as i64),
            _ => Err(self.bad(i, what, "an integer")),
        }
    }
    pub(crate) fn reference(&self, i: usize, what: &str) -> R<u64> {
        match self.get(i, what)? {
            Param::Ref(r) => Ok(*r),
            _ => Err(self.bad(i, what, "a reference #n")),
        }
    }
    pub(crate) fn opt_ref(&self, i: usize, what: &str) -> R<Option<u64>> {
        match self.p.get(i) {
            None | Some(Param::Null) | Some(Param::Derived) => Ok(None),
            Some(Param::Ref(r)) => Ok(Some(*r)),
            Some(_) => Err(self.bad(i, what, "a reference #n or '$'")),
        }
    }
    pub(crate) fn boolean(&self, i: usize, what: &str) -> R<bool> {
        match self.get(i, what)? {
            Param::Enum(e) if e == "T" || e == "TRUE" => Ok(true),
            Param::Enum(e) if e == "F" || e == "FALSE" => Ok(false),
            _ => Err(self.bad(i, what, ".T. or .F.")),
        }
    }
    /// A boolean where `.U.`, `$` or a missing value mean `default`.
    pub(crate) fn boolean_or(&self, i: usize, default: bool) -> bool {
        match self.p.get(i) {
            Some(Param::Enum(e)) if e == "T" || e == "TRUE" => true,
            Some(Param::Enum(e)) if e == "F" || e == "FALSE" => false,
            _ => default,
        }
    }
    pub(crate) fn list(&self, i: usize, what: &str) -> R<&'a [Param]> {
        match self.get(i, what)? {
            Param::List(l) => Ok(l.as_slice()),
            _ => Err(self.bad(i, what, "a list")),
        }
    }
    pub(crate) fn refs(&self, i: usize, what: &str) -> R<Vec<u64>> {
        let l = self.list(i, what)?;
        l.iter()
            .map(|x| match x {
                Param::Ref(r) => Ok(*r),
                _ => Err(format!("{}: attribute {} ({what}) should list references, found {}", self.ctx(), i + 1 + self.off, param_kind(x))),
            })
            .collect()
    }
    pub(crate) fn reals(&self, i: usize, what: &str) -> R<Vec<f64>> {
        let l = self.list(i, what)?;
        l.iter()
            .map(|x| match param_real(x) {
                Some(v) if v.is_finite() => Ok(v),
                _ => Err(format!("{}: attribute {} ({what}) should list numbers, found {}", self.ctx(), i + 1 + self.off, param_kind(x))),
            })
            .collect()
    }
    pub(crate) fn ints(&self, i: usize, what: &str) -> R<Vec<i64>> {
        let l = self.list(i, what)?;
        l.iter()
            .map(|x| match x {
                Param::Int(v) => Ok(*v),
                _ => Err(format!("{}: attribute {} ({what}) should list integers, found {}", self.ctx(), i + 1 + self.off, param_kind(x))),
            })
            .collect()
    }
    /// A list of lists of references (B-spline control nets).
    pub(crate) fn ref_grid(&self, i: usize, what: &str) -> R<Vec<Vec<u64>>> {
        let l = self.list(i, what)?;
        l.iter()
            .map(|row| match row {
                Param::List(r) => r
                    .iter()
                    .map(|x| match x {
                        Param::Ref(id) => Ok(*id),
                        _ => Err(format!("{}: attribute {} ({what}) should be a list of lists of references", self.ctx(), i + 1 + self.off)),
                    })
                    .collect(),
                _ => Err(format!("{}: attribute {} ({what}) should be a list of lists", self.ctx(), i + 1 + self.off)),
            })
            .collect()
    }
    /// A list of lists of numbers (B-spline weights).
    pub(crate) fn real_grid(&self, i: usize, what: &str) -> R<Vec<Vec<f64>>> {
        let l = self.list(i, what)?;
        l.iter()
            .map(|row| match row {
                Param::List(r) => r
                    .iter()
                    .map(|x| match param_real(x) {
                        Some(v) if v.is_finite() => Ok(v),
                        _ => Err(format!("{}: attribute {} ({what}) should be a list of lists of numbers", self.ctx(), i + 1 + self.off)),
                    })
                    .collect(),
                _ => Err(format!("{}: attribute {} ({what}) should be a list of lists", self.ctx(), i + 1 + self.off)),
            })
            .collect()
    }
}

/// Name of an entity's type: the record name, or `(A B C)` for a complex instance.
pub(crate) fn type_name(e: &Entity) -> String {
    if e.complex {
        let names: Vec<&str> = e.records.iter().map(|r| r.name.as_str()).collect();
        format!("({})", names.join(" "))
    } else {
        e.records.first().map_or_else(String::new, |r| r.name.clone())
    }
}

impl<'a> Reader<'a> {
    pub(crate) fn new(file: &'a StepFile, limits: StepLimits) -> Self {
        Reader { file, limits, stack: RefCell::new(Vec::new()), angle_factor: Cell::new(1.0) }
    }

    /// `#id (TYPE, line n)`, or `#id` when it does not exist.
    pub(crate) fn describe(&self, id: u64) -> String {
        match self.file.entities.get(&id) {
            Some(e) => format!("#{id} ({}, line {})", type_name(e), e.line),
            None => format!("#{id}"),
        }
    }

    /// The entity `id`, referenced from `from` (0 when not referenced by an entity).
    pub(crate) fn entity(&self, id: u64, from: u64) -> R<&'a Entity> {
        match self.file.entities.get(&id) {
            Some(e) => Ok(e),
            None if from == 0 => Err(format!("#{id} is not defined in the file")),
            None => Err(format!("{} refers to #{id}, which is not defined in the file (dangling reference)", self.describe(from))),
        }
    }

    /// The record of a simple entity instance.
    pub(crate) fn simple(&self, id: u64, from: u64) -> R<Args<'a>> {
        let e = self.entity(id, from)?;
        match e.records.first() {
            Some(r) if !e.complex => Ok(Args { id, name: r.name.as_str(), line: e.line, p: &r.params, off: 0 }),
            _ => Err(format!("{}: a simple entity instance was expected here", self.describe(id))),
        }
    }

    /// The record called `name` of an entity (simple or complex).
    pub(crate) fn part(&self, id: u64, name: &str) -> Option<Args<'a>> {
        let e = self.file.entities.get(&id)?;
        let r: &Record = e.records.iter().find(|r| r.name == name)?;
        Some(Args { id, name: r.name.as_str(), line: e.line, p: &r.params, off: 0 })
    }

    /// Whether entity `id` has a record called `name`.
    pub(crate) fn has(&self, id: u64, name: &str) -> bool {
        self.file.entities.get(&id).is_some_and(|e| e.records.iter().any(|r| r.name == name))
    }

    /// Enters entity `id` for a recursive conversion: fails on a reference cycle or
    /// when the reference chain is deeper than the limit.
    pub(crate) fn enter(&self, id: u64) -> R<Guard<'_>> {
        let mut st = self.stack.try_borrow_mut().map_err(|_| "internal: reference stack busy".to_string())?;
        if let Some(pos) = st.iter().position(|&x| x == id) {
            let chain: Vec<String> = st[pos..].iter().chain(std::iter::once(&id)).map(|x| format!("#{x}")).collect();
            return Err(format!("reference cycle {} (at {})", chain.join(" → "), self.describe(id)));
        }
        if st.len() >= self.limits.max_reference_depth {
            return Err(format!("{}: references nested deeper than the limit of {} levels", self.describe(id), self.limits.max_reference_depth));
        }
        st.push(id);
        Ok(Guard { stack: &self.stack })
    }

    // -----------------------------------------------------------------------
    // primitives

    pub(crate) fn point(&self, id: u64, from: u64) -> R<V3> {
        let a = self.simple(id, from)?;
        if a.name != "CARTESIAN_POINT" {
            return Err(format!("{} refers to {}, expected a CARTESIAN_POINT", self.describe(from), a.ctx()));
        }
        let c = a.reals(1, "coordinates")?;
        match c.len() {
            1 => Ok([c[0], 0.0, 0.0]),
            2 => Ok([c[0], c[1], 0.0]),
            3 => Ok([c[0], c[1], c[2]]),
            n => Err(format!("{}: {n} coordinates", a.ctx())),
        }
    }

    pub(crate) fn direction(&self, id: u64, from: u64) -> R<V3> {
        let a = self.simple(id, from)?;
        if a.name != "DIRECTION" {
            return Err(format!("{} refers to {}, expected a DIRECTION", self.describe(from), a.ctx()));
        }
        let c = a.reals(1, "direction_ratios")?;
        let v = match c.len() {
            1 => [c[0], 0.0, 0.0],
            2 => [c[0], c[1], 0.0],
            3 => [c[0], c[1], c[2]],
            n => return Err(format!("{}: {n} direction ratios", a.ctx())),
        };
        super::geom::unit(v).ok_or_else(|| format!("{}: zero-length direction", a.ctx()))
    }

    /// A VECTOR: direction times magnitude.
    pub(crate) fn vector(&self, id: u64, from: u64) -> R<V3> {
        let a = self.simple(id, from)?;
        match a.name {
            "VECTOR" => {
                let d = self.direction(a.reference(1, "orientation")?, id)?;
                let m = a.real(2, "magnitude")?;
                Ok(super::geom::scale(d, m))
            }
            "DIRECTION" => self.direction(id, from),
            _ => Err(format!("{} refers to {}, expected a VECTOR", self.describe(from), a.ctx())),
        }
    }

    /// AXIS2_PLACEMENT_3D (or _2D, in the z = 0 plane).
    pub(crate) fn frame(&self, id: u64, from: u64) -> R<Frame> {
        let a = self.simple(id, from)?;
        match a.name {
            "AXIS2_PLACEMENT_3D" => {
                let o = self.point(a.reference(1, "location")?, id)?;
                let axis = match a.opt_ref(2, "axis")? {
                    Some(r) => Some(self.direction(r, id)?),
                    None => None,
                };
                let rd = match a.opt_ref(3, "ref_direction")? {
                    Some(r) => Some(self.direction(r, id)?),
                    None => None,
                };
                Frame::new(o, axis, rd).ok_or_else(|| format!("{}: degenerate axes", a.ctx()))
            }
            "AXIS2_PLACEMENT_2D" => {
                let o = self.point(a.reference(1, "location")?, id)?;
                let rd = match a.opt_ref(2, "ref_direction")? {
                    Some(r) => Some(self.direction(r, id)?),
                    None => None,
                };
                Frame::new(o, None, rd).ok_or_else(|| format!("{}: degenerate axes", a.ctx()))
            }
            _ => Err(format!("{} refers to {}, expected an AXIS2_PLACEMENT_3D", self.describe(from), a.ctx())),
        }
    }

    fn points(&self, ids: &[u64], from: u64) -> R<Vec<V3>> {
        ids.iter().map(|&p| self.point(p, from)).collect()
    }

    // -----------------------------------------------------------------------
    // curves

    /// Converts a curve entity.
    pub(crate) fn curve(&self, id: u64, from: u64) -> R<Curve> {
        let e = self.entity(id, from)?;
        let _g = self.enter(id)?;
        if e.complex || self.has(id, "B_SPLINE_CURVE_WITH_KNOTS") || self.is_bspline_curve_name(e) {
            return self.bspline_curve(id);
        }
        let a = self.simple(id, from)?;
        let pos_frame = |i: usize| -> R<Frame> { self.frame(a.reference(i, "position")?, id) };
        match a.name {
            "LINE" => {
                let p = self.point(a.reference(1, "pnt")?, id)?;
                let d = self.vector(a.reference(2, "dir")?, id)?;
                if super::geom::norm(d) == 0.0 {
                    return Err(format!("{}: zero-length direction vector", a.ctx()));
                }
                Ok(Curve::Line { p, d })
            }
            "CIRCLE" => {
                let f = pos_frame(1)?;
                let r = a.real(2, "radius")?;
                if r <= 0.0 {
                    return Err(format!("{}: radius {r} is not positive", a.ctx()));
                }
                Ok(Curve::Circle { f, r })
            }
            "ELLIPSE" => {
                let f = pos_frame(1)?;
                let (ra, rb) = (a.real(2, "semi_axis_1")?, a.real(3, "semi_axis_2")?);
                if ra <= 0.0 || rb <= 0.0 {
                    return Err(format!("{}: semi-axes must be positive", a.ctx()));
                }
                Ok(Curve::Ellipse { f, a: ra, b: rb })
            }
            "HYPERBOLA" => {
                let f = pos_frame(1)?;
                Ok(Curve::Hyperbola { f, a: a.real(2, "semi_axis")?, b: a.real(3, "semi_imag_axis")? })
            }
            "PARABOLA" => {
                let f = pos_frame(1)?;
                Ok(Curve::Parabola { f, fl: a.real(2, "focal_dist")? })
            }
            "POLYLINE" => {
                let pts = self.points(&a.refs(1, "points")?, id)?;
                if pts.len() < 2 {
                    return Err(format!("{}: fewer than 2 points", a.ctx()));
                }
                Ok(Curve::Polyline(pts))
            }
            "TRIMMED_CURVE" => self.curve(a.reference(1, "basis_curve")?, id),
            "SURFACE_CURVE" | "SEAM_CURVE" | "INTERSECTION_CURVE" | "BOUNDED_SURFACE_CURVE" => self.curve(a.reference(1, "curve_3d")?, id),
            "PCURVE" => {
                let surf = self.surface(a.reference(1, "basis_surface")?, id)?;
                let rep = self.simple(a.reference(2, "reference_to_curve")?, id)?;
                let items = rep.refs(1, "items")?;
                let first = *items.first().ok_or_else(|| format!("{}: no curve in the representation", rep.ctx()))?;
                let c2 = self.curve(first, rep.id)?;
                Ok(Curve::OnSurface { surf: Box::new(surf), c2: Box::new(c2) })
            }
            other => Err(format!("{}: curve type {other} is not supported", a.ctx())),
        }
    }

    fn is_bspline_curve_name(&self, e: &Entity) -> bool {
        e.records.iter().any(|r| matches!(r.name.as_str(), "BEZIER_CURVE" | "UNIFORM_CURVE" | "QUASI_UNIFORM_CURVE" | "B_SPLINE_CURVE"))
    }

    fn bspline_curve(&self, id: u64) -> R<Curve> {
        let e = self.entity(id, 0)?;
        let desc = self.describe(id);
        // attributes of b_spline_curve: degree, control_points_list, curve_form, closed_curve, self_intersect
        let (base, kn, kind): (Args, Option<(Args, usize)>, &str) = if e.complex {
            let base = self.part(id, "B_SPLINE_CURVE").ok_or_else(|| format!("{desc}: complex curve without a B_SPLINE_CURVE record is not supported"))?;
            let kind = self.knot_kind_complex(id, "CURVE");
            (base, self.part(id, "B_SPLINE_CURVE_WITH_KNOTS").map(|k| (k, 0)), kind)
        } else {
            let a = self.simple(id, 0)?;
            // the simple form has the name first: shift by one
            let kind = match a.name {
                "B_SPLINE_CURVE_WITH_KNOTS" => "KNOTS",
                "BEZIER_CURVE" => "BEZIER",
                "UNIFORM_CURVE" => "UNIFORM",
                "QUASI_UNIFORM_CURVE" => "QUASI_UNIFORM",
                other => return Err(format!("{desc}: curve type {other} is not supported")),
            };
            let kn = if kind == "KNOTS" { Some((a, 6)) } else { None };
            (Args { p: &a.p[1.min(a.p.len())..], off: 1, ..a }, kn, kind)
        };
        let p = base.int(0, "degree")?;
        if !(1..=64).contains(&p) {
            return Err(format!("{desc}: degree {p} is out of range 1..=64"));
        }
        let p = p as usize;
        let poles = self.points(&base.refs(1, "control_points_list")?, id)?;
        let n = poles.len();
        let knots = self.knot_vector(&desc, kind, kn, p, n)?;
        let weights = match self.part(id, "RATIONAL_B_SPLINE_CURVE") {
            Some(w) => Some(w.reals(0, "weights_data")?),
            None => None,
        };
        let (hp, rational) = homogeneous(&desc, &poles, weights.as_deref())?;
        Ok(Curve::BSpline(BsCurve { p, knots, poles: hp, rational }))
    }

    fn knot_kind_complex(&self, id: u64, what: &str) -> &'static str {
        let (k, b, u, q) = match what {
            "CURVE" => ("B_SPLINE_CURVE_WITH_KNOTS", "BEZIER_CURVE", "UNIFORM_CURVE", "QUASI_UNIFORM_CURVE"),
            _ => ("B_SPLINE_SURFACE_WITH_KNOTS", "BEZIER_SURFACE", "UNIFORM_SURFACE", "QUASI_UNIFORM_SURFACE"),
        };
        if self.has(id, k) {
            "KNOTS"
        } else if self.has(id, b) {
            "BEZIER"
        } else if self.has(id, u) {
            "UNIFORM"
        } else if self.has(id, q) {
            "QUASI_UNIFORM"
        } else {
            "NONE"
        }
    }

    /// Full knot vector from explicit knots (`kn` = record and index of the
    /// multiplicities) or from the implicit rule of the subtype.
    fn knot_vector(&self, desc: &str, kind: &str, kn: Option<(Args, usize)>, p: usize, n: usize) -> R<Vec<f64>> {
        if n < p + 1 {
            return Err(format!("{desc}: {n} control points are too few for degree {p}"));
        }
        let knots = match (kind, kn) {
            ("KNOTS", Some((k, at))) => {
                let mults = k.ints(at, "knot_multiplicities")?;
                let vals = k.reals(at + 1, "knots")?;
                expand_knots(&mults, &vals, n + p + 1).ok_or_else(|| {
                    format!("{desc}: the knots do not fit {n} control points of degree {p} (multiplicities must sum to {}, knots be sorted)", n + p + 1)
                })?
            }
            ("BEZIER", _) => {
                if !(n - 1).is_multiple_of(p) {
                    return Err(format!("{desc}: Bezier control point count {n} does not fit degree {p}"));
                }
                let segs = (n - 1) / p;
                let mut k = vec![0.0; p + 1];
                for s in 1..segs {
                    k.extend(std::iter::repeat_n(s as f64, p));
                }
                k.extend(std::iter::repeat_n(segs as f64, p + 1));
                k
            }
            ("UNIFORM", _) => (0..n + p + 1).map(|i| i as f64 - p as f64).collect(),
            ("QUASI_UNIFORM", _) => {
                let mut k = vec![0.0; p + 1];
                for s in 1..(n - p) {
                    k.push(s as f64);
                }
                k.extend(std::iter::repeat_n((n - p) as f64, p + 1));
                k
            }
            _ => return Err(format!("{desc}: B-spline without knots (unsupported subtype)")),
        };
        if knots.len() != n + p + 1 {
            return Err(format!("{desc}: the knot multiplicities sum to {}, expected control points + degree + 1 = {}", knots.len(), n + p + 1));
        }
        if knots[p] >= knots[n] {
            return Err(format!("{desc}: empty parameter range"));
        }
        Ok(knots)
    }

    // -----------------------------------------------------------------------
    // surfaces

    /// Converts a surface entity.
    pub(crate) fn surface(&self, id: u64, from: u64) -> R<Surface> {
        let e = self.entity(id, from)?;
        let _g = self.enter(id)?;
        if e.complex || self.has(id, "B_SPLINE_SURFACE_WITH_KNOTS") {
            return self.bspline_surface(id);
        }
        let a = self.simple(id, from)?;
        let pos = || -> R<Frame> { self.frame(a.reference(1, "position")?, id) };
        let positive = |i: usize, what: &str| -> R<f64> {
            let v = a.real(i, what)?;
            if v > 0.0 {
                Ok(v)
            } else {
                Err(format!("{}: {what} {v} is not positive", a.ctx()))
            }
        };
        match a.name {
            "PLANE" => Ok(Surface::Plane { f: pos()? }),
            "CYLINDRICAL_SURFACE" => Ok(Surface::Cylinder { f: pos()?, r: positive(2, "radius")? }),
            "CONICAL_SURFACE" => {
                let f = pos()?;
                let r = a.real(2, "radius")?;
                if r < 0.0 {
                    return Err(format!("{}: radius {r} is negative", a.ctx()));
                }
                let ang = a.real(3, "semi_angle")? * self.angle_factor.get();
                if !(ang.abs() > 0.0 && ang.abs() < std::f64::consts::FRAC_PI_2) {
                    return Err(format!("{}: semi-angle {ang} rad is outside (0, π/2)", a.ctx()));
                }
                Ok(Surface::Cone { f, r, tan: ang.tan(), semi_angle: ang })
            }
            "SPHERICAL_SURFACE" => Ok(Surface::Sphere { f: pos()?, r: positive(2, "radius")? }),
            "TOROIDAL_SURFACE" | "DEGENERATE_TOROIDAL_SURFACE" => {
                Ok(Surface::Torus { f: pos()?, big: a.real(2, "major_radius")?, small: positive(3, "minor_radius")? })
            }
            "SURFACE_OF_LINEAR_EXTRUSION" => {
                let curve = self.curve(a.reference(1, "swept_curve")?, id)?;
                let d = self.vector(a.reference(2, "extrusion_axis")?, id)?;
                if super::geom::norm(d) == 0.0 {
                    return Err(format!("{}: zero extrusion vector", a.ctx()));
                }
                Ok(Surface::Extrusion { curve: Box::new(curve), d })
            }
            "SURFACE_OF_REVOLUTION" => {
                let curve = self.curve(a.reference(1, "swept_curve")?, id)?;
                let ax = self.simple(a.reference(2, "axis_position")?, id)?;
                if ax.name != "AXIS1_PLACEMENT" {
                    return Err(format!("{}: axis_position {} is not an AXIS1_PLACEMENT", a.ctx(), ax.ctx()));
                }
                let o = self.point(ax.reference(1, "location")?, ax.id)?;
                let dir = match ax.opt_ref(2, "axis")? {
                    Some(d) => self.direction(d, ax.id)?,
                    None => [0.0, 0.0, 1.0],
                };
                Ok(Surface::Revolution { curve: Box::new(curve), o, a: dir })
            }
            "OFFSET_SURFACE" => {
                let base = self.surface(a.reference(1, "basis_surface")?, id)?;
                let dist = a.real(2, "distance")?;
                // an offset of an offset is one offset by the summed distance
                Ok(match base {
                    Surface::Offset { base: inner, dist: d0 } => Surface::Offset { base: inner, dist: d0 + dist },
                    other => Surface::Offset { base: Box::new(other), dist },
                })
            }
            "RECTANGULAR_TRIMMED_SURFACE" => self.surface(a.reference(1, "basis_surface")?, id),
            "B_SPLINE_SURFACE_WITH_KNOTS" | "BEZIER_SURFACE" | "UNIFORM_SURFACE" | "QUASI_UNIFORM_SURFACE" => self.bspline_surface(id),
            other => Err(format!("{}: surface type {other} is not supported", a.ctx())),
        }
    }

    fn bspline_surface(&self, id: u64) -> R<Surface> {
        let e = self.entity(id, 0)?;
        let desc = self.describe(id);
        // b_spline_surface: u_degree, v_degree, control_points_list, surface_form, u_closed, v_closed, self_intersect
        let (base, kn, kind): (Args, Option<(Args, usize)>, &str) = if e.complex {
            let base =
                self.part(id, "B_SPLINE_SURFACE").ok_or_else(|| format!("{desc}: complex surface without a B_SPLINE_SURFACE record is not supported"))?;
            let kind = self.knot_kind_complex(id, "SURFACE");
            (base, self.part(id, "B_SPLINE_SURFACE_WITH_KNOTS").map(|k| (k, 0)), kind)
        } else {
            let a = self.simple(id, 0)?;
            let kind = match a.name {
                "B_SPLINE_SURFACE_WITH_KNOTS" => "KNOTS",
                "BEZIER_SURFACE" => "BEZIER",
                "UNIFORM_SURFACE" => "UNIFORM",
                "QUASI_UNIFORM_SURFACE" => "QUASI_UNIFORM",
                other => return Err(format!("{desc}: surface type {other} is not supported")),
            };
            let shifted = Args { p: &a.p[1.min(a.p.len())..], off: 1, ..a };
            let kn = if kind == "KNOTS" { Some((shifted, 7)) } else { None };
            (shifted, kn, kind)
        };
        let pu = base.int(0, "u_degree")?;
        let pv = base.int(1, "v_degree")?;
        if !(1..=64).contains(&pu) || !(1..=64).contains(&pv) {
            return Err(format!("{desc}: degrees ({pu}, {pv}) are out of range 1..=64"));
        }
        let (pu, pv) = (pu as usize, pv as usize);
        let grid = base.ref_grid(2, "control_points_list")?;
        let nu = grid.len();
        let nv = grid.first().map_or(0, Vec::len);
        if grid.iter().any(|r| r.len() != nv) {
            return Err(format!("{desc}: control point rows have different lengths"));
        }
        let flat: Vec<u64> = grid.iter().flatten().copied().collect();
        let poles = self.points(&flat, id)?;
        let (ku, kv) = match (kind, kn) {
            ("KNOTS", Some((k, at))) => {
                let um = k.ints(at, "u_multiplicities")?;
                let vm = k.ints(at + 1, "v_multiplicities")?;
                let uk = k.reals(at + 2, "u_knots")?;
                let vk = k.reals(at + 3, "v_knots")?;
                let ku = expand_knots(&um, &uk, nu + pu + 1).ok_or_else(|| {
                    format!("{desc}: the u knots do not fit {nu} control points of degree {pu} (multiplicities must sum to {}, knots be sorted)", nu + pu + 1)
                })?;
                let kv = expand_knots(&vm, &vk, nv + pv + 1).ok_or_else(|| {
                    format!("{desc}: the v knots do not fit {nv} control points of degree {pv} (multiplicities must sum to {}, knots be sorted)", nv + pv + 1)
                })?;
                (ku, kv)
            }
            (k, _) => (self.knot_vector(&desc, k, None, pu, nu)?, self.knot_vector(&desc, k, None, pv, nv)?),
        };
        for (dir, knots, p, n) in [("u", &ku, pu, nu), ("v", &kv, pv, nv)] {
            if n < p + 1 {
                return Err(format!("{desc}: {n} control points along {dir} are too few for degree {p}"));
            }
            if knots.len() != n + p + 1 {
                return Err(format!("{desc}: the {dir} knot multiplicities sum to {}, expected control points + degree + 1 = {}", knots.len(), n + p + 1));
            }
            if knots[p] >= knots[n] {
                return Err(format!("{desc}: empty {dir} parameter range"));
            }
        }
        let weights = match self.part(id, "RATIONAL_B_SPLINE_SURFACE") {
            Some(w) => {
                let g = w.real_grid(0, "weights_data")?;
                if g.len() != nu || g.iter().any(|r| r.len() != nv) {
                    return Err(format!("{desc}: the weights do not match the control net ({nu} × {nv})"));
                }
                Some(g.into_iter().flatten().collect::<Vec<f64>>())
            }
            None => None,
        };
        let (hp, rational) = homogeneous(&desc, &poles, weights.as_deref())?;
        let mut s = BsSurface { pu, pv, ku, kv, nu, nv, poles: hp, rational, closed: [false, false], seeds: OnceCell::new() };
        s.closed = [bspline_closed(&s, 0), bspline_closed(&s, 1)];
        Ok(Surface::BSpline(s))
    }
}

/// Homogeneous poles; `rational` is true when the weights are not all equal.
fn homogeneous(desc: &str, poles: &[V3], weights: Option<&[f64]>) -> R<(Vec<[f64; 4]>, bool)> {
    match weights {
        None => Ok((poles.iter().map(|p| [p[0], p[1], p[2], 1.0]).collect(), false)),
        Some(w) => {
            if w.len() != poles.len() {
                return Err(format!("{desc}: {} weights for {} control points", w.len(), poles.len()));
            }
            if w.iter().any(|&x| !(x > 0.0 && x.is_finite())) {
                return Err(format!("{desc}: weights must be positive"));
            }
            let w0 = w[0];
            let rational = w.iter().any(|&x| (x - w0).abs() > 1e-12 * w0.abs());
            Ok((poles.iter().zip(w).map(|(p, &x)| [p[0] * x, p[1] * x, p[2] * x, x]).collect(), rational))
        }
    }
}
