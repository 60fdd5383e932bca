//! `legspring run` and `legspring merge`: trials in parallel (ingest → estimate), a per-trial
//! cache keyed by content hashes, shards, failures, and the report.

use crate::discover::{discover, Discovered, Job, Source};
use anyhow::{bail, Context, Result};
use base::Valid;
use rayon::prelude::*;
use report::TrialRecord;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

pub use crate::watch::{Level, RunSummary, Stopped, Watcher};

/// Settings of a run, one table per crate (TOML: `[ingest]`, `[estimate]`, `[report]`,
/// `[live]`), each checked: they can only be made by [`build_settings`] (or as the defaults),
/// so a stage is never handed settings outside their ranges and never checks them again.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Settings {
    /// Reading and calibration.
    pub ingest: Valid<ingest::IngestSettings>,
    /// Filter, stances, spring fit.
    pub estimate: Valid<estimate::EstimateSettings>,
    /// Averaging, grouping, figures.
    pub report: Valid<report::ReportSettings>,
    /// Live streams (`legspring live`): the lag after a take-off, calibration, online checks.
    pub live: Valid<live::session::LiveSettings>,
}

/// The settings as read (defaults, file, overrides), before their checks: what the TOML and
/// the settings' explanation (its schema, its probes of the checks) are made of.
#[derive(Debug, Clone, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub(crate) struct RawSettings {
    /// Reading and calibration.
    pub ingest: ingest::IngestSettings,
    /// Filter, stances, spring fit.
    pub estimate: estimate::EstimateSettings,
    /// Averaging, grouping, figures.
    pub report: report::ReportSettings,
    /// Live streams (`legspring live`): the lag after a take-off, calibration, online checks.
    pub live: live::session::LiveSettings,
}

impl RawSettings {
    /// Checks every stage's settings, the first out of range named.
    pub(crate) fn validate(&self) -> Result<(), base::InvalidSetting> {
        self.clone().checked().map(|_| ())
    }

    /// The settings, checked once, before any trial is read.
    pub(crate) fn checked(self) -> Result<Settings, base::InvalidSetting> {
        Ok(Settings {
            ingest: Valid::new(self.ingest)?,
            estimate: Valid::new(self.estimate)?,
            report: Valid::new(self.report)?,
            live: Valid::new(self.live)?,
        })
    }
}

/// Builds settings: defaults, then the TOML file, then `--set section.key=value` overrides (the
/// value read as TOML, else as a string).
pub fn build_settings(config: Option<&Path>, sets: &[String]) -> Result<Settings> {
    let mut overrides = Vec::with_capacity(sets.len());
    for s in sets {
        let (key, raw) = s.split_once('=').with_context(|| {
            format!("--set `{s}`: expected section.key=value, e.g. --set estimate.cutoff_hz=20")
        })?;
        let parsed: toml::Value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
            .map(|mut t| t.remove("v").unwrap_or(toml::Value::String(raw.into())))
            .unwrap_or_else(|_| toml::Value::String(raw.into()));
        overrides.push((key.trim().to_string(), parsed));
    }
    build_settings_with(config, &overrides)
}

/// Builds settings: defaults, then the TOML file, then each `section.key` set to its value;
/// then validates them.
pub fn build_settings_with(
    config: Option<&Path>,
    overrides: &[(String, toml::Value)],
) -> Result<Settings> {
    Ok(unvalidated_settings(config, overrides)?.checked()?)
}

/// Settings from the defaults, the TOML file and each `section.key` set to its value, not yet
/// validated (the settings' explanation probes the validation with them).
pub(crate) fn unvalidated_settings(
    config: Option<&Path>,
    overrides: &[(String, toml::Value)],
) -> Result<RawSettings> {
    let mut value =
        toml::Value::try_from(RawSettings::default()).context("serialising default settings")?;
    if let Some(p) = config {
        let bytes = base::fsio::read_input(p, MAX_SIDE_FILE_BYTES)
            .with_context(|| format!("reading settings file {}", p.display()))?;
        let text = String::from_utf8(bytes)
            .with_context(|| format!("settings file {}: not UTF-8 text", p.display()))?;
        let file: toml::Value =
            toml::from_str(&text).with_context(|| format!("settings file {}", p.display()))?;
        merge_toml(&mut value, file);
    }
    for (key, parsed) in overrides {
        let mut patch = parsed.clone();
        for part in key.split('.').rev() {
            let mut t = toml::Table::new();
            t.insert(part.to_string(), patch);
            patch = toml::Value::Table(t);
        }
        merge_toml(&mut value, patch);
    }
    value
        .try_into()
        .context("invalid settings (check names and types against `legspring settings`)")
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
    /// The jump's metrics, when the trial failed as a jump (not hopping).
    pub jump: Option<Box<estimate::JumpMetrics>>,
}

/// A failure restored from the cache: its message and, for a jump, its metrics.
#[derive(Debug)]
struct CachedFailure {
    message: String,
    jump: Option<Box<estimate::JumpMetrics>>,
}

impl std::fmt::Display for CachedFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for CachedFailure {}

impl CachedFailure {
    /// The error of a cached failure.
    fn error(message: String, jump: Option<Box<estimate::JumpMetrics>>) -> anyhow::Error {
        anyhow::Error::new(CachedFailure { message, jump })
    }
}

/// The jump's metrics, when an error says the trial is a jump (fresh or from the cache).
fn jump_in(e: &anyhow::Error) -> Option<Box<estimate::JumpMetrics>> {
    e.chain().find_map(|c| {
        if let Some(estimate::EstimateError::Jump { metrics, .. }) = c.downcast_ref() {
            return Some(metrics.clone());
        }
        c.downcast_ref::<CachedFailure>()
            .and_then(|f| f.jump.clone())
    })
}

