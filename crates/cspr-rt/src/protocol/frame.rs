//! cspr's serial protocol (`docs/protocol.md`). Every message is
//! `version | type | payload | crc16` (little-endian), CRC-16/CCITT-FALSE
//! over everything before it, COBS-encoded and terminated by one `0x00`.

use super::{cobs, crc::crc16};
use crate::transport::Setpoint;
use cspr_core::robot::MAX_CABLES;

/// Protocol version carried in every frame.
pub const VERSION: u8 = 1;

/// Message types.
pub mod kind {
    /// Host → winches: positions and velocity feed-forward for one tick.
    pub const SETPOINT: u8 = 0x01;
    /// Host → winches: start of a session; the winches answer with a status.
    pub const HELLO: u8 = 0x02;
    /// Host → winches: end of the session.
    pub const BYE: u8 = 0x03;
    /// Winches → host: acknowledgement, positions and fault bits.
    pub const STATUS: u8 = 0x81;
}

/// Raw length of a SETPOINT for `n` winches: version, type, `seq`, `t_us`,
/// `flags`, `n`, 8 bytes per winch, CRC (2 + 4 + 8 + 2 + 8n + 2).
pub const fn setpoint_raw_len(n: usize) -> usize {
    2 + 4 + 8 + 2 + n * 8 + 2
}

/// Raw length of a STATUS for `n` winches: version, type, `ack_seq`,
/// `t_us`, `n`, 5 bytes per winch, CRC (2 + 4 + 8 + 1 + 5n + 2).
pub const fn status_raw_len(n: usize) -> usize {
    2 + 4 + 8 + 1 + n * 5 + 2
}

/// Length on the wire (COBS + delimiter) of a raw message of `raw` bytes
/// (exact below 254 bytes, every message here).
pub const fn wire_len(raw: usize) -> usize {
    cobs::max_encoded_len(raw) + 1
}

/// Largest raw message (a 12-winch setpoint, [`MAX_CABLES`] = 12:
/// 2 + 4 + 8 + 2 + 12·8 + 2 = 114 bytes).
pub const MAX_RAW: usize = setpoint_raw_len(MAX_CABLES);
/// Largest frame on the wire (COBS + delimiter).
pub const MAX_FRAME: usize = wire_len(MAX_RAW);

/// The winches' reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Status {
    /// Sequence number of the last setpoint received (0 after HELLO).
    pub ack_seq: u32,
    /// Its trajectory time [µs].
    pub t_us: u64,
    pub n: u8,
    pub position: [i32; MAX_CABLES],
    pub faults: [u8; MAX_CABLES],
}

/// A decoded message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Message {
    Setpoint(Setpoint),
    Hello { n: u8 },
    Bye { seq: u32 },
    Status(Status),
}

/// Why a frame was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    /// Not valid COBS, or longer than any message.
    Framing,
    Crc,
    Version(u8),
    UnknownType(u8),
    /// Payload length does not match the type and cable count.
    Length,
}

struct Put<'a> {
    buf: &'a mut [u8],
    at: usize,
}

impl Put<'_> {
    fn bytes(&mut self, b: &[u8]) {
        self.buf[self.at..self.at + b.len()].copy_from_slice(b);
        self.at += b.len();
    }
}

fn finish(raw: &mut [u8; MAX_RAW], len: usize, out: &mut [u8]) -> usize {
    let c = crc16(&raw[..len]);
    raw[len..len + 2].copy_from_slice(&c.to_le_bytes());
    let n = cobs::encode(&raw[..len + 2], out).unwrap_or(0);
    if n == 0 || n >= out.len() {
        return 0;
    }
    out[n] = 0;
    n + 1
}

/// Encode `msg` as a complete frame (COBS + delimiter) into `out`
/// (at least [`MAX_FRAME`] bytes); returns its length (0 if `out` is too small).
pub fn encode(msg: &Message, out: &mut [u8]) -> usize {
    let mut raw = [0u8; MAX_RAW];
    let mut p = Put {
        buf: &mut raw,
        at: 0,
    };
    p.bytes(&[VERSION]);
    match msg {
        Message::Setpoint(sp) => {
            let n = (sp.n as usize).min(MAX_CABLES);
            p.bytes(&[kind::SETPOINT]);
            p.bytes(&sp.seq.to_le_bytes());
            p.bytes(&sp.t_us.to_le_bytes());
            p.bytes(&[sp.flags, n as u8]);
            for j in 0..n {
                p.bytes(&sp.position[j].to_le_bytes());
                p.bytes(&sp.velocity[j].to_le_bytes());
            }
        }
        Message::Hello { n } => p.bytes(&[kind::HELLO, *n]),
        Message::Bye { seq } => {
            p.bytes(&[kind::BYE]);
            p.bytes(&seq.to_le_bytes());
        }
        Message::Status(s) => {
            let n = (s.n as usize).min(MAX_CABLES);
            p.bytes(&[kind::STATUS]);
            p.bytes(&s.ack_seq.to_le_bytes());
            p.bytes(&s.t_us.to_le_bytes());
            p.bytes(&[n as u8]);
            for j in 0..n {
                p.bytes(&s.position[j].to_le_bytes());
                p.bytes(&[s.faults[j]]);
            }
        }
    }
    let len = p.at;
    finish(&mut raw, len, out)
}

