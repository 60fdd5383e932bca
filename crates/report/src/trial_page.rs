//! A page per trial (`trials/<subject>_<condition>_<trial>.html`): the vertical force over the
//! whole recording with each contact shaded (kept, or rejected with its reason written on it),
//! the quiet-standing window and the plate offset seen in flight; the leg length over time with
//! marker gaps; the trial's stance profiles overlaid, outliers highlighted; and a calibration
//! table. Static and offline: inline SVG, no script, no network.

use crate::model::TrialRecord;
use crate::outliers::Outliers;
use crate::write::WriteError;
use ingest::{BodyWeightSource, ComSource, LInitSource};
use maud::{html, PreEscaped, DOCTYPE};
use plotters::prelude::*;
use rayon::prelude::*;
use std::path::Path;

/// The page's file name (relative to `trials/`).
pub fn file_name(r: &TrialRecord) -> String {
    format!("{}.html", r.id().file_stem())
}

const KEPT: RGBColor = RGBColor(0, 158, 115);
const REJECTED: RGBColor = RGBColor(213, 94, 0);
const LINE: RGBColor = RGBColor(0, 114, 178);
const QUIET: RGBColor = RGBColor(120, 120, 120);

fn span(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-6);
    (lo - pad, hi + pad)
}

/// The vertical force over the recording, contacts shaded and labelled.
fn force_figure(r: &TrialRecord) -> Result<String, String> {
    let a = &r.analysis;
    let tr = &a.trace;
    crate::figures::render_svg((1200, 360), |root| {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (x0, x1) = span(tr.force_time_s.iter().copied());
        let (y0, y1) = span(tr.force_n.iter().copied());
        let y1 = y1 + 0.12 * (y1 - y0);
        let mut chart = crate::figures::styled_chart(
            &root,
            ("Vertical force over the recording", 18),
            (x0, x1),
            (y0, y1),
            ("time (s)", "vertical GRF (N)"),
            crate::figures::PAGE_TEXT_PX,
            crate::figures::Grid::Labelled,
        )?;
        let band = |a: f64, b: f64, c: RGBColor, alpha: f64| {
            Rectangle::new([(a, y0), (b, y1)], c.mix(alpha).filled())
        };
        if let Some([qa, qb]) = tr.quiet_s {
            chart
                .draw_series(std::iter::once(band(qa, qb, QUIET, 0.15)))
                .map_err(|e| e.to_string())?;
        }
        for s in &a.stances {
            let left_out = r.left_out(s);
            let colour = if left_out.is_some() { REJECTED } else { KEPT };
            chart
                .draw_series(std::iter::once(band(
                    s.touchdown_s,
                    s.takeoff_s,
                    colour,
                    0.18,
                )))
                .map_err(|e| e.to_string())?;
            if let Some(why) = left_out {
                chart
                    .draw_series(std::iter::once(Text::new(
                        why.name().to_string(),
                        (s.touchdown_s, y1 - 0.02 * (y1 - y0)),
                        ("sans-serif", 12).into_font().color(&REJECTED),
                    )))
                    .map_err(|e| e.to_string())?;
            }
        }
        chart
            .draw_series(LineSeries::new(
                tr.force_time_s
                    .iter()
                    .copied()
                    .zip(tr.force_n.iter().copied()),
                LINE.stroke_width(1),
            ))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(std::iter::once(Text::new(
                format!(
                    "{}; plate reads {:.2} N in flight ({} samples, {})",
                    match tr.quiet_s {
                        Some([qa, qb]) => format!("quiet standing {qa:.2}–{qb:.2} s"),
                        None => "no quiet standing".to_string(),
                    },
                    tr.plate_offset_flight_n,
                    tr.flight_samples,
                    if tr.offset_subtracted {
                        "subtracted"
                    } else {
                        "left"
                    }
                ),
                (x0 + 0.01 * (x1 - x0), y1 - 0.09 * (y1 - y0)),
                ("sans-serif", 13).into_font().color(&QUIET),
            )))
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())
    })
}

