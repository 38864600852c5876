//! Times the OBJ reader: `cargo run --release --example read_time -- IN.obj [N]`
//! prints the median, fastest and slowest of N reads (wall and CPU seconds).
use std::path::Path;
use std::time::Instant;
use torse::io::limits::ImportLimits;

fn cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let f: Vec<&str> = s.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let tick = 100.0;
    (f.get(11).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0) + f.get(12).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0)) / tick
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5);
    let mut walls = Vec::new();
    let mut cpus = Vec::new();
    for _ in 0..n {
        let (t0, c0) = (Instant::now(), cpu());
        let m = torse::io::obj::read_obj(Path::new(&args[1]), &ImportLimits::default()).expect("read");
        walls.push(t0.elapsed().as_secs_f64());
        cpus.push(cpu() - c0);
        drop(m);
    }
    walls.sort_by(f64::total_cmp);
    cpus.sort_by(f64::total_cmp);
    println!("read wall median {:.3} min {:.3} max {:.3}; cpu median {:.2}", walls[n / 2], walls[0], walls[n - 1], cpus[n / 2]);
}
