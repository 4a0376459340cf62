//! The JSON spec, in two steps: serde types close to the JSON (unknown
//! fields are errors), then `validate` into checked cspr-core values, with
//! every error naming its JSON path and the fix.

use crate::limits::{self, Range};
use crate::swing::{SwingChoice, SwingSearch};
use cspr_core::blend::Blend;
use cspr_core::geometric_path::{Curve, GeometricPath, PathError};
use cspr_core::robot::{Cable, MAX_CABLES, PlatformKind, Pulley, Robot, RobotError};
use cspr_core::trajectory::pendulum::PendulumStart;
use cspr_core::winch::WinchModel;
use cspr_core::{Pose, quat};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use schemars::JsonSchema;
use serde::Deserialize;
use serde::de::DeserializeOwned;
use serde_json::Value;
use std::fmt;

/// A spec problem at a JSON path.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecError {
    /// JSON path such as `trajectory.cycles` or `robot.cables[2].base`.
    pub path: String,
    pub message: String,
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.path.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "at `{}`: {}", self.path, self.message)
        }
    }
}

impl std::error::Error for SpecError {}

fn err<T>(path: impl Into<String>, message: impl Into<String>) -> Result<T, SpecError> {
    Err(SpecError {
        path: path.into(),
        message: message.into(),
    })
}

fn join(prefix: &str, rest: &str) -> String {
    match (prefix.is_empty(), rest.is_empty() || rest == ".") {
        (true, _) => rest.to_string(),
        (false, true) => prefix.to_string(),
        (false, false) if rest.starts_with('[') => format!("{prefix}{rest}"),
        (false, false) => format!("{prefix}.{rest}"),
    }
}

/// Deserialize `value` as `T`, reporting errors with their JSON path under `prefix`.
pub fn from_value<T: DeserializeOwned>(value: &Value, prefix: &str) -> Result<T, SpecError> {
    serde_path_to_error::deserialize(value.clone()).map_err(|e| {
        let inner = e.path().to_string();
        SpecError {
            path: join(prefix, &inner),
            message: plain_serde_message(&e.into_inner().to_string()),
        }
    })
}

/// serde's messages name Rust types ("expected f64", "expected struct
/// RawCircle"); a spec's reader thinks in JSON.
fn plain_serde_message(message: &str) -> String {
    let mut m = message.to_string();
    for (rust, json) in [
        ("expected f64", "expected a number"),
        ("expected f32", "expected a number"),
        ("expected u64", "expected a whole number ≥ 0"),
        ("expected u32", "expected a whole number ≥ 0"),
        ("expected usize", "expected a whole number ≥ 0"),
        ("expected i64", "expected a whole number"),
        ("expected i32", "expected a whole number"),
        ("expected a sequence", "expected an array"),
        ("expected a boolean", "expected true or false"),
        ("expected a string", "expected a string (in quotes)"),
        ("floating point", "number"),
    ] {
        m = m.replace(rust, json);
    }
    if let Some(i) = m.find("expected struct ") {
        m.replace_range(i.., "expected an object");
    }
    m
}

/// Parse the text of a spec file into JSON, with line and column on syntax
/// errors and duplicate keys refused (see [`crate::json`]).
pub fn parse_json(text: &str) -> Result<Value, SpecError> {
    crate::json::parse_str(text).map_err(json_error)
}

/// Parse the bytes of a spec or plan file: as [`parse_json`], and a
/// byte-order mark or invalid UTF-8 is an error with its position and the fix.
pub fn parse_json_bytes(bytes: &[u8]) -> Result<Value, SpecError> {
    crate::json::parse_bytes(bytes).map_err(json_error)
}

fn json_error(e: crate::json::JsonError) -> SpecError {
    SpecError {
        path: String::new(),
        message: e.to_string(),
    }
}

// ---------------------------------------------------------------- raw types

/// A cspr spec: which robot, which trajectory, how densely to verify it.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "cspr spec")]
pub(crate) struct RawSpec {
    /// Where editors find this schema (ignored by cspr), e.g. `cspr-spec.schema.json`.
    #[serde(default, rename = "$schema")]
    _schema: Option<String>,
    /// A preset name, a preset with options, or a full robot description.
    #[schemars(schema_with = "crate::schema::robot")]
    robot: Value,
    /// The motion to plan; `type` selects the family.
    #[schemars(schema_with = "crate::schema::trajectory")]
    trajectory: Value,
    /// Verification sample rate [Hz] (default 1000).
    #[serde(default)]
    #[schemars(range(min = limits::SAMPLE_RATE.min, max = limits::SAMPLE_RATE.max))]
    sample_rate_hz: Option<f64>,
    /// Smallest admissible cable tension [N] (default 0).
    #[serde(default)]
    #[schemars(range(min = 0, max = limits::TENSION.max))]
    min_tension_n: Option<f64>,
}

/// A preset robot with options.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "Preset")]
pub(crate) struct RawPreset {
    #[schemars(schema_with = "crate::schema::preset_name")]
    preset: String,
    /// laval-6dof: distance of the centre of mass below the attachment plane [m] (default 0.035).
    #[serde(default)]
    #[schemars(range(min = limits::PRESET_D_M.min, max = limits::PRESET_D_M.max))]
    d_m: Option<f64>,
    /// laval-planar: platform half-span L [m] (default 1).
    #[serde(default)]
    #[schemars(range(min = limits::PRESET_L_M.min, max = limits::PRESET_L_M.max))]
    l_m: Option<f64>,
    /// Largest admissible cable tension [N].
    #[serde(default)]
    #[schemars(range(min = limits::TENSION.min, max = limits::TENSION.max))]
    max_tension_n: Option<f64>,
    /// One winch per cable (`cspr run` converts lengths into winch counts
    /// and checks the winch limits).
    #[serde(default)]
    winches: Option<Vec<RawWinch>>,
}

/// A robot described in full: at least as many cables as degrees of freedom
/// (3, 3, 6) and at most 12; more cables than degrees of freedom make it
/// redundantly actuated (tensions from the continuous distribution closest
/// to the middle of each cable's range).
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "CustomRobot")]
pub(crate) struct RawRobot {
    platform: RawPlatform,
    /// One entry per cable, numbered from 1: at least one per degree of
    /// freedom (3 for point masses and planar platforms, 6 for rigid ones),
    /// at most 12.
    #[schemars(length(min = 3, max = 12))]
    cables: Vec<RawCable>,
    /// Largest admissible cable tension [N] (default unlimited).
    #[serde(default)]
    #[schemars(range(min = limits::TENSION.min, max = limits::TENSION.max))]
    max_tension_n: Option<f64>,
    /// Magnitude of gravity [m/s²] (default 9.81; −z, or +x for planar robots).
    #[serde(default)]
    #[schemars(range(min = limits::GRAVITY.min, max = limits::GRAVITY.max))]
    gravity_mps2: Option<f64>,
    /// One winch per cable (`cspr run` converts lengths into winch counts
    /// and checks the winch limits).
    #[serde(default)]
    winches: Option<Vec<RawWinch>>,
}

/// One cable's winch: the resolution as `metres_per_count`, or as a drum
/// (`drum_radius_m`, `counts_per_rev`, optional `gear_ratio`).
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "Winch")]
struct RawWinch {
    /// Cable paid out per encoder count [m] (instead of the drum fields).
    #[serde(default)]
    #[schemars(range(min = limits::METRES_PER_COUNT.min, max = limits::METRES_PER_COUNT.max))]
    metres_per_count: Option<f64>,
    /// Drum radius [m].
    #[serde(default)]
    #[schemars(range(min = limits::LENGTH.min, max = limits::LENGTH.max))]
    drum_radius_m: Option<f64>,
    /// Encoder counts per motor revolution.
    #[serde(default)]
    #[schemars(range(min = limits::COUNTS_PER_REV.min, max = limits::COUNTS_PER_REV.max))]
    counts_per_rev: Option<f64>,
    /// Motor turns per drum turn (default 1).
    #[serde(default)]
    #[schemars(range(min = limits::GEAR_RATIO.min, max = limits::GEAR_RATIO.max))]
    gear_ratio: Option<f64>,
    /// 1: counts grow as the cable pays out; -1: they shrink (default 1).
    #[serde(default)]
    #[schemars(range(min = -1, max = 1))]
    direction: Option<i64>,
    /// Cable length at count 0, the home position [m].
    #[schemars(range(min = -limits::COORDINATE_M, max = limits::COORDINATE_M))]
    home_length_m: f64,
    /// Largest cable speed [m/s] (default unlimited).
    #[serde(default)]
    #[schemars(range(min = limits::SPEED.min, max = limits::SPEED.max))]
    max_speed_mps: Option<f64>,
    /// Largest cable acceleration [m/s²] (default unlimited).
    #[serde(default)]
    #[schemars(range(min = limits::ACCEL.min, max = limits::ACCEL.max))]
    max_accel_mps2: Option<f64>,
    /// Largest tension the winch holds [N] (default unlimited).
    #[serde(default)]
    #[schemars(range(min = limits::TENSION.min, max = limits::TENSION.max))]
    max_tension_n: Option<f64>,
    /// Following-error window: the largest |reported − commanded| cable
    /// length tolerated [m] (default 0.02; `cspr run --following-window-mm`
    /// overrides it).
    #[serde(default)]
    #[schemars(range(min = limits::FOLLOWING_WINDOW.min, max = limits::FOLLOWING_WINDOW.max))]
    following_window_m: Option<f64>,
    /// How long the following window may be exceeded before the run stops
    /// on a fault [s] (default 0.05; `cspr run --following-time-ms`).
    #[serde(default)]
    #[schemars(range(min = limits::FOLLOWING_TIME.min, max = limits::FOLLOWING_TIME.max))]
    following_time_s: Option<f64>,
}

/// The moving platform.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "Platform")]
struct RawPlatform {
    #[serde(rename = "type")]
    #[schemars(schema_with = "crate::schema::platform_type")]
    kind: String,
    /// Mass [kg].
    #[schemars(range(min = limits::MASS.min, max = limits::MASS.max))]
    mass_kg: f64,
    /// Inertia about the centre of mass, moving frame [kg·m²]: `I_zz`
    /// (planar), `[I_xx, I_yy, I_zz]` or a 3×3 matrix (rigid).
    #[serde(default)]
    #[schemars(schema_with = "crate::schema::inertia")]
    inertia_kgm2: Option<Value>,
}

