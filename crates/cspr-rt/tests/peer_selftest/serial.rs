//! The serial winch peer driven by frames built by hand from docs/protocol.md.

use crate::peers::pty::Device;
use crate::peers::serial_winch::*;
use crate::peers::wire::{self, *};
use serialport::SerialPort;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

fn ms(x: u64) -> Duration {
    Duration::from_millis(x)
}

fn hello(n: u8) -> Vec<u8> {
    serial_frame(1, TYPE_HELLO, &[n])
}

fn setpoint(seq: u32, positions: &[i32]) -> Vec<u8> {
    let sp = Setpoint {
        seq,
        t_us: u64::from(seq) * 5000,
        flags: 0,
        positions: positions.to_vec(),
        velocities: vec![0; positions.len()],
    };
    serial_frame(1, TYPE_SETPOINT, &setpoint_payload(&sp))
}

/// Split a byte stream into decoded frames (version of the frame kept).
fn frames(bytes: &[u8]) -> Vec<Result<SerialFrame, FrameError>> {
    bytes
        .split(|&b| b == 0)
        .filter(|f| !f.is_empty())
        .map(|f| {
            let v = cobs_decode(f).map_or(1, |r| r[0]);
            parse_serial_frame(f, v)
        })
        .collect()
}

fn statuses(bytes: &[u8]) -> Vec<Status> {
    frames(bytes)
        .into_iter()
        .map(|f| {
            let f = f.unwrap();
            assert_eq!(f.kind, TYPE_STATUS);
            parse_status(&f.payload).unwrap()
        })
        .collect()
}

fn winch(o: SerialWinchOptions) -> SerialWinch {
    SerialWinch::new(SerialWinchOptions {
        initial_counts: vec![100, -200, 300],
        ..o
    })
}

#[test]
fn hello_and_setpoints_are_answered_as_documented() {
    let mut w = winch(SerialWinchOptions::default());
    let mut out = Vec::new();
    w.on_bytes(&hello(3), ms(0), &mut out);
    let st = statuses(&out);
    assert_eq!(st.len(), 1);
    assert_eq!(st[0].ack_seq, 0);
    assert_eq!(st[0].positions, [100, -200, 300]);
    assert_eq!(st[0].faults, [0, 0, 0]);
    out.clear();
    // Two setpoints in one write; each acknowledged, t_us echoed.
    let mut bytes = setpoint(1, &[110, -210, 310]);
    bytes.extend(setpoint(2, &[120, -220, 320]));
    w.on_bytes(&bytes, ms(5), &mut out);
    let st = statuses(&out);
    assert_eq!(
        st.iter().map(|s| (s.ack_seq, s.t_us)).collect::<Vec<_>>(),
        [(1, 5000), (2, 10000)]
    );
    // Positions follow with the lag: long after, they are at the target.
    w.poll(ms(200), &mut out);
    assert_eq!(w.positions(), [120, -220, 320]);
    w.on_bytes(
        &serial_frame(1, TYPE_BYE, &2u32.to_le_bytes()),
        ms(201),
        &mut out,
    );
    let r = &w.record;
    assert_eq!(r.hellos, [(ms(0), 3)]);
    assert_eq!(r.setpoints.len(), 2);
    assert_eq!(r.setpoints[1].setpoint.positions, [120, -220, 320]);
    assert_eq!(r.byes, [(ms(201), 2)]);
    assert!(r.bad_frames.is_empty());
}

#[test]
fn first_order_lag_and_rate_limit() {
    let mut w = winch(SerialWinchOptions {
        lag_s: 0.010,
        ..Default::default()
    });
    let mut out = Vec::new();
    w.on_bytes(&setpoint(1, &[1100, -200, 300]), ms(0), &mut out);
    w.poll(ms(10), &mut out);
    // One time constant: 63 % of the 1000-count step.
    assert_eq!(w.positions()[0], 100 + 632);
    let mut w = winch(SerialWinchOptions {
        lag_s: 0.0,
        max_speed_counts_s: Some(10_000.0),
        ..Default::default()
    });
    w.on_bytes(&setpoint(1, &[1100, -200, 300]), ms(0), &mut out);
    w.poll(ms(20), &mut out);
    assert_eq!(w.positions()[0], 300);
}

