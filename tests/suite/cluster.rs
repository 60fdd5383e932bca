//! The cluster path without a cluster: `--shard auto` from SLURM's variables (arrays from 0 and
//! from 1 give the same tables as a single run), its refusal outside an array, and the scripts
//! `legspring slurm` writes. `.ci/slurm-test` runs the same on a real SLURM.

use crate::common::{bin, legspring, legspring_ok, tmp};
use std::path::Path;

const SLURM_VARS: [&str; 5] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_STEP",
];

#[test]
fn shard_auto_outside_an_array_exits_2_saying_why() {
    let d = tmp("shard-auto-none");
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/sample");
    let mut cmd = bin();
    for v in SLURM_VARS {
        cmd.env_remove(v);
    }
    let out = cmd
        .args([
            "run",
            sample.to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
            "--shard",
            "auto",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("SLURM_ARRAY_TASK_ID") && err.contains("not a SLURM array"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn arrays_from_zero_and_from_one_merge_to_the_single_run() {
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/sample");
    let d = tmp("shard-auto");
    let single = d.join("single");
    let out = legspring(&[
        "run",
        sample.to_str().unwrap(),
        "--out",
        single.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    for (min, max) in [(0, 2), (1, 3)] {
        let o = d.join(format!("array{min}"));
        for id in min..=max {
            let out = bin()
                .env("SLURM_ARRAY_TASK_ID", id.to_string())
                .env("SLURM_ARRAY_TASK_MIN", min.to_string())
                .env("SLURM_ARRAY_TASK_MAX", max.to_string())
                .env("SLURM_ARRAY_TASK_COUNT", "3")
                .env_remove("SLURM_ARRAY_TASK_STEP")
                .args([
                    "run",
                    sample.to_str().unwrap(),
                    "--out",
                    o.to_str().unwrap(),
                    "--shard",
                    "auto",
                ])
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(out.status.success(), "{err}");
            assert!(err.contains(&format!("shard {}/3", id - min + 1)), "{err}");
        }
        legspring_ok(&["merge", "--out", o.to_str().unwrap()]);
        for t in [
            "profiles.csv",
            "stances.csv",
            "conditions.csv",
            "subjects.csv",
            "subjects.parquet",
        ] {
            assert_eq!(
                std::fs::read(single.join(t)).unwrap(),
                std::fs::read(o.join(t)).unwrap(),
                "array from {min}: {t}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn slurm_writes_an_array_and_a_dependent_merge() {
    let d = tmp("slurm-scripts");
    let jobs = d.join("jobs");
    legspring_ok(&[
        "slurm",
        "data/sample",
        "--out",
        d.join("o'ut").to_str().unwrap(),
        "--tasks",
        "16",
        "--cpus-per-task",
        "4",
        "--write",
        jobs.to_str().unwrap(),
        "--set",
        "estimate.cutoff_hz=20",
    ]);
    let analyse = std::fs::read_to_string(jobs.join("analyse.sbatch")).unwrap();
    let merge = std::fs::read_to_string(jobs.join("merge.sbatch")).unwrap();
    let submit = std::fs::read_to_string(jobs.join("submit.sh")).unwrap();
    assert!(analyse.contains("#SBATCH --array=1-16") && analyse.contains("--cpus-per-task=4"));
    assert!(analyse.contains("--shard auto") && analyse.contains("${SLURM_CPUS_PER_TASK:-1}"));
    // Paths are absolute and shell-quoted (a quote in a folder name survives).
    assert!(
        analyse.contains("o'ut") && !analyse.contains("#SBATCH --output"),
        "{analyse}"
    );
    assert!(
        analyse.contains("'estimate.cutoff_hz=20'") && merge.contains("'estimate.cutoff_hz=20'")
    );
    assert!(merge.contains(" merge --out "));
    assert!(submit.contains("--dependency=afterok:"));
    // A bad setting is refused here, not on the nodes.
    let out = legspring(&[
        "slurm",
        "data/sample",
        "--out",
        "x",
        "--tasks",
        "2",
        "--set",
        "estimate.cutoff_hz=-1",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = legspring(&["slurm", "data/sample", "--out", "x", "--tasks", "0"]);
    assert_eq!(out.status.code(), Some(2));
    // Without --tasks the cohort's size decides: the sample's 12 trials are one task's work.
    let out = legspring_ok(&["slurm", "data/sample", "--out", "x"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("#SBATCH --array=1-1\n"), "{text}");
    let _ = std::fs::remove_dir_all(&d);
}

/// Writes an executable shell script.
fn script(path: &Path, body: &str) {
    use std::os::unix::fs::PermissionsExt;
    std::fs::write(path, format!("#!/bin/sh\n{body}")).unwrap();
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755)).unwrap();
}

#[test]
fn hostile_but_legal_paths_reach_sbatch_and_the_binary_intact() {
    let d = tmp("slurm-hostile");
    // A folder name with a space, both quotes, `$(…)`, a backtick and a semicolon.
    let weird = d.join("a b'c\"d$(touch PWNED)`touch PWNED2`;x");
    let out = weird.join("out");
    let jobs = weird.join("jobs");
    let fake = d.join("fakebin");
    std::fs::create_dir_all(&fake).unwrap();
    let calls = d.join("calls");
    // sbatch records each argument on a line of its own and answers a job id.
    script(
        &fake.join("sbatch"),
        &format!(
            "for a in \"$@\"; do printf '%s\\n' \"$a\" >> '{}'; done\necho 42\n",
            calls.display()
        ),
    );
    let args_seen = d.join("args");
    let fake_bin = d.join("fake-legspring");
    script(
        &fake_bin,
        &format!(
            "for a in \"$@\"; do printf '%s\\n' \"$a\" >> '{}'; done\n",
            args_seen.display()
        ),
    );
    legspring_ok(&[
        "slurm",
        "data/sample",
        "--out",
        out.to_str().unwrap(),
        "--tasks",
        "2",
        "--binary",
        fake_bin.to_str().unwrap(),
        "--write",
        jobs.to_str().unwrap(),
        "--set",
        "report.figures=none",
    ]);
    let path = format!(
        "{}:{}",
        fake.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let submitted = std::process::Command::new(jobs.join("submit.sh"))
        .env("PATH", &path)
        .current_dir(&d)
        .output()
        .unwrap();
    assert!(
        submitted.status.success(),
        "{}",
        String::from_utf8_lossy(&submitted.stderr)
    );
    let said = String::from_utf8_lossy(&submitted.stdout);
    assert!(said.contains(out.join("slurm").to_str().unwrap()), "{said}");
    let calls = std::fs::read_to_string(&calls).unwrap();
    let expected_log = format!("--output={}", out.join("slurm/analyse-%A_%a.log").display());
    assert!(calls.lines().any(|l| l == expected_log), "{calls}");
    assert!(
        calls.lines().any(|l| l == "--dependency=afterok:42"),
        "{calls}"
    );
    assert!(out.join("slurm").is_dir());
    // The analyse script, run as a task would run it, hands the binary every value whole.
    let ran = std::process::Command::new("bash")
        .arg(jobs.join("analyse.sbatch"))
        .env("SLURM_CPUS_PER_TASK", "1")
        .current_dir(&d)
        .output()
        .unwrap();
    assert!(
        ran.status.success(),
        "{}",
        String::from_utf8_lossy(&ran.stderr)
    );
    let args: Vec<String> = std::fs::read_to_string(&args_seen)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    let sample = std::path::absolute("data/sample").unwrap();
    assert_eq!(
        args,
        [
            "run",
            sample.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--shard",
            "auto",
            "--jobs",
            "1",
            "--set",
            "report.figures=none"
        ]
    );
    for p in [d.join("PWNED"), d.join("PWNED2"), jobs.join("PWNED")] {
        assert!(!p.exists(), "a path was executed: {}", p.display());
    }
    // Values with control characters are refused, naming the flag.
    for (flag, v) in [
        ("--partition", "debug\ntouch X"),
        ("--set", "a.b=1\ntouch X"),
        ("--out", "o\nut"),
    ] {
        let mut a = vec!["slurm", "data/sample", "--out", "x", "--tasks", "2"];
        if flag == "--out" {
            a[3] = v;
        } else {
            a.extend([flag, v]);
        }
        let o = legspring(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flag}: {err}");
        assert!(err.contains(flag), "{flag}: {err}");
    }
    let _ = std::fs::remove_dir_all(&d);
}
