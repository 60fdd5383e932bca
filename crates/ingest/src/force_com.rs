//! A vertical centre of mass that agrees with the force (docs/method.md §2b; Maus, Seyfarth &
//! Grimmer 2011). The plate gives the CoM acceleration exactly, a = F/m − g; what it lacks are
//! the integration constants. They are fitted per trial by one least-squares problem:
//!
//! * unknowns: the CoM height z_k and velocity v_k at the start of every loaded phase k, and
//!   s = 1/m (so the body weight g/s is fitted too); quiet standing is not integrated: the
//!   first phase starts where the opening quiet window ends, the last ends where the closing
//!   one starts, both at rest at the standing level;
//! * across each loaded phase and the flight after it the motion is known exactly (double
//!   integral of the force in stance, ballistic in flight, velocity continuous): two equations
//!   per flight, weighted by what the force noise leaves uncertain;
//! * the absolute level and the slowest drifts come from an anchor: the marker CoM at the start
//!   of each contact (mean over 10 ms: the same posture every hop, so the marker model's error
//!   there is about constant and goes into the level only), or, without markers, quiet standing
//!   at a given height with zero velocity plus "touchdown heights of successive hops are about
//!   equal".

use crate::Vec3;
use nalgebra::{DMatrix, DVector};

/// Where the force-integrated CoM takes its level from.
pub enum Anchor<'a> {
    /// The marker CoM height per force sample (m; `None` in gaps), trusted to `sd_m`; the body
    /// is at rest (v = 0) over quiet standing `[quiet_start, quiet_end)`.
    Markers {
        /// Marker CoM height per force sample.
        z_m: &'a [Option<f64>],
        /// Its SD for the fit, m.
        sd_m: f64,
        /// First quiet-standing sample.
        quiet_start: usize,
        /// One past the last.
        quiet_end: usize,
        /// Quiet standing at the end of the recording, `[start, end)`, if any: at rest too, and
        /// in the opening's posture (so at the markers' level there).
        closing: Option<(usize, usize)>,
    },
    /// Quiet standing over samples `[start, end)` at `height_m`, velocity zero.
    Standing {
        /// First quiet sample.
        start: usize,
        /// One past the last.
        end: usize,
        /// CoM height over the CoP while standing (l_init), m.
        height_m: f64,
        /// Quiet standing at the end of the recording, at the same height and at rest.
        closing: Option<(usize, usize)>,
    },
}

/// The fitted vertical CoM.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceCom {
    /// CoM height per force sample, m.
    pub z_m: Vec<f64>,
    /// Body weight g/s from the fit, N.
    pub body_weight_n: f64,
    /// Loaded phases used (contacts).
    pub phases: usize,
}

/// Loaded phases `[a, b)`: runs with Fz ≥ `threshold_n`, widened while Fz stays above
/// `edge_n` (at most 15 ms each side) and then by one unloaded sample each side, separated by
/// unloaded runs of at least 40 ms.
pub fn loaded_phases(
    fz: &[f64],
    rate_hz: f64,
    threshold_n: f64,
    edge_n: f64,
) -> Vec<(usize, usize)> {
    let min_flight = (0.040 * rate_hz).ceil() as usize;
    let widen = (0.015 * rate_hz).ceil() as usize;
    let mut runs: Vec<(usize, usize)> = Vec::new();
    let mut i = 0;
    let n = fz.len();
    while i < n {
        if fz[i] >= threshold_n {
            let a = i;
            while i < n && fz[i] >= threshold_n {
                i += 1;
            }
            match runs.last_mut() {
                // A short dip below the threshold is not a flight.
                Some(last) if a - last.1 < min_flight => last.1 = i,
                _ => runs.push((a, i)),
            }
        } else {
            i += 1;
        }
    }
    for k in 0..runs.len() {
        let lo = if k == 0 { 0 } else { runs[k - 1].1 };
        let (mut a, mut b) = runs[k];
        let hi = runs.get(k + 1).map_or(n, |r| r.0);
        while a > lo && runs[k].0 - a < widen && fz[a - 1] > edge_n {
            a -= 1;
        }
        while b < hi && b - runs[k].1 < widen && fz[b] > edge_n {
            b += 1;
        }
        // One unloaded sample each side, so that the trapezoid covers the force's rise from
        // and fall to zero between samples.
        runs[k] = (a.saturating_sub(1).max(lo), (b + 1).min(hi));
    }
    runs
}

