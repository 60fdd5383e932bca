//! Stances and trials whose profiles sit far from the others of their condition and group
//! (docs/method.md §8). Flagging is never silent exclusion: outliers are marked in the stances
//! table and on the trial pages, and left in the means unless `report.outliers.policy` says
//! `exclude`, in which case they become rejected contacts with the reason `profile_outlier`.
//!
//! The distance of a stance: for each of its 200 profile samples (F∥/BW and L/l_init at 0–100 %
//! of stance), |x − median| / (1.4826·MAD) over the accepted stances of its condition and group;
//! the stance's distance is the 90th percentile of those 200 values (a stance that differs over
//! a tenth of its profile counts, a single spike does not). A trial's distance is the median of
//! its stances'. Groups with fewer than 5 stances get no distances.

use crate::model::{OutlierPolicy, OutlierSettings, TrialRecord};
use base::numeric::median;
use std::collections::BTreeMap;

/// (subject, condition, trial, contact index).
pub type StanceKey = (String, String, String, usize);

/// Distances per stance and per trial.
#[derive(Debug, Clone, Default)]
pub struct Outliers {
    /// Robust distance of each accepted stance that has one.
    pub stance: BTreeMap<StanceKey, f64>,
    /// Median distance of each trial's stances.
    pub trial: BTreeMap<(String, String, String), f64>,
    /// The flagging threshold.
    pub threshold: f64,
}

impl Outliers {
    /// The stance's distance, if it has one.
    pub fn distance(&self, r: &TrialRecord, index: usize) -> Option<f64> {
        self.stance
            .get(&(
                r.subject.clone(),
                r.condition.clone(),
                r.trial.clone(),
                index,
            ))
            .copied()
    }
    /// Whether the stance is flagged.
    pub fn is_outlier(&self, r: &TrialRecord, index: usize) -> bool {
        self.distance(r, index).is_some_and(|d| d > self.threshold)
    }
    /// Whether the trial is flagged (its median stance distance beyond the threshold).
    pub fn trial_is_outlier(&self, r: &TrialRecord) -> bool {
        self.trial
            .get(&(r.subject.clone(), r.condition.clone(), r.trial.clone()))
            .is_some_and(|d| *d > self.threshold)
    }
}

/// The robust distances of every accepted stance, per (condition, group).
pub fn find(
    records: &[TrialRecord],
    group_of: &dyn Fn(&str, &str) -> String,
    settings: &OutlierSettings,
) -> Outliers {
    // Per (condition, group): each accepted stance's 200 profile samples.
    type Pool = Vec<(StanceKey, Vec<f64>)>;
    let mut pools: BTreeMap<(String, String), Pool> = BTreeMap::new();
    for r in records {
        for s in r.accepted() {
            let Some(p) = s.profile.as_ref() else {
                continue;
            };
            let x: Vec<f64> = p
                .force_bw
                .iter()
                .chain(&p.leg_length_linit)
                .copied()
                .collect();
            pools
                .entry((r.condition.clone(), group_of(&r.condition, &r.subject)))
                .or_default()
                .push((
                    (
                        r.subject.clone(),
                        r.condition.clone(),
                        r.trial.clone(),
                        s.index,
                    ),
                    x,
                ));
        }
    }
    let mut out = Outliers {
        threshold: settings.threshold,
        ..Outliers::default()
    };
    for pool in pools.values() {
        if pool.len() < 5 {
            continue;
        }
        let m = pool[0].1.len();
        let centre: Vec<(f64, f64)> = (0..m)
            .map(|j| {
                let v: Vec<f64> = pool.iter().map(|(_, x)| x[j]).collect();
                (
                    median(&v).unwrap_or(0.0),
                    base::numeric::robust_sd(&v).unwrap_or(0.0),
                )
            })
            .collect();
        // A floor on the spread: where every stance agrees (touchdown leg length), a tiny MAD
        // would make rounding an outlier.
        let floor = 1e-3
            * median(&centre.iter().map(|c| c.1).collect::<Vec<_>>())
                .unwrap_or(0.0)
                .max(1e-6);
        for (key, x) in pool {
            let mut z: Vec<f64> = x
                .iter()
                .zip(&centre)
                .map(|(v, (med, s))| (v - med).abs() / s.max(floor))
                .collect();
            z.sort_by(f64::total_cmp);
            out.stance.insert(key.clone(), z[(z.len() - 1) * 9 / 10]);
        }
    }
    let mut per_trial: BTreeMap<(String, String, String), Vec<f64>> = BTreeMap::new();
    for ((s, c, t, _), d) in &out.stance {
        per_trial
            .entry((s.clone(), c.clone(), t.clone()))
            .or_default()
            .push(*d);
    }
    out.trial = per_trial
        .into_iter()
        .filter_map(|(k, v)| Some((k, median(&v)?)))
        .collect();
    out
}

/// With `exclude`, records each flagged stance in its trial's `excluded` (the report's own
/// list; the estimate's analysis stays as it was); returns how many.
pub fn apply(
    records: &mut [TrialRecord],
    outliers: &Outliers,
    settings: &OutlierSettings,
) -> usize {
    if settings.policy != OutlierPolicy::Exclude {
        return 0;
    }
    let mut n = 0;
    for r in records.iter_mut() {
        let flagged: Vec<(usize, f64)> = r
            .accepted()
            .filter_map(|s| {
                let k = (
                    r.subject.clone(),
                    r.condition.clone(),
                    r.trial.clone(),
                    s.index,
                );
                let d = *outliers.stance.get(&k)?;
                (d > outliers.threshold).then_some((s.index, d))
            })
            .collect();
        n += flagged.len();
        r.excluded.extend(flagged);
    }
    n
}
