//! Point-to-point trajectories (thesis Ch. 5 for the point mass, Ch. 6 for
//! the six-DOF platform): a sequence of legs between target poses, each at
//! rest at both ends, with continuous acceleration at every join.
//!
//! Leg `i` from pose `(p_i, q_i)` to `(p_{i+1}, q_{i+1})`, duration `T_i = π/ω_i`:
//!
//! ```text
//! c(t) = c_i + s₁(t)(c_{i+1} − c_i) + s₂(t) c̈_i(0)   horizontal, (5.25/6.25) with (5.18), (5.19)
//! z(t) = z_i + s₁(t)(z_{i+1} − z_i)                   vertical, (5.29/6.29) with (5.14)
//! q(t) = q_i exp(s₁(t) φ_i),  φ_i = log(q_i* q_{i+1}) rotation, modified SLERP (6.37) with (5.14)
//! c̈_{i+1}(0) = ω_i²(c_i − c_{i+1}) + c̈_i(0)          carried acceleration (5.26/6.26)
//! ```
//!
//! The vertical motion and the rotation stop with zero acceleration at every
//! target; the horizontal acceleration carries over, which is what lets the
//! platform stand still for an instant outside the static workspace.
//! "Vertical" is the direction of gravity (`−z` for the spatial platforms).

use crate::basis::{self, Jet};
use crate::motion::{Motion, Pose, Seconds};
use crate::quat::Slerp;
use crate::trajectory::{Segment, Trajectory};
use nalgebra::Vector3;

/// One leg of a point-to-point trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    pub start: Pose,
    pub end: Pose,
    /// Segment frequency `ω_i` [rad/s]; the leg lasts `π/ω_i`.
    pub omega_rps: f64,
    /// Horizontal acceleration carried in, `c̈_i(0)` (its `z` is zero) [m/s²].
    pub start_accel_mps2: Vector3<f64>,
    slerp: Slerp,
}

impl Leg {
    /// A leg from `start` to `end` at `omega_rps`, starting with the
    /// horizontal acceleration `start_accel_mps2` (its `z` is ignored: the
    /// vertical motion starts and ends with zero acceleration).
    pub fn new(start: Pose, end: Pose, omega_rps: f64, start_accel_mps2: Vector3<f64>) -> Leg {
        Leg {
            start,
            end,
            omega_rps,
            start_accel_mps2: Vector3::new(start_accel_mps2.x, start_accel_mps2.y, 0.0),
            slerp: Slerp::new(&start.orientation, &end.orientation),
        }
    }

    pub fn duration_s(&self) -> Seconds {
        basis::segment_duration_s(self.omega_rps)
    }

    /// The acceleration at the end of the leg, carried into the next one
    /// (Eq. 5.26/6.26; zero vertically).
    pub fn end_accel_mps2(&self) -> Vector3<f64> {
        let (a, b, acc) = (
            self.start.position_m,
            self.end.position_m,
            self.start_accel_mps2,
        );
        let w = self.omega_rps;
        Vector3::new(
            basis::end_acceleration(a.x, b.x, acc.x, w),
            basis::end_acceleration(a.y, b.y, acc.y, w),
            0.0,
        )
    }

    /// The rotation of the leg (half rotation vector `φ_i`, Eq. 6.36).
    pub fn slerp(&self) -> &Slerp {
        &self.slerp
    }

    fn axes(&self, tau: Seconds) -> [Jet; 3] {
        let (a, b, acc, w) = (
            self.start.position_m,
            self.end.position_m,
            self.start_accel_mps2,
            self.omega_rps,
        );
        [
            basis::free_segment(a.x, b.x, acc.x, w, tau),
            basis::free_segment(a.y, b.y, acc.y, w, tau),
            basis::rest_segment(a.z, b.z, w, tau),
        ]
    }

    /// Motion at `tau` seconds into the leg (clamped to the leg).
    pub fn motion(&self, tau: Seconds) -> Motion {
        // max/min, not clamp: a hand-made leg with a bad ω must not panic.
        let tau = tau.max(0.0).min(self.duration_s());
        let [x, y, z] = self.axes(tau);
        let s = basis::s1_rest(self.omega_rps, tau);
        let (omega, alpha) = self.slerp.body_rates(s.rate, s.accel);
        Motion {
            pose: Pose {
                position_m: Vector3::new(x.value, y.value, z.value),
                orientation: self.slerp.at(s.value),
            },
            velocity_mps: Vector3::new(x.rate, y.rate, z.rate),
            acceleration_mps2: Vector3::new(x.accel, y.accel, z.accel),
            angular_velocity_rps: omega,
            angular_acceleration_rps2: alpha,
        }
    }

    /// Translational jerk and body-frame angular jerk `2φ s⃛` at `tau`.
    pub fn jerk(&self, tau: Seconds) -> (Vector3<f64>, Vector3<f64>) {
        let tau = tau.max(0.0).min(self.duration_s());
        let [x, y, z] = self.axes(tau);
        let s = basis::s1_rest(self.omega_rps, tau);
        (
            Vector3::new(x.jerk, y.jerk, z.jerk),
            self.slerp.phi * (2.0 * s.jerk),
        )
    }
}

