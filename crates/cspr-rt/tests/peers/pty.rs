//! The pty side every peer shares: a pseudo-terminal pair whose master end a
//! thread owns; the slave's path is what the code under test opens.

use serialport::{SerialPort, TTYPort};
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What a peer's thread does with the master end of its pty.
pub trait Device: Send + 'static {
    /// Bytes arrived (`now` since the peer started); answer into `out`.
    fn on_bytes(&mut self, bytes: &[u8], now: Duration, out: &mut Vec<u8>);
    /// Called about every millisecond (timers: heartbeats, lags, delays).
    fn poll(&mut self, now: Duration, out: &mut Vec<u8>);
    /// Whether the slave end is open (`false` while nobody has it open).
    fn link(&mut self, _open: bool, _now: Duration) {}
}

/// A running peer: its pty path, its shared state, its thread.
#[derive(Debug)]
pub struct Peer<D: Device> {
    path: String,
    state: Arc<Mutex<D>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl<D: Device> Peer<D> {
    /// Open a pty pair and serve `device` on its master end. The slave end
    /// is closed here: the code under test opens it by [`Peer::path`].
    pub fn spawn(device: D) -> Self {
        let (mut master, slave) = TTYPort::pair().expect("opening a pseudo-terminal pair");
        let path = slave.name().expect("pty slave has a path");
        drop(slave);
        master
            .set_timeout(Duration::from_millis(1))
            .expect("pty timeout");
        let state = Arc::new(Mutex::new(device));
        let stop = Arc::new(AtomicBool::new(false));
        let (st, sp) = (state.clone(), stop.clone());
        let thread = std::thread::spawn(move || serve(&mut master, &st, &sp));
        Peer {
            path,
            state,
            stop,
            thread: Some(thread),
        }
    }

    /// The pty path to give the code under test (`--port`, `serial:PATH`).
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Lock the peer's state (its options and everything it recorded).
    pub fn state(&self) -> MutexGuard<'_, D> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Stop the thread (closing the master end); the state stays readable.
    pub fn stop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl<D: Device> Drop for Peer<D> {
    fn drop(&mut self) {
        self.stop();
    }
}

fn serve<D: Device>(master: &mut TTYPort, state: &Mutex<D>, stop: &AtomicBool) {
    let start = Instant::now();
    let mut buf = [0u8; 4096];
    let mut out = Vec::new();
    let mut open = false;
    let mut last_poll = Duration::ZERO;
    while !stop.load(Ordering::SeqCst) {
        let got = master.read(&mut buf);
        let now = start.elapsed();
        let mut dev = state.lock().unwrap_or_else(|e| e.into_inner());
        match got {
            Ok(n) if n > 0 => {
                if !open {
                    open = true;
                    dev.link(true, now);
                }
                dev.on_bytes(&buf[..n], now, &mut out);
            }
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {
                if !open {
                    open = true;
                    dev.link(true, now);
                }
            }
            Err(_) => {
                // No slave open (EIO / hang-up): wait for the code under test.
                if open {
                    open = false;
                    dev.link(false, now);
                }
                drop(dev);
                std::thread::sleep(Duration::from_millis(1));
                continue;
            }
        }
        if now.saturating_sub(last_poll) >= Duration::from_micros(500) || !out.is_empty() {
            dev.poll(now, &mut out);
            last_poll = now;
        }
        drop(dev);
        if !out.is_empty() {
            let mut rest = &out[..];
            let deadline = Instant::now() + Duration::from_millis(200);
            while !rest.is_empty() && Instant::now() < deadline {
                match master.write(rest) {
                    Ok(n) => rest = &rest[n..],
                    Err(_) => break,
                }
            }
            out.clear();
        }
    }
}
