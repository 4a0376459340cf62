//! `cspr winch-sim`: winches on a pseudo-terminal. It speaks cspr's serial
//! protocol, or slcan with CiA 402 drives behind it (node = cable number)
//! that start from factory settings ([`canopen`]: no heartbeat, predefined
//! PDOs, event-driven transmission, several SYNCs per state change),
//! models each drive's speed and acceleration limits ([`Drive`]), reports
//! positions, and injects faults on request: drop the link after N
//! frames, delay replies, report a drive fault, corrupt a reply, stall a
//! winch silently, report a wrong winch count.

pub(crate) mod canopen;

use crate::drive::Drive;
use crate::protocol::cia402;
use crate::protocol::frame::{self, FrameReader, MAX_FRAME, Message, Status};
use crate::protocol::slcan::{self, CanFrame, Line, LineReader, MAX_LINE, Read};
use crate::transport::fault;
use crate::transport::port::Port;
pub(crate) use canopen::Network;
use cspr_core::robot::MAX_CABLES;
use serialport::SerialPort;
use std::collections::VecDeque;
use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// What the emulator speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Protocol {
    Serial,
    Slcan,
}

/// Faults to inject.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Faults {
    /// Close the link after this many setpoints (serial) or SYNCs (CAN).
    pub drop_after: Option<u64>,
    /// Hold every reply this long.
    pub delay: Option<Duration>,
    /// Latch a drive fault on this winch (from 1) after this many setpoints/SYNCs.
    pub fault_after: Option<(u64, usize)>,
    /// Corrupt the reply to this setpoint/SYNC (one flipped byte).
    pub corrupt_at: Option<u64>,
    /// This winch (from 1) stops moving after this many setpoints/SYNCs,
    /// silently: no fault bit, it keeps answering with its stuck position.
    pub stall_after: Option<(u64, usize)>,
    /// Serial: every STATUS claims this many winches (the positions of the
    /// first ones; a wrong count, as from a misconfigured controller).
    pub status_cables: Option<usize>,
}

/// Emulator settings.
#[derive(Debug, Clone)]
pub struct Options {
    pub protocol: Protocol,
    pub n: usize,
    /// Start positions [counts].
    pub initial: Vec<i32>,
    /// Limits [counts/s], [counts/s²].
    pub max_speed: Vec<f64>,
    pub max_accel: Vec<f64>,
    /// Tick period assumed for CAN (which carries no timestamps) [s].
    pub can_period_s: f64,
    /// SYNCs each CiA 402 state transition takes (CAN).
    pub state_syncs: u32,
    pub faults: Faults,
    /// Write every setpoint received as CSV (`seq,t_us,flags,p1..pn`) here at exit.
    pub record: Option<PathBuf>,
    /// Exit at the end of the first session (BYE / slcan close).
    pub once: bool,
}

impl Options {
    /// `n` winches at count 0, no limits, no faults, no record, serving
    /// sessions until killed.
    pub fn new(protocol: Protocol, n: usize) -> Options {
        Options {
            protocol,
            n,
            initial: vec![0; n],
            max_speed: vec![f64::INFINITY; n],
            max_accel: vec![f64::INFINITY; n],
            can_period_s: 0.002,
            state_syncs: 3,
            faults: Faults::default(),
            record: None,
            once: false,
        }
    }
}

/// How the emulator ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// The host ended the session.
    SessionEnded,
    /// The injected link drop happened.
    LinkDropped,
}

/// A running emulator (one pty pair).
#[derive(Debug)]
pub struct Emulator {
    opts: Options,
    master: Port,
    _slave: serialport::TTYPort,
    path: String,
    drives: [Drive; MAX_CABLES],
    frames: u64,
    received: Vec<(u32, u64, u8, [i32; MAX_CABLES])>,
    delayed: VecDeque<(Instant, Vec<u8>)>,
}

impl Emulator {
    /// Open a pseudo-terminal pair; [`Emulator::path`] is the end to give `cspr run`.
    pub fn open(opts: Options) -> Result<Emulator, String> {
        let (master, slave) =
            serialport::TTYPort::pair().map_err(|e| format!("opening a pseudo-terminal: {e}"))?;
        let path = slave
            .name()
            .ok_or("the pseudo-terminal has no name")?
            .to_string();
        let master = Port::from_tty(master).map_err(|e| format!("configuring the pty: {e}"))?;
        let mut drives = [Drive::new(0, f64::INFINITY, f64::INFINITY); MAX_CABLES];
        for (j, d) in drives.iter_mut().enumerate().take(opts.n) {
            *d = Drive::new(
                opts.initial.get(j).copied().unwrap_or(0),
                opts.max_speed.get(j).copied().unwrap_or(f64::INFINITY),
                opts.max_accel.get(j).copied().unwrap_or(f64::INFINITY),
            );
        }
        Ok(Emulator {
            opts,
            master,
            _slave: slave,
            path,
            drives,
            frames: 0,
            received: Vec::new(),
            delayed: VecDeque::new(),
        })
    }

