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

/// Jumps go into a table: a folder of biomdp's real drop jump and countermovement jump gives
/// `jumps.csv`, one row per jump with its metrics (the countermovement jump's heights both ways,
/// the drop jump's contact time, reactive strength index = height / contact time and drop
/// height), the same after a second run that takes both from the cache.
#[test]
fn jumps_are_tabled_with_their_metrics() {
    let d = tmp("qc-jump-table");
    let data =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/ingest/tests/data/biomdp");
    let input = d.join("in/S01");
    std::fs::create_dir_all(&input).unwrap();
    for (from, to) in [
        ("kistler_DJ_2plates.c3d", "S01_dj_1.c3d"),
        ("kistler_CMJ_1plate.c3d", "S01_cmj_1.c3d"),
    ] {
        std::fs::copy(data.join(from), input.join(to)).unwrap();
    }
    let out = d.join("out");
    let run = || {
        let o = legspring(&[
            "run",
            d.join("in").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--set",
            "ingest.com=\"force\"",
            "--set",
            "ingest.l_init_m=1.0",
        ]);
        assert_eq!(
            o.status.code(),
            Some(1),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        std::fs::read_to_string(out.join("jumps.csv")).unwrap()
    };
    let first = run();
    let (h, rows) = crate::common::read_csv(&out.join("jumps.csv"));
    let cell = |trial: &str, name: &str| -> Option<f64> {
        let r = rows
            .iter()
            .find(|r| r[crate::common::col(&h, "trial")] == trial)
            .unwrap();
        r[crate::common::col(&h, name)].parse().ok()
    };
    assert_eq!(rows.len(), 2);
    let near = |v: Option<f64>, want: f64, tol: f64| v.is_some_and(|v| (v - want).abs() < tol);
    assert!(near(
        cell("S01/cmj/1", "jump_height_flight_time_m"),
        0.276,
        0.002
    ));
    assert!(near(
        cell("S01/cmj/1", "jump_height_velocity_m"),
        0.287,
        0.002
    ));
    assert!(cell("S01/cmj/1", "contact_time_s").is_none());
    let contact = cell("S01/dj/1", "contact_time_s").unwrap();
    let height = cell("S01/dj/1", "jump_height_flight_time_m").unwrap();
    assert!((0.42..0.45).contains(&contact), "contact {contact} s");
    assert!(near(
        cell("S01/dj/1", "reactive_strength_index_m_per_s"),
        height / contact,
        1e-9
    ));
    assert!(near(cell("S01/dj/1", "drop_height_m"), 0.42, 0.02));
    assert!(cell("S01/dj/1", "jump_height_velocity_m").is_none());
    let index = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(
        index.contains("<h2>Jumps</h2>"),
        "the index has a Jumps section"
    );
    assert_eq!(run(), first, "the cached run tables the same jumps");
    let _ = std::fs::remove_dir_all(&d);
}

/// A CoP off the plates is flagged: one trial's moments and exported CoP scaled by 1000 (a
/// force export in N·mm read as N·m) puts its CoP metres off the plate, and its
/// `qc_cop_on_plate` fails while the untouched trial's passes.
#[test]
fn a_cop_off_the_plate_fails_its_check() {
    let d = tmp("qc-cop");
    let c = d.join("cohort");
    small_cohort(&c, "43", &[]);
    let f = c.join("S01/S01_2.2_1_f_1.tsv");
    let text = std::fs::read_to_string(&f).unwrap();
    let header = text
        .lines()
        .position(|l| l.starts_with("SAMPLE\t"))
        .unwrap();
    let names: Vec<&str> = text.lines().nth(header).unwrap().split('\t').collect();
    let scaled: Vec<usize> = ["Moment_X", "Moment_Y", "COP_X", "COP_Y"]
        .iter()
        .map(|n| names.iter().position(|h| h == n).unwrap())
        .collect();
    let out: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i <= header {
                return l.to_string();
            }
            l.split('\t')
                .enumerate()
                .map(|(k, v)| match (scaled.contains(&k), v.parse::<f64>()) {
                    (true, Ok(x)) => format!("{:.3}", 1000.0 * x),
                    _ => v.to_string(),
                })
                .collect::<Vec<_>>()
                .join("\t")
        })
        .collect();
    std::fs::write(&f, out.join("\n") + "\n").unwrap();
    let o = d.join("o");
    let run = legspring(&["run", c.to_str().unwrap(), "--out", o.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&run.stderr);
    let (h, rows) = read_csv(&o.join("stances.csv"));
    let (s, q) = (col(&h, "subject"), col(&h, "qc_cop_on_plate"));
    let of = |subject: &str| rows.iter().find(|r| r[s] == subject).map(|r| r[q].clone());
    assert_eq!(of("S02").as_deref(), Some("pass"), "{err}");
    assert_eq!(of("S01").as_deref(), Some("fail"), "{err}");
    assert!(err.contains("QC cop_on_plate failed"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}
