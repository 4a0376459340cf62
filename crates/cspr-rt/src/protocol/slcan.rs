//! Serial-line CAN (LAWICEL "CAN232" ASCII protocol, spoken by common
//! USB–CAN adapters and Linux `slcand`). Classic 11-bit data frames only:
//!
//! - `tIIIL<data>\r`: a frame with 3 hex digits of identifier, 1 digit of
//!   length (0–8) and 2 hex digits per data byte (both directions);
//! - `Sn\r` bit rate (`S8` = 1 Mbit/s), `O\r` open, `C\r` close
//!   (host → adapter);
//! - replies `\r` (OK), `z\r` (frame queued) or `\x07` (BEL, error).

/// A classic CAN frame with an 11-bit identifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CanFrame {
    pub id: u16,
    pub len: u8,
    pub data: [u8; 8],
}

impl CanFrame {
    pub fn new(id: u16, data: &[u8]) -> CanFrame {
        let len = data.len().min(8);
        let mut d = [0; 8];
        d[..len].copy_from_slice(&data[..len]);
        CanFrame {
            id: id & 0x7FF,
            len: len as u8,
            data: d,
        }
    }

    pub fn payload(&self) -> &[u8] {
        &self.data[..self.len as usize]
    }
}

/// Longest line: `t` + 3 + 1 + 16 + `\r`.
pub const MAX_LINE: usize = 22;

const HEX: &[u8; 16] = b"0123456789ABCDEF";

/// Encode a frame as `tIIIL<data>\r` into `out`; returns the length.
pub fn encode(f: &CanFrame, out: &mut [u8; MAX_LINE]) -> usize {
    out[0] = b't';
    out[1] = HEX[((f.id >> 8) & 0x7) as usize];
    out[2] = HEX[((f.id >> 4) & 0xF) as usize];
    out[3] = HEX[(f.id & 0xF) as usize];
    out[4] = HEX[f.len as usize & 0xF];
    let mut i = 5;
    for &b in f.payload() {
        out[i] = HEX[(b >> 4) as usize];
        out[i + 1] = HEX[(b & 0xF) as usize];
        i += 2;
    }
    out[i] = b'\r';
    i + 1
}

fn hex(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

/// One line from the adapter or host, without its `\r`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Line {
    Frame(CanFrame),
    /// An empty line: the OK reply.
    Ok,
    /// `z`: frame queued.
    Queued,
    /// A command such as `S8`, `O`, `C` (first byte and optional digit).
    Command(u8, Option<u8>),
}

/// Parse one line (without `\r`). A trailing 4-digit timestamp after the
/// data (adapters with timestamps on) is accepted and ignored.
pub fn parse(line: &[u8]) -> Option<Line> {
    match line.first() {
        None => Some(Line::Ok),
        Some(b'z') | Some(b'Z') if line.len() == 1 => Some(Line::Queued),
        Some(b't') => {
            if line.len() < 5 {
                return None;
            }
            let id = (u16::from(hex(line[1])?) << 8)
                | (u16::from(hex(line[2])?) << 4)
                | u16::from(hex(line[3])?);
            let len = hex(line[4])? as usize;
            if len > 8 || id > 0x7FF {
                return None;
            }
            let want = 5 + 2 * len;
            if line.len() != want && line.len() != want + 4 {
                return None;
            }
            let mut data = [0u8; 8];
            for (k, d) in data.iter_mut().enumerate().take(len) {
                *d = (hex(line[5 + 2 * k])? << 4) | hex(line[6 + 2 * k])?;
            }
            Some(Line::Frame(CanFrame {
                id,
                len: len as u8,
                data,
            }))
        }
        Some(&c) if c.is_ascii_uppercase() && line.len() <= 2 => {
            Some(Line::Command(c, line.get(1).and_then(|&d| hex(d))))
        }
        _ => None,
    }
}

/// Splits an slcan byte stream into lines (`\r`; BEL counts as an error line).
#[derive(Debug, Clone, Default)]
pub struct LineReader {
    buf: [u8; 32],
    len: usize,
    overflow: bool,
}

/// A parsed line, a malformed one, or an adapter error (BEL).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Read {
    Line(Line),
    Malformed,
    Bell,
}

impl LineReader {
    pub fn push(&mut self, bytes: &[u8], mut on: impl FnMut(Read)) {
        for &b in bytes {
            match b {
                b'\r' | b'\n' => {
                    if b == b'\n' && self.len == 0 {
                        continue;
                    }
                    let r = if self.overflow {
                        Read::Malformed
                    } else {
                        parse(&self.buf[..self.len]).map_or(Read::Malformed, Read::Line)
                    };
                    on(r);
                    self.len = 0;
                    self.overflow = false;
                }
                0x07 => on(Read::Bell),
                _ if self.len < self.buf.len() => {
                    self.buf[self.len] = b;
                    self.len += 1;
                }
                _ => self.overflow = true,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn known_lines() {
        let mut out = [0u8; MAX_LINE];
        let n = encode(
            &CanFrame::new(0x201, &[0x0F, 0x00, 0x10, 0x27, 0, 0]),
            &mut out,
        );
        assert_eq!(&out[..n], b"t20160F0010270000\r");
        assert_eq!(
            parse(b"t0800"),
            Some(Line::Frame(CanFrame::new(0x080, &[])))
        );
        assert_eq!(parse(b""), Some(Line::Ok));
        assert_eq!(parse(b"z"), Some(Line::Queued));
        assert_eq!(parse(b"S8"), Some(Line::Command(b'S', Some(8))));
        assert_eq!(parse(b"O"), Some(Line::Command(b'O', None)));
        assert_eq!(parse(b"t2019"), None);
        assert_eq!(parse(b"t20121"), None);
        assert_eq!(
            parse(b"t1811AB1234"),
            Some(Line::Frame(CanFrame::new(0x181, &[0xAB])))
        );
    }

    proptest! {
        #[test]
        fn round_trip(id in 0u16..0x800, data in prop::collection::vec(any::<u8>(), 0..=8)) {
            let f = CanFrame::new(id, &data);
            let mut out = [0u8; MAX_LINE];
            let n = encode(&f, &mut out);
            let mut got = Vec::new();
            LineReader::default().push(&out[..n], |r| got.push(r));
            prop_assert_eq!(got, vec![Read::Line(Line::Frame(f))]);
        }
    }
}
