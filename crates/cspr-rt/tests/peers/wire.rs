//! Encodings the peers speak, written from the documents (not from
//! `cspr_rt::protocol`):
//!
//! - CRC-16/CCITT-FALSE and COBS framing of docs/protocol.md §1;
//! - the serial messages HELLO / SETPOINT / BYE / STATUS (§1 "Messages");
//! - classic CAN frames and their slcan (LAWICEL) ASCII form (§2 "slcan").

/// Protocol version byte of docs/protocol.md §1.
pub const SERIAL_VERSION: u8 = 1;
pub const TYPE_SETPOINT: u8 = 0x01;
pub const TYPE_HELLO: u8 = 0x02;
pub const TYPE_BYE: u8 = 0x03;
pub const TYPE_STATUS: u8 = 0x81;

/// CRC-16/CCITT-FALSE: polynomial 0x1021, init 0xFFFF, no reflection, no
/// final XOR (check value `crc16(b"123456789") = 0x29B1`).
pub fn crc16(bytes: &[u8]) -> u16 {
    let mut crc: u16 = 0xFFFF;
    for &b in bytes {
        crc ^= u16::from(b) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x1021
            } else {
                crc << 1
            };
        }
    }
    crc
}

/// COBS-encode `raw` (no trailing delimiter): every zero byte replaced by
/// the distance to the next zero, in blocks of at most 254 data bytes.
pub fn cobs_encode(raw: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(raw.len() + raw.len() / 254 + 2);
    let mut code_at = out.len();
    out.push(0);
    let mut code: u8 = 1;
    for (i, &b) in raw.iter().enumerate() {
        if b == 0 {
            out[code_at] = code;
            code_at = out.len();
            out.push(0);
            code = 1;
        } else {
            out.push(b);
            code += 1;
            // A full block; a new one only if more data follows (so 254
            // non-zero bytes encode to 255, as in Cheshire & Baker).
            if code == 0xFF && i + 1 < raw.len() {
                out[code_at] = code;
                code_at = out.len();
                out.push(0);
                code = 1;
            }
        }
    }
    out[code_at] = code;
    out
}

/// Decode one COBS frame (delimiter removed). `None` when malformed (a zero
/// byte inside, or a code pointing past the end).
pub fn cobs_decode(enc: &[u8]) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(enc.len());
    let mut i = 0;
    while i < enc.len() {
        let code = enc[i] as usize;
        if code == 0 || i + code > enc.len() {
            return None;
        }
        for &b in &enc[i + 1..i + code] {
            if b == 0 {
                return None;
            }
            out.push(b);
        }
        i += code;
        if code != 0xFF && i < enc.len() {
            out.push(0);
        }
    }
    Some(out)
}

/// One serial message on the wire: `COBS(version | type | payload | crc16 LE) | 0x00`.
pub fn serial_frame(version: u8, kind: u8, payload: &[u8]) -> Vec<u8> {
    let mut raw = Vec::with_capacity(payload.len() + 4);
    raw.push(version);
    raw.push(kind);
    raw.extend_from_slice(payload);
    let crc = crc16(&raw);
    raw.extend_from_slice(&crc.to_le_bytes());
    let mut out = cobs_encode(&raw);
    out.push(0);
    out
}

/// Why a received serial frame was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    Cobs,
    TooShort,
    Crc,
    Version(u8),
}

/// A decoded serial frame: version, type and payload (CRC checked).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SerialFrame {
    pub version: u8,
    pub kind: u8,
    pub payload: Vec<u8>,
}

/// Decode one frame (bytes between two `0x00` delimiters). The version is
/// checked against `expect_version`.
pub fn parse_serial_frame(enc: &[u8], expect_version: u8) -> Result<SerialFrame, FrameError> {
    let raw = cobs_decode(enc).ok_or(FrameError::Cobs)?;
    if raw.len() < 4 {
        return Err(FrameError::TooShort);
    }
    let (body, crc) = raw.split_at(raw.len() - 2);
    if crc16(body) != u16::from_le_bytes([crc[0], crc[1]]) {
        return Err(FrameError::Crc);
    }
    if body[0] != expect_version {
        return Err(FrameError::Version(body[0]));
    }
    Ok(SerialFrame {
        version: body[0],
        kind: body[1],
        payload: body[2..].to_vec(),
    })
}

