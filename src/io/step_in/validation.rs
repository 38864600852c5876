//! Geometric validation properties (CAx-IF Recommended Practices for Geometric and
//! Assembly Validation Properties): the surface area, volume and centroid the
//! writing system computed, read so that torse's own figures can be set beside them.
//!
//! ```text
//! #pd  = PROPERTY_DEFINITION('geometric validation property', 'surface area', #target);
//! #pdr = PROPERTY_DEFINITION_REPRESENTATION(#pd, #rep);
//! #rep = REPRESENTATION('surface area', (#item), #ctx);
//! #item = MEASURE_REPRESENTATION_ITEM('surface area measure', AREA_MEASURE(a), #unit)
//!       | MEASURE_REPRESENTATION_ITEM('volume measure', VOLUME_MEASURE(v), #unit)
//!       | CARTESIAN_POINT('centre point', (x, y, z))      (in #ctx's length unit)
//! ```
//! The target is a `PRODUCT_DEFINITION_SHAPE` (the whole part), or a `SHAPE_ASPECT`
//! (a solid of it) whose `SHAPE_DEFINITION_REPRESENTATION` (directly, or through a
//! `PROPERTY_DEFINITION` of the aspect, as OpenCASCADE writes it) names the solids.
//! A property that cannot be read is left out with a note; it never fails the read.
use super::assembly::{unit_factor, Structure};
use super::build::{param_real, Reader};
use super::parse::Param;
use super::ValidationProperty;
use std::collections::{HashMap, HashSet};

