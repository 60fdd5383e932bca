//! Spring estimators (docs/method.md §6): which K(t) and L0(t) a stance's F(t) and L(t) are
//! read as. From F and L alone the split of F = K·(L0 − L) into K and L0 is not identifiable, so
//! each method states the assumption that picks one:
//!
//! * [`Method::Pairwise`] (the thesis): K and L0 constant over each pair of the 100 samples,
//!   solved as a QP ([`crate::fit`]). Equals the model only for a constant spring; spikes where
//!   L′ → 0 at mid-stance.
//! * [`Method::PinnedRestLength`]: L0 = L where F = 0 (at touchdown and takeoff, found by
//!   extrapolating the unfiltered force to zero), linear in time between them, and
//!   K = F/(L0 − L), left undefined where L0 − L is too small to divide by.
//! * [`Method::LinearVls`]: K and L0 both linear in time over the stance (thesis eq. 2.2),
//!   fitted to F by least squares: four parameters per stance.

use serde::{Deserialize, Serialize};

/// How a stance's force and leg length become stiffness and rest length.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Constant spring over each pair of samples (thesis ch. 4; the secant −ΔF/ΔL).
    Pairwise,
    /// Rest length pinned to the leg length at the force's zero crossings, linear between
    /// them; K = F/(L0 − L) (default).
    #[default]
    PinnedRestLength,
    /// K(t) = K_td + K′·t and L0(t) = L0_td + L0′·t per stance, least squares in F.
    LinearVls,
}

impl Method {
    /// Stable lower-case name (for tables and run.json).
    pub fn name(self) -> &'static str {
        match self {
            Method::Pairwise => "pairwise",
            Method::PinnedRestLength => "pinned_rest_length",
            Method::LinearVls => "linear_vls",
        }
    }

    /// The assumption that picks this method's K and L0, and what it cannot see, in a sentence
    /// for the report page.
    pub fn assumption(self) -> &'static str {
        match self {
            Method::Pairwise => "pairwise (the thesis, ch. 4): K and L0 are assumed constant over each pair of the 100 stance samples of the 25 Hz-filtered data. This is the secant of the force-length curve: it equals the model's K only for a constant spring and spikes where the leg length turns at mid-stance.",
            Method::PinnedRestLength => "pinned_rest_length: the spring is assumed unloaded at touchdown and takeoff (L0 = L where the unfiltered force extrapolates to zero) and L0 is assumed to change linearly in time between them; K = F/(L0 − L), left empty where L0 − L < estimate.min_compression_linit. A bump in L0 at mid-stance cannot be seen: it is read as a dip in K.",
            Method::LinearVls => "linear_vls: K and L0 are both assumed linear in time over the stance (thesis eq. 2.2), four parameters fitted to the unfiltered force. Exact for a linear spring; it cannot follow a bell-shaped K or a mid-stance dip.",
        }
    }

    /// Whether the method reads the model from unfiltered force and force-zero events.
    pub fn model_based(self) -> bool {
        self != Method::Pairwise
    }
}

/// Where the force of one contact edge extrapolates to zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    /// Time of F = 0, s.
    pub time_s: f64,
}

/// Least-squares polynomial (degree ≤ 2) through (x, y); coefficients c0 + c1 x + c2 x².
fn polyfit(x: &[f64], y: &[f64], degree: usize) -> Option<Vec<f64>> {
    let d = degree.min(x.len().saturating_sub(1)).min(2);
    let n = d + 1;
    if x.len() < n {
        return None;
    }
    // Normal equations in x centred and scaled for conditioning.
    let mx = x.iter().sum::<f64>() / x.len() as f64;
    let sx = x
        .iter()
        .map(|v| (v - mx).abs())
        .fold(0.0, f64::max)
        .max(1e-300);
    let mut a = nalgebra::DMatrix::<f64>::zeros(n, n);
    let mut b = nalgebra::DVector::<f64>::zeros(n);
    for (&xi, &yi) in x.iter().zip(y) {
        let u = (xi - mx) / sx;
        let p: Vec<f64> = (0..n).map(|k| u.powi(k as i32)).collect();
        for r in 0..n {
            b[r] += p[r] * yi;
            for c in 0..n {
                a[(r, c)] += p[r] * p[c];
            }
        }
    }
    let c = a.lu().solve(&b)?;
    // Back from u = (x − mx)/sx to x.
    let mut out = vec![0.0; 3];
    match n {
        1 => out[0] = c[0],
        2 => {
            out[1] = c[1] / sx;
            out[0] = c[0] - c[1] * mx / sx;
        }
        _ => {
            let (c0, c1, c2) = (c[0], c[1] / sx, c[2] / (sx * sx));
            out[2] = c2;
            out[1] = c1 - 2.0 * c2 * mx;
            out[0] = c0 - c1 * mx + c2 * mx * mx;
        }
    }
    Some(out)
}