fn u32_at(b: &[u8], i: usize) -> u32 {
    u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}

fn i32_at(b: &[u8], i: usize) -> i32 {
    u32_at(b, i) as i32
}

fn u64_at(b: &[u8], i: usize) -> u64 {
    u64::from(u32_at(b, i)) | (u64::from(u32_at(b, i + 4)) << 32)
}

/// Decode one COBS block (a frame without its `0x00`).
pub fn decode(block: &[u8]) -> Result<Message, FrameError> {
    let mut raw = [0u8; MAX_RAW];
    let len = cobs::decode(block, &mut raw).ok_or(FrameError::Framing)?;
    if len < 4 {
        return Err(FrameError::Length);
    }
    let body = &raw[..len - 2];
    let crc = u16::from_le_bytes([raw[len - 2], raw[len - 1]]);
    if crc16(body) != crc {
        return Err(FrameError::Crc);
    }
    if body[0] != VERSION {
        return Err(FrameError::Version(body[0]));
    }
    let b = &body[2..];
    match body[1] {
        kind::SETPOINT => {
            if b.len() < 14 {
                return Err(FrameError::Length);
            }
            let n = b[13] as usize;
            if n > MAX_CABLES || len != setpoint_raw_len(n) {
                return Err(FrameError::Length);
            }
            let mut sp = Setpoint::zero(n);
            sp.seq = u32_at(b, 0);
            sp.t_us = u64_at(b, 4);
            sp.flags = b[12];
            for j in 0..n {
                sp.position[j] = i32_at(b, 14 + 8 * j);
                sp.velocity[j] = i32_at(b, 18 + 8 * j);
            }
            Ok(Message::Setpoint(sp))
        }
        kind::HELLO if b.len() == 1 => Ok(Message::Hello { n: b[0] }),
        kind::BYE if b.len() == 4 => Ok(Message::Bye { seq: u32_at(b, 0) }),
        kind::STATUS => {
            if b.len() < 13 {
                return Err(FrameError::Length);
            }
            let n = b[12] as usize;
            if n > MAX_CABLES || len != status_raw_len(n) {
                return Err(FrameError::Length);
            }
            let mut s = Status {
                ack_seq: u32_at(b, 0),
                t_us: u64_at(b, 4),
                n: n as u8,
                position: [0; MAX_CABLES],
                faults: [0; MAX_CABLES],
            };
            for j in 0..n {
                s.position[j] = i32_at(b, 13 + 5 * j);
                s.faults[j] = b[17 + 5 * j];
            }
            Ok(Message::Status(s))
        }
        kind::HELLO | kind::BYE => Err(FrameError::Length),
        t => Err(FrameError::UnknownType(t)),
    }
}

/// Splits a byte stream at `0x00` delimiters and decodes each frame.
/// Fixed buffer: an over-long run of bytes is dropped as a framing error.
#[derive(Debug, Clone)]
pub struct FrameReader {
    buf: [u8; MAX_FRAME],
    len: usize,
    overflow: bool,
}

impl Default for FrameReader {
    fn default() -> Self {
        FrameReader {
            buf: [0; MAX_FRAME],
            len: 0,
            overflow: false,
        }
    }
}

