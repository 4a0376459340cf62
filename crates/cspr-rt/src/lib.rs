//! cspr-rt: the real-time side of cspr. It streams a verified plan to the
//! winches at a fixed rate, and brings the robot safely to rest when
//! anything goes wrong.
//!
//! | concept | module |
//! |---|---|
//! | the fixed-rate loop | [`runner`] |
//! | clocks (monotonic, stepped) | [`clock`] |
//! | safety checks before moving, stop trajectories | [`supervisor`] |
//! | stops of a `path` plan that brake along the path | [`path_stop`] |
//! | following error (reported vs commanded, per winch) | [`following`] |
//! | rest confirmed from the drives' feedback | [`rest`] |
//! | what runs: main trajectory + stops | [`program`] |
//! | slow static move to the plan's start | [`move_to_start`] |
//! | links to the winches | [`transport`] (sim, serial, slcan, SocketCAN) |
//! | wire encodings (sans-IO) | [`protocol`] |
//! | simulated winch drive | [`drive`] |
//! | winch emulator on a pty | [`emulator`] |
//! | lock-free logging to MCAP | [`log`] |
//! | tick timing statistics | [`stats`] |
//! | `cspr run` / `cspr winch-sim` | [`session`] |
//! | POSIX calls (the only `unsafe`) | [`sys`] |

pub mod clock;
pub mod drive;
pub mod emulator;
pub mod following;
pub mod log;
pub mod move_to_start;
pub mod path_stop;
pub mod program;
pub mod protocol;
pub mod rest;
pub mod runner;
pub mod session;
pub mod stats;
pub mod supervisor;
pub mod sys;
pub mod transport;
