//! Tension distribution of redundantly actuated robots (more cables `n`
//! than degrees of freedom `m`). Beyond the thesis, which treats `n = m`.
//!
//! The wrench equation `W f = w` (`W` the `m × n` column-normalised
//! structure matrix of [`crate::dynamics`]) has the `(n − m)`-dimensional
//! family of solutions `f = f_p + N λ`. cspr uses one member everywhere
//! (verification, static workspace, equivalent springs, the real-time
//! supervisor): the **max-margin** distribution
//!
//! ```text
//! maximise t   subject to   W f = w,   t ≤ f_j ≤ f_max   (j = 1 … n)
//! ```
//!
//! so the smallest tension is the best any distribution within the upper
//! limit can achieve: a pose or motion is feasible (some `f` has every
//! `f_j ∈ [f_min, f_max]`) exactly when this smallest tension is `≥ f_min`.
//! Where no `f` with `W f = w` respects `f_max` at all, the upper limit is
//! dropped (the reported largest tension then exceeds it, which verification
//! reports). With `f_max = ∞` the problem is bounded whenever every cable
//! pulls the platform upwards (no positive combination of cable directions
//! cancels); otherwise (a cable at or above its anchor, which verification
//! rejects anyway) the tensions are capped at [`UNBOUNDED_CAP_N`].
//!
//! The optimum is unique at generic poses (a vertex of the feasible set,
//! `n − m + 1` cables at the minimum or at `f_max`), so tensions are
//! continuous along a motion with kinks where the set of active cables
//! changes; they can jump only where the optimal face is not a single point
//! (e.g. a minimal cable with a zero null-space component), while the
//! smallest tension itself is always continuous.
//!
//! The LP is solved exactly by a dense two-phase simplex with Bland's rule
//! (no cycling) on the stack, in the variables `y_j = f_j − t ≥ 0` and
//! `t = t⁺ − t⁻`: `m` equality rows `W y + (W 1) t = w`, and `n` rows
//! `y_j + t + s_j = f_max` when the limit is finite.

use crate::robot::MAX_CABLES;

/// Largest number of balanced wrench rows (the six-DOF platform).
pub const MAX_ROWS: usize = 6;

/// Tension cap [N] used only when the max-margin problem is unbounded
/// (see the module docs).
pub const UNBOUNDED_CAP_N: f64 = 1e6;

/// Entries of a pivot column smaller than this are treated as zero (the
/// tableau starts from the column-normalised `W`, entries of order 1).
const PIVOT_EPS: f64 = 1e-9;
/// Iterations before the anti-cycling rule takes over, and the hard bound.
const BLAND_AFTER: usize = 50;
/// Smallest pivot accepted without looking further, relative to the
/// largest entry of its column.
const PIVOT_REL: f64 = 1e-6;
const MAX_ITERATIONS: usize = 500;
/// Reduced costs smaller than this (relative) do not improve the objective.
const COST_EPS: f64 = 1e-11;
/// Phase-1 residual (relative to `1 + |w|`) accepted as feasible.
const FEASIBLE_EPS: f64 = 1e-9;

const ROWS: usize = MAX_ROWS + MAX_CABLES;
/// Columns: `y` (n), `t⁺`, `t⁻`, slacks (n), artificials (m).
const COLS: usize = 2 * MAX_CABLES + 2 + MAX_ROWS;

/// A structure matrix and wrench: `m` rows, `n` columns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrenchSystem {
    pub m: usize,
    pub n: usize,
    /// `W[i][j]`, rows `0..m`, columns `0..n`.
    pub w: [[f64; MAX_CABLES]; MAX_ROWS],
    /// The required wrench, rows `0..m`.
    pub wrench: [f64; MAX_ROWS],
}

impl WrenchSystem {
    /// An `m × n` system with every entry zero, to be filled in.
    pub fn zeros(m: usize, n: usize) -> WrenchSystem {
        WrenchSystem {
            m,
            n,
            w: [[0.0; MAX_CABLES]; MAX_ROWS],
            wrench: [0.0; MAX_ROWS],
        }
    }
}

