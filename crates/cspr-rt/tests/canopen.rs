//! The CiA 402 master (`CanOpenTransport` over `SlcanBus`) against the
//! independent drive peers of tests/peers (written from CiA 301/402 and the
//! LAWICEL manual, not from this crate), on pseudo-terminals:
//!
//! - drives from factory settings (heartbeat 0, predefined PDOs, TPDO
//!   transmission 254/255, several SYNCs per state change) are configured
//!   by SDO exactly as docs/canopen.md says and brought to *Operation
//!   enabled*; the loop's targets arrive one per SYNC; the adapter is closed;
//! - a drive that boots in *Fault* is reset (controlword bit 7 edge);
//! - a drive that faults mid-run is reported with its fault bit;
//! - a missing node is a start-up error naming the node and the fix, and
//!   the adapter is closed (`C\r`) on that way out too;
//! - a loop rate beyond the bus budget is refused before the bus is touched;
//! - `session::run` runs a plan to its end against factory-set drives.

mod peers;
mod support;

use cspr_core::robot::MAX_CABLES;
use cspr_rt::runner::{Outcome, RunConfig};
use cspr_rt::session::{self, RunArgs};
use cspr_rt::supervisor::StopOptions;
use cspr_rt::transport::canopen::{CanOpenConfig, CanOpenTransport};
use cspr_rt::transport::slcan::SlcanBus;
use cspr_rt::transport::{Feedback, Setpoint, Transport, TransportSpec, fault};
use peers::cia402::{AfterSyncs, DriveOptions, Factory, State};
use peers::pty::Peer;
use peers::slcan::{Bus, BusOptions};
use std::time::Duration;

const RATE: f64 = 250.0;

fn bus(n: u8, each: impl Fn(u8) -> DriveOptions) -> Peer<Bus> {
    peers::slcan::start(BusOptions::drives(n, each))
}

fn master(peer: &Peer<Bus>, n: usize) -> CanOpenTransport<SlcanBus> {
    let bus = SlcanBus::open(peer.path(), 115_200).unwrap();
    CanOpenTransport::new(bus, CanOpenConfig::defaults(n), RATE)
}

/// `count` loop ticks by hand (setpoints `at(k)`, one period apart), then
/// poll (at most 5 s: the machines are loaded) until `until` holds.
fn ticks(
    t: &mut dyn Transport,
    n: usize,
    count: u32,
    at: impl Fn(u32) -> i32,
    until: impl Fn(&Feedback) -> bool,
) -> Feedback {
    let mut fb = Feedback::new(n);
    for k in 1..=count {
        let mut sp = Setpoint::zero(n);
        sp.seq = k;
        sp.position[..n].fill(at(k));
        t.send(&sp).unwrap();
        std::thread::sleep(Duration::from_secs_f64(1.0 / RATE));
        t.poll(&mut fb).unwrap();
    }
    let end = std::time::Instant::now() + Duration::from_secs(5);
    while !until(&fb) && std::time::Instant::now() < end {
        std::thread::sleep(Duration::from_millis(2));
        t.poll(&mut fb).unwrap();
    }
    fb
}

