//! `legspring stats`: flags → a comparison, the curves → the stats crate, the outcome → stdout
//! and files.

use crate::cli::StatsArgs;
use anyhow::{Context, Result};
use stats::{Comparison, CurveSet, Inference, Permutations, Test};
use std::process::ExitCode;

/// Runs one comparison and prints (or writes) its outcome.
pub fn stats_cmd(a: StatsArgs) -> Result<ExitCode> {
    let test: Test = a.test.parse().map_err(anyhow::Error::msg)?;
    let inference = inference(&a)?;
    anyhow::ensure!(
        a.alpha > 0.0 && a.alpha < 1.0,
        "--alpha {}: expected a value between 0 and 1",
        a.alpha
    );
    let (file, column) = legspring::compare::curves_source(&a.input, a.quantity.as_deref());
    let curves = stats::curves::read_long_csv(&file, &column)?;
    let set = CurveSet::new(curves).with_context(|| format!("{}", file.display()))?;
    let what = Comparison {
        test,
        conditions: a.conditions.clone(),
        alpha: a.alpha,
        inference,
        post_hoc: test == Test::Anova1rm,
        x: (test == Test::Regress).then(|| legspring::compare::condition_values(&set)),
    };
    let jobs = crate::commands::jobs_flag(a.jobs)?;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build()?;
    let outcome = pool.install(|| stats::compare(&set, &what))?;
    if let Some(out) = &a.out {
        legspring::compare::write_outcome(out, &set, &column, &outcome)?;
    }
    if a.json {
        legspring::tell_text(&format!("{}\n", serde_json::to_string(&outcome)?));
    } else {
        legspring::tell_text(&legspring::compare::describe(&outcome, &column));
    }
    Ok(ExitCode::SUCCESS)
}

/// `--nonparametric`, `--permutations`, `--seed` as one choice.
fn inference(a: &StatsArgs) -> Result<Inference> {
    if !a.nonparametric {
        return Ok(Inference::Parametric);
    }
    let permutations =
        match a.permutations.trim() {
            "all" => Permutations::All,
            n => Permutations::Sample(n.parse::<u64>().ok().filter(|n| *n >= 1).with_context(
                || format!("--permutations `{n}`: expected a whole number ≥ 1 or `all`"),
            )?),
        };
    Ok(Inference::Permutation {
        permutations,
        seed: a.seed,
    })
}
