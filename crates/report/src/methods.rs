//! Stiffness by method and condition (docs/method.md §6b): the figure of every registered
//! method's mean over subjects per condition, so the between-condition effect stands beside the
//! between-method spread, and the index's table of what each method is.

use crate::conditions::order_key;
use crate::figures::{Curve, FigureKind, FigureSpec};
use crate::means::SubjectSummary;
use crate::tables::METRICS;
use estimate::stiffness::METHODS;
use maud::{html, Markup};
use std::collections::BTreeMap;

/// Methods drawn: `sine_wave` is Dalleau's formula written otherwise (the same numbers).
fn drawn() -> impl Iterator<Item = &'static dyn estimate::stiffness::StiffnessMethod> {
    METHODS.iter().copied().filter(|m| m.name() != "sine_wave")
}

/// The figure: x the condition's frequency (named, else measured), y each method's mean over
/// the subjects' means, kN/m; `None` without a condition that has a frequency.
pub fn figure(
    summaries: &[SubjectSummary],
    measured: &BTreeMap<String, f64>,
) -> Option<FigureSpec> {
    let frequency =
        |c: &str| crate::conditions::frequency_hz(c).or_else(|| measured.get(c).copied());
    let mut conditions: Vec<&str> = summaries
        .iter()
        .map(|s| s.condition.as_str())
        .filter(|c| frequency(c).is_some())
        .collect();
    conditions.sort_by_key(|c| order_key(c, measured));
    conditions.dedup();
    if conditions.is_empty() {
        return None;
    }
    let curves = drawn()
        .enumerate()
        .map(|(colour, m)| {
            let k = METRICS
                .iter()
                .position(|(n, _)| *n == m.column())
                .unwrap_or(usize::MAX);
            let points = conditions
                .iter()
                .map(|c| {
                    let means: Vec<f64> = summaries
                        .iter()
                        .filter(|s| s.condition == *c)
                        .filter_map(|s| s.metrics.get(k).and_then(|v| v.0))
                        .collect();
                    let y = base::numeric::mean(&means).map_or(f64::NAN, |v| v / 1000.0);
                    (frequency(c).unwrap_or(f64::NAN), y, None)
                })
                .collect();
            let label = if m.name() == "dalleau" {
                "dalleau = sine_wave".to_string()
            } else {
                m.name().to_string()
            };
            Curve {
                label,
                points,
                note: m.cites().to_string(),
                colour,
            }
        })
        .collect();
    Some(FigureSpec {
        stem: "stiffness_by_method".into(),
        title: "Stiffness by method and condition".into(),
        x_label: "hopping frequency (Hz)".into(),
        y_label: "mean k over subjects (kN/m)".into(),
        curves,
        kind: FigureKind::ByFrequency,
    })
}

/// The index's table: each method's column, equation source, inputs and assumption.
pub fn table() -> Markup {
    html! {
        table {
            tr { th { "column (N/m)" } th { "needs" } th { "assumes" } th { "source" } }
            @for m in METHODS.iter() {
                tr { td { (m.column()) } td { (format!("{:?}", m.needs()).to_lowercase()) } td { (m.assumes()) } td { (m.cites()) } }
            }
        }
    }
}

/// With `estimate.profile_methods = "all"`: one figure per condition of K(t) by each spring
/// method (mean ± SD over the subjects' means, as the condition figures), the method in use
/// first; none when the stances keep only the method in use's profile.
pub fn spring_method_figures(
    records: &[crate::TrialRecord],
    settings: &crate::ReportSettings,
    measured: &BTreeMap<String, f64>,
) -> Vec<FigureSpec> {
    use estimate::{StanceAnalysis, StanceProfile};
    let k = crate::tables::QUANTITIES
        .iter()
        .position(|q| q.0 == "stiffness_dimless")
        .unwrap_or(0);
    // condition → subject → accepted stances.
    let mut by: BTreeMap<&str, BTreeMap<&str, Vec<&StanceAnalysis>>> = BTreeMap::new();
    for r in records {
        for s in r
            .analysis
            .stances
            .iter()
            .filter(|s| s.profile.is_some() && !s.other_profiles.is_empty())
        {
            by.entry(r.condition.as_str())
                .or_default()
                .entry(r.subject.as_str())
                .or_default()
                .push(s);
        }
    }
    let mut conditions: Vec<&str> = by.keys().copied().collect();
    conditions.sort_by_key(|c| order_key(c, measured));
    conditions
        .into_iter()
        .map(|c| {
            let subjects = &by[c];
            fn profile_of(s: &StanceAnalysis, slot: usize) -> Option<&StanceProfile> {
                if slot == 0 {
                    s.profile.as_ref()
                } else {
                    s.other_profiles.get(slot - 1)
                }
            }
            let slots = 1 + subjects
                .values()
                .flatten()
                .map(|s| s.other_profiles.len())
                .max()
                .unwrap_or(0);
            let curves = (0..slots)
                .filter_map(|slot| {
                    let method = subjects
                        .values()
                        .flatten()
                        .find_map(|s| profile_of(s, slot))?
                        .method;
                    let points = (0..100)
                        .map(|j| {
                            let means: Vec<f64> = subjects
                                .values()
                                .filter_map(|st| {
                                    crate::means::subject_mean(
                                        st.iter().filter_map(|s| profile_of(s, slot)),
                                        k,
                                        j,
                                        settings,
                                    )
                                })
                                .collect();
                            let (m, sd) = base::numeric::mean_sd(&means);
                            (crate::tables::pct(j), m.unwrap_or(f64::NAN), sd)
                        })
                        .collect();
                    let label = if slot == 0 {
                        format!("{} (in use)", method.name())
                    } else {
                        method.name().to_string()
                    };
                    Some(Curve {
                        label,
                        points,
                        note: format!("{} subjects", subjects.len()),
                        colour: slot,
                    })
                })
                .collect();
            FigureSpec {
                stem: format!("k_by_spring_method_{}", base::fsio::safe_stem(c)),
                title: format!(
                    "K(t) by spring method, {}",
                    crate::conditions::legend_label(c)
                ),
                x_label: "stance time (% of contact)".into(),
                y_label: "K (m g / l_init)".into(),
                curves,
                kind: FigureKind::OverStance,
            }
        })
        .collect()
}
