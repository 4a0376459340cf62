//! Platform pose and its time derivatives: the value every trajectory
//! evaluates to and every model consumes.

use nalgebra::{UnitQuaternion, Vector3};

/// Seconds, as used throughout the API.
pub type Seconds = f64;

/// Position of the centre of mass (fixed frame) and orientation `Q`
/// (moving → fixed frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub position_m: Vector3<f64>,
    pub orientation: UnitQuaternion<f64>,
}

impl Pose {
    /// A pose at `position_m` with the identity orientation.
    pub fn at(position_m: Vector3<f64>) -> Pose {
        Pose {
            position_m,
            orientation: UnitQuaternion::identity(),
        }
    }
}

/// Pose with velocity and acceleration. Angular rates are in the moving
/// (body) frame, as in the thesis (Sec. 1.5): `ω`, `ω̇`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    pub pose: Pose,
    pub velocity_mps: Vector3<f64>,
    pub acceleration_mps2: Vector3<f64>,
    /// Body-frame angular velocity `ω` [rad/s].
    pub angular_velocity_rps: Vector3<f64>,
    /// Body-frame angular acceleration `ω̇` [rad/s²].
    pub angular_acceleration_rps2: Vector3<f64>,
}

impl Motion {
    /// The platform at rest at `pose`.
    #[inline]
    pub fn rest(pose: Pose) -> Motion {
        Motion {
            pose,
            velocity_mps: Vector3::zeros(),
            acceleration_mps2: Vector3::zeros(),
            angular_velocity_rps: Vector3::zeros(),
            angular_acceleration_rps2: Vector3::zeros(),
        }
    }
}
