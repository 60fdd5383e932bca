//! The calibrated trial (docs/method.md §1–3): force-plate zeroing, quiet-standing body weight and
//! l_init, CoM on the force time base, CoP, leg length and the leg-projected force.

use crate::com::{com_trajectory, FilledGap};
use crate::error::{IngestError, Result};
use crate::formats::{Event, MarkerData, Recording};
pub use crate::jump::*;
use crate::plate::{v3, ForcePlate, Vec3};
pub use crate::settings::*;
use crate::zeroing::*;
use base::numeric::{fill_linear, interpolate_masked, mean_sd};
use serde::Serialize;
use std::path::PathBuf;

/// The quiet-standing window found at the start of the trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct QuietWindow {
    /// Start, s from the first force sample.
    pub start_s: f64,
    /// End, s.
    pub end_s: f64,
}

/// What zeroing found and did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlateOffset {
    /// Median flight-phase force before correction, lab frame (N).
    pub residual_n: Vec3,
    /// Number of flight samples used.
    pub flight_samples: usize,
    /// Whether an offset was subtracted.
    pub subtracted: bool,
    /// How fast the vertical reading in flight drifts, N/s (least squares over the flights, the
    /// used plates summed; 0 below two flights).
    pub drift_n_per_s: f64,
    /// Whether the zero followed the drift (`flight_line`, or `auto` on a drifting plate).
    pub followed_drift: bool,
}

impl PlateOffset {
    /// The force a drift the zero did not follow leaves at the ends of a recording of
    /// `duration_s` (half the drift over it, where quiet standing gives the body weight), N; 0
    /// where the zero followed it.
    pub fn left_at_ends_n(&self, duration_s: f64) -> f64 {
        if self.followed_drift {
            0.0
        } else {
            0.5 * self.drift_n_per_s.abs() * duration_s
        }
    }
}

/// Per-plate summary for reporting.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlateInfo {
    /// Name.
    pub name: String,
    /// Type/model text.
    pub kind: String,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Sensor origin in plate coordinates, m.
    pub origin_m: Vec3,
    /// Corners in the lab, m (as [`crate::PlateGeometry::corners_m`]).
    pub corners_m: [Vec3; 4],
}

/// Kinematics on the force time base (present when markers were given).
#[derive(Debug, Clone)]
pub struct Kinematics {
    /// Marker rate, Hz (markers were linearly interpolated to the force rate).
    pub marker_rate_hz: f64,
    /// Markers in the file.
    pub markers: Vec<String>,
    /// Gaps filled.
    pub filled_gaps: Vec<FilledGap>,
    /// Gaps left open (CoM missing there).
    pub masked_gaps: Vec<FilledGap>,
    /// CoM per force sample, lab frame (m); `None` inside masked gaps.
    pub com_m: Vec<Option<Vec3>>,
    /// Leg length |CoM − CoP| per sample (m); CoP held/interpolated across flight.
    pub leg_length_m: Vec<Option<f64>>,
    /// F∥ = F·e, force along the leg (N).
    pub leg_force_n: Vec<Option<f64>>,
    /// F⊥ = |F − F∥ e| (N).
    pub perpendicular_force_n: Vec<Option<f64>>,
    /// Initial CoM height: mean leg length over the quiet window (m), or see `l_init_source`.
    pub l_init_m: f64,
    /// Where l_init came from.
    pub l_init_source: LInitSource,
    /// Where the CoM came from.
    pub com_source: ComSource,
    /// Body weight fitted with the force-integrated CoM (g/s of crate::force_com), N.
    pub body_weight_fit_n: Option<f64>,
    /// The marker CoM when `com_m` is another (`combined`): what the flight and stance tests
    /// examine (docs/method.md §8).
    pub marker_com_m: Option<Vec<Option<Vec3>>>,
}

/// A calibrated trial: everything estimate needs, in SI units on the force time base.
#[derive(Debug, Clone)]
pub struct Trial {
    /// Marker file, if any.
    pub markers_path: Option<PathBuf>,
    /// Force file.
    pub force_path: PathBuf,
    /// Force sample rate (the trial's time base), Hz.
    pub rate_hz: f64,
    /// The g the trial was calibrated with (m = BW/g), m/s².
    pub gravity_m_s2: f64,
    /// Plates in the recording.
    pub plates: Vec<PlateInfo>,
    /// Indices into `plates` of the plates whose forces were summed.
    pub plates_used: Vec<usize>,
    /// Ground-reaction force on the subject, lab frame, zeroed (N).
    pub force_n: Vec<Vec3>,
    /// CoP in the lab (m), `None` below the force threshold.
    pub cop_m: Vec<Option<Vec3>>,
    /// Zeroing result.
    pub offset: PlateOffset,
    /// Quiet-standing window (`None`: the trial has none; see `body_weight_source`).
    pub quiet: Option<QuietWindow>,
    /// Body weight (N): mean vertical GRF over the quiet window, or see `body_weight_source`.
    pub body_weight_n: f64,
    /// Where the body weight came from.
    pub body_weight_source: BodyWeightSource,
    /// Body mass BW/g (kg).
    pub body_mass_kg: f64,
    /// Events of the recording (C3D), in time order.
    pub events: Vec<Event>,
    /// Kinematics when markers were given.
    pub kinematics: Option<Kinematics>,
    /// Non-fatal observations (mass mismatch, sign flip, …).
    pub warnings: Vec<String>,
}

