//! The contract every registered format keeps (`ingest::formats::registry::FORMATS`): it
//! recognises its own files by content, a direct path and a folder search agree on its trials,
//! and hostile variants of its files (empty, binary, cut short, an empty signal cell) give an
//! error naming the file and never a panic, a hang or a silent zero. A format added to the
//! registry must give [`sample`] a trial of its own, and so inherits every case.

use crate::common::{small_cohort, tmp};
use ingest::formats::registry::{identify, is_main_file, FormatId, FORMATS};
use ingest::{IngestSettings, LoadOptions, TrialFiles};
use std::path::{Path, PathBuf};

/// The repository's copy of a reference file.
fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("crates/ingest/tests/data")
        .join(rel)
}

/// A valid trial in the format, in `dir`: the file of the format's own extension.
fn sample(id: FormatId, dir: &Path) -> PathBuf {
    let simulated = |format: &str, file: &str| {
        small_cohort(dir, "31", &["--format", format]);
        dir.join("S01").join(file)
    };
    let copied = |rel: &str, name: &str| {
        std::fs::create_dir_all(dir.join("S01")).unwrap();
        let p = dir.join("S01").join(name);
        std::fs::copy(data(rel), &p).unwrap();
        p
    };
    match id {
        FormatId::Qtm => simulated("qtm", "S01_2.2_1.tsv"),
        FormatId::C3d => simulated("c3d", "S01_2.2_1.c3d"),
        FormatId::Nexus => simulated("nexus", "S01_2.2_1.csv"),
        FormatId::TrcMot => simulated("trc-mot", "S01_2.2_1.mot"),
        FormatId::TrcForces => simulated("trc-forces", "S01_2.2_1.forces"),
        FormatId::Trc => simulated("trc-mot", "S01_2.2_1.trc"),
        FormatId::BioWare => copied("biomdp/kistler_CMJ_1plate.txt", "S01_cmj_1.txt"),
        FormatId::VerticalText => copied("formats/jump1.txt", "S01_jump_1.txt"),
    }
}

/// Loads a trial as a run would: force-only (the CoM from the force, l_init given), so that
/// formats with and without markers are loaded alike.
fn load(files: &TrialFiles) -> ingest::Result<ingest::Trial> {
    load_within(files, ingest::budget::DEFAULT_MAX_SAMPLES_M)
}

/// [`load`] within a sample budget of `max_samples_m` million words.
fn load_within(files: &TrialFiles, max_samples_m: f64) -> ingest::Result<ingest::Trial> {
    let settings = base::Valid::new(IngestSettings {
        force_rate_hz: Some(600.0),
        com: ingest::ComSource::Force,
        l_init_m: Some(1.0),
        max_samples_m,
        ..IngestSettings::default()
    })
    .expect("settings in range");
    ingest::load(
        files,
        &LoadOptions {
            markers: ingest::MarkerUse::Ignore,
            ..LoadOptions::new(&settings)
        },
    )
}

/// The file of `files` that the format's mutations change: the force file of a pair.
fn signal_file(files: &TrialFiles) -> PathBuf {
    match files {
        TrialFiles::Paired { force, .. } => force.clone(),
        TrialFiles::Qtm { force, .. } => force[0].clone(),
        other => other.paths()[0].clone(),
    }
}

