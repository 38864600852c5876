//! Stage: the text. Takes the [`Model`] and returns STEP text: truck-stepio's
//! text of the shell ([`truck_text`]), then the post-pass that corrects it record by
//! record ([`rewrite`]): product, shape representation, units and uncertainty,
//! `ADVANCED_FACE`s with outer bounds, the ruled faces' `PCURVE`s, and one
//! `OPEN_SHELL` per connected set of faces.
use super::records::{complex_parts, get_ref, get_refs, internal, parse_data, simple, Records};
use super::text::{real, reals, refs, step_escape};
use super::topology::{components, Model};
use super::StepFace;
use crate::error::{Error, Result};
use crate::mesh::LengthUnit;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use truck_stepio::out::{CompleteStepDisplay, StepHeaderDescriptor, StepModel};

pub(super) fn truck_text(model: &Model) -> Result<String> {
    let header = StepHeaderDescriptor {
        file_name: String::new(),
        time_stamp: String::new(),
        authors: Vec::new(),
        organization: Vec::new(),
        organization_system: String::new(),
        authorization: String::new(),
    };
    let display = CompleteStepDisplay::new(StepModel::from(&model.shell), header);
    let mut s = String::new();
    write!(s, "{display}").map_err(|_| Error::Geometry("the STEP writer rejected the model".into()))?;
    Ok(s)
}

/// Length unit body and, for inch, the records it refers to.
fn length_unit(recs: &mut Records, id: usize, unit: LengthUnit) {
    const MM: &str = "( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) )";
    match unit {
        LengthUnit::Millimetre | LengthUnit::Unitless => recs.set(id, MM.into()),
        LengthUnit::Metre => recs.set(id, "( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT($,.METRE.) )".into()),
        LengthUnit::Centimetre => recs.set(id, "( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.CENTI.,.METRE.) )".into()),
        LengthUnit::Inch | LengthUnit::Foot => {
            let (name, mm_per) = if unit == LengthUnit::Inch { ("INCH", "25.4") } else { ("FOOT", "304.8") };
            let mm = recs.add(MM.into());
            let measure = recs.add(format!("LENGTH_MEASURE_WITH_UNIT(LENGTH_MEASURE({mm_per}), #{mm})"));
            let dims = recs.add("DIMENSIONAL_EXPONENTS(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)".into());
            recs.set(id, format!("( CONVERSION_BASED_UNIT('{name}', #{measure}) LENGTH_UNIT() NAMED_UNIT(#{dims}) )"));
        }
    }
}

/// Millimetres per model unit.
fn mm_per_unit(unit: LengthUnit) -> f64 {
    unit.millimetres().unwrap_or(1.0)
}

/// truck-stepio's text `raw` corrected record by record: the DATA section of the
/// file, each stage below replacing records and adding new ones (at ids after the
/// last, in the order they are added).
pub(super) fn rewrite(raw: &str, model: &Model, faces: &[StepFace], unit: LengthUnit, label: &str) -> Result<String> {
    let map = parse_data(raw)?;
    let next = map.keys().next_back().map_or(1, |m| m + 1);
    let mut recs = Records { map, next };
    let label_s = step_escape(label);
    product(&mut recs, &label_s)?;
    let (sbsm, ctx) = shape_representation(&mut recs, &label_s)?;
    units(&mut recs, ctx, unit, model.tol)?;
    let faces_written = advanced_faces(&mut recs, sbsm, model, faces)?;
    pcurves(&mut recs, model, &faces_written)?;
    open_shells(&mut recs, model, faces.len(), sbsm, &faces_written);
    data_text(&recs)
}

/// What [`advanced_faces`] found: the `OPEN_SHELL` truck wrote, its faces' ids in
/// order, each face's surface id, and the `EDGE_CURVE` id of each of our edges.
struct FacesWritten {
    shell: usize,
    face_ids: Vec<usize>,
    surface_of_face: Vec<usize>,
    /// edge index (ours) -> EDGE_CURVE id
    edge_curve_of: BTreeMap<usize, usize>,
}