/// The root of c0 + c1 x + c2 x² nearest to `near`, if any.
fn root_near(c: &[f64], near: f64) -> Option<f64> {
    let (c0, c1, c2) = (c[0], c[1], c[2]);
    if c2.abs() < 1e-12 * c1.abs().max(1e-300) || c2 == 0.0 {
        return (c1 != 0.0).then(|| -c0 / c1);
    }
    let disc = c1 * c1 - 4.0 * c2 * c0;
    if disc < 0.0 {
        return None;
    }
    let q = -0.5 * (c1 + c1.signum() * disc.sqrt());
    let roots = [q / c2, if q != 0.0 { c0 / q } else { q / c2 }];
    roots
        .into_iter()
        .filter(|r| r.is_finite())
        .min_by(|a, b| (a - near).abs().total_cmp(&(b - near).abs()))
}

/// How a contact edge is extrapolated to F = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeFit {
    /// The contact's peak force, N.
    pub peak_n: f64,
    /// Samples below this fraction of the peak are fitted.
    pub fraction: f64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// A root further than this from the threshold crossing is refused, s.
    pub max_shift_s: f64,
}

/// Where the unfiltered force of a contact edge extrapolates to zero: a quadratic in time
/// through the samples from the threshold crossing inward while F stays below
/// `fraction`·peak (at least 3 samples), solved for F = 0 nearest the crossing. `start` is the
/// first (touchdown) or last (takeoff) loaded sample; `inward` is +1 at touchdown, −1 at takeoff.
/// `None` when the fit has no root within `max_shift_s` of the crossing.
pub fn extrapolate_edge(
    raw_n: &[f64],
    start: usize,
    inward: isize,
    crossing_s: f64,
    fit: &EdgeFit,
) -> Option<Edge> {
    let EdgeFit {
        peak_n,
        fraction,
        rate_hz,
        max_shift_s,
    } = *fit;
    let limit = fraction * peak_n;
    let (mut t, mut f) = (Vec::new(), Vec::new());
    let mut i = start as isize;
    while i >= 0 && (i as usize) < raw_n.len() {
        let v = raw_n[i as usize];
        if v > limit && t.len() >= 3 {
            break;
        }
        t.push(i as f64 / rate_hz - crossing_s);
        f.push(v);
        i += inward;
        if t.len() > (0.1 * rate_hz) as usize {
            break;
        }
    }
    let degree = if t.len() >= 6 { 2 } else { 1 };
    let c = polyfit(&t, &f, degree)?;
    let r = root_near(&c, 0.0)?;
    (r.abs() <= max_shift_s).then_some(Edge {
        time_s: crossing_s + r,
    })
}

/// Pinned rest length: L0 linear from `l0_td` at sample 0 to `l0_to` at sample n − 1, and
/// K = F/(L0 − L) where L0 − L ≥ `min_compression` (else `None`). Returns (K, L0).
pub fn pinned(
    force: &[f64],
    leg_length: &[f64],
    l0_td: f64,
    l0_to: f64,
    min_compression: f64,
) -> (Vec<Option<f64>>, Vec<f64>) {
    let n = force.len();
    let l0: Vec<f64> = (0..n)
        .map(|j| l0_td + (l0_to - l0_td) * j as f64 / (n.max(2) - 1) as f64)
        .collect();
    let k = (0..n)
        .map(|j| {
            let c = l0[j] - leg_length[j];
            (c >= min_compression && c > 0.0).then(|| force[j] / c)
        })
        .collect();
    (k, l0)
}

