//! Typed ingest errors: each names the file, the place in it, what was expected and what was found.

use std::fmt;
use std::path::PathBuf;

/// Where in a file a problem sits.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// The whole file (no finer position applies).
    File,
    /// A 1-based line number of a text export.
    Line(usize),
    /// A 0-based sample (frame) index.
    Sample(usize),
    /// A named header key or C3D parameter such as `FORCE_PLATFORM:TYPE`.
    Parameter(String),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::File => Ok(()),
            Location::Line(n) => write!(f, ", line {n}"),
            Location::Sample(n) => write!(f, ", sample {n}"),
            Location::Parameter(p) => write!(f, ", parameter {p}"),
        }
    }
}

/// Everything that can go wrong while reading and calibrating a trial.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IngestError {
    /// The file could not be opened or read.
    #[error("{}: cannot read file", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// The content does not have the expected shape.
    #[error("{}{location}: expected {expected}, found {found}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// Where in the file.
        location: Location,
        /// What the reader required.
        expected: String,
        /// What it saw instead.
        found: String,
    },
    /// A marker that the marker map requires is not in the export.
    #[error("{}: marker `{marker}` (landmark {landmark}) is required by the marker map but not in the export (markers found: {available}); add it or map the landmark to another marker in the marker-map TOML", path.display())]
    MissingMarker {
        /// The file.
        path: PathBuf,
        /// The marker name looked for.
        marker: String,
        /// The landmark it serves.
        landmark: String,
        /// Comma-separated list of markers that the file has.
        available: String,
    },
    /// A marker gap longer than the fill limit.
    #[error("{}: marker `{marker}` is missing in frames {first_frame}..={last_frame} ({gap_ms:.0} ms), longer than the fill limit of {limit_ms:.0} ms; raise `max_gap_s` or set `gap_policy = \"mask\"`", path.display())]
    LongGap {
        /// The marker file.
        path: PathBuf,
        /// The marker.
        marker: String,
        /// First missing frame (0-based).
        first_frame: usize,
        /// Last missing frame (0-based).
        last_frame: usize,
        /// Gap length in milliseconds.
        gap_ms: f64,
        /// The configured limit in milliseconds.
        limit_ms: f64,
    },
    /// Marker and force recordings disagree in duration.
    #[error("{} and {}: marker data last {marker_s:.3} s but force data {force_s:.3} s; they must cover the same interval (tolerance {tolerance_s:.3} s)", markers.display(), force.display())]
    DurationMismatch {
        /// The marker file.
        markers: PathBuf,
        /// The force file.
        force: PathBuf,
        /// Marker duration in seconds.
        marker_s: f64,
        /// Force duration in seconds.
        force_s: f64,
        /// Allowed difference in seconds.
        tolerance_s: f64,
    },
    /// The recording is valid but cannot be calibrated (no quiet standing, no load, …).
    #[error("{}: cannot calibrate: {reason}", path.display())]
    Calibration {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

impl IngestError {
    /// Shorthand for a [`IngestError::Format`] error.
    pub fn format(
        path: impl Into<PathBuf>,
        location: Location,
        expected: impl Into<String>,
        found: impl Into<String>,
    ) -> Self {
        IngestError::Format {
            path: path.into(),
            location,
            expected: expected.into(),
            found: found.into(),
        }
    }

    /// Shorthand for an [`IngestError::Io`] error.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        IngestError::Io {
            path: path.into(),
            source,
        }
    }
}

impl From<base::fsio::FsError> for IngestError {
    /// A refused read as the readers word it: what was expected of the file, what was found.
    fn from(e: base::fsio::FsError) -> Self {
        use base::fsio::FsError;
        match e {
            FsError::Io { path, source } => IngestError::Io { path, source },
            FsError::NotAFile { path, kind } => {
                IngestError::format(path, Location::File, "a regular file", kind)
            }
            FsError::TooLarge {
                path,
                found,
                max,
                verb,
            } => IngestError::format(
                path,
                Location::File,
                format!(
                    "an input of at most {} MiB (raise `ingest.max_input_mb` for longer recordings)",
                    max >> 20
                ),
                format!(
                    "a file that {verb} {:.1} MiB",
                    found as f64 / (1u64 << 20) as f64
                ),
            ),
            FsError::Gzip { path, after, why } => IngestError::format(
                path,
                Location::File,
                "a complete gzip stream",
                format!("a damaged or truncated gzip stream after {after} bytes of output ({why})"),
            ),
        }
    }
}

/// Result alias for this crate.
pub type Result<T> = std::result::Result<T, IngestError>;

#[cfg(test)]
mod tests {
    use super::*;
    use base::fsio::FsError;

    #[test]
    fn a_refused_read_says_what_was_expected_and_which_setting_raises_the_bound() {
        let big = IngestError::from(FsError::TooLarge {
            path: "t.tsv".into(),
            found: 300 << 20,
            max: 256 << 20,
            verb: "is",
        })
        .to_string();
        assert!(
            big.contains("t.tsv")
                && big.contains("at most 256 MiB")
                && big.contains("ingest.max_input_mb")
                && big.contains("300.0 MiB"),
            "{big}"
        );
        let dir = crate::read_file(std::path::Path::new("/")).unwrap_err();
        assert!(
            matches!(dir, IngestError::Format { .. }) && dir.to_string().contains("a folder"),
            "{dir}"
        );
    }
}