/// One cable.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "Cable")]
struct RawCable {
    /// Base anchor `b_j`, fixed frame [m]: `[x, y, z]`, planar `[x, y]` (x down).
    #[schemars(length(min = 2, max = 3), inner(range(min = -limits::COORDINATE_M, max = limits::COORDINATE_M)))]
    base: Vec<f64>,
    /// Platform attachment `a_j`, moving frame [m] (not for point masses).
    #[serde(default)]
    #[schemars(length(min = 2, max = 3), inner(range(min = -limits::COORDINATE_M, max = limits::COORDINATE_M)))]
    attach: Option<Vec<f64>>,
    /// A swivelling pulley at the base: the cable enters it at `base`,
    /// travelling along `axis`, and leaves it towards the platform.
    #[serde(default)]
    pulley: Option<RawPulley>,
}

/// A cable's swivelling base pulley (CASPR `base_rotating_pulley`, WireX).
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "Pulley")]
struct RawPulley {
    /// Swivel axis, the direction the cable travels as it enters the pulley
    /// at `base` (fixed frame; normalised), e.g. `[0, 0, 1]` for a pulley on
    /// top of a post fed from below.
    #[schemars(length(min = 2, max = 3))]
    axis: Vec<f64>,
    /// Pulley radius to the cable's centre line [m].
    radius_m: f64,
}

/// `p(t) = p_s + c cos ωt + s sin ωt` (Eq. 2.11); give one shape: `cos`/`sin`, `line`, `circle` or `ellipse`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "Periodic")]
#[schemars(extend("oneOf" = [
    {"required": ["line"]}, {"required": ["circle"]}, {"required": ["ellipse"]},
    {"anyOf": [{"required": ["cos"]}, {"required": ["sin"]}]}
]))]
#[schemars(extend("not" = {"required": ["omega_rad_s", "period_s"]}))]
pub(crate) struct RawPeriodic {
    /// `"periodic"`: a natural periodic motion (Ch. 2–4); every sequence item is one.
    #[serde(rename = "type")]
    _kind: String,
    /// Centre `p_s` [m] (the equilibrium of the natural motion).
    #[schemars(length(min = 2, max = 3), inner(range(min = -limits::COORDINATE_M, max = limits::COORDINATE_M)))]
    center: Vec<f64>,
    /// Cosine amplitude vector `c` [m].
    #[serde(default)]
    #[schemars(length(min = 2, max = 3), inner(range(min = -limits::COORDINATE_M, max = limits::COORDINATE_M)))]
    cos: Option<Vec<f64>>,
    /// Sine amplitude vector `s` [m].
    #[serde(default)]
    #[schemars(length(min = 2, max = 3), inner(range(min = -limits::COORDINATE_M, max = limits::COORDINATE_M)))]
    sin: Option<Vec<f64>>,
    /// A straight line through the centre (instead of `cos`/`sin`).
    #[serde(default)]
    line: Option<RawLine>,
    /// A circle about the centre (instead of `cos`/`sin`).
    #[serde(default)]
    circle: Option<RawCircle>,
    /// The ellipse of Eq. 4.45 (instead of `cos`/`sin`; spatial robots).
    #[serde(default)]
    ellipse: Option<RawEllipse>,
    /// Number of periods (default 1; fractions allowed). The plan lasts
    /// `cycles` periods of the translation 2π/ω.
    #[serde(default)]
    #[schemars(range(min = limits::CYCLES.min, max = limits::CYCLES.max))]
    cycles: Option<f64>,
    /// Frequency override [rad/s] (default: the natural frequency ω_n; turns the guarantee off).
    #[serde(default)]
    #[schemars(range(min = limits::FREQUENCY.min, max = limits::FREQUENCY.max))]
    omega_rad_s: Option<f64>,
    /// Period override [s] (instead of `omega_rad_s`).
    #[serde(default)]
    #[schemars(range(min = limits::DURATION.min, max = limits::DURATION.max))]
    period_s: Option<f64>,
    /// Constant orientation (rigid or planar platforms).
    #[serde(default)]
    #[schemars(with = "Option<RawOrientation>")]
    orientation: Option<Value>,
    /// Rotation family: planar pendulum (Ch. 3) or 6-DOF constant tilt (Ch. 4).
    #[serde(default)]
    rotation: Option<RawRotation>,
}

/// Rotation of a periodic motion. Planar robots (Ch. 3): a pendulum about
/// the centre orientation with `amplitude_rad` θ₀ or `frequency_ratio` J
/// (Eqs. 3.25–3.39), `start` `zero` (3.25) or `amplitude` (3.26). Rigid
/// robots (Ch. 4): constant `tilt_rad` θ₀ with azimuth φ = ω_n t − π/2 and
/// no torsion (Eqs. 4.33–4.58).
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "Rotation")]
struct RawRotation {
    /// Pendulum amplitude θ₀ [rad], 0 < θ₀ ≤ π/2 (planar).
    #[serde(default)]
    #[schemars(range(min = 0, max = std::f64::consts::FRAC_PI_2))]
    amplitude_rad: Option<f64>,
    /// J = ω_r²/ω_n² (Eq. 3.37), instead of `amplitude_rad` (planar).
    #[serde(default)]
    #[schemars(range(min = limits::FREQUENCY_RATIO.min, max = limits::FREQUENCY_RATIO.max))]
    frequency_ratio: Option<f64>,
    /// `zero` (Θ(0) = 0, Eq. 3.25, default) or `amplitude` (Θ(0) = θ₀, Eq. 3.26) (planar).
    #[serde(default)]
    start: Option<String>,
    /// Constant tilt θ₀ [rad], |θ₀| < π/2 (rigid).
    #[serde(default)]
    #[schemars(range(min = -std::f64::consts::FRAC_PI_2, max = std::f64::consts::FRAC_PI_2))]
    tilt_rad: Option<f64>,
}

/// A straight line through the centre.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "Line")]
struct RawLine {
    /// Direction of the line (any length, not zero): `[x, y, z]`, planar `[x, y]`.
    #[schemars(length(min = 2, max = 3), inner(range(min = -limits::COORDINATE_M, max = limits::COORDINATE_M)))]
    direction: Vec<f64>,
    /// Half-range [m]: the platform moves ±`amplitude_m` about the centre
    /// along `direction` (sine phase: it starts at the centre).
    #[schemars(range(min = -limits::COORDINATE_M, max = limits::COORDINATE_M))]
    amplitude_m: f64,
}

/// A circle about the centre (horizontal unless `normal` is given).
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "Circle")]
struct RawCircle {
    /// Radius [m].
    #[schemars(range(min = limits::LENGTH.min, max = limits::LENGTH.max))]
    radius_m: f64,
    /// Normal of the circle's plane (default `[0, 0, 1]`: horizontal; not for planar robots).
    #[serde(default)]
    #[schemars(length(min = 3, max = 3), inner(range(min = -limits::COORDINATE_M, max = limits::COORDINATE_M)))]
    normal: Option<Vec<f64>>,
}

/// The ellipse of Eq. 4.45.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "Ellipse")]
struct RawEllipse {
    /// Major *semi*-axis μ₁ [m] (half the ellipse's length).
    #[schemars(range(min = limits::LENGTH.min, max = limits::LENGTH.max))]
    major_m: f64,
    /// Minor *semi*-axis μ₂ [m].
    #[schemars(range(min = limits::LENGTH.min, max = limits::LENGTH.max))]
    minor_m: f64,
    /// Angle α of the major axis from x [rad] (default 0).
    #[serde(default)]
    #[schemars(range(min = -1000, max = 1000))]
    angle_rad: f64,
    /// Vertical amplitude μ_zc [m], in cosine phase with the major axis (default 0).
    #[serde(default)]
    #[schemars(range(min = -limits::COORDINATE_M, max = limits::COORDINATE_M))]
    vertical_m: f64,
}

/// An orientation: exactly one of `quaternion` [w, x, y, z], `tilt_torsion_rad` [φ, θ, σ] or `theta_rad` (planar).
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "Orientation")]
#[schemars(extend("oneOf" = [
    {"required": ["quaternion"]}, {"required": ["tilt_torsion_rad"]}, {"required": ["theta_rad"]}
]))]
struct RawOrientation {
    /// Unit quaternion [w, x, y, z] (rigid platforms; norm 1 within 1e-6).
    #[serde(default)]
    #[schemars(length(min = 4, max = 4), inner(range(min = -1.000001, max = 1.000001)))]
    quaternion: Option<Vec<f64>>,
    /// Tilt-and-torsion angles [φ, θ, σ] [rad] (Eq. 6.45; rigid platforms).
    #[serde(default)]
    #[schemars(length(min = 3, max = 3), inner(range(min = -limits::ANGLE_RAD, max = limits::ANGLE_RAD)))]
    tilt_torsion_rad: Option<Vec<f64>>,
    /// Platform angle θ [rad], |θ| ≤ π/2 (planar platforms, Eq. 3.3).
    #[serde(default)]
    #[schemars(range(min = -std::f64::consts::FRAC_PI_2, max = std::f64::consts::FRAC_PI_2))]
    theta_rad: Option<f64>,
}

/// Ch. 7: from rest, through periodic items (each for its `cycles`), back to rest.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "Sequence")]
pub(crate) struct RawSequence {
    #[serde(rename = "type")]
    _kind: String,
    /// Rest pose at the start (default: the first item's centre, at the item's orientation).
    #[serde(default)]
    start: Option<RawRest>,
    /// The periodic motions, in order (at least one, at most 100).
    #[schemars(with = "Vec<RawPeriodic>", length(min = 1, max = limits::MAX_ITEMS))]
    items: Vec<Value>,
    /// Rest pose at the end (default: the last item's centre).
    #[serde(default)]
    end: Option<RawRest>,
    /// `U(τ)`: `quintic` (Eq. 7.15, default) or `septic` (Eq. 7.17, continuous jerk).
    #[serde(default)]
    #[schemars(schema_with = "crate::schema::blend")]
    blend: Option<String>,
    /// Settings of the δ/T search of every transition.
    #[serde(default)]
    search: Option<RawSearch>,
}

/// Targets reached at rest one after the other (Ch. 5–6).
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "PointToPoint")]
pub(crate) struct RawPointToPoint {
    #[serde(rename = "type")]
    _kind: String,
    /// The targets, in order (at least 2, at most 500); the first is the start, at rest.
    #[schemars(with = "Vec<RawTarget>", length(min = 2, max = limits::MAX_TARGETS))]
    points: Vec<Value>,
    /// Insert a point before the last target so the motion ends at rest (Eq. 5.27).
    #[serde(default)]
    return_to_rest: bool,
    /// `"auto"`: insert intermediate points where a target cannot be reached directly; `"none"` (default).
    #[serde(default)]
    #[schemars(schema_with = "crate::schema::intermediate_points")]
    intermediate_points: Option<String>,
    /// With `"intermediate_points": "auto"`: most swing points inserted before one target
    /// when neither the direct leg nor one inserted point reaches it (default 6, 1 to 20).
    #[serde(default)]
    #[schemars(range(min = 1, max = 20))]
    max_swings: Option<usize>,
    /// How a chain of swings is chosen: `"margin"` (largest minimum tension, default) or `"time"` (shortest).
    #[serde(default)]
    #[schemars(schema_with = "crate::schema::swing_choice")]
    swing_choice: Option<String>,
    /// The candidate grid for inserted points.
    #[serde(default)]
    search: Option<RawPointSearch>,
}

