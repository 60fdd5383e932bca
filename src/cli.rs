//! Command-line flags (syntax only); `commands` turns them into settings.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// A number flag's parser: a finite number in `[lo, hi]` (`unit` labels the message), checked
/// by `base::check::range`, the rule every setting obeys; clap refuses anything else before
/// any work, naming the flag (exit code 2).
fn number(
    lo: f64,
    hi: f64,
    unit: &'static str,
) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |text: &str| {
        let v: f64 = text
            .trim()
            .parse()
            .map_err(|_| format!("expected a number, found `{text}`"))?;
        base::check::range(base::check::Source::Flag, "", v, lo, hi, unit)
            .map(|()| v)
            .map_err(|e| format!("expected {}", e.expected))
    }
}

/// A count flag's parser: a whole number in `[lo, hi]`, checked by `base::check::count`.
fn whole(
    lo: u64,
    hi: u64,
) -> impl Fn(&str) -> Result<usize, String> + Clone + Send + Sync + 'static {
    move |text: &str| {
        let v: u64 = text
            .trim()
            .parse()
            .map_err(|_| format!("expected a whole number from {lo} to {hi}, found `{text}`"))?;
        base::check::count(base::check::Source::Flag, "", v, lo, hi)
            .map(|()| v as usize)
            .map_err(|e| format!("expected {}", e.expected))
    }
}

/// Leg-spring analysis of human hopping recordings.
#[derive(Debug, Parser)]
#[command(name = "legspring", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Read one trial and print what was found (rates, markers, plates, body weight, l_init).
    Inspect(InspectArgs),
    /// Write a trial sample by sample as legspring sees it (plates, CoP, CoM, leg) to CSV or Parquet.
    Export(ExportArgs),
    /// Write a synthetic cohort with ground truth (VLS hopper driving a 17-marker body).
    Simulate(SimulateArgs),
    /// Periodic solution, stability and energetics of the VLS hopper (dimensionless).
    Model(ModelArgs),
    /// Analyse a trial, a folder of trials or a cohort (`trials.csv`): tables, figures, index.html.
    Run(RunArgs),
    /// Assemble the report from the per-trial results of earlier (sharded) runs in DIR.
    Merge(MergeArgs),
    /// Print the effective settings as TOML (defaults, then --config, then --set); --explain lists
    /// every setting with its unit, range and meaning.
    Settings(SettingsArgs),
    /// Print (or write) SLURM scripts for a cohort: an array job of shards and the merge after it.
    Slurm(SlurmArgs),
    /// Where in stance do conditions differ? Paired t, repeated-measures ANOVA or regression on
    /// the subjects' mean curves, with random-field or permutation inference.
    Stats(StatsArgs),
    /// Each hop's numbers while the subject hops, from Qualisys QTM's real-time stream (or a
    /// recorded trial replayed through it); what was seen is written as a trial `run` reads.
    Live(LiveArgs),
}

/// `legspring live`.
#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["qtm", "replay"])))]
pub struct LiveArgs {
    /// QTM's address, `HOST` or `HOST:PORT` (port 22223 when not given).
    #[arg(long, value_name = "HOST[:PORT]")]
    pub qtm: Option<String>,
    /// Stream a recorded trial (any format legspring reads) through the same protocol and code.
    #[arg(long, value_name = "FILE")]
    pub replay: Option<PathBuf>,
    /// With --replay: the pace as a multiple of the recorded one (default 1: real time).
    #[arg(long, value_parser = number(0.01, 1000.0, "×"), conflicts_with = "fast", requires = "replay")]
    pub speed: Option<f64>,
    /// With --replay: as fast as it can be read.
    #[arg(long, requires = "replay")]
    pub fast: bool,
    /// With --replay: play the file this many times one after the other (a long stream, to
    /// soak-test memory).
    #[arg(long, default_value_t = 1, value_parser = whole(1, 10_000), requires = "replay")]
    pub repeat: usize,
    /// With --replay: only serve the file on this address (`HOST:PORT`; port 0 picks one, which
    /// is printed) as a QTM real-time server for another client, without analysing it.
    #[arg(long, value_name = "HOST:PORT", requires = "replay")]
    pub serve: Option<String>,
    /// Write one CSV row per hop as it comes (starting with touchdown_s and takeoff_s).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Folder for the trial written from what was streamed (QTM TSV export; default `live`).
    #[arg(long, default_value = "live")]
    pub out: PathBuf,
    /// Settings.
    #[command(flatten)]
    pub settings: SettingsSource,
}