impl Trial {
    /// Number of force samples.
    pub fn samples(&self) -> usize {
        self.force_n.len()
    }
    /// Duration in seconds.
    pub fn duration_s(&self) -> f64 {
        self.samples() as f64 / self.rate_hz
    }
}

/// The manifest's (or file's) mass against the plates' quiet-standing mass: beyond
/// `ingest.mass_fail_fraction` the trial fails, naming both masses and the plates used (a plate
/// missing from the trial halves the mass and every force-derived number); beyond
/// `ingest.mass_tolerance` a warning.
fn check_mass(
    metadata_kg: f64,
    plate_kg: f64,
    plates: &[ForcePlate],
    used: &[usize],
    settings: &IngestSettings,
    path: &std::path::Path,
) -> Result<Option<String>> {
    let off = (metadata_kg - plate_kg) / plate_kg;
    let names: Vec<String> = used
        .iter()
        .map(|&i| format!("{} ({})", i + 1, plates[i].name))
        .collect();
    let said = format!(
        "the manifest mass {metadata_kg:.1} kg and the mass on the plates {plate_kg:.1} kg (quiet standing on plate{} {}) differ by {:+.1} %",
        if used.len() == 1 { "" } else { "s" },
        names.join(", "),
        100.0 * off
    );
    // A tolerance raised above the failure fraction raises it too.
    let fail = settings.mass_fail_fraction.max(settings.mass_tolerance);
    if off.abs() > fail {
        return Err(IngestError::Calibration {
            path: path.to_path_buf(),
            reason: format!(
                "{said}, more than ingest.mass_fail_fraction ({:.0} %): is a plate of the trial missing (a manifest names them in force, force_2, …), or is the mass another subject's?",
                100.0 * fail
            ),
        });
    }
    Ok((off.abs() > settings.mass_tolerance).then(|| {
        format!(
            "{said}, more than ingest.mass_tolerance ({:.0} %)",
            100.0 * settings.mass_tolerance
        )
    }))
}

/// One plate's signals during calibration: lab-frame GRF, plate-frame force and moment.
pub(crate) struct PlateSignals {
    pub(crate) lab: Vec<Vec3>,
    pub(crate) force: Vec<Vec3>,
    pub(crate) moment: Vec<Vec3>,
    pub(crate) flipped: bool,
}

/// Calibrates a recording: its plates and (when present) its markers, whatever the format.
///
/// Steps: [`select_plates`] → [`lab_signals`] → [`zero_plates`] → [`quiet_window`] and
/// [`body_weight`] → [`combined_cop`] → [`kinematics`].
/// `metadata_mass_kg` is the mass from a manifest or file metadata, checked against BW/g.
pub fn calibrate(
    recording: Recording,
    settings: &base::Valid<IngestSettings>,
    metadata_mass_kg: Option<f64>,
) -> Result<Trial> {
    let Recording {
        source: force_path,
        points,
        plates,
        events,
        warnings: reader_warnings,
        ..
    } = recording;
    let markers = points.as_ref();
    if plates.is_empty() {
        return Err(IngestError::Calibration {
            path: force_path,
            reason: "the recording has no force plate".into(),
        });
    }
    let mut warnings = reader_warnings;
    check_plate_values(&plates, &force_path)?;
    let (used, rate_hz) = select_plates(&plates, settings.plates, &force_path, &mut warnings)?;
    let mut per_plate = lab_signals(&plates, &used, &mut warnings);
    let offset = zero_plates(&mut per_plate, &plates, &used, rate_hz, settings);
    let force_lab = total_force(&per_plate);
    let half_drift_n = offset.left_at_ends_n(force_lab.len() as f64 / rate_hz);
    if offset.subtracted && half_drift_n > 1.0 {
        warnings.push(format!(
            "{}: the plate reading in flight drifts {:+.2} N/s, {:.1} N over the recording; the constant zero leaves up to {half_drift_n:.1} N in the body weight and the forces at the ends: set ingest.zeroing = \"flight_line\"",
            force_path.display(),
            offset.drift_n_per_s,
            2.0 * half_drift_n
        ));
    }
    let quiet = quiet_window(&force_lab, rate_hz, settings.quiet);
    let g = settings.gravity_m_s2;
    let (body_weight_n, body_weight_source) = match (quiet, metadata_mass_kg, settings.body_mass_kg) {
        (Some(q), _, _) => (body_weight(&force_lab, rate_hz, q), BodyWeightSource::QuietStanding),
        (None, Some(m), _) => (m * g, BodyWeightSource::ManifestMass),
        (None, None, Some(m)) => (m * g, BodyWeightSource::SettingMass),
        (None, None, None) => match hop_cycle_weight(&force_lab, rate_hz, settings) {
            Some(bw) => (bw, BodyWeightSource::HopCycles),
            None => {
                return Err(IngestError::Calibration {
                    path: force_path.clone(),
                    reason: format!(
                        "no quiet-standing window of at least {:.1} s (steady load, small variance) and no whole hop cycles (two flights with contacts between) were found, and no body mass was given: give the trial's mass (manifest column mass_kg, or --set ingest.body_mass_kg=…), or record quiet standing at the start",
                        settings.quiet.min_s
                    ),
                })
            }
        },
    };
    let body_mass_kg = body_weight_n / g;
    if let (Some(m), Some(_)) = (metadata_mass_kg, quiet) {
        warnings.extend(check_mass(
            m,
            body_mass_kg,
            &plates,
            &used,
            settings,
            &force_path,
        )?);
    }
    let cop_m = combined_cop(
        &per_plate,
        &plates,
        &used,
        &force_lab,
        settings.cop_min_force_n,
    );
    let marker_kinematics = match markers {
        Some(m) => match kinematics(m, &force_lab, &cop_m, rate_hz, quiet, settings, &force_path) {
            Ok(k) => Some(k),
            // A force-only analysis with l_init given needs no markers: markers that do not
            // fit the map are set aside, said in a warning.
            Err(e) if settings.com == ComSource::Force && settings.l_init_m.is_some() => {
                warnings.push(format!(
                    "the markers were set aside (ingest.com = \"force\" with ingest.l_init_m given needs none): {e}"
                ));
                None
            }
            Err(e) => return Err(e),
        },
        None => None,
    };
    let kinematics = match (settings.com, quiet) {
        (ComSource::Markers, _) => marker_kinematics,
        // `combined` levels the force-integrated CoM on quiet standing; a trial without it keeps
        // the marker CoM, and says so.
        // (A force-only trial without it has no CoM at all, as with `markers`.)
        (ComSource::Combined, None) => {
            if marker_kinematics.is_some() {
                warnings.push(
                    "no quiet standing: the force-integrated CoM of ingest.com = \"combined\" needs it to be levelled, so this trial uses the marker CoM (com_source markers)".into(),
                );
            }
            marker_kinematics
        }
        (source, _) => force_kinematics(
            marker_kinematics,
            source,
            &force_lab,
            &cop_m,
            rate_hz,
            quiet.ok_or_else(|| IngestError::Calibration {
                path: force_path.clone(),
                reason: format!(
                    "ingest.com = \"{}\" levels the force-integrated CoM on quiet standing, and this trial has none: use ingest.com = \"markers\"",
                    settings.com.name()
                ),
            })?,
            body_weight_n,
            settings,
            &force_path,
        )?,
    };
    let plates_info = plates
        .iter()
        .map(|p| PlateInfo {
            name: p.name.clone(),
            kind: p.kind.clone(),
            rate_hz: p.rate_hz,
            origin_m: p.geometry.origin_m,
            corners_m: p.geometry.corners_m,
        })
        .collect();
    Ok(Trial {
        markers_path: markers.map(|m| m.path.clone()),
        force_path,
        gravity_m_s2: settings.gravity_m_s2,
        events,
        rate_hz,
        plates: plates_info,
        plates_used: used,
        force_n: force_lab,
        cop_m,
        offset,
        quiet,
        body_weight_n,
        body_weight_source,
        body_mass_kg,
        kinematics,
        warnings,
    })
}

