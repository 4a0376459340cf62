//! Rest, confirmed from the drives' feedback. When the commanded motion
//! has come to rest (the end of the plan, or of a stop trajectory), the
//! runner keeps commanding the final position and waits, at most
//! [`RestOptions::timeout_s`], until every winch reports
//!
//! - its rest length within [`RestOptions::tolerance_m`]: `|ρ_reported − ρ_rest| ≤ tol`,
//! - at standstill: over the last [`RestOptions::settle_s`] of fresh
//!   replies its reported length spread by at most `standstill_mps · settle_s`
//!   (one count at least),
//! - and no drive fault or not-ready bit (a faulted drive does not hold
//!   its position under control).
//!
//! Only then is the robot "at rest"; otherwise the run ends in an alarm
//! that names each unconfirmed winch with its reported length and offset.
//! Fixed-size state: no allocation on the tick path.

use crate::transport::{Feedback, fault};
use cspr_core::robot::MAX_CABLES;
use cspr_core::winch::WinchModel;

/// How rest is confirmed (`cspr run --rest-tolerance-mm`, `--standstill-mmps`,
/// `--rest-settle-ms`, `--rest-timeout-s`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestOptions {
    /// Largest |reported − rest| cable length [m].
    pub tolerance_m: f64,
    /// Largest mean cable speed over the settle time [m/s].
    pub standstill_mps: f64,
    /// How long every winch must stay at rest [s].
    pub settle_s: f64,
    /// Longest wait for rest after the commanded motion ended [s].
    pub timeout_s: f64,
}

impl Default for RestOptions {
    fn default() -> Self {
        RestOptions {
            tolerance_m: 0.002,
            standstill_mps: 0.005,
            settle_s: 0.1,
            timeout_s: 2.0,
        }
    }
}

/// Fault bits that keep a winch from confirming rest.
pub const BLOCKING_FAULTS: u8 = fault::DRIVE | fault::NOT_READY;

/// Why a winch is not confirmed at rest.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unconfirmed {
    /// No reply since the motion ended.
    NoFeedback,
    /// Reported length beyond the tolerance.
    Off,
    /// Within the tolerance but still moving.
    Moving,
    /// Reports a drive fault or not ready (bits).
    Fault(u8),
}

/// The rest check's verdict per winch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestState {
    pub n: u8,
    /// Reported length − rest length [m] (last reply).
    pub offset_m: [f64; MAX_CABLES],
    /// Reported length [m] (last reply).
    pub reported_m: [f64; MAX_CABLES],
    /// `None`: at rest (confirmed when [`RestState::confirmed`]).
    pub unconfirmed: [Option<Unconfirmed>; MAX_CABLES],
    /// Every winch stayed at rest for the settle time.
    pub settled: bool,
}

impl RestState {
    pub fn confirmed(&self) -> bool {
        self.settled
            && self.unconfirmed[..self.n as usize]
                .iter()
                .all(Option::is_none)
    }

    /// Largest |offset| [m].
    pub fn max_offset_m(&self) -> f64 {
        self.offset_m[..self.n as usize]
            .iter()
            .fold(0.0, |a, o| a.max(o.abs()))
    }
}

impl std::fmt::Display for RestState {
    /// The unconfirmed winches, e.g. `winch 3 at 1.2340 m, 234.0 mm from its
    /// rest length 1.4680 m`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut first = true;
        for j in 0..self.n as usize {
            let Some(u) = self.unconfirmed[j] else {
                continue;
            };
            if !first {
                write!(f, "; ")?;
            }
            first = false;
            let (r, o) = (self.reported_m[j], self.offset_m[j]);
            match u {
                Unconfirmed::NoFeedback => write!(f, "winch {} sent no reply", j + 1)?,
                Unconfirmed::Off => write!(
                    f,
                    "winch {} at {r:.4} m, {:+.1} mm from its rest length {:.4} m",
                    j + 1,
                    o * 1e3,
                    r - o
                )?,
                Unconfirmed::Moving => write!(
                    f,
                    "winch {} at {r:.4} m ({:+.1} mm) still moving",
                    j + 1,
                    o * 1e3
                )?,
                Unconfirmed::Fault(bits) => write!(
                    f,
                    "winch {} reports a fault (bits {bits:#04x}) at {r:.4} m, {:+.1} mm from rest",
                    j + 1,
                    o * 1e3
                )?,
            }
        }
        Ok(())
    }
}

