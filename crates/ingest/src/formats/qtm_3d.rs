//! Reader of the Qualisys QTM TSV 3D export (`NAME.tsv`, `.tsv.gz`): marker trajectories in mm.

use super::text::{data_rows, field_value, fields, read_text, tab_fields, Header, RowOrder};
use super::MarkerData;
use crate::error::{IngestError, Location, Result};
use std::path::Path;

/// Reads a QTM 3D TSV export (with or without the column row and Frame/Time columns; CRLF ok).
///
/// Missing samples are empty fields or all three coordinates exactly 0.000.
pub fn read_markers(path: &Path) -> Result<MarkerData> {
    let text = read_text(path)?;
    parse_markers(path, &text)
}

/// Parses the text of a QTM 3D TSV export (see [`read_markers`]).
pub fn parse_markers(path: &Path, text: &str) -> Result<MarkerData> {
    let header = Header::parse(text);
    if header.lines.is_empty() {
        return Err(IngestError::format(
            path,
            Location::Line(1),
            "QTM header lines (`NO_OF_FRAMES<TAB>n`, …)",
            "data or nothing at the start of the file",
        ));
    }
    if header.get("NO_OF_SAMPLES").is_some() && header.get("MARKER_NAMES").is_none() {
        return Err(IngestError::format(
            path,
            Location::Parameter("MARKER_NAMES".into()),
            "a QTM 3D marker export",
            "a force export (NO_OF_SAMPLES, no MARKER_NAMES); pass it as the force file",
        ));
    }
    let frames = header.count(path, "NO_OF_FRAMES")?;
    let n_markers = header.count(path, "NO_OF_MARKERS")?;
    let rate_hz = header.number(path, "FREQUENCY")?;
    if rate_hz <= 0.0 {
        let l = header.required(path, "FREQUENCY")?;
        return Err(IngestError::format(
            path,
            Location::Line(l.line),
            "a positive FREQUENCY",
            format!("{rate_hz}"),
        ));
    }
    let names = marker_names(path, &header, n_markers)?;
    let mut rows = data_rows(text, &header).peekable();
    let lead = leading_columns(&mut rows, n_markers);
    let (positions_m, n_rows) = read_rows(path, text, rows, lead, n_markers, frames)?;
    if n_rows != frames {
        return Err(IngestError::format(
            path,
            Location::Parameter("NO_OF_FRAMES".into()),
            format!("{frames} data rows (NO_OF_FRAMES)"),
            format!("{n_rows} rows; the file may be truncated"),
        ));
    }
    if frames == 0 {
        return Err(IngestError::format(
            path,
            Location::File,
            "at least one frame of marker data",
            "none",
        ));
    }
    Ok(MarkerData {
        path: path.to_path_buf(),
        rate_hz,
        names,
        positions_m,
    })
}

/// MARKER_NAMES, checked against NO_OF_MARKERS.
fn marker_names(path: &Path, header: &Header, n_markers: usize) -> Result<Vec<String>> {
    let names_line = header.required(path, "MARKER_NAMES")?;
    let names: Vec<String> = names_line
        .values
        .iter()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect();
    if names.len() != n_markers {
        return Err(IngestError::format(
            path,
            Location::Line(names_line.line),
            format!("{n_markers} marker names (NO_OF_MARKERS)"),
            format!("{} names", names.len()),
        ));
    }
    Ok(names)
}

/// How many leading columns (Frame, Time) the data rows have, consuming the optional column row
/// (`Frame Time NAME X …` or `NAME X …`); without one, the first row's field count tells.
fn leading_columns<'a>(
    rows: &mut std::iter::Peekable<impl Iterator<Item = (usize, &'a str)>>,
    n_markers: usize,
) -> usize {
    // Optional column row: `Frame Time NAME X NAME Y …` or just `NAME X …`.
    let mut lead = None;
    if let Some(&(_, first)) = rows.peek() {
        let first_field = fields(first).next().unwrap_or("").trim();
        if !first_field.is_empty() && first_field.parse::<f64>().is_err() {
            let cols: Vec<&str> = fields(first).collect();
            lead = Some(if cols[0].trim() == "Frame" {
                if cols.get(1).map(|c| c.trim()) == Some("Time") {
                    2
                } else {
                    1
                }
            } else {
                0
            });
            rows.next();
        }
    }
    // Without a column row, the field count of the first row tells whether Frame/Time are there.
    match lead {
        Some(l) => l,
        None => match rows.peek() {
            Some(&(_, first)) => {
                let n = count_fields(first);
                if n >= 3 * n_markers + 2 {
                    2
                } else {
                    0
                }
            }
            None => 0,
        },
    }
}