/// The product named by the file label (escaped: `label_s`), in the part category.
fn product(recs: &mut Records, label_s: &str) -> Result<()> {
    // product
    let (product, args) = recs.find_unique("PRODUCT")?;
    let ctx_list = args.get(3).ok_or_else(|| internal("PRODUCT arguments"))?.clone();
    recs.set(product, format!("PRODUCT('{label_s}', '{label_s}', '', {ctx_list})"));
    recs.add(format!("PRODUCT_RELATED_PRODUCT_CATEGORY('part', $, (#{product}))"));
    Ok(())
}

/// The shape representation: a `MANIFOLD_SURFACE_SHAPE_REPRESENTATION` of the shell
/// based surface model with an axis placement; returns `(surface model id, context id)`.
fn shape_representation(recs: &mut Records, label_s: &str) -> Result<(usize, usize)> {
    // shape representation: a surface model belongs in a manifold surface shape representation
    let (rep, args) = recs.find_unique("ADVANCED_BREP_SHAPE_REPRESENTATION")?;
    if args.len() != 3 {
        return Err(internal("ADVANCED_BREP_SHAPE_REPRESENTATION arguments"));
    }
    let items = get_refs(&args[1])?;
    let ctx = get_ref(&args[2])?;
    let [sbsm] = items[..] else {
        return Err(internal("expected one representation item"));
    };
    let origin = recs.add("CARTESIAN_POINT('', (0.0, 0.0, 0.0))".into());
    let zdir = recs.add("DIRECTION('', (0.0, 0.0, 1.0))".into());
    let xdir = recs.add("DIRECTION('', (1.0, 0.0, 0.0))".into());
    let axis = recs.add(format!("AXIS2_PLACEMENT_3D('', #{origin}, #{zdir}, #{xdir})"));
    recs.set(rep, format!("MANIFOLD_SURFACE_SHAPE_REPRESENTATION('{label_s}', (#{axis}, #{sbsm}), #{ctx})"));
    Ok((sbsm, ctx))
}

/// The length unit asked for (`unit`) in the representation context `ctx`, and the
/// uncertainty as a typed `LENGTH_MEASURE`, at least the model's tolerance `tol`.
fn units(recs: &mut Records, ctx: usize, unit: LengthUnit, tol: f64) -> Result<()> {
    // units and uncertainty
    let parts = complex_parts(recs.body(ctx)?).ok_or_else(|| internal("representation context"))?;
    let units = parts.iter().find(|(n, _)| n == "GLOBAL_UNIT_ASSIGNED_CONTEXT").ok_or_else(|| internal("no unit context")).and_then(|(_, a)| get_refs(a))?;
    let uncert = parts
        .iter()
        .find(|(n, _)| n == "GLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT")
        .ok_or_else(|| internal("no uncertainty context"))
        .and_then(|(_, a)| get_refs(a))?;
    let len_unit = units.iter().copied().find(|&u| recs.body(u).is_ok_and(|b| b.contains("LENGTH_UNIT()"))).ok_or_else(|| internal("no length unit"))?;
    length_unit(recs, len_unit, unit);
    let mm = mm_per_unit(unit);
    let uncertainty = (1e-6 / mm).max(tol);
    for u in uncert {
        recs.simple(u, "UNCERTAINTY_MEASURE_WITH_UNIT")?;
        recs.set(
            u,
            format!("UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE({}), #{len_unit}, 'distance_accuracy_value', 'confusion accuracy')", real(uncertainty)),
        );
    }
    Ok(())
}

