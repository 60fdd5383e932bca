//! The statistics against hand-solved cases, an independent least-squares fit, and spm1d
//! 0.4.55's printed numbers (tests/data/spm1d_reference.json, written by spm1d_reference.py).

use stats::clusters;
use stats::rft::{self, Stat};
use stats::{compare, Comparison, Curve, CurveSet, Inference, Outcome, Permutations, Test};

fn curve(subject: &str, condition: &str, values: &[f64]) -> Curve {
    Curve {
        subject: subject.into(),
        condition: condition.into(),
        values: values.to_vec(),
    }
}

fn asked(test: Test, conditions: Option<&[&str]>) -> Comparison {
    Comparison {
        test,
        conditions: conditions.map(|c| c.iter().map(|s| s.to_string()).collect()),
        alpha: 0.05,
        inference: Inference::Parametric,
        post_hoc: false,
        x: None,
        smoothness: Default::default(),
    }
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tolerance {tol})");
}

#[test]
fn paired_t_of_two_subjects_by_hand() {
    // Differences A − B: subject 1 [1, 2, 3], subject 2 [3, 4, 4]: means [2, 3, 3.5], SDs
    // [√2, √2, √½], t = mean / (SD / √2) = [2, 3, 7].
    let set = CurveSet::new(vec![
        curve("s1", "A", &[1.0, 2.0, 3.0]),
        curve("s1", "B", &[0.0, 0.0, 0.0]),
        curve("s2", "A", &[4.0, 5.0, 5.0]),
        curve("s2", "B", &[1.0, 1.0, 1.0]),
    ])
    .unwrap();
    let o = compare(&set, &asked(Test::TtestPaired, Some(&["A", "B"]))).unwrap();
    for (z, want) in o.z.iter().zip([2.0, 3.0, 7.0]) {
        close(*z, want, 1e-12, "t");
    }
    assert_eq!(o.df, [1.0, 1.0]);
    let e = o.effect.unwrap();
    close(e.mean_difference[2], 3.5, 1e-12, "mean difference");
    close(e.cohen_d[2], 3.5 / 0.5f64.sqrt(), 1e-12, "d_z");
}

#[test]
fn anova_of_two_subjects_three_conditions_by_hand() {
    // Node 0: subject 1 [1, 2, 3], subject 2 [2, 4, 6]. Grand mean 3, condition means
    // [1.5, 3, 4.5]: SS_A = 2·(1.5² + 0 + 1.5²) = 9; residuals y − subject − condition + grand
    // = ±0.5, 0: SS_E = 1; df (2, 2); F = (9/2)/(1/2) = 9. Node 1 doubles every value (F the
    // same); node 2 adds a subject offset (F the same).
    let set = CurveSet::new(vec![
        curve("s1", "1", &[1.0, 2.0, 11.0]),
        curve("s1", "2", &[2.0, 4.0, 12.0]),
        curve("s1", "3", &[3.0, 6.0, 13.0]),
        curve("s2", "1", &[2.0, 4.0, 2.0]),
        curve("s2", "2", &[4.0, 8.0, 4.0]),
        curve("s2", "3", &[6.0, 12.0, 6.0]),
    ])
    .unwrap();
    let o = compare(&set, &asked(Test::Anova1rm, None)).unwrap();
    assert_eq!(o.df, [2.0, 2.0]);
    for z in &o.z {
        close(*z, 9.0, 1e-9, "F");
    }
}

#[test]
fn anova_of_two_conditions_is_the_square_of_the_paired_t() {
    let set = CurveSet::new(
        smooth_curves()
            .into_iter()
            .filter(|c| c.condition != "2.0")
            .collect(),
    )
    .unwrap();
    let f = compare(&set, &asked(Test::Anova1rm, None)).unwrap();
    let t = compare(&set, &asked(Test::TtestPaired, Some(&["2.8", "1.2"]))).unwrap();
    assert_eq!(f.df, [1.0, t.df[1]]);
    for (f, t) in f.z.iter().zip(&t.z) {
        close(*f, t * t, 1e-9 * f.max(1.0), "F = t²");
    }
    close(f.fwhm, t.fwhm, 1e-9, "the same residuals");
}

#[test]
fn regression_by_hand() {
    // x = [1, 2, 3, 4], y = [1, 3, 2, 5]: Sxx = 5, Sxy = 5.5, Syy = 8.75, slope 1.1,
    // SS_res = 8.75 − 5.5²/5 = 2.7, t = 1.1 / √(2.7 / 2 / 5).
    let ys = [1.0, 3.0, 2.0, 5.0];
    let set = CurveSet::new(
        (0..4)
            .map(|i| {
                curve(
                    &format!("s{i}"),
                    &format!("{}", i + 1),
                    &[ys[i], 2.0 * ys[i], ys[i] + 7.0],
                )
            })
            .collect(),
    )
    .unwrap();
    let o = compare(&set, &asked(Test::Regress, None)).unwrap();
    let want = 1.1 / (2.7f64 / 2.0 / 5.0).sqrt();
    for z in &o.z {
        close(*z, want, 1e-12, "t of the slope");
    }
    assert_eq!(o.df, [1.0, 2.0]);
}

