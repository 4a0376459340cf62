//! `serial:PATH`: cspr's framed protocol ([`crate::protocol::frame`]) on a
//! serial line. One SETPOINT frame per tick; the winches answer each with
//! a STATUS (acknowledged sequence, positions, fault bits).
//!
//! Replies are checked strictly: a STATUS for another winch count,
//! acknowledging a setpoint never sent or older than one already
//! acknowledged, or echoing another `t_us` than its setpoint's, is rejected like a frame failing its CRC (counted in
//! [`Feedback::bad_replies`] with the reason in [`Feedback::last_error`]);
//! when rejections persist no acknowledgement arrives and the supervisor
//! stops the robot.

use super::port::Port;
use super::{Feedback, LinkError, ReplyError, Setpoint, StartError, Transport};
use crate::protocol::frame::{self, FrameReader, MAX_FRAME, Message, Status};
use cspr_core::robot::MAX_CABLES;
use std::time::{Duration, Instant};

/// The serial transport.
#[derive(Debug)]
pub struct SerialTransport {
    port: Port,
    path: String,
    n: usize,
    reader: FrameReader,
    last_seq: u32,
    /// `t_us` of the last [`ECHOED`] setpoints sent, by sequence number.
    sent_us: [u64; ECHOED],
}

/// Setpoints whose `t_us` echo is checked (older acknowledgements are not).
const ECHOED: usize = 256;

/// Take in one STATUS when it agrees with what was sent.
fn apply(
    s: &Status,
    fb: &mut Feedback,
    last_sent: u32,
    sent_us: &[u64; ECHOED],
) -> Result<(), ReplyError> {
    if s.n != fb.n {
        return Err(ReplyError::WinchCount {
            got: s.n,
            expected: fb.n,
        });
    }
    if s.ack_seq > last_sent || s.ack_seq < fb.ack_seq {
        return Err(ReplyError::Sequence {
            ack_seq: s.ack_seq,
            last_sent,
            last_acked: fb.ack_seq,
        });
    }
    let sent = if s.ack_seq == 0 {
        0
    } else {
        sent_us[s.ack_seq as usize % ECHOED]
    };
    // (HELLO's answer, `ack_seq` 0, carries no setpoint's time.)
    if s.ack_seq > 0 && last_sent - s.ack_seq < ECHOED as u32 && s.t_us != sent {
        return Err(ReplyError::Echo {
            ack_seq: s.ack_seq,
            t_us: s.t_us,
            sent_us: sent,
        });
    }
    let n = s.n as usize;
    fb.ack_seq = s.ack_seq;
    fb.position[..n].copy_from_slice(&s.position[..n]);
    fb.faults[..n].copy_from_slice(&s.faults[..n]);
    fb.replies += 1;
    Ok(())
}

/// Share of the loop's cycle the larger of a tick's two frames (the SETPOINT
/// out, the STATUS back; the line is full duplex) may take on the line.
/// The rest is the winches' time to answer within the cycle.
pub const MAX_LINE_LOAD: f64 = 0.8;

/// Refuse a loop rate whose tick does not fit on a serial line of `baud`
/// (8N1: 10 bits a byte) for `n` winches: a 3-winch SETPOINT is 44 bytes,
/// 3.8 ms at 115 200 baud, so that line carries at most 210 Hz
/// ([`MAX_LINE_LOAD`]). Pseudo-terminals and USB CDC links ignore the baud
/// rate; for them `?baud=` is the throughput to budget with.
pub fn check_line_budget(baud: u32, n: usize, rate_hz: f64) -> Result<(), StartError> {
    let bytes =
        frame::wire_len(frame::setpoint_raw_len(n)).max(frame::wire_len(frame::status_raw_len(n)));
    let tick_s = bytes as f64 * 10.0 / f64::from(baud);
    let cycle_s = 1.0 / rate_hz;
    if tick_s <= MAX_LINE_LOAD * cycle_s {
        return Ok(());
    }
    Err(StartError(format!(
        "serial line budget: a SETPOINT for {n} winches is {bytes} bytes on the wire, {:.3} ms at {baud} baud, \
         {:.0} % of the {:.3} ms cycle at {rate_hz} Hz (limit {:.0} %); raise the line rate (`?baud=N`) \
         or lower `--rate` to at most {:.0} Hz",
        tick_s * 1e3,
        100.0 * tick_s / cycle_s,
        cycle_s * 1e3,
        MAX_LINE_LOAD * 100.0,
        (MAX_LINE_LOAD / tick_s).floor(),
    )))
}

impl SerialTransport {
    pub fn open(path: &str, baud: u32, n: usize) -> Result<SerialTransport, StartError> {
        Ok(SerialTransport {
            port: Port::open(path, baud)?,
            path: path.into(),
            n,
            reader: FrameReader::default(),
            last_seq: 0,
            sent_us: [0; ECHOED],
        })
    }

