//! Force-plate geometry, the plate frame, and the centre of pressure (docs/method.md §3).
//!
//! Plate frame: origin at the centre of the four corners (on the surface), x towards the
//! `POSX` corners, y towards the `POSY` corners, z = x × y (up or down, as the corners say).
//! Forces and moments of a [`ForcePlate`] are in this frame, moments about the sensor origin
//! at `(a, b, c)` in plate coordinates, c on the side of the surface away from the subject.
//!
//! CoP on the surface: `px = a − (My + c·Fx)/Fz`, `py = b + (Mx − c·Fy)/Fz`.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// A 3-vector as stored in recordings (lab or plate frame, SI units). Geometry is done with
/// nalgebra's [`Vector3`]: [`v3`] converts, `.into()` converts back.
pub type Vec3 = [f64; 3];

/// A stored 3-vector as an nalgebra vector.
pub fn v3(a: Vec3) -> Vector3<f64> {
    Vector3::from(a)
}

/// Units of exported moments (QTM versions differ).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum MomentUnit {
    /// Newton-metres.
    #[default]
    NewtonMetre,
    /// Newton-millimetres.
    NewtonMillimetre,
}

impl MomentUnit {
    /// Factor that converts a value in this unit to N·m.
    pub fn to_nm(self) -> f64 {
        match self {
            MomentUnit::NewtonMetre => 1.0,
            MomentUnit::NewtonMillimetre => 1e-3,
        }
    }
}

/// Geometry of one plate in the lab.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlateGeometry {
    /// Corners in the lab frame (m), in the order +x+y, −x+y, −x−y, +x−y of the plate frame.
    pub corners_m: [Vec3; 4],
    /// Sensor origin in plate coordinates (m); its z lies away from the subject.
    pub origin_m: Vec3,
}

impl PlateGeometry {
    /// The moment about the sensor origin of a force applied at a point in plate coordinates,
    /// (p − origin) × F, N·m.
    pub fn moment_about_origin(&self, point_plate_m: Vec3, force_n: Vec3) -> Vec3 {
        (v3(point_plate_m) - v3(self.origin_m))
            .cross(&v3(force_n))
            .into()
    }

    /// Centre of the corners (the plate frame's origin) in the lab (m).
    pub fn centre_m(&self) -> Vec3 {
        let c = self.corners_m.map(v3);
        (((c[0] + c[1]) + (c[2] + c[3])) * 0.25).into()
    }

    /// Plate axes in lab coordinates: columns x, y, z of the rotation plate → lab.
    ///
    /// As ezc3d: x along corner 2 → corner 1 (−x+y → +x+y), y along corner 4 → corner 1
    /// (+x−y → +x+y), z = x × y, then y = z × x, all normalised.
    pub fn axes(&self) -> [Vec3; 3] {
        let r = self.rotation();
        [0, 1, 2].map(|k| r.column(k).into_owned().into())
    }

    /// The rotation plate → lab, columns the plate axes x, y, z in lab coordinates (see
    /// [`Self::axes`]).
    pub fn rotation(&self) -> Matrix3<f64> {
        let c = self.corners_m.map(v3);
        let ex = unit(c[0] - c[1]);
        let ez = unit(ex.cross(&(c[0] - c[3])));
        let ey = ez.cross(&ex);
        Matrix3::from_columns(&[ex, ey, ez])
    }

    /// Whether the plate's z axis points up in the lab (lab z up).
    pub fn z_up(&self) -> bool {
        self.rotation()[(2, 2)] >= 0.0
    }

    /// Rotates a plate-frame vector into lab axes.
    pub fn to_lab(&self, v: Vec3) -> Vec3 {
        self.frame().to_lab(v)
    }

    /// The plate frame in the lab, computed once for per-sample conversions.
    pub fn frame(&self) -> PlateFrame {
        PlateFrame {
            rotation: self.rotation(),
            centre: v3(self.centre_m()),
        }
    }

    /// Rotates a lab vector into plate axes.
    pub fn to_plate(&self, v: Vec3) -> Vec3 {
        self.frame().to_plate(v)
    }

    /// Builds the sensor origin from a stored offset whose z sign varies between files.
    pub fn with_offset(corners_m: [Vec3; 4], offset_m: Vec3) -> Self {
        let mut g = PlateGeometry {
            corners_m,
            origin_m: [offset_m[0], offset_m[1], 0.0],
        };
        let depth = offset_m[2].abs();
        g.origin_m[2] = if g.z_up() { -depth } else { depth };
        g
    }

