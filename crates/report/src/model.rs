//! Report inputs and settings: analysed trials with their identity, weighting and grouping.

use estimate::stance::Rejection;
use estimate::{StanceAnalysis, TrialAnalysis};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One analysed trial with its place in the study.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrialRecord {
    /// Subject id.
    pub subject: String,
    /// Condition label (a frequency in Hz such as `1.2`, or `preferred`).
    pub condition: String,
    /// Trial label.
    pub trial: String,
    /// The estimate stage's result (the report never changes it).
    pub analysis: TrialAnalysis,
    /// The stances the report leaves out as outliers (`report.outliers.policy = "exclude"`):
    /// stance index → its robust distance. Set by [`crate::prepare`].
    #[serde(default)]
    pub excluded: BTreeMap<usize, f64>,
}

/// Why a stance is left out of the means, figures and profiles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LeftOut {
    /// The estimate rejected it.
    Estimate(Rejection),
    /// The report excludes it: its profiles sit far from its condition's others.
    Outlier {
        /// Its robust distance ([`crate::outliers`]).
        distance: f64,
    },
}

impl LeftOut {
    /// Stable lower-case name (the stances table's `rejected_reason`).
    pub fn name(&self) -> &'static str {
        match self {
            LeftOut::Estimate(r) => r.name(),
            LeftOut::Outlier { .. } => "profile_outlier",
        }
    }
}

impl TrialRecord {
    /// A record of an analysis, nothing excluded yet.
    pub fn new(subject: &str, condition: &str, trial: &str, analysis: TrialAnalysis) -> Self {
        TrialRecord {
            subject: subject.to_string(),
            condition: condition.to_string(),
            trial: trial.to_string(),
            analysis,
            excluded: BTreeMap::new(),
        }
    }

    /// Why `s` (one of this trial's stances) is left out, if it is.
    pub fn left_out(&self, s: &StanceAnalysis) -> Option<LeftOut> {
        match (s.rejected, self.excluded.get(&s.index)) {
            (Some(r), _) => Some(LeftOut::Estimate(r)),
            (None, Some(&distance)) => Some(LeftOut::Outlier { distance }),
            (None, None) => None,
        }
    }

    /// The stances the report uses: accepted by the estimate and not excluded by the report
    /// (every mean, figure, profile row and count goes through this).
    pub fn accepted(&self) -> impl Iterator<Item = &StanceAnalysis> {
        self.analysis
            .accepted()
            .filter(|s| !self.excluded.contains_key(&s.index))
    }

    /// The trial's identity (its names in every file, page and log line).
    pub fn id(&self) -> base::identity::TrialId {
        base::identity::TrialId::new(&self.subject, &self.condition, &self.trial)
    }
}

/// How condition means weight the data.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Weighting {
    /// Mean of subject means: each subject counts once (default).
    #[default]
    SubjectMeans,
    /// All stances of all trials pooled: subjects with more stances weigh more.
    PooledStances,
}

impl Weighting {
    /// The setting's value as written (`subject_means`, `pooled_stances`), with what it means.
    pub fn describe(self) -> &'static str {
        match self {
            Weighting::SubjectMeans => "subject_means (each subject counts once)",
            Weighting::PooledStances => "pooled_stances (subjects with more stances weigh more)",
        }
    }
}

/// When conditions are split into groups of subjects.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum GroupingMode {
    /// Never split.
    Off,
    /// Try to split the conditions named in `conditions` (default: `1.2`).
    #[default]
    Named,
    /// Try to split every condition.
    Auto,
}

/// Grouping settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct GroupingSettings {
    /// Mode (default `named`).
    pub mode: GroupingMode,
    /// Conditions to try in `named` mode (default `["1.2"]`, as the thesis).
    pub conditions: Vec<String>,
    /// Split only when the mean silhouette of the 2-means clustering is at least this
    /// (default 0.5: a clear split).
    pub min_silhouette: f64,
}