/// Positions per marker, per frame (m; `None` where missing).
type Tracks = Vec<Vec<Option<[f64; 3]>>>;

/// Marker positions per marker and frame (m), and the number of rows read: frames in order
/// ([`RowOrder`]), missing samples as empty fields or all three coordinates 0.
fn read_rows<'a>(
    path: &Path,
    text: &str,
    rows: impl Iterator<Item = (usize, &'a str)>,
    lead: usize,
    n_markers: usize,
    frames: usize,
) -> Result<(Tracks, usize)> {
    let width = lead + 3 * n_markers;
    // The header's counts are untrusted: no more values than the text can hold.
    let cap = frames.min(text.len() / (6 * n_markers.max(1)) + 1);
    let mut positions_m: Vec<Vec<Option<[f64; 3]>>> = (0..n_markers.min(text.len()))
        .map(|_| Vec::with_capacity(cap))
        .collect();
    let mut n_rows = 0usize;
    let mut order = RowOrder::default();
    for (line, row) in rows {
        let mut fields = tab_fields(row);
        let mut count = order.check(path, line, &mut fields, lead)?;
        // Three fields a marker (x, y, z in mm; 1-based columns after the leading ones), read
        // as a triple so that the coordinates stay in registers.
        'markers: for (m, track) in positions_m.iter_mut().enumerate() {
            let mut xyz = [None; 3];
            for (k, v) in xyz.iter_mut().enumerate() {
                let Some(scanned) = fields.next() else {
                    break 'markers; // too few fields: counted below
                };
                count += 1;
                *v = field_value(path, line, lead + 3 * m + k + 1, scanned)?;
            }
            track.push(match xyz {
                [Some(x), Some(y), Some(z)] if [x, y, z] != [0.0; 3] => {
                    Some([x / 1000.0, y / 1000.0, z / 1000.0])
                }
                _ => None,
            });
        }
        for (col, scanned) in (width..).zip(fields) {
            count += 1;
            if scanned.0.trim().is_empty() && col == width {
                continue; // a trailing tab
            }
            return Err(IngestError::format(
                path,
                Location::Line(line),
                format!("{width} tab-separated fields"),
                format!("{} fields", row.split('\t').count()),
            ));
        }
        let counted = if count == width + 1 && row.ends_with('\t') {
            width
        } else {
            count
        };
        if counted != width {
            return Err(IngestError::format(
                path,
                Location::Line(line),
                format!("{width} tab-separated fields"),
                format!("{count} fields"),
            ));
        }
        n_rows += 1;
    }
    Ok((positions_m, n_rows))
}

