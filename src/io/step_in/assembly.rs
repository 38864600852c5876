//! Product structure: which B-rep solids a file holds, where each occurrence sits,
//! and in which length unit.
//!
//! Representations (`*SHAPE_REPRESENTATION`) are grouped when a plain
//! `SHAPE_REPRESENTATION_RELATIONSHIP` says they share coordinates. Placements come
//! from `CONTEXT_DEPENDENT_SHAPE_REPRESENTATION` → `REPRESENTATION_RELATIONSHIP_WITH_TRANSFORMATION`
//! → `ITEM_DEFINED_TRANSFORMATION` (a pair of `AXIS2_PLACEMENT_3D`, or a
//! `CARTESIAN_TRANSFORMATION_OPERATOR_3D`), with the `NEXT_ASSEMBLY_USAGE_OCCURRENCE`
//! telling which side is the component, and from `MAPPED_ITEM`s. Each path from a
//! root representation to a solid is one occurrence of that solid.
//!
//! A representation that only a `SHAPE_ASPECT` or `PROPERTY_DEFINITION` uses (the
//! CAx-IF validation properties of a solid: a `SHAPE_REPRESENTATION` holding the
//! solid again) places nothing: as in OpenCASCADE's reader, a solid is instanced
//! once per assembly occurrence of the product whose representation holds it, never
//! once per representation or property that refers to it. Within one occurrence a
//! solid held by several representations of the same coordinates counts once.
use super::build::{param_real, Reader, R};
use super::geom::{Frame, V3};
use crate::mesh::LengthUnit;
use std::collections::{BTreeMap, HashMap};

/// `p' = m·p + t` (row-major `m`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Affine {
    pub m: [[f64; 3]; 3],
    pub t: V3,
}