/// The leg length over the recording, marker gaps shaded (filled: light, masked: dark).
fn leg_figure(r: &TrialRecord) -> Result<String, String> {
    let tr = &r.analysis.trace;
    crate::figures::render_svg((1200, 300), |root| {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (x0, x1) = span(tr.leg_time_s.iter().copied());
        let (y0, y1) = span(tr.leg_length_m.iter().flatten().copied());
        let mut chart = crate::figures::styled_chart(
            &root,
            ("Leg length over the recording (marker gaps shaded)", 18),
            (x0, x1),
            (y0, y1),
            ("time (s)", "leg length L (m)"),
            crate::figures::PAGE_TEXT_PX,
            crate::figures::Grid::Labelled,
        )?;
        for g in &tr.gaps {
            let alpha = if g.filled { 0.25 } else { 0.5 };
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(g.start_s, y0), (g.end_s.max(g.start_s + 0.005), y1)],
                    REJECTED.mix(alpha).filled(),
                )))
                .map_err(|e| e.to_string())?;
        }
        let pts: Vec<(f64, Option<f64>)> = tr
            .leg_time_s
            .iter()
            .copied()
            .zip(tr.leg_length_m.iter().copied())
            .collect();
        for run in pts.split(|p| p.1.is_none()).filter(|r| !r.is_empty()) {
            chart
                .draw_series(LineSeries::new(
                    run.iter().map(|p| (p.0, p.1.unwrap_or(0.0))),
                    LINE.stroke_width(1),
                ))
                .map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())
    })
}

/// Every how many of a profile's 100 samples a page's overlay draws (the last one too): 50
/// points over the plot's ≈ 500 px are still a smooth curve, at half the bytes.
const PROFILE_STEP: usize = 2;

/// The trial's accepted stance profiles overlaid (force or stiffness), outliers in vermillion.
fn profiles_figure(
    r: &TrialRecord,
    outliers: &Outliers,
    title: &str,
    y_label: &str,
    pick: fn(&estimate::StanceProfile, usize) -> Option<f64>,
) -> Result<String, String> {
    let stances: Vec<(bool, &estimate::StanceProfile)> = r
        .analysis
        .stances
        .iter()
        .filter(|s| s.rejected.is_none())
        .filter_map(|s| Some((outliers.is_outlier(r, s.index), s.profile.as_ref()?)))
        .collect();
    crate::figures::render_svg((590, 340), |root| {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (y0, y1) = span(
            stances
                .iter()
                .flat_map(|(_, p)| (0..100).filter_map(|j| pick(p, j))),
        );
        let mut chart = crate::figures::styled_chart(
            &root,
            (title, 16),
            (0.0, 100.0),
            (y0, y1),
            ("stance time (% of contact)", y_label),
            crate::figures::PAGE_TEXT_PX,
            crate::figures::Grid::Labelled,
        )?;
        // Outliers last, on top.
        for want in [false, true] {
            for (out, p) in stances.iter().filter(|s| s.0 == want) {
                let colour: RGBAColor = if *out {
                    REJECTED.to_rgba()
                } else {
                    LINE.mix(0.35)
                };
                let pts: Vec<Option<(f64, f64)>> = (0..100)
                    .step_by(PROFILE_STEP)
                    .chain([99])
                    .map(|j| pick(p, j).map(|v| (crate::tables::pct(j), v)))
                    .collect();
                for run in pts.split(|p| p.is_none()).filter(|r| !r.is_empty()) {
                    chart
                        .draw_series(LineSeries::new(
                            run.iter().flatten().copied(),
                            colour.stroke_width(if *out { 2 } else { 1 }),
                        ))
                        .map_err(|e| e.to_string())?;
                }
            }
        }
        root.present().map_err(|e| e.to_string())
    })
}

/// The page of one trial: its checks, calibration and warnings, its figures, its contacts.
pub fn page(r: &TrialRecord, outliers: &Outliers) -> Result<String, String> {
    let a = &r.analysis;
    let title = format!("{} · {} · trial {}", r.subject, r.condition, r.trial);
    let rows = calibration_rows(r, outliers);
    // The figures: SVG drawn by plotters, which escapes its text.
    let force = force_figure(r)?;
    let leg = if a.trace.leg_time_s.is_empty() {
        None
    } else {
        Some(leg_figure(r)?)
    };
    let force_profiles = profiles_figure(r, outliers, "Leg force", "F∥ (BW)", |p, j| {
        Some(p.force_bw[j])
    })?;
    let stiffness_profiles =
        profiles_figure(r, outliers, "Leg stiffness", "K (m g / l_init)", |p, j| {
            p.stiffness_dimless[j]
        })?;
    let page = html! {
        (DOCTYPE)
        html lang="en" {
            head { meta charset="utf-8"; title { (title) } style { (PreEscaped(STYLE)) } }
            body {
                p { a href="../index.html" { "← report" } }
                h1 { (title) }
                (checks_table(a))
                h2 { "Calibration" }
                table { @for (k, v) in &rows { tr { th { (k) } td { (v) } } } }
                @if !a.warnings.is_empty() {
                    h2 { "Warnings" }
                    ul { @for w in &a.warnings { li { (w) } } }
                }
                h2 { "Force" }
                (PreEscaped(force))
                @if let Some(leg) = leg {
                    h2 { "Leg length" }
                    (PreEscaped(leg))
                }
                h2 { "Stance profiles (outliers in orange-red)" }
                div { (PreEscaped(force_profiles)) (PreEscaped(stiffness_profiles)) }
                (contacts_table(r, outliers))
            }
        }
    };
    Ok(page.into_string())
}