    /// CoP on the surface in plate coordinates (m) from plate-frame F (N) and M (N·m), or
    /// `None` when |Fz| is below `min_force_n`.
    pub fn cop_plate(&self, f: Vec3, m: Vec3, min_force_n: f64) -> Option<Vec3> {
        if !(f[2].abs() >= min_force_n) {
            return None;
        }
        let [a, b, c] = self.origin_m;
        Some([
            a - (m[1] + c * f[0]) / f[2],
            b + (m[0] - c * f[1]) / f[2],
            0.0,
        ])
    }

    /// Converts a plate-frame point to the lab (m).
    pub fn point_to_lab(&self, p: Vec3) -> Vec3 {
        self.frame().point_to_lab(p)
    }
}

/// A plate's rotation into the lab and its centre there ([`PlateGeometry::frame`]).
#[derive(Debug, Clone, Copy)]
pub struct PlateFrame {
    /// Rotation plate → lab.
    rotation: Matrix3<f64>,
    /// The plate frame's origin in the lab, m.
    centre: Vector3<f64>,
}

impl PlateFrame {
    /// Rotates a plate-frame vector into lab axes.
    pub fn to_lab(&self, v: Vec3) -> Vec3 {
        (self.rotation * v3(v)).into()
    }

    /// Converts a plate-frame point to the lab (m).
    pub fn point_to_lab(&self, p: Vec3) -> Vec3 {
        (self.centre + v3(self.to_lab(p))).into()
    }

    /// Rotates a lab vector into plate axes.
    pub fn to_plate(&self, v: Vec3) -> Vec3 {
        self.rotation.tr_mul(&v3(v)).into()
    }

    /// Converts a lab point to plate coordinates (m).
    pub fn point_to_plate(&self, p: Vec3) -> Vec3 {
        self.to_plate((v3(p) - self.centre).into())
    }
}

fn unit(v: Vector3<f64>) -> Vector3<f64> {
    let n = v.norm();
    if n > 0.0 {
        v * (1.0 / n)
    } else {
        v
    }
}

/// The recording of one plate: forces and moments in the plate frame.
#[derive(Debug, Clone)]
pub struct ForcePlate {
    /// Name (e.g. `Force-plate 1`).
    pub name: String,
    /// Plate type or model text as exported (e.g. `Kistler 9287CA`, `C3D TYPE-3`).
    pub kind: String,
    /// Sample rate in Hz.
    pub rate_hz: f64,
    /// Geometry.
    pub geometry: PlateGeometry,
    /// Force on the plate's surface per sample, plate frame (N).
    pub force_n: Vec<Vec3>,
    /// Moment about the sensor origin per sample, plate frame (N·m).
    pub moment_nm: Vec<Vec3>,
    /// CoP as exported by the acquisition software, plate frame (m), when present.
    pub exported_cop_m: Option<Vec<Option<Vec3>>>,
}

impl ForcePlate {
    /// Number of samples.
    pub fn samples(&self) -> usize {
        self.force_n.len()
    }

    /// Duration in seconds.
    pub fn duration_s(&self) -> f64 {
        self.samples() as f64 / self.rate_hz
    }

    /// The CoP per sample in the lab frame (m), from force and moment; `None` below
    /// `min_force_n` of vertical force ([`PlateGeometry::cop_plate`]).
    pub fn cop_lab_m(&self, min_force_n: f64) -> Vec<Option<Vec3>> {
        let frame = self.geometry.frame();
        self.force_n
            .iter()
            .zip(&self.moment_nm)
            .map(|(f, m)| {
                self.geometry
                    .cop_plate(*f, *m, min_force_n)
                    .map(|c| frame.point_to_lab(c))
            })
            .collect()
    }

