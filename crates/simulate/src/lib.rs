//! legspring simulate: the VLS hopper (Riese 2013, ch. 2–3) and synthetic lab trials with
//! known ground truth.
#![deny(missing_docs)]

pub mod hopper;
pub mod ode;
