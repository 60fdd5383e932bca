//! Verdicts of the checks (docs/method.md §8): every check legspring computes on a trial or a
//! stance is compared with a documented threshold (`estimate.qc.*`) and gets an [`Outcome`].
//! A check fails only where the analysis depends on what it tests (the marker CoM's flight
//! test fails a trial whose CoM is the markers'; under `combined` or `force` it is a note).
//! `estimate.qc.policy = "exclude"` rejects the stances a failing verdict covers, naming it.

use crate::analysis::StanceAnalysis;
use crate::trace::TrialTrace;
use serde::{Deserialize, Serialize};

/// The checks that get a verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Check {
    /// The marker CoM falls at g in flight.
    FlightGravity,
    /// The quiet-standing body weight agrees with the force-integrated CoM's fit.
    BodyWeight,
    /// The plate zero left no drift at the recording's ends.
    PlateZero,
    /// The marker CoM follows the force's double integral over stance.
    StanceResidual,
    /// The first jump's height agrees from its take-off velocity and its flight time.
    JumpHeight,
    /// The CoP lies on the plates.
    CopOnPlate,
    /// The trial has enough hops to be hopping (not a countermovement or drop jump).
    Hopping,
    /// A stance is like its trial's others: the flight before it and its peak force.
    HopLike,
}

/// Every check, in the order tables and pages list them.
pub const CHECKS: [Check; 8] = [
    Check::FlightGravity,
    Check::BodyWeight,
    Check::PlateZero,
    Check::StanceResidual,
    Check::JumpHeight,
    Check::CopOnPlate,
    Check::Hopping,
    Check::HopLike,
];

impl Check {
    /// Stable lower-case name (`qc_<name>` is its stances-table column).
    pub fn name(self) -> &'static str {
        match self {
            Check::FlightGravity => "flight_gravity",
            Check::BodyWeight => "body_weight",
            Check::PlateZero => "plate_zero",
            Check::StanceResidual => "stance_residual",
            Check::JumpHeight => "jump_height",
            Check::CopOnPlate => "cop_on_plate",
            Check::Hopping => "hopping",
            Check::HopLike => "hop_like",
        }
    }

    /// The rejection reason of its stances under `estimate.qc.policy = "exclude"`.
    pub fn rejection(self) -> &'static str {
        match self {
            Check::FlightGravity => "qc_flight_gravity",
            Check::BodyWeight => "qc_body_weight",
            Check::PlateZero => "qc_plate_zero",
            Check::StanceResidual => "qc_stance_residual",
            Check::JumpHeight => "qc_jump_height",
            Check::CopOnPlate => "qc_cop_on_plate",
            Check::Hopping => "qc_hopping",
            Check::HopLike => "qc_hop_like",
        }
    }

    /// What it tests, in a phrase for pages.
    pub fn tests(self) -> &'static str {
        match self {
            Check::FlightGravity => "the marker CoM falls at g in flight",
            Check::BodyWeight => {
                "body weight: quiet standing against the force-integrated CoM's fit"
            }
            Check::PlateZero => "the plate zero leaves no drift at the recording's ends",
            Check::StanceResidual => "the marker CoM follows the force over stance",
            Check::JumpHeight => "the first jump's height from take-off velocity and flight time",
            Check::CopOnPlate => "the CoP lies on the plates (within 10 mm of their outlines)",
            Check::Hopping => "enough hops for a hopping trial",
            Check::HopLike => "each stance like the trial's others (flight before it, peak force)",
        }
    }
}

/// A verdict's outcome.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Within the threshold.
    Pass,
    /// Beyond it, and the analysis depends on what it tests.
    Fail,
    /// Beyond it, but the analysis does not depend on what it tests (shown, never excluded).
    Note,
    /// Not computed for this trial (no markers, no flights, no jump).
    Untested,
}

impl Outcome {
    /// Stable lower-case name (the `qc_*` cells; empty for untested).
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Pass => "pass",
            Outcome::Fail => "fail",
            Outcome::Note => "note",
            Outcome::Untested => "",
        }
    }
}

/// One check's verdict on a trial (or a stance).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// The check.
    pub check: Check,
    /// Its outcome.
    pub outcome: Outcome,
    /// What was found and against what, in a sentence (empty when untested).
    pub says: String,
}

/// What a failing verdict does.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum QcPolicy {
    /// Flag it (tables, pages, the run log); keep the stances (default).
    #[default]
    Warn,
    /// Reject the stances it covers, as `qc_<check>`.
    Exclude,
}

