//! The variable-leg-spring (VLS) hopper of Riese (2013), ch. 2–3, in dimensionless form.
//!
//! Stance (τ from touchdown, lengths in units of l_TD, time in √(l_TD/g)):
//! `Y'' = K(τ, Y')·(L0(τ) − Y) − D·Y' − 1`, flight `Y'' = −1`. Touchdown at `Y = 1`,
//! takeoff when `Y` reaches `L0(τ)`; parameters reset at apex. The apex return map
//! `Y0,i+1 = f(Y0,i)` (eq. 2.9–2.11) gives periodic solutions (fixed points), their stability
//! `λ = f'(Y*)`, robustness (bisection on the effective basin, §2.2), cost of movement C
//! (eq. 2.23) and work ratio η (eq. 2.25).

use crate::ode::{integrate, State, Step, Stop, Tolerances};
use serde::Serialize;
use std::ops::ControlFlow;

/// How stiffness and rest length evolve during stance (dimensionless).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Profile {
    /// `K(τ) = K + K'τ`, `L0(τ) = 1 + L0'τ` (eq. 2.2).
    Linear {
        /// K at touchdown.
        stiffness: f64,
        /// K'.
        stiffness_rate: f64,
        /// L0'.
        rest_length_rate: f64,
    },
    /// `K(τ) = K·(1 + a·exp(−((τ − τc)/w)²))`, `L0(τ) = 1 + L0'τ`; a < 0 gives a mid-stance dip.
    Bell {
        /// K far from the bell.
        stiffness: f64,
        /// Relative height a of the bell (negative: a dip).
        gain: f64,
        /// Centre τc.
        centre: f64,
        /// Width w.
        width: f64,
        /// L0'.
        rest_length_rate: f64,
    },
    /// Velocity-dependent stiffness (thesis ch. 3), `L0(τ) = 1 + L0'τ`:
    /// with flight control `K(Y') = K_Apex + K_Y'·Y'` (eq. 3.1b), without
    /// `K(Y') = K_TD + K_Y'·(Y' − Y'_TD)` (eq. 3.1a).
    VelocityDependent {
        /// K_Apex (with flight control) or K_TD (without).
        stiffness: f64,
        /// K_Y'.
        stiffness_velocity: f64,
        /// L0'.
        rest_length_rate: f64,
        /// Whether stiffness also varies in flight (eq. 3.1b) or is reset at apex (eq. 3.1a).
        flight_control: FlightControl,
    },
}

/// Flight control of the velocity-dependent stiffness (thesis §3.1.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FlightControl {
    /// Stiffness follows the velocity throughout the cycle: touchdown stiffness grows with hop
    /// height, `K_TD,FC = K_Apex + K_Y'·Y'_TD` (eq. 3.1b, 3.2).
    With,
    /// Stiffness is reset at apex and varies only in stance from K_TD (eq. 3.1a).
    Without,
}

/// The bell `exp(−((τ − τc)/w)²)` and its τ-derivative.
fn bump(tau: f64, centre: f64, width: f64) -> (f64, f64) {
    let z = (tau - centre) / width;
    let b = (-z * z).exp();
    (b, b * (-2.0 * z / width))
}

impl Profile {
    /// The profile in force for a stance with touchdown velocity `v_td`: eq. 3.1a is eq. 3.1b
    /// with `K_Apex = K_TD − K_Y'·Y'_TD`; every other profile is unchanged.
    pub fn at_touchdown(self, v_td: f64) -> Profile {
        match self {
            Profile::VelocityDependent {
                stiffness,
                stiffness_velocity,
                rest_length_rate,
                flight_control: FlightControl::Without,
            } => Profile::VelocityDependent {
                stiffness: stiffness - stiffness_velocity * v_td,
                stiffness_velocity,
                rest_length_rate,
                flight_control: FlightControl::With,
            },
            p => p,
        }
    }

