//! The pipeline behind the `legspring` binary and the Python package: finding a cohort's
//! trials, the cached parallel run and its report, the model predictions, and `inspect`'s JSON.
//! The binary parses flags into these; the Python package passes its arguments to the same
//! functions.

pub mod compare;
pub mod discover;
pub mod explain;
pub mod inspect;
pub mod predict;
pub mod publish;
pub mod reuse;
pub mod run;
pub mod watch;

/// This build: the version and a hash of the pipeline's sources and Cargo.lock (build.rs). Cache
/// entries and report keys carry it, so results of other code are redone, never reused.
pub const BUILD: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    "+",
    env!("LEGSPRING_SOURCE_HASH")
);

/// Most worker threads a run starts: `--jobs`, `RAYON_NUM_THREADS` and `POLARS_MAX_THREADS`
/// are each refused beyond it.
pub const MAX_JOBS: usize = 256;

/// Refuses thread-count variables of the environment that the thread pools would obey beyond
/// [`MAX_JOBS`] (100 000 threads hang the run) or that are not a count, naming the variable.
pub fn check_thread_variables(get: &dyn Fn(&str) -> Option<String>) -> anyhow::Result<()> {
    for var in ["RAYON_NUM_THREADS", "POLARS_MAX_THREADS"] {
        let Some(v) = get(var) else { continue };
        match v.trim().parse::<usize>() {
            Ok(n) if n <= MAX_JOBS => {}
            _ => anyhow::bail!(
                "{var}=`{v}`: expected a thread count from 1 to {MAX_JOBS} (or unset it and use --jobs)"
            ),
        }
    }
    Ok(())
}

/// Text for the terminal: names in messages come from other people's folders and manifests,
/// so every unprintable character (an escape sequence, a carriage return, a bidirectional
/// override) is shown escaped ([`ingest::naming::printable`]).
pub fn terminal_text(s: &str) -> std::borrow::Cow<'_, str> {
    ingest::naming::printable(s)
}

/// Writes one message line to stderr through [`terminal_text`]: the only way the binary and the
/// run write their log (`eprintln!` is refused by clippy.toml). A closed or full stderr (`… 2>&1
/// | head`) ends the log, never the run: write errors are ignored.
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {{
        $crate::say_line(&format!($($arg)*));
    }};
}

/// Writes text to stdout through [`terminal_text`] (a command's output: `inspect`, `settings`,
/// scripts); `tell!` adds a newline like `println!`, which clippy.toml refuses. A closed stdout
/// (`legspring inspect x | head`) ends the output quietly: write errors are ignored.
#[macro_export]
macro_rules! tell {
    ($($arg:tt)*) => {{
        $crate::tell_text(&format!("{}\n", format_args!($($arg)*)));
    }};
}

/// The text [`tell!`] writes: escaped (newlines and tabs kept), errors ignored.
pub fn tell_text(text: &str) {
    use std::io::Write;
    let _ = std::io::stdout()
        .lock()
        .write_all(terminal_text(text).as_bytes());
}

/// The line [`say!`] writes: escaped, then written to stderr with its errors ignored.
pub fn say_line(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "{}", terminal_text(line));
}

/// Asks glibc to grow the heap 64 MiB beyond each request (`M_TOP_PAD`, default 128 KiB).
/// Each trial allocates and frees tens of MB of buffers; with the default padding every
/// worker's first trials paid for growing the heap step by step (measured in BENCHMARKS.md,
/// "The heap's growth"). The padding is address space until touched. Called first thing by the binary (and by the per-trial
/// bench, so that it measures the binary's allocator); not by the Python package, whose
/// process is Python's.
pub fn pad_the_heap() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets an allocator parameter (glibc takes its own lock).
    unsafe {
        libc::mallopt(libc::M_TOP_PAD, 64 << 20);
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_build_names_its_version_and_source_hash() {
        let (version, hash) = super::BUILD.split_once('+').unwrap();
        assert_eq!(version, env!("CARGO_PKG_VERSION"));
        assert!(
            hash.len() == 16 && hash.bytes().all(|b| b.is_ascii_hexdigit()),
            "{hash}"
        );
    }

    #[test]
    fn thread_variables_beyond_the_cap_are_refused_by_name() {
        let env = |k: &str, v: &'static str| {
            let k = k.to_string();
            move |q: &str| (q == k).then(|| v.to_string())
        };
        assert!(super::check_thread_variables(&env("RAYON_NUM_THREADS", "8")).is_ok());
        assert!(super::check_thread_variables(&|_| None).is_ok());
        for (k, v) in [
            ("RAYON_NUM_THREADS", "100000"),
            ("POLARS_MAX_THREADS", "lots"),
        ] {
            let e = super::check_thread_variables(&env(k, v))
                .unwrap_err()
                .to_string();
            assert!(e.contains(k) && e.contains("256"), "{e}");
        }
    }
}
