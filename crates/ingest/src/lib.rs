//! legspring ingest: QTM TSV and C3D exports → a calibrated hopping [`Trial`].
//!
//! Units: SI inside (m, N, N·m, s); text exports in mm are converted on reading.
//! Lab frame: z up. Pipeline: read markers and plates → zero the plate on flight phases →
//! quiet standing → body weight, mass → Dempster CoM (markers resampled linearly to the force
//! rate) → CoP → leg vector CoP→CoM, leg length L, F∥ = F·e, F⊥ (docs/method.md §1–3).
#![deny(missing_docs)]
// `!(x > 0.0)` is deliberate: it also rejects NaN settings and forces.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod check;
pub mod com;
pub mod describe;
pub mod error;
pub mod force_com;
pub mod formats;
pub mod fsio;
pub mod manifest;
pub mod naming;
pub mod numeric;
pub mod plate;
pub mod trial;
pub mod units;

pub use check::InvalidSetting;
pub use com::{GapPolicy, MarkerMap};
pub use error::{IngestError, Location, Result};
pub use formats::{Event, MarkerData, MarkerUse, Recording, VerticalAxis};
pub use plate::{ForcePlate, MomentUnit, PlateGeometry, Vec3};
pub use trial::{
    first_jump, flights, BodyWeightSource, ComSource, IngestSettings, Jump, Kinematics,
    LInitSource, QuietWindow, Trial, Zeroing,
};

use std::path::{Path, PathBuf};

/// The files that make up one trial.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TrialFiles {
    /// A QTM 3D export with its force export(s).
    Qtm {
        /// The marker file (`NAME.tsv[.gz]`).
        markers: Option<PathBuf>,
        /// The force files (`NAME_f_1.tsv`, …).
        force: Vec<PathBuf>,
    },
    /// A C3D file holding points and force platforms.
    C3d(PathBuf),
    /// A Vicon Nexus CSV or TXT export (devices and trajectories in one file).
    Nexus(PathBuf),
    /// A force file (OpenSim `.mot` / `.sto` or Motion Analysis `.forces`) and the TRC marker
    /// file of the same stem, if there is one.
    Paired {
        /// The TRC file.
        markers: Option<PathBuf>,
        /// The force file.
        force: PathBuf,
    },
}

/// Extensions of the force files a TRC is paired with, in the order they are looked for.
pub const PAIRED_FORCE_EXTENSIONS: [&str; 3] = ["mot", "sto", "forces"];

impl TrialFiles {
    /// Every input file, markers first.
    pub fn paths(&self) -> Vec<PathBuf> {
        match self {
            TrialFiles::Qtm { markers, force } => {
                markers.iter().chain(force.iter()).cloned().collect()
            }
            TrialFiles::C3d(p) | TrialFiles::Nexus(p) => vec![p.clone()],
            TrialFiles::Paired { markers, force } => {
                markers.iter().chain([force]).cloned().collect()
            }
        }
    }

    /// The trial a manifest row names: the force file's extension says the format (`.c3d`,
    /// `.csv`/`.txt` Nexus, `.mot`/`.sto`/`.forces` with an optional `.trc`, else QTM).
    pub fn from_pair(markers: Option<PathBuf>, force: PathBuf) -> TrialFiles {
        let name = naming::file_name(&force);
        let ext = |e: &str| naming::strip_suffix_ignore_case(&name, e).is_some();
        if ext(".c3d") {
            TrialFiles::C3d(force)
        } else if ext(".csv") || ext(".txt") {
            TrialFiles::Nexus(force)
        } else if PAIRED_FORCE_EXTENSIONS
            .iter()
            .any(|e| ext(&format!(".{e}")))
        {
            TrialFiles::Paired { markers, force }
        } else {
            TrialFiles::Qtm {
                markers,
                force: vec![force],
            }
        }
    }

