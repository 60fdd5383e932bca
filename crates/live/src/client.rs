//! A QTM real-time client: connects, asks for the parameters and for every frame with 3D
//! markers and force, and hands the frames on. A connection that drops (or stays silent) is
//! made again; what came back is checked to be the same stream.

use crate::params::Parameters;
use crate::protocol::{self, Frame, Packet, PacketBuffer, PacketType};
use crate::LiveError;
use std::io::Read;
use std::net::{TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How the client waits.
#[derive(Debug, Clone, Copy)]
pub struct ClientOptions {
    /// A connection silent this long is taken as lost, s.
    pub silence_s: f64,
    /// How long to keep trying to connect again after a loss, s.
    pub reconnect_s: f64,
}

impl Default for ClientOptions {
    fn default() -> Self {
        ClientOptions {
            silence_s: 3.0,
            reconnect_s: 10.0,
        }
    }
}

/// What the stream gives next.
#[derive(Debug)]
pub enum Next {
    /// A frame.
    Frame(Frame),
    /// The connection was lost and made again.
    Reconnected,
    /// The stream ended (QTM sent "no more data").
    Ended,
    /// The caller asked to stop.
    Stopped,
}

/// A connected stream.
pub struct Client {
    addr: String,
    wire: Wire,
    /// The stream's parameters.
    pub params: Parameters,
    opts: ClientOptions,
    /// Connections made again.
    pub reconnects: u32,
}

/// How often a waiting read looks at the stop flag.
const POLL: Duration = Duration::from_millis(100);

fn expect(p: Option<Packet>, kind: PacketType, what: &str) -> Result<Packet, LiveError> {
    match p {
        Some(p) if p.kind == kind => Ok(p),
        Some(p) if p.kind == PacketType::Error => Err(LiveError::Refused {
            what: what.into(),
            said: p.text(),
        }),
        Some(p) => Err(LiveError::Refused {
            what: what.into(),
            said: format!("a {:?} packet ({})", p.kind, p.text()),
        }),
        None => Err(LiveError::Refused {
            what: what.into(),
            said: "the connection closed".into(),
        }),
    }
}

/// A connection and the bytes read from it that do not yet make a packet.
struct Wire {
    stream: TcpStream,
    buffer: PacketBuffer,
}

impl Wire {
    /// The next packet within `wait` (`Ok(None)`: none complete yet); a closed connection is
    /// an error of kind `UnexpectedEof`.
    fn packet(&mut self, wait: Duration) -> Result<Option<Packet>, LiveError> {
        let until = Instant::now() + wait;
        let mut chunk = [0u8; 65536];
        loop {
            if let Some(p) = self.buffer.take_packet()? {
                return Ok(Some(p));
            }
            match self.stream.read(&mut chunk) {
                Ok(0) => return Err(std::io::Error::from(std::io::ErrorKind::UnexpectedEof).into()),
                Ok(n) => self.buffer.push(&chunk[..n]),
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock
                            | std::io::ErrorKind::TimedOut
                            | std::io::ErrorKind::Interrupted
                    ) =>
                {
                    if Instant::now() >= until {
                        return Ok(None);
                    }
                }
                Err(e) => return Err(e.into()),
            }
        }
    }

    /// A reply within the handshake's 5 s.
    fn reply(&mut self, kind: PacketType, what: &str) -> Result<Packet, LiveError> {
        let p = self.packet(Duration::from_secs(5))?;
        expect(p, kind, what)
    }
}

