//! The four result tables (tidy, long format, units in column names) as polars DataFrames.
//!
//! Units: `_s` seconds, `_m` metres, `_hz` hertz, `_kg` kilograms, `_n_per_m` newtons per metre,
//! `_kn_per_m` kilonewtons per metre, `_bw` body weights, `_linit` lengths in units of l_init,
//! `_dimless` stiffness in units of m g / l_init, `_mgl` energies in units of m g l_init.

use crate::grouping::{decide, GroupingOutcome};
use crate::means::{condition_means, subject_summaries, ConditionMeans, SubjectSummary};
use crate::model::{GroupingMode, ReportSettings, TrialRecord};
use estimate::{StanceAnalysis, StanceMetrics, StanceProfile};
use polars::prelude::*;
use std::collections::BTreeMap;

/// The profile quantities averaged per condition: (column stem, accessor, from the spring fit).
type Quantity = (&'static str, fn(&StanceProfile, usize) -> Option<f64>, bool);

/// Profile quantities in output order.
pub const QUANTITIES: [Quantity; 10] = [
    (
        "leg_length_linit",
        |p, j| Some(p.leg_length_linit[j]),
        false,
    ),
    ("force_bw", |p, j| Some(p.force_bw[j]), false),
    ("stiffness_dimless", |p, j| p.stiffness_dimless[j], true),
    ("rest_length_linit", |p, j| p.rest_length_linit[j], true),
    ("compression_linit", |p, j| p.compression_linit[j], true),
    ("e_kin_mgl", |p, j| Some(p.e_kin_mgl[j]), false),
    ("e_pot_mgl", |p, j| Some(p.e_pot_mgl[j]), false),
    ("e_com_mgl", |p, j| Some(p.e_com_mgl[j]), false),
    ("e_spr_mgl", |p, j| p.e_spr_mgl[j], true),
    ("e_tot_mgl", |p, j| p.e_tot_mgl[j], true),
];

/// Percent of stance of normalised sample j (0..=99).
pub fn pct(j: usize) -> f64 {
    100.0 * j as f64 / 99.0
}

/// The tables of a run built whole (the profiles table is built a batch at a time,
/// [`profile_rows`]) plus the grouping decisions.
pub struct Tables {
    /// One row per contact (rejected ones included).
    pub stances: DataFrame,
    /// Per condition, group and percent of stance.
    pub conditions: DataFrame,
    /// Per subject and condition.
    pub subjects: DataFrame,
    /// Per condition and group: a paper's table of the per-stance quantities.
    pub summary: DataFrame,
    /// The condition means behind `conditions` (and the figures).
    pub condition_means: Vec<ConditionMeans>,
    /// The subject summaries behind `subjects`.
    pub subject_summaries: Vec<SubjectSummary>,
    /// Grouping decisions per condition tried.
    pub grouping: Vec<GroupingOutcome>,
}

fn col_f(name: &str, v: Vec<Option<f64>>) -> Column {
    Column::new(name.into(), v)
}
fn col_s<S: AsRef<str>>(name: &str, v: Vec<S>) -> Column {
    let v: Vec<&str> = v.iter().map(AsRef::as_ref).collect();
    Column::new(name.into(), v)
}
fn col_u(name: &str, v: Vec<u32>) -> Column {
    Column::new(name.into(), v)
}

/// Accepted stances with their record.
pub(crate) fn accepted(
    records: &[TrialRecord],
) -> impl Iterator<Item = (&TrialRecord, &StanceAnalysis, &StanceProfile)> {
    records.iter().flat_map(|r| {
        r.accepted()
            .filter_map(move |s| s.profile.as_ref().map(|p| (r, s, p)))
    })
}

/// Decides the groups of every condition that grouping applies to.
pub(crate) fn grouping(
    records: &[TrialRecord],
    settings: &ReportSettings,
) -> (Vec<GroupingOutcome>, BTreeMap<(String, String), String>) {
    let mut conditions: Vec<String> = records.iter().map(|r| r.condition.clone()).collect();
    conditions.sort();
    conditions.dedup();
    let g = &settings.grouping;
    let tried: Vec<String> = match g.mode {
        GroupingMode::Off => vec![],
        GroupingMode::Auto => conditions.clone(),
        GroupingMode::Named => conditions
            .iter()
            .filter(|c| {
                g.conditions
                    .iter()
                    .any(|n| crate::conditions::same_condition(n, c))
            })
            .cloned()
            .collect(),
    };
    let mut outcomes = Vec::new();
    let mut labels = BTreeMap::new();
    for cond in tried {
        // Feature: each subject's mean force profile and 10 × (leg length − its touchdown value).
        let mut per_subject: BTreeMap<String, (Vec<f64>, usize)> = BTreeMap::new();
        for (r, _, p) in accepted(records).filter(|(r, _, _)| r.condition == cond) {
            let e = per_subject
                .entry(r.subject.clone())
                .or_insert((vec![0.0; 200], 0));
            for j in 0..100 {
                e.0[j] += p.force_bw[j];
                e.0[100 + j] += 10.0 * (p.leg_length_linit[j] - p.leg_length_linit[0]);
            }
            e.1 += 1;
        }
        let subjects: Vec<String> = per_subject.keys().cloned().collect();
        let features: Vec<Vec<f64>> = per_subject
            .values()
            .map(|(v, n)| v.iter().map(|x| x / *n as f64).collect())
            .collect();
        let out = decide(&cond, &subjects, &features, g.min_silhouette);
        if out.split {
            for s in &out.group_i {
                labels.insert((cond.clone(), s.clone()), "I".to_string());
            }
            for s in &out.group_ii {
                labels.insert((cond.clone(), s.clone()), "II".to_string());
            }
        }
        outcomes.push(out);
    }
    (outcomes, labels)
}

/// Builds the tables but the profiles table, with the grouping decided by [`grouping`] (its
/// decisions and its group label per (condition, subject)). `records` must be sorted (subject,
/// condition, trial).
pub fn build(
    records: &[TrialRecord],
    settings: &ReportSettings,
    outliers: &crate::outliers::Outliers,
    grouping: Vec<GroupingOutcome>,
    groups: &BTreeMap<(String, String), String>,
) -> PolarsResult<Tables> {
    let group_of = |cond: &str, subj: &str| {
        groups
            .get(&(cond.to_string(), subj.to_string()))
            .cloned()
            .unwrap_or_default()
    };
    let condition_means = condition_means(records, settings, &group_of);
    let subject_summaries = subject_summaries(records, &group_of);
    Ok(Tables {
        stances: stances(records, &group_of, outliers)?,
        conditions: conditions(&condition_means)?,
        subjects: subjects(&subject_summaries)?,
        summary: summary(&subject_summaries)?,
        condition_means,
        subject_summaries,
        grouping,
    })
}

/// Rows of the profiles table: 100 per accepted stance.
pub fn profile_row_count(records: &[TrialRecord]) -> usize {
    100 * profiled(records).count()
}

/// Every profile of the accepted stances: the method in use's, then the others' kept with
/// `estimate.profile_methods = "all"` (the means and figures read only the first).
fn profiled(
    records: &[TrialRecord],
) -> impl Iterator<Item = (&TrialRecord, &StanceAnalysis, &StanceProfile)> {
    accepted(records).flat_map(|(r, s, p)| {
        std::iter::once(p)
            .chain(s.other_profiles.iter())
            .map(move |p| (r, s, p))
    })
}

/// Rows `range` of the profiles table (100 per accepted stance, in record order). The table
/// is built and written a batch of rows at a time (a 1 000-trial cohort has 4 million rows):
/// columns sized once, labels borrowed from the records.
pub fn profile_rows(
    records: &[TrialRecord],
    groups: &BTreeMap<(String, String), String>,
    range: std::ops::Range<usize>,
) -> PolarsResult<DataFrame> {
    let (first, last) = (range.start / 100, range.end.div_ceil(100));
    let stances: Vec<_> = profiled(records)
        .skip(first)
        .take(last.saturating_sub(first))
        .collect();
    let groups: Vec<&str> = stances
        .iter()
        .map(|(r, _, _)| {
            groups
                .get(&(r.condition.clone(), r.subject.clone()))
                .map_or("", String::as_str)
        })
        .collect();
    let rows = range.len();
    let mut subj: Vec<&str> = Vec::with_capacity(rows);
    let mut cond: Vec<&str> = Vec::with_capacity(rows);
    let mut grp: Vec<&str> = Vec::with_capacity(rows);
    let mut trial: Vec<&str> = Vec::with_capacity(rows);
    let mut stance: Vec<u32> = Vec::with_capacity(rows);
    let mut pcts: Vec<Option<f64>> = Vec::with_capacity(rows);
    let mut q: Vec<Vec<Option<f64>>> = (0..QUANTITIES.len())
        .map(|_| Vec::with_capacity(rows))
        .collect();
    let mut k_n_per_m: Vec<Option<f64>> = Vec::with_capacity(rows);
    let mut status: Vec<&str> = Vec::with_capacity(rows);
    let mut conditioning: Vec<Option<f64>> = Vec::with_capacity(rows);
    let mut well: Vec<bool> = Vec::with_capacity(rows);
    let mut method: Vec<&str> = Vec::with_capacity(rows);
    let mut residual: Vec<Option<f64>> = Vec::with_capacity(rows);
    let mut cond_number: Vec<Option<f64>> = Vec::with_capacity(rows);
    for (k, ((r, s, p), g)) in stances.iter().zip(&groups).enumerate() {
        let base = 100 * (first + k);
        let k_si = p.stiffness_n_per_m(r.analysis.body_weight_n, r.analysis.l_init_m);
        let (lo, hi) = (
            range.start.max(base) - base,
            range.end.min(base + 100) - base,
        );
        k_n_per_m.extend_from_slice(&k_si[lo..hi]);
        for j in lo..hi {
            subj.push(&r.subject);
            cond.push(&r.condition);
            grp.push(g);
            trial.push(&r.trial);
            stance.push(s.index as u32);
            pcts.push(Some(pct(j)));
            for (k, (_, f, _)) in QUANTITIES.iter().enumerate() {
                q[k].push(f(p, j));
            }
            method.push(p.method.name());
            status.push(p.pairs[j / 2].status.name());
            conditioning.push(Some(p.conditioning[j / 2]));
            well.push(p.well_conditioned[j / 2]);
            residual.push(p.pairs[j / 2].residual);
            cond_number.push(p.pairs[j / 2].condition_number);
        }
    }
    let h = subj.len();
    let mut cols = vec![
        col_s("subject", subj),
        col_s("condition", cond),
        col_s("group", grp),
        col_s("trial", trial),
        col_u("stance", stance),
        col_f("pct_stance", pcts),
    ];
    for (k, (name, _, _)) in QUANTITIES.iter().enumerate() {
        cols.push(col_f(name, std::mem::take(&mut q[k])));
        if *name == "stiffness_dimless" {
            // K in N/m beside its dimensionless value (the table's only per-trial scaling).
            cols.push(col_f("stiffness_n_per_m", std::mem::take(&mut k_n_per_m)));
        }
    }
    cols.push(col_s("method", method));
    cols.push(col_s("fit_status", status));
    cols.push(col_f("fit_delta_l_relative", conditioning));
    cols.push(Column::new("fit_well_conditioned".into(), well));
    cols.push(col_f("fit_residual_bw", residual));
    cols.push(col_f("fit_condition_number", cond_number));
    DataFrame::new(h, cols)
}

/// Per-stance metric columns: (name, accessor).
type Metric = (
    &'static str,
    Box<dyn Fn(&StanceAnalysis) -> Option<f64> + Send + Sync>,
);

/// A fixed metric's column: (name, accessor).
type FixedMetric = (&'static str, fn(&StanceAnalysis) -> Option<f64>);

/// A metric of an accepted stance (`None` for rejected ones, which have no metrics).
fn metric(s: &StanceAnalysis, f: fn(&StanceMetrics) -> f64) -> Option<f64> {
    s.metrics.as_ref().map(f)
}

/// A metric that may be undefined for an accepted stance (a fit over equal leg lengths, a zero
/// CoM displacement): `None` then, as for rejected stances.
fn metric_if(s: &StanceAnalysis, f: fn(&StanceMetrics) -> Option<f64>) -> Option<f64> {
    s.metrics.as_ref().and_then(f)
}

/// Stance metrics in output order (shared by the stances and subjects tables): the fixed ones,
/// then each registered stiffness method's value (N/m, `estimate::stiffness::METHODS`) and the
/// spread across them.
pub static METRICS: std::sync::LazyLock<Vec<Metric>> = std::sync::LazyLock::new(|| {
    let fixed = FIXED_METRICS.iter().map(|&(name, f)| {
        (
            name,
            Box::new(f) as Box<dyn Fn(&StanceAnalysis) -> Option<f64> + Send + Sync>,
        )
    });
    let methods = estimate::stiffness::METHODS
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let f = move |s: &StanceAnalysis| {
                s.metrics
                    .as_ref()
                    .and_then(|m| m.stiffness_by_method.k_n_per_m.get(k).copied().flatten())
            };
            (
                m.column(),
                Box::new(f) as Box<dyn Fn(&StanceAnalysis) -> Option<f64> + Send + Sync>,
            )
        });
    let spread: Metric = (
        "stiffness_method_spread_fraction",
        Box::new(|s: &StanceAnalysis| metric_if(s, |m| m.stiffness_by_method.spread_fraction())),
    );
    fixed
        .chain(methods)
        .chain(std::iter::once(spread))
        .collect()
});

