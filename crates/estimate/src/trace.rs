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
    /// The stance test of the marker CoM (docs/method.md §8): per stance between two flights,
    /// the RMS difference between the marker CoM and the force's double integral with its start height
    /// and velocity fitted, m; median over stances (`None` without kinematics or stances).
    #[serde(default)]
    pub stance_residual_m: Option<f64>,
    /// Number of stances that test used.
    #[serde(default)]
    pub stance_residual_stances: usize,
    /// The first jump after quiet standing, its height from the take-off velocity and from the
    /// flight time (`None` without quiet standing or a flight after it).
    #[serde(default)]
    pub jump: Option<ingest::Jump>,
}

/// The stance test of the CoM: for each stance between two flights, the vertical CoM the force
/// implies — z_F, the double integral of Fz/m − g from touchdown (trapezoid rule) — plus a
/// start height and velocity fitted by least squares to the CoM, and the RMS of the CoM's
/// difference from that, m. A CoM that obeys the force leaves only its noise. Returns the
/// median over stances and their number.
fn stance_residual(
    trial: &Trial,
    com_m: &[Option<ingest::Vec3>],
    flights: &[(f64, f64)],
) -> (Option<f64>, usize) {
    let (rate, m, g) = (trial.rate_hz, trial.body_mass_kg, trial.gravity_m_s2);
    let dt = 1.0 / rate;
    let n = trial.force_n.len().min(com_m.len());
    let rms: Vec<f64> = flights
        .windows(2)
        .filter_map(|w| {
            let (td, to) = (w[0].1, w[1].0);
            let (a, b) = (
                ((td * rate).ceil() as usize),
                ((to * rate).floor() as usize).min(n),
            );
            if b < a + 10 {
                return None;
            }
            // z_F from rest at touchdown; the fitted line absorbs the true start and velocity.
            let (mut v, mut z) = (0.0, 0.0);
            let mut pts = Vec::with_capacity(b - a);
            let acc = |k: usize| trial.force_n[k][2] / m - g;
            for (j, c) in com_m[a..b].iter().enumerate() {
                if j > 0 {
                    let v1 = v + 0.5 * (acc(a + j - 1) + acc(a + j)) * dt;
                    z += 0.5 * (v + v1) * dt;
                    v = v1;
                }
                if let Some(c) = c {
                    pts.push((j as f64 * dt, c[2] - z));
                }
            }
            if pts.len() < 10 {
                return None;
            }
            let k = pts.len() as f64;
            let (mu, my) = (
                pts.iter().map(|p| p.0).sum::<f64>() / k,
                pts.iter().map(|p| p.1).sum::<f64>() / k,
            );
            let (suu, suy) = pts.iter().fold((0.0, 0.0), |(suu, suy), p| {
                (suu + (p.0 - mu) * (p.0 - mu), suy + (p.0 - mu) * (p.1 - my))
            });
            let slope = if suu > 0.0 { suy / suu } else { 0.0 };
            let ss: f64 = pts
                .iter()
                .map(|p| (p.1 - my - slope * (p.0 - mu)).powi(2))
                .sum();
            Some((ss / k).sqrt())
        })
        .collect();
    (ingest::numeric::median(&rms), rms.len())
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
    let (mut stance_residual_m, mut stance_residual_stances) = (None, 0);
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
        // The flight and stance tests examine the marker CoM, also when the trial's CoM is
        // another (`combined`): they are the check of the segment model.
        let tested = k.marker_com_m.as_deref().unwrap_or(&k.com_m);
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
                    .filter_map(|i| Some((i as f64 / rate, tested.get(i).copied().flatten()?[2])))
                    .collect();
                let (t, z): (Vec<f64>, Vec<f64>) = pts.into_iter().unzip();
                parabola_acceleration(&t, &z).map(|acc| -acc / g)
            })
            .collect();
        flight_gravity_flights = fractions.len();
        flight_gravity_fraction = ingest::numeric::median(&fractions);
        (stance_residual_m, stance_residual_stances) = stance_residual(trial, tested, flights);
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
        stance_residual_m,
        stance_residual_stances,
        jump: ingest::first_jump(trial),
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

    /// A trial with only a vertical force, for the tests of the CoM checks.
    fn test_trial(force_n: Vec<ingest::Vec3>, rate_hz: f64, m: f64, g: f64) -> Trial {
        Trial {
            markers_path: None,
            force_path: "t.tsv".into(),
            rate_hz,
            gravity_m_s2: g,
            plates: Vec::new(),
            plates_used: Vec::new(),
            cop_m: vec![None; force_n.len()],
            force_n,
            offset: ingest::trial::PlateOffset {
                residual_n: [0.0; 3],
                flight_samples: 0,
                subtracted: false,
            },
            quiet: None,
            body_weight_n: m * g,
            body_weight_source: ingest::BodyWeightSource::SettingMass,
            body_mass_kg: m,
            events: Vec::new(),
            kinematics: None,
            warnings: Vec::new(),
        }
    }

    #[test]
    fn the_stance_test_is_zero_for_a_com_that_obeys_the_force() {
        // Fz = m g (1 + 0.8 sin(π u/T)) over a 0.3 s stance between two flights (u = t − td).
        let (rate, m, g, tc) = (1000.0, 70.0, 9.81, 0.3);
        let n = 1000;
        let (td, to) = (0.2, 0.2 + tc);
        let f = |t: f64| {
            if t >= td && t <= to {
                m * g * (1.0 + 0.8 * (std::f64::consts::PI * (t - td) / tc).sin())
            } else {
                0.0
            }
        };
        // z'' = 0.8 g sin(π u/T) in stance (u = t − td): z = z0 + v0 u + 0.8 g (T/π)² (π u/T − sin(π u/T)).
        let w = std::f64::consts::PI / tc;
        let z = |t: f64| {
            let u = t - td;
            1.0 - 0.5 * u + 0.8 * g / (w * w) * (w * u - (w * u).sin())
        };
        let force: Vec<ingest::Vec3> = (0..n).map(|i| [0.0, 0.0, f(i as f64 / rate)]).collect();
        let com: Vec<Option<ingest::Vec3>> = (0..n)
            .map(|i| Some([0.0, 0.0, z(i as f64 / rate)]))
            .collect();
        let trial = test_trial(force, rate, m, g);
        let flights = [(0.0, td), (to, 0.9)];
        let (r, k) = stance_residual(&trial, &com, &flights);
        assert_eq!(k, 1);
        assert!(r.unwrap() < 1e-6, "{r:?}");
        // A CoM 2 mm off in a bump at mid-stance leaves about its RMS.
        let bumped: Vec<Option<ingest::Vec3>> = (0..n)
            .map(|i| {
                let t = i as f64 / rate;
                let bump = if t >= td && t <= to {
                    0.002 * (w * (t - td)).sin().powi(4)
                } else {
                    0.0
                };
                Some([0.0, 0.0, z(t) + bump])
            })
            .collect();
        let (r, _) = stance_residual(&trial, &bumped, &flights);
        assert!(r.unwrap() > 3e-4, "{r:?}");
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
