//! The report's numbers as typed values, built once: per-condition mean profiles and
//! per-subject summaries (docs/method.md §8). The tables and the figures are rendered from these;
//! nothing reads numbers back out of a DataFrame.

use crate::model::{PairSelection, ReportSettings, TrialRecord, Weighting};
use crate::tables::{accepted, METRICS, QUANTITIES};
use base::numeric::mean_sd;
use estimate::{StanceAnalysis, StanceProfile};
use std::collections::BTreeMap;

/// Mean and SD of one profile quantity at each of the 100 normalised stance samples.
#[derive(Debug, Clone, PartialEq)]
pub struct QuantityMeans {
    /// Column stem with unit, e.g. `force_bw` (see [`QUANTITIES`]).
    pub name: &'static str,
    /// Mean per sample (`None`: no value there, e.g. every pair degenerate).
    pub mean: Vec<Option<f64>>,
    /// Sample SD per sample (`None` below two values).
    pub sd: Vec<Option<f64>>,
    /// Subjects with a value per sample (a spring quantity can be undefined near the edges).
    pub n_subjects: Vec<u32>,
}

/// The mean stance of one condition (and group, when split).
#[derive(Debug, Clone, PartialEq)]
pub struct ConditionMeans {
    /// Condition label as given.
    pub condition: String,
    /// Group label (`I`, `II`) or empty.
    pub group: String,
    /// Subjects with accepted stances.
    pub n_subjects: u32,
    /// Their trials.
    pub n_trials: u32,
    /// Their accepted stances.
    pub n_stances: u32,
    /// One entry per quantity, in [`QUANTITIES`] order.
    pub quantities: Vec<QuantityMeans>,
    /// Fraction of constrained pairs at each sample.
    pub constrained_pair_fraction: Vec<f64>,
}

impl ConditionMeans {
    /// The means of a quantity by its column stem.
    pub fn quantity(&self, name: &str) -> Option<&QuantityMeans> {
        self.quantities.iter().find(|q| q.name == name)
    }
}

/// Per-condition means: subjects weighted once (the mean of subject means) or stances pooled
/// (`report.weighting`); spring-fit quantities of ill-conditioned pairs left out when
/// `report.pairs = "well_conditioned"`. In (condition, group) order.
pub fn condition_means(
    records: &[TrialRecord],
    settings: &ReportSettings,
    group_of: &dyn Fn(&str, &str) -> String,
) -> Vec<ConditionMeans> {
    // key (condition, group) → subject → list of (trial label, stance profile)
    type BySubject<'a> = BTreeMap<String, Vec<(&'a str, &'a StanceProfile)>>;
    let mut by: BTreeMap<(String, String), BySubject> = BTreeMap::new();
    for (r, _, p) in accepted(records) {
        by.entry((r.condition.clone(), group_of(&r.condition, &r.subject)))
            .or_default()
            .entry(r.subject.clone())
            .or_default()
            .push((r.trial.as_str(), p));
    }
    by.iter()
        .map(|((c, g), subjects)| {
            let n_trials = subjects
                .values()
                .map(|v| {
                    let mut t: Vec<&str> = v.iter().map(|x| x.0).collect();
                    t.sort();
                    t.dedup();
                    t.len()
                })
                .sum::<usize>() as u32;
            let mut quantities: Vec<QuantityMeans> = QUANTITIES
                .iter()
                .map(|(name, _, _)| QuantityMeans {
                    name,
                    mean: Vec::with_capacity(100),
                    sd: Vec::with_capacity(100),
                    n_subjects: Vec::with_capacity(100),
                })
                .collect();
            let mut constrained = Vec::with_capacity(100);
            for j in 0..100 {
                let keep = |p: &StanceProfile, k: usize| kept(p, k, j, settings);
                for (k, (_, f, _)) in QUANTITIES.iter().enumerate() {
                    let contributing = subjects
                        .values()
                        .filter(|v| v.iter().any(|(_, p)| keep(p, k) && f(p, j).is_some()))
                        .count() as u32;
                    let values: Vec<f64> = match settings.weighting {
                        Weighting::SubjectMeans => subjects
                            .values()
                            .filter_map(|v| subject_mean(v.iter().map(|x| x.1), k, j, settings))
                            .collect(),
                        Weighting::PooledStances => subjects
                            .values()
                            .flat_map(|v| v.iter().filter_map(|(_, p)| f(p, j)))
                            .collect(),
                    };
                    let (m, s) = mean_sd(&values);
                    quantities[k].mean.push(m);
                    quantities[k].sd.push(s);
                    quantities[k].n_subjects.push(contributing);
                }
                let all: Vec<bool> = subjects
                    .values()
                    .flat_map(|v| v.iter().map(|(_, p)| p.pairs[j / 2].status.constrained()))
                    .collect();
                constrained
                    .push(all.iter().filter(|b| **b).count() as f64 / all.len().max(1) as f64);
            }
            ConditionMeans {
                condition: c.clone(),
                group: g.clone(),
                n_subjects: subjects.len() as u32,
                n_trials,
                n_stances: subjects.values().map(|v| v.len()).sum::<usize>() as u32,
                quantities,
                constrained_pair_fraction: constrained,
            }
        })
        .collect()
}

