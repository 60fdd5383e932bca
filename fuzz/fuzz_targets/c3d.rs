//! Fuzz target: the C3D reader on arbitrary bytes.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let _ = ingest::c3d::parse_c3d(Path::new("fuzz.c3d"), data, Default::default());
});