/// Body weight from whole hop cycles: the mean vertical force from the middle of the first
/// flight to the middle of the last. At the middle of a flight the vertical velocity is zero,
/// so the impulse over that span is m·g times its duration. Flights are runs below
/// `flight_fraction_bw` of the estimate, starting from the whole recording's mean, refined
/// once. `None` without two flights.
fn hop_cycle_weight(force: &[Vec3], rate_hz: f64, settings: &IngestSettings) -> Option<f64> {
    let fz: Vec<f64> = force.iter().map(|f| f[2]).collect();
    let mut bw = base::numeric::mean(&fz)?;
    for _ in 0..2 {
        let runs = flight_runs(
            force,
            rate_hz,
            settings.flight_fraction_bw * bw,
            RunEnds::Interior,
        );
        let (first, last) = (runs.first()?, runs.last()?);
        let (a, b) = ((first.0 + first.1) / 2, (last.0 + last.1) / 2);
        if b <= a {
            return None;
        }
        bw = base::numeric::mean(&fz[a..b])?;
    }
    (bw > 0.0).then_some(bw)
}

/// Touchdown samples: the first sample at or above `threshold_n` after a run of at least 40 ms
/// below it (the end of each interior run of [`unloaded_runs`]).
fn touchdowns(force: &[Vec3], rate_hz: f64, threshold_n: f64) -> Vec<usize> {
    unloaded_runs(force, rate_hz, threshold_n, RunEnds::Interior)
        .into_iter()
        .map(|(_, end)| end)
        .collect()
}

/// The plates that carry the subject, and their common rate: all with at least 5 % of the
/// largest mean load (summed), or only the most loaded one. A plate whose signals equal an
/// earlier plate's is a copy (a stray export), not a second foot: it is left out with a warning,
/// since summing it would double the body weight. Used plates must share rate and length.
fn select_plates(
    plates: &[ForcePlate],
    combination: PlateCombination,
    force_path: &std::path::Path,
    warnings: &mut Vec<String>,
) -> Result<(Vec<usize>, f64)> {
    let copies: Vec<usize> = (0..plates.len())
        .filter(|&i| {
            (0..i).any(|j| {
                plates[j].force_n == plates[i].force_n && plates[j].moment_nm == plates[i].moment_nm
            })
        })
        .collect();
    for &i in &copies {
        warnings.push(format!(
            "plate {} ({}) duplicates an earlier plate sample for sample: ignored (a copied force export?)",
            i + 1,
            plates[i].name
        ));
    }
    let load = |p: &ForcePlate| {
        p.force_n.iter().map(|f| f[2].abs()).sum::<f64>() / p.samples().max(1) as f64
    };
    let most = (0..plates.len())
        .max_by(|&a, &b| load(&plates[a]).total_cmp(&load(&plates[b])))
        .unwrap_or(0);
    let used: Vec<usize> = match combination {
        PlateCombination::MostLoaded => vec![most],
        PlateCombination::Sum => (0..plates.len())
            .filter(|&i| !copies.contains(&i) && load(&plates[i]) >= 0.05 * load(&plates[most]))
            .collect(),
    };
    let (rate_hz, n) = (plates[most].rate_hz, plates[most].samples());
    if let Some(&bad) = used
        .iter()
        .find(|&&i| plates[i].samples() != n || plates[i].rate_hz != rate_hz)
    {
        return Err(IngestError::Calibration {
            path: force_path.to_path_buf(),
            reason: format!(
                "plates {} and {} differ in rate or length ({} Hz × {} vs {} Hz × {}); set `plates = \"most_loaded\"` to use one plate",
                most + 1,
                bad + 1,
                rate_hz,
                n,
                plates[bad].rate_hz,
                plates[bad].samples()
            ),
        });
    }
    Ok((used, rate_hz))
}