    /// Stiffness K at time τ and velocity Y'.
    pub fn stiffness(&self, tau: f64, v: f64) -> f64 {
        match *self {
            Profile::Linear {
                stiffness,
                stiffness_rate,
                ..
            } => stiffness + stiffness_rate * tau,
            Profile::Bell {
                stiffness,
                gain,
                centre,
                width,
                ..
            } => stiffness * (1.0 + gain * bump(tau, centre, width).0),
            Profile::VelocityDependent {
                stiffness,
                stiffness_velocity,
                ..
            } => stiffness + stiffness_velocity * v,
        }
    }
    /// dK/dτ along the motion at acceleration `a` = Y'' (power of the stiffness change, eq. 2.24d).
    pub fn stiffness_rate(&self, tau: f64, a: f64) -> f64 {
        match *self {
            Profile::Linear { stiffness_rate, .. } => stiffness_rate,
            Profile::Bell {
                stiffness,
                gain,
                centre,
                width,
                ..
            } => stiffness * gain * bump(tau, centre, width).1,
            Profile::VelocityDependent {
                stiffness_velocity, ..
            } => stiffness_velocity * a,
        }
    }
    /// L0'.
    pub fn rest_length_rate(&self) -> f64 {
        match *self {
            Profile::Linear {
                rest_length_rate, ..
            }
            | Profile::Bell {
                rest_length_rate, ..
            }
            | Profile::VelocityDependent {
                rest_length_rate, ..
            } => rest_length_rate,
        }
    }
    /// Rest length L0(τ) = 1 + L0'τ.
    pub fn rest_length(&self, tau: f64) -> f64 {
        1.0 + self.rest_length_rate() * tau
    }
    /// The same profile with another L0'.
    pub fn with_rest_length_rate(mut self, r: f64) -> Self {
        match &mut self {
            Profile::Linear {
                rest_length_rate, ..
            }
            | Profile::Bell {
                rest_length_rate, ..
            }
            | Profile::VelocityDependent {
                rest_length_rate, ..
            } => *rest_length_rate = r,
        }
        self
    }
}

/// The hopper: a stance profile and damping D.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Hopper {
    /// Stiffness and rest-length profile.
    pub profile: Profile,
    /// Dimensionless damping D.
    pub damping: f64,
}

/// One stance from touchdown to takeoff.
#[derive(Debug, Clone)]
pub struct Stance {
    /// Accepted integration steps (dense output) from τ = 0 to takeoff.
    pub steps: Vec<Step>,
    /// Stance duration τ_st.
    pub duration: f64,
    /// State at takeoff (Y, Y').
    pub takeoff: State,
}

impl Stance {
    /// State at stance time τ (dense output).
    pub fn at(&self, tau: f64) -> State {
        let tau = tau.clamp(0.0, self.duration);
        let i = self
            .steps
            .partition_point(|s| s.t1() < tau)
            .min(self.steps.len() - 1);
        self.steps[i].at(tau)
    }
}

impl Hopper {
    /// Stance acceleration Y''.
    pub fn acceleration(&self, tau: f64, y: State) -> f64 {
        let k = self.profile.stiffness(tau, y[1]);
        k * (self.profile.rest_length(tau) - y[0]) - self.damping * y[1] - 1.0
    }

    /// Leg force (dimensionless, in body weights) during stance: `K(L0 − Y) − D Y'`.
    pub fn force(&self, tau: f64, y: State) -> f64 {
        self.acceleration(tau, y) + 1.0
    }

    /// Integrates one stance from touchdown velocity `v_td` (< 0). `None` when the hopper
    /// falls (Y ≤ 0, K ≤ 0 or L0 ≤ 0) or does not take off within τ = 50.
    pub fn stance(&self, v_td: f64, tol: Tolerances) -> Option<Stance> {
        let h = Hopper {
            profile: self.profile.at_touchdown(v_td),
            damping: self.damping,
        };
        h.stance_resolved(v_td, tol)
    }

    fn stance_resolved(&self, v_td: f64, tol: Tolerances) -> Option<Stance> {
        let mut steps = Vec::new();
        let mut failed = false;
        let stop = integrate(
            |t, y| [y[1], self.acceleration(t, y)],
            0.0,
            [1.0, v_td],
            50.0,
            tol,
            |t, y| {
                // Positive while compressed; reaches zero at takeoff. Skip τ = 0 (Y = L0 there).
                if t < 1e-9 {
                    1.0
                } else {
                    self.profile.rest_length(t) - y[0]
                }
            },
            |s| {
                let y = s.at(s.t1());
                steps.push(*s);
                // A fallen hopper stays fallen: stop here rather than integrate to τ = 50.
                if y[0] <= 0.0
                    || self.profile.stiffness(s.t1(), y[1]) <= 0.0
                    || self.profile.rest_length(s.t1()) <= 0.0
                {
                    failed = true;
                    return ControlFlow::Break(());
                }
                ControlFlow::Continue(())
            },
        );
        match stop {
            Stop::Event(t, y) if !failed => Some(Stance {
                steps,
                duration: t,
                takeoff: y,
            }),
            _ => None,
        }
    }

    /// Apex return map: next apex height from `y0` (> 1), or `None` if it falls.
    pub fn apex_map(&self, y0: f64, tol: Tolerances) -> Option<f64> {
        if y0 <= 1.0 {
            return None;
        }
        let s = self.stance(-(2.0 * (y0 - 1.0)).sqrt(), tol)?;
        let [y, v] = s.takeoff;
        if v <= 0.0 {
            return None;
        }
        Some(y + 0.5 * v * v)
    }

