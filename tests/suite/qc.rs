//! Checks that speak: every computed check gets a verdict in the stances table (`qc_*`), on
//! the trial page, in the index's QC table and in the run log; a failing verdict under
//! `estimate.qc.policy = "exclude"` rejects the stances, naming the check.

use crate::common::*;

/// The `qc_<check>` cells of a stances table, per trial (the first row of each).
fn qc_of(out: &std::path::Path, check: &str) -> Vec<String> {
    let (h, rows) = read_csv(&out.join("stances.csv"));
    let c = col(&h, &format!("qc_{check}"));
    let trial = |r: &Vec<String>| ["subject", "condition", "trial"].map(|k| r[col(&h, k)].clone());
    let mut seen = Vec::new();
    let mut cells = Vec::new();
    for r in &rows {
        if !seen.contains(&trial(r)) {
            seen.push(trial(r));
            cells.push(r[c].clone());
        }
    }
    cells
}

/// The lab-like cohort's marker CoM is not ballistic in flight (the simulated subjects tuck
/// their legs; their segment masses differ from Dempster's): analysed with that CoM
/// (`ingest.com = "markers"`), every trial's flight test fails and says so in the table, the
/// log, the index and the trial page; under the default `combined` CoM, which follows the force
/// in flight, it is a note; under `exclude` the stances are rejected as qc_flight_gravity.
#[test]
fn a_biased_marker_com_is_flagged_where_it_is_used() {
    let d = tmp("qc-flight");
    let c = d.join("cohort");
    small_cohort(&c, "41", &["--realism", "lab"]);
    let markers = d.join("markers");
    let out = legspring(&[
        "run",
        c.to_str().unwrap(),
        "--out",
        markers.to_str().unwrap(),
        "--set",
        "ingest.com=\"markers\"",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        qc_of(&markers, "flight_gravity")
            .iter()
            .all(|v| v == "fail"),
        "{err}"
    );
    assert!(err.contains("QC flight_gravity failed"), "{err}");
    let index = std::fs::read_to_string(markers.join("index.html")).unwrap();
    assert!(index.contains("Quality checks") && index.contains("2 of 2 trials fail a check"));
    let page = std::fs::read_to_string(markers.join("trials/S01_2.2_1.html")).unwrap();
    assert!(
        page.contains("Quality checks") && page.contains("the marker CoM falls at g in flight")
    );

    let combined = d.join("combined");
    legspring_ok(&[
        "run",
        c.to_str().unwrap(),
        "--out",
        combined.to_str().unwrap(),
    ]);
    assert!(qc_of(&combined, "flight_gravity")
        .iter()
        .all(|v| v == "note"));
    for check in ["body_weight", "plate_zero", "hopping", "jump_height"] {
        assert!(
            qc_of(&combined, check).iter().all(|v| v == "pass"),
            "{check}"
        );
    }

    let out = legspring(&[
        "run",
        c.to_str().unwrap(),
        "--out",
        d.join("excluded").to_str().unwrap(),
        "--set",
        "ingest.com=\"markers\"",
        "--set",
        "estimate.qc.policy=\"exclude\"",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("qc_flight_gravity"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

/// Jumps named as jumps: biomdp's real Kistler drop jump (a box on one plate, the landing on
/// the other) and countermovement jump, analysed force-only, fail as what they are, with their
/// metrics (heights both ways for the countermovement jump; contact time and reactive strength
/// index for the drop jump), not as "no usable stance".
#[test]
fn real_jumps_are_named_as_jumps_with_their_metrics() {
    let d = tmp("qc-jumps");
    let data =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/ingest/tests/data/biomdp");
    for (file, says) in [
        (
            "kistler_DJ_2plates.c3d",
            [
                "this is a drop jump",
                "contact time 0.4",
                "reactive strength index",
            ],
        ),
        (
            "kistler_CMJ_1plate.c3d",
            [
                "this is a countermovement or squat jump",
                "27.6 cm from the flight time",
                "28.7 cm from the take-off velocity",
            ],
        ),
    ] {
        let out = legspring(&[
            "run",
            data.join(file).to_str().unwrap(),
            "--out",
            d.join(file).to_str().unwrap(),
            "--set",
            "ingest.com=\"force\"",
            "--set",
            "ingest.l_init_m=1.0",
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        for s in says {
            assert!(err.contains(s), "{file}: {s}: {err}");
        }
        assert!(!err.contains("no usable stance"), "{err}");
    }
    let _ = std::fs::remove_dir_all(&d);
}
