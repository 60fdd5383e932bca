//! The cohort manifest `trials.csv`, read and written in one place:
//! `subject,condition,trial,markers,force[,mass_kg][,force_2,force_3,…]`, one trial per row,
//! file paths relative to the manifest (a C3D trial names its file in `force` and leaves
//! `markers` empty). A trial on several plates exported one file per plate (QTM's
//! `NAME_f_1.tsv`, `NAME_f_2.tsv`) names the first in `force` and the others in `force_2`, …;
//! a row leaves the columns it does not need empty.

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
    /// Force files (or the C3D file), relative to the manifest: `force`, then any `force_2`,
    /// `force_3`, … the row fills. Never empty.
    pub force: Vec<String>,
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
    let extra_force = extra_force_columns(path, &headers)?;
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
            force: std::iter::once(get(4))
                .chain(
                    extra_force
                        .iter()
                        .map(|&c| rec.get(c).unwrap_or("").to_string())
                        .filter(|f| !f.is_empty()),
                )
                .collect(),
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
            (4, &row.force[0]),
        ] {
            if v.is_empty() {
                return Err(err(
                    line,
                    format!("a value in column `{}`", COLUMNS[k]),
                    "an empty field".into(),
                ));
            }
            if let Some(c) = v.chars().find(|c| base::identity::is_unprintable(*c)) {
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

/// The columns `force_2`, `force_3`, … of a header, in number order (positions in the row);
/// a number repeated, or a gap (`force_3` without `force_2`), is refused.
fn extra_force_columns(path: &Path, headers: &csv::StringRecord) -> Result<Vec<usize>> {
    let mut numbered: Vec<(usize, usize)> = headers
        .iter()
        .enumerate()
        .filter_map(|(c, h)| {
            let n: usize = h.strip_prefix("force_")?.parse().ok()?;
            Some((n, c))
        })
        .collect();
    numbered.sort_unstable();
    for (k, &(n, _)) in numbered.iter().enumerate() {
        if n != k + 2 {
            return Err(IngestError::format(
                path,
                Location::Line(1),
                format!("numbered force columns force_2, force_3, … without gaps or repeats (column force_{})", k + 2),
                format!("force_{n}"),
            ));
        }
    }
    Ok(numbered.into_iter().map(|(_, c)| c).collect())
}

/// Writes rows as a manifest (header included), quoting fields where CSV needs it; the
/// columns `force_2`, … are written when a row has more than one force file.
pub fn write(rows: &[ManifestRow]) -> String {
    let extra = rows.iter().map(|r| r.force.len()).max().unwrap_or(1).max(1) - 1;
    let mut w = csv::Writer::from_writer(Vec::new());
    let header: Vec<String> = COLUMNS
        .iter()
        .map(|c| c.to_string())
        .chain((0..extra).map(|k| format!("force_{}", k + 2)))
        .collect();
    let _ = w.write_record(&header);
    for r in rows {
        let mass = r.mass_kg.map(|m| format!("{m}")).unwrap_or_default();
        let first = r.force.first().cloned().unwrap_or_default();
        let fields = [
            r.subject.clone(),
            r.condition.clone(),
            r.trial.clone(),
            r.markers.clone(),
            first,
            mass,
        ]
        .into_iter()
        .chain((0..extra).map(|k| r.force.get(k + 1).cloned().unwrap_or_default()));
        let _ = w.write_record(fields.collect::<Vec<_>>());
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
            force: vec![format!("{subject}/m_f_1.tsv")],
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
    fn several_force_files_are_numbered_columns() {
        let mut two = row("S01", Some(70.0));
        two.force.push("S01/m_f_2.tsv".into());
        let rows = vec![two, row("S02", None)];
        let text = write(&rows);
        assert!(text.starts_with("subject,condition,trial,markers,force,mass_kg,force_2\n"));
        let back = parse(Path::new("trials.csv"), text.as_bytes()).unwrap();
        assert_eq!(back[0].force, rows[0].force);
        assert_eq!(back[1].force, rows[1].force);
        let e = parse(
            Path::new("trials.csv"),
            b"subject,condition,trial,markers,force,force_3\nS,1,1,m,a,b\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("line 1") && e.contains("force_3"), "{e}");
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