/// The metrics every stance has a column for, whatever the method registry holds.
const FIXED_METRICS: [FixedMetric; 24] = [
    ("contact_time_s", |s| Some(s.contact_time_s)),
    ("flight_time_s", |s| s.flight_time_s),
    ("hop_period_s", |s| s.hop_period_s),
    ("jump_height_m", |s| s.jump_height_m),
    ("peak_force_bw", |s| metric(s, |m| m.peak_force_bw)),
    ("peak_time_s", |s| metric(s, |m| m.peak_time_s)),
    ("asymmetry", |s| metric(s, |m| m.asymmetry)),
    ("force_peaks", |s| metric(s, |m| m.force_peaks as f64)),
    ("com_displacement_m", |s| {
        metric_if(s, |m| m.com_displacement_m)
    }),
    ("vertical_stiffness_n_per_m", |s| {
        metric_if(s, |m| m.vertical_stiffness_n_per_m)
    }),
    ("linear_stiffness_dimless", |s| {
        metric_if(s, |m| m.linear_stiffness_dimless)
    }),
    ("linear_stiffness_kn_per_m", |s| {
        metric_if(s, |m| m.linear_stiffness_kn_per_m)
    }),
    ("linear_rest_length_linit", |s| {
        metric_if(s, |m| m.linear_rest_length_linit)
    }),
    ("linear_r2", |s| metric_if(s, |m| m.linear_r2)),
    ("constrained_pair_fraction", |s| {
        metric(s, |m| m.constrained_pair_fraction)
    }),
    ("well_conditioned_pair_fraction", |s| {
        metric(s, |m| m.well_conditioned_fraction)
    }),
    ("leg_length_touchdown_linit", |s| {
        metric(s, |m| m.leg_length_touchdown_linit)
    }),
    ("leg_length_takeoff_linit", |s| {
        metric(s, |m| m.leg_length_takeoff_linit)
    }),
    ("mean_perpendicular_force_bw", |s| {
        metric(s, |m| m.mean_perpendicular_force_bw)
    }),
    ("duty_factor", |s| {
        s.hop_period_s.map(|p| s.contact_time_s / p)
    }),
    // The stance's linear variable leg spring (thesis eq. 2.2; time in √(l_init/g)).
    ("vls_stiffness_td_dimless", |s| {
        metric_if(s, |m| m.linear_vls.map(|v| v.stiffness_td_dimless))
    }),
    ("vls_stiffness_rate_dimless", |s| {
        metric_if(s, |m| m.linear_vls.map(|v| v.stiffness_rate_dimless))
    }),
    ("vls_rest_length_td_linit", |s| {
        metric_if(s, |m| m.linear_vls.map(|v| v.rest_length_td_linit))
    }),
    ("vls_rest_length_rate_dimless", |s| {
        metric_if(s, |m| m.linear_vls.map(|v| v.rest_length_rate_dimless))
    }),
];

