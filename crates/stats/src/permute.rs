//! The relabellings of a permutation test (Nichols & Holmes 2002): every one when asked or when
//! fewer exist than asked for, else a sample whose `i`-th member depends only on `(seed, i)`;
//! the identity (the data) is always the first.

use crate::design::{Design, Relabel};
use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// The most relabellings `all` enumerates.
pub const MAX_ENUMERATED: u64 = 10_000_000;

/// How many distinct relabellings the design has (saturating): 2^(J−1) sign flips for paired t
/// (flipping every sign only negates t), Π n_s! within-subject orders for the ANOVA, n! orders of
/// the regressor.
pub fn count(design: &Design) -> u64 {
    match design {
        Design::Paired { d, .. } => 1u64
            .checked_shl(d.len().saturating_sub(1) as u32)
            .unwrap_or(u64::MAX),
        Design::Anova { blocks, .. } => blocks
            .iter()
            .fold(1u64, |acc, b| acc.saturating_mul(factorial(b.len()))),
        Design::Regress { xc, .. } => factorial(xc.len()),
    }
}

/// The `i`-th relabelling: enumerated in mixed radix when `enumerate`, else drawn from the
/// stream `(seed, i)` (`i = 0` is the identity either way).
pub fn nth(design: &Design, i: u64, enumerate: bool, seed: u64) -> Relabel {
    if i == 0 {
        return design.identity();
    }
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ i.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    match design {
        Design::Paired { d, .. } => Relabel::Signs(
            (0..d.len())
                .map(|s| {
                    let bit = if enumerate {
                        s > 0 && (i >> (s - 1)) & 1 == 1
                    } else {
                        rng.next_u64() >> 63 == 1
                    };
                    if bit {
                        -1.0
                    } else {
                        1.0
                    }
                })
                .collect(),
        ),
        Design::Anova { blocks, .. } => {
            let mut order: Vec<usize> = (0..design.units()).collect();
            let mut rest = i;
            for b in blocks {
                let block = &mut order[b.clone()];
                if enumerate {
                    let radix = factorial(b.len());
                    lehmer(block, rest % radix);
                    rest /= radix;
                } else {
                    shuffle(block, &mut rng);
                }
            }
            Relabel::Order(order)
        }
        Design::Regress { xc, .. } => {
            let mut order: Vec<usize> = (0..xc.len()).collect();
            if enumerate {
                lehmer(&mut order, i);
            } else {
                shuffle(&mut order, &mut rng);
            }
            Relabel::Order(order)
        }
    }
}

/// n! saturating at u64::MAX.
fn factorial(n: usize) -> u64 {
    (1..=n as u64).fold(1u64, |a, k| a.saturating_mul(k))
}

/// Rearranges `items` into their `code`-th permutation (Lehmer code, `code < len!`).
fn lehmer(items: &mut [usize], mut code: u64) {
    let mut pool: Vec<usize> = items.to_vec();
    for slot in items.iter_mut() {
        let radix = pool.len() as u64;
        let pick = (code % radix) as usize;
        code /= radix;
        *slot = pool.remove(pick);
    }
}

/// Fisher–Yates shuffle.
fn shuffle(items: &mut [usize], rng: &mut Pcg64Mcg) {
    for k in (1..items.len()).rev() {
        let j = (rng.next_u64() % (k as u64 + 1)) as usize;
        items.swap(k, j);
    }
}
