//! The one place that knows the formats: each is a [`Format`] (its extensions, how it
//! recognises a file by its first bytes, which files make a trial with it, how it reads them),
//! and [`FORMATS`] lists them. A direct path, a folder search, a manifest row and `inspect` all
//! ask [`identify`], so they agree; a new format is one module plus one line here, and the
//! contract tests (`tests/suite/formats_contract.rs`) run every listed format through the same
//! hostile cases.

use super::{
    bioware, c3d, lab_recording, ma_forces, mot, nexus, qtm_3d, qtm_force, set_vertical, text, trc,
    vertical, MarkerUse, ReadOptions, Recording,
};
use crate::budget::TextCost;
use crate::error::{IngestError, Location, Result};
use crate::{naming, TrialFiles};
use std::path::{Path, PathBuf};

/// Which format a trial's files are in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FormatId {
    /// Qualisys QTM TSV exports.
    Qtm,
    /// C3D.
    C3d,
    /// Vicon Nexus CSV / TXT.
    Nexus,
    /// Kistler BioWare text export.
    BioWare,
    /// A text of vertical forces.
    VerticalText,
    /// OpenSim TRC + MOT/STO.
    TrcMot,
    /// Motion Analysis TRC + `.forces`.
    TrcForces,
    /// A TRC marker file, read with the force file it pairs with.
    Trc,
}

impl FormatId {
    /// The format itself.
    pub fn format(self) -> &'static dyn Format {
        match self {
            FormatId::Qtm => &QtmTsv,
            FormatId::C3d => &C3dFile,
            FormatId::Nexus => &NEXUS,
            FormatId::BioWare => &BIOWARE,
            FormatId::VerticalText => &VERTICAL,
            FormatId::TrcMot => &OpenSim,
            FormatId::TrcForces => &MotionAnalysis,
            FormatId::Trc => &TrcMarkers,
        }
    }
}

/// One lab export format.
pub trait Format: Sync {
    /// Its identity.
    fn id(&self) -> FormatId;
    /// Its name in messages.
    fn name(&self) -> &'static str;
    /// Most words its readers hold per field and per line of a text file ([`crate::budget`]),
    /// checked against the sample budget before the reader parses it. A binary format (C3D)
    /// sizes its data from its own counts and gives none.
    fn text_cost(&self) -> TextCost;
    /// The endings of the files it recognises (lower case, with the dot), its main file's first.
    fn extensions(&self) -> &'static [&'static str];
    /// Whether a file with one of its extensions, beginning with `head` (up to 4 KiB; of a
    /// gzipped file, what it inflates to), is in this format.
    fn claims(&self, head: &[u8]) -> bool {
        let _ = head;
        true
    }
    /// Whether a folder search takes this file (one it claims) as a trial's main file; a force
    /// export that a marker file names as its partner is not.
    fn is_main_file(&self, path: &Path) -> bool {
        let _ = path;
        true
    }
    /// The files of the trial that `path` (a file it claims) belongs to.
    fn trial_files(&self, path: &Path) -> Result<TrialFiles>;
    /// The trial of a manifest row naming `force` (files it claims; the first at least) and
    /// `markers`; a format that holds every plate in one file refuses more than one.
    fn manifest_files(&self, markers: Option<PathBuf>, force: Vec<PathBuf>) -> Result<TrialFiles>;
    /// Reads the trial's files into a recording.
    fn read(&self, files: &TrialFiles, opts: &ReadOptions) -> Result<Recording>;
}

/// Every format legspring reads, in the order they are asked: for a shared extension (`.txt`,
/// `.csv`) the first that claims a file's content takes it.
pub static FORMATS: [&dyn Format; 8] = [
    &QtmTsv,
    &C3dFile,
    &NEXUS,
    &BIOWARE,
    &VERTICAL,
    &TrcMarkers,
    &OpenSim,
    &MotionAnalysis,
];

/// The formats whose extensions `path` has.
pub fn by_extension(path: &Path) -> Vec<&'static dyn Format> {
    let name = naming::file_name(path);
    FORMATS
        .iter()
        .copied()
        .filter(|f| {
            f.extensions()
                .iter()
                .any(|e| naming::strip_suffix_ignore_case(&name, e).is_some())
        })
        .collect()
}