impl base::Validate for ReportSettings {
    /// Checks the settings; the error names `report.key`.
    fn validate(&self) -> Result<(), base::InvalidSetting> {
        use base::check::{invalid, setting, Source};
        setting(
            "report.outliers.threshold",
            self.outliers.threshold,
            1.0,
            100.0,
            "(robust distance, MAD units)",
        )?;
        setting(
            "report.grouping.min_silhouette",
            self.grouping.min_silhouette,
            -1.0,
            1.0,
            "",
        )?;
        if let Some(c) = self
            .grouping
            .conditions
            .iter()
            .find(|c| c.trim().is_empty())
        {
            return Err(invalid(
                Source::Setting,
                "report.grouping.conditions",
                format!("{c:?}"),
                "non-empty condition labels",
            ));
        }
        setting("report.stats.alpha", self.stats.alpha, 1e-6, 0.5, "")?;
        base::check::count(
            Source::Setting,
            "report.csv.max_rows",
            self.csv.max_rows,
            1,
            1_000_000_000_000,
        )?;
        base::check::count(
            Source::Setting,
            "report.stats.permutations",
            self.stats.permutations,
            0,
            stats::permute::MAX_ENUMERATED,
        )?;
        let known = crate::tables::QUANTITIES.map(|q| q.0);
        if let Some(q) = self
            .stats
            .quantities
            .iter()
            .find(|q| !known.contains(&q.as_str()))
        {
            return Err(invalid(
                Source::Setting,
                "report.stats.quantities",
                format!("{q:?}"),
                &format!("profile quantities ({})", known.join(", ")),
            ));
        }
        Ok(())
    }
}

impl Default for GroupingSettings {
    fn default() -> Self {
        GroupingSettings {
            mode: GroupingMode::Named,
            conditions: vec!["1.2".into()],
            min_silhouette: 0.5,
        }
    }
}

/// Which pairs' spring values (K, L0, ΔL, E_spr, E_tot) enter the condition means.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum PairSelection {
    /// Every pair, as the thesis averaged (default; mid-stance pairs are ill-conditioned).
    #[default]
    All,
    /// Only pairs the estimate stage calls well-conditioned.
    WellConditioned,
}

/// Which figure formats to write.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Figures {
    /// No figures.
    None,
    /// SVG only.
    Svg,
    /// SVG and PNG (default).
    #[default]
    SvgAndPng,
}

/// How far the VLS hopper (thesis ch. 2–3) is asked about each subject × condition's mean
/// linear-VLS parameters.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum ModelPredictions {
    /// Not at all.
    None,
    /// Periodic hop (apex height), its eigenvalue λ and whether it is stable (default; its cost
    /// per row is in BENCHMARKS.md).
    #[default]
    Stability,
    /// Also the robustness (the range of apex heights that converge), about 0.4 s per stable row.
    Robustness,
}

/// A stance's linear variable leg spring in the thesis's units (lengths in l_TD = L0 at
/// touchdown, time in √(l_TD/g)): the model's inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VlsParameters {
    /// Stiffness at touchdown K, m g/l_TD.
    pub stiffness: f64,
    /// K′ per √(l_TD/g).
    pub stiffness_rate: f64,
    /// L0′, l_TD per √(l_TD/g).
    pub rest_length_rate: f64,
}

/// What the VLS hopper predicts for a set of parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VlsPrediction {
    /// Apex height of the periodic hop, l_TD (`None`: no periodic hop).
    pub apex_height: Option<f64>,
    /// Eigenvalue λ of the apex return map at it.
    pub eigenvalue: Option<f64>,
    /// |λ| < 1.
    pub stable: bool,
    /// Robustness (with [`ModelPredictions::Robustness`] and a stable hop).
    pub robustness: Option<f64>,
}

/// Asks the VLS hopper about parameters; supplied by the caller so that the report does not
/// depend on the simulator.
pub type Predictor<'a> = &'a (dyn Fn(VlsParameters, ModelPredictions) -> VlsPrediction + Sync);

