//! The slcan adapter driven by LAWICEL command lines written by hand, then
//! a whole CiA 402 start-up over a pty.

use crate::peers::cia402::{DriveOptions, Factory, State};
use crate::peers::pty::Device;
use crate::peers::slcan::*;
use crate::peers::wire::{CanFrame, parse_slcan_frame};
use std::io::{Read, Write};
use std::time::{Duration, Instant};

fn ms(x: u64) -> Duration {
    Duration::from_millis(x)
}

fn say(bus: &mut Bus, line: &str) -> String {
    let mut out = Vec::new();
    bus.on_bytes(line.as_bytes(), ms(1), &mut out);
    String::from_utf8(out).unwrap()
}

#[test]
fn adapter_answers_as_lawicel_documents() {
    let mut bus = Bus::new(BusOptions::drives(2, |node| DriveOptions {
        node,
        ..Default::default()
    }));
    assert_eq!(say(&mut bus, "C\r"), "\x07", "close while closed");
    assert_eq!(say(&mut bus, "O\r"), "\x07", "open before a bit rate");
    assert_eq!(say(&mut bus, "S9\r"), "\x07");
    assert_eq!(say(&mut bus, "S8\r"), "\r");
    assert_eq!(say(&mut bus, "t0000\r"), "\x07", "frame while closed");
    assert_eq!(say(&mut bus, "V\r"), "V1013\r");
    assert_eq!(say(&mut bus, "O\r"), "\r");
    assert_eq!(say(&mut bus, "O\r"), "\x07", "open while open");
    assert_eq!(say(&mut bus, "S6\r"), "\x07", "bit rate while open");
    assert_eq!(say(&mut bus, "F\r"), "F00\r");
    assert_eq!(say(&mut bus, "t2016\r"), "\x07", "malformed frame");
    // SDO upload of 0x1018:4 (serial = node) from node 2 through the adapter.
    assert_eq!(
        say(&mut bus, "t60284018100400000000\r"),
        "z\rt58284318100402000000\r"
    );
    // NMT start all: the event-driven TPDOs of both nodes come once.
    let mut out = Vec::new();
    bus.on_bytes(b"t0002010\r", ms(2), &mut out);
    assert_eq!(String::from_utf8_lossy(&out), "\x07", "DLC 2 with 1 byte");
    bus.on_bytes(b"t00020100\r", ms(2), &mut out);
    out.clear();
    bus.poll(ms(3), &mut out);
    let lines = String::from_utf8(out).unwrap();
    assert_eq!(lines.matches('\r').count(), 8, "{lines}");
    assert_eq!(say(&mut bus, "C\r"), "\r");
    assert_eq!((bus.record.opened, bus.record.closed), (1, 1));
}

#[test]
fn wrong_bit_rate_gets_nothing_through() {
    let mut bus = Bus::new(BusOptions::drives(1, |node| DriveOptions {
        node,
        ..Default::default()
    }));
    say(&mut bus, "S6\r");
    say(&mut bus, "O\r");
    assert_eq!(say(&mut bus, "t60184017100000000000\r"), "z\r");
    assert_eq!(say(&mut bus, "F\r"), "FA0\r");
    assert!(bus.drive(1).record.sdo.is_empty());
}

#[test]
fn timestamps_and_cr_acks() {
    let mut o = BusOptions::drives(1, |node| DriveOptions {
        node,
        ..Default::default()
    });
    o.tx_ack = TxAck::Cr;
    let mut bus = Bus::new(o);
    say(&mut bus, "S8\r");
    assert_eq!(say(&mut bus, "Z1\r"), "\r");
    say(&mut bus, "O\r");
    let r = say(&mut bus, "t60184017100000000000\r");
    // "\r" ack, then the reply with a 4-digit timestamp (1 ms).
    assert_eq!(r, "\rt58184B171000000000000001\r");
}

/// A client end of the pty: send lines, collect `\r`/BEL-terminated answers.
struct Host {
    port: serialport::TTYPort,
    rx: Vec<u8>,
}