/// SETPOINT payload (docs/protocol.md §1).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Setpoint {
    pub seq: u32,
    pub t_us: u64,
    pub flags: u8,
    pub positions: Vec<i32>,
    pub velocities: Vec<i32>,
}

pub const FLAG_STOPPING: u8 = 0x01;
pub const FLAG_FINAL: u8 = 0x02;

/// Parse a SETPOINT payload; `None` when the length disagrees with `n`.
pub fn parse_setpoint(p: &[u8]) -> Option<Setpoint> {
    if p.len() < 14 {
        return None;
    }
    let n = p[13] as usize;
    if p.len() != 14 + 8 * n {
        return None;
    }
    let mut positions = Vec::with_capacity(n);
    let mut velocities = Vec::with_capacity(n);
    for w in 0..n {
        let o = 14 + 8 * w;
        positions.push(i32::from_le_bytes(p[o..o + 4].try_into().unwrap()));
        velocities.push(i32::from_le_bytes(p[o + 4..o + 8].try_into().unwrap()));
    }
    Some(Setpoint {
        seq: u32::from_le_bytes(p[0..4].try_into().unwrap()),
        t_us: u64::from_le_bytes(p[4..12].try_into().unwrap()),
        flags: p[12],
        positions,
        velocities,
    })
}

/// SETPOINT payload bytes (for driving the serial peer by hand).
pub fn setpoint_payload(sp: &Setpoint) -> Vec<u8> {
    let mut p = Vec::new();
    p.extend_from_slice(&sp.seq.to_le_bytes());
    p.extend_from_slice(&sp.t_us.to_le_bytes());
    p.push(sp.flags);
    p.push(sp.positions.len() as u8);
    for (x, v) in sp.positions.iter().zip(&sp.velocities) {
        p.extend_from_slice(&x.to_le_bytes());
        p.extend_from_slice(&v.to_le_bytes());
    }
    p
}

/// STATUS payload (docs/protocol.md §1).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Status {
    pub ack_seq: u32,
    pub t_us: u64,
    pub positions: Vec<i32>,
    pub faults: Vec<u8>,
}

pub const FAULT_DRIVE: u8 = 0x01;
pub const FAULT_OVERSPEED: u8 = 0x02;
pub const FAULT_OVERACCEL: u8 = 0x04;
pub const FAULT_FOLLOWING: u8 = 0x08;
pub const FAULT_CRC: u8 = 0x10;
pub const FAULT_NOT_READY: u8 = 0x20;

pub fn status_payload(st: &Status) -> Vec<u8> {
    let mut p = Vec::new();
    p.extend_from_slice(&st.ack_seq.to_le_bytes());
    p.extend_from_slice(&st.t_us.to_le_bytes());
    p.push(st.positions.len() as u8);
    for (x, f) in st.positions.iter().zip(&st.faults) {
        p.extend_from_slice(&x.to_le_bytes());
        p.push(*f);
    }
    p
}

/// Parse a STATUS payload; `None` when the length disagrees with `n`.
pub fn parse_status(p: &[u8]) -> Option<Status> {
    if p.len() < 13 {
        return None;
    }
    let n = p[12] as usize;
    if p.len() != 13 + 5 * n {
        return None;
    }
    let mut positions = Vec::with_capacity(n);
    let mut faults = Vec::with_capacity(n);
    for w in 0..n {
        let o = 13 + 5 * w;
        positions.push(i32::from_le_bytes(p[o..o + 4].try_into().unwrap()));
        faults.push(p[o + 4]);
    }
    Some(Status {
        ack_seq: u32::from_le_bytes(p[0..4].try_into().unwrap()),
        t_us: u64::from_le_bytes(p[4..12].try_into().unwrap()),
        positions,
        faults,
    })
}

/// A classic CAN frame with an 11-bit identifier (29-bit when `extended`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CanFrame {
    pub id: u32,
    pub extended: bool,
    pub rtr: bool,
    pub len: u8,
    pub data: [u8; 8],
}

impl CanFrame {
    pub fn new(id: u16, bytes: &[u8]) -> Self {
        assert!(bytes.len() <= 8 && id <= 0x7FF);
        let mut data = [0; 8];
        data[..bytes.len()].copy_from_slice(bytes);
        CanFrame {
            id: u32::from(id),
            extended: false,
            rtr: false,
            len: bytes.len() as u8,
            data,
        }
    }

