//! Synthetic study cohorts: subjects × conditions × trials, with a `trials.csv` manifest.

use crate::rng::{mix, Rng};
use crate::synth::{simulate, ProfileKind, Realism, SimError, Strategy, TrialSpec};
use crate::write::{write_atomic, Compression};
use std::path::Path;

/// A hopping condition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Condition {
    /// Metronome at this frequency, Hz.
    Frequency(f64),
    /// Self-selected ("preferred") frequency: 2.0–2.4 Hz, per subject.
    Preferred,
}

impl Condition {
    /// Parses `1.2`, `preferred`.
    pub fn parse(s: &str) -> Option<Condition> {
        let s = s.trim();
        if s.eq_ignore_ascii_case("preferred") {
            return Some(Condition::Preferred);
        }
        s.parse::<f64>()
            .ok()
            .filter(|f| *f > 0.3 && *f < 10.0)
            .map(Condition::Frequency)
    }
    /// The label used in file names and the manifest.
    pub fn label(&self) -> String {
        match self {
            Condition::Frequency(f) => format!("{f}"),
            Condition::Preferred => "preferred".into(),
        }
    }
}

/// Refuses two conditions with one label (`2,2`, `1.2,1.20`, `preferred,Preferred`): they
/// would write the same files twice.
pub fn check_conditions(conditions: &[Condition]) -> Result<(), SimError> {
    for (i, a) in conditions.iter().enumerate() {
        if let Some(b) = conditions[..i].iter().find(|b| b.label() == a.label()) {
            return Err(SimError::DuplicateCondition {
                first: format!("{b:?}"),
                second: format!("{a:?}"),
                label: a.label(),
            });
        }
    }
    Ok(())
}

/// A cohort to simulate.
#[derive(Debug, Clone)]
pub struct CohortSpec {
    /// Number of subjects.
    pub subjects: usize,
    /// Conditions.
    pub conditions: Vec<Condition>,
    /// Trials per subject and condition.
    pub trials: usize,
    /// Trial length, s.
    pub seconds: f64,
    /// Seed.
    pub seed: u64,
    /// Profile family of the hops.
    pub profile: ProfileKind,
    /// Disturbances.
    pub realism: Realism,
    /// File compression (QTM only).
    pub compression: Compression,
    /// File format.
    pub format: crate::write::Format,
    /// Marker names: the thesis's 17 (`None`) or a built-in set's ([`crate::write::with_marker_set`]).
    pub marker_set: Option<ingest::com::MarkerSet>,
}

/// One row of `trials.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct ManifestRow {
    /// Subject id.
    pub subject: String,
    /// Condition label.
    pub condition: String,
    /// Trial number (1-based).
    pub trial: usize,
    /// Marker file relative to the manifest.
    pub markers: String,
    /// Force files relative to the manifest (one per plate where each has its own).
    pub force: Vec<String>,
    /// Body mass, kg.
    pub mass_kg: f64,
}

/// Target contact time for a frequency (human hopping: ≈0.40 s at 1.2 Hz to ≈0.18 s at 3.6 Hz).
pub fn contact_time_s(frequency_hz: f64) -> f64 {
    (0.40 - 0.22 * (frequency_hz - 1.2) / 2.4).clamp(0.15, 0.45)
}

/// The trial specification of subject `s`, condition `c`, trial `t` (all 0-based).
pub fn trial_spec(spec: &CohortSpec, s: usize, c: usize, t: usize) -> TrialSpec {
    let mut r = Rng::new(mix(&[spec.seed, s as u64]));
    let mass_kg = 58.0 + 35.0 * r.uniform();
    let height_m = 1.60 + 0.15 * r.uniform() + 0.15 * ((mass_kg - 58.0) / 35.0);
    let preferred = 2.0 + 0.4 * r.uniform();
    let contact_scale = 0.95 + 0.1 * r.uniform();
    let frequency_hz = match spec.conditions[c] {
        Condition::Frequency(f) => f,
        Condition::Preferred => preferred,
    };
    let strategy = if frequency_hz <= 1.3 && s % 2 == 1 {
        Strategy::DoublePeak
    } else {
        Strategy::Bounce
    };
    TrialSpec {
        mass_kg,
        height_m,
        frequency_hz,
        contact_time_s: contact_time_s(frequency_hz) * contact_scale,
        profile: spec.profile,
        strategy,
        seconds: spec.seconds,
        quiet_s: 5.0f64.min(spec.seconds / 6.0),
        hop_variability: 0.02,
        seed: mix(&[spec.seed, s as u64, c as u64, t as u64]),
        // One body per subject: its segment masses do not change between its trials.
        body_seed: Some(mix(&[spec.seed, s as u64, 0xb0d7])),
        realism: spec.realism.clone(),
    }
}

