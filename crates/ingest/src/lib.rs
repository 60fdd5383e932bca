//! legspring ingest: QTM TSV and C3D exports → a calibrated hopping [`Trial`].
//!
//! Units: SI inside (m, N, N·m, s); text exports in mm are converted on reading.
//! Lab frame: z up. Pipeline: read markers and plates → zero the plate on flight phases →
//! quiet standing → body weight, mass → Dempster CoM (markers resampled linearly to the force
//! rate) → CoP → leg vector CoP→CoM, leg length L, F∥ = F·e, F⊥ (METHOD §1–3).
#![deny(missing_docs)]
// `!(x > 0.0)` is deliberate: it also rejects NaN settings and forces.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod c3d;
pub mod com;
pub mod error;
pub mod force;
pub mod markers;
pub mod plate;
pub mod text;
pub mod trial;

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
        let name = path.file_name().and_then(|s| s.to_str()).unwrap_or("");
        let lower = name.to_lowercase();
        if !path.exists() {
            return Err(IngestError::io(
                path,
                std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
            ));
        }
        if lower.ends_with(".c3d") {
            return Ok(TrialFiles::C3d(path.to_path_buf()));
        }
        let stem = lower.trim_end_matches(".gz").trim_end_matches(".tsv");
        if is_force_name(stem) {
            return Ok(TrialFiles::Qtm {
                markers: None,
                force: vec![path.to_path_buf()],
            });
        }
        if !(lower.ends_with(".tsv") || lower.ends_with(".tsv.gz")) {
            return Err(IngestError::format(
                path,
                Location::File,
                "a .tsv, .tsv.gz or .c3d file",
                format!("`{name}`"),
            ));
        }
        let base = &name[..stem.len()];
        let dir = path.parent().unwrap_or(Path::new("."));
        let mut force = Vec::new();
        for k in 1..=8 {
            for ext in ["tsv", "tsv.gz"] {
                let p = dir.join(format!("{base}_f_{k}.{ext}"));
                if p.exists() {
                    force.push(p);
                }
            }
        }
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

fn is_force_name(stem: &str) -> bool {
    stem.rsplit_once("_f_")
        .is_some_and(|(_, k)| !k.is_empty() && k.chars().all(|c| c.is_ascii_digit()))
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

/// Reads a whole file, with the path in the error.
pub fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| IngestError::io(path, e))
}

fn load(
    files: &TrialFiles,
    settings: &IngestSettings,
    metadata_mass_kg: Option<f64>,
    use_markers: MarkerUse,
    contents: &dyn Fn(&Path) -> Result<Vec<u8>>,
) -> Result<Trial> {
    let text = |p: &Path| contents(p).and_then(|b| text::decode_text(p, b));
    let (plates, force_path, markers) = match files {
        TrialFiles::Qtm { markers, force } => {
            let Some(first) = force.first() else {
                let m = markers.clone().unwrap_or_default();
                let stem = m
                    .file_name()
                    .and_then(|n| n.to_str())
                    .unwrap_or("")
                    .trim_end_matches(".gz")
                    .trim_end_matches(".tsv")
                    .to_string();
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
