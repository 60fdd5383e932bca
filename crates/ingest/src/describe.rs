//! What a recording holds, whether or not it can be calibrated: the content of `inspect`.
//! Reading a file never needs a hopping trial; calibration is tried separately and, when it
//! cannot be done, its reason is given instead.

use crate::error::Result;
use crate::formats::{self, AnalogChannel, Event, MarkerUse, ReadOptions, Recording};
use crate::{IngestSettings, Trial, TrialFiles, Vec3};
use serde::Serialize;

/// One marker: how much of it is there.
#[derive(Debug, Clone, Serialize)]
pub struct MarkerInfo {
    /// Label as stored.
    pub label: String,
    /// Fraction of frames with a valid sample.
    pub valid_fraction: f64,
    /// Runs of missing frames.
    pub gaps: usize,
    /// The longest run of missing frames.
    pub longest_gap_frames: usize,
}

/// The points of a recording.
#[derive(Debug, Clone, Serialize)]
pub struct PointsInfo {
    /// Frame rate, Hz.
    pub rate_hz: f64,
    /// Frames.
    pub frames: usize,
    /// Duration, s.
    pub duration_s: f64,
    /// Unit as stored (values are converted to m on reading).
    pub unit: String,
    /// Per marker, in file order.
    pub markers: Vec<MarkerInfo>,
    /// The built-in marker set that fits the labels, or the landmarks none can serve.
    pub marker_set: crate::com::MarkerSetFit,
}

/// One force plate as read.
#[derive(Debug, Clone, Serialize)]
pub struct PlateDescription {
    /// Name.
    pub name: String,
    /// Type or model.
    pub kind: String,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Samples.
    pub samples: usize,
    /// Corners in the lab, m.
    pub corners_m: [Vec3; 4],
    /// Sensor origin in plate coordinates, m.
    pub origin_m: Vec3,
    /// Mean vertical force over the recording, N (plate frame, as read).
    pub mean_vertical_force_n: f64,
}

/// What a recording holds.
#[derive(Debug, Clone, Serialize)]
pub struct Description {
    /// The file the plates came from.
    pub source: std::path::PathBuf,
    /// Points, if any.
    pub points: Option<PointsInfo>,
    /// Analog channels described by the file.
    pub analog: Vec<AnalogChannel>,
    /// Force plates.
    pub plates: Vec<PlateDescription>,
    /// Events.
    pub events: Vec<Event>,
    /// What the reader noticed.
    pub warnings: Vec<String>,
}

/// Describes a recording.
pub fn describe_recording(rec: &Recording) -> Description {
    let points = rec.points.as_ref().map(|m| PointsInfo {
        rate_hz: m.rate_hz,
        frames: m.frames(),
        duration_s: m.duration_s(),
        unit: rec.point_unit.clone(),
        markers: m
            .names
            .iter()
            .zip(&m.positions_m)
            .map(|(label, track)| {
                let runs = base::numeric::missing_runs(track);
                MarkerInfo {
                    label: label.clone(),
                    valid_fraction: track.iter().filter(|p| p.is_some()).count() as f64
                        / track.len().max(1) as f64,
                    gaps: runs.len(),
                    longest_gap_frames: runs.iter().map(|r| r.1).max().unwrap_or(0),
                }
            })
            .collect(),
        marker_set: crate::com::MarkerSetFit::of(m),
    });
    Description {
        source: rec.source.clone(),
        points,
        analog: rec.analog.clone(),
        plates: rec
            .plates
            .iter()
            .map(|p| PlateDescription {
                name: p.name.clone(),
                kind: p.kind.clone(),
                rate_hz: p.rate_hz,
                samples: p.samples(),
                corners_m: p.geometry.corners_m,
                origin_m: p.geometry.origin_m,
                mean_vertical_force_n: base::numeric::mean(
                    &p.force_n.iter().map(|f| f[2]).collect::<Vec<_>>(),
                )
                .unwrap_or(0.0),
            })
            .collect(),
        events: rec.events.clone(),
        warnings: rec.warnings.clone(),
    }
}

/// What `inspect` reports: the recording, and its calibration or why there is none.
pub struct Inspection {
    /// The recording.
    pub description: Description,
    /// The calibrated trial, or why calibration could not be done (no plate, no quiet
    /// standing, markers not in the marker map, …).
    pub calibration: std::result::Result<Trial, String>,
    /// Notes on how calibration was done (markers ignored, …).
    pub notes: Vec<String>,
}

/// Reads a trial's files and tries to calibrate them. Fails only when the files cannot be read;
/// a recording that cannot be calibrated is still described.
pub fn inspect(files: &TrialFiles, settings: &base::Valid<IngestSettings>) -> Result<Inspection> {
    let rec = formats::read_recording(
        files,
        &ReadOptions {
            settings,
            markers: MarkerUse::Use,
            contents: None,
            purpose: crate::formats::Purpose::Description,
            spent_words: Default::default(),
        },
    )?;
    Ok(inspect_recording(rec, settings))
}

/// Describes a recording already read and tries to calibrate it.
pub fn inspect_recording(rec: Recording, settings: &base::Valid<IngestSettings>) -> Inspection {
    let description = describe_recording(&rec);
    let mut notes = Vec::new();
    let calibration = match crate::trial::calibrate(rec.clone(), settings, None) {
        Ok(t) => Ok(t),
        // Markers that do not fit the marker map: calibrate from the plates alone.
        Err(e @ crate::IngestError::MissingMarker { .. }) => {
            notes.push(format!("markers ignored: {e}"));
            let plates_only = Recording {
                points: None,
                ..rec
            };
            crate::trial::calibrate(plates_only, settings, None).map_err(|e| e.to_string())
        }
        Err(e) => Err(e.to_string()),
    };
    Inspection {
        description,
        calibration,
        notes,
    }
}