/// The linear variable leg spring of one stance: K(τ) = K_td + K′τ, L0(τ) = L0_td + L0′τ, with
/// τ the time since touchdown in units of √(l_init/g); K in m g/l_init, L0 in l_init.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LinearVls {
    /// Stiffness at touchdown, m g/l_init.
    pub stiffness_td_dimless: f64,
    /// Stiffness rate K′, m g/l_init per √(l_init/g).
    pub stiffness_rate_dimless: f64,
    /// Rest length at touchdown, l_init.
    pub rest_length_td_linit: f64,
    /// Rest-length rate L0′, l_init per √(l_init/g).
    pub rest_length_rate_dimless: f64,
    /// RMS residual of F, BW.
    pub residual_bw: f64,
}

impl LinearVls {
    /// Stiffness at τ.
    pub fn stiffness(&self, tau: f64) -> f64 {
        self.stiffness_td_dimless + self.stiffness_rate_dimless * tau
    }
    /// Rest length at τ.
    pub fn rest_length(&self, tau: f64) -> f64 {
        self.rest_length_td_linit + self.rest_length_rate_dimless * tau
    }
}

/// Fits the linear VLS to (τ, L, F) by Levenberg–Marquardt from the pinned rest length's line
/// (`l0_td`, `l0_to` at the first and last τ). `None` when the fit does not converge to a
/// positive stiffness.
pub fn fit_linear_vls(
    tau: &[f64],
    leg_length: &[f64],
    force: &[f64],
    l0_td: f64,
    l0_to: f64,
) -> Option<LinearVls> {
    use nalgebra::{Matrix4, Vector4};
    let n = tau.len();
    let span = tau.last().copied()? - tau.first().copied()?;
    if n < 4 || span <= 0.0 {
        return None;
    }
    // Start: L0 on the pinned line, K constant = the least-squares F/(L0 − L).
    let (c, d) = (l0_td, (l0_to - l0_td) / span);
    let u: Vec<f64> = (0..n).map(|j| c + d * tau[j] - leg_length[j]).collect();
    let uu: f64 = u.iter().map(|x| x * x).sum();
    let uf: f64 = u.iter().zip(force).map(|(a, b)| a * b).sum();
    if uu <= 0.0 {
        return None;
    }
    let mut p = Vector4::new(uf / uu, 0.0, c, d);
    let cost = |p: &Vector4<f64>| -> f64 {
        (0..n)
            .map(|j| {
                let r = (p[0] + p[1] * tau[j]) * (p[2] + p[3] * tau[j] - leg_length[j]) - force[j];
                r * r
            })
            .sum()
    };
    let mut mu = 1e-3;
    let mut current = cost(&p);
    for _ in 0..200 {
        let mut jtj = Matrix4::<f64>::zeros();
        let mut jtr = Vector4::<f64>::zeros();
        for j in 0..n {
            let k = p[0] + p[1] * tau[j];
            let u = p[2] + p[3] * tau[j] - leg_length[j];
            let r = k * u - force[j];
            let g = Vector4::new(u, tau[j] * u, k, tau[j] * k);
            jtj += g * g.transpose();
            jtr += g * r;
        }
        let mut damped = jtj;
        for i in 0..4 {
            damped[(i, i)] += mu * jtj[(i, i)].max(1e-12);
        }
        let Some(step) = damped.lu().solve(&(-jtr)) else {
            break;
        };
        let trial = p + step;
        let c = cost(&trial);
        if c < current {
            let done = (current - c) <= 1e-15 * current.max(1e-300);
            p = trial;
            current = c;
            mu = (mu * 0.3).max(1e-12);
            if done {
                break;
            }
        } else {
            mu *= 10.0;
            if mu > 1e12 {
                break;
            }
        }
    }
    let fit = LinearVls {
        stiffness_td_dimless: p[0],
        stiffness_rate_dimless: p[1],
        rest_length_td_linit: p[2],
        rest_length_rate_dimless: p[3],
        residual_bw: (current / n as f64).sqrt(),
    };
    let positive = fit.stiffness(tau[0]) > 0.0 && fit.stiffness(tau[n - 1]) > 0.0;
    (positive && p.iter().all(|v| v.is_finite())).then_some(fit)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stance with closed-form K(τ), L0(τ) and L(τ): F = K (L0 − L) exactly.
    fn stance(k: impl Fn(f64) -> f64, l0: impl Fn(f64) -> f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let tc = 1.0;
        let tau: Vec<f64> = (0..100).map(|j| tc * j as f64 / 99.0).collect();
        // Leg length dips by 0.08 and returns: L = L0 at both ends, so F = 0 there.
        let leg: Vec<f64> = tau
            .iter()
            .map(|&t| l0(t) - 0.08 * (std::f64::consts::PI * t / tc).sin())
            .collect();
        let f = tau
            .iter()
            .zip(&leg)
            .map(|(&t, &l)| k(t) * (l0(t) - l))
            .collect();
        (tau, leg, f)
    }

    #[test]
    fn pinned_recovers_a_linear_rest_length_and_any_stiffness() {
        let l0 = |t: f64| 0.95 + 0.03 * t;
        for k in [
            Box::new(|_: f64| 25.0) as Box<dyn Fn(f64) -> f64>,
            Box::new(|t: f64| 30.0 - 10.0 * t),
            Box::new(|t: f64| 15.0 + 20.0 * (-((t - 0.5) / 0.2).powi(2)).exp()),
        ] {
            let (tau, leg, f) = stance(&k, l0);
            let (kk, ll0) = pinned(&f, &leg, l0(0.0), l0(1.0), 1e-3);
            for j in 0..100 {
                assert!((ll0[j] - l0(tau[j])).abs() < 1e-12);
                if let Some(v) = kk[j] {
                    assert!((v - k(tau[j])).abs() < 1e-9 * k(tau[j]), "{j}: {v}");
                }
            }
            // Only the samples with compression below 1e-3 are masked: the very ends.
            let masked = kk.iter().filter(|v| v.is_none()).count();
            assert!((2..=4).contains(&masked), "{masked}");
        }
    }

    #[test]
    fn linear_vls_is_exact_for_linear_truth() {
        let (k, l0) = (|t: f64| 30.0 - 10.0 * t, |t: f64| 0.95 + 0.03 * t);
        let (tau, leg, f) = stance(k, l0);
        // Started from a deliberately wrong line for L0.
        let fit = fit_linear_vls(&tau, &leg, &f, 0.94, 0.99).unwrap();
        assert!((fit.stiffness_td_dimless - 30.0).abs() < 1e-6, "{fit:?}");
        assert!((fit.stiffness_rate_dimless + 10.0).abs() < 1e-6, "{fit:?}");
        assert!((fit.rest_length_td_linit - 0.95).abs() < 1e-8, "{fit:?}");
        assert!(
            (fit.rest_length_rate_dimless - 0.03).abs() < 1e-8,
            "{fit:?}"
        );
        assert!(fit.residual_bw < 1e-9);
    }

    #[test]
    fn edges_extrapolate_to_the_force_zero() {
        // F = 5000 (t − 0.1003)(0.3 − t) N: zero at 100.3 ms and 300 ms; threshold 7 N.
        let rate = 1000.0;
        let f: Vec<f64> = (0..400)
            .map(|i| {
                let t = i as f64 / rate;
                (5000.0 * 1e3 * (t - 0.1003) * (0.3 - t)).max(0.0)
            })
            .collect();
        let first = f.iter().position(|&v| v >= 7.0).unwrap();
        let last = f.iter().rposition(|&v| v >= 7.0).unwrap();
        let peak = f.iter().cloned().fold(0.0, f64::max);
        let fit = EdgeFit {
            peak_n: peak,
            fraction: 0.25,
            rate_hz: rate,
            max_shift_s: 0.01,
        };
        let td = extrapolate_edge(&f, first, 1, first as f64 / rate, &fit).unwrap();
        let to = extrapolate_edge(&f, last, -1, last as f64 / rate, &fit).unwrap();
        assert!((td.time_s - 0.1003).abs() < 1e-9, "{td:?}");
        assert!((to.time_s - 0.3).abs() < 1e-9, "{to:?}");
    }

    #[test]
    fn polyfit_and_roots_by_hand() {
        let x = [0.0, 1.0, 2.0, 3.0];
        let y: Vec<f64> = x.iter().map(|v| 2.0 - 3.0 * v + 0.5 * v * v).collect();
        let c = polyfit(&x, &y, 2).unwrap();
        assert!(
            (c[0] - 2.0).abs() < 1e-12 && (c[1] + 3.0).abs() < 1e-12 && (c[2] - 0.5).abs() < 1e-12
        );
        // Roots of 0.5x² − 3x + 2: 3 ± √5.
        assert!((root_near(&c, 0.0).unwrap() - (3.0 - 5f64.sqrt())).abs() < 1e-12);
        assert!((root_near(&c, 6.0).unwrap() - (3.0 + 5f64.sqrt())).abs() < 1e-12);
    }
}
