//! The `path` family: a geometric path through waypoints followed as fast
//! as the cables and winches allow, from rest to rest (TOPP-RA,
//! [`cspr_core::topp`]; beyond the thesis, docs/path.md).
//!
//! The timing is planned on a grid and then verified like every other plan
//! on the exact piecewise-quadratic `s(t)`. Between grid points the limits
//! can be passed by a little (the constraints are checked at the grid
//! points only); when the verification finds that, the plan is redone on a
//! grid twice as fine with the tension window and winch limits tightened by
//! what was found, up to `refinements` times, and every attempt is reported.

use crate::document::{PathDoc, PoseDoc, TrajectoryDoc};
use crate::family::{Documents, Figure, Guarantee, Prepared, check_below_anchors};
use crate::plots::SpeedCurves;
use crate::spec::{PathSpec, Spec, SpecError, path_lever_m};
use crate::view::{Marker, MarkerKind};
use cspr_core::Trajectory;
use cspr_core::dynamics::static_tensions;
use cspr_core::feasibility::{VerifyOptions, verify};
use cspr_core::geometric_path::{Curve, GeometricPath};
use cspr_core::kinematics::cable_kinematics;
use cspr_core::robot::MAX_CABLES;
use cspr_core::topp::{
    self, Active, Constraint, Limits, Parameterization, grid_constraints, max_velocity_curve,
    min_velocity_curve,
};
use cspr_core::trajectory::TimedPath;
use serde_json::{Value, json};
use std::fmt::Write as _;

/// Largest grid a refinement may reach.
const MAX_GRID_POINTS: usize = 64_000;

/// The limits of `spec`: its tension window (the robot's and each winch's
/// maximum) and the winches' speed and acceleration limits.
pub fn spec_limits(spec: &Spec) -> Limits {
    let mut l = Limits::tensions(spec.min_tension_n, spec.robot.max_tension_n);
    if let Some(ws) = &spec.winches {
        for (j, w) in ws.iter().enumerate().take(MAX_CABLES) {
            l.max_tension_n[j] = l.max_tension_n[j].min(w.max_tension_n);
            l.max_speed_mps[j] = w.max_speed_mps;
            l.max_accel_mps2[j] = w.max_accel_mps2;
        }
    }
    l
}

/// The worst use of the winch limits along `traj` sampled at `rate_hz`:
/// `max_j max_t |ρ̇_j|/v_j` and `|ρ̈_j|/a_j` with where and which cable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WinchUse {
    pub speed_ratio: f64,
    pub speed_cable: usize,
    pub speed_t_s: f64,
    pub accel_ratio: f64,
    pub accel_cable: usize,
    pub accel_t_s: f64,
}

pub fn winch_use(spec: &Spec, traj: &dyn Trajectory, limits: &Limits, rate_hz: f64) -> WinchUse {
    let mut w = WinchUse {
        speed_ratio: 0.0,
        speed_cable: 1,
        speed_t_s: 0.0,
        accel_ratio: 0.0,
        accel_cable: 1,
        accel_t_s: 0.0,
    };
    let steps = (traj.duration_s() * rate_hz).ceil().max(1.0) as usize;
    for k in 0..=steps {
        let t = traj.duration_s() * k as f64 / steps as f64;
        let kin = cable_kinematics(&spec.robot, &traj.motion(t));
        for j in 0..kin.n {
            let v = kin.rate_mps[j].abs() / limits.max_speed_mps[j];
            if v > w.speed_ratio {
                (w.speed_ratio, w.speed_cable, w.speed_t_s) = (v, j + 1, t);
            }
            let a = kin.accel_mps2[j].abs() / limits.max_accel_mps2[j];
            if a > w.accel_ratio {
                (w.accel_ratio, w.accel_cable, w.accel_t_s) = (a, j + 1, t);
            }
        }
    }
    w
}

/// One planning attempt and what its check found.
#[derive(Debug, Clone, PartialEq)]
pub struct Attempt {
    pub grid_points: usize,
    /// Added to the minimum tension, taken off the maximum [N].
    pub tension_margin_n: f64,
    /// Fraction taken off the winch speed and acceleration limits.
    pub winch_margin: f64,
    pub duration_s: f64,
    /// Smallest tension found by the verification [N].
    pub min_tension_n: f64,
    pub max_tension_n: f64,
    pub winch: WinchUse,
    pub ok: bool,
}

