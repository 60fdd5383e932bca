//! `legspring live`: runs the live session (`live::stream::run`) on a worker thread; this
//! thread prints and writes the CSV, so a slow terminal never holds up the stream.

use crate::cli::LiveArgs;
use anyhow::{Context, Result};
use live::server::ServeOptions;
use live::session::{HopRow, Update};
use live::stream::{Source, StreamConfig};
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::{mpsc, Arc};

/// `legspring live`.
pub fn live_cmd(a: LiveArgs) -> Result<ExitCode> {
    let settings = pipeline::run::build_settings(a.settings.config.as_deref(), &a.settings.set)?;
    let stop = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGINT, Arc::clone(&stop))
        .context("installing the Ctrl-C handler")?;
    let source = match (&a.qtm, &a.replay) {
        (Some(q), _) => Source::Qtm(q.clone()),
        (None, Some(file)) => {
            let rec = live::stream::read_replay(file, &settings.ingest)?;
            let options = ServeOptions {
                speed: (!a.fast).then_some(a.speed.unwrap_or(1.0)),
                repeat: a.repeat as u32,
                ..ServeOptions::default()
            };
            if let Some(addr) = &a.serve {
                return serve_only(&rec, addr, &options, &stop);
            }
            Source::Replay(Box::new(rec), options)
        }
        (None, None) => anyhow::bail!("give --qtm HOST[:PORT] or --replay FILE"),
    };
    let stem = live::record::session_stem();
    let config = StreamConfig {
        ingest: (*settings.ingest).clone(),
        estimate: (*settings.estimate).clone(),
        live: (*settings.live).clone(),
        record: Some((a.out.clone(), stem)),
        client: Default::default(),
    };
    let mut csv = a
        .csv
        .as_ref()
        .map(|p| csv::Writer::from_path(p).with_context(|| format!("--csv {}", p.display())))
        .transpose()?;
    let (tx, rx) = mpsc::channel();
    let worker = {
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || {
            live::stream::run(source, &config, &stop, &mut |u| {
                let _ = tx.send(u);
            })
        })
    };
    let mut latencies = Vec::new();
    for u in rx {
        match u {
            Update::Calibrated(c) => crate::say!(
                "legspring: calibrated at {:.1} s ({}): body weight {:.1} N ({:.1} kg), {}",
                c.at_s,
                c.source,
                c.body_weight_n,
                c.body_mass_kg,
                c.l_init_m
                    .map_or("force only: no leg, so no K or L0".into(), |l| format!(
                        "l_init {l:.3} m"
                    ))
            ),
            Update::Note(n) => crate::say!("legspring: {n}"),
            Update::Hop(h) => {
                crate::tell!("{}", hop_line(&h));
                latencies.push(h.latency_ms);
                if let (Some(w), Some(p)) = (csv.as_mut(), a.csv.as_ref()) {
                    w.serialize(&*h)
                        .and_then(|()| w.flush().map_err(Into::into))
                        .with_context(|| format!("--csv {}", p.display()))?;
                }
            }
        }
    }
    let outcome = worker
        .join()
        .map_err(|_| anyhow::anyhow!("internal error: the stream's thread panicked"))??;
    let (summary, c) = (&outcome.summary, outcome.summary.counts);
    latencies.sort_by(f64::total_cmp);
    let pick = |q: f64| {
        latencies
            .get(((latencies.len() as f64 - 1.0) * q).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    crate::say!(
        "legspring: {} hops; frames received {}, lost {}, repeated {}, late {}; {} reconnection(s); latency median {:.1} ms, 95 % {:.1} ms, max {:.1} ms",
        summary.hops, c.received, c.lost, c.duplicated, c.late, outcome.reconnects, pick(0.5), pick(0.95), pick(1.0)
    );
    if let Some(r) = &summary.recorded {
        let again = if summary
            .calibration
            .as_ref()
            .is_some_and(|c| c.l_init_m.is_none())
        {
            "--set ingest.com=force --set ingest.l_init_m=<standing CoM height, m>"
        } else {
            "--set ingest.com=markers"
        };
        crate::say!(
            "legspring: the stream is in {} (analyse it again: legspring run {} {again})",
            r.markers.display(),
            r.markers.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// `--serve`: the replay on `addr` for another client, until its stream ends.
fn serve_only(
    rec: &ingest::Recording,
    addr: &str,
    options: &ServeOptions,
    stop: &AtomicBool,
) -> Result<ExitCode> {
    let replay = live::server::Replay::of(rec)?;
    let listener = std::net::TcpListener::bind(addr).with_context(|| format!("--serve {addr}"))?;
    crate::say!(
        "legspring: serving {} on {} (QTM real-time protocol {}, {} frames)",
        rec.source.display(),
        listener.local_addr()?,
        live::protocol::VERSION,
        replay.frames.len()
    );
    let r = live::server::serve(&listener, &replay, options, stop);
    crate::say!(
        "legspring: served {} frames over {} connection(s)",
        r.frames_sent,
        r.connections
    );
    Ok(ExitCode::SUCCESS)
}

/// One hop as a terminal line.
fn hop_line(h: &HopRow) -> String {
    let num = |v: Option<f64>, scale: f64, unit: &str, decimals: usize| match v {
        Some(v) => format!("{:.*} {unit}", decimals, v * scale),
        None => format!("– {unit}"),
    };
    format!(
        "hop {:>4}  td {:8.3} s  tc {:.3} s  tf {}  {}  peak {}  K {}  L0 {}  k_vert {}{}{}",
        h.hop,
        h.touchdown_s,
        h.contact_time_s,
        num(h.flight_before_s, 1.0, "s", 3),
        num(h.hop_frequency_hz, 1.0, "Hz", 2),
        num(h.peak_force_bw, 1.0, "BW", 2),
        num(h.k_mean_n_per_m, 1e-3, "kN/m", 1),
        num(h.l0_mean_m, 1.0, "m", 3),
        num(h.k_vertical_force_n_per_m, 1e-3, "kN/m", 1),
        match (h.qc_hop_like.as_str(), h.qc_contact_time.as_str()) {
            ("fail", _) | (_, "fail") => format!(
                "  QC hop_like {} contact_time {}",
                h.qc_hop_like, h.qc_contact_time
            ),
            _ => String::new(),
        },
        if h.rejected.is_empty() {
            String::new()
        } else {
            format!("  ({})", h.rejected)
        }
    )
}
