//! The tables' CSV: polars' `CsvWriter` (comma, `\n`, quotes only where needed, empty fields
//! for nulls), each text cell a spreadsheet would run as a formula written as text first. One
//! writer: a private one, written to spare polars' thread pool on two cores, wrote the same
//! bytes no faster at cohort scale (BENCHMARKS.md, issue 28) and is gone.

use polars::prelude::*;

/// Whether a text cell would be taken for a formula by a spreadsheet: it starts with `=`, `+`,
/// `-`, `@`, a tab or a carriage return (the OWASP list).
pub fn looks_like_formula(s: &str) -> bool {
    matches!(
        s.as_bytes().first(),
        Some(b'=' | b'+' | b'-' | b'@' | b'\t' | b'\r')
    )
}

/// A text cell of any CSV legspring writes (tables, `failures.csv`): an apostrophe in front
/// when it [`looks_like_formula`], so that a spreadsheet shows it as text instead of running
/// it. The Parquet tables keep every value as it is.
pub fn spreadsheet_text(s: &str) -> std::borrow::Cow<'_, str> {
    if looks_like_formula(s) {
        std::borrow::Cow::Owned(format!("'{s}"))
    } else {
        std::borrow::Cow::Borrowed(s)
    }
}

/// `df`'s text columns with every cell through [`spreadsheet_text`]; `None` when no cell
/// needs it (the table is written as it is, uncopied).
fn formulas_as_text(df: &DataFrame) -> PolarsResult<Option<DataFrame>> {
    let text = |c: &Column| -> PolarsResult<bool> {
        Ok(c.dtype() == &DataType::String
            && c.as_materialized_series()
                .str()?
                .iter()
                .flatten()
                .any(looks_like_formula))
    };
    let needs = df
        .columns()
        .iter()
        .map(text)
        .collect::<PolarsResult<Vec<bool>>>()?;
    if !needs.contains(&true) {
        return Ok(None);
    }
    let columns = df
        .columns()
        .iter()
        .zip(needs)
        .map(|(c, needed)| {
            if !needed {
                return Ok(c.clone());
            }
            let cells: Vec<Option<String>> = c
                .as_materialized_series()
                .str()?
                .iter()
                .map(|v| v.map(|s| spreadsheet_text(s).into_owned()))
                .collect();
            Ok(Column::new(c.name().clone(), cells))
        })
        .collect::<PolarsResult<Vec<Column>>>()?;
    Ok(Some(DataFrame::new(df.height(), columns)?))
}

/// Writes the CSV text of `df` (with its header line when `header`) to `w`.
pub fn write_csv(
    df: &mut DataFrame,
    header: bool,
    w: &mut impl std::io::Write,
) -> PolarsResult<()> {
    let mut safe = formulas_as_text(df)?;
    CsvWriter::new(w)
        .include_header(header)
        .finish(safe.as_mut().unwrap_or(df))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_cells_a_spreadsheet_would_run_are_shown_as_text() {
        let names = [
            "=HYPERLINK(\"x\")",
            "+1",
            "-S1",
            "@SUM(A1)",
            "\tS",
            "S=1",
            "S01",
        ];
        let mut df = DataFrame::new(
            names.len(),
            vec![
                Column::new("subject".into(), names.to_vec()),
                Column::new("x".into(), vec![-1.5f64; names.len()]),
            ],
        )
        .unwrap();
        let mut out = Vec::new();
        write_csv(&mut df, true, &mut out).unwrap();
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "subject,x\n\"'=HYPERLINK(\"\"x\"\")\",-1.5\n'+1,-1.5\n'-S1,-1.5\n'@SUM(A1),-1.5\n'\tS,-1.5\nS=1,-1.5\nS01,-1.5\n"
        );
        // The table itself (and so its Parquet file) keeps the values as they are.
        assert_eq!(
            df.column("subject").unwrap().str().unwrap().get(1),
            Some("+1")
        );
    }

    #[test]
    fn a_table_without_formulas_is_written_as_polars_writes_it() {
        let mut df = DataFrame::new(
            2,
            vec![
                Column::new("s".into(), vec![Some("a,b"), None]),
                Column::new("f".into(), vec![Some(0.1 + 0.2), None]),
            ],
        )
        .unwrap();
        assert!(formulas_as_text(&df).unwrap().is_none());
        let mut out = Vec::new();
        write_csv(&mut df, true, &mut out).unwrap();
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "s,f\n\"a,b\",0.30000000000000004\n,\n"
        );
    }
}