fn stances(
    records: &[TrialRecord],
    group_of: &dyn Fn(&str, &str) -> String,
    outliers: &crate::outliers::Outliers,
) -> PolarsResult<DataFrame> {
    let (mut subj, mut cond, mut grp, mut trial, mut idx) =
        (vec![], vec![], vec![], vec![], vec![]);
    let (mut td, mut to, mut reason) = (vec![], vec![], vec![]);
    let (mut distance, mut flagged) = (vec![], vec![]);
    let (mut com_source, mut bw_fit) = (vec![], vec![]);
    let (mut bw_source, mut l_init_source) = (vec![], vec![]);
    let mut stance_residual = vec![];
    let mut methods_missing = vec![];
    let (mut bw, mut offset, mut flight, mut flight_se) = (vec![], vec![], vec![], vec![]);
    let (mut jump_v, mut jump_t) = (vec![], vec![]);
    let mut qc: Vec<Vec<&'static str>> = vec![vec![]; estimate::qc::CHECKS.len()];
    let mut m: Vec<Vec<Option<f64>>> = vec![vec![]; METRICS.len()];
    for r in records {
        // The trial's CoM and calibration checks, as run.json and `inspect` give them.
        let checks = r.analysis.diagnostics();
        for s in &r.analysis.stances {
            subj.push(r.subject.clone());
            cond.push(r.condition.clone());
            grp.push(group_of(&r.condition, &r.subject));
            trial.push(r.trial.clone());
            idx.push(s.index as u32);
            td.push(Some(s.touchdown_s));
            to.push(Some(s.takeoff_s));
            let left_out = r.left_out(s);
            reason.push(left_out.map(|x| x.name().to_string()).unwrap_or_default());
            let d = match left_out {
                Some(crate::model::LeftOut::Outlier { distance }) => Some(distance),
                _ => outliers.distance(r, s.index),
            };
            distance.push(d);
            com_source.push(checks.com_source.map_or("", |c| c.name()));
            bw_fit.push(checks.body_weight_fit_n);
            bw_source.push(checks.body_weight_source.name());
            l_init_source.push(r.analysis.trace.l_init_source.map_or("", |l| l.name()));
            stance_residual.push(checks.stance_residual_m);
            bw.push(Some(checks.body_weight_n));
            offset.push(Some(checks.plate_offset_flight_n));
            flight.push(checks.flight_test_g);
            flight_se.push(checks.flight_test_se_g);
            let jump = r.analysis.trace.jump.as_ref();
            jump_v.push(jump.map(|j| j.height_from_velocity_m));
            jump_t.push(jump.map(|j| j.height_from_flight_time_m));
            flagged.push(d.map(|d| d > outliers.threshold));
            for (k, check) in estimate::qc::CHECKS.iter().enumerate() {
                let verdict = match check {
                    estimate::qc::Check::HopLike => s.hop_like.as_ref(),
                    _ => r.analysis.verdicts.iter().find(|v| v.check == *check),
                };
                qc[k].push(verdict.map_or("", |v| v.outcome.name()));
            }
            for (k, (_, f)) in METRICS.iter().enumerate() {
                m[k].push(f(s));
            }
            methods_missing.push(
                s.metrics
                    .as_ref()
                    .map_or(String::new(), |m| m.stiffness_by_method.missing()),
            );
        }
    }
    let h = subj.len();
    let mut cols = vec![
        col_s("subject", subj),
        col_s("condition", cond),
        col_s("group", grp),
        col_s("trial", trial),
        col_u("stance", idx),
        col_f("touchdown_s", td),
        col_f("takeoff_s", to),
    ];
    for (k, (name, _)) in METRICS.iter().enumerate() {
        cols.push(col_f(name, std::mem::take(&mut m[k])));
    }
    cols.push(col_s("stiffness_methods_missing", methods_missing));
    cols.push(col_s("rejected_reason", reason));
    cols.push(col_f("outlier_distance", distance));
    cols.push(Column::new("outlier".into(), flagged));
    cols.push(col_s("com_source", com_source));
    cols.push(col_f("body_weight_n", bw));
    cols.push(col_f("body_weight_fit_n", bw_fit));
    cols.push(col_s("body_weight_source", bw_source));
    cols.push(col_s("l_init_source", l_init_source));
    cols.push(col_f("plate_offset_flight_n", offset));
    cols.push(col_f("flight_test_g", flight));
    cols.push(col_f("flight_test_se_g", flight_se));
    cols.push(col_f("stance_residual_m", stance_residual));
    cols.push(col_f("jump_height_velocity_m", jump_v));
    cols.push(col_f("jump_height_flight_time_m", jump_t));
    for (k, check) in estimate::qc::CHECKS.iter().enumerate() {
        cols.push(col_s(
            &format!("qc_{}", check.name()),
            std::mem::take(&mut qc[k]),
        ));
    }
    DataFrame::new(h, cols)
}