/// A single leg is a trajectory too (searches verify legs one by one).
impl Trajectory for Leg {
    fn duration_s(&self) -> Seconds {
        Leg::duration_s(self)
    }

    fn motion(&self, t_s: Seconds) -> Motion {
        Leg::motion(self, t_s)
    }

    fn segments(&self) -> Vec<Segment> {
        Segment::whole("point_to_point", Leg::duration_s(self))
    }
}

/// The natural segment frequency for a leg whose mid-height is `mid_z_m`
/// (Eq. 5.30/6.30: `ω_i = √(g/−E_i)`, `E_i = (z_i + z_{i+1})/2`).
///
/// Computed for any geometry as the natural frequency `√(K/m)` of the
/// equivalent springs holding the platform at rest at height `E_i` below
/// the centroid of the base anchors (Eqs. 2.7–2.13, 4.24–4.31). With all
/// anchors in `z = 0` and a point mass this is exactly `√(g/−E_i)`; for the
/// six-DOF platform it is `√(g/−(E_i + d))`, `d` the height of the
/// attachment plane above the centre of mass, where the thesis' (6.30)
/// drops `d`.
pub fn natural_frequency_rps(
    robot: &crate::Robot,
    mid_z_m: f64,
) -> Result<f64, crate::equivalent_spring::EquilibriumError> {
    let n = robot.cables.len() as f64;
    let c = robot.cables.iter().map(|c| c.base_m).sum::<Vector3<f64>>() / n;
    let pose = Pose::at(Vector3::new(c.x, c.y, mid_z_m));
    crate::equivalent_spring::at_equilibrium(robot, &pose).map(|s| s.omega_n_rps)
}

/// A point-to-point trajectory: legs back to back from `t = 0`.
#[derive(Debug, Clone, PartialEq)]
pub struct PointToPoint {
    legs: Vec<Leg>,
    /// Start time of each leg.
    starts_s: Vec<Seconds>,
    duration_s: Seconds,
}

impl PointToPoint {
    /// Legs played back to back. Each leg's start should be the previous
    /// leg's end, with the carried acceleration of Eq. 5.26 (see [`Self::through`]).
    ///
    /// # Panics
    /// If `legs` is empty.
    pub fn new(legs: Vec<Leg>) -> PointToPoint {
        assert!(!legs.is_empty(), "a point-to-point trajectory needs a leg");
        let mut starts_s = Vec::with_capacity(legs.len());
        let mut t = 0.0;
        for leg in &legs {
            starts_s.push(t);
            t += leg.duration_s();
        }
        PointToPoint {
            legs,
            starts_s,
            duration_s: t,
        }
    }

    /// The trajectory through `poses` (at least two), starting from rest,
    /// leg `i` at `omegas_rps[i]` (one per leg), accelerations carried by
    /// the recursion (5.26).
    ///
    /// # Panics
    /// If there are fewer than two poses or the frequency count is wrong.
    pub fn through(poses: &[Pose], omegas_rps: &[f64]) -> PointToPoint {
        assert!(poses.len() >= 2 && omegas_rps.len() == poses.len() - 1);
        let mut legs = Vec::with_capacity(omegas_rps.len());
        let mut accel = Vector3::zeros();
        for (pair, &w) in poses.windows(2).zip(omegas_rps) {
            let leg = Leg::new(pair[0], pair[1], w, accel);
            accel = leg.end_accel_mps2();
            legs.push(leg);
        }
        PointToPoint::new(legs)
    }

    pub fn legs(&self) -> &[Leg] {
        &self.legs
    }

    /// Start time of each leg [s].
    pub fn starts_s(&self) -> &[Seconds] {
        &self.starts_s
    }

    /// The leg playing at `t_s` and the time into it.
    pub fn leg_at(&self, t_s: Seconds) -> (usize, Seconds) {
        let i = self
            .starts_s
            .partition_point(|&s| s <= t_s)
            .saturating_sub(1);
        (i, t_s - self.starts_s[i])
    }

    /// The acceleration at the very end (zero when the trajectory returns
    /// to rest).
    pub fn end_accel_mps2(&self) -> Vector3<f64> {
        self.legs[self.legs.len() - 1].end_accel_mps2()
    }
}

impl Trajectory for PointToPoint {
    fn duration_s(&self) -> Seconds {
        self.duration_s
    }

    fn motion(&self, t_s: Seconds) -> Motion {
        let (i, tau) = self.leg_at(t_s.max(0.0).min(self.duration_s));
        self.legs[i].motion(tau)
    }

