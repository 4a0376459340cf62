//! A winch controller speaking the serial protocol of docs/protocol.md §1.
//!
//! Sans-IO core ([`SerialWinch`]: bytes in, bytes out, `now` given) served on
//! a pty by [`start`]. Each winch's position follows its last commanded
//! position with a first-order lag (`lag_s`) and an optional rate limit
//! (`max_speed_counts_s`), in wall-clock time, also between setpoints.

use super::pty::{Device, Peer};
use super::wire::{self, FrameError, SerialFrame, Setpoint, Status};
use std::time::Duration;

/// When a scripted misbehaviour begins.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Trigger {
    /// From the `n`-th SETPOINT received on (its STATUS already shows it);
    /// `AfterSetpoints(0)` is from the start, HELLO replies included.
    AfterSetpoints(u64),
    /// This long after the first SETPOINT arrived.
    AfterTime(Duration),
}

/// How the peer answers HELLO.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hello {
    /// A STATUS with `ack_seq = 0` and the positions (the documented answer).
    Answer,
    /// No answer at all.
    Silent,
    /// The winches speak another protocol version: every frame they send
    /// carries this version byte, and they drop version-1 SETPOINTs (HELLO is
    /// still answered, in their version, so the host can tell).
    Version(u8),
    /// Answer with fault bit NOT_READY (0x20) on every winch.
    NotReady,
}

/// Options of the serial winch peer. `Default` is a healthy 3-winch set.
#[derive(Debug, Clone, PartialEq)]
pub struct SerialWinchOptions {
    /// Start positions [counts]; their count is the number of winches.
    pub initial_counts: Vec<i32>,
    /// First-order lag time constant of each winch [s] (0 = exact).
    pub lag_s: f64,
    /// Rate limit [counts/s] (`None` = unlimited).
    pub max_speed_counts_s: Option<f64>,
    pub hello: Hello,
    /// `(winch index from 0, trigger)`: its position freezes silently.
    pub stall: Option<(usize, Trigger)>,
    /// `(winch index, trigger, fault bits)`: the bits are raised (latched)
    /// and the winch stops following.
    pub fault: Option<(usize, Trigger, u8)>,
    /// `(trigger, n)`: STATUS carries `n` winches instead (fewer: the first
    /// `n`; more: extra winches at 0 without faults).
    pub wrong_count: Option<(Trigger, u8)>,
    /// Replies to these SETPOINT seqs (0 = every HELLO reply) go out with a
    /// flipped CRC byte.
    pub corrupt_replies: Vec<u32>,
    /// Set fault bit CRC (0x10) in the next STATUS after a bad frame, as
    /// docs/protocol.md says of the emulator.
    pub crc_bit_on_bad_frame: bool,
    /// Hold every reply this long.
    pub reply_delay: Duration,
    /// From this trigger on, STATUS acknowledges `seq − 1` instead of `seq`.
    pub wrong_ack: Option<Trigger>,
    /// From this trigger on, STATUS says one winch more in `n` than it carries
    /// (a length that disagrees with `n`; the CRC is right).
    pub wrong_length: Option<Trigger>,
    /// After this many SETPOINTs (the last one answered) the winches go away:
    /// the pty is closed (link lost).
    pub hang_up_after: Option<u64>,
}

impl Default for SerialWinchOptions {
    fn default() -> Self {
        SerialWinchOptions {
            initial_counts: vec![0; 3],
            lag_s: 0.005,
            max_speed_counts_s: None,
            hello: Hello::Answer,
            stall: None,
            fault: None,
            wrong_count: None,
            corrupt_replies: Vec::new(),
            crc_bit_on_bad_frame: true,
            reply_delay: Duration::ZERO,
            wrong_ack: None,
            wrong_length: None,
            hang_up_after: None,
        }
    }
}

/// A SETPOINT as received, with its arrival time since the peer started.
#[derive(Debug, Clone, PartialEq)]
pub struct ReceivedSetpoint {
    pub at: Duration,
    pub setpoint: Setpoint,
    /// Each winch's (rounded) position when it arrived.
    pub actual: Vec<i32>,
}

