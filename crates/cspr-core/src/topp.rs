//! Time-optimal path parameterisation by reachability analysis (TOPP-RA,
//! Pham & Pham 2018), for a fully actuated CSPR on a [`GeometricPath`]
//! (beyond the thesis; the thesis names travel time as open, Sec. 8).
//!
//! With `x = ṡ²` and `u = s̈` (so `dx/ds = 2u`), the motion at a path
//! point is `p̈ = p′u + p″x`, `ω = ω_s ṡ`, `ω̇ = ω_s u + ω_s′ x`, and the
//! required wrench `[m(g − p̈); Q(Iω̇ + ω × Iω)]` (Eq. 4.5, fixed-frame
//! moment) is affine in `(u, x)` (`ω × Iω = x ω_s × Iω_s`). With as many
//! cables as degrees of freedom the tensions are the unique solution of
//! `M f = γ` (Eqs. 2.5, 4.4), hence affine too:
//!
//! ```text
//! f(s) = A(s) u + B(s) x + C(s)     C: static tensions, A = f(u=1) − C, B = f(x=1) − C
//! ρ̇_j = ρ_j′ ṡ,   ρ̈_j = ρ_j′ u + ρ_j″ x                 (winch speed and acceleration)
//! ```
//!
//! With more cables than degrees of freedom (`n > m`) a distribution within
//! `[f_min, f_max]` exists iff an LP is feasible, and the `(u, x)` admitting
//! one form a convex polygon, the projection of that LP's feasible set. cspr
//! uses a conservative, fixed particular + nullspace form of it
//! ([`crate::dynamics::affine_distribution`]): `C` a distribution at rest
//! strictly inside the range where the pose holds statically, `A = W⁺ w_u`,
//! `B = W⁺ w_x` the minimum-norm solutions for unit `s̈` and unit `ṡ`, so
//! `f(u, x) = A u + B x + C` satisfies `W f = w(u, x)` exactly for every
//! `(u, x)` (`W` depends on the pose only, `w` is affine in `(u, x)`; see
//! [`affine_tensions`]). Its
//! limits are half-planes inside the exact polygon: every `(u, x)` they admit
//! has a distribution in range, so the verification (which uses the
//! distribution closest to mid-range, in range whenever one exists) passes
//! wherever they do; they may refuse some `(u, x)` the exact polygon admits
//! (a slower timing, never an unverified one).
//!
//! Every limit is then a half-plane `a u + b x ≤ c`: `f_min ≤ f_j ≤ f_max`,
//! `ρ_j′² x ≤ v_max²`, `|ρ_j′ u + ρ_j″ x| ≤ a_max`, `x ≥ 0`. On a grid
//! `s₀ < … < s_N` with `u` constant on each step (`x_{i+1} = x_i + 2Δ_i u_i`),
//! the constraints of step `i` are those of `s_i` at `(u_i, x_i)` and those
//! of `s_{i+1}` at `(u_i, x_{i+1})` (TOPP-RA's first-order interpolation,
//! so both one-sided limits at every grid point are checked).
//!
//! 1. Backward pass: the controllable sets `K_N = {0}` (rest at the end),
//!    `K_i = {x : ∃u feasible at step i with x + 2Δ_i u ∈ K_{i+1}}`, each an
//!    interval found by two exact 2-variable LPs ([`crate::lp2`]).
//! 2. Forward pass: from `x₀ = 0` (rest at the start), the largest `u_i`
//!    keeping `x_{i+1}` in `K_{i+1}` (a 1-D LP). This greedy pass is
//!    time-optimal on the grid (Pham & Pham 2018, Thm. 2).
//!
//! Points outside the static workspace (`C_j < f_min`) are allowed: there
//! `x` must be large enough that `B x` lifts the slack cable, and the sets
//! say whether the motion can carry the platform through. The timing is
//! then verified on the exact piecewise-quadratic `s(t)`
//! ([`crate::trajectory::TimedPath`]) like every other plan.

use crate::dynamics::{Singular, affine_distribution, tensions};
use crate::geometric_path::{GeometricPath, PathPoint};
use crate::kinematics::cable_kinematics;
use crate::lp2::{self, HalfPlane};
use crate::motion::Motion;
use crate::robot::{MAX_CABLES, Robot};
use thiserror::Error;

/// The limits a timing must respect, per cable (0-based arrays; ∞ where a
/// limit is not set).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub min_tension_n: [f64; MAX_CABLES],
    pub max_tension_n: [f64; MAX_CABLES],
    /// Winch speed limit `|ρ̇_j|` [m/s].
    pub max_speed_mps: [f64; MAX_CABLES],
    /// Winch acceleration limit `|ρ̈_j|` [m/s²].
    pub max_accel_mps2: [f64; MAX_CABLES],
}

