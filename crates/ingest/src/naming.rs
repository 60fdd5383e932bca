//! The file-naming convention of trials, in one place: `SUBJECT/…_CONDITION_TRIAL.tsv[.gz]` or
//! `.c3d` for markers (or a whole C3D trial), `…_f_N.tsv[.gz]` for QTM force exports.
//!
//! Names are text, never byte offsets into a lower-cased copy: extensions are matched ASCII
//! case-insensitively on the original name, and names that are not valid UTF-8 are shown lossily
//! with a short hash of their raw bytes appended, so two different raw names never become one.

use std::ffi::OsStr;
use std::path::Path;

/// `name` without `suffix`, matched ASCII case-insensitively; `None` if it does not end so.
pub fn strip_suffix_ignore_case<'a>(name: &'a str, suffix: &str) -> Option<&'a str> {
    let cut = name.len().checked_sub(suffix.len())?;
    let tail = name.get(cut..)?;
    tail.eq_ignore_ascii_case(suffix).then(|| &name[..cut])
}

/// An OS string as text: itself when valid UTF-8, else its lossy form plus `~` and 8 hex digits
/// of a hash of its raw bytes (distinct raw names stay distinct).
pub fn os_text(s: &OsStr) -> String {
    match s.to_str() {
        Some(t) => t.to_string(),
        None => {
            let raw = s.as_encoded_bytes();
            let h = raw.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
                (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
            });
            format!("{}~{:08x}", s.to_string_lossy(), h as u32)
        }
    }
}

/// The file name of `path` as text (empty if it has none). A name that is not valid UTF-8 is
/// [`os_text`]'s, but with the hash before its trial extension (`S\u{fffd}1~1a2b3c4d.tsv`), so
/// that it is still found as a trial file and its labels stay apart from its neighbours'.
pub fn file_name(path: &Path) -> String {
    let Some(raw) = path.file_name() else {
        return String::new();
    };
    if raw.to_str().is_some() {
        return os_text(raw);
    }
    let lossy = raw.to_string_lossy();
    let marked = os_text(raw);
    let hash = &marked[lossy.len()..];
    match trial_stem(&lossy) {
        Some(stem) => format!("{stem}{hash}{}", &lossy[stem.len()..]),
        None => marked,
    }
}

/// The file name without the longest extension of a registered format
/// ([`crate::formats::registry::FORMATS`]: `.tsv.gz` before `.tsv`), or `None` if it has none.
pub fn trial_stem(name: &str) -> Option<&str> {
    crate::formats::registry::FORMATS
        .iter()
        .flat_map(|f| f.extensions())
        .filter_map(|e| strip_suffix_ignore_case(name, e))
        .min_by_key(|stem| stem.len())
}

/// Whether a stem (no extension) names a QTM force export: `…_f_N`.
pub fn is_force_stem(stem: &str) -> bool {
    stem.rsplit_once("_f_")
        .is_some_and(|(_, k)| !k.is_empty() && k.bytes().all(|c| c.is_ascii_digit()))
}

/// The first existing file `dir/stem.ext` over `exts`, each tried in lower and then upper
/// case (`.mot`, `.MOT`): the partner of a paired trial's file.
pub fn sibling(dir: &Path, stem: &str, exts: &[&str]) -> Option<std::path::PathBuf> {
    exts.iter()
        .flat_map(|e| [e.to_ascii_lowercase(), e.to_ascii_uppercase()])
        .map(|e| dir.join(format!("{stem}.{e}")))
        .find(|p| p.is_file())
}

/// Subject, condition and trial labels of a trial file by the convention.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Labels {
    /// The parent folder's name.
    pub subject: String,
    /// The second-to-last `_` field of the stem (`unknown` when there are fewer than three).
    pub condition: String,
    /// The last `_` field of the stem (the whole stem when there are fewer than three).
    pub trial: String,
}

