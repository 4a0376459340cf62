//! Choosing the departure phase `δ` and the duration `T` of a transition
//! (Sec. 7.4.2, Fig. 7.4): the smallest `T` such that every tension stays
//! within the limits along the whole transition, minimised over `δ` across
//! one source period — and, beyond the thesis (its stated future work),
//! optionally over the arrival phase `γ` on the goal as well.
//!
//! For each `δ` the duration is found by a scan over a geometric grid of
//! `T` (ascending, to the first feasible grid point) followed by bisection
//! between that point and the infeasible one below it. Feasibility need not
//! be monotone in `T`; the grid points above the first feasible one (up to
//! [`MONOTONE_WINDOW`] times it) are checked too and a non-monotone `δ` is
//! flagged in the curve. The scan
//! uses a fast screening check (uniform samples, coarse-to-fine order,
//! early exit); the chosen `(δ, T)` is then re-bracketed with the full
//! [`verify`] (dense sampling plus refinement of every extremum), so the
//! returned transition is verified and `T(1 − tolerance)` is not.

use crate::blend::Blend;
use crate::dynamics::tensions;
use crate::feasibility::{Verification, VerifyOptions, verify};
use crate::kinematics::cable_kinematics;
use crate::motion::Seconds;
use crate::robot::{Robot, within_lower, within_upper};
use crate::trajectory::{Trajectory, Transition};
use std::cell::Cell;
use std::f64::consts::TAU;
use std::sync::Arc;
use thiserror::Error;

/// The monotonicity check covers the grid points up to this factor above
/// the first feasible one (longer transitions are slower blends, and the
/// check there costs the most).
pub const MONOTONE_WINDOW: f64 = 2.0;

/// Search settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchOptions {
    /// Full verification of the result (sample rate, minimum tension).
    pub verify: VerifyOptions,
    /// Samples per second of the screening check used in the scans.
    pub screen_rate_hz: f64,
    /// Fewest screening samples per candidate transition.
    pub screen_min_samples: usize,
    /// Shortest and longest `T` searched [s].
    pub min_duration_s: Seconds,
    pub max_duration_s: Seconds,
    /// Points of the geometric `T` grid.
    pub duration_grid: usize,
    /// Relative bisection tolerance on `T` of the chosen transition.
    pub tolerance: f64,
    /// Relative bisection tolerance on `T` of each point of the `δ` sweep
    /// (the curve; the best point is then refined to `tolerance`).
    pub sweep_tolerance: f64,
    /// Departure phases swept across one source period (360 in Fig. 7.4 terms: 1°).
    pub departure_phases: usize,
    /// Arrival phases swept across one goal period; 1 keeps the thesis'
    /// `γ = 0` (no arrival-phase optimisation).
    pub arrival_phases: usize,
    /// Check the grid points above the first feasible `T` for
    /// non-monotone feasibility ([`DurationSearch::monotone`]); a caller
    /// that fully verifies its result anyway may skip it (it screens
    /// transitions up to [`MONOTONE_WINDOW`] times longer).
    pub check_monotone: bool,
    /// Work budget: the most inverse-dynamics evaluations (screening
    /// samples and verification samples) one search may spend. Reached,
    /// [`optimise`] ends with [`SearchError::Budget`] instead of running on.
    pub max_evaluations: u64,
}

/// The default [`SearchOptions::max_evaluations`]: about a few seconds of
/// a redundant 8-cable robot's tension solves in a release build (a
/// 360-phase sweep of the shipped sequences spends well under a tenth).
pub const DEFAULT_MAX_EVALUATIONS: u64 = 4_000_000;

impl SearchOptions {
    /// Defaults for transitions between motions of period about `period_s`:
    /// `T ∈ [0.05, 4] · period_s`, 360 departure phases, no arrival phase.
    pub fn for_period(verify: VerifyOptions, period_s: Seconds) -> SearchOptions {
        SearchOptions {
            verify,
            screen_rate_hz: 100.0,
            screen_min_samples: 64,
            min_duration_s: 0.05 * period_s,
            max_duration_s: 4.0 * period_s,
            duration_grid: 24,
            tolerance: 1e-4,
            sweep_tolerance: 1e-3,
            departure_phases: 360,
            arrival_phases: 1,
            check_monotone: true,
            max_evaluations: DEFAULT_MAX_EVALUATIONS,
        }
    }
}

