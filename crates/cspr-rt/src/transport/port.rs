//! A serial device (or pseudo-terminal) opened with `serialport` for its
//! termios setup, then driven with non-blocking `read(2)`/`write(2)` on
//! its descriptor: no waiting and no allocation on the tick path (the
//! crate's own `Read`/`Write` poll first and build boxed errors on timeout).
//! Bytes that do not fit into the OS buffer wait in a fixed queue; a frame
//! that does not fit into the queue either is dropped and reported.

use super::{LinkError, StartError};
use crate::sys;
use std::os::fd::{AsRawFd, RawFd};
use std::time::{Duration, Instant};

const QUEUE: usize = 4096;

/// A non-blocking byte link.
#[derive(Debug)]
pub struct Port {
    // Kept open for the descriptor's lifetime.
    _tty: serialport::TTYPort,
    fd: RawFd,
    queue: Box<[u8; QUEUE]>,
    queued: usize,
}

impl Port {
    /// Open `path` at `baud` (8N1, no flow control), non-blocking.
    pub fn open(path: &str, baud: u32) -> Result<Port, StartError> {
        let tty = serialport::new(path, baud)
            .timeout(Duration::ZERO)
            .open_native()
            .map_err(|e| StartError(format!("opening serial port {path}: {e}")))?;
        Port::from_tty(tty).map_err(|e| StartError(format!("configuring serial port {path}: {e}")))
    }

    /// Wrap an open TTY (e.g. one end of `TTYPort::pair()`).
    pub fn from_tty(tty: serialport::TTYPort) -> std::io::Result<Port> {
        let fd = tty.as_raw_fd();
        sys::set_nonblocking(fd)?;
        Ok(Port {
            _tty: tty,
            fd,
            queue: Box::new([0; QUEUE]),
            queued: 0,
        })
    }

    /// Write queued bytes as far as the OS takes them.
    #[inline]
    pub fn flush_queue(&mut self) -> Result<(), LinkError> {
        while self.queued > 0 {
            match sys::write_fd(self.fd, &self.queue[..self.queued]) {
                Ok(0) => return Err(LinkError::Closed),
                Ok(n) => {
                    self.queue.copy_within(n..self.queued, 0);
                    self.queued -= n;
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return Ok(()),
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(LinkError::from_io(&e)),
            }
        }
        Ok(())
    }

    /// Queue `bytes` (whole or not at all) and write what the OS takes.
    #[inline]
    pub fn send(&mut self, bytes: &[u8]) -> Result<(), LinkError> {
        self.flush_queue()?;
        if self.queued + bytes.len() > QUEUE {
            return Err(LinkError::Busy);
        }
        self.queue[self.queued..self.queued + bytes.len()].copy_from_slice(bytes);
        self.queued += bytes.len();
        self.flush_queue()
    }

    /// Read what has arrived into `buf` (0 when nothing).
    #[inline]
    pub fn recv(&mut self, buf: &mut [u8]) -> Result<usize, LinkError> {
        loop {
            return match sys::read_fd(self.fd, buf) {
                Ok(0) => Err(LinkError::Closed),
                Ok(n) => Ok(n),
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => Ok(0),
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => Err(LinkError::from_io(&e)),
            };
        }
    }

    /// Outside the loop: write everything queued, waiting up to `timeout`.
    pub fn drain(&mut self, timeout: Duration) -> Result<(), LinkError> {
        let end = Instant::now() + timeout;
        loop {
            self.flush_queue()?;
            if self.queued == 0 || Instant::now() > end {
                return Ok(());
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}
