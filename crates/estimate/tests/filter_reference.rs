//! The Butterworth forward-backward filter against scipy's `sosfiltfilt` reference vectors
//! (made by `scripts/make_filter_fixtures.py`; inputs repeated here by the same formulas).

use estimate::filter::{Butterworth, Padding};

fn lcg_noise(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        })
        .collect()
}

fn hopping(n: usize, fs: f64) -> Vec<f64> {
    let noise = lcg_noise(n, 7);
    (0..n)
        .map(|i| {
            let t = i as f64 / fs;
            1822.0
                * (2.0 * std::f64::consts::PI * 2.5 * t)
                    .sin()
                    .max(0.0)
                    .powf(1.5)
                + 5.0 * noise[i]
        })
        .collect()
}

fn chirp_step(n: usize, fs: f64) -> Vec<f64> {
    let noise = lcg_noise(n, 11);
    (0..n)
        .map(|i| {
            let t = i as f64 / fs;
            let step = if t > 7.3 { 1.0 } else { 0.0 };
            step + 0.3 * (2.0 * std::f64::consts::PI * (0.5 + 2.0 * t) * t).sin() + 0.01 * noise[i]
        })
        .collect()
}

fn reference(name: &str) -> Vec<f64> {
    let path = format!(
        "{}/tests/fixtures/sosfiltfilt_{name}.f64",
        env!("CARGO_MANIFEST_DIR")
    );
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

fn check(name: &str, x: Vec<f64>, fs: f64, order: usize, fc: f64, pad: Padding) {
    let f = Butterworth::low_pass(order, fc, fs).unwrap();
    let y = f.filtfilt(&x, pad, None).unwrap();
    let r = reference(name);
    assert_eq!(y.len(), r.len());
    let worst = y
        .iter()
        .zip(&r)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    // Tolerance 1e-9 absolute over every sample, edges included.
    assert!(worst < 1e-9, "{name}: max |rust − scipy| = {worst:e}");
}

#[test]
fn hopping_force_order5_25hz_odd_padding() {
    check(
        "hopping_o5_25hz_1000_odd",
        hopping(30000, 1000.0),
        1000.0,
        5,
        25.0,
        Padding::Odd,
    );
}

#[test]
fn chirp_and_step_order5_25hz_odd_padding() {
    check(
        "chirp_o5_25hz_1000_odd",
        chirp_step(30000, 1000.0),
        1000.0,
        5,
        25.0,
        Padding::Odd,
    );
}

#[test]
fn chirp_and_step_order4_10hz_at_200hz_even_padding() {
    check(
        "chirp_o4_10hz_200_even",
        chirp_step(6000, 200.0),
        200.0,
        4,
        10.0,
        Padding::Even,
    );
}
