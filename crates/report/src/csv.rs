//! The tables' CSV bytes, written as polars' `CsvWriter` writes them (comma, `\n`, quotes only
//! where needed, empty fields for nulls, floats by zmij's shortest round trip, integers by
//! itoa) but in one pass over the columns without polars' thread pool, which on two cores
//! competes with the figures. Columns of other types than f64, u32, string and bool are left
//! to polars (`None`).

use polars::prelude::*;

/// One column's values in row order.
enum Values<'a> {
    F64(Box<dyn Iterator<Item = Option<f64>> + 'a>),
    U32(Box<dyn Iterator<Item = Option<u32>> + 'a>),
    Str(Box<dyn Iterator<Item = Option<&'a str>> + 'a>),
    Bool(Box<dyn Iterator<Item = Option<bool>> + 'a>),
}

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

/// A text cell as [`push_str`] writes it, through [`spreadsheet_text`].
fn push_cell(buf: &mut Vec<u8>, s: &str) {
    push_str(buf, &spreadsheet_text(s));
}

/// A string field as polars quotes it (`QuoteStyle::Necessary`): `""` for the empty string,
/// quoted (quotes doubled) when it holds a comma, a quote, `\n` or `\r`.
fn push_str(buf: &mut Vec<u8>, s: &str) {
    let b = s.as_bytes();
    if b.is_empty() {
        buf.extend_from_slice(b"\"\"");
        return;
    }
    if !b.iter().any(|&c| matches!(c, b',' | b'"' | b'\n' | b'\r')) {
        buf.extend_from_slice(b);
        return;
    }
    buf.push(b'"');
    for &c in b {
        if c == b'"' {
            buf.push(b'"');
        }
        buf.push(c);
    }
    buf.push(b'"');
}

/// Writes the CSV text of `df` (with its header line when `header`) to `w`, a megabyte at a
/// time; `None` (nothing written) when a column's type is not one this writer knows.
pub fn write_csv(
    df: &DataFrame,
    header: bool,
    w: &mut impl std::io::Write,
) -> Option<std::io::Result<()>> {
    const FLUSH: usize = 1 << 20;
    let columns = df.columns();
    let mut values = Vec::with_capacity(columns.len());
    for c in columns {
        let s = c.as_materialized_series();
        values.push(match s.dtype() {
            DataType::Float64 => Values::F64(Box::new(s.f64().ok()?.iter())),
            DataType::UInt32 => Values::U32(Box::new(s.u32().ok()?.iter())),
            DataType::String => Values::Str(Box::new(s.str().ok()?.iter())),
            DataType::Boolean => Values::Bool(Box::new(s.bool().ok()?.iter())),
            _ => return None,
        });
    }
    let mut buf = Vec::with_capacity(FLUSH + 4096);
    let buf = &mut buf;
    if header {
        for (k, c) in columns.iter().enumerate() {
            if k > 0 {
                buf.push(b',');
            }
            push_str(buf, c.name());
        }
        buf.push(b'\n');
    }
    if df.width() == 0 {
        return Some(w.write_all(buf));
    }
    let (mut float, mut int) = (zmij::Buffer::new(), itoa::Buffer::new());
    for _ in 0..df.height() {
        for (k, v) in values.iter_mut().enumerate() {
            if k > 0 {
                buf.push(b',');
            }
            match v {
                Values::F64(it) => {
                    if let Some(x) = it.next().flatten() {
                        buf.extend_from_slice(float.format(x).as_bytes());
                    }
                }
                Values::U32(it) => {
                    if let Some(x) = it.next().flatten() {
                        buf.extend_from_slice(int.format(x).as_bytes());
                    }
                }
                Values::Str(it) => {
                    if let Some(x) = it.next().flatten() {
                        push_cell(buf, x);
                    }
                }
                Values::Bool(it) => {
                    if let Some(x) = it.next().flatten() {
                        buf.extend_from_slice(if x { b"true" } else { b"false" });
                    }
                }
            }
        }
        buf.push(b'\n');
        if buf.len() >= FLUSH {
            if let Err(e) = w.write_all(buf) {
                return Some(Err(e));
            }
            buf.clear();
        }
    }
    Some(w.write_all(buf))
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
        let df = DataFrame::new(
            names.len(),
            vec![Column::new("subject".into(), names.to_vec())],
        )
        .unwrap();
        let mut out = Vec::new();
        write_csv(&df, true, &mut out).unwrap().unwrap();
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "subject\n\"'=HYPERLINK(\"\"x\"\")\"\n'+1\n'-S1\n'@SUM(A1)\n'\tS\nS=1\nS01\n"
        );
    }

    fn polars_csv(df: &mut DataFrame, header: bool) -> Vec<u8> {
        let mut out = Vec::new();
        CsvWriter::new(&mut out)
            .include_header(header)
            .finish(df)
            .unwrap();
        out
    }

    #[test]
    fn the_bytes_are_polars_csv_writers() {
        let floats: Vec<Option<f64>> = vec![
            Some(0.0),
            Some(-0.0),
            Some(1e-300),
            Some(5e-324),
            Some(1e21),
            Some(1e16),
            Some(123456789.123),
            Some(0.1 + 0.2),
            Some(-2.5e-7),
            Some(f64::NAN),
            Some(f64::INFINITY),
            Some(f64::NEG_INFINITY),
            None,
            Some(1.0),
        ];
        let n = floats.len();
        let ints: Vec<Option<u32>> = (0..n as u32)
            .map(|i| (i % 5 != 3).then_some(i * 123_456_789 % u32::MAX))
            .collect();
        let strs = [
            "",
            "a,b",
            "q\"uote",
            "line\nbreak",
            "cr\r",
            "plain",
            "é ü",
            "\"",
            " sp ",
            "x",
            "1.2",
            "S01",
            "a;b",
            "tab\tin",
        ];
        let strings: Vec<Option<&str>> = (0..n)
            .map(|i| (i != 6).then_some(strs[i % strs.len()]))
            .collect();
        let bools: Vec<Option<bool>> = (0..n).map(|i| (i % 4 != 2).then_some(i % 3 == 0)).collect();
        let mut df = DataFrame::new(
            n,
            vec![
                Column::new("f".into(), floats),
                Column::new("u".into(), ints),
                Column::new("name, with comma".into(), strings),
                Column::new("b".into(), bools),
                Column::new("".into(), vec![1.5f64; n]),
            ],
        )
        .unwrap();
        for header in [true, false] {
            let mut ours = Vec::new();
            write_csv(&df, header, &mut ours).unwrap().unwrap();
            let theirs = polars_csv(&mut df, header);
            assert_eq!(
                String::from_utf8_lossy(&ours),
                String::from_utf8_lossy(&theirs)
            );
        }
        // No rows: the header alone, as polars writes it.
        let mut empty = df.head(Some(0));
        let mut ours = Vec::new();
        write_csv(&empty, true, &mut ours).unwrap().unwrap();
        assert_eq!(ours, polars_csv(&mut empty, true));
    }

    #[test]
    fn other_column_types_are_left_to_polars() {
        let df = DataFrame::new(2, vec![Column::new("i".into(), vec![1i64, 2])]).unwrap();
        let mut buf = b"kept".to_vec();
        assert!(write_csv(&df, true, &mut buf).is_none());
        assert_eq!(buf, b"kept");
    }
}
