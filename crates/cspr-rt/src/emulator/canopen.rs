//! One emulated CiA 402 drive behind the slcan adapter of `cspr winch-sim`,
//! as it leaves the factory: pre-operational after boot-up, no heartbeat
//! (0x1017 = 0), no mode of operation (0x6060 = 0), CiA 402's predefined
//! PDO set (RPDO1 controlword, RPDO3 controlword + target position, TPDO1
//! statusword, TPDO3 statusword + position actual value; PDOs 1 and 3
//! valid, 2 and 4 invalid) with transmission type 255 (event-driven: a
//! TPDO goes out when its statusword changes; an RPDO acts at once). It
//! answers expedited SDOs (and aborts what CiA 301 forbids: remapping a
//! valid PDO, entries while the count is not 0, unknown objects, read-only
//! objects), packs and unpacks PDOs by their mapping, and takes
//! [`Options::state_syncs`](super::Options) SYNCs for every state
//! transition of the CiA 402 state machine.

use crate::drive::Drive;
use crate::protocol::cia402::{self, DriveState, SdoRequest, cob, heartbeat, nmt, object};
use crate::protocol::slcan::CanFrame;
use crate::transport::fault;

/// A PDO's communication and mapping parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Pdo {
    cob_id: u32,
    transmission: u8,
    count: u8,
    entries: [u32; 8],
}

impl Pdo {
    fn new(cob_id: u16, valid: bool, entries: &[u32]) -> Pdo {
        let mut e = [0; 8];
        e[..entries.len()].copy_from_slice(entries);
        Pdo {
            cob_id: u32::from(cob_id) | if valid { 0 } else { cob::INVALID },
            transmission: 255,
            count: entries.len() as u8,
            entries: e,
        }
    }

    fn valid(&self) -> bool {
        self.cob_id & cob::INVALID == 0
    }

    fn id(&self) -> u16 {
        (self.cob_id & 0x7FF) as u16
    }

    fn synchronous(&self) -> bool {
        self.transmission <= 240
    }
}

/// SDO abort codes (CiA 301) the drive answers with.
mod abort {
    pub const UNSUPPORTED: u32 = 0x0601_0000;
    pub const READ_ONLY: u32 = 0x0601_0002;
    pub const NO_OBJECT: u32 = 0x0602_0000;
    pub const NOT_MAPPABLE: u32 = 0x0604_0041;
    pub const PDO_TOO_LONG: u32 = 0x0604_0042;
    pub const NO_SUB: u32 = 0x0609_0011;
    pub const INVALID_VALUE: u32 = 0x0609_0030;
    pub const DEVICE_STATE: u32 = 0x0800_0022;
}

/// The bit length of a mappable object (`None`: not mappable).
fn mappable(index: u16) -> Option<u8> {
    match index {
        object::CONTROLWORD | object::STATUSWORD => Some(16),
        object::TARGET_POSITION | object::POSITION_ACTUAL => Some(32),
        object::MODES_OF_OPERATION | object::MODES_OF_OPERATION_DISPLAY => Some(8),
        _ => None,
    }
}

/// The communication and object-dictionary side of one drive.
#[derive(Debug, Clone)]
pub struct CanDrive {
    pub node: u8,
    /// NMT state as its heartbeat byte.
    pub nmt: u8,
    pub heartbeat_ms: u16,
    pub state: DriveState,
    mode: i8,
    controlword: u16,
    /// The controlword of the last SYNC (fault reset acts on bit 7's rising edge).
    last_controlword: u16,
    /// SYNCs since a transition was first requested.
    pending: u32,
    state_syncs: u32,
    pub target: i32,
    interpolation: (u8, i8),
    following_window: u32,
    following_timeout: u16,
    rpdo: [Pdo; 4],
    tpdo: [Pdo; 4],
    /// RPDO data received, waiting for the next SYNC (synchronous RPDOs).
    buffered: [Option<CanFrame>; 4],
    /// Statusword last sent by each event-driven TPDO.
    sent_sw: [Option<u16>; 4],
    /// An EMCY is due (fault latched).
    pub emcy_due: bool,
}

