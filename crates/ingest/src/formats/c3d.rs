//! C3D reader: points, analog channels (offset-subtracted and scaled), and force platforms of
//! TYPE 1–4 with corners, origin and `FORCE_PLATFORM:ZERO`. One reader: it reads the data in
//! place from the header's pointers. The `c3dio` crate is its oracle in the tests only (it
//! panics on some hostile files and refuses files ezc3d reads, so it is no runtime fallback).
//!
//! Plate frame: the C3D corners are numbered +x+y, −x+y, −x−y, +x−y in plate coordinates, the
//! order [`PlateGeometry`] expects. Conventions per type (moments about the sensor origin):
//! * TYPE 2: channels Fx, Fy, Fz, Mx, My, Mz; ORIGIN is the sensor's position relative to the
//!   surface centre (its z sign varies between files; the sensor is always put below the
//!   surface).
//! * TYPE 4: as TYPE 2 after `[F; M] = CAL_MATRIX · channels`.
//! * TYPE 3 (Kistler, 8 channels fx12, fx34, fy14, fy23, fz1..fz4): `Fx = fx12 + fx34`,
//!   `Fy = fy14 + fy23`, `Fz = Σ fz`, `Mx = b(fz1 + fz2 − fz3 − fz4)`,
//!   `My = a(−fz1 + fz2 + fz3 − fz4)`, `Mz = b(fx34 − fx12) + a(fy14 − fy23)` with ORIGIN =
//!   (a, b, az0); the moments are about the plate centre at sensor depth |az0|.
//! * TYPE 1: channels Fx, Fy, Fz, CoPx, CoPy, Tz (CoP on the surface).
//!
//! Forces are those the subject applies to the plate (C3D convention); calibration flips them
//! to the ground-reaction force.

use super::MarkerData;
use crate::error::{IngestError, Location, Result};
use crate::plate::{ForcePlate, PlateGeometry, Vec3};
use crate::units::{divisor, Quantity};
#[cfg(test)]
use c3dio::{C3d, C3dParseError, ForcePlatformType};
use std::path::Path;

/// What a C3D file yields: optional markers and the plates.
pub struct C3dTrial {
    /// Points as marker trajectories, when the file has points.
    pub markers: Option<MarkerData>,
    /// Force platforms.
    pub plates: Vec<ForcePlate>,
    /// Events (label, context, time), in time order.
    pub events: Vec<super::Event>,
    /// Analog channel descriptions.
    pub analog: Vec<super::AnalogChannel>,
    /// POINT:UNITS as stored.
    pub point_unit: String,
    /// What the reader noticed.
    pub warnings: Vec<String>,
}

/// Point unit → m ([`crate::units`]); an empty one as mm (a unit the gate of [`parse_c3d`]
/// refused never reaches here).
fn unit_factor(units: &str) -> f64 {
    if units
        .trim_matches(|c: char| c == '\0' || c.is_whitespace())
        .is_empty()
    {
        return 0.001;
    }
    divisor(Quantity::Length, units).map_or(0.001, |d| 1.0 / d)
}

/// Moment unit → N·m ([`crate::units`]); `None` for a unit that is not a moment's.
fn moment_factor(units: &str) -> Option<f64> {
    divisor(Quantity::Moment, units).map(|d| 1.0 / d)
}

/// Handling of `FORCE_PLATFORM:ZERO` (a 1-based frame range meant as the unloaded baseline).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum C3dZero {
    /// Leave the channels as stored (default; as ezc3d).
    #[default]
    Ignore,
    /// Subtract each channel's mean over the ZERO frames.
    Subtract,
}

/// Options of the C3D reader.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct C3dOptions {
    /// `FORCE_PLATFORM:ZERO` handling.
    pub zero: C3dZero,
    /// An analysis refuses a file cut short; a description reads the frames it holds.
    pub purpose: super::Purpose,
    /// The most words the readers may hold ([`crate::budget`]).
    pub budget: crate::budget::SampleBudget,
}

/// Reads a C3D file.
pub fn read_c3d(path: &Path, options: C3dOptions) -> Result<C3dTrial> {
    parse_c3d(path, &crate::read_file(path)?, options)
}

/// Parses the bytes of a C3D file (`path` only labels errors).
pub fn parse_c3d(path: &Path, bytes: &[u8], options: C3dOptions) -> Result<C3dTrial> {
    if bytes.len() < 512 || bytes[1] != 0x50 {
        return Err(IngestError::format(
            path,
            Location::File,
            "a C3D file (parameter-section key 0x50 in byte 2)",
            if bytes.is_empty() {
                "an empty file".to_string()
            } else {
                format!("{} bytes without the C3D signature", bytes.len())
            },
        ));
    }
    // c3dio 0.8 indexes the parameter section without bounds checks: walk it safely first.
    validate_parameter_section(bytes).map_err(|found| {
        IngestError::format(
            path,
            Location::File,
            "a well-formed C3D parameter section",
            found,
        )
    })?;
    // c3dio 0.8 panics (unwrap) when plates are declared without FORCE_PLATFORM:CHANNEL.
    let proc_type = processor(bytes).unwrap_or(0x54);
    let mut size_warnings = Vec::new();
    match check_data_size(bytes, proc_type) {
        Ok(()) => {}
        Err((what, found)) if options.purpose == super::Purpose::Description => size_warnings
            .push(format!(
                "cut short: the header promises {what}; the file holds {found}; the frames it holds are described (an analysis refuses this file)"
            )),
        Err((what, found)) => return Err(IngestError::format(path, Location::File, what, found)),
    }
    // Every count of the parameter section, in whatever type it is stored, is checked for
    // range and against the header before either reader (ours or c3dio) allocates for it; a
    // count refused here is refused, not handed to the fallback.
    let counts = Counts::of(bytes, proc_type).map_err(|(param, what, found)| {
        IngestError::format(path, Location::Parameter(param), what, found)
    })?;
    let point_unit = raw_parameter(bytes, "POINT", "UNITS")
        .map(|p| p.strings())
        .and_then(|v| v.into_iter().next())
        .unwrap_or_default();
    if !point_unit.is_empty() && divisor(Quantity::Length, &point_unit).is_none() {
        return Err(IngestError::format(
            path,
            Location::Parameter("POINT:UNITS".into()),
            format!("a length unit ({})", Quantity::Length.known()),
            format!("`{point_unit}`"),
        ));
    }
    let unit_warnings = check_moment_units(bytes, proc_type).map_err(|(what, found)| {
        IngestError::format(
            path,
            Location::Parameter("ANALOG:UNITS".into()),
            what,
            found,
        )
    })?;
    let (words, holds) = held_words(bytes, proc_type, &counts);
    options.budget.admit(path, &holds, words)?;
    let used = counts.plates;
    if used > 0 && raw_parameter(bytes, "FORCE_PLATFORM", "CHANNEL").is_none() {
        return Err(IngestError::format(
            path,
            Location::Parameter("FORCE_PLATFORM:CHANNEL".into()),
            format!("analog channel numbers for the {used} plates of FORCE_PLATFORM:USED"),
            "no such parameter",
        ));
    }
    let mut trial = parse_raw(path, bytes, proc_type, options)?;
    trial.warnings.extend(size_warnings);
    trial.warnings.extend(unit_warnings);
    Ok(trial)
}

/// Checks the unit of every moment channel the plates of TYPE 1 and 2 read (TYPE 3 and 4 are
/// converted by their geometry or calibration matrix): a moment unit ([`crate::units`]) or
/// nothing (N·mm, the C3D convention with points in mm). A force unit on a moment channel, a
/// writer's mistake seen in c3d.org's type1.C3D, is read as N·mm with a warning; any other
/// unit is refused. Errors are (expected, found).
fn check_moment_units(
    bytes: &[u8],
    proc: u8,
) -> std::result::Result<Vec<String>, (String, String)> {
    let ints = |n: &str| {
        raw_parameter(bytes, "FORCE_PLATFORM", n)
            .and_then(|p| p.ints(proc))
            .unwrap_or_default()
    };
    let (types, channels) = (ints("TYPE"), ints("CHANNEL"));
    let per_plate = raw_parameter(bytes, "FORCE_PLATFORM", "CHANNEL")
        .and_then(|p| p.dims.first().copied())
        .unwrap_or(6)
        .max(1);
    let units = raw_parameter(bytes, "ANALOG", "UNITS")
        .map(|p| p.strings())
        .unwrap_or_default();
    let mut warnings = Vec::new();
    for (plate, ty) in types.iter().enumerate() {
        let moment_col = match ty {
            1 => 5,
            2 => 3,
            _ => continue,
        };
        let moments = if *ty == 1 {
            moment_col..moment_col + 1
        } else {
            moment_col..moment_col + 3
        };
        for col in moments {
            let Some(&ch) = channels.get(plate * per_plate + col) else {
                continue;
            };
            let Some(u) = units.get((ch as usize).wrapping_sub(1)) else {
                continue;
            };
            if u.is_empty() || moment_factor(u).is_some() {
                continue;
            }
            if divisor(Quantity::Force, u).is_some() {
                warnings.push(format!(
                    "ANALOG:UNITS gives channel {ch} (a moment of plate {}) the force unit `{u}`: read as N·mm",
                    plate + 1
                ));
                continue;
            }
            return Err((
                format!(
                    "a moment unit ({}) for channel {ch} (a moment of plate {})",
                    Quantity::Moment.known(),
                    plate + 1
                ),
                format!("`{u}`"),
            ));
        }
    }
    Ok(warnings)
}

