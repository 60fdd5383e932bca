//! Settings of ingest and calibration (docs/method.md §1–2b): what every `[ingest]` key means,
//! its default and its range.

use crate::com::{GapPolicy, MarkerMap};
use crate::plate::MomentUnit;
use serde::{Deserialize, Serialize};

/// How the first quiet-standing window is found (docs/method.md §1): a seed window with a
/// steady load, extended while a short moving mean stays in a band around the seed mean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct QuietSettings {
    /// Shortest window accepted, s (default 1.0).
    pub min_s: f64,
    /// Length of the seed window, s (default 0.5).
    pub seed_s: f64,
    /// Step between seed windows tried, s (default 0.1).
    pub step_s: f64,
    /// The seed's mean vertical force must exceed this, N (default 100).
    pub min_load_n: f64,
    /// The seed's SD must be below this fraction of its mean (default 0.02).
    pub max_sd_fraction: f64,
    /// The band half-width is the larger of this fraction of the seed mean (default 0.03) …
    pub band_fraction: f64,
    /// … and this many seed SDs (default 5).
    pub band_sds: f64,
    /// Length of the moving mean that must stay in the band, s (default 0.05).
    pub moving_mean_s: f64,
    /// Dropped from the end of the window (the lead-in to the first hop), s (default 0.1).
    pub tail_s: f64,
}

impl Default for QuietSettings {
    fn default() -> Self {
        QuietSettings {
            min_s: 1.0,
            seed_s: 0.5,
            step_s: 0.1,
            min_load_n: 100.0,
            max_sd_fraction: 0.02,
            band_fraction: 0.03,
            band_sds: 5.0,
            moving_mean_s: 0.05,
            tail_s: 0.1,
        }
    }
}

impl QuietSettings {
    /// Checks every field's range; the error names `ingest.quiet.key`.
    pub fn validate(&self) -> std::result::Result<(), base::InvalidSetting> {
        use base::check::setting;
        setting("ingest.quiet.min_s", self.min_s, 0.1, 60.0, "s")?;
        setting("ingest.quiet.seed_s", self.seed_s, 0.01, 10.0, "s")?;
        setting("ingest.quiet.step_s", self.step_s, 0.001, 10.0, "s")?;
        setting("ingest.quiet.min_load_n", self.min_load_n, 0.0, 1e5, "N")?;
        setting(
            "ingest.quiet.max_sd_fraction",
            self.max_sd_fraction,
            0.0,
            1.0,
            "",
        )?;
        setting(
            "ingest.quiet.band_fraction",
            self.band_fraction,
            0.0,
            1.0,
            "",
        )?;
        setting("ingest.quiet.band_sds", self.band_sds, 0.0, 100.0, "SDs")?;
        setting(
            "ingest.quiet.moving_mean_s",
            self.moving_mean_s,
            0.001,
            1.0,
            "s",
        )?;
        setting("ingest.quiet.tail_s", self.tail_s, 0.0, 10.0, "s")?;
        Ok(())
    }
}

/// The default gravitational acceleration, m/s².
pub const STANDARD_GRAVITY_M_S2: f64 = 9.81;

/// How the unloaded-plate offset is removed.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Zeroing {
    /// Leave the signal as recorded.
    None,
    /// `flight_line` on a plate whose flights show a drift beyond their noise (a vertical
    /// slope more than [`DRIFT_SE`] standard errors from zero that moves the reading by more
    /// than `ingest.zero_threshold_n` over the recording, from three flights on), else
    /// `constant` (the default: on the lab-like cohort it matches `flight_line` where plates
    /// drift and `constant` where they do not; BENCHMARKS.md).
    #[default]
    Auto,
    /// Subtract the median over flight phases of each flight's mean reading (per channel).
    Constant,
    /// Subtract a baseline interpolated linearly between the flight phases and extrapolated
    /// with the fitted drift rate before the first and after the last (follows a drift that is
    /// not linear, and each flight's noise with it).
    FlightInterpolated,
    /// Subtract one least-squares line per channel through the flight phases' mean readings: a
    /// constant offset and a linear drift, with every flight's noise averaged out.
    FlightLine,
}

/// Which plates make up the ground-reaction force.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum PlateCombination {
    /// Sum every plate with at least 5 % of the largest mean load; CoP weighted by the
    /// plates' vertical forces (default: one foot per plate works).
    #[default]
    Sum,
    /// Only the most loaded plate.
    MostLoaded,
}

