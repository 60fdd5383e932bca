//! Helpers: temporary folders, simulated cohorts, running the binary, reading CSV tables.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A fresh temporary folder for one test.
pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("legspring-e2e-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The binary.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_legspring"))
}

/// Runs the binary with arguments; returns its output.
pub fn legspring(args: &[&str]) -> Output {
    bin()
        .args(args)
        .output()
        .expect("the legspring binary runs")
}

/// Runs the binary and asserts it succeeded, showing its stderr when it did not.
pub fn legspring_ok(args: &[&str]) -> Output {
    let out = legspring(args);
    assert!(
        out.status.success(),
        "legspring {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Runs the committed sample into `out` with these `--set` overrides, asserting it succeeds.
pub fn run_sample(out: &Path, sets: &[&str]) -> Output {
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/sample");
    let mut args = vec![
        "run",
        sample.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    for s in sets {
        args.extend(["--set", s]);
    }
    legspring_ok(&args)
}

/// Simulates a small cohort: 4 subjects (2 strategies at 1.2 Hz) × the given conditions.
pub fn cohort(dir: &Path, conditions: &str, seconds: &str) {
    let out = legspring(&[
        "simulate",
        "--out",
        dir.to_str().unwrap(),
        "--subjects",
        "4",
        "--conditions",
        conditions,
        "--seconds",
        seconds,
        "--plate-offset-n",
        "5",
        "--seed",
        "11",
    ]);
    assert!(
        out.status.success(),
        "simulate failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Simulates a small cohort: 2 subjects at 2.2 Hz, 10 s trials, with `seed` and any further
/// `simulate` flags (a format, a marker set).
pub fn small_cohort(dir: &Path, seed: &str, extra: &[&str]) {
    let mut args = vec![
        "simulate",
        "--out",
        dir.to_str().unwrap(),
        "--subjects",
        "2",
        "--conditions",
        "2.2",
        "--seconds",
        "10",
        "--seed",
        seed,
    ];
    args.extend_from_slice(extra);
    legspring_ok(&args);
}

/// A CSV file as header + rows of strings.
pub fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut rd = csv::Reader::from_reader(text.as_bytes());
    let header = rd.headers().unwrap().iter().map(String::from).collect();
    let rows = rd
        .records()
        .map(|r| r.unwrap().iter().map(String::from).collect())
        .collect();
    (header, rows)
}

/// Column index by name.
pub fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

/// The output tables' file names.
pub const TABLES: [&str; 10] = [
    "profiles.csv",
    "profiles.parquet",
    "stances.csv",
    "stances.parquet",
    "conditions.csv",
    "conditions.parquet",
    "subjects.csv",
    "subjects.parquet",
    "summary.csv",
    "summary.parquet",
];

/// Replaces (or creates) `path` with a FIFO.
pub fn mkfifo(path: &Path) {
    let _ = std::fs::remove_file(path);
    assert!(Command::new("mkfifo").arg(path).status().unwrap().success());
}
