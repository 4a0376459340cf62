//! `plan.json`: the resolved plan as a typed document that round-trips, so
//! `cspr run` (and anything else) can rebuild exactly the trajectory that
//! was verified.

use cspr_core::blend::Blend;
use cspr_core::geometric_path::{Curve, GeometricPath};
use cspr_core::motion::Pose;
use cspr_core::robot::{Cable, PlatformKind, Pulley, Robot, RobotError};
use cspr_core::trajectory::pendulum::PendulumStart;
use cspr_core::trajectory::{
    Leg, Periodic, Piece, Piecewise, PlanarPendulum, PointToPoint, Rest, TiltPeriodic, TimedPath,
    Trajectory, Transition,
};
use cspr_core::winch::WinchModel;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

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
    /// One winch per cable, when the spec gave them (`cspr run` needs them
    /// to convert lengths into winch positions and to check winch limits).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub winches: Option<Vec<WinchDoc>>,
}

/// A winch as stored in a plan (limits `None` when unlimited).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WinchDoc {
    pub metres_per_count: f64,
    pub direction: i8,
    pub home_length_m: f64,
    pub max_speed_mps: Option<f64>,
    pub max_accel_mps2: Option<f64>,
    pub max_tension_n: Option<f64>,
    /// Following-error window [m] (absent: the default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub following_window_m: Option<f64>,
    /// Following-error time [s] (absent: the default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub following_time_s: Option<f64>,
}

impl WinchDoc {
    pub fn from_model(w: &WinchModel) -> Self {
        let lim = |x: f64| x.is_finite().then_some(x);
        WinchDoc {
            metres_per_count: w.metres_per_count,
            direction: w.direction,
            home_length_m: w.home_length_m,
            max_speed_mps: lim(w.max_speed_mps),
            max_accel_mps2: lim(w.max_accel_mps2),
            max_tension_n: lim(w.max_tension_n),
            following_window_m: Some(w.following_window_m),
            following_time_s: Some(w.following_time_s),
        }
    }

    pub fn to_model(&self) -> WinchModel {
        let lim = |x: Option<f64>| x.unwrap_or(f64::INFINITY);
        WinchModel {
            metres_per_count: self.metres_per_count,
            direction: if self.direction < 0 { -1 } else { 1 },
            home_length_m: self.home_length_m,
            max_speed_mps: lim(self.max_speed_mps),
            max_accel_mps2: lim(self.max_accel_mps2),
            max_tension_n: lim(self.max_tension_n),
            following_window_m: self
                .following_window_m
                .unwrap_or(cspr_core::winch::DEFAULT_FOLLOWING_WINDOW_M),
            following_time_s: self
                .following_time_s
                .unwrap_or(cspr_core::winch::DEFAULT_FOLLOWING_TIME_S),
        }
    }
}

/// One cable of a [`RobotDoc`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CableDoc {
    pub base: [f64; 3],
    pub attach: [f64; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pulley: Option<PulleyDoc>,
}

/// A cable's swivelling pulley in a [`CableDoc`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PulleyDoc {
    pub axis: [f64; 3],
    pub radius_m: f64,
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
                    pulley: c.pulley.map(|p| PulleyDoc {
                        axis: arr(&p.axis),
                        radius_m: p.radius_m,
                    }),
                })
                .collect(),
            winches: None,
        }
    }

    /// This robot with its winches.
    pub fn with_winches(mut self, winches: Option<&[WinchModel]>) -> Self {
        self.winches = winches.map(|w| w.iter().map(WinchDoc::from_model).collect());
        self
    }

    /// The winch models, when the plan has them.
    pub fn winch_models(&self) -> Option<Vec<WinchModel>> {
        self.winches
            .as_ref()
            .map(|w| w.iter().map(WinchDoc::to_model).collect())
    }

    /// The robot, its cables limited by their winches' tension ratings.
    pub fn to_robot(&self) -> Result<Robot, RobotError> {
        let kind = match self.platform.as_str() {
            "point_mass" => PlatformKind::PointMass,
            "planar" => PlatformKind::Planar,
            _ => PlatformKind::Rigid,
        };
        let mut robot = Robot::new(
            kind,
            self.mass_kg,
            Matrix3::from_fn(|a, b| self.inertia_kgm2[a][b]),
            self.cables
                .iter()
                .map(|c| Cable {
                    base_m: vec3(&c.base),
                    attach_m: vec3(&c.attach),
                    pulley: c.pulley.as_ref().map(|p| Pulley {
                        axis: vec3(&p.axis),
                        radius_m: p.radius_m,
                    }),
                })
                .collect(),
            vec3(&self.gravity_mps2),
            self.max_tension_n.unwrap_or(f64::INFINITY),
        )?;
        robot.set_winch_limits(&self.winch_models().unwrap_or_default());
        Ok(robot)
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
    /// The rotation family, if the orientation is not constant.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<RotationDoc>,
}

