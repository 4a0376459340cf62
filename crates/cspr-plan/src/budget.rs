//! Work budgets of the point searches (issue 13): every screen an
//! intermediate-point, rest-point or swing-chain search makes is charged its
//! sample count (duration × screening rate ÷ stride) before it runs. Once a
//! target's budget is spent the remaining screens are skipped and the search
//! ends with [`Spent`], reported as a problem that names the budget and the
//! fields that size the work, instead of running on.
//!
//! The charge is the screen's full sample count even though a screen stops
//! at its first infeasible sample, so the work done is at most the budget.
//! Whether a search ends spent does not depend on the threads' order: every
//! screen that the sequential search would run is charged, whatever ran
//! before it.

use std::sync::atomic::{AtomicU64, Ordering};

/// Samples charged for one screen of `duration_s` at `rate_hz`, every
/// `stride`-th sample (the last one always): never 0, saturating for huge or
/// non-finite durations.
pub fn screen_samples(duration_s: f64, rate_hz: f64, stride: usize) -> u64 {
    let steps = (duration_s * rate_hz).ceil();
    let steps = if steps.is_nan() {
        1e18
    } else {
        steps.clamp(1.0, 1e18)
    };
    (steps as u64).div_ceil(stride.max(1) as u64) + 1
}

/// A budget of screened samples, shared by the threads of one search.
#[derive(Debug)]
pub struct Work {
    used: AtomicU64,
    max: u64,
}

/// The budget ran out: `used` samples were charged of `max`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Spent {
    pub used: u64,
    pub max: u64,
}

impl Spent {
    /// The problem as a plan lists it, for target `target` (numbered from 1).
    pub fn message(&self, target: usize, path: &str) -> String {
        format!(
            "the search for a way to target {target} (`{path}`) ran out of its work budget of {:.0e} screened samples \
             (search grid × heights × leg length × screening rate) before finding one; lower `trajectory.search.grid`, \
             `trajectory.search.sample_rate_hz` or the number of `trajectory.search.heights_m`, or move the target",
            self.max as f64
        )
    }
}

impl Work {
    pub fn new(max: u64) -> Work {
        Work {
            used: AtomicU64::new(0),
            max,
        }
    }

    /// Charge one screen ([`screen_samples`]); `false` once the budget is
    /// spent (the caller then skips the screen).
    pub fn charge(&self, duration_s: f64, rate_hz: f64, stride: usize) -> bool {
        let n = screen_samples(duration_s, rate_hz, stride);
        let before = self
            .used
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |u| {
                Some(u.saturating_add(n))
            })
            .unwrap_or(u64::MAX);
        before.saturating_add(n) <= self.max
    }

    /// `Err` when more than the budget was charged.
    pub fn check(&self) -> Result<(), Spent> {
        let used = self.used.load(Ordering::Relaxed);
        if used > self.max {
            Err(Spent {
                used,
                max: self.max,
            })
        } else {
            Ok(())
        }
    }

    /// Samples charged so far.
    pub fn used(&self) -> u64 {
        self.used.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_screen_is_charged_its_samples_and_huge_ones_saturate() {
        assert_eq!(screen_samples(1.0, 200.0, 1), 201);
        assert_eq!(screen_samples(1.0, 200.0, 8), 26);
        assert_eq!(screen_samples(0.0, 200.0, 1), 2);
        assert!(screen_samples(f64::INFINITY, 1e5, 1) > 1e17 as u64);
        assert!(screen_samples(f64::NAN, 1e5, 1) > 1e17 as u64);
        let w = Work::new(1000);
        assert!(w.charge(1.0, 200.0, 1) && w.check().is_ok());
        assert!(!w.charge(1e300, 1e5, 1));
        assert!(!w.charge(0.0, 1.0, 1), "spent stays spent");
        assert_eq!(w.check().unwrap_err().max, 1000);
    }
}