    /// Short spikes of the force magnitude: runs of at most [`SPIKE_MAX_SAMPLES`] samples that
    /// stand more than [`SPIKE_MIN_N`] above the median of their ±4 neighbours and above
    /// twice the largest median-filtered force of the recording (a body's impact peaks do
    /// neither). Each is (first sample, samples, peak force in N).
    pub fn spikes(&self) -> Vec<(usize, usize, f64)> {
        let mag: Vec<f64> = self
            .force_n
            .iter()
            .map(|f| (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt())
            .collect();
        let n = mag.len();
        if n < 2 * SPIKE_HALF_WINDOW + 1 {
            return Vec::new();
        }
        let smooth: Vec<f64> = (0..n)
            .map(|i| {
                let (a, b) = (
                    i.saturating_sub(SPIKE_HALF_WINDOW),
                    (i + SPIKE_HALF_WINDOW + 1).min(n),
                );
                base::numeric::median(&mag[a..b]).unwrap_or(mag[i])
            })
            .collect();
        let ceiling = 2.0 * smooth.iter().copied().fold(0.0, f64::max);
        let high: Vec<bool> = (0..n)
            .map(|i| mag[i] - smooth[i] > SPIKE_MIN_N && mag[i] > ceiling)
            .collect();
        let mut out = Vec::new();
        let mut i = 0;
        while i < n {
            if !high[i] {
                i += 1;
                continue;
            }
            let start = i;
            while i < n && high[i] {
                i += 1;
            }
            if i - start <= SPIKE_MAX_SAMPLES {
                let peak = mag[start..i].iter().copied().fold(0.0, f64::max);
                out.push((start, i - start, peak));
            }
        }
        out
    }
}

/// Half width of the median window of [`ForcePlate::spikes`], samples.
const SPIKE_HALF_WINDOW: usize = 4;
/// Longest run [`ForcePlate::spikes`] reports as a spike, samples.
pub const SPIKE_MAX_SAMPLES: usize = 3;
/// Least height of a spike above its neighbours' median, N.
pub const SPIKE_MIN_N: f64 = 500.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_spikes_are_found_and_impact_peaks_are_not() {
        // Hops: 0.25 s of a half-sine of 2 kN with a 1.2 kN impact transient of 5 ms at its
        // start, 0.15 s of flight, at 1 kHz.
        let mut f: Vec<Vec3> = Vec::new();
        for _ in 0..6 {
            for k in 0..250 {
                let t = k as f64 / 250.0;
                let impact = if (5..10).contains(&k) { 1200.0 } else { 0.0 };
                f.push([0.0, 0.0, 2000.0 * (std::f64::consts::PI * t).sin() + impact]);
            }
            f.extend(std::iter::repeat_n([0.0, 0.0, 0.0], 150));
        }
        let mut plate = ForcePlate {
            name: "p".into(),
            kind: "test".into(),
            rate_hz: 1000.0,
            geometry: level_plate(),
            moment_nm: vec![[0.0; 3]; f.len()],
            force_n: f,
            exported_cop_m: None,
        };
        assert!(plate.spikes().is_empty(), "{:?}", plate.spikes());
        plate.force_n[700][2] = 990e3;
        plate.force_n[1500][2] = -50e3;
        plate.force_n[1501][2] = -48e3;
        assert_eq!(
            plate
                .spikes()
                .iter()
                .map(|s| (s.0, s.1))
                .collect::<Vec<_>>(),
            vec![(700, 1), (1500, 2)]
        );
    }

    fn level_plate() -> PlateGeometry {
        PlateGeometry::with_offset(
            [
                [0.6, 0.4, 0.0],
                [0.0, 0.4, 0.0],
                [0.0, 0.0, 0.0],
                [0.6, 0.0, 0.0],
            ],
            [0.01, -0.02, 0.05],
        )
    }

    #[test]
    fn axes_and_origin_follow_the_corners() {
        let g = level_plate();
        let [ex, ey, ez] = g.axes();
        assert_eq!(
            (ex, ey, ez),
            ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0])
        );
        assert_eq!(g.centre_m(), [0.3, 0.2, 0.0]);
        assert_eq!(g.origin_m, [0.01, -0.02, -0.05]);
    }

    #[test]
    fn cop_inverts_the_moment_of_a_known_force() {
        // Force (30, -20, 700) N at surface point (0.12, -0.07) m; moment about the sensor origin.
        let g = level_plate();
        let p = [0.12, -0.07, 0.0];
        let f = [30.0, -20.0, 700.0];
        let m = g.moment_about_origin(p, f);
        let cop = g.cop_plate(f, m, 10.0).unwrap();
        assert!((cop[0] - 0.12).abs() < 1e-12 && (cop[1] + 0.07).abs() < 1e-12);
        assert!(g.cop_plate([0.0, 0.0, 5.0], m, 10.0).is_none());
    }

    #[test]
    fn z_down_plate_puts_the_sensor_below_the_surface_in_the_lab() {
        // Corners listed so that z = x × y points down.
        let g = PlateGeometry::with_offset(
            [
                [0.6, 0.0, 0.0],
                [0.0, 0.0, 0.0],
                [0.0, 0.4, 0.0],
                [0.6, 0.4, 0.0],
            ],
            [0.0, 0.0, -0.04],
        );
        assert!(!g.z_up());
        assert_eq!(g.origin_m[2], 0.04);
        let o_lab = g.point_to_lab(g.origin_m);
        assert!((o_lab[2] + 0.04).abs() < 1e-12);
        let p = [0.1, 0.05, 0.0];
        let f = [5.0, 3.0, -600.0];
        let m = g.moment_about_origin(p, f);
        let cop = g.cop_plate(f, m, 10.0).unwrap();
        assert!((cop[0] - 0.1).abs() < 1e-12 && (cop[1] - 0.05).abs() < 1e-12);
    }
}
