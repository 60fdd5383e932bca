//! Shared plumbing of the text readers: file loading (plain or gzip), QTM header lines and the
//! one rule for numbers ([`parse_field`]); the rows themselves are read by [`super::table`].

use crate::error::{IngestError, Location, Result};
use std::path::Path;

/// Reads a text export into memory, decompressing gzip transparently (by magic bytes).
///
/// Refuses binary content (a C3D file renamed `.tsv`, say) and invalid UTF-8.
pub fn read_text(path: &Path) -> Result<String> {
    decode_text(
        path,
        crate::read_file(path)?,
        base::fsio::DEFAULT_MAX_INPUT_BYTES,
        "Qualisys QTM TSV",
    )
}

/// Turns file bytes into text: gunzips (by magic bytes), refuses binary data and bad UTF-8.
/// `path` only labels errors; decompressed text may not exceed `max_bytes`.
pub fn decode_text(path: &Path, raw: Vec<u8>, max_bytes: u64, format: &str) -> Result<String> {
    let bytes = if raw.starts_with(&[0x1f, 0x8b]) {
        base::fsio::gunzip_bounded(path, &raw, max_bytes)?
    } else {
        raw
    };
    if bytes.is_empty() {
        return Err(IngestError::format(
            path,
            Location::File,
            format!("a {format} file"),
            "an empty file",
        ));
    }
    if let Some(pos) = bytes.iter().take(4096).position(|&b| b == 0) {
        return Err(IngestError::format(
            path,
            Location::File,
            format!("a {format} file (text)"),
            format!("binary data (a NUL byte at offset {pos}); is this a C3D or other binary file with a text file's name?"),
        ));
    }
    String::from_utf8(bytes).map_err(|e| {
        IngestError::format(
            path,
            Location::File,
            "UTF-8 text",
            format!("invalid UTF-8 at byte {}", e.utf8_error().valid_up_to()),
        )
    })
}

/// One `KEY<TAB>value…` header line.
#[derive(Debug, Clone)]
pub struct HeaderLine<'a> {
    /// 1-based line number.
    pub line: usize,
    /// The key (first field).
    pub key: &'a str,
    /// The remaining fields.
    pub values: Vec<&'a str>,
}

/// A parsed header plus the position where the data rows start.
#[derive(Debug)]
pub struct Header<'a> {
    /// Header lines in file order.
    pub lines: Vec<HeaderLine<'a>>,
    /// Byte offset of the first line after the header.
    pub data_offset: usize,
    /// 1-based line number of the first line after the header.
    pub data_line: usize,
}

/// Splits a line into tab-separated fields after dropping a trailing `\r`.
pub fn fields(line: &str) -> impl Iterator<Item = &str> {
    line.strip_suffix('\r').unwrap_or(line).split('\t')
}

/// Whether a field starts like a number (the first data row begins here).
fn looks_numeric(field: &str) -> bool {
    let t = field.trim();
    t.parse::<f64>().is_ok()
}

impl<'a> Header<'a> {
    /// Reads header lines until the first line whose first field is numeric (or empty).
    pub fn parse(text: &'a str) -> Self {
        let mut lines = Vec::new();
        let mut offset = 0;
        let mut line_no = 1;
        for raw in text.split_inclusive('\n') {
            let line = raw.trim_end_matches(['\n', '\r']);
            let mut f = fields(line);
            let key = f.next().unwrap_or("");
            if key.is_empty() || looks_numeric(key) {
                break;
            }
            lines.push(HeaderLine {
                line: line_no,
                key,
                values: f.collect(),
            });
            offset += raw.len();
            line_no += 1;
        }
        Header {
            lines,
            data_offset: offset,
            data_line: line_no,
        }
    }

