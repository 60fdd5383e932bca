//! From a calibrated trial to per-stance profiles and metrics (docs/method.md §4–7).

use crate::filter::{Butterworth, FilterError, Padding};
use crate::fit::{fit_pairs, linear_spring_fit, FitError, FitSettings, FitStatus, Pair, PairFit};
use crate::hum::{remove_hum, MainsHum};
use crate::spring::{extrapolate_edge, fit_linear_vls, pinned, EdgeFit, LinearVls, Method};
use crate::stance::{detect, normalised_times, refine, Contact, EdgeDetection, Rejection};
use crate::trace::{trace, TrialTrace};
use base::numeric::median;
use base::Valid;
use ingest::Trial;
use serde::{Deserialize, Serialize};

/// How far a flight's fitted hum is carried into the stances beside it, s (half the longest
/// contact of slow hopping).
const HUM_REACH_S: f64 = 0.25;

/// Settings of the estimate stage; every field has a documented default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct EstimateSettings {
    /// Butterworth order (default 5).
    pub filter_order: usize,
    /// Cut-off, Hz (default 25).
    pub cutoff_hz: f64,
    /// Edge padding of the forward-backward filter (default `odd`, as scipy).
    pub padding: Padding,
    /// Stance threshold on F∥, body weights (default 0.01).
    pub stance_threshold_bw: f64,
    /// Half-width of the hysteresis band around the threshold, body weights (default 0.005).
    pub hysteresis_bw: f64,
    /// The raw-force edge threshold is at least this many flight-noise SDs (default 4).
    pub noise_factor: f64,
    /// Shortest contact kept, s (default 0.05).
    pub min_contact_s: f64,
    /// How touchdown and takeoff are placed (default `raw`).
    pub edge_detection: EdgeDetection,
    /// Reject contacts whose duration differs from the median by more than this fraction
    /// (default 0.3).
    pub duration_tolerance: f64,
    /// A pair is well-conditioned when |ΔL| ≥ this fraction of the stance's mean pair |ΔL|
    /// (default 0.25).
    pub well_conditioned_min: f64,
    /// Pairs closer than this to touchdown or takeoff are not well-conditioned: the low-pass
    /// smears the force kinks at the contact edges over about 1/(2 f_c), s (default 0.02).
    pub edge_guard_s: f64,
    /// A force peak counts when it rises at least this much above the dip between peaks, BW
    /// (default 0.1).
    pub peak_prominence_bw: f64,
    /// Pairwise fit settings.
    pub fit: FitSettings,
    /// Which spring estimator gives K and L0 (default `pinned_rest_length`; docs/method.md §6).
    pub method: Method,
    /// Model-based methods: K = F/(L0 − L) only where L0 − L is at least this, l_init
    /// (default 0.005); below it K is left undefined (E_spr = ½F(L0 − L) stays defined).
    pub min_compression_linit: f64,
    /// Model-based methods: a contact edge is extrapolated to F = 0 from the unfiltered samples
    /// below this fraction of the peak force (default 0.25).
    pub edge_fit_fraction: f64,
    /// Mains hum fitted flight by flight and taken out of the unfiltered F∥ before the contact
    /// edges are placed (default `none`; `50_hz` or `60_hz`).
    pub mains_hum: MainsHum,
    /// Verdicts of the checks: thresholds and policy ([`crate::qc`]).
    pub qc: crate::qc::QcSettings,
    /// Profiles of the method in use only (default `in_use`), or of every spring method
    /// (`all`: the profiles table gains the other methods' rows, with their `method`).
    pub profile_methods: ProfileMethods,
}

/// Which spring methods' profiles a stance keeps.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum ProfileMethods {
    /// The method in use (`estimate.method`).
    #[default]
    InUse,
    /// Every method: pairwise, pinned_rest_length and linear_vls, each on the same contacts
    /// (touchdown and takeoff as the method in use places them), so a stance's rows compare.
    All,
}

impl base::Validate for EstimateSettings {
    /// Checks every setting for finiteness and range; the error names `estimate.key`.
    fn validate(&self) -> Result<(), base::InvalidSetting> {
        use base::check::{count, invalid, setting, Source};
        count(
            Source::Setting,
            "estimate.filter_order",
            self.filter_order as u64,
            1,
            10,
        )?;
        setting(
            "estimate.cutoff_hz",
            self.cutoff_hz,
            0.5,
            200.0,
            "Hz (and below the trial's Nyquist rate)",
        )?;
        setting(
            "estimate.stance_threshold_bw",
            self.stance_threshold_bw,
            1e-4,
            0.5,
            "BW",
        )?;
        setting("estimate.hysteresis_bw", self.hysteresis_bw, 0.0, 0.5, "BW")?;
        if self.hysteresis_bw >= self.stance_threshold_bw {
            return Err(invalid(
                Source::Setting,
                "estimate.hysteresis_bw",
                self.hysteresis_bw,
                "less than estimate.stance_threshold_bw",
            ));
        }
        setting(
            "estimate.noise_factor",
            self.noise_factor,
            0.0,
            100.0,
            "SDs",
        )?;
        setting(
            "estimate.min_contact_s",
            self.min_contact_s,
            0.001,
            2.0,
            "s",
        )?;
        setting(
            "estimate.duration_tolerance",
            self.duration_tolerance,
            0.0,
            10.0,
            "(fraction)",
        )?;
        setting(
            "estimate.well_conditioned_min",
            self.well_conditioned_min,
            0.0,
            10.0,
            "(fraction)",
        )?;
        setting("estimate.edge_guard_s", self.edge_guard_s, 0.0, 0.5, "s")?;
        setting(
            "estimate.peak_prominence_bw",
            self.peak_prominence_bw,
            0.0,
            10.0,
            "BW",
        )?;
        setting(
            "estimate.fit.epsilon",
            self.fit.epsilon,
            1e-12,
            1e-2,
            "(dimensionless)",
        )?;
        setting(
            "estimate.min_compression_linit",
            self.min_compression_linit,
            1e-6,
            0.2,
            "l_init",
        )?;
        setting(
            "estimate.edge_fit_fraction",
            self.edge_fit_fraction,
            0.02,
            0.9,
            "(fraction of peak force)",
        )?;
        if let Some(m) = self.fit.max_rest_length {
            setting("estimate.fit.max_rest_length", m, 1.0, 100.0, "l_init")?;
        }
        self.qc.validate()
    }
}

impl Default for EstimateSettings {
    fn default() -> Self {
        EstimateSettings {
            filter_order: 5,
            cutoff_hz: 25.0,
            padding: Padding::Odd,
            stance_threshold_bw: 0.01,
            hysteresis_bw: 0.005,
            noise_factor: 4.0,
            min_contact_s: 0.05,
            edge_detection: EdgeDetection::Raw,
            duration_tolerance: 0.3,
            well_conditioned_min: 0.25,
            edge_guard_s: 0.02,
            peak_prominence_bw: 0.1,
            fit: FitSettings::default(),
            method: Method::default(),
            min_compression_linit: 0.005,
            edge_fit_fraction: 0.25,
            mains_hum: MainsHum::None,
            qc: crate::qc::QcSettings::default(),
            profile_methods: ProfileMethods::default(),
        }
    }
}