/// A rotation family of a periodic motion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "family", rename_all = "snake_case", deny_unknown_fields)]
pub enum RotationDoc {
    /// Ch. 3: `θ = θ_c + 2 asin(sin(θ₀/2) sn(ω₁ t + u₀, sin²(θ₀/2)))`.
    Pendulum {
        theta_center_rad: f64,
        amplitude_rad: f64,
        omega_1_rad_s: f64,
        omega_r_rad_s: f64,
        /// `J = ω_r²/ω_n²`.
        frequency_ratio: f64,
        /// `zero` (Eq. 3.25) or `amplitude` (Eq. 3.26).
        start: String,
    },
    /// Ch. 4: constant tilt, azimuth `ω_n t − π/2`, plus the `2ω_n` circle `μ_p`.
    Tilt { tilt_rad: f64, circle_m: f64 },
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
            rotation: None,
        }
    }

    /// The trajectory: the periodic translation, with its rotation family if any.
    pub fn build(&self) -> Box<dyn Trajectory> {
        let translation = self.to_periodic();
        match &self.rotation {
            None => Box::new(translation),
            Some(RotationDoc::Pendulum {
                theta_center_rad,
                amplitude_rad,
                omega_1_rad_s,
                start,
                ..
            }) => Box::new(PlanarPendulum {
                translation,
                theta_center_rad: *theta_center_rad,
                amplitude_rad: *amplitude_rad,
                omega_1_rps: *omega_1_rad_s,
                start: if start == "amplitude" {
                    PendulumStart::Amplitude
                } else {
                    PendulumStart::Zero
                },
            }),
            Some(RotationDoc::Tilt { tilt_rad, circle_m }) => Box::new(TiltPeriodic {
                translation,
                tilt_rad: *tilt_rad,
                circle_m: *circle_m,
            }),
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

fn quat4(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

fn unquat4(q: &[f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// One point of a point-to-point plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointDoc {
    /// `target` (from the spec), `intermediate` (inserted to reach the next
    /// target) or `rest` (inserted so the trajectory ends at rest).
    pub origin: String,
    /// The spec's point number (from 1) for targets.
    pub target: Option<usize>,
    pub position: [f64; 3],
    /// `[w, x, y, z]`.
    pub quaternion: [f64; 4],
    /// `[φ, θ, σ]` of the quaternion (thesis convention, Eq. 6.45).
    pub tilt_torsion_rad: [f64; 3],
}

/// One leg of a point-to-point plan: everything needed to rebuild it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegDoc {
    /// Plan point numbers (from 1) of the leg's ends.
    pub from: usize,
    pub to: usize,
    pub start_s: f64,
    pub duration_s: f64,
    pub omega_rad_s: f64,
    /// `natural`, `override` or `search`.
    pub frequency: String,
    pub start_position: [f64; 3],
    pub end_position: [f64; 3],
    pub start_quaternion: [f64; 4],
    pub end_quaternion: [f64; 4],
    /// Horizontal acceleration carried in, `c̈_i(0)` (Eq. 5.26) [m/s²].
    pub start_accel_mps2: [f64; 3],
    /// Acceleration at the end of the leg [m/s²].
    pub end_accel_mps2: [f64; 3],
    /// The leg's minimum-tension margin [N].
    pub min_tension_limit_n: f64,
}

impl LegDoc {
    pub fn from_leg(
        leg: &Leg,
        from: usize,
        to: usize,
        start_s: f64,
        frequency: &str,
        min_tension_limit_n: f64,
    ) -> Self {
        LegDoc {
            from,
            to,
            start_s,
            duration_s: leg.duration_s(),
            omega_rad_s: leg.omega_rps,
            frequency: frequency.into(),
            start_position: arr(&leg.start.position_m),
            end_position: arr(&leg.end.position_m),
            start_quaternion: quat4(&leg.start.orientation),
            end_quaternion: quat4(&leg.end.orientation),
            start_accel_mps2: arr(&leg.start_accel_mps2),
            end_accel_mps2: arr(&leg.end_accel_mps2()),
            min_tension_limit_n,
        }
    }

    pub fn to_leg(&self) -> Leg {
        Leg::new(
            Pose {
                position_m: vec3(&self.start_position),
                orientation: unquat4(&self.start_quaternion),
            },
            Pose {
                position_m: vec3(&self.end_position),
                orientation: unquat4(&self.end_quaternion),
            },
            self.omega_rad_s,
            vec3(&self.start_accel_mps2),
        )
    }
}

impl PointDoc {
    pub fn new(pose: &Pose, origin: &str, target: Option<usize>) -> Self {
        PointDoc {
            origin: origin.into(),
            target,
            position: arr(&pose.position_m),
            quaternion: quat4(&pose.orientation),
            tilt_torsion_rad: cspr_core::quat::to_tilt_torsion(&pose.orientation),
        }
    }
}

/// A point-to-point trajectory (Ch. 5–6): every point (targets and inserted
/// ones) and every leg.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointToPointDoc {
    pub return_to_rest: bool,
    /// The final acceleration is zero (within 1e-9 m/s²).
    pub ends_at_rest: bool,
    pub duration_s: f64,
    pub points: Vec<PointDoc>,
    pub segments: Vec<LegDoc>,
    /// Targets that could not be reached, rest points not found.
    pub problems: Vec<String>,
}

impl PointToPointDoc {
    /// The legs back to back. A document without legs builds to a
    /// trajectory at a NaN pose, which never verifies.
    pub fn to_trajectory(&self) -> PointToPoint {
        let mut legs: Vec<Leg> = self.segments.iter().map(LegDoc::to_leg).collect();
        if legs.is_empty() {
            let nowhere = Pose::at(Vector3::repeat(f64::NAN));
            legs.push(Leg::new(nowhere, nowhere, 1.0, Vector3::zeros()));
        }
        PointToPoint::new(legs)
    }

    /// Legs that exist, have positive finite frequencies, unit quaternions,
    /// reference existing points and join up (end pose and acceleration of
    /// each leg are the start of the next).
    pub fn check(&self) -> Result<(), String> {
        if self.segments.is_empty() {
            return Err("a point-to-point plan needs at least one segment".into());
        }
        for (i, s) in self.segments.iter().enumerate() {
            let n = i + 1;
            if !(s.omega_rad_s.is_finite() && s.omega_rad_s > 0.0) {
                return Err(format!("segment {n}: omega_rad_s must be positive"));
            }
            for q in [&s.start_quaternion, &s.end_quaternion] {
                let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
                if !((norm - 1.0).abs() < 1e-6) {
                    return Err(format!("segment {n}: quaternions must have unit norm"));
                }
            }
            if s.from == 0 || s.to > self.points.len() || s.from >= s.to {
                return Err(format!(
                    "segment {n}: from/to must be plan point numbers in order"
                ));
            }
            if let Some(next) = self.segments.get(i + 1) {
                let gap = (vec3(&s.end_position) - vec3(&next.start_position)).norm()
                    + (vec3(&s.end_accel_mps2) - vec3(&next.start_accel_mps2)).norm();
                if !(gap < 1e-9) {
                    return Err(format!(
                        "segment {n} does not end where segment {} starts (pose or acceleration)",
                        n + 1
                    ));
                }
            }
        }
        Ok(())
    }
}

/// A geometric path with its time-optimal timing (the `path` family): the
/// waypoints and curve rebuild the path exactly, the grid and `ṡ²` values
/// the timing ([`cspr_core::trajectory::TimedPath`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathDoc {
    /// `spline` or `blend`.
    pub curve: String,
    /// Blend radius of a `blend` curve [m of path length].
    pub blend_radius_m: Option<f64>,
    /// Weight of rotation in the path length [m/rad].
    pub lever_m: f64,
    pub points: Vec<PoseDoc>,
    /// Path length [m].
    pub length_m: f64,
    pub duration_s: f64,
    /// Grid `s_i` [m] from 0 to the length.
    pub grid_m: Vec<f64>,
    /// `ṡ²` at each grid point [(m/s)²], zero at both ends.
    pub speed_squared: Vec<f64>,
}

impl PathDoc {
    /// The curve kind as a value.
    fn curve(&self) -> Result<Curve, String> {
        match (self.curve.as_str(), self.blend_radius_m) {
            ("spline", None) => Ok(Curve::Spline),
            ("blend", Some(r)) => Ok(Curve::Blended { radius_m: r }),
            _ => Err(
                "path: curve must be \"spline\" (no blend radius) or \"blend\" with blend_radius_m"
                    .into(),
            ),
        }
    }

    /// The timed path, or why the document does not describe one.
    pub fn to_timed_path(&self) -> Result<TimedPath, String> {
        let poses: Vec<Pose> = self.points.iter().map(PoseDoc::to_pose).collect();
        let path = GeometricPath::new(&poses, self.curve()?, self.lever_m)
            .map_err(|e| format!("path: {e}"))?;
        TimedPath::new(path, self.grid_m.clone(), self.speed_squared.clone())
            .map_err(|e| format!("path timing: {e}"))
    }

    /// A document that does not rebuild becomes a zero-length rest at a NaN
    /// pose, which never verifies.
    fn build(&self) -> Box<dyn Trajectory> {
        match self.to_timed_path() {
            Ok(t) => Box::new(t),
            Err(_) => Box::new(Rest {
                pose: Pose::at(Vector3::repeat(f64::NAN)),
                duration_s: 0.0,
            }),
        }
    }
}

/// The resolved trajectory, by family.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum TrajectoryDoc {
    Periodic(PeriodicDoc),
    Sequence(SequenceDoc),
    PointToPoint(PointToPointDoc),
    Path(PathDoc),
}

