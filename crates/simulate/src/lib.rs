//! legspring simulate: the VLS hopper (Riese 2013, ch. 2–3) and synthetic lab trials with
//! known ground truth.
#![deny(missing_docs)]

pub mod body;
pub mod c3d;
pub mod cohort;
pub mod format;
pub mod hopper;
pub mod ode;
pub mod rng;
pub mod synth;
pub mod write;
