//! Estimation on simulated trials with known ground truth (simulate crate).
//!
//! Which truth each test checks is named: the model's k(t), l0(t) for constant-parameter
//! (SLIP) trials, the secant values of exact data for time-varying (VLS) trials (docs/method.md §6).

use estimate::{analyse, EstimateSettings, TrialAnalysis};
use simulate::synth::{simulate, ProfileKind, Realism, Strategy, TrialSpec, Truth};
use simulate::write::{write_trial, Compression};

fn run(spec: &TrialSpec, name: &str) -> (TrialAnalysis, Truth) {
    let dir = std::env::temp_dir().join(format!("legspring-est-{}-{name}", std::process::id()));
    let syn = simulate(spec).unwrap();
    let w = write_trial(&syn, &dir, name, Compression::None).unwrap();
    let files = ingest::TrialFiles::discover(&w.markers).unwrap();
    let trial = ingest::load(
        &files,
        &ingest::LoadOptions::new(&ingest::IngestSettings::default()),
    )
    .unwrap();
    let a = analyse(&trial, &EstimateSettings::default()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    (a, syn.truth)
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
    assert!(ingest::load(
        &files,
        &ingest::LoadOptions::new(&ingest::IngestSettings::default())
    )
    .is_err());
    // …kept with gap_policy = mask, and the stances touching the gap are rejected.
    let set = ingest::IngestSettings {
        gap_policy: ingest::GapPolicy::Mask,
        ..Default::default()
    };
    let trial = ingest::load(&files, &ingest::LoadOptions::new(&set)).unwrap();
    let a = analyse(&trial, &EstimateSettings::default()).unwrap();
    let gap = a
        .stances
        .iter()
        .filter(|s| s.rejected.map(|r| r.name()) == Some("marker_gap"))
        .count();
    assert!((1..=2).contains(&gap), "{gap} stances rejected for the gap");
    assert_eq!(a.accepted().count() + gap, syn.truth.stances.len());
    let _ = std::fs::remove_dir_all(&dir);
}
