//! Basis motions of point-to-point segments (thesis Sec. 5.3, Table 5.1).
//!
//! A segment of duration `T = π/ω` moves one coordinate from `u_i` to
//! `u_{i+1}` with zero velocity at both ends:
//!
//! ```text
//! ψ_i(t) = u_i + s₁(t)(u_{i+1} − u_i) + s₂(t) ψ̈_i(0)                (5.9)
//! s₁(t)  = ½ − 9/16 cos ωt + 1/16 cos 3ωt    zero end accelerations  (5.14)
//! s₁(t)  = 3/8 − ½ cos ωt + ⅛ cos 2ωt        free end acceleration   (5.18)
//! s₂(t)  = (1 − cos 2ωt) / (4ω²)                                      (5.19)
//! ψ̈_{i+1}(0) = ψ̈_i(T_i) = ω_i²(u_i − u_{i+1}) + ψ̈_i(0)               (5.20)
//! ```
//!
//! The zero-end-acceleration form (5.14) drives the vertical coordinate and
//! the rotation; the free form (5.18) with (5.19) drives the horizontal
//! coordinates, whose accelerations carry over from segment to segment.
//! Every function returns a [`Jet`]: value and three time derivatives (the
//! jerk is reported; it jumps at the joins, the acceleration does not).

use std::f64::consts::PI;

/// A scalar function of time and its first three derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Jet {
    pub value: f64,
    pub rate: f64,
    pub accel: f64,
    pub jerk: f64,
}

impl Jet {
    /// `a·self + b·other`, derivative by derivative.
    pub fn combine(self, a: f64, other: Jet, b: f64) -> Jet {
        Jet {
            value: a * self.value + b * other.value,
            rate: a * self.rate + b * other.rate,
            accel: a * self.accel + b * other.accel,
            jerk: a * self.jerk + b * other.jerk,
        }
    }
}

/// Duration `T = π/ω` of a basis-motion segment at frequency `ω` [rad/s].
pub fn segment_duration_s(omega_rps: f64) -> f64 {
    PI / omega_rps
}

/// Frequency `ω = π/T` of a segment lasting `T` seconds.
pub fn segment_frequency_rps(duration_s: f64) -> f64 {
    PI / duration_s
}

/// `s₁(t) = ½ − 9/16 cos ωt + 1/16 cos 3ωt`: rest to rest with zero
/// acceleration at both ends (Eq. 5.14; derivatives from 5.12).
pub fn s1_rest(omega: f64, t: f64) -> Jet {
    let (s1, c1) = (omega * t).sin_cos();
    let (s3, c3) = (3.0 * omega * t).sin_cos();
    let w2 = omega * omega;
    Jet {
        value: 0.5 - 9.0 / 16.0 * c1 + c3 / 16.0,
        rate: 9.0 / 16.0 * omega * (s1 - s3 / 3.0),
        accel: 9.0 / 16.0 * w2 * (c1 - c3),
        jerk: 9.0 / 16.0 * w2 * omega * (3.0 * s3 - s1),
    }
}

/// `s₁(t) = 3/8 − ½ cos ωt + ⅛ cos 2ωt`: zero start acceleration, free end
/// acceleration `s̈₁(T) = −ω²` (Eq. 5.18).
pub fn s1_free(omega: f64, t: f64) -> Jet {
    let (s1, c1) = (omega * t).sin_cos();
    let (s2, c2) = (2.0 * omega * t).sin_cos();
    let w2 = omega * omega;
    Jet {
        value: 0.375 - 0.5 * c1 + 0.125 * c2,
        rate: 0.5 * omega * s1 - 0.25 * omega * s2,
        accel: 0.5 * w2 * (c1 - c2),
        jerk: w2 * omega * (s2 - 0.5 * s1),
    }
}

/// `s₂(t) = (1 − cos 2ωt)/(4ω²)`: zero position and velocity at both ends,
/// unit start acceleration (Eq. 5.19).
pub fn s2(omega: f64, t: f64) -> Jet {
    let (s, c) = (2.0 * omega * t).sin_cos();
    Jet {
        value: (1.0 - c) / (4.0 * omega * omega),
        rate: s / (2.0 * omega),
        accel: c,
        jerk: -2.0 * omega * s,
    }
}

/// The free-acceleration segment `ψ_i(t) = u_i + s₁(t)(u_{i+1} − u_i) +
/// s₂(t) ψ̈_i(0)` (Eqs. 5.9, 5.18, 5.19).
pub fn free_segment(u_start: f64, u_end: f64, accel_start: f64, omega: f64, t: f64) -> Jet {
    let moving = s1_free(omega, t).combine(u_end - u_start, s2(omega, t), accel_start);
    Jet {
        value: u_start + moving.value,
        ..moving
    }
}

/// The rest-to-rest segment `u_i + s₁(t)(u_{i+1} − u_i)` with the
/// zero-end-acceleration `s₁` (Eqs. 5.14, 5.29; the thesis' 5.29 omits the
/// `z_i +` term).
pub fn rest_segment(u_start: f64, u_end: f64, omega: f64, t: f64) -> Jet {
    let s = s1_rest(omega, t);
    let d = u_end - u_start;
    Jet {
        value: u_start + d * s.value,
        rate: d * s.rate,
        accel: d * s.accel,
        jerk: d * s.jerk,
    }
}

