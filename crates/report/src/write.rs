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

/// Writes bytes atomically, as [`write_with`] does.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    use std::io::Write;
    write_with(path, |f| {
        f.write_all(bytes).map_err(|source| WriteError::Io {
            path: path.to_path_buf(),
            source,
        })
    })
}

/// Syncs what this module wrote under `dir` to disk, once ([`base::fsio::sync_filesystem`]).
pub fn sync_written(dir: &Path) -> Result<(), WriteError> {
    base::fsio::sync_filesystem(dir).map_err(|source| WriteError::Io {
        path: dir.to_path_buf(),
        source,
    })
}

/// Runs `write` on a unique temporary file and renames it to `path`, the sync deferred to the
/// end of the report ([`base::fsio::write_atomic_with`]).
pub fn write_with(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> Result<(), WriteError>,
) -> Result<(), WriteError> {
    let mut inner = None;
    let res = base::fsio::write_atomic_with(path, base::fsio::Durability::Deferred, |f| {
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

/// Writes `df` as CSV to `w` ([`crate::csv::write_csv`]), with the header line when `header`.
fn put_csv(
    w: &mut impl std::io::Write,
    path: &Path,
    df: &mut DataFrame,
    header: bool,
) -> Result<(), WriteError> {
    crate::csv::write_csv(df, header, w).map_err(|source| WriteError::Polars {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes a table as CSV (header included), atomically.
pub fn write_csv(path: &Path, df: &mut DataFrame) -> Result<(), WriteError> {
    write_with(path, |f| put_csv(f, path, df, true))
}

/// The Parquet writer every table goes through (Snappy), so whole and batched tables agree;
/// `schema` is the table's. The Arrow schema stored beside the Parquet one (which readers
/// follow for the column types) uses the oldest Arrow types, `large_string` rather than
/// `string_view`: pyarrow before 15 (and pandas on it) cannot read a file that names the view
/// types ("Unrecognized type: 24"). The values stored are the same either way.
fn parquet_writer<W: std::io::Write>(w: W, schema: &Schema) -> ParquetWriter<W> {
    let arrow = schema.to_arrow(CompatLevel::oldest());
    let kv = polars_parquet::write::schema_to_metadata_key(&arrow);
    ParquetWriter::new(w)
        .with_compression(ParquetCompression::Snappy)
        .with_key_value_metadata(Some(KeyValueMetadata::from_static(vec![(
            kv.key,
            kv.value.unwrap_or_default(),
        )])))
}

/// Writes a table as Parquet (Snappy), atomically.
pub fn write_parquet(path: &Path, df: &mut DataFrame) -> Result<(), WriteError> {
    write_with(path, |f| {
        parquet_writer(f, &df.schema().clone())
            .finish(df)
            .map(|_| ())
            .map_err(|source| WriteError::Polars {
                path: path.to_path_buf(),
                source,
            })
    })
}

/// The rows polars' Parquet writer puts in each row group of a single-chunk table of `rows`
/// rows (`ParquetWriter::finish`, polars 0.55: groups of at most 512² rows are asked for; a
/// table of n ≥ 2 such sizes is split into n groups of ⌊rows/n⌋, the last taking the rest).
/// Writing a table in these batches gives the same file as writing it whole.
pub fn row_groups(rows: usize) -> Vec<std::ops::Range<usize>> {
    const ROW_GROUP: usize = 512 * 512;
    let n = (rows / ROW_GROUP).max(1);
    let size = (rows / n).max(1);
    (0..n)
        .map(|k| k * size..if k + 1 == n { rows } else { (k + 1) * size })
        .collect()
}

/// Writes `<dir>/<name>.parquet` and, with `csv`, `<dir>/<name>.csv` from a table built a batch
/// of rows at a time (`batch` builds the rows of a range), one batch in memory at once; the
/// files are the same as [`write_table`] writes for the whole table (each atomically).
pub fn write_table_batched(
    dir: &Path,
    name: &str,
    rows: usize,
    csv: bool,
    batch: impl Fn(std::ops::Range<usize>) -> PolarsResult<DataFrame>,
) -> Result<(), WriteError> {
    let (csv_path, pq_path) = (
        dir.join(format!("{name}.csv")),
        dir.join(format!("{name}.parquet")),
    );
    if !csv {
        return write_parquet_batched(&pq_path, rows, None, &batch);
    }
    write_with(&csv_path, |f| {
        write_parquet_batched(&pq_path, rows, Some((f, &csv_path)), &batch)
    })
}

/// The Parquet file of a table built batch by batch, each batch also appended to `csv` (its
/// file and path) when given.
fn write_parquet_batched(
    pq_path: &Path,
    rows: usize,
    mut csv: Option<(&mut std::fs::File, &Path)>,
    batch: &impl Fn(std::ops::Range<usize>) -> PolarsResult<DataFrame>,
) -> Result<(), WriteError> {
    let polars_err = |path: &Path| {
        let path = path.to_path_buf();
        move |source| WriteError::Polars { path, source }
    };
    {
        write_with(pq_path, |pq| {
            let mut writer = None;
            for (k, range) in row_groups(rows).into_iter().enumerate() {
                let mut df = batch(range).map_err(polars_err(pq_path))?;
                if let Some((f, path)) = csv.as_mut() {
                    put_csv(f, path, &mut df, k == 0)?;
                }
                if writer.is_none() {
                    writer = Some(
                        parquet_writer(&mut *pq, df.schema())
                            .batched(df.schema())
                            .map_err(polars_err(pq_path))?,
                    );
                }
                if let Some(w) = writer.as_mut() {
                    w.write_batch(&df).map_err(polars_err(pq_path))?;
                }
            }
            if let Some(w) = writer {
                w.finish().map_err(polars_err(pq_path))?;
            }
            Ok(())
        })
    }
}

/// Writes `<dir>/<name>.parquet` and, with `csv`, `<dir>/<name>.csv`.
pub fn write_table(
    dir: &Path,
    name: &str,
    df: &mut DataFrame,
    csv: bool,
) -> Result<(), WriteError> {
    if csv {
        write_csv(&dir.join(format!("{name}.csv")), df)?;
    }
    write_parquet(&dir.join(format!("{name}.parquet")), df)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_groups_cover_the_rows_as_polars_splits_them() {
        assert_eq!(row_groups(10), vec![0..10]);
        assert_eq!(row_groups(524_287), vec![0..524_287]);
        assert_eq!(row_groups(524_288), vec![0..262_144, 262_144..524_288]);
        assert_eq!(
            row_groups(800_001),
            vec![0..266_667, 266_667..533_334, 533_334..800_001]
        );
    }

    /// Written in batches, a table of three row groups gives the same CSV and Parquet bytes as
    /// written whole.
    #[test]
    fn a_table_written_in_batches_is_the_table_written_whole() {
        let rows = 800_001;
        let table = |r: std::ops::Range<usize>| {
            let x: Vec<Option<f64>> = r
                .clone()
                .map(|i| (i % 7 != 0).then(|| (i as f64).sqrt() / 3.0))
                .collect();
            let label: Vec<&str> = r.clone().map(|i| ["S01", "S02"][i % 2]).collect();
            let n: Vec<u32> = r.clone().map(|i| i as u32).collect();
            DataFrame::new(
                r.len(),
                vec![
                    Column::new("label".into(), label),
                    Column::new("n".into(), n),
                    Column::new("x".into(), x),
                ],
            )
        };
        let d = std::env::temp_dir().join(format!("legspring-batched-{}", std::process::id()));
        let (whole, parts) = (d.join("whole"), d.join("parts"));
        std::fs::create_dir_all(&whole).unwrap();
        std::fs::create_dir_all(&parts).unwrap();
        write_table(&whole, "t", &mut table(0..rows).unwrap(), true).unwrap();
        write_table_batched(&parts, "t", rows, true, table).unwrap();
        // Without its CSV copy the Parquet file is the same.
        let bare = d.join("bare");
        std::fs::create_dir_all(&bare).unwrap();
        write_table_batched(&bare, "t", rows, false, table).unwrap();
        assert!(!bare.join("t.csv").exists());
        assert_eq!(
            std::fs::read(bare.join("t.parquet")).unwrap(),
            std::fs::read(whole.join("t.parquet")).unwrap()
        );
        for f in ["t.csv", "t.parquet"] {
            let (a, b) = (
                std::fs::read(whole.join(f)).unwrap(),
                std::fs::read(parts.join(f)).unwrap(),
            );
            assert!(a == b, "{f}: {} vs {} bytes", a.len(), b.len());
        }
        let _ = std::fs::remove_dir_all(&d);
    }
}
