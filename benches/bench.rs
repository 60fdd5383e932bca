//! Speed and memory benchmarks (`cargo bench`): prints its figures; nothing here is a test.
//!
//! * ingest: parsing a 30 s, 1 kHz, 17-marker QTM export plus its force export, one thread
//! * simulate: simulating and writing a 30 s, 1 kHz trial
//! * estimate: clarabel pair fits per second (batched / per pair), the exact active set, and
//!   a whole trial from calibrated trial to profiles
//! * run: a 30-trial cohort end to end with `--jobs 2` (wall time, split, peak memory)
// Benchmarks print their measurements (the terminal rule is for the binary's log).
#![allow(clippy::disallowed_macros)]

use std::time::Instant;

mod common;
use common::best_of;

fn main() {
    let dir = std::env::temp_dir().join(format!("legspring-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    println!(
        "legspring benchmarks ({} cores available)",
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );

    // simulate
    let spec = simulate::synth::TrialSpec {
        seconds: 30.0,
        ..Default::default()
    };
    let (t_sim, written) = best_of(3, || {
        let s = simulate::synth::simulate(&spec).unwrap();
        simulate::write::write_trial(&s, &dir, "trial", simulate::write::Compression::None).unwrap()
    });
    println!("simulate+write 30 s 1 kHz trial: {:.0} ms", t_sim * 1e3);

    // ingest
    let bytes = std::fs::metadata(&written.markers).unwrap().len()
        + std::fs::metadata(&written.force).unwrap().len();
    let (t_parse, _) = best_of(5, || {
        let m = ingest::formats::qtm_3d::read_markers(&written.markers).unwrap();
        let f =
            ingest::formats::qtm_force::read_force(&written.force, ingest::MomentUnit::NewtonMetre)
                .unwrap();
        (m.frames(), f.samples())
    });
    println!(
        "parse markers+force ({:.1} MB): {:.1} ms = {:.0} MB/s (single thread)",
        bytes as f64 / 1e6,
        t_parse * 1e3,
        bytes as f64 / 1e6 / t_parse
    );
    let files = ingest::TrialFiles::discover(&written.markers).unwrap();
    let (t_load, trial) = best_of(5, || {
        ingest::load(&files, &ingest::LoadOptions::new(&base::Valid::default())).unwrap()
    });
    println!("parse + calibrate (CoM, CoP, leg): {:.1} ms", t_load * 1e3);

    // estimate: pair fits
    use estimate::fit::{fit_pairs, FitSettings, Pair, QpSolver};
    let mut seed = 1u64;
    let mut u = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let pairs: Vec<Pair> = (0..50_000)
        .map(|_| {
            let l = 0.8 + 0.2 * u();
            let dl = (u() - 0.5) * 0.01;
            let f = 3.0 * u();
            Pair {
                leg_length_linit: [l, l + dl],
                force_bw: [f, f - 20.0 * dl + 0.02 * (u() - 0.5)],
            }
        })
        .collect();
    for solver in [QpSolver::Kkt, QpSolver::Clarabel] {
        let set = FitSettings {
            solver,
            ..FitSettings::default()
        };
        let n = 50_000;
        let (t, _) = best_of(3, || {
            pairs[..n]
                .chunks(50)
                .map(|c| fit_pairs(c, &set).unwrap().len())
                .sum::<usize>()
        });
        println!(
            "pair fits {solver:?}: {:.0} pairs/s (one core)",
            n as f64 / t
        );
    }
    let (t_est, a) = best_of(10, || {
        estimate::analyse(&trial, &base::Valid::default()).unwrap()
    });
    println!(
        "estimate one 30 s trial ({} stances, calibrated trial → profiles): {:.1} ms",
        a.accepted().count(),
        t_est * 1e3
    );

    // run: 30-trial cohort, 2 jobs
    let cohort = dir.join("cohort");
    let out = dir.join("out");
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_legspring"))
        .args([
            "simulate",
            "--out",
            cohort.to_str().unwrap(),
            "--subjects",
            "6",
            "--conditions",
            "1.2,1.8,preferred,2.8,3.6",
            "--seconds",
            "30",
        ])
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(st.success());
    // With the trial pages (default) and without them (`report.pages = "index_only"`).
    for (label, pages) in [("with trial pages", "all"), ("index only", "index_only")] {
        let _ = std::fs::remove_dir_all(&out);
        let t = Instant::now();
        let st = std::process::Command::new(env!("CARGO_BIN_EXE_legspring"))
            .args([
                "run",
                cohort.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--jobs",
                "2",
                "--set",
                &format!("report.pages={pages}"),
            ])
            .stderr(std::process::Stdio::null())
            .status()
            .unwrap();
        let wall = t.elapsed().as_secs_f64();
        assert!(st.success());
        let run: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
        let tm = &run["timings_s"];
        println!(
            "run 30 trials × 30 s, --jobs 2, {label}: {wall:.2} s wall (read+estimate {:.2} s, tables {:.2} s, figures+pages {:.2} s), peak RSS {} MB",
            tm["read_and_estimate"].as_f64().unwrap_or(f64::NAN),
            tm["tables"].as_f64().unwrap_or(f64::NAN),
            tm["figures_and_page"].as_f64().unwrap_or(f64::NAN),
            run["peak_rss_mb"].as_f64().map_or("n/a".into(), |m| format!("{m:.0}"))
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
