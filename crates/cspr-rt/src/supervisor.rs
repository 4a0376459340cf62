//! The safety supervisor's checks before the robot moves: the plan must
//! be verified (and re-verifies here against the robot it is run on), stay
//! within every winch's speed, acceleration and tension limits, start from
//! rest where the drives are, and have a verified stop to rest from every
//! part of it. The runtime checks (signals, faults, acknowledgements,
//! deadline misses) live in the loop ([`crate::runner`]).
//!
//! A dynamic trajectory outside the static workspace cannot simply halt:
//! the cables would go slack. So every stop is a Ch. 7 transition to rest,
//! `p(t) = p_i(t) + U(τ) (p_rest − p_i(t))` (Eq. 7.8 with a rest goal),
//! departing from the main trajectory at a grid of departure times
//! `δ_k = k·Δ`, each with the shortest duration that verifies (and fits the
//! winches) and comes to rest at the nearest equilibrium of the plan (its
//! start, the centres of a sequence's items, its end) from which one exists.
//! Inside a Ch. 7 transition between periodic motions there may be no
//! verified stop for some `δ_k`: those grid times are left out, and a stop
//! requested at `t` leaves at the first remaining `δ_k ≥ t`. Until then the
//! robot keeps following the verified main trajectory. The longest such
//! wait is bounded (`max_wait_s`, `cspr run --max-stop-wait-s`): a plan
//! with a longer stretch without a stop is refused before it starts.
//!
//! A plan that does not start (end) at rest gets a verified lead-in
//! (lead-out) transition from (to) rest at its equilibrium centre.

use crate::program::{Program, Stop};
use cspr_core::Pose;
use cspr_core::blend::Blend;
use cspr_core::dynamics::is_statically_feasible;
use cspr_core::feasibility::{Verification, VerifyOptions, verify};
use cspr_core::motion::Motion;
use cspr_core::robot::{MAX_CABLES, Robot};
use cspr_core::trajectory::{Piece, Piecewise, Trajectory, Transition};
use cspr_core::transition_search::{SearchOptions, min_duration, verified_min_duration};
use cspr_core::winch::WinchModel;
use std::sync::Arc;