/// What a cache entry holds: the analysed trial, or why it failed.
#[derive(Serialize, Deserialize)]
enum CachedOutcome {
    /// Analysed.
    Analysed(Box<TrialRecord>),
    /// Failed after its inputs were read (so the failure belongs to these inputs and settings):
    /// the message and, for a jump, its metrics.
    Failed(String, Option<Box<estimate::JumpMetrics>>),
}

/// A cache entry: the trial's identity, the hash of its inputs and settings, and the outcome.
#[derive(Serialize, Deserialize)]
struct CacheEntry {
    /// Hash of inputs, settings and version (the cache key).
    hash: String,
    /// subject/condition/trial, whole (the file name is only a readable, hashed stand-in).
    id: [String; 3],
    /// Hash of the settings alone (tells stale settings from changed inputs).
    settings_hash: String,
    /// The outcome.
    outcome: CachedOutcome,
}

/// What a run does with each trial.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Analyse trials whose cache entry is missing or stale (`run`).
    Analyse,
    /// Use cache entries only; refuse when any is missing or stale (`merge`).
    CacheOnly,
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
    /// Analyse, or assemble from the cache only.
    pub mode: Mode,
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

fn hash_inputs(job: &Job, settings_json: &str, max_bytes: u64) -> Result<HashedInputs> {
    use xxhash_rust::xxh3::xxh3_128;
    let mut per_file = Vec::new();
    let mut all = format!(
        "legspring {}\n{settings_json}\n{}\n{:?}\n",
        crate::BUILD,
        job.id(),
        job.mass_kg
    );
    let mut contents = Vec::new();
    for p in job.inputs() {
        let bytes = base::fsio::read_input(&p, max_bytes)?;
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

/// The extension of a trial's cache entry: MessagePack ([`encode_entry`]).
pub const CACHE_EXTENSION: &str = "msgpack";

/// A cache entry's bytes: [`ENTRY_MAGIC`]; the xxh3-128 (16 bytes, little endian) of all that
/// follows it; the length (u32, little endian) and bytes of the [`crate::BUILD`] that wrote it;
/// then the entry as MessagePack, each struct an array of its fields in order (no field names:
/// they took 40 % of an entry), floats as their 8 bytes. The checksum is verified before an
/// entry is used (on shared cluster file systems a flipped byte must not become a result), and
/// the build compared before its fields are read: an entry of other code, whose fields may
/// differ, is never decoded into this build's.
fn encode_entry(entry: &CacheEntry) -> Result<Vec<u8>> {
    let payload = rmp_serde::to_vec(entry).context("encoding the cache entry")?;
    let build = crate::BUILD.as_bytes();
    let mut body = Vec::with_capacity(4 + build.len() + payload.len());
    body.extend_from_slice(&(build.len() as u32).to_le_bytes());
    body.extend_from_slice(build);
    body.extend_from_slice(&payload);
    let mut bytes = Vec::with_capacity(ENTRY_MAGIC.len() + 16 + body.len());
    bytes.extend_from_slice(ENTRY_MAGIC);
    bytes.extend_from_slice(&xxhash_rust::xxh3::xxh3_128(&body).to_le_bytes());
    bytes.extend_from_slice(&body);
    Ok(bytes)
}

/// The first bytes of a cache entry (format 2: checksummed, the build, positional MessagePack).
const ENTRY_MAGIC: &[u8; 8] = b"LSCACHE2";

/// Largest cache entry read, bytes (data/sample's 20 s trials have entries of 0.2–0.6 MB).
const MAX_ENTRY_BYTES: u64 = 512 << 20;

/// Largest side file read (settings, `cache/input.json`, `cache/report.json`), bytes.
pub const MAX_SIDE_FILE_BYTES: u64 = 64 << 20;

/// Why an entry's bytes are not this build's intact entry.
#[derive(Debug, PartialEq)]
enum Undecodable {
    /// Damaged, cut, or not an entry of this format: why.
    Damaged(String),
    /// Intact, written by another build (whose fields may differ).
    OtherBuild,
}

/// A cache entry's contents after its magic, checksum and build are verified.
fn decode_entry(bytes: &[u8]) -> std::result::Result<CacheEntry, Undecodable> {
    let damaged = |why: &str| Undecodable::Damaged(why.to_string());
    let head = ENTRY_MAGIC.len() + 16;
    if bytes.len() < head + 4 || &bytes[..ENTRY_MAGIC.len()] != ENTRY_MAGIC {
        return Err(damaged("not a legspring cache entry of this format"));
    }
    let stored = u128::from_le_bytes(
        bytes[ENTRY_MAGIC.len()..head]
            .try_into()
            .unwrap_or_default(),
    );
    let body = &bytes[head..];
    if xxhash_rust::xxh3::xxh3_128(body) != stored {
        return Err(damaged(
            "its checksum does not match its contents (the file was damaged)",
        ));
    }
    let build_len = u32::from_le_bytes(body[..4].try_into().unwrap_or_default()) as usize;
    let Some(build) = body.get(4..4 + build_len) else {
        return Err(damaged("its build name runs past its end"));
    };
    if build != crate::BUILD.as_bytes() {
        return Err(Undecodable::OtherBuild);
    }
    rmp_serde::from_slice(&body[4 + build_len..])
        .map_err(|e| Undecodable::Damaged(format!("its contents do not decode: {e}")))
}

/// The cache file of a trial, named by its identity's injective file stem.
fn cache_path(out: &Path, job: &Job) -> PathBuf {
    out.join("cache")
        .join(format!("{}.{CACHE_EXTENSION}", job.id().file_stem()))
}

fn analyse_job(job: &Job, settings: &Settings, contents: Contents) -> Result<TrialRecord> {
    if job.inputs().is_empty() {
        bail!("no input files");
    }
    let max_bytes = settings.ingest.max_input_bytes();
    // Each file's bytes are handed over once (moved, not copied); a second request reads again.
    let contents = std::cell::RefCell::new(contents);
    let read = |p: &Path| {
        let mut held = contents.borrow_mut();
        match held.iter_mut().find(|(q, b)| q == p && !b.is_empty()) {
            Some((_, b)) => Ok(std::mem::take(b)),
            None => Ok(base::fsio::read_input(p, max_bytes)?),
        }
    };
    let trial = ingest::load(
        &job.files,
        &ingest::LoadOptions {
            mass_kg: job.mass_kg,
            contents: Some(&read),
            ..ingest::LoadOptions::new(&settings.ingest)
        },
    )?;
    let analysis = estimate::analyse(&trial, &settings.estimate)?;
    Ok(TrialRecord::new(
        &job.subject,
        &job.condition,
        &job.trial,
        analysis,
    ))
}

enum Outcome {
    Done(Box<TrialRecord>, bool),
    Failed(Failure),
    /// Not started: the watcher asked the run to stop.
    Skipped,
}

/// Why `merge` cannot use a trial's cache entry.
enum Unusable {
    /// No entry.
    Missing,
    /// An entry made with other settings.
    OtherSettings,
    /// An entry made from other input files (edited since).
    OtherInputs,
    /// An entry written by another build of legspring.
    OtherBuild,
    /// A damaged entry: its file and why.
    Damaged(String),
}

/// What is found where a trial's cache entry belongs.
enum EntryRead {
    /// No file.
    Missing,
    /// A file that is not a whole, intact entry: why.
    Damaged(String),
    /// An intact entry of another build of legspring.
    OtherBuild,
    /// An intact entry.
    Intact(Box<CacheEntry>),
}

/// Reads a cache entry through the bounded reader, verifying its checksum.
fn read_entry(path: &Path) -> EntryRead {
    match base::fsio::read_input(path, MAX_ENTRY_BYTES) {
        Err(base::fsio::FsError::Io { source, .. })
            if source.kind() == std::io::ErrorKind::NotFound =>
        {
            EntryRead::Missing
        }
        Err(e) => EntryRead::Damaged(e.to_string()),
        Ok(bytes) => match decode_entry(&bytes) {
            Ok(e) => EntryRead::Intact(Box::new(e)),
            Err(Undecodable::OtherBuild) => EntryRead::OtherBuild,
            Err(Undecodable::Damaged(why)) => EntryRead::Damaged(why),
        },
    }
}

/// A trial's id, its (path, xxh3-128) input files (for run.json) and its cache key (for the
/// report's).
type InputRecord = (String, Vec<(String, String)>, String);

/// A trial's outcome (its record and whether it came from the cache), and why `merge` could
/// not use its cache entry, if so.
type JobResult = (Result<(TrialRecord, bool)>, Option<Unusable>);

/// Analyses (or looks up) one trial.
fn process_job(
    job: &Job,
    opts: &RunOptions,
    settings: &Settings,
    settings_json: &str,
    settings_hash: &str,
    inputs: &std::sync::Mutex<Vec<InputRecord>>,
) -> Result<JobResult> {
    let HashedInputs {
        hash,
        files,
        contents,
    } = hash_inputs(job, settings_json, settings.ingest.max_input_bytes())?;
    inputs.lock().unwrap_or_else(|e| e.into_inner()).push((
        job.id().to_string(),
        files,
        hash.clone(),
    ));
    let cp = cache_path(&opts.out, job);
    let id = [
        job.subject.clone(),
        job.condition.clone(),
        job.trial.clone(),
    ];
    let entry = match read_entry(&cp) {
        EntryRead::Missing => None,
        EntryRead::Intact(e) if e.id != id => None,
        EntryRead::Intact(e) => Some(*e),
        EntryRead::Damaged(why) if opts.mode == Mode::CacheOnly => {
            return Ok((
                Err(anyhow::anyhow!("damaged cache entry")),
                Some(Unusable::Damaged(format!("{}: {why}", cp.display()))),
            ))
        }
        EntryRead::OtherBuild if opts.mode == Mode::CacheOnly => {
            return Ok((Err(anyhow::anyhow!("stale")), Some(Unusable::OtherBuild)))
        }
        EntryRead::Damaged(_) | EntryRead::OtherBuild => None,
    };
    match (opts.mode, entry) {
        (Mode::CacheOnly, None) => {
            return Ok((
                Err(anyhow::anyhow!("not analysed")),
                Some(Unusable::Missing),
            ))
        }
        (Mode::CacheOnly, Some(e)) if e.hash != hash => {
            let why = if e.settings_hash != settings_hash {
                Unusable::OtherSettings
            } else {
                Unusable::OtherInputs
            };
            return Ok((Err(anyhow::anyhow!("stale")), Some(why)));
        }
        (Mode::CacheOnly, Some(e)) => {
            return Ok((
                match e.outcome {
                    CachedOutcome::Analysed(r) => Ok((*r, true)),
                    CachedOutcome::Failed(msg, jump) => Err(CachedFailure::error(msg, jump)),
                },
                None,
            ))
        }
        (Mode::Analyse, Some(e)) if !opts.force && e.hash == hash => {
            if let CachedOutcome::Analysed(r) = e.outcome {
                return Ok((Ok((*r, true)), None));
            }
        }
        (Mode::Analyse, _) => {}
    }
    // The record moves into the entry to be written and back out after (no copy of it).
    let (outcome, error) = match analyse_job(job, settings, contents) {
        Ok(r) => (CachedOutcome::Analysed(Box::new(r)), None),
        Err(e) => (
            CachedOutcome::Failed(format!("{e:#}"), jump_in(&e)),
            Some(e),
        ),
    };
    let entry = CacheEntry {
        hash,
        id,
        settings_hash: settings_hash.to_string(),
        outcome,
    };
    // Synced once for all trials when they are done ([`sync_in_background`]): an entry a power
    // loss empties before then is read as missing and analysed again.
    let bytes = encode_entry(&entry)?;
    base::fsio::write_atomic_deferred(&cp, &bytes)
        .with_context(|| format!("writing {}", cp.display()))?;
    let result = match (entry.outcome, error) {
        (CachedOutcome::Analysed(r), _) => Ok((*r, false)),
        (CachedOutcome::Failed(..), Some(e)) => Err(e),
        (CachedOutcome::Failed(why, jump), None) => Err(CachedFailure::error(why, jump)),
    };
    Ok((result, None))
}

/// `legspring run` (and, with [`Mode::CacheOnly`], `legspring merge`): find the trials, take
/// this run's shard, lock the output folder, analyse (or look up) every trial in parallel, then
/// write the tables, figures, page and run.json.
pub fn run(opts: RunOptions, settings: Settings, watcher: &dyn Watcher) -> Result<RunSummary> {
    let t_start = Instant::now();
    let (found, source) = discover(&opts.path)?;
    let Discovered {
        mut jobs,
        mut duplicates,
    } = found;
    jobs.sort_by(|a, b| {
        (&a.subject, &a.condition, &a.trial).cmp(&(&b.subject, &b.condition, &b.trial))
    });
    log_source(&source, &jobs, &duplicates, watcher);
    let total = jobs.len();
    if let Some((i, n)) = opts.shard {
        jobs = shard_of(jobs, i, n);
        watcher.log(
            Level::Info,
            &format!("shard {i}/{n}: {} of {total} trials", jobs.len()),
        );
    }
    std::fs::create_dir_all(opts.out.join("cache"))
        .with_context(|| format!("creating {}", opts.out.display()))?;
    // Shards write only their own cache entries (atomic, unique per trial); the assembly of the
    // report is one run's alone.
    let _lock = match opts.shard {
        Some(_) => None,
        None => Some(OutputLock::acquire(&opts.out)?),
    };
    if opts.shard.is_none() {
        let removed = crate::publish::remove_leftovers(&opts.out);
        if removed > 0 {
            watcher.log(
                Level::Info,
                &format!(
                    "removed {removed} leftover(s) of interrupted runs from {}",
                    opts.out.display()
                ),
            );
        }
    }
    if opts.mode == Mode::Analyse {
        record_input(&opts)?;
    }
    let t_work = Instant::now();
    let Processed {
        outcomes,
        mut inputs,
        unusable,
    } = process_all(&jobs, &opts, &settings, watcher)?;
    refuse_unusable(&opts, jobs.len(), unusable)?;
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
            Outcome::Skipped => {}
        }
    }
    inputs.sort();
    if let Some((i, n)) = opts.shard {
        let cache = opts.out.join("cache");
        base::fsio::sync_filesystem(&cache)
            .with_context(|| format!("syncing {}", cache.display()))?;
        watcher.log(Level::Info, &format!("shard {i}/{n} done: {} analysed, {cached} unchanged, {} failed; run `legspring merge --out {}` (or `legspring run` without --shard) when all shards are done", records.len() - cached, failures.len(), opts.out.display()));
        report_failures(&failures, watcher);
        return Ok(summary_of(jobs.len(), records.len(), cached, &failures));
    }
    let mut same = std::collections::HashSet::new();
    for (dup, first) in same_recordings(&inputs) {
        let msg =
            format!("{dup}: the same recording (byte for byte) as trial {first}: counted once");
        watcher.log(Level::Warning, &msg);
        duplicates.push(msg);
        same.insert(dup);
    }
    if !same.is_empty() {
        records.retain(|r| !same.contains(&r.id().to_string()));
        failures.retain(|f| !same.contains(&f.trial));
        inputs.retain(|(id, _, _)| !same.contains(id));
    }
    if records.is_empty() && !failures.is_empty() {
        watcher.log(
            Level::Warning,
            "every trial failed; the tables hold no stance (failures.csv says why)",
        );
    }
    // The cache entries and the input record reach the disk while the report is written;
    // the report switches in only when it is whole ([`crate::publish`]).
    if watcher.stop_requested() {
        return Err(stopped(&opts.out, jobs.len(), jobs.len()));
    }
    let synced = sync_in_background(opts.out.clone());
    let key = {
        let trial_keys: Vec<(String, String)> = inputs
            .iter()
            .map(|(id, _, k)| (id.clone(), k.clone()))
            .collect();
        let fails: Vec<(String, String, String)> = failures
            .iter()
            .map(|f| (f.trial.clone(), f.file.clone(), f.error.clone()))
            .collect();
        crate::reuse::report_key(
            &serde_json::to_string(&settings)?,
            &trial_keys,
            &fails,
            &duplicates,
        )
    };
    let published = (|| -> Result<()> {
        let (summary, place) =
            write_outputs(&opts, &mut records, &settings, &failures, &duplicates, &key)?;
        let report_unchanged = matches!(place, ReportPlace::Live(_));
        let dir = match &place {
            ReportPlace::Live(d) => d.clone(),
            ReportPlace::Staged(s) => s.dir.clone(),
        };
        write_failures(&dir.join("failures.csv"), &failures)?;
        let counts = serde_json::json!({
            "trials": total,
            "analysed": records.len() - cached,
            "unchanged_cached": cached,
            "failed": failures.len(),
            "duplicates_skipped": duplicates.len(),
            "report_unchanged": report_unchanged,
            "stances_accepted": records.iter().map(|r| r.accepted().count()).sum::<usize>(),
            "stances_rejected": records.iter().map(|r| r.analysis.stances.len() - r.accepted().count()).sum::<usize>(),
        });
        let timings = serde_json::json!({"read_and_estimate": work_s, "tables": summary.tables_s, "figures_and_page": summary.figures_s, "total": t_start.elapsed().as_secs_f64()});
        let written = write_run_json(
            &RunRecord {
                opts: &opts,
                settings: &settings,
                inputs: &inputs,
                records: &records,
                failures: &failures,
                duplicates: &duplicates,
                counts,
                summary: &summary,
                timings,
            },
            &dir,
        );
        // A staged report that is not committed removes itself when dropped.
        match place {
            ReportPlace::Staged(s) => written.and_then(|()| s.commit()),
            ReportPlace::Live(_) => written,
        }?;
        watcher.log(Level::Info, &format!(
            "{} trials ({} analysed, {cached} unchanged), {} failed; tables, figures and index.html in {}{} ({:.2} s)",
            total,
            records.len() - cached,
            failures.len(),
            opts.out.display(),
            if report_unchanged { " (unchanged: the inputs, settings and report files are those of the last run)" } else { "" },
            t_start.elapsed().as_secs_f64()
        ));
        Ok(())
    })();
    let synced = synced.wait();
    published.with_context(|| {
        format!(
            "writing the report; the previous report in {} (if any) is unchanged",
            opts.out.display()
        )
    })?;
    synced?;
    report_failures(&failures, watcher);
    Ok(summary_of(total, records.len(), cached, &failures))
}