/// The shortest feasible duration found for one `(δ, γ)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DurationSearch {
    pub duration_s: Seconds,
    /// No infeasible grid point above the first feasible one (true when
    /// not checked, [`SearchOptions::check_monotone`]).
    pub monotone: bool,
}

/// One point of the `(δ, T_min)` curve (Fig. 7.4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint {
    /// Departure time `δ` in the source's local time [s].
    pub depart_s: Seconds,
    /// Departure phase `ω δ` [rad] (`δ_start` of Fig. 7.4; 0 for a rest source).
    pub depart_phase_rad: f64,
    /// Arrival offset `γ` on the goal [s].
    pub goal_start_s: Seconds,
    /// `None`: no feasible `T` up to the longest searched.
    pub min_duration: Option<DurationSearch>,
}

/// An optimised, verified transition.
#[derive(Debug, Clone)]
pub struct OptimisedTransition {
    pub transition: Transition,
    pub verification: Verification,
    /// The swept curve (one point per departure phase, at the best `γ`).
    pub curve: Vec<CurvePoint>,
    /// Whether feasibility was monotone in `T` at the chosen `δ`.
    pub monotone: bool,
}

/// Why no transition was found.
#[derive(Debug, Clone, Error, PartialEq)]
pub enum SearchError {
    #[error(
        "no feasible transition with T up to {max_duration_s:.3} s for any departure phase; \
         raise the longest duration, lower min_tension_n, or move the motions closer"
    )]
    Infeasible { max_duration_s: f64 },
    #[error(
        "no transition found within the search's work budget of {max_evaluations} samples \
         (screening and verification; spent {spent}, sweeping {phases} departure × arrival phases): \
         lower `departure_phases` or `arrival_phases`, or narrow `min_duration_s`…`max_duration_s`, \
         so the search fits"
    )]
    Budget {
        max_evaluations: u64,
        spent: u64,
        phases: usize,
    },
    #[error("invalid search options: {0}")]
    Options(&'static str),
}

/// Fast feasibility screen: tensions at `n + 1` uniform samples, visited
/// coarse-to-fine (stride 16, 4, 1) so that an infeasible candidate exits
/// early. Not a proof: the result is re-checked with [`verify`].
pub fn screen(robot: &Robot, traj: &dyn Trajectory, samples: usize, min_tension_n: f64) -> bool {
    screen_counted(robot, traj, samples, min_tension_n).0
}

/// [`screen`], and how many samples it evaluated.
fn screen_counted(
    robot: &Robot,
    traj: &dyn Trajectory,
    samples: usize,
    min_tension_n: f64,
) -> (bool, u64) {
    let dur = traj.duration_s();
    let mut spent = 0u64;
    let n = samples.max(1);
    let mut ok = |i: usize| {
        spent += 1;
        let m = traj.motion(dur * i as f64 / n as f64);
        let kin = cable_kinematics(robot, &m);
        match tensions(robot, &kin, &m) {
            Ok(t) => (0..t.n).all(|j| {
                within_lower(t.tension_n[j], min_tension_n)
                    && within_upper(t.tension_n[j], robot.tension_limit_n(j))
            }),
            Err(_) => false,
        }
    };
    for (stride, skip) in [(16, 0), (4, 16), (1, 4)] {
        let mut i = 0;
        while i <= n {
            if (skip == 0 || i % skip != 0) && !ok(i) {
                return (false, spent);
            }
            i += stride;
        }
    }
    (true, spent)
}

/// The work a search has spent (inverse-dynamics evaluations) against
/// its budget [`SearchOptions::max_evaluations`].
struct Work {
    spent: Cell<u64>,
    max: u64,
}

impl Work {
    fn new(opts: &SearchOptions) -> Work {
        Work {
            spent: Cell::new(0),
            max: opts.max_evaluations,
        }
    }

    fn spend(&self, n: u64) {
        self.spent.set(self.spent.get().saturating_add(n));
    }

