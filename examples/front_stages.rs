//! Times the front end of `torse fit` (OBJ read, weld, estimate, segment) on one
//! file and optionally dumps its results, so that a change to these stages can be
//! checked to leave them unchanged.
//!
//! `cargo run --release --example front_stages -- IN.obj [DUMP_DIR]`
//!
//! With `SEGMENT_RUNS=N` the segmentation is timed N more times on the same
//! estimates (median, min, max).
//! With `REPEAT=n` in the environment it only welds and estimates, `n` times, and
//! prints the median wall and CPU times of the two stages.
//!
//! The dump holds the read and welded meshes (exact bits), the per-slot estimates
//! as little-endian f64 arrays and the whole segmentation (everything `segment`
//! returns: assignment, each segment's vertices, triangles, frame, boundary loops,
//! neighbours and figures) as JSON; compare two dumps
//! with `scripts/compare_front_dump.py`.
use std::io::Write;
use std::path::Path;
use std::time::Instant;
use torse::estimate::{estimate, weld, EstimateOptions, WELD_REL_TOL};
use torse::io::limits::ImportLimits;
use torse::segment::{segment, SegmentOptions};

fn f64s(path: &Path, data: impl Iterator<Item = f64>) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    for x in data {
        f.write_all(&x.to_le_bytes())?;
    }
    f.flush()
}

fn u32s(path: &Path, data: impl Iterator<Item = u32>) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    for x in data {
        f.write_all(&x.to_le_bytes())?;
    }
    f.flush()
}

/// CPU time (user + system, all threads) of this process so far, in seconds
/// (from `/proc/self/stat`, clock ticks of 10 ms; 0 where that is not readable).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let tick = |i: usize| fields.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

/// Per-thread CPU seconds `(main thread, other threads)` from `/proc/self/task`.
fn thread_cpu() -> (f64, Vec<(u64, f64)>) {
    let me = std::fs::read_to_string("/proc/thread-self/stat").unwrap_or_default();
    let my_id: u64 = me.split_whitespace().next().and_then(|x| x.parse().ok()).unwrap_or(0);
    let mut main = 0.0;
    let mut others = Vec::new();
    for e in std::fs::read_dir("/proc/self/task").into_iter().flatten().flatten() {
        let id: u64 = e.file_name().to_string_lossy().parse().unwrap_or(0);
        let stat = std::fs::read_to_string(e.path().join("stat")).unwrap_or_default();
        let fields: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
        let tick = |i: usize| fields.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
        let cpu = (tick(11) + tick(12)) / 100.0;
        if id == my_id {
            main = cpu;
        } else {
            others.push((id, cpu));
        }
    }
    (main, others)
}

