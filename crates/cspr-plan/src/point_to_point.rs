//! Planning a point-to-point trajectory (thesis Ch. 5–6): a leg per pair of
//! consecutive points at the natural frequency of its mid-height (or the
//! spec's override), the rest point before the last target (Eq. 5.27), and
//! intermediate points where a target cannot be reached directly
//! (Sec. 5.5.1, 6.4.2).
//!
//! Legs are planned one at a time from the first point, as in the thesis:
//! the acceleration each leg carries in is fixed by the legs before it
//! (Eq. 5.26). Candidate intermediate points are screened with
//! [`cspr_core::feasibility::screen`] in parallel; the whole plan is then
//! verified by `verify` like any other trajectory.

use crate::budget::{Spent, Work};
use crate::document::{LegDoc, PointDoc, PointToPointDoc, TrajectoryDoc};
use crate::family::{Documents, Guarantee, Prepared, check_below_anchors};
use crate::spec::{LegTiming, PointSearch, PointToPointSpec, Spec, SpecError, TargetSpec};
use crate::swing::{Arrival, search_chain};
use crate::view::{Marker, MarkerKind};
use cspr_core::Trajectory;
use cspr_core::basis;
use cspr_core::dynamics::is_statically_feasible;
use cspr_core::feasibility::{Verification, VerifyOptions, screen, screen_every};
use cspr_core::quat;
use cspr_core::trajectory::point_to_point::natural_frequency_rps;
use cspr_core::trajectory::{Leg, PointToPoint};
use cspr_core::{PlatformKind, Pose, Robot};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde_json::json;

/// Where a planned point comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PointOrigin {
    /// Target `index` of the spec (0-based).
    Target(usize),
    /// Inserted because the next target could not be reached directly.
    Intermediate,
    /// Inserted before the last target so the final acceleration is zero.
    Rest,
    /// Swing point `n` (1-based over the plan) of a chain that pumps the
    /// platform out to a target no single inserted point reaches
    /// ([`crate::swing`]).
    Swing(usize),
}

impl PointOrigin {
    pub fn name(self) -> &'static str {
        match self {
            PointOrigin::Target(_) => "target",
            PointOrigin::Intermediate => "intermediate",
            PointOrigin::Rest => "rest",
            PointOrigin::Swing(_) => "swing",
        }
    }
}

/// How a leg's frequency was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Frequency {
    /// Natural frequency at the mid-height (Eq. 5.30/6.30).
    Natural,
    /// The spec's `omega_rad_s` / `duration_s`.
    Override,
    /// Chosen by the rest-point search (the two last legs need different
    /// frequencies, Eq. 5.22: `h ≠ 1`).
    Searched,
    /// A point was inserted into a leg with the spec's `omega_rad_s` /
    /// `duration_s`: the two legs' frequencies (natural, or searched for a
    /// rest point) scaled so that together they take the target's time.
    Fitted,
}

impl Frequency {
    pub fn name(self) -> &'static str {
        match self {
            Frequency::Natural => "natural",
            Frequency::Override => "override",
            Frequency::Searched => "search",
            Frequency::Fitted => "fitted",
        }
    }
}

/// One planned point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedPoint {
    pub pose: Pose,
    pub origin: PointOrigin,
}

/// One planned leg, from `points[k]` to `points[k + 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedLeg {
    pub leg: Leg,
    pub frequency: Frequency,
    /// The leg's minimum-tension margin [N].
    pub min_tension_n: f64,
}

/// A planned point-to-point trajectory, before verification.
#[derive(Debug, Clone, PartialEq)]
pub struct PointToPointPlan {
    pub points: Vec<PlannedPoint>,
    pub legs: Vec<PlannedLeg>,
    /// Targets that could not be reached, rest points not found.
    pub problems: Vec<String>,
    /// The chains of swings inserted, one per target that needed one.
    pub swings: Vec<SwingRecord>,
}

/// A chain of swings inserted before a target ([`crate::swing`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingRecord {
    /// The target (1-based, as in the spec's `points`).
    pub target: usize,
    /// Swing points inserted.
    pub swings: usize,
    /// Number of its first swing point (swing points are numbered
    /// S1, S2, … over the whole plan).
    pub first_swing: usize,
    pub legs_screened: usize,
    /// Screened minimum tension over the chain [N].
    pub min_tension_n: f64,
    /// The chain's duration from the point before it to the target [s].
    pub duration_s: f64,
    /// The chain ends with a rest point (the plan's last target).
    pub ends_at_rest: bool,
}

impl PointToPointPlan {
    pub fn trajectory(&self) -> PointToPoint {
        PointToPoint::new(self.legs.iter().map(|l| l.leg).collect())
    }
}

/// Two legs through a candidate point, screened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairScore {
    pub first: Leg,
    pub second: Leg,
    /// Ratio of the largest to the smallest tension over both legs
    /// (the objective of Sec. 6.4.2); ∞ when infeasible.
    pub ratio: f64,
    pub min_tension_n: f64,
}

pub(crate) fn screen_opts(search: &PointSearch, min_tension_n: f64) -> VerifyOptions {
    VerifyOptions {
        sample_rate_hz: search.sample_rate_hz,
        min_tension_n,
    }
}

/// Screen two consecutive legs; the second starts with the first's end
/// acceleration. `None` unless both pass.
pub fn screen_pair(
    robot: &Robot,
    first: Leg,
    end: Pose,
    omega_second: f64,
    opts: &VerifyOptions,
) -> Option<PairScore> {
    screen_pair_every(
        robot,
        first,
        end,
        omega_second,
        opts,
        1,
        &Work::new(u64::MAX),
    )
}