/// Why the runner refuses to move.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Refusal {
    #[error(
        "the plan was not verified (plan.json `verification.verified` is false): \
         re-plan with `cspr plan` until it is feasible"
    )]
    NotVerified,
    #[error("re-verification of the {what} failed: {detail}")]
    Reverification { what: String, detail: String },
    #[error(
        "cable {cable} at t = {t_s:.3} s of the {what}: {quantity} {value:.4} {unit} exceeds the winch limit \
         {limit:.4} {unit} by {excess:.4} {unit}; slow the plan down (fewer/longer periods, smaller amplitude) \
         or raise the winch's `{field}`"
    )]
    WinchLimit {
        what: String,
        cable: usize,
        t_s: f64,
        quantity: &'static str,
        field: &'static str,
        unit: &'static str,
        value: f64,
        limit: f64,
        excess: f64,
    },
    #[error(
        "cable {cable} at t = {t_s:.3} s of the {what}: length {length_m:.4} m does not fit the winch's \
         32-bit position (check `home_length_m` and the resolution)"
    )]
    OutOfRange {
        what: String,
        cable: usize,
        t_s: f64,
        length_m: f64,
    },
    #[error(
        "the rest pose {position_m:?} is outside the static workspace (holding it needs a slack cable): \
         no stop to rest is possible"
    )]
    RestNotStatic { position_m: [f64; 3] },
    #[error(
        "no verified stop to rest departs between t = {from_s:.3} s and t = {to_s:.3} s of the {what} \
         (tried stop durations up to {max_stop_s:.1} s{detail}): a stop requested just after t = {from_s:.3} s \
         would follow the plan for {wait_s:.3} s before leaving it, more than --max-stop-wait-s {max_wait_s:.3} s; \
         the plan is refused before it starts: raise `--max-stop-wait-s` (the robot keeps moving that long \
         after a stop request), raise `--max-stop-s`, or plan a gentler motion"
    )]
    StopWait {
        what: String,
        /// The last departure with a stop before the gap (or the start).
        from_s: f64,
        /// The next departure with a stop (or the end of the stops).
        to_s: f64,
        wait_s: f64,
        max_wait_s: f64,
        max_stop_s: f64,
        /// Why the last departure in the gap had none (e.g. a winch limit), if known.
        detail: String,
    },
    #[error(
        "the plan does not start at rest and has no equilibrium to start from; plan a trajectory that starts at rest"
    )]
    NoRest,
    #[error(
        "no verified start from rest fits into the plan ({plan_s:.3} s): {detail}; plan more cycles, \
         or plan the motion as a `sequence` from rest (cspr plan then optimises the start's phase and duration)"
    )]
    NoLeadIn { plan_s: f64, detail: String },
    #[error(
        "start pose mismatch: winch {cable} is at {reported_m:.4} m of cable, the plan starts at {expected_m:.4} m \
         ({diff_mm:.1} mm off, tolerance {tolerance_mm:.1} mm); move the robot to the start pose at rest, \
         pass --move-to-start to move there slowly first (a verified static move from the reported pose), \
         or pass --assume-at-start if the drives' positions are not referenced"
    )]
    StartMismatch {
        cable: usize,
        reported_m: f64,
        expected_m: f64,
        diff_mm: f64,
        tolerance_mm: f64,
    },
    #[error(
        "--move-to-start: the pose cannot be found from the reported cable lengths {lengths_m:.4?} m: {detail}; \
         check the drives' referencing (`home_length_m`) or move the robot to the start pose by hand"
    )]
    ForwardKinematics { lengths_m: Vec<f64>, detail: String },
    #[error(
        "--move-to-start: the robot's pose {position_m:.4?} m found from the drives' positions is outside the \
         static workspace (holding it needs a tension below {min_tension_n} N): no static move starts there; \
         move the robot into the workspace by hand"
    )]
    StartNotStatic {
        position_m: [f64; 3],
        min_tension_n: f64,
    },
    #[error(
        "--move-to-start: the straight move from {from_m:.4?} m to the start pose {to_m:.4?} m leaves the static \
         workspace at {at_m:.4?} m (a cable tension would fall below {min_tension_n} N): move the robot closer to \
         the start pose by hand"
    )]
    MoveLeavesStatic {
        from_m: [f64; 3],
        to_m: [f64; 3],
        at_m: [f64; 3],
        min_tension_n: f64,
    },
    #[error(
        "the drives report no position, so the start pose cannot be checked; pass --assume-at-start \
         once the robot is at the plan's start pose at rest"
    )]
    NoStartFeedback,
}

/// How the stop table is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StopOptions {
    /// Spacing Δ of the stop departure grid [s].
    pub grid_s: f64,
    /// Longest stop (and lead-in/lead-out) searched [s].
    pub max_duration_s: f64,
    /// Longest the robot may keep following the main trajectory after a
    /// stop request before a stop departs [s].
    pub max_wait_s: f64,
}

impl Default for StopOptions {
    fn default() -> Self {
        StopOptions {
            grid_s: 0.1,
            max_duration_s: 12.0,
            max_wait_s: 2.0,
        }
    }
}

impl StopOptions {
    /// No stop table (only the main trajectory as run, e.g. for its start pose).
    pub fn none() -> StopOptions {
        StopOptions {
            grid_s: f64::INFINITY,
            max_wait_s: f64::INFINITY,
            ..StopOptions::default()
        }
    }
}

/// Pre-run settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrepareOptions {
    pub verify: VerifyOptions,
    pub stops: StopOptions,
    pub blend: Blend,
}

