//! GLB reader on arbitrary bytes (the `.glb` name forces binary parsing).
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use torse::io::limits::ImportLimits;

fuzz_target!(|data: &[u8]| {
    let limits = ImportLimits { max_file_bytes: 1 << 20, max_vertices: 1 << 20, max_triangles: 1 << 20, max_nesting: 64 };
    let _ = torse::io::gltf::read_gltf_slice(data, Path::new("fuzz.glb"), None, &limits);
});