    /// The header line with this key.
    pub fn get(&self, key: &str) -> Option<&HeaderLine<'a>> {
        self.lines.iter().find(|l| l.key == key)
    }

    /// The first value of a required key.
    pub fn required(&self, path: &Path, key: &str) -> Result<&HeaderLine<'a>> {
        self.get(key).ok_or_else(|| {
            IngestError::format(
                path,
                Location::Parameter(key.to_string()),
                format!("a `{key}` header line"),
                "no such line",
            )
        })
    }

    /// A required numeric value.
    pub fn number(&self, path: &Path, key: &str) -> Result<f64> {
        let l = self.required(path, key)?;
        let v = l.values.first().copied().unwrap_or("").trim();
        let x: f64 = v.parse().map_err(|_| {
            IngestError::format(
                path,
                Location::Line(l.line),
                format!("a number after `{key}`"),
                format!("`{v}`"),
            )
        })?;
        if !x.is_finite() {
            return Err(IngestError::format(
                path,
                Location::Line(l.line),
                format!("a finite number after `{key}`"),
                format!("`{v}`"),
            ));
        }
        Ok(x)
    }

    /// An optional numeric value (error only when present but malformed).
    pub fn optional_number(&self, path: &Path, key: &str) -> Result<Option<f64>> {
        if self.get(key).is_some() {
            self.number(path, key).map(Some)
        } else {
            Ok(None)
        }
    }

    /// A required positive count.
    pub fn count(&self, path: &Path, key: &str) -> Result<usize> {
        let x = self.number(path, key)?;
        if x < 0.0 || x.fract() != 0.0 {
            let l = self.required(path, key)?;
            return Err(IngestError::format(
                path,
                Location::Line(l.line),
                format!("a non-negative whole number after `{key}`"),
                format!("{x}"),
            ));
        }
        Ok(x as usize)
    }
}

/// The data rows of a QTM export as a table of `labels` (the columns its header names): the
/// rows after the header, and after its optional column row (`column_row`).
pub fn qtm_table<'a>(
    path: &'a Path,
    text: &'a str,
    header: &Header,
    labels: Vec<String>,
    column_row: bool,
) -> super::table::Table<'a> {
    let body = &text[header.data_offset..];
    let (rows, _) = super::table::after_lines(body, usize::from(column_row));
    super::table::Table::new(
        path,
        super::lab::Delimiter::Tab,
        labels,
        if column_row { header.data_line } else { 0 },
        rows,
        header.data_line + usize::from(column_row),
        super::table::End::File,
    )
}

/// Three wanted columns of a QTM table from `k` as a point per row, divided by `div`: `None`
/// where a cell is empty or all three are 0 (QTM writes a missing point as zeros).
pub fn qtm_points(rows: &super::table::Body, k: usize, div: f64) -> Vec<Option<[f64; 3]>> {
    rows.triplets(k, div)
        .into_iter()
        .map(|p| p.filter(|p| *p != [0.0; 3]))
        .collect()
}

/// Fast path for plain decimals (`-123.456`, at most 15 significant digits, no exponent):
/// the integer mantissa divided by an exact power of ten is correctly rounded, so the result
/// is bit-identical to `str::parse`. Anything else returns `None` for the general parser.
#[inline]
fn plain_decimal(t: &str) -> Option<f64> {
    let (end, v) = plain_prefix(t.as_bytes(), 0);
    v.filter(|_| end == t.len())
}

/// The plain decimal (see [`plain_decimal`]) that starts at `b[i]`: the index after its last
/// digit, and its value unless it has no digit or more than 15.
#[inline(always)]
fn plain_prefix(b: &[u8], mut i: usize) -> (usize, Option<f64>) {
    const POW10: [f64; 16] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
    ];
    let neg = match b.get(i) {
        Some(b'-') => {
            i += 1;
            true
        }
        Some(b'+') => {
            i += 1;
            false
        }
        _ => false,
    };
    let (mut mantissa, mut count, mut frac) = (0u64, 0usize, 0usize);
    // Integer digits, then the fraction's: two tight loops instead of one with a flag.
    while let Some(d) = b.get(i).map(|c| c.wrapping_sub(b'0')).filter(|&d| d <= 9) {
        mantissa = mantissa.wrapping_mul(10).wrapping_add(d as u64);
        count += 1;
        i += 1;
    }
    if b.get(i) == Some(&b'.') {
        i += 1;
        while let Some(d) = b.get(i).map(|c| c.wrapping_sub(b'0')).filter(|&d| d <= 9) {
            mantissa = mantissa.wrapping_mul(10).wrapping_add(d as u64);
            count += 1;
            frac += 1;
            i += 1;
        }
    }
    if count == 0 || count > 15 {
        return (i, None);
    }
    let v = mantissa as f64 / POW10[frac];
    (i, Some(if neg { -v } else { v }))
}

