//! Per-tick timing, recorded without allocation: log-linear histograms
//! (16 sub-buckets per power of two, ≤ 6.25 % relative error on
//! percentiles; exact maximum).

use serde::Serialize;

const SUB: usize = 16;
const BUCKETS: usize = 64 * SUB;

/// A fixed-size histogram of nanosecond durations.
#[derive(Debug, Clone)]
pub struct Histogram {
    counts: Box<[u64; BUCKETS]>,
    total: u64,
    max: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram {
            counts: Box::new([0; BUCKETS]),
            total: 0,
            max: 0,
        }
    }
}

fn bucket(v: u64) -> usize {
    if v < SUB as u64 {
        return v as usize;
    }
    let msb = 63 - v.leading_zeros() as usize; // ≥ 4
    let shift = msb - 4;
    let sub = ((v >> shift) as usize) & (SUB - 1);
    (msb - 3) * SUB + sub
}

/// The upper bound of a bucket's values.
fn bucket_high(b: usize) -> u64 {
    if b < SUB {
        return b as u64;
    }
    let msb = b / SUB + 3;
    let sub = (b % SUB) as u64;
    let shift = msb - 4;
    ((SUB as u64 + sub + 1) << shift) - 1
}

impl Histogram {
    #[inline]
    pub fn record(&mut self, v: u64) {
        self.counts[bucket(v)] += 1;
        self.total += 1;
        self.max = self.max.max(v);
    }

    pub fn count(&self) -> u64 {
        self.total
    }

    pub fn max(&self) -> u64 {
        self.max
    }

    /// The `q`-quantile (0–1), as the upper bound of its bucket (capped at the maximum).
    pub fn quantile(&self, q: f64) -> u64 {
        if self.total == 0 {
            return 0;
        }
        let rank = ((q * self.total as f64).ceil() as u64).clamp(1, self.total);
        let mut seen = 0;
        for (b, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return bucket_high(b).min(self.max);
            }
        }
        self.max
    }
}

/// Timing of a run.
#[derive(Debug, Clone, Default)]
pub struct TimingStats {
    pub ticks: u64,
    /// Ticks that started a whole period or more after their deadline.
    pub deadline_misses: u64,
    pub lateness: Histogram,
    pub compute: Histogram,
}

/// The numbers printed and logged at the end of a run [µs].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TimingSummary {
    pub ticks: u64,
    pub deadline_misses: u64,
    pub lateness_p50_us: f64,
    pub lateness_p99_us: f64,
    pub lateness_max_us: f64,
    pub compute_p50_us: f64,
    pub compute_p99_us: f64,
    pub compute_max_us: f64,
}

impl TimingStats {
    pub fn summary(&self) -> TimingSummary {
        let us = |ns: u64| ns as f64 / 1000.0;
        TimingSummary {
            ticks: self.ticks,
            deadline_misses: self.deadline_misses,
            lateness_p50_us: us(self.lateness.quantile(0.5)),
            lateness_p99_us: us(self.lateness.quantile(0.99)),
            lateness_max_us: us(self.lateness.max()),
            compute_p50_us: us(self.compute.quantile(0.5)),
            compute_p99_us: us(self.compute.quantile(0.99)),
            compute_max_us: us(self.compute.max()),
        }
    }
}

impl std::fmt::Display for TimingSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "ticks {}, deadline misses {}, lateness p50/p99/max {:.1}/{:.1}/{:.1} µs, \
             tick compute p50/p99/max {:.1}/{:.1}/{:.1} µs",
            self.ticks,
            self.deadline_misses,
            self.lateness_p50_us,
            self.lateness_p99_us,
            self.lateness_max_us,
            self.compute_p50_us,
            self.compute_p99_us,
            self.compute_max_us
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn quantiles_of_a_uniform_spread() {
        let mut h = Histogram::default();
        for v in 1..=1000u64 {
            h.record(v * 1000);
        }
        let p50 = h.quantile(0.5) as f64;
        assert!((p50 / 500_000.0 - 1.0).abs() < 0.07, "{p50}");
        assert_eq!(h.max(), 1_000_000);
        assert_eq!(h.quantile(1.0), 1_000_000);
        assert_eq!(Histogram::default().quantile(0.5), 0);
    }

    proptest! {
        /// Every value lies in its bucket, whose width is ≤ 1/16 of it.
        #[test]
        fn buckets_bound_values(v in 0u64..u64::MAX / 2) {
            let b = bucket(v);
            prop_assert!(v <= bucket_high(b));
            if b > 0 {
                prop_assert!(v > bucket_high(b - 1));
            }
            prop_assert!((bucket_high(b) - v) as f64 <= v as f64 / 16.0 + 1.0);
        }
    }
}
