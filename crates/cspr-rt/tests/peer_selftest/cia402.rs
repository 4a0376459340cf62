//! The CiA 402 drive driven by CAN frames written by hand from CiA 301
//! (SDO, NMT, PDO, SYNC, heartbeat) and CiA 402 (controlword, statusword).

use crate::peers::cia402::*;
use crate::peers::wire::CanFrame;
use std::time::Duration;

fn ms(x: u64) -> Duration {
    Duration::from_millis(x)
}

/// A drive on node 1 with a clock the test steps.
struct Bench {
    d: Drive,
    t: Duration,
}

impl Bench {
    fn new(o: DriveOptions) -> Self {
        Bench {
            d: Drive::new(o),
            t: Duration::ZERO,
        }
    }
    fn send(&mut self, id: u16, data: &[u8]) -> Vec<CanFrame> {
        self.t += Duration::from_micros(100);
        let mut out = Vec::new();
        self.d.on_frame(&CanFrame::new(id, data), self.t, &mut out);
        out
    }
    /// SDO upload of `index:sub`: the 8 reply bytes.
    fn read(&mut self, index: u16, sub: u8) -> [u8; 8] {
        let i = index.to_le_bytes();
        let out = self.send(0x601, &[0x40, i[0], i[1], sub, 0, 0, 0, 0]);
        let r: Vec<_> = out.iter().filter(|f| f.id == 0x581).collect();
        assert_eq!(r.len(), 1, "one SDO reply");
        r[0].data
    }
    /// Expedited SDO download of `size` bytes; Ok(()) or Err(abort code).
    fn write(&mut self, index: u16, sub: u8, size: u8, value: u32) -> Result<(), u32> {
        let i = index.to_le_bytes();
        let v = value.to_le_bytes();
        let cmd = 0x23 | ((4 - size) << 2);
        let out = self.send(0x601, &[cmd, i[0], i[1], sub, v[0], v[1], v[2], v[3]]);
        let r: Vec<_> = out.iter().filter(|f| f.id == 0x581).collect();
        assert_eq!(r.len(), 1, "one SDO reply");
        let r = r[0].data;
        assert_eq!(&r[1..4], &[i[0], i[1], sub], "reply names the object");
        match r[0] {
            0x60 => Ok(()),
            0x80 => Err(u32::from_le_bytes([r[4], r[5], r[6], r[7]])),
            c => panic!("unexpected SDO reply {c:#04x}"),
        }
    }
    fn sync(&mut self) -> Vec<CanFrame> {
        self.send(0x080, &[])
    }
    fn poll(&mut self, to: Duration) -> Vec<CanFrame> {
        self.t = to;
        let mut out = Vec::new();
        self.d.poll(to, &mut out);
        out
    }
    fn nmt(&mut self, cs: u8) -> Vec<CanFrame> {
        self.send(0x000, &[cs, 0])
    }
    fn statusword(&mut self) -> u16 {
        let r = self.read(0x6041, 0);
        assert_eq!(r[0], 0x4B);
        u16::from_le_bytes([r[4], r[5]])
    }
}

fn abort_of(r: [u8; 8]) -> Option<u32> {
    (r[0] == 0x80).then(|| u32::from_le_bytes([r[4], r[5], r[6], r[7]]))
}

#[test]
fn sdo_upload_of_factory_objects() {
    let mut b = Bench::new(DriveOptions::default());
    // 0x1000 device type: CiA 402 (0x0192), 4 bytes → 0x43.
    assert_eq!(
        b.read(0x1000, 0),
        [0x43, 0x00, 0x10, 0, 0x92, 0x01, 0x02, 0x00]
    );
    // 0x1017 heartbeat producer 0 (u16 → 0x4B).
    assert_eq!(b.read(0x1017, 0), [0x4B, 0x17, 0x10, 0, 0, 0, 0, 0]);
    // TPDO3 (0x1802): COB-ID 0x380 + node, bit 30 set; type 255 (u8 → 0x4F).
    assert_eq!(
        b.read(0x1802, 1),
        [0x43, 0x02, 0x18, 1, 0x81, 0x03, 0x00, 0x40]
    );
    assert_eq!(b.read(0x1802, 2), [0x4F, 0x02, 0x18, 2, 0xFF, 0, 0, 0]);
    // CiA 402 predefined mapping: RPDO3 = controlword + target position,
    // TPDO3 = statusword + position actual value.
    assert_eq!(b.read(0x1602, 0)[4], 2);
    assert_eq!(b.read(0x1602, 1)[4..], 0x6040_0010u32.to_le_bytes());
    assert_eq!(b.read(0x1602, 2)[4..], 0x607A_0020u32.to_le_bytes());
    assert_eq!(b.read(0x1A02, 2)[4..], 0x6064_0020u32.to_le_bytes());
    assert_eq!(b.read(0x1A00, 0)[4], 1);
    // Statusword Switch on disabled (0x40, mask 0x4F) with remote.
    assert_eq!(b.statusword() & 0x4F, 0x40);
    assert_eq!(b.d.record.sdo.len(), 10);
}

