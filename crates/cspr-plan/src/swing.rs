//! Multi-swing reach (issue 11; the open problem of thesis Sec. 8: "the
//! sequence of points needed to reach a target that cannot be reached even
//! when an intermediate point is used … it might need to oscillate back
//! and forth several times").
//!
//! When neither the direct leg nor one inserted point (Sec. 5.5.1, 6.4.2)
//! reaches a target, cspr searches **chains of swing points**: legs of the
//! same basis motions as every other leg (Eqs. 5.25/5.29, 6.25/6.29, each at
//! the natural frequency of its mid-height, Eq. 5.30/6.30), each carrying
//! its end acceleration into the next (Eq. 5.26). With every leg at one
//! frequency `ω` from `c₁`, the recursion telescopes to
//! `c̈_i(0) = ω²(c₁ − c_i)`, and the attainable region of the next point is
//! the triangle of Eq. 5.36–5.37 centred at `−c_i + 2c₁/3`: a point far out
//! on one side makes points far out on the other side reachable. A chain
//! that alternates sides with growing amplitude pumps energy into the
//! swing, the way one pumps a playground swing.
//!
//! The search is a beam search over the swing count `k = 1, 2, …,
//! max_swings`:
//! - the states are the platform at rest at a swing point, carrying its
//!   acceleration `c̈`; depth 0 is the leg's start;
//! - each state is extended by every candidate point of a grid (the spec's
//!   `trajectory.search` grid over a window wide enough for the target:
//!   the anchors' centroid ± max(1.2 × the anchors' radius, 1.25 × the
//!   farthest of the leg's ends)), at the heights around the two ends'
//!   mid-height; a leg is kept when it passes the screen
//!   ([`cspr_core::feasibility::screen`], coarse pass first) with the
//!   target's margin;
//! - at each depth every new state tries to finish: the leg to the target
//!   (or, for the last target of a plan that returns to rest, a rest point
//!   and the leg to the target, Eq. 5.27); the finished chains of the first
//!   depth that has any are the candidates, and `swing_choice` picks one:
//!   `margin` (default) the largest minimum tension over the chain,
//!   `time` the shortest chain (then the largest margin);
//! - otherwise the [`BEAM`] states closest to swinging through the target
//!   continue: a state at rest at `c` with acceleration `c̈`, left to the
//!   springs of the next leg's natural frequency `ω`, oscillates about
//!   `o = c + c̈/ω²` with amplitude `A = |c − o|`; the key is
//!   `|A − |t − o|| + d(t, line(o, c))` for the target `t` (the amplitude
//!   the target needs, and the swing's line through it), at most one state
//!   per candidate point.
//!
//! Bounded: at most [`crate::limits::MAX_SWING_LEGS`] legs are screened
//! for one target; reaching that, or `max_swings` without a finished chain,
//! is reported with the closest any chain came to the target.
//!
//! What is guaranteed: every leg of a chosen chain is verified with the
//! whole plan (dense sampling, refined minima, real inverse dynamics).
//! What is not: that no chain with fewer swings exists off the grid, or
//! that the chosen chain is the best of all chains (the beam keeps the
//! [`BEAM`] most promising states per depth).

use crate::budget::Work;
use crate::point_to_point::{
    PairScore, candidate_window_grid, natural_omega_opt, screen_opts, search_rest_point,
};
use crate::spec::PointSearch;
use cspr_core::feasibility::{Screen, VerifyOptions, screen, screen_every};
use cspr_core::trajectory::Leg;
use cspr_core::{Pose, Robot};
use nalgebra::Vector3;
use rayon::prelude::*;

/// States kept per depth of the search.
pub const BEAM: usize = 12;
/// New states per depth that try to finish with a rest point (the rest
/// point search screens about a hundred pairs per state).
const REST_TRIES: usize = 48;
/// Coarse screening stride (every 8th sample first).
const COARSE_STRIDE: usize = 8;

/// How the chain is chosen among those that reach the target with the
/// fewest swings (`trajectory.swing_choice`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SwingChoice {
    /// The largest minimum tension over the chain's legs.
    #[default]
    Margin,
    /// The shortest chain (ties: the largest margin).
    Time,
}

