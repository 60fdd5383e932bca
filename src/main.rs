//! legspring: leg-spring analysis of human hopping (Riese 2013, ch. 4). Parses flags and wires
//! the ingest, estimate, report and simulate crates; errors map to exit codes.

mod cli;
mod commands;
mod slurm;

use clap::Parser;

fn main() -> std::process::ExitCode {
    pad_the_heap();
    let args = cli::Cli::parse();
    match commands::dispatch(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}

/// Asks glibc to grow the heap 64 MiB beyond each request (`M_TOP_PAD`, default 128 KiB).
/// Each trial allocates and frees some 30 MB of buffers; with the default padding every worker's
/// first trials paid for growing the heap step by step (17–23 ms against 8 ms for later trials
/// on the 10-trial C3D cohort; read + estimate 82 → 68 ms, peak RSS 68 → 74 MB). The padding
/// is address space until touched.
fn pad_the_heap() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets an allocator parameter; it is called before any thread exists.
    unsafe {
        libc::mallopt(libc::M_TOP_PAD, 64 << 20);
    }
}