/// One tab-separated field of `row` from byte `start`, scanned and, when it is a plain decimal
/// within [`MAX_MAGNITUDE`], parsed in the same pass: the index of the tab that ends it (or the
/// row's length) and that value. `None` leaves the field (`&row[start..end]`) to
/// [`parse_field`], which gives the same value for a plain decimal and handles everything else
/// (empty, spaces, exponents, errors).
#[inline(always)]
fn scan_field(row: &str, start: usize) -> (usize, Option<f64>) {
    let b = row.as_bytes();
    let (end, v) = plain_prefix(b, start);
    if end == b.len() || b[end] == b'\t' {
        return (end, v.filter(|v| v.abs() <= MAX_MAGNITUDE));
    }
    let rest = b[end..].iter().position(|&c| c == b'\t');
    (rest.map_or(b.len(), |k| end + k), None)
}

/// The tab-separated fields of a row, as `str::split('\t')` gives them, each with its value
/// when it is a plain decimal ([`scan_field`]: scanned and parsed in one pass); a field whose
/// value is `None` goes to [`parse_field`] (see [`field_value`]).
pub fn tab_fields(row: &str) -> TabFields<'_> {
    TabFields {
        row,
        pos: 0,
        done: false,
    }
}

/// Iterator of [`tab_fields`].
pub struct TabFields<'a> {
    row: &'a str,
    pos: usize,
    done: bool,
}

impl<'a> Iterator for TabFields<'a> {
    type Item = (&'a str, Option<f64>);
    // Inlined into the readers' row loops: a call per field costs a quarter of the parse.
    #[inline(always)]
    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let start = self.pos;
        let (end, plain) = scan_field(self.row, start);
        self.done = end == self.row.len();
        self.pos = end + 1;
        // A tab is ASCII, so both ends are char boundaries.
        Some((&self.row[start..end], plain))
    }
}

/// A field's value from [`tab_fields`]: the plain value it was scanned with, else
/// [`parse_field`]'s.
#[inline]
pub fn field_value(
    path: &Path,
    line: usize,
    column: usize,
    (field, plain): (&str, Option<f64>),
) -> Result<Option<f64>> {
    match plain {
        Some(x) => Ok(Some(x)),
        None => parse_field(path, line, column, field),
    }
}

/// Largest magnitude a text export's value may have (mm, N, N·mm, s alike): far beyond any
/// recording, small enough that sums and squares of a trial's values stay finite.
pub const MAX_MAGNITUDE: f64 = 1e9;