/// The platform at rest.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "Rest")]
struct RawRest {
    /// Position [m]: `[x, y, z]`, planar `[x, y]`.
    #[schemars(length(min = 2, max = 3), inner(range(min = -limits::COORDINATE_M, max = limits::COORDINATE_M)))]
    position: Vec<f64>,
    /// Orientation at rest (rigid and planar platforms; default: identity).
    #[serde(default)]
    #[schemars(with = "Option<RawOrientation>")]
    orientation: Option<Value>,
}

/// δ/T search of the transitions (Sec. 7.4.2, Fig. 7.4).
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "TransitionSearch")]
struct RawSearch {
    /// Departure phases swept per source period (default 360).
    #[serde(default)]
    #[schemars(range(min = 1, max = 100000))]
    departure_phases: Option<usize>,
    /// Arrival phases swept per goal period (default 1: the thesis' fixed arrival).
    #[serde(default)]
    #[schemars(range(min = 1, max = 100000))]
    arrival_phases: Option<usize>,
    /// Shortest transition duration searched [s] (default 0.05 periods).
    #[serde(default)]
    #[schemars(range(min = limits::DURATION.min, max = limits::DURATION.max))]
    min_duration_s: Option<f64>,
    /// Longest transition duration searched [s] (default 4 periods).
    #[serde(default)]
    #[schemars(range(min = limits::DURATION.min, max = limits::DURATION.max))]
    max_duration_s: Option<f64>,
}

/// One target pose; the timing and margin apply to the leg *into* it.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "Target")]
#[schemars(extend("allOf" = [
    {"not": {"required": ["quaternion", "tilt_torsion_rad"]}},
    {"not": {"required": ["omega_rad_s", "duration_s"]}}
]))]
struct RawTarget {
    /// Position [m].
    #[schemars(length(min = 3, max = 3), inner(range(min = -limits::COORDINATE_M, max = limits::COORDINATE_M)))]
    position: Vec<f64>,
    /// Orientation as a unit quaternion [w, x, y, z] (rigid platforms).
    #[serde(default)]
    #[schemars(length(min = 4, max = 4), inner(range(min = -1.000001, max = 1.000001)))]
    quaternion: Option<Vec<f64>>,
    /// Orientation as tilt-and-torsion angles [φ, θ, σ] (Eq. 6.45, rigid platforms), each within ±4π.
    #[serde(default)]
    #[schemars(length(min = 3, max = 3), inner(range(min = -limits::ANGLE_RAD, max = limits::ANGLE_RAD)))]
    tilt_torsion_rad: Option<Vec<f64>>,
    /// Frequency of the leg into this point [rad/s] (default: natural, Eq. 5.30).
    #[serde(default)]
    #[schemars(range(min = limits::FREQUENCY.min, max = limits::FREQUENCY.max))]
    omega_rad_s: Option<f64>,
    /// Duration of the leg into this point [s] (instead of `omega_rad_s`).
    #[serde(default)]
    #[schemars(range(min = limits::DURATION.min, max = limits::DURATION.max))]
    duration_s: Option<f64>,
    /// Minimum tension along the leg into this point [N] (at least the spec's).
    #[serde(default)]
    min_tension_n: Option<f64>,
}

/// The grid searched for intermediate and rest points (Sec. 6.4.2).
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "Search")]
struct RawPointSearch {
    /// Candidates [n_x, n_y, n_tilt] (default [25, 25, 7]), each 1 to 400,
    /// at most 200000 together (n_x·n_y·n_tilt).
    #[serde(default)]
    #[schemars(length(min = 3, max = 3), inner(range(min = 1, max = 400)))]
    grid: Option<Vec<usize>>,
    /// Largest tilt searched [rad] (default 0.6), 0 to π.
    #[serde(default)]
    #[schemars(range(min = 0, max = std::f64::consts::PI))]
    tilt_max_rad: Option<f64>,
    /// Heights tried for inserted points [m] (default: around the neighbours' mid-height), at most 100.
    #[serde(default)]
    #[schemars(length(min = 1, max = limits::MAX_HEIGHTS), inner(range(min = -limits::COORDINATE_M, max = limits::COORDINATE_M)))]
    heights_m: Option<Vec<f64>>,
    /// Screening sample rate [Hz] (default 200; the plan is verified at `sample_rate_hz`).
    #[serde(default)]
    #[schemars(range(min = limits::SCREENING_RATE.min, max = limits::SCREENING_RATE.max))]
    sample_rate_hz: Option<f64>,
}

// ---------------------------------------------------------- checked values

/// A validated spec.
#[derive(Debug, Clone)]
pub struct Spec {
    /// Preset name, or `custom`.
    pub robot_name: String,
    pub robot: Robot,
    /// One winch per cable, when the spec gives them (`robot.winches`).
    pub winches: Option<Vec<WinchModel>>,
    pub trajectory: TrajectorySpec,
    pub sample_rate_hz: f64,
    pub min_tension_n: f64,
}

/// A validated trajectory request.
#[derive(Debug, Clone)]
pub enum TrajectorySpec {
    Periodic(PeriodicSpec),
    Sequence(SequenceSpec),
    PointToPoint(PointToPointSpec),
    Path(PathSpec),
}

/// How long the leg into a target lasts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LegTiming {
    /// The natural frequency at the leg's mid-height (Eq. 5.30/6.30).
    Natural,
    /// An explicit segment frequency ω_i [rad/s] (`T_i = π/ω_i`).
    Omega(f64),
}

/// One target of a point-to-point trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetSpec {
    pub pose: Pose,
    /// Timing of the leg that arrives here (unused for the first point).
    pub timing: LegTiming,
    /// Minimum tension along the leg that arrives here [N] (at least the
    /// spec's global `min_tension_n`).
    pub min_tension_n: f64,
}

/// The grid of candidates searched for intermediate points (Sec. 6.4.2).
#[derive(Debug, Clone, PartialEq)]
pub struct PointSearch {
    /// Candidates along x, y and the tilt θ (the tilt count is ignored for
    /// a point mass).
    pub grid: [usize; 3],
    /// Largest tilt θ searched [rad] (from 0).
    pub tilt_max_rad: f64,
    /// Heights tried for the intermediate point, in order; `None`: the
    /// mid-height of its neighbours, then ±0.1 m, ±0.2 m, ±0.3 m.
    pub heights_m: Option<Vec<f64>>,
    /// Sample rate of the search's screening [Hz] (the plan is verified at
    /// the spec's `sample_rate_hz`).
    pub sample_rate_hz: f64,
}

impl Default for PointSearch {
    fn default() -> Self {
        PointSearch {
            grid: [25, 25, 7],
            tilt_max_rad: 0.6,
            heights_m: None,
            sample_rate_hz: 200.0,
        }
    }
}

/// A point-to-point trajectory request (Ch. 5–6).
#[derive(Debug, Clone, PartialEq)]
pub struct PointToPointSpec {
    pub targets: Vec<TargetSpec>,
    /// Insert a point before the last target so that the final
    /// acceleration is zero (Eq. 5.22/5.27).
    pub return_to_rest: bool,
    /// Insert intermediate points where a target cannot be reached directly.
    pub auto_intermediate: bool,
    pub search: PointSearch,
    /// Chains of swing points where one inserted point is not enough.
    pub swings: SwingSearch,
}

/// A periodic translation at constant orientation.
#[derive(Debug, Clone)]
pub struct PeriodicSpec {
    pub center_m: Vector3<f64>,
    pub cos_m: Vector3<f64>,
    pub sin_m: Vector3<f64>,
    pub shape: &'static str,
    pub cycles: f64,
    /// Explicit frequency; `None` means the natural frequency at `center`.
    pub omega_override_rps: Option<f64>,
    pub orientation: UnitQuaternion<f64>,
    /// A rotation family (`None`: constant orientation).
    pub rotation: Option<RotationSpec>,
}

/// How the amplitude of a planar pendulum rotation is given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PendulumAmplitude {
    /// θ₀ [rad].
    Angle(f64),
    /// J = ω_r²/ω_n² (Eq. 3.37): θ₀ is solved from Eq. 3.38.
    Ratio(f64),
}

/// A validated rotation family.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RotationSpec {
    /// Ch. 3: pendulum about the centre orientation.
    Pendulum {
        amplitude: PendulumAmplitude,
        start: PendulumStart,
    },
    /// Ch. 4: constant tilt θ₀, azimuth ω_n t − π/2, zero torsion.
    Tilt { tilt_rad: f64 },
}

impl PeriodicSpec {
    pub fn center_pose(&self) -> Pose {
        Pose {
            position_m: self.center_m,
            orientation: self.orientation,
        }
    }
}

/// A transition sequence (Ch. 7): from rest at `start`, through each
/// periodic item for its cycles, back to rest at `end`.
#[derive(Debug, Clone)]
pub struct SequenceSpec {
    pub start: Pose,
    pub items: Vec<PeriodicSpec>,
    pub end: Pose,
    pub blend: Blend,
    pub search: SearchSpec,
}

/// Settings of the δ/T search of every transition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchSpec {
    /// Departure phases swept per source period (default 360).
    pub departure_phases: usize,
    /// Arrival phases swept per goal period (default 1: the thesis' fixed arrival).
    pub arrival_phases: usize,
    /// Bounds on `T` [s]; `None`: 0.05 and 4 periods of the slower motion.
    pub min_duration_s: Option<f64>,
    pub max_duration_s: Option<f64>,
}

fn finite(path: &str, v: f64) -> Result<f64, SpecError> {
    if v.is_finite() {
        Ok(v)
    } else {
        err(path, format!("must be a finite number, got {v}"))
    }
}

/// A number as a reader wants it in a message: plain when moderate,
/// scientific when tiny or huge (`1e-300`, not 300 zeros).
fn num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e7).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// `v` inside the physical range `r` (see [`crate::limits`]).
fn quantity(path: &str, v: f64, r: &Range) -> Result<f64, SpecError> {
    if r.contains(v) {
        Ok(v)
    } else {
        err(
            path,
            format!(
                "must be between {} and {} {}, got {}",
                num(r.min),
                num(r.max),
                r.unit,
                num(v)
            ),
        )
    }
}

/// A finite number of magnitude at most `max`.
fn bounded(path: &str, v: f64, max: f64, unit: &str) -> Result<f64, SpecError> {
    if v.is_finite() && v.abs() <= max {
        Ok(v)
    } else {
        err(
            path,
            format!(
                "must be a number between −{} and {} {unit}, got {}",
                num(max),
                num(max),
                num(v)
            ),
        )
    }
}

