use std::path::Path;
use torse::io::step_in::*;

#[test]
fn explore() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/step");
    let mut names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().map_or(false, |e| e.eq_ignore_ascii_case("step"))).collect();
    names.sort();
    for p in names {
        let t = std::time::Instant::now();
        match read_step(&p, &StepReadOptions::default()) {
            Ok(m) => {
                println!("== {} {:?} faces {} in {:?}", p.display(), m.unit, m.faces.len(), t.elapsed());
                for n in &m.notes { if !n.starts_with("solid ") { println!("   note: {n}"); } }
                println!("   bbox {:?} total_area {:.6}", m.bbox(), m.faces.iter().map(|f| f.samples.area()).sum::<f64>());
                for f in m.faces.iter().take(4) {
                    println!("   {} s{} {:?} pts {} tris {} area {:.4} loops {} nb {:?}", f.id, f.solid, f.kind, f.samples.points.len(), f.samples.triangles.len(), f.samples.area(), f.boundary.len(), f.neighbours);
                }
            }
            Err(e) => println!("== {} ERROR {e}", p.display()),
        }
    }
}
