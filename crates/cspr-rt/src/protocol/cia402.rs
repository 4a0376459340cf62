//! CANopen (CiA 301) frames and the CiA 402 drive state machine for
//! cyclic synchronous position (mode of operation 8), sans-IO: values in,
//! [`CanFrame`]s out, and back. `docs/canopen.md` describes how the master
//! uses them.
//!
//! The process data the master maps (any PDO number 1–4, default 3):
//!
//! - RPDO `n` (COB-ID `0x200 + 0x100·(n−1) + node`): controlword `0x6040`
//!   (u16) + target position `0x607A` (i32), 6 bytes;
//! - TPDO `n` (COB-ID `0x180 + 0x100·(n−1) + node`): statusword `0x6041`
//!   (u16) + position actual value `0x6064` (i32), 6 bytes.
//!
//! These are the layouts of RPDO3/TPDO3 in CiA 402's predefined connection
//! set ("controlword + target position", "statusword + position actual
//! value"); RPDO1/TPDO1 there carry only the control/statusword.

use super::slcan::CanFrame;

/// Function-code bases (COB-ID = base + node).
pub mod cob {
    pub const NMT: u16 = 0x000;
    pub const SYNC: u16 = 0x080;
    pub const EMCY: u16 = 0x080;
    pub const TPDO1: u16 = 0x180;
    pub const RPDO1: u16 = 0x200;
    pub const SDO_TX: u16 = 0x580;
    pub const SDO_RX: u16 = 0x600;
    pub const HEARTBEAT: u16 = 0x700;
    /// COB-ID entry (0x14xx/0x18xx:01) bit 31: the PDO is not valid (disabled).
    pub const INVALID: u32 = 1 << 31;
    /// COB-ID entry bit 30: no remote transmission request allowed.
    pub const NO_RTR: u32 = 1 << 30;

    /// The predefined COB-ID of RPDO `pdo` (1–4) of `node` (CiA 301 Table 61).
    pub const fn rpdo(pdo: u8, node: u8) -> u16 {
        RPDO1 + 0x100 * (pdo as u16 - 1) + node as u16
    }

    /// The predefined COB-ID of TPDO `pdo` (1–4) of `node`.
    pub const fn tpdo(pdo: u8, node: u8) -> u16 {
        TPDO1 + 0x100 * (pdo as u16 - 1) + node as u16
    }
}

/// NMT commands.
pub mod nmt {
    pub const START: u8 = 0x01;
    pub const STOP: u8 = 0x02;
    pub const PRE_OPERATIONAL: u8 = 0x80;
    pub const RESET_NODE: u8 = 0x81;
    pub const RESET_COMMUNICATION: u8 = 0x82;
}

/// Heartbeat states.
pub mod heartbeat {
    pub const BOOT_UP: u8 = 0x00;
    pub const STOPPED: u8 = 0x04;
    pub const OPERATIONAL: u8 = 0x05;
    pub const PRE_OPERATIONAL: u8 = 0x7F;
}

/// Controlword commands (CiA 402, Table 4).
pub mod control {
    pub const SHUTDOWN: u16 = 0x0006;
    pub const SWITCH_ON: u16 = 0x0007;
    pub const ENABLE_OPERATION: u16 = 0x000F;
    pub const DISABLE_VOLTAGE: u16 = 0x0000;
    /// Quick stop (bits 1 set, 2 clear): never sent by cspr (see `docs/canopen.md`).
    pub const QUICK_STOP: u16 = 0x0002;
    /// Fault reset acts on the rising edge of bit 7.
    pub const FAULT_RESET: u16 = 0x0080;
}

