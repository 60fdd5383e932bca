//! Plate offset removal (docs/method.md §1): each plate's reading in the subject's flights,
//! constant or along a line, and the runs below a threshold that find those flights.

use crate::plate::{v3, ForcePlate, Vec3};
use crate::trial::*;
use base::numeric::Lerp;

/// Zeroes each used plate on its own unloaded samples (docs/method.md §1), before plates are
/// summed: two plates that read 5 and 19 N unloaded would otherwise sum to 24 N in every flight.
/// A plate's unloaded runs are the subject's flights (the sum below `flight_fraction_bw` of the
/// first body-weight guess); without a flight, those of its own vertical force, and for a plate
/// with no such run inside the recording (one stepped onto or off, as in walking across) the
/// runs at the recording's ends. Returns the
/// summed residual offset; `flight_samples` counts the subject's flights (sum unloaded).
pub(crate) fn zero_plates(
    per_plate: &mut [PlateSignals],
    plates: &[ForcePlate],
    used: &[usize],
    rate_hz: f64,
    settings: &IngestSettings,
) -> PlateOffset {
    let force_sum = total_force(per_plate);
    let start_bw = initial_load(&force_sum, rate_hz);
    let threshold_n = settings.flight_fraction_bw * start_bw;
    let flights = flight_runs(&force_sum, rate_hz, threshold_n, RunEnds::Interior);
    let mut offset = PlateOffset {
        residual_n: [0.0; 3],
        flight_samples: flights.iter().map(|(a, b)| b - a).sum(),
        subtracted: false,
        drift_n_per_s: 0.0,
        followed_drift: false,
    };
    for (q, &i) in per_plate.iter_mut().zip(used) {
        // The subject's flights, when there are any, are where every plate is unloaded: each
        // plate is zeroed there, not on an unloaded end that may drift for seconds (a box
        // plate after a drop jump's step-off). A plate's own unloaded runs serve only where
        // the subject never leaves the plates (walking across them).
        let mut unloaded = flights.clone();
        if unloaded.is_empty() {
            unloaded = flight_runs(&q.lab, rate_hz, threshold_n, RunEnds::Interior);
        }
        if unloaded.is_empty() {
            unloaded = flight_runs(&q.lab, rate_hz, threshold_n, RunEnds::Included);
        }
        let o = zero(
            &mut q.lab,
            &mut q.force,
            &mut q.moment,
            &unloaded,
            settings,
            &plates[i],
            q.flipped,
            rate_hz,
        );
        offset.residual_n = (v3(offset.residual_n) + v3(o.residual_n)).into();
        offset.subtracted |= o.subtracted;
        offset.drift_n_per_s += o.drift_n_per_s;
        offset.followed_drift |= o.followed_drift;
    }
    offset
}

/// Whether runs that touch the recording's first or last sample count as unloaded runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum RunEnds {
    /// Only runs with loaded samples on both sides (a flight).
    Interior,
    /// Runs at the ends too (before stepping on, after stepping off).
    Included,
}

/// Central halves of runs of at least 40 ms below `threshold_n` (unloaded plate).
pub(crate) fn flight_runs(
    force: &[Vec3],
    rate_hz: f64,
    threshold_n: f64,
    ends: RunEnds,
) -> Vec<(usize, usize)> {
    unloaded_runs(force, rate_hz, threshold_n, ends)
        .into_iter()
        .map(|(s, e)| {
            let len = e - s;
            (s + len / 4, e - len / 4)
        })
        .collect()
}

/// Runs `[start, end)` of at least 40 ms with the vertical force below `threshold_n`; with
/// `RunEnds::Interior`, only those with loaded samples on both sides.
pub(crate) fn unloaded_runs(
    force: &[Vec3],
    rate_hz: f64,
    threshold_n: f64,
    ends: RunEnds,
) -> Vec<(usize, usize)> {
    let min_len = ((0.040 * rate_hz).ceil() as usize).max(1);
    let mut out = Vec::new();
    let mut i = 0;
    while i < force.len() {
        if force[i][2] < threshold_n {
            let s = i;
            while i < force.len() && force[i][2] < threshold_n {
                i += 1;
            }
            let inside = s > 0 && i < force.len();
            if i - s >= min_len && (inside || ends == RunEnds::Included) {
                out.push((s, i));
            }
        } else {
            i += 1;
        }
    }
    out
}

