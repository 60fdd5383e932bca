//! One comparison between conditions: the design from the curves, the statistic field, its
//! inference (random field theory or permutations), clusters, effect sizes and post hoc pairs.

use crate::clusters;
use crate::curves::CurveSet;
use crate::design::Design;
use crate::error::StatsError;
use crate::fwhm::fwhm;
use crate::permute;
use crate::rft::{self, Stat};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Which test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Test {
    /// Paired t of condition A − condition B over subjects with both.
    TtestPaired,
    /// One-way repeated-measures ANOVA (subjects the repeated factor; missing cells allowed).
    Anova1rm,
    /// Every curve regressed on its condition's value (the condition label read as a number).
    Regress,
}

impl Test {
    /// The name on the command line and in the JSON.
    pub fn name(self) -> &'static str {
        match self {
            Test::TtestPaired => "ttest_paired",
            Test::Anova1rm => "anova1rm",
            Test::Regress => "regress",
        }
    }
}

impl std::str::FromStr for Test {
    type Err = String;
    fn from_str(s: &str) -> Result<Test, String> {
        [Test::TtestPaired, Test::Anova1rm, Test::Regress]
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| format!("unknown test `{s}` (ttest_paired, anova1rm, regress)"))
    }
}

/// Which residuals the smoothness (FWHM) is estimated from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Smoothness {
    /// The fitted model's residuals (default).
    #[default]
    Model,
    /// As spm1d 0.4.55 does for `anova1rm` with one curve per subject and condition: the
    /// residuals of a least-squares fit on an intercept, the first condition's indicator and the
    /// first subject's (its "pseudo-residuals"), to reproduce spm1d's numbers; the other tests
    /// use the model's residuals, as spm1d does.
    Spm1d,
}

impl std::str::FromStr for Smoothness {
    type Err = String;
    fn from_str(s: &str) -> Result<Smoothness, String> {
        match s {
            "model" => Ok(Smoothness::Model),
            "spm1d" => Ok(Smoothness::Spm1d),
            other => Err(format!(
                "smoothness: expected \"model\" or \"spm1d\", found {other:?}"
            )),
        }
    }
}

/// How many relabellings a permutation test uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Permutations {
    /// Every distinct one (refused beyond [`permute::MAX_ENUMERATED`]).
    All,
    /// This many (every one instead when fewer exist), the data's own labelling first.
    Sample(u64),
}

/// Parametric or non-parametric inference.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Inference {
    /// Random field theory on the residuals' smoothness.
    Parametric,
    /// The permutation distribution of the field's maximum and of the largest cluster mass.
    Permutation {
        /// How many relabellings.
        permutations: Permutations,
        /// Seed of the sampled relabellings.
        seed: u64,
    },
}

/// What to compare.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The test.
    pub test: Test,
    /// Conditions to include (for the paired t: A then B); `None`: all (paired t: exactly two).
    pub conditions: Option<Vec<String>>,
    /// Type I error rate.
    pub alpha: f64,
    /// The inference.
    pub inference: Inference,
    /// Pairwise paired tests after an ANOVA (Šidák-corrected).
    pub post_hoc: bool,
    /// The regressor of each condition (regress); `None`: each label read as a number.
    pub x: Option<BTreeMap<String, f64>>,
    /// The residuals behind the FWHM.
    pub smoothness: Smoothness,
}

/// One cluster of the field beyond the critical threshold.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cluster {
    /// Fractional node (input numbering) where the field crosses z* going in.
    pub start_node: f64,
    /// Fractional node where it crosses z* going out.
    pub end_node: f64,
    /// +1 above z*, −1 below −z* (t fields).
    pub sign: f64,
    /// The cluster's extent in nodes.
    pub extent_nodes: f64,
    /// ∫ (|z| − z*) over the cluster (the permutation test's cluster metric).
    pub mass: f64,
    /// The probability of a cluster this large (extent under RFT, mass under permutations).
    pub p: f64,
}

/// Effect curves of a paired comparison (A − B).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Effect {
    /// Mean difference at each node.
    pub mean_difference: Vec<f64>,
    /// Cohen's d_z (mean difference / SD of the differences) at each node.
    pub cohen_d: Vec<f64>,
    /// Simultaneous band of the mean difference: mean ± z*·SD/√J (excludes 0 exactly where
    /// |t| > z*).
    pub band_lower: Vec<f64>,
    /// Upper edge of the band.
    pub band_upper: Vec<f64>,
}