/// A position-like vector: 3 numbers, or 2 for planar robots (`[x, y]`,
/// x down), returned in 3-D.
fn vector(path: &str, v: &[f64], kind: PlatformKind) -> Result<Vector3<f64>, SpecError> {
    let want = if kind == PlatformKind::Planar { 2 } else { 3 };
    if v.len() != want {
        let what = if want == 2 {
            "[x, y] (planar robot, x down)"
        } else {
            "[x, y, z]"
        };
        return err(
            path,
            format!("expected {want} numbers {what}, got {}", v.len()),
        );
    }
    for (i, x) in v.iter().enumerate() {
        bounded(&format!("{path}[{i}]"), *x, limits::COORDINATE_M, "m")?;
    }
    Ok(Vector3::new(v[0], v[1], if want == 3 { v[2] } else { 0.0 }))
}

/// Refuse a trajectory point `p` (with `extent_m` of motion about it) that
/// is more than [`limits::REACH_ROBOT_SIZES`] robot sizes from the anchors:
/// no cable robot reaches there, and far-off numbers size unbounded work
/// (periods, plots).
fn reach(path: &str, p: &Vector3<f64>, extent_m: f64, robot: &Robot) -> Result<(), SpecError> {
    let n = robot.cables.len() as f64;
    let centre = robot
        .cables
        .iter()
        .fold(Vector3::zeros(), |acc, c| acc + c.base_m)
        / n;
    let size = robot
        .cables
        .iter()
        .map(|c| (c.base_m - centre).norm())
        .fold(limits::MIN_ROBOT_SIZE_M, f64::max);
    let limit = limits::REACH_ROBOT_SIZES * size;
    let far = (p - centre).norm() + extent_m;
    if far > limit {
        return err(
            path,
            format!(
                "the motion reaches {far:.3} m from the anchors' centre, more than {} robot sizes ({limit:.3} m); keep positions and amplitudes within the robot",
                limits::REACH_ROBOT_SIZES
            ),
        );
    }
    Ok(())
}

const PRESETS: &str = "`laval-3dof`, `laval-planar` or `laval-6dof`";
/// The robot presets (see [`PRESETS`] for the message form).
pub const PRESET_NAMES: [&str; 3] = ["laval-3dof", "laval-planar", "laval-6dof"];
/// The platform types of a custom robot.
pub const PLATFORM_TYPES: [&str; 3] = ["point_mass", "planar", "rigid"];

fn preset(name: &str, raw: &RawPreset, path: &str) -> Result<Robot, SpecError> {
    let mut robot = match name {
        "laval-3dof" => Robot::laval_3dof(),
        "laval-6dof" => {
            let d = raw
                .d_m
                .map(|d| quantity(&join(path, "d_m"), d, &limits::PRESET_D_M))
                .transpose()?
                .unwrap_or(0.035);
            Robot::laval_6dof(d)
        }
        "laval-planar" => {
            let l = raw
                .l_m
                .map(|l| quantity(&join(path, "l_m"), l, &limits::PRESET_L_M))
                .transpose()?
                .unwrap_or(1.0);
            Robot::laval_planar(l)
        }
        other => {
            return err(
                join(path, "preset"),
                format!("unknown robot preset `{other}`; use {PRESETS}"),
            );
        }
    };
    if raw.d_m.is_some() && name != "laval-6dof" {
        return err(
            join(path, "d_m"),
            "`d_m` only applies to `laval-6dof`; remove it",
        );
    }
    if raw.l_m.is_some() && name != "laval-planar" {
        return err(
            join(path, "l_m"),
            "`l_m` only applies to `laval-planar`; remove it",
        );
    }
    if let Some(t) = raw.max_tension_n {
        robot.max_tension_n = quantity(&join(path, "max_tension_n"), t, &limits::TENSION)?;
    }
    Ok(robot)
}

fn inertia(
    path: &str,
    v: Option<&Value>,
    kind: PlatformKind,
    mass: f64,
) -> Result<Matrix3<f64>, SpecError> {
    let Some(v) = v else {
        return match kind {
            PlatformKind::PointMass => Ok(Matrix3::zeros()),
            _ => err(
                path,
                "a rigid platform needs `inertia_kgm2`: a number I_zz (planar), [I_xx, I_yy, I_zz] or a 3×3 matrix",
            ),
        };
    };
    let _ = mass;
    if kind == PlatformKind::PointMass {
        return err(path, "a point mass has no inertia; remove `inertia_kgm2`");
    }
    let fix = "give a number (planar: I_zz), [I_xx, I_yy, I_zz] or a 3×3 symmetric matrix [[..],[..],[..]] in kg·m²";
    let m = if let Some(x) = v.as_f64() {
        if kind != PlatformKind::Planar {
            return err(
                path,
                format!("a single number is only for planar platforms; {fix}"),
            );
        }
        Matrix3::from_diagonal(&Vector3::new(
            0.0,
            0.0,
            quantity(path, x, &limits::INERTIA)?,
        ))
    } else if let Ok(d) = serde_json::from_value::<Vec<f64>>(v.clone()) {
        if d.len() != 3 {
            return err(
                path,
                format!("expected 3 principal moments, got {}; {fix}", d.len()),
            );
        }
        for (i, x) in d.iter().enumerate() {
            quantity(&format!("{path}[{i}]"), *x, &limits::INERTIA)?;
        }
        Matrix3::from_diagonal(&Vector3::new(d[0], d[1], d[2]))
    } else if let Ok(rows) = serde_json::from_value::<Vec<Vec<f64>>>(v.clone()) {
        if rows.len() != 3 || rows.iter().any(|r| r.len() != 3) {
            return err(path, format!("expected a 3×3 matrix; {fix}"));
        }
        for (i, r) in rows.iter().enumerate() {
            for (j, x) in r.iter().enumerate() {
                bounded(
                    &format!("{path}[{i}][{j}]"),
                    *x,
                    limits::INERTIA.max,
                    "kg·m²",
                )?;
            }
        }
        Matrix3::from_fn(|i, j| rows[i][j])
    } else {
        return err(path, format!("not an inertia; {fix}"));
    };
    Ok(m)
}

fn custom_robot(raw: RawRobot, path: &str) -> Result<Robot, SpecError> {
    let ppath = join(path, "platform");
    let kind = match raw.platform.kind.as_str() {
        "point_mass" => PlatformKind::PointMass,
        "planar" => PlatformKind::Planar,
        "rigid" => PlatformKind::Rigid,
        other => {
            return err(
                join(&ppath, "type"),
                format!("unknown platform type `{other}`; use `point_mass`, `planar` or `rigid`"),
            );
        }
    };
    let mass = quantity(
        &join(&ppath, "mass_kg"),
        raw.platform.mass_kg,
        &limits::MASS,
    )?;
    let inertia = inertia(
        &join(&ppath, "inertia_kgm2"),
        raw.platform.inertia_kgm2.as_ref(),
        kind,
        mass,
    )?;
    let cpath = join(path, "cables");
    if raw.cables.len() < kind.dof() {
        return err(
            cpath,
            format!(
                "a {} platform needs at least {} cables (one per degree of freedom), got {}; add cables",
                kind.name(),
                kind.dof(),
                raw.cables.len()
            ),
        );
    }
    if raw.cables.len() > MAX_CABLES {
        return err(
            cpath,
            format!(
                "at most {MAX_CABLES} cables are supported, got {}; remove cables",
                raw.cables.len()
            ),
        );
    }
    let mut cables = Vec::new();
    for (i, c) in raw.cables.iter().enumerate() {
        let p = format!("{cpath}[{i}]");
        let base_m = vector(&join(&p, "base"), &c.base, kind)?;
        let attach_m = match (&c.attach, kind) {
            (None, _) => Vector3::zeros(),
            (Some(_), PlatformKind::PointMass) => {
                return err(
                    join(&p, "attach"),
                    "a point-mass platform has no attachment offsets; remove `attach`",
                );
            }
            (Some(a), _) => vector(&join(&p, "attach"), a, kind)?,
        };
        let pulley = match &c.pulley {
            None => None,
            Some(raw) => {
                let pp = join(&p, "pulley");
                let axis = vector(&join(&pp, "axis"), &raw.axis, kind)?;
                if axis.norm() == 0.0 {
                    return err(
                        join(&pp, "axis"),
                        "the swivel axis must not be zero; give the direction the cable enters the pulley",
                    );
                }
                if raw.radius_m > 10.0 {
                    return err(
                        join(&pp, "radius_m"),
                        format!(
                            "a pulley radius of {} m is not plausible; give it in metres (at most 10)",
                            raw.radius_m
                        ),
                    );
                }
                Some(Pulley {
                    axis,
                    radius_m: quantity(
                        &join(&pp, "radius_m"),
                        raw.radius_m,
                        &limits::PULLEY_RADIUS,
                    )?,
                })
            }
        };
        cables.push(Cable {
            base_m,
            attach_m,
            pulley,
        });
    }
    let g = raw
        .gravity_mps2
        .map(|g| quantity(&join(path, "gravity_mps2"), g, &limits::GRAVITY))
        .transpose()?;
    let mut gravity = Robot::default_gravity(kind);
    if let Some(g) = g {
        gravity = gravity.normalize() * g;
    }
    let max_t = raw
        .max_tension_n
        .map(|t| quantity(&join(path, "max_tension_n"), t, &limits::TENSION))
        .transpose()?;
    Robot::new(
        kind,
        mass,
        inertia,
        cables,
        gravity,
        max_t.unwrap_or(f64::INFINITY),
    )
    .map_err(|e| match e {
        RobotError::DuplicateCable { first, second, .. } => SpecError {
            path: format!("{cpath}[{}]", second - 1),
            message: format!(
                "cables {first} and {second} are the same cable (same `base` and same `attach`); \
                 remove one, or move its base anchor or its attachment (cables may share one of the two)"
            ),
        },
        RobotError::Inertia => SpecError {
            path: join(&ppath, "inertia_kgm2"),
            message: "inertia tensor must be symmetric positive definite".into(),
        },
        RobotError::Pulley { cable } => SpecError {
            path: format!("{cpath}[{}].pulley", cable - 1),
            message: RobotError::Pulley { cable }.to_string(),
        },
        other => SpecError {
            path: path.into(),
            message: other.to_string(),
        },
    })
}