/// Acceleration at the end of a free segment, carried into the next one:
/// `ψ̈_i(T_i) = ω_i²(u_i − u_{i+1}) + ψ̈_i(0)` (Eq. 5.20).
pub fn end_acceleration(u_start: f64, u_end: f64, accel_start: f64, omega: f64) -> f64 {
    omega * omega * (u_start - u_end) + accel_start
}

/// The second-to-last point `u_{n−1}` that makes the final acceleration
/// zero (Eq. 5.22):
///
/// `u_{n−1} = ((h u_n − u_{n−2}) ω_{n−2}² − ψ̈_{n−2}(0)) / ((h − 1) ω_{n−2}²)`,
/// `h = ω_{n−1}²/ω_{n−2}²`.
///
/// `None` when `h = 1` (then `u_{n−1}` does not affect the final
/// acceleration; choose the two frequencies differently).
pub fn rest_point(
    u_before: f64,
    accel_before: f64,
    omega_before: f64,
    u_final: f64,
    omega_last: f64,
) -> Option<f64> {
    let w2 = omega_before * omega_before;
    let h = omega_last * omega_last / w2;
    if (h - 1.0).abs() < 1e-12 {
        return None;
    }
    Some(((h * u_final - u_before) * w2 - accel_before) / ((h - 1.0) * w2))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    /// Numerical derivative of one component of a jet function.
    fn fd(f: impl Fn(f64) -> f64, t: f64) -> f64 {
        let h = 1e-6;
        (f(t + h) - f(t - h)) / (2.0 * h)
    }

    /// Table 5.1: every constraint on s₁ and s₂.
    #[test]
    fn table_5_1_constraints() {
        for omega in [0.7, 2.5573, 2.8592, 9.0] {
            let t_end = segment_duration_s(omega);
            for s1 in [s1_rest, s1_free] {
                let (a, b) = (s1(omega, 0.0), s1(omega, t_end));
                assert_relative_eq!(a.value, 0.0, epsilon = 1e-14);
                assert_relative_eq!(b.value, 1.0, epsilon = 1e-14);
                assert_relative_eq!(a.rate, 0.0, epsilon = 1e-12);
                assert_relative_eq!(b.rate, 0.0, epsilon = 1e-12);
                assert_relative_eq!(a.accel, 0.0, epsilon = 1e-12);
            }
            // Zero end acceleration only for (5.14); (5.18) ends at −ω².
            assert_relative_eq!(s1_rest(omega, t_end).accel, 0.0, epsilon = 1e-12);
            assert_relative_eq!(s1_free(omega, t_end).accel, -omega * omega, epsilon = 1e-12);
            let (a, b) = (s2(omega, 0.0), s2(omega, t_end));
            assert_relative_eq!(a.value, 0.0, epsilon = 1e-14);
            assert_relative_eq!(b.value, 0.0, epsilon = 1e-14);
            assert_relative_eq!(a.rate, 0.0, epsilon = 1e-12);
            assert_relative_eq!(b.rate, 0.0, epsilon = 1e-12);
            assert_relative_eq!(a.accel, 1.0, epsilon = 1e-14);
        }
    }

    #[test]
    fn monotone_from_zero_to_one() {
        let omega = 2.0;
        for s1 in [s1_rest, s1_free] {
            let mut last = -1.0;
            for i in 0..=1000 {
                let t = segment_duration_s(omega) * i as f64 / 1000.0;
                let v = s1(omega, t).value;
                assert!(v >= last - 1e-15 && (-1e-15..=1.0 + 1e-15).contains(&v));
                last = v;
            }
        }
    }

    proptest! {
        #[test]
        fn derivatives_match_finite_differences(omega in 0.5..10.0f64, frac in 0.01..0.99f64) {
            let t = frac * segment_duration_s(omega);
            for f in [s1_rest, s1_free, s2] {
                let j = f(omega, t);
                let tol = 1e-5 * omega.powi(3).max(1.0);
                prop_assert!((fd(|t| f(omega, t).value, t) - j.rate).abs() < tol);
                prop_assert!((fd(|t| f(omega, t).rate, t) - j.accel).abs() < tol);
                prop_assert!((fd(|t| f(omega, t).accel, t) - j.jerk).abs() < tol);
            }
        }

        /// Eq. 5.20 is the end acceleration of Eq. 5.9, and Eq. 5.22 zeroes it.
        #[test]
        fn recursion_and_rest_point(u0 in -1.0..1.0f64, u1 in -1.0..1.0f64, u3 in -1.0..1.0f64,
                                    a0 in -5.0..5.0f64, w0 in 1.0..4.0f64, w1 in 1.0..4.0f64) {
            let end = free_segment(u0, u1, a0, w0, segment_duration_s(w0));
            prop_assert!((end.value - u1).abs() < 1e-12);
            prop_assert!(end.rate.abs() < 1e-9);
            prop_assert!((end.accel - end_acceleration(u0, u1, a0, w0)).abs() < 1e-9);
            prop_assume!((w0 - w1).abs() > 0.05);
            // Segments u0 → u2 → u3 with u2 from (5.22) end with zero acceleration.
            let u2 = rest_point(u0, a0, w0, u3, w1).unwrap();
            let a2 = end_acceleration(u0, u2, a0, w0);
            prop_assert!(end_acceleration(u2, u3, a2, w1).abs() < 1e-9 * (1.0 + u2.abs() * w1 * w1));
        }
    }

    #[test]
    fn equal_frequencies_have_no_rest_point() {
        assert_eq!(rest_point(0.0, 1.0, 2.0, 1.0, 2.0), None);
    }
}