/// Lab-frame GRF on the subject per used plate: rotated to the lab, the sign flipped (with a
/// warning) on a plate that reports the force on the plate.
fn lab_signals(
    plates: &[ForcePlate],
    used: &[usize],
    warnings: &mut Vec<String>,
) -> Vec<PlateSignals> {
    used.iter()
        .map(|&i| {
            let p = &plates[i];
            let frame = p.geometry.frame();
            let mut lab: Vec<Vec3> = p.force_n.iter().map(|&f| frame.to_lab(f)).collect();
            let flipped = lab.iter().map(|f| f[2]).sum::<f64>() < 0.0;
            if flipped {
                warnings.push(format!("plate {} reports the force on the plate (negative vertical force): sign flipped to the ground-reaction force on the subject", i + 1));
                for f in lab.iter_mut() {
                    *f = (-v3(*f)).into();
                }
            }
            PlateSignals {
                lab,
                force: p.force_n.clone(),
                moment: p.moment_nm.clone(),
                flipped,
            }
        })
        .collect()
}

/// The summed lab-frame force of the used plates, sample by sample.
pub(crate) fn total_force(per_plate: &[PlateSignals]) -> Vec<Vec3> {
    let n = per_plate.first().map_or(0, |q| q.lab.len());
    (0..n)
        .map(|k| {
            per_plate
                .iter()
                .fold([0.0; 3], |acc, q| (v3(acc) + v3(q.lab[k])).into())
        })
        .collect()
}

/// Body weight: the mean vertical force over the quiet-standing window, N.
fn body_weight(force_lab: &[Vec3], rate_hz: f64, quiet: QuietWindow) -> f64 {
    let (qa, qb) = (
        (quiet.start_s * rate_hz) as usize,
        (quiet.end_s * rate_hz) as usize,
    );
    force_lab[qa..qb].iter().map(|f| f[2]).sum::<f64>() / (qb - qa) as f64
}

/// The CoP of all used plates: each plate's CoP in the lab, weighted by its vertical force
/// (plates in one plane); `None` below `min_force_n` of total vertical force.
fn combined_cop(
    per_plate: &[PlateSignals],
    plates: &[ForcePlate],
    used: &[usize],
    force_lab: &[Vec3],
    min_force_n: f64,
) -> Vec<Option<Vec3>> {
    let frames: Vec<crate::plate::PlateFrame> =
        used.iter().map(|&i| plates[i].geometry.frame()).collect();
    (0..force_lab.len())
        .map(|k| {
            if !(force_lab[k][2] >= min_force_n) {
                return None;
            }
            let mut acc = [0.0; 3];
            let mut w = 0.0;
            for ((q, &i), frame) in per_plate.iter().zip(used).zip(&frames) {
                let g = &plates[i].geometry;
                let fz = q.lab[k][2];
                if fz <= 0.0 {
                    continue;
                }
                if let Some(p) = g.cop_plate(q.force[k], q.moment[k], 1e-9) {
                    acc = (v3(acc) + v3(frame.point_to_lab(p)) * fz).into();
                    w += fz;
                }
            }
            (w > 0.0).then(|| (v3(acc) * (1.0 / w)).into())
        })
        .collect()
}

/// Mean vertical force over the first 0.5 s (a first body-weight guess for thresholds).
pub(crate) fn initial_load(force: &[Vec3], rate_hz: f64) -> f64 {
    let k = ((0.5 * rate_hz) as usize).clamp(1, force.len());
    force[..k].iter().map(|f| f[2]).sum::<f64>() / k as f64
}

/// Largest force (N) or moment (N·m) a plate sample may carry: beyond any human movement.
pub const MAX_PLATE_VALUE: f64 = 1e6;

/// Refuses plate samples that are not finite or beyond [`MAX_PLATE_VALUE`], naming the plate and
/// the sample (one such sample would otherwise wreck zeroing and segmentation silently).
fn check_plate_values(plates: &[ForcePlate], force_path: &std::path::Path) -> Result<()> {
    for (i, p) in plates.iter().enumerate() {
        for (what, values) in [("force", &p.force_n), ("moment", &p.moment_nm)] {
            if let Some((k, v)) = values
                .iter()
                .enumerate()
                .find(|(_, v)| v.iter().any(|x| !(x.abs() <= MAX_PLATE_VALUE)))
            {
                return Err(IngestError::Calibration {
                    path: force_path.to_path_buf(),
                    reason: format!(
                        "plate {} ({}), sample {} ({:.4} s): expected a {what} of at most {MAX_PLATE_VALUE:e} per axis, found {v:?}",
                        i + 1,
                        p.name,
                        k + 1,
                        k as f64 / p.rate_hz
                    ),
                });
            }
        }
    }
    Ok(())
}