/// A subject × condition cell without a curve.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct MissingCell {
    /// Subject.
    pub subject: String,
    /// Condition.
    pub condition: String,
}

/// The result of one comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Outcome {
    /// `ttest_paired`, `anova1rm` or `regress`.
    pub test: &'static str,
    /// `T` or `F`.
    pub stat: Stat,
    /// Conditions compared (paired: A, B).
    pub conditions: Vec<String>,
    /// Subjects contributing.
    pub subjects: Vec<String>,
    /// Curves used.
    pub observations: usize,
    /// Input node of the field's first value (nodes undefined in some curve are trimmed).
    pub first_node: usize,
    /// Nodes per curve in the input (node n lies at n / (input_nodes − 1) of the curve).
    pub input_nodes: usize,
    /// The statistic at each node.
    pub z: Vec<f64>,
    /// The critical threshold (two-tailed for t: |z| > z*).
    pub zstar: f64,
    /// Degrees of freedom `[effect, error]`.
    pub df: [f64; 2],
    /// Residual smoothness in nodes (always estimated; the threshold uses it only when
    /// parametric).
    pub fwhm: f64,
    /// Resel counts `[segments, (Q−1)/FWHM]`.
    pub resels: [f64; 2],
    /// Type I error rate.
    pub alpha: f64,
    /// Whether t was tested two-tailed.
    pub two_tailed: bool,
    /// Whether any node exceeds z*.
    pub h0reject: bool,
    /// The clusters beyond z*.
    pub clusters: Vec<Cluster>,
    /// Relabellings used (non-parametric only).
    pub permutations: Option<u64>,
    /// Whether every relabelling was used (non-parametric only).
    pub exact: Option<bool>,
    /// Cells of the subject × condition table without a curve.
    pub missing: Vec<MissingCell>,
    /// Regressor per condition (regress only).
    pub x: Option<BTreeMap<String, f64>>,
    /// Effect curves (paired t only).
    pub effect: Option<Effect>,
    /// Pairwise paired t tests after an ANOVA, each at the Šidák level 1 − (1 − α)^(1/m).
    pub post_hoc: Vec<Outcome>,
}

/// Runs one comparison on a set of curves.
pub fn compare(set: &CurveSet, what: &Comparison) -> Result<Outcome, StatsError> {
    let conditions = chosen_conditions(set, what)?;
    let cells = cells(set, &conditions);
    let (design, subjects, observations, x) = build(set, what, &conditions, &cells)?;
    let df = design.df();
    if df[1] < 1.0 {
        return Err(StatsError::Design(format!(
            "{} needs more curves: {observations} curves from {} subjects leave {} error degrees of freedom",
            what.test.name(), subjects.len(), df[1]
        )));
    }
    let q = design.nodes();
    let mut z = vec![0.0; q];
    design.field(&design.identity(), &mut z);
    if let Some(j) = z.iter().position(|v| !v.is_finite()) {
        return Err(StatsError::Design(format!(
            "node {}: the residuals have no variance there (the curves differ by the same amount, or are equal), so the statistic is undefined",
            j + set.first_node
        )));
    }
    let smooth = match (what.smoothness, what.test) {
        (Smoothness::Spm1d, Test::Anova1rm) => fwhm(&spm1d_pseudo_residuals(set, &cells)),
        _ => fwhm(&design.residuals()),
    };
    let stat = if design.is_t() { Stat::T } else { Stat::F };
    let two_tailed = design.is_t();
    let (zstar, clusters, permutations, exact) = match what.inference {
        Inference::Parametric => {
            let (zstar, clusters) = parametric(&z, stat, df, smooth, what.alpha, two_tailed);
            (zstar, clusters, None, None)
        }
        Inference::Permutation { permutations, seed } => {
            let (zstar, clusters, n, exact) =
                nonparametric(&design, &z, permutations, seed, what.alpha, two_tailed)?;
            (zstar, clusters, Some(n), Some(exact))
        }
    };
    let offset = set.first_node as f64;
    let clusters = clusters
        .into_iter()
        .map(|c| Cluster {
            start_node: c.start_node + offset,
            end_node: c.end_node + offset,
            ..c
        })
        .collect();
    let effect = match &design {
        Design::Paired { d, .. } => Some(effect(d, zstar)),
        _ => None,
    };
    let post_hoc = if what.post_hoc && what.test == Test::Anova1rm {
        post_hoc(set, what, &conditions)?
    } else {
        Vec::new()
    };
    Ok(Outcome {
        test: what.test.name(),
        stat,
        conditions: conditions.clone(),
        subjects,
        observations,
        first_node: set.first_node,
        input_nodes: set.input_nodes,
        h0reject: z.iter().any(|v| {
            if two_tailed {
                v.abs() > zstar
            } else {
                *v > zstar
            }
        }),
        z,
        zstar,
        df,
        fwhm: smooth,
        resels: rft::resels(q, smooth),
        alpha: what.alpha,
        two_tailed,
        clusters,
        permutations,
        exact,
        missing: missing(set, &conditions, &cells),
        x,
        effect,
        post_hoc,
    })
}