/// The conditions table from the typed means: one row per (condition, group, sample).
fn conditions(means: &[ConditionMeans]) -> PolarsResult<DataFrame> {
    let (mut cond, mut grp, mut pcts) = (vec![], vec![], vec![]);
    let (mut nsub, mut ntr, mut nst) = (vec![], vec![], vec![]);
    let mut mean_cols: Vec<Vec<Option<f64>>> = vec![vec![]; QUANTITIES.len()];
    let mut sd_cols: Vec<Vec<Option<f64>>> = vec![vec![]; QUANTITIES.len()];
    let mut n_cols: Vec<Vec<u32>> = vec![vec![]; QUANTITIES.len()];
    let mut constrained = vec![];
    for cm in means {
        for j in 0..100 {
            cond.push(cm.condition.clone());
            grp.push(cm.group.clone());
            pcts.push(Some(pct(j)));
            nsub.push(cm.n_subjects);
            ntr.push(cm.n_trials);
            nst.push(cm.n_stances);
            for (k, q) in cm.quantities.iter().enumerate() {
                mean_cols[k].push(q.mean[j]);
                sd_cols[k].push(q.sd[j]);
                n_cols[k].push(q.n_subjects[j]);
            }
            constrained.push(Some(cm.constrained_pair_fraction[j]));
        }
    }
    let h = cond.len();
    let mut cols = vec![
        col_s("condition", cond),
        col_s("group", grp),
        col_f("pct_stance", pcts),
        col_u("n_subjects", nsub),
        col_u("n_trials", ntr),
        col_u("n_stances", nst),
    ];
    for (k, (name, _, _)) in QUANTITIES.iter().enumerate() {
        cols.push(col_f(
            &format!("{name}_mean"),
            std::mem::take(&mut mean_cols[k]),
        ));
        cols.push(col_f(
            &format!("{name}_sd"),
            std::mem::take(&mut sd_cols[k]),
        ));
        cols.push(col_u(
            &format!("{name}_n_subjects"),
            std::mem::take(&mut n_cols[k]),
        ));
    }
    cols.push(col_f("constrained_pair_fraction", constrained));
    DataFrame::new(h, cols)
}

