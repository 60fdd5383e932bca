//! Butterworth low-pass design (any order; second-order sections) and zero-phase
//! forward-backward filtering, matching scipy's `sosfiltfilt`.
//!
//! Design: analog prototype poles `p_k = ω_a·exp(iπ(2k + N + 1)/(2N))`, k = 0..N−1, with the
//! prewarped cut-off `ω_a = 2 f_s tan(π f_c / f_s)`; bilinear transform
//! `z = (2 f_s + p)/(2 f_s − p)`; all zeros at z = −1; each section normalised to unit DC gain.
//! Sections run in `biquad`'s transposed direct form II, whose state is scipy `lfilter`'s `z`.
//! Forward-backward squares the magnitude response (effective order 2N, lower −3 dB point).

use biquad::{Biquad, Coefficients, DirectForm2Transposed};
use serde::{Deserialize, Serialize};

/// Edge handling before forward-backward filtering (scipy's `padtype`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Padding {
    /// Odd extension `2·x[0] − x[k]` (scipy default).
    #[default]
    Odd,
    /// Even (mirror) extension `x[k]`.
    Even,
    /// Constant extension `x[0]`.
    Constant,
    /// No padding.
    None,
}

/// Errors of the filter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FilterError {
    /// The design parameters are invalid.
    #[error("invalid Butterworth design: {0}")]
    Design(String),
    /// The signal is shorter than the padding needs.
    #[error("signal of {len} samples is too short for padding of {padlen} samples (needs more than {padlen}); use a shorter `padding` or `padding = \"none\"`")]
    TooShort {
        /// Signal length.
        len: usize,
        /// Padding length.
        padlen: usize,
    },
    /// The signal contains NaN or infinity.
    #[error("sample {index} is not finite ({value}); fill or mask gaps before filtering")]
    NonFinite {
        /// Sample index.
        index: usize,
        /// The value.
        value: f64,
    },
}

/// One second-order section `[b0, b1, b2, 1, a1, a2]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section {
    /// Numerator.
    pub b: [f64; 3],
    /// Denominator a1, a2 (a0 = 1).
    pub a: [f64; 2],
}

/// A Butterworth low-pass as second-order sections.
#[derive(Debug, Clone, PartialEq)]
pub struct Butterworth {
    /// Sections in cascade order.
    pub sections: Vec<Section>,
    /// Order N.
    pub order: usize,
}

impl Butterworth {
    /// Designs an order-`order` low-pass with cut-off `cutoff_hz` at `rate_hz`.
    pub fn low_pass(order: usize, cutoff_hz: f64, rate_hz: f64) -> Result<Self, FilterError> {
        if order == 0 || order > 20 {
            return Err(FilterError::Design(format!(
                "order must be 1..=20, got {order}"
            )));
        }
        if !(cutoff_hz > 0.0 && cutoff_hz < rate_hz / 2.0) {
            return Err(FilterError::Design(format!(
                "cut-off must be in (0, {} Hz) (below Nyquist), got {cutoff_hz} Hz",
                rate_hz / 2.0
            )));
        }
        let fs2 = 2.0 * rate_hz;
        let wa = fs2 * (std::f64::consts::PI * cutoff_hz / rate_hz).tan();
        let n = order as f64;
        let mut sections = Vec::new();
        for k in 0..order / 2 {
            let ang = std::f64::consts::PI * (2.0 * k as f64 + n + 1.0) / (2.0 * n);
            let (pr, pi) = (wa * ang.cos(), wa * ang.sin());
            // z = (fs2 + p)/(fs2 − p)
            let (nr, ni) = (fs2 + pr, pi);
            let (dr, di) = (fs2 - pr, -pi);
            let d2 = dr * dr + di * di;
            let zr = (nr * dr + ni * di) / d2;
            let zi = (ni * dr - nr * di) / d2;
            let a = [-2.0 * zr, zr * zr + zi * zi];
            let g = (1.0 + a[0] + a[1]) / 4.0;
            sections.push(Section {
                b: [g, 2.0 * g, g],
                a,
            });
        }
        if order % 2 == 1 {
            let p = -wa;
            let z = (fs2 + p) / (fs2 - p);
            let g = (1.0 - z) / 2.0;
            sections.push(Section {
                b: [g, g, 0.0],
                a: [-z, 0.0],
            });
        }
        Ok(Butterworth { sections, order })
    }

