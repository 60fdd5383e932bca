//! legspring: leg-spring analysis of human hopping (Riese 2013, ch. 4). Parses flags and wires
//! the ingest, estimate, report and simulate crates; errors map to exit codes.

mod cli;
mod commands;
mod live_cmd;
mod slurm;
mod stats_cmd;
mod terminal;

use clap::Parser;

fn main() -> std::process::ExitCode {
    pipeline::pad_the_heap();
    let args = cli::Cli::parse();
    match commands::dispatch(args) {
        Ok(code) => code,
        Err(e) => {
            crate::say!("error: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}