/// Object dictionary indices used.
pub mod object {
    pub const DEVICE_TYPE: u16 = 0x1000;
    pub const ERROR_REGISTER: u16 = 0x1001;
    pub const HEARTBEAT_PRODUCER: u16 = 0x1017;
    /// RPDO communication parameter `0x1400 + pdo − 1` (sub 1 COB-ID, 2 transmission type).
    pub const RPDO_COMM: u16 = 0x1400;
    /// RPDO mapping parameter `0x1600 + pdo − 1` (sub 0 count, 1… entries).
    pub const RPDO_MAP: u16 = 0x1600;
    pub const TPDO_COMM: u16 = 0x1800;
    pub const TPDO_MAP: u16 = 0x1A00;
    pub const CONTROLWORD: u16 = 0x6040;
    pub const STATUSWORD: u16 = 0x6041;
    pub const MODES_OF_OPERATION: u16 = 0x6060;
    pub const MODES_OF_OPERATION_DISPLAY: u16 = 0x6061;
    pub const POSITION_ACTUAL: u16 = 0x6064;
    pub const FOLLOWING_ERROR_WINDOW: u16 = 0x6065;
    pub const FOLLOWING_ERROR_TIMEOUT: u16 = 0x6066;
    pub const TARGET_POSITION: u16 = 0x607A;
    /// Interpolation time period: sub 1 value (u8), sub 2 index (i8); period = value · 10^index s.
    pub const INTERPOLATION_PERIOD: u16 = 0x60C2;
    /// Mode of operation: cyclic synchronous position.
    pub const MODE_CSP: u8 = 8;
    /// PDO communication sub-indices.
    pub const SUB_COB_ID: u8 = 1;
    pub const SUB_TRANSMISSION_TYPE: u8 = 2;
    /// Transmission type: synchronous, every SYNC.
    pub const SYNC_EVERY: u8 = 1;
    /// Device type 0x1000 bits 0–15 of a drive: its device profile number.
    pub const PROFILE_402: u32 = 402;

    /// A PDO mapping entry: index (bits 16–31), sub-index (8–15), length in bits (0–7).
    pub const fn mapping(index: u16, sub: u8, bits: u8) -> u32 {
        ((index as u32) << 16) | ((sub as u32) << 8) | bits as u32
    }

    /// What the master maps into its RPDO: controlword + target position.
    pub const RPDO_ENTRIES: [u32; 2] =
        [mapping(CONTROLWORD, 0, 16), mapping(TARGET_POSITION, 0, 32)];
    /// What the master maps into its TPDO: statusword + position actual value.
    pub const TPDO_ENTRIES: [u32; 2] =
        [mapping(STATUSWORD, 0, 16), mapping(POSITION_ACTUAL, 0, 32)];

    /// A name for messages ("TPDO3 mapping, entry 1").
    pub fn name(index: u16, sub: u8) -> String {
        let pdo = |base: u16| index - base + 1;
        match index {
            DEVICE_TYPE => "device type".into(),
            ERROR_REGISTER => "error register".into(),
            HEARTBEAT_PRODUCER => "producer heartbeat time".into(),
            0x1400..=0x1403 | 0x1800..=0x1803 => {
                let (kind, n) = if index < 0x1800 {
                    ("RPDO", pdo(RPDO_COMM))
                } else {
                    ("TPDO", pdo(TPDO_COMM))
                };
                let what = match sub {
                    SUB_COB_ID => "COB-ID",
                    SUB_TRANSMISSION_TYPE => "transmission type",
                    _ => "communication parameter",
                };
                format!("{kind}{n} {what}")
            }
            0x1600..=0x1603 | 0x1A00..=0x1A03 => {
                let (kind, n) = if index < 0x1A00 {
                    ("RPDO", pdo(RPDO_MAP))
                } else {
                    ("TPDO", pdo(TPDO_MAP))
                };
                if sub == 0 {
                    format!("{kind}{n} mapping, number of entries")
                } else {
                    format!("{kind}{n} mapping, entry {sub}")
                }
            }
            MODES_OF_OPERATION => "modes of operation".into(),
            MODES_OF_OPERATION_DISPLAY => "modes of operation display".into(),
            POSITION_ACTUAL => "position actual value".into(),
            FOLLOWING_ERROR_WINDOW => "following error window".into(),
            FOLLOWING_ERROR_TIMEOUT => "following error time out".into(),
            INTERPOLATION_PERIOD if sub == 1 => "interpolation time period value".into(),
            INTERPOLATION_PERIOD => "interpolation time index".into(),
            STATUSWORD => "statusword".into(),
            CONTROLWORD => "controlword".into(),
            _ => "object".into(),
        }
    }
}