    /// Take in every reply that has arrived; returns the bytes read.
    fn read_into(&mut self, fb: &mut Feedback) -> Result<usize, LinkError> {
        let mut buf = [0u8; 512];
        let last_sent = self.last_seq;
        let sent_us = &self.sent_us;
        let mut total = 0;
        loop {
            let got = self.port.recv(&mut buf)?;
            if got == 0 {
                return Ok(total);
            }
            total += got;
            self.reader.push(&buf[..got], |m| {
                let r = match m {
                    Ok(Message::Status(s)) => apply(&s, fb, last_sent, sent_us),
                    Ok(Message::Setpoint(_)) => Err(ReplyError::Unexpected(frame::kind::SETPOINT)),
                    Ok(Message::Hello { .. }) => Err(ReplyError::Unexpected(frame::kind::HELLO)),
                    Ok(Message::Bye { .. }) => Err(ReplyError::Unexpected(frame::kind::BYE)),
                    Err(e) => Err(ReplyError::Frame(e)),
                };
                if let Err(e) = r {
                    fb.bad_replies += 1;
                    fb.last_error = Some(e);
                }
            });
        }
    }
}

/// What went wrong at HELLO, from what was received in its second.
fn hello_failure(
    path: &str,
    n: usize,
    bytes: usize,
    fb: &Feedback,
    first: Option<ReplyError>,
) -> String {
    match (bytes, first) {
        (0, _) => format!(
            "no reply from the winches on {path} within 1 s (is `cspr winch-sim` or the controller running there?)"
        ),
        (_, None) => format!(
            "the winches on {path} sent {bytes} bytes within 1 s but no complete frame \
             (check the baud rate and that the controller speaks the cspr protocol, docs/protocol.md)"
        ),
        (_, Some(e)) => {
            let last = fb.last_error.filter(|l| *l != e);
            format!(
                "the winches on {path} answered HELLO (for {n} winches) with {} rejected repl{} in 1 s: {e}{}; \
                 check that the controller is configured for this robot and speaks protocol version {} \
                 (docs/protocol.md)",
                fb.bad_replies,
                if fb.bad_replies == 1 { "y" } else { "ies" },
                last.map_or(String::new(), |l| format!(", last {l}")),
                frame::VERSION
            )
        }
    }
}

impl Transport for SerialTransport {
    fn name(&self) -> &'static str {
        "serial"
    }

    /// Send HELLO and wait (≤ 1 s) for the winches' first status; when
    /// none is accepted, the error says what was received instead.
    fn start(&mut self) -> Result<Option<[i32; MAX_CABLES]>, StartError> {
        let mut out = [0u8; MAX_FRAME];
        let len = frame::encode(&Message::Hello { n: self.n as u8 }, &mut out);
        let mut fb = Feedback::new(self.n);
        let mut bytes = 0usize;
        let mut first_error = None;
        let deadline = Instant::now() + Duration::from_secs(1);
        let mut next_hello = Instant::now();
        while Instant::now() < deadline {
            if Instant::now() >= next_hello {
                self.port
                    .send(&out[..len])
                    .map_err(|e| StartError(format!("{}: {e}", self.path)))?;
                next_hello += Duration::from_millis(200);
            }
            bytes += self
                .read_into(&mut fb)
                .map_err(|e| StartError(format!("{}: {e}", self.path)))?;
            first_error = first_error.or(fb.last_error);
            if fb.replies > 0 {
                if let Some((winch, bits)) = fb.first_fault() {
                    return Err(StartError(format!(
                        "winch {winch} on {} answered HELLO with fault bits {bits:#04x} \
                         (0x01 drive fault, 0x20 not ready; docs/protocol.md): clear the fault \
                         and enable the winches before running",
                        self.path
                    )));
                }
                return Ok(Some(fb.position));
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        Err(StartError(hello_failure(
            &self.path,
            self.n,
            bytes,
            &fb,
            first_error,
        )))
    }

    #[inline]
    fn send(&mut self, sp: &Setpoint) -> Result<(), LinkError> {
        let mut out = [0u8; MAX_FRAME];
        let len = frame::encode(&Message::Setpoint(*sp), &mut out);
        self.last_seq = sp.seq;
        self.sent_us[sp.seq as usize % ECHOED] = sp.t_us;
        self.port.send(&out[..len])
    }

    #[inline]
    fn poll(&mut self, fb: &mut Feedback) -> Result<(), LinkError> {
        self.read_into(fb).map(|_| ())
    }

    fn finish(&mut self) -> Result<(), StartError> {
        let mut out = [0u8; MAX_FRAME];
        let len = frame::encode(&Message::Bye { seq: self.last_seq }, &mut out);
        let r = self
            .port
            .send(&out[..len])
            .and_then(|_| self.port.drain(Duration::from_millis(200)));
        r.map_err(|e| StartError(format!("{}: {e}", self.path)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The worked numbers of [`check_line_budget`]'s doc: 44 bytes for 3
    /// winches fit 200 Hz at 115 200 baud, not 250 Hz; 12 winches fit
    /// 500 Hz at the default 1 Mbit/s.
    #[test]
    fn line_budget_counts_the_frames_of_a_tick() {
        assert!(check_line_budget(115_200, 3, 200.0).is_ok());
        let m = check_line_budget(115_200, 3, 250.0).unwrap_err().0;
        assert!(m.contains("44 bytes") && m.contains("3.819 ms"), "{m}");
        assert!(m.contains("at most 209 Hz") && m.contains("?baud="), "{m}");
        assert!(check_line_budget(1_000_000, 12, 500.0).is_ok());
        assert!(check_line_budget(1_000_000, 12, 1000.0).is_err());
    }
}