/// One linear equation over the unknowns: Σ coef·x = rhs, with its SD.
struct Row {
    coef: Vec<(usize, f64)>,
    rhs: f64,
    sd: f64,
}

/// Fits the vertical CoM (module doc). `fz_n` is the zeroed vertical force, `noise_n` its SD in
/// flight, `bw_n` a first body weight (from quiet standing). `None` when there is no loaded
/// phase or the problem is singular.
///
/// Steps: the loaded phases → their standing ends → the force's integrals per phase → the rows
/// (continuity across flights, the anchor's levels, a prior on the scale) → the least-squares
/// unknowns → the trajectory.
pub fn vertical_com(
    fz_n: &[f64],
    rate_hz: f64,
    g: f64,
    bw_n: f64,
    noise_n: f64,
    anchor: &Anchor,
) -> Option<ForceCom> {
    let noise = noise_n.max(0.5);
    let mut phases = loaded_phases(fz_n, rate_hz, (5.0 * noise).max(10.0), 1.5 * noise);
    if phases.is_empty() || !(bw_n > 0.0) {
        return None;
    }
    let (stand_open, stand_close) = standing_ends(&mut phases, anchor);
    let dt = 1.0 / rate_hz;
    let (q, p) = integrals(
        fz_n,
        &phases,
        stand_open.is_some(),
        stand_close.is_some(),
        dt,
    );
    let fit = PhaseFit {
        n: fz_n.len(),
        phases,
        stand_open,
        stand_close,
        q,
        p,
        dt,
        g,
    };
    let s0 = g / bw_n;
    let mut rows = fit.continuity_rows(noise * s0);
    rows.extend(fit.anchor_rows(anchor, rate_hz)?);
    // A weak prior on s (5 %): the data decide, the prior only keeps the problem regular.
    rows.push(Row {
        coef: vec![(fit.s_index(), 1.0)],
        rhs: s0,
        sd: 0.05 * s0,
    });
    let x = least_squares(&rows, fit.s_index(), s0)?;
    Some(ForceCom {
        z_m: fit.trajectory(&x),
        body_weight_n: g / x[fit.s_index()],
        phases: fit.phases.len(),
    })
}

/// A phase cut at a quiet-standing window: the phase's own end it replaced, and the window.
type StandingEnd = Option<(usize, (usize, usize))>;

/// Quiet standing is rest, not an integral: integrated over seconds of standing, the force
/// noise walks the velocity by millimetres per second, which "at rest" cannot absorb (it bent
/// the standing CoM into a parabola and the launch flight by up to 13 mm). So the first phase's
/// integral starts at the end of the opening quiet window, and the last phase's ends at the
/// start of the closing one; the standing between is at rest at the level its anchor gives.
/// Cuts `phases` so and returns the opening and closing cuts.
fn standing_ends(phases: &mut [(usize, usize)], anchor: &Anchor) -> (StandingEnd, StandingEnd) {
    let (opening, closing) = match anchor {
        Anchor::Markers {
            quiet_start,
            quiet_end,
            closing,
            ..
        } => ((*quiet_start, *quiet_end), *closing),
        Anchor::Standing {
            start,
            end,
            closing,
            ..
        } => ((*start, *end), *closing),
    };
    let within = |(qs, qe): (usize, usize), (a, b): (usize, usize)| a <= qs && qe <= b && qs < qe;
    let stand_open = within(opening, phases[0]).then(|| {
        let a0 = phases[0].0;
        phases[0].0 = opening.1 - 1;
        (a0, opening)
    });
    let last = phases.len() - 1;
    let stand_close = closing
        .filter(|&w| (last > 0 || stand_open.is_none()) && within(w, phases[last]))
        .filter(|&(cs, _)| cs > phases[last].0 + 1)
        .map(|w| {
            let b0 = phases[last].1;
            phases[last].1 = w.0 + 1;
            (b0, w)
        });
    (stand_open, stand_close)
}

