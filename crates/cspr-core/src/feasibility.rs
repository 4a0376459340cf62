//! Verification of a trajectory by the real inverse dynamics: tensions along
//! the whole motion, sampled densely and refined around every local extremum
//! so that a dip between samples is not missed.
//!
//! At every sample the tension rate `ḟ_j` is estimated by a forward
//! difference: of the tensions for redundant robots and cables over
//! pulleys; for the square robots, of the required wrench only, in the
//! derivative of the balance `A ḟ = ẇ − Ȧ f` solved with the sample's own
//! elimination ([`crate::dynamics::tensions_with_rate`]; computed for a
//! block of samples at once across SIMD lanes by
//! [`crate::square_block::inverse_dynamics_rates_block`], the same bits,
//! and the interval midpoints by [`crate::square_block`] too). Each sample
//! interval is then checked at its midpoint against the cubic Hermite
//! interpolant of the end values and rates; where they
//! disagree (a feature narrower than the sampling, or a kink) the interval is
//! bisected adaptively (down to `dt/2¹²`). In every resulting smooth
//! sub-interval, a sign change of `ḟ_j` or a midpoint below (above) both ends
//! brackets an extremum, which golden-section search refines to ~1e-9 s.
//! The analytic guarantee (where one exists) is reported apart and never
//! replaces this check.

use crate::dynamics::{
    Tensions, Warm, inverse_dynamics_into, inverse_dynamics_warm, tensions_and_static_warm,
    tensions_warm, tensions_with_rate,
};
use crate::kinematics::CableKinematics;
use crate::kinematics::cable_kinematics_into;
use crate::motion::{Motion, Seconds};
use crate::robot::{MAX_CABLES, Robot, within_lower, within_upper};
use crate::square_block::{
    self, RateRequest, SampleBlock, inverse_dynamics_block, inverse_dynamics_rates_block,
};
use crate::tension_distribution::ActiveSet;
use crate::trajectory::Trajectory;

/// What to check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerifyOptions {
    pub sample_rate_hz: f64,
    /// Smallest admissible tension [N] (usually a small positive margin).
    pub min_tension_n: f64,
}

/// One evaluated sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub t_s: Seconds,
    pub motion: Motion,
    pub kin: CableKinematics,
    /// `None` where the structure matrix is singular.
    pub tensions: Option<Tensions>,
    /// Holding this pose at rest would need a negative tension.
    pub outside_static_workspace: bool,
}

/// An extreme tension: its value, when, and which cable (numbered from 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremum {
    pub value_n: f64,
    pub t_s: Seconds,
    pub cable: usize,
}

/// The minimum tension inside one segment of the trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentCheck {
    pub kind: String,
    pub start_s: Seconds,
    pub duration_s: Seconds,
    pub min_tension: Extremum,
}

/// Where a pose could not be solved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingularAt {
    pub t_s: Seconds,
    pub position_m: [f64; 3],
    pub pivot_ratio: f64,
}

/// Where a platform attachment reaches the height of its base anchor (the
/// robot would no longer be suspended).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AboveAnchor {
    pub t_s: Seconds,
    pub cable: usize,
    pub position_m: [f64; 3],
}

/// The outcome of [`verify`].
#[derive(Debug, Clone, PartialEq)]
pub struct Verification {
    /// Every tension within `[min_tension_n, max_tension_n]`, no singular
    /// pose, every attachment below its anchor.
    pub feasible: bool,
    pub duration_s: Seconds,
    pub sample_rate_hz: f64,
    pub samples: usize,
    pub min_tension: Extremum,
    pub max_tension: Extremum,
    pub cable_speed_max_mps: f64,
    pub cable_accel_max_mps2: f64,
    /// Fraction of samples whose pose is outside the static workspace.
    pub fraction_outside_static: f64,
    pub segments: Vec<SegmentCheck>,
    pub singular: Option<SingularAt>,
    /// Only for robots the height rule applies to ([`height_rule_applies`]).
    pub above_anchor: Option<AboveAnchor>,
    /// The tension furthest above its own cable's limit
    /// ([`Robot::tension_limit_n`]), if any cable exceeds it.
    pub over_limit: Option<OverLimit>,
    pub min_tension_limit_n: f64,
    /// The robot's common upper limit (cables may have lower ones, see `over_limit`).
    pub max_tension_limit_n: f64,
}

/// A tension above its cable's upper limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OverLimit {
    pub tension: Extremum,
    pub limit_n: f64,
}

impl OverLimit {
    /// Keep the larger excess of `cur` and the tension `e` (if it exceeds `limit_n`).
    fn worst(cur: Option<OverLimit>, e: Extremum, limit_n: f64) -> Option<OverLimit> {
        if within_upper(e.value_n, limit_n) {
            return cur;
        }
        match cur {
            Some(c) if c.tension.value_n - c.limit_n >= e.value_n - limit_n => Some(c),
            _ => Some(OverLimit {
                tension: e,
                limit_n,
            }),
        }
    }
}

const REFINE_ITERATIONS: usize = 40;
/// Samples of [`verify`]'s grid evaluated at once.
const GRID_BLOCK: usize = square_block::BLOCK;
const FD_STEP_S: f64 = 1e-6;
/// Bisection depth of the adaptive interval scan.
const SCAN_DEPTH: u32 = 12;
/// Midpoint-vs-Hermite disagreement [N] (relative to `1 + |f|`) that
/// triggers a bisection.
const SCAN_TOLERANCE: f64 = 1e-6;

