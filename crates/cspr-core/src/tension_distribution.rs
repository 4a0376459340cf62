//! Tension distribution of redundantly actuated robots (more cables `n`
//! than degrees of freedom `m`). Beyond the thesis, which treats `n = m`.
//!
//! The wrench equation `W f = w` (`W` the `m × n` column-normalised
//! structure matrix of [`crate::dynamics`]) has the `(n − m)`-dimensional
//! family of solutions `f = f_p + N λ`. Two questions are answered apart:
//!
//! - **Existence** (is there a distribution with every `f_j` in its range
//!   `[f_min, f_max,j]`?), exactly, by the **max-margin** LP
//!
//!   ```text
//!   maximise t   subject to   W f = w,   t ≤ f_j ≤ f_max,j   (j = 1 … n)
//!   ```
//!
//!   ([`max_margin`]): a distribution exists exactly when its margin `t*`
//!   reaches `f_min`. Its optimum is a vertex that can switch between
//!   equally good ones (ties, common by symmetry), so its tensions jump.
//! - **The tensions** cspr reports, plots, verifies and feeds forward: the
//!   unique, continuous distribution closest to a reference `r` inside the
//!   range ([`closest_to_reference`]),
//!
//!   ```text
//!   minimise ½‖f − r‖²   subject to   W f = w,   f_min ≤ f_j ≤ f_max,j,
//!   ```
//!
//!   a strictly convex QP (the minimum-norm distance to the middle of the
//!   range when `r` is the middle, as in Pott's closed form, with the range
//!   enforced exactly instead of by clipping). It lies in the range exactly
//!   when the LP says a distribution exists; where none does, it is the
//!   max-margin distribution (the least violation of the lower limit).
//!
//! Where no `f` respects `f_max` at all, the upper limit is dropped (the
//! reported largest tension then exceeds it, which verification reports).
//! Without an upper limit the LP is unbounded where the cables can tension
//! each other (a positive null vector of `W`: a fully constrained pose);
//! its margin is then capped at [`UNBOUNDED_CAP_N`], while the QP stays
//! bounded.
//!
//! The LP is solved exactly by a dense two-phase simplex on the stack
//! (Harris' ratio test, Bland's rule after [`BLAND_AFTER`] iterations), in
//! the variables `y_j = f_j − t ≥ 0` and `t = t⁺ − t⁻`: `m` equality rows
//! `W y + (W 1) t = w`, and one row `y_j + t + s_j = f_max,j` per limited
//! cable. The QP by a primal active-set method started from the LP's
//! solution, after the unconstrained minimiser (most poses) is tried.
//!
//! Two fast paths give the same answers with a proof instead of a search
//! (tested against the exact paths on random systems):
//! - the QP's optimum by clipping (`closest_by_clipping`, Pott's
//!   improved closed form): hold the cables outside the range at their
//!   bounds and solve again; accepted only where the KKT conditions hold,
//!   which for a strictly convex QP identify its unique optimum;
//! - the LP's optimum without upper limits at a guessed vertex
//!   (`certified_max_margin`): a few compact simplex steps on the
//!   `m × m` basis of the cables off the margin, accepted only with strictly
//!   positive duals (a certificate that the optimum is unique, hence the
//!   simplex's too). Otherwise the dense simplex runs as before.

use crate::robot::{MAX_CABLES, within_lower, within_upper};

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

/// The warm-start state of one stream of samples: which constraints the
/// previous sample's distribution met with equality ([`Bounds`]) and the
/// pivot order of its structure matrix's elimination ([`PivotOrder`]).
/// The motion is smooth, so the next sample's are almost always the same;
/// each is used only where it is verified, so it changes the work, not
/// the answer. `ActiveSet::default()` starts cold.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ActiveSet {
    /// The distribution's active constraints.
    pub bounds: Bounds,
    /// The pivots of [`pivot_ratio_from`].
    pub pivots: PivotOrder,
}

/// Which constraints a distribution met with equality, carried from one
/// sample of a stream to the next as the first guess of its solve (warm
/// start; [`closest_to_reference_from`]). A guess is used only where the
/// optimality conditions certify it, so it changes the work, not the
/// answer (the same optimum, up to round-off).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Bounds {
    /// No guess: the solve starts cold.
    #[default]
    Unknown,
    /// The QP's optimum with these cables held at a bound (`−1` the lower
    /// limit, `+1` the upper one, `0` free).
    Held([i8; MAX_CABLES]),
    /// No distribution lies in the range: the max-margin LP's vertex
    /// with these cables at the margin, and its factors' row order.
    Margin([bool; MAX_CABLES], LuOrder),
}

/// The row order of a margin vertex's LU factors (its partial pivots),
/// remembered for the next sample's vertex ([`Lu::new_from`]). Written
/// only from factors, so a permutation where it is one of the right size.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LuOrder([u8; MAX_ROWS]);

/// The pivot sequence of a [`pivot_ratio`] elimination, remembered for
/// the next sample of a stream ([`pivot_ratio_from`]): the rows and
/// columns of `W` in the order the steps took them as pivots. Written
/// only by the complete search, so a permutation of its system's rows and
/// columns.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PivotOrder {
    /// `[m, n, W]` of the elimination that found it (`m = 0`: none yet).
    shape: [u8; 3],
    /// Step `c`'s pivot row of `W`.
    rows: [u8; MAX_ROWS],
    /// Step `c`'s pivot column of `W` (then the columns never pivoted).
    cols: [u8; MAX_CABLES],
}

/// `f::<M>(args)` for the system's row count `M = m` (0 to
/// [`MAX_ROWS`]): the kernels below take the row count as a constant, so
/// their `m`-loops unroll and the `m × m` factors stay in registers.
macro_rules! by_rows {
    ($m:expr, $f:ident($($a:expr),* $(,)?)) => {
        match $m {
            0 => $f::<0>($($a),*),
            1 => $f::<1>($($a),*),
            2 => $f::<2>($($a),*),
            3 => $f::<3>($($a),*),
            4 => $f::<4>($($a),*),
            5 => $f::<5>($($a),*),
            6 => $f::<6>($($a),*),
            m => panic!("a wrench system has at most {MAX_ROWS} rows, got {m}"),
        }
    };
}

/// Smallest over largest pivot of Gaussian elimination with complete
/// pivoting on `W` (`m × n`): 0 when `W` has rank below `m`, 1 for
/// orthonormal rows. The redundant counterpart of the square solver's
/// pivot ratio.
pub fn pivot_ratio(sys: &WrenchSystem) -> f64 {
    pivot_ratio_from(sys, &mut PivotOrder::default())
}

/// [`pivot_ratio`], bit for bit, for one sample of a stream: `order`, the
/// previous sample's pivot sequence, is eliminated with directly (no
/// search between the steps, so no chain through it), and each step's
/// complete search runs beside it only to check that it picks the same
/// pivot (the same largest entry, the same first occurrence). The same
/// pivots make the same arithmetic, so a checked order gives the cold
/// ratio; where any step's differs, the elimination runs again with the
/// search (cold) and `order` becomes its pivots.
pub fn pivot_ratio_from(sys: &WrenchSystem, order: &mut PivotOrder) -> f64 {
    // The common shapes with the cable count a constant too (the loops
    // unroll): the 8-cable rigid platform, the 4-cable point mass.
    match (sys.m, sys.n) {
        (6, 8) => pivot_ratio_of::<6, 8>(sys, order),
        (3, 4) => pivot_ratio_of::<3, 4>(sys, order),
        _ => by_rows!(sys.m, pivot_ratio_rows(sys, order)),
    }
}

/// [`pivot_ratio_from`] of a system of `M` rows and any number of columns.
fn pivot_ratio_rows<const M: usize>(sys: &WrenchSystem, order: &mut PivotOrder) -> f64 {
    pivot_ratio_of::<M, MAX_CABLES>(sys, order)
}

/// [`pivot_ratio_from`] of a system of `M` rows, stored in `W` columns
/// (`W = n`, or [`MAX_CABLES`] for any `n`): warm with `order` where it
/// is of this shape and checks, else cold.
fn pivot_ratio_of<const M: usize, const W: usize>(
    sys: &WrenchSystem,
    order: &mut PivotOrder,
) -> f64 {
    let n = if W == MAX_CABLES { sys.n.min(W) } else { W };
    if M == 0 {
        return 0.0;
    }
    const { assert!(M * W <= u8::MAX as usize) };
    let shape = [M as u8, n as u8, W as u8];
    if order.shape == shape
        && let Some(ratio) = eliminate_in_order::<M, W>(sys, n, order)
    {
        return ratio;
    }
    // Every step's position on the diagonal until the search finds it
    // (the steps after a zero pivot keep theirs).
    let mut at: [u8; MAX_ROWS] = std::array::from_fn(|c| (c.min(M - 1) * W + c.min(n - 1)) as u8);
    let ratio = eliminate::<M, W>(sys, n, &mut at);
    // The swaps as permutations of `W`'s rows and columns.
    order.shape = shape;
    order.rows = std::array::from_fn(|i| i as u8);
    order.cols = std::array::from_fn(|j| j as u8);
    for (c, &at) in at.iter().enumerate().take(M) {
        order.rows.swap(c, at as usize / W);
        order.cols.swap(c, at as usize % W);
    }
    ratio
}

/// The warm elimination of [`pivot_ratio_of`]: `W`'s rows and columns
/// gathered in `order`'s pivot order, then eliminated on the diagonal (no
/// search and no swaps between the steps). Each step's pivot is checked
/// to be the only largest |entry| of its block, which makes it the one
/// the search picks (whatever the order of the block's rows and columns)
/// and so the arithmetic the cold elimination's: the same ratio bit for
/// bit. `None` where a check fails (ties too).
#[inline(always)]
fn eliminate_in_order<const M: usize, const W: usize>(
    sys: &WrenchSystem,
    n: usize,
    order: &PivotOrder,
) -> Option<f64> {
    let mut a = [[0.0; W]; M];
    for (row, &r) in a.iter_mut().zip(&order.rows) {
        let given = &sys.w[r as usize % M];
        for (v, &k) in row[..n].iter_mut().zip(&order.cols) {
            *v = given[k as usize % W];
        }
    }
    // The first pivot the only largest |entry| of `W`.
    let mut most = [-1.0f64; W];
    for (r, row) in a.iter().enumerate() {
        for (k, (m, v)) in most[..n].iter_mut().zip(row).enumerate() {
            if (r, k) != (0, 0) && v.abs() > *m {
                *m = v.abs();
            }
        }
    }
    let mut same = a[0][0].abs() > largest(&most[..n]);
    let (mut pmin, mut pmax) = (f64::INFINITY, 0.0f64);
    const { assert!(MAX_ROWS == 6) };
    macro_rules! steps {
        ($($c:literal)*) => {
            $(
                if $c < M
                    && !step_in_order::<$c, M, W>(&mut a, n, &mut same, &mut pmin, &mut pmax)
                {
                    return same.then_some(0.0);
                }
            )*
        };
    }
    steps!(0 1 2 3 4 5);
    same.then_some(if pmax > 0.0 { pmin / pmax } else { 0.0 })
}

