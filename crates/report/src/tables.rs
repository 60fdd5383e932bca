//! The four result tables (tidy, long format, units in column names) as polars DataFrames.
//!
//! Units: `_s` seconds, `_m` metres, `_hz` hertz, `_kg` kilograms, `_n_per_m` newtons per metre,
//! `_kn_per_m` kilonewtons per metre, `_bw` body weights, `_linit` lengths in units of l_init,
//! `_dimless` stiffness in units of m g / l_init, `_mgl` energies in units of m g l_init.

use crate::grouping::{decide, GroupingOutcome};
use crate::model::{GroupingMode, PairSelection, ReportSettings, TrialRecord, Weighting};
use estimate::{StanceAnalysis, StanceMetrics, StanceProfile};
use ingest::numeric::mean_sd;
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

/// All tables of a run plus the grouping decisions.
pub struct Tables {
    /// One row per stance sample.
    pub profiles: DataFrame,
    /// One row per contact (rejected ones included).
    pub stances: DataFrame,
    /// Per condition, group and percent of stance.
    pub conditions: DataFrame,
    /// Per subject and condition.
    pub subjects: DataFrame,
    /// Grouping decisions per condition tried.
    pub grouping: Vec<GroupingOutcome>,
    /// Group label per (condition, subject): "I", "II" or "".
    pub groups: BTreeMap<(String, String), String>,
}

fn col_f(name: &str, v: Vec<Option<f64>>) -> Column {
    Column::new(name.into(), v)
}
fn col_s(name: &str, v: Vec<String>) -> Column {
    Column::new(name.into(), v)
}
fn col_u(name: &str, v: Vec<u32>) -> Column {
    Column::new(name.into(), v)
}

/// Accepted stances with their record.
fn accepted(
    records: &[TrialRecord],
) -> impl Iterator<Item = (&TrialRecord, &StanceAnalysis, &StanceProfile)> {
    records.iter().flat_map(|r| {
        r.analysis
            .stances
            .iter()
            .filter_map(move |s| s.profile.as_ref().map(|p| (r, s, p)))
    })
}