impl CanDrive {
    pub fn new(node: u8, position: i32, state_syncs: u32) -> CanDrive {
        use object::mapping;
        let cw = mapping(object::CONTROLWORD, 0, 16);
        let sw = mapping(object::STATUSWORD, 0, 16);
        CanDrive {
            node,
            nmt: heartbeat::PRE_OPERATIONAL,
            heartbeat_ms: 0,
            state: DriveState::SwitchOnDisabled,
            mode: 0,
            controlword: 0,
            last_controlword: 0,
            pending: 0,
            state_syncs: state_syncs.max(1),
            target: position,
            interpolation: (1, -3),
            following_window: 10_000,
            following_timeout: 0,
            rpdo: [
                Pdo::new(cob::rpdo(1, node), true, &[cw]),
                Pdo::new(
                    cob::rpdo(2, node),
                    false,
                    &[cw, mapping(object::MODES_OF_OPERATION, 0, 8)],
                ),
                Pdo::new(cob::rpdo(3, node), true, &object::RPDO_ENTRIES),
                Pdo::new(cob::rpdo(4, node), false, &[cw, mapping(0x60FF, 0, 32)]),
            ],
            tpdo: [
                Pdo::new(cob::tpdo(1, node), true, &[sw]),
                Pdo::new(
                    cob::tpdo(2, node),
                    false,
                    &[sw, mapping(object::MODES_OF_OPERATION_DISPLAY, 0, 8)],
                ),
                Pdo::new(cob::tpdo(3, node), true, &object::TPDO_ENTRIES),
                Pdo::new(cob::tpdo(4, node), false, &[sw, mapping(0x606C, 0, 32)]),
            ],
            buffered: [None; 4],
            sent_sw: [None; 4],
            emcy_due: false,
        }
    }

    fn statusword(&self) -> u16 {
        self.state.statusword()
    }

    /// Read an object: `(value, length in bytes)` or the abort code.
    fn read(&self, index: u16, sub: u8, drive: &Drive) -> Result<(u32, u8), u32> {
        match (index, sub) {
            (object::DEVICE_TYPE, 0) => Ok((0x0002_0000 | object::PROFILE_402, 4)),
            (object::ERROR_REGISTER, 0) => Ok((u32::from(self.state == DriveState::Fault), 1)),
            (object::HEARTBEAT_PRODUCER, 0) => Ok((u32::from(self.heartbeat_ms), 2)),
            (0x1400..=0x1403, _) | (0x1800..=0x1803, _) => {
                let p = self.pdo(index);
                match sub {
                    0 => Ok((2, 1)),
                    object::SUB_COB_ID => Ok((p.cob_id, 4)),
                    object::SUB_TRANSMISSION_TYPE => Ok((u32::from(p.transmission), 1)),
                    _ => Err(abort::NO_SUB),
                }
            }
            (0x1600..=0x1603, _) | (0x1A00..=0x1A03, _) => {
                let p = self.pdo(index);
                match sub {
                    0 => Ok((u32::from(p.count), 1)),
                    1..=8 => Ok((p.entries[sub as usize - 1], 4)),
                    _ => Err(abort::NO_SUB),
                }
            }
            (object::CONTROLWORD, 0) => Ok((u32::from(self.controlword), 2)),
            (object::STATUSWORD, 0) => Ok((u32::from(self.statusword()), 2)),
            (object::MODES_OF_OPERATION, 0) | (object::MODES_OF_OPERATION_DISPLAY, 0) => {
                Ok((u32::from(self.mode as u8), 1))
            }
            (object::POSITION_ACTUAL, 0) => Ok((drive.reported() as u32, 4)),
            (object::TARGET_POSITION, 0) => Ok((self.target as u32, 4)),
            (object::FOLLOWING_ERROR_WINDOW, 0) => Ok((self.following_window, 4)),
            (object::FOLLOWING_ERROR_TIMEOUT, 0) => Ok((u32::from(self.following_timeout), 2)),
            (object::INTERPOLATION_PERIOD, 0) => Ok((2, 1)),
            (object::INTERPOLATION_PERIOD, 1) => Ok((u32::from(self.interpolation.0), 1)),
            (object::INTERPOLATION_PERIOD, 2) => Ok((u32::from(self.interpolation.1 as u8), 1)),
            (object::INTERPOLATION_PERIOD, _) => Err(abort::NO_SUB),
            _ => Err(abort::NO_OBJECT),
        }
    }