/// Parses a C3D file with c3dio (called behind `catch_unwind`): the tests' oracle.
#[cfg(test)]
fn parse_with_c3dio(path: &Path, bytes: &[u8], options: C3dOptions) -> Result<C3dTrial> {
    let proc_type = processor(bytes).unwrap_or(0x54);
    let refuse =
        |found: String| IngestError::format(path, Location::File, "a readable C3D file", found);
    let c3d = match std::panic::catch_unwind(|| C3d::from_bytes(bytes).map_err(Box::new)) {
        Ok(Ok(c)) => c,
        Ok(Err(e)) => return Err(refuse(describe(&e))),
        Err(_) => return Err(refuse("data the C3D parser could not handle".into())),
    };
    let (markers, point_warnings) = match points(path, &c3d) {
        Some((m, w)) => (Some(m), w),
        None => (None, Vec::new()),
    };
    // c3dio 0.8 loses TYPE-4 calibration matrices (it appends them after a vector of `None`),
    // so CAL_MATRIX is read from the parameter section here.
    let cal = raw_parameter_f32(bytes, "FORCE_PLATFORM", "CAL_MATRIX");
    let grid = &c3d.analog.analog;
    let analog = if grid.rows() > 0 {
        Analog {
            channels: grid.cols(),
            values: (0..grid.rows())
                .flat_map(|r| (0..grid.cols()).map(move |c| grid.get(r, c).copied().unwrap_or(0.0)))
                .collect(),
        }
    } else {
        read_analog(bytes).unwrap_or_default()
    };
    let platforms: Vec<PlatformParams> = c3d
        .forces
        .force_platforms
        .iter()
        .map(|fp| PlatformParams {
            kind: match fp.plate_type {
                ForcePlatformType::Type1 => 1,
                ForcePlatformType::Type2 => 2,
                ForcePlatformType::Type3 => 3,
                ForcePlatformType::Type4 => 4,
            },
            channels: fp.channels.iter().map(|&c| c as u16).collect(),
            corners: fp.corners.map(|c| c.map(|x| x as f64)),
            origin: fp.origin.map(|x| x as f64),
        })
        .collect();
    let units: String = c3d.points.units.iter().collect();
    let plates = plates(
        path,
        &platforms,
        &PlateContext {
            analog: &analog,
            rate_hz: c3d.analog.rate as f64,
            point_factor: unit_factor(&units),
            samples_per_frame: c3d.analog.samples_per_channel_per_frame as usize,
            zero: c3d.forces.zero,
            units: &c3d.analog.units,
        },
        cal.as_ref(),
        options,
    )?;
    // The EVENT group from the parameter section (c3dio 0.8 reads EVENT:TIMES as zeros where
    // they are stored as a 2 × N array of minutes and seconds).
    let events = raw_events(bytes, proc_type);
    let analog_channels = c3d
        .analog
        .labels
        .iter()
        .enumerate()
        .map(|(i, l)| super::AnalogChannel {
            label: l.trim().trim_matches('\0').to_string(),
            unit: c3d
                .analog
                .units
                .get(i)
                .map(|u| u.trim().trim_matches('\0').to_string())
                .unwrap_or_default(),
            rate_hz: c3d.analog.rate as f64,
        })
        .collect();
    Ok(C3dTrial {
        markers,
        plates,
        events,
        analog: analog_channels,
        point_unit: c3d
            .points
            .units
            .iter()
            .collect::<String>()
            .trim()
            .trim_matches('\0')
            .to_string(),
        warnings: point_warnings,
    })
}

#[cfg(test)]
fn describe(e: &C3dParseError) -> String {
    match e {
        C3dParseError::InvalidParameterFormat(p) if p.parse::<i64>().is_ok() => {
            format!("an unknown FORCE_PLATFORM:TYPE {p} (supported: 1, 2, 3, 4)")
        }
        C3dParseError::MissingParameter(p) => format!("no parameter {p}"),
        C3dParseError::ParameterNotFound(g, p) => format!("no parameter {g}:{p}"),
        C3dParseError::RequiredParameterNotFound(p) => format!(
            "no required parameter {p} (ANALOG:UNITS and a well-formed CAL_MATRIX are needed)"
        ),
        other => format!("{other:?}"),
    }
}

/// The points as marker trajectories (invalid points, residual < 0, are gaps); duplicate labels
/// are kept apart as `LABEL#2`, … with a warning (c3dio's reading, for the oracle).
#[cfg(test)]
fn points(path: &Path, c: &C3d) -> Option<(MarkerData, Vec<String>)> {
    let grid = &c.points.points;
    let (frames, n) = (grid.rows(), grid.cols());
    if frames == 0 || n == 0 {
        return None;
    }
    let units: String = c.points.units.iter().collect();
    let k = unit_factor(&units);
    let mut positions_m: Vec<Vec<Option<Vec3>>> =
        (0..n).map(|_| Vec::with_capacity(frames)).collect();
    for f in 0..frames {
        for (m, track) in positions_m.iter_mut().enumerate() {
            let p = grid.get(f, m).copied().unwrap_or_default();
            let v = [
                p.point[0] as f64 * k,
                p.point[1] as f64 * k,
                p.point[2] as f64 * k,
            ];
            let valid = p.residual >= 0.0 && v != [0.0; 3] && v.iter().all(|x| x.is_finite());
            track.push(valid.then_some(v));
        }
    }
    let mut names: Vec<String> = c
        .points
        .labels
        .iter()
        .map(|l| l.trim().trim_matches('\0').to_string())
        .collect();
    names.resize(n, String::new());
    let mut warnings = Vec::new();
    dedup_labels(&mut names, &mut warnings);
    Some((
        MarkerData {
            path: path.to_path_buf(),
            rate_hz: c.points.frame_rate as f64,
            names,
            positions_m,
        },
        warnings,
    ))
}

/// How one platform's channels become force and moment (docs/method.md §3), per C3D TYPE.
enum Conversion {
    /// TYPE 1: Fx Fy Fz, CoP px py (point units) and the free moment Tz.
    Type1 {
        /// Point-unit → m factor of the CoP channels.
        length_m: f64,
        /// Unit → N·m factor of the Tz channel.
        moment_nm: f64,
    },
    /// TYPE 2: Fx Fy Fz Mx My Mz about the sensor origin.
    Type2 {
        /// Unit → N·m factor of the moment channels.
        moment_nm: f64,
    },
    /// TYPE 3: Kistler's eight channels; sensor offsets a, b (m).
    Type3 {
        /// Sensor offset a, m.
        a: f64,
        /// Sensor offset b, m.
        b: f64,
    },
    /// TYPE 4: `[F; M] = CAL_MATRIX · channels`, M in N·mm.
    Type4(Box<nalgebra::Matrix6<f64>>),
}

impl Conversion {
    /// Force (N) and moment about the sensor origin (N·m), plate frame, from one sample's
    /// zeroed channels.
    fn apply(&self, ch: &[f64]) -> (Vec3, Vec3) {
        match *self {
            Conversion::Type1 {
                length_m,
                moment_nm,
            } => {
                let f = [ch[0], ch[1], ch[2]];
                let (px, py) = (ch[3] * length_m, ch[4] * length_m);
                (f, [py * f[2], -px * f[2], ch[5] * moment_nm])
            }
            Conversion::Type2 { moment_nm: mf } => {
                ([ch[0], ch[1], ch[2]], [ch[3] * mf, ch[4] * mf, ch[5] * mf])
            }
            Conversion::Type3 { a, b } => {
                let f = [ch[0] + ch[1], ch[2] + ch[3], ch[4] + ch[5] + ch[6] + ch[7]];
                let m = [
                    b * (ch[4] + ch[5] - ch[6] - ch[7]),
                    a * (-ch[4] + ch[5] + ch[6] - ch[7]),
                    b * (ch[1] - ch[0]) + a * (ch[2] - ch[3]),
                ];
                (f, m)
            }
            Conversion::Type4(ref cal) => {
                let v = **cal * nalgebra::Vector6::from_column_slice(&ch[..6]);
                ([v[0], v[1], v[2]], [v[3] * 1e-3, v[4] * 1e-3, v[5] * 1e-3])
            }
        }
    }
}