/// The meaning of an SDO abort code (CiA 301, Table 22).
pub fn abort_meaning(code: u32) -> &'static str {
    match code {
        0x0503_0000 => "toggle bit not alternated",
        0x0504_0000 => "SDO protocol timed out",
        0x0504_0001 => "client/server command specifier not valid or unknown",
        0x0504_0005 => "out of memory",
        0x0601_0000 => "unsupported access to an object",
        0x0601_0001 => "attempt to read a write only object",
        0x0601_0002 => "attempt to write a read only object",
        0x0602_0000 => "object does not exist in the object dictionary",
        0x0604_0041 => "object cannot be mapped to the PDO",
        0x0604_0042 => "the number and length of the objects to be mapped would exceed PDO length",
        0x0604_0043 => "general parameter incompatibility",
        0x0604_0047 => "general internal incompatibility in the device",
        0x0606_0000 => "access failed due to a hardware error",
        0x0607_0010 => "data type does not match, length of service parameter does not match",
        0x0607_0012 => "data type does not match, length of service parameter too high",
        0x0607_0013 => "data type does not match, length of service parameter too low",
        0x0609_0011 => "sub-index does not exist",
        0x0609_0030 => "invalid value for parameter",
        0x0609_0031 => "value of parameter written too high",
        0x0609_0032 => "value of parameter written too low",
        0x0609_0036 => "maximum value is less than minimum value",
        0x060A_0023 => "resource not available: SDO connection",
        0x0800_0000 => "general error",
        0x0800_0020 => "data cannot be transferred or stored to the application",
        0x0800_0021 => "data cannot be transferred or stored because of local control",
        0x0800_0022 => "data cannot be transferred or stored in the present device state",
        0x0800_0023 => "object dictionary not present or its dynamic generation failed",
        0x0800_0024 => "no data available",
        _ => "unknown abort code",
    }
}

/// 0x60C2 for a loop period: `(value, index)` with `value · 10^index` s
/// equal to `period_s` (to 1 ppm) and value in 1…255, preferring index −3
/// (milliseconds, what every drive accepts), then finer, then coarser;
/// `None` when no such pair exists (e.g. 300 Hz: 3.333… ms).
pub fn interpolation_period(period_s: f64) -> Option<(u8, i8)> {
    if !(period_s.is_finite() && period_s > 0.0) {
        return None;
    }
    [-3i8, -4, -5, -6, -2, -1, 0].into_iter().find_map(|index| {
        let v = period_s / 10f64.powi(i32::from(index));
        let r = v.round();
        ((1.0..=255.0).contains(&r) && (v - r).abs() <= 1e-6 * v).then_some((r as u8, index))
    })
}

/// Worst-case bits on the wire of a classic CAN data frame with an 11-bit
/// identifier and `len` data bytes, bit stuffing and the 3-bit
/// interframe space included: 8·len + 47 + ⌊(34 + 8·len − 1)/4⌋
/// (Davis et al., "Controller Area Network (CAN) schedulability analysis", Eq. 4).
pub const fn frame_bits(len: u32) -> u32 {
    8 * len + 47 + (34 + 8 * len - 1) / 4
}

/// The drive state decoded from a statusword (CiA 402, Table 30).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriveState {
    NotReady,
    SwitchOnDisabled,
    ReadyToSwitchOn,
    SwitchedOn,
    OperationEnabled,
    QuickStopActive,
    FaultReactionActive,
    Fault,
}

impl DriveState {
    pub fn from_statusword(sw: u16) -> DriveState {
        match (sw & 0x4F, sw & 0x6F) {
            (0x00, _) => DriveState::NotReady,
            (0x40, _) => DriveState::SwitchOnDisabled,
            (0x0F, _) => DriveState::FaultReactionActive,
            (0x08, _) => DriveState::Fault,
            (_, 0x21) => DriveState::ReadyToSwitchOn,
            (_, 0x23) => DriveState::SwitchedOn,
            (_, 0x27) => DriveState::OperationEnabled,
            (_, 0x07) => DriveState::QuickStopActive,
            _ => DriveState::NotReady,
        }
    }

    /// A statusword for this state (voltage enabled, remote).
    pub fn statusword(self) -> u16 {
        0x0210
            | match self {
                DriveState::NotReady => 0x0000,
                DriveState::SwitchOnDisabled => 0x0040,
                DriveState::ReadyToSwitchOn => 0x0021,
                DriveState::SwitchedOn => 0x0023,
                DriveState::OperationEnabled => 0x0027,
                DriveState::QuickStopActive => 0x0007,
                DriveState::FaultReactionActive => 0x000F,
                DriveState::Fault => 0x0008,
            }
    }

