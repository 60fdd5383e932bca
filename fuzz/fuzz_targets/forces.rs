//! Fuzz target: the forces reader on arbitrary UTF-8 text (the readers see text only after
//! `decode_text` has refused binary data and bad UTF-8).
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = ingest::formats::ma_forces::parse_forces(Path::new("fuzz.forces"), text);
    }
});
