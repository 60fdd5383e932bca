//! Memory under hostile inputs (`cargo bench --bench hostile_memory`): a cohort of good trials
//! plus a decompression bomb (a small `.tsv.gz` that inflates to 2 GiB), a C3D whose header
//! claims 24 337 points, `/dev/zero` as a force file and a FIFO, run with the default settings
//! and `--jobs 2`. Prints the peak resident memory of the run (VmHWM, from run.json) next to the
//! same cohort without the hostile rows, and exits non-zero if the hostile run passes 1 GB or
//! loses a good trial. A harness, not a timed test.
// Tests print their measurements to stderr (the terminal rule is for the binary's log).
#![allow(clippy::disallowed_macros)]

use std::io::Write;
use std::path::Path;
use std::process::Command;

const LIMIT_MB: f64 = 1024.0;

fn legspring(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_legspring"))
        .args(args)
        .output()
        .expect("the legspring binary runs")
}

fn peak_mb(out: &Path) -> f64 {
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("run.json")).expect("run.json")).unwrap();
    v["peak_rss_mb"].as_f64().expect("peak_rss_mb")
}

/// Lines of `0` appended to each amplified file: 120 MB of text, within the byte limit, that
/// held as the readers held rows before the sample budget would take 7–24 GB.
const AMPLIFIED_LINES: usize = 60_000_000;

/// One dense file of each text format, as (markers, force) of a manifest row: a trial of
/// the format (simulated, 8 s, or the repository's BioWare and vertical-force files) whose signal
/// file has [`AMPLIFIED_LINES`] lines of `0` appended (the QTM force export gzipped, 120 KB).
fn amplified_files(d: &Path) -> Vec<(Option<std::path::PathBuf>, std::path::PathBuf)> {
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/ingest/tests/data");
    let tail = b"\n0".repeat(AMPLIFIED_LINES);
    let amplify = |p: &Path| {
        let mut text = std::fs::read(p).unwrap();
        text.extend_from_slice(&tail);
        std::fs::write(p, text).unwrap();
    };
    let mut rows = Vec::new();
    for (format, markers, force) in [
        ("qtm", Some("S01_2.2_1.tsv"), "S01_2.2_1_f_1.tsv"),
        ("nexus", None, "S01_2.2_1.csv"),
        ("trc-mot", Some("S01_2.2_1.trc"), "S01_2.2_1.mot"),
        ("trc-forces", Some("S01_2.2_1.trc"), "S01_2.2_1.forces"),
    ] {
        let dir = d.join(format!("amp-{format}"));
        let sim = legspring(&[
            "simulate",
            "--out",
            &s(&dir),
            "--subjects",
            "1",
            "--conditions",
            "2.2",
            "--seconds",
            "8",
            "--format",
            format,
        ]);
        assert!(
            sim.status.success(),
            "{}",
            String::from_utf8_lossy(&sim.stderr)
        );
        let force = dir.join("S01").join(force);
        let markers = markers.map(|m| dir.join("S01").join(m));
        // The OpenSim pair's marker file is the dense one, the others' force file.
        match (format, &markers) {
            ("trc-mot", Some(m)) => amplify(m),
            _ => amplify(&force),
        }
        if format == "qtm" {
            // The same dense text gzipped: 120 MB from 120 KB.
            let gz = force.with_extension("tsv.gz");
            let mut enc = flate2::write::GzEncoder::new(
                std::fs::File::create(&gz).unwrap(),
                flate2::Compression::fast(),
            );
            enc.write_all(&std::fs::read(&force).unwrap()).unwrap();
            enc.finish().unwrap();
            std::fs::remove_file(&force).unwrap();
            rows.push((markers, gz));
            continue;
        }
        rows.push((markers, force));
    }
    for (name, rel) in [
        ("bioware_amp.txt", "biomdp/kistler_CMJ_1plate.txt"),
        ("vertical_amp_f_1.txt", "formats/jump1.txt"),
    ] {
        let p = d.join(name);
        std::fs::copy(data.join(rel), &p).unwrap();
        amplify(&p);
        rows.push((None, p));
    }
    rows
}