impl PrepareOptions {
    pub fn new(verify: VerifyOptions) -> PrepareOptions {
        PrepareOptions {
            verify,
            stops: StopOptions::default(),
            blend: Blend::Quintic,
        }
    }

    fn search(&self) -> SearchOptions {
        SearchOptions {
            verify: self.verify,
            screen_rate_hz: 200.0,
            screen_min_samples: 64,
            min_duration_s: 0.2,
            max_duration_s: self.stops.max_duration_s,
            duration_grid: 16,
            tolerance: 1e-2,
            sweep_tolerance: 1e-2,
            departure_phases: 1,
            arrival_phases: 1,
        }
    }
}

/// Check a trajectory against the winches: speed, acceleration and
/// tension limits and the 32-bit position range, at every sample of the
/// verification (which it also runs and returns).
pub fn verify_with_winches(
    robot: &Robot,
    winches: &[WinchModel],
    traj: &dyn Trajectory,
    opts: &VerifyOptions,
    what: &str,
) -> Result<Verification, Refusal> {
    // The worst excess of each kind: (excess, cable, t, value, limit).
    type Excess = (f64, usize, f64, f64, f64);
    let mut worst: [Option<Excess>; 3] = [None; 3];
    let mut range: Option<(usize, f64, f64)> = None;
    let mut note = |k: usize, j: usize, t: f64, v: f64, lim: f64| {
        let e = v - lim;
        if e > 0.0 && worst[k].is_none_or(|w| e > w.0) {
            worst[k] = Some((e, j + 1, t, v, lim));
        }
    };
    let v = verify(robot, traj, opts, |s| {
        for (j, w) in winches.iter().enumerate() {
            note(0, j, s.t_s, s.kin.rate_mps[j].abs(), w.max_speed_mps);
            note(1, j, s.t_s, s.kin.accel_mps2[j].abs(), w.max_accel_mps2);
            if let Some(f) = &s.tensions {
                note(2, j, s.t_s, f.tension_n[j], w.max_tension_n);
            }
            if range.is_none() && w.counts(s.kin.length_m[j]).is_err() {
                range = Some((j + 1, s.t_s, s.kin.length_m[j]));
            }
        }
    });
    if let Some((cable, t_s, length_m)) = range {
        return Err(Refusal::OutOfRange {
            what: what.into(),
            cable,
            t_s,
            length_m,
        });
    }
    const KINDS: [(&str, &str, &str); 3] = [
        ("cable speed", "max_speed_mps", "m/s"),
        ("cable acceleration", "max_accel_mps2", "m/s²"),
        ("tension", "max_tension_n", "N"),
    ];
    for (k, w) in worst.iter().enumerate() {
        if let Some((excess, cable, t_s, value, limit)) = *w {
            return Err(Refusal::WinchLimit {
                what: what.into(),
                cable,
                t_s,
                quantity: KINDS[k].0,
                field: KINDS[k].1,
                unit: KINDS[k].2,
                value,
                limit,
                excess,
            });
        }
    }
    if !v.feasible {
        let detail = if let Some(s) = v.singular {
            format!("singular pose at t = {:.3} s", s.t_s)
        } else if let Some(a) = v.above_anchor {
            format!(
                "cable {} reaches its anchor's height at t = {:.3} s",
                a.cable, a.t_s
            )
        } else if !cspr_core::robot::within_lower(v.min_tension.value_n, v.min_tension_limit_n) {
            format!(
                "cable {} tension {:.4} N at t = {:.3} s is below the minimum {:.4} N",
                v.min_tension.cable,
                v.min_tension.value_n,
                v.min_tension.t_s,
                v.min_tension_limit_n
            )
        } else if let Some(o) = v.over_limit {
            format!(
                "cable {} tension {:.4} N at t = {:.3} s is above its maximum {:.4} N",
                o.tension.cable, o.tension.value_n, o.tension.t_s, o.limit_n
            )
        } else {
            format!(
                "cable {} tension {:.4} N at t = {:.3} s is above the robot's maximum {:.4} N",
                v.max_tension.cable,
                v.max_tension.value_n,
                v.max_tension.t_s,
                v.max_tension_limit_n
            )
        };
        return Err(Refusal::Reverification {
            what: what.into(),
            detail,
        });
    }
    Ok(v)
}