#[test]
fn factory_drives_are_configured_enabled_and_follow() {
    let start = [1200, -40, 7];
    let mut peer = bus(3, |node| DriveOptions {
        node,
        initial_position: start[node as usize - 1],
        factory: Factory::Cia402 {
            tpdo_type: if node == 2 { 254 } else { 255 },
        },
        syncs_per_transition: 3,
        ..Default::default()
    });
    let cfg = CanOpenConfig::from_json(
        r#"{"following_error_window": 5000, "drives": [{"cable": 3, "following_error_timeout_ms": 20}]}"#,
        3,
    )
    .unwrap();
    let bus = SlcanBus::open(peer.path(), 115_200).unwrap();
    let mut m = CanOpenTransport::new(bus, cfg, RATE);
    let p = m.start().expect("start-up").expect("positions");
    assert_eq!(&p[..3], &start);
    {
        let st = peer.state();
        for node in 1..=3u8 {
            let d = st.drive(node);
            let n = u32::from(node);
            assert_eq!(d.state(), State::OperationEnabled, "node {node}");
            let obj = |i, s| d.object(i, s).unwrap();
            assert_eq!(obj(0x1017, 0), 100, "heartbeat producer");
            assert_eq!(obj(0x6060, 0), 8);
            assert_eq!(obj(0x6061, 0), 8);
            assert_eq!(obj(0x6065, 0), 5000, "following error window");
            assert_eq!(obj(0x6066, 0), if node == 3 { 20 } else { 0 });
            // 250 Hz: 4 × 10⁻³ s.
            assert_eq!((obj(0x60C2, 1), obj(0x60C2, 2) as u8 as i8), (4, -3));
            // TPDO3: valid (bit 30 kept as the drive had it), synchronous, statusword + position.
            assert_eq!(obj(0x1802, 1), 0x4000_0380 + n);
            assert_eq!(obj(0x1802, 2), 1);
            assert_eq!(obj(0x1A02, 0), 2);
            assert_eq!((obj(0x1A02, 1), obj(0x1A02, 2)), (0x6041_0010, 0x6064_0020));
            // RPDO3: valid, synchronous, controlword + target position.
            assert_eq!(obj(0x1402, 1), 0x400 + n);
            assert_eq!(obj(0x1402, 2), 1);
            assert_eq!((obj(0x1602, 1), obj(0x1602, 2)), (0x6040_0010, 0x607A_0020));
            // The other TPDOs no longer load the bus.
            for k in [0x1800, 0x1801, 0x1803] {
                assert_ne!(obj(k, 1) & 0x8000_0000, 0, "{k:#x} of node {node}");
            }
            // Every state change took several SYNCs: the master waited for them.
            let changes: Vec<State> = d.record.states.iter().map(|s| s.1).collect();
            assert_eq!(
                changes,
                [
                    State::SwitchOnDisabled,
                    State::ReadyToSwitchOn,
                    State::SwitchedOn,
                    State::OperationEnabled
                ],
                "node {node}"
            );
            assert!(d.record.heartbeat_timeouts.is_empty());
        }
    }
    // The loop: the targets arrive, one per SYNC, and the positions follow.
    let fb = ticks(
        &mut m,
        3,
        60,
        |k| 1200 + 10 * k as i32,
        |fb| fb.ack_seq == 60,
    );
    assert_eq!(fb.first_fault(), None);
    assert_eq!(fb.ack_seq, 60);
    // Half of the way per SYNC (the peer's lag): about 10 counts behind.
    assert!((fb.position[0] - 1790).abs() <= 10, "{:?}", fb.position);
    m.finish().unwrap();
    peer.stop();
    let st = peer.state();
    // What node 1 received on RPDO3, in order: the start-up's (target =
    // actual position), then every tick's.
    let received: Vec<i32> = st
        .drive(1)
        .record
        .rpdos
        .iter()
        .filter(|r| r.pdo == 3)
        .map(|r| i32::from_le_bytes([r.data[2], r.data[3], r.data[4], r.data[5]]))
        .collect();
    let sent: Vec<i32> = (1..=60).map(|k| 1200 + 10 * k).collect();
    assert_eq!(&received[received.len() - 60..], &sent[..]);
    assert!(received[..received.len() - 60].iter().all(|&t| t == 1200));
    assert_eq!(st.record.closed, 1, "the adapter is closed at the end");
}

#[test]
fn a_drive_that_boots_in_fault_is_reset() {
    let peer = bus(2, |node| DriveOptions {
        node,
        start_in_fault: node == 2,
        ..Default::default()
    });
    let mut m = master(&peer, 2);
    m.start().expect("start-up with a fault reset");
    let st = peer.state();
    let d = st.drive(2);
    assert_eq!(d.state(), State::OperationEnabled);
    let changes: Vec<State> = d.record.states.iter().map(|s| s.1).collect();
    assert_eq!(&changes[..2], &[State::Fault, State::SwitchOnDisabled]);
    drop(st);
    // Dropped without `finish`: `C\r` goes out (tested on a raw pty in
    // transport::slcan; the peer's pty may lose the last bytes at hang-up).
    drop(m);
}

#[test]
fn a_drive_fault_mid_run_is_reported() {
    let peer = bus(3, |node| DriveOptions {
        node,
        fault: (node == 2).then_some(AfterSyncs(20)),
        ..Default::default()
    });
    let mut m = master(&peer, 3);
    m.start().unwrap();
    let fb = ticks(&mut m, 3, 40, |_| 0, |fb| fb.first_fault().is_some());
    let (winch, bits) = fb.first_fault().expect("the fault is reported");
    assert_eq!(winch, 2);
    assert_ne!(bits & fault::DRIVE, 0, "{bits:#x}");
    assert_ne!(bits & fault::NOT_READY, 0, "{bits:#x}");
    assert_eq!(fb.faults[0] | fb.faults[2], 0);
}

