//! The one reader of labelled text tables: the data rows under a row of column labels, as
//! every text format holds them (Nexus sections, TRC, MOT/STO, `.forces`, BioWare, vertical
//! force texts, QTM exports). Each format reads its own header and says which columns it
//! wants; the rows are read here, by one set of rules:
//!
//! - **Rows.** Blank lines before the first row and after the last are skipped. A blank line
//!   between rows ends the table where a format's tables end at one ([`End::BlankLine`], Nexus
//!   sections) and is refused everywhere else, naming the line.
//! - **Fields.** A row holds one field per label. A row with fewer is refused as cut short
//!   (exporters write every cell of a row, empty ones included; with space-separated columns
//!   an empty cell also shows as a short row). Fields beyond the labels must be empty (a
//!   trailing delimiter); a value there is refused.
//! - **Cells.** Numbers follow [`parse_field`] (NaN, infinities and absurd magnitudes refused).
//!   An empty cell of a signal (force, moment, time, index) is refused naming its line and
//!   column, never read as 0; an empty cell of a coordinate (marker, CoP) is a gap, held as
//!   NaN (no number in a file reads as NaN). Columns a format does not ask for are not read.
//! - **Counts.** A header's row count that disagrees with the rows is refused (a file cut at a
//!   row boundary looks like a wrong count); an index column must go up by one per row and a
//!   time column must be evenly spaced, so a repeated or deleted row is named by its line.
//!
//! Values are held column by column, 8 bytes each: a table's memory is its wanted cells, not
//! its rows.

use super::lab::{rate_from_times, Delimiter};
use super::text::{field_value, tab_fields};
use crate::error::{IngestError, Location, Result};
use std::path::Path;

/// What an empty cell of a column means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cell {
    /// A signal (force, moment, time, index): an empty cell is refused.
    Signal,
    /// A coordinate (a marker's, a CoP's): an empty cell is a gap, held as NaN.
    Gap,
}

/// Where a table's data rows end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// At the end of the file; a blank line between rows is refused.
    File,
    /// At the first blank line after a row (or the end of the file).
    BlankLine,
}

/// A labelled table: its column labels and the text of its data rows.
#[derive(Debug)]
pub struct Table<'a> {
    path: &'a Path,
    delimiter: Delimiter,
    labels: Vec<String>,
    label_line: usize,
    body: &'a str,
    first_line: usize,
    end: End,
}

/// The columns a format asked for, as read: one `Vec` per wanted column, in the order asked.
#[derive(Debug, Clone)]
pub struct Body {
    /// The values of each wanted column (NaN for a coordinate's gap).
    pub columns: Vec<Vec<f64>>,
    /// The line of the first row (1-based); row `i` is on line `first_line + i`.
    pub first_line: usize,
    /// The lines the table took from its body's start, up to and including a blank line that
    /// ended it ([`End::BlankLine`]).
    pub lines_used: usize,
    /// The bytes of those lines (with their line ends).
    pub bytes_used: usize,
}

impl<'a> Table<'a> {
    /// A table of `labels` (the label row on `label_line`, 0 where the header's counts name the
    /// columns), whose rows are `body`, the text from the line after the label row (and any
    /// unit rows), which is line `first_line`.
    pub fn new(
        path: &'a Path,
        delimiter: Delimiter,
        labels: Vec<String>,
        label_line: usize,
        body: &'a str,
        first_line: usize,
        end: End,
    ) -> Self {
        Table {
            path,
            delimiter,
            labels,
            label_line,
            body,
            first_line,
            end,
        }
    }

    /// The column labels.
    pub fn labels(&self) -> &[String] {
        &self.labels
    }

    /// The index of the column with this label (case and surrounding space ignored).
    pub fn column(&self, name: &str) -> Option<usize> {
        self.labels
            .iter()
            .position(|l| l.trim().eq_ignore_ascii_case(name))
    }

    /// [`Table::column`], refused naming the label row when there is none.
    pub fn require(&self, name: &str) -> Result<usize> {
        self.column(name).ok_or_else(|| {
            IngestError::format(
                self.path,
                Location::Line(self.label_line),
                format!("a `{name}` column"),
                format!("columns {}", self.listed()),
            )
        })
    }

    /// Where the labels come from, for messages: a label row, or (line 0) the header's counts.
    fn one_per(&self) -> String {
        match self.label_line {
            0 => "one per column the header names".into(),
            l => format!("one per column label on line {l}"),
        }
    }

    /// The first labels, for messages.
    fn listed(&self) -> String {
        let shown: Vec<&str> = self.labels.iter().take(8).map(String::as_str).collect();
        let more = if self.labels.len() > 8 { " …" } else { "" };
        format!("{}{more}", shown.join(" "))
    }

