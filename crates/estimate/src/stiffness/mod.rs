//! The registry of per-hop stiffness methods: every published hopping stiffness computed on the
//! same hop, each in a file of its own with its equation, citation, inputs and assumption
//! (docs/method.md §6b). A method is one file and one line in [`METHODS`].

mod dalleau;
mod leg_peak;
mod natural_frequency;
mod riese_mean;
mod sine_wave;
mod slope;
mod vertical;

use serde::{Deserialize, Serialize};

/// What a method needs beyond the hop's times and the body mass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Needs {
    /// Contact and flight times and the mass only.
    Times,
    /// The vertical ground-reaction force.
    Force,
    /// A CoM trajectory (markers, or one combined with the force).
    Com,
    /// The leg, CoM to CoP, and the force along it.
    Leg,
    /// The stance's K(t) profile (the spring method in use).
    Profile,
}

/// Why a method gives no value for a hop.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Unavailable {
    /// No flight time after the contact (the last contact of a trial).
    #[error("no flight time")]
    NoFlight,
    /// No CoM over the stance.
    #[error("no CoM")]
    NoCom,
    /// No K(t) profile.
    #[error("no K(t) profile")]
    NoProfile,
    /// The hop's numbers do not allow it (zero displacement, a flat fit, …).
    #[error("{0}")]
    Degenerate(&'static str),
}

/// One hop, as every method reads it (SI units; stance arrays run touchdown to takeoff at the
/// force rate).
#[derive(Debug, Clone, Copy)]
pub struct Hop<'a> {
    /// Contact time, s.
    pub contact_time_s: f64,
    /// Flight time after the contact, s.
    pub flight_time_s: Option<f64>,
    /// Body mass, kg.
    pub mass_kg: f64,
    /// g, m/s².
    pub gravity_m_s2: f64,
    /// Force sample rate, Hz.
    pub rate_hz: f64,
    /// Vertical ground-reaction force over the stance, N.
    pub vertical_force_n: &'a [f64],
    /// Height of the CoM in use over the stance, m (`None` without one).
    pub com_height_m: Option<&'a [f64]>,
    /// Leg length CoM–CoP over the stance, m.
    pub leg_length_m: &'a [f64],
    /// Force along the leg over the stance, N.
    pub leg_force_n: &'a [f64],
    /// Mean K over the stance from the profile method in use, N/m.
    pub profile_mean_k_n_per_m: Option<f64>,
}

impl Hop<'_> {
    /// The CoM's vertical displacement from touchdown, m, from the force alone: a = F/m − g
    /// integrated twice (trapezoid), the touchdown velocity set so that the stance's impulse
    /// reverses it (v_td = −½ ∫ a dt: a hop that lands as fast as it leaves; Cavagna 1975).
    pub fn force_displacement_m(&self) -> Vec<f64> {
        let dt = 1.0 / self.rate_hz;
        let a: Vec<f64> = self
            .vertical_force_n
            .iter()
            .map(|f| f / self.mass_kg - self.gravity_m_s2)
            .collect();
        let (dv, z) = base::numeric::integrate_twice(&a, dt);
        let v_td = -0.5 * dv.last().copied().unwrap_or(0.0);
        z.iter()
            .enumerate()
            .map(|(i, z)| z + v_td * i as f64 * dt)
            .collect()
    }

    /// The peak vertical force, N.
    pub fn peak_force_n(&self) -> f64 {
        self.vertical_force_n
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// A published per-hop stiffness.
pub trait StiffnessMethod: Sync {
    /// Short name, e.g. `dalleau`.
    fn name(&self) -> &'static str;
    /// Its column in the stances table (N/m), e.g. `k_dalleau_n_per_m`.
    fn column(&self) -> &'static str;
    /// Where it was published.
    fn cites(&self) -> &'static str;
    /// What it reads.
    fn needs(&self) -> Needs;
    /// What it assumes, in a sentence.
    fn assumes(&self) -> &'static str;
    /// Its value for one hop, N/m.
    fn estimate(&self, hop: &Hop) -> Result<f64, Unavailable>;
}

/// Every method, in the stances table's column order.
pub static METHODS: [&dyn StiffnessMethod; 9] = [
    &vertical::ForceIntegral,
    &vertical::Com,
    &leg_peak::LegPeak,
    &slope::Compression,
    &slope::Stance,
    &dalleau::Dalleau,
    &sine_wave::SineWave,
    &natural_frequency::NaturalFrequency,
    &riese_mean::RieseMean,
];

/// One hop's value by each method, in [`METHODS`] order: the value, or why there is none.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ByMethod {
    /// N/m per method (`None`: unavailable).
    pub k_n_per_m: Vec<Option<f64>>,
    /// Why each empty value is empty (empty string where there is a value).
    pub why_not: Vec<String>,
}

impl ByMethod {
    /// Every method on one hop.
    pub fn of(hop: &Hop) -> ByMethod {
        let results: Vec<Result<f64, Unavailable>> = METHODS
            .iter()
            .map(|m| {
                m.estimate(hop).and_then(|k| {
                    if k.is_finite() {
                        Ok(k)
                    } else {
                        Err(Unavailable::Degenerate("not finite"))
                    }
                })
            })
            .collect();
        ByMethod {
            k_n_per_m: results.iter().map(|r| r.as_ref().ok().copied()).collect(),
            why_not: results
                .iter()
                .map(|r| r.as_ref().err().map_or(String::new(), |e| e.to_string()))
                .collect(),
        }
    }

    /// The methods without a value and why, `name: reason; …` (empty when every one has one).
    pub fn missing(&self) -> String {
        METHODS
            .iter()
            .zip(&self.why_not)
            .filter(|(_, w)| !w.is_empty())
            .map(|(m, w)| format!("{}: {w}", m.name()))
            .collect::<Vec<_>>()
            .join("; ")
    }

    /// The spread across the methods with a value: (max − min) / median.
    pub fn spread_fraction(&self) -> Option<f64> {
        let mut v: Vec<f64> = self.k_n_per_m.iter().flatten().copied().collect();
        if v.len() < 2 {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let median = base::numeric::median(&v)?;
        (median > 0.0).then(|| (v[v.len() - 1] - v[0]) / median)
    }
}
