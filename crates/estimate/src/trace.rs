//! A trial over its whole recording, thinned for the trial page: the vertical force, the leg
//! length, the marker gaps, and what calibration found (quiet window, plate offset, the flight
//! gravity test of the marker CoM).

use ingest::Trial;
use serde::{Deserialize, Serialize};

/// A stretch of missing marker data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GapSpan {
    /// The marker.
    pub marker: String,
    /// Start, s.
    pub start_s: f64,
    /// End, s.
    pub end_s: f64,
    /// Filled by interpolation (`true`) or left open (masked).
    pub filled: bool,
}

/// What the trial page draws and tabulates.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TrialTrace {
    /// Times of `force_n`, s.
    pub force_time_s: Vec<f64>,
    /// Vertical ground reaction force after zeroing, N: the minimum and maximum of each bucket
    /// of samples, so that peaks and flights survive the thinning.
    pub force_n: Vec<f64>,
    /// Times of `leg_length_m`, s.
    pub leg_time_s: Vec<f64>,
    /// Leg length, m (`None` inside masked gaps), the first sample of each bucket.
    pub leg_length_m: Vec<Option<f64>>,
    /// The quiet-standing window that gave body weight and l_init, s (`None`: the trial has
    /// none; see `body_weight_source` and `l_init_source`).
    pub quiet_s: Option<[f64; 2]>,
    /// Where the body weight came from (`quiet_standing`, `manifest_mass`, `setting_mass`,
    /// `hop_cycles`).
    #[serde(default)]
    pub body_weight_source: String,
    /// Where l_init came from (`quiet_standing`, `setting`, `touchdown`; empty without
    /// kinematics).
    #[serde(default)]
    pub l_init_source: String,
    /// The vertical plate reading seen in flight before zeroing, N.
    pub offset_residual_n: f64,
    /// Flight samples it was seen over.
    pub flight_samples: usize,
    /// Whether it was subtracted.
    pub offset_subtracted: bool,
    /// Marker gaps, filled and masked.
    pub gaps: Vec<GapSpan>,
    /// The marker CoM's vertical acceleration over the central half of each flight, as a
    /// fraction of −g (1 = ballistic), median over flights; `None` without markers or flights.
    pub flight_gravity_fraction: Option<f64>,
    /// Number of flights that test used.
    pub flight_gravity_flights: usize,
    /// Where the CoM came from (`markers`, `combined`, `force`; empty without kinematics).
    #[serde(default)]
    pub com_source: String,
    /// Body weight fitted with the force-integrated CoM, N (a second calibration beside the
    /// quiet-standing mean).
    #[serde(default)]
    pub body_weight_fit_n: Option<f64>,
}

/// Thins `n` samples into buckets of `k`, returning each bucket's index range.
fn buckets(n: usize, max_points: usize) -> impl Iterator<Item = std::ops::Range<usize>> {
    let k = n.div_ceil(max_points.max(1)).max(1);
    (0..n.div_ceil(k)).map(move |b| b * k..((b + 1) * k).min(n))
}

/// Least-squares second derivative of z(t) over samples: the curvature of the best parabola,
/// 2·c2 (m/s²); `None` below 5 samples.
fn parabola_acceleration(t: &[f64], z: &[f64]) -> Option<f64> {
    let n = t.len();
    if n < 5 {
        return None;
    }
    let t0 = t.iter().sum::<f64>() / n as f64;
    let mut a = nalgebra::Matrix3::<f64>::zeros();
    let mut b = nalgebra::Vector3::<f64>::zeros();
    for (&ti, &zi) in t.iter().zip(z) {
        let u = ti - t0;
        let p = nalgebra::Vector3::new(1.0, u, u * u);
        a += p * p.transpose();
        b += p * zi;
    }
    a.lu().solve(&b).map(|c| 2.0 * c[2])
}

