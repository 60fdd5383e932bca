//! The pipeline behind the `legspring` binary and the Python package: finding a cohort's
//! trials, the cached parallel run and its report, the model predictions, and `inspect`'s JSON.
//! The binary parses flags into these; the Python package passes its arguments to the same
//! functions.

pub mod discover;
pub mod inspect;
pub mod predict;
pub mod reuse;
pub mod run;