impl Limits {
    /// The same tension window for every cable, no winch limits.
    pub fn tensions(min_tension_n: f64, max_tension_n: f64) -> Limits {
        Limits {
            min_tension_n: [min_tension_n; MAX_CABLES],
            max_tension_n: [max_tension_n; MAX_CABLES],
            max_speed_mps: [f64::INFINITY; MAX_CABLES],
            max_accel_mps2: [f64::INFINITY; MAX_CABLES],
        }
    }

    /// These limits with the tension window narrowed by `tension_n` at both
    /// ends and the winch speed and acceleration limits reduced by the
    /// fraction `winch`: the margins a timing is planned with so that its
    /// verification against the limits themselves passes between grid points.
    pub fn tightened(&self, tension_n: f64, winch: f64) -> Limits {
        let mut m = *self;
        for j in 0..MAX_CABLES {
            m.min_tension_n[j] += tension_n;
            m.max_tension_n[j] -= tension_n;
            m.max_speed_mps[j] *= 1.0 - winch;
            m.max_accel_mps2[j] *= 1.0 - winch;
        }
        m
    }
}

/// Which limit a row of the LP is (cables numbered from 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Constraint {
    MinTension(usize),
    MaxTension(usize),
    WinchSpeed(usize),
    WinchAccel(usize),
    /// The next controllable set (braking ahead is what limits `u`).
    Controllable,
    /// The numeric bound on `ṡ` and `s̈` (no physical limit is active).
    Cap,
}

impl Constraint {
    /// Short name for reports: `min_tension`, `max_tension`, `winch_speed`,
    /// `winch_accel`, `controllable`, `cap`.
    pub fn name(self) -> &'static str {
        match self {
            Constraint::MinTension(_) => "min_tension",
            Constraint::MaxTension(_) => "max_tension",
            Constraint::WinchSpeed(_) => "winch_speed",
            Constraint::WinchAccel(_) => "winch_accel",
            Constraint::Controllable => "controllable",
            Constraint::Cap => "cap",
        }
    }

    /// The cable (from 1) of a cable limit.
    pub fn cable(self) -> Option<usize> {
        match self {
            Constraint::MinTension(j)
            | Constraint::MaxTension(j)
            | Constraint::WinchSpeed(j)
            | Constraint::WinchAccel(j) => Some(j),
            _ => None,
        }
    }
}

/// The limit that bounds `u` on one step of the timing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Active {
    pub constraint: Constraint,
    /// `true`: it bounds the acceleration from above (speeding up as fast
    /// as allowed); `false`: braking as hard as allowed for what comes.
    pub accelerating: bool,
}

/// Largest `x = ṡ²` considered [(m/s)²] (ṡ ≤ 1000 m/s of `s`).
pub const X_CAP: f64 = 1e6;
/// Largest `|u| = |s̈|` considered [m/s²].
pub const U_CAP: f64 = 1e7;

/// Largest number of rows of one grid point.
const POINT_ROWS: usize = 5 * MAX_CABLES;

/// The limits at one grid point as half-planes in `(u, x)`.
#[derive(Debug, Clone, Copy)]
pub struct PointConstraints {
    rows: [(HalfPlane, Constraint); POINT_ROWS],
    n: usize,
}

impl PointConstraints {
    fn push(&mut self, a: f64, b: f64, c: f64, tag: Constraint) {
        self.rows[self.n] = (HalfPlane { a, b, c }, tag);
        self.n += 1;
    }

    /// The rows `a u + b x ≤ c` with their limits.
    pub fn rows(&self) -> &[(HalfPlane, Constraint)] {
        &self.rows[..self.n]
    }
}

/// Why no timing exists.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ToppError {
    #[error("the path passes a singular pose at s = {s_m:.4} m: {source}")]
    Singular { s_m: f64, source: Singular },
    #[error(
        "no speed carries the platform through s = {s_m:.4} m of {length_m:.4} m (grid point {index}) within the limits and lets it stop at the end"
    )]
    NotControllable {
        s_m: f64,
        length_m: f64,
        index: usize,
    },
    #[error(
        "the path cannot start from rest: at s = 0 the platform must already move at ṡ ≥ {min_speed:.4} m/s to stay within the limits (is the start inside the static workspace?)"
    )]
    StartNotAtRest { min_speed: f64 },
    #[error("a grid needs at least 3 points, got {got}")]
    Grid { got: usize },
    #[error(
        "braking from s = {from_m:.4} m, no statically feasible point of the path up to s = {to_m:.4} m can be reached at rest within the limits"
    )]
    NoRestAhead { from_m: f64, to_m: f64 },
}

