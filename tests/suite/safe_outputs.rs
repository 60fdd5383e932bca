//! Outputs no name can hijack and no failure can mix: hostile labels in every place a page,
//! a table, a log line or a file name shows them; a report that fails to write; side files
//! that are not files; damaged cache entries; the simulator's overwrites; empty work.

use crate::common::*;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn run(args: &[&str]) -> (Option<i32>, String) {
    let out = legspring(args);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The first trial cache entry of an output folder.
fn first_entry(out: &Path) -> PathBuf {
    std::fs::read_dir(out.join("cache"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "msgpack"))
        .unwrap()
}

/// Runs the binary with a deadline: a run that hangs fails the test instead of the suite.
fn run_within(args: &[&str], limit: Duration) -> (Option<i32>, String) {
    let mut child = bin()
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > limit {
            child.kill().unwrap();
            panic!("legspring {} hung for {limit:?}", args.join(" "));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A cohort of 4 subjects at 1.2 Hz (two strategies, so the condition is split into groups
/// naming subjects) and 2.2 Hz, 8 s trials, listed in a manifest whose subject names are
/// `names`.
fn renamed_cohort(d: &Path, names: &[&str; 4]) -> PathBuf {
    let c = d.join("cohort");
    cohort(&c, "1.2,2.2", "8");
    let text = std::fs::read_to_string(c.join("trials.csv")).unwrap();
    let mut out = String::new();
    for (i, line) in text.lines().enumerate() {
        if i == 0 {
            out += line;
        } else {
            let (subject, rest) = line.split_once(',').unwrap();
            let k: usize = subject.trim_start_matches('S').parse().unwrap();
            // CSV-quote the name (it may hold quotes and commas).
            out += &format!("\"{}\",{rest}", names[k - 1].replace('"', "\"\""));
        }
        out += "\n";
    }
    std::fs::write(c.join("trials.csv"), out).unwrap();
    c
}

/// Every file under `dir` (following the report's links), relative path → bytes.
fn files(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let mut all = std::collections::BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
            // The report's own folders and the lock (which names the last holder) aside.
            if rel.starts_with('.') || rel.starts_with("cache") {
                continue;
            }
            if p.is_dir() {
                stack.push(p);
            } else {
                all.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    all
}

#[test]
fn hostile_names_reach_pages_and_tables_as_text_only() {
    let d = tmp("html-names");
    let names = [
        "<script>alert(1)</script>",
        "\"><img src=x onerror=alert(2)>",
        "=HYPERLINK(\"http://x\")",
        "S&amp;4",
    ];
    let c = renamed_cohort(&d, &names);
    let o = d.join("o");
    let (code, err) = run(&["run", s(&c), "--out", s(&o)]);
    assert_eq!(code, Some(0), "{err}");
    let index = std::fs::read_to_string(o.join("index.html")).unwrap();
    // The split at 1.2 Hz names subjects in the grouping list.
    assert!(index.contains("split: I = "), "no grouping split to test");
    let mut pages = vec![("index.html".to_string(), index)];
    for e in std::fs::read_dir(o.join("trials")).unwrap() {
        let p = e.unwrap().path();
        pages.push((
            p.display().to_string(),
            std::fs::read_to_string(&p).unwrap(),
        ));
    }
    assert_eq!(pages.len(), 1 + 8, "one page per trial");
    for (name, html) in &pages {
        for bad in ["<script>alert", "<img src=x", "onerror=alert(2)>"] {
            assert!(
                !html.contains(bad),
                "{name} holds markup from a name: {bad}"
            );
        }
        assert!(
            !html.contains("S&amp;4<") && !html.contains(">S&amp;4 "),
            "{name}: `&` unescaped"
        );
    }
    let index = &pages[0].1;
    assert!(index.contains("&lt;script&gt;alert(1)&lt;/script&gt;"));
    assert!(index.contains("S&amp;amp;4"));
    // The SVG figures hold names as text too.
    for e in std::fs::read_dir(o.join("figures")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "svg") {
            let svg = std::fs::read_to_string(&p).unwrap();
            assert!(
                !svg.contains("<script>") && !svg.contains("<img"),
                "{}",
                p.display()
            );
        }
    }
    // Spreadsheets see the formula-like name as text; Parquet keeps it as it is.
    let (h, rows) = read_csv(&o.join("subjects.csv"));
    let subj = col(&h, "subject");
    assert!(
        rows.iter().any(|r| r[subj] == "'=HYPERLINK(\"http://x\")"),
        "{rows:?}"
    );
    assert!(!rows.iter().any(|r| r[subj].starts_with('=')));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn escape_sequences_in_folder_names_reach_the_terminal_escaped() {
    let d = tmp("terminal");
    let c = d.join("c");
    small_cohort(&c, "3", &[]);
    let from = c.join("S01");
    let evil = d.join("in").join("S\u{1b}[2J\u{1b}]0;pwned\u{7}");
    std::fs::create_dir_all(&evil).unwrap();
    for e in std::fs::read_dir(&from).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, evil.join(p.file_name().unwrap())).unwrap();
    }
    let out = legspring(&["run", s(&d.join("in")), "--out", s(&d.join("o"))]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(
        !out.stderr.contains(&0x1b) && !out.stderr.contains(&0x07),
        "{err}"
    );
    assert!(err.contains("S\\u{1b}[2J"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn trials_whose_names_joined_alike_stay_two_trials() {
    let d = tmp("identities");
    let c = d.join("c");
    cohort(&c, "2.2", "8");
    // Four different trials under names that joined with a separator would read alike.
    let mut rows = String::from("subject,condition,trial,markers,force\n");
    for (k, (subject, condition)) in [("A_B", "C"), ("A", "B_C"), ("A/B", "C"), ("A", "B/C")]
        .iter()
        .enumerate()
    {
        for suffix in [".tsv", "_f_1.tsv"] {
            std::fs::copy(
                c.join(format!("S0{n}/S0{n}_2.2_1{suffix}", n = k + 1)),
                d.join(format!("t{k}{suffix}")),
            )
            .unwrap();
        }
        rows += &format!("{subject},{condition},1,t{k}.tsv,t{k}_f_1.tsv\n");
    }
    std::fs::write(d.join("trials.csv"), rows).unwrap();
    let o = d.join("o");
    let (code, err) = run(&["run", s(&d), "--out", s(&o)]);
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("skipped"), "{err}");
    let pages = std::fs::read_dir(o.join("trials")).unwrap().count();
    assert_eq!(pages, 4, "one page per trial");
    let run_json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(o.join("run.json")).unwrap()).unwrap();
    assert_eq!(run_json["counts"]["trials"], 4);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_report_that_cannot_be_written_leaves_the_previous_one_whole() {
    let d = tmp("failed-report");
    let c = d.join("c");
    small_cohort(&c, "5", &[]);
    let o = d.join("o");
    let (code, err) = run(&["run", s(&c), "--out", s(&o)]);
    assert_eq!(code, Some(0), "{err}");
    // One figure removed: the next run must rewrite the report (its trials come from the
    // cache), and does so with every file limited to 1 KiB, so it fails part-way.
    let figure = std::fs::read_dir(o.join("figures"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "svg"))
        .unwrap();
    std::fs::remove_file(&figure).unwrap();
    let before = files(&o);
    let failed = std::process::Command::new("sh")
        .arg("-c")
        .arg("trap '' XFSZ; ulimit -f 1; exec \"$0\" run \"$1\" --out \"$2\"")
        .arg(env!("CARGO_BIN_EXE_legspring"))
        .arg(&c)
        .arg(&o)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&failed.stderr);
    assert_eq!(failed.status.code(), Some(2), "{err}");
    assert!(
        err.contains("previous report") && err.contains("unchanged"),
        "{err}"
    );
    assert_eq!(files(&o), before, "the failed run changed the live report");
    assert_eq!(
        std::fs::read_dir(o.join(".reports")).unwrap().count(),
        1,
        "the failed report's folder is left"
    );
    // The next run writes it whole again.
    let (code, err) = run(&["run", s(&c), "--out", s(&o)]);
    assert_eq!(code, Some(0), "{err}");
    assert!(figure.exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn side_files_that_are_not_files_are_refused_without_hanging() {
    let d = tmp("side-files");
    let c = d.join("c");
    small_cohort(&c, "6", &[]);
    let fifo = d.join("fifo");
    mkfifo(&fifo);
    let o = d.join("o");
    for config in [s(&fifo), "/dev/zero"] {
        let (code, err) = run_within(
            &["run", s(&c), "--out", s(&o), "--config", config],
            Duration::from_secs(30),
        );
        assert_eq!(code, Some(2), "{err}");
        assert!(
            err.contains(config) && err.contains("regular file"),
            "{err}"
        );
    }
    // Cache entries and the cache's input record that are FIFOs: analysed again, refused.
    let (code, err) = run(&["run", s(&c), "--out", s(&o)]);
    assert_eq!(code, Some(0), "{err}");
    mkfifo(&first_entry(&o));
    let (code, err) = run_within(&["merge", "--out", s(&o)], Duration::from_secs(30));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("damaged cache entry"), "{err}");
    mkfifo(&o.join("cache/input.json"));
    let (code, err) = run_within(&["merge", "--out", s(&o)], Duration::from_secs(30));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("input.json"), "{err}");
    // Thread counts from the environment are capped like --jobs.
    let out = bin()
        .args(["run", s(&c), "--out", s(&o)])
        .env("RAYON_NUM_THREADS", "100000")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("RAYON_NUM_THREADS"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_damaged_cache_entry_is_analysed_again_and_refused_by_merge() {
    let d = tmp("damaged-entry");
    let c = d.join("c");
    small_cohort(&c, "7", &[]);
    let (clean, o) = (d.join("clean"), d.join("o"));
    for out in [&clean, &o] {
        let (code, err) = run(&["run", s(&c), "--out", s(out)]);
        assert_eq!(code, Some(0), "{err}");
    }
    let entry = first_entry(&o);
    let mut bytes = std::fs::read(&entry).unwrap();
    let mid = bytes.len() / 2;
    for b in &mut bytes[mid..mid + 50] {
        *b ^= 0x5a;
    }
    std::fs::write(&entry, &bytes).unwrap();
    let (code, err) = run(&["merge", "--out", s(&o)]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("damaged cache entry")
            && err.contains(entry.file_name().unwrap().to_str().unwrap()),
        "{err}"
    );
    let (code, err) = run(&["run", s(&c), "--out", s(&o)]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("1 analysed, 1 unchanged"), "{err}");
    for t in ["profiles.csv", "stances.csv", "subjects.csv"] {
        assert_eq!(
            std::fs::read(clean.join(t)).unwrap(),
            std::fs::read(o.join(t)).unwrap(),
            "{t}"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_simulator_refuses_repeated_conditions_and_an_existing_cohort() {
    let d = tmp("simulate-overwrite");
    for conditions in ["2,2", "1.2,1.20", "preferred,preferred"] {
        let o = d.join(conditions.replace(',', "-"));
        let (code, err) = run(&[
            "simulate",
            "--out",
            s(&o),
            "--subjects",
            "1",
            "--conditions",
            conditions,
            "--seconds",
            "8",
        ]);
        assert_eq!(code, Some(2), "{conditions}: {err}");
        assert!(err.contains("same condition"), "{err}");
    }
    let o = d.join("cohort");
    let args = [
        "simulate",
        "--out",
        s(&o),
        "--subjects",
        "1",
        "--conditions",
        "2.2",
        "--seconds",
        "8",
    ];
    assert_eq!(run(&args).0, Some(0));
    let (code, err) = run(&args);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--force"), "{err}");
    let mut forced = args.to_vec();
    forced.push("--force");
    assert_eq!(run(&forced).0, Some(0));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_manifest_without_rows_is_refused_naming_it() {
    let d = tmp("empty-manifest");
    std::fs::write(
        d.join("trials.csv"),
        "subject,condition,trial,markers,force\n",
    )
    .unwrap();
    let (code, err) = run(&["run", s(&d), "--out", s(&d.join("o"))]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("trials.csv") && err.contains("no rows"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_closed_log_or_output_pipe_never_costs_the_results() {
    let d = tmp("closed-pipe");
    let c = d.join("c");
    small_cohort(&c, "8", &[]);
    let o = d.join("o");
    let mut child = bin()
        .args(["run", s(&c), "--out", s(&o), "--jobs", "1"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The reader of the log goes away at once (as `… 2>&1 | head -0` would).
    drop(child.stderr.take());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0), "{status:?}");
    assert!(o.join("profiles.csv").exists() && o.join("run.json").exists());
    let mut child = bin()
        .args(["inspect", s(&c.join("S01/S01_2.2_1.tsv"))])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    assert_eq!(child.wait().unwrap().code(), Some(0));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_failed_trial_named_like_a_formula_reaches_failures_csv_as_text() {
    let d = tmp("failures-formula");
    let c = d.join("c");
    small_cohort(&c, "9", &[]);
    let mut manifest = std::fs::read_to_string(c.join("trials.csv")).unwrap();
    manifest += "=1+1,2.2,1,,missing_f_1.tsv,\n";
    std::fs::write(c.join("trials.csv"), manifest).unwrap();
    let o = d.join("o");
    let (code, err) = run(&["run", s(&c), "--out", s(&o)]);
    assert_eq!(code, Some(1), "{err}");
    let (h, rows) = read_csv(&o.join("failures.csv"));
    let trial = col(&h, "trial");
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0][trial], "'=1+1/2.2/1");
    let _ = std::fs::remove_dir_all(&d);
}