    fn exhausted(&self) -> bool {
        self.spent.get() >= self.max
    }
}

/// The screen of `tr` (infeasible once the budget is spent: the search
/// then ends quickly and reports [`SearchError::Budget`]).
fn screen_duration(robot: &Robot, tr: &Transition, opts: &SearchOptions, work: &Work) -> bool {
    if work.exhausted() {
        return false;
    }
    let n = ((tr.duration_s * opts.screen_rate_hz).ceil() as usize).max(opts.screen_min_samples);
    let (ok, spent) = screen_counted(robot, tr, n, opts.verify.min_tension_n);
    work.spend(spent);
    ok
}

fn check_options(opts: &SearchOptions) -> Result<(), SearchError> {
    let ok = opts.min_duration_s > 0.0
        && opts.max_duration_s > opts.min_duration_s
        && opts.max_duration_s.is_finite()
        && opts.duration_grid >= 2
        && opts.tolerance > 0.0
        && opts.tolerance < 0.5
        && opts.sweep_tolerance >= opts.tolerance
        && opts.sweep_tolerance < 0.5
        && opts.screen_rate_hz > 0.0
        && opts.departure_phases >= 1
        && opts.arrival_phases >= 1
        && opts.max_evaluations >= 1;
    if ok {
        Ok(())
    } else {
        Err(SearchError::Options(
            "need 0 < min_duration_s < max_duration_s, a grid of at least 2, \
             0 < tolerance ≤ sweep_tolerance < 0.5, a budget of at least 1 evaluation",
        ))
    }
}

