//! Stance segmentation (docs/method.md §5): contacts where the filtered F∥ exceeds a threshold with
//! hysteresis and a minimum duration; touchdown and takeoff refined on the unfiltered force
//! with a noise-aware threshold; rejection rules; time normalisation to 100 samples.

use base::numeric::crossing_fraction;
use serde::{Deserialize, Serialize};

/// Where touchdown and takeoff are placed.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum EdgeDetection {
    /// Threshold crossing of the filtered force (lands 3–5 ms early: the filter smears edges).
    Filtered,
    /// Threshold crossing of the unfiltered force near the filtered edge (default).
    #[default]
    Raw,
}

/// Why a contact is not analysed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Rejection {
    /// The first contact (contains the initial quiet standing).
    FirstContact,
    /// The last contact (contains the final quiet standing).
    LastContact,
    /// Cut by the start or end of the recording.
    TrialEdge,
    /// The CoM is missing (marker gap) during the contact.
    MarkerGap,
    /// Duration far from the trial's median.
    DurationOutlier {
        /// The trial's median contact time, s.
        median_s: f64,
    },
    /// A verdict failed and `estimate.qc.policy = "exclude"` (crate::qc).
    Qc {
        /// The check that failed.
        check: crate::qc::Check,
    },
}

impl Rejection {
    /// Stable lower-case name (for tables).
    pub fn name(&self) -> &'static str {
        match self {
            Rejection::FirstContact => "first_contact",
            Rejection::LastContact => "last_contact",
            Rejection::TrialEdge => "trial_edge",
            Rejection::MarkerGap => "marker_gap",
            Rejection::DurationOutlier { .. } => "duration_outlier",
            Rejection::Qc { check } => check.rejection(),
        }
    }
}

/// A detected contact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Contact {
    /// First sample at or above the threshold (filtered detection).
    pub start: usize,
    /// Last sample at or above the threshold.
    pub end: usize,
    /// Touchdown time, s (sub-sample, interpolated).
    pub touchdown_s: f64,
    /// Takeoff time, s.
    pub takeoff_s: f64,
}

impl Contact {
    /// The samples between touchdown and takeoff, first and last (inclusive; within a
    /// recording of `n` samples at `rate_hz`).
    pub fn samples_between(&self, rate_hz: f64, n: usize) -> (usize, usize) {
        let a = ((self.touchdown_s * rate_hz).ceil() as usize).min(n - 1);
        let b = ((self.takeoff_s * rate_hz).floor() as usize).clamp(a, n - 1);
        (a, b)
    }
}

/// The last contact with samples before and after it in a recording of `n` samples (a stretch
/// that ends in the flight after it), with its place among `contacts`.
pub fn last_whole(contacts: &[Contact], n: usize) -> Option<(usize, &Contact)> {
    contacts
        .iter()
        .enumerate()
        .rev()
        .find(|(_, c)| c.start > 0 && c.end + 1 < n)
}

/// Finds contacts on the filtered force: enter at `on_n`, leave below `off_n`, keep those
/// lasting at least `min_samples`.
pub fn detect(
    filtered: &[f64],
    on_n: f64,
    off_n: f64,
    min_samples: usize,
    rate_hz: f64,
) -> Vec<Contact> {
    let mut out = Vec::new();
    let mut i = 0;
    let n = filtered.len();
    while i < n {
        if filtered[i] >= on_n {
            // Walk back to where the force passed off_n (hysteresis start).
            let mut s = i;
            while s > 0 && filtered[s - 1] >= off_n {
                s -= 1;
            }
            let mut e = i;
            while e + 1 < n && filtered[e + 1] >= off_n {
                e += 1;
            }
            if e + 1 - s >= min_samples {
                let thr = 0.5 * (on_n + off_n);
                let td = crossing(filtered, s, thr, true).unwrap_or(s as f64);
                let to = crossing(filtered, e, thr, false).unwrap_or(e as f64);
                out.push(Contact {
                    start: s,
                    end: e,
                    touchdown_s: td / rate_hz,
                    takeoff_s: to / rate_hz,
                });
            }
            i = e + 1;
        } else {
            i += 1;
        }
    }
    out
}

