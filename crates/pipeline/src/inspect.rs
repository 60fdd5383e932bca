//! The content of `legspring inspect --json`: what a recording holds and its calibration, as
//! one JSON value (the CLI prints it; the Python package returns it as a dict).

use ingest::describe::Inspection;

/// The CoM and calibration checks of an inspection's calibrated trial (docs/method.md §8).
pub struct Checks {
    /// The checks: all of them when the trial's stances could be analysed, else the
    /// calibration's (both body weights, the plate's reading in flight) and the flight test
    /// over the flights the force shows ([`ingest::flights`]).
    pub diagnostics: estimate::trace::Diagnostics,
    /// Why the stance test is missing, when the analysis failed (a jump has no accepted
    /// stance).
    pub missing: Option<String>,
}

/// The [`Checks`] of an inspection's calibrated trial, with its stances analysed with
/// `settings`; `None` when the trial was not calibrated or has no kinematics (a force-only
/// trial without `ingest.com = "force"` has no CoM to check).
pub fn diagnostics(
    inspection: &Inspection,
    settings: &estimate::EstimateSettings,
) -> Option<Checks> {
    let trial = inspection.calibration.as_ref().ok()?;
    trial.kinematics.as_ref()?;
    Some(match estimate::analyse(trial, settings) {
        Ok(a) => Checks {
            diagnostics: a.diagnostics(),
            missing: None,
        },
        // No analysed stance (a jump, a run): the flight test on the flights the force shows.
        Err(e) => Checks {
            diagnostics: estimate::trace::Diagnostics::of(
                &estimate::trace::trace(trial, &ingest::flights(trial), 2),
                trial.body_weight_n,
            ),
            missing: Some(e.to_string()),
        },
    })
}

/// An inspection's warnings: the recording's, the calibration's and the notes, each once (the
/// calibration reads the files again, and meets the same things).
pub fn warnings(inspection: &Inspection) -> Vec<&String> {
    let mut out: Vec<&String> = Vec::new();
    let calibration = inspection.calibration.as_ref().ok();
    for w in inspection
        .description
        .warnings
        .iter()
        .chain(calibration.map(|t| t.warnings.as_slice()).unwrap_or(&[]))
        .chain(inspection.notes.iter())
    {
        if !out.contains(&w) {
            out.push(w);
        }
    }
    out
}

/// The `inspect --json` value of an inspection; `checks` are [`diagnostics`] of its calibrated
/// trial.
pub fn inspect_json(inspection: &Inspection, checks: Option<&Checks>) -> serde_json::Value {
    let Inspection {
        description,
        calibration,
        ..
    } = inspection;
    let trial = calibration.as_ref().ok();
    let k = trial.and_then(|t| t.kinematics.as_ref());
    let plates: Vec<serde_json::Value> = description
        .plates
        .iter()
        .map(|p| serde_json::json!({"name": p.name, "type": p.kind, "rate_hz": p.rate_hz, "origin_m": p.origin_m}))
        .collect();
    let calibration_json = trial.map(|t| {
        serde_json::json!({
            "body_weight_n": t.body_weight_n,
            "body_mass_kg": t.body_mass_kg,
            "l_init_m": k.map(|k| k.l_init_m),
            "l_init_source": k.map(|k| k.l_init_source),
            "quiet_standing_s": t.quiet.map(|q| [q.start_s, q.end_s]),
            "body_weight_source": t.body_weight_source,
            "plate_offset": t.offset,
            "plates_used": t.plates_used.iter().map(|i| i + 1).collect::<Vec<_>>(),
            "first_jump": ingest::first_jump(t),
        })
    });
    let warnings = warnings(inspection);
    let first_plate = description.plates.first();
    let json = serde_json::json!({
        "force_file": description.source,
        "marker_file": trial.and_then(|t| t.markers_path.clone()),
        "force_rate_hz": first_plate.map(|p| p.rate_hz),
        "marker_rate_hz": description.points.as_ref().map(|p| p.rate_hz),
        "duration_s": first_plate.map(|p| p.samples as f64 / p.rate_hz),
        "markers": description.points.as_ref().map(|p| p.markers.iter().map(|m| m.label.clone()).collect::<Vec<_>>()).unwrap_or_default(),
        "gaps_filled": k.map(|k| k.filled_gaps.clone()).unwrap_or_default(),
        "gaps_masked": k.map(|k| k.masked_gaps.clone()).unwrap_or_default(),
        "plates": plates,
        "plates_used": trial.map(|t| t.plates_used.iter().map(|i| i + 1).collect::<Vec<_>>()),
        "body_weight_n": trial.map(|t| t.body_weight_n),
        "body_mass_kg": trial.map(|t| t.body_mass_kg),
        "l_init_m": k.map(|k| k.l_init_m),
        "l_init_source": k.map(|k| k.l_init_source),
        "quiet_standing_s": trial.and_then(|t| t.quiet.map(|q| [q.start_s, q.end_s])),
        "body_weight_source": trial.map(|t| t.body_weight_source),
        "marker_set": description.points.as_ref().map(|p| p.marker_set.clone()),
        "plate_offset": trial.map(|t| t.offset.clone()),
        "events": description.events,
        "warnings": warnings,
        "recording": description,
        "calibration": calibration_json,
        "calibration_unavailable": calibration.as_ref().err(),
        "diagnostics": checks.map(|c| &c.diagnostics),
        "diagnostics_unavailable": checks.and_then(|c| c.missing.as_ref()),
    });
    json
}
