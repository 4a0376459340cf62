//! The ranges every number of a spec must lie in, and the limits on the
//! work a plan may ask for. One table, used by `validate` (which names the
//! field and the fix) and by the JSON Schema (`cspr schema`), so the two
//! never disagree.
//!
//! The ranges are physical, wide enough for every cable robot built (from
//! desk-top 3-cable point masses to 600 m telescope feeds and 30 t
//! platforms), and narrow enough that no derived quantity overflows,
//! underflows or sizes unbounded work.

/// A closed range of a physical quantity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    pub min: f64,
    pub max: f64,
    /// Unit as printed in messages.
    pub unit: &'static str,
}

impl Range {
    pub const fn new(min: f64, max: f64, unit: &'static str) -> Range {
        Range { min, max, unit }
    }

    /// True for a finite `v` inside the range.
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite() && v >= self.min && v <= self.max
    }
}

/// Every coordinate of an anchor, attachment, position or vector [m].
pub const COORDINATE_M: f64 = 1e4;
/// A length that must be positive (radii, amplitudes, L, drum radius) [m].
pub const LENGTH: Range = Range::new(1e-6, 1e4, "m");
/// Pulley radius [m].
pub const PULLEY_RADIUS: Range = Range::new(1e-4, 10.0, "m");
/// Platform mass [kg].
pub const MASS: Range = Range::new(1e-3, 1e6, "kg");
/// A principal moment of inertia [kg·m²].
pub const INERTIA: Range = Range::new(1e-9, 1e10, "kg·m²");
/// Tension limits [N].
pub const TENSION: Range = Range::new(1e-6, 1e9, "N");
/// Magnitude of gravity [m/s²].
pub const GRAVITY: Range = Range::new(1e-3, 100.0, "m/s²");
/// A frequency [rad/s].
pub const FREQUENCY: Range = Range::new(1e-3, 1e3, "rad/s");
/// A duration or period [s].
pub const DURATION: Range = Range::new(1e-3, 1e5, "s");
/// Number of periods of a periodic motion.
pub const CYCLES: Range = Range::new(1e-3, 1e5, "periods");
/// Winch speed limits [m/s].
pub const SPEED: Range = Range::new(1e-6, 1e3, "m/s");
/// Winch acceleration limits [m/s²].
pub const ACCEL: Range = Range::new(1e-6, 1e5, "m/s²");
/// Winch resolution [m per count].
pub const METRES_PER_COUNT: Range = Range::new(1e-12, 1.0, "m");
/// Encoder counts per motor revolution.
pub const COUNTS_PER_REV: Range = Range::new(1.0, 1e9, "counts");
/// Motor turns per drum turn.
pub const GEAR_RATIO: Range = Range::new(1e-3, 1e5, "motor turns per drum turn");
/// A winch's following-error window [m] (reported vs commanded length).
pub const FOLLOWING_WINDOW: Range = Range::new(1e-6, 10.0, "m");
/// How long the following error may exceed its window [s].
pub const FOLLOWING_TIME: Range = Range::new(0.0, 10.0, "s");
/// Distance of the 6-DOF preset's centre of mass below its attachments [m].
pub const PRESET_D_M: Range = Range::new(-10.0, 10.0, "m");
/// Half-span L of the planar preset [m].
pub const PRESET_L_M: Range = Range::new(1e-3, 1e3, "m");
/// J = ω_r²/ω_n² of the planar pendulum (Eq. 3.37).
pub const FREQUENCY_RATIO: Range = Range::new(1e-6, 1e6, "(ω_r/ω_n)²");
/// Verification sample rate [Hz].
pub const SAMPLE_RATE: Range = Range::new(1.0, 1e5, "Hz");
/// Screening sample rate of the intermediate-point search [Hz].
pub const SCREENING_RATE: Range = Range::new(10.0, 1e5, "Hz");
/// Trajectory positions stay within this many robot sizes of the anchors'
/// centre (the size: the largest anchor distance from that centre).
pub const REACH_ROBOT_SIZES: f64 = 10.0;
/// The robot size used by [`REACH_ROBOT_SIZES`] is at least this [m]
/// (robots with anchors close together, like the planar prototype's).
pub const MIN_ROBOT_SIZE_M: f64 = 1.0;

/// Largest magnitude of an orientation angle (tilt-and-torsion φ, θ, σ):
/// two turns; anything beyond is a typo, not an orientation.
pub const ANGLE_RAD: f64 = 4.0 * std::f64::consts::PI;

/// Most verification samples of one plan (duration × sample rate): 2.8 h
/// at 1 kHz. Outputs are streamed, so this bounds time and disk, not memory.
pub const MAX_SAMPLES: f64 = 1e7;
/// Most targets of a point-to-point plan.
pub const MAX_TARGETS: usize = 500;
/// Most items of a sequence.
pub const MAX_ITEMS: usize = 100;
/// Most departure × arrival phases a transition search sweeps.
pub const MAX_PHASES: usize = 20_000;
/// Swing points a chain may insert before one target
/// (`trajectory.max_swings`, default 6).
pub const SWINGS: std::ops::RangeInclusive<usize> = 1..=20;
/// Most legs the multi-swing search screens for one target (each a few
/// hundred inverse-dynamics solves at most): a few seconds of work.
pub const MAX_SWING_LEGS: usize = 600_000;
/// Most samples the searches for one target may screen (intermediate point,
/// rest point and swing chain together, [`crate::budget`]): the default grid
/// on the prototypes uses a few million, so this leaves room for large,
/// slow robots while bounding the work to about a minute.
pub const MAX_SCREENED_SAMPLES: u64 = 100_000_000;
/// Most candidates per height of a point search grid (`n_x·n_y·n_tilt`).
pub const MAX_CANDIDATES: usize = 200_000;
/// Most heights a point search tries (`trajectory.search.heights_m`).
pub const MAX_HEIGHTS: usize = 100;

/// `None` when `duration_s × rate_hz` samples are within [`MAX_SAMPLES`];
/// else the message naming both numbers and the fix.
pub fn samples_error(duration_s: f64, rate_hz: f64) -> Option<String> {
    let samples = duration_s * rate_hz;
    (!(samples <= MAX_SAMPLES)).then(|| {
        format!(
            "the plan is {duration_s:.6e} s long, {samples:.3e} samples at {rate_hz} Hz, more than the {MAX_SAMPLES:.0e} cspr verifies; \
             plan fewer cycles or targets, or lower `sample_rate_hz`"
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_refuse_nan_and_infinity() {
        assert!(MASS.contains(40.0) && MASS.contains(30_000.0));
        assert!(!MASS.contains(f64::NAN) && !MASS.contains(f64::INFINITY));
        assert!(!LENGTH.contains(0.0));
    }

    #[test]
    fn one_hour_at_1khz_is_allowed_and_1e300_s_is_not() {
        assert!(samples_error(3600.0, 1000.0).is_none());
        let e = samples_error(1e300, 1000.0).unwrap();
        assert!(e.contains("sample_rate_hz"), "{e}");
        assert!(samples_error(f64::NAN, 1000.0).is_some());
    }
}
