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
    /// Where the body weight came from.
    pub body_weight_source: ingest::BodyWeightSource,
    /// Where l_init came from (`None` without kinematics).
    pub l_init_source: Option<ingest::LInitSource>,
    /// The vertical plate reading seen in flight before zeroing, N.
    pub plate_offset_flight_n: f64,
    /// Flight samples it was seen over.
    pub flight_samples: usize,
    /// Whether it was subtracted.
    pub offset_subtracted: bool,
    /// How fast the vertical reading in flight drifts, N/s (`PlateOffset::drift_n_per_s`).
    #[serde(default)]
    pub drift_n_per_s: f64,
    /// Whether the zero followed that drift (`PlateOffset::followed_drift`).
    #[serde(default)]
    pub zero_followed_drift: bool,
    /// The force the drift leaves at the recording's ends where the zero did not follow it, N
    /// (`PlateOffset::left_at_ends_n`).
    #[serde(default)]
    pub zero_left_n: f64,
    /// The CoP check: of the samples with a CoP, the fraction more than [`COP_MARGIN_M`]
    /// outside every used plate (its corners' extent in the lab), and the farthest, m (`None`
    /// without a CoP).
    #[serde(default)]
    pub cop_outside: Option<(f64, f64)>,
    /// Marker gaps, filled and masked.
    pub gaps: Vec<GapSpan>,
    /// The marker CoM's vertical acceleration in flight, as a fraction of −g (1 = ballistic):
    /// one curvature fitted to the central 80 % of every flight; `None` without markers or
    /// flights.
    pub flight_test_g: Option<f64>,
    /// Number of flights that test used.
    pub flight_test_flights: usize,
    /// The standard error of `flight_test_g` (jackknife over flights), fraction of g;
    /// `None` below two flights.
    #[serde(default)]
    pub flight_test_se_g: Option<f64>,
    /// Where the CoM came from (`None` without kinematics).
    pub com_source: Option<ingest::ComSource>,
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

/// The checks of a trial's CoM and calibration that a reader can verify on real data
/// (docs/method.md §8): the same values in the stances table, run.json and `inspect`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Diagnostics {
    /// Where the CoM came from (`None` without kinematics).
    pub com_source: Option<ingest::ComSource>,
    /// Body weight of the calibration (quiet standing unless `body_weight_source` says), N.
    pub body_weight_n: f64,
    /// Where it came from.
    pub body_weight_source: ingest::BodyWeightSource,
    /// Body weight fitted with the force-integrated CoM, N.
    pub body_weight_fit_n: Option<f64>,
    /// The vertical plate reading seen in flight before zeroing, N.
    pub plate_offset_flight_n: f64,
    /// The marker CoM's acceleration in flight, fraction of −g ([`TrialTrace::flight_test_g`]).
    pub flight_test_g: Option<f64>,
    /// Its standard error, fraction of g.
    pub flight_test_se_g: Option<f64>,
    /// Flights it used.
    pub flight_test_flights: usize,
    /// The stance test of the marker CoM, m ([`TrialTrace::stance_residual_m`]).
    pub stance_residual_m: Option<f64>,
    /// Stances it used.
    pub stance_residual_stances: usize,
}

impl Diagnostics {
    /// A trial's diagnostics from its trace and calibrated body weight.
    pub fn of(trace: &TrialTrace, body_weight_n: f64) -> Self {
        Diagnostics {
            com_source: trace.com_source,
            body_weight_n,
            body_weight_source: trace.body_weight_source,
            body_weight_fit_n: trace.body_weight_fit_n,
            plate_offset_flight_n: trace.plate_offset_flight_n,
            flight_test_g: trace.flight_test_g,
            flight_test_se_g: trace.flight_test_se_g,
            flight_test_flights: trace.flight_test_flights,
            stance_residual_m: trace.stance_residual_m,
            stance_residual_stances: trace.stance_residual_stances,
        }
    }
}

/// How far a CoP may lie outside a plate's outline before it counts as off the plate, m: the
/// outline is the corners' extent, and a CoP near an edge has millimetres of noise.
pub const COP_MARGIN_M: f64 = 0.01;

/// How far `p` lies outside the extent of `corners` in the lab's x and y, m (0 inside).
pub fn outside_by(p: ingest::Vec3, corners: &[ingest::Vec3; 4]) -> f64 {
    let gap = |k: usize| {
        let lo = corners.iter().map(|c| c[k]).fold(f64::INFINITY, f64::min);
        let hi = corners
            .iter()
            .map(|c| c[k])
            .fold(f64::NEG_INFINITY, f64::max);
        (lo - p[k]).max(p[k] - hi).max(0.0)
    };
    gap(0).hypot(gap(1))
}

