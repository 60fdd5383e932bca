//! Synthetic hopping trials: a VLS hopper driving the 17-marker body and a force plate, with
//! quiet standing, a launch, N hops, a landing, realism switches and the ground truth.

use crate::body::Body;
use crate::hopper::{Hopper, Profile, Stance};
use crate::ode::Tolerances;
use crate::rng::Rng;
use ingest::plate::Vec3;
use serde::{Deserialize, Serialize};

/// Gravity of the simulated world, m/s²: the analysis' default `ingest.gravity_m_s2`, stated
/// here on its own so the truth does not take it from the code it checks.
pub const G: f64 = 9.81;

/// Family of stance profiles for the hops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProfileKind {
    /// Constant stiffness and rest length (SLIP).
    Slip,
    /// Stiffness falling and rest length rising linearly (thesis eq. 2.2).
    Linear,
    /// Bell-shaped stiffness with a rising rest length.
    Bell,
}

/// A subject's hopping strategy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// Single force peak, spring-like bouncing.
    Bounce,
    /// Double force peak: a mid-stance stiffness dip and a push-off (thesis, 1.2 Hz).
    DoublePeak,
}

/// How the subject stands on the plates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PlateLayout {
    /// Both feet on one 600 × 400 mm plate (default).
    #[default]
    One,
    /// One foot on each of two 600 × 400 mm plates side by side ([`SECOND_PLATE_CORNERS_M`]),
    /// the feet 0.2 m apart and each carrying half the force; each plate has its own noise,
    /// offset (plate 2: 1.2 × `plate_offset_n`) and drift (plate 2: 0.5 × `drift_n_per_s`), so
    /// that only plates zeroed one by one sum to zero in flight. Written as QTM or C3D only.
    OneFootEach,
}

/// Realism switches; zero switches a disturbance off.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Realism {
    /// Marker noise SD per coordinate, m (default 0.0005).
    pub marker_noise_m: f64,
    /// Force noise SD per channel, N (default 2).
    pub force_noise_n: f64,
    /// Constant vertical plate offset, N (default 0).
    pub plate_offset_n: f64,
    /// Linear drift of the vertical channel, N/s (default 0).
    pub drift_n_per_s: f64,
    /// 50 Hz mains hum amplitude on all force channels, N (default 0).
    pub hum_n: f64,
    /// Number of short (10 ms) marker gaps (default 0).
    pub short_gaps: usize,
    /// Length of one long gap in LKNE during hopping, s (default 0: none).
    pub long_gap_s: f64,
    /// A marker left out of the export entirely (default none).
    pub missing_marker: Option<String>,
    /// Marker frame rate, Hz (default 1000).
    pub marker_rate_hz: f64,
    /// SD of each segment's mass relative to Dempster's (default 0: the body is Dempster's).
    /// Drawn per body ([`TrialSpec::body_seed`]: one per subject of a cohort); the marker CoM
    /// then errs with posture, as in real people
    /// (segment masses differ from Dempster's by 10–20 %).
    #[serde(default)]
    pub segment_mass_sd: f64,
    /// Force sample rate, Hz (default 1000).
    pub force_rate_hz: f64,
    /// Skin markers sliding with posture: the hip and knee markers move down by this much per
    /// 10 % of leg shortening from full extension, m (default 0).
    #[serde(default)]
    pub posture_marker_error_m: f64,
    /// Soft-tissue wobble after each touchdown: the shoulder, hip and knee markers oscillate
    /// vertically at 12 Hz with this amplitude, decaying in 40 ms, m (default 0).
    #[serde(default)]
    pub wobble_m: f64,
    /// Legs tucked in flight: the hip-to-ankle length shortens by up to this much at mid-flight
    /// (the CoM stays ballistic, the feet rise), m (default 0).
    #[serde(default)]
    pub tuck_m: f64,
    /// One plate, or one per foot (default one).
    #[serde(default)]
    pub plates: PlateLayout,
    /// The leg leans sideways by this angle in every hop stance, degrees (default 0): the CoP
    /// sits CoM height × tan θ beside the CoM while the force stays vertical (the CoM moves
    /// vertically only), so the leg force F∥ = Fz·cos θ ≠ Fz and F⊥ = Fz·sin θ. The truth is
    /// the leg's: L = z/cos θ, F∥ = Fz·cos θ, k·cos²θ, l0/cos θ (quiet standing, launch and
    /// landing stay upright).
    #[serde(default)]
    pub lean_deg: f64,
}

impl Default for Realism {
    fn default() -> Self {
        Realism {
            marker_noise_m: 0.0005,
            force_noise_n: 2.0,
            plate_offset_n: 0.0,
            drift_n_per_s: 0.0,
            hum_n: 0.0,
            short_gaps: 0,
            long_gap_s: 0.0,
            missing_marker: None,
            marker_rate_hz: 1000.0,
            force_rate_hz: 1000.0,
            segment_mass_sd: 0.0,
            posture_marker_error_m: 0.0,
            wobble_m: 0.0,
            tuck_m: 0.0,
            plates: PlateLayout::One,
            lean_deg: 0.0,
        }
    }
}

impl Realism {
    /// A lab's disturbances (`legspring simulate --realism lab`): segment masses 15 % off
    /// Dempster's, markers sliding 5 mm per 10 % of leg shortening and wobbling 3 mm after
    /// impact, 1 mm marker noise at 200 Hz, legs tucked 5 cm in flight, one foot on each of two
    /// plates reading 10 and 12 N in flight and drifting 0.5 and 0.25 N/s, 1.4 N noise on each
    /// (2 N in their sum), 1 N of hum, and the leg leaning 3° in stance.
    pub fn lab() -> Self {
        Realism {
            marker_noise_m: 0.001,
            // 2 N in the two plates' sum.
            force_noise_n: 2.0 / std::f64::consts::SQRT_2,
            plate_offset_n: 10.0,
            drift_n_per_s: 0.5,
            hum_n: 1.0,
            marker_rate_hz: 200.0,
            segment_mass_sd: 0.15,
            posture_marker_error_m: 0.005,
            wobble_m: 0.003,
            tuck_m: 0.05,
            plates: PlateLayout::OneFootEach,
            lean_deg: 3.0,
            ..Realism::default()
        }
    }

