//! legspring estimate: Butterworth filtering, stance segmentation and the pairwise leg-spring fit.
#![deny(missing_docs)]

pub mod filter;
pub mod fit;