impl SwingChoice {
    pub fn name(self) -> &'static str {
        match self {
            SwingChoice::Margin => "margin",
            SwingChoice::Time => "time",
        }
    }
}

/// The multi-swing settings of a point-to-point spec.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingSearch {
    /// Most swing points inserted before one target (`trajectory.max_swings`).
    pub max_swings: usize,
    pub choice: SwingChoice,
}

impl Default for SwingSearch {
    fn default() -> Self {
        SwingSearch {
            max_swings: 6,
            choice: SwingChoice::Margin,
        }
    }
}

/// How a chain ends at the target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Arrival {
    /// One leg into the target at this frequency (natural when `None`).
    Leg(Option<f64>),
    /// A rest point (Eq. 5.27) and the leg into the target: the plan ends
    /// at rest.
    Rest,
}

/// A chain of swings that reaches the target, screened.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    /// The legs into each swing point, in order.
    pub swings: Vec<Leg>,
    /// The legs after the last swing: one into the target, or for
    /// [`Arrival::Rest`] the leg into the rest point and the one into the
    /// target.
    pub arrival: Vec<Leg>,
    /// Smallest and largest screened tension over every leg [N].
    pub min_tension_n: f64,
    pub max_tension_n: f64,
    /// Legs screened by the search.
    pub legs_screened: usize,
}

impl Chain {
    pub fn duration_s(&self) -> f64 {
        self.swings
            .iter()
            .chain(&self.arrival)
            .map(Leg::duration_s)
            .sum()
    }
}

/// Why no chain was found.
#[derive(Debug, Clone, PartialEq)]
pub struct SwingFailure {
    /// Swing points tried (the depth reached).
    pub swings: usize,
    pub legs_screened: usize,
    /// True when a budget stopped the search: [`crate::limits::MAX_SWING_LEGS`]
    /// legs or the target's [`crate::budget::Work`] of screened samples.
    pub budget_reached: bool,
    /// The swing point closest to the target any chain reached, and its
    /// distance [m] (`None`: not even one swing leg was feasible).
    pub closest: Option<(Vector3<f64>, f64)>,
}

impl SwingFailure {
    /// The problem as the plan lists it.
    pub fn message(&self, target: usize, max_swings: usize) -> String {
        let why = if self.budget_reached {
            format!(
                "the search budget ({} screened legs, {:.0e} screened samples) ran out after {} swing point(s)",
                crate::limits::MAX_SWING_LEGS,
                crate::limits::MAX_SCREENED_SAMPLES as f64,
                self.swings
            )
        } else {
            format!(
                "no chain of up to {max_swings} swing point(s) reaches it ({} legs screened)",
                self.legs_screened
            )
        };
        let best = match self.closest {
            Some((p, d)) => format!(
                "; the closest a chain came is [{:.3}, {:.3}, {:.3}] m, {d:.3} m from the target",
                p.x, p.y, p.z
            ),
            None => "; no swing leg from the point before it is feasible".into(),
        };
        format!(
            "target {target} cannot be reached even by swinging: {why}{best}; \
             move the target closer, raise `trajectory.max_swings`, widen `trajectory.search`, or lower its `min_tension_n`"
        )
    }
}

/// A state of the search: at rest at the end of `legs`.
#[derive(Debug, Clone)]
struct State {
    legs: Vec<Leg>,
    pose: Pose,
    accel: Vector3<f64>,
    min_n: f64,
    max_n: f64,
}

impl State {
    fn extend(&self, leg: Leg, s: &Screen) -> State {
        let mut legs = self.legs.clone();
        legs.push(leg);
        State {
            legs,
            pose: leg.end,
            accel: leg.end_accel_mps2(),
            min_n: self.min_n.min(s.min_tension_n),
            max_n: self.max_n.max(s.max_tension_n),
        }
    }
}

/// The leg from `state` to `to` at `omega` (natural when `None`), screened
/// coarse then fully; `None` unless it passes.
fn screened_leg(
    robot: &Robot,
    state: &State,
    to: &Pose,
    omega: Option<f64>,
    opts: &VerifyOptions,
    work: &Work,
) -> Option<(Leg, Screen)> {
    let w = match omega {
        Some(w) => w,
        None => natural_omega_opt(robot, state.pose.position_m.z, to.position_m.z)?,
    };
    let leg = Leg::new(state.pose, *to, w, state.accel);
    let (duration, rate) = (leg.duration_s(), opts.sample_rate_hz);
    if !work.charge(duration, rate, COARSE_STRIDE)
        || !screen_every(robot, &leg, opts, COARSE_STRIDE).feasible
        || !work.charge(duration, rate, 1)
    {
        return None;
    }
    let s = screen(robot, &leg, opts);
    s.feasible.then_some((leg, s))
}

