//! `legspring run` and `legspring merge`: trials in parallel (ingest → estimate), a per-trial
//! cache keyed by content hashes, shards, failures, and the report.

use crate::discover::{discover, Job, Source};
use anyhow::{bail, Context, Result};
use rayon::prelude::*;
use report::TrialRecord;
use serde::{Deserialize, Serialize};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Settings of a run, one table per crate (TOML: `[ingest]`, `[estimate]`, `[report]`).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settings {
    /// Reading and calibration.
    pub ingest: ingest::IngestSettings,
    /// Filter, stances, spring fit.
    pub estimate: estimate::EstimateSettings,
    /// Averaging, grouping, figures.
    pub report: report::ReportSettings,
}

/// Builds settings: defaults, then the TOML file, then `--set section.key=value` overrides.
pub fn build_settings(config: Option<&Path>, sets: &[String]) -> Result<Settings> {
    let mut value =
        toml::Value::try_from(Settings::default()).context("serialising default settings")?;
    if let Some(p) = config {
        let text = std::fs::read_to_string(p)
            .with_context(|| format!("reading settings file {}", p.display()))?;
        let file: toml::Value =
            toml::from_str(&text).with_context(|| format!("settings file {}", p.display()))?;
        merge_toml(&mut value, file);
    }
    for s in sets {
        let (key, raw) = s.split_once('=').with_context(|| {
            format!("--set `{s}`: expected section.key=value, e.g. --set estimate.cutoff_hz=20")
        })?;
        let parsed: toml::Value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
            .map(|mut t| t.remove("v").unwrap_or(toml::Value::String(raw.into())))
            .unwrap_or_else(|_| toml::Value::String(raw.into()));
        let mut patch = parsed;
        for part in key.trim().split('.').rev() {
            let mut t = toml::Table::new();
            t.insert(part.to_string(), patch);
            patch = toml::Value::Table(t);
        }
        merge_toml(&mut value, patch);
    }
    let settings: Settings = value
        .try_into()
        .context("invalid settings (check names and types against `legspring settings`)")?;
    settings.ingest.validate()?;
    Ok(settings)
}

