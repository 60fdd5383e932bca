//! One test per kind of bad input: each gives a typed error naming the file and the place, what
//! was expected and what was found; and random corruption never panics.

use ingest::{load, LoadOptions, TrialFiles};
use std::path::{Path, PathBuf};

/// A fresh folder for one test, removed when the test ends (also when it fails).
struct TestDir(PathBuf);

impl Drop for TestDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

impl std::ops::Deref for TestDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

fn dir(name: &str) -> TestDir {
    let d = std::env::temp_dir().join(format!("legspring-bad-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    TestDir(d)
}

const MARKERS: [&str; 17] = [
    "HEAD", "LSHO", "RSHO", "LELB", "RELB", "LWRI", "RWRI", "LKNU", "RKNU", "LTRO", "RTRO", "LKNE",
    "RKNE", "LANK", "RANK", "LTOE", "RTOE",
];

/// A small valid trial: `frames` marker frames at `mrate` Hz, force at 1000 Hz for `force_s` s.
fn write_trial(d: &Path, frames: usize, mrate: f64, force_s: f64) -> (PathBuf, PathBuf) {
    let mut m = format!("NO_OF_FRAMES\t{frames}\nNO_OF_CAMERAS\t8\nNO_OF_MARKERS\t17\nFREQUENCY\t{mrate}\nNO_OF_ANALOG\t0\nANALOG_FREQUENCY\t0\nDESCRIPTION\t--\nTIME_STAMP\t2026-01-01\nDATA_INCLUDED\t3D\nMARKER_NAMES\t{}\n", MARKERS.join("\t"));
    let heights = [
        1700.0, 1450.0, 1450.0, 1150.0, 1150.0, 900.0, 900.0, 800.0, 800.0, 900.0, 900.0, 500.0,
        500.0, 80.0, 80.0, 10.0, 10.0,
    ];
    for f in 0..frames {
        let mut row = format!("{}\t{:.3}", f + 1, f as f64 / mrate);
        for (k, z) in heights.iter().enumerate() {
            let y = if k % 2 == 1 { 100.0 } else { -100.0 };
            row += &format!(
                "\t{:.3}\t{:.3}\t{:.3}",
                300.0 + (k as f64) * 0.5,
                200.0 + y,
                z
            );
        }
        m += &row;
        m += "\n";
    }
    let mp = d.join("t.tsv");
    std::fs::write(&mp, m).unwrap();
    let n = (force_s * 1000.0) as usize;
    let mut f = format!("NO_OF_SAMPLES\t{n}\nFREQUENCY\t1000\nTIME_STAMP\t2026-01-01\nFIRST_SAMPLE\t0\nDESCRIPTION\tForce data in local (force plate) coordinates\nDATA_INCLUDED\tForce\nFORCE_PLATE_TYPE\tKistler\nFORCE_PLATE_MODEL\t9281E\nFORCE_PLATE_NAME\tForce-plate 1\n");
    for (c, x, y) in [
        ("POSX_POSY", 600, 400),
        ("NEGX_POSY", 0, 400),
        ("NEGX_NEGY", 0, 0),
        ("POSX_NEGY", 600, 0),
    ] {
        f += &format!("FORCE_PLATE_CORNER_{c}_X\t{x}\nFORCE_PLATE_CORNER_{c}_Y\t{y}\nFORCE_PLATE_CORNER_{c}_Z\t0\n");
    }
    f += "FORCE_PLATE_LENGTH\t600\nFORCE_PLATE_WIDTH\t400\nSAMPLE\tTIME\tForce_X\tForce_Y\tForce_Z\tMoment_X\tMoment_Y\tMoment_Z\tCOP_X\tCOP_Y\tCOP_Z\n";
    for i in 0..n {
        let fz = 700.0 + ((i * 7919) % 11) as f64 * 0.3;
        f += &format!(
            "{}\t{:.3}\t0\t0\t{fz:.3}\t0\t0\t0\t0\t0\t0\n",
            i + 1,
            i as f64 / 1000.0
        );
    }
    let fp = d.join("t_f_1.tsv");
    std::fs::write(&fp, f).unwrap();
    (mp, fp)
}

fn err_of(markers: &Path) -> String {
    let files = TrialFiles::discover(markers).map_err(|e| e.to_string());
    match files {
        Err(e) => e,
        Ok(files) => match load(&files, &LoadOptions::new(&base::Valid::default())) {
            Ok(_) => panic!("{}: expected an error", markers.display()),
            Err(e) => e.to_string(),
        },
    }
}

#[test]
fn valid_trial_loads() {
    let d = dir("valid");
    let (m, _) = write_trial(&d, 300, 100.0, 3.0);
    let t = load(
        &TrialFiles::discover(&m).unwrap(),
        &LoadOptions::new(&base::Valid::default()),
    )
    .unwrap();
    assert!((t.body_weight_n - 701.5).abs() < 1.0, "{}", t.body_weight_n);
    assert!(t.kinematics.is_some());
}

#[test]
fn truncated_marker_file() {
    let d = dir("trunc");
    let (m, _) = write_trial(&d, 300, 100.0, 3.0);
    let text = std::fs::read_to_string(&m).unwrap();
    let cut = text.rfind("\n250\t").unwrap();
    std::fs::write(&m, &text[..cut + 1]).unwrap();
    let e = err_of(&m);
    assert!(
        e.contains("t.tsv") && e.contains("300 data rows") && e.contains("249 rows"),
        "{e}"
    );
}

#[test]
fn truncated_mid_line() {
    let d = dir("truncline");
    let (m, _) = write_trial(&d, 300, 100.0, 3.0);
    let text = std::fs::read_to_string(&m).unwrap();
    std::fs::write(&m, &text[..text.len() - 40]).unwrap();
    let e = err_of(&m);
    assert!(
        e.contains("t.tsv") && e.contains("line 310") && e.contains("fields"),
        "{e}"
    );
}

#[test]
fn wrong_field_count_in_force_file() {
    let d = dir("fields");
    let (m, f) = write_trial(&d, 300, 100.0, 3.0);
    let text =
        std::fs::read_to_string(&f)
            .unwrap()
            .replacen("\n10\t0.009\t0\t0\t", "\n10\t0.009\t0\t", 1);
    std::fs::write(&f, text).unwrap();
    let e = err_of(&m);
    assert!(
        e.contains("t_f_1.tsv") && e.contains("expected 11 fields") && e.contains("found 10"),
        "{e}"
    );
}

#[test]
fn non_numeric_field() {
    let d = dir("text");
    let (m, _) = write_trial(&d, 300, 100.0, 3.0);
    let text = std::fs::read_to_string(&m).unwrap().replacen(
        "\n7\t0.060\t300.000",
        "\n7\t0.060\tthree",
        1,
    );
    std::fs::write(&m, text).unwrap();
    let e = err_of(&m);
    assert!(
        e.contains("line 17") && e.contains("column 3") && e.contains("`three`"),
        "{e}"
    );
}

#[test]
fn nan_and_inf_fields() {
    for bad in ["NaN", "inf", "-Infinity"] {
        let d = dir("nan");
        let (m, f) = write_trial(&d, 300, 100.0, 3.0);
        let text = std::fs::read_to_string(&f).unwrap().replacen(
            "\n5\t0.004\t0\t0\t",
            &format!("\n5\t0.004\t0\t{bad}\t"),
            1,
        );
        std::fs::write(&f, text).unwrap();
        let e = err_of(&m);
        assert!(
            e.contains("t_f_1.tsv") && e.contains("finite number"),
            "{bad}: {e}"
        );
    }
}

#[test]
fn missing_required_marker() {
    let d = dir("marker");
    let (m, _) = write_trial(&d, 300, 100.0, 3.0);
    let text = std::fs::read_to_string(&m)
        .unwrap()
        .replacen("\tLKNE\t", "\tKNEE_L\t", 1);
    std::fs::write(&m, text).unwrap();
    let e = err_of(&m);
    assert!(
        e.contains("`LKNE`") && e.contains("left_knee") && e.contains("KNEE_L"),
        "{e}"
    );
}

#[test]
fn missing_header_key() {
    let d = dir("header");
    let (m, f) = write_trial(&d, 300, 100.0, 3.0);
    let text = std::fs::read_to_string(&f)
        .unwrap()
        .replacen("NO_OF_SAMPLES\t3000\n", "", 1);
    std::fs::write(&f, text).unwrap();
    let e = err_of(&m);
    assert!(
        e.contains("NO_OF_SAMPLES") && e.contains("t_f_1.tsv"),
        "{e}"
    );
}

#[test]
fn mismatched_durations() {
    let d = dir("duration");
    let (m, _) = write_trial(&d, 300, 100.0, 2.0);
    let e = err_of(&m);
    assert!(
        e.contains("3.000 s")
            && e.contains("2.000 s")
            && e.contains("t.tsv")
            && e.contains("t_f_1.tsv"),
        "{e}"
    );
}

#[test]
fn empty_files() {
    let d = dir("empty");
    let (m, f) = write_trial(&d, 300, 100.0, 3.0);
    std::fs::write(&f, "").unwrap();
    let e = err_of(&m);
    assert!(e.contains("t_f_1.tsv") && e.contains("empty file"), "{e}");
    std::fs::write(&m, "").unwrap();
    assert!(err_of(&m).contains("empty file"));
}

#[test]
fn binary_file_with_tsv_name_and_broken_gzip() {
    let d = dir("binary");
    let (m, _) = write_trial(&d, 300, 100.0, 3.0);
    let c3d = std::fs::read(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/c3d-org/TYPE-2.C3D"),
    )
    .unwrap();
    std::fs::write(&m, &c3d).unwrap();
    let e = err_of(&m);
    assert!(e.contains("binary data") && e.contains("C3D"), "{e}");
    // A truncated gzip stream.
    let gz = d.join("g.tsv.gz");
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    std::io::Write::write_all(
        &mut enc,
        std::fs::read(d.join("t_f_1.tsv")).unwrap().as_slice(),
    )
    .unwrap();
    let bytes = enc.finish().unwrap();
    std::fs::write(&gz, &bytes[..bytes.len() / 2]).unwrap();
    let e = ingest::formats::qtm_force::read_force(&gz, ingest::MomentUnit::NewtonMetre)
        .unwrap_err()
        .to_string();
    assert!(e.contains("g.tsv.gz") && e.contains("gzip"), "{e}");
}

#[test]
fn marker_file_without_force_export() {
    let d = dir("noforce");
    let (m, f) = write_trial(&d, 300, 100.0, 3.0);
    std::fs::remove_file(f).unwrap();
    let e = err_of(&m);
    assert!(
        e.contains("t_f_1.tsv") && e.contains("beside the marker file"),
        "{e}"
    );
}

#[test]
fn long_gap_is_refused_with_marker_and_frames() {
    let d = dir("gap");
    let (m, _) = write_trial(&d, 300, 100.0, 3.0);
    let mut text = std::fs::read_to_string(&m).unwrap();
    // Blank RELB (5th marker: columns 15–17) in frames 101..=110 (100 ms at 100 Hz).
    let mut out = String::new();
    for line in text.lines() {
        let mut f: Vec<String> = line.split('\t').map(String::from).collect();
        if let Ok(frame) = f[0].parse::<usize>() {
            if (101..=110).contains(&frame) {
                for field in &mut f[14..17] {
                    field.clear();
                }
            }
        }
        out += &f.join("\t");
        out += "\n";
    }
    text = out;
    std::fs::write(&m, text).unwrap();
    let e = err_of(&m);
    assert!(
        e.contains("`RELB`") && e.contains("100..=109") && e.contains("100 ms"),
        "{e}"
    );
}

/// Corrupts `b` at 1–8 random places: a byte replaced by one below `max_byte`, the rest cut
/// off, a byte removed, or one of `inserts` put in.
fn corrupt(b: &mut Vec<u8>, next: &mut impl FnMut() -> usize, max_byte: usize, inserts: &[u8]) {
    for _ in 0..1 + next() % 8 {
        if b.is_empty() {
            return;
        }
        let i = next() % b.len();
        match next() % 4 {
            0 => b[i] = (next() % max_byte) as u8,
            1 => b.truncate(i.max(1)),
            2 => {
                b.remove(i);
            }
            _ => b.insert(i, inserts[next() % inserts.len()]),
        }
    }
}

/// Random byte corruption of valid exports never panics: it parses or gives an error. 300
/// rounds by default; `FUZZ_SEED` and `FUZZ_ROUNDS` run others (3 seeds × 3000 rounds were
/// clean when the raw C3D reader was added).
#[test]
fn random_corruption_never_panics() {
    let d = dir("fuzz");
    let (m, f) = write_trial(&d, 60, 100.0, 0.6);
    let (mt, ft) = (std::fs::read(&m).unwrap(), std::fs::read(&f).unwrap());
    let c3d = std::fs::read(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/c3d-org/TYPE-2.C3D"),
    )
    .unwrap();
    let mut s: u64 = std::env::var("FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(12345);
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 33) as usize
    };
    // Files that c3dio refuses, which stress our reader's quirk handling (header pointers,
    // TYPE-1 plate without ANALOG:RATE, no POINT:UNITS).
    let quirk = |name: &str| {
        std::fs::read(
            PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("tests/data/c3d-org-quirks")
                .join(name),
        )
        .unwrap()
    };
    let (testbpi, type1, basketball) = (
        quirk("TESTBPI.c3d"),
        quirk("type1.C3D"),
        quirk("basketball.c3d"),
    );
    let pm = d.join("m.tsv");
    let pc = d.join("x.c3d");
    let rounds: usize = std::env::var("FUZZ_ROUNDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300);
    for round in 0..rounds {
        for (src, path) in [
            (&mt, &pm),
            (&ft, &pm),
            (&c3d, &pc),
            (&testbpi, &pc),
            (&type1, &pc),
            (&basketball, &pc),
        ] {
            let mut b = src.clone();
            corrupt(&mut b, &mut next, 256, b"\t\n0-.e");
            std::fs::write(path, &b).unwrap();
            let r = std::panic::catch_unwind(|| {
                if path.extension().unwrap() == "c3d" {
                    let _ = ingest::formats::c3d::read_c3d(path, Default::default());
                } else {
                    let _ = ingest::formats::qtm_3d::read_markers(path);
                    let _ = ingest::formats::qtm_force::read_force(
                        path,
                        ingest::MomentUnit::NewtonMetre,
                    );
                }
            });
            assert!(r.is_ok(), "round {round}: panic on {}", path.display());
        }
    }
}

/// The same for the readers of other labs' formats (Nexus, TRC, MOT, `.forces`): the first 40
/// lines of each real file in `tests/data/formats/`, corrupted at random, parse or give an error.
#[test]
fn random_corruption_of_other_formats_never_panics() {
    use ingest::formats::{ma_forces, mot, nexus, trc};
    let head = |name: &str| -> String {
        let t = std::fs::read_to_string(
            PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("tests/data/formats")
                .join(name),
        )
        .unwrap();
        t.split_inclusive('\n').take(40).collect()
    };
    let sources = [
        head("nexus_abridged.csv"),
        head("walk1.trc"),
        head("grf_run.mot"),
        head("walk1.forces"),
    ];
    let mut s: u64 = std::env::var("FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(54321);
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 33) as usize
    };
    let rounds: usize = std::env::var("FUZZ_ROUNDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300);
    for round in 0..rounds {
        for (k, src) in sources.iter().enumerate() {
            let mut b = src.as_bytes().to_vec();
            corrupt(&mut b, &mut next, 128, b",\t\n0-.e9 ");
            let text = String::from_utf8_lossy(&b).into_owned();
            let r = std::panic::catch_unwind(|| match k {
                0 => drop(nexus::parse_nexus(Path::new("x.csv"), &text)),
                1 => drop(trc::parse_trc(Path::new("x.trc"), &text)),
                2 => drop(mot::parse_mot(Path::new("x.mot"), &text)),
                _ => drop(ma_forces::parse_forces(Path::new("x.forces"), &text)),
            });
            assert!(r.is_ok(), "round {round}: panic on source {k}:\n{text}");
        }
    }
}

/// Fuzzer finding: an absurd sample count in the header must not reserve memory.
#[test]
fn absurd_header_counts_are_errors_not_aborts() {
    let d = dir("absurd");
    let (_, f) = write_trial(&d, 10, 100.0, 0.1);
    let text = std::fs::read_to_string(&f).unwrap().replacen(
        "NO_OF_SAMPLES\t100",
        "NO_OF_SAMPLES\t3000088888888888888888888888",
        1,
    );
    std::fs::write(&f, text).unwrap();
    let e = ingest::formats::qtm_force::read_force(&f, ingest::MomentUnit::NewtonMetre)
        .unwrap_err()
        .to_string();
    assert!(e.contains("NO_OF_SAMPLES"), "{e}");
}

/// TYPE-2.C3D with its FORCE_PLATFORM:CHANNEL record changed by `patch` (given the bytes and
/// the position of the record's name), read back: the error it gives, with the file's path.
fn c3d_error_after_patching_channel(name: &str, patch: impl FnOnce(&mut [u8], usize)) -> String {
    let mut bytes = std::fs::read(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/c3d-org/TYPE-2.C3D"),
    )
    .unwrap();
    let start = (bytes[0] as usize - 1) * 512;
    let pos = (start..bytes.len() - 7)
        .find(|&i| &bytes[i..i + 7] == b"CHANNEL")
        .expect("CHANNEL parameter");
    patch(&mut bytes, pos);
    let d = dir(name);
    let f = d.join(format!("{name}.c3d"));
    std::fs::write(&f, &bytes).unwrap();
    ingest::formats::c3d::read_c3d(&f, Default::default())
        .err()
        .expect("the patched file is refused")
        .to_string()
}

/// Fuzzer finding: c3dio panics on plates without FORCE_PLATFORM:CHANNEL; we report it.
#[test]
fn c3d_plates_without_channel_parameter() {
    let e = c3d_error_after_patching_channel("nochannel", |b, pos| b[pos + 6] = b'X');
    assert!(
        e.contains("FORCE_PLATFORM:CHANNEL") && e.contains("nochannel.c3d"),
        "{e}"
    );
}

/// Fuzzer finding: a parameter with ten dimensions of 255 has more elements than a `usize`
/// holds; the product overflowed (a panic in debug builds). It is refused, naming the section.
#[test]
fn c3d_parameter_dimensions_that_overflow() {
    // After the name (7 bytes): the offset to the next record (2), the type (1), then the
    // dimension count and the dimensions.
    let e = c3d_error_after_patching_channel("dims", |b, pos| {
        let p = pos + 7 + 2 + 1;
        b[p] = 10;
        b[p + 1..p + 11].fill(255);
    });
    assert!(
        e.contains("dims.c3d") && e.contains("parameter section") && e.contains("dimensions"),
        "{e}"
    );
}

/// A reference C3D file with `GROUP:NAME` rewritten to type `ty` holding `data` (the record's
/// length changed in place, the parameter section's zero padding taking up the difference, so
/// the data section stays where it was).
fn c3d_with_parameter(
    file: &str,
    group: &str,
    name: &str,
    ty: i8,
    dims: &[u8],
    data: &[u8],
) -> Vec<u8> {
    let mut b = std::fs::read(
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(file),
    )
    .unwrap();
    let start = (b[0] as usize - 1) * 512;
    let blocks = b[start + 2] as usize;
    let end = start + blocks * 512;
    // Walk the records: groups have negative ids, parameters the id of their group.
    let mut pos = start + 4;
    let mut gid = None;
    let mut found = None;
    loop {
        let len = (b[pos] as i8).unsigned_abs() as usize;
        let id = b[pos + 1] as i8;
        let rec = String::from_utf8_lossy(&b[pos + 2..pos + 2 + len]).to_uppercase();
        let next = i16::from_le_bytes([b[pos + 2 + len], b[pos + 3 + len]]);
        if id < 0 && rec == group {
            gid = Some(-id);
        }
        if id > 0 && Some(id) == gid && rec == name {
            found = Some((pos, len, next));
        }
        if next <= 0 || found.is_some() {
            break;
        }
        pos += 2 + len + next as usize;
    }
    let (pos, len, next) = found.unwrap_or_else(|| panic!("{group}:{name} in {file}"));
    let value = pos + 4 + len;
    let old_ty = b[value] as i8;
    let ndims = b[value + 1] as usize;
    let old_count: usize = b[value + 2..value + 2 + ndims]
        .iter()
        .map(|&d| d as usize)
        .product();
    let old_len = 2 + ndims + old_count.max(1) * old_ty.unsigned_abs() as usize;
    let mut new = vec![ty as u8, dims.len() as u8];
    new.extend_from_slice(dims);
    new.extend_from_slice(data);
    let grow = new.len() as isize - old_len as isize;
    b.splice(value..value + old_len, new);
    let next = (next as isize + grow) as i16;
    b[pos + 2 + len..pos + 4 + len].copy_from_slice(&next.to_le_bytes());
    // Keep the data section in place: take the growth out of (or give it back to) the padding.
    let pad_end = (end as isize + grow) as usize;
    if grow > 0 {
        assert!(
            b[end..pad_end].iter().all(|&x| x == 0),
            "no padding to grow into"
        );
        b.drain(end..pad_end);
    } else {
        let n = (-grow) as usize;
        b.splice(pad_end..pad_end, std::iter::repeat_n(0u8, n));
    }
    b
}

/// `x` as TYPE-2.C3D stores a float (DEC: the IEEE value × 4 with its 16-bit words swapped).
fn dec(x: f32) -> Vec<u8> {
    let l = (x * 4.0).to_le_bytes();
    vec![l[2], l[3], l[0], l[1]]
}

fn c3d_result(name: &str, bytes: &[u8]) -> ingest::Result<ingest::formats::c3d::C3dTrial> {
    let d = dir(name);
    let f = d.join(format!("{name}.c3d"));
    std::fs::write(&f, bytes).unwrap();
    ingest::formats::c3d::read_c3d(&f, Default::default())
}

/// Counts of the parameter section in every stored type (int8, int16, float) beyond what the
/// header and the file can hold are refused, naming the parameter, before any reader (ours or
/// the c3dio fallback) allocates for them.
#[test]
fn c3d_counts_in_any_stored_type_are_checked_before_allocation() {
    let cases: [(&str, &str, i8, Vec<u8>); 8] = [
        ("ANALOG", "USED", 4, dec(1e12)),
        ("ANALOG", "USED", 4, dec(1e30)),
        ("ANALOG", "USED", 4, dec(f32::NAN)),
        ("ANALOG", "USED", 4, dec(2.5)),
        ("ANALOG", "USED", 2, 32767i16.to_le_bytes().to_vec()),
        ("ANALOG", "USED", 1, vec![200]),
        ("FORCE_PLATFORM", "USED", 4, dec(1e12)),
        ("POINT", "USED", 4, dec(-3.0)),
    ];
    for (k, (group, name, ty, data)) in cases.iter().enumerate() {
        let bytes = c3d_with_parameter("c3d-org/TYPE-2.C3D", group, name, *ty, &[], data);
        let e = c3d_result(&format!("count{k}"), &bytes)
            .err()
            .unwrap_or_else(|| panic!("{group}:{name} type {ty} {data:?} was accepted"))
            .to_string();
        assert!(
            e.contains(&format!("{group}:{name}")) && e.contains(&format!("count{k}.c3d")),
            "{e}"
        );
    }
    // The same counts stored legally in another type read as before.
    let clean = c3d_result(
        "clean",
        &std::fs::read(
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/c3d-org/TYPE-2.C3D"),
        )
        .unwrap(),
    )
    .unwrap();
    let as_float = c3d_with_parameter(
        "c3d-org/TYPE-2.C3D",
        "FORCE_PLATFORM",
        "USED",
        4,
        &[],
        &dec(clean.plates.len() as f32),
    );
    let read = c3d_result("float-count", &as_float).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(read.plates.len(), clean.plates.len());
    assert_eq!(read.plates[0].force_n, clean.plates[0].force_n);
}

/// A header whose last frame cuts the recording in half while POINT:FRAMES and the data hold
/// all of it: the whole recording is read, with a warning naming both counts.
#[test]
fn c3d_header_frames_disagreeing_with_point_frames_are_read_by_the_data() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/c3d-org/TYPE-2.C3D");
    let bytes = std::fs::read(&path).unwrap();
    let clean = c3d_result("frames-clean", &bytes).unwrap();
    let first = u16::from_le_bytes([bytes[6], bytes[7]]);
    let last = u16::from_le_bytes([bytes[8], bytes[9]]);
    let frames = last - first + 1;
    let mut patched = c3d_with_parameter(
        "c3d-org/TYPE-2.C3D",
        "POINT",
        "FRAMES",
        2,
        &[],
        &(frames as i16).to_le_bytes(),
    );
    let half = first + frames / 2 - 1;
    patched[8..10].copy_from_slice(&half.to_le_bytes());
    let read = c3d_result("frames-half", &patched).unwrap();
    assert!(
        read.warnings
            .iter()
            .any(|w| w.contains("POINT:FRAMES") && w.contains(&frames.to_string())),
        "{:?}",
        read.warnings
    );
    assert_eq!(read.plates[0].force_n.len(), clean.plates[0].force_n.len());
    assert_eq!(read.plates[0].force_n, clean.plates[0].force_n);
}

/// Every unit string of a C3D file is mapped or refused naming its parameter: points in inches
/// are inches, moments in `N-m` or `Newton-meter` are N·m (not N·mm), unknown units are refused.
#[test]
fn c3d_units_are_mapped_or_refused_by_name() {
    let file = "c3d-org/TYPE-2.C3D";
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(file);
    let clean = c3d_result("units-clean", &std::fs::read(&path).unwrap()).unwrap();
    let units = |u: &[&str; 6]| -> (Vec<u8>, Vec<u8>) {
        let len = u.iter().map(|s| s.len()).max().unwrap();
        let mut data = Vec::new();
        for s in u {
            data.extend_from_slice(format!("{s:len$}").as_bytes());
        }
        (vec![len as u8, 6], data)
    };
    for (spelling, factor) in [
        ("N-m", 1e3),
        ("Newton-meter", 1e3),
        ("N.mm", 1.0),
        ("Nmm", 1.0),
    ] {
        let (dims, data) = units(&["N", "N", "N", spelling, spelling, spelling]);
        let b = c3d_with_parameter(file, "ANALOG", "UNITS", -1, &dims, &data);
        let read = c3d_result("units-moment", &b).unwrap_or_else(|e| panic!("{spelling}: {e}"));
        for (m, c) in read.plates[0]
            .moment_nm
            .iter()
            .zip(&clean.plates[0].moment_nm)
            .step_by(97)
        {
            for k in 0..3 {
                assert!(
                    (m[k] - c[k] * factor).abs() <= 1e-9 * (1.0 + c[k].abs() * factor),
                    "{spelling}: {m:?} {c:?}"
                );
            }
        }
    }
    for bad in ["V", "lbf-in", "furlong"] {
        let (dims, data) = units(&["N", "N", "N", bad, bad, bad]);
        let b = c3d_with_parameter(file, "ANALOG", "UNITS", -1, &dims, &data);
        let e = c3d_result("units-bad", &b).err().expect(bad).to_string();
        assert!(e.contains("ANALOG:UNITS") && e.contains(bad), "{e}");
    }
    let b = c3d_with_parameter(file, "POINT", "UNITS", -1, &[2], b"in");
    let inches = c3d_result("units-in", &b).unwrap();
    let (mi, mc) = (inches.markers.unwrap(), clean.markers.unwrap());
    let pairs: Vec<_> = mi
        .positions_m
        .iter()
        .flatten()
        .zip(mc.positions_m.iter().flatten())
        .filter_map(|(a, c)| Some(((*a)?, (*c)?)))
        .collect();
    assert!(!pairs.is_empty());
    for (a, c) in pairs {
        assert!((a[0] - c[0] * 25.4).abs() < 1e-9, "{a:?} {c:?}");
    }
    let b = c3d_with_parameter(file, "POINT", "UNITS", -1, &[7], b"furlong");
    let e = c3d_result("units-furlong", &b).err().unwrap().to_string();
    assert!(e.contains("POINT:UNITS") && e.contains("furlong"), "{e}");
}