/// The tensions along the path at `pt` as `f(u, x) = A u + B x + C`
/// (`u = s̈`, `x = ṡ²`): `(A, B, C)` per cable (see the module docs). With as
/// many cables as degrees of freedom this is the unique solution; with more,
/// one distribution of the family `f_p + N λ`, in equilibrium for every
/// `(u, x)`.
pub fn affine_tensions(
    robot: &Robot,
    pt: &PathPoint,
    limits: &Limits,
    s_m: f64,
) -> Result<[[f64; 3]; MAX_CABLES], ToppError> {
    let singular = |source| ToppError::Singular { s_m, source };
    let rest = Motion::rest(pt.pose);
    let unit_u = Motion {
        acceleration_mps2: pt.dp,
        angular_acceleration_rps2: pt.w,
        ..rest
    };
    let unit_x = pt.motion(1.0, 0.0);
    let kin0 = cable_kinematics(robot, &rest);
    let n = robot.cables.len();
    if n > robot.kind.dof() {
        let lower = limits.min_tension_n[..n]
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let upper: [f64; MAX_CABLES] = std::array::from_fn(|j| {
            limits.max_tension_n[j].min(robot.tension_limit_n(j.min(n - 1)))
        });
        return affine_distribution(robot, &kin0, [&rest, &unit_u, &unit_x], lower, &upper)
            .map_err(singular);
    }
    let c = tensions(robot, &kin0, &rest).map_err(singular)?;
    // Same pose, same structure matrix: only the wrench differs.
    let fu = tensions(robot, &kin0, &unit_u).map_err(singular)?;
    let kx = cable_kinematics(robot, &unit_x);
    let fx = tensions(robot, &kx, &unit_x).map_err(singular)?;
    Ok(std::array::from_fn(|j| {
        [
            fu.tension_n[j] - c.tension_n[j],
            fx.tension_n[j] - c.tension_n[j],
            c.tension_n[j],
        ]
    }))
}

/// The limits of `limits` at the path point `pt` as half-planes in `(u, x)`.
pub fn point_constraints(
    robot: &Robot,
    pt: &PathPoint,
    limits: &Limits,
    s_m: f64,
) -> Result<PointConstraints, ToppError> {
    let f = affine_tensions(robot, pt, limits, s_m)?;
    let kx = cable_kinematics(robot, &pt.motion(1.0, 0.0));
    let mut out = PointConstraints {
        rows: [(
            HalfPlane {
                a: 0.0,
                b: 0.0,
                c: 0.0,
            },
            Constraint::Cap,
        ); POINT_ROWS],
        n: 0,
    };
    for j in 0..robot.cables.len() {
        let [aj, bj, cj] = f[j];
        // f_min ≤ A u + B x + C ≤ f_max.
        out.push(
            -aj,
            -bj,
            cj - limits.min_tension_n[j],
            Constraint::MinTension(j + 1),
        );
        if limits.max_tension_n[j].is_finite() {
            out.push(
                aj,
                bj,
                limits.max_tension_n[j] - cj,
                Constraint::MaxTension(j + 1),
            );
        }
        let (d1, d2) = (kx.rate_mps[j], kx.accel_mps2[j]);
        let v = limits.max_speed_mps[j];
        if v.is_finite() {
            out.push(0.0, d1 * d1, v * v, Constraint::WinchSpeed(j + 1));
        }
        let a = limits.max_accel_mps2[j];
        if a.is_finite() {
            out.push(d1, d2, a, Constraint::WinchAccel(j + 1));
            out.push(-d1, -d2, a, Constraint::WinchAccel(j + 1));
        }
    }
    Ok(out)
}

/// The box `|u| ≤ U_CAP`, `0 ≤ x ≤ X_CAP`.
const BOX: [HalfPlane; 4] = [
    HalfPlane {
        a: 1.0,
        b: 0.0,
        c: U_CAP,
    },
    HalfPlane {
        a: -1.0,
        b: 0.0,
        c: U_CAP,
    },
    HalfPlane {
        a: 0.0,
        b: 1.0,
        c: X_CAP,
    },
    HalfPlane {
        a: 0.0,
        b: -1.0,
        c: 0.0,
    },
];

/// The rows of step `i` (length `delta`) in `(u_i, x_i)`: the point's own,
/// the next point's at `x_{i+1} = x_i + 2Δu_i`, the next controllable set
/// `next`, and the box. Returns the row count.
fn step_rows(
    here: &PointConstraints,
    next: &PointConstraints,
    delta: f64,
    set: [f64; 2],
    out: &mut [HalfPlane; lp2::MAX_ROWS],
    tags: &mut [Constraint; lp2::MAX_ROWS],
) -> usize {
    let mut n = 0;
    let mut push = |h: HalfPlane, t: Constraint| {
        out[n] = h;
        tags[n] = t;
        n += 1;
    };
    // The rows most likely to bind first (the LP is incremental).
    push(
        HalfPlane {
            a: 2.0 * delta,
            b: 1.0,
            c: set[1],
        },
        Constraint::Controllable,
    );
    push(
        HalfPlane {
            a: -2.0 * delta,
            b: -1.0,
            c: -set[0],
        },
        Constraint::Controllable,
    );
    for &(h, t) in next.rows() {
        push(
            HalfPlane {
                a: h.a + 2.0 * delta * h.b,
                ..h
            },
            t,
        );
    }
    for &(h, t) in here.rows() {
        push(h, t);
    }
    for h in BOX {
        push(h, Constraint::Cap);
    }
    n
}

