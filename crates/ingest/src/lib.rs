//! legspring ingest: QTM TSV and C3D exports → a calibrated hopping [`Trial`].
//!
//! Units: SI inside (m, N, N·m, s); text exports in mm are converted on reading.
//! Lab frame: z up. Pipeline: read markers and plates → zero the plate on flight phases →
//! quiet standing → body weight, mass → Dempster CoM (markers resampled linearly to the force
//! rate) → CoP → leg vector CoP→CoM, leg length L, F∥ = F·e, F⊥ (docs/method.md §1–3).
#![deny(missing_docs)]
// `!(x > 0.0)` is deliberate: it also rejects NaN settings and forces.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod c3d;
pub mod check;
pub mod com;
pub mod error;
pub mod force;
pub mod fsio;
pub mod manifest;
pub mod markers;
pub mod naming;
pub mod numeric;
pub mod plate;
pub mod text;
pub mod trial;

pub use check::InvalidSetting;
pub use com::{GapPolicy, MarkerMap};
pub use error::{IngestError, Location, Result};
pub use plate::{ForcePlate, MomentUnit, PlateGeometry, Vec3};
pub use trial::{IngestSettings, Kinematics, QuietWindow, Trial, Zeroing};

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
}

impl TrialFiles {
    /// Works out the trial from one path: a C3D file, a force export, or a marker export with
    /// its `_f_N.tsv` siblings.
    pub fn discover(path: &Path) -> Result<TrialFiles> {
        let name = naming::file_name(path);
        if !path.exists() {
            return Err(IngestError::io(
                path,
                std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
            ));
        }
        if naming::strip_suffix_ignore_case(&name, ".c3d").is_some() {
            return Ok(TrialFiles::C3d(path.to_path_buf()));
        }
        let Some(base) = naming::strip_suffix_ignore_case(&name, ".tsv.gz")
            .or_else(|| naming::strip_suffix_ignore_case(&name, ".tsv"))
        else {
            return Err(IngestError::format(
                path,
                Location::File,
                "a .tsv, .tsv.gz or .c3d file",
                format!("`{name}`"),
            ));
        };
        if naming::is_force_stem(base) {
            return Ok(TrialFiles::Qtm {
                markers: None,
                force: vec![path.to_path_buf()],
            });
        }
        let dir = path.parent().unwrap_or(Path::new("."));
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

/// Whether calibration uses the trial's markers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkerUse {
    /// CoM, leg length and l_init from the markers (required for the spring fit).
    Use,
    /// Plates only: no kinematics.
    Ignore,
}

/// Reads and calibrates a trial from its plates only (markers ignored: no kinematics).
pub fn load_trial_force_only(
    files: &TrialFiles,
    settings: &IngestSettings,
    metadata_mass_kg: Option<f64>,
) -> Result<Trial> {
    load(
        files,
        settings,
        metadata_mass_kg,
        MarkerUse::Ignore,
        &read_file,
    )
}

/// Reads and calibrates a trial.
pub fn load_trial(
    files: &TrialFiles,
    settings: &IngestSettings,
    metadata_mass_kg: Option<f64>,
) -> Result<Trial> {
    load(
        files,
        settings,
        metadata_mass_kg,
        MarkerUse::Use,
        &read_file,
    )
}

/// Reads and calibrates a trial whose file contents the caller already holds: `contents`
/// returns the bytes of each path (so a caller that hashed the files need not read them again).
pub fn load_trial_from(
    files: &TrialFiles,
    settings: &IngestSettings,
    metadata_mass_kg: Option<f64>,
    contents: &dyn Fn(&Path) -> Result<Vec<u8>>,
) -> Result<Trial> {
    load(files, settings, metadata_mass_kg, MarkerUse::Use, contents)
}

/// Reads a whole regular file of at most [`fsio::DEFAULT_MAX_INPUT_BYTES`], with the path in
/// the error (see [`fsio::read_input`]).
pub fn read_file(path: &Path) -> Result<Vec<u8>> {
    fsio::read_input(path, fsio::DEFAULT_MAX_INPUT_BYTES)
}

fn load(
    files: &TrialFiles,
    settings: &IngestSettings,
    metadata_mass_kg: Option<f64>,
    use_markers: MarkerUse,
    contents: &dyn Fn(&Path) -> Result<Vec<u8>>,
) -> Result<Trial> {
    let text =
        |p: &Path| contents(p).and_then(|b| text::decode_text(p, b, settings.max_input_bytes()));
    let (plates, force_path, markers) = match files {
        TrialFiles::Qtm { markers, force } => {
            let Some(first) = force.first() else {
                let m = markers.clone().unwrap_or_default();
                let name = naming::file_name(&m);
                let stem = naming::trial_stem(&name).unwrap_or(&name).to_string();
                return Err(IngestError::format(
                    m,
                    Location::File,
                    format!("a force export `{stem}_f_1.tsv` beside the marker file"),
                    "none",
                ));
            };
            let plates = force
                .iter()
                .map(|p| force::parse_force(p, &text(p)?, settings.moment_unit))
                .collect::<Result<Vec<_>>>()?;
            let m = match use_markers {
                MarkerUse::Use => markers
                    .as_deref()
                    .map(|p| markers::parse_markers(p, &text(p)?))
                    .transpose()?,
                MarkerUse::Ignore => None,
            };
            (plates, first.clone(), m)
        }
        TrialFiles::C3d(path) => {
            let c = c3d::parse_c3d(
                path,
                &contents(path)?,
                c3d::C3dOptions {
                    zero: settings.c3d_zero,
                },
            )?;
            let m = match use_markers {
                MarkerUse::Use => c.markers,
                MarkerUse::Ignore => None,
            };
            (c.plates, path.clone(), m)
        }
    };
    trial::calibrate(
        plates,
        force_path,
        markers.as_ref(),
        settings,
        metadata_mass_kg,
    )
}