/// The conditions in the test, in order.
fn chosen_conditions(set: &CurveSet, what: &Comparison) -> Result<Vec<String>, StatsError> {
    let present = set.conditions();
    let chosen = match &what.conditions {
        Some(c) => {
            if let Some(absent) = c.iter().find(|c| !present.contains(c)) {
                return Err(StatsError::Design(format!(
                    "no curves in condition `{absent}` (conditions: {})",
                    present.join(", ")
                )));
            }
            c.clone()
        }
        // A regression uses the conditions that have a value when none are named.
        None => match (&what.x, what.test) {
            (Some(x), Test::Regress) => present.into_iter().filter(|c| x.contains_key(c)).collect(),
            _ => present,
        },
    };
    let wanted = match what.test {
        Test::TtestPaired => chosen.len() == 2,
        _ => chosen.len() >= 2,
    };
    if !wanted {
        return Err(StatsError::Design(match what.test {
            Test::TtestPaired => format!("ttest_paired compares two conditions, {} given ({}); name them with --conditions A,B", chosen.len(), chosen.join(", ")),
            _ => format!("{} needs at least two conditions, {} given", what.test.name(), chosen.len()),
        }));
    }
    Ok(chosen)
}

/// (subject, condition index) → curve index, for the chosen conditions.
fn cells(set: &CurveSet, conditions: &[String]) -> BTreeMap<(String, usize), usize> {
    set.curves
        .iter()
        .enumerate()
        .filter_map(|(i, c)| {
            conditions
                .iter()
                .position(|x| *x == c.condition)
                .map(|k| ((c.subject.clone(), k), i))
        })
        .collect()
}

/// Residuals of each curve after a least-squares fit on 1, [condition = the first] and
/// [subject = the first] (spm1d's pseudo-residuals of a one-observation RM-ANOVA).
fn spm1d_pseudo_residuals(
    set: &CurveSet,
    cells: &BTreeMap<(String, usize), usize>,
) -> Vec<Vec<f64>> {
    let first_subject = cells
        .keys()
        .next()
        .map(|(s, _)| s.clone())
        .unwrap_or_default();
    let rows: Vec<([f64; 3], &Vec<f64>)> = cells
        .iter()
        .map(|((s, k), &i)| {
            (
                [
                    1.0,
                    f64::from(u8::from(*k == 0)),
                    f64::from(u8::from(*s == first_subject)),
                ],
                &set.curves[i].values,
            )
        })
        .collect();
    let x = nalgebra::DMatrix::from_fn(rows.len(), 3, |i, j| rows[i].0[j]);
    let svd = x.clone().svd(true, true);
    let q = set.nodes();
    let mut res: Vec<Vec<f64>> = rows.iter().map(|(_, y)| y.to_vec()).collect();
    for j in 0..q {
        let y = nalgebra::DVector::from_iterator(rows.len(), rows.iter().map(|(_, v)| v[j]));
        if let Ok(beta) = svd.solve(&y, 1e-12) {
            let fit = &x * beta;
            for (r, f) in res.iter_mut().zip(fit.iter()) {
                r[j] -= f;
            }
        }
    }
    res
}

/// The subject × condition cells without a curve.
fn missing(
    set: &CurveSet,
    conditions: &[String],
    cells: &BTreeMap<(String, usize), usize>,
) -> Vec<MissingCell> {
    set.subjects()
        .iter()
        .flat_map(|s| {
            (0..conditions.len())
                .filter(|k| !cells.contains_key(&(s.clone(), *k)))
                .map(|k| MissingCell {
                    subject: s.clone(),
                    condition: conditions[k].clone(),
                })
                .collect::<Vec<_>>()
        })
        .collect()
}

type Built = (Design, Vec<String>, usize, Option<BTreeMap<String, f64>>);