/// Per phase: cumulative single (`q`) and double (`p`) integrals of F from the phase start.
/// The single integral uses the 4-point rule dt/24·(−F₋₁ + 13F₀ + 13F₁ − F₂) inside the phase
/// (the trapezoid misses 1e-5 of a half-sine stance impulse at 1 kHz, which adds up over a
/// trial) and the trapezoid at its ends; the double integral the trapezoid on that.
///
/// The first and last intervals hold the touchdown and the takeoff: the force is zero on one
/// side of the event and rises (falls) linearly on the other, so the trapezoid across the kink
/// would overestimate each impulse by up to F′·dt²/8, the same way every hop. There the loaded
/// part of the interval is found by extending the next interval's line to zero. A phase cut at
/// quiet standing (`cut_open`, `cut_close`) has no touchdown or takeoff there.
fn integrals(
    fz_n: &[f64],
    phases: &[(usize, usize)],
    cut_open: bool,
    cut_close: bool,
    dt: f64,
) -> (Vec<f64>, Vec<f64>) {
    let n = fz_n.len();
    let last = phases.len() - 1;
    let mut q = vec![0.0; n];
    let mut p = vec![0.0; n];
    let kink = |edge: f64, inner: f64| -> Option<f64> {
        // Samples from the edge, away from the inner one, to where their line reaches zero.
        let beyond = -base::numeric::crossing_fraction(edge, inner, 0.0);
        (edge > 0.0 && inner > edge).then(|| 0.5 * edge * beyond.min(1.0))
    };
    for (k, &(a, b)) in phases.iter().enumerate() {
        let touchdown = a > 0 && !(k == 0 && cut_open);
        let takeoff = b < n && !(k == last && cut_close);
        for i in a + 1..b {
            let step = if i >= a + 2 && i + 1 < b {
                (-fz_n[i - 2] + 13.0 * fz_n[i - 1] + 13.0 * fz_n[i] - fz_n[i + 1]) / 24.0
            } else if i == a + 1 && i + 1 < b && touchdown {
                kink(fz_n[i], fz_n[i + 1]).unwrap_or(0.5 * (fz_n[i - 1] + fz_n[i]))
            } else if i + 1 == b && i >= a + 2 && takeoff {
                kink(fz_n[i - 1], fz_n[i - 2]).unwrap_or(0.5 * (fz_n[i - 1] + fz_n[i]))
            } else {
                0.5 * (fz_n[i - 1] + fz_n[i])
            };
            q[i] = q[i - 1] + step * dt;
            p[i] = p[i - 1] + 0.5 * (q[i - 1] + q[i]) * dt;
        }
    }
    (q, p)
}

/// The fit's phases and integrals. Unknowns: z and v at each phase's start (`2k`, `2k + 1`)
/// and the scale s = g/BW of the force (last).
struct PhaseFit {
    n: usize,
    phases: Vec<(usize, usize)>,
    stand_open: StandingEnd,
    stand_close: StandingEnd,
    q: Vec<f64>,
    p: Vec<f64>,
    dt: f64,
    g: f64,
}

impl PhaseFit {
    /// The index of the unknown s.
    fn s_index(&self) -> usize {
        2 * self.phases.len()
    }

    /// Continuity across each phase and the flight after it, each row's SD what the force's
    /// noise (`sigma_a`, as an acceleration) gives over the phase.
    fn continuity_rows(&self, sigma_a: f64) -> Vec<Row> {
        let (dt, g, s_index) = (self.dt, self.g, self.s_index());
        let mut rows = Vec::new();
        for k in 0..self.phases.len().saturating_sub(1) {
            let (a, b) = self.phases[k];
            let next = self.phases[k + 1].0;
            let t = (b - 1 - a) as f64 * dt;
            let tf = (next - (b - 1)) as f64 * dt;
            let d = t + tf;
            let (qe, pe) = (self.q[b - 1], self.p[b - 1]);
            let sd_z = sigma_a * dt.sqrt() * t.powf(1.5) / 3f64.sqrt() + 1e-5;
            let sd_v = sigma_a * (t * dt).sqrt() + 1e-5;
            rows.push(Row {
                coef: vec![
                    (2 * (k + 1), 1.0),
                    (2 * k, -1.0),
                    (2 * k + 1, -d),
                    (s_index, -(pe + qe * tf)),
                ],
                rhs: -0.5 * g * d * d,
                sd: sd_z,
            });
            rows.push(Row {
                coef: vec![(2 * (k + 1) + 1, 1.0), (2 * k + 1, -1.0), (s_index, -qe)],
                rhs: -g * d,
                sd: sd_v,
            });
        }
        rows
    }

    /// z at sample i of phase k, as a row over the unknowns: (coefficients, the gravity term
    /// to add to the right-hand side).
    fn z_row(&self, k: usize, i: usize) -> (Vec<(usize, f64)>, f64) {
        let tau = (i - self.phases[k].0) as f64 * self.dt;
        (
            vec![(2 * k, 1.0), (2 * k + 1, tau), (self.s_index(), self.p[i])],
            0.5 * self.g * tau * tau,
        )
    }