/// Errors of the estimate stage.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EstimateError {
    /// The trial has no markers, so there is no leg length.
    #[error("{path}: no marker data, so no leg length: the spring fit needs a marker export (or C3D points) with the force")]
    NoKinematics {
        /// The force file.
        path: String,
    },
    /// Filtering failed.
    #[error("{path}: the low-pass filter cannot be designed")]
    Filter {
        /// The file.
        path: String,
        /// The cause.
        source: FilterError,
    },
    /// The pair fit could not be set up.
    #[error("{path}: the pair fit cannot be set up")]
    Fit {
        /// The file.
        path: String,
        /// The cause.
        source: FitError,
    },
    /// No contact survived segmentation and rejection: nothing to report for this trial.
    #[error("{path}: no usable stance: expected at least one accepted contact, found {contacts} contacts ({reasons})")]
    NoStances {
        /// The force file.
        path: String,
        /// Contacts found.
        contacts: usize,
        /// Why they were rejected.
        reasons: String,
    },
    /// The recording is a jump (one or two contacts after standing), not hopping.
    #[error("{path}: this is a {kind}, not hopping ({contacts} contacts: standing, {flights} flight(s), a landing): {metrics}")]
    Jump {
        /// The force file.
        path: String,
        /// Which jump ([`JumpKind`]).
        kind: JumpKind,
        /// Contacts found.
        contacts: usize,
        /// Flights between them.
        flights: usize,
        /// Its metrics ([`JumpMetrics`], shown as a sentence).
        metrics: Box<JumpMetrics>,
    },
    /// An invalid setting.
    #[error("invalid setting `{name}`: {reason}")]
    Setting {
        /// Setting name.
        name: String,
        /// Why.
        reason: String,
    },
}

/// Normalised profiles of one stance (100 samples, touchdown 0 % to takeoff 100 %).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StanceProfile {
    /// The spring estimator behind stiffness, rest length, compression and E_spr.
    pub method: Method,
    /// Leg length L/l_init.
    pub leg_length_linit: Vec<f64>,
    /// Force F∥/BW.
    pub force_bw: Vec<f64>,
    /// Stiffness K, m g/l_init, by `method` (pairwise: both samples of a pair carry it, `None`
    /// for a degenerate pair; pinned: `None` where L0 − L is below the threshold).
    pub stiffness_dimless: Vec<Option<f64>>,
    /// Rest length L0/l_init, by `method` (pairwise: `None` for degenerate and stiffness-bound
    /// pairs, where L0 → ∞).
    pub rest_length_linit: Vec<Option<f64>>,
    /// Leg compression ΔL = L0 − L (docs/method.md §6), l_init.
    pub compression_linit: Vec<Option<f64>>,
    /// E_kin = ½V², V = (dL/dt)/√(g l_init).
    pub e_kin_mgl: Vec<f64>,
    /// E_pot = L.
    pub e_pot_mgl: Vec<f64>,
    /// E_CoM = E_kin + E_pot.
    pub e_com_mgl: Vec<f64>,
    /// E_spr = ½ K ΔL² (= ½ F ΔL for the model-based methods).
    pub e_spr_mgl: Vec<Option<f64>>,
    /// E_tot = E_CoM + E_spr.
    pub e_tot_mgl: Vec<Option<f64>>,
    /// The 50 pair fits.
    pub pairs: Vec<PairFit>,
    /// Whether each pair is well-conditioned: |L2 − L1| large enough and away from the edges.
    pub well_conditioned: Vec<bool>,
    /// |L2 − L1| of each pair relative to the stance's mean pair |L2 − L1|.
    pub conditioning: Vec<f64>,
}

/// Per-stance quantities.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StanceMetrics {
    /// Peak F∥, BW.
    pub peak_force_bw: f64,
    /// Time of the peak from touchdown, s.
    pub peak_time_s: f64,
    /// Landing-takeoff asymmetry ε = (t_Fmax − t_c/2)/(t_c/2).
    pub asymmetry: f64,
    /// Number of force peaks (1 single, 2 double).
    pub force_peaks: usize,
    /// CoM displacement: vertical CoM at touchdown minus its stance minimum, m.
    pub com_displacement_m: Option<f64>,
    /// Vertical stiffness F_max/ΔCoM, N/m.
    pub vertical_stiffness_n_per_m: Option<f64>,
    /// Linear-fit leg stiffness (dimensionless K = k l_init/(m g)).
    pub linear_stiffness_dimless: Option<f64>,
    /// Linear-fit leg stiffness, kN/m.
    pub linear_stiffness_kn_per_m: Option<f64>,
    /// Linear-fit rest length L0/l_init.
    pub linear_rest_length_linit: Option<f64>,
    /// R² of the linear fit.
    pub linear_r2: Option<f64>,
    /// Fraction of pairs with an active constraint.
    pub constrained_pair_fraction: f64,
    /// Fraction of well-conditioned pairs.
    pub well_conditioned_fraction: f64,
    /// Leg length at touchdown, L/l_init.
    pub leg_length_touchdown_linit: f64,
    /// Leg length at takeoff, L/l_init.
    pub leg_length_takeoff_linit: f64,
    /// Mean F⊥ over the stance, BW.
    pub mean_perpendicular_force_bw: f64,
    /// The stance's linear variable leg spring (model-based methods; `None` for `pairwise` or
    /// when the fit fails).
    #[serde(default)]
    pub linear_vls: Option<LinearVls>,
    /// The hop's stiffness by every registered method (crate::stiffness::METHODS).
    #[serde(default)]
    pub stiffness_by_method: crate::stiffness::ByMethod,
}

/// One contact: timing, rejection, metrics and profiles.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StanceAnalysis {
    /// Contact number in the trial (0-based, all contacts).
    pub index: usize,
    /// Touchdown, s.
    pub touchdown_s: f64,
    /// Takeoff, s.
    pub takeoff_s: f64,
    /// Contact time, s.
    pub contact_time_s: f64,
    /// Flight time to the next contact, s.
    pub flight_time_s: Option<f64>,
    /// Hop period touchdown to next touchdown, s.
    pub hop_period_s: Option<f64>,
    /// Jump height from the flight time, g t_f²/8, m.
    pub jump_height_m: Option<f64>,
    /// Why it was rejected, if it was.
    pub rejected: Option<Rejection>,
    /// Metrics (accepted stances only).
    pub metrics: Option<StanceMetrics>,
    /// Profiles (accepted stances only).
    pub profile: Option<StanceProfile>,
    /// Whether it is like its trial's other hops ([`crate::qc::hop_like`]; accepted stances).
    #[serde(default)]
    pub hop_like: Option<crate::qc::Verdict>,
    /// Profiles by the other spring methods (`estimate.profile_methods = "all"`; accepted
    /// stances only).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub other_profiles: Vec<StanceProfile>,
}

