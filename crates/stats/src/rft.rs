//! Random field theory for smooth 1-D t and F fields: the expected Euler characteristic
//! (Worsley et al. 1996), the critical threshold (capped by Bonferroni where tighter) and the
//! probability of a cluster's extent (Friston et al. 1994).

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, FisherSnedecor, StudentsT};
use statrs::function::gamma::ln_gamma;
use std::f64::consts::{LN_2, PI};

/// The kind of statistic field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Stat {
    /// Student's t with `df[1]` degrees of freedom.
    T,
    /// F with `(df[0], df[1])` degrees of freedom.
    F,
}

/// The probability that one value of the field exceeds `u` (the 0-D survival function).
pub fn sf0(stat: Stat, u: f64, df: [f64; 2]) -> f64 {
    match stat {
        Stat::T => StudentsT::new(0.0, 1.0, df[1]).map_or(f64::NAN, |d| d.sf(u)),
        Stat::F => FisherSnedecor::new(df[0], df[1]).map_or(f64::NAN, |d| d.sf(u.max(0.0))),
    }
}

/// The Euler-characteristic densities ρ0(u), ρ1(u) of a unit-FWHM 1-D field.
pub fn ec_densities(stat: Stat, u: f64, df: [f64; 2]) -> [f64; 2] {
    let root = (4.0 * LN_2).sqrt();
    let rho1 = match stat {
        Stat::T => {
            let v = df[1];
            root / (2.0 * PI) * (1.0 + u * u / v).powf(-(v - 1.0) / 2.0)
        }
        Stat::F => {
            let (k, v) = (df[0], df[1]);
            let x = k * u.max(0.0) / v;
            let lg = ln_gamma((v + k - 1.0) / 2.0) - ln_gamma(v / 2.0) - ln_gamma(k / 2.0);
            root / (2.0 * PI).sqrt()
                * lg.exp()
                * 2f64.sqrt()
                * x.powf((k - 1.0) / 2.0)
                * (1.0 + x).powf(-(v + k - 2.0) / 2.0)
        }
    };
    [sf0(stat, u, df), rho1]
}

/// The resel counts of an unbroken field of `q` nodes: one segment and (q − 1) / FWHM.
pub fn resels(q: usize, fwhm: f64) -> [f64; 2] {
    [1.0, (q as f64 - 1.0) / fwhm]
}

/// The probability that the field's maximum exceeds `u`: 1 − exp(−E[EC]).
pub fn p_max(stat: Stat, u: f64, df: [f64; 2], resels: [f64; 2]) -> f64 {
    let rho = ec_densities(stat, u, df);
    1.0 - (-(resels[0] * rho[0] + resels[1] * rho[1])).exp()
}

/// The Bonferroni probability that any of `q` nodes exceeds `u`.
pub fn p_bonferroni(stat: Stat, u: f64, df: [f64; 2], q: usize) -> f64 {
    (q as f64 * sf0(stat, u, df)).min(1.0)
}

/// The critical threshold at which the chance of the maximum exceeding it is `alpha` (one
/// tail): the random-field threshold, or Bonferroni's where that is lower.
pub fn critical(stat: Stat, alpha: f64, df: [f64; 2], q: usize, fwhm: f64) -> f64 {
    let r = resels(q, fwhm);
    let u_rft = solve_decreasing(|u| p_max(stat, u, df, r), alpha);
    let u_bonf = solve_decreasing(|u| p_bonferroni(stat, u, df, q), alpha);
    u_rft.min(u_bonf)
}

/// The probability of a cluster at least `extent_nodes` wide above `u` (one tail):
/// 1 − exp(−E[m] · exp(−β k²)), k the extent in resels, β = (Γ(3/2) ρ1 / ρ0)².
pub fn p_cluster(stat: Stat, extent_nodes: f64, u: f64, df: [f64; 2], q: usize, fwhm: f64) -> f64 {
    let r = resels(q, fwhm);
    let rho = ec_densities(stat, u, df);
    let expected_maxima = r[0] * rho[0] + r[1] * rho[1];
    let beta = (ln_gamma(1.5).exp() * rho[1] / rho[0]).powi(2);
    let k = extent_nodes / fwhm;
    1.0 - (-expected_maxima * (-beta * k * k).exp()).exp()
}

/// The `u ≥ 0` where a decreasing probability `p(u)` equals `alpha` (bisection to machine
/// precision; 0 when `p(0) ≤ alpha`).
fn solve_decreasing(p: impl Fn(f64) -> f64, alpha: f64) -> f64 {
    if p(0.0) <= alpha {
        return 0.0;
    }
    let mut hi = 1.0;
    while p(hi) > alpha && hi < 1e8 {
        hi *= 2.0;
    }
    let mut lo = 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if p(mid) > alpha {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}