    /// Reads the rows, keeping the `wanted` columns (index, what an empty cell means).
    pub fn read(&self, wanted: &[(usize, Cell)]) -> Result<Body> {
        let width = self.labels.len();
        let mut slots: Vec<Option<(usize, Cell)>> = vec![None; width];
        // A column wanted twice is read once and copied; one beyond the labels is refused.
        let mut copies = Vec::new();
        for (k, &(c, cell)) in wanted.iter().enumerate() {
            match slots.get_mut(c) {
                Some(Some((first, _))) => copies.push((k, *first)),
                Some(s) => *s = Some((k, cell)),
                None => {
                    return Err(IngestError::format(
                        self.path,
                        Location::Line(self.label_line),
                        format!("a label for column {}", c + 1),
                        format!("{width} labels"),
                    ))
                }
            }
        }
        // Capacity from the text's length (every row holds at least a byte a field), never
        // from a header's count.
        let cap = self.body.len() / (2 * width.max(1)) + 1;
        let mut columns: Vec<Vec<f64>> = wanted.iter().map(|_| Vec::with_capacity(cap)).collect();
        let body = self.body.trim_end_matches(['\n', '\r', ' ', '\t']);
        let mut first_row = None;
        let (mut lines_used, mut bytes_used) = (0, 0);
        for (i, raw) in body.split('\n').enumerate() {
            let line = self.first_line + i;
            let row = raw.strip_suffix('\r').unwrap_or(raw);
            lines_used = i + 1;
            bytes_used = (bytes_used + raw.len() + 1).min(self.body.len());
            if self.is_blank(row) {
                match (first_row, self.end) {
                    (None, _) => continue,
                    (Some(_), End::BlankLine) => break,
                    (Some(_), End::File) => {
                        return Err(IngestError::format(
                            self.path,
                            Location::Line(line),
                            "a data row (the rows of a table are not interrupted)",
                            "a blank line",
                        ))
                    }
                }
            }
            first_row.get_or_insert(line);
            self.read_row(line, row, &slots, &mut columns)?;
        }
        for c in columns.iter_mut() {
            c.shrink_to_fit();
        }
        for (k, first) in copies {
            columns[k] = columns[first].clone();
        }
        Ok(Body {
            columns,
            first_line: first_row.unwrap_or(self.first_line),
            lines_used,
            bytes_used,
        })
    }

    /// Whether a row has no value in any field.
    fn is_blank(&self, row: &str) -> bool {
        match self.delimiter {
            Delimiter::Whitespace => row.trim().is_empty(),
            d => row.split(d.char()).all(|f| f.trim().is_empty()),
        }
    }

    /// Reads one row's wanted cells into `columns`, checking its field count.
    fn read_row(
        &self,
        line: usize,
        row: &str,
        slots: &[Option<(usize, Cell)>],
        columns: &mut [Vec<f64>],
    ) -> Result<()> {
        let width = slots.len();
        let mut n = 0;
        let mut take = |(field, plain): (&str, Option<f64>)| -> Result<()> {
            let c = n;
            n += 1;
            match slots.get(c) {
                Some(Some((k, cell))) => {
                    let v = field_value(self.path, line, c + 1, (field, plain))?;
                    columns[*k].push(self.cell(line, c, v, *cell)?);
                }
                Some(None) => {}
                None if field.trim().is_empty() => {}
                None => return Err(self.too_wide(line, c, field)),
            }
            Ok(())
        };
        match self.delimiter {
            Delimiter::Tab => tab_fields(row).try_for_each(&mut take)?,
            Delimiter::Whitespace => row
                .split_ascii_whitespace()
                .try_for_each(|f| take((f, None)))?,
            d => row.split(d.char()).try_for_each(|f| take((f, None)))?,
        }
        if n < width {
            return Err(IngestError::format(
                self.path,
                Location::Line(line),
                format!(
                    "{width} fields, {} (a row is written whole, empty cells included)",
                    self.one_per()
                ),
                format!("{n}: the row is cut short (the file was cut or edited)"),
            ));
        }
        Ok(())
    }

    /// A cell's value by what its column holds: a gap is NaN, an empty signal is refused.
    fn cell(&self, line: usize, c: usize, v: Option<f64>, cell: Cell) -> Result<f64> {
        match (v, cell) {
            (Some(v), _) => Ok(v),
            (None, Cell::Gap) => Ok(f64::NAN),
            (None, Cell::Signal) => Err(IngestError::format(
                self.path,
                Location::Line(line),
                format!("a `{}` value in column {}", self.labels[c].trim(), c + 1),
                "an empty field",
            )),
        }
    }

