//! Inverse dynamics `M k = γ` (Eqs. 2.5, 3.4–3.7, 4.2–4.8) and static
//! feasibility of a pose.
//!
//! cspr solves directly for the tensions `f_j = k_j ρ_j` with the
//! column-normalised structure matrix (columns `[e_j; e_j × Qa_j]`), which
//! has the same solution and a pivot test that does not depend on cable lengths.
//!
//! The moment balance is written in the fixed frame about the centre of
//! mass, with the body-frame inertia `I` and body-frame `ω`, `ω̇`:
//!
//! ```text
//! Σ f_j e_j            = m (g − p̈)                 (force, 2.5 / 4.2)
//! Σ f_j (e_j × Q a_j)  = Q (I ω̇ + ω × I ω)          (moment)
//! ```
//!
//! The thesis' (4.3) writes the right-hand side without the leading `Q`
//! (mixing fixed-frame moments with body-frame rates); that is only right
//! when `Q = 1`. cspr uses the fixed-frame balance above, and the forward
//! simulation tests check it.

use crate::kinematics::{CableKinematics, cable_kinematics, cable_kinematics_into};
use crate::motion::{Motion, Pose};
use crate::robot::{MAX_CABLES, PlatformKind, Robot};
use crate::tension_distribution::{self, ActiveSet, WrenchSystem};
use nalgebra::Vector3;
use thiserror::Error;

/// Pivot ratio (smallest / largest pivot of the column-normalised structure matrix)
/// below which a pose is reported as singular.
pub const SINGULAR_PIVOT_RATIO: f64 = 1e-9;

/// Cable tensions solving the inverse dynamics at one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tensions {
    pub n: usize,
    /// `f_j` [N].
    pub tension_n: [f64; MAX_CABLES],
    /// Smallest over largest pivot of the column-normalised structure matrix (a cheap
    /// reciprocal-condition indicator; 1 is perfect, 0 singular).
    pub pivot_ratio: f64,
}

impl Tensions {
    /// Equivalent spring stiffness `k_j = f_j / ρ_j` (Eq. 4.6) [N/m].
    pub fn stiffness_npm(&self, kin: &CableKinematics) -> [f64; MAX_CABLES] {
        let mut k = [0.0; MAX_CABLES];
        for j in 0..self.n {
            k[j] = self.tension_n[j] / kin.free_length_m[j];
        }
        k
    }

    /// The smallest tension and its cable index (0-based).
    pub fn min(&self) -> (usize, f64) {
        (0..self.n)
            .map(|j| (j, self.tension_n[j]))
            .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a })
    }

    /// The largest tension and its cable index (0-based).
    pub fn max(&self) -> (usize, f64) {
        (0..self.n)
            .map(|j| (j, self.tension_n[j]))
            .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a })
    }
}

/// The structure matrix is singular or too badly conditioned to trust.
#[derive(Debug, Clone, Copy, Error, PartialEq)]
#[error("structure matrix is singular (pivot ratio {pivot_ratio:.3e}) at position {position_m:?}")]
pub struct Singular {
    pub pivot_ratio: f64,
    pub position_m: [f64; 3],
}

/// The wrench the cables must supply, `[m(g − p̈); Q(Iω̇ + ω × Iω)]` (Eq. 4.5,
/// with the moment in the fixed frame).
#[inline(always)]
pub(crate) fn required_wrench(robot: &Robot, motion: &Motion) -> [f64; 6] {
    let f = (robot.gravity_mps2 - motion.acceleration_mps2) * robot.mass_kg;
    let still = motion.angular_velocity_rps == Vector3::zeros()
        && motion.angular_acceleration_rps2 == Vector3::zeros();
    let m = match robot.kind {
        // No rotation (ω = ω̇ = 0): no moment is needed.
        PlatformKind::PointMass => Vector3::zeros(),
        _ if still => Vector3::zeros(),
        PlatformKind::Planar | PlatformKind::Rigid => {
            let (w, dw) = (
                motion.angular_velocity_rps,
                motion.angular_acceleration_rps2,
            );
            let i = &robot.inertia_kgm2;
            let body = if robot.kind == PlatformKind::Planar {
                Vector3::new(0.0, 0.0, i[(2, 2)] * dw.z)
            } else {
                i * dw + w.cross(&(i * w))
            };
            motion.pose.orientation * body
        }
    };
    [f.x, f.y, f.z, m.x, m.y, m.z]
}

/// Solve `Σ_j f_j col_j = b` (an `N × N` system) by Gaussian elimination
/// with partial pivoting, on the stack, for `K` right-hand sides `b` at
/// once (each solved by the operations a single one would see, so each
/// solution is the same bit for bit). `select` picks the `N` balanced rows
/// of a 6-row wrench column. Returns the solutions and the pivot ratio.
#[inline(always)]
fn solve<const N: usize, const K: usize>(
    kin: &CableKinematics,
    wrenches: [&[f64; 6]; K],
    select: impl Fn(&[f64; 6]) -> [f64; N],
) -> ([[f64; N]; K], f64) {
    let (x, ratio, _) = solve_factored::<N, K, false>(kin, wrenches, select);
    (x, ratio)
}