/// Decides the groups of every condition that grouping applies to.
fn grouping(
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
            .filter(|c| g.conditions.iter().any(|n| n == *c))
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

/// Builds every table. `records` must be sorted (subject, condition, trial).
pub fn build(records: &[TrialRecord], settings: &ReportSettings) -> PolarsResult<Tables> {
    let (grouping, groups) = grouping(records, settings);
    let group_of = |cond: &str, subj: &str| {
        groups
            .get(&(cond.to_string(), subj.to_string()))
            .cloned()
            .unwrap_or_default()
    };
    Ok(Tables {
        profiles: profiles(records, &group_of)?,
        stances: stances(records, &group_of)?,
        conditions: conditions(records, settings, &group_of)?,
        subjects: subjects(records, &group_of)?,
        grouping,
        groups: groups.clone(),
    })
}

fn profiles(
    records: &[TrialRecord],
    group_of: &dyn Fn(&str, &str) -> String,
) -> PolarsResult<DataFrame> {
    let (mut subj, mut cond, mut grp, mut trial) = (vec![], vec![], vec![], vec![]);
    let mut stance = vec![];
    let mut pcts = vec![];
    let mut q: Vec<Vec<Option<f64>>> = vec![vec![]; QUANTITIES.len()];
    let (mut status, mut conditioning, mut well) = (vec![], vec![], vec![]);
    let (mut residual, mut cond_number) = (vec![], vec![]);
    for (r, s, p) in accepted(records) {
        let g = group_of(&r.condition, &r.subject);
        for j in 0..100 {
            subj.push(r.subject.clone());
            cond.push(r.condition.clone());
            grp.push(g.clone());
            trial.push(r.trial.clone());
            stance.push(s.index as u32);
            pcts.push(Some(pct(j)));
            for (k, (_, f, _)) in QUANTITIES.iter().enumerate() {
                q[k].push(f(p, j));
            }
            status.push(p.pairs[j / 2].status.name().to_string());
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
    }
    cols.push(col_s("fit_status", status));
    cols.push(col_f("fit_delta_l_relative", conditioning));
    cols.push(Column::new("fit_well_conditioned".into(), well));
    cols.push(col_f("fit_residual_bw", residual));
    cols.push(col_f("fit_condition_number", cond_number));
    DataFrame::new(h, cols)
}

/// Stance profiles per subject, with their trial label.
type BySubject<'a> = BTreeMap<String, Vec<(&'a str, &'a StanceProfile)>>;

/// Mean and SD columns of one metric.
type MeanSdColumns = (Vec<Option<f64>>, Vec<Option<f64>>);

/// Per-stance metric columns: (name, accessor).
type Metric = (&'static str, fn(&StanceAnalysis) -> Option<f64>);

/// A metric of an accepted stance (`None` for rejected ones, which have no metrics).
fn metric(s: &StanceAnalysis, f: fn(&StanceMetrics) -> f64) -> Option<f64> {
    s.metrics.as_ref().map(f)
}

/// A metric that may be undefined for an accepted stance (a fit over equal leg lengths, a zero
/// CoM displacement): `None` then, as for rejected stances.
fn metric_if(s: &StanceAnalysis, f: fn(&StanceMetrics) -> Option<f64>) -> Option<f64> {
    s.metrics.as_ref().and_then(f)
}

/// Stance metrics in output order (shared by the stances and subjects tables).
pub const METRICS: [Metric; 20] = [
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
];

fn stances(
    records: &[TrialRecord],
    group_of: &dyn Fn(&str, &str) -> String,
) -> PolarsResult<DataFrame> {
    let (mut subj, mut cond, mut grp, mut trial, mut idx) =
        (vec![], vec![], vec![], vec![], vec![]);
    let (mut td, mut to, mut reason) = (vec![], vec![], vec![]);
    let mut m: Vec<Vec<Option<f64>>> = vec![vec![]; METRICS.len()];
    for r in records {
        for s in &r.analysis.stances {
            subj.push(r.subject.clone());
            cond.push(r.condition.clone());
            grp.push(group_of(&r.condition, &r.subject));
            trial.push(r.trial.clone());
            idx.push(s.index as u32);
            td.push(Some(s.touchdown_s));
            to.push(Some(s.takeoff_s));
            reason.push(s.rejected.map(|x| x.name().to_string()).unwrap_or_default());
            for (k, (_, f)) in METRICS.iter().enumerate() {
                m[k].push(f(s));
            }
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
    cols.push(col_s("rejected_reason", reason));
    DataFrame::new(h, cols)
}

fn conditions(
    records: &[TrialRecord],
    settings: &ReportSettings,
    group_of: &dyn Fn(&str, &str) -> String,
) -> PolarsResult<DataFrame> {
    // key (condition, group) → subject → list of stance profiles (with trial label)
    let mut by: BTreeMap<(String, String), BySubject> = BTreeMap::new();
    for (r, _, p) in accepted(records) {
        by.entry((r.condition.clone(), group_of(&r.condition, &r.subject)))
            .or_default()
            .entry(r.subject.clone())
            .or_default()
            .push((r.trial.as_str(), p));
    }
    let (mut cond, mut grp, mut pcts) = (vec![], vec![], vec![]);
    let (mut nsub, mut ntr, mut nst) = (vec![], vec![], vec![]);
    let mut means: Vec<Vec<Option<f64>>> = vec![vec![]; QUANTITIES.len()];
    let mut sds: Vec<Vec<Option<f64>>> = vec![vec![]; QUANTITIES.len()];
    let mut constrained = vec![];
    for ((c, g), subjects) in &by {
        let n_subjects = subjects.len() as u32;
        let n_trials = subjects
            .values()
            .map(|v| {
                let mut t: Vec<&str> = v.iter().map(|x| x.0).collect();
                t.sort();
                t.dedup();
                t.len()
            })
            .sum::<usize>() as u32;
        let n_stances = subjects.values().map(|v| v.len()).sum::<usize>() as u32;
        for j in 0..100 {
            // Spring-fit quantities of ill-conditioned pairs can be left out (`report.pairs`).
            let keep = |p: &StanceProfile, k: usize| {
                !QUANTITIES[k].2
                    || settings.pairs == PairSelection::All
                    || p.well_conditioned[j / 2]
            };
            cond.push(c.clone());
            grp.push(g.clone());
            pcts.push(Some(pct(j)));
            nsub.push(n_subjects);
            ntr.push(n_trials);
            nst.push(n_stances);
            for (k, (_, f, _)) in QUANTITIES.iter().enumerate() {
                let values: Vec<f64> = match settings.weighting {
                    Weighting::SubjectMeans => subjects
                        .values()
                        .filter_map(|v| {
                            let xs: Vec<f64> = v
                                .iter()
                                .filter(|(_, p)| keep(p, k))
                                .filter_map(|(_, p)| f(p, j))
                                .collect();
                            mean_sd(&xs).0
                        })
                        .collect(),
                    Weighting::PooledStances => subjects
                        .values()
                        .flat_map(|v| v.iter().filter_map(|(_, p)| f(p, j)))
                        .collect(),
                };
                let (m, s) = mean_sd(&values);
                means[k].push(m);
                sds[k].push(s);
            }
            let all: Vec<bool> = subjects
                .values()
                .flat_map(|v| v.iter().map(|(_, p)| p.pairs[j / 2].status.constrained()))
                .collect();
            constrained.push(Some(
                all.iter().filter(|b| **b).count() as f64 / all.len().max(1) as f64,
            ));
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
            std::mem::take(&mut means[k]),
        ));
        cols.push(col_f(&format!("{name}_sd"), std::mem::take(&mut sds[k])));
    }
    cols.push(col_f("constrained_pair_fraction", constrained));
    DataFrame::new(h, cols)
}

fn subjects(
    records: &[TrialRecord],
    group_of: &dyn Fn(&str, &str) -> String,
) -> PolarsResult<DataFrame> {
    let mut by: BTreeMap<(String, String), Vec<&TrialRecord>> = BTreeMap::new();
    for r in records {
        by.entry((r.subject.clone(), r.condition.clone()))
            .or_default()
            .push(r);
    }
    let (mut subj, mut cond, mut grp) = (vec![], vec![], vec![]);
    let (mut trials, mut used, mut rejected) = (vec![], vec![], vec![]);
    let (mut mass, mut linit, mut freq, mut double) = (vec![], vec![], vec![], vec![]);
    let mut stats: Vec<MeanSdColumns> = vec![(vec![], vec![]); METRICS.len()];
    for ((s, c), rs) in &by {
        subj.push(s.clone());
        cond.push(c.clone());
        grp.push(group_of(c, s));
        trials.push(rs.len() as u32);
        let acc: Vec<&StanceAnalysis> = rs.iter().flat_map(|r| r.analysis.accepted()).collect();
        used.push(acc.len() as u32);
        rejected.push(
            rs.iter()
                .map(|r| r.analysis.stances.len() - r.analysis.accepted().count())
                .sum::<usize>() as u32,
        );
        mass.push(
            mean_sd(
                &rs.iter()
                    .map(|r| r.analysis.body_mass_kg)
                    .collect::<Vec<_>>(),
            )
            .0,
        );
        linit.push(mean_sd(&rs.iter().map(|r| r.analysis.l_init_m).collect::<Vec<_>>()).0);
        let periods: Vec<f64> = acc.iter().filter_map(|s| s.hop_period_s).collect();
        freq.push(mean_sd(&periods).0.map(|p| 1.0 / p));
        double.push(if acc.is_empty() {
            None
        } else {
            Some(
                acc.iter()
                    .filter(|s| s.metrics.as_ref().is_some_and(|m| m.force_peaks >= 2))
                    .count() as f64
                    / acc.len() as f64,
            )
        });
        for (k, (_, f)) in METRICS.iter().enumerate() {
            let (m, sd) = mean_sd(&acc.iter().filter_map(|s| f(s)).collect::<Vec<_>>());
            stats[k].0.push(m);
            stats[k].1.push(sd);
        }
    }
    let h = subj.len();
    let mut cols = vec![
        col_s("subject", subj),
        col_s("condition", cond),
        col_s("group", grp),
        col_u("trials", trials),
        col_u("stances_used", used),
        col_u("stances_rejected", rejected),
        col_f("body_mass_kg", mass),
        col_f("l_init_m", linit),
        col_f("hop_frequency_hz", freq),
        col_f("double_peak_fraction", double),
    ];
    for (k, (name, _)) in METRICS.iter().enumerate() {
        if *name == "force_peaks" {
            continue;
        }
        let (m, sd) = std::mem::take(&mut stats[k]);
        cols.push(col_f(&format!("{name}_mean"), m));
        cols.push(col_f(&format!("{name}_sd"), sd));
    }
    DataFrame::new(h, cols)
}