/// Whether a motion is at rest (velocities and accelerations ≈ 0).
pub fn is_at_rest(m: &Motion) -> bool {
    let tol = 1e-9;
    m.velocity_mps.norm() < tol
        && m.acceleration_mps2.norm() < tol
        && m.angular_velocity_rps.norm() < tol
        && m.angular_acceleration_rps2.norm() < tol
}

/// The shortest verified transition of the shape of `template` that also
/// fits the winches (longer durations are tried when a limit is hit).
fn shortest_transition(
    robot: &Robot,
    winches: &[WinchModel],
    template: &Transition,
    opts: &PrepareOptions,
    what: &str,
) -> Result<(Transition, Verification), Refusal> {
    let search = opts.search();
    let mut last = Refusal::Reverification {
        what: what.into(),
        detail: format!(
            "no feasible duration up to {:.1} s",
            opts.stops.max_duration_s
        ),
    };
    let Some(screened) = min_duration(robot, template, &search) else {
        return Err(last);
    };
    let Some((mut tr, _)) = verified_min_duration(robot, template, screened.duration_s, &search)
    else {
        return Err(last);
    };
    // Winch limits: a slower transition lowers rates and accelerations.
    while tr.duration_s <= opts.stops.max_duration_s {
        match verify_with_winches(robot, winches, &tr, &opts.verify, what) {
            Ok(v) => return Ok((tr, v)),
            Err(e) => last = e,
        }
        tr = tr.with_duration(tr.duration_s * 1.25);
    }
    Err(last)
}