/// The largest of `v` (−1 if empty), NaNs skipped.
#[inline(always)]
fn largest(v: &[f64]) -> f64 {
    let mut best = -1.0f64;
    for &x in v {
        if x > best {
            best = x;
        }
    }
    best
}

/// Step `C` of [`eliminate_in_order`]: the pivot `(C, C)` taken into
/// `pmin`, `pmax`, the rows below eliminated, and `same` kept only if the
/// next pivot `(C + 1, C + 1)` is the only largest |entry| of its block.
/// `false` for a zero pivot.
#[inline(always)]
fn step_in_order<const C: usize, const M: usize, const W: usize>(
    a: &mut [[f64; W]; M],
    n: usize,
    same: &mut bool,
    pmin: &mut f64,
    pmax: &mut f64,
) -> bool {
    let c = C;
    let piv = a[c][c];
    if piv.abs() < *pmin {
        *pmin = piv.abs();
    }
    if piv.abs() > *pmax {
        *pmax = piv.abs();
    }
    if piv == 0.0 {
        return false;
    }
    let pivot_row = a[c];
    let mut most = [-1.0f64; W];
    for (r, row) in a.iter_mut().enumerate().skip(c + 1) {
        let f = row[c] / piv;
        for k in c + 1..n {
            row[k] -= f * pivot_row[k];
            if (r, k) != (c + 1, c + 1) && row[k].abs() > most[k] {
                most[k] = row[k].abs();
            }
        }
    }
    if c + 1 < M {
        *same &= a[c + 1][c + 1].abs() > largest(&most[c + 1..n]);
    }
    true
}

/// The elimination of [`pivot_ratio_of`] (`M` rows, stored in `W`
/// columns, the first `n` used).
///
/// The pivots of the elimination as first written (search the remaining
/// block for its first largest entry in row-major order, swap it to the
/// diagonal, eliminate below it over every column), bit for bit, with less
/// work: each step's search runs as the previous step's elimination writes
/// the entries (in the same row-major order, so the same first largest
/// entry), and the elimination touches only the columns still to be
/// searched (the others are never read again).
///
/// Each step pivots where its search found, and `at` becomes those
/// positions.
#[inline(always)]
fn eliminate<const M: usize, const W: usize>(
    sys: &WrenchSystem,
    n: usize,
    at: &mut [u8; MAX_ROWS],
) -> f64 {
    let m = M;
    // Columns are swapped in place (not through an index table): the same
    // pivots in the same search order and the same operations on every
    // entry, so the same ratio bit for bit, at a fraction of the cost.
    let mut a = [[0.0; W]; M];
    for (row, given) in a.iter_mut().zip(&sys.w) {
        row.copy_from_slice(&given[..W]);
    }
    let (mut pmin, mut pmax) = (f64::INFINITY, 0.0f64);
    // The first largest |entry| in row-major order, as `r * W + k` (as in
    // each step: the columns' maxima, their largest, its first occurrence).
    let mut most = [-1.0f64; W];
    for row in &a {
        for (m, v) in most[..n].iter_mut().zip(row) {
            if v.abs() > *m {
                *m = v.abs();
            }
        }
    }
    let mut best = -1.0f64;
    for &v in &most[..n] {
        if v > best {
            best = v;
        }
    }
    let mut found = 0;
    'search: for (r, row) in a.iter().enumerate() {
        for (k, v) in row[..n].iter().enumerate() {
            if v.abs() == best {
                found = r * W + k;
                break 'search;
            }
        }
    }
    // One step per pivot, the step's index a constant (its loops unroll
    // where the column count is one too); as many steps as MAX_ROWS.
    const { assert!(MAX_ROWS == 6) };
    macro_rules! steps {
        ($($c:literal)*) => {
            $(
                if $c < m {
                    at[$c] = found as u8;
                    if !pivot_step::<$c, M, W>(&mut a, n, found, &mut found, &mut pmin, &mut pmax) {
                        return 0.0;
                    }
                }
            )*
        };
    }
    steps!(0 1 2 3 4 5);
    if pmax > 0.0 { pmin / pmax } else { 0.0 }
}

/// Step `C` of [`eliminate`]: the pivot at `at` (flat index `r * W + k`)
/// swapped to `(C, C)` and taken into `pmin`, `pmax`, the rows below
/// eliminated, and the next step's pivot searched into `next`. `false`
/// for a zero pivot. (No chain of comparisons entry by entry, each waiting
/// for the last: the next step's swap waits for the search, when cold.)
#[inline(always)]
fn pivot_step<const C: usize, const M: usize, const W: usize>(
    a: &mut [[f64; W]; M],
    n: usize,
    at: usize,
    next: &mut usize,
    pmin: &mut f64,
    pmax: &mut f64,
) -> bool {
    let c = C;
    let (br, bc) = (at / W, at % W);
    a.swap(c, br);
    if bc != c {
        for row in a[c..].iter_mut() {
            row.swap(c, bc);
        }
    }
    let piv = a[c][c];
    // `f64::min`/`max` without their NaN branch: a NaN pivot leaves
    // both, as they would (neither starts as NaN).
    if piv.abs() < *pmin {
        *pmin = piv.abs();
    }
    if piv.abs() > *pmax {
        *pmax = piv.abs();
    }
    if piv == 0.0 {
        return false;
    }
    let pivot_row = a[c];
    // Each column's largest |entry| below the pivot row as the rows are
    // eliminated (independent running maxima), then the largest of them,
    // then its first occurrence in row-major order: the entry the scan
    // entry by entry finds (NaNs compare false either way; all NaN, the
    // first entry of the block, as there).
    let mut most = [-1.0f64; W];
    for row in a.iter_mut().skip(c + 1) {
        let f = row[c] / piv;
        for k in c + 1..n {
            row[k] -= f * pivot_row[k];
            if row[k].abs() > most[k] {
                most[k] = row[k].abs();
            }
        }
    }
    let mut largest = -1.0f64;
    for &v in &most[c + 1..n] {
        if v > largest {
            largest = v;
        }
    }
    *next = (c + 1) * W + c + 1;
    'search: for (r, row) in a.iter().enumerate().skip(c + 1) {
        for k in c + 1..n {
            if row[k].abs() == largest {
                *next = r * W + k;
                break 'search;
            }
        }
    }
    true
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