/// The factors `P A = L U` of [`solve`]'s elimination, for more right-hand
/// sides later ([`Factors::solve`]).
#[derive(Debug, Clone, Copy)]
struct Factors<const N: usize> {
    /// `U` on and above the diagonal (below: left-over entries, unused).
    u: [[f64; N]; N],
    /// The multipliers of `L` below the diagonal.
    l: [[f64; N]; N],
    /// Row `i` of `P A` is row `perm[i]` of `A`.
    perm: [usize; N],
    /// `1 / U_ii`.
    inv_pivot: [f64; N],
}

impl<const N: usize> Factors<N> {
    /// `x` with `A x = b`: the same operations as [`solve`]'s elimination
    /// and back substitution applied to `b`.
    #[inline(always)]
    fn solve(&self, b: &[f64; N]) -> [f64; N] {
        let mut y: [f64; N] = std::array::from_fn(|i| b[self.perm[i]]);
        for c in 0..N {
            for r in c + 1..N {
                y[r] -= self.l[r][c] * y[c];
            }
        }
        let mut x = [0.0f64; N];
        for c in (0..N).rev() {
            let mut s = y[c];
            for k in c + 1..N {
                s -= self.u[c][k] * x[k];
            }
            x[c] = s * self.inv_pivot[c];
        }
        x
    }
}

/// [`solve`], also returning the factors if `FACTORS` (else their `L`
/// and `P` are left unset, and the elimination is `solve`'s alone).
#[inline(always)]
fn solve_factored<const N: usize, const K: usize, const FACTORS: bool>(
    kin: &CableKinematics,
    wrenches: [&[f64; 6]; K],
    select: impl Fn(&[f64; 6]) -> [f64; N],
) -> ([[f64; N]; K], f64, Factors<N>) {
    let mut a = [[0.0f64; N]; N];
    for j in 0..N {
        // Column j: [e_j; e_j × Qa_j] (moment rows in N·m, so the pivot
        // ratio is relative to a 1 m lever arm).
        let e = kin.unit[j];
        let m = e.cross(&kin.attach_world_m[j]);
        let col = select(&[e.x, e.y, e.z, m.x, m.y, m.z]);
        for r in 0..N {
            a[r][j] = col[r];
        }
    }
    let mut b = wrenches.map(&select);
    let (mut pmin, mut pmax) = (f64::INFINITY, 0.0f64);
    // 1/pivot, reused by the back substitution (one division per row).
    let mut inv_pivot = [0.0f64; N];
    // The multipliers and the row order (unused, hence not computed, by
    // callers that need no further right-hand side).
    let mut l = [[0.0f64; N]; N];
    let mut perm: [usize; N] = std::array::from_fn(|i| i);
    for c in 0..N {
        // Partial pivoting by compare-and-swap against each lower row: the
        // largest entry of column c ends on the diagonal, and with constant
        // indices (N is fixed, the loops unroll) the matrix stays in registers.
        for r in c + 1..N {
            if a[r][c].abs() > a[c][c].abs() {
                // Columns before c hold round-off below the diagonal and
                // nothing the solution reads: only columns c.. move.
                let (top, rest) = a.split_at_mut(r);
                top[c][c..].swap_with_slice(&mut rest[0][c..]);
                if FACTORS {
                    l.swap(c, r);
                    perm.swap(c, r);
                }
                for b in &mut b {
                    b.swap(c, r);
                }
            }
        }
        let piv = a[c][c];
        pmin = pmin.min(piv.abs());
        pmax = pmax.max(piv.abs());
        if piv == 0.0 {
            let factors = Factors {
                u: a,
                l,
                perm,
                inv_pivot,
            };
            return ([[f64::NAN; N]; K], 0.0, factors);
        }
        let inv = 1.0 / piv;
        inv_pivot[c] = inv;
        let pivot_row = a[c];
        for r in c + 1..N {
            let f = a[r][c] * inv;
            if FACTORS {
                l[r][c] = f;
            }
            // Column c of the row becomes zero (not stored: it is never
            // read again), the columns after it are reduced.
            for k in c + 1..N {
                a[r][k] -= f * pivot_row[k];
            }
            for b in &mut b {
                b[r] -= f * b[c];
            }
        }
    }
    let mut x = [[0.0f64; N]; K];
    for (x, b) in x.iter_mut().zip(&b) {
        for c in (0..N).rev() {
            let mut s = b[c];
            for k in c + 1..N {
                s -= a[c][k] * x[k];
            }
            x[c] = s * inv_pivot[c];
        }
    }
    let factors = Factors {
        u: a,
        l,
        perm,
        inv_pivot,
    };
    (x, if pmax > 0.0 { pmin / pmax } else { 0.0 }, factors)
}

