//! Vertical stiffness: peak vertical force over the CoM's peak downward displacement
//! (McMahon & Cheng 1990; Farley & Morgenroth 1999), with the displacement from the force's
//! double integral or from the CoM in use.

use super::{Hop, Needs, StiffnessMethod, Unavailable};

/// k = F_max / Δy, Δy from the force's double integral.
pub struct ForceIntegral;

/// k = F_max / Δy, Δy from the CoM in use.
pub struct Com;

/// F_max / Δy, refusing a displacement that is not downward.
fn over(peak_n: f64, dy_m: f64) -> Result<f64, Unavailable> {
    if dy_m > 0.0 {
        Ok(peak_n / dy_m)
    } else {
        Err(Unavailable::Degenerate("no downward CoM displacement"))
    }
}

impl StiffnessMethod for ForceIntegral {
    fn name(&self) -> &'static str {
        "vertical_force"
    }
    fn column(&self) -> &'static str {
        "k_vertical_force_n_per_m"
    }
    fn cites(&self) -> &'static str {
        "McMahon & Cheng 1990; Farley & Morgenroth 1999; displacement by double integration (Cavagna 1975)"
    }
    fn needs(&self) -> Needs {
        Needs::Force
    }
    fn assumes(&self) -> &'static str {
        "the body is a point mass on a linear vertical spring loaded from touchdown to the lowest point; the hop lands as fast as it leaves (sets the integration constant)"
    }
    fn estimate(&self, hop: &Hop) -> Result<f64, Unavailable> {
        let y = hop.force_displacement_m();
        over(
            hop.peak_force_n(),
            -y.iter().copied().fold(f64::INFINITY, f64::min),
        )
    }
}

impl StiffnessMethod for Com {
    fn name(&self) -> &'static str {
        "vertical_com"
    }
    fn column(&self) -> &'static str {
        "k_vertical_com_n_per_m"
    }
    fn cites(&self) -> &'static str {
        "McMahon & Cheng 1990; Farley & Morgenroth 1999"
    }
    fn needs(&self) -> Needs {
        Needs::Com
    }
    fn assumes(&self) -> &'static str {
        "a point mass on a linear vertical spring; the CoM in use is the body's"
    }
    fn estimate(&self, hop: &Hop) -> Result<f64, Unavailable> {
        let y = hop.com_height_m.ok_or(Unavailable::NoCom)?;
        let lowest = y.iter().copied().fold(f64::INFINITY, f64::min);
        over(
            hop.peak_force_n(),
            y.first().copied().unwrap_or(f64::NAN) - lowest,
        )
    }
}
