//! Condition labels: the hopping frequency a label names (`1.2`, `1.2Hz`, `1.2 Hz`, `1,2 Hz`,
//! `f1.2`, `hop_1.2hz`), the order of conditions in tables' legends and figures (by frequency;
//! labels without one, such as `preferred`, by their measured mean hop frequency), and legend
//! labels.

use crate::model::TrialRecord;
use std::collections::BTreeMap;

/// Frequencies a label may name, Hz: human hopping on the spot.
const PLAUSIBLE_HZ: (f64, f64) = (0.2, 20.0);

/// The frequency a condition label names, Hz, if any.
///
/// The label holds exactly one number (`.` or `,` as the decimal mark), and the number is the
/// whole label, or carries a decimal mark, or is followed by `Hz`; before it only letters,
/// `_`, `-` or spaces (`f1.2`, `hop_1.2hz`), after it only `Hz` and spaces. So `S01` or
/// `trial2` name no frequency, `2` and `2 Hz` do.
pub fn frequency_hz(label: &str) -> Option<f64> {
    let l = label.trim().to_ascii_lowercase();
    let bytes = l.as_bytes();
    let start = bytes.iter().position(|b| b.is_ascii_digit())?;
    let mut end = start;
    let mut decimal = false;
    while end < bytes.len() {
        match bytes[end] {
            b'0'..=b'9' => end += 1,
            b'.' | b',' if !decimal && end + 1 < bytes.len() && bytes[end + 1].is_ascii_digit() => {
                decimal = true;
                end += 1;
            }
            _ => break,
        }
    }
    let prefix = &l[..start];
    let suffix = l[end..].trim();
    if !prefix
        .bytes()
        .all(|b| b.is_ascii_alphabetic() || matches!(b, b'_' | b'-' | b' '))
    {
        return None;
    }
    let hz = match suffix {
        "" => false,
        "hz" => true,
        _ => return None,
    };
    if !(prefix.is_empty() || decimal || hz) {
        return None;
    }
    let f: f64 = l[start..end].replace(',', ".").parse().ok()?;
    (f >= PLAUSIBLE_HZ.0 && f <= PLAUSIBLE_HZ.1).then_some(f)
}

/// Whether two condition labels name the same condition: equal, or naming the same frequency
/// (`1.2` and `1.2 Hz`).
pub fn same_condition(a: &str, b: &str) -> bool {
    a == b
        || matches!((frequency_hz(a), frequency_hz(b)), (Some(x), Some(y)) if (x - y).abs() < 1e-9)
}

/// A legend label: `1.2 Hz` for a bare number, the label itself otherwise.
pub fn legend_label(c: &str) -> String {
    if c.trim().parse::<f64>().is_ok() {
        format!("{c} Hz")
    } else {
        c.to_string()
    }
}

/// The mean hop frequency measured in each condition (1 / mean hop period over its accepted
/// stances), Hz: where labels without a frequency sit in the order.
pub fn measured_frequencies(records: &[TrialRecord]) -> BTreeMap<String, f64> {
    let mut periods: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for r in records {
        periods
            .entry(r.condition.clone())
            .or_default()
            .extend(r.accepted().filter_map(|s| s.hop_period_s));
    }
    periods
        .into_iter()
        .filter_map(|(c, p)| base::numeric::mean(&p).map(|m| (c, 1.0 / m)))
        .collect()
}

/// The sort key of a condition: the frequency it names, else its measured hop frequency, else
/// last; ties broken by the label.
pub fn order_key(c: &str, measured: &BTreeMap<String, f64>) -> (u64, String) {
    let f = frequency_hz(c)
        .or_else(|| measured.get(c).copied())
        .unwrap_or(f64::MAX);
    (f.to_bits(), c.to_string())
}

/// A curve's legend label: the condition's ([`legend_label`]), with its group (`1.2 Hz I`).
pub fn curve_label(condition: &str, group: &str) -> String {
    let c = legend_label(condition);
    if group.is_empty() {
        c
    } else {
        format!("{c} {group}")
    }
}

/// The one colour of each condition and group in every figure of a run: its place in the run's
/// legend order (frequency, then group), so that a condition missing from one figure does not
/// shift the others' colours.
#[derive(Debug, Clone, Default)]
pub struct Palette {
    labels: Vec<String>,
}

