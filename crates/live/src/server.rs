//! A QTM real-time server that plays a recording (any format legspring reads) through the
//! protocol: `legspring live --replay` and the tests' mock QTM. It answers the handshake and
//! `GetParameters`, then streams every frame on `StreamFrames`, at the recorded pace (times a
//! speed) or as fast as the client reads, and can drop, repeat, delay frames and cut the
//! connection on purpose.

use crate::params::{Parameters, PlateParams};
use crate::protocol::{self, Frame, PacketType, PlateSamples};
use crate::LiveError;
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Force samples per frame of a replayed recording without markers.
pub const FORCE_ONLY_SAMPLES_PER_FRAME: usize = 10;

/// A recording cut into camera frames.
pub struct Replay {
    /// The stream's parameters.
    pub params: Parameters,
    /// Every frame, in order (numbers from 1).
    pub frames: Vec<Frame>,
}

impl Replay {
    /// Cuts a recording into frames at its marker rate (a force-only one into frames of
    /// [`FORCE_ONLY_SAMPLES_PER_FRAME`] samples); each plate's rate must be a whole multiple of
    /// the frame rate (QTM streams a whole number of force samples per camera frame).
    pub fn of(rec: &ingest::Recording) -> Result<Replay, LiveError> {
        let name = rec.source.display().to_string();
        let first = rec.plates.first().ok_or_else(|| LiveError::Input {
            what: name.clone(),
            reason: "it has no force plate".into(),
        })?;
        let no_points = ingest::MarkerData {
            path: rec.source.clone(),
            rate_hz: first.rate_hz / FORCE_ONLY_SAMPLES_PER_FRAME as f64,
            names: Vec::new(),
            positions_m: Vec::new(),
        };
        let points = rec.points.as_ref().unwrap_or(&no_points);
        let rate = points.rate_hz;
        let mut per_frame = Vec::new();
        for p in &rec.plates {
            let k = p.rate_hz / rate;
            if (k - k.round()).abs() > 1e-9 || k.round() < 1.0 {
                return Err(LiveError::Input {
                    what: name.clone(),
                    reason: format!(
                        "plate {} samples at {} Hz, not a whole multiple of the {rate} Hz marker rate",
                        p.name, p.rate_hz
                    ),
                });
            }
            per_frame.push(k.round() as usize);
        }
        let frames = rec
            .plates
            .iter()
            .zip(&per_frame)
            .map(|(p, &k)| p.samples() / k)
            .fold(usize::MAX, usize::min);
        let frames = if points.names.is_empty() {
            frames
        } else {
            frames.min(points.frames())
        };
        let cops: Vec<Vec<Option<ingest::Vec3>>> = rec
            .plates
            .iter()
            .map(|p| {
                (0..p.samples())
                    .map(|i| p.geometry.cop_plate(p.force_n[i], p.moment_nm[i], 20.0))
                    .collect()
            })
            .collect();
        let frames = (0..frames)
            .map(|f| Frame {
                timestamp_us: (f as f64 / rate * 1e6).round() as i64,
                number: f as u32 + 1,
                markers_mm: points
                    .positions_m
                    .iter()
                    .map(|m| match m[f] {
                        Some(p) => p.map(|x| (x * 1000.0) as f32),
                        None => [f32::NAN; 3],
                    })
                    .collect(),
                plates: rec
                    .plates
                    .iter()
                    .zip(&per_frame)
                    .zip(&cops)
                    .enumerate()
                    .map(|(j, ((p, &k), cop))| PlateSamples {
                        id: j as i32 + 1,
                        first_sample: (f * k) as i32,
                        samples: (f * k..(f + 1) * k)
                            .map(|i| {
                                let (fo, mo) = (p.force_n[i], p.moment_nm[i]);
                                let c = cop[i].unwrap_or([0.0; 3]).map(|x| x * 1000.0);
                                [fo[0], fo[1], fo[2], mo[0], mo[1], mo[2], c[0], c[1], c[2]]
                                    .map(|x| x as f32)
                            })
                            .collect(),
                    })
                    .collect(),
            })
            .collect();
        let params = Parameters {
            frame_rate_hz: rate,
            labels: points.names.clone(),
            plates: rec
                .plates
                .iter()
                .enumerate()
                .map(|(j, p)| PlateParams {
                    id: j as i32 + 1,
                    name: p.name.clone(),
                    kind: p.kind.clone(),
                    rate_hz: p.rate_hz,
                    corners_m: p.geometry.corners_m,
                    origin_m: p.geometry.origin_m,
                })
                .collect(),
        };
        Ok(Replay { params, frames })
    }
}

