//! Leg stiffness: peak force along the leg over the leg's peak compression, the leg running from
//! the CoP to the CoM (McMahon & Cheng 1990, with the measured leg instead of its geometry).

use super::{Hop, Needs, StiffnessMethod, Unavailable};

/// k = F∥_max / (L_td − L_min).
pub struct LegPeak;

impl StiffnessMethod for LegPeak {
    fn name(&self) -> &'static str {
        "leg_peak"
    }
    fn column(&self) -> &'static str {
        "k_leg_peak_n_per_m"
    }
    fn cites(&self) -> &'static str {
        "McMahon & Cheng 1990 (leg stiffness), leg measured CoP to CoM"
    }
    fn needs(&self) -> Needs {
        Needs::Leg
    }
    fn assumes(&self) -> &'static str {
        "a linear leg spring with its rest length at the touchdown leg length"
    }
    fn estimate(&self, hop: &Hop) -> Result<f64, Unavailable> {
        let l = hop.leg_length_m;
        let shortest = l.iter().copied().fold(f64::INFINITY, f64::min);
        let compression = l.first().copied().unwrap_or(f64::NAN) - shortest;
        let peak = hop
            .leg_force_n
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        if compression > 0.0 {
            Ok(peak / compression)
        } else {
            Err(Unavailable::Degenerate("no leg compression"))
        }
    }
}
