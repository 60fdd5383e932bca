//! `legspring export`: a recording sample by sample, as legspring sees it before any fitting.
//! Per plate the signals as stored (plate frame, moments about the sensor origin) and the
//! plate's CoP in the lab; when the trial calibrates, the combined zeroed lab-frame force, the
//! combined CoP, the CoM, the leg length, F∥, F⊥ and an in-contact flag. Units in column names.
//! A recording without plates comes out as its points, frame by frame.

use crate::write::{write_table, WriteError};
use ingest::{Recording, Trial};
use polars::prelude::*;
use std::path::Path;

/// Output format of an export, from the file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    /// `.csv`
    Csv,
    /// `.parquet`
    Parquet,
}

impl ExportFormat {
    /// The format a path's extension names (`None` for anything but `.csv` and `.parquet`).
    pub fn of(path: &Path) -> Option<ExportFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "csv" => Some(ExportFormat::Csv),
            "parquet" => Some(ExportFormat::Parquet),
            _ => None,
        }
    }
}

fn f(name: String, v: Vec<Option<f64>>) -> Column {
    Column::new(name.into(), v)
}

/// The sample-by-sample table. `contact_threshold_bw` sets the in-contact flag: vertical GRF at
/// or above this fraction of body weight (unfiltered, after zeroing). `cop_min_force_n` is the
/// force below which a plate's CoP is undefined.
pub fn trial_frame(
    rec: &Recording,
    trial: Option<&Trial>,
    contact_threshold_bw: f64,
    cop_min_force_n: f64,
) -> PolarsResult<DataFrame> {
    if rec.plates.is_empty() {
        return points_frame(rec);
    }
    let n = rec.plates.iter().map(|p| p.samples()).max().unwrap_or(0);
    let rate = rec.plates.first().map_or(1.0, |p| p.rate_hz);
    let mut cols = vec![f(
        "time_s".into(),
        (0..n).map(|i| Some(i as f64 / rate)).collect(),
    )];
    for (k, p) in rec.plates.iter().enumerate() {
        let pre = format!("plate{}", k + 1);
        let get = |v: &Vec<[f64; 3]>, i: usize, c: usize| v.get(i).map(|x| x[c]);
        for (c, axis) in ["x", "y", "z"].iter().enumerate() {
            cols.push(f(
                format!("{pre}_f{axis}_n"),
                (0..n).map(|i| get(&p.force_n, i, c)).collect(),
            ));
        }
        for (c, axis) in ["x", "y", "z"].iter().enumerate() {
            cols.push(f(
                format!("{pre}_m{axis}_nm"),
                (0..n).map(|i| get(&p.moment_nm, i, c)).collect(),
            ));
        }
        let cop = p.cop_lab_m(cop_min_force_n);
        for (c, axis) in ["x", "y"].iter().enumerate() {
            cols.push(f(
                format!("{pre}_cop_{axis}_m"),
                (0..n)
                    .map(|i| cop.get(i).copied().flatten().map(|p| p[c]))
                    .collect(),
            ));
        }
    }
    if let Some(t) = trial {
        let vec3 = |name: &str, v: &dyn Fn(usize) -> Option<[f64; 3]>, cols: &mut Vec<Column>| {
            for (c, axis) in ["x", "y", "z"].iter().enumerate() {
                cols.push(f(
                    format!("{name}_{axis}_{}", if name == "grf" { "n" } else { "m" }),
                    (0..n).map(|i| v(i).map(|p| p[c])).collect(),
                ));
            }
        };
        vec3("grf", &|i| t.force_n.get(i).copied(), &mut cols);
        vec3("cop", &|i| t.cop_m.get(i).copied().flatten(), &mut cols);
        let kin = t.kinematics.as_ref();
        vec3(
            "com",
            &|i| kin.and_then(|k| k.com_m.get(i).copied().flatten()),
            &mut cols,
        );
        let series = |pick: fn(&ingest::Kinematics) -> &Vec<Option<f64>>| -> Vec<Option<f64>> {
            (0..n)
                .map(|i| kin.and_then(|k| pick(k).get(i).copied().flatten()))
                .collect()
        };
        cols.push(f("leg_length_m".into(), series(|k| &k.leg_length_m)));
        cols.push(f("leg_force_n".into(), series(|k| &k.leg_force_n)));
        cols.push(f(
            "perpendicular_force_n".into(),
            series(|k| &k.perpendicular_force_n),
        ));
        let threshold_n = contact_threshold_bw * t.body_weight_n;
        cols.push(Column::new(
            "in_contact".into(),
            (0..n)
                .map(|i| t.force_n.get(i).map(|f| f[2] >= threshold_n))
                .collect::<Vec<Option<bool>>>(),
        ));
    }
    DataFrame::new(n, cols)
}

/// A recording without plates: its points frame by frame, `<label>_x_m` … (gaps empty).
fn points_frame(rec: &Recording) -> PolarsResult<DataFrame> {
    let Some(m) = rec.points.as_ref() else {
        return DataFrame::new(0, vec![f("time_s".into(), Vec::new())]);
    };
    let n = m.frames();
    let mut cols = vec![f(
        "time_s".into(),
        (0..n).map(|i| Some(i as f64 / m.rate_hz)).collect(),
    )];
    let mut seen = std::collections::HashSet::new();
    for (j, (label, track)) in m.names.iter().zip(&m.positions_m).enumerate() {
        // Column names must be unique: an empty or repeated label is named by its index.
        let name = if label.is_empty() || !seen.insert(label.clone()) {
            format!("point{}", j + 1)
        } else {
            label.clone()
        };
        for (c, axis) in ["x", "y", "z"].iter().enumerate() {
            cols.push(f(
                format!("{name}_{axis}_m"),
                track.iter().map(|p| p.map(|p| p[c])).collect(),
            ));
        }
    }
    DataFrame::new(n, cols)
}

/// Writes the export to `path` (`.csv` or `.parquet`), atomically.
pub fn write_export(path: &Path, df: &mut DataFrame) -> Result<(), WriteError> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "export".into());
    match ExportFormat::of(path) {
        Some(ExportFormat::Csv) => crate::write::write_csv(&dir.join(format!("{stem}.csv")), df),
        Some(ExportFormat::Parquet) => {
            crate::write::write_parquet(&dir.join(format!("{stem}.parquet")), df)
        }
        None => write_table(dir, &stem, df, true),
    }?;
    crate::write::sync_written(dir)
}