/// The tensions at `t` (`None` where singular), the kinematics computed in
/// the caller's scratch value `kin` (not moved, and not zeroed again for
/// every evaluation: it is a kilobyte), a redundant robot's distribution
/// warm-started from `guess` (a nearby evaluation's active set, see
/// [`tensions_warm`]).
fn tensions_at(
    robot: &Robot,
    traj: &dyn Trajectory,
    t: Seconds,
    kin: &mut CableKinematics,
    guess: &mut ActiveSet,
) -> Option<Tensions> {
    inverse_dynamics_warm(robot, &traj.motion(t), kin, guess).ok()
}

fn tension_of(
    robot: &Robot,
    traj: &dyn Trajectory,
    t: Seconds,
    j: usize,
    kin: &mut CableKinematics,
    guess: &mut ActiveSet,
) -> f64 {
    tensions_at(robot, traj, t, kin, guess).map_or(f64::NAN, |x| x.tension_n[j])
}

/// Tensions and their rates at one time: `(t, f, ḟ)`.
#[derive(Debug, Clone, Copy)]
struct Node {
    t: f64,
    f: [f64; MAX_CABLES],
    df: [f64; MAX_CABLES],
}

/// The node at `t`, given its tensions `f` (`None` if singular) and their
/// active set `guess` (the partner's first guess: it is a microsecond away).
fn node(
    robot: &Robot,
    traj: &dyn Trajectory,
    t: f64,
    f: Option<[f64; MAX_CABLES]>,
    duration: f64,
    kin: &mut CableKinematics,
    mut guess: ActiveSet,
) -> Option<Node> {
    let f = f?;
    let th = partner(t, duration);
    let fh = tensions_at(robot, traj, th, kin, &mut guess)?.tension_n;
    let mut df = [0.0; MAX_CABLES];
    for j in 0..MAX_CABLES {
        df[j] = (fh[j] - f[j]) / (th - t);
    }
    Some(Node { t, f, df })
}

/// The time of the finite-difference partner of `t`: `t + FD_STEP_S`, or
/// `t − FD_STEP_S` at the end of the trajectory.
/// Grid sample `i`'s unclamped time `i dt` and its time `t`, clamped to
/// the duration.
#[inline(always)]
fn sample_time(i: usize, dt: f64, duration: f64) -> (f64, f64) {
    let at = i as f64 * dt;
    (at, at.min(duration))
}

fn partner(t: f64, duration: f64) -> f64 {
    if t + FD_STEP_S <= duration {
        t + FD_STEP_S
    } else {
        t - FD_STEP_S
    }
}

/// The sample at which the warm-start chain through sample `i` of a grid
/// starts cold: sample 0 and every sample `k` with `k + 1` a multiple of
/// [`GRID_BLOCK`] (so [`verify_parallel`]'s ranges, multiples of it, each
/// start a chain with the sample before them).
fn chain_start(i: usize) -> usize {
    if i + 1 >= GRID_BLOCK {
        i - (i + 1) % GRID_BLOCK
    } else {
        0
    }
}

/// Whether [`tensions_with_rate`] gives `robot`'s tension rates (square,
/// no pulleys): then a node needs the motion at `t ± FD_STEP_S` only, not
/// a second kinematics and elimination.
fn rates_analytic(robot: &Robot) -> bool {
    robot.cables.len() == robot.kind.dof() && robot.cables.iter().all(|c| c.pulley.is_none())
}

/// The node at `t` by [`tensions_with_rate`] (a robot of [`rates_analytic`]):
/// the tensions of [`tensions_at`], the rate from the derivative of
/// `A f = w` with the wrench's forward difference.
fn rated_node(
    robot: &Robot,
    traj: &dyn Trajectory,
    t: f64,
    duration: f64,
    kin: &mut CableKinematics,
) -> Option<Node> {
    let motion = traj.motion(t);
    let th = partner(t, duration);
    cable_kinematics_into(robot, &motion, kin);
    let (ten, _, rate) = tensions_with_rate(robot, kin, &motion, &traj.motion(th), th - t, None);
    Some(Node {
        t,
        f: ten.ok()?.tension_n,
        df: rate?,
    })
}

/// What [`Scope::scan`] needs besides the interval.
struct Scope<'a> {
    robot: &'a Robot,
    traj: &'a dyn Trajectory,
    rated: bool,
    n: usize,
    duration: f64,
}