/// The wait for rest, fed with every tick's feedback.
#[derive(Debug, Clone)]
pub struct RestCheck {
    n: usize,
    winches: [WinchModel; MAX_CABLES],
    rest: [i32; MAX_CABLES],
    tolerance_m: f64,
    band: [i32; MAX_CABLES],
    settle_ticks: u32,
    /// Replies of sequences ≥ this count (sent after the motion ended).
    from_seq: u32,
    last_ack: u32,
    /// The sequence from which every winch has been at rest (0: not yet).
    window_start: u32,
    lo: [i32; MAX_CABLES],
    hi: [i32; MAX_CABLES],
    /// The winches that restarted the window last.
    moving: [bool; MAX_CABLES],
    state: RestState,
}

impl RestCheck {
    /// Set up before the loop (the rest positions come with [`RestCheck::begin`]).
    pub fn new(winches: &[WinchModel], opts: &RestOptions, period_s: f64) -> RestCheck {
        let n = winches.len().min(MAX_CABLES);
        let mut w = [WinchModel::ideal(); MAX_CABLES];
        let mut band = [1; MAX_CABLES];
        for j in 0..n {
            w[j] = winches[j];
            let b = opts.standstill_mps * opts.settle_s / winches[j].metres_per_count;
            band[j] = b.floor().clamp(1.0, f64::from(i32::MAX)) as i32;
        }
        RestCheck {
            n,
            winches: w,
            rest: [0; MAX_CABLES],
            tolerance_m: opts.tolerance_m,
            band,
            settle_ticks: (opts.settle_s / period_s).ceil().max(1.0) as u32,
            from_seq: u32::MAX,
            last_ack: 0,
            window_start: 0,
            lo: [0; MAX_CABLES],
            hi: [0; MAX_CABLES],
            moving: [false; MAX_CABLES],
            state: RestState {
                n: n as u8,
                offset_m: [0.0; MAX_CABLES],
                reported_m: [0.0; MAX_CABLES],
                unconfirmed: [Some(Unconfirmed::NoFeedback); MAX_CABLES],
                settled: false,
            },
        }
    }

    /// The commanded motion ended at `rest` [counts] with setpoint `seq`:
    /// replies to it and later count.
    pub fn begin(&mut self, rest: &[i32; MAX_CABLES], seq: u32) {
        self.rest = *rest;
        self.from_seq = seq;
        self.window_start = 0;
    }

    /// Take in this tick's feedback; true once rest is confirmed.
    #[inline]
    pub fn update(&mut self, fb: &Feedback) -> bool {
        let ack = fb.ack_seq;
        if ack < self.from_seq || ack == self.last_ack {
            return false;
        }
        self.last_ack = ack;
        let mut all_in = true;
        for j in 0..self.n {
            let w = &self.winches[j];
            let p = fb.position[j];
            let reported = w.length_m(p);
            let offset = reported - w.length_m(self.rest[j]);
            self.state.reported_m[j] = reported;
            self.state.offset_m[j] = offset;
            let blocking = fb.faults[j] & BLOCKING_FAULTS;
            let u = if blocking != 0 {
                Some(Unconfirmed::Fault(blocking))
            } else if offset.abs() > self.tolerance_m + w.quantisation_m() {
                Some(Unconfirmed::Off)
            } else {
                None
            };
            if u.is_some() {
                all_in = false;
            }
            self.state.unconfirmed[j] = u;
        }
        if !all_in {
            self.window_start = 0;
            self.state.settled = false;
            return false;
        }
        // Standstill: the spread of each winch since the window started;
        // a winch beyond its band restarts the window (and is "moving").
        let mut moving = [false; MAX_CABLES];
        for j in 0..self.n {
            let p = fb.position[j];
            moving[j] = self.window_start != 0
                && i64::from(p.max(self.hi[j])) - i64::from(p.min(self.lo[j]))
                    > i64::from(self.band[j]);
        }
        if self.window_start == 0 || moving.iter().any(|&m| m) {
            self.moving = moving;
            self.window_start = ack;
            self.lo = fb.position;
            self.hi = fb.position;
        } else {
            for j in 0..self.n {
                self.lo[j] = self.lo[j].min(fb.position[j]);
                self.hi[j] = self.hi[j].max(fb.position[j]);
            }
        }
        let settled = ack - self.window_start >= self.settle_ticks;
        self.state.settled = settled;
        if !settled {
            let any = self.moving.iter().any(|&m| m);
            for j in 0..self.n {
                if self.moving[j] || !any {
                    self.state.unconfirmed[j] = Some(Unconfirmed::Moving);
                }
            }
        }
        settled
    }

