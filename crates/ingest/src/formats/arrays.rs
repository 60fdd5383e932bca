//! A recording handed in as arrays instead of files (Python's `Trial.from_arrays`: data loaded
//! by ezc3d, pyomeca or kineticstoolkit). The arrays are checked as a file's rows are (finite
//! forces, one length per stream, a sample budget), then become a [`Recording`] by the steps of
//! the text formats without plate geometry: vertical axis, Z-up lab frame, plates from their CoP.

use super::{lab::LabPlate, MarkerData, ReadOptions, Recording};
use crate::error::{IngestError, Location};
use crate::plate::Vec3;
use std::path::PathBuf;

/// One plate's signals per sample, in the lab frame.
#[derive(Debug, Clone)]
pub struct ArrayPlate {
    /// Force, N (on the subject or on the plate: calibration decides by the vertical sign).
    pub force_n: Vec<Vec3>,
    /// Centre of pressure, m (`None` where undefined); empty when there is none.
    pub cop_m: Vec<Option<Vec3>>,
    /// Free moment at the CoP, N·m; empty for none.
    pub torque_nm: Vec<Vec3>,
}

/// Marker trajectories in the lab frame, starting at the first force sample.
#[derive(Debug, Clone)]
pub struct ArrayMarkers {
    /// Frame rate, Hz.
    pub rate_hz: f64,
    /// Names, one per trajectory.
    pub names: Vec<String>,
    /// Per marker, per frame: position in metres, `None` where missing.
    pub positions_m: Vec<Vec<Option<Vec3>>>,
}

/// A recording as arrays.
#[derive(Debug, Clone)]
pub struct Arrays {
    /// What the recording is called in messages (stands where a file name would).
    pub name: String,
    /// Force sample rate, Hz.
    pub rate_hz: f64,
    /// The plates, each sampled at `rate_hz` from the same instant.
    pub plates: Vec<ArrayPlate>,
    /// Markers, if any.
    pub markers: Option<ArrayMarkers>,
}

/// Checks the arrays and makes them a recording (see the module's documentation).
pub fn recording(a: Arrays, opts: &ReadOptions) -> Result<Recording, IngestError> {
    let path = PathBuf::from(&a.name);
    let wrong = |location: Location, expected: String, found: String| IngestError::Format {
        path: path.clone(),
        location,
        expected,
        found,
    };
    check_rate(&path, "rate_hz", a.rate_hz)?;
    let samples = a.plates.first().map_or(0, |p| p.force_n.len());
    if samples < 2 {
        return Err(wrong(
            Location::File,
            "at least one plate with two or more force samples".into(),
            format!("{} plate(s), {samples} sample(s)", a.plates.len()),
        ));
    }
    let marker_values = a.markers.as_ref().map_or(0, |m| {
        m.positions_m
            .iter()
            .map(|p| p.len() as u64 * crate::budget::WORDS_PER_MARKER_SAMPLE)
            .sum()
    });
    crate::budget::SampleBudget::from_millions(opts.settings.max_samples_m).admit(
        &path,
        "the arrays",
        a.plates.len() as u64 * samples as u64 * crate::budget::WORDS_PER_PLATE_SAMPLE
            + marker_values,
    )?;
    for (k, p) in a.plates.iter().enumerate() {
        let n = |what: &str, len: usize| -> Result<(), IngestError> {
            if len == samples {
                Ok(())
            } else {
                Err(wrong(
                    Location::File,
                    format!(
                        "{what} of plate {} with {samples} samples, as plate 1's force",
                        k + 1
                    ),
                    format!("{len}"),
                ))
            }
        };
        n("a force", p.force_n.len())?;
        if !p.cop_m.is_empty() {
            n("a CoP", p.cop_m.len())?;
        }
        if !p.torque_nm.is_empty() {
            n("a free moment", p.torque_nm.len())?;
        }
        for (i, f) in p.force_n.iter().enumerate() {
            if let Some(axis) = (0..3).find(|&j| !f[j].is_finite()) {
                return Err(wrong(
                    Location::Sample(i),
                    format!(
                        "a finite force (plate {}, {})",
                        k + 1,
                        ["x", "y", "z"][axis]
                    ),
                    format!("{}", f[axis]),
                ));
            }
        }
    }
    let points = a.markers.map(|m| markers(&path, m)).transpose()?;
    let plates = a
        .plates
        .into_iter()
        .enumerate()
        .map(|(k, p)| {
            let cop_m = if p.cop_m.is_empty() {
                vec![None; samples]
            } else {
                super::lab::cop_where_loaded(p.cop_m, &p.force_n)
            };
            LabPlate {
                name: format!("plate {}", k + 1),
                kind: "arrays".into(),
                rate_hz: a.rate_hz,
                torque_nm: if p.torque_nm.is_empty() {
                    vec![[0.0; 3]; samples]
                } else {
                    p.torque_nm
                },
                force_n: p.force_n,
                cop_m,
            }
        })
        .collect();
    Ok(super::lab_recording(
        &path,
        points,
        "m",
        plates,
        Vec::new(),
        opts,
    ))
}

fn check_rate(path: &std::path::Path, what: &str, rate_hz: f64) -> Result<(), IngestError> {
    if rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= 1e6 {
        return Ok(());
    }
    Err(IngestError::Format {
        path: path.to_path_buf(),
        location: Location::Parameter(what.into()),
        expected: "a rate from above 0 to 1000000 Hz".into(),
        found: format!("{rate_hz}"),
    })
}

/// The markers as a recording's: one length for all, unique names, finite positions.
fn markers(path: &std::path::Path, m: ArrayMarkers) -> Result<MarkerData, IngestError> {
    check_rate(path, "marker_rate_hz", m.rate_hz)?;
    let wrong = |location: Location, expected: String, found: String| IngestError::Format {
        path: path.to_path_buf(),
        location,
        expected,
        found,
    };
    if m.names.len() != m.positions_m.len() {
        return Err(wrong(
            Location::File,
            format!(
                "one name per marker trajectory ({} trajectories)",
                m.positions_m.len()
            ),
            format!("{} names", m.names.len()),
        ));
    }
    let frames = m.positions_m.first().map_or(0, Vec::len);
    let mut seen = std::collections::HashSet::new();
    for (name, p) in m.names.iter().zip(&m.positions_m) {
        if name.trim().is_empty() || !seen.insert(name.as_str()) {
            return Err(wrong(
                Location::Parameter(format!("markers `{name}`")),
                "a marker name, unique and not empty".into(),
                if name.trim().is_empty() {
                    "an empty name".into()
                } else {
                    "it twice".into()
                },
            ));
        }
        if p.len() != frames {
            return Err(wrong(
                Location::Parameter(format!("markers `{name}`")),
                format!("{frames} frames, as marker `{}`", m.names[0]),
                format!("{}", p.len()),
            ));
        }
        if let Some(i) = p
            .iter()
            .position(|x| x.is_some_and(|v| v.iter().any(|c| !c.is_finite())))
        {
            return Err(wrong(
                Location::Sample(i),
                format!("marker `{name}`: a position with three finite coordinates, or all three missing (NaN)"),
                "some coordinates missing".into(),
            ));
        }
    }
    Ok(MarkerData {
        path: path.to_path_buf(),
        rate_hz: m.rate_hz,
        names: m.names,
        positions_m: m.positions_m,
    })
}
