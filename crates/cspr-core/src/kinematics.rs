//! Inverse kinematics: cable vectors `ρ_j = p + Q a_j − b_j` (Eq. 4.1; 2.5
//! with `a_j = 0`), lengths, unit vectors `e_j = ρ_j/ρ_j` and the length
//! rates and accelerations the winches must follow.

use crate::motion::Motion;
use crate::robot::{MAX_CABLES, PlatformKind, Robot};
use nalgebra::Vector3;

/// Cable geometry and length derivatives for one motion sample.
/// Arrays hold `n` used entries (`n = robot.cables.len()`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableKinematics {
    pub n: usize,
    /// `Q a_j`, the attachment offset in the fixed frame [m].
    pub attach_world_m: [Vector3<f64>; MAX_CABLES],
    /// `ρ_j = |ρ_j|` [m].
    pub length_m: [f64; MAX_CABLES],
    /// `e_j = ρ_j/ρ_j`, the unit vector from base to platform.
    pub unit: [Vector3<f64>; MAX_CABLES],
    /// `ρ̇_j` [m/s].
    pub rate_mps: [f64; MAX_CABLES],
    /// `ρ̈_j` [m/s²].
    pub accel_mps2: [f64; MAX_CABLES],
}

impl CableKinematics {
    /// `ρ_j = ρ_j e_j`, from base anchor to platform attachment, fixed frame [m]
    /// (not stored: every sample would carry 144 more bytes).
    #[inline]
    pub fn rho_m(&self, j: usize) -> Vector3<f64> {
        self.unit[j] * self.length_m[j]
    }

    /// All entries zero (a constant, so filling a fresh value costs no copies).
    const ZERO: CableKinematics = {
        const O: Vector3<f64> = Vector3::new(0.0, 0.0, 0.0);
        CableKinematics {
            n: 0,
            attach_world_m: [O; MAX_CABLES],
            length_m: [0.0; MAX_CABLES],
            unit: [O; MAX_CABLES],
            rate_mps: [0.0; MAX_CABLES],
            accel_mps2: [0.0; MAX_CABLES],
        }
    };

    /// Store cable `j` from its vector `ρ`, attachment `Qa` and the
    /// derivatives `ρ̇`, `ρ̈` of its vector.
    #[inline(always)]
    fn set(
        &mut self,
        j: usize,
        rho: Vector3<f64>,
        qa: Vector3<f64>,
        rho_dot: &Vector3<f64>,
        rho_ddot: &Vector3<f64>,
    ) {
        let len = rho.norm();
        // One division per cable, not four.
        let inv = 1.0 / len;
        let e = rho * inv;
        let rate = e.dot(rho_dot);
        self.attach_world_m[j] = qa;
        self.length_m[j] = len;
        self.unit[j] = e;
        self.rate_mps[j] = rate;
        self.accel_mps2[j] = (rho_dot.norm_squared() - rate * rate) * inv + e.dot(rho_ddot);
    }
}

/// Cable kinematics of `robot` at `motion`.
///
/// With `ω_w = Q ω` and `α_w = Q ω̇` the fixed-frame angular rates,
/// `ρ̇_j = ṗ + ω_w × Qa_j`, `ρ̈_j = p̈ + α_w × Qa_j + ω_w × (ω_w × Qa_j)`, and
/// `ρ̇ = e·ρ̇`, `ρ̈ = (|ρ̇|² + ρ·ρ̈ − ρ̇²)/ρ`.
#[inline(always)]
pub fn cable_kinematics(robot: &Robot, motion: &Motion) -> CableKinematics {
    let mut out = CableKinematics {
        n: robot.cables.len(),
        ..CableKinematics::ZERO
    };
    if robot.kind == PlatformKind::PointMass {
        // No attachment offsets and no rotation: ρ̇ = ṗ, ρ̈ = p̈.
        for (j, cable) in robot.cables.iter().enumerate() {
            out.set(
                j,
                motion.pose.position_m - cable.base_m,
                Vector3::zeros(),
                &motion.velocity_mps,
                &motion.acceleration_mps2,
            );
        }
    } else {
        // Q once as a matrix: 15 flops per attachment instead of ~30 for q·a·q*.
        let q = motion.pose.orientation.to_rotation_matrix();
        let w = q * motion.angular_velocity_rps;
        let alpha = q * motion.angular_acceleration_rps2;
        for (j, cable) in robot.cables.iter().enumerate() {
            let qa = q * cable.attach_m;
            let wqa = w.cross(&qa);
            let rho_dot = motion.velocity_mps + wqa;
            let rho_ddot = motion.acceleration_mps2 + alpha.cross(&qa) + w.cross(&wqa);
            out.set(
                j,
                motion.pose.position_m + qa - cable.base_m,
                qa,
                &rho_dot,
                &rho_ddot,
            );
        }
    }
    // One exit, so the result is built in place (an early return costs a
    // 600-byte copy per sample).
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::Pose;
    use crate::quat;
    use approx::assert_relative_eq;

    /// Length rates and accelerations agree with finite differences of the
    /// lengths along a rotating, translating motion.
    #[test]
    fn rates_match_finite_differences() {
        let robot = Robot::laval_6dof(0.035);
        let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
        let motion_at = |t: f64| {
            let angle = 0.4 * (1.3 * t).sin();
            let (rate, acc) = (0.4 * 1.3 * (1.3 * t).cos(), -0.4 * 1.69 * (1.3 * t).sin());
            Motion {
                pose: Pose {
                    position_m: Vector3::new(0.2 * t.cos(), 0.1 * t, -1.0 - 0.1 * t * t),
                    orientation: quat::axis_angle(&axis, angle),
                },
                velocity_mps: Vector3::new(-0.2 * t.sin(), 0.1, -0.2 * t),
                acceleration_mps2: Vector3::new(-0.2 * t.cos(), 0.0, -0.2),
                angular_velocity_rps: axis * rate,
                angular_acceleration_rps2: axis * acc,
            }
        };
        let (t, h) = (0.7, 1e-5);
        let k = cable_kinematics(&robot, &motion_at(t));
        let kp = cable_kinematics(&robot, &motion_at(t + h));
        let km = cable_kinematics(&robot, &motion_at(t - h));
        for j in 0..6 {
            let rate = (kp.length_m[j] - km.length_m[j]) / (2.0 * h);
            let acc = (kp.length_m[j] - 2.0 * k.length_m[j] + km.length_m[j]) / (h * h);
            assert_relative_eq!(k.rate_mps[j], rate, epsilon = 1e-8);
            assert_relative_eq!(k.accel_mps2[j], acc, epsilon = 1e-4);
        }
    }
}
