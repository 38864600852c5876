//! Times the F3 fit (assembly of the normal equations and banded solve) on `m`
//! points with `n` control planes, and the machine's memory read bandwidth, and
//! prints one JSON line. `scripts/bench` compares it with SciPy's least-squares
//! spline fit of the same size.
//!
//! ```sh
//! cargo run --release --example fit_time -- M [N]
//! ```
//! The bandwidth bound is the time to stream the fit's data once through memory:
//! the points (`m × size_of::<PointDatum>()` bytes) read by the assembly. The solve
//! touches only the band (`2n × 4(k+1)` numbers) and is negligible at large `m`.
use std::time::Instant;
use torse::fit::{assemble, choose_space, FitData, FitOptions, PointDatum};

fn points(m: usize) -> FitData {
    torse::demo::benchmark_cone_points(m)
}

/// Read bandwidth in bytes/s: the best of a few sums over a 256 MiB buffer.
fn bandwidth() -> f64 {
    let v = vec![1.0f64; 32 << 20];
    let mut best = f64::INFINITY;
    let mut acc = 0.0;
    for _ in 0..5 {
        let t = Instant::now();
        // four accumulators so that the adds do not limit the stream
        let mut s = [0.0f64; 4];
        for c in v.chunks_exact(4) {
            for k in 0..4 {
                s[k] += c[k];
            }
        }
        acc += s.iter().sum::<f64>();
        best = best.min(t.elapsed().as_secs_f64());
    }
    std::hint::black_box(acc);
    (v.len() * 8) as f64 / best
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let m: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1_000_000);
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(40);
    let data = points(m);
    let opts = FitOptions::default().with_control_planes(n);
    let Ok(space) = choose_space(&data, &opts) else {
        eprintln!("no spline space for {m} points and {n} control planes");
        std::process::exit(1);
    };
    let reps = (2_000_000 / m.max(1)).clamp(3, 200);
    let mut best = f64::INFINITY;
    let mut check = 0.0;
    for _ in 0..reps {
        let t = Instant::now();
        let Ok(ne) = assemble(&data, &space, &opts) else { std::process::exit(1) };
        let Ok((x, _)) = ne.a.solve(&ne.rhs) else { std::process::exit(1) };
        best = best.min(t.elapsed().as_secs_f64());
        check += x[0];
    }
    std::hint::black_box(check);
    // peak memory of the fit alone, before the bandwidth probe allocates its buffer
    let peak_kib: f64 = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| l.split_whitespace().nth(1)?.parse().ok()))
        .unwrap_or(f64::NAN);
    let bw = bandwidth();
    let bytes = (m * std::mem::size_of::<PointDatum>()) as f64;
    println!(
        "{{\"samples\": {m}, \"control_planes\": {n}, \"seconds\": {best:.6e}, \"bytes\": {bytes}, \"bandwidth_bytes_per_s\": {bw:.6e}, \"bandwidth_bound_seconds\": {:.6e}, \"ratio_to_bound\": {:.3}, \"peak_mib\": {:.1}}}",
        bytes / bw,
        best / (bytes / bw),
        peak_kib / 1024.0
    );
}
