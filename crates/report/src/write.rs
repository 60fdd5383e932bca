//! Atomic output: every file goes to a temporary name in the same folder and is renamed into
//! place, so an interrupted run never leaves a half-written table.

use polars::prelude::*;
use std::path::{Path, PathBuf};

/// Errors while writing outputs.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WriteError {
    /// Filesystem error.
    #[error("{}: cannot write", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// polars failed to serialise a table.
    #[error("{}: cannot write the table", path.display())]
    Polars {
        /// The file.
        path: PathBuf,
        /// The error.
        source: PolarsError,
    },
    /// A figure could not be drawn.
    #[error("{}: {message}", path.display())]
    Figure {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// Writes bytes atomically ([`ingest::fsio::write_atomic`]).
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    ingest::fsio::write_atomic(path, bytes).map_err(|source| WriteError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Runs `write` on a unique temporary file and renames it to `path`
/// ([`ingest::fsio::write_atomic_with`]).
pub fn write_with(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> Result<(), WriteError>,
) -> Result<(), WriteError> {
    let mut inner = None;
    let res = ingest::fsio::write_atomic_with(path, |f| {
        write(f).map_err(|e| {
            let msg = e.to_string();
            inner = Some(e);
            std::io::Error::other(msg)
        })
    });
    match (res, inner) {
        (Ok(()), _) => Ok(()),
        (Err(_), Some(e)) => Err(e),
        (Err(source), None) => Err(WriteError::Io {
            path: path.to_path_buf(),
            source,
        }),
    }
}

/// Writes a table as CSV (header included), atomically.
pub fn write_csv(path: &Path, df: &mut DataFrame) -> Result<(), WriteError> {
    write_with(path, |f| {
        CsvWriter::new(f)
            .include_header(true)
            .finish(df)
            .map_err(|source| WriteError::Polars {
                path: path.to_path_buf(),
                source,
            })
    })
}

/// Writes a table as Parquet (Snappy), atomically.
pub fn write_parquet(path: &Path, df: &mut DataFrame) -> Result<(), WriteError> {
    write_with(path, |f| {
        ParquetWriter::new(f)
            .with_compression(ParquetCompression::Snappy)
            .finish(df)
            .map(|_| ())
            .map_err(|source| WriteError::Polars {
                path: path.to_path_buf(),
                source,
            })
    })
}

/// Writes `<dir>/<name>.csv` and `<dir>/<name>.parquet`.
pub fn write_table(dir: &Path, name: &str, df: &mut DataFrame) -> Result<(), WriteError> {
    write_csv(&dir.join(format!("{name}.csv")), df)?;
    write_parquet(&dir.join(format!("{name}.parquet")), df)
}