/// Smallest over largest pivot of Gaussian elimination with complete
/// pivoting on `W` (`m × n`): 0 when `W` has rank below `m`, 1 for
/// orthonormal rows. The redundant counterpart of the square solver's
/// pivot ratio.
pub fn pivot_ratio(sys: &WrenchSystem) -> f64 {
    let (m, n) = (sys.m, sys.n);
    let mut a = sys.w;
    let mut cols: [usize; MAX_CABLES] = std::array::from_fn(|j| j);
    let (mut pmin, mut pmax) = (f64::INFINITY, 0.0f64);
    for c in 0..m {
        let (mut br, mut bc, mut best) = (c, c, -1.0);
        for (r, row) in a.iter().enumerate().take(m).skip(c) {
            for (k, &col) in cols.iter().enumerate().take(n).skip(c) {
                if row[col].abs() > best {
                    (br, bc, best) = (r, k, row[col].abs());
                }
            }
        }
        a.swap(c, br);
        cols.swap(c, bc);
        let piv = a[c][cols[c]];
        pmin = pmin.min(piv.abs());
        pmax = pmax.max(piv.abs());
        if piv == 0.0 {
            return 0.0;
        }
        let pivot_row = a[c];
        for row in a.iter_mut().take(m).skip(c + 1) {
            let f = row[cols[c]] / piv;
            for k in 0..n {
                row[k] -= f * pivot_row[k];
            }
        }
    }
    if pmax > 0.0 { pmin / pmax } else { 0.0 }
}

/// The dense tableau of the standard-form LP.
struct Tableau {
    rows: usize,
    cols: usize,
    a: [[f64; COLS]; ROWS],
    b: [f64; ROWS],
    /// Reduced costs of the current objective (maximised).
    obj: [f64; COLS],
    basis: [usize; ROWS],
    /// Columns allowed to enter the basis.
    allowed: [bool; COLS],
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outcome {
    Optimal,
    Unbounded,
}

impl Tableau {
    fn pivot(&mut self, r: usize, c: usize) {
        let inv = 1.0 / self.a[r][c];
        for k in 0..self.cols {
            self.a[r][k] *= inv;
        }
        self.b[r] *= inv;
        self.a[r][c] = 1.0;
        let prow = self.a[r];
        let pb = self.b[r];
        for i in 0..self.rows {
            if i != r {
                let f = self.a[i][c];
                if f != 0.0 {
                    for k in 0..self.cols {
                        self.a[i][k] -= f * prow[k];
                    }
                    self.a[i][c] = 0.0;
                    self.b[i] -= f * pb;
                }
            }
        }
        let f = self.obj[c];
        for k in 0..self.cols {
            self.obj[k] -= f * prow[k];
        }
        self.obj[c] = 0.0;
        self.basis[r] = c;
    }

    /// Set the objective `max c·x` and express it in the current basis.
    fn set_objective(&mut self, c: &[f64; COLS]) {
        self.obj = *c;
        for i in 0..self.rows {
            let cb = c[self.basis[i]];
            if cb != 0.0 {
                for k in 0..self.cols {
                    self.obj[k] -= cb * self.a[i][k];
                }
            }
        }
    }

    /// The leaving row for entering column `c`; `None` if nothing blocks
    /// (unbounded along `c`). Normally Harris' two-pass ratio test: the
    /// largest step keeping every basic variable ≥ −δ, then among the rows
    /// that block within it the largest pivot. With `bland`, the exact
    /// minimum ratio, ties to the smallest basis index (Bland's rule).
    fn leaving_row(&self, c: usize, bland: bool) -> Option<usize> {
        if bland {
            let mut leave: Option<(usize, f64)> = None;
            for i in 0..self.rows {
                let a = self.a[i][c];
                if a > PIVOT_EPS {
                    let ratio = self.b[i].max(0.0) / a;
                    let tie = 1e-14 * (1.0 + ratio);
                    leave = match leave {
                        Some((r, best))
                            if !(ratio < best - tie
                                || (ratio <= best + tie && self.basis[i] < self.basis[r])) =>
                        {
                            Some((r, best))
                        }
                        _ => Some((i, ratio)),
                    };
                }
            }
            return leave.map(|l| l.0);
        }
        let delta = |i: usize| FEASIBLE_EPS * (1.0 + self.b[i].abs());
        let mut theta = f64::INFINITY;
        for i in 0..self.rows {
            let a = self.a[i][c];
            if a > PIVOT_EPS {
                theta = theta.min((self.b[i].max(0.0) + delta(i)) / a);
            }
        }
        let mut leave: Option<usize> = None;
        for i in 0..self.rows {
            let a = self.a[i][c];
            if a > PIVOT_EPS
                && self.b[i].max(0.0) / a <= theta
                && leave.is_none_or(|r| a > self.a[r][c])
            {
                leave = Some(i);
            }
        }
        leave
    }