/// Trials whose input files hold the same bytes as an earlier trial's (a copy under another
/// name, a hard link, another spelling of a path the discovery could not resolve): (the
/// later trial, the first), in trial order.
fn same_recordings(inputs: &[InputRecord]) -> Vec<(String, String)> {
    let mut first: std::collections::HashMap<Vec<&str>, &str> = std::collections::HashMap::new();
    let mut out = Vec::new();
    for (id, files, _) in inputs {
        let mut hashes: Vec<&str> = files.iter().map(|(_, h)| h.as_str()).collect();
        hashes.sort_unstable();
        match first.get(&hashes) {
            Some(f) => out.push((id.clone(), f.to_string())),
            None => {
                first.insert(hashes, id);
            }
        }
    }
    out
}

/// Says where the trials came from (and, found by the convention, which file is which trial),
/// and the duplicates left out.
fn log_source(source: &Source, jobs: &[Job], duplicates: &[String], watcher: &dyn Watcher) {
    match source {
        Source::Manifest(p) => watcher.log(
            Level::Info,
            &format!("{} trials from manifest {}", jobs.len(), p.display()),
        ),
        Source::Convention(p) => {
            watcher.log(Level::Info, &format!("{} trials found under {} by the naming convention SUBJECT/…_CONDITION_TRIAL.tsv:", jobs.len(), p.display()));
            for j in jobs {
                watcher.log(
                    Level::Detail,
                    &format!("{}  ←  {}", j.id(), j.main_file().display()),
                );
            }
        }
        Source::Single(p) => watcher.log(Level::Info, &format!("one trial {}", p.display())),
    }
    for d in duplicates {
        watcher.log(Level::Warning, d);
    }
}

