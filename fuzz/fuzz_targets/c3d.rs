//! Fuzz target: the C3D reader on arbitrary bytes.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;

// c3dio panics on some malformed data; `parse_c3d` catches those panics with `catch_unwind`.
// libFuzzer's panic hook would abort first, so install a silent one: a panic that escapes
// `parse_c3d` (our own code) still reaches libFuzzer and counts as a crash.
static HOOK: std::sync::Once = std::sync::Once::new();

fuzz_target!(|data: &[u8]| {
    HOOK.call_once(|| std::panic::set_hook(Box::new(|_| {})));
    let _ = ingest::formats::c3d::parse_c3d(Path::new("fuzz.c3d"), data, Default::default());
});
