//! Inverse kinematics: cable vectors `ρ_j = p + Q a_j − b_j` (Eq. 4.1; 2.5
//! with `a_j = 0`), lengths, unit vectors `e_j = ρ_j/ρ_j` and the length
//! rates and accelerations the winches must follow.
//!
//! A cable over a swivelling pulley ([`crate::pulley`]) leaves from the
//! pulley's exit point `C_j` instead of `b_j`: `e_j` is the direction of its
//! free segment `C_j → p + Q a_j` (what the structure matrix uses), and the
//! length, rate and acceleration are those of the cable the winch winds, the
//! free length plus the arc on the pulley.

use crate::motion::Motion;
use crate::pulley;
use crate::robot::{Cable, MAX_CABLES, PlatformKind, Robot};
use nalgebra::Vector3;

/// Cable geometry and length derivatives for one motion sample.
/// Arrays hold `n` used entries (`n = robot.cables.len()`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableKinematics {
    pub n: usize,
    /// `Q a_j`, the attachment offset in the fixed frame [m].
    pub attach_world_m: [Vector3<f64>; MAX_CABLES],
    /// `ρ_j = |ρ_j|`, the length the winch winds [m] (over a pulley: the
    /// free length plus the wrapped arc).
    pub length_m: [f64; MAX_CABLES],
    /// The free (straight) length from where the cable leaves the base
    /// (`b_j`, or the pulley's exit point) to the platform [m]; equal to
    /// `length_m` without a pulley.
    pub free_length_m: [f64; MAX_CABLES],
    /// `e_j = ρ_j/ρ_j`, the unit vector from base (or pulley exit point) to platform.
    pub unit: [Vector3<f64>; MAX_CABLES],
    /// `ρ̇_j` [m/s].
    pub rate_mps: [f64; MAX_CABLES],
    /// `ρ̈_j` [m/s²].
    pub accel_mps2: [f64; MAX_CABLES],
}

impl CableKinematics {
    /// The free cable vector, from base anchor (or pulley exit point) to
    /// platform attachment, fixed frame [m] (not stored: every sample would
    /// carry 144 more bytes).
    #[inline]
    pub fn rho_m(&self, j: usize) -> Vector3<f64> {
        self.unit[j] * self.free_length_m[j]
    }