/// Everything the peer saw and did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SerialRecord {
    /// Every HELLO: arrival time and its `n`.
    pub hellos: Vec<(Duration, u8)>,
    pub setpoints: Vec<ReceivedSetpoint>,
    /// BYE: arrival time and its `seq`.
    pub byes: Vec<(Duration, u32)>,
    /// Dropped frames and why; frames of unknown type are `Err(None)`.
    pub bad_frames: Vec<(Duration, Option<FrameError>)>,
    /// Every STATUS sent (as decoded before any corruption).
    pub statuses: Vec<(Duration, Status)>,
}

/// The winch set (sans-IO): feed it bytes and time, it answers.
#[derive(Debug)]
pub struct SerialWinch {
    pub options: SerialWinchOptions,
    pub record: SerialRecord,
    pos: Vec<f64>,
    target: Vec<f64>,
    faults: Vec<u8>,
    stalled: Vec<bool>,
    pending_crc: bool,
    last_update: Option<Duration>,
    first_setpoint_at: Option<Duration>,
    rx: Vec<u8>,
    delayed: Vec<(Duration, Vec<u8>)>,
}

impl SerialWinch {
    pub fn new(options: SerialWinchOptions) -> Self {
        let n = options.initial_counts.len();
        let pos: Vec<f64> = options
            .initial_counts
            .iter()
            .map(|&c| f64::from(c))
            .collect();
        SerialWinch {
            target: pos.clone(),
            pos,
            faults: vec![0; n],
            stalled: vec![false; n],
            pending_crc: false,
            last_update: None,
            first_setpoint_at: None,
            rx: Vec::new(),
            delayed: Vec::new(),
            record: SerialRecord::default(),
            options,
        }
    }

    /// Current (rounded) positions [counts].
    pub fn positions(&self) -> Vec<i32> {
        self.pos.iter().map(|p| p.round() as i32).collect()
    }

    fn active(&self, t: Trigger, now: Duration) -> bool {
        match t {
            Trigger::AfterSetpoints(n) => self.record.setpoints.len() as u64 >= n,
            Trigger::AfterTime(d) => self.first_setpoint_at.is_some_and(|t0| now >= t0 + d),
        }
    }

    /// Advance the winches to `now` and latch triggered misbehaviours.
    fn update(&mut self, now: Duration) {
        if let Some((w, t)) = self.options.stall
            && w < self.stalled.len()
            && self.active(t, now)
        {
            self.stalled[w] = true;
        }
        if let Some((w, t, bits)) = self.options.fault
            && w < self.faults.len()
            && self.active(t, now)
            && self.faults[w] & bits != bits
        {
            self.faults[w] |= bits;
            self.stalled[w] = true;
        }
        let dt = self
            .last_update
            .map_or(0.0, |t| now.saturating_sub(t).as_secs_f64());
        self.last_update = Some(now);
        for w in 0..self.pos.len() {
            if self.stalled[w] {
                continue;
            }
            let err = self.target[w] - self.pos[w];
            let mut step = if self.options.lag_s > 0.0 {
                err * (1.0 - (-dt / self.options.lag_s).exp())
            } else {
                err
            };
            if let Some(v) = self.options.max_speed_counts_s {
                step = step.clamp(-v * dt, v * dt);
            }
            self.pos[w] += step;
        }
    }

    fn status(&mut self, ack_seq: u32, t_us: u64, now: Duration) -> Status {
        let mut positions = self.positions();
        let mut faults = self.faults.clone();
        if self.pending_crc {
            self.pending_crc = false;
            for f in &mut faults {
                *f |= wire::FAULT_CRC;
            }
        }
        if self.options.hello == Hello::NotReady && ack_seq == 0 {
            for f in &mut faults {
                *f |= wire::FAULT_NOT_READY;
            }
        }
        if let Some((t, n)) = self.options.wrong_count
            && self.active(t, now)
        {
            positions.resize(n as usize, 0);
            faults.resize(n as usize, 0);
        }
        Status {
            ack_seq,
            t_us,
            positions,
            faults,
        }
    }

