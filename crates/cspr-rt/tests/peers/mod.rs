//! Protocol test peers: a serial winch controller and CiA 402 drives behind
//! an slcan adapter, each serving the master end of a pseudo-terminal in a
//! thread. They are written from docs/protocol.md, CiA 301 / CiA 402 and the
//! LAWICEL slcan manual only — they do not use `cspr_rt::protocol`,
//! `transport` or the emulator — so a test against them checks the code
//! against the documents, not against itself.
//!
//! Use from an integration test of any crate of the workspace:
//!
//! ```ignore
//! #[path = "../../cspr-rt/tests/peers/mod.rs"] // from crates/cspr-cli/tests/
//! mod peers;
//! ```
//!
//! (`mod peers;` from `crates/cspr-rt/tests/*.rs`.) The crate needs
//! `serialport` among its dependencies.
//!
//! # Serial winch ([`serial_winch`])
//!
//! ```ignore
//! let mut peer = peers::serial_winch::start(SerialWinchOptions {
//!     initial_counts: vec![1200, -40, 7],       // one entry per winch
//!     stall: Some((1, Trigger::AfterSetpoints(50))),
//!     ..Default::default()
//! });
//! // cspr run plan.json --transport serial:{peer.path()}
//! peer.stop();                                  // or drop
//! let rec = &peer.state().record;               // SerialRecord
//! ```
//!
//! Options ([`serial_winch::SerialWinchOptions`]): `initial_counts`, `lag_s`
//! (first-order lag, default 5 ms), `max_speed_counts_s`, `hello`
//! (`Answer` | `Silent` | `Version(v)` | `NotReady`), `stall` (position frozen
//! silently from a [`serial_winch::Trigger`]: `AfterSetpoints(n)` or
//! `AfterTime(d)` since the first setpoint), `fault` (bits raised, latched,
//! winch frozen), `wrong_count` (STATUS with `n` winches), `corrupt_replies`
//! (seqs whose STATUS has a bad CRC; 0 = HELLO replies),
//! `crc_bit_on_bad_frame`, `reply_delay`, `wrong_ack` (STATUS acknowledges
//! `seq − 1`), `wrong_length` (`n` disagrees with the payload),
//! `hang_up_after` (after N setpoints the pty closes: link lost).
//!
//! Record ([`serial_winch::SerialRecord`]): every HELLO (time, n), every
//! SETPOINT (time, seq, t_us, flags, positions, velocities, and the winches'
//! positions when it arrived), BYEs, dropped frames and why, every STATUS
//! sent. `peer.state().positions()` are the winches'
//! positions now.
//!
//! # CiA 402 drives over slcan ([`slcan`], [`cia402`])
//!
//! ```ignore
//! let mut bus = peers::slcan::start(BusOptions::drives(3, |node| DriveOptions {
//!     node,
//!     initial_position: start[node as usize - 1],
//!     syncs_per_transition: 3,
//!     fault: (node == 2).then_some(AfterSyncs(100)),
//!     ..Default::default()                       // factory settings
//! }));
//! // cspr run plan.json --transport slcan:{bus.path()}
//! bus.stop();
//! let st = bus.state();
//! let d2 = &st.drive(2).record;                  // DriveRecord
//! let adapter = &st.record;                      // AdapterRecord
//! ```
//!
//! Drive options ([`cia402::DriveOptions`]): `node`, `factory`
//! (`Cia402 { tpdo_type: 254 | 255 }`: CiA 402's predefined PDO mapping, all
//! PDOs valid, event-driven TPDOs, heartbeat 0 — the default; or
//! `CsprDoc { heartbeat_ms }`: the mapping docs/protocol.md asks for),
//! `initial_position`, `syncs_per_transition` (default 3), `follow_gain`
//! (default 0.5 of the way per SYNC), `max_step_counts`, `start_in_fault`,
//! `fault` / `stall` ([`cia402::AfterSyncs`] in *Operation enabled*),
//! `mapping_only_in_preop` (default true), `boot_up_on_open`. The
//! dictionary, the SDO aborts and the state machine are tabled in
//! [`cia402`]. Bus options ([`slcan::BusOptions`]): the drives, the bus's
//! `bitrate` (default 1 Mbit/s; the adapter must be set to it), `tx_ack`,
//! `unplug_after_syncs` (the adapter goes away: the pty closes).
//!
//! Drive record ([`cia402::DriveRecord`]): every SDO (time, object, value
//! written or read, result or abort code), every SYNC (time, NMT state,
//! CiA 402 state, position actual, controlword and target in effect), every
//! RPDO and TPDO, NMT and CiA 402 state changes, EMCYs, heartbeats sent,
//! heartbeat consumer time-outs. `enabled_targets()` lists the targets of
//! the SYNCs in *Operation enabled*. Adapter record
//! ([`slcan::AdapterRecord`]): commands and whether they were OK, every
//! frame both ways with its time, rejected lines, and
//! `bus_time_per_sync_s(bitrate)` (worst-case bus time between SYNCs).
//!
//! All times are `Duration`s since the peer started. The peers' state is
//! behind a mutex: `peer.state()` may be read while the peer runs.

#![allow(dead_code)]

pub mod cia402;
pub mod pty;
pub mod serial_winch;
pub mod slcan;
pub mod wire;