/// Frames the server mistreats on purpose (each `every` counts frame numbers; 0 is never).
#[derive(Debug, Clone, Default)]
pub struct Faults {
    /// Leave out every n-th frame.
    pub drop_every: u32,
    /// Send every n-th frame twice.
    pub duplicate_every: u32,
    /// Send every n-th frame after the one that follows it.
    pub late_every: u32,
    /// Close the connection once before each of these frame numbers; the frames of the
    /// following `lost_on_reconnect` are lost, as a real QTM goes on while a client is away.
    pub disconnect_before: Vec<u32>,
    /// Frames lost at each disconnection.
    pub lost_on_reconnect: u32,
}

/// How a replay is served.
#[derive(Debug, Clone, Default)]
pub struct ServeOptions {
    /// `None`: as fast as the client reads; `Some(x)`: x times the recorded pace.
    pub speed: Option<f64>,
    /// Frames to mistreat.
    pub faults: Faults,
    /// Times the recording is played one after the other (frame numbers go on; 0 is once).
    pub repeat: u32,
}

/// What a server did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ServeReport {
    /// Frames written (duplicates counted twice).
    pub frames_sent: u64,
    /// Frames left out on purpose (dropped, and lost at disconnections).
    pub frames_dropped: u64,
    /// Frames sent twice.
    pub frames_duplicated: u64,
    /// Frames sent after their successor.
    pub frames_late: u64,
    /// Connections served.
    pub connections: u32,
}

/// Serves `replay` on `listener` until every frame is sent, the client goes away for good (no
/// new connection within 10 s of a lost one), or `stop` is set.
pub fn serve(
    listener: &TcpListener,
    replay: &Replay,
    opts: &ServeOptions,
    stop: &AtomicBool,
) -> ServeReport {
    let mut report = ServeReport::default();
    let n = replay.frames.len() as u64 * u64::from(opts.repeat.max(1));
    let mut next: u64 = 0;
    let mut cuts: Vec<u32> = opts.faults.disconnect_before.clone();
    cuts.sort_unstable();
    let started = Instant::now();
    let _ = listener.set_nonblocking(true);
    while next < n && !stop.load(Ordering::Relaxed) {
        let Some(stream) = accept_within(listener, Duration::from_secs(10), stop) else {
            break;
        };
        report.connections += 1;
        let mut conn = Connection {
            stream,
            replay,
            opts,
            started,
            stop,
        };
        match conn.run(&mut next, n, &mut cuts, &mut report) {
            Ok(true) => break,
            Ok(false) | Err(_) => {
                let lost = u64::from(opts.faults.lost_on_reconnect).min(n - next);
                report.frames_dropped += lost;
                next += lost;
            }
        }
    }
    report
}

fn accept_within(listener: &TcpListener, wait: Duration, stop: &AtomicBool) -> Option<TcpStream> {
    let until = Instant::now() + wait;
    while Instant::now() < until && !stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((s, _)) => {
                let _ = s.set_nonblocking(false);
                let _ = s.set_nodelay(true);
                return Some(s);
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(5))
            }
            Err(_) => return None,
        }
    }
    None
}

