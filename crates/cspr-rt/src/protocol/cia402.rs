//! CANopen (CiA 301) frames and the CiA 402 drive state machine for
//! cyclic synchronous position (mode of operation 8). Node IDs are the
//! cable numbers (1…8). PDO mapping used (the common CSP default, see
//! `docs/protocol.md`):
//!
//! - RPDO1 `0x200 + node`: controlword `0x6040` (u16) + target position `0x607A` (i32);
//! - TPDO1 `0x180 + node`: statusword `0x6041` (u16) + position actual `0x6064` (i32),
//!   sent by each drive after every SYNC.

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
}

/// NMT commands.
pub mod nmt {
    pub const START: u8 = 0x01;
    pub const STOP: u8 = 0x02;
    pub const PRE_OPERATIONAL: u8 = 0x80;
    pub const RESET_NODE: u8 = 0x81;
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
    pub const FAULT_RESET: u16 = 0x0080;
}

/// Object dictionary indices used.
pub mod object {
    pub const CONTROLWORD: u16 = 0x6040;
    pub const STATUSWORD: u16 = 0x6041;
    pub const MODES_OF_OPERATION: u16 = 0x6060;
    pub const TARGET_POSITION: u16 = 0x607A;
    pub const POSITION_ACTUAL: u16 = 0x6064;
    /// Mode of operation: cyclic synchronous position.
    pub const MODE_CSP: u8 = 8;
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

/// Expedited SDO download (write) of 1, 2 or 4 bytes.
pub fn sdo_download(node: u8, index: u16, sub: u8, value: &[u8]) -> CanFrame {
    let n = value.len().clamp(1, 4);
    let cmd = 0x23 | (((4 - n) as u8) << 2);
    let mut d = [0u8; 8];
    d[0] = cmd;
    d[1..3].copy_from_slice(&index.to_le_bytes());
    d[3] = sub;
    d[4..4 + n].copy_from_slice(&value[..n]);
    CanFrame::new(cob::SDO_RX + u16::from(node), &d)
}

/// `(node, Ok((index, sub)))` for a download acknowledgement, `(node, Err(abort code))`.
pub type SdoReply = (u8, Result<(u16, u8), u32>);

/// Decode an SDO reply.
pub fn sdo_reply(f: &CanFrame) -> Option<SdoReply> {
    if !(cob::SDO_TX + 1..=cob::SDO_TX + 0x7F).contains(&f.id) || f.len != 8 {
        return None;
    }
    let node = (f.id - cob::SDO_TX) as u8;
    let index = u16::from_le_bytes([f.data[1], f.data[2]]);
    match f.data[0] {
        0x60 => Some((node, Ok((index, f.data[3])))),
        0x80 => Some((
            node,
            Err(u32::from_le_bytes([
                f.data[4], f.data[5], f.data[6], f.data[7],
            ])),
        )),
        _ => None,
    }
}

/// Decode an expedited SDO download request (device side): `(node, index, sub, value)`.
pub fn sdo_request(f: &CanFrame) -> Option<(u8, u16, u8, u32)> {
    if !(cob::SDO_RX + 1..=cob::SDO_RX + 0x7F).contains(&f.id) || f.len != 8 {
        return None;
    }
    if f.data[0] & 0xE3 != 0x23 {
        return None;
    }
    let n = 4 - ((f.data[0] >> 2) & 0x3) as usize;
    let mut v = [0u8; 4];
    v[..n].copy_from_slice(&f.data[4..4 + n]);
    Some((
        (f.id - cob::SDO_RX) as u8,
        u16::from_le_bytes([f.data[1], f.data[2]]),
        f.data[3],
        u32::from_le_bytes(v),
    ))
}

/// The device's acknowledgement of a download.
pub fn sdo_ack(node: u8, index: u16, sub: u8) -> CanFrame {
    let i = index.to_le_bytes();
    CanFrame::new(
        cob::SDO_TX + u16::from(node),
        &[0x60, i[0], i[1], sub, 0, 0, 0, 0],
    )
}

/// The device's abort of a request.
pub fn sdo_abort(node: u8, index: u16, sub: u8, code: u32) -> CanFrame {
    let i = index.to_le_bytes();
    let c = code.to_le_bytes();
    CanFrame::new(
        cob::SDO_TX + u16::from(node),
        &[0x80, i[0], i[1], sub, c[0], c[1], c[2], c[3]],
    )
}

pub fn rpdo1(node: u8, controlword: u16, target: i32) -> CanFrame {
    let c = controlword.to_le_bytes();
    let t = target.to_le_bytes();
    CanFrame::new(
        cob::RPDO1 + u16::from(node),
        &[c[0], c[1], t[0], t[1], t[2], t[3]],
    )
}

/// `(node, controlword, target)` of an RPDO1.
pub fn parse_rpdo1(f: &CanFrame) -> Option<(u8, u16, i32)> {
    if !(cob::RPDO1 + 1..=cob::RPDO1 + 0x7F).contains(&f.id) || f.len != 6 {
        return None;
    }
    let d = &f.data;
    Some((
        (f.id - cob::RPDO1) as u8,
        u16::from_le_bytes([d[0], d[1]]),
        i32::from_le_bytes([d[2], d[3], d[4], d[5]]),
    ))
}

pub fn tpdo1(node: u8, statusword: u16, position: i32) -> CanFrame {
    let s = statusword.to_le_bytes();
    let p = position.to_le_bytes();
    CanFrame::new(
        cob::TPDO1 + u16::from(node),
        &[s[0], s[1], p[0], p[1], p[2], p[3]],
    )
}

/// `(node, statusword, position actual)` of a TPDO1.
pub fn parse_tpdo1(f: &CanFrame) -> Option<(u8, u16, i32)> {
    if !(cob::TPDO1 + 1..=cob::TPDO1 + 0x7F).contains(&f.id) || f.len != 6 {
        return None;
    }
    let d = &f.data;
    Some((
        (f.id - cob::TPDO1) as u8,
        u16::from_le_bytes([d[0], d[1]]),
        i32::from_le_bytes([d[2], d[3], d[4], d[5]]),
    ))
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

    #[test]
    fn sdo_mode_write() {
        let f = sdo_download(3, object::MODES_OF_OPERATION, 0, &[object::MODE_CSP]);
        assert_eq!(f.id, 0x603);
        assert_eq!(f.payload(), &[0x2F, 0x60, 0x60, 0x00, 0x08, 0, 0, 0]);
        assert_eq!(sdo_request(&f), Some((3, 0x6060, 0, 8)));
        assert_eq!(
            sdo_reply(&sdo_ack(3, 0x6060, 0)),
            Some((3, Ok((0x6060, 0))))
        );
        assert_eq!(
            sdo_reply(&sdo_abort(3, 0x6060, 0, 0x0609_0030)),
            Some((3, Err(0x0609_0030)))
        );
    }

    proptest! {
        #[test]
        fn pdo_round_trips(node in 1u8..=127, cw in any::<u16>(), pos in any::<i32>()) {
            prop_assert_eq!(parse_rpdo1(&rpdo1(node, cw, pos)), Some((node, cw, pos)));
            prop_assert_eq!(parse_tpdo1(&tpdo1(node, cw, pos)), Some((node, cw, pos)));
            prop_assert_eq!(parse_heartbeat(&heartbeat_frame(node, 5)), Some((node, 5)));
            prop_assert_eq!(parse_emcy(&emcy_frame(node, 0x8611, 1)), Some((node, 0x8611)));
            prop_assert_eq!(parse_emcy(&sync_frame()), None);
        }
    }
}
