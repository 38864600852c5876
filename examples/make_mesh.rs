//! Writes a developable test mesh as OBJ: a sector of a cone (the benchmark's part).
//!
//! ```sh
//! cargo run --release --example make_mesh -- OUT.obj [VERTICES] [NOISE]
//! ```
//! `VERTICES` (default 1,000,000) is rounded to a grid of `n × n`; `NOISE` is the
//! amplitude of a deterministic pseudo-random offset along the normal, relative to
//! the bounding-box diagonal (default 0). The cone has its apex at the origin, axis x,
//! half-angle 20°, and covers x ∈ [40, 100] and an angle of 2.2 rad, so all normals
//! lie within 80° of one direction (one segment).
use std::io::Write;

fn main() -> std::io::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let out = args.get(1).map(String::as_str).unwrap_or("cone.obj");
    let nv: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1_000_000);
    let noise: f64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let n = ((nv as f64).sqrt().round() as usize).max(2);
    let th = 20f64.to_radians();
    let (x0, x1, p0, p1) = (40.0, 100.0, 0.2, 2.4);
    // bounding-box diagonal, near enough for the noise scale
    let r1 = x1 * th.tan();
    let diag = ((x1 - x0).powi(2) + 2.0 * (2.0 * r1).powi(2)).sqrt();
    let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut rnd = || {
        // xorshift64*: reproducible, no dependency
        seed ^= seed >> 12;
        seed ^= seed << 25;
        seed ^= seed >> 27;
        (seed.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut w = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(out)?);
    writeln!(w, "# cone sector, {n} x {n} vertices, noise {noise} of the diagonal")?;
    writeln!(w, "o cone")?;
    for i in 0..n {
        let x = x0 + (x1 - x0) * i as f64 / (n - 1) as f64;
        let r = x * th.tan();
        for j in 0..n {
            let phi = p0 + (p1 - p0) * j as f64 / (n - 1) as f64;
            let (c, s) = (phi.cos(), phi.sin());
            let d = noise * diag * rnd();
            let nrm = [-th.sin(), th.cos() * c, th.cos() * s];
            writeln!(w, "v {:.9} {:.9} {:.9}", x + d * nrm[0], r * c + d * nrm[1], r * s + d * nrm[2])?;
        }
    }
    for i in 0..n - 1 {
        for j in 0..n - 1 {
            let a = i * n + j + 1;
            let (b, c, d) = (a + 1, a + n, a + n + 1);
            writeln!(w, "f {a} {b} {d}")?;
            writeln!(w, "f {a} {d} {c}")?;
        }
    }
    w.flush()
}