    /// scipy's default `padlen` for `sosfiltfilt`: `3·(2·n_sections + 1 − n_first_order)`.
    pub fn default_padlen(&self) -> usize {
        let first_order = self
            .sections
            .iter()
            .filter(|s| s.b[2] == 0.0 && s.a[1] == 0.0)
            .count();
        3 * (2 * self.sections.len() + 1 - first_order)
    }

    /// Steady-state section states for a unit step (scipy `sosfilt_zi`).
    fn zi(&self) -> Vec<[f64; 2]> {
        let mut scale = 1.0;
        self.sections
            .iter()
            .map(|s| {
                let gain = (s.b[0] + s.b[1] + s.b[2]) / (1.0 + s.a[0] + s.a[1]);
                let z = [scale * (gain - s.b[0]), scale * (s.b[2] - s.a[1] * gain)];
                scale *= gain;
                z
            })
            .collect()
    }

    fn cascade(&self, zi: &[[f64; 2]], x0: f64) -> Vec<DirectForm2Transposed<f64>> {
        self.sections
            .iter()
            .zip(zi)
            .map(|(s, z)| {
                let mut f = DirectForm2Transposed::<f64>::new(Coefficients {
                    a1: s.a[0],
                    a2: s.a[1],
                    b0: s.b[0],
                    b1: s.b[1],
                    b2: s.b[2],
                });
                f.s1 = z[0] * x0;
                f.s2 = z[1] * x0;
                f
            })
            .collect()
    }