/// A force platform's parameters, whichever parser read them.
#[derive(Debug, Clone)]
struct PlatformParams {
    /// FORCE_PLATFORM:TYPE (1–4).
    kind: i16,
    /// 1-based analog channels (6, or 8 for TYPE 3).
    channels: Vec<u16>,
    /// Corners in point units.
    corners: [[f64; 3]; 4],
    /// Sensor origin in point units.
    origin: [f64; 3],
}

/// What the plates need from the rest of the file.
struct PlateContext<'a> {
    /// Analog samples × channels, in physical units.
    analog: &'a Analog,
    /// Analog rate, Hz.
    rate_hz: f64,
    /// Point unit → m.
    point_factor: f64,
    /// Analog samples per point frame.
    samples_per_frame: usize,
    /// FORCE_PLATFORM:ZERO.
    zero: [u16; 2],
    /// ANALOG:UNITS.
    units: &'a [String],
}

/// The sensor origin of a TYPE-2 or TYPE-4 plate relative to its surface centre, plate frame.
/// Writers store FORCE_PLATFORM:ORIGIN in either direction (centre → sensor or sensor → centre);
/// the sensor lies below the surface, so a z component pointing out of the surface (negative on
/// a plate whose z points down, positive on one whose z points up) means the vector runs from
/// the sensor to the centre, and the whole vector is negated (docs/method.md §3; this agrees
/// with ezc3d on every reference file).
fn sensor_offset(o: Vec3, z_up: bool) -> Vec3 {
    let points_out = if z_up { o[2] > 0.0 } else { o[2] < 0.0 };
    if points_out {
        o.map(|x| -x)
    } else {
        o
    }
}

/// The 0-based analog columns of a platform's channels (6, or 8 for TYPE 3).
fn plate_columns(
    path: &Path,
    fp: &PlatformParams,
    n_ch: usize,
    plate: usize,
) -> Result<Vec<usize>> {
    let n_used = if fp.kind == 3 { 8 } else { 6 };
    if fp.channels.len() < n_used {
        return Err(IngestError::format(
            path,
            Location::Parameter(format!("FORCE_PLATFORM:CHANNEL (plate {plate})")),
            format!("{n_used} analog channel numbers"),
            format!("{}", fp.channels.len()),
        ));
    }
    fp.channels[..n_used]
        .iter()
        .map(|&ch| {
            if ch == 0 || ch as usize > n_ch {
                Err(IngestError::format(
                    path,
                    Location::Parameter(format!("FORCE_PLATFORM:CHANNEL (plate {plate})")),
                    format!("analog channel numbers 1..={n_ch}"),
                    format!("{ch}"),
                ))
            } else {
                Ok(ch as usize - 1)
            }
        })
        .collect()
}

/// Per-channel baseline from `FORCE_PLATFORM:ZERO` (1-based frame range) when subtracting is
/// asked for and the range is valid; zeros otherwise.
fn zero_baseline(
    analog: &Analog,
    cols: &[usize],
    zero: [u16; 2],
    samples_per_frame: usize,
    mode: C3dZero,
) -> Vec<f64> {
    let (z0, z1) = (zero[0] as usize, zero[1] as usize);
    if mode == C3dZero::Subtract
        && z0 >= 1
        && z1 >= z0
        && z1 * samples_per_frame <= analog.samples()
    {
        let (a, b) = ((z0 - 1) * samples_per_frame, z1 * samples_per_frame);
        cols.iter()
            .map(|&col| (a..b).map(|s| analog.row(s)[col]).sum::<f64>() / (b - a) as f64)
            .collect()
    } else {
        vec![0.0; cols.len()]
    }
}

/// The `k4`-th TYPE-4 calibration matrix of `CAL_MATRIX(6, 6, n)`: element (row r, channel c)
/// of matrix k at r + 6c + 36k in file order.
fn cal_matrix(
    path: &Path,
    raw_cal: Option<&(Vec<usize>, Vec<f32>)>,
    k4: usize,
    plate: usize,
) -> Result<nalgebra::Matrix6<f64>> {
    match raw_cal {
        Some((dims, data))
            if dims.len() >= 2 && dims[0] == 6 && dims[1] == 6 && data.len() >= 36 * (k4 + 1) =>
        {
            Ok(nalgebra::Matrix6::from_fn(|r, c| {
                data[36 * k4 + r + 6 * c] as f64
            }))
        }
        other => Err(IngestError::format(
            path,
            Location::Parameter(format!("FORCE_PLATFORM:CAL_MATRIX (plate {plate})")),
            format!("a 6×6 calibration matrix for TYPE-4 plate {}", k4 + 1),
            match other {
                Some((dims, data)) => format!("dimensions {dims:?} with {} values", data.len()),
                None => "no CAL_MATRIX parameter".into(),
            },
        )),
    }
}

/// The force platforms of a C3D file: geometry from corners and origin, force and moment per
/// analog sample by the platform's TYPE ([`Conversion`]).
fn plates(
    path: &Path,
    platforms: &[PlatformParams],
    ctx: &PlateContext,
    raw_cal: Option<&(Vec<usize>, Vec<f32>)>,
    options: C3dOptions,
) -> Result<Vec<ForcePlate>> {
    let analog = ctx.analog;
    let (samples, n_ch) = (analog.samples(), analog.channels);
    let rate = ctx.rate_hz;
    let k = ctx.point_factor;
    let spf = ctx.samples_per_frame.max(1);
    let mut out = Vec::new();
    let mut type4_seen = 0;
    for (i, fp) in platforms.iter().enumerate() {
        let cols = plate_columns(path, fp, n_ch, i + 1)?;
        if samples == 0 || !(rate > 0.0) {
            return Err(IngestError::format(
                path,
                Location::Parameter("ANALOG:RATE".into()),
                "analog samples at a positive rate",
                format!("{samples} samples at {rate} Hz"),
            ));
        }
        let base = zero_baseline(analog, &cols, ctx.zero, spf, options.zero);
        let corners_m: [Vec3; 4] = fp.corners.map(|p| p.map(|x| x * k));
        let o = fp.origin.map(|x| x * k);
        let z_up = PlateGeometry::with_offset(corners_m, [0.0; 3]).z_up();
        // The moment channels' unit (N·mm where ANALOG:UNITS says nothing), or a refusal.
        let moment_of = |col: usize| {
            let u = ctx.units.get(col).map(|s| s.as_str()).unwrap_or("Nmm");
            let u = if u
                .trim_matches(|c: char| c == '\0' || c.is_whitespace())
                .is_empty()
            {
                "Nmm"
            } else {
                u
            };
            // A force unit on a moment channel (warned by [`check_moment_units`]) is read as
            // N·mm; every other unknown unit was refused there.
            moment_factor(u).unwrap_or(0.001)
        };
        let (offset, kind, conversion) = match fp.kind {
            1 => (
                [0.0; 3],
                "C3D TYPE-1",
                Conversion::Type1 {
                    length_m: k,
                    moment_nm: moment_of(cols[5]),
                },
            ),
            2 => (
                sensor_offset(o, z_up),
                "C3D TYPE-2",
                Conversion::Type2 {
                    moment_nm: moment_of(cols[3]),
                },
            ),
            3 => {
                // Kistler's a, b and az0 are one vector whose az0 is negative as Kistler defines
                // it; stored positive, all three are reversed (as ezc3d does). BioWare stores
                // az0 > 0 on z-up plates, and keeping a and b there mirrors every CoP through
                // the plate centre (tests/c3d_reference.rs settles it by a real drop jump).
                let s = if o[2] > 0.0 { o.map(|x| -x) } else { o };
                (
                    [0.0, 0.0, s[2]],
                    "C3D TYPE-3 (Kistler 8-channel)",
                    Conversion::Type3 { a: s[0], b: s[1] },
                )
            }
            4 => {
                type4_seen += 1;
                (
                    sensor_offset(o, z_up),
                    "C3D TYPE-4",
                    Conversion::Type4(Box::new(cal_matrix(path, raw_cal, type4_seen - 1, i + 1)?)),
                )
            }
            other => {
                return Err(IngestError::format(
                    path,
                    Location::Parameter(format!("FORCE_PLATFORM:TYPE (plate {})", i + 1)),
                    "a plate TYPE 1, 2, 3 or 4",
                    format!("TYPE {other}"),
                ))
            }
        };
        let geometry = PlateGeometry::with_offset(corners_m, offset);
        let mut force_n = Vec::with_capacity(samples);
        let mut moment_nm = Vec::with_capacity(samples);
        let mut ch = [0.0; 8];
        for s in 0..samples {
            let row = analog.row(s);
            for ((c, &col), b) in ch.iter_mut().zip(&cols).zip(&base) {
                *c = row[col] - b;
            }
            let (f, m) = conversion.apply(&ch[..cols.len()]);
            if f.iter().chain(m.iter()).any(|x| !x.is_finite()) {
                return Err(IngestError::format(
                    path,
                    Location::Sample(s),
                    "finite force and moment values",
                    format!("{f:?} {m:?} on plate {}", i + 1),
                ));
            }
            force_n.push(f);
            moment_nm.push(m);
        }
        out.push(ForcePlate {
            name: format!("C3D plate {}", i + 1),
            kind: kind.into(),
            rate_hz: rate,
            geometry,
            force_n,
            moment_nm,
            exported_cop_m: None,
        });
    }
    Ok(out)
}