/// A time-optimal timing on a grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameterization {
    /// Grid `s_i` [m], from 0 to the path length.
    pub s_m: Vec<f64>,
    /// `x_i = ṡ²` at each grid point [(m/s)²]; zero at both ends.
    pub x: Vec<f64>,
    /// Controllable sets `K_i = [lo, hi]` of `x`.
    pub controllable: Vec<[f64; 2]>,
    /// The limit active on each step (`N` entries).
    pub active: Vec<Active>,
}

/// Evaluate the constraints at every grid point of a uniform grid of
/// `points` points.
pub fn grid_constraints(
    robot: &Robot,
    path: &GeometricPath,
    limits: &Limits,
    points: usize,
) -> Result<(Vec<f64>, Vec<PointConstraints>), ToppError> {
    if points < 3 {
        return Err(ToppError::Grid { got: points });
    }
    let len = path.length();
    let s: Vec<f64> = (0..points)
        .map(|i| len * i as f64 / (points - 1) as f64)
        .collect();
    let cons = s
        .iter()
        .map(|&si| point_constraints(robot, &path.point(si), limits, si))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((s, cons))
}

/// The time-optimal timing of `path` on a uniform grid of `points` points
/// (TOPP-RA: backward controllable sets, then the greedy forward pass),
/// starting and ending at rest.
pub fn parameterize(
    robot: &Robot,
    path: &GeometricPath,
    limits: &Limits,
    points: usize,
) -> Result<Parameterization, ToppError> {
    let (s, cons) = grid_constraints(robot, path, limits, points)?;
    let sets = controllable_sets(&s, &cons, path.length())?;
    if sets[0][0] > 1e-9 {
        return Err(ToppError::StartNotAtRest {
            min_speed: sets[0][0].sqrt(),
        });
    }
    let (x, active) = greedy_forward(&s, &cons, &sets, 0.0);
    Ok(Parameterization {
        s_m: s,
        x,
        controllable: sets,
        active,
    })
}

/// The backward pass: the controllable sets `K_i = [lo, hi]` of `x = ṡ²`
/// on the grid `s` (constraints `cons` at its points) with `K_N = {0}`,
/// rest at the last point (`length_m` is the path's, for the error).
fn controllable_sets(
    s: &[f64],
    cons: &[PointConstraints],
    length_m: f64,
) -> Result<Vec<[f64; 2]>, ToppError> {
    let n = s.len() - 1;
    let mut rows = [BOX[0]; lp2::MAX_ROWS];
    let mut tags = [Constraint::Cap; lp2::MAX_ROWS];
    let mut sets = vec![[0.0, 0.0]; n + 1];
    for i in (0..n).rev() {
        let delta = s[i + 1] - s[i];
        let m = step_rows(
            &cons[i],
            &cons[i + 1],
            delta,
            sets[i + 1],
            &mut rows,
            &mut tags,
        );
        let hi = lp2::maximize(&rows[..m], (0.0, 1.0));
        let lo = lp2::minimize(&rows[..m], (0.0, 1.0));
        match (lo, hi) {
            (Some(lo), Some(hi)) => sets[i] = [lo.1.max(0.0), hi.1.max(lo.1.max(0.0))],
            _ => {
                return Err(ToppError::NotControllable {
                    s_m: s[i],
                    length_m,
                    index: i,
                });
            }
        }
    }
    Ok(sets)
}

