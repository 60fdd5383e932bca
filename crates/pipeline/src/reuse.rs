//! Skipping a report whose inputs did not change: `cache/report.json` keeps the key of
//! everything the report is made from (settings, version, every trial's cache key, failures,
//! duplicates), the xxh3-128 of every file the report wrote, and what run.json needs from it.
//! A later run with the same key, whose output files are still exactly those, writes nothing
//! but run.json.

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use xxhash_rust::xxh3::xxh3_128;

/// What is kept of a written report.
#[derive(Serialize, Deserialize)]
struct ReportEntry {
    /// The key of the report's inputs.
    key: String,
    /// Every report file (path relative to the output folder, `/`-separated) → xxh3-128.
    files: BTreeMap<String, String>,
    /// The grouping decisions (for run.json).
    grouping: Vec<report::grouping::GroupingOutcome>,
    /// Tables written (stems).
    tables: Vec<String>,
    /// Figures written.
    figures: Vec<String>,
}

/// The report's cache record in `out`.
fn entry_path(out: &Path) -> std::path::PathBuf {
    out.join("cache").join("report.json")
}

/// Files of `out` that are not the report's: the cache, run.json and failures.csv (written by
/// every run), the lock, and temporary files of atomic writes.
fn is_report_file(rel: &str) -> bool {
    let name = rel.rsplit('/').next().unwrap_or(rel);
    !(rel.starts_with("cache/")
        || rel == "run.json"
        || rel == "failures.csv"
        || name.starts_with('.'))
}

/// Every report file under the report folder `out` with its xxh3-128, in path order (hashed in parallel).
fn fingerprint(out: &Path) -> Result<BTreeMap<String, String>> {
    use rayon::prelude::*;
    let mut files = Vec::new();
    let mut stack = vec![out.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).with_context(|| format!("listing {}", dir.display()))? {
            let e = e.with_context(|| format!("listing {}", dir.display()))?;
            let path = e.path();
            let rel = path
                .strip_prefix(out)
                .unwrap_or(&path)
                .components()
                .map(|c| c.as_os_str().to_string_lossy())
                .collect::<Vec<_>>()
                .join("/");
            let kind = e
                .file_type()
                .with_context(|| format!("reading {}", path.display()))?;
            if kind.is_dir() {
                if rel != "cache" {
                    stack.push(path);
                }
            } else if is_report_file(&rel) {
                files.push((rel, path));
            }
        }
    }
    files
        .into_par_iter()
        .map(|(rel, path)| Ok((rel, file_hash(&path)?)))
        .collect()
}

/// The xxh3-128 of a file, read in 1 MiB pieces (a 1 000-trial profiles table is ~1 GB).
fn file_hash(path: &Path) -> Result<String> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).with_context(|| format!("reading {}", path.display()))?;
    let len = f.metadata().map_or(0, |m| m.len());
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    // One piece more than the file, so that a small file is read in one call and seen to end.
    let mut buf = vec![0u8; (len as usize).saturating_add(1).min(1 << 20)];
    loop {
        let n = f
            .read(&mut buf)
            .with_context(|| format!("reading {}", path.display()))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(format!("{:032x}", h.digest128()))
}

/// The key of a report: what it is made from, in a fixed order.
pub fn report_key(
    settings_json: &str,
    trial_keys: &[(String, String)],
    failures: &[(String, String, String)],
    duplicates: &[String],
) -> String {
    let mut all = format!("legspring {} report\n{settings_json}\n", crate::BUILD);
    for (id, key) in trial_keys {
        all += &format!("trial\t{id}\t{key}\n");
    }
    for (trial, file, error) in failures {
        all += &format!("failed\t{trial}\t{file}\t{error}\n");
    }
    for d in duplicates {
        all += &format!("duplicate\t{d}\n");
    }
    format!("{:032x}", xxh3_128(all.as_bytes()))
}

/// The summary of the report in `out` when it was made from `key` and its files are unchanged;
/// `None` otherwise (no record, another key, a file missing, added or edited).
pub fn reusable(out: &Path, report_dir: &Path, key: &str) -> Option<report::ReportSummary> {
    let bytes = base::fsio::read_input(&entry_path(out), crate::run::MAX_SIDE_FILE_BYTES).ok()?;
    let e: ReportEntry = serde_json::from_slice(&bytes).ok()?;
    if e.key != key || fingerprint(report_dir).ok()? != e.files {
        return None;
    }
    Some(report::ReportSummary {
        grouping: e.grouping,
        tables: e.tables,
        figures: e.figures,
        tables_s: 0.0,
        figures_s: 0.0,
    })
}

/// Forgets the report record of `out` (before a report is written, so that an interrupted one
/// is never taken for complete).
pub fn forget(out: &Path) -> Result<()> {
    match std::fs::remove_file(entry_path(out)) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            Err(e).with_context(|| format!("removing {}", entry_path(out).display()))
        }
        _ => Ok(()),
    }
}

/// Records the report just written to `report_dir` (in `out`) under `key`.
pub fn remember(
    out: &Path,
    report_dir: &Path,
    key: &str,
    summary: &report::ReportSummary,
) -> Result<()> {
    let e = ReportEntry {
        key: key.to_string(),
        files: fingerprint(report_dir)?,
        grouping: summary.grouping.clone(),
        tables: summary.tables.clone(),
        figures: summary.figures.clone(),
    };
    let path = entry_path(out);
    base::fsio::write_atomic(&path, &serde_json::to_vec_pretty(&e)?)
        .with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_report_files_exclude_the_cache_run_json_and_temporaries() {
        assert!(is_report_file("profiles.csv"));
        assert!(is_report_file("figures/fig4_2b_force.svg"));
        assert!(is_report_file("trials/S01_2.2_1.html"));
        assert!(!is_report_file("cache/report.json"));
        assert!(!is_report_file("run.json"));
        assert!(!is_report_file("failures.csv"));
        assert!(!is_report_file(".legspring.lock"));
        assert!(!is_report_file("figures/.fig.svg.tmp123"));
    }

    #[test]
    fn a_file_is_hashed_in_pieces_as_in_one() {
        let p = std::env::temp_dir().join(format!("legspring-hash-{}", std::process::id()));
        let bytes: Vec<u8> = (0..3_000_001u32).map(|i| (i * 7 % 251) as u8).collect();
        std::fs::write(&p, &bytes).unwrap();
        assert_eq!(file_hash(&p).unwrap(), format!("{:032x}", xxh3_128(&bytes)));
        let _ = std::fs::remove_file(&p);
    }

    #[test]
    fn the_key_changes_with_each_input() {
        let t = vec![("S01/2.2/1".to_string(), "ab".to_string())];
        let base = report_key("{}", &t, &[], &[]);
        assert_eq!(base, report_key("{}", &t, &[], &[]));
        assert_ne!(base, report_key("{\"x\":1}", &t, &[], &[]));
        let t2 = vec![("S01/2.2/1".to_string(), "ac".to_string())];
        assert_ne!(base, report_key("{}", &t2, &[], &[]));
        let f = vec![("S02/2.2/1".into(), "f.tsv".into(), "bad".into())];
        assert_ne!(base, report_key("{}", &t, &f, &[]));
        assert_ne!(base, report_key("{}", &t, &[], &["dup".into()]));
    }
}
