//! Dalleau et al. (2004): leg stiffness from the contact and flight times and the mass.

use super::{Hop, Needs, StiffnessMethod, Unavailable};
use std::f64::consts::PI;

/// k = m π (t_f + t_c) / (t_c² ((t_f + t_c)/π − t_c/4)).
pub struct Dalleau;

impl StiffnessMethod for Dalleau {
    fn name(&self) -> &'static str {
        "dalleau"
    }
    fn column(&self) -> &'static str {
        "k_dalleau_n_per_m"
    }
    fn cites(&self) -> &'static str {
        "Dalleau, Belli, Viale, Lacour & Bourdin 2004, Int J Sports Med 25:170"
    }
    fn needs(&self) -> Needs {
        Needs::Times
    }
    fn assumes(&self) -> &'static str {
        "a sinusoidal vertical force over the contact and a linear spring; the flight after the contact equals the one before"
    }
    fn estimate(&self, hop: &Hop) -> Result<f64, Unavailable> {
        let (tc, tf) = (
            hop.contact_time_s,
            hop.flight_time_s.ok_or(Unavailable::NoFlight)?,
        );
        let den = tc * tc * ((tf + tc) / PI - tc / 4.0);
        if den > 0.0 {
            Ok(hop.mass_kg * PI * (tf + tc) / den)
        } else {
            Err(Unavailable::Degenerate("contact too long for its flight"))
        }
    }
}
