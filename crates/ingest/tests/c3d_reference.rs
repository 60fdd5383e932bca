//! C3D force platforms against ezc3d 1.7.2's outputs and Kistler BioWare's export
//! (`tests/data/`, see its README for sources and licences).
//!
//! Conventions converted before comparing (ezc3d, see tests/data/README.md): forces are in
//! the lab frame as the force on the plate; ezc3d's CoP is surface-corrected like ours. Where a
//! file stores the origin's z pointing out of the surface, ezc3d and legspring both negate the
//! whole origin vector (for TYPE-3 plates, a and b with it); ezc3d then keeps the sensor's z
//! negative in plate coordinates even on a plate whose corners give a z-up frame, which puts
//! the sensor above the surface: the comparison emulates that one placement
//! (`ezc3d_sensor_z`). Which CoP is right is settled by physics, not by ezc3d, in
//! `kistler_cops_lie_under_the_feet_on_two_plates`.
// Tests print their measurements to stderr (the terminal rule is for the binary's log).
#![allow(clippy::disallowed_macros)]

use ingest::formats::c3d::{read_c3d, C3dOptions};
use std::path::{Path, PathBuf};

fn reference(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

struct Table {
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
}

fn read_csv(rel: &str) -> Table {
    use std::io::Read;
    let mut text = String::new();
    flate2::read::GzDecoder::new(std::fs::File::open(reference(rel)).unwrap())
        .read_to_string(&mut text)
        .unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    Table { header, rows }
}

impl Table {
    fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("{name}"))
    }
}

/// Largest |ours − ezc3d| per quantity for each plate: (force N, CoP and moment in the file's
/// point unit: mm and N·mm, or m and N·m where `per_m` is 1).
fn compare(c3d: &str, csv: &str, ezc3d_sensor_z: &[bool], per_m: f64) -> Vec<(f64, f64, f64)> {
    let t = read_c3d(&reference(c3d), C3dOptions::default()).unwrap();
    let r = read_csv(csv);
    let mut out = Vec::new();
    for (p, plate) in t.plates.iter().enumerate() {
        // ezc3d keeps the origin's z negative in plate coordinates whatever the corners say; on a
        // plate whose corners give a z-up frame (the biomdp Kistler files) that puts its sensor
        // above the surface, where ours is below. Emulate it for the comparison.
        let mut ge = plate.geometry.clone();
        if ezc3d_sensor_z[p] && ge.z_up() {
            ge.origin_m[2] = -ge.origin_m[2];
        }
        let g = &ge;
        let (mut worst_f, mut worst_cop, mut worst_m) = (0.0f64, 0.0f64, 0.0f64);
        let n = r.rows.len().min(plate.samples());
        assert!(
            n + 1 >= r.rows.len() && n > 0,
            "{c3d}: {} samples vs {} rows",
            plate.samples(),
            r.rows.len()
        );
        for s in 0..n {
            let row = &r.rows[s];
            let f = g.to_lab(plate.force_n[s]);
            for (k, axis) in ["Fx", "Fy", "Fz"].iter().enumerate() {
                let e = row[r.col(&format!("fp{}_{axis}", p + 1))];
                worst_f = worst_f.max((f[k] - e).abs());
            }
            let (fp, m) = (plate.force_n[s], plate.moment_nm[s]);
            // ezc3d's moment: about the surface centre, in lab axes: R·(M + O × F), O the sensor
            // origin relative to the surface centre (plate frame).
            let o = g.origin_m;
            let ms = [
                m[0] + o[1] * fp[2] - o[2] * fp[1],
                m[1] + o[2] * fp[0] - o[0] * fp[2],
                m[2] + o[0] * fp[1] - o[1] * fp[0],
            ];
            let ml = g.to_lab(ms);
            for (k, axis) in ["Mx", "My", "Mz"].iter().enumerate() {
                let e = row[r.col(&format!("fp{}_{axis}", p + 1))];
                worst_m = worst_m.max((ml[k] * per_m - e).abs());
            }
            if let Some(local) = g.cop_plate(fp, m, 50.0) {
                let cop = g.point_to_lab(local);
                for (k, axis) in ["CoPx", "CoPy"].iter().enumerate() {
                    let e = row[r.col(&format!("fp{}_{axis}", p + 1))];
                    worst_cop = worst_cop.max((cop[k] * per_m - e).abs());
                }
            }
        }
        out.push((worst_f, worst_cop, worst_m));
    }
    out
}

