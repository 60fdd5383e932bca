//! Kistler BioWare text export (`.txt`): a `BioWare Version … Export` line, per-column header
//! keys (`Device:`, `Samples (#):`, `Rate (Hz):`, …), a `File Information` block, then a row of
//! column names (`abs time (s)`, `Fx`, `Fy`, `Fz`, and optionally `Ax`, `Ay`, `Mz`, …), a row
//! of units, and the samples, tab separated. Consecutive columns of one device are one plate;
//! forces are taken in the export's frame (BioWare's lab axes), the CoP (`Ax`, `Ay`) where
//! given, the free moment as zero.

use super::lab::{Delimiter, LabPlate};
use super::table::{Cell, End, Table};
use crate::error::{IngestError, Location, Result};
use crate::units::{divisor, Quantity};
use std::path::Path;

/// The first bytes of every BioWare export.
const SIGNATURE: &str = "BioWare Version";

/// Whether a text begins as a BioWare export.
pub fn looks_like_bioware(head: &[u8]) -> bool {
    let head = head.strip_prefix(&[0xef, 0xbb, 0xbf]).unwrap_or(head);
    head.starts_with(SIGNATURE.as_bytes())
}

/// One plate's columns: force x, y, z and, where exported, CoP x, y.
#[derive(Default)]
struct PlateColumns {
    device: String,
    force: [Option<(usize, f64)>; 3],
    cop: [Option<(usize, f64)>; 2],
}

