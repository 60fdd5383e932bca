//! The sample budget: how many values one trial's reader may hold, counted before it
//! allocates. The byte limit (`ingest.max_input_mb`) stops files that are large; this stops
//! files that are small but dense (a column of `0` lines, a C3D of int16 samples), whose values
//! take many more bytes in memory than in the file. One held sample is one 8-byte word as the
//! readers store it: a marker sample is [`WORDS_PER_MARKER_SAMPLE`] words, a plate sample
//! [`WORDS_PER_PLATE_SAMPLE`].

use crate::error::{IngestError, Location, Result};
use std::path::Path;

/// Default budget, millions of held words (`ingest.max_samples_m`): 10 minutes of 2 plates at
/// 2 kHz with 80 markers at 200 Hz (62.4 M), twenty times a 30 s hopping trial; 512 MB of held
/// values.
pub const DEFAULT_MAX_SAMPLES_M: f64 = 64.0;

/// Words a marker sample takes as held (an optional 3-vector).
pub const WORDS_PER_MARKER_SAMPLE: u64 = 4;

/// Words a plate sample takes as held (force, moment and an optional exported CoP).
pub const WORDS_PER_PLATE_SAMPLE: u64 = 10;

/// The most words one trial's readers may hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SampleBudget {
    /// Largest number of held words.
    pub max_words: u64,
}

impl Default for SampleBudget {
    fn default() -> Self {
        SampleBudget::from_millions(DEFAULT_MAX_SAMPLES_M)
    }
}

impl SampleBudget {
    /// The budget of `ingest.max_samples_m` (millions of words).
    pub fn from_millions(m: f64) -> Self {
        SampleBudget {
            max_words: (m * 1e6) as u64,
        }
    }

    /// Refuses `words` beyond the budget, naming the file, what it holds and the setting.
    pub fn admit(&self, path: &Path, holds: &str, words: u64) -> Result<()> {
        if words <= self.max_words {
            return Ok(());
        }
        Err(IngestError::format(
            path,
            Location::File,
            format!(
                "at most {:.1} M held samples (raise `ingest.max_samples_m` for longer recordings)",
                self.max_words as f64 / 1e6
            ),
            format!("{holds}: {:.1} M", words as f64 / 1e6),
        ))
    }

    /// Refuses a text whose held words at `cost` ([`TextCost::words`]), added to the words
    /// the trial's other files hold (`spent`, which then counts this text too), pass the
    /// budget: checked on the whole text before a reader parses it. The budget is the
    /// trial's, so a trial of many files cannot hold many budgets.
    pub fn admit_text(
        &self,
        path: &Path,
        text: &str,
        cost: TextCost,
        spent: &std::cell::Cell<u64>,
    ) -> Result<()> {
        let shape = TextShape::of(text);
        let words = cost.words(shape).saturating_add(spent.get());
        let others = match spent.get() {
            0 => String::new(),
            w => format!(
                ", with the trial's other files {:.1} M words",
                w as f64 / 1e6
            ),
        };
        self.admit(
            path,
            &format!(
                "{:.1} M fields on {:.1} M lines of text{others}",
                shape.fields as f64 / 1e6,
                shape.lines as f64 / 1e6
            ),
            words,
        )?;
        spent.set(words);
        Ok(())
    }
}

/// What a text format's reader holds per field and per line of its text, at most.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TextCost {
    /// Held words per field.
    pub per_field: f64,
    /// Held words per line.
    pub per_line: f64,
}

impl TextCost {
    /// The words held for a text of this shape.
    pub fn words(&self, shape: TextShape) -> u64 {
        (shape.fields as f64 * self.per_field + shape.lines as f64 * self.per_line).ceil() as u64
    }
}

/// How many fields and lines a text has, as upper bounds of what any reader can find in it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TextShape {
    /// Fields: one per delimiter (tab, comma, semicolon, line end), or one per run of other
    /// characters between spaces, whichever is more. Empty fields count (a row of commas holds
    /// as many cells as a row of numbers).
    pub fields: u64,
    /// Lines (line ends, plus one).
    pub lines: u64,
}

impl TextShape {
    /// The shape of `text`, in one pass over its bytes.
    pub fn of(text: &str) -> Self {
        let (mut delimiters, mut lines, mut tokens, mut in_token) = (1u64, 1u64, 0u64, false);
        for &b in text.as_bytes() {
            let space = matches!(b, b' ' | b'\r');
            let delimiter = matches!(b, b'\t' | b',' | b';' | b'\n');
            delimiters += u64::from(delimiter);
            lines += u64::from(b == b'\n');
            let token = !(space || delimiter);
            tokens += u64::from(token && !in_token);
            in_token = token;
        }
        TextShape {
            fields: delimiters.max(tokens),
            lines,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_count_every_cell_empty_or_not() {
        let shape = |t: &str| {
            let s = TextShape::of(t);
            (s.fields, s.lines)
        };
        assert_eq!(shape("1\t2\t3\n4\t5\t6"), (6, 2));
        assert_eq!(shape(",,,\n,,,"), (8, 2));
        assert_eq!(shape("  1.0   2.0\n  3.0   4.0"), (4, 2));
        assert_eq!(shape(""), (1, 1));
    }

    #[test]
    fn the_budget_names_the_file_and_the_setting() {
        let b = SampleBudget::from_millions(1e-5);
        assert!(b.admit(Path::new("a.tsv"), "x", 10).is_ok());
        let cost = TextCost {
            per_field: 0.0,
            per_line: 1.0,
        };
        let spent = std::cell::Cell::new(0);
        let e = b
            .admit_text(Path::new("a.tsv"), &"0\n".repeat(200), cost, &spent)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("a.tsv") && e.contains("ingest.max_samples_m"),
            "{e}"
        );
        // Two files of one trial share its budget: 6 words each fit once, not twice.
        assert!(b
            .admit_text(Path::new("f1"), "0\n0\n0\n0\n0\n0", cost, &spent)
            .is_ok());
        assert_eq!(spent.get(), 6);
        let e = b
            .admit_text(Path::new("f2"), "0\n0\n0\n0\n0\n0", cost, &spent)
            .unwrap_err()
            .to_string();
        assert!(e.contains("f2") && e.contains("other files"), "{e}");
    }
}
