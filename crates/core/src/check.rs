//! Range checks for settings and command-line flags: one rule (finite, within inclusive bounds)
//! and one message, naming the key, the value found and the range allowed.

/// What was checked: a settings key (`section.key`) or a command-line flag.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// A `section.key` of the settings.
    Setting,
    /// A command-line flag.
    Flag,
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Source::Setting => "setting",
            Source::Flag => "flag",
        })
    }
}

/// A setting or flag out of its range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid {source_kind} `{key}` = {value}: expected {expected}")]
pub struct InvalidSetting {
    /// Setting or flag.
    pub source_kind: Source,
    /// `section.key` or `--flag`.
    pub key: String,
    /// The value found, as given.
    pub value: String,
    /// The allowed range, with its unit.
    pub expected: String,
}

/// Checks that a setting `key` is finite and in `[lo, hi]` (`unit` labels the message).
pub fn setting(key: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<(), InvalidSetting> {
    range(Source::Setting, key, v, lo, hi, unit)
}

/// A range rule as a check applied it: what `legspring settings --explain` shows for a key.
#[derive(Debug, Clone, PartialEq)]
pub struct Rule {
    /// `section.key` or `--flag`.
    pub key: String,
    /// Smallest value allowed.
    pub lo: f64,
    /// Largest value allowed.
    pub hi: f64,
    /// The unit (and any condition) the message names; empty for a count.
    pub unit: String,
}

thread_local! {
    /// The rules applied on this thread while [`rules_applied`] listens.
    static LISTENING: std::cell::RefCell<Option<Vec<Rule>>> = const { std::cell::RefCell::new(None) };
}

/// Runs `checks` and returns every range rule they applied (passed or not), in order: the
/// ranges a settings explanation shows are, by construction, those the validation enforces.
pub fn rules_applied(checks: impl FnOnce()) -> Vec<Rule> {
    LISTENING.with(|l| *l.borrow_mut() = Some(Vec::new()));
    checks();
    LISTENING.with(|l| l.borrow_mut().take().unwrap_or_default())
}

fn heard(key: &str, lo: f64, hi: f64, unit: &str) {
    LISTENING.with(|l| {
        if let Some(rules) = l.borrow_mut().as_mut() {
            rules.push(Rule {
                key: key.into(),
                lo,
                hi,
                unit: unit.into(),
            });
        }
    });
}

/// Checks that a number is finite and in `[lo, hi]`.
pub fn range(
    kind: Source,
    key: &str,
    v: f64,
    lo: f64,
    hi: f64,
    unit: &str,
) -> Result<(), InvalidSetting> {
    heard(key, lo, hi, unit);
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(InvalidSetting {
            source_kind: kind,
            key: key.into(),
            value: format!("{v}"),
            expected: format!("a finite number from {lo} to {hi}{}", unit_suffix(unit)),
        })
    }
}

/// Checks that a count is in `[lo, hi]`.
pub fn count(kind: Source, key: &str, v: u64, lo: u64, hi: u64) -> Result<(), InvalidSetting> {
    heard(key, lo as f64, hi as f64, "");
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(InvalidSetting {
            source_kind: kind,
            key: key.into(),
            value: v.to_string(),
            expected: format!("a whole number from {lo} to {hi}"),
        })
    }
}

/// An error for a rule that is not a plain range (`expected` says what is allowed).
pub fn invalid(
    kind: Source,
    key: &str,
    value: impl std::fmt::Display,
    expected: &str,
) -> InvalidSetting {
    InvalidSetting {
        source_kind: kind,
        key: key.into(),
        value: value.to_string(),
        expected: expected.into(),
    }
}

/// Settings that check their own ranges (each stage's settings section).
pub trait Validate {
    /// The first setting out of its range, named by its `section.key`.
    fn validate(&self) -> Result<(), InvalidSetting>;
}

/// Settings that passed their checks. A stage that needs valid settings takes this type, so
/// settings reach it checked once, where they were read, and never unchecked: there is no
/// other way to make one, and no way to change one (change the settings, then check again).
///
/// ```compile_fail
/// // Its field is private: a `Valid` is made by `Valid::new`, which checks.
/// let unchecked = base::Valid(f64::NAN);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Valid<T>(T);

impl<T: Validate> Valid<T> {
    /// `settings`, checked.
    pub fn new(settings: T) -> Result<Self, InvalidSetting> {
        settings.validate()?;
        Ok(Valid(settings))
    }
}

impl<T: Validate + Default> Default for Valid<T> {
    /// The defaults, which pass their own checks (each stage's tests check that they do).
    fn default() -> Self {
        Valid::new(T::default()).unwrap_or_else(|e| panic!("the default settings fail: {e}"))
    }
}

impl<T> Valid<T> {
    /// The settings, to be changed (and checked again).
    pub fn into_inner(self) -> T {
        self.0
    }
}

impl<T: serde::Serialize> serde::Serialize for Valid<T> {
    /// As the settings themselves (a run's record, a cache key).
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(s)
    }
}

impl<T> std::ops::Deref for Valid<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.0
    }
}

fn unit_suffix(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A one-setting section: `x.v` in [0, 1].
    #[derive(Debug, Clone, Default, PartialEq)]
    struct Section {
        v: f64,
    }

    impl Validate for Section {
        fn validate(&self) -> Result<(), InvalidSetting> {
            setting("x.v", self.v, 0.0, 1.0, "")
        }
    }

    #[test]
    fn only_checked_settings_become_valid() {
        assert_eq!(Valid::new(Section { v: 0.5 }).unwrap().v, 0.5);
        for bad in [f64::NAN, -0.1, 1.5] {
            let e = Valid::new(Section { v: bad }).unwrap_err();
            assert_eq!(e.key, "x.v");
        }
        assert_eq!(*Valid::<Section>::default(), Section::default());
        assert_eq!(Valid::new(Section { v: 1.0 }).unwrap().into_inner().v, 1.0);
    }

    #[test]
    fn range_refuses_nan_infinity_and_out_of_range() {
        assert!(setting("a.b", 1.0, 0.0, 2.0, "s").is_ok());
        assert!(setting("a.b", 0.0, 0.0, 2.0, "s").is_ok());
        for v in [f64::NAN, f64::INFINITY, -1.0, 1e308] {
            let e = setting("estimate.cutoff_hz", v, 0.0, 2.0, "Hz")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("`estimate.cutoff_hz`") && e.contains("Hz") && e.contains("from 0 to 2"),
                "{e}"
            );
        }
        let e = count(Source::Flag, "--jobs", 100_000, 1, 256)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "invalid flag `--jobs` = 100000: expected a whole number from 1 to 256"
        );
    }
}
