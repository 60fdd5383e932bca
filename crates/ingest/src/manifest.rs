//! The cohort manifest `trials.csv`, read and written in one place:
//! `subject,condition,trial,markers,force[,mass_kg]`, one trial per row, file paths relative to
//! the manifest (a C3D trial names its file in `force` and leaves `markers` empty).

use crate::error::{IngestError, Location, Result};
use std::path::Path;

/// The manifest's columns, in order.
pub const COLUMNS: [&str; 6] = [
    "subject",
    "condition",
    "trial",
    "markers",
    "force",
    "mass_kg",
];

/// One trial of a manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct ManifestRow {
    /// 1-based line in the file (0 for rows not read from a file).
    pub line: usize,
    /// Subject id.
    pub subject: String,
    /// Condition label.
    pub condition: String,
    /// Trial label.
    pub trial: String,
    /// Marker file, relative to the manifest (empty for C3D or force-only trials).
    pub markers: String,
    /// Force file (or the C3D file), relative to the manifest.
    pub force: String,
    /// Body mass, kg, if given.
    pub mass_kg: Option<f64>,
}

/// Parses a manifest's bytes (`path` labels errors). Errors name the line, the column, what was
/// expected and what was found.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<Vec<ManifestRow>> {
    let err = |line: usize, expected: String, found: String| {
        IngestError::format(path, Location::Line(line), expected, found)
    };
    let mut rd = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(bytes);
    let headers = rd
        .headers()
        .map_err(|e| err(1, "a CSV header line".into(), e.to_string()))?
        .clone();
    let col = |name: &str| headers.iter().position(|h| h == name);
    let mut idx = [0usize; 5];
    for (k, n) in COLUMNS[..5].iter().enumerate() {
        idx[k] = col(n).ok_or_else(|| {
            err(
                1,
                format!("a `{n}` column (columns: {})", COLUMNS.join(",")),
                format!("{:?}", headers.iter().collect::<Vec<_>>()),
            )
        })?;
    }
    let mass_col = col("mass_kg");
    let mut rows = Vec::new();
    for rec in rd.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line() as usize);
            err(line, "a CSV row".into(), e.to_string())
        })?;
        let line = rec.position().map_or(0, |p| p.line() as usize);
        let get = |k: usize| rec.get(idx[k]).unwrap_or("").to_string();
        let row = ManifestRow {
            line,
            subject: get(0),
            condition: get(1),
            trial: get(2),
            markers: get(3),
            force: get(4),
            mass_kg: match mass_col.and_then(|c| rec.get(c)).filter(|s| !s.is_empty()) {
                Some(s) => Some(
                    s.parse::<f64>()
                        .ok()
                        .filter(|m| m.is_finite() && *m > 0.0 && *m < 1000.0)
                        .ok_or_else(|| {
                            err(
                                line,
                                "a mass in kg from 0 to 1000 in `mass_kg`".into(),
                                format!("`{s}`"),
                            )
                        })?,
                ),
                None => None,
            },
        };
        for (k, v) in [
            (0, &row.subject),
            (1, &row.condition),
            (2, &row.trial),
            (4, &row.force),
        ] {
            if v.is_empty() {
                return Err(err(
                    line,
                    format!("a value in column `{}`", COLUMNS[k]),
                    "an empty field".into(),
                ));
            }
            if let Some(c) = v.chars().find(|c| crate::naming::is_unprintable(*c)) {
                return Err(err(
                    line,
                    format!("text without control characters in column `{}`", COLUMNS[k]),
                    format!("the character U+{:04X}", c as u32),
                ));
            }
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(err(
            2,
            "at least one trial row under the header".into(),
            "no rows".into(),
        ));
    }
    Ok(rows)
}

/// Writes rows as a manifest (header included), quoting fields where CSV needs it.
pub fn write(rows: &[ManifestRow]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    let _ = w.write_record(COLUMNS);
    for r in rows {
        let mass = r.mass_kg.map(|m| format!("{m}")).unwrap_or_default();
        let _ = w.write_record([
            &r.subject,
            &r.condition,
            &r.trial,
            &r.markers,
            &r.force,
            &mass,
        ]);
    }
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(subject: &str, mass: Option<f64>) -> ManifestRow {
        ManifestRow {
            line: 0,
            subject: subject.into(),
            condition: "1.2".into(),
            trial: "1".into(),
            markers: format!("{subject}/m.tsv"),
            force: format!("{subject}/m_f_1.tsv"),
            mass_kg: mass,
        }
    }

    #[test]
    fn written_manifests_read_back() {
        let rows = vec![row("S01", Some(80.105)), row("S, \"2\"", None)];
        let text = write(&rows);
        let back = parse(Path::new("trials.csv"), text.as_bytes()).unwrap();
        assert_eq!(back.len(), 2);
        for (a, b) in rows.iter().zip(&back) {
            assert_eq!(
                (&a.subject, &a.force, a.mass_kg),
                (&b.subject, &b.force, b.mass_kg)
            );
        }
        assert_eq!(back[1].line, 3);
    }

    #[test]
    fn control_characters_in_labels_and_empty_manifests_are_refused() {
        let h = "subject,condition,trial,markers,force\n";
        let e = parse(
            Path::new("m.csv"),
            format!("{h}S\u{1b}[2J,2.2,1,,a.c3d\n").as_bytes(),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("m.csv") && e.contains("line 2") && e.contains("U+001B"),
            "{e}"
        );
        let e = parse(
            Path::new("m.csv"),
            format!("{h}S,2.2,1\0,,a.c3d\n").as_bytes(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("`trial`") && e.contains("U+0000"), "{e}");
        let e = parse(Path::new("m.csv"), h.as_bytes())
            .unwrap_err()
            .to_string();
        assert!(e.contains("m.csv") && e.contains("no rows"), "{e}");
    }

    #[test]
    fn bad_rows_name_line_and_column() {
        let p = Path::new("trials.csv");
        let e = parse(p, b"subject,condition,trial,markers\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("trials.csv") && e.contains("`force` column"),
            "{e}"
        );
        let e = parse(
            p,
            b"subject,condition,trial,markers,force,mass_kg\nS,1,1,m,f,heavy\n",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("line 2") && e.contains("mass_kg") && e.contains("heavy"),
            "{e}"
        );
        let e = parse(p, b"subject,condition,trial,markers,force\nS,1,1,m,\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("`force`"), "{e}");
        for m in ["nan", "inf", "-3", "1e308"] {
            let t = format!("subject,condition,trial,markers,force,mass_kg\nS,1,1,m,f,{m}\n");
            assert!(parse(p, t.as_bytes()).is_err(), "{m}");
        }
    }
}