/// Finds the first quiet-standing window: a steady, loaded plate for at least `q.min_s`.
///
/// Seed: the first `seed_s` window with mean > `min_load_n` and SD < `max_sd_fraction` of the
/// mean; it extends while a `moving_mean_s` moving mean stays within max(`band_fraction` of the
/// seed mean, `band_sds` SD); the last `tail_s` is dropped.
pub fn quiet_window(force: &[Vec3], rate_hz: f64, q: QuietSettings) -> Option<QuietWindow> {
    let w = ((q.seed_s * rate_hz) as usize).max(2);
    let step = ((q.step_s * rate_hz) as usize).max(1);
    let fz: Vec<f64> = force.iter().map(|f| f[2]).collect();
    let mut s = 0;
    while s + w <= fz.len() {
        let (Some(mean), Some(sd)) = mean_sd(&fz[s..s + w]) else {
            break;
        };
        if mean > q.min_load_n && sd < q.max_sd_fraction * mean {
            let dev = (q.band_fraction * mean).max(q.band_sds * sd);
            let ma = ((q.moving_mean_s * rate_hz) as usize).max(1);
            let mut sum: f64 = fz[s..s + ma].iter().sum();
            let mut end = s + ma;
            while end < fz.len() {
                if (sum / ma as f64 - mean).abs() > dev {
                    break;
                }
                sum += fz[end] - fz[end - ma];
                end += 1;
            }
            let end = end.saturating_sub((q.tail_s * rate_hz) as usize + ma);
            if end > s && (end - s) as f64 / rate_hz >= q.min_s {
                return Some(QuietWindow {
                    start_s: s as f64 / rate_hz,
                    end_s: end as f64 / rate_hz,
                });
            }
            s = end.max(s + step);
        } else {
            s += step;
        }
    }
    None
}

/// CoM on the force time base, leg vector CoP → CoM, L, F∥, F⊥ and l_init (over quiet standing;
/// without it, `ingest.l_init_m` or the median leg length at the touchdowns).
fn kinematics(
    markers: &MarkerData,
    force: &[Vec3],
    cop: &[Option<Vec3>],
    rate_hz: f64,
    quiet: Option<QuietWindow>,
    settings: &IngestSettings,
    force_path: &std::path::Path,
) -> Result<Kinematics> {
    let tolerance_s = (2.0 / markers.rate_hz).max(0.005);
    let (md, fd) = (markers.duration_s(), force.len() as f64 / rate_hz);
    if (md - fd).abs() > tolerance_s {
        return Err(IngestError::DurationMismatch {
            markers: markers.path.clone(),
            force: force_path.to_path_buf(),
            marker_s: md,
            force_s: fd,
            tolerance_s,
        });
    }
    let traj = com_trajectory(
        markers,
        &settings.landmark_map(),
        settings.max_gap_s,
        settings.gap_policy,
    )?;
    let com_m = resample(&traj.com_m, markers.rate_hz, rate_hz, force.len());
    let (leg_length_m, leg_force_n, perpendicular_force_n) = legs(&com_m, force, cop);
    let (l_init_m, l_init_source) = match (quiet, settings.l_init_m) {
        (Some(quiet), _) => {
            let (qa, qb) = (
                (quiet.start_s * rate_hz) as usize,
                (quiet.end_s * rate_hz) as usize,
            );
            let quiet_l: Vec<f64> = leg_length_m[qa..qb].iter().flatten().copied().collect();
            if quiet_l.len() < (qb - qa) / 2 {
                return Err(IngestError::Calibration {
                    path: markers.path.clone(),
                    reason: "the CoM is missing over most of the quiet-standing window, so l_init cannot be computed".into(),
                });
            }
            (
                quiet_l.iter().sum::<f64>() / quiet_l.len() as f64,
                LInitSource::QuietStanding,
            )
        }
        (None, Some(l)) => (l, LInitSource::Setting),
        (None, None) => {
            // The first leg length within 10 ms of each touchdown: the first sample at the
            // CoP's force threshold, so the leg has barely begun to shorten.
            let reach = (0.010 * rate_hz).ceil() as usize;
            let at_touchdown: Vec<f64> = touchdowns(force, rate_hz, UNLOADED_N)
                .into_iter()
                .filter_map(|i| {
                    leg_length_m
                        .iter()
                        .skip(i)
                        .take(reach + 1)
                        .flatten()
                        .next()
                        .copied()
                })
                .collect();
            let l = base::numeric::median(&at_touchdown).ok_or_else(|| IngestError::Calibration {
                path: markers.path.clone(),
                reason: "no quiet standing and no touchdown with a leg length, so l_init cannot be computed: set it with --set ingest.l_init_m=…".into(),
            })?;
            (l, LInitSource::Touchdown)
        }
    };
    Ok(Kinematics {
        l_init_source,
        com_source: ComSource::Markers,
        body_weight_fit_n: None,
        marker_com_m: None,
        marker_rate_hz: markers.rate_hz,
        markers: markers.names.clone(),
        filled_gaps: traj.filled,
        masked_gaps: traj.masked,
        com_m,
        leg_length_m,
        leg_force_n,
        perpendicular_force_n,
        l_init_m,
    })
}

/// The leg CoP → CoM per sample: its length L, F∥ = F·e and F⊥ = |F − F∥ e| (e the unit leg
/// vector); `None` where the CoM or the (flight-filled) CoP is missing.
type Legs = (Vec<Option<f64>>, Vec<Option<f64>>, Vec<Option<f64>>);