/// Shard `i` of `n` (1-based) of the sorted jobs: those at positions k with k mod n = i − 1.
fn shard_of(jobs: Vec<Job>, i: usize, n: usize) -> Vec<Job> {
    jobs.into_iter()
        .enumerate()
        .filter(|(k, _)| k % n == i - 1)
        .map(|(_, j)| j)
        .collect()
}

/// A sync of the files written [`base::fsio::Durability::Deferred`] before the report (the
/// trials' cache entries, `cache/input.json`, `failures.csv`), running beside the report.
struct BackgroundSync {
    dir: PathBuf,
    handle: Option<std::thread::JoinHandle<std::io::Result<()>>>,
}

impl BackgroundSync {
    /// Waits for the sync; its error names the folder.
    fn wait(self) -> Result<()> {
        match self.handle.map(|h| h.join()) {
            None => Ok(()),
            Some(Ok(r)) => r.with_context(|| format!("syncing {}", self.dir.display())),
            Some(Err(_)) => bail!("syncing {}: the sync thread panicked", self.dir.display()),
        }
    }
}

/// Starts syncing the file system that holds `dir` on a thread of its own, so that the report is
/// written while the disk catches up (the cache's sync and failures.csv's fsync kept the report
/// waiting here; BENCHMARKS.md, issue 16).
fn sync_in_background(dir: PathBuf) -> BackgroundSync {
    let handle = dir.is_dir().then(|| {
        let d = dir.clone();
        std::thread::spawn(move || base::fsio::sync_filesystem(&d))
    });
    BackgroundSync { dir, handle }
}

