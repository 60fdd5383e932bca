//! Inputs that could lose, mix or hang results: hostile names, flags, settings, files, caches,
//! concurrent runs and duplicates. One test per class; each asserts what the user sees.

use crate::common::*;
use std::io::Write;
use std::path::{Path, PathBuf};

const TABLES: [&str; 4] = [
    "profiles.csv",
    "stances.csv",
    "conditions.csv",
    "subjects.csv",
];

fn run(args: &[&str]) -> (Option<i32>, String) {
    let out = legspring(args);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A 4-subject cohort at 2.2 Hz, 8 s trials: `S01…S04/S0k_2.2_1.tsv` + `_f_1.tsv`.
fn small_cohort(d: &Path) -> PathBuf {
    let c = d.join("cohort");
    cohort(&c, "2.2", "8");
    c
}

fn copy_trial(from: &Path, stem: &str, to_dir: &Path, new_stem: &str) {
    std::fs::create_dir_all(to_dir).unwrap();
    for suffix in [".tsv", "_f_1.tsv"] {
        std::fs::copy(
            from.join(format!("{stem}{suffix}")),
            to_dir.join(format!("{new_stem}{suffix}")),
        )
        .unwrap();
    }
}

#[test]
fn unicode_names_whose_lower_case_changes_length_run() {
    let d = tmp("unicode");
    let c = small_cohort(&d);
    let f = d.join("folder");
    copy_trial(&c.join("S01"), "S01_2.2_1", &f.join("İİİİ"), "İİİİ_1.2_1");
    copy_trial(&c.join("S02"), "S02_2.2_1", &f.join("P"), "P_1.2_ẞ");
    let o = d.join("out");
    let (code, err) = run(&["run", s(&f), "--out", s(&o)]);
    assert_eq!(code, Some(0), "{err}");
    let (h, rows) = read_csv(&o.join("stances.csv"));
    let (subj, trial) = (col(&h, "subject"), col(&h, "trial"));
    assert!(rows.iter().any(|r| r[subj] == "İİİİ" && r[trial] == "1"));
    assert!(rows.iter().any(|r| r[subj] == "P" && r[trial] == "ẞ"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn numeric_flags_are_checked_before_any_work() {
    let d = tmp("flags");
    let o = d.join("sim");
    for (flags, named) in [
        (vec!["--seconds", "NaN"], "--seconds"),
        (vec!["--seconds", "1e9"], "--seconds"),
        (vec!["--short-gaps", "100000000"], "--short-gaps"),
        (vec!["--subjects", "1000", "--trials", "100"], "conditions"),
        (vec!["--marker-rate-hz", "0"], "--marker-rate-hz"),
        (vec!["--marker-rate-hz", "inf"], "--marker-rate-hz"),
        (vec!["--force-rate-hz=-5"], "--force-rate-hz"),
    ] {
        let mut args = vec!["simulate", "--out", s(&o)];
        args.extend(flags.iter());
        let (code, err) = run(&args);
        assert_eq!(code, Some(2), "{flags:?}: {err}");
        assert!(
            err.contains(named) && err.contains("expected"),
            "{flags:?}: {err}"
        );
        assert!(!o.exists(), "{flags:?}: work started before the check");
    }
    let (code, err) = run(&[
        "run",
        "data/sample",
        "--out",
        s(&d.join("r")),
        "--jobs",
        "100000",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--jobs") && err.contains("from 1 to 256"),
        "{err}"
    );
    let (code, err) = run(&["model", "--stiffness", "NaN"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--stiffness"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn nonsense_settings_are_refused_once_before_any_trial() {
    let d = tmp("settings");
    let c = small_cohort(&d);
    for set in [
        "ingest.gravity_m_s2=0",
        "estimate.fit.epsilon=1e308",
        "estimate.min_contact_s=1e308",
        "estimate.cutoff_hz=600",
        "estimate.filter_order=0",
        "ingest.max_gap_s=nan",
        "report.grouping.min_silhouette=7",
    ] {
        let o = d.join("o");
        let (code, err) = run(&["run", s(&c), "--out", s(&o), "--set", set]);
        let key = set.split('=').next().unwrap();
        assert_eq!(code, Some(2), "{set}: {err}");
        assert!(
            err.contains(&format!("`{key}`")) && err.contains("expected"),
            "{set}: {err}"
        );
        assert!(!err.contains("[1/"), "{set}: a trial was started: {err}");
        assert!(!o.join("profiles.csv").exists());
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Writes a manifest with the given rows (subject, condition, trial, markers, force[, mass]).
fn manifest(dir: &Path, rows: &[[&str; 6]]) {
    let mut t = String::from("subject,condition,trial,markers,force,mass_kg\n");
    for r in rows {
        t += &r.join(",");
        t += "\n";
    }
    std::fs::write(dir.join("trials.csv"), t).unwrap();
}

/// The clean cohort's manifest rows (absolute paths), masses dropped.
/// The mass the simulator gave a subject (its manifest's `mass_kg`).
fn simulated_mass_kg(c: &Path, subject: &str) -> f64 {
    let (h, rows) = read_csv(&c.join("trials.csv"));
    let (sc, mc) = (col(&h, "subject"), col(&h, "mass_kg"));
    rows.iter().find(|r| r[sc] == subject).unwrap()[mc]
        .parse()
        .unwrap()
}

fn clean_rows(c: &Path) -> Vec<[String; 6]> {
    (1..=4)
        .map(|k| {
            let st = format!("S0{k}/S0{k}_2.2_1");
            [
                format!("S0{k}"),
                "2.2".into(),
                "1".into(),
                s(&c.join(format!("{st}.tsv"))).into(),
                s(&c.join(format!("{st}_f_1.tsv"))).into(),
                String::new(),
            ]
        })
        .collect()
}

fn as_refs(rows: &[[String; 6]]) -> Vec<[&str; 6]> {
    rows.iter()
        .map(|r| std::array::from_fn(|i| r[i].as_str()))
        .collect()
}

#[test]
fn a_cohort_of_hostile_inputs_leaves_every_good_trial_byte_identical() {
    let d = tmp("hostile");
    let c = small_cohort(&d);
    let clean_dir = d.join("clean");
    std::fs::create_dir_all(&clean_dir).unwrap();
    let good = clean_rows(&c);
    manifest(&clean_dir, &as_refs(&good));
    let clean_out = d.join("clean_out");
    let lim = "ingest.max_input_mb=16";
    let (code, err) = run(&["run", s(&clean_dir), "--out", s(&clean_out), "--set", lim]);
    assert_eq!(code, Some(0), "{err}");

    let h = d.join("hostile");
    std::fs::create_dir_all(&h).unwrap();
    let markers = &good[0][3];
    let force = &good[0][4];
    // A decompression bomb: 40 MiB of zeros in a small .tsv.gz.
    let bomb = h.join("bomb_f_1.tsv.gz");
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    gz.write_all(&vec![b'0'; 40 << 20]).unwrap();
    std::fs::write(&bomb, gz.finish().unwrap()).unwrap();
    // A C3D whose header claims 24 337 points.
    let mut c3d = std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/ingest/tests/data/c3d-org/TYPE-2.C3D"),
    )
    .unwrap();
    c3d[2..4].copy_from_slice(&24337u16.to_le_bytes());
    let liar = h.join("liar.c3d");
    std::fs::write(&liar, &c3d).unwrap();
    // One force sample of 1e308.
    let text = std::fs::read_to_string(force).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let k = lines.len() / 2;
    let mut f: Vec<String> = lines[k].split('\t').map(String::from).collect();
    let z = f.len() - 7; // Force_Z of the 9 value columns
    f[z] = "1e308".into();
    lines[k] = f.join("\t");
    let huge = h.join("huge_f_1.tsv");
    std::fs::write(&huge, lines.join("\n") + "\n").unwrap();
    // Shuffled marker rows (two rows swapped).
    let mt = std::fs::read_to_string(markers).unwrap();
    let mut ml: Vec<&str> = mt.lines().collect();
    let n = ml.len();
    ml.swap(n - 100, n - 101);
    let shuffled = h.join("shuffled.tsv");
    std::fs::write(&shuffled, ml.join("\n") + "\n").unwrap();
    // A FIFO.
    let fifo = h.join("fifo_f_1.tsv");
    assert!(std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());

    let mut rows = good.clone();
    let bad = |subject: &str, m: &str, f: &str| -> [String; 6] {
        [
            subject.into(),
            "2.2".into(),
            "1".into(),
            m.into(),
            f.into(),
            String::new(),
        ]
    };
    rows.push(bad("X1", markers, s(&bomb)));
    rows.push(bad("X2", "", s(&liar)));
    rows.push(bad("X3", markers, s(&huge)));
    rows.push(bad("X4", s(&shuffled), force));
    rows.push(bad("X5", markers, "/dev/zero"));
    rows.push(bad("X6", markers, s(&fifo)));
    rows.push(good[1].clone()); // a duplicated row
    manifest(&h, &as_refs(&rows));
    let out = d.join("hostile_out");
    let (code, err) = run(&["run", s(&h), "--out", s(&out), "--set", lim]);
    assert_eq!(code, Some(1), "{err}");
    for (who, what) in [
        ("X1", "decompresses to more than"),
        ("X2", "header promises"),
        ("X3", "1e308"),
        ("X4", "shuffled"),
        ("X5", "/dev/zero"),
        ("X6", "regular file"),
    ] {
        let line = err
            .lines()
            .find(|l| l.contains(&format!("{who}/2.2/1: FAILED")))
            .unwrap_or_else(|| panic!("{who} not reported as failed: {err}"));
        assert!(line.contains(what), "{who}: {line}");
    }
    assert!(
        err.contains("counted once"),
        "duplicate row not reported: {err}"
    );
    let (_, fails) = read_csv(&out.join("failures.csv"));
    assert_eq!(fails.len(), 6);
    for t in TABLES {
        assert_eq!(
            std::fs::read(clean_out.join(t)).unwrap(),
            std::fs::read(out.join(t)).unwrap(),
            "{t}"
        );
    }
    let run_json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run_json["counts"]["duplicates_skipped"], 1);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_trial_without_usable_stances_is_a_failure() {
    let d = tmp("nostance");
    let c = small_cohort(&d);
    let o = d.join("o");
    // Contacts at 2.2 Hz last ≈ 0.25 s: a 1.5 s minimum rejects every one.
    let (code, err) = run(&[
        "run",
        s(&c),
        "--out",
        s(&o),
        "--set",
        "estimate.min_contact_s=1.5",
    ]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("no usable stance"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn names_that_collide_or_break_paths_stay_apart() {
    let d = tmp("names");
    let c = small_cohort(&d);
    let mut rows = clean_rows(&c);
    let long = "L".repeat(250);
    rows[0][0] = "S 1".into();
    rows[1][0] = "S_1".into();
    rows[2][0] = "S/1".into();
    rows[3][0] = long.clone();
    let m = d.join("m");
    std::fs::create_dir_all(&m).unwrap();
    manifest(&m, &as_refs(&rows));
    // Sharded, then merged: every subject survives the cache.
    let o = d.join("o");
    for shard in ["1/2", "2/2"] {
        let (code, err) = run(&["run", s(&m), "--out", s(&o), "--shard", shard]);
        assert_eq!(code, Some(0), "{err}");
    }
    let (code, err) = run(&["merge", "--out", s(&o)]);
    assert_eq!(code, Some(0), "{err}");
    let (h, rows) = read_csv(&o.join("subjects.csv"));
    let subj = col(&h, "subject");
    let mut got: Vec<&str> = rows.iter().map(|r| r[subj].as_str()).collect();
    got.sort();
    got.dedup();
    let mut want = vec!["S 1", "S_1", "S/1", long.as_str()];
    want.sort();
    assert_eq!(got, want);
    assert!(o.join("run.json").exists(), "merge writes run.json");
    let figures = std::fs::read_dir(o.join("figures")).unwrap().count();
    assert!(figures >= 8 * 2, "per-subject figures: {figures}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn merge_refuses_stale_and_missing_entries_naming_them() {
    let d = tmp("stale");
    let c = small_cohort(&d);
    let o = d.join("o");
    let (code, err) = run(&["run", s(&c), "--out", s(&o), "--shard", "1/2"]);
    assert_eq!(code, Some(0), "{err}");
    // Shard 2 missing.
    let (code, err) = run(&["merge", "--out", s(&o)]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("S02/2.2/1: not analysed"), "{err}");
    let (code, err) = run(&["run", s(&c), "--out", s(&o), "--shard", "2/2"]);
    assert_eq!(code, Some(0), "{err}");
    // Other settings than the shards'.
    let (code, err) = run(&["merge", "--out", s(&o), "--set", "estimate.cutoff_hz=20"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("stale: analysed with other settings"), "{err}");
    // An input edited after its shard ran.
    let f = c.join("S03/S03_2.2_1.tsv");
    let mut t = std::fs::read_to_string(&f).unwrap();
    t.push('\n');
    std::fs::write(&f, t).unwrap();
    let (code, err) = run(&["merge", "--out", s(&o)]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("S03/2.2/1: stale: its input files changed"),
        "{err}"
    );
    // A trial whose files are gone fails, and says so once.
    std::fs::remove_dir_all(c.join("S03")).unwrap();
    let (code, err) = run(&["merge", "--out", s(&o)]);
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(err.matches("os error 2").count(), 1, "{err}");
    // A trial removed from the manifest is not merged.
    let m = std::fs::read_to_string(c.join("trials.csv")).unwrap();
    let kept: Vec<&str> = m.lines().filter(|l| !l.starts_with("S03,")).collect();
    std::fs::write(c.join("trials.csv"), kept.join("\n") + "\n").unwrap();
    let (code, err) = run(&["merge", "--out", s(&o)]);
    assert_eq!(code, Some(0), "{err}");
    let (h, rows) = read_csv(&o.join("subjects.csv"));
    assert!(rows.iter().all(|r| r[col(&h, "subject")] != "S03"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_second_run_into_a_locked_output_folder_refuses_naming_the_holder() {
    use std::io::Write;
    let d = tmp("lock");
    let c = small_cohort(&d);
    let o = d.join("o");
    std::fs::create_dir_all(&o).unwrap();
    // A stale lock file of a process long gone is no lock at all.
    std::fs::write(o.join(".legspring.lock"), "host gone, process 999999999").unwrap();
    // This test process holds the OS lock, as a running legspring would.
    let mut held = std::fs::OpenOptions::new()
        .write(true)
        .open(o.join(".legspring.lock"))
        .unwrap();
    held.try_lock().unwrap();
    held.set_len(0).unwrap();
    write!(held, "host test, process {}", std::process::id()).unwrap();
    let (code, err) = run(&["run", s(&c), "--out", s(&o)]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("another legspring run") && err.contains(&std::process::id().to_string()),
        "{err}"
    );
    assert!(!o.join("profiles.csv").exists());
    drop(held);
    let (code, err) = run(&["run", s(&c), "--out", s(&o)]);
    assert_eq!(code, Some(0), "{err}");
    let again = std::fs::OpenOptions::new()
        .write(true)
        .open(o.join(".legspring.lock"))
        .unwrap();
    assert!(
        again.try_lock().is_ok(),
        "the lock is released when the run ends"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn duplicates_are_counted_once_and_reported() {
    let d = tmp("dups");
    let c = small_cohort(&d);
    // The same trial as .tsv and .tsv.gz, in a folder run.
    let f = d.join("folder");
    copy_trial(&c.join("S01"), "S01_2.2_1", &f.join("S01"), "S01_2.2_1");
    for name in ["S01_2.2_1.tsv", "S01_2.2_1_f_1.tsv"] {
        let bytes = std::fs::read(f.join("S01").join(name)).unwrap();
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        gz.write_all(&bytes).unwrap();
        std::fs::write(
            f.join("S01").join(format!("{name}.gz")),
            gz.finish().unwrap(),
        )
        .unwrap();
    }
    // A stray copy of the force export as a second plate of another trial.
    copy_trial(&c.join("S02"), "S02_2.2_1", &f.join("S02"), "S02_2.2_1");
    std::fs::copy(
        f.join("S02/S02_2.2_1_f_1.tsv"),
        f.join("S02/S02_2.2_1_f_2.tsv"),
    )
    .unwrap();
    let o = d.join("o");
    let (code, err) = run(&["run", s(&f), "--out", s(&o)]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("S01/2.2/1: a second trial"), "{err}");
    assert!(err.contains("duplicates an earlier plate"), "{err}");
    let run_json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(o.join("run.json")).unwrap()).unwrap();
    assert_eq!(run_json["counts"]["trials"], 2);
    assert_eq!(run_json["counts"]["duplicates_skipped"], 1);
    let (h, rows) = read_csv(&o.join("subjects.csv"));
    let (subj, mass) = (col(&h, "subject"), col(&h, "body_mass_kg"));
    let m: f64 = rows.iter().find(|r| r[subj] == "S02").unwrap()[mass]
        .parse()
        .unwrap();
    assert!(m > 40.0 && m < 110.0, "the copy was summed in: {m} kg");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn trial_warnings_reach_the_log_run_json_and_the_page() {
    let d = tmp("warn");
    let c = small_cohort(&d);
    let mut rows = clean_rows(&c);
    // 6 % off the plates' mass: between ingest.mass_tolerance and ingest.mass_fail_fraction.
    let heavier = 1.06 * simulated_mass_kg(&c, "S01");
    rows[0][5] = format!("{heavier:.1}");
    let m = d.join("m");
    std::fs::create_dir_all(&m).unwrap();
    manifest(&m, &as_refs(&rows));
    let o = d.join("o");
    let (code, err) = run(&["run", s(&m), "--out", s(&o)]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("warning") && err.contains(&format!("{heavier:.1} kg")),
        "{err}"
    );
    let run_json = std::fs::read_to_string(o.join("run.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&run_json).unwrap();
    assert_eq!(v["warnings"][0]["trial"], "S01/2.2/1", "{run_json}");
    let page = std::fs::read_to_string(o.join("index.html")).unwrap();
    assert!(page.contains("Warnings") && page.contains("S01/2.2/1"));
    let _ = std::fs::remove_dir_all(&d);
}

/// A manifest mass far from the plates' (another subject's, or a plate left out) fails that
/// trial, naming both masses and the plate used; the others are analysed, and the exit code
/// says a trial failed.
#[test]
fn a_manifest_mass_far_from_the_plates_fails_the_trial() {
    let d = tmp("mass-fail");
    let c = small_cohort(&d);
    let mut rows = clean_rows(&c);
    let true_kg = simulated_mass_kg(&c, "S01");
    rows[0][5] = format!("{:.1}", 1.25 * true_kg);
    let m = d.join("m");
    std::fs::create_dir_all(&m).unwrap();
    manifest(&m, &as_refs(&rows));
    let o = d.join("o");
    let (code, err) = run(&["run", s(&m), "--out", s(&o)]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("S01/2.2/1: FAILED")
            && err.contains(&format!("{:.1} kg", 1.25 * true_kg))
            && err.contains(&format!("{true_kg:.1} kg"))
            && err.contains("plate 1")
            && err.contains("ingest.mass_fail_fraction"),
        "{err}"
    );
    let failures = std::fs::read_to_string(o.join("failures.csv")).unwrap();
    assert!(failures.contains("mass_fail_fraction"), "{failures}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_bad_marker_value_is_blamed_on_the_marker_file() {
    let d = tmp("blame");
    let c = small_cohort(&d);
    let f = c.join("S01/S01_2.2_1.tsv");
    let text = std::fs::read_to_string(&f).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let k = lines.len() - 50;
    let mut fields: Vec<String> = lines[k].split('\t').map(String::from).collect();
    fields[4] = "1e308".into();
    lines[k] = fields.join("\t");
    std::fs::write(&f, lines.join("\n") + "\n").unwrap();
    let (code, err) = run(&["inspect", s(&f)]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("S01_2.2_1.tsv") && !err.contains("_f_1") && err.contains("1e308"),
        "{err}"
    );
    assert!(!err.contains("S01_2.2_1.tsv: S01_2.2_1.tsv"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[cfg(unix)]
#[test]
fn two_non_utf8_folders_stay_two_subjects() {
    use std::os::unix::ffi::OsStrExt;
    let d = tmp("nonutf8");
    let c = small_cohort(&d);
    let f = d.join("folder");
    let a = f.join(std::ffi::OsStr::from_bytes(b"S\xff"));
    let b = f.join(std::ffi::OsStr::from_bytes(b"S\xfe"));
    copy_trial(&c.join("S01"), "S01_2.2_1", &a, "x_2.2_1");
    copy_trial(&c.join("S02"), "S02_2.2_1", &b, "x_2.2_1");
    let o = d.join("o");
    let (code, err) = run(&["run", s(&f), "--out", s(&o)]);
    assert_eq!(code, Some(0), "{err}");
    let (h, rows) = read_csv(&o.join("subjects.csv"));
    let subj = col(&h, "subject");
    let mut names: Vec<&str> = rows.iter().map(|r| r[subj].as_str()).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), 2, "{names:?}");
    assert!(
        names.iter().all(|n| n.starts_with("S\u{fffd}~")),
        "{names:?}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn condition_labels_with_units_are_still_the_1_2_hz_condition() {
    let d = tmp("labels");
    let c = d.join("cohort");
    cohort(&c, "1.2,3.6", "10");
    let m = std::fs::read_to_string(c.join("trials.csv")).unwrap();
    std::fs::write(
        c.join("trials.csv"),
        m.replace(",1.2,", ",1.2 Hz,")
            .replace(",3.6,", ",hop_3.6hz,"),
    )
    .unwrap();
    let o = d.join("o");
    let (code, err) = run(&["run", s(&c), "--out", s(&o)]);
    assert_eq!(code, Some(0), "{err}");
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(o.join("run.json")).unwrap()).unwrap();
    let tried: Vec<&str> = v["grouping"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["condition"].as_str().unwrap())
        .collect();
    assert_eq!(
        tried,
        vec!["1.2 Hz"],
        "the default 1.2 Hz grouping finds `1.2 Hz`"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_same_recording_reached_twice_counts_once_and_odd_names_are_listed() {
    use std::os::unix::ffi::OsStrExt;
    let d = tmp("same-recording");
    let c = d.join("c3d");
    crate::common::small_cohort(&c, "21", &["--format", "c3d"]);
    let src = c.join("S01/S01_2.2_1.c3d");
    let f = d.join("folder");
    std::fs::create_dir_all(f.join("S01")).unwrap();
    std::fs::create_dir_all(f.join("S09")).unwrap();
    std::fs::copy(&src, f.join("S01/S01_2.2_1.c3d")).unwrap();
    // A byte-identical copy and a hard link under other names, a linked folder.
    std::fs::copy(&src, f.join("S09/S09_2.2_1.c3d")).unwrap();
    std::fs::hard_link(f.join("S01/S01_2.2_1.c3d"), f.join("S09/S09_2.2_2.c3d")).unwrap();
    std::os::unix::fs::symlink(f.join("S01"), f.join("S01link")).unwrap();
    // A second, different trial under a name that is not UTF-8.
    let odd = f.join("S02");
    std::fs::create_dir_all(&odd).unwrap();
    let name = std::ffi::OsStr::from_bytes(b"S02\xff_2.2_1.c3d");
    std::fs::copy(c.join("S02/S02_2.2_1.c3d"), odd.join(name)).unwrap();
    let o = d.join("o");
    let (code, err) = run(&["run", s(&f), "--out", s(&o)]);
    assert_eq!(code, Some(0), "{err}");
    let run_json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(o.join("run.json")).unwrap()).unwrap();
    assert_eq!(
        run_json["counts"]["trials"].as_u64().unwrap()
            - run_json["counts"]["duplicates_skipped"].as_u64().unwrap(),
        2,
        "{err}"
    );
    assert!(err.contains("the same recording"), "{err}");
    let (h, rows) = read_csv(&o.join("stances.csv"));
    let subj = col(&h, "subject");
    let mut subjects: Vec<&str> = rows.iter().map(|r| r[subj].as_str()).collect();
    subjects.dedup();
    assert_eq!(subjects.len(), 2, "{subjects:?}");
    // The manifest's own spelling of one path twice counts once as well.
    let m = d.join("m");
    std::fs::create_dir_all(&m).unwrap();
    std::fs::write(
        m.join("trials.csv"),
        format!(
            "subject,condition,trial,markers,force\nA,2.2,1,,{}\nB,2.2,1,,{}\n",
            src.display(),
            c.join("S01/../S01/S01_2.2_1.c3d").display()
        ),
    )
    .unwrap();
    let (code, err) = run(&["run", s(&m), "--out", s(&d.join("o2"))]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("the same files as trial A/2.2/1"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

/// A command's leading arguments and its ranged flags: (flag, just below, just above).
type Cases<'a> = (&'a [&'a str], &'a [(&'a str, &'a str, &'a str)]);

/// Every ranged flag of every command, just beyond each end of its range and as NaN, is
/// refused by its parser with exit code 2, naming the flag and the range; nothing is written.
#[test]
fn every_ranged_flag_is_refused_beyond_its_range_by_name() {
    let d = tmp("flag-ranges");
    let o = d.join("out");
    let o = s(&o);
    let commands: [Cases; 4] = [
        (
            &["simulate", "--out", o],
            &[
                ("--subjects", "0", "1001"),
                ("--trials", "0", "101"),
                ("--seconds", "1.9", "600.1"),
                ("--marker-noise-mm", "-0.1", "50.1"),
                ("--force-noise-n", "-1", "1001"),
                ("--plate-offset-n", "-10001", "10001"),
                ("--drift-n-per-s", "-101", "101"),
                ("--hum-n", "-1", "1001"),
                ("--long-gap-ms", "-1", "5001"),
                ("--marker-rate-hz", "49", "10001"),
                ("--force-rate-hz", "99", "20001"),
                ("--segment-mass-sd", "-0.1", "0.6"),
                ("--posture-error-mm", "-1", "51"),
                ("--wobble-mm", "-1", "51"),
                ("--tuck-mm", "-1", "201"),
                ("--lean-deg", "-31", "31"),
            ],
        ),
        (
            &["model"],
            &[
                ("--stiffness", "0.5", "1001"),
                ("--stiffness-rate", "-1001", "1001"),
                ("--rest-length-rate", "-11", "11"),
                ("--damping", "-0.1", "11"),
                ("--stiffness-velocity", "-1001", "1001"),
            ],
        ),
        (
            &["slurm", "data/sample", "--out", o],
            &[("--tasks", "0", "100001"), ("--cpus-per-task", "0", "257")],
        ),
        (
            &["run", "data/sample", "--out", o],
            &[("--jobs", "0", "257")],
        ),
    ];
    for (command, flags) in commands {
        for &(flag, below, above) in flags {
            for bad in [below, above, "NaN"] {
                let mut args = command.to_vec();
                let given = format!("{flag}={bad}");
                args.push(&given);
                let (code, err) = run(&args);
                assert_eq!(code, Some(2), "{args:?}: {err}");
                assert!(
                    err.contains(flag) && err.contains("from "),
                    "{args:?}: {err}"
                );
            }
        }
    }
    assert!(!Path::new(o).exists(), "a refused flag wrote {o}");
}
