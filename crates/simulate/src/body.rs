//! A 17-marker human body whose Dempster CoM (ingest's table) is placed exactly on a target.
//!
//! Sagittal model, subject facing +x: feet fixed on the ground, knees flex forward (two-link
//! inverse kinematics), the hips shift back or forth so the CoM stays above the CoP, and
//! beyond full knee extension the heels rise. The upper body is rigid with hanging arms.

use ingest::com::dempster_com;
use ingest::Vec3;

/// Body dimensions, from body height by Winter's (2009) segment-length fractions.
#[derive(Debug, Clone, Copy)]
pub struct Body {
    /// Body height, m.
    pub height_m: f64,
    /// Where the CoP lies (and the CoM sits above in stance): lab x, y (m).
    pub cop_xy_m: [f64; 2],
    /// This body's segment masses relative to Dempster's (`None`: exactly Dempster's). The
    /// true CoM uses them; a marker-based analysis, assuming Dempster, then errs with posture.
    pub mass_scales: Option<[f64; ingest::com::SEGMENT_COUNT]>,
}

/// A pose: knee/heel parameter `q` (hip height above the ankle, m, plus heel rise beyond full
/// extension) and hip fore-aft shift `delta` (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Extension parameter, m.
    pub q: f64,
    /// Hip shift relative to the ankles, m.
    pub delta: f64,
}

impl Body {
    fn ankle_height(&self) -> f64 {
        0.039 * self.height_m
    }
    fn shank(&self) -> f64 {
        0.246 * self.height_m
    }
    fn thigh(&self) -> f64 {
        0.245 * self.height_m
    }
    /// Hip height above the ankle at the end of knee extension (q beyond this raises the heels).
    pub fn q_extended(&self) -> f64 {
        0.995 * (self.shank() + self.thigh())
    }
    /// Ankle x so that the CoP lies 5 % of body height in front of the ankles.
    fn ankle_x(&self) -> f64 {
        self.cop_xy_m[0] - 0.05 * self.height_m
    }

    /// Marker positions (m) of a pose with the feet on the ground, in ingest's landmark order.
    pub fn markers(&self, pose: Pose) -> [Vec3; 17] {
        let h = self.height_m;
        let (y0, ax) = (self.cop_xy_m[1], self.ankle_x());
        let (hip_h, heel) = if pose.q <= self.q_extended() {
            (pose.q, 0.0)
        } else {
            (self.q_extended(), pose.q - self.q_extended())
        };
        let az = self.ankle_height() + heel;
        let hip = [ax + pose.delta, hip_h + az];
        // Knee by the law of cosines, bent forward (+x).
        let (dx, dz) = (hip[0] - ax, hip[1] - az);
        let d = (dx * dx + dz * dz).sqrt();
        let (ls, lt) = (self.shank(), self.thigh());
        let cos_a = ((ls * ls + d * d - lt * lt) / (2.0 * ls * d)).clamp(-1.0, 1.0);
        let (sa, ca) = ((1.0 - cos_a * cos_a).sqrt(), cos_a);
        let (ux, uz) = (dx / d, dz / d);
        let knee = [
            ax + ls * (ux * ca + uz * sa),
            az + ls * (-ux * sa + uz * ca),
        ];
        let (w_sho, w_arm, w_hip, w_knee, w_ank, w_toe) = (
            0.13 * h,
            0.14 * h,
            0.095 * h,
            0.075 * h,
            0.06 * h,
            0.065 * h,
        );
        let sho_z = hip[1] + 0.288 * h;
        let elb_z = sho_z - 0.186 * h;
        let wri_z = elb_z - 0.146 * h;
        let knu_z = wri_z - 0.054 * h;
        let toe = [ax + 0.11 * h, 0.01];
        let p = |x: f64, side: f64, w: f64, z: f64| [x, y0 + side * w, z];
        [
            [hip[0], y0, sho_z + 0.118 * h],
            p(hip[0], 1.0, w_sho, sho_z),
            p(hip[0], -1.0, w_sho, sho_z),
            p(hip[0], 1.0, w_arm, elb_z),
            p(hip[0], -1.0, w_arm, elb_z),
            p(hip[0] + 0.01, 1.0, w_arm, wri_z),
            p(hip[0] + 0.01, -1.0, w_arm, wri_z),
            p(hip[0] + 0.02, 1.0, w_arm, knu_z),
            p(hip[0] + 0.02, -1.0, w_arm, knu_z),
            p(hip[0], 1.0, w_hip, hip[1]),
            p(hip[0], -1.0, w_hip, hip[1]),
            p(knee[0], 1.0, w_knee, knee[1]),
            p(knee[0], -1.0, w_knee, knee[1]),
            p(ax, 1.0, w_ank, az),
            p(ax, -1.0, w_ank, az),
            p(toe[0], 1.0, w_toe, toe[1]),
            p(toe[0], -1.0, w_toe, toe[1]),
        ]
    }

