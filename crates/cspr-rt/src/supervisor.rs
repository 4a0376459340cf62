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
//! (lead-out) transition from (to) rest at its equilibrium centre
//! ([`rest_to_rest`]). The lead-in comes *before* plan time 0 and arrives
//! exactly at the plan's initial state: Eq. 7.8 with a rest source and the
//! plan shifted to negative time, `p(t) = p_s + U(t/T) (p_plan(t − T) − p_s)`
//! for `t ∈ [0, T]` ([`Transition::from_rest`]; periodic motions are
//! defined for every `t`). For a natural motion this ramps its amplitude
//! from 0 to 1 with `U`, so every intermediate motion is near the feasible
//! natural family. The lead-out `p(t) = p_plan(d + t) + U(t/T) (p_s −
//! p_plan(d + t))` leaves from the plan's final state. Between them the
//! plan plays unchanged, so the commanded lengths are the plan's.
//!
//! A plan with a lead-out has, in it, a verified way from its motion to
//! rest: a stop first tries to join it (Eq. 7.8 from the departure to the
//! lead-out at the time where the lead-out is in the closest state, then
//! the rest of the lead-out, [`StopSearch::join`]). For a periodic plan that is a
//! short blend at the same phase and about the same amplitude, from the
//! plan and from anywhere on its lead-in, so the stop table verifies a
//! fraction of a period per departure where a stop straight to rest takes
//! as long as the lead-out (tens of seconds for slow planar lead-ins).
//! Where no join verifies, the stop goes straight to rest as above, where
//! the stretch without a stop would otherwise be longer than half the
//! allowed wait (at most 1 s; [`StopSearch::grid`]). The
//! lead-out's states on the join's scan grid are evaluated once for all
//! departures ([`JoinWay`]). On the lead-in every departure is a join of its
//! own (a slow planar lead-in is 20–50 s, hundreds of grid times): the first
//! pass tries every fifth of them only (with the defaults every 0.5 s, a
//! quarter of the allowed wait, [`StopOptions::lead_in_stride`]) and the others only where
//! that leaves a stretch without a stop longer than the filling threshold;
//! a stop request on the lead-in waits for the next of them on the verified
//! lead-in.
//!
//! A plan that repeats (the periodic families, [`Trajectory::repeat_period_s`])
//! leaves, one period later, from the same states: the stops of its first
//! period are searched and verified, and each departs again one, two, …
//! periods later as the same verified trajectory wherever the main
//! trajectory is checked to be in the same state ([`StopSearch::repeating_grid`]).
//! A 100-cycle plan prepares about as fast as a 1-cycle one.
//!
//! Preparation uses every core (rayon): the plan's re-verification, the
//! lead-in and the lead-out run side by side, then the stop departures in
//! parallel. Each transition's duration is screened (uniform samples,
//! bisection), then fully verified once with the winch limits and
//! lengthened by 5 % steps until it verifies: within a few percent of the
//! shortest, one full verification in the common case.

use crate::program::{Program, Stop};
use cspr_core::Pose;
use cspr_core::blend::Blend;
use cspr_core::dynamics::is_statically_feasible;
use cspr_core::feasibility::{self, Verification, VerifyOptions, verify_dynamics};
use cspr_core::motion::Motion;
use cspr_core::robot::{MAX_CABLES, Robot};
use cspr_core::trajectory::{Piece, Piecewise, Trajectory, Transition};
use cspr_core::transition_search::{self, SearchOptions, min_duration_of};
use cspr_core::winch::WinchModel;
use nalgebra::Vector3;
use rayon::prelude::*;
use std::sync::Arc;

/// Lead-in durations are whole multiples of this [s], so that plan time 0
/// falls on a tick at every loop rate that is a multiple of 100 Hz: the
/// ticks then meet the plan's `trajectory.csv` samples (at a multiple of
/// 100 Hz too) at the plan's own times, and command its lengths.
pub const LEAD_IN_GRID_S: f64 = 0.01;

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
        "no verified lead-in from rest into the plan (searched up to {max_lead_s:.1} s): {detail}; \
         raise --max-lead-s, or plan the motion as a `sequence` from rest (cspr plan then optimises the \
         start's phase and duration)"
    )]
    NoLeadIn { max_lead_s: f64, detail: String },
    #[error(
        "no verified lead-out from the plan's end to rest (searched up to {max_lead_s:.1} s): {detail}; \
         raise --max-lead-s, or plan the motion as a `sequence` that ends at rest"
    )]
    NoLeadOut { max_lead_s: f64, detail: String },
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
    /// Longest stop searched [s].
    pub max_duration_s: f64,
    /// Longest lead-in from rest and lead-out to rest searched [s].
    pub max_lead_s: f64,
    /// Longest the robot may keep following the main trajectory after a
    /// stop request before a stop departs [s].
    pub max_wait_s: f64,
}

impl Default for StopOptions {
    fn default() -> Self {
        StopOptions {
            grid_s: 0.1,
            max_duration_s: 12.0,
            max_lead_s: 60.0,
            max_wait_s: 2.0,
        }
    }
}

impl StopOptions {
    /// The longest stretch without a stop that [`StopSearch::grid`] leaves
    /// unfilled [s] ([`JOIN_GAP`] × `max_wait_s`, at most [`JOIN_GAP_MAX_S`]).
    fn longest_gap_s(&self) -> f64 {
        (JOIN_GAP * self.max_wait_s).min(JOIN_GAP_MAX_S)
    }

