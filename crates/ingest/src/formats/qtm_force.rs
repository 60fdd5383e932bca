//! Reader of the QTM force export (`NAME_f_1.tsv`, one file per plate).
//!
//! Data may be in plate-local or lab coordinates (the `DESCRIPTION` line says which); local
//! data are kept in the plate frame, lab data are rotated into it with the corners. Forces in N,
//! moments in the configured [`MomentUnit`] (checked against the exported COP), COP and
//! geometry in mm.

use super::table::Cell;
use super::text::{fields, qtm_points, qtm_table, read_text, Header};
use crate::error::{IngestError, Location, Result};
use crate::plate::{v3, ForcePlate, MomentUnit, PlateGeometry, Vec3};
use std::path::Path;

/// Coordinate system of a force export.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForceFrame {
    /// Plate-local coordinates.
    Local,
    /// Lab (world) coordinates.
    Lab,
}

const CORNERS: [&str; 4] = ["POSX_POSY", "NEGX_POSY", "NEGX_NEGY", "POSX_NEGY"];

/// Reads a QTM force export. `moment_unit` is the unit the file is believed to use.
pub fn read_force(path: &Path, moment_unit: MomentUnit) -> Result<ForcePlate> {
    let text = read_text(path)?;
    parse_force(path, &text, moment_unit)
}

/// Parses the text of a QTM force export (see [`read_force`]).
pub fn parse_force(path: &Path, text: &str, moment_unit: MomentUnit) -> Result<ForcePlate> {
    let header = Header::parse(text);
    if header.get("MARKER_NAMES").is_some() {
        return Err(IngestError::format(
            path,
            Location::Parameter("NO_OF_SAMPLES".into()),
            "a QTM force export",
            "a 3D marker export (it has MARKER_NAMES)",
        ));
    }
    let samples = header.count(path, "NO_OF_SAMPLES")?;
    let rate_hz = header.number(path, "FREQUENCY")?;
    if rate_hz <= 0.0 {
        return Err(IngestError::format(
            path,
            Location::Parameter("FREQUENCY".into()),
            "a positive FREQUENCY",
            format!("{rate_hz}"),
        ));
    }
    let frame = force_frame(path, &header)?;
    let geometry = plate_geometry(path, &header)?;
    let text_of = |k: &str| {
        header
            .get(k)
            .map(|l| l.values.join(" ").trim().to_string())
            .unwrap_or_default()
    };
    let kind = format!(
        "{} {}",
        text_of("FORCE_PLATE_TYPE"),
        text_of("FORCE_PLATE_MODEL")
    )
    .trim()
    .to_string();
    let name = text_of("FORCE_PLATE_NAME");
    let (force_n, moment_nm, cop) = read_rows(path, text, &header, moment_unit, frame, &geometry)?;
    if force_n.len() != samples {
        return Err(IngestError::format(
            path,
            Location::Parameter("NO_OF_SAMPLES".into()),
            format!("{samples} data rows (NO_OF_SAMPLES)"),
            format!("{} rows; the file may be truncated", force_n.len()),
        ));
    }
    if samples == 0 {
        return Err(IngestError::format(
            path,
            Location::File,
            "at least one force sample",
            "none",
        ));
    }
    let plate = ForcePlate {
        name,
        kind,
        rate_hz,
        geometry,
        force_n,
        moment_nm,
        exported_cop_m: cop,
    };
    check_moment_unit(path, &plate, moment_unit)?;
    Ok(plate)
}

/// The coordinate frame of the exported forces, from DESCRIPTION: `local` (force plate) or
/// `world`/`lab`/`global`.
fn force_frame(path: &Path, header: &Header) -> Result<ForceFrame> {
    let desc = header.required(path, "DESCRIPTION")?;
    let desc_text = desc.values.join(" ").to_lowercase();
    if desc_text.contains("local") || desc_text.contains("force plate coord") {
        Ok(ForceFrame::Local)
    } else if desc_text.contains("world")
        || desc_text.contains("lab")
        || desc_text.contains("global")
    {
        Ok(ForceFrame::Lab)
    } else {
        Err(IngestError::format(
            path,
            Location::Line(desc.line),
            "a DESCRIPTION saying `local` (force plate) or `world`/`lab` coordinates",
            format!("`{}`", desc.values.join(" ")),
        ))
    }
}

/// The plate's corners (FORCE_PLATE_CORNER_*) and sensor offset (FORCE_PLATE_OFFSET_*, either
/// z sign), mm in the header, m here.
fn plate_geometry(path: &Path, header: &Header) -> Result<PlateGeometry> {
    let mut corners_m = [[0.0; 3]; 4];
    for (i, c) in CORNERS.iter().enumerate() {
        for (k, axis) in ["X", "Y", "Z"].iter().enumerate() {
            corners_m[i][k] =
                header.number(path, &format!("FORCE_PLATE_CORNER_{c}_{axis}"))? / 1000.0;
        }
    }
    let mut offset_m = [0.0; 3];
    for (k, axis) in ["X", "Y", "Z"].iter().enumerate() {
        offset_m[k] = header
            .optional_number(path, &format!("FORCE_PLATE_OFFSET_{axis}"))?
            .unwrap_or(0.0)
            / 1000.0;
    }
    Ok(PlateGeometry::with_offset(corners_m, offset_m))
}