/// The CoP check of a trial ([`TrialTrace::cop_outside`]).
fn cop_outside(trial: &Trial) -> Option<(f64, f64)> {
    let plates: Vec<&[ingest::Vec3; 4]> = trial
        .plates_used
        .iter()
        .filter_map(|&i| trial.plates.get(i))
        .map(|p| &p.corners_m)
        .collect();
    let distances: Vec<f64> = trial
        .cop_m
        .iter()
        .flatten()
        .map(|&c| {
            plates
                .iter()
                .map(|corners| outside_by(c, corners))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    if distances.is_empty() || plates.is_empty() {
        return None;
    }
    let off = distances.iter().filter(|&&d| d > COP_MARGIN_M).count();
    let farthest = distances.iter().cloned().fold(0.0, f64::max);
    Some((off as f64 / distances.len() as f64, farthest))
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
            let acc: Vec<f64> = trial.force_n[a..b].iter().map(|f| f[2] / m - g).collect();
            let (_, z_f) = base::numeric::integrate_twice(&acc, dt);
            let pts: Vec<(f64, f64)> = com_m[a..b]
                .iter()
                .zip(&z_f)
                .enumerate()
                .filter_map(|(j, (c, z))| c.map(|c| (j as f64 * dt, c[2] - z)))
                .collect();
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
    (base::numeric::median(&rms), rms.len())
}

/// Thins `n` samples into buckets of `k`, returning each bucket's index range.
fn buckets(n: usize, max_points: usize) -> impl Iterator<Item = std::ops::Range<usize>> {
    let k = n.div_ceil(max_points.max(1)).max(1);
    (0..n.div_ceil(k)).map(move |b| b * k..((b + 1) * k).min(n))
}

/// The part of each flight left out at either end by the flight test (the segment model's CoM
/// is least ballistic right after takeoff and before touchdown).
const FLIGHT_EDGE: f64 = 0.1;

/// One vertical acceleration fitted to several flights at once, m/s², and its standard error:
/// each flight's heights z(t) are a parabola with its own start height and velocity and the
/// common curvature ½·a (least squares, so each flight counts by how much it tells about the
/// curvature: long flights more). The standard error is the jackknife's over flights, which
/// holds however the samples within a flight are correlated (markers interpolated to the force
/// rate); `None` below two flights. Flights below 5 samples are left out; returned with the
/// number of flights used (the fit `None` when none is left).
fn flight_acceleration(flights: &[(Vec<f64>, Vec<f64>)]) -> (usize, Option<(f64, Option<f64>)>) {
    // Per flight: Σ r·z and Σ r², r = u² with the flight's own constant and slope projected out.
    let sums: Vec<(f64, f64)> = flights
        .iter()
        .filter(|(t, _)| t.len() >= 5)
        .map(|(t, z)| {
            let n = t.len() as f64;
            let t0 = t.iter().sum::<f64>() / n;
            let u: Vec<f64> = t.iter().map(|&ti| ti - t0).collect();
            let suu: f64 = u.iter().map(|u| u * u).sum();
            let squ: f64 = u.iter().map(|u| u * u * u).sum();
            u.iter().zip(z).fold((0.0, 0.0), |(num, den), (&ui, &zi)| {
                let r = ui * ui - suu / n - squ / suu * ui;
                (num + r * zi, den + r * r)
            })
        })
        .collect();
    let (num, den) = sums
        .iter()
        .fold((0.0, 0.0), |(a, b), (n, d)| (a + n, b + d));
    if den <= 0.0 {
        return (sums.len(), None);
    }
    let a = 2.0 * num / den;
    let k = sums.len() as f64;
    let se = (sums.len() >= 2).then(|| {
        let loo: Vec<f64> = sums
            .iter()
            .map(|(n, d)| 2.0 * (num - n) / (den - d))
            .collect();
        let mean = loo.iter().sum::<f64>() / k;
        ((k - 1.0) / k * loo.iter().map(|x| (x - mean).powi(2)).sum::<f64>()).sqrt()
    });
    (sums.len(), Some((a, se)))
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
    let mut flight_test_g = None;
    let mut flight_test_flights = 0;
    let mut flight_test_se_g = None;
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
    }
    // The flight and stance tests examine the marker CoM, also when the trial's CoM is another
    // (`combined`): they are the check of the segment model. A force-only trial has none (its
    // force-integrated CoM passes both by construction).
    let marker_com = kin.and_then(|k| match (&k.marker_com_m, k.com_source) {
        (Some(m), _) => Some(m.as_slice()),
        (None, ingest::ComSource::Markers) => Some(k.com_m.as_slice()),
        (None, _) => None,
    });
    if let Some(tested) = marker_com {
        // The flight test: parabolas through the central 80 % of every flight, with one
        // common curvature.
        let g = trial.gravity_m_s2;
        let central: Vec<(Vec<f64>, Vec<f64>)> = flights
            .iter()
            .map(|&(to, td)| {
                let edge = (td - to) * FLIGHT_EDGE;
                let (a, b) = (
                    ((to + edge) * rate).ceil() as usize,
                    ((td - edge) * rate).floor() as usize,
                );
                (a..=b.min(n.saturating_sub(1)))
                    .filter_map(|i| Some((i as f64 / rate, tested.get(i).copied().flatten()?[2])))
                    .unzip()
            })
            .collect();
        let (used, fit) = flight_acceleration(&central);
        flight_test_flights = used;
        if let Some((acc, se)) = fit {
            flight_test_g = Some(-acc / g);
            flight_test_se_g = se.map(|se| se / g);
        }
        (stance_residual_m, stance_residual_stances) = stance_residual(trial, tested, flights);
    }
    TrialTrace {
        force_time_s,
        force_n,
        leg_time_s,
        leg_length_m,
        quiet_s: trial.quiet.map(|q| [q.start_s, q.end_s]),
        body_weight_source: trial.body_weight_source,
        l_init_source: kin.map(|k| k.l_init_source),
        plate_offset_flight_n: trial.offset.residual_n[2],
        flight_samples: trial.offset.flight_samples,
        offset_subtracted: trial.offset.subtracted,
        drift_n_per_s: trial.offset.drift_n_per_s,
        zero_followed_drift: trial.offset.followed_drift,
        zero_left_n: trial.offset.left_at_ends_n(n as f64 / rate),
        cop_outside: cop_outside(trial),
        gaps,
        flight_test_g,
        flight_test_flights,
        flight_test_se_g,
        com_source: kin.map(|k| k.com_source),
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
    fn outside_by_measures_the_gap_to_the_outline() {
        let c = [
            [0.6, 0.4, 0.0],
            [0.0, 0.4, 0.0],
            [0.0, 0.0, 0.0],
            [0.6, 0.0, 0.0],
        ];
        assert_eq!(outside_by([0.3, 0.2, 0.0], &c), 0.0);
        assert!((outside_by([0.9, 0.2, 0.0], &c) - 0.3).abs() < 1e-12);
        // 0.3 past x and 0.4 past y: the 3-4-5 triangle.
        assert!((outside_by([0.9, 0.8, 0.0], &c) - 0.5).abs() < 1e-12);
    }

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
                drift_n_per_s: 0.0,
                followed_drift: false,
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
    fn ballistic_flights_read_minus_g_whatever_their_start() {
        // Two flights of different lengths, heights and take-off velocities, one common −g.
        let flight = |t0: f64, k: usize, z0: f64, v0: f64| -> (Vec<f64>, Vec<f64>) {
            let t: Vec<f64> = (0..k).map(|i| t0 + i as f64 * 0.002).collect();
            let z = t
                .iter()
                .map(|&t| z0 + v0 * (t - t0) - 0.5 * 9.81 * (t - t0).powi(2))
                .collect();
            (t, z)
        };
        let flights = vec![flight(1.0, 50, 1.0, 0.5), flight(3.0, 31, 1.1, 0.9)];
        let (used, fit) = flight_acceleration(&flights);
        let (a, se) = fit.unwrap();
        assert_eq!(used, 2);
        assert!((a + 9.81).abs() < 1e-9 && se.unwrap() < 1e-9, "{a} {se:?}");
        // A flight of 4 samples tells nothing; alone it leaves no answer.
        let short = vec![flight(1.0, 4, 1.0, 0.5)];
        assert_eq!(flight_acceleration(&short), (0, None));
        // The long flight weighs more: −g on one, −0.9 g on the other, in between and nearer
        // the long one's.
        let mut mixed = flights.clone();
        let (t, z) = &mut mixed[1];
        for (ti, zi) in t.iter().zip(z.iter_mut()) {
            *zi += 0.5 * 0.981 * (ti - 3.0).powi(2);
        }
        let (a, se) = flight_acceleration(&mixed).1.unwrap();
        // Two flights 0.1 g apart: the jackknife's error is of that order.
        assert!(
            se.unwrap() > 0.02 * 9.81 && se.unwrap() < 0.2 * 9.81,
            "{se:?}"
        );
        assert!(a < -0.9 * 9.81 && a > -9.81 && a < -0.95 * 9.81, "{a}");
    }
}
