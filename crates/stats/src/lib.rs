//! Statistics on time-normalised curves between conditions: paired t, one-way repeated-measures
//! ANOVA (with missing cells) and regression fields, with random-field-theory or permutation
//! inference and clusters (docs/method.md §10).

pub mod clusters;
pub mod curves;
pub mod design;
pub mod error;
pub mod fwhm;
pub mod permute;
pub mod rft;
pub mod test;

pub use curves::{Curve, CurveSet};
pub use error::StatsError;
pub use test::{
    compare, Cluster, Comparison, Effect, Inference, Outcome, Permutations, Smoothness, Test,
};