/// Force, moment and exported CoP of one plate, per row, in plate coordinates.
type PlateRows = (Vec<Vec3>, Vec<Vec3>, Option<Vec<Option<Vec3>>>);

/// Reads the data rows through the one table reader ([`Table`]): 9 values (Force, Moment,
/// COP) after an optional SAMPLE/TIME lead, samples in order and times increasing; an empty
/// force or moment cell is refused, a CoP of empty cells or zeros is none. Forces in the lab
/// frame are rotated into the plate frame.
fn read_rows(
    path: &Path,
    text: &str,
    header: &Header,
    moment_unit: MomentUnit,
    frame: ForceFrame,
    geometry: &PlateGeometry,
) -> Result<PlateRows> {
    let body = &text[header.data_offset..];
    let first = body.split('\n').next().unwrap_or("");
    let f0 = fields(first).next().unwrap_or("").trim();
    let column_row = !f0.is_empty() && f0.parse::<f64>().is_err();
    let lead = if column_row {
        if f0 == "SAMPLE" {
            2
        } else {
            0
        }
    } else if first.trim_end_matches(['\t', '\r']).split('\t').count() >= 11 {
        2
    } else {
        0
    };
    let labels = [
        "SAMPLE", "TIME", "Force_X", "Force_Y", "Force_Z", "Moment_X", "Moment_Y", "Moment_Z",
        "COP_X", "COP_Y", "COP_Z",
    ][2 - lead..]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let table = qtm_table(path, text, header, labels, column_row);
    let mut wanted: Vec<(usize, Cell)> = (0..lead + 6).map(|c| (c, Cell::Signal)).collect();
    wanted.extend((lead + 6..lead + 9).map(|c| (c, Cell::Gap)));
    let rows = table.read(&wanted)?;
    rows.check_lead(path, lead, "sample")?;
    let force_n = rows.vectors(lead, 1.0);
    let to_nm = moment_unit.to_nm();
    let moment_nm: Vec<Vec3> = rows
        .vectors(lead + 3, 1.0)
        .into_iter()
        .map(|m| m.map(|v| v * to_nm))
        .collect();
    let cop: Vec<Option<Vec3>> = qtm_points(&rows, lead + 6, 1000.0);
    let any_cop = cop.iter().any(Option::is_some);
    let (force_n, moment_nm, cop) = match frame {
        ForceFrame::Local => (force_n, moment_nm, cop),
        ForceFrame::Lab => {
            let plate = geometry.frame();
            (
                force_n.into_iter().map(|f| plate.to_plate(f)).collect(),
                moment_nm.into_iter().map(|m| plate.to_plate(m)).collect(),
                cop.into_iter()
                    .map(|p| p.map(|p| plate.point_to_plate(p)))
                    .collect(),
            )
        }
    };
    Ok((force_n, moment_nm, any_cop.then_some(cop)))
}