/// The planned timing and the attempts that led to it.
#[derive(Debug)]
pub struct PathPlan {
    pub path: GeometricPath,
    pub timed: TimedPath,
    pub param: Parameterization,
    pub limits: Limits,
    pub attempts: Vec<Attempt>,
}

fn spec_error(path: &str, e: impl std::fmt::Display) -> SpecError {
    SpecError {
        path: path.into(),
        message: e.to_string(),
    }
}

/// Plan the time-optimal timing of `p` and refine it until the screening
/// check passes or the budget is spent.
pub fn plan_path(spec: &Spec, p: &PathSpec) -> Result<PathPlan, SpecError> {
    let robot = &spec.robot;
    let path = GeometricPath::new(&p.waypoints, p.curve, path_lever_m(robot))
        .map_err(|e| spec_error("trajectory.points", e))?;
    let last = p.waypoints.len() - 1;
    for (i, pose) in [(0, &p.waypoints[0]), (last, &p.waypoints[last])] {
        let held = static_tensions(robot, pose).map(|(_, t)| t.min());
        if !held.is_ok_and(|(_, f)| f >= spec.min_tension_n) {
            let why = match held {
                Ok((j, f)) => format!("holding it at rest needs {f:.4} N in cable {}", j + 1),
                Err(e) => e.to_string(),
            };
            return Err(spec_error(
                &format!("trajectory.points[{i}]"),
                format!(
                    "a path starts and ends at rest, so its ends must be statically feasible (tensions ≥ {} N): {why}; move this waypoint inside the static workspace",
                    spec.min_tension_n
                ),
            ));
        }
    }
    let limits = spec_limits(spec);
    let opts = VerifyOptions {
        sample_rate_hz: spec.sample_rate_hz,
        min_tension_n: spec.min_tension_n,
    };
    let (mut grid, mut tension_margin, mut winch_margin) = (p.grid_points, 0.0f64, 0.0f64);
    let mut attempts = Vec::new();
    loop {
        let planned = limits.tightened(tension_margin, winch_margin);
        let param = topp::parameterize(robot, &path, &planned, grid)
            .map_err(|e| spec_error("trajectory.points", format!("{e}; the path cannot be followed within the limits (slow parts of it down by moving waypoints inside the static workspace, or relax the limits)")))?;
        let timed = TimedPath::new(path.clone(), param.s_m.clone(), param.x.clone())
            .map_err(|e| spec_error("trajectory", e))?;
        let check = verify(robot, &timed, &opts, |_| {});
        let winch = winch_use(
            spec,
            &timed,
            &limits,
            spec.sample_rate_hz
                .max(2.0 * grid as f64 / timed.duration_s()),
        );
        let max_limit = limits.max_tension_n[..robot.cables.len()]
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let (lo, hi) = (check.min_tension.value_n, check.max_tension.value_n);
        let (low, high) = (spec.min_tension_n - lo, hi - max_limit);
        let winch_excess = winch.speed_ratio.max(winch.accel_ratio) - 1.0;
        let ok = check.feasible && winch_excess <= 0.0;
        attempts.push(Attempt {
            grid_points: grid,
            tension_margin_n: tension_margin,
            winch_margin,
            duration_s: timed.duration_s(),
            min_tension_n: lo,
            max_tension_n: hi,
            winch,
            ok,
        });
        if ok || attempts.len() > p.refinements || grid * 2 > MAX_GRID_POINTS {
            return Ok(PathPlan {
                path,
                timed,
                param,
                limits,
                attempts,
            });
        }
        grid *= 2;
        tension_margin += 1.5 * low.max(high).max(0.0);
        winch_margin = (winch_margin + 1.5 * winch_excess.max(0.0)).min(0.5);
    }
}

/// `ṡ` from `x = ṡ²`.
fn speed(x: f64) -> f64 {
    x.max(0.0).sqrt()
}

/// The name of an active limit, with its cable and phase.
fn active_name(a: &Active) -> String {
    let phase = if a.accelerating {
        "speeding up"
    } else {
        "braking"
    };
    match a.constraint.cable() {
        Some(j) => format!("{} (cable {j}), {phase}", a.constraint.name()),
        None => format!("{}, {phase}", a.constraint.name()),
    }
}

/// Runs of grid steps with the same active limit: `(first step, last step, limit)`.
fn active_runs(active: &[Active]) -> Vec<(usize, usize, Active)> {
    let mut runs: Vec<(usize, usize, Active)> = Vec::new();
    for (i, a) in active.iter().enumerate() {
        match runs.last_mut() {
            Some(r) if r.2 == *a => r.1 = i,
            _ => runs.push((i, i, *a)),
        }
    }
    runs
}