    /// The state after a controlword (device side of the state machine).
    pub fn after_control(self, cw: u16) -> DriveState {
        use DriveState::*;
        match self {
            Fault if cw & control::FAULT_RESET != 0 => SwitchOnDisabled,
            Fault | FaultReactionActive | NotReady => self,
            _ if cw & 0x02 == 0 => SwitchOnDisabled, // disable voltage
            _ if cw & 0x07 == 0x02 => SwitchOnDisabled, // quick stop
            SwitchOnDisabled if cw & 0x87 == 0x06 => ReadyToSwitchOn,
            ReadyToSwitchOn if cw & 0x8F == 0x07 => SwitchedOn,
            ReadyToSwitchOn | SwitchedOn if cw & 0x8F == 0x0F => OperationEnabled,
            SwitchedOn | OperationEnabled if cw & 0x87 == 0x06 => ReadyToSwitchOn,
            OperationEnabled if cw & 0x8F == 0x07 => SwitchedOn,
            s => s,
        }
    }
}

/// Statusword bit 3: fault.
pub const STATUS_FAULT: u16 = 0x0008;

pub fn nmt_frame(command: u8, node: u8) -> CanFrame {
    CanFrame::new(cob::NMT, &[command, node])
}

pub fn sync_frame() -> CanFrame {
    CanFrame::new(cob::SYNC, &[])
}

fn sdo_frame(id: u16, cmd: u8, index: u16, sub: u8, value: u32) -> CanFrame {
    let i = index.to_le_bytes();
    let v = value.to_le_bytes();
    CanFrame::new(id, &[cmd, i[0], i[1], sub, v[0], v[1], v[2], v[3]])
}

/// Expedited SDO download (write) of `len` = 1, 2 or 4 bytes of `value`
/// (CiA 301 §7.2.4.3.3: command `0x23 | (4 − len) << 2`).
pub fn sdo_download(node: u8, index: u16, sub: u8, value: u32, len: u8) -> CanFrame {
    let n = len.clamp(1, 4);
    let cmd = 0x23 | ((4 - n) << 2);
    sdo_frame(cob::SDO_RX + u16::from(node), cmd, index, sub, value)
}

/// SDO upload (read) request (command `0x40`).
pub fn sdo_upload(node: u8, index: u16, sub: u8) -> CanFrame {
    sdo_frame(cob::SDO_RX + u16::from(node), 0x40, index, sub, 0)
}

/// A server's answer to an SDO request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SdoReply {
    /// Download acknowledged (`0x60`).
    Downloaded { index: u16, sub: u8 },
    /// Expedited upload (`0x43`/`0x47`/`0x4B`/`0x4F`, or `0x42` with the
    /// size unspecified): the value, zero-extended.
    Uploaded { index: u16, sub: u8, value: u32 },
    /// Abort (`0x80`) with its code ([`abort_meaning`]).
    Aborted { index: u16, sub: u8, code: u32 },
    /// A segmented transfer or another command cspr does not use.
    Unsupported { index: u16, sub: u8, command: u8 },
}

impl SdoReply {
    /// The object the reply is about.
    pub fn object(&self) -> (u16, u8) {
        match *self {
            SdoReply::Downloaded { index, sub }
            | SdoReply::Uploaded { index, sub, .. }
            | SdoReply::Aborted { index, sub, .. }
            | SdoReply::Unsupported { index, sub, .. } => (index, sub),
        }
    }
}

/// Decode an SDO reply: `(node, reply)`.
pub fn sdo_reply(f: &CanFrame) -> Option<(u8, SdoReply)> {
    if !(cob::SDO_TX + 1..=cob::SDO_TX + 0x7F).contains(&f.id) || f.len != 8 {
        return None;
    }
    let node = (f.id - cob::SDO_TX) as u8;
    let d = &f.data;
    let index = u16::from_le_bytes([d[1], d[2]]);
    let sub = d[3];
    let word = u32::from_le_bytes([d[4], d[5], d[6], d[7]]);
    let cmd = d[0];
    let reply = match cmd {
        0x60 => SdoReply::Downloaded { index, sub },
        0x80 => SdoReply::Aborted {
            index,
            sub,
            code: word,
        },
        0x42 => SdoReply::Uploaded {
            index,
            sub,
            value: word,
        },
        c if c & 0xF3 == 0x43 => {
            let n = 4 - ((c >> 2) & 0x3) as u32;
            let mask = if n == 4 { u32::MAX } else { (1 << (8 * n)) - 1 };
            SdoReply::Uploaded {
                index,
                sub,
                value: word & mask,
            }
        }
        command => SdoReply::Unsupported {
            index,
            sub,
            command,
        },
    };
    Some((node, reply))
}

