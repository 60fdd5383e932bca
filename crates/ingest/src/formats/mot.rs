//! Reader of OpenSim ground-reaction files (`.mot`, `.sto`): a header ending at `endheader`,
//! either `key=value` lines (`nRows=`, `nColumns=`, `inDegrees=`) or the old SIMM lines (`name`,
//! `datacolumns N`, `datarows N`, `range a b`), then a line of column labels and rows of
//! numbers separated by tabs or spaces. Each plate is a group of columns sharing a prefix
//! (`R_`, `L_`, `1_`, or none): `ground_force_vx|vy|vz` (N), `ground_force_px|py|pz` (m) and,
//! optionally, `ground_torque_x|y|z` (N·m). The rate comes from the `time` column. Values stay
//! in the file's frame (OpenSim's is Y up; see [`super::lab::VerticalAxis`]).

use super::lab::{rate_from_times, split_row, Delimiter, LabPlate};
use super::text::signal_field;
use crate::error::{IngestError, Location, Result};
use std::path::Path;

const FORCE: &str = "ground_force_v";

/// Parses the text of an OpenSim `.mot` / `.sto` ground-reaction file into its plates.
pub fn parse_mot(path: &Path, text: &str) -> Result<Vec<LabPlate>> {
    parse_mot_timed(path, text).map(|(plates, _)| plates)
}

/// [`parse_mot`], with the time of the first row, s.
pub fn parse_mot_timed(path: &Path, text: &str) -> Result<(Vec<LabPlate>, Option<f64>)> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let lines: Vec<&str> = text.split('\n').collect();
    let bad = |line: usize, expected: &str, found: String| {
        IngestError::format(path, Location::Line(line), expected, found)
    };
    let end = lines
        .iter()
        .position(|l| l.trim().eq_ignore_ascii_case("endheader"))
        .ok_or_else(|| {
            IngestError::format(
                path,
                Location::File,
                "an OpenSim .mot/.sto header ending with `endheader`",
                "no `endheader` line",
            )
        })?;
    // Row count from either header style (`nRows=N` or `datarows N`), checked when given.
    let mut rows_declared = None;
    for (i, l) in lines[..end].iter().enumerate() {
        let l = l.trim();
        let (k, v) = l
            .split_once('=')
            .or_else(|| l.split_once(char::is_whitespace))
            .unwrap_or((l, ""));
        if ["nrows", "datarows"].contains(&k.trim().to_ascii_lowercase().as_str()) {
            rows_declared = Some(v.trim().parse::<usize>().map_err(|_| {
                bad(
                    i + 1,
                    &format!("a whole number after `{}`", k.trim()),
                    format!("`{}`", v.trim()),
                )
            })?);
        }
    }
    let label_line = (end + 1..lines.len())
        .find(|&i| !lines[i].trim().is_empty())
        .ok_or_else(|| {
            bad(
                end + 2,
                "a line of column labels after `endheader`",
                "the end of the file".into(),
            )
        })?;
    let labels = split_row(lines[label_line], Delimiter::Whitespace);
    let col = |name: &str| labels.iter().position(|l| l.eq_ignore_ascii_case(name));
    let time = col("time").ok_or_else(|| {
        bad(
            label_line + 1,
            "a `time` column",
            format!("columns {}", labels.join(" ")),
        )
    })?;
    let prefixes: Vec<&str> = labels
        .iter()
        .filter_map(|l| {
            let cut = l.len().checked_sub(FORCE.len() + 1)?;
            l.get(cut..cut + FORCE.len())
                .filter(|s| {
                    s.eq_ignore_ascii_case(FORCE)
                        && l[cut + FORCE.len()..].eq_ignore_ascii_case("x")
                })
                .map(|_| &l[..cut])
        })
        .collect();
    if prefixes.is_empty() {
        return Err(bad(
            label_line + 1,
            "ground-reaction columns `[R_|L_|1_]ground_force_vx` … (is this a kinematics file?)",
            format!(
                "columns {}",
                labels.iter().take(8).copied().collect::<Vec<_>>().join(" ")
            ),
        ));
    }
    let mut groups = Vec::new();
    for pre in &prefixes {
        let need = |suffix: &str| {
            col(&format!("{pre}{suffix}")).ok_or_else(|| {
                bad(
                    label_line + 1,
                    &format!("a `{pre}{suffix}` column"),
                    "none".into(),
                )
            })
        };
        let f = [
            need("ground_force_vx")?,
            need("ground_force_vy")?,
            need("ground_force_vz")?,
        ];
        let p = [
            need("ground_force_px")?,
            need("ground_force_py")?,
            need("ground_force_pz")?,
        ];
        let t = ["x", "y", "z"].map(|a| col(&format!("{pre}ground_torque_{a}")));
        groups.push((pre.trim_end_matches('_'), f, p, t));
    }
    let mut times = Vec::new();
    let mut data: Vec<Vec<f64>> = Vec::new();
    let last = lines
        .iter()
        .rposition(|l| !l.trim().is_empty())
        .unwrap_or(0);
    for (i, raw) in lines.iter().enumerate().take(last + 1).skip(label_line + 1) {
        let f = split_row(raw, Delimiter::Whitespace);
        if f.len() != labels.len() {
            return Err(bad(
                i + 1,
                &format!("{} fields (one per column label)", labels.len()),
                format!("{}", f.len()),
            ));
        }
        let mut row = Vec::with_capacity(f.len());
        for (c, x) in f.iter().enumerate() {
            row.push(signal_field(path, i + 1, c + 1, x, labels[c])?);
        }
        times.push(row[time]);
        data.push(row);
    }
    // Times first: a repeated or missing row is named by its line, not only counted.
    let rate_hz = rate_from_times(path, label_line + 2, &times)?;
    if let Some(n) = rows_declared {
        if n != data.len() {
            return Err(IngestError::format(
                path,
                Location::Parameter("nRows".into()),
                format!("{n} data rows (as the header says)"),
                format!("{} rows; the file may be truncated", data.len()),
            ));
        }
    }
    let start_s = times.first().copied();
    let plates = groups
        .into_iter()
        .enumerate()
        .map(|(k, (pre, f, p, t))| LabPlate {
            name: if pre.is_empty() {
                format!("plate {}", k + 1)
            } else {
                pre.to_string()
            },
            kind: "OpenSim ground reaction (.mot)".into(),
            rate_hz,
            force_n: data.iter().map(|r| f.map(|c| r[c])).collect(),
            cop_m: data
                .iter()
                .map(|r| Some(p.map(|c| r[c])).filter(|_| f.iter().any(|&c| r[c] != 0.0)))
                .collect(),
            torque_nm: data
                .iter()
                .map(|r| t.map(|c| c.map_or(0.0, |c| r[c])))
                .collect(),
        })
        .collect();
    Ok((plates, start_s))
}