/// Thresholds of the verdicts, each chosen on the lab-like cohort and the committed sample
/// (BENCHMARKS.md) far outside what correct trials give.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct QcSettings {
    /// What a failing verdict does (default `warn`).
    pub policy: QcPolicy,
    /// The flight test fails beyond this many standard errors … (default 3).
    pub flight_gravity_se: f64,
    /// … and this far from 1 g, fraction of g (default 0.01).
    pub flight_gravity_g: f64,
    /// Body weight two ways: largest disagreement, fraction (default 0.005; correct trials
    /// agree within 0.03 %).
    pub body_weight_fraction: f64,
    /// Plate zero: most force a drift the zero did not follow may leave at the recording's
    /// ends, N (default 2).
    pub plate_drift_n: f64,
    /// Stance residual: largest median RMS distance of the marker CoM from the force's
    /// double integral, m (default 0.01; correct lab-like trials 0.6–8 mm).
    pub stance_residual_m: f64,
    /// Jump height two ways: largest disagreement, fraction … (default 0.05) …
    pub jump_height_fraction: f64,
    /// … and m (default 0.005).
    pub jump_height_m: f64,
    /// CoP on the plates: largest fraction of the samples with a CoP that lie more than 10 mm
    /// outside every used plate (default 0.01).
    pub cop_outside_fraction: f64,
    /// Hopping: fewest accepted stances (default 5).
    pub min_hops: usize,
    /// Hop-like: the flight before a stance at most this many times the trial's median
    /// flight, and its peak force at most this many times the median peak (default 2).
    pub hop_factor: f64,
}

impl Default for QcSettings {
    fn default() -> Self {
        QcSettings {
            policy: QcPolicy::Warn,
            flight_gravity_se: 3.0,
            flight_gravity_g: 0.01,
            body_weight_fraction: 0.005,
            plate_drift_n: 2.0,
            stance_residual_m: 0.01,
            jump_height_fraction: 0.05,
            jump_height_m: 0.005,
            cop_outside_fraction: 0.01,
            min_hops: 5,
            hop_factor: 2.0,
        }
    }
}

impl QcSettings {
    /// Checks every threshold; the error names `estimate.qc.key`.
    pub fn validate(&self) -> Result<(), base::InvalidSetting> {
        use base::check::{count, setting, Source};
        setting(
            "estimate.qc.flight_gravity_se",
            self.flight_gravity_se,
            0.0,
            100.0,
            "SE",
        )?;
        setting(
            "estimate.qc.flight_gravity_g",
            self.flight_gravity_g,
            0.0,
            1.0,
            "g",
        )?;
        setting(
            "estimate.qc.body_weight_fraction",
            self.body_weight_fraction,
            0.0,
            1.0,
            "(fraction)",
        )?;
        setting(
            "estimate.qc.plate_drift_n",
            self.plate_drift_n,
            0.0,
            1e4,
            "N",
        )?;
        setting(
            "estimate.qc.stance_residual_m",
            self.stance_residual_m,
            0.0,
            1.0,
            "m",
        )?;
        setting(
            "estimate.qc.jump_height_fraction",
            self.jump_height_fraction,
            0.0,
            10.0,
            "(fraction)",
        )?;
        setting(
            "estimate.qc.jump_height_m",
            self.jump_height_m,
            0.0,
            1.0,
            "m",
        )?;
        setting(
            "estimate.qc.cop_outside_fraction",
            self.cop_outside_fraction,
            0.0,
            1.0,
            "(fraction)",
        )?;
        count(
            Source::Setting,
            "estimate.qc.min_hops",
            self.min_hops as u64,
            0,
            1000,
        )?;
        setting(
            "estimate.qc.hop_factor",
            self.hop_factor,
            1.0,
            100.0,
            "(ratio)",
        )?;
        Ok(())
    }
}

/// The verdict of a check that was not computed.
fn untested(check: Check) -> Verdict {
    Verdict {
        check,
        outcome: Outcome::Untested,
        says: String::new(),
    }
}

/// A computed verdict: `beyond` the threshold fails (a note where `depends` is false).
fn judged(check: Check, beyond: bool, depends: bool, says: String) -> Verdict {
    let outcome = match (beyond, depends) {
        (false, _) => Outcome::Pass,
        (true, true) => Outcome::Fail,
        (true, false) => Outcome::Note,
    };
    Verdict {
        check,
        outcome,
        says,
    }
}