/// The fully actuated case `n = m`: the solutions of the square system for
/// `K` wrenches (one elimination), written into `out`.
#[inline(always)]
fn square<const K: usize>(
    robot: &Robot,
    kin: &CableKinematics,
    wrenches: [&[f64; 6]; K],
    out: &mut [Tensions; K],
) {
    fn store<const N: usize, const K: usize>(
        (x, r): ([[f64; N]; K], f64),
        out: &mut [Tensions; K],
    ) {
        for (out, x) in out.iter_mut().zip(&x) {
            out.tension_n[..N].copy_from_slice(x);
            out.pivot_ratio = r;
        }
    }
    match robot.kind {
        PlatformKind::PointMass => store(solve::<3, K>(kin, wrenches, |c| [c[0], c[1], c[2]]), out),
        PlatformKind::Planar => store(solve::<3, K>(kin, wrenches, |c| [c[0], c[1], c[5]]), out),
        PlatformKind::Rigid => store(solve::<6, K>(kin, wrenches, |c| *c), out),
    }
}

/// The wrench rows a platform kind balances: force `x, y, z`, moment `x, y, z`
/// (also the rows of `[e_j; e_j × Qa_j]` that move a cable's length).
pub fn balanced_rows(kind: PlatformKind) -> &'static [usize] {
    match kind {
        PlatformKind::PointMass => &[0, 1, 2],
        PlatformKind::Planar => &[0, 1, 5],
        PlatformKind::Rigid => &[0, 1, 2, 3, 4, 5],
    }
}

/// The redundant case `n > m`: the continuous distribution of
/// [`crate::tension_distribution::closest_to_reference`] in each cable's
/// range `[robot.min_tension_n, robot.tension_limit_n(j)]` about
/// [`Robot::reference_tension_n`]; returns the tensions and the pivot ratio
/// of the `m × n` structure matrix. Started from `guess`, the previous
/// sample's active set, which it replaces
/// ([`tension_distribution::closest_to_reference_from`]). Cold and out of
/// line, so the square path keeps its code layout.
#[cold]
#[inline(never)]
fn redundant(
    robot: &Robot,
    kin: &CableKinematics,
    wrench: &[f64; 6],
    guess: &mut ActiveSet,
) -> ([f64; MAX_CABLES], f64) {
    let sys = wrench_system(robot, kin, wrench);
    let ratio = tension_distribution::pivot_ratio_from(&sys, &mut guess.pivots);
    if !(ratio >= SINGULAR_PIVOT_RATIO) {
        return ([f64::NAN; MAX_CABLES], ratio);
    }
    let (upper, reference) = tension_range(robot);
    let lower = robot.min_tension_n;
    let bounds = &mut guess.bounds;
    match tension_distribution::closest_to_reference_from(&sys, lower, &upper, &reference, bounds) {
        Some(f) => (f, ratio),
        None => ([f64::NAN; MAX_CABLES], 0.0),
    }
}

/// Each cable's upper limit and reference tension.
fn tension_range(robot: &Robot) -> ([f64; MAX_CABLES], [f64; MAX_CABLES]) {
    robot.tension_ranges_n()
}

/// The balanced rows of `[e_j; e_j × Qa_j]` and of the required wrench.
fn wrench_system(robot: &Robot, kin: &CableKinematics, wrench: &[f64; 6]) -> WrenchSystem {
    let rows = balanced_rows(robot.kind);
    let mut sys = WrenchSystem::zeros(rows.len(), kin.n);
    let n = kin.n.min(MAX_CABLES);
    if robot.kind == PlatformKind::Rigid {
        // Every row, in order: no row table.
        for j in 0..n {
            let e = kin.unit[j];
            let m = e.cross(&kin.attach_world_m[j]);
            for (i, v) in [e.x, e.y, e.z, m.x, m.y, m.z].into_iter().enumerate() {
                sys.w[i][j] = v;
            }
        }
        sys.wrench = *wrench;
        return sys;
    }
    for j in 0..n {
        let e = kin.unit[j];
        let m = e.cross(&kin.attach_world_m[j]);
        let col = [e.x, e.y, e.z, m.x, m.y, m.z];
        for (i, &r) in rows.iter().enumerate() {
            sys.w[i][j] = col[r];
        }
    }
    for (i, &r) in rows.iter().enumerate() {
        sys.wrench[i] = wrench[r];
    }
    sys
}

