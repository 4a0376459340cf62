//! Periodic translation at constant orientation,
//! `p(t) = p_s + c cos ωt + s sin ωt` (Eqs. 2.11–2.12, 4.28–4.30).

use super::{Segment, Trajectory};
use crate::motion::{Motion, Pose, Seconds};
use nalgebra::{UnitQuaternion, Vector3};
use std::f64::consts::TAU;

/// Harmonic translation about a centre at a constant orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Periodic {
    /// Centre `p_s` [m] (the equilibrium for a natural trajectory).
    pub center_m: Vector3<f64>,
    /// Cosine amplitude vector `c` [m].
    pub cos_m: Vector3<f64>,
    /// Sine amplitude vector `s` [m].
    pub sin_m: Vector3<f64>,
    /// Angular frequency ω [rad/s].
    pub omega_rps: f64,
    /// Number of periods (may be fractional).
    pub cycles: f64,
    /// Constant orientation `Q`.
    pub orientation: UnitQuaternion<f64>,
}

/// Samples evaluated by the rotation recurrence from one direct `sin_cos`
/// ([`Trajectory::motions_on_grid`] of [`Periodic`]).
pub const RECURRENCE_BLOCK: usize = 64;

impl Periodic {
    /// Period `2π/ω` [s].
    pub fn period_s(&self) -> Seconds {
        TAU / self.omega_rps
    }

    /// The motion at the phase `(cos ωt, sin ωt) = (c, s)` (Eqs. 2.11–2.12):
    /// `p = p_s + c⃗ c + s⃗ s`, `ṗ = ω(s⃗ c − c⃗ s)`, `p̈ = −ω²(p − p_s)`.
    #[inline(always)]
    fn at_phase(&self, c: f64, s: f64) -> Motion {
        let w = self.omega_rps;
        let d = self.cos_m * c + self.sin_m * s;
        let v = (self.sin_m * c - self.cos_m * s) * w;
        let mut m = Motion::rest(Pose {
            position_m: self.center_m + d,
            orientation: self.orientation,
        });
        m.velocity_mps = v;
        m.acceleration_mps2 = -d * (w * w);
        m
    }
}

/// `c` and `s` of a straight line of half-range `amplitude` along
/// `direction` (sine phase, so the motion starts at the centre; Sec. 2.3.3).
pub fn line(direction: &Vector3<f64>, amplitude_m: f64) -> (Vector3<f64>, Vector3<f64>) {
    (Vector3::zeros(), direction.normalize() * amplitude_m)
}

/// `c` and `s` of a circle of `radius` in the plane normal to `normal`
/// (horizontal for `normal = z`: `c = [μ,0,0]`, `s = [0,μ,0]`, Sec. 2.3.3).
pub fn circle(normal: &Vector3<f64>, radius_m: f64) -> (Vector3<f64>, Vector3<f64>) {
    let n = normal.normalize();
    // First in-plane axis: x projected on the plane, else y.
    let seed = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = (seed - n * n.dot(&seed)).normalize();
    let v = n.cross(&u);
    (u * radius_m, v * radius_m)
}

/// `c` and `s` of the ellipse of Eq. 4.45: major semi-axis `μ₁` at angle `α`
/// from `x`, minor semi-axis `μ₂`, vertical amplitude `μ_zc` in cosine phase:
/// `c = [μ₁ cos α, μ₁ sin α, μ_zc]`, `s = [−μ₂ sin α, μ₂ cos α, 0]`.
pub fn ellipse(
    major_m: f64,
    minor_m: f64,
    angle_rad: f64,
    vertical_m: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    let (sa, ca) = angle_rad.sin_cos();
    (
        Vector3::new(major_m * ca, major_m * sa, vertical_m),
        Vector3::new(-minor_m * sa, minor_m * ca, 0.0),
    )
}

impl Trajectory for Periodic {
    fn duration_s(&self) -> Seconds {
        self.cycles * self.period_s()
    }

    #[inline]
    fn motion(&self, t_s: Seconds) -> Motion {
        let (s, c) = (self.omega_rps * t_s).sin_cos();
        self.at_phase(c, s)
    }

    /// One `sin_cos` per block of [`RECURRENCE_BLOCK`] samples, at the
    /// block's first time (so the recurrence starts from the direct value
    /// there), then the rotation by `δ = ω dt` from sample to sample,
    /// `(c, s) ← (c cos δ − s sin δ, s cos δ + c sin δ)`: a few ulp of
    /// round-off per block, no accumulation across blocks (also
    /// [`Trajectory::motions_on_grid`], shift 0).
    fn motions_on_shifted_grid(
        &self,
        dt_s: Seconds,
        first: usize,
        shift_s: Seconds,
        out: &mut [Motion],
    ) {
        let w = self.omega_rps;
        let (sd, cd) = (w * dt_s).sin_cos();
        for (b, block) in out.chunks_mut(RECURRENCE_BLOCK).enumerate() {
            let k = first + b * RECURRENCE_BLOCK;
            let (mut s, mut c) = (w * (k as f64 * dt_s + shift_s)).sin_cos();
            for m in block.iter_mut() {
                *m = self.at_phase(c, s);
                (c, s) = (c * cd - s * sd, s * cd + c * sd);
            }
        }
    }