#[test]
fn missing_cells_give_the_least_squares_f_of_the_additive_model() {
    // Drop three cells of the 8 × 3 design; the F of condition after subject and its df must
    // equal an ordinary least-squares fit of y = subject + condition (dummy coded) against
    // y = subject, computed here with nalgebra's SVD, independently of the crate's algebra.
    let all = smooth_curves();
    let dropped = [("S02", "2.0"), ("S05", "1.2"), ("S07", "2.8")];
    let kept: Vec<Curve> = all
        .into_iter()
        .filter(|c| {
            !dropped
                .iter()
                .any(|(s, k)| c.subject == *s && c.condition == *k)
        })
        .collect();
    let set = CurveSet::new(kept.clone()).unwrap();
    let o = compare(&set, &asked(Test::Anova1rm, None)).unwrap();
    assert_eq!(o.missing.len(), 3, "{:?}", o.missing);
    let subjects: Vec<String> = set.subjects();
    let conditions = ["1.2", "2.0", "2.8"];
    let n = kept.len();
    let design = |with_conditions: bool| {
        let cols = subjects.len() + if with_conditions { 2 } else { 0 };
        nalgebra::DMatrix::from_fn(n, cols, |i, j| {
            let c = &kept[i];
            if j < subjects.len() {
                f64::from(u8::from(subjects[j] == c.subject))
            } else {
                f64::from(u8::from(conditions[j - subjects.len() + 1] == c.condition))
            }
        })
    };
    let rss = |x: &nalgebra::DMatrix<f64>, y: &nalgebra::DVector<f64>| {
        let beta = x.clone().svd(true, true).solve(y, 1e-12).unwrap();
        (y - x * beta).norm_squared()
    };
    let (full, reduced) = (design(true), design(false));
    let df_err = (n - subjects.len() - 2) as f64;
    assert_eq!(o.df, [2.0, df_err]);
    for node in [0, 17, 40, 77, 100] {
        let y = nalgebra::DVector::from_iterator(n, kept.iter().map(|c| c.values[node]));
        let (r_full, r_red) = (rss(&full, &y), rss(&reduced, &y));
        let f = ((r_red - r_full) / 2.0) / (r_full / df_err);
        close(
            o.z[node],
            f,
            1e-8 * f.max(1.0),
            &format!("F at node {node}"),
        );
    }
}

#[test]
fn cluster_ends_and_mass_by_hand() {
    // z = [0, 2, 4, 2, 0] above u = 1: crossings at 0.5 and 3.5; mass by the trapezoid rule
    // through (0.5, 0), (1, 1), (2, 3), (3, 1), (3.5, 0) = 0.25 + 2 + 2 + 0.25.
    let runs = clusters::find(&[0.0, 2.0, 4.0, 2.0, 0.0], 1.0, false);
    assert_eq!(runs.len(), 1);
    close(runs[0].start, 0.5, 1e-15, "start");
    close(runs[0].end, 3.5, 1e-15, "end");
    close(runs[0].mass, 4.5, 1e-12, "mass");
    // Two-tailed: a run below −u counts; one at a domain end starts at the end.
    let runs = clusters::find(&[-3.0, -2.0, 0.0, 0.5], 1.0, true);
    assert_eq!(runs.len(), 1);
    assert_eq!((runs[0].start, runs[0].sign), (0.0, -1.0));
    close(runs[0].end, 1.5, 1e-15, "end");
}

#[test]
fn bonferroni_caps_the_threshold_of_a_short_rough_field() {
    // Six nodes, FWHM 1.7 (spm1d 0.4.55 on random data: z* 3.364203432172336, equal to
    // Student's t isf(0.025 / 6, 9)).
    let u = rft::critical(Stat::T, 0.025, [1.0, 9.0], 6, 1.7006366621707774);
    close(u, 3.364203432172336, 1e-6, "Bonferroni z*");
    close(
        rft::p_bonferroni(Stat::T, u, [1.0, 9.0], 6),
        0.025,
        1e-9,
        "its probability",
    );
}

fn read(name: &str) -> Vec<Curve> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name);
    stats::curves::read_long_csv(&path, "value").unwrap()
}

fn smooth_curves() -> Vec<Curve> {
    read("smooth_curves.csv")
}