#[cfg(test)]
mod tests {
    use super::*;

    const OLD: &str = "name x.mot\ndatacolumns 10\ndatarows 2\nrange 0 0.01\nendheader\n\ntime\tR_ground_force_vx\tR_ground_force_vy\tR_ground_force_vz\tR_ground_force_px\tR_ground_force_py\tR_ground_force_pz\tR_ground_torque_x\tR_ground_torque_y\tR_ground_torque_z\n0.00 1 700 2 0.3 0 0.1 0 0.5 0\n0.01 1 710 2 0.31 0 0.1 0 0.5 0\n";

    #[test]
    fn reads_old_and_new_headers() {
        let p = Path::new("x.mot");
        let plates = parse_mot(p, OLD).unwrap();
        assert_eq!(plates.len(), 1);
        assert_eq!(plates[0].name, "R");
        assert!((plates[0].rate_hz - 100.0).abs() < 1e-9);
        assert_eq!(plates[0].force_n[1], [1.0, 710.0, 2.0]);
        assert_eq!(plates[0].cop_m[0], Some([0.3, 0.0, 0.1]));
        assert_eq!(plates[0].torque_nm[0], [0.0, 0.5, 0.0]);
        let new = OLD
            .replace(
                "name x.mot\ndatacolumns 10\ndatarows 2\nrange 0 0.01\n",
                "x.mot\nversion=1\nnRows=2\nnColumns=10\ninDegrees=no\n",
            )
            .replace("R_", "1_");
        assert_eq!(parse_mot(p, &new).unwrap()[0].name, "1");
    }

    #[test]
    fn bad_files_name_what_is_wrong() {
        let p = Path::new("x.mot");
        super::super::lab::assert_each_error(
            "x.mot",
            &[
                (OLD.replace("endheader", "end"), "endheader"),
                (OLD.replace("datarows 2", "datarows 3"), "3 data rows"),
                (OLD.replace("0.01 1 710", "0.01 1 x710"), "line 9"),
                (OLD.replace(" 0.5 0\n0.01", " 0.5\n0.01"), "line 8"),
                (OLD.replace("ground_force", "force"), "kinematics"),
                (
                    OLD.replace("R_ground_force_pz", "R_ground_force_qz"),
                    "R_ground_force_pz",
                ),
            ],
            |t| parse_mot(p, t),
        );
    }
}