/// The calibration table's (what, value) rows, text only.
fn calibration_rows(r: &TrialRecord, outliers: &Outliers) -> Vec<(&'static str, String)> {
    let a = &r.analysis;
    let tr = &a.trace;
    let mut rows: Vec<(&str, String)> = Vec::new();
    let mut row = |k: &'static str, v: &str| rows.push((k, v.to_string()));
    row(
        "body weight",
        &format!(
            "{:.1} N ({:.2} kg), {}",
            a.body_weight_n,
            a.body_mass_kg,
            match (tr.body_weight_source, tr.quiet_s) {
                (BodyWeightSource::ManifestMass, _) => "no quiet standing: the manifest's mass × g".to_string(),
                (BodyWeightSource::SettingMass, _) => "no quiet standing: ingest.body_mass_kg × g".to_string(),
                (BodyWeightSource::HopCycles, _) => "no quiet standing: mean vertical force over whole hop cycles (first to last mid-flight)".to_string(),
                (BodyWeightSource::QuietStanding, Some([qa, qb])) => format!("mean vertical force over quiet standing {qa:.2}–{qb:.2} s"),
                (BodyWeightSource::QuietStanding, None) => String::new(),
            }
        ),
    );
    row(
        "l_init",
        &format!(
            "{:.4} m ({})",
            a.l_init_m,
            match tr.l_init_source {
                Some(LInitSource::Setting) => "ingest.l_init_m",
                Some(LInitSource::Touchdown) =>
                    "no quiet standing: the median leg length at touchdown",
                Some(LInitSource::QuietStanding) | None =>
                    "CoM height over the CoP in quiet standing",
            }
        ),
    );
    row(
        "CoM source",
        match tr.com_source {
            Some(ComSource::Combined) => "combined: the force integrated (constants fitted per trial), its level from the markers (Dempster)",
            Some(ComSource::Force) => "force: the force integrated, its level from quiet standing at l_init",
            Some(ComSource::Markers) | None => "markers (Dempster segment model)",
        },
    );
    if let Some(bw) = tr.body_weight_fit_n {
        row(
            "body weight from the cycle fit",
            &format!(
                "{bw:.1} N ({:+.3} % of the quiet-standing value)",
                100.0 * (bw / a.body_weight_n - 1.0)
            ),
        );
    }
    row(
        "flight gravity test",
        &match tr.flight_test_g {
            Some(f) => format!(
                "marker CoM accelerates at {f:.4}{} g in flight (one curvature fitted to the central 80 % of {} flights; 1 is ballistic)",
                tr.flight_test_se_g
                    .map(|se| format!(" ± {se:.4}"))
                    .unwrap_or_default(),
                tr.flight_test_flights
            ),
            None => "not available (no markers or no flights)".into(),
        },
    );
    row(
        "stance test",
        &match tr.stance_residual_m {
            Some(r) => format!(
                "the marker CoM differs from the force's double integral (start height and velocity fitted) by {:.2} mm RMS (median over {} stances; noise alone gives a fraction of a mm)",
                1e3 * r,
                tr.stance_residual_stances
            ),
            None => "not available (no kinematics or no stance between flights)".into(),
        },
    );
    row(
        "first jump",
        &match &tr.jump {
            Some(j) => format!(
                "take-off at {:.3} s with {:.3} m/s: {:.1} cm from the take-off velocity (impulse from quiet standing), {:.1} cm from the flight time of {:.3} s",
                j.takeoff_s,
                j.takeoff_velocity_m_s,
                1e2 * j.height_from_velocity_m,
                1e2 * j.height_from_flight_time_m,
                j.touchdown_s - j.takeoff_s
            ),
            None => "not available (no quiet standing or no flight after it)".into(),
        },
    );
    row(
        "plate offset",
        &format!(
            "{:.2} N seen in flight over {} samples, {}",
            tr.plate_offset_flight_n,
            tr.flight_samples,
            if tr.offset_subtracted {
                "subtracted"
            } else {
                "below the threshold, left"
            }
        ),
    );
    row(
        "force noise in flight",
        &format!(
            "{:.2} N (SD); edge threshold {:.1} N",
            a.force_noise_n, a.edge_threshold_n
        ),
    );
    row(
        "marker gaps",
        &format!(
            "{} filled, {} masked",
            tr.gaps.iter().filter(|g| g.filled).count(),
            tr.gaps.iter().filter(|g| !g.filled).count()
        ),
    );
    if let Some(d) = outliers
        .trial
        .get(&(r.subject.clone(), r.condition.clone(), r.trial.clone()))
    {
        let flag = if *d > outliers.threshold {
            " — outlier trial"
        } else {
            ""
        };
        row(
            "trial distance",
            &format!("{d:.2} (outlier beyond {:.1}){flag}", outliers.threshold),
        );
    }
    rows
}