/// A distribution affine in two motion parameters for a redundant robot
/// (`n > m`; the time-optimal path timing of [`crate::topp`]): with the
/// required wrench `w(u, x) = w₀ + w_u u + w_x x` at one pose (`motions`:
/// at rest, and the motions whose wrench differences from rest are `w_u`
/// and `w_x`), returns per cable `[A_j, B_j, C_j]` such that
/// `f = A u + B x + C` satisfies `W f = w(u, x)` for every `(u, x)`:
///
/// - `C`: the distribution closest to mid-range at rest, in the range
///   shrunk on both sides by half the max-margin LP's slack
///   `(t* − f_min)/2` (at most a quarter of the range), so that where the
///   pose holds statically every cable is strictly inside and the platform
///   may accelerate in every direction; where it does not, the
///   least-violating distribution;
/// - `A = W⁺ w_u`, `B = W⁺ w_x`, the minimum-norm solutions
///   (`W⁺ = Wᵀ(W Wᵀ)⁻¹`).
///
/// One member of the family `f_p + N λ` (a fixed particular + nullspace
/// form): any `(u, x)` at which it lies in `[f_min, f_max]` has a
/// distribution in range, so the verification's distribution is in range
/// there too.
pub fn affine_distribution(
    robot: &Robot,
    kin: &CableKinematics,
    motions: [&Motion; 3],
    lower_n: f64,
    upper_n: &[f64; MAX_CABLES],
) -> Result<[[f64; 3]; MAX_CABLES], Singular> {
    let [rest, unit_u, unit_x] = motions;
    let w0 = required_wrench(robot, rest);
    let sys = wrench_system(robot, kin, &w0);
    let ratio = tension_distribution::pivot_ratio(&sys);
    let p = rest.pose.position_m;
    let singular = |pivot_ratio| Singular {
        pivot_ratio,
        position_m: [p.x, p.y, p.z],
    };
    if !(ratio >= SINGULAR_PIVOT_RATIO) {
        return Err(singular(ratio));
    }
    let (m, n) = (sys.m, sys.n);
    let margin = tension_distribution::max_margin(&sys, upper_n).map_or(lower_n, |f| {
        f[..n].iter().copied().fold(f64::INFINITY, f64::min)
    });
    let width = (0..n)
        .map(|j| upper_n[j] - lower_n)
        .fold(f64::INFINITY, f64::min);
    let delta = (0.5 * (margin - lower_n)).clamp(0.0, 0.25 * width.max(0.0));
    let shrunk: [f64; MAX_CABLES] = std::array::from_fn(|j| upper_n[j] - delta);
    let reference: [f64; MAX_CABLES] = std::array::from_fn(|j| {
        if j < n {
            robot
                .reference_tension_n(j)
                .clamp(lower_n + delta, shrunk[j])
        } else {
            0.0
        }
    });
    let c = tension_distribution::closest_to_reference(&sys, lower_n + delta, &shrunk, &reference)
        .ok_or_else(|| singular(0.0))?;
    // W⁺ v = Wᵀ (W Wᵀ)⁻¹ v for the wrench differences.
    let w = nalgebra::DMatrix::from_fn(m, n, |i, j| sys.w[i][j]);
    let chol = (&w * w.transpose())
        .cholesky()
        .ok_or_else(|| singular(ratio))?;
    let rows = balanced_rows(robot.kind);
    let min_norm = |motion: &Motion| {
        let wm = required_wrench(robot, motion);
        let v = nalgebra::DVector::from_fn(m, |i, _| wm[rows[i]] - w0[rows[i]]);
        w.transpose() * chol.solve(&v)
    };
    let (a, b) = (min_norm(unit_u), min_norm(unit_x));
    let mut out = [[0.0; 3]; MAX_CABLES];
    for j in 0..n {
        out[j] = [a[j], b[j], c[j]];
    }
    if out[..n].iter().flatten().any(|v| !v.is_finite()) {
        return Err(singular(ratio));
    }
    Ok(out)
}

/// Cable tensions that produce `motion` (inverse dynamics, Eqs. 2.5, 3.6, 4.4–4.8).
///
/// With as many cables as degrees of freedom (the thesis' robots) the
/// solution is unique. With more (`n > m`, beyond the thesis) it is the
/// continuous distribution of [`crate::tension_distribution`]: the one
/// closest to the middle of every cable's tension range, inside the range
/// whenever any distribution is (else the max-margin one).
#[inline(always)]
pub fn tensions(
    robot: &Robot,
    kin: &CableKinematics,
    motion: &Motion,
) -> Result<Tensions, Singular> {
    tensions_warm(robot, kin, motion, &mut ActiveSet::default())
}

/// [`tensions`] for one sample of a stream: a redundant robot's
/// distribution is started from `guess`, the active set of the stream's
/// previous sample, and leaves this sample's there (warm start; the same
/// tensions up to round-off, see
/// [`tension_distribution::closest_to_reference_from`]). Square robots
/// ignore it.
#[inline(always)]
pub fn tensions_warm(
    robot: &Robot,
    kin: &CableKinematics,
    motion: &Motion,
    guess: &mut ActiveSet,
) -> Result<Tensions, Singular> {
    let wrench = required_wrench(robot, motion);
    let mut out = [Tensions {
        n: kin.n,
        tension_n: [0.0; MAX_CABLES],
        pivot_ratio: 0.0,
    }];
    if kin.n > robot.kind.dof() {
        let (f, r) = redundant(robot, kin, &wrench, guess);
        out[0].tension_n = f;
        out[0].pivot_ratio = r;
    } else {
        square(robot, kin, [&wrench], &mut out);
    }
    checked(out[0], motion)
}

/// `t`, or the singular pose it comes from (a pivot ratio below
/// [`SINGULAR_PIVOT_RATIO`] or a tension that is not finite).
#[inline(always)]
pub(crate) fn checked(t: Tensions, motion: &Motion) -> Result<Tensions, Singular> {
    if !(t.pivot_ratio >= SINGULAR_PIVOT_RATIO) || t.tension_n[..t.n].iter().any(|f| !f.is_finite())
    {
        let p = motion.pose.position_m;
        return Err(Singular {
            pivot_ratio: t.pivot_ratio,
            position_m: [p.x, p.y, p.z],
        });
    }
    Ok(t)
}

