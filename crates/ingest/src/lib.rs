//! legspring ingest: QTM TSV and C3D exports → a calibrated hopping [`Trial`].
//!
//! Units: SI inside (m, N, N·m, s); text exports in mm are converted on reading.
//! Lab frame: z up. Pipeline: read markers and plates → zero the plate on flight phases →
//! quiet standing → body weight, mass → Dempster CoM (markers resampled linearly to the force
//! rate) → CoP → leg vector CoP→CoM, leg length L, F∥ = F·e, F⊥ (docs/method.md §1–3).
#![deny(missing_docs)]
// `!(x > 0.0)` is deliberate: it also rejects NaN settings and forces.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod budget;
pub mod com;
pub mod describe;
pub mod error;
pub mod force_com;
pub mod formats;
pub mod jump;
pub mod manifest;
pub mod naming;
pub mod plate;
pub mod settings;
pub mod trial;
pub mod units;
mod zeroing;

pub use base::InvalidSetting;
pub use com::{GapPolicy, MarkerMap};
pub use error::{IngestError, Location, Result};
pub use formats::{Event, MarkerData, MarkerUse, Recording, VerticalAxis};
pub use jump::{first_jump, flights, Jump};
pub use plate::{ForcePlate, MomentUnit, PlateGeometry, Vec3};
pub use settings::{BodyWeightSource, ComSource, IngestSettings, LInitSource, Zeroing};
pub use trial::{Kinematics, QuietWindow, Trial};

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
    /// A one-file text export: Vicon Nexus CSV / TXT, Kistler BioWare text, vertical forces.
    Text {
        /// Its format.
        format: formats::registry::FormatId,
        /// The file.
        path: PathBuf,
    },
    /// A force file (OpenSim `.mot` / `.sto` or Motion Analysis `.forces`) and the TRC marker
    /// file of the same stem, if there is one.
    Paired {
        /// The TRC file.
        markers: Option<PathBuf>,
        /// The force file.
        force: PathBuf,
    },
}

impl TrialFiles {
    /// Every input file, markers first.
    pub fn paths(&self) -> Vec<PathBuf> {
        match self {
            TrialFiles::Qtm { markers, force } => {
                markers.iter().chain(force.iter()).cloned().collect()
            }
            TrialFiles::C3d(p) | TrialFiles::Text { path: p, .. } => vec![p.clone()],
            TrialFiles::Paired { markers, force } => {
                markers.iter().chain([force]).cloned().collect()
            }
        }
    }

    /// The format that reads these files ([`formats::registry`]); a TRC pair's is its
    /// force file's.
    pub fn format(&self) -> formats::registry::FormatId {
        use formats::registry::FormatId;
        match self {
            TrialFiles::Qtm { .. } => FormatId::Qtm,
            TrialFiles::C3d(_) => FormatId::C3d,
            TrialFiles::Text { format, .. } => *format,
            TrialFiles::Paired { force, .. } => formats::registry::pair_format(force),
        }
    }

    /// The trial a manifest row names: the format of the (first) force file
    /// ([`formats::registry`]: by extension and content, else by extension alone) pairs it
    /// with the markers. A file no format takes is left to fail when the trial is read, naming
    /// the formats tried, so that one bad row fails one trial; several force files for a
    /// format that holds every plate in one file are refused here.
    pub fn from_manifest(markers: Option<PathBuf>, force: Vec<PathBuf>) -> Result<TrialFiles> {
        let first = force.first().cloned().unwrap_or_default();
        let format = formats::registry::identify(&first)
            .ok()
            .or_else(|| formats::registry::by_extension(&first).first().copied())
            .unwrap_or(formats::registry::FormatId::Qtm.format());
        format.manifest_files(markers, force)
    }

    /// The trial of one path, as its format ([`formats::registry`]: by extension and content)
    /// pairs it: a C3D file, a Nexus or BioWare export, a vertical force text, a TRC with its
    /// force file (or a force file with its TRC), a QTM export with its partners.
    pub fn discover(path: &Path) -> Result<TrialFiles> {
        if !path.exists() {
            return Err(IngestError::io(
                path,
                std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
            ));
        }
        formats::registry::identify(path)?.trial_files(path)
    }
}

/// How a trial is loaded: its settings, the body mass from metadata, markers or not, and the
/// files' bytes if the caller holds them.
#[derive(Clone, Copy)]
pub struct LoadOptions<'a> {
    /// Settings of ingest and calibration, checked.
    pub settings: &'a base::Valid<IngestSettings>,
    /// Body mass from metadata (a manifest), kg: checked against BW/g.
    pub mass_kg: Option<f64>,
    /// Use the markers (CoM, leg) or the plates only.
    pub markers: MarkerUse,
    /// The bytes of each path, when the caller already read them; `None` reads the files.
    pub contents: Option<&'a formats::Contents<'a>>,
}

impl<'a> LoadOptions<'a> {
    /// Markers used, files read, no metadata mass.
    pub fn new(settings: &'a base::Valid<IngestSettings>) -> Self {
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
            purpose: formats::Purpose::Analysis,
            spent_words: Default::default(),
        },
    )?;
    trial::calibrate(rec, opts.settings, opts.mass_kg)
}

/// Reads a whole regular file of at most [`base::fsio::DEFAULT_MAX_INPUT_BYTES`], with the path
/// in the error (see [`base::fsio::read_input`]).
pub fn read_file(path: &Path) -> Result<Vec<u8>> {
    Ok(base::fsio::read_input(
        path,
        base::fsio::DEFAULT_MAX_INPUT_BYTES,
    )?)
}