fn legs(com_m: &[Option<Vec3>], force: &[Vec3], cop: &[Option<Vec3>]) -> Legs {
    let cop_filled = fill_cop(cop);
    let n = force.len();
    let mut leg_length_m = Vec::with_capacity(n);
    let mut leg_force_n = Vec::with_capacity(n);
    let mut perpendicular_force_n = Vec::with_capacity(n);
    for i in 0..n {
        match (com_m[i], cop_filled[i]) {
            (Some(c), Some(p)) => {
                let leg = v3(c) - v3(p);
                let l = leg.norm();
                let e = leg * (1.0 / l);
                let f = v3(force[i]);
                let fpar = f.dot(&e);
                leg_length_m.push(Some(l));
                leg_force_n.push(Some(fpar));
                perpendicular_force_n.push(Some((f - e * fpar).norm()));
            }
            _ => {
                leg_length_m.push(None);
                leg_force_n.push(None);
                perpendicular_force_n.push(None);
            }
        }
    }
    (leg_length_m, leg_force_n, perpendicular_force_n)
}

/// The force-integrated CoM (`combined` or `force`), replacing the marker CoM's height, with the
/// leg recomputed from it; `None` for a force-only trial without `ingest.l_init_m`.
#[allow(clippy::too_many_arguments)]
fn force_kinematics(
    markers: Option<Kinematics>,
    source: ComSource,
    force: &[Vec3],
    cop: &[Option<Vec3>],
    rate_hz: f64,
    quiet: QuietWindow,
    body_weight_n: f64,
    settings: &IngestSettings,
    force_path: &std::path::Path,
) -> Result<Option<Kinematics>> {
    let fz: Vec<f64> = force.iter().map(|f| f[2]).collect();
    // Without markers the force CoM stands alone, whatever was asked.
    let source = if markers.is_some() {
        source
    } else {
        ComSource::Force
    };
    // Flight noise: robust SD of the vertical force where it is near zero.
    let unloaded: Vec<f64> = fz
        .iter()
        .copied()
        .filter(|v| v.abs() < 0.05 * body_weight_n)
        .collect();
    let noise_n = base::numeric::robust_sd(&unloaded).unwrap_or(2.0);
    let (qa, qb) = (
        (quiet.start_s * rate_hz) as usize,
        (quiet.end_s * rate_hz) as usize,
    );
    // Quiet standing at the end (the quiet window of the recording read backwards), when it
    // is another window than the opening one.
    let closing = {
        let reversed: Vec<Vec3> = force.iter().rev().copied().collect();
        let n = force.len();
        quiet_window(&reversed, rate_hz, settings.quiet)
            .map(|w| {
                let (s, e) = (
                    ((w.start_s * rate_hz) as usize).min(n),
                    ((w.end_s * rate_hz) as usize).min(n),
                );
                (n - e, n - s)
            })
            .filter(|&(a, b)| a > qb && b > a)
    };
    let g = settings.gravity_m_s2;
    let marker_z: Option<Vec<Option<f64>>> = markers
        .as_ref()
        .map(|k| k.com_m.iter().map(|c| c.map(|c| c[2])).collect());
    let anchor = match (source, &marker_z) {
        (ComSource::Combined, Some(z)) => crate::force_com::Anchor::Markers {
            z_m: z,
            sd_m: settings.com_marker_sd_m,
            quiet_start: qa,
            quiet_end: qb,
            closing,
        },
        _ => {
            let height_m = match (settings.l_init_m, &markers) {
                (Some(h), _) => h,
                (None, Some(k)) => k.l_init_m,
                (None, None) => return Ok(None),
            };
            crate::force_com::Anchor::Standing {
                start: qa,
                end: qb,
                height_m,
                closing,
            }
        }
    };
    let fit = crate::force_com::vertical_com(&fz, rate_hz, g, body_weight_n, noise_n, &anchor)
        .ok_or_else(|| IngestError::Calibration {
            path: force_path.to_path_buf(),
            reason: "the force-integrated CoM could not be fitted (no contact, or the quiet window is not inside a contact)".into(),
        })?;
    let horizontal: std::borrow::Cow<[Option<Vec3>]> = match (&markers, source) {
        (Some(k), ComSource::Combined) => std::borrow::Cow::Borrowed(&k.com_m),
        // Force only: the leg stands vertically over the CoP.
        _ => std::borrow::Cow::Owned(vec![None; fz.len()]),
    };
    // With markers, a marker gap stays a gap (the horizontal CoM is unknown there); without,
    // the leg stands over the CoP.
    let cop_filled = fill_cop(cop);
    let com_m = crate::force_com::with_height(
        &horizontal,
        &fit.z_m,
        (source == ComSource::Force).then_some(cop_filled.as_slice()),
    );
    let (leg_length_m, leg_force_n, perpendicular_force_n) = legs(&com_m, force, cop);
    let quiet_l: Vec<f64> = leg_length_m[qa..qb].iter().flatten().copied().collect();
    let l_init_m = base::numeric::mean(&quiet_l).ok_or_else(|| IngestError::Calibration {
        path: force_path.to_path_buf(),
        reason: "no leg length over the quiet-standing window".into(),
    })?;
    let (marker_rate_hz, names, filled_gaps, masked_gaps, marker_com_m) = match markers {
        Some(k) => (
            k.marker_rate_hz,
            k.markers,
            k.filled_gaps,
            k.masked_gaps,
            Some(k.com_m),
        ),
        None => (rate_hz, Vec::new(), Vec::new(), Vec::new(), None),
    };
    Ok(Some(Kinematics {
        l_init_source: LInitSource::QuietStanding,
        marker_rate_hz,
        markers: names,
        filled_gaps,
        masked_gaps,
        com_m,
        leg_length_m,
        leg_force_n,
        perpendicular_force_n,
        l_init_m,
        com_source: source,
        body_weight_fit_n: Some(fit.body_weight_n),
        marker_com_m,
    }))
}

