//! Exact linear programmes in two variables, `max cᵀz` subject to
//! `a_k z₁ + b_k z₂ ≤ c_k` — the small LP of every step of the time-optimal
//! path parameterisation ([`crate::topp`]).
//!
//! Seidel's incremental algorithm (deterministic order): keep the optimum
//! of the rows added so far; a new row the optimum satisfies changes
//! nothing, and when it is violated the new optimum lies on the row's line,
//! where the earlier rows cut an interval (a 1-D LP) whose best end is the
//! optimum. Ties are broken lexicographically (then by the objective turned
//! by 90°), so the optimum is unique and the increments are sound. Worst
//! case `O(m²)`, typically `O(m)` when the rows likely to bind come first;
//! exact up to rounding, no pivoting, no iteration budget. The tests check
//! it against vertex enumeration. Callers bound the region (a box);
//! an empty region returns `None`.

/// One half-plane `a z₁ + b z₂ ≤ c`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfPlane {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}

/// Largest number of half-planes of one programme.
pub const MAX_ROWS: usize = 128;

/// Feasibility slack of a normalised row (`|(a, b)| = 1`), relative to
/// `1 + |c|`.
const TOLERANCE: f64 = 1e-9;

/// The rows with `(a, b)` scaled to unit length; rows with `(a, b) = 0`
/// are checked (`0 ≤ c`) and dropped. `None` when such a row is violated.
fn normalised(rows: &[HalfPlane], out: &mut [HalfPlane; MAX_ROWS]) -> Option<usize> {
    let mut n = 0;
    for r in rows.iter().take(MAX_ROWS) {
        let norm = r.a.hypot(r.b);
        if !(norm > 1e-300) {
            if r.c < -TOLERANCE * (1.0 + r.c.abs()) {
                return None;
            }
            continue;
        }
        out[n] = HalfPlane {
            a: r.a / norm,
            b: r.b / norm,
            c: r.c / norm,
        };
        n += 1;
    }
    Some(n)
}

/// Bound of the region before any row is added (each coordinate).
const BIG: f64 = 1e15;

/// The interval `[lo, hi]` of `t` for which `z0 + t d` satisfies `rows`
/// and the initial box, or `None` if it is empty; exact bounds, emptiness
/// judged with each row relaxed by its slack.
fn interval(rows: &[HalfPlane], z0: (f64, f64), d: (f64, f64)) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let (mut lo_relaxed, mut hi_relaxed) = (lo, hi);
    let mut cut = |alpha: f64, beta: f64, slack: f64| -> bool {
        if alpha.abs() < 1e-12 {
            return beta >= -slack;
        }
        if alpha > 0.0 {
            hi = hi.min(beta / alpha);
            hi_relaxed = hi_relaxed.min((beta + slack) / alpha);
        } else {
            lo = lo.max(beta / alpha);
            lo_relaxed = lo_relaxed.max((beta + slack) / alpha);
        }
        true
    };
    for r in rows {
        let alpha = r.a * d.0 + r.b * d.1;
        let beta = r.c - (r.a * z0.0 + r.b * z0.1);
        if !cut(alpha, beta, TOLERANCE * (1.0 + r.c.abs())) {
            return None;
        }
    }
    // |z| ≤ BIG per coordinate.
    for (zi, di) in [(z0.0, d.0), (z0.1, d.1)] {
        cut(di, BIG - zi, 0.0);
        cut(-di, BIG + zi, 0.0);
    }
    if lo_relaxed > hi_relaxed {
        return None;
    }
    if lo > hi {
        // Thinner than the tolerance: one point.
        let mid = 0.5 * (lo + hi);
        (lo, hi) = (mid, mid);
    }
    Some((lo, hi))
}

/// `argmax (o₁ z₁ + o₂ z₂)` over the half-planes `rows` (at most
/// [`MAX_ROWS`]; the rest are ignored), or `None` if they have no common
/// point. The region must be bounded in the direction of the objective
/// (include a box); rows likely to bind should come first (speed only).
pub fn maximize(rows: &[HalfPlane], objective: (f64, f64)) -> Option<(f64, f64)> {
    debug_assert!(rows.len() <= MAX_ROWS);
    let mut buf = [HalfPlane {
        a: 0.0,
        b: 0.0,
        c: 0.0,
    }; MAX_ROWS];
    let n = normalised(rows, &mut buf)?;
    let rows = &buf[..n];
    let o = objective;
    // Tie-break: the objective turned by 90° (lexicographic order).
    let o2 = (-o.1, o.0);
    let corner = |g: f64, g2: f64| {
        if g > 0.0 || (g == 0.0 && g2 >= 0.0) {
            BIG
        } else {
            -BIG
        }
    };
    let mut z = (corner(o.0, o2.0), corner(o.1, o2.1));
    for (k, line) in rows.iter().enumerate() {
        if line.a * z.0 + line.b * z.1 <= line.c + TOLERANCE * (1.0 + line.c.abs()) {
            continue;
        }
        // The optimum moves onto this row's line z0 + t d, d = (−b, a).
        let z0 = (line.a * line.c, line.b * line.c);
        let d = (-line.b, line.a);
        let (lo, hi) = interval(&rows[..k], z0, d)?;
        let g = o.0 * d.0 + o.1 * d.1;
        let g = if g.abs() > 1e-15 {
            g
        } else {
            o2.0 * d.0 + o2.1 * d.1
        };
        let t = if g > 0.0 { hi } else { lo };
        z = (z0.0 + t * d.0, z0.1 + t * d.1);
    }
    Some(z)
}