    /// No noise and no disturbances at all (exact data).
    pub fn exact() -> Self {
        Realism {
            marker_noise_m: 0.0,
            force_noise_n: 0.0,
            ..Realism::default()
        }
    }
}

/// Everything that defines one synthetic trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialSpec {
    /// Body mass, kg.
    pub mass_kg: f64,
    /// Body height, m.
    pub height_m: f64,
    /// Target hop frequency, Hz.
    pub frequency_hz: f64,
    /// Target contact time, s.
    pub contact_time_s: f64,
    /// Profile family.
    pub profile: ProfileKind,
    /// Strategy.
    pub strategy: Strategy,
    /// Trial length, s.
    pub seconds: f64,
    /// Quiet standing at the start (and at least this much at the end), s.
    pub quiet_s: f64,
    /// Relative hop-to-hop SD of stiffness (default 0.02).
    pub hop_variability: f64,
    /// Random seed.
    pub seed: u64,
    /// Seed of the subject's body (its segment masses): one per subject in a cohort, so a
    /// person's body does not change between trials; `None` draws it from [`Self::seed`].
    pub body_seed: Option<u64>,
    /// Disturbances.
    pub realism: Realism,
}

impl Default for TrialSpec {
    fn default() -> Self {
        TrialSpec {
            mass_kg: 75.0,
            height_m: 1.78,
            frequency_hz: 2.2,
            contact_time_s: 0.29,
            profile: ProfileKind::Linear,
            strategy: Strategy::Bounce,
            seconds: 30.0,
            quiet_s: 5.0,
            hop_variability: 0.02,
            seed: 1,
            body_seed: None,
            realism: Realism::default(),
        }
    }
}

/// Errors of the simulator.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// No periodic hop exists for the requested parameters.
    #[error("no periodic hop for {what}: {reason}")]
    NoPeriodicHop {
        /// The condition.
        what: String,
        /// Why.
        reason: String,
    },
    /// The trial is too short for the requested hopping.
    #[error("trial of {seconds} s is too short for quiet standing, launch, hops and landing")]
    TooShort {
        /// Requested length.
        seconds: f64,
    },
    /// Two conditions of a cohort would write the same files.
    #[error("conditions `{first}` and `{second}` are the same condition (label `{label}`): each condition may appear once")]
    DuplicateCondition {
        /// The first spelling.
        first: String,
        /// The second spelling.
        second: String,
        /// Their common label.
        label: String,
    },
    /// The trial cannot be written in the format asked for.
    #[error("cannot write this trial in that format: {0}")]
    Format(String),
    /// Writing failed.
    #[error("{path}: cannot write")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
}

/// One hop stance of the truth: model parameters at the 100 normalised samples (the arrays
/// go to `truth.csv`, the rest to `truth.json`).
#[derive(Debug, Clone, Serialize)]
pub struct TruthStance {
    /// Hop number (0-based, launch and landing excluded).
    pub hop: usize,
    /// Touchdown time, s.
    pub touchdown_s: f64,
    /// Takeoff time, s.
    pub takeoff_s: f64,
    /// The hop's dimensionless profile (units of l_TD, √(l_TD/g)).
    pub profile: Profile,
    /// Leg length L/l_init at the 100 samples.
    #[serde(skip_serializing)]
    pub leg_length: Vec<f64>,
    /// Leg force F/BW.
    #[serde(skip_serializing)]
    pub force: Vec<f64>,
    /// Model stiffness k·l_init/(m g).
    #[serde(skip_serializing)]
    pub stiffness: Vec<f64>,
    /// Model rest length l0/l_init.
    #[serde(skip_serializing)]
    pub rest_length: Vec<f64>,
    /// Secant stiffness −ΔF/ΔL of each pair (both samples of a pair carry it).
    #[serde(skip_serializing)]
    pub secant_stiffness: Vec<f64>,
    /// Secant rest length L + F/K of each pair.
    #[serde(skip_serializing)]
    pub secant_rest_length: Vec<f64>,
    /// Kinetic energy ½V², V = (dL/dt)/√(g l_init).
    #[serde(skip_serializing)]
    pub e_kin: Vec<f64>,
    /// Potential energy L.
    #[serde(skip_serializing)]
    pub e_pot: Vec<f64>,
}

/// A contact (launch, hop or landing) in the truth.
#[derive(Debug, Clone, Serialize)]
pub struct TruthContact {
    /// `launch`, `hop` or `landing`.
    pub kind: String,
    /// Touchdown time, s (0 for the launch: the subject stands from the start).
    pub touchdown_s: f64,
    /// Takeoff time, s (trial end for the landing).
    pub takeoff_s: f64,
}

/// Ground truth of a synthetic trial.
#[derive(Debug, Clone, Serialize)]
pub struct Truth {
    /// The specification it came from.
    pub spec: TrialSpec,
    /// Body weight m·g, N.
    pub body_weight_n: f64,
    /// Body mass, kg.
    pub body_mass_kg: f64,
    /// Quiet-standing CoM height, m.
    pub l_init_m: f64,
    /// Touchdown CoM height (leg length at touchdown), m.
    pub l_td_m: f64,
    /// Actual hop frequency, Hz.
    pub hop_frequency_hz: f64,
    /// Every contact in time order.
    pub contacts: Vec<TruthContact>,
    /// Hop stances with normalised profiles.
    pub stances: Vec<TruthStance>,
}

/// A simulated trial: sampled signals plus the truth.
pub struct Synthetic {
    /// Marker names written.
    pub marker_names: Vec<String>,
    /// Per marker frame: per marker position in m (`None`: missing sample).
    pub markers_m: Vec<Vec<Option<Vec3>>>,
    /// Force channel readings per sample (plate frame = lab frame here): F (N), M (N·m).
    pub force_n: Vec<Vec3>,
    /// Moments about the sensor origin, N·m.
    pub moment_nm: Vec<Vec3>,
    /// The second plate's force and moment readings, as `force_n` and `moment_nm`
    /// ([`PlateLayout::OneFootEach`]; `None` on one plate).
    pub second_plate: Option<(Vec<Vec3>, Vec<Vec3>)>,
    /// Exact CoM per force sample, m.
    pub com_m: Vec<Vec3>,
    /// Ground truth.
    pub truth: Truth,
}

