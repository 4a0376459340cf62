//! `slcan:PATH`: a serial-line CAN adapter (LAWICEL ASCII protocol,
//! [`crate::protocol::slcan`]) as a [`CanBus`].

use super::canopen::CanBus;
use super::port::Port;
use super::{LinkError, StartError};
use crate::protocol::slcan::{self, CanFrame, Line, LineReader, MAX_LINE, Read};
use std::time::{Duration, Instant};

/// The adapter's CAN bit rate code: `S8` = 1 Mbit/s.
pub const BITRATE_1M: &[u8] = b"S8\r";

/// An slcan adapter on a serial port.
#[derive(Debug)]
pub struct SlcanBus {
    port: Port,
    path: String,
    reader: LineReader,
    /// Adapter errors (BEL) and malformed lines seen.
    pub errors: u64,
}

impl SlcanBus {
    pub fn open(path: &str, baud: u32) -> Result<SlcanBus, StartError> {
        Ok(SlcanBus {
            port: Port::open(path, baud)?,
            path: path.into(),
            reader: LineReader::default(),
            errors: 0,
        })
    }

    fn command(&mut self, cmd: &[u8]) -> Result<(), StartError> {
        let what = String::from_utf8_lossy(&cmd[..cmd.len() - 1]).into_owned();
        self.port
            .send(cmd)
            .map_err(|e| StartError(format!("{}: slcan `{what}`: {e}", self.path)))?;
        let end = Instant::now() + Duration::from_millis(1000);
        let mut buf = [0u8; 256];
        loop {
            let n = self
                .port
                .recv(&mut buf)
                .map_err(|e| StartError(format!("{}: slcan `{what}`: {e}", self.path)))?;
            let mut answer = None;
            self.reader.push(&buf[..n], |r| match r {
                Read::Line(Line::Ok) => answer = answer.or(Some(true)),
                Read::Bell => answer = answer.or(Some(false)),
                _ => {}
            });
            match answer {
                Some(true) => return Ok(()),
                Some(false) => {
                    return Err(StartError(format!(
                        "{}: the slcan adapter refused `{what}`",
                        self.path
                    )));
                }
                None if Instant::now() > end => {
                    return Err(StartError(format!(
                        "{}: no answer from the slcan adapter to `{what}` within 1 s",
                        self.path
                    )));
                }
                None => std::thread::sleep(Duration::from_millis(1)),
            }
        }
    }
}

impl CanBus for SlcanBus {
    fn name(&self) -> &'static str {
        "slcan"
    }

    /// Close (ignoring the answer: the channel may be closed already), set
    /// 1 Mbit/s, open.
    fn open_bus(&mut self) -> Result<(), StartError> {
        let _ = self.command(b"C\r");
        self.command(BITRATE_1M)?;
        self.command(b"O\r")
    }

    #[inline]
    fn send(&mut self, f: &CanFrame) -> Result<(), LinkError> {
        let mut line = [0u8; MAX_LINE];
        let n = slcan::encode(f, &mut line);
        self.port.send(&line[..n])
    }

    #[inline]
    fn recv(&mut self, on: &mut dyn FnMut(CanFrame)) -> Result<(), LinkError> {
        let mut buf = [0u8; 512];
        loop {
            let n = self.port.recv(&mut buf)?;
            if n == 0 {
                return Ok(());
            }
            let errors = &mut self.errors;
            self.reader.push(&buf[..n], |r| match r {
                Read::Line(Line::Frame(f)) => on(f),
                Read::Line(_) => {}
                Read::Malformed | Read::Bell => *errors += 1,
            });
        }
    }

    fn close_bus(&mut self) -> Result<(), StartError> {
        self.port
            .send(b"C\r")
            .and_then(|_| self.port.drain(Duration::from_millis(200)))
            .map_err(|e| StartError(format!("{}: {e}", self.path)))
    }
}