/// One parameter as stored: type (−1 char, 1 byte, 2 int16, 4 float), dimensions, raw bytes.
struct RawParameter {
    ty: i8,
    dims: Vec<usize>,
    data: Vec<u8>,
}

/// The counts of a C3D file's parameter section that size what a reader allocates, each
/// checked ([`RawParameter::count`]) and bounded by the header: `POINT:USED` (at most 65 535),
/// `ANALOG:USED` (at most the header's analog values per frame, since every channel stores at
/// least one sample a frame), `FORCE_PLATFORM:USED` (at most 64, and at most one per analog
/// channel) and `EVENT:USED`.
struct Counts {
    /// Force plates declared.
    plates: usize,
    /// Analog channels declared.
    analog: usize,
}

/// Most force plates a file may declare.
const MAX_PLATES: u64 = 64;

impl Counts {
    /// The checked counts; errors are (parameter, expected, found).
    fn of(bytes: &[u8], proc: u8) -> std::result::Result<Counts, (String, String, String)> {
        let header_analog = u64::from(i16_le_or_be(&bytes[4..6], proc) as u16);
        let count = |group: &str, name: &str, max: u64, why: &str| {
            let Some(p) = raw_parameter(bytes, group, name) else {
                return Ok(0);
            };
            let found = p.count(proc).map_err(|found| {
                (
                    format!("{group}:{name}"),
                    format!("a count from 0 to {max} ({why})"),
                    found,
                )
            })?;
            if found > max {
                return Err((
                    format!("{group}:{name}"),
                    format!("a count from 0 to {max} ({why})"),
                    found.to_string(),
                ));
            }
            Ok(found)
        };
        count("POINT", "USED", u64::from(u16::MAX), "points")?;
        count("EVENT", "USED", u64::from(u16::MAX), "events")?;
        let analog = count(
            "ANALOG",
            "USED",
            if header_analog > 0 {
                header_analog
            } else {
                u64::from(u16::MAX)
            },
            "channels; the header stores this many analog values per frame",
        )?;
        let plates = count(
            "FORCE_PLATFORM",
            "USED",
            MAX_PLATES.min(analog.max(if header_analog == 0 { MAX_PLATES } else { 0 })),
            "plates; each needs analog channels of its own",
        )?;
        Ok(Counts {
            plates: plates as usize,
            analog: analog as usize,
        })
    }
}

/// The words a reader holds for the file ([`crate::budget`]), and what they are: every frame
/// the data section can hold, each with its points ([`WORDS_PER_MARKER_SAMPLE`] words each) and
/// either its plates' samples ([`WORDS_PER_PLATE_SAMPLE`] each, ours) or its analog values
/// (one each, c3dio's grid), whichever is more.
fn held_words(bytes: &[u8], proc: u8, counts: &Counts) -> (u64, String) {
    use crate::budget::{WORDS_PER_MARKER_SAMPLE, WORDS_PER_PLATE_SAMPLE};
    let frames = stated_span(bytes, proc)
        .map(|(_, n, _)| n)
        .into_iter()
        .chain(frames_held(bytes, proc))
        .max()
        .unwrap_or(0) as u64;
    let points = points_per_frame(bytes, proc) as u64;
    let analog = analog_per_frame(bytes, proc).0 as u64;
    let samples_per_frame = analog / counts.analog.max(1) as u64;
    let plate_words = (counts.plates as u64)
        .saturating_mul(WORDS_PER_PLATE_SAMPLE)
        .saturating_mul(samples_per_frame);
    let per_frame = points
        .saturating_mul(WORDS_PER_MARKER_SAMPLE)
        .saturating_add(plate_words.max(analog));
    (
        frames.saturating_mul(per_frame),
        format!(
            "{frames} frames of {points} points, {analog} analog values and {} plates",
            counts.plates
        ),
    )
}

/// The frames a reader reads: [`stated_span`], but only as many whole frames as the data
/// section holds (only a description reads a file cut short: an analysis refused it in
/// [`check_data_size`]), with a warning when that is fewer.
fn frame_span(bytes: &[u8], proc: u8) -> Option<(usize, usize, Option<String>)> {
    let (first, frames, warning) = stated_span(bytes, proc)?;
    match frames_held(bytes, proc).filter(|&h| h < frames) {
        Some(held) => Some((
            first,
            held,
            Some(format!(
                "{held} of the {frames} frames the header promises are in the file: {held} read"
            )),
        )),
        None => Some((first, frames, warning)),
    }
}

/// The frames the file says it holds, from the header's first and last frame; where the
/// header's 16-bit last frame disagrees with `POINT:FRAMES` (long recordings store the true
/// count there), the count the data section holds in full, with a warning naming both.
/// `None` when the header has no frames.
fn stated_span(bytes: &[u8], proc: u8) -> Option<(usize, usize, Option<String>)> {
    let word = |i: usize| header_word(bytes, proc, i);
    let (first, last) = (word(3)?, word(4)?);
    if last < first {
        return None;
    }
    let header = last - first + 1;
    let Some(stated) = raw_parameter(bytes, "POINT", "FRAMES")
        .and_then(|p| p.count(proc).ok())
        .map(|n| n as usize)
        .filter(|&n| n != header && n > 0)
    else {
        return Some((first, header, None));
    };
    let held = frames_held(bytes, proc)?;
    if stated > header && stated <= held {
        return Some((first, stated, Some(format!(
            "the header's frames {first}–{last} ({header}) disagree with POINT:FRAMES ({stated}); the data section holds {stated}: {stated} frames read"
        ))));
    }
    Some((first, header, Some(format!(
        "POINT:FRAMES says {stated} frames, the header {header} (frames {first}–{last}): {header} read"
    ))))
}

/// Analog values stored per point frame: the header's word 3 (channels × samples per frame),
/// unless it counts the channels only (The MotionMonitor writes 16 for 16 channels at 7 samples
/// a frame) and the data section holds `ANALOG:USED` × (`ANALOG:RATE` / `POINT:RATE`) values a
/// frame to its last byte: then that, with a warning naming both.
fn analog_per_frame(bytes: &[u8], proc: u8) -> (usize, Option<String>) {
    let word = |i: usize| header_word(bytes, proc, i);
    let header = word(2).unwrap_or(0);
    let fallback = (header, None);
    let number = |g: &str, n: &str| raw_parameter(bytes, g, n).and_then(|p| p.number(proc));
    let used = raw_parameter(bytes, "ANALOG", "USED").and_then(|p| p.count(proc).ok());
    let (Some(used), Some(analog_rate), Some(point_rate)) =
        (used, number("ANALOG", "RATE"), number("POINT", "RATE"))
    else {
        return fallback;
    };
    let ratio = analog_rate / point_rate;
    // Samples per channel per frame, a 16-bit count in the header's own word 10.
    if !(ratio >= 1.0 && ratio <= f64::from(u16::MAX) && (ratio - ratio.round()).abs() < 1e-6) {
        return fallback;
    }
    let Some(stated) = (used as usize).checked_mul(ratio.round() as usize) else {
        return fallback;
    };
    if stated <= header || header != used as usize {
        return fallback;
    }
    let (Some(first), Some(last), Some(block)) = (word(3), word(4), word(8)) else {
        return fallback;
    };
    let frames = (last + 1).saturating_sub(first);
    let start = block.saturating_sub(1) * 512;
    let needed = frames.checked_mul(frame_bytes(bytes, proc, stated));
    if frames == 0 || bytes.len() < start || needed.is_none_or(|n| bytes.len() - start < n) {
        return fallback;
    }
    (
        stated,
        Some(format!(
            "the header stores {header} analog values per frame, ANALOG:USED ({used}) × ANALOG:RATE / POINT:RATE ({}) say {stated}, and the data section holds {stated}: {stated} read",
            ratio.round()
        )),
    )
}

/// Points stored per frame: the header's count, or `POINT:USED` where that is larger (ezc3d
/// reads such files with POINT:USED's stride, and [`check_data_size`] sizes the data by it).
fn points_per_frame(bytes: &[u8], proc: u8) -> usize {
    let header = header_word(bytes, proc, 1).unwrap_or(0);
    let used = raw_parameter(bytes, "POINT", "USED")
        .and_then(|p| p.count(proc).ok())
        .map_or(0, |n| n as usize);
    header.max(used)
}

