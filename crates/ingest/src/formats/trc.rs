//! Reader of the TRC marker file (OpenSim, Motion Analysis Cortex/EVaRT): a `PathFileType`
//! line, a line of keys (`DataRate`, `NumFrames`, `NumMarkers`, `Units`, …) and one of their
//! values, the marker names (one per X/Y/Z triplet), the `X1 Y1 Z1 …` line, then tab-separated
//! rows `Frame# Time x y z …` with empty fields for a missing marker. Values are returned in
//! metres in the file's own frame (often Y up; see [`super::lab::VerticalAxis`]).

use super::lab::{split_row, Delimiter};
use super::table::{after_lines, Cell, End, Table};
use super::MarkerData;
use crate::error::{IngestError, Location, Result};
use crate::units::{divisor, Quantity};
use std::path::Path;

/// A TRC file as read.
#[derive(Debug)]
pub struct Trc {
    /// The trajectories.
    pub markers: MarkerData,
    /// The unit the file states.
    pub unit: String,
    /// What the reader noticed.
    pub warnings: Vec<String>,
    /// The `Time` of the first frame, s (when the column holds one).
    pub start_s: Option<f64>,
}

/// Parses the text of a TRC file. A `NumMarkers` that disagrees with the label row, where the
/// labels and the data rows agree with each other (real exporters write such headers), is read
/// by the labels and data, with a warning naming both counts.
pub fn parse_trc(path: &Path, text: &str) -> Result<Trc> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let lines: Vec<&str> = text.split('\n').collect();
    let bad = |line: usize, expected: &str, found: String| {
        IngestError::format(path, Location::Line(line), expected, found)
    };
    if !lines.first().is_some_and(|l| l.starts_with("PathFileType")) {
        return Err(bad(
            1,
            "a TRC file starting with `PathFileType`",
            format!(
                "`{}`",
                lines
                    .first()
                    .map_or("", |l| l.trim_end())
                    .chars()
                    .take(40)
                    .collect::<String>()
            ),
        ));
    }
    if lines.len() < 5 {
        return Err(bad(
            lines.len(),
            "the five TRC header lines",
            "the end of the file".into(),
        ));
    }
    let keys = split_row(lines[1], Delimiter::Tab);
    let values = split_row(lines[2], Delimiter::Tab);
    let value = |key: &str| -> Result<&str> {
        let i = keys
            .iter()
            .position(|k| k.trim().eq_ignore_ascii_case(key))
            .ok_or_else(|| bad(2, &format!("a `{key}` key"), format!("keys {:?}", keys)))?;
        Ok(values.get(i).map_or("", |v| v.trim()))
    };
    let number = |key: &str| -> Result<f64> {
        let v = value(key)?;
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite() && *x >= 0.0)
            .ok_or_else(|| {
                bad(
                    3,
                    &format!("a non-negative number for `{key}`"),
                    format!("`{v}`"),
                )
            })
    };
    let rate_hz = number("DataRate")?;
    if !(rate_hz > 0.0) {
        return Err(bad(3, "a positive `DataRate`", format!("{rate_hz}")));
    }
    let frames = number("NumFrames")? as usize;
    let stated = number("NumMarkers")? as usize;
    let unit = value("Units")?.to_string();
    let div = divisor(Quantity::Length, &unit).ok_or_else(|| {
        bad(
            3,
            &format!("`Units` of {}", Quantity::Length.known()),
            format!("`{unit}`"),
        )
    })?;
    let names: Vec<String> = split_row(lines[3], Delimiter::Tab)
        .into_iter()
        .skip(2)
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(String::from)
        .collect();
    // Capacities come from the file's own length, never from its header's counts.
    let mut warnings = Vec::new();
    let n = names.len();
    if n != stated {
        // The widest of the first data rows (trailing empty fields aside: gaps) must fit the
        // labels.
        let width = lines
            .iter()
            .skip(5)
            .filter(|l| !l.trim().is_empty())
            .take(200)
            .map(|l| {
                let f = split_row(l, Delimiter::Tab);
                f.iter()
                    .rposition(|x| !x.trim().is_empty())
                    .map_or(0, |i| i + 1)
            })
            .max()
            .unwrap_or(0);
        if n == 0 || width > 2 + 3 * n || width <= 2 + 3 * (n - 1) {
            return Err(bad(
                4,
                &format!("{stated} marker names (NumMarkers)"),
                format!("{n}, and data rows of {width} fields"),
            ));
        }
        warnings.push(format!(
            "{}: NumMarkers says {stated}, the label row and the data hold {n} markers: {n} read",
            path.display()
        ));
    }
    // Data rows: after the `X1 Y1 Z1` line; markers' empty cells are gaps.
    let mut labels = vec!["Frame#".to_string(), "Time".to_string()];
    for name in &names {
        labels.extend(["X", "Y", "Z"].map(|a| format!("{name} {a}")));
    }
    let (body, first_line) = after_lines(text, 5);
    let table = Table::new(path, Delimiter::Tab, labels, 4, body, first_line, End::File);
    let mut wanted = vec![(0, Cell::Signal), (1, Cell::Signal)];
    wanted.extend((2..2 + 3 * n).map(|c| (c, Cell::Gap)));
    let body = table.read(&wanted)?;
    body.check_steps(path, 0, "frame")?;
    if n > 0 {
        body.check_count(path, frames, "NumFrames")?;
    }
    let start_s = body.columns[1].first().copied();
    let positions_m = (0..n).map(|m| body.triplets(2 + 3 * m, div)).collect();
    Ok(Trc {
        markers: MarkerData {
            path: path.to_path_buf(),
            rate_hz,
            names,
            positions_m,
        },
        unit,
        warnings,
        start_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRC: &str = "PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n100.00\t100.00\t2\t2\tmm\nFrame#\tTime\tA\t\t\tB\t\t\nX1\tY1\tZ1\tX2\tY2\tZ2\n\n1\t0.000\t1\t2\t3\t\t\t\n2\t0.010\t4\t5\t6\t7\t8\t9\n";

    #[test]
    fn reads_names_units_and_gaps() {
        let Trc {
            markers: m,
            unit,
            warnings,
            start_s,
        } = parse_trc(Path::new("x.trc"), TRC).unwrap();
        assert_eq!(start_s, Some(0.0));
        assert!(warnings.is_empty());
        // A header count the labels and data disagree with is read by them, with a warning.
        let Trc {
            markers: m3,
            warnings: w,
            ..
        } = parse_trc(Path::new("x.trc"), &TRC.replace("\t2\tmm", "\t28\tmm")).unwrap();
        assert_eq!(m3.names.len(), 2);
        assert!(
            w[0].contains("NumMarkers says 28") && w[0].contains("2 markers"),
            "{w:?}"
        );
        assert_eq!(unit, "mm");
        assert_eq!(m.names, ["A", "B"]);
        assert_eq!(m.rate_hz, 100.0);
        assert_eq!(m.positions_m[0][1], Some([0.004, 0.005, 0.006]));
        assert_eq!(m.positions_m[1][0], None);
    }

    #[test]
    fn bad_files_name_the_line() {
        let p = Path::new("x.trc");
        super::super::lab::assert_each_error(
            "x.trc",
            &[
                (TRC.replace("\tmm\n", "\tfeet\n"), "line 3"),
                (TRC.replace("2\t0.010", "3\t0.010"), "line 8"),
                (TRC.replace("\t7\t", "\tseven\t"), "column 6"),
                (TRC.replace("2\t2\tmm", "3\t2\tmm"), "NumFrames"),
                (TRC.replace("PathFileType", "Path"), "line 1"),
                (TRC.replace("\tB\t", "\t\t"), "line 4"),
                (
                    TRC.replace("100.00\t2\t2", "100.00\t99999999999999\t2"),
                    "NumFrames",
                ),
            ],
            |t| parse_trc(p, t),
        );
    }
}
