//! What the formats without plate geometry share (OpenSim MOT, Motion Analysis `.forces`, Vicon
//! Nexus devices): a plate known by its lab-frame force, CoP and free moment, the lab's
//! vertical axis, and the splitting of delimited rows.
//!
//! A [`LabPlate`] becomes a [`ForcePlate`] whose frame is the lab's (identity rotation, centred
//! on the CoP's extent, sensor origin on the surface), with the moment the force exerts at the
//! CoP about that origin plus the free moment: the CoP the rest of the crate computes from it is
//! the file's CoP to rounding.

use crate::error::{IngestError, Location, Result};
use crate::formats::MarkerData;
use crate::plate::{ForcePlate, PlateGeometry, Vec3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Which lab axis points up in a recording.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum VerticalAxis {
    /// From the file: Z for QTM and C3D; for TRC, MOT, `.forces` and Nexus the axis along which
    /// the plates' mean force is largest (OpenSim and Motion Analysis labs are usually Y-up).
    #[default]
    Auto,
    /// Z up (the lab frame of legspring).
    Z,
    /// Y up: (x, y, z) in the file is (x, −z, y) in legspring's Z-up lab (right-handed).
    Y,
}

impl VerticalAxis {
    /// Stable lower-case name (messages, inspect).
    pub fn name(self) -> &'static str {
        match self {
            VerticalAxis::Auto => "auto",
            VerticalAxis::Z => "z",
            VerticalAxis::Y => "y",
        }
    }

    /// A file-frame vector in legspring's Z-up lab frame (`Auto` must be resolved first and is
    /// treated as Z).
    pub fn to_z_up(self, v: Vec3) -> Vec3 {
        match self {
            VerticalAxis::Y => [v[0], -v[2], v[1]],
            VerticalAxis::Z | VerticalAxis::Auto => v,
        }
    }

    /// `Auto` resolved from the plates' forces (file frame): Y when the mean |Fy| exceeds the
    /// mean |Fz|, else Z. A set axis is returned as it is.
    pub fn resolve(self, plates: &[LabPlate]) -> VerticalAxis {
        if self != VerticalAxis::Auto {
            return self;
        }
        let sum = |k: usize| -> f64 {
            plates
                .iter()
                .flat_map(|p| p.force_n.iter())
                .map(|f| f[k].abs())
                .sum()
        };
        if sum(1) > sum(2) {
            VerticalAxis::Y
        } else {
            VerticalAxis::Z
        }
    }
}

/// A plate as the formats without geometry give it: lab-frame signals per sample.
#[derive(Debug, Clone)]
pub struct LabPlate {
    /// Name (e.g. `plate 1`, the device name).
    pub name: String,
    /// The format and, where given, the plate model.
    pub kind: String,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Force per sample, lab frame, N (on the subject or on the plate: calibration decides by
    /// the sign of the vertical force).
    pub force_n: Vec<Vec3>,
    /// CoP per sample, lab frame, m (`None` where the file leaves it undefined).
    pub cop_m: Vec<Option<Vec3>>,
    /// Free moment at the CoP per sample, lab frame, N·m (zero where the file gives none).
    pub torque_nm: Vec<Vec3>,
}

impl LabPlate {
    /// The plate in legspring's Z-up lab frame.
    pub fn to_z_up(mut self, axis: VerticalAxis) -> LabPlate {
        for f in self.force_n.iter_mut() {
            *f = axis.to_z_up(*f);
        }
        for c in self.cop_m.iter_mut().flatten() {
            *c = axis.to_z_up(*c);
        }
        for t in self.torque_nm.iter_mut() {
            *t = axis.to_z_up(*t);
        }
        self
    }

