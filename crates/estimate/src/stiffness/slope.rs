//! The slope of the vertical force against the CoM's downward displacement (from the force's
//! double integral), by least squares over compression (touchdown to the lowest point) or over
//! the whole stance.

use super::{Hop, Needs, StiffnessMethod, Unavailable};

/// Slope from touchdown to the lowest point.
pub struct Compression;

/// Slope over the whole stance.
pub struct Stance;

/// The least-squares slope of F against −y over samples `0..n`.
fn slope(hop: &Hop, whole: bool) -> Result<f64, Unavailable> {
    let y = hop.force_displacement_m();
    let lowest = (0..y.len())
        .min_by(|&a, &b| y[a].total_cmp(&y[b]))
        .unwrap_or(0);
    let n = if whole { y.len() } else { lowest + 1 };
    let down: Vec<f64> = y[..n].iter().map(|v| -v).collect();
    base::numeric::line_fit(&down, &hop.vertical_force_n[..n])
        .map(|f| f.slope)
        .ok_or(Unavailable::Degenerate("too few samples for a slope"))
}

impl StiffnessMethod for Compression {
    fn name(&self) -> &'static str {
        "slope_compression"
    }
    fn column(&self) -> &'static str {
        "k_slope_compression_n_per_m"
    }
    fn cites(&self) -> &'static str {
        "force–displacement slope over compression (e.g. Blum et al. 2009; Hobara et al. 2010)"
    }
    fn needs(&self) -> Needs {
        Needs::Force
    }
    fn assumes(&self) -> &'static str {
        "a linear vertical spring while the CoM goes down; the hop lands as fast as it leaves"
    }
    fn estimate(&self, hop: &Hop) -> Result<f64, Unavailable> {
        slope(hop, false)
    }
}

impl StiffnessMethod for Stance {
    fn name(&self) -> &'static str {
        "slope_stance"
    }
    fn column(&self) -> &'static str {
        "k_slope_stance_n_per_m"
    }
    fn cites(&self) -> &'static str {
        "force–displacement slope over the whole stance (e.g. Blum et al. 2009)"
    }
    fn needs(&self) -> Needs {
        Needs::Force
    }
    fn assumes(&self) -> &'static str {
        "one linear vertical spring for loading and unloading (no hysteresis); the hop lands as fast as it leaves"
    }
    fn estimate(&self, hop: &Hop) -> Result<f64, Unavailable> {
        slope(hop, true)
    }
}