/// `legspring stats`.
#[derive(Debug, Args)]
pub struct StatsArgs {
    /// A run's output folder (its `subject_curves.csv`) or a CSV of curves in long form with the
    /// columns `subject,condition,node,value`.
    pub input: PathBuf,
    /// The test.
    #[arg(long, value_parser = ["ttest_paired", "anova1rm", "regress"])]
    pub test: String,
    /// The quantity compared: a column of the run's `subject_curves.csv` (default
    /// `stiffness_dimless`), or of the CSV (default `value`).
    #[arg(long)]
    pub quantity: Option<String>,
    /// Conditions to compare, comma-separated (ttest_paired: A,B gives t of A − B).
    #[arg(long, value_delimiter = ',')]
    pub conditions: Option<Vec<String>>,
    /// Type I error rate.
    #[arg(long, default_value_t = 0.05)]
    pub alpha: f64,
    /// Permutation inference instead of random field theory.
    #[arg(long)]
    pub nonparametric: bool,
    /// Relabellings for --nonparametric: a number, or `all` (every one exists is used when
    /// fewer exist than asked for).
    #[arg(long, default_value = "10000", value_name = "N|all")]
    pub permutations: String,
    /// Seed of the sampled relabellings.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The residuals behind the smoothness: the model's, or for `anova1rm` spm1d 0.4.55's
    /// pseudo-residuals (to reproduce its numbers; docs/method.md §10).
    #[arg(long, default_value = "model", value_parser = ["model", "spm1d"])]
    pub smoothness: String,
    /// Write `stats.json`, `clusters.csv` and `stats.html` (with its figure) into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the result as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Worker threads for the permutations (default: all cores).
    #[arg(long, value_parser = whole(1, pipeline::MAX_JOBS as u64))]
    pub jobs: Option<usize>,
}

/// Settings sources shared by run, merge and settings.
#[derive(Debug, Args)]
pub struct SettingsSource {
    /// Settings TOML with `[ingest]`, `[estimate]`, `[report]` tables.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override one setting, e.g. `--set estimate.cutoff_hz=20` (repeatable; applied last).
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    pub set: Vec<String>,
}

/// `legspring slurm`.
#[derive(Debug, Args)]
pub struct SlurmArgs {
    /// The cohort (a folder, or one with trials.csv), as the cluster's nodes see it.
    pub cohort: PathBuf,
    /// Output folder on the shared file system.
    #[arg(long)]
    pub out: PathBuf,
    /// Array tasks (shards); default: from the cohort's size, each task at least a minute of
    /// work at the measured cost per trial (`pipeline::run::tasks_for`).
    #[arg(long, value_parser = whole(1, 100_000))]
    pub tasks: Option<usize>,
    /// CPUs per task (each task's `--jobs`).
    #[arg(long, default_value_t = 2, value_parser = whole(1, 256))]
    pub cpus_per_task: usize,
    /// Wall-time limit per task, as sbatch takes it.
    #[arg(long, default_value = "02:00:00")]
    pub time: String,
    /// Memory per task, as sbatch takes it.
    #[arg(long, default_value = "4G")]
    pub mem: String,
    /// Partition (default: the cluster's default).
    #[arg(long)]
    pub partition: Option<String>,
    /// The legspring binary the nodes run (default: this one).
    #[arg(long)]
    pub binary: Option<PathBuf>,
    /// Write `analyse.sbatch`, `merge.sbatch` and `submit.sh` into this folder instead of
    /// printing them.
    #[arg(long)]
    pub write: Option<PathBuf>,
    /// Settings passed to every task and the merge.
    #[command(flatten)]
    pub settings: SettingsSource,
}

/// `legspring run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// A marker export (force export beside it), a C3D file, a folder, or a cohort with trials.csv.
    pub path: PathBuf,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Settings.
    #[command(flatten)]
    pub settings: SettingsSource,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = whole(1, pipeline::MAX_JOBS as u64))]
    pub jobs: Option<usize>,
    /// Process only shard I of N (1-based), e.g. `--shard 2/8`; `--shard auto` in a SLURM array
    /// job takes it from SLURM_ARRAY_TASK_ID/MIN/MAX/COUNT.
    #[arg(long, value_name = "I/N|auto")]
    pub shard: Option<String>,
    /// Redo trials whose inputs and settings have not changed.
    #[arg(long)]
    pub force: bool,
}

/// `legspring merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The output folder the shards wrote to.
    #[arg(long)]
    pub out: PathBuf,
    /// Settings: the same as the shards' (entries made with others are refused as stale).
    #[command(flatten)]
    pub settings: SettingsSource,
    /// Worker threads for hashing the inputs (default: all cores).
    #[arg(long, value_parser = whole(1, pipeline::MAX_JOBS as u64))]
    pub jobs: Option<usize>,
}

