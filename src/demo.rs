//! The built-in example behind `torse demo`: a conical duct piece.
//!
//! The surface is a type-(3) developable with `u₀ ≡ 0`, so every tangent plane passes
//! through the origin and the surface is exactly a cone with apex at the origin
//! (`x = −u₀''/u₁'' = 0`). Its axis is the x axis and `u₁` interpolates
//! `tan θ · √(1 + t²)` (the circular cone of half-angle θ) at the Greville abscissae,
//! so its sections are close to circles; the part between `x = a` and `x = b` is
//! the duct piece.
use crate::bspline::SplineSpace;
use crate::dual::DevelopableType3;
use crate::error::{Error, Result};
use crate::patch::RuledPatch;

/// Parameters of the demo duct.
#[derive(Clone, Debug)]
pub struct DuctSpec {
    /// half-angle of the cone, radians
    pub half_angle: f64,
    /// y-slope range of the tangent planes (the swept angle is 2·atan(t_max))
    pub t_range: (f64, f64),
    /// the slab x ∈ [a, b] along the axis (model units, mm)
    pub slab: (f64, f64),
    /// spline degree
    pub degree: usize,
    /// number of control planes
    pub control_planes: usize,
}

impl Default for DuctSpec {
    fn default() -> Self {
        Self { half_angle: 20f64.to_radians(), t_range: (-1.0, 1.0), slab: (40.0, 100.0), degree: 3, control_planes: 8 }
    }
}

/// The demo cone as a type-(3) surface.
///
/// # Errors
/// [`Error::InvalidSpace`] for a degree/count combination that has no space;
/// [`Error::Singular`] if the interpolation system is singular.
pub fn conical_duct(spec: &DuctSpec) -> Result<DevelopableType3> {
    let (t0, t1) = spec.t_range;
    let sp = SplineSpace::uniform(spec.degree, spec.control_planes, t0, t1)?;
    let g = sp.greville();
    let n = sp.dim();
    let mut m = nalgebra::DMatrix::<f64>::zeros(n, n);
    let tan = spec.half_angle.tan();
    let rhs = nalgebra::DVector::from_iterator(n, g.iter().map(|t| tan * (1.0 + t * t).sqrt()));
    for (i, &t) in g.iter().enumerate() {
        let (first, b) = sp.basis_ders(t, 0);
        for (j, v) in b[0].iter().enumerate() {
            m[(i, first + j)] = *v;
        }
    }
    let u1 = m.lu().solve(&rhs).ok_or_else(|| Error::Singular("demo interpolation".into()))?;
    DevelopableType3::try_new(sp, vec![0.0; n], u1.iter().copied().collect())
}

/// The demo's tensor-product patch between the planes of `spec.slab`.
///
/// # Errors
/// As [`conical_duct`] and [`DevelopableType3::to_patch`].
pub fn duct_patch(spec: &DuctSpec) -> Result<(DevelopableType3, RuledPatch)> {
    let s = conical_duct(spec)?;
    let p = s.to_patch(spec.slab.0, spec.slab.1)?;
    Ok((s, p))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dual::Type3Class;

    #[test]
    fn demo_is_a_cone_with_apex_at_origin_and_nearly_circular_sections() {
        let spec = DuctSpec::default();
        let (s, p) = duct_patch(&spec).unwrap();
        match s.classify(1e-12) {
            Type3Class::Cone { apex } => assert!(apex.iter().all(|v| v.abs() < 1e-12)),
            other => panic!("{other:?}"),
        }
        // radius at x = 100 should be 100·tan 20° within the interpolation error
        let r = 100.0 * spec.half_angle.tan();
        for i in 0..=20 {
            let t = -1.0 + i as f64 / 10.0;
            let q = p.eval(1.0, t);
            let rr = q[1].hypot(q[2]);
            assert!((rr - r).abs() < 1e-2 * r, "radius {rr} vs {r}");
        }
    }
}