/// The plate: 600 × 400 mm, lab origin at its −x−y corner, sensor origin 40 mm below.
pub const PLATE_CORNERS_M: [Vec3; 4] = [
    [0.6, 0.4, 0.0],
    [0.0, 0.4, 0.0],
    [0.0, 0.0, 0.0],
    [0.6, 0.0, 0.0],
];
/// Sensor origin in plate coordinates (m).
pub const PLATE_ORIGIN_M: Vec3 = [0.0, 0.0, -0.04];
/// The second plate of [`PlateLayout::OneFootEach`]: beside the first, along +y (sensor origin
/// as the first's).
pub const SECOND_PLATE_CORNERS_M: [Vec3; 4] = [
    [0.6, 0.8, 0.0],
    [0.0, 0.8, 0.0],
    [0.0, 0.4, 0.0],
    [0.6, 0.4, 0.0],
];

/// Where the subject stands, m: above the plate's centre on one plate, above the seam between
/// the two with a foot on each.
fn body_offset_m(layout: PlateLayout) -> Vec3 {
    match layout {
        PlateLayout::One => [0.0; 3],
        PlateLayout::OneFootEach => [0.0, 0.2, 0.0],
    }
}

/// A piece of the CoM's vertical motion.
#[derive(Debug, Clone)]
enum Phase {
    Quiet { y: f64 },
    Quintic { c: [f64; 6] },
    Flight { y0: f64, v0: f64 },
    Stance { hop: usize },
}

struct Piece {
    t0: f64,
    t1: f64,
    phase: Phase,
}

/// Hop geometry of one stance in SI.
struct HopStance {
    hopper: Hopper,
    stance: Stance,
}

/// Quintic coefficients from position, velocity, acceleration at both ends over duration T.
pub fn quintic(p0: [f64; 3], p1: [f64; 3], t: f64) -> [f64; 6] {
    let dp = p1[0] - (p0[0] + p0[1] * t + 0.5 * p0[2] * t * t);
    let dv = p1[1] - (p0[1] + p0[2] * t);
    let da = p1[2] - p0[2];
    [
        p0[0],
        p0[1],
        0.5 * p0[2],
        (10.0 * dp - 4.0 * dv * t + 0.5 * da * t * t) / t.powi(3),
        (-15.0 * dp + 7.0 * dv * t - da * t * t) / t.powi(4),
        (6.0 * dp - 3.0 * dv * t + 0.5 * da * t * t) / t.powi(5),
    ]
}

fn eval_quintic(c: &[f64; 6], s: f64) -> [f64; 3] {
    let p = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))));
    let v = c[1] + s * (2.0 * c[2] + s * (3.0 * c[3] + s * (4.0 * c[4] + s * 5.0 * c[5])));
    let a = 2.0 * c[2] + s * (6.0 * c[3] + s * (12.0 * c[4] + s * 20.0 * c[5]));
    [p, v, a]
}

/// A quintic transition whose acceleration never drops below −g (no pulling on the plate).
fn feasible_quintic(p0: [f64; 3], p1: [f64; 3]) -> Option<([f64; 6], f64)> {
    for &t in &[0.5, 0.6, 0.7, 0.8, 1.0, 1.2, 1.5] {
        let c = quintic(p0, p1, t);
        let ok = (1..200).all(|i| eval_quintic(&c, t * i as f64 / 200.0)[2] > -G + 1e-6);
        if ok {
            return Some((c, t));
        }
    }
    None
}

