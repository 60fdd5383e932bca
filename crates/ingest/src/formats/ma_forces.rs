//! Reader of the Motion Analysis (Cortex/EVaRT) `.forces` file: `[Force Data]`, then
//! `NumberOfForcePlates=`, `SampleRate=`, `NumberOfSamples=` lines, a `#Sample FX1 FY1 FZ1 X1 Y1
//! Z1 MZ1 …` label line and tab-separated rows. Forces in N, CoP in mm, the free moment `MZ` in
//! N·mm about the vertical, all in the lab frame of the TRC beside it (usually Y up).

use super::lab::{cop_where_loaded, split_row, Delimiter, LabPlate, VerticalAxis};
use super::table::{after_lines, Cell, End, Table};
use crate::error::{IngestError, Location, Result};
use std::path::Path;

/// Parses the text of a `.forces` file into its plates.
pub fn parse_forces(path: &Path, text: &str) -> Result<Vec<LabPlate>> {
    parse_forces_timed(path, text).map(|(plates, _)| plates)
}

/// [`parse_forces`], with the time of the first row, s: sample `s` is taken at
/// (s − 1) / `SampleRate`, on the clock of the TRC beside it (whose frame 1 is at 0 s).
pub fn parse_forces_timed(path: &Path, text: &str) -> Result<(Vec<LabPlate>, Option<f64>)> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let lines: Vec<&str> = text.split('\n').collect();
    let bad = |line: usize, expected: &str, found: String| {
        IngestError::format(path, Location::Line(line), expected, found)
    };
    if !lines
        .first()
        .is_some_and(|l| l.trim().eq_ignore_ascii_case("[Force Data]"))
    {
        return Err(bad(
            1,
            "a Motion Analysis .forces file starting with `[Force Data]`",
            format!(
                "`{}`",
                lines
                    .first()
                    .map_or("", |l| l.trim())
                    .chars()
                    .take(40)
                    .collect::<String>()
            ),
        ));
    }
    let label_line = lines
        .iter()
        .position(|l| l.starts_with('#'))
        .ok_or_else(|| bad(lines.len(), "a `#Sample FX1 …` label line", "none".into()))?;
    let key = |name: &str| -> Result<f64> {
        let (i, v) = lines[..label_line]
            .iter()
            .enumerate()
            .find_map(|(i, l)| {
                let (k, v) = l.split_once('=')?;
                k.trim().eq_ignore_ascii_case(name).then_some((i, v.trim()))
            })
            .ok_or_else(|| {
                IngestError::format(
                    path,
                    Location::Parameter(name.into()),
                    format!("a `{name}=` line"),
                    "none",
                )
            })?;
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite() && *x > 0.0)
            .ok_or_else(|| {
                bad(
                    i + 1,
                    &format!("a positive number after `{name}=`"),
                    format!("`{v}`"),
                )
            })
    };
    let rate_hz = key("SampleRate")?;
    let samples = key("NumberOfSamples")? as usize;
    let plates = key("NumberOfForcePlates")? as usize;
    let labels = split_row(lines[label_line], Delimiter::Tab)
        .into_iter()
        .map(|l| l.trim().to_string())
        .collect();
    let (body, first_line) = after_lines(text, label_line + 1);
    let table = Table::new(
        path,
        Delimiter::Tab,
        labels,
        label_line + 1,
        body,
        first_line,
        End::File,
    );
    // Wanted columns: the sample index, then per plate FX FY FZ, X Y Z and MZ.
    let mut wanted = vec![(0, Cell::Signal)];
    for k in 1..=plates {
        for name in ["FX", "FY", "FZ", "X", "Y", "Z", "MZ"] {
            wanted.push((table.require(&format!("{name}{k}"))?, Cell::Signal));
        }
    }
    let body = table.read(&wanted)?;
    body.check_steps(path, 0, "sample")?;
    let start_s = body.columns[0].first().map(|s| (s - 1.0) / rate_hz);
    body.check_count(path, samples, "NumberOfSamples")?;
    let mut out: Vec<LabPlate> = (0..plates)
        .map(|k| {
            let at = 1 + 7 * k;
            let force_n = body.vectors(at, 1.0);
            let cop_m = cop_where_loaded(body.vectors(at + 3, 1e3).into_iter().map(Some), &force_n);
            LabPlate {
                name: format!("plate {}", k + 1),
                kind: "Motion Analysis (.forces)".into(),
                rate_hz,
                cop_m,
                torque_nm: body.columns[at + 6]
                    .iter()
                    .map(|mz| [0.0, 0.0, mz / 1e3])
                    .collect(),
                force_n,
            }
        })
        .collect();
    // MZ is about the vertical, which in these files is usually Y: put it on the axis the
    // forces say is vertical.
    if VerticalAxis::Auto.resolve(&out) == VerticalAxis::Y {
        for p in out.iter_mut() {
            for t in p.torque_nm.iter_mut() {
                *t = [0.0, t[2], 0.0];
            }
        }
    }
    Ok((out, start_s))
}

#[cfg(test)]
mod tests {
    use super::*;

    const F: &str = "[Force Data]\nNumberOfForcePlates=1\nSampleRate=450.000000\nNumberOfSamples=2\n#Sample\tFX1\tFY1\tFZ1\tX1\tY1\tZ1\tMZ1\n1\t1.00\t700.00\t2.00\t300.00\t0.00\t200.00\t1000.0\n2\t0.00\t0.00\t0.00\t300.00\t0.00\t200.00\t0.00\n";

    #[test]
    fn reads_plates_in_si() {
        let p = parse_forces(Path::new("x.forces"), F).unwrap();
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].rate_hz, 450.0);
        assert_eq!(p[0].force_n[0], [1.0, 700.0, 2.0]);
        assert_eq!(p[0].cop_m[0], Some([0.3, 0.0, 0.2]));
        assert_eq!(p[0].cop_m[1], None);
        assert_eq!(p[0].torque_nm[0], [0.0, 1.0, 0.0]);
    }

    #[test]
    fn bad_files_name_what_is_wrong() {
        let p = Path::new("x.forces");
        super::super::lab::assert_each_error(
            "x.forces",
            &[
                (F.replace("[Force Data]", "[Forces]"), "line 1"),
                (
                    F.replace("SampleRate=450.000000", "SampleRate=fast"),
                    "line 3",
                ),
                (
                    F.replace("NumberOfSamples=2", "NumberOfSamples=3"),
                    "3 data rows",
                ),
                (F.replace("\tMZ1", "\tM1"), "MZ1"),
                (F.replace("2\t0.00\t0.00", "3\t0.00\t0.00"), "line 7"),
                (F.replace("1\t1.00", "1\tone"), "column 2"),
                (
                    F.replace("NumberOfSamples=2", "NumberOfSamples=1e300"),
                    "data rows",
                ),
                (
                    F.replace("NumberOfForcePlates=1", "NumberOfForcePlates=4000000000"),
                    "FX2",
                ),
            ],
            |t| parse_forces(p, t),
        );
    }
}
