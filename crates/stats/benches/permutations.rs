//! Non-parametric one-way RM-ANOVA at 10,000 permutations on 5 conditions × 12 subjects × 101
//! nodes (benches/anova_5x12.csv), the design of issue 30's speed target; the peer is spm1d
//! 0.4.55 on the same file (benches/spm1d_peer.py). Prints the median of 7 sittings.
// A benchmark prints its measurements (the terminal rule is for the binary's log).
#![allow(clippy::disallowed_macros)]

use stats::{compare, Comparison, CurveSet, Inference, Permutations, Test};

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/anova_5x12.csv");
    let set = CurveSet::new(stats::curves::read_long_csv(&path, "value").expect("bench curves"))
        .expect("curve set");
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        let what = Comparison {
            test: Test::Anova1rm,
            conditions: None,
            alpha: 0.05,
            inference: Inference::Permutation {
                permutations: Permutations::Sample(10_000),
                seed: 0,
            },
            post_hoc: false,
            x: None,
            smoothness: Default::default(),
        };
        let mut times: Vec<f64> = (0..7)
            .map(|_| {
                let t0 = std::time::Instant::now();
                let o = pool.install(|| compare(&set, &what)).expect("compare");
                std::hint::black_box(o);
                t0.elapsed().as_secs_f64()
            })
            .collect();
        times.sort_by(f64::total_cmp);
        println!(
            "anova1rm 5×12×101, 10000 permutations, {threads} thread(s): median {:.1} ms",
            1e3 * times[3]
        );
    }
}