/// The faces of the surface model `sbsm`: each `FACE_SURFACE` an `ADVANCED_FACE`
/// with the face's name, its first bound a `FACE_OUTER_BOUND`; each edge of
/// `model` mapped to the `EDGE_CURVE` truck wrote for it.
fn advanced_faces(recs: &mut Records, sbsm: usize, model: &Model, faces: &[StepFace]) -> Result<FacesWritten> {
    // topology: shell -> faces -> loops -> edges
    let sb = recs.simple(sbsm, "SHELL_BASED_SURFACE_MODEL")?;
    let shells = get_refs(sb.get(1).ok_or_else(|| internal("surface model arguments"))?)?;
    let [shell] = shells[..] else {
        return Err(internal("expected one shell"));
    };
    let sh = recs.simple(shell, "OPEN_SHELL")?;
    let face_ids = get_refs(sh.get(1).ok_or_else(|| internal("shell arguments"))?)?;
    if face_ids.len() != model.shell.faces.len() || face_ids.len() != faces.len() {
        return Err(internal("face count"));
    }
    let mut surface_of_face = Vec::with_capacity(faces.len());
    // edge index (ours) -> EDGE_CURVE id
    let mut edge_curve_of: BTreeMap<usize, usize> = BTreeMap::new();
    for (fi, &fid) in face_ids.iter().enumerate() {
        let a = recs.simple(fid, "FACE_SURFACE")?;
        if a.len() != 4 {
            return Err(internal("FACE_SURFACE arguments"));
        }
        let bounds = get_refs(&a[1])?;
        let surf = get_ref(&a[2])?;
        surface_of_face.push(surf);
        let cface = &model.shell.faces[fi];
        if bounds.len() != cface.boundaries.len() || bounds.is_empty() {
            return Err(internal("face bounds"));
        }
        for (bi, &bound) in bounds.iter().enumerate() {
            let fb = recs.simple(bound, "FACE_BOUND")?;
            if fb.len() != 3 {
                return Err(internal("FACE_BOUND arguments"));
            }
            // the first bound is the outline; holes stay FACE_BOUNDs
            if bi == 0 {
                recs.set(bound, format!("FACE_OUTER_BOUND('', {}, {})", fb[1], fb[2]));
            }
            let el = recs.simple(get_ref(&fb[1])?, "EDGE_LOOP")?;
            let oes = get_refs(el.get(1).ok_or_else(|| internal("EDGE_LOOP arguments"))?)?;
            if oes.len() != cface.boundaries[bi].len() {
                return Err(internal("loop length"));
            }
            for (oe, ce) in oes.iter().zip(&cface.boundaries[bi]) {
                let o = recs.simple(*oe, "ORIENTED_EDGE")?;
                let ec = get_ref(o.get(3).ok_or_else(|| internal("ORIENTED_EDGE arguments"))?)?;
                let ours = model.shell.edges.get(ce.index).ok_or_else(|| internal("edge index"))?.curve.edge;
                if let Some(prev) = edge_curve_of.insert(ours, ec) {
                    if prev != ec {
                        return Err(internal("edge mapped twice"));
                    }
                }
            }
        }
        recs.set(fid, format!("ADVANCED_FACE('{}', {}, #{surf}, {})", step_escape(faces[fi].name()), a[1], a[3]));
    }
    Ok(FacesWritten { shell, face_ids, surface_of_face, edge_curve_of })
}

