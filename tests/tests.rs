//! End-to-end tests of the `legspring` binary, one test binary with themed modules.
// Tests print their measurements to stderr (the terminal rule is for the binary's log).
#![allow(clippy::disallowed_macros)]

#[path = "suite/cluster.rs"]
mod cluster;
#[path = "suite/common.rs"]
mod common;
#[path = "suite/determinism.rs"]
mod determinism;
#[path = "suite/estimates.rs"]
mod estimates;
#[path = "suite/failures.rs"]
mod failures;
#[path = "suite/formats.rs"]
mod formats;
#[path = "suite/formats_contract.rs"]
mod formats_contract;
#[path = "suite/hostile.rs"]
mod hostile;
#[path = "suite/inspect_model.rs"]
mod inspect_model;
#[path = "suite/live.rs"]
mod live;
#[path = "suite/qc.rs"]
mod qc;
#[path = "suite/report_pages.rs"]
mod report_pages;
#[path = "suite/run_cohort.rs"]
mod run_cohort;
#[path = "suite/safe_outputs.rs"]
mod safe_outputs;
#[path = "suite/snapshot.rs"]
mod snapshot;
#[path = "suite/stats.rs"]
mod stats;