/// [`tensions`] at `motion` and [`holds_statically`] of its pose with the
/// lower limit `min_tension_n`, the same answers; for a square robot from
/// one elimination of the structure matrix (which depends on the pose
/// only) with the two wrenches `[m(g − p̈); Q(Iω̇ + ω × Iω)]` and `[m g; 0]`
/// (Eq. 4.5 and at rest), as verification needs both at every sample.
#[inline(always)]
pub fn tensions_and_static(
    robot: &Robot,
    kin: &CableKinematics,
    motion: &Motion,
    min_tension_n: f64,
) -> (Result<Tensions, Singular>, bool) {
    tensions_and_static_warm(robot, kin, motion, min_tension_n, &mut Warm::default())
}

/// The warm-start state of one stream of samples (verification's grid):
/// the previous sample's active sets of the distributions for the motion
/// and for its pose at rest ([`tensions_warm`]). Square robots have none.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Warm {
    pub motion: ActiveSet,
    pub rest: ActiveSet,
}

/// [`tensions_and_static`] for one sample of a stream (`warm`, as
/// [`tensions_warm`]).
#[inline(always)]
pub fn tensions_and_static_warm(
    robot: &Robot,
    kin: &CableKinematics,
    motion: &Motion,
    min_tension_n: f64,
    warm: &mut Warm,
) -> (Result<Tensions, Singular>, bool) {
    if kin.n != robot.kind.dof() {
        let held = holds_statically_warm(robot, kin, &motion.pose, min_tension_n, &mut warm.rest);
        return (tensions_warm(robot, kin, motion, &mut warm.motion), held);
    }
    let wrench = required_wrench(robot, motion);
    let at_rest = required_wrench(robot, &Motion::rest(motion.pose));
    let zero = Tensions {
        n: kin.n,
        tension_n: [0.0; MAX_CABLES],
        pivot_ratio: 0.0,
    };
    let mut out = [zero; 2];
    square(robot, kin, [&wrench, &at_rest], &mut out);
    let held =
        checked(out[1], motion).is_ok_and(|t| crate::robot::within_lower(t.min().1, min_tension_n));
    (checked(out[0], motion), held)
}

/// [`tensions`] at `motion` with their time derivative `ḟ`, for a square
/// robot without pulleys (`None` otherwise, and where singular), and, with
/// `static_lower`, [`holds_statically`] of its pose at that lower limit
/// (as [`tensions_and_static`]; `true` without). Differentiating
/// `A f = w` (the column-normalised structure matrix `A`, columns
/// `[e_j; e_j × Qa_j]`, Eqs. 4.4–4.5) gives `A ḟ = ẇ − Ȧ f`, solved with
/// the factors of the same elimination, where
///
/// ```text
/// ė_j = (ρ̇_j − e_j ρ̇_j)/ρ_j,   ρ̇_j = ṗ + ω_w × Qa_j,   d(Qa_j)/dt = ω_w × Qa_j,
/// d(e_j × Qa_j)/dt = ė_j × Qa_j + e_j × (ω_w × Qa_j)
/// ```
///
/// (`ω_w = Qω`), and `ẇ ≈ (w(later) − w(motion))/dt_s` from the motion
/// `later` at `t + dt_s` (the wrench alone, no second kinematics or
/// elimination). The tensions are [`tensions`]' bit for bit.
#[inline(always)]
pub fn tensions_with_rate(
    robot: &Robot,
    kin: &CableKinematics,
    motion: &Motion,
    later: &Motion,
    dt_s: f64,
    static_lower: Option<f64>,
) -> (Result<Tensions, Singular>, bool, Option<[f64; MAX_CABLES]>) {
    if kin.n != robot.kind.dof() || robot.cables.iter().any(|c| c.pulley.is_some()) {
        let held =
            static_lower.is_none_or(|lower| holds_statically(robot, kin, &motion.pose, lower));
        return (tensions(robot, kin, motion), held, None);
    }
    let wrench = required_wrench(robot, motion);
    let wrench_later = required_wrench(robot, later);
    let rate = RateProblem {
        robot,
        kin,
        motion,
        wrench: &wrench,
        wrench_later: &wrench_later,
        dt_s,
        static_lower,
    };
    match robot.kind {
        PlatformKind::PointMass => rate.solve::<3>(|c| [c[0], c[1], c[2]]),
        PlatformKind::Planar => rate.solve::<3>(|c| [c[0], c[1], c[5]]),
        PlatformKind::Rigid => rate.solve::<6>(|c| *c),
    }
}

/// The inputs of [`tensions_with_rate`] for a square robot: the sample,
/// its required wrench and the wrench `dt_s` later.
#[derive(Clone, Copy)]
struct RateProblem<'a> {
    robot: &'a Robot,
    kin: &'a CableKinematics,
    motion: &'a Motion,
    wrench: &'a [f64; 6],
    wrench_later: &'a [f64; 6],
    dt_s: f64,
    static_lower: Option<f64>,
}