/// The design of the test from the curves of the chosen conditions.
fn build(
    set: &CurveSet,
    what: &Comparison,
    conditions: &[String],
    cells: &BTreeMap<(String, usize), usize>,
) -> Result<Built, StatsError> {
    let curve = |i: usize| set.curves[i].values.clone();
    match what.test {
        Test::TtestPaired => {
            let subjects: Vec<String> = set
                .subjects()
                .into_iter()
                .filter(|s| {
                    cells.contains_key(&(s.clone(), 0)) && cells.contains_key(&(s.clone(), 1))
                })
                .collect();
            let a: Vec<Vec<f64>> = subjects
                .iter()
                .map(|s| curve(cells[&(s.clone(), 0)]))
                .collect();
            let b: Vec<Vec<f64>> = subjects
                .iter()
                .map(|s| curve(cells[&(s.clone(), 1)]))
                .collect();
            let n = subjects.len() * 2;
            Ok((Design::paired(&a, &b), subjects, n, None))
        }
        Test::Anova1rm => {
            let mut y = Vec::new();
            let mut condition = Vec::new();
            let mut blocks = Vec::new();
            let mut subjects = Vec::new();
            for s in set.subjects() {
                let start = y.len();
                for k in 0..conditions.len() {
                    if let Some(&i) = cells.get(&(s.clone(), k)) {
                        y.push(curve(i));
                        condition.push(k);
                    }
                }
                if y.len() > start {
                    blocks.push(start..y.len());
                    subjects.push(s);
                }
            }
            let n = y.len();
            let design = Design::anova(&y, condition, blocks, conditions.len()).ok_or_else(|| {
                StatsError::Design("the conditions are not linked through subjects (no subject has curves in both of two groups of conditions)".into())
            })?;
            Ok((design, subjects, n, None))
        }
        Test::Regress => {
            let mut x_of = BTreeMap::new();
            for c in conditions {
                let given = what
                    .x
                    .as_ref()
                    .map_or_else(|| c.parse().ok(), |x| x.get(c).copied());
                let v: f64 = given.filter(|v: &f64| v.is_finite()).ok_or_else(|| {
                    StatsError::Design(format!("regress needs a value for each condition; condition `{c}` names none (choose conditions with --conditions)"))
                })?;
                x_of.insert(c.clone(), v);
            }
            let (y, x): (Vec<Vec<f64>>, Vec<f64>) = cells
                .iter()
                .map(|((_, k), &i)| (curve(i), x_of[&conditions[*k]]))
                .unzip();
            let mut subjects: Vec<String> = cells.keys().map(|(s, _)| s.clone()).collect();
            subjects.dedup();
            let n = y.len();
            Ok((Design::regress(&y, &x), subjects, n, Some(x_of)))
        }
    }
}

/// RFT threshold and clusters (cluster p from its extent; doubled for two tails).
fn parametric(
    z: &[f64],
    stat: Stat,
    df: [f64; 2],
    smooth: f64,
    alpha: f64,
    two_tailed: bool,
) -> (f64, Vec<Cluster>) {
    let q = z.len();
    let tail_alpha = if two_tailed { alpha / 2.0 } else { alpha };
    let zstar = rft::critical(stat, tail_alpha, df, q, smooth);
    let clusters = clusters::find(z, zstar, two_tailed)
        .into_iter()
        .map(|r| {
            let extent = r.end - r.start;
            let p = rft::p_cluster(stat, extent, zstar, df, q, smooth);
            Cluster {
                start_node: r.start,
                end_node: r.end,
                sign: r.sign,
                extent_nodes: extent,
                mass: r.mass,
                p: if two_tailed { (2.0 * p).min(1.0) } else { p },
            }
        })
        .collect();
    (zstar, clusters)
}