#[test]
fn stall_fault_and_wrong_count() {
    let mut w = winch(SerialWinchOptions {
        lag_s: 0.0,
        stall: Some((0, Trigger::AfterSetpoints(2))),
        fault: Some((1, Trigger::AfterSetpoints(3), FAULT_DRIVE)),
        wrong_count: Some((Trigger::AfterSetpoints(4), 2)),
        ..Default::default()
    });
    let mut out = Vec::new();
    for seq in 1..=5u32 {
        let s = seq as i32 * 10;
        w.on_bytes(
            &setpoint(seq, &[100 + s, -200 + s, 300 + s]),
            ms(u64::from(seq)),
            &mut out,
        );
        w.poll(ms(u64::from(seq) + 1), &mut out);
    }
    let st = statuses(&out);
    // Winch 1 stalls silently at setpoint 2 (still no fault bit).
    // (lag 0: a winch is at its target when it answers; targets 110, 120, …)
    assert_eq!(
        st.iter().map(|s| s.positions[0]).collect::<Vec<_>>(),
        [110, 110, 110, 110, 110]
    );
    assert!(st.iter().all(|s| s.faults[0] == 0));
    // Winch 2 faults at setpoint 3 and freezes.
    assert_eq!(
        st.iter().map(|s| s.faults[1]).collect::<Vec<_>>(),
        [0, 0, FAULT_DRIVE, FAULT_DRIVE, FAULT_DRIVE]
    );
    assert_eq!(st[4].positions[1], -180);
    // From setpoint 4, STATUS carries 2 winches.
    assert_eq!(
        st.iter().map(|s| s.positions.len()).collect::<Vec<_>>(),
        [3, 3, 3, 2, 2]
    );
}

#[test]
fn stall_after_time() {
    let mut w = winch(SerialWinchOptions {
        lag_s: 0.0,
        stall: Some((2, Trigger::AfterTime(ms(50)))),
        ..Default::default()
    });
    let mut out = Vec::new();
    w.on_bytes(&setpoint(1, &[0, 0, 400]), ms(1000), &mut out);
    w.on_bytes(&setpoint(2, &[0, 0, 500]), ms(1049), &mut out);
    w.on_bytes(&setpoint(3, &[0, 0, 600]), ms(1051), &mut out);
    assert_eq!(w.positions()[2], 500);
}

#[test]
fn corrupted_frames_both_ways() {
    let mut w = winch(SerialWinchOptions {
        corrupt_replies: vec![2],
        ..Default::default()
    });
    let mut out = Vec::new();
    // A host frame with a flipped bit: dropped, the next STATUS has CRC set.
    let sp = Setpoint {
        seq: 1,
        t_us: 0,
        flags: 0,
        positions: vec![0; 3],
        velocities: vec![0; 3],
    };
    let mut raw = vec![1, TYPE_SETPOINT];
    raw.extend(setpoint_payload(&sp));
    let crc = crc16(&raw) ^ 0x0100;
    raw.extend(crc.to_le_bytes());
    let mut bad = cobs_encode(&raw);
    bad.push(0);
    w.on_bytes(&bad, ms(0), &mut out);
    assert!(out.is_empty());
    assert_eq!(w.record.bad_frames, [(ms(0), Some(FrameError::Crc))]);
    // Garbage between frames and a wrong version: dropped too.
    w.on_bytes(&[0x55, 0x00], ms(1), &mut out);
    w.on_bytes(&serial_frame(2, TYPE_HELLO, &[3]), ms(1), &mut out);
    assert_eq!(w.record.bad_frames.len(), 3);
    assert_eq!(w.record.bad_frames[2].1, Some(FrameError::Version(2)));
    w.on_bytes(&setpoint(2, &[0, 0, 0]), ms(2), &mut out);
    w.on_bytes(&setpoint(3, &[0, 0, 0]), ms(3), &mut out);
    let f = frames(&out);
    // The reply to seq 2 fails the CRC (and carried the CRC bit); seq 3 is clean.
    assert_eq!(f[0], Err(FrameError::Crc));
    assert_eq!(w.record.statuses[0].1.faults, [FAULT_CRC; 3]);
    let st3 = parse_status(&f[1].as_ref().unwrap().payload).unwrap();
    assert_eq!((st3.ack_seq, st3.faults), (3, vec![0; 3]));
}

#[test]
fn hello_rejections() {
    let mut w = winch(SerialWinchOptions {
        hello: Hello::Version(2),
        ..Default::default()
    });
    let mut out = Vec::new();
    w.on_bytes(&hello(3), ms(0), &mut out);
    let f = frames(&out).remove(0).unwrap();
    assert_eq!((f.version, f.kind), (2, TYPE_STATUS));
    out.clear();
    w.on_bytes(&setpoint(1, &[0, 0, 0]), ms(1), &mut out);
    assert!(
        out.is_empty(),
        "a version-2 winch drops version-1 setpoints"
    );
    let mut w = winch(SerialWinchOptions {
        hello: Hello::NotReady,
        ..Default::default()
    });
    w.on_bytes(&hello(3), ms(0), &mut out);
    assert_eq!(statuses(&out)[0].faults, [FAULT_NOT_READY; 3]);
    let mut w = winch(SerialWinchOptions {
        hello: Hello::Silent,
        ..Default::default()
    });
    out.clear();
    w.on_bytes(&hello(3), ms(0), &mut out);
    assert!(out.is_empty());
}