/// SLIP design: angular frequency ω (1/s) and touchdown speed (m/s) for contact time t_c
/// within hop period T: flight t_f = T − t_c, v = g t_f / 2, t_c ω = π + 2 arctan(g/(ω v)).
pub fn slip_design(period_s: f64, contact_s: f64) -> Option<(f64, f64)> {
    let tf = period_s - contact_s;
    if tf <= 0.0 {
        return None;
    }
    let v = G * tf / 2.0;
    let f = |w: f64| contact_s * w - std::f64::consts::PI - 2.0 * (G / (w * v)).atan();
    let (mut lo, mut hi) = (1.0, 500.0);
    if f(lo) > 0.0 || f(hi) < 0.0 {
        return None;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some((0.5 * (lo + hi), v))
}

/// Finds L0' so the hop from apex `y_star` returns to it (periodic), nearest zero.
pub fn periodic_rest_length_rate(
    profile: Profile,
    damping: f64,
    y_star: f64,
    tol: Tolerances,
) -> Option<f64> {
    let h = |r: f64| {
        Hopper {
            profile: profile.with_rest_length_rate(r),
            damping,
        }
        .apex_map(y_star, tol)
        .map(|y| y - y_star)
    };
    let h0 = h(0.0)?;
    if h0.abs() < 1e-11 {
        return Some(0.0);
    }
    // Energy gain grows with L0': search in the direction that reduces the error.
    let dir = if h0 < 0.0 { 1.0 } else { -1.0 };
    let (mut a, mut ha) = (0.0, h0);
    let mut b = 0.0;
    let mut hb = h0;
    for k in 1..=60 {
        b = dir * 0.002 * k as f64;
        // A rate at which the hopper falls or never takes off is skipped.
        if let Some(v) = h(b) {
            hb = v;
            if v.signum() != h0.signum() {
                break;
            }
            a = b;
            ha = v;
        }
    }
    if hb.signum() == ha.signum() {
        return None;
    }
    for _ in 0..100 {
        let m = 0.5 * (a + b);
        let hm = h(m)?;
        if hm.abs() < 1e-12 || (b - a).abs() < 1e-14 {
            return Some(m);
        }
        if hm.signum() == ha.signum() {
            a = m;
            ha = hm;
        } else {
            b = m;
        }
    }
    Some(0.5 * (a + b))
}

/// The nominal dimensionless profile of a condition (before L0' is solved); `strength` in
/// (0, 1] scales how far the profile departs from a constant spring.
fn nominal_profile(
    kind: ProfileKind,
    strategy: Strategy,
    k: f64,
    tau_c: f64,
    strength: f64,
) -> Profile {
    match (strategy, kind) {
        (Strategy::DoublePeak, _) => Profile::Bell {
            stiffness: k * 1.5,
            gain: -0.7 * strength,
            centre: 0.5 * tau_c,
            width: 0.16 * tau_c,
            rest_length_rate: 0.0,
        },
        (_, ProfileKind::Slip) => Profile::Linear {
            stiffness: k,
            stiffness_rate: 0.0,
            rest_length_rate: 0.0,
        },
        (_, ProfileKind::Linear) => Profile::Linear {
            stiffness: (1.0 + 0.2 * strength) * k,
            stiffness_rate: -0.4 * strength * k / tau_c,
            rest_length_rate: 0.0,
        },
        (_, ProfileKind::Bell) => Profile::Bell {
            stiffness: (1.0 - 0.2 * strength) * k,
            gain: 0.5 * strength / (1.0 - 0.2 * strength),
            centre: 0.5 * tau_c,
            width: 0.25 * tau_c,
            rest_length_rate: 0.0,
        },
    }
}

fn scale_stiffness(p: Profile, s: f64) -> Profile {
    match p {
        Profile::Linear {
            stiffness,
            stiffness_rate,
            rest_length_rate,
        } => Profile::Linear {
            stiffness: stiffness * s,
            stiffness_rate: stiffness_rate * s,
            rest_length_rate,
        },
        Profile::Bell {
            stiffness,
            gain,
            centre,
            width,
            rest_length_rate,
        } => Profile::Bell {
            stiffness: stiffness * s,
            gain,
            centre,
            width,
            rest_length_rate,
        },
        Profile::VelocityDependent {
            stiffness,
            stiffness_velocity,
            rest_length_rate,
            flight_control,
        } => Profile::VelocityDependent {
            stiffness: stiffness * s,
            stiffness_velocity: stiffness_velocity * s,
            rest_length_rate,
            flight_control,
        },
    }
}

/// Simulates a trial.
pub fn simulate(spec: &TrialSpec) -> Result<Synthetic, SimError> {
    let mut rng = Rng::new(spec.seed);
    let design = Design::new(spec)?;
    let motion = timeline(spec, &design, &mut rng)?;
    let (force_n, moment_nm, second_plate, com_m) = plate_signals(spec, &motion, &mut rng);
    let (mut names, mut markers_m) = marker_tracks(spec, &design, &motion, &mut rng);
    add_gaps(spec, &motion.contacts, &mut markers_m, &mut rng);
    if let Some(missing) = &spec.realism.missing_marker {
        if let Some(k) = names.iter().position(|n| n == missing) {
            names.remove(k);
            markers_m.remove(k);
        }
    }
    let stances = truth_stances(&design, &motion);
    let period = if stances.len() > 1 {
        (stances[stances.len() - 1].touchdown_s - stances[0].touchdown_s)
            / (stances.len() - 1) as f64
    } else {
        1.0 / spec.frequency_hz
    };
    Ok(Synthetic {
        marker_names: names,
        markers_m,
        force_n,
        moment_nm,
        second_plate,
        com_m,
        truth: Truth {
            spec: spec.clone(),
            body_weight_n: design.m * G,
            body_mass_kg: design.m,
            l_init_m: design.l_init,
            l_td_m: design.l_td,
            hop_frequency_hz: 1.0 / period,
            contacts: motion.contacts,
            stances,
        },
    })
}

/// The hop design of a trial: body, lengths, the SLIP touchdown state and the nominal stance
/// profile whose rest-length rate makes the hop periodic.
struct Design<'a> {
    spec: &'a TrialSpec,
    what: String,
    /// Body mass, kg.
    m: f64,
    body: Body,
    /// Standing leg length, m.
    l_init: f64,
    /// Leg length at touchdown, m.
    l_td: f64,
    /// Time unit √(l_td/g), s.
    t0: f64,
    /// Touchdown speed, m/s.
    v_td: f64,
    /// Dimensionless apex height of the periodic hop.
    y_star: f64,
    tol: Tolerances,
    nominal: Profile,
}

impl<'a> Design<'a> {
    /// Designs the nominal hop: SLIP stiffness for the frequency and contact time, then the
    /// profile family at full or (when that has no periodic hop) reduced strength.
    fn new(spec: &'a TrialSpec) -> Result<Self, SimError> {
        let what = format!(
            "{:.2} Hz, contact {:.3} s",
            spec.frequency_hz, spec.contact_time_s
        );
        // Segment masses off Dempster's, from a stream of their own (the other draws of the
        // trial stay as they were), the subject's body's where one is given.
        let sd = spec.realism.segment_mass_sd;
        let mass_scales = (sd > 0.0).then(|| {
            let mut r = Rng::new(spec.body_seed.unwrap_or(spec.seed) ^ 0x5e9_3e47);
            std::array::from_fn(|_| (1.0 + sd * r.normal()).clamp(0.5, 1.5))
        });
        let body = Body {
            height_m: spec.height_m,
            cop_xy_m: [0.3, 0.2],
            mass_scales,
        };
        let l_init = body.height_at_extension(0.98);
        let l_td = body.height_at_extension(0.965);
        let t0 = (l_td / G).sqrt();
        let mut d = Design {
            spec,
            what,
            m: spec.mass_kg,
            body,
            l_init,
            l_td,
            t0,
            v_td: 0.0,
            y_star: 0.0,
            tol: Tolerances {
                rtol: 1e-10,
                atol: 1e-10,
                max_step: 1e-2,
            },
            nominal: Profile::Linear {
                stiffness: 0.0,
                stiffness_rate: 0.0,
                rest_length_rate: 0.0,
            },
        };
        let (w, v_td) = slip_design(1.0 / spec.frequency_hz, spec.contact_time_s)
            .ok_or_else(|| d.no_hop("contact time does not fit the period"))?;
        let k_dimless = w * w * l_td / G;
        d.v_td = v_td;
        d.y_star = 1.0 + v_td * v_td / (2.0 * G * l_td);
        let tau_c = spec.contact_time_s / t0;
        d.nominal = [1.0, 0.85, 0.7, 0.55, 0.4]
            .iter()
            .find_map(|&strength| {
                d.periodic(nominal_profile(
                    spec.profile,
                    spec.strategy,
                    k_dimless,
                    tau_c,
                    strength,
                ))
            })
            .ok_or_else(|| d.no_hop("no rest-length rate makes the hop periodic"))?;
        Ok(d)
    }