impl Host {
    fn send(&mut self, line: &str) {
        self.port.write_all(line.as_bytes()).unwrap();
    }
    /// Read until a frame line with this CAN-ID arrives (bounded).
    fn wait_for(&mut self, id: u32) -> CanFrame {
        let end = Instant::now() + Duration::from_secs(5);
        let mut buf = [0u8; 512];
        loop {
            while let Some(p) = self.rx.iter().position(|&b| b == b'\r' || b == 0x07) {
                let line: Vec<u8> = self.rx.drain(..=p).collect();
                if let Some(f) = parse_slcan_frame(&line[..line.len() - 1])
                    && f.id == id
                {
                    return f;
                }
            }
            assert!(
                Instant::now() < end,
                "no frame {id:#x}: {:?}",
                String::from_utf8_lossy(&self.rx)
            );
            if let Ok(n) = self.port.read(&mut buf) {
                self.rx.extend_from_slice(&buf[..n]);
            }
        }
    }
}

#[test]
fn cia402_start_up_over_a_pty() {
    let mut peer = start(BusOptions::drives(2, |node| DriveOptions {
        node,
        initial_position: 1000 * i32::from(node),
        factory: Factory::CsprDoc { heartbeat_ms: 20 },
        syncs_per_transition: 2,
        ..Default::default()
    }));
    let port = serialport::new(peer.path(), 115_200)
        .timeout(ms(5))
        .open_native()
        .unwrap();
    let mut h = Host {
        port,
        rx: Vec::new(),
    };
    h.send("C\rS8\rO\r");
    // CSP on both nodes, NMT start.
    for n in 1..=2 {
        h.send(&format!("t60{n}82F60600008000000\r"));
        let r = h.wait_for(0x580 + n);
        assert_eq!(r.data[0], 0x60);
    }
    h.send("t00020100\r");
    for n in 1..=2u32 {
        let hb = h.wait_for(0x700 + n);
        assert_eq!(hb.data[0], 0x05);
    }
    // Shutdown, switch on, enable: two SYNCs each.
    for cw in [0x06u8, 0x07, 0x0F] {
        for n in 1..=2 {
            let t = (1000i32 * n).to_le_bytes();
            h.send(&format!(
                "t20{n}6{cw:02X}00{:02X}{:02X}{:02X}{:02X}\r",
                t[0], t[1], t[2], t[3]
            ));
        }
        h.send("t0800\rt0800\r");
    }
    h.send("t0800\r");
    let tpdo = h.wait_for(0x182);
    std::thread::sleep(ms(30));
    peer.stop();
    let st = peer.state();
    assert_eq!(st.drive(1).state(), State::OperationEnabled);
    assert_eq!(st.drive(2).state(), State::OperationEnabled);
    assert_eq!(
        i32::from_le_bytes(tpdo.data[2..6].try_into().unwrap()),
        2000
    );
    assert!(st.drive(1).record.heartbeats_sent >= 1);
    assert_eq!(
        st.record.commands.iter().filter(|c| c.2).count(),
        2,
        "S8, O ok; C refused"
    );
    assert!(!st.record.bus_time_per_sync_s(1_000_000).is_empty());
}

#[test]
fn unplugged_adapter_closes_the_link() {
    let mut o = BusOptions::drives(1, |node| DriveOptions {
        node,
        ..Default::default()
    });
    o.unplug_after_syncs = Some(2);
    let mut peer = start(o);
    let port = serialport::new(peer.path(), 115_200)
        .timeout(ms(5))
        .open_native()
        .unwrap();
    let mut h = Host {
        port,
        rx: Vec::new(),
    };
    h.send("S8\rO\rt0800\rt0800\r");
    let end = Instant::now() + Duration::from_secs(5);
    let mut buf = [0u8; 64];
    loop {
        assert!(Instant::now() < end, "link still up");
        match h.port.read(&mut buf) {
            Err(e) if e.kind() != std::io::ErrorKind::TimedOut => break,
            _ => {}
        }
    }
    peer.stop();
    assert_eq!(peer.state().record.host_syncs, 2);
}
