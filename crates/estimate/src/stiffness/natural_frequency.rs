//! The spring–mass natural frequency: the contact as half a period of a mass on a spring.

use super::{Hop, Needs, StiffnessMethod, Unavailable};
use std::f64::consts::PI;

/// k = m (π / t_c)².
pub struct NaturalFrequency;

impl StiffnessMethod for NaturalFrequency {
    fn name(&self) -> &'static str {
        "natural_frequency"
    }
    fn column(&self) -> &'static str {
        "k_natural_frequency_n_per_m"
    }
    fn cites(&self) -> &'static str {
        "Farley, Blickhan, Saito & Taylor 1991, J Appl Physiol 71:2127 (stance as half a spring–mass period)"
    }
    fn needs(&self) -> Needs {
        Needs::Times
    }
    fn assumes(&self) -> &'static str {
        "the contact lasts half a period of an undamped mass on a linear spring (gravity ignored: the stance of a real hop lasts longer, so this reads low)"
    }
    fn estimate(&self, hop: &Hop) -> Result<f64, Unavailable> {
        let tc = hop.contact_time_s;
        if tc > 0.0 {
            Ok(hop.mass_kg * (PI / tc).powi(2))
        } else {
            Err(Unavailable::Degenerate("no contact time"))
        }
    }
}