impl Palette {
    /// The palette of a run's (condition, group) pairs.
    pub fn new<'a>(
        pairs: impl IntoIterator<Item = (&'a str, &'a str)>,
        measured: &BTreeMap<String, f64>,
    ) -> Self {
        let mut keyed: Vec<((u64, String), String, String)> = pairs
            .into_iter()
            .map(|(c, g)| (order_key(c, measured), g.to_string(), curve_label(c, g)))
            .collect();
        keyed.sort();
        keyed.dedup();
        Palette {
            labels: keyed.into_iter().map(|(_, _, l)| l).collect(),
        }
    }

    /// The palette index of a condition as a whole: its own, or where the run split it into
    /// groups, its first group's (past the run's, one after the last).
    pub fn condition(&self, condition: &str) -> usize {
        let whole = self.index(condition, "");
        if whole < self.labels.len() {
            whole
        } else {
            self.index(condition, "I")
        }
    }

    /// The palette index of a condition and group (past the run's, one after the last).
    pub fn index(&self, condition: &str, group: &str) -> usize {
        let label = curve_label(condition, group);
        self.labels
            .iter()
            .position(|l| *l == label)
            .unwrap_or(self.labels.len())
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_condition_keeps_its_colour_when_another_is_missing() {
        let measured = BTreeMap::new();
        let all = Palette::new(
            [("1.2", "I"), ("1.2", "II"), ("2.2", ""), ("preferred", "")],
            &measured,
        );
        let fewer = Palette::new(
            [("2.2", ""), ("preferred", ""), ("1.2", "I"), ("1.2", "II")],
            &measured,
        );
        assert_eq!(all.index("preferred", ""), 3);
        assert_eq!(fewer.index("preferred", ""), all.index("preferred", ""));
        assert_eq!(all.index("1.2", "II"), 1);
    }

    use super::*;

    #[test]
    fn frequencies_are_read_from_the_usual_labels() {
        for (label, f) in [
            ("1.2", 1.2),
            ("1.2Hz", 1.2),
            ("1.2 Hz", 1.2),
            ("1,2 Hz", 1.2),
            ("f1.2", 1.2),
            ("hop_1.2hz", 1.2),
            ("HOP-3.6Hz", 3.6),
            ("2", 2.0),
            ("2 hz", 2.0),
            (" 2.8 ", 2.8),
        ] {
            assert_eq!(frequency_hz(label), Some(f), "{label}");
        }
    }

    #[test]
    fn unrelated_labels_name_no_frequency() {
        for label in [
            "preferred",
            "S01",
            "trial2",
            "1.2.3",
            "1.2 Hz fast",
            "12/3",
            "v2_final",
            "",
            "Hz",
            "0",
            "500",
            "1.2x",
            "pre 1.2 post",
            "1e3",
        ] {
            assert_eq!(frequency_hz(label), None, "{label}");
        }
    }

    #[test]
    fn property_any_formatting_of_a_frequency_parses_back() {
        // Every frequency 0.5–5.0 Hz in 0.1 steps, in every listed formatting.
        for k in 5..=50 {
            let f = k as f64 / 10.0;
            let s = format!("{f:.1}");
            let comma = s.replace('.', ",");
            for label in [
                s.clone(),
                format!("{s}Hz"),
                format!("{s} Hz"),
                format!("{comma} Hz"),
                format!("f{s}"),
                format!("hop_{s}hz"),
            ] {
                let got = frequency_hz(&label).unwrap_or(f64::NAN);
                assert!((got - f).abs() < 1e-12, "{label}: {got}");
            }
        }
    }

    #[test]
    fn same_condition_by_label_or_frequency() {
        assert!(same_condition("1.2", "1.2 Hz"));
        assert!(same_condition("preferred", "preferred"));
        assert!(!same_condition("1.2", "1.8 Hz"));
        assert!(!same_condition("preferred", "pref"));
    }

    #[test]
    fn order_puts_named_labels_at_their_measured_frequency() {
        let measured: BTreeMap<String, f64> = [("preferred".to_string(), 2.3)].into();
        let mut c = vec!["3.6", "preferred", "1.2 Hz", "odd"];
        c.sort_by_key(|x| order_key(x, &measured));
        assert_eq!(c, vec!["1.2 Hz", "preferred", "3.6", "odd"]);
    }
}
