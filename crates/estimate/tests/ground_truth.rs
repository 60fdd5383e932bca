//! Estimation on simulated trials with known ground truth (simulate crate).
//!
//! Which truth each test checks is named: the model's k(t), l0(t) for constant-parameter
//! (SLIP) trials, the secant values of exact data for time-varying (VLS) trials (docs/method.md §6).
// Tests print their measurements to stderr (the terminal rule is for the binary's log).
#![allow(clippy::disallowed_macros)]

use estimate::{analyse, EstimateSettings, Method, TrialAnalysis};
use simulate::synth::{simulate, ProfileKind, Realism, Strategy, TrialSpec, Truth};
use simulate::write::{write_trial, Compression};

/// The thesis's pairwise method: the secant truth tests below are about it.
fn run(spec: &TrialSpec, name: &str) -> (TrialAnalysis, Truth) {
    run_with(
        spec,
        name,
        &EstimateSettings {
            method: Method::Pairwise,
            ..EstimateSettings::default()
        },
    )
}

fn run_with(spec: &TrialSpec, name: &str, settings: &EstimateSettings) -> (TrialAnalysis, Truth) {
    let (trial, truth) = load_trial(spec, name);
    (
        analyse(&trial, &base::Valid::new(settings.clone()).unwrap()).unwrap(),
        truth,
    )
}