    fn no_hop(&self, reason: &str) -> SimError {
        SimError::NoPeriodicHop {
            what: self.what.clone(),
            reason: reason.into(),
        }
    }

    /// The profile with the rest-length rate that makes its hop periodic (a constant SLIP
    /// bounce is periodic as it is).
    fn periodic(&self, p: Profile) -> Option<Profile> {
        if matches!(p, Profile::Linear { stiffness_rate, .. } if stiffness_rate == 0.0)
            && self.spec.profile == ProfileKind::Slip
            && self.spec.strategy == Strategy::Bounce
        {
            return Some(p);
        }
        periodic_rest_length_rate(p, 0.0, self.y_star, self.tol).map(|r| p.with_rest_length_rate(r))
    }

    /// The stance of a hop with profile `p`, from the periodic touchdown speed.
    fn hop(&self, p: Profile) -> Option<HopStance> {
        let hopper = Hopper {
            profile: p,
            damping: 0.0,
        };
        let stance = hopper.stance(-(2.0 * (self.y_star - 1.0)).sqrt(), self.tol)?;
        Some(HopStance { hopper, stance })
    }

    /// Dimensionless velocity → m/s.
    fn v_si(&self, v: f64) -> f64 {
        v * self.l_td / self.t0
    }
}

/// The trial's vertical motion: pieces of quiet standing, launch, flights, stances and landing.
struct Motion {
    pieces: Vec<Piece>,
    contacts: Vec<TruthContact>,
    hops: Vec<HopStance>,
    m: f64,
    l_td: f64,
    t0: f64,
}

impl Motion {
    /// Vertical state (y, v) and leg force at time t, SI, with the piece it lies in.
    fn state_at(&self, t: f64) -> (f64, f64, f64, &Piece) {
        let (m, l_td, t0) = (self.m, self.l_td, self.t0);
        let i = self
            .pieces
            .partition_point(|p| p.t1 <= t)
            .min(self.pieces.len() - 1);
        let p = &self.pieces[i];
        let s = t - p.t0;
        match &p.phase {
            Phase::Quiet { y } => (*y, 0.0, m * G, p),
            Phase::Quintic { c } => {
                let [y, v, a] = eval_quintic(c, s);
                (y, v, m * (a + G), p)
            }
            Phase::Flight { y0, v0 } => (y0 + v0 * s - 0.5 * G * s * s, v0 - G * s, 0.0, p),
            Phase::Stance { hop } => {
                let h = &self.hops[*hop];
                let tau = s / t0;
                let st = h.stance.at(tau);
                (
                    st[0] * l_td,
                    st[1] * l_td / t0,
                    m * G * h.hopper.force(tau, st).max(0.0),
                    p,
                )
            }
        }
    }
}

/// The timeline: quiet standing, a launch, hops (stiffness varied hop to hop by
/// `hop_variability`) while they fit, a landing and quiet standing to the end.
fn timeline(spec: &TrialSpec, d: &Design, rng: &mut Rng) -> Result<Motion, SimError> {
    let (l_init, l_td, v_td) = (d.l_init, d.l_td, d.v_td);
    let fall_s = v_td / G;
    let p_stand = [l_init, 0.0, 0.0];
    let (launch_c, launch_t) = feasible_quintic(p_stand, [l_td, v_td, -G])
        .ok_or_else(|| d.no_hop("no feasible launch"))?;
    let (land_c, land_t) = feasible_quintic([l_td, -v_td, -G], p_stand)
        .ok_or_else(|| d.no_hop("no feasible landing"))?;
    let mut pieces = vec![Piece {
        t0: 0.0,
        t1: spec.quiet_s,
        phase: Phase::Quiet { y: l_init },
    }];
    let mut t = spec.quiet_s;
    pieces.push(Piece {
        t0: t,
        t1: t + launch_t,
        phase: Phase::Quintic { c: launch_c },
    });
    t += launch_t;
    let mut contacts = vec![TruthContact {
        kind: "launch".into(),
        touchdown_s: 0.0,
        takeoff_s: t,
    }];
    let mut hops: Vec<HopStance> = Vec::new();
    loop {
        // Flight from the last takeoff (or the launch) to the next touchdown at l_td.
        let (y_from, v_from) = match hops.last() {
            Some(h) => (h.stance.takeoff[0] * l_td, d.v_si(h.stance.takeoff[1])),
            None => (l_td, v_td),
        };
        let apex_y = y_from + v_from * v_from / (2.0 * G);
        let flight_s = v_from / G + ((2.0 * (apex_y - l_td) / G).max(0.0)).sqrt();
        let candidate = if spec.hop_variability > 0.0 {
            d.periodic(scale_stiffness(
                d.nominal,
                1.0 + spec.hop_variability * rng.normal(),
            ))
            .unwrap_or(d.nominal)
        } else {
            d.nominal
        };
        let hop = d
            .hop(candidate)
            .or_else(|| d.hop(d.nominal))
            .ok_or_else(|| d.no_hop("stance failed"))?;
        let contact_s = hop.stance.duration * d.t0;
        let next_up = d.v_si(hop.stance.takeoff[1]);
        let next_flight = next_up / G + fall_s;
        pieces.push(Piece {
            t0: t,
            t1: t + flight_s,
            phase: Phase::Flight {
                y0: y_from,
                v0: v_from,
            },
        });
        t += flight_s;
        // Room for this hop, its flight, the landing and the final quiet standing?
        if t + contact_s + next_flight + land_t + spec.quiet_s > spec.seconds {
            break;
        }
        pieces.push(Piece {
            t0: t,
            t1: t + contact_s,
            phase: Phase::Stance { hop: hops.len() },
        });
        contacts.push(TruthContact {
            kind: "hop".into(),
            touchdown_s: t,
            takeoff_s: t + contact_s,
        });
        t += contact_s;
        hops.push(hop);
    }
    if hops.len() < 3 {
        return Err(SimError::TooShort {
            seconds: spec.seconds,
        });
    }
    pieces.push(Piece {
        t0: t,
        t1: t + land_t,
        phase: Phase::Quintic { c: land_c },
    });
    contacts.push(TruthContact {
        kind: "landing".into(),
        touchdown_s: t,
        takeoff_s: spec.seconds,
    });
    t += land_t;
    pieces.push(Piece {
        t0: t,
        t1: f64::INFINITY,
        phase: Phase::Quiet { y: l_init },
    });
    Ok(Motion {
        pieces,
        contacts,
        hops,
        m: d.m,
        l_td,
        t0: d.t0,
    })
}