/// Word `i` (0-based, 16-bit, unsigned) of the header block.
fn header_word(bytes: &[u8], proc: u8, i: usize) -> Option<usize> {
    Some(usize::from(
        i16_le_or_be(bytes.get(2 * i..2 * i + 2)?, proc) as u16,
    ))
}

/// Bytes per stored value: 4 for float files (a negative scale in the header), else 2.
fn value_bytes(bytes: &[u8], proc: u8) -> usize {
    if bytes.get(12..16).is_some_and(|b| f32_of(b, proc) < 0.0) {
        4
    } else {
        2
    }
}

/// Bytes of one frame holding [`points_per_frame`] points and `analog` analog values
/// (saturating: a count too large for memory gives a frame no file holds).
fn frame_bytes(bytes: &[u8], proc: u8, analog: usize) -> usize {
    points_per_frame(bytes, proc)
        .saturating_mul(4)
        .saturating_add(analog)
        .saturating_mul(value_bytes(bytes, proc))
}

/// Whole frames the data section holds (from the header's sizes and the file's length).
fn frames_held(bytes: &[u8], proc: u8) -> Option<usize> {
    let start = header_word(bytes, proc, 8)?.checked_sub(1)? * 512;
    bytes.len().checked_sub(start)?.checked_div(frame_bytes(
        bytes,
        proc,
        analog_per_frame(bytes, proc).0,
    ))
}

/// Checks what the header promises (frames × (points × 4 + analog values) × 2 or 4 bytes from
/// the data block on) against the file's length, before any parser allocates for it: a lying
/// header cannot claim gigabytes, and a truncated file is refused instead of read as a shorter
/// trial. The point count of `POINT:USED` is checked the same way when it is larger.
/// Errors are (expected, found).
fn check_data_size(bytes: &[u8], proc_type: u8) -> std::result::Result<(), (String, String)> {
    let data_block = header_word(bytes, proc_type, 8).unwrap_or(0);
    let Some((_, frames, _)) = stated_span(bytes, proc_type).filter(|_| data_block > 0) else {
        // No frames in the header (some writers keep the count in parameters only).
        return Ok(());
    };
    let (points, analog_per_frame) = (
        points_per_frame(bytes, proc_type),
        analog_per_frame(bytes, proc_type).0,
    );
    let value_bytes = value_bytes(bytes, proc_type);
    let needed = frames as u64 * frame_bytes(bytes, proc_type, analog_per_frame) as u64;
    let start = (data_block as u64 - 1) * 512;
    let available = (bytes.len() as u64).saturating_sub(start);
    if needed > available {
        return Err((
            format!(
                "{needed} bytes of data from block {data_block}, as the header promises ({frames} frames of {points} points and {analog_per_frame} analog values, {value_bytes}-byte values)"
            ),
            format!("{available} bytes: the file is truncated or its header is wrong"),
        ));
    }
    Ok(())
}

/// Analog data in physical units, sample-major: channel `c` of sample `s` at `s · channels + c`.
#[derive(Debug, Default)]
struct Analog {
    /// Channels per sample.
    channels: usize,
    /// The values, sample by sample.
    values: Vec<f64>,
}

impl Analog {
    /// Number of samples.
    fn samples(&self) -> usize {
        self.values.len().checked_div(self.channels).unwrap_or(0)
    }
    /// The channels of sample `s`.
    fn row(&self, s: usize) -> &[f64] {
        &self.values[s * self.channels..(s + 1) * self.channels]
    }
}

/// Reads a C3D file from its parameter section and data blocks alone (the header's pointers,
/// not block 2, locate both), reading the values in place.
fn parse_raw(path: &Path, bytes: &[u8], proc: u8, options: C3dOptions) -> Result<C3dTrial> {
    let refuse =
        |found: String| IngestError::format(path, Location::File, "a readable C3D file", found);
    let word = |w: usize| -> Option<u16> {
        Some(i16_le_or_be(bytes.get(2 * (w - 1)..2 * w)?, proc) as u16)
    };
    let num = |g: &str, n: &str| raw_parameter(bytes, g, n).and_then(|p| p.number(proc));
    let strings = |g: &str, n: &str| {
        raw_parameter(bytes, g, n)
            .map(|p| p.strings())
            .unwrap_or_default()
    };
    let header_rate = bytes.get(20..24).map(|b| f32_of(b, proc) as f64);
    let frame_rate = num("POINT", "RATE")
        .or(header_rate)
        .filter(|r| *r > 0.0)
        .ok_or_else(|| refuse("no POINT:RATE or header frame rate".into()))?;
    let mut warnings = Vec::new();
    let (markers, point_unit) = raw_points(path, bytes, proc, frame_rate, &mut warnings);
    let analog = read_analog(bytes).unwrap_or_default();
    let (analog_per_frame, analog_note) = analog_per_frame(bytes, proc);
    warnings.extend(analog_note);
    // Channels from ANALOG:USED, else from the header (analog words per frame ÷ samples per
    // channel per frame, word 10).
    let header_spf = word(10).unwrap_or(0) as usize;
    let count = |g: &str, n: &str| {
        raw_parameter(bytes, g, n)
            .and_then(|p| p.count(proc).ok())
            .map(|n| n as usize)
    };
    let used = match count("ANALOG", "USED") {
        Some(n) if n >= 1 => n,
        _ => analog_per_frame.checked_div(header_spf).unwrap_or(0),
    };
    let spf = analog_per_frame.checked_div(used).unwrap_or(0);
    let analog_rate = match num("ANALOG", "RATE") {
        Some(r) if r > 0.0 => r,
        _ => {
            if used > 0 {
                warnings.push(format!(
                    "no ANALOG:RATE: {} Hz from the header's {spf} analog samples per frame",
                    frame_rate * spf as f64
                ));
            }
            frame_rate * spf as f64
        }
    };
    let labels = strings("ANALOG", "LABELS");
    let units = strings("ANALOG", "UNITS");
    let analog_channels = (0..used)
        .map(|i| super::AnalogChannel {
            label: labels
                .get(i)
                .cloned()
                .unwrap_or_else(|| format!("A{}", i + 1)),
            unit: units.get(i).cloned().unwrap_or_default(),
            rate_hz: analog_rate,
        })
        .collect();
    let n_plates = count("FORCE_PLATFORM", "USED").unwrap_or(0);
    let ints = |n: &str| {
        raw_parameter(bytes, "FORCE_PLATFORM", n)
            .and_then(|p| p.ints(proc))
            .unwrap_or_default()
    };
    let floats = |n: &str| {
        raw_parameter(bytes, "FORCE_PLATFORM", n)
            .and_then(|p| p.floats(proc))
            .unwrap_or_default()
    };
    let (types, channels, corners, origins) = (
        ints("TYPE"),
        ints("CHANNEL"),
        floats("CORNERS"),
        floats("ORIGIN"),
    );
    let per_plate = raw_parameter(bytes, "FORCE_PLATFORM", "CHANNEL")
        .and_then(|p| p.dims.first().copied())
        .unwrap_or(6)
        .max(1);
    let platforms: Vec<PlatformParams> = (0..n_plates)
        .map(|i| PlatformParams {
            kind: types.get(i).copied().unwrap_or(0),
            channels: channels
                .iter()
                .skip(i * per_plate)
                .take(per_plate)
                .map(|&c| c.max(0) as u16)
                .collect(),
            corners: std::array::from_fn(|q| {
                std::array::from_fn(|a| {
                    corners.get(12 * i + 3 * q + a).copied().unwrap_or(0.0) as f64
                })
            }),
            origin: std::array::from_fn(|a| origins.get(3 * i + a).copied().unwrap_or(0.0) as f64),
        })
        .collect();
    let zero = ints("ZERO");
    let zero = [
        zero.first().copied().unwrap_or(0).max(0) as u16,
        zero.get(1).copied().unwrap_or(0).max(0) as u16,
    ];
    let cal = raw_parameter_f32(bytes, "FORCE_PLATFORM", "CAL_MATRIX");
    let plates = if platforms.is_empty() {
        Vec::new()
    } else {
        plates(
            path,
            &platforms,
            &PlateContext {
                analog: &analog,
                rate_hz: analog_rate,
                point_factor: unit_factor(&point_unit),
                samples_per_frame: spf,
                zero,
                units: &units,
            },
            cal.as_ref(),
            options,
        )?
    };
    if markers.is_none() && plates.is_empty() {
        return Err(refuse(
            "neither points nor force plates that could be read".into(),
        ));
    }
    Ok(C3dTrial {
        markers,
        plates,
        events: raw_events(bytes, proc),
        analog: analog_channels,
        point_unit,
        warnings,
    })
}