/// Up to 4 KiB from the start of a regular file, inflated if it is gzipped (empty when it is
/// not a regular file or cannot be read:
/// a FIFO or a device is never opened, so recognising a file cannot block or read forever;
/// the reader's bounded read refuses it by name later).
fn head(path: &Path) -> Vec<u8> {
    use std::io::Read;
    let mut buf = Vec::new();
    if !std::fs::metadata(path).is_ok_and(|m| m.is_file()) {
        return buf;
    }
    let opened = {
        #[cfg(unix)]
        {
            use std::os::unix::fs::OpenOptionsExt;
            // Non-blocking, should the file become a FIFO between the check and the open.
            std::fs::OpenOptions::new()
                .read(true)
                .custom_flags(libc::O_NONBLOCK)
                .open(path)
        }
        #[cfg(not(unix))]
        {
            std::fs::File::open(path)
        }
    };
    if let Ok(f) = opened {
        let _ = f.take(64 << 10).read_to_end(&mut buf);
    }
    // A gzipped text is recognised by its text: the first 4 KiB it inflates to.
    if buf.starts_with(&[0x1f, 0x8b]) {
        let mut text = Vec::new();
        let _ = flate2::read::MultiGzDecoder::new(&buf[..])
            .take(4096)
            .read_to_end(&mut text);
        return text;
    }
    buf.truncate(4096);
    buf
}