#[test]
fn type2_type3_type4_plates_match_ezc3d() {
    for (c3d, csv, flips, per_m) in [
        (
            "c3d-org/TYPE-2.C3D",
            "ezc3d-outputs/TYPE-2_ezc3d_platforms.csv.gz",
            vec![false],
            1000.0,
        ),
        (
            "c3d-org/TYPE-4.C3D",
            "ezc3d-outputs/TYPE-4_ezc3d_platforms.csv.gz",
            vec![false],
            1000.0,
        ),
        (
            "c3d-org/TYPE-3.c3d",
            "ezc3d-outputs/TYPE-3_ezc3d_platforms.csv.gz",
            vec![false, false, false, false],
            1000.0,
        ),
        (
            "c3d-org/Capture0002.c3d",
            "ezc3d-outputs/Capture0002_ezc3d_platforms.csv.gz",
            vec![true, true],
            1000.0,
        ),
        (
            "biomdp/kistler_CMJ_1plate.c3d",
            "ezc3d-outputs/kistler_CMJ_1plate_ezc3d_platforms.csv.gz",
            vec![true],
            1000.0,
        ),
        (
            "biomdp/kistler_COP.c3d",
            "ezc3d-outputs/kistler_COP_ezc3d_platforms.csv.gz",
            vec![true],
            1000.0,
        ),
        // Parameters at block 11 and data at block 20 (c3dio refuses it; read directly).
        (
            "c3d-org-quirks/TESTBPI.c3d",
            "ezc3d-outputs/TESTBPI_ezc3d_platforms.csv.gz",
            vec![false, false],
            1000.0,
        ),
        // Peak Performance's early TYPE-3 plate, POINT:UNITS `mete` (metres, truncated).
        (
            "c3d-org-quirks/FP1.C3D",
            "ezc3d-outputs/FP1_ezc3d_platforms.csv.gz",
            vec![false],
            1.0,
        ),
    ] {
        let res = compare(c3d, csv, &flips, per_m);
        eprintln!("{c3d}: max |ours − ezc3d| per plate (force N, CoP mm, moment N·mm): {res:?}");
        // ezc3d's CSV has 6 decimals: agreement to rounding means < 1e-6 (+ float32 noise).
        for (p, (f, cop, m)) in res.iter().enumerate() {
            assert!(
                *f < 1e-5 && *cop < 1e-4 && *m < 1e-3,
                "{c3d} plate {}: {res:?}",
                p + 1
            );
        }
    }
}

#[test]
fn kistler_forces_match_bioware_within_1_newton() {
    // The plate of the C3D file, in the lab.
    let t = read_c3d(
        &reference("biomdp/kistler_CMJ_1plate.c3d"),
        C3dOptions::default(),
    )
    .unwrap();
    let p = &t.plates[0];
    // BioWare's own export, read as a format of the registry (by its content).
    let txt = reference("biomdp/kistler_CMJ_1plate.txt");
    let files = ingest::TrialFiles::discover(&txt).unwrap();
    assert_eq!(files.format(), ingest::formats::registry::FormatId::BioWare);
    let settings = base::Valid::<ingest::IngestSettings>::default();
    let rec =
        ingest::formats::read_recording(&files, &ingest::formats::ReadOptions::analysis(&settings))
            .unwrap();
    let bio = &rec.plates[0];
    assert_eq!(bio.samples(), 8000);
    assert_eq!(bio.rate_hz, 1000.0);
    assert_eq!(p.samples(), 8000);
    let mut worst = [0.0f64; 3];
    for s in 0..p.samples() {
        let f = p.geometry.to_lab(p.force_n[s]);
        let b = bio.geometry.to_lab(bio.force_n[s]);
        for k in 0..3 {
            worst[k] = worst[k].max((f[k] - b[k]).abs());
        }
    }
    eprintln!("max |ours − BioWare| Fx, Fy, Fz: {worst:?} N");
    assert!(worst.iter().all(|w| *w < 1.0), "{worst:?}");
}

