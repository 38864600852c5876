//! STEP reader on arbitrary bytes. The reader's own `catch_unwind` turns a panic
//! into an error, but libfuzzer-sys installs a panic hook that aborts before the
//! unwind, so every panic still shows up here as a crash to be fixed.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use torse::io::step_in::{StepLimits, StepReadOptions};

fuzz_target!(|data: &[u8]| {
    let opts = StepReadOptions {
        samples_per_face: 200,
        limits: StepLimits { max_file_bytes: 1 << 20, max_entities: 100_000, max_samples: 200_000, ..StepLimits::default() },
        skip_unreadable_faces: false,
    };
    let _ = torse::io::step_in::read_step_bytes(data, Path::new("fuzz.step"), &opts);
});
