//! One CiA 402 drive node behind a CAN bus, written from CiA 301 (NMT,
//! SDO, PDO, SYNC, EMCY, heartbeat, the predefined connection set) and
//! CiA 402 (state machine, controlword/statusword, CSP). Sans-IO: frames in
//! ([`Drive::on_frame`]), frames out, `now` given; [`Drive::poll`] runs the
//! timers (heartbeat producer and consumer, event timers).
//!
//! Object dictionary (factory values; `ro` = read-only):
//!
//! | object | meaning | factory |
//! |---|---|---|
//! | 0x1000 ro u32 | device type | 0x00020192 (CiA 402 servo) |
//! | 0x1001 ro u8 | error register | 0 (bit 0 in Fault) |
//! | 0x1005 u32 | COB-ID SYNC | 0x80 |
//! | 0x1014 ro u32 | COB-ID EMCY | 0x80 + node |
//! | 0x1016:1..2 u32 | heartbeat consumer (node << 16 \| ms) | 0 |
//! | 0x1017 u16 | heartbeat producer time [ms] | 0 |
//! | 0x1018:1..4 ro u32 | identity (vendor, product, revision, serial = node) | |
//! | 0x1400..03:1 u32, :2 u8 | RPDO1..4 COB-ID, transmission type | 0x200/0x300/0x400/0x500 + node, 255 |
//! | 0x1600..03:0..8 | RPDO mapping | 6040 / 6040+6060 / 6040+607A / 6040+60FF |
//! | 0x1800..03:1 u32, :2 u8, :3 u16, :5 u16 | TPDO1..4 COB-ID (bit 30 set), type, inhibit [100 µs], event timer [ms] | 0x4000_0180/280/380/480 + node, 255 |
//! | 0x1A00..03:0..8 | TPDO mapping | 6041 / 6041+6061 / 6041+6064 / 6041+606C |
//! | 0x603F ro u16 | error code | 0 |
//! | 0x6040 u16 | controlword | 0 |
//! | 0x6041 ro u16 | statusword | |
//! | 0x605A i16 | quick stop option code | 2 |
//! | 0x6060 i8 | modes of operation | 0 (8 = CSP, 1 = PP accepted but not moved) |
//! | 0x6061 ro i8 | modes of operation display | 0 |
//! | 0x6064 ro i32 | position actual value | `initial_position` |
//! | 0x6065 u32 | following error window [counts] | 0xFFFF_FFFF (off) |
//! | 0x6066 u16 | following error time out [ms] | 0 |
//! | 0x606C ro i32 | velocity actual value | 0 |
//! | 0x607A i32 | target position | `initial_position` |
//! | 0x60C2:1 u8, :2 i8 | interpolation time period (value · 10^index s) | 1, −3 |
//! | 0x60FF i32 | target velocity | 0 |
//! | 0x6502 ro u32 | supported drive modes | 0x81 (PP, CSP) |
//!
//! SDO server: expedited upload (`0x40` → `0x4F/0x4B/0x47/0x43`) and
//! expedited download (`0x2F/0x2B/0x27/0x23`, also `0x22` without size →
//! `0x60`). Aborts (`0x80`): 0x05040001 unknown or segmented command,
//! 0x06020000 object does not exist, 0x06090011 sub-index does not exist,
//! 0x06010002 read only, 0x06070010 length mismatch, 0x06090030 value not
//! supported (mode, transmission type 241–251/252/253, a COB-ID change while
//! the PDO is valid), 0x08000022 mapping written while the PDO is valid (or,
//! with `mapping_only_in_preop`, outside pre-operational), 0x06040043
//! mapping entry written while sub-index 0 ≠ 0, 0x06020000/0x06040041/
//! 0x06040042 a mapping enabled with a missing / unmappable object or over
//! 64 bits (CiA 301 §7.5.2.36/38: disable the PDO, set :00 = 0, write the
//! entries, set :00 = n, enable the PDO).
//!
//! CiA 402 state machine: a transition requested by the controlword (or a
//! fault reset, bit 7 rising edge) takes effect after `syncs_per_transition`
//! SYNCs (0 = at once). "Switch on + enable operation" (0x0F) from *Ready to
//! switch on* is two transitions (3 then 4). Quick stop (option code 2):
//! *Quick stop active* for `syncs_per_transition` SYNCs, then *Switch on
//! disabled*. At each SYNC the drive first samples its TPDOs (statusword and
//! position of the moment), then acts on what it received: in *Operation
//! enabled* with mode 8 the position moves `follow_gain` of the way to the
//! target (and at most `max_step_counts`).

use super::wire::CanFrame;
use std::collections::BTreeMap;
use std::time::Duration;

pub const ABORT_COMMAND: u32 = 0x0504_0001;
pub const ABORT_READ_ONLY: u32 = 0x0601_0002;
pub const ABORT_NO_OBJECT: u32 = 0x0602_0000;
pub const ABORT_NOT_MAPPABLE: u32 = 0x0604_0041;
pub const ABORT_PDO_LENGTH: u32 = 0x0604_0042;
pub const ABORT_INCOMPATIBLE: u32 = 0x0604_0043;
pub const ABORT_LENGTH: u32 = 0x0607_0010;
pub const ABORT_NO_SUBINDEX: u32 = 0x0609_0011;
pub const ABORT_VALUE: u32 = 0x0609_0030;
pub const ABORT_DEVICE_STATE: u32 = 0x0800_0022;

