//! Mains hum (docs/method.md §5): a sinusoid at the mains frequency fitted over each flight of
//! the unfiltered leg force and subtracted around that flight, so that the contact edges are
//! placed on the force alone.

use serde::{Deserialize, Serialize};

/// Which mains hum is taken out of the unfiltered leg force before the contact edges are placed.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
pub enum MainsHum {
    /// Nothing is removed (default).
    #[default]
    #[serde(rename = "none")]
    None,
    /// 50 Hz mains (Europe, most of Africa and Asia).
    #[serde(rename = "50_hz")]
    Hz50,
    /// 60 Hz mains (the Americas, parts of Asia).
    #[serde(rename = "60_hz")]
    Hz60,
}

impl MainsHum {
    /// The mains frequency, Hz; `None` when nothing is removed.
    pub fn frequency_hz(self) -> Option<f64> {
        match self {
            MainsHum::None => None,
            MainsHum::Hz50 => Some(50.0),
            MainsHum::Hz60 => Some(60.0),
        }
    }

    /// The setting's value as written (`none`, `50_hz`, `60_hz`).
    pub fn name(self) -> &'static str {
        match self {
            MainsHum::None => "none",
            MainsHum::Hz50 => "50_hz",
            MainsHum::Hz60 => "60_hz",
        }
    }
}

/// Shortest flight whose hum is fitted, in mains periods (after the trim).
const MIN_PERIODS: f64 = 2.0;
/// Trimmed from each end of an unloaded run before the fit, s: the edges' first rise.
const TRIM_S: f64 = 0.003;

/// One flight's fitted hum: samples `start..end` and the sine and cosine amplitudes, N.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FlightHum {
    start: usize,
    end: usize,
    sin_n: f64,
    cos_n: f64,
}

/// Subtracts a hum of `freq_hz` from `force_n` in place. Each flight (a sample range
/// `start..end`, in time order) that lasts at least two periods once 3 ms are trimmed from each
/// end gets its own least-squares `c + a·sin ωt + b·cos ωt`; each sample within `reach_s` of a
/// fitted flight loses the `a·sin ωt + b·cos ωt` of the nearest one (the constant is the
/// zeroing's and stays). Mains drifts by a tenth of a hertz, so one fit per flight, carried at
/// most `reach_s` (a phase error of 2π·0.1·0.25 s ≈ 0.16 rad at 0.25 s), not one per trial.
/// Returns the flights fitted.
pub fn remove_hum(
    force_n: &mut [f64],
    flights: &[(usize, usize)],
    freq_hz: f64,
    rate_hz: f64,
    reach_s: f64,
) -> usize {
    let n = force_n.len();
    let w = 2.0 * std::f64::consts::PI * freq_hz / rate_hz;
    let trim = (TRIM_S * rate_hz).ceil() as usize;
    let min_len = (MIN_PERIODS * rate_hz / freq_hz).ceil() as usize;
    let flights: Vec<FlightHum> = flights
        .iter()
        .filter_map(|&(s, e)| {
            let (a, b) = (s + trim, e.min(n).saturating_sub(trim));
            (b > a && b - a >= min_len)
                .then(|| fit_hum(&force_n[a..b], a, w))
                .flatten()
        })
        .collect();
    let reach = (reach_s * rate_hz).round() as usize;
    for (k, h) in flights.iter().enumerate() {
        // This flight's share: half-way to its neighbours, and no further than `reach`.
        let lo = match k {
            0 => 0,
            _ => (flights[k - 1].end + h.start) / 2,
        }
        .max(h.start.saturating_sub(reach));
        let hi = match flights.get(k + 1) {
            Some(nx) => (h.end + nx.start) / 2,
            None => n,
        }
        .min(h.end + reach)
        .min(n);
        for (j, f) in force_n.iter_mut().enumerate().take(hi).skip(lo) {
            let (sn, cs) = (w * j as f64).sin_cos();
            *f -= h.sin_n * sn + h.cos_n * cs;
        }
    }
    flights.len()
}