    /// The error of a value beyond the labels.
    fn too_wide(&self, line: usize, c: usize, field: &str) -> IngestError {
        IngestError::format(
            self.path,
            Location::Line(line),
            format!(
                "{} fields, {} (more only if empty)",
                self.labels.len(),
                self.one_per()
            ),
            format!(
                "`{}` in field {}",
                field.trim().chars().take(20).collect::<String>(),
                c + 1
            ),
        )
    }
}

impl Body {
    /// The number of rows read.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// The line of row `i`.
    pub fn line(&self, i: usize) -> usize {
        self.first_line + i
    }

    /// Checks the `lead` leading columns an export may have before its values (0, 1 or 2): an
    /// index (`index`: frame, sample) stepping by one, then a time that increases.
    pub fn check_lead(&self, path: &Path, lead: usize, index: &str) -> Result<()> {
        if lead >= 1 {
            self.check_steps(path, 0, index)?;
        }
        if lead >= 2 {
            self.check_increasing(path, 1, "time")?;
        }
        Ok(())
    }

    /// Refuses a row count other than the header's `stated` (its key `key`).
    pub fn check_count(&self, path: &Path, stated: usize, key: &str) -> Result<()> {
        if self.rows() == stated {
            return Ok(());
        }
        Err(IngestError::format(
            path,
            Location::Parameter(key.into()),
            format!("{stated} data rows ({key})"),
            format!("{} rows; the file may be truncated or edited", self.rows()),
        ))
    }

    /// Checks that wanted column `k`, an index (`what`: frame, sample), goes up by exactly one
    /// per row, so a shuffled, repeated or deleted row is refused naming its line.
    pub fn check_steps(&self, path: &Path, k: usize, what: &str) -> Result<()> {
        for (i, w) in self.columns[k].windows(2).enumerate() {
            if w[1] != w[0] + 1.0 {
                return Err(IngestError::format(
                    path,
                    Location::Line(self.line(i + 1)),
                    format!(
                        "{what} {} after {what} {} (rows in order, one per {what})",
                        w[0] + 1.0,
                        w[0]
                    ),
                    format!("{what} {}: rows shuffled, duplicated or missing", w[1]),
                ));
            }
        }
        Ok(())
    }

    /// Checks that wanted column `k` (`what`: a time) strictly increases, so rows out of order
    /// or repeated are refused naming the line.
    pub fn check_increasing(&self, path: &Path, k: usize, what: &str) -> Result<()> {
        for (i, w) in self.columns[k].windows(2).enumerate() {
            if !(w[1] > w[0]) {
                return Err(IngestError::format(
                    path,
                    Location::Line(self.line(i + 1)),
                    format!("a {what} after {}", w[0]),
                    format!("{}: rows out of order or duplicated", w[1]),
                ));
            }
        }
        Ok(())
    }

    /// The sample rate of wanted column `k`, a time column: evenly spaced times, else refused
    /// naming the line (see [`rate_from_times`]).
    pub fn rate_of(&self, path: &Path, k: usize) -> Result<f64> {
        rate_from_times(path, self.first_line, &self.columns[k])
    }

    /// Keeps rows `from..to` only.
    pub fn keep(&mut self, from: usize, to: usize) {
        for c in self.columns.iter_mut() {
            c.truncate(to);
            c.drain(..from.min(c.len()));
        }
        self.first_line += from;
    }

    /// Three wanted columns from `k` as a coordinate per row, divided by `div`: `None` where
    /// any of the three is a gap.
    pub fn triplets(&self, k: usize, div: f64) -> Vec<Option<[f64; 3]>> {
        let [x, y, z] = [k, k + 1, k + 2].map(|j| &self.columns[j]);
        x.iter()
            .zip(y)
            .zip(z)
            .map(|((&x, &y), &z)| {
                let p = [x, y, z];
                p.iter().all(|v| !v.is_nan()).then(|| p.map(|v| v / div))
            })
            .collect()
    }

    /// Three wanted signal columns from `k` as one vector per row, divided by `div`.
    pub fn vectors(&self, k: usize, div: f64) -> Vec<[f64; 3]> {
        let [x, y, z] = [k, k + 1, k + 2].map(|j| &self.columns[j]);
        x.iter()
            .zip(y)
            .zip(z)
            .map(|((&x, &y), &z)| [x / div, y / div, z / div])
            .collect()
    }
}