/// The format of a file: the first of [`FORMATS`] with its extension that claims its first
/// bytes. The error names the formats tried, or the extensions known.
pub fn identify(path: &Path) -> Result<&'static dyn Format> {
    let candidates = by_extension(path);
    if candidates.is_empty() {
        return Err(IngestError::format(
            path,
            Location::File,
            format!(
                "a file of a format legspring reads ({})",
                known_extensions()
            ),
            format!("`{}`", naming::file_name(path)),
        ));
    }
    let bytes = head(path);
    candidates
        .iter()
        .copied()
        .find(|f| f.claims(&bytes))
        .ok_or_else(|| {
            IngestError::format(
                path,
                Location::File,
                format!(
                    "a file one of {} recognises",
                    candidates
                        .iter()
                        .map(|f| f.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                if bytes.is_empty() {
                    "an empty file".to_string()
                } else {
                    format!(
                        "a first line `{}`",
                        String::from_utf8_lossy(bytes.split(|&b| b == b'\n').next().unwrap_or(&[]))
                            .chars()
                            .take(60)
                            .collect::<String>()
                    )
                },
            )
        })
}

/// Whether a folder search takes `path` as a trial's main file (not hidden, of a format that
/// claims it and takes it as main).
pub fn is_main_file(path: &Path) -> bool {
    !naming::file_name(path).starts_with('.') && identify(path).is_ok_and(|f| f.is_main_file(path))
}

/// Every extension of every format, for messages.
pub fn known_extensions() -> String {
    FORMATS
        .iter()
        .map(|f| format!("{} {}", f.name(), f.extensions().join("/")))
        .collect::<Vec<_>>()
        .join("; ")
}

/// Whether every extension is lower case with its dot and each format's id finds it: checked
/// by a test.
#[cfg(test)]
fn registry_is_consistent() -> std::result::Result<(), String> {
    for f in FORMATS {
        if f.id().format().name() != f.name() {
            return Err(format!("{}: its id finds another format", f.name()));
        }
        for e in f.extensions() {
            if !e.starts_with('.') || e.to_lowercase() != *e {
                return Err(format!("{}: extension `{e}`", f.name()));
            }
        }
    }
    Ok(())
}

/// Held words of a table of markers and plates: a marker's three cells are one optional
/// 3-vector (4 words), a plate row's nine or more cells one plate sample (10 words).
const TABLE_COST: TextCost = TextCost {
    per_field: 4.0 / 3.0,
    per_line: 0.0,
};

/// Text of a file read for a format (decompressed, UTF-8), its errors naming the format.
fn text_of(format: &dyn Format, path: &Path, opts: &ReadOptions) -> Result<String> {
    let max = opts.settings.max_input_bytes();
    let text = text::decode_text(path, opts.bytes(path)?, max, format.name())?;
    opts.settings
        .sample_budget()
        .admit_text(path, &text, format.text_cost(), &opts.spent_words)?;
    Ok(text)
}

/// Qualisys QTM TSV: `NAME.tsv[.gz]` markers with `NAME_f_N.tsv[.gz]` force exports.
struct QtmTsv;

impl Format for QtmTsv {
    fn id(&self) -> FormatId {
        FormatId::Qtm
    }
    fn name(&self) -> &'static str {
        "Qualisys QTM TSV"
    }
    fn text_cost(&self) -> TextCost {
        TABLE_COST
    }
    fn extensions(&self) -> &'static [&'static str] {
        &[".tsv", ".tsv.gz"]
    }
    fn is_main_file(&self, path: &Path) -> bool {
        naming::trial_stem(&naming::file_name(path))
            .is_some_and(|stem| !naming::is_force_stem(stem))
    }
    fn trial_files(&self, path: &Path) -> Result<TrialFiles> {
        let name = naming::file_name(path);
        let base = naming::trial_stem(&name).unwrap_or(&name);
        if naming::is_force_stem(base) {
            return Ok(TrialFiles::Qtm {
                markers: None,
                force: vec![path.to_path_buf()],
            });
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        // One file per plate: `_f_k.tsv` or `_f_k.tsv.gz`, the marker file's form first when
        // both exist (the other is a copy, not a second plate).
        let gz_first = naming::strip_suffix_ignore_case(&name, ".gz").is_some();
        let force: Vec<PathBuf> = (1..=8)
            .filter_map(|k| {
                let [plain, gz] = naming::force_export_names(base, k);
                let order = if gz_first { [gz, plain] } else { [plain, gz] };
                order.into_iter().map(|n| dir.join(n)).find(|p| p.exists())
            })
            .collect();
        if force.is_empty() {
            return Err(IngestError::format(
                path,
                Location::File,
                format!("a force export `{base}_f_1.tsv` beside the marker file"),
                "none",
            ));
        }
        Ok(TrialFiles::Qtm {
            markers: Some(path.to_path_buf()),
            force,
        })
    }
    fn manifest_files(&self, markers: Option<PathBuf>, force: Vec<PathBuf>) -> Result<TrialFiles> {
        Ok(TrialFiles::Qtm { markers, force })
    }
    fn read(&self, files: &TrialFiles, opts: &ReadOptions) -> Result<Recording> {
        let TrialFiles::Qtm { markers, force } = files else {
            return Err(wrong_files(self, files));
        };
        let Some(first) = force.first() else {
            let m = markers.clone().unwrap_or_default();
            return Err(self.trial_files(&m).err().unwrap_or_else(|| {
                IngestError::format(
                    m,
                    Location::File,
                    "a force export beside the marker file",
                    "none",
                )
            }));
        };
        let plates = force
            .iter()
            .map(|p| qtm_force::parse_force(p, &text_of(self, p, opts)?, opts.settings.moment_unit))
            .collect::<Result<Vec<_>>>()?;
        let points = match opts.markers {
            MarkerUse::Use => markers
                .as_deref()
                .map(|p| qtm_3d::parse_markers(p, &text_of(self, p, opts)?))
                .transpose()?,
            MarkerUse::Ignore => None,
        };
        Ok(set_vertical(
            Recording {
                source: first.clone(),
                point_unit: if points.is_some() {
                    "mm".into()
                } else {
                    String::new()
                },
                points,
                plates,
                events: Vec::new(),
                analog: Vec::new(),
                warnings: Vec::new(),
            },
            opts.settings.vertical_axis,
        ))
    }
}

/// The one force file of a format that holds every plate in one file; more are refused,
/// naming the second.
fn one_force_file(f: &dyn Format, force: Vec<PathBuf>) -> Result<PathBuf> {
    let mut it = force.into_iter();
    let first = it.next().unwrap_or_default();
    match it.next() {
        None => Ok(first),
        Some(second) => Err(IngestError::format(
            second,
            Location::File,
            format!(
                "one force file per trial: a {} file holds every plate ({} is the trial's)",
                f.name(),
                first.display()
            ),
            "a second force file in the manifest row (force_2)",
        )),
    }
}