/// Records where the trials came from (`cache/input.json`), so that `merge` can check the
/// cache against them.
fn record_input(opts: &RunOptions) -> Result<()> {
    let path = opts.out.join("cache").join("input.json");
    let origin = serde_json::json!({"input": opts.path});
    let bytes = serde_json::to_string_pretty(&origin)?;
    // Synced with the trials' cache entries ([`sync_in_background`]): an fsync of its own here
    // would delay the first trial.
    base::fsio::write_atomic_deferred(&path, bytes.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

/// What [`process_all`] returns: per-job outcomes in job order, the inputs' hashes, and the
/// jobs whose cache entry `merge` could not use.
struct Processed {
    outcomes: Vec<Outcome>,
    inputs: Vec<InputRecord>,
    unusable: Vec<(String, Unusable)>,
}

/// Analyses (or looks up) every job on `opts.jobs` threads, telling the watcher as each ends;
/// once the watcher asks to stop, no further job starts and the run ends [`Stopped`].
fn process_all(
    jobs: &[Job],
    opts: &RunOptions,
    settings: &Settings,
    watcher: &dyn Watcher,
) -> Result<Processed> {
    // A trial's analysis reads the ingest and estimate settings only: a report or live setting
    // changed leaves every cached trial valid (the report's own key covers all of them).
    let settings_json = serde_json::to_string(&(&settings.ingest, &settings.estimate))?;
    let settings_hash = format!(
        "{:032x}",
        xxhash_rust::xxh3::xxh3_128(settings_json.as_bytes())
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs.max(1))
        .build()
        .context("starting worker threads")?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let inputs = std::sync::Mutex::new(Vec::new());
    let unusable = std::sync::Mutex::new(Vec::new());
    let outcomes: Vec<Outcome> = pool.install(|| {
        jobs.par_iter()
            .map(|job| {
                if watcher.stop_requested() {
                    return Outcome::Skipped;
                }
                // A panic (a bug) in one trial is that trial's failure, never the run's end.
                let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    process_job(job, opts, settings, &settings_json, &settings_hash, &inputs)
                }))
                .unwrap_or_else(|p| {
                    let what = p
                        .downcast_ref::<String>()
                        .cloned()
                        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                        .unwrap_or_default();
                    Err(anyhow::anyhow!(
                        "internal error while analysing this trial (please report it): {what}"
                    ))
                });
                let res = match caught {
                    Ok((r, None)) => r,
                    Ok((r, Some(why))) => {
                        unusable
                            .lock()
                            .unwrap_or_else(|e| e.into_inner())
                            .push((job.id().to_string(), why));
                        r
                    }
                    Err(e) => Err(e),
                };
                let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                if opts.mode == Mode::Analyse {
                    let level = match &res {
                        Ok((r, _)) if r.analysis.warnings.is_empty() => Level::Info,
                        _ => Level::Warning,
                    };
                    watcher.trial_done(k, jobs.len(), &progress_line(job, &res), level);
                }
                match res {
                    Ok((r, cached)) => Outcome::Done(Box::new(r), cached),
                    Err(e) => Outcome::Failed(Failure {
                        trial: job.id().to_string(),
                        file: job.main_file().display().to_string(),
                        error: format!("{e:#}"),
                        jump: jump_in(&e),
                    }),
                }
            })
            .collect()
    });
    let skipped = outcomes
        .iter()
        .filter(|o| matches!(o, Outcome::Skipped))
        .count();
    if skipped > 0 {
        return Err(stopped(&opts.out, jobs.len() - skipped, jobs.len()));
    }
    Ok(Processed {
        outcomes,
        inputs: inputs.into_inner().unwrap_or_else(|e| e.into_inner()),
        unusable: unusable.into_inner().unwrap_or_else(|e| e.into_inner()),
    })
}