    /// All entries zero (a constant, so filling a fresh value costs no copies).
    pub const ZERO: CableKinematics = {
        const O: Vector3<f64> = Vector3::new(0.0, 0.0, 0.0);
        CableKinematics {
            n: 0,
            attach_world_m: [O; MAX_CABLES],
            length_m: [0.0; MAX_CABLES],
            free_length_m: [0.0; MAX_CABLES],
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
        self.free_length_m[j] = len;
        self.unit[j] = e;
        self.rate_mps[j] = rate;
        self.accel_mps2[j] = (rho_dot.norm_squared() - rate * rate) * inv + e.dot(rho_ddot);
    }

    /// Store cable `j` over its pulley from the attachment point `A = p + Qa`
    /// (fixed frame) and its velocity and acceleration ([`crate::pulley`]).
    #[cold]
    #[inline(never)]
    fn set_pulley(
        &mut self,
        j: usize,
        cable: &Cable,
        attach: Vector3<f64>,
        qa: Vector3<f64>,
        a_dot: &Vector3<f64>,
        a_ddot: &Vector3<f64>,
    ) {
        let Some(p) = &cable.pulley else { return };
        let g = pulley::geometry(p, &cable.base_m, &attach);
        self.attach_world_m[j] = qa;
        self.length_m[j] = g.length_m;
        self.free_length_m[j] = g.free_length_m;
        self.unit[j] = g.unit;
        self.rate_mps[j] = g.unit.dot(a_dot);
        self.accel_mps2[j] = g.length_accel(a_dot, a_ddot);
    }
}

/// Cable kinematics of `robot` at `motion`.
///
/// With `ω_w = Q ω` and `α_w = Q ω̇` the fixed-frame angular rates,
/// `ρ̇_j = ṗ + ω_w × Qa_j`, `ρ̈_j = p̈ + α_w × Qa_j + ω_w × (ω_w × Qa_j)`, and
/// `ρ̇ = e·ρ̇`, `ρ̈ = (|ρ̇|² + ρ·ρ̈ − ρ̇²)/ρ`.
#[inline(always)]
pub fn cable_kinematics(robot: &Robot, motion: &Motion) -> CableKinematics {
    let mut out = CableKinematics::ZERO;
    cable_kinematics_into(robot, motion, &mut out);
    // One exit, so the result is built in place (an early return costs a
    // 600-byte copy per sample).
    out
}

/// [`cable_kinematics`] written into `out` (its `n` and first `n` entries;
/// the others are left as they are), so a caller that keeps one value per
/// sample stream moves nothing. The thesis' robots, three and six cables,
/// run a loop of fixed length (unrolled, no per-cable bound checks).
#[inline(always)]
pub fn cable_kinematics_into(robot: &Robot, motion: &Motion, out: &mut CableKinematics) {
    out.n = robot.cables.len();
    match robot.cables.len() {
        3 => fill::<3>(robot, motion, out),
        6 => fill::<6>(robot, motion, out),
        _ => fill_any(robot, motion, out),
    }
}

/// [`fill`] for any cable count (out of line: the redundant robots; the
/// common eight-cable platform with a loop of fixed length too).
#[inline(never)]
fn fill_any(robot: &Robot, motion: &Motion, out: &mut CableKinematics) {
    match robot.cables.len() {
        8 => fill::<8>(robot, motion, out),
        _ => fill::<0>(robot, motion, out),
    }
}

/// The kinematics of the cables `0..N` (`N = 0`: all of them).
#[inline(always)]
fn fill<const N: usize>(robot: &Robot, motion: &Motion, out: &mut CableKinematics) {
    let cables = if N == 0 {
        &robot.cables[..]
    } else {
        &robot.cables[..N]
    };
    if robot.kind == PlatformKind::PointMass {
        // No attachment offsets and no rotation: ρ̇ = ṗ, ρ̈ = p̈.
        for (j, cable) in cables.iter().enumerate() {
            if cable.pulley.is_some() {
                out.set_pulley(
                    j,
                    cable,
                    motion.pose.position_m,
                    Vector3::zeros(),
                    &motion.velocity_mps,
                    &motion.acceleration_mps2,
                );
                continue;
            }
            out.set(
                j,
                motion.pose.position_m - cable.base_m,
                Vector3::zeros(),
                &motion.velocity_mps,
                &motion.acceleration_mps2,
            );
        }
    } else if motion.angular_velocity_rps == Vector3::zeros()
        && motion.angular_acceleration_rps2 == Vector3::zeros()
    {
        // A translation at constant orientation (the periodic family, a
        // rigid body at rest): ω = ω̇ = 0 makes ρ̇ = ṗ, ρ̈ = p̈, the general
        // branch's values (its rotational terms are exact zeros).
        let q = motion.pose.orientation.to_rotation_matrix();
        for (j, cable) in cables.iter().enumerate() {
            let qa = q * cable.attach_m;
            if cable.pulley.is_some() {
                let attach = motion.pose.position_m + qa;
                out.set_pulley(
                    j,
                    cable,
                    attach,
                    qa,
                    &motion.velocity_mps,
                    &motion.acceleration_mps2,
                );
                continue;
            }
            out.set(
                j,
                motion.pose.position_m + qa - cable.base_m,
                qa,
                &motion.velocity_mps,
                &motion.acceleration_mps2,
            );
        }
    } else {
        // Q once as a matrix: 15 flops per attachment instead of ~30 for q·a·q*.
        let q = motion.pose.orientation.to_rotation_matrix();
        let w = q * motion.angular_velocity_rps;
        let alpha = q * motion.angular_acceleration_rps2;
        for (j, cable) in cables.iter().enumerate() {
            let qa = q * cable.attach_m;
            let wqa = w.cross(&qa);
            let rho_dot = motion.velocity_mps + wqa;
            let rho_ddot = motion.acceleration_mps2 + alpha.cross(&qa) + w.cross(&wqa);
            if cable.pulley.is_some() {
                let attach = motion.pose.position_m + qa;
                out.set_pulley(j, cable, attach, qa, &rho_dot, &rho_ddot);
                continue;
            }
            out.set(
                j,
                motion.pose.position_m + qa - cable.base_m,
                qa,
                &rho_dot,
                &rho_ddot,
            );
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::motion::Pose;
    use crate::quat;
    use approx::assert_relative_eq;

    /// CAROCA with its published pulley set (CASPR `with_rotating_pulleys`:
    /// radius 0.045 m, cable entering upwards at the frame's top corners;
    /// attachments from the centre of mass, which is the joint frame there).
    pub(crate) fn caroca_pulleys() -> Robot {
        use crate::robot::{Cable, Pulley};
        let b = [
            [1.659, -2.850, 3.221],
            [1.350, -3.159, 3.221],
            [-1.350, -3.159, 3.221],
            [-1.659, -2.850, 3.221],
            [-1.659, 2.850, 3.221],
            [-1.350, 3.159, 3.221],
            [1.359, 3.159, 3.221],
            [1.659, 2.850, 3.221],
        ];
        let a = [
            [0.16, 0.14, 0.105],
            [-0.13, -0.21, -0.105],
            [0.13, -0.21, 0.105],
            [-0.16, 0.14, -0.105],
            [-0.16, -0.14, 0.105],
            [0.13, 0.21, -0.105],
            [-0.13, 0.21, 0.105],
            [0.16, -0.14, -0.105],
        ];
        let cables = (0..8)
            .map(|j| Cable {
                base_m: Vector3::from(b[j]),
                attach_m: Vector3::from(a[j]),
                pulley: Some(Pulley {
                    axis: Vector3::z(),
                    radius_m: 0.045,
                }),
            })
            .collect();
        Robot::new(
            PlatformKind::Rigid,
            150.0,
            nalgebra::Matrix3::from_diagonal(&Vector3::new(6.5, 20.0, 22.5)),
            cables,
            Robot::default_gravity(PlatformKind::Rigid),
            1000.0,
        )
        .unwrap()
    }

    /// The numbers for CAROCA at its home pose `p = (0, 0, 1)`: the
    /// pulleys add 58.6–62.2 mm of cable per winch over the point-to-point
    /// length, and turn the direction by about 1°.
    #[test]
    fn caroca_pulleys_add_cable_at_home() {
        let robot = caroca_pulleys();
        let mut plain = robot.clone();
        for c in &mut plain.cables {
            c.pulley = None;
        }
        let home = Motion::rest(Pose::at(Vector3::new(0.0, 0.0, 1.0)));
        let (k, k0) = (
            cable_kinematics(&robot, &home),
            cable_kinematics(&plain, &home),
        );
        let mut extra = (f64::INFINITY, 0.0f64);
        let mut turn = (f64::INFINITY, 0.0f64);
        for j in 0..8 {
            let mm = (k.length_m[j] - k0.length_m[j]) * 1e3;
            extra = (extra.0.min(mm), extra.1.max(mm));
            let deg = k.unit[j].angle(&k0.unit[j]).to_degrees();
            turn = (turn.0.min(deg), turn.1.max(deg));
            assert!(k.free_length_m[j] < k.length_m[j]);
        }
        assert!(
            (58.5..58.7).contains(&extra.0) && (62.1..62.3).contains(&extra.1),
            "{extra:?}"
        );
        // 1.00–1.02° at home (the 1.0–1.5° spans its demo path).
        assert!(turn.0 >= 0.99 && turn.1 <= 1.5, "{turn:?}");
    }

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
        // The thesis robot, and CAROCA over its pulleys (shifted to its
        // workspace).
        let lift = Vector3::new(0.0, 0.0, 2.5);
        for (robot, offset) in [(robot, Vector3::zeros()), (caroca_pulleys(), lift)] {
            let at = |t: f64| {
                let mut m = motion_at(t);
                m.pose.position_m += offset;
                m
            };
            let k = cable_kinematics(&robot, &at(t));
            let kp = cable_kinematics(&robot, &at(t + h));
            let km = cable_kinematics(&robot, &at(t - h));
            for j in 0..robot.cables.len() {
                let rate = (kp.length_m[j] - km.length_m[j]) / (2.0 * h);
                let acc = (kp.length_m[j] - 2.0 * k.length_m[j] + km.length_m[j]) / (h * h);
                assert_relative_eq!(k.rate_mps[j], rate, epsilon = 1e-8);
                assert_relative_eq!(k.accel_mps2[j], acc, epsilon = 1e-4);
            }
        }
    }
}
