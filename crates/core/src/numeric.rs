//! Numerics that every stage uses, each once, with its edge cases: median, mean and sample SD,
//! linear interpolation, threshold crossings and gap filling.
//!
//! **NaN policy.** Missing data is `Option` (a masked sample, a statistic of too few values),
//! never NaN. Inputs are checked finite at the stage boundaries (the readers refuse NaN and
//! infinities), so these helpers do not look for NaN; a reduction over nothing returns `None`.

/// Values that can be interpolated linearly: `a + (b − a)·u`, component by component.
pub trait Lerp: Copy {
    /// The point a fraction `u` of the way from `a` to `b`.
    fn lerp(a: Self, b: Self, u: f64) -> Self;
}

impl Lerp for f64 {
    fn lerp(a: f64, b: f64, u: f64) -> f64 {
        a + (b - a) * u
    }
}

impl Lerp for [f64; 3] {
    fn lerp(a: [f64; 3], b: [f64; 3], u: f64) -> [f64; 3] {
        std::array::from_fn(|k| a[k] + (b[k] - a[k]) * u)
    }
}

/// Velocity and position from rest of an acceleration sampled every `dt` s, both by the
/// trapezoid rule (v₀ = 0, z₀ = 0).
pub fn integrate_twice(acc: &[f64], dt: f64) -> (Vec<f64>, Vec<f64>) {
    let (mut v, mut z) = (vec![0.0; acc.len()], vec![0.0; acc.len()]);
    for j in 1..acc.len() {
        v[j] = v[j - 1] + 0.5 * (acc[j - 1] + acc[j]) * dt;
        z[j] = z[j - 1] + 0.5 * (v[j - 1] + v[j]) * dt;
    }
    (v, z)
}

/// Median (the mean of the two middle values for an even count); `None` when empty.
pub fn median(v: &[f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    Some(if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    })
}

/// Robust SD: 1.4826 × the median absolute deviation from the median (the SD, for normal
/// data); `None` for empty input.
pub fn robust_sd(v: &[f64]) -> Option<f64> {
    let m = median(v)?;
    let dev: Vec<f64> = v.iter().map(|x| (x - m).abs()).collect();
    Some(1.4826 * median(&dev)?)
}

/// Arithmetic mean; `None` when empty.
pub fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Mean and **sample** standard deviation, √(Σ(x − x̄)²/(n − 1)): the one SD rule of legspring.
/// The mean is `None` for no values, the SD for fewer than two.
pub fn mean_sd(v: &[f64]) -> (Option<f64>, Option<f64>) {
    let Some(m) = mean(v) else {
        return (None, None);
    };
    let sd = (v.len() > 1).then(|| {
        (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt()
    });
    (Some(m), sd)
}

/// An ordinary least-squares line `y = intercept + slope · x`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFit {
    /// Slope, units of y per unit of x.
    pub slope: f64,
    /// Value at x = 0.
    pub intercept: f64,
    /// Standard error of the slope, √(s² / Σ(x − x̄)²) with s² the residual variance over
    /// n − 2 degrees of freedom; `None` for fewer than three points.
    pub slope_se: Option<f64>,
}

/// The least-squares line through `(x, y)`; `None` for fewer than two points or all x equal.
pub fn line_fit(x: &[f64], y: &[f64]) -> Option<LineFit> {
    let n = x.len().min(y.len());
    let (mx, my) = (mean(&x[..n])?, mean(&y[..n])?);
    let sxx: f64 = x[..n].iter().map(|a| (a - mx) * (a - mx)).sum();
    if n < 2 || !(sxx > 0.0) {
        return None;
    }
    let sxy: f64 = x[..n]
        .iter()
        .zip(&y[..n])
        .map(|(a, b)| (a - mx) * (b - my))
        .sum();
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let slope_se = (n > 2).then(|| {
        let ss: f64 = x[..n]
            .iter()
            .zip(&y[..n])
            .map(|(a, b)| (b - intercept - slope * a).powi(2))
            .sum();
        (ss / (n as f64 - 2.0) / sxx).sqrt()
    });
    Some(LineFit {
        slope,
        intercept,
        slope_se,
    })
}

/// `x` at fractional sample position `p`, linearly between neighbours; `p` is clamped to the
/// samples (the last interval is extended to reach the last sample). Needs at least 2 samples.
pub fn interpolate_clamped(x: &[f64], p: f64) -> f64 {
    let p = p.clamp(0.0, (x.len() - 1) as f64);
    let i = (p.floor() as usize).min(x.len().saturating_sub(2));
    f64::lerp(x[i], x[i + 1], p - i as f64)
}

/// `x` at fractional sample position `p ≥ 0`, linearly between neighbours; `None` if either
/// neighbour is missing; at or past the last sample, the last sample.
pub fn interpolate_masked<T: Lerp>(x: &[Option<T>], p: f64) -> Option<T> {
    let j = p.floor() as usize;
    if j + 1 >= x.len() {
        return x.last().copied().flatten();
    }
    Some(T::lerp(x[j]?, x[j + 1]?, p - j as f64))
}

/// Where between two samples `a` and `b` the straight line through them reaches `thr`, as a
/// fraction of the sample interval (0 at `a`, 1 at `b`).
pub fn crossing_fraction(a: f64, b: f64, thr: f64) -> f64 {
    (thr - a) / (b - a)
}