#[test]
fn sdo_aborts() {
    let mut b = Bench::new(DriveOptions::default());
    assert_eq!(abort_of(b.read(0x2000, 0)), Some(0x0602_0000));
    assert_eq!(abort_of(b.read(0x1018, 9)), Some(0x0609_0011));
    assert_eq!(b.write(0x6041, 0, 2, 0), Err(0x0601_0002));
    assert_eq!(b.write(0x6064, 0, 4, 5), Err(0x0601_0002));
    assert_eq!(
        b.write(0x1017, 0, 4, 100),
        Err(0x0607_0010),
        "u16 written as 4 bytes"
    );
    assert_eq!(
        b.write(0x6060, 0, 1, 7),
        Err(0x0609_0030),
        "mode 7 (IP) not supported"
    );
    assert_eq!(b.write(0x1800, 2, 1, 245), Err(0x0609_0030));
    // A COB-ID change while the PDO is valid.
    assert_eq!(b.write(0x1800, 1, 4, 0x4000_0190), Err(0x0609_0030));
    // Unknown command specifier (segmented download initiate without e).
    let out = b.send(0x601, &[0x21, 0x17, 0x10, 0, 4, 0, 0, 0]);
    assert_eq!(abort_of(out[0].data), Some(0x0504_0001));
    let r = &b.d.record.sdo;
    assert_eq!(r.last().unwrap().result, Err(0x0504_0001));
    assert_eq!(r[2].written, Some(0));
}

#[test]
fn pdo_remapping_follows_cia301() {
    let mut b = Bench::new(DriveOptions::default());
    // Mapping written while the PDO is valid: refused.
    assert_eq!(b.write(0x1A00, 0, 1, 0), Err(0x0800_0022));
    assert_eq!(b.write(0x1A00, 1, 4, 0x6041_0010), Err(0x0800_0022));
    // 1. PDO not valid (bit 31), keeping the CAN-ID.
    assert_eq!(b.write(0x1800, 1, 4, 0xC000_0181), Ok(()));
    // An entry while sub-index 0 ≠ 0: refused.
    assert_eq!(b.write(0x1A00, 1, 4, 0x6041_0010), Err(0x0604_0043));
    // 2. Disable the mapping, 3. write the entries.
    assert_eq!(b.write(0x1A00, 0, 1, 0), Ok(()));
    assert_eq!(b.write(0x1A00, 1, 4, 0x6041_0010), Ok(()));
    assert_eq!(b.write(0x1A00, 2, 4, 0x6064_0020), Ok(()));
    // Enabling a mapping with a wrong length, a missing object, too many bits.
    assert_eq!(b.write(0x1A00, 3, 4, 0x6064_0010), Ok(()));
    assert_eq!(b.write(0x1A00, 0, 1, 3), Err(0x0604_0041));
    assert_eq!(b.write(0x1A00, 3, 4, 0x2000_0020), Ok(()));
    assert_eq!(b.write(0x1A00, 0, 1, 3), Err(0x0602_0000));
    assert_eq!(b.write(0x1A00, 3, 4, 0x607A_0020), Ok(()));
    assert_eq!(b.write(0x1A00, 4, 4, 0x60FF_0020), Ok(()));
    assert_eq!(
        b.write(0x1A00, 0, 1, 4),
        Err(0x0604_0042),
        "16 + 32·3 bits > 64"
    );
    // 4. Enable with 2 entries, transmission type 1, 5. PDO valid again.
    assert_eq!(b.write(0x1A00, 0, 1, 2), Ok(()));
    assert_eq!(b.write(0x1800, 2, 1, 1), Ok(()));
    assert_eq!(b.write(0x1800, 1, 4, 0x4000_0181), Ok(()));
    // An RPDO may only map writable objects.
    assert_eq!(b.write(0x1400, 1, 4, 0x8000_0201), Ok(()));
    assert_eq!(b.write(0x1600, 0, 1, 0), Ok(()));
    assert_eq!(b.write(0x1600, 1, 4, 0x6041_0010), Ok(()));
    assert_eq!(b.write(0x1600, 0, 1, 1), Err(0x0604_0041));
    // Outside pre-operational the mapping cannot change.
    b.nmt(0x01);
    assert_eq!(b.write(0x1600, 0, 1, 0), Err(0x0800_0022));
    // TPDO1 now sends statusword + position on every SYNC.
    let out = b.sync();
    let t: Vec<_> = out.iter().filter(|f| f.id == 0x181).collect();
    assert_eq!(t.len(), 1);
    assert_eq!(t[0].len, 6);
    assert_eq!(b.sync().iter().filter(|f| f.id == 0x181).count(), 1);
}

