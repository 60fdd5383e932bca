//! Turns parsed flags into settings, calls the crates, and prints results.

use crate::cli::{
    Cli, Command, ExportArgs, FlightControlArg, FormatArg, InspectArgs, MarkerSetArg, ModelArgs,
    PlatesArg, ProfileArg, RealismArg, RunArgs, SimulateArgs,
};
use anyhow::{Context, Result};
use pipeline::run::{build_settings, RunOptions};
use std::process::ExitCode;

/// Runs a command; `Ok` carries the exit code.
pub fn dispatch(cli: Cli) -> Result<ExitCode> {
    pipeline::check_thread_variables(&|k| std::env::var(k).ok())?;
    match cli.command {
        Command::Inspect(a) => inspect(a),
        Command::Export(a) => export(a),
        Command::Simulate(a) => simulate_cmd(a),
        Command::Model(a) => model(a),
        Command::Run(a) => run_cmd(a),
        Command::Slurm(a) => crate::slurm::slurm_cmd(a),
        Command::Stats(a) => crate::stats_cmd::stats_cmd(a),
        Command::Live(a) => crate::live_cmd::live_cmd(a),
        Command::Merge(a) => {
            let settings = build_settings(a.settings.config.as_deref(), &a.settings.set)?;
            let summary = pipeline::run::merge(
                &a.out,
                settings,
                jobs_flag(a.jobs)?,
                &crate::terminal::Terminal::new(),
            )?;
            Ok(exit_code(summary))
        }
        Command::Settings(a) => {
            let s = build_settings(a.settings.config.as_deref(), &a.settings.set)?;
            match (a.explain, a.json) {
                (true, true) => crate::tell!(
                    "{}",
                    serde_json::to_string_pretty(&pipeline::explain::explain_values(&s))?
                ),
                (true, false) => crate::terminal::tell_text(&explained_text(&s)),
                (false, _) => {
                    let unset: Vec<String> = pipeline::explain::explain()
                        .into_iter()
                        .filter(|d| d.optional && d.default.is_null())
                        .map(|d| d.key)
                        .collect();
                    crate::tell!("# legspring settings (`legspring settings --explain` gives each key's unit, range and meaning)");
                    crate::tell!("# unset by default: {}", unset.join(", "));
                    crate::terminal::tell_text(&toml::to_string_pretty(&s)?);
                }
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// `--shard I/N`, or `--shard auto` from a SLURM array job's environment.
fn parse_shard(s: &str) -> Result<(usize, usize)> {
    if s.trim() == "auto" {
        return shard_from_slurm(&|k| std::env::var(k).ok());
    }
    let parse = || -> Option<(usize, usize)> {
        let (i, n) = s.split_once('/')?;
        let (i, n) = (i.trim().parse().ok()?, n.trim().parse().ok()?);
        (n >= 1 && i >= 1 && i <= n).then_some((i, n))
    };
    parse().with_context(|| format!("--shard `{s}`: expected I/N with 1 ≤ I ≤ N, e.g. --shard 1/4"))
}

/// The shard of a SLURM array task: index i = (ID − MIN)/STEP + 1 of n = COUNT tasks (arrays
/// may start at 0 or 1, or anywhere, and step). Outside an array job, or with inconsistent
/// variables, an error says which variable is missing or wrong.
fn shard_from_slurm(get: &dyn Fn(&str) -> Option<String>) -> Result<(usize, usize)> {
    let num = |k: &str| -> Result<Option<i64>> {
        match get(k) {
            None => Ok(None),
            Some(v) => v
                .trim()
                .parse::<i64>()
                .map(Some)
                .with_context(|| format!("--shard auto: {k}=`{v}` is not an integer")),
        }
    };
    let id = num("SLURM_ARRAY_TASK_ID")?.context(
        "--shard auto: SLURM_ARRAY_TASK_ID is not set: this is not a SLURM array task (submit with `sbatch --array=…`, or give --shard I/N)",
    )?;
    let min = num("SLURM_ARRAY_TASK_MIN")?
        .context("--shard auto: SLURM_ARRAY_TASK_MIN is not set (SLURM sets it in array jobs)")?;
    let max = num("SLURM_ARRAY_TASK_MAX")?
        .context("--shard auto: SLURM_ARRAY_TASK_MAX is not set (SLURM sets it in array jobs)")?;
    let step = num("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
    let count = match num("SLURM_ARRAY_TASK_COUNT")? {
        Some(c) => c,
        None => (max - min) / step + 1,
    };
    let offset = id - min;
    if max < min || count < 1 || offset < 0 || offset % step != 0 || offset / step >= count {
        anyhow::bail!(
            "--shard auto: array task {id} does not fit the array {min}–{max} (step {step}, {count} tasks); an array with holes (e.g. --array=1,4,9) cannot be split evenly: use --array=MIN-MAX"
        );
    }
    if (max - min) / step + 1 != count {
        anyhow::bail!(
            "--shard auto: SLURM_ARRAY_TASK_COUNT={count} but {min}–{max} step {step} has {} tasks: an array with holes cannot be split evenly: use --array=MIN-MAX",
            (max - min) / step + 1
        );
    }
    Ok(((offset / step) as usize + 1, count as usize))
}

use pipeline::MAX_JOBS;

/// `--jobs` (its range is its clap parser's), or all cores up to [`MAX_JOBS`].
pub(crate) fn jobs_flag(jobs: Option<usize>) -> Result<usize> {
    Ok(jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(MAX_JOBS)
    }))
}

fn run_cmd(a: RunArgs) -> Result<ExitCode> {
    let settings = build_settings(a.settings.config.as_deref(), &a.settings.set)?;
    let jobs = jobs_flag(a.jobs)?;
    let shard = a.shard.as_deref().map(parse_shard).transpose()?;
    let summary = pipeline::run::run(
        RunOptions {
            path: a.path,
            out: a.out,
            jobs,
            shard,
            force: a.force,
            mode: pipeline::run::Mode::Analyse,
        },
        settings,
        &crate::terminal::Terminal::new(),
    )?;
    Ok(exit_code(summary))
}

/// 0 when every trial gave a result, 1 when some failed (they are listed in run.json).
fn exit_code(summary: pipeline::run::RunSummary) -> ExitCode {
    if summary.all_succeeded() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

fn inspect(a: InspectArgs) -> Result<ExitCode> {
    let settings = build_settings(a.settings.config.as_deref(), &a.settings.set)?;
    let files = ingest::TrialFiles::discover(&a.trial)?;
    let inspection = ingest::describe::inspect(&files, &settings.ingest)?;
    let diagnostics = pipeline::inspect::diagnostics(&inspection, &settings.estimate);
    if a.json {
        let json = pipeline::inspect::inspect_json(&inspection, diagnostics.as_ref());
        crate::tell!("{}", serde_json::to_string_pretty(&json)?);
    } else {
        crate::terminal::tell_text(&pipeline::inspect::inspect_text(
            &inspection,
            diagnostics.as_ref(),
        ));
    }
    Ok(ExitCode::SUCCESS)
}

/// `legspring export`: the recording sample by sample (and its calibration when possible).
fn export(a: ExportArgs) -> Result<ExitCode> {
    if report::export::ExportFormat::of(&a.out).is_none() {
        anyhow::bail!(
            "--out {}: expected a file name ending in .csv or .parquet",
            a.out.display()
        );
    }
    let settings = build_settings(a.settings.config.as_deref(), &a.settings.set)?;
    let files = ingest::TrialFiles::discover(&a.trial)?;
    let rec = ingest::formats::read_recording(
        &files,
        &ingest::formats::ReadOptions::analysis(&settings.ingest),
    )?;
    let trial = ingest::describe::inspect_recording(rec.clone(), &settings.ingest).calibration;
    if let Err(why) = &trial {
        crate::say!("legspring: not calibrated ({why}); writing the plate signals as read");
    }
    let mut df = report::export::trial_frame(
        &rec,
        trial.as_ref().ok(),
        settings.estimate.stance_threshold_bw,
        settings.ingest.cop_min_force_n,
    )?;
    report::export::write_export(&a.out, &mut df)?;
    crate::say!(
        "legspring: {} samples × {} columns to {}",
        df.height(),
        df.width(),
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn simulate_cmd(a: SimulateArgs) -> Result<ExitCode> {
    use simulate::cohort::{write_cohort, CohortSpec, Condition};
    let conditions = a
        .conditions
        .split(',')
        .map(|c| {
            Condition::parse(c).with_context(|| {
                format!("--conditions: `{c}` is neither a frequency in Hz nor `preferred`")
            })
        })
        .collect::<Result<Vec<_>>>()?;
    validate_simulate(&a, conditions.len())?;
    let spec = CohortSpec {
        subjects: a.subjects,
        conditions,
        trials: a.trials,
        seconds: a.seconds,
        seed: a.seed,
        profile: match a.profile {
            ProfileArg::Slip => simulate::synth::ProfileKind::Slip,
            ProfileArg::Linear => simulate::synth::ProfileKind::Linear,
            ProfileArg::Bell => simulate::synth::ProfileKind::Bell,
        },
        realism: realism_of(&a),
        compression: if a.gzip {
            simulate::write::Compression::Gzip
        } else {
            simulate::write::Compression::None
        },
        format: match a.format {
            FormatArg::Qtm => simulate::write::Format::Qtm,
            FormatArg::TrcMot => simulate::write::Format::TrcMot,
            FormatArg::TrcForces => simulate::write::Format::TrcForces,
            FormatArg::Nexus => simulate::write::Format::NexusCsv,
            FormatArg::C3d => simulate::write::Format::C3d,
        },
        marker_set: match a.marker_set {
            MarkerSetArg::Thesis17 => None,
            MarkerSetArg::PlugInGait => Some(ingest::com::MarkerSet::PlugInGait),
        },
    };
    if a.gzip && a.format != FormatArg::Qtm {
        anyhow::bail!("--gzip applies to --format qtm only");
    }
    simulate::cohort::check_conditions(&spec.conditions).context("--conditions")?;
    let occupied = std::fs::read_dir(&a.out).is_ok_and(|mut d| d.next().is_some());
    if occupied && !a.force {
        anyhow::bail!(
            "--out {}: the folder exists and is not empty (a cohort there would be overwritten); choose a new folder, or add --force",
            a.out.display()
        );
    }
    let rows = write_cohort(&spec, &a.out, |done, total| {
        crate::say!("simulated {done}/{total} trials")
    })?;
    crate::tell!(
        "wrote {} trials and {}",
        rows.len(),
        a.out.join("trials.csv").display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The simulated disturbances: the flags, starting from `--realism`'s preset; with `lab`, a flag
/// left at its default takes the preset's value.
fn realism_of(a: &SimulateArgs) -> simulate::synth::Realism {
    use simulate::synth::Realism;
    let base = match a.realism {
        RealismArg::Default => Realism::default(),
        RealismArg::Lab => Realism::lab(),
    };
    let d = Realism::default();
    // The preset's value unless the flag says otherwise than the plain default.
    let pick = |flag: f64, default: f64, preset: f64| if flag != default { flag } else { preset };
    Realism {
        marker_noise_m: pick(
            a.marker_noise_mm / 1000.0,
            d.marker_noise_m,
            base.marker_noise_m,
        ),
        force_noise_n: pick(a.force_noise_n, d.force_noise_n, base.force_noise_n),
        plate_offset_n: pick(a.plate_offset_n, d.plate_offset_n, base.plate_offset_n),
        drift_n_per_s: pick(a.drift_n_per_s, d.drift_n_per_s, base.drift_n_per_s),
        hum_n: pick(a.hum_n, d.hum_n, base.hum_n),
        short_gaps: a.short_gaps,
        long_gap_s: a.long_gap_ms / 1000.0,
        missing_marker: a.missing_marker.clone(),
        marker_rate_hz: pick(a.marker_rate_hz, d.marker_rate_hz, base.marker_rate_hz),
        force_rate_hz: pick(a.force_rate_hz, d.force_rate_hz, base.force_rate_hz),
        segment_mass_sd: pick(a.segment_mass_sd, d.segment_mass_sd, base.segment_mass_sd),
        posture_marker_error_m: a
            .posture_error_mm
            .map_or(base.posture_marker_error_m, |v| v / 1000.0),
        wobble_m: a.wobble_mm.map_or(base.wobble_m, |v| v / 1000.0),
        tuck_m: a.tuck_mm.map_or(base.tuck_m, |v| v / 1000.0),
        lean_deg: a.lean_deg.unwrap_or(base.lean_deg),
        plates: a.plates.map_or(base.plates, |p| match p {
            PlatesArg::One => simulate::synth::PlateLayout::One,
            PlatesArg::OneFootEach => simulate::synth::PlateLayout::OneFootEach,
        }),
    }
}

/// The rules of `simulate` that join flags (each flag's own range is its clap parser's):
/// the trials in all and the short gaps per second (they bound time and disk).
fn validate_simulate(a: &SimulateArgs, conditions: usize) -> Result<(), base::InvalidSetting> {
    use base::check::{count, invalid, Source::Flag};
    let total = a.subjects as u64 * a.trials as u64 * conditions as u64;
    if total > 10_000 {
        return Err(invalid(
            Flag,
            "--subjects × --trials × conditions",
            total,
            "at most 10000 trials",
        ));
    }
    // Short gaps are 10 ms each: at most one per 100 ms of the trial.
    let max_gaps = (a.seconds * 10.0) as u64;
    count(Flag, "--short-gaps", a.short_gaps as u64, 0, max_gaps)?;
    Ok(())
}

fn model(a: ModelArgs) -> Result<ExitCode> {
    use simulate::hopper::{FlightControl, Hopper, Profile};
    let profile = match a.stiffness_velocity {
        Some(k_v) => Profile::VelocityDependent {
            stiffness: a.stiffness,
            stiffness_velocity: k_v,
            rest_length_rate: a.rest_length_rate,
            flight_control: match a.flight_control {
                FlightControlArg::With => FlightControl::With,
                FlightControlArg::Without => FlightControl::Without,
            },
        },
        None => Profile::Linear {
            stiffness: a.stiffness,
            stiffness_rate: a.stiffness_rate,
            rest_length_rate: a.rest_length_rate,
        },
    };
    let h = Hopper {
        profile,
        damping: a.damping,
    };
    let tol = pipeline::predict::TOLERANCES;
    let fixed = h.fixed_points(pipeline::predict::apex_bound(a.stiffness), tol);
    let mut out = Vec::new();
    for y in fixed {
        let lambda = h.eigenvalue(y, tol);
        let e = h.energetics(y, tol);
        let stable = lambda.is_some_and(|l| l.abs() < 1.0);
        let robustness = if stable {
            h.robustness(y, a.stiffness, tol)
        } else {
            0.0
        };
        out.push(PeriodicSolution {
            apex_height: y,
            contact_time: e.map(|e| e.contact_time),
            cost_of_movement: e.map(|e| e.cost_of_movement),
            eigenvalue: lambda,
            hop_frequency: e.map(|e| 1.0 / e.hop_period),
            hop_frequency_hz_for_1m_leg: e.map(|e| {
                1.0 / (e.hop_period * (1.0f64 / ingest::settings::STANDARD_GRAVITY_M_S2).sqrt())
            }),
            peak_force_bw: e.map(|e| e.peak_force),
            robustness,
            stable,
            work_ratio: e.map(|e| e.work_ratio),
        });
    }
    if a.json {
        crate::tell!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({"model": h, "periodic_solutions": out})
            )?
        );
        return Ok(ExitCode::SUCCESS);
    }
    crate::tell!("VLS hopper {:?}, D = {}", h.profile, a.damping);
    if out.is_empty() {
        crate::tell!(
            "no periodic solution with apex height in (1, {:.2}]",
            (a.stiffness / 2.0).clamp(1.5, 5.0)
        );
    }
    let or_nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
    for s in out {
        crate::tell!(
            "fixed point Y* = {:.9}  λ = {:.6} ({})  robustness ΔY = {:.6}  f = {:.4} (dimensionless; {:.3} Hz for l_TD = 1 m)  F_max = {:.3} BW  C = {:.4}  η = {:.4}",
            s.apex_height,
            or_nan(s.eigenvalue),
            if s.stable { "stable" } else { "unstable" },
            s.robustness,
            or_nan(s.hop_frequency),
            or_nan(s.hop_frequency_hz_for_1m_leg),
            or_nan(s.peak_force_bw),
            or_nan(s.cost_of_movement),
            or_nan(s.work_ratio),
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// One periodic hop of the VLS hopper, as `model` prints it (thesis units; fields in the JSON's
/// key order).
#[derive(serde::Serialize)]
struct PeriodicSolution {
    /// Apex height Y*, l_TD.
    apex_height: f64,
    /// Contact time, dimensionless.
    contact_time: Option<f64>,
    /// Cost of movement C.
    cost_of_movement: Option<f64>,
    /// Eigenvalue λ of the apex return map.
    eigenvalue: Option<f64>,
    /// Hop frequency, dimensionless.
    hop_frequency: Option<f64>,
    /// Hop frequency for a 1 m touchdown leg, Hz.
    hop_frequency_hz_for_1m_leg: Option<f64>,
    /// Peak force, BW.
    peak_force_bw: Option<f64>,
    /// Robustness ΔY (0 when unstable).
    robustness: f64,
    /// Whether |λ| < 1.
    stable: bool,
    /// Work ratio η.
    work_ratio: Option<f64>,
}

/// The explanation as text: per setting a line `key = value  (kind; range unit; optional;
/// default D)` and its meaning indented below.
fn explained_text(s: &pipeline::run::Settings) -> String {
    let shown = |v: &serde_json::Value| match v {
        serde_json::Value::Null => "(unset)".to_string(),
        v => v.to_string(),
    };
    // Whole bounds as integers (`1 to 10`, not `1.0 to 10.0`).
    let num = |x: f64| {
        if x.fract() == 0.0 && x.abs() < 1e15 {
            format!("{}", x as i64)
        } else {
            format!("{x}")
        }
    };
    let mut text = String::new();
    for pipeline::explain::Explained { doc: d, value } in pipeline::explain::explain_values(s) {
        let mut what = vec![d.kind.clone()];
        if !d.choices.is_empty() {
            let each = if d.kind.starts_with("list") {
                "list, each "
            } else {
                ""
            };
            what = vec![format!("{each}one of {}", d.choices.join(", "))];
        }
        if let (Some(lo), Some(hi)) = (d.min, d.max) {
            let unit = d.unit.as_ref().map(|u| format!(" {u}")).unwrap_or_default();
            what.push(format!("{} to {}{unit}", num(lo), num(hi)));
        }
        if d.optional {
            what.push("optional".into());
        }
        if value != d.default {
            what.push(format!("default {}", shown(&d.default)));
        }
        text += &format!(
            "{} = {}  ({})\n    {}\n",
            d.key,
            shown(&value),
            what.join("; "),
            d.meaning
        );
    }
    text
}

#[cfg(test)]
mod tests {
    use super::shard_from_slurm;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| vars.iter().find(|v| v.0 == k).map(|v| v.1.to_string())
    }

    #[test]
    fn arrays_from_zero_or_one_give_the_same_shards() {
        for (min, max) in [(0i64, 3i64), (1, 4)] {
            for id in min..=max {
                let (id_s, min_s, max_s) = (id.to_string(), min.to_string(), max.to_string());
                let vars = [
                    ("SLURM_ARRAY_TASK_ID", id_s.as_str()),
                    ("SLURM_ARRAY_TASK_MIN", min_s.as_str()),
                    ("SLURM_ARRAY_TASK_MAX", max_s.as_str()),
                    ("SLURM_ARRAY_TASK_COUNT", "4"),
                ];
                assert_eq!(
                    shard_from_slurm(&env(&vars)).unwrap(),
                    ((id - min + 1) as usize, 4)
                );
            }
        }
        // A stepped array 0-6:2 is 4 tasks.
        let vars = [
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "6"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(shard_from_slurm(&env(&vars)).unwrap(), (3, 4));
    }

    #[test]
    fn outside_an_array_or_with_holes_it_says_why() {
        let e = shard_from_slurm(&env(&[])).unwrap_err().to_string();
        assert!(
            e.contains("SLURM_ARRAY_TASK_ID") && e.contains("not a SLURM array"),
            "{e}"
        );
        let holes = [
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "9"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        let e = shard_from_slurm(&env(&holes)).unwrap_err().to_string();
        assert!(e.contains("holes"), "{e}");
        let bad = [("SLURM_ARRAY_TASK_ID", "x")];
        assert!(shard_from_slurm(&env(&bad))
            .unwrap_err()
            .to_string()
            .contains("not an integer"));
    }

    /// Every disturbance of the simulator's `Realism` has a flag that reaches it, and only it:
    /// a field added to the type without a flag (or a flag that sets another field) fails here.
    #[test]
    fn every_realism_field_has_a_flag_that_sets_it() {
        use clap::Parser;
        // field of Realism → (flag, value given); the keys must be the type's own.
        let flags = [
            ("marker_noise_m", "--marker-noise-mm", "3"),
            ("force_noise_n", "--force-noise-n", "7"),
            ("plate_offset_n", "--plate-offset-n", "11"),
            ("drift_n_per_s", "--drift-n-per-s", "0.5"),
            ("hum_n", "--hum-n", "1.5"),
            ("short_gaps", "--short-gaps", "2"),
            ("long_gap_s", "--long-gap-ms", "40"),
            ("missing_marker", "--missing-marker", "LKNE"),
            ("marker_rate_hz", "--marker-rate-hz", "200"),
            ("force_rate_hz", "--force-rate-hz", "2000"),
            ("segment_mass_sd", "--segment-mass-sd", "0.1"),
            ("posture_marker_error_m", "--posture-error-mm", "4"),
            ("wobble_m", "--wobble-mm", "2"),
            ("tuck_m", "--tuck-mm", "30"),
            ("plates", "--plates", "one-foot-each"),
            ("lean_deg", "--lean-deg", "2"),
        ];
        let fields = |r: &simulate::synth::Realism| -> serde_json::Map<String, serde_json::Value> {
            match serde_json::to_value(r).unwrap() {
                serde_json::Value::Object(m) => m,
                _ => unreachable!("Realism is a struct"),
            }
        };
        let realism = |extra: &[&str]| {
            let args = [&["legspring", "simulate", "--out", "x"], extra].concat();
            match crate::cli::Cli::try_parse_from(args).unwrap().command {
                crate::cli::Command::Simulate(a) => super::realism_of(&a),
                _ => unreachable!("a simulate command"),
            }
        };
        let base = fields(&realism(&[]));
        let mut keys: Vec<&str> = base.keys().map(String::as_str).collect();
        let mut named: Vec<&str> = flags.iter().map(|f| f.0).collect();
        keys.sort_unstable();
        named.sort_unstable();
        assert_eq!(
            named, keys,
            "a Realism field without a flag (or a flag for no field)"
        );
        for (field, flag, value) in flags {
            let changed: Vec<String> = fields(&realism(&[flag, value]))
                .into_iter()
                .filter(|(k, v)| base.get(k) != Some(v))
                .map(|(k, _)| k)
                .collect();
            assert_eq!(changed, [field], "{flag} {value}");
        }
    }
}