    fn send(&mut self, st: Status, now: Duration, out: &mut Vec<u8>) {
        let version = match self.options.hello {
            Hello::Version(v) => v,
            _ => wire::SERIAL_VERSION,
        };
        let mut payload = wire::status_payload(&st);
        if let Some(t) = self.options.wrong_length
            && self.active(t, now)
        {
            payload[12] += 1;
        }
        let mut frame = wire::serial_frame(version, wire::TYPE_STATUS, &payload);
        if self.options.corrupt_replies.contains(&st.ack_seq) {
            // Re-encode with a wrong CRC so that the frame decodes (COBS)
            // but fails the check.
            let mut raw = vec![version, wire::TYPE_STATUS];
            raw.extend_from_slice(&payload);
            let crc = wire::crc16(&raw) ^ 0x5A5A;
            raw.extend_from_slice(&crc.to_le_bytes());
            frame = wire::cobs_encode(&raw);
            frame.push(0);
        }
        self.record.statuses.push((now, st));
        if self.options.reply_delay.is_zero() {
            out.extend_from_slice(&frame);
        } else {
            self.delayed.push((now + self.options.reply_delay, frame));
        }
    }

    fn bad(&mut self, now: Duration, why: Option<FrameError>) {
        self.record.bad_frames.push((now, why));
        if self.options.crc_bit_on_bad_frame {
            self.pending_crc = true;
        }
    }

    fn on_frame(&mut self, f: SerialFrame, now: Duration, out: &mut Vec<u8>) {
        if self.hung_up() {
            return; // gone: the pty closes shortly
        }
        match f.kind {
            wire::TYPE_HELLO if f.payload.len() == 1 => {
                self.record.hellos.push((now, f.payload[0]));
                if self.options.hello != Hello::Silent {
                    let st = self.status(0, 0, now);
                    self.send(st, now, out);
                }
            }
            wire::TYPE_SETPOINT => {
                if let Hello::Version(_) = self.options.hello {
                    return self.bad(now, Some(FrameError::Version(wire::SERIAL_VERSION)));
                }
                let Some(sp) = wire::parse_setpoint(&f.payload) else {
                    return self.bad(now, Some(FrameError::TooShort));
                };
                self.first_setpoint_at.get_or_insert(now);
                let actual = self.positions();
                for (w, &p) in sp.positions.iter().enumerate().take(self.target.len()) {
                    self.target[w] = f64::from(p);
                }
                let (mut seq, t_us) = (sp.seq, sp.t_us);
                self.record.setpoints.push(ReceivedSetpoint {
                    at: now,
                    setpoint: sp,
                    actual,
                });
                self.update(now);
                if let Some(t) = self.options.wrong_ack
                    && self.active(t, now)
                {
                    seq = seq.wrapping_sub(1);
                }
                let st = self.status(seq, t_us, now);
                self.send(st, now, out);
            }
            wire::TYPE_BYE if f.payload.len() == 4 => {
                let seq = u32::from_le_bytes(f.payload[..4].try_into().unwrap());
                self.record.byes.push((now, seq));
            }
            _ => self.bad(now, None),
        }
    }
}

impl Device for SerialWinch {
    fn on_bytes(&mut self, bytes: &[u8], now: Duration, out: &mut Vec<u8>) {
        self.update(now);
        for &b in bytes {
            if b != 0 {
                self.rx.push(b);
                if self.rx.len() > 300 {
                    // Longer than any message: noise without a delimiter.
                    self.rx.clear();
                    self.bad(now, Some(FrameError::TooShort));
                }
                continue;
            }
            let enc = std::mem::take(&mut self.rx);
            if enc.is_empty() {
                continue;
            }
            match wire::parse_serial_frame(&enc, wire::SERIAL_VERSION) {
                Ok(f) => self.on_frame(f, now, out),
                Err(e) => self.bad(now, Some(e)),
            }
        }
    }

    fn hung_up(&self) -> bool {
        self.options
            .hang_up_after
            .is_some_and(|n| self.record.setpoints.len() as u64 >= n)
    }

    fn poll(&mut self, now: Duration, out: &mut Vec<u8>) {
        self.update(now);
        let (due, later): (Vec<_>, Vec<_>) = std::mem::take(&mut self.delayed)
            .into_iter()
            .partition(|(t, _)| *t <= now);
        self.delayed = later;
        for (_, f) in due {
            out.extend_from_slice(&f);
        }
    }
}

/// Start a serial winch peer on a new pty.
pub fn start(options: SerialWinchOptions) -> Peer<SerialWinch> {
    Peer::spawn(SerialWinch::new(options))
}