/// How far `state`'s swing is from one that passes through the target.
/// A state at rest at `c` with acceleration `c̈`, left to the springs of the
/// next leg's natural frequency `ω`, oscillates about `o = c + c̈/ω²` with
/// amplitude `A = |c − o|` along the line through `o` and `c` (with every
/// leg at one `ω` from the start `c₁`, `o = c₁`: Eq. 5.26 telescoped). The
/// key is `|A − |t − o|| + d(t, line)` for the target `t` (horizontally):
/// zero when the free swing passes through the target. It grows the
/// amplitude towards a far target and shrinks it towards a rest at the
/// centre.
fn swing_key(robot: &Robot, state: &State, to: &Pose) -> f64 {
    let c = state.pose.position_m;
    let Some(w) = natural_omega_opt(robot, c.z, to.position_m.z) else {
        return f64::INFINITY;
    };
    let o = (c + state.accel / (w * w)).xy();
    let (c, t) = (c.xy(), to.position_m.xy());
    let (arm, want) = (c - o, t - o);
    let amplitude = arm.norm();
    let off_line = if amplitude > 1e-9 {
        (arm.x * want.y - arm.y * want.x).abs() / amplitude
    } else {
        want.norm()
    };
    (amplitude - want.norm()).abs() + off_line
}

/// Search a chain of swing points from `from` (carrying `accel`) to `to`.
/// `heights` are the swing points' heights (in order of preference).
#[allow(clippy::too_many_arguments)]
pub fn search_chain(
    robot: &Robot,
    from: &Pose,
    accel: &Vector3<f64>,
    to: &Pose,
    arrival: Arrival,
    grid: &PointSearch,
    settings: &SwingSearch,
    min_tension_n: f64,
    work: &Work,
) -> Result<Chain, SwingFailure> {
    let opts = screen_opts(grid, min_tension_n);
    let budget = crate::limits::MAX_SWING_LEGS;
    let cands = candidate_window_grid(robot, grid, from, to);
    let mut screened = 0usize;
    let mut closest: Option<(Vector3<f64>, f64)> = None;
    let mut beam = vec![State {
        legs: vec![],
        pose: *from,
        accel: *accel,
        min_n: f64::INFINITY,
        max_n: f64::NEG_INFINITY,
    }];
    for depth in 1..=settings.max_swings {
        let legs = beam.len() * cands.len();
        if screened + legs > budget {
            return Err(SwingFailure {
                swings: depth - 1,
                legs_screened: screened,
                budget_reached: true,
                closest,
            });
        }
        screened += legs;
        // Every feasible extension of every state, with its candidate index.
        let mut next: Vec<(usize, State)> = beam
            .par_iter()
            .flat_map_iter(|s| cands.iter().enumerate().map(move |(i, c)| (i, s, c)))
            .filter_map(|(i, s, c)| {
                if (c.position_m - s.pose.position_m).norm() < 1e-9 {
                    return None;
                }
                let (leg, sc) = screened_leg(robot, s, c, None, &opts, work)?;
                Some((i, s.extend(leg, &sc)))
            })
            .collect();
        if work.check().is_err() {
            return Err(SwingFailure {
                swings: depth - 1,
                legs_screened: screened,
                budget_reached: true,
                closest,
            });
        }
        if next.is_empty() {
            return Err(SwingFailure {
                swings: depth,
                legs_screened: screened,
                budget_reached: false,
                closest,
            });
        }
        for (_, s) in &next {
            let d = (s.pose.position_m - to.position_m).norm();
            if closest.is_none_or(|(_, b)| d < b) {
                closest = Some((s.pose.position_m, d));
            }
        }
        let key = |s: &State| swing_key(robot, s, to);
        next.sort_by(|a, b| key(&a.1).total_cmp(&key(&b.1)).then(a.0.cmp(&b.0)));
        // Finish: the arrival from every new state (rest points: the most
        // promising ones).
        let tries = match arrival {
            Arrival::Leg(_) => next.len(),
            Arrival::Rest => next.len().min(REST_TRIES),
        };
        screened += match arrival {
            Arrival::Leg(_) => tries,
            // A rest-point search screens about 15 heights × 7 frequency
            // ratios × tilts pairs; counted as two legs each.
            Arrival::Rest => tries * 2 * 105,
        };
        let finished: Vec<Chain> = next[..tries]
            .par_iter()
            .filter_map(|(_, s)| finish(robot, s, to, arrival, grid, &opts, min_tension_n, work))
            .collect();
        if work.check().is_err() {
            return Err(SwingFailure {
                swings: depth,
                legs_screened: screened,
                budget_reached: true,
                closest,
            });
        }
        if let Some(best) = choose(finished, settings.choice) {
            return Ok(Chain {
                legs_screened: screened,
                ..best
            });
        }
        // Continue from the most promising states, one per candidate point.
        let mut seen = std::collections::HashSet::new();
        beam = next
            .into_iter()
            .filter(|(i, _)| seen.insert(*i))
            .map(|(_, s)| s)
            .take(BEAM)
            .collect();
    }
    Err(SwingFailure {
        swings: settings.max_swings,
        legs_screened: screened,
        budget_reached: false,
        closest,
    })
}