/// [`screen_pair`] on every `stride`-th sample (see [`screen_every`]), each
/// leg charged to `work` before it is screened (`None` once it is spent).
fn screen_pair_every(
    robot: &Robot,
    first: Leg,
    end: Pose,
    omega_second: f64,
    opts: &VerifyOptions,
    stride: usize,
    work: &Work,
) -> Option<PairScore> {
    let rate = opts.sample_rate_hz;
    if !work.charge(first.duration_s(), rate, stride) {
        return None;
    }
    let a = screen_every(robot, &first, opts, stride);
    if !a.feasible {
        return None;
    }
    let second = Leg::new(first.end, end, omega_second, first.end_accel_mps2());
    if !work.charge(second.duration_s(), rate, stride) {
        return None;
    }
    let b = screen_every(robot, &second, opts, stride);
    if !b.feasible {
        return None;
    }
    let (lo, hi) = (
        a.min_tension_n.min(b.min_tension_n),
        a.max_tension_n.max(b.max_tension_n),
    );
    Some(PairScore {
        first,
        second,
        ratio: if lo > 0.0 { hi / lo } else { f64::INFINITY },
        min_tension_n: lo,
    })
}

/// Coarse pass stride of [`best_pair`] (every 8th screening sample).
const COARSE_STRIDE: usize = 8;

/// The candidate whose two legs pass the screen with the lowest tension
/// ratio (ties: the lowest index), exactly as screening every candidate
/// fully would find, but faster: a parallel coarse pass on every
/// [`COARSE_STRIDE`]-th sample rejects most candidates and bounds the
/// ratio of the others from below; they are then screened fully in order of
/// their bounds until no bound can beat the best ratio found.
/// `legs(c)` gives a candidate's first leg, the end pose and the second
/// leg's frequency. Every screen is charged to `work`; [`Spent`] once it ran
/// out (whichever thread's screen found it).
pub fn best_pair<C: Sync>(
    robot: &Robot,
    cands: &[C],
    legs: impl Fn(&C) -> Option<(Leg, Pose, f64)> + Sync,
    opts: &VerifyOptions,
    work: &Work,
) -> Result<Option<(usize, PairScore)>, Spent> {
    let mut bounds: Vec<(f64, usize)> = cands
        .par_iter()
        .enumerate()
        .filter_map(|(i, c)| {
            let (first, end, w2) = legs(c)?;
            screen_pair_every(robot, first, end, w2, opts, COARSE_STRIDE, work)
                .map(|s| (s.ratio, i))
        })
        .collect();
    work.check()?;
    bounds.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let chunk = 4 * rayon::current_num_threads().max(1);
    let mut best: Option<(usize, PairScore)> = None;
    for group in bounds.chunks(chunk) {
        if best.is_some_and(|(_, b)| group[0].0 > b.ratio) {
            break;
        }
        let found: Vec<(usize, PairScore)> = group
            .par_iter()
            .filter_map(|&(_, i)| {
                let (first, end, w2) = legs(&cands[i])?;
                screen_pair_every(robot, first, end, w2, opts, 1, work).map(|s| (i, s))
            })
            .collect();
        work.check()?;
        for (i, s) in found {
            let better = match &best {
                None => true,
                Some((bi, b)) => s.ratio < b.ratio || (s.ratio == b.ratio && i < *bi),
            };
            if better {
                best = Some((i, s));
            }
        }
    }
    Ok(best)
}

/// The natural frequency of a leg between heights `z_a` and `z_b`, `None`
/// where there is none (searches skip such candidates).
pub fn natural_omega_opt(robot: &Robot, z_a: f64, z_b: f64) -> Option<f64> {
    natural_frequency_rps(robot, 0.5 * (z_a + z_b)).ok()
}

/// The natural frequency of a leg between heights `z_a` and `z_b`.
pub fn natural_omega(robot: &Robot, z_a: f64, z_b: f64, path: &str) -> Result<f64, SpecError> {
    natural_frequency_rps(robot, 0.5 * (z_a + z_b)).map_err(|e| SpecError {
        path: path.into(),
        message: format!(
            "no natural frequency for the leg into this point ({e}) at mid-height {:.3} m; \
             set `omega_rad_s` or `duration_s` on this point",
            0.5 * (z_a + z_b)
        ),
    })
}

fn leg_omega(
    robot: &Robot,
    from: &Pose,
    target: &TargetSpec,
    path: &str,
) -> Result<(f64, Frequency), SpecError> {
    match target.timing {
        LegTiming::Omega(w) => Ok((w, Frequency::Override)),
        LegTiming::Natural => Ok((
            natural_omega(robot, from.position_m.z, target.pose.position_m.z, path)?,
            Frequency::Natural,
        )),
    }
}

/// The orientation of a searched point at `(x, y)` with tilt `θ`: tilt axis
/// along the position, `φ = atan2(y, x)`, no torsion (Sec. 6.4.2). Point
/// masses keep the identity.
pub fn searched_orientation(
    robot: &Robot,
    x: f64,
    y: f64,
    tilt: f64,
) -> nalgebra::UnitQuaternion<f64> {
    if robot.kind == PlatformKind::PointMass || tilt == 0.0 {
        nalgebra::UnitQuaternion::identity()
    } else {
        quat::from_tilt_torsion(y.atan2(x), tilt, 0.0)
    }
}