    /// The verdict so far (after a timeout: what is not confirmed and why).
    pub fn state(&self) -> &RestState {
        &self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check() -> RestCheck {
        let w = WinchModel {
            metres_per_count: 1e-5,
            ..WinchModel::ideal()
        };
        // 2 mm = 200 counts, band 5 mm/s · 0.1 s = 50 counts, 0.1 s = 50 ticks.
        let mut c = RestCheck::new(&[w, w], &RestOptions::default(), 0.002);
        let mut rest = [0; MAX_CABLES];
        rest[..2].copy_from_slice(&[1000, -1000]);
        c.begin(&rest, 10);
        c
    }

    fn fb(seq: u32, p: [i32; 2], faults: [u8; 2]) -> Feedback {
        let mut f = Feedback::new(2);
        f.ack_seq = seq;
        f.position[..2].copy_from_slice(&p);
        f.faults[..2].copy_from_slice(&faults);
        f
    }

    #[test]
    fn confirmed_after_the_settle_time_at_rest() {
        let mut c = check();
        // Replies to setpoints before the end do not count.
        assert!(!c.update(&fb(9, [1000, -1000], [0, 0])));
        assert_eq!(c.state().unconfirmed[0], Some(Unconfirmed::NoFeedback));
        for seq in 10..60 {
            assert!(!c.update(&fb(seq, [1000 + (seq % 2) as i32, -1100], [0, 0])));
        }
        assert!(c.update(&fb(60, [1000, -1100], [0, 0])));
        assert!(c.state().confirmed());
        assert!((c.state().offset_m[1] + 0.001).abs() < 1e-12);
    }

    #[test]
    fn off_moving_and_faulted_winches_are_named() {
        let mut c = check();
        for seq in 10..60 {
            // Winch 2 creeps 2 counts per tick (10 mm/s): inside the
            // tolerance, never at standstill.
            assert!(!c.update(&fb(seq, [1000, -1000 + 2 * (seq - 10) as i32], [0, 0])));
        }
        let s = *c.state();
        assert!(!s.confirmed());
        assert_eq!(s.unconfirmed[0], None);
        assert_eq!(s.unconfirmed[1], Some(Unconfirmed::Moving));
        for seq in 200..260 {
            c.update(&fb(seq, [1000, -700], [0, 0]));
        }
        assert_eq!(c.state().unconfirmed[1], Some(Unconfirmed::Off));
        assert!(
            c.state().to_string().contains("winch 2 at "),
            "{}",
            c.state()
        );
        assert!(
            c.state()
                .to_string()
                .contains("+3.0 mm from its rest length"),
            "{}",
            c.state()
        );
        for seq in 260..400 {
            assert!(!c.update(&fb(seq, [1000, -1000], [fault::DRIVE, 0])));
        }
        assert_eq!(
            c.state().unconfirmed[0],
            Some(Unconfirmed::Fault(fault::DRIVE))
        );
        assert_eq!(c.state().unconfirmed[1], None);
    }
}