/// The chain from `state` into `to`, if its arrival passes (`None` also
/// once `work` is spent: the caller checks it).
#[allow(clippy::too_many_arguments)]
fn finish(
    robot: &Robot,
    state: &State,
    to: &Pose,
    arrival: Arrival,
    grid: &PointSearch,
    opts: &VerifyOptions,
    min_tension_n: f64,
    work: &Work,
) -> Option<Chain> {
    let (legs, lo, hi) = match arrival {
        Arrival::Leg(w) => {
            let (leg, s) = screened_leg(robot, state, to, w, opts, work)?;
            (vec![leg], s.min_tension_n, s.max_tension_n)
        }
        Arrival::Rest => {
            let PairScore {
                first,
                second,
                ratio,
                min_tension_n: lo,
            } = search_rest_point(
                robot,
                &state.pose,
                &state.accel,
                to,
                grid,
                min_tension_n,
                None,
                work,
            )
            .ok()??;
            (vec![first, second], lo, ratio * lo)
        }
    };
    Some(Chain {
        swings: state.legs.clone(),
        arrival: legs,
        min_tension_n: state.min_n.min(lo),
        max_tension_n: state.max_n.max(hi),
        legs_screened: 0,
    })
}

/// The chain `choice` prefers (ties: the first).
fn choose(chains: Vec<Chain>, choice: SwingChoice) -> Option<Chain> {
    chains.into_iter().reduce(|best, c| {
        let better = match choice {
            SwingChoice::Margin => c.min_tension_n > best.min_tension_n,
            SwingChoice::Time => {
                let (a, b) = (c.duration_s(), best.duration_s());
                a < b - 1e-12 || ((a - b).abs() <= 1e-12 && c.min_tension_n > best.min_tension_n)
            }
        };
        if better { c } else { best }
    })
}

/// One cell of a reach map ([`reach_map`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachCell {
    pub position_m: Vector3<f64>,
    /// The fewest swing points before a leg that stops here (0: reached
    /// directly); `None`: not with the swings allowed.
    pub swings: Option<usize>,
}

/// Most legs one reach map may screen.
pub const MAX_REACH_LEGS: usize = 4_000_000;