/// Reads the validation properties; `notes` gets what was left out.
pub(crate) fn read(rd: &Reader, st: &Structure, notes: &mut Vec<String>) -> Vec<ValidationProperty> {
    let mut ids: Vec<u64> = rd.file.entities.keys().copied().collect();
    ids.sort_unstable();
    // definition → representations (SHAPE_DEFINITION_REPRESENTATION), and
    // PROPERTY_DEFINITION → its definition
    let mut sdr: HashMap<u64, Vec<u64>> = HashMap::new();
    let mut prop_def: HashMap<u64, u64> = HashMap::new();
    let mut pdrs: Vec<(u64, u64, u64)> = Vec::new();
    // representations sharing coordinates (plain SHAPE_REPRESENTATION_RELATIONSHIPs)
    let mut related: HashMap<u64, Vec<u64>> = HashMap::new();
    for &id in &ids {
        let e = &rd.file.entities[&id];
        let Some(r) = e.records.first() else { continue };
        if e.complex {
            continue;
        }
        let refs = |i: usize| match r.params.get(i) {
            Some(Param::Ref(x)) => Some(*x),
            _ => None,
        };
        match r.name.as_str() {
            "SHAPE_DEFINITION_REPRESENTATION" => {
                if let (Some(d), Some(rep)) = (refs(0), refs(1)) {
                    sdr.entry(d).or_default().push(rep);
                }
            }
            "PROPERTY_DEFINITION" => {
                if let Some(d) = refs(2) {
                    prop_def.insert(id, d);
                }
            }
            "SHAPE_REPRESENTATION_RELATIONSHIP" | "REPRESENTATION_RELATIONSHIP" => {
                if let (Some(a), Some(b)) = (refs(2), refs(3)) {
                    related.entry(a).or_default().push(b);
                    related.entry(b).or_default().push(a);
                }
            }
            "PROPERTY_DEFINITION_REPRESENTATION" => {
                if let (Some(d), Some(rep)) = (refs(0), refs(1)) {
                    pdrs.push((id, d, rep));
                }
            }
            _ => {}
        }
    }
    // solid entity → occurrences
    let mut occurrences: HashMap<u64, Vec<usize>> = HashMap::new();
    for (i, inst) in st.instances.iter().enumerate() {
        occurrences.entry(inst.solid).or_default().push(i);
    }
    let solid_items = |reps: &[u64]| -> Vec<u64> {
        let mut out = Vec::new();
        for &rep in reps {
            let Some(r) = rd.part(rep, "REPRESENTATION").or_else(|| rd.simple(rep, 0).ok()) else { continue };
            if let Some(Param::List(items)) = r.p.get(1) {
                for it in items {
                    if let Param::Ref(x) = it {
                        if occurrences.contains_key(x) && !out.contains(x) {
                            out.push(*x);
                        }
                    }
                }
            }
        }
        out
    };
    // product definitions placed as components (not the roots)
    let mut components: HashSet<u64> = HashSet::new();
    for &id in &ids {
        if let Ok(a) = rd.simple(id, 0) {
            if a.name == "NEXT_ASSEMBLY_USAGE_OCCURRENCE" {
                if let Some(Param::Ref(pd)) = a.p.get(4) {
                    components.insert(*pd);
                }
            }
        }
    }

    let mut out = Vec::new();
    for (pdr, pd, rep) in pdrs {
        let Ok(p) = rd.simple(pd, pdr) else { continue };
        if p.name != "PROPERTY_DEFINITION" {
            continue;
        }
        let pname = match p.p.first() {
            Some(Param::Str(s)) => s.to_ascii_lowercase(),
            _ => String::new(),
        };
        if !pname.contains("validation") {
            continue;
        }
        let Some(&target) = prop_def.get(&pd) else { continue };
        // which solid occurrences the property covers
        let (what, solids): (String, Vec<usize>) = if rd.has(target, "PRODUCT_DEFINITION_SHAPE") {
            let product = rd.simple(target, pd).ok().and_then(|a| match a.p.get(2) {
                Some(Param::Ref(x)) => Some(*x),
                _ => None,
            });
            let placed_once = product.is_some_and(|x| components.contains(&x));
            // the product's representations and those sharing their coordinates
            let mut reps: Vec<u64> = sdr.get(&target).cloned().unwrap_or_default();
            let mut k = 0;
            while k < reps.len() && reps.len() < 10_000 {
                for &r in related.get(&reps[k]).into_iter().flatten() {
                    if !reps.contains(&r) {
                        reps.push(r);
                    }
                }
                k += 1;
            }
            let solids = solid_items(&reps);
            if solids.is_empty() || !placed_once {
                // the whole model below a root product (an assembly's own property, or
                // a part placed once): every occurrence under it
                let all: Vec<usize> =
                    if solids.is_empty() { (0..st.instances.len()).collect() } else { solids.iter().flat_map(|s| occurrences[s].iter().copied()).collect() };
                (format!("the product {}", rd.describe(target)), all)
            } else {
                (format!("the part {} (one occurrence)", rd.describe(target)), solids.iter().map(|s| occurrences[s][0]).collect())
            }
        } else if rd.has(target, "SHAPE_ASPECT") {
            // SDR on the aspect itself, or on a PROPERTY_DEFINITION of the aspect
            let mut reps: Vec<u64> = sdr.get(&target).cloned().unwrap_or_default();
            for (&prop, &d) in &prop_def {
                if d == target {
                    if let Some(r) = sdr.get(&prop) {
                        reps.extend(r);
                    }
                }
            }
            reps.sort_unstable();
            let solids = solid_items(&reps);
            if solids.is_empty() {
                notes.push(format!("validation property {}: its shape aspect {} names no solid read; left out", rd.describe(pd), rd.describe(target)));
                continue;
            }
            let names: Vec<String> = solids.iter().map(|s| rd.describe(*s)).collect();
            (format!("the shape aspect {} ({})", rd.describe(target), names.join(", ")), solids.iter().map(|s| occurrences[s][0]).collect())
        } else {
            notes.push(format!("validation property {}: target {} is not a product or shape aspect; left out", rd.describe(pd), rd.describe(target)));
            continue;
        };
        match value(rd, rep, pdr, st) {
            Ok(Some((kind, value))) => out.push(ValidationProperty { property: format!("#{pd}"), kind: kind.to_string(), value, target: what, solids }),
            Ok(None) => {}
            Err(e) => notes.push(format!("validation property {}: {e}; left out", rd.describe(pd))),
        }
    }
    out
}

