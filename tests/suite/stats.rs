//! `legspring stats` end to end: on a run's folder, on a curves CSV with a missing cell, its
//! JSON names, its files, its refusals, and the run's own "Conditions compared".

use crate::common::{legspring, legspring_ok, tmp};
use std::path::Path;

fn json(out: &std::process::Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

fn sample_run(name: &str) -> std::path::PathBuf {
    let dir = tmp(name);
    let out = dir.join("out");
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/sample");
    legspring_ok(&[
        "run",
        sample.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    out
}

#[test]
fn stats_on_a_run_finds_the_frequency_effect_the_run_reported() {
    let out = sample_run("stats-run");
    let o = json(&legspring_ok(&[
        "stats",
        out.to_str().unwrap(),
        "--test",
        "anova1rm",
        "--json",
    ]));
    for key in [
        "test",
        "z",
        "zstar",
        "df",
        "fwhm",
        "h0reject",
        "clusters",
        "permutations",
        "missing",
        "post_hoc",
    ] {
        assert!(o.get(key).is_some(), "no `{key}` in {o}");
    }
    // The sample's simulated subjects hop at 1.2 Hz, 3.6 Hz and their preferred frequency; the
    // truth files' dimensionless stiffness averages 11.2 at 1.2 Hz and 63.3 at 3.6 Hz
    // (`*_truth.csv`, column `stiffness`), so K must differ over most of stance.
    assert_eq!(o["test"], "anova1rm");
    assert_eq!(o["h0reject"], true);
    let c = &o["clusters"][0];
    let (start, end) = (
        c["start_node"].as_f64().unwrap(),
        c["end_node"].as_f64().unwrap(),
    );
    assert!(end - start > 50.0 && c["p"].as_f64().unwrap() < 0.01, "{c}");
    // The run's own section holds the same numbers (one code path from the same curves).
    let run: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("conditions_compared.json")).unwrap(),
    )
    .unwrap();
    let k = run
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["quantity"] == "stiffness_dimless" && c["test"] == "anova1rm")
        .unwrap();
    assert_eq!(k["outcome"]["z"], o["z"]);
    assert_eq!(k["outcome"]["zstar"], o["zstar"]);
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(
        page.contains("Conditions compared") && page.contains("K differs between"),
        "the index says it"
    );
    // A paired test names its direction and carries the effect curves.
    let p = json(&legspring_ok(&[
        "stats",
        out.to_str().unwrap(),
        "--test",
        "ttest_paired",
        "--conditions",
        "3.6,1.2",
        "--json",
    ]));
    assert!(
        p["clusters"][0]["sign"].as_f64().unwrap() > 0.0,
        "3.6 Hz stiffer than 1.2 Hz"
    );
    assert_eq!(
        p["effect"]["cohen_d"].as_array().unwrap().len(),
        p["z"].as_array().unwrap().len()
    );
}

