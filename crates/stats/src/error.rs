//! The statistics' typed errors.

use std::path::PathBuf;

/// Why a comparison could not be made.
#[derive(Debug, thiserror::Error)]
pub enum StatsError {
    /// The curves file could not be read.
    #[error("{path}: {message}")]
    Read {
        /// The file.
        path: PathBuf,
        /// What went wrong, naming the line where there is one.
        message: String,
    },
    /// The curves do not allow the test asked for.
    #[error("{0}")]
    Design(String),
    /// `--permutations all` would enumerate more than the limit.
    #[error("{count} permutations exist, more than the {limit} `all` enumerates; give a number to sample instead")]
    TooManyPermutations {
        /// How many exist (saturated at u64::MAX).
        count: u64,
        /// The enumeration limit.
        limit: u64,
    },
}
