//! Dormand–Prince 5(4) integrator with Hairer's 4th-order dense output and event location,
//! for the two-dimensional state (Y, Y') of the hopper.

use std::ops::ControlFlow;

/// State: position and velocity.
pub type State = [f64; 2];

/// Integrator tolerances.
#[derive(Debug, Clone, Copy)]
pub struct Tolerances {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Largest step.
    pub max_step: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            rtol: 1e-11,
            atol: 1e-11,
            max_step: 1e-2,
        }
    }
}

/// One accepted step with its dense-output coefficients.
#[derive(Debug, Clone, Copy)]
pub struct Step {
    /// Start time.
    pub t0: f64,
    /// Step size.
    pub h: f64,
    r: [State; 5],
}

impl Step {
    /// Dense output at time `t` in [t0, t0 + h].
    pub fn at(&self, t: f64) -> State {
        let th = (t - self.t0) / self.h;
        let th1 = 1.0 - th;
        let r = &self.r;
        let mut y = [0.0; 2];
        for i in 0..2 {
            y[i] = r[0][i] + th * (r[1][i] + th1 * (r[2][i] + th * (r[3][i] + th1 * r[4][i])));
        }
        y
    }
    /// End time of the step.
    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }
}

const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];
const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// Why an integration stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stop {
    /// The event function crossed zero (downwards) at this time and state.
    Event(f64, State),
    /// The end time was reached.
    End(f64, State),
    /// The step size underflowed or the state became non-finite.
    Failed(f64),
    /// The step callback asked to stop after the step ending at this time.
    Aborted(f64),
}

/// Integrates `y' = f(t, y)` from `t0` until `event(t, y)` crosses from positive to ≤ 0, or
/// `t_end`. Calls `on_step` with each accepted step (dense output); it may break to stop the
/// integration there. Events are located on the dense output by bisection to 1e-14 in time.
pub fn integrate<F, G, S>(
    f: F,
    t0: f64,
    y0: State,
    t_end: f64,
    tol: Tolerances,
    event: G,
    mut on_step: S,
) -> Stop
where
    F: Fn(f64, State) -> State,
    G: Fn(f64, State) -> f64,
    S: FnMut(&Step) -> ControlFlow<()>,
{
    let mut t = t0;
    let mut y = y0;
    let mut k1 = f(t, y);
    let mut h = tol.max_step.min(1e-3);
    let mut g_prev = event(t, y);
    loop {
        if t >= t_end {
            return Stop::End(t, y);
        }
        if h < 1e-14 {
            return Stop::Failed(t);
        }
        let h_try = h.min(t_end - t).min(tol.max_step);
        let mut k = [[0.0; 2]; 7];
        k[0] = k1;
        for s in 1..7 {
            let mut ys = y;
            for (j, kj) in k.iter().enumerate().take(s) {
                for i in 0..2 {
                    ys[i] += h_try * A[s][j] * kj[i];
                }
            }
            k[s] = f(t + C[s] * h_try, ys);
        }
        let mut y_new = y;
        for i in 0..2 {
            for j in 0..6 {
                y_new[i] += h_try * A[6][j] * k[j][i];
            }
        }
        let mut err: f64 = 0.0;
        for i in 0..2 {
            let e: f64 = (0..7).map(|j| E[j] * k[j][i]).sum::<f64>() * h_try;
            let sc = tol.atol + tol.rtol * y[i].abs().max(y_new[i].abs());
            err = err.max((e / sc).abs());
        }
        if !err.is_finite() || !y_new.iter().all(|v| v.is_finite()) {
            h = h_try * 0.2;
            if h < 1e-14 {
                return Stop::Failed(t);
            }
            continue;
        }
        if err <= 1.0 {
            let mut r = [[0.0; 2]; 5];
            for i in 0..2 {
                let dy = y_new[i] - y[i];
                let bspl = h_try * k[0][i] - dy;
                r[0][i] = y[i];
                r[1][i] = dy;
                r[2][i] = bspl;
                r[3][i] = dy - h_try * k[6][i] - bspl;
                r[4][i] = h_try * (0..7).map(|j| D[j] * k[j][i]).sum::<f64>();
            }
            let step = Step { t0: t, h: h_try, r };
            let g_new = event(t + h_try, y_new);
            if g_prev > 0.0 && g_new <= 0.0 {
                let (mut lo, mut hi) = (t, t + h_try);
                while hi - lo > 1e-14 * (1.0 + hi.abs()) {
                    let mid = 0.5 * (lo + hi);
                    if event(mid, step.at(mid)) > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                let te = hi;
                let trunc = Step {
                    t0: t,
                    h: h_try,
                    r: step.r,
                };
                // The event ends the integration whatever the callback answers.
                let _ = on_step(&trunc);
                return Stop::Event(te, step.at(te));
            }
            if on_step(&step).is_break() {
                return Stop::Aborted(t + h_try);
            }
            g_prev = g_new;
            t += h_try;
            y = y_new;
            k1 = k[6];
        }
        let fac = if err == 0.0 {
            5.0
        } else {
            (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
        };
        h = h_try * fac;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn harmonic_oscillator_matches_closed_form_with_dense_output() {
        // y'' = -ω² y, y(0)=1, y'(0)=0 → y = cos ωt.
        let w = 3.0;
        let tol = Tolerances {
            rtol: 1e-11,
            atol: 1e-11,
            max_step: 0.05,
        };
        let mut worst: f64 = 0.0;
        let stop = integrate(
            |_, y| [y[1], -w * w * y[0]],
            0.0,
            [1.0, 0.0],
            5.0,
            tol,
            |_, _| 1.0,
            |s| {
                for k in 0..10 {
                    let t = s.t0 + s.h * k as f64 / 10.0;
                    let y = s.at(t);
                    worst = worst.max((y[0] - (w * t).cos()).abs());
                }
                ControlFlow::Continue(())
            },
        );
        assert!(matches!(stop, Stop::End(..)));
        assert!(worst < 1e-9, "dense output error {worst}");
    }

    #[test]
    fn event_location_finds_the_zero_of_cosine() {
        let w = 2.0;
        let stop = integrate(
            |_, y| [y[1], -w * w * y[0]],
            0.0,
            [1.0, 0.0],
            10.0,
            Tolerances::default(),
            |_, y| y[0],
            |_| ControlFlow::Continue(()),
        );
        let Stop::Event(t, _) = stop else {
            panic!("{stop:?}")
        };
        assert!((t - std::f64::consts::FRAC_PI_2 / w).abs() < 1e-10, "{t}");
    }

    #[test]
    fn a_break_from_the_step_callback_stops_at_that_step() {
        let mut steps = 0;
        let mut last_end = 0.0;
        let stop = integrate(
            |_, y| [y[1], -y[0]],
            0.0,
            [1.0, 0.0],
            10.0,
            Tolerances::default(),
            |_, _| 1.0,
            |s| {
                steps += 1;
                last_end = s.t1();
                if s.t1() > 1.0 {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            },
        );
        assert_eq!(stop, Stop::Aborted(last_end), "after {steps} steps");
        assert!(last_end > 1.0 && last_end < 1.0 + Tolerances::default().max_step + 1e-12);
    }
}