/// The TRC pair of a manifest row: its markers and its one force file.
fn paired(f: &dyn Format, markers: Option<PathBuf>, force: Vec<PathBuf>) -> Result<TrialFiles> {
    Ok(TrialFiles::Paired {
        markers,
        force: one_force_file(f, force)?,
    })
}

/// An error for files of another shape than this format's (a caller's mistake).
fn wrong_files(f: &dyn Format, files: &TrialFiles) -> IngestError {
    IngestError::format(
        files.paths().into_iter().next().unwrap_or_default(),
        Location::File,
        format!("the files of a {} trial", f.name()),
        format!("{files:?}"),
    )
}

/// C3D: points, force platforms and events in one file.
struct C3dFile;

impl Format for C3dFile {
    fn id(&self) -> FormatId {
        FormatId::C3d
    }
    fn name(&self) -> &'static str {
        "C3D"
    }
    fn text_cost(&self) -> TextCost {
        TextCost {
            per_field: 0.0,
            per_line: 0.0,
        }
    }
    fn extensions(&self) -> &'static [&'static str] {
        &[".c3d"]
    }
    fn trial_files(&self, path: &Path) -> Result<TrialFiles> {
        Ok(TrialFiles::C3d(path.to_path_buf()))
    }
    fn manifest_files(&self, _markers: Option<PathBuf>, force: Vec<PathBuf>) -> Result<TrialFiles> {
        Ok(TrialFiles::C3d(one_force_file(self, force)?))
    }
    fn read(&self, files: &TrialFiles, opts: &ReadOptions) -> Result<Recording> {
        let TrialFiles::C3d(path) = files else {
            return Err(wrong_files(self, files));
        };
        let c = c3d::parse_c3d(
            path,
            &opts.bytes(path)?,
            c3d::C3dOptions {
                zero: opts.settings.c3d_zero,
                purpose: opts.purpose,
                budget: opts.settings.sample_budget(),
            },
        )?;
        Ok(set_vertical(
            Recording {
                source: path.clone(),
                points: match opts.markers {
                    MarkerUse::Use => c.markers,
                    MarkerUse::Ignore => None,
                },
                plates: c.plates,
                events: c.events,
                analog: c.analog,
                point_unit: c.point_unit,
                warnings: c.warnings,
            },
            opts.settings.vertical_axis,
        ))
    }
}

/// The trial of a one-file text format.
fn single_text(id: FormatId, path: &Path) -> TrialFiles {
    TrialFiles::Text {
        format: id,
        path: path.to_path_buf(),
    }
}

/// The path of a one-file text trial of this format.
fn text_path<'a>(f: &dyn Format, files: &'a TrialFiles) -> Result<&'a Path> {
    match files {
        TrialFiles::Text { format, path } if *format == f.id() => Ok(path),
        _ => Err(wrong_files(f, files)),
    }
}

/// What a one-file text format reads: markers (and their unit), plates, warnings.
struct LabText {
    markers: Option<super::MarkerData>,
    point_unit: &'static str,
    plates: Vec<super::lab::LabPlate>,
    warnings: Vec<String>,
}

/// A format of one text file without plate geometry: a name, its extensions, how it
/// recognises a file by its first bytes, and its parser.
struct OneFileText {
    id: FormatId,
    name: &'static str,
    extensions: &'static [&'static str],
    claims: fn(&[u8]) -> bool,
    text_cost: TextCost,
    parse: fn(&Path, &str, &ReadOptions) -> Result<LabText>,
}