impl Scope<'_> {
    /// Bracket every extremum of every cable inside `[a, b]` (see module
    /// docs); `mid`: the midpoint's tensions where the caller's grid has
    /// them (`Some(None)` where singular). `guess`: the active set of the
    /// midpoint's distribution with `mid`, else of `b`'s (the midpoint's
    /// first guess).
    #[allow(clippy::too_many_arguments)]
    fn scan(
        &self,
        a: &Node,
        b: &Node,
        depth: u32,
        out: &mut Vec<Candidate>,
        kin: &mut CableKinematics,
        mid: Option<Option<[f64; MAX_CABLES]>>,
        mut guess: ActiveSet,
    ) {
        let (robot, traj, n, duration) = (self.robot, self.traj, self.n, self.duration);
        let tm = 0.5 * (a.t + b.t);
        let fm = match mid {
            Some(f) => f,
            None => tensions_at(robot, traj, tm, kin, &mut guess).map(|x| x.tension_n),
        };
        let Some(fm) = fm else {
            return;
        };
        let h = b.t - a.t;
        let smooth = (0..n).all(|j| {
            let hermite = 0.5 * (a.f[j] + b.f[j]) + h * (a.df[j] - b.df[j]) / 8.0;
            (fm[j] - hermite).abs() <= SCAN_TOLERANCE * (1.0 + fm[j].abs())
        });
        if !smooth && depth > 0 {
            // The midpoint's rate is only needed to split the interval.
            let m = if self.rated {
                rated_node(robot, traj, tm, duration, kin)
            } else {
                node(robot, traj, tm, Some(fm), duration, kin, guess)
            };
            if let Some(m) = m {
                for (a, b) in [(a, &m), (&m, b)] {
                    self.scan(a, b, depth - 1, out, kin, None, guess);
                }
            }
            return;
        }
        for j in 0..n {
            let noise = 1e-7 * (1.0 + fm[j].abs());
            if (a.df[j] < -noise && b.df[j] > noise) || (fm[j] < a.f[j] && fm[j] < b.f[j]) {
                out.push((j, a.t, b.t, 1.0));
            }
            if (a.df[j] > noise && b.df[j] < -noise) || (fm[j] > a.f[j] && fm[j] > b.f[j]) {
                out.push((j, a.t, b.t, -1.0));
            }
        }
    }

    /// [`Scope::scan`] of `[a, b]` split at the acceleration jumps `jumps` inside
    /// it: each smooth piece is scanned between the one-sided nodes at its
    /// ends (the left limit from [`Trajectory::motion_before`] with a
    /// backward difference, the right one as usual), and both one-sided
    /// tensions at each jump are extremes to consider (`at_jumps`, as a
    /// minimum and a maximum each). Bisecting across a jump instead would
    /// go to full depth and refine brackets at every one of them.
    fn scan_across(
        &self,
        a: &Node,
        b: &Node,
        jumps: &[f64],
        out: &mut Vec<Candidate>,
        at_jumps: &mut Vec<(Extremum, bool)>,
        kin: &mut CableKinematics,
    ) {
        let (robot, traj) = (self.robot, self.traj);
        let mut left = Some(*a);
        let mut note = |t: f64, f: &[f64; MAX_CABLES]| {
            for (j, &v) in f.iter().enumerate().take(self.n) {
                let e = Extremum {
                    value_n: v,
                    t_s: t,
                    cable: j + 1,
                };
                at_jumps.push((e, true));
                at_jumps.push((e, false));
            }
        };
        for &k in jumps {
            // The left limit at k, its rate by a backward difference.
            let before = inverse_dynamics_into(robot, &traj.motion_before(k), kin)
                .ok()
                .map(|x| x.tension_n);
            let back_t = (k - FD_STEP_S).max(left.map_or(k, |l| l.t));
            let back = (back_t < k)
                .then(|| tensions_at(robot, traj, back_t, kin, &mut ActiveSet::default()))
                .flatten();
            let end = match (before, back) {
                (Some(f), Some(fb)) => {
                    note(k, &f);
                    let mut df = [0.0; MAX_CABLES];
                    for j in 0..MAX_CABLES {
                        df[j] = (f[j] - fb.tension_n[j]) / (k - back_t);
                    }
                    Some(Node { t: k, f, df })
                }
                _ => None,
            };
            if let (Some(l), Some(e)) = (left, end) {
                self.scan(&l, &e, SCAN_DEPTH, out, kin, None, ActiveSet::default());
            }
            // The right limit at k is the motion there.
            let mut guess = ActiveSet::default();
            left = tensions_at(robot, traj, k, kin, &mut guess).and_then(|x| {
                note(k, &x.tension_n);
                node(robot, traj, k, Some(x.tension_n), self.duration, kin, guess)
            });
        }
        if let Some(l) = left {
            self.scan(&l, b, SCAN_DEPTH, out, kin, None, ActiveSet::default());
        }
    }
}

/// Golden-section search for the extremum of cable `j` on `[a, b]`;
/// `sign = 1` for a minimum, `-1` for a maximum. Returns `(t, f)`.
fn refine(robot: &Robot, traj: &dyn Trajectory, j: usize, a: f64, b: f64, sign: f64) -> (f64, f64) {
    let mut kin = CableKinematics::ZERO;
    // Each evaluation warm-starts from the previous one (all in the bracket).
    let mut guess = ActiveSet::default();
    let (t, v) = golden_section_min(
        |t: f64| sign * tension_of(robot, traj, t, j, &mut kin, &mut guess),
        a,
        b,
        REFINE_ITERATIONS,
    );
    (t, sign * v)
}

/// Golden-section search for the minimum of `f` on `[a, b]` (`iterations`
/// steps, each shrinking the bracket by 0.618): returns `(t, f(t))`.
pub fn golden_section_min(
    mut f: impl FnMut(f64) -> f64,
    mut a: f64,
    mut b: f64,
    iterations: usize,
) -> (f64, f64) {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..iterations {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    if fc < fd { (c, fc) } else { (d, fd) }
}

/// Whether cable `j`'s attachment is at or above its base anchor (along
/// gravity): the robot would no longer hang from it.
fn is_above_anchor(kin: &CableKinematics, j: usize, down: &nalgebra::Vector3<f64>) -> bool {
    kin.rho_m(j).dot(down) <= 0.0
}

/// Whether the height rule "every attachment hangs below its anchor"
/// applies to `robot`: only to robots with as many cables as degrees of
/// freedom, which are suspended by necessity (their cables cannot tension
/// each other, only gravity does; the thesis' analysis, e.g. the attainable
/// regions of Sec. 5.5.1, assumes the platform below the anchors). For
/// redundant robots, including fully constrained and mixed frames with
/// anchors above and below the platform, feasibility is the tension
/// question alone.
pub fn height_rule_applies(robot: &Robot) -> bool {
    robot.cables.len() == robot.kind.dof()
}

/// Whether the tensions meet the lower bound and every cable's upper limit
/// (within [`crate::robot::LIMIT_TOLERANCE`] of the limit).
fn within_limits(robot: &Robot, ten: &Tensions, min_tension_n: f64) -> bool {
    (0..ten.n).all(|j| {
        within_lower(ten.tension_n[j], min_tension_n)
            && within_upper(ten.tension_n[j], robot.tension_limit_n(j))
    })
}

/// The outcome of [`screen`]: the sampled extremes, or the first violation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Screen {
    /// No sample violates a tension limit, is singular or above an anchor.
    pub feasible: bool,
    /// Extremes over the samples visited (all of them when `feasible`).
    pub min_tension_n: f64,
    pub max_tension_n: f64,
}