/// `max t` s.t. `W f = w`, `t ≤ f_j ≤ upper_j` (one row per finite
/// `upper_j`). `None` if infeasible; `Some(Err(()))` if unbounded.
#[allow(clippy::result_unit_err)]
fn solve_lp(
    sys: &WrenchSystem,
    upper: &[f64; MAX_CABLES],
) -> Option<Result<[f64; MAX_CABLES], ()>> {
    let (m, n) = (sys.m, sys.n);
    let limited = upper[..n].iter().filter(|u| u.is_finite()).count();
    let rows = m + limited;
    // Column layout.
    let (tp, tm) = (n, n + 1);
    let slack = |k: usize| n + 2 + k;
    let art0 = n + 2 + limited;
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
    for (k, j) in (0..n).filter(|&j| upper[j].is_finite()).enumerate() {
        let r = m + k;
        t.a[r][j] = 1.0;
        t.a[r][tp] = 1.0;
        t.a[r][tm] = -1.0;
        t.a[r][slack(k)] = 1.0;
        t.b[r] = upper[j];
        t.basis[r] = slack(k);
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

/// LU factors of a square `k × k` matrix by Gaussian elimination with
/// partial pivoting (`K ≤ MAX_ROWS`), for solving with it and its transpose.
#[derive(Debug, Clone, Copy)]
struct Lu<const K: usize> {
    /// `U` on and above the diagonal, the multipliers of `L` below.
    a: [[f64; MAX_ROWS]; MAX_ROWS],
    /// Row `i` of the factored matrix is row `perm[i]` of the original.
    perm: [usize; MAX_ROWS],
    /// `1 / U_ii`.
    inv_diag: [f64; MAX_ROWS],
}

impl<const K: usize> Lu<K> {
    /// Factor `a`; `None` if a pivot is below `1e-12` of the largest entry.
    #[inline(always)]
    fn new(mut a: [[f64; MAX_ROWS]; MAX_ROWS]) -> Option<Lu<K>> {
        let k = K;
        // The largest |entry| (`f64::max` without its NaN branch: the same
        // value, as the scale never is NaN).
        let mut scale = 0.0f64;
        for row in &a[..k] {
            for v in &row[..k] {
                if v.abs() > scale {
                    scale = v.abs();
                }
            }
        }
        let mut perm: [usize; MAX_ROWS] = std::array::from_fn(|i| i);
        let mut inv_diag = [0.0; MAX_ROWS];
        // One step per column, its index a constant (the loops unroll).
        macro_rules! steps {
            ($($c:literal)*) => {
                $(
                    if $c < k && !Self::step::<$c>(&mut a, &mut perm, &mut inv_diag, scale) {
                        return None;
                    }
                )*
            };
        }
        const { assert!(MAX_ROWS == 6) };
        steps!(0 1 2 3 4 5);
        Some(Lu { a, perm, inv_diag })
    }

    /// [`Self::new`], bit for bit, started from `order`, the previous
    /// sample's row order, which it replaces by this one's: the rows
    /// gathered in that order and eliminated on the diagonal (no search
    /// and no swap between the steps), each pivot checked to be its
    /// column's only largest |entry| below the diagonal, so the one the
    /// search picks; where any is not, [`Self::new`].
    #[inline(always)]
    fn new_from(a: [[f64; MAX_ROWS]; MAX_ROWS], order: &mut LuOrder) -> Option<Lu<K>> {
        let k = K;
        // A permutation of the K rows (the default is not one for K > 1).
        let mut seen = 0u32;
        for &r in &order.0[..k] {
            seen |= 1 << (r as usize % MAX_ROWS);
        }
        if seen == (1 << k) - 1 && order.0[..k].iter().all(|&r| (r as usize) < k) {
            let perm: [usize; MAX_ROWS] = std::array::from_fn(|i| order.0[i] as usize % MAX_ROWS);
            let mut g: [[f64; MAX_ROWS]; MAX_ROWS] =
                std::array::from_fn(|i| if i < k { a[perm[i]] } else { a[i] });
            let mut scale = 0.0f64;
            for row in &a[..k] {
                for v in &row[..k] {
                    if v.abs() > scale {
                        scale = v.abs();
                    }
                }
            }
            let mut inv_diag = [0.0; MAX_ROWS];
            let mut same = true;
            let mut small = false;
            macro_rules! steps {
                ($($c:literal)*) => {
                    $(
                        if $c < k && !small {
                            small = !Self::step_in_order::<$c>(&mut g, &mut inv_diag, scale, &mut same);
                        }
                    )*
                };
            }
            const { assert!(MAX_ROWS == 6) };
            steps!(0 1 2 3 4 5);
            if same {
                return (!small).then_some(Lu {
                    a: g,
                    perm,
                    inv_diag,
                });
            }
        }
        Self::new_cold(a, order)
    }

    /// [`Self::new`] where [`Self::new_from`]'s order fails, `order` its
    /// row order (out of line: the warm path keeps its registers).
    #[cold]
    #[inline(never)]
    fn new_cold(a: [[f64; MAX_ROWS]; MAX_ROWS], order: &mut LuOrder) -> Option<Lu<K>> {
        let lu = Self::new(a);
        if let Some(lu) = &lu {
            order.0 = std::array::from_fn(|i| lu.perm[i] as u8);
        }
        lu
    }

    /// The elimination below pivot `(c, c)` (already in place): `1/U_cc`,
    /// the multipliers stored in `L`'s place, the rows below reduced.
    #[inline(always)]
    fn eliminate_below(
        c: usize,
        a: &mut [[f64; MAX_ROWS]; MAX_ROWS],
        inv_diag: &mut [f64; MAX_ROWS],
    ) {
        let k = K;
        let inv = 1.0 / a[c][c];
        inv_diag[c] = inv;
        let pivot_row = a[c];
        for r in c + 1..k {
            let f = a[r][c] * inv;
            a[r][c] = f;
            for q in c + 1..k {
                a[r][q] -= f * pivot_row[q];
            }
        }
    }

    /// Column `C` of [`Self::new_from`]: the pivot `(C, C)`, `same` kept
    /// only if it is the column's only largest |entry| on and below the
    /// diagonal; `false` if it is below `1e-12 * scale`.
    #[inline(always)]
    fn step_in_order<const C: usize>(
        a: &mut [[f64; MAX_ROWS]; MAX_ROWS],
        inv_diag: &mut [f64; MAX_ROWS],
        scale: f64,
        same: &mut bool,
    ) -> bool {
        let (c, k) = (C, K);
        let best = a[c][c].abs();
        for r in c + 1..k {
            *same &= best > a[r][c].abs();
        }
        if !(best > 1e-12 * scale) {
            return false;
        }
        Self::eliminate_below(c, a, inv_diag);
        true
    }

    /// Column `C` of [`Self::new`]: the partial pivot swapped up, the rows
    /// below eliminated; `false` if the pivot is below `1e-12 * scale`.
    #[inline(always)]
    fn step<const C: usize>(
        a: &mut [[f64; MAX_ROWS]; MAX_ROWS],
        perm: &mut [usize; MAX_ROWS],
        inv_diag: &mut [f64; MAX_ROWS],
        scale: f64,
    ) -> bool {
        let (c, k) = (C, K);
        // The first largest |entry| of the column, its value carried (no
        // load at the running index: the chain is the comparisons alone).
        let (mut p, mut best) = (c, a[c][c].abs());
        for r in c + 1..k {
            let v = a[r][c].abs();
            if v > best {
                p = r;
                best = v;
            }
        }
        if !(best > 1e-12 * scale) {
            return false;
        }
        a.swap(c, p);
        perm.swap(c, p);
        Self::eliminate_below(c, a, inv_diag);
        true
    }

    /// `x` with `A x = b`.
    #[inline(always)]
    fn solve(&self, b: &[f64; MAX_ROWS]) -> [f64; MAX_ROWS] {
        let (k, a) = (K, &self.a);
        let mut x: [f64; MAX_ROWS] =
            std::array::from_fn(|i| if i < k { b[self.perm[i]] } else { 0.0 });
        for r in 0..k {
            for q in 0..r {
                x[r] -= a[r][q] * x[q];
            }
        }
        for r in (0..k).rev() {
            for q in r + 1..k {
                x[r] -= a[r][q] * x[q];
            }
            x[r] *= self.inv_diag[r];
        }
        x
    }

    /// `y` with `Aᵀ y = b`.
    #[inline(always)]
    fn solve_transposed(&self, b: &[f64; MAX_ROWS]) -> [f64; MAX_ROWS] {
        let (k, a) = (K, &self.a);
        // P A = L U, so Aᵀ y = b is Uᵀ Lᵀ (P y) = b.
        let mut z = *b;
        for r in 0..k {
            for q in 0..r {
                z[r] -= a[q][r] * z[q];
            }
            z[r] *= self.inv_diag[r];
        }
        for r in (0..k).rev() {
            for q in r + 1..k {
                z[r] -= a[q][r] * z[q];
            }
        }
        let mut y = [0.0; MAX_ROWS];
        for i in 0..k {
            y[self.perm[i]] = z[i];
        }
        y
    }
}

/// Smallest dual value `λ_j` (of the `Σλ = 1` normalisation) a cable at
/// the margin must have for [`certified_max_margin`] to accept its vertex.
const MARGIN_DUAL_EPS: f64 = 1e-9;

/// The max-margin LP without upper limits (`max t` s.t. `W f = w`,
/// `f_j ≥ t`) solved at a guessed vertex and accepted only with a
/// certificate that it is the unique optimum. The guess: the `n + 1 − m`
/// cables smallest in `hint` are at the margin, `f_j = t` for `j ∈ S`,
/// which with `W f = w` is the `m × m` system `[W_S 1, W_{∉S}] (t, f_{∉S}) = w`.
/// It is optimal when the other cables are at least `t` (primal
/// feasibility) and the dual `ν` of `[W_S 1, W_{∉S}]ᵀ ν = e₁` gives every
/// cable at the margin a positive `λ_j = W_jᵀν` (dual feasibility,
/// `Σ_S λ_j = 1`); strictly positive `λ_S` makes the optimum unique, so it
/// is the simplex's answer too. `None` where the guess is not certified
/// (the caller solves the LP).
fn certified_max_margin<const M: usize>(
    sys: &WrenchSystem,
    hint: &[f64; MAX_CABLES],
) -> Option<([f64; MAX_CABLES], [bool; MAX_CABLES])> {
    let (m, n) = (M, sys.n);
    if n <= m || m == 0 {
        return None;
    }
    // order[..at_margin] is S, the rest B; first guess: the n + 1 − m
    // smallest entries of the hint.
    let mut order: [usize; MAX_CABLES] = std::array::from_fn(|j| j);
    order[..n].sort_unstable_by(|&x, &y| hint[x].total_cmp(&hint[y]).then(x.cmp(&y)));
    margin_walk::<M>(sys, order, CERTIFY_STEPS, &mut LuOrder::default())
}

/// [`certified_max_margin`] from the guess that the cables of `margin`
/// (`n + 1 − m` of them) are at the margin (the previous sample's vertex).
fn certified_max_margin_at<const M: usize>(
    sys: &WrenchSystem,
    margin: &[bool; MAX_CABLES],
    lu: &mut LuOrder,
) -> Option<([f64; MAX_CABLES], [bool; MAX_CABLES])> {
    let (m, n) = (M, sys.n);
    if n <= m || m == 0 || margin[..n].iter().filter(|&&b| b).count() != n + 1 - m {
        return None;
    }
    let mut order = [0usize; MAX_CABLES];
    let (mut s, mut b) = (0, n + 1 - m);
    for (j, &at) in margin.iter().enumerate().take(n) {
        if at {
            order[s] = j;
            s += 1;
        } else {
            order[b] = j;
            b += 1;
        }
    }
    margin_walk::<M>(sys, order, WARM_STEPS, lu)
}

/// Steps of [`certified_max_margin_at`]: a guess from the previous sample
/// is certified at once or after a step or two; one that needs more is
/// left to the cold solve instead of walking on.
const WARM_STEPS: usize = 3;

/// At most `steps` compact simplex steps of [`certified_max_margin`] from
/// the vertex with the cables `order[..n + 1 − m]` at the margin; the certified
/// optimum and its cables at the margin. Each vertex is factored with its
/// two sets in ascending cable order, so a vertex's tensions depend on
/// its set alone (the same bits whichever guess or walk reached it).
fn margin_walk<const M: usize>(
    sys: &WrenchSystem,
    mut order: [usize; MAX_CABLES],
    steps: usize,
    lu: &mut LuOrder,
) -> Option<([f64; MAX_CABLES], [bool; MAX_CABLES])> {
    let n = sys.n;
    let at_margin = n + 1 - M;
    let mut order_vertex = |order: &mut [usize; MAX_CABLES]| {
        order[..at_margin].sort_unstable();
        order[at_margin..n].sort_unstable();
        MarginVertex::<M>::at(sys, order, at_margin, lu)
    };
    let mut vertex = order_vertex(&mut order)?;
    for _ in 0..steps {
        let low_b = vertex.lowest_basic(&order, at_margin);
        let low_s = vertex.lowest_dual(sys, &order, at_margin);
        match (low_b, low_s) {
            (None, None) => {
                let mut margin = [false; MAX_CABLES];
                for &j in &order[..at_margin] {
                    margin[j] = true;
                }
                return Some((vertex.f, margin));
            }
            // Primal simplex step: the cable at the margin with λ_j < 0
            // rises, the first basic cable to fall to the margin replaces it.
            (None, Some(s_pos)) => {
                let b_pos = vertex.ratio_test(sys, &order, at_margin, order[s_pos])?;
                order.swap(s_pos, b_pos);
                vertex = order_vertex(&mut order)?;
            }
            // Dual simplex step: the basic cable below the margin joins
            // it; the cable leaving the margin is the one whose rise lifts
            // it fastest relative to its dual value (the dual ratio test),
            // so the duals stay positive.
            (Some(b_pos), None) => {
                let s_pos = vertex.dual_ratio_test(sys, &order, at_margin, b_pos)?;
                order.swap(s_pos, b_pos);
                vertex = order_vertex(&mut order)?;
            }
            // Neither: exchange the two offenders (a guess; the
            // certificate still decides).
            (Some(b_pos), Some(s_pos)) => {
                order.swap(s_pos, b_pos);
                vertex = order_vertex(&mut order)?;
            }
        }
    }
    None
}

/// Steps of [`certified_max_margin`] before it leaves the LP to the simplex
/// (random systems of every shape: 98.6 % certified within it; a walk that
/// goes on is mostly cycling among degenerate vertices of a symmetric
/// robot, which the simplex settles at once: the static-workspace slices
/// of `examples/8cable-rigid-ellipse.json` took 43 % fewer instructions
/// than with 24 steps).
const CERTIFY_STEPS: usize = MAX_CABLES / 2;

/// A vertex of the max-margin LP: the cables `order[..s]` at the margin
/// `t`, the others basic; its tensions and the dual `ν`.
#[derive(Debug, Clone, Copy)]
struct MarginVertex<const M: usize> {
    lu: Lu<M>,
    f: [f64; MAX_CABLES],
    /// The margin `t`.
    f_t: f64,
    nu: [f64; MAX_ROWS],
    /// Round-off allowance on `f_j ≥ t`.
    tol: f64,
}

impl<const M: usize> MarginVertex<M> {
    fn at(
        sys: &WrenchSystem,
        order: &[usize; MAX_CABLES],
        s: usize,
        lu_order: &mut LuOrder,
    ) -> Option<MarginVertex<M>> {
        let (m, n) = (M, sys.n);
        // Column by column (one bound check per cable). The first: the sum
        // of the margin cables' columns, from the first (as `Iterator::sum`
        // from −0.0 would: the same bits).
        let mut a = [[0.0; MAX_ROWS]; MAX_ROWS];
        let col = |j: usize| -> [f64; M] {
            let j = j.min(MAX_CABLES - 1);
            std::array::from_fn(|i| sys.w[i][j])
        };
        let first = col(order[0]);
        for i in 0..m {
            a[i][0] = first[i];
        }
        for &j in &order[1..s] {
            let w = col(j);
            for i in 0..m {
                a[i][0] += w[i];
            }
        }
        for (c, &j) in order[s..n].iter().enumerate() {
            let w = col(j);
            for i in 0..m {
                a[i][c + 1] = w[i];
            }
        }
        let lu = Lu::<M>::new_from(a, lu_order)?;
        let x = lu.solve(&sys.wrench);
        let t = x[0];
        if !t.is_finite() {
            return None;
        }
        let mut f = [0.0; MAX_CABLES];
        for &j in &order[..s] {
            f[j] = t;
        }
        for (c, &j) in order[s..n].iter().enumerate() {
            f[j] = x[c + 1];
        }
        // The largest |f_j| (`f64::max` without its NaN branch: the same,
        // as the running value never is NaN).
        let largest = f[..n]
            .iter()
            .fold(0.0f64, |s, v| if v.abs() > s { v.abs() } else { s });
        let tol = 1e-12 * (1.0 + largest);
        let mut e1 = [0.0; MAX_ROWS];
        e1[0] = 1.0;
        let nu = lu.solve_transposed(&e1);
        Some(MarginVertex {
            lu,
            f,
            f_t: t,
            nu,
            tol,
        })
    }

    /// Position in `order` of the basic cable furthest below the margin.
    fn lowest_basic(&self, order: &[usize; MAX_CABLES], s: usize) -> Option<usize> {
        let n = M + s - 1;
        (s..n)
            .filter(|&p| self.f[order[p]] < self.f_t - self.tol)
            .min_by(|&x, &y| self.f[order[x]].total_cmp(&self.f[order[y]]))
    }

    /// Position in `order` of the cable at the margin with the smallest
    /// dual value `λ_j = W_jᵀν`, if it is not positive.
    fn lowest_dual(
        &self,
        sys: &WrenchSystem,
        order: &[usize; MAX_CABLES],
        s: usize,
    ) -> Option<usize> {
        let lambda = |p: usize| -> f64 { (0..M).map(|i| sys.w[i][order[p]] * self.nu[i]).sum() };
        (0..s)
            .map(|p| (p, lambda(p)))
            .filter(|&(_, l)| !(l > MARGIN_DUAL_EPS))
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .map(|(p, _)| p)
    }

    /// The dual ratio test for the basic cable at `order[b]` below the
    /// margin: raising the margin cable `order[p]` by `σ` changes `f_b − t`
    /// by `−σ ρᵀW_j` with `ρ = A⁻ᵀ(e_b − e₁)`; among those that lift it
    /// (`ρᵀW_j < 0`), the position `p` of the smallest `λ_j / |ρᵀW_j|`.
    fn dual_ratio_test(
        &self,
        sys: &WrenchSystem,
        order: &[usize; MAX_CABLES],
        s: usize,
        b: usize,
    ) -> Option<usize> {
        let m = M;
        let mut e = [0.0; MAX_ROWS];
        e[b - s + 1] = 1.0;
        e[0] -= 1.0;
        let rho = self.lu.solve_transposed(&e);
        let mut best: Option<(usize, f64)> = None;
        for p in 0..s {
            let j = order[p];
            let fall: f64 = (0..m).map(|i| sys.w[i][j] * rho[i]).sum();
            if fall < -1e-12 {
                let lambda: f64 = (0..m).map(|i| sys.w[i][j] * self.nu[i]).sum();
                let ratio = lambda.max(0.0) / -fall;
                if best.is_none_or(|q| ratio < q.1) {
                    best = Some((p, ratio));
                }
            }
        }
        best.map(|q| q.0)
    }

    /// Raising cable `j` off the margin moves the vertex along
    /// `x(σ) = x − σ A⁻¹W_j`; the position in `order` of the basic cable
    /// that reaches the margin first. `None` if none does (unbounded).
    fn ratio_test(
        &self,
        sys: &WrenchSystem,
        order: &[usize; MAX_CABLES],
        s: usize,
        j: usize,
    ) -> Option<usize> {
        let (m, n) = (M, sys.n);
        let col: [f64; MAX_ROWS] = std::array::from_fn(|i| if i < m { sys.w[i][j] } else { 0.0 });
        let dx = self.lu.solve(&col);
        let mut best: Option<(usize, f64)> = None;
        for p in s..n {
            let fall = dx[p - s + 1] - dx[0];
            if fall > 1e-12 {
                let ratio = (self.f[order[p]] - self.f_t).max(0.0) / fall;
                if best.is_none_or(|b| ratio < b.1) {
                    best = Some((p, ratio));
                }
            }
        }
        best.map(|b| b.0)
    }
}

/// The max-margin tension distribution of `sys` (see the module docs) with
/// the per-cable upper limits `upper_n` (`∞` for none). `None` only if
/// `W f = w` has no solution (a singular `W`; check [`pivot_ratio`] first).
pub fn max_margin(sys: &WrenchSystem, upper_n: &[f64; MAX_CABLES]) -> Option<[f64; MAX_CABLES]> {
    by_rows!(sys.m, max_margin_rows(sys, upper_n))
}

/// [`max_margin`] of a system of `M` rows.
fn max_margin_rows<const M: usize>(
    sys: &WrenchSystem,
    upper_n: &[f64; MAX_CABLES],
) -> Option<[f64; MAX_CABLES]> {
    // The minimum-norm solution orders the cables for the certified guess.
    let hint =
        solve_held::<M>(sys, &[0; MAX_CABLES], 0.0, upper_n, &[0.0; MAX_CABLES]).map(|h| h.0);
    max_margin_from::<M>(sys, upper_n, hint.as_ref()).map(|x| x.0)
}

/// [`max_margin`], guessing the optimal vertex from `hint` (a solution of
/// `W f = w` whose smallest entries are likely the cables at the margin).
fn max_margin_from<const M: usize>(
    sys: &WrenchSystem,
    upper_n: &[f64; MAX_CABLES],
    hint: Option<&[f64; MAX_CABLES]>,
) -> Option<([f64; MAX_CABLES], Option<[bool; MAX_CABLES]>)> {
    let n = sys.n;
    let unlimited = [f64::INFINITY; MAX_CABLES];
    let capped: [f64; MAX_CABLES] = std::array::from_fn(|j| upper_n[j].min(UNBOUNDED_CAP_N));
    let any_limit = upper_n[..n].iter().any(|u| u.is_finite());
    // Without the upper rows first (a tableau of m rows, not m + n): when its
    // optimum respects the limits it is also optimal with them. Its optimum
    // is certified from a guessed vertex where that works (most poses).
    let certified = hint.and_then(|h| certified_max_margin::<M>(sys, h));
    let margin = certified.map(|c| c.1);
    let free = match certified
        .map(|c| Ok(c.0))
        .or_else(|| solve_lp(sys, &unlimited))?
    {
        Ok(f) => f,
        Err(()) if any_limit => unlimited,
        Err(()) => return Some((solve_lp(sys, &capped)?.ok()?, None)),
    };
    if (0..n).all(|j| within_upper(free[j], upper_n[j])) {
        return Some((free, margin));
    }
    let f = match solve_lp(sys, upper_n) {
        Some(Ok(f)) => Some(f),
        // Unbounded along the unlimited cables: cap them.
        Some(Err(())) => solve_lp(sys, &capped)?.ok(),
        // Infeasible: no f respects the limits; keep the unlimited optimum.
        None if free[0].is_finite() => Some(free),
        None => solve_lp(sys, &[UNBOUNDED_CAP_N; MAX_CABLES])?.ok(),
    };
    Some((f?, None))
}

/// Largest number of active-set iterations of [`closest_in_range`] (each
/// frees or holds one cable; a generic solve needs a handful).
const QP_ITERATIONS: usize = 8 * MAX_CABLES;
/// A step shorter than this (relative to the tensions) is no step.
const STEP_EPS: f64 = 1e-12;
/// A multiplier above `−MULT_EPS` (relative) keeps its cable held.
const MULT_EPS: f64 = 1e-10;

/// Solve `G μ = b` for the symmetric positive definite `k × k` matrix `G`
/// (Cholesky on the stack); `None` if a pivot is below `1e-12` of the
/// largest diagonal entry (a rank-deficient `W_F`).
fn cholesky_solve<const K: usize>(
    mut g: [[f64; MAX_ROWS]; MAX_ROWS],
    mut b: [f64; MAX_ROWS],
) -> Option<[f64; MAX_ROWS]> {
    let k = K;
    let scale = (0..k).fold(0.0f64, |s, i| s.max(g[i][i]));
    if !(scale > 0.0) {
        return None;
    }
    for c in 0..k {
        let mut d = g[c][c];
        for q in 0..c {
            d -= g[c][q] * g[c][q];
        }
        if !(d > 1e-12 * scale) {
            return None;
        }
        let d = d.sqrt();
        g[c][c] = d;
        for r in c + 1..k {
            let mut s = g[r][c];
            for q in 0..c {
                s -= g[r][q] * g[c][q];
            }
            g[r][c] = s / d;
        }
    }
    for c in 0..k {
        let mut s = b[c];
        for q in 0..c {
            s -= g[c][q] * b[q];
        }
        b[c] = s / g[c][c];
    }
    for c in (0..k).rev() {
        let mut s = b[c];
        for q in c + 1..k {
            s -= g[q][c] * b[q];
        }
        b[c] = s / g[c][c];
    }
    Some(b)
}

/// The correction `p` that moves the free cables (`held[j] == 0`) of `x`
/// as close to `r` as `W p = 0` allows, `p_F = d_F − W_Fᵀ μ` with
/// `W_F W_Fᵀ μ = W_F d_F`, `d = r − x`; and `μ`. `None` if `W_F` has rank
/// below `m`.
fn free_step<const M: usize>(
    sys: &WrenchSystem,
    held: &[i8; MAX_CABLES],
    r: &[f64; MAX_CABLES],
    x: &[f64; MAX_CABLES],
) -> Option<([f64; MAX_CABLES], [f64; MAX_ROWS])> {
    let (m, n) = (M, sys.n);
    let mut d = [0.0; MAX_CABLES];
    for j in 0..n {
        if held[j] == 0 {
            d[j] = r[j] - x[j];
        }
    }
    let mut g = [[0.0; MAX_ROWS]; MAX_ROWS];
    let mut b = [0.0; MAX_ROWS];
    for i in 0..m {
        for k in 0..=i {
            let mut s = 0.0;
            for j in 0..n {
                if held[j] == 0 {
                    s += sys.w[i][j] * sys.w[k][j];
                }
            }
            g[i][k] = s;
            g[k][i] = s;
        }
        b[i] = (0..n).map(|j| sys.w[i][j] * d[j]).sum();
    }
    let mu = cholesky_solve::<M>(g, b)?;
    let mut p = [0.0; MAX_CABLES];
    for j in 0..n {
        if held[j] == 0 {
            p[j] = d[j] - (0..m).map(|i| sys.w[i][j] * mu[i]).sum::<f64>();
        }
    }
    Some((p, mu))
}

/// Primal active-set method for `min ½‖f − r‖²` subject to `W f = w`,
/// `lower ≤ f ≤ upper`, from the feasible `x` (Nocedal and Wright, Alg. 16.3,
/// with bounds as the inequalities): move the free cables towards `r`
/// within the null space of `W`, hold a cable at the bound that blocks the
/// step, and free a held cable whose multiplier has the wrong sign, until
/// the step vanishes and every multiplier agrees (the KKT point, unique as
/// the objective is strictly convex). Every iterate is feasible, so the
/// iteration bound returns a feasible distribution in any case.
fn closest_in_range<const M: usize>(
    sys: &WrenchSystem,
    lower: f64,
    upper: &[f64; MAX_CABLES],
    r: &[f64; MAX_CABLES],
    mut x: [f64; MAX_CABLES],
) -> ([f64; MAX_CABLES], [i8; MAX_CABLES]) {
    let (m, n) = (M, sys.n);
    let size = 1.0
        + r[..n]
            .iter()
            .chain(&x[..n])
            .fold(0.0f64, |s, v| s.max(v.abs()));
    let mut held = [0i8; MAX_CABLES];
    for _ in 0..QP_ITERATIONS {
        let Some((p, mu)) = free_step::<M>(sys, &held, r, &x) else {
            return (x, held);
        };
        let step = p[..n].iter().fold(0.0f64, |s, v| s.max(v.abs()));
        if step <= STEP_EPS * size {
            // Multipliers of the held bounds: λ_j = ±(x_j − r_j + (Wᵀμ)_j).
            let mut release: Option<(usize, f64)> = None;
            for j in 0..n {
                if held[j] != 0 {
                    let g = x[j] - r[j] + (0..m).map(|i| sys.w[i][j] * mu[i]).sum::<f64>();
                    let lambda = if held[j] < 0 { g } else { -g };
                    if lambda < -MULT_EPS * size && release.is_none_or(|(_, l)| lambda < l) {
                        release = Some((j, lambda));
                    }
                }
            }
            match release {
                Some((j, _)) => held[j] = 0,
                None => return (x, held),
            }
            continue;
        }
        let mut alpha = 1.0;
        let mut block: Option<(usize, i8)> = None;
        for j in 0..n {
            if held[j] != 0 {
                continue;
            }
            let to = if p[j] < 0.0 {
                ((lower - x[j]) / p[j], -1)
            } else if p[j] > 0.0 && upper[j].is_finite() {
                ((upper[j] - x[j]) / p[j], 1)
            } else {
                continue;
            };
            if to.0 < alpha {
                alpha = to.0.max(0.0);
                block = Some((j, to.1));
            }
        }
        for j in 0..n {
            x[j] += alpha * p[j];
        }
        if let Some((j, side)) = block {
            held[j] = side;
            x[j] = if side < 0 { lower } else { upper[j] };
        }
    }
    (x, held)
}

/// The tensions closest to `r` with the cables of `held` at their bounds
/// (`−1`: `lower`, `+1`: `upper_j`) and `W f = w`: `f_F = r_F + W_Fᵀν` with
/// `W_F W_Fᵀ ν = w − W_H f_H − W_F r_F`. Returns `f` and `ν`; `None` if
/// `W_F` has rank below `m`.
fn solve_held<const M: usize>(
    sys: &WrenchSystem,
    held: &[i8; MAX_CABLES],
    lower: f64,
    upper: &[f64; MAX_CABLES],
    r: &[f64; MAX_CABLES],
) -> Option<([f64; MAX_CABLES], [f64; MAX_ROWS])> {
    let (m, n) = (M, sys.n);
    // f_H at its bounds, f_F at r_F before the correction.
    let mut f = [0.0; MAX_CABLES];
    // 1 for a free cable, 0 for a held one (a multiplier, so the sums below
    // have no branch).
    let mut free = [0.0; MAX_CABLES];
    for j in 0..n {
        (f[j], free[j]) = match held[j] {
            0 => (r[j], 1.0),
            h if h < 0 => (lower, 0.0),
            _ => (upper[j], 0.0),
        };
    }
    let mut g = [[0.0; MAX_ROWS]; MAX_ROWS];
    let mut b = [0.0; MAX_ROWS];
    for i in 0..m {
        for k in 0..=i {
            let s: f64 = (0..n).map(|j| sys.w[i][j] * sys.w[k][j] * free[j]).sum();
            g[i][k] = s;
            g[k][i] = s;
        }
        b[i] = sys.wrench[i] - (0..n).map(|j| sys.w[i][j] * f[j]).sum::<f64>();
    }
    let nu = cholesky_solve::<M>(g, b)?;
    for j in 0..n {
        f[j] += free[j] * (0..m).map(|i| sys.w[i][j] * nu[i]).sum::<f64>();
    }
    Some((f, nu))
}

/// Largest number of clipping rounds of [`closest_by_clipping`].
const CLIP_ROUNDS: usize = MAX_CABLES;

/// The distribution closest to `r`, found without the LP where that is
/// quick: from the unconstrained minimiser `f` (its multipliers `ν`), hold
/// every cable outside its range at the bound it crosses and solve again
/// (Pott's improved closed form), until the free cables are in range; then
/// accept the result only if it is the QP's optimum, by the KKT conditions:
/// every held cable's multiplier `λ_j = f_j − r_j − (Wᵀν)_j` pushes it
/// into its range (`λ_j ≥ 0` at `lower`, `≤ 0` at `upper_j`, within
/// [`MULT_EPS`]). The QP being strictly convex, a KKT point is its unique
/// optimum, so the answer is the one [`closest_in_range`] converges to.
/// `None` where clipping does not reach it (a cable that should be freed
/// again, no distribution in the range, a rank-deficient `W_F`): the caller
/// then takes the exact path through the LP.
fn closest_by_clipping<const M: usize>(
    sys: &WrenchSystem,
    lower: f64,
    upper: &[f64; MAX_CABLES],
    r: &[f64; MAX_CABLES],
    mut f: [f64; MAX_CABLES],
    mut nu: [f64; MAX_ROWS],
) -> Option<([f64; MAX_CABLES], [i8; MAX_CABLES])> {
    let (m, n) = (M, sys.n);
    let mut held = [0i8; MAX_CABLES];
    let mut held_count = 0;
    for _ in 0..CLIP_ROUNDS {
        let mut clipped = false;
        for j in 0..n {
            if held[j] != 0 {
                continue;
            }
            if !within_lower(f[j], lower) {
                held[j] = -1;
            } else if !within_upper(f[j], upper[j]) {
                held[j] = 1;
            } else {
                continue;
            }
            clipped = true;
            held_count += 1;
        }
        if !clipped {
            break;
        }
        // At most n − m cables can be held with W f = w still solvable.
        if held_count > n - m {
            return None;
        }
        (f, nu) = solve_held::<M>(sys, &held, lower, upper, r)?;
    }
    is_optimal::<M>(sys, lower, upper, r, &held, &f, &nu).then_some((f, held))
}

/// Whether `f` (with its multipliers `ν`, from [`solve_held`] with the
/// cables of `held` at their bounds) is the QP's optimum, by the KKT
/// conditions: every free cable in its range, and every held cable's
/// multiplier `λ_j = f_j − r_j − (Wᵀν)_j` pushing it into its range
/// (`λ_j ≥ 0` at `lower`, `≤ 0` at `upper_j`, within [`MULT_EPS`]).
fn is_optimal<const M: usize>(
    sys: &WrenchSystem,
    lower: f64,
    upper: &[f64; MAX_CABLES],
    r: &[f64; MAX_CABLES],
    held: &[i8; MAX_CABLES],
    f: &[f64; MAX_CABLES],
    nu: &[f64; MAX_ROWS],
) -> bool {
    let n = sys.n;
    let in_range =
        (0..n).all(|j| held[j] != 0 || (within_lower(f[j], lower) && within_upper(f[j], upper[j])));
    if !in_range {
        return false;
    }
    let size = 1.0
        + r[..n]
            .iter()
            .chain(&f[..n])
            .fold(0.0f64, |s, v| s.max(v.abs()));
    (0..n).all(|j| {
        let g = f[j] - r[j] - (0..M).map(|i| sys.w[i][j] * nu[i]).sum::<f64>();
        match held[j] {
            0 => true,
            h if h < 0 => g >= -MULT_EPS * size,
            _ => g <= MULT_EPS * size,
        }
    })
}

/// The continuous tension distribution of `sys`: the tensions closest (in
/// the Euclidean norm) to the reference `r` among those with `W f = w` and
/// every `f_j` in `[lower, upper_j]`,
///
/// ```text
/// minimise ½ ‖f − r‖²   subject to   W f = w,   lower ≤ f_j ≤ upper_j,
/// ```
///
/// a strictly convex QP, so the distribution is unique and continuous in
/// the pose and the motion (where the range stays attainable). The
/// unconstrained minimiser `f₀ = r + Wᵀ(W Wᵀ)⁻¹(w − W r)` answers most poses
/// at once; otherwise the max-margin LP decides whether any distribution
/// lies in the range (exactly: its margin reaches `lower` and its tensions
/// meet `upper`), and starts the active-set method from its solution. Where
/// none does, the max-margin distribution is returned (it is how close the
/// robot can come; at the boundary of the attainable set both coincide, so
/// the choice stays continuous there). `None` only if `W f = w` has no
/// solution (check [`pivot_ratio`] first).
pub fn closest_to_reference(
    sys: &WrenchSystem,
    lower_n: f64,
    upper_n: &[f64; MAX_CABLES],
    reference_n: &[f64; MAX_CABLES],
) -> Option<[f64; MAX_CABLES]> {
    closest_to_reference_from(sys, lower_n, upper_n, reference_n, &mut Bounds::Unknown)
}

/// [`closest_to_reference`] started from `guess`, the active set of the
/// previous sample of a stream (warm start), which it replaces by this
/// sample's. The guess is taken only where it is certified: a held set
/// whose solution meets the KKT conditions (the QP's unique optimum), or
/// a margin vertex of the max-margin LP certified optimal by strictly
/// positive duals whose margin misses the range (so no distribution lies
/// in it, and the cold solve would return that vertex too). Otherwise the
/// cold solve runs. Same answer as [`closest_to_reference`] up to round-off
/// (a certified optimum is unique); with [`Bounds::Unknown`] exactly it.
pub fn closest_to_reference_from(
    sys: &WrenchSystem,
    lower_n: f64,
    upper_n: &[f64; MAX_CABLES],
    reference_n: &[f64; MAX_CABLES],
    guess: &mut Bounds,
) -> Option<[f64; MAX_CABLES]> {
    by_rows!(
        sys.m,
        closest_rows(sys, lower_n, upper_n, reference_n, guess)
    )
}

/// [`closest_to_reference_from`] of a system of `M` rows.
fn closest_rows<const M: usize>(
    sys: &WrenchSystem,
    lower_n: f64,
    upper_n: &[f64; MAX_CABLES],
    reference_n: &[f64; MAX_CABLES],
    guess: &mut Bounds,
) -> Option<[f64; MAX_CABLES]> {
    let n = sys.n;
    let in_range = |f: &[f64; MAX_CABLES]| {
        (0..n).all(|j| within_lower(f[j], lower_n) && within_upper(f[j], upper_n[j]))
    };
    match *guess {
        Bounds::Held(held) if held[..n].iter().any(|&h| h != 0) => {
            if let Some((f, nu)) = solve_held::<M>(sys, &held, lower_n, upper_n, reference_n)
                && is_optimal::<M>(sys, lower_n, upper_n, reference_n, &held, &f, &nu)
            {
                return Some(f);
            }
        }
        Bounds::Margin(margin, mut lu) => {
            if let Some((f, margin)) = certified_max_margin_at::<M>(sys, &margin, &mut lu)
                && (0..n).all(|j| within_upper(f[j], upper_n[j]))
                && !in_range(&f)
            {
                *guess = Bounds::Margin(margin, lu);
                return Some(f);
            }
        }
        _ => {}
    }
    // f₀ = r + Wᵀμ with (W Wᵀ) μ = w − W r: nothing held.
    let (f0, mu) = solve_held::<M>(sys, &[0; MAX_CABLES], lower_n, upper_n, reference_n)?;
    if in_range(&f0) {
        *guess = Bounds::Held([0; MAX_CABLES]);
        return Some(f0);
    }
    if let Some((f, held)) = closest_by_clipping::<M>(sys, lower_n, upper_n, reference_n, f0, mu) {
        *guess = Bounds::Held(held);
        return Some(f);
    }
    let (f, next) = closest_through_lp::<M>(sys, lower_n, upper_n, reference_n, Some(&f0))?;
    *guess = next;
    Some(f)
}

/// The exact path of [`closest_to_reference`]: the max-margin LP decides
/// whether a distribution lies in the range and starts the active-set
/// method from its solution (`hint` as for [`max_margin_from`]). Also
/// returns the answer's active set (a guess for the next sample).
fn closest_through_lp<const M: usize>(
    sys: &WrenchSystem,
    lower_n: f64,
    upper_n: &[f64; MAX_CABLES],
    reference_n: &[f64; MAX_CABLES],
    hint: Option<&[f64; MAX_CABLES]>,
) -> Option<([f64; MAX_CABLES], Bounds)> {
    let n = sys.n;
    let in_range = |f: &[f64; MAX_CABLES]| {
        (0..n).all(|j| within_lower(f[j], lower_n) && within_upper(f[j], upper_n[j]))
    };
    let (x, margin) = max_margin_from::<M>(sys, upper_n, hint)?;
    if !in_range(&x) {
        return Some((
            x,
            margin.map_or(Bounds::Unknown, |m| Bounds::Margin(m, LuOrder::default())),
        ));
    }
    let (f, held) = closest_in_range::<M>(sys, lower_n, upper_n, reference_n, x);
    Some((f, Bounds::Held(held)))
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

    /// A tension range for case `case` of a test: lower limit 0 or 0.5, per-cable
    /// upper limits in two cases of three, the reference at mid-range (2 N
    /// above the lower limit without an upper one).
    fn random_range(
        rng: &mut Rng,
        n: usize,
        case: usize,
    ) -> (f64, [f64; MAX_CABLES], [f64; MAX_CABLES]) {
        let lower = if case.is_multiple_of(2) { 0.0 } else { 0.5 };
        let mut upper = [f64::INFINITY; MAX_CABLES];
        if !case.is_multiple_of(3) {
            for u in upper.iter_mut().take(n) {
                *u = 3.0 + 3.0 * rng.next().abs();
            }
        }
        let reference: [f64; MAX_CABLES] = std::array::from_fn(|j| {
            if upper[j].is_finite() {
                0.5 * (lower + upper[j])
            } else {
                lower + 2.0
            }
        });
        (lower, upper, reference)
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
                    let f = match solve_lp(&sys, &[upper; MAX_CABLES]) {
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
        let mut sys = WrenchSystem::zeros(6, 8);
        for (row, given) in sys.w.iter_mut().zip(&w) {
            row[..8].copy_from_slice(given);
        }
        let sys = WrenchSystem {
            wrench: [
                -6.135404074687867,
                -4.337730605672579e-6,
                -21.085344167491574,
                0.0,
                0.0,
                0.0,
            ],
            ..sys
        };
        for upper in [f64::INFINITY, 60.0] {
            let expect = brute_force(&sys, upper).unwrap();
            let f = max_margin(&sys, &[upper; MAX_CABLES]).unwrap();
            let t = f[..8].iter().copied().fold(f64::INFINITY, f64::min);
            assert!(residual(&sys, &f) < 1e-9, "{f:?}");
            assert!(
                (t - expect).abs() < 1e-7,
                "u = {upper}: {t} vs {expect}: {f:?}"
            );
        }
    }

    /// The pivot ratio as first written (an index table of columns instead
    /// of swapping them): the fast version must give the same ratio bit
    /// for bit.
    fn pivot_ratio_indexed(sys: &WrenchSystem) -> f64 {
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

    #[test]
    fn pivot_ratio_is_the_indexed_one_bit_for_bit() {
        let mut rng = Rng(0x0123_4567_89AB_CDEF);
        for &(m, n) in &[(3, 3), (3, 4), (3, 9), (3, 12), (6, 6), (6, 8), (6, 12)] {
            for case in 0..200 {
                let mut sys = random_system(&mut rng, m, n);
                if case % 10 == 0 {
                    // Rank deficient: one row a multiple of another.
                    sys.w[1] = sys.w[0].map(|v| 2.0 * v);
                }
                let (fast, slow) = (pivot_ratio(&sys), pivot_ratio_indexed(&sys));
                assert_eq!(fast.to_bits(), slow.to_bits(), "{m}×{n} case {case}");
            }
        }
    }

    /// Whether `order` answers [`pivot_ratio_from`] for `sys` warm (its
    /// shape, and every step's check passed), as the dispatch there.
    fn warm_answers(sys: &WrenchSystem, order: &PivotOrder) -> bool {
        fn rows<const M: usize>(sys: &WrenchSystem, order: &PivotOrder) -> bool {
            order.shape == [M as u8, sys.n as u8, MAX_CABLES as u8]
                && eliminate_in_order::<M, MAX_CABLES>(sys, sys.n, order).is_some()
        }
        match (sys.m, sys.n) {
            (0, _) => false,
            (6, 8) => {
                order.shape == [6, 8, 8] && eliminate_in_order::<6, 8>(sys, 8, order).is_some()
            }
            (3, 4) => {
                order.shape == [3, 4, 4] && eliminate_in_order::<3, 4>(sys, 4, order).is_some()
            }
            _ => by_rows!(sys.m, rows(sys, order)),
        }
    }

    /// Along a path of systems, the pivot order carried from sample to
    /// sample gives the cold ratio (and the one as first written) bit for
    /// bit at every sample, answers warm at most of them, and changes where
    /// the pivots do; rank-deficient, zero, NaN and tied samples on the way
    /// give the cold bits too.
    #[test]
    fn warm_pivot_order_gives_the_cold_bits_along_a_path() {
        let mut rng = Rng(0x243F_6A88_85A3_08D3);
        let (mut samples, mut warm, mut changed) = (0, 0, 0);
        for &(m, n) in &[(3, 4), (3, 9), (2, 5), (6, 6), (6, 8), (6, 12), (5, 7)] {
            for case in 0..10 {
                let a = random_system(&mut rng, m, n);
                let b = random_system(&mut rng, m, n);
                let mut order = PivotOrder::default();
                for k in 0..=200 {
                    let s = k as f64 / 200.0;
                    let mut sys = a;
                    for i in 0..m {
                        for j in 0..n {
                            sys.w[i][j] = (1.0 - s) * a.w[i][j] + s * b.w[i][j];
                        }
                    }
                    match k {
                        // Rank deficient: one row a multiple of another.
                        50 | 51 if m > 1 => sys.w[1] = sys.w[0].map(|v| 2.0 * v),
                        // A zero column and a zero row.
                        80 => (0..m).for_each(|i| sys.w[i][case % n] = 0.0),
                        81 => sys.w[m - 1] = [0.0; MAX_CABLES],
                        // All zero, then a NaN.
                        100 => sys.w = [[0.0; MAX_CABLES]; MAX_ROWS],
                        101 => sys.w[case % m][case % n] = f64::NAN,
                        // Ties: the largest entry twice, and everywhere.
                        120 => {
                            let (mut big, mut at) = (0.0f64, (0, 0));
                            for i in 0..m {
                                for j in 0..n {
                                    if sys.w[i][j].abs() > big {
                                        (big, at) = (sys.w[i][j].abs(), (i, j));
                                    }
                                }
                            }
                            sys.w[(at.0 + 1) % m][(at.1 + 1) % n] = -big;
                        }
                        121 => {
                            for i in 0..m {
                                for j in 0..n {
                                    sys.w[i][j] = if (i + j) % 2 == 0 { 1.0 } else { -1.0 };
                                }
                            }
                        }
                        _ => {}
                    }
                    let before = order;
                    let answered_warm = warm_answers(&sys, &order);
                    let r = pivot_ratio_from(&sys, &mut order);
                    let cold = pivot_ratio(&sys);
                    assert_eq!(
                        r.to_bits(),
                        cold.to_bits(),
                        "{m}×{n} case {case} sample {k}"
                    );
                    let first = pivot_ratio_indexed(&sys);
                    assert_eq!(
                        r.to_bits(),
                        first.to_bits(),
                        "{m}×{n} case {case} sample {k}"
                    );
                    if answered_warm {
                        assert_eq!(order, before, "a warm answer keeps its order");
                    }
                    samples += 1;
                    warm += answered_warm as usize;
                    changed += (before.shape == order.shape && before != order) as usize;
                }
            }
        }
        assert!(
            warm * 10 >= samples * 8 && changed >= 100,
            "{warm} of {samples} samples warm, the order changed at {changed}"
        );
    }

    /// A remembered order that is not the search's (another matrix's, a
    /// swapped row or column, another shape) is found out: the ratio is the
    /// cold one and the order becomes the cold elimination's.
    #[test]
    fn wrong_pivot_order_is_detected() {
        let mut rng = Rng(0x1319_8A2E_0370_7344);
        let mut detected = 0;
        for &(m, n) in &[(3, 4), (3, 9), (6, 8), (6, 12)] {
            for case in 0..50 {
                let sys = random_system(&mut rng, m, n);
                let mut right = PivotOrder::default();
                let cold = pivot_ratio_from(&sys, &mut right);
                assert!(warm_answers(&sys, &right), "{m}×{n} case {case}");
                let mut wrong = Vec::new();
                for c in 0..m - 1 {
                    let mut o = right;
                    o.rows.swap(c, c + 1);
                    wrong.push(o);
                    let mut o = right;
                    o.cols.swap(c, n - 1);
                    wrong.push(o);
                }
                let other = random_system(&mut rng, m, n);
                let mut o = PivotOrder::default();
                pivot_ratio_from(&other, &mut o);
                wrong.push(o);
                let mut o = PivotOrder::default();
                pivot_ratio_from(&random_system(&mut rng, 3, 5), &mut o);
                wrong.push(o);
                for (i, mut o) in wrong.into_iter().enumerate() {
                    if o == right {
                        continue;
                    }
                    // Step `c`'s swap only: the steps before are right,
                    // and this one's pivot is not the block's largest.
                    if i < 2 * (m - 1) {
                        assert!(!warm_answers(&sys, &o), "{m}×{n} case {case} order {i}");
                        detected += 1;
                    }
                    let r = pivot_ratio_from(&sys, &mut o);
                    assert_eq!(r.to_bits(), cold.to_bits(), "{m}×{n} case {case} order {i}");
                    assert_eq!(o, right, "{m}×{n} case {case} order {i}");
                }
            }
        }
        assert!(detected > 1000, "{detected}");
    }

    /// The margin vertex's LU as first written (a loop over the columns):
    /// `(a, perm, inv_diag)`, `None` for a small pivot.
    #[allow(clippy::type_complexity)]
    fn lu_looped(
        mut a: [[f64; MAX_ROWS]; MAX_ROWS],
        k: usize,
    ) -> Option<(
        [[f64; MAX_ROWS]; MAX_ROWS],
        [usize; MAX_ROWS],
        [f64; MAX_ROWS],
    )> {
        let mut scale = 0.0f64;
        for row in &a[..k] {
            for v in &row[..k] {
                scale = scale.max(v.abs());
            }
        }
        let mut perm: [usize; MAX_ROWS] = std::array::from_fn(|i| i);
        let mut inv_diag = [0.0; MAX_ROWS];
        for c in 0..k {
            let mut p = c;
            for r in c + 1..k {
                if a[r][c].abs() > a[p][c].abs() {
                    p = r;
                }
            }
            if !(a[p][c].abs() > 1e-12 * scale) {
                return None;
            }
            a.swap(c, p);
            perm.swap(c, p);
            let inv = 1.0 / a[c][c];
            inv_diag[c] = inv;
            let pivot_row = a[c];
            for r in c + 1..k {
                let f = a[r][c] * inv;
                a[r][c] = f;
                for q in c + 1..k {
                    a[r][q] -= f * pivot_row[q];
                }
            }
        }
        Some((a, perm, inv_diag))
    }

    /// The LU with its steps unrolled (a constant column index each) is
    /// the looped one bit for bit, singular matrices included.
    /// Along a path of matrices, the LU started from the previous one's
    /// row order is the cold one bit for bit (factors, permutation, inverse
    /// diagonal, or `None`) at every step, answers from the order at most
    /// of them and takes the new order where the pivots change; singular
    /// and tied matrices on the way, and wrong or invalid orders (another
    /// matrix's, two rows swapped, repeated or out-of-range rows), give
    /// the cold answer and leave its order.
    #[test]
    fn warm_lu_order_gives_the_cold_bits() {
        fn same<const K: usize>(x: &Option<Lu<K>>, y: &Option<Lu<K>>) -> bool {
            let bits = |m: &[[f64; MAX_ROWS]; MAX_ROWS]| m.map(|r| r.map(f64::to_bits));
            match (x, y) {
                (None, None) => true,
                (Some(x), Some(y)) => {
                    bits(&x.a) == bits(&y.a)
                        && x.perm[..K] == y.perm[..K]
                        && x.inv_diag.map(f64::to_bits) == y.inv_diag.map(f64::to_bits)
                }
                _ => false,
            }
        }
        fn check<const K: usize>(rng: &mut Rng, counts: &mut [usize; 3]) {
            let random = |rng: &mut Rng| {
                let mut a = [[0.0; MAX_ROWS]; MAX_ROWS];
                for row in a.iter_mut().take(K) {
                    for v in row.iter_mut().take(K) {
                        *v = rng.next();
                    }
                }
                a
            };
            let (from, to) = (random(rng), random(rng));
            let mut order = LuOrder::default();
            for step in 0..=100 {
                let s = step as f64 / 100.0;
                let mut a = [[0.0; MAX_ROWS]; MAX_ROWS];
                for i in 0..K {
                    for j in 0..K {
                        a[i][j] = (1.0 - s) * from[i][j] + s * to[i][j];
                    }
                }
                match step {
                    // Rank deficient, zero, a NaN, a tie for the pivot.
                    30 if K > 1 => a[K - 1] = a[0].map(|v| -3.0 * v),
                    31 => a = [[0.0; MAX_ROWS]; MAX_ROWS],
                    32 => a[K / 2][0] = f64::NAN,
                    33 if K > 1 => a[1][0] = -a[0][0],
                    _ => {}
                }
                let cold = Lu::<K>::new(a);
                let before = order;
                let warm = Lu::<K>::new_from(a, &mut order);
                assert!(same(&warm, &cold), "K = {K} step {step}");
                if let Some(lu) = &cold {
                    assert!(
                        order.0[..K]
                            .iter()
                            .zip(&lu.perm)
                            .all(|(&o, &p)| o as usize == p)
                    );
                }
                counts[0] += 1;
                counts[1] += (before == order && cold.is_some()) as usize;
                counts[2] += (before != order && before != LuOrder::default()) as usize;
                // Wrong and invalid orders: the cold answer all the same.
                let mut wrong = vec![LuOrder::default(), LuOrder([K as u8; MAX_ROWS])];
                if K > 1 {
                    let mut o = order;
                    o.0.swap(0, K - 1);
                    wrong.push(o);
                    let mut o = order;
                    o.0[0] = o.0[1];
                    wrong.push(o);
                }
                for mut o in wrong {
                    let lu = Lu::<K>::new_from(a, &mut o);
                    assert!(same(&lu, &cold), "K = {K} step {step} order {o:?}");
                }
            }
        }
        let mut rng = Rng(0x5BE0_CD19_137E_2179);
        let mut counts = [0; 3];
        for _ in 0..40 {
            check::<1>(&mut rng, &mut counts);
            check::<2>(&mut rng, &mut counts);
            check::<3>(&mut rng, &mut counts);
            check::<5>(&mut rng, &mut counts);
            check::<6>(&mut rng, &mut counts);
        }
        let [steps, kept, changed] = counts;
        assert!(
            kept * 10 >= steps * 8 && changed >= 100,
            "{kept} of {steps} steps kept the order, it changed at {changed}"
        );
    }

    #[test]
    fn unrolled_lu_is_the_looped_one_bit_for_bit() {
        fn check<const K: usize>(rng: &mut Rng, case: usize) {
            let mut a = [[0.0; MAX_ROWS]; MAX_ROWS];
            for row in a.iter_mut().take(K) {
                for v in row.iter_mut().take(K) {
                    *v = rng.next();
                }
            }
            if case.is_multiple_of(7) && K > 1 {
                // Rank deficient: a row a multiple of another.
                a[K - 1] = a[0].map(|v| -3.0 * v);
            }
            let lu = Lu::<K>::new(a);
            let looped = lu_looped(a, K);
            assert_eq!(lu.is_some(), looped.is_some(), "K = {K} case {case}");
            let (Some(lu), Some((la, lperm, ldiag))) = (lu, looped) else {
                return;
            };
            let bits = |m: &[[f64; MAX_ROWS]; MAX_ROWS]| m.map(|r| r.map(f64::to_bits));
            assert_eq!(bits(&lu.a), bits(&la), "K = {K} case {case}");
            assert_eq!(lu.perm, lperm);
            assert_eq!(lu.inv_diag.map(f64::to_bits), ldiag.map(f64::to_bits));
        }
        let mut rng = Rng(0x3C6E_F372_FE94_F82B);
        for case in 0..300 {
            check::<1>(&mut rng, case);
            check::<2>(&mut rng, case);
            check::<3>(&mut rng, case);
            check::<5>(&mut rng, case);
            check::<6>(&mut rng, case);
        }
    }

    /// Where the guessed vertex is certified, it is the simplex's optimum
    /// (the margin and every tension); and it is certified on most
    /// systems, so the fast path is in use.
    #[test]
    fn certified_max_margin_is_the_simplex_optimum() {
        let mut rng = Rng(0x5DEE_CE66_D1CE_4E5B);
        let unlimited = [f64::INFINITY; MAX_CABLES];
        let (mut certified, mut bounded) = (0, 0);
        for &(m, n) in &[(3, 4), (3, 5), (3, 8), (3, 12), (6, 7), (6, 8), (6, 12)] {
            for _ in 0..200 {
                let sys = random_system(&mut rng, m, n);
                let Some(Ok(lp)) = solve_lp(&sys, &unlimited) else {
                    continue;
                };
                bounded += 1;
                let zeros = [0.0; MAX_CABLES];
                let held = [0; MAX_CABLES];
                let hint = by_rows!(m, solve_held(&sys, &held, 0.0, &unlimited, &zeros))
                    .unwrap()
                    .0;
                let Some((f, _)) = by_rows!(m, certified_max_margin(&sys, &hint)) else {
                    continue;
                };
                certified += 1;
                for j in 0..n {
                    assert!(
                        (f[j] - lp[j]).abs() <= 1e-9 * (1.0 + lp[j].abs()),
                        "{m}×{n}: cable {j}: {} vs simplex {}",
                        f[j],
                        lp[j]
                    );
                }
            }
        }
        assert!(
            certified * 10 >= bounded * 9,
            "only {certified} of {bounded} certified"
        );
    }

    /// Where clipping reaches the QP's optimum, it is the one the exact path
    /// (max-margin LP by the simplex, then the active-set method) finds.
    #[test]
    fn clipped_distribution_is_the_exact_one() {
        let mut rng = Rng(0x9FB2_1C65_1E98_DF25);
        let (mut clipped, mut feasible) = (0, 0);
        for &(m, n) in &[(3, 4), (3, 5), (3, 8), (6, 7), (6, 8), (6, 12)] {
            for case in 0..300 {
                let sys = random_system(&mut rng, m, n);
                let (lower, upper, reference) = random_range(&mut rng, n, case);
                let exact = by_rows!(m, closest_through_lp(&sys, lower, &upper, &reference, None))
                    .unwrap()
                    .0;
                let in_range = (0..n)
                    .all(|j| within_lower(exact[j], lower) && within_upper(exact[j], upper[j]));
                feasible += in_range as usize;
                let held = [0; MAX_CABLES];
                let (f0, mu) =
                    by_rows!(m, solve_held(&sys, &held, lower, &upper, &reference)).unwrap();
                let Some((f, _)) = by_rows!(
                    m,
                    closest_by_clipping(&sys, lower, &upper, &reference, f0, mu)
                ) else {
                    continue;
                };
                assert!(
                    in_range,
                    "{m}×{n} case {case}: clipping found {f:?}, none exists"
                );
                clipped += 1;
                for j in 0..n {
                    assert!(
                        (f[j] - exact[j]).abs() <= 1e-9 * (1.0 + exact[j].abs()),
                        "{m}×{n} case {case}: cable {j}: {} vs exact {}",
                        f[j],
                        exact[j]
                    );
                }
            }
        }
        assert!(
            clipped > 100,
            "clipping reached the optimum only {clipped} times ({feasible} feasible)"
        );
    }

    /// With an upper limit no distribution can meet, the limit is dropped.
    #[test]
    fn impossible_upper_limit_falls_back_to_max_margin() {
        let mut s = WrenchSystem::zeros(1, 2);
        // f₁ + f₂ = 10: the max-margin distribution is (5, 5).
        s.w[0][0] = 1.0;
        s.w[0][1] = 1.0;
        s.wrench[0] = 10.0;
        let f = max_margin(&s, &[f64::INFINITY; MAX_CABLES]).unwrap();
        assert!((f[0] - 5.0).abs() < 1e-12 && (f[1] - 5.0).abs() < 1e-12);
        // f ≤ 4 is impossible (f₁ + f₂ = 10): the unlimited distribution is kept.
        let f = max_margin(&s, &[4.0; MAX_CABLES]).unwrap();
        assert!((f[0] - 5.0).abs() < 1e-12 && (f[1] - 5.0).abs() < 1e-12);
        // f ≤ 6 is possible and the max-margin (5, 5) respects it.
        let f = max_margin(&s, &[6.0; MAX_CABLES]).unwrap();
        assert!((f[0] - 5.0).abs() < 1e-12);
    }

    /// A positive null-space direction makes the problem unbounded: capped.
    #[test]
    fn unbounded_margin_is_capped() {
        let mut s = WrenchSystem::zeros(1, 2);
        s.w[0][0] = 1.0;
        s.w[0][1] = -1.0;
        s.wrench[0] = 2.0;
        let f = max_margin(&s, &[f64::INFINITY; MAX_CABLES]).unwrap();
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

    /// Project `v` onto the null space of `W` (`v − Wᵀ(W Wᵀ)⁻¹ W v`).
    fn null_projection(sys: &WrenchSystem, v: &[f64; MAX_CABLES]) -> [f64; MAX_CABLES] {
        let mut shifted = *sys;
        shifted.wrench = [0.0; MAX_ROWS];
        // The unconstrained closest point to v with W f = 0.
        let unlimited = [f64::INFINITY; MAX_CABLES];
        closest_to_reference(&shifted, f64::NEG_INFINITY, &unlimited, v).unwrap()
    }

    /// The QP's tensions lie in the range exactly when the max-margin LP
    /// says a distribution exists (random systems of every shape, per-cable
    /// upper limits), solve `W f = w`, and no feasible move along the null
    /// space brings them closer to the reference (the optimum, by convexity).
    #[test]
    fn closest_distribution_is_in_range_exactly_when_one_exists() {
        let mut rng = Rng(0x2545_F491_4F6C_DD1D);
        let (mut exist, mut none) = (0, 0);
        for &(m, n) in &[(3, 4), (3, 5), (3, 8), (6, 7), (6, 8)] {
            for case in 0..150 {
                let sys = random_system(&mut rng, m, n);
                let (lower, upper, reference) = random_range(&mut rng, n, case);
                let lp = max_margin(&sys, &upper).unwrap();
                let in_range = |f: &[f64; MAX_CABLES]| {
                    (0..n).all(|j| within_lower(f[j], lower) && within_upper(f[j], upper[j]))
                };
                let exists = in_range(&lp);
                let f = closest_to_reference(&sys, lower, &upper, &reference).unwrap();
                assert!(residual(&sys, &f) < 1e-8, "W f ≠ w: {}", residual(&sys, &f));
                assert_eq!(
                    in_range(&f),
                    exists,
                    "{m}×{n} case {case}: {f:?} vs LP {lp:?}"
                );
                if !exists {
                    none += 1;
                    continue;
                }
                exist += 1;
                let dist = |g: &[f64; MAX_CABLES]| -> f64 {
                    (0..n).map(|j| (g[j] - reference[j]).powi(2)).sum()
                };
                assert!(dist(&f) <= dist(&lp) + 1e-9);
                for _ in 0..20 {
                    let v: [f64; MAX_CABLES] =
                        std::array::from_fn(|j| if j < n { rng.next() } else { 0.0 });
                    let d = null_projection(&sys, &v);
                    for eps in [1e-3, 1e-5] {
                        let g: [f64; MAX_CABLES] = std::array::from_fn(|j| f[j] + eps * d[j]);
                        if (0..n).all(|j| g[j] >= lower && g[j] <= upper[j]) {
                            assert!(
                                dist(&g) >= dist(&f) - 1e-10,
                                "{m}×{n} case {case}: a feasible move gets closer"
                            );
                        }
                    }
                }
            }
        }
        assert!(
            exist > 100 && none > 100,
            "{exist} feasible, {none} infeasible"
        );
    }

    /// Along slowly moving systems (structure matrix and wrench both
    /// interpolated from a random one to one a tenth of a random system
    /// away, as consecutive samples move),
    /// the warm-started distribution is the cold one to round-off at every
    /// step, and the previous step's active set, where there is one, is
    /// certified at most steps (held sets where a distribution exists,
    /// margin vertices where none does), so the warm start is what answers.
    #[test]
    fn warm_started_distribution_is_the_cold_one() {
        let mut rng = Rng(0x6A09_E667_F3BC_C909);
        let (mut steps, mut certified) = (0, 0);
        let (mut held_used, mut margin_used) = (0, 0);
        for &(m, n) in &[(3, 4), (3, 5), (3, 8), (6, 7), (6, 8), (6, 12)] {
            for case in 0..30 {
                let a = random_system(&mut rng, m, n);
                // A tenth of a random system away (samples are close).
                let mut b = a;
                for i in 0..m {
                    for j in 0..n {
                        b.w[i][j] += 0.1 * rng.next();
                    }
                    b.wrench[i] += 0.5 * rng.next();
                }
                let (lower, upper, reference) = random_range(&mut rng, n, case);
                let mut guess = Bounds::Unknown;
                for k in 0..=100 {
                    let s = k as f64 / 100.0;
                    let mut sys = a;
                    for i in 0..m {
                        for j in 0..n {
                            sys.w[i][j] = (1.0 - s) * a.w[i][j] + s * b.w[i][j];
                        }
                        sys.wrench[i] = (1.0 - s) * a.wrench[i] + s * b.wrench[i];
                    }
                    let zeros = [0; MAX_CABLES];
                    let prev_guess = guess;
                    let reused = match guess {
                        Bounds::Held(h) if h != zeros => {
                            by_rows!(m, solve_held(&sys, &h, lower, &upper, &reference))
                                .is_some_and(|(f, nu)| {
                                    by_rows!(
                                        m,
                                        is_optimal(&sys, lower, &upper, &reference, &h, &f, &nu)
                                    )
                                })
                                .then(|| held_used += 1)
                                .is_some()
                        }
                        Bounds::Margin(g, mut lu) => {
                            { by_rows!(m, certified_max_margin_at(&sys, &g, &mut lu)) }
                                .is_some()
                                .then(|| margin_used += 1)
                                .is_some()
                        }
                        _ => false,
                    };
                    let cold = closest_to_reference(&sys, lower, &upper, &reference).unwrap();
                    let warm =
                        closest_to_reference_from(&sys, lower, &upper, &reference, &mut guess)
                            .unwrap();
                    for j in 0..n {
                        assert!(
                            (warm[j] - cold[j]).abs() <= 1e-9 * (1.0 + cold[j].abs()),
                            "{m}×{n} case {case} step {k}: cable {j}: {} vs cold {}",
                            warm[j],
                            cold[j]
                        );
                    }
                    // Steps with a guess to try (none after the simplex with
                    // upper-limit rows: no margin vertex to carry).
                    if prev_guess != Bounds::Unknown && prev_guess != Bounds::Held(zeros) {
                        steps += 1;
                        certified += reused as usize;
                    }
                }
            }
        }
        assert!(
            certified * 10 >= steps * 8 && held_used > 300 && margin_used > 300,
            "{certified} of {steps} steps certified ({held_used} held, {margin_used} margin)"
        );
    }

    /// Along a straight path of wrenches the distribution moves by steps
    /// proportional to the path's (no jumps where the LP's vertex switches).
    #[test]
    fn closest_distribution_is_continuous_along_a_path() {
        let mut rng = Rng(0xD1B5_4A32_D192_ED03);
        for &(m, n) in &[(3, 5), (6, 8)] {
            let mut tested = 0;
            while tested < 5 {
                let a = random_system(&mut rng, m, n);
                let mut b = a;
                for i in 0..m {
                    b.wrench[i] = 5.0 * rng.next();
                }
                let upper = [6.0; MAX_CABLES];
                let reference = [3.0; MAX_CABLES];
                let steps = 400;
                let at = |k: usize| {
                    let s = k as f64 / steps as f64;
                    let mut sys = a;
                    for i in 0..m {
                        sys.wrench[i] = (1.0 - s) * a.wrench[i] + s * b.wrench[i];
                    }
                    closest_to_reference(&sys, 0.0, &upper, &reference).unwrap()
                };
                let path: Vec<_> = (0..=steps).map(at).collect();
                let in_range =
                    |f: &[f64; MAX_CABLES]| (0..n).all(|j| f[j] >= -1e-9 && f[j] <= 6.0 + 1e-9);
                if !path.iter().all(in_range) {
                    continue;
                }
                tested += 1;
                let step = |k: usize| -> f64 {
                    (0..n)
                        .map(|j| (path[k + 1][j] - path[k][j]).abs())
                        .fold(0.0, f64::max)
                };
                // Piecewise linear in the path parameter: a step is at most
                // its neighbours' (a kink lies between their slopes).
                for k in 1..steps - 1 {
                    let near = step(k - 1).max(step(k + 1));
                    assert!(
                        step(k) <= 2.0 * near + 1e-9,
                        "{m}×{n}: step {} at {k}, neighbours {near}",
                        step(k)
                    );
                }
            }
        }
    }
}