impl Affine {
    pub(crate) fn identity() -> Affine {
        Affine { m: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], t: [0.0; 3] }
    }
    pub(crate) fn scaling(k: f64) -> Affine {
        Affine { m: [[k, 0.0, 0.0], [0.0, k, 0.0], [0.0, 0.0, k]], t: [0.0; 3] }
    }
    /// Maps frame-local coordinates to the frame's parent coordinates; the frame's
    /// origin is scaled by `k` (unit conversion of its representation).
    pub(crate) fn from_frame(f: &Frame, k: f64) -> Affine {
        Affine { m: [[f.x[0], f.y[0], f.z[0]], [f.x[1], f.y[1], f.z[1]], [f.x[2], f.y[2], f.z[2]]], t: [f.o[0] * k, f.o[1] * k, f.o[2] * k] }
    }
    pub(crate) fn apply(&self, p: V3) -> V3 {
        let m = &self.m;
        [
            m[0][0] * p[0] + m[0][1] * p[1] + m[0][2] * p[2] + self.t[0],
            m[1][0] * p[0] + m[1][1] * p[1] + m[1][2] * p[2] + self.t[1],
            m[2][0] * p[0] + m[2][1] * p[1] + m[2][2] * p[2] + self.t[2],
        ]
    }
    /// The linear part applied to a vector.
    pub(crate) fn apply_vec(&self, v: V3) -> V3 {
        let m = &self.m;
        [m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2], m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2], m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2]]
    }
    pub(crate) fn det(&self) -> f64 {
        let m = &self.m;
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    }
    /// Uniform scale factor (cube root of |det|).
    pub(crate) fn scale_factor(&self) -> f64 {
        self.det().abs().cbrt()
    }
    /// `self ∘ other`
    pub(crate) fn then_after(&self, other: &Affine) -> Affine {
        let mut m = [[0.0; 3]; 3];
        for (i, row) in m.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = (0..3).map(|k| self.m[i][k] * other.m[k][j]).sum();
            }
        }
        Affine { m, t: self.apply(other.t) }
    }
    pub(crate) fn inverse(&self) -> Option<Affine> {
        let d = self.det();
        if !(d.abs() > 1e-300) || !d.is_finite() {
            return None;
        }
        let m = &self.m;
        let inv = [
            [(m[1][1] * m[2][2] - m[1][2] * m[2][1]) / d, (m[0][2] * m[2][1] - m[0][1] * m[2][2]) / d, (m[0][1] * m[1][2] - m[0][2] * m[1][1]) / d],
            [(m[1][2] * m[2][0] - m[1][0] * m[2][2]) / d, (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / d, (m[0][2] * m[1][0] - m[0][0] * m[1][2]) / d],
            [(m[1][0] * m[2][1] - m[1][1] * m[2][0]) / d, (m[0][1] * m[2][0] - m[0][0] * m[2][1]) / d, (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / d],
        ];
        let a = Affine { m: inv, t: [0.0; 3] };
        let t = a.apply_vec(self.t);
        Some(Affine { m: inv, t: [-t[0], -t[1], -t[2]] })
    }
}

/// One occurrence of a B-rep solid (or shell) in model coordinates.
#[derive(Clone, Debug)]
pub(crate) struct Instance {
    /// the MANIFOLD_SOLID_BREP / BREP_WITH_VOIDS / SHELL_BASED_SURFACE_MODEL / shell entity
    pub solid: u64,
    /// local → model coordinates (including the unit conversion)
    pub world: Affine,
    /// radians per plane-angle unit of the solid's representation
    pub angle_factor: f64,
    /// how the occurrence was reached (for notes)
    pub path: String,
}

/// The product structure of a file.
pub(crate) struct Structure {
    pub instances: Vec<Instance>,
    pub unit: LengthUnit,
    pub notes: Vec<String>,
    /// metres per model unit (`None` for a unitless model)
    pub model_factor: Option<f64>,
}

struct Rep {
    items: Vec<u64>,
    context: Option<u64>,
}

/// Solid-like items that carry faces.
pub(crate) fn is_solid_item(name: &str) -> bool {
    matches!(
        name,
        "MANIFOLD_SOLID_BREP" | "BREP_WITH_VOIDS" | "FACETED_BREP" | "SHELL_BASED_SURFACE_MODEL" | "FACE_BASED_SURFACE_MODEL" | "CLOSED_SHELL" | "OPEN_SHELL"
    )
}

/// Shape representations (not the relationship entities whose names end alike).
fn is_rep_name(name: &str) -> bool {
    name.ends_with("SHAPE_REPRESENTATION") && name != "CONTEXT_DEPENDENT_SHAPE_REPRESENTATION"
}

fn find(parent: &mut HashMap<u64, u64>, x: u64) -> u64 {
    let mut r = x;
    let mut steps = 0usize;
    while let Some(&p) = parent.get(&r) {
        if p == r || steps > parent.len() {
            break;
        }
        r = p;
        steps += 1;
    }
    // path compression
    let mut y = x;
    while let Some(&p) = parent.get(&y) {
        if p == r || p == y {
            break;
        }
        parent.insert(y, r);
        y = p;
    }
    r
}

fn unite(parent: &mut HashMap<u64, u64>, a: u64, b: u64) {
    let ra = find(parent, a);
    let rb = find(parent, b);
    if ra != rb {
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent.insert(hi, lo);
    }
}

fn si_prefix(p: &str) -> Option<f64> {
    Some(match p {
        "EXA" => 1e18,
        "PETA" => 1e15,
        "TERA" => 1e12,
        "GIGA" => 1e9,
        "MEGA" => 1e6,
        "KILO" => 1e3,
        "HECTO" => 1e2,
        "DECA" => 1e1,
        "DECI" => 1e-1,
        "CENTI" => 1e-2,
        "MILLI" => 1e-3,
        "MICRO" => 1e-6,
        "NANO" => 1e-9,
        "PICO" => 1e-12,
        "FEMTO" => 1e-15,
        "ATTO" => 1e-18,
        _ => return None,
    })
}

/// Base-unit factor of a unit entity (metres for lengths, radians for angles).
pub(crate) fn unit_factor(rd: &Reader, id: u64, from: u64) -> R<f64> {
    let _g = rd.enter(id)?;
    let e = rd.entity(id, from)?;
    let desc = rd.describe(id);
    if let Some(si) = rd.part(id, "SI_UNIT") {
        // complex: SI_UNIT(prefix, name); simple SI_UNIT(dimensions, prefix, name)
        let base = if e.complex { 0 } else { 1 };
        let prefix = match si.p.get(base) {
            Some(super::parse::Param::Enum(p)) => si_prefix(p).ok_or_else(|| format!("{desc}: unknown SI prefix .{p}."))?,
            _ => 1.0,
        };
        return Ok(prefix);
    }
    if let Some(cb) = rd.part(id, "CONVERSION_BASED_UNIT") {
        let m = cb.reference(1, "conversion_factor")?;
        let mw = rd.entity(m, id)?;
        let rec = mw
            .records
            .iter()
            .find(|r| r.name.ends_with("MEASURE_WITH_UNIT"))
            .ok_or_else(|| format!("{}: conversion factor {} is not a MEASURE_WITH_UNIT", desc, rd.describe(m)))?;
        let value = rec.params.first().and_then(param_real).ok_or_else(|| format!("{}: conversion value is not a number", rd.describe(m)))?;
        let unit = match rec.params.get(1) {
            Some(super::parse::Param::Ref(u)) => *u,
            _ => return Err(format!("{}: conversion unit is not a reference", rd.describe(m))),
        };
        let f = unit_factor(rd, unit, m)?;
        let out = value * f;
        if !(out.is_finite() && out > 0.0) {
            return Err(format!("{desc}: conversion factor {out} is not positive"));
        }
        return Ok(out);
    }
    Err(format!("{desc}: unsupported unit definition"))
}

/// (metres per length unit, radians per angle unit) of a representation context.
fn context_units(rd: &Reader, ctx: u64, from: u64) -> R<(Option<f64>, Option<f64>)> {
    rd.entity(ctx, from)?;
    let Some(ua) = rd.part(ctx, "GLOBAL_UNIT_ASSIGNED_CONTEXT") else {
        return Ok((None, None));
    };
    let units = ua.refs(0, "units")?;
    let (mut len, mut ang) = (None, None);
    for u in units {
        if rd.has(u, "LENGTH_UNIT") {
            len = Some(unit_factor(rd, u, ctx)?);
        } else if rd.has(u, "PLANE_ANGLE_UNIT") {
            ang = Some(unit_factor(rd, u, ctx)?);
        } else {
            rd.entity(u, ctx)?;
        }
    }
    Ok((len, ang))
}

/// Maps a length factor to a [`LengthUnit`] and the scale from file units to it.
pub(crate) fn length_unit(f: f64) -> (LengthUnit, f64, Option<String>) {
    let near = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b;
    if near(f, 1e-3) {
        (LengthUnit::Millimetre, 1.0, None)
    } else if near(f, 1.0) {
        (LengthUnit::Metre, 1.0, None)
    } else if near(f, 0.0254) {
        (LengthUnit::Inch, 1.0, None)
    } else {
        let name = if near(f, 1e-2) {
            "centimetre".to_string()
        } else if near(f, 0.3048) {
            "foot".to_string()
        } else if near(f, 1e-6) {
            "micrometre".to_string()
        } else {
            format!("{f} m")
        };
        (
            LengthUnit::Millimetre,
            f / 1e-3,
            Some(format!("the file's length unit ({name}) has no LengthUnit variant: coordinates were converted to millimetres (× {})", f / 1e-3)),
        )
    }
}

/// Reads the product structure; coordinates in `target` when given (and the file
/// has a length unit), else in the file's unit ([`length_unit`]).
pub(crate) fn structure(rd: &Reader, target: Option<LengthUnit>) -> R<Structure> {
    let mut ids: Vec<u64> = rd.file.entities.keys().copied().collect();
    ids.sort_unstable();
    let mut notes = Vec::new();

    // representations
    let mut reps: BTreeMap<u64, Rep> = BTreeMap::new();
    for &id in &ids {
        let e = &rd.file.entities[&id];
        let rec = if e.complex {
            if !e.records.iter().any(|r| is_rep_name(&r.name)) {
                continue;
            }
            match rd.part(id, "REPRESENTATION") {
                Some(r) => r,
                None => continue,
            }
        } else {
            match e.records.first() {
                Some(r) if is_rep_name(&r.name) => match rd.part(id, &r.name) {
                    Some(a) => a,
                    None => continue,
                },
                _ => continue,
            }
        };
        let items = rec.refs(1, "items")?;
        let context = rec.opt_ref(2, "context_of_items")?;
        reps.insert(id, Rep { items, context });
    }

    // units per representation
    let mut ctx_cache: HashMap<u64, (Option<f64>, Option<f64>)> = HashMap::new();
    let mut rep_units: HashMap<u64, (Option<f64>, Option<f64>)> = HashMap::new();
    for (&id, rep) in &reps {
        let u = match rep.context {
            Some(c) => match ctx_cache.get(&c) {
                Some(u) => *u,
                None => {
                    let u = context_units(rd, c, id)?;
                    ctx_cache.insert(c, u);
                    u
                }
            },
            None => (None, None),
        };
        rep_units.insert(id, u);
    }

    // same-coordinate groups
    let mut parent: HashMap<u64, u64> = reps.keys().map(|&k| (k, k)).collect();
    // transform relationships: (relationship id, rep_1, rep_2, operator)
    let mut rrwt: Vec<(u64, u64, u64, u64)> = Vec::new();
    for &id in &ids {
        let e = &rd.file.entities[&id];
        if e.complex {
            if let (Some(rr), Some(tr)) = (rd.part(id, "REPRESENTATION_RELATIONSHIP"), rd.part(id, "REPRESENTATION_RELATIONSHIP_WITH_TRANSFORMATION")) {
                let r1 = rr.reference(2, "rep_1")?;
                let r2 = rr.reference(3, "rep_2")?;
                let op = tr.reference(0, "transformation_operator")?;
                rrwt.push((id, r1, r2, op));
            }
        } else if let Some(r) = e.records.first() {
            if r.name == "SHAPE_REPRESENTATION_RELATIONSHIP" || r.name == "REPRESENTATION_RELATIONSHIP" {
                let a = rd.simple(id, 0)?;
                let r1 = a.reference(2, "rep_1")?;
                let r2 = a.reference(3, "rep_2")?;
                rd.entity(r1, id)?;
                rd.entity(r2, id)?;
                if reps.contains_key(&r1) && reps.contains_key(&r2) {
                    unite(&mut parent, r1, r2);
                }
            }
        }
    }
    let group = |parent: &mut HashMap<u64, u64>, r: u64| find(parent, r);

    // product definition → representations (via PRODUCT_DEFINITION_SHAPE + SHAPE_DEFINITION_REPRESENTATION)
    let mut pd_reps: HashMap<u64, Vec<u64>> = HashMap::new();
    // PRODUCT_DEFINITION_SHAPE → its definition
    let mut pds_def: HashMap<u64, u64> = HashMap::new();
    // relationship → PDS (from CONTEXT_DEPENDENT_SHAPE_REPRESENTATION)
    let mut cdsr: HashMap<u64, u64> = HashMap::new();
    for &id in &ids {
        let e = &rd.file.entities[&id];
        if e.complex {
            continue;
        }
        let Some(r) = e.records.first() else { continue };
        match r.name.as_str() {
            "PRODUCT_DEFINITION_SHAPE" => {
                let a = rd.simple(id, 0)?;
                if let Some(d) = a.opt_ref(2, "definition")? {
                    pds_def.insert(id, d);
                }
            }
            "CONTEXT_DEPENDENT_SHAPE_REPRESENTATION" => {
                let a = rd.simple(id, 0)?;
                cdsr.insert(a.reference(0, "representation_relation")?, a.reference(1, "represented_product_relation")?);
            }
            _ => {}
        }
    }
    // representations of products, and those only shape aspects / properties use
    let mut product_reps: std::collections::HashSet<u64> = std::collections::HashSet::new();
    let mut aspect_reps: std::collections::HashSet<u64> = std::collections::HashSet::new();
    for &id in &ids {
        if let Some(a) = rd.part(id, "SHAPE_DEFINITION_REPRESENTATION") {
            let pds = a.reference(0, "definition")?;
            let rep = a.reference(1, "used_representation")?;
            if let Some(&pd) = pds_def.get(&pds) {
                pd_reps.entry(pd).or_default().push(rep);
                product_reps.insert(rep);
            } else if rd.has(pds, "SHAPE_ASPECT") || rd.has(pds, "PROPERTY_DEFINITION") {
                aspect_reps.insert(rep);
            }
        }
    }

    // edges parent group → child group
    struct Link {
        parent: u64,
        child: u64,
        t: Affine,
        via: u64,
    }
    let mut links: Vec<Link> = Vec::new();
    let k_of = |rep: u64, model_f: Option<f64>| -> f64 {
        match (rep_units.get(&rep).and_then(|u| u.0), model_f) {
            (Some(f), Some(m)) => f / m,
            _ => 1.0,
        }
    };

    // model unit: the most common length unit among representations holding solids
    let mut counts: BTreeMap<u64, (f64, usize)> = BTreeMap::new();
    for (&id, rep) in &reps {
        let holds_solid = rep.items.iter().any(|&it| rd.file.entities.get(&it).and_then(|e| e.records.first()).is_some_and(|r| is_solid_item(&r.name)));
        if holds_solid {
            if let Some(f) = rep_units.get(&id).and_then(|u| u.0) {
                let key = f.to_bits();
                counts.entry(key).or_insert((f, 0)).1 += 1;
            }
        }
    }
    let model_f = counts.values().max_by_key(|(_, c)| *c).map(|(f, _)| *f).or_else(|| {
        // no solid-bearing representation has a unit: fall back to any context
        rep_units.values().find_map(|u| u.0)
    });
    let (unit, unit_scale, unit_note) = match (model_f, target.and_then(|t| Some((t, t.metres()?)))) {
        (Some(f), Some((t, metres))) => (t, f / metres, None),
        (Some(f), None) => length_unit(f),
        (None, _) => {
            notes.push("no length unit found in the file: the model is unitless".to_string());
            (LengthUnit::Unitless, 1.0, None)
        }
    };
    if let Some(n) = unit_note {
        notes.push(n);
    }
    if counts.len() > 1 {
        notes.push(format!("representations use {} different length units; all were converted to {}", counts.len(), unit.short_name()));
    }
    // metres per model unit actually used for coordinates
    let model_factor = model_f.map(|f| f / unit_scale);

    for &(id, r1, r2, op) in &rrwt {
        rd.entity(r1, id)?;
        rd.entity(r2, id)?;
        if !(reps.contains_key(&r1) && reps.contains_key(&r2)) {
            notes.push(format!("{}: ignored, it does not relate two shape representations", rd.describe(id)));
            continue;
        }
        // which side is the component?
        let child_pd = cdsr.get(&id).and_then(|pds| pds_def.get(pds)).and_then(|&usage| {
            let a = rd.simple(usage, 0).ok()?;
            // PRODUCT_DEFINITION_USAGE family: id, name, description, relating, related, ...
            a.opt_ref(4, "related_product_definition").ok().flatten()
        });
        let (g1, g2) = (group(&mut parent, r1), group(&mut parent, r2));
        let mut child_is_1 = true;
        let mut decided = false;
        if let Some(pd) = child_pd {
            if let Some(rs) = pd_reps.get(&pd) {
                let gs: Vec<u64> = rs.iter().filter(|r| reps.contains_key(r)).map(|&r| group(&mut parent, r)).collect();
                if gs.contains(&g1) && !gs.contains(&g2) {
                    decided = true;
                } else if gs.contains(&g2) && !gs.contains(&g1) {
                    child_is_1 = false;
                    decided = true;
                }
            }
        }
        if !decided {
            notes.push(format!(
                "{}: could not tell the component from the assembly via NEXT_ASSEMBLY_USAGE_OCCURRENCE; rep_1 {} taken as the component",
                rd.describe(id),
                rd.describe(r1)
            ));
        }
        let (child, par) = if child_is_1 { (r1, r2) } else { (r2, r1) };
        let t = operator(rd, op, id, child_is_1, k_of(child, model_factor), k_of(par, model_factor))?;
        links.push(Link { parent: group(&mut parent, par), child: group(&mut parent, child), t, via: id });
    }
    // mapped items
    for (&rid, rep) in &reps {
        for &it in &rep.items {
            if let Some(mi) = rd.part(it, "MAPPED_ITEM") {
                let src = mi.reference(1, "mapping_source")?;
                let target = mi.reference(2, "mapping_target")?;
                let rm = rd
                    .part(src, "REPRESENTATION_MAP")
                    .ok_or_else(|| format!("{}: mapping source {} is not a REPRESENTATION_MAP", rd.describe(it), rd.describe(src)))?;
                let origin = rm.reference(0, "mapping_origin")?;
                let mapped = rm.reference(1, "mapped_representation")?;
                rd.entity(mapped, src)?;
                if !reps.contains_key(&mapped) {
                    notes.push(format!("{}: ignored, its mapped representation {} is not a shape representation", rd.describe(it), rd.describe(mapped)));
                    continue;
                }
                let kc = k_of(mapped, model_factor);
                let kp = k_of(rid, model_factor);
                let fo = Affine::from_frame(&rd.frame(origin, src)?, kc);
                let ft = placement_or_operator(rd, target, it, kp)?;
                let inv = fo.inverse().ok_or_else(|| format!("{}: degenerate mapping origin", rd.describe(src)))?;
                links.push(Link { parent: group(&mut parent, rid), child: group(&mut parent, mapped), t: ft.then_after(&inv), via: it });
            }
        }
    }

    // groups and their representations
    let mut groups: BTreeMap<u64, Vec<u64>> = BTreeMap::new();
    for &r in reps.keys() {
        let g = group(&mut parent, r);
        groups.entry(g).or_default().push(r);
    }
    let has_parent: std::collections::HashSet<u64> = links.iter().map(|l| l.child).collect();
    let mut children: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
    for (i, l) in links.iter().enumerate() {
        children.entry(l.parent).or_default().push(i);
    }
    let roots: Vec<u64> = groups.keys().copied().filter(|g| !has_parent.contains(g)).collect();
    if roots.is_empty() && !links.is_empty() {
        let l = &links[0];
        return Err(format!("assembly structure is cyclic: every representation is a component of another (e.g. via {})", rd.describe(l.via)));
    }

    struct Walk<'w> {
        groups: &'w BTreeMap<u64, Vec<u64>>,
        reps: &'w BTreeMap<u64, Rep>,
        links: &'w [Link],
        children: &'w BTreeMap<u64, Vec<usize>>,
        rep_units: &'w HashMap<u64, (Option<f64>, Option<f64>)>,
        model_factor: Option<f64>,
        max_depth: usize,
        max_instances: usize,
    }
    #[derive(Default)]
    struct Acc {
        out: Vec<Instance>,
        emitted: std::collections::HashSet<u64>,
        visited: std::collections::HashSet<u64>,
        /// a root only shape aspects use: place only what no product placed
        aspect_root: bool,
        /// solids of aspect representations left out (already placed)
        aspect_skipped: usize,
    }
    fn walk(w: &Walk, rd: &Reader, g: u64, t: Affine, path: &mut Vec<u64>, acc: &mut Acc) -> R<()> {
        if path.contains(&g) {
            let chain: Vec<String> = path.iter().chain(std::iter::once(&g)).map(|x| format!("#{x}")).collect();
            return Err(format!("assembly cycle: representation {} contains itself ({})", rd.describe(g), chain.join(" → ")));
        }
        if path.len() >= w.max_depth {
            return Err(format!("assembly nested deeper than the limit of {} levels at {}", w.max_depth, rd.describe(g)));
        }
        path.push(g);
        acc.visited.insert(g);
        // solids placed in this occurrence of the group: a solid held by two of its
        // representations (a shape aspect's and the part's) is one solid
        let mut here: std::collections::HashSet<u64> = std::collections::HashSet::new();
        if let Some(rs) = w.groups.get(&g) {
            for &r in rs {
                let Some(rep) = w.reps.get(&r) else { continue };
                let (lf, af) = w.rep_units.get(&r).copied().unwrap_or((None, None));
                let k = match (lf, w.model_factor) {
                    (Some(f), Some(m)) => f / m,
                    _ => 1.0,
                };
                for &it in &rep.items {
                    let is_solid = rd.file.entities.get(&it).and_then(|e| e.records.first()).is_some_and(|rc| is_solid_item(&rc.name));
                    if !is_solid || rd.file.entities.get(&it).is_some_and(|e| e.complex) {
                        continue;
                    }
                    if !here.insert(it) {
                        continue;
                    }
                    if acc.aspect_root && acc.emitted.contains(&it) {
                        acc.aspect_skipped += 1;
                        continue;
                    }
                    if acc.out.len() >= w.max_instances {
                        return Err(format!("the assembly expands to more than {} solid occurrences", w.max_instances));
                    }
                    let chain: Vec<String> = path.iter().map(|x| format!("#{x}")).collect();
                    acc.out.push(Instance {
                        solid: it,
                        world: t.then_after(&Affine::scaling(k)),
                        angle_factor: af.unwrap_or(1.0),
                        path: format!("{} in representation #{r} (assembly path {})", rd.describe(it), chain.join(" → ")),
                    });
                    acc.emitted.insert(it);
                }
            }
        }
        if let Some(ch) = w.children.get(&g) {
            for &li in ch {
                let l = &w.links[li];
                walk(w, rd, l.child, t.then_after(&l.t), path, acc)?;
            }
        }
        path.pop();
        Ok(())
    }
    let w = Walk {
        groups: &groups,
        reps: &reps,
        links: &links,
        children: &children,
        rep_units: &rep_units,
        model_factor,
        max_depth: rd.limits.max_reference_depth,
        max_instances: rd.limits.max_entities,
    };
    let mut acc = Acc::default();
    // roots whose representations only shape aspects or properties use come last, and
    // place only the solids no product placed
    let only_aspects = |g: &u64| groups.get(g).is_some_and(|rs| rs.iter().all(|r| aspect_reps.contains(r) && !product_reps.contains(r)));
    let (aspect_roots, product_roots): (Vec<u64>, Vec<u64>) = roots.iter().partition(|g| only_aspects(g));
    for (&g, aspect) in product_roots.iter().map(|g| (g, false)).chain(aspect_roots.iter().map(|g| (g, true))) {
        acc.aspect_root = aspect;
        let mut path = Vec::new();
        walk(&w, rd, g, Affine::identity(), &mut path, &mut acc)?;
    }
    if acc.aspect_skipped > 0 {
        notes.push(format!(
            "{} solid reference(s) by shape aspects (validation properties) read as the solids they name, not as further occurrences",
            acc.aspect_skipped
        ));
    }
    let Acc { out: mut instances, emitted, visited, .. } = acc;
    // groups never reached lie on (or below) a cycle of components
    for l in &links {
        if !visited.contains(&l.child) {
            return Err(format!("assembly cycle: representation {} is a component of itself (via {})", rd.describe(l.child), rd.describe(l.via)));
        }
    }

    // solids and shells not placed by any representation
    let mut referenced_shells: std::collections::HashSet<u64> = std::collections::HashSet::new();
    for &id in &ids {
        let e = &rd.file.entities[&id];
        if let Some(r) = e.records.first() {
            if matches!(
                r.name.as_str(),
                "MANIFOLD_SOLID_BREP" | "BREP_WITH_VOIDS" | "FACETED_BREP" | "SHELL_BASED_SURFACE_MODEL" | "ORIENTED_CLOSED_SHELL" | "ORIENTED_OPEN_SHELL"
            ) {
                collect_refs(&r.params, &mut referenced_shells);
            }
        }
    }
    let mut orphans = 0usize;
    for &id in &ids {
        if emitted.contains(&id) {
            continue;
        }
        let e = &rd.file.entities[&id];
        let Some(r) = e.records.first() else { continue };
        if e.complex || !is_solid_item(&r.name) {
            continue;
        }
        if (r.name == "CLOSED_SHELL" || r.name == "OPEN_SHELL") && referenced_shells.contains(&id) {
            continue;
        }
        if instances.len() >= rd.limits.max_entities {
            return Err(format!("more than {} solids", rd.limits.max_entities));
        }
        instances.push(Instance {
            solid: id,
            world: Affine::scaling(unit_scale),
            angle_factor: rep_units.values().find_map(|u| u.1).unwrap_or(1.0),
            path: format!("{} (not placed by any shape representation)", rd.describe(id)),
        });
        orphans += 1;
    }
    if orphans > 0 {
        notes.push(format!("{orphans} solid(s)/shell(s) are not part of any shape representation; they were read in the model's coordinates"));
    }
    Ok(Structure { instances, unit, notes, model_factor })
}