/// One trial's line in the run log: stances kept and rejected, cached or not, its warnings; or
/// why it failed.
fn progress_line(job: &Job, res: &Result<(TrialRecord, bool)>) -> String {
    match res {
        Ok((r, cached)) => {
            let mut m = format!(
                "{}: {} stances, {} contacts rejected{}",
                job.id(),
                r.analysis.accepted().count(),
                r.analysis.stances.len() - r.analysis.accepted().count(),
                if *cached { " (unchanged, cached)" } else { "" }
            );
            for w in &r.analysis.warnings {
                m += &format!("\n  warning: {w}");
            }
            m
        }
        Err(e) => format!("{}: FAILED: {e:#}", job.id()),
    }
}

/// Refuses (for `merge`) when any trial had no usable cache entry, naming up to 50 of them.
fn refuse_unusable(
    opts: &RunOptions,
    n_jobs: usize,
    mut unusable: Vec<(String, Unusable)>,
) -> Result<()> {
    if unusable.is_empty() {
        return Ok(());
    }
    unusable.sort_by(|a, b| a.0.cmp(&b.0));
    let mut msg = format!(
        "{}: {} of {} trials have no usable result in {}; run the missing shards (or `legspring run` without --shard) with the same settings first:",
        opts.path.display(),
        unusable.len(),
        n_jobs,
        opts.out.join("cache").display()
    );
    for (id, why) in unusable.iter().take(50) {
        msg += &format!(
            "\n  {id}: {}",
            match why {
                Unusable::Missing => "not analysed (shard missing or still running)".into(),
                Unusable::OtherSettings => "stale: analysed with other settings".into(),
                Unusable::OtherInputs =>
                    "stale: its input files changed since it was analysed".into(),
                Unusable::OtherBuild => "stale: analysed by another build of legspring".into(),
                Unusable::Damaged(why) =>
                    format!("damaged cache entry {why}: run `legspring run` on it again"),
            }
        );
    }
    if unusable.len() > 50 {
        msg += &format!("\n  … and {} more", unusable.len() - 50);
    }
    bail!(msg)
}

/// What run.json records.
struct RunRecord<'a> {
    opts: &'a RunOptions,
    settings: &'a Settings,
    inputs: &'a [InputRecord],
    records: &'a [TrialRecord],
    failures: &'a [Failure],
    duplicates: &'a [String],
    counts: serde_json::Value,
    summary: &'a report::ReportSummary,
    timings: serde_json::Value,
}