/// Parses one numeric field; `None` for an empty field.
///
/// Errors name the line and column; NaN, infinities and magnitudes above [`MAX_MAGNITUDE`] are
/// rejected.
#[inline]
pub fn parse_field(path: &Path, line: usize, column: usize, field: &str) -> Result<Option<f64>> {
    // Most fields have no surrounding space: skip the (Unicode) trim for them.
    let b = field.as_bytes();
    let plain_ends = |c: u8| c.is_ascii() && !c.is_ascii_whitespace();
    let t = match (b.first(), b.last()) {
        (Some(&f), Some(&l)) if plain_ends(f) && plain_ends(l) => field,
        _ => field.trim(),
    };
    if t.is_empty() {
        return Ok(None);
    }
    if let Some(v) = plain_decimal(t).filter(|v| v.abs() <= MAX_MAGNITUDE) {
        return Ok(Some(v));
    }
    match t.parse::<f64>() {
        Ok(x) if x.is_finite() && x.abs() <= MAX_MAGNITUDE => Ok(Some(x)),
        Ok(x) if x.is_finite() => Err(IngestError::format(
            path,
            Location::Line(line),
            format!("a number of magnitude at most {MAX_MAGNITUDE:e} in column {column} (no recording holds such values)"),
            format!("`{t}`"),
        )),
        Ok(_) => Err(IngestError::format(
            path,
            Location::Line(line),
            format!("a finite number in column {column}"),
            format!("`{t}`"),
        )),
        Err(_) => Err(IngestError::format(
            path,
            Location::Line(line),
            format!("a number in column {column}"),
            format!("`{t}`"),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_stops_at_first_numeric_row() {
        let text = "NO_OF_FRAMES\t2\r\nFREQUENCY\t100\r\n1\t0.0\t1.0\r\n2\t0.01\t2.0\r\n";
        let h = Header::parse(text);
        assert_eq!(h.lines.len(), 2);
        assert_eq!(h.data_line, 3);
        assert_eq!(&text[h.data_offset..], "1\t0.0\t1.0\r\n2\t0.01\t2.0\r\n");
        assert_eq!(h.number(Path::new("x"), "FREQUENCY").unwrap(), 100.0);
    }

    #[test]
    fn plain_decimals_parse_bit_identically() {
        let mut s = 1u64;
        for _ in 0..200_000 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let n = (s >> 20) as i64 % 10_000_000_000 - 5_000_000_000;
            let k = (s >> 8) as usize % 7;
            let text = if k == 0 {
                format!("{n}")
            } else {
                format!("{:.*}", k, n as f64 / 10f64.powi(k as i32))
            };
            assert_eq!(
                plain_decimal(&text).map(f64::to_bits),
                Some(text.parse::<f64>().unwrap().to_bits()),
                "{text}"
            );
        }
        for t in [
            "1e3",
            "1.2.3",
            "",
            "-",
            ".",
            "12345678901234567",
            "nan",
            "0x10",
        ] {
            assert!(plain_decimal(t).is_none(), "{t}");
        }
        assert_eq!(
            plain_decimal("-0.000").map(f64::to_bits),
            Some((-0.0f64).to_bits())
        );
        assert_eq!(plain_decimal(".5"), Some(0.5));
        assert_eq!(plain_decimal("5."), Some(5.0));
    }

    #[test]
    fn scanned_values_are_parse_fields_bit_for_bit() {
        let rows = [
            "1\t0.005\t-12.5\t\t3e2\t 7 \t+4.25\t",
            "",
            "\t\t",
            "12345678901234567\t1.0000000000000001\tx\t-0\t.5\t5.\t2000000000",
        ];
        for row in rows {
            let fields: Vec<_> = tab_fields(row).collect();
            assert_eq!(fields.len(), row.split('\t').count(), "{row:?}");
            for (field, plain) in fields {
                let slow = parse_field(Path::new("t"), 1, 1, field).ok().flatten();
                if let Some(v) = plain {
                    assert_eq!(Some(v.to_bits()), slow.map(f64::to_bits), "{field}");
                }
                let got = field_value(Path::new("t"), 1, 1, (field, plain))
                    .ok()
                    .flatten();
                assert_eq!(got.map(f64::to_bits), slow.map(f64::to_bits), "{field}");
            }
        }
    }

    #[test]
    fn tab_fields_split_as_str_split_does() {
        for row in [
            "",
            "\t",
            "a",
            "a\t",
            "\ta",
            "1\t2.5\t\t-3\t",
            "x\t\t\ty",
            "é\tü\t",
        ] {
            assert_eq!(
                tab_fields(row).map(|f| f.0).collect::<Vec<_>>(),
                row.split('\t').collect::<Vec<_>>(),
                "{row:?}"
            );
        }
    }

    #[test]
    fn fields_reject_nan_and_text() {
        let p = Path::new("f.tsv");
        assert_eq!(parse_field(p, 1, 1, " 2.5 ").unwrap(), Some(2.5));
        assert_eq!(parse_field(p, 1, 1, "").unwrap(), None);
        assert!(parse_field(p, 7, 3, "NaN")
            .unwrap_err()
            .to_string()
            .contains("line 7"));
        assert!(parse_field(p, 7, 3, "abc")
            .unwrap_err()
            .to_string()
            .contains("column 3"));
        assert!(parse_field(p, 7, 3, "inf").is_err());
    }
}
