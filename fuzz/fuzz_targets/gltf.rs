//! glTF JSON reader on arbitrary bytes (only `data:` buffers can load: no folder is
//! given, so external URIs are refused).
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use torse::io::limits::ImportLimits;

fuzz_target!(|data: &[u8]| {
    let limits = ImportLimits { max_file_bytes: 1 << 20, max_vertices: 1 << 20, max_triangles: 1 << 20, max_nesting: 64 };
    let _ = torse::io::gltf::read_gltf_slice(data, Path::new("fuzz.gltf"), None, &limits);
});