/// The plate readings per force sample: the vertical force of the motion with each plate's
/// noise, 50 Hz hum, offset and drift, and moments about each sensor origin (the second plate
/// for [`PlateLayout::OneFootEach`]); the true CoM.
type PlateSignals = (
    Vec<Vec3>,
    Vec<Vec3>,
    Option<(Vec<Vec3>, Vec<Vec3>)>,
    Vec<Vec3>,
);

/// See [`PlateSignals`].
fn plate_signals(spec: &TrialSpec, motion: &Motion, rng: &mut Rng) -> PlateSignals {
    let r = &spec.realism;
    let n_force = (spec.seconds * r.force_rate_hz).round() as usize;
    let mut force_n = Vec::with_capacity(n_force);
    let mut moment_nm = Vec::with_capacity(n_force);
    let mut com_m = Vec::with_capacity(n_force);
    let two = r.plates == PlateLayout::OneFootEach;
    let mut second = two.then(|| (Vec::with_capacity(n_force), Vec::with_capacity(n_force)));
    let geometry = |corners_m| ingest::PlateGeometry {
        corners_m,
        origin_m: PLATE_ORIGIN_M,
    };
    // (plate, CoP in plate coordinates, share of the force, offset and drift factors)
    let feet = if two {
        vec![
            (geometry(PLATE_CORNERS_M), [0.0, 0.1, 0.0], 0.5, 1.0, 1.0),
            (
                geometry(SECOND_PLATE_CORNERS_M),
                [0.0, -0.1, 0.0],
                0.5,
                1.2,
                0.5,
            ),
        ]
    } else {
        // CoP at the plate centre = body.cop_xy_m
        vec![(geometry(PLATE_CORNERS_M), [0.0; 3], 1.0, 1.0, 1.0)]
    };
    let at = body_offset_m(r.plates);
    let tan_lean = r.lean_deg.to_radians().tan();
    for i in 0..n_force {
        let t = i as f64 / r.force_rate_hz;
        let (y, _, fz, piece) = motion.state_at(t);
        com_m.push([0.3 + at[0], 0.2 + at[1], y]);
        // The leaning leg: the CoP beside the CoM (along −x) in hop stances.
        let lean_x = match piece.phase {
            Phase::Stance { .. } => -y * tan_lean,
            _ => 0.0,
        };
        let hum = r.hum_n * (2.0 * std::f64::consts::PI * 50.0 * t).sin();
        for (k, (plate, cop_plate, share, offset, drift)) in feet.iter().enumerate() {
            let true_f = [0.0, 0.0, share * fz];
            let cop = [cop_plate[0] + lean_x, cop_plate[1], cop_plate[2]];
            let mom = plate.moment_about_origin(cop, true_f);
            let noise = [rng.normal(), rng.normal(), rng.normal()];
            let off = offset * r.plate_offset_n;
            let f = [
                true_f[0] + r.force_noise_n * noise[0] + hum + 0.1 * off,
                true_f[1] + r.force_noise_n * noise[1] + hum - 0.1 * off,
                true_f[2] + r.force_noise_n * noise[2] + hum + off + drift * r.drift_n_per_s * t,
            ];
            let mn = 0.05 * r.force_noise_n;
            let m = [
                mom[0] + mn * rng.normal(),
                mom[1] + mn * rng.normal(),
                mom[2] + mn * rng.normal(),
            ];
            match (k, second.as_mut()) {
                (1, Some((f2, m2))) => {
                    f2.push(f);
                    m2.push(m);
                }
                _ => {
                    force_n.push(f);
                    moment_nm.push(m);
                }
            }
        }
    }
    (force_n, moment_nm, second, com_m)
}

/// The 17 markers at the marker rate, with noise: the body posed to the CoM height, feet on the
/// ground except in flight, where the pose blends from takeoff to touchdown.
fn marker_tracks(
    spec: &TrialSpec,
    d: &Design,
    motion: &Motion,
    rng: &mut Rng,
) -> (Vec<String>, Vec<Vec<Option<Vec3>>>) {
    let r = &spec.realism;
    let n_frames = (spec.seconds * r.marker_rate_hz).round() as usize;
    let names: Vec<String> = ingest::com::DEFAULT_MARKERS
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut markers_m: Vec<Vec<Option<Vec3>>> =
        (0..17).map(|_| Vec::with_capacity(n_frames)).collect();
    let mut pose = d.body.solve(d.l_init, d.body.initial_pose());
    let touchdowns: Vec<f64> = motion.contacts[1..].iter().map(|c| c.touchdown_s).collect();
    let q_ext = d.body.q_extended();
    let at = body_offset_m(r.plates);
    for j in 0..n_frames {
        let t = j as f64 / r.marker_rate_hz;
        let (y, _, _, piece) = motion.state_at(t);
        let ground = match piece.phase {
            Phase::Flight { y0, .. } => {
                let u = ((t - piece.t0) / (piece.t1 - piece.t0)).clamp(0.0, 1.0);
                y0 + (d.l_td - y0) * u - r.tuck_m * (std::f64::consts::PI * u).sin()
            }
            _ => y,
        };
        pose = d.body.solve(ground.min(y), pose);
        let lift = y - ground.min(y);
        let mut pts = d.body.markers(pose);
        // Skin slide with posture (hip and knee markers) and wobble after the last touchdown
        // (shoulders, hips, knees): errors of the markers, not of the body.
        let slide = r.posture_marker_error_m * ((1.0 - pose.q / q_ext) / 0.1).max(0.0);
        let since = touchdowns
            .partition_point(|&td| td <= t)
            .checked_sub(1)
            .map(|k| t - touchdowns[k]);
        let wobble = since.map_or(0.0, |s| {
            r.wobble_m * (-s / 0.04).exp() * (2.0 * std::f64::consts::PI * 12.0 * s).sin()
        });
        for k in [9, 10, 11, 12] {
            pts[k][2] -= slide;
        }
        for k in [1, 2, 9, 10, 11, 12] {
            pts[k][2] += wobble;
        }
        for (k, p) in pts.iter().enumerate() {
            let n = r.marker_noise_m;
            markers_m[k].push(Some([
                p[0] + at[0] + n * rng.normal(),
                p[1] + at[1] + n * rng.normal(),
                p[2] + lift + n * rng.normal(),
            ]));
        }
    }
    (names, markers_m)
}