#[test]
fn nmt_heartbeat_and_reset() {
    let mut b = Bench::new(DriveOptions::default());
    // Heartbeat 0: nothing, ever.
    assert!(b.poll(ms(500)).iter().all(|f| f.id != 0x701));
    assert_eq!(b.write(0x1017, 0, 2, 10), Ok(()));
    let hb = |fs: Vec<CanFrame>| -> Vec<u8> {
        fs.iter()
            .filter(|f| f.id == 0x701)
            .map(|f| f.data[0])
            .collect()
    };
    assert_eq!(hb(b.poll(ms(501))), [0x7F]);
    assert_eq!(hb(b.poll(ms(505))), Vec::<u8>::new());
    assert_eq!(hb(b.poll(ms(511))), [0x7F]);
    b.nmt(0x01);
    assert_eq!(b.d.nmt(), Nmt::Operational);
    assert_eq!(hb(b.poll(ms(521))), [0x05]);
    // Operational with factory event-driven TPDOs: all four go out once.
    b.nmt(0x02);
    assert_eq!(hb(b.poll(ms(531))), [0x04]);
    // Stopped: no SDO answer.
    let i = 0x1017u16.to_le_bytes();
    assert!(b.send(0x601, &[0x40, i[0], i[1], 0, 0, 0, 0, 0]).is_empty());
    // NMT to another node: ignored.
    b.send(0x000, &[0x80, 2]);
    assert_eq!(b.d.nmt(), Nmt::Stopped);
    // Reset node: boot-up (0x00), pre-operational, factory dictionary.
    let out = b.send(0x000, &[0x81, 1]);
    assert_eq!(hb(out), [0x00]);
    assert_eq!(b.d.nmt(), Nmt::PreOperational);
    assert_eq!(b.d.object(0x1017, 0), Some(0));
    let nmt: Vec<Nmt> = b.d.record.nmt.iter().map(|x| x.1).collect();
    use Nmt::*;
    assert_eq!(nmt, [PreOperational, Operational, Stopped, PreOperational]);
}

#[test]
fn factory_event_driven_tpdos_are_not_sync_driven() {
    let mut b = Bench::new(DriveOptions::default());
    b.nmt(0x01);
    let out = b.poll(ms(1));
    let mut ids: Vec<u32> = out.iter().map(|f| f.id).collect();
    ids.sort();
    assert_eq!(
        ids,
        [0x181, 0x281, 0x381, 0x481],
        "each event TPDO once on entering operational"
    );
    // Nothing changes: SYNCs bring no TPDO (type 255).
    for _ in 0..5 {
        assert!(b.sync().is_empty());
    }
    assert!(b.poll(ms(50)).is_empty());
}

/// Bring node 1 to Operation enabled in CSP via RPDO3 (controlword +
/// target), as a master following CiA 402 would.
fn rpdo3(b: &mut Bench, cw: u16, target: i32) -> Vec<CanFrame> {
    let c = cw.to_le_bytes();
    let t = target.to_le_bytes();
    b.send(0x401, &[c[0], c[1], t[0], t[1], t[2], t[3]])
}