    /// At rest: v = 0 at sample i of phase k.
    fn rest_row(&self, k: usize, i: usize) -> Row {
        let tau = (i - self.phases[k].0) as f64 * self.dt;
        Row {
            coef: vec![(2 * k + 1, 1.0), (self.s_index(), self.q[i])],
            rhs: self.g * tau,
            sd: 1e-4,
        }
    }

    /// The mean of z over samples `idx` of phase k equals the mean marker height there.
    fn mean_marker_row(&self, k: usize, idx: &[usize], z_m: &[Option<f64>], sd: f64) -> Row {
        let w = 1.0 / idx.len() as f64;
        let mut coef = vec![(2 * k, 1.0), (2 * k + 1, 0.0), (self.s_index(), 0.0)];
        let mut rhs = 0.0;
        for &i in idx {
            let (c, gravity) = self.z_row(k, i);
            for (j, (_, v)) in c.iter().enumerate().skip(1) {
                coef[j].1 += w * v;
            }
            rhs += w * (z_m[i].unwrap_or(0.0) + gravity);
        }
        Row { coef, rhs, sd }
    }

    /// z at sample i of phase k equals `height`, to `sd`.
    fn height_row(&self, k: usize, i: usize, height: f64, sd: f64) -> Row {
        let (coef, gravity) = self.z_row(k, i);
        Row {
            coef,
            rhs: height + gravity,
            sd,
        }
    }

    /// The standing ends of the integral ([`standing_ends`]): at rest, at `level(window)`.
    fn standing_rows(&self, level: &dyn Fn((usize, usize)) -> Option<f64>, sd: f64) -> Vec<Row> {
        let last = self.phases.len() - 1;
        let mut out = Vec::new();
        let ends = self
            .stand_open
            .map(|(_, w)| (0, self.phases[0].0, w))
            .into_iter()
            .chain(
                self.stand_close
                    .map(|(_, w)| (last, self.phases[last].1 - 1, w)),
            );
        for (k, i, w) in ends {
            out.push(self.rest_row(k, i));
            if let Some(h) = level(w) {
                out.push(self.height_row(k, i, h, sd));
            }
        }
        out
    }

    /// What fixes the level: the markers (standing and each touchdown), or quiet standing at
    /// l_init with steady hopping (`None` when standing has no window to hold it).
    fn anchor_rows(&self, anchor: &Anchor, rate_hz: f64) -> Option<Vec<Row>> {
        let k_count = self.phases.len();
        let ten_ms = ((0.010 * rate_hz).round() as usize).max(1);
        let mut rows = Vec::new();
        match anchor {
            Anchor::Markers { z_m, sd_m, .. } => {
                let has_marker = |i: &usize| matches!(z_m.get(*i), Some(Some(_)));
                // Quiet standing, opening and closing: at rest, and at the markers' mean
                // standing level (one row each: the standing posture's marker error is its own
                // constant). Without the closing rows, the seconds of standing after the
                // landing integrate the fit's small velocity and weight errors into a drift
                // (0.9 mm over 3 s on an exact simulated trial).
                let level = |(qs, qe): (usize, usize)| {
                    let zs: Vec<f64> = (qs..qe)
                        .step_by(ten_ms)
                        .filter_map(|i| z_m.get(i).copied().flatten())
                        .collect();
                    (!zs.is_empty()).then(|| zs.iter().sum::<f64>() / zs.len() as f64)
                };
                rows.extend(self.standing_rows(&level, *sd_m));
                // One row per contact: the mean over its first 10 ms, where the posture (and
                // so the marker model's error) is about the same every hop; rows spread over
                // the stance would let an error at the hopping frequency bend the fit.
                // Only touchdowns (a contact after a flight): a trial's opening contact starts
                // in another posture (standing), whose marker error differs. With fewer than
                // three contacts, every contact anchors.
                let first = usize::from(k_count >= 3);
                for (k, &(a, b)) in self.phases.iter().enumerate().skip(first) {
                    let idx: Vec<usize> = (a..b.min(a + ten_ms)).filter(has_marker).collect();
                    if !idx.is_empty() {
                        rows.push(self.mean_marker_row(k, &idx, z_m, *sd_m));
                    }
                }
            }
            Anchor::Standing { height_m, .. } => {
                // Without markers the quiet standing is the only level: the first phase holds it.
                self.stand_open?;
                rows.extend(self.standing_rows(&|_| Some(*height_m), 1e-4));
                // Steady hopping: successive touchdown heights about equal.
                for j in 1..k_count.saturating_sub(1) {
                    rows.push(Row {
                        coef: vec![(2 * (j + 1), 1.0), (2 * j, -1.0)],
                        rhs: 0.0,
                        sd: 0.005,
                    });
                }
            }
        }
        Some(rows)
    }

