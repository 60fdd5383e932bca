//! legspring estimate: from a calibrated trial to per-stance leg-spring profiles
//! (Riese 2013, ch. 4.1.3; docs/method.md §4–7).
//!
//! **Filter.** F∥ and L are low-passed by an order-N Butterworth (default N = 5, f_c = 25 Hz)
//! run forward and backward (zero phase; effective order 2N; scipy `sosfiltfilt` semantics).
//!
//! **Stances.** Contacts where the filtered F∥ ≥ 0.01 BW (hysteresis, minimum duration);
//! touchdown and takeoff refined on the unfiltered F∥ at `max(0.01 BW, 4σ_flight)`. Each stance
//! is resampled to 100 points from touchdown (0 %) to takeoff (100 %) inclusive, with
//! `F = F∥/BW` and `L = leg length / l_init`.
//!
//! **Pairwise spring.** For pairs (1,2), (3,4), …, (99,100), with θ = K·L0:
//! `min Σ_j (θ − K L(j) − F(j))²  s.t.  K ≥ ε,  θ − K L(j) ≥ ε`, a convex QP solved by clarabel
//! in centred, force-scaled variables (see [`fit`]). With exact data the answer is the secant
//! `K = −ΔF/ΔL`, `L0 = L + F/K`, ill-conditioned where ΔL → 0 (mid-stance).
//!
//! **Energies** (units of m g l_init): `E_pot = L`, `E_kin = ½V²` with `V = (dL/dt)/√(g l_init)`,
//! `E_CoM = E_kin + E_pot`, `E_spr = ½ K (L0 − L)²`, `E_tot = E_CoM + E_spr`.
#![deny(missing_docs)]

pub mod analysis;
pub mod filter;
pub mod fit;
pub mod hum;
pub mod qc;
pub mod spring;
pub mod stance;
pub mod stiffness;
pub mod trace;

pub use analysis::{
    analyse, EstimateError, EstimateSettings, JumpKind, JumpMetrics, StanceAnalysis, StanceMetrics,
    StanceProfile, TrialAnalysis,
};
pub use hum::MainsHum;
pub use spring::Method;