/// Parses a BioWare text export into its plates.
pub fn parse_bioware(path: &Path, text: &str) -> Result<Vec<LabPlate>> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let bad = |line: usize, expected: &str, found: String| {
        IngestError::format(path, Location::Line(line), expected, found)
    };
    let lines: Vec<&str> = text.lines().map(|l| l.trim_end_matches('\r')).collect();
    if !lines.first().is_some_and(|l| l.starts_with(SIGNATURE)) {
        return Err(bad(
            1,
            "a first line `BioWare Version … Export`",
            format!("`{}`", lines.first().copied().unwrap_or("")),
        ));
    }
    let key = |name: &str| -> Option<(usize, Vec<&str>)> {
        lines.iter().enumerate().find_map(|(i, l)| {
            let (k, rest) = l.split_once('\t')?;
            (k.trim() == name).then(|| (i + 1, rest.split('\t').collect()))
        })
    };
    let header = lines
        .iter()
        .position(|l| l.starts_with("abs time"))
        .ok_or_else(|| {
            bad(
                lines.len(),
                "a column row `abs time (s)\tFx\t…`",
                "none".into(),
            )
        })?;
    let names: Vec<&str> = lines[header].split('\t').map(str::trim).collect();
    let units: Vec<&str> = lines
        .get(header + 1)
        .map(|l| l.split('\t').map(str::trim).collect())
        .unwrap_or_default();
    let (device_line, devices) = key("Device:").ok_or_else(|| {
        bad(
            2,
            "a `Device:` line naming each column's plate",
            "none".into(),
        )
    })?;
    let (rate_line, rates) =
        key("Rate (Hz):").ok_or_else(|| bad(4, "a `Rate (Hz):` line", "none".into()))?;
    let rate_hz: f64 = rates
        .first()
        .and_then(|r| r.trim().parse().ok())
        .filter(|r: &f64| *r > 0.0 && r.is_finite())
        .ok_or_else(|| bad(rate_line, "a positive rate in Hz", format!("{rates:?}")))?;
    if devices.len() + 1 != names.len() {
        return Err(bad(
            device_line,
            &format!("a device for each of the {} data columns", names.len() - 1),
            format!("{} devices", devices.len()),
        ));
    }
    // Columns grouped into plates by device, in order.
    let mut plates: Vec<PlateColumns> = Vec::new();
    for (c, name) in names.iter().enumerate().skip(1) {
        let device = devices[c - 1].trim();
        if plates.last().is_none_or(|p| p.device != device) {
            plates.push(PlateColumns {
                device: device.to_string(),
                ..Default::default()
            });
        }
        let plate = plates.last_mut().expect("pushed above");
        let unit = units.get(c).copied().unwrap_or("");
        let scaled = |q: Quantity| {
            divisor(q, unit).map(|d| (c, d)).ok_or_else(|| {
                bad(
                    header + 2,
                    &format!("a unit of {} for column `{name}`", q.known()),
                    format!("`{unit}`"),
                )
            })
        };
        match *name {
            "Fx" => plate.force[0] = Some(scaled(Quantity::Force)?),
            "Fy" => plate.force[1] = Some(scaled(Quantity::Force)?),
            "Fz" => plate.force[2] = Some(scaled(Quantity::Force)?),
            "Ax" => plate.cop[0] = Some(scaled(Quantity::Length)?),
            "Ay" => plate.cop[1] = Some(scaled(Quantity::Length)?),
            _ => {}
        }
    }
    let (samples_line, samples) =
        key("Samples (#):").ok_or_else(|| bad(3, "a `Samples (#):` line", "none".into()))?;
    let declared: usize = samples
        .first()
        .and_then(|n| n.trim().parse().ok())
        .ok_or_else(|| bad(samples_line, "a sample count", format!("{samples:?}")))?;
    // The rows follow the column and unit rows.
    let body_offset: usize = text.split('\n').take(header + 2).map(|l| l.len() + 1).sum();
    let table = Table::new(
        path,
        Delimiter::Tab,
        names.iter().map(|n| n.to_string()).collect(),
        header + 1,
        text.get(body_offset..).unwrap_or(""),
        header + 3,
        End::File,
    );
    let mut wanted = vec![(0, Cell::Signal)];
    let mut read = Vec::new();
    for p in &plates {
        let (Some(fx), Some(fy), Some(fz)) = (p.force[0], p.force[1], p.force[2]) else {
            if p.force.iter().any(Option::is_some) {
                return Err(bad(
                    header + 1,
                    &format!("Fx, Fy and Fz for device `{}`", p.device),
                    "only some of them".into(),
                ));
            }
            continue;
        };
        let at = wanted.len();
        wanted.extend([fx, fy, fz].map(|(c, _)| (c, Cell::Signal)));
        let cop = match p.cop {
            [Some(x), Some(y)] => {
                wanted.extend([x, y].map(|(c, _)| (c, Cell::Signal)));
                Some([x.1, y.1])
            }
            _ => None,
        };
        read.push((p, at, [fx.1, fy.1, fz.1], cop));
    }
    let body = table.read(&wanted)?;
    // Times first: a repeated or deleted row is named by its line, not only counted.
    if body.rows() >= 2 {
        let found = body.rate_of(path, 0)?;
        if (found - rate_hz).abs() > 1e-3 * rate_hz {
            return Err(bad(
                body.first_line,
                &format!(
                    "times {:.6} s apart, as `Rate (Hz):` {rate_hz} says",
                    1.0 / rate_hz
                ),
                format!("{:.6} s", 1.0 / found),
            ));
        }
    }
    if body.rows() != declared {
        return Err(bad(
            samples_line,
            &format!("{declared} rows of samples, as `Samples (#)` says"),
            format!(
                "{} rows: the export is cut short or was edited",
                body.rows()
            ),
        ));
    }
    let mut out = Vec::new();
    for (p, at, fdiv, cop) in read {
        let column = |k: usize, div: f64| body.columns[k].iter().map(move |v| v / div);
        let force_n: Vec<[f64; 3]> = column(at, fdiv[0])
            .zip(column(at + 1, fdiv[1]))
            .zip(column(at + 2, fdiv[2]))
            .map(|((x, y), z)| [x, y, z])
            .collect();
        let cop_m = match cop {
            Some([dx, dy]) => column(at + 3, dx)
                .zip(column(at + 4, dy))
                .map(|(x, y)| Some([x, y, 0.0]))
                .collect(),
            None => vec![None; force_n.len()],
        };
        let n = force_n.len();
        out.push(LabPlate {
            name: p.device.clone(),
            kind: format!("Kistler BioWare export ({})", p.device),
            rate_hz,
            force_n,
            cop_m,
            torque_nm: vec![[0.0; 3]; n],
        });
    }
    if out.is_empty() {
        return Err(bad(
            header + 1,
            "Fx, Fy and Fz columns of at least one plate",
            format!("columns {names:?}"),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "BioWare Version 5.4.3.0 Export\nDevice:\tA\tA\tA\tB\tB\tB\nSamples (#):\t2\t2\t2\t2\t2\t2\nRate (Hz):\t1000.000000\t1000.000000\t1000.000000\t1000.000000\t1000.000000\t1000.000000\nFile Information\nDate\tMay 10, 2023\nabs time (s)\tFx\tFy\tFz\tFx\tFy\tFz\n\tN\tN\tN\tN\tN\tkN\n0.000000\t1\t2\t3\t4\t5\t0.7\n0.001000\t1.5\t2.5\t3.5\t4.5\t5.5\t0.71\n";

    #[test]
    fn two_plates_by_device_with_units() {
        let p = parse_bioware(Path::new("b.txt"), TEXT).unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(p[0].force_n, vec![[1.0, 2.0, 3.0], [1.5, 2.5, 3.5]]);
        assert_eq!(p[1].force_n[1], [4.5, 5.5, 710.0]);
        assert_eq!(p[1].rate_hz, 1000.0);
        assert!(looks_like_bioware(TEXT.as_bytes()));
    }

    #[test]
    fn bad_exports_name_line_and_column() {
        super::super::lab::assert_each_error(
            "b.txt",
            &[
                (TEXT.replace("\t2.5\t", "\t\t"), "line 10"),
                (TEXT.replace("\tkN\n", "\tlbf\n"), "lbf"),
                (TEXT.replace("Rate (Hz):", "Rate:"), "Rate (Hz)"),
                (
                    TEXT.replace("Device:\tA\tA\tA\tB\tB\tB", "Device:\tA"),
                    "device for each",
                ),
                (TEXT.replace("\t5\t0.7", "\t5\tx"), "`x`"),
                (TEXT.replace("\t5\t0.7", "\t5\t1e300"), "magnitude"),
                (TEXT.replace("Samples (#):\t2", "Samples (#):\t3"), "3 rows"),
            ],
            |t| parse_bioware(Path::new("b.txt"), t),
        );
    }
}