fn speed_curves(spec: &Spec, plan: &PathPlan) -> Result<SpeedCurves, SpecError> {
    let (s, x, sets) = (&plan.param.s_m, &plan.param.x, &plan.param.controllable);
    let (_, cons) = grid_constraints(&spec.robot, &plan.path, &plan.limits, s.len())
        .map_err(|e| spec_error("trajectory", e))?;
    let (upper, lower) = (max_velocity_curve(&cons), min_velocity_curve(&cons));
    let mut names: Vec<String> = Vec::new();
    let active = plan
        .param
        .active
        .iter()
        .map(|a| {
            let kind = match a.constraint {
                Constraint::MinTension(_) => "minimum tension",
                Constraint::MaxTension(_) => "maximum tension",
                Constraint::WinchSpeed(_) => "winch speed",
                Constraint::WinchAccel(_) => "winch acceleration",
                Constraint::Controllable | Constraint::Cap => "none (switch)",
            };
            match names.iter().position(|n| n == kind) {
                Some(k) => k,
                None => {
                    names.push(kind.into());
                    names.len() - 1
                }
            }
        })
        .collect();
    let pts = |v: &[f64]| {
        s.iter()
            .zip(v)
            .map(|(&s, &x)| (s, speed(x)))
            .collect::<Vec<_>>()
    };
    Ok(SpeedCurves {
        profile: pts(x),
        active,
        active_names: names,
        upper: pts(&upper),
        lower: pts(&lower),
        controllable: s.iter().zip(sets).map(|(&s, k)| (s, speed(k[1]))).collect(),
        waypoints_s: plan.path.waypoint_s().to_vec(),
    })
}

/// Plan a `path` trajectory: its time-optimal timing, the waypoints to
/// mark, its speed curves, and the documents made from the verification.
pub fn prepare<'a>(spec: &'a Spec, p: &'a PathSpec) -> Result<Prepared<'a>, SpecError> {
    let planned = plan_path(spec, p)?;
    let timed = planned.timed.clone();
    let markers = p
        .waypoints
        .iter()
        .zip(planned.path.waypoint_s())
        .enumerate()
        .map(|(i, (w, &s))| Marker {
            kind: MarkerKind::Target,
            position_m: w.position_m,
            t_s: Some(timed.time_at(s)),
            label: format!("W{}", i + 1),
        })
        .collect();
    let curves = speed_curves(spec, &planned)?;
    let report_curves = SpeedSummary::of(&curves);
    Ok(Prepared {
        trajectory: std::sync::Arc::new(timed),
        markers,
        figures: vec![Figure::PathSpeed(curves)],
        finish: Box::new(move |v| documents(spec, p, &planned, &report_curves, v)),
    })
}

/// What the report says about the speed curves.
#[derive(Debug, Clone, Copy)]
struct SpeedSummary {
    peak_speed_mps: f64,
    fraction_needing_speed: f64,
}

impl SpeedSummary {
    fn of(c: &SpeedCurves) -> SpeedSummary {
        // Where the path can only be passed above a minimum speed.
        let needs_speed = c.lower.iter().filter(|p| p.1 > 1e-6).count();
        SpeedSummary {
            peak_speed_mps: c.profile.iter().map(|p| p.1).fold(0.0, f64::max),
            fraction_needing_speed: needs_speed as f64 / c.lower.len().max(1) as f64,
        }
    }
}