    /// Works out the trial from one path: a C3D file, a Nexus export, a TRC with its force file
    /// (or a force file with its TRC), a QTM force export, or a QTM marker export with its
    /// `_f_N.tsv` siblings.
    pub fn discover(path: &Path) -> Result<TrialFiles> {
        let name = naming::file_name(path);
        if !path.exists() {
            return Err(IngestError::io(
                path,
                std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
            ));
        }
        let ext = |e: &str| naming::strip_suffix_ignore_case(&name, e);
        if ext(".c3d").is_some() {
            return Ok(TrialFiles::C3d(path.to_path_buf()));
        }
        if ext(".csv").is_some() || ext(".txt").is_some() {
            return Ok(TrialFiles::Nexus(path.to_path_buf()));
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        if let Some(stem) = ext(".trc") {
            let force = naming::sibling(dir, stem, &PAIRED_FORCE_EXTENSIONS).ok_or_else(|| {
                IngestError::format(
                    path,
                    Location::File,
                    format!(
                        "a force file `{stem}.mot`, `{stem}.sto` or `{stem}.forces` beside the TRC"
                    ),
                    "none",
                )
            })?;
            return Ok(TrialFiles::Paired {
                markers: Some(path.to_path_buf()),
                force,
            });
        }
        if let Some(stem) = PAIRED_FORCE_EXTENSIONS
            .iter()
            .find_map(|e| ext(&format!(".{e}")))
        {
            let markers = naming::sibling(dir, stem, &["trc"]);
            return Ok(TrialFiles::Paired {
                markers,
                force: path.to_path_buf(),
            });
        }
        let Some(base) = ext(".tsv.gz").or_else(|| ext(".tsv")) else {
            return Err(IngestError::format(
                path,
                Location::File,
                "a .tsv, .tsv.gz, .c3d, .trc, .mot, .sto, .forces or Nexus .csv/.txt file",
                format!("`{name}`"),
            ));
        };
        if naming::is_force_stem(base) {
            return Ok(TrialFiles::Qtm {
                markers: None,
                force: vec![path.to_path_buf()],
            });
        }
        // One file per plate: `_f_k.tsv` or `_f_k.tsv.gz`, the marker file's form first when
        // both exist (the other is a copy, not a second plate).
        let gz_first = naming::strip_suffix_ignore_case(&name, ".gz").is_some();
        let force: Vec<PathBuf> = (1..=8)
            .filter_map(|k| {
                let [plain, gz] = naming::force_export_names(base, k);
                let order = if gz_first { [gz, plain] } else { [plain, gz] };
                order.into_iter().map(|n| dir.join(n)).find(|p| p.exists())
            })
            .collect();
        if force.is_empty() {
            return Err(IngestError::format(
                path,
                Location::File,
                format!("a force export `{base}_f_1.tsv` beside the marker file"),
                "none",
            ));
        }
        Ok(TrialFiles::Qtm {
            markers: Some(path.to_path_buf()),
            force,
        })
    }
}

/// How a trial is loaded: its settings, the body mass from metadata, markers or not, and the
/// files' bytes if the caller holds them.
#[derive(Clone, Copy)]
pub struct LoadOptions<'a> {
    /// Settings of ingest and calibration.
    pub settings: &'a IngestSettings,
    /// Body mass from metadata (a manifest), kg: checked against BW/g.
    pub mass_kg: Option<f64>,
    /// Use the markers (CoM, leg) or the plates only.
    pub markers: MarkerUse,
    /// The bytes of each path, when the caller already read them; `None` reads the files.
    pub contents: Option<&'a formats::Contents<'a>>,
}

impl<'a> LoadOptions<'a> {
    /// Markers used, files read, no metadata mass.
    pub fn new(settings: &'a IngestSettings) -> Self {
        LoadOptions {
            settings,
            mass_kg: None,
            markers: MarkerUse::Use,
            contents: None,
        }
    }
}

/// Reads and calibrates a trial: its files become a [`Recording`] (whatever the format), then
/// a calibrated [`Trial`].
pub fn load(files: &TrialFiles, opts: &LoadOptions) -> Result<Trial> {
    let rec = formats::read_recording(
        files,
        &formats::ReadOptions {
            settings: opts.settings,
            markers: opts.markers,
            contents: opts.contents,
        },
    )?;
    trial::calibrate(rec, opts.settings, opts.mass_kg)
}

/// Reads a whole regular file of at most [`fsio::DEFAULT_MAX_INPUT_BYTES`], with the path in
/// the error (see [`fsio::read_input`]).
pub fn read_file(path: &Path) -> Result<Vec<u8>> {
    fsio::read_input(path, fsio::DEFAULT_MAX_INPUT_BYTES)
}
