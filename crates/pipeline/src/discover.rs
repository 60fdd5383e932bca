//! Finding the trials of a run: a single trial, a `trials.csv` manifest, or a folder searched
//! by the naming convention `SUBJECT/…_CONDITION_TRIAL.tsv` (or `.tsv.gz`, `.c3d`).

use anyhow::{bail, Context, Result};
use ingest::TrialFiles;
use std::path::{Path, PathBuf};

/// One trial to analyse.
#[derive(Debug, Clone)]
pub struct Job {
    /// Subject id.
    pub subject: String,
    /// Condition label.
    pub condition: String,
    /// Trial label.
    pub trial: String,
    /// Its files.
    pub files: TrialFiles,
    /// Mass from the manifest, kg.
    pub mass_kg: Option<f64>,
}

impl Job {
    /// The trial's identity (shown as `subject/condition/trial`).
    pub fn id(&self) -> base::identity::TrialId {
        base::identity::TrialId::new(&self.subject, &self.condition, &self.trial)
    }
    /// Every input file.
    pub fn inputs(&self) -> Vec<PathBuf> {
        self.files.paths()
    }
    /// The first input (for messages).
    pub fn main_file(&self) -> PathBuf {
        self.inputs().into_iter().next().unwrap_or_default()
    }
}

/// The trials found, and the duplicates left out (each a message naming both files).
#[derive(Debug, Default)]
pub struct Discovered {
    /// One job per trial identity.
    pub jobs: Vec<Job>,
    /// Duplicates skipped: the same identity or the same files twice.
    pub duplicates: Vec<String>,
}

/// Keeps the first job of each identity (subject/condition/trial) and of each set of files,
/// files compared by their canonical paths (so `S01/../S01/x` and a linked folder are the
/// file itself); reports the others. (The same recording in other files, a copy or a hard
/// link, is found by content when the run hashes its inputs.)
fn dedup(jobs: Vec<Job>) -> Discovered {
    let mut seen_id = std::collections::HashMap::new();
    let mut seen_files = std::collections::HashMap::new();
    let mut out = Discovered::default();
    for j in jobs {
        let files: Vec<PathBuf> = j
            .inputs()
            .into_iter()
            .map(|p| std::fs::canonicalize(&p).unwrap_or(p))
            .collect();
        if let Some(first) = seen_files.get(&files) {
            out.duplicates.push(format!(
                "{}: the same files as trial {first} ({}): counted once",
                j.id(),
                j.main_file().display()
            ));
            continue;
        }
        if let Some(first) = seen_id.get(&j.id()) {
            out.duplicates.push(format!(
                "{}: a second trial with this subject, condition and trial ({}; kept {}): skipped — rename one to keep both",
                j.id(),
                j.main_file().display(),
                first
            ));
            continue;
        }
        seen_id.insert(j.id(), j.main_file().display().to_string());
        seen_files.insert(files, j.id());
        out.jobs.push(j);
    }
    out
}

/// How the trials were found (for the log).
pub enum Source {
    /// From a manifest.
    Manifest(PathBuf),
    /// By the naming convention under a folder.
    Convention(PathBuf),
    /// A single trial.
    Single(PathBuf),
}

/// Subject, condition and trial from a path by the naming convention (`ingest::naming`).
pub fn labels_from_name(path: &Path) -> (String, String, String) {
    let l = ingest::naming::labels_from_path(path);
    (l.subject, l.condition, l.trial)
}

/// Collects trial files under `dir`, sorted; folders reached twice (through symbolic links)
/// are walked once, so a link loop cannot hang the search.
fn walk(
    dir: &Path,
    out: &mut Vec<PathBuf>,
    seen: &mut std::collections::HashSet<PathBuf>,
) -> Result<()> {
    let real =
        std::fs::canonicalize(dir).with_context(|| format!("reading folder {}", dir.display()))?;
    if !seen.insert(real) {
        return Ok(());
    }
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading folder {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            walk(&p, out, seen)?;
        } else if ingest::formats::registry::is_main_file(&p) {
            out.push(p);
        }
    }
    Ok(())
}

/// Largest manifest read, bytes (a 100 000-trial manifest is ≈ 10 MB).
const MAX_MANIFEST_BYTES: u64 = 64 << 20;

/// Reads a `trials.csv` manifest (`ingest::manifest`) into jobs, paths relative to it.
pub fn read_manifest(path: &Path) -> Result<Vec<Job>> {
    let base = path.parent().unwrap_or(Path::new("."));
    let bytes = base::fsio::read_input(path, MAX_MANIFEST_BYTES)
        .with_context(|| format!("reading manifest {}", path.display()))?;
    let rows = ingest::manifest::parse(path, &bytes)?;
    rows.into_iter()
        .map(|r| {
            let files = TrialFiles::from_manifest(
                (!r.markers.is_empty()).then(|| base.join(&r.markers)),
                r.force.iter().map(|f| base.join(f)).collect(),
            )
            .with_context(|| format!("{}, line {}", path.display(), r.line))?;
            Ok(Job {
                subject: r.subject,
                condition: r.condition,
                trial: r.trial,
                files,
                mass_kg: r.mass_kg,
            })
        })
        .collect()
}

/// Finds the trials under `path`, duplicates removed and reported.
pub fn discover(path: &Path) -> Result<(Discovered, Source)> {
    let (jobs, source) = discover_all(path)?;
    Ok((dedup(jobs), source))
}

fn discover_all(path: &Path) -> Result<(Vec<Job>, Source)> {
    if path.is_file() {
        let files = TrialFiles::discover(path)?;
        let (subject, condition, trial) = labels_from_name(path);
        return Ok((
            vec![Job {
                subject,
                condition,
                trial,
                files,
                mass_kg: None,
            }],
            Source::Single(path.to_path_buf()),
        ));
    }
    if !path.is_dir() {
        bail!("{}: no such file or folder", path.display());
    }
    let manifest = path.join("trials.csv");
    if manifest.is_file() {
        return Ok((read_manifest(&manifest)?, Source::Manifest(manifest)));
    }
    let mut found = Vec::new();
    walk(path, &mut found, &mut Default::default())?;
    let mut jobs = Vec::new();
    for p in found {
        let (subject, condition, trial) = labels_from_name(&p);
        // A marker file without a force file beside it is reported as a failed trial.
        let files = TrialFiles::discover(&p).unwrap_or(TrialFiles::Qtm {
            markers: Some(p.clone()),
            force: vec![],
        });
        jobs.push(Job {
            subject,
            condition,
            trial,
            files,
            mass_kg: None,
        });
    }
    if jobs.is_empty() {
        bail!("{}: no trials found: expected a trials.csv manifest or files named SUBJECT/…_CONDITION_TRIAL.tsv (.tsv.gz, .c3d)", path.display());
    }
    Ok((jobs, Source::Convention(path.to_path_buf())))
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn naming_convention() {
        assert_eq!(
            labels_from_name(Path::new("/d/S03/S03_1.8_2.tsv.gz")),
            ("S03".into(), "1.8".into(), "2".into())
        );
    }
}
