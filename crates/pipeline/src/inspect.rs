//! The content of `legspring inspect`: what a recording holds, its calibration and its checks,
//! as one JSON value (`--json`; the Python package returns it as a dict) or as text (the CLI
//! prints either).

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
    settings: &base::Valid<estimate::EstimateSettings>,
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

/// Appends one formatted line to `out`.
macro_rules! line {
    ($out:expr, $($arg:tt)*) => {{
        use std::fmt::Write as _;
        let _ = writeln!($out, $($arg)*);
    }};
}

/// The content of `legspring inspect` as text: the recording, its calibration (or why there is
/// none), its checks and the warnings, a line each.
pub fn inspect_text(inspection: &Inspection, checks: Option<&Checks>) -> String {
    let mut out = String::new();
    describe_text(&mut out, &inspection.description);
    match &inspection.calibration {
        Ok(t) => calibration_text(&mut out, t),
        Err(why) => line!(out, "calibration     not possible: {why}"),
    }
    if let Some(c) = checks {
        diagnostics_text(&mut out, &c.diagnostics);
        if let Some(why) = &c.missing {
            line!(out, "                (stances not analysed: {why})");
        }
    }
    for w in warnings(inspection) {
        line!(out, "warning         {w}");
    }
    out
}

/// `inspect`'s text: what the recording holds.
fn describe_text(out: &mut String, d: &ingest::describe::Description) {
    line!(out, "file            {}", d.source.display());
    for (i, p) in d.plates.iter().enumerate() {
        line!(out,
            "plate {}         {} [{}] {} Hz, {} samples ({:.3} s), sensor origin {:?} m, mean Fz {:.1} N",
            i + 1,
            p.name,
            p.kind,
            p.rate_hz,
            p.samples,
            p.samples as f64 / p.rate_hz,
            p.origin_m,
            p.mean_vertical_force_n
        );
    }
    if d.plates.is_empty() {
        line!(out, "plates          none");
    }
    match &d.points {
        Some(p) => {
            line!(
                out,
                "points          {} at {} Hz, {} frames ({:.3} s), stored in {}",
                p.markers.len(),
                p.rate_hz,
                p.frames,
                p.duration_s,
                if p.unit.is_empty() {
                    "(unit not given)"
                } else {
                    &p.unit
                }
            );
            for m in &p.markers {
                line!(
                    out,
                    "                {:<12} {:5.1} % valid, {} gaps (longest {} frames)",
                    m.label,
                    100.0 * m.valid_fraction,
                    m.gaps,
                    m.longest_gap_frames
                );
            }
            match &p.marker_set.preset {
                Some(name) => line!(out, "marker set      fits `{name}` (--set ingest.marker_set={name})"),
                None => line!(out,
                    "marker set      no built-in set fits; the closest lacks {} (write [ingest.marker_map], see README)",
                    p.marker_set.unserved.join("; ")
                ),
            }
        }
        None => line!(out, "points          none"),
    }
    if !d.analog.is_empty() {
        line!(
            out,
            "analog          {} channels at {} Hz: {}",
            d.analog.len(),
            d.analog[0].rate_hz,
            d.analog
                .iter()
                .map(|c| format!("{} [{}]", c.label, c.unit))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    for e in &d.events {
        line!(
            out,
            "event           {:.3} s  {} {}",
            e.time_s,
            e.label,
            e.context
        );
    }
}

/// `inspect`'s text: the calibration.
fn calibration_text(out: &mut String, trial: &ingest::Trial) {
    let k = trial.kinematics.as_ref();
    line!(
        out,
        "plate offset    residual in flight {:.2} N over {} samples{}",
        trial.offset.residual_n[2],
        trial.offset.flight_samples,
        if trial.offset.subtracted {
            ", subtracted"
        } else {
            ", not subtracted"
        }
    );
    match trial.quiet {
        Some(q) => line!(out, "quiet standing  {:.2}–{:.2} s", q.start_s, q.end_s),
        None => line!(out, "quiet standing  none"),
    }
    line!(
        out,
        "body weight     {:.1} N, mass {:.2} kg (from {})",
        trial.body_weight_n,
        trial.body_mass_kg,
        trial.body_weight_source.name()
    );
    if let Some(j) = ingest::first_jump(trial) {
        line!(out,
            "first jump      take-off {:.3} s at {:.3} m/s: {:.1} cm from the take-off velocity, {:.1} cm from the flight time ({:.3} s)",
            j.takeoff_s,
            j.takeoff_velocity_m_s,
            1e2 * j.height_from_velocity_m,
            1e2 * j.height_from_flight_time_m,
            j.touchdown_s - j.takeoff_s
        );
    }
    match k {
        Some(k) => {
            line!(
                out,
                "marker rate     {} Hz (linearly interpolated to the force rate)",
                k.marker_rate_hz
            );
            line!(out, "gaps filled     {}", k.filled_gaps.len());
            for g in &k.filled_gaps {
                line!(
                    out,
                    "                {} frames {}..{}",
                    g.marker,
                    g.first_frame,
                    g.first_frame + g.frames - 1
                );
            }
            if !k.masked_gaps.is_empty() {
                line!(out, "gaps masked     {}", k.masked_gaps.len());
            }
            line!(
                out,
                "l_init          {:.4} m (from {})",
                k.l_init_m,
                k.l_init_source.name()
            );
        }
        None => line!(
            out,
            "kinematics      none (force-only: no CoM, leg length or l_init)"
        ),
    }
}

/// `inspect`'s text: the CoM and calibration checks (docs/method.md §8).
fn diagnostics_text(out: &mut String, d: &estimate::trace::Diagnostics) {
    line!(
        out,
        "CoM             {}",
        d.com_source.map_or("none", |c| c.name())
    );
    if let Some(bw) = d.body_weight_fit_n {
        line!(
            out,
            "body weight fit {bw:.1} N from the force-integrated CoM ({:+.2} % of {:.1} N from {})",
            100.0 * (bw / d.body_weight_n - 1.0),
            d.body_weight_n,
            d.body_weight_source.name()
        );
    }
    match (d.flight_test_g, d.flight_test_se_g) {
        (Some(f), se) => line!(out,
            "flight test     marker CoM accelerates at {f:.4}{} g in flight ({} flights; 1 = ballistic)",
            se.map(|se| format!(" ± {se:.4}")).unwrap_or_default(),
            d.flight_test_flights
        ),
        (None, _) => line!(out, "flight test     none (no marker CoM or no flights)"),
    }
    match d.stance_residual_m {
        Some(r) => line!(out,
            "stance test     marker CoM strays {:.2} mm from the force's double integral ({} stances)",
            1e3 * r,
            d.stance_residual_stances
        ),
        None => line!(out, "stance test     none (no marker CoM or no stances between flights)"),
    }
}