/// Removes the unloaded-plate offset from lab force and plate-frame force/moment (sampled at
/// `rate_hz`); returns what it found.
#[allow(clippy::too_many_arguments)]
fn zero(
    force_lab: &mut [Vec3],
    force_plate: &mut [Vec3],
    moment_plate: &mut [Vec3],
    flights: &[(usize, usize)],
    settings: &IngestSettings,
    plate: &ForcePlate,
    flipped: bool,
    rate_hz: f64,
) -> PlateOffset {
    let g = &plate.geometry;
    let flight_samples: usize = flights.iter().map(|(a, b)| b - a).sum();
    // Per-flight mean readings (plate frame, as recorded) and their centre sample.
    let means: Vec<(f64, Vec3, Vec3)> = flights
        .iter()
        .map(|&(a, b)| {
            let k = (b - a) as f64;
            let mut fm = [0.0; 3];
            let mut mm = [0.0; 3];
            for i in a..b {
                fm = (v3(fm) + v3(force_plate[i])).into();
                mm = (v3(mm) + v3(moment_plate[i])).into();
            }
            (
                (a + b) as f64 / 2.0,
                (v3(fm) * (1.0 / k)).into(),
                (v3(mm) * (1.0 / k)).into(),
            )
        })
        .collect();
    let sign = if flipped { -1.0 } else { 1.0 };
    // Component-wise median over flights: robust to a run that includes part of a slow
    // launch or landing.
    let median_of = |pick: fn(&(f64, Vec3, Vec3)) -> Vec3| -> Vec3 {
        std::array::from_fn(|k| {
            base::numeric::median(&means.iter().map(|m| pick(m)[k]).collect::<Vec<_>>())
                .unwrap_or(0.0)
        })
    };
    // The interpolated baseline leaves out runs far off the others' line: part of a slow launch
    // or landing, still loaded (the constant baseline takes a median instead).
    let line_means = on_the_line(&means);
    let rates = (slopes(&line_means, |m| m.1), slopes(&line_means, |m| m.2));
    let centre = mean_reading(&line_means);
    let residual_plate = median_of(|m| m.1);
    let residual_moment = median_of(|m| m.2);
    let residual_n: Vec3 = (v3(g.to_lab(residual_plate)) * sign).into();
    let subtract = settings.zeroing != Zeroing::None
        && !means.is_empty()
        && v3(residual_n).norm() > settings.zero_threshold_n;
    let mode = match settings.zeroing {
        Zeroing::Auto if drift_shown(&line_means, g, sign, force_plate.len(), settings) => {
            Zeroing::FlightLine
        }
        Zeroing::Auto => Zeroing::Constant,
        other => other,
    };
    if subtract {
        let frame = g.frame();
        for i in 0..force_plate.len() {
            let (f0, m0) = match mode {
                Zeroing::FlightInterpolated => baseline(&line_means, rates, i as f64),
                Zeroing::FlightLine => {
                    let dt = i as f64 - centre.0;
                    (
                        (v3(centre.1) + v3(rates.0) * dt).into(),
                        (v3(centre.2) + v3(rates.1) * dt).into(),
                    )
                }
                _ => (residual_plate, residual_moment),
            };
            force_plate[i] = (v3(force_plate[i]) - v3(f0)).into();
            moment_plate[i] = (v3(moment_plate[i]) - v3(m0)).into();
            force_lab[i] = (v3(frame.to_lab(force_plate[i])) * sign).into();
        }
    }
    PlateOffset {
        residual_n,
        flight_samples,
        subtracted: subtract,
        drift_n_per_s: (v3(g.to_lab(rates.0)) * sign)[2] * rate_hz,
        followed_drift: subtract
            && matches!(mode, Zeroing::FlightLine | Zeroing::FlightInterpolated),
    }
}

/// Standard errors a flight drift's slope must be from zero for `auto` zeroing to follow it.
pub const DRIFT_SE: f64 = 3.0;