    /// The trajectory of unknowns `x`: the integral in stance, ballistic in flight (from the
    /// phase before, or back from the first phase), at rest where standing was cut off.
    fn trajectory(&self, x: &[f64]) -> Vec<f64> {
        let (n, dt, g) = (self.n, self.dt, self.g);
        let last = self.phases.len() - 1;
        let s = x[self.s_index()];
        let mut z_m = vec![0.0; n];
        for (k, &(a, b)) in self.phases.iter().enumerate() {
            let (z0, v0) = (x[2 * k], x[2 * k + 1]);
            for (i, z) in z_m.iter_mut().enumerate().take(b).skip(a) {
                let tau = (i - a) as f64 * dt;
                *z = z0 + v0 * tau + s * self.p[i] - 0.5 * g * tau * tau;
            }
            let t = (b - 1 - a) as f64 * dt;
            let (ze, ve) = (z_m[b - 1], v0 + s * self.q[b - 1] - g * t);
            let flight_end = self.phases.get(k + 1).map_or(n, |r| r.0);
            for (j, z) in z_m.iter_mut().enumerate().take(flight_end).skip(b) {
                *z = if k == last && self.stand_close.is_some() {
                    // Standing after the landing, at rest.
                    ze
                } else {
                    let tf = (j - (b - 1)) as f64 * dt;
                    ze + ve * tf - 0.5 * g * tf * tf
                };
            }
            if k == 0 {
                for (j, z) in z_m.iter_mut().enumerate().take(a) {
                    *z = if self.stand_open.is_some() {
                        // Standing before the integral starts, at rest.
                        z0
                    } else {
                        let tf = (j as f64 - a as f64) * dt;
                        z0 + v0 * tf - 0.5 * g * tf * tf
                    };
                }
            }
        }
        z_m
    }
}