fn count_fields(row: &str) -> usize {
    let n = row.split('\t').count();
    if row.ends_with('\t') {
        n - 1
    } else {
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "NO_OF_FRAMES\t3\nNO_OF_CAMERAS\t10\nNO_OF_MARKERS\t2\nFREQUENCY\t100\nNO_OF_ANALOG\t0\nANALOG_FREQUENCY\t0\nDESCRIPTION\t--\nTIME_STAMP\t2026-01-01, 10:00:00\nDATA_INCLUDED\t3D\nMARKER_NAMES\tA\tB\nTRAJECTORY_TYPES\tMeasured\tMeasured\n";

    #[test]
    fn reads_with_column_row_and_frame_time() {
        let text = format!("{HEAD}Frame\tTime\tA X\tA Y\tA Z\tB X\tB Y\tB Z\n1\t0.00\t1\t2\t3\t4\t5\t6\n2\t0.01\t\t\t\t4\t5\t6\n3\t0.02\t0.000\t0.000\t0.000\t7\t8\t9\n");
        let m = parse_markers(Path::new("t.tsv"), &text).unwrap();
        assert_eq!(m.names, vec!["A", "B"]);
        assert_eq!(m.frames(), 3);
        assert_eq!(m.positions_m[0][0], Some([0.001, 0.002, 0.003]));
        assert_eq!(m.positions_m[0][1], None);
        assert_eq!(m.positions_m[0][2], None);
        assert_eq!(m.positions_m[1][2], Some([0.007, 0.008, 0.009]));
    }

    #[test]
    fn reads_without_column_row_or_frame_time_and_crlf() {
        let text = format!("{HEAD}1\t2\t3\t4\t5\t6\r\n1\t2\t3\t4\t5\t6\r\n1\t2\t3\t4\t5\t6\r\n")
            .replace('\n', "\r\n")
            .replace("\r\r\n", "\r\n");
        let m = parse_markers(Path::new("t.tsv"), &text).unwrap();
        assert_eq!(m.frames(), 3);
        assert_eq!(m.positions_m[1][1], Some([0.004, 0.005, 0.006]));
        // Without column row but with Frame/Time
        let text2 = format!(
            "{HEAD}1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\n3\t0.02\t1\t2\t3\t4\t5\t6\n"
        );
        let m2 = parse_markers(Path::new("t.tsv"), &text2).unwrap();
        assert_eq!(m2.positions_m[0][2], Some([0.001, 0.002, 0.003]));
    }

    #[test]
    fn shuffled_duplicated_or_missing_rows_are_refused() {
        let row = |f: u32, t: &str| format!("{f}\t{t}\t1\t2\t3\t4\t5\t6\n");
        for (rows, what) in [
            ([row(1, "0"), row(3, "0.02"), row(2, "0.01")], "frame 3"),
            ([row(1, "0"), row(1, "0"), row(2, "0.01")], "frame 1"),
            ([row(1, "0"), row(2, "0.01"), row(4, "0.03")], "frame 4"),
        ] {
            let text = format!("{HEAD}{}", rows.concat());
            let e = parse_markers(Path::new("t.tsv"), &text)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("t.tsv") && e.contains("line 1") && e.contains(what),
                "{e}"
            );
        }
        // Frame numbers in order but time going back.
        let text = format!("{HEAD}{}{}{}", row(1, "0"), row(2, "0.01"), row(3, "0.005"));
        let e = parse_markers(Path::new("t.tsv"), &text)
            .unwrap_err()
            .to_string();
        assert!(e.contains("out of order"), "{e}");
    }

    #[test]
    fn truncated_file_is_an_error() {
        let text = format!("{HEAD}1\t2\t3\t4\t5\t6\n1\t2\t3\t4\t5\t6\n");
        let e = parse_markers(Path::new("t.tsv"), &text)
            .unwrap_err()
            .to_string();
        assert!(e.contains("3 data rows") && e.contains("2 rows"), "{e}");
    }

    #[test]
    fn wrong_field_count_names_the_line() {
        let text = format!("{HEAD}1\t2\t3\t4\t5\t6\n1\t2\t3\t4\t5\n1\t2\t3\t4\t5\t6\n");
        let e = parse_markers(Path::new("t.tsv"), &text)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 13") && e.contains("6 tab-separated fields"),
            "{e}"
        );
    }

    #[test]
    fn long_rows_are_refused_and_gaps_zeros_and_a_trailing_tab_read() {
        let long = format!("{HEAD}1\t2\t3\t4\t5\t6\n1\t2\t3\t4\t5\t6\t7\n1\t2\t3\t4\t5\t6\n");
        let e = parse_markers(Path::new("t.tsv"), &long)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 13") && e.contains("6 tab-separated fields") && e.contains("7 fields"),
            "{e}"
        );
        // An empty coordinate and an all-zero marker are gaps; a trailing tab is no field.
        let text = format!("{HEAD}1\t\t3\t4\t5\t6\n0\t0\t0\t4\t5000\t6\t\n7\t8\t9\t1\t2\t3\n");
        let m = parse_markers(Path::new("t.tsv"), &text).unwrap();
        assert_eq!(
            m.positions_m[0],
            vec![None, None, Some([0.007, 0.008, 0.009])]
        );
        assert_eq!(
            m.positions_m[1],
            vec![
                Some([0.004, 0.005, 0.006]),
                Some([0.004, 5.0, 0.006]),
                Some([0.001, 0.002, 0.003])
            ]
        );
    }

    #[test]
    fn non_numeric_and_nan_fields_name_line_and_column() {
        let text = format!("{HEAD}1\t2\t3\t4\t5\t6\n1\t2\tx\t4\t5\t6\n1\t2\t3\t4\t5\t6\n");
        let e = parse_markers(Path::new("t.tsv"), &text)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 13") && e.contains("column 3") && e.contains("`x`"),
            "{e}"
        );
        let text = format!("{HEAD}1\t2\t3\t4\t5\t6\n1\t2\tNaN\t4\t5\t6\n1\t2\t3\t4\t5\t6\n");
        assert!(parse_markers(Path::new("t.tsv"), &text).is_err());
    }

    #[test]
    fn missing_header_key_is_named() {
        let text = HEAD.replace("FREQUENCY\t100\n", "") + "1\t2\t3\t4\t5\t6\n";
        let e = parse_markers(Path::new("t.tsv"), &text)
            .unwrap_err()
            .to_string();
        assert!(e.contains("FREQUENCY"), "{e}");
    }

    #[test]
    fn a_force_export_is_recognised() {
        let text = "NO_OF_SAMPLES\t2\nFREQUENCY\t1000\n1\t0\t0\t0\t0\t0\t0\t0\t0\t0\t0\n";
        let e = parse_markers(Path::new("t.tsv"), text)
            .unwrap_err()
            .to_string();
        assert!(e.contains("force export"), "{e}");
    }
}