    /// Zero-phase forward-backward filtering with scipy `sosfiltfilt` semantics
    /// (padding `padding` of `padlen` samples, steady-state initial conditions).
    pub fn filtfilt(
        &self,
        x: &[f64],
        padding: Padding,
        padlen: Option<usize>,
    ) -> Result<Vec<f64>, FilterError> {
        if let Some((index, &value)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(FilterError::NonFinite { index, value });
        }
        let padlen = if padding == Padding::None {
            0
        } else {
            padlen.unwrap_or_else(|| self.default_padlen())
        };
        if x.len() <= padlen || x.is_empty() {
            return Err(FilterError::TooShort {
                len: x.len(),
                padlen,
            });
        }
        let n = x.len();
        let mut ext = Vec::with_capacity(n + 2 * padlen);
        for k in (1..=padlen).rev() {
            ext.push(match padding {
                Padding::Odd => 2.0 * x[0] - x[k],
                Padding::Even => x[k],
                Padding::Constant | Padding::None => x[0],
            });
        }
        ext.extend_from_slice(x);
        for k in 1..=padlen {
            ext.push(match padding {
                Padding::Odd => 2.0 * x[n - 1] - x[n - 1 - k],
                Padding::Even => x[n - 1 - k],
                Padding::Constant | Padding::None => x[n - 1],
            });
        }
        let zi = self.zi();
        let mut fwd = self.cascade(&zi, ext[0]);
        for v in ext.iter_mut() {
            let mut y = *v;
            for f in fwd.iter_mut() {
                y = f.run(y);
            }
            *v = y;
        }
        let mut bwd = self.cascade(&zi, ext[ext.len() - 1]);
        for v in ext.iter_mut().rev() {
            let mut y = *v;
            for f in bwd.iter_mut() {
                y = f.run(y);
            }
            *v = y;
        }
        Ok(ext[padlen..padlen + n].to_vec())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `scipy.signal.butter(5, 25, fs=1000, output='sos')` (scipy 1.x), rows b0 b1 b2 a0 a1 a2.
    const SCIPY_SOS_5_25_1000: [[f64; 6]; 3] = [
        [
            2.3409914930614002e-06,
            4.6819829861228004e-06,
            2.3409914930614002e-06,
            1.0,
            -0.8540806854634666,
            0.0,
        ],
        [1.0, 2.0, 1.0, 1.0, -1.7534618141604703, 0.7753189362384404],
        [1.0, 1.0, 0.0, 1.0, -1.8842884654531094, 0.9077763581958654],
    ];

    #[test]
    fn design_matches_scipy_butter_5_25_1000() {
        let f = Butterworth::low_pass(5, 25.0, 1000.0).unwrap();
        assert_eq!(f.sections.len(), 3);
        assert_eq!(f.default_padlen(), 18);
        // The poles: the sections' denominators as a set (scipy may pair them in another order).
        let mut ours: Vec<[f64; 2]> = f.sections.iter().map(|s| s.a).collect();
        let mut theirs: Vec<[f64; 2]> = SCIPY_SOS_5_25_1000.iter().map(|r| [r[4], r[5]]).collect();
        ours.sort_by(|x, y| x[0].total_cmp(&y[0]));
        theirs.sort_by(|x, y| x[0].total_cmp(&y[0]));
        for (o, t) in ours.iter().zip(&theirs) {
            assert!(
                (o[0] - t[0]).abs() < 1e-12 && (o[1] - t[1]).abs() < 1e-12,
                "{ours:?} vs {theirs:?}"
            );
        }
        // The whole response (zeros and gain included) at frequencies from DC to Nyquist.
        let scipy = Butterworth {
            sections: SCIPY_SOS_5_25_1000
                .iter()
                .map(|r| Section {
                    b: [r[0], r[1], r[2]],
                    a: [r[4], r[5]],
                })
                .collect(),
            order: 5,
        };
        for k in 0..=50 {
            let w = std::f64::consts::PI * k as f64 / 50.0;
            let (h, hs) = (num_complex_abs(&f, w), num_complex_abs(&scipy, w));
            assert!(
                (h - hs).abs() < 1e-12 * hs.max(1e-3),
                "w = {w}: {h} vs scipy {hs}"
            );
        }
        // And the analytic landmarks: DC gain 1, −3 dB at the cut-off.
        assert!((num_complex_abs(&f, 0.0) - 1.0).abs() < 1e-12);
        let wc = std::f64::consts::PI * 25.0 / 500.0;
        assert!((num_complex_abs(&f, wc) - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9);
    }

    fn num_complex_abs(f: &Butterworth, w: f64) -> f64 {
        // |H(e^{iw})| = Π |b0 + b1 z^-1 + b2 z^-2| / |1 + a1 z^-1 + a2 z^-2|
        let (c1, s1) = (w.cos(), -w.sin());
        let (c2, s2) = ((2.0 * w).cos(), -(2.0 * w).sin());
        let mut g = 1.0;
        for s in &f.sections {
            let nr = s.b[0] + s.b[1] * c1 + s.b[2] * c2;
            let ni = s.b[1] * s1 + s.b[2] * s2;
            let dr = 1.0 + s.a[0] * c1 + s.a[1] * c2;
            let di = s.a[0] * s1 + s.a[1] * s2;
            g *= ((nr * nr + ni * ni) / (dr * dr + di * di)).sqrt();
        }
        g
    }

    #[test]
    fn constant_signal_passes_unchanged_and_errors_are_typed() {
        let f = Butterworth::low_pass(5, 25.0, 1000.0).unwrap();
        let y = f.filtfilt(&vec![3.5; 100], Padding::Odd, None).unwrap();
        assert!(y.iter().all(|v| (v - 3.5).abs() < 1e-12));
        assert_eq!(
            f.filtfilt(&[1.0; 18], Padding::Odd, None),
            Err(FilterError::TooShort {
                len: 18,
                padlen: 18
            })
        );
        let mut x = vec![0.0; 50];
        x[7] = f64::NAN;
        assert!(matches!(
            f.filtfilt(&x, Padding::Odd, None),
            Err(FilterError::NonFinite { index: 7, .. })
        ));
        assert!(Butterworth::low_pass(5, 600.0, 1000.0).is_err());
    }
}
