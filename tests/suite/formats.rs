//! Other labs' formats end to end: one simulated cohort written as QTM, OpenSim TRC + MOT,
//! Motion Analysis TRC + .forces, Vicon Nexus CSV, C3D, and QTM with Plug-in Gait markers; `run` on
//! each gives the QTM cohort's tables within the rounding of what each file stores (each number
//! within 1e-4 of its column's scale; labels and sources identical), and the three formats that
//! store the CoP itself give the same tables to 1e-9. The CoM is the marker CoM here: this is
//! a test of the readers, and the force-integrated CoM weights its rows by the force noise it
//! sees in flight, which differs with what each file stores (C3D's 32-bit floats against QTM's
//! decimals moved an outlier distance by 2e-4).

use crate::common::{legspring_ok, read_csv, small_cohort, tmp};

/// Numbers within `tol` (absolute), or identical text.
fn close(a: &str, b: &str, tol: f64) -> bool {
    match (a.parse::<f64>(), b.parse::<f64>()) {
        (Ok(x), Ok(y)) => (x - y).abs() <= tol,
        _ => a == b,
    }
}

#[test]
fn every_format_gives_the_qtm_cohorts_tables() {
    let root = tmp("formats-e2e");
    let base = root.join("qtm");
    small_cohort(&base, "5", &[]);
    legspring_ok(&[
        "run",
        base.to_str().unwrap(),
        "--out",
        root.join("out-qtm").to_str().unwrap(),
        "--set",
        "ingest.com=markers",
    ]);
    for (name, sim, set) in [
        ("trc-mot", vec!["--format", "trc-mot"], None),
        ("trc-forces", vec!["--format", "trc-forces"], None),
        ("nexus", vec!["--format", "nexus"], None),
        ("c3d", vec!["--format", "c3d"], None),
        (
            "pig",
            vec!["--marker-set", "plug-in-gait"],
            Some("ingest.marker_set=plug-in-gait"),
        ),
    ] {
        let dir = root.join(name);
        small_cohort(&dir, "5", &sim);
        let out = root.join(format!("out-{name}"));
        let mut args = vec![
            "run",
            dir.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--set",
            "ingest.com=markers",
        ];
        if let Some(s) = set {
            args.extend_from_slice(&["--set", s]);
        }
        legspring_ok(&args);
        for table in ["stances.csv", "subjects.csv", "conditions.csv"] {
            let (h0, r0) = read_csv(&root.join("out-qtm").join(table));
            let (h1, r1) = read_csv(&out.join(table));
            assert_eq!(h0, h1, "{name}: {table} columns");
            assert_eq!(r0.len(), r1.len(), "{name}: {table} rows");
            // QTM stores moments to 1 mN·m, so its CoP is off by up to 20 µm at 25 N; the
            // others store the CoP to 1 µm. An SD of nearly equal values magnifies that, so
            // each number is compared on its column's scale: within 1e-4 of the column's
            // largest magnitude, or its mean column's for an SD (measured: 3.6e-5 relative for
            // the worst mean, F⊥).
            // An SD column is on the scale of its mean's column.
            let own = |k: usize| {
                r0.iter()
                    .filter_map(|r| r[k].parse::<f64>().ok())
                    .fold(0.0, |m: f64, v| m.max(v.abs()))
            };
            // A force in N (such as the plate's small reading in flight, whose last digits
            // follow C3D's 32-bit floats) is on the body weight's scale.
            let bw = h0.iter().position(|h| h == "body_weight_n");
            let scale: Vec<f64> = (0..h0.len())
                .map(|k| {
                    let mean = h0[k].strip_suffix("_sd").and_then(|base| {
                        let names = [format!("{base}_mean"), base.to_string()];
                        h0.iter().position(|h| names.contains(h))
                    });
                    let force = h0[k].ends_with("_n").then_some(bw).flatten();
                    own(k)
                        .max(mean.map_or(0.0, own))
                        .max(force.map_or(0.0, own))
                })
                .collect();
            for (i, (a, b)) in r1.iter().zip(&r0).enumerate() {
                for (k, (x, y)) in a.iter().zip(b).enumerate() {
                    assert!(
                        close(x, y, 1e-9 + 1e-4 * scale[k]),
                        "{name}: {table} row {i} column {}: {x} vs {y}",
                        h0[k]
                    );
                }
            }
            // The formats that store the CoP (MOT, .forces, Nexus) agree with each other to
            // 1e-9: they hold the same numbers.
            if !["pig", "c3d"].contains(&name) {
                let first = root.join("out-trc-mot").join(table);
                let (_, rf) = read_csv(&first);
                for (a, b) in r1.iter().zip(&rf) {
                    for (x, y) in a.iter().zip(b) {
                        assert!(
                            close(x, y, 1e-9 * y.parse::<f64>().map_or(1.0, f64::abs).max(1.0)),
                            "{name} vs trc-mot: {table}: {x} vs {y}"
                        );
                    }
                }
            }
        }
    }
    // inspect names the marker set that fits, for the Plug-in Gait trials.
    let trial = root.join("pig/S01/S01_2.2_1.tsv");
    let out = legspring_ok(&["inspect", trial.to_str().unwrap(), "--json"]);
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["marker_set"]["preset"], "plug-in-gait", "{j}");
    let _ = std::fs::remove_dir_all(&root);
}

/// Force-only analysis works whatever markers a file holds: a C3D whose markers fit no map in
/// use (Plug-in Gait names under the default thesis17 set) is analysed with
/// `ingest.com = "force"` and `ingest.l_init_m`, the markers set aside with a warning; without
/// `l_init_m` the marker map's error stands.
#[test]
fn force_only_analysis_sets_aside_markers_that_fit_no_map() {
    let d = tmp("force-any-markers");
    let c = d.join("c");
    small_cohort(
        &c,
        "8",
        &["--format", "c3d", "--marker-set", "plug-in-gait"],
    );
    let f = c.join("S01/S01_2.2_1.c3d");
    let out = crate::common::legspring(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        d.join("o").to_str().unwrap(),
        "--set",
        "ingest.com=\"force\"",
        "--set",
        "ingest.l_init_m=1.0",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("markers were set aside") && err.contains("HEAD"),
        "{err}"
    );
    let out = crate::common::legspring(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        d.join("o2").to_str().unwrap(),
        "--set",
        "ingest.com=\"force\"",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("HEAD"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}
