//! The QTM real-time protocol as far as legspring speaks it (version 1.25, little-endian, the
//! byte order of QTM's port 22223): framed packets, the text commands, and the data frames'
//! 3D and force components.
//!
//! A packet is a 4-byte size (the whole packet, header included), a 4-byte type, then the
//! payload. A data payload is an 8-byte timestamp (µs), a 4-byte frame number, a 4-byte
//! component count, then each component as a 4-byte size (header included), a 4-byte type and
//! its body. The 3D body (type 1) is the marker count, two 2-byte drop rates, then x, y, z per
//! marker as 32-bit floats in mm (NaN where the marker is missing). The force body (type 4) is
//! the plate count, then per plate its id, its sample count in this frame and the number of its
//! first sample, then per sample force (N), moment (N·m) and application point (mm), nine
//! 32-bit floats, in the plate's coordinates.

use std::io::{Read, Write};

/// QTM's port for little-endian clients.
pub const DEFAULT_PORT: u16 = 22223;
/// Protocol version asked for.
pub const VERSION: &str = "1.25";
/// Largest packet read (a frame of 500 markers and 4 plates at 20 samples is ≈ 9 KB; the
/// parameters XML of a large lab ≈ 1 MB): a longer size field is a broken stream.
pub const MAX_PACKET_BYTES: u32 = 16 << 20;
/// Packet header: size and type.
const HEADER_BYTES: u32 = 8;
/// Component type of labelled 3D markers.
const COMPONENT_3D: u32 = 1;
/// Component type of force data.
const COMPONENT_FORCE: u32 = 4;

/// Packet types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PacketType {
    /// An error text.
    Error,
    /// A command or its text response.
    Command,
    /// Parameters as XML.
    Xml,
    /// One frame.
    Data,
    /// The stream has ended (a measurement stopped, a file played out).
    NoMoreData,
    /// An event (one byte).
    Event,
    /// A type legspring does not use (C3D file, discovery, QTM file).
    Other(u32),
}

impl PacketType {
    fn code(self) -> u32 {
        match self {
            PacketType::Error => 0,
            PacketType::Command => 1,
            PacketType::Xml => 2,
            PacketType::Data => 3,
            PacketType::NoMoreData => 4,
            PacketType::Event => 6,
            PacketType::Other(c) => c,
        }
    }
    fn of(code: u32) -> PacketType {
        match code {
            0 => PacketType::Error,
            1 => PacketType::Command,
            2 => PacketType::Xml,
            3 => PacketType::Data,
            4 => PacketType::NoMoreData,
            6 => PacketType::Event,
            c => PacketType::Other(c),
        }
    }
}

