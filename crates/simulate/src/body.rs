//! A 17-marker human body whose Dempster CoM is placed exactly on a target.
//!
//! Sagittal model, subject facing +x: feet fixed on the ground, knees flex forward (two-link
//! inverse kinematics), the hips shift back or forth so the CoM stays above the CoP, and
//! beyond full knee extension the heels rise. The upper body is rigid with hanging arms.
//!
//! The body's CoM is computed here from Dempster's segment table on its own (not through
//! `ingest::com`), so a marker CoM read back by ingest checks ingest's table and landmark
//! mapping against an independent copy instead of against itself.

use ingest::Vec3;

// The landmarks' places in the markers' order (`ingest::com::LANDMARKS`, the order the marker
// files are written in; a test checks each name).
const HEAD: usize = 0;
const SHOULDERS: [usize; 2] = [1, 2];
const ELBOWS: [usize; 2] = [3, 4];
const WRISTS: [usize; 2] = [5, 6];
const KNUCKLES: [usize; 2] = [7, 8];
const TROCHANTERS: [usize; 2] = [9, 10];
const KNEES: [usize; 2] = [11, 12];
const ANKLES: [usize; 2] = [13, 14];
const TOES: [usize; 2] = [15, 16];

/// One end of a segment: a landmark, or the midpoint of a left and right one.
#[derive(Clone, Copy)]
enum End {
    At(usize),
    Between([usize; 2]),
}

/// Dempster's segments as Winter (2009, Table 4.1) gives them: (proximal end, distal end,
/// fraction of body mass, CoM distance from the proximal end as a fraction of the length).
/// Head and neck (CoM at the head landmark), trunk (trochanters to shoulders), then per side
/// upper arm, forearm, hand, thigh, shank, foot. The fractions sum to 1.
const DEMPSTER: [(End, End, f64, f64); 14] = [
    (End::Between(SHOULDERS), End::At(HEAD), 0.081, 1.0),
    (
        End::Between(TROCHANTERS),
        End::Between(SHOULDERS),
        0.497,
        0.5,
    ),
    (End::At(SHOULDERS[0]), End::At(ELBOWS[0]), 0.028, 0.436),
    (End::At(SHOULDERS[1]), End::At(ELBOWS[1]), 0.028, 0.436),
    (End::At(ELBOWS[0]), End::At(WRISTS[0]), 0.016, 0.430),
    (End::At(ELBOWS[1]), End::At(WRISTS[1]), 0.016, 0.430),
    (End::At(WRISTS[0]), End::At(KNUCKLES[0]), 0.006, 0.506),
    (End::At(WRISTS[1]), End::At(KNUCKLES[1]), 0.006, 0.506),
    (End::At(TROCHANTERS[0]), End::At(KNEES[0]), 0.100, 0.433),
    (End::At(TROCHANTERS[1]), End::At(KNEES[1]), 0.100, 0.433),
    (End::At(KNEES[0]), End::At(ANKLES[0]), 0.0465, 0.433),
    (End::At(KNEES[1]), End::At(ANKLES[1]), 0.0465, 0.433),
    (End::At(ANKLES[0]), End::At(TOES[0]), 0.0145, 0.5),
    (End::At(ANKLES[1]), End::At(TOES[1]), 0.0145, 0.5),
];

/// Number of segments of the body.
pub const SEGMENT_COUNT: usize = DEMPSTER.len();

/// The whole-body CoM of landmark positions `p`: Σ m_s (a_s + c_s (b_s − a_s)) over the
/// segments, each mass times its scale in `scales` and renormalised when scales are given.
fn segment_com(p: &[Vec3; 17], scales: Option<&[f64; SEGMENT_COUNT]>) -> Vec3 {
    let at = |e: End| match e {
        End::At(i) => p[i],
        End::Between([i, j]) => std::array::from_fn(|k| (p[i][k] + p[j][k]) * 0.5),
    };
    let mut c = [0.0; 3];
    let mut total = 0.0;
    for (s, &(proximal, distal, mass, from_proximal)) in DEMPSTER.iter().enumerate() {
        let w = scales.map_or(mass, |k| mass * k[s]);
        let (a, b) = (at(proximal), at(distal));
        for k in 0..3 {
            c[k] += (a[k] + (b[k] - a[k]) * from_proximal) * w;
        }
        total += w;
    }
    match scales {
        None => c,
        Some(_) => c.map(|v| v / total),
    }
}

/// Body dimensions, from body height by Winter's (2009) segment-length fractions.
#[derive(Debug, Clone, Copy)]
pub struct Body {
    /// Body height, m.
    pub height_m: f64,
    /// Where the CoP lies (and the CoM sits above in stance): lab x, y (m).
    pub cop_xy_m: [f64; 2],
    /// This body's segment masses relative to Dempster's (`None`: exactly Dempster's). The
    /// true CoM uses them; a marker-based analysis, assuming Dempster, then errs with posture.
    pub mass_scales: Option<[f64; SEGMENT_COUNT]>,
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

    /// Marker positions (m) of a pose with the feet on the ground, in `ingest::com::LANDMARKS` order.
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
        segment_com(&self.markers(pose), self.mass_scales.as_ref())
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
    fn the_table_is_dempsters_and_the_landmarks_are_ingests() {
        let total: f64 = DEMPSTER.iter().map(|s| s.2).sum();
        assert!((total - 1.0).abs() < 1e-12, "{total}");
        // The places are the landmarks the files name there.
        let names = ingest::com::LANDMARKS;
        assert_eq!(names[HEAD], "head");
        for (side, k) in [("left", 0), ("right", 1)] {
            for (place, what) in [
                (SHOULDERS, "shoulder"),
                (ELBOWS, "elbow"),
                (WRISTS, "wrist"),
                (KNUCKLES, "knuckle"),
                (TROCHANTERS, "trochanter"),
                (KNEES, "knee"),
                (ANKLES, "ankle"),
                (TOES, "toe"),
            ] {
                assert_eq!(names[place[k]], format!("{side}_{what}"));
            }
        }
        // A hand-made posture: every landmark's height is its index, all at x = y = 0; the CoM
        // height is then Σ m (a + c (b − a)) by hand.
        let p: [Vec3; 17] = std::array::from_fn(|i| [0.0, 0.0, i as f64]);
        let by_hand = 0.081 * 0.0
            + 0.497 * (9.5 + 0.5 * (1.5 - 9.5))
            + 0.028 * (1.0 + 0.436 * 2.0)
            + 0.028 * (2.0 + 0.436 * 2.0)
            + 0.016 * (3.0 + 0.430 * 2.0)
            + 0.016 * (4.0 + 0.430 * 2.0)
            + 0.006 * (5.0 + 0.506 * 2.0)
            + 0.006 * (6.0 + 0.506 * 2.0)
            + 0.100 * (9.0 + 0.433 * 2.0)
            + 0.100 * (10.0 + 0.433 * 2.0)
            + 0.0465 * (11.0 + 0.433 * 2.0)
            + 0.0465 * (12.0 + 0.433 * 2.0)
            + 0.0145 * (13.0 + 0.5 * 2.0)
            + 0.0145 * (14.0 + 0.5 * 2.0);
        assert!((segment_com(&p, None)[2] - by_hand).abs() < 1e-12);
        // Scales of 2 on every segment change nothing (renormalised).
        assert!((segment_com(&p, Some(&[2.0; SEGMENT_COUNT]))[2] - by_hand).abs() < 1e-12);
    }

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
