//! The pty side every peer shares: a pseudo-terminal pair whose master end a
//! thread owns; the slave's path is what the code under test opens.
//!
//! The thread keeps its own slave descriptor open for its whole life: on
//! Linux the last close of the slave hangs the pty up, and `serialport`'s read
//! then reports the hang-up before the bytes still queued (a host's last
//! frames, written just before it exits, would be lost). The cost: a peer
//! cannot tell when the code under test closes the port.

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
    /// `true` once the device has gone away (cable pulled): 50 ms later
    /// (time for the host to read the last answers) the thread closes both
    /// ends of the pty, so the code under test sees the link fail (hang-up,
    /// EIO).
    fn hung_up(&self) -> bool {
        false
    }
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
    /// Open a pty pair and serve `device` on its master end; the code under
    /// test opens the slave end by [`Peer::path`].
    pub fn spawn(device: D) -> Self {
        let (mut master, slave) = TTYPort::pair().expect("opening a pseudo-terminal pair");
        let path = slave.name().expect("pty slave has a path");
        master
            .set_timeout(Duration::from_millis(1))
            .expect("pty timeout");
        let state = Arc::new(Mutex::new(device));
        let stop = Arc::new(AtomicBool::new(false));
        let (st, sp) = (state.clone(), stop.clone());
        let thread = std::thread::spawn(move || {
            serve(&mut master, &st, &sp);
            drop(slave);
        });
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

    /// Stop the thread (closing the master end) after it has read what is
    /// still in the pty (until 20 ms without bytes, at most 1 s); the state
    /// stays readable.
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
    let mut last_poll = Duration::ZERO;
    let mut last_bytes = Duration::ZERO;
    let mut stop_at: Option<Duration> = None;
    let mut hang_up_at: Option<Duration> = None;
    loop {
        let got = master.read(&mut buf);
        let now = start.elapsed();
        if stop_at.is_none() && stop.load(Ordering::SeqCst) {
            stop_at = Some(now);
        }
        let mut dev = state.lock().unwrap_or_else(|e| e.into_inner());
        match got {
            Ok(n) if n > 0 => {
                last_bytes = now;
                dev.on_bytes(&buf[..n], now, &mut out);
            }
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(_) => {
                drop(dev);
                std::thread::sleep(Duration::from_millis(1));
                continue;
            }
        }
        if let Some(t) = stop_at
            && (now.saturating_sub(last_bytes) >= Duration::from_millis(20)
                || now.saturating_sub(t) >= Duration::from_secs(1))
        {
            break;
        }
        if now.saturating_sub(last_poll) >= Duration::from_micros(500) || !out.is_empty() {
            dev.poll(now, &mut out);
            last_poll = now;
        }
        let hung_up = dev.hung_up();
        drop(dev);
        if !out.is_empty() {
            // Bounded: nobody reading (the slave's queue full) drops the rest.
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
        if hung_up {
            // 50 ms for the host to read the last answers, then the link goes.
            let at = *hang_up_at.get_or_insert(now + Duration::from_millis(50));
            if now >= at {
                break;
            }
        }
    }
}
