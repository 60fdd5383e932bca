//! One simulated trial written in every format the simulator writes (QTM TSV, OpenSim TRC +
//! MOT, Motion Analysis TRC + .forces, Vicon Nexus CSV, C3D, and QTM with Plug-in Gait markers),
//! read and analysed with default settings (the Plug-in Gait one with `marker_set` alone):
//! every format gives the QTM export's calibration, stances and metrics, within the rounding of
//! what each file stores (forces to 1 mN in all; CoP to 1 µm in MOT, 1 µm in mm files, and from
//! moments rounded to 1 mN·m in QTM, which is ≈ 2 µm at body weight). Measured: body weight
//! identical, l_init within 3e-12 m, events within 1 ns, per-stance linear stiffness within
//! 3e-7; the limits below (1e-9 m, 1 µs, 1e-5) leave room for other machines' rounding. C3D
//! holds 32-bit floats: body weight within 2e-9, l_init 2e-9 m, linear stiffness 5e-7, against
//! limits 100× looser.
// Tests print their measurements to stderr (the terminal rule is for the binary's log).
#![allow(clippy::disallowed_macros)]

use estimate::{analyse, TrialAnalysis};
use simulate::synth::{simulate, Realism, Strategy, TrialSpec};
use simulate::write::{with_marker_set, write_trial_as, Compression, Format};

fn analysed(
    main: &std::path::Path,
    settings: &ingest::IngestSettings,
) -> (TrialAnalysis, ingest::Trial) {
    let files = ingest::TrialFiles::discover(main).unwrap();
    let trial = ingest::load(
        &files,
        &ingest::LoadOptions::new(&base::Valid::new(settings.clone()).unwrap()),
    )
    .unwrap_or_else(|e| panic!("{}: {e}", main.display()));
    (analyse(&trial, &base::Valid::default()).unwrap(), trial)
}

#[test]
fn every_format_gives_the_qtm_exports_results() {
    let spec = TrialSpec {
        frequency_hz: 2.2,
        contact_time_s: 0.25,
        strategy: Strategy::Bounce,
        seconds: 12.0,
        quiet_s: 3.0,
        realism: Realism::default(),
        ..TrialSpec::default()
    };
    let syn = simulate(&spec).unwrap();
    let dir = std::env::temp_dir().join(format!("legspring-formats-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let defaults = ingest::IngestSettings::default();
    let qtm = write_trial_as(
        &syn,
        &dir.join("qtm"),
        "S_2.2_1",
        Format::Qtm,
        Compression::None,
    )
    .unwrap()
    .main()
    .to_path_buf();
    let (base, base_trial) = analysed(&qtm, &defaults);
    assert!(
        base.accepted().count() >= 8,
        "{} stances",
        base.accepted().count()
    );
    let pig = with_marker_set(&syn, ingest::com::MarkerSet::PlugInGait);
    assert!(pig.marker_names.len() > 17 && pig.marker_names.contains(&"LFHD".to_string()));
    let pig_settings = ingest::IngestSettings {
        marker_set: ingest::com::MarkerSet::PlugInGait,
        ..Default::default()
    };
    let cases = [
        (
            "trc-mot",
            write_trial_as(
                &syn,
                &dir.join("mot"),
                "S_2.2_1",
                Format::TrcMot,
                Compression::None,
            )
            .unwrap()
            .main()
            .to_path_buf(),
            &defaults,
        ),
        (
            "trc-forces",
            write_trial_as(
                &syn,
                &dir.join("forces"),
                "S_2.2_1",
                Format::TrcForces,
                Compression::None,
            )
            .unwrap()
            .main()
            .to_path_buf(),
            &defaults,
        ),
        (
            "nexus",
            write_trial_as(
                &syn,
                &dir.join("nexus"),
                "S_2.2_1",
                Format::NexusCsv,
                Compression::None,
            )
            .unwrap()
            .main()
            .to_path_buf(),
            &defaults,
        ),
        (
            "c3d",
            write_trial_as(
                &syn,
                &dir.join("c3d"),
                "S_2.2_1",
                Format::C3d,
                Compression::None,
            )
            .unwrap()
            .main()
            .to_path_buf(),
            &defaults,
        ),
        (
            "plug-in-gait",
            write_trial_as(
                &pig,
                &dir.join("pig"),
                "S_2.2_1",
                Format::Qtm,
                Compression::None,
            )
            .unwrap()
            .main()
            .to_path_buf(),
            &pig_settings,
        ),
    ];
    for (name, main, settings) in cases {
        let (a, trial) = analysed(&main, settings);
        let rel = |x: f64, y: f64| ((x - y) / y).abs();
        // C3D stores 32-bit floats (6e-8 relative): its limits are 100× looser.
        let loose = if name == "c3d" { 100.0 } else { 1.0 };
        assert!(
            rel(a.body_weight_n, base.body_weight_n) < 1e-9 * loose,
            "{name}: BW {} vs {}",
            a.body_weight_n,
            base.body_weight_n
        );
        assert!(
            (a.l_init_m - base.l_init_m).abs() < 1e-9 * loose,
            "{name}: l_init {} vs {}",
            a.l_init_m,
            base.l_init_m
        );
        assert_eq!(trial.quiet, base_trial.quiet, "{name}");
        assert_eq!(a.stances.len(), base.stances.len(), "{name}");
        let mut worst_k: f64 = 0.0;
        for (s, b) in a.stances.iter().zip(&base.stances) {
            assert!(
                (s.touchdown_s - b.touchdown_s).abs() < 1e-6 * loose
                    && (s.takeoff_s - b.takeoff_s).abs() < 1e-6 * loose,
                "{name}: stance {} {} {} {} {}",
                s.index,
                s.touchdown_s,
                b.touchdown_s,
                s.takeoff_s,
                b.takeoff_s
            );
            assert_eq!(
                s.rejected.map(|r| r.name()),
                b.rejected.map(|r| r.name()),
                "{name}: stance {}",
                s.index
            );
            if let (Some(m), Some(n)) = (&s.metrics, &b.metrics) {
                assert!(rel(m.peak_force_bw, n.peak_force_bw) < 1e-4, "{name}: peak");
                assert!(
                    (m.leg_length_touchdown_linit - n.leg_length_touchdown_linit).abs() < 1e-4,
                    "{name}: L_TD"
                );
                if let (Some(x), Some(y)) =
                    (m.linear_stiffness_kn_per_m, n.linear_stiffness_kn_per_m)
                {
                    worst_k = worst_k.max(rel(x, y));
                }
            }
        }
        assert!(
            worst_k < 1e-5 * loose,
            "{name}: linear stiffness differs by {worst_k}"
        );
        eprintln!(
            "{name}: BW {:.3e}, l_init {:.2e} m, worst linear k {worst_k:.2e}",
            rel(a.body_weight_n, base.body_weight_n),
            (a.l_init_m - base.l_init_m).abs()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