/// The trial-level verdicts (every check but [`Check::HopLike`]) of a trial's trace, its
/// calibrated body weight and its accepted stances.
pub fn trial_verdicts(
    trace: &TrialTrace,
    body_weight_n: f64,
    accepted: usize,
    q: &QcSettings,
) -> Vec<Verdict> {
    let markers_in_flight = trace.com_source == Some(ingest::ComSource::Markers);
    let flight = match (trace.flight_test_g, trace.flight_test_se_g) {
        (Some(g), Some(se)) => {
            let off = (g - 1.0).abs();
            judged(
                Check::FlightGravity,
                off > q.flight_gravity_se * se && off > q.flight_gravity_g,
                markers_in_flight,
                format!(
                    "{g:.4} ± {se:.4} g over {} flights; limit: more than {} SE and {} g from 1 g{}",
                    trace.flight_test_flights,
                    q.flight_gravity_se,
                    q.flight_gravity_g,
                    if markers_in_flight {
                        ""
                    } else {
                        " (the CoM in use does not follow the markers in flight: a note)"
                    }
                ),
            )
        }
        _ => untested(Check::FlightGravity),
    };
    let body_weight = match trace.body_weight_fit_n {
        Some(fit) => {
            let off = (fit - body_weight_n) / body_weight_n;
            judged(
                Check::BodyWeight,
                off.abs() > q.body_weight_fraction,
                true,
                format!(
                    "quiet standing {body_weight_n:.1} N, force-integrated CoM fit {fit:.1} N ({:+.2} %); limit {:.1} %",
                    100.0 * off,
                    100.0 * q.body_weight_fraction
                ),
            )
        }
        None => untested(Check::BodyWeight),
    };
    let plate = if trace.flight_samples > 0 {
        let left_n = trace.zero_left_n;
        judged(
            Check::PlateZero,
            left_n > q.plate_drift_n,
            true,
            format!(
                "flight drift {:+.2} N/s, {}; {left_n:.1} N left at the ends; limit {} N",
                trace.drift_n_per_s,
                if trace.zero_followed_drift {
                    "followed by the zero"
                } else {
                    "constant zero"
                },
                q.plate_drift_n
            ),
        )
    } else {
        untested(Check::PlateZero)
    };
    let residual = match trace.stance_residual_m {
        Some(r) => judged(
            Check::StanceResidual,
            r > q.stance_residual_m,
            markers_in_flight,
            format!(
                "{:.1} mm over {} stances; limit {:.1} mm",
                1e3 * r,
                trace.stance_residual_stances,
                1e3 * q.stance_residual_m
            ),
        ),
        None => untested(Check::StanceResidual),
    };
    let jump = match &trace.jump {
        Some(j) => {
            let (v, t) = (j.height_from_velocity_m, j.height_from_flight_time_m);
            let off = (v - t).abs();
            judged(
                Check::JumpHeight,
                off > q.jump_height_m && off > q.jump_height_fraction * t.abs().max(v.abs()),
                true,
                format!(
                    "{:.1} mm from the take-off velocity, {:.1} mm from the flight time; limit {:.0} % and {:.0} mm",
                    1e3 * v,
                    1e3 * t,
                    100.0 * q.jump_height_fraction,
                    1e3 * q.jump_height_m
                ),
            )
        }
        None => untested(Check::JumpHeight),
    };
    let cop = match trace.cop_outside {
        Some((fraction, farthest)) => judged(
            Check::CopOnPlate,
            fraction > q.cop_outside_fraction,
            true,
            format!(
                "{:.2} % of the samples with a CoP lie more than 10 mm off every used plate (farthest {:.0} mm); limit {:.1} %",
                100.0 * fraction,
                1e3 * farthest,
                100.0 * q.cop_outside_fraction
            ),
        ),
        None => untested(Check::CopOnPlate),
    };
    let hopping = judged(
        Check::Hopping,
        accepted < q.min_hops,
        true,
        format!(
            "{accepted} accepted stances; at least {} make a hopping trial (fewer: a jump, or hops lost to rejections)",
            q.min_hops
        ),
    );
    vec![flight, body_weight, plate, residual, jump, cop, hopping]
}

/// The hop-like verdict of each stance (`None` for rejected stances): the flight before it at
/// most `hop_factor` times the median flight before the accepted stances, and its peak force
/// at most `hop_factor` times their median peak.
pub fn hop_like(stances: &[StanceAnalysis], q: &QcSettings) -> Vec<Option<Verdict>> {
    let before = |i: usize| {
        i.checked_sub(1)
            .and_then(|k| stances.get(k))
            .and_then(|s| s.flight_time_s)
    };
    let peak = |s: &StanceAnalysis| s.metrics.as_ref().map(|m| m.peak_force_bw);
    let accepted: Vec<usize> = (0..stances.len())
        .filter(|&i| stances[i].rejected.is_none())
        .collect();
    let median_of = |v: Vec<f64>| base::numeric::median(&v);
    let flight_med = median_of(accepted.iter().filter_map(|&i| before(i)).collect());
    let peak_med = median_of(accepted.iter().filter_map(|&i| peak(&stances[i])).collect());
    (0..stances.len())
        .map(|i| {
            let s = &stances[i];
            if s.rejected.is_some() {
                return None;
            }
            let (Some(f), Some(fm), Some(p), Some(pm)) = (before(i), flight_med, peak(s), peak_med)
            else {
                return Some(untested(Check::HopLike));
            };
            Some(judged(
                Check::HopLike,
                f > q.hop_factor * fm || p > q.hop_factor * pm,
                true,
                format!(
                    "flight before {f:.3} s (median {fm:.3} s), peak force {p:.2} BW (median {pm:.2} BW); limit {}×",
                    q.hop_factor
                ),
            ))
        })
        .collect()
}