/// Sub-sample time (in samples) where `x` crosses `thr` next to index `i`: rising between
/// i−1 and its first sample ≥ thr, or falling after i.
fn crossing(x: &[f64], i: usize, thr: f64, rising: bool) -> Option<f64> {
    if rising {
        let j = (i..x.len()).find(|&j| x[j] >= thr)?;
        if j == 0 {
            return Some(0.0);
        }
        Some(j as f64 - 1.0 + crossing_fraction(x[j - 1], x[j], thr))
    } else {
        let j = (0..=i).rev().find(|&j| x[j] >= thr)?;
        if j + 1 >= x.len() {
            return Some(j as f64);
        }
        Some(j as f64 + crossing_fraction(x[j], x[j + 1], thr))
    }
}

/// Refines a contact's edges on the unfiltered force: the first run of `run` samples at or
/// above `thr_n` within `window` samples of the filtered touchdown, and the last such run near
/// the filtered takeoff; times are interpolated at the threshold.
pub fn refine(
    raw: &[f64],
    c: &Contact,
    thr_n: f64,
    window: usize,
    run: usize,
    rate_hz: f64,
) -> Contact {
    let n = raw.len();
    let td_f = (c.touchdown_s * rate_hz) as usize;
    let to_f = (c.takeoff_s * rate_hz).ceil() as usize;
    let lo = td_f.saturating_sub(window);
    let hi = (td_f + window).min(n.saturating_sub(run));
    let td = (lo.max(1)..hi)
        .find(|&j| raw[j..j + run].iter().all(|&v| v >= thr_n) && raw[j - 1] < thr_n);
    let lo2 = to_f.saturating_sub(window).max(run);
    let hi2 = (to_f + window).min(n - 1);
    let to = (lo2..hi2)
        .rev()
        .find(|&j| raw[j + 1 - run..=j].iter().all(|&v| v >= thr_n) && raw[j + 1] < thr_n);
    let mut out = *c;
    if let Some(j) = td {
        out.touchdown_s = (j as f64 - 1.0 + crossing_fraction(raw[j - 1], raw[j], thr_n)) / rate_hz;
    }
    if let Some(j) = to {
        out.takeoff_s = (j as f64 + crossing_fraction(raw[j], raw[j + 1], thr_n)) / rate_hz;
    }
    if out.takeoff_s <= out.touchdown_s {
        return *c;
    }
    out
}

/// The 100 normalised times from touchdown (0 %) to takeoff (100 %) inclusive.
pub fn normalised_times(touchdown_s: f64, takeoff_s: f64) -> [f64; 100] {
    std::array::from_fn(|j| touchdown_s + (takeoff_s - touchdown_s) * j as f64 / 99.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detects_half_sine_contacts_and_ignores_short_blips() {
        let rate = 1000.0;
        let mut x = vec![0.0; 3000];
        for (i, v) in x.iter_mut().enumerate() {
            let t = i as f64 / rate;
            if (0.5..0.8).contains(&t) || (1.5..1.8).contains(&t) {
                let ph = if t < 1.0 { t - 0.5 } else { t - 1.5 };
                *v = 1500.0 * (std::f64::consts::PI * ph / 0.3).sin();
            }
        }
        x[2500] = 50.0; // a 1-sample blip
        let c = detect(&x, 10.0, 5.0, 30, rate);
        assert_eq!(c.len(), 2);
        // Crossing 7.5 N of 1500 sin(πt/0.3): t = 0.3/π·asin(0.005) ≈ 0.477 ms after 0.5 s.
        let expect = 0.5 + 0.3 / std::f64::consts::PI * (7.5f64 / 1500.0).asin();
        assert!(
            (c[0].touchdown_s - expect).abs() < 2e-5,
            "{}",
            c[0].touchdown_s
        );
        assert!(
            (c[1].takeoff_s - (1.8 - (expect - 0.5))).abs() < 2e-5,
            "{}",
            c[1].takeoff_s
        );
        let r = refine(&x, &c[0], 7.5, 20, 3, rate);
        assert!((r.touchdown_s - expect).abs() < 2e-5);
    }

    #[test]
    fn normalised_times_are_inclusive() {
        let t = normalised_times(1.0, 1.99);
        assert_eq!(t[0], 1.0);
        assert!((t[99] - 1.99).abs() < 1e-15);
        assert!((t[1] - 1.01).abs() < 1e-12);
    }
}
