//! Jumps and flights seen by the force alone (docs/method.md §8): the first jump after quiet
//! standing, with its height two ways, and the trial's flights.

use crate::plate::Vec3;
use crate::trial::*;
use crate::zeroing::*;
use serde::{Deserialize, Serialize};

/// The first jump after quiet standing, seen by the force alone (docs/method.md §8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Jump {
    /// Take-off, s: where the vertical force, falling through [`UNLOADED_N`], reaches
    /// zero on the line through the two samples either side of that crossing.
    pub takeoff_s: f64,
    /// Touchdown after it, s (the rising crossing, extrapolated back to zero the same way).
    pub touchdown_s: f64,
    /// Vertical CoM velocity at take-off, m/s: the impulse of Fz − m g from the end of quiet
    /// standing (at rest there), divided by m.
    pub takeoff_velocity_m_s: f64,
    /// Jump height from the take-off velocity, v²/(2g), m.
    pub height_from_velocity_m: f64,
    /// Jump height from the flight time T, g·T²/8, m (take-off and landing at one height).
    pub height_from_flight_time_m: f64,
}

/// The vertical force below which the plate counts as unloaded, N: for [`first_jump`], and where
/// a touchdown's l_init is taken (the first sample at it after a flight, the CoP interpolated
/// there across the flight up to where it is defined).
pub const UNLOADED_N: f64 = 20.0;

/// The first flight after the trial's quiet standing, with its height computed two ways; `None`
/// without quiet standing, without such a flight (of at least 40 ms), or when the impulse
/// gives no upward take-off velocity.
pub fn first_jump(trial: &Trial) -> Option<Jump> {
    jump_after(
        &trial.force_n,
        trial.rate_hz,
        trial.body_mass_kg,
        trial.gravity_m_s2,
        trial.quiet?.end_s,
    )
}

/// The trial's flights seen by the force alone: (take-off, touchdown) times, s, of the runs of
/// at least 40 ms below [`UNLOADED_N`] between loaded samples, each end where the force reaches
/// zero (as [`Jump`]'s). They serve the flight test of a trial whose stances cannot be
/// analysed (a jump, a run).
pub fn flights(trial: &Trial) -> Vec<(f64, f64)> {
    unloaded_flights(&trial.force_n, trial.rate_hz)
        .into_iter()
        .map(|(_, _, takeoff_s, touchdown_s)| (takeoff_s, touchdown_s))
        .collect()
}

/// Unloaded runs (first sample below [`UNLOADED_N`], first loaded sample after it) with their
/// take-off and touchdown times: where the line through the samples either side of the
/// threshold reaches zero, at most 3 samples away from them however flat the line.
fn unloaded_flights(force: &[Vec3], rate: f64) -> Vec<(usize, usize, f64, f64)> {
    let fz = |i: usize| force[i][2];
    let zero_at = |a: usize| {
        let (fa, fb) = (fz(a), fz(a + 1));
        let frac = if fa != fb {
            base::numeric::crossing_fraction(fa, fb, 0.0)
        } else {
            0.0
        };
        (a as f64 + frac.clamp(-3.0, 4.0)) / rate
    };
    unloaded_runs(force, rate, UNLOADED_N, RunEnds::Interior)
        .into_iter()
        .map(|(off, on)| (off, on, zero_at(off - 1), zero_at(on - 1)))
        .collect()
}

/// [`first_jump`] of a vertical force at `rate` for a body of `m` kg at rest at `from_s`.
pub(crate) fn jump_after(force: &[Vec3], rate: f64, m: f64, g: f64, from_s: f64) -> Option<Jump> {
    let fz = |i: usize| force[i][2];
    let start = (from_s * rate).ceil() as usize;
    let (off, _, takeoff_s, touchdown_s) = unloaded_flights(force, rate)
        .into_iter()
        .find(|&(s, ..)| s > start)?;
    // Trapezoid rule from rest up to the last loaded sample, then the linear fall to zero.
    let dt = 1.0 / rate;
    let acc = |i: usize| fz(i) / m - g;
    let mut v = 0.0;
    for i in start..off - 1 {
        v += 0.5 * (acc(i) + acc(i + 1)) * dt;
    }
    let tail = takeoff_s - (off - 1) as f64 * dt;
    v += (0.5 * fz(off - 1) / m - g) * tail;
    (v > 0.0).then(|| {
        let t = touchdown_s - takeoff_s;
        Jump {
            takeoff_s,
            touchdown_s,
            takeoff_velocity_m_s: v,
            height_from_velocity_m: v * v / (2.0 * g),
            height_from_flight_time_m: g * t * t / 8.0,
        }
    })
}