/// Marker gaps: `short_gaps` 10 ms gaps at random markers and times within the hopping, and one
/// long LKNE gap of `long_gap_s` mid-hopping.
fn add_gaps(
    spec: &TrialSpec,
    contacts: &[TruthContact],
    markers_m: &mut [Vec<Option<Vec3>>],
    rng: &mut Rng,
) {
    let r = &spec.realism;
    let n_frames = markers_m.first().map_or(0, |m| m.len());
    let hop_start = contacts[1].touchdown_s;
    let hop_end = contacts[contacts.len() - 2].takeoff_s;
    for _ in 0..r.short_gaps {
        let k = (rng.uniform() * 17.0) as usize % 17;
        let len = (0.010 * r.marker_rate_hz).round().max(1.0) as usize;
        let start =
            ((spec.quiet_s + 1.0 + rng.uniform() * (spec.seconds - 2.0 * spec.quiet_s - 2.0))
                * r.marker_rate_hz) as usize;
        let end = (start + len).min(n_frames - 1);
        markers_m[k][start.min(end)..end].fill(None);
    }
    if r.long_gap_s > 0.0 {
        let start = (((hop_start + hop_end) / 2.0) * r.marker_rate_hz) as usize;
        let len = (r.long_gap_s * r.marker_rate_hz).round() as usize;
        let end = (start + len).min(n_frames - 1);
        markers_m[11][start.min(end)..end].fill(None);
    }
}

/// The truth of every hop at the 100 normalised stance samples: L, F, the model's k and l0,
/// the secant K and L0 of exact data, energies.
fn truth_stances(d: &Design, motion: &Motion) -> Vec<TruthStance> {
    let (m, l_td, l_init) = (d.m, d.l_td, d.l_init);
    let bw = m * G;
    // The leaning leg's lengths and force (see `Realism::lean_deg`).
    let cos = d.spec.realism.lean_deg.to_radians().cos();
    motion
        .contacts
        .iter()
        .filter(|c| c.kind == "hop")
        .enumerate()
        .map(|(hop, c)| {
            let h = &motion.hops[hop];
            let mut ts = TruthStance {
                hop,
                touchdown_s: c.touchdown_s,
                takeoff_s: c.takeoff_s,
                profile: h.hopper.profile,
                leg_length: vec![],
                force: vec![],
                stiffness: vec![],
                rest_length: vec![],
                secant_stiffness: vec![],
                secant_rest_length: vec![],
                e_kin: vec![],
                e_pot: vec![],
            };
            for j in 0..100 {
                let tau = h.stance.duration * j as f64 / 99.0;
                let st = h.stance.at(tau);
                let l = st[0] * l_td / l_init / cos;
                let f = h.hopper.force(tau, st).max(0.0) * bw / bw * cos;
                let k = h.hopper.profile.stiffness(tau, st[1]) * (m * G / l_td) * l_init / bw
                    * (cos * cos);
                let l0 = h.hopper.profile.rest_length(tau) * l_td / l_init / cos;
                let v = d.v_si(st[1]) / (G * l_init).sqrt() / cos;
                ts.leg_length.push(l);
                ts.force.push(f);
                ts.stiffness.push(k);
                ts.rest_length.push(l0);
                ts.e_kin.push(0.5 * v * v);
                ts.e_pot.push(l);
            }
            for p in 0..50 {
                let (a, b) = (2 * p, 2 * p + 1);
                let k = -(ts.force[b] - ts.force[a]) / (ts.leg_length[b] - ts.leg_length[a]);
                let l0 = ts.leg_length[a] + ts.force[a] / k;
                ts.secant_stiffness.extend([k, k]);
                ts.secant_rest_length.extend([l0, l0]);
            }
            ts
        })
        .collect()
}