/// Linear interpolation of a marker-rate series to `n` samples at `to_hz`.
pub fn resample(x: &[Option<Vec3>], from_hz: f64, to_hz: f64, n: usize) -> Vec<Option<Vec3>> {
    if (from_hz - to_hz).abs() < 1e-9 && x.len() >= n {
        return x[..n].to_vec();
    }
    (0..n)
        .map(|i| interpolate_masked(x, i as f64 / to_hz * from_hz))
        .collect()
}

/// CoP across unloaded samples: linear between the neighbouring loaded samples, held at ends.
fn fill_cop(cop: &[Option<Vec3>]) -> Vec<Option<Vec3>> {
    fill_linear(cop)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn a_still_loaded_run_is_left_out_of_the_interpolated_baseline() {
        // Flights every 0.8 s reading a 6 N offset that drifts 0.5 N/s, and one early run at
        // 53 N (a countermovement that dipped below the flight threshold).
        let mut means: Vec<(f64, Vec3, Vec3)> = (0..20)
            .map(|k| {
                let t = 4000.0 + 800.0 * k as f64;
                (t, [0.5, -0.5, 6.0 + 0.5e-3 * t], [0.0; 3])
            })
            .collect();
        means.insert(0, (3438.0, [1.1, -0.3, 53.1], [0.0; 3]));
        let kept = on_the_line(&means);
        assert_eq!(kept.len(), 20);
        assert!(kept.iter().all(|m| m.1[2] < 20.0));
        // The drift survives: extrapolated back to the quiet standing at sample 1000.
        let rates = (slopes(&kept, |m| m.1), slopes(&kept, |m| m.2));
        let (f0, _) = baseline(&kept, rates, 1000.0);
        assert!((f0[2] - 6.5).abs() < 1e-9, "{f0:?}");
        // Fewer than three runs are taken as they are.
        assert_eq!(on_the_line(&means[..2]).len(), 2);
    }

    #[test]
    fn a_jump_by_hand_has_its_height_both_ways() {
        // At rest (m g) until 1 s, then over τ = 0.3 s: F = m g (1 − u/τ) + C sin(π u/τ), which
        // ends at zero; the impulse gives v = −g τ/2 + 2 C τ/(π m) = 2.5 m/s. A ballistic flight
        // of T = 2v/g follows, then a landing ramp of 50 kN/s. Both heights are v²/(2g).
        let (rate, m, g, tau, v) = (1000.0, 70.0, 9.81, 0.3, 2.5);
        let c = (v + g * tau / 2.0) * std::f64::consts::PI * m / (2.0 * tau);
        let (t0, t_land) = (1.0, 1.0 + tau + 2.0 * v / g);
        let f = |t: f64| {
            if t < t0 {
                m * g
            } else if t < t0 + tau {
                let u = (t - t0) / tau;
                m * g * (1.0 - u) + c * (std::f64::consts::PI * u).sin()
            } else if t < t_land {
                0.0
            } else {
                (50_000.0 * (t - t_land)).min(2.0 * m * g)
            }
        };
        let force: Vec<Vec3> = (0..2500).map(|i| [0.0, 0.0, f(i as f64 / rate)]).collect();
        let j = jump_after(&force, rate, m, g, 0.8).unwrap();
        let h = v * v / (2.0 * g);
        assert!((j.takeoff_s - (t0 + tau)).abs() < 1e-4, "{j:?}");
        assert!((j.touchdown_s - t_land).abs() < 1e-4, "{j:?}");
        assert!((j.takeoff_velocity_m_s - v).abs() < 2e-3, "{j:?}");
        assert!(
            (j.height_from_velocity_m / h - 1.0).abs() < 2e-3,
            "{j:?} vs {h}"
        );
        assert!(
            (j.height_from_flight_time_m / h - 1.0).abs() < 2e-3,
            "{j:?} vs {h}"
        );
        // A body weight 1 % too high shows as a lower velocity height (the flight time does
        // not depend on it): the two are a check of the calibration.
        let heavy = jump_after(&force, rate, m * 1.01, g, 0.8).unwrap();
        assert!(heavy.height_from_velocity_m < 0.97 * h, "{heavy:?}");
        assert_eq!(heavy.height_from_flight_time_m, j.height_from_flight_time_m);
        // No flight after the window: none.
        assert!(jump_after(&force[..1200], rate, m, g, 0.8).is_none());
    }

    #[test]
    fn quiet_window_finds_the_standing_part() {
        let rate = 1000.0;
        let mut f: Vec<Vec3> = (0..3000)
            .map(|i| [0.0, 0.0, 700.0 + ((i * 7919) % 13) as f64 * 0.2])
            .collect();
        for (i, x) in f.iter_mut().enumerate().skip(2000) {
            x[2] = 700.0 + 400.0 * ((i - 2000) as f64 * 0.01).sin();
        }
        let q = quiet_window(&f, rate, QuietSettings::default()).unwrap();
        assert!(q.start_s == 0.0 && q.end_s > 1.7 && q.end_s < 2.0, "{q:?}");
    }

    #[test]
    fn a_copied_plate_is_left_out_with_a_warning() {
        let a = plate_with_load(0.0, [0.2, 0.1, 0.0], 400.0);
        let b = plate_with_load(0.5, [0.7, 0.3, 0.0], 300.0);
        let mut w = Vec::new();
        let plates = [a.clone(), b, a];
        let (used, rate) =
            select_plates(&plates, PlateCombination::Sum, Path::new("x.tsv"), &mut w).unwrap();
        assert_eq!((used, rate), (vec![0, 1], 1000.0));
        assert!(
            w.len() == 1 && w[0].contains("plate 3") && w[0].contains("duplicates"),
            "{w:?}"
        );
        // A plate at another rate cannot be summed: the error names both plates.
        let mut slow = plates[1].clone();
        slow.rate_hz = 500.0;
        let e = select_plates(
            &[plates[0].clone(), slow],
            PlateCombination::Sum,
            Path::new("x.tsv"),
            &mut w,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("plates 1 and 2") && e.contains("most_loaded"),
            "{e}"
        );
    }

    fn plate_with_load(x0: f64, point: Vec3, fz: f64) -> ForcePlate {
        let g = crate::plate::PlateGeometry::with_offset(
            [
                [x0 + 0.5, 0.4, 0.0],
                [x0, 0.4, 0.0],
                [x0, 0.0, 0.0],
                [x0 + 0.5, 0.0, 0.0],
            ],
            [0.0, 0.0, 0.04],
        );
        let local = g.frame().point_to_plate(point);
        let f = [0.0, 0.0, fz];
        let m = g.moment_about_origin(local, f);
        ForcePlate {
            name: "p".into(),
            kind: "test".into(),
            rate_hz: 1000.0,
            geometry: g,
            force_n: vec![f; 3000],
            moment_nm: vec![m; 3000],
            exported_cop_m: None,
        }
    }

    #[test]
    fn two_plates_are_summed_with_a_force_weighted_cop() {
        // One foot per plate: 400 N at (0.2, 0.1), 300 N at (0.7, 0.3) on the neighbouring plate.
        let plates = vec![
            plate_with_load(0.0, [0.2, 0.1, 0.0], 400.0),
            plate_with_load(0.5, [0.7, 0.3, 0.0], 300.0),
        ];
        let rec = |plates: Vec<ForcePlate>| Recording {
            source: PathBuf::from("two.tsv"),
            points: None,
            plates,
            events: Vec::new(),
            analog: Vec::new(),
            point_unit: String::new(),
            warnings: Vec::new(),
        };
        let t = calibrate(rec(plates.clone()), &base::Valid::default(), None).unwrap();
        assert_eq!(t.plates_used, vec![0, 1]);
        assert!((t.body_weight_n - 700.0).abs() < 1e-9);
        let cop = t.cop_m[1500].unwrap();
        let expect = [
            (400.0 * 0.2 + 300.0 * 0.7) / 700.0,
            (400.0 * 0.1 + 300.0 * 0.3) / 700.0,
        ];
        assert!(
            (cop[0] - expect[0]).abs() < 1e-12 && (cop[1] - expect[1]).abs() < 1e-12,
            "{cop:?}"
        );
        let one = IngestSettings {
            plates: PlateCombination::MostLoaded,
            ..IngestSettings::default()
        };
        let t1 = calibrate(rec(plates), &base::Valid::new(one).unwrap(), None).unwrap();
        assert_eq!(t1.plates_used, vec![0]);
        assert!((t1.body_weight_n - 400.0).abs() < 1e-9);
    }

    #[test]
    fn each_plate_is_zeroed_on_its_own_unloaded_samples() {
        // Walking across two plates that read 5 and 19 N unloaded: the subject stands on plate
        // 1 for 1.5 s, then on plate 2. Their sum never falls below any flight threshold, so
        // only each plate's own unloaded samples can tell its offset.
        let mut a = plate_with_load(0.0, [0.2, 0.1, 0.0], 700.0);
        let mut b = plate_with_load(0.5, [0.7, 0.3, 0.0], 700.0);
        for k in 0..3000 {
            let (on_a, on_b) = if k < 1500 { (700.0, 0.0) } else { (0.0, 700.0) };
            a.force_n[k][2] = on_a + 5.0;
            b.force_n[k][2] = on_b + 19.0;
        }
        let rec = Recording {
            source: PathBuf::from("walk.tsv"),
            points: None,
            plates: vec![a, b],
            events: Vec::new(),
            analog: Vec::new(),
            point_unit: String::new(),
            warnings: Vec::new(),
        };
        let t = calibrate(rec, &base::Valid::default(), None).unwrap();
        assert!(t.offset.subtracted);
        // Each plate's offset is removed exactly; the total is the body weight throughout.
        for k in [100, 1400, 1600, 2900] {
            assert!(
                (t.force_n[k][2] - 700.0).abs() < 1e-9,
                "{k}: {:?}",
                t.force_n[k]
            );
        }
        assert!(
            (t.offset.residual_n[2] - 24.0).abs() < 1e-9,
            "{:?}",
            t.offset
        );
    }

    #[test]
    fn cop_fill_interpolates_across_flight() {
        let c = vec![
            Some([0.0, 0.0, 0.0]),
            None,
            None,
            Some([3.0, 0.0, 0.0]),
            None,
        ];
        let f = fill_cop(&c);
        assert_eq!(f[1], Some([1.0, 0.0, 0.0]));
        assert_eq!(f[4], Some([3.0, 0.0, 0.0]));
    }

    #[test]
    fn resample_is_linear() {
        let x: Vec<Option<Vec3>> = (0..11).map(|i| Some([i as f64, 0.0, 0.0])).collect();
        let y = resample(&x, 200.0, 1000.0, 50);
        assert!((y[7].unwrap()[0] - 1.4).abs() < 1e-12);
    }
}
