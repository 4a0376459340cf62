//! A simulated winch drive (used by the `sim` transport and by `cspr
//! winch-sim`): it tracks position commands under speed and acceleration
//! limits, in counts, and flags commands it cannot follow.

use crate::transport::fault;

/// One simulated drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// Position [counts].
    pub position: f64,
    /// Velocity [counts/s].
    pub velocity: f64,
    /// Speed limit [counts/s] (∞: none).
    pub max_speed: f64,
    /// Acceleration limit [counts/s²] (∞: none).
    pub max_accel: f64,
    /// Latched fault bits.
    pub faults: u8,
}

/// Tracking error beyond which the drive latches a following error [counts].
pub const FOLLOWING_LIMIT_COUNTS: f64 = 1e5;

impl Drive {
    pub fn new(position: i32, max_speed: f64, max_accel: f64) -> Drive {
        Drive {
            position: f64::from(position),
            velocity: 0.0,
            max_speed,
            max_accel,
            faults: 0,
        }
    }

    /// Move toward `target` for `dt_s`: the velocity that reaches it is
    /// limited in change by `max_accel · dt` and in size by `max_speed`;
    /// a command that needs more sets the over-speed/over-accel bits.
    pub fn step(&mut self, target: i32, dt_s: f64) {
        if dt_s <= 0.0 {
            return;
        }
        let wanted = (f64::from(target) - self.position) / dt_s;
        let dv = wanted - self.velocity;
        let dv_max = self.max_accel * dt_s;
        let mut v = wanted;
        // A little slack: rounding of counts and of dt.
        if dv.abs() > dv_max * 1.05 + 2.0 / dt_s {
            self.faults |= fault::OVERACCEL;
            v = self.velocity + dv.clamp(-dv_max, dv_max);
        }
        if v.abs() > self.max_speed * 1.05 + 2.0 / dt_s {
            self.faults |= fault::OVERSPEED;
        }
        v = v.clamp(-self.max_speed, self.max_speed);
        self.velocity = v;
        self.position += v * dt_s;
        if (f64::from(target) - self.position).abs() > FOLLOWING_LIMIT_COUNTS {
            self.faults |= fault::FOLLOWING;
        }
    }

    /// Position rounded to counts, as reported.
    pub fn reported(&self) -> i32 {
        self.position
            .round()
            .clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracks_within_limits_and_flags_beyond() {
        let mut d = Drive::new(0, 1000.0, 1e4);
        for k in 1..=100 {
            d.step(k * 2, 0.002); // 1000 counts/s ramp... after the start
        }
        assert!((d.position - 200.0).abs() < 5.0);
        let mut d = Drive::new(0, 1000.0, f64::INFINITY);
        d.step(100, 0.002); // 50 000 counts/s
        assert_ne!(d.faults & fault::OVERSPEED, 0);
        assert!((d.position - 2.0).abs() < 1e-9);
    }
}