impl Screen {
    /// Ratio of the largest to the smallest tension (∞ unless feasible with
    /// a positive minimum), the objective of Sec. 6.4.2.
    pub fn tension_ratio(&self) -> f64 {
        if self.feasible && self.min_tension_n > 0.0 {
            self.max_tension_n / self.min_tension_n
        } else {
            f64::INFINITY
        }
    }
}

/// The sample indices `0..=steps` of [`verify`], coarse to fine: every
/// `2^k`-th sample first, then the ones halfway between, and so on, so that a
/// violation anywhere is usually met after a handful of evaluations.
fn coarse_to_fine(steps: usize) -> impl Iterator<Item = usize> {
    let top = (steps.max(1)).next_power_of_two();
    let levels = std::iter::successors(Some(top), |&s| (s > 1).then_some(s / 2));
    levels.flat_map(move |stride| {
        (0..=steps)
            .step_by(stride)
            .filter(move |&i| stride == top || i % (2 * stride) != 0)
    })
}

/// A fast check of `traj` for searches (regions, intermediate points): the
/// same samples, inverse dynamics and limits as [`verify`], visited coarse to
/// fine and stopped at the first violation, without refinement between
/// samples or statistics. A trajectory `verify` accepts always passes; a
/// screened trajectory that is kept must still be verified.
pub fn screen(robot: &Robot, traj: &dyn Trajectory, opts: &VerifyOptions) -> Screen {
    screen_every(robot, traj, opts, 1)
}

/// [`screen`] on every `stride`-th sample only (and the last one). Its
/// samples are a subset of [`screen`]'s, so a failure here is a failure
/// there, and its tension ratio is a lower bound of [`screen`]'s — the
/// bound a search uses to skip candidates that cannot win.
pub fn screen_every(
    robot: &Robot,
    traj: &dyn Trajectory,
    opts: &VerifyOptions,
    stride: usize,
) -> Screen {
    let duration = traj.duration_s();
    let dt = 1.0 / opts.sample_rate_hz;
    let steps = (duration / dt).ceil().max(1.0) as usize;
    let stride = stride.max(1);
    let down = robot.down();
    let height_rule = height_rule_applies(robot);
    let mut out = Screen {
        feasible: false,
        min_tension_n: f64::INFINITY,
        max_tension_n: f64::NEG_INFINITY,
    };
    let mut kin = CableKinematics::ZERO;
    for i in coarse_to_fine(steps).filter(|&i| i % stride == 0 || i == steps) {
        let motion = traj.motion((i as f64 * dt).min(duration));
        let Ok(ten) = inverse_dynamics_into(robot, &motion, &mut kin) else {
            return out;
        };
        if height_rule && (0..kin.n).any(|j| is_above_anchor(&kin, j, &down)) {
            return out;
        }
        let (_, lo) = ten.min();
        let (_, hi) = ten.max();
        out.min_tension_n = out.min_tension_n.min(lo);
        out.max_tension_n = out.max_tension_n.max(hi);
        if !within_limits(robot, &ten, opts.min_tension_n) {
            return out;
        }
    }
    out.feasible = true;
    out
}

/// A bracket to refine: cable, interval, `+1` minimum / `−1` maximum.
type Candidate = (usize, f64, f64, f64);

/// Verify `traj` on `robot`. `on_sample` sees every sample in time order
/// (for writing tables); refinement points are not passed to it.
pub fn verify(
    robot: &Robot,
    traj: &dyn Trajectory,
    opts: &VerifyOptions,
    on_sample: impl FnMut(&Sample),
) -> Verification {
    verify_classified(robot, traj, opts, true, on_sample)
}

/// [`verify`] without classifying each sample against the static workspace
/// (one tension solve per sample instead of two): the same feasibility
/// verdict, extrema and limits; `fraction_outside_static` is 0 and every
/// sample's `outside_static_workspace` false. For checks that do not report
/// the static workspace (the runner's supervisor).
pub fn verify_dynamics(
    robot: &Robot,
    traj: &dyn Trajectory,
    opts: &VerifyOptions,
    on_sample: impl FnMut(&Sample),
) -> Verification {
    verify_classified(robot, traj, opts, false, on_sample)
}

/// What every part of one verification shares: the robot, the trajectory
/// and its sample grid.
struct Grid<'a> {
    robot: &'a Robot,
    traj: &'a dyn Trajectory,
    duration: f64,
    dt: f64,
    /// The last sample index (samples `0..=steps`).
    steps: usize,
    classify_static: bool,
    segments: &'a [crate::trajectory::Segment],
}

impl Grid<'_> {
    /// The segment holding `t` (its last segment starting at or before it).
    fn segment_at(&self, t: f64) -> usize {
        self.segments
            .iter()
            .rposition(|s| s.start_s <= t + 1e-12)
            .unwrap_or(0)
    }
}