    /// Primal simplex from the current feasible basis. Entering column: the
    /// largest reduced cost whose pivot is sound (at least
    /// [`PIVOT_REL`] of its column's largest entry; else the soundest one),
    /// leaving row by [`Self::leaving_row`], so degenerate vertices (several
    /// cables at the same tension, common by symmetry) never pivot on
    /// round-off-sized entries. After [`BLAND_AFTER`] iterations both
    /// choices fall back to Bland's smallest-index rule, which cannot cycle.
    fn run(&mut self) -> Outcome {
        let scale = self.obj.iter().fold(1.0f64, |s, v| s.max(v.abs()));
        for it in 0..MAX_ITERATIONS {
            let bland = it >= BLAND_AFTER;
            let mut best: Option<(usize, usize, f64)> = None;
            let mut order = [0usize; COLS];
            let mut count = 0;
            for k in 0..self.cols {
                if self.allowed[k] && self.obj[k] > COST_EPS * scale {
                    order[count] = k;
                    count += 1;
                }
            }
            if count == 0 {
                return Outcome::Optimal;
            }
            if !bland {
                order[..count].sort_unstable_by(|&x, &y| self.obj[y].total_cmp(&self.obj[x]));
            }
            for &c in &order[..count] {
                let Some(r) = self.leaving_row(c, bland) else {
                    return Outcome::Unbounded;
                };
                let col_max = (0..self.rows).fold(0.0f64, |m, i| m.max(self.a[i][c].abs()));
                let quality = self.a[r][c] / col_max;
                if best.is_none_or(|b| quality > b.2) {
                    best = Some((r, c, quality));
                }
                if bland || quality >= PIVOT_REL {
                    best = Some((r, c, quality));
                    break;
                }
            }
            let Some((r, c, _)) = best else {
                return Outcome::Optimal;
            };
            self.pivot(r, c);
            // Round-off may leave a basic value at −δ: it is zero.
            for i in 0..self.rows {
                if self.b[i] < 0.0 {
                    self.b[i] = 0.0;
                }
            }
        }
        Outcome::Optimal
    }