impl TrajectoryDoc {
    /// Rebuild the trajectory this document describes. A document that
    /// fails [`TrajectoryDoc::check`] builds to something that will not
    /// verify, never to a panic.
    pub fn build(&self) -> Box<dyn Trajectory> {
        match self {
            TrajectoryDoc::Periodic(p) => p.build(),
            TrajectoryDoc::Sequence(s) => Box::new(s.to_piecewise()),
            TrajectoryDoc::PointToPoint(p) => Box::new(p.to_trajectory()),
            TrajectoryDoc::Path(p) => p.build(),
        }
    }

    /// Poses where a stop of this trajectory may come to rest, besides its
    /// start when it starts at rest: the equilibrium centre `p_s` of a
    /// periodic motion; a sequence's start and end rests and its items'
    /// centres. The first is where a plan that does not start at rest starts.
    pub fn rest_poses(&self) -> Vec<Pose> {
        match self {
            TrajectoryDoc::Periodic(p) => {
                let t = p.to_periodic();
                vec![Pose {
                    position_m: t.center_m,
                    orientation: t.orientation,
                }]
            }
            TrajectoryDoc::Sequence(s) => std::iter::once(s.start.to_pose())
                .chain(s.items.iter().flat_map(TrajectoryDoc::rest_poses))
                .chain(std::iter::once(s.end.to_pose()))
                .collect(),
            TrajectoryDoc::PointToPoint(_) => Vec::new(),
            // Starts at rest; its end is a statically feasible rest too.
            TrajectoryDoc::Path(p) => p.points.last().map(PoseDoc::to_pose).into_iter().collect(),
        }
    }

