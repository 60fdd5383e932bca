//! Readers, one module per lab export format, each turning a file's bytes into the same
//! [`Recording`]: marker trajectories, force plates and events, in SI units and the lab frame.
//! Calibration, the CoM, the CoP and the leg (the rest of this crate) never ask which format a
//! recording came from.
//!
//! | module | format |
//! |---|---|
//! | [`qtm_3d`] | Qualisys QTM TSV 3D export (`NAME.tsv[.gz]`) |
//! | [`qtm_force`] | Qualisys QTM TSV force export (`NAME_f_N.tsv[.gz]`) |
//! | [`c3d`] | C3D (points, force platforms TYPE 1–4, events) |
//! | [`nexus`] | Vicon Nexus CSV / TXT export (devices and trajectories) |
//! | [`trc`] | TRC markers (OpenSim, Motion Analysis) |
//! | [`mot`] | OpenSim ground reactions (`.mot`, `.sto`) |
//! | [`ma_forces`] | Motion Analysis `.forces` |
//! | [`vertical`] | a text of vertical forces: time and force, or one column of forces |
//! | [`bioware`] | Kistler BioWare text export |
//! | [`registry`] | the one list of formats: recognition, pairing, reading |
//! | [`text`] | shared plumbing of the QTM text readers |
//! | [`lab`] | shared plumbing of the formats without plate geometry, the vertical axis |

pub mod arrays;
pub mod bioware;
pub mod c3d;
pub mod lab;
pub mod ma_forces;
pub mod mot;
pub mod nexus;
pub mod qtm_3d;
pub mod qtm_force;
pub mod registry;
pub mod table;
pub mod text;
pub mod trc;
pub mod vertical;

pub use lab::VerticalAxis;

use crate::error::Result;
use crate::plate::ForcePlate;
use crate::TrialFiles;
use std::path::{Path, PathBuf};

/// Marker trajectories as read (lab frame, metres, `None` where the sample is missing).
#[derive(Debug, Clone)]
pub struct MarkerData {
    /// The file they came from.
    pub path: PathBuf,
    /// Frame rate in Hz.
    pub rate_hz: f64,
    /// Marker names in file order.
    pub names: Vec<String>,
    /// Per marker, per frame: position in metres, or `None` for a missing sample.
    pub positions_m: Vec<Vec<Option<[f64; 3]>>>,
}

impl MarkerData {
    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.positions_m.first().map_or(0, |m| m.len())
    }

    /// Duration in seconds covered by the frames (`frames / rate`).
    pub fn duration_s(&self) -> f64 {
        self.frames() as f64 / self.rate_hz
    }

    /// Index of a marker by name: the label itself, or else the one label `Subject:name` (Vicon
    /// prefixes labels with the subject).
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name).or_else(|| {
            let mut hits = self
                .names
                .iter()
                .enumerate()
                .filter(|(_, n)| n.rsplit_once(':').is_some_and(|(_, m)| m == name));
            match (hits.next(), hits.next()) {
                (Some((i, _)), None) => Some(i),
                _ => None,
            }
        })
    }
}

/// A labelled instant of a recording (a C3D event: foot strike, start of a trial, …).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Event {
    /// The event's label.
    pub label: String,
    /// Its context (`Left`, `Right`, `General`, …; empty when not given).
    pub context: String,
    /// Time from the start of the recording, s.
    pub time_s: f64,
}

/// One analog channel of a recording (its values live in the plates; this is its description).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AnalogChannel {
    /// Label as stored.
    pub label: String,
    /// Unit as stored (`N`, `Nmm`, `V`, …; empty when not given).
    pub unit: String,
    /// Sample rate, Hz.
    pub rate_hz: f64,
}

/// What a lab export holds, whatever its format: the raw recording before calibration.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The file the plates came from (names the trial in messages).
    pub source: PathBuf,
    /// Marker trajectories, if the recording has (and the caller wants) them.
    pub points: Option<MarkerData>,
    /// Force plates, in plate coordinates with their geometry.
    pub plates: Vec<ForcePlate>,
    /// Events, in time order (C3D only; empty for the other formats).
    pub events: Vec<Event>,
    /// Analog channels as described by the file (C3D only; empty for the other formats).
    pub analog: Vec<AnalogChannel>,
    /// The point unit as stored (`mm`, `m`, …; empty when the file does not say).
    pub point_unit: String,
    /// What the reader noticed (duplicate labels, inferred units, …).
    pub warnings: Vec<String>,
}

/// Whether calibration uses the trial's markers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MarkerUse {
    /// CoM, leg length and l_init from the markers (required for the spring fit).
    #[default]
    Use,
    /// Plates only: no kinematics.
    Ignore,
}

