//! `legspring run` on a simulated cohort: table columns, condition means against the truth,
//! the 1.2 Hz group split, shards and merge.

use crate::common::*;

#[test]
fn cohort_tables_have_their_columns_and_match_the_truth() {
    let d = tmp("cohort");
    let (c, o) = (d.join("cohort"), d.join("out"));
    cohort(&c, "1.2,3.6", "14");
    let out = legspring(&[
        "run",
        c.to_str().unwrap(),
        "--out",
        o.to_str().unwrap(),
        "--jobs",
        "2",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for t in TABLES {
        assert!(o.join(t).is_file(), "{t} missing");
    }
    assert!(
        o.join("index.html").is_file()
            && o.join("figures/fig4_8_corrected_force_length.svg")
                .is_file()
    );
    let (ph, prof) = read_csv(&o.join("profiles.csv"));
    for name in [
        "subject",
        "condition",
        "trial",
        "stance",
        "pct_stance",
        "leg_length_linit",
        "force_bw",
        "stiffness_dimless",
        "rest_length_linit",
        "compression_linit",
        "e_kin_mgl",
        "e_pot_mgl",
        "e_com_mgl",
        "e_spr_mgl",
        "e_tot_mgl",
        "fit_status",
        "fit_delta_l_relative",
    ] {
        col(&ph, name);
    }
    assert!(prof.len() % 100 == 0 && !prof.is_empty());
    let (sh, st) = read_csv(&o.join("stances.csv"));
    for name in [
        "touchdown_s",
        "takeoff_s",
        "contact_time_s",
        "flight_time_s",
        "hop_period_s",
        "peak_force_bw",
        "peak_time_s",
        "asymmetry",
        "force_peaks",
        "com_displacement_m",
        "vertical_stiffness_n_per_m",
        "jump_height_m",
        "rejected_reason",
    ] {
        col(&sh, name);
    }
    let rej = col(&sh, "rejected_reason");
    assert!(
        st.iter().any(|r| r[rej] == "first_contact") && st.iter().any(|r| r[rej] == "last_contact")
    );
    let (ch, cond) = read_csv(&o.join("conditions.csv"));
    for name in [
        "condition",
        "group",
        "pct_stance",
        "n_subjects",
        "n_trials",
        "n_stances",
        "force_bw_mean",
        "force_bw_sd",
        "leg_length_linit_mean",
        "compression_linit_mean",
        "stiffness_dimless_mean",
        "e_tot_mgl_mean",
        "constrained_pair_fraction",
    ] {
        col(&ch, name);
    }
    let (uh, subj) = read_csv(&o.join("subjects.csv"));
    for name in [
        "trials",
        "stances_used",
        "stances_rejected",
        "body_mass_kg",
        "l_init_m",
        "hop_frequency_hz",
        "contact_time_s_mean",
        "flight_time_s_mean",
        "duty_factor_mean",
        "jump_height_m_mean",
        "peak_force_bw_mean",
        "com_displacement_m_mean",
        "vertical_stiffness_n_per_m_mean",
        "linear_stiffness_dimless_mean",
        "linear_stiffness_kn_per_m_mean",
        "linear_rest_length_linit_mean",
        "linear_r2_mean",
        "asymmetry_mean",
        "double_peak_fraction",
        "constrained_pair_fraction_mean",
    ] {
        col(&uh, name);
    }
    assert_eq!(subj.len(), 8);

    // The 1.2 Hz split recovers the two simulated strategies (odd subjects double-peaked).
    let (gc, gg) = (col(&uh, "condition"), col(&uh, "group"));
    let s = col(&uh, "subject");
    let at12: Vec<(&str, &str)> = subj
        .iter()
        .filter(|r| r[gc] == "1.2")
        .map(|r| (r[s].as_str(), r[gg].as_str()))
        .collect();
    assert_eq!(
        at12,
        vec![("S01", "I"), ("S02", "II"), ("S03", "I"), ("S04", "II")]
    );
    assert!(subj
        .iter()
        .filter(|r| r[gc] == "3.6")
        .all(|r| r[gg].is_empty()));

    // Condition means against the truth (mean of subject means of the truth profiles).
    let (tc, tg, tp) = (
        col(&ch, "condition"),
        col(&ch, "group"),
        col(&ch, "pct_stance"),
    );
    let (fm, lm, em) = (
        col(&ch, "force_bw_mean"),
        col(&ch, "leg_length_linit_mean"),
        col(&ch, "e_com_mgl_mean"),
    );
    let (_, manifest) = read_csv(&c.join("trials.csv"));
    let truth_mean = |condition: &str, subjects: &[&str], column: &str, j: usize| -> f64 {
        let mut subject_means = Vec::new();
        for row in manifest
            .iter()
            .filter(|r| r[1] == condition && subjects.contains(&r[0].as_str()))
        {
            let truth = c.join(row[3].replace(".tsv", "_truth.csv"));
            let (h, rows) = read_csv(&truth);
            let (k, pcol) = (col(&h, column), col(&h, "pct"));
            let vals: Vec<f64> = rows
                .iter()
                .filter(|r| {
                    (r[pcol].parse::<f64>().unwrap() - 100.0 * j as f64 / 99.0).abs() < 1e-3
                })
                .map(|r| r[k].parse().unwrap())
                .collect();
            subject_means.push(vals.iter().sum::<f64>() / vals.len() as f64);
        }
        subject_means.iter().sum::<f64>() / subject_means.len() as f64
    };
    for (condition, group, subjects) in [
        ("3.6", "", vec!["S01", "S02", "S03", "S04"]),
        ("1.2", "I", vec!["S01", "S03"]),
        ("1.2", "II", vec!["S02", "S04"]),
    ] {
        let rows: Vec<&Vec<String>> = cond
            .iter()
            .filter(|r| r[tc] == condition && r[tg] == group)
            .collect();
        assert_eq!(rows.len(), 100, "{condition} {group}");
        let mut worst = (0.0f64, 0.0f64, 0.0f64);
        for j in (5..95).step_by(5) {
            let r = rows
                .iter()
                .find(|r| (r[tp].parse::<f64>().unwrap() - 100.0 * j as f64 / 99.0).abs() < 1e-9)
                .unwrap();
            let f: f64 = r[fm].parse().unwrap();
            let l: f64 = r[lm].parse().unwrap();
            let e: f64 = r[em].parse().unwrap();
            worst.0 = worst
                .0
                .max((f - truth_mean(condition, &subjects, "force_bw", j)).abs());
            worst.1 = worst
                .1
                .max((l - truth_mean(condition, &subjects, "leg_length", j)).abs());
            let et = truth_mean(condition, &subjects, "e_com", j);
            worst.2 = worst.2.max(((e - et) / et).abs());
        }
        // Force within 0.05 BW, leg length within 0.002 l_init, E_CoM within 1 %.
        assert!(
            worst.0 < 0.05 && worst.1 < 0.002 && worst.2 < 0.01,
            "{condition} {group}: {worst:?}"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn shards_then_merge_equal_a_single_run() {
    let d = tmp("shards");
    let c = d.join("cohort");
    cohort(&c, "3.6", "8");
    let (single, sharded) = (d.join("single"), d.join("sharded"));
    assert!(legspring(&[
        "run",
        c.to_str().unwrap(),
        "--out",
        single.to_str().unwrap()
    ])
    .status
    .success());
    for s in ["1/2", "2/2"] {
        let out = legspring(&[
            "run",
            c.to_str().unwrap(),
            "--out",
            sharded.to_str().unwrap(),
            "--shard",
            s,
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert!(
        !sharded.join("profiles.csv").exists(),
        "a shard must not write the final tables"
    );
    let out = legspring(&["merge", "--out", sharded.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for t in TABLES {
        assert_eq!(
            std::fs::read(single.join(t)).unwrap(),
            std::fs::read(sharded.join(t)).unwrap(),
            "{t}"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn folder_without_manifest_uses_the_naming_convention() {
    let d = tmp("convention");
    let c = d.join("cohort");
    cohort(&c, "2.2", "8");
    std::fs::remove_file(c.join("trials.csv")).unwrap();
    let o = d.join("out");
    let out = legspring(&["run", c.to_str().unwrap(), "--out", o.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("naming convention") && err.contains("S03/2.2/1"),
        "{err}"
    );
    let (h, rows) = read_csv(&o.join("subjects.csv"));
    assert_eq!(rows.len(), 4);
    assert!(rows.iter().all(|r| r[col(&h, "condition")] == "2.2"));
    let _ = std::fs::remove_dir_all(&d);
}

/// A two-plate lab cohort (one foot on each plate) analysed through its own `trials.csv`: the
/// manifest names both plates (`force`, `force_2`), so the mass on the plates is the subject's
/// within 1 % of the simulator's truth; the same manifest with the second plate left out fails
/// the trial, naming both masses.
#[test]
fn a_two_plate_lab_cohort_reads_the_whole_subject() {
    let d = tmp("two-plates");
    let (c, o) = (d.join("cohort"), d.join("out"));
    small_cohort(&c, "27", &["--realism", "lab"]);
    let manifest = std::fs::read_to_string(c.join("trials.csv")).unwrap();
    assert!(
        manifest.lines().next().unwrap().ends_with(",force_2"),
        "{manifest}"
    );
    legspring_ok(&["run", c.to_str().unwrap(), "--out", o.to_str().unwrap()]);
    let (sh, subjects) = read_csv(&o.join("subjects.csv"));
    let (subj, mass) = (col(&sh, "subject"), col(&sh, "body_mass_kg"));
    for row in &subjects {
        let truth: serde_json::Value = serde_json::from_slice(
            &std::fs::read(
                c.join(&row[subj])
                    .join(format!("{}_2.2_1_truth.json", row[subj])),
            )
            .unwrap(),
        )
        .unwrap();
        let (got, want) = (
            row[mass].parse::<f64>().unwrap(),
            truth["body_mass_kg"].as_f64().unwrap(),
        );
        assert!(
            ((got - want) / want).abs() < 0.01,
            "{}: {got} kg on the plates, {want} kg true",
            row[subj]
        );
    }
    // The second plate left out: half the subject on the plates, and the trial fails.
    let one_plate: String = manifest
        .lines()
        .map(|l| l.rsplit_once(',').unwrap().0.to_string() + "\n")
        .collect();
    std::fs::write(c.join("trials.csv"), one_plate).unwrap();
    let out = legspring(&[
        "run",
        c.to_str().unwrap(),
        "--out",
        d.join("o1").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("mass_fail_fraction") && err.contains("plate 1"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// The summary table (a paper's Table 1) holds, per condition, the subjects, their accepted
/// stances, and the mean, sample SD and n over the subjects of each metric's subject mean: the
/// same numbers computed here from the subjects table.
#[test]
fn the_summary_table_is_the_mean_of_subject_means() {
    let d = tmp("summary");
    let (c, o) = (d.join("cohort"), d.join("out"));
    cohort(&c, "1.2,3.6", "14");
    legspring_ok(&["run", c.to_str().unwrap(), "--out", o.to_str().unwrap()]);
    let (sh, subjects) = read_csv(&o.join("subjects.csv"));
    let (th, summary) = read_csv(&o.join("summary.csv"));
    let metric = "contact_time_s_mean";
    for row in &summary {
        let (cond, group) = (&row[col(&th, "condition")], &row[col(&th, "group")]);
        let mine: Vec<&Vec<String>> = subjects
            .iter()
            .filter(|r| &r[col(&sh, "condition")] == cond && &r[col(&sh, "group")] == group)
            .collect();
        let x: Vec<f64> = mine
            .iter()
            .map(|r| r[col(&sh, metric)].parse().unwrap())
            .collect();
        let n = x.len() as f64;
        let mean = x.iter().sum::<f64>() / n;
        let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let stances: u32 = mine
            .iter()
            .map(|r| r[col(&sh, "stances_used")].parse::<u32>().unwrap())
            .sum();
        let get = |k: &str| row[col(&th, k)].parse::<f64>().unwrap();
        assert_eq!(get("subjects") as usize, x.len(), "{cond} {group}");
        assert_eq!(get("stances") as u32, stances, "{cond} {group}");
        assert!((get("contact_time_s_mean") - mean).abs() < 1e-12, "{cond}");
        assert!((get("contact_time_s_sd") - sd).abs() < 1e-12, "{cond}");
        assert_eq!(get("contact_time_s_n") as usize, x.len());
    }
    assert!(!summary.is_empty());
    let _ = std::fs::remove_dir_all(&d);
}
