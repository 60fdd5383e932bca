//! The pipeline behind the `legspring` binary and the Python package: finding a cohort's
//! trials, the cached parallel run and its report, the model predictions, the settings'
//! explanation and `inspect`'s JSON. It prints nothing: a run reports through a
//! [`watch::Watcher`] and returns a summary; the binary parses flags into these calls and
//! prints, the Python package passes its arguments to the same functions.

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
