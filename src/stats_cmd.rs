//! `legspring stats`: flags → a comparison, the curves → the stats crate, the outcome → stdout
//! and files.

use crate::cli::StatsArgs;
use anyhow::{Context, Result};
use stats::{Inference, Permutations};
use std::process::ExitCode;

/// Runs one comparison and prints (or writes) its outcome.
pub fn stats_cmd(a: StatsArgs) -> Result<ExitCode> {
    let request = pipeline::compare::Request {
        input: a.input.clone(),
        quantity: a.quantity.clone(),
        test: a.test.parse().map_err(anyhow::Error::msg)?,
        conditions: a.conditions.clone(),
        alpha: a.alpha,
        inference: inference(&a)?,
        smoothness: a.smoothness.parse().map_err(anyhow::Error::msg)?,
        jobs: crate::commands::jobs_flag(a.jobs)?,
    };
    let answer = pipeline::compare::compare(&request)?;
    if let Some(out) = &a.out {
        pipeline::compare::write_outcome(out, &answer.set, &answer.quantity, &answer.outcome)?;
    }
    if a.json {
        crate::terminal::tell_text(&format!("{}\n", serde_json::to_string(&answer.outcome)?));
    } else {
        crate::terminal::tell_text(&pipeline::compare::describe(
            &answer.outcome,
            &answer.quantity,
        ));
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
