//! What the benchmarks share.

use std::time::Instant;

/// The best wall time of `n` runs of `f`, s, and the last run's result.
pub fn best_of<T>(n: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..n {
        let t = Instant::now();
        let r = f();
        best = best.min(t.elapsed().as_secs_f64());
        last = Some(r);
    }
    (best, last.expect("n ≥ 1"))
}
