//! F1 fit cost against the number of given planes (10³, 10⁵, 10⁶): linear growth;
//! the F3 assembly and solve on points; foot points on a fitted surface.
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use torse::fit::{fit_type3, FitData, FitOptions, PlaneDatum};
use torse::metric::PlaneMetric;

fn planes(m: usize) -> FitData {
    let metric = PlaneMetric::point_masses(&[[-1.0, 0.0], [1.0, 0.0], [0.0, 1.0]], None);
    let planes = (0..m)
        .map(|i| {
            let t = -0.7 + 1.4 * (i as f64 + 0.5) / m as f64;
            PlaneDatum { t, plane: [t.acos(), -(1.0 - t * t).sqrt()], metric, weight: 1.0 }
        })
        .collect();
    FitData { planes, ..Default::default() }
}

fn points(m: usize) -> FitData {
    torse::demo::benchmark_cone_points(m)
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("f1_planes");
    g.sample_size(10);
    for m in [1_000usize, 100_000, 1_000_000] {
        let data = planes(m);
        let opts = FitOptions::default().with_control_planes(40);
        g.throughput(Throughput::Elements(m as u64));
        g.bench_with_input(BenchmarkId::from_parameter(m), &data, |b, d| b.iter(|| fit_type3(d, &opts).map(|r| r.objective)));
    }
    g.finish();
    let mut g = c.benchmark_group("f3_points_solve");
    g.sample_size(10);
    for m in [1_000usize, 100_000, 1_000_000] {
        let data = points(m);
        let opts = FitOptions::default().with_control_planes(40);
        let space = torse::fit::choose_space(&data, &opts).expect("space");
        g.throughput(Throughput::Elements(m as u64));
        g.bench_with_input(BenchmarkId::from_parameter(m), &data, |b, d| {
            b.iter(|| torse::fit::assemble(d, &space, &opts).map(|ne| ne.a.solve(&ne.rhs).map(|x| x.1)))
        });
    }
    g.finish();
    // parameter correction and deviations: a Newton foot-point search per sample
    let mut g = c.benchmark_group("foot_points");
    g.sample_size(10);
    let data = points(100_000);
    let fit = fit_type3(&data, &FitOptions::default().with_control_planes(40)).expect("fit");
    g.throughput(Throughput::Elements(data.points.len() as u64));
    g.bench_function("100000", |b| b.iter(|| data.points.iter().map(|p| torse::fit::foot_point(&fit.surface, &p.p, p.t).1).fold(0.0f64, f64::max)));
    g.bench_function("deviations_100000", |b| b.iter(|| torse::fit::point_deviations(&fit.surface, &data.points).max));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