#[test]
fn every_format_recognises_its_files_and_a_folder_search_agrees() {
    for f in FORMATS {
        let d = tmp(&format!("contract-{:?}", f.id()));
        let p = sample(f.id(), &d);
        let found = identify(&p).unwrap_or_else(|e| panic!("{}: {e}", f.name()));
        assert_eq!(
            found.id(),
            f.id(),
            "{} read as {}",
            p.display(),
            found.name()
        );
        let files = TrialFiles::discover(&p).unwrap();
        // Exactly one of the trial's files is what a folder search takes, and it leads to the
        // same trial as the path given.
        let mains: Vec<PathBuf> = files
            .paths()
            .into_iter()
            .filter(|q| is_main_file(q))
            .collect();
        assert_eq!(mains.len(), 1, "{}: main files {mains:?}", f.name());
        assert_eq!(
            TrialFiles::discover(&mains[0]).unwrap(),
            files,
            "{}",
            f.name()
        );
        assert!(
            load(&files).is_ok(),
            "{}: {:?}",
            f.name(),
            load(&files).err()
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}

#[test]
fn every_format_refuses_empty_binary_and_cut_files_naming_them() {
    for f in FORMATS {
        let d = tmp(&format!("contract-bad-{:?}", f.id()));
        let p = sample(f.id(), &d);
        let files = TrialFiles::discover(&p).unwrap();
        let target = signal_file(&files);
        let good = std::fs::read(&target).unwrap();
        let name = target.file_name().unwrap().to_string_lossy().into_owned();
        let cases: [(&str, Vec<u8>); 3] = [
            ("empty", Vec::new()),
            (
                "binary",
                (0..4000u32).map(|i| (i * 7919 % 251) as u8).collect(),
            ),
            ("cut short", good[..good.len() * 2 / 3].to_vec()),
        ];
        for (what, bytes) in cases {
            std::fs::write(&target, &bytes).unwrap();
            let caught = std::panic::catch_unwind(|| {
                TrialFiles::discover(&p).and_then(|files| load(&files).map(|_| ()))
            });
            let res = caught.unwrap_or_else(|_| panic!("{}: {what} panicked", f.name()));
            if what == "cut short" && f.id() == FormatId::VerticalText {
                // A column of forces cut short is a shorter recording, not a broken one.
                continue;
            }
            let e = res
                .err()
                .unwrap_or_else(|| panic!("{}: {what} accepted", f.name()))
                .to_string();
            assert!(e.contains(&name), "{}: {what}: {e}", f.name());
        }
        // The file replaced by a FIFO: recognised and refused without blocking on it.
        crate::common::mkfifo(&target);
        let (tx, rx) = std::sync::mpsc::channel();
        let q = p.clone();
        std::thread::spawn(move || {
            let r = TrialFiles::discover(&q).and_then(|files| load(&files).map(|_| ()));
            let _ = tx.send(r.err().map(|e| e.to_string()));
        });
        let e = rx
            .recv_timeout(std::time::Duration::from_secs(20))
            .unwrap_or_else(|_| panic!("{}: a FIFO hung the reader", f.name()))
            .unwrap_or_else(|| panic!("{}: a FIFO was accepted", f.name()));
        assert!(e.contains(&name), "{}: FIFO: {e}", f.name());
        let _ = std::fs::remove_dir_all(&d);
    }
}

/// The format's sample trial with the vertical-force cell of a data row two thirds down (for
/// Nexus, halfway down its Devices section, which the simulator writes first) replaced by
/// `cell` (or, where whitespace separates the cells, removed when `cell` is empty); returns the
/// trial's main file and the 1-based line changed.
fn with_force_cell(
    f: &dyn ingest::formats::registry::Format,
    d: &Path,
    cell: &str,
) -> (PathBuf, usize) {
    let p = sample(f.id(), d);
    let files = TrialFiles::discover(&p).unwrap();
    let target = signal_file(&files);
    let text = std::fs::read_to_string(&target).unwrap();
    let lines: Vec<&str> = text.split('\n').collect();
    let k = match f.id() {
        FormatId::Nexus => {
            lines
                .iter()
                .position(|l| l.starts_with("Trajectories"))
                .unwrap()
                / 2
        }
        _ => lines.len() * 2 / 3,
    };
    let delim = if lines[k].contains('\t') {
        '\t'
    } else if lines[k].contains(',') {
        ','
    } else {
        ' '
    };
    let mut cells: Vec<String> = lines[k].split(delim).map(String::from).collect();
    let col = match f.id() {
        // Time, then the force (one column of forces: the only one).
        FormatId::VerticalText => cells.len() - 1,
        // abs time, Fx, Fy, Fz.
        FormatId::BioWare => 3,
        // Frame, Sub Frame, Fx, Fy, Fz.
        FormatId::Nexus => 4,
        // A force column of the force export.
        _ => 3,
    };
    if delim == ' ' && cell.is_empty() {
        // Whitespace-separated (MOT): a missing cell is a short row.
        cells.remove(col);
    } else {
        cells[col] = cell.to_string();
    }
    let mut changed: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    changed[k] = cells.join(&delim.to_string());
    std::fs::write(&target, changed.join("\n")).unwrap();
    (p, k + 1)
}

/// Every format's reader passes the sample budget before it parses: its trial, read within a
/// budget of 1000 words, is refused naming the file and `ingest.max_samples_m`; and a text file
/// made dense (3.2 million lines of `0` appended, 6 MB: 60–200 bytes of heap a line as the
/// readers held them before the budget) is refused by a budget of 4 M words that the trial
/// itself fits, before any reader looks at the appended lines.
#[test]
fn every_format_refuses_a_trial_beyond_the_sample_budget() {
    for f in FORMATS {
        let d = tmp(&format!("contract-budget-{:?}", f.id()));
        let p = sample(f.id(), &d);
        let files = TrialFiles::discover(&p).unwrap();
        let target = signal_file(&files);
        let name = target.file_name().unwrap().to_string_lossy().into_owned();
        let refused = |files: &TrialFiles, m: f64| {
            let e = load_within(files, m)
                .err()
                .unwrap_or_else(|| panic!("{}: accepted within {m} M samples", f.name()))
                .to_string();
            assert!(
                e.contains("ingest.max_samples_m") && e.contains(&name),
                "{}: {e}",
                f.name()
            );
        };
        refused(&files, 0.001);
        assert!(load_within(&files, 4.0).is_ok(), "{}", f.name());
        if f.id() != FormatId::C3d {
            let mut text = std::fs::read(&target).unwrap();
            text.extend(b"\n0".repeat(3_200_000));
            std::fs::write(&target, text).unwrap();
            refused(&files, 4.0);
        }
        let _ = std::fs::remove_dir_all(&d);
    }
}

/// The budget is the trial's: every format whose trial has several text files refuses it
/// within a budget each file fits alone but not all together (a manifest of many force files
/// must not hold many budgets).
#[test]
fn every_format_of_several_files_shares_one_budget_between_them() {
    let mut checked = 0;
    for f in FORMATS.iter().filter(|f| f.id() != FormatId::C3d) {
        let d = tmp(&format!("contract-shared-budget-{:?}", f.id()));
        let p = sample(f.id(), &d);
        let files = TrialFiles::discover(&p).unwrap();
        let words: Vec<u64> = files
            .paths()
            .iter()
            .map(|p| {
                let text = std::fs::read_to_string(p).unwrap();
                f.text_cost().words(ingest::budget::TextShape::of(&text))
            })
            .collect();
        if words.len() > 1 {
            checked += 1;
            let (max, sum) = (*words.iter().max().unwrap(), words.iter().sum::<u64>());
            assert!(
                read_all_within(&files, sum as f64 / 1e6).is_ok(),
                "{}",
                f.name()
            );
            let e = read_all_within(&files, (max + 1) as f64 / 1e6)
                .err()
                .unwrap_or_else(|| panic!("{}: files of {words:?} words held {max} + 1", f.name()))
                .to_string();
            assert!(e.contains("other files"), "{}: {e}", f.name());
        }
        let _ = std::fs::remove_dir_all(&d);
    }
    assert!(checked >= 3, "only {checked} formats of several files");
}

/// The signal file of the format's trial with its data row `k` (as [`with_force_cell`] picks
/// it) repeated or deleted; returns the trial's main file and the 1-based line of the row.
fn with_row(f: &dyn ingest::formats::registry::Format, d: &Path, repeat: bool) -> (PathBuf, usize) {
    let (p, line) = with_force_cell(f, d, "__keep__");
    let target = signal_file(&TrialFiles::discover(&p).unwrap());
    let text = std::fs::read_to_string(&target)
        .unwrap()
        .replace("__keep__", "0");
    let mut lines: Vec<&str> = text.split('\n').collect();
    let row = lines[line - 1];
    if repeat {
        lines.insert(line, row);
    } else {
        lines.remove(line - 1);
    }
    std::fs::write(&target, lines.join("\n")).unwrap();
    (p, line)
}

/// A data row repeated or deleted: every text format whose rows carry a frame number or a time
/// refuses it naming a line next to it (a column of forces alone cannot tell).
#[test]
fn every_text_format_refuses_a_repeated_or_missing_row_naming_its_line() {
    let mut bad = Vec::new();
    for f in FORMATS.iter().filter(|f| f.id() != FormatId::C3d) {
        for repeat in [true, false] {
            let d = tmp(&format!("contract-row-{:?}-{repeat}", f.id()));
            let (p, line) = with_row(*f, &d, repeat);
            let res = TrialFiles::discover(&p).and_then(|files| load(&files).map(|_| ()));
            let target = signal_file(&TrialFiles::discover(&p).unwrap());
            let one_column = f.id() == FormatId::VerticalText
                && !std::fs::read_to_string(&target).unwrap().contains('\t');
            if one_column {
                continue;
            }
            let what = if repeat { "repeated" } else { "missing" };
            match res {
                Ok(()) => bad.push(format!("{}: a {what} row was accepted", f.name())),
                Err(e) => {
                    let e = e.to_string();
                    if !(line.saturating_sub(1)..=line + 1)
                        .any(|l| e.contains(&format!("line {l}")))
                    {
                        bad.push(format!("{}: {what} row at line {line}: {e}", f.name()));
                    }
                }
            }
            let _ = std::fs::remove_dir_all(&d);
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// The signal file of the format's trial with its data row `k` (as [`with_force_cell`] picks
/// it) changed by `edit` (the row, its delimiter); returns the main file and the row's line.
fn with_row_edited(
    f: &dyn ingest::formats::registry::Format,
    d: &Path,
    edit: impl Fn(&str, char) -> String,
) -> (PathBuf, usize) {
    let (p, line) = with_force_cell(f, d, "__keep__");
    let target = signal_file(&TrialFiles::discover(&p).unwrap());
    let text = std::fs::read_to_string(&target)
        .unwrap()
        .replace("__keep__", "0");
    let mut lines: Vec<String> = text.split('\n').map(String::from).collect();
    let row = &lines[line - 1];
    let delim = ['\t', ',']
        .into_iter()
        .find(|c| row.contains(*c))
        .unwrap_or(' ');
    lines[line - 1] = edit(row, delim);
    std::fs::write(&target, lines.join("\n")).unwrap();
    (p, line)
}

/// Every text format reads its rows by the one table rule (`ingest::formats::table`): a row
/// missing its last field is refused as cut short, a value beyond the labels and a blank line
/// inside the rows are refused, each naming the line; a trailing delimiter is no field.
#[test]
fn every_text_format_reads_its_rows_by_the_one_table_rule() {
    type Edit = fn(&str, char) -> String;
    let cases: [(&str, Edit, Option<&str>, usize); 4] = [
        (
            "a row missing its last field",
            |r, d| r[..r.trim_end().rfind(d).unwrap_or(0)].to_string(),
            Some("cut short"),
            0,
        ),
        (
            "a value beyond the labels",
            |r, d| format!("{}{d}7", r.trim_end()),
            Some("`7`"),
            0,
        ),
        // Nexus sections end at a blank line: the row after it is then no section name.
        (
            "a blank line inside the rows",
            |r, _| format!("{r}\n"),
            None,
            2,
        ),
        (
            "a trailing delimiter",
            |r, d| format!("{}{d}", r.trim_end()),
            None,
            0,
        ),
    ];
    let mut bad = Vec::new();
    for f in FORMATS.iter().filter(|f| f.id() != FormatId::C3d) {
        for (k, (what, edit, phrase, slack)) in cases.iter().enumerate() {
            let d = tmp(&format!("contract-table-{:?}-{k}", f.id()));
            let (p, line) = with_row_edited(*f, &d, edit);
            let res = TrialFiles::discover(&p).and_then(|files| load(&files).map(|_| ()));
            match (k, res) {
                (3, Ok(())) => {}
                (3, Err(e)) => bad.push(format!("{}: {what} refused: {e}", f.name())),
                (_, Ok(())) => bad.push(format!("{}: {what} was accepted", f.name())),
                (_, Err(e)) => {
                    let e = e.to_string();
                    let named = (line..=line + 1 + slack).any(|l| e.contains(&format!("line {l}")));
                    if !named || phrase.is_some_and(|ph| !e.contains(ph)) {
                        bad.push(format!("{}: {what} at line {line}: {e}", f.name()));
                    }
                }
            }
            let _ = std::fs::remove_dir_all(&d);
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// Reads a trial's recording, markers included (no calibration).
fn read_all(files: &TrialFiles) -> ingest::Result<ingest::Recording> {
    read_all_within(files, ingest::budget::DEFAULT_MAX_SAMPLES_M)
}

/// [`read_all`] within a sample budget of `max_samples_m` million words.
fn read_all_within(files: &TrialFiles, max_samples_m: f64) -> ingest::Result<ingest::Recording> {
    let settings = IngestSettings {
        force_rate_hz: Some(600.0),
        max_samples_m,
        ..IngestSettings::default()
    };
    ingest::formats::read_recording(
        files,
        &ingest::formats::ReadOptions {
            settings: &settings,
            markers: ingest::MarkerUse::Use,
            contents: None,
            purpose: ingest::formats::Purpose::Analysis,
            spent_words: Default::default(),
        },
    )
}

/// Unit spellings a header may hold, as whole fields.
const UNIT_FIELDS: [&str; 9] = ["mm", "m", "cm", "N", "kN", "Nmm", "N.mm", "Nm", "N.m"];

/// Every unit a text format's header states (a whole field of its first 40 lines spelled as a
/// unit), replaced by `furlong`, is refused naming `furlong`: no unit falls back to a default.
#[test]
fn every_text_format_refuses_an_unknown_unit_naming_it() {
    let mut bad = Vec::new();
    for f in FORMATS.iter().filter(|f| f.id() != FormatId::C3d) {
        let d = tmp(&format!("contract-unit-{:?}", f.id()));
        let p = sample(f.id(), &d);
        let files = TrialFiles::discover(&p).unwrap();
        for file in files.paths() {
            let good = std::fs::read_to_string(&file).unwrap();
            let lines: Vec<&str> = good.split('\n').collect();
            for k in 0..lines.len().min(40) {
                let delim = ['\t', ',', ' ']
                    .into_iter()
                    .find(|c| lines[k].contains(*c))
                    .unwrap_or('\t');
                let cells: Vec<&str> = lines[k].split(delim).collect();
                for (c, cell) in cells.iter().enumerate() {
                    let unit = cell.trim().trim_start_matches('[').trim_end_matches(']');
                    if !UNIT_FIELDS.contains(&unit) {
                        continue;
                    }
                    let mut changed_cells: Vec<String> =
                        cells.iter().map(|x| x.to_string()).collect();
                    changed_cells[c] = cell.replace(unit, "furlong");
                    let mut changed: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
                    changed[k] = changed_cells.join(&delim.to_string());
                    std::fs::write(&file, changed.join("\n")).unwrap();
                    match read_all(&files) {
                        Ok(_) => bad.push(format!(
                            "{}: `furlong` for `{unit}` on line {} of {} accepted",
                            f.name(),
                            k + 1,
                            file.display()
                        )),
                        Err(e) if !e.to_string().contains("furlong") => bad.push(format!(
                            "{}: `furlong` for `{unit}` on line {}: {e}",
                            f.name(),
                            k + 1
                        )),
                        Err(_) => {}
                    }
                    std::fs::write(&file, &good).unwrap();
                }
            }
        }
        let _ = std::fs::remove_dir_all(&d);
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// A force cell of a data row emptied: for every text format the error names the line, and
/// nothing is read as 0 N. (C3D stores no empty cells.)
#[test]
fn every_text_format_refuses_an_empty_force_cell_naming_its_line() {
    for f in FORMATS.iter().filter(|f| f.id() != FormatId::C3d) {
        let d = tmp(&format!("contract-cell-{:?}", f.id()));
        let (p, line) = with_force_cell(*f, &d, "");
        let e = TrialFiles::discover(&p)
            .and_then(|files| load(&files).map(|_| ()))
            .err()
            .unwrap_or_else(|| panic!("{}: an empty force cell was accepted", f.name()))
            .to_string();
        assert!(e.contains(&format!("line {line}")), "{}: {e}", f.name());
        let _ = std::fs::remove_dir_all(&d);
    }
}

/// One force sample of 990 kN in every text format is named as a spike, with its sample.
#[test]
fn every_text_format_flags_a_one_sample_force_spike() {
    for f in FORMATS.iter().filter(|f| f.id() != FormatId::C3d) {
        let d = tmp(&format!("contract-spike-{:?}", f.id()));
        let (p, _) = with_force_cell(*f, &d, "990000");
        let settings = IngestSettings {
            force_rate_hz: Some(600.0),
            ..IngestSettings::default()
        };
        let rec = ingest::formats::read_recording(
            &TrialFiles::discover(&p).unwrap(),
            &ingest::formats::ReadOptions {
                settings: &settings,
                markers: ingest::MarkerUse::Ignore,
                contents: None,
                purpose: ingest::formats::Purpose::Analysis,
                spent_words: Default::default(),
            },
        )
        .unwrap_or_else(|e| panic!("{}: {e}", f.name()));
        assert!(
            rec.warnings.iter().any(|w| w.contains("spike of 990")),
            "{}: {:?}",
            f.name(),
            rec.warnings
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}

#[test]
fn a_file_no_format_takes_is_refused_naming_every_format() {
    let d = tmp("contract-unknown");
    let p = d.join("S01_2.2_1.xyz");
    std::fs::write(&p, "1\n2\n").unwrap();
    let e = TrialFiles::discover(&p).unwrap_err().to_string();
    for f in FORMATS {
        assert!(e.contains(f.name()), "{e}");
    }
    // A .txt that is none of the text formats names those it tried.
    let t = d.join("notes.txt");
    std::fs::write(&t, "Meeting notes\nsubject hopped well\nno data here\n").unwrap();
    let e = TrialFiles::discover(&t).unwrap_err().to_string();
    assert!(
        e.contains("Vicon Nexus") && e.contains("BioWare") && e.contains("vertical"),
        "{e}"
    );
    assert!(
        !is_main_file(&t),
        "a folder search must not take notes as a trial"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// A force file (MOT by its time column, `.forces` by its sample numbers) whose first 200 rows
/// are gone, so it starts 200 samples after the TRC, gives the markers-CoM stiffness of the
/// whole file, not one out of step: the streams are aligned by the files' clocks, and the
/// offset is reported.
#[test]
fn a_force_file_starting_later_than_its_markers_is_aligned_by_time() {
    for (format, ext, label, count_key, rate_key) in [
        ("trc-mot", "mot", "time", "datarows ", None),
        (
            "trc-forces",
            "forces",
            "#Sample",
            "NumberOfSamples=",
            Some("SampleRate="),
        ),
    ] {
        force_file_aligned_by_time(format, ext, label, count_key, rate_key);
    }
}

/// [`a_force_file_starting_later_than_its_markers_is_aligned_by_time`] for one format: its
/// force file's extension, the start of its label line, its row-count key and its rate key
/// (`None`: 1000 Hz, the simulator's MOT rate).
fn force_file_aligned_by_time(
    format: &str,
    ext: &str,
    label: &str,
    count_key: &str,
    rate_key: Option<&str>,
) {
    let d = tmp(&format!("contract-time-{ext}"));
    let c = d.join("c");
    small_cohort(&c, "41", &["--format", format]);
    let force = c.join(format!("S01/S01_2.2_1.{ext}"));
    let text = std::fs::read_to_string(&force).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let data_start = lines.iter().position(|l| l.starts_with(label)).unwrap() + 1;
    let rows = lines.len() - data_start;
    let rate_hz: f64 = rate_key.map_or(1000.0, |k| {
        lines
            .iter()
            .find_map(|l| l.strip_prefix(k))
            .unwrap()
            .trim()
            .parse()
            .unwrap()
    });
    let mut shifted: Vec<String> = lines[..data_start]
        .iter()
        .map(|l| {
            l.replace(
                &format!("{count_key}{rows}"),
                &format!("{count_key}{}", rows - 200),
            )
        })
        .collect();
    shifted.extend(lines[data_start + 200..].iter().map(|l| l.to_string()));
    let late = d.join("late");
    std::fs::create_dir_all(late.join("S01")).unwrap();
    std::fs::copy(c.join("S01/S01_2.2_1.trc"), late.join("S01/S01_2.2_1.trc")).unwrap();
    std::fs::write(
        late.join(format!("S01/S01_2.2_1.{ext}")),
        shifted.join("\n") + "\n",
    )
    .unwrap();
    let stiffness = |dir: &Path, out: &Path| -> (f64, String) {
        let o = crate::common::legspring(&[
            "run",
            dir.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--set",
            "ingest.com=\"markers\"",
        ]);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(o.status.success(), "{err}");
        let (h, rows) = crate::common::read_csv(&out.join("subjects.csv"));
        let k = crate::common::col(&h, "linear_stiffness_kn_per_m_mean");
        let s = crate::common::col(&h, "subject");
        let row = rows.iter().find(|r| r[s] == "S01").unwrap();
        (row[k].parse().unwrap(), err)
    };
    let only_s01 = d.join("ref");
    std::fs::create_dir_all(only_s01.join("S01")).unwrap();
    for e in ["trc", ext] {
        std::fs::copy(
            c.join(format!("S01/S01_2.2_1.{e}")),
            only_s01.join(format!("S01/S01_2.2_1.{e}")),
        )
        .unwrap();
    }
    let (k_ref, _) = stiffness(&only_s01, &d.join("o-ref"));
    let (k_late, err) = stiffness(&late, &d.join("o-late"));
    let offset = format!("{:+.3} s", 200.0 / rate_hz);
    assert!(
        err.contains(&offset),
        "{ext}: the offset {offset} is reported: {err}"
    );
    assert!(
        (k_late / k_ref - 1.0).abs() < 0.01,
        "{ext}: K {k_late} kN/m with the late force file against {k_ref} kN/m"
    );
    let _ = std::fs::remove_dir_all(&d);
}