/// The trace of a trial, thinned to about `max_points` per signal; `flights` are the (takeoff,
/// touchdown) times between detected contacts, s.
pub fn trace(trial: &Trial, flights: &[(f64, f64)], max_points: usize) -> TrialTrace {
    let rate = trial.rate_hz;
    let n = trial.force_n.len();
    let (mut force_time_s, mut force_n) = (Vec::new(), Vec::new());
    for r in buckets(n, max_points / 2) {
        let (lo, hi) = r.clone().fold((r.start, r.start), |(lo, hi), i| {
            let f = trial.force_n[i][2];
            (
                if f < trial.force_n[lo][2] { i } else { lo },
                if f > trial.force_n[hi][2] { i } else { hi },
            )
        });
        for i in if lo <= hi { [lo, hi] } else { [hi, lo] } {
            force_time_s.push(i as f64 / rate);
            force_n.push(trial.force_n[i][2]);
        }
    }
    let kin = trial.kinematics.as_ref();
    let (mut leg_time_s, mut leg_length_m) = (Vec::new(), Vec::new());
    let mut gaps = Vec::new();
    let mut flight_gravity_fraction = None;
    let mut flight_gravity_flights = 0;
    if let Some(k) = kin {
        for r in buckets(k.leg_length_m.len(), max_points) {
            leg_time_s.push(r.start as f64 / rate);
            leg_length_m.push(k.leg_length_m[r.start]);
        }
        let span = |g: &ingest::com::FilledGap, filled: bool| GapSpan {
            marker: g.marker.clone(),
            start_s: g.first_frame as f64 / k.marker_rate_hz,
            end_s: (g.first_frame + g.frames) as f64 / k.marker_rate_hz,
            filled,
        };
        gaps.extend(k.filled_gaps.iter().map(|g| span(g, true)));
        gaps.extend(k.masked_gaps.iter().map(|g| span(g, false)));
        // The flight test: a parabola through the CoM's central half of each flight.
        let g = trial.gravity_m_s2;
        let fractions: Vec<f64> = flights
            .iter()
            .filter_map(|&(to, td)| {
                let quarter = (td - to) / 4.0;
                let (a, b) = (
                    ((to + quarter) * rate).ceil() as usize,
                    ((td - quarter) * rate).floor() as usize,
                );
                let pts: Vec<(f64, f64)> = (a..=b.min(n.saturating_sub(1)))
                    .filter_map(|i| Some((i as f64 / rate, k.com_m.get(i).copied().flatten()?[2])))
                    .collect();
                let (t, z): (Vec<f64>, Vec<f64>) = pts.into_iter().unzip();
                parabola_acceleration(&t, &z).map(|acc| -acc / g)
            })
            .collect();
        flight_gravity_flights = fractions.len();
        flight_gravity_fraction = ingest::numeric::median(&fractions);
    }
    TrialTrace {
        force_time_s,
        force_n,
        leg_time_s,
        leg_length_m,
        quiet_s: trial.quiet.map(|q| [q.start_s, q.end_s]),
        body_weight_source: trial.body_weight_source.name().to_string(),
        l_init_source: kin
            .map(|k| k.l_init_source.name().to_string())
            .unwrap_or_default(),
        offset_residual_n: trial.offset.residual_n[2],
        flight_samples: trial.offset.flight_samples,
        offset_subtracted: trial.offset.subtracted,
        gaps,
        flight_gravity_fraction,
        flight_gravity_flights,
        com_source: kin
            .map(|k| k.com_source.name().to_string())
            .unwrap_or_default(),
        body_weight_fit_n: kin.and_then(|k| k.body_weight_fit_n),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_cover_every_sample_once() {
        let b: Vec<_> = buckets(10, 4).collect();
        assert_eq!(b, vec![0..3, 3..6, 6..9, 9..10]);
        assert_eq!(buckets(0, 4).count(), 0);
    }

    #[test]
    fn a_ballistic_parabola_reads_minus_g() {
        let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.002).collect();
        let z: Vec<f64> = t
            .iter()
            .map(|&t| 1.0 + 0.5 * t - 0.5 * 9.81 * t * t)
            .collect();
        assert!((parabola_acceleration(&t, &z).unwrap() + 9.81).abs() < 1e-9);
        assert!(parabola_acceleration(&t[..4], &z[..4]).is_none());
    }
}