/// Settings of ingest and calibration; every field has a documented default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct IngestSettings {
    /// The built-in marker set (default `thesis17`; `plug-in-gait`), used unless a map is given.
    pub marker_set: crate::com::MarkerSet,
    /// Marker-to-landmark map of one's own (`[ingest.marker_map]`; landmarks left out keep the
    /// thesis's names); when given it replaces the preset.
    pub marker_map: Option<MarkerMap>,
    /// Longest marker gap filled by linear interpolation, s (default 0.020).
    pub max_gap_s: f64,
    /// What to do with longer gaps (default `refuse`).
    pub gap_policy: GapPolicy,
    /// Unit of moments in QTM force exports (default `newton_metre`).
    pub moment_unit: MomentUnit,
    /// CoP is undefined below this vertical force, N (default 80): below it the plate's noise
    /// moves the CoP by millimetres, and a leaning leg's length with it.
    pub cop_min_force_n: f64,
    /// Which plates are summed (default `sum`).
    pub plates: PlateCombination,
    /// Plate offset removal (default `constant`).
    pub zeroing: Zeroing,
    /// Subtract the offset only when the flight residual exceeds this, N (default 1).
    pub zero_threshold_n: f64,
    /// A flight phase for zeroing is a run below this fraction of body weight (default 0.1).
    pub flight_fraction_bw: f64,
    /// How the quiet-standing window is found.
    pub quiet: QuietSettings,
    /// Warn when the metadata mass differs from BW/g by more than this fraction (default 0.03).
    pub mass_tolerance: f64,
    /// Fail the trial when the metadata mass differs from BW/g by more than this fraction, or
    /// than `mass_tolerance` where that is larger (default 0.10: a plate left out of the trial
    /// reads half the subject, not 10 % less).
    pub mass_fail_fraction: f64,
    /// Gravitational acceleration g, m/s² (default [`STANDARD_GRAVITY_M_S2`]): the one value of
    /// g in the pipeline (m = BW/g here; jump heights, velocities and energies downstream use the
    /// trial's copy).
    pub gravity_m_s2: f64,
    /// What to do with C3D `FORCE_PLATFORM:ZERO` (default `ignore`: hopping trials start
    /// loaded, so those frames hold the body weight; flight-phase zeroing removes offsets).
    pub c3d_zero: crate::formats::c3d::C3dZero,
    /// Largest input file, and largest size a compressed one may inflate to, MiB (default 256;
    /// a 30 s, 1 kHz QTM export of 17 markers is ≈ 15 MB). Bounds the memory one trial can take.
    pub max_input_mb: f64,
    /// Most values one trial's readers may hold, millions of 8-byte words (default 64: 10 min of
    /// 2 plates at 2 kHz with 80 markers at 200 Hz); checked before they allocate
    /// ([`crate::budget`]). Bounds the memory a small, dense file can take.
    pub max_samples_m: f64,
    /// Where the CoM comes from (docs/method.md §2b; default `combined`).
    pub com: ComSource,
    /// `combined`: how far the marker CoM at touchdown is trusted, m (default 0.001).
    pub com_marker_sd_m: f64,
    /// `force` without markers: the standing CoM height (l_init), m; the level of the
    /// force-integrated CoM (default none: force-only trials cannot be analysed).
    pub l_init_m: Option<f64>,
    /// Which lab axis is up (default `auto`: from the file; docs/method.md §1).
    pub vertical_axis: crate::formats::VerticalAxis,
    /// Body mass for trials without quiet standing, kg, when the manifest gives none (default
    /// none: body weight from whole hop cycles).
    pub body_mass_kg: Option<f64>,
    /// Sample rate of a force file that states none (a text of one column of vertical forces),
    /// Hz (default none: such a file is refused, naming this setting).
    pub force_rate_hz: Option<f64>,
}

/// Where a trial's body weight came from (docs/method.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BodyWeightSource {
    /// The mean vertical force over quiet standing (the thesis's).
    #[default]
    QuietStanding,
    /// No quiet standing: the mass the manifest gives for the trial, times g.
    ManifestMass,
    /// No quiet standing: `ingest.body_mass_kg` times g.
    SettingMass,
    /// No quiet standing: the mean vertical force from the middle of the first flight to the
    /// middle of the last (whole hop cycles: the momentum is the same at both ends).
    HopCycles,
}

impl BodyWeightSource {
    /// Stable lower-case name (tables, run.json).
    pub fn name(self) -> &'static str {
        match self {
            BodyWeightSource::QuietStanding => "quiet_standing",
            BodyWeightSource::ManifestMass => "manifest_mass",
            BodyWeightSource::SettingMass => "setting_mass",
            BodyWeightSource::HopCycles => "hop_cycles",
        }
    }
}

/// Where a trial's l_init came from (docs/method.md §2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LInitSource {
    /// The mean leg length over quiet standing (the thesis's).
    QuietStanding,
    /// `ingest.l_init_m`.
    Setting,
    /// No quiet standing and no setting: the median leg length at the touchdowns.
    Touchdown,
}

impl LInitSource {
    /// Stable lower-case name (tables, run.json).
    pub fn name(self) -> &'static str {
        match self {
            LInitSource::QuietStanding => "quiet_standing",
            LInitSource::Setting => "setting",
            LInitSource::Touchdown => "touchdown",
        }
    }
}

/// Where the centre of mass comes from.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum ComSource {
    /// Dempster's segment model on the markers (the thesis's).
    Markers,
    /// The force-integrated CoM (crate::force_com), its level from the marker CoM at touchdown
    /// and in quiet standing (default; a trial without markers falls back to `force`, one
    /// without quiet standing to `markers`).
    #[default]
    Combined,
    /// The force-integrated CoM alone, its level from quiet standing at l_init (the setting, or
    /// the marker l_init when there are markers); horizontal position from the CoP.
    Force,
}

