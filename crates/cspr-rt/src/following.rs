//! Following-error supervision (the idea of CiA 402's following error
//! window 0x6065 and time-out 0x6066, applied by the host to every medium).
//!
//! Each tick the runner records the positions it commanded under the
//! tick's sequence number. When the winches acknowledge a sequence number
//! with their positions, each reported position is compared with what was
//! commanded *for that sequence* (so the link's delay is not an error):
//! `e_j = |p_j,reported − p_j,commanded(ack_seq)|`. A winch whose error
//! stays above its window ([`WinchModel::following_window_m`]) from one
//! acknowledged sequence to one `following_time_s` later is a following
//! error: the supervisor stops the robot as for any fault. A winch that
//! silently stops moving (no fault bit) is caught this way.
//!
//! Fixed-size state: no allocation on the tick path.

use crate::transport::Feedback;
use cspr_core::robot::MAX_CABLES;
use cspr_core::winch::WinchModel;

/// Commanded positions of the last [`HISTORY`] sequence numbers; an
/// acknowledgement older than that is not compared (the acknowledgement
/// timeout handles a link that far behind).
pub const HISTORY: usize = 256;

/// A following error: winch `cable` (from 1) was `error_m` off its command
/// for `for_s` (≥ its time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowingError {
    pub cable: usize,
    pub error_m: f64,
    pub window_m: f64,
    pub for_s: f64,
}

/// The per-winch windows and the recent commands.
#[derive(Debug, Clone)]
pub struct FollowingMonitor {
    n: usize,
    window_counts: [f64; MAX_CABLES],
    window_m: [f64; MAX_CABLES],
    time_ticks: [u32; MAX_CABLES],
    period_s: f64,
    commanded: [[i32; MAX_CABLES]; HISTORY],
    /// The acknowledged sequence at which each winch's error first exceeded its window.
    since: [u32; MAX_CABLES],
    last_ack: u32,
}

impl FollowingMonitor {
    /// Windows from `winches`, ticks of `period_s`.
    pub fn new(winches: &[WinchModel], period_s: f64) -> FollowingMonitor {
        let mut m = FollowingMonitor {
            n: winches.len().min(MAX_CABLES),
            window_counts: [f64::INFINITY; MAX_CABLES],
            window_m: [f64::INFINITY; MAX_CABLES],
            time_ticks: [0; MAX_CABLES],
            period_s,
            commanded: [[0; MAX_CABLES]; HISTORY],
            since: [0; MAX_CABLES],
            last_ack: 0,
        };
        for (j, w) in winches.iter().enumerate().take(MAX_CABLES) {
            m.window_m[j] = w.following_window_m;
            m.window_counts[j] = w.following_window_m / w.metres_per_count;
            // A time shorter than a tick: the first acknowledgement out of the window.
            m.time_ticks[j] = (w.following_time_s / period_s)
                .round()
                .min(f64::from(u32::MAX)) as u32;
        }
        m
    }

    /// Record what was commanded at `seq`.
    #[inline]
    pub fn commanded(&mut self, seq: u32, position: &[i32; MAX_CABLES]) {
        self.commanded[seq as usize % HISTORY] = *position;
    }