/// Bisection between an infeasible `lo` and a feasible `hi` under `feasible`.
fn bisect(mut lo: f64, mut hi: f64, tol: f64, feasible: &mut impl FnMut(f64) -> bool) -> f64 {
    while hi - lo > tol * hi {
        let mid = 0.5 * (lo + hi);
        if feasible(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// The shortest screened-feasible `T` for the departure and arrival times of
/// `template` (its own duration is ignored): grid scan, bisection, and the
/// monotonicity check over the grid points above (within [`MONOTONE_WINDOW`]).
pub fn min_duration(
    robot: &Robot,
    template: &Transition,
    opts: &SearchOptions,
) -> Option<DurationSearch> {
    min_duration_of(robot, &|t| template.with_duration(t), opts)
}

/// [`min_duration`] over a family of transitions given by their duration
/// `T ↦ transition(T)`, e.g. a lead-in from rest whose goal offset
/// `γ = −T` moves with `T` ([`Transition::from_rest`]).
pub fn min_duration_of(
    robot: &Robot,
    transition: &dyn Fn(Seconds) -> Transition,
    opts: &SearchOptions,
) -> Option<DurationSearch> {
    min_duration_to(robot, transition, opts, opts.tolerance, &Work::new(opts))
}

fn min_duration_to(
    robot: &Robot,
    transition: &dyn Fn(Seconds) -> Transition,
    opts: &SearchOptions,
    tolerance: f64,
    work: &Work,
) -> Option<DurationSearch> {
    let g = opts.duration_grid;
    let ratio = (opts.max_duration_s / opts.min_duration_s).powf(1.0 / (g - 1) as f64);
    let grid = |i: usize| opts.min_duration_s * ratio.powi(i as i32);
    let mut feasible = |t: f64| screen_duration(robot, &transition(t), opts, work);
    let first = (0..g).find(|&i| feasible(grid(i)))?;
    let t = if first == 0 {
        grid(0)
    } else {
        bisect(grid(first - 1), grid(first), tolerance, &mut feasible)
    };
    let window = grid(first) * MONOTONE_WINDOW;
    let monotone = !opts.check_monotone
        || (first + 1..g)
            .take_while(|&i| grid(i) <= window)
            .all(|i| feasible(grid(i)));
    Some(DurationSearch {
        duration_s: t,
        monotone,
    })
}

/// Re-bracket `T` with the full verification: the result verifies and
/// `T (1 − tolerance)` does not (when the screen was right, one or two
/// verifications). `None` if no `T ≤ max_duration_s` verifies.
pub fn verified_min_duration(
    robot: &Robot,
    template: &Transition,
    screened_s: Seconds,
    opts: &SearchOptions,
) -> Option<(Transition, Verification)> {
    verified_within(robot, template, screened_s, opts, &Work::new(opts))
}

/// [`verified_min_duration`] spending from `work`. When the screened `T`
/// does not verify (a dip between screening samples), `T` grows by steps
/// that double each time (`4·tolerance`, `8·tolerance`, …), so reaching
/// `max_duration_s` takes a few dozen verifications at most, then the
/// bracket between the last failure and the first success is bisected.
fn verified_within(
    robot: &Robot,
    template: &Transition,
    screened_s: Seconds,
    opts: &SearchOptions,
    work: &Work,
) -> Option<(Transition, Verification)> {
    let check = |t: f64| {
        let tr = template.with_duration(t);
        let v = verify(robot, &tr, &opts.verify, |_| {});
        work.spend(v.samples as u64);
        (tr, v)
    };
    let mut step = 4.0 * opts.tolerance;
    let mut hi = screened_s;
    let mut failed = None;
    let mut best = check(hi);
    while !best.1.feasible {
        if hi >= opts.max_duration_s || work.exhausted() {
            return None;
        }
        failed = Some(hi);
        hi = (hi * (1.0 + step)).min(opts.max_duration_s);
        step *= 2.0;
        best = check(hi);
    }
    let mut lo = failed.unwrap_or(hi * (1.0 - opts.tolerance));
    // Walk down while the screen was pessimistic (rare).
    while failed.is_none() && lo > opts.min_duration_s && !work.exhausted() {
        let c = check(lo);
        if !c.1.feasible {
            break;
        }
        hi = lo;
        best = c;
        lo = hi * (1.0 - 4.0 * opts.tolerance);
    }
    while hi - lo > opts.tolerance * hi * 0.5 && !work.exhausted() {
        let mid = 0.5 * (lo + hi);
        let c = check(mid);
        if c.1.feasible {
            hi = mid;
            best = c;
        } else {
            lo = mid;
        }
    }
    Some(best)
}

/// Phase `ω t` of local time `t` for a motion of period `period_s`.
fn phase(t: Seconds, period_s: Option<Seconds>) -> f64 {
    period_s.map_or(0.0, |p| TAU * t / p)
}

/// The shortest feasible transition from `source` to `goal`, minimising `T`
/// over the departure time `δ ∈ [0, P_source)` (sweep of
/// `opts.departure_phases` plus golden-section refinement around the best)
/// and, when `opts.arrival_phases > 1`, over the goal offset
/// `γ ∈ [0, P_goal)`. A period of `None` means the motion is the same at
/// every time (rest): its phase is not searched.
///
/// `depart_base_s` is added to `δ` (a multiple of the source period, e.g.
/// after the source's cycles), likewise `goal_base_s` to `γ`.
#[allow(clippy::too_many_arguments)]
pub fn optimise(
    robot: &Robot,
    source: Arc<dyn Trajectory>,
    source_period_s: Option<Seconds>,
    depart_base_s: Seconds,
    goal: Arc<dyn Trajectory>,
    goal_period_s: Option<Seconds>,
    blend: Blend,
    opts: &SearchOptions,
) -> Result<OptimisedTransition, SearchError> {
    check_options(opts)?;
    let work = Work::new(opts);
    let template = |d: f64, g: f64| Transition {
        source: source.clone(),
        goal: goal.clone(),
        depart_s: depart_base_s + d,
        goal_start_s: g,
        duration_s: opts.min_duration_s,
        blend,
    };
    let nd = if source_period_s.is_some() {
        opts.departure_phases
    } else {
        1
    };
    let ng = if goal_period_s.is_some() {
        opts.arrival_phases
    } else {
        1
    };
    let at = |k: usize, n: usize, p: Option<Seconds>| p.map_or(0.0, |p| p * k as f64 / n as f64);
    let t_of = |d: f64, g: f64| {
        let tr = template(d, g);
        min_duration_to(
            robot,
            &|t| tr.with_duration(t),
            opts,
            opts.sweep_tolerance,
            &work,
        )
    };
    let t_fine = |d: f64, g: f64| {
        let tr = template(d, g);
        min_duration_to(robot, &|t| tr.with_duration(t), opts, opts.tolerance, &work)
    };
    // Ends the search once the budget is spent, saying how far it got.
    let budget = || SearchError::Budget {
        max_evaluations: opts.max_evaluations,
        spent: work.spent.get(),
        phases: nd * ng,
    };
    let cost = |r: &Option<DurationSearch>| r.map_or(f64::INFINITY, |r| r.duration_s);

    // Arrival phase: coarse joint sweep to pick γ (thesis: γ = 0).
    let mut best_g = 0.0;
    if ng > 1 {
        let coarse_d = nd.min(36);
        let mut best = f64::INFINITY;
        for kg in 0..ng {
            let g = at(kg, ng, goal_period_s);
            for kd in 0..coarse_d {
                let c = cost(&t_of(at(kd, coarse_d, source_period_s), g));
                if c < best {
                    best = c;
                    best_g = g;
                }
            }
        }
    }

    let sweep = |g: f64| -> Vec<CurvePoint> {
        (0..nd)
            .map(|k| {
                let d = at(k, nd, source_period_s);
                CurvePoint {
                    depart_s: d,
                    depart_phase_rad: phase(d, source_period_s),
                    goal_start_s: g,
                    min_duration: t_of(d, g),
                }
            })
            .collect()
    };
    let best_of = |c: &[CurvePoint]| -> CurvePoint {
        *c.iter()
            .min_by(|a, b| cost(&a.min_duration).total_cmp(&cost(&b.min_duration)))
            .expect("at least one departure phase")
    };
    if work.exhausted() {
        return Err(budget());
    }
    let mut curve = sweep(best_g);
    // The arrival-phase search never does worse than the thesis' γ = 0.
    if best_g != 0.0 {
        let thesis = sweep(0.0);
        if cost(&best_of(&thesis).min_duration) <= cost(&best_of(&curve).min_duration) {
            curve = thesis;
            best_g = 0.0;
        }
    }
    if work.exhausted() {
        return Err(budget());
    }
    let best = best_of(&curve);
    let Some(mut found) = best.min_duration else {
        return Err(SearchError::Infeasible {
            max_duration_s: opts.max_duration_s,
        });
    };
    let mut depart = best.depart_s;
    if let Some(fine) = t_fine(depart, best_g) {
        found = fine;
    }

    // Golden-section refinement of δ between the neighbouring sweep points.
    if let Some(p) = source_period_s {
        let h = p / nd as f64;
        let centre = depart;
        let mut eval = |d: f64| {
            let r = t_fine(d.rem_euclid(p), best_g);
            if let Some(r) = r
                && r.duration_s < found.duration_s
            {
                found = r;
                depart = d.rem_euclid(p);
            }
            cost(&r)
        };
        // The best point is recorded by `eval` itself.
        crate::feasibility::golden_section_min(&mut eval, centre - h, centre + h, 16);
    }
    let verified = verified_within(
        robot,
        &template(depart, best_g),
        found.duration_s,
        opts,
        &work,
    );
    if work.exhausted() {
        return Err(budget());
    }
    let (transition, verification) = verified.ok_or(SearchError::Infeasible {
        max_duration_s: opts.max_duration_s,
    })?;
    Ok(OptimisedTransition {
        transition,
        verification,
        curve,
        monotone: found.monotone,
    })
}

/// The shortest verified transition from `source` at its local time
/// `depart_s` (fixed: e.g. "now" for a stop) to rest at `pose`: the safety
/// stop of a running plan. `None` when no `T ≤ opts.max_duration_s` works.
pub fn stop_to_rest(
    robot: &Robot,
    source: Arc<dyn Trajectory>,
    depart_s: Seconds,
    pose: crate::motion::Pose,
    blend: Blend,
    opts: &SearchOptions,
) -> Option<(Transition, Verification)> {
    check_options(opts).ok()?;
    let template = Transition::to_rest(source, depart_s, pose, opts.min_duration_s, blend);
    let found = min_duration(robot, &template, opts)?;
    verified_min_duration(robot, &template, found.duration_s, opts)
}