/// The forward pass from `x₀` (in `K_0`): on each step the largest `u_i`
/// keeping `x_{i+1}` in `K_{i+1}` (a 1-D LP), time-optimal on the grid
/// (Pham & Pham 2018, Thm. 2). The last `x` is 0 (`K_N = {0}`).
fn greedy_forward(
    s: &[f64],
    cons: &[PointConstraints],
    sets: &[[f64; 2]],
    x0: f64,
) -> (Vec<f64>, Vec<Active>) {
    let n = s.len() - 1;
    let mut rows = [BOX[0]; lp2::MAX_ROWS];
    let mut tags = [Constraint::Cap; lp2::MAX_ROWS];
    let mut x = vec![0.0; n + 1];
    x[0] = x0;
    let mut active = Vec::with_capacity(n);
    for i in 0..n {
        let delta = s[i + 1] - s[i];
        let m = step_rows(
            &cons[i],
            &cons[i + 1],
            delta,
            sets[i + 1],
            &mut rows,
            &mut tags,
        );
        let xi = x[i];
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        let mut hi_tag = Constraint::Cap;
        for k in 0..m {
            let r = rows[k];
            let slack = 1e-9 * (1.0 + r.c.abs());
            let rhs = r.c - r.b * xi + slack;
            if r.a > 0.0 {
                let b = rhs / r.a;
                if b < hi {
                    (hi, hi_tag) = (b, tags[k]);
                }
            } else if r.a < 0.0 {
                let b = rhs / r.a;
                lo = lo.max(b);
            }
        }
        // x_i ∈ K_i guarantees lo ≤ hi up to rounding; otherwise take the
        // middle and let the verification judge.
        let u = if lo <= hi { hi } else { 0.5 * (lo + hi) };
        // Accelerating as hard as a limit allows, or braking for what comes;
        // the limit reported is the physical row this step presses hardest.
        let braking = hi_tag == Constraint::Controllable;
        let mut constraint = if braking {
            Constraint::Controllable
        } else {
            hi_tag
        };
        let mut tightest = 1e-6;
        for k in 0..m {
            let (r, t) = (rows[k], tags[k]);
            if t.cable().is_none() {
                continue;
            }
            let residual = (r.c - r.a * u - r.b * xi) / (r.a.hypot(r.b) * (1.0 + r.c.abs()));
            if residual < tightest {
                (tightest, constraint) = (residual, t);
            }
        }
        active.push(Active {
            constraint,
            accelerating: !braking,
        });
        x[i + 1] = (xi + 2.0 * delta * u).clamp(sets[i + 1][0], sets[i + 1][1]);
    }
    x[n] = 0.0;
    (x, active)
}

/// A braking timing along a path: from `(s_m[0], x[0])` to rest at
/// `s_m[last]`, a statically feasible point ([`brake`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Braking {
    /// Grid from the start to the rest point `s*` [m].
    pub s_m: Vec<f64>,
    /// `x = ṡ²` at each grid point; `x[0]` the start's, 0 at `s*`.
    pub x: Vec<f64>,
    /// The limit active on each step.
    pub active: Vec<Active>,
}

/// A stop that brakes along the path: from `s = grid[0]` at `ṡ² = x0`,
/// follow the path (the same limits as [`parameterize`]) to rest at the
/// first grid point `s*` where the pose is statically feasible (tensions
/// `≥` the largest `min_tension_n`) and rest can be reached, and get
/// there as fast as the limits allow.
///
/// 1. Forward reachable sets (the mirror of the controllable sets):
///    `R_0 = {x0}`, `R_{i+1} = {x + 2Δ_i u : x ∈ R_i, step i feasible at
///    (u, x), x + 2Δ_i u ≥ 0}`, each an interval from two 2-variable LPs
///    in `(u, x)` with the objective `x + 2Δ_i u`; `s*` is the first
///    statically feasible point with `0 ∈ R_i` (its lower end is 0). The
///    constraints are evaluated only up to `s*`: the work is the braking
///    distance, not the path.
/// 2. The controllable sets of the stretch with `K_{i*} = {0}` and the
///    greedy forward pass from `x0` (as in [`parameterize`]): the
///    time-optimal timing from the start state to rest at `s*`.
///
/// `grid` must increase and lie on the path. A start at rest (`x0 = 0`) at
/// a statically feasible point is its own stop (one grid point).
pub fn brake(
    robot: &Robot,
    path: &GeometricPath,
    limits: &Limits,
    grid: &[f64],
    x0: f64,
) -> Result<Braking, ToppError> {
    let Some(&start) = grid.first() else {
        return Err(ToppError::Grid { got: 0 });
    };
    let min_tension = limits.min_tension_n[..robot.cables.len()]
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let holds = |c: &PointConstraints, s: f64| {
        // At rest (u = x = 0) every row reads 0 ≤ c.
        c.rows().iter().all(|(h, _)| h.c >= 0.0)
            && crate::dynamics::is_statically_feasible(robot, &path.point(s).pose, min_tension)
    };
    let first = point_constraints(robot, &path.point(start), limits, start)?;
    if x0 <= 0.0 && holds(&first, start) {
        return Ok(Braking {
            s_m: vec![start],
            x: vec![0.0],
            active: Vec::new(),
        });
    }
    let tol = 1e-9 * (1.0 + x0);
    let mut cons = vec![first];
    let mut reach = [x0, x0];
    let mut rows = [BOX[0]; lp2::MAX_ROWS];
    let mut tags = [Constraint::Cap; lp2::MAX_ROWS];
    let mut end = None;
    for i in 0..grid.len() - 1 {
        let delta = grid[i + 1] - grid[i];
        let next = point_constraints(robot, &path.point(grid[i + 1]), limits, grid[i + 1])?;
        // x_{i+1} = x + 2Δu ∈ [0, X_CAP], and x ∈ R_i.
        let mut m = step_rows(&cons[i], &next, delta, [0.0, X_CAP], &mut rows, &mut tags);
        for h in [
            HalfPlane {
                a: 0.0,
                b: 1.0,
                c: reach[1],
            },
            HalfPlane {
                a: 0.0,
                b: -1.0,
                c: -reach[0],
            },
        ] {
            rows[m] = h;
            m += 1;
        }
        let objective = (2.0 * delta, 1.0);
        let value = |z: (f64, f64)| (z.1 + 2.0 * delta * z.0).max(0.0);
        let (Some(lo), Some(hi)) = (
            lp2::minimize(&rows[..m], objective),
            lp2::maximize(&rows[..m], objective),
        ) else {
            return Err(ToppError::NotControllable {
                s_m: grid[i],
                length_m: path.length(),
                index: i,
            });
        };
        reach = [value(lo), value(hi).max(value(lo))];
        let stops = reach[0] <= tol && holds(&next, grid[i + 1]);
        cons.push(next);
        if stops {
            end = Some(i + 1);
            break;
        }
    }
    let Some(end) = end else {
        return Err(ToppError::NoRestAhead {
            from_m: start,
            to_m: grid[grid.len() - 1],
        });
    };
    let s = &grid[..=end];
    let sets = controllable_sets(s, &cons, path.length())?;
    // x0 ∈ K_0 since 0 ∈ R_end (up to rounding: clamp into it).
    let x_start = x0.clamp(sets[0][0], sets[0][1].max(sets[0][0]));
    if (x_start - x0).abs() > 1e-6 * (1.0 + x0) {
        return Err(ToppError::NotControllable {
            s_m: start,
            length_m: path.length(),
            index: 0,
        });
    }
    let (mut x, active) = greedy_forward(s, &cons, &sets, x0);
    x[0] = x0;
    Ok(Braking {
        s_m: s.to_vec(),
        x,
        active,
    })
}