/// The points of a C3D file from its data blocks: int16 × POINT:SCALE or float32 values, the
/// fourth word of each point negative where the point is invalid (a gap). A missing POINT:UNITS
/// is inferred from the magnitude of the values, with a warning; duplicate labels are kept apart.
fn raw_points(
    path: &Path,
    bytes: &[u8],
    proc: u8,
    rate_hz: f64,
    warnings: &mut Vec<String>,
) -> (Option<MarkerData>, String) {
    let word = |w: usize| -> Option<u16> {
        Some(i16_le_or_be(bytes.get(2 * (w - 1)..2 * w)?, proc) as u16)
    };
    let used = raw_parameter(bytes, "POINT", "USED")
        .and_then(|p| p.count(proc).ok())
        .map(|n| n as usize);
    let header_points = word(2).unwrap_or(0) as usize;
    // A frame stores max(header, POINT:USED) points ([`points_per_frame`]; the data section
    // was checked to hold them).
    let stride_points = points_per_frame(bytes, proc);
    let n_points = used.unwrap_or(stride_points).min(stride_points);
    if used.is_some_and(|u| u > header_points) {
        warnings.push(format!(
            "POINT:USED {} exceeds the header's {header_points} points per frame: {stride_points} read per frame, as ezc3d does",
            used.unwrap_or(0)
        ));
    }
    let analog_per_frame = analog_per_frame(bytes, proc).0;
    let data_start = word(9).unwrap_or(0) as usize;
    let scale = bytes
        .get(12..16)
        .map(|b| f32_of(b, proc) as f64)
        .unwrap_or(1.0);
    let Some((_, frames, disagreement)) = frame_span(bytes, proc) else {
        return (None, String::new());
    };
    warnings.extend(disagreement);
    if n_points == 0 || data_start == 0 {
        return (None, String::new());
    }
    let size = if scale < 0.0 { 4 } else { 2 };
    let frame_bytes = (stride_points * 4 + analog_per_frame) * size;
    let point_bytes = n_points * 4 * size;
    let stored = raw_parameter(bytes, "POINT", "UNITS")
        .map(|p| p.strings())
        .and_then(|v| v.into_iter().next())
        .unwrap_or_default();
    // Values as c3dio reads them: float32 as stored, int16 times the scale in float32. A point
    // is a gap where its fourth word (camera mask and residual) is negative.
    let scale_f32 = scale.abs() as f32;
    // Without POINT:UNITS the unit is inferred from the values after the loop.
    let stored_k = if stored.is_empty() {
        1.0
    } else {
        unit_factor(&stored)
    };
    let point = |q: &[u8]| -> ([f64; 3], bool) {
        if size == 4 {
            let v = |i: usize| f32_of(&q[4 * i..4 * i + 4], proc);
            ([v(0) as f64, v(1) as f64, v(2) as f64], v(3) >= 0.0)
        } else {
            let v = |i: usize| i16_le_or_be(&q[2 * i..2 * i + 2], proc);
            let xyz = |i: usize| (v(i) as f32 * scale_f32) as f64;
            ([xyz(0), xyz(1), xyz(2)], v(3) >= 0)
        }
    };
    // The header's frame count is checked against the file's length before this is called
    // (`check_data_size`), and a frame beyond the end is a gap, so neither sizes memory.
    let capacity = frames.min(bytes.len() / frame_bytes.max(1) + 1);
    // (`vec![v; n]` would clone the first track without its capacity.)
    let mut raw: Vec<Vec<Option<[f64; 3]>>> = (0..n_points)
        .map(|_| Vec::with_capacity(capacity))
        .collect();
    let mut all_values = Vec::new();
    let at = FrameLayout {
        first: (data_start - 1) * 512,
        frames,
        frame_bytes,
        block: point_bytes,
        size,
    };
    // The common case (float32 in Intel order, POINT:UNITS stored) gets a decoder of its own:
    // the same values as the general one, which decodes each word through the processor type
    // and keeps values for the unit's inference (what it saves: BENCHMARKS.md).
    if size == 4 && proc != 0x55 && proc != 0x56 && !stored.is_empty() {
        push_points(&mut raw, bytes, &at, stored_k, |q| {
            let w =
                |i: usize| f32::from_le_bytes([q[4 * i], q[4 * i + 1], q[4 * i + 2], q[4 * i + 3]]);
            ([w(0) as f64, w(1) as f64, w(2) as f64], w(3) >= 0.0)
        });
    } else {
        push_points(&mut raw, bytes, &at, stored_k, |q| {
            let (v, fourth_ok) = point(q);
            if stored.is_empty() && all_values.len() < 100_000 {
                all_values.extend(v.map(f64::abs));
            }
            (v, fourth_ok)
        });
    }
    let inferred = stored.is_empty();
    let unit = if inferred {
        let typical = base::numeric::median(&all_values).unwrap_or(0.0);
        let guess = if typical > 20.0 { "mm" } else { "m" };
        warnings.push(format!(
            "no POINT:UNITS: the points' typical magnitude {typical:.3} reads as {guess}"
        ));
        guess.to_string()
    } else {
        stored
    };
    let k = unit_factor(&unit);
    let mut positions_m = raw;
    if inferred && k != 1.0 {
        for v in positions_m.iter_mut().flatten().flatten() {
            *v = v.map(|x| x * k);
        }
    }
    let mut names = raw_parameter(bytes, "POINT", "LABELS")
        .map(|p| p.strings())
        .unwrap_or_default();
    names.resize(n_points, String::new());
    for (i, n) in names.iter_mut().enumerate() {
        if n.is_empty() {
            *n = format!("P{}", i + 1);
        }
    }
    dedup_labels(&mut names, warnings);
    (
        Some(MarkerData {
            path: path.to_path_buf(),
            rate_hz,
            names,
            positions_m,
        }),
        unit,
    )
}

/// Pushes each frame's points (four values each, as `at` lays them out) to their tracks, in
/// metres (× `to_m`): `point` decodes a point's coordinates and whether its fourth word allows
/// it; a point also invalid when at the origin or not finite is a gap, and so is every point of
/// a frame beyond the end of the file.
fn push_points(
    raw: &mut [Vec<Option<[f64; 3]>>],
    bytes: &[u8],
    at: &FrameLayout,
    to_m: f64,
    mut point: impl FnMut(&[u8]) -> ([f64; 3], bool),
) {
    for f in 0..at.frames {
        let base = at.first + f * at.frame_bytes;
        let Some(frame) = bytes.get(base..base + at.block) else {
            raw.iter_mut().for_each(|t| t.push(None));
            continue;
        };
        for (q, track) in frame.chunks_exact(4 * at.size).zip(raw.iter_mut()) {
            let (v, fourth_ok) = point(q);
            let valid = fourth_ok && v != [0.0; 3] && v.iter().all(|x| x.is_finite());
            // In metres at once when the unit is stored (one pass over the data, not two).
            track.push(valid.then(|| v.map(|x| x * to_m)));
        }
    }
}

/// Keeps duplicate point labels apart: the second `X` becomes `X#2`, the third `X#3`, …, with
/// a warning each.
fn dedup_labels(names: &mut [String], warnings: &mut Vec<String>) {
    let mut seen: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    let taken: std::collections::HashSet<String> = names.iter().cloned().collect();
    for (i, name) in names.iter_mut().enumerate() {
        if name.is_empty() {
            continue;
        }
        let count = seen.entry(name.clone()).or_insert(0);
        *count += 1;
        if *count > 1 {
            let base = name.clone();
            let mut k = *count;
            while taken.contains(&format!("{base}#{k}")) {
                k += 1;
            }
            *name = format!("{base}#{k}");
            warnings.push(format!(
                "point label `{base}` appears more than once: point {} kept as `{name}`",
                i + 1
            ));
        }
    }
}

/// The C3D EVENT group: labels, contexts and times (minutes, seconds), in time order.
fn raw_events(bytes: &[u8], proc: u8) -> Vec<super::Event> {
    let Some(times) = raw_parameter(bytes, "EVENT", "TIMES").and_then(|p| p.floats(proc)) else {
        return Vec::new();
    };
    let labels = raw_parameter(bytes, "EVENT", "LABELS")
        .map(|p| p.strings())
        .unwrap_or_default();
    let contexts = raw_parameter(bytes, "EVENT", "CONTEXTS")
        .map(|p| p.strings())
        .unwrap_or_default();
    let used = raw_parameter(bytes, "EVENT", "USED")
        .and_then(|p| p.number(proc))
        .map_or(times.len() / 2, |n| n.max(0.0) as usize)
        .min(times.len() / 2);
    let mut events: Vec<super::Event> = (0..used)
        .map(|i| super::Event {
            label: labels.get(i).cloned().unwrap_or_default(),
            context: contexts.get(i).cloned().unwrap_or_default(),
            time_s: 60.0 * times[2 * i] as f64 + times[2 * i + 1] as f64,
        })
        .filter(|e| e.time_s.is_finite())
        .collect();
    events.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    events
}

