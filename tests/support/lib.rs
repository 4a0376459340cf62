//! Shared helpers for the workspace tests and benches: proptest strategies
//! and test-only trajectories with known closed-form derivatives.

use cspr_core::Robot;
use cspr_core::motion::{Motion, Pose, Seconds};
use cspr_core::quat;
use cspr_core::robot::{Cable, PlatformKind};
use cspr_core::trajectory::{Segment, Trajectory};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use proptest::prelude::*;

/// Uniform-ish random unit quaternions.
pub fn unit_quaternion() -> impl Strategy<Value = UnitQuaternion<f64>> {
    (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64)
        .prop_filter("non-zero", |(w, x, y, z)| {
            w * w + x * x + y * y + z * z > 1e-2
        })
        .prop_map(|(w, x, y, z)| UnitQuaternion::new_normalize(Quaternion::new(w, x, y, z)))
}

/// Positions under the laval-3dof anchor triangle, well inside its prism.
pub fn point_under_3dof() -> impl Strategy<Value = Vector3<f64>> {
    (-0.2..0.2f64, -0.2..0.2f64, -2.0..-0.5f64).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// A rigid-body motion with a two-axis rotation
/// `Q(t) = Q₀ · R(u₁, α(t)) · R(u₂, β(t))`, harmonic α, β and a harmonic
/// translation, with exact body-frame `ω` and `ω̇`:
/// `ω = α̇ R₂ᵀu₁ + β̇ u₂`, `ω̇ = α̈ R₂ᵀu₁ − α̇β̇ (u₂ × R₂ᵀu₁) + β̈ u₂`.
#[derive(Debug, Clone, Copy)]
pub struct TumblingMotion {
    pub center_m: Vector3<f64>,
    pub amplitude_m: Vector3<f64>,
    pub omega_rps: f64,
    pub q0: UnitQuaternion<f64>,
    pub u1: Vector3<f64>,
    pub u2: Vector3<f64>,
    pub alpha_amp_rad: f64,
    pub beta_amp_rad: f64,
    pub duration_s: f64,
}

impl Trajectory for TumblingMotion {
    fn duration_s(&self) -> Seconds {
        self.duration_s
    }

    fn motion(&self, t: Seconds) -> Motion {
        let w = self.omega_rps;
        let (s, c) = (w * t).sin_cos();
        let (s2, c2) = (1.3 * w * t).sin_cos();
        let (a, da, dda) = (
            self.alpha_amp_rad * s,
            self.alpha_amp_rad * w * c,
            -self.alpha_amp_rad * w * w * s,
        );
        let w2 = 1.3 * w;
        let (b, db, ddb) = (
            self.beta_amp_rad * s2,
            self.beta_amp_rad * w2 * c2,
            -self.beta_amp_rad * w2 * w2 * s2,
        );
        let r2 = quat::axis_angle(&self.u2, b);
        let u1b = r2.inverse() * self.u1;
        let q = self.q0 * quat::axis_angle(&self.u1, a) * r2;
        let amp = self.amplitude_m;
        Motion {
            pose: Pose {
                position_m: self.center_m + Vector3::new(amp.x * s, amp.y * c, amp.z * s2),
                orientation: q,
            },
            velocity_mps: Vector3::new(amp.x * w * c, -amp.y * w * s, amp.z * w2 * c2),
            acceleration_mps2: Vector3::new(
                -amp.x * w * w * s,
                -amp.y * w * w * c,
                -amp.z * w2 * w2 * s2,
            ),
            angular_velocity_rps: u1b * da + self.u2 * db,
            angular_acceleration_rps2: u1b * dda - self.u2.cross(&u1b) * (da * db) + self.u2 * ddb,
        }
    }

    fn segments(&self) -> Vec<Segment> {
        vec![Segment {
            kind: "tumbling".into(),
            start_s: 0.0,
            duration_s: self.duration_s,
        }]
    }
}

/// Four anchors at the corners of a 2 m square, at three heights
/// (`examples/4cable-point-mass-circle.json`).
pub fn skycam(heights: [f64; 4]) -> Robot {
    let corners = [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]];
    let cables = (0..4)
        .map(|j| {
            Cable::new(
                Vector3::new(corners[j][0], corners[j][1], heights[j]),
                Vector3::zeros(),
            )
        })
        .collect();
    Robot::new(
        PlatformKind::PointMass,
        1.0,
        Matrix3::zeros(),
        cables,
        Robot::default_gravity(PlatformKind::PointMass),
        f64::INFINITY,
    )
    .unwrap()
}

/// An 8-cable spatial platform: anchors on a circle of radius 1 m at
/// `z = 0`, attachments on a square of half-side 0.1 m, cables crossed.
pub fn rigid8() -> Robot {
    let cables = (0..8usize)
        .map(|j| {
            let b = std::f64::consts::FRAC_PI_4 * j as f64 + std::f64::consts::PI / 8.0;
            let corner = [[0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1], [0.1, -0.1]][j.div_ceil(2) % 4];
            Cable::new(
                Vector3::new(b.cos(), b.sin(), 0.0),
                Vector3::new(corner[0], corner[1], 0.05 * (j % 2) as f64),
            )
        })
        .collect();
    Robot::new(
        PlatformKind::Rigid,
        2.0,
        Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.015)),
        cables,
        Robot::default_gravity(PlatformKind::Rigid),
        f64::INFINITY,
    )
    .unwrap()
}

/// Simulate `robot` (RK4, step `h`) under the tensions planned for `traj`
/// and return the largest position and orientation errors over `[0, t_end]`.
pub fn track(robot: &Robot, traj: &dyn Trajectory, t_end: f64, h: f64) -> (f64, f64) {
    let tension_at = |t: f64| -> [f64; cspr_core::robot::MAX_CABLES] {
        cspr_core::dynamics::inverse_dynamics(robot, &traj.motion(t))
            .expect("plan is regular")
            .1
            .tension_n
    };
    let mut s = cspr_core::sim::BodyState::from_motion(&traj.motion(0.0));
    let (mut e_pos, mut e_rot) = (0.0f64, 0.0f64);
    for i in 0..(t_end / h).round() as usize {
        let t = i as f64 * h;
        s = cspr_core::sim::rk4_step(robot, &s, t, h, &tension_at);
        let want = traj.motion(t + h).pose;
        e_pos = e_pos.max((s.position_m - want.position_m).norm());
        e_rot = e_rot.max(s.orientation.angle_to(&want.orientation));
    }
    (e_pos, e_rot)
}