impl RateProblem<'_> {
    /// [`tensions_with_rate`] for `N` cables and balanced rows `select`.
    #[inline(always)]
    fn solve<const N: usize>(
        self,
        select: impl Fn(&[f64; 6]) -> [f64; N],
    ) -> (Result<Tensions, Singular>, bool, Option<[f64; MAX_CABLES]>) {
        let RateProblem {
            robot,
            kin,
            motion,
            wrench,
            wrench_later,
            dt_s,
            static_lower,
        } = self;
        let zero = Tensions {
            n: kin.n,
            tension_n: [0.0; MAX_CABLES],
            pivot_ratio: 0.0,
        };
        let mut out = [zero; 2];
        let (ratio, factors, held) = match static_lower {
            Some(lower) => {
                let at_rest = required_wrench(robot, &Motion::rest(motion.pose));
                let (x, ratio, factors) =
                    solve_factored::<N, 2, true>(kin, [wrench, &at_rest], &select);
                out[1].tension_n[..N].copy_from_slice(&x[1]);
                out[1].pivot_ratio = ratio;
                out[0].tension_n[..N].copy_from_slice(&x[0]);
                let held = checked(out[1], motion)
                    .is_ok_and(|t| crate::robot::within_lower(t.min().1, lower));
                (ratio, factors, held)
            }
            None => {
                let (x, ratio, factors) = solve_factored::<N, 1, true>(kin, [wrench], &select);
                out[0].tension_n[..N].copy_from_slice(&x[0]);
                (ratio, factors, true)
            }
        };
        out[0].pivot_ratio = ratio;
        let ten = checked(out[0], motion);
        let Ok(t) = ten else {
            return (ten, held, None);
        };
        // ẇ − Ȧ f in the balanced rows.
        let inv_dt = 1.0 / dt_s;
        let mut rhs = select(&std::array::from_fn(|i| {
            (wrench_later[i] - wrench[i]) * inv_dt
        }));
        let point = robot.kind == PlatformKind::PointMass;
        let w_world = if point || motion.angular_velocity_rps == Vector3::zeros() {
            Vector3::zeros()
        } else {
            motion.pose.orientation * motion.angular_velocity_rps
        };
        for j in 0..N {
            let (e, qa) = (kin.unit[j], kin.attach_world_m[j]);
            let col = if point {
                // ρ̇_j = ṗ, and no moment rows.
                let e_dot =
                    (motion.velocity_mps - e * kin.rate_mps[j]) * (1.0 / kin.free_length_m[j]);
                select(&[e_dot.x, e_dot.y, e_dot.z, 0.0, 0.0, 0.0])
            } else {
                let wqa = w_world.cross(&qa);
                let e_dot = (motion.velocity_mps + wqa - e * kin.rate_mps[j])
                    * (1.0 / kin.free_length_m[j]);
                let m_dot = e_dot.cross(&qa) + e.cross(&wqa);
                select(&[e_dot.x, e_dot.y, e_dot.z, m_dot.x, m_dot.y, m_dot.z])
            };
            for i in 0..N {
                rhs[i] -= t.tension_n[j] * col[i];
            }
        }
        let rate = factors.solve(&rhs);
        let mut f_dot = [0.0; MAX_CABLES];
        f_dot[..N].copy_from_slice(&rate);
        (ten, held, Some(f_dot))
    }
}

/// [`inverse_dynamics`] with the kinematics written into `kin` (see
/// [`crate::kinematics::cable_kinematics_into`]): nothing is moved, which
/// for the square robots is a good part of a sample's cost.
#[inline(always)]
pub fn inverse_dynamics_into(
    robot: &Robot,
    motion: &Motion,
    kin: &mut CableKinematics,
) -> Result<Tensions, Singular> {
    cable_kinematics_into(robot, motion, kin);
    tensions(robot, kin, motion)
}

/// [`inverse_dynamics_into`] for one sample of a stream, the
/// distribution warm-started from `guess` (see [`tensions_warm`]).
#[inline(always)]
pub fn inverse_dynamics_warm(
    robot: &Robot,
    motion: &Motion,
    kin: &mut CableKinematics,
    guess: &mut ActiveSet,
) -> Result<Tensions, Singular> {
    cable_kinematics_into(robot, motion, kin);
    tensions_warm(robot, kin, motion, guess)
}

/// Kinematics and tensions in one call.
#[inline(always)]
pub fn inverse_dynamics(
    robot: &Robot,
    motion: &Motion,
) -> Result<(CableKinematics, Tensions), Singular> {
    let kin = cable_kinematics(robot, motion);
    let t = tensions(robot, &kin, motion)?;
    Ok((kin, t))
}

/// Tensions needed to hold `pose` at rest.
pub fn static_tensions(
    robot: &Robot,
    pose: &Pose,
) -> Result<(CableKinematics, Tensions), Singular> {
    inverse_dynamics(robot, &Motion::rest(*pose))
}

/// Whether holding `pose` at rest needs every tension at least `min_tension_n`
/// (the static workspace for `min_tension_n = 0`).
pub fn is_statically_feasible(robot: &Robot, pose: &Pose, min_tension_n: f64) -> bool {
    let kin = cable_kinematics(robot, &Motion::rest(*pose));
    holds_statically(robot, &kin, pose, min_tension_n)
}