/// Labels from a path: subject = the parent folder, condition and trial = the last two
/// `_`-separated fields of the file stem.
pub fn labels_from_path(path: &Path) -> Labels {
    let name = file_name(path);
    let stem = trial_stem(&name).unwrap_or(&name);
    let subject = path
        .parent()
        .and_then(|p| p.file_name())
        .map(os_text)
        .unwrap_or_else(|| "subject".into());
    let parts: Vec<&str> = stem.split('_').collect();
    if parts.len() >= 3 {
        Labels {
            subject,
            condition: parts[parts.len() - 2].to_string(),
            trial: parts[parts.len() - 1].to_string(),
        }
    } else {
        Labels {
            subject,
            condition: "unknown".into(),
            trial: stem.to_string(),
        }
    }
}

/// The two names (plain, gzipped) of plate `k`'s QTM force export for the marker export stem
/// `base`.
pub fn force_export_names(base: &str, k: usize) -> [String; 2] {
    ["tsv", "tsv.gz"].map(|ext| format!("{base}_f_{k}.{ext}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn convention() {
        let l = labels_from_path(Path::new("/d/S03/S03_1.8_2.tsv.gz"));
        assert_eq!(
            (l.subject.as_str(), l.condition.as_str(), l.trial.as_str()),
            ("S03", "1.8", "2")
        );
        let l = labels_from_path(Path::new("/d/P1/hop_preferred_1.C3D"));
        assert_eq!((l.condition.as_str(), l.trial.as_str()), ("preferred", "1"));
        let l = labels_from_path(Path::new("/d/P1/x.tsv"));
        assert_eq!((l.condition.as_str(), l.trial.as_str()), ("unknown", "x"));
    }

    #[test]
    fn names_whose_lower_case_changes_length_are_cut_as_text() {
        // 'İ' (2 bytes) lower-cases to "i̇" (3 bytes); 'ẞ' (3 bytes) to 'ß' (2 bytes).
        for name in [
            "İİİİ_1.2_1.TSV",
            "P_1.2_ẞ.tsv",
            "ẞẞ_x_İ.tsv.gz",
            "K_1_2.tsv",
        ] {
            let stem = trial_stem(name).expect(name);
            assert!(
                name.starts_with(stem) && name.len() - stem.len() >= 4,
                "{name}"
            );
        }
        let l = labels_from_path(Path::new("/d/İİ/P_1.2_ẞ.tsv"));
        assert_eq!((l.subject.as_str(), l.trial.as_str()), ("İİ", "ẞ"));
        assert_eq!(strip_suffix_ignore_case("ẞ", ".tsv"), None);
        assert_eq!(strip_suffix_ignore_case("aẞ", "ẞ"), Some("a"));
    }

    #[cfg(unix)]
    #[test]
    fn non_utf8_names_stay_distinct() {
        use std::os::unix::ffi::OsStrExt;
        let a = os_text(OsStr::from_bytes(b"S\xff1"));
        let b = os_text(OsStr::from_bytes(b"S\xfe1"));
        assert_ne!(a, b);
        assert!(a.starts_with("S\u{fffd}1~"), "{a}");
        // A file name that is not UTF-8 keeps its extension: found, with labels of its own.
        let a = Path::new(OsStr::from_bytes(b"/d/S/x\xff_1.2_1.tsv"));
        let b = Path::new(OsStr::from_bytes(b"/d/S/x\xfe_1.2_1.tsv"));
        assert!(file_name(a).ends_with(".tsv") && file_name(a) != file_name(b));
        assert_eq!(labels_from_path(a).condition, "1.2");
        assert_ne!(labels_from_path(a).trial, labels_from_path(b).trial);
        let p = Path::new(OsStr::from_bytes(b"/d/S\xff/x_1.2_1.tsv"));
        let q = Path::new(OsStr::from_bytes(b"/d/S\xfe/x_1.2_1.tsv"));
        assert_ne!(labels_from_path(p).subject, labels_from_path(q).subject);
    }
}