/// The exact parameter-space curves of the edges of ruled faces: each such
/// `EDGE_CURVE` on a `SURFACE_CURVE` (a `SEAM_CURVE` where a closed patch meets
/// itself) with its `PCURVE`s, degree-1 B-splines in a 2D context added once.
fn pcurves(recs: &mut Records, model: &Model, written: &FacesWritten) -> Result<()> {
    let FacesWritten { surface_of_face, edge_curve_of, .. } = written;
    // exact parameter-space curves of the edges of ruled faces
    let mut ctx2d = None;
    for (ei, edge) in model.edges.iter().enumerate() {
        if edge.pcurves.is_empty() {
            continue;
        }
        let ec = *edge_curve_of.get(&ei).ok_or_else(|| internal("edge not written"))?;
        let a = recs.simple(ec, "EDGE_CURVE")?;
        if a.len() != 5 {
            return Err(internal("EDGE_CURVE arguments"));
        }
        let curve3d = get_ref(&a[3])?;
        let ctx2 = match ctx2d {
            Some(c) => c,
            None => {
                let c = recs.add("( GEOMETRIC_REPRESENTATION_CONTEXT(2) PARAMETRIC_REPRESENTATION_CONTEXT() REPRESENTATION_CONTEXT('2D SPACE', '') )".into());
                ctx2d = Some(c);
                c
            }
        };
        let mut pcs = Vec::new();
        for pc in &edge.pcurves {
            let surf = *surface_of_face.get(pc.face).ok_or_else(|| internal("pcurve face"))?;
            let pcurve = recs.reserve();
            let rep = recs.reserve();
            let line = recs.reserve();
            let p0 = recs.add(format!("CARTESIAN_POINT('', {})", reals(&pc.a)));
            let p1 = recs.add(format!("CARTESIAN_POINT('', {})", reals(&pc.b)));
            recs.set(pcurve, format!("PCURVE('', #{surf}, #{rep})"));
            recs.set(rep, format!("DEFINITIONAL_REPRESENTATION('', (#{line}), #{ctx2})"));
            recs.set(
                line,
                format!(
                    "B_SPLINE_CURVE_WITH_KNOTS('', 1, (#{p0}, #{p1}), .POLYLINE_FORM., .F., .F., (2, 2), {}, .UNSPECIFIED.)",
                    reals(&[pc.range.0, pc.range.1])
                ),
            );
            pcs.push(pcurve);
        }
        let seam = edge.pcurves.len() == 2 && edge.pcurves[0].face == edge.pcurves[1].face;
        let kind = if seam { "SEAM_CURVE" } else { "SURFACE_CURVE" };
        let sc = recs.add(format!("{kind}('', #{curve3d}, {}, .CURVE_3D.)", refs(pcs)));
        recs.set(ec, format!("EDGE_CURVE('', {}, {}, #{sc}, {})", a[1], a[2], a[4]));
    }
    Ok(())
}

/// One `OPEN_SHELL` per connected set of the `n` faces (an `OPEN_SHELL` is a
/// connected face set), all in the surface model `sbsm`.
fn open_shells(recs: &mut Records, model: &Model, n: usize, sbsm: usize, written: &FacesWritten) {
    let FacesWritten { shell, face_ids, .. } = written;
    let shell = *shell;
    // one open shell per connected set of faces (an OPEN_SHELL is a connected face set)
    let comps = components(n, &model.edges);
    if comps.len() > 1 {
        let mut shell_ids = vec![shell];
        recs.set(shell, format!("OPEN_SHELL('', {})", refs(comps[0].iter().map(|&f| face_ids[f]))));
        for comp in &comps[1..] {
            shell_ids.push(recs.add(format!("OPEN_SHELL('', {})", refs(comp.iter().map(|&f| face_ids[f])))));
        }
        recs.set(sbsm, format!("SHELL_BASED_SURFACE_MODEL('', {})", refs(shell_ids)));
    }
}

/// The DATA section's text of `recs`, in id order, after a check that none of
/// truck-stepio's face records is left.
fn data_text(recs: &Records) -> Result<String> {
    // checks on what is left of truck-stepio's vocabulary
    if recs.map.values().any(|b| simple(b).is_some_and(|(n, _)| n == "FACE_SURFACE" || n == "ADVANCED_BREP_SHAPE_REPRESENTATION")) {
        return Err(internal("unconverted face records"));
    }
    let mut out = String::new();
    for (id, body) in &recs.map {
        let _ = writeln!(out, "#{id} = {body};");
    }
    Ok(out)
}