#[test]
fn a_missing_node_is_a_clear_start_up_error_and_the_adapter_is_closed() {
    let mut peer = bus(2, |node| DriveOptions {
        node,
        ..Default::default()
    });
    // Three cables, but only nodes 1 and 2 on the bus.
    let mut m = master(&peer, 3);
    let e = m.start().unwrap_err().to_string();
    assert!(
        e.contains("node 3 (cable 3)") && e.contains("0x1000"),
        "{e}"
    );
    assert!(e.contains("no SDO answer") && e.contains("node 3"), "{e}");
    std::thread::sleep(Duration::from_millis(50));
    peer.stop();
    let st = peer.state();
    assert_eq!(st.record.closed, 1, "{:?}", st.record.commands);
    assert_eq!(st.record.commands.last().map(|c| c.1.as_str()), Some("C"));
}

#[test]
fn beyond_the_bus_budget_is_refused_before_the_bus_is_touched() {
    let mut peer = bus(8, |node| DriveOptions {
        node,
        ..Default::default()
    });
    let bus = SlcanBus::open(peer.path(), 115_200).unwrap();
    let mut m = CanOpenTransport::new(bus, CanOpenConfig::defaults(8), 500.0);
    let e = m.start().unwrap_err().to_string();
    assert!(e.contains("17 frames") && e.contains("--rate"), "{e}");
    std::thread::sleep(Duration::from_millis(20));
    peer.stop();
    assert!(peer.state().record.frames.is_empty());
}

/// The whole session: plan → prepare → start-up of factory drives at the
/// plan's start → the loop → completed.
#[test]
fn a_plan_runs_to_its_end_on_factory_drives() {
    let loaded = support::loaded(&support::circle_spec(0.3, 1.0, 3.0)).unwrap();
    let program = session::prepare(&loaded, &StopOptions::default()).unwrap();
    let n = program.n_cables();
    let counts: [i32; MAX_CABLES] = program.start_counts();
    let peer = bus(n as u8, |node| DriveOptions {
        node,
        initial_position: counts[node as usize - 1],
        follow_gain: 1.0,
        ..Default::default()
    });
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("plan.json");
    std::fs::write(
        &plan,
        serde_json::to_string(&loaded.doc.clone().sealed()).unwrap(),
    )
    .unwrap();
    // Loaded machines stall for half a second at times: not a lost drive here.
    let net = dir.path().join("net.json");
    std::fs::write(&net, r#"{"heartbeat_timeout_ms": 5000}"#).unwrap();
    let args = RunArgs {
        plan,
        transport: TransportSpec::Slcan {
            path: peer.path().into(),
            baud: 115_200,
        },
        spec: None,
        // Noisy shared machines: misses are counted, not acted on.
        config: RunConfig {
            rate_hz: RATE,
            max_misses: 64,
            miss_window_s: 1e-6,
            ack_timeout_s: 5.0,
            ..RunConfig::default()
        },
        log: None,
        assume_at_start: false,
        start_tolerance_m: 0.002,
        move_to_start: None,
        stops: StopOptions::default(),
        following_window_m: None,
        following_time_s: None,
        realtime: None,
        canopen: Some(net),
        quiet: true,
    };
    let report = session::run(&args).expect("runs");
    assert_eq!(report.outcome, Outcome::Completed, "{}", report.describe());
    // Rest confirmed from the drives' position actual values.
    assert_eq!(report.exit_code(), 0, "{}", report.describe());
    // Every tick was acknowledged by every drive's TPDO (the peer's own
    // record may miss the last frames: its pty drops what it has not read
    // when the host hangs up, which a loaded machine can delay).
    let fb = report.last_feedback;
    assert!(
        fb.ack_seq as u64 + 10 >= report.stats.ticks,
        "{fb:?} after {} ticks",
        report.stats.ticks
    );
    assert_eq!(fb.first_fault(), None);
    let st = peer.state();
    let targets = st.drive(1).record.enabled_targets();
    assert!(
        targets.len() as u64 + 10 >= report.stats.ticks,
        "{} targets for {} ticks",
        targets.len(),
        report.stats.ticks
    );
}
