//! Scale (`cargo bench --bench scale`): `run --jobs 2` on simulated cohorts of 30, 100, 300 and
//! 1 000 trials × 30 s at 1 kHz (gzipped QTM exports; sizes from `LEGSPRING_SCALE`, e.g.
//! `30,100`), printing wall time, time per trial and peak RSS for each. Prints its figures;
//! nothing here is a test. The largest cohort takes ≈ 5 GB of disk under the temp folder.
//! The last column is the output folder (report, tables, cache) per trial.
// Benchmarks print their measurements (the terminal rule is for the binary's log).
#![allow(clippy::disallowed_macros)]

use std::process::{Command, Stdio};
use std::time::Instant;

fn main() {
    let sizes: Vec<usize> = std::env::var("LEGSPRING_SCALE")
        .unwrap_or_else(|_| "30,100,300,1000".into())
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    let bin = env!("CARGO_BIN_EXE_legspring");
    let root = std::env::temp_dir().join(format!("legspring-scale-{}", std::process::id()));
    println!("trials  wall_s  per_trial_ms  read_estimate_s  tables_s  figures_s  peak_rss_mb  output_kb_per_trial");
    for n in sizes {
        let subjects = n.div_ceil(5);
        let cohort = root.join(format!("cohort-{n}"));
        let out = root.join(format!("out-{n}"));
        let st = Command::new(bin)
            .args(["simulate", "--out"])
            .arg(&cohort)
            .args([
                "--subjects",
                &subjects.to_string(),
                "--conditions",
                "1.2,1.8,preferred,2.8,3.6",
            ])
            .args(["--seconds", "30", "--gzip", "--seed", "3"])
            .stderr(Stdio::null())
            .stdout(Stdio::null())
            .status()
            .unwrap();
        assert!(st.success(), "simulate {n}");
        let t = Instant::now();
        let st = Command::new(bin)
            .arg("run")
            .arg(&cohort)
            .arg("--out")
            .arg(&out)
            .args(["--jobs", "2"])
            .stderr(Stdio::null())
            .stdout(Stdio::null())
            .status()
            .unwrap();
        let wall = t.elapsed().as_secs_f64();
        assert!(st.success(), "run {n}");
        let run: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
        let tm = &run["timings_s"];
        let trials = run["counts"]["trials"].as_u64().unwrap_or(0);
        println!(
            "{trials:6}  {wall:6.2}  {:12.1}  {:15.2}  {:8.2}  {:9.2}  {:11.0}  {:19.0}",
            1e3 * wall / trials.max(1) as f64,
            tm["read_and_estimate"].as_f64().unwrap_or(f64::NAN),
            tm["tables"].as_f64().unwrap_or(f64::NAN),
            tm["figures_and_page"].as_f64().unwrap_or(f64::NAN),
            run["peak_rss_mb"].as_f64().unwrap_or(f64::NAN),
            folder_bytes(&out) as f64 / 1024.0 / trials.max(1) as f64
        );
        let _ = std::fs::remove_dir_all(&cohort);
        let _ = std::fs::remove_dir_all(&out);
    }
    let _ = std::fs::remove_dir_all(&root);
}

/// Bytes of the regular files under `dir` (links followed, each file once).
fn folder_bytes(dir: &std::path::Path) -> u64 {
    let mut total = 0;
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            match std::fs::symlink_metadata(&p) {
                Ok(m) if m.is_dir() => stack.push(p),
                Ok(m) if m.is_file() => total += m.len(),
                _ => {}
            }
        }
    }
    total
}