impl ComSource {
    /// Stable lower-case name (tables, run.json).
    pub fn name(self) -> &'static str {
        match self {
            ComSource::Markers => "markers",
            ComSource::Combined => "combined",
            ComSource::Force => "force",
        }
    }

    /// What the CoM from this source assumes, in a sentence for readers of the report.
    pub fn assumption(self) -> &'static str {
        match self {
            ComSource::Markers => "CoM markers (the thesis's): Dempster's segment model over the markers; the subject's segment masses and centres are assumed to be Dempster's (real people differ by 10–20 %, which on simulated lab data errs by 2–4 % in compression and stiffness).",
            ComSource::Combined => "CoM combined: the vertical force integrated twice, its constants fitted per trial (ballistic flights, continuous velocity, rest in quiet standing); the marker CoM gives only its level at each touchdown and in quiet standing, so the marker model's error is assumed to be the same at every touchdown.",
            ComSource::Force => "CoM force: the vertical force integrated twice, levelled on quiet standing at l_init; the leg is assumed vertical over the CoP (a leg leaning θ reads k·cos²θ as k: 0.27 % at 3°).",
        }
    }
}

impl Default for IngestSettings {
    fn default() -> Self {
        IngestSettings {
            marker_set: crate::com::MarkerSet::Thesis17,
            marker_map: None,
            max_gap_s: 0.020,
            gap_policy: GapPolicy::Refuse,
            moment_unit: MomentUnit::NewtonMetre,
            cop_min_force_n: 80.0,
            plates: PlateCombination::Sum,
            zeroing: Zeroing::Auto,
            zero_threshold_n: 1.0,
            flight_fraction_bw: 0.1,
            quiet: QuietSettings::default(),
            mass_tolerance: 0.03,
            mass_fail_fraction: 0.10,
            gravity_m_s2: STANDARD_GRAVITY_M_S2,
            c3d_zero: crate::formats::c3d::C3dZero::Ignore,
            max_input_mb: 256.0,
            max_samples_m: crate::budget::DEFAULT_MAX_SAMPLES_M,
            com: ComSource::Combined,
            com_marker_sd_m: 0.001,
            l_init_m: None,
            vertical_axis: crate::formats::VerticalAxis::Auto,
            body_mass_kg: None,
            force_rate_hz: None,
        }
    }
}

impl IngestSettings {
    /// The map in use: [`Self::marker_map`] if given, else the preset [`Self::marker_set`].
    pub fn landmark_map(&self) -> MarkerMap {
        self.marker_map
            .clone()
            .unwrap_or_else(|| self.marker_set.map())
    }

    /// [`Self::max_input_mb`] in bytes.
    pub fn max_input_bytes(&self) -> u64 {
        (self.max_input_mb * (1u64 << 20) as f64) as u64
    }

    /// The sample budget of [`Self::max_samples_m`].
    pub fn sample_budget(&self) -> crate::budget::SampleBudget {
        crate::budget::SampleBudget::from_millions(self.max_samples_m)
    }
}

impl base::Validate for IngestSettings {
    /// Checks every numeric setting for finiteness and range; the error names `ingest.key`.
    fn validate(&self) -> std::result::Result<(), base::InvalidSetting> {
        use base::check::setting;
        setting("ingest.max_gap_s", self.max_gap_s, 0.0, 1.0, "s")?;
        setting(
            "ingest.cop_min_force_n",
            self.cop_min_force_n,
            0.1,
            1000.0,
            "N",
        )?;
        setting(
            "ingest.zero_threshold_n",
            self.zero_threshold_n,
            0.0,
            1000.0,
            "N",
        )?;
        setting(
            "ingest.flight_fraction_bw",
            self.flight_fraction_bw,
            0.001,
            0.9,
            "BW",
        )?;
        self.quiet.validate()?;
        setting(
            "ingest.mass_tolerance",
            self.mass_tolerance,
            0.0,
            1.0,
            "(fraction)",
        )?;
        setting(
            "ingest.mass_fail_fraction",
            self.mass_fail_fraction,
            0.0,
            1.0,
            "(fraction)",
        )?;
        setting("ingest.gravity_m_s2", self.gravity_m_s2, 1.0, 30.0, "m/s²")?;
        setting(
            "ingest.max_input_mb",
            self.max_input_mb,
            1.0,
            65536.0,
            "MiB",
        )?;
        setting(
            "ingest.max_samples_m",
            self.max_samples_m,
            0.001,
            100_000.0,
            "M samples",
        )?;
        setting(
            "ingest.com_marker_sd_m",
            self.com_marker_sd_m,
            1e-5,
            1.0,
            "m",
        )?;
        if let Some(l) = self.l_init_m {
            setting("ingest.l_init_m", l, 0.2, 3.0, "m")?;
        }
        if let Some(m) = self.body_mass_kg {
            setting("ingest.body_mass_kg", m, 10.0, 400.0, "kg")?;
        }
        if let Some(r) = self.force_rate_hz {
            setting("ingest.force_rate_hz", r, 1.0, 1e6, "Hz")?;
        }
        Ok(())
    }
}
