//! Winch model: the conversion between cable length and winch (encoder)
//! position, and the winch limits a plan must respect.
//!
//! A winch pays out `m` metres of cable per encoder count, with
//! `m = 2π r / (N · G)` for a drum of radius `r`, `N` counts per motor
//! revolution and a gear ratio `G` (motor turns per drum turn). The count is
//! zero at the home position, where the cable length is `ρ₀`; `direction`
//! is `+1` when counts increase as the cable pays out (gets longer), `−1`
//! otherwise:
//!
//! `counts(ρ) = direction · round((ρ − ρ₀)/m)`, `ρ(counts) = ρ₀ + direction · counts · m`.
//!
//! Following error (the idea of CiA 402's following error window 0x6065
//! and time-out 0x6066): the runner compares each reported position with
//! the position commanded for the same tick; a winch whose error stays
//! above `following_window_m` for longer than `following_time_s` is a
//! fault.

/// Default following-error window [m] of cable length: a few ticks of lag
/// at the cable speeds of the shipped examples (≈ 2 m/s × 2 ms per tick).
pub const DEFAULT_FOLLOWING_WINDOW_M: f64 = 0.02;
/// Default following-error time [s]: how long the window may be exceeded.
pub const DEFAULT_FOLLOWING_TIME_S: f64 = 0.05;

/// One cable's winch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WinchModel {
    /// Cable paid out per encoder count [m] (`2π r / (N · G)`).
    pub metres_per_count: f64,
    /// `+1`: counts increase as the cable gets longer; `−1`: they decrease.
    pub direction: i8,
    /// Cable length at count 0 (the home position) [m].
    pub home_length_m: f64,
    /// Largest cable speed |ρ̇| the winch can follow [m/s] (∞: unlimited).
    pub max_speed_mps: f64,
    /// Largest cable acceleration |ρ̈| [m/s²] (∞: unlimited).
    pub max_accel_mps2: f64,
    /// Largest tension the winch may hold [N] (∞: unlimited).
    pub max_tension_n: f64,
    /// Largest |reported − commanded| cable length tolerated [m].
    pub following_window_m: f64,
    /// How long the following window may be exceeded before it is a fault [s].
    pub following_time_s: f64,
}

/// What a length or rate does not fit into a winch's 32-bit position.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("cable length {length_m} m is outside the winch's 32-bit position range")]
pub struct OutOfRange {
    pub length_m: f64,
}

impl WinchModel {
    /// Metres per count of a drum winch: `2π r / (N · G)`.
    pub fn drum_metres_per_count(drum_radius_m: f64, counts_per_rev: f64, gear_ratio: f64) -> f64 {
        std::f64::consts::TAU * drum_radius_m / (counts_per_rev * gear_ratio)
    }

    /// An ideal winch for dry runs: 1 µm per count, home at length 0, no
    /// limits, the default following-error window.
    pub fn ideal() -> WinchModel {
        WinchModel {
            metres_per_count: 1e-6,
            direction: 1,
            home_length_m: 0.0,
            max_speed_mps: f64::INFINITY,
            max_accel_mps2: f64::INFINITY,
            max_tension_n: f64::INFINITY,
            following_window_m: DEFAULT_FOLLOWING_WINDOW_M,
            following_time_s: DEFAULT_FOLLOWING_TIME_S,
        }
    }

    /// Position in counts for a cable length, rounded to the nearest count.
    #[inline]
    pub fn counts(&self, length_m: f64) -> Result<i32, OutOfRange> {
        let c = (f64::from(self.direction) * (length_m - self.home_length_m)
            / self.metres_per_count)
            .round();
        if c.is_finite() && c >= f64::from(i32::MIN) && c <= f64::from(i32::MAX) {
            Ok(c as i32)
        } else {
            Err(OutOfRange { length_m })
        }
    }

    /// Cable length at a position in counts.
    #[inline]
    pub fn length_m(&self, counts: i32) -> f64 {
        self.home_length_m + f64::from(self.direction) * f64::from(counts) * self.metres_per_count
    }

    /// A length rate [m/s] in counts per second (saturated to `i32`).
    #[inline]
    pub fn counts_per_s(&self, rate_mps: f64) -> i32 {
        let c = (f64::from(self.direction) * rate_mps / self.metres_per_count).round();
        c.clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    }

    /// The length error of rounding to whole counts: at most half a count.
    pub fn quantisation_m(&self) -> f64 {
        0.5 * self.metres_per_count
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn drum(direction: i8) -> WinchModel {
        WinchModel {
            metres_per_count: WinchModel::drum_metres_per_count(0.05, 4096.0, 10.0),
            direction,
            home_length_m: 1.5,
            ..WinchModel::ideal()
        }
    }

    #[test]
    fn drum_resolution() {
        // 2π · 0.05 m per drum turn over 40960 counts.
        assert_relative_eq!(
            drum(1).metres_per_count,
            7.669903939428206e-6,
            epsilon = 1e-18
        );
    }

    #[test]
    fn home_is_zero_and_direction_flips_sign() {
        assert_eq!(drum(1).counts(1.5).unwrap(), 0);
        let one_turn = std::f64::consts::TAU * 0.05;
        assert_eq!(drum(1).counts(1.5 + one_turn).unwrap(), 40960);
        assert_eq!(drum(-1).counts(1.5 + one_turn).unwrap(), -40960);
        assert_eq!(drum(-1).counts_per_s(one_turn), -40960);
    }

    #[test]
    fn out_of_range_is_an_error() {
        assert!(WinchModel::ideal().counts(1e4).is_err());
        assert!(WinchModel::ideal().counts(f64::NAN).is_err());
    }

    proptest! {
        /// length → counts → length is exact to half a count.
        #[test]
        fn round_trip_within_quantisation(len in 0.0..5.0f64, dir in prop::bool::ANY) {
            let w = drum(if dir { 1 } else { -1 });
            let back = w.length_m(w.counts(len).unwrap());
            prop_assert!((back - len).abs() <= w.quantisation_m() * (1.0 + 1e-9));
        }
    }
}