impl Format for OneFileText {
    fn id(&self) -> FormatId {
        self.id
    }
    fn name(&self) -> &'static str {
        self.name
    }
    fn text_cost(&self) -> TextCost {
        self.text_cost
    }
    fn extensions(&self) -> &'static [&'static str] {
        self.extensions
    }
    fn claims(&self, head: &[u8]) -> bool {
        (self.claims)(head)
    }
    fn trial_files(&self, path: &Path) -> Result<TrialFiles> {
        Ok(single_text(self.id, path))
    }
    fn manifest_files(&self, _markers: Option<PathBuf>, force: Vec<PathBuf>) -> Result<TrialFiles> {
        Ok(single_text(self.id, &one_force_file(self, force)?))
    }
    fn read(&self, files: &TrialFiles, opts: &ReadOptions) -> Result<Recording> {
        let path = text_path(self, files)?;
        let t = (self.parse)(path, &text_of(self, path, opts)?, opts)?;
        Ok(lab_recording(
            path,
            t.markers,
            t.point_unit,
            t.plates,
            t.warnings,
            opts,
        ))
    }
}

/// Vicon Nexus CSV / TXT: devices and trajectories in one file.
static NEXUS: OneFileText = OneFileText {
    id: FormatId::Nexus,
    name: "Vicon Nexus CSV",
    extensions: &[".csv", ".txt"],
    claims: nexus::looks_like_nexus,
    text_cost: TABLE_COST,
    parse: |path, text, _| {
        let d = nexus::parse_nexus(path, text)?;
        Ok(LabText {
            markers: d.markers,
            point_unit: "mm",
            plates: d.plates,
            warnings: d.warnings,
        })
    },
};

/// Kistler BioWare text export.
static BIOWARE: OneFileText = OneFileText {
    id: FormatId::BioWare,
    name: "Kistler BioWare text",
    extensions: &[".txt", ".csv"],
    claims: bioware::looks_like_bioware,
    text_cost: TABLE_COST,
    parse: |path, text, _| {
        Ok(LabText {
            markers: None,
            point_unit: "",
            plates: bioware::parse_bioware(path, text)?,
            warnings: Vec::new(),
        })
    },
};

/// A text of vertical forces (time and force, or one column of forces).
static VERTICAL: OneFileText = OneFileText {
    id: FormatId::VerticalText,
    name: "vertical force text",
    extensions: &[".txt", ".csv"],
    claims: |head| {
        // The head may end inside a line: judge by its whole lines.
        let whole = match head.iter().rposition(|&b| b == b'\n') {
            Some(i) if head.len() == 4096 => &head[..i],
            _ => head,
        };
        vertical::looks_like(&String::from_utf8_lossy(whole))
    },
    // One force per line becomes a whole plate sample (10 words) and its time (1).
    text_cost: TextCost {
        per_field: 0.0,
        per_line: 11.0,
    },
    parse: |path, text, opts| {
        Ok(LabText {
            markers: None,
            point_unit: "",
            plates: vertical::parse_vertical(path, text, opts.settings.force_rate_hz)?,
            warnings: Vec::new(),
        })
    },
};

/// The formats of the force files a TRC is paired with, in the order they are looked for.
const PAIRS: [&dyn Format; 2] = [&OpenSim, &MotionAnalysis];

/// The format of a TRC pair, by its force file's extension (OpenSim's `.mot`/`.sto` unless
/// it is Motion Analysis' `.forces`).
pub fn pair_format(force: &Path) -> FormatId {
    by_extension(force)
        .iter()
        .map(|f| f.id())
        .find(|id| PAIRS.iter().any(|p| p.id() == *id))
        .unwrap_or(FormatId::TrcMot)
}

/// A TRC marker file with the force file of its stem (`.mot`, `.sto`, `.forces`).
fn trc_pair(path: &Path) -> Result<TrialFiles> {
    let name = naming::file_name(path);
    let stem = naming::strip_suffix_ignore_case(&name, ".trc").unwrap_or(&name);
    let dir = path.parent().unwrap_or(Path::new("."));
    let exts: Vec<&str> = PAIRS
        .iter()
        .flat_map(|f| f.extensions())
        .map(|e| e.trim_start_matches('.'))
        .collect();
    let force = naming::sibling(dir, stem, &exts).ok_or_else(|| {
        IngestError::format(
            path,
            Location::File,
            format!("a force file `{stem}.mot`, `{stem}.sto` or `{stem}.forces` beside the TRC"),
            "none",
        )
    })?;
    Ok(TrialFiles::Paired {
        markers: Some(path.to_path_buf()),
        force,
    })
}