/// The value of a validation representation, in model units.
fn value(rd: &Reader, rep: u64, from: u64, st: &Structure) -> Result<Option<(&'static str, Vec<f64>)>, String> {
    let r = rd.part(rep, "REPRESENTATION").ok_or_else(|| format!("{} is not a REPRESENTATION", rd.describe(rep)))?;
    let items = r.refs(1, "items")?;
    let ctx = r.opt_ref(2, "context_of_items")?;
    let model = st.model_factor;
    for it in items {
        let e = rd.entity(it, rep)?;
        if rd.has(it, "MEASURE_REPRESENTATION_ITEM") {
            // simple: (name, value_component, unit); complex: MEASURE_WITH_UNIT(value, unit)
            let (v, unit) = if e.complex {
                let m = rd.part(it, "MEASURE_WITH_UNIT").ok_or_else(|| format!("{}: no MEASURE_WITH_UNIT", rd.describe(it)))?;
                (m.p.first(), m.p.get(1))
            } else {
                let a = rd.simple(it, rep)?;
                (a.p.get(1), a.p.get(2))
            };
            let (kind, power) = match v {
                Some(Param::Typed(t, _)) if t == "AREA_MEASURE" => ("surface area", 2),
                Some(Param::Typed(t, _)) if t == "VOLUME_MEASURE" => ("volume", 3),
                _ => continue,
            };
            let x = v.and_then(param_real).ok_or_else(|| format!("{}: the value is not a number", rd.describe(it)))?;
            // metres^power per unit of the value
            let f = match unit {
                Some(Param::Ref(u)) => derived_factor(rd, *u, it, power)?,
                _ => None,
            };
            let k = match (f, model) {
                (Some(f), Some(m)) => f / m.powi(power),
                _ => 1.0,
            };
            return Ok(Some((kind, vec![x * k])));
        }
        if rd.has(it, "CARTESIAN_POINT") {
            let p = rd.point(it, rep)?;
            let lf = ctx.and_then(|c| context_length(rd, c));
            let k = match (lf, model) {
                (Some(f), Some(m)) => f / m,
                _ => 1.0,
            };
            return Ok(Some(("centroid", vec![p[0] * k, p[1] * k, p[2] * k])));
        }
    }
    let _ = from;
    Ok(None)
}

/// Metres per unit of a context's length unit.
fn context_length(rd: &Reader, ctx: u64) -> Option<f64> {
    let ua = rd.part(ctx, "GLOBAL_UNIT_ASSIGNED_CONTEXT")?;
    let units = ua.refs(0, "units").ok()?;
    units.into_iter().find(|&u| rd.has(u, "LENGTH_UNIT")).and_then(|u| unit_factor(rd, u, ctx).ok())
}

/// m^power per unit of a derived unit (`DERIVED_UNIT` of `DERIVED_UNIT_ELEMENT`s, as
/// a simple or complex instance), or of a length unit raised to `power`; `None` when
/// the unit is not one of these.
fn derived_factor(rd: &Reader, u: u64, from: u64, power: i32) -> Result<Option<f64>, String> {
    rd.entity(u, from)?;
    if let Some(d) = rd.part(u, "DERIVED_UNIT") {
        let mut f = 1.0;
        let mut dim = 0.0;
        for el in d.refs(0, "elements")? {
            let a = rd.simple(el, u)?;
            let lu = a.reference(0, "unit")?;
            let exp = a.real(1, "exponent")?;
            if !rd.has(lu, "LENGTH_UNIT") {
                return Ok(None);
            }
            f *= unit_factor(rd, lu, el)?.powf(exp);
            dim += exp;
        }
        if (dim - power as f64).abs() > 1e-9 {
            return Err(format!("{}: unit of dimension length^{dim}, expected length^{power}", rd.describe(u)));
        }
        return Ok(Some(f));
    }
    if rd.has(u, "LENGTH_UNIT") {
        return Ok(Some(unit_factor(rd, u, from)?.powi(power)));
    }
    Ok(None)
}
