//! Accuracy on lab-like data (`cargo bench --bench lab_accuracy`): a simulated cohort of 3
//! subjects × 5 conditions with the simulator's lab realism (two plates, one foot on each,
//! offsets and drift, hum, marker noise and posture errors, 200 Hz markers), run with the
//! defaults and with each alternative of the choices the defaults make, every number compared
//! with the simulator's truth (its JSON, not legspring's tables): the VLS stiffness and rest
//! length at touchdown per stance, matched by touchdown time, and the body mass per trial.
//! Prints one line per configuration; exits non-zero if the defaults miss the targets of
//! issue 27 (K median error ≤ 1 %, L0 median error ≤ 1 mm, mass within 1 %). A harness, not a
//! timed test.
// Benchmarks print their measurements to stderr and stdout (the terminal rule is the binary's).
#![allow(clippy::disallowed_macros)]

use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

fn legspring(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_legspring"))
        .args(args)
        .output()
        .expect("the legspring binary runs")
}

/// The truth of one trial: body mass, standing CoM height (l_init) and per stance the
/// touchdown time, stiffness (dimensionless) and rest length (l_init) at touchdown, from the
/// simulator's JSON and its tidy CSV's first sample of each stance.
struct Truth {
    mass_kg: f64,
    l_init_m: f64,
    stances: Vec<(f64, f64, f64)>,
}

fn truth(stem: &Path) -> Truth {
    let json = stem.with_file_name(format!(
        "{}_truth.json",
        stem.file_name().unwrap().to_str().unwrap()
    ));
    let csv = json.with_extension("csv");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(json).unwrap()).unwrap();
    Truth {
        mass_kg: v["body_mass_kg"].as_f64().unwrap(),
        l_init_m: v["l_init_m"].as_f64().unwrap(),
        stances: rows(&csv)
            .iter()
            .filter(|r| r["pct"].parse::<f64>().unwrap() == 0.0)
            .map(|r| {
                (
                    r["touchdown_s"].parse().unwrap(),
                    r["stiffness"].parse().unwrap(),
                    r["rest_length"].parse().unwrap(),
                )
            })
            .collect(),
    }
}

/// The rows of a CSV table as maps from column to cell.
fn rows(path: &Path) -> Vec<HashMap<String, String>> {
    let mut rd = csv::Reader::from_path(path).unwrap();
    let h = rd.headers().unwrap().clone();
    rd.records()
        .map(|r| {
            let r = r.unwrap();
            h.iter()
                .zip(r.iter())
                .map(|(a, b)| (a.to_string(), b.to_string()))
                .collect()
        })
        .collect()
}

/// The median (`base::numeric::median`, the pipeline's one rule); NaN for none.
fn median(v: Vec<f64>) -> f64 {
    base::numeric::median(&v).unwrap_or(f64::NAN)
}

/// Errors of one run against the truth, per accepted stance matched to a true one.
struct Errors {
    /// Median |K| error, %.
    k_pct: f64,
    /// Median L0 error (l_init units, in mm at the true l_init), signed.
    l0_mm: f64,
    /// Median |L0| error, mm.
    l0_abs_mm: f64,
    /// Median l_init error, mm.
    l_init_mm: f64,
    /// Largest |mass| error of a trial, %.
    mass_pct: f64,
    /// Stances matched.
    stances: usize,
}