    /// Structural problems a hand-edited document may have (references out
    /// of range, non-positive durations).
    pub fn check(&self) -> Result<(), String> {
        match self {
            TrajectoryDoc::Periodic(_) => Ok(()),
            TrajectoryDoc::Sequence(s) => s.check(),
            TrajectoryDoc::PointToPoint(p) => p.check(),
            TrajectoryDoc::Path(p) => p.to_timed_path().map(|_| ()),
        }
    }
}

/// A pose: position and `[w, x, y, z]` orientation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseDoc {
    pub position: [f64; 3],
    pub orientation_quaternion: [f64; 4],
}

impl PoseDoc {
    pub fn from_pose(p: &Pose) -> Self {
        let q = p.orientation;
        PoseDoc {
            position: arr(&p.position_m),
            orientation_quaternion: [q.w, q.i, q.j, q.k],
        }
    }

    pub fn to_pose(&self) -> Pose {
        let q = self.orientation_quaternion;
        Pose {
            position_m: vec3(&self.position),
            orientation: UnitQuaternion::new_normalize(Quaternion::new(q[0], q[1], q[2], q[3])),
        }
    }
}

/// The blend polynomial `U(τ)` of the transitions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BlendDoc {
    Quintic,
    Septic,
}

impl From<Blend> for BlendDoc {
    fn from(b: Blend) -> Self {
        match b {
            Blend::Quintic => BlendDoc::Quintic,
            Blend::Septic => BlendDoc::Septic,
        }
    }
}