struct Connection<'a> {
    stream: TcpStream,
    replay: &'a Replay,
    opts: &'a ServeOptions,
    started: Instant,
    stop: &'a AtomicBool,
}

impl Connection<'_> {
    /// Answers commands, then streams from frame `next`. `Ok(true)`: the stream ended (all
    /// frames sent); `Ok(false)`: cut on purpose; `Err`: the client went away.
    fn run(
        &mut self,
        next: &mut u64,
        n: u64,
        cuts: &mut Vec<u32>,
        report: &mut ServeReport,
    ) -> std::io::Result<bool> {
        protocol::write_text(
            &mut self.stream,
            PacketType::Command,
            "QTM RT Interface connected",
        )?;
        loop {
            let Some(p) = protocol::read_packet(&mut self.stream).map_err(std::io::Error::other)?
            else {
                return Err(std::io::ErrorKind::UnexpectedEof.into());
            };
            let text = p.text();
            let word = text
                .split_whitespace()
                .next()
                .unwrap_or("")
                .to_ascii_lowercase();
            match word.as_str() {
                "version" => protocol::write_text(
                    &mut self.stream,
                    PacketType::Command,
                    &format!("Version set to {}", protocol::VERSION),
                )?,
                "getparameters" => protocol::write_text(
                    &mut self.stream,
                    PacketType::Xml,
                    &self.replay.params.to_xml(),
                )?,
                "streamframes" => break,
                _ => protocol::write_text(
                    &mut self.stream,
                    PacketType::Error,
                    &format!("Parse error: {text}"),
                )?,
            }
        }
        let len = self.replay.frames.len() as u64;
        let f = &self.opts.faults;
        let hit = |every: u32, number: u64| every > 0 && number.is_multiple_of(u64::from(every));
        let mut held: Option<Frame> = None;
        while *next < n {
            if self.stop.load(Ordering::Relaxed) {
                return Ok(true);
            }
            let number = *next + 1;
            if cuts.first().is_some_and(|&c| u64::from(c) <= number) {
                cuts.remove(0);
                return Ok(false);
            }
            *next += 1;
            if hit(f.drop_every, number) {
                report.frames_dropped += 1;
                continue;
            }
            let base = &self.replay.frames[((number - 1) % len) as usize];
            let frame = Frame {
                number: number as u32,
                timestamp_us: ((number - 1) as f64 / self.replay.params.frame_rate_hz * 1e6).round()
                    as i64,
                ..base.clone()
            };
            self.pace(frame.timestamp_us);
            if hit(f.late_every, number) && held.is_none() && number < n {
                held = Some(frame);
                report.frames_late += 1;
                continue;
            }
            self.send(&frame, report)?;
            if hit(f.duplicate_every, number) {
                self.send(&frame, report)?;
                report.frames_duplicated += 1;
            }
            if let Some(h) = held.take() {
                self.send(&h, report)?;
            }
        }
        if let Some(h) = held.take() {
            self.send(&h, report)?;
        }
        protocol::write_packet(&mut self.stream, PacketType::NoMoreData, &[])?;
        // Let the client read to the end before the socket closes.
        let _ = self.stream.set_read_timeout(Some(Duration::from_secs(2)));
        let _ = protocol::read_packet(&mut self.stream);
        Ok(true)
    }

    fn send(&mut self, frame: &Frame, report: &mut ServeReport) -> std::io::Result<()> {
        protocol::write_packet(
            &mut self.stream,
            PacketType::Data,
            &protocol::encode_frame(frame),
        )?;
        report.frames_sent += 1;
        Ok(())
    }

    /// Waits until the frame's time at the chosen speed.
    fn pace(&self, timestamp_us: i64) {
        if let Some(speed) = self.opts.speed {
            let due = Duration::from_secs_f64(timestamp_us as f64 / 1e6 / speed);
            if let Some(wait) = due.checked_sub(self.started.elapsed()) {
                std::thread::sleep(wait);
            }
        }
    }
}