/// The text after its first `n` lines (each ended by `\n`), and the 1-based number of the line
/// it starts on: where a format's rows begin after its header and label rows.
pub fn after_lines(text: &str, n: usize) -> (&str, usize) {
    let skipped: usize = text.split_inclusive('\n').take(n).map(str::len).sum();
    (&text[skipped..], n + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str, d: Delimiter, end: End) -> Table<'_> {
        let (labels, body) = text.split_once('\n').unwrap();
        let labels = super::super::lab::split_row(labels, d)
            .into_iter()
            .map(|s| s.trim().to_string())
            .collect();
        Table::new(Path::new("t.txt"), d, labels, 1, body, 2, end)
    }

    fn err(r: Result<Body>) -> String {
        r.unwrap_err().to_string()
    }

    #[test]
    fn rows_are_read_by_one_rule_for_every_delimiter() {
        for (d, sep) in [
            (Delimiter::Tab, "\t"),
            (Delimiter::Comma, ","),
            (Delimiter::Semicolon, ";"),
            (Delimiter::Whitespace, "  "),
        ] {
            let text = ["t", "f", "x"].join(sep)
                + "\n\n"
                + &["0", "1", "5"].join(sep)
                + "\r\n"
                + &["0.5", "2", "6"].join(sep)
                + "\n\n";
            let t = table(&text, d, End::File);
            let b = t.read(&[(0, Cell::Signal), (2, Cell::Gap)]).unwrap();
            assert_eq!(b.columns, vec![vec![0.0, 0.5], vec![5.0, 6.0]], "{d:?}");
            assert_eq!(b.first_line, 3, "{d:?}");
            assert_eq!(b.rate_of(Path::new("t"), 0).unwrap(), 2.0);
            // A short row is cut short, whatever the delimiter.
            let cut = text.replace(&format!("{sep}6"), "");
            let e = err(table(&cut, d, End::File).read(&[(0, Cell::Signal)]));
            assert!(
                e.contains("line 4") && e.contains("cut short"),
                "{d:?}: {e}"
            );
            // A value beyond the labels is refused; an empty field there is a trailing delimiter.
            let wide = text
                .replace("\t6", "\t6\t7")
                .replace(",6", ",6,7")
                .replace(";6", ";6;7");
            if d != Delimiter::Whitespace {
                let e = err(table(&wide, d, End::File).read(&[(0, Cell::Signal)]));
                assert!(
                    e.contains("line 4") && e.contains("`7` in field 4"),
                    "{d:?}: {e}"
                );
                let trailing = text.replace(&format!("{sep}6"), &format!("{sep}6{sep}"));
                assert!(table(&trailing, d, End::File).read(&[]).is_ok(), "{d:?}");
            }
        }
    }

    #[test]
    fn empty_cells_are_gaps_or_refused_by_what_the_column_holds() {
        let text = "t\tfz\tcx\n0\t1\t\n0.1\t\t2\n";
        let t = table(text, Delimiter::Tab, End::File);
        let b = t.read(&[(0, Cell::Signal), (2, Cell::Gap)]).unwrap();
        assert!(b.columns[1][0].is_nan() && b.columns[1][1] == 2.0);
        let e = err(t.read(&[(1, Cell::Signal)]));
        assert!(
            e.contains("line 3") && e.contains("`fz` value in column 2"),
            "{e}"
        );
        // A column not asked for is not read.
        assert!(t.read(&[(0, Cell::Signal)]).is_ok());
    }

    #[test]
    fn a_blank_line_ends_a_section_or_is_refused() {
        let text = "frame,x\n1,2\n2,3\n,\n1,9\n";
        let b = table(text, Delimiter::Comma, End::BlankLine)
            .read(&[(0, Cell::Signal)])
            .unwrap();
        assert_eq!((b.rows(), b.lines_used), (2, 3));
        assert_eq!(&text[8 + b.bytes_used..], "1,9\n");
        let e = err(table(text, Delimiter::Comma, End::File).read(&[(0, Cell::Signal)]));
        assert!(e.contains("line 4") && e.contains("blank line"), "{e}");
    }

    #[test]
    fn counts_steps_and_keep() {
        let text = "i\tv\n1\t5\n2\t6\n4\t7\n";
        let mut b = table(text, Delimiter::Tab, End::File)
            .read(&[(0, Cell::Signal), (1, Cell::Signal)])
            .unwrap();
        let e = b
            .check_steps(Path::new("t"), 0, "sample")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 4") && e.contains("sample 3 after sample 2"),
            "{e}"
        );
        let e = b
            .check_count(Path::new("t"), 4, "N")
            .unwrap_err()
            .to_string();
        assert!(e.contains("4 data rows") && e.contains("3 rows"), "{e}");
        b.keep(1, 2);
        assert_eq!(after_lines("a\nb\r\nc", 2), ("c", 3));
        assert_eq!(after_lines("a", 3), ("", 4));
        assert_eq!((b.columns[1].clone(), b.first_line), (vec![6.0], 3));
    }
}