fn merge_toml(base: &mut toml::Value, patch: toml::Value) {
    match (base, patch) {
        (toml::Value::Table(b), toml::Value::Table(p)) => {
            for (k, v) in p {
                match b.get_mut(&k) {
                    Some(slot) => merge_toml(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// A failed trial.
#[derive(Debug, Clone, Serialize)]
pub struct Failure {
    /// subject/condition/trial.
    pub trial: String,
    /// The main input file.
    pub file: String,
    /// The error with its context.
    pub error: String,
}

/// A cache entry: the inputs' hash and the analysed trial.
#[derive(Serialize, Deserialize)]
struct CacheEntry {
    hash: String,
    record: TrialRecord,
}

/// Run options from the flags.
pub struct RunOptions {
    /// Trial, folder or cohort.
    pub path: PathBuf,
    /// Output folder.
    pub out: PathBuf,
    /// Worker threads.
    pub jobs: usize,
    /// Shard (1-based index, count).
    pub shard: Option<(usize, usize)>,
    /// Ignore the cache.
    pub force: bool,
}

/// The inputs' bytes, read once: hashed here and parsed from memory on a cache miss.
type Contents = Vec<(PathBuf, Vec<u8>)>;

/// A trial's inputs, read and hashed.
struct HashedInputs {
    /// Hash of inputs, settings and version: the cache key.
    hash: String,
    /// (path, xxh3-128) per file, for run.json.
    files: Vec<(String, String)>,
    /// The bytes themselves.
    contents: Contents,
}

fn hash_inputs(job: &Job, settings_json: &str) -> Result<HashedInputs> {
    use xxhash_rust::xxh3::xxh3_128;
    let mut per_file = Vec::new();
    let mut all = format!(
        "legspring {}\n{settings_json}\n{}\n{:?}\n",
        env!("CARGO_PKG_VERSION"),
        job.id(),
        job.mass_kg
    );
    let mut contents = Vec::new();
    for p in job.inputs() {
        let bytes = std::fs::read(&p).with_context(|| format!("{}: cannot read", p.display()))?;
        let h = format!("{:032x}", xxh3_128(&bytes));
        all += &format!("{}:{h}\n", p.display());
        per_file.push((p.display().to_string(), h));
        contents.push((p, bytes));
    }
    Ok(HashedInputs {
        hash: format!("{:032x}", xxh3_128(all.as_bytes())),
        files: per_file,
        contents,
    })
}

fn cache_path(out: &Path, job: &Job) -> PathBuf {
    let safe = |s: &str| {
        s.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                    c
                } else {
                    '_'
                }
            })
            .collect::<String>()
    };
    out.join("cache").join(format!(
        "{}__{}__{}.json",
        safe(&job.subject),
        safe(&job.condition),
        safe(&job.trial)
    ))
}

fn analyse_job(job: &Job, settings: &Settings, contents: Contents) -> Result<TrialRecord> {
    if job.inputs().is_empty() {
        bail!("no input files");
    }
    // Each file's bytes are handed over once (moved, not copied); a second request reads again.
    let contents = std::cell::RefCell::new(contents);
    let read = |p: &Path| {
        let mut held = contents.borrow_mut();
        match held.iter_mut().find(|(q, b)| q == p && !b.is_empty()) {
            Some((_, b)) => Ok(std::mem::take(b)),
            None => ingest::read_file(p),
        }
    };
    let trial = ingest::load_trial_from(&job.files, &settings.ingest, job.mass_kg, &read)?;
    let analysis = estimate::analyse(&trial, &settings.estimate)?;
    Ok(TrialRecord {
        subject: job.subject.clone(),
        condition: job.condition.clone(),
        trial: job.trial.clone(),
        analysis,
    })
}

enum Outcome {
    Done(Box<TrialRecord>, bool),
    Failed(Failure),
}

/// `legspring run`.
pub fn run(opts: RunOptions, settings: Settings) -> Result<std::process::ExitCode> {
    let t_start = Instant::now();
    let (mut jobs, source) = discover(&opts.path)?;
    jobs.sort_by(|a, b| {
        (&a.subject, &a.condition, &a.trial).cmp(&(&b.subject, &b.condition, &b.trial))
    });
    match &source {
        Source::Manifest(p) => eprintln!(
            "legspring: {} trials from manifest {}",
            jobs.len(),
            p.display()
        ),
        Source::Convention(p) => {
            eprintln!("legspring: {} trials found under {} by the naming convention SUBJECT/…_CONDITION_TRIAL.tsv:", jobs.len(), p.display());
            for j in &jobs {
                eprintln!("  {}  ←  {}", j.id(), j.main_file().display());
            }
        }
        Source::Single(p) => eprintln!("legspring: one trial {}", p.display()),
    }
    let total = jobs.len();
    if let Some((i, n)) = opts.shard {
        jobs = jobs
            .into_iter()
            .enumerate()
            .filter(|(k, _)| k % n == i - 1)
            .map(|(_, j)| j)
            .collect();
        eprintln!("legspring: shard {i}/{n}: {} of {total} trials", jobs.len());
    }
    std::fs::create_dir_all(opts.out.join("cache"))
        .with_context(|| format!("creating {}", opts.out.display()))?;
    let settings_json = serde_json::to_string(&settings)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs.max(1))
        .build()
        .context("starting worker threads")?;
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(jobs.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} trials {elapsed} {msg}")
                .expect("valid template"),
        );
        b
    });
    let done = std::sync::atomic::AtomicUsize::new(0);
    let t_work = Instant::now();
    let inputs = std::sync::Mutex::new(Vec::new());
    let outcomes: Vec<Outcome> = pool.install(|| {
        jobs.par_iter()
            .map(|job| {
                let res = (|| -> Result<(TrialRecord, bool)> {
                    let HashedInputs {
                        hash,
                        files,
                        contents,
                    } = hash_inputs(job, &settings_json)?;
                    inputs
                        .lock()
                        .expect("no panics while holding the lock")
                        .push((job.id(), files));
                    let cp = cache_path(&opts.out, job);
                    if !opts.force {
                        if let Some(entry) = std::fs::read(&cp)
                            .ok()
                            .and_then(|b| serde_json::from_slice::<CacheEntry>(&b).ok())
                        {
                            if entry.hash == hash {
                                return Ok((entry.record, true));
                            }
                        }
                    }
                    let record = analyse_job(job, &settings, contents)?;
                    let entry = CacheEntry { hash, record };
                    report::write::write_bytes(&cp, &serde_json::to_vec(&entry)?)?;
                    Ok((entry.record, false))
                })();
                let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                let msg = match &res {
                    Ok((r, cached)) => format!(
                        "{}: {} stances, {} contacts rejected{}",
                        job.id(),
                        r.analysis.accepted().count(),
                        r.analysis.stances.len() - r.analysis.accepted().count(),
                        if *cached { " (unchanged, cached)" } else { "" }
                    ),
                    Err(e) => format!("{}: FAILED: {e:#}", job.id()),
                };
                match &bar {
                    Some(b) => {
                        b.inc(1);
                        b.set_message(msg);
                    }
                    None => eprintln!("[{k}/{}] {msg}", jobs.len()),
                }
                match res {
                    Ok((r, cached)) => Outcome::Done(Box::new(r), cached),
                    Err(e) => Outcome::Failed(Failure {
                        trial: job.id(),
                        file: job.main_file().display().to_string(),
                        error: format!("{e:#}"),
                    }),
                }
            })
            .collect()
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let work_s = t_work.elapsed().as_secs_f64();
    let mut records = Vec::new();
    let mut failures = Vec::new();
    let mut cached = 0;
    for o in outcomes {
        match o {
            Outcome::Done(r, c) => {
                cached += usize::from(c);
                records.push(*r);
            }
            Outcome::Failed(f) => failures.push(f),
        }
    }
    let mut inputs = inputs
        .into_inner()
        .expect("no panics while holding the lock");
    inputs.sort();
    let failures_name = match opts.shard {
        Some((i, n)) => format!("failures_shard_{i}_of_{n}.csv"),
        None => "failures.csv".to_string(),
    };
    write_failures(&opts.out.join(failures_name), &failures)?;
    if let Some((i, n)) = opts.shard {
        eprintln!("legspring: shard {i}/{n} done: {} analysed, {cached} unchanged, {} failed; run `legspring merge --out {}` (or `legspring run` without --shard) when all shards are done", records.len() - cached, failures.len(), opts.out.display());
        report_failures(&failures);
        return Ok(exit_code(&failures));
    }
    let summary = write_outputs(&opts.out, &mut records, &settings, &failures)?;
    let run = serde_json::json!({
        "legspring_version": env!("CARGO_PKG_VERSION"),
        "command": "run",
        "input": opts.path,
        "settings": settings,
        "inputs": inputs.iter().map(|(id, files)| serde_json::json!({"trial": id, "files": files.iter().map(|(p, h)| serde_json::json!({"path": p, "xxh3_128": h})).collect::<Vec<_>>()})).collect::<Vec<_>>(),
        "counts": {
            "trials": total,
            "analysed": records.len() - cached,
            "unchanged_cached": cached,
            "failed": failures.len(),
            "stances_accepted": records.iter().map(|r| r.analysis.accepted().count()).sum::<usize>(),
            "stances_rejected": records.iter().map(|r| r.analysis.stances.len() - r.analysis.accepted().count()).sum::<usize>(),
        },
        "failures": failures,
        "grouping": summary.grouping,
        "filter": records.first().map(|r| r.analysis.filter.clone()),
        "timings_s": {"read_and_estimate": work_s, "tables": summary.tables_s, "figures_and_page": summary.figures_s, "total": t_start.elapsed().as_secs_f64()},
        "jobs": opts.jobs,
        "peak_rss_mb": peak_rss_mb(),
    });
    report::write::write_bytes(
        &opts.out.join("run.json"),
        serde_json::to_string_pretty(&run)?.as_bytes(),
    )?;
    eprintln!(
        "legspring: {} trials ({} analysed, {cached} unchanged), {} failed; tables, figures and index.html in {} ({:.2} s)",
        total,
        records.len() - cached,
        failures.len(),
        opts.out.display(),
        t_start.elapsed().as_secs_f64()
    );
    report_failures(&failures);
    Ok(exit_code(&failures))
}

/// Peak resident memory of this process, MB (Linux `VmHWM`; `None` elsewhere).
fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn write_outputs(
    out: &Path,
    records: &mut [TrialRecord],
    settings: &Settings,
    failures: &[Failure],
) -> Result<report::ReportSummary> {
    let fails: Vec<(String, String)> = failures
        .iter()
        .map(|f| (f.trial.clone(), format!("{} — {}", f.file, f.error)))
        .collect();
    let notes = vec![format!(
        "{} trials, {} subjects; weighting {:?}; filter: {}",
        records.len(),
        {
            let mut s: Vec<&str> = records.iter().map(|r| r.subject.as_str()).collect();
            s.sort();
            s.dedup();
            s.len()
        },
        settings.report.weighting,
        records
            .first()
            .map(|r| r.analysis.filter.as_str())
            .unwrap_or("")
    )];
    Ok(report::write_report(
        records,
        &settings.report,
        out,
        &fails,
        &notes,
    )?)
}

fn write_failures(path: &Path, failures: &[Failure]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["trial", "file", "error"])?;
    for f in failures {
        w.write_record([&f.trial, &f.file, &f.error])?;
    }
    let bytes = w.into_inner().context("writing failures.csv")?;
    report::write::write_bytes(path, &bytes)?;
    Ok(())
}