    /// The PDO a communication (0x14xx/0x18xx) or mapping (0x16xx/0x1Axx)
    /// parameter belongs to (the low byte is the PDO number − 1).
    fn pdo(&self, index: u16) -> &Pdo {
        let k = usize::from(index & 0x3);
        if index < 0x1800 {
            &self.rpdo[k]
        } else {
            &self.tpdo[k]
        }
    }

    /// [`CanDrive::pdo`], mutable, and whether it is an RPDO.
    fn pdo_mut(&mut self, index: u16) -> (bool, &mut Pdo) {
        let k = usize::from(index & 0x3);
        if index < 0x1800 {
            (true, &mut self.rpdo[k])
        } else {
            (false, &mut self.tpdo[k])
        }
    }

    /// Write an object (CiA 301 rules for PDO parameters).
    fn write(&mut self, index: u16, sub: u8, value: u32) -> Result<(), u32> {
        match (index, sub) {
            (object::DEVICE_TYPE, 0) | (object::ERROR_REGISTER, 0) => Err(abort::READ_ONLY),
            (object::HEARTBEAT_PRODUCER, 0) => {
                self.heartbeat_ms = value as u16;
                Ok(())
            }
            (0x1400..=0x1403, _) | (0x1800..=0x1803, _) => {
                let (rx, p) = self.pdo_mut(index);
                match sub {
                    object::SUB_COB_ID => {
                        // A valid PDO's COB-ID may only change by disabling it first.
                        if p.valid()
                            && value & cob::INVALID == 0
                            && value & 0x7FF != p.cob_id & 0x7FF
                        {
                            return Err(abort::INVALID_VALUE);
                        }
                        p.cob_id = value;
                        Ok(())
                    }
                    object::SUB_TRANSMISSION_TYPE => {
                        let t = value as u8;
                        if (241..=251).contains(&t) || (rx && (252..=253).contains(&t)) {
                            return Err(abort::INVALID_VALUE);
                        }
                        p.transmission = t;
                        Ok(())
                    }
                    0 => Err(abort::READ_ONLY),
                    _ => Err(abort::NO_SUB),
                }
            }
            (0x1600..=0x1603, _) | (0x1A00..=0x1A03, _) => {
                let (_, p) = self.pdo_mut(index);
                if p.valid() {
                    return Err(abort::DEVICE_STATE);
                }
                match sub {
                    0 => {
                        let n = value as usize;
                        if n > 8 {
                            return Err(abort::INVALID_VALUE);
                        }
                        let bits: u32 = p.entries[..n].iter().map(|e| e & 0xFF).sum();
                        if bits > 64 {
                            return Err(abort::PDO_TOO_LONG);
                        }
                        p.count = n as u8;
                        Ok(())
                    }
                    1..=8 if p.count != 0 => Err(abort::DEVICE_STATE),
                    1..=8 => {
                        let idx = (value >> 16) as u16;
                        if mappable(idx).is_none_or(|b| u32::from(b) != value & 0xFF)
                            || (value >> 8) & 0xFF != 0
                        {
                            return Err(abort::NOT_MAPPABLE);
                        }
                        p.entries[sub as usize - 1] = value;
                        Ok(())
                    }
                    _ => Err(abort::NO_SUB),
                }
            }
            (object::MODES_OF_OPERATION, 0) => match value as u8 as i8 {
                0 | 1 | 8 => {
                    self.mode = value as u8 as i8;
                    Ok(())
                }
                _ => Err(abort::INVALID_VALUE),
            },
            (object::CONTROLWORD, 0) => {
                self.controlword = value as u16;
                Ok(())
            }
            (object::FOLLOWING_ERROR_WINDOW, 0) => {
                self.following_window = value;
                Ok(())
            }
            (object::FOLLOWING_ERROR_TIMEOUT, 0) => {
                self.following_timeout = value as u16;
                Ok(())
            }
            (object::INTERPOLATION_PERIOD, 1) => {
                self.interpolation.0 = value as u8;
                Ok(())
            }
            (object::INTERPOLATION_PERIOD, 2) => {
                let i = value as u8 as i8;
                if !(-6..=0).contains(&i) {
                    return Err(abort::INVALID_VALUE);
                }
                self.interpolation.1 = i;
                Ok(())
            }
            (
                object::STATUSWORD | object::POSITION_ACTUAL | object::MODES_OF_OPERATION_DISPLAY,
                0,
            ) => Err(abort::READ_ONLY),
            (object::TARGET_POSITION, 0) => {
                self.target = value as i32;
                Ok(())
            }
            _ => Err(abort::NO_OBJECT),
        }
    }