#[test]
fn reply_delay_holds_replies() {
    let mut w = winch(SerialWinchOptions {
        reply_delay: ms(30),
        ..Default::default()
    });
    let mut out = Vec::new();
    w.on_bytes(&hello(3), ms(0), &mut out);
    w.poll(ms(29), &mut out);
    assert!(out.is_empty());
    w.poll(ms(30), &mut out);
    assert_eq!(statuses(&out).len(), 1);
}

#[test]
fn over_a_pty() {
    let mut peer = start(SerialWinchOptions {
        initial_counts: vec![5, 6],
        ..Default::default()
    });
    let mut port = serialport::new(peer.path(), 1_000_000)
        .timeout(ms(20))
        .open_native()
        .unwrap();
    let mut got = Vec::new();
    let end = Instant::now() + Duration::from_secs(5);
    let mut buf = [0u8; 256];
    for seq in 0..3u32 {
        let frame = if seq == 0 {
            hello(2)
        } else {
            setpoint(seq, &[5, 6])
        };
        port.write_all(&frame).unwrap();
        let want = seq as usize + 1;
        while got.iter().filter(|&&b| b == 0).count() < want && Instant::now() < end {
            if let Ok(n) = port.read(&mut buf) {
                got.extend_from_slice(&buf[..n]);
            }
        }
    }
    drop(port);
    let st = statuses(&got);
    assert_eq!(st.iter().map(|s| s.ack_seq).collect::<Vec<_>>(), [0, 1, 2]);
    assert_eq!(st[0].positions, [5, 6]);
    std::thread::sleep(ms(20));
    peer.stop();
    let s = peer.state();
    assert_eq!(s.record.setpoints.len(), 2);
    let _ = wire::FLAG_FINAL;
    let _ = port_is_serial(&peer);
}

fn port_is_serial<D: crate::peers::pty::Device>(p: &crate::peers::pty::Peer<D>) -> bool {
    p.path().starts_with("/dev/")
}

#[allow(dead_code)]
fn _uses(_: &dyn SerialPort) {}

#[test]
fn wrong_ack_and_wrong_length() {
    let mut w = winch(SerialWinchOptions {
        wrong_ack: Some(Trigger::AfterSetpoints(2)),
        wrong_length: Some(Trigger::AfterSetpoints(3)),
        ..Default::default()
    });
    let mut out = Vec::new();
    for seq in 1..=3 {
        w.on_bytes(&setpoint(seq, &[0, 0, 0]), ms(u64::from(seq)), &mut out);
    }
    let f = frames(&out);
    let acks: Vec<Option<u32>> = f
        .iter()
        .map(|f| parse_status(&f.as_ref().unwrap().payload).map(|s| s.ack_seq))
        .collect();
    // Seq 1 right, seq 2 acknowledged as 1, seq 3's STATUS does not parse
    // (n = 4 for three winches' bytes) though its CRC is right.
    assert_eq!(acks, [Some(1), Some(1), None]);
    assert_eq!(f[2].as_ref().unwrap().payload[12], 4);
}

#[test]
fn noise_without_delimiter_is_bounded() {
    let mut w = winch(SerialWinchOptions::default());
    let mut out = Vec::new();
    w.on_bytes(&[0x55; 1000], ms(0), &mut out);
    assert_eq!(w.record.bad_frames.len(), 3);
    w.on_bytes(&[0x00], ms(0), &mut out);
    w.on_bytes(&hello(3), ms(0), &mut out);
    assert_eq!(statuses(&out).len(), 1);
}

#[test]
fn hang_up_closes_the_link() {
    let mut peer = start(SerialWinchOptions {
        hang_up_after: Some(2),
        ..Default::default()
    });
    let mut port = serialport::new(peer.path(), 1_000_000)
        .timeout(ms(20))
        .open_native()
        .unwrap();
    let mut buf = [0u8; 256];
    let end = Instant::now() + Duration::from_secs(5);
    let mut got = Vec::new();
    let mut failed = false;
    for seq in 1..=2 {
        port.write_all(&setpoint(seq, &[0, 0, 0])).unwrap();
    }
    while Instant::now() < end {
        match port.read(&mut buf) {
            Ok(n) => got.extend_from_slice(&buf[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(_) => {
                failed = true;
                break;
            }
        }
    }
    assert!(failed, "the host sees the link fail");
    assert_eq!(statuses(&got).len(), 2, "both setpoints answered first");
    peer.stop();
}
