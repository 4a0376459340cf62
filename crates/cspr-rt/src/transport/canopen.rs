//! CANopen CiA 402 cyclic synchronous position over any [`CanBus`].
//!
//! Start-up (outside the loop, each step bounded by a timeout): NMT
//! pre-operational, mode of operation 8 (CSP) by SDO to every node, NMT
//! start, one SYNC to read every drive's position, then the 402 state
//! machine shutdown → switch on → enable operation through RPDO1 with the
//! target held at the actual position. Each tick: RPDO1 (controlword
//! "enable operation" + target position) to every node, then one SYNC; the
//! drives answer with TPDO1 (statusword + actual position). Every drive's
//! heartbeat is watched; a late heartbeat, an EMCY or a statusword fault is
//! reported as a fault bit and makes the supervisor stop.

use super::{Feedback, LinkError, Setpoint, StartError, Transport, fault};
use crate::protocol::cia402::{self, DriveState, control, nmt, object};
use crate::protocol::slcan::CanFrame;
use crate::sys;
use cspr_core::robot::MAX_CABLES;
use std::time::{Duration, Instant};

/// A CAN link: classic frames in and out, never blocking in `send`/`recv`.
pub trait CanBus: Send {
    fn name(&self) -> &'static str;
    /// Bring the bus up (outside the loop).
    fn open_bus(&mut self) -> Result<(), StartError>;
    /// Queue one frame.
    fn send(&mut self, f: &CanFrame) -> Result<(), LinkError>;
    /// Hand every frame that has arrived to `on`.
    fn recv(&mut self, on: &mut dyn FnMut(CanFrame)) -> Result<(), LinkError>;
    /// Close the bus (outside the loop).
    fn close_bus(&mut self) -> Result<(), StartError>;
}

/// Heartbeats later than this mark the drive as lost.
pub const HEARTBEAT_TIMEOUT: Duration = Duration::from_millis(350);
const STEP_TIMEOUT: Duration = Duration::from_millis(1000);

#[derive(Debug, Clone, Copy, Default)]
struct Node {
    statusword: u16,
    position: i32,
    tpdos: u64,
    last_heartbeat_ns: u64,
    heartbeats: u64,
    emcy: bool,
}

/// The CiA 402 master.
#[derive(Debug)]
pub struct CanOpenTransport<B: CanBus> {
    bus: B,
    n: usize,
    nodes: [Node; MAX_CABLES],
    /// Sequence numbers of the SYNCs sent, by SYNC count (ring).
    sync_seq: Box<[u32; 1024]>,
    syncs: u64,
    /// TPDO counts at the first loop SYNC.
    tpdo_base: [u64; MAX_CABLES],
}

impl<B: CanBus> CanOpenTransport<B> {
    /// Drives on node IDs `1..=n` (node = cable number).
    pub fn new(bus: B, n: usize) -> Self {
        CanOpenTransport {
            bus,
            n,
            nodes: [Node::default(); MAX_CABLES],
            sync_seq: Box::new([0; 1024]),
            syncs: 0,
            tpdo_base: [0; MAX_CABLES],
        }
    }

    fn take_in(&mut self) -> Result<Option<(u8, u16)>, LinkError> {
        let n = self.n;
        let nodes = &mut self.nodes;
        let mut sdo = None;
        let now = sys::monotonic_ns();
        self.bus.recv(&mut |f: CanFrame| {
            if let Some((id, sw, pos)) = cia402::parse_tpdo1(&f) {
                if let Some(node) = nodes[..n].get_mut(id as usize - 1) {
                    node.statusword = sw;
                    node.position = pos;
                    node.tpdos += 1;
                }
            } else if let Some((id, _state)) = cia402::parse_heartbeat(&f) {
                if let Some(node) = nodes[..n].get_mut(id as usize - 1) {
                    node.last_heartbeat_ns = now;
                    node.heartbeats += 1;
                }
            } else if let Some((id, _code)) = cia402::parse_emcy(&f) {
                if let Some(node) = nodes[..n].get_mut(id as usize - 1) {
                    node.emcy = true;
                }
            } else if let Some((id, r)) = cia402::sdo_reply(&f) {
                sdo = Some((id, r.map(|_| 0).unwrap_or(1)));
            }
        })?;
        Ok(sdo)
    }

