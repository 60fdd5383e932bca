//! Reader of the Qualisys QTM TSV 3D export (`NAME.tsv`, `.tsv.gz`): marker trajectories in mm.

use super::table::Cell;
use super::text::{fields, qtm_points, qtm_table, read_text, Header};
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
    let (positions_m, n_rows) = read_rows(path, text, &header, &names)?;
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

/// How many leading columns (Frame, Time) the data rows have, and whether the first line
/// after the header is the optional column row (`Frame Time NAME X …` or `NAME X …`); without
/// one, the first row's field count tells.
fn leading_columns(first: Option<&str>, n_markers: usize) -> (usize, bool) {
    let Some(first) = first else {
        return (0, false);
    };
    let cols: Vec<&str> = fields(first).map(str::trim).collect();
    if !cols[0].is_empty() && cols[0].parse::<f64>().is_err() {
        let lead = match (cols[0], cols.get(1).copied()) {
            ("Frame", Some("Time")) => 2,
            ("Frame", _) => 1,
            _ => 0,
        };
        return (lead, true);
    }
    let n = cols.len() - usize::from(cols.last() == Some(&""));
    (if n >= 3 * n_markers + 2 { 2 } else { 0 }, false)
}

/// Positions per marker, per frame (m; `None` where missing).
type Tracks = Vec<Vec<Option<[f64; 3]>>>;

/// Marker positions per marker and frame (m), and the number of rows read, through the one
/// table reader ([`Table`]): frames in order, times increasing, missing samples as empty
/// fields or all three coordinates 0 (QTM writes a gap as zeros).
fn read_rows(
    path: &Path,
    text: &str,
    header: &Header,
    names: &[String],
) -> Result<(Tracks, usize)> {
    let body = &text[header.data_offset..];
    let first = body.split('\n').next().filter(|l| !l.trim().is_empty());
    let (lead, column_row) = leading_columns(first, names.len());
    let mut labels: Vec<String> = ["Frame", "Time"][..lead]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for name in names {
        labels.extend(["X", "Y", "Z"].map(|a| format!("{name} {a}")));
    }
    let table = qtm_table(path, text, header, labels, column_row);
    let mut wanted: Vec<(usize, Cell)> = (0..lead).map(|c| (c, Cell::Signal)).collect();
    wanted.extend((lead..lead + 3 * names.len()).map(|c| (c, Cell::Gap)));
    let rows = table.read(&wanted)?;
    rows.check_lead(path, lead, "frame")?;
    let tracks = (0..names.len())
        .map(|m| qtm_points(&rows, lead + 3 * m, 1000.0))
        .collect();
    Ok((tracks, rows.rows()))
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
            e.contains("line 13") && e.contains("6 fields") && e.contains("cut short"),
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
            e.contains("line 13") && e.contains("6 fields") && e.contains("`7` in field 7"),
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
