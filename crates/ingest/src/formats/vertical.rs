//! Reader of a plain text of vertical ground reaction forces, the export of many force-only
//! labs: either two columns, time (s) and force (N), under a header line such as
//! `Time[s]<TAB>GRF[N]`, or one column of forces, one per line, whose rate the file does not
//! state (`ingest.force_rate_hz`). Tab, comma, semicolon or space separated. The plate has no
//! geometry and no CoP: such a trial is inspected, exported and (with `ingest.com = "force"`)
//! analysed over a fixed point.

use super::lab::{split_row, Delimiter, LabPlate};
use super::table::{after_lines, Cell, End, Table};
use crate::error::{IngestError, Location, Result};
use std::path::Path;

/// The file's delimiter, from its first line: a tab, comma or semicolon there, else runs of
/// spaces.
fn delimiter(first: &str) -> Delimiter {
    let b = first.as_bytes();
    [
        (b'\t', Delimiter::Tab),
        (b',', Delimiter::Comma),
        (b';', Delimiter::Semicolon),
    ]
    .into_iter()
    .find(|(c, _)| b.contains(c))
    .map_or(Delimiter::Whitespace, |(_, d)| d)
}

/// Whether a text looks like one: its first line is one or two numbers, or a header of one or
/// two names followed by a line of as many numbers; a Vicon Nexus export (its first line a
/// section name) is not one.
pub fn looks_like(text: &str) -> bool {
    if super::nexus::looks_like_nexus(text.as_bytes()) {
        return false;
    }
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let number = |f: &&str| f.trim().parse::<f64>().is_ok();
    let Some(first) = lines.next() else {
        return false;
    };
    let d = delimiter(first);
    let first = split_row(first, d);
    if !(1..=2).contains(&first.len()) {
        return false;
    }
    if first.iter().all(number) {
        return true;
    }
    lines
        .next()
        .map(|l| split_row(l, d))
        .is_some_and(|row| row.len() == first.len() && row.iter().all(number))
}

/// The unit in a column name's brackets (`GRF[N]` → `N`), if any.
fn bracket_unit(name: &str) -> Option<&str> {
    let (_, rest) = name.split_once(['[', '('])?;
    rest.split_once([']', ')']).map(|(u, _)| u.trim())
}

/// Parses the text into its one plate (vertical force only); `rate_hz` is the setting used
/// when the file has no time column.
pub fn parse_vertical(path: &Path, text: &str, rate_hz: Option<f64>) -> Result<Vec<LabPlate>> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let bad = |line: usize, expected: &str, found: String| {
        IngestError::format(path, Location::Line(line), expected, found)
    };
    let Some((first_index, first)) = text
        .split('\n')
        .enumerate()
        .find(|(_, l)| !l.trim().is_empty())
    else {
        return Err(bad(
            1,
            "a column of vertical forces",
            "an empty file".into(),
        ));
    };
    let first_line = first_index + 1;
    let d = delimiter(first);
    let header = split_row(first, d);
    let has_header = header.iter().any(|f| f.trim().parse::<f64>().is_err());
    let columns = header.len();
    if !(1..=2).contains(&columns) {
        return Err(bad(
            first_line,
            "one column (force) or two (time, force)",
            format!("{columns} fields"),
        ));
    }
    let mut scale = 1.0;
    let labels: Vec<String> = if has_header {
        match bracket_unit(header[columns - 1].trim()) {
            None | Some("N") => {}
            Some("kN") => scale = 1e3,
            Some(u) => {
                return Err(bad(
                    first_line,
                    "a force column in N or kN",
                    format!("`{}` ({u})", header[columns - 1]),
                ))
            }
        }
        header.iter().map(|h| h.trim().to_string()).collect()
    } else {
        ["time", "force"][2 - columns..]
            .iter()
            .map(|h| h.to_string())
            .collect()
    };
    // The rows start on the header's next line, or on the first line of a file without one.
    let (body, body_line) = after_lines(text, first_index + usize::from(has_header));
    let table = Table::new(path, d, labels, first_line, body, body_line, End::File);
    let wanted: Vec<(usize, Cell)> = (0..columns).map(|c| (c, Cell::Signal)).collect();
    let body = table.read(&wanted)?;
    let data_line = body.first_line;
    let fz_n: Vec<f64> = body.columns[columns - 1]
        .iter()
        .map(|f| scale * f)
        .collect();
    let rate_hz = if columns == 2 {
        body.rate_of(path, 0)?
    } else {
        rate_hz.ok_or_else(|| {
            IngestError::format(
                path,
                Location::File,
                "a time column, or the rate given with --set ingest.force_rate_hz=…",
                "one column of forces and no rate",
            )
        })?
    };
    if fz_n.len() < 2 {
        return Err(bad(
            data_line,
            "at least two samples",
            format!("{}", fz_n.len()),
        ));
    }
    let n = fz_n.len();
    Ok(vec![LabPlate {
        name: "plate 1".into(),
        kind: "vertical force text".into(),
        rate_hz,
        force_n: fz_n.into_iter().map(|f| [0.0, 0.0, f]).collect(),
        cop_m: vec![None; n],
        torque_nm: vec![[0.0; 3]; n],
    }])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_columns_with_a_header_give_the_rate_from_the_time() {
        let text = "Time[s]\tGRF[N]\n0.0\t-0.0\n0.002\t10.5\n0.004\t700\n";
        assert!(looks_like(text));
        let p = parse_vertical(Path::new("j.txt"), text, None).unwrap();
        assert_eq!(p[0].rate_hz, 500.0);
        assert_eq!(p[0].force_n[2], [0.0, 0.0, 700.0]);
        assert!(p[0].cop_m.iter().all(Option::is_none));
    }

    #[test]
    fn one_column_needs_the_rate_setting() {
        let text = "633.21\n628.46\n640.51\n";
        assert!(looks_like(text));
        let e = parse_vertical(Path::new("g.txt"), text, None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("g.txt") && e.contains("ingest.force_rate_hz"),
            "{e}"
        );
        let p = parse_vertical(Path::new("g.txt"), text, Some(600.0)).unwrap();
        assert_eq!((p[0].rate_hz, p[0].force_n.len()), (600.0, 3));
        assert_eq!(p[0].force_n[1][2], 628.46);
    }

    #[test]
    fn kilonewtons_are_scaled_and_other_units_refused() {
        let p =
            parse_vertical(Path::new("k.csv"), "t (s),Fz (kN)\n0,0.5\n0.01,0.7\n", None).unwrap();
        assert_eq!((p[0].rate_hz, p[0].force_n[1][2]), (100.0, 700.0));
        let e = parse_vertical(Path::new("k.csv"), "t,Fz[BW]\n0,1\n0.01,1\n", None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 1") && e.contains("N or kN"), "{e}");
    }

    #[test]
    fn a_bad_line_is_named() {
        let e = parse_vertical(Path::new("b.txt"), "Time\tF\n0\t1\n0.1\tx\n0.2\t3\n", None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("b.txt") && e.contains("line 3"), "{e}");
        let e = parse_vertical(Path::new("b.txt"), "Time\tF\n0\t1\n0.1\n", None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3") && e.contains("2 fields"), "{e}");
        assert!(!looks_like("Devices\n300\nFP1,,,\n"));
        assert!(!looks_like("a,b,c\n1,2,3\n"));
    }
}