/// Connects and asks for the stream: the welcome, `Version`, `GetParameters General 3D Force`,
/// `StreamFrames AllFrames 3D Force`.
fn open(addr: &str) -> Result<(Wire, Parameters), LiveError> {
    let target = addr
        .to_socket_addrs()
        .map_err(|e| LiveError::Connect {
            addr: addr.into(),
            reason: e.to_string(),
        })?
        .next()
        .ok_or_else(|| LiveError::Connect {
            addr: addr.into(),
            reason: "the name resolves to no address".into(),
        })?;
    let stream = TcpStream::connect_timeout(&target, Duration::from_secs(3)).map_err(|e| {
        LiveError::Connect {
            addr: addr.into(),
            reason: e.to_string(),
        }
    })?;
    stream.set_nodelay(true)?;
    stream.set_read_timeout(Some(POLL))?;
    let mut w = Wire {
        stream,
        buffer: PacketBuffer::default(),
    };
    w.reply(PacketType::Command, "the welcome")?;
    protocol::write_text(
        &mut w.stream,
        PacketType::Command,
        &format!("Version {}", protocol::VERSION),
    )?;
    w.reply(PacketType::Command, "Version")?;
    protocol::write_text(
        &mut w.stream,
        PacketType::Command,
        "GetParameters General 3D Force",
    )?;
    let xml = w.reply(PacketType::Xml, "GetParameters")?;
    let params = Parameters::from_xml(&xml.text())?;
    protocol::write_text(
        &mut w.stream,
        PacketType::Command,
        "StreamFrames AllFrames 3D Force",
    )?;
    Ok((w, params))
}

impl Client {
    /// Connects to `addr` (`HOST` or `HOST:PORT`; the port defaults to QTM's 22223).
    pub fn connect(addr: &str, opts: ClientOptions) -> Result<Client, LiveError> {
        let addr = if addr
            .rsplit_once(':')
            .is_some_and(|(_, p)| p.parse::<u16>().is_ok())
        {
            addr.to_string()
        } else {
            format!("{addr}:{}", protocol::DEFAULT_PORT)
        };
        let (wire, params) = open(&addr)?;
        Ok(Client {
            addr,
            wire,
            params,
            opts,
            reconnects: 0,
        })
    }

    /// The next frame (or end, or stop); reconnects when the connection is lost.
    pub fn next(&mut self, stop: &AtomicBool) -> Result<Next, LiveError> {
        let quiet_since = Instant::now();
        loop {
            if stop.load(Ordering::Relaxed) {
                let _ = protocol::write_text(
                    &mut self.wire.stream,
                    PacketType::Command,
                    "StreamFrames Stop",
                );
                return Ok(Next::Stopped);
            }
            let lost = match self.wire.packet(POLL) {
                Ok(Some(p)) => match p.kind {
                    PacketType::Data => {
                        return Ok(Next::Frame(protocol::decode_frame(&p.payload)?))
                    }
                    PacketType::NoMoreData => return Ok(Next::Ended),
                    PacketType::Error => {
                        return Err(LiveError::Refused {
                            what: "the stream".into(),
                            said: p.text(),
                        })
                    }
                    _ => false,
                },
                Ok(None) => quiet_since.elapsed().as_secs_f64() > self.opts.silence_s,
                Err(LiveError::Io(_)) => true,
                Err(e) => return Err(e),
            };
            if lost {
                self.reconnect(stop)?;
                return Ok(Next::Reconnected);
            }
        }
    }

    /// Connects again within `reconnect_s`; the parameters must be the same.
    fn reconnect(&mut self, stop: &AtomicBool) -> Result<(), LiveError> {
        let until = Instant::now() + Duration::from_secs_f64(self.opts.reconnect_s);
        loop {
            if stop.load(Ordering::Relaxed) {
                return Err(LiveError::Lost {
                    addr: self.addr.clone(),
                    reason: "stopped while reconnecting".into(),
                });
            }
            match open(&self.addr) {
                Ok((wire, params)) => {
                    if params != self.params {
                        return Err(LiveError::Lost {
                            addr: self.addr.clone(),
                            reason: "the stream came back with other parameters (markers, plates or rates changed)".into(),
                        });
                    }
                    self.wire = wire;
                    self.reconnects += 1;
                    return Ok(());
                }
                Err(e) if Instant::now() >= until => {
                    return Err(LiveError::Lost {
                        addr: self.addr.clone(),
                        reason: format!(
                            "no connection again within {} s: {e}",
                            self.opts.reconnect_s
                        ),
                    })
                }
                Err(_) => std::thread::sleep(Duration::from_millis(200)),
            }
        }
    }
}
