//! Complete elliptic integral of the first kind `K(m)` and Jacobi's
//! elliptic functions `sn`, `cn`, `dn`, `am`, for the large-amplitude
//! pendulum (Eqs. 3.25–3.27).
//!
//! Convention: the **parameter** `m = k²` (as in Abramowitz & Stegun and
//! SciPy's `ellipk`/`ellipj`), not the modulus `k`; the thesis writes
//! `K(sin²(Θ₀/2))` and `sn(u, sin²(Θ₀/2))`, i.e. the parameter too.
//! `0 ≤ m < 1`.
//!
//! Both use the arithmetic–geometric mean: `K(m) = π / (2 AGM(1, √(1−m)))`,
//! and `sn, cn` by the descending Landen (AGM) scheme of A&S 16.4:
//! `φ_N = 2ᴺ a_N u`, `φ_{n−1} = (φ_n + asin(c_n sin φ_n / a_n)) / 2`,
//! `am = φ₀`, `sn = sin φ₀`, `cn = cos φ₀`, `dn = √(1 − m sn²)`.

use std::f64::consts::FRAC_PI_2;

/// AGM iterations are stopped when `c_n` is below this.
const AGM_TOLERANCE: f64 = 1e-16;
/// Enough for any `m < 1 − 1e-300` (AGM converges quadratically).
const AGM_MAX_STEPS: usize = 32;

/// `K(m) = ∫₀^{π/2} dφ / √(1 − m sin² φ)` for `0 ≤ m < 1` (NaN outside).
pub fn complete_k(m: f64) -> f64 {
    if !(0.0..1.0).contains(&m) {
        return f64::NAN;
    }
    let (mut a, mut b) = (1.0f64, (1.0 - m).sqrt());
    for _ in 0..AGM_MAX_STEPS {
        if (a - b).abs() <= AGM_TOLERANCE * a {
            break;
        }
        (a, b) = (0.5 * (a + b), (a * b).sqrt());
    }
    FRAC_PI_2 / a
}

/// Jacobi elliptic functions at one argument.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jacobi {
    pub sn: f64,
    pub cn: f64,
    pub dn: f64,
    /// Amplitude `am(u, m)`, with `sn = sin am`, `cn = cos am`.
    pub am: f64,
}

/// `sn(u, m)`, `cn(u, m)`, `dn(u, m)`, `am(u, m)` for `0 ≤ m < 1` (NaN outside).
pub fn jacobi(u: f64, m: f64) -> Jacobi {
    if !(0.0..1.0).contains(&m) || !u.is_finite() {
        let n = f64::NAN;
        return Jacobi {
            sn: n,
            cn: n,
            dn: n,
            am: n,
        };
    }
    if m == 0.0 {
        let (s, c) = u.sin_cos();
        return Jacobi {
            sn: s,
            cn: c,
            dn: 1.0,
            am: u,
        };
    }
    let mut a = [0.0f64; AGM_MAX_STEPS + 1];
    let mut c = [0.0f64; AGM_MAX_STEPS + 1];
    a[0] = 1.0;
    let mut b = (1.0 - m).sqrt();
    c[0] = m.sqrt();
    let mut n = 0;
    while n < AGM_MAX_STEPS && c[n].abs() > AGM_TOLERANCE {
        a[n + 1] = 0.5 * (a[n] + b);
        c[n + 1] = 0.5 * (a[n] - b);
        b = (a[n] * b).sqrt();
        n += 1;
    }
    let mut phi = 2f64.powi(n as i32) * a[n] * u;
    for i in (1..=n).rev() {
        phi = 0.5 * (phi + (c[i] * phi.sin() / a[i]).asin());
    }
    let (sn, cn) = phi.sin_cos();
    Jacobi {
        sn,
        cn,
        dn: (1.0 - m * sn * sn).sqrt(),
        am: phi,
    }
}

/// The parameter `m ∈ [0, m_max]` with `K(m) = k` (K is increasing), by
/// bisection; `None` when `k` is outside `[K(0), K(m_max)]`.
pub fn parameter_for_k(k: f64, m_max: f64) -> Option<f64> {
    let (mut lo, mut hi) = (0.0f64, m_max.min(1.0 - 1e-15));
    if !(k >= complete_k(lo) - 1e-15 && k <= complete_k(hi) + 1e-15) {
        return None;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if complete_k(mid) < k {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-16 {
            break;
        }
    }
    Some(0.5 * (lo + hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// `reference/special-values.md` (SciPy `ellipk`, parameter m = k²).
    #[test]
    fn complete_k_reference_values() {
        for (m, k) in [
            (0.0, FRAC_PI_2), // 1.570796326794897
            (0.1, 1.612441348720219),
            (0.25, 1.685750354812596),
            (0.5, 1.854074677301372),
            (0.75, 2.156515647499643),
            (0.9, 2.578092113348173),
            (0.99, 3.695637362989875),
            (0.999999, 8.294051463601061),
        ] {
            assert_relative_eq!(complete_k(m), k, max_relative = 1e-13);
        }
        assert!(complete_k(1.0).is_nan());
        assert!(complete_k(-0.1).is_nan());
    }

    /// `reference/special-values.md` (SciPy `ellipj`, parameter m = k²).
    #[test]
    fn jacobi_reference_values() {
        for (u, m, sn, cn, dn, am) in [
            (
                0.3,
                0.2,
                0.2946763356810718,
                0.9555971207520334,
                0.9912785539079897,
                0.2991167972335084,
            ),
            (
                1.0,
                0.5,
                0.8030018248956439,
                0.5959765676721407,
                0.8231610016315963,
                0.9323150798838539,
            ),
            (
                1.5,
                0.3116,
                0.9831917602435917,
                0.1825759091148331,
                0.8359347239723722,
                1.387190563776007,
            ),
            (
                2.0,
                0.9,
                0.9816158695184938,
                0.1908671912861175,
                0.3643998576269019,
                1.378750823589225,
            ),
            (
                -0.7,
                0.6,
                -0.6203519088371462,
                0.7843235997992851,
                0.8769823860952201,
                -0.6691913017515229,
            ),
            (
                5.0,
                0.1,
                -0.9881046402275869,
                0.1537830288448987,
                0.9499289036533609,
                4.866784693615686,
            ),
        ] {
            let j = jacobi(u, m);
            assert_relative_eq!(j.sn, sn, epsilon = 1e-13);
            assert_relative_eq!(j.cn, cn, epsilon = 1e-13);
            assert_relative_eq!(j.dn, dn, epsilon = 1e-13);
            assert_relative_eq!(j.am, am, epsilon = 1e-13);
        }
    }

    #[test]
    fn quarter_period_and_derivative() {
        let m = 0.3116;
        let k = complete_k(m);
        assert_relative_eq!(jacobi(k, m).sn, 1.0, epsilon = 1e-14);
        assert_relative_eq!(jacobi(k, m).cn, 0.0, epsilon = 1e-14);
        // d sn/du = cn dn.
        let (u, h) = (0.8, 1e-6);
        let d = (jacobi(u + h, m).sn - jacobi(u - h, m).sn) / (2.0 * h);
        let j = jacobi(u, m);
        assert_relative_eq!(d, j.cn * j.dn, epsilon = 1e-9);
    }

    #[test]
    fn parameter_inverts_k() {
        let m = parameter_for_k(complete_k(0.3116), 0.5).unwrap();
        assert_relative_eq!(m, 0.3116, epsilon = 1e-12);
        assert!(parameter_for_k(1.0, 0.5).is_none());
        assert!(parameter_for_k(complete_k(0.6), 0.5).is_none());
    }
}