/// What `torse demo` wrote and measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DemoSummary {
    /// files written
    pub files: Vec<std::path::PathBuf>,
    /// degree (1, k) of the patch
    pub degree: (usize, usize),
    /// number of poles per row
    pub poles_per_row: usize,
    /// the surface's class
    pub class: String,
    /// area of the patch by quadrature (mm²)
    pub area: f64,
    /// largest distance of a patch point from the tangent plane and generator of the
    /// same t (exactness check, mm)
    pub max_exactness_residual: f64,
    /// the fit of the duct's mesh (`duct.obj`): status, deviation from the mesh
    /// and the pattern's figures, as report.json has them
    pub fit: DemoFit,
}

/// The demo's second half: `torse fit` on a mesh of the exact duct.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DemoFit {
    /// "ok" when every piece fitted within the tolerance
    pub status: String,
    /// pieces fitted
    pub segments: usize,
    /// largest distance of the mesh's points from the fitted surface (mm)
    pub max_deviation: f64,
    /// the tolerance (mm)
    pub tolerance: f64,
    /// area of the fitted surface over the mesh (mm²)
    pub area_3d: f64,
    /// area of the flat pattern (mm²)
    pub area_flat: f64,
}

impl std::fmt::Display for DemoSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use crate::figures::{figure, length};
        writeln!(f, "torse demo: conical duct piece ({})", self.class)?;
        writeln!(f, "  exact: patch degree ({}, {}), {} poles per row", self.degree.0, self.degree.1, self.poles_per_row)?;
        writeln!(f, "  exact: area {} mm², exactness residual {}", figure(self.area), length(self.max_exactness_residual, "mm"))?;
        writeln!(
            f,
            "  fit of duct.obj: {}, {} piece(s), max deviation {} (tolerance {}), area {} mm², flat area {} mm²",
            self.fit.status,
            self.fit.segments,
            length(self.fit.max_deviation, "mm"),
            length(self.fit.tolerance, "mm"),
            figure(self.fit.area_3d),
            figure(self.fit.area_flat)
        )?;
        for p in &self.files {
            writeln!(f, "  wrote {}", p.display())?;
        }
        Ok(())
    }
}

/// The duct's mesh: `around × along` quads of the exact patch (its points lie on the
/// cone; the chords between them within 3e-3 mm of it at the default 64 × 16).
fn duct_mesh_obj(patch: &RuledPatch, around: usize, along: usize) -> String {
    use std::fmt::Write;
    let (t0, t1) = patch.t_domain();
    let mut s = String::from("# torse demo: the conical duct piece, sampled from its exact (1,3) patch (mm)\n");
    for j in 0..=along {
        let u = j as f64 / along as f64;
        for i in 0..=around {
            let t = t0 + (t1 - t0) * i as f64 / around as f64;
            let p = patch.eval(u, t);
            let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
        }
    }
    let row = around + 1;
    for j in 0..along {
        for i in 0..around {
            let a = j * row + i + 1;
            let _ = writeln!(s, "f {a} {} {}\nf {a} {} {}", a + 1, a + row + 1, a + row + 1, a + row);
        }
    }
    s
}

/// The demo duct as a mesh: `around × along` quads of its exact (1,3) patch, each
/// cut into two triangles (the vertices lie on the cone, the chords within 3e-3 mm
/// of it at 64 × 16), one part named "duct", in millimetres. An input for
/// [`crate::fit()`] that needs no file.
///
/// # Errors
/// As [`duct_patch`] (it does not fail for the default spec).
pub fn duct_mesh(around: usize, along: usize) -> Result<crate::mesh::Mesh> {
    let (_, patch) = duct_patch(&DuctSpec::default())?;
    let (t0, t1) = patch.t_domain();
    let mut mesh = crate::mesh::Mesh::default();
    for j in 0..=along {
        let u = j as f64 / along as f64;
        for i in 0..=around {
            mesh.positions.push(patch.eval(u, t0 + (t1 - t0) * i as f64 / around as f64));
        }
    }
    let row = (around + 1) as u32;
    for j in 0..along as u32 {
        for i in 0..around as u32 {
            let a = j * row + i;
            mesh.triangles.push([a, a + 1, a + row + 1]);
            mesh.triangles.push([a, a + row + 1, a + row]);
        }
    }
    mesh.part_of_triangle = vec![0; mesh.triangles.len()];
    mesh.part_names = vec!["duct".into()];
    Ok(mesh)
}

