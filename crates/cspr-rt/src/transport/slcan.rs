//! `slcan:PATH`: a serial-line CAN adapter (LAWICEL ASCII protocol,
//! [`crate::protocol::slcan`]) as a [`CanBus`].

use super::canopen::CanBus;
use super::port::Port;
use super::{LinkError, StartError};
use crate::protocol::slcan::{self, CanFrame, Line, LineReader, MAX_LINE, Read};
use std::time::{Duration, Instant};

/// The adapter's bit rate command `Sn\r` for `bit_rate` [bit/s]
/// (`S0` = 10 kbit/s … `S8` = 1 Mbit/s).
pub fn bitrate_command(bit_rate: u32) -> Option<[u8; 3]> {
    let code = crate::transport::canopen::config::BIT_RATES
        .iter()
        .position(|&b| b == bit_rate)?;
    Some([b'S', b'0' + code as u8, b'\r'])
}

/// An slcan adapter on a serial port. Once opened, the CAN channel is
/// closed (`C\r`) by [`CanBus::close_bus`] or, on any other way out
/// (an error, a refusal after start-up, a panic), when dropped.
#[derive(Debug)]
pub struct SlcanBus {
    port: Port,
    path: String,
    reader: LineReader,
    /// The channel is open (`O` sent, `C` not yet).
    open: bool,
    /// Adapter errors (BEL) and malformed lines seen.
    pub errors: u64,
}

impl SlcanBus {
    pub fn open(path: &str, baud: u32) -> Result<SlcanBus, StartError> {
        Ok(SlcanBus {
            port: Port::open(path, baud)?,
            path: path.into(),
            reader: LineReader::default(),
            open: false,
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
    /// the bit rate, open.
    fn open_bus(&mut self, bit_rate: u32) -> Result<(), StartError> {
        let s = bitrate_command(bit_rate).ok_or_else(|| {
            StartError(format!(
                "{}: slcan adapters have no bit rate {bit_rate} bit/s",
                self.path
            ))
        })?;
        let _ = self.command(b"C\r");
        self.command(&s)?;
        self.open = true;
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
        self.open = false;
        self.port
            .send(b"C\r")
            .and_then(|_| self.port.drain(Duration::from_millis(200)))
            .map_err(|e| StartError(format!("{}: {e}", self.path)))
    }
}

impl Drop for SlcanBus {
    fn drop(&mut self) {
        if self.open {
            let _ = self.close_bus();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bit_rate_commands() {
        assert_eq!(bitrate_command(1_000_000), Some(*b"S8\r"));
        assert_eq!(bitrate_command(125_000), Some(*b"S4\r"));
        assert_eq!(bitrate_command(10_000), Some(*b"S0\r"));
        assert_eq!(bitrate_command(333_000), None);
    }

    /// The adapter is closed on a start-up error and when dropped.
    #[test]
    fn closed_on_every_way_out() {
        let (master, slave) = serialport::TTYPort::pair().unwrap();
        let mut adapter = Port::from_tty(master).unwrap();
        use serialport::SerialPort;
        let path = slave.name().unwrap();
        let mut bus = SlcanBus::open(&path, 115_200).unwrap();
        // No bit rate 333 kbit/s: refused before anything is sent.
        assert!(bus.open_bus(333_000).is_err());
        drop(bus);
        let mut buf = [0u8; 64];
        std::thread::sleep(Duration::from_millis(20));
        assert_eq!(adapter.recv(&mut buf).unwrap_or(0), 0);
        // Opened (the "adapter" answers OK to everything), then dropped: `C\r` last.
        let bus = std::thread::spawn(move || {
            let mut bus = SlcanBus::open(&path, 115_200).unwrap();
            bus.open_bus(500_000).map(|_| bus)
        });
        let mut got = Vec::new();
        let end = std::time::Instant::now() + Duration::from_secs(5);
        while !got.ends_with(b"O\r") && std::time::Instant::now() < end {
            let n = adapter.recv(&mut buf).unwrap_or(0);
            for _ in buf[..n].iter().filter(|&&b| b == b'\r') {
                adapter.send(b"\r").unwrap();
            }
            got.extend_from_slice(&buf[..n]);
            std::thread::sleep(Duration::from_millis(1));
        }
        let bus = bus.join().unwrap().unwrap();
        assert_eq!(got, b"C\rS6\rO\r");
        drop(bus);
        std::thread::sleep(Duration::from_millis(20));
        let n = adapter.recv(&mut buf).unwrap_or(0);
        assert_eq!(&buf[..n], b"C\r");
    }
}
