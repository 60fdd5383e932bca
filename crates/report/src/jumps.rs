//! Jumps: trials that are a countermovement, squat or drop jump rather than hopping
//! (`estimate::JumpKind`) fail the leg-spring analysis, named as what they are; their metrics
//! go into the `jumps` table (written when a run has one) and the index's "Jumps" section.

use estimate::JumpMetrics;
use maud::{html, Markup};
use polars::prelude::*;

/// The table's name (`jumps.csv`, `jumps.parquet`).
pub const TABLE: &str = "jumps";

/// A trial that failed, as the report shows it: its id, why, and its metrics if it is a jump.
#[derive(Debug, Clone)]
pub struct FailedTrial {
    /// subject/condition/trial.
    pub trial: String,
    /// The file and the error.
    pub reason: String,
    /// The jump's metrics, when the trial is a jump.
    pub jump: Option<JumpMetrics>,
}

/// The jumps among the failed trials.
fn jumps(failed: &[FailedTrial]) -> impl Iterator<Item = (&str, &JumpMetrics)> {
    failed
        .iter()
        .filter_map(|f| f.jump.as_ref().map(|j| (f.trial.as_str(), j)))
}

/// The jumps table, one row per jump trial (`None` when there is none): the metrics of
/// [`JumpMetrics`] in SI units, empty where a jump does not have one.
pub fn table(failed: &[FailedTrial]) -> PolarsResult<Option<DataFrame>> {
    let rows: Vec<(&str, &JumpMetrics)> = jumps(failed).collect();
    if rows.is_empty() {
        return Ok(None);
    }
    let num = |name: &str, f: fn(&JumpMetrics) -> Option<f64>| {
        Column::new(
            name.into(),
            rows.iter().map(|(_, j)| f(j)).collect::<Vec<Option<f64>>>(),
        )
    };
    let columns = vec![
        Column::new(
            "trial".into(),
            rows.iter().map(|(t, _)| t.to_string()).collect::<Vec<_>>(),
        ),
        Column::new(
            "jump".into(),
            rows.iter()
                .map(|(_, j)| j.kind.to_string())
                .collect::<Vec<_>>(),
        ),
        num("takeoff_s", |j| j.takeoff_s),
        num("landing_s", |j| j.landing_s),
        num("flight_time_s", |j| j.flight_time_s),
        num("jump_height_flight_time_m", |j| j.height_flight_time_m),
        num("takeoff_velocity_m_per_s", |j| j.takeoff_velocity_m_per_s),
        num("jump_height_velocity_m", |j| j.height_velocity_m),
        num("contact_time_s", |j| j.contact_time_s),
        num("reactive_strength_index_m_per_s", |j| {
            j.reactive_strength_index_m_per_s
        }),
        num("drop_height_m", |j| j.drop_height_m),
        num("event_takeoff_s", |j| j.event_takeoff_s),
        num("event_landing_s", |j| j.event_landing_s),
        num("jump_height_events_m", |j| j.height_events_m),
    ];
    DataFrame::new(rows.len(), columns).map(Some)
}

/// The index's "Jumps" section (empty without a jump): one row per jump trial.
pub fn section(failed: &[FailedTrial]) -> Markup {
    let rows: Vec<(&str, &JumpMetrics)> = jumps(failed).collect();
    let cm = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{:.1}", 100.0 * v));
    let plain =
        |v: Option<f64>, digits: usize| v.map_or("–".to_string(), |v| format!("{v:.digits$}"));
    html! {
        @if !rows.is_empty() {
            h2 { "Jumps" }
            p { "These trials are jumps, not hopping: the leg-spring analysis needs hopping, so they are listed as failed, with their metrics here and in the jumps table (heights from the flight time g·T²/8, from the take-off velocity after quiet standing, and from the recording's own take-off and landing events where it has them)." }
            table class="qc" {
                tr {
                    th { "trial" } th { "jump" } th { "height, flight time (cm)" }
                    th { "height, take-off velocity (cm)" } th { "height, events (cm)" }
                    th { "contact (s)" } th { "RSI (m/s)" } th { "drop height (cm)" }
                }
                @for (trial, j) in &rows {
                    tr {
                        td { (trial) } td { (j.kind.to_string()) }
                        td { (cm(j.height_flight_time_m)) } td { (cm(j.height_velocity_m)) }
                        td { (cm(j.height_events_m)) } td { (plain(j.contact_time_s, 3)) }
                        td { (plain(j.reactive_strength_index_m_per_s, 2)) }
                        td { (cm(j.drop_height_m)) }
                    }
                }
            }
        }
    }
}