/// A force file (`.mot`, `.sto`, `.forces`) with the TRC of its stem, if any.
fn force_with_trc(path: &Path, exts: &[&str]) -> TrialFiles {
    let name = naming::file_name(path);
    let stem = exts
        .iter()
        .find_map(|e| naming::strip_suffix_ignore_case(&name, e))
        .unwrap_or(&name);
    TrialFiles::Paired {
        markers: naming::sibling(path.parent().unwrap_or(Path::new(".")), stem, &["trc"]),
        force: path.to_path_buf(),
    }
}

/// Whether a force file has a TRC of its stem beside it (then the TRC is the main file).
fn has_trc(path: &Path, exts: &[&str]) -> bool {
    matches!(
        force_with_trc(path, exts),
        TrialFiles::Paired {
            markers: Some(_),
            ..
        }
    )
}

/// A force file's parser: its plates and the time of its first row, s (where it has one).
type ForceParser = fn(&Path, &str) -> Result<(Vec<super::lab::LabPlate>, Option<f64>)>;

/// Reads a TRC + force-file pair with the force file's parser (which gives the time of its
/// first row where the file has one), the streams aligned by time ([`align_pair`]).
fn read_pair(
    f: &dyn Format,
    files: &TrialFiles,
    opts: &ReadOptions,
    parse: ForceParser,
) -> Result<Recording> {
    let TrialFiles::Paired { markers, force } = files else {
        return Err(wrong_files(f, files));
    };
    let (mut plates, force_start_s) = parse(force, &text_of(f, force, opts)?)?;
    let (points, unit, mut warnings) = match (opts.markers, markers) {
        (MarkerUse::Use, Some(m)) => {
            let mut t = trc::parse_trc(m, &text_of(f, m, opts)?)?;
            if let (Some(tm), Some(tf)) = (t.start_s, force_start_s) {
                t.warnings
                    .extend(align_pair(force, &mut t.markers, &mut plates, tm, tf)?);
            }
            (Some(t.markers), t.unit, t.warnings)
        }
        _ => (None, String::new(), Vec::new()),
    };
    warnings.retain(|w| !w.is_empty());
    Ok(lab_recording(force, points, &unit, plates, warnings, opts))
}

/// Aligns a TRC starting at `marker_start_s` with plates starting at `force_start_s` (both on
/// the recording's clock, as the files' time columns give them): the samples of either before
/// the other starts, and after it ends, are dropped, so both cover the interval they share;
/// returns a warning naming the offset, if there is one. Streams with no interval in common
/// are refused.
fn align_pair(
    force: &Path,
    markers: &mut super::MarkerData,
    plates: &mut [super::lab::LabPlate],
    marker_start_s: f64,
    force_start_s: f64,
) -> Result<Option<String>> {
    let Some(rate_f) = plates.first().map(|p| p.rate_hz) else {
        return Ok(None);
    };
    let rate_m = markers.rate_hz;
    let offset_s = force_start_s - marker_start_s;
    if offset_s.abs() < 0.5 / rate_m.max(rate_f) {
        return Ok(None);
    }
    let (n_m, n_f) = (markers.frames(), plates[0].force_n.len());
    let start = marker_start_s.max(force_start_s);
    let end = (marker_start_s + n_m as f64 / rate_m).min(force_start_s + n_f as f64 / rate_f);
    if end <= start {
        return Err(IngestError::format(
            force,
            Location::File,
            format!(
                "force samples sharing time with the markers (TRC from {marker_start_s:.3} s, {:.3} s long)",
                n_m as f64 / rate_m
            ),
            format!(
                "force samples from {force_start_s:.3} s, {:.3} s long: no time in common",
                n_f as f64 / rate_f
            ),
        ));
    }
    let index = |t: f64, t0: f64, rate: f64| (((t - t0) * rate).round().max(0.0)) as usize;
    let (m0, m1) = (
        index(start, marker_start_s, rate_m),
        index(end, marker_start_s, rate_m).min(n_m),
    );
    let (f0, f1) = (
        index(start, force_start_s, rate_f),
        index(end, force_start_s, rate_f).min(n_f),
    );
    for track in markers.positions_m.iter_mut() {
        track.truncate(m1);
        track.drain(..m0);
    }
    for p in plates.iter_mut() {
        for v in [&mut p.force_n, &mut p.torque_nm] {
            v.truncate(f1);
            v.drain(..f0);
        }
        p.cop_m.truncate(f1);
        p.cop_m.drain(..f0);
    }
    Ok(Some(format!(
        "{}: the force file's time starts {offset_s:+.3} s from the TRC's ({force_start_s:.3} s against {marker_start_s:.3} s): both analysed over {start:.3}–{end:.3} s, the interval they share",
        force.display()
    )))
}