    pub fn path(&self) -> &str {
        &self.path
    }

    fn reply(&mut self, mut bytes: Vec<u8>) -> Result<(), String> {
        if self.opts.faults.corrupt_at == Some(self.frames) && bytes.len() > 2 {
            bytes[1] ^= 0x5A;
            if bytes[1] == 0 {
                bytes[1] = 0x01;
            }
        }
        match self.opts.faults.delay {
            Some(d) => {
                self.delayed.push_back((Instant::now() + d, bytes));
                Ok(())
            }
            None => self.write(&bytes),
        }
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), String> {
        self.master
            .send(bytes)
            .or_else(|_| {
                self.master.drain(Duration::from_millis(100))?;
                self.master.send(bytes)
            })
            .map_err(|e| format!("writing to the pty: {e}"))
    }

    fn flush_delayed(&mut self) -> Result<(), String> {
        while self
            .delayed
            .front()
            .is_some_and(|(t, _)| *t <= Instant::now())
        {
            if let Some((_, b)) = self.delayed.pop_front() {
                self.write(&b)?;
            }
        }
        Ok(())
    }

    /// Count one setpoint/SYNC and apply the injected faults due; true
    /// when the link must drop now.
    fn count_frame(&mut self) -> bool {
        self.frames += 1;
        if let Some((after, cable)) = self.opts.faults.fault_after
            && self.frames > after
            && (1..=self.opts.n).contains(&cable)
        {
            self.drives[cable - 1].faults |= fault::DRIVE;
        }
        self.opts.faults.drop_after.is_some_and(|d| self.frames > d)
    }

    /// Whether winch `j` (from 0) is stalled now.
    fn stalled(&self, j: usize) -> bool {
        self.opts
            .faults
            .stall_after
            .is_some_and(|(after, cable)| self.frames > after && cable == j + 1)
    }

    fn status(&self, ack_seq: u32, t_us: u64) -> Vec<u8> {
        let n = self
            .opts
            .faults
            .status_cables
            .unwrap_or(self.opts.n)
            .min(MAX_CABLES);
        let mut s = Status {
            ack_seq,
            t_us,
            n: n as u8,
            position: [0; MAX_CABLES],
            faults: [0; MAX_CABLES],
        };
        for j in 0..self.opts.n {
            s.position[j] = self.drives[j].reported();
            s.faults[j] = self.drives[j].faults;
        }
        let mut out = [0u8; MAX_FRAME];
        let len = frame::encode(&Message::Status(s), &mut out);
        out[..len].to_vec()
    }

    /// Serve until the session ends (with `once`) or the injected drop.
    pub fn run(mut self) -> Result<End, String> {
        let end = match self.opts.protocol {
            Protocol::Serial => self.serve_serial(),
            Protocol::Slcan => self.serve_slcan(),
        };
        self.write_record()?;
        end
    }

    fn read(&mut self, buf: &mut [u8]) -> Result<usize, String> {
        match self.master.recv(buf) {
            Ok(n) => Ok(n),
            // No process has the other end open (yet): nothing to read.
            Err(crate::transport::LinkError::Closed) => Ok(0),
            Err(e) => Err(format!("reading the pty: {e}")),
        }
    }

    fn serve_serial(&mut self) -> Result<End, String> {
        let mut reader = FrameReader::default();
        let mut buf = [0u8; 1024];
        let mut last_t_us: Option<u64> = None;
        loop {
            self.flush_delayed()?;
            let n = self.read(&mut buf)?;
            if n == 0 {
                std::thread::sleep(Duration::from_micros(200));
                continue;
            }
            let mut msgs = Vec::new();
            let mut bad = 0u32;
            reader.push(&buf[..n], |m| match m {
                Ok(m) => msgs.push(m),
                Err(_) => bad += 1,
            });
            if bad > 0 {
                for d in self.drives.iter_mut().take(self.opts.n) {
                    d.faults |= fault::CRC;
                }
            }
            for m in msgs {
                match m {
                    Message::Hello { .. } => {
                        last_t_us = None;
                        let s = self.status(0, 0);
                        self.write(&s)?;
                    }
                    Message::Setpoint(sp) => {
                        if self.count_frame() {
                            return Ok(End::LinkDropped);
                        }
                        let dt = last_t_us.map_or(0.0, |t| sp.t_us.saturating_sub(t) as f64 * 1e-6);
                        last_t_us = Some(sp.t_us);
                        for j in 0..self.opts.n {
                            if last_t_us.is_some() && dt > 0.0 && !self.stalled(j) {
                                self.drives[j].step(sp.position[j], dt);
                            }
                        }
                        self.received.push((sp.seq, sp.t_us, sp.flags, sp.position));
                        let s = self.status(sp.seq, sp.t_us);
                        self.reply(s)?;
                    }
                    Message::Bye { .. } => {
                        if self.opts.once {
                            self.drain_delayed()?;
                            return Ok(End::SessionEnded);
                        }
                    }
                    Message::Status(_) => {}
                }
            }
        }
    }