fn collect_refs(params: &[super::parse::Param], out: &mut std::collections::HashSet<u64>) {
    // iterative walk over nested lists
    let mut stack: Vec<&super::parse::Param> = params.iter().collect();
    while let Some(p) = stack.pop() {
        match p {
            super::parse::Param::Ref(r) => {
                out.insert(*r);
            }
            super::parse::Param::List(l) | super::parse::Param::Typed(_, l) => stack.extend(l.iter()),
            _ => {}
        }
    }
}

/// Placement (AXIS2_PLACEMENT_3D) or CARTESIAN_TRANSFORMATION_OPERATOR_3D as a map
/// from its local coordinates to the coordinates it is given in.
fn placement_or_operator(rd: &Reader, id: u64, from: u64, k: f64) -> R<Affine> {
    let a = rd.simple(id, from)?;
    match a.name {
        "AXIS2_PLACEMENT_3D" => Ok(Affine::from_frame(&rd.frame(id, from)?, k)),
        "CARTESIAN_TRANSFORMATION_OPERATOR_3D" | "CARTESIAN_TRANSFORMATION_OPERATOR_3D_NON_UNIFORM" => {
            // name, description, axis1, axis2, local_origin, scale, axis3
            let dir = |i: usize| -> R<Option<V3>> {
                match a.opt_ref(i, "axis")? {
                    Some(d) => Ok(Some(rd.direction(d, id)?)),
                    None => Ok(None),
                }
            };
            let x = dir(2)?;
            let o = rd.point(a.reference(4, "local_origin")?, id)?;
            let s = match a.p.get(5) {
                Some(p) => param_real(p).unwrap_or(1.0),
                None => 1.0,
            };
            let z = dir(6)?;
            let f = Frame::new(o, z, x).ok_or_else(|| format!("{}: degenerate axes", a.ctx()))?;
            let mut t = Affine::from_frame(&f, k);
            for row in t.m.iter_mut() {
                for v in row.iter_mut() {
                    *v *= s;
                }
            }
            Ok(t)
        }
        _ => Err(format!("{} refers to {}, expected an AXIS2_PLACEMENT_3D or CARTESIAN_TRANSFORMATION_OPERATOR_3D", rd.describe(from), a.ctx())),
    }
}

/// Child → parent map of a representation relationship's transformation operator.
fn operator(rd: &Reader, op: u64, rel: u64, child_is_1: bool, k_child: f64, k_parent: f64) -> R<Affine> {
    let a = rd.simple(op, rel)?;
    match a.name {
        "ITEM_DEFINED_TRANSFORMATION" => {
            let i1 = a.reference(2, "transform_item_1")?;
            let i2 = a.reference(3, "transform_item_2")?;
            let (ic, ip) = if child_is_1 { (i1, i2) } else { (i2, i1) };
            let fc = placement_or_operator(rd, ic, op, k_child)?;
            let fp = placement_or_operator(rd, ip, op, k_parent)?;
            let inv = fc.inverse().ok_or_else(|| format!("{}: degenerate placement {}", a.ctx(), rd.describe(ic)))?;
            Ok(fp.then_after(&inv))
        }
        "CARTESIAN_TRANSFORMATION_OPERATOR_3D" | "CARTESIAN_TRANSFORMATION_OPERATOR_3D_NON_UNIFORM" => placement_or_operator(rd, op, rel, k_parent),
        _ => Err(format!("{}: transformation operator {} is not supported", rd.describe(rel), a.ctx())),
    }
}
