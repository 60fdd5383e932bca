//! `legspring inspect` and `legspring model`.

use crate::common::*;

#[test]
fn inspect_json_reports_calibration() {
    let d = tmp("inspect");
    let c = d.join("cohort");
    cohort(&c, "2.2", "8");
    let out = legspring(&[
        "inspect",
        c.join("S01/S01_2.2_1.tsv").to_str().unwrap(),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "body_weight_n",
        "body_mass_kg",
        "l_init_m",
        "force_rate_hz",
        "marker_rate_hz",
        "duration_s",
        "markers",
        "plates",
    ] {
        assert!(!v[k].is_null(), "{k} missing in {v}");
    }
    assert_eq!(v["markers"].as_array().unwrap().len(), 17);
    assert!((v["duration_s"].as_f64().unwrap() - 8.0).abs() < 1e-9);
    // Force-only: no CoM.
    let out = legspring(&[
        "inspect",
        c.join("S01/S01_2.2_1_f_1.tsv").to_str().unwrap(),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["l_init_m"].is_null() && v["body_weight_n"].as_f64().unwrap() > 400.0);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn model_reproduces_the_thesis_fig_2_7_examples() {
    let out = legspring(&[
        "model",
        "--stiffness",
        "25",
        "--stiffness-rate",
        "-9.6",
        "--rest-length-rate",
        "0.022",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let sols = v["periodic_solutions"].as_array().unwrap();
    assert!(
        sols.iter()
            .any(|s| s["stable"] == true && s["eigenvalue"].as_f64().unwrap().abs() < 1.0),
        "{v}"
    );
    let out = legspring(&[
        "model",
        "--stiffness",
        "25",
        "--stiffness-rate",
        "23.4",
        "--rest-length-rate",
        "-0.018",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let sols = v["periodic_solutions"].as_array().unwrap();
    assert!(
        !sols.is_empty() && sols.iter().all(|s| s["stable"] == false),
        "{v}"
    );
}
