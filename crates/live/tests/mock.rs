//! The live path against the mock QTM (the replay server on a local socket): a simulated
//! trial at 3.6 Hz streamed through the real protocol must give every hop the offline run
//! finds, once, with numbers close to the offline ones; faults are counted, never invented
//! into hops.
// Tests print their measurements to stderr (the terminal rule is for the binary's log).
#![allow(clippy::disallowed_macros)]

use live::client::ClientOptions;
use live::server::{Faults, ServeOptions, ServeReport};
use live::session::{Counts, HopRow, LiveSettings, Update};
use live::stream::{Source, StreamConfig};
use simulate::synth::{simulate, Realism, TrialSpec};
use simulate::write::{write_trial, Compression};
use std::sync::atomic::AtomicBool;

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("legspring-live-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A lab-realistic 3.6 Hz trial written as a QTM export and read back.
fn recording(name: &str, seconds: f64) -> (ingest::Recording, std::path::PathBuf) {
    let spec = TrialSpec {
        frequency_hz: 3.6,
        contact_time_s: 0.18,
        seconds,
        quiet_s: 3.0,
        realism: Realism::lab(),
        ..TrialSpec::default()
    };
    let s = simulate(&spec).unwrap();
    let dir = tmp(name);
    let w = write_trial(&s, &dir, "hop36", Compression::None).unwrap();
    let files = ingest::TrialFiles::discover(&w.markers).unwrap();
    let settings = ingest::IngestSettings::default();
    let rec =
        ingest::formats::read_recording(&files, &ingest::formats::ReadOptions::analysis(&settings))
            .unwrap();
    (rec, w.markers)
}

struct Streamed {
    hops: Vec<HopRow>,
    counts: Counts,
    served: ServeReport,
    reconnects: u32,
}

/// Serves `rec` with `opts` and runs a session on it to the end (as the binary does).
fn stream(rec: &ingest::Recording, opts: ServeOptions) -> Streamed {
    let config = StreamConfig {
        ingest: ingest::IngestSettings::default(),
        estimate: estimate::EstimateSettings::default(),
        live: LiveSettings::default(),
        record: None,
        client: ClientOptions {
            silence_s: 1.0,
            reconnect_s: 5.0,
        },
    };
    let mut hops = Vec::new();
    let outcome = live::stream::run(
        Source::Replay(Box::new(rec.clone()), opts),
        &config,
        &AtomicBool::new(false),
        &mut |u| match u {
            Update::Hop(h) => hops.push(*h),
            Update::Note(n) if !n.contains("lost before") => eprintln!("note: {n}"),
            _ => {}
        },
    )
    .unwrap();
    Streamed {
        hops,
        counts: outcome.summary.counts,
        served: outcome.served.unwrap(),
        reconnects: outcome.reconnects,
    }
}

/// The offline analysis of the same recording with the CoM the live path uses (markers).
fn offline(rec: &ingest::Recording) -> estimate::TrialAnalysis {
    let settings = base::Valid::new(ingest::IngestSettings {
        com: ingest::ComSource::Markers,
        ..Default::default()
    })
    .unwrap();
    let trial = ingest::trial::calibrate(rec.clone(), &settings, None).unwrap();
    estimate::analysis::analyse(&trial, &base::Valid::default()).unwrap()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn every_hop_is_reported_once_and_agrees_with_the_offline_run() {
    let (rec, _) = recording("clean", 20.0);
    let off = offline(&rec);
    let live = stream(&rec, ServeOptions::default());
    assert_eq!(
        live.counts.lost + live.counts.duplicated + live.counts.late,
        0
    );
    // Every offline contact after calibration (the first hop after quiet standing ends it)
    // but the last is a live hop, matched by touchdown within 2 ms, each once.
    let first_live = live.hops.first().expect("hops").touchdown_s;
    let end_s = rec.points.as_ref().unwrap().duration_s() - 0.05;
    let contacts: Vec<&estimate::analysis::StanceAnalysis> = off
        .stances
        .iter()
        .filter(|s| s.touchdown_s >= first_live - 0.002 && s.takeoff_s < end_s)
        .collect();
    eprintln!(
        "first live hop at {first_live:.3} s; offline {} contacts from {:.3} s",
        off.stances.len(),
        off.stances[0].touchdown_s
    );
    eprintln!(
        "live: {:?}",
        live.hops
            .iter()
            .map(|h| (h.touchdown_s * 1000.0).round())
            .collect::<Vec<_>>()
    );
    eprintln!(
        "offline: {:?}",
        off.stances
            .iter()
            .map(|h| (h.touchdown_s * 1000.0).round())
            .collect::<Vec<_>>()
    );
    assert!(contacts.len() > 40, "{} contacts", contacts.len());
    let mut errors: [Vec<f64>; 4] = Default::default();
    for c in &contacts {
        let matched: Vec<&HopRow> = live
            .hops
            .iter()
            .filter(|h| (h.touchdown_s - c.touchdown_s).abs() < 0.002)
            .collect();
        assert_eq!(
            matched.len(),
            1,
            "offline contact at {:.3} s",
            c.touchdown_s
        );
        let h = matched[0];
        assert!(
            (h.takeoff_s - c.takeoff_s).abs() < 0.002,
            "takeoff at {:.3}",
            c.takeoff_s
        );
        let (Some(m), Some(p)) = (&c.metrics, &c.profile) else {
            continue;
        };
        let k_off = mean(
            &p.stiffness_dimless
                .iter()
                .flatten()
                .copied()
                .collect::<Vec<_>>(),
        ) * off.body_weight_n
            / off.l_init_m;
        let l0_off = mean(
            &p.rest_length_linit
                .iter()
                .flatten()
                .copied()
                .collect::<Vec<_>>(),
        ) * off.l_init_m;
        let rel = |a: Option<f64>, b: f64| (a.expect("a live value") - b).abs() / b.abs();
        errors[0].push(rel(h.peak_force_bw, m.peak_force_bw));
        errors[1].push(rel(h.k_mean_n_per_m, k_off));
        errors[2].push(rel(h.l0_mean_m, l0_off));
        errors[3].push((h.contact_time_s - c.contact_time_s).abs());
    }
    let reported = live.hops.iter().filter(|h| h.takeoff_s < end_s).count();
    assert_eq!(
        reported,
        contacts.len(),
        "no hop reported that offline does not find"
    );
    let worst: Vec<f64> = errors
        .iter()
        .map(|e| e.iter().copied().fold(0.0, f64::max))
        .collect();
    eprintln!(
        "{} hops; worst live vs offline: peak force {:.2e}, K {:.2e}, L0 {:.2e} (relative), contact time {:.2e} s",
        contacts.len(),
        worst[0],
        worst[1],
        worst[2],
        worst[3]
    );
    assert!(worst[0] < 0.01 && worst[1] < 0.03 && worst[2] < 0.005 && worst[3] < 0.001);
}

#[test]
fn dropped_repeated_late_frames_and_a_lost_connection_are_counted_and_invent_no_hop() {
    let (rec, _) = recording("faults", 20.0);
    let off = offline(&rec);
    let faults = Faults {
        drop_every: 97,
        duplicate_every: 89,
        late_every: 83,
        disconnect_before: vec![2600],
        lost_on_reconnect: 15,
    };
    let live = stream(
        &rec,
        ServeOptions {
            faults,
            ..Default::default()
        },
    );
    eprintln!("served {:?}; counted {:?}", live.served, live.counts);
    assert_eq!(live.reconnects, 1);
    assert_eq!(live.counts.lost, live.served.frames_dropped);
    assert_eq!(live.counts.duplicated, live.served.frames_duplicated);
    assert_eq!(live.counts.late, live.served.frames_late);
    for h in &live.hops {
        let near = off
            .stances
            .iter()
            .any(|c| (h.touchdown_s - c.touchdown_s).abs() < 0.005);
        assert!(near, "hop at {:.3} s is no offline contact", h.touchdown_s);
    }
    let mut t: Vec<f64> = live.hops.iter().map(|h| h.touchdown_s).collect();
    t.dedup_by(|a, b| (*a - *b).abs() < 0.05);
    assert_eq!(t.len(), live.hops.len(), "a hop reported twice");
    assert!(
        live.hops.len() + 3 >= off.stances.len() - 11,
        "{} hops",
        live.hops.len()
    );
}

#[test]
fn a_force_only_stream_times_every_hop_on_the_force_alone() {
    let (mut rec, _) = recording("force-only", 20.0);
    let off = offline(&rec);
    rec.points = None;
    let live = stream(&rec, ServeOptions::default());
    let end_s = 20.0 - 0.05;
    let first = live.hops.first().expect("hops").touchdown_s;
    let contacts: Vec<&estimate::analysis::StanceAnalysis> = off
        .stances
        .iter()
        .filter(|s| s.touchdown_s >= first - 0.005 && s.takeoff_s < end_s)
        .collect();
    assert!(contacts.len() > 40, "{} contacts", contacts.len());
    let reported: Vec<&HopRow> = live.hops.iter().filter(|h| h.takeoff_s < end_s).collect();
    assert_eq!(
        reported.len(),
        contacts.len(),
        "one hop per offline contact"
    );
    let mut worst = [0.0f64; 2];
    for (h, c) in reported.iter().zip(&contacts) {
        // The edges on Fz, offline's on F∥ = F·e (the lab trial's leg leans 3°).
        worst[0] = worst[0].max((h.touchdown_s - c.touchdown_s).abs());
        worst[1] = worst[1].max((h.contact_time_s - c.contact_time_s).abs());
        assert!(
            h.k_mean_n_per_m.is_none() && h.l0_mean_m.is_none(),
            "no leg, no K(t)"
        );
        let k = h
            .k_vertical_force_n_per_m
            .expect("the force-only vertical stiffness");
        assert!((10e3..500e3).contains(&k), "{k}");
        assert!(h.peak_force_bw.is_some_and(|p| (1.5..6.0).contains(&p)));
    }
    eprintln!(
        "force only: {} hops; touchdown within {:.1} ms, contact time within {:.1} ms of offline",
        reported.len(),
        1e3 * worst[0],
        1e3 * worst[1]
    );
    assert!(worst[0] < 0.003 && worst[1] < 0.003, "{worst:?}");
}