    /// Answer an SDO request (any NMT state but stopped).
    pub fn sdo(&mut self, req: SdoRequest, drive: &Drive) -> Option<CanFrame> {
        if self.nmt == heartbeat::STOPPED {
            return None;
        }
        let node = self.node;
        Some(match req {
            SdoRequest::Upload { index, sub } => match self.read(index, sub, drive) {
                Ok((v, len)) => cia402::sdo_upload_reply(node, index, sub, v, len),
                Err(code) => cia402::sdo_abort(node, index, sub, code),
            },
            SdoRequest::Download {
                index, sub, value, ..
            } => match self.write(index, sub, value) {
                Ok(()) => cia402::sdo_ack(node, index, sub),
                Err(code) => cia402::sdo_abort(node, index, sub, code),
            },
            SdoRequest::Other { index, sub } => {
                cia402::sdo_abort(node, index, sub, abort::UNSUPPORTED)
            }
        })
    }

    /// An NMT command addressed to this node (or to all).
    pub fn nmt(&mut self, command: u8) {
        self.nmt = match command {
            nmt::START => heartbeat::OPERATIONAL,
            nmt::STOP => heartbeat::STOPPED,
            nmt::PRE_OPERATIONAL => heartbeat::PRE_OPERATIONAL,
            nmt::RESET_NODE | nmt::RESET_COMMUNICATION => heartbeat::PRE_OPERATIONAL,
            _ => self.nmt,
        }
    }

    /// The RPDO whose COB-ID is `id`, if valid.
    pub fn rpdo_index(&self, id: u16) -> Option<usize> {
        self.rpdo.iter().position(|p| p.valid() && p.id() == id)
    }

    /// An RPDO frame: unpacked by its mapping now (event-driven) or at the next SYNC.
    pub fn on_rpdo(&mut self, k: usize, f: &CanFrame) {
        if self.nmt != heartbeat::OPERATIONAL {
            return;
        }
        if self.rpdo[k].synchronous() {
            self.buffered[k] = Some(*f);
        } else {
            self.unpack(k, f);
        }
    }

    fn unpack(&mut self, k: usize, f: &CanFrame) {
        let p = self.rpdo[k];
        let mut at = 0usize;
        for &e in &p.entries[..p.count as usize] {
            let bytes = (e & 0xFF) as usize / 8;
            if at + bytes > f.len as usize {
                return; // Too short: CiA 301 would raise an EMCY; ignored here.
            }
            let mut v = [0u8; 4];
            v[..bytes].copy_from_slice(&f.data[at..at + bytes]);
            let _ = self.write((e >> 16) as u16, 0, u32::from_le_bytes(v));
            at += bytes;
        }
    }

    fn pack(&self, k: usize, drive: &Drive) -> CanFrame {
        let p = self.tpdo[k];
        let mut d = [0u8; 8];
        let mut at = 0usize;
        for &e in &p.entries[..p.count as usize] {
            let bytes = (e & 0xFF) as usize / 8;
            let v = self.read((e >> 16) as u16, 0, drive).map_or(0, |r| r.0);
            d[at..at + bytes].copy_from_slice(&v.to_le_bytes()[..bytes]);
            at += bytes;
        }
        CanFrame::new(p.id(), &d[..at])
    }

    /// The 402 state machine: a requested transition takes `state_syncs` SYNCs.
    fn advance(&mut self) {
        let cw = self.controlword;
        let edge = cw & 0x80 != 0 && self.last_controlword & 0x80 == 0;
        self.last_controlword = cw;
        let next = if self.state == DriveState::Fault {
            if edge {
                DriveState::SwitchOnDisabled
            } else {
                DriveState::Fault
            }
        } else {
            self.state.after_control(cw & !0x80)
        };
        if next == self.state {
            self.pending = 0;
            return;
        }
        self.pending += 1;
        if self.pending >= self.state_syncs || next == DriveState::SwitchOnDisabled {
            self.pending = 0;
            self.state = next;
        }
    }

    /// Latch a drive fault (from the physics or injected).
    pub fn latch_fault(&mut self) {
        if self.state != DriveState::Fault {
            self.state = DriveState::Fault;
            self.emcy_due = true;
        }
    }