/// What is wrong with a stream.
#[derive(Debug, thiserror::Error)]
pub enum ProtocolError {
    /// The connection failed or closed.
    #[error("connection: {0}")]
    Io(#[from] std::io::Error),
    /// A packet is not what the protocol allows.
    #[error("packet {what}: expected {expected}, found {found}")]
    Malformed {
        /// Which part.
        what: &'static str,
        /// What the protocol allows.
        expected: String,
        /// What came.
        found: String,
    },
}

fn malformed(
    what: &'static str,
    expected: impl Into<String>,
    found: impl ToString,
) -> ProtocolError {
    ProtocolError::Malformed {
        what,
        expected: expected.into(),
        found: found.to_string(),
    }
}

/// One packet.
#[derive(Debug, Clone, PartialEq)]
pub struct Packet {
    /// Its type.
    pub kind: PacketType,
    /// Its payload.
    pub payload: Vec<u8>,
}

impl Packet {
    /// The payload as text, without the terminating NUL.
    pub fn text(&self) -> String {
        let end = self
            .payload
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(self.payload.len());
        String::from_utf8_lossy(&self.payload[..end]).into_owned()
    }
}

/// Writes one packet.
pub fn write_packet(w: &mut impl Write, kind: PacketType, payload: &[u8]) -> std::io::Result<()> {
    let mut b = Vec::with_capacity(payload.len() + HEADER_BYTES as usize);
    b.extend_from_slice(&(payload.len() as u32 + HEADER_BYTES).to_le_bytes());
    b.extend_from_slice(&kind.code().to_le_bytes());
    b.extend_from_slice(payload);
    w.write_all(&b)
}

/// Writes a text packet (a command, its response, an error), NUL-terminated.
pub fn write_text(w: &mut impl Write, kind: PacketType, text: &str) -> std::io::Result<()> {
    let mut b = text.as_bytes().to_vec();
    b.push(0);
    write_packet(w, kind, &b)
}

/// Reads one packet; `None` when the stream closes cleanly between packets.
pub fn read_packet(r: &mut impl Read) -> Result<Option<Packet>, ProtocolError> {
    let mut header = [0u8; 8];
    let mut got = 0;
    while got < header.len() {
        match r.read(&mut header[got..]) {
            Ok(0) if got == 0 => return Ok(None),
            Ok(0) => return Err(std::io::Error::from(std::io::ErrorKind::UnexpectedEof).into()),
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e.into()),
        }
    }
    let size = u32::from_le_bytes([header[0], header[1], header[2], header[3]]);
    let kind = PacketType::of(u32::from_le_bytes([
        header[4], header[5], header[6], header[7],
    ]));
    if !(HEADER_BYTES..=MAX_PACKET_BYTES).contains(&size) {
        return Err(malformed(
            "size",
            format!("{HEADER_BYTES} to {MAX_PACKET_BYTES} bytes"),
            size,
        ));
    }
    let mut payload = vec![0u8; (size - HEADER_BYTES) as usize];
    r.read_exact(&mut payload)?;
    Ok(Some(Packet { kind, payload }))
}

/// Bytes read so far, cut into packets as they complete (a read that times out mid-packet
/// keeps what it got).
#[derive(Debug, Default)]
pub struct PacketBuffer {
    buf: Vec<u8>,
}

impl PacketBuffer {
    /// Adds bytes read from the stream.
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// The next complete packet, if the bytes hold one.
    pub fn take_packet(&mut self) -> Result<Option<Packet>, ProtocolError> {
        if self.buf.len() < HEADER_BYTES as usize {
            return Ok(None);
        }
        let size = u32::from_le_bytes([self.buf[0], self.buf[1], self.buf[2], self.buf[3]]);
        if !(HEADER_BYTES..=MAX_PACKET_BYTES).contains(&size) {
            return Err(malformed(
                "size",
                format!("{HEADER_BYTES} to {MAX_PACKET_BYTES} bytes"),
                size,
            ));
        }
        if self.buf.len() < size as usize {
            return Ok(None);
        }
        let kind = PacketType::of(u32::from_le_bytes([
            self.buf[4],
            self.buf[5],
            self.buf[6],
            self.buf[7],
        ]));
        let payload = self.buf[HEADER_BYTES as usize..size as usize].to_vec();
        self.buf.drain(..size as usize);
        Ok(Some(Packet { kind, payload }))
    }
}

/// One plate's samples within a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateSamples {
    /// The plate's id (1-based, as in the parameters).
    pub id: i32,
    /// The number of its first sample in this frame (the plate's running sample counter).
    pub first_sample: i32,
    /// Per sample: force (N), moment (N·m), application point (mm), plate coordinates.
    pub samples: Vec<[f32; 9]>,
}

/// One data frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Frame {
    /// Capture time, µs.
    pub timestamp_us: i64,
    /// Camera frame number.
    pub number: u32,
    /// Labelled markers, mm, in the parameters' label order (NaN: missing).
    pub markers_mm: Vec<[f32; 3]>,
    /// Force plates.
    pub plates: Vec<PlateSamples>,
}