impl StanceAnalysis {
    /// A contact's timing alone (contact time; no flight, metrics or profile yet), as the
    /// `index`-th contact of its recording.
    pub fn timed(index: usize, c: &Contact) -> StanceAnalysis {
        StanceAnalysis {
            index,
            touchdown_s: c.touchdown_s,
            takeoff_s: c.takeoff_s,
            contact_time_s: c.takeoff_s - c.touchdown_s,
            flight_time_s: None,
            hop_period_s: None,
            jump_height_m: None,
            rejected: None,
            metrics: None,
            profile: None,
            hop_like: None,
            other_profiles: Vec::new(),
        }
    }
}

impl StanceProfile {
    /// Stiffness K in N/m: `stiffness_dimless` · BW / l_init.
    pub fn stiffness_n_per_m(&self, body_weight_n: f64, l_init_m: f64) -> Vec<Option<f64>> {
        self.stiffness_dimless
            .iter()
            .map(|k| k.map(|k| k * body_weight_n / l_init_m))
            .collect()
    }
}

/// The analysis of one trial.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrialAnalysis {
    /// Body weight, N.
    pub body_weight_n: f64,
    /// Body mass, kg.
    pub body_mass_kg: f64,
    /// l_init, m.
    pub l_init_m: f64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Flight-phase noise SD of the unfiltered F∥, N.
    pub force_noise_n: f64,
    /// Threshold used on the unfiltered force for the edges, N.
    pub edge_threshold_n: f64,
    /// What filter ran (for the record).
    pub filter: String,
    /// All contacts in time order.
    pub stances: Vec<StanceAnalysis>,
    /// Warnings of calibration and analysis (mass mismatch, plate sign, duplicate plates, …).
    #[serde(default)]
    pub warnings: Vec<String>,
    /// The whole recording, thinned, for the trial page.
    #[serde(default)]
    pub trace: TrialTrace,
    /// The trial's verdicts ([`crate::qc::trial_verdicts`]), in [`crate::qc::CHECKS`] order.
    #[serde(default)]
    pub verdicts: Vec<crate::qc::Verdict>,
}

impl TrialAnalysis {
    /// The accepted stances.
    pub fn accepted(&self) -> impl Iterator<Item = &StanceAnalysis> {
        self.stances.iter().filter(|s| s.rejected.is_none())
    }

    /// The trial's CoM and calibration checks.
    pub fn diagnostics(&self) -> crate::trace::Diagnostics {
        crate::trace::Diagnostics::of(&self.trace, self.body_weight_n)
    }
}

/// `x` (sampled at `rate_hz`) at time `t_s`, linearly interpolated, clamped to the samples.
fn sample_at_s(x: &[f64], rate_hz: f64, t_s: f64) -> f64 {
    base::numeric::interpolate_clamped(x, t_s * rate_hz)
}

/// Fills `None` runs by linear interpolation (held at the ends); returns the mask of real samples.
fn fill(x: &[Option<f64>]) -> (Vec<f64>, Vec<bool>) {
    let mask: Vec<bool> = x.iter().map(|v| v.is_some()).collect();
    let filled = base::numeric::fill_linear(x);
    (filled.into_iter().map(|v| v.unwrap_or(0.0)).collect(), mask)
}

/// Counts force peaks whose topographic prominence (height above the higher of the two
/// lowest points separating it from higher ground) is at least `prominence`; at least 1.
pub fn count_peaks(f: &[f64], prominence: f64) -> usize {
    let n = f.len();
    let base = |i: usize, step: isize| {
        let mut lowest = f[i];
        let mut j = i as isize + step;
        while j >= 0 && (j as usize) < n && f[j as usize] <= f[i] {
            lowest = lowest.min(f[j as usize]);
            j += step;
        }
        lowest
    };
    let count = (1..n.saturating_sub(1))
        .filter(|&i| f[i] > f[i - 1] && f[i] >= f[i + 1])
        .filter(|&i| f[i] - base(i, -1).max(base(i, 1)) >= prominence)
        .count();
    count.max(1)
}

/// Analyses a calibrated trial.
pub fn analyse(trial: &Trial, s: &Valid<EstimateSettings>) -> Result<TrialAnalysis, EstimateError> {
    let (path, kin, prepared) = prepare(trial, s)?;
    let Found {
        contacts,
        noise,
        thr,
    } = &prepared.found;
    let (noise, thr) = (*noise, *thr);
    let rate = trial.rate_hz;
    let bw = trial.body_weight_n;
    let g = trial.gravity_m_s2;
    let l_init = kin.l_init_m;
    let n = prepared.raw_f.len();
    let durations: Vec<f64> = contacts
        .iter()
        .enumerate()
        .filter(|(i, _)| *i > 0 && *i + 1 < contacts.len())
        .map(|(_, c)| c.takeoff_s - c.touchdown_s)
        .collect();
    let med = median(&durations);
    // The settings of every other spring method, when their profiles are kept too.
    let others: Vec<EstimateSettings> = match s.profile_methods {
        ProfileMethods::InUse => Vec::new(),
        ProfileMethods::All => [
            Method::Pairwise,
            Method::PinnedRestLength,
            Method::LinearVls,
        ]
        .into_iter()
        .filter(|m| *m != s.method)
        .map(|method| EstimateSettings {
            method,
            ..EstimateSettings::clone(s)
        })
        .collect(),
    };
    let mut stances: Vec<StanceAnalysis> = Vec::with_capacity(contacts.len());
    for (i, c) in contacts.iter().enumerate() {
        let contact_time_s = c.takeoff_s - c.touchdown_s;
        let next = contacts.get(i + 1);
        let flight_time_s = next.map(|nx| nx.touchdown_s - c.takeoff_s);
        let rejected = if i == 0 {
            Some(Rejection::FirstContact)
        } else if i + 1 == contacts.len() {
            Some(Rejection::LastContact)
        } else if c.start == 0 || c.end + 1 >= n {
            Some(Rejection::TrialEdge)
        } else if prepared.mask[c.start..=c.end].iter().any(|m| !m) {
            Some(Rejection::MarkerGap)
        } else if med.is_some_and(|m| (contact_time_s - m).abs() > s.duration_tolerance * m) {
            Some(Rejection::DurationOutlier {
                median_s: med.unwrap_or(0.0),
            })
        } else {
            None
        };
        let mut st = StanceAnalysis {
            flight_time_s,
            hop_period_s: next.map(|nx| nx.touchdown_s - c.touchdown_s),
            jump_height_m: flight_time_s.map(|t| g * t * t / 8.0),
            rejected,
            ..StanceAnalysis::timed(i, c)
        };
        if rejected.is_none() {
            let (m, p, other) = measure(trial, kin, &prepared, c, flight_time_s, s, &others)
                .map_err(|e| EstimateError::Fit {
                    path: path.clone(),
                    source: e,
                })?;
            st.other_profiles = other;
            st.metrics = Some(m);
            st.profile = Some(p);
        }
        stances.push(st);
    }
    let flights: Vec<(f64, f64)> = stances
        .windows(2)
        .map(|w| (w[0].takeoff_s, w[1].touchdown_s))
        .collect();
    let trace = trace(trial, &flights, 3000);
    if let Some(kind) = JumpKind::of(&stances, trace.quiet_s) {
        return Err(EstimateError::Jump {
            path,
            kind,
            contacts: stances.len(),
            flights: flights.len(),
            metrics: Box::new(JumpMetrics::of(
                kind,
                &stances,
                trace.jump.as_ref(),
                &trial.events,
                g,
            )),
        });
    }
    let verdicts = judge(&mut stances, &trace, bw, &s.qc);
    let mut warnings = trial.warnings.clone();
    warnings.extend(
        verdicts
            .iter()
            .filter(|v| v.outcome == crate::qc::Outcome::Fail)
            .map(|v| format!("QC {} failed: {}", v.check.name(), v.says)),
    );
    let unlike = crate::qc::HopLikeTally::of(&stances).unlike.len();
    if unlike > 0 {
        warnings.push(format!(
            "QC hop_like failed for {unlike} stance(s): the flight before them or their peak force is more than {}× the trial's median (a landing from a drop, a stumble); see qc_hop_like in the stances table",
            s.qc.hop_factor
        ));
    }
    if !stances.iter().any(|st| st.rejected.is_none()) {
        let mut reasons: Vec<String> = stances
            .iter()
            .filter_map(|st| st.rejected.as_ref().map(|r| r.name().to_string()))
            .collect();
        reasons.sort();
        reasons.dedup();
        return Err(EstimateError::NoStances {
            path,
            contacts: stances.len(),
            reasons: if reasons.is_empty() {
                "no contact reached the stance threshold".into()
            } else {
                reasons.join(", ")
            },
        });
    }
    Ok(TrialAnalysis {
        trace,
        verdicts,
        body_weight_n: bw,
        body_mass_kg: trial.body_mass_kg,
        l_init_m: l_init,
        rate_hz: rate,
        force_noise_n: noise,
        edge_threshold_n: thr,
        filter: format!(
            "Butterworth low-pass order {} at {} Hz, forward-backward (effective order {}), {:?} padding of {} samples",
            s.filter_order,
            s.cutoff_hz,
            2 * s.filter_order,
            s.padding,
            prepared.padlen
        ),
        stances,
        warnings,
    })
}

