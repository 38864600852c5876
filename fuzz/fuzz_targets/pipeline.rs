//! Import → estimate → segment on small OBJ meshes: what survives the reader must
//! not crash the analysis stages either.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use torse::io::limits::ImportLimits;
use torse::mesh::LengthUnit;
use torse::pipeline::import::Input;

fuzz_target!(|data: &[u8]| {
    // small meshes only: the stages are superlinear in places and the fuzzer needs speed
    let limits = ImportLimits { max_file_bytes: 1 << 14, max_vertices: 400, max_triangles: 800, max_nesting: 8 };
    let path = Path::new("fuzz.obj");
    let Ok(mesh) = torse::io::obj::read_obj_from(data, path, &limits) else { return };
    if mesh.triangles.is_empty() {
        return;
    }
    let input = Input { path: path.to_path_buf(), unit: LengthUnit::Unitless, mesh, exact_normals: false, cad: None, notes: vec![] };
    let mut notes = Vec::new();
    let _ = torse::pipeline::run::segments_estimated(&input, &mut notes);
});