/// The result of verifying the samples `lo..=hi` of a [`Grid`] (and the
/// intervals ending at them): the extremes over the samples, and the
/// refined extrema of its brackets, kept apart because [`merge`] applies
/// all the samples' values before any refined one (as one pass over the
/// whole grid does).
struct Part {
    min: Extremum,
    max: Extremum,
    seg_min: Vec<Extremum>,
    speed_max: f64,
    accel_max: f64,
    outside: usize,
    singular: Option<SingularAt>,
    above_anchor: Option<AboveAnchor>,
    over_limit: Option<OverLimit>,
    /// Refined brackets in time order: the extremum and whether it is a minimum.
    refined: Vec<(Extremum, bool)>,
}

const UNSET_MIN: Extremum = Extremum {
    value_n: f64::INFINITY,
    t_s: 0.0,
    cable: 1,
};

/// Verify the samples `lo..=hi` of `grid`, and the intervals between them
/// and from sample `lo − 1` (evaluated, not counted), so that consecutive
/// ranges cover every sample and every interval once. The grid's motions
/// are evaluated in the same blocks (anchored at multiples of
/// [`GRID_BLOCK`]) whatever the range, so a range's samples are the same
/// bit for bit as in a single pass.
fn verify_range(grid: &Grid, lo: usize, hi: usize, on_sample: &mut impl FnMut(&Sample)) -> Part {
    let (robot, traj, duration, dt, steps) =
        (grid.robot, grid.traj, grid.duration, grid.dt, grid.steps);
    let n = robot.cables.len();
    let down = robot.down();
    let height_rule = height_rule_applies(robot);
    let rated = rates_analytic(robot);
    let scope = Scope {
        robot,
        traj,
        rated,
        n,
        duration,
    };
    let mut part = Part {
        min: UNSET_MIN,
        max: Extremum {
            value_n: f64::NEG_INFINITY,
            t_s: 0.0,
            cable: 1,
        },
        seg_min: vec![UNSET_MIN; grid.segments.len().max(1)],
        speed_max: 0.0,
        accel_max: 0.0,
        outside: 0,
        singular: None,
        above_anchor: None,
        over_limit: None,
        refined: Vec::new(),
    };
    let mut candidates: Vec<Candidate> = Vec::new();
    let mut prev: Option<Node> = None;
    // One-sided tensions at the trajectory's acceleration jumps.
    let mut at_jumps: Vec<(Extremum, bool)> = Vec::new();

    // One sample value, updated in place (a sample is over a kilobyte).
    let mut sample = Sample {
        t_s: 0.0,
        motion: traj.motion(0.0),
        kin: CableKinematics::ZERO,
        tensions: None,
        outside_static_workspace: false,
    };
    // The sample grid's motions a block at a time (by a recurrence where
    // the family has one, `Trajectory::motions_on_grid`).
    let mut block = [sample.motion; GRID_BLOCK];
    // On the same grid shifted: the rates' difference partners (for the
    // analytic rates) and the midpoints of the intervals ending at each
    // sample.
    let mut partners = block;
    let mut midpoints = block;
    // The midpoints' tensions a block at a time across SIMD lanes, for
    // the robots `square_block` computes (the same bits as one at a time).
    let mut mid_block = square_block::applies(robot).then(|| Box::new(SampleBlock::new()));
    // Where the rates are analytic, the samples themselves a block at a
    // time too: their motions, the rates' partners and steps, and the
    // tensions, static verdicts and rates (`tensions_with_rate`'s bits).
    let mut main_block = rated.then(|| Box::new(SampleBlock::new()));
    let mut mains = block;
    let mut laters = block;
    let mut steps_s = [0.0; GRID_BLOCK];
    let lower = grid.classify_static.then_some(0.0);
    // The kinematics of evaluations between samples (rates, midpoints).
    let mut scratch = CableKinematics::ZERO;
    let first = lo.saturating_sub(1);
    // A redundant robot's distributions start from the previous sample's
    // active sets (`warm`), the chain restarting cold at every
    // [`chain_start`]; a range that begins elsewhere first runs the chain
    // from the last restart (tensions only), so that its samples are the
    // single pass' bit for bit.
    let mut warm = Warm::default();
    let from = if n > robot.kind.dof() {
        chain_start(first)
    } else {
        first
    };
    for i in from..=hi {
        let (_, t) = sample_time(i, dt, duration);
        if i % GRID_BLOCK == 0 || i == from {
            let start = i - i % GRID_BLOCK;
            let k = GRID_BLOCK.min(steps + 1 - start);
            traj.motions_on_grid(dt, start, &mut block[..k]);
            if rated {
                traj.motions_on_shifted_grid(dt, start, FD_STEP_S, &mut partners[..k]);
            }
            traj.motions_on_shifted_grid(dt, start, -0.5 * dt, &mut midpoints[..k]);
            if let Some(b) = &mut mid_block {
                inverse_dynamics_block(robot, &midpoints[..k], b);
            }
            if let Some(b) = &mut main_block {
                for q in 0..k {
                    let (at, t) = sample_time(start + q, dt, duration);
                    mains[q] = if at > duration {
                        traj.motion(t)
                    } else {
                        block[q]
                    };
                    // The motion at the difference partner only.
                    let th = partner(t, duration);
                    laters[q] = if th > t && at == t {
                        partners[q]
                    } else {
                        traj.motion(th)
                    };
                    steps_s[q] = th - t;
                }
                let request = RateRequest {
                    later: &laters[..k],
                    dt_s: &steps_s[..k],
                    static_lower: lower,
                };
                inverse_dynamics_rates_block(robot, &mains[..k], &request, b);
            }
        }
        sample.t_s = t;
        let q = i % GRID_BLOCK;
        sample.motion = if main_block.is_some() {
            mains[q]
        } else if i as f64 * dt > duration {
            traj.motion(t)
        } else {
            block[q]
        };
        let motion = sample.motion;
        // The static check from the same elimination as the tensions.
        // With the rates where they are analytic (`rated`).
        let (ten, outside_static, rate) = if let Some(b) = &main_block {
            b.kinematics_into(q, &mut sample.kin);
            (b.tensions(q, &motion).ok(), !b.held(q), b.tension_rate(q))
        } else {
            cable_kinematics_into(robot, &motion, &mut sample.kin);
            let kin = &sample.kin;
            if chain_start(i) == i {
                warm = Warm::default();
            }
            if grid.classify_static {
                let (ten, held) = tensions_and_static_warm(robot, kin, &motion, 0.0, &mut warm);
                (ten.ok(), !held, None)
            } else {
                let ten = tensions_warm(robot, kin, &motion, &mut warm.motion);
                (ten.ok(), false, None)
            }
        };
        let kin = &sample.kin;
        if i < first {
            continue;
        }
        let guess = warm.motion;
        let node_at = |f: [f64; MAX_CABLES], scratch: &mut CableKinematics| match rate {
            Some(df) => Some(Node { t, f, df }),
            None => node(robot, traj, t, Some(f), duration, scratch, guess),
        };
        if i < lo {
            // The previous range's last sample: only the start of the
            // interval to `lo`.
            prev = ten.and_then(|x| node_at(x.tension_n, &mut scratch));
            continue;
        }
        part.outside += outside_static as usize;
        for j in 0..n {
            part.speed_max = part.speed_max.max(kin.rate_mps[j].abs());
            part.accel_max = part.accel_max.max(kin.accel_mps2[j].abs());
            if height_rule && part.above_anchor.is_none() && is_above_anchor(kin, j, &down) {
                let p = motion.pose.position_m;
                part.above_anchor = Some(AboveAnchor {
                    t_s: t,
                    cable: j + 1,
                    position_m: [p.x, p.y, p.z],
                });
            }
        }
        sample.tensions = ten;
        sample.outside_static_workspace = outside_static;
        on_sample(&sample);
        let Some(ten) = ten else {
            if part.singular.is_none() {
                let p = motion.pose.position_m;
                let pivot_ratio = crate::dynamics::inverse_dynamics(robot, &motion)
                    .err()
                    .map_or(0.0, |e| e.pivot_ratio);
                part.singular = Some(SingularAt {
                    t_s: t,
                    position_m: [p.x, p.y, p.z],
                    pivot_ratio,
                });
            }
            prev = None;
            continue;
        };
        let f = ten.tension_n;
        let seg = grid.segment_at(t);
        for j in 0..n {
            let e = Extremum {
                value_n: f[j],
                t_s: t,
                cable: j + 1,
            };
            if f[j] < part.seg_min[seg].value_n {
                part.seg_min[seg] = e;
            }
            if f[j] < part.min.value_n {
                part.min = e;
            }
            part.over_limit = OverLimit::worst(part.over_limit, e, robot.tension_limit_n(j));
            if f[j] > part.max.value_n {
                part.max = e;
            }
        }
        let cur = node_at(f, &mut scratch);
        if let (Some(a), Some(b)) = (prev, cur) {
            let jumps = traj.acceleration_jumps(a.t, b.t);
            if jumps.is_empty() {
                // On the grid unless the last sample is clamped to the end.
                let mut guess = guess;
                let mid = (i as f64 * dt == t).then(|| {
                    let (k, m) = (i % GRID_BLOCK, &midpoints[i % GRID_BLOCK]);
                    match &mid_block {
                        Some(b) => b.tensions(k, m).ok(),
                        None => inverse_dynamics_warm(robot, m, &mut scratch, &mut guess).ok(),
                    }
                    .map(|x| x.tension_n)
                });
                let s = &mut scratch;
                scope.scan(&a, &b, SCAN_DEPTH, &mut candidates, s, mid, guess);
            } else {
                scope.scan_across(&a, &b, jumps, &mut candidates, &mut at_jumps, &mut scratch);
            }
        }
        prev = cur;
    }
    part.refined = candidates
        .iter()
        .map(|&(j, a, b, sign)| {
            let (t, v) = refine(robot, traj, j, a, b, sign);
            let e = Extremum {
                value_n: v,
                t_s: t,
                cable: j + 1,
            };
            (e, sign > 0.0)
        })
        .collect();
    part.refined.extend(at_jumps);
    part
}

