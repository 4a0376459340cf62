//! Wire encodings, sans-IO: values in, bytes into the caller's buffer (and
//! back). The transports only move bytes. See `docs/protocol.md`.
//!
//! - [`frame`]: cspr's serial protocol (COBS framing, CRC-16, sequence
//!   numbers, timestamps, fixed-point positions, status replies).
//! - [`slcan`]: serial-line CAN (the ASCII protocol of LAWICEL-style
//!   USB–CAN adapters).
//! - [`cia402`]: CANopen frames for CiA 402 cyclic synchronous position.

pub mod cia402;
pub mod cobs;
pub mod crc;
pub mod frame;
pub mod slcan;