/// Fills the interior run `x[start .. start + len]` linearly between `x[start − 1]` and
/// `x[start + len]` (both present); sample k of the run gets u = (k + 1)/(len + 1).
pub fn fill_run<T: Lerp>(x: &mut [Option<T>], start: usize, len: usize) {
    if start == 0 || start + len >= x.len() {
        return;
    }
    let (Some(a), Some(b)) = (x[start - 1], x[start + len]) else {
        return;
    };
    for k in 0..len {
        x[start + k] = Some(T::lerp(a, b, (k + 1) as f64 / (len + 1) as f64));
    }
}

/// Runs of missing samples: (first index, length), in order.
pub fn missing_runs<T>(x: &[Option<T>]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < x.len() {
        if x[i].is_none() {
            let s = i;
            while i < x.len() && x[i].is_none() {
                i += 1;
            }
            out.push((s, i - s));
        } else {
            i += 1;
        }
    }
    out
}

/// Fills every run of `None`: interior runs linearly ([`fill_run`]), runs at the ends with the
/// nearest value; an all-`None` input stays `None`.
pub fn fill_linear<T: Lerp>(x: &[Option<T>]) -> Vec<Option<T>> {
    let mut out = x.to_vec();
    for (start, len) in missing_runs(x) {
        if start > 0 && start + len < x.len() {
            fill_run(&mut out, start, len);
        } else {
            let hold = if start == 0 {
                x.get(start + len).copied().flatten()
            } else {
                x[start - 1]
            };
            out[start..start + len].fill(hold);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_robust_sd_of_a_hand_solved_sample_and_of_nothing() {
        // median 3; deviations 2 1 0 1 97 → median 1.
        assert_eq!(robust_sd(&[1.0, 2.0, 3.0, 4.0, 100.0]), Some(1.4826));
        assert_eq!(robust_sd(&[]), None);
    }

    #[test]
    fn a_line_fit_recovers_a_hand_solved_line() {
        // y = 1 + 2x exactly: slope 2, intercept 1, no residual.
        let f = line_fit(&[0.0, 1.0, 2.0, 3.0], &[1.0, 3.0, 5.0, 7.0]).unwrap();
        assert_eq!((f.slope, f.intercept, f.slope_se), (2.0, 1.0, Some(0.0)));
        // Residuals +1, −1, −1, +1 about y = 0: s² = 4 / 2, Σ(x − x̄)² = 5, SE = √0.4.
        let f = line_fit(&[0.0, 1.0, 2.0, 3.0], &[1.0, -1.0, -1.0, 1.0]).unwrap();
        assert!(f.slope.abs() < 1e-15 && (f.slope_se.unwrap() - 0.4f64.sqrt()).abs() < 1e-15);
        assert!(line_fit(&[1.0, 1.0], &[0.0, 2.0]).is_none());
        assert_eq!(line_fit(&[0.0, 1.0], &[0.0, 2.0]).unwrap().slope_se, None);
    }

    #[test]
    fn median_mean_sd_by_hand() {
        assert_eq!(median(&[]), None);
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(mean_sd(&[]), (None, None));
        assert_eq!(mean_sd(&[5.0]), (Some(5.0), None));
        // 2, 4, 4, 4, 5, 5, 7, 9: mean 5, Σ(x − 5)² = 32, sample SD √(32/7).
        let (m, sd) = mean_sd(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert_eq!(m, Some(5.0));
        assert!((sd.unwrap() - (32.0f64 / 7.0).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn interpolation_and_crossings() {
        let x = [0.0, 10.0, 20.0];
        assert_eq!(interpolate_clamped(&x, 1.5), 15.0);
        assert_eq!(interpolate_clamped(&x, 7.0), 20.0);
        assert_eq!(interpolate_clamped(&x, -1.0), 0.0);
        let m = [Some(0.0), None, Some(2.0), Some(4.0)];
        assert_eq!(interpolate_masked(&m, 0.5), None);
        assert_eq!(interpolate_masked(&m, 2.25), Some(2.5));
        assert_eq!(interpolate_masked(&m, 9.0), Some(4.0));
        assert_eq!(crossing_fraction(2.0, 6.0, 3.0), 0.25);
        // Falling: the same line read the other way.
        assert_eq!(crossing_fraction(6.0, 2.0, 3.0), 0.75);
        assert_eq!(
            <[f64; 3]>::lerp([0.0, 2.0, 4.0], [2.0, 2.0, 0.0], 0.5),
            [1.0, 2.0, 2.0]
        );
    }

    #[test]
    fn gaps_are_filled_inside_and_held_at_the_ends() {
        let x = [None, Some(1.0), None, None, Some(4.0), None];
        assert_eq!(missing_runs(&x), vec![(0, 1), (2, 2), (5, 1)]);
        assert_eq!(
            fill_linear(&x),
            vec![
                Some(1.0),
                Some(1.0),
                Some(2.0),
                Some(3.0),
                Some(4.0),
                Some(4.0)
            ]
        );
        assert_eq!(fill_linear::<f64>(&[None, None]), vec![None, None]);
        let mut y = x;
        fill_run(&mut y, 0, 1); // at an edge: left alone
        assert_eq!(y[0], None);
    }
}