/// Compares the CoP computed with the configured moment unit against the exported CoP.
///
/// Fails when the other unit explains the exported CoP and the configured one does not.
fn check_moment_unit(path: &Path, plate: &ForcePlate, unit: MomentUnit) -> Result<()> {
    let Some(exported) = &plate.exported_cop_m else {
        return Ok(());
    };
    let other = match unit {
        MomentUnit::NewtonMetre => MomentUnit::NewtonMillimetre,
        MomentUnit::NewtonMillimetre => MomentUnit::NewtonMetre,
    };
    let ratio = other.to_nm() / unit.to_nm();
    let mut err_cfg = Vec::new();
    let mut err_other = Vec::new();
    let step = (plate.samples() / 2000).max(1);
    for i in (0..plate.samples()).step_by(step) {
        let (Some(e), f, m) = (exported[i], plate.force_n[i], plate.moment_nm[i]) else {
            continue;
        };
        let g = &plate.geometry;
        if let (Some(a), Some(b)) = (
            g.cop_plate(f, m, 50.0),
            g.cop_plate(f, [m[0] * ratio, m[1] * ratio, m[2] * ratio], 50.0),
        ) {
            err_cfg.push((v3(a) - v3(e)).norm());
            err_other.push((v3(b) - v3(e)).norm());
        }
    }
    if err_cfg.len() < 10 {
        return Ok(());
    }
    let med = |v: &[f64]| base::numeric::median(v).unwrap_or(0.0);
    let (c, o) = (med(&err_cfg), med(&err_other));
    if c > 0.02 && o < 0.005 {
        let name = |u: MomentUnit| match u {
            MomentUnit::NewtonMetre => "N·m (newton_metre)",
            MomentUnit::NewtonMillimetre => "N·mm (newton_millimetre)",
        };
        return Err(IngestError::format(
            path,
            Location::Parameter("Moment_X..Moment_Z".into()),
            format!(
                "moments in {} (the `moment_unit` setting)",
                name(unit)
            ),
            format!(
                "moments in {}: the exported COP matches them to {:.1} mm, the configured unit misses by {:.0} mm; set moment_unit accordingly",
                name(other),
                o * 1e3,
                c * 1e3
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(desc: &str) -> String {
        let mut s = String::from(
            "NO_OF_SAMPLES\t3\nFREQUENCY\t1000\nTIME_STAMP\t2026-01-01\nFIRST_SAMPLE\t0\n",
        );
        s += &format!("DESCRIPTION\t{desc}\nDATA_INCLUDED\tForce\nFORCE_PLATE_TYPE\tKistler\nFORCE_PLATE_MODEL\t9287C\nFORCE_PLATE_NAME\tForce-plate 1\n");
        let c = [
            ("POSX_POSY", 600, 400),
            ("NEGX_POSY", 0, 400),
            ("NEGX_NEGY", 0, 0),
            ("POSX_NEGY", 600, 0),
        ];
        for (n, x, y) in c {
            s += &format!("FORCE_PLATE_CORNER_{n}_X\t{x}\nFORCE_PLATE_CORNER_{n}_Y\t{y}\nFORCE_PLATE_CORNER_{n}_Z\t0\n");
        }
        s += "FORCE_PLATE_LENGTH\t600\nFORCE_PLATE_WIDTH\t400\nFORCE_PLATE_OFFSET_Z\t40\n";
        s
    }

    fn row(i: usize, unit_scale: f64) -> String {
        let g = PlateGeometry::with_offset(
            [
                [0.6, 0.4, 0.0],
                [0.0, 0.4, 0.0],
                [0.0, 0.0, 0.0],
                [0.6, 0.0, 0.0],
            ],
            [0.0, 0.0, 0.04],
        );
        let p = [0.05, -0.03, 0.0];
        let f = [10.0, 5.0, 700.0];
        let m = g.moment_about_origin(p, f);
        format!(
            "{i}\t{:.3}\t{}\t{}\t{}\t{}\t{}\t{}\t50.0\t-30.0\t0.0\n",
            i as f64 * 0.001,
            f[0],
            f[1],
            f[2],
            m[0] * unit_scale,
            m[1] * unit_scale,
            m[2] * unit_scale
        )
    }

    #[test]
    fn reads_local_export_and_checks_moment_unit() {
        let mut t = header("Force data in local (force plate) coordinates");
        t += "SAMPLE\tTIME\tForce_X\tForce_Y\tForce_Z\tMoment_X\tMoment_Y\tMoment_Z\tCOP_X\tCOP_Y\tCOP_Z\n";
        for i in 1..=3 {
            t += &row(i, 1.0);
        }
        let p = parse_force(Path::new("t_f_1.tsv"), &t, MomentUnit::NewtonMetre).unwrap();
        assert_eq!(p.samples(), 3);
        let cop = p
            .geometry
            .cop_plate(p.force_n[0], p.moment_nm[0], 10.0)
            .unwrap();
        assert!((cop[0] - 0.05).abs() < 1e-9 && (cop[1] + 0.03).abs() < 1e-9);
    }

    #[test]
    fn moment_unit_mismatch_is_detected_from_the_cop() {
        let mut t = header("Force data in local (force plate) coordinates");
        for i in 1..=3 {
            t += &row(i, 1000.0);
        }
        // Only 3 samples: too few to judge, so it passes; make 30.
        let mut t30 = header("Force data in local (force plate) coordinates")
            .replace("NO_OF_SAMPLES\t3", "NO_OF_SAMPLES\t30");
        for i in 1..=30 {
            t30 += &row(i, 1000.0);
        }
        let e = parse_force(Path::new("t_f_1.tsv"), &t30, MomentUnit::NewtonMetre).unwrap_err();
        assert!(e.to_string().contains("moment_unit"), "{e}");
        assert!(parse_force(Path::new("t_f_1.tsv"), &t30, MomentUnit::NewtonMillimetre).is_ok());
    }

    #[test]
    fn missing_corner_key_and_bad_description_are_errors() {
        let t = header("local").replace("FORCE_PLATE_CORNER_NEGX_NEGY_Y\t0\n", "") + &row(1, 1.0);
        let e = parse_force(Path::new("t_f_1.tsv"), &t, MomentUnit::NewtonMetre).unwrap_err();
        assert!(
            e.to_string().contains("FORCE_PLATE_CORNER_NEGX_NEGY_Y"),
            "{e}"
        );
        let t = header("something else") + &row(1, 1.0);
        let e = parse_force(Path::new("t_f_1.tsv"), &t, MomentUnit::NewtonMetre).unwrap_err();
        assert!(e.to_string().contains("DESCRIPTION"), "{e}");
    }

    #[test]
    fn nine_column_form_is_accepted() {
        let mut t = header("Force data in world (lab) coordinates")
            .replace("NO_OF_SAMPLES\t3", "NO_OF_SAMPLES\t1");
        t += "10\t5\t700\t0\t0\t0\t0\t0\t0\n";
        let p = parse_force(Path::new("t_f_1.tsv"), &t, MomentUnit::NewtonMetre).unwrap();
        assert_eq!(p.force_n[0], [10.0, 5.0, 700.0]);
    }
}