/// The part `from_s..to_s` of a trial's recording: one that begins and ends mid-hopping,
/// without quiet standing. Both ends are rounded down to whole marker frames (markers and force
/// stay together); the truth's contacts and stances are shifted to the new time origin, and
/// those not wholly inside are dropped.
pub fn crop(s: &Synthetic, from_s: f64, to_s: f64) -> Synthetic {
    let r = &s.truth.spec.realism;
    let frames = s.markers_m.first().map_or(0, |x| x.len());
    let frame = |t: f64| ((t * r.marker_rate_hz).floor() as usize).min(frames);
    let (m0, m1) = (frame(from_s), frame(to_s).max(frame(from_s)));
    let (t0, t1) = (m0 as f64 / r.marker_rate_hz, m1 as f64 / r.marker_rate_hz);
    let sample = |t: f64| ((t * r.force_rate_hz).round() as usize).min(s.force_n.len());
    let (k, k1) = (sample(t0), sample(t1));
    let mut truth = s.truth.clone();
    truth
        .contacts
        .retain(|c| c.touchdown_s >= t0 && c.takeoff_s <= t1);
    for c in truth.contacts.iter_mut() {
        c.touchdown_s -= t0;
        c.takeoff_s -= t0;
    }
    truth
        .stances
        .retain(|st| st.touchdown_s >= t0 && st.takeoff_s <= t1);
    for st in truth.stances.iter_mut() {
        st.touchdown_s -= t0;
        st.takeoff_s -= t0;
    }
    Synthetic {
        marker_names: s.marker_names.clone(),
        markers_m: s.markers_m.iter().map(|x| x[m0..m1].to_vec()).collect(),
        force_n: s.force_n[k..k1].to_vec(),
        moment_nm: s.moment_nm[k..k1].to_vec(),
        second_plate: s
            .second_plate
            .as_ref()
            .map(|(f, m)| (f[k..k1].to_vec(), m[k..k1].to_vec())),
        com_m: s.com_m[k..k1].to_vec(),
        truth,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quintic_meets_its_boundary_conditions() {
        let c = quintic([1.0, 0.5, -2.0], [2.0, -1.0, 3.0], 0.7);
        let a = eval_quintic(&c, 0.0);
        let b = eval_quintic(&c, 0.7);
        for (x, y) in a.iter().zip([1.0, 0.5, -2.0]) {
            assert!((x - y).abs() < 1e-12);
        }
        for (x, y) in b.iter().zip([2.0, -1.0, 3.0]) {
            assert!((x - y).abs() < 1e-9, "{b:?}");
        }
    }

    #[test]
    fn slip_design_reproduces_contact_time_and_frequency() {
        let (w, v) = slip_design(1.0 / 1.2, 0.4).unwrap();
        let tc = (std::f64::consts::PI + 2.0 * (G / (w * v)).atan()) / w;
        assert!((tc - 0.4).abs() < 1e-9);
        assert!((tc + 2.0 * v / G - 1.0 / 1.2).abs() < 1e-9);
        let k = 75.0 * w * w;
        assert!(k > 6000.0 && k < 9000.0, "{k}");
    }

    #[test]
    fn marker_disturbances_move_the_markers_and_not_the_body() {
        let base = TrialSpec {
            realism: Realism::exact(),
            seconds: 12.0,
            quiet_s: 3.0,
            ..TrialSpec::default()
        };
        let with = |f: fn(&mut Realism)| {
            let mut s = base.clone();
            f(&mut s.realism);
            simulate(&s).unwrap()
        };
        let a = simulate(&base).unwrap();
        let wobble = with(|r| r.wobble_m = 0.003);
        let slide = with(|r| r.posture_marker_error_m = 0.005);
        let tuck = with(|r| r.tuck_m = 0.05);
        for s in [&wobble, &slide, &tuck] {
            // The body (CoM, force) and its truth are the same.
            assert_eq!(a.com_m, s.com_m);
            assert_eq!(a.force_n, s.force_n);
        }
        let z = |s: &Synthetic, k: usize, j: usize| s.markers_m[k][j].unwrap()[2];
        let (hop, next) = (&a.truth.contacts[2], &a.truth.contacts[3]);
        // Wobble 10 ms after touchdown (frames at 1 kHz): the knee is off by exactly
        // 3 mm · e^(−s/40 ms) · sin(2π · 12 Hz · s); the head neither slides nor wobbles.
        let j = (hop.touchdown_s * 1000.0).ceil() as usize + 10;
        let s = j as f64 / 1000.0 - hop.touchdown_s;
        let want = 0.003 * (-s / 0.04).exp() * (2.0 * std::f64::consts::PI * 12.0 * s).sin();
        assert!((z(&wobble, 11, j) - z(&a, 11, j) - want).abs() < 1e-12);
        assert_eq!(z(&wobble, 0, j), z(&a, 0, j));
        // Slide: at the deepest point of the stance the knee is lower, by more than at
        // touchdown (the leg is shorter).
        let mid = ((hop.touchdown_s + hop.takeoff_s) * 500.0) as usize;
        let td = (hop.touchdown_s * 1000.0).ceil() as usize;
        let (d_mid, d_td) = (
            z(&slide, 11, mid) - z(&a, 11, mid),
            z(&slide, 11, td) - z(&a, 11, td),
        );
        assert!(d_mid < d_td && d_mid < -1e-3, "slide {d_td} → {d_mid}");
        // Tuck: mid-flight the ankles are higher, by most of the 5 cm.
        let mid_flight = ((hop.takeoff_s + next.touchdown_s) * 500.0) as usize;
        let rise = z(&tuck, 13, mid_flight) - z(&a, 13, mid_flight);
        assert!(rise > 0.03 && rise < 0.06, "ankle rise {rise}");
    }

    #[test]
    fn exact_trial_has_force_consistent_with_motion() {
        let spec = TrialSpec {
            realism: Realism::exact(),
            seconds: 12.0,
            quiet_s: 3.0,
            ..TrialSpec::default()
        };
        let s = simulate(&spec).unwrap();
        assert!(s.truth.stances.len() >= 5);
        // Newton: m ÿ = F − m g, checked by central differences on the exact CoM.
        let dt = 1e-3;
        let m = spec.mass_kg;
        let mut worst: f64 = 0.0;
        for i in 1..s.com_m.len() - 1 {
            let acc = (s.com_m[i + 1][2] - 2.0 * s.com_m[i][2] + s.com_m[i - 1][2]) / (dt * dt);
            let resid = (m * (acc + G) - s.force_n[i][2]).abs();
            // Skip samples next to touchdown/takeoff and the launch start, where jerk jumps.
            let near = ((i as f64 * dt) - spec.quiet_s).abs() < 2.5e-3
                || s.truth.contacts.iter().any(|c| {
                    ((i as f64 * dt) - c.touchdown_s).abs() < 2.5e-3
                        || ((i as f64 * dt) - c.takeoff_s).abs() < 2.5e-3
                });
            if !near {
                worst = worst.max(resid);
            }
        }
        assert!(worst < 1.0, "worst Newton residual {worst} N");
        // Markers: Dempster CoM equals the simulated CoM.
        let mut p = [[0.0; 3]; 17];
        for f in (0..s.com_m.len()).step_by(97) {
            for (slot, track) in p.iter_mut().zip(&s.markers_m) {
                *slot = track[f].unwrap();
            }
            let c = ingest::com::dempster_com(&p);
            assert!(
                (c[2] - s.com_m[f][2]).abs() < 1e-6 && (c[0] - 0.3).abs() < 1e-6,
                "frame {f}: {c:?} vs {:?}",
                s.com_m[f]
            );
        }
    }
}