/// Build the program for `plan` on `robot` with `winches`, and check all of
/// it (main trajectory and every stop). `rests` are the plan's equilibria
/// (e.g. its centre; the first is where a plan that does not start at rest
/// starts). Each stop comes to rest at the nearest of the start rest and
/// `rests` (statically feasible ones) from which a verified stop exists.
pub fn prepare(
    plan: Arc<dyn Trajectory>,
    rests: &[Pose],
    robot: &Robot,
    winches: &[WinchModel],
    opts: &PrepareOptions,
) -> Result<Program, Refusal> {
    // The plan as verified by `cspr plan`, re-verified here against this
    // robot and its winches.
    verify_with_winches(robot, winches, &*plan, &opts.verify, "plan")?;
    let d = plan.duration_s();
    let start = plan.motion(0.0);
    let end = plan.motion(d);
    let starts_at_rest = is_at_rest(&start);
    let rest = match (starts_at_rest, rests.first()) {
        (true, _) => start.pose,
        (false, Some(r)) => *r,
        (false, None) => return Err(Refusal::NoRest),
    };
    if !is_statically_feasible(robot, &rest, opts.verify.min_tension_n) {
        let p = rest.position_m;
        return Err(Refusal::RestNotStatic {
            position_m: [p.x, p.y, p.z],
        });
    }
    let rest_traj: Arc<dyn Trajectory> = Arc::new(cspr_core::trajectory::Rest {
        pose: rest,
        duration_s: 0.0,
    });

    // Lead-in: from rest into the plan (Eq. 7.8 with a rest source).
    let mut pieces = Vec::new();
    let mut plan_from = 0.0;
    if !starts_at_rest {
        let template = Transition {
            source: rest_traj.clone(),
            goal: plan.clone(),
            depart_s: 0.0,
            goal_start_s: 0.0,
            duration_s: 1.0,
            blend: opts.blend,
        };
        let (tr, _) = shortest_transition(robot, winches, &template, opts, "start from rest")
            .map_err(|e| Refusal::NoLeadIn {
                plan_s: d,
                detail: e.to_string(),
            })?;
        if tr.duration_s >= d {
            return Err(Refusal::NoLeadIn {
                plan_s: d,
                detail: format!("the shortest start from rest takes {:.3} s", tr.duration_s),
            });
        }
        plan_from = tr.duration_s;
        pieces.push(piece("start from rest", Arc::new(tr), 0.0));
    }
    // What the stops leave from: the main trajectory without its lead-out,
    // the plan running on past its end (a stop departing late blends from
    // the plan's own motion, not from the lead-out's).
    let mut source_pieces = pieces.clone();
    source_pieces.push(Piece {
        kind: "plan".into(),
        trajectory: plan.clone(),
        local_start_s: plan_from,
        duration_s: d - plan_from + opts.stops.max_duration_s,
    });
    pieces.push(Piece {
        kind: "plan".into(),
        trajectory: plan.clone(),
        local_start_s: plan_from,
        duration_s: d - plan_from,
    });
    // Lead-out: from the plan's end to rest.
    if !is_at_rest(&end) {
        let template = Transition::to_rest(plan.clone(), d, rest, 1.0, opts.blend);
        let (tr, _) = shortest_transition(robot, winches, &template, opts, "return to rest")?;
        pieces.push(piece("return to rest", Arc::new(tr), 0.0));
    }
    let main: Arc<dyn Trajectory> = match Piecewise::new(pieces) {
        Some(p) if p.pieces().len() > 1 => Arc::new(p),
        _ => plan.clone(),
    };
    verify_with_winches(robot, winches, &*main, &opts.verify, "plan as run")?;
    let source: Arc<dyn Trajectory> = match Piecewise::new(source_pieces) {
        Some(p) if p.pieces().len() > 1 => Arc::new(p),
        _ => plan.clone(),
    };

    // Stops: one per departure time on the grid, up to where the main
    // trajectory itself comes to rest: the plan's end (after it the
    // lead-out is the way to rest), or the start of the plan's last piece
    // when that is a transition ending at rest (a sequence's arrival at its
    // end pose, Sec. 7.4.2): a stop requested later finishes the plan.
    let stops_end_s = match plan.segments().last() {
        Some(s) if is_at_rest(&end) && s.kind == "transition" => s.start_s.max(plan_from),
        _ => d,
    };
    let mut candidates = vec![rest];
    for r in rests {
        let new = candidates
            .iter()
            .all(|c| (c.position_m - r.position_m).norm() > 1e-9 || c.orientation != r.orientation);
        if new && is_statically_feasible(robot, r, opts.verify.min_tension_n) {
            candidates.push(*r);
        }
    }
    let (stops, detail) = stop_grid(
        robot,
        winches,
        &source,
        &candidates,
        false,
        0.0,
        stops_end_s,
        opts,
    );
    let program = Program {
        robot: robot.clone(),
        winches: winches.to_vec(),
        main,
        stops,
        stops_end_s,
        rest,
    };
    check_stop_wait(&program, opts, "plan", &detail)?;
    Ok(program)
}

