//! The default spring estimate on the committed sample cohort against its simulated truth: the
//! mean profiles of K and E_spr follow the model and contain no spike.

use crate::common::{col, legspring_ok, read_csv, small_cohort, tmp};
use std::collections::BTreeMap;
use std::path::Path;

/// Per (subject, condition, trial): the truth's hops as (touchdown s, k[100], e_spr[100]).
type TruthHops = Vec<(f64, Vec<f64>, Vec<f64>)>;

fn truth_of(sample: &Path) -> BTreeMap<(String, String), TruthHops> {
    let mut out = BTreeMap::new();
    for subject in ["S01", "S02", "S03", "S04"] {
        for condition in ["1.2", "preferred", "3.6"] {
            let f = sample.join(format!("{subject}/{subject}_{condition}_1_truth.csv"));
            let (h, rows) = read_csv(&f);
            let (hop, td, k, l0, l) = (
                col(&h, "hop"),
                col(&h, "touchdown_s"),
                col(&h, "stiffness"),
                col(&h, "rest_length"),
                col(&h, "leg_length"),
            );
            let mut hops: BTreeMap<u32, (f64, Vec<f64>, Vec<f64>)> = BTreeMap::new();
            for r in &rows {
                let num = |c: usize| r[c].parse::<f64>().unwrap();
                let e = hops
                    .entry(r[hop].parse().unwrap())
                    .or_insert((num(td), vec![], vec![]));
                e.1.push(num(k));
                e.2.push(0.5 * num(k) * (num(l0) - num(l)).powi(2));
            }
            out.insert(
                (subject.to_string(), condition.to_string()),
                hops.into_values().collect(),
            );
        }
    }
    out
}