/// Writes run.json: version, command, settings, every input with its hash, counts, each trial's
/// calibration sources (body weight, l_init, CoM), failures,
/// warnings, duplicates, grouping, filter, timings, peak memory.
fn write_run_json(r: &RunRecord, dir: &Path) -> Result<()> {
    let warnings: Vec<serde_json::Value> = r
        .records
        .iter()
        .flat_map(|t| {
            t.analysis
                .warnings
                .iter()
                .map(move |w| serde_json::json!({"trial": t.id().to_string(), "warning": w}))
        })
        .collect();
    let run = serde_json::json!({
        "legspring_version": env!("CARGO_PKG_VERSION"),
        "legspring_build": crate::BUILD,
        "command": match r.opts.mode { Mode::Analyse => "run", Mode::CacheOnly => "merge" },
        "input": r.opts.path,
        "settings": r.settings,
        "method": r.settings.estimate.method.name(),
        "inputs": r.inputs.iter().map(|(id, files, _)| serde_json::json!({"trial": id, "files": files.iter().map(|(p, h)| serde_json::json!({"path": p, "xxh3_128": h})).collect::<Vec<_>>()})).collect::<Vec<_>>(),
        "counts": r.counts,
        "calibration": r.records.iter().map(|t| {
            let mut c = serde_json::json!({"trial": t.id().to_string(), "l_init_source": t.analysis.trace.l_init_source});
            if let (Some(c), serde_json::Value::Object(d)) = (c.as_object_mut(), serde_json::json!(t.analysis.diagnostics())) {
                c.extend(d);
            }
            c
        }).collect::<Vec<_>>(),
        "failures": r.failures,
        "warnings": warnings,
        "duplicates": r.duplicates,
        "grouping": r.summary.grouping,
        "filter": r.records.first().map(|t| t.analysis.filter.clone()),
        "timings_s": r.timings,
        "jobs": r.opts.jobs,
        "peak_rss_mb": peak_rss_mb(),
    });
    let path = dir.join("run.json");
    base::fsio::write_atomic(&path, serde_json::to_string_pretty(&run)?.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

/// A lock on an output folder for the assembly of its report: an OS lock (`flock`, through
/// `File::try_lock`) on `.legspring.lock`, which names its holder (host and process). The
/// file is never removed, so there is no read-remove-create race: two runs cannot both hold
/// it, and a lock whose holder died is released by the kernel with the holder's descriptor.
struct OutputLock {
    _file: std::fs::File,
}

impl OutputLock {
    fn acquire(out: &Path) -> Result<OutputLock> {
        use std::io::{Read, Seek, Write};
        let path = out.join(".legspring.lock");
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .with_context(|| format!("opening {}", path.display()))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = (&file).take(200).read_to_string(&mut holder);
                let holder = holder.trim();
                bail!(
                    "{}: another legspring run ({}) is writing this output folder; wait for it to end, or choose another --out",
                    out.display(),
                    if holder.is_empty() { "holder not yet named" } else { holder }
                );
            }
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(e).with_context(|| format!("locking {}", path.display()))
            }
        }
        let me = format!(
            "host {}, process {}",
            base::fsio::host_name(),
            std::process::id()
        );
        file.set_len(0)
            .and_then(|_| file.rewind())
            .and_then(|_| file.write_all(me.as_bytes()))
            .with_context(|| format!("writing {}", path.display()))?;
        Ok(OutputLock { _file: file })
    }
}

/// Peak resident memory of this process, MB (Linux `VmHWM`; `None` elsewhere).
fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// Where a run's report is: the live one, reused, or a new one written beside it.
enum ReportPlace {
    /// The live report, made from the same key and unchanged.
    Live(PathBuf),
    /// A new report, not yet switched in.
    Staged(crate::publish::Staging),
}

/// Writes the report into a new folder beside the live one, unless (without `--force`) the
/// live one was made from the same `key` and its files are unchanged; says which.
fn write_outputs(
    opts: &RunOptions,
    records: &mut [TrialRecord],
    settings: &Settings,
    failures: &[Failure],
    duplicates: &[String],
    key: &str,
) -> Result<(report::ReportSummary, ReportPlace)> {
    let out = opts.out.as_path();
    let prepared = report::prepare(records, &settings.report);
    if let Some(live) = crate::publish::live(out).filter(|_| !opts.force) {
        if let Some(summary) = crate::reuse::reusable(out, &live, key) {
            return Ok((summary, ReportPlace::Live(live)));
        }
    }
    crate::reuse::forget(out)?;
    let fails: Vec<report::jumps::FailedTrial> = failures
        .iter()
        .map(|f| report::jumps::FailedTrial {
            trial: f.trial.clone(),
            reason: format!("{} — {}", f.file, f.error),
            jump: f.jump.as_deref().cloned(),
        })
        .collect();
    let mut notes = vec![format!(
        "{} trials, {} subjects; weighting {}; filter: {}",
        records.len(),
        {
            let mut s: Vec<&str> = records.iter().map(|r| r.subject.as_str()).collect();
            s.sort();
            s.dedup();
            s.len()
        },
        settings.report.weighting.describe(),
        records
            .first()
            .map(|r| r.analysis.filter.as_str())
            .unwrap_or("")
    )];
    notes.extend(
        duplicates
            .iter()
            .map(|d| format!("Duplicate input skipped: {d}")),
    );
    if let Some(hz) = settings.estimate.mains_hum.frequency_hz() {
        notes.push(format!(
            "Mains hum at {hz} Hz taken out of the unfiltered force, fitted flight by flight, before the events were placed (estimate.mains_hum; assumes the hum's phase holds for half a stance)."
        ));
    }
    let staging = crate::publish::Staging::begin(out)?;
    let written = report::write_report(
        records,
        &prepared,
        &settings.report,
        &staging.dir,
        &fails,
        &notes,
        Some(&crate::predict::predict),
    )
    .map_err(anyhow::Error::from)
    .and_then(|summary| {
        crate::reuse::remember(out, &staging.dir, key, &summary)?;
        Ok(summary)
    });
    // On an error the staging folder is dropped, and so removed.
    written.map(|summary| (summary, ReportPlace::Staged(staging)))
}

fn write_failures(path: &Path, failures: &[Failure]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["trial", "file", "error"])?;
    for f in failures {
        let cells = [&f.trial, &f.file, &f.error].map(|c| report::csv::spreadsheet_text(c));
        w.write_record(cells.iter().map(|c| c.as_bytes()))?;
    }
    let bytes = w.into_inner().context("writing failures.csv")?;
    // Synced by the run's [`sync_in_background`], before run.json.
    base::fsio::write_atomic_deferred(path, &bytes)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

fn report_failures(failures: &[Failure], watcher: &dyn Watcher) {
    if failures.is_empty() {
        return;
    }
    watcher.log(
        Level::Warning,
        &format!("{} trial(s) failed:", failures.len()),
    );
    for f in failures {
        watcher.log(Level::Detail, &format!("{}: {}", f.trial, f.error));
    }
}

/// The error of a run its watcher stopped after `done` of `total` trials: what finished is
/// kept, its cache entries synced to disk first.
fn stopped(out: &Path, done: usize, total: usize) -> anyhow::Error {
    let cache = out.join("cache");
    match base::fsio::sync_filesystem(&cache) {
        Ok(()) => Stopped { done, total }.into(),
        Err(e) => anyhow::Error::new(e).context(format!("syncing {}", cache.display())),
    }
}

