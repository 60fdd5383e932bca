//! Per-trial speed on one core (`cargo bench --bench split`): a 30 s, 1 kHz, 17-marker trial
//! written as C3D and as QTM TSV; read, calibrate and estimate timed separately (best of 7).
//! Prints its figures; nothing here is a test.
// Benchmarks print their measurements (the terminal rule is for the binary's log).
#![allow(clippy::disallowed_macros)]

mod common;
use common::best_of;

fn main() {
    // The heap as the binary sets it up (the trials' buffers are not paid for in page faults
    // again and again: read + calibrate 10.3–16.1 → 9.0–10.1 ms in one sitting).
    pipeline::pad_the_heap();
    let dir = std::env::temp_dir().join(format!("legspring-split-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let spec = simulate::synth::TrialSpec {
        seconds: 30.0,
        ..Default::default()
    };
    let syn = simulate::synth::simulate(&spec).unwrap();
    let settings = base::Valid::<ingest::IngestSettings>::default();
    let c3d = simulate::write::write_trial_as(
        &syn,
        &dir,
        "c3d",
        simulate::write::Format::C3d,
        simulate::write::Compression::None,
    )
    .unwrap();
    let qtm = simulate::write::write_trial(&syn, &dir, "qtm", simulate::write::Compression::None)
        .unwrap();
    let c3d_bytes = std::fs::read(&c3d.force).unwrap();
    let (t_c3d_parse, _) = best_of(7, || {
        ingest::formats::c3d::parse_c3d(&c3d.force, &c3d_bytes, Default::default()).unwrap()
    });
    let files = ingest::TrialFiles::C3d(c3d.force.clone());
    let (t_c3d_load, trial) = best_of(7, || {
        ingest::load(&files, &ingest::LoadOptions::new(&settings)).unwrap()
    });
    println!(
        "C3D ({:.1} MB): parse {:.1} ms, read + calibrate {:.1} ms (target ≤ 10 ms)",
        c3d_bytes.len() as f64 / 1e6,
        t_c3d_parse * 1e3,
        t_c3d_load * 1e3
    );
    let mt = std::fs::read_to_string(&qtm.markers).unwrap();
    let ft = std::fs::read_to_string(&qtm.force).unwrap();
    let (t_tsv, _) = best_of(7, || {
        let m = ingest::formats::qtm_3d::parse_markers(&qtm.markers, &mt).unwrap();
        let f = ingest::formats::qtm_force::parse_force(
            &qtm.force,
            &ft,
            ingest::MomentUnit::NewtonMetre,
        )
        .unwrap();
        (m.frames(), f.samples())
    });
    let mb = (mt.len() + ft.len()) as f64 / 1e6;
    println!(
        "QTM TSV parse ({mb:.1} MB, text in memory): {:.1} ms = {:.0} MB/s (target ≥ 600 MB/s)",
        t_tsv * 1e3,
        mb / t_tsv
    );
    let qfiles = ingest::TrialFiles::discover(&qtm.markers).unwrap();
    let (t_qtm_load, _) = best_of(7, || {
        ingest::load(&qfiles, &ingest::LoadOptions::new(&settings)).unwrap()
    });
    println!("QTM TSV read + calibrate: {:.1} ms", t_qtm_load * 1e3);
    let est = estimate::EstimateSettings::default();
    let (t_est, a) = best_of(7, || {
        estimate::analyse(&trial, &base::Valid::new(est.clone()).unwrap()).unwrap()
    });
    println!(
        "estimate, default method ({} stances): {:.1} ms (target ≤ 15 ms)",
        a.accepted().count(),
        t_est * 1e3
    );
    // The model inputs of the 10 subject × condition rows of the C3D cohort (2 subjects
    // × 1.2, 1.8, preferred, 2.8, 3.6 Hz), thesis units; one is unstable (the full scan).
    let rows: [[f64; 3]; 10] = [
        [13.4515, -3.79417, 0.0401338],
        [21.6189, -7.05843, 0.0223327],
        [45.6272, -20.3351, 0.0126730],
        [81.8299, -51.2234, 0.0108498],
        [30.0828, -11.1082, 0.0165548],
        [5.18852, 3.87416, -0.0975584],
        [18.5963, -5.55953, 0.0230690],
        [39.7098, -16.1939, 0.0129372],
        [70.9338, -40.5782, 0.0111110],
        [28.5721, -10.0550, 0.0158938],
    ];
    let (t_pred, stable) = best_of(5, || {
        rows.iter()
            .filter(|r| {
                pipeline::predict::predict(
                    report::VlsParameters {
                        stiffness: r[0],
                        stiffness_rate: r[1],
                        rest_length_rate: r[2],
                    },
                    report::ModelPredictions::Stability,
                )
                .stable
            })
            .count()
    });
    println!(
        "model predictions, 10 subject × condition rows ({stable} stable): {:.1} ms on one core",
        t_pred * 1e3
    );
    let _ = std::fs::remove_dir_all(&dir);
}
