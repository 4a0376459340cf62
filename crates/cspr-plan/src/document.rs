//! `plan.json`: the resolved plan as a typed document that round-trips, so
//! `cspr run` (and anything else) can rebuild exactly the trajectory that
//! was verified.

use cspr_core::robot::{Cable, PlatformKind, Robot, RobotError};
use cspr_core::trajectory::{Periodic, Trajectory};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Format tag written into every plan.
pub const PLAN_FORMAT: &str = "cspr-plan/1";

/// A robot as stored in a plan (all vectors 3-D; planar robots have `z = 0`
/// and the Ch. 3 convention, `x` down).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotDoc {
    pub name: String,
    pub platform: String,
    pub mass_kg: f64,
    pub inertia_kgm2: [[f64; 3]; 3],
    pub gravity_mps2: [f64; 3],
    /// `None` when unlimited.
    pub max_tension_n: Option<f64>,
    pub cables: Vec<CableDoc>,
}

/// One cable of a [`RobotDoc`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CableDoc {
    pub base: [f64; 3],
    pub attach: [f64; 3],
}

fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn vec3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl RobotDoc {
    pub fn from_robot(name: &str, r: &Robot) -> Self {
        let i = &r.inertia_kgm2;
        RobotDoc {
            name: name.into(),
            platform: r.kind.name().into(),
            mass_kg: r.mass_kg,
            inertia_kgm2: [0, 1, 2].map(|a| [0, 1, 2].map(|b| i[(a, b)])),
            gravity_mps2: arr(&r.gravity_mps2),
            max_tension_n: r.max_tension_n.is_finite().then_some(r.max_tension_n),
            cables: r
                .cables
                .iter()
                .map(|c| CableDoc {
                    base: arr(&c.base_m),
                    attach: arr(&c.attach_m),
                })
                .collect(),
        }
    }

    pub fn to_robot(&self) -> Result<Robot, RobotError> {
        let kind = match self.platform.as_str() {
            "point_mass" => PlatformKind::PointMass,
            "planar" => PlatformKind::Planar,
            _ => PlatformKind::Rigid,
        };
        Robot::new(
            kind,
            self.mass_kg,
            Matrix3::from_fn(|a, b| self.inertia_kgm2[a][b]),
            self.cables
                .iter()
                .map(|c| Cable {
                    base_m: vec3(&c.base),
                    attach_m: vec3(&c.attach),
                })
                .collect(),
            vec3(&self.gravity_mps2),
            self.max_tension_n.unwrap_or(f64::INFINITY),
        )
    }
}

/// Equivalent springs at the equilibrium of a natural trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringsDoc {
    pub stiffness_npm: Vec<f64>,
    pub tension_n: Vec<f64>,
    pub total_stiffness_npm: f64,
    pub omega_n_rad_s: f64,
    pub w_n: [f64; 3],
    pub coupling_residual: f64,
}

/// A periodic translation at constant orientation (Eq. 2.11).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PeriodicDoc {
    pub shape: String,
    pub center: [f64; 3],
    pub cos: [f64; 3],
    pub sin: [f64; 3],
    pub omega_rad_s: f64,
    /// `natural` or `override`.
    pub frequency: String,
    pub period_s: f64,
    pub cycles: f64,
    pub duration_s: f64,
    /// `[w, x, y, z]`.
    pub orientation_quaternion: [f64; 4],
    pub equilibrium: Option<SpringsDoc>,
}

impl PeriodicDoc {
    pub fn from_periodic(
        p: &Periodic,
        shape: &str,
        natural: bool,
        springs: Option<SpringsDoc>,
    ) -> Self {
        let q = p.orientation;
        PeriodicDoc {
            shape: shape.into(),
            center: arr(&p.center_m),
            cos: arr(&p.cos_m),
            sin: arr(&p.sin_m),
            omega_rad_s: p.omega_rps,
            frequency: if natural { "natural" } else { "override" }.into(),
            period_s: p.period_s(),
            cycles: p.cycles,
            duration_s: p.duration_s(),
            orientation_quaternion: [q.w, q.i, q.j, q.k],
            equilibrium: springs,
        }
    }

    pub fn to_periodic(&self) -> Periodic {
        let q = self.orientation_quaternion;
        Periodic {
            center_m: vec3(&self.center),
            cos_m: vec3(&self.cos),
            sin_m: vec3(&self.sin),
            omega_rps: self.omega_rad_s,
            cycles: self.cycles,
            orientation: UnitQuaternion::new_normalize(Quaternion::new(q[0], q[1], q[2], q[3])),
        }
    }
}

/// The resolved trajectory, by family.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum TrajectoryDoc {
    Periodic(PeriodicDoc),
}

impl TrajectoryDoc {
    /// Rebuild the trajectory this document describes.
    pub fn build(&self) -> Box<dyn Trajectory> {
        match self {
            TrajectoryDoc::Periodic(p) => Box::new(p.to_periodic()),
        }
    }
}

/// The verification summary carried by a plan (`cspr run` refuses plans
/// that are not verified, and re-verifies them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VerificationDoc {
    pub verified: bool,
    pub guaranteed: bool,
    pub min_tension_n: f64,
    pub max_tension_n: f64,
    pub cable_speed_mps_max: f64,
    pub cable_accel_mps2_max: f64,
}

/// `plan.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanDoc {
    pub format: String,
    pub spec_file: String,
    pub robot: RobotDoc,
    pub sample_rate_hz: f64,
    pub min_tension_n: f64,
    pub duration_s: f64,
    pub trajectory: TrajectoryDoc,
    pub verification: VerificationDoc,
}