/// One accepted stance's metrics and profile by `s.method`, its stiffness by every registered
/// method, and its profiles by the `others` methods.
fn measure(
    trial: &Trial,
    kin: &ingest::Kinematics,
    p: &Prepared,
    c: &Contact,
    flight_time_s: Option<f64>,
    s: &EstimateSettings,
    others: &[EstimateSettings],
) -> Result<(StanceMetrics, StanceProfile, Vec<StanceProfile>), FitError> {
    let (bw, l_init) = (trial.body_weight_n, kin.l_init_m);
    let details = |s: &EstimateSettings| {
        stance_details(trial, kin, c, &p.ff, &p.raw_f, &p.lf, &p.dl, s, bw, l_init)
    };
    let (mut m, profile) = details(s)?;
    m.stiffness_by_method = by_method(
        trial,
        kin,
        c,
        (&p.raw_f, &p.lf),
        flight_time_s,
        &profile,
        bw / l_init,
    );
    let other = others
        .iter()
        .map(|o| details(o).map(|(_, q)| q))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((m, profile, other))
}

/// The last complete contact of a stretch of recording that ends in the flight after it (a
/// live stream's latest hop, docs/method.md §11): the same filter, edges and spring fit as
/// [`analyse`], on this stretch alone. Its `flight_time_s` and `hop_period_s` are `None` (the
/// next contact is not yet seen) and it is never rejected for its place in the stretch; `None`
/// when the stretch holds no contact with samples before and after it.
pub fn analyse_last_hop(
    trial: &Trial,
    s: &Valid<EstimateSettings>,
) -> Result<Option<StanceAnalysis>, EstimateError> {
    let (path, kin, prepared) = prepare(trial, s)?;
    let n = prepared.raw_f.len();
    let Some((index, c)) = crate::stance::last_whole(&prepared.found.contacts, n) else {
        return Ok(None);
    };
    let gap = prepared.mask[c.start..=c.end].iter().any(|m| !m);
    let mut st = StanceAnalysis {
        rejected: gap.then_some(Rejection::MarkerGap),
        ..StanceAnalysis::timed(index, c)
    };
    if !gap {
        let (m, p, _) = measure(trial, kin, &prepared, c, None, s, &[])
            .map_err(|e| EstimateError::Fit { path, source: e })?;
        st.metrics = Some(m);
        st.profile = Some(p);
    }
    Ok(Some(st))
}

/// The contacts of a trial seen on its vertical force alone, no CoM needed: the same filter,
/// thresholds and edges as [`analyse`] places on F∥ (mains hum is not taken out). The live
/// path of a force-only stream.
pub fn force_contacts(
    trial: &Trial,
    s: &Valid<EstimateSettings>,
) -> Result<Vec<Contact>, EstimateError> {
    let path = trial.force_path.display().to_string();
    let filter_error = |e| EstimateError::Filter {
        path: path.clone(),
        source: e,
    };
    let filt =
        Butterworth::low_pass(s.filter_order, s.cutoff_hz, trial.rate_hz).map_err(filter_error)?;
    let raw: Vec<f64> = trial.force_n.iter().map(|f| f[2]).collect();
    let ff = filt.filtfilt(&raw, s.padding, None).map_err(filter_error)?;
    Ok(contacts_in(&raw, &ff, s, trial.body_weight_n, trial.rate_hz).contacts)
}

/// A trial's signals ready for its stances: F∥ and L filled (with the mask of real samples),
/// low-passed, dL/dt, and the contacts found on them (the steps [`analyse`] and
/// [`analyse_last_hop`] share).
struct Prepared {
    raw_f: Vec<f64>,
    mask: Vec<bool>,
    ff: Vec<f64>,
    lf: Vec<f64>,
    dl: Vec<f64>,
    found: Found,
    padlen: usize,
}