/// Whether the flights' vertical readings (lab frame) drift beyond their noise: from three
/// flights on, a least-squares slope more than [`DRIFT_SE`] standard errors from zero that
/// moves the reading by more than `ingest.zero_threshold_n` over the `samples` recorded.
fn drift_shown(
    means: &[(f64, Vec3, Vec3)],
    geometry: &crate::plate::PlateGeometry,
    sign: f64,
    samples: usize,
    settings: &IngestSettings,
) -> bool {
    let t: Vec<f64> = means.iter().map(|m| m.0).collect();
    let z: Vec<f64> = means
        .iter()
        .map(|m| sign * geometry.to_lab(m.1)[2])
        .collect();
    base::numeric::line_fit(&t, &z).is_some_and(|f| {
        f.slope_se.is_some_and(|se| f.slope.abs() > DRIFT_SE * se)
            && f.slope.abs() * samples as f64 > settings.zero_threshold_n
    })
}

/// The mean sample time, force and moment of flight means (the point every least-squares line
/// through them passes); zeros for none.
fn mean_reading(means: &[(f64, Vec3, Vec3)]) -> (f64, Vec3, Vec3) {
    let n = means.len().max(1) as f64;
    let mean = |pick: fn(&(f64, Vec3, Vec3)) -> Vec3| -> Vec3 {
        std::array::from_fn(|k| means.iter().map(|m| pick(m)[k]).sum::<f64>() / n)
    };
    (
        means.iter().map(|m| m.0).sum::<f64>() / n,
        mean(|m| m.1),
        mean(|m| m.2),
    )
}

/// Least-squares slope per component of flight means against their sample time.
pub(crate) fn slopes(means: &[(f64, Vec3, Vec3)], pick: fn(&(f64, Vec3, Vec3)) -> Vec3) -> Vec3 {
    let n = means.len() as f64;
    if means.len() < 2 {
        return [0.0; 3];
    }
    let mt = means.iter().map(|m| m.0).sum::<f64>() / n;
    let stt: f64 = means.iter().map(|m| (m.0 - mt).powi(2)).sum();
    std::array::from_fn(|k| {
        let mv = means.iter().map(|m| pick(m)[k]).sum::<f64>() / n;
        means
            .iter()
            .map(|m| (m.0 - mt) * (pick(m)[k] - mv))
            .sum::<f64>()
            / stt
    })
}

/// The flight means whose force lies within max(3 N, 5 × the median distance) of the
/// least-squares line through all of them; all of them when fewer than three, or when fewer
/// than two would remain. (On the committed sample, the launch's countermovement dips below
/// the flight threshold for longer than 40 ms at 53 N: extrapolated from, it put the quiet
/// standing 47 N low.)
pub(crate) fn on_the_line(means: &[(f64, Vec3, Vec3)]) -> Vec<(f64, Vec3, Vec3)> {
    if means.len() < 3 {
        return means.to_vec();
    }
    let rate = slopes(means, |m| m.1);
    let (mt, mean, _) = mean_reading(means);
    let dist: Vec<f64> = means
        .iter()
        .map(|m| (v3(m.1) - v3(mean) - v3(rate) * (m.0 - mt)).norm())
        .collect();
    let limit = (5.0 * base::numeric::median(&dist).unwrap_or(0.0)).max(3.0);
    let kept: Vec<_> = means
        .iter()
        .zip(&dist)
        .filter(|(_, d)| **d <= limit)
        .map(|(m, _)| *m)
        .collect();
    if kept.len() < 2 {
        means.to_vec()
    } else {
        kept
    }
}

/// The plate baseline at sample `t`: linear between flight means, and beyond the first and last
/// flight extrapolated with the least-squares drift rate of all flights.
pub(crate) fn baseline(means: &[(f64, Vec3, Vec3)], rates: (Vec3, Vec3), t: f64) -> (Vec3, Vec3) {
    let (first, last) = (means[0], means[means.len() - 1]);
    let extrapolate = |m: (f64, Vec3, Vec3)| {
        let dt = t - m.0;
        (
            (v3(m.1) + v3(rates.0) * dt).into(),
            (v3(m.2) + v3(rates.1) * dt).into(),
        )
    };
    if t <= first.0 {
        return extrapolate(first);
    }
    for w in means.windows(2) {
        if t <= w[1].0 {
            let u = (t - w[0].0) / (w[1].0 - w[0].0);
            return (Vec3::lerp(w[0].1, w[1].1, u), Vec3::lerp(w[0].2, w[1].2, u));
        }
    }
    extrapolate(last)
}
