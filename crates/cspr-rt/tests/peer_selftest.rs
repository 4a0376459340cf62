//! Self-tests of the protocol test peers (tests/peers), driven by frames
//! written by hand from docs/protocol.md, CiA 301 / 402 and the LAWICEL
//! manual — so the peers are checked independently of the code they test:
//!
//! - wire: CRC check value, COBS vectors, the doc's sizes and slcan example;
//! - serial winch: HELLO / SETPOINT / BYE, lag, stall, fault, wrong count,
//!   corrupted frames, version mismatch; over a pty;
//! - CiA 402 drive: SDO server and its aborts, PDO remapping per CiA 301,
//!   NMT, heartbeat producer/consumer, the state machine paced by SYNCs,
//!   fault reset, CSP following, fault and stall mid-run;
//! - slcan adapter: command answers, bit-rate mismatch; over a pty.

mod peers;

#[path = "peer_selftest/cia402.rs"]
mod cia402;
#[path = "peer_selftest/serial.rs"]
mod serial;
#[path = "peer_selftest/slcan.rs"]
mod slcan;
#[path = "peer_selftest/wire.rs"]
mod wire;