/// Checks that the trial has a CoM, then fills, low-passes and
/// differentiates the leg signals, takes out mains hum when asked, and finds the contacts.
/// Returns the trial's name for messages and its kinematics beside the signals.
fn prepare<'t>(
    trial: &'t Trial,
    s: &EstimateSettings,
) -> Result<(String, &'t ingest::Kinematics, Prepared), EstimateError> {
    let path = trial.force_path.display().to_string();
    let kin = trial
        .kinematics
        .as_ref()
        .ok_or_else(|| EstimateError::NoKinematics { path: path.clone() })?;
    let path = path.as_str();
    let rate = trial.rate_hz;
    let bw = trial.body_weight_n;
    let filt = Butterworth::low_pass(s.filter_order, s.cutoff_hz, rate).map_err(|e| {
        EstimateError::Filter {
            path: path.to_string(),
            source: e,
        }
    })?;
    let (mut raw_f, mask) = fill(&kin.leg_force_n);
    let (raw_l, _) = fill(&kin.leg_length_m);
    let low_pass = |x: &[f64]| {
        filt.filtfilt(x, s.padding, None)
            .map_err(|e| EstimateError::Filter {
                path: path.to_string(),
                source: e,
            })
    };
    let mains_hz = s.mains_hum.frequency_hz();
    if let Some(hz) = mains_hz.filter(|&hz| rate < 4.0 * hz) {
        return Err(EstimateError::Setting {
            name: "estimate.mains_hum".into(),
            reason: format!(
                "found {} for a force sampled at {rate} Hz, expected a rate of at least {} Hz (four samples per mains period)",
                s.mains_hum.name(),
                4.0 * hz
            ),
        });
    }
    let lf = low_pass(&raw_l)?;
    let mut ff = low_pass(&raw_f)?;
    let mut found = contacts_in(&raw_f, &ff, s, bw, rate);
    if let Some(mains_hz) = mains_hz {
        // The flights between the contacts found with the hum; then everything again without.
        let flights: Vec<(usize, usize)> = found
            .contacts
            .windows(2)
            .map(|w| {
                let a = (w[0].takeoff_s * rate).ceil() as usize;
                (a, ((w[1].touchdown_s * rate).floor() as usize).max(a))
            })
            .collect();
        remove_hum(&mut raw_f, &flights, mains_hz, rate, HUM_REACH_S);
        ff = low_pass(&raw_f)?;
        found = contacts_in(&raw_f, &ff, s, bw, rate);
    }
    let n = raw_f.len();
    // Derivative of the filtered leg length (central differences), m/s.
    let mut dl = vec![0.0; n];
    for i in 1..n.saturating_sub(1) {
        dl[i] = (lf[i + 1] - lf[i - 1]) * rate / 2.0;
    }
    if n > 1 {
        dl[0] = (lf[1] - lf[0]) * rate;
        dl[n - 1] = (lf[n - 1] - lf[n - 2]) * rate;
    }
    Ok((
        path.to_string(),
        kin,
        Prepared {
            raw_f,
            mask,
            ff,
            lf,
            dl,
            found,
            padlen: filt.default_padlen(),
        },
    ))
}

/// Longest flight of a jump, s (a 1.2 m jump).
pub const MAX_JUMP_FLIGHT_S: f64 = 1.0;

/// A jump that a recording of one or two flights is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JumpKind {
    /// Standing, one flight, a landing.
    Vertical,
    /// Standing (on a box or a plate), a drop, one contact, a flight, a landing.
    Drop,
}

impl std::fmt::Display for JumpKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            JumpKind::Vertical => "countermovement or squat jump",
            JumpKind::Drop => "drop jump",
        })
    }
}

impl JumpKind {
    /// The jump a trial's contacts make, if they make one: after quiet standing (`quiet_s`,
    /// within the first contact), two contacts (standing, landing) are a vertical jump, three
    /// a drop jump; hopping has more, and a run has no standing.
    pub fn of(stances: &[StanceAnalysis], quiet_s: Option<[f64; 2]>) -> Option<JumpKind> {
        let standing = quiet_s
            .zip(stances.first())
            .is_some_and(|(q, first)| q[1] <= first.takeoff_s);
        // A flight of a second is a 1.2 m jump: longer ones are a plate left, not a jump.
        let human = standing
            && stances
                .iter()
                .filter_map(|s| s.flight_time_s)
                .all(|t| t < MAX_JUMP_FLIGHT_S);
        match stances.len() {
            2 if human => Some(JumpKind::Vertical),
            3 if human => Some(JumpKind::Drop),
            _ => None,
        }
    }
}

/// A jump's metrics: its height from the flight time g·T²/8 (and, for a jump from quiet
/// standing, from the take-off velocity); for a drop jump the contact time, the reactive
/// strength index (the jump's height over its contact time) and the drop height g·T₀²/2 from
/// the first flight T₀.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JumpMetrics {
    /// Which jump.
    pub kind: JumpKind,
    /// Take-off of the jump's (last) flight, s.
    pub takeoff_s: Option<f64>,
    /// Its landing, s.
    pub landing_s: Option<f64>,
    /// Its flight time, s.
    pub flight_time_s: Option<f64>,
    /// Height from the flight time, g·T²/8, m.
    pub height_flight_time_m: Option<f64>,
    /// Vertical take-off velocity from the impulse after quiet standing, m/s (vertical jumps).
    pub takeoff_velocity_m_per_s: Option<f64>,
    /// Height from that velocity, v²/(2g), m.
    pub height_velocity_m: Option<f64>,
    /// Contact time between the drop and the jump, s (drop jumps).
    pub contact_time_s: Option<f64>,
    /// Reactive strength index, height (flight time) over contact time, m/s (drop jumps).
    pub reactive_strength_index_m_per_s: Option<f64>,
    /// Drop height from the first flight, g·T₀²/2, m (drop jumps).
    pub drop_height_m: Option<f64>,
    /// The recording's own take-off event (a C3D `EVENT` labelled `Take-Off`, `Takeoff`,
    /// `Foot Off` or `Toe Off`), s: the last one before the force's landing.
    pub event_takeoff_s: Option<f64>,
    /// Its landing event after it (`Landing`, `Touchdown`, `Foot Strike`), s.
    pub event_landing_s: Option<f64>,
    /// Height from the events' flight time, g·T²/8, m.
    pub height_events_m: Option<f64>,
}

/// Whether an event label names a take-off (`Some(true)`) or a landing (`Some(false)`):
/// letters and digits only, case ignored.
fn event_kind(label: &str) -> Option<bool> {
    let key: String = label
        .chars()
        .filter(char::is_ascii_alphanumeric)
        .map(|c| c.to_ascii_lowercase())
        .collect();
    match key.as_str() {
        "takeoff" | "footoff" | "toeoff" => Some(true),
        "landing" | "touchdown" | "footstrike" | "initialcontact" => Some(false),
        _ => None,
    }
}

/// The recording's take-off and landing events around the jump's flight (`landing_s`: the
/// force's landing): the last take-off event before it and the first landing event after that.
fn event_flight(events: &[ingest::Event], landing_s: Option<f64>) -> Option<(f64, f64)> {
    let before = landing_s.unwrap_or(f64::INFINITY) + 0.2;
    let takeoff = events
        .iter()
        .filter(|e| event_kind(&e.label) == Some(true) && e.time_s < before)
        .map(|e| e.time_s)
        .fold(None, |m: Option<f64>, t| Some(m.map_or(t, |m| m.max(t))))?;
    let landing = events
        .iter()
        .filter(|e| event_kind(&e.label) == Some(false) && e.time_s > takeoff)
        .map(|e| e.time_s)
        .fold(None, |m: Option<f64>, t| Some(m.map_or(t, |m| m.min(t))))?;
    Some((takeoff, landing))
}