    /// A periodic solution by Newton–Raphson on `g(Y0) = Y0 − f(Y0)` from `guess`, to |g| ≤ 1e-9.
    pub fn fixed_point(&self, guess: f64, tol: Tolerances) -> Option<f64> {
        let mut y = guess;
        for _ in 0..60 {
            let g = y - self.apex_map(y, tol)?;
            if g.abs() <= 1e-9 {
                return Some(y);
            }
            let h = 1e-6;
            let dg =
                ((y + h) - self.apex_map(y + h, tol)? - ((y - h) - self.apex_map(y - h, tol)?))
                    / (2.0 * h);
            if dg == 0.0 || !dg.is_finite() {
                return None;
            }
            let mut step = g / dg;
            if step.abs() > 0.2 {
                step = 0.2 * step.signum();
            }
            y -= step;
            if y <= 1.0 {
                y = 1.0 + 1e-4;
            }
        }
        None
    }

    /// Scans apex heights in (1, y_max] (log-spaced) for sign changes of g and refines each with Newton.
    pub fn fixed_points(&self, y_max: f64, tol: Tolerances) -> Vec<f64> {
        self.fixed_points_until(y_max, tol, |_| false)
    }

    /// The scan of [`Hopper::fixed_points`], stopped after the first fixed point (in scan
    /// order) for which `stop` is true; the points found up to there are the same.
    pub fn fixed_points_until(
        &self,
        y_max: f64,
        tol: Tolerances,
        mut stop: impl FnMut(f64) -> bool,
    ) -> Vec<f64> {
        // Log-spaced offsets above 1: fixed points of small hops sit just above Y0 = 1.
        let n = 160;
        let (lo, hi) = (1e-4f64.ln(), (y_max - 1.0).ln());
        let mut out: Vec<f64> = Vec::new();
        let mut prev: Option<(f64, f64)> = None;
        for i in 0..=n {
            let y = 1.0 + (lo + (hi - lo) * i as f64 / n as f64).exp();
            let g = self.apex_map(y, tol).map(|f| y - f);
            if let (Some((yp, gp)), Some(g)) = (prev, g) {
                if gp.signum() != g.signum() {
                    if let Some(r) = self.fixed_point(0.5 * (yp + y), tol) {
                        if out.iter().all(|o| (o - r).abs() > 1e-6) {
                            out.push(r);
                            if stop(r) {
                                return out;
                            }
                        }
                    }
                }
            }
            prev = g.map(|g| (y, g));
        }
        out
    }

    /// Stability eigenvalue λ = f'(Y*) by central differences.
    pub fn eigenvalue(&self, y_star: f64, tol: Tolerances) -> Option<f64> {
        let h = 1e-6;
        Some((self.apex_map(y_star + h, tol)? - self.apex_map(y_star - h, tol)?) / (2.0 * h))
    }

    /// Whether iterating the map from `y0` converges to `y_star` (within 1e-6, 500 hops).
    fn converges(&self, y0: f64, y_star: f64, tol: Tolerances) -> bool {
        let mut y = y0;
        for _ in 0..500 {
            match self.apex_map(y, tol) {
                Some(n) => y = n,
                None => return false,
            }
            if (y - y_star).abs() < 1e-6 {
                return true;
            }
        }
        false
    }

    /// Robustness ΔY = min(Y* − Y_min, Y_max − Y*) of the effective basin, by bisection on
    /// [1, Y*] and [Y*, K] to 1e-9 (thesis §2.2); 0 for an unstable fixed point.
    pub fn robustness(&self, y_star: f64, y_upper: f64, tol: Tolerances) -> f64 {
        let loose = Tolerances {
            rtol: 1e-9,
            atol: 1e-9,
            ..tol
        };
        if !self.converges(y_star + 1e-5, y_star, loose)
            || !self.converges(y_star - 1e-5, y_star, loose)
        {
            return 0.0;
        }
        let bisect = |mut inside: f64, mut outside: f64| {
            while (inside - outside).abs() > 1e-9 {
                let mid = 0.5 * (inside + outside);
                if self.converges(mid, y_star, loose) {
                    inside = mid;
                } else {
                    outside = mid;
                }
            }
            inside
        };
        let lower = if self.converges(1.0 + 1e-9, y_star, loose) {
            1.0
        } else {
            bisect(y_star - 1e-5, 1.0)
        };
        let upper = if self.converges(y_upper, y_star, loose) {
            y_upper
        } else {
            bisect(y_star + 1e-5, y_upper)
        };
        (y_star - lower).min(upper - y_star)
    }

