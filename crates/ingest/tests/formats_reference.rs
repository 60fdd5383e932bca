//! The other labs' formats on the real files in `tests/data/formats/` (see its README): what is
//! read, with counts, rates and a few values checked by hand against the files. Values are
//! compared after the turn to legspring's Z-up lab: a Y-up file's (x, y, z) is (x, −z, y).
// Tests print their measurements to stderr (the terminal rule is for the binary's log).
#![allow(clippy::disallowed_macros)]

use ingest::formats::{read_recording, ReadOptions, Recording};
use ingest::{IngestSettings, TrialFiles};
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/formats")
        .join(name)
}

fn read(files: &TrialFiles) -> Recording {
    let settings = IngestSettings::default();
    read_recording(files, &ReadOptions::analysis(&settings))
        .unwrap_or_else(|e| panic!("{files:?}: {e}"))
}

/// Equal to 1e-9 (values are decimals in the file, divided by 1000 for mm).
fn close(a: [f64; 3], b: [f64; 3]) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9)
}

#[test]
fn nexus_csv_devices_and_trajectories() {
    let p = data("nexus_abridged.csv");
    assert!(ingest::formats::registry::is_main_file(&p));
    let rec = read(&TrialFiles::discover(&p).unwrap());
    // Two AMTI plates of three devices each (Force / Moment / CoP) at 300 Hz, 2 frames × 3
    // sub-frames; the EMG device is not a plate.
    assert_eq!(rec.plates.len(), 2);
    assert_eq!(
        rec.plates[0].name,
        "Imported AMTI OR6 Series Force Plate #1"
    );
    for pl in &rec.plates {
        assert_eq!((pl.rate_hz, pl.samples()), (300.0, 6));
        assert!(pl.force_n.iter().all(|f| *f == [0.0; 3]));
    }
    let m = rec.points.expect("trajectories");
    assert_eq!(m.rate_hz, 100.0);
    assert_eq!(m.names, ["HV", "CM_E", "CL_E", "ELAST_DP"]);
    assert_eq!(m.frames(), 2);
    // Frame 2 of Angelica:HV is (209.475, 1219.82, 1780.88) mm; CM_E is empty throughout.
    assert!(close(
        m.positions_m[0][1].unwrap(),
        [0.209475, 1.21982, 1.78088]
    ));
    assert!(m.positions_m[1].iter().all(Option::is_none));
    assert!(rec.warnings.is_empty(), "{:?}", rec.warnings);
}

#[test]
fn opensim_trc_and_mot_in_the_old_simm_header() {
    // The two files have different stems, so they are paired as a manifest would pair them.
    let rec = read(&TrialFiles::Paired {
        markers: Some(data("motion_capture_run.trc")),
        force: data("grf_run.mot"),
    });
    assert_eq!(rec.plates.len(), 2, "R_ and L_ columns");
    assert_eq!(rec.plates[0].name, "R");
    assert_eq!(rec.plates[0].samples(), 246);
    assert!((rec.plates[0].rate_hz - 300.0).abs() < 1e-3);
    // Row t = 0.07666667 s (sample 24): R force (-32.43262292, 574.80309465, -19.88385939) N
    // at CoP (0.29466587, 0, -0.21918674) m, Y up in the file.
    let pl = &rec.plates[0];
    assert!(close(
        pl.force_n[23],
        [-32.43262292, 19.88385939, 574.80309465]
    ));
    let cop = pl.geometry.point_to_lab(
        pl.geometry
            .cop_plate(pl.force_n[23], pl.moment_nm[23], 20.0)
            .unwrap(),
    );
    assert!(close(cop, [0.29466587, 0.21918674, 0.0]), "{cop:?}");
    assert!(rec.warnings.iter().any(|w| w.contains("Y is up")));
    let m = rec.points.expect("markers");
    assert_eq!((m.names.len(), m.frames(), m.rate_hz), (78, 123, 150.0));
    assert_eq!(m.names[0], "RACR");
    // Frame 1 of RACR: (-29.96947, 1430.34631, -94.01600) mm.
    assert!(close(
        m.positions_m[0][0].unwrap(),
        [-0.02996947, 0.094016, 1.43034631]
    ));
    assert_eq!(rec.point_unit, "mm");
}

