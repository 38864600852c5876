//! OBJ reader on arbitrary bytes: must return a mesh or a typed error, never panic,
//! hang or allocate beyond the limits.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use torse::io::limits::ImportLimits;

fuzz_target!(|data: &[u8]| {
    let limits = fuzz_limits();
    let _ = torse::io::obj::read_obj_from(data, Path::new("fuzz.obj"), &limits);
});

/// Caps sized for the fuzzer: the defaults allow gigabyte meshes, which libFuzzer's
/// 2 GB RSS limit would report as an out-of-memory even though they are legal.
fn fuzz_limits() -> ImportLimits {
    ImportLimits { max_file_bytes: 1 << 20, max_vertices: 1 << 20, max_triangles: 1 << 20, max_nesting: 64 }
}