/// The maximum velocity curve: at each grid point the largest `x = ṡ²`
/// for which some `u` satisfies that point's limits (`X_CAP` where nothing
/// bounds it; 0 where no `x` does) — the upper limit curve of the TOPP plot.
pub fn max_velocity_curve(cons: &[PointConstraints]) -> Vec<f64> {
    velocity_curve(cons, |rows| {
        lp2::maximize(rows, (0.0, 1.0)).map_or(0.0, |z| z.1)
    })
}

/// The smallest `x = ṡ²` at which a point can be held within its limits for
/// some `u` (0 inside the static workspace): the lower limit curve.
pub fn min_velocity_curve(cons: &[PointConstraints]) -> Vec<f64> {
    velocity_curve(cons, |rows| {
        lp2::minimize(rows, (0.0, 1.0)).map_or(X_CAP, |z| z.1)
    })
}

/// `extreme` of `x` over each grid point's limits and the `(x, u)` box.
fn velocity_curve(cons: &[PointConstraints], extreme: impl Fn(&[HalfPlane]) -> f64) -> Vec<f64> {
    let mut rows = [BOX[0]; lp2::MAX_ROWS];
    cons.iter()
        .map(|c| {
            let limits = c.rows().iter().map(|&(h, _)| h);
            let mut n = 0;
            for h in limits.chain(BOX) {
                rows[n] = h;
                n += 1;
            }
            extreme(&rows[..n])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::inverse_dynamics;
    use crate::geometric_path::Curve;
    use crate::motion::Pose;
    use crate::trajectory::{TimedPath, Trajectory};
    use nalgebra::Vector3;

    fn path(points: &[[f64; 3]], curve: Curve) -> GeometricPath {
        let poses: Vec<Pose> = points.iter().map(|p| Pose::at(Vector3::from(*p))).collect();
        GeometricPath::new(&poses, curve, 0.1).unwrap()
    }

    /// Whether the motion at `s` with `(u, x)` keeps every tension within
    /// `[lo, hi]`, from the inverse dynamics directly (not the affine rows).
    fn holds(robot: &Robot, path: &GeometricPath, s: f64, u: f64, x: f64, lo: f64) -> bool {
        let m = path.motion(s, x.max(0.0).sqrt(), u);
        inverse_dynamics(robot, &m).is_ok_and(|(_, t)| t.min().1 >= lo)
    }

    /// An independent fine-grid dynamic programme over `x` levels: least
    /// time from rest to rest, each step's `u` checked at both ends by the
    /// inverse dynamics (the discretisation TOPP-RA uses).
    fn dynamic_programme(
        robot: &Robot,
        path: &GeometricPath,
        n: usize,
        levels: usize,
        x_max: f64,
    ) -> f64 {
        let s: Vec<f64> = (0..=n)
            .map(|i| path.length() * i as f64 / n as f64)
            .collect();
        let xs: Vec<f64> = (0..levels)
            .map(|k| x_max * k as f64 / (levels - 1) as f64)
            .collect();
        let mut cost = vec![f64::INFINITY; levels];
        cost[0] = 0.0; // at the end, at rest
        for i in (0..n).rev() {
            let d = s[i + 1] - s[i];
            let mut next = vec![f64::INFINITY; levels];
            for (a, &xa) in xs.iter().enumerate() {
                if i == 0 && a != 0 {
                    continue;
                }
                for (b, &xb) in xs.iter().enumerate() {
                    if !cost[b].is_finite() || (xa + xb) == 0.0 {
                        continue;
                    }
                    let u = (xb - xa) / (2.0 * d);
                    if holds(robot, path, s[i], u, xa, 0.0)
                        && holds(robot, path, s[i + 1], u, xb, 0.0)
                    {
                        let t = 2.0 * d / (xa.sqrt() + xb.sqrt()) + cost[b];
                        next[a] = next[a].min(t);
                    }
                }
            }
            cost = next;
        }
        cost[0]
    }

    /// A straight line inside the static workspace: the optimal timing
    /// speeds up as hard as a cable allows, then brakes as hard as one
    /// allows (bang–bang, one switch), and the brute-force programme finds
    /// no faster timing on the same grid.
    #[test]
    fn straight_line_is_bang_bang_and_matches_dynamic_programme() {
        let robot = Robot::laval_3dof();
        let line = path(&[[-0.15, -0.1, -1.2], [0.2, 0.1, -1.2]], Curve::Spline);
        let limits = Limits::tensions(0.0, 2.0);
        let n = 30;
        let p = parameterize(&robot, &line, &limits, n + 1).unwrap();
        let switches = p
            .active
            .windows(2)
            .filter(|w| w[0].accelerating != w[1].accelerating)
            .count();
        assert_eq!(switches, 1, "{:?}", p.active);
        assert!(p.active[0].accelerating && !p.active[n - 1].accelerating);
        // Every step but the one at the switch is bound by a cable's limit.
        let unbound = p
            .active
            .iter()
            .filter(|a| a.constraint.cable().is_none())
            .count();
        assert!(unbound <= 1, "{:?}", p.active);
        let timed = TimedPath::new(line.clone(), p.s_m.clone(), p.x.clone()).unwrap();
        let x_max = p.x.iter().cloned().fold(0.0, f64::max) * 1.05;
        let dp = dynamic_programme(&robot, &line, n, 400, x_max);
        let t = timed.duration_s();
        assert!(
            t <= dp + 1e-9,
            "TOPP-RA {t} s slower than the programme {dp} s"
        );
        assert!(dp <= t * 1.02, "programme {dp} s, TOPP-RA {t} s");
    }

    /// A U-turn whose apex is outside the static workspace: there the
    /// platform can only pass above a minimum speed, the lower limit curve
    /// says so, and the timing respects it.
    #[test]
    fn leaving_the_static_workspace_needs_a_minimum_speed() {
        let robot = Robot::laval_3dof();
        let turn = path(
            &[[0.1, 0.3, -1.2], [-0.48, 0.0, -1.15], [0.1, -0.3, -1.2]],
            Curve::Spline,
        );
        let apex = turn.waypoint_s()[1];
        assert!(!crate::dynamics::is_statically_feasible(
            &robot,
            &turn.point(apex).pose,
            0.0
        ));
        let limits = Limits::tensions(0.0, f64::INFINITY);
        let points = 401;
        let p = parameterize(&robot, &turn, &limits, points).unwrap();
        let (_, cons) = grid_constraints(&robot, &turn, &limits, points).unwrap();
        let lower = min_velocity_curve(&cons);
        let i = p.s_m.partition_point(|&s| s < apex);
        assert!(lower[i] > 0.01, "lower limit {} at the apex", lower[i]);
        for (k, (&x, &lo)) in p.x.iter().zip(&lower).enumerate() {
            assert!(
                x >= lo * (1.0 - 1e-6) - 1e-12,
                "point {k}: x = {x} below {lo}"
            );
        }
        // A timing that crawls through the apex is not feasible.
        assert!(!holds(&robot, &turn, apex, 0.0, 0.5 * lower[i], 0.0));
    }

    /// Winch speed limits bind where set: the timing is slower, the
    /// active constraint says `winch_speed`, and no cable exceeds it.
    #[test]
    fn winch_speed_limit_is_active_where_set() {
        let robot = Robot::laval_3dof();
        let line = path(
            &[[-0.2, 0.0, -1.2], [0.0, 0.1, -1.25], [0.2, 0.0, -1.2]],
            Curve::Spline,
        );
        let free = Limits::tensions(0.0, f64::INFINITY);
        let fast = parameterize(&robot, &line, &free, 201).unwrap();
        let fast_t = TimedPath::new(line.clone(), fast.s_m.clone(), fast.x.clone()).unwrap();
        let mut limited = free;
        limited.max_speed_mps = [0.2; MAX_CABLES];
        let slow = parameterize(&robot, &line, &limited, 201).unwrap();
        let slow_t = TimedPath::new(line.clone(), slow.s_m.clone(), slow.x.clone()).unwrap();
        let peak = |tp: &TimedPath| {
            (0..=400)
                .map(|k| {
                    let kin =
                        cable_kinematics(&robot, &tp.motion(tp.duration_s() * k as f64 / 400.0));
                    (0..3).map(|j| kin.rate_mps[j].abs()).fold(0.0, f64::max)
                })
                .fold(0.0, f64::max)
        };
        assert!(
            peak(&fast_t) > 0.3,
            "the unlimited timing peaks at {} m/s",
            peak(&fast_t)
        );
        assert!(
            slow_t.duration_s() > fast_t.duration_s() * 1.05,
            "{} vs {}",
            slow_t.duration_s(),
            fast_t.duration_s()
        );
        assert!(
            slow.active
                .iter()
                .any(|a| matches!(a.constraint, Constraint::WinchSpeed(_)))
        );
        for k in 0..=2000 {
            let t = slow_t.duration_s() * k as f64 / 2000.0;
            let kin = cable_kinematics(&robot, &slow_t.motion(t));
            for j in 0..3 {
                // Between grid points the speed may pass the limit by O(Δ²).
                assert!(
                    kin.rate_mps[j].abs() <= 0.2 * (1.0 + 1e-3),
                    "cable {} at {t}: {}",
                    j + 1,
                    kin.rate_mps[j]
                );
            }
        }
    }

    /// A redundant robot (4 cables on a point mass): the affine form is in
    /// equilibrium for every `(u, x)` (the cable wrench of `A u + B x + C`
    /// is the required one, an independent check through
    /// `dynamics::cable_wrench`), so its half-planes are a sufficient
    /// condition, and the timing planned with them keeps every tension of
    /// the verifier's distribution in range at the grid points.
    #[test]
    fn redundant_robots_use_an_affine_distribution_in_equilibrium() {
        use crate::dynamics::cable_wrench;
        let mut robot = Robot::laval_3dof();
        let extra = crate::robot::Cable::new(Vector3::new(0.3, 0.3, 0.1), Vector3::zeros());
        robot.cables.push(extra);
        let line = path(
            &[[0.0, 0.0, -1.2], [0.3, 0.1, -1.15], [0.5, -0.2, -1.25]],
            Curve::Spline,
        );
        for k in 0..=10 {
            let s = line.length() * k as f64 / 10.0;
            let pt = line.point(s);
            let f = affine_tensions(&robot, &pt, &Limits::tensions(0.05, 40.0), s).unwrap();
            for (u, x) in [(0.0f64, 0.0f64), (2.5, 0.7), (-4.0, 3.0), (7.0, 0.1)] {
                let m = pt.motion(x.sqrt(), u);
                let kin = cable_kinematics(&robot, &m);
                let ten: Vec<f64> = (0..4)
                    .map(|j| f[j][0] * u + f[j][1] * x + f[j][2])
                    .collect();
                let (force, moment) = cable_wrench(&kin, &ten);
                // The required force is m(p̈ − g); the wrench of the cables balances it.
                let want = (m.acceleration_mps2 - robot.gravity_mps2) * robot.mass_kg;
                assert!(
                    (force - want).norm() < 1e-9 * (1.0 + want.norm()),
                    "{force} vs {want}"
                );
                assert!(moment.norm() < 1e-9);
            }
        }
        // The verifier's distribution keeps to the robot's range (the spec's
        // `min_tension_n` sets it when planning).
        robot.min_tension_n = 0.05;
        let limits = Limits::tensions(0.05, f64::INFINITY);
        let p = parameterize(&robot, &line, &limits, 201).unwrap();
        assert!(p.x.iter().any(|&x| x > 0.01), "it moves");
        // Both ends of every step, with the step's u: the verifier's
        // distribution (inverse dynamics) is in range.
        for i in 0..p.s_m.len() - 1 {
            let d = p.s_m[i + 1] - p.s_m[i];
            let u = (p.x[i + 1] - p.x[i]) / (2.0 * d);
            for (s, x) in [(p.s_m[i], p.x[i]), (p.s_m[i + 1], p.x[i + 1])] {
                assert!(
                    holds(&robot, &line, s, u, x, 0.05 - 1e-6),
                    "s = {s}, u = {u}, x = {x}"
                );
            }
        }
    }
}