/// The trial's verdicts, the stances' hop-like tally last.
fn checks_table(a: &estimate::TrialAnalysis) -> maud::Markup {
    html! {
        h2 { "Quality checks" }
        table {
            tr { th { "check" } th { "tests" } th { "verdict" } th { "found" } }
            @for v in &a.verdicts {
                tr class=[(v.outcome == estimate::qc::Outcome::Fail).then_some("out")] {
                    td { (v.check.name()) }
                    td { (v.check.tests()) }
                    td { (match v.outcome { estimate::qc::Outcome::Untested => "not computed", o => o.name() }) }
                    td { (v.says) }
                }
            }
            @let tally = estimate::qc::HopLikeTally::of(&a.stances);
            tr class=[(tally.outcome() == estimate::qc::Outcome::Fail).then_some("out")] {
                td { (estimate::qc::Check::HopLike.name()) }
                td { (estimate::qc::Check::HopLike.tests()) }
                td { (match tally.outcome() { estimate::qc::Outcome::Untested => "not computed", o => o.name() }) }
                td { (tally.says()) @if !tally.unlike.is_empty() { (format!(": contacts {:?}", tally.unlike)) } }
            }
        }
    }
}

/// Each contact: its times, whether it is kept (and why not), its outlier distance.
fn contacts_table(r: &TrialRecord, outliers: &Outliers) -> maud::Markup {
    let contacts = r.analysis.stances.iter().map(|s| {
        let d = outliers.distance(r, s.index);
        let out = d.is_some_and(|d| d > outliers.threshold);
        let status = match r.left_out(s) {
            Some(why) => format!("rejected: {}", why.name()),
            None if out => "kept, outlier".into(),
            None => "kept".into(),
        };
        (
            s,
            out,
            status,
            d.map(|d| format!("{d:.2}")).unwrap_or_default(),
        )
    });
    html! {
        h2 { "Contacts" }
        table {
            tr { th { "#" } th { "touchdown (s)" } th { "takeoff (s)" } th { "contact (s)" } th { "status" } th { "outlier distance" } }
            @for (s, out, status, d) in contacts {
                tr class=[out.then_some("out")] {
                    td { (s.index) }
                    td { (format!("{:.4}", s.touchdown_s)) }
                    td { (format!("{:.4}", s.takeoff_s)) }
                    td { (format!("{:.4}", s.contact_time_s)) }
                    td { (status) }
                    td { (d) }
                }
            }
        }
    }
}

const STYLE: &str = "body{font-family:sans-serif;margin:2em;max-width:1250px}table{border-collapse:collapse;font-size:13px;margin:1em 0}td,th{border:1px solid #ccc;padding:2px 6px;text-align:left}th{background:#f0f0f0}.out{color:#d55e00;font-weight:bold}svg{max-width:100%;height:auto}";

/// Writes every trial's page into `<out>/trials/` (in parallel); returns (trial label, page
/// path relative to `out`, outlier trial) in record order.
pub fn write_all(
    out: &Path,
    records: &[TrialRecord],
    outliers: &Outliers,
) -> Result<Vec<(String, String, bool)>, WriteError> {
    let dir = out.join("trials");
    std::fs::create_dir_all(&dir).map_err(|source| WriteError::Io {
        path: dir.clone(),
        source,
    })?;
    records
        .par_iter()
        .map(|r| {
            let name = file_name(r);
            let path = dir.join(&name);
            let html = page(r, outliers).map_err(|message| WriteError::Figure {
                path: path.clone(),
                message,
            })?;
            crate::write::write_bytes(&path, html.as_bytes())?;
            Ok((
                r.id().to_string(),
                format!("trials/{name}"),
                outliers.trial_is_outlier(r),
            ))
        })
        .collect()
}