/// `legspring settings`.
#[derive(Debug, Args)]
pub struct SettingsArgs {
    /// Settings.
    #[command(flatten)]
    pub settings: SettingsSource,
    /// List every setting (optional ones too) with its value, kind, allowed range or values, unit
    /// and meaning, instead of the TOML.
    #[arg(long)]
    pub explain: bool,
    /// With --explain: one JSON array of objects (key, default, value, kind, choices, unit, min,
    /// max, optional, meaning).
    #[arg(long, requires = "explain")]
    pub json: bool,
}

/// `legspring export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// A marker export (with its `_f_1.tsv` beside it), a force export or a C3D file.
    pub trial: PathBuf,
    /// Output file, `.csv` or `.parquet`.
    #[arg(long)]
    pub out: PathBuf,
    /// Settings.
    #[command(flatten)]
    pub settings: SettingsSource,
}

/// `legspring inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// A marker export (with its `_f_1.tsv` beside it), a force export or a C3D file.
    pub trial: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Settings (the `[ingest]` table, and `[estimate]` for the CoM checks).
    #[command(flatten)]
    pub settings: SettingsSource,
}

/// Profile family for `simulate`.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ProfileArg {
    /// Constant stiffness and rest length.
    Slip,
    /// Linear stiffness and rest-length change (thesis eq. 2.2).
    Linear,
    /// Bell-shaped stiffness.
    Bell,
}

/// File format of simulated trials.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FormatArg {
    /// QTM TSV 3D and force exports.
    Qtm,
    /// OpenSim TRC + MOT (Y up).
    TrcMot,
    /// Motion Analysis TRC + .forces (Y up).
    TrcForces,
    /// Vicon Nexus CSV.
    Nexus,
    /// C3D (points and one TYPE-2 plate).
    C3d,
}

/// The disturbances of simulated trials.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RealismArg {
    /// Each disturbance as its flag says (defaults: 0.5 mm marker and 2 N force noise only).
    Default,
    /// A lab's: segment masses 15 % off Dempster's, sliding (5 mm per 10 % leg shortening) and
    /// wobbling (3 mm) markers, 1 mm marker noise at 200 Hz, legs tucked 5 cm in flight, one
    /// foot on each of two plates reading 10 and 12 N in flight and drifting 0.5 and
    /// 0.25 N/s, 1 N hum, a leg leaning 3° in stance; a flag given with another value than its
    /// default wins.
    Lab,
}

/// The plates of simulated trials.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlatesArg {
    /// Both feet on one plate.
    One,
    /// One foot on each of two plates (QTM and C3D formats only).
    OneFootEach,
}

/// Marker set of simulated trials.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MarkerSetArg {
    /// The thesis's 17 markers.
    #[value(name = "thesis17")]
    Thesis17,
    /// Vicon Plug-in Gait full body.
    #[value(name = "plug-in-gait")]
    PlugInGait,
}