#[test]
fn motion_analysis_trc_and_forces_pair_by_stem() {
    let trc = data("walk1.trc");
    let files = TrialFiles::discover(&trc).unwrap();
    assert_eq!(
        files,
        TrialFiles::Paired {
            markers: Some(trc.clone()),
            force: data("walk1.forces")
        }
    );
    // The .forces file has a TRC of its stem beside it, so only the TRC is a trial's main file.
    assert!(ingest::formats::registry::is_main_file(&trc));
    assert!(!ingest::formats::registry::is_main_file(&data(
        "walk1.forces"
    )));
    let rec = read(&files);
    assert_eq!(rec.plates.len(), 7);
    assert!(rec
        .plates
        .iter()
        .all(|p| p.rate_hz == 450.0 && p.samples() == 1092));
    // Sample 641, plate 3: F = (-117.77, 836.15, -17.31) N at (1596.71, 0, -301.94) mm.
    let pl = &rec.plates[2];
    assert!(close(pl.force_n[640], [-117.77, 17.31, 836.15]));
    let cop = pl.geometry.point_to_lab(
        pl.geometry
            .cop_plate(pl.force_n[640], pl.moment_nm[640], 20.0)
            .unwrap(),
    );
    assert!(close(cop, [1.59671, 0.30194, 0.0]), "{cop:?}");
    // Its free moment, -3876.62 N·mm about the vertical.
    let centre = pl.geometry.centre_m();
    let arm = [cop[0] - centre[0], cop[1] - centre[1]];
    let f = pl.force_n[640];
    let mz = pl.moment_nm[640][2] - (arm[0] * f[1] - arm[1] * f[0]);
    assert!((mz + 3.87662).abs() < 1e-9, "{mz}");
    let m = rec.points.expect("markers");
    assert_eq!((m.names.len(), m.frames(), m.rate_hz), (28, 364, 150.0));
    assert_eq!(m.names[0], "R.ASIS");
    assert!(close(
        m.positions_m[0][0].unwrap(),
        [-0.14801762, 0.47970297, 1.03982568]
    ));
}

#[test]
fn the_force_only_jump_texts_are_read_and_calibrated() {
    // BMClab's `Time[s]  GRF[N]` at 450 Hz, and a column of forces at 600 Hz (rate from the
    // setting). A folder search takes them as a direct path does (one registry decides both).
    let p = data("jump1.txt");
    assert!(ingest::formats::registry::is_main_file(&p));
    let settings = IngestSettings::default();
    let read = |p: &std::path::Path, settings: &IngestSettings| {
        read_recording(
            &TrialFiles::discover(p).unwrap(),
            &ReadOptions::analysis(settings),
        )
    };
    let rec = read(&p, &settings).unwrap();
    assert_eq!(rec.plates.len(), 1);
    assert!((rec.plates[0].rate_hz - 450.0).abs() < 1e-9);
    assert_eq!(rec.plates[0].samples(), 4500);
    let g = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bmc/GRFZjump.txt");
    let e = read(&g, &settings).unwrap_err().to_string();
    assert!(
        e.contains("GRFZjump.txt") && e.contains("ingest.force_rate_hz"),
        "{e}"
    );
    let at_600 = IngestSettings {
        force_rate_hz: Some(600.0),
        ..IngestSettings::default()
    };
    let rec = read(&g, &at_600).unwrap();
    assert_eq!(
        (rec.plates[0].rate_hz, rec.plates[0].samples()),
        (600.0, 1200)
    );
    // 2 s with 0.15 s of standing before the countermovement: too short a quiet window for the
    // default (1 s), so the calibration asks for the mass.
    let e = ingest::trial::calibrate(
        rec.clone(),
        &base::Valid::new(at_600.clone()).unwrap(),
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("GRFZjump.txt") && e.contains("ingest.body_mass_kg"),
        "{e}"
    );
    // With a 0.1 s quiet window the standing is the body weight, and the jump's two heights
    // agree to what 0.1 s of standing allows. Measured: 622.6 N; 24.2 cm from the take-off
    // velocity, 21.9 cm from the 0.42 s flight (a body weight 1 % low adds about 10 % to the
    // first, through the impulse).
    let short_quiet = IngestSettings {
        quiet: ingest::settings::QuietSettings {
            min_s: 0.1,
            seed_s: 0.1,
            step_s: 0.02,
            tail_s: 0.02,
            ..Default::default()
        },
        ..at_600
    };
    let trial =
        ingest::trial::calibrate(rec, &base::Valid::new(short_quiet).unwrap(), None).unwrap();
    let j = ingest::first_jump(&trial).unwrap();
    eprintln!("GRFZjump: BW {:.1} N, jump {j:?}", trial.body_weight_n);
    assert!(
        (trial.body_weight_n - 625.0).abs() < 10.0,
        "{}",
        trial.body_weight_n
    );
    let (hv, ht) = (j.height_from_velocity_m, j.height_from_flight_time_m);
    assert!(
        (hv - ht).abs() < 0.15 * ht && (ht - 0.22).abs() < 0.01,
        "{hv} vs {ht}"
    );
}