/// A trial's hop-like verdicts taken together: how many stances were judged and which failed
/// (the trial's outcome for the check, as the run log, the index and the trial page give it).
#[derive(Debug, Clone, PartialEq)]
pub struct HopLikeTally {
    /// Stances with a computed verdict.
    pub judged: usize,
    /// Contact numbers of those that failed.
    pub unlike: Vec<usize>,
}

impl HopLikeTally {
    /// The tally of a trial's stances.
    pub fn of(stances: &[StanceAnalysis]) -> Self {
        let judged: Vec<(usize, &Verdict)> = stances
            .iter()
            .filter_map(|s| s.hop_like.as_ref().map(|v| (s.index, v)))
            .filter(|(_, v)| v.outcome != Outcome::Untested)
            .collect();
        HopLikeTally {
            judged: judged.len(),
            unlike: judged
                .iter()
                .filter(|(_, v)| v.outcome == Outcome::Fail)
                .map(|(i, _)| *i)
                .collect(),
        }
    }

    /// Untested without a judged stance, else a failure when one is unlike the others.
    pub fn outcome(&self) -> Outcome {
        match (self.judged, self.unlike.is_empty()) {
            (0, _) => Outcome::Untested,
            (_, true) => Outcome::Pass,
            _ => Outcome::Fail,
        }
    }

    /// `k of n stances unlike the others`.
    pub fn says(&self) -> String {
        format!(
            "{} of {} stances unlike the others",
            self.unlike.len(),
            self.judged
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trace() -> TrialTrace {
        TrialTrace {
            com_source: Some(ingest::ComSource::Markers),
            flight_test_g: Some(0.68),
            flight_test_se_g: Some(0.006),
            flight_test_flights: 20,
            body_weight_fit_n: Some(707.0),
            flight_samples: 1000,
            drift_n_per_s: 0.5,
            // 0.5 N/s over 30 s.
            zero_left_n: 7.5,
            ..TrialTrace::default()
        }
    }

    #[test]
    fn a_biased_marker_com_fails_where_the_analysis_uses_it() {
        let q = QcSettings::default();
        let v = trial_verdicts(&trace(), 700.0, 20, &q);
        let of = |c: Check| v.iter().find(|x| x.check == c).unwrap().outcome;
        assert_eq!(of(Check::FlightGravity), Outcome::Fail);
        // 707 against 700 N is 1 %: beyond 0.5 %.
        assert_eq!(of(Check::BodyWeight), Outcome::Fail);
        // 0.5 N/s over 30 s under a constant zero leaves 7.5 N at the ends.
        assert_eq!(of(Check::PlateZero), Outcome::Fail);
        assert_eq!(of(Check::Hopping), Outcome::Pass);
        assert_eq!(of(Check::JumpHeight), Outcome::Untested);
        let combined = TrialTrace {
            com_source: Some(ingest::ComSource::Combined),
            zero_followed_drift: true,
            zero_left_n: 0.0,
            body_weight_fit_n: Some(700.5),
            ..trace()
        };
        let v = trial_verdicts(&combined, 700.0, 3, &q);
        let of = |c: Check| v.iter().find(|x| x.check == c).unwrap().outcome;
        assert_eq!(of(Check::FlightGravity), Outcome::Note);
        assert_eq!(of(Check::BodyWeight), Outcome::Pass);
        assert_eq!(of(Check::PlateZero), Outcome::Pass);
        assert_eq!(of(Check::Hopping), Outcome::Fail);
    }

    #[test]
    fn within_three_standard_errors_or_one_percent_passes() {
        let q = QcSettings::default();
        for (g, se) in [(0.9913, 0.0028), (1.02, 0.008)] {
            let t = TrialTrace {
                flight_test_g: Some(g),
                flight_test_se_g: Some(se),
                ..trace()
            };
            assert_eq!(
                trial_verdicts(&t, 707.0, 20, &q)[0].outcome,
                Outcome::Pass,
                "{g}"
            );
        }
    }
}