/// Permutation threshold and clusters: z* the (1 − α) quantile (linear between order
/// statistics) of the relabellings' maxima (of |t| for t), cluster p the fraction of
/// relabellings whose largest cluster mass at z* is at least the cluster's own.
fn nonparametric(
    design: &Design,
    z: &[f64],
    permutations: Permutations,
    seed: u64,
    alpha: f64,
    two_tailed: bool,
) -> Result<(f64, Vec<Cluster>, u64, bool), StatsError> {
    let exist = permute::count(design);
    let (n, enumerate) = match permutations {
        Permutations::All if exist > permute::MAX_ENUMERATED => {
            return Err(StatsError::TooManyPermutations {
                count: exist,
                limit: permute::MAX_ENUMERATED,
            })
        }
        Permutations::All => (exist, true),
        Permutations::Sample(n) if n > permute::MAX_ENUMERATED => {
            return Err(StatsError::Design(format!(
                "{n} permutations asked for, more than the {} a test draws",
                permute::MAX_ENUMERATED
            )))
        }
        Permutations::Sample(n) if n >= exist => (exist, true),
        Permutations::Sample(n) => (n.max(1), false),
    };
    let q = z.len();
    let field = |i: u64| {
        let mut f = vec![0.0; q];
        design.field(&permute::nth(design, i, enumerate, seed), &mut f);
        f
    };
    let peak = |f: &[f64]| {
        f.iter()
            .map(|v| if two_tailed { v.abs() } else { *v })
            .fold(f64::NEG_INFINITY, f64::max)
    };
    // The fields are kept between the two passes when they fit in KEPT_VALUES, else made again.
    let kept: Option<Vec<Vec<f64>>> = (n.saturating_mul(q as u64) <= KEPT_VALUES)
        .then(|| (0..n).into_par_iter().map(field).collect());
    let mut maxima: Vec<f64> = match &kept {
        Some(fields) => fields.par_iter().map(|f| peak(f)).collect(),
        None => (0..n).into_par_iter().map(|i| peak(&field(i))).collect(),
    };
    maxima.sort_by(f64::total_cmp);
    let zstar = quantile(&maxima, 1.0 - alpha);
    let mass = |f: &[f64]| clusters::max_mass(f, zstar, two_tailed);
    let masses: Vec<f64> = match &kept {
        Some(fields) => fields.par_iter().map(|f| mass(f)).collect(),
        None => (0..n).into_par_iter().map(|i| mass(&field(i))).collect(),
    };
    let clusters = clusters::find(z, zstar, two_tailed)
        .into_iter()
        .map(|r| {
            let beyond = masses
                .iter()
                .filter(|m| **m >= r.mass * (1.0 - 1e-12))
                .count();
            Cluster {
                start_node: r.start,
                end_node: r.end,
                sign: r.sign,
                extent_nodes: r.end - r.start,
                mass: r.mass,
                p: beyond as f64 / n as f64,
            }
        })
        .collect();
    Ok((zstar, clusters, n, enumerate))
}

/// Most field values a permutation test keeps between its two passes (16 M: 128 MB).
const KEPT_VALUES: u64 = 16 << 20;

/// The `p` quantile of sorted values, linear between order statistics at (n − 1)·p.
fn quantile(sorted: &[f64], p: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// Mean difference, d_z and the simultaneous band at z*.
fn effect(d: &[Vec<f64>], zstar: f64) -> Effect {
    let n = d.len() as f64;
    let q = d.first().map_or(0, Vec::len);
    let mean: Vec<f64> = (0..q)
        .map(|j| d.iter().map(|r| r[j]).sum::<f64>() / n)
        .collect();
    let sd: Vec<f64> = (0..q)
        .map(|j| (d.iter().map(|r| (r[j] - mean[j]).powi(2)).sum::<f64>() / (n - 1.0)).sqrt())
        .collect();
    let half: Vec<f64> = sd.iter().map(|s| zstar * s / n.sqrt()).collect();
    Effect {
        cohen_d: mean.iter().zip(&sd).map(|(m, s)| m / s).collect(),
        band_lower: mean.iter().zip(&half).map(|(m, h)| m - h).collect(),
        band_upper: mean.iter().zip(&half).map(|(m, h)| m + h).collect(),
        mean_difference: mean,
    }
}

/// Paired t tests between every pair of the ANOVA's conditions at the Šidák level.
fn post_hoc(
    set: &CurveSet,
    what: &Comparison,
    conditions: &[String],
) -> Result<Vec<Outcome>, StatsError> {
    let pairs: Vec<(usize, usize)> = (0..conditions.len())
        .flat_map(|a| (a + 1..conditions.len()).map(move |b| (a, b)))
        .collect();
    let alpha = 1.0 - (1.0 - what.alpha).powf(1.0 / pairs.len() as f64);
    pairs
        .iter()
        .map(|&(a, b)| {
            let pair = Comparison {
                test: Test::TtestPaired,
                conditions: Some(vec![conditions[b].clone(), conditions[a].clone()]),
                alpha,
                inference: what.inference,
                post_hoc: false,
                x: None,
                smoothness: what.smoothness,
            };
            compare(set, &pair)
        })
        .collect()
}
