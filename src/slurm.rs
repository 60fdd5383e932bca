//! `legspring slurm`: the two job scripts a lab submits for a cohort on a SLURM cluster: an
//! array job whose tasks each analyse one shard (`--shard auto`) into the shared `cache/`, and a
//! merge job that runs after all of them (`--dependency=afterok`) and assembles the report.

use crate::cli::SlurmArgs;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// A path or word quoted for a POSIX shell.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn absolute(p: &Path) -> Result<PathBuf> {
    std::path::absolute(p).with_context(|| format!("{}: cannot make it absolute", p.display()))
}

/// The scripts: (analyse.sbatch, merge.sbatch, submit.sh).
pub fn scripts(a: &SlurmArgs) -> Result<(String, String, String)> {
    ingest::check::count(
        ingest::check::Source::Flag,
        "--tasks",
        a.tasks as u64,
        1,
        100_000,
    )?;
    ingest::check::count(
        ingest::check::Source::Flag,
        "--cpus-per-task",
        a.cpus_per_task as u64,
        1,
        256,
    )?;
    for (flag, v) in [("--time", &a.time), ("--mem", &a.mem)] {
        if v.is_empty()
            || !v
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || ":-".contains(c))
        {
            anyhow::bail!("{flag} `{v}`: expected a value sbatch takes, e.g. 02:00:00 or 4G");
        }
    }
    let bin = match &a.binary {
        Some(b) => absolute(b)?,
        None => std::env::current_exe().context("finding this legspring binary")?,
    };
    let cohort = absolute(&a.cohort)?;
    if !cohort.exists() {
        anyhow::bail!(
            "{}: no such file or folder (the cohort must be on a file system the nodes share)",
            cohort.display()
        );
    }
    let out = absolute(&a.out)?;
    let logs = out.join("slurm");
    let mut settings = String::new();
    if let Some(c) = &a.settings.config {
        settings += &format!(" --config {}", quote(&absolute(c)?.to_string_lossy()));
    }
    for s in &a.settings.set {
        settings += &format!(" --set {}", quote(s));
    }
    let partition = a
        .partition
        .as_ref()
        .map(|p| format!("#SBATCH --partition={p}\n"))
        .unwrap_or_default();
    let head = |name: &str, log: &str, array: &str| {
        format!(
            "#!/bin/bash\n#SBATCH --job-name={name}\n{array}#SBATCH --cpus-per-task={cpus}\n#SBATCH --time={time}\n#SBATCH --mem={mem}\n#SBATCH --output={log}\n{partition}set -uo pipefail\n",
            cpus = a.cpus_per_task,
            time = a.time,
            mem = a.mem,
            log = logs.join(log).display(),
        )
    };
    let analyse = head(
        "legspring-analyse",
        "analyse-%A_%a.log",
        &format!("#SBATCH --array=1-{}\n", a.tasks),
    ) + &format!(
        "# One shard per array task, into the shared cache (unchanged trials are skipped).\n\
         # Exit 1 means some trials failed (they are reported by the merge); only 2 (the run\n\
         # could not start) fails the task and so holds back the merge.\n\
         {bin} run {cohort} --out {out} --shard auto --jobs \"${{SLURM_CPUS_PER_TASK:-1}}\"{settings}\n\
         code=$?\n[ \"$code\" -eq 0 ] || [ \"$code\" -eq 1 ] || exit \"$code\"\n",
        bin = quote(&bin.to_string_lossy()),
        cohort = quote(&cohort.to_string_lossy()),
        out = quote(&out.to_string_lossy()),
    );
    let merge = head("legspring-merge", "merge-%j.log", "")
        + &format!(
        "# After every shard: checks each trial's cache entry against the cohort's current files\n\
         # and these settings (missing or stale shards are named), then writes the report.\n\
         exec {bin} merge --out {out} --jobs \"${{SLURM_CPUS_PER_TASK:-1}}\"{settings}\n",
        bin = quote(&bin.to_string_lossy()),
        out = quote(&out.to_string_lossy()),
    );
    let submit = format!(
        "#!/bin/bash\n# Submits the array of {tasks} shards, then the merge once all of them succeed.\nset -euo pipefail\ncd \"$(dirname \"$0\")\"\nmkdir -p {logs}\njid=$(sbatch --parsable analyse.sbatch)\njid=${{jid%%;*}}\nmid=$(sbatch --parsable --dependency=afterok:$jid merge.sbatch)\necho \"array job $jid ({tasks} tasks), merge job ${{mid%%;*}} after it; logs in {logs_shown}\"\n",
        tasks = a.tasks,
        logs = quote(&logs.to_string_lossy()),
        logs_shown = logs.display(),
    );
    Ok((analyse, merge, submit))
}

/// Prints the scripts, or writes them (atomically) into `--write`.
pub fn slurm_cmd(a: SlurmArgs) -> Result<std::process::ExitCode> {
    // The settings the tasks will use are checked here, not on the nodes.
    legspring::run::build_settings(a.settings.config.as_deref(), &a.settings.set)?;
    let (analyse, merge, submit) = scripts(&a)?;
    match &a.write {
        Some(dir) => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            for (name, text) in [
                ("analyse.sbatch", &analyse),
                ("merge.sbatch", &merge),
                ("submit.sh", &submit),
            ] {
                let p = dir.join(name);
                ingest::fsio::write_atomic(&p, text.as_bytes())
                    .with_context(|| format!("writing {}", p.display()))?;
            }
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                let p = dir.join("submit.sh");
                std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755))
                    .with_context(|| format!("making {} executable", p.display()))?;
            }
            eprintln!(
                "legspring: wrote analyse.sbatch, merge.sbatch and submit.sh to {}; run {}/submit.sh on the login node",
                dir.display(),
                dir.display()
            );
        }
        None => {
            println!(
                "### analyse.sbatch\n{analyse}\n### merge.sbatch\n{merge}\n### submit.sh\n{submit}"
            );
        }
    }
    Ok(std::process::ExitCode::SUCCESS)
}