/// The processor type byte (0x54 Intel, 0x55 DEC, 0x56 MIPS) of a C3D file.
fn processor(bytes: &[u8]) -> Option<u8> {
    let block = *bytes.first()? as usize;
    bytes.get(block.checked_sub(1)? * 512 + 3).copied()
}

fn i16_le_or_be(b: &[u8], proc_type: u8) -> i16 {
    if proc_type == 0x56 {
        i16::from_be_bytes([b[0], b[1]])
    } else {
        i16::from_le_bytes([b[0], b[1]])
    }
}

fn f32_of(b: &[u8], proc_type: u8) -> f32 {
    match proc_type {
        0x56 => f32::from_be_bytes([b[0], b[1], b[2], b[3]]),
        // DEC F-float: swap the 16-bit words; the exponent bias is 2 higher than IEEE's.
        0x55 => f32::from_le_bytes([b[2], b[3], b[0], b[1]]) / 4.0,
        _ => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
    }
}

impl RawParameter {
    /// A character parameter (type −1, dimensions [length, count]) as trimmed strings.
    fn strings(&self) -> Vec<String> {
        if self.ty != -1 {
            return Vec::new();
        }
        let len = self.dims.first().copied().unwrap_or(self.data.len()).max(1);
        self.data
            .chunks(len)
            .map(|c| {
                String::from_utf8_lossy(c)
                    .trim_matches(|ch: char| ch == '\0' || ch.is_whitespace())
                    .to_string()
            })
            .collect()
    }
    fn floats(&self, proc_type: u8) -> Option<Vec<f32>> {
        (self.ty == 4).then(|| {
            self.data
                .chunks_exact(4)
                .map(|b| f32_of(b, proc_type))
                .collect()
        })
    }
    fn ints(&self, proc_type: u8) -> Option<Vec<i16>> {
        match self.ty {
            2 => Some(
                self.data
                    .chunks_exact(2)
                    .map(|b| i16_le_or_be(b, proc_type))
                    .collect(),
            ),
            1 => Some(self.data.iter().map(|&b| b as i8 as i16).collect()),
            _ => None,
        }
    }
    /// A count: an integer stored as int8 or int16 (read unsigned, as C3D counts above
    /// 32 767 are) or as a float that is a whole, finite, non-negative number; what was found
    /// otherwise.
    fn count(&self, proc_type: u8) -> std::result::Result<u64, String> {
        match self.ty {
            1 => self.data.first().map(|&b| u64::from(b)),
            2 => self
                .data
                .get(..2)
                .map(|b| u64::from(i16_le_or_be(b, proc_type) as u16)),
            4 => match self.floats(proc_type).and_then(|v| v.first().copied()) {
                Some(x) if x.is_finite() && x >= 0.0 && x.fract() == 0.0 && x < 4.0e9 => {
                    Some(x as u64)
                }
                Some(x) => return Err(format!("{x} (stored as a float)")),
                None => None,
            },
            t => return Err(format!("a parameter of type {t}")),
        }
        .ok_or_else(|| "no value".to_string())
    }
    fn number(&self, proc_type: u8) -> Option<f64> {
        self.floats(proc_type)
            .and_then(|v| v.first().map(|&x| x as f64))
            .or_else(|| {
                self.ints(proc_type)
                    .and_then(|v| v.first().map(|&x| x as f64))
            })
    }
}

/// Finds `GROUP:NAME` in the parameter section of a C3D file.
fn raw_parameter(bytes: &[u8], group: &str, name: &str) -> Option<RawParameter> {
    let block = *bytes.first()? as usize;
    let start = block.checked_sub(1)? * 512;
    let proc_type = *bytes.get(start + 3)?;
    let mut pos = start + 4;
    let mut wanted_group: Option<i8> = None;
    let mut params: Vec<(i8, String, usize)> = Vec::new();
    while pos + 2 <= bytes.len() {
        let len = (bytes[pos] as i8).unsigned_abs() as usize;
        let id = bytes[pos + 1] as i8;
        if len == 0 {
            break;
        }
        let rec_name = String::from_utf8_lossy(bytes.get(pos + 2..pos + 2 + len)?).to_uppercase();
        let off_pos = pos + 2 + len;
        let next = i16_le_or_be(bytes.get(off_pos..off_pos + 2)?, proc_type);
        if id < 0 {
            if rec_name == group {
                wanted_group = Some(-id);
            }
        } else {
            params.push((id, rec_name, off_pos + 2));
        }
        if next <= 0 {
            break;
        }
        pos = off_pos + next as usize;
    }
    let gid = wanted_group?;
    let (_, _, p) = params
        .into_iter()
        .find(|(id, n, _)| *id == gid && n == name)?;
    let ty = *bytes.get(p)? as i8;
    let ndims = *bytes.get(p + 1)? as usize;
    let dims: Vec<usize> = bytes
        .get(p + 2..p + 2 + ndims)?
        .iter()
        .map(|&d| d as usize)
        .collect();
    let count = element_count(&bytes[p + 2..p + 2 + ndims], bytes.len())?.max(1);
    let first = p + 2 + ndims;
    let data = bytes
        .get(first..first + count * (ty.unsigned_abs() as usize))?
        .to_vec();
    Some(RawParameter { ty, dims, data })
}

/// The number of elements of a parameter with these dimensions (one byte each), `None` when
/// it exceeds `limit` (which also keeps the product from overflowing).
fn element_count(dims: &[u8], limit: usize) -> Option<usize> {
    dims.iter().try_fold(1usize, |n, &d| {
        n.checked_mul(d as usize).filter(|&n| n <= limit)
    })
}

/// Walks every group and parameter record of the parameter section with bounds checks, so that
/// malformed files are refused before c3dio (which indexes without checks) sees them.
fn validate_parameter_section(bytes: &[u8]) -> std::result::Result<(), String> {
    let block = bytes.first().copied().unwrap_or(0) as usize;
    if block == 0 {
        return Err("a parameter section starting at block 0".into());
    }
    let start = (block - 1) * 512;
    let head = bytes.get(start..start + 4).ok_or_else(|| {
        format!("a parameter section at byte {start}, beyond the end of the file")
    })?;
    let (n_blocks, proc_type) = (head[2] as usize, head[3]);
    // Some writers store too small a block count; the section then runs up to the data (header
    // word 9), as ezc3d reads it.
    let data_block = bytes
        .get(16..18)
        .map(|b| i16_le_or_be(b, proc_type) as u16 as usize)
        .unwrap_or(0);
    let blocks = n_blocks.max(1).max(data_block.saturating_sub(block));
    let end = (start + blocks * 512).min(bytes.len().max(start + 512));
    let sec = bytes.get(start..end).ok_or_else(|| {
        format!(
            "a parameter section of {n_blocks} blocks in a file of {} bytes",
            bytes.len()
        )
    })?;
    let short = |what: &str, at: usize| {
        format!(
            "a parameter record whose {what} runs past the parameter section (byte {})",
            start + at
        )
    };
    let mut pos = 4;
    while pos + 2 <= sec.len() {
        let len = (sec[pos] as i8).unsigned_abs() as usize;
        let id = sec[pos + 1] as i8;
        if len == 0 {
            return Ok(());
        }
        let off = pos + 2 + len;
        let next = i16_le_or_be(
            sec.get(off..off + 2).ok_or_else(|| short("name", pos))?,
            proc_type,
        );
        let mut p = off + 2;
        if id > 0 {
            let ty = *sec.get(p).ok_or_else(|| short("type", pos))? as i8;
            if !matches!(ty, -1 | 1 | 2 | 4) {
                return Err(format!(
                    "a parameter of type {ty} at byte {} (types are −1, 1, 2, 4)",
                    start + p
                ));
            }
            let ndims = *sec.get(p + 1).ok_or_else(|| short("dimensions", pos))? as usize;
            let dims = sec
                .get(p + 2..p + 2 + ndims)
                .ok_or_else(|| short("dimensions", pos))?;
            // Up to 255 dimensions of up to 255 each: the product can overflow, and more
            // elements than the section has bytes cannot be there.
            let count = element_count(dims, sec.len())
                .ok_or_else(|| short("data (its dimensions exceed the section)", pos))?
                .max(if ndims == 0 { 1 } else { 0 });
            p += 2 + ndims + count * ty.unsigned_abs() as usize;
        }
        let desc = *sec.get(p).ok_or_else(|| short("description", pos))? as usize;
        if p + 1 + desc > sec.len() {
            return Err(short("description", pos));
        }
        if next <= 0 {
            return Ok(());
        }
        pos = off + next as usize;
    }
    Ok(())
}

/// Reads one float parameter (`GROUP:NAME`) straight from the parameter section:
/// (dimensions, values in file order).
pub fn raw_parameter_f32(bytes: &[u8], group: &str, name: &str) -> Option<(Vec<usize>, Vec<f32>)> {
    let p = raw_parameter(bytes, group, name)?;
    let v = p.floats(processor(bytes)?)?;
    Some((p.dims, v))
}