fn winch(raw: &RawWinch, path: &str) -> Result<WinchModel, SpecError> {
    let drum =
        raw.drum_radius_m.is_some() || raw.counts_per_rev.is_some() || raw.gear_ratio.is_some();
    let metres_per_count = match (raw.metres_per_count, drum) {
        (Some(m), false) => quantity(
            &join(path, "metres_per_count"),
            m,
            &limits::METRES_PER_COUNT,
        )?,
        (None, true) => {
            let (Some(r), Some(n)) = (raw.drum_radius_m, raw.counts_per_rev) else {
                return err(
                    path,
                    "a drum winch needs `drum_radius_m` and `counts_per_rev` (and optionally `gear_ratio`)",
                );
            };
            WinchModel::drum_metres_per_count(
                quantity(&join(path, "drum_radius_m"), r, &limits::LENGTH)?,
                quantity(&join(path, "counts_per_rev"), n, &limits::COUNTS_PER_REV)?,
                quantity(
                    &join(path, "gear_ratio"),
                    raw.gear_ratio.unwrap_or(1.0),
                    &limits::GEAR_RATIO,
                )?,
            )
        }
        _ => {
            return err(
                path,
                "give the resolution as `metres_per_count`, or as `drum_radius_m` + `counts_per_rev` (+ `gear_ratio`), not both",
            );
        }
    };
    let direction = match raw.direction.unwrap_or(1) {
        1 => 1,
        -1 => -1,
        other => {
            return err(
                join(path, "direction"),
                format!("must be 1 (counts grow as the cable pays out) or -1, got {other}"),
            );
        }
    };
    let limit = |field: &str, v: Option<f64>, range: &Range| {
        v.map(|x| quantity(&join(path, field), x, range))
            .transpose()
            .map(|x| x.unwrap_or(f64::INFINITY))
    };
    Ok(WinchModel {
        metres_per_count,
        direction,
        home_length_m: bounded(
            &join(path, "home_length_m"),
            raw.home_length_m,
            limits::COORDINATE_M,
            "m",
        )?,
        max_speed_mps: limit("max_speed_mps", raw.max_speed_mps, &limits::SPEED)?,
        max_accel_mps2: limit("max_accel_mps2", raw.max_accel_mps2, &limits::ACCEL)?,
        max_tension_n: limit("max_tension_n", raw.max_tension_n, &limits::TENSION)?,
        following_window_m: match raw.following_window_m {
            Some(w) => quantity(
                &join(path, "following_window_m"),
                w,
                &limits::FOLLOWING_WINDOW,
            )?,
            None => cspr_core::winch::DEFAULT_FOLLOWING_WINDOW_M,
        },
        following_time_s: match raw.following_time_s {
            Some(t) => quantity(&join(path, "following_time_s"), t, &limits::FOLLOWING_TIME)?,
            None => cspr_core::winch::DEFAULT_FOLLOWING_TIME_S,
        },
    })
}

fn winches(
    raw: Option<&[RawWinch]>,
    cables: usize,
    path: &str,
) -> Result<Option<Vec<WinchModel>>, SpecError> {
    let Some(raw) = raw else { return Ok(None) };
    let path = join(path, "winches");
    if raw.len() != cables {
        return err(
            path,
            format!(
                "give one winch per cable: {cables} entries, got {}",
                raw.len()
            ),
        );
    }
    raw.iter()
        .enumerate()
        .map(|(i, w)| winch(w, &format!("{path}[{i}]")))
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}

type RobotAndWinches = (String, Robot, Option<Vec<WinchModel>>);

fn robot(v: &Value) -> Result<RobotAndWinches, SpecError> {
    match v {
        Value::String(name) => {
            let raw = RawPreset {
                preset: name.clone(),
                d_m: None,
                l_m: None,
                max_tension_n: None,
                winches: None,
            };
            preset(name, &raw, "robot")
                .map(|r| (name.clone(), r, None))
                .map_err(|mut e| {
                    e.path = "robot".into();
                    e
                })
        }
        Value::Object(map) if map.contains_key("preset") => {
            let raw: RawPreset = from_value(v, "robot")?;
            let mut robot = preset(&raw.preset, &raw, "robot")?;
            let w = winches(raw.winches.as_deref(), robot.cables.len(), "robot")?;
            robot.set_winch_limits(w.as_deref().unwrap_or(&[]));
            Ok((raw.preset.clone(), robot, w))
        }
        Value::Object(_) => {
            let mut raw: RawRobot = from_value(v, "robot")?;
            let raw_winches = raw.winches.take();
            let mut robot = custom_robot(raw, "robot")?;
            let w = winches(raw_winches.as_deref(), robot.cables.len(), "robot")?;
            robot.set_winch_limits(w.as_deref().unwrap_or(&[]));
            Ok(("custom".into(), robot, w))
        }
        _ => err(
            "robot",
            format!("expected a preset name ({PRESETS}) or a robot object"),
        ),
    }
}

fn orientation(
    v: Option<&Value>,
    kind: PlatformKind,
    path: &str,
) -> Result<UnitQuaternion<f64>, SpecError> {
    let Some(v) = v else {
        return Ok(UnitQuaternion::identity());
    };
    if kind == PlatformKind::PointMass {
        return err(
            path,
            "a point mass has no orientation; remove `orientation`",
        );
    }
    let raw: RawOrientation = from_value(v, path)?;
    let given = raw.quaternion.is_some() as u8
        + raw.tilt_torsion_rad.is_some() as u8
        + raw.theta_rad.is_some() as u8;
    if given != 1 {
        return err(
            path,
            "give exactly one of `quaternion` [w, x, y, z], `tilt_torsion_rad` [φ, θ, σ] or `theta_rad` (planar)",
        );
    }
    if let Some(theta) = raw.theta_rad {
        let p = join(path, "theta_rad");
        if kind != PlatformKind::Planar {
            return err(
                p,
                "`theta_rad` is for planar platforms; use `quaternion` or `tilt_torsion_rad`",
            );
        }
        let theta = finite(&p, theta)?;
        if theta.abs() > std::f64::consts::FRAC_PI_2 {
            return err(
                p,
                "the planar platform cannot flip (Eq. 3.3): keep −π/2 ≤ θ ≤ π/2",
            );
        }
        return Ok(quat::planar(theta));
    }
    if kind == PlatformKind::Planar {
        return err(path, "a planar platform's orientation is `theta_rad`");
    }
    if let Some(q) = raw.quaternion {
        let p = join(path, "quaternion");
        if q.len() != 4 {
            return err(
                p,
                format!("expected 4 numbers [w, x, y, z], got {}", q.len()),
            );
        }
        for (i, x) in q.iter().enumerate() {
            finite(&format!("{p}[{i}]"), *x)?;
        }
        let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (n - 1.0).abs() > 1e-6 {
            return err(p, format!("quaternion norm is {n:.6}, not 1; normalise it"));
        }
        return Ok(UnitQuaternion::new_normalize(nalgebra::Quaternion::new(
            q[0], q[1], q[2], q[3],
        )));
    }
    let tt = raw.tilt_torsion_rad.unwrap_or_default();
    let p = join(path, "tilt_torsion_rad");
    if tt.len() != 3 {
        return err(p, format!("expected 3 angles [φ, θ, σ], got {}", tt.len()));
    }
    for (i, x) in tt.iter().enumerate() {
        bounded(&format!("{p}[{i}]"), *x, limits::ANGLE_RAD, "rad")?;
    }
    Ok(quat::from_tilt_torsion(tt[0], tt[1], tt[2]))
}

fn periodic(v: &Value, robot: &Robot, p: &str) -> Result<PeriodicSpec, SpecError> {
    let kind = robot.kind;
    let raw: RawPeriodic = from_value(v, p)?;
    let center_m = vector(&join(p, "center"), &raw.center, kind)?;
    let shapes = raw.line.is_some() as u8
        + raw.circle.is_some() as u8
        + raw.ellipse.is_some() as u8
        + (raw.cos.is_some() || raw.sin.is_some()) as u8;
    if shapes != 1 {
        return err(
            p,
            "give exactly one shape: `line`, `circle`, `ellipse`, or `cos`/`sin` amplitude vectors",
        );
    }
    let planar = kind == PlatformKind::Planar;
    let (shape, (cos_m, sin_m)) = if let Some(l) = &raw.line {
        let dpath = join(p, "line.direction");
        let d = vector(&dpath, &l.direction, kind)?;
        if d.norm() == 0.0 {
            return err(dpath, "direction must be a non-zero vector");
        }
        let a = bounded(
            &join(p, "line.amplitude_m"),
            l.amplitude_m,
            limits::COORDINATE_M,
            "m",
        )?;
        ("line", cspr_core::trajectory::periodic::line(&d, a))
    } else if let Some(c) = &raw.circle {
        let r = quantity(&join(p, "circle.radius_m"), c.radius_m, &limits::LENGTH)?;
        let normal = match (&c.normal, planar) {
            (Some(_), true) => {
                return err(
                    join(p, "circle.normal"),
                    "a planar circle lies in the plane; remove `normal`",
                );
            }
            (Some(n), false) => {
                let n = vector(&join(p, "circle.normal"), n, kind)?;
                if n.norm() == 0.0 {
                    return err(join(p, "circle.normal"), "normal must be a non-zero vector");
                }
                n
            }
            (None, _) => Vector3::z(),
        };
        (
            "circle",
            cspr_core::trajectory::periodic::circle(&normal, r),
        )
    } else if let Some(e) = &raw.ellipse {
        if planar {
            return err(
                join(p, "ellipse"),
                "`ellipse` (Eq. 4.45) is spatial; for a planar robot give `cos` and `sin`",
            );
        }
        let a = quantity(&join(p, "ellipse.major_m"), e.major_m, &limits::LENGTH)?;
        let b = quantity(&join(p, "ellipse.minor_m"), e.minor_m, &limits::LENGTH)?;
        let ang = bounded(&join(p, "ellipse.angle_rad"), e.angle_rad, 1e3, "rad")?;
        let vz = bounded(
            &join(p, "ellipse.vertical_m"),
            e.vertical_m,
            limits::COORDINATE_M,
            "m",
        )?;
        (
            "ellipse",
            cspr_core::trajectory::periodic::ellipse(a, b, ang, vz),
        )
    } else {
        let zero: Vec<f64> = vec![0.0; if planar { 2 } else { 3 }];
        let c = vector(&join(p, "cos"), raw.cos.as_ref().unwrap_or(&zero), kind)?;
        let s = vector(&join(p, "sin"), raw.sin.as_ref().unwrap_or(&zero), kind)?;
        ("cos_sin", (c, s))
    };
    reach(p, &center_m, cos_m.norm() + sin_m.norm(), robot)?;
    let cycles = raw
        .cycles
        .map(|c| quantity(&join(p, "cycles"), c, &limits::CYCLES))
        .transpose()?
        .unwrap_or(1.0);
    let omega = match (raw.omega_rad_s, raw.period_s) {
        (Some(_), Some(_)) => return err(p, "give `omega_rad_s` or `period_s`, not both"),
        (Some(w), None) => Some(quantity(&join(p, "omega_rad_s"), w, &limits::FREQUENCY)?),
        (None, Some(t)) => {
            Some(std::f64::consts::TAU / quantity(&join(p, "period_s"), t, &limits::DURATION)?)
        }
        (None, None) => None,
    };
    let orientation = orientation(raw.orientation.as_ref(), kind, &join(p, "orientation"))?;
    let rotation = raw
        .rotation
        .as_ref()
        .map(|r| rotation(r, kind, &join(p, "rotation"), raw.orientation.is_some()))
        .transpose()?;
    Ok(PeriodicSpec {
        center_m,
        cos_m,
        sin_m,
        shape,
        cycles,
        omega_override_rps: omega,
        orientation,
        rotation,
    })
}