/// Runs the demo: builds the duct, converts it to its (1,k) patch and checks the
/// conversion (`duct_exact.step`), then runs the main job on a mesh of it
/// (`duct.obj`): `torse fit` writes the whole set (surface, pattern, report) into
/// `outdir`, and `summary.json` puts both halves side by side.
///
/// # Errors
/// [`Error::Output`] when the folder cannot be created or written; a refusal of the
/// fit (it does not happen: the test suite runs the demo).
pub fn run(outdir: &std::path::Path, progress: bool) -> Result<DemoSummary> {
    use crate::dual::PlaneCurve;
    let spec = DuctSpec::default();
    let (surf, patch) = duct_patch(&spec)?;
    std::fs::create_dir_all(outdir).map_err(|e| Error::Output { path: outdir.to_path_buf(), reason: e.to_string() })?;
    let mut resid = 0.0f64;
    let (t0, t1) = surf.space().domain();
    for i in 0..=200 {
        let t = t0 + (t1 - t0) * i as f64 / 200.0;
        let u = surf.tangent_plane(t);
        let nn = (u[1] * u[1] + u[2] * u[2] + u[3] * u[3]).sqrt();
        for s in [0.0, 0.5, 1.0] {
            let p = patch.eval(s, t);
            resid = resid.max((u[0] + u[1] * p[0] + u[2] * p[1] + u[3] * p[2]).abs() / nn);
            let q = surf.point(t, spec.slab.0 + s * (spec.slab.1 - spec.slab.0));
            resid = resid.max(((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt());
        }
    }
    let step = outdir.join("duct_exact.step");
    crate::io::step_out::write_step(
        &step,
        &[crate::io::step_out::StepFace::Ruled { patch: patch.clone(), name: "conical duct".into() }],
        crate::mesh::LengthUnit::Millimetre,
    )?;
    let (area, _) = patch.area_adaptive(1e-12);
    // the main job on the duct's mesh: fit, convert, unfold
    let mesh = outdir.join("duct.obj");
    crate::io::atomic::write_atomic(&mesh, duct_mesh_obj(&patch, 64, 16).as_bytes())?;
    let opts = crate::pipeline::run::PipelineOptions { progress, units: Some(crate::mesh::LengthUnit::Millimetre), ..Default::default() };
    let r = crate::pipeline::run::run_fit(&mesh, outdir, &opts)?;
    let mut files = vec![step, mesh];
    files.extend(r.files.iter().cloned());
    let mut summary = DemoSummary {
        files,
        degree: (1, patch.degree),
        poles_per_row: patch.poles_a.len(),
        class: format!("{:?}", surf.classify(1e-12)),
        area,
        max_exactness_residual: resid,
        fit: DemoFit {
            status: r.status.clone(),
            segments: r.segments.len(),
            max_deviation: r.max_deviation,
            tolerance: r.tolerance,
            area_3d: r.area_3d,
            area_flat: r.area_flat,
        },
    };
    let json_path = outdir.join("summary.json");
    summary.files.push(json_path.clone());
    let json = serde_json::to_vec_pretty(&summary).map_err(|e| Error::Output { path: json_path.clone(), reason: e.to_string() })?;
    crate::io::atomic::write_atomic(&json_path, &json)?;
    Ok(summary)
}

/// `m` points of a cone in type-(3) form, alternating between the rulings' ends
/// `x = ±1`, for benchmarks of the fit: `U(t) = (acos t, −√(1 − t²), t, −1)`,
/// `t ∈ [−0.7, 0.7]`, with the exact point of each ruling.
pub fn benchmark_cone_points(m: usize) -> crate::fit::FitData {
    use crate::fit::{FitData, PointDatum};
    let pts = (0..m)
        .map(|i| {
            let t = -0.7 + 1.4 * (i as f64 + 0.5) / m as f64;
            let x = if i % 2 == 0 { -1.0 } else { 1.0 };
            let w = (1.0 - t * t).sqrt();
            let (u0, u1, d0, d1) = (t.acos(), -w, -1.0 / w, t / w);
            PointDatum { p: [x, -(d0 + d1 * x), (u0 - t * d0) + (u1 - t * d1) * x], t, w_plane: 1.0, w_generator: 0.01 }
        })
        .collect();
    FitData { points: pts, ..Default::default() }
}