    /// Peak force (BW), cost of movement C (eq. 2.23) and work ratio η (eq. 2.25) of the stance
    /// from apex `y0`, by trapezoidal quadrature on 20 000 points of the dense output.
    pub fn energetics(&self, y0: f64, tol: Tolerances) -> Option<Energetics> {
        let v_td = -(2.0 * (y0 - 1.0)).sqrt();
        let h = Hopper {
            profile: self.profile.at_touchdown(v_td),
            damping: self.damping,
        };
        let s = h.stance_resolved(v_td, tol)?;
        h.energetics_of(&s, y0)
    }

    fn energetics_of(&self, s: &Stance, y0: f64) -> Option<Energetics> {
        let n = 20_000;
        let (mut w_spring, mut w_total, mut peak) = (0.0, 0.0, 0.0f64);
        let mut prev: Option<(f64, f64)> = None;
        for i in 0..=n {
            let tau = s.duration * i as f64 / n as f64;
            let y = s.at(tau);
            let k = self.profile.stiffness(tau, y[1]);
            let x = self.profile.rest_length(tau) - y[0];
            let a = self.acceleration(tau, y);
            let p_spring = (k * x * y[1]).abs();
            let p_other = (self.damping * y[1] * y[1]).abs()
                + (k * x * self.profile.rest_length_rate()).abs()
                + (0.5 * x * x * self.profile.stiffness_rate(tau, a)).abs();
            peak = peak.max(a + 1.0);
            if let Some((ps, pt)) = prev {
                let dt = s.duration / n as f64;
                w_spring += 0.5 * (ps + p_spring) * dt;
                w_total += 0.5 * (pt + p_spring + p_other) * dt;
            }
            prev = Some((p_spring, p_spring + p_other));
        }
        let vt = s.takeoff[1];
        Some(Energetics {
            contact_time: s.duration,
            hop_period: (2.0 * (y0 - 1.0)).sqrt() + s.duration + vt.max(0.0),
            peak_force: peak,
            cost_of_movement: w_total / y0,
            work_ratio: if w_total > 0.0 {
                w_spring / w_total
            } else {
                1.0
            },
        })
    }
}

/// Per-hop mechanics of a periodic solution (dimensionless).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Energetics {
    /// Stance duration τ_st.
    pub contact_time: f64,
    /// Apex-to-apex period τ_hop.
    pub hop_period: f64,
    /// Peak leg force, body weights.
    pub peak_force: f64,
    /// Cost of movement C (eq. 2.23).
    pub cost_of_movement: f64,
    /// Work ratio η (eq. 2.25).
    pub work_ratio: f64,
}

/// Contact time of the constant-stiffness, undamped stance: `(π + 2 arctan(1/(ω v_TD)))/ω`
/// with ω = √K (dimensionless, g = 1).
pub fn slip_contact_time(stiffness: f64, v_td: f64) -> f64 {
    let w = stiffness.sqrt();
    (std::f64::consts::PI + 2.0 * (1.0 / (w * v_td.abs())).atan()) / w
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tol() -> Tolerances {
        Tolerances {
            rtol: 1e-11,
            atol: 1e-11,
            max_step: 1e-2,
        }
    }

    #[test]
    fn constant_stiffness_contact_time_is_exact() {
        let h = Hopper {
            profile: Profile::Linear {
                stiffness: 25.0,
                stiffness_rate: 0.0,
                rest_length_rate: 0.0,
            },
            damping: 0.0,
        };
        let v = -(2.0f64 * 0.2).sqrt();
        let s = h.stance(v, tol()).unwrap();
        let exact = slip_contact_time(25.0, v);
        assert!(
            (s.duration - exact).abs() < 1e-9,
            "{} vs {exact}",
            s.duration
        );
        // Symmetric: leaves at the touchdown speed, apex returns.
        assert!((h.apex_map(1.2, tol()).unwrap() - 1.2).abs() < 1e-9);
    }

    #[test]
    fn slip_energy_is_conserved_to_1e_8() {
        let h = Hopper {
            profile: Profile::Linear {
                stiffness: 30.0,
                stiffness_rate: 0.0,
                rest_length_rate: 0.0,
            },
            damping: 0.0,
        };
        let s = h.stance(-0.6, tol()).unwrap();
        let e0 = 1.0 + 0.5 * 0.36;
        let mut worst: f64 = 0.0;
        for i in 0..=1000 {
            let t = s.duration * i as f64 / 1000.0;
            let y = s.at(t);
            let e = y[0] + 0.5 * y[1] * y[1] + 0.5 * 30.0 * (1.0 - y[0]).powi(2);
            worst = worst.max(((e - e0) / e0).abs());
        }
        assert!(worst < 1e-8, "relative energy drift {worst}");
    }

    #[test]
    fn thesis_fig_2_7_examples() {
        let stable = Hopper {
            profile: Profile::Linear {
                stiffness: 25.0,
                stiffness_rate: -9.6,
                rest_length_rate: 0.022,
            },
            damping: 0.0,
        };
        let fps = stable.fixed_points(2.5, tol());
        assert!(!fps.is_empty(), "no fixed point for the stable example");
        let lams: Vec<f64> = fps
            .iter()
            .map(|&y| stable.eigenvalue(y, tol()).unwrap())
            .collect();
        assert!(
            lams.iter().any(|l| l.abs() < 1.0),
            "stable example: λ = {lams:?} at {fps:?}"
        );
        let unstable = Hopper {
            profile: Profile::Linear {
                stiffness: 25.0,
                stiffness_rate: 23.4,
                rest_length_rate: -0.018,
            },
            damping: 0.0,
        };
        let fps = unstable.fixed_points(2.5, tol());
        assert!(!fps.is_empty(), "no fixed point for the unstable example");
        for &y in &fps {
            let l = unstable.eigenvalue(y, tol()).unwrap();
            assert!(l.abs() > 1.0, "unstable example: λ = {l} at {y}");
        }
    }
}

