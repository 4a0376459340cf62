//! Unit quaternions: logarithm, exponential and power with explicit
//! conventions (thesis Sec. 6.2.2, Eqs. 6.9–6.14), and orientation helpers.
//!
//! Convention: a unit quaternion `q = (cos α, sin α · u)` with `|u| = 1`
//! represents a rotation by the angle `2α` about `u`. Then
//!
//! - `log q = α u` (a pure quaternion, returned as its vector part, |log q| ≤ π/2
//!   once `q` is put on the hemisphere `w ≥ 0`; see [`log`]),
//! - `exp v = (cos |v|, sin |v| · v/|v|)`, so `exp(log q) = q`,
//! - `q^s = exp(s · log q)`.
//!
//! nalgebra's `UnitQuaternion::ln/exp` use other scalings and are not mutual
//! inverses on unit quaternions, so they are not used here. Small angles are
//! handled with Taylor series so nothing divides by a vanishing norm.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// Below this angle the sinc-type ratios use their Taylor series.
const SMALL_ANGLE: f64 = 1e-4;

/// `sin x / x`, accurate near zero.
fn sinc(x: f64) -> f64 {
    if x.abs() < SMALL_ANGLE {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

/// `x / sin x`, accurate near zero (valid for |x| < π).
fn inv_sinc(x: f64) -> f64 {
    if x.abs() < SMALL_ANGLE {
        1.0 + x * x / 6.0
    } else {
        x / x.sin()
    }
}

/// Exponential of the pure quaternion `(0, v)`: `(cos |v|, sin |v| · v/|v|)` (Eq. 6.12).
pub fn exp(v: &Vector3<f64>) -> UnitQuaternion<f64> {
    let a = v.norm();
    let s = sinc(a);
    UnitQuaternion::new_unchecked(Quaternion::new(a.cos(), s * v.x, s * v.y, s * v.z))
}

/// Logarithm of a unit quaternion, as the vector part `α u` of the pure
/// quaternion `log q` (Eq. 6.11), with `α ∈ [0, π]`.
///
/// No hemisphere is chosen here: `log(−q)` differs from `log(q)`. Use
/// [`shortest_arc`] first when the shortest rotation is wanted.
pub fn log(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let w = q.w.clamp(-1.0, 1.0);
    let v = q.imag();
    let sin_a = v.norm();
    let a = sin_a.atan2(w);
    // α / sin α, with sin α = |v|; near α = π the vector part vanishes too,
    // and the direction of v is still meaningful while |v| > 0.
    if a < std::f64::consts::PI - SMALL_ANGLE {
        v * inv_sinc(a)
    } else if sin_a > 0.0 {
        v * (a / sin_a)
    } else {
        // q = −1: rotation by 2π, any axis; choose x.
        Vector3::new(a, 0.0, 0.0)
    }
}

/// Power `q^s = exp(s · log q)` (Eq. 6.14).
pub fn pow(q: &UnitQuaternion<f64>, s: f64) -> UnitQuaternion<f64> {
    exp(&(log(q) * s))
}

/// `q` or `−q`, whichever is closer to `reference` (non-negative dot
/// product), so that interpolation from `reference` takes the shortest arc.
pub fn shortest_arc(
    reference: &UnitQuaternion<f64>,
    q: &UnitQuaternion<f64>,
) -> UnitQuaternion<f64> {
    if reference.coords.dot(&q.coords) < 0.0 {
        UnitQuaternion::new_unchecked(-q.into_inner())
    } else {
        *q
    }
}

/// `2 Eᵀ(q) v` with the Jacobian `E(q) = [−εᵀ; η1 + S(ε)]` (Eq. 6.14): the
/// body-frame angular velocity `ω = 2Eᵀq̇` for `v = q̇` (Eq. 6.16) and the
/// body-frame angular acceleration `ω̇ = 2Eᵀq̈` for `v = q̈` (Eq. 6.17, valid
/// because `Ėᵀq̇ = 0` for unit quaternions). `q̇ = ½ E(q) ω` is `q ⊗ (0, ω)/2`.
pub fn body_rate(q: &UnitQuaternion<f64>, v: &Quaternion<f64>) -> Vector3<f64> {
    let (eta, eps) = (q.w, q.imag());
    let (v0, vv) = (v.w, v.imag());
    // Eᵀ v = −ε v₀ + η v_vec + S(ε)ᵀ v_vec = −ε v₀ + η v_vec − ε × v_vec.
    2.0 * (-eps * v0 + vv * eta - eps.cross(&vv))
}

/// The modified SLERP of a point-to-point rotation (Eq. 6.37):
/// `ζ(s) = q_i exp(s φ)` with `φ = log(q_i* q_{i+1})` taken along the
/// shortest arc (`q_{i+1}` or `−q_{i+1}`, Sec. 6.2.2), so `ζ(0) = q_i`,
/// `ζ(1) = ±q_{i+1}` and the path is the geodesic between them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slerp {
    pub start: UnitQuaternion<f64>,
    /// `φ = log(q_i* q_{i+1})`, half the rotation vector from `q_i` to
    /// `q_{i+1}` in the body frame of `q_i` (Eq. 6.36), `|φ| ≤ π/2`.
    pub phi: Vector3<f64>,
}

impl Slerp {
    /// The shortest-arc SLERP from `from` to `to`.
    pub fn new(from: &UnitQuaternion<f64>, to: &UnitQuaternion<f64>) -> Slerp {
        let to = shortest_arc(from, to);
        Slerp {
            start: *from,
            phi: log(&(from.inverse() * to)),
        }
    }

    /// `ζ = q_i exp(s φ)` (Eqs. 6.37–6.38).
    pub fn at(&self, s: f64) -> UnitQuaternion<f64> {
        self.start * exp(&(self.phi * s))
    }

    /// `ζ`, `ζ̇ = ζ φ ṡ` and `ζ̈ = ζ̇ φ ṡ + ζ φ s̈` (Eqs. 6.39–6.40) for a
    /// path parameter `s(t)` with rates `ṡ`, `s̈`.
    pub fn derivatives(
        &self,
        s: f64,
        ds: f64,
        dds: f64,
    ) -> (UnitQuaternion<f64>, Quaternion<f64>, Quaternion<f64>) {
        let z = self.at(s);
        let phi = Quaternion::from_imag(self.phi);
        let dz = z.into_inner() * phi * ds;
        let ddz = dz * phi * ds + z.into_inner() * phi * dds;
        (z, dz, ddz)
    }

    /// Body-frame angular velocity and acceleration along the path:
    /// `ω = 2Eᵀζ̇ = 2φṡ`, `ω̇ = 2Eᵀζ̈ = 2φs̈` (Eqs. 6.16–6.17; the rotation
    /// axis is fixed, so the closed forms are exact).
    pub fn body_rates(&self, ds: f64, dds: f64) -> (Vector3<f64>, Vector3<f64>) {
        (self.phi * (2.0 * ds), self.phi * (2.0 * dds))
    }
}

/// Rotation by `angle` about the unit `axis`.
pub fn axis_angle(axis: &Vector3<f64>, angle: f64) -> UnitQuaternion<f64> {
    exp(&(axis * (0.5 * angle)))
}

/// Orientation from tilt-and-torsion angles `[φ, θ, σ]` in the thesis'
/// convention (Sec. 4.3.2, Eq. 6.45): a tilt by `θ` about the horizontal axis
/// `n = [cos φ, sin φ, 0]ᵀ`, then a torsion by `σ` about the tilted platform
/// `z` axis: `Q = R(n, θ) · R(z, σ)`.
///
/// Note: Bonev et al. (2002) take `φ` as the azimuth of the direction the
/// platform `z` axis tilts towards, i.e. a tilt axis `[−sin φ, cos φ, 0]ᵀ`;
/// the thesis (4.34, 6.45) rotates about `[cos φ, sin φ, 0]ᵀ`. cspr follows
/// the thesis so its numbers can be compared directly.
pub fn from_tilt_torsion(phi: f64, theta: f64, sigma: f64) -> UnitQuaternion<f64> {
    let n = Vector3::new(phi.cos(), phi.sin(), 0.0);
    axis_angle(&n, theta) * axis_angle(&Vector3::z(), sigma)
}

/// Tilt-and-torsion angles `[φ, θ, σ]` of `q` in the convention of
/// [`from_tilt_torsion`] (its inverse): `θ ∈ [0, π]` is the angle between
/// the platform and fixed `z` axes, `φ` the azimuth of the tilt axis
/// (`0` when `θ = 0`), `σ ∈ (−π, π]` the torsion.
pub fn to_tilt_torsion(q: &UnitQuaternion<f64>) -> [f64; 3] {
    let z = q * Vector3::z();
    let theta = z.z.clamp(-1.0, 1.0).acos();
    // R(n, θ) e_z = (sin φ sin θ, −cos φ sin θ, cos θ).
    let phi = if z.x.hypot(z.y) > 1e-12 {
        z.x.atan2(-z.y)
    } else {
        0.0
    };
    let rest = axis_angle(&Vector3::new(phi.cos(), phi.sin(), 0.0), theta).inverse() * q;
    let sigma = 2.0 * rest.k.atan2(rest.w);
    let sigma = if sigma > std::f64::consts::PI {
        sigma - std::f64::consts::TAU
    } else if sigma <= -std::f64::consts::PI {
        sigma + std::f64::consts::TAU
    } else {
        sigma
    };
    [phi, theta, sigma]
}

/// Rotation by `theta` about the fixed `z` axis: the orientation of a planar
/// platform (Ch. 3), where the plane holds the `x` (down) and `y` axes.
pub fn planar(theta: f64) -> UnitQuaternion<f64> {
    axis_angle(&Vector3::z(), theta)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn unit_quaternion() -> impl Strategy<Value = UnitQuaternion<f64>> {
        (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64)
            .prop_filter("non-zero", |(w, x, y, z)| {
                w * w + x * x + y * y + z * z > 1e-3
            })
            .prop_map(|(w, x, y, z)| UnitQuaternion::new_normalize(Quaternion::new(w, x, y, z)))
    }

    proptest! {
        #[test]
        fn exp_log_is_identity(q in unit_quaternion()) {
            let back = exp(&log(&q));
            prop_assert!((back.coords - q.coords).norm() < 1e-12);
        }

        #[test]
        fn log_exp_is_identity_within_pi(v in (-1.5..1.5f64, -1.5..1.5f64, -1.5..1.5f64)) {
            let v = Vector3::new(v.0, v.1, v.2);
            prop_assume!(v.norm() < std::f64::consts::PI - 1e-3);
            prop_assert!((log(&exp(&v)) - v).norm() < 1e-12);
        }

        #[test]
        fn power_halves_compose(q in unit_quaternion()) {
            let h = pow(&q, 0.5);
            prop_assert!(((h * h).coords - q.coords).norm() < 1e-12);
        }

        #[test]
        fn shortest_arc_is_on_reference_hemisphere(a in unit_quaternion(), b in unit_quaternion()) {
            let c = shortest_arc(&a, &b);
            prop_assert!(a.coords.dot(&c.coords) >= 0.0);
            prop_assert!(c.angle_to(&b) < 1e-12);
        }
    }

    proptest! {
        #[test]
        fn slerp_endpoints_and_shortest_arc(a in unit_quaternion(), b in unit_quaternion()) {
            let z = Slerp::new(&a, &b);
            prop_assert!((z.at(0.0).coords - a.coords).norm() < 1e-12);
            prop_assert!(z.at(1.0).angle_to(&b) < 1e-7);
            prop_assert!(z.phi.norm() <= std::f64::consts::FRAC_PI_2 + 1e-12);
        }

        /// ω = 2Eᵀq̇ and ω̇ = 2Eᵀq̈ (6.16–6.17) agree with the closed forms
        /// and with finite differences of q(t) along a modified SLERP.
        #[test]
        fn body_rates_match_finite_differences(a in unit_quaternion(), b in unit_quaternion(),
                                                 t in 0.05..1.2f64) {
            let z = Slerp::new(&a, &b);
            let w = 2.5;
            let s = |t: f64| crate::basis::s1_rest(w, t);
            let (q, dq, ddq) = z.derivatives(s(t).value, s(t).rate, s(t).accel);
            let (om, dom) = z.body_rates(s(t).rate, s(t).accel);
            prop_assert!((body_rate(&q, &dq) - om).norm() < 1e-12);
            prop_assert!((body_rate(&q, &ddq) - dom).norm() < 1e-10);
            let h = 1e-6;
            let (qp, qm) = (z.at(s(t + h).value), z.at(s(t - h).value));
            let fd = (qp.into_inner() - qm.into_inner()) / (2.0 * h);
            prop_assert!((fd - dq).norm() < 1e-6);
            // Body rate from the finite-difference q̇: q* q̇ = (0, ω/2).
            let wb = (q.inverse().into_inner() * fd).imag() * 2.0;
            prop_assert!((wb - om).norm() < 1e-6);
        }
    }

    #[test]
    fn tilt_torsion_round_trip() {
        for &(phi, theta, sigma) in &[
            (0.3, 0.5, 0.0),
            (-2.0, 1.2, 0.4),
            (2.14, 0.4, -0.2),
            (1.0, 0.0, 0.3),
        ] {
            let q = from_tilt_torsion(phi, theta, sigma);
            let [p, t, s] = to_tilt_torsion(&q);
            assert!(from_tilt_torsion(p, t, s).angle_to(&q) < 1e-12);
            assert_relative_eq!(t, theta, epsilon = 1e-12);
            if theta > 0.0 {
                assert_relative_eq!(p, phi, epsilon = 1e-12);
                assert_relative_eq!(s, sigma, epsilon = 1e-12);
            }
        }
    }

    #[test]
    fn exp_matches_rotation_angle() {
        let q = axis_angle(&Vector3::x(), 0.7);
        assert_relative_eq!(q.angle(), 0.7, epsilon = 1e-14);
        assert_relative_eq!(log(&q), Vector3::new(0.35, 0.0, 0.0), epsilon = 1e-14);
    }

    #[test]
    fn small_angles_are_exact_to_rounding() {
        let v = Vector3::new(1e-9, -2e-9, 3e-10);
        assert_relative_eq!(log(&exp(&v)), v, epsilon = 1e-22);
    }

    #[test]
    fn tilt_about_thesis_axis() {
        // φ = 0: tilt about x; the platform z axis goes towards −y.
        let q = from_tilt_torsion(0.0, 0.5, 0.0);
        let z = q * Vector3::z();
        assert_relative_eq!(
            z,
            Vector3::new(0.0, -0.5f64.sin(), 0.5f64.cos()),
            epsilon = 1e-14
        );
    }
}
