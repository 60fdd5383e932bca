//! Riese's leg stiffness: the mean of K(t) over the stance, from the spring method in use
//! (docs/method.md §6).

use super::{Hop, Needs, StiffnessMethod, Unavailable};

/// k = mean over the stance of K(t).
pub struct RieseMean;

impl StiffnessMethod for RieseMean {
    fn name(&self) -> &'static str {
        "riese_mean"
    }
    fn column(&self) -> &'static str {
        "k_riese_mean_n_per_m"
    }
    fn cites(&self) -> &'static str {
        "Riese 2013, ch. 4 (K(t) of the spring method in use, averaged over stance)"
    }
    fn needs(&self) -> Needs {
        Needs::Profile
    }
    fn assumes(&self) -> &'static str {
        "what the spring method in use assumes (estimate.method, docs/method.md §6)"
    }
    fn estimate(&self, hop: &Hop) -> Result<f64, Unavailable> {
        hop.profile_mean_k_n_per_m.ok_or(Unavailable::NoProfile)
    }
}