impl JumpMetrics {
    /// The metrics of a jump of `kind` from its stances (`first`: the jump after quiet
    /// standing, as the trace found it).
    pub fn of(
        kind: JumpKind,
        stances: &[StanceAnalysis],
        first: Option<&ingest::Jump>,
        events: &[ingest::Event],
        g: f64,
    ) -> Self {
        // The last flight's time and its height g·T²/8, as the stance before it holds them.
        let last = stances
            .iter()
            .enumerate()
            .rev()
            .find(|(_, s)| s.flight_time_s.is_some());
        let height = last.and_then(|(_, s)| s.jump_height_m);
        let vertical = kind == JumpKind::Vertical;
        let drop = kind == JumpKind::Drop;
        let contact = stances.get(1).filter(|_| drop).map(|s| s.contact_time_s);
        let landing_s = last
            .and_then(|(i, _)| stances.get(i + 1))
            .map(|s| s.touchdown_s);
        let by_events = event_flight(events, landing_s);
        JumpMetrics {
            kind,
            takeoff_s: last.map(|(_, s)| s.takeoff_s),
            landing_s: last
                .and_then(|(i, _)| stances.get(i + 1))
                .map(|s| s.touchdown_s),
            flight_time_s: last.and_then(|(_, s)| s.flight_time_s),
            height_flight_time_m: height,
            takeoff_velocity_m_per_s: first.filter(|_| vertical).map(|j| j.takeoff_velocity_m_s),
            height_velocity_m: first.filter(|_| vertical).map(|j| j.height_from_velocity_m),
            contact_time_s: contact,
            reactive_strength_index_m_per_s: height.zip(contact).map(|(h, c)| h / c),
            drop_height_m: stances
                .first()
                .filter(|_| drop)
                .and_then(|s| s.flight_time_s)
                .map(|t| g * t * t / 2.0),
            event_takeoff_s: by_events.map(|e| e.0),
            event_landing_s: by_events.map(|e| e.1),
            height_events_m: by_events.map(|(a, b)| g * (b - a) * (b - a) / 8.0),
        }
    }
}

impl std::fmt::Display for JumpMetrics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut parts = Vec::new();
        if let (Some(t), Some(h)) = (self.flight_time_s, self.height_flight_time_m) {
            parts.push(format!(
                "jump height {:.1} cm from the flight time ({t:.3} s)",
                100.0 * h
            ));
        }
        if let (Some(h), Some(v)) = (self.height_velocity_m, self.takeoff_velocity_m_per_s) {
            parts.push(format!(
                "{:.1} cm from the take-off velocity ({v:.2} m/s)",
                100.0 * h
            ));
        }
        if let Some(c) = self.contact_time_s {
            parts.push(format!("contact time {c:.3} s"));
        }
        if let Some(r) = self.reactive_strength_index_m_per_s {
            parts.push(format!(
                "reactive strength index {r:.2} m/s (height / contact time)"
            ));
        }
        if let Some(d) = self.drop_height_m {
            parts.push(format!(
                "drop height {:.1} cm from the first flight",
                100.0 * d
            ));
        }
        parts.push(
            "legspring's leg-spring analysis needs hopping; `legspring inspect` gives the jump's force"
                .into(),
        );
        f.write_str(&parts.join("; "))
    }
}

/// The verdicts of a trial's checks ([`crate::qc`]): each accepted stance's hop-like verdict,
/// then the trial's; under `estimate.qc.policy = "exclude"` a failing hop-like verdict rejects
/// its stance and a failing trial verdict every accepted stance, as `qc_<check>`.
fn judge(
    stances: &mut [StanceAnalysis],
    trace: &TrialTrace,
    bw: f64,
    q: &crate::qc::QcSettings,
) -> Vec<crate::qc::Verdict> {
    use crate::qc::{Outcome, QcPolicy};
    let exclude = q.policy == QcPolicy::Exclude;
    let hop_like = crate::qc::hop_like(stances, q);
    for (st, v) in stances.iter_mut().zip(hop_like) {
        if exclude && v.as_ref().is_some_and(|v| v.outcome == Outcome::Fail) {
            st.rejected = Some(Rejection::Qc {
                check: crate::qc::Check::HopLike,
            });
        }
        st.hop_like = v;
    }
    let accepted = stances.iter().filter(|st| st.rejected.is_none()).count();
    let verdicts = crate::qc::trial_verdicts(trace, bw, accepted, q);
    let failed = verdicts.iter().find(|v| v.outcome == Outcome::Fail);
    if let (true, Some(failed)) = (exclude, failed) {
        for st in stances.iter_mut().filter(|st| st.rejected.is_none()) {
            st.rejected = Some(Rejection::Qc {
                check: failed.check,
            });
        }
    }
    verdicts
}

/// The contacts of a trial and the thresholds that placed them.
struct Found {
    contacts: Vec<Contact>,
    /// Robust SD of the unfiltered force in flight, N.
    noise: f64,
    /// The raw-force edge threshold, N.
    thr: f64,
}

/// Contacts on the filtered force `ff`, their edges placed on the unfiltered `raw_f` as the
/// settings say (docs/method.md §5).
fn contacts_in(raw_f: &[f64], ff: &[f64], s: &EstimateSettings, bw: f64, rate: f64) -> Found {
    // Flight noise: robust SD (MAD) of the unfiltered force where the filtered force is low.
    let flight: Vec<f64> = (0..ff.len())
        .filter(|&i| ff[i].abs() < 0.005 * bw)
        .map(|i| raw_f[i])
        .collect();
    let noise = base::numeric::robust_sd(&flight).unwrap_or(0.0);
    let thr = (s.stance_threshold_bw * bw).max(s.noise_factor * noise);
    let on = thr + s.hysteresis_bw * bw;
    let off = (thr - s.hysteresis_bw * bw).max(0.5 * thr);
    let min_samples = (s.min_contact_s * rate).ceil() as usize;
    let mut contacts: Vec<Contact> = detect(ff, on, off, min_samples, rate);
    if s.edge_detection == EdgeDetection::Raw {
        let window = (0.015 * rate).ceil() as usize;
        contacts = contacts
            .iter()
            .map(|c| refine(raw_f, c, thr, window, 3, rate))
            .collect();
    }
    if s.method.model_based() {
        contacts = contacts
            .iter()
            .map(|c| force_zero_events(raw_f, ff, c, s, rate))
            .collect();
    }
    Found {
        contacts,
        noise,
        thr,
    }
}