fn rotation(
    r: &RawRotation,
    kind: PlatformKind,
    p: &str,
    has_orientation: bool,
) -> Result<RotationSpec, SpecError> {
    use std::f64::consts::FRAC_PI_2;
    match kind {
        PlatformKind::PointMass => err(p, "a point mass does not rotate; remove `rotation`"),
        PlatformKind::Planar => {
            if r.tilt_rad.is_some() {
                return err(
                    join(p, "tilt_rad"),
                    "`tilt_rad` is the 6-DOF family; a planar robot takes `amplitude_rad` or `frequency_ratio`",
                );
            }
            let amplitude = match (r.amplitude_rad, r.frequency_ratio) {
                (Some(a), None) => {
                    let ap = join(p, "amplitude_rad");
                    let a = finite(&ap, a)?;
                    if !(a > 0.0 && a <= FRAC_PI_2) {
                        return err(
                            ap,
                            format!(
                                "the pendulum amplitude θ₀ must be in (0, π/2] (the platform cannot flip, Eq. 3.3), got {a}"
                            ),
                        );
                    }
                    PendulumAmplitude::Angle(a)
                }
                (None, Some(j)) => PendulumAmplitude::Ratio(quantity(
                    &join(p, "frequency_ratio"),
                    j,
                    &limits::FREQUENCY_RATIO,
                )?),
                _ => {
                    return err(
                        p,
                        "give exactly one of `amplitude_rad` (θ₀) or `frequency_ratio` (J, Eq. 3.37)",
                    );
                }
            };
            let start = match r.start.as_deref() {
                None | Some("zero") => PendulumStart::Zero,
                Some("amplitude") => PendulumStart::Amplitude,
                Some(other) => {
                    return err(
                        join(p, "start"),
                        format!(
                            "unknown start `{other}`; use `zero` (Eq. 3.25) or `amplitude` (Eq. 3.26)"
                        ),
                    );
                }
            };
            Ok(RotationSpec::Pendulum { amplitude, start })
        }
        PlatformKind::Rigid => {
            if r.amplitude_rad.is_some() || r.frequency_ratio.is_some() || r.start.is_some() {
                return err(
                    p,
                    "a rigid platform's rotation family is the constant tilt of Sec. 4.3.2: give only `tilt_rad`",
                );
            }
            if has_orientation {
                return err(
                    p,
                    "the tilt family sets the orientation (Eq. 4.33); remove `orientation`",
                );
            }
            let tp = join(p, "tilt_rad");
            let Some(t) = r.tilt_rad else {
                return err(tp, "missing the constant tilt θ₀ [rad]");
            };
            let t = finite(&tp, t)?;
            if !(t.abs() < FRAC_PI_2) || t == 0.0 {
                return err(
                    tp,
                    format!("the tilt θ₀ must be non-zero with |θ₀| < π/2 (Eq. 4.54), got {t}"),
                );
            }
            Ok(RotationSpec::Tilt { tilt_rad: t })
        }
    }
}

fn rest_pose(raw: &RawRest, robot: &Robot, path: &str) -> Result<Pose, SpecError> {
    let kind = robot.kind;
    let ppath = join(path, "position");
    let position_m = vector(&ppath, &raw.position, kind)?;
    reach(&ppath, &position_m, 0.0, robot)?;
    Ok(Pose {
        position_m,
        orientation: orientation(raw.orientation.as_ref(), kind, &join(path, "orientation"))?,
    })
}

fn sequence(v: &Value, robot: &Robot) -> Result<SequenceSpec, SpecError> {
    let p = "trajectory";
    let raw: RawSequence = from_value(v, p)?;
    if raw.items.is_empty() {
        return err(
            join(p, "items"),
            "a sequence needs at least one periodic item, e.g. [{\"type\": \"periodic\", ...}]",
        );
    }
    if raw.items.len() > limits::MAX_ITEMS {
        return err(
            join(p, "items"),
            format!(
                "{} items, more than the {} a sequence may have; split it into several plans",
                raw.items.len(),
                limits::MAX_ITEMS
            ),
        );
    }
    let mut items = Vec::with_capacity(raw.items.len());
    for (i, item) in raw.items.iter().enumerate() {
        let ip = format!("{p}.items[{i}]");
        match item.get("type").and_then(Value::as_str) {
            Some("periodic") => items.push(periodic(item, robot, &ip)?),
            _ => {
                return err(
                    join(&ip, "type"),
                    "each sequence item is a periodic motion: set `\"type\": \"periodic\"`",
                );
            }
        }
    }
    let start = match &raw.start {
        Some(r) => rest_pose(r, robot, &join(p, "start"))?,
        None => items[0].center_pose(),
    };
    let end = match &raw.end {
        Some(r) => rest_pose(r, robot, &join(p, "end"))?,
        None => items[items.len() - 1].center_pose(),
    };
    let blend = match raw.blend.as_deref() {
        None | Some("quintic") => Blend::Quintic,
        Some("septic") => Blend::Septic,
        Some(other) => {
            return err(
                join(p, "blend"),
                format!("unknown blend `{other}`; use `quintic` (Eq. 7.15) or `septic` (Eq. 7.17)"),
            );
        }
    };
    let sp = join(p, "search");
    let rs = raw.search.unwrap_or(RawSearch {
        departure_phases: None,
        arrival_phases: None,
        min_duration_s: None,
        max_duration_s: None,
    });
    let count = |v: Option<usize>, name: &str, default: usize| match v {
        Some(n) if !(1..=100_000).contains(&n) => {
            err(join(&sp, name), "must be between 1 and 100000")
        }
        Some(n) => Ok(n),
        None => Ok(default),
    };
    let search = SearchSpec {
        departure_phases: count(rs.departure_phases, "departure_phases", 360)?,
        arrival_phases: count(rs.arrival_phases, "arrival_phases", 1)?,
        min_duration_s: rs
            .min_duration_s
            .map(|t| quantity(&join(&sp, "min_duration_s"), t, &limits::DURATION))
            .transpose()?,
        max_duration_s: rs
            .max_duration_s
            .map(|t| quantity(&join(&sp, "max_duration_s"), t, &limits::DURATION))
            .transpose()?,
    };
    let phases = search.departure_phases * search.arrival_phases;
    if phases > limits::MAX_PHASES {
        return err(
            sp,
            format!(
                "`departure_phases` × `arrival_phases` = {phases}, more than the {} phases a transition search sweeps; lower one of them",
                limits::MAX_PHASES
            ),
        );
    }
    if let (Some(lo), Some(hi)) = (search.min_duration_s, search.max_duration_s)
        && lo >= hi
    {
        return err(
            join(&sp, "max_duration_s"),
            "must be larger than `min_duration_s`",
        );
    }
    Ok(SequenceSpec {
        start,
        items,
        end,
        blend,
        search,
    })
}

const TRAJECTORY_TYPES: &str = "`periodic`, `sequence`, `point_to_point` or `path`";

fn search(raw: Option<&RawPointSearch>, path: &str) -> Result<PointSearch, SpecError> {
    let mut out = PointSearch::default();
    let Some(raw) = raw else { return Ok(out) };
    if let Some(g) = &raw.grid {
        let p = join(path, "grid");
        if g.len() != 3 || g.iter().any(|&n| !(1..=400).contains(&n)) {
            return err(
                p,
                "expected 3 candidate counts [n_x, n_y, n_tilt], each between 1 and 400",
            );
        }
        let candidates = g.iter().product::<usize>();
        if candidates > limits::MAX_CANDIDATES {
            return err(
                p,
                format!(
                    "{} × {} × {} = {candidates} candidates per height, more than the {} a search screens; \
                     lower one of the counts",
                    g[0],
                    g[1],
                    g[2],
                    limits::MAX_CANDIDATES
                ),
            );
        }
        out.grid = [g[0], g[1], g[2]];
    }
    if let Some(t) = raw.tilt_max_rad {
        let p = join(path, "tilt_max_rad");
        let t = finite(&p, t)?;
        if !(0.0..std::f64::consts::PI).contains(&t) {
            return err(p, "must be between 0 and π rad");
        }
        out.tilt_max_rad = t;
    }
    if let Some(h) = &raw.heights_m {
        let p = join(path, "heights_m");
        if h.is_empty() {
            return err(p, "give at least one height, or remove `heights_m`");
        }
        if h.len() > limits::MAX_HEIGHTS {
            return err(
                p,
                format!(
                    "{} heights, more than the {} a search tries; give fewer",
                    h.len(),
                    limits::MAX_HEIGHTS
                ),
            );
        }
        for (i, z) in h.iter().enumerate() {
            bounded(&format!("{p}[{i}]"), *z, limits::COORDINATE_M, "m")?;
        }
        out.heights_m = Some(h.clone());
    }
    if let Some(r) = raw.sample_rate_hz {
        let p = join(path, "sample_rate_hz");
        let r = quantity(&p, r, &limits::SCREENING_RATE)?;
        out.sample_rate_hz = r;
    }
    Ok(out)
}

