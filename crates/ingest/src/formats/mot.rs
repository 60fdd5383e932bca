//! Reader of OpenSim ground-reaction files (`.mot`, `.sto`): a header ending at `endheader`,
//! either `key=value` lines (`nRows=`, `nColumns=`, `inDegrees=`) or the old SIMM lines (`name`,
//! `datacolumns N`, `datarows N`, `range a b`), then a line of column labels and rows of
//! numbers separated by tabs or spaces. Each plate is a group of columns sharing a prefix
//! (`R_`, `L_`, `1_`, or none): `ground_force_vx|vy|vz` (N), `ground_force_px|py|pz` (m) and,
//! optionally, `ground_torque_x|y|z` (N·m). The rate comes from the `time` column. Values stay
//! in the file's frame (OpenSim's is Y up; see [`super::lab::VerticalAxis`]).

use super::lab::{cop_where_loaded, split_row, Delimiter, LabPlate};
use super::table::{after_lines, Cell, End, Table};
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
    let labels: Vec<String> = split_row(lines[label_line], Delimiter::Whitespace)
        .into_iter()
        .map(String::from)
        .collect();
    let (body, first_line) = after_lines(text, label_line + 1);
    let table = Table::new(
        path,
        Delimiter::Whitespace,
        labels,
        label_line + 1,
        body,
        first_line,
        End::File,
    );
    let labels = table.labels();
    let time = table.require("time")?;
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
                labels.iter().take(8).cloned().collect::<Vec<_>>().join(" ")
            ),
        ));
    }
    // Wanted columns: time, then per plate force ×3, CoP ×3 and, where present, torque ×3.
    let mut wanted = vec![(time, Cell::Signal)];
    let mut groups = Vec::new();
    for pre in &prefixes {
        let mut need = |suffixes: [&str; 3]| -> Result<usize> {
            let at = wanted.len();
            for s in suffixes {
                wanted.push((table.require(&format!("{pre}{s}"))?, Cell::Signal));
            }
            Ok(at)
        };
        let f = need(["ground_force_vx", "ground_force_vy", "ground_force_vz"])?;
        let p = need(["ground_force_px", "ground_force_py", "ground_force_pz"])?;
        // Each torque column is optional on its own (0 N·m where the file has none).
        let t = ["x", "y", "z"].map(|a| {
            table.column(&format!("{pre}ground_torque_{a}")).map(|c| {
                wanted.push((c, Cell::Signal));
                wanted.len() - 1
            })
        });
        groups.push((pre.trim_end_matches('_'), f, p, t));
    }
    let body = table.read(&wanted)?;
    // Times first: a repeated or missing row is named by its line, not only counted.
    let rate_hz = body.rate_of(path, 0)?;
    if let Some(n) = rows_declared {
        body.check_count(path, n, "nRows")?;
    }
    let start_s = body.columns[0].first().copied();
    let plates = groups
        .into_iter()
        .enumerate()
        .map(|(k, (pre, f, p, t))| {
            let force_n = body.vectors(f, 1.0);
            let cop_m = cop_where_loaded(body.vectors(p, 1.0).into_iter().map(Some), &force_n);
            LabPlate {
                name: if pre.is_empty() {
                    format!("plate {}", k + 1)
                } else {
                    pre.to_string()
                },
                kind: "OpenSim ground reaction (.mot)".into(),
                rate_hz,
                torque_nm: (0..force_n.len())
                    .map(|i| t.map(|k| k.map_or(0.0, |k| body.columns[k][i])))
                    .collect(),
                cop_m,
                force_n,
            }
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
    fn each_torque_column_is_optional_on_its_own() {
        let text = "x.mot\nnRows=2\nendheader\ntime\tground_force_vx\tground_force_vy\tground_force_vz\tground_force_px\tground_force_py\tground_force_pz\tground_torque_y\n0 1 700 2 0.3 0 0.1 0.5\n0.01 1 710 2 0.31 0 0.1 0.25\n";
        let plates = parse_mot(Path::new("x.mot"), text).unwrap();
        assert_eq!(plates[0].torque_nm, vec![[0.0, 0.5, 0.0], [0.0, 0.25, 0.0]]);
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
