//! Fuzz target: the `trials.csv` manifest parser on arbitrary bytes; rows it accepts have
//! non-empty identities and force paths and a finite, positive mass.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(rows) = ingest::manifest::parse(Path::new("trials.csv"), data) {
        for r in rows {
            assert!(!r.subject.is_empty() && !r.force.is_empty());
            assert!(r.mass_kg.is_none_or(|m| m.is_finite() && m > 0.0));
        }
    }
});