impl FrameReader {
    /// Feed received bytes; `on` sees every complete frame, decoded.
    pub fn push(&mut self, bytes: &[u8], mut on: impl FnMut(Result<Message, FrameError>)) {
        for &b in bytes {
            if b == 0 {
                if self.overflow {
                    on(Err(FrameError::Framing));
                } else if self.len > 0 {
                    on(decode(&self.buf[..self.len]));
                }
                self.len = 0;
                self.overflow = false;
            } else if self.len < self.buf.len() {
                self.buf[self.len] = b;
                self.len += 1;
            } else {
                self.overflow = true;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn setpoint(n: usize, seq: u32, base: i32) -> Setpoint {
        let mut sp = Setpoint::zero(n);
        sp.seq = seq;
        sp.t_us = 1_234_567_890_123;
        sp.flags = Setpoint::STOPPING;
        for j in 0..n {
            sp.position[j] = base.wrapping_mul(j as i32 + 1);
            sp.velocity[j] = -(j as i32) * 1000;
        }
        sp
    }

    fn arb_message() -> impl Strategy<Value = Message> {
        prop_oneof![
            (1usize..=MAX_CABLES, any::<u32>(), any::<i32>())
                .prop_map(|(n, s, b)| Message::Setpoint(setpoint(n, s, b))),
            (0u8..=MAX_CABLES as u8).prop_map(|n| Message::Hello { n }),
            any::<u32>().prop_map(|seq| Message::Bye { seq }),
            (
                1usize..=MAX_CABLES,
                any::<u32>(),
                any::<u64>(),
                any::<[i32; MAX_CABLES]>(),
                any::<[u8; MAX_CABLES]>()
            )
                .prop_map(|(n, ack_seq, t_us, mut position, mut faults)| {
                    position[n..].fill(0);
                    faults[n..].fill(0);
                    Message::Status(Status {
                        ack_seq,
                        t_us,
                        n: n as u8,
                        position,
                        faults,
                    })
                }),
        ]
    }

    fn frame(m: &Message) -> Vec<u8> {
        let mut out = [0u8; MAX_FRAME];
        let n = encode(m, &mut out);
        out[..n].to_vec()
    }

    /// The lengths the serial line budget counts are those `encode` writes.
    #[test]
    fn wire_lengths_are_those_encoded() {
        for n in 0..=MAX_CABLES {
            let sp = frame(&Message::Setpoint(setpoint(n, 9, -77)));
            assert_eq!(sp.len(), wire_len(setpoint_raw_len(n)), "setpoint n = {n}");
            let st = frame(&Message::Status(Status {
                ack_seq: 9,
                t_us: 5,
                n: n as u8,
                position: [3; MAX_CABLES],
                faults: [0; MAX_CABLES],
            }));
            assert_eq!(st.len(), wire_len(status_raw_len(n)), "status n = {n}");
        }
    }

    #[test]
    fn twelve_cable_setpoint_fits() {
        assert_eq!((MAX_RAW, MAX_FRAME), (114, 116));
        let f = frame(&Message::Setpoint(setpoint(12, 7, i32::MAX)));
        assert!(f.len() <= MAX_FRAME);
        assert!(matches!(decode(&f[..f.len() - 1]), Ok(Message::Setpoint(sp)) if sp.n == 12));
        assert_eq!(*f.last().unwrap(), 0);
        assert!(!f[..f.len() - 1].contains(&0));
    }

    #[test]
    fn corrupted_frames_fail_the_crc() {
        let f = frame(&Message::Setpoint(setpoint(3, 42, 100_000)));
        // Flip every bit of every data byte in turn: each is caught (CRC or framing).
        for i in 0..f.len() - 1 {
            for bit in 0..8 {
                let mut g = f.clone();
                g[i] ^= 1 << bit;
                if g[i] == 0 {
                    continue; // becomes a delimiter: a framing split, caught below
                }
                assert!(decode(&g[..g.len() - 1]).is_err(), "byte {i} bit {bit}");
            }
        }
        let mut raw = [0u8; MAX_RAW];
        let n = cobs::decode(&f[..f.len() - 1], &mut raw).unwrap();
        raw[3] ^= 0x40;
        let mut enc = [0u8; MAX_FRAME];
        let m = cobs::encode(&raw[..n], &mut enc).unwrap();
        assert_eq!(decode(&enc[..m]), Err(FrameError::Crc));
    }

    proptest! {
        #[test]
        fn round_trip(m in arb_message()) {
            let f = frame(&m);
            prop_assert_eq!(decode(&f[..f.len() - 1]), Ok(m));
        }

        /// A stream of frames split at arbitrary points, with garbage
        /// between them, yields every frame exactly once, in order.
        #[test]
        fn stream_reassembly(
            msgs in prop::collection::vec(arb_message(), 1..20),
            cuts in prop::collection::vec(1usize..40, 1..30),
            garbage in prop::collection::vec(1u8..=255, 0..30),
        ) {
            let mut stream = garbage.clone();
            stream.push(0);
            for m in &msgs {
                stream.extend(frame(m));
            }
            let mut got = Vec::new();
            let mut bad = 0;
            let mut r = FrameReader::default();
            let mut at = 0;
            let mut c = cuts.iter().cycle();
            while at < stream.len() {
                let end = (at + c.next().unwrap()).min(stream.len());
                r.push(&stream[at..end], |x| match x {
                    Ok(m) => got.push(m),
                    Err(_) => bad += 1,
                });
                at = end;
            }
            prop_assert_eq!(got, msgs);
            prop_assert!(bad <= 1);
        }
    }
}