    fn value(&self, col: usize) -> f64 {
        (0..self.rows)
            .find(|&i| self.basis[i] == col)
            .map_or(0.0, |i| self.b[i])
    }
}

/// `max t` s.t. `W f = w`, `t ≤ f ≤ upper` (`upper = ∞`: no upper rows).
/// `None` if infeasible; `Some(Err(()))` if unbounded.
#[allow(clippy::result_unit_err)]
fn solve_lp(sys: &WrenchSystem, upper: f64) -> Option<Result<[f64; MAX_CABLES], ()>> {
    let (m, n) = (sys.m, sys.n);
    let bounded = upper.is_finite();
    let rows = m + if bounded { n } else { 0 };
    // Column layout.
    let (tp, tm) = (n, n + 1);
    let slack = |j: usize| n + 2 + j;
    let art0 = n + 2 + if bounded { n } else { 0 };
    let cols = art0 + m;
    let mut t = Tableau {
        rows,
        cols,
        a: [[0.0; COLS]; ROWS],
        b: [0.0; ROWS],
        obj: [0.0; COLS],
        basis: [0; ROWS],
        allowed: [true; COLS],
    };
    for i in 0..m {
        let sign = if sys.wrench[i] < 0.0 { -1.0 } else { 1.0 };
        let row_sum: f64 = sys.w[i][..n].iter().sum();
        for j in 0..n {
            t.a[i][j] = sign * sys.w[i][j];
        }
        t.a[i][tp] = sign * row_sum;
        t.a[i][tm] = -sign * row_sum;
        t.a[i][art0 + i] = 1.0;
        t.b[i] = sign * sys.wrench[i];
        t.basis[i] = art0 + i;
    }
    if bounded {
        for j in 0..n {
            let r = m + j;
            t.a[r][j] = 1.0;
            t.a[r][tp] = 1.0;
            t.a[r][tm] = -1.0;
            t.a[r][slack(j)] = 1.0;
            t.b[r] = upper;
            t.basis[r] = slack(j);
        }
    }
    // Phase 1: maximise −Σ artificials.
    let mut c = [0.0; COLS];
    for ci in c.iter_mut().take(cols).skip(art0) {
        *ci = -1.0;
    }
    t.set_objective(&c);
    t.run();
    let residual: f64 = (0..rows)
        .filter(|&i| t.basis[i] >= art0)
        .map(|i| t.b[i].abs())
        .sum();
    let size = 1.0 + sys.wrench[..m].iter().map(|v| v.abs()).sum::<f64>();
    if residual > FEASIBLE_EPS * size {
        return None;
    }
    // Drive basic artificials (at zero) out of the basis, or leave them on a
    // redundant row; then forbid artificials.
    for i in 0..rows {
        if t.basis[i] >= art0 {
            let best = (0..art0)
                .max_by(|&x, &y| t.a[i][x].abs().total_cmp(&t.a[i][y].abs()))
                .filter(|&k| t.a[i][k].abs() > PIVOT_EPS);
            if let Some(k) = best {
                t.pivot(i, k);
            }
        }
    }
    for k in art0..cols {
        t.allowed[k] = false;
    }
    // Phase 2: maximise t = t⁺ − t⁻.
    let mut c = [0.0; COLS];
    c[tp] = 1.0;
    c[tm] = -1.0;
    t.set_objective(&c);
    if t.run() == Outcome::Unbounded {
        return Some(Err(()));
    }
    let margin = t.value(tp) - t.value(tm);
    let mut f = [0.0; MAX_CABLES];
    for (j, fj) in f.iter_mut().enumerate().take(n) {
        *fj = t.value(j) + margin;
    }
    Some(Ok(f))
}

/// The max-margin tension distribution of `sys` (see the module docs) with
/// the upper limit `max_tension_n` (`∞` for none). `None` only if `W f = w`
/// has no solution (a singular `W`; check [`pivot_ratio`] first).
pub fn max_margin(sys: &WrenchSystem, max_tension_n: f64) -> Option<[f64; MAX_CABLES]> {
    // Without the upper rows first (a tableau of m rows, not m + n): when its
    // optimum respects the limit it is also optimal with it.
    let free = match solve_lp(sys, f64::INFINITY)? {
        Ok(f) => f,
        Err(()) if max_tension_n.is_finite() => [f64::INFINITY; MAX_CABLES],
        Err(()) => return solve_lp(sys, UNBOUNDED_CAP_N)?.ok(),
    };
    if free[..sys.n].iter().all(|&f| f <= max_tension_n) {
        return Some(free);
    }
    match solve_lp(sys, max_tension_n) {
        Some(Ok(f)) => Some(f),
        // Infeasible: no f respects the limit; keep the unlimited optimum.
        _ if free[0].is_finite() => Some(free),
        _ => solve_lp(sys, UNBOUNDED_CAP_N)?.ok(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (xorshift) for random systems.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    fn random_system(rng: &mut Rng, m: usize, n: usize) -> WrenchSystem {
        let mut s = WrenchSystem::zeros(m, n);
        for i in 0..m {
            for j in 0..n {
                s.w[i][j] = rng.next();
            }
            s.wrench[i] = 5.0 * rng.next();
        }
        s
    }

    /// Solve a small dense square system (partial pivoting); `None` if singular.
    fn solve_square(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
        let k = b.len();
        for c in 0..k {
            let p = (c..k).max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs()))?;
            if a[p][c].abs() < 1e-10 {
                return None;
            }
            a.swap(c, p);
            b.swap(c, p);
            for r in c + 1..k {
                let f = a[r][c] / a[c][c];
                for q in c..k {
                    a[r][q] -= f * a[c][q];
                }
                b[r] -= f * b[c];
            }
        }
        let mut x = vec![0.0; k];
        for c in (0..k).rev() {
            let s: f64 = (c + 1..k).map(|q| a[c][q] * x[q]).sum();
            x[c] = (b[c] - s) / a[c][c];
        }
        Some(x)
    }

    /// Brute force: every vertex of `{(f, t) : W f = w, f_j ≥ t, f_j ≤ u}` is
    /// where `n + 1 − m` of the `2n` inequalities are tight; the best such
    /// feasible point gives the optimum `t*` (the LP is bounded in the tests).
    fn brute_force(sys: &WrenchSystem, upper: f64) -> Option<f64> {
        let (m, n) = (sys.m, sys.n);
        let ineq = if upper.is_finite() { 2 * n } else { n };
        let need = n + 1 - m;
        let mut best: Option<f64> = None;
        for mask in 0u32..(1 << ineq) {
            if mask.count_ones() as usize != need {
                continue;
            }
            // Unknowns (f_1..f_n, t): m equalities + `need` tight inequalities.
            let mut a = Vec::new();
            let mut b = Vec::new();
            for i in 0..m {
                let mut row = sys.w[i][..n].to_vec();
                row.push(0.0);
                a.push(row);
                b.push(sys.wrench[i]);
            }
            for q in 0..ineq {
                if mask & (1 << q) != 0 {
                    let mut row = vec![0.0; n + 1];
                    if q < n {
                        row[q] = 1.0;
                        row[n] = -1.0;
                        b.push(0.0);
                    } else {
                        row[q - n] = 1.0;
                        b.push(upper);
                    }
                    a.push(row);
                }
            }
            let Some(x) = solve_square(a, b) else {
                continue;
            };
            let t = x[n];
            let ok = (0..n).all(|j| x[j] >= t - 1e-9 && x[j] <= upper + 1e-9);
            if ok && best.is_none_or(|bt| t > bt) {
                best = Some(t);
            }
        }
        best
    }

    fn residual(sys: &WrenchSystem, f: &[f64; MAX_CABLES]) -> f64 {
        (0..sys.m)
            .map(|i| {
                let s: f64 = (0..sys.n).map(|j| sys.w[i][j] * f[j]).sum();
                (s - sys.wrench[i]).abs()
            })
            .fold(0.0, f64::max)
    }

    /// The simplex optimum equals the best vertex for random `W`, `w` of
    /// every shape cspr uses, with and without an upper limit.
    #[test]
    fn max_margin_matches_vertex_enumeration() {
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
        let mut compared = 0;
        for &(m, n) in &[(3, 4), (3, 5), (3, 6), (3, 8), (6, 7), (6, 8)] {
            for _ in 0..60 {
                let sys = random_system(&mut rng, m, n);
                for upper in [f64::INFINITY, 4.0] {
                    let Some(expect) = brute_force(&sys, upper) else {
                        continue;
                    };
                    let f = match solve_lp(&sys, upper) {
                        Some(Ok(f)) => f,
                        // Unbounded (a positive null-space direction): the
                        // vertices do not bound the optimum; only without a limit.
                        Some(Err(())) if !upper.is_finite() => continue,
                        _ => panic!("LP infeasible where a vertex exists ({m}×{n}, u = {upper})"),
                    };
                    let t = f[..n].iter().copied().fold(f64::INFINITY, f64::min);
                    assert!(residual(&sys, &f) < 1e-8, "W f ≠ w: {}", residual(&sys, &f));
                    assert!(f[..n].iter().all(|&x| x <= upper + 1e-8));
                    assert!(
                        (t - expect).abs() < 1e-7 * (1.0 + expect.abs()),
                        "{m}×{n}, u = {upper}: simplex {t}, vertices {expect}"
                    );
                    compared += 1;
                }
            }
        }
        assert!(compared > 300, "only {compared} bounded instances");
    }

    /// A degenerate vertex from an 8-cable platform a hair off its symmetry
    /// plane (several cables at the same tension, entries ~1e-7 from zero):
    /// the pivot choice must not amplify round-off.
    #[test]
    fn near_symmetric_eight_cable_system() {
        let w = [
            [
                -0.6723394012932142,
                -0.39497481411675717,
                -0.060380583071575976,
                0.32173796141877997,
                0.3217379862394062,
                -0.060380594301587966,
                -0.39497487634368683,
                -0.6723394329965341,
            ],
            [
                -0.1584969536040958,
                -0.4945943443040273,
                -0.5373857060100342,
                -0.2027300068915433,
                0.2027296419978421,
                0.5373854598606049,
                0.4945941036886406,
                0.15849666357187056,
            ],
            [
                -0.7230756842591952,
                -0.7741907586608759,
                -0.8411722702063077,
                -0.9248703846960624,
                -0.9248704560456229,
                -0.8411724266535329,
                -0.7741908806319793,
                -0.7230757183549207,
            ],
            [
                0.07230756842591952,
                0.0774190758660876,
                0.08411722702063078,
                0.09248703846960625,
                -0.09248704560456229,
                -0.0841172426653533,
                -0.07741908806319793,
                -0.07230757183549207,
            ],
            [
                -0.07230756842591952,
                -0.0774190758660876,
                0.08411722702063078,
                0.09248703846960625,
                0.09248704560456229,
                0.0841172426653533,
                -0.07741908806319793,
                -0.07230757183549207,
            ],
            [
                -0.05138424476891184,
                0.009961953018727016,
                -0.059776628908161024,
                0.01190079545272367,
                -0.011900834424156407,
                0.05977660541621929,
                -0.009961922734495372,
                0.05138427694246636,
            ],
        ];
        let sys = WrenchSystem {
            m: 6,
            n: 8,
            w,
            wrench: [
                -6.135404074687867,
                -4.337730605672579e-6,
                -21.085344167491574,
                0.0,
                0.0,
                0.0,
            ],
        };
        for upper in [f64::INFINITY, 60.0] {
            let expect = brute_force(&sys, upper).unwrap();
            let f = max_margin(&sys, upper).unwrap();
            let t = f[..8].iter().copied().fold(f64::INFINITY, f64::min);
            assert!(residual(&sys, &f) < 1e-9, "{f:?}");
            assert!(
                (t - expect).abs() < 1e-7,
                "u = {upper}: {t} vs {expect}: {f:?}"
            );
        }
    }

    /// With an upper limit no distribution can meet, the limit is dropped.
    #[test]
    fn impossible_upper_limit_falls_back_to_max_margin() {
        let mut s = WrenchSystem::zeros(1, 2);
        // f₁ + f₂ = 10: the max-margin distribution is (5, 5).
        s.w[0][0] = 1.0;
        s.w[0][1] = 1.0;
        s.wrench[0] = 10.0;
        let f = max_margin(&s, f64::INFINITY).unwrap();
        assert!((f[0] - 5.0).abs() < 1e-12 && (f[1] - 5.0).abs() < 1e-12);
        // f ≤ 4 is impossible (f₁ + f₂ = 10): the unlimited distribution is kept.
        let f = max_margin(&s, 4.0).unwrap();
        assert!((f[0] - 5.0).abs() < 1e-12 && (f[1] - 5.0).abs() < 1e-12);
        // f ≤ 6 is possible and the max-margin (5, 5) respects it.
        let f = max_margin(&s, 6.0).unwrap();
        assert!((f[0] - 5.0).abs() < 1e-12);
    }

    /// A positive null-space direction makes the problem unbounded: capped.
    #[test]
    fn unbounded_margin_is_capped() {
        let mut s = WrenchSystem::zeros(1, 2);
        s.w[0][0] = 1.0;
        s.w[0][1] = -1.0;
        s.wrench[0] = 2.0;
        let f = max_margin(&s, f64::INFINITY).unwrap();
        assert!((f[0] - UNBOUNDED_CAP_N).abs() < 1e-6, "{f:?}");
        assert!((f[0] - f[1] - 2.0).abs() < 1e-6);
    }

    #[test]
    fn rank_deficient_matrix_has_zero_pivot_ratio() {
        let mut s = WrenchSystem::zeros(2, 3);
        s.w[0][..3].copy_from_slice(&[1.0, 2.0, 3.0]);
        s.w[1][..3].copy_from_slice(&[2.0, 4.0, 6.0]);
        assert!(pivot_ratio(&s) < 1e-12);
        s.w[1][..3].copy_from_slice(&[0.0, 1.0, 0.0]);
        assert!(pivot_ratio(&s) > 0.1);
    }
}