/// The verification of the whole grid from its ranges' parts, in time
/// order: every value of a single pass, the same bit for bit (ties go to
/// the earliest sample, then to the earliest refined bracket, as there).
fn merge(grid: &Grid, opts: &VerifyOptions, parts: Vec<Part>) -> Verification {
    let (robot, traj, duration, steps) = (grid.robot, grid.traj, grid.duration, grid.steps);
    let mut parts = parts.into_iter();
    let mut all = parts.next().expect("at least one range");
    let mut refined = std::mem::take(&mut all.refined);
    for p in parts {
        if p.min.value_n < all.min.value_n {
            all.min = p.min;
        }
        if p.max.value_n > all.max.value_n {
            all.max = p.max;
        }
        for (s, e) in all.seg_min.iter_mut().zip(&p.seg_min) {
            if e.value_n < s.value_n {
                *s = *e;
            }
        }
        all.speed_max = all.speed_max.max(p.speed_max);
        all.accel_max = all.accel_max.max(p.accel_max);
        all.outside += p.outside;
        all.singular = all.singular.or(p.singular);
        all.above_anchor = all.above_anchor.or(p.above_anchor);
        all.over_limit = match (all.over_limit, p.over_limit) {
            (Some(a), Some(b)) if b.tension.value_n - b.limit_n > a.tension.value_n - a.limit_n => {
                Some(b)
            }
            (a, b) => a.or(b),
        };
        refined.extend(p.refined);
    }
    let Part {
        mut min,
        mut max,
        mut seg_min,
        speed_max,
        accel_max,
        outside,
        singular,
        above_anchor,
        mut over_limit,
        ..
    } = all;
    for (e, is_min) in refined {
        if !is_min && e.value_n.is_finite() {
            let j = e.cable - 1;
            over_limit = OverLimit::worst(over_limit, e, robot.tension_limit_n(j));
        }
        if !e.value_n.is_finite() {
            continue;
        }
        if is_min {
            if e.value_n < min.value_n {
                min = e;
            }
            let s = grid.segment_at(e.t_s);
            if e.value_n < seg_min[s].value_n {
                seg_min[s] = e;
            }
        } else if e.value_n > max.value_n {
            max = e;
        }
    }
    // Segment minima also see the exact boundary of each segment.
    let mut scratch = CableKinematics::ZERO;
    for (s, seg) in grid.segments.iter().enumerate() {
        for t in [seg.start_s, (seg.start_s + seg.duration_s).min(duration)] {
            if let Some(ten) = tensions_at(robot, traj, t, &mut scratch, &mut ActiveSet::default())
            {
                let (j, v) = ten.min();
                if v < seg_min[s].value_n {
                    seg_min[s] = Extremum {
                        value_n: v,
                        t_s: t,
                        cable: j + 1,
                    };
                }
            }
        }
    }

    let feasible = singular.is_none()
        && above_anchor.is_none()
        && over_limit.is_none()
        && within_lower(min.value_n, opts.min_tension_n);
    Verification {
        feasible,
        duration_s: duration,
        sample_rate_hz: opts.sample_rate_hz,
        samples: steps + 1,
        min_tension: min,
        max_tension: max,
        cable_speed_max_mps: speed_max,
        cable_accel_max_mps2: accel_max,
        fraction_outside_static: outside as f64 / (steps + 1) as f64,
        segments: grid
            .segments
            .iter()
            .zip(seg_min)
            .map(|(s, m)| SegmentCheck {
                kind: s.kind.clone(),
                start_s: s.start_s,
                duration_s: s.duration_s,
                min_tension: m,
            })
            .collect(),
        singular,
        above_anchor,
        over_limit,
        min_tension_limit_n: opts.min_tension_n,
        max_tension_limit_n: robot.max_tension_n,
    }
}