/// Where the platform can be brought to rest (zero velocity) from `from`
/// (carrying `accel`) with at most `max_swings` swing points, on the
/// `n_x × n_y` grid `cells` at `from`'s height and orientation.
///
/// Every leg lies in that plane, so every leg has the natural frequency
/// `ω` of the plane (Eq. 5.30/6.30) and the recursion (5.26)
/// `c̈_{i+1} = ω²(c_i − c_{i+1}) + c̈_i` keeps `c̈_i + ω² c_i` constant: the
/// state at a point is its position alone, `c̈ = I − ω² c` with
/// `I = c̈₁ + ω² c₁`. The map is therefore a breadth-first search over the
/// grid: a cell is reached with `k` swings when a leg from a cell reached
/// with `k − 1` (or from the start, `k = 0`) passes the screen. Predecessors
/// are tried nearest first to where a free swing from them lands (`2o − p`,
/// `o = I/ω²` the centre of the oscillation), so reached cells stop early.
/// At most [`MAX_REACH_LEGS`] legs are screened (an error past that).
pub fn reach_map(
    robot: &Robot,
    from: &Pose,
    accel: &Vector3<f64>,
    max_swings: usize,
    cells: &[Pose],
    opts: &VerifyOptions,
) -> Result<(Vec<ReachCell>, usize), String> {
    let z = from.position_m.z;
    let w = natural_omega_opt(robot, z, z).ok_or_else(|| {
        format!("no natural frequency at z = {z:.3} m: the platform does not hang there")
    })?;
    let invariant = accel.xy() + from.position_m.xy() * (w * w);
    let centre = invariant / (w * w);
    let accel_at = |p: &Pose| {
        let a = invariant - p.position_m.xy() * (w * w);
        Vector3::new(a.x, a.y, 0.0)
    };
    let feasible = |p: &Pose, pa: &Vector3<f64>, c: &Pose| {
        let leg = Leg::new(*p, *c, w, *pa);
        screen_every(robot, &leg, opts, COARSE_STRIDE).feasible
            && screen(robot, &leg, opts).feasible
    };
    // The start itself needs no leg.
    let mut level: Vec<Option<usize>> = cells
        .iter()
        .map(|c| ((c.position_m - from.position_m).norm() <= 1e-9).then_some(0))
        .collect();
    let mut screened = 0usize;
    let mut frontier: Vec<(Pose, Vector3<f64>)> = vec![(*from, *accel)];
    for k in 0..=max_swings {
        let open: Vec<usize> = (0..cells.len()).filter(|&i| level[i].is_none()).collect();
        let worst = open.len() * frontier.len();
        if screened + worst > MAX_REACH_LEGS {
            return Err(format!(
                "the reach map would screen up to {} legs for {} swing(s), more than the {MAX_REACH_LEGS} allowed; \
                 give a coarser --grid or fewer --swings",
                screened + worst,
                k
            ));
        }
        let found: Vec<(usize, usize)> = open
            .par_iter()
            .map(|&i| {
                let c = &cells[i];
                let land = |p: &Pose| (centre * 2.0 - p.position_m.xy() - c.position_m.xy()).norm();
                let mut order: Vec<&(Pose, Vector3<f64>)> = frontier.iter().collect();
                order.sort_by(|a, b| land(&a.0).total_cmp(&land(&b.0)));
                let mut tried = 0;
                let hit = order.iter().any(|(p, pa)| {
                    tried += 1;
                    (p.position_m - c.position_m).norm() > 1e-9 && feasible(p, pa, c)
                });
                (if hit { i } else { usize::MAX }, tried)
            })
            .collect();
        screened += found.iter().map(|f| f.1).sum::<usize>();
        let mut next = Vec::new();
        for (i, _) in found {
            if i != usize::MAX {
                level[i] = Some(k);
                next.push((cells[i], accel_at(&cells[i])));
            }
        }
        if next.is_empty() {
            break;
        }
        frontier = next;
    }
    Ok((
        cells
            .iter()
            .zip(level)
            .map(|(c, swings)| ReachCell {
                position_m: c.position_m,
                swings,
            })
            .collect(),
        screened,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::point_to_point::{PointOrigin, plan_legs};
    use crate::spec::{Spec, TrajectorySpec, parse_json, validate};
    use cspr_core::region::{Polygon, intermediate_region};
    use cspr_core::trajectory::point_to_point::natural_frequency_rps;

    fn example(name: &str) -> Spec {
        let path = format!("{}/../../examples/{name}", env!("CARGO_MANIFEST_DIR"));
        validate(&parse_json(&std::fs::read_to_string(path).unwrap()).unwrap()).unwrap()
    }

    fn p2p(spec: &Spec) -> &crate::spec::PointToPointSpec {
        match &spec.trajectory {
            TrajectorySpec::PointToPoint(p) => p,
            _ => panic!("not a point-to-point spec"),
        }
    }

    /// The shipped swing example: no single inserted point reaches its far
    /// target (the exact polygons of Sec. 5.5.1, both legs feasible, over a
    /// 10 m × 10 m window at every height from −1.8 m to −0.7 m, are
    /// empty), and a chain of at least two swings does, alternating sides
    /// of the centre with growing amplitude, every leg verified.
    #[test]
    fn one_inserted_point_fails_and_a_chain_of_swings_reaches_the_target() {
        let spec = example("3dof-swing-reach.json");
        let robot = &spec.robot;
        let p = p2p(&spec);
        let (from, to) = (p.targets[0].pose, p.targets[1].pose);
        let w_direct = natural_frequency_rps(robot, -1.2).unwrap();
        let direct = Leg::new(from, to, w_direct, Vector3::zeros());
        let opts = screen_opts(&p.search, 0.0);
        assert!(
            !screen(robot, &direct, &opts).feasible,
            "the direct leg fails"
        );
        let window = Polygon::rectangle([-5.0, 5.0], [-5.0, 5.0]);
        for i in 0..=22 {
            let z = -1.8 + 0.05 * i as f64;
            let w_in = natural_frequency_rps(robot, 0.5 * (from.position_m.z + z)).unwrap();
            let w_out = natural_frequency_rps(robot, 0.5 * (z + to.position_m.z)).unwrap();
            let region = intermediate_region(
                robot,
                &from,
                &Vector3::zeros(),
                z,
                w_in,
                &to,
                w_out,
                true,
                &window,
                200.0,
            )
            .unwrap();
            assert!(
                region.is_empty(),
                "one point at z = {z} reaches the target: {:?}",
                region.vertices
            );
        }
        let planned = crate::plan(&spec, "3dof-swing-reach.json").unwrap();
        assert!(planned.plan.verification.verified);
        let legs = plan_legs(robot, p).unwrap();
        assert!(legs.problems.is_empty(), "{:?}", legs.problems);
        let out = legs.swings[0];
        assert_eq!(out.target, 2);
        assert!(out.swings >= 2, "{out:?}");
        // The swing points before the target alternate sides of the centre
        // along the target's direction, each farther out than the last.
        let d = to.position_m.xy().normalize();
        let along: Vec<f64> = legs
            .points
            .iter()
            .take_while(|pt| pt.origin != PointOrigin::Target(1))
            .filter(|pt| matches!(pt.origin, PointOrigin::Swing(_)))
            .map(|pt| pt.pose.position_m.xy().dot(&d))
            .chain([to.position_m.xy().dot(&d)])
            .collect();
        assert_eq!(along.len(), out.swings + 1);
        for w in along.windows(2) {
            assert!(w[0] * w[1] < 0.0, "sides alternate: {along:?}");
            assert!(w[0].abs() < w[1].abs(), "amplitude grows: {along:?}");
        }
        // The plan returns to rest through swings as well (energy taken out).
        assert!(legs.trajectory().end_accel_mps2().norm() < 1e-9);
    }

    /// A target beyond reach is reported with the closest a chain came, and
    /// the plan is infeasible, not silently shortened.
    #[test]
    fn a_target_beyond_reach_reports_the_best_reach() {
        let mut spec = example("3dof-swing-reach.json");
        let TrajectorySpec::PointToPoint(p) = &mut spec.trajectory else {
            unreachable!()
        };
        p.targets[1].pose.position_m = Vector3::new(-2.6, 3.1, -1.2);
        p.swings.max_swings = 2;
        let legs = plan_legs(&spec.robot, p).unwrap();
        let msg = legs
            .problems
            .iter()
            .find(|m| m.contains("target 2"))
            .unwrap_or_else(|| panic!("{:?}", legs.problems));
        assert!(msg.contains("cannot be reached even by swinging"), "{msg}");
        assert!(msg.contains("up to 2 swing point(s)"), "{msg}");
        assert!(msg.contains("the closest a chain came is"), "{msg}");
        assert!(msg.contains("max_swings"), "{msg}");
    }

    /// `time` picks a chain no longer than `margin`'s, `margin` one with a
    /// margin no smaller than `time`'s.
    #[test]
    fn the_choice_orders_the_finished_chains() {
        let spec = example("3dof-swing-reach.json");
        let p = p2p(&spec);
        let (from, to) = (p.targets[0].pose, p.targets[1].pose);
        let run = |choice| {
            search_chain(
                &spec.robot,
                &from,
                &Vector3::zeros(),
                &to,
                Arrival::Leg(None),
                &p.search,
                &SwingSearch {
                    max_swings: 4,
                    choice,
                },
                0.0,
                &Work::new(u64::MAX),
            )
            .unwrap()
        };
        let (m, t) = (run(SwingChoice::Margin), run(SwingChoice::Time));
        assert_eq!(m.swings.len(), t.swings.len());
        assert!(t.duration_s() <= m.duration_s() + 1e-12);
        assert!(m.min_tension_n >= t.min_tension_n);
        assert!(m.min_tension_n > 0.0);
    }

    /// The reach map on the natural plane of the 3-DOF prototype from rest
    /// at the centre reproduces the exact sets: directly, the attainable
    /// triangle `T` of Eqs. 5.36–5.37 (circumradius 4R/3); with one swing,
    /// `∪_{p ∈ T} (−p + T) = T ⊕ (−T)`, the hexagon with vertices
    /// `v_i − v_j` — every cell farther than one grid step inside a set is
    /// reached with that many swings, none farther than a step outside.
    #[test]
    fn reach_map_matches_the_attainable_triangle_and_its_swing() {
        let robot = Robot::laval_3dof();
        let z = -1.2;
        let from = Pose::at(Vector3::new(0.0, 0.0, z));
        let r = robot.cables[0].base_m.norm();
        let v: Vec<nalgebra::Vector2<f64>> = robot
            .cables
            .iter()
            .map(|c| c.base_m.xy() * (4.0 / 3.0))
            .collect();
        let tri = Polygon {
            vertices: v.clone(),
        };
        let mut hex_pts = Vec::new();
        for a in &v {
            for b in &v {
                if a != b {
                    hex_pts.push(a - b);
                }
            }
        }
        hex_pts.sort_by(|a, b| a.y.atan2(a.x).total_cmp(&b.y.atan2(b.x)));
        let hex = Polygon { vertices: hex_pts };
        let half = 3.0 * r;
        let n = 25;
        let step = 2.0 * half / (n - 1) as f64;
        let cells: Vec<Pose> = (0..n)
            .flat_map(|i| {
                (0..n).map(move |j| {
                    Pose::at(Vector3::new(
                        -half + step * i as f64,
                        -half + step * j as f64,
                        z,
                    ))
                })
            })
            .collect();
        let opts = VerifyOptions {
            sample_rate_hz: 200.0,
            min_tension_n: 0.0,
        };
        let (map, screened) =
            reach_map(&robot, &from, &Vector3::zeros(), 1, &cells, &opts).unwrap();
        assert!(screened > cells.len());
        let shrink = |p: &Polygon, d: f64| {
            // Inside by `d`: every edge's half-plane moved in by `d`.
            let q = p.vertices.clone();
            move |x: &nalgebra::Vector2<f64>| {
                (0..q.len()).all(|k| {
                    let (a, b) = (q[k], q[(k + 1) % q.len()]);
                    let e = (b - a).normalize();
                    e.x * (x.y - a.y) - e.y * (x.x - a.x) >= d
                })
            }
        };
        let (tri_in, tri_out) = (shrink(&tri, step), shrink(&tri, -step));
        let (hex_in, hex_out) = (shrink(&hex, step), shrink(&hex, -step));
        let (mut direct, mut one) = (0, 0);
        for c in &map {
            let q = c.position_m.xy();
            if tri_in(&q) {
                assert_eq!(c.swings, Some(0), "{q:?} inside T");
                direct += 1;
            }
            if !tri_out(&q) {
                assert_ne!(c.swings, Some(0), "{q:?} outside T");
            }
            if hex_in(&q) && !tri_out(&q) {
                assert_eq!(c.swings, Some(1), "{q:?} inside T ⊕ −T, outside T");
                one += 1;
            }
            if !hex_out(&q) {
                assert_eq!(c.swings, None, "{q:?} outside T ⊕ −T");
            }
        }
        assert!(
            direct > 8 && one > 40,
            "{direct} direct, {one} with one swing"
        );
    }
}