    /// A SYNC: buffered RPDOs take effect, the state machine advances, the
    /// drive moves toward its target when in *Operation enabled* in CSP.
    /// Returns true when it moved.
    pub fn on_sync(&mut self, drive: &mut Drive, dt_s: f64) -> bool {
        if self.nmt != heartbeat::OPERATIONAL {
            return false;
        }
        for k in 0..4 {
            if let Some(f) = self.buffered[k].take() {
                self.unpack(k, &f);
            }
        }
        self.advance();
        if self.state == DriveState::SwitchOnDisabled {
            drive.faults &= !fault::DRIVE;
        }
        if self.state == DriveState::OperationEnabled && self.mode == object::MODE_CSP as i8 {
            drive.step(self.target, dt_s);
            true
        } else {
            // Not following: the target tracks the actual position.
            self.target = drive.reported();
            false
        }
    }

    /// The TPDOs due now: synchronous ones after a SYNC (`sync`), and
    /// event-driven ones whose statusword changed.
    pub fn tpdos(&mut self, sync: bool, drive: &Drive, out: &mut Vec<CanFrame>) {
        if self.nmt != heartbeat::OPERATIONAL {
            return;
        }
        let sw = self.statusword();
        for k in 0..4 {
            let p = self.tpdo[k];
            if !p.valid() {
                continue;
            }
            let due = if p.synchronous() {
                sync
            } else {
                self.sent_sw[k] != Some(sw)
            };
            if due {
                self.sent_sw[k] = Some(sw);
                out.push(self.pack(k, drive));
            }
        }
    }
}

/// The drives behind the adapter (node = cable number), frame by frame.
#[derive(Debug, Clone)]
pub struct Network {
    pub nodes: Vec<CanDrive>,
}

impl Network {
    /// One drive per entry of `drives`, at its position, nodes 1…n.
    pub fn new(drives: &[Drive], state_syncs: u32) -> Network {
        Network {
            nodes: drives
                .iter()
                .enumerate()
                .map(|(j, d)| CanDrive::new(j as u8 + 1, d.reported(), state_syncs))
                .collect(),
        }
    }

    /// The adapter opened: every node boots into pre-operational and says so.
    pub fn boot(&mut self, out: &mut Vec<CanFrame>) {
        for d in &mut self.nodes {
            d.nmt(nmt::RESET_NODE);
            out.push(cia402::heartbeat_frame(d.node, heartbeat::BOOT_UP));
        }
    }

    /// A frame from the host: NMT, SDO and RPDOs are answered into `out`;
    /// true for a SYNC, which the caller completes with [`Network::sync_step`]
    /// and [`Network::sync_reply`].
    pub fn on_frame(&mut self, f: &CanFrame, drives: &[Drive], out: &mut Vec<CanFrame>) -> bool {
        if f.id == cob::NMT && f.len == 2 {
            for d in self
                .nodes
                .iter_mut()
                .filter(|d| f.data[1] == 0 || f.data[1] == d.node)
            {
                let was = d.nmt;
                d.nmt(f.data[0]);
                if d.nmt != was && d.nmt == heartbeat::OPERATIONAL {
                    d.tpdos(false, &drives[d.node as usize - 1], out);
                }
            }
        } else if f.id == cob::SYNC && f.len == 0 {
            return true;
        } else if let Some((node, req)) = cia402::sdo_request(f) {
            if let Some(j) = (1..=self.nodes.len()).find(|&j| j == node as usize)
                && let Some(reply) = self.nodes[j - 1].sdo(req, &drives[j - 1])
            {
                out.push(reply);
            }
        } else {
            for (j, d) in self.nodes.iter_mut().enumerate() {
                if let Some(k) = d.rpdo_index(f.id) {
                    d.on_rpdo(k, f);
                    d.tpdos(false, &drives[j], out);
                }
            }
        }
        false
    }

    /// A SYNC, first half: latched faults, buffered RPDOs, the state
    /// machines, the motion; true when every drive followed its target.
    pub fn sync_step(&mut self, drives: &mut [Drive], dt_s: f64) -> bool {
        let mut moved = 0;
        for (d, drive) in self.nodes.iter_mut().zip(drives.iter_mut()) {
            if drive.faults & fault::DRIVE != 0 {
                d.latch_fault();
            }
            moved += usize::from(d.on_sync(drive, dt_s));
        }
        moved == self.nodes.len() && moved > 0
    }