    fn wait<T>(
        &mut self,
        what: &str,
        mut done: impl FnMut(&mut Self, Option<(u8, u16)>) -> Option<T>,
    ) -> Result<T, StartError> {
        let end = Instant::now() + STEP_TIMEOUT;
        loop {
            let sdo = self
                .take_in()
                .map_err(|e| StartError(format!("{what}: {e}")))?;
            if let Some(t) = done(self, sdo) {
                return Ok(t);
            }
            if Instant::now() > end {
                return Err(StartError(format!(
                    "{what}: no answer within {} ms",
                    STEP_TIMEOUT.as_millis()
                )));
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    fn send_start(&mut self, f: &CanFrame, what: &str) -> Result<(), StartError> {
        self.bus
            .send(f)
            .map_err(|e| StartError(format!("{what}: {e}")))
    }

    /// One SYNC and all TPDO1 replies; returns when every node answered.
    fn sync_and_collect(&mut self, what: &str) -> Result<(), StartError> {
        let before: Vec<u64> = self.nodes[..self.n].iter().map(|n| n.tpdos).collect();
        self.send_start(&cia402::sync_frame(), what)?;
        self.wait(what, |s, _| {
            s.nodes[..s.n]
                .iter()
                .zip(&before)
                .all(|(n, b)| n.tpdos > *b)
                .then_some(())
        })
    }
}

impl<B: CanBus> Transport for CanOpenTransport<B> {
    fn name(&self) -> &'static str {
        self.bus.name()
    }

    fn start(&mut self) -> Result<Option<[i32; MAX_CABLES]>, StartError> {
        self.bus.open_bus()?;
        self.send_start(
            &cia402::nmt_frame(nmt::PRE_OPERATIONAL, 0),
            "NMT pre-operational",
        )?;
        for node in 1..=self.n as u8 {
            let what = format!("setting node {node} to cyclic synchronous position (0x6060 = 8)");
            self.send_start(
                &cia402::sdo_download(node, object::MODES_OF_OPERATION, 0, &[object::MODE_CSP]),
                &what,
            )?;
            let r = self.wait(&what, |_, sdo| match sdo {
                Some((id, code)) if id == node => Some(code),
                _ => None,
            })?;
            if r != 0 {
                return Err(StartError(format!(
                    "{what}: the drive aborted the SDO transfer"
                )));
            }
        }
        self.send_start(&cia402::nmt_frame(nmt::START, 0), "NMT start")?;
        self.sync_and_collect("reading drive positions (SYNC → TPDO1)")?;
        // Heartbeats must be coming from every drive.
        self.wait("waiting for every drive's heartbeat", |s, _| {
            s.nodes[..s.n]
                .iter()
                .all(|n| n.heartbeats > 0)
                .then_some(())
        })?;
        for (cw, want) in [
            (control::FAULT_RESET, None),
            (control::SHUTDOWN, Some(DriveState::ReadyToSwitchOn)),
            (control::SWITCH_ON, Some(DriveState::SwitchedOn)),
            (
                control::ENABLE_OPERATION,
                Some(DriveState::OperationEnabled),
            ),
        ] {
            for j in 0..self.n {
                let f = cia402::rpdo1(j as u8 + 1, cw, self.nodes[j].position);
                self.send_start(&f, "CiA 402 state machine")?;
            }
            let what = format!("CiA 402 state machine (controlword {cw:#06x})");
            self.sync_and_collect(&what)?;
            if let Some(want) = want {
                for j in 0..self.n {
                    let got = DriveState::from_statusword(self.nodes[j].statusword);
                    if got != want {
                        return Err(StartError(format!(
                            "{what}: node {} is in state {got:?}, expected {want:?}",
                            j + 1
                        )));
                    }
                }
            }
        }
        let mut p = [0; MAX_CABLES];
        for (j, pj) in p.iter_mut().enumerate().take(self.n) {
            *pj = self.nodes[j].position;
            self.tpdo_base[j] = self.nodes[j].tpdos;
        }
        Ok(Some(p))
    }

    #[inline]
    fn send(&mut self, sp: &Setpoint) -> Result<(), LinkError> {
        for j in 0..self.n {
            self.bus.send(&cia402::rpdo1(
                j as u8 + 1,
                control::ENABLE_OPERATION,
                sp.position[j],
            ))?;
        }
        self.bus.send(&cia402::sync_frame())?;
        self.sync_seq[(self.syncs % 1024) as usize] = sp.seq;
        self.syncs += 1;
        Ok(())
    }

    #[inline]
    fn poll(&mut self, fb: &mut Feedback) -> Result<(), LinkError> {
        self.take_in()?;
        let now = sys::monotonic_ns();
        let mut answered = u64::MAX;
        for j in 0..self.n {
            let node = &self.nodes[j];
            answered = answered.min(node.tpdos - self.tpdo_base[j]);
            fb.position[j] = node.position;
            let mut bits = 0;
            if node.statusword & cia402::STATUS_FAULT != 0 || node.emcy {
                bits |= fault::DRIVE;
            }
            if DriveState::from_statusword(node.statusword) != DriveState::OperationEnabled
                || now.saturating_sub(node.last_heartbeat_ns) > HEARTBEAT_TIMEOUT.as_nanos() as u64
            {
                bits |= fault::NOT_READY;
            }
            fb.faults[j] = bits;
        }
        if answered > 0 && answered <= self.syncs {
            let seq = self.sync_seq[((answered - 1) % 1024) as usize];
            if seq > fb.ack_seq {
                fb.ack_seq = seq;
                fb.replies += 1;
            }
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<(), StartError> {
        // The drives stay enabled, holding the last (rest) position.
        self.bus.close_bus()
    }
}