    fn segments(&self) -> Vec<Segment> {
        self.legs
            .iter()
            .zip(&self.starts_s)
            .map(|(l, &s)| Segment {
                kind: "point_to_point".into(),
                start_s: s,
                duration_s: l.duration_s(),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quat;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn pose(x: f64, y: f64, z: f64, tilt: f64) -> Pose {
        Pose {
            position_m: Vector3::new(x, y, z),
            orientation: quat::from_tilt_torsion(y.atan2(x), tilt, 0.0),
        }
    }

    fn random_sequence() -> impl Strategy<Value = (Vec<Pose>, Vec<f64>)> {
        proptest::collection::vec(
            (
                -0.5..0.5f64,
                -0.5..0.5f64,
                -1.8..-0.8f64,
                0.0..0.8f64,
                2.0..3.5f64,
            ),
            3..12,
        )
        .prop_map(|v| {
            let poses = v.iter().map(|p| pose(p.0, p.1, p.2, p.3)).collect();
            let omegas = v.iter().skip(1).map(|p| p.4).collect();
            (poses, omegas)
        })
    }

    proptest! {
        /// At every join: position at the target, zero velocity, zero
        /// vertical and angular acceleration, continuous acceleration.
        #[test]
        fn joins_are_continuous_and_at_rest((poses, omegas) in random_sequence()) {
            let traj = PointToPoint::through(&poses, &omegas);
            let eps = 1e-9;
            for (i, leg) in traj.legs().iter().enumerate() {
                let start = leg.motion(0.0);
                let end = leg.motion(leg.duration_s());
                prop_assert!((start.pose.position_m - poses[i].position_m).norm() < 1e-12);
                prop_assert!((end.pose.position_m - poses[i + 1].position_m).norm() < 1e-12);
                prop_assert!(end.pose.orientation.angle_to(&poses[i + 1].orientation) < 1e-7);
                for m in [start, end] {
                    prop_assert!(m.velocity_mps.norm() < eps);
                    prop_assert!(m.angular_velocity_rps.norm() < eps);
                    prop_assert!(m.acceleration_mps2.z.abs() < eps);
                    prop_assert!(m.angular_acceleration_rps2.norm() < eps);
                }
                if let Some(next) = traj.legs().get(i + 1) {
                    let a = next.motion(0.0).acceleration_mps2;
                    prop_assert!((a - end.acceleration_mps2).norm() < 1e-9);
                    prop_assert!((next.start_accel_mps2 - leg.end_accel_mps2()).norm() < 1e-12);
                } else {
                    prop_assert!((traj.end_accel_mps2() - end.acceleration_mps2).norm() < 1e-9);
                }
            }
            // The trajectory-level evaluation agrees across each join.
            for &s in &traj.starts_s()[1..] {
                let (a, b) = (traj.motion(s - 1e-9), traj.motion(s + 1e-9));
                prop_assert!((a.acceleration_mps2 - b.acceleration_mps2).norm() < 1e-6);
                prop_assert!((a.pose.position_m - b.pose.position_m).norm() < 1e-9);
            }
        }

        /// Velocity and acceleration are the derivatives of the pose.
        #[test]
        fn rates_are_derivatives((poses, omegas) in random_sequence(), frac in 0.02..0.98f64) {
            let traj = PointToPoint::through(&poses, &omegas);
            let leg = &traj.legs()[0];
            let t = frac * leg.duration_s();
            let h = 1e-6;
            let (m, mp, mm) = (leg.motion(t), leg.motion(t + h), leg.motion(t - h));
            let v = (mp.pose.position_m - mm.pose.position_m) / (2.0 * h);
            prop_assert!((v - m.velocity_mps).norm() < 1e-6);
            let a = (mp.velocity_mps - mm.velocity_mps) / (2.0 * h);
            prop_assert!((a - m.acceleration_mps2).norm() < 1e-5);
            let dw = (mp.angular_velocity_rps - mm.angular_velocity_rps) / (2.0 * h);
            prop_assert!((dw - m.angular_acceleration_rps2).norm() < 1e-5);
            let (jerk, _) = leg.jerk(t);
            let j = (mp.acceleration_mps2 - mm.acceleration_mps2) / (2.0 * h);
            prop_assert!((j - jerk).norm() < 1e-4);
        }
    }

    #[test]
    fn natural_frequency_is_eq_5_30() {
        let robot = crate::Robot::laval_3dof();
        let w = natural_frequency_rps(&robot, -1.2).unwrap();
        assert_relative_eq!(w, (9.81f64 / 1.2).sqrt(), epsilon = 1e-12);
        let six = crate::Robot::laval_6dof(0.035);
        let w = natural_frequency_rps(&six, -1.5).unwrap();
        assert_relative_eq!(w, (9.81f64 / (1.5 - 0.035)).sqrt(), epsilon = 1e-9);
    }

    #[test]
    fn first_leg_is_a_straight_line_from_rest() {
        let poses = [pose(0.0, 0.0, -1.2, 0.0), pose(0.6, 0.3, -1.0, 0.3)];
        let traj = PointToPoint::through(&poses, &[2.8]);
        for i in 0..=20 {
            let p = traj
                .motion(traj.duration_s() * i as f64 / 20.0)
                .pose
                .position_m;
            assert_relative_eq!(p.x * 0.3, p.y * 0.6, epsilon = 1e-12);
        }
    }
}
