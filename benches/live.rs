//! Live (`cargo bench --bench live`): the sample's 3.6 Hz trial replayed through the QTM
//! protocol on a local socket, at recorded speed (the latency of each hop's row from the
//! arrival of its take-off frame) and as a 10-minute stream as fast as it goes (peak memory
//! against one pass). `LEGSPRING_LIVE_SOAK=1` also streams the 10 minutes at recorded speed,
//! sampling the resident memory every 30 s. Prints its figures; nothing here is a test.
// Benchmarks print their measurements (the terminal rule is for the binary's log).
#![allow(clippy::disallowed_macros)]

use std::process::{Command, Stdio};

const TRIAL: &str = "data/sample/S02/S02_3.6_1.tsv.gz";

fn percentile(v: &[f64], q: f64) -> f64 {
    v[((v.len() as f64 - 1.0) * q).round() as usize]
}

/// Runs `legspring live --replay` with `extra` flags; returns the latencies (ms) of its rows and
/// its peak RSS (MB), sampling the RSS every `sample_s` when given.
fn live(extra: &[&str], sample_s: Option<u64>) -> (Vec<f64>, f64) {
    let dir = std::env::temp_dir().join(format!("legspring-bench-live-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("hops.csv");
    let mut child = Command::new(env!("CARGO_BIN_EXE_legspring"))
        .args(["live", "--replay", TRIAL, "--csv"])
        .arg(&csv)
        .arg("--out")
        .arg(dir.join("rec"))
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let status = format!("/proc/{}/status", child.id());
    let field = |name: &str| -> Option<f64> {
        let s = std::fs::read_to_string(&status).ok()?;
        let line = s.lines().find(|l| l.starts_with(name))?;
        Some(line.split_whitespace().nth(1)?.parse::<f64>().ok()? / 1024.0)
    };
    let mut peak = 0.0f64;
    let mut t = 0;
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if let Some(hwm) = field("VmHWM:") {
            peak = peak.max(hwm);
        }
        if let (Some(every), Some(rss)) = (sample_s, field("VmRSS:")) {
            if t % (every * 10) == 0 {
                println!("  t = {:4} s  RSS {rss:.1} MB", t / 10);
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
        t += 1;
    }
    let mut r = csv::Reader::from_path(&csv).unwrap();
    let col = r
        .headers()
        .unwrap()
        .iter()
        .position(|h| h == "latency_ms")
        .unwrap();
    let mut lat: Vec<f64> = r
        .records()
        .map(|x| x.unwrap()[col].parse().unwrap())
        .collect();
    lat.sort_by(f64::total_cmp);
    (lat, peak)
}

fn main() {
    let (lat, peak) = live(&[], None);
    println!(
        "recorded speed: {} hops, latency min {:.1} / median {:.1} / 95 % {:.1} / max {:.1} ms, peak RSS {peak:.1} MB",
        lat.len(),
        lat[0],
        percentile(&lat, 0.5),
        percentile(&lat, 0.95),
        lat[lat.len() - 1]
    );
    let (once, peak_once) = live(&["--fast"], None);
    let (soak, peak_soak) = live(&["--fast", "--repeat", "30"], None);
    println!(
        "as fast as it goes: {} hops at {peak_once:.1} MB peak; 10 minutes of stream (30 passes): {} hops at {peak_soak:.1} MB peak",
        once.len(),
        soak.len()
    );
    if std::env::var("LEGSPRING_LIVE_SOAK").is_ok() {
        let (soak, peak) = live(&["--repeat", "30"], Some(30));
        println!(
            "10 minutes at recorded speed: {} hops, latency median {:.1} / max {:.1} ms, peak RSS {peak:.1} MB",
            soak.len(),
            percentile(&soak, 0.5),
            soak[soak.len() - 1]
        );
    }
}
