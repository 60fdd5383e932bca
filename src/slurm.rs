//! `legspring slurm`: the two job scripts a lab submits for a cohort on a SLURM cluster: an
//! array job whose tasks each analyse one shard (`--shard auto`) into the shared `cache/`, and a
//! merge job that runs after all of them (`--dependency=afterok`) and assembles the report.

use crate::cli::SlurmArgs;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// A value for the scripts, checked for its flag: no control characters (a newline would
/// start a new command), then quoted for a POSIX shell by `shlex`, the one quoting call every
/// value of the scripts passes through.
fn quoted(flag: &str, value: &str) -> Result<String> {
    if let Some(c) = value.chars().find(|c| base::identity::is_unprintable(*c)) {
        anyhow::bail!(
            "{flag} `{}`: control characters (here U+{:04X}) cannot be passed to a job script",
            crate::terminal::terminal_text(value),
            c as u32
        );
    }
    Ok(shlex::try_quote(value)
        .with_context(|| format!("{flag}: a NUL byte cannot be passed to a job script"))?
        .into_owned())
}

/// A path for the scripts: absolute, then [`quoted`].
fn quoted_path(flag: &str, p: &Path) -> Result<String> {
    let abs = absolute(p)?;
    let text = abs.to_str().with_context(|| {
        format!(
            "{flag} {}: a path that is not UTF-8 cannot be passed to a job script",
            abs.display()
        )
    })?;
    quoted(flag, text)
}

/// A value that stands unquoted in an `#SBATCH` line: only the characters sbatch's values use.
fn sbatch_word<'a>(flag: &str, v: &'a str, example: &str) -> Result<&'a str> {
    if v.is_empty()
        || !v
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || ":-_.,".contains(c))
    {
        anyhow::bail!(
            "{flag} `{}`: expected a value sbatch takes (letters, digits and : - _ . , only), e.g. {example}",
            crate::terminal::terminal_text(v)
        );
    }
    Ok(v)
}

fn absolute(p: &Path) -> Result<PathBuf> {
    std::path::absolute(p).with_context(|| format!("{}: cannot make it absolute", p.display()))
}