/// [`is_statically_feasible`] for the pose whose cable geometry `kin` is
/// already known (the structure matrix depends on the pose only, so a
/// moving sample's kinematics serve its static check too).
///
/// Exact for redundant robots too: the distribution lies in its range
/// exactly when some distribution does, so for `min_tension_n` up to
/// `robot.min_tension_n` its smallest tension answers; above, the
/// max-margin LP does.
#[inline]
pub fn holds_statically(
    robot: &Robot,
    kin: &CableKinematics,
    pose: &Pose,
    min_tension_n: f64,
) -> bool {
    holds_statically_warm(robot, kin, pose, min_tension_n, &mut ActiveSet::default())
}

/// [`holds_statically`], the distribution at rest warm-started from
/// `guess` (see [`tensions_warm`]).
#[inline]
fn holds_statically_warm(
    robot: &Robot,
    kin: &CableKinematics,
    pose: &Pose,
    min_tension_n: f64,
    guess: &mut ActiveSet,
) -> bool {
    let rest = Motion::rest(*pose);
    match tensions_warm(robot, kin, &rest, guess) {
        Ok(t) if kin.n == robot.kind.dof() || min_tension_n <= robot.min_tension_n => {
            crate::robot::within_lower(t.min().1, min_tension_n)
        }
        Ok(_) => static_margin_n(robot, kin, pose)
            .is_some_and(|t| crate::robot::within_lower(t, min_tension_n)),
        Err(_) => false,
    }
}

/// The largest smallest tension any distribution holding `pose` at rest
/// can have within the upper limits (the max-margin LP; the square
/// solution's smallest tension when `n = m`). `None` if singular.
pub fn static_margin_n(robot: &Robot, kin: &CableKinematics, pose: &Pose) -> Option<f64> {
    let rest = Motion::rest(*pose);
    if kin.n == robot.kind.dof() {
        return tensions(robot, kin, &rest).ok().map(|t| t.min().1);
    }
    let sys = wrench_system(robot, kin, &required_wrench(robot, &rest));
    if !(tension_distribution::pivot_ratio(&sys) >= SINGULAR_PIVOT_RATIO) {
        return None;
    }
    let (upper, _) = tension_range(robot);
    let f = tension_distribution::max_margin(&sys, &upper)?;
    Some(f[..kin.n].iter().copied().fold(f64::INFINITY, f64::min))
}

