//! Fuzz target: settings TOML for the ingest and estimate stages. Whatever parses and passes
//! `validate()` must be usable: every number finite, thresholds ordered.
#![no_main]
use libfuzzer_sys::fuzz_target;

#[derive(serde::Deserialize)]
#[serde(default)]
#[derive(Default)]
struct Settings {
    ingest: ingest::IngestSettings,
    estimate: estimate::EstimateSettings,
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(s) = toml::from_str::<Settings>(text) else {
        return;
    };
    if s.ingest.validate().is_ok() {
        let i = &s.ingest;
        for v in [i.max_gap_s, i.cop_min_force_n, i.quiet.min_s, i.gravity_m_s2, i.max_input_mb] {
            assert!(v.is_finite() && v >= 0.0);
        }
        assert!(i.max_input_bytes() >= 1 << 20);
    }
    if s.estimate.validate().is_ok() {
        let e = &s.estimate;
        assert!(e.cutoff_hz.is_finite() && e.cutoff_hz > 0.0);
        assert!(e.hysteresis_bw < e.stance_threshold_bw);
        assert!(e.fit.epsilon > 0.0 && e.fit.epsilon.is_finite());
        assert!((1..=10).contains(&e.filter_order));
    }
});