/// An SDO request as a server (the emulator) decodes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SdoRequest {
    /// Expedited download of `len` bytes.
    Download {
        index: u16,
        sub: u8,
        value: u32,
        len: u8,
    },
    Upload {
        index: u16,
        sub: u8,
    },
    /// Anything else (segmented, block): the server aborts it.
    Other {
        index: u16,
        sub: u8,
    },
}

/// Decode an SDO request (device side): `(node, request)`.
pub fn sdo_request(f: &CanFrame) -> Option<(u8, SdoRequest)> {
    if !(cob::SDO_RX + 1..=cob::SDO_RX + 0x7F).contains(&f.id) || f.len != 8 {
        return None;
    }
    let d = &f.data;
    let index = u16::from_le_bytes([d[1], d[2]]);
    let sub = d[3];
    let node = (f.id - cob::SDO_RX) as u8;
    let req = match d[0] {
        c if c & 0xF3 == 0x23 => {
            let len = 4 - ((c >> 2) & 0x3);
            let mut v = [0u8; 4];
            v[..len as usize].copy_from_slice(&d[4..4 + len as usize]);
            SdoRequest::Download {
                index,
                sub,
                value: u32::from_le_bytes(v),
                len,
            }
        }
        0x40 => SdoRequest::Upload { index, sub },
        _ => SdoRequest::Other { index, sub },
    };
    Some((node, req))
}

/// The device's acknowledgement of a download.
pub fn sdo_ack(node: u8, index: u16, sub: u8) -> CanFrame {
    sdo_frame(cob::SDO_TX + u16::from(node), 0x60, index, sub, 0)
}

/// The device's expedited upload answer (`len` = 1, 2 or 4 bytes).
pub fn sdo_upload_reply(node: u8, index: u16, sub: u8, value: u32, len: u8) -> CanFrame {
    let n = len.clamp(1, 4);
    sdo_frame(
        cob::SDO_TX + u16::from(node),
        0x43 | ((4 - n) << 2),
        index,
        sub,
        value,
    )
}

/// The device's abort of a request.
pub fn sdo_abort(node: u8, index: u16, sub: u8, code: u32) -> CanFrame {
    sdo_frame(cob::SDO_TX + u16::from(node), 0x80, index, sub, code)
}

/// The master's RPDO on COB-ID `id`: controlword + target position.
pub fn rpdo(id: u16, controlword: u16, target: i32) -> CanFrame {
    let c = controlword.to_le_bytes();
    let t = target.to_le_bytes();
    CanFrame::new(id, &[c[0], c[1], t[0], t[1], t[2], t[3]])
}

/// `(controlword, target)` of an RPDO with the master's mapping.
pub fn parse_rpdo(f: &CanFrame) -> Option<(u16, i32)> {
    let d = &f.data;
    (f.len == 6).then(|| {
        (
            u16::from_le_bytes([d[0], d[1]]),
            i32::from_le_bytes([d[2], d[3], d[4], d[5]]),
        )
    })
}

/// A TPDO on COB-ID `id`: statusword + position actual value.
pub fn tpdo(id: u16, statusword: u16, position: i32) -> CanFrame {
    let s = statusword.to_le_bytes();
    let p = position.to_le_bytes();
    CanFrame::new(id, &[s[0], s[1], p[0], p[1], p[2], p[3]])
}

/// `(statusword, position actual)` of a TPDO with the master's mapping.
pub fn parse_tpdo(f: &CanFrame) -> Option<(u16, i32)> {
    let d = &f.data;
    (f.len == 6).then(|| {
        (
            u16::from_le_bytes([d[0], d[1]]),
            i32::from_le_bytes([d[2], d[3], d[4], d[5]]),
        )
    })
}

pub fn heartbeat_frame(node: u8, state: u8) -> CanFrame {
    CanFrame::new(cob::HEARTBEAT + u16::from(node), &[state])
}

/// `(node, state)` of a heartbeat.
pub fn parse_heartbeat(f: &CanFrame) -> Option<(u8, u8)> {
    ((cob::HEARTBEAT + 1..=cob::HEARTBEAT + 0x7F).contains(&f.id) && f.len == 1)
        .then(|| ((f.id - cob::HEARTBEAT) as u8, f.data[0]))
}