#[test]
fn default_estimate_follows_the_model_without_spikes_on_the_sample() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let sample = root.join("data/sample");
    let d = tmp("estimates");
    legspring_ok(&[
        "run",
        sample.to_str().unwrap(),
        "--out",
        d.to_str().unwrap(),
    ]);
    let truth = truth_of(&sample);
    // Touchdown of every accepted stance.
    let (sh, srows) = read_csv(&d.join("stances.csv"));
    let (ss, sc, sn, std_, sr) = (
        col(&sh, "subject"),
        col(&sh, "condition"),
        col(&sh, "stance"),
        col(&sh, "touchdown_s"),
        col(&sh, "rejected_reason"),
    );
    let touchdown: BTreeMap<(String, String, String), f64> = srows
        .iter()
        .filter(|r| r[sr].is_empty())
        .map(|r| {
            (
                (r[ss].clone(), r[sc].clone(), r[sn].clone()),
                r[std_].parse().unwrap(),
            )
        })
        .collect();
    // Sums per (condition, sample) of estimate and matched truth: K and E_spr.
    let (ph, prows) = read_csv(&d.join("profiles.csv"));
    let (ps, pc, pn, pk, pe, pm) = (
        col(&ph, "subject"),
        col(&ph, "condition"),
        col(&ph, "stance"),
        col(&ph, "stiffness_dimless"),
        col(&ph, "e_spr_mgl"),
        col(&ph, "method"),
    );
    type Sums = ([f64; 100], [f64; 100], [usize; 100], [f64; 100], [f64; 100]);
    let mut sums: BTreeMap<String, Sums> = BTreeMap::new();
    let mut sample_no: BTreeMap<(String, String, String), usize> = BTreeMap::new();
    for r in &prows {
        assert_eq!(r[pm], "pinned_rest_length");
        let key = (r[ps].clone(), r[pc].clone(), r[pn].clone());
        let j = *sample_no
            .entry(key.clone())
            .and_modify(|j| *j += 1)
            .or_insert(0);
        let td = touchdown[&key];
        let hops = &truth[&(key.0.clone(), key.1.clone())];
        let (ttd, tk, te) = hops
            .iter()
            .min_by(|a, b| (a.0 - td).abs().total_cmp(&(b.0 - td).abs()))
            .unwrap();
        assert!(
            (ttd - td).abs() < 0.002,
            "{key:?}: touchdown {td} vs truth {ttd}"
        );
        let s = sums
            .entry(key.1.clone())
            .or_insert(([0.0; 100], [0.0; 100], [0; 100], [0.0; 100], [0.0; 100]));
        if let Ok(k) = r[pk].parse::<f64>() {
            s.0[j] += k;
            s.1[j] += tk[j];
            s.2[j] += 1;
        }
        if let Ok(e) = r[pe].parse::<f64>() {
            s.3[j] += e;
            s.4[j] += te[j];
        }
    }
    assert_eq!(sums.len(), 3);
    for (condition, (k, kt, n, e, et)) in &sums {
        let e_max = et.iter().cloned().fold(0.0, f64::max);
        let (mut worst_k, mut worst_e) = (0.0f64, 0.0f64);
        for j in 0..100 {
            if (10..=90).contains(&j) {
                assert!(n[j] > 0, "{condition}: no K at sample {j}");
                worst_k = worst_k.max(((k[j] - kt[j]) / kt[j]).abs());
            }
            // E_spr against the truth's, relative to its peak (it is zero at the edges).
            worst_e = worst_e.max((e[j] - et[j]).abs() / e_max);
        }
        eprintln!(
            "{condition}: mean K within {:.2} % of the model over 10–90 % of stance; mean E_spr within {:.2} % of its peak",
            100.0 * worst_k,
            100.0 * worst_e
        );
        assert!(worst_k <= 0.02, "{condition}: mean K off by {worst_k}");
        assert!(worst_e <= 0.02, "{condition}: mean E_spr off by {worst_e}");
    }
    // The condition means: no spike. K stays within the truth's range (8–81 m g/l_init on this
    // sample) plus 5 %, and the total energy within 0.8–1.3 m g l_init.
    let (ch, crows) = read_csv(&d.join("conditions.csv"));
    let (ck, ct) = (
        col(&ch, "stiffness_dimless_mean"),
        col(&ch, "e_tot_mgl_mean"),
    );
    let k_max = truth
        .values()
        .flat_map(|h| h.iter().flat_map(|x| x.1.iter().cloned()))
        .fold(0.0, f64::max);
    for r in &crows {
        if let Ok(k) = r[ck].parse::<f64>() {
            assert!(k > 0.0 && k <= 1.05 * k_max, "K mean {k} beyond {k_max}");
        }
        let e: f64 = r[ct].parse().unwrap();
        assert!((0.8..=1.3).contains(&e), "E_tot mean {e}");
    }
    // The model's view of each subject × condition: a periodic hop above touchdown height for
    // every row, stable at 3.6 Hz (falling K, rising L0), and the stability figure.
    let (uh, urows) = read_csv(&d.join("subjects.csv"));
    let (uc, ua, us) = (
        col(&uh, "condition"),
        col(&uh, "model_apex_height"),
        col(&uh, "model_stable"),
    );
    for r in &urows {
        let apex: f64 = r[ua].parse().unwrap();
        assert!(apex > 1.0, "{r:?}");
        if r[uc] == "3.6" {
            assert_eq!(r[us], "true", "{r:?}");
        }
    }
    assert!(d.join("figures/fig2_7_stability_map.svg").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// A force-only cohort (the marker files removed, the manifest's markers column empty) goes
/// through `run` with `ingest.com = "force"` and the standing CoM height: the CoM source is
/// named in the stances table, the cycle-fit body weight is within 0.05 % and the mean
/// stiffness within 2 % of the simulator's model over 10–90 % of stance.
#[test]
fn a_force_only_cohort_is_analysed() {
    let d = tmp("force-only");
    let c = d.join("cohort");
    small_cohort(&c, "3", &[]);
    for s in ["S01", "S02"] {
        std::fs::remove_file(c.join(format!("{s}/{s}_2.2_1.tsv"))).unwrap();
    }
    let manifest = std::fs::read_to_string(c.join("trials.csv")).unwrap();
    let manifest = manifest
        .replace("S01/S01_2.2_1.tsv,", ",")
        .replace("S02/S02_2.2_1.tsv,", ",");
    std::fs::write(c.join("trials.csv"), manifest).unwrap();
    // Both simulated subjects stand at their own height; one l_init per run here, so run each.
    for s in ["S01", "S02"] {
        let truth: serde_json::Value = serde_json::from_slice(
            &std::fs::read(c.join(format!("{s}/{s}_2.2_1_truth.json"))).unwrap(),
        )
        .unwrap();
        let l_init = truth["l_init_m"].as_f64().unwrap();
        let bw = truth["body_weight_n"].as_f64().unwrap();
        let o = d.join(format!("out-{s}"));
        let trial = c.join(format!("{s}/{s}_2.2_1_f_1.tsv"));
        legspring_ok(&[
            "run",
            trial.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
            "--set",
            "ingest.com=force",
            "--set",
            &format!("ingest.l_init_m={l_init}"),
        ]);
        let (h, rows) = read_csv(&o.join("stances.csv"));
        let (src, fit) = (col(&h, "com_source"), col(&h, "body_weight_fit_n"));
        assert!(rows.iter().all(|r| r[src] == "force"), "{s}");
        let bw_fit: f64 = rows[0][fit].parse().unwrap();
        assert!(
            ((bw_fit - bw) / bw).abs() < 5e-4,
            "{s}: BW fit {bw_fit} vs {bw}"
        );
        // Mean K over the accepted stances against the truth's mean.
        let (ph, prows) = read_csv(&o.join("profiles.csv"));
        let (pk, pp) = (col(&ph, "stiffness_dimless"), col(&ph, "pct_stance"));
        let (th, trows) = read_csv(&c.join(format!("{s}/{s}_2.2_1_truth.csv")));
        let (tk, tp) = (col(&th, "stiffness"), col(&th, "pct"));
        for j in (10..=90).step_by(10) {
            let at = 100.0 * j as f64 / 99.0;
            let mean = |rows: &[Vec<String>], k: usize, p: usize| {
                let v: Vec<f64> = rows
                    .iter()
                    .filter(|r| (r[p].parse::<f64>().unwrap() - at).abs() < 1e-6)
                    .filter_map(|r| r[k].parse::<f64>().ok())
                    .collect();
                v.iter().sum::<f64>() / v.len() as f64
            };
            let (k, kt) = (mean(&prows, pk, pp), mean(&trows, tk, tp));
            assert!(((k - kt) / kt).abs() < 0.02, "{s} at {j} %: K {k} vs {kt}");
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Median of a list.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[test]
fn every_stiffness_method_reads_a_simulated_linear_spring() {
    // SLIP hops (constant stiffness and rest length) at two frequencies: the truth's k is the
    // truth file's dimensionless stiffness × BW / l_init (truth.json). Each spring-reading
    // method's median over a trial's hops within 2.5 % (BENCHMARKS.md measures −1.1 … +1.0 % by
    // condition), the time formulas within 3 %, and the natural frequency 25–60 % low (a stance
    // under gravity outlasts half a spring period; docs/method.md §6b).
    let d = tmp("methods-slip");
    let c = d.join("cohort");
    legspring_ok(&[
        "simulate",
        "--out",
        c.to_str().unwrap(),
        "--profile",
        "slip",
        "--subjects",
        "2",
        "--conditions",
        "1.8,3.2",
        "--seconds",
        "10",
        "--seed",
        "3",
    ]);
    let out = d.join("out");
    legspring_ok(&[
        "run",
        c.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--set",
        "report.figures=\"none\"",
    ]);
    let (h, rows) = read_csv(&out.join("stances.csv"));
    let (subject, condition, reason) = (
        col(&h, "subject"),
        col(&h, "condition"),
        col(&h, "rejected_reason"),
    );
    let methods: Vec<(usize, &str)> = h
        .iter()
        .enumerate()
        .filter(|(_, n)| n.starts_with("k_"))
        .map(|(i, n)| (i, n.as_str()))
        .collect();
    assert_eq!(methods.len(), 9, "{methods:?}");
    for s in ["S01", "S02"] {
        for cond in ["1.8", "3.2"] {
            let truth_file = |ext: &str| c.join(s).join(format!("{s}_{cond}_1_truth.{ext}"));
            let json: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(truth_file("json")).unwrap())
                    .unwrap();
            let (th, trows) = read_csv(&truth_file("csv"));
            let k_col = col(&th, "stiffness");
            let ks: Vec<f64> = trows
                .iter()
                .filter_map(|r| r[k_col].parse::<f64>().ok())
                .collect();
            let truth = ks.iter().sum::<f64>() / ks.len() as f64
                * json["body_weight_n"].as_f64().unwrap()
                / json["l_init_m"].as_f64().unwrap();
            let hops: Vec<&Vec<String>> = rows
                .iter()
                .filter(|r| r[subject] == s && r[condition] == cond && r[reason].is_empty())
                .collect();
            assert!(hops.len() >= 8, "{s} {cond}: {} hops", hops.len());
            for (i, name) in &methods {
                let err = median(
                    hops.iter()
                        .map(|r| r[*i].parse::<f64>().unwrap() / truth - 1.0)
                        .collect(),
                );
                let ok = match *name {
                    "k_natural_frequency_n_per_m" => (-0.60..=-0.25).contains(&err),
                    "k_dalleau_n_per_m" | "k_sine_wave_n_per_m" => err.abs() <= 0.03,
                    _ => err.abs() <= 0.025,
                };
                assert!(
                    ok,
                    "{s} {cond} {name}: {:+.2} % against the truth's {truth:.0} N/m",
                    100.0 * err
                );
            }
        }
    }
}

#[test]
fn every_spring_method_profiles_a_stance_beside_the_one_in_use() {
    // With estimate.profile_methods = "all" the profiles table holds the three methods' rows of
    // each stance; the in-use method's rows, the means and the subjects are those of a default
    // run, byte for byte.
    let d = tmp("profile-methods");
    let c = d.join("cohort");
    small_cohort(&c, "21", &[]);
    let (one, all) = (d.join("one"), d.join("all"));
    legspring_ok(&[
        "run",
        c.to_str().unwrap(),
        "--out",
        one.to_str().unwrap(),
        "--set",
        "report.figures=\"none\"",
    ]);
    legspring_ok(&[
        "run",
        c.to_str().unwrap(),
        "--out",
        all.to_str().unwrap(),
        "--set",
        "report.figures=\"svg\"",
        "--set",
        "estimate.profile_methods=\"all\"",
    ]);
    let (h, rows) = read_csv(&all.join("profiles.csv"));
    let (_, default_rows) = read_csv(&one.join("profiles.csv"));
    let method = col(&h, "method");
    for m in ["pairwise", "pinned_rest_length", "linear_vls"] {
        assert_eq!(
            rows.iter().filter(|r| r[method] == m).count(),
            default_rows.len(),
            "{m} rows"
        );
    }
    let in_use: Vec<&Vec<String>> = rows
        .iter()
        .filter(|r| r[method] == "pinned_rest_length")
        .collect();
    assert!(
        in_use.iter().zip(&default_rows).all(|(a, b)| *a == b),
        "the method in use's rows are the default run's"
    );
    for t in ["conditions.csv", "subjects.csv"] {
        assert_eq!(
            std::fs::read(one.join(t)).unwrap(),
            std::fs::read(all.join(t)).unwrap(),
            "{t}"
        );
    }
    // The figure of K(t) by method, the one in use first.
    let fig = std::fs::read_to_string(all.join("figures/k_by_spring_method_2.2.svg")).unwrap();
    let (a, b, c) = (
        fig.find("pinned_rest_length (in use)"),
        fig.find("pairwise"),
        fig.find("linear_vls"),
    );
    assert!(
        a.is_some() && b.is_some() && c.is_some() && a < b,
        "three methods, the one in use first"
    );
    assert!(!one.join("figures").exists());
}
