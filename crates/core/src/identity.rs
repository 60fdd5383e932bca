//! A trial's identity (subject, condition, trial) and the one way every file, page, cache
//! entry and log line names it; text made safe to print on a terminal.

/// A trial's identity: subject, condition and trial label. Every file name, page name, cache
/// key and log line of a trial comes from this one type, so two trials never share one:
/// its `Display` (`subject/condition/trial`, a `/` or `\` inside a label written `\/`,
/// `\\`, control characters as `\u{…}`) and [`TrialId::file_stem`] are injective.
#[derive(
    Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct TrialId {
    /// Subject id.
    pub subject: String,
    /// Condition label.
    pub condition: String,
    /// Trial label.
    pub trial: String,
}

impl TrialId {
    /// The identity of `subject`, `condition`, `trial`.
    pub fn new(subject: &str, condition: &str, trial: &str) -> TrialId {
        TrialId {
            subject: subject.to_string(),
            condition: condition.to_string(),
            trial: trial.to_string(),
        }
    }

    /// The three labels in order.
    pub fn parts(&self) -> [&str; 3] {
        [&self.subject, &self.condition, &self.trial]
    }

    /// A file-name stem: `subject_condition_trial` when every label is made of ASCII letters,
    /// digits, `.` and `-` only (none empty, none starting with `.`); otherwise those characters
    /// (others as `_`, at most 60) plus `~` and 16 hex digits of a hash of the three labels,
    /// length-prefixed. Plain stems split back into their labels at `_` and never hold `~`, so
    /// two identities never share a stem.
    pub fn file_stem(&self) -> String {
        let plain = |c: char| c.is_ascii_alphanumeric() || matches!(c, '.' | '-');
        let parts = self.parts();
        if parts
            .iter()
            .all(|p| !p.is_empty() && p.len() <= 40 && !p.starts_with('.') && p.chars().all(plain))
        {
            return parts.join("_");
        }
        let readable: String = parts
            .join("_")
            .chars()
            .map(|c| if plain(c) { c } else { '_' })
            .take(60)
            .collect();
        format!(
            "{}~{:016x}",
            readable.trim_start_matches('.'),
            self.key_hash()
        )
    }

    /// A 64-bit hash of the three labels, each prefixed by its length in bytes (injective
    /// before hashing: no separator a label could hold).
    pub fn key_hash(&self) -> u64 {
        let mut bytes = Vec::new();
        for p in self.parts() {
            bytes.extend_from_slice(&(p.len() as u64).to_le_bytes());
            bytes.extend_from_slice(p.as_bytes());
        }
        crate::fsio::fnv1a64(&bytes)
    }
}

impl std::fmt::Display for TrialId {
    /// `subject/condition/trial`, each label through [`escape_label`].
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}/{}/{}",
            escape_label(&self.subject),
            escape_label(&self.condition),
            escape_label(&self.trial)
        )
    }
}

/// A label as shown in an identity: `\` → `\\`, `/` → `\/`, control characters as
/// [`printable`] writes them; plain labels unchanged.
fn escape_label(s: &str) -> std::borrow::Cow<'_, str> {
    if !s
        .chars()
        .any(|c| c == '/' || c == '\\' || is_unprintable(c))
    {
        return std::borrow::Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 4);
    for c in s.chars() {
        match c {
            '/' => out.push_str("\\/"),
            '\\' => out.push_str("\\\\"),
            c if is_unprintable(c) => out.push_str(&format!("\\u{{{:x}}}", c as u32)),
            c => out.push(c),
        }
    }
    std::borrow::Cow::Owned(out)
}

/// Whether a character would act on a terminal rather than show: a control character (C0,
/// DEL, C1) or a bidirectional override or isolate.
pub fn is_unprintable(c: char) -> bool {
    c.is_control() || matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
}

/// Text safe to print on a terminal: every unprintable character ([`is_unprintable`]) but
/// newline and tab written as `\u{…}`.
pub fn printable(s: &str) -> std::borrow::Cow<'_, str> {
    let bad = |c: char| is_unprintable(c) && c != '\n' && c != '\t';
    if !s.chars().any(bad) {
        return std::borrow::Cow::Borrowed(s);
    }
    std::borrow::Cow::Owned(
        s.chars()
            .map(|c| {
                if bad(c) {
                    format!("\\u{{{:x}}}", c as u32)
                } else {
                    c.to_string()
                }
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trial_identities_never_share_a_name() {
        let ids = [
            TrialId::new("A_B", "C", "1"),
            TrialId::new("A", "B_C", "1"),
            TrialId::new("A/B", "C", "1"),
            TrialId::new("A", "B/C", "1"),
            TrialId::new("A\\", "/C", "1"),
            TrialId::new("A\\/", "C", "1"),
            TrialId::new("S 1", "2.2", "1"),
            TrialId::new("S_1", "2.2", "1"),
            TrialId::new("S\0", "2.2", "1"),
            TrialId::new("S01", "2.2", "1"),
            TrialId::new("", "", ""),
        ];
        let shown: std::collections::BTreeSet<String> = ids.iter().map(|i| i.to_string()).collect();
        let stems: std::collections::BTreeSet<String> = ids.iter().map(|i| i.file_stem()).collect();
        assert_eq!(shown.len(), ids.len(), "{shown:?}");
        assert_eq!(stems.len(), ids.len(), "{stems:?}");
        for s in &stems {
            assert!(
                !s.contains('/') && !s.starts_with('.') && s.len() <= 80,
                "{s}"
            );
        }
        assert_eq!(TrialId::new("S01", "2.2", "1").file_stem(), "S01_2.2_1");
        assert_eq!(TrialId::new("S01", "2.2", "1").to_string(), "S01/2.2/1");
        assert!(!TrialId::new("S\u{1b}[2J", "c", "1")
            .to_string()
            .contains('\u{1b}'));
    }

    #[test]
    fn printable_text_shows_control_characters_escaped() {
        assert_eq!(printable("a\u{1b}[31mb\n"), "a\\u{1b}[31mb\n");
        assert_eq!(printable("x\u{202e}y\r"), "x\\u{202e}y\\u{d}");
        assert!(matches!(
            printable("plain\ttext"),
            std::borrow::Cow::Borrowed(_)
        ));
    }
}