/// Subject id of subject `s` (0-based): `S01`, `S02`, ….
pub fn subject_id(s: usize) -> String {
    format!("S{:02}", s + 1)
}

/// Simulates and writes a cohort under `out`, calling `progress` after each trial.
pub fn write_cohort(
    spec: &CohortSpec,
    out: &Path,
    mut progress: impl FnMut(usize, usize),
) -> Result<Vec<ManifestRow>, SimError> {
    check_conditions(&spec.conditions)?;
    let total = spec.subjects * spec.conditions.len() * spec.trials;
    let mut rows = Vec::with_capacity(total);
    for s in 0..spec.subjects {
        let id = subject_id(s);
        for (c, cond) in spec.conditions.iter().enumerate() {
            for t in 0..spec.trials {
                let ts = trial_spec(spec, s, c, t);
                let mut syn = simulate(&ts)?;
                if let Some(set) = spec.marker_set {
                    syn = crate::write::with_marker_set(&syn, set);
                }
                let stem = format!("{id}_{}_{}", cond.label(), t + 1);
                let w = crate::write::write_trial_as(
                    &syn,
                    &out.join(&id),
                    &stem,
                    spec.format,
                    spec.compression,
                )?;
                let rel = |p: &Path| {
                    p.strip_prefix(out)
                        .unwrap_or(p)
                        .to_string_lossy()
                        .replace('\\', "/")
                };
                rows.push(ManifestRow {
                    subject: id.clone(),
                    condition: cond.label(),
                    trial: t + 1,
                    // A file that holds both (C3D, Nexus) is named in both columns.
                    markers: rel(w.main()),
                    force: std::iter::once(&w.force)
                        .chain(&w.other_force)
                        .map(|p| rel(p))
                        .collect(),
                    mass_kg: ts.mass_kg,
                });
                progress(rows.len(), total);
            }
        }
    }
    let manifest: Vec<ingest::manifest::ManifestRow> = rows
        .iter()
        .map(|r| ingest::manifest::ManifestRow {
            line: 0,
            subject: r.subject.clone(),
            condition: r.condition.clone(),
            trial: r.trial.to_string(),
            markers: r.markers.clone(),
            force: r.force.clone(),
            mass_kg: Some((r.mass_kg * 1000.0).round() / 1000.0),
        })
        .collect();
    write_atomic(
        &out.join("trials.csv"),
        ingest::manifest::write(&manifest).as_bytes(),
    )?;
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_condition_given_twice_is_refused() {
        for list in [["2", "2"], ["1.2", "1.20"], ["preferred", "Preferred"]] {
            let c: Vec<Condition> = list.iter().map(|s| Condition::parse(s).unwrap()).collect();
            let e = check_conditions(&c).unwrap_err().to_string();
            assert!(e.contains("same condition"), "{e}");
        }
        let c: Vec<Condition> = ["1.2", "2.2", "preferred"]
            .iter()
            .map(|s| Condition::parse(s).unwrap())
            .collect();
        assert!(check_conditions(&c).is_ok());
    }
    /// One body per subject: with segment masses drawn off Dempster's (lab realism), a subject's
    /// standing CoM height is the same in every trial, and another subject's differs.
    #[test]
    fn a_subject_keeps_one_body_across_trials() {
        let spec = CohortSpec {
            subjects: 2,
            conditions: vec![Condition::Frequency(1.8), Condition::Frequency(2.8)],
            trials: 2,
            seconds: 12.0,
            seed: 7,
            profile: ProfileKind::Linear,
            realism: Realism::lab(),
            compression: Compression::None,
            format: crate::write::Format::Qtm,
            marker_set: None,
        };
        let l_init = |s, c, t| {
            crate::synth::simulate(&trial_spec(&spec, s, c, t))
                .unwrap()
                .truth
                .l_init_m
        };
        let first = l_init(0, 0, 0);
        for (c, t) in [(0, 1), (1, 0), (1, 1)] {
            assert_eq!(l_init(0, c, t), first, "condition {c}, trial {t}");
        }
        assert!((l_init(1, 0, 0) - first).abs() > 1e-6);
    }

    #[test]
    fn conditions_parse_and_label() {
        assert_eq!(Condition::parse("1.2"), Some(Condition::Frequency(1.2)));
        assert_eq!(Condition::parse("Preferred"), Some(Condition::Preferred));
        assert_eq!(Condition::parse("x"), None);
        assert_eq!(Condition::Frequency(3.6).label(), "3.6");
        assert!(
            (contact_time_s(1.2) - 0.40).abs() < 1e-12
                && (contact_time_s(3.6) - 0.18).abs() < 1e-12
        );
    }
}