impl From<BlendDoc> for Blend {
    fn from(b: BlendDoc) -> Self {
        match b {
            BlendDoc::Quintic => Blend::Quintic,
            BlendDoc::Septic => Blend::Septic,
        }
    }
}

/// One of the motions of a sequence: the rest at the start, item `i`
/// (from 0, as in `items`), or the rest at the end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionRef {
    Start,
    Item(usize),
    End,
}

/// A transition of a sequence (Eqs. 7.7–7.8) with its chosen `δ` and `T`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransitionDoc {
    pub from: MotionRef,
    pub to: MotionRef,
    /// Global start time of the transition [s].
    pub start_s: f64,
    /// `δ`: departure time in the source's local time [s] (a whole number
    /// of source periods after its arrival and cycles, plus the phase).
    pub depart_s: f64,
    /// Departure phase `δ_start = ω δ mod 2π` of Fig. 7.4 [rad] (0 from rest).
    pub depart_phase_rad: f64,
    /// `γ`: goal local time at departure [s] (0 unless the arrival phase was optimised).
    pub goal_start_s: f64,
    /// `T`, the optimised (minimum feasible) duration [s].
    pub duration_s: f64,
    /// Smallest tension along the transition alone [N].
    pub min_tension_n: f64,
    /// Feasibility was monotone in `T` at the chosen `δ` (Sec. 7.4.2 search).
    pub monotone_in_duration: bool,
    /// The `(δ, T_min)` curve written next to the plan.
    pub curve_file: String,
}

/// A stretch of a sequence item played as is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HoldDoc {
    pub item: usize,
    pub start_s: f64,
    /// The item's local time at the start of the stretch [s].
    pub local_start_s: f64,
    pub duration_s: f64,
}

/// One piece of a sequence, in time order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PieceDoc {
    Transition(TransitionDoc),
    Periodic(HoldDoc),
}

/// A transition sequence (Ch. 7): rest, periodic items, rest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SequenceDoc {
    pub blend: BlendDoc,
    pub start: PoseDoc,
    pub end: PoseDoc,
    pub items: Vec<TrajectoryDoc>,
    pub pieces: Vec<PieceDoc>,
}

impl SequenceDoc {
    fn motion(&self, r: MotionRef) -> Arc<dyn Trajectory> {
        let rest = |p: &PoseDoc| -> Arc<dyn Trajectory> {
            Arc::new(Rest {
                pose: p.to_pose(),
                duration_s: 0.0,
            })
        };
        match r {
            MotionRef::Start => rest(&self.start),
            MotionRef::End => rest(&self.end),
            MotionRef::Item(i) => match self.items.get(i) {
                Some(d) => Arc::from(d.build()),
                None => rest(&self.start),
            },
        }
    }