/// A contact's touchdown and takeoff moved to where the unfiltered force extrapolates to zero
/// ([`extrapolate_edge`]), each kept at its threshold crossing when the fit finds no root within
/// 10 ms.
fn force_zero_events(
    raw_f: &[f64],
    ff: &[f64],
    c: &Contact,
    s: &EstimateSettings,
    rate: f64,
) -> Contact {
    let n = raw_f.len();
    if n == 0 || c.end < c.start {
        return *c;
    }
    let peak = ff[c.start..=c.end.min(n - 1)]
        .iter()
        .cloned()
        .fold(f64::MIN, f64::max);
    let first = ((c.touchdown_s * rate).ceil() as usize).min(n - 1);
    let last = ((c.takeoff_s * rate).floor() as usize).min(n - 1);
    let mut out = *c;
    let fit = EdgeFit {
        peak_n: peak,
        fraction: s.edge_fit_fraction,
        rate_hz: rate,
        max_shift_s: 0.01,
    };
    if let Some(e) = extrapolate_edge(raw_f, first, 1, c.touchdown_s, &fit) {
        out.touchdown_s = e.time_s;
    }
    if let Some(e) = extrapolate_edge(raw_f, last, -1, c.takeoff_s, &fit) {
        out.takeoff_s = e.time_s;
    }
    if out.takeoff_s <= out.touchdown_s {
        return *c;
    }
    out
}

/// K, L0, compression and E_spr of a stance by a model-based method, from unfiltered force and
/// leg length at the 100 samples between the force-zero events.
struct ModelSpring {
    stiffness: Vec<Option<f64>>,
    rest_length: Vec<Option<f64>>,
    compression: Vec<Option<f64>>,
    e_spr: Vec<Option<f64>>,
    linear_vls: Option<LinearVls>,
}

fn model_spring(
    method: Method,
    times: &[f64; 100],
    leg_length: &[f64],
    force: &[f64],
    s: &EstimateSettings,
    g: f64,
    l_init: f64,
) -> ModelSpring {
    // L0 = L where F = 0: at the two events, the first and last samples.
    let (l0_td, l0_to) = (leg_length[0], leg_length[99]);
    let tau: Vec<f64> = times
        .iter()
        .map(|t| (t - times[0]) * (g / l_init).sqrt())
        .collect();
    let vls = fit_linear_vls(&tau, leg_length, force, l0_td, l0_to);
    let (stiffness, rest_length): (Vec<Option<f64>>, Vec<f64>) = match method {
        Method::LinearVls => match vls {
            Some(v) => (
                tau.iter().map(|&t| Some(v.stiffness(t))).collect(),
                tau.iter().map(|&t| v.rest_length(t)).collect(),
            ),
            None => (vec![None; 100], vec![f64::NAN; 100]),
        },
        _ => pinned(force, leg_length, l0_td, l0_to, s.min_compression_linit),
    };
    let rest_length: Vec<Option<f64>> = rest_length
        .into_iter()
        .map(|v| v.is_finite().then_some(v))
        .collect();
    let compression: Vec<Option<f64>> = (0..100)
        .map(|j| rest_length[j].map(|l0| l0 - leg_length[j]))
        .collect();
    let e_spr = (0..100)
        .map(|j| match method {
            Method::LinearVls => Some(0.5 * stiffness[j]? * compression[j]?.powi(2)),
            // K·(L0 − L) = F, so ½K(L0 − L)² = ½F(L0 − L), defined even where K is not.
            _ => Some(0.5 * force[j] * compression[j]?),
        })
        .collect();
    ModelSpring {
        stiffness,
        rest_length,
        compression,
        e_spr,
        linear_vls: vls,
    }
}

/// Every registered stiffness method on one accepted stance: the vertical force as recorded,
/// the leg and its force (filled, filtered leg length), the CoM in use where it has no gap, and
/// the profile's mean K (dimensionless × m g / l_init).
fn by_method(
    trial: &Trial,
    kin: &ingest::Kinematics,
    c: &Contact,
    (leg_force, leg_length): (&[f64], &[f64]),
    flight_time_s: Option<f64>,
    profile: &StanceProfile,
    n_per_m_per_dimless: f64,
) -> crate::stiffness::ByMethod {
    // The samples between touchdown and takeoff (the detection window on the filtered force
    // starts and ends outside them, where the leg is still in the air).
    let (a, b) = c.samples_between(trial.rate_hz, trial.force_n.len());
    let vertical: Vec<f64> = trial.force_n[a..=b].iter().map(|f| f[2]).collect();
    let com: Option<Vec<f64>> = kin.com_m[a..=b].iter().map(|p| p.map(|p| p[2])).collect();
    let ks: Vec<f64> = profile
        .stiffness_dimless
        .iter()
        .flatten()
        .copied()
        .collect();
    let hop = crate::stiffness::Hop {
        contact_time_s: c.takeoff_s - c.touchdown_s,
        flight_time_s,
        mass_kg: trial.body_mass_kg,
        gravity_m_s2: trial.gravity_m_s2,
        rate_hz: trial.rate_hz,
        vertical_force_n: &vertical,
        com_height_m: com.as_deref(),
        leg_length_m: &leg_length[a..=b],
        leg_force_n: &leg_force[a..=b],
        profile_mean_k_n_per_m: base::numeric::mean(&ks).map(|k| k * n_per_m_per_dimless),
    };
    crate::stiffness::ByMethod::of(&hop)
}

