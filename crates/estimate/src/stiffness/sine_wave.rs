//! The sine-wave model (Morin et al. 2005): peak force and CoM displacement from the contact
//! and flight times, vertical stiffness their ratio.

use super::{Hop, Needs, StiffnessMethod, Unavailable};
use std::f64::consts::PI;

/// F_max = m g (π/2)(t_f/t_c + 1), Δy = F_max t_c²/(m π²) − g t_c²/8, k = F_max/Δy.
pub struct SineWave;

impl StiffnessMethod for SineWave {
    fn name(&self) -> &'static str {
        "sine_wave"
    }
    fn column(&self) -> &'static str {
        "k_sine_wave_n_per_m"
    }
    fn cites(&self) -> &'static str {
        "Morin, Dalleau, Kyröläinen, Jeannin & Belli 2005, J Appl Biomech 21:167"
    }
    fn needs(&self) -> Needs {
        Needs::Times
    }
    fn assumes(&self) -> &'static str {
        "a half-sine vertical force over the contact, whose impulse carries the body through the flight after it"
    }
    fn estimate(&self, hop: &Hop) -> Result<f64, Unavailable> {
        let (tc, tf) = (
            hop.contact_time_s,
            hop.flight_time_s.ok_or(Unavailable::NoFlight)?,
        );
        let (m, g) = (hop.mass_kg, hop.gravity_m_s2);
        let peak = m * g * PI / 2.0 * (tf / tc + 1.0);
        let dy = peak * tc * tc / (m * PI * PI) - g * tc * tc / 8.0;
        if dy > 0.0 {
            Ok(peak / dy)
        } else {
            Err(Unavailable::Degenerate("no downward displacement"))
        }
    }
}
