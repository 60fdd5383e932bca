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
                    let y = ingest::numeric::mean(&means).map_or(f64::NAN, |v| v / 1000.0);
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
        y_label: "k (kN/m), mean over subjects".into(),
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
                tr { td { (m.column()) } td { (format!("{:?}", m.needs()).to_lowercase()) } td style="text-align:left" { (m.assumes()) } td style="text-align:left" { (m.cites()) } }
            }
        }
    }
}