fn main() {
    let d = std::env::temp_dir().join(format!("legspring-hostile-mem-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let c = d.join("cohort");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let sim = legspring(&[
        "simulate",
        "--out",
        &s(&c),
        "--subjects",
        "4",
        "--conditions",
        "2.2,3.6",
        "--seconds",
        "30",
    ]);
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    let clean = std::fs::read_to_string(c.join("trials.csv")).unwrap();

    // The bomb: 2 GiB of digits and tabs, gzipped (≈ 2 MB).
    let bomb = d.join("bomb_f_1.tsv.gz");
    let mut gz = flate2::write::GzEncoder::new(
        std::fs::File::create(&bomb).unwrap(),
        flate2::Compression::fast(),
    );
    let chunk = b"0\t".repeat(1 << 19);
    for _ in 0..2048 {
        gz.write_all(&chunk).unwrap();
    }
    gz.finish().unwrap();
    // The liar: TYPE-2.C3D with 24 337 points in its header.
    let mut c3d = std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/ingest/tests/data/c3d-org/TYPE-2.C3D"),
    )
    .unwrap();
    c3d[2..4].copy_from_slice(&24337u16.to_le_bytes());
    let liar = d.join("liar.c3d");
    std::fs::write(&liar, &c3d).unwrap();
    let amplified = amplified_files(&d);
    let fifo = d.join("fifo_f_1.tsv");
    let _ = Command::new("mkfifo").arg(&fifo).status();

    let first_markers = clean
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .nth(3)
        .unwrap()
        .to_string();
    let markers = s(&c.join(first_markers));
    let hostile = format!(
        "{clean}X1,2.2,1,{markers},{},\nX2,2.2,1,,{},\nX3,2.2,1,{markers},/dev/zero,\nX4,2.2,1,{markers},{},\n",
        s(&bomb),
        s(&liar),
        s(&fifo)
    );
    let h = d.join("hostile");
    std::fs::create_dir_all(&h).unwrap();
    let hostile = amplified
        .iter()
        .enumerate()
        .fold(hostile, |h, (k, (markers, force))| {
            format!(
                "{h}A{k},2.2,1,{},{},70\n",
                markers.as_deref().map(s).unwrap_or_default(),
                s(force)
            )
        });
    // Paths in the clean part are relative to the cohort folder.
    let hostile = hostile.replace(",S0", &format!(",{}/S0", s(&c)));
    std::fs::write(h.join("trials.csv"), hostile).unwrap();

    let run = |input: &Path, out: &Path| {
        let o = legspring(&["run", &s(input), "--out", &s(out), "--jobs", "2", "--force"]);
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (code_clean, err) = run(&c, &d.join("out_clean"));
    assert_eq!(code_clean, Some(0), "{err}");
    let (code, err) = run(&h, &d.join("out_hostile"));
    assert_eq!(code, Some(1), "{err}");
    let budget_refusals = err
        .lines()
        .filter(|l| l.trim_start().starts_with('A') && l.contains("ingest.max_samples_m"))
        .count();
    let (peak_clean, peak_hostile) = (
        peak_mb(&d.join("out_clean")),
        peak_mb(&d.join("out_hostile")),
    );
    let same = [
        "profiles.csv",
        "stances.csv",
        "conditions.csv",
        "subjects.csv",
    ]
    .iter()
    .all(|t| {
        std::fs::read(d.join("out_clean").join(t)).unwrap()
            == std::fs::read(d.join("out_hostile").join(t)).unwrap()
    });
    println!("hostile_memory: 8 good trials (30 s, 1 kHz) + bomb (2 GiB inflated), lying C3D header, /dev/zero, FIFO, and {} amplified files (one per text format, 60 M short lines each); --jobs 2", amplified.len());
    println!("  peak RSS, good trials only: {peak_clean:.0} MB");
    println!("  peak RSS, with the hostile inputs: {peak_hostile:.0} MB (limit {LIMIT_MB:.0} MB)");
    println!("  good trials' tables byte-identical: {same}");
    println!(
        "  amplified files refused by the sample budget: {budget_refusals} of {}",
        amplified.len()
    );
    let _ = std::fs::remove_dir_all(&d);
    if peak_hostile > LIMIT_MB || !same || budget_refusals != amplified.len() {
        eprintln!("hostile_memory: FAILED");
        std::process::exit(1);
    }
}