    /// The true CoM (m) of a pose (Dempster's, or with this body's segment masses).
    pub fn com(&self, pose: Pose) -> Vec3 {
        match &self.mass_scales {
            None => dempster_com(&self.markers(pose)),
            Some(k) => ingest::com::scaled_com(&self.markers(pose), k),
        }
    }

    /// The pose whose CoM is at height `z` directly above the CoP (feet on the ground), by a
    /// 2-D Newton iteration from `start`; converges to 1e-12 m.
    pub fn solve(&self, z: f64, start: Pose) -> Pose {
        let mut p = start;
        let target = [self.cop_xy_m[0], z];
        for _ in 0..50 {
            let c = self.com(p);
            let r = [c[0] - target[0], c[2] - target[1]];
            if r[0].abs() < 1e-13 && r[1].abs() < 1e-13 {
                break;
            }
            let e = 1e-7;
            let cq = self.com(Pose { q: p.q + e, ..p });
            let cd = self.com(Pose {
                delta: p.delta + e,
                ..p
            });
            let j = [
                [(cq[0] - c[0]) / e, (cd[0] - c[0]) / e],
                [(cq[2] - c[2]) / e, (cd[2] - c[2]) / e],
            ];
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            let dq = (j[1][1] * r[0] - j[0][1] * r[1]) / det;
            let dd = (-j[1][0] * r[0] + j[0][0] * r[1]) / det;
            p = Pose {
                q: p.q - dq,
                delta: p.delta - dd,
            };
        }
        p
    }

    /// A starting pose for [`Body::solve`].
    pub fn initial_pose(&self) -> Pose {
        Pose {
            q: 0.95 * self.q_extended(),
            delta: 0.0,
        }
    }

    /// CoM height with the legs at a fraction of full extension (CoM above the CoP).
    pub fn height_at_extension(&self, fraction: f64) -> f64 {
        let mut p = Pose {
            q: fraction * self.q_extended(),
            delta: 0.0,
        };
        for _ in 0..30 {
            let c = self.com(p);
            let cd = self.com(Pose {
                delta: p.delta + 1e-7,
                ..p
            });
            p.delta -= (c[0] - self.cop_xy_m[0]) / ((cd[0] - c[0]) / 1e-7);
        }
        self.com(p)[2]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solved_pose_puts_the_com_on_target_over_the_whole_range() {
        let b = Body {
            height_m: 1.78,
            cop_xy_m: [0.3, 0.2],
            mass_scales: None,
        };
        let mut pose = b.initial_pose();
        let top = b.height_at_extension(1.0) + 0.03;
        for i in 0..=60 {
            let z = 0.55 + (top - 0.55) * i as f64 / 60.0;
            pose = b.solve(z, pose);
            let c = b.com(pose);
            assert!(
                (c[2] - z).abs() < 1e-9 && (c[0] - 0.3).abs() < 1e-9 && (c[1] - 0.2).abs() < 1e-12,
                "z {z}: {c:?}"
            );
            let m = b.markers(pose);
            assert!(
                m[15][2] == 0.01 && m[16][2] == 0.01,
                "toes stay on the ground"
            );
        }
    }
}
