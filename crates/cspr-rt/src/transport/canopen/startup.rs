//! Start-up of the CiA 402 master, outside the loop; every wait is bounded
//! by a timeout of the [`CanOpenConfig`](super::CanOpenConfig) and every failure is a
//! [`StartError`] naming the node, the cable, the object and what to do:
//!
//! 1. the bus budget of one tick at the loop rate (before touching the bus);
//! 2. the bus opened at the configured bit rate; NMT pre-operational to each node;
//! 3. per node, by expedited SDO (CiA 301): device type 0x1000 (a CiA 402
//!    drive answers); its cyclic TPDO and RPDO configured as CiA 301
//!    §7.5.2.35–36 prescribes — COB-ID invalid (bit 31), transmission type
//!    1 (synchronous, every SYNC), mapping count 0, the two entries,
//!    mapping count 2, COB-ID valid — unless the drive already has exactly
//!    that mapping; the other TPDOs disabled; producer heartbeat 0x1017;
//!    modes of operation 0x6060 = 8 (CSP) and its display 0x6061 read
//!    back until it says 8; interpolation time period 0x60C2 from the
//!    loop rate; following error window 0x6065/0x6066 when configured;
//! 4. NMT start to each node, then SYNCs at the loop period until every
//!    drive's heartbeat says *operational* and its TPDO has come;
//! 5. the CiA 402 state machine, SYNC by SYNC with fresh statuswords:
//!    fault reset (edge of bit 7) from *Fault*, disable voltage from
//!    *Quick stop active*, shutdown → switch on → enable operation, the
//!    target held at the actual position so nothing moves; each
//!    transition must come within `state_timeout_ms`.

use super::{CanBus, CanOpenTransport};
use crate::protocol::cia402::{
    self, DriveState, SdoReply, abort_meaning, cob, control, heartbeat, nmt, object,
};
use crate::protocol::slcan::CanFrame;
use crate::transport::StartError;
use cspr_core::robot::MAX_CABLES;
use std::time::{Duration, Instant};

/// Fault resets tried per drive before giving up.
const MAX_FAULT_RESETS: u32 = 3;

/// What the master maps, per PDO direction.
#[derive(Debug, Clone, Copy)]
struct PdoPlan {
    kind: &'static str,
    comm: u16,
    map: u16,
    entries: [u32; 2],
}

const TPDO: PdoPlan = PdoPlan {
    kind: "TPDO",
    comm: object::TPDO_COMM,
    map: object::TPDO_MAP,
    entries: object::TPDO_ENTRIES,
};
const RPDO: PdoPlan = PdoPlan {
    kind: "RPDO",
    comm: object::RPDO_COMM,
    map: object::RPDO_MAP,
    entries: object::RPDO_ENTRIES,
};

fn state_name(s: DriveState) -> &'static str {
    match s {
        DriveState::NotReady => "Not ready to switch on",
        DriveState::SwitchOnDisabled => "Switch on disabled",
        DriveState::ReadyToSwitchOn => "Ready to switch on",
        DriveState::SwitchedOn => "Switched on",
        DriveState::OperationEnabled => "Operation enabled",
        DriveState::QuickStopActive => "Quick stop active",
        DriveState::FaultReactionActive => "Fault reaction active",
        DriveState::Fault => "Fault",
    }
}

fn command_name(cw: u16) -> &'static str {
    match cw {
        control::SHUTDOWN => "shutdown",
        control::SWITCH_ON => "switch on",
        control::ENABLE_OPERATION => "enable operation",
        control::FAULT_RESET => "fault reset",
        _ => "disable voltage",
    }
}

/// The controlword that moves a drive in `state` one step toward
/// *Operation enabled* (`last`: the previous one, for the fault-reset edge).
fn next_controlword(state: DriveState, last: u16) -> u16 {
    match state {
        DriveState::Fault if last & control::FAULT_RESET == 0 => control::FAULT_RESET,
        DriveState::Fault
        | DriveState::FaultReactionActive
        | DriveState::NotReady
        | DriveState::QuickStopActive => control::DISABLE_VOLTAGE,
        DriveState::SwitchOnDisabled => control::SHUTDOWN,
        DriveState::ReadyToSwitchOn => control::SWITCH_ON,
        DriveState::SwitchedOn | DriveState::OperationEnabled => control::ENABLE_OPERATION,
    }
}