fn state_after(b: &mut Bench, syncs: usize) -> Vec<State> {
    (0..syncs)
        .map(|_| {
            b.sync();
            b.d.state()
        })
        .collect()
}

#[test]
fn state_machine_takes_three_syncs_per_transition() {
    let mut b = Bench::new(DriveOptions {
        initial_position: 1000,
        ..Default::default()
    });
    assert_eq!(b.write(0x6060, 0, 1, 8), Ok(()));
    assert_eq!(b.read(0x6061, 0)[4], 8);
    b.nmt(0x01);
    use State::*;
    rpdo3(&mut b, 0x06, 1000);
    assert_eq!(
        state_after(&mut b, 3),
        [SwitchOnDisabled, SwitchOnDisabled, ReadyToSwitchOn]
    );
    assert_eq!(b.statusword() & 0x6F, 0x21);
    rpdo3(&mut b, 0x07, 1000);
    assert_eq!(
        state_after(&mut b, 3),
        [ReadyToSwitchOn, ReadyToSwitchOn, SwitchedOn]
    );
    assert_eq!(b.statusword() & 0x6F, 0x23);
    rpdo3(&mut b, 0x0F, 1000);
    assert_eq!(
        state_after(&mut b, 3),
        [SwitchedOn, SwitchedOn, OperationEnabled]
    );
    assert_eq!(b.statusword() & 0x6F, 0x27);
    // The event-driven TPDO3 carried each new statusword with the position.
    let sw: Vec<u16> =
        b.d.record
            .tpdos
            .iter()
            .filter(|t| t.1 == 3)
            .map(|t| u16::from_le_bytes([t.2[0], t.2[1]]) & 0x6F)
            .collect();
    assert_eq!(sw, [0x40, 0x21, 0x23, 0x27]);
    // A master that checks after one SYNC sees the old state.
    let mut b = Bench::new(DriveOptions::default());
    b.nmt(0x01);
    rpdo3(&mut b, 0x06, 0);
    b.sync();
    assert_eq!(b.statusword() & 0x4F, 0x40);
}

#[test]
fn enable_in_one_controlword_and_quick_stop() {
    let mut b = Bench::new(DriveOptions {
        syncs_per_transition: 1,
        ..Default::default()
    });
    b.nmt(0x01);
    use State::*;
    rpdo3(&mut b, 0x06, 0);
    b.sync();
    // 0x0F from Ready to switch on: transitions 3 then 4.
    rpdo3(&mut b, 0x0F, 0);
    assert_eq!(state_after(&mut b, 2), [SwitchedOn, OperationEnabled]);
    // Quick stop (bit 2 low): Quick stop active, then Switch on disabled.
    rpdo3(&mut b, 0x0B, 0);
    assert_eq!(state_after(&mut b, 2), [QuickStopActive, SwitchOnDisabled]);
    assert_eq!(
        b.d.record
            .states
            .iter()
            .filter(|s| s.1 == QuickStopActive)
            .count(),
        1
    );
}

#[test]
fn start_in_fault_needs_a_fault_reset() {
    let mut b = Bench::new(DriveOptions {
        start_in_fault: true,
        syncs_per_transition: 2,
        ..Default::default()
    });
    assert_eq!(b.statusword() & 0x4F, 0x08);
    assert_eq!(b.read(0x603F, 0)[4..6], [0x00, 0x50]);
    b.nmt(0x01);
    use State::*;
    // Shutdown does nothing in Fault.
    rpdo3(&mut b, 0x06, 0);
    assert_eq!(state_after(&mut b, 3), [Fault, Fault, Fault]);
    // Bit 7 rising edge: Fault → Switch on disabled.
    rpdo3(&mut b, 0x86, 0);
    assert_eq!(state_after(&mut b, 2), [Fault, SwitchOnDisabled]);
    assert_eq!(b.read(0x1001, 0)[4], 0);
    rpdo3(&mut b, 0x06, 0);
    assert_eq!(state_after(&mut b, 2), [SwitchOnDisabled, ReadyToSwitchOn]);
}