/// The scripts: (analyse.sbatch, merge.sbatch, submit.sh). Every value that reaches a script
/// is either a number, a word of [`sbatch_word`]'s characters, or [`quoted`]; the log paths,
/// which may hold any character, are passed to sbatch on submit.sh's command line (quoted),
/// not in `#SBATCH` lines, whose quoting rules are sbatch's own.
pub fn scripts(a: &SlurmArgs) -> Result<(String, String, String)> {
    let time = sbatch_word("--time", &a.time, "02:00:00")?;
    let mem = sbatch_word("--mem", &a.mem, "4G")?;
    let partition = match &a.partition {
        Some(p) => format!(
            "#SBATCH --partition={}\n",
            sbatch_word("--partition", p, "debug")?
        ),
        None => String::new(),
    };
    let bin = match &a.binary {
        Some(b) => quoted_path("--binary", b)?,
        None => quoted_path(
            "--binary",
            &std::env::current_exe().context("finding this legspring binary")?,
        )?,
    };
    let cohort_abs = absolute(&a.cohort)?;
    if !cohort_abs.exists() {
        anyhow::bail!(
            "{}: no such file or folder (the cohort must be on a file system the nodes share)",
            cohort_abs.display()
        );
    }
    let cohort = quoted_path("COHORT", &cohort_abs)?;
    let tasks = match a.tasks {
        Some(t) => t,
        None => {
            let (found, _) = pipeline::discover::discover(&cohort_abs)?;
            pipeline::run::tasks_for(found.jobs.len(), a.cpus_per_task)
        }
    };
    let out_abs = absolute(&a.out)?;
    let out = quoted_path("--out", &out_abs)?;
    let logs_abs = out_abs.join("slurm");
    let logs = quoted_path("--out", &logs_abs)?;
    let mut settings = String::new();
    if let Some(c) = &a.settings.config {
        settings += &format!(" --config {}", quoted_path("--config", c)?);
    }
    for s in &a.settings.set {
        settings += &format!(" --set {}", quoted("--set", s)?);
    }
    let head = |name: &str, array: &str| {
        format!(
            "#!/bin/bash\n#SBATCH --job-name={name}\n{array}#SBATCH --cpus-per-task={cpus}\n#SBATCH --time={time}\n#SBATCH --mem={mem}\n{partition}set -uo pipefail\n",
            cpus = a.cpus_per_task,
        )
    };
    let analyse = head(
        "legspring-analyse",
        &format!("#SBATCH --array=1-{tasks}\n"),
    ) + &format!(
        "# One shard per array task, into the shared cache (unchanged trials are skipped).\n\
         # Exit 1 means some trials failed (they are reported by the merge); only 2 (the run\n\
         # could not start) fails the task and so holds back the merge.\n\
         {bin} run {cohort} --out {out} --shard auto --jobs \"${{SLURM_CPUS_PER_TASK:-1}}\"{settings}\n\
         code=$?\n[ \"$code\" -eq 0 ] || [ \"$code\" -eq 1 ] || exit \"$code\"\n",
    );
    let merge = head("legspring-merge", "")
        + &format!(
        "# After every shard: checks each trial's cache entry against the cohort's current files\n\
         # and these settings (missing or stale shards are named), then writes the report.\n\
         exec {bin} merge --out {out} --jobs \"${{SLURM_CPUS_PER_TASK:-1}}\"{settings}\n",
    );
    let submit = format!(
        "#!/bin/bash\n# Submits the array of {tasks} shards, then the merge once all of them succeed (a failed shard\n# cancels the merge instead of leaving it pending forever); the logs\n# go to the output folder's slurm/ (submit with this script, or pass --output yourself).\nset -euo pipefail\ncd \"$(dirname \"$0\")\"\nlogs={logs}\nmkdir -p \"$logs\"\njid=$(sbatch --parsable {analyse_log} analyse.sbatch)\njid=${{jid%%;*}}\nmid=$(sbatch --parsable {merge_log} --dependency=afterok:\"$jid\" --kill-on-invalid-dep=yes merge.sbatch)\nprintf 'array job %s ({tasks} tasks), merge job %s after it; logs in %s\\n' \"$jid\" \"${{mid%%;*}}\" \"$logs\"\n",
        analyse_log = quoted("--out", &format!("--output={}", logs_abs.join("analyse-%A_%a.log").display()))?,
        merge_log = quoted("--out", &format!("--output={}", logs_abs.join("merge-%j.log").display()))?,
    );
    Ok((analyse, merge, submit))
}

/// Prints the scripts, or writes them (atomically) into `--write`.
pub fn slurm_cmd(a: SlurmArgs) -> Result<std::process::ExitCode> {
    // Every value is checked for the scripts first, then the settings the tasks will use are
    // checked here, not on the nodes.
    let (analyse, merge, submit) = scripts(&a)?;
    pipeline::run::build_settings(a.settings.config.as_deref(), &a.settings.set)?;
    match &a.write {
        Some(dir) => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            for (name, text) in [
                ("analyse.sbatch", &analyse),
                ("merge.sbatch", &merge),
                ("submit.sh", &submit),
            ] {
                let p = dir.join(name);
                base::fsio::write_atomic(&p, text.as_bytes())
                    .with_context(|| format!("writing {}", p.display()))?;
            }
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                let p = dir.join("submit.sh");
                std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755))
                    .with_context(|| format!("making {} executable", p.display()))?;
            }
            crate::say!(
                "legspring: wrote analyse.sbatch, merge.sbatch and submit.sh to {}; run {}/submit.sh on the login node",
                dir.display(),
                dir.display()
            );
        }
        None => {
            crate::tell!(
                "### analyse.sbatch\n{analyse}\n### merge.sbatch\n{merge}\n### submit.sh\n{submit}"
            );
        }
    }
    Ok(std::process::ExitCode::SUCCESS)
}