impl<B: CanBus> CanOpenTransport<B> {
    fn who(&self, j: usize) -> String {
        format!("node {} (cable {})", self.nodes[j].id, j + 1)
    }

    fn send_frame(&mut self, f: &CanFrame, what: &str) -> Result<(), StartError> {
        self.bus
            .send(f)
            .map_err(|e| StartError(format!("{what}: {e}")))
    }

    fn take_in_start(&mut self, what: &str) -> Result<(), StartError> {
        self.take_in()
            .map_err(|e| StartError(format!("{what}: {e}")))
    }

    /// One SDO request to cable `j` and its answer (bounded by `sdo_timeout_ms`).
    fn sdo(&mut self, j: usize, req: &CanFrame, what: &str) -> Result<SdoReply, StartError> {
        let index = u16::from_le_bytes([req.data[1], req.data[2]]);
        let sub = req.data[3];
        self.sdo = None;
        self.send_frame(req, what)?;
        let end = Instant::now() + self.cfg.sdo_timeout();
        loop {
            self.take_in_start(what)?;
            if let Some((k, r)) = self.sdo.take()
                && k == j
                && r.object() == (index, sub)
            {
                return Ok(r);
            }
            if Instant::now() > end {
                return Err(StartError(format!(
                    "{what}: no SDO answer within {} ms (is the drive powered, on node {}, at {} kbit/s?)",
                    self.cfg.sdo_timeout_ms,
                    self.nodes[j].id,
                    self.cfg.bit_rate / 1000
                )));
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }

    fn aborted(what: &str, code: u32) -> StartError {
        StartError(format!(
            "{what}: the drive aborted the SDO transfer with {code:#010X} ({})",
            abort_meaning(code)
        ))
    }

    /// Expedited download of `value` (`len` bytes) to `index:sub` of cable `j`.
    fn write(
        &mut self,
        j: usize,
        index: u16,
        sub: u8,
        value: u32,
        len: u8,
    ) -> Result<(), StartError> {
        let what = format!(
            "{}: writing {index:#06X}:{sub:02X} ({}) = {value:#X}",
            self.who(j),
            object::name(index, sub)
        );
        let req = cia402::sdo_download(self.nodes[j].id, index, sub, value, len);
        match self.sdo(j, &req, &what)? {
            SdoReply::Downloaded { .. } => Ok(()),
            SdoReply::Aborted { code, .. } => Err(Self::aborted(&what, code)),
            r => Err(StartError(format!("{what}: unexpected SDO answer {r:?}"))),
        }
    }

    /// Expedited upload of `index:sub` of cable `j`; `Ok(None)` when the
    /// object or sub-index does not exist.
    fn read_opt(&mut self, j: usize, index: u16, sub: u8) -> Result<Option<u32>, StartError> {
        let what = format!(
            "{}: reading {index:#06X}:{sub:02X} ({})",
            self.who(j),
            object::name(index, sub)
        );
        let req = cia402::sdo_upload(self.nodes[j].id, index, sub);
        match self.sdo(j, &req, &what)? {
            SdoReply::Uploaded { value, .. } => Ok(Some(value)),
            SdoReply::Aborted {
                code: 0x0602_0000 | 0x0609_0011,
                ..
            } => Ok(None),
            SdoReply::Aborted { code, .. } => Err(Self::aborted(&what, code)),
            SdoReply::Unsupported { command, .. } => Err(StartError(format!(
                "{what}: the drive answered with SDO command {command:#04X} (not an expedited upload; \
                 cspr reads only objects of up to 4 bytes)"
            ))),
            r => Err(StartError(format!("{what}: unexpected SDO answer {r:?}"))),
        }
    }

    fn read(&mut self, j: usize, index: u16, sub: u8) -> Result<u32, StartError> {
        self.read_opt(j, index, sub)?.ok_or_else(|| {
            StartError(format!(
                "{}: {index:#06X}:{sub:02X} ({}) does not exist on the drive",
                self.who(j),
                object::name(index, sub)
            ))
        })
    }

    /// Configure PDO `pdo` of cable `j` to carry `plan.entries` on `cob_id`,
    /// synchronously (CiA 301: invalid, transmission type, map, valid).
    fn configure_pdo(
        &mut self,
        j: usize,
        plan: PdoPlan,
        pdo: u8,
        cob_id: u16,
    ) -> Result<(), StartError> {
        let comm = plan.comm + u16::from(pdo - 1);
        let map = plan.map + u16::from(pdo - 1);
        let current = self.read_opt(j, comm, object::SUB_COB_ID)?.ok_or_else(|| {
            StartError(format!(
                "{}: the drive has no {}{pdo} ({comm:#06X} does not exist); choose another `{}` in --canopen",
                self.who(j),
                plan.kind,
                plan.kind.to_lowercase()
            ))
        })?;
        let mapped = self.read(j, map, 0)?;
        let mut same = mapped == plan.entries.len() as u32;
        for (k, &e) in plan.entries.iter().enumerate() {
            if same {
                same = self.read(j, map, k as u8 + 1)? == e;
            }
        }
        self.write(j, comm, object::SUB_COB_ID, current | cob::INVALID, 4)?;
        self.write(
            j,
            comm,
            object::SUB_TRANSMISSION_TYPE,
            u32::from(object::SYNC_EVERY),
            1,
        )?;
        if !same {
            self.write(j, map, 0, 0, 1)?;
            for (k, &e) in plan.entries.iter().enumerate() {
                self.write(j, map, k as u8 + 1, e, 4)?;
            }
            self.write(j, map, 0, plan.entries.len() as u32, 1)?;
        }
        self.write(
            j,
            comm,
            object::SUB_COB_ID,
            (current & cob::NO_RTR) | u32::from(cob_id),
            4,
        )
    }

    /// Configure cable `j`'s drive (step 3 of the module doc).
    fn configure(&mut self, j: usize) -> Result<(), StartError> {
        let d = self.cfg.drives[j];
        let device = self.read(j, object::DEVICE_TYPE, 0)?;
        if device & 0xFFFF != object::PROFILE_402 {
            return Err(StartError(format!(
                "{}: device type 0x1000 is {device:#010X}, not a CiA 402 drive (profile {}); check the node id",
                self.who(j),
                device & 0xFFFF
            )));
        }
        let (tpdo_id, rpdo_id) = (self.nodes[j].tpdo_id, self.nodes[j].rpdo_id);
        self.configure_pdo(j, TPDO, d.tpdo, tpdo_id)?;
        for other in (1..=4).filter(|&p| p != d.tpdo) {
            let comm = object::TPDO_COMM + u16::from(other - 1);
            if let Some(c) = self.read_opt(j, comm, object::SUB_COB_ID)?
                && c & cob::INVALID == 0
            {
                self.write(j, comm, object::SUB_COB_ID, c | cob::INVALID, 4)?;
            }
        }
        self.configure_pdo(j, RPDO, d.rpdo, rpdo_id)?;
        self.write(
            j,
            object::HEARTBEAT_PRODUCER,
            0,
            u32::from(self.cfg.heartbeat_ms),
            2,
        )?;
        self.write(
            j,
            object::MODES_OF_OPERATION,
            0,
            u32::from(object::MODE_CSP),
            1,
        )?;
        let end = Instant::now() + self.cfg.state_timeout();
        loop {
            let mode = self.read(j, object::MODES_OF_OPERATION_DISPLAY, 0)? as u8 as i8;
            if mode == object::MODE_CSP as i8 {
                break;
            }
            if Instant::now() > end {
                return Err(StartError(format!(
                    "{}: modes of operation display 0x6061 is {mode}, not 8 (cyclic synchronous position), \
                     {} ms after writing 0x6060 = 8; does the drive support CSP?",
                    self.who(j),
                    self.cfg.state_timeout_ms
                )));
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        if self.cfg.interpolation_period {
            let (value, index) = cia402::interpolation_period(self.period_s).ok_or_else(|| {
                StartError(format!(
                    "the loop period {:.6} ms is not value·10^index s with value 1…255 (0x60C2); \
                     choose a rate such as 200, 250, 400, 500 or 1000 Hz",
                    self.period_s * 1e3
                ))
            })?;
            self.write(j, object::INTERPOLATION_PERIOD, 1, u32::from(value), 1)?;
            self.write(
                j,
                object::INTERPOLATION_PERIOD,
                2,
                u32::from(index as u8),
                1,
            )?;
        }
        if let Some(w) = d.following_error_window {
            self.write(j, object::FOLLOWING_ERROR_WINDOW, 0, w, 4)?;
        }
        if let Some(t) = d.following_error_timeout_ms {
            self.write(j, object::FOLLOWING_ERROR_TIMEOUT, 0, u32::from(t), 2)?;
        }
        Ok(())
    }

    fn pause(&self) {
        std::thread::sleep(Duration::from_secs_f64(self.period_s.clamp(0.001, 0.05)));
    }

    /// Step 4: NMT start, then SYNCs until every drive is operational and
    /// has sent its TPDO.
    fn start_nodes(&mut self) -> Result<(), StartError> {
        let before: [u64; MAX_CABLES] = std::array::from_fn(|j| self.nodes[j].tpdos);
        let beats: [u64; MAX_CABLES] = std::array::from_fn(|j| self.nodes[j].heartbeats);
        for j in 0..self.n {
            let f = cia402::nmt_frame(nmt::START, self.nodes[j].id);
            self.send_frame(&f, "NMT start")?;
        }
        let what = "waiting for the drives to become operational (NMT start, SYNC → TPDO)";
        let end = Instant::now() + self.cfg.boot_timeout();
        loop {
            self.send_frame(&cia402::sync_frame(), what)?;
            self.pause();
            self.take_in_start(what)?;
            let missing: Vec<String> = (0..self.n)
                .filter_map(|j| {
                    let node = &self.nodes[j];
                    let operational = node.heartbeats > beats[j]
                        && node.heartbeat_state == heartbeat::OPERATIONAL;
                    let tpdo = node.tpdos > before[j];
                    match (operational, tpdo) {
                        (true, true) => None,
                        (false, true) => Some(format!(
                            "{}: no operational heartbeat (last state {:#04X}, {} heartbeats)",
                            self.who(j),
                            node.heartbeat_state,
                            node.heartbeats - beats[j]
                        )),
                        (true, false) => Some(format!(
                            "{}: no TPDO{} on {:#05X} after SYNC",
                            self.who(j),
                            self.cfg.drives[j].tpdo,
                            node.tpdo_id
                        )),
                        (false, false) => {
                            Some(format!("{}: neither heartbeat nor TPDO", self.who(j)))
                        }
                    }
                })
                .collect();
            if missing.is_empty() {
                return Ok(());
            }
            if Instant::now() > end {
                return Err(StartError(format!(
                    "{what}: not within {} ms: {}",
                    self.cfg.boot_timeout_ms,
                    missing.join("; ")
                )));
            }
        }
    }

    /// Step 5: the CiA 402 state machine, every drive at once, one SYNC per step.
    fn enable(&mut self) -> Result<(), StartError> {
        let what = "CiA 402 state machine";
        let mut last = [control::DISABLE_VOLTAGE; MAX_CABLES];
        let mut state = [DriveState::NotReady; MAX_CABLES];
        let mut since = [Instant::now(); MAX_CABLES];
        let mut resets = [0u32; MAX_CABLES];
        for j in 0..self.n {
            state[j] = DriveState::from_statusword(self.nodes[j].statusword);
        }
        loop {
            let seen: [u64; MAX_CABLES] = std::array::from_fn(|j| self.nodes[j].tpdos);
            for j in 0..self.n {
                let cw = next_controlword(state[j], last[j]);
                if cw == control::FAULT_RESET && last[j] != cw {
                    resets[j] += 1;
                    if resets[j] > MAX_FAULT_RESETS {
                        return Err(StartError(format!(
                            "{what}: {} stays in Fault after {MAX_FAULT_RESETS} fault resets (last EMCY {}); \
                             clear the drive's fault and try again",
                            self.who(j),
                            self.nodes[j]
                                .emcy
                                .map_or("none".into(), |c| format!("{c:#06X}"))
                        )));
                    }
                }
                last[j] = cw;
                let f = cia402::rpdo(self.nodes[j].rpdo_id, cw, self.nodes[j].position);
                self.send_frame(&f, what)?;
            }
            self.send_frame(&cia402::sync_frame(), what)?;
            self.pause();
            self.take_in_start(what)?;
            let now = Instant::now();
            let mut all = true;
            for j in 0..self.n {
                if self.nodes[j].tpdos == seen[j] {
                    // No fresh statusword yet: judge it on the next SYNC.
                    all = false;
                    continue;
                }
                let s = DriveState::from_statusword(self.nodes[j].statusword);
                if s != state[j] {
                    state[j] = s;
                    since[j] = now;
                }
                if s == DriveState::OperationEnabled {
                    // A fault reset that cleared an EMCY: the drive is fine now.
                    self.nodes[j].emcy = None;
                    continue;
                }
                all = false;
                if now - since[j] > self.cfg.state_timeout() {
                    let want = match s {
                        DriveState::SwitchOnDisabled => "Ready to switch on",
                        DriveState::ReadyToSwitchOn => "Switched on",
                        DriveState::SwitchedOn => "Operation enabled",
                        _ => "Switch on disabled",
                    };
                    return Err(StartError(format!(
                        "{what}: {} still in {} {} ms after controlword {:#06X} ({}), expected {want} \
                         (statusword {:#06X})",
                        self.who(j),
                        state_name(s),
                        self.cfg.state_timeout_ms,
                        last[j],
                        command_name(last[j]),
                        self.nodes[j].statusword
                    )));
                }
            }
            if all {
                return Ok(());
            }
        }
    }

    /// The whole start-up (module doc); returns every drive's position.
    pub(super) fn bring_up(&mut self) -> Result<[i32; MAX_CABLES], StartError> {
        self.cfg
            .check_budget(1.0 / self.period_s)
            .map_err(StartError)?;
        if self.cfg.interpolation_period && cia402::interpolation_period(self.period_s).is_none() {
            return Err(StartError(format!(
                "the loop period {:.6} ms cannot be written to 0x60C2 (value·10^index s, value 1…255); \
                 choose a rate such as 200, 250, 400, 500 or 1000 Hz, or set `interpolation_period: false` in --canopen",
                self.period_s * 1e3
            )));
        }
        self.bus.open_bus(self.cfg.bit_rate)?;
        for j in 0..self.n {
            let f = cia402::nmt_frame(nmt::PRE_OPERATIONAL, self.nodes[j].id);
            self.send_frame(&f, "NMT pre-operational")?;
        }
        for j in 0..self.n {
            self.configure(j)?;
        }
        self.start_nodes()?;
        self.enable()?;
        let mut p = [0; MAX_CABLES];
        for (j, pj) in p.iter_mut().enumerate().take(self.n) {
            *pj = self.nodes[j].position;
            self.tpdo_base[j] = self.nodes[j].tpdos;
        }
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drive::Drive;
    use crate::emulator::Network;
    use crate::transport::LinkError;
    use crate::transport::canopen::CanOpenConfig;

    /// The emulator's drives on an in-memory bus (no time: a heartbeat per
    /// SYNC), answering `abort` with that abort code.
    struct FakeBus {
        net: Network,
        drives: Vec<Drive>,
        inbox: Vec<CanFrame>,
        abort: Option<(u16, u8, u32)>,
        closed: bool,
    }

    impl FakeBus {
        fn new(n: usize, abort: Option<(u16, u8, u32)>) -> FakeBus {
            let drives = vec![Drive::new(500, f64::INFINITY, f64::INFINITY); n];
            let mut net = Network::new(&drives, 2);
            let mut inbox = Vec::new();
            net.boot(&mut inbox);
            FakeBus {
                net,
                drives,
                inbox,
                abort,
                closed: false,
            }
        }
    }

    impl CanBus for FakeBus {
        fn name(&self) -> &'static str {
            "fake"
        }
        fn open_bus(&mut self, _bit_rate: u32) -> Result<(), StartError> {
            Ok(())
        }
        fn send(&mut self, f: &CanFrame) -> Result<(), LinkError> {
            if let (Some((index, sub, code)), Some((node, _))) =
                (self.abort, cia402::sdo_request(f))
                && u16::from_le_bytes([f.data[1], f.data[2]]) == index
                && f.data[3] == sub
            {
                self.inbox.push(cia402::sdo_abort(node, index, sub, code));
                return Ok(());
            }
            if self.net.on_frame(f, &self.drives, &mut self.inbox) {
                self.net.sync_step(&mut self.drives, 0.004);
                self.net.sync_reply(&mut self.drives, &mut self.inbox);
                for d in self.net.nodes.iter().filter(|d| d.heartbeat_ms > 0) {
                    self.inbox.push(cia402::heartbeat_frame(d.node, d.nmt));
                }
            }
            Ok(())
        }
        fn recv(&mut self, on: &mut dyn FnMut(CanFrame)) -> Result<(), LinkError> {
            for f in self.inbox.drain(..) {
                on(f);
            }
            Ok(())
        }
        fn close_bus(&mut self) -> Result<(), StartError> {
            self.closed = true;
            Ok(())
        }
    }

    fn master(bus: FakeBus) -> CanOpenTransport<FakeBus> {
        let n = bus.drives.len();
        CanOpenTransport::new(bus, CanOpenConfig::defaults(n), 250.0)
    }

    #[test]
    fn factory_emulator_drives_come_up() {
        let mut m = master(FakeBus::new(3, None));
        let p = m.bring_up().unwrap();
        assert_eq!(&p[..3], &[500; 3]);
        assert!(
            m.bus
                .net
                .nodes
                .iter()
                .all(|d| d.state == DriveState::OperationEnabled)
        );
    }

    /// An SDO abort names the node, the cable, the object, the value and
    /// the abort code with its CiA 301 meaning; the bus is closed.
    #[test]
    fn an_sdo_abort_names_the_object_and_the_code() {
        use crate::transport::Transport;
        let mut m = master(FakeBus::new(3, Some((0x1017, 0, 0x0601_0002))));
        let e = m.start().unwrap_err().0;
        assert!(
            e.starts_with("node 1 (cable 1): writing 0x1017:00 (producer heartbeat time) = 0x64: ")
                && e.ends_with(
                    "aborted the SDO transfer with 0x06010002 (attempt to write a read only object)"
                ),
            "{e}"
        );
        assert!(m.bus.closed);
        let mut m = master(FakeBus::new(2, Some((0x6061, 0, 0x0602_0000))));
        let e = m.start().unwrap_err().0;
        assert!(
            e.contains("0x6061:00 (modes of operation display) does not exist"),
            "{e}"
        );
        let mut m = master(FakeBus::new(2, Some((0x1A02, 1, 0x0604_0041))));
        let e = m.start().unwrap_err().0;
        assert!(
            e.contains("reading 0x1A02:01 (TPDO3 mapping, entry 1)")
                && e.contains("0x06040041 (object cannot be mapped to the PDO)"),
            "{e}"
        );
    }

    #[test]
    fn controlwords_lead_to_operation_enabled() {
        use DriveState::*;
        // From every state the device-side state machine reaches
        // Operation enabled within a few steps of `next_controlword`.
        for start in [
            NotReady,
            SwitchOnDisabled,
            ReadyToSwitchOn,
            SwitchedOn,
            QuickStopActive,
            Fault,
        ] {
            let mut s = if start == NotReady {
                SwitchOnDisabled
            } else {
                start
            };
            let mut last = control::DISABLE_VOLTAGE;
            let mut steps = 0;
            while s != OperationEnabled {
                let cw = next_controlword(s, last);
                s = s.after_control(cw);
                last = cw;
                steps += 1;
                assert!(steps < 6, "{start:?} stuck at {s:?}");
            }
        }
        // The fault reset is an edge: 0x80 then 0x00 then 0x80 again.
        assert_eq!(next_controlword(Fault, 0), control::FAULT_RESET);
        assert_eq!(next_controlword(Fault, control::FAULT_RESET), 0);
    }
}
