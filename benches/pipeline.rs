//! Stage costs of `torse fit` at growing sizes (10⁴, 10⁵, 10⁶ vertices of a cone
//! sector, the mesh of `examples/make_mesh.rs`): OBJ and GLB import, estimation,
//! segmentation, the segment fit, development, and the mesh writers. STEP import is
//! timed on the repository's STEP fixtures (their sizes are what they are).
//! `scripts/bench` times whole runs.
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::path::Path;
use torse::io::limits::ImportLimits;
use torse::mesh::Mesh;

/// The cone sector of `examples/make_mesh.rs` (apex at the origin, axis x,
/// half-angle 20°, x ∈ [40, 100], angle 2.2 rad) on an `n × n` grid, with normals.
fn cone(nv: usize) -> (Mesh, Vec<[f64; 3]>) {
    let n = ((nv as f64).sqrt().round() as usize).max(2);
    let th = 20f64.to_radians();
    let mut m = Mesh::default();
    let mut normals = Vec::with_capacity(n * n);
    for i in 0..n {
        let x = 40.0 + 60.0 * i as f64 / (n - 1) as f64;
        let r = x * th.tan();
        for j in 0..n {
            let phi = 0.2 + 2.2 * j as f64 / (n - 1) as f64;
            m.positions.push([x, r * phi.cos(), r * phi.sin()]);
            normals.push([-th.sin(), th.cos() * phi.cos(), th.cos() * phi.sin()]);
        }
    }
    for i in 0..n - 1 {
        for j in 0..n - 1 {
            let a = (i * n + j) as u32;
            let (b, c, d) = (a + 1, a + n as u32, a + n as u32 + 1);
            m.triangles.push([a, b, d]);
            m.triangles.push([a, d, c]);
        }
    }
    m.part_of_triangle = vec![0; m.triangles.len()];
    m.part_names = vec!["cone".into()];
    (m, normals)
}

const SIZES: [usize; 3] = [10_000, 100_000, 1_000_000];

fn import(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temp dir");
    let limits = ImportLimits::default();
    let mut g = c.benchmark_group("import");
    g.sample_size(10);
    for nv in SIZES {
        let (m, _) = cone(nv);
        let obj = dir.path().join(format!("cone{nv}.obj"));
        let glb = dir.path().join(format!("cone{nv}.glb"));
        torse::io::mesh_out::write_obj(&obj, &m).expect("write obj");
        torse::io::mesh_out::write_glb(&glb, &m, "m").expect("write glb");
        g.throughput(Throughput::Elements(m.positions.len() as u64));
        g.bench_with_input(BenchmarkId::new("obj", nv), &obj, |b, p| b.iter(|| torse::io::obj::read_obj(p, &limits).map(|m| m.mesh.triangles.len())));
        g.bench_with_input(BenchmarkId::new("glb", nv), &glb, |b, p| b.iter(|| torse::io::gltf::read_gltf(p, &limits).map(|m| m.mesh.triangles.len())));
    }
    for f in ["sheet-metal-bracket.step", "featuretype.STEP", "box_sides.STEP"] {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/step").join(f);
        if p.exists() {
            let bytes = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
            g.throughput(Throughput::Bytes(bytes));
            g.bench_with_input(BenchmarkId::new("step", f), &p, |b, p| {
                b.iter(|| torse::io::step_in::read_step(p, &Default::default()).map(|m| m.to_mesh().triangles.len()))
            });
        }
    }
    g.finish();
}

fn estimate_segment(c: &mut Criterion) {
    use torse::estimate::{estimate, weld, EstimateOptions, WELD_REL_TOL};
    use torse::segment::{segment, SegmentOptions};
    let mut g = c.benchmark_group("estimate_segment");
    g.sample_size(10);
    for nv in SIZES {
        let (m, _) = cone(nv);
        let diag = m.bbox_diagonal();
        g.throughput(Throughput::Elements(m.positions.len() as u64));
        g.bench_with_input(BenchmarkId::new("weld", nv), &m, |b, m| b.iter(|| weld(m, WELD_REL_TOL * diag).0.positions.len()));
        g.bench_with_input(BenchmarkId::new("estimate", nv), &m, |b, m| b.iter(|| estimate(m, &EstimateOptions::default()).map(|e| e.normals.len())));
        let est = estimate(&m, &EstimateOptions::default()).expect("estimate");
        g.bench_with_input(BenchmarkId::new("segment", nv), &m, |b, m| b.iter(|| segment(m, &est, &SegmentOptions::default()).map(|s| s.segments.len())));
    }
    g.finish();
}

fn fit_develop_export(c: &mut Criterion) {
    use torse::develop::{DevelopOptions, Development, InFrame, Region};
    use torse::pipeline::segment_fit::{fit_segment, SegmentFitOptions};
    let dir = tempfile::tempdir().expect("temp dir");
    let mut g = c.benchmark_group("fit_develop_export");
    g.sample_size(10);
    for nv in [1_000usize, 10_000, 100_000, 1_000_000] {
        let (m, normals) = cone(nv);
        let n = (nv as f64).sqrt().round() as usize;
        // the grid's outline: first row, last column, last row back, first column back
        let mut outline: Vec<usize> = (0..n).collect();
        outline.extend((1..n).map(|i| i * n + n - 1));
        outline.extend((0..n - 1).rev().map(|j| (n - 1) * n + j));
        outline.extend((1..n - 1).rev().map(|i| i * n));
        let boundary = vec![outline];
        let opts = SegmentFitOptions { tolerance: 2e-4 * m.bbox_diagonal(), ..Default::default() };
        g.throughput(Throughput::Elements(m.positions.len() as u64));
        g.bench_with_input(BenchmarkId::new("fit_segment", nv), &m, |b, m| {
            b.iter(|| fit_segment(&m.positions, &normals, None, &boundary, &opts).map(|f| f.deviation().max))
        });
        let f = fit_segment(&m.positions, &normals, None, &boundary, &opts).expect("fit");
        g.bench_with_input(BenchmarkId::new("develop", nv), &f, |b, f| {
            b.iter(|| {
                let surf = InFrame::new(f.surface().clone(), f.frame.rotation_to_world(), f.frame.origin).expect("frame");
                let region = Region::polygon(f.trim_tx[0].clone(), vec![]).expect("region");
                let d = Development::new(surf, region, DevelopOptions::default()).expect("development");
                let uv: Vec<[f64; 2]> = f.fit.points.iter().zip(&f.samples_st).map(|(p, st)| d.uv_of(st[1], p.p[0])).collect();
                (d.report().max_length_error_rel, uv.len())
            })
        });
        let obj = dir.path().join("out.obj");
        let glb = dir.path().join("out.glb");
        g.bench_with_input(BenchmarkId::new("write_obj", nv), &m, |b, m| b.iter(|| torse::io::mesh_out::write_obj(&obj, m)));
        g.bench_with_input(BenchmarkId::new("write_glb", nv), &m, |b, m| b.iter(|| torse::io::mesh_out::write_glb(&glb, m, "m")));
    }
    g.finish();
}

criterion_group!(benches, import, estimate_segment, fit_develop_export);
criterion_main!(benches);