/// The grid of `traj` at `opts`' sample rate.
fn grid<'a>(
    robot: &'a Robot,
    traj: &'a dyn Trajectory,
    opts: &VerifyOptions,
    classify_static: bool,
    segments: &'a [crate::trajectory::Segment],
) -> Grid<'a> {
    let duration = traj.duration_s();
    let dt = 1.0 / opts.sample_rate_hz;
    Grid {
        robot,
        traj,
        duration,
        dt,
        steps: (duration / dt).ceil().max(1.0) as usize,
        classify_static,
        segments,
    }
}

fn verify_classified(
    robot: &Robot,
    traj: &dyn Trajectory,
    opts: &VerifyOptions,
    classify_static: bool,
    mut on_sample: impl FnMut(&Sample),
) -> Verification {
    let segments = traj.segments();
    let grid = grid(robot, traj, opts, classify_static, &segments);
    let part = verify_range(&grid, 0, grid.steps, &mut on_sample);
    merge(&grid, opts, vec![part])
}

/// Samples per range of [`verify_parallel`] at least (shorter plans are
/// verified in one pass: splitting them would not pay).
const MIN_RANGE_SAMPLES: usize = 4 * GRID_BLOCK;

/// [`verify`] (`classify_static`) or [`verify_dynamics`] split into
/// consecutive ranges of the sample grid verified in parallel (rayon):
/// the same [`Verification`], bit for bit, whatever the split. Each range
/// starts its own observer state with `new_state` and passes it its samples
/// in time order through `on_sample`; the states are returned in time
/// order, for the caller to merge (the first violation is in the first
/// state that has one).
pub fn verify_parallel<S: Send>(
    robot: &Robot,
    traj: &dyn Trajectory,
    opts: &VerifyOptions,
    classify_static: bool,
    new_state: impl Fn() -> S + Sync,
    on_sample: impl Fn(&mut S, &Sample) + Sync,
) -> (Verification, Vec<S>) {
    let samples = (traj.duration_s() * opts.sample_rate_hz).ceil().max(1.0) as usize + 1;
    // Multiples of the grid's blocks: each range starts a warm-start chain.
    let len = samples
        .div_ceil(4 * rayon::current_num_threads())
        .max(MIN_RANGE_SAMPLES)
        .next_multiple_of(GRID_BLOCK);
    verify_in_ranges(
        robot,
        traj,
        opts,
        classify_static,
        len,
        new_state,
        on_sample,
    )
}

