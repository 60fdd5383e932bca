//! The input: one curve per subject and condition over the same nodes, from a long-form CSV
//! (`subject,condition,node,value`, or a run's `subject_curves.csv` with one column per quantity).

use crate::error::StatsError;
use std::collections::BTreeMap;
use std::path::Path;

/// One subject's mean curve in one condition.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Subject label.
    pub subject: String,
    /// Condition label.
    pub condition: String,
    /// The value at each node (NaN where undefined).
    pub values: Vec<f64>,
}

/// Curves over a common set of nodes, ready for a test.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveSet {
    /// The curves, sorted by subject then condition.
    pub curves: Vec<Curve>,
    /// Index of the first node kept (nodes where any curve is undefined are trimmed at the ends).
    pub first_node: usize,
    /// Nodes in the input before trimming.
    pub input_nodes: usize,
}

/// Largest file `read_long_csv` takes (a cohort's mean curves are a few MB).
pub const MAX_CSV_BYTES: u64 = 512 << 20;

/// Most values `read_long_csv` holds (10,000 subjects × 5 conditions × 100 nodes is 5 M); a
/// file of more short rows is refused before it is held.
pub const MAX_VALUES: usize = 16 << 20;

/// Reads long-form curves: the columns `subject`, `condition`, `node` and `column` (`value`
/// for a plain curves file, a quantity such as `stiffness_dimless` for a run's
/// `subject_curves.csv`). Empty cells are undefined values; nodes must be 0…Q−1 in each curve.
pub fn read_long_csv(path: &Path, column: &str) -> Result<Vec<Curve>, StatsError> {
    let fail = |message: String| StatsError::Read {
        path: path.to_path_buf(),
        message,
    };
    let size = std::fs::metadata(path)
        .map_err(|e| fail(e.to_string()))?
        .len();
    if size > MAX_CSV_BYTES {
        return Err(fail(format!(
            "{size} bytes, more than the {MAX_CSV_BYTES} a curves file may have"
        )));
    }
    let mut reader = csv::ReaderBuilder::new()
        .from_path(path)
        .map_err(|e| fail(e.to_string()))?;
    let headers = reader.headers().map_err(|e| fail(e.to_string()))?.clone();
    let find = |name: &str| {
        headers
            .iter()
            .position(|h| h.trim_start_matches('\u{feff}') == name)
            .ok_or_else(|| {
                fail(format!(
                    "no column `{name}` (columns: {})",
                    headers.iter().collect::<Vec<_>>().join(",")
                ))
            })
    };
    let (s, c, n, v) = (
        find("subject")?,
        find("condition")?,
        find("node")?,
        find(column)?,
    );
    let mut by: BTreeMap<(String, String), Vec<f64>> = BTreeMap::new();
    for (i, row) in reader.records().enumerate() {
        let line = i + 2;
        if i >= MAX_VALUES {
            return Err(fail(format!(
                "more than {MAX_VALUES} rows, the most a curves file may hold"
            )));
        }
        let row = row.map_err(|e| fail(format!("line {line}: {e}")))?;
        let cell = |k: usize| row.get(k).unwrap_or("").trim();
        let node: usize = cell(n).parse().map_err(|_| {
            fail(format!(
                "line {line}: node `{}` is not a whole number",
                cell(n)
            ))
        })?;
        let value = match cell(v) {
            "" | "NaN" | "nan" => f64::NAN,
            text => text
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    fail(format!(
                        "line {line}: {column} `{text}` is not a finite number"
                    ))
                })?,
        };
        let curve = by
            .entry((cell(s).to_string(), cell(c).to_string()))
            .or_default();
        if node != curve.len() {
            return Err(fail(format!(
                "line {line}: node {node} of subject {} in condition {}, expected node {} (nodes run 0…Q−1 in order, once per curve)",
                cell(s), cell(c), curve.len()
            )));
        }
        curve.push(value);
    }
    Ok(by
        .into_iter()
        .map(|((subject, condition), values)| Curve {
            subject,
            condition,
            values,
        })
        .collect())
}

impl CurveSet {
    /// Checks that every curve has the same nodes and trims the nodes at either end where any
    /// curve is undefined (a spring quantity near touch-down or take-off); an undefined value
    /// inside the kept span is refused.
    pub fn new(mut curves: Vec<Curve>) -> Result<CurveSet, StatsError> {
        curves.sort_by(|a, b| (&a.subject, &a.condition).cmp(&(&b.subject, &b.condition)));
        let q = curves
            .first()
            .map(|c| c.values.len())
            .ok_or_else(|| StatsError::Design("no curves".into()))?;
        if let Some(c) = curves.iter().find(|c| c.values.len() != q) {
            return Err(StatsError::Design(format!(
                "subject {} in condition {} has {} nodes, the first curve {q}",
                c.subject,
                c.condition,
                c.values.len()
            )));
        }
        let defined = |j: usize| curves.iter().all(|c| c.values[j].is_finite());
        let first = (0..q)
            .find(|&j| defined(j))
            .ok_or_else(|| StatsError::Design("no node where every curve has a value".into()))?;
        let last = (0..q).rev().find(|&j| defined(j)).unwrap_or(first);
        if let Some(j) = (first..=last).find(|&j| !defined(j)) {
            let c = curves
                .iter()
                .find(|c| !c.values[j].is_finite())
                .map(|c| (&c.subject, &c.condition));
            return Err(StatsError::Design(format!(
                "node {j} is undefined inside the curves (first: {c:?}); a gap inside stance cannot be tested"
            )));
        }
        if last - first + 1 < 3 {
            return Err(StatsError::Design(format!(
                "only {} node(s) where every curve has a value; at least 3 are needed",
                last - first + 1
            )));
        }
        for c in &mut curves {
            c.values = c.values[first..=last].to_vec();
        }
        Ok(CurveSet {
            curves,
            first_node: first,
            input_nodes: q,
        })
    }

    /// Nodes per curve after trimming.
    pub fn nodes(&self) -> usize {
        self.curves.first().map_or(0, |c| c.values.len())
    }

    /// The condition labels, sorted by their number where all are numbers, else as text.
    pub fn conditions(&self) -> Vec<String> {
        let mut c: Vec<String> = self.curves.iter().map(|c| c.condition.clone()).collect();
        c.sort();
        c.dedup();
        sort_conditions(&mut c);
        c
    }

    /// The subject labels, sorted.
    pub fn subjects(&self) -> Vec<String> {
        let mut s: Vec<String> = self.curves.iter().map(|c| c.subject.clone()).collect();
        s.dedup();
        s
    }
}

/// Sorts condition labels by their value where every label is a number, else as text.
pub fn sort_conditions(c: &mut [String]) {
    if c.iter().all(|x| x.parse::<f64>().is_ok()) {
        c.sort_by(|a, b| {
            a.parse::<f64>()
                .unwrap_or(0.0)
                .total_cmp(&b.parse::<f64>().unwrap_or(0.0))
        });
    }
}