    fn drain_delayed(&mut self) -> Result<(), String> {
        while let Some((t, b)) = self.delayed.pop_front() {
            let now = Instant::now();
            if t > now {
                std::thread::sleep(t - now);
            }
            self.write(&b)?;
        }
        Ok(())
    }

    fn can(&mut self, f: &CanFrame) -> Result<(), String> {
        let mut line = [0u8; MAX_LINE];
        let n = slcan::encode(f, &mut line);
        self.reply(line[..n].to_vec())
    }

    fn serve_slcan(&mut self) -> Result<End, String> {
        let n = self.opts.n;
        let mut reader = LineReader::default();
        let mut buf = [0u8; 1024];
        let mut open = false;
        let mut net = Network::new(&self.drives[..n], self.opts.state_syncs);
        let mut last_heartbeat = vec![Instant::now(); n];
        let mut syncs = 0u32;
        let mut out = Vec::new();
        loop {
            self.flush_delayed()?;
            if open {
                for (j, d) in net.nodes.iter().enumerate() {
                    let every = Duration::from_millis(u64::from(d.heartbeat_ms));
                    if d.heartbeat_ms > 0 && last_heartbeat[j].elapsed() >= every {
                        last_heartbeat[j] = Instant::now();
                        self.can(&cia402::heartbeat_frame(d.node, d.nmt))?;
                    }
                }
            }
            let got = self.read(&mut buf)?;
            if got == 0 {
                std::thread::sleep(Duration::from_micros(200));
                continue;
            }
            let mut lines = Vec::new();
            reader.push(&buf[..got], |r| lines.push(r));
            for r in lines {
                let line = match r {
                    Read::Line(l) => l,
                    Read::Malformed | Read::Bell => {
                        self.write(b"\x07")?;
                        continue;
                    }
                };
                match line {
                    Line::Command(b'S', Some(0..=8)) if !open => self.write(b"\r")?,
                    Line::Command(b'O', None) if !open => {
                        open = true;
                        self.write(b"\r")?;
                        net.boot(&mut out);
                        for f in std::mem::take(&mut out) {
                            self.can(&f)?;
                        }
                    }
                    Line::Command(b'C', None) if open => {
                        self.write(b"\r")?;
                        // The end of the session, also of one refused
                        // before its first SYNC: `--once` ends here.
                        if self.opts.once {
                            self.drain_delayed()?;
                            return Ok(End::SessionEnded);
                        }
                        open = false;
                    }
                    Line::Command(..) | Line::Ok | Line::Queued => self.write(b"\x07")?,
                    Line::Frame(_) if !open => self.write(b"\x07")?,
                    Line::Frame(f) => {
                        self.write(b"z\r")?;
                        out.clear();
                        if net.on_frame(&f, &self.drives[..n], &mut out) {
                            syncs += 1;
                            // A stalled drive does not move (and raises no bit).
                            let mut held = [None; MAX_CABLES];
                            for (j, h) in held.iter_mut().enumerate().take(n) {
                                *h = self.stalled(j).then_some(Drive {
                                    velocity: 0.0,
                                    ..self.drives[j]
                                });
                            }
                            let stepped =
                                net.sync_step(&mut self.drives[..n], self.opts.can_period_s);
                            for (d, h) in self.drives.iter_mut().zip(held) {
                                *d = h.unwrap_or(*d);
                            }
                            if stepped {
                                if self.count_frame() {
                                    return Ok(End::LinkDropped);
                                }
                                let mut pos = [0; MAX_CABLES];
                                for (p, d) in pos.iter_mut().zip(&net.nodes) {
                                    *p = d.target;
                                }
                                self.received.push((syncs, 0, 0, pos));
                            }
                            net.sync_reply(&mut self.drives[..n], &mut out);
                        }
                        for reply in std::mem::take(&mut out) {
                            self.can(&reply)?;
                        }
                    }
                }
            }
        }
    }

    fn write_record(&self) -> Result<(), String> {
        let Some(path) = &self.opts.record else {
            return Ok(());
        };
        let mut out = String::from("seq,t_us,flags");
        for j in 1..=self.opts.n {
            out.push_str(&format!(",p{j}"));
        }
        out.push('\n');
        for (seq, t, flags, p) in &self.received {
            out.push_str(&format!("{seq},{t},{flags}"));
            for pj in &p[..self.opts.n] {
                out.push_str(&format!(",{pj}"));
            }
            out.push('\n');
        }
        std::fs::File::create(path)
            .and_then(|mut f| f.write_all(out.as_bytes()))
            .map_err(|e| format!("writing {}: {e}", path.display()))
    }
}
