//! Stops of a `path` plan that brake along the path (issue 9; beyond the
//! thesis, docs/path.md).
//!
//! A time-optimal path ([`cspr_core::topp`]) leaves no margin for a Ch. 7
//! blend away from it (Eq. 7.8): the platform is at a limit almost
//! everywhere, and outside the static workspace it is held up only by its
//! speed. A stop from it instead keeps to the same geometric path and
//! brakes: from the departure's path state `(s₀, ṡ₀)` the time-optimal
//! timing to rest at the first statically feasible point `s*` ahead that
//! can be reached at rest within the same limits ([`topp::brake`]: forward
//! reachable sets, then TOPP-RA's backward and forward passes on the
//! stretch `[s₀, s*]`). The path's end is always such a point (the plan
//! itself comes to rest there), and so is any point where the plan stops.
//!
//! The stop starts in the plan's state exactly: up to the plan's next grid
//! point it *is* the plan's own step (same `s`, `ṡ`, `s̈`), so position,
//! velocity and acceleration are continuous at the departure. From there
//! on `s̈` is constant on each step and jumps at grid points, as in the
//! plan's own bang–bang profile: the stop's position and velocity are
//! continuous, its acceleration piecewise constant. The limits are those
//! the runner checks (the verification's minimum tension, each cable's and
//! winch's maximum, each winch's speed and acceleration), and each stop is
//! then verified in full like every other ([`verify_with_winches`]). The
//! limits hold at the grid points; between them a tension may dip by
//! `O(Δ²)`: a stop whose verification fails is re-planned on a grid twice
//! as fine with the limits tightened by what was found, up to
//! [`ATTEMPTS`] times, and otherwise left to the blend search.

use crate::program::Stop;
use crate::supervisor::{PrepareOptions, Refusal, verify_with_winches};
use cspr_core::feasibility;
use cspr_core::robot::{MAX_CABLES, Robot};
use cspr_core::topp::{self, Limits};
use cspr_core::trajectory::{TimedPath, Trajectory};
use cspr_core::winch::WinchModel;
use std::sync::Arc;

/// Braking plans tried per departure (each on a grid twice as fine as the
/// one before, with tightened limits).
pub const ATTEMPTS: usize = 3;

/// The limits a stop must keep to on `robot` with `winches`: the
/// verification's minimum tension, each cable's maximum (the robot's and
/// its winch's), each winch's speed and acceleration.
pub fn runner_limits(robot: &Robot, winches: &[WinchModel], min_tension_n: f64) -> Limits {
    let mut l = Limits::tensions(min_tension_n, robot.max_tension_n);
    for j in 0..robot.cables.len().min(MAX_CABLES) {
        l.max_tension_n[j] = robot.tension_limit_n(j);
        if let Some(w) = winches.get(j) {
            l.max_tension_n[j] = l.max_tension_n[j].min(w.max_tension_n);
            l.max_speed_mps[j] = w.max_speed_mps;
            l.max_accel_mps2[j] = w.max_accel_mps2;
        }
    }
    l
}

/// The braking timing of `plan` departing at its time `plan_s`, on the
/// plan's grid subdivided `refine` times, as a trajectory of its own (time
/// 0 at the departure).
pub fn braking_path(
    robot: &Robot,
    plan: &TimedPath,
    plan_s: f64,
    limits: &Limits,
    refine: usize,
) -> Result<TimedPath, String> {
    let grid = plan.grid_m();
    let (times, xs) = (plan.grid_times_s(), plan.speed_squared());
    let t = plan_s.clamp(0.0, plan.duration_s());
    // The plan's step the departure is on, and the state there.
    let step = times
        .partition_point(|&ti| ti <= t)
        .saturating_sub(1)
        .min(grid.len() - 2);
    let (s0, ds0, _) = plan.timing(t);
    let x0 = ds0 * ds0;
    let next = step + 1;
    // The braking grid: the plan's from its next grid point on, each step
    // cut into `refine`.
    let refine = refine.max(1);
    let mut ahead = Vec::with_capacity((grid.len() - next) * refine);
    ahead.push(grid[next]);
    for w in grid[next..].windows(2) {
        for k in 1..=refine {
            ahead.push(w[0] + (w[1] - w[0]) * k as f64 / refine as f64);
        }
    }
    // Departing (within rounding) on the grid point itself: brake from
    // there; else follow the plan's own step to it first.
    let on_point = grid[next] - s0 <= 1e-12 * (1.0 + plan.path().length());
    let x_next = if on_point { x0 } else { xs[next] };
    let braking = topp::brake(robot, plan.path(), limits, &ahead, x_next)
        .map_err(|e| format!("braking along the path: {e}"))?;
    let (mut s_m, mut x) = if on_point {
        (Vec::new(), Vec::new())
    } else {
        (vec![s0], vec![x0])
    };
    s_m.extend_from_slice(&braking.s_m);
    x.extend_from_slice(&braking.x);
    if s_m.len() < 2 {
        // At rest on a feasible grid point (the runner halts there).
        return Err("already at rest on the path".into());
    }
    TimedPath::from_state(plan.path().clone(), s_m, x)
        .map_err(|e| format!("braking along the path: {e}"))
}

/// The verified stop departing at `depart_s` (main-trajectory time) from
/// the path plan `plan` at its own time `plan_s`, braking along the path
/// (see the module docs), or why there is none.
pub fn braking_stop(
    robot: &Robot,
    winches: &[WinchModel],
    plan: &TimedPath,
    depart_s: f64,
    plan_s: f64,
    opts: &PrepareOptions,
    what: &str,
) -> Result<Stop, Refusal> {
    let limits = runner_limits(robot, winches, opts.verify.min_tension_n);
    let window = limits.max_tension_n[..robot.cables.len()]
        .iter()
        .fold(f64::INFINITY, |a, &b| a.min(b))
        - opts.verify.min_tension_n;
    let (mut tension_margin, mut winch_margin) = (0.0f64, 0.0f64);
    let mut last = String::new();
    for attempt in 0..ATTEMPTS {
        let planned = limits.tightened(tension_margin, winch_margin);
        let stop = match braking_path(robot, plan, plan_s, &planned, 1 << attempt) {
            Ok(s) => s,
            Err(e) => {
                last = e;
                break;
            }
        };
        if stop.duration_s() > opts.stops.max_duration_s {
            last = format!(
                "braking along the path takes {:.3} s, more than --max-stop-s {:.1} s",
                stop.duration_s(),
                opts.stops.max_duration_s
            );
            break;
        }
        match verify_with_winches(robot, winches, &stop, &opts.verify, what) {
            Ok(_) => {
                let (s_end, _, _) = stop.timing(stop.duration_s());
                return Ok(Stop {
                    depart_s,
                    duration_s: stop.duration_s(),
                    rest: plan.path().point(s_end).pose,
                    trajectory: Arc::new(stop),
                });
            }
            Err(Refusal::WinchLimit { excess, limit, .. }) => {
                winch_margin = (winch_margin + 1.5 * excess / limit).min(0.5);
                last = format!("winch limit passed by {excess:.3e}");
            }
            Err(e) => {
                // A dip between grid points: by how much, from the
                // verification's samples (the refined minimum is lower).
                let screened = feasibility::screen(robot, &stop, &opts.verify);
                let dip = (opts.verify.min_tension_n - screened.min_tension_n).max(0.0);
                let step = (1.5 * dip).max(1e-3 * window.min(1.0));
                tension_margin = (tension_margin + step).min(0.25 * window);
                last = e.to_string();
            }
        }
    }
    Err(Refusal::Reverification {
        what: what.into(),
        detail: last,
    })
}
