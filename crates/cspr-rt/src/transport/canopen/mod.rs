//! CANopen CiA 402 cyclic synchronous position over any [`CanBus`]: the
//! master. [`startup`] configures every drive by SDO and brings it to
//! *Operation enabled* (outside the loop, every wait bounded); [`config`]
//! is the network's description (`--canopen FILE`) and the bus budget.
//!
//! Each tick: the RPDO (controlword "enable operation" + target position)
//! to every node, then one SYNC; every drive answers with its TPDO
//! (statusword + position actual value). Every drive's heartbeat is
//! watched; a heartbeat older than the consumer time or not
//! *operational*, an EMCY, a statusword fault or a state other than
//! *Operation enabled* is reported as a fault bit, and the supervisor
//! stops the robot by its stop trajectory. `docs/canopen.md` has the whole
//! picture.

pub mod config;
pub mod startup;

use super::{Feedback, LinkError, Setpoint, StartError, Transport, fault};
use crate::protocol::cia402::{self, DriveState, SdoReply, control, heartbeat};
use crate::protocol::slcan::CanFrame;
use crate::sys;
pub use config::{CanOpenConfig, DriveConfig};
use cspr_core::robot::MAX_CABLES;

/// A CAN link: classic frames in and out, never blocking in `send`/`recv`.
pub trait CanBus: Send {
    fn name(&self) -> &'static str;
    /// Bring the bus up at `bit_rate` [bit/s] (outside the loop).
    fn open_bus(&mut self, bit_rate: u32) -> Result<(), StartError>;
    /// Queue one frame.
    fn send(&mut self, f: &CanFrame) -> Result<(), LinkError>;
    /// Hand every frame that has arrived to `on`.
    fn recv(&mut self, on: &mut dyn FnMut(CanFrame)) -> Result<(), LinkError>;
    /// Close the bus (outside the loop; also on every start-up error).
    fn close_bus(&mut self) -> Result<(), StartError>;
}

/// What the master knows of one drive.
#[derive(Debug, Clone, Copy, Default)]
struct Node {
    /// Node id and the COB-IDs of its cyclic PDOs.
    id: u8,
    rpdo_id: u16,
    tpdo_id: u16,
    statusword: u16,
    position: i32,
    tpdos: u64,
    last_heartbeat_ns: u64,
    heartbeat_state: u8,
    heartbeats: u64,
    /// Last EMCY error code (an EMCY with code 0 is the error reset).
    emcy: Option<u16>,
}

/// The CiA 402 master.
#[derive(Debug)]
pub struct CanOpenTransport<B: CanBus> {
    bus: B,
    cfg: CanOpenConfig,
    /// The loop period [s] (SYNC period, 0x60C2).
    period_s: f64,
    n: usize,
    nodes: [Node; MAX_CABLES],
    /// The last SDO answer: (cable index, reply).
    sdo: Option<(usize, SdoReply)>,
    /// Sequence numbers of the SYNCs sent, by SYNC count (ring).
    sync_seq: Box<[u32; 1024]>,
    syncs: u64,
    /// TPDO counts at the first loop SYNC.
    tpdo_base: [u64; MAX_CABLES],
}

impl<B: CanBus> CanOpenTransport<B> {
    /// The drives of `cfg` (one per cable), synchronised at `rate_hz`.
    pub fn new(bus: B, cfg: CanOpenConfig, rate_hz: f64) -> Self {
        let n = cfg.drives.len().min(MAX_CABLES);
        let mut nodes = [Node::default(); MAX_CABLES];
        for (node, d) in nodes.iter_mut().zip(&cfg.drives) {
            node.id = d.node;
            node.rpdo_id = cia402::cob::rpdo(d.rpdo, d.node);
            node.tpdo_id = cia402::cob::tpdo(d.tpdo, d.node);
        }
        CanOpenTransport {
            bus,
            cfg,
            period_s: 1.0 / rate_hz,
            n,
            nodes,
            sdo: None,
            sync_seq: Box::new([0; 1024]),
            syncs: 0,
            tpdo_base: [0; MAX_CABLES],
        }
    }

    /// Take in every frame that has arrived (tick path: no allocation).
    fn take_in(&mut self) -> Result<(), LinkError> {
        let nodes = &mut self.nodes[..self.n];
        let sdo = &mut self.sdo;
        let now = sys::monotonic_ns();
        self.bus.recv(&mut |f: CanFrame| {
            for (j, node) in nodes.iter_mut().enumerate() {
                let id = u16::from(node.id);
                if f.id == node.tpdo_id {
                    if let Some((sw, pos)) = cia402::parse_tpdo(&f) {
                        node.statusword = sw;
                        node.position = pos;
                        node.tpdos += 1;
                    }
                } else if f.id == cia402::cob::HEARTBEAT + id {
                    if let Some((_, state)) = cia402::parse_heartbeat(&f) {
                        node.last_heartbeat_ns = now;
                        node.heartbeat_state = state;
                        node.heartbeats += 1;
                    }
                } else if f.id == cia402::cob::EMCY + id {
                    if let Some((_, code)) = cia402::parse_emcy(&f) {
                        node.emcy = (code != 0).then_some(code);
                    }
                } else if f.id == cia402::cob::SDO_TX + id
                    && let Some((_, r)) = cia402::sdo_reply(&f)
                {
                    *sdo = Some((j, r));
                } else {
                    continue;
                }
                break;
            }
        })
    }
}

impl<B: CanBus> Transport for CanOpenTransport<B> {
    fn name(&self) -> &'static str {
        self.bus.name()
    }

    /// [`startup`]; on any error the bus is closed before returning it.
    fn start(&mut self) -> Result<Option<[i32; MAX_CABLES]>, StartError> {
        match self.bring_up() {
            Ok(p) => Ok(Some(p)),
            Err(e) => {
                let _ = self.bus.close_bus();
                Err(e)
            }
        }
    }

    #[inline]
    fn send(&mut self, sp: &Setpoint) -> Result<(), LinkError> {
        for j in 0..self.n {
            self.bus.send(&cia402::rpdo(
                self.nodes[j].rpdo_id,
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
        let timeout_ns = u64::from(self.cfg.heartbeat_timeout_ms) * 1_000_000;
        let mut answered = u64::MAX;
        for j in 0..self.n {
            let node = &self.nodes[j];
            answered = answered.min(node.tpdos - self.tpdo_base[j]);
            fb.position[j] = node.position;
            let mut bits = 0;
            if node.statusword & cia402::STATUS_FAULT != 0 || node.emcy.is_some() {
                bits |= fault::DRIVE;
            }
            if DriveState::from_statusword(node.statusword) != DriveState::OperationEnabled
                || node.heartbeat_state != heartbeat::OPERATIONAL
                || now.saturating_sub(node.last_heartbeat_ns) > timeout_ns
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