fn errors(cohort: &Path, out: &Path) -> Errors {
    let key = |r: &HashMap<String, String>| {
        (
            r["subject"].clone(),
            r["condition"].clone(),
            r["trial"].clone(),
        )
    };
    let mut truths = HashMap::new();
    for m in rows(&cohort.join("trials.csv")) {
        let main = m["markers"].clone();
        let stem = main.trim_end_matches(".tsv").to_string();
        truths.insert(key(&m), truth(&cohort.join(stem)));
    }
    let l_init: HashMap<(String, String), f64> = rows(&out.join("subjects.csv"))
        .iter()
        .map(|r| {
            (
                (r["subject"].clone(), r["condition"].clone()),
                r["l_init_m"].parse().unwrap(),
            )
        })
        .collect();
    let (mut k_err, mut l0_err, mut li_err, mut mass_err, mut matched) =
        (Vec::new(), Vec::new(), Vec::new(), 0f64, 0);
    let mut masses: HashMap<(String, String, String), f64> = HashMap::new();
    for s in rows(&out.join("stances.csv")) {
        if !s["rejected_reason"].is_empty() {
            continue;
        }
        let t = &truths[&key(&s)];
        let td: f64 = s["touchdown_s"].parse().unwrap();
        let Some(&(_, k_true, l0_true)) =
            t.stances.iter().find(|(tt, _, _)| (tt - td).abs() < 0.02)
        else {
            continue;
        };
        let (Ok(k), Ok(l0)) = (
            s["vls_stiffness_td_dimless"].parse::<f64>(),
            s["vls_rest_length_td_linit"].parse::<f64>(),
        ) else {
            continue;
        };
        matched += 1;
        k_err.push(100.0 * (k - k_true) / k_true);
        let li = l_init[&(s["subject"].clone(), s["condition"].clone())];
        // The rest length in units of each trial's l_init (the method's quantity), in mm at the
        // true l_init; the l_init itself is compared on its own.
        l0_err.push(1000.0 * (l0 - l0_true) * t.l_init_m);
        li_err.push(1000.0 * (li - t.l_init_m));
        let bw: f64 = s["body_weight_n"].parse().unwrap();
        masses.insert(key(&s), bw / 9.81);
    }
    for (k, m) in &masses {
        mass_err = mass_err.max((100.0 * (m - truths[k].mass_kg) / truths[k].mass_kg).abs());
    }
    Errors {
        k_pct: median(k_err.iter().map(|e| e.abs()).collect()),
        l0_mm: median(l0_err.clone()),
        l0_abs_mm: median(l0_err.iter().map(|e| e.abs()).collect()),
        l_init_mm: median(li_err),
        mass_pct: mass_err,
        stances: matched,
    }
}

fn main() {
    let d = std::env::temp_dir().join(format!("legspring-lab-accuracy-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let cohort = d.join("cohort");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let sim = legspring(&[
        "simulate",
        "--out",
        &s(&cohort),
        "--subjects",
        "3",
        "--realism",
        "lab",
    ]);
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    println!("lab_accuracy: 3 subjects × 5 conditions, --realism lab (two plates, drift, 200 Hz markers); errors against the simulator's truth");
    println!("  configuration | K median |error| | L0 median error (|error|) | l_init median error | largest mass error | stances");
    let mut defaults = None;
    for (label, sets) in [
        ("defaults", vec![]),
        (
            "ingest.zeroing = constant",
            vec!["ingest.zeroing=\"constant\""],
        ),
        (
            "ingest.zeroing = flight_line",
            vec!["ingest.zeroing=\"flight_line\""],
        ),
        ("ingest.com = markers", vec!["ingest.com=\"markers\""]),
        ("ingest.com = force", vec!["ingest.com=\"force\""]),
    ] {
        let out = d.join(label.replace([' ', '=', '.'], "_"));
        let mut args = vec!["run".to_string(), s(&cohort), "--out".into(), s(&out)];
        for kv in sets {
            args.push("--set".into());
            args.push(kv.into());
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = legspring(&args);
        if !o.status.success() {
            println!(
                "  {label}: run failed: {}",
                String::from_utf8_lossy(&o.stderr)
                    .lines()
                    .last()
                    .unwrap_or("")
            );
            continue;
        }
        let e = errors(&cohort, &out);
        println!(
            "  {label} | {:.2} % | {:+.2} mm ({:.2} mm) | {:+.2} mm | {:.2} % | {}",
            e.k_pct, e.l0_mm, e.l0_abs_mm, e.l_init_mm, e.mass_pct, e.stances
        );
        if label == "defaults" {
            defaults = Some((e.k_pct, e.l0_abs_mm, e.mass_pct));
        }
    }
    let _ = std::fs::remove_dir_all(&d);
    let (k, l0, mass) = defaults.expect("the defaults ran");
    if !(k <= 1.0 && l0 <= 1.0 && mass <= 1.0) {
        eprintln!("lab_accuracy: the defaults miss the targets (K ≤ 1 %, L0 ≤ 1 mm, mass ≤ 1 %)");
        std::process::exit(1);
    }
}
