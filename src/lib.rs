//! The pipeline behind the `legspring` binary and the Python package: finding a cohort's
//! trials, the cached parallel run and its report, the model predictions, and `inspect`'s JSON.
//! The binary parses flags into these; the Python package passes its arguments to the same
//! functions.

pub mod discover;
pub mod inspect;
pub mod predict;
pub mod reuse;
pub mod run;

/// Asks glibc to grow the heap 64 MiB beyond each request (`M_TOP_PAD`, default 128 KiB).
/// Each trial allocates and frees some 30 MB of buffers; with the default padding every worker's
/// first trials paid for growing the heap step by step (17–23 ms against 8 ms for later trials
/// on the 10-trial C3D cohort; read + estimate 82 → 68 ms, peak RSS 68 → 74 MB). The padding
/// is address space until touched. Called first thing by the binary (and by the per-trial
/// bench, so that it measures the binary's allocator); not by the Python package, whose
/// process is Python's.
pub fn pad_the_heap() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets an allocator parameter (glibc takes its own lock).
    unsafe {
        libc::mallopt(libc::M_TOP_PAD, 64 << 20);
    }
}