/// A data payload of a frame (the components legspring asks for: 3D, then force).
pub fn encode_frame(f: &Frame) -> Vec<u8> {
    let mut b = Vec::with_capacity(64 + 12 * f.markers_mm.len() + 40 * f.plates.len());
    b.extend_from_slice(&f.timestamp_us.to_le_bytes());
    b.extend_from_slice(&f.number.to_le_bytes());
    b.extend_from_slice(&2u32.to_le_bytes());
    let mut body = Vec::new();
    body.extend_from_slice(&(f.markers_mm.len() as u32).to_le_bytes());
    body.extend_from_slice(&[0u8; 4]);
    for m in &f.markers_mm {
        for x in m {
            body.extend_from_slice(&x.to_le_bytes());
        }
    }
    push_component(&mut b, COMPONENT_3D, &body);
    body.clear();
    body.extend_from_slice(&(f.plates.len() as u32).to_le_bytes());
    for p in &f.plates {
        body.extend_from_slice(&p.id.to_le_bytes());
        body.extend_from_slice(&(p.samples.len() as i32).to_le_bytes());
        body.extend_from_slice(&p.first_sample.to_le_bytes());
        for s in &p.samples {
            for x in s {
                body.extend_from_slice(&x.to_le_bytes());
            }
        }
    }
    push_component(&mut b, COMPONENT_FORCE, &body);
    b
}

fn push_component(b: &mut Vec<u8>, kind: u32, body: &[u8]) {
    b.extend_from_slice(&(body.len() as u32 + 8).to_le_bytes());
    b.extend_from_slice(&kind.to_le_bytes());
    b.extend_from_slice(body);
}

/// Reads little-endian fields from a slice, every read bounds-checked.
struct Cursor<'a> {
    b: &'a [u8],
    at: usize,
}