/// The wrench `[Σ f_j(−e_j); Σ Qa_j × (−f_j e_j)]` that tensions `f` apply
/// to the platform (fixed frame, about the centre of mass).
pub fn cable_wrench(kin: &CableKinematics, tension_n: &[f64]) -> (Vector3<f64>, Vector3<f64>) {
    let mut force = Vector3::zeros();
    let mut moment = Vector3::zeros();
    for j in 0..kin.n {
        let pull = -kin.unit[j] * tension_n[j];
        force += pull;
        moment += kin.attach_world_m[j].cross(&pull);
    }
    (force, moment)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn centre_pose_of_3dof_is_symmetric() {
        let robot = Robot::laval_3dof();
        let (kin, t) = static_tensions(&robot, &Pose::at(Vector3::new(0.0, 0.0, -1.2))).unwrap();
        let k = t.stiffness_npm(&kin);
        // At rest, Σ k_j = −m g / z_s (Eq. 2.14), equally shared by symmetry.
        for kj in &k[..3] {
            assert_relative_eq!(*kj, 0.129 * 9.81 / 1.2 / 3.0, epsilon = 1e-12);
        }
    }

    /// One elimination for the motion and the pose at rest answers as
    /// `tensions` and `holds_statically` apart, bit for bit, for the
    /// square robots (moving, rotating, singular, outside the static
    /// workspace) and a redundant one.
    #[test]
    fn tensions_and_static_equal_the_two_solves() {
        use crate::quat;
        let mut four = Robot::laval_3dof();
        four.cables.push(crate::robot::Cable::new(
            Vector3::new(0.3, 0.3, 0.1),
            Vector3::zeros(),
        ));
        let cases = [
            (Robot::laval_3dof(), Vector3::new(0.1, 0.0, -1.0)),
            (Robot::laval_3dof(), Vector3::new(-0.5, 0.0, -1.0)),
            (Robot::laval_3dof(), Vector3::zeros()),
            (Robot::laval_planar(1.0), Vector3::new(1.5, 0.2, 0.0)),
            (Robot::laval_6dof(0.035), Vector3::new(0.1, -0.2, -1.4)),
            (four, Vector3::new(0.1, 0.1, -1.0)),
        ];
        for (robot, p) in cases {
            for k in 0..20 {
                let t = k as f64 * 0.31;
                let mut m = Motion::rest(Pose::at(p));
                m.velocity_mps = Vector3::new(0.3 * t.cos(), 0.2, -0.1 * t);
                m.acceleration_mps2 = Vector3::new(2.0 * t.sin(), -1.0, 3.0 * t.cos());
                if robot.kind != PlatformKind::PointMass {
                    let axis = if robot.kind == PlatformKind::Planar {
                        Vector3::z()
                    } else {
                        Vector3::new(0.3, -0.5, 0.8).normalize()
                    };
                    m.pose.orientation = quat::axis_angle(&axis, 0.2 * t.sin());
                    m.angular_velocity_rps = axis * (0.5 * t.cos());
                    m.angular_acceleration_rps2 = axis * (-0.7 * t.sin());
                }
                let kin = cable_kinematics(&robot, &m);
                for lower in [0.0, 0.3, -1.0] {
                    let (ten, held) = tensions_and_static(&robot, &kin, &m, lower);
                    assert_eq!(ten, tensions(&robot, &kin, &m), "{:?} {t}", robot.kind);
                    assert_eq!(held, holds_statically(&robot, &kin, &m.pose, lower));
                }
            }
        }
    }

    /// The analytic tension rate of `tensions_with_rate` equals the
    /// central difference of the tensions (to its truncation error) along
    /// translating and rotating motions of the point-mass, planar and
    /// rigid square robots; its tensions and static check are
    /// `tensions_and_static`'s bit for bit; a robot it does not cover
    /// (redundant) gets no rate.
    #[test]
    fn tension_rate_matches_central_difference() {
        use crate::quat;
        let motion_at = |kind: PlatformKind, p: Vector3<f64>, t: f64| {
            // p(t) = p + a sin(1.3t), an orientation swinging about `axis`.
            let a = Vector3::new(0.2, -0.1, 0.15);
            let (s, c) = (1.3 * t).sin_cos();
            let mut m = Motion::rest(Pose::at(p + a * s));
            m.velocity_mps = a * (1.3 * c);
            m.acceleration_mps2 = -a * (1.69 * s);
            if kind != PlatformKind::PointMass {
                let axis = if kind == PlatformKind::Planar {
                    Vector3::z()
                } else {
                    Vector3::new(0.3, -0.5, 0.8).normalize()
                };
                m.pose.orientation = quat::axis_angle(&axis, 0.3 * (0.9 * t).sin());
                m.angular_velocity_rps = axis * (0.27 * (0.9 * t).cos());
                m.angular_acceleration_rps2 = axis * (-0.243 * (0.9 * t).sin());
            }
            m
        };
        let cases = [
            (Robot::laval_3dof(), Vector3::new(0.1, 0.0, -1.1)),
            (Robot::laval_planar(1.0), Vector3::new(1.5, 0.2, 0.0)),
            (Robot::laval_6dof(0.035), Vector3::new(0.1, -0.2, -1.4)),
        ];
        let mut checked_rates = 0;
        for (robot, p) in cases {
            let f = |t: f64| {
                let m = motion_at(robot.kind, p, t);
                tensions(&robot, &cable_kinematics(&robot, &m), &m).unwrap()
            };
            for k in 0..40 {
                let t = 0.173 * k as f64;
                let (m, later) = (
                    motion_at(robot.kind, p, t),
                    motion_at(robot.kind, p, t + 1e-6),
                );
                let kin = cable_kinematics(&robot, &m);
                for lower in [Some(0.0), Some(0.3), None] {
                    let (ten, held, rate) =
                        tensions_with_rate(&robot, &kin, &m, &later, 1e-6, lower);
                    assert_eq!(ten, tensions(&robot, &kin, &m));
                    let static_ok =
                        lower.is_none_or(|l| holds_statically(&robot, &kin, &m.pose, l));
                    assert_eq!(held, static_ok);
                    let rate = rate.unwrap();
                    let h = 1e-4;
                    let (fp, fm) = (f(t + h), f(t - h));
                    let scale = 1.0
                        + ten.unwrap().tension_n[..kin.n]
                            .iter()
                            .fold(0.0f64, |s, v| s.max(v.abs()));
                    for j in 0..kin.n {
                        let fd = (fp.tension_n[j] - fm.tension_n[j]) / (2.0 * h);
                        assert!(
                            (rate[j] - fd).abs() <= 1e-5 * scale,
                            "{:?} t {t} cable {j}: {} vs {fd}",
                            robot.kind,
                            rate[j]
                        );
                        checked_rates += 1;
                    }
                }
            }
        }
        assert_eq!(checked_rates, 3 * 40 * (3 + 3 + 6));
        let mut four = Robot::laval_3dof();
        four.cables.push(crate::robot::Cable::new(
            Vector3::new(0.3, 0.3, 0.1),
            Vector3::zeros(),
        ));
        let m = motion_at(PlatformKind::PointMass, Vector3::new(0.1, 0.1, -1.0), 0.4);
        let kin = cable_kinematics(&four, &m);
        let (ten, _, rate) = tensions_with_rate(&four, &kin, &m, &m, 1e-6, None);
        assert_eq!(ten, tensions(&four, &kin, &m));
        assert!(rate.is_none());
    }

    #[test]
    fn point_in_anchor_plane_is_singular() {
        let robot = Robot::laval_3dof();
        let err = static_tensions(&robot, &Pose::at(Vector3::new(0.0, 0.0, 0.0))).unwrap_err();
        assert!(err.pivot_ratio < SINGULAR_PIVOT_RATIO);
    }

    #[test]
    fn outside_static_workspace_needs_negative_tension() {
        let robot = Robot::laval_3dof();
        assert!(is_statically_feasible(
            &robot,
            &Pose::at(Vector3::new(0.1, 0.0, -1.0)),
            0.0
        ));
        assert!(!is_statically_feasible(
            &robot,
            &Pose::at(Vector3::new(-0.5, 0.0, -1.0)),
            0.0
        ));
    }
}
