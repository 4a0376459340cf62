//! `serial:PATH`: cspr's framed protocol ([`crate::protocol::frame`]) on a
//! serial line. One SETPOINT frame per tick; the winches answer each with
//! a STATUS (acknowledged sequence, positions, fault bits).

use super::port::Port;
use super::{Feedback, LinkError, Setpoint, StartError, Transport};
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
}

fn apply(s: &Status, fb: &mut Feedback) {
    let n = (s.n as usize).min(fb.n as usize);
    if s.ack_seq >= fb.ack_seq {
        fb.ack_seq = s.ack_seq;
        fb.position[..n].copy_from_slice(&s.position[..n]);
        fb.faults[..n].copy_from_slice(&s.faults[..n]);
    }
    fb.replies += 1;
}

impl SerialTransport {
    pub fn open(path: &str, baud: u32, n: usize) -> Result<SerialTransport, StartError> {
        Ok(SerialTransport {
            port: Port::open(path, baud)?,
            path: path.into(),
            n,
            reader: FrameReader::default(),
            last_seq: 0,
        })
    }

    fn read_into(&mut self, fb: &mut Feedback) -> Result<(), LinkError> {
        let mut buf = [0u8; 512];
        loop {
            let got = self.port.recv(&mut buf)?;
            if got == 0 {
                return Ok(());
            }
            self.reader.push(&buf[..got], |m| match m {
                Ok(Message::Status(s)) => apply(&s, fb),
                Ok(_) | Err(_) => fb.bad_replies += 1,
            });
        }
    }
}

impl Transport for SerialTransport {
    fn name(&self) -> &'static str {
        "serial"
    }

    /// Send HELLO and wait (≤ 1 s) for the winches' first status.
    fn start(&mut self) -> Result<Option<[i32; MAX_CABLES]>, StartError> {
        let mut out = [0u8; MAX_FRAME];
        let len = frame::encode(&Message::Hello { n: self.n as u8 }, &mut out);
        let mut fb = Feedback::new(self.n);
        let deadline = Instant::now() + Duration::from_secs(1);
        let mut next_hello = Instant::now();
        while Instant::now() < deadline {
            if Instant::now() >= next_hello {
                self.port
                    .send(&out[..len])
                    .map_err(|e| StartError(format!("{}: {e}", self.path)))?;
                next_hello += Duration::from_millis(200);
            }
            self.read_into(&mut fb)
                .map_err(|e| StartError(format!("{}: {e}", self.path)))?;
            if fb.replies > 0 {
                return Ok(Some(fb.position));
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        Err(StartError(format!(
            "no reply from the winches on {} within 1 s (is `cspr winch-sim` or the controller running there?)",
            self.path
        )))
    }

    #[inline]
    fn send(&mut self, sp: &Setpoint) -> Result<(), LinkError> {
        let mut out = [0u8; MAX_FRAME];
        let len = frame::encode(&Message::Setpoint(*sp), &mut out);
        self.last_seq = sp.seq;
        self.port.send(&out[..len])
    }

    #[inline]
    fn poll(&mut self, fb: &mut Feedback) -> Result<(), LinkError> {
        self.read_into(fb)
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
