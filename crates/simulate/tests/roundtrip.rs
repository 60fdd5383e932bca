//! Simulated trials read back through ingest: calibration recovers the truth.
// Tests print their measurements to stderr (the terminal rule is for the binary's log).
#![allow(clippy::disallowed_macros)]

use simulate::synth::{simulate, ProfileKind, Realism, Strategy, TrialSpec};
use simulate::write::{write_trial, Compression};

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("legspring-sim-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn spec(freq: f64, contact: f64, strategy: Strategy, realism: Realism) -> TrialSpec {
    TrialSpec {
        frequency_hz: freq,
        contact_time_s: contact,
        strategy,
        seconds: 16.0,
        quiet_s: 4.0,
        realism,
        ..TrialSpec::default()
    }
}

#[test]
fn ingest_recovers_body_weight_l_init_and_com() {
    let cases = [
        (
            spec(
                1.2,
                0.40,
                Strategy::Bounce,
                Realism {
                    plate_offset_n: 15.0,
                    short_gaps: 3,
                    ..Realism::default()
                },
            ),
            Compression::None,
        ),
        (
            spec(1.2, 0.40, Strategy::DoublePeak, Realism::default()),
            Compression::Gzip,
        ),
        (
            spec(
                3.6,
                0.18,
                Strategy::Bounce,
                Realism {
                    marker_rate_hz: 200.0,
                    hum_n: 3.0,
                    ..Realism::default()
                },
            ),
            Compression::None,
        ),
    ];
    let dir = tmp("roundtrip");
    for (i, (s, c)) in cases.iter().enumerate() {
        let syn = simulate(s).unwrap();
        let w = write_trial(&syn, &dir, &format!("t{i}"), *c).unwrap();
        let files = ingest::TrialFiles::discover(&w.markers).unwrap();
        let trial = ingest::load(
            &files,
            // The marker CoM: what is checked here is the reading and the segment model (the
            // force-integrated CoM has its own tests against the truth in estimate).
            &ingest::LoadOptions {
                mass_kg: Some(s.mass_kg),
                ..ingest::LoadOptions::new(
                    &base::Valid::new(ingest::IngestSettings {
                        com: ingest::ComSource::Markers,
                        ..Default::default()
                    })
                    .unwrap(),
                )
            },
        )
        .unwrap();
        let bw = syn.truth.body_weight_n;
        let err_bw = (trial.body_weight_n - bw).abs() / bw;
        assert!(
            err_bw < 0.005,
            "case {i}: body weight {} vs {bw}",
            trial.body_weight_n
        );
        let k = trial.kinematics.as_ref().unwrap();
        let err_l = (k.l_init_m - syn.truth.l_init_m).abs();
        assert!(err_l < 1e-3, "case {i}: l_init off by {err_l} m");
        // CoM within the marker noise (0.5 mm per coordinate on each marker).
        let mut worst: f64 = 0.0;
        for (j, c) in k.com_m.iter().enumerate() {
            let c = c.unwrap();
            worst = worst.max((c[2] - syn.com_m[j][2]).abs());
        }
        let limit = if s.realism.marker_rate_hz < 1000.0 {
            2e-3
        } else {
            1e-3
        };
        assert!(worst < limit, "case {i}: CoM error {worst} m");
        assert!(
            trial.warnings.iter().all(|w| !w.contains("metadata mass")),
            "{:?}",
            trial.warnings
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn same_seed_gives_byte_identical_files() {
    let s = TrialSpec {
        seconds: 10.0,
        quiet_s: 3.0,
        profile: ProfileKind::Bell,
        ..TrialSpec::default()
    };
    let a = simulate(&s).unwrap();
    let b = simulate(&s).unwrap();
    assert_eq!(
        simulate::write::marker_tsv(&a),
        simulate::write::marker_tsv(&b)
    );
    assert_eq!(
        simulate::write::force_tsv(&a),
        simulate::write::force_tsv(&b)
    );
    assert_eq!(
        simulate::write::truth_csv(&a),
        simulate::write::truth_csv(&b)
    );
    let c = simulate(&TrialSpec { seed: 2, ..s }).unwrap();
    assert_ne!(
        simulate::write::force_tsv(&a),
        simulate::write::force_tsv(&c)
    );
}

#[test]
fn truth_secant_equals_model_parameters_for_a_linear_spring() {
    let s = TrialSpec {
        profile: ProfileKind::Slip,
        hop_variability: 0.0,
        seconds: 10.0,
        quiet_s: 3.0,
        realism: Realism::exact(),
        ..TrialSpec::default()
    };
    let syn = simulate(&s).unwrap();
    let st = &syn.truth.stances[1];
    for j in 10..90 {
        assert!(
            (st.secant_stiffness[j] - st.stiffness[j]).abs() / st.stiffness[j] < 1e-6,
            "sample {j}"
        );
        assert!((st.secant_rest_length[j] - st.rest_length[j]).abs() < 1e-6);
    }
}

#[test]
fn drifting_plate_needs_zeroing_that_follows_the_drift() {
    // 10 N offset plus 1 N/s drift: the constant offset (median over flights, ≈ mid-trial value)
    // over-corrects the quiet standing at the start; the interpolated baseline and the line
    // through the flights do not.
    let s = TrialSpec {
        frequency_hz: 3.6,
        contact_time_s: 0.18,
        seconds: 20.0,
        quiet_s: 4.0,
        realism: Realism {
            plate_offset_n: 10.0,
            drift_n_per_s: 1.0,
            ..Realism::default()
        },
        ..TrialSpec::default()
    };
    let syn = simulate(&s).unwrap();
    let dir = tmp("drift");
    let w = write_trial(&syn, &dir, "drift", Compression::None).unwrap();
    let files = ingest::TrialFiles::discover(&w.markers).unwrap();
    let bw = syn.truth.body_weight_n;
    let load = |zeroing| {
        ingest::load(
            &files,
            &ingest::LoadOptions::new(
                &base::Valid::new(ingest::IngestSettings {
                    zeroing,
                    ..Default::default()
                })
                .unwrap(),
            ),
        )
        .unwrap()
    };
    let constant = load(ingest::Zeroing::Constant);
    let e_c = (constant.body_weight_n - bw) / bw;
    // The drift is measured (1 N/s) and the constant zero says what to set instead.
    let says = |t: &ingest::Trial| {
        t.warnings
            .iter()
            .any(|w| w.contains("drifts") && w.contains("flight_line"))
    };
    assert!(says(&constant), "{:?}", constant.warnings);
    assert!(
        (constant.offset.drift_n_per_s - 1.0).abs() < 0.05,
        "{:?}",
        constant.offset
    );
    for zeroing in [
        ingest::Zeroing::FlightInterpolated,
        ingest::Zeroing::FlightLine,
    ] {
        let t = load(zeroing);
        let e = (t.body_weight_n - bw) / bw;
        eprintln!("{zeroing:?}: body weight error {e:+.5} (constant {e_c:+.5})");
        // Measured: constant −1.09 %, interpolated +0.029 %, the line +0.006 % (its
        // quiet-standing value is the line's, not the first flight's noisy mean).
        assert!(e.abs() < 0.005, "{zeroing:?}: body weight error {e}");
        assert!(e_c.abs() > e.abs(), "constant {e_c} vs {zeroing:?} {e}");
        assert!(
            (t.offset.drift_n_per_s - 1.0).abs() < 0.05,
            "{zeroing:?}: {:?}",
            t.offset
        );
        assert!(!says(&t), "{zeroing:?}: {:?}", t.warnings);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_trial_recorded_mid_hopping_is_calibrated_from_hop_cycles_or_a_given_mass() {
    // 4 s of quiet standing, hopping, standing from ≈11.5 s; the recording keeps 6.3–10.5 s
    // (it starts and ends mid-hopping), so no quiet-standing window exists.
    let s = spec(2.2, 0.25, Strategy::Bounce, Realism::default());
    let syn = simulate::synth::crop(&simulate(&s).unwrap(), 6.3, 10.5);
    let dir = tmp("midhop");
    let w = write_trial(&syn, &dir, "mid", Compression::None).unwrap();
    let files = ingest::TrialFiles::discover(&w.markers).unwrap();
    let settings = base::Valid::<ingest::IngestSettings>::default();
    let cycles = ingest::load(&files, &ingest::LoadOptions::new(&settings)).unwrap();
    assert!(cycles.quiet.is_none(), "{:?}", cycles.quiet);
    assert_eq!(
        cycles.body_weight_source,
        ingest::BodyWeightSource::HopCycles
    );
    // Whole cycles: mid-flight to mid-flight, where the vertical velocity is zero. Force noise
    // (2 N) and the threshold-based flight middles leave well under 0.2 %.
    let bw = syn.truth.body_weight_n;
    let err = (cycles.body_weight_n - bw) / bw;
    assert!(err.abs() < 0.002, "hop-cycle body weight off by {err}");
    // l_init from the touchdowns: the leg length there is the model's l_TD (within the 0.5 mm
    // marker noise and the 20 N CoP threshold's delay).
    let k = cycles.kinematics.as_ref().unwrap();
    assert_eq!(k.l_init_source, ingest::LInitSource::Touchdown);
    let err_l = k.l_init_m - syn.truth.l_td_m;
    assert!(err_l.abs() < 2e-3, "touchdown l_init off by {err_l} m");
    // A mass in the manifest comes first, then the setting; l_init from the setting.
    let with_mass = ingest::load(
        &files,
        &ingest::LoadOptions {
            mass_kg: Some(71.0),
            ..ingest::LoadOptions::new(
                &base::Valid::new(ingest::IngestSettings {
                    body_mass_kg: Some(90.0),
                    l_init_m: Some(1.01),
                    ..Default::default()
                })
                .unwrap(),
            )
        },
    )
    .unwrap();
    assert_eq!(
        with_mass.body_weight_source,
        ingest::BodyWeightSource::ManifestMass
    );
    assert!((with_mass.body_weight_n - 71.0 * settings.gravity_m_s2).abs() < 1e-9);
    let k = with_mass.kinematics.as_ref().unwrap();
    assert_eq!(
        (k.l_init_m, k.l_init_source),
        (1.01, ingest::LInitSource::Setting)
    );
    let from_setting = ingest::load(
        &files,
        &ingest::LoadOptions::new(
            &base::Valid::new(ingest::IngestSettings {
                body_mass_kg: Some(90.0),
                ..Default::default()
            })
            .unwrap(),
        ),
    )
    .unwrap();
    assert_eq!(
        from_setting.body_weight_source,
        ingest::BodyWeightSource::SettingMass
    );
    // The force-integrated CoM needs quiet standing: `combined` keeps the marker CoM and says
    // so; `force` is refused, naming the way out.
    let kept = ingest::load(
        &files,
        &ingest::LoadOptions::new(
            &base::Valid::new(ingest::IngestSettings {
                com: ingest::ComSource::Combined,
                ..Default::default()
            })
            .unwrap(),
        ),
    )
    .unwrap();
    assert_eq!(
        kept.kinematics.as_ref().unwrap().com_source,
        ingest::ComSource::Markers
    );
    assert!(
        kept.warnings
            .iter()
            .any(|w| w.contains("no quiet standing") && w.contains("marker CoM")),
        "{:?}",
        kept.warnings
    );
    let e = ingest::load(
        &files,
        &ingest::LoadOptions::new(
            &base::Valid::new(ingest::IngestSettings {
                com: ingest::ComSource::Force,
                ..Default::default()
            })
            .unwrap(),
        ),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("quiet standing") && e.contains("markers"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// One foot on each of two plates, written as QTM (`_f_1`, `_f_2`) and as C3D (two TYPE-2
/// plates): both read back as the same two plates, each foot's half of the load on its own
/// plate, summed to the same body weight; the other formats refuse such a trial by name.
#[test]
fn two_plates_round_trip_through_qtm_and_c3d() {
    let s = TrialSpec {
        seconds: 10.0,
        quiet_s: 3.0,
        realism: Realism {
            plates: simulate::synth::PlateLayout::OneFootEach,
            plate_offset_n: 8.0,
            ..Realism::default()
        },
        ..TrialSpec::default()
    };
    let syn = simulate(&s).unwrap();
    let dir = tmp("two-plates");
    let mut weights = Vec::new();
    for format in [simulate::write::Format::Qtm, simulate::write::Format::C3d] {
        let w = simulate::write::write_trial_as(
            &syn,
            &dir,
            &format!("{format:?}"),
            format,
            Compression::None,
        )
        .unwrap();
        let files = ingest::TrialFiles::discover(w.main()).unwrap();
        let t = ingest::load(&files, &ingest::LoadOptions::new(&base::Valid::default())).unwrap();
        assert_eq!(t.plates_used, vec![0, 1], "{format:?}");
        // Each plate carries half the load (its mean over the trial is half the body weight, the
        // hops' impulse being the weight's, plus its own offset).
        let settings = ingest::IngestSettings::default();
        let rec = ingest::formats::read_recording(
            &files,
            &ingest::formats::ReadOptions {
                settings: &settings,
                markers: ingest::MarkerUse::Ignore,
                contents: None,
                purpose: ingest::formats::Purpose::Analysis,
                spent_words: Default::default(),
            },
        )
        .unwrap();
        assert_eq!(rec.plates.len(), 2, "{format:?}");
        for p in &rec.plates {
            let mean = p.force_n.iter().map(|f| f[2]).sum::<f64>() / p.samples() as f64;
            let share = mean / syn.truth.body_weight_n;
            assert!(
                (share - 0.5).abs() < 0.03,
                "{format:?}: {} carries {share}",
                p.name
            );
        }
        weights.push(t.body_weight_n);
    }
    let bw = syn.truth.body_weight_n;
    for w in &weights {
        assert!((w / bw - 1.0).abs() < 5e-4, "{weights:?} against {bw}");
    }
    assert!((weights[0] - weights[1]).abs() < 0.05, "{weights:?}");
    let e = simulate::write::write_trial_as(
        &syn,
        &dir,
        "mot",
        simulate::write::Format::TrcMot,
        Compression::None,
    )
    .err()
    .unwrap()
    .to_string();
    assert!(
        e.contains("two plates") && e.contains("--plates one"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A trial the format cannot hold (a C3D of more than 65 535 frames: 70 s at 1 kHz) is refused
/// before anything is written: no data file and no truth files are left behind.
#[test]
fn a_trial_the_format_cannot_hold_leaves_no_files() {
    let syn = simulate(&TrialSpec {
        seconds: 70.0,
        ..TrialSpec::default()
    })
    .unwrap();
    let dir = std::env::temp_dir().join(format!("legspring-sim-nofiles-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let e = simulate::write::write_trial_as(
        &syn,
        &dir,
        "long",
        simulate::write::Format::C3d,
        Compression::None,
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("65535") || e.contains("frames"), "{e}");
    let left: Vec<_> = std::fs::read_dir(&dir)
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.file_name()).collect())
        .unwrap_or_default();
    assert!(left.is_empty(), "{left:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
