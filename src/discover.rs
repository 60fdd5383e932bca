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
    /// `subject/condition/trial`.
    pub fn id(&self) -> String {
        format!("{}/{}/{}", self.subject, self.condition, self.trial)
    }
    /// Every input file.
    pub fn inputs(&self) -> Vec<PathBuf> {
        match &self.files {
            TrialFiles::Qtm { markers, force } => {
                markers.iter().chain(force.iter()).cloned().collect()
            }
            TrialFiles::C3d(p) => vec![p.clone()],
        }
    }
    /// The first input (for messages).
    pub fn main_file(&self) -> PathBuf {
        self.inputs().into_iter().next().unwrap_or_default()
    }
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

/// Subject, condition and trial from a path by the naming convention: subject = the parent
/// folder, condition and trial = the last two `_`-separated fields of the file stem.
pub fn labels_from_name(path: &Path) -> (String, String, String) {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("trial");
    let lower = name.to_lowercase();
    let stem_len = [".tsv.gz", ".tsv", ".c3d"]
        .iter()
        .find(|e| lower.ends_with(*e))
        .map_or(name.len(), |e| name.len() - e.len());
    let stem = &name[..stem_len];
    let subject = path
        .parent()
        .and_then(|p| p.file_name())
        .and_then(|n| n.to_str())
        .unwrap_or("subject")
        .to_string();
    let parts: Vec<&str> = stem.split('_').collect();
    if parts.len() >= 3 {
        (
            subject,
            parts[parts.len() - 2].to_string(),
            parts[parts.len() - 1].to_string(),
        )
    } else {
        (subject, "unknown".into(), stem.to_string())
    }
}

fn is_trial_file(p: &Path) -> bool {
    let n = p
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("")
        .to_lowercase();
    if n.starts_with('.') {
        return false;
    }
    if n.ends_with(".c3d") {
        return true;
    }
    let stem = n.trim_end_matches(".gz");
    stem.ends_with(".tsv")
        && !stem
            .trim_end_matches(".tsv")
            .rsplit_once("_f_")
            .is_some_and(|(_, k)| k.chars().all(|c| c.is_ascii_digit()))
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading folder {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            walk(&p, out)?;
        } else if is_trial_file(&p) {
            out.push(p);
        }
    }
    Ok(())
}

/// Parses a `trials.csv` manifest (paths relative to it).
pub fn read_manifest(path: &Path) -> Result<Vec<Job>> {
    let base = path.parent().unwrap_or(Path::new("."));
    let mut rd = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("reading manifest {}", path.display()))?;
    let headers = rd
        .headers()
        .with_context(|| format!("{}: reading the header line", path.display()))?
        .clone();
    let col = |name: &str| headers.iter().position(|h| h == name);
    let need = ["subject", "condition", "trial", "markers", "force"];
    let mut idx = [0usize; 5];
    for (k, n) in need.iter().enumerate() {
        idx[k] = col(n).with_context(|| format!("{}: line 1: expected a `{n}` column (columns: subject,condition,trial,markers,force[,mass_kg]), found {:?}", path.display(), headers.iter().collect::<Vec<_>>()))?;
    }
    let mass_col = col("mass_kg");
    let mut jobs = Vec::new();
    for (i, rec) in rd.records().enumerate() {
        let line = i + 2;
        let rec = rec.with_context(|| format!("{}: line {line}", path.display()))?;
        let get = |k: usize| rec.get(idx[k]).unwrap_or("").to_string();
        let (markers, force) = (get(3), get(4));
        if force.is_empty() {
            bail!(
                "{}: line {line}: expected a force file in column `force`, found an empty field",
                path.display()
            );
        }
        let force_p = base.join(&force);
        let files = if force.to_lowercase().ends_with(".c3d") {
            TrialFiles::C3d(force_p)
        } else {
            TrialFiles::Qtm {
                markers: (!markers.is_empty()).then(|| base.join(&markers)),
                force: vec![force_p],
            }
        };
        let mass_kg = match mass_col.and_then(|c| rec.get(c)).filter(|s| !s.is_empty()) {
            Some(s) => Some(
                s.parse::<f64>()
                    .ok()
                    .filter(|m| *m > 0.0)
                    .with_context(|| {
                        format!(
                            "{}: line {line}: expected a positive number in `mass_kg`, found `{s}`",
                            path.display()
                        )
                    })?,
            ),
            None => None,
        };
        jobs.push(Job {
            subject: get(0),
            condition: get(1),
            trial: get(2),
            files,
            mass_kg,
        });
    }
    Ok(jobs)
}

/// Finds the trials under `path`.
pub fn discover(path: &Path) -> Result<(Vec<Job>, Source)> {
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
    walk(path, &mut found)?;
    let mut jobs = Vec::new();
    for p in found {
        let (subject, condition, trial) = labels_from_name(&p);
        let files = if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("c3d")) {
            TrialFiles::C3d(p.clone())
        } else {
            // A marker file without a force export beside it is reported as a failed trial.
            TrialFiles::discover(&p).unwrap_or(TrialFiles::Qtm {
                markers: Some(p.clone()),
                force: vec![],
            })
        };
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
        assert_eq!(
            labels_from_name(Path::new("/d/P1/hop_preferred_1.c3d")),
            ("P1".into(), "preferred".into(), "1".into())
        );
        assert_eq!(
            labels_from_name(Path::new("/d/P1/x.tsv")),
            ("P1".into(), "unknown".into(), "x".into())
        );
        assert!(
            is_trial_file(Path::new("a/S01_1.2_1.tsv"))
                && !is_trial_file(Path::new("a/S01_1.2_1_f_1.tsv"))
        );
    }
}