fn enabled(o: DriveOptions) -> Bench {
    let mut b = Bench::new(DriveOptions {
        syncs_per_transition: 1,
        follow_gain: 1.0,
        ..o
    });
    let p = b.d.position();
    b.write(0x6060, 0, 1, 8).unwrap();
    b.nmt(0x01);
    for cw in [0x06, 0x07, 0x0F] {
        rpdo3(&mut b, cw, p);
        b.sync();
    }
    assert_eq!(b.d.state(), State::OperationEnabled);
    b
}

#[test]
fn csp_follows_the_target_with_a_lag() {
    let mut b = enabled(DriveOptions {
        initial_position: 500,
        ..Default::default()
    });
    b.d.options.follow_gain = 0.5;
    rpdo3(&mut b, 0x0F, 1500);
    b.sync();
    assert_eq!(b.d.position(), 1000);
    b.sync();
    assert_eq!(b.d.position(), 1250);
    // The SYNC record holds what was in effect and what was sampled.
    let last = b.d.record.syncs.last().unwrap();
    assert_eq!(
        (last.target, last.actual, last.state),
        (1500, 1000, State::OperationEnabled)
    );
    assert_eq!(b.d.record.enabled_targets().last(), Some(&1500));
    assert_eq!(
        b.statusword() & 0x1000,
        0x1000,
        "CSP: drive follows the command value"
    );
    // Not enabled: the target is ignored.
    rpdo3(&mut b, 0x07, 9000);
    b.sync();
    let p = b.d.position();
    b.sync();
    assert_eq!(b.d.position(), p);
}

#[test]
fn fault_mid_run_stops_following_and_sends_emcy() {
    let mut b = enabled(DriveOptions {
        fault: Some(AfterSyncs(3)),
        ..Default::default()
    });
    let mut emcy = Vec::new();
    for k in 1..=5 {
        rpdo3(&mut b, 0x0F, 100 * k);
        emcy.extend(b.sync().into_iter().filter(|f| f.id == 0x081));
    }
    assert_eq!(b.d.state(), State::Fault);
    assert_eq!(b.statusword() & 0x4F, 0x08);
    assert_eq!(emcy.len(), 1);
    assert_eq!(&emcy[0].data[..3], &[0x10, 0x23, 0x01]);
    // Enabled at the last enabling SYNC; moved on SYNCs 1, 2, then froze.
    assert_eq!(b.d.position(), 200);
}

#[test]
fn stall_is_silent() {
    let mut b = enabled(DriveOptions {
        stall: Some(AfterSyncs(2)),
        ..Default::default()
    });
    for k in 1..=5 {
        rpdo3(&mut b, 0x0F, 100 * k);
        b.sync();
    }
    assert_eq!(b.d.state(), State::OperationEnabled);
    assert_eq!(b.statusword() & 0x6F, 0x27);
    assert_eq!(b.d.position(), 100);
    assert!(b.d.record.emcy.is_empty());
}

#[test]
fn following_error_window() {
    let mut b = enabled(DriveOptions::default());
    b.d.options.follow_gain = 0.1;
    b.write(0x6065, 0, 4, 50).unwrap();
    b.write(0x6066, 0, 2, 0).unwrap();
    rpdo3(&mut b, 0x0F, 10_000);
    b.sync();
    b.sync();
    assert_eq!(b.statusword() & 0x2000, 0x2000);
}

#[test]
fn heartbeat_consumer_times_out_into_fault() {
    let mut b = enabled(DriveOptions::default());
    // Consume node 0x7F's heartbeat, 50 ms.
    b.write(0x1016, 1, 4, (0x7F << 16) | 50).unwrap();
    b.poll(ms(100));
    b.send(0x77F, &[0x05]);
    b.poll(ms(140));
    assert_eq!(b.d.state(), State::OperationEnabled);
    let out = b.poll(ms(200));
    assert_eq!(b.d.state(), State::Fault);
    assert!(
        out.iter()
            .any(|f| f.id == 0x081 && f.data[..2] == [0x30, 0x81])
    );
    assert_eq!(b.d.record.heartbeat_timeouts.len(), 1);
}

#[test]
fn short_rpdo_is_ignored_with_emcy() {
    let mut b = enabled(DriveOptions::default());
    let out = b.send(0x401, &[0x0F, 0x00, 0x10]);
    assert!(
        out.iter()
            .any(|f| f.id == 0x081 && f.data[..2] == [0x10, 0x82])
    );
    assert_eq!(b.d.record.short_rpdos, 1);
}