    fn segments(&self) -> Vec<Segment> {
        Segment::whole("periodic", self.duration_s())
    }

    fn repeat_period_s(&self) -> Option<Seconds> {
        let t = self.period_s();
        (t.is_finite() && t > 0.0).then_some(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn periodic(w: f64) -> Periodic {
        let (c, s) = ellipse(0.9, 0.4, 0.3, 0.6);
        Periodic {
            center_m: Vector3::new(0.1, 0.0, -1.2),
            cos_m: c,
            sin_m: s,
            omega_rps: w,
            cycles: 2.0,
            orientation: UnitQuaternion::identity(),
        }
    }

    proptest! {
        #[test]
        fn is_periodic(t in 0.0..10.0f64, w in 0.5..5.0f64) {
            let p = periodic(w);
            let (a, b) = (p.motion(t), p.motion(t + p.period_s()));
            prop_assert!((a.pose.position_m - b.pose.position_m).norm() < 1e-9);
            prop_assert!((a.velocity_mps - b.velocity_mps).norm() < 1e-9);
            prop_assert!((a.acceleration_mps2 - b.acceleration_mps2).norm() < 1e-8);
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let p = periodic(2.0);
        let (t, h) = (0.37, 1e-6);
        let v = (p.motion(t + h).pose.position_m - p.motion(t - h).pose.position_m) / (2.0 * h);
        let a = (p.motion(t + h).velocity_mps - p.motion(t - h).velocity_mps) / (2.0 * h);
        assert_relative_eq!(p.motion(t).velocity_mps, v, epsilon = 1e-8);
        assert_relative_eq!(p.motion(t).acceleration_mps2, a, epsilon = 1e-7);
    }

    /// The recurrence of `motions_on_grid` against the direct evaluation:
    /// within 1e-12 of the motion's scale (amplitude, ω·amplitude,
    /// ω²·amplitude), over grids longer than a block, from far-off starts.
    #[test]
    fn grid_recurrence_equals_direct_evaluation() {
        for (w, dt, first) in [
            (2.8592, 1e-3, 0),
            (0.7, 1e-3, 123_457),
            (11.0, 2e-3, 3),
            (2.5573, 1e-4, 999_990),
        ] {
            let p = periodic(w);
            let amp = p.cos_m.norm() + p.sin_m.norm();
            for shift in [0.0, 1e-6, -0.5 * dt] {
                let mut out = vec![p.motion(0.0); 3 * RECURRENCE_BLOCK + 5];
                p.motions_on_shifted_grid(dt, first, shift, &mut out);
                if shift == 0.0 {
                    let mut plain = out.clone();
                    p.motions_on_grid(dt, first, &mut plain);
                    assert_eq!(plain, out);
                }
                for (i, m) in out.iter().enumerate() {
                    let d = p.motion((first + i) as f64 * dt + shift);
                    let tol = 1e-12 * amp;
                    assert!(
                        (m.pose.position_m - d.pose.position_m).norm() <= tol,
                        "{w} {i}"
                    );
                    assert!(
                        (m.velocity_mps - d.velocity_mps).norm() <= tol * w,
                        "{w} {i}"
                    );
                    assert!(
                        (m.acceleration_mps2 - d.acceleration_mps2).norm() <= tol * w * w,
                        "{w} {i}"
                    );
                    assert_eq!(m.pose.orientation, d.pose.orientation);
                }
            }
        }
    }

    #[test]
    fn circle_is_round_and_in_plane() {
        let n = Vector3::new(0.0, 1.0, 1.0);
        let (c, s) = circle(&n, 0.5);
        assert_relative_eq!(c.norm(), 0.5, epsilon = 1e-12);
        assert_relative_eq!(s.norm(), 0.5, epsilon = 1e-12);
        assert_relative_eq!(c.dot(&s), 0.0, epsilon = 1e-12);
        assert_relative_eq!(c.dot(&n), 0.0, epsilon = 1e-12);
        let (c, s) = circle(&Vector3::z(), 0.8);
        assert_relative_eq!(c, Vector3::new(0.8, 0.0, 0.0));
        assert_relative_eq!(s, Vector3::new(0.0, 0.8, 0.0));
    }
}
