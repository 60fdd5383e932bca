//! Byte-identical tables across thread counts and re-runs, and after an interrupted run.

use crate::common::*;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[test]
fn jobs_1_and_2_and_reruns_are_byte_identical() {
    let d = tmp("determinism");
    let c = d.join("cohort");
    cohort(&c, "1.2,3.6", "8");
    let runs = [("j1", "1", false), ("j2", "2", false), ("j2b", "2", true)];
    for (name, jobs, force) in runs {
        let o = d.join(name);
        let mut args = vec![
            "run",
            c.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
            "--jobs",
            jobs,
        ];
        if force {
            args.push("--force");
        }
        assert!(legspring(&args).status.success());
    }
    for t in TABLES {
        let a = std::fs::read(d.join("j1").join(t)).unwrap();
        assert_eq!(
            a,
            std::fs::read(d.join("j2").join(t)).unwrap(),
            "{t}: jobs 1 vs 2"
        );
        assert_eq!(
            a,
            std::fs::read(d.join("j2b").join(t)).unwrap(),
            "{t}: re-run"
        );
    }
    // A re-run without --force skips every trial and still writes identical tables.
    let out = legspring(&[
        "run",
        c.to_str().unwrap(),
        "--out",
        d.join("j1").to_str().unwrap(),
    ]);
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("8 unchanged"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for t in TABLES {
        assert_eq!(
            std::fs::read(d.join("j1").join(t)).unwrap(),
            std::fs::read(d.join("j2").join(t)).unwrap(),
            "{t}: cached re-run"
        );
    }
    // A report or live setting is not what a trial's analysis reads: every trial is reused and
    // the report made again; an estimate setting analyses every trial again.
    let rerun = |set: &str| {
        let out = legspring_ok(&[
            "run",
            c.to_str().unwrap(),
            "--out",
            d.join("j1").to_str().unwrap(),
            "--set",
            set,
        ]);
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    for set in ["report.weighting=pooled_stances", "live.lag_s=0.05"] {
        let log = rerun(set);
        assert!(log.contains("(0 analysed, 8 unchanged)"), "{set}: {log}");
    }
    let log = rerun("estimate.cutoff_hz=20");
    assert!(log.contains("(8 analysed, 0 unchanged)"), "{log}");
    let _ = std::fs::remove_dir_all(&d);
}

/// A re-run whose trials, settings and report files are unchanged writes no report file; an
/// edited report file or other settings bring the report back, byte-identical.
#[test]
fn a_report_from_cache_entries_is_byte_identical_and_a_damaged_entry_is_analysed_again() {
    let d = tmp("cache-entries");
    let c = d.join("cohort");
    cohort(&c, "1.2,3.6", "8");
    let (fresh, o) = (d.join("fresh"), d.join("cached"));
    for out in [&fresh, &o] {
        legspring_ok(&["run", c.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    }
    let entries: Vec<PathBuf> = std::fs::read_dir(o.join("cache"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.extension()
                .is_some_and(|x| x == pipeline::run::CACHE_EXTENSION)
        })
        .collect();
    assert_eq!(entries.len(), 8, "one entry per trial: {entries:?}");
    // Without the report's record the report is rebuilt, from the entries alone; one entry is
    // cut short and one is garbage: those two trials are analysed again, the six others read.
    std::fs::remove_file(o.join("cache").join("report.json")).unwrap();
    let bytes = std::fs::read(&entries[0]).unwrap();
    std::fs::write(&entries[0], &bytes[..bytes.len() / 2]).unwrap();
    std::fs::write(&entries[1], b"\x93\xff not MessagePack").unwrap();
    let out = legspring_ok(&["run", c.to_str().unwrap(), "--out", o.to_str().unwrap()]);
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(log.contains("(2 analysed, 6 unchanged)"), "{log}");
    for t in TABLES {
        assert_eq!(
            std::fs::read(fresh.join(t)).unwrap(),
            std::fs::read(o.join(t)).unwrap(),
            "{t}: from the cache entries"
        );
    }
    assert_eq!(
        std::fs::read(&entries[0]).unwrap(),
        bytes,
        "entry rewritten"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_unchanged_report_is_not_rewritten_and_an_edited_one_is() {
    use std::os::unix::fs::MetadataExt;
    let d = tmp("reuse");
    let c = d.join("cohort");
    cohort(&c, "1.2,3.6", "8");
    let o = d.join("out");
    let run = |extra: &[&str]| {
        let mut args = vec!["run", c.to_str().unwrap(), "--out", o.to_str().unwrap()];
        args.extend_from_slice(extra);
        let out = legspring_ok(&args);
        let run: serde_json::Value =
            serde_json::from_slice(&std::fs::read(o.join("run.json")).unwrap()).unwrap();
        (
            String::from_utf8_lossy(&out.stderr).to_string(),
            run["counts"]["report_unchanged"].as_bool().unwrap(),
        )
    };
    let inode = |f: &str| std::fs::metadata(o.join(f)).unwrap().ino();
    let (_, unchanged) = run(&[]);
    assert!(!unchanged);
    let first: Vec<Vec<u8>> = TABLES
        .iter()
        .map(|t| std::fs::read(o.join(t)).unwrap())
        .collect();
    let before = [inode("profiles.csv"), inode("index.html")];
    let (log, unchanged) = run(&[]);
    assert!(unchanged && log.contains("unchanged: the inputs"), "{log}");
    assert_eq!(
        before,
        [inode("profiles.csv"), inode("index.html")],
        "rewritten"
    );
    // An edited table is noticed and written again, as it was.
    let mut edited = first[0].clone();
    edited.extend_from_slice(b"x\n");
    std::fs::write(o.join(TABLES[0]), &edited).unwrap();
    let (_, unchanged) = run(&[]);
    assert!(!unchanged);
    for (t, bytes) in TABLES.iter().zip(&first) {
        assert_eq!(&std::fs::read(o.join(t)).unwrap(), bytes, "{t}");
    }
    // Other settings, or --force, write the report.
    let (_, unchanged) = run(&["--set", "report.figures=svg"]);
    assert!(!unchanged);
    let (_, unchanged) = run(&["--set", "report.figures=svg"]);
    assert!(unchanged);
    let (_, unchanged) = run(&["--set", "report.figures=svg", "--force"]);
    assert!(!unchanged);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn killed_run_completes_on_rerun() {
    let d = tmp("kill");
    let c = d.join("cohort");
    cohort(&c, "1.2,2.2,3.6", "10");
    let clean = d.join("clean");
    assert!(legspring(&[
        "run",
        c.to_str().unwrap(),
        "--out",
        clean.to_str().unwrap(),
        "--jobs",
        "1"
    ])
    .status
    .success());
    let o = d.join("killed");
    let mut child = bin()
        .args([
            "run",
            c.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
            "--jobs",
            "1",
        ])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Kill as soon as the first trial result is in the cache (mid-run).
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(20) {
        let n = std::fs::read_dir(o.join("cache"))
            .map(|d| {
                d.filter(|e| {
                    e.as_ref().is_ok_and(|e| {
                        e.path()
                            .extension()
                            .is_some_and(|x| x == pipeline::run::CACHE_EXTENSION)
                    })
                })
                .count()
            })
            .unwrap_or(0);
        if n >= 1 {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    // The kill must interrupt the run: it is still going, and its report is not written yet.
    assert!(
        child.try_wait().unwrap().is_none(),
        "the first run ended before it was killed; the test proves nothing"
    );
    child.kill().unwrap();
    let _ = child.wait();
    assert!(
        !o.join("run.json").exists(),
        "the killed run got as far as run.json"
    );
    let out = legspring(&["run", c.to_str().unwrap(), "--out", o.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for t in TABLES {
        assert_eq!(
            std::fs::read(clean.join(t)).unwrap(),
            std::fs::read(o.join(t)).unwrap(),
            "{t}"
        );
    }
    // No temporary files left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&o)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    let _ = std::fs::remove_dir_all(&d);
}