/// The counts of a finished run.
fn summary_of(trials: usize, results: usize, cached: usize, failures: &[Failure]) -> RunSummary {
    RunSummary {
        trials,
        analysed: results - cached,
        cached,
        failed: failures.len(),
    }
}

/// `legspring merge`: builds the report from the cache entries of earlier (sharded) runs in
/// `out`, for the trials that the recorded input (`cache/input.json`) holds now. Refuses, naming
/// them, when any trial has no entry or a stale one (other settings, edited inputs).
pub fn merge(
    out: &Path,
    settings: Settings,
    jobs: usize,
    watcher: &dyn Watcher,
) -> Result<RunSummary> {
    let origin = out.join("cache").join("input.json");
    let text = base::fsio::read_input(&origin, MAX_SIDE_FILE_BYTES).with_context(|| {
        format!(
            "{}: cannot read; `merge` assembles what `legspring run … --shard I/N --out {}` wrote",
            origin.display(),
            out.display()
        )
    })?;
    let v: serde_json::Value = serde_json::from_slice(&text)
        .with_context(|| format!("{}: not a legspring cache record", origin.display()))?;
    let input = v["input"]
        .as_str()
        .with_context(|| format!("{}: no `input` path", origin.display()))?;
    let summary = run(
        RunOptions {
            path: PathBuf::from(input),
            out: out.to_path_buf(),
            jobs,
            shard: None,
            force: false,
            mode: Mode::CacheOnly,
        },
        settings,
        watcher,
    )?;
    watcher.log(Level::Info, &format!("merged into {}", out.display()));
    Ok(summary)
}

/// One core's time per trial of the cached run (read, calibrate, estimate, cache: 126 ms for a
/// 30 s, 1 kHz trial, BENCHMARKS.md), s, rounded up.
pub const CORE_S_PER_TRIAL: f64 = 0.13;
/// The least work an array task is given, s of wall time: less and the scheduler's start-up
/// and each shard's reading of the cohort outweigh it.
pub const MIN_TASK_S: f64 = 60.0;

/// Array tasks for a cohort of `trials` on tasks of `cpus` cores each: as many as give every
/// task at least [`MIN_TASK_S`] of work, from 1 to 1 000.
pub fn tasks_for(trials: usize, cpus: usize) -> usize {
    let wall_s = trials as f64 * CORE_S_PER_TRIAL / cpus.max(1) as f64;
    ((wall_s / MIN_TASK_S).floor() as usize).clamp(1, 1000)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A failed trial's entry (small, but through the same encoding as an analysed one).
    fn entry() -> CacheEntry {
        CacheEntry {
            hash: "ab".into(),
            id: ["S01".into(), "2.2".into(), "1".into()],
            settings_hash: "cd".into(),
            outcome: CachedOutcome::Failed("no contacts".into(), None),
        }
    }

    #[test]
    fn an_entry_reads_back_and_a_damaged_or_foreign_one_is_refused() {
        let bytes = encode_entry(&entry()).unwrap();
        let back = decode_entry(&bytes).unwrap();
        assert_eq!((back.hash, back.id), (entry().hash, entry().id));
        // Every byte flipped in turn, and every cut: refused, never read.
        for i in 0..bytes.len() {
            let mut b = bytes.clone();
            b[i] ^= 0x20;
            assert!(decode_entry(&b).is_err(), "byte {i} flipped");
            assert!(decode_entry(&bytes[..i]).is_err(), "cut at {i}");
        }
        // Another build's entry, its checksum right: refused before its fields are read.
        let other = crate::BUILD.replace('+', "-");
        let start = ENTRY_MAGIC.len() + 16 + 4;
        let mut b = bytes.clone();
        b[start..start + other.len()].copy_from_slice(other.as_bytes());
        let sum = xxhash_rust::xxh3::xxh3_128(&b[ENTRY_MAGIC.len() + 16..]);
        b[ENTRY_MAGIC.len()..ENTRY_MAGIC.len() + 16].copy_from_slice(&sum.to_le_bytes());
        assert!(matches!(decode_entry(&b), Err(Undecodable::OtherBuild)));
    }

    #[test]
    fn array_tasks_give_each_at_least_a_minute_of_work() {
        // 10 000 trials × 0.13 s on 2 cores is 650 s: 10 tasks of 65 s.
        assert_eq!(tasks_for(10_000, 2), 10);
        assert_eq!(tasks_for(100, 2), 1);
        assert_eq!(tasks_for(0, 4), 1);
        assert_eq!(tasks_for(10_000_000, 1), 1000);
    }

    #[test]
    fn the_output_lock_is_held_by_one_taker_at_a_time_over_a_stale_file() {
        use std::sync::atomic::{AtomicUsize, Ordering};
        let d = std::env::temp_dir().join(format!("legspring-lock-race-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join(".legspring.lock"), "host gone, process 999999999").unwrap();
        let (holders, most, taken) = (
            AtomicUsize::new(0),
            AtomicUsize::new(0),
            AtomicUsize::new(0),
        );
        std::thread::scope(|s| {
            for _ in 0..8 {
                s.spawn(|| {
                    for _ in 0..200 {
                        if let Ok(lock) = OutputLock::acquire(&d) {
                            let now = holders.fetch_add(1, Ordering::SeqCst) + 1;
                            most.fetch_max(now, Ordering::SeqCst);
                            taken.fetch_add(1, Ordering::SeqCst);
                            std::thread::yield_now();
                            holders.fetch_sub(1, Ordering::SeqCst);
                            drop(lock);
                        }
                    }
                });
            }
        });
        assert_eq!(
            most.load(Ordering::SeqCst),
            1,
            "two takers held the lock at once"
        );
        assert!(
            taken.load(Ordering::SeqCst) > 0,
            "nobody took the stale lock"
        );
        let holder = std::fs::read_to_string(d.join(".legspring.lock")).unwrap();
        assert!(holder.contains(&std::process::id().to_string()), "{holder}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