fn documents(
    spec: &Spec,
    p: &PathSpec,
    planned: &PathPlan,
    curves: &SpeedSummary,
    v: &cspr_core::feasibility::Verification,
) -> Result<Documents, SpecError> {
    let timed = &planned.timed;
    check_below_anchors(v, "lower the waypoints near the anchors")?;
    let last = planned.attempts.last().expect("one attempt");
    let winch_ok = last.winch.speed_ratio <= 1.0 && last.winch.accel_ratio <= 1.0;
    let feasible = v.feasible && winch_ok;
    let mut problems = Vec::new();
    if !last.ok {
        problems.push(format!(
            "the limits are still passed between grid points after {} attempts (last grid {} points): minimum tension {:.4} N, winch speed at {:.1}% and acceleration at {:.1}% of their limits; raise `grid_points` or `refinements`",
            planned.attempts.len(),
            last.grid_points,
            last.min_tension_n,
            100.0 * last.winch.speed_ratio,
            100.0 * last.winch.accel_ratio
        ));
    }
    let (curve, blend_radius_m) = match p.curve {
        Curve::Spline => ("spline", None),
        Curve::Blended { radius_m } => ("blend", Some(radius_m)),
    };
    let doc = PathDoc {
        curve: curve.into(),
        blend_radius_m,
        lever_m: planned.path.lever_m(),
        points: p.waypoints.iter().map(PoseDoc::from_pose).collect(),
        length_m: planned.path.length(),
        duration_s: timed.duration_s(),
        grid_m: planned.param.s_m.clone(),
        speed_squared: planned.param.x.clone(),
    };
    let guarantee = Guarantee::none(
        "time-optimal paths have no analytic tension guarantee; the timing is verified numerically on its exact s(t)",
    );
    let mut report = serde_json::Map::new();
    report.insert("path".into(), path_report(planned, &doc, curves));
    let description = description(spec, planned, &doc);
    Ok(Documents {
        feasible,
        guarantee,
        equilibrium_inside: true,
        description,
        problems,
        report,
        segments: Vec::new(),
        trajectory: TrajectoryDoc::Path(doc),
    })
}

fn path_report(plan: &PathPlan, doc: &PathDoc, curves: &SpeedSummary) -> Value {
    let timed = &plan.timed;
    let t = timed.grid_times_s();
    let s = &plan.param.s_m;
    let active: Vec<Value> = active_runs(&plan.param.active)
        .iter()
        .map(|&(a, b, act)| {
            json!({
                "from_s_m": s[a], "to_s_m": s[b + 1], "from_t_s": t[a], "to_t_s": t[b + 1],
                "constraint": act.constraint.name(), "cable": act.constraint.cable(),
                "phase": if act.accelerating { "speeding_up" } else { "braking" },
            })
        })
        .collect();
    json!({
        "curve": doc.curve,
        "blend_radius_m": doc.blend_radius_m,
        "length_m": doc.length_m,
        "grid_points": s.len(),
        "waypoints": plan.path.waypoint_s().iter().enumerate().map(|(i, &sw)| json!({
            "point": i + 1, "s_m": sw, "t_s": timed.time_at(sw)})).collect::<Vec<_>>(),
        "peak_speed_mps": curves.peak_speed_mps,
        "fraction_of_grid_needing_speed": curves.fraction_needing_speed,
        "active": active,
        "attempts": plan.attempts.iter().map(|a| json!({
            "grid_points": a.grid_points, "tension_margin_n": a.tension_margin_n,
            "winch_margin": a.winch_margin, "duration_s": a.duration_s,
            "min_tension_n": a.min_tension_n, "max_tension_n": a.max_tension_n,
            "winch_speed_ratio": finite_or_null(a.winch.speed_ratio),
            "winch_accel_ratio": finite_or_null(a.winch.accel_ratio), "ok": a.ok,
        })).collect::<Vec<_>>(),
    })
}

fn finite_or_null(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

/// The summary lines of a path plan: its length and timing, the active
/// limits, the winches' use.
fn description(spec: &Spec, plan: &PathPlan, doc: &PathDoc) -> Vec<String> {
    let mut s = String::new();
    let last = plan.attempts.last().expect("one attempt");
    let _ = writeln!(
        s,
        "trajectory  path ({}), {} waypoints, {:.3} m, time-optimal {:.3} s, grid {} points ({} attempt{})",
        doc.curve,
        doc.points.len(),
        doc.length_m,
        doc.duration_s,
        last.grid_points,
        plan.attempts.len(),
        if plan.attempts.len() == 1 { "" } else { "s" }
    );
    let t = plan.timed.grid_times_s();
    let runs = active_runs(&plan.param.active);
    let shown = 12;
    for &(a, b, act) in runs.iter().take(shown) {
        let _ = writeln!(
            s,
            "  {:>7.3}–{:<7.3} s  {}",
            t[a],
            t[b + 1],
            active_name(&act)
        );
    }
    if runs.len() > shown {
        let _ = writeln!(
            s,
            "  … {} more stretches in report.json (path.active)",
            runs.len() - shown
        );
    }
    if spec.winches.is_some() {
        let _ = writeln!(
            s,
            "  winches   peak speed {:.1}% of its limit (cable {}), peak acceleration {:.1}% (cable {})",
            100.0 * last.winch.speed_ratio,
            last.winch.speed_cable,
            100.0 * last.winch.accel_ratio,
            last.winch.accel_cable
        );
    }
    s.lines().map(String::from).collect()
}