/// The least-squares unknowns of `rows` (normal equations, each row scaled by 1/sd; unknowns
/// scaled: z, v ~ 1, the last, s, ~ `s0`); `None` when singular or not finite.
fn least_squares(rows: &[Row], s_index: usize, s0: f64) -> Option<Vec<f64>> {
    let m = s_index + 1;
    let scale = |j: usize| if j == s_index { s0 } else { 1.0 };
    let mut ata = DMatrix::<f64>::zeros(m, m);
    let mut atb = DVector::<f64>::zeros(m);
    for r in rows {
        let w = 1.0 / (r.sd * r.sd);
        for &(i, ci) in &r.coef {
            atb[i] += w * ci * scale(i) * r.rhs;
            for &(j, cj) in &r.coef {
                ata[(i, j)] += w * ci * scale(i) * cj * scale(j);
            }
        }
    }
    let x = ata.cholesky()?.solve(&atb);
    let x: Vec<f64> = (0..m).map(|j| x[j] * scale(j)).collect();
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Replaces the height of `com` by `z` where `com` exists; where it does not, the CoP's
/// horizontal position stands in when `cop` is given (a force-only trial), else it stays a gap.
pub fn with_height(
    com: &[Option<Vec3>],
    z: &[f64],
    cop: Option<&[Option<Vec3>]>,
) -> Vec<Option<Vec3>> {
    (0..z.len())
        .map(|i| {
            let over_cop = cop.and_then(|c| c.get(i).copied().flatten());
            match (com.get(i).copied().flatten(), over_cop) {
                (Some(c), _) => Some([c[0], c[1], z[i]]),
                (None, Some(p)) => Some([p[0], p[1], z[i]]),
                _ => None,
            }
        })
        .collect()
}

#[cfg(test)]
#[allow(clippy::disallowed_macros)] // measurements printed by tests
mod tests {
    use super::*;

    /// Hopping with a known CoM: 1.5 s standing at 1 m, a push-off, then 20 cycles of a
    /// half-sine stance (0.3 s) and a 0.2 s flight. The force is analytic and sampled at `rate`;
    /// the CoM is integrated from it on a 100× finer grid.
    fn hopping(rate: f64, g: f64, m: f64) -> (Vec<f64>, Vec<f64>) {
        use std::f64::consts::PI;
        let (tc, tf, push) = (0.3, 0.2, 0.25);
        let c = g * (tc + tf) * PI / (2.0 * tc); // impulse per stance = m g (tc + tf)
        let a = (g * tf / 2.0 + g * push / 2.0) * PI * m / (2.0 * push);
        let stand = 1.5;
        let total = stand + push + tf + 20.0 * (tc + tf);
        let force = |t: f64| -> f64 {
            if t < stand {
                return m * g;
            }
            let t = t - stand;
            if t < push {
                return m * g * (1.0 - t / push) + a * (PI * t / push).sin();
            }
            let t = t - push - tf;
            if t < 0.0 {
                return 0.0;
            }
            let u = t % (tc + tf);
            if u < tc {
                m * c * (PI * u / tc).sin()
            } else {
                0.0
            }
        };
        let n = (total * rate) as usize;
        let fine = 100;
        let h = 1.0 / (rate * fine as f64);
        let (mut z, mut v) = (1.0, 0.0);
        let (mut zs, mut fs) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for i in 0..n {
            zs.push(z);
            let t0 = i as f64 / rate;
            fs.push(force(t0));
            for k in 0..fine {
                let t = t0 + k as f64 * h;
                // Midpoint step of z'' = F/m − g.
                let a1 = force(t) / m - g;
                let a2 = force(t + h) / m - g;
                z += v * h + (2.0 * a1 + a2) / 6.0 * h * h;
                v += 0.5 * (a1 + a2) * h;
            }
        }
        (zs, fs)
    }

    #[test]
    fn the_force_integral_recovers_a_known_com_from_markers_with_errors() {
        let (rate, g, m) = (1000.0, 9.81, 70.0);
        let (z, f) = hopping(rate, g, m);
        // Markers: the truth plus a 1 cm error at the hopping frequency (2 Hz) and a 3 mm offset.
        let zm: Vec<Option<f64>> = z
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let t = i as f64 / rate;
                Some(v + 0.003 + 0.01 * (2.0 * std::f64::consts::PI * 2.0 * t).sin())
            })
            .collect();
        let fit = vertical_com(
            &f,
            rate,
            g,
            m * g * 1.002,
            0.5,
            &Anchor::Markers {
                z_m: &zm,
                sd_m: 0.005,
                quiet_start: 200,
                quiet_end: 1200,
                closing: None,
            },
        )
        .unwrap();
        assert!(
            (fit.body_weight_n - m * g).abs() < 0.05,
            "{}",
            fit.body_weight_n
        );
        // What the leg spring needs: the CoM's displacement within each contact, from its
        // start, exact to 0.1 mm although the markers err by 1 cm at the hopping frequency;
        // the absolute level within the markers' error.
        let phases = loaded_phases(&f, rate, 10.0, 0.75);
        let mut worst: f64 = 0.0;
        for &(a, b) in &phases[1..] {
            for i in a..b {
                let e = (fit.z_m[i] - fit.z_m[a]) - (z[i] - z[a]);
                worst = worst.max(e.abs());
            }
            let e_end = (fit.z_m[b - 1] - fit.z_m[a]) - (z[b - 1] - z[a]);
            eprintln!(
                "phase {a}-{b}: end error {e_end:.2e}, bw {}",
                fit.body_weight_n
            );
        }
        assert!(worst < 1e-4, "worst displacement error {worst} m");
        let level = z
            .iter()
            .zip(&fit.z_m)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(level < 0.01, "level {level} m");
    }

    #[test]
    fn standing_anchors_a_force_only_com() {
        let (rate, g, m) = (1000.0, 9.81, 70.0);
        let (z, f) = hopping(rate, g, m);
        let fit = vertical_com(
            &f,
            rate,
            g,
            m * g,
            0.5,
            &Anchor::Standing {
                start: 200,
                end: 1200,
                height_m: 1.0,
                closing: None,
            },
        )
        .unwrap();
        let worst = z
            .iter()
            .zip(&fit.z_m)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-3, "worst {worst} m");
    }

    #[test]
    fn phases_split_at_flights_only() {
        let mut f = vec![700.0; 100];
        f.extend(vec![0.0; 60]);
        f.extend(vec![700.0; 100]);
        f.extend(vec![0.0; 10]); // 10 ms dip: not a flight
        f.extend(vec![700.0; 100]);
        assert_eq!(
            loaded_phases(&f, 1000.0, 20.0, 3.0),
            vec![(0, 101), (159, 370)]
        );
    }
}