#[test]
fn a_missing_cell_is_tested_by_the_general_linear_model_and_said() {
    let out = sample_run("stats-missing");
    let text = std::fs::read_to_string(out.join("subject_curves.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let cols: Vec<&str> = header.split(',').collect();
    let k = cols.iter().position(|c| *c == "stiffness_dimless").unwrap();
    let mut csv = String::from("subject,condition,node,value\n");
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        if f[0] == "S02" && f[1] == "3.6" {
            continue;
        }
        csv += &format!("{},{},{},{}\n", f[0], f[1], f[2], f[k]);
    }
    let file = out.parent().unwrap().join("curves.csv");
    std::fs::write(&file, csv).unwrap();
    let o = json(&legspring_ok(&[
        "stats",
        file.to_str().unwrap(),
        "--test",
        "anova1rm",
        "--json",
    ]));
    assert_eq!(
        o["missing"],
        serde_json::json!([{"subject": "S02", "condition": "3.6"}])
    );
    // 11 curves of 4 subjects in 3 conditions: error df 11 − 4 − 2 = 5 (6 when balanced).
    assert_eq!(o["df"], serde_json::json!([2.0, 5.0]));
    let said = String::from_utf8_lossy(
        &legspring_ok(&["stats", file.to_str().unwrap(), "--test", "anova1rm"]).stdout,
    )
    .to_string();
    assert!(
        said.contains("1 missing cells") && said.contains("differs"),
        "{said}"
    );
}

#[test]
fn stats_writes_its_files_and_permutations_do_not_depend_on_jobs() {
    let out = sample_run("stats-files");
    let dir = out.parent().unwrap().join("stats");
    let args = |jobs: &str| {
        vec![
            "stats".to_string(),
            out.to_str().unwrap().into(),
            "--test".into(),
            "ttest_paired".into(),
            "--conditions".into(),
            "3.6,1.2".into(),
            "--quantity".into(),
            "rest_length_linit".into(),
            "--nonparametric".into(),
            "--permutations".into(),
            "all".into(),
            "--json".into(),
            "--jobs".into(),
            jobs.into(),
        ]
    };
    let run = |jobs: &str| {
        legspring_ok(&args(jobs).iter().map(String::as_str).collect::<Vec<_>>()).stdout
    };
    let one = run("1");
    assert_eq!(one, run("2"), "byte-identical JSON on 1 and 2 threads");
    let o: serde_json::Value = serde_json::from_slice(&one).unwrap();
    assert_eq!(
        o["permutations"], 8,
        "4 subjects: 2³ sign flips that differ in |t|"
    );
    assert_eq!(o["exact"], true);
    legspring_ok(&[
        "stats",
        out.to_str().unwrap(),
        "--test",
        "anova1rm",
        "--out",
        dir.to_str().unwrap(),
    ]);
    for f in ["stats.json", "clusters.csv", "stats.html"] {
        assert!(dir.join(f).is_file(), "{f} written");
    }
    let page = std::fs::read_to_string(dir.join("stats.html")).unwrap();
    assert!(
        page.contains("<svg") && page.contains("SPM{F}"),
        "the page draws the F field"
    );
    let csv = std::fs::read_to_string(dir.join("clusters.csv")).unwrap();
    assert!(
        csv.starts_with("start_node,end_node,sign,extent_nodes,mass,p\n")
            && csv.lines().count() >= 2
    );
}

#[test]
fn stats_refuses_bad_curves_naming_the_line() {
    let dir = tmp("stats-bad");
    let file = dir.join("c.csv");
    std::fs::write(&file, "subject,condition,node,value\nA,1,0,1.0\nA,1,1,x\n").unwrap();
    let out = legspring(&["stats", file.to_str().unwrap(), "--test", "anova1rm"]);
    assert_eq!(out.status.code(), Some(2));
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("line 3") && e.contains("`x`"), "{e}");
    std::fs::write(
        &file,
        "subject,condition,node,value\nA,1,0,1.0\nA,1,2,1.0\n",
    )
    .unwrap();
    let e = String::from_utf8_lossy(
        &legspring(&["stats", file.to_str().unwrap(), "--test", "anova1rm"]).stderr,
    )
    .to_string();
    assert!(e.contains("line 3") && e.contains("expected node 1"), "{e}");
    let e = String::from_utf8_lossy(
        &legspring(&["stats", dir.to_str().unwrap(), "--test", "anova1rm"]).stderr,
    )
    .to_string();
    assert!(
        e.contains("subject_curves.csv"),
        "a folder without a run's curves is named: {e}"
    );
    let e = String::from_utf8_lossy(
        &legspring(&[
            "stats",
            file.to_str().unwrap(),
            "--test",
            "anova1rm",
            "--nonparametric",
            "--permutations",
            "0",
        ])
        .stderr,
    )
    .to_string();
    assert!(e.contains("--permutations"), "{e}");
}