/// Evenly spaced values from `lo` to `hi` (one value: `lo`).
pub fn linspace(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> + Clone {
    let step = if n > 1 {
        (hi - lo) / (n - 1) as f64
    } else {
        0.0
    };
    (0..n).map(move |i| lo + step * i as f64)
}

/// The horizontal search window: the base anchors' centroid ± 1.2 times
/// their largest horizontal distance from it.
pub fn search_window(robot: &Robot) -> ([f64; 2], [f64; 2]) {
    let n = robot.cables.len() as f64;
    let c = robot.cables.iter().map(|c| c.base_m).sum::<Vector3<f64>>() / n;
    let r = robot
        .cables
        .iter()
        .map(|k| (k.base_m.x - c.x).hypot(k.base_m.y - c.y))
        .fold(0.0, f64::max)
        * 1.2;
    ([c.x - r, c.x + r], [c.y - r, c.y + r])
}

/// The candidate intermediate poses at height `z`: an `n_x × n_y × n_θ`
/// grid over the search window and tilts `0..=tilt_max` (Sec. 6.4.2).
pub fn candidate_grid(robot: &Robot, search: &PointSearch, z: f64) -> Vec<Pose> {
    let (wx, wy) = search_window(robot);
    grid_in(robot, search, z, wx, wy, search.grid[2])
}

/// Tilts a swing chain's candidates take (at most; the chain search
/// extends each of its states by every candidate).
const SWING_TILTS: usize = 3;

/// The candidate swing points of a chain from `from` to `to`
/// ([`crate::swing`]): the `n_x × n_y` grid of `search` over the anchors'
/// centroid ± max(1.2 × their radius, 1.25 × the farthest end's horizontal
/// distance), at the heights tried for an intermediate point (the ends'
/// mid-height and ±0.1 m, or the spec's `heights_m`), with at most
/// [`SWING_TILTS`] tilts.
pub fn candidate_window_grid(
    robot: &Robot,
    search: &PointSearch,
    from: &Pose,
    to: &Pose,
) -> Vec<Pose> {
    let (wx, wy) = search_window(robot);
    let c = nalgebra::Vector2::new(0.5 * (wx[0] + wx[1]), 0.5 * (wy[0] + wy[1]));
    let far = [from, to]
        .iter()
        .map(|p| (p.position_m.xy() - c).norm())
        .fold(0.0, f64::max);
    let r = (0.5 * (wx[1] - wx[0])).max(1.25 * far);
    let (wx, wy) = ([c.x - r, c.x + r], [c.y - r, c.y + r]);
    let (za, zb) = (from.position_m.z, to.position_m.z);
    heights(search, za, zb, &[0.0, -0.1, 0.1])
        .into_iter()
        .flat_map(|z| grid_in(robot, search, z, wx, wy, search.grid[2].min(SWING_TILTS)))
        .collect()
}

/// An `n_x × n_y × n_tilt` grid of poses at height `z` over `wx × wy`.
fn grid_in(
    robot: &Robot,
    search: &PointSearch,
    z: f64,
    wx: [f64; 2],
    wy: [f64; 2],
    nt: usize,
) -> Vec<Pose> {
    let [nx, ny, _] = search.grid;
    let nt = if robot.kind == PlatformKind::PointMass {
        1
    } else {
        nt
    };
    let mut out = Vec::with_capacity(nx * ny * nt);
    for x in linspace(wx[0], wx[1], nx) {
        for y in linspace(wy[0], wy[1], ny) {
            for t in linspace(0.0, search.tilt_max_rad, nt) {
                out.push(Pose {
                    position_m: Vector3::new(x, y, z),
                    orientation: searched_orientation(robot, x, y, t),
                });
            }
        }
    }
    out
}

/// The best (lowest tension ratio, then lowest index) of `candidates` as an
/// intermediate point between `from` (carrying `accel`) and `to`, both legs
/// at their natural frequencies. Screens in parallel, charging `work`.
pub fn best_intermediate(
    robot: &Robot,
    from: &Pose,
    accel: &Vector3<f64>,
    to: &Pose,
    candidates: &[Pose],
    opts: &VerifyOptions,
    work: &Work,
) -> Result<Option<(usize, PairScore)>, Spent> {
    best_intermediate_within(robot, from, accel, to, candidates, opts, None, work)
}

/// Scale the frequencies `(ω_a, ω_b)` of two legs so that together they
/// last `total_s` (`π/ω_a + π/ω_b = T`, the ratio of the two kept); `None`
/// leaves them as they are.
pub fn fit_duration(w_a: f64, w_b: f64, total_s: Option<f64>) -> (f64, f64) {
    match total_s {
        Some(t) => {
            let k = (basis::segment_duration_s(w_a) + basis::segment_duration_s(w_b)) / t;
            (w_a * k, w_b * k)
        }
        None => (w_a, w_b),
    }
}

/// [`best_intermediate`] with the two legs' natural frequencies scaled so
/// that together they take `total_s` when given (a target's `duration_s` /
/// `omega_rad_s` honoured across the inserted point).
#[allow(clippy::too_many_arguments)]
pub fn best_intermediate_within(
    robot: &Robot,
    from: &Pose,
    accel: &Vector3<f64>,
    to: &Pose,
    candidates: &[Pose],
    opts: &VerifyOptions,
    total_s: Option<f64>,
    work: &Work,
) -> Result<Option<(usize, PairScore)>, Spent> {
    best_pair(
        robot,
        candidates,
        |c| {
            let w1 =
                natural_frequency_rps(robot, 0.5 * (from.position_m.z + c.position_m.z)).ok()?;
            let w2 = natural_frequency_rps(robot, 0.5 * (c.position_m.z + to.position_m.z)).ok()?;
            let (w1, w2) = fit_duration(w1, w2, total_s);
            Some((Leg::new(*from, *c, w1, *accel), *to, w2))
        },
        opts,
        work,
    )
}

/// Heights tried for an inserted point between `z_a` and `z_b`.
fn heights(search: &PointSearch, z_a: f64, z_b: f64, offsets: &[f64]) -> Vec<f64> {
    match &search.heights_m {
        Some(h) => h.clone(),
        None => offsets.iter().map(|o| 0.5 * (z_a + z_b) + o).collect(),
    }
}

/// Search an intermediate point between `from` and `to`: the first height
/// (in the order of [`PointSearch::heights_m`]) with a feasible candidate,
/// and on it the candidate with the lowest tension ratio. With `total_s`
/// the two legs together last that long. Every screen is charged to `work`.
#[allow(clippy::too_many_arguments)]
pub fn search_intermediate(
    robot: &Robot,
    from: &Pose,
    accel: &Vector3<f64>,
    to: &Pose,
    search: &PointSearch,
    min_tension_n: f64,
    total_s: Option<f64>,
    work: &Work,
) -> Result<Option<PairScore>, Spent> {
    let opts = screen_opts(search, min_tension_n);
    let offsets = [0.0, -0.1, 0.1, -0.2, 0.2, -0.3, 0.3];
    for z in heights(search, from.position_m.z, to.position_m.z, &offsets) {
        let cands = candidate_grid(robot, search, z);
        if let Some((_, s)) =
            best_intermediate_within(robot, from, accel, to, &cands, &opts, total_s, work)?
        {
            return Ok(Some(s));
        }
    }
    Ok(None)
}

/// Frequency ratios tried for the last leg when placing the rest point
/// (Eq. 5.22 needs `ω_{n−1} ≠ ω_{n−2}`).
const REST_FREQUENCY_RATIOS: [f64; 7] = [1.0, 0.8, 1.25, 0.7, 1.4, 0.6, 1.6];

/// The rest point before `to`: for each height `z*` and last-leg frequency,
/// `c*` from Eq. 5.27 so that the final acceleration is zero; for a rigid
/// platform also each tilt `θ*` (tilt axis along `c*`, no torsion, Sec.
/// 6.4.2). Returns the feasible choice with the lowest tension ratio. With
/// `total_s` each pair of frequencies is scaled so the two legs together
/// last that long (before `c*` is placed for it). Every screen is charged
/// to `work`.
#[allow(clippy::too_many_arguments)]
pub fn search_rest_point(
    robot: &Robot,
    from: &Pose,
    accel: &Vector3<f64>,
    to: &Pose,
    search: &PointSearch,
    min_tension_n: f64,
    total_s: Option<f64>,
    work: &Work,
) -> Result<Option<PairScore>, Spent> {
    let opts = screen_opts(search, min_tension_n);
    let offsets: Vec<f64> = linspace(-0.4, 0.3, 15).collect();
    let (za, zb) = (from.position_m.z, to.position_m.z);
    let tilts: Vec<f64> = if robot.kind == PlatformKind::PointMass {
        vec![0.0]
    } else {
        linspace(0.0, search.tilt_max_rad, search.grid[2]).collect()
    };
    let mut cands = Vec::new();
    for z in heights(search, za, zb, &offsets) {
        let (Ok(wa), Ok(wb)) = (
            natural_frequency_rps(robot, 0.5 * (za + z)),
            natural_frequency_rps(robot, 0.5 * (z + zb)),
        ) else {
            continue;
        };
        for r in REST_FREQUENCY_RATIOS {
            let (wa, wb) = fit_duration(wa, wb * r, total_s);
            let (p, q) = (from.position_m, to.position_m);
            let (Some(x), Some(y)) = (
                basis::rest_point(p.x, accel.x, wa, q.x, wb),
                basis::rest_point(p.y, accel.y, wa, q.y, wb),
            ) else {
                continue;
            };
            for &t in &tilts {
                let pose = Pose {
                    position_m: Vector3::new(x, y, z),
                    orientation: searched_orientation(robot, x, y, t),
                };
                cands.push((pose, wa, wb));
            }
        }
    }
    best_pair(
        robot,
        &cands,
        |(c, wa, wb)| Some((Leg::new(*from, *c, *wa, *accel), *to, *wb)),
        &opts,
        work,
    )
    .map(|found| found.map(|(_, s)| s))
}

/// Plan the legs of `spec`. Errors name the spec field to fix.
pub fn plan_legs(robot: &Robot, spec: &PointToPointSpec) -> Result<PointToPointPlan, SpecError> {
    let targets = &spec.targets;
    let mut points = vec![PlannedPoint {
        pose: targets[0].pose,
        origin: PointOrigin::Target(0),
    }];
    let mut legs: Vec<PlannedLeg> = Vec::new();
    let mut problems = Vec::new();
    let mut accel = Vector3::zeros();
    let mut swings = Vec::new();
    let mut swing_count = 0;
    let last = targets.len() - 1;
    for (k, target) in targets.iter().enumerate().skip(1) {
        let path = format!("trajectory.points[{k}]");
        let from = points[points.len() - 1].pose;
        let (w, frequency) = leg_omega(robot, &from, target, &path)?;
        let direct = Leg::new(from, target.pose, w, accel);
        let margin = target.min_tension_n;
        // A timed target keeps its time when a point is inserted into its
        // leg: the two legs together take it.
        let total_s = match target.timing {
            LegTiming::Omega(w) => Some(basis::segment_duration_s(w)),
            LegTiming::Natural => None,
        };
        let mut inserted = None;
        // A chain of swings where neither the direct leg (or the rest point)
        // nor one inserted point reaches the target.
        let mut chain_needed = None;
        // One work budget for every search towards this target.
        let work = Work::new(crate::limits::MAX_SCREENED_SAMPLES);
        if spec.return_to_rest && k == last && direct.end_accel_mps2().norm() > 1e-9 {
            match search_rest_point(
                robot,
                &from,
                &accel,
                &target.pose,
                &spec.search,
                margin,
                total_s,
                &work,
            ) {
                Ok(Some(pair)) => inserted = Some((pair, PointOrigin::Rest)),
                Ok(None) if spec.auto_intermediate => chain_needed = Some(Arrival::Rest),
                Ok(None) => problems.push(format!(
                    "no rest point before the last target (point {}) was found on the search grid: \
                     the trajectory ends with a non-zero acceleration; move the last target or the one before it, \
                     or widen `trajectory.search`",
                    k + 1
                )),
                Err(spent) => problems.push(spent.message(k + 1, &path)),
            }
        } else if spec.auto_intermediate
            && !screen(robot, &direct, &screen_opts(&spec.search, margin)).feasible
        {
            match search_intermediate(
                robot,
                &from,
                &accel,
                &target.pose,
                &spec.search,
                margin,
                total_s,
                &work,
            ) {
                Ok(Some(pair)) => inserted = Some((pair, PointOrigin::Intermediate)),
                Ok(None) => chain_needed = Some(Arrival::Leg(None)),
                Err(spent) => problems.push(spent.message(k + 1, &path)),
            }
        }
        let mut new_legs: Vec<(Leg, Frequency, PointOrigin)> = Vec::new();
        if let Some(arrival) = chain_needed {
            if total_s.is_some() {
                problems.push(format!(
                    "target {} (`{path}`) cannot be reached from point {} directly or through one inserted point, \
                     and a chain of swings does not keep its `duration_s`/`omega_rad_s` (every swing is a natural leg); \
                     remove the timing to let cspr swing into it, or move the target",
                    k + 1,
                    k
                ));
            } else {
                match search_chain(
                    robot,
                    &from,
                    &accel,
                    &target.pose,
                    arrival,
                    &spec.search,
                    &spec.swings,
                    margin,
                    &work,
                ) {
                    Ok(chain) => {
                        let first_swing = swing_count + 1;
                        for (i, leg) in chain.swings.iter().enumerate() {
                            new_legs.push((
                                *leg,
                                Frequency::Natural,
                                PointOrigin::Swing(first_swing + i),
                            ));
                        }
                        swing_count += chain.swings.len();
                        match arrival {
                            Arrival::Leg(_) => {
                                new_legs.push((chain.arrival[0], frequency, PointOrigin::Target(k)))
                            }
                            Arrival::Rest => {
                                let (a, b) = (chain.arrival[0], chain.arrival[1]);
                                let searched = natural_omega_opt(
                                    robot,
                                    b.start.position_m.z,
                                    b.end.position_m.z,
                                )
                                .is_none_or(|w| (w - b.omega_rps).abs() > 1e-12);
                                new_legs.push((a, Frequency::Natural, PointOrigin::Rest));
                                new_legs.push((
                                    b,
                                    if searched {
                                        Frequency::Searched
                                    } else {
                                        Frequency::Natural
                                    },
                                    PointOrigin::Target(k),
                                ));
                            }
                        }
                        swings.push(SwingRecord {
                            target: k + 1,
                            swings: chain.swings.len(),
                            first_swing,
                            legs_screened: chain.legs_screened,
                            min_tension_n: chain.min_tension_n,
                            duration_s: chain.duration_s(),
                            ends_at_rest: arrival == Arrival::Rest,
                        });
                    }
                    Err(fail) => problems.push(format!(
                        "{} (from point {k}, `{path}`)",
                        fail.message(k + 1, spec.swings.max_swings)
                    )),
                }
            }
        }
        match inserted {
            Some((pair, origin)) => {
                let (first_freq, second_freq) = if total_s.is_some() {
                    (Frequency::Fitted, Frequency::Fitted)
                } else if origin == PointOrigin::Rest
                    && natural_omega(
                        robot,
                        pair.second.start.position_m.z,
                        target.pose.position_m.z,
                        &path,
                    )
                    .is_ok_and(|w| (w - pair.second.omega_rps).abs() > 1e-12)
                {
                    (Frequency::Natural, Frequency::Searched)
                } else {
                    (Frequency::Natural, Frequency::Natural)
                };
                new_legs.push((pair.first, first_freq, origin));
                new_legs.push((pair.second, second_freq, PointOrigin::Target(k)));
            }
            None if new_legs.is_empty() => {
                new_legs.push((direct, frequency, PointOrigin::Target(k)));
            }
            None => {}
        }
        for (leg, frequency, origin) in new_legs {
            points.push(PlannedPoint {
                pose: leg.end,
                origin,
            });
            legs.push(PlannedLeg {
                leg,
                frequency,
                min_tension_n: margin,
            });
            accel = leg.end_accel_mps2();
        }
    }
    Ok(PointToPointPlan {
        points,
        legs,
        problems,
        swings,
    })
}

/// Plan a point-to-point spec: the legs, their markers, and the documents
/// made from the verification (each leg checked against its own margin).
pub fn prepare<'a>(spec: &'a Spec, p: &'a PointToPointSpec) -> Result<Prepared<'a>, SpecError> {
    let robot = &spec.robot;
    let planned = plan_legs(robot, p)?;
    let traj = planned.trajectory();
    // Targets keep the spec's numbering (P1…); inserted points are I1… in order.
    let mut inserted = 0;
    let markers = planned
        .points
        .iter()
        .zip(traj.starts_s().iter().copied().chain([traj.duration_s()]))
        .map(|(pt, t)| {
            let (kind, label) = match pt.origin {
                PointOrigin::Target(k) => (MarkerKind::Target, format!("P{}", k + 1)),
                PointOrigin::Swing(n) => (MarkerKind::Swing, format!("S{n}")),
                _ => {
                    inserted += 1;
                    (MarkerKind::Intermediate, format!("I{inserted}"))
                }
            };
            Marker {
                kind,
                position_m: pt.pose.position_m,
                t_s: Some(t),
                label,
            }
        })
        .collect();
    let trajectory = std::sync::Arc::new(traj.clone());
    Ok(Prepared {
        trajectory,
        markers,
        figures: Vec::new(),
        finish: Box::new(move |v| documents(robot, p, &planned, &traj, v)),
    })
}

fn documents(
    robot: &Robot,
    p: &PointToPointSpec,
    planned: &PointToPointPlan,
    traj: &PointToPoint,
    v: &Verification,
) -> Result<Documents, SpecError> {
    check_below_anchors(
        v,
        "lower the points near the anchors, or give the legs near them a higher frequency",
    )?;
    let mut problems = planned.problems.clone();
    let mut leg_ok = Vec::with_capacity(planned.legs.len());
    for (i, (leg, check)) in planned.legs.iter().zip(&v.segments).enumerate() {
        let ok = cspr_core::robot::within_lower(check.min_tension.value_n, leg.min_tension_n);
        if !ok {
            problems.push(format!(
                "leg {} (point {} → {}): minimum tension {:.4} N (cable {} at t = {:.4} s) is below its margin {:.4} N",
                i + 1,
                i + 1,
                i + 2,
                check.min_tension.value_n,
                check.min_tension.cable,
                check.min_tension.t_s,
                leg.min_tension_n
            ));
        }
        leg_ok.push(ok);
    }
    // The plan's verdict: the verification, each leg's own margin, and
    // every target reached as asked.
    let feasible = v.feasible && leg_ok.iter().all(|&ok| ok) && planned.problems.is_empty();
    let ends_at_rest = traj.end_accel_mps2().norm() <= 1e-9;
    let doc = PointToPointDoc {
        return_to_rest: p.return_to_rest,
        ends_at_rest,
        duration_s: traj.duration_s(),
        points: planned
            .points
            .iter()
            .map(|pt| {
                let target = match pt.origin {
                    PointOrigin::Target(k) => Some(k + 1),
                    _ => None,
                };
                PointDoc::new(&pt.pose, pt.origin.name(), target)
            })
            .collect(),
        segments: planned
            .legs
            .iter()
            .zip(traj.starts_s())
            .enumerate()
            .map(|(i, (l, &t0))| {
                LegDoc::from_leg(
                    &l.leg,
                    i + 1,
                    i + 2,
                    t0,
                    l.frequency.name(),
                    l.min_tension_n,
                )
            })
            .collect(),
        problems: problems.clone(),
    };
    let guarantee = Guarantee::none(
        "point-to-point trajectories have no analytic tension guarantee (Ch. 5–6); every leg is verified numerically",
    );
    let segments = planned
        .legs
        .iter()
        .enumerate()
        .map(|(i, leg)| {
            let to = &planned.points[i + 1];
            let seg = json!({
                "from_point": i + 1,
                "to_point": i + 2,
                "to_origin": to.origin.name(),
                "omega_rad_s": leg.leg.omega_rps,
                "frequency": leg.frequency.name(),
                "min_tension_limit_n": leg.min_tension_n,
                "feasible": leg_ok[i],
                "jerk_max_mps3": max_jerk(&leg.leg),
            });
            match seg {
                serde_json::Value::Object(m) => m,
                _ => unreachable!("a JSON object"),
            }
        })
        .collect();
    let report = json!({
        "point_to_point": {
            "targets": p.targets.len(),
            "legs": planned.legs.len(),
            "inserted_points": doc.points.iter().enumerate().filter(|(_, pt)| pt.origin != "target")
                .map(|(i, pt)| json!({"point": i + 1, "origin": pt.origin, "position": pt.position, "tilt_torsion_rad": pt.tilt_torsion_rad}))
                .collect::<Vec<_>>(),
            "ends_at_rest": ends_at_rest,
            "final_accel_mps2": doc.segments.last().map(|s| s.end_accel_mps2),
            "swing_choice": p.swings.choice.name(),
            "max_swings": p.swings.max_swings,
            "swings": planned.swings.iter().map(|c| json!({
                "target": c.target,
                "swing_points": c.swings,
                "points": planned.points.iter().enumerate()
                    .filter(|(_, pt)| matches!(pt.origin, PointOrigin::Swing(n) if n >= c.first_swing && n < c.first_swing + c.swings))
                    .map(|(i, _)| i + 1).collect::<Vec<_>>(),
                "duration_s": c.duration_s,
                "screened_min_tension_n": c.min_tension_n,
                "legs_screened": c.legs_screened,
                "ends_with_rest_point": c.ends_at_rest,
            })).collect::<Vec<_>>(),
        }
    });
    let description = description(planned, &doc, v);
    Ok(Documents {
        feasible,
        guarantee,
        equilibrium_inside: is_statically_feasible(robot, &planned.points[0].pose, 0.0),
        description,
        problems,
        report: match report {
            serde_json::Value::Object(m) => m,
            _ => unreachable!("a JSON object"),
        },
        segments,
        trajectory: TrajectoryDoc::PointToPoint(doc),
    })
}

/// Largest translational jerk along a leg (sampled every 1/200 of it) [m/s³].
fn max_jerk(leg: &Leg) -> f64 {
    linspace(0.0, leg.duration_s(), 201)
        .map(|t| leg.jerk(t).0.norm())
        .fold(0.0, f64::max)
}

/// The summary lines of a point-to-point plan: its points and every leg.
fn description(planned: &PointToPointPlan, doc: &PointToPointDoc, v: &Verification) -> Vec<String> {
    let inserted = doc.points.iter().filter(|p| p.origin != "target").count();
    let mut s = vec![format!(
        "trajectory  point_to_point, {} points ({} inserted), {} legs, {:.3} s, {}",
        doc.points.len(),
        inserted,
        doc.segments.len(),
        doc.duration_s,
        if doc.ends_at_rest {
            "ends at rest"
        } else {
            "ends with non-zero acceleration"
        }
    )];
    for (i, (leg, check)) in planned.legs.iter().zip(&v.segments).enumerate() {
        let to = &doc.points[i + 1];
        s.push(format!(
            "  leg {:>2}    {:>2} → {:>2} ({:<12}) ω = {:.4} rad/s ({}), T = {:.3} s, min tension {:.4} N",
            i + 1,
            i + 1,
            i + 2,
            to.origin,
            leg.leg.omega_rps,
            leg.frequency.name(),
            leg.leg.duration_s(),
            check.min_tension.value_n
        ));
    }
    for c in &planned.swings {
        s.push(format!(
            "  swings    target {}: {} swing point(s) {} before it ({}{:.3} s, screened min tension {:.4} N, {} legs screened)",
            c.target,
            c.swings,
            if c.swings == 1 {
                format!("S{}", c.first_swing)
            } else {
                format!("S{}–S{}", c.first_swing, c.first_swing + c.swings - 1)
            },
            if c.ends_at_rest {
                "then the rest point, "
            } else {
                ""
            },
            c.duration_s,
            c.min_tension_n,
            c.legs_screened
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::{TrajectorySpec, parse_json, validate};
    use cspr_core::Trajectory;

    fn example(name: &str) -> Spec {
        let path = format!("{}/../../examples/{name}", env!("CARGO_MANIFEST_DIR"));
        validate(&parse_json(&std::fs::read_to_string(path).unwrap()).unwrap()).unwrap()
    }

    fn p2p(spec: &Spec) -> &PointToPointSpec {
        match &spec.trajectory {
            TrajectorySpec::PointToPoint(p) => p,
            _ => panic!("not a point-to-point spec"),
        }
    }

    /// plan.json rebuilds exactly the verified trajectory: every leg's
    /// parameters and every inserted point survive the JSON round trip.
    #[test]
    fn plan_document_round_trips() {
        let spec = example("3dof-star-point-to-point.json");
        let planned = crate::plan(&spec, "star.json").unwrap();
        let text = serde_json::to_string(&planned.plan).unwrap();
        let back: crate::document::PlanDoc = serde_json::from_str(&text).unwrap();
        assert_eq!(back, planned.plan);
        let original = plan_legs(&spec.robot, p2p(&spec)).unwrap().trajectory();
        let rebuilt = back.trajectory.build();
        assert_eq!(rebuilt.duration_s(), original.duration_s());
        for i in 0..=2000 {
            let t = original.duration_s() * i as f64 / 2000.0;
            let (a, b) = (original.motion(t), rebuilt.motion(t));
            assert!((a.pose.position_m - b.pose.position_m).norm() < 1e-12);
            assert!((a.acceleration_mps2 - b.acceleration_mps2).norm() < 1e-9);
        }
    }

    /// With `return_to_rest` the final acceleration is zero and the rest
    /// point comes from Eq. 5.27.
    #[test]
    fn return_to_rest_zeroes_the_final_acceleration() {
        let spec = example("3dof-star-point-to-point.json");
        let legs = plan_legs(&spec.robot, p2p(&spec)).unwrap();
        let traj = legs.trajectory();
        assert!(traj.end_accel_mps2().norm() < 1e-9);
        let n = legs.points.len();
        assert_eq!(legs.points[n - 2].origin, PointOrigin::Rest);
        let end = traj.motion(traj.duration_s());
        assert!(end.acceleration_mps2.norm() < 1e-9);
        assert!(end.velocity_mps.norm() < 1e-9);
    }
    /// A timed target keeps its time when a point is inserted into its leg
    /// (issue 11: it used to be dropped): the rest point before the last
    /// target and an intermediate point both split the given duration.
    #[test]
    fn a_timed_target_keeps_its_duration_across_an_inserted_point() {
        let mut spec = example("3dof-star-point-to-point.json");
        let TrajectorySpec::PointToPoint(p) = &mut spec.trajectory else {
            unreachable!()
        };
        let last = p.targets.len() - 1;
        let natural = plan_legs(&spec.robot, p).unwrap();
        let n = natural.legs.len();
        let natural_s = natural.legs[n - 2].leg.duration_s() + natural.legs[n - 1].leg.duration_s();
        let wanted = 1.1 * natural_s;
        p.targets[last].timing = LegTiming::Omega(basis::segment_frequency_rps(wanted));
        let timed = plan_legs(&spec.robot, p).unwrap();
        let n = timed.legs.len();
        assert_eq!(
            timed.points[timed.points.len() - 2].origin,
            PointOrigin::Rest
        );
        let got = timed.legs[n - 2].leg.duration_s() + timed.legs[n - 1].leg.duration_s();
        assert!((got - wanted).abs() < 1e-9, "{got} s, wanted {wanted} s");
        assert_eq!(timed.legs[n - 1].frequency, Frequency::Fitted);
        assert!(timed.trajectory().end_accel_mps2().norm() < 1e-9);
        // Intermediate points: both legs of each fitted candidate take T.
        let robot = Robot::laval_3dof();
        let (from, to) = (
            Pose::at(Vector3::new(0.0, 0.0, -1.2)),
            Pose::at(Vector3::new(0.0, 0.7, -1.1)),
        );
        let cands = candidate_grid(
            &robot,
            &PointSearch {
                grid: [9, 9, 1],
                ..PointSearch::default()
            },
            -1.15,
        );
        let opts = screen_opts(&PointSearch::default(), 0.0);
        if let Some((_, pair)) = best_intermediate_within(
            &robot,
            &from,
            &Vector3::zeros(),
            &to,
            &cands,
            &opts,
            Some(2.5),
            &Work::new(u64::MAX),
        )
        .unwrap()
        {
            assert!((pair.first.duration_s() + pair.second.duration_s() - 2.5).abs() < 1e-9);
        }
    }

    /// A search sized far beyond its budget (160,000 candidates per height
    /// screened at 100 kHz towards a target out of reach) ends with the
    /// budget named as the target's problem, without searching on: no swing
    /// chain is tried after it.
    #[test]
    fn a_search_beyond_its_budget_names_it() {
        let spec = validate(
            &parse_json(
                r#"{"robot": "laval-3dof", "trajectory": {"type": "point_to_point",
                    "intermediate_points": "auto",
                    "points": [{"position": [0, 0, -1.2]}, {"position": [2.5, 0, -1.2]}],
                    "search": {"grid": [400, 400, 1], "sample_rate_hz": 100000}}}"#,
            )
            .unwrap(),
        )
        .unwrap();
        let legs = plan_legs(&spec.robot, p2p(&spec)).unwrap();
        assert_eq!(legs.problems.len(), 1, "{:?}", legs.problems);
        let m = &legs.problems[0];
        assert!(
            m.contains("target 2")
                && m.contains("work budget")
                && m.contains("trajectory.search.grid"),
            "{m}"
        );
        assert!(legs.swings.is_empty());
    }

    /// The screened, parallel search finds the same feasible candidates and
    /// the same best point as a brute force that fully verifies both legs
    /// of every candidate (a 6-DOF return towards the centre from outside
    /// the static workspace, as after point 19 of the example).
    #[test]
    fn fast_search_matches_brute_force() {
        use cspr_core::feasibility::verify;
        let robot = Robot::laval_6dof(0.035);
        let from = Pose::at(Vector3::new(-0.27, -0.27, -1.55));
        let accel = Vector3::new(1.965, 1.916, 0.0);
        let to = Pose::at(Vector3::new(0.0, 0.0, -1.5));
        let search = PointSearch {
            grid: [7, 7, 3],
            ..PointSearch::default()
        };
        let cands = candidate_grid(&robot, &search, -1.5);
        let opts = screen_opts(&search, 0.0);
        let work = Work::new(u64::MAX);
        let fast = best_intermediate(&robot, &from, &accel, &to, &cands, &opts, &work).unwrap();
        // The work charged decides the budget: any budget below it ends the
        // search spent (whatever the threads' order), any at or above it
        // gives the same answer.
        let used = work.used();
        for _ in 0..3 {
            let short = Work::new(used - 1);
            let spent = best_intermediate(&robot, &from, &accel, &to, &cands, &opts, &short);
            assert_eq!(spent.unwrap_err().max, used - 1);
        }
        let exact = best_intermediate(&robot, &from, &accel, &to, &cands, &opts, &Work::new(used));
        assert_eq!(
            exact.unwrap().map(|(i, _)| i),
            fast.as_ref().map(|(i, _)| *i)
        );
        let mut brute: Vec<(usize, f64)> = Vec::new();
        let mut fast_feasible = Vec::new();
        // Every candidate fully screened: the bounded search must agree exactly.
        let mut full_best: Option<(usize, f64)> = None;
        for (i, c) in cands.iter().enumerate() {
            let w1 = natural_frequency_rps(&robot, 0.5 * (-1.55 + -1.5)).unwrap();
            let w2 = natural_frequency_rps(&robot, -1.5).unwrap();
            let first = Leg::new(from, *c, w1, accel);
            let second = Leg::new(*c, to, w2, first.end_accel_mps2());
            let (a, b) = (
                verify(&robot, &first, &opts, |_| {}),
                verify(&robot, &second, &opts, |_| {}),
            );
            if a.feasible && b.feasible {
                let lo = a.min_tension.value_n.min(b.min_tension.value_n);
                let hi = a.max_tension.value_n.max(b.max_tension.value_n);
                brute.push((i, hi / lo));
            }
            if let Some(s) = screen_pair(&robot, first, to, w2, &opts) {
                fast_feasible.push(i);
                if full_best.is_none_or(|(_, r)| s.ratio < r) {
                    full_best = Some((i, s.ratio));
                }
            }
        }
        assert!(brute.len() > 3, "the case has feasible candidates");
        assert!(brute.len() < cands.len(), "and infeasible ones");
        let brute_set: Vec<usize> = brute.iter().map(|b| b.0).collect();
        assert_eq!(fast_feasible, brute_set);
        let best = brute.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
        let (i, score) = fast.unwrap();
        assert_eq!(Some((i, score.ratio)), full_best);
        assert_eq!(i, best.0);
        assert!(
            // The screen sees the samples only; verify also refines between them.
            (score.ratio - best.1).abs() < 1e-2 * best.1,
            "{} vs {}",
            score.ratio,
            best.1
        );
    }
}