fn target(
    v: &Value,
    robot: &Robot,
    path: &str,
    first: bool,
    min_tension_n: f64,
) -> Result<TargetSpec, SpecError> {
    let raw: RawTarget = from_value(v, path)?;
    let kind = robot.kind;
    let position = vector(&join(path, "position"), &raw.position, kind)?;
    reach(&join(path, "position"), &position, 0.0, robot)?;
    let mut given = serde_json::Map::new();
    if let Some(q) = &raw.quaternion {
        given.insert("quaternion".into(), serde_json::json!(q));
    }
    if let Some(t) = &raw.tilt_torsion_rad {
        given.insert("tilt_torsion_rad".into(), serde_json::json!(t));
    }
    if kind == PlatformKind::PointMass && !given.is_empty() {
        return err(
            path,
            "a point mass has no orientation; remove `quaternion` / `tilt_torsion_rad`",
        );
    }
    let orientation = if given.is_empty() {
        UnitQuaternion::identity()
    } else {
        orientation(Some(&Value::Object(given)), kind, path)?
    };
    let pose = Pose {
        position_m: position,
        orientation,
    };
    // Robots with as many cables as degrees of freedom hang from their
    // anchors (feasibility::height_rule_applies); redundant ones, fully
    // constrained frames included, are judged by their tensions alone.
    let suspended = cspr_core::feasibility::height_rule_applies(robot);
    for (j, c) in robot.cables.iter().enumerate() {
        let rho = position + orientation * c.attach_m - c.base_m;
        if suspended && rho.dot(&robot.down()) <= 0.0 {
            return err(
                join(path, "position"),
                format!(
                    "the platform would be at or above the anchor of cable {} (anchor height {:.3} m); \
                     targets must hang below the anchors: lower this point",
                    j + 1,
                    c.base_m.z
                ),
            );
        }
    }
    if first && (raw.omega_rad_s.is_some() || raw.duration_s.is_some()) {
        return err(
            path,
            "the first point starts the trajectory; `omega_rad_s` / `duration_s` time the leg *into* a point, so set them on a later point",
        );
    }
    let timing = match (raw.omega_rad_s, raw.duration_s) {
        (Some(_), Some(_)) => return err(path, "give `omega_rad_s` or `duration_s`, not both"),
        (Some(w), None) => {
            LegTiming::Omega(quantity(&join(path, "omega_rad_s"), w, &limits::FREQUENCY)?)
        }
        (None, Some(t)) => LegTiming::Omega(cspr_core::basis::segment_frequency_rps(quantity(
            &join(path, "duration_s"),
            t,
            &limits::DURATION,
        )?)),
        (None, None) => LegTiming::Natural,
    };
    let margin = match raw.min_tension_n {
        None => min_tension_n,
        Some(m) => {
            let p = join(path, "min_tension_n");
            let m = finite(&p, m)?;
            if m < min_tension_n || m >= robot.max_tension_n {
                return err(
                    p,
                    format!(
                        "must be at least the spec's `min_tension_n` ({min_tension_n} N) and below the robot's maximum tension"
                    ),
                );
            }
            m
        }
    };
    Ok(TargetSpec {
        pose,
        timing,
        min_tension_n: margin,
    })
}

fn point_to_point(
    v: &Value,
    robot: &Robot,
    min_tension_n: f64,
) -> Result<PointToPointSpec, SpecError> {
    let p = "trajectory";
    if robot.kind == PlatformKind::Planar {
        return err(
            "trajectory.type",
            "point-to-point planning (Ch. 5–6) is for `point_mass` and `rigid` platforms; a planar robot can use `periodic`",
        );
    }
    let raw: RawPointToPoint = from_value(v, p)?;
    let ppath = join(p, "points");
    if raw.points.len() < 2 {
        return err(
            ppath,
            format!(
                "a point-to-point trajectory needs at least 2 points, got {}",
                raw.points.len()
            ),
        );
    }
    if raw.points.len() > limits::MAX_TARGETS {
        return err(
            ppath,
            format!(
                "{} points, more than the {} one plan may have; split the motion into several plans",
                raw.points.len(),
                limits::MAX_TARGETS
            ),
        );
    }
    let mut targets: Vec<TargetSpec> = Vec::new();
    for (i, v) in raw.points.iter().enumerate() {
        let path = format!("{ppath}[{i}]");
        let t = target(v, robot, &path, i == 0, min_tension_n)?;
        if let Some(prev) = targets.last() {
            let same_place = (t.pose.position_m - prev.pose.position_m).norm() < 1e-9;
            let same_turn = t.pose.orientation.angle_to(&prev.pose.orientation) < 1e-9;
            if same_place && same_turn {
                return err(
                    path,
                    format!(
                        "point {} has the same pose as point {}: a leg needs distinct ends; remove the duplicate",
                        i + 1,
                        i
                    ),
                );
            }
        }
        targets.push(t);
    }
    let auto_intermediate = match raw.intermediate_points.as_deref() {
        None | Some("none") => false,
        Some("auto") => true,
        Some(other) => {
            return err(
                join(p, "intermediate_points"),
                format!("unknown value `{other}`; use \"auto\" or \"none\""),
            );
        }
    };
    let mut swings = SwingSearch::default();
    if let Some(n) = raw.max_swings {
        if !limits::SWINGS.contains(&n) {
            return err(
                join(p, "max_swings"),
                format!(
                    "{n} swings is outside {}..={}; give a count in that range",
                    limits::SWINGS.start(),
                    limits::SWINGS.end()
                ),
            );
        }
        swings.max_swings = n;
    }
    swings.choice = match raw.swing_choice.as_deref() {
        None | Some("margin") => SwingChoice::Margin,
        Some("time") => SwingChoice::Time,
        Some(other) => {
            return err(
                join(p, "swing_choice"),
                format!("unknown value `{other}`; use \"margin\" or \"time\""),
            );
        }
    };
    if !auto_intermediate && (raw.max_swings.is_some() || raw.swing_choice.is_some()) {
        let field = if raw.max_swings.is_some() {
            "max_swings"
        } else {
            "swing_choice"
        };
        return err(
            join(p, field),
            "swings are inserted only with `\"intermediate_points\": \"auto\"`; set it, or remove this field",
        );
    }
    Ok(PointToPointSpec {
        targets,
        return_to_rest: raw.return_to_rest,
        auto_intermediate,
        search: search(raw.search.as_ref(), &join(p, "search"))?,
        swings,
    })
}
// ------------------------------------------------- path (TOPP-RA) family

/// Follow a geometric path through waypoints as fast as the cables and
/// winches allow, from rest to rest (time-optimal, TOPP-RA).
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "Path")]
pub(crate) struct RawPath {
    #[serde(rename = "type")]
    _kind: String,
    /// Waypoints in order (at least 2); the path starts at rest on the first
    /// and ends at rest on the last, which must be statically feasible.
    #[schemars(with = "Vec<RawWaypoint>", length(min = 2))]
    points: Vec<Value>,
    /// `"spline"`: a C² cubic spline through every waypoint (default);
    /// `"blend"`: straight segments with C² blends of `blend_radius_m`.
    #[serde(default)]
    #[schemars(schema_with = "crate::schema::path_curve")]
    curve: Option<String>,
    /// Blend radius at the inner waypoints [m of path length] (`curve: "blend"`).
    #[serde(default)]
    blend_radius_m: Option<f64>,
    /// Points of the TOPP-RA grid along the path (default 1000, 10–20000).
    #[serde(default)]
    #[schemars(range(min = 10, max = 20000))]
    grid_points: Option<usize>,
    /// Re-plans allowed when the verification finds a violation between grid
    /// points (each doubles the grid and adds a margin; default 3, at most 6).
    #[serde(default)]
    #[schemars(range(min = 0, max = 6))]
    refinements: Option<usize>,
}

/// One waypoint of a path.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "Waypoint")]
struct RawWaypoint {
    /// Position [m]: `[x, y, z]`, planar `[x, y]`.
    #[schemars(length(min = 2, max = 3))]
    position: Vec<f64>,
    /// Orientation as a unit quaternion [w, x, y, z] (rigid platforms).
    #[serde(default)]
    #[schemars(length(min = 4, max = 4))]
    quaternion: Option<Vec<f64>>,
    /// Orientation as tilt-and-torsion angles [φ, θ, σ] (Eq. 6.45, rigid platforms).
    #[serde(default)]
    #[schemars(length(min = 3, max = 3))]
    tilt_torsion_rad: Option<Vec<f64>>,
    /// Rotation θ of a planar platform [rad].
    #[serde(default)]
    theta_rad: Option<f64>,
}

/// A validated `path` request.
#[derive(Debug, Clone, PartialEq)]
pub struct PathSpec {
    pub waypoints: Vec<Pose>,
    pub curve: Curve,
    pub grid_points: usize,
    pub refinements: usize,
}

fn path_spec(v: &Value, robot: &Robot) -> Result<PathSpec, SpecError> {
    let p = "trajectory";
    let raw: RawPath = from_value(v, p)?;
    let ppath = join(p, "points");
    if raw.points.len() < 2 {
        return err(
            ppath,
            format!(
                "a path needs at least 2 waypoints, got {}",
                raw.points.len()
            ),
        );
    }
    let mut waypoints = Vec::with_capacity(raw.points.len());
    for (i, v) in raw.points.iter().enumerate() {
        let path = format!("{ppath}[{i}]");
        let w: RawWaypoint = from_value(v, &path)?;
        let position = vector(&join(&path, "position"), &w.position, robot.kind)?;
        let mut given = serde_json::Map::new();
        if let Some(q) = &w.quaternion {
            given.insert("quaternion".into(), serde_json::json!(q));
        }
        if let Some(t) = &w.tilt_torsion_rad {
            given.insert("tilt_torsion_rad".into(), serde_json::json!(t));
        }
        if let Some(t) = w.theta_rad {
            given.insert("theta_rad".into(), serde_json::json!(t));
        }
        let orientation = if given.is_empty() {
            UnitQuaternion::identity()
        } else {
            orientation(Some(&Value::Object(given)), robot.kind, &path)?
        };
        for (j, c) in robot.cables.iter().enumerate() {
            let rho = position + orientation * c.attach_m - c.base_m;
            if rho.dot(&robot.down()) <= 0.0 {
                return err(
                    join(&path, "position"),
                    format!(
                        "the platform would be at or above the anchor of cable {}; waypoints must hang below the anchors: lower this point",
                        j + 1
                    ),
                );
            }
        }
        waypoints.push(Pose {
            position_m: position,
            orientation,
        });
    }
    let curve = match raw.curve.as_deref() {
        None | Some("spline") => {
            if raw.blend_radius_m.is_some() {
                return err(
                    join(p, "blend_radius_m"),
                    "a blend radius is for `\"curve\": \"blend\"`; remove it or set the curve",
                );
            }
            Curve::Spline
        }
        Some("blend") => {
            let path = join(p, "blend_radius_m");
            let Some(r) = raw.blend_radius_m else {
                return err(
                    path,
                    "`\"curve\": \"blend\"` needs `blend_radius_m`, the radius of the blend at each inner waypoint [m]",
                );
            };
            Curve::Blended {
                radius_m: quantity(&path, r, &limits::LENGTH)?,
            }
        }
        Some(other) => {
            return err(
                join(p, "curve"),
                format!("unknown curve `{other}`; use \"spline\" or \"blend\""),
            );
        }
    };
    let grid_points = raw.grid_points.unwrap_or(1000);
    if !(10..=20_000).contains(&grid_points) {
        return err(join(p, "grid_points"), "must be between 10 and 20000");
    }
    let refinements = raw.refinements.unwrap_or(3);
    if refinements > 6 {
        return err(join(p, "refinements"), "must be at most 6");
    }
    // The geometric checks (duplicates, turns) with their waypoint numbers.
    GeometricPath::new(&waypoints, curve, path_lever_m(robot)).map_err(|e| {
        let at = match e {
            PathError::Duplicate { index, .. } | PathError::TooFarTurned { index, .. } => {
                format!("{ppath}[{}]", index - 1)
            }
            _ => ppath.clone(),
        };
        SpecError {
            path: at,
            message: e.to_string(),
        }
    })?;
    Ok(PathSpec {
        waypoints,
        curve,
        grid_points,
        refinements,
    })
}