/// An emergency message (error code, error register).
pub fn emcy_frame(node: u8, code: u16, register: u8) -> CanFrame {
    let c = code.to_le_bytes();
    CanFrame::new(
        cob::EMCY + u16::from(node),
        &[c[0], c[1], register, 0, 0, 0, 0, 0],
    )
}

/// `(node, error code)` of an EMCY (a SYNC has the same base but no data).
pub fn parse_emcy(f: &CanFrame) -> Option<(u8, u16)> {
    ((cob::EMCY + 1..=cob::EMCY + 0x7F).contains(&f.id) && f.len == 8).then(|| {
        (
            (f.id - cob::EMCY) as u8,
            u16::from_le_bytes([f.data[0], f.data[1]]),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn state_machine_to_operation_enabled_and_fault_reset() {
        let mut s = DriveState::SwitchOnDisabled;
        for cw in [
            control::SHUTDOWN,
            control::SWITCH_ON,
            control::ENABLE_OPERATION,
        ] {
            s = s.after_control(cw);
        }
        assert_eq!(s, DriveState::OperationEnabled);
        assert_eq!(DriveState::from_statusword(s.statusword()), s);
        assert_eq!(
            s.after_control(control::DISABLE_VOLTAGE),
            DriveState::SwitchOnDisabled
        );
        let f = DriveState::Fault;
        assert_ne!(f.statusword() & STATUS_FAULT, 0);
        assert_eq!(
            f.after_control(control::ENABLE_OPERATION),
            DriveState::Fault
        );
        assert_eq!(
            f.after_control(control::FAULT_RESET),
            DriveState::SwitchOnDisabled
        );
        for st in [
            DriveState::SwitchOnDisabled,
            DriveState::ReadyToSwitchOn,
            DriveState::SwitchedOn,
            DriveState::QuickStopActive,
            DriveState::FaultReactionActive,
            DriveState::Fault,
        ] {
            assert_eq!(DriveState::from_statusword(st.statusword()), st);
        }
    }

    /// Frames written from CiA 301 §7.2.4.3: expedited download of a u8
    /// (`0x2F`), u16 (`0x2B`), u32 (`0x23`); upload request `0x40`; the
    /// server's answers `0x60`, `0x4F`/`0x4B`/`0x43`, `0x80`.
    #[test]
    fn sdo_frames_per_cia301() {
        let f = sdo_download(3, object::MODES_OF_OPERATION, 0, 8, 1);
        assert_eq!(f.id, 0x603);
        assert_eq!(f.payload(), &[0x2F, 0x60, 0x60, 0x00, 0x08, 0, 0, 0]);
        let f = sdo_download(1, object::HEARTBEAT_PRODUCER, 0, 100, 2);
        assert_eq!(f.payload(), &[0x2B, 0x17, 0x10, 0x00, 100, 0, 0, 0]);
        let f = sdo_download(1, 0x1A02, 1, object::mapping(0x6041, 0, 16), 4);
        assert_eq!(
            f.payload(),
            &[0x23, 0x02, 0x1A, 0x01, 0x10, 0x00, 0x41, 0x60]
        );
        assert_eq!(
            sdo_request(&f),
            Some((
                1,
                SdoRequest::Download {
                    index: 0x1A02,
                    sub: 1,
                    value: 0x6041_0010,
                    len: 4
                }
            ))
        );
        let f = sdo_upload(2, 0x6061, 0);
        assert_eq!(f.payload(), &[0x40, 0x61, 0x60, 0x00, 0, 0, 0, 0]);
        assert_eq!(
            sdo_request(&f),
            Some((
                2,
                SdoRequest::Upload {
                    index: 0x6061,
                    sub: 0
                }
            ))
        );
        assert_eq!(
            sdo_reply(&sdo_ack(3, 0x6060, 0)),
            Some((
                3,
                SdoReply::Downloaded {
                    index: 0x6060,
                    sub: 0
                }
            ))
        );
        // A u8 upload answer with garbage in the unused bytes.
        let up = CanFrame::new(0x582, &[0x4F, 0x61, 0x60, 0x00, 0x08, 0xAA, 0xBB, 0xCC]);
        assert_eq!(
            sdo_reply(&up),
            Some((
                2,
                SdoReply::Uploaded {
                    index: 0x6061,
                    sub: 0,
                    value: 8
                }
            ))
        );
        assert_eq!(
            sdo_reply(&sdo_upload_reply(2, 0x1017, 0, 100, 2))
                .unwrap()
                .1,
            SdoReply::Uploaded {
                index: 0x1017,
                sub: 0,
                value: 100
            }
        );
        assert_eq!(
            sdo_reply(&sdo_abort(3, 0x6060, 0, 0x0609_0030)),
            Some((
                3,
                SdoReply::Aborted {
                    index: 0x6060,
                    sub: 0,
                    code: 0x0609_0030
                }
            ))
        );
        // Segmented upload initiation: not used by cspr, reported as such.
        let seg = CanFrame::new(0x582, &[0x41, 0x08, 0x10, 0x00, 20, 0, 0, 0]);
        assert!(matches!(
            sdo_reply(&seg).unwrap().1,
            SdoReply::Unsupported { command: 0x41, .. }
        ));
        assert_eq!(
            abort_meaning(0x0601_0002),
            "attempt to write a read only object"
        );
    }

    /// CiA 402 predefined set: RPDO3 of node 5 is `0x405`, TPDO3 `0x385`;
    /// mapping entries per CiA 301 (`0x60410010` = statusword, 16 bits).
    #[test]
    fn pdo_cob_ids_and_mapping_entries() {
        assert_eq!(cob::rpdo(1, 5), 0x205);
        assert_eq!(cob::rpdo(3, 5), 0x405);
        assert_eq!(cob::tpdo(1, 5), 0x185);
        assert_eq!(cob::tpdo(3, 5), 0x385);
        assert_eq!(cob::tpdo(4, 127), 0x4FF);
        assert_eq!(object::TPDO_ENTRIES, [0x6041_0010, 0x6064_0020]);
        assert_eq!(object::RPDO_ENTRIES, [0x6040_0010, 0x607A_0020]);
        assert_eq!(object::name(0x1A02, 0), "TPDO3 mapping, number of entries");
        assert_eq!(object::name(0x1402, 2), "RPDO3 transmission type");
    }

    #[test]
    fn interpolation_periods_and_frame_bits() {
        assert_eq!(interpolation_period(0.002), Some((2, -3)));
        assert_eq!(interpolation_period(0.005), Some((5, -3)));
        assert_eq!(interpolation_period(1.0 / 400.0), Some((25, -4)));
        assert_eq!(interpolation_period(50e-6), Some((5, -5)));
        assert_eq!(interpolation_period(1.0), Some((100, -2)));
        assert_eq!(interpolation_period(1.0 / 300.0), None);
        // 6-byte PDO: 48 + 47 + 20 = 115 bits; SYNC: 55 bits; 8 bytes: 135 bits.
        assert_eq!(frame_bits(6), 115);
        assert_eq!(frame_bits(0), 55);
        assert_eq!(frame_bits(8), 135);
    }

    proptest! {
        #[test]
        fn pdo_round_trips(node in 1u8..=127, pdo in 1u8..=4, cw in any::<u16>(), pos in any::<i32>()) {
            let r = rpdo(cob::rpdo(pdo, node), cw, pos);
            prop_assert_eq!(r.id, cob::rpdo(pdo, node));
            prop_assert_eq!(parse_rpdo(&r), Some((cw, pos)));
            prop_assert_eq!(parse_tpdo(&tpdo(cob::tpdo(pdo, node), cw, pos)), Some((cw, pos)));
            prop_assert_eq!(parse_heartbeat(&heartbeat_frame(node, 5)), Some((node, 5)));
            prop_assert_eq!(parse_emcy(&emcy_frame(node, 0x8611, 1)), Some((node, 0x8611)));
            prop_assert_eq!(parse_emcy(&sync_frame()), None);
        }

        #[test]
        fn sdo_values_round_trip(node in 1u8..=127, index in any::<u16>(), sub in any::<u8>(),
                                 value in any::<u32>(), len in prop::sample::select(vec![1u8, 2, 4])) {
            let v = if len == 4 { value } else { value & ((1 << (8 * len as u32)) - 1) };
            prop_assert_eq!(sdo_request(&sdo_download(node, index, sub, v, len)),
                Some((node, SdoRequest::Download { index, sub, value: v, len })));
            prop_assert_eq!(sdo_reply(&sdo_upload_reply(node, index, sub, v, len)),
                Some((node, SdoReply::Uploaded { index, sub, value: v })));
        }
    }
}