/// OpenSim: TRC markers with MOT/STO ground reactions.
struct OpenSim;

/// The extensions of OpenSim's ground-reaction files.
const MOT_EXTENSIONS: [&str; 2] = [".mot", ".sto"];

impl Format for OpenSim {
    fn id(&self) -> FormatId {
        FormatId::TrcMot
    }
    fn name(&self) -> &'static str {
        "OpenSim TRC + MOT"
    }
    fn text_cost(&self) -> TextCost {
        TABLE_COST
    }
    fn extensions(&self) -> &'static [&'static str] {
        &MOT_EXTENSIONS
    }
    fn is_main_file(&self, path: &Path) -> bool {
        !has_trc(path, &MOT_EXTENSIONS)
    }
    fn trial_files(&self, path: &Path) -> Result<TrialFiles> {
        Ok(force_with_trc(path, &MOT_EXTENSIONS))
    }
    fn manifest_files(&self, markers: Option<PathBuf>, force: Vec<PathBuf>) -> Result<TrialFiles> {
        paired(self, markers, force)
    }
    fn read(&self, files: &TrialFiles, opts: &ReadOptions) -> Result<Recording> {
        read_pair(self, files, opts, mot::parse_mot_timed)
    }
}

/// A TRC marker file: the trial is it and the force file of its stem, read as that pair.
struct TrcMarkers;

impl Format for TrcMarkers {
    fn id(&self) -> FormatId {
        FormatId::Trc
    }
    fn name(&self) -> &'static str {
        "TRC (with its .mot, .sto or .forces)"
    }
    fn text_cost(&self) -> TextCost {
        TABLE_COST
    }
    fn extensions(&self) -> &'static [&'static str] {
        &[".trc"]
    }
    fn trial_files(&self, path: &Path) -> Result<TrialFiles> {
        trc_pair(path)
    }
    fn manifest_files(&self, markers: Option<PathBuf>, force: Vec<PathBuf>) -> Result<TrialFiles> {
        paired(self, markers, force)
    }
    fn read(&self, files: &TrialFiles, opts: &ReadOptions) -> Result<Recording> {
        match files.format() {
            FormatId::Trc => Err(wrong_files(self, files)),
            pair => pair.format().read(files, opts),
        }
    }
}

/// Motion Analysis: TRC markers with a `.forces` file.
struct MotionAnalysis;

impl Format for MotionAnalysis {
    fn id(&self) -> FormatId {
        FormatId::TrcForces
    }
    fn name(&self) -> &'static str {
        "Motion Analysis TRC + .forces"
    }
    fn text_cost(&self) -> TextCost {
        TABLE_COST
    }
    fn extensions(&self) -> &'static [&'static str] {
        &[".forces"]
    }
    fn is_main_file(&self, path: &Path) -> bool {
        !has_trc(path, &[".forces"])
    }
    fn trial_files(&self, path: &Path) -> Result<TrialFiles> {
        Ok(force_with_trc(path, &[".forces"]))
    }
    fn manifest_files(&self, markers: Option<PathBuf>, force: Vec<PathBuf>) -> Result<TrialFiles> {
        paired(self, markers, force)
    }
    fn read(&self, files: &TrialFiles, opts: &ReadOptions) -> Result<Recording> {
        read_pair(self, files, opts, |p, t| {
            ma_forces::parse_forces_timed(p, t)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_registry_is_consistent() {
        registry_is_consistent().unwrap();
    }
}