#[test]
fn a_text_file_named_c3d_and_an_empty_file_are_refused() {
    let d = std::env::temp_dir().join(format!("legspring-c3d-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let fake = d.join("fake.c3d");
    std::fs::write(&fake, "NO_OF_FRAMES\t3\n").unwrap();
    let e = read_c3d(&fake, C3dOptions::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("fake.c3d") && e.contains("C3D"), "{e}");
    std::fs::write(&fake, "").unwrap();
    assert!(read_c3d(&fake, C3dOptions::default())
        .err()
        .unwrap()
        .to_string()
        .contains("empty"));
    // A truncated real file: header and parameters intact, data cut off.
    let bytes = std::fs::read(reference("c3d-org/TYPE-2.C3D")).unwrap();
    std::fs::write(&fake, &bytes[..bytes.len() / 3]).unwrap();
    let r = read_c3d(&fake, C3dOptions::default());
    let e = r.err().expect("a truncated C3D is refused").to_string();
    assert!(e.contains("truncated") && e.contains("fake.c3d"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn unknown_plate_type_is_named() {
    // Patch FORCE_PLATFORM:TYPE of TYPE-2.C3D from 2 to 7.
    let mut bytes = std::fs::read(reference("c3d-org/TYPE-2.C3D")).unwrap();
    let start = (bytes[0] as usize - 1) * 512;
    let pat = b"TYPE";
    let pos = (start..bytes.len() - 12)
        .find(|&i| &bytes[i..i + 4] == pat && bytes[i - 2] == 4)
        .expect("TYPE parameter");
    // name, 2-byte offset, type byte (2 = int16), ndims, dims..., data
    let p = pos + 4 + 2;
    assert_eq!(bytes[p], 2);
    let ndims = bytes[p + 1] as usize;
    let data = p + 2 + ndims;
    bytes[data] = 7;
    let d = std::env::temp_dir().join(format!("legspring-c3d-type-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let f = d.join("type7.c3d");
    std::fs::write(&f, &bytes).unwrap();
    let e = read_c3d(&f, C3dOptions::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("FORCE_PLATFORM:TYPE") && e.contains('7'), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

/// What each quirky c3d.org file holds, as ezc3d 1.7.2 reads it (values below were printed by
/// ezc3d's Python bindings from the same files): points, frames, plates, plate samples and rate,
/// and one value of point 1. Except type1.C3D: ezc3d reads no analog frames there (no
/// ANALOG:RATE) and so strides its frames 6 words short, misreading every point after frame 1;
/// its values below were read by hand (header: 28 float points + 6 analog words per frame,
/// data from block 8).
#[test]
fn quirky_c3d_files_are_read() {
    struct Expect {
        file: &'static str,
        points: usize,
        frames: usize,
        rate_hz: f64,
        plates: usize,
        plate_samples: usize,
        plate_rate_hz: f64,
        /// Point 1 at a frame (0-based), m.
        point0_m: Option<(usize, [f64; 3])>,
        warning: Option<&'static str>,
    }
    let expected = [
        Expect {
            file: "TESTBPI.c3d",
            points: 26,
            frames: 450,
            rate_hz: 50.0,
            plates: 2,
            plate_samples: 1800,
            plate_rate_hz: 200.0,
            point0_m: Some((10, [0.25083334, 0.22583334, 0.03616667])),
            warning: None,
        },
        Expect {
            file: "FP1.C3D",
            points: 8,
            frames: 480,
            rate_hz: 60.0,
            plates: 1,
            plate_samples: 4800,
            plate_rate_hz: 600.0,
            point0_m: Some((10, [0.72205997, 0.56123716, 0.81076199])),
            warning: None,
        },
        Expect {
            file: "basketball.c3d",
            points: 22,
            frames: 34,
            rate_hz: 25.0,
            plates: 0,
            plate_samples: 0,
            plate_rate_hz: 0.0,
            point0_m: None,
            warning: Some("POINT:UNITS"),
        },
        Expect {
            file: "type1.C3D",
            points: 28,
            frames: 296,
            rate_hz: 100.0,
            plates: 1,
            plate_samples: 296,
            plate_rate_hz: 100.0,
            point0_m: Some((11, [-1.05147046, 0.93023975, 0.33026791])),
            warning: Some("ANALOG:RATE"),
        },
        Expect {
            file: "Dance1.c3d",
            points: 40,
            frames: 498,
            rate_hz: 65.03642,
            plates: 0,
            plate_samples: 0,
            plate_rate_hz: 0.0,
            point0_m: Some((10, [1.72551392, -0.38731561, -0.26763696])),
            warning: None,
        },
        Expect {
            file: "Walk1.c3d",
            points: 49,
            frames: 151,
            rate_hz: 60.0,
            plates: 2,
            plate_samples: 2416,
            plate_rate_hz: 960.0,
            point0_m: Some((10, [-0.66968427, 0.22296526, 1.79440125])),
            warning: Some("more than once"),
        },
    ];
    for e in expected {
        let path = reference(&format!("c3d-org-quirks/{}", e.file));
        let t = read_c3d(&path, C3dOptions::default())
            .unwrap_or_else(|err| panic!("{}: {err}", e.file));
        let m = t
            .markers
            .as_ref()
            .unwrap_or_else(|| panic!("{}: no points", e.file));
        eprintln!(
            "{}: {} points × {} frames at {} Hz, plates {:?}, {} analog channels, warnings {:?}",
            e.file,
            m.names.len(),
            m.frames(),
            m.rate_hz,
            t.plates
                .iter()
                .map(|p| (p.kind.clone(), p.samples(), p.rate_hz))
                .collect::<Vec<_>>(),
            t.analog.len(),
            t.warnings
        );
        assert_eq!(
            (m.names.len(), m.frames()),
            (e.points, e.frames),
            "{}",
            e.file
        );
        assert!(
            (m.rate_hz - e.rate_hz).abs() < 1e-3,
            "{}: {} Hz",
            e.file,
            m.rate_hz
        );
        assert_eq!(t.plates.len(), e.plates, "{}", e.file);
        for p in &t.plates {
            assert_eq!(p.samples(), e.plate_samples, "{}", e.file);
            assert!(
                (p.rate_hz - e.plate_rate_hz).abs() < 1e-6,
                "{}: {} Hz",
                e.file,
                p.rate_hz
            );
        }
        // Stored as float32 or scaled int16: 1e-6 m (a thousandth of a millimetre).
        match e.point0_m {
            Some((frame, want)) => {
                let got = m.positions_m[0][frame].unwrap_or_else(|| panic!("{}: gap", e.file));
                for k in 0..3 {
                    assert!(
                        (got[k] - want[k]).abs() < 1e-6,
                        "{}: {got:?} vs {want:?}",
                        e.file
                    );
                }
            }
            None => assert!(m.positions_m[0][10].is_none(), "{}", e.file),
        }
        if let Some(w) = e.warning {
            assert!(
                t.warnings.iter().any(|x| x.contains(w)),
                "{}: {:?}",
                e.file,
                t.warnings
            );
        }
    }
    // SIMI's basketball file: every residual is −1, so every point is a gap.
    let t = read_c3d(
        &reference("c3d-org-quirks/basketball.c3d"),
        C3dOptions::default(),
    )
    .unwrap();
    let m = t.markers.unwrap();
    assert!(m
        .positions_m
        .iter()
        .all(|tr| tr.iter().all(|p| p.is_none())));
    // BTS's TYPE-1 plate: force and CoP given directly. Frame 92 (index 91), read by hand:
    // Fx1 Fy1 Fz1 = 117.1875, 31.12793, −731.2539 N; Px1 Py1 = 104.9631, −33.55374 mm
    // (ANALOG:SCALE 1, OFFSET 0, ORIGIN 0, ZERO 1–1 on an all-zero first sample).
    let t = read_c3d(
        &reference("c3d-org-quirks/type1.C3D"),
        C3dOptions::default(),
    )
    .unwrap();
    let p = &t.plates[0];
    assert!(p.kind.contains("TYPE-1"));
    let f = p.force_n[91];
    for (got, want) in f.iter().zip([117.1875, 31.12793, -731.2539]) {
        assert!((got - want).abs() < 1e-3, "{f:?}");
    }
    let cop = p.geometry.cop_plate(f, p.moment_nm[91], 20.0).unwrap();
    assert!(
        (cop[0] - 0.1049631).abs() < 1e-6 && (cop[1] + 0.03355374).abs() < 1e-6,
        "{cop:?}"
    );
    // Motion Analysis's Walk1: 8 events (EVENT:TIMES, seconds in row 2), in time order; and 11
    // labels stored twice, kept apart.
    let t = read_c3d(
        &reference("c3d-org-quirks/Walk1.c3d"),
        C3dOptions::default(),
    )
    .unwrap();
    let times: Vec<f64> = t.events.iter().map(|e| e.time_s).collect();
    assert_eq!(times.len(), 8, "{times:?}");
    assert!(
        (times[0] - 0.56666666).abs() < 1e-6 && (times[7] - 2.4666667).abs() < 1e-6,
        "{times:?}"
    );
    assert!(times.windows(2).all(|w| w[0] <= w[1]));
    let names = &t.markers.as_ref().unwrap().names;
    assert!(names.iter().any(|n| n == "LKNE#2"), "{names:?}");
    let mut unique = names.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), names.len());
}

/// The real countermovement jump (Kistler 9287CA, 1 kHz, raw 8 channels): its height from the
/// take-off velocity (impulse from quiet standing) and from the flight time agree, and the
/// take-off velocity agrees with the one from Kistler BioWare's own Fz export of the recording.
#[test]
fn the_real_countermovement_jump_has_one_height_both_ways() {
    let files = ingest::TrialFiles::C3d(reference("biomdp/kistler_CMJ_1plate.c3d"));
    let settings = base::Valid::<ingest::IngestSettings>::default();
    let trial = ingest::load(&files, &ingest::LoadOptions::new(&settings)).unwrap();
    let j = ingest::first_jump(&trial).expect("a jump after quiet standing");
    eprintln!("{j:?}, body weight {} N", trial.body_weight_n);
    // BioWare's Fz (already summed and scaled by BioWare), with the same quiet window and the
    // same rule (trapezoid from rest to the last sample above 20 N, then the fall to zero).
    let t = read_bioware_fz(&reference("biomdp/kistler_CMJ_1plate.txt"));
    let q = trial.quiet.unwrap();
    let (a, b) = (
        (q.start_s * 1000.0).ceil() as usize,
        (q.end_s * 1000.0).ceil() as usize,
    );
    let bw = t[a..b].iter().sum::<f64>() / (b - a) as f64;
    let (m, g) = (bw / trial.gravity_m_s2, trial.gravity_m_s2);
    let off = (b..t.len()).find(|&i| t[i] < 20.0).unwrap();
    let mut v = 0.0;
    for i in b..off - 1 {
        v += 0.5 * (t[i] + t[i + 1]) / m * 1e-3 - g * 1e-3;
    }
    let tail = (t[off - 1] / (t[off - 1] - t[off])).min(4.0) * 1e-3;
    v += (0.5 * t[off - 1] / m - g) * tail;
    eprintln!("BioWare: body weight {bw} N, take-off velocity {v} m/s");
    assert!(
        (j.takeoff_velocity_m_s / v - 1.0).abs() < 2e-3,
        "{j:?} vs {v}"
    );
    assert!((0.1..0.6).contains(&j.height_from_velocity_m), "{j:?}");
    assert!(
        (j.height_from_velocity_m - j.height_from_flight_time_m).abs() < 0.02,
        "{j:?}"
    );
}

/// The Fz column of a Kistler BioWare export, N: the rows of four numbers (time, Fx, Fy, Fz).
fn read_bioware_fz(path: &Path) -> Vec<f64> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter_map(|l| {
            let v: Vec<f64> = l
                .split('\t')
                .map(|x| x.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .ok()?;
            (v.len() == 4).then_some(v[3])
        })
        .collect()
}

/// The last three c3d.org quirk files, against what ezc3d 1.7.2 reads from them: a file cut
/// short is described by `inspect` (as far as it goes, saying so) and refused by an analysis;
/// files with several analog samples per point frame give every plate sample.
#[test]
fn files_cut_short_are_described_and_refused_and_every_plate_sample_is_read() {
    use ingest::formats::Purpose;
    let kyowa = reference("c3d-org-quirks/kyowadengyo.c3d");
    let e = read_c3d(&kyowa, C3dOptions::default())
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("kyowadengyo.c3d") && e.contains("truncated"),
        "{e}"
    );
    let described = read_c3d(
        &kyowa,
        C3dOptions {
            purpose: Purpose::Description,
            ..C3dOptions::default()
        },
    )
    .unwrap();
    assert_eq!(
        described.markers.as_ref().unwrap().frames(),
        145,
        "ezc3d reads 145"
    );
    assert_eq!(described.plates.len(), 3);
    assert_eq!(described.plates[0].samples(), 145);
    assert!(
        described
            .warnings
            .iter()
            .any(|w| w.contains("cut short") && w.contains("152")),
        "{:?}",
        described.warnings
    );
    // `inspect` goes the same way through the registry.
    let inspection = ingest::describe::inspect(
        &ingest::TrialFiles::discover(&kyowa).unwrap(),
        &base::Valid::default(),
    )
    .unwrap();
    assert!(inspection
        .description
        .warnings
        .iter()
        .any(|w| w.contains("cut short")));
    for (file, samples, rate) in [
        ("MotionMonitorC3D.c3d", 5880, 980.0),
        ("FP2.C3D", 4800, 600.0),
    ] {
        let t = read_c3d(
            &reference(&format!("c3d-org-quirks/{file}")),
            C3dOptions::default(),
        )
        .unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(t.plates.len(), 1, "{file}");
        assert_eq!(t.plates[0].samples(), samples, "{file}");
        assert!(
            (t.plates[0].rate_hz - rate).abs() < 1e-6,
            "{file}: {}",
            t.plates[0].rate_hz
        );
    }
}

/// The Kistler orientation settled by physics, not by a reference reader: in biomdp's drop
/// jump (BioWare-written, az0 stored > 0 on z-up plates) the subject stands on plate 2, steps
/// off it and lands on the adjacent plate 1. The last CoP on plate 2 (above 200 N) lies on the
/// side facing plate 1 (the toes leave last), every CoP lies on its plate, and the landing CoP
/// on plate 1 is less than 0.8 m from it. Mirrored through each plate centre, as legspring read
/// these files before, the take-off CoP sat on the far side and the step measured 1.2 m.
#[test]
fn kistler_cops_lie_under_the_feet_on_two_plates() {
    let t = read_c3d(
        &reference("biomdp/kistler_DJ_2plates.c3d"),
        C3dOptions::default(),
    )
    .unwrap();
    assert_eq!(t.plates.len(), 2);
    let cop_lab = |p: &ingest::ForcePlate, s: usize| {
        p.geometry
            .cop_plate(p.force_n[s], p.moment_nm[s], 200.0)
            .map(|c| p.geometry.point_to_lab(c))
    };
    let span = |p: &ingest::ForcePlate, k: usize| {
        let v = p.geometry.corners_m.map(|c| c[k]);
        (
            v.iter().cloned().fold(f64::MAX, f64::min),
            v.iter().cloned().fold(f64::MIN, f64::max),
        )
    };
    let on = |p: &ingest::ForcePlate, c: [f64; 3]| {
        let ((x0, x1), (y0, y1)) = (span(p, 0), span(p, 1));
        c[0] >= x0 && c[0] <= x1 && c[1] >= y0 && c[1] <= y1
    };
    let (box_plate, floor) = (&t.plates[1], &t.plates[0]);
    let n = box_plate.samples().min(floor.samples());
    let landing = (0..n)
        .find(|&s| cop_lab(floor, s).is_some())
        .expect("a landing on plate 1");
    let takeoff = (0..landing)
        .rev()
        .find(|&s| cop_lab(box_plate, s).is_some())
        .expect("standing on plate 2 before");
    let (a, b) = (
        cop_lab(box_plate, takeoff).unwrap(),
        cop_lab(floor, landing).unwrap(),
    );
    let step = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    let centre = |p: &ingest::ForcePlate| {
        let ((x0, x1), (y0, y1)) = (span(p, 0), span(p, 1));
        [(x0 + x1) / 2.0, (y0 + y1) / 2.0]
    };
    let dist = |p: [f64; 2], q: [f64; 2]| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
    let (fc, bc) = (centre(floor), centre(box_plate));
    let off_plate = (0..n)
        .filter(|&s| {
            cop_lab(floor, s).is_some_and(|c| !on(floor, c))
                || cop_lab(box_plate, s).is_some_and(|c| !on(box_plate, c))
        })
        .count();
    eprintln!(
        "kistler_DJ_2plates: take-off CoP {:?} m at {takeoff}, landing {:?} m at {landing}: a step of {step:.3} m; {off_plate} CoPs off their plate",
        [a[0], a[1]],
        [b[0], b[1]]
    );
    assert!(step < 0.8, "a step of {step:.3} m");
    assert!(
        dist([a[0], a[1]], fc) < dist(bc, fc),
        "the toes leave plate 2 on its far side"
    );
    assert_eq!(off_plate, 0);
}

/// The plate zero comes from the subject's flights, where every plate is unloaded: in biomdp's
/// real drop jump the box plate is unloaded from the step-off to the end and drifts there, so a
/// zero taken on that end left the summed force at −4.8 and −6.5 N in the two flights. Zeroed
/// on the flights, each flight's mean summed force (central half, where Fz < 50 N for at least
/// 0.1 s) is within 2 N of zero (the two flights then read +1.7 and −0.4 N).
#[test]
fn the_drop_jump_plates_are_zeroed_in_the_flights() {
    let files = ingest::TrialFiles::C3d(reference("biomdp/kistler_DJ_2plates.c3d"));
    let settings = base::Valid::<ingest::IngestSettings>::default();
    let trial = ingest::load(&files, &ingest::LoadOptions::new(&settings)).unwrap();
    let fz: Vec<f64> = trial.force_n.iter().map(|f| f[2]).collect();
    let min_len = (0.1 * trial.rate_hz) as usize;
    let mut flights = Vec::new();
    let mut start = None;
    for (i, &f) in fz.iter().enumerate() {
        match (f < 50.0, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                if i - s >= min_len && s > 0 {
                    flights.push((s, i));
                }
                start = None;
            }
            _ => {}
        }
    }
    assert_eq!(flights.len(), 2, "the drop and the jump: {flights:?}");
    let means: Vec<f64> = flights
        .iter()
        .map(|&(a, b)| {
            let (c0, c1) = (a + (b - a) / 4, b - (b - a) / 4);
            fz[c0..c1].iter().sum::<f64>() / (c1 - c0) as f64
        })
        .collect();
    eprintln!(
        "flights {flights:?} read {means:?} N; body weight {:.1} N",
        trial.body_weight_n
    );
    assert!(
        means.iter().all(|m| m.abs() < 2.0),
        "flights {flights:?} read {means:?} N after zeroing"
    );
}