/// `min (o₁ z₁ + o₂ z₂)`: [`maximize`] of the negated objective.
pub fn minimize(rows: &[HalfPlane], objective: (f64, f64)) -> Option<(f64, f64)> {
    maximize(rows, (-objective.0, -objective.1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn hp(a: f64, b: f64, c: f64) -> HalfPlane {
        HalfPlane { a, b, c }
    }

    #[test]
    fn square_corners() {
        let rows = [
            hp(1.0, 0.0, 1.0),
            hp(-1.0, 0.0, 1.0),
            hp(0.0, 1.0, 2.0),
            hp(0.0, -1.0, 0.0),
        ];
        let z = maximize(&rows, (1.0, 1.0)).unwrap();
        assert!((z.0 - 1.0).abs() < 1e-12 && (z.1 - 2.0).abs() < 1e-12);
        let z = minimize(&rows, (1.0, 1.0)).unwrap();
        assert!((z.0 + 1.0).abs() < 1e-12 && z.1.abs() < 1e-12);
    }

    #[test]
    fn empty_region_is_none() {
        let rows = [hp(1.0, 0.0, -1.0), hp(-1.0, 0.0, -1.0), hp(0.0, 1.0, 1.0)];
        assert_eq!(maximize(&rows, (0.0, 1.0)), None);
        assert_eq!(maximize(&[hp(0.0, 0.0, -1.0)], (1.0, 0.0)), None);
    }

    #[test]
    fn a_segment_region_is_found() {
        // x + y = 1 (two opposite rows), 0 ≤ x ≤ 1.
        let rows = [
            hp(1.0, 1.0, 1.0),
            hp(-1.0, -1.0, -1.0),
            hp(-1.0, 0.0, 0.0),
            hp(1.0, 0.0, 1.0),
        ];
        let z = maximize(&rows, (0.0, 1.0)).unwrap();
        assert!(z.0.abs() < 1e-9 && (z.1 - 1.0).abs() < 1e-9);
    }

    /// The reference: the best vertex over all pairs of lines (O(m³)).
    fn by_vertices(rows: &[HalfPlane], o: (f64, f64)) -> Option<f64> {
        let feasible = |z: (f64, f64)| rows.iter().all(|r| r.a * z.0 + r.b * z.1 <= r.c + 1e-9);
        let mut best: Option<f64> = None;
        for (i, p) in rows.iter().enumerate() {
            for q in &rows[i + 1..] {
                let det = p.a * q.b - p.b * q.a;
                if det.abs() < 1e-12 {
                    continue;
                }
                let z = ((p.c * q.b - p.b * q.c) / det, (p.a * q.c - p.c * q.a) / det);
                if feasible(z) {
                    let v = o.0 * z.0 + o.1 * z.1;
                    best = Some(best.map_or(v, |b: f64| b.max(v)));
                }
            }
        }
        best
    }

    proptest! {
        /// Seidel's optimum equals the best vertex, on random boxed regions
        /// (feasible or not).
        #[test]
        fn matches_vertex_enumeration(rows in proptest::collection::vec((-1.0..1.0f64, -1.0..1.0f64, -1.0..2.0f64), 1..40),
                                      o in (-1.0..1.0f64, -1.0..1.0f64)) {
            let mut hps: Vec<HalfPlane> = rows.iter().map(|&(a, b, c)| hp(a, b, c)).collect();
            for r in [hp(1.0, 0.0, 3.0), hp(-1.0, 0.0, 3.0), hp(0.0, 1.0, 3.0), hp(0.0, -1.0, 3.0)] {
                hps.push(r);
            }
            let reference = by_vertices(&hps, o);
            match (maximize(&hps, o), reference) {
                (Some(z), Some(v)) => prop_assert!((o.0 * z.0 + o.1 * z.1 - v).abs() < 1e-7),
                (None, None) => {}
                (got, want) => prop_assert!(false, "got {:?}, want {:?}", got, want),
            }
        }

        /// The optimum is feasible and no grid point of the region beats it.
        #[test]
        fn matches_a_fine_grid(rows in proptest::collection::vec((-1.0..1.0f64, -1.0..1.0f64, 0.1..2.0f64), 1..8),
                               o in (-1.0..1.0f64, -1.0..1.0f64)) {
            let mut hps: Vec<HalfPlane> = rows.iter().map(|&(a, b, c)| hp(a, b, c)).collect();
            for r in [hp(1.0, 0.0, 3.0), hp(-1.0, 0.0, 3.0), hp(0.0, 1.0, 3.0), hp(0.0, -1.0, 3.0)] {
                hps.push(r);
            }
            // c > 0 everywhere: the origin is feasible.
            let z = maximize(&hps, o).unwrap();
            for r in &hps {
                prop_assert!(r.a * z.0 + r.b * z.1 <= r.c + 1e-7);
            }
            let best = o.0 * z.0 + o.1 * z.1;
            let n = 60;
            for i in 0..=n {
                for j in 0..=n {
                    let p = (-3.0 + 6.0 * i as f64 / n as f64, -3.0 + 6.0 * j as f64 / n as f64);
                    if hps.iter().all(|r| r.a * p.0 + r.b * p.1 <= r.c) {
                        prop_assert!(o.0 * p.0 + o.1 * p.1 <= best + 1e-9);
                    }
                }
            }
        }
    }
}