/// The lever arm that weighs rotation against translation in a path's
/// length: the largest attachment radius (0.1 m for a point mass).
pub fn path_lever_m(robot: &Robot) -> f64 {
    let r = robot
        .cables
        .iter()
        .map(|c| c.attach_m.norm())
        .fold(0.0, f64::max);
    if r > 1e-6 { r } else { 0.1 }
}

/// Validate a parsed spec; a spec naming a robot file (`"robot": {"file": …}`)
/// needs [`validate_in`].
pub fn validate(v: &Value) -> Result<Spec, SpecError> {
    if robot_file(v).is_some() {
        return err(
            "robot.file",
            "a robot file is resolved against the spec's folder; validate the spec with `validate_in`",
        );
    }
    validate_resolved(v)
}

/// Check a spec's `robot` value (preset, or robot object) on its own.
pub fn check_robot(v: &Value) -> Result<(), SpecError> {
    robot(v).map(|_| ())
}

/// The robot file a spec names, if `robot` is `{"file": …}`.
fn robot_file(v: &Value) -> Option<&Value> {
    v.get("robot")?.as_object()?.get("file")
}

/// Validate a parsed spec that was read from the folder `dir`: a robot given
/// as `{"file": "cogiro.json"}` is read from that file (relative to `dir`),
/// which holds the robot object (as `cspr import` writes it). Errors in the
/// robot file name it and the path inside it.
pub fn validate_in(v: &Value, dir: &std::path::Path) -> Result<Spec, SpecError> {
    let Some(file) = robot_file(v) else {
        return validate_resolved(v);
    };
    let robot = v["robot"].as_object().expect("robot_file found an object");
    if robot.len() != 1 {
        return err(
            "robot",
            "a robot file stands for the whole robot: give only `file`, and put the other fields in the file",
        );
    }
    let Some(name) = file.as_str() else {
        return err("robot.file", "expected the robot file's path as a string");
    };
    let path = dir.join(name);
    let text = std::fs::read_to_string(&path).map_err(|e| SpecError {
        path: "robot.file".into(),
        message: format!("cannot read robot file {}: {e}", path.display()),
    })?;
    let in_file = |e: SpecError| SpecError {
        path: "robot.file".into(),
        message: format!("in robot file {}: {e}", path.display()),
    };
    let content = parse_json(&text).map_err(in_file)?;
    if robot_file(&serde_json::json!({ "robot": content })).is_some() {
        return Err(in_file(SpecError {
            path: "file".into(),
            message: "a robot file cannot name another robot file".into(),
        }));
    }
    let mut resolved = v.clone();
    resolved["robot"] = content;
    validate_resolved(&resolved).map_err(|e| {
        if e.path == "robot" || e.path.starts_with("robot.") || e.path.starts_with("robot[") {
            let inner = e.path.trim_start_matches("robot").trim_start_matches('.');
            in_file(SpecError {
                path: inner.to_string(),
                message: e.message,
            })
        } else {
            e
        }
    })
}

fn validate_resolved(v: &Value) -> Result<Spec, SpecError> {
    let raw: RawSpec = from_value(v, "")?;
    let (robot_name, mut robot, winches) = robot(&raw.robot)?;
    let sample_rate_hz = raw
        .sample_rate_hz
        .map(|r| quantity("sample_rate_hz", r, &limits::SAMPLE_RATE))
        .transpose()?
        .unwrap_or(1000.0);
    let min_tension_n = raw
        .min_tension_n
        .map(|t| finite("min_tension_n", t))
        .transpose()?
        .unwrap_or(0.0);
    if min_tension_n < 0.0 {
        return err("min_tension_n", "must be at least 0 N (cables cannot push)");
    }
    if (0..robot.cables.len()).any(|j| min_tension_n >= robot.tension_limit_n(j)) {
        return err(
            "min_tension_n",
            "must be below the robot's `max_tension_n` and every winch's `max_tension_n`",
        );
    }
    robot.min_tension_n = min_tension_n;
    let ttype = raw.trajectory.get("type").and_then(Value::as_str);
    let trajectory = match ttype {
        Some("periodic") => {
            TrajectorySpec::Periodic(periodic(&raw.trajectory, &robot, "trajectory")?)
        }
        Some("sequence") => TrajectorySpec::Sequence(sequence(&raw.trajectory, &robot)?),
        Some("point_to_point") => {
            TrajectorySpec::PointToPoint(point_to_point(&raw.trajectory, &robot, min_tension_n)?)
        }
        Some("path") => TrajectorySpec::Path(path_spec(&raw.trajectory, &robot)?),
        Some(other) => {
            return err(
                "trajectory.type",
                format!("unknown trajectory type `{other}`; use {TRAJECTORY_TYPES}"),
            );
        }
        None => {
            return err(
                "trajectory.type",
                format!("missing trajectory `type`; use {TRAJECTORY_TYPES}"),
            );
        }
    };
    Ok(Spec {
        robot_name,
        robot,
        winches,
        trajectory,
        sample_rate_hz,
        min_tension_n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn check(v: Value) -> Result<Spec, SpecError> {
        validate(&v)
    }

    fn base() -> Value {
        json!({"robot": "laval-3dof", "trajectory": {"type": "periodic", "center": [0, 0, -1.2], "sin": [0.8, 0, 0], "cycles": 2}})
    }

    #[test]
    fn minimal_spec_validates() {
        let s = check(base()).unwrap();
        assert_eq!(s.sample_rate_hz, 1000.0);
        assert_eq!(s.robot.cables.len(), 3);
    }

    #[test]
    fn unknown_field_names_path() {
        let mut v = base();
        v["trajectory"]["cyles"] = json!(3);
        let e = check(v).unwrap_err();
        assert_eq!(e.path, "trajectory.cyles");
        assert!(e.message.contains("cyles"), "{e}");
    }

    #[test]
    fn wrong_type_names_path() {
        let mut v = base();
        v["trajectory"]["cycles"] = json!("three");
        assert_eq!(check(v).unwrap_err().path, "trajectory.cycles");
    }

    /// A point-mass robot with `n` cables on a circle of radius 1 m at z = 0.
    fn point_mass_with(n: usize) -> Value {
        let cables: Vec<Value> = (0..n)
            .map(|j| {
                let a = std::f64::consts::TAU * j as f64 / n as f64;
                json!({"base": [a.cos(), a.sin(), 0.0]})
            })
            .collect();
        json!({"robot": {"platform": {"type": "point_mass", "mass_kg": 1.0}, "cables": cables},
            "trajectory": {"type": "periodic", "center": [0, 0, -1], "sin": [0.1, 0, 0]}})
    }

    #[test]
    fn redundant_cable_counts_are_accepted_within_limits() {
        for n in [3, 4, 8, 12] {
            assert_eq!(check(point_mass_with(n)).unwrap().robot.cables.len(), n);
        }
        let e = check(point_mass_with(2)).unwrap_err();
        assert_eq!(e.path, "robot.cables");
        assert!(e.message.contains("at least 3"), "{e}");
        let e = check(point_mass_with(13)).unwrap_err();
        assert_eq!(e.path, "robot.cables");
        assert!(e.message.contains("at most 12"), "{e}");
        // A rigid platform needs six.
        let mut v = point_mass_with(5);
        v["robot"]["platform"] =
            json!({"type": "rigid", "mass_kg": 1.0, "inertia_kgm2": [0.1, 0.1, 0.1]});
        let e = check(v).unwrap_err();
        assert!(e.message.contains("at least 6"), "{e}");
    }

    #[test]
    fn nested_cable_errors_name_index() {
        let v = json!({"robot": {"platform": {"type": "point_mass", "mass_kg": 1.0},
            "cables": [{"base": [1, 0, 0]}, {"base": [0, 1, 0]}, {"base": [0, 1]}]},
            "trajectory": {"type": "periodic", "center": [0, 0, -1], "sin": [0.1, 0, 0]}});
        assert_eq!(check(v).unwrap_err().path, "robot.cables[2].base");
    }

    fn with_winches(winches: Value) -> Value {
        let mut v = base();
        v["robot"] = json!({"preset": "laval-3dof", "winches": winches});
        v
    }

    #[test]
    fn winches_are_optional_and_validated() {
        assert!(check(base()).unwrap().winches.is_none());
        let w = json!({"drum_radius_m": 0.05, "counts_per_rev": 4096, "gear_ratio": 10,
            "home_length_m": 1.5, "max_speed_mps": 3.0});
        let s = check(with_winches(json!([w, w, w]))).unwrap();
        let w0 = s.winches.unwrap()[0];
        assert_eq!(w0.direction, 1);
        assert_eq!(w0.max_speed_mps, 3.0);
        assert!(w0.max_accel_mps2.is_infinite());
        assert_eq!(
            check(with_winches(json!([w, w]))).unwrap_err().path,
            "robot.winches"
        );
        let mut bad = w.clone();
        bad["direction"] = json!(2);
        assert_eq!(
            check(with_winches(json!([w, w, bad]))).unwrap_err().path,
            "robot.winches[2].direction"
        );
        let mut both = w.clone();
        both["metres_per_count"] = json!(1e-6);
        assert_eq!(
            check(with_winches(json!([both, w, w]))).unwrap_err().path,
            "robot.winches[0]"
        );
    }

    #[test]
    fn following_window_has_defaults_and_a_range() {
        let w = json!({"metres_per_count": 1e-5, "home_length_m": 1.5});
        let s = check(with_winches(json!([w, w, w]))).unwrap();
        let w0 = s.winches.unwrap()[0];
        assert_eq!(
            w0.following_window_m,
            cspr_core::winch::DEFAULT_FOLLOWING_WINDOW_M
        );
        assert_eq!(
            w0.following_time_s,
            cspr_core::winch::DEFAULT_FOLLOWING_TIME_S
        );
        let mut own = w.clone();
        own["following_window_m"] = json!(0.005);
        own["following_time_s"] = json!(0.0);
        let s = check(with_winches(json!([w, own, w]))).unwrap();
        let w1 = s.winches.unwrap()[1];
        assert_eq!((w1.following_window_m, w1.following_time_s), (0.005, 0.0));
        for (field, v) in [("following_window_m", 0.0), ("following_time_s", 11.0)] {
            let mut bad = w.clone();
            bad[field] = json!(v);
            assert_eq!(
                check(with_winches(json!([w, w, bad]))).unwrap_err().path,
                format!("robot.winches[2].{field}")
            );
        }
    }
}
