//! The loop's clock, behind a trait so tests can step it.

use crate::sys;

/// A monotonic clock that can sleep until an absolute time.
pub trait Clock {
    /// Monotonic time [ns].
    fn now_ns(&mut self) -> u64;
    /// Return at (or after) the absolute time `deadline_ns`; returns at once
    /// when it has passed.
    fn sleep_until_ns(&mut self, deadline_ns: u64);
}

/// CLOCK_MONOTONIC with `clock_nanosleep(TIMER_ABSTIME)`: deadlines are
/// absolute, so lateness never accumulates into drift.
#[derive(Debug, Default, Clone, Copy)]
pub struct MonotonicClock;

impl Clock for MonotonicClock {
    #[inline]
    fn now_ns(&mut self) -> u64 {
        sys::monotonic_ns()
    }

    #[inline]
    fn sleep_until_ns(&mut self, deadline_ns: u64) {
        sys::sleep_until_ns(deadline_ns);
    }
}

/// A clock for tests: time only moves when the loop sleeps or computes.
/// Each wake-up is late by the next value of `lateness_ns` (cycled; empty =
/// always on time), and time advances by `step_ns` after each `now_ns`
/// reading, which models compute time.
#[derive(Debug, Clone)]
pub struct SteppedClock {
    pub now_ns: u64,
    pub lateness_ns: Vec<u64>,
    pub step_ns: u64,
    wakeups: usize,
}

impl SteppedClock {
    pub fn new(lateness_ns: Vec<u64>, step_ns: u64) -> SteppedClock {
        SteppedClock {
            now_ns: 1_000_000_000,
            lateness_ns,
            step_ns,
            wakeups: 0,
        }
    }
}

impl Clock for SteppedClock {
    fn now_ns(&mut self) -> u64 {
        let now = self.now_ns;
        self.now_ns += self.step_ns;
        now
    }

    fn sleep_until_ns(&mut self, deadline_ns: u64) {
        let late = if self.lateness_ns.is_empty() {
            0
        } else {
            self.lateness_ns[self.wakeups % self.lateness_ns.len()]
        };
        self.wakeups += 1;
        self.now_ns = self.now_ns.max(deadline_ns) + late;
    }
}