/// NMT states (CiA 301), with their heartbeat byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Nmt {
    PreOperational,
    Operational,
    Stopped,
}

impl Nmt {
    pub fn heartbeat_byte(self) -> u8 {
        match self {
            Nmt::PreOperational => 0x7F,
            Nmt::Operational => 0x05,
            Nmt::Stopped => 0x04,
        }
    }
}

/// CiA 402 power drive states.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    SwitchOnDisabled,
    ReadyToSwitchOn,
    SwitchedOn,
    OperationEnabled,
    QuickStopActive,
    FaultReactionActive,
    Fault,
}

impl State {
    /// Statusword bits 0–6 of the state (bit 4 voltage enabled, bit 5
    /// quick stop = not active).
    pub fn statusword_bits(self) -> u16 {
        match self {
            State::SwitchOnDisabled => 0x0040,
            State::ReadyToSwitchOn => 0x0031,
            State::SwitchedOn => 0x0033,
            State::OperationEnabled => 0x0037,
            State::QuickStopActive => 0x0017,
            State::FaultReactionActive => 0x001F,
            State::Fault => 0x0008,
        }
    }
}

/// The factory PDO/heartbeat configuration a drive starts with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Factory {
    /// CiA 402's predefined mapping for PDOs 1–4 (module table), all valid,
    /// transmission type `tpdo_type` (254 or 255) for the TPDOs and 255 for
    /// the RPDOs, heartbeat producer 0.
    Cia402 { tpdo_type: u8 },
    /// What docs/protocol.md asks for: RPDO1 = controlword + target position,
    /// TPDO1 = statusword + position actual on every SYNC (type 1), PDOs 2–4
    /// not valid, heartbeat producer `heartbeat_ms`.
    CsprDoc { heartbeat_ms: u16 },
}

/// When a scripted misbehaviour begins: at the `n`-th SYNC received while
/// already in *Operation enabled* with mode 8 (the enabling SYNC not
/// counted); the drive has followed `n − 1` targets by then.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AfterSyncs(pub u64);

/// Options of one drive. `Default` is node 1 from factory settings.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveOptions {
    pub node: u8,
    pub factory: Factory,
    pub initial_position: i32,
    /// SYNCs a state transition takes (0 = at once).
    pub syncs_per_transition: u32,
    /// Fraction of the way to the target covered per SYNC (0, 1].
    pub follow_gain: f64,
    pub max_step_counts: Option<f64>,
    /// Boot in *Fault* (error code 0x5000): needs a fault reset (0x80).
    pub start_in_fault: bool,
    /// Fault mid-run: *Fault reaction active*, *Fault*, EMCY 0x2310, stops following.
    pub fault: Option<AfterSyncs>,
    /// Position freezes silently (state stays *Operation enabled*).
    pub stall: Option<AfterSyncs>,
    /// Abort 0x08000022 for mapping writes outside pre-operational.
    pub mapping_only_in_preop: bool,
    /// Send the boot-up message (0x700 + node, 0x00) when the adapter opens.
    pub boot_up_on_open: bool,
}

impl Default for DriveOptions {
    fn default() -> Self {
        DriveOptions {
            node: 1,
            factory: Factory::Cia402 { tpdo_type: 255 },
            initial_position: 0,
            syncs_per_transition: 3,
            follow_gain: 0.5,
            max_step_counts: None,
            start_in_fault: false,
            fault: None,
            stall: None,
            mapping_only_in_preop: true,
            boot_up_on_open: false,
        }
    }
}

/// An SDO request as served.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SdoRecord {
    pub at: Duration,
    pub index: u16,
    pub sub: u8,
    /// `Some(value)` for a download (write), `None` for an upload (read).
    pub written: Option<u32>,
    /// `Ok(value)` (the value read or written) or `Err(abort code)`.
    pub result: Result<u32, u32>,
}

/// One SYNC as the drive saw it.
#[derive(Debug, Clone, PartialEq)]
pub struct SyncRecord {
    pub at: Duration,
    /// SYNCs this node has received (from 1).
    pub count: u64,
    pub nmt: Nmt,
    /// State and position actual sampled at this SYNC (what its TPDOs carry).
    pub state: State,
    pub actual: i32,
    /// Controlword and target position in effect at this SYNC.
    pub controlword: u16,
    pub target: i32,
}

/// An RPDO as received (data as on the bus).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RpdoRecord {
    pub at: Duration,
    /// PDO number 1..4.
    pub pdo: u8,
    pub data: Vec<u8>,
}

/// Everything one drive saw and did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DriveRecord {
    pub sdo: Vec<SdoRecord>,
    pub syncs: Vec<SyncRecord>,
    pub rpdos: Vec<RpdoRecord>,
    /// NMT state changes (the first is the boot).
    pub nmt: Vec<(Duration, Nmt)>,
    /// CiA 402 state changes (the first is the boot).
    pub states: Vec<(Duration, State)>,
    /// Every TPDO sent: time, PDO number, data.
    pub tpdos: Vec<(Duration, u8, Vec<u8>)>,
    /// EMCY error codes sent.
    pub emcy: Vec<(Duration, u16)>,
    pub heartbeats_sent: u64,
    /// Heartbeat consumer time-outs: (time, producer node).
    pub heartbeat_timeouts: Vec<(Duration, u8)>,
    /// RPDOs ignored for a too-short length (EMCY 0x8210).
    pub short_rpdos: u64,
}