#[allow(clippy::too_many_arguments)]
fn stance_details(
    trial: &Trial,
    kin: &ingest::Kinematics,
    c: &Contact,
    ff: &[f64],
    raw_f: &[f64],
    lf: &[f64],
    dl: &[f64],
    s: &EstimateSettings,
    bw: f64,
    l_init: f64,
) -> Result<(StanceMetrics, StanceProfile), FitError> {
    let rate = trial.rate_hz;
    let g = trial.gravity_m_s2;
    let times = normalised_times(c.touchdown_s, c.takeoff_s);
    let leg_length: Vec<f64> = times
        .iter()
        .map(|&t| sample_at_s(lf, rate, t) / l_init)
        .collect();
    // The model-based methods read the unfiltered force: the filter smears the contact edges.
    let force_source = if s.method.model_based() { raw_f } else { ff };
    let force: Vec<f64> = times
        .iter()
        .map(|&t| sample_at_s(force_source, rate, t) / bw)
        .collect();
    let v0 = (g * l_init).sqrt();
    let e_kin: Vec<f64> = times
        .iter()
        .map(|&t| 0.5 * (sample_at_s(dl, rate, t) / v0).powi(2))
        .collect();
    let pairs: Vec<Pair> = (0..50)
        .map(|p| Pair {
            leg_length_linit: [leg_length[2 * p], leg_length[2 * p + 1]],
            force_bw: [force[2 * p], force[2 * p + 1]],
        })
        .collect();
    let fits = fit_pairs(&pairs, &s.fit)?;
    let mean_dl = fits
        .iter()
        .map(|f| f.leg_length_step_linit.abs())
        .sum::<f64>()
        / 50.0;
    let conditioning: Vec<f64> = fits
        .iter()
        .map(|f| {
            if mean_dl > 0.0 {
                f.leg_length_step_linit.abs() / mean_dl
            } else {
                0.0
            }
        })
        .collect();
    let tc = c.takeoff_s - c.touchdown_s;
    let away_from_edges = |p: usize| {
        let (t1, t2) = (
            times[2 * p] - c.touchdown_s,
            times[2 * p + 1] - c.touchdown_s,
        );
        t1 >= s.edge_guard_s && tc - t2 >= s.edge_guard_s
    };
    let well: Vec<bool> = fits
        .iter()
        .zip(&conditioning)
        .enumerate()
        .map(|(p, (f, &cnd))| {
            cnd >= s.well_conditioned_min && f.status != FitStatus::Degenerate && away_from_edges(p)
        })
        .collect();
    let model = s
        .method
        .model_based()
        .then(|| model_spring(s.method, &times, &leg_length, &force, s, g, l_init));
    let (stiffness, rest_length, compression, e_spr) = match &model {
        Some(m) => (
            m.stiffness.clone(),
            m.rest_length.clone(),
            m.compression.clone(),
            m.e_spr.clone(),
        ),
        None => pairwise_spring(&fits, &leg_length),
    };
    let e_com: Vec<f64> = (0..100).map(|j| e_kin[j] + leg_length[j]).collect();
    let e_tot: Vec<Option<f64>> = (0..100).map(|j| e_spr[j].map(|e| e + e_com[j])).collect();
    // Peak on the filtered force at full rate.
    let (a, b) = (c.start, c.end);
    let (imax, fmax) =
        (a..=b)
            .map(|i| (i, ff[i]))
            .fold((a, f64::MIN), |m, x| if x.1 > m.1 { x } else { m });
    let peak_time_s = imax as f64 / rate - c.touchdown_s;
    // CoM displacement from touchdown to its lowest point; none without a CoM at touchdown.
    let com_disp = kin.com_m[a].map(|p| p[2]).map(|z_td| {
        let z_min = (a..=b)
            .filter_map(|i| kin.com_m[i].map(|p| p[2]))
            .fold(f64::INFINITY, f64::min);
        z_td - z_min
    });
    let lin = linear_spring_fit(&leg_length, &force);
    let perp: Vec<f64> = (a..=b)
        .filter_map(|i| kin.perpendicular_force_n[i])
        .collect();
    let metrics = StanceMetrics {
        peak_force_bw: fmax / bw,
        peak_time_s,
        asymmetry: (peak_time_s - tc / 2.0) / (tc / 2.0),
        force_peaks: count_peaks(&force, s.peak_prominence_bw),
        com_displacement_m: com_disp,
        // F_max/ΔCoM: none for a zero (or missing) displacement.
        vertical_stiffness_n_per_m: com_disp.filter(|d| *d != 0.0).map(|d| fmax / d),
        linear_stiffness_dimless: lin.map(|l| l.stiffness_dimless),
        linear_stiffness_kn_per_m: lin.map(|l| l.stiffness_dimless * bw / l_init / 1000.0),
        linear_rest_length_linit: lin.map(|l| l.rest_length_linit),
        linear_r2: lin.map(|l| l.r2),
        constrained_pair_fraction: fits.iter().filter(|f| f.status.constrained()).count() as f64
            / 50.0,
        well_conditioned_fraction: well.iter().filter(|w| **w).count() as f64 / 50.0,
        leg_length_touchdown_linit: leg_length[0],
        leg_length_takeoff_linit: leg_length[99],
        mean_perpendicular_force_bw: perp.iter().sum::<f64>() / perp.len().max(1) as f64 / bw,
        linear_vls: model.as_ref().and_then(|m| m.linear_vls),
        stiffness_by_method: Default::default(),
    };
    let profile = StanceProfile {
        method: s.method,
        e_pot_mgl: leg_length.clone(),
        leg_length_linit: leg_length,
        force_bw: force,
        stiffness_dimless: stiffness,
        rest_length_linit: rest_length,
        compression_linit: compression,
        e_kin_mgl: e_kin,
        e_com_mgl: e_com,
        e_spr_mgl: e_spr,
        e_tot_mgl: e_tot,
        pairs: fits,
        well_conditioned: well,
        conditioning,
    };
    Ok((metrics, profile))
}

/// The pairwise fit's K, L0, compression and E_spr at the 100 samples.
type SpringProfiles = (
    Vec<Option<f64>>,
    Vec<Option<f64>>,
    Vec<Option<f64>>,
    Vec<Option<f64>>,
);

fn pairwise_spring(fits: &[PairFit], leg_length: &[f64]) -> SpringProfiles {
    let stiffness: Vec<Option<f64>> = (0..100).map(|j| fits[j / 2].stiffness_dimless).collect();
    // With the stiffness bound active the optimum is degenerate (K → 0, L0 → ∞): L0, ΔL and
    // E_spr = ½ F²/K are undefined there, so they are `None` (the pair keeps its status).
    let rest_length: Vec<Option<f64>> = (0..100)
        .map(|j| match fits[j / 2].status {
            FitStatus::StiffnessBound => None,
            _ => fits[j / 2].rest_length_linit,
        })
        .collect();
    let compression: Vec<Option<f64>> = (0..100)
        .map(|j| rest_length[j].map(|l0| l0 - leg_length[j]))
        .collect();
    let e_spr: Vec<Option<f64>> = (0..100)
        .map(|j| Some(0.5 * stiffness[j]? * compression[j]?.powi(2)))
        .collect();
    (stiffness, rest_length, compression, e_spr)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peaks_single_and_double() {
        let single: Vec<f64> = (0..100)
            .map(|j| 3.0 * (std::f64::consts::PI * j as f64 / 99.0).sin())
            .collect();
        assert_eq!(count_peaks(&single, 0.1), 1);
        let double: Vec<f64> = (0..100)
            .map(|j| {
                let x = j as f64 / 99.0;
                2.0 * (std::f64::consts::PI * x).sin()
                    * (1.0 - 0.6 * (-((x - 0.5) / 0.12).powi(2)).exp())
            })
            .collect();
        assert_eq!(count_peaks(&double, 0.1), 2);
    }

    #[test]
    fn fill_interpolates_and_masks() {
        let (v, m) = fill(&[Some(1.0), None, None, Some(4.0), None]);
        assert_eq!(v, vec![1.0, 2.0, 3.0, 4.0, 4.0]);
        assert_eq!(m, vec![true, false, false, true, false]);
    }

    #[test]
    fn a_jumps_events_are_found_by_their_labels_around_its_flight() {
        let ev = |label: &str, time_s: f64| ingest::Event {
            label: label.into(),
            context: "General".into(),
            time_s,
        };
        let events = [
            ev("Foot Strike", 0.5),
            ev("Take-Off", 1.0),
            ev("Event", 1.2),
            ev("TAKE OFF", 2.00),
            ev("Landing", 2.45),
            ev("foot_strike", 3.0),
        ];
        assert_eq!(event_flight(&events, Some(2.44)), Some((2.0, 2.45)));
        assert_eq!(event_flight(&events[..2], Some(2.44)), None);
        assert_eq!(event_kind("Toe-Off"), Some(true));
        assert_eq!(event_kind("Initial Contact"), Some(false));
        assert_eq!(event_kind("Start"), None);
    }
}
