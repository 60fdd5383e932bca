//! `legspring live --replay`: the sample's 3.6 Hz trial streamed through the QTM protocol on a
//! local socket gives one line and one CSV row per hop, and the stream it writes is a trial
//! `run` analyses again with the same hops.

use crate::common::{legspring_ok, tmp};

#[test]
fn a_replayed_trial_gives_a_row_per_hop_and_a_trial_run_reads_again() {
    let dir = tmp("live");
    let csv = dir.join("hops.csv");
    let rec = dir.join("rec");
    let out = legspring_ok(&[
        "live",
        "--replay",
        "data/sample/S02/S02_3.6_1.tsv.gz",
        "--fast",
        "--csv",
        csv.to_str().unwrap(),
        "--out",
        rec.to_str().unwrap(),
    ]);
    let lines = String::from_utf8_lossy(&out.stdout);
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(log.contains("calibrated at"), "{log}");
    let mut r = csv::Reader::from_path(&csv).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(&header[..2], ["touchdown_s", "takeoff_s"]);
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(
        rows.len(),
        lines.lines().filter(|l| l.starts_with("hop")).count()
    );
    assert!(rows.len() > 40, "{} hops", rows.len());
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let td: Vec<f64> = rows
        .iter()
        .map(|x| x[col("touchdown_s")].parse().unwrap())
        .collect();
    assert!(
        td.windows(2).all(|w| w[1] - w[0] > 0.2),
        "hops in order, none twice"
    );
    for x in &rows {
        let k: f64 = x[col("k_mean_n_per_m")].parse().unwrap();
        assert!((10e3..200e3).contains(&k), "K {k} N/m");
    }
    let main = std::fs::read_dir(&rec)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| !p.to_string_lossy().contains("_f_"))
        .unwrap();
    let again = dir.join("again");
    legspring_ok(&[
        "run",
        main.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
        "--set",
        "ingest.com=markers",
    ]);
    let mut s = csv::Reader::from_path(again.join("stances.csv")).unwrap();
    let h: Vec<String> = s.headers().unwrap().iter().map(String::from).collect();
    let (t, rej) = (
        h.iter().position(|x| x == "touchdown_s").unwrap(),
        h.iter().position(|x| x == "rejected_reason").unwrap(),
    );
    let offline: Vec<f64> = s
        .records()
        .map(|x| x.unwrap())
        .filter(|x| x[rej].is_empty())
        .map(|x| x[t].parse().unwrap())
        .collect();
    for o in &offline {
        assert!(
            td.iter().any(|l| (l - o).abs() < 0.002),
            "offline hop at {o} s not live"
        );
    }
}

/// Ctrl-C during a replay at recorded speed: the stream stops within a second, the summary is
/// said, and what was seen is a trial (of about the 5 s streamed).
#[test]
fn ctrl_c_stops_a_live_stream_at_once_and_writes_what_was_seen() {
    let dir = tmp("live-ctrl-c");
    let rec = dir.join("rec");
    let child = crate::common::bin()
        .args([
            "live",
            "--replay",
            "data/sample/S02/S02_3.6_1.tsv.gz",
            "--out",
        ])
        .arg(&rec)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_secs(5));
    let sent = std::time::Instant::now();
    // SAFETY: kill(2) on our own child's pid with SIGINT; no memory is involved.
    let sent_ok = unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) } == 0;
    assert!(sent_ok, "SIGINT not sent");
    let out = child.wait_with_output().unwrap();
    let took = sent.elapsed().as_secs_f64();
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{log}");
    assert!(took < 1.0, "{took:.2} s after Ctrl-C");
    assert!(log.contains(" hops; frames received"), "{log}");
    let main = std::fs::read_dir(&rec)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| !p.to_string_lossy().contains("_f_"))
        .unwrap();
    let text = std::fs::read_to_string(main).unwrap();
    let frames: usize = text
        .lines()
        .next()
        .unwrap()
        .split('\t')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    assert!((200 * 4..200 * 7).contains(&frames), "{frames} frames");
}
