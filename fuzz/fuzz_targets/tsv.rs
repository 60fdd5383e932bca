//! Fuzz target: the QTM 3D and force TSV readers on arbitrary bytes (plain or gzip).
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let p = Path::new("fuzz.tsv");
    if let Ok(text) = ingest::formats::text::decode_text(p, data.to_vec(), 1 << 24, "fuzz") {
        let _ = ingest::formats::qtm_3d::parse_markers(p, &text);
        let _ = ingest::formats::qtm_force::parse_force(p, &text, ingest::MomentUnit::NewtonMetre);
    }
});