    /// Every how many grid departures the first pass of [`StopSearch::grid`]
    /// tries on the lead-in: their spacing is at most half the longest
    /// stretch left unfilled (0.5 s with the defaults), so one departure
    /// without a join leaves a stretch that needs no filling. On the lead-in
    /// (the plan's motion ramped up from rest) every departure is a join
    /// blend of its own; a stop request there waits for the next of them on
    /// the verified lead-in (the summary's "longest stop wait" says how long).
    pub fn lead_in_stride(&self) -> usize {
        let spacing_s = 0.5 * self.longest_gap_s();
        ((spacing_s / self.grid_s + 1e-9).floor() as usize).max(1)
    }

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

    fn search(&self, max_duration_s: f64) -> SearchOptions {
        SearchOptions {
            verify: self.verify,
            screen_rate_hz: 200.0,
            screen_min_samples: 64,
            min_duration_s: 0.2,
            max_duration_s,
            duration_grid: 16,
            tolerance: 1e-2,
            sweep_tolerance: 1e-2,
            departure_phases: 1,
            arrival_phases: 1,
            check_monotone: false,
            max_evaluations: transition_search::DEFAULT_MAX_EVALUATIONS,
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
    // The static-workspace classification is for reports, not needed here.
    let v = verify_dynamics(robot, traj, opts, |s| {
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

/// Lengthenings of [`shortest_transition`] (5 % steps reach 3.2 × the screened duration).
const LENGTHENINGS: usize = 24;

/// Full verifications of one stop that may fail for another reason than a
/// winch limit before its search gives up: a dip between the screen's
/// samples is usually passed within a few 5 % lengthenings, and where it is
/// not (a near-singular pose shortly after the departure, which a longer
/// blend barely moves) more would verify long transitions in vain, for
/// every such departure. Lead-ins and lead-outs (one each) use all
/// [`LENGTHENINGS`].
const MAX_FAILED_STOP_VERIFICATIONS: usize = 4;

/// The duration grid of a [`shortest_transition`] and how many of its full
/// verifications may fail (not for a winch limit) before it gives up.
#[derive(Debug, Clone, Copy)]
struct Lengthen {
    grid_s: Option<f64>,
    max_failed: usize,
}

impl Lengthen {
    const LEAD_IN: Lengthen = Lengthen {
        grid_s: Some(LEAD_IN_GRID_S),
        max_failed: LENGTHENINGS,
    };
    const LEAD_OUT: Lengthen = Lengthen {
        grid_s: None,
        max_failed: LENGTHENINGS,
    };
    const STOP: Lengthen = Lengthen {
        grid_s: None,
        max_failed: MAX_FAILED_STOP_VERIFICATIONS,
    };
}

/// The shortest verified transition of the family `transition(T)` that
/// also fits the winches, up to `max_s`: the screened shortest `T`
/// (rounded up to a multiple of `lengthen.grid_s`, if given), screened
/// again at the verification's sample rate and fully verified with the
/// winch limits, lengthened by 5 % (25 % for a winch limit, which a slower
/// transition relieves more) until it verifies (at most [`LENGTHENINGS`]
/// times, and at most `lengthen.max_failed` failed verifications not due to
/// a winch limit).
fn shortest_transition(
    robot: &Robot,
    winches: &[WinchModel],
    transition: &dyn Fn(f64) -> Transition,
    max_s: f64,
    lengthen: Lengthen,
    opts: &PrepareOptions,
    what: &str,
) -> Result<(Transition, Verification), Refusal> {
    let search = opts.search(max_s);
    let mut last = Refusal::Reverification {
        what: what.into(),
        detail: format!("no feasible duration up to {max_s:.1} s"),
    };
    let Some(screened) = min_duration_of(robot, transition, &search) else {
        return Err(last);
    };
    let grid_s = lengthen.grid_s;
    let on_grid = |t: f64| grid_s.map_or(t, |g| (t / g - 1e-9).ceil() * g);
    let mut t = on_grid(screened.duration_s);
    let mut first = true;
    let mut failed = 0;
    for _ in 0..LENGTHENINGS {
        if t > max_s * (1.0 + 1e-9) {
            break;
        }
        let tr = transition(t);
        // After a failure, at the verification's own samples first
        // (coarse to fine, no refinement, exits early): a dip the coarse
        // screen missed costs little.
        let retry = !first;
        first = false;
        let grow = if retry && !feasibility::screen(robot, &tr, &opts.verify).feasible {
            1.05
        } else {
            match verify_with_winches(robot, winches, &tr, &opts.verify, what) {
                Ok(v) => return Ok((tr, v)),
                Err(e @ (Refusal::WinchLimit { .. } | Refusal::OutOfRange { .. })) => {
                    last = e;
                    1.25
                }
                Err(e) => {
                    last = e;
                    failed += 1;
                    if failed == lengthen.max_failed {
                        break;
                    }
                    1.05
                }
            }
        };
        let next = on_grid(t * grow);
        t = if next > t {
            next
        } else {
            t + grid_s.unwrap_or(0.0)
        };
    }
    Err(last)
}

/// The verified way from rest into a plan and back: the lead-in (`None`
/// when the plan starts at rest) ends exactly in the plan's state at its
/// time 0, the lead-out (`None` when it ends at rest) leaves from its state
/// at its end. `cspr run` plays `lead_in`, the plan, `lead_out`; `cspr plan`
/// reports the same as `runnable_from_rest`.
#[derive(Debug, Clone)]
pub struct RestToRest {
    /// Where the lead-in starts and the lead-out ends (the plan's own start
    /// when it starts at rest).
    pub rest: Pose,
    pub lead_in: Option<Transition>,
    pub lead_out: Option<Transition>,
}

impl RestToRest {
    /// Duration of the lead-in [s] (0 without one).
    pub fn lead_in_s(&self) -> f64 {
        self.lead_in.as_ref().map_or(0.0, |t| t.duration_s)
    }

    /// Duration of the lead-out [s] (0 without one).
    pub fn lead_out_s(&self) -> f64 {
        self.lead_out.as_ref().map_or(0.0, |t| t.duration_s)
    }
}

/// Where a plan starts and ends at rest: its start when it starts at rest,
/// else its first equilibrium (`rests`, e.g. a periodic motion's centre `p_s`),
/// which must be statically feasible.
fn rest_of(
    plan: &dyn Trajectory,
    rests: &[Pose],
    robot: &Robot,
    opts: &PrepareOptions,
) -> Result<Pose, Refusal> {
    let start = plan.motion(0.0);
    let rest = match (is_at_rest(&start), rests.first()) {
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
    Ok(rest)
}

/// The shortest verified lead-in and lead-out of `plan` (see
/// [`RestToRest`]), searched up to `opts.stops.max_lead_s` each, side by
/// side. The lead-in's duration is a multiple of [`LEAD_IN_GRID_S`].
pub fn rest_to_rest(
    plan: &Arc<dyn Trajectory>,
    rests: &[Pose],
    robot: &Robot,
    winches: &[WinchModel],
    opts: &PrepareOptions,
) -> Result<RestToRest, Refusal> {
    let rest = rest_of(&**plan, rests, robot, opts)?;
    let d = plan.duration_s();
    let max_s = opts.stops.max_lead_s;
    let lead_in = || -> Result<Option<Transition>, Refusal> {
        if is_at_rest(&plan.motion(0.0)) {
            return Ok(None);
        }
        let family = |t: f64| Transition::from_rest(rest, plan.clone(), 0.0, t, opts.blend);
        shortest_transition(
            robot,
            winches,
            &family,
            max_s,
            Lengthen::LEAD_IN,
            opts,
            "lead-in from rest",
        )
        .map(|(tr, _)| Some(tr))
        .map_err(|e| Refusal::NoLeadIn {
            max_lead_s: max_s,
            detail: e.to_string(),
        })
    };
    let lead_out = || -> Result<Option<Transition>, Refusal> {
        if is_at_rest(&plan.motion(d)) {
            return Ok(None);
        }
        let family = |t: f64| Transition::to_rest(plan.clone(), d, rest, t, opts.blend);
        shortest_transition(
            robot,
            winches,
            &family,
            max_s,
            Lengthen::LEAD_OUT,
            opts,
            "lead-out to rest",
        )
        .map(|(tr, _)| Some(tr))
        .map_err(|e| Refusal::NoLeadOut {
            max_lead_s: max_s,
            detail: e.to_string(),
        })
    };
    let (lead_in, lead_out) = rayon::join(lead_in, lead_out);
    Ok(RestToRest {
        rest,
        lead_in: lead_in?,
        lead_out: lead_out?,
    })
}

/// Build the program for `plan` on `robot` with `winches`, and check all of
/// it (main trajectory and every stop). `rests` are the plan's equilibria
/// (e.g. its centre; the first is where a plan that does not start at rest
/// starts). The main trajectory is the lead-in, the plan, the lead-out
/// ([`rest_to_rest`]). Each stop comes to rest at the nearest of the start
/// rest and `rests` (statically feasible ones) from which a verified stop
/// exists.
pub fn prepare(
    plan: Arc<dyn Trajectory>,
    rests: &[Pose],
    robot: &Robot,
    winches: &[WinchModel],
    opts: &PrepareOptions,
) -> Result<Program, Refusal> {
    // The plan as verified by `cspr plan`, re-verified here against this
    // robot and its winches, beside the search for its lead-in and lead-out.
    let (verified, ends) = rayon::join(
        || verify_with_winches(robot, winches, &*plan, &opts.verify, "plan"),
        || rest_to_rest(&plan, rests, robot, winches, opts),
    );
    verified?;
    let ends = ends?;
    let rest = ends.rest;
    // A stop from the plan needs about as long as its lead-out (itself a
    // stop from the plan's end) or, by time reversal, its lead-in (the
    // tensions of a motion played backwards are the same): the stops are
    // searched up to 1.25 × the longer of them when that exceeds
    // --max-stop-s.
    let mut opts = *opts;
    opts.stops.max_duration_s = opts
        .stops
        .max_duration_s
        .max(1.25 * ends.lead_in_s().max(ends.lead_out_s()));
    let opts = &opts;
    let d = plan.duration_s();
    let end = plan.motion(d);

    // Lead-in, plan, lead-out: each verified (the joins are continuous up
    // to acceleration, so the whole is too).
    let mut pieces = Vec::new();
    if let Some(tr) = &ends.lead_in {
        pieces.push(piece("lead-in from rest", Arc::new(tr.clone()), 0.0));
    }
    let plan_start_s = ends.lead_in_s();
    // What the stops leave from: the main trajectory without its lead-out,
    // the plan running on past its end (a stop departing late blends from
    // the plan's own motion, not from the lead-out's).
    let mut source_pieces = pieces.clone();
    source_pieces.push(Piece {
        kind: "plan".into(),
        trajectory: plan.clone(),
        local_start_s: 0.0,
        duration_s: d + opts.stops.max_duration_s,
    });
    pieces.push(Piece {
        kind: "plan".into(),
        trajectory: plan.clone(),
        local_start_s: 0.0,
        duration_s: d,
    });
    if let Some(tr) = &ends.lead_out {
        pieces.push(piece("lead-out to rest", Arc::new(tr.clone()), 0.0));
    }
    let main: Arc<dyn Trajectory> = match Piecewise::new(pieces) {
        Some(p) if p.pieces().len() > 1 => Arc::new(p),
        _ => plan.clone(),
    };
    let source: Arc<dyn Trajectory> = match Piecewise::new(source_pieces) {
        Some(p) if p.pieces().len() > 1 => Arc::new(p),
        _ => plan.clone(),
    };

    // Stops: one per departure time on the grid, up to where the main
    // trajectory itself comes to rest: the plan's end (after it the
    // lead-out is the way to rest), or the start of the plan's last piece
    // when that is a transition ending at rest (a sequence's arrival at its
    // end pose, Sec. 7.4.2): a stop requested later finishes the plan.
    let stops_end_s = plan_start_s
        + match plan.segments().last() {
            Some(s) if is_at_rest(&end) && s.kind == "transition" => s.start_s,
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
    // The lead-out is a verified way from the plan's motion to rest: a stop
    // joins it where it is in the state of the departure ([`StopSearch::join`]).
    let lead_out = ends
        .lead_out
        .as_ref()
        .map(|tr| JoinWay::new(Arc::new(tr.clone()), robot));
    let search = StopSearch {
        robot,
        winches,
        source: &source,
        candidates: &candidates,
        here_too: false,
        join: lead_out.as_ref(),
        lead_in_end_s: plan_start_s,
        opts,
    };
    let (stops, detail) = match plan.repeat_period_s() {
        Some(period_s) if plan_start_s + period_s < stops_end_s => {
            search.repeating_grid((plan_start_s, period_s), stops_end_s)
        }
        _ => search.grid(0.0, stops_end_s, None),
    };
    let program = Program {
        robot: robot.clone(),
        winches: winches.to_vec(),
        main,
        stops,
        stops_end_s,
        rest,
        plan_start_s,
        plan_end_s: plan_start_s + d,
    };
    check_stop_wait(&program, opts, "plan", &detail)?;
    Ok(program)
}

/// What every stop of one stop table shares: the robot and its winches,
/// the trajectory the stops leave from, where they may go, and the
/// settings. The stop-table functions are its methods ([`StopSearch::grid`]).
pub(crate) struct StopSearch<'a> {
    pub robot: &'a Robot,
    pub winches: &'a [WinchModel],
    /// What the stops depart from (the main trajectory without its lead-out).
    pub source: &'a Arc<dyn Trajectory>,
    /// Equilibria to come to rest at (the nearest first).
    pub candidates: &'a [Pose],
    /// Also the departure pose when it is statically feasible.
    pub here_too: bool,
    /// A verified trajectory that ends at rest (the lead-out), which a stop
    /// may join ([`StopSearch::join`]) before the search for a stop to `candidates`.
    pub join: Option<&'a JoinWay>,
    /// The end of the lead-in from rest [s] (0 without one): before it the
    /// first pass of [`StopSearch::grid`] tries every
    /// [`StopOptions::lead_in_stride`]-th departure only.
    pub lead_in_end_s: f64,
    pub opts: &'a PrepareOptions,
}

/// A verified way to rest that stops may join ([`StopSearch::join`]), with its
/// states on the scan grid of [`JoinWay::closest_states`], evaluated once
/// for all the departures of a stop table.
pub(crate) struct JoinWay {
    way: Arc<dyn Trajectory>,
    /// `way.motion(i·JOIN_SCAN_S)`, `i = 0, …, ⌊duration / JOIN_SCAN_S⌋`.
    states: Vec<Motion>,
    /// The platform's size (its farthest attachment from the reference
    /// point) [m], the length scale of orientation differences.
    radius_m: f64,
}

/// A stretch of departures without a halting or joining stop is filled by
/// stops straight to rest when it is longer than this fraction of the
/// longest allowed wait for a stop, or than [`JOIN_GAP_MAX_S`] ([`StopSearch::grid`]):
/// a stop request there waits at most this long for the next join (with the
/// default 2 s wait: 1 s).
const JOIN_GAP: f64 = 0.5;
/// See [`JOIN_GAP`] [s].
const JOIN_GAP_MAX_S: f64 = 1.0;

impl StopSearch<'_> {
    /// The verified stops departing from `source` at the grid times
    /// `from_s + k·Δ < to_s`, in passes over every core: first the cheap
    /// ones, halting at rest, braking along a path or joining `join`
    /// ([`StopSearch::halt_or_join`]) — on the lead-in at every
    /// [`StopOptions::lead_in_stride`]-th departure, the others only inside a
    /// stretch without stops longer than [`JOIN_GAP`] × the longest allowed
    /// wait (`--max-stop-wait-s`, at most [`JOIN_GAP_MAX_S`]); then, for the
    /// departures still without one inside such a stretch, a stop straight
    /// to the nearest of `candidates` from which one verifies
    /// ([`StopSearch::to_rest`]: tens of seconds of verification each, where
    /// a join verifies a short blend). With `wraps = Some((start_s, T))` the
    /// grid's stops from `start_s` on depart again one, two, … periods `T`
    /// later ([`StopSearch::repeating_grid`]): a stretch running past `to_s`
    /// continues to the first stop at or after `start_s`, one period later,
    /// and one before that stop starts at the last stop, one period earlier.
    /// Grid times without a verified stop are left out; the second value says
    /// why the last of them had none (a winch limit or range, if that was the
    /// reason).
    pub(crate) fn grid(
        &self,
        from_s: f64,
        to_s: f64,
        wraps: Option<(f64, f64)>,
    ) -> (Vec<Stop>, String) {
        let count = ((to_s - from_s) / self.opts.stops.grid_s).ceil() as usize;
        let at = |k: usize| from_s + k as f64 * self.opts.stops.grid_s;
        let stride = self.opts.stops.lead_in_stride();
        let first_pass = |k: usize| at(k) >= self.lead_in_end_s || k.is_multiple_of(stride);
        let cheap_at = |ks: Vec<usize>| -> Vec<(usize, Option<Stop>)> {
            ks.into_par_iter()
                .map(|k| (k, self.halt_or_join(at(k))))
                .collect()
        };
        let mut cheap: Vec<Option<Stop>> = vec![None; count];
        for (k, stop) in cheap_at((0..count).filter(|&k| first_pass(k)).collect()) {
            cheap[k] = stop;
        }
        let gap = |cheap: &[Option<Stop>]| {
            let grid = (from_s, self.opts.stops.grid_s);
            in_long_stretch(cheap, grid, to_s, wraps, self.opts.stops.longest_gap_s())
        };
        let skipped: Vec<usize> = gap(&cheap)
            .into_iter()
            .filter(|&k| !first_pass(k))
            .collect();
        for (k, stop) in cheap_at(skipped) {
            cheap[k] = stop;
        }
        let searched: Vec<(Option<Stop>, String)> = gap(&cheap)
            .into_par_iter()
            .map(|k| self.to_rest(at(k)))
            .collect();
        let mut detail = String::new();
        let mut stops: Vec<Stop> = cheap.into_iter().flatten().collect();
        for (stop, why) in searched {
            if !why.is_empty() {
                detail = why;
            }
            stops.extend(stop);
        }
        stops.sort_by(|a, b| a.depart_s.total_cmp(&b.depart_s));
        (stops, detail)
    }

    /// [`StopSearch::grid`] from 0 to `to_s` for a source that repeats with
    /// the period `T` from `start_s` on (`repeats = (start_s, T)`, a periodic
    /// plan after its lead-in): the stops departing before `start_s + T` (the
    /// lead-in and the plan's first period) are searched and verified, with
    /// the stretches without stops judged across the period's end as the
    /// repeats will play them; each of them departing in the first period,
    /// at `δ`, departs again at every `δ + kT < to_s` as the same verified
    /// trajectory (it runs on its own local time), where the source is
    /// checked to be in the same state as at `δ` ([`same_state`]: position,
    /// velocity, acceleration, orientation and its rates). A departure where
    /// it is not gets its own search. The stop table then verifies one period
    /// of the plan instead of all of it; the departures stay at most Δ apart
    /// (`δ + kT` fills each period as the first period's grid fills it).
    pub(crate) fn repeating_grid(
        &self,
        (start_s, period_s): (f64, f64),
        to_s: f64,
    ) -> (Vec<Stop>, String) {
        let first_end_s = (start_s + period_s).min(to_s);
        let (mut stops, mut detail) = self.grid(0.0, first_end_s, Some((start_s, period_s)));
        let mut copies = Vec::new();
        let mut searched = Vec::new();
        for stop in stops.iter().filter(|s| s.depart_s >= start_s) {
            let here = self.source.motion(stop.depart_s);
            for k in 1.. {
                let depart_s = stop.depart_s + k as f64 * period_s;
                if depart_s >= to_s {
                    break;
                }
                if same_state(&here, &self.source.motion(depart_s)) {
                    copies.push(Stop {
                        depart_s,
                        ..stop.clone()
                    });
                } else {
                    searched.push(depart_s);
                }
            }
        }
        let found: Vec<(Option<Stop>, String)> =
            searched.into_par_iter().map(|t| self.at(t)).collect();
        for (stop, why) in found {
            if !why.is_empty() {
                detail = why;
            }
            stops.extend(stop);
        }
        stops.extend(copies);
        stops.sort_by(|a, b| a.depart_s.total_cmp(&b.depart_s));
        (stops, detail)
    }

    /// The verified stop departing at `depart_s` (see [`StopSearch::grid`]),
    /// or why there is none (a winch limit or range, else empty).
    fn at(&self, depart_s: f64) -> (Option<Stop>, String) {
        match self.halt_or_join(depart_s) {
            Some(stop) => (Some(stop), String::new()),
            None => self.to_rest(depart_s),
        }
    }

    /// The cheap stops departing at `depart_s`: halting where the source is at
    /// rest, else braking along the path of a path plan
    /// ([`crate::path_stop::braking_stop`]), else joining `join` ([`StopSearch::join`]).
    fn halt_or_join(&self, depart_s: f64) -> Option<Stop> {
        let (robot, opts) = (self.robot, self.opts);
        let here = self.source.motion(depart_s);
        if is_at_rest(&here) && is_statically_feasible(robot, &here.pose, opts.verify.min_tension_n)
        {
            // At rest (before the first tick): halting is the stop.
            return Some(Stop {
                depart_s,
                duration_s: 0.0,
                rest: here.pose,
                trajectory: Arc::new(cspr_core::trajectory::Rest {
                    pose: here.pose,
                    duration_s: 0.0,
                }),
            });
        }
        let what = format!("stop departing at t = {depart_s:.3} s");
        // A path plan: brake along the path (the blend searches are the fallback).
        if let Some((path, local_s)) = self.source.timed_path_at(depart_s)
            && let Ok(stop) = crate::path_stop::braking_stop(
                robot,
                self.winches,
                path,
                depart_s,
                local_s,
                opts,
                &what,
            )
        {
            return Some(stop);
        }
        self.join(depart_s, self.join?, &what)
    }

    /// The verified stop straight to the nearest of `candidates` (and the
    /// departure pose with `here_too`) from which one verifies, departing
    /// at `depart_s`, or why there is none.
    fn to_rest(&self, depart_s: f64) -> (Option<Stop>, String) {
        let (robot, opts) = (self.robot, self.opts);
        let here = self.source.motion(depart_s);
        let what = format!("stop departing at t = {depart_s:.3} s");
        let p = here.pose.position_m;
        let mut by_distance = self.candidates.to_vec();
        if self.here_too && is_statically_feasible(robot, &here.pose, opts.verify.min_tension_n) {
            by_distance.push(here.pose);
        }
        by_distance.sort_by(|a, b| {
            (a.position_m - p)
                .norm()
                .total_cmp(&(b.position_m - p).norm())
        });
        let mut detail = String::new();
        let max_s = opts.stops.max_duration_s;
        for r in by_distance {
            let family =
                |t: f64| Transition::to_rest(self.source.clone(), depart_s, r, t, opts.blend);
            match shortest_transition(
                robot,
                self.winches,
                &family,
                max_s,
                Lengthen::STOP,
                opts,
                &what,
            ) {
                Ok((tr, _)) => {
                    let stop = Stop {
                        depart_s,
                        duration_s: tr.duration_s,
                        rest: r,
                        trajectory: Arc::new(tr),
                    };
                    return (Some(stop), detail);
                }
                Err(e @ (Refusal::WinchLimit { .. } | Refusal::OutOfRange { .. })) => {
                    detail = format!("; at t = {depart_s:.3} s: {e}");
                }
                Err(_) => {}
            }
        }
        (None, detail)
    }

    /// A stop that joins `way`, a verified trajectory from the plan's motion to
    /// rest (the lead-out): Eq. 7.8 from `source` at `depart_s` to `way` at the
    /// local time `γ` where `way` is closest to the departure state
    /// ([`JoinWay::closest_states`]), `p(t) = p_src(δ + t) + U(t/T) (p_way(γ + t) − p_src(δ + t))`
    /// for `t ∈ [0, T]` (the shortest verified `T` up to [`JOIN_MAX_S`]), then
    /// the rest of `way` from `γ + T` to its end at rest. Only the blend is
    /// verified here: the rest of `way` is part of a trajectory verified as a
    /// whole (at the sample rate, with refinement, against the winches), and
    /// the blend arrives in its state at `γ + T` up to acceleration. For a
    /// periodic plan a departure anywhere on the plan or its lead-in meets the
    /// lead-out at its phase and at about its amplitude, so the blend is short
    /// (a fraction of a period) even where a stop straight to rest takes as
    /// long as the lead-out: the stop table verifies a few seconds per
    /// departure instead of tens.
    fn join(&self, depart_s: f64, join: &JoinWay, what: &str) -> Option<Stop> {
        let opts = self.opts;
        let max_s = JOIN_MAX_S.min(opts.stops.max_duration_s);
        let JoinWay { way, .. } = join;
        let (gamma, tr) = join
            .closest_states(&self.source.motion(depart_s))
            .into_iter()
            .find_map(|gamma| {
                let family = |t: f64| Transition {
                    source: self.source.clone(),
                    goal: way.clone(),
                    depart_s,
                    goal_start_s: gamma,
                    duration_s: t,
                    blend: opts.blend,
                };
                shortest_transition(
                    self.robot,
                    self.winches,
                    &family,
                    max_s,
                    Lengthen::STOP,
                    opts,
                    what,
                )
                .ok()
                .map(|(tr, _)| (gamma, tr))
            })?;
        let rest = way.motion(way.duration_s()).pose;
        let joined_s = gamma + tr.duration_s;
        let remaining_s = way.duration_s() - joined_s;
        if remaining_s <= 1e-9 {
            // The blend met `way` at its end: it ends at rest itself.
            return Some(Stop {
                depart_s,
                duration_s: tr.duration_s,
                rest,
                trajectory: Arc::new(tr),
            });
        }
        let blend_s = tr.duration_s;
        let trajectory = Piecewise::new(vec![
            piece("stop joining the lead-out", Arc::new(tr), 0.0),
            Piece {
                kind: "lead-out to rest".into(),
                trajectory: way.clone(),
                local_start_s: joined_s,
                duration_s: remaining_s,
            },
        ])?;
        Some(Stop {
            depart_s,
            duration_s: blend_s + remaining_s,
            rest,
            trajectory: Arc::new(trajectory),
        })
    }
}

/// The departures `k` of a grid `from_s + k·Δ < to_s` (`stops[k]`, `None`
/// where there is none yet) inside a stretch without a stop longer than
/// `longest_s` (bounded by the neighbouring stops, or `from_s`, `to_s`).
/// With `wraps = Some((start_s, T))` the stops from `start_s` on repeat with
/// the period `T` ([`StopSearch::repeating_grid`]): the stretch after the last
/// of them ends at the first of them plus `T` (not at `to_s`), and the
/// stretch before the first of them also counts from the last minus `T`.
fn in_long_stretch(
    stops: &[Option<Stop>],
    (from_s, grid_s): (f64, f64),
    to_s: f64,
    wraps: Option<(f64, f64)>,
    longest_s: f64,
) -> Vec<usize> {
    let departs: Vec<Option<f64>> = stops
        .iter()
        .map(|s| s.as_ref().map(|s| s.depart_s))
        .collect();
    let repeating: Vec<f64> = match wraps {
        Some((start_s, _)) => departs
            .iter()
            .flatten()
            .copied()
            .filter(|&d| d >= start_s)
            .collect(),
        None => Vec::new(),
    };
    let (first, last) = (repeating.first().copied(), repeating.last().copied());
    let mut next_s = vec![to_s; departs.len()];
    let mut next = match (wraps, first) {
        (Some((_, period_s)), Some(f)) => f + period_s,
        _ => to_s,
    };
    for (k, d) in departs.iter().enumerate().rev() {
        if let Some(d) = *d {
            next = d;
        }
        next_s[k] = next;
    }
    let mut left = Vec::new();
    let mut prev = from_s;
    for (k, d) in departs.iter().enumerate() {
        match *d {
            Some(d) => prev = d,
            None => {
                // Repeating, before the first stop: also the stretch from
                // the last stop, one period earlier.
                let wrapped = match (wraps, first, last) {
                    (Some((start_s, period_s)), Some(f), Some(l))
                        if from_s + k as f64 * grid_s >= start_s && next_s[k] <= f =>
                    {
                        prev.min(l - period_s)
                    }
                    _ => prev,
                };
                if next_s[k] - wrapped > longest_s * (1.0 + 1e-9) {
                    left.push(k);
                }
            }
        }
    }
    left
}

/// Whether two motions are the same state to round-off (1e-9 relative to
/// each quantity's size, plus 1e-9 in SI units): where a verified stop
/// leaving from `a` may leave from `b` as well.
fn same_state(a: &Motion, b: &Motion) -> bool {
    let close = |x: &Vector3<f64>, y: &Vector3<f64>| {
        (x - y).norm() <= 1e-9 * (1.0 + x.norm().max(y.norm()))
    };
    close(&a.pose.position_m, &b.pose.position_m)
        && close(&a.velocity_mps, &b.velocity_mps)
        && close(&a.acceleration_mps2, &b.acceleration_mps2)
        && a.pose.orientation.angle_to(&b.pose.orientation) <= 1e-9
        && close(&a.angular_velocity_rps, &b.angular_velocity_rps)
        && close(&a.angular_acceleration_rps2, &b.angular_acceleration_rps2)
}

/// Longest blend of a stop into a verified way to rest ([`StopSearch::join`]) [s].
pub const JOIN_MAX_S: f64 = 4.0;
/// Spacing of the scan for the joining time on the way to rest [s].
const JOIN_SCAN_S: f64 = 0.005;
/// Time scale of the state distance of [`JoinWay::closest_states`] [s]: velocities
/// count as the distance they cover in it, accelerations as twice the
/// distance they cover.
const JOIN_STATE_S: f64 = 0.2;
/// Joining times tried per departure ([`JoinWay::closest_states`]).
const JOIN_CANDIDATES: usize = 3;

impl JoinWay {
    /// `way` with its states on the scan grid (evaluated in parallel).
    pub(crate) fn new(way: Arc<dyn Trajectory>, robot: &Robot) -> JoinWay {
        let steps = (way.duration_s() / JOIN_SCAN_S).floor() as usize;
        let states = (0..=steps)
            .into_par_iter()
            .map(|i| way.motion(i as f64 * JOIN_SCAN_S))
            .collect();
        let radius_m = robot
            .cables
            .iter()
            .map(|c| c.attach_m.norm())
            .fold(0.0, f64::max);
        JoinWay {
            way,
            states,
            radius_m,
        }
    }

    /// The local times `γ` of the way (scanned every [`JOIN_SCAN_S`]) whose
    /// motions are closest to `m`, the closest first: the [`JOIN_CANDIDATES`]
    /// lowest local minima, at least [`JOIN_STATE_S`] apart, of
    /// `|Δp|² + (τ|Δv|)² + (τ²|Δa|)²/4` plus the same of the orientation and
    /// angular rates times the platform's size squared, `τ` = [`JOIN_STATE_S`].
    fn closest_states(&self, m: &Motion) -> Vec<f64> {
        let tau2 = JOIN_STATE_S * JOIN_STATE_S;
        let r2 = self.radius_m * self.radius_m;
        let distance = |w: &Motion| {
            let dp = (w.pose.position_m - m.pose.position_m).norm_squared();
            let dv = (w.velocity_mps - m.velocity_mps).norm_squared();
            let da = (w.acceleration_mps2 - m.acceleration_mps2).norm_squared();
            let dq = w.pose.orientation.angle_to(&m.pose.orientation).powi(2);
            let dw = (w.angular_velocity_rps - m.angular_velocity_rps).norm_squared();
            let dwa = (w.angular_acceleration_rps2 - m.angular_acceleration_rps2).norm_squared();
            dp + tau2 * dv
                + tau2 * tau2 * da / 4.0
                + r2 * (dq + tau2 * dw + tau2 * tau2 * dwa / 4.0)
        };
        let d: Vec<f64> = self.states.iter().map(distance).collect();
        let mut minima: Vec<usize> = (0..d.len())
            .filter(|&i| (i == 0 || d[i] <= d[i - 1]) && (i + 1 == d.len() || d[i] < d[i + 1]))
            .collect();
        minima.sort_by(|&a, &b| d[a].total_cmp(&d[b]));
        let mut picked: Vec<f64> = Vec::with_capacity(JOIN_CANDIDATES);
        for g in minima.into_iter().map(|i| i as f64 * JOIN_SCAN_S) {
            if picked.len() == JOIN_CANDIDATES {
                break;
            }
            if picked.iter().all(|p| (p - g).abs() >= JOIN_STATE_S) {
                picked.push(g);
            }
        }
        picked
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn at(t: f64) -> Option<Stop> {
        let pose = Pose::at(Vector3::new(0.0, 0.0, -1.0));
        Some(Stop {
            depart_s: t,
            duration_s: 0.0,
            rest: pose,
            trajectory: Arc::new(cspr_core::trajectory::Rest {
                pose,
                duration_s: 0.0,
            }),
        })
    }

    /// Stops on a 0.1 s grid from 0 to 2 s where `has(k)`.
    fn grid(has: impl Fn(usize) -> bool) -> Vec<Option<Stop>> {
        (0..20)
            .map(|k| if has(k) { at(k as f64 * 0.1) } else { None })
            .collect()
    }

    #[test]
    fn only_stretches_longer_than_the_threshold_are_filled() {
        // Stops at 0.0–0.3 and 1.6–1.9: the stretch 0.3–1.6 (1.3 s) is long.
        let stops = grid(|k| k <= 3 || k >= 16);
        let left = in_long_stretch(&stops, (0.0, 0.1), 2.0, None, 1.0);
        assert_eq!(left, (4..16).collect::<Vec<_>>());
        // 0.3–1.3 is exactly 1 s: left as it is.
        let stops = grid(|k| k <= 3 || k >= 13);
        assert!(in_long_stretch(&stops, (0.0, 0.1), 2.0, None, 1.0).is_empty());
        // Nothing after 1.0 s: the stretch runs to the end of the grid.
        let stops = grid(|k| k <= 10);
        assert!(in_long_stretch(&stops, (0.0, 0.1), 2.0, None, 1.0).is_empty());
        let stops = grid(|k| k <= 9);
        assert_eq!(
            in_long_stretch(&stops, (0.0, 0.1), 2.0, None, 1.0),
            (10..20).collect::<Vec<_>>()
        );
    }

    #[test]
    fn a_repeating_grid_judges_the_stretch_across_the_period_end() {
        // One period of 2 s from t = 0 with stops at 0.6–1.4 only: within
        // the period the stretches are 0.6 s each, but the repeats play
        // 1.4 → 2.6 (1.2 s) across every period's end.
        let stops = grid(|k| (6..=14).contains(&k));
        assert!(in_long_stretch(&stops, (0.0, 0.1), 2.0, None, 1.0).is_empty());
        let left = in_long_stretch(&stops, (0.0, 0.1), 2.0, Some((0.0, 2.0)), 1.0);
        let want: Vec<usize> = (0..6).chain(15..20).collect();
        assert_eq!(left, want);
        // With stops at 0.5–1.5 it is 1.0 s: nothing to fill.
        let stops = grid(|k| (5..=15).contains(&k));
        assert!(in_long_stretch(&stops, (0.0, 0.1), 2.0, Some((0.0, 2.0)), 1.0).is_empty());
        // Before the period (a lead-in up to 0.5 s, stops at 0.0 and from
        // 0.5 on): the lead-in's stretch is judged linearly only.
        let stops = grid(|k| k == 0 || (5..=15).contains(&k));
        assert!(in_long_stretch(&stops, (0.0, 0.1), 2.0, Some((0.5, 1.5)), 1.0).is_empty());
    }

    #[test]
    fn lead_in_departures_are_tried_every_half_of_the_unfilled_stretch() {
        let defaults = StopOptions::default();
        assert_eq!(defaults.longest_gap_s(), 1.0);
        assert_eq!(defaults.lead_in_stride(), 5);
        let tight = StopOptions {
            max_wait_s: 0.4,
            ..defaults
        };
        assert_eq!(tight.lead_in_stride(), 1);
        let coarse = StopOptions {
            grid_s: 0.25,
            ..defaults
        };
        assert_eq!(coarse.lead_in_stride(), 2);
    }
}