impl DriveRecord {
    /// The targets of the SYNCs in *Operation enabled*, in order.
    pub fn enabled_targets(&self) -> Vec<i32> {
        self.syncs
            .iter()
            .filter(|s| s.state == State::OperationEnabled)
            .map(|s| s.target)
            .collect()
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Access {
    Ro,
    Rw,
}

#[derive(Debug, Clone, Copy)]
struct Entry {
    value: u32,
    size: u8,
    access: Access,
    mappable: bool,
}

/// One CiA 402 drive (sans-IO).
#[derive(Debug)]
pub struct Drive {
    pub options: DriveOptions,
    pub record: DriveRecord,
    od: BTreeMap<(u16, u8), Entry>,
    nmt: Nmt,
    state: State,
    position: f64,
    controlword: u16,
    fault_reset_edge: bool,
    pending: Option<(State, u32)>,
    enabled_syncs: u64,
    stalled: bool,
    rpdo_latch: [Option<Vec<u8>>; 4],
    tpdo_sync_count: [u32; 4],
    tpdo_last: [Option<(Duration, Vec<u8>)>; 4],
    tpdo_event_due: [Option<Duration>; 4],
    next_heartbeat: Option<Duration>,
    consumers: BTreeMap<u8, Duration>,
    following_since: Option<Duration>,
    now: Duration,
}

fn entry(value: u32, size: u8, access: Access, mappable: bool) -> Entry {
    Entry {
        value,
        size,
        access,
        mappable,
    }
}

impl Drive {
    pub fn new(options: DriveOptions) -> Self {
        let mut d = Drive {
            od: BTreeMap::new(),
            nmt: Nmt::PreOperational,
            state: State::SwitchOnDisabled,
            position: f64::from(options.initial_position),
            controlword: 0,
            fault_reset_edge: false,
            pending: None,
            enabled_syncs: 0,
            stalled: false,
            rpdo_latch: Default::default(),
            tpdo_sync_count: [0; 4],
            tpdo_last: Default::default(),
            tpdo_event_due: [None; 4],
            next_heartbeat: None,
            consumers: BTreeMap::new(),
            following_since: None,
            now: Duration::ZERO,
            record: DriveRecord::default(),
            options,
        };
        d.factory_comm();
        d.factory_app();
        d.record.nmt.push((Duration::ZERO, d.nmt));
        d.set_state(if d.options.start_in_fault {
            State::Fault
        } else {
            State::SwitchOnDisabled
        });
        if d.options.start_in_fault {
            d.put(0x603F, 0, 0x5000);
            d.put(0x1001, 0, 1);
        }
        d
    }

    pub fn node(&self) -> u8 {
        self.options.node
    }
    pub fn nmt(&self) -> Nmt {
        self.nmt
    }
    pub fn state(&self) -> State {
        self.state
    }
    pub fn position(&self) -> i32 {
        self.position.round() as i32
    }

    /// Read an object as the SDO server would (no access checks).
    pub fn object(&self, index: u16, sub: u8) -> Option<u32> {
        self.od.get(&(index, sub)).map(|e| e.value)
    }

    fn factory_comm(&mut self) {
        use Access::*;
        let n = u32::from(self.options.node);
        self.od.retain(|&(i, _), _| !(0x1000..0x2000).contains(&i));
        let od = &mut self.od;
        od.insert((0x1000, 0), entry(0x0002_0192, 4, Ro, false));
        od.insert((0x1001, 0), entry(0, 1, Ro, true));
        od.insert((0x1005, 0), entry(0x80, 4, Rw, false));
        od.insert((0x1014, 0), entry(0x80 + n, 4, Ro, false));
        od.insert((0x1016, 0), entry(2, 1, Ro, false));
        od.insert((0x1016, 1), entry(0, 4, Rw, false));
        od.insert((0x1016, 2), entry(0, 4, Rw, false));
        od.insert((0x1018, 0), entry(4, 1, Ro, false));
        od.insert((0x1018, 1), entry(0, 4, Ro, false));
        od.insert((0x1018, 2), entry(0x402, 4, Ro, false));
        od.insert((0x1018, 3), entry(1, 4, Ro, false));
        od.insert((0x1018, 4), entry(n, 4, Ro, false));
        let (hb, tpdo_type, doc) = match self.options.factory {
            Factory::Cia402 { tpdo_type } => (0, tpdo_type, false),
            Factory::CsprDoc { heartbeat_ms } => (heartbeat_ms, 1, true),
        };
        od.insert((0x1017, 0), entry(u32::from(hb), 2, Rw, false));
        let rpdo_maps: [&[u32]; 4] = if doc {
            [&[0x6040_0010, 0x607A_0020], &[], &[], &[]]
        } else {
            [
                &[0x6040_0010],
                &[0x6040_0010, 0x6060_0008],
                &[0x6040_0010, 0x607A_0020],
                &[0x6040_0010, 0x60FF_0020],
            ]
        };
        let tpdo_maps: [&[u32]; 4] = if doc {
            [&[0x6041_0010, 0x6064_0020], &[], &[], &[]]
        } else {
            [
                &[0x6041_0010],
                &[0x6041_0010, 0x6061_0008],
                &[0x6041_0010, 0x6064_0020],
                &[0x6041_0010, 0x606C_0020],
            ]
        };
        for k in 0..4u16 {
            let valid = !doc || k == 0;
            let off = if valid { 0 } else { 0x8000_0000 };
            let kk = u32::from(k);
            od.insert((0x1400 + k, 0), entry(2, 1, Ro, false));
            od.insert(
                (0x1400 + k, 1),
                entry(off | (0x200 + 0x100 * kk + n), 4, Rw, false),
            );
            od.insert((0x1400 + k, 2), entry(255, 1, Rw, false));
            od.insert((0x1800 + k, 0), entry(5, 1, Ro, false));
            od.insert(
                (0x1800 + k, 1),
                entry(off | 0x4000_0000 | (0x180 + 0x100 * kk + n), 4, Rw, false),
            );
            od.insert((0x1800 + k, 2), entry(u32::from(tpdo_type), 1, Rw, false));
            od.insert((0x1800 + k, 3), entry(0, 2, Rw, false));
            od.insert((0x1800 + k, 5), entry(0, 2, Rw, false));
            for (base, maps) in [(0x1600, rpdo_maps), (0x1A00, tpdo_maps)] {
                let m = maps[k as usize];
                od.insert((base + k, 0), entry(m.len() as u32, 1, Rw, false));
                for s in 1..=8u8 {
                    let v = m.get(s as usize - 1).copied().unwrap_or(0);
                    od.insert((base + k, s), entry(v, 4, Rw, false));
                }
            }
        }
        // A configured producer starts at power-on / reset.
        self.next_heartbeat = (hb > 0).then(|| self.now + Duration::from_millis(u64::from(hb)));
        self.consumers.clear();
        self.tpdo_last = Default::default();
        self.tpdo_sync_count = [0; 4];
        self.rpdo_latch = Default::default();
    }

    fn factory_app(&mut self) {
        use Access::*;
        let p = self.options.initial_position as u32;
        let od = &mut self.od;
        od.insert((0x603F, 0), entry(0, 2, Ro, false));
        od.insert((0x6040, 0), entry(0, 2, Rw, true));
        od.insert((0x6041, 0), entry(0, 2, Ro, true));
        od.insert((0x605A, 0), entry(2, 2, Rw, false));
        od.insert((0x6060, 0), entry(0, 1, Rw, true));
        od.insert((0x6061, 0), entry(0, 1, Ro, true));
        od.insert((0x6064, 0), entry(p, 4, Ro, true));
        od.insert((0x6065, 0), entry(0xFFFF_FFFF, 4, Rw, false));
        od.insert((0x6066, 0), entry(0, 2, Rw, false));
        od.insert((0x606C, 0), entry(0, 4, Ro, true));
        od.insert((0x607A, 0), entry(p, 4, Rw, true));
        od.insert((0x60C2, 0), entry(2, 1, Ro, false));
        od.insert((0x60C2, 1), entry(1, 1, Rw, false));
        od.insert((0x60C2, 2), entry(0xFD, 1, Rw, false));
        od.insert((0x60FF, 0), entry(0, 4, Rw, true));
        od.insert((0x6502, 0), entry(0x81, 4, Ro, false));
    }

    fn put(&mut self, index: u16, sub: u8, value: u32) {
        if let Some(e) = self.od.get_mut(&(index, sub)) {
            e.value = value;
        }
    }

    fn get(&self, index: u16, sub: u8) -> u32 {
        self.object(index, sub).unwrap_or(0)
    }

    fn set_state(&mut self, s: State) {
        if self.record.states.last().map(|x| x.1) != Some(s) {
            self.record.states.push((self.now, s));
        }
        self.state = s;
        self.refresh();
    }

    fn set_nmt(&mut self, s: Nmt) {
        if self.nmt != s {
            self.record.nmt.push((self.now, s));
        }
        let entering_op = s == Nmt::Operational && self.nmt != Nmt::Operational;
        self.nmt = s;
        if entering_op {
            self.tpdo_last = Default::default();
            self.tpdo_sync_count = [0; 4];
        }
    }

    /// Statusword, position and mode display into the dictionary.
    fn refresh(&mut self) {
        let mut sw = self.state.statusword_bits() | 0x0200; // bit 9 remote
        let csp = self.get(0x6061, 0) == 8;
        if self.state == State::OperationEnabled && csp && !self.stalled {
            sw |= 0x1000; // CSP bit 12: drive follows the command value
        }
        if self.following_error_active() {
            sw |= 0x2000; // CSP bit 13: following error
        }
        self.put(0x6041, 0, u32::from(sw));
        self.put(0x6064, 0, self.position() as u32);
    }

    fn following_error_active(&self) -> bool {
        let window = self.get(0x6065, 0);
        let timeout = Duration::from_millis(u64::from(self.get(0x6066, 0)));
        window != 0xFFFF_FFFF
            && self
                .following_since
                .is_some_and(|t| self.now.saturating_sub(t) >= timeout)
    }

    fn emcy(&mut self, code: u16, out: &mut Vec<CanFrame>) {
        self.record.emcy.push((self.now, code));
        if self.nmt == Nmt::Stopped {
            return;
        }
        let reg = self.get(0x1001, 0) as u8;
        let id = (self.get(0x1014, 0) & 0x7FF) as u16;
        let c = code.to_le_bytes();
        out.push(CanFrame::new(id, &[c[0], c[1], reg, 0, 0, 0, 0, 0]));
    }

    fn enter_fault(&mut self, code: u16, out: &mut Vec<CanFrame>) {
        self.put(0x603F, 0, u32::from(code));
        self.put(0x1001, 0, 1);
        self.pending = None;
        self.set_state(State::FaultReactionActive);
        self.emcy(code, out);
        self.set_state(State::Fault);
    }

    /// The boot-up message (after power-on or an NMT reset).
    pub fn boot_up(&mut self, out: &mut Vec<CanFrame>) {
        out.push(CanFrame::new(0x700 + u16::from(self.options.node), &[0]));
        let hb = self.get(0x1017, 0);
        self.next_heartbeat = (hb > 0).then(|| self.now + Duration::from_millis(u64::from(hb)));
    }

    /// A frame seen on the bus.
    pub fn on_frame(&mut self, f: &CanFrame, now: Duration, out: &mut Vec<CanFrame>) {
        self.now = now;
        if f.extended || f.rtr {
            return;
        }
        let id = f.id as u16;
        let n = u16::from(self.options.node);
        if id == 0 {
            return self.on_nmt(f, out);
        }
        if id == 0x700 + n {
            return;
        }
        if (0x701..=0x77F).contains(&id) {
            let producer = (id - 0x700) as u8;
            if self.consumer_time(producer).is_some() {
                self.consumers.insert(producer, now);
            }
            return;
        }
        if self.nmt == Nmt::Stopped {
            return;
        }
        if id == (self.get(0x1005, 0) & 0x7FF) as u16 && f.len == 0 {
            return self.on_sync(out);
        }
        if id == 0x600 + n {
            if let Some(reply) = self.on_sdo(f.bytes(), out) {
                out.push(CanFrame::new(0x580 + n, &reply));
            }
            return;
        }
        if self.nmt == Nmt::Operational {
            for k in 0..4u16 {
                let cob = self.get(0x1400 + k, 1);
                if cob & 0x8000_0000 == 0 && (cob & 0x7FF) as u16 == id {
                    self.on_rpdo(k as usize, f, out);
                }
            }
        }
        self.events(out);
    }

    fn consumer_time(&self, producer: u8) -> Option<Duration> {
        (1..=2).find_map(|s| {
            let v = self.get(0x1016, s);
            let ms = v & 0xFFFF;
            (ms > 0 && ((v >> 16) & 0xFF) as u8 == producer)
                .then(|| Duration::from_millis(u64::from(ms)))
        })
    }

    fn on_nmt(&mut self, f: &CanFrame, out: &mut Vec<CanFrame>) {
        if f.len != 2 || (f.data[1] != 0 && f.data[1] != self.options.node) {
            return;
        }
        match f.data[0] {
            0x01 => self.set_nmt(Nmt::Operational),
            0x02 => self.set_nmt(Nmt::Stopped),
            0x80 => self.set_nmt(Nmt::PreOperational),
            0x81 => {
                // Reset node: the whole dictionary to factory, the drive restarts.
                self.factory_comm();
                self.factory_app();
                self.position = f64::from(self.get(0x6064, 0) as i32);
                self.controlword = 0;
                self.pending = None;
                self.stalled = false;
                self.enabled_syncs = 0;
                self.set_state(if self.options.start_in_fault {
                    State::Fault
                } else {
                    State::SwitchOnDisabled
                });
                self.set_nmt(Nmt::PreOperational);
                self.boot_up(out);
            }
            0x82 => {
                self.factory_comm();
                self.set_nmt(Nmt::PreOperational);
                self.boot_up(out);
            }
            _ => {}
        }
    }

    fn on_rpdo(&mut self, k: usize, f: &CanFrame, out: &mut Vec<CanFrame>) {
        self.record.rpdos.push(RpdoRecord {
            at: self.now,
            pdo: k as u8 + 1,
            data: f.bytes().to_vec(),
        });
        let bytes = self.map_bytes(0x1600 + k as u16);
        if (f.len as usize) < bytes {
            self.record.short_rpdos += 1;
            return self.emcy(0x8210, out);
        }
        let kind = self.get(0x1400 + k as u16, 2);
        if kind <= 240 {
            self.rpdo_latch[k] = Some(f.bytes().to_vec());
        } else {
            self.apply_rpdo(k, f.bytes(), out);
        }
    }

    fn map_bytes(&self, map: u16) -> usize {
        let count = self.get(map, 0) as u8;
        (1..=count)
            .map(|s| (self.get(map, s) & 0xFF) as usize / 8)
            .sum()
    }

    fn apply_rpdo(&mut self, k: usize, data: &[u8], out: &mut Vec<CanFrame>) {
        let map = 0x1600 + k as u16;
        let mut at = 0;
        for s in 1..=self.get(map, 0) as u8 {
            let e = self.get(map, s);
            let (index, sub, bits) = ((e >> 16) as u16, ((e >> 8) & 0xFF) as u8, e & 0xFF);
            let len = bits as usize / 8;
            let mut v = [0u8; 4];
            v[..len].copy_from_slice(&data[at..at + len]);
            at += len;
            self.write_local(index, sub, u32::from_le_bytes(v), out);
        }
    }

    /// A write by RPDO or SDO after the access checks.
    fn write_local(&mut self, index: u16, sub: u8, value: u32, _out: &mut Vec<CanFrame>) {
        match (index, sub) {
            (0x6040, 0) => self.on_controlword(value as u16),
            (0x6060, 0) => {
                self.put(0x6060, 0, value);
                self.put(0x6061, 0, value);
                self.refresh();
            }
            (0x1017, 0) => {
                self.put(index, sub, value);
                self.next_heartbeat = (value > 0).then_some(self.now);
            }
            (0x1016, _) => {
                self.put(index, sub, value);
                self.consumers.clear();
            }
            _ => self.put(index, sub, value),
        }
    }

    fn on_controlword(&mut self, cw: u16) {
        let rising = cw & 0x80 != 0 && self.controlword & 0x80 == 0;
        self.controlword = cw;
        self.put(0x6040, 0, u32::from(cw));
        if rising && self.state == State::Fault {
            self.fault_reset_edge = true;
        }
        self.plan_transition();
    }

    /// The state the controlword asks for next from the current state.
    fn requested(&self) -> Option<State> {
        use State::*;
        let cw = self.controlword;
        let shutdown = cw & 0x87 == 0x06;
        let switch_on = cw & 0x8F == 0x07;
        let enable = cw & 0x8F == 0x0F;
        let disable_voltage = cw & 0x82 == 0x00;
        let quick_stop = cw & 0x86 == 0x02;
        match self.state {
            SwitchOnDisabled if shutdown => Some(ReadyToSwitchOn),
            ReadyToSwitchOn if switch_on || enable => Some(SwitchedOn),
            ReadyToSwitchOn if disable_voltage || quick_stop => Some(SwitchOnDisabled),
            SwitchedOn if enable => Some(OperationEnabled),
            SwitchedOn if shutdown => Some(ReadyToSwitchOn),
            SwitchedOn if disable_voltage || quick_stop => Some(SwitchOnDisabled),
            OperationEnabled if switch_on => Some(SwitchedOn),
            OperationEnabled if shutdown => Some(ReadyToSwitchOn),
            OperationEnabled if disable_voltage => Some(SwitchOnDisabled),
            OperationEnabled if quick_stop => Some(QuickStopActive),
            QuickStopActive if disable_voltage => Some(SwitchOnDisabled),
            // Option code 2: after the quick-stop ramp, Switch on disabled.
            QuickStopActive => Some(SwitchOnDisabled),
            Fault if self.fault_reset_edge => Some(SwitchOnDisabled),
            _ => None,
        }
    }

    fn plan_transition(&mut self) {
        match self.requested() {
            None => self.pending = None,
            Some(s) => {
                if self.pending.map(|p| p.0) != Some(s) {
                    self.pending = Some((s, self.options.syncs_per_transition));
                }
                // Zero SYNCs per transition: take them now (bounded chain).
                for _ in 0..8 {
                    if self.options.syncs_per_transition != 0 || self.pending.is_none() {
                        break;
                    }
                    self.step_transition();
                }
            }
        }
    }

    /// Take the pending transition if its SYNCs have passed.
    fn step_transition(&mut self) {
        let Some((s, left)) = self.pending else {
            return;
        };
        if left > 1 {
            self.pending = Some((s, left - 1));
            return;
        }
        self.pending = None;
        if self.state == State::Fault {
            self.fault_reset_edge = false;
            self.put(0x603F, 0, 0);
            self.put(0x1001, 0, 0);
        }
        if s == State::OperationEnabled {
            // CSP: the interpolator starts from where the drive stands.
            self.following_since = None;
        }
        self.set_state(s);
        // A controlword may ask for more (0x0F from Ready to switch on).
        if let Some(next) = self.requested() {
            self.pending = Some((next, self.options.syncs_per_transition));
        }
    }

    fn on_sync(&mut self, out: &mut Vec<CanFrame>) {
        self.record.syncs.push(SyncRecord {
            at: self.now,
            count: self.record.syncs.len() as u64 + 1,
            nmt: self.nmt,
            state: self.state,
            actual: self.position(),
            controlword: self.controlword,
            target: self.get(0x607A, 0) as i32,
        });
        // 1. TPDOs sample the drive at the SYNC.
        if self.nmt == Nmt::Operational {
            for k in 0..4 {
                let kind = self.get(0x1800 + k as u16, 2);
                if self.tpdo_valid(k) && (1..=240).contains(&kind) {
                    self.tpdo_sync_count[k] += 1;
                    if self.tpdo_sync_count[k] >= kind {
                        self.tpdo_sync_count[k] = 0;
                        self.send_tpdo(k, out);
                    }
                } else if self.tpdo_valid(k) && kind == 0 {
                    let data = self.tpdo_data(k);
                    if self.tpdo_last[k].as_ref().map(|x| &x.1) != Some(&data) {
                        self.send_tpdo(k, out);
                    }
                }
            }
            // 2. Synchronous RPDOs received since the last SYNC take effect.
            for k in 0..4 {
                if let Some(d) = self.rpdo_latch[k].take() {
                    self.apply_rpdo(k, &d, out);
                }
            }
        }
        // 3. The drive's cycle: state machine and position control.
        let was_enabled = self.state == State::OperationEnabled;
        if self.state == State::QuickStopActive && self.pending.is_none() {
            self.plan_transition();
        }
        self.step_transition();
        let csp = self.get(0x6061, 0) == 8;
        if was_enabled && self.state == State::OperationEnabled && csp {
            self.enabled_syncs += 1;
            if let Some(AfterSyncs(n)) = self.options.stall
                && self.enabled_syncs >= n
            {
                self.stalled = true;
            }
            if let Some(AfterSyncs(n)) = self.options.fault
                && self.enabled_syncs >= n
            {
                self.enter_fault(0x2310, out);
            }
        }
        if self.state == State::OperationEnabled && csp && !self.stalled {
            let target = f64::from(self.get(0x607A, 0) as i32);
            let mut step = (target - self.position) * self.options.follow_gain;
            if let Some(m) = self.options.max_step_counts {
                step = step.clamp(-m, m);
            }
            self.position += step;
        }
        let err =
            (i64::from(self.get(0x607A, 0) as i32) - i64::from(self.position())).unsigned_abs();
        if self.state == State::OperationEnabled && err > u64::from(self.get(0x6065, 0)) {
            self.following_since.get_or_insert(self.now);
        } else {
            self.following_since = None;
        }
        self.refresh();
        self.events(out);
    }

    fn tpdo_valid(&self, k: usize) -> bool {
        self.get(0x1800 + k as u16, 1) & 0x8000_0000 == 0 && self.get(0x1A00 + k as u16, 0) > 0
    }

    fn tpdo_data(&self, k: usize) -> Vec<u8> {
        let map = 0x1A00 + k as u16;
        let mut data = Vec::with_capacity(8);
        for s in 1..=self.get(map, 0) as u8 {
            let e = self.get(map, s);
            let v = self.get((e >> 16) as u16, ((e >> 8) & 0xFF) as u8);
            data.extend_from_slice(&v.to_le_bytes()[..(e & 0xFF) as usize / 8]);
        }
        data
    }

    fn send_tpdo(&mut self, k: usize, out: &mut Vec<CanFrame>) {
        let data = self.tpdo_data(k);
        let id = (self.get(0x1800 + k as u16, 1) & 0x7FF) as u16;
        out.push(CanFrame::new(id, &data));
        self.record
            .tpdos
            .push((self.now, k as u8 + 1, data.clone()));
        self.tpdo_last[k] = Some((self.now, data));
        let timer = self.get(0x1800 + k as u16, 5);
        self.tpdo_event_due[k] =
            (timer > 0).then(|| self.now + Duration::from_millis(u64::from(timer)));
    }

    /// Event-driven TPDOs (types 254/255): on a change of their data (after
    /// the inhibit time) or when their event timer expires.
    fn events(&mut self, out: &mut Vec<CanFrame>) {
        if self.nmt != Nmt::Operational {
            return;
        }
        for k in 0..4 {
            let kind = self.get(0x1800 + k as u16, 2);
            if !self.tpdo_valid(k) || kind < 254 {
                continue;
            }
            let inhibit = Duration::from_micros(100 * u64::from(self.get(0x1800 + k as u16, 3)));
            let data = self.tpdo_data(k);
            let changed = match &self.tpdo_last[k] {
                None => true,
                Some((t, d)) => *d != data && self.now >= *t + inhibit,
            };
            let timer = self.tpdo_event_due[k].is_some_and(|t| self.now >= t);
            if changed || timer {
                self.send_tpdo(k, out);
            }
        }
    }

    /// Timers: heartbeat producer, heartbeat consumers, event timers.
    pub fn poll(&mut self, now: Duration, out: &mut Vec<CanFrame>) {
        self.now = now;
        if let Some(t) = self.next_heartbeat
            && now >= t
        {
            let hb = u64::from(self.get(0x1017, 0));
            out.push(CanFrame::new(
                0x700 + u16::from(self.options.node),
                &[self.nmt.heartbeat_byte()],
            ));
            self.record.heartbeats_sent += 1;
            self.next_heartbeat = Some(t + Duration::from_millis(hb));
            if self.next_heartbeat < Some(now) {
                self.next_heartbeat = Some(now + Duration::from_millis(hb));
            }
        }
        let expired: Vec<u8> = self
            .consumers
            .iter()
            .filter(|&(&p, &last)| {
                self.consumer_time(p)
                    .is_some_and(|limit| now.saturating_sub(last) > limit)
            })
            .map(|(&p, _)| p)
            .collect();
        for p in expired {
            self.consumers.remove(&p);
            self.record.heartbeat_timeouts.push((now, p));
            if self.state != State::Fault {
                self.enter_fault(0x8130, out);
            }
        }
        self.events(out);
    }

    fn on_sdo(&mut self, req: &[u8], out: &mut Vec<CanFrame>) -> Option<[u8; 8]> {
        if req.len() != 8 {
            return None;
        }
        let index = u16::from_le_bytes([req[1], req[2]]);
        let sub = req[3];
        let abort = |code: u32| {
            let c = code.to_le_bytes();
            [0x80, req[1], req[2], sub, c[0], c[1], c[2], c[3]]
        };
        let ccs = req[0] >> 5;
        let (written, result) = match ccs {
            // Initiate upload.
            2 => (None, self.sdo_read(index, sub)),
            // Initiate download, expedited only.
            1 if req[0] & 0x02 != 0 => {
                let size = if req[0] & 0x01 != 0 {
                    Some(4 - ((req[0] >> 2) & 0x03))
                } else {
                    None
                };
                let value = u32::from_le_bytes([req[4], req[5], req[6], req[7]]);
                let value = match size {
                    Some(s) if s < 4 => value & ((1u32 << (8 * s)) - 1),
                    _ => value,
                };
                (Some(value), self.sdo_write(index, sub, value, size, out))
            }
            _ => (None, Err(ABORT_COMMAND)),
        };
        self.record.sdo.push(SdoRecord {
            at: self.now,
            index,
            sub,
            written,
            result,
        });
        Some(match (written, result) {
            (_, Err(code)) => abort(code),
            (Some(_), Ok(_)) => [0x60, req[1], req[2], sub, 0, 0, 0, 0],
            (None, Ok(v)) => {
                let size = self.od[&(index, sub)].size;
                let v = v.to_le_bytes();
                let cmd = 0x43 | ((4 - size) << 2);
                [cmd, req[1], req[2], sub, v[0], v[1], v[2], v[3]]
            }
        })
    }

    fn lookup(&self, index: u16, sub: u8) -> Result<Entry, u32> {
        match self.od.get(&(index, sub)) {
            Some(e) => Ok(*e),
            None if self.od.range((index, 0)..=(index, 255)).next().is_some() => {
                Err(ABORT_NO_SUBINDEX)
            }
            None => Err(ABORT_NO_OBJECT),
        }
    }

    fn sdo_read(&mut self, index: u16, sub: u8) -> Result<u32, u32> {
        self.lookup(index, sub).map(|e| e.value)
    }

    fn sdo_write(
        &mut self,
        index: u16,
        sub: u8,
        value: u32,
        size: Option<u8>,
        out: &mut Vec<CanFrame>,
    ) -> Result<u32, u32> {
        let e = self.lookup(index, sub)?;
        if e.access == Access::Ro {
            return Err(ABORT_READ_ONLY);
        }
        if size.is_some_and(|s| s != e.size) {
            return Err(ABORT_LENGTH);
        }
        let value = if e.size < 4 {
            value & ((1u32 << (8 * e.size)) - 1)
        } else {
            value
        };
        self.check_write(index, sub, value)?;
        self.write_local(index, sub, value, out);
        Ok(value)
    }

    /// CiA 301 / 402 rules for a value about to be written.
    fn check_write(&self, index: u16, sub: u8, value: u32) -> Result<(), u32> {
        match index {
            0x6060 => match value as u8 as i8 {
                0 | 1 | 8 => Ok(()),
                _ => Err(ABORT_VALUE),
            },
            0x1400..=0x1403 | 0x1800..=0x1803 => {
                let old = self.get(index, 1);
                let valid = old & 0x8000_0000 == 0;
                match sub {
                    1 => {
                        // The CAN-ID may only change while the PDO is not valid.
                        if valid && (value & 0x3FFF_FFFF) != (old & 0x3FFF_FFFF) {
                            return Err(ABORT_VALUE);
                        }
                        if value & 0x2000_0000 != 0 {
                            return Err(ABORT_VALUE); // no 29-bit frames
                        }
                        Ok(())
                    }
                    2 => match value {
                        0..=240 | 254 | 255 => Ok(()),
                        _ => Err(ABORT_VALUE),
                    },
                    _ => Ok(()),
                }
            }
            0x1600..=0x1603 | 0x1A00..=0x1A03 => {
                let comm = index - 0x200; // 0x16xx → 0x14xx, 0x1Axx → 0x18xx
                if self.get(comm, 1) & 0x8000_0000 == 0 {
                    return Err(ABORT_DEVICE_STATE);
                }
                if self.options.mapping_only_in_preop && self.nmt != Nmt::PreOperational {
                    return Err(ABORT_DEVICE_STATE);
                }
                if sub == 0 {
                    if value > 8 {
                        return Err(ABORT_VALUE);
                    }
                    let rx = index < 0x1A00;
                    let mut bits = 0;
                    for s in 1..=value as u8 {
                        let m = self.get(index, s);
                        let (oi, os, ob) = ((m >> 16) as u16, ((m >> 8) & 0xFF) as u8, m & 0xFF);
                        let obj = self.lookup(oi, os)?;
                        let writable = obj.access == Access::Rw;
                        if !obj.mappable || (rx && !writable) || ob != 8 * u32::from(obj.size) {
                            return Err(ABORT_NOT_MAPPABLE);
                        }
                        bits += ob;
                    }
                    if bits > 64 {
                        return Err(ABORT_PDO_LENGTH);
                    }
                    Ok(())
                } else if self.get(index, 0) != 0 {
                    Err(ABORT_INCOMPATIBLE)
                } else {
                    Ok(())
                }
            }
            _ => Ok(()),
        }
    }
}