/// How a trial's files are read.
#[derive(Clone)]
pub struct ReadOptions<'a> {
    /// Settings of ingest (moment unit, C3D ZERO handling, size bound).
    pub settings: &'a crate::IngestSettings,
    /// Read the markers, or the plates only.
    pub markers: MarkerUse,
    /// The bytes of each path, when the caller already holds them (it hashed them, say);
    /// `None` reads the files.
    pub contents: Option<&'a Contents<'a>>,
    /// What the recording is read for: an analysis refuses a file cut short, a description
    /// reads what it holds and says how much is missing.
    pub purpose: Purpose,
    /// Words the trial's files have been admitted for so far ([`crate::budget`]): the sample
    /// budget is the trial's, however many files it has. [`read_recording`] starts it at 0.
    pub spent_words: std::cell::Cell<u64>,
}

impl<'a> ReadOptions<'a> {
    /// Options to read a trial's files for an analysis: markers used, the files read from
    /// disk, nothing spent yet.
    pub fn analysis(settings: &'a crate::IngestSettings) -> Self {
        ReadOptions {
            settings,
            markers: MarkerUse::Use,
            contents: None,
            purpose: Purpose::Analysis,
            spent_words: Default::default(),
        }
    }
}

/// What a recording is read for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Purpose {
    /// An analysis: a file cut short is refused.
    #[default]
    Analysis,
    /// A description (`inspect`): a file cut short is read as far as it goes, with a warning.
    Description,
}

/// A source of file bytes by path (the caller's copy of the files it already read).
pub type Contents<'a> = dyn Fn(&Path) -> Result<Vec<u8>> + 'a;

impl ReadOptions<'_> {
    fn bytes(&self, p: &Path) -> Result<Vec<u8>> {
        match self.contents {
            Some(f) => f(p),
            None => Ok(base::fsio::read_input(p, self.settings.max_input_bytes())?),
        }
    }
}

/// Reads a trial's files into a [`Recording`], dispatching on the format; every recording's
/// plates are then searched for short spikes, each named in a warning with its sample and time.
pub fn read_recording(files: &TrialFiles, opts: &ReadOptions) -> Result<Recording> {
    opts.spent_words.set(0);
    Ok(with_spike_warnings(read_by_format(files, opts)?))
}

/// A recording handed in as arrays ([`arrays`]), with the spike warnings a file's gets.
pub fn arrays_recording(a: arrays::Arrays, opts: &ReadOptions) -> Result<Recording> {
    Ok(with_spike_warnings(arrays::recording(a, opts)?))
}

/// The recording with a warning for each short spike of its plates ([`ForcePlate::spikes`]).
fn with_spike_warnings(mut rec: Recording) -> Recording {
    for (k, p) in rec.plates.iter().enumerate() {
        for (start, n, peak) in p.spikes() {
            rec.warnings.push(format!(
                "plate {} ({}): a spike of {:.1} kN over {n} sample(s) from sample {start} ({:.4} s), far above its neighbours: check the recording",
                k + 1,
                p.name,
                peak / 1e3,
                start as f64 / p.rate_hz
            ));
        }
    }
    rec
}

/// The recording as its format ([`registry`]) reads it.
fn read_by_format(files: &TrialFiles, opts: &ReadOptions) -> Result<Recording> {
    files.format().format().read(files, opts)
}

/// A recording of a format whose files carry no plate geometry: the vertical axis resolved
/// (the setting, or the plates' largest mean force), markers and plates turned Z-up.
fn lab_recording(
    source: &Path,
    points: Option<MarkerData>,
    point_unit: &str,
    plates: Vec<lab::LabPlate>,
    mut warnings: Vec<String>,
    opts: &ReadOptions,
) -> Recording {
    let axis = opts.settings.vertical_axis.resolve(&plates);
    if opts.settings.vertical_axis == VerticalAxis::Auto && axis == VerticalAxis::Y {
        warnings.push(format!(
            "{}: Y is up (the plates' largest mean force is along Y): turned to legspring's Z-up lab; set ingest.vertical_axis to override",
            source.display()
        ));
    }
    Recording {
        source: source.to_path_buf(),
        points: points.map(|m| lab::markers_to_z_up(m, axis)),
        plates: plates
            .into_iter()
            .map(|p| p.to_z_up(axis).into_plate())
            .collect(),
        events: Vec::new(),
        analog: Vec::new(),
        point_unit: point_unit.to_string(),
        warnings,
    }
}

/// A QTM or C3D recording turned Z-up when the setting says the lab is Y-up: markers and plate
/// corners are mapped, plate-frame signals stay (the plate frame follows its corners).
fn set_vertical(mut rec: Recording, axis: VerticalAxis) -> Recording {
    if axis == VerticalAxis::Y {
        rec.points = rec.points.map(|m| lab::markers_to_z_up(m, axis));
        for p in rec.plates.iter_mut() {
            p.geometry.corners_m = p.geometry.corners_m.map(|c| axis.to_z_up(c));
        }
    }
    rec
}