/// `legspring simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Output folder (created; an existing, non-empty one is refused unless --force).
    #[arg(long)]
    pub out: PathBuf,
    /// Write into an existing, non-empty output folder (its files of the same names are replaced).
    #[arg(long)]
    pub force: bool,
    /// Number of subjects.
    #[arg(long, default_value_t = 4, value_parser = whole(1, 1000))]
    pub subjects: usize,
    /// Comma-separated conditions: frequencies in Hz and/or `preferred`.
    #[arg(long, default_value = "1.2,1.8,preferred,2.8,3.6")]
    pub conditions: String,
    /// Trials per subject and condition.
    #[arg(long, default_value_t = 1, value_parser = whole(1, 100))]
    pub trials: usize,
    /// Trial length, s.
    #[arg(long, default_value_t = 30.0, value_parser = number(2.0, 600.0, "s"))]
    pub seconds: f64,
    /// Random seed (same seed: byte-identical files).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Stance profile of the hops.
    #[arg(long, value_enum, default_value_t = ProfileArg::Linear)]
    pub profile: ProfileArg,
    /// Write `.tsv.gz` instead of `.tsv` (QTM only).
    #[arg(long)]
    pub gzip: bool,
    /// File format of the trials.
    #[arg(long, value_enum, default_value_t = FormatArg::Qtm)]
    pub format: FormatArg,
    /// Marker names: the thesis's 17, or a built-in set's (the extra markers of a set are placed
    /// so that each landmark is their mean).
    #[arg(long, value_enum, default_value_t = MarkerSetArg::Thesis17)]
    pub marker_set: MarkerSetArg,
    /// Marker noise SD, mm.
    #[arg(long, default_value_t = 0.5, value_parser = number(0.0, 50.0, "mm"))]
    pub marker_noise_mm: f64,
    /// Force noise SD, N.
    #[arg(long, default_value_t = 2.0, value_parser = number(0.0, 1000.0, "N"))]
    pub force_noise_n: f64,
    /// Constant vertical plate offset, N.
    #[arg(long, default_value_t = 0.0, value_parser = number(-1e4, 1e4, "N"))]
    pub plate_offset_n: f64,
    /// Vertical drift, N/s.
    #[arg(long, default_value_t = 0.0, value_parser = number(-100.0, 100.0, "N/s"))]
    pub drift_n_per_s: f64,
    /// 50 Hz mains hum amplitude, N.
    #[arg(long, default_value_t = 0.0, value_parser = number(0.0, 1000.0, "N"))]
    pub hum_n: f64,
    /// Number of short (10 ms) marker gaps per trial.
    #[arg(long, default_value_t = 0)]
    pub short_gaps: usize,
    /// One long LKNE gap of this length per trial, ms (0: none).
    #[arg(long, default_value_t = 0.0, value_parser = number(0.0, 5000.0, "ms"))]
    pub long_gap_ms: f64,
    /// Leave this marker out of the exports.
    #[arg(long)]
    pub missing_marker: Option<String>,
    /// Marker frame rate, Hz.
    #[arg(long, default_value_t = 1000.0, value_parser = number(50.0, 10_000.0, "Hz"))]
    pub marker_rate_hz: f64,
    /// Force sample rate, Hz.
    #[arg(long, default_value_t = 1000.0, value_parser = number(100.0, 20_000.0, "Hz"))]
    pub force_rate_hz: f64,
    /// SD of each segment's mass relative to Dempster's (0: the body is Dempster's; real
    /// people differ by 0.1–0.2), per trial from the seed.
    #[arg(long, default_value_t = 0.0, value_parser = number(0.0, 0.5, "(fraction)"))]
    pub segment_mass_sd: f64,
    /// The set of disturbances the other flags start from.
    #[arg(long, value_enum, default_value_t = RealismArg::Default)]
    pub realism: RealismArg,
    /// Hip and knee markers slide down by this much per 10 % of leg shortening, mm (default 0;
    /// 5 with --realism lab).
    #[arg(long, value_parser = number(0.0, 50.0, "mm"))]
    pub posture_error_mm: Option<f64>,
    /// Shoulder, hip and knee markers wobble after each touchdown with this amplitude, mm
    /// (12 Hz, 40 ms decay; default 0; 3 with --realism lab).
    #[arg(long, value_parser = number(0.0, 50.0, "mm"))]
    pub wobble_mm: Option<f64>,
    /// Legs tuck in flight: hip-to-ankle shortened by up to this much mid-flight, mm (default 0;
    /// 50 with --realism lab).
    #[arg(long, value_parser = number(0.0, 200.0, "mm"))]
    pub tuck_mm: Option<f64>,
    /// One plate, or one foot on each of two (each with its own offset, drift and noise;
    /// default one; one-foot-each with --realism lab).
    #[arg(long, value_enum)]
    pub plates: Option<PlatesArg>,
    /// The leg leans sideways by this angle in hop stances, degrees: the CoP beside the CoM,
    /// the force vertical, so F∥ ≠ Fz (default 0; 3 with --realism lab).
    #[arg(long, value_parser = number(-30.0, 30.0, "degrees"))]
    pub lean_deg: Option<f64>,
}

/// Flight control for `model --stiffness-velocity`.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum FlightControlArg {
    /// Eq. 3.1b: K = K_Apex + K_Y'·Y' throughout the cycle.
    With,
    /// Eq. 3.1a: K = K_TD + K_Y'·(Y' − Y'_TD) in stance, reset at apex.
    Without,
}

/// `legspring model`.
#[derive(Debug, Args)]
pub struct ModelArgs {
    /// Dimensionless stiffness at touchdown K.
    #[arg(long, default_value_t = 25.0, value_parser = number(1.0, 1000.0, "(dimensionless)"))]
    pub stiffness: f64,
    /// Stiffness rate K'.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = number(-1000.0, 1000.0, ""))]
    pub stiffness_rate: f64,
    /// Rest-length rate L0'.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = number(-10.0, 10.0, ""))]
    pub rest_length_rate: f64,
    /// Damping D.
    #[arg(long, default_value_t = 0.0, value_parser = number(0.0, 10.0, ""))]
    pub damping: f64,
    /// Velocity-dependent stiffness K_Y' (thesis ch. 3); replaces --stiffness-rate.
    #[arg(long, allow_hyphen_values = true, conflicts_with = "stiffness_rate", value_parser = number(-1000.0, 1000.0, ""))]
    pub stiffness_velocity: Option<f64>,
    /// With --stiffness-velocity: stiffness also varies in flight (eq. 3.1b) or not (eq. 3.1a).
    #[arg(long, value_enum, default_value_t = FlightControlArg::Without)]
    pub flight_control: FlightControlArg,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}