    /// The [`ForcePlate`] with these signals (Z-up lab frame): the plate's frame is the lab's,
    /// centred on the CoP's extent at the median CoP height, corners 50 mm beyond it.
    pub fn into_plate(self) -> ForcePlate {
        let cops: Vec<Vec3> = self.cop_m.iter().flatten().copied().collect();
        let (lo, hi, floor) = if cops.is_empty() {
            ([-0.3, -0.2], [0.3, 0.2], 0.0)
        } else {
            let ext = |k: usize, f: fn(f64, f64) -> f64, init: f64| {
                cops.iter().map(|c| c[k]).fold(init, f)
            };
            let z = base::numeric::median(&cops.iter().map(|c| c[2]).collect::<Vec<_>>())
                .unwrap_or(0.0);
            (
                [
                    ext(0, f64::min, f64::INFINITY) - 0.05,
                    ext(1, f64::min, f64::INFINITY) - 0.05,
                ],
                [
                    ext(0, f64::max, f64::NEG_INFINITY) + 0.05,
                    ext(1, f64::max, f64::NEG_INFINITY) + 0.05,
                ],
                z,
            )
        };
        let geometry = PlateGeometry {
            corners_m: [
                [hi[0], hi[1], floor],
                [lo[0], hi[1], floor],
                [lo[0], lo[1], floor],
                [hi[0], lo[1], floor],
            ],
            origin_m: [0.0; 3],
        };
        let centre = geometry.centre_m();
        let moment_nm =
            self.force_n
                .iter()
                .zip(&self.cop_m)
                .zip(&self.torque_nm)
                .map(|((&f, cop), &t)| {
                    let m = match cop {
                        Some(c) => geometry
                            .moment_about_origin([c[0] - centre[0], c[1] - centre[1], 0.0], f),
                        None => [0.0; 3],
                    };
                    [m[0] + t[0], m[1] + t[1], m[2] + t[2]]
                })
                .collect();
        ForcePlate {
            name: self.name,
            kind: self.kind,
            rate_hz: self.rate_hz,
            geometry,
            force_n: self.force_n,
            moment_nm,
            exported_cop_m: None,
        }
    }
}

/// Marker trajectories in legspring's Z-up lab frame.
pub fn markers_to_z_up(mut m: MarkerData, axis: VerticalAxis) -> MarkerData {
    if axis == VerticalAxis::Y {
        for p in m.positions_m.iter_mut().flatten().flatten() {
            *p = axis.to_z_up(*p);
        }
    }
    m
}

/// How the fields of a row are separated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delimiter {
    /// One tab between fields (empty fields allowed).
    Tab,
    /// One comma between fields (empty fields allowed).
    Comma,
    /// One semicolon between fields (empty fields allowed).
    Semicolon,
    /// Runs of spaces or tabs (no empty fields).
    Whitespace,
}

impl Delimiter {
    /// The character between fields (a space for [`Delimiter::Whitespace`]).
    pub fn char(self) -> char {
        match self {
            Delimiter::Tab => '\t',
            Delimiter::Comma => ',',
            Delimiter::Semicolon => ';',
            Delimiter::Whitespace => ' ',
        }
    }
}

/// A plate's CoP per sample as a lab export holds it, undefined where the plate's force is zero
/// (an unloaded plate's CoP cells hold a placeholder, not a point).
pub fn cop_where_loaded(
    cop: impl IntoIterator<Item = Option<Vec3>>,
    force_n: &[Vec3],
) -> Vec<Option<Vec3>> {
    cop.into_iter()
        .zip(force_n)
        .map(|(c, f)| c.filter(|_| *f != [0.0; 3]))
        .collect()
}

/// The fields of one line (a trailing `\r` dropped).
pub fn split_row(line: &str, d: Delimiter) -> Vec<&str> {
    let line = line.strip_suffix('\r').unwrap_or(line);
    match d {
        Delimiter::Tab => line.split('\t').collect(),
        Delimiter::Comma => line.split(',').collect(),
        Delimiter::Semicolon => line.split(';').collect(),
        Delimiter::Whitespace => line.split_ascii_whitespace().collect(),
    }
}