/// The subjects table from the typed summaries.
fn subjects(summaries: &[SubjectSummary]) -> PolarsResult<DataFrame> {
    let h = summaries.len();
    let f = |g: fn(&SubjectSummary) -> Option<f64>| summaries.iter().map(g).collect::<Vec<_>>();
    let u = |g: fn(&SubjectSummary) -> u32| summaries.iter().map(g).collect::<Vec<_>>();
    let st = |g: fn(&SubjectSummary) -> &String| summaries.iter().map(|x| g(x).clone()).collect();
    let mut cols = vec![
        col_s("subject", st(|x| &x.subject)),
        col_s("condition", st(|x| &x.condition)),
        col_s("group", st(|x| &x.group)),
        col_u("trials", u(|x| x.trials)),
        col_u("stances_used", u(|x| x.stances_used)),
        col_u("stances_rejected", u(|x| x.stances_rejected)),
        col_f("body_mass_kg", f(|x| x.body_mass_kg)),
        col_f("l_init_m", f(|x| x.l_init_m)),
        col_f("hop_frequency_hz", f(|x| x.hop_frequency_hz)),
        col_f("double_peak_fraction", f(|x| x.double_peak_fraction)),
    ];
    for (k, (name, _)) in METRICS.iter().enumerate() {
        if *name == "force_peaks" {
            continue;
        }
        cols.push(col_f(
            &format!("{name}_mean"),
            summaries.iter().map(|x| x.metrics[k].0).collect(),
        ));
        cols.push(col_f(
            &format!("{name}_sd"),
            summaries.iter().map(|x| x.metrics[k].1).collect(),
        ));
    }
    DataFrame::new(h, cols)
}