fn reference() -> serde_json::Value {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/spm1d_reference.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// z, z*, FWHM, df, cluster ends and p against spm1d within 1e-6 (cluster ends in the input's
/// node numbering: spm1d saw the trimmed curves).
fn same_as_spm1d(o: &Outcome, r: &serde_json::Value, first_node: f64, what: &str) {
    for (a, b) in o.z.iter().zip(numbers(&r["z"])) {
        close(*a, b, 1e-6 * b.abs().max(1.0), &format!("{what} z"));
    }
    close(
        o.zstar,
        r["zstar"].as_f64().unwrap(),
        1e-6,
        &format!("{what} z*"),
    );
    close(
        o.fwhm,
        r["fwhm"].as_f64().unwrap(),
        1e-6,
        &format!("{what} FWHM"),
    );
    assert_eq!(o.df.to_vec(), numbers(&r["df"]), "{what} df");
    let rc = r["clusters"].as_array().unwrap();
    assert_eq!(o.clusters.len(), rc.len(), "{what} clusters");
    for (c, rc) in o.clusters.iter().zip(rc) {
        let ends = numbers(&rc["ends"]);
        close(
            c.start_node,
            ends[0] + first_node,
            1e-6,
            &format!("{what} cluster start"),
        );
        close(
            c.end_node,
            ends[1] + first_node,
            1e-6,
            &format!("{what} cluster end"),
        );
        close(
            c.p,
            rc["p"].as_f64().unwrap(),
            1e-6,
            &format!("{what} cluster p"),
        );
    }
}

#[test]
fn paired_t_and_regression_equal_spm1d() {
    let refs = reference();
    for (name, file) in [
        ("smooth", "smooth_curves.csv"),
        ("sample", "sample_stiffness.csv"),
    ] {
        let r = &refs[name];
        let conditions: Vec<String> = r["conditions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_str().unwrap().to_string())
            .collect();
        let curves: Vec<Curve> = read(file)
            .into_iter()
            .filter(|c| conditions.contains(&c.condition))
            .collect();
        let set = CurveSet::new(curves).unwrap();
        let first = r["first_node"].as_f64().unwrap();
        assert_eq!(
            set.first_node as f64, first,
            "{name}: the same trimmed span as spm1d saw"
        );
        let t = &r["ttest_paired"];
        let pair = [t["a"].as_str().unwrap(), t["b"].as_str().unwrap()];
        let o = compare(&set, &asked(Test::TtestPaired, Some(&pair))).unwrap();
        same_as_spm1d(&o, t, first, &format!("{name} ttest_paired"));
        let o = compare(&set, &asked(Test::Regress, None)).unwrap();
        same_as_spm1d(&o, &r["regress"], first, &format!("{name} regress"));
    }
}

#[test]
fn anova_f_equals_spm1d_and_its_inference_does_at_spm1d_smoothness() {
    // spm1d estimates an RM-ANOVA's smoothness from "pseudo-residuals" when each subject has one
    // curve per condition; legspring uses the additive model's residuals (docs/method.md §10),
    // so the FWHM differs by a few per cent. The F field and df are equal, and at spm1d's FWHM
    // the threshold and the cluster probability are too.
    let r = &reference()["smooth"]["anova1rm"];
    let set = CurveSet::new(smooth_curves()).unwrap();
    let o = compare(&set, &asked(Test::Anova1rm, None)).unwrap();
    for (a, b) in o.z.iter().zip(numbers(&r["z"])) {
        close(*a, b, 1e-9 * b.abs().max(1.0), "F");
    }
    assert_eq!(o.df.to_vec(), numbers(&r["df"]));
    let fwhm = r["fwhm"].as_f64().unwrap();
    let zstar = rft::critical(Stat::F, 0.05, o.df, o.z.len(), fwhm);
    close(
        zstar,
        r["zstar"].as_f64().unwrap(),
        1e-6,
        "z* at spm1d's FWHM",
    );
    let ends = numbers(&r["clusters"][0]["ends"]);
    let p = rft::p_cluster(Stat::F, ends[1] - ends[0], zstar, o.df, o.z.len(), fwhm);
    close(
        p,
        r["clusters"][0]["p"].as_f64().unwrap(),
        1e-6,
        "cluster p at spm1d's FWHM",
    );
    close(o.fwhm, fwhm, 0.02 * fwhm, "FWHM within 2 % of spm1d's");
    // With spm1d's pseudo-residuals, every number is spm1d's, on both curve sets.
    for name in ["smooth", "sample"] {
        let r = &reference()[name];
        let conditions: Vec<String> = r["conditions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_str().unwrap().to_string())
            .collect();
        let file = if name == "smooth" {
            "smooth_curves.csv"
        } else {
            "sample_stiffness.csv"
        };
        let set = CurveSet::new(
            read(file)
                .into_iter()
                .filter(|c| conditions.contains(&c.condition))
                .collect(),
        )
        .unwrap();
        let what = Comparison {
            smoothness: stats::Smoothness::Spm1d,
            ..asked(Test::Anova1rm, None)
        };
        let o = compare(&set, &what).unwrap();
        same_as_spm1d(
            &o,
            &r["anova1rm"],
            r["first_node"].as_f64().unwrap(),
            &format!("{name} anova1rm (spm1d smoothness)"),
        );
    }
}

fn permutation(n: Permutations, seed: u64) -> Inference {
    Inference::Permutation {
        permutations: n,
        seed,
    }
}

#[test]
fn every_sign_flip_gives_spm1d_threshold() {
    let r = &reference()["smooth"]["ttest_paired_all_permutations"];
    let set = CurveSet::new(smooth_curves()).unwrap();
    let what = Comparison {
        inference: permutation(Permutations::All, 0),
        ..asked(Test::TtestPaired, Some(&["2.8", "1.2"]))
    };
    let o = compare(&set, &what).unwrap();
    // spm1d counts 2^J = 256 sign flips and uses the 128 that differ in |t|, as legspring does.
    assert_eq!(o.permutations.map(|n| 2 * n), r["permutations"].as_u64());
    assert_eq!(o.exact, Some(true));
    close(
        o.zstar,
        r["zstar"].as_f64().unwrap(),
        1e-9,
        "non-parametric z*",
    );
    // The data's own labelling is one of the 128: no p below 1/128.
    assert!(o.clusters.iter().all(|c| c.p >= 1.0 / 128.0 && c.p <= 1.0));
}

#[test]
fn sampled_permutations_do_not_depend_on_threads_and_follow_the_seed() {
    let set = CurveSet::new(smooth_curves()).unwrap();
    let run = |threads: usize, seed: u64| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let what = Comparison {
            inference: permutation(Permutations::Sample(2000), seed),
            ..asked(Test::Anova1rm, None)
        };
        pool.install(|| compare(&set, &what)).unwrap()
    };
    let (one, two) = (run(1, 7), run(2, 7));
    assert_eq!(one, two, "the same numbers on 1 and 2 threads");
    assert_ne!(one.zstar, run(2, 8).zstar, "another seed, another sample");
    // Sampled and parametric thresholds agree roughly on smooth Gaussian-like fields.
    let parametric = compare(&set, &asked(Test::Anova1rm, None)).unwrap();
    assert!(
        (one.zstar / parametric.zstar - 1.0).abs() < 0.35,
        "{} vs {}",
        one.zstar,
        parametric.zstar
    );
}

#[test]
fn refusals_name_what_is_wrong() {
    let set = CurveSet::new(smooth_curves()).unwrap();
    let e = compare(&set, &asked(Test::TtestPaired, None))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("two conditions") && e.contains("--conditions"),
        "{e}"
    );
    let e = compare(&set, &asked(Test::TtestPaired, Some(&["2.8", "9.9"])))
        .unwrap_err()
        .to_string();
    assert!(e.contains("9.9"), "{e}");
    let what = Comparison {
        inference: permutation(Permutations::All, 0),
        ..asked(Test::Regress, None)
    };
    let e = compare(&set, &what).unwrap_err().to_string();
    assert!(e.contains("permutations exist"), "{e}");
    // Curves that differ by the same amount everywhere: t is 1/0; refused, naming the node.
    let flat = CurveSet::new(
        ["a", "b", "c"]
            .iter()
            .flat_map(|s| {
                [
                    curve(s, "1", &[1.0, 2.0, 3.0]),
                    curve(s, "2", &[2.0, 3.0, 4.0]),
                ]
            })
            .collect(),
    )
    .unwrap();
    let e = compare(&flat, &asked(Test::TtestPaired, Some(&["2", "1"])))
        .unwrap_err()
        .to_string();
    assert!(e.contains("node 0") && e.contains("no variance"), "{e}");
    let what = Comparison {
        inference: permutation(Permutations::Sample(1 << 40), 0),
        ..asked(Test::Anova1rm, None)
    };
    let e = compare(&set, &what).unwrap_err().to_string();
    assert!(
        e.contains("permutations asked for"),
        "a sample beyond the bound is refused, not run: {e}"
    );
    let gap = CurveSet::new(vec![
        curve("a", "1", &[1.0, f64::NAN, 2.0, 3.0]),
        curve("b", "1", &[1.0, 2.0, 2.0, 3.0]),
    ]);
    assert!(gap.unwrap_err().to_string().contains("node 1"));
}