/// Analog data read in place from the data section, offset-subtracted and scaled as c3dio
/// scales it: `(raw − OFFSET) · (SCALE · GEN_SCALE)`; integers are unsigned where
/// ANALOG:FORMAT says `UNSIGNED`.
fn read_analog(bytes: &[u8]) -> Option<Analog> {
    let proc_type = processor(bytes)?;
    let word =
        |w: usize| -> Option<i16> { Some(i16_le_or_be(bytes.get(2 * (w - 1)..2 * w)?, proc_type)) };
    let n_points = points_per_frame(bytes, proc_type);
    let analog_per_frame = analog_per_frame(bytes, proc_type).0;
    let (_, frames, _) = frame_span(bytes, proc_type)?;
    let scale = f32_of(bytes.get(12..16)?, proc_type);
    let data_start = word(9)? as u16 as usize;
    let used = raw_parameter(bytes, "ANALOG", "USED")?
        .count(proc_type)
        .ok()? as usize;
    if used == 0 || analog_per_frame == 0 || data_start == 0 {
        return None;
    }
    let spf = analog_per_frame / used;
    let scales = raw_parameter(bytes, "ANALOG", "SCALE")
        .and_then(|p| p.floats(proc_type))
        .unwrap_or_default();
    let offsets = raw_parameter(bytes, "ANALOG", "OFFSET")
        .and_then(|p| p.ints(proc_type))
        .unwrap_or_default();
    let gen = raw_parameter(bytes, "ANALOG", "GEN_SCALE")
        .and_then(|p| p.number(proc_type))
        .unwrap_or(1.0);
    let unsigned = raw_parameter(bytes, "ANALOG", "FORMAT")
        .map(|p| p.strings())
        .is_some_and(|v| {
            v.first()
                .is_some_and(|f| f.eq_ignore_ascii_case("UNSIGNED"))
        });
    let float = scale < 0.0;
    let size = if float { 4 } else { 2 };
    let frame_bytes = (n_points * 4 + analog_per_frame) * size;
    // Per channel: the offset and SCALE · GEN_SCALE (in f64, as c3dio multiplies).
    let factors: Vec<(f64, f64)> = (0..used)
        .map(|ch| {
            let o = offsets.get(ch).copied().unwrap_or(0);
            let off = if unsigned { o as u16 as f64 } else { o as f64 };
            let sc = scales.get(ch).copied().unwrap_or(1.0) as f64;
            (off, sc * gen)
        })
        .collect();
    let layout = FrameLayout {
        first: (data_start - 1) * 512 + n_points * 4 * size,
        frames,
        frame_bytes,
        block: spf * used * size,
        size,
    };
    // One decoder per value type, each in a loop of its own (float32 in Intel order, the
    // common case, without the processor-type branch per value).
    let values = match (float, unsigned) {
        (true, _) if proc_type != 0x55 && proc_type != 0x56 => {
            analog_values(bytes, &layout, &factors, |b| {
                f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64
            })
        }
        (true, _) => analog_values(bytes, &layout, &factors, |b| f32_of(b, proc_type) as f64),
        (false, false) => analog_values(bytes, &layout, &factors, |b| {
            i16_le_or_be(b, proc_type) as f64
        }),
        (false, true) => analog_values(bytes, &layout, &factors, |b| {
            i16_le_or_be(b, proc_type) as u16 as f64
        }),
    }?;
    Some(Analog {
        channels: used,
        values,
    })
}

/// Where one kind of a C3D file's values (the points, or the analog values) lies: from byte
/// `first + f · frame_bytes`, `block` bytes of `size`-byte values in frame `f`.
struct FrameLayout {
    /// Byte of the first frame's first value.
    first: usize,
    /// Frames.
    frames: usize,
    /// Bytes per frame (points and analog values).
    frame_bytes: usize,
    /// Bytes of these values per frame.
    block: usize,
    /// Bytes per value (2 or 4).
    size: usize,
}

/// The analog values in physical units, `(raw − offset) · scale` with the channels' factors in
/// turn, `raw` from `decode`; `None` when a frame lies beyond the end of the file.
fn analog_values(
    bytes: &[u8],
    at: &FrameLayout,
    factors: &[(f64, f64)],
    decode: impl Fn(&[u8]) -> f64,
) -> Option<Vec<f64>> {
    let mut values =
        Vec::with_capacity((at.frames * at.block / at.size).min(bytes.len() / at.size));
    for f in 0..at.frames {
        let base = at.first + f * at.frame_bytes;
        let data = bytes.get(base..base + at.block)?;
        for (b, &(off, k)) in data.chunks_exact(at.size).zip(factors.iter().cycle()) {
            values.push((decode(b) - off) * k);
        }
    }
    Some(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    /// Every reference C3D file that c3dio reads: our reader gives the same markers, gaps,
    /// plates, channels and events, bit for bit (c3dio is the oracle of the fast path).
    #[test]
    fn our_reader_agrees_with_c3dio_on_every_reference_file() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
        let mut compared = Vec::new();
        for dir in ["c3d-org", "c3d-org-quirks", "biomdp"] {
            let mut files: Vec<_> = std::fs::read_dir(root.join(dir))
                .unwrap()
                .map(|e| e.unwrap().path())
                .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("c3d")))
                .collect();
            files.sort();
            for f in files {
                // c3dio reads kyowadengyo.c3d with the header's 11 points per frame; ezc3d and
                // ours with POINT:USED's 12 (the only stride its data fit), so c3dio is no
                // oracle there (c3d_reference checks it against ezc3d).
                if f.ends_with("kyowadengyo.c3d") {
                    continue;
                }
                let bytes = std::fs::read(&f).unwrap();
                let Ok(theirs) = parse_with_c3dio(&f, &bytes, C3dOptions::default()) else {
                    continue;
                };
                let proc = processor(&bytes).unwrap();
                let ours = parse_raw(&f, &bytes, proc, C3dOptions::default()).unwrap();
                let name = f.display();
                match (&ours.markers, &theirs.markers) {
                    (Some(a), Some(b)) => {
                        assert_eq!(a.rate_hz, b.rate_hz, "{name}");
                        assert_eq!(a.names, b.names, "{name}");
                        assert_eq!(a.positions_m, b.positions_m, "{name}");
                    }
                    (None, None) => {}
                    (a, b) => panic!("{name}: markers {} vs {}", a.is_some(), b.is_some()),
                }
                assert_eq!(ours.plates.len(), theirs.plates.len(), "{name}");
                for (a, b) in ours.plates.iter().zip(&theirs.plates) {
                    assert_eq!(a.rate_hz, b.rate_hz, "{name}");
                    assert_eq!(a.force_n, b.force_n, "{name}");
                    assert_eq!(a.moment_nm, b.moment_nm, "{name}");
                    assert_eq!(a.geometry, b.geometry, "{name}");
                }
                assert_eq!(ours.point_unit, theirs.point_unit, "{name}");
                assert_eq!(ours.events.len(), theirs.events.len(), "{name}");
                let chans = |t: &C3dTrial| {
                    t.analog
                        .iter()
                        .map(|c| (c.label.clone(), c.unit.clone(), c.rate_hz))
                        .collect::<Vec<_>>()
                };
                assert_eq!(chans(&ours), chans(&theirs), "{name}");
                compared.push(f);
            }
        }
        assert!(compared.len() >= 8, "{compared:?}");
    }

    #[test]
    fn channel_conversions_by_hand() {
        // TYPE 3 (Kistler), a = 0.1 m, b = 0.2 m.
        let ch = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0];
        let (f, m) = Conversion::Type3 { a: 0.1, b: 0.2 }.apply(&ch);
        assert!(
            close(f, [3.0, 7.0, 26.0]) && close(m, [-0.8, 0.0, 0.1]),
            "{f:?} {m:?}"
        );
        // TYPE 1: the CoP channels give back the CoP through M: px = −My/Fz, py = Mx/Fz.
        let (f, m) = Conversion::Type1 {
            length_m: 1.0,
            moment_nm: 1.0,
        }
        .apply(&[1.0, 2.0, 100.0, 0.01, 0.02, 5.0]);
        assert!(
            close(f, [1.0, 2.0, 100.0]) && close(m, [2.0, -1.0, 5.0]),
            "{f:?} {m:?}"
        );
        // TYPE 4: the identity calibration is TYPE 2 with moments in N·mm.
        let ch6 = [1.0, 2.0, 3.0, 400.0, 500.0, 600.0];
        let (f, m) = Conversion::Type4(Box::new(nalgebra::Matrix6::identity())).apply(&ch6);
        let (f2, m2) = Conversion::Type2 { moment_nm: 1e-3 }.apply(&ch6);
        assert!(close(f, f2) && close(m, m2), "{m:?} {m2:?}");
    }
}