/// What happens to stances flagged as outliers.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum OutlierPolicy {
    /// Flag them (stances table, trial pages) and keep them in the means (default).
    #[default]
    Flag,
    /// Flag them and leave them out of the means, as rejected contacts `profile_outlier`.
    Exclude,
}

/// Outlier flagging (report::outliers).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct OutlierSettings {
    /// Flag or exclude (default `flag`).
    pub policy: OutlierPolicy,
    /// A stance is an outlier beyond this robust distance (MAD units; default 3.5).
    pub threshold: f64,
}

impl Default for OutlierSettings {
    fn default() -> Self {
        OutlierSettings {
            policy: OutlierPolicy::Flag,
            threshold: 3.5,
        }
    }
}

/// The index's "Conditions compared" section (report::compared): which tests on which
/// quantities of the subjects' mean curves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct StatsSettings {
    /// Tests run (default `["anova1rm"]`, with post hoc pairs; `regress` on conditions that
    /// name a frequency; empty: the section is off).
    pub tests: Vec<stats::Test>,
    /// Profile quantities compared (default `stiffness_dimless`, `rest_length_linit`).
    pub quantities: Vec<String>,
    /// Type I error rate (default 0.05).
    pub alpha: f64,
    /// Relabellings of a permutation test; 0 (default): random field theory instead.
    pub permutations: u64,
    /// Seed of the sampled relabellings (default 0).
    pub seed: u64,
}

impl Default for StatsSettings {
    fn default() -> Self {
        StatsSettings {
            tests: vec![stats::Test::Anova1rm],
            quantities: vec!["stiffness_dimless".into(), "rest_length_linit".into()],
            alpha: 0.05,
            permutations: 0,
            seed: 0,
        }
    }
}

/// Report settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct ReportSettings {
    /// Weighting of condition means (default `subject_means`).
    pub weighting: Weighting,
    /// Grouping of subjects within conditions.
    pub grouping: GroupingSettings,
    /// Figures to write (default `svg_and_png`; the per-subject overviews are SVG only).
    pub figures: Figures,
    /// Also a vector PDF of every figure, 85 mm wide (default false).
    pub pdf: bool,
    /// Pairs whose spring values enter the condition means (default `all`).
    pub pairs: PairSelection,
    /// VLS-hopper predictions for the subjects table and the stability figure (default
    /// `stability`).
    pub model_predictions: ModelPredictions,
    /// Outlier flagging.
    pub outliers: OutlierSettings,
    /// Which pages to write (default `all`: the index and a page per trial).
    pub pages: Pages,
    /// The comparisons between conditions on the index page.
    pub stats: StatsSettings,
    /// CSV copies of the tables beside their Parquet files.
    pub csv: CsvSettings,
}

/// When a table gets a CSV copy beside its Parquet file.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum CsvCopies {
    /// Tables of at most `report.csv.max_rows` rows (default).
    #[default]
    Auto,
    /// Every table, however large.
    Always,
    /// None: Parquet only.
    Never,
}

/// CSV copies of the tables (the Parquet files are always written).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct CsvSettings {
    /// When a table gets a CSV copy (default `auto`).
    pub copies: CsvCopies,
    /// `auto`: the most rows a table with a CSV copy has (default 1 048 575, a spreadsheet's
    /// limit with the header: the profiles table of about 360 trials of 30 s, 340 MB of CSV;
    /// larger ones are Parquet only).
    pub max_rows: u64,
}

impl Default for CsvSettings {
    fn default() -> Self {
        CsvSettings {
            copies: CsvCopies::Auto,
            max_rows: 1_048_575,
        }
    }
}

impl CsvSettings {
    /// Whether a table of `rows` rows gets a CSV copy.
    pub fn wanted(&self, rows: usize) -> bool {
        match self.copies {
            CsvCopies::Auto => rows as u64 <= self.max_rows,
            CsvCopies::Always => true,
            CsvCopies::Never => false,
        }
    }
}

/// Which HTML pages a run writes.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Pages {
    /// `index.html` and a page per trial under `trials/` (default).
    #[default]
    All,
    /// `index.html` only.
    IndexOnly,
}
