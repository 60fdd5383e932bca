//! What `stats` reads and writes around the stats crate: where a run keeps its curves, the
//! plain-language summary, and the output folder.

use anyhow::{Context, Result};
use stats::{Comparison, CurveSet, Inference, Outcome, Test};
use std::path::{Path, PathBuf};

/// What `legspring stats` (and `legspring.stats` in Python) is asked.
#[derive(Debug, Clone)]
pub struct Request {
    /// A run's output folder or a long-form curves CSV.
    pub input: PathBuf,
    /// The column compared (default: `stiffness_dimless` for a run, `value` for a CSV).
    pub quantity: Option<String>,
    /// The test.
    pub test: Test,
    /// Conditions to compare (paired: A then B).
    pub conditions: Option<Vec<String>>,
    /// Type I error rate.
    pub alpha: f64,
    /// Random field theory or permutations.
    pub inference: Inference,
    /// The residuals behind the FWHM.
    pub smoothness: stats::Smoothness,
    /// Worker threads for the permutations.
    pub jobs: usize,
}

/// A comparison made: the curves, the column they came from and the outcome.
pub struct Answer {
    /// The curves compared.
    pub set: CurveSet,
    /// The column read.
    pub quantity: String,
    /// The outcome.
    pub outcome: Outcome,
}

/// Reads the curves and makes the comparison (post hoc pairs after an ANOVA; regress on the
/// frequency each condition names).
pub fn compare(r: &Request) -> Result<Answer> {
    anyhow::ensure!(
        r.alpha > 0.0 && r.alpha < 1.0,
        "alpha {}: expected a value between 0 and 1",
        r.alpha
    );
    let (file, quantity) = curves_source(&r.input, r.quantity.as_deref());
    let curves = stats::curves::read_long_csv(&file, &quantity)?;
    let set = CurveSet::new(curves).with_context(|| format!("{}", file.display()))?;
    let what = Comparison {
        test: r.test,
        conditions: r.conditions.clone(),
        alpha: r.alpha,
        inference: r.inference,
        post_hoc: r.test == Test::Anova1rm,
        x: (r.test == Test::Regress).then(|| report::compared::condition_values(&set)),
        smoothness: r.smoothness,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(r.jobs)
        .build()?;
    let outcome = pool.install(|| stats::compare(&set, &what))?;
    Ok(Answer {
        set,
        quantity,
        outcome,
    })
}

/// The subject curves a run writes (long form, one column per quantity).
pub const SUBJECT_CURVES: &str = "subject_curves.csv";

/// The curves file and the column to read: a run folder's `subject_curves.csv` (quantity
/// default `stiffness_dimless`) or a long-form CSV (column default `value`).
pub fn curves_source(input: &Path, quantity: Option<&str>) -> (PathBuf, String) {
    if input.is_dir() {
        (
            input.join(SUBJECT_CURVES),
            quantity.unwrap_or("stiffness_dimless").to_string(),
        )
    } else {
        (input.to_path_buf(), quantity.unwrap_or("value").to_string())
    }
}

/// One sentence per cluster, and the threshold, as a researcher would write them.
pub fn describe(o: &Outcome, quantity: &str) -> String {
    let mut s = format!(
        "{} on {quantity}: {} subjects, {} curves, {} ({}), df = ({}, {}), FWHM = {:.2} nodes, z* = {:.4}{}\n",
        o.test,
        o.subjects.len(),
        o.observations,
        o.conditions.join(" vs "),
        match o.permutations {
            Some(n) => format!("{n} permutations{}", if o.exact == Some(true) { ", all" } else { "" }),
            None => "random field theory".to_string(),
        },
        fmt_df(o.df[0]),
        fmt_df(o.df[1]),
        o.fwhm,
        o.zstar,
        if o.missing.is_empty() { String::new() } else { format!(", {} missing cells", o.missing.len()) },
    );
    s.push_str(&report::compared::sentences(o, quantity).join("\n"));
    s.push('\n');
    for p in &o.post_hoc {
        s.push_str(&format!(
            "  post hoc {} (α = {:.4}): ",
            p.conditions.join(" − "),
            p.alpha
        ));
        let said = report::compared::sentences(p, quantity);
        s.push_str(&said.join("; "));
        s.push('\n');
    }
    s
}

/// Degrees of freedom as written (whole numbers without decimals).
fn fmt_df(v: f64) -> String {
    if v.fract() == 0.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.3}")
    }
}

/// `stats.json`, `clusters.csv` and `stats.html` into `out`, each atomically.
pub fn write_outcome(out: &Path, set: &CurveSet, quantity: &str, o: &Outcome) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    report::write::write_bytes(
        &out.join("stats.json"),
        serde_json::to_string_pretty(o)?.as_bytes(),
    )?;
    report::write::write_bytes(
        &out.join("clusters.csv"),
        report::compared::clusters_csv(o).as_bytes(),
    )?;
    let page = report::compared::page(set, quantity, o);
    report::write::write_bytes(&out.join("stats.html"), page.as_bytes())?;
    Ok(())
}