/// [`verify_parallel`] in ranges of `len` samples (the last one shorter).
fn verify_in_ranges<S: Send>(
    robot: &Robot,
    traj: &dyn Trajectory,
    opts: &VerifyOptions,
    classify_static: bool,
    len: usize,
    new_state: impl Fn() -> S + Sync,
    on_sample: impl Fn(&mut S, &Sample) + Sync,
) -> (Verification, Vec<S>) {
    use rayon::prelude::*;
    let segments = traj.segments();
    let grid = grid(robot, traj, opts, classify_static, &segments);
    let samples = grid.steps + 1;
    let len = len.max(1);
    let (parts, states): (Vec<Part>, Vec<S>) = (0..samples.div_ceil(len))
        .into_par_iter()
        .map(|r| {
            let (lo, hi) = (r * len, ((r + 1) * len).min(samples) - 1);
            let mut state = new_state();
            let part = verify_range(&grid, lo, hi, &mut |s| on_sample(&mut state, s));
            (part, state)
        })
        .unzip();
    (merge(&grid, opts, parts), states)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Verification split into ranges gives the single pass' answer bit
    /// for bit (every field, ties included), and each range's observer sees
    /// its samples in time order, together every sample once: periodic
    /// motions of the 3- and 6-DOF robots and of a redundant one, feasible
    /// and not (negative tensions, a tension limit, above the anchors), a
    /// piecewise sequence of segments with rests, at sample counts that
    /// split unevenly and across the grid's blocks.
    #[test]
    fn ranges_verify_as_one_pass() {
        use crate::motion::Pose;
        use crate::trajectory::{Periodic, Piece, Piecewise, Rest, periodic};
        use nalgebra::{UnitQuaternion, Vector3};
        use std::sync::Arc;
        let ellipse = |center: Vector3<f64>, a: f64, w: f64, cycles: f64| {
            let (c, s) = periodic::ellipse(a, 0.6 * a, 0.5, 0.3 * a);
            Periodic {
                center_m: center,
                cos_m: c,
                sin_m: s,
                omega_rps: w,
                cycles,
                orientation: crate::quat::from_tilt_torsion(0.2, 0.1, 0.0),
            }
        };
        let mut limited = Robot::laval_3dof();
        limited.max_tension_n = 1.5;
        let mut four = Robot::laval_3dof();
        four.cables.push(crate::robot::Cable::new(
            Vector3::new(0.3, 0.3, 0.1),
            Vector3::zeros(),
        ));
        let mut four_limited = four.clone();
        four_limited.max_tension_n = 0.5;
        let c3 = Vector3::new(0.0, 0.0, -1.2);
        let swing = ellipse(c3, 0.5, 2.86, 1.7);
        let sequence = Piecewise::new(vec![
            Piece {
                kind: "rest".into(),
                trajectory: Arc::new(Rest {
                    pose: Pose::at(c3 + swing.cos_m),
                    duration_s: 0.3337,
                }),
                local_start_s: 0.0,
                duration_s: 0.3337,
            },
            Piece {
                kind: "periodic".into(),
                trajectory: Arc::new(swing),
                local_start_s: 0.0,
                duration_s: swing.duration_s(),
            },
        ])
        .unwrap();
        let mut flat = ellipse(c3, 0.9, 2.86, 1.3);
        flat.orientation = UnitQuaternion::identity();
        let cases: Vec<(Robot, Box<dyn Trajectory>)> = vec![
            (Robot::laval_3dof(), Box::new(ellipse(c3, 0.6, 2.86, 2.2))),
            (Robot::laval_3dof(), Box::new(flat)),
            (limited, Box::new(ellipse(c3, 0.6, 2.86, 1.1))),
            (Robot::laval_3dof(), Box::new(ellipse(c3, 1.5, 2.0, 0.9))),
            (Robot::laval_3dof(), Box::new(sequence)),
            (
                Robot::laval_6dof(0.035),
                Box::new(ellipse(Vector3::new(0.0, 0.0, -1.5), 0.8, 2.56, 1.4)),
            ),
            (four.clone(), Box::new(ellipse(c3, 0.4, 2.5, 1.2))),
            // Redundant with cables held at a bound, and with no
            // distribution in range (the warm-started active sets matter).
            (four_limited, Box::new(ellipse(c3, 0.6, 2.86, 1.1))),
            (four, Box::new(ellipse(c3, 1.5, 2.0, 0.9))),
        ];
        let opts = VerifyOptions {
            sample_rate_hz: 997.0,
            min_tension_n: 0.01,
        };
        let mut verdicts = [0, 0];
        for (robot, traj) in &cases {
            for classify in [true, false] {
                let mut times = Vec::new();
                let one =
                    verify_classified(robot, traj.as_ref(), &opts, classify, |s| times.push(s.t_s));
                verdicts[one.feasible as usize] += 1;
                for len in [1, 2, 63, 64, 100, 1000, usize::MAX] {
                    let (split, parts) = verify_in_ranges(
                        robot,
                        traj.as_ref(),
                        &opts,
                        classify,
                        len,
                        Vec::new,
                        |v: &mut Vec<f64>, s| v.push(s.t_s),
                    );
                    assert_eq!(split, one, "ranges of {len}");
                    assert_eq!(parts.len(), times.len().div_ceil(len));
                    assert_eq!(parts.concat(), times, "ranges of {len}");
                }
            }
        }
        // Both verdicts are exercised.
        assert!(verdicts[0] >= 4 && verdicts[1] >= 4, "{verdicts:?}");
    }

    #[test]
    fn coarse_to_fine_visits_every_sample_once() {
        for steps in [1, 2, 7, 64, 1000, 1025] {
            let mut seen: Vec<usize> = coarse_to_fine(steps).collect();
            assert_eq!(seen[0], 0);
            seen.sort_unstable();
            assert_eq!(seen, (0..=steps).collect::<Vec<_>>());
        }
    }
}