    /// Compare a fresh acknowledgement with its command; the first winch
    /// whose window has been exceeded for its time, if any.
    #[inline]
    pub fn check(&mut self, fb: &Feedback, last_sent: u32) -> Option<FollowingError> {
        let ack = fb.ack_seq;
        if ack == 0 || ack == self.last_ack || ack > last_sent {
            return None;
        }
        self.last_ack = ack;
        if last_sent - ack >= HISTORY as u32 {
            return None;
        }
        let cmd = &self.commanded[ack as usize % HISTORY];
        let mut found = None;
        for j in 0..self.n {
            let e = (f64::from(fb.position[j]) - f64::from(cmd[j])).abs();
            if e <= self.window_counts[j] {
                self.since[j] = 0;
                continue;
            }
            if self.since[j] == 0 {
                self.since[j] = ack;
            }
            let ticks = ack - self.since[j];
            if found.is_none() && ticks >= self.time_ticks[j] {
                found = Some(FollowingError {
                    cable: j + 1,
                    error_m: e / self.window_counts[j] * self.window_m[j],
                    window_m: self.window_m[j],
                    for_s: f64::from(ticks) * self.period_s,
                });
            }
        }
        found
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn winch(window_m: f64, time_s: f64) -> WinchModel {
        WinchModel {
            metres_per_count: 1e-5,
            following_window_m: window_m,
            following_time_s: time_s,
            ..WinchModel::ideal()
        }
    }

    /// Command `cmd` at `seq`, acknowledge it with `reported`.
    fn step(
        m: &mut FollowingMonitor,
        seq: u32,
        cmd: [i32; 2],
        reported: [i32; 2],
    ) -> Option<FollowingError> {
        let mut c = [0; MAX_CABLES];
        c[..2].copy_from_slice(&cmd);
        m.commanded(seq, &c);
        let mut fb = Feedback::new(2);
        fb.ack_seq = seq;
        fb.position[..2].copy_from_slice(&reported);
        m.check(&fb, seq)
    }

    #[test]
    fn a_window_exceeded_longer_than_its_time_is_an_error() {
        // 10 mm window (1000 counts), 20 ms at 2 ms ticks = 10 ticks.
        let w = winch(0.01, 0.02);
        let mut m = FollowingMonitor::new(&[w, w], 0.002);
        // Tracking with a lag inside the window: never an error.
        for seq in 1..100 {
            assert_eq!(
                step(
                    &mut m,
                    seq,
                    [seq as i32 * 50, 0],
                    [seq as i32 * 50 - 900, 0]
                ),
                None
            );
        }
        // Winch 2 stalls: first out at seq 100, an error 10 ticks later.
        for seq in 100..110 {
            assert_eq!(step(&mut m, seq, [0, 2000], [0, 0]), None, "{seq}");
        }
        let e = step(&mut m, 110, [0, 2000], [0, 0]).unwrap();
        assert_eq!(e.cable, 2);
        assert!((e.error_m - 0.02).abs() < 1e-12);
        assert!((e.for_s - 0.02).abs() < 1e-12);
    }

    #[test]
    fn back_inside_the_window_restarts_the_time() {
        let w = winch(0.01, 0.02);
        let mut m = FollowingMonitor::new(&[w, w], 0.002);
        for seq in 1..=9 {
            assert_eq!(step(&mut m, seq, [2000, 0], [0, 0]), None);
        }
        assert_eq!(step(&mut m, 10, [2000, 0], [2000, 0]), None);
        for seq in 11..=20 {
            assert_eq!(step(&mut m, seq, [2000, 0], [0, 0]), None, "{seq}");
        }
        assert_eq!(
            step(&mut m, 21, [2000, 0], [0, 0]).map(|e| e.cable),
            Some(1)
        );
    }

    #[test]
    fn compares_with_the_command_of_the_acknowledged_sequence() {
        let w = winch(0.01, 0.0);
        let mut m = FollowingMonitor::new(&[w, w], 0.002);
        let mut c = [0; MAX_CABLES];
        for seq in 1..=5 {
            c[0] = seq as i32 * 5000;
            m.commanded(seq, &c);
        }
        // The winches answered seq 2 (10 000 counts) while seq 5 is out.
        let mut fb = Feedback::new(2);
        fb.ack_seq = 2;
        fb.position[0] = 10_000;
        assert_eq!(m.check(&fb, 5), None);
        // Time 0: the first acknowledgement out of the window is an error.
        fb.ack_seq = 3;
        assert_eq!(m.check(&fb, 5).map(|e| e.cable), Some(1));
        // The same acknowledgement again is not a new reading.
        assert_eq!(m.check(&fb, 5), None);
        // An acknowledgement of a sequence never sent is ignored.
        fb.ack_seq = 9;
        assert_eq!(m.check(&fb, 5), None);
    }
}