/// Wall time the work between two [`thread_cpu`] readings would take on idle
/// cores: the main thread's CPU time plus that of the busiest other thread.
fn quiet_wall(a: &(f64, Vec<(u64, f64)>), b: &(f64, Vec<(u64, f64)>)) -> f64 {
    let busiest = b.1.iter().map(|(id, c)| c - a.1.iter().find(|x| x.0 == *id).map_or(0.0, |x| x.1)).fold(0.0f64, f64::max);
    (b.0 - a.0) + busiest
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let input = args.get(1).ok_or("usage: front_stages IN.obj [DUMP_DIR]")?;
    let dump = args.get(2).map(Path::new);
    if std::env::var_os("READ_ONLY").is_some() {
        for _ in 0..3 {
            let t = Instant::now();
            let c = cpu_seconds();
            let m = torse::io::obj::read_obj(Path::new(input), &ImportLimits::default())?.mesh;
            println!("read {:.3} s, cpu {:.2} s, {} vertices", t.elapsed().as_secs_f64(), cpu_seconds() - c, m.positions.len());
        }
        return Ok(());
    }
    if let Some(n) = std::env::var("REPEAT").ok().and_then(|x| x.parse::<usize>().ok()) {
        // weld and estimate only, `n` times: medians on a busy machine
        let m = torse::io::obj::read_obj(Path::new(input), &ImportLimits::default())?.mesh;
        let diag = m.bbox_diagonal();
        let (mut wt, mut wc, mut et, mut ec) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for _ in 0..n {
            let (t0, c0) = (Instant::now(), cpu_seconds());
            let (w, _) = weld(&m, WELD_REL_TOL * diag);
            let (t1, c1) = (Instant::now(), cpu_seconds());
            let est = estimate(&w, &EstimateOptions::default())?;
            let (t2, c2) = (Instant::now(), cpu_seconds());
            drop(est);
            wt.push((t1 - t0).as_secs_f64());
            wc.push(c1 - c0);
            et.push((t2 - t1).as_secs_f64());
            ec.push(c2 - c1);
        }
        let med = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        println!("median of {n}: weld {:.3} s (cpu {:.2}), estimate {:.3} s (cpu {:.2})", med(&mut wt), med(&mut wc), med(&mut et), med(&mut ec));
        return Ok(());
    }
    let c0 = cpu_seconds();
    let q0 = thread_cpu();
    let t0 = Instant::now();
    let m = torse::io::obj::read_obj(Path::new(input), &ImportLimits::default())?.mesh;
    let t1 = Instant::now();
    let c1 = cpu_seconds();
    let q1 = thread_cpu();
    let diag = m.bbox_diagonal();
    let (w, _) = weld(&m, WELD_REL_TOL * diag);
    let t2 = Instant::now();
    let c2 = cpu_seconds();
    let q2 = thread_cpu();
    let est = estimate(&w, &EstimateOptions::default())?;
    let t3 = Instant::now();
    let c3 = cpu_seconds();
    let q3 = thread_cpu();
    let seg = segment(&w, &est, &SegmentOptions::default())?;
    let t4 = Instant::now();
    let c4 = cpu_seconds();
    let q4 = thread_cpu();
    println!(
        "read {:.3} weld {:.3} estimate {:.3} segment {:.3} total {:.3}  ({} segments)",
        (t1 - t0).as_secs_f64(),
        (t2 - t1).as_secs_f64(),
        (t3 - t2).as_secs_f64(),
        (t4 - t3).as_secs_f64(),
        (t4 - t0).as_secs_f64(),
        seg.segments.len()
    );
    println!("cpu  read {:.2} weld {:.2} estimate {:.2} segment {:.2} total {:.2}", c1 - c0, c2 - c1, c3 - c2, c4 - c3, c4 - c0);
    println!(
        "idle-core estimate  read {:.2} weld {:.2} estimate {:.2} segment {:.2} total {:.2}",
        quiet_wall(&q0, &q1),
        quiet_wall(&q1, &q2),
        quiet_wall(&q2, &q3),
        quiet_wall(&q3, &q4),
        quiet_wall(&q0, &q4)
    );
    // SEGMENT_RUNS=N: time the segmentation N more times on the same estimates
    // (median and spread), which is steadier than whole runs on a busy machine
    let runs: usize = std::env::var("SEGMENT_RUNS").ok().and_then(|x| x.parse().ok()).unwrap_or(0);
    if runs > 0 {
        let mut times = Vec::with_capacity(runs);
        let mut cpus = Vec::with_capacity(runs);
        let mut quiet = Vec::with_capacity(runs);
        for _ in 0..runs {
            let t = Instant::now();
            let c = cpu_seconds();
            let q = thread_cpu();
            let again = segment(&w, &est, &SegmentOptions::default())?;
            times.push(t.elapsed().as_secs_f64());
            cpus.push(cpu_seconds() - c);
            quiet.push(quiet_wall(&q, &thread_cpu()));
            if again.segment_of_triangle != seg.segment_of_triangle {
                return Err("segmentation differs between runs".into());
            }
        }
        times.sort_by(f64::total_cmp);
        cpus.sort_by(f64::total_cmp);
        quiet.sort_by(f64::total_cmp);
        println!(
            "segment x{runs}: median {:.3} s, min {:.3} s, max {:.3} s; cpu median {:.2} s; idle-core estimate median {:.2} s",
            times[runs / 2],
            times[0],
            times[runs - 1],
            cpus[runs / 2],
            quiet[runs / 2]
        );
    }
    if let Some(d) = dump {
        std::fs::create_dir_all(d)?;
        for (name, mesh) in [("read", &m), ("weld", &w)] {
            f64s(&d.join(format!("{name}_positions")), mesh.positions.iter().flatten().copied())?;
            u32s(&d.join(format!("{name}_triangles")), mesh.triangles.iter().flatten().copied())?;
            u32s(&d.join(format!("{name}_parts")), mesh.part_of_triangle.iter().copied())?;
            std::fs::write(d.join(format!("{name}_part_names")), mesh.part_names.join("\n"))?;
        }
        f64s(&d.join("normals"), est.normals.iter().flatten().copied())?;
        f64s(&d.join("curvatures"), est.curvatures.iter().flatten().copied())?;
        f64s(&d.join("rulings"), est.rulings.iter().flat_map(|r| r.unwrap_or([f64::NAN; 3])))?;
        f64s(&d.join("ruling_signal"), est.ruling_signal.iter().copied())?;
        f64s(&d.join("normal_sigma"), est.normal_sigma.iter().copied())?;
        f64s(&d.join("radius"), est.radius.iter().copied())?;
        u32s(&d.join("slot_vertex"), est.slot_vertex.iter().copied())?;
        u32s(&d.join("corner_slots"), est.corner_slots.iter().flatten().copied())?;
        u32s(&d.join("singular"), est.singular.iter().map(|&b| b as u32))?;
        f64s(&d.join("normal_spread"), est.normal_spread.iter().copied())?;
        f64s(&d.join("major_directions"), est.major_directions.iter().flatten().copied())?;
        f64s(&d.join("curvature_sigma"), est.curvature_sigma.iter().copied())?;
        f64s(&d.join("fit_residual"), est.fit_residual.iter().copied())?;
        u32s(&d.join("neighbour_count"), est.neighbour_count.iter().copied())?;
        f64s(&d.join("angle_defect"), est.angle_defect.iter().copied())?;
        f64s(&d.join("vertex_area"), est.vertex_area.iter().copied())?;
        f64s(&d.join("gaussian_curvature"), est.gaussian_curvature.iter().copied())?;
        f64s(&d.join("fit_gaussian_curvature"), est.fit_gaussian_curvature.iter().copied())?;
        u32s(&d.join("on_boundary"), est.on_boundary.iter().map(|&b| b as u32))?;
        u32s(&d.join("edge_kind"), est.topology.edge_kind.iter().flatten().map(|&k| k as u32))?;
        std::fs::write(d.join("summary.json"), serde_json::to_string(&est.summary)?)?;
        std::fs::write(d.join("segmentation.json"), serde_json::to_string(&seg)?)?;
    }
    Ok(())
}