/// Whether stance profile `p` gives quantity `k` at sample `j` to a mean: the pair selection
/// is about the pairwise fit (other methods have no pairs to select).
fn kept(p: &StanceProfile, k: usize, j: usize, settings: &ReportSettings) -> bool {
    !QUANTITIES[k].2
        || settings.pairs == PairSelection::All
        || p.method != estimate::Method::Pairwise
        || p.well_conditioned[j / 2]
}

/// One subject's mean of quantity `k` at sample `j` over its stances (`None`: no value).
pub fn subject_mean<'a>(
    stances: impl Iterator<Item = &'a StanceProfile>,
    k: usize,
    j: usize,
    settings: &ReportSettings,
) -> Option<f64> {
    let xs: Vec<f64> = stances
        .filter(|p| kept(p, k, j, settings))
        .filter_map(|p| (QUANTITIES[k].1)(p, j))
        .collect();
    mean_sd(&xs).0
}

/// One subject in one condition: counts, calibration and the mean and SD of every stance
/// metric over the accepted stances.
#[derive(Debug, Clone, PartialEq)]
pub struct SubjectSummary {
    /// Subject id.
    pub subject: String,
    /// Condition label.
    pub condition: String,
    /// Group label or empty.
    pub group: String,
    /// Trials.
    pub trials: u32,
    /// Accepted stances.
    pub stances_used: u32,
    /// Rejected contacts.
    pub stances_rejected: u32,
    /// Mean body mass over the trials, kg.
    pub body_mass_kg: Option<f64>,
    /// Mean l_init over the trials, m.
    pub l_init_m: Option<f64>,
    /// 1 / mean hop period, Hz.
    pub hop_frequency_hz: Option<f64>,
    /// Fraction of accepted stances with two force peaks or more.
    pub double_peak_fraction: Option<f64>,
    /// (mean, SD) of each stance metric, in [`METRICS`] order.
    pub metrics: Vec<(Option<f64>, Option<f64>)>,
}

/// Per-subject summaries in (subject, condition) order.
pub fn subject_summaries(
    records: &[TrialRecord],
    group_of: &dyn Fn(&str, &str) -> String,
) -> Vec<SubjectSummary> {
    let mut by: BTreeMap<(String, String), Vec<&TrialRecord>> = BTreeMap::new();
    for r in records {
        by.entry((r.subject.clone(), r.condition.clone()))
            .or_default()
            .push(r);
    }
    by.iter()
        .map(|((s, c), rs)| {
            let acc: Vec<&StanceAnalysis> = rs.iter().flat_map(|r| r.accepted()).collect();
            let periods: Vec<f64> = acc.iter().filter_map(|s| s.hop_period_s).collect();
            SubjectSummary {
                subject: s.clone(),
                condition: c.clone(),
                group: group_of(c, s),
                trials: rs.len() as u32,
                stances_used: acc.len() as u32,
                stances_rejected: rs
                    .iter()
                    .map(|r| r.analysis.stances.len() - r.accepted().count())
                    .sum::<usize>() as u32,
                body_mass_kg: mean_sd(
                    &rs.iter()
                        .map(|r| r.analysis.body_mass_kg)
                        .collect::<Vec<_>>(),
                )
                .0,
                l_init_m: mean_sd(&rs.iter().map(|r| r.analysis.l_init_m).collect::<Vec<_>>()).0,
                hop_frequency_hz: mean_sd(&periods).0.map(|p| 1.0 / p),
                double_peak_fraction: (!acc.is_empty()).then(|| {
                    acc.iter()
                        .filter(|s| s.metrics.as_ref().is_some_and(|m| m.force_peaks >= 2))
                        .count() as f64
                        / acc.len() as f64
                }),
                metrics: METRICS
                    .iter()
                    .map(|(_, f)| mean_sd(&acc.iter().filter_map(|s| f(s)).collect::<Vec<_>>()))
                    .collect(),
            }
        })
        .collect()
}
