use torse::io::step_in::{read_step, StepReadOptions, SurfaceKind};
fn main() {
    let p = std::env::args().nth(1).unwrap();
    let m = read_step(std::path::Path::new(&p), &StepReadOptions::default()).unwrap();
    for f in &m.faces {
        let k = match &f.kind { SurfaceKind::Plane{..} => "plane".to_string(), k => format!("{k:?}") };
        println!("{} solid {} {} samples {} loops {:?}", f.id, f.solid, k, f.samples.points.len(), f.boundary.iter().map(|l| l.len()).collect::<Vec<_>>());
        if std::env::args().nth(2).is_some() && !matches!(f.kind, SurfaceKind::Plane{..}) {
            for l in &f.boundary { for p in l { println!("   {:.4} {:.4} {:.4}", p[0], p[1], p[2]); } println!("   --"); }
        }
    }
}