fn report_failures(failures: &[Failure]) {
    if failures.is_empty() {
        return;
    }
    eprintln!("legspring: {} trial(s) failed:", failures.len());
    for f in failures {
        eprintln!("  {}: {}", f.trial, f.error);
    }
}

fn exit_code(failures: &[Failure]) -> std::process::ExitCode {
    if failures.is_empty() {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::from(1)
    }
}

/// `legspring merge`: builds the report from every cached trial in `out` (after shards).
pub fn merge(out: &Path, settings: Settings) -> Result<std::process::ExitCode> {
    let dir = out.join("cache");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    paths.sort();
    let mut records = Vec::new();
    for p in &paths {
        let bytes = std::fs::read(p).with_context(|| format!("reading {}", p.display()))?;
        let entry: CacheEntry = serde_json::from_slice(&bytes)
            .with_context(|| format!("{}: not a legspring cache entry", p.display()))?;
        records.push(entry.record);
    }
    if records.is_empty() {
        bail!("{}: no analysed trials to merge", dir.display());
    }
    let mut failures = Vec::new();
    let mut names: Vec<PathBuf> = std::fs::read_dir(out)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("failures_shard_") && n.ends_with(".csv"))
                })
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    for p in &names {
        failures.extend(read_failures(p));
    }
    write_failures(&out.join("failures.csv"), &failures)?;
    write_outputs(out, &mut records, &settings, &failures)?;
    eprintln!(
        "legspring: merged {} trials into {}",
        records.len(),
        out.display()
    );
    report_failures(&failures);
    Ok(exit_code(&failures))
}

fn read_failures(path: &Path) -> Vec<Failure> {
    let Ok(mut rd) = csv::Reader::from_path(path) else {
        return vec![];
    };
    rd.records()
        .filter_map(|r| r.ok())
        .map(|r| Failure {
            trial: r.get(0).unwrap_or("").into(),
            file: r.get(1).unwrap_or("").into(),
            error: r.get(2).unwrap_or("").into(),
        })
        .collect()
}
