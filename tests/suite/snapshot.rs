//! Snapshot of the subjects table for a small deterministic cohort, and a single-trial run.
//! Set LEGSPRING_UPDATE_SNAPSHOTS=1 to rewrite the snapshot after an intended change.

use crate::common::*;

#[test]
fn subjects_table_matches_its_snapshot() {
    let d = tmp("snapshot");
    let c = d.join("cohort");
    let out = legspring(&[
        "simulate",
        "--out",
        c.to_str().unwrap(),
        "--subjects",
        "2",
        "--conditions",
        "2.2",
        "--seconds",
        "8",
        "--seed",
        "5",
    ]);
    assert!(out.status.success());
    let o = d.join("out");
    assert!(legspring(&[
        "run",
        c.to_str().unwrap(),
        "--out",
        o.to_str().unwrap(),
        "--set",
        "report.figures=\"none\""
    ])
    .status
    .success());
    let got = std::fs::read_to_string(o.join("subjects.csv")).unwrap();
    let snap = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/snapshots/subjects_2x2.2Hz_seed5.csv");
    if std::env::var_os("LEGSPRING_UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(&snap, &got).unwrap();
    }
    let want = std::fs::read_to_string(&snap).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; run with LEGSPRING_UPDATE_SNAPSHOTS=1",
            snap.display()
        )
    });
    assert_eq!(got, want, "subjects.csv differs from {}", snap.display());
    assert!(
        !o.join("figures").exists(),
        "figures = none writes no figures"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_single_trial_file_can_be_run() {
    let d = tmp("single");
    let c = d.join("cohort");
    cohort(&c, "3.6", "8");
    let o = d.join("out");
    let out = legspring(&[
        "run",
        c.join("S02/S02_3.6_1.tsv").to_str().unwrap(),
        "--out",
        o.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (h, rows) = read_csv(&o.join("subjects.csv"));
    assert_eq!(rows.len(), 1);
    assert_eq!(
        (
            rows[0][col(&h, "subject")].as_str(),
            rows[0][col(&h, "condition")].as_str()
        ),
        ("S02", "3.6")
    );
    let _ = std::fs::remove_dir_all(&d);
}