    /// The piecewise trajectory of the sequence.
    pub fn to_piecewise(&self) -> Piecewise {
        let blend: Blend = self.blend.into();
        let pieces: Vec<Piece> = self
            .pieces
            .iter()
            .map(|p| match p {
                PieceDoc::Transition(t) => Piece {
                    kind: "transition".into(),
                    trajectory: Arc::new(Transition {
                        source: self.motion(t.from),
                        goal: self.motion(t.to),
                        depart_s: t.depart_s,
                        goal_start_s: t.goal_start_s,
                        duration_s: t.duration_s,
                        blend,
                    }),
                    local_start_s: 0.0,
                    duration_s: t.duration_s,
                },
                PieceDoc::Periodic(h) => Piece {
                    kind: "periodic".into(),
                    trajectory: self.motion(MotionRef::Item(h.item)),
                    local_start_s: h.local_start_s,
                    duration_s: h.duration_s,
                },
            })
            .collect();
        Piecewise::new(pieces).unwrap_or_else(|| {
            Piecewise::new(vec![Piece {
                kind: "rest".into(),
                trajectory: self.motion(MotionRef::Start),
                local_start_s: 0.0,
                duration_s: 0.0,
            }])
            .expect("one piece")
        })
    }

    fn check(&self) -> Result<(), String> {
        if self.pieces.is_empty() {
            return Err("a sequence needs at least one piece".into());
        }
        let item_ok = |i: usize| i < self.items.len();
        for (k, p) in self.pieces.iter().enumerate() {
            let (refs, duration) = match p {
                PieceDoc::Transition(t) => (vec![t.from, t.to], t.duration_s),
                PieceDoc::Periodic(h) => (vec![MotionRef::Item(h.item)], h.duration_s),
            };
            for r in refs {
                if let MotionRef::Item(i) = r
                    && !item_ok(i)
                {
                    return Err(format!(
                        "pieces[{k}] refers to item {i}, but there are {} items",
                        self.items.len()
                    ));
                }
            }
            if !(duration.is_finite() && duration >= 0.0) {
                return Err(format!("pieces[{k}] has duration {duration}"));
            }
            if let PieceDoc::Transition(t) = p
                && !(t.duration_s > 0.0)
            {
                return Err(format!(
                    "pieces[{k}]: a transition needs a positive duration"
                ));
            }
        }
        for (i, item) in self.items.iter().enumerate() {
            item.check().map_err(|e| format!("items[{i}]: {e}"))?;
        }
        Ok(())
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
    /// `sha256:` and the hex SHA-256 of this document without `digest`, as
    /// `cspr plan` wrote it ([`PlanDoc::sealed`]); `cspr run` refuses a
    /// plan whose digest is missing or differs ([`PlanDoc::check_digest`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub digest: Option<String>,
}

/// Why a plan document's digest does not vouch for it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DigestError {
    #[error(
        "at `digest`: missing; plan.json is written by `cspr plan`, which seals it with a digest: re-plan it"
    )]
    Missing,
    #[error(
        "at `digest`: the document does not match its digest (stored {stored}, computed {computed}): \
         it was changed after `cspr plan` wrote it; re-plan it instead of editing it"
    )]
    Mismatch { stored: String, computed: String },
}

impl PlanDoc {
    /// The digest of this document's content (everything but `digest`):
    /// SHA-256 of its compact JSON. Floats round-trip exactly
    /// (`float_roundtrip`), so a document read back gives the same digest.
    pub fn content_digest(&self) -> String {
        use sha2::{Digest, Sha256};
        let mut bare = self.clone();
        bare.digest = None;
        let bytes = serde_json::to_vec(&bare).expect("a plan document serializes");
        let hash = Sha256::digest(&bytes);
        let hex: String = hash.iter().map(|b| format!("{b:02x}")).collect();
        format!("sha256:{hex}")
    }

    /// This document with its digest set (what `cspr plan` writes).
    pub fn sealed(mut self) -> PlanDoc {
        self.digest = Some(self.content_digest());
        self
    }

    /// Ok when the stored digest matches the content.
    pub fn check_digest(&self) -> Result<(), DigestError> {
        let Some(stored) = &self.digest else {
            return Err(DigestError::Missing);
        };
        let computed = self.content_digest();
        if *stored == computed {
            Ok(())
        } else {
            Err(DigestError::Mismatch {
                stored: stored.clone(),
                computed,
            })
        }
    }
}