/// The verified stops departing from `source` at the grid times
/// `from_s + k·Δ < to_s`, each to the nearest of `candidates` (with
/// `here_too`, also the departure pose when it is statically feasible)
/// from which one verifies (a departure at rest halts there). Grid times without a
/// verified stop are left out; the second value says why the last of them
/// had none (a winch limit or range, if that was the reason).
#[allow(clippy::too_many_arguments)]
pub(crate) fn stop_grid(
    robot: &Robot,
    winches: &[WinchModel],
    source: &Arc<dyn Trajectory>,
    candidates: &[Pose],
    here_too: bool,
    from_s: f64,
    to_s: f64,
    opts: &PrepareOptions,
) -> (Vec<Stop>, String) {
    let mut stops = Vec::new();
    let mut detail = String::new();
    let count = ((to_s - from_s) / opts.stops.grid_s).ceil() as usize;
    for k in 0..count {
        let depart_s = from_s + k as f64 * opts.stops.grid_s;
        let here = source.motion(depart_s);
        if is_at_rest(&here) && is_statically_feasible(robot, &here.pose, opts.verify.min_tension_n)
        {
            // At rest (before the first tick): halting is the stop.
            stops.push(Stop {
                depart_s,
                duration_s: 0.0,
                rest: here.pose,
                trajectory: Arc::new(cspr_core::trajectory::Rest {
                    pose: here.pose,
                    duration_s: 0.0,
                }),
            });
            continue;
        }
        let p = here.pose.position_m;
        let mut by_distance = candidates.to_vec();
        if here_too && is_statically_feasible(robot, &here.pose, opts.verify.min_tension_n) {
            by_distance.push(here.pose);
        }
        by_distance.sort_by(|a, b| {
            (a.position_m - p)
                .norm()
                .total_cmp(&(b.position_m - p).norm())
        });
        let what = format!("stop departing at t = {depart_s:.3} s");
        let mut found = None;
        for r in by_distance {
            let template = Transition::to_rest(source.clone(), depart_s, r, 1.0, opts.blend);
            match shortest_transition(robot, winches, &template, opts, &what) {
                Ok((tr, _)) => {
                    found = Some((tr, r));
                    break;
                }
                Err(e @ (Refusal::WinchLimit { .. } | Refusal::OutOfRange { .. })) => {
                    detail = format!("; at t = {depart_s:.3} s: {e}");
                }
                Err(_) => {}
            }
        }
        if let Some((tr, r)) = found {
            stops.push(Stop {
                depart_s,
                duration_s: tr.duration_s,
                rest: r,
                trajectory: Arc::new(tr),
            });
        }
    }
    (stops, detail)
}

/// Refuse a program in which a stop request may have to wait longer than
/// `opts.stops.max_wait_s` for a stop to depart.
pub(crate) fn check_stop_wait(
    program: &Program,
    opts: &PrepareOptions,
    what: &str,
    detail: &str,
) -> Result<(), Refusal> {
    let w = program.longest_stop_wait();
    if w.wait_s > opts.stops.max_wait_s * (1.0 + 1e-9) {
        return Err(Refusal::StopWait {
            what: what.into(),
            from_s: w.after_s,
            to_s: w.after_s + w.wait_s,
            wait_s: w.wait_s,
            max_wait_s: opts.stops.max_wait_s,
            max_stop_s: opts.stops.max_duration_s,
            detail: detail.into(),
        });
    }
    Ok(())
}

fn piece(kind: &str, trajectory: Arc<Transition>, local_start_s: f64) -> Piece {
    let duration_s = trajectory.duration_s;
    Piece {
        kind: kind.into(),
        trajectory,
        local_start_s,
        duration_s,
    }
}

/// Compare the drives' reported positions with the program's start.
pub fn check_start(
    program: &Program,
    reported: Option<&[i32; MAX_CABLES]>,
    assume_at_start: bool,
    tolerance_m: f64,
) -> Result<(), Refusal> {
    if assume_at_start {
        return Ok(());
    }
    let Some(reported) = reported else {
        return Err(Refusal::NoStartFeedback);
    };
    let kin = cspr_core::kinematics::cable_kinematics(&program.robot, &program.main.motion(0.0));
    for (j, w) in program.winches.iter().enumerate() {
        let reported_m = w.length_m(reported[j]);
        let diff = (reported_m - kin.length_m[j]).abs();
        if diff > tolerance_m + w.quantisation_m() {
            return Err(Refusal::StartMismatch {
                cable: j + 1,
                reported_m,
                expected_m: kin.length_m[j],
                diff_mm: diff * 1e3,
                tolerance_mm: tolerance_m * 1e3,
            });
        }
    }
    Ok(())
}