#[cfg(test)]
mod velocity_tests {
    use super::*;

    #[test]
    fn velocity_dependent_stiffness_reduces_to_constant_and_changes_the_hop() {
        let tol = Tolerances {
            rtol: 1e-11,
            atol: 1e-11,
            max_step: 1e-2,
        };
        let constant = Hopper {
            profile: Profile::VelocityDependent {
                stiffness: 25.0,
                stiffness_velocity: 0.0,
                rest_length_rate: 0.0,
                flight_control: FlightControl::With,
            },
            damping: 0.0,
        };
        // K_Y' = 0: the SLIP, whose apex map is the identity.
        assert!((constant.apex_map(1.1, tol).unwrap() - 1.1).abs() < 1e-9);
        // Stiffer while compressing (Y' < 0 with K_Y' < 0), softer while extending: energy in.
        let vd = Hopper {
            profile: Profile::VelocityDependent {
                stiffness: 25.0,
                stiffness_velocity: -2.0,
                rest_length_rate: 0.0,
                flight_control: FlightControl::With,
            },
            damping: 0.0,
        };
        let next = vd.apex_map(1.1, tol).unwrap();
        assert!((next - 1.1).abs() > 1e-4, "{next}");
        // dK/dτ along the motion is K_Y'·Y''.
        assert_eq!(vd.profile.stiffness_rate(0.3, 2.0), -4.0);
    }
}

#[cfg(test)]
mod flight_control_tests {
    use super::*;

    #[test]
    fn without_flight_control_is_with_flight_control_at_shifted_apex_stiffness() {
        // Eq. 3.2: K_TD,FC = K_TD + K_Y'·Y'_TD, so 3.1a at K_TD equals 3.1b at K_TD − K_Y'·Y'_TD.
        let tol = Tolerances {
            rtol: 1e-11,
            atol: 1e-11,
            max_step: 1e-2,
        };
        let (k_td, k_v, y0) = (25.0, -3.0, 1.2);
        let v_td = -(2.0f64 * (y0 - 1.0)).sqrt();
        let without = Hopper {
            profile: Profile::VelocityDependent {
                stiffness: k_td,
                stiffness_velocity: k_v,
                rest_length_rate: 0.01,
                flight_control: FlightControl::Without,
            },
            damping: 0.1,
        };
        let with = Hopper {
            profile: Profile::VelocityDependent {
                stiffness: k_td - k_v * v_td,
                stiffness_velocity: k_v,
                rest_length_rate: 0.01,
                flight_control: FlightControl::With,
            },
            damping: 0.1,
        };
        let (a, b) = (
            without.apex_map(y0, tol).unwrap(),
            with.apex_map(y0, tol).unwrap(),
        );
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        // Without flight control the touchdown stiffness is K_TD whatever the hop height…
        let s = without.profile.at_touchdown(v_td);
        assert!((s.stiffness(0.0, v_td) - k_td).abs() < 1e-12);
        // …with it (K_Y' < 0), a higher hop lands on a stiffer spring.
        let fc = with.profile;
        assert!(fc.stiffness(0.0, -0.9) > fc.stiffness(0.0, -0.5));
    }
}