/// The summary table, a paper's Table 1: per condition and group, the subjects and accepted
/// stances, and for every stance metric the mean and sample SD over the subjects of their
/// means (each subject counts once, whatever its stances), with the subjects that have one.
fn summary(summaries: &[SubjectSummary]) -> PolarsResult<DataFrame> {
    let mut by: BTreeMap<(&str, &str), Vec<&SubjectSummary>> = BTreeMap::new();
    for s in summaries {
        by.entry((s.condition.as_str(), s.group.as_str()))
            .or_default()
            .push(s);
    }
    let keys: Vec<(&str, &str)> = by.keys().copied().collect();
    let mut cols = vec![
        col_s("condition", keys.iter().map(|k| k.0).collect()),
        col_s("group", keys.iter().map(|k| k.1).collect()),
        col_u("subjects", by.values().map(|v| v.len() as u32).collect()),
        col_u(
            "stances",
            by.values()
                .map(|v| v.iter().map(|s| s.stances_used).sum())
                .collect(),
        ),
    ];
    for (k, (name, _)) in METRICS.iter().enumerate() {
        if *name == "force_peaks" {
            continue;
        }
        let per: Vec<Vec<f64>> = by
            .values()
            .map(|v| v.iter().filter_map(|s| s.metrics[k].0).collect())
            .collect();
        let stats: Vec<(Option<f64>, Option<f64>)> =
            per.iter().map(|v| base::numeric::mean_sd(v)).collect();
        cols.push(col_f(
            &format!("{name}_mean"),
            stats.iter().map(|s| s.0).collect(),
        ));
        cols.push(col_f(
            &format!("{name}_sd"),
            stats.iter().map(|s| s.1).collect(),
        ));
        cols.push(col_u(
            &format!("{name}_n"),
            per.iter().map(|v| v.len() as u32).collect(),
        ));
    }
    DataFrame::new(keys.len(), cols)
}
