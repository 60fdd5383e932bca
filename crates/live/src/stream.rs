//! A whole live session: connect (to QTM, or to a replay server started here on a local
//! socket), analyse frame by frame, and finish, handing each update to the caller as it comes.
//! The binary and the Python module both run this on a worker thread and print (or call back)
//! on theirs.

use crate::client::{Client, ClientOptions, Next};
use crate::server::{serve, Replay, ServeOptions, ServeReport};
use crate::session::{LiveSettings, Session, Summary, Update};
use crate::LiveError;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Where the frames come from.
pub enum Source {
    /// QTM's real-time server, `HOST` or `HOST:PORT`.
    Qtm(String),
    /// A recording played through the protocol on a local socket.
    Replay(Box<ingest::Recording>, ServeOptions),
}

/// What a session is run with.
#[derive(Debug, Clone)]
pub struct StreamConfig {
    /// Calibration settings.
    pub ingest: ingest::IngestSettings,
    /// Estimate settings.
    pub estimate: estimate::EstimateSettings,
    /// Live settings.
    pub live: LiveSettings,
    /// Folder and file stem for the trial written from the stream (`None`: none).
    pub record: Option<(PathBuf, String)>,
    /// How the client waits.
    pub client: ClientOptions,
}

/// A trial file (any format legspring reads) as the recording a replay plays.
pub fn read_replay(
    path: &std::path::Path,
    ingest: &ingest::IngestSettings,
) -> Result<ingest::Recording, LiveError> {
    let files = ingest::TrialFiles::discover(path)?;
    Ok(ingest::formats::read_recording(
        &files,
        &ingest::formats::ReadOptions::analysis(ingest),
    )?)
}

/// How a session ended.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The session's summary.
    pub summary: Summary,
    /// Connections made again.
    pub reconnects: u32,
    /// What the replay server did (replays only).
    pub served: Option<ServeReport>,
}

/// Runs a session to the end of the stream (or until `stop`), calling `on` with each update.
/// When the stream fails midway, what was seen is still written before the error returns.
pub fn run(
    source: Source,
    config: &StreamConfig,
    stop: &AtomicBool,
    on: &mut dyn FnMut(Update),
) -> Result<Outcome, LiveError> {
    // The replay server ends with the session (a stopped one too), not 10 s later.
    let session_over = AtomicBool::new(false);
    std::thread::scope(|scope| {
        let (addr, server) = match source {
            Source::Qtm(addr) => (addr, None),
            Source::Replay(rec, options) => {
                let replay = Replay::of(&rec)?;
                let listener = std::net::TcpListener::bind("127.0.0.1:0")?;
                let addr = listener.local_addr()?.to_string();
                let over = &session_over;
                let handle = scope.spawn(move || serve(&listener, &replay, &options, over));
                (addr, Some(handle))
            }
        };
        let result = session(&addr, config, stop, on);
        session_over.store(true, std::sync::atomic::Ordering::Relaxed);
        let served = server.and_then(|h| h.join().ok());
        result.map(|(summary, reconnects)| Outcome {
            summary,
            reconnects,
            served,
        })
    })
}

fn session(
    addr: &str,
    config: &StreamConfig,
    stop: &AtomicBool,
    on: &mut dyn FnMut(Update),
) -> Result<(Summary, u32), LiveError> {
    let mut client = Client::connect(addr, config.client)?;
    let p = &client.params;
    on(Update::Note(format!(
        "connected to {addr}: {} markers at {} Hz, {} plate(s) at {} Hz",
        p.labels.len(),
        p.frame_rate_hz,
        p.plates.len(),
        p.plates.first().map_or(0.0, |p| p.rate_hz)
    )));
    let mut session = Session::new(
        client.params.clone(),
        &config.ingest,
        &config.estimate,
        config.live.clone(),
        config
            .record
            .as_ref()
            .map(|(d, s)| (d.as_path(), s.as_str())),
    )?;
    let failed = loop {
        match client.next(stop) {
            Ok(Next::Frame(f)) => match session.push(f, Instant::now()) {
                Ok(updates) => updates.into_iter().for_each(&mut *on),
                Err(e) => break Some(e),
            },
            Ok(Next::Reconnected) => on(Update::Note(
                "the connection was lost and made again".into(),
            )),
            Ok(Next::Ended | Next::Stopped) => break None,
            Err(e) => break Some(e),
        }
    };
    let (rest, summary) = session.finish()?;
    rest.into_iter().for_each(&mut *on);
    match failed {
        Some(e) => {
            if let Some(r) = &summary.recorded {
                on(Update::Note(format!(
                    "what was seen before the failure is in {}",
                    r.markers.display()
                )));
            }
            Err(e)
        }
        None => Ok((summary, client.reconnects)),
    }
}