fn spec(f: f64, tc: f64, profile: ProfileKind) -> TrialSpec {
    TrialSpec {
        frequency_hz: f,
        contact_time_s: tc,
        profile,
        seconds: 20.0,
        quiet_s: 4.0,
        ..TrialSpec::default()
    }
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

#[test]
fn stance_count_and_timing_match_the_truth() {
    for (f, tc, strategy) in [
        (3.6, 0.18, Strategy::Bounce),
        (2.2, 0.29, Strategy::Bounce),
        (1.2, 0.40, Strategy::DoublePeak),
    ] {
        let s = TrialSpec {
            strategy,
            ..spec(f, tc, ProfileKind::Linear)
        };
        let (a, truth) = run(&s, &format!("count{f}"));
        assert_eq!(a.stances.len(), truth.contacts.len(), "{f} Hz: contacts");
        let hops: Vec<_> = truth.contacts.iter().filter(|c| c.kind == "hop").collect();
        let acc: Vec<_> = a.accepted().collect();
        assert_eq!(acc.len(), hops.len(), "{f} Hz: accepted stances");
        let mut worst: f64 = 0.0;
        for (st, h) in acc.iter().zip(&hops) {
            worst = worst
                .max((st.touchdown_s - h.touchdown_s).abs())
                .max((st.takeoff_s - h.takeoff_s).abs());
        }
        eprintln!(
            "{f} Hz: worst touchdown/takeoff error {:.2} ms",
            worst * 1e3
        );
        assert!(worst < 0.005, "{f} Hz: edge error {worst} s");
    }
}

#[test]
fn slip_trials_recover_the_spring() {
    for (f, tc) in [(2.2, 0.29), (3.6, 0.18), (1.2, 0.40)] {
        let s = TrialSpec {
            hop_variability: 0.0,
            ..spec(f, tc, ProfileKind::Slip)
        };
        let (a, truth) = run(&s, &format!("slip{f}"));
        let k_true = truth.stances[0].stiffness[0];
        let l0_true = truth.stances[0].rest_length[0];
        let (mut ks, mut l0s) = (Vec::new(), Vec::new());
        let (mut klin, mut r2min) = (Vec::new(), f64::INFINITY);
        for st in a.accepted() {
            let p = st.profile.as_ref().unwrap();
            for j in 10..90 {
                ks.push(p.stiffness_dimless[j].unwrap());
                l0s.push(p.rest_length_linit[j].unwrap());
            }
            let m = st.metrics.as_ref().unwrap();
            klin.push(m.linear_stiffness_dimless.expect("a linear fit"));
            r2min = r2min.min(m.linear_r2.expect("a linear fit"));
        }
        let k = quantile(&mut ks, 0.5);
        let l0 = quantile(&mut l0s, 0.5);
        let kl = quantile(&mut klin, 0.5);
        eprintln!("{f} Hz SLIP: K true {k_true:.3} pairwise {k:.3} linear {kl:.3}; L0 true {l0_true:.5} pairwise {l0:.5}; min R² {r2min:.5}");
        assert!(
            (k - k_true).abs() / k_true < 0.02,
            "{f} Hz: median pairwise K {k} vs {k_true}"
        );
        assert!(
            (l0 - l0_true).abs() / l0_true < 0.005,
            "{f} Hz: median L0 {l0} vs {l0_true}"
        );
        assert!(
            (kl - k_true).abs() / k_true < 0.01,
            "{f} Hz: linear K {kl} vs {k_true}"
        );
        assert!(r2min > 0.99, "{f} Hz: R² {r2min}");
    }
}

#[test]
fn vls_trials_match_the_secant_truth_on_well_conditioned_pairs() {
    for (profile, f, tc) in [
        (ProfileKind::Linear, 2.2, 0.29),
        (ProfileKind::Bell, 2.2, 0.29),
        (ProfileKind::Linear, 3.6, 0.18),
        (ProfileKind::Bell, 1.8, 0.34),
    ] {
        let (a, truth) = run(&spec(f, tc, profile), &format!("vls{f}{profile:?}"));
        let mut errs = Vec::new();
        let (mut well, mut total) = (0, 0);
        for (st, ts) in a.accepted().zip(&truth.stances) {
            let p = st.profile.as_ref().unwrap();
            for pair in 0..50 {
                total += 1;
                if !p.well_conditioned[pair] {
                    continue;
                }
                well += 1;
                let k = p.stiffness_dimless[2 * pair].unwrap();
                let kt = ts.secant_stiffness[2 * pair];
                errs.push(((k - kt) / kt).abs());
            }
        }
        let med = quantile(&mut errs, 0.5);
        let p90 = quantile(&mut errs, 0.9);
        eprintln!("{profile:?} {f} Hz: well-conditioned {:.0} % of pairs, |ΔK/K| median {:.2} %, p90 {:.2} %", 100.0 * well as f64 / total as f64, med * 100.0, p90 * 100.0);
        assert!(
            med <= 0.02 && p90 <= 0.06,
            "{profile:?} {f} Hz: median {med}, p90 {p90}"
        );
    }
}

#[test]
fn centre_of_mass_energy_matches_the_truth() {
    let (a, truth) = run(&spec(2.2, 0.29, ProfileKind::Linear), "energy");
    let mut worst: f64 = 0.0;
    for (st, ts) in a.accepted().zip(&truth.stances) {
        let p = st.profile.as_ref().unwrap();
        for j in 0..100 {
            let e_true = ts.e_kin[j] + ts.e_pot[j];
            worst = worst.max(((p.e_com_mgl[j] - e_true) / e_true).abs());
        }
    }
    eprintln!("E_CoM worst relative error {:.3} %", worst * 100.0);
    assert!(worst < 0.01, "E_CoM error {worst}");
}

#[test]
fn double_peak_strategy_is_detected() {
    let s = TrialSpec {
        strategy: Strategy::DoublePeak,
        ..spec(1.2, 0.40, ProfileKind::Linear)
    };
    let (a, _) = run(&s, "double");
    let doubles = a
        .accepted()
        .filter(|s| s.metrics.as_ref().unwrap().force_peaks == 2)
        .count();
    let n = a.accepted().count();
    assert!(doubles * 10 >= n * 9, "{doubles} of {n} double-peaked");
    let (b, _) = run(&spec(1.2, 0.40, ProfileKind::Linear), "single");
    assert!(b
        .accepted()
        .all(|s| s.metrics.as_ref().unwrap().force_peaks == 1));
}

#[test]
fn exact_data_gives_realism_free_answers() {
    // No noise at all: the pairwise K equals the secant truth closely everywhere but mid-stance.
    let s = TrialSpec {
        realism: Realism::exact(),
        ..spec(2.2, 0.29, ProfileKind::Linear)
    };
    let (a, truth) = run(&s, "exact");
    let st = a.accepted().nth(2).unwrap();
    let p = st.profile.as_ref().unwrap();
    let ts = &truth.stances[2];
    let kt = ts.secant_stiffness[20];
    assert!(
        ((p.stiffness_dimless[20].unwrap() - kt) / kt).abs() < 0.03,
        "{} vs {kt}",
        p.stiffness_dimless[20].unwrap()
    );
}

#[test]
fn a_contact_across_a_masked_marker_gap_is_rejected() {
    let s = TrialSpec {
        realism: Realism {
            long_gap_s: 0.1,
            ..Realism::default()
        },
        ..spec(2.2, 0.29, ProfileKind::Linear)
    };
    let dir = std::env::temp_dir().join(format!("legspring-est-{}-gap", std::process::id()));
    let syn = simulate(&s).unwrap();
    let w = write_trial(&syn, &dir, "gap", Compression::None).unwrap();
    let files = ingest::TrialFiles::discover(&w.markers).unwrap();
    // Refused by default…
    assert!(ingest::load(&files, &ingest::LoadOptions::new(&base::Valid::default())).is_err());
    // …kept with gap_policy = mask, and the stances touching the gap are rejected.
    let set = ingest::IngestSettings {
        gap_policy: ingest::GapPolicy::Mask,
        ..Default::default()
    };
    let trial = ingest::load(
        &files,
        &ingest::LoadOptions::new(&base::Valid::new(set.clone()).unwrap()),
    )
    .unwrap();
    let a = analyse(&trial, &base::Valid::default()).unwrap();
    let gap = a
        .stances
        .iter()
        .filter(|s| s.rejected.map(|r| r.name()) == Some("marker_gap"))
        .count();
    assert!((1..=2).contains(&gap), "{gap} stances rejected for the gap");
    assert_eq!(a.accepted().count() + gap, syn.truth.stances.len());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Per-sample |k − k_model|/k_model (in N/m) and |L0 − L0_model|/L0_model over 10–90 % of
/// stance, and each stance's worst K sample, for a method on a trial; also the stances that
/// failed (no K at some sample in 10–90 %).
struct ModelErrors {
    k: Vec<f64>,
    l0: Vec<f64>,
    worst: Vec<f64>,
    failed: usize,
    stances: usize,
}

fn model_errors(a: &TrialAnalysis, truth: &Truth) -> ModelErrors {
    // K compared in N/m (K_dimless · BW / l_init, ours and the truth's): the dimensionless K
    // also carries the l_init normalisation, which the markers set whatever the CoM source.
    let scale = (a.body_weight_n / a.l_init_m) / (truth.body_weight_n / truth.l_init_m);
    let mut e = ModelErrors {
        k: vec![],
        l0: vec![],
        worst: vec![],
        failed: 0,
        stances: 0,
    };
    let hops: Vec<_> = truth.stances.iter().collect();
    for st in a.accepted() {
        // The truth stance whose touchdown is nearest.
        let Some(ts) = hops.iter().min_by(|x, y| {
            (x.touchdown_s - st.touchdown_s)
                .abs()
                .total_cmp(&(y.touchdown_s - st.touchdown_s).abs())
        }) else {
            continue;
        };
        if (ts.touchdown_s - st.touchdown_s).abs() > 0.02 {
            continue;
        }
        e.stances += 1;
        let p = st.profile.as_ref().unwrap();
        let mut worst: f64 = 0.0;
        let mut failed = false;
        for j in 10..=90 {
            match (p.stiffness_dimless[j], p.rest_length_linit[j]) {
                (Some(k), Some(l0)) => {
                    let ek = (k * scale / ts.stiffness[j] - 1.0).abs();
                    e.k.push(ek);
                    worst = worst.max(ek);
                    e.l0.push(((l0 - ts.rest_length[j]) / ts.rest_length[j]).abs());
                }
                _ => failed = true,
            }
        }
        e.failed += failed as usize;
        e.worst.push(worst);
    }
    e
}

/// Simulates and loads a trial once (default ingest settings), for several analyses.
fn load_trial(spec: &TrialSpec, name: &str) -> (ingest::Trial, Truth) {
    load_with(spec, name, &ingest::IngestSettings::default())
}

/// The largest relative difference between the mean K profile over stances and the truth's
/// mean, over 10–90 % of stance (samples a method leaves undefined are skipped).
fn mean_profile_error(a: &TrialAnalysis, truth: &Truth) -> f64 {
    let acc: Vec<_> = a.accepted().collect();
    let mut worst: f64 = 0.0;
    for j in 10..=90 {
        let ks: Vec<f64> = acc
            .iter()
            .filter_map(|s| s.profile.as_ref().unwrap().stiffness_dimless[j])
            .collect();
        let kt: Vec<f64> = truth.stances.iter().map(|t| t.stiffness[j]).collect();
        if ks.is_empty() {
            return f64::INFINITY;
        }
        let (m, mt) = (
            ks.iter().sum::<f64>() / ks.len() as f64,
            kt.iter().sum::<f64>() / kt.len() as f64,
        );
        worst = worst.max(((m - mt) / mt).abs());
    }
    worst
}

/// Accuracy against the model truth (K_model, L0_model of the simulator), per method, on
/// constant, linear, bell-shaped and mid-stance-dip stiffness at 1.2–3.6 Hz with 2–3 N force
/// noise and 0.5–1 mm marker noise. Targets for the default method (issue: K median ≤ 0.5 %,
/// p90 ≤ 1 %, worst sample per stance ≤ 5 % (median over stances), L0 p90 ≤ 0.1 %, < 1 % of
/// stances failed, mean profile within 2 % of the truth's). `linear_vls` is exact for linear
/// truth and biased for the others; `pairwise` is the secant, far off for any varying spring.
#[test]
fn model_based_methods_recover_the_model_spring() {
    let noisy = Realism {
        marker_noise_m: 0.001,
        force_noise_n: 3.0,
        ..Realism::default()
    };
    // (profile, strategy, frequency, contact time, realism).
    let cases = [
        (
            ProfileKind::Slip,
            Strategy::Bounce,
            2.2,
            0.29,
            Realism::default(),
        ),
        (
            ProfileKind::Linear,
            Strategy::Bounce,
            2.2,
            0.29,
            Realism::default(),
        ),
        (
            ProfileKind::Linear,
            Strategy::Bounce,
            3.6,
            0.18,
            noisy.clone(),
        ),
        (
            ProfileKind::Bell,
            Strategy::Bounce,
            1.8,
            0.34,
            Realism::default(),
        ),
        (
            ProfileKind::Bell,
            Strategy::Bounce,
            2.8,
            0.22,
            noisy.clone(),
        ),
        (ProfileKind::Linear, Strategy::DoublePeak, 1.2, 0.40, noisy),
    ];
    assert_eq!(EstimateSettings::default().method, Method::PinnedRestLength);
    for (n, (profile, strategy, f, tc, realism)) in cases.into_iter().enumerate() {
        let s = TrialSpec {
            strategy,
            realism,
            ..spec(f, tc, profile)
        };
        let (trial, truth) = load_trial(&s, &format!("model{n}"));
        let label = format!("{profile:?} {strategy:?} {f} Hz");
        let varying = profile != ProfileKind::Slip || strategy == Strategy::DoublePeak;
        for method in [
            Method::PinnedRestLength,
            Method::LinearVls,
            Method::Pairwise,
        ] {
            let settings = EstimateSettings {
                method,
                ..EstimateSettings::default()
            };
            let a = analyse(&trial, &base::Valid::new(settings.clone()).unwrap()).unwrap();
            let mut e = model_errors(&a, &truth);
            let (k50, k90) = (quantile(&mut e.k, 0.5), quantile(&mut e.k, 0.9));
            let w50 = quantile(&mut e.worst, 0.5);
            let l90 = quantile(&mut e.l0, 0.9);
            let mean_err = mean_profile_error(&a, &truth);
            eprintln!(
                "{method:?} {label}: K median {:.2} % p90 {:.2} %, worst/stance median {:.1} %, L0 p90 {:.3} %, mean profile {:.2} %, failed {} of {}",
                100.0 * k50, 100.0 * k90, 100.0 * w50, 100.0 * l90, 100.0 * mean_err, e.failed, e.stances
            );
            assert!(e.stances >= 10, "{method:?} {label}: {} stances", e.stances);
            match method {
                Method::PinnedRestLength => {
                    assert!(
                        k50 <= 0.005 && k90 <= 0.01 && w50 <= 0.05,
                        "{method:?} {label}"
                    );
                    assert!(l90 <= 0.001, "{method:?} {label}: L0 p90 {l90}");
                    assert!(
                        e.failed * 100 < e.stances,
                        "{method:?} {label}: {} failed",
                        e.failed
                    );
                    assert!(
                        mean_err <= 0.02,
                        "{method:?} {label}: mean profile {mean_err}"
                    );
                }
                Method::LinearVls
                    if matches!(profile, ProfileKind::Slip | ProfileKind::Linear)
                        && strategy == Strategy::Bounce =>
                {
                    assert!(k50 <= 0.005 && k90 <= 0.01, "{method:?} {label}");
                }
                // A bell or a dip is not linear: the four-parameter fit cannot follow it.
                Method::LinearVls => assert!(k50 > 0.05, "{method:?} {label}: {k50}"),
                // The secant: fine for a constant spring, far off for a varying one.
                Method::Pairwise if varying => assert!(w50 > 0.5, "{method:?} {label}: {w50}"),
                Method::Pairwise => assert!(k50 <= 0.02, "{method:?} {label}: {k50}"),
            }
        }
    }
}

/// Simulates and loads a trial with the given ingest settings.
fn load_with(
    spec: &TrialSpec,
    name: &str,
    ingest: &ingest::IngestSettings,
) -> (ingest::Trial, Truth) {
    let dir = std::env::temp_dir().join(format!("legspring-est-{}-{name}", std::process::id()));
    let syn = simulate(spec).unwrap();
    let w = write_trial(&syn, &dir, name, Compression::None).unwrap();
    let files = ingest::TrialFiles::discover(&w.markers).unwrap();
    let trial = ingest::load(
        &files,
        &ingest::LoadOptions::new(&base::Valid::new(ingest.clone()).unwrap()),
    )
    .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    (trial, syn.truth)
}

/// Leg compression (touchdown to minimum leg length) per accepted stance against the truth's,
/// relative errors.
fn compression_errors(a: &TrialAnalysis, truth: &Truth) -> Vec<f64> {
    let mut out = Vec::new();
    for st in a.accepted() {
        let Some(ts) = truth
            .stances
            .iter()
            .find(|t| (t.touchdown_s - st.touchdown_s).abs() < 0.005)
        else {
            continue;
        };
        let p = st.profile.as_ref().unwrap();
        // In metres: the normalisation by l_init (which the markers set) is not the CoM's shape.
        let c = (p.leg_length_linit[0]
            - p.leg_length_linit
                .iter()
                .cloned()
                .fold(f64::INFINITY, f64::min))
            * a.l_init_m;
        let ct = (ts.leg_length[0] - ts.leg_length.iter().cloned().fold(f64::INFINITY, f64::min))
            * truth.l_init_m;
        out.push(((c - ct) / ct).abs());
    }
    out
}

/// One CoM source on simulated trials against the truth: k (model, 10–90 % of stance) and
/// compression errors, relative, per stance (several trials' pooled by `extend`).
struct ComErrors {
    /// The analysis (for its flight and stance tests; the first trial's when pooled).
    a: TrialAnalysis,
    /// The quiet-standing and the cycle-fit body weight, N, and the truth's, per trial.
    bw: Vec<(f64, Option<f64>, f64)>,
    /// k errors of the stances.
    k_errors: Vec<f64>,
    /// Compression errors of the stances.
    compression_errors: Vec<f64>,
    /// Stances matched in both.
    stances: usize,
    /// The touchdown and takeoff time errors of the accepted stances, s.
    event_errors_s: Vec<f64>,
}

impl ComErrors {
    /// k: median, p90.
    fn k(&self) -> (f64, f64) {
        let mut e = self.k_errors.clone();
        (quantile(&mut e, 0.5), quantile(&mut e, 0.9))
    }

    /// Touchdown and takeoff errors: p95 and worst, s.
    fn events(&self) -> (f64, f64) {
        let mut e = self.event_errors_s.clone();
        (quantile(&mut e, 0.95), quantile(&mut e, 1.0))
    }

    /// Compression: mean and p95.
    fn compression(&self) -> (f64, f64) {
        let mut c = self.compression_errors.clone();
        let mean = c.iter().sum::<f64>() / c.len().max(1) as f64;
        (mean, quantile(&mut c, 0.95))
    }

    /// Pools another trial's errors into these.
    fn extend(&mut self, other: ComErrors) {
        self.bw.extend(other.bw);
        self.k_errors.extend(other.k_errors);
        self.compression_errors.extend(other.compression_errors);
        self.stances += other.stances;
        self.event_errors_s.extend(other.event_errors_s);
    }
}

/// Simulates `s`, loads it with CoM source `com` and `zeroing`, and measures [`ComErrors`].
fn com_errors(
    s: &TrialSpec,
    name: &str,
    com: ingest::ComSource,
    zeroing: ingest::Zeroing,
) -> ComErrors {
    let ing = ingest::IngestSettings {
        com,
        zeroing,
        ..ingest::IngestSettings::default()
    };
    let (trial, truth) = load_with(s, name, &ing);
    // The simulator's hum is 50 Hz mains: a lab knows its mains and says so.
    let settings = EstimateSettings {
        mains_hum: if s.realism.hum_n > 0.0 {
            estimate::MainsHum::Hz50
        } else {
            estimate::MainsHum::None
        },
        ..EstimateSettings::default()
    };
    let a = analyse(&trial, &base::Valid::new(settings.clone()).unwrap()).unwrap();
    let e = model_errors(&a, &truth);
    let c = compression_errors(&a, &truth);
    let bw = (
        trial.body_weight_n,
        trial.kinematics.as_ref().and_then(|k| k.body_weight_fit_n),
        truth.body_weight_n,
    );
    // Each accepted stance against the truth stance of its touchdown.
    let event_errors_s = a
        .accepted()
        .filter_map(|st| {
            let ts = truth
                .stances
                .iter()
                .find(|t| (t.touchdown_s - st.touchdown_s).abs() < 0.005)?;
            Some([
                (st.touchdown_s - ts.touchdown_s).abs(),
                (st.takeoff_s - ts.takeoff_s).abs(),
            ])
        })
        .flatten()
        .collect();
    ComErrors {
        a,
        bw: vec![bw],
        event_errors_s,
        stances: c.len().min(e.stances),
        k_errors: e.k,
        compression_errors: c,
    }
}

/// The CoM sources against the simulator's truth when the body's segment masses differ from
/// Dempster's (15 % SD per segment), at 1.2, 2.2 and 3.6 Hz, markers at 200 Hz and 1 kHz.
#[test]
fn com_sources_against_the_truth_with_segment_errors() {
    // The last case: a 10 N plate offset drifting 0.5 N/s, zeroed by flight interpolation.
    for (n, (f, tc, marker_hz, drift)) in [
        (1.2, 0.40, 1000.0, false),
        (2.2, 0.29, 200.0, false),
        (3.6, 0.18, 1000.0, false),
        (2.2, 0.29, 1000.0, true),
    ]
    .into_iter()
    .enumerate()
    {
        let s = TrialSpec {
            realism: Realism {
                segment_mass_sd: 0.15,
                marker_rate_hz: marker_hz,
                plate_offset_n: if drift { 10.0 } else { 0.0 },
                drift_n_per_s: if drift { 0.5 } else { 0.0 },
                ..Realism::default()
            },
            seed: 7 + n as u64,
            ..spec(f, tc, ProfileKind::Linear)
        };
        for com in [
            ingest::ComSource::Markers,
            ingest::ComSource::Combined,
            ingest::ComSource::Force,
        ] {
            let zeroing = if drift {
                ingest::Zeroing::FlightInterpolated
            } else {
                ingest::Zeroing::Constant
            };
            let e = com_errors(&s, &format!("com{n}{com:?}"), com, zeroing);
            let ((k50, k90), (c_mean, c95)) = (e.k(), e.compression());
            let (bw_quiet, bw_fit, bw_true) = e.bw[0];
            eprintln!(
                "{com:?} {f} Hz markers {marker_hz} Hz{}: k (N/m) median {:.2} % p90 {:.2} %; compression (m) mean {:.2} % p95 {:.2} %; BW quiet {bw_quiet:.2} fit {bw_fit:?} truth {bw_true:.2}",
                if drift { ", 10 N offset drifting 0.5 N/s" } else { "" },
                100.0 * k50, 100.0 * k90, 100.0 * c_mean, 100.0 * c95
            );
            // Targets (issue: combined ≤ 0.5 % mean, ≤ 1 % p95 in compression; the cycle-fit
            // body weight within 0.05 %); the marker CoM carries the segment model's error.
            if com == ingest::ComSource::Combined {
                assert!(
                    c_mean <= 0.005 && c95 <= 0.01,
                    "{f} Hz combined: compression {c_mean} / {c95}"
                );
                assert!(
                    k50 <= 0.005 && k90 <= 0.01,
                    "{f} Hz combined: k {k50} / {k90}"
                );
            }
            if let Some(bw) = bw_fit {
                assert!(
                    ((bw - bw_true) / bw_true).abs() < 5e-4,
                    "{com:?} {f} Hz: BW {bw}"
                );
            }
            assert!(e.stances >= 10, "{com:?} {f} Hz: too few stances");
        }
    }
}

/// A mains hum the force's rate cannot resolve (fewer than four samples a period) is refused,
/// naming the setting and the rate it needs; one it can is taken out.
#[test]
fn a_mains_hum_above_the_force_rate_is_refused() {
    let (mut trial, _) = load_trial(&spec(2.2, 0.29, ProfileKind::Linear), "hum-rate");
    let with = |hum| EstimateSettings {
        mains_hum: hum,
        ..EstimateSettings::default()
    };
    assert!(analyse(
        &trial,
        &base::Valid::new(with(estimate::MainsHum::Hz60)).unwrap()
    )
    .is_ok());
    // The same samples read as 200 Hz: 50 Hz has four samples a period, 60 Hz fewer.
    trial.rate_hz = 200.0;
    assert!(analyse(
        &trial,
        &base::Valid::new(with(estimate::MainsHum::Hz50)).unwrap()
    )
    .is_ok());
    match analyse(
        &trial,
        &base::Valid::new(with(estimate::MainsHum::Hz60)).unwrap(),
    ) {
        Err(estimate::EstimateError::Setting { name, reason }) => {
            assert_eq!(name, "estimate.mains_hum");
            assert!(
                reason.contains("60_hz") && reason.contains("240 Hz"),
                "{reason}"
            );
        }
        other => panic!(
            "expected the setting refused, got {:?}",
            other.map(|a| a.stances.len())
        ),
    }
}

/// The stance test of the CoM (docs/method.md §8), on markers without noise: with Dempster's
/// body the marker CoM obeys the force over each stance (what is left is the force noise and
/// the marker interpolation); with segment masses 15 % off Dempster's it does not. (With the
/// default 0.5 mm marker noise the same trials read 0.17 and 0.28 mm: the noise floor is
/// close to this body's error.)
#[test]
fn the_stance_test_tells_a_com_that_disobeys_the_force() {
    let residual = |sd: f64, name: &str| {
        let s = TrialSpec {
            realism: Realism {
                segment_mass_sd: sd,
                marker_noise_m: 0.0,
                ..Realism::default()
            },
            seed: 21,
            ..spec(2.2, 0.29, ProfileKind::Linear)
        };
        let (trial, truth) = load_trial(&s, name);
        let a = analyse(&trial, &base::Valid::default()).unwrap();
        assert!(a.trace.stance_residual_stances + 2 >= truth.stances.len());
        a.trace.stance_residual_m.unwrap()
    };
    let (exact, off) = (
        residual(0.0, "resid-exact"),
        residual(0.15, "resid-segments"),
    );
    eprintln!("stance residual: exact body {exact:.2e} m, segments 15 % off {off:.2e} m");
    // Measured: 5.8 µm and 0.22 mm.
    assert!(exact < 2e-5, "exact body: {exact} m");
    assert!(off > 1e-4, "segments off: {off} m vs exact {exact} m");
}

/// The first jump (the launch from quiet standing) against the simulator's launch: its flight
/// time, and its height from the take-off velocity (impulse from quiet standing) beside the
/// height from the flight time. The model flies ballistically and touches down at the height
/// it took off from, so both must be g T²/8 of the true flight.
#[test]
fn the_launch_jump_matches_the_truth_both_ways() {
    for (f, tc) in [(1.2, 0.4), (2.2, 0.3), (3.6, 0.2)] {
        let s = TrialSpec {
            seconds: 12.0,
            quiet_s: 3.0,
            ..spec(f, tc, ProfileKind::Linear)
        };
        let (trial, truth) = load_trial(&s, &format!("jump-{f}"));
        let j = ingest::first_jump(&trial).expect("a launch after quiet standing");
        let (to, td) = (truth.contacts[0].takeoff_s, truth.contacts[1].touchdown_s);
        let h = trial.gravity_m_s2 * (td - to).powi(2) / 8.0;
        eprintln!(
            "{f} Hz: flight {:.4} s (true {:.4}), height {:.4} m from velocity, {:.4} from flight time, true {h:.4}",
            j.touchdown_s - j.takeoff_s,
            td - to,
            j.height_from_velocity_m,
            j.height_from_flight_time_m
        );
        // Events within 0.5 ms (the thresholds' extrapolation to zero); heights within 2 % plus
        // 0.5 mm (2 N of force noise and the 6 N offset of the default realism).
        assert!(
            (j.takeoff_s - to).abs() < 5e-4 && (j.touchdown_s - td).abs() < 5e-4,
            "{j:?}"
        );
        for got in [j.height_from_velocity_m, j.height_from_flight_time_m] {
            assert!((got - h).abs() < 0.02 * h + 5e-4, "{f} Hz: {got} vs {h}");
        }
    }
}

/// The CoM sources against the truth under `Realism::lab()` (segment masses 15 % off, one foot
/// on each of two plates reading 10 and 12 N in flight and drifting 0.5 and 0.25 N/s, each
/// zeroed by the line through its flights, sliding and wobbling markers, 1 mm marker noise,
/// tucked legs in flight, the leg leaning 3°), markers at 200 Hz and 1 kHz; three seeds per
/// case, their stances pooled (one seed's p90 can sit far from another's: at 3.6 Hz, before the
/// line zeroing and the 80 N CoP threshold, k's p90 read 1.45 % on one seed and 1.6–2.1 % on
/// five others).
#[test]
fn com_sources_against_the_truth_with_lab_realism() {
    for (n, (f, tc, marker_hz)) in [
        (1.2, 0.40, 200.0),
        (2.2, 0.29, 200.0),
        (3.6, 0.18, 200.0),
        (2.2, 0.29, 1000.0),
    ]
    .into_iter()
    .enumerate()
    {
        for com in [
            ingest::ComSource::Markers,
            ingest::ComSource::Combined,
            ingest::ComSource::Force,
        ] {
            let mut pooled: Option<ComErrors> = None;
            for seed in 0..3u64 {
                let s = TrialSpec {
                    realism: Realism {
                        marker_rate_hz: marker_hz,
                        ..Realism::lab()
                    },
                    seed: 31 + 10 * seed + n as u64,
                    ..spec(f, tc, ProfileKind::Linear)
                };
                let e = com_errors(
                    &s,
                    &format!("lab{n}-{seed}{com:?}"),
                    com,
                    ingest::Zeroing::FlightLine,
                );
                match pooled.as_mut() {
                    Some(p) => p.extend(e),
                    None => pooled = Some(e),
                }
            }
            let e = pooled.unwrap();
            let ((k50, k90), (c_mean, c95)) = (e.k(), e.compression());
            let a = &e.a;
            eprintln!(
                "LAB {com:?} {f} Hz markers {marker_hz} Hz: k median {:.2} % p90 {:.2} %; compression mean {:.2} % p95 {:.2} % ({} stances); events p95 {:.3} ms, worst {:.3} ms, {} of {} over 0.5 ms; flight test {:?} g; stance test {:?} m; BW (quiet, fit, truth) {:?}",
                100.0 * k50, 100.0 * k90, 100.0 * c_mean, 100.0 * c95, e.stances, 1e3 * e.events().0, 1e3 * e.events().1,
                e.event_errors_s.iter().filter(|&&x| x > 5e-4).count(), e.event_errors_s.len(),
                a.trace.flight_test_g, a.trace.stance_residual_m, e.bw
            );
            match com {
                // The disturbances bite: the marker CoM errs by percents (measured 2.3–4.3 %
                // in compression, 2.3–3.8 % in k), and fails the stance test by millimetres.
                ingest::ComSource::Markers => {
                    assert!(
                        c_mean > 0.01 && k50 > 0.01,
                        "{f} Hz markers: {c_mean} {k50}"
                    );
                    assert!(a.trace.stance_residual_m.unwrap() > 5e-4);
                }
                // The targets: ≤ 0.5 % mean, ≤ 1 % p95 in compression; k likewise.
                ingest::ComSource::Combined => {
                    assert!(
                        c_mean <= 0.005 && c95 <= 0.01,
                        "{f} Hz combined: compression {c_mean} / {c95}"
                    );
                    assert!(
                        k50 <= 0.005 && k90 <= 0.01,
                        "{f} Hz combined: k {k50} / {k90}"
                    );
                }
                // The force-only leg stands upright over the CoP: the 3° lean costs it
                // 1 − cos²3° = 0.27 % in k.
                ingest::ComSource::Force => {
                    assert!(
                        k50 <= 0.005 && k90 <= 0.012,
                        "{f} Hz force: k {k50} / {k90}"
                    );
                }
            }
            // Touchdown and takeoff within 0.5 ms (the events are the force's, whatever the CoM),
            // the 50 Hz hum taken out flight by flight: measured p95 0.18–0.33 ms, worst
            // 0.22–0.52 ms, one event in 600 over 0.5 ms (2.2 Hz, 0.515 ms; the 2 N of noise
            // in the sum). With the hum left in: p95 0.29–0.44 ms, worst 0.32–0.78 ms.
            let (ev95, ev_worst) = e.events();
            assert!(
                ev95 < 5e-4 && ev_worst < 6e-4,
                "{com:?} {f} Hz: events {ev95} / {ev_worst} s"
            );
            // The cycle-fit body weight within 0.05 % despite the drifting offsets.
            for &(_, fit, truth) in &e.bw {
                if let Some(bw) = fit {
                    assert!(
                        ((bw - truth) / truth).abs() < 5e-4,
                        "{com:?} {f} Hz: BW {bw} vs {truth}"
                    );
                }
            }
        }
    }
}

/// With exact data and Dempster's body the marker CoM is the true CoM, so the force-integrated
/// (`combined`) one must agree with it over the whole trial, quiet standing at both ends
/// included. Measured here: 0.034 mm at worst; 0.064 mm with the marker rows trusted to 5 mm,
/// 0.19 mm with the trapezoid across the touchdown and takeoff kinks as well. (On another exact
/// 14 s trial, without the closing quiet standing in the fit, the drift reached 0.9 mm.)
#[test]
fn the_combined_com_agrees_with_an_exact_marker_com_throughout() {
    let s = TrialSpec {
        realism: Realism::exact(),
        seconds: 14.0,
        seed: 5,
        ..spec(2.2, 0.29, ProfileKind::Linear)
    };
    let z = |com| {
        let ing = ingest::IngestSettings {
            com,
            ..ingest::IngestSettings::default()
        };
        let (trial, _) = load_with(&s, &format!("exact-{com:?}"), &ing);
        let k = trial.kinematics.unwrap();
        k.com_m.iter().map(|c| c.unwrap()[2]).collect::<Vec<f64>>()
    };
    let (m, c) = (
        z(ingest::ComSource::Markers),
        z(ingest::ComSource::Combined),
    );
    let worst = m
        .iter()
        .zip(&c)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    eprintln!("combined vs exact marker CoM: worst {:.4} mm", 1e3 * worst);
    assert!(worst < 1e-4, "{worst} m");
}

/// The flight test of the marker CoM (docs/method.md §8) against its true value: the same fit
/// on the same trial's markers without noise. With Dempster's body and no skin or tuck errors
/// that true value is 1 g exactly; with `Realism::lab()`'s tucked legs and wobbling markers it
/// is whatever the marker CoM really does. At 1.2, 2.2 and 3.6 Hz, markers at 200 Hz and 1 kHz,
/// four seeds each: within 0.5 % g of the truth, or within three of its reported standard
/// errors where the marker noise allows no better (1 mm at 200 Hz over 20 s of short flights);
/// and those standard errors are the real spread (the errors over them have an RMS near 1).
#[test]
fn the_flight_test_reads_the_marker_coms_true_acceleration() {
    let fraction = |s: &TrialSpec, name: &str| {
        let ing = ingest::IngestSettings {
            com: ingest::ComSource::Markers,
            ..ingest::IngestSettings::default()
        };
        let (trial, _) = load_with(s, name, &ing);
        let a = analyse(&trial, &base::Valid::default()).unwrap();
        assert!(a.trace.flight_test_flights >= 10, "{name}: {a:?}");
        (
            a.trace.flight_test_g.unwrap(),
            a.trace.flight_test_se_g.unwrap(),
        )
    };
    let mut z = Vec::new();
    for (n, (f, tc, marker_hz)) in [
        (1.2, 0.40, 200.0),
        (2.2, 0.29, 200.0),
        (3.6, 0.18, 200.0),
        (1.2, 0.40, 1000.0),
        (2.2, 0.29, 1000.0),
        (3.6, 0.18, 1000.0),
    ]
    .into_iter()
    .enumerate()
    {
        for (body, realism) in [("dempster", Realism::default()), ("lab", Realism::lab())] {
            for seed in 0..4 {
                let noisy = TrialSpec {
                    realism: Realism {
                        marker_rate_hz: marker_hz,
                        ..realism.clone()
                    },
                    seed: 61 + 10 * n as u64 + seed,
                    ..spec(f, tc, ProfileKind::Linear)
                };
                let clean = TrialSpec {
                    realism: Realism {
                        marker_noise_m: 0.0,
                        ..noisy.realism.clone()
                    },
                    ..noisy.clone()
                };
                let name = format!("flight-{n}-{body}-{seed}");
                let (got, se) = fraction(&noisy, &name);
                let (truth, _) = fraction(&clean, &format!("{name}-clean"));
                eprintln!(
                    "flight test {f} Hz, markers {marker_hz} Hz, {body}, seed {seed}: {got:.4} ± {se:.4} g, true {truth:.4} g"
                );
                if body == "dempster" {
                    assert!((truth - 1.0).abs() < 1e-3, "{name}: {truth}");
                }
                assert!(
                    (got - truth).abs() <= 0.005f64.max(3.0 * se),
                    "{name}: {got} ± {se} g against {truth} g"
                );
                z.push((got - truth) / se);
            }
        }
    }
    let rms = (z.iter().map(|z| z * z).sum::<f64>() / z.len() as f64).sqrt();
    eprintln!(
        "flight test: RMS of error / standard error over {} trials {rms:.2}",
        z.len()
    );
    assert!((0.6..1.6).contains(&rms), "{rms}");
}

/// One foot on each of two plates that read 12 and 14.4 N in flight: their sum never falls
/// below 20 N, so only plates zeroed one by one (docs/method.md §1) see the
/// flights. With constant zeroing (offsets only) and with flight-interpolated zeroing (the
/// plates also drifting 0.3 and 0.15 N/s) and with the line through the flights (likewise
/// drifting), every contact is found within 0.5 ms of the truth
/// and the body weight within 0.05 %; the plate reading seen in flight is the offsets' sum
/// with their drift.
#[test]
fn two_plates_with_offsets_are_zeroed_one_by_one() {
    for (zeroing, drift) in [
        (ingest::Zeroing::Constant, 0.0),
        (ingest::Zeroing::FlightInterpolated, 0.3),
        (ingest::Zeroing::FlightLine, 0.3),
    ] {
        let s = TrialSpec {
            realism: Realism {
                plates: simulate::synth::PlateLayout::OneFootEach,
                plate_offset_n: 12.0,
                drift_n_per_s: drift,
                // 2 N of noise in the sum, as on one plate by default.
                force_noise_n: 2.0 / std::f64::consts::SQRT_2,
                ..Realism::default()
            },
            seed: 77,
            ..spec(2.2, 0.29, ProfileKind::Linear)
        };
        let ing = ingest::IngestSettings {
            zeroing,
            ..ingest::IngestSettings::default()
        };
        let (trial, truth) = load_with(&s, &format!("two-plates-{zeroing:?}"), &ing);
        assert_eq!(trial.plates_used, vec![0, 1]);
        let seen = trial.offset.residual_n[2];
        // 26.4 N plus up to 20 s of the drifts' 1.5 × 0.3 N/s.
        assert!(
            seen > 25.5 && seen < 27.0 + 1.5 * drift * 20.0,
            "{zeroing:?}: {seen} N in flight"
        );
        let bw = trial.body_weight_n / truth.body_weight_n - 1.0;
        let a = analyse(&trial, &base::Valid::default()).unwrap();
        let hops: Vec<_> = truth.contacts.iter().filter(|c| c.kind == "hop").collect();
        let acc: Vec<_> = a.accepted().collect();
        assert_eq!(acc.len(), hops.len(), "{zeroing:?}: accepted stances");
        let worst = acc.iter().zip(&hops).fold(0.0f64, |w, (st, h)| {
            w.max((st.touchdown_s - h.touchdown_s).abs())
                .max((st.takeoff_s - h.takeoff_s).abs())
        });
        let fit = a.trace.body_weight_fit_n.unwrap() / truth.body_weight_n - 1.0;
        eprintln!(
            "two plates, {zeroing:?}: {seen:.2} N in flight; events within {:.3} ms; BW quiet {:+.4} %, fit {:+.4} %",
            1e3 * worst,
            1e2 * bw,
            1e2 * fit
        );
        assert!(worst < 5e-4, "{zeroing:?}: {worst} s");
        assert!(
            bw.abs() < 5e-4 && fit.abs() < 5e-4,
            "{zeroing:?}: {bw} {fit}"
        );
    }
}

/// A leg leaning 8° in every hop stance (the CoP 14 cm beside the CoM, the force vertical), on
/// otherwise exact data: the leg force is F∥ = Fz·cos θ along a leg L = z/cos θ, so the spring
/// along the leg is k·cos²θ (1.9 % softer than the vertical one) with rest length l0/cos θ. The
/// marker and combined CoMs find that leg's spring (k median within 0.3 %); the force-only CoM,
/// which stands the leg upright over the CoP, cannot.
#[test]
fn a_leaning_leg_is_the_leg_along_the_cop_to_com_line() {
    let s = TrialSpec {
        realism: Realism {
            lean_deg: 8.0,
            ..Realism::exact()
        },
        seed: 91,
        ..spec(2.2, 0.29, ProfileKind::Linear)
    };
    for com in [
        ingest::ComSource::Markers,
        ingest::ComSource::Combined,
        ingest::ComSource::Force,
    ] {
        let e = com_errors(&s, &format!("lean-{com:?}"), com, ingest::Zeroing::Constant);
        let ((k50, k90), (c_mean, _)) = (e.k(), e.compression());
        eprintln!(
            "lean 8°, {com:?}: k median {:.3} % p90 {:.3} %; compression mean {:.3} %",
            100.0 * k50,
            100.0 * k90,
            100.0 * c_mean
        );
        match com {
            ingest::ComSource::Force => assert!(k50 > 0.005, "{com:?}: {k50}"),
            // Measured 0.23 % (0.16 % with the CoP defined from 20 N: below 80 N it is
            // interpolated, and the leaning leg's CoP moves with the CoM's height).
            _ => assert!(k50 < 0.003 && c_mean < 0.005, "{com:?}: {k50} {c_mean}"),
        }
    }
}

/// The lab's force disturbances (two noisy, hummed, offset and drifting plates) with exact
/// markers on Dempster's body, so that the marker CoM is the true CoM: the combined CoM follows
/// it within 1.5 mm everywhere, the launch from quiet standing included, and the first hop's
/// compression is as good as the others'. Measured: 0.33–0.88 mm at worst, the first hop
/// within 0.83 %. (While the quiet standing was integrated as part of the launch's phase, the
/// force noise's walk over those seconds bent the standing CoM into a parabola and the launch
/// flight by up to 13 mm, and the first hop's compression erred by up to 7 %.)
#[test]
fn the_combined_com_follows_the_true_com_through_the_launch() {
    for (f, tc) in [(1.2, 0.40), (2.2, 0.29), (3.6, 0.18)] {
        for seed in [30u64, 33] {
            let s = TrialSpec {
                realism: Realism {
                    marker_rate_hz: 200.0,
                    posture_marker_error_m: 0.0,
                    wobble_m: 0.0,
                    tuck_m: 0.0,
                    segment_mass_sd: 0.0,
                    marker_noise_m: 0.0,
                    ..Realism::lab()
                },
                seed,
                ..spec(f, tc, ProfileKind::Linear)
            };
            let ing = ingest::IngestSettings {
                com: ingest::ComSource::Combined,
                zeroing: ingest::Zeroing::FlightLine,
                ..ingest::IngestSettings::default()
            };
            let (trial, truth) = load_with(&s, &format!("launch-{f}-{seed}"), &ing);
            let k = trial.kinematics.as_ref().unwrap();
            let markers = k.marker_com_m.as_ref().unwrap();
            let worst = k
                .com_m
                .iter()
                .zip(markers)
                .map(|(c, m)| (c.unwrap()[2] - m.unwrap()[2]).abs())
                .fold(0.0, f64::max);
            let a = analyse(&trial, &base::Valid::default()).unwrap();
            let first = a.accepted().next().unwrap();
            let first_error = compression_errors(&a, &truth)[0];
            eprintln!(
                "{f} Hz seed {seed}: combined vs true CoM worst {:.2} mm; first hop (touchdown {:.3} s) compression error {:.2} %",
                1e3 * worst,
                first.touchdown_s,
                100.0 * first_error
            );
            assert!(worst < 1.5e-3, "{f} Hz seed {seed}: {worst} m");
            assert!(first_error < 0.01, "{f} Hz seed {seed}: {first_error}");
        }
    }
}