/// Least squares of `c + a sin(w j) + b cos(w j)` over `x[j − start]`; `None` if singular.
fn fit_hum(x: &[f64], start: usize, w: f64) -> Option<FlightHum> {
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    let mut r = nalgebra::Vector3::<f64>::zeros();
    for (k, &v) in x.iter().enumerate() {
        let (sn, cs) = (w * (start + k) as f64).sin_cos();
        let p = nalgebra::Vector3::new(1.0, sn, cs);
        m += p * p.transpose();
        r += p * v;
    }
    let c = m.lu().solve(&r)?;
    Some(FlightHum {
        start,
        end: start + x.len(),
        sin_n: c[1],
        cos_n: c[2],
    })
}

#[cfg(test)]
#[allow(clippy::disallowed_macros)] // measurements printed by tests
mod tests {
    use super::*;

    /// Flights of 0.1 s between 0.2 s stances of a half-sine; a 2 N hum whose phase and
    /// amplitude differ from flight to flight would not be caught by one fit per trial.
    #[test]
    fn the_hum_of_each_flight_is_taken_out_and_the_force_left() {
        let rate = 1000.0;
        let n = 3000;
        let (mut force, mut truth) = (vec![0.0; n], vec![0.0; n]);
        for j in 0..n {
            let t = j as f64 / rate;
            let phase = t % 0.3;
            let f = if phase >= 0.1 {
                1500.0 * (std::f64::consts::PI * (phase - 0.1) / 0.2).sin()
            } else {
                0.0
            };
            // The mains at 50.08 Hz, its amplitude growing from 2 to 2.6 N.
            let hum = (2.0 + 0.2 * t) * (2.0 * std::f64::consts::PI * 50.08 * t + 0.7).sin();
            truth[j] = f + 3.0;
            force[j] = f + 3.0 + hum;
        }
        let flights: Vec<(usize, usize)> = (0..10).map(|k| (300 * k, 300 * k + 100)).collect();
        let fitted = remove_hum(&mut force, &flights, 50.0, rate, 0.25);
        assert_eq!(fitted, 10);
        // In flight and at the edges (the first and last 20 ms of each stance with a flight on
        // either side) the force is the true one to 0.15 N (what 0.08 Hz of mismatch leaves
        // 70 ms from a flight's centre); the offset of 3 N stays.
        let worst = (0..2800)
            .filter(|&j| {
                let p = (j as f64 / rate) % 0.3;
                !(0.12..=0.28).contains(&p)
            })
            .map(|j| (force[j] - truth[j]).abs())
            .fold(0.0, f64::max);
        eprintln!("hum left at the edges: {worst:.3} N");
        assert!(worst < 0.15, "worst {worst} N");
        // With no flight nothing is fitted and nothing changes.
        let mut untouched = force.clone();
        assert_eq!(remove_hum(&mut untouched, &[], 50.0, rate, 0.25), 0);
        assert_eq!(untouched, force);
    }

    /// Flights shorter than two periods are not fitted, and nothing beyond `reach_s` changes.
    #[test]
    fn short_flights_and_far_samples_are_left_alone() {
        let rate = 1000.0;
        let mut force: Vec<f64> = (0..2000)
            .map(|j| (2.0 * std::f64::consts::PI * 50.0 * j as f64 / rate).sin())
            .collect();
        let before = force.clone();
        let short = (100, 135); // 29 ms once trimmed
        assert_eq!(remove_hum(&mut force, &[short], 50.0, rate, 0.25), 0);
        assert_eq!(force, before);
        assert_eq!(
            remove_hum(&mut force, &[short, (1000, 1100)], 50.0, rate, 0.25),
            1
        );
        for j in (0..2000).filter(|j| !(747..1353).contains(j)) {
            assert_eq!(force[j], before[j], "sample {j}");
        }
        assert!(force[1050].abs() < 1e-9 && force[760].abs() < 1e-9);
    }
}