/// The sample rate of a time column, (n − 1)/(last − first), refused unless every step is
/// within 1 % of the first (a time column with gaps or jitter is not one rate); within 1 ppm
/// of a whole number it is taken as that number.
pub fn rate_from_times(path: &Path, first_line: usize, t: &[f64]) -> Result<f64> {
    if t.len() < 2 {
        return Err(IngestError::format(
            path,
            Location::File,
            "at least two samples",
            format!("{}", t.len()),
        ));
    }
    let first = t[1] - t[0];
    for (i, w) in t.windows(2).enumerate() {
        let step = w[1] - w[0];
        if !(first > 0.0) || (step - first).abs() > 0.01 * first + 1e-9 {
            return Err(IngestError::format(
                path,
                Location::Line(first_line + i + 1),
                format!("evenly spaced times ({first:.6} s apart)"),
                format!("a step of {step:.6} s from {} s", w[0]),
            ));
        }
    }
    let rate = (t.len() - 1) as f64 / (t[t.len() - 1] - t[0]);
    // Printed times carry a few decimals: a rate within 1 ppm of a whole number is that number.
    let whole = rate.round();
    Ok(if (rate - whole).abs() < 1e-6 * rate {
        whole
    } else {
        rate
    })
}

/// Test helper of the readers: each corrupted text fails with a message that names the file
/// and contains the expected phrase (a line, column, key or count).
#[cfg(test)]
pub(crate) fn assert_each_error<T: std::fmt::Debug>(
    file: &str,
    cases: &[(String, &str)],
    parse: impl Fn(&str) -> Result<T>,
) {
    for (text, want) in cases {
        let e = parse(text).unwrap_err().to_string();
        assert!(e.contains(want) && e.contains(file), "{want}: {e}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn y_up_maps_to_a_right_handed_z_up_frame() {
        let a = VerticalAxis::Y;
        let (x, y, z) = (
            a.to_z_up([1., 0., 0.]),
            a.to_z_up([0., 1., 0.]),
            a.to_z_up([0., 0., 1.]),
        );
        assert_eq!(y, [0.0, 0.0, 1.0]);
        // x × y = z must hold after the mapping too.
        let cross = [
            x[1] * y[2] - x[2] * y[1],
            x[2] * y[0] - x[0] * y[2],
            x[0] * y[1] - x[1] * y[0],
        ];
        assert_eq!(cross, z);
    }

    #[test]
    fn a_lab_plate_gives_back_its_cop() {
        let p = LabPlate {
            name: "p".into(),
            kind: "test".into(),
            rate_hz: 100.0,
            force_n: vec![[10.0, -5.0, 700.0], [0.0, 0.0, 0.0], [3.0, 2.0, -650.0]],
            cop_m: vec![Some([2.1, 0.3, 0.0]), None, Some([2.3, 0.5, 0.0])],
            torque_nm: vec![[0.0, 0.0, 1.5], [0.0; 3], [0.0, 0.0, -2.0]],
        }
        .into_plate();
        for (k, want) in [(0, [2.1, 0.3]), (2, [2.3, 0.5])] {
            let c = p
                .geometry
                .cop_plate(p.force_n[k], p.moment_nm[k], 20.0)
                .unwrap();
            let lab = p.geometry.point_to_lab(c);
            assert!((lab[0] - want[0]).abs() < 1e-12 && (lab[1] - want[1]).abs() < 1e-12);
        }
        assert!(p.geometry.z_up());
        assert!((p.geometry.centre_m()[0] - 2.2).abs() < 1e-12);
    }

    #[test]
    fn auto_axis_follows_the_largest_force() {
        let plate = |f: Vec3| LabPlate {
            name: String::new(),
            kind: String::new(),
            rate_hz: 1.0,
            force_n: vec![f],
            cop_m: vec![None],
            torque_nm: vec![[0.0; 3]],
        };
        assert_eq!(
            VerticalAxis::Auto.resolve(&[plate([5.0, 700.0, 20.0])]),
            VerticalAxis::Y
        );
        assert_eq!(
            VerticalAxis::Auto.resolve(&[plate([5.0, 20.0, -700.0])]),
            VerticalAxis::Z
        );
        assert_eq!(
            VerticalAxis::Z.resolve(&[plate([5.0, 700.0, 20.0])]),
            VerticalAxis::Z
        );
    }

    #[test]
    fn rates_need_even_steps() {
        let p = Path::new("f.mot");
        assert!((rate_from_times(p, 7, &[0.0, 0.01, 0.02, 0.03]).unwrap() - 100.0).abs() < 1e-9);
        let e = rate_from_times(p, 7, &[0.0, 0.01, 0.03])
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 9"), "{e}");
    }
}