    pub fn bytes(&self) -> &[u8] {
        &self.data[..self.len as usize]
    }

    /// Bits on the wire without stuff bits (SOF..EOF + 3 bits intermission):
    /// 47 + 8·DLC for a standard data frame, 67 + 8·DLC extended.
    pub fn bits_unstuffed(&self) -> u32 {
        let data = if self.rtr { 0 } else { 8 * u32::from(self.len) };
        if self.extended { 67 + data } else { 47 + data }
    }

    /// Worst-case bits on the wire: stuff bits over the 34 + 8·DLC bits
    /// (standard) that are stuffed, one per four after the first.
    pub fn bits_worst_case(&self) -> u32 {
        let data = if self.rtr { 0 } else { 8 * u32::from(self.len) };
        let stuffed = if self.extended { 54 } else { 34 } + data;
        self.bits_unstuffed() + (stuffed - 1) / 4
    }
}

fn hex_digit(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

fn hex_value(s: &[u8]) -> Option<u32> {
    s.iter()
        .try_fold(0u32, |acc, &c| Some((acc << 4) | u32::from(hex_digit(c)?)))
}

/// Parse an slcan frame command without its `\r`: `tIIIL<data>`,
/// `TIIIIIIIIL<data>`, `rIIIL`, `RIIIIIIIIL`. An optional 4-digit
/// timestamp after the data (adapter → host direction) is accepted.
pub fn parse_slcan_frame(line: &[u8]) -> Option<CanFrame> {
    let (&kind, rest) = line.split_first()?;
    let (extended, rtr) = match kind {
        b't' => (false, false),
        b'T' => (true, false),
        b'r' => (false, true),
        b'R' => (true, true),
        _ => return None,
    };
    let id_len = if extended { 8 } else { 3 };
    if rest.len() < id_len + 1 {
        return None;
    }
    let id = hex_value(&rest[..id_len])?;
    if (!extended && id > 0x7FF) || id > 0x1FFF_FFFF {
        return None;
    }
    let len = hex_digit(rest[id_len])?;
    if len > 8 {
        return None;
    }
    let body = &rest[id_len + 1..];
    let data_chars = if rtr { 0 } else { 2 * len as usize };
    if body.len() != data_chars && body.len() != data_chars + 4 {
        return None;
    }
    let mut data = [0u8; 8];
    for i in 0..data_chars / 2 {
        data[i] = hex_value(&body[2 * i..2 * i + 2])? as u8;
    }
    if body.len() == data_chars + 4 {
        hex_value(&body[data_chars..])?;
    }
    Some(CanFrame {
        id,
        extended,
        rtr,
        len,
        data,
    })
}

/// The slcan text of a frame, with `\r`, and a 4-digit millisecond
/// timestamp (0…59999, LAWICEL `Z1`) when given.
pub fn slcan_line(f: &CanFrame, timestamp_ms: Option<u16>) -> String {
    let mut s = String::with_capacity(32);
    match (f.extended, f.rtr) {
        (false, false) => s.push_str(&format!("t{:03X}", f.id)),
        (true, false) => s.push_str(&format!("T{:08X}", f.id)),
        (false, true) => s.push_str(&format!("r{:03X}", f.id)),
        (true, true) => s.push_str(&format!("R{:08X}", f.id)),
    }
    s.push_str(&format!("{}", f.len));
    if !f.rtr {
        for b in f.bytes() {
            s.push_str(&format!("{b:02X}"));
        }
    }
    if let Some(ts) = timestamp_ms {
        s.push_str(&format!("{ts:04X}"));
    }
    s.push('\r');
    s
}

/// Split complete `\r`-terminated lines off `buf` (LF ignored).
pub fn take_lines(buf: &mut Vec<u8>) -> Vec<Vec<u8>> {
    let mut lines = Vec::new();
    while let Some(pos) = buf.iter().position(|&b| b == b'\r') {
        let line: Vec<u8> = buf[..pos].iter().copied().filter(|&b| b != b'\n').collect();
        buf.drain(..=pos);
        lines.push(line);
    }
    lines
}