impl Cursor<'_> {
    fn take(&mut self, n: usize, what: &'static str) -> Result<&[u8], ProtocolError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len());
        let Some(end) = end else {
            return Err(malformed(
                what,
                format!("{n} more bytes at byte {}", self.at),
                format!("{} left", self.b.len() - self.at),
            ));
        };
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u32(&mut self, what: &'static str) -> Result<u32, ProtocolError> {
        let s = self.take(4, what)?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
    fn i32(&mut self, what: &'static str) -> Result<i32, ProtocolError> {
        Ok(self.u32(what)? as i32)
    }
    fn f32(&mut self, what: &'static str) -> Result<f32, ProtocolError> {
        Ok(f32::from_bits(self.u32(what)?))
    }
    /// A count of items of `item_bytes` each that must fit in what is left.
    fn count(&mut self, item_bytes: usize, what: &'static str) -> Result<usize, ProtocolError> {
        let n = self.u32(what)? as usize;
        let left = self.b.len() - self.at;
        if n.saturating_mul(item_bytes) > left {
            return Err(malformed(
                what,
                format!("at most {} (the bytes left)", left / item_bytes.max(1)),
                n,
            ));
        }
        Ok(n)
    }
}

/// Decodes a data payload; components other than 3D and force are skipped.
pub fn decode_frame(payload: &[u8]) -> Result<Frame, ProtocolError> {
    let mut c = Cursor { b: payload, at: 0 };
    let ts = c.take(8, "timestamp")?;
    let timestamp_us = i64::from_le_bytes(ts.try_into().expect("8 bytes"));
    let number = c.u32("frame number")?;
    let components = c.count(8, "component count")?;
    let mut frame = Frame {
        timestamp_us,
        number,
        ..Frame::default()
    };
    for _ in 0..components {
        let size = c.u32("component size")? as usize;
        let kind = c.u32("component type")?;
        let body = c.take(
            size.checked_sub(8)
                .ok_or_else(|| malformed("component size", "at least 8", size))?,
            "component body",
        )?;
        let mut b = Cursor { b: body, at: 0 };
        match kind {
            COMPONENT_3D => {
                let n = b.u32("marker count")? as usize;
                b.take(4, "drop rates")?;
                if n.saturating_mul(12) != body.len() - b.at {
                    return Err(malformed(
                        "3D component",
                        format!("{} bytes for {n} markers", n.saturating_mul(12)),
                        body.len() - b.at,
                    ));
                }
                frame.markers_mm = (0..n)
                    .map(|_| Ok([b.f32("x")?, b.f32("y")?, b.f32("z")?]))
                    .collect::<Result<_, ProtocolError>>()?;
            }
            COMPONENT_FORCE => {
                let plates = b.count(12, "plate count")?;
                for _ in 0..plates {
                    let id = b.i32("plate id")?;
                    let n = b.count(36, "force count")?;
                    let first_sample = b.i32("force number")?;
                    let samples = (0..n)
                        .map(|_| {
                            let mut s = [0f32; 9];
                            for x in &mut s {
                                *x = b.f32("force sample")?;
                            }
                            Ok(s)
                        })
                        .collect::<Result<_, ProtocolError>>()?;
                    frame.plates.push(PlateSamples {
                        id,
                        first_sample,
                        samples,
                    });
                }
            }
            _ => {}
        }
    }
    Ok(frame)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A data packet written byte by byte from the protocol's description (not by
    /// `encode_frame`): one marker, one plate with two samples.
    fn hand_packet() -> Vec<u8> {
        let mut p: Vec<u8> = Vec::new();
        let le = |v: u32| v.to_le_bytes();
        let f = |v: f32| v.to_le_bytes();
        let body_3d: Vec<u8> = [
            le(1).as_slice(),
            &[0, 0, 0, 0],
            &f(1.5),
            &f(-2.0),
            &f(900.25),
        ]
        .concat();
        let mut body_force: Vec<u8> = [le(1), le(7), le(2), le(40)].concat();
        for s in 0..2 {
            for k in 0..9 {
                body_force.extend_from_slice(&f((10 * s + k) as f32));
            }
        }
        let data: Vec<u8> = [
            1_000_000i64.to_le_bytes().as_slice(),
            &le(42),
            &le(2),
            &le(body_3d.len() as u32 + 8),
            &le(1),
            &body_3d,
            &le(body_force.len() as u32 + 8),
            &le(4),
            &body_force,
        ]
        .concat();
        p.extend_from_slice(&le(data.len() as u32 + 8));
        p.extend_from_slice(&le(3));
        p.extend_from_slice(&data);
        p
    }

    #[test]
    fn a_hand_written_packet_decodes_and_encodes_to_the_same_bytes() {
        let bytes = hand_packet();
        let packet = read_packet(&mut bytes.as_slice()).unwrap().unwrap();
        assert_eq!(packet.kind, PacketType::Data);
        let frame = decode_frame(&packet.payload).unwrap();
        assert_eq!(frame.timestamp_us, 1_000_000);
        assert_eq!(frame.number, 42);
        assert_eq!(frame.markers_mm, vec![[1.5, -2.0, 900.25]]);
        assert_eq!(frame.plates.len(), 1);
        assert_eq!(frame.plates[0].id, 7);
        assert_eq!(frame.plates[0].first_sample, 40);
        assert_eq!(frame.plates[0].samples[1][8], 18.0);
        let mut out = Vec::new();
        write_packet(&mut out, PacketType::Data, &encode_frame(&frame)).unwrap();
        assert_eq!(out, bytes);
    }

    #[test]
    fn every_cut_and_every_lying_count_is_an_error_not_a_panic() {
        let bytes = hand_packet();
        let payload = &bytes[8..];
        for cut in 0..payload.len() {
            assert!(decode_frame(&payload[..cut]).is_err(), "cut at {cut}");
        }
        for at in (8..payload.len()).step_by(4) {
            let mut p = payload.to_vec();
            p[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
            let _ = decode_frame(&p);
        }
        let mut huge = bytes.clone();
        huge[..4].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = read_packet(&mut huge.as_slice()).unwrap_err();
        assert!(e.to_string().contains("expected 8 to"), "{e}");
        assert!(read_packet(&mut &bytes[..5]).is_err());
        assert!(read_packet(&mut &[][..]).unwrap().is_none());
    }

    #[test]
    fn a_packet_arriving_byte_by_byte_is_cut_out_whole() {
        let bytes = [hand_packet(), hand_packet()].concat();
        let mut b = PacketBuffer::default();
        let mut got = Vec::new();
        for x in &bytes {
            b.push(&[*x]);
            while let Some(p) = b.take_packet().unwrap() {
                got.push(p);
            }
        }
        assert_eq!(got.len(), 2);
        assert_eq!(decode_frame(&got[1].payload).unwrap().number, 42);
    }
}
