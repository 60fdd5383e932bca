//! `legspring inspect` and `legspring model`.

use crate::common::*;

#[test]
fn inspect_json_reports_calibration() {
    let d = tmp("inspect");
    let c = d.join("cohort");
    cohort(&c, "2.2", "8");
    let out = legspring_ok(&[
        "inspect",
        c.join("S01/S01_2.2_1.tsv").to_str().unwrap(),
        "--json",
    ]);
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
    // The CoM checks: the simulated body is Dempster's, so its marker CoM flies at 1 g (within
    // three of the reported standard errors), stays within 1 mm of the force's integral, and
    // the force-integrated body weight is the standing one to 0.1 %.
    let dg = &v["diagnostics"];
    let (f, se) = (
        dg["flight_test_g"].as_f64().unwrap(),
        dg["flight_test_se_g"].as_f64().unwrap(),
    );
    assert!((f - 1.0).abs() < 3.0 * se && se < 0.02, "{dg}");
    assert!(dg["flight_test_flights"].as_u64().unwrap() >= 5, "{dg}");
    assert!(dg["stance_residual_m"].as_f64().unwrap() < 1e-3, "{dg}");
    let bw = v["body_weight_n"].as_f64().unwrap();
    assert!(
        (dg["body_weight_fit_n"].as_f64().unwrap() / bw - 1.0).abs() < 1e-3,
        "{dg}"
    );
    assert_eq!(dg["com_source"], "combined");
    // Force-only: no CoM, and no CoM to check.
    let out = legspring(&[
        "inspect",
        c.join("S01/S01_2.2_1_f_1.tsv").to_str().unwrap(),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["l_init_m"].is_null() && v["body_weight_n"].as_f64().unwrap() > 400.0);
    assert!(v["diagnostics"].is_null() && v["diagnostics_unavailable"].is_null());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn model_reproduces_the_thesis_fig_2_7_examples() {
    let out = legspring_ok(&[
        "model",
        "--stiffness",
        "25",
        "--stiffness-rate",
        "-9.6",
        "--rest-length-rate",
        "0.022",
        "--json",
    ]);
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

/// (Every reference file is inspected in `inspect_and_export_read_every_reference_c3d`.)
#[test]
fn inspect_says_why_a_trial_is_not_calibrated_and_calibrates_a_standing_one() {
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/ingest/tests/data");
    // A gait trial has no quiet standing: described, not calibrated, and it says why.
    let out = legspring(&[
        "inspect",
        data.join("c3d-org/TYPE-2.C3D").to_str().unwrap(),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["calibration"].is_null() && v["body_weight_n"].is_null());
    assert!(
        v["calibration_unavailable"]
            .as_str()
            .unwrap()
            .contains("quiet-standing"),
        "{v}"
    );
    let pts = &v["recording"]["points"];
    assert_eq!(
        pts["markers"].as_array().unwrap().len(),
        13,
        "13 markers at 60 Hz"
    );
    assert_eq!(pts["rate_hz"], 60.0);
    // The Kistler standing trial calibrates: body weight near its BioWare mean.
    let out = legspring(&[
        "inspect",
        data.join("biomdp/kistler_CMJ_1plate.c3d").to_str().unwrap(),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let bw = v["calibration"]["body_weight_n"]
        .as_f64()
        .unwrap_or(f64::NAN);
    assert!((bw - 665.83).abs() < 15.0, "BioWare says 665.83 N; {v}");
    assert!(v["diagnostics"].is_null(), "force-only without a CoM: {v}");
}

/// Real force-only jumps with the force-integrated CoM: the body weight of the cycle fit is the
/// quiet standing's to 0.2 % (measured: Kistler CMJ 664.3 against 664.7 N, −0.06 %; BMClab
/// `jump1.txt` 692.1 against 692.2 N, −0.02 %), and inspect says why there is no flight or stance test (a jump has
/// no accepted stance).
#[test]
fn inspect_gives_both_body_weights_of_real_force_only_jumps() {
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/ingest/tests/data");
    for file in ["biomdp/kistler_CMJ_1plate.c3d", "formats/jump1.txt"] {
        let out = legspring_ok(&[
            "inspect",
            data.join(file).to_str().unwrap(),
            "--json",
            "--set",
            "ingest.com=force",
            "--set",
            "ingest.l_init_m=1.0",
        ]);
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let d = &v["diagnostics"];
        let (bw, fit) = (
            d["body_weight_n"].as_f64().unwrap(),
            d["body_weight_fit_n"].as_f64().unwrap(),
        );
        assert!((fit / bw - 1.0).abs() < 2e-3, "{file}: {bw} vs {fit}");
        assert_eq!(d["com_source"], "force", "{file}");
        assert!(d["flight_test_g"].is_null(), "{file}: {d}");
        let why = v["diagnostics_unavailable"].as_str().unwrap();
        assert!(why.contains("not hopping"), "{file}: {why}");
    }
}

/// The flight test on a real recording: the OpenSim running trial (78 markers at 150 Hz, two
/// force plates at 300 Hz), its marker set mapped onto the 17 landmarks by hand (the head at
/// C7, the trochanters at the mean of ASIS and PSIS, the hands at the wrists: offsets that are
/// constant do not change an acceleration). Its one flight between the two contacts gives the
/// marker CoM's acceleration, 1.131 g (one flight of 0.12 s: no standard error); the running
/// stances are not analysed, which inspect says.
#[test]
fn inspect_gives_a_real_runs_flight_test() {
    let data =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/ingest/tests/data/formats");
    let d = tmp("run-flight");
    std::fs::create_dir_all(&d).unwrap();
    // Paired by stem, as discovery pairs a TRC with its .mot.
    std::fs::copy(data.join("motion_capture_run.trc"), d.join("run.trc")).unwrap();
    std::fs::copy(data.join("grf_run.mot"), d.join("run.mot")).unwrap();
    let map = d.join("map.toml");
    std::fs::write(
        &map,
        r#"[ingest]
com = "markers"
body_mass_kg = 70.0
[ingest.marker_map]
head = "C7"
left_shoulder = "LACR"
right_shoulder = "RACR"
left_elbow = ["LLEL", "LMEL"]
right_elbow = ["RLEL", "RMEL"]
left_wrist = ["LFAradius", "LFAulna"]
right_wrist = ["RFAradius", "RFAulna"]
left_knuckle = ["LFAradius", "LFAulna"]
right_knuckle = ["RFAradius", "RFAulna"]
left_trochanter = ["LASI", "LPSI"]
right_trochanter = ["RASI", "RPSI"]
left_knee = ["LLFCv", "LMFCv"]
right_knee = ["RLFCv", "RMFCv"]
left_ankle = ["LLMALv", "LMMALv"]
right_ankle = ["RLMALv", "RMMALv"]
left_toe = "LTOE"
right_toe = "RTOE"
"#,
    )
    .unwrap();
    let out = legspring_ok(&[
        "inspect",
        d.join("run.trc").to_str().unwrap(),
        "--json",
        "--config",
        map.to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let diag = &v["diagnostics"];
    assert_eq!(diag["flight_test_flights"], 1, "{diag}");
    let g = diag["flight_test_g"].as_f64().unwrap();
    // A marker CoM within a quarter of ballistic, as any sound set should be (measured 1.131).
    assert!((0.75..1.25).contains(&g), "{g}");
    assert!(diag["flight_test_se_g"].is_null(), "one flight: {diag}");
    assert!(diag["stance_residual_m"].is_null(), "{diag}");
    let why = v["diagnostics_unavailable"].as_str().unwrap();
    assert!(why.contains("no usable stance"), "{why}");
    // Each warning once (the calibration reads the files again and meets the same ones).
    let w: Vec<&str> = v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    assert_eq!(
        w.iter().filter(|w| w.contains("Y is up")).count(),
        1,
        "{w:?}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn inspect_and_export_read_every_reference_c3d() {
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/ingest/tests/data");
    let d = tmp("export-all");
    // (file, points, frames, has plates): what ezc3d 1.7.2 reads from it.
    for (rel, points, frames, has_plates) in [
        ("c3d-org/TYPE-2.C3D", 13, 199, true),
        ("c3d-org/TYPE-3.c3d", 21, 515, true),
        ("c3d-org/TYPE-4.C3D", 13, 199, true),
        ("c3d-org/Capture0002.c3d", 18, 661, true),
        ("biomdp/kistler_CMJ_1plate.c3d", 0, 0, true),
        ("biomdp/kistler_COP.c3d", 0, 0, true),
        ("c3d-org-quirks/TESTBPI.c3d", 26, 450, true),
        ("c3d-org-quirks/FP1.C3D", 8, 480, true),
        ("c3d-org-quirks/basketball.c3d", 22, 34, false),
        ("c3d-org-quirks/type1.C3D", 28, 296, true),
        ("c3d-org-quirks/Dance1.c3d", 40, 498, false),
        ("c3d-org-quirks/Walk1.c3d", 49, 151, true),
    ] {
        let f = data.join(rel);
        let out = legspring(&["inspect", f.to_str().unwrap(), "--json"]);
        assert!(
            out.status.success(),
            "{rel}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let plates = v["recording"]["plates"].as_array().unwrap();
        assert_eq!(!plates.is_empty(), has_plates, "{rel}: plates described");
        assert_eq!(v["plates"].as_array().unwrap().len(), plates.len(), "{rel}");
        // Either calibrated, or null with a reason; never both, never neither.
        assert_ne!(
            v["calibration"].is_null(),
            v["calibration_unavailable"].is_null(),
            "{rel}: {v}"
        );
        if points > 0 {
            let p = &v["recording"]["points"];
            assert_eq!(
                p["markers"].as_array().map(|m| m.len()),
                Some(points),
                "{rel}"
            );
            assert_eq!(p["frames"].as_u64(), Some(frames), "{rel}");
        }
        let csv = d.join("t.csv");
        let out = legspring(&[
            "export",
            f.to_str().unwrap(),
            "--out",
            csv.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "export {rel}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let (h, rows) = read_csv(&csv);
        assert_eq!(h[0], "time_s", "{rel}");
        // One row per plate sample (or per frame where there is no plate).
        let want = plates
            .first()
            .map_or(frames as usize, |p| p["samples"].as_u64().unwrap() as usize);
        assert_eq!(rows.len(), want, "{rel}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn export_writes_the_trial_sample_by_sample() {
    let d = tmp("export");
    let trial =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/sample/S01/S01_1.2_1.tsv.gz");
    let csv = d.join("s01.csv");
    legspring_ok(&[
        "export",
        trial.to_str().unwrap(),
        "--out",
        csv.to_str().unwrap(),
    ]);
    let (h, rows) = read_csv(&csv);
    for c in [
        "time_s",
        "plate1_fz_n",
        "plate1_mx_nm",
        "plate1_cop_x_m",
        "grf_z_n",
        "cop_x_m",
        "com_z_m",
        "leg_length_m",
        "leg_force_n",
        "perpendicular_force_n",
        "in_contact",
    ] {
        col(&h, c);
    }
    // 20 s at 1 kHz, one row per force sample, time in steps of 1 ms.
    assert_eq!(rows.len(), 20_000);
    let t = col(&h, "time_s");
    assert_eq!(rows[1][t].parse::<f64>().unwrap(), 0.001);
    // The simulated plate offset is 6 N: the zeroed GRF is the stored Fz less about 6 N.
    let (fz, grf) = (col(&h, "plate1_fz_n"), col(&h, "grf_z_n"));
    let k = 1000;
    let diff = rows[k][fz].parse::<f64>().unwrap() - rows[k][grf].parse::<f64>().unwrap();
    assert!((diff - 6.0).abs() < 1.5, "offset removed: {diff}");
    // Hopping at 1.2 Hz: in contact for a good part of the trial, not all of it.
    let c = col(&h, "in_contact");
    let frac = rows.iter().filter(|r| r[c] == "true").count() as f64 / rows.len() as f64;
    assert!(frac > 0.4 && frac < 0.95, "{frac}");
    // A recording that cannot be calibrated still comes out, plate signals only.
    let gait = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("crates/ingest/tests/data/c3d-org/TYPE-2.C3D");
    let pq = d.join("gait.parquet");
    let out = legspring_ok(&[
        "export",
        gait.to_str().unwrap(),
        "--out",
        pq.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("not calibrated"));
    let bytes = std::fs::read(&pq).unwrap();
    assert!(bytes.starts_with(b"PAR1") && bytes.ends_with(b"PAR1"));
    let out = legspring(&["export", gait.to_str().unwrap(), "--out", "x.txt"]);
    assert_eq!(out.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn settings_explain_lists_every_key_with_its_range_and_the_toml_names_the_unset_ones() {
    let json = legspring_ok(&[
        "settings",
        "--explain",
        "--json",
        "--set",
        "estimate.cutoff_hz=30",
    ]);
    let docs: Vec<serde_json::Value> = serde_json::from_slice(&json.stdout).unwrap();
    let text = String::from_utf8(
        legspring_ok(&["settings", "--explain", "--set", "estimate.cutoff_hz=30"]).stdout,
    )
    .unwrap();
    assert!(docs.len() > 80, "{} keys", docs.len());
    for d in &docs {
        let key = d["key"].as_str().unwrap();
        assert!(
            text.contains(&format!("\n{key} = ")) || text.starts_with(&format!("{key} = ")),
            "{key} missing from the text"
        );
        assert!(
            !d["meaning"].as_str().unwrap_or("").is_empty(),
            "{key} has no meaning"
        );
    }
    // The effective value, its enforced range with the unit, and the default beside it.
    assert!(
        text.contains("estimate.cutoff_hz = 30.0  (number; 0.5 to 200 Hz (and below the trial's Nyquist rate); default 25.0)"),
        "{}",
        text.lines().find(|l| l.starts_with("estimate.cutoff_hz")).unwrap_or("")
    );
    assert!(text.contains("estimate.filter_order = 5  (integer; 1 to 10)"));
    let cutoff = docs
        .iter()
        .find(|d| d["key"] == "estimate.cutoff_hz")
        .unwrap();
    assert_eq!(
        (cutoff["value"].as_f64(), cutoff["default"].as_f64()),
        (Some(30.0), Some(25.0))
    );
    // Plain `settings` heads its TOML with the optional keys unset by default (absent below).
    let toml = String::from_utf8(legspring_ok(&["settings"]).stdout).unwrap();
    let unset = toml
        .lines()
        .find(|l| l.starts_with("# unset by default: "))
        .unwrap();
    assert!(
        unset.contains("ingest.l_init_m") && unset.contains("ingest.body_mass_kg"),
        "{unset}"
    );
    assert!(
        !toml.lines().any(|l| l.starts_with("l_init_m")),
        "an unset key was printed"
    );
}
