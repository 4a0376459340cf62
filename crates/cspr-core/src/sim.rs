//! Forward dynamics: the platform as a free rigid body (or point mass, or
//! planar body) pulled by given cable tensions along the cables' actual
//! directions, integrated with classical RK4. Used to cross-check the
//! inverse dynamics independently of its formulas: driven by the planned
//! tensions, the simulated platform must follow the plan.
//!
//! Equations (fixed frame, body-frame `ω`):
//! `m p̈ = Σ −f_j e_j + m g`,
//! `I ω̇ = Qᵀ Σ (Q a_j × −f_j e_j) − ω × I ω`, `q̇ = ½ q ⊗ (0, ω)`.
//! A planar body keeps only the in-plane force and the moment about `z`.

use crate::kinematics::cable_kinematics;
use crate::motion::{Motion, Pose};
use crate::robot::{MAX_CABLES, PlatformKind, Robot};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// Simulated state: pose, linear velocity, body-frame angular velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    pub position_m: Vector3<f64>,
    pub orientation: UnitQuaternion<f64>,
    pub velocity_mps: Vector3<f64>,
    pub angular_velocity_rps: Vector3<f64>,
}

impl BodyState {
    /// The state a planned motion prescribes.
    pub fn from_motion(m: &Motion) -> Self {
        BodyState {
            position_m: m.pose.position_m,
            orientation: m.pose.orientation,
            velocity_mps: m.velocity_mps,
            angular_velocity_rps: m.angular_velocity_rps,
        }
    }
}

/// Time derivative of the state: (ṗ, q̇ as a raw quaternion, v̇, ω̇).
type Derivative = (Vector3<f64>, Quaternion<f64>, Vector3<f64>, Vector3<f64>);

fn derivative(robot: &Robot, s: &BodyState, tension_n: &[f64; MAX_CABLES]) -> Derivative {
    let mut m = Motion::rest(Pose {
        position_m: s.position_m,
        orientation: s.orientation,
    });
    m.velocity_mps = s.velocity_mps;
    m.angular_velocity_rps = s.angular_velocity_rps;
    let kin = cable_kinematics(robot, &m);
    let (force, moment) = crate::dynamics::cable_wrench(&kin, tension_n);
    let mut acc = force / robot.mass_kg + robot.gravity_mps2;
    let w = s.angular_velocity_rps;
    let dw = match robot.kind {
        PlatformKind::PointMass => Vector3::zeros(),
        PlatformKind::Planar => {
            acc.z = 0.0;
            Vector3::new(0.0, 0.0, moment.z / robot.inertia_kgm2[(2, 2)])
        }
        PlatformKind::Rigid => {
            let i = &robot.inertia_kgm2;
            let body_moment = s.orientation.inverse() * moment;
            i.try_inverse().expect("validated inertia is invertible")
                * (body_moment - w.cross(&(i * w)))
        }
    };
    let qdot = s.orientation.into_inner() * Quaternion::from_imag(w) * 0.5;
    (s.velocity_mps, qdot, acc, dw)
}

fn advance(s: &BodyState, d: &Derivative, h: f64) -> BodyState {
    BodyState {
        position_m: s.position_m + d.0 * h,
        orientation: UnitQuaternion::new_normalize(s.orientation.into_inner() + d.1 * h),
        velocity_mps: s.velocity_mps + d.2 * h,
        angular_velocity_rps: s.angular_velocity_rps + d.3 * h,
    }
}

/// One RK4 step of length `h` from time `t`, with tensions given as a
/// function of time (held along the actual cable directions).
pub fn rk4_step(
    robot: &Robot,
    s: &BodyState,
    t: f64,
    h: f64,
    tension_at: &impl Fn(f64) -> [f64; MAX_CABLES],
) -> BodyState {
    let k1 = derivative(robot, s, &tension_at(t));
    let k2 = derivative(robot, &advance(s, &k1, h / 2.0), &tension_at(t + h / 2.0));
    let k3 = derivative(robot, &advance(s, &k2, h / 2.0), &tension_at(t + h / 2.0));
    let k4 = derivative(robot, &advance(s, &k3, h), &tension_at(t + h));
    let sum = (
        k1.0 + (k2.0 + k3.0) * 2.0 + k4.0,
        k1.1 + (k2.1 + k3.1) * 2.0 + k4.1,
        k1.2 + (k2.2 + k3.2) * 2.0 + k4.2,
        k1.3 + (k2.3 + k3.3) * 2.0 + k4.3,
    );
    advance(s, &sum, h / 6.0)
}