    /// A SYNC, second half: EMCYs of new faults, then the TPDOs.
    pub fn sync_reply(&mut self, drives: &mut [Drive], out: &mut Vec<CanFrame>) {
        for (d, drive) in self.nodes.iter_mut().zip(drives.iter()) {
            if drive.faults & fault::DRIVE != 0 {
                d.latch_fault();
            }
            if std::mem::take(&mut d.emcy_due) {
                out.push(cia402::emcy_frame(d.node, 0x5400, 0x01));
            }
            d.tpdos(true, drive, out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn download(
        d: &mut CanDrive,
        index: u16,
        sub: u8,
        value: u32,
    ) -> Option<(u16, u8, Result<(), u32>)> {
        let drive = Drive::new(0, f64::INFINITY, f64::INFINITY);
        let f = d.sdo(
            SdoRequest::Download {
                index,
                sub,
                value,
                len: 4,
            },
            &drive,
        )?;
        match cia402::sdo_reply(&f)?.1 {
            cia402::SdoReply::Downloaded { index, sub } => Some((index, sub, Ok(()))),
            cia402::SdoReply::Aborted { index, sub, code } => Some((index, sub, Err(code))),
            _ => None,
        }
    }

    /// CiA 301 §7.5.2.36: mapping a valid PDO, or entries while the count
    /// is not 0, is refused; the procedure (invalid, 0, entries, n, valid) works.
    #[test]
    fn remapping_follows_cia301() {
        let mut d = CanDrive::new(2, 0, 1);
        let e = object::mapping(object::STATUSWORD, 0, 16);
        assert_eq!(
            download(&mut d, 0x1A00, 1, e).unwrap().2,
            Err(abort::DEVICE_STATE)
        );
        assert!(
            download(&mut d, 0x1800, 1, 0x182 | cob::INVALID)
                .unwrap()
                .2
                .is_ok()
        );
        assert_eq!(
            download(&mut d, 0x1A00, 1, e).unwrap().2,
            Err(abort::DEVICE_STATE)
        );
        assert!(download(&mut d, 0x1A00, 0, 0).unwrap().2.is_ok());
        assert_eq!(
            download(&mut d, 0x1A00, 1, 0x6041_0020).unwrap().2,
            Err(abort::NOT_MAPPABLE)
        );
        assert!(download(&mut d, 0x1A00, 1, e).unwrap().2.is_ok());
        assert!(download(&mut d, 0x1A00, 0, 1).unwrap().2.is_ok());
        assert!(download(&mut d, 0x1800, 1, 0x182).unwrap().2.is_ok());
        assert_eq!(
            download(&mut d, 0x1800, 1, 0x282).unwrap().2,
            Err(abort::INVALID_VALUE)
        );
        assert_eq!(
            download(&mut d, 0x1000, 0, 1).unwrap().2,
            Err(abort::READ_ONLY)
        );
        assert_eq!(
            download(&mut d, 0x2000, 0, 1).unwrap().2,
            Err(abort::NO_OBJECT)
        );
    }

    /// A transition takes `state_syncs` SYNCs; fault reset needs an edge.
    #[test]
    fn transitions_take_several_syncs() {
        let mut d = CanDrive::new(1, 0, 3);
        let mut drive = Drive::new(0, f64::INFINITY, f64::INFINITY);
        d.nmt(nmt::START);
        d.controlword = cia402::control::SHUTDOWN;
        d.on_sync(&mut drive, 0.002);
        d.on_sync(&mut drive, 0.002);
        assert_eq!(d.state, DriveState::SwitchOnDisabled);
        d.on_sync(&mut drive, 0.002);
        assert_eq!(d.state, DriveState::ReadyToSwitchOn);
        d.latch_fault();
        d.controlword = cia402::control::FAULT_RESET;
        d.last_controlword = cia402::control::FAULT_RESET;
        d.on_sync(&mut drive, 0.002);
        assert_eq!(d.state, DriveState::Fault, "no edge, no reset");
        d.controlword = 0;
        d.on_sync(&mut drive, 0.002);
        d.controlword = cia402::control::FAULT_RESET;
        d.on_sync(&mut drive, 0.002);
        assert_eq!(d.state, DriveState::SwitchOnDisabled);
    }
}
