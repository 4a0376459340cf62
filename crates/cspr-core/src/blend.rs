//! Blending two motions with a time function `U(τ)` (thesis Ch. 7).
//!
//! The transition of Eq. 7.8 is `p(t) = p_a(t) + U(τ) (p_b(t) − p_a(t))`
//! with `τ = (t − δ)/T`. Its derivatives (Eq. 7.10) need `U` and its first
//! three time derivatives, which [`Blend::eval`] returns.
//!
//! Orientation is blended with the same `U` (so that rotation and
//! translation arrive together): `Q(t) = Q_a(t) · exp(U · log(Q_a(t)* Q_b(t)))`,
//! the modified-SLERP form of Eqs. 6.39–6.40 with a time-varying relative
//! rotation. Its body-frame `ω`, `ω̇` are computed in closed form with the
//! right Jacobian of the rotation exponential ([`blend_motion`]).
//!
//! Thesis typos noted here: Eqs. 7.13, 7.14 and 7.16 write `Ü` where the
//! third derivative `U⃛` is meant (the jerk at the ends is `U⃛(0) s_i + p⃛_i`;
//! jerk continuity needs `U⃛(0) = U⃛(1) = 0`; the quintic has
//! `U⃛(0) = U⃛(1) = 60/T³`, its `Ü(0) = Ü(1) = 0`).

use crate::motion::Motion;
use crate::quat;
use nalgebra::{UnitQuaternion, Vector3};

/// The time function `U(τ)` of a transition.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Blend {
    /// `U = 6τ⁵ − 15τ⁴ + 10τ³` (Eq. 7.15): continuous up to acceleration;
    /// the jerk jumps by `60/T³ · s` at both ends (Eq. 7.16).
    Quintic,
    /// `U = −20τ⁷ + 70τ⁶ − 84τ⁵ + 35τ⁴` (Eq. 7.17): continuous up to jerk.
    Septic,
}

/// `U` and its first three derivatives with respect to time at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlendValue {
    pub u: f64,
    /// `dU/dt` [1/s].
    pub du: f64,
    /// `d²U/dt²` [1/s²].
    pub ddu: f64,
    /// `d³U/dt³` [1/s³].
    pub dddu: f64,
}

impl BlendValue {
    /// `U ≡ 1` (after arrival).
    pub const ONE: BlendValue = BlendValue {
        u: 1.0,
        du: 0.0,
        ddu: 0.0,
        dddu: 0.0,
    };
    /// `U ≡ 0` (before departure).
    pub const ZERO: BlendValue = BlendValue {
        u: 0.0,
        du: 0.0,
        ddu: 0.0,
        dddu: 0.0,
    };
}

impl Blend {
    /// Name used in specs and plans.
    pub fn name(self) -> &'static str {
        match self {
            Blend::Quintic => "quintic",
            Blend::Septic => "septic",
        }
    }

    /// `U(τ)` and its time derivatives at `τ = t/T` for a transition of
    /// duration `T` (Eqs. 7.15, 7.17); `τ` is clamped to `[0, 1]`, outside
    /// of which `U` is constant.
    pub fn eval(self, tau: f64, duration_s: f64) -> BlendValue {
        if tau <= 0.0 {
            return BlendValue::ZERO;
        }
        if tau >= 1.0 {
            return BlendValue::ONE;
        }
        let t = tau;
        let (u, d1, d2, d3) = match self {
            Blend::Quintic => (
                t * t * t * (10.0 + t * (-15.0 + 6.0 * t)),
                t * t * (30.0 + t * (-60.0 + 30.0 * t)),
                t * (60.0 + t * (-180.0 + 120.0 * t)),
                60.0 + t * (-360.0 + 360.0 * t),
            ),
            Blend::Septic => (
                t.powi(4) * (35.0 + t * (-84.0 + t * (70.0 - 20.0 * t))),
                t.powi(3) * (140.0 + t * (-420.0 + t * (420.0 - 140.0 * t))),
                t * t * (420.0 + t * (-1680.0 + t * (2100.0 - 840.0 * t))),
                t * (840.0 + t * (-5040.0 + t * (8400.0 - 4200.0 * t))),
            ),
        };
        let inv = 1.0 / duration_s;
        BlendValue {
            u,
            du: d1 * inv,
            ddu: d2 * inv * inv,
            dddu: d3 * inv * inv * inv,
        }
    }

    /// `d³U/dτ³` at the ends `τ = 0` and `τ = 1` (before dividing by `T³`):
    /// 60 for the quintic (Eq. 7.16), 0 for the septic.
    pub fn end_jerk(self) -> f64 {
        match self {
            Blend::Quintic => 60.0,
            Blend::Septic => 0.0,
        }
    }
}

/// Below this rotation angle the Jacobian coefficients use Taylor series.
const SERIES_ANGLE: f64 = 0.5;

/// Coefficients of the right Jacobian `J_r(φ) = I − a[φ]× + b[φ]×²` of the
/// rotation exponential (rotation vector `φ`, angle `θ = |φ|`), with
/// `a = (1 − cos θ)/θ²`, `b = (θ − sin θ)/θ³`, and `a'/θ`, `b'/θ`.
fn jacobian_coefficients(theta: f64) -> (f64, f64, f64, f64) {
    let t2 = theta * theta;
    if theta < SERIES_ANGLE {
        // Taylor series to θ¹⁰ (truncation < 1e-14 below 0.5 rad).
        let poly = |c: [f64; 6]| c.iter().rev().fold(0.0, |acc, k| acc * t2 + k);
        (
            poly([
                0.5,
                -1.0 / 24.0,
                1.0 / 720.0,
                -1.0 / 40320.0,
                1.0 / 3628800.0,
                -1.0 / 479001600.0,
            ]),
            poly([
                1.0 / 6.0,
                -1.0 / 120.0,
                1.0 / 5040.0,
                -1.0 / 362880.0,
                1.0 / 39916800.0,
                -1.0 / 6227020800.0,
            ]),
            poly([
                -1.0 / 12.0,
                1.0 / 180.0,
                -1.0 / 6720.0,
                1.0 / 453600.0,
                -1.0 / 47900160.0,
                0.0,
            ]),
            poly([
                -1.0 / 60.0,
                1.0 / 1260.0,
                -1.0 / 60480.0,
                1.0 / 4989600.0,
                -1.0 / 622702080.0,
                0.0,
            ]),
        )
    } else {
        let (s, c) = theta.sin_cos();
        let t4 = t2 * t2;
        (
            (1.0 - c) / t2,
            (theta - s) / (t2 * theta),
            (theta * s - 2.0 + 2.0 * c) / t4,
            ((1.0 - c) * theta - 3.0 * (theta - s)) / (t4 * theta),
        )
    }
}

/// Coefficient `c = 1/θ² − cot(θ/2)/(2θ)` of the inverse right Jacobian
/// `J_r(φ)⁻¹ = I + ½[φ]× + c[φ]×²` (θ = |φ| < 2π); its Taylor series below
/// 0.05 rad (from `x cot x`, truncation < 1e-20), where the closed form
/// loses digits to cancellation.
fn inverse_jacobian_coefficient(theta: f64) -> f64 {
    let t2 = theta * theta;
    if theta < 0.05 {
        1.0 / 12.0 + t2 * (1.0 / 720.0 + t2 * (1.0 / 30240.0 + t2 / 1209600.0))
    } else {
        let h = 0.5 * theta;
        (1.0 - h * h.cos() / h.sin()) / t2
    }
}

/// The right Jacobian `J_r(φ) = I − a[φ]× + b[φ]×²` of the rotation
/// exponential at `φ` ([`jacobian_coefficients`]), applied to vectors with
/// cross products (no 3×3 matrices): the body angular velocity of
/// `R = Exp(φ)` is `ω = J_r φ̇` and `ω̇ = J_r φ̈ + J̇_r φ̇`.
struct RightJacobian {
    phi: Vector3<f64>,
    theta: f64,
    a: f64,
    b: f64,
    da: f64,
    db: f64,
}

impl RightJacobian {
    fn at(phi: &Vector3<f64>) -> RightJacobian {
        let theta = phi.norm();
        let (a, b, da, db) = jacobian_coefficients(theta);
        RightJacobian {
            phi: *phi,
            theta,
            a,
            b,
            da,
            db,
        }
    }

    /// `J_r v`.
    fn times(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let pv = self.phi.cross(v);
        v - pv * self.a + self.phi.cross(&pv) * self.b
    }

    /// `J̇_r v` along `φ̇`: `−(a'/θ)(φ·φ̇)[φ]×v − a[φ̇]×v + (b'/θ)(φ·φ̇)[φ]×²v
    /// + b([φ̇]×[φ]× + [φ]×[φ̇]×)v`.
    fn rate_times(&self, dphi: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        let rate = self.phi.dot(dphi);
        let pv = self.phi.cross(v);
        let dv = dphi.cross(v);
        -pv * (self.da * rate) - dv * self.a
            + self.phi.cross(&pv) * (self.db * rate)
            + (dphi.cross(&pv) + self.phi.cross(&dv)) * self.b
    }

    /// `J_r⁻¹ v = v + ½ φ × v + c φ × (φ × v)` ([`inverse_jacobian_coefficient`]).
    fn solve(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let pv = self.phi.cross(v);
        v + pv * 0.5 + self.phi.cross(&pv) * inverse_jacobian_coefficient(self.theta)
    }
}

/// Blend two motions with `U` (Eqs. 7.8 and 7.10 for the position; the
/// quaternion blend of this module's header for the orientation).
///
/// Position: `p = p_a + U s`, `ṗ = ṗ_a + U̇ s + U ṡ`,
/// `p̈ = p̈_a + Ü s + 2U̇ ṡ + U s̈` with `s = p_b − p_a`.
///
/// Orientation: with the relative rotation `D = Q_a* Q_b` (shortest arc,
/// rotation vector `ψ`, `ω_D = ω_b − R_Dᵀ ω_a`), `ψ̇ = J_r(ψ)⁻¹ ω_D`,
/// `ψ̈ = J_r(ψ)⁻¹ (ω̇_D − J̇_r ψ̇)`; the partial rotation `φ = U ψ` gives
/// `Q = Q_a Exp(φ)` with `ω = R_φᵀ ω_a + J_r(φ) φ̇` and
/// `ω̇ = R_φᵀ ω̇_a − ω_φ × R_φᵀ ω_a + J_r(φ) φ̈ + J̇_r(φ) φ̇`.
/// The blend is defined while the relative rotation stays below π.
pub fn blend_motion(a: &Motion, b: &Motion, u: &BlendValue) -> Motion {
    // Exactly the source before departure and the goal after arrival.
    if *u == BlendValue::ZERO {
        return *a;
    }
    if *u == BlendValue::ONE {
        return *b;
    }
    let s = b.pose.position_m - a.pose.position_m;
    let ds = b.velocity_mps - a.velocity_mps;
    let dds = b.acceleration_mps2 - a.acceleration_mps2;
    let mut m = *a;
    m.pose.position_m += s * u.u;
    m.velocity_mps += s * u.du + ds * u.u;
    m.acceleration_mps2 += s * u.ddu + ds * (2.0 * u.du) + dds * u.u;

    if a.pose.orientation == b.pose.orientation
        && a.angular_velocity_rps == b.angular_velocity_rps
        && a.angular_acceleration_rps2 == b.angular_acceleration_rps2
    {
        // Same orientation motion on both sides (e.g. constant orientations).
        return m;
    }
    let qa = a.pose.orientation;
    let qb = quat::shortest_arc(&qa, &b.pose.orientation);
    let d = qa.inverse() * qb;
    match common_axis(&d, a, b) {
        Some(n) => coaxial_rotation(&mut m, a, b, &d, &n, u),
        None => general_rotation(&mut m, a, b, &d, u),
    }
    m
}

/// [`blend_motion`]'s orientation in general (the header's closed form
/// with the right Jacobian).
fn general_rotation(
    m: &mut Motion,
    a: &Motion,
    b: &Motion,
    d: &UnitQuaternion<f64>,
    u: &BlendValue,
) {
    let qa = a.pose.orientation;
    let psi = quat::log(d) * 2.0;
    let (wa, dwa) = (a.angular_velocity_rps, a.angular_acceleration_rps2);
    let d_inv = d.inverse();
    let wa_in_d = d_inv * wa;
    let w_d = b.angular_velocity_rps - wa_in_d;
    let dw_d = b.angular_acceleration_rps2 - d_inv * dwa + w_d.cross(&wa_in_d);
    let jd = RightJacobian::at(&psi);
    let dpsi = jd.solve(&w_d);
    let ddpsi = jd.solve(&(dw_d - jd.rate_times(&dpsi, &dpsi)));

    let phi = psi * u.u;
    let dphi = psi * u.du + dpsi * u.u;
    let ddphi = psi * u.ddu + dpsi * (2.0 * u.du) + ddpsi * u.u;
    let r: UnitQuaternion<f64> = quat::exp(&(phi * 0.5));
    let jr = RightJacobian::at(&phi);
    let w_r = jr.times(&dphi);
    let r_inv = r.inverse();
    let wa_in_r = r_inv * wa;
    m.pose.orientation = qa * r;
    m.angular_velocity_rps = wa_in_r + w_r;
    m.angular_acceleration_rps2 =
        r_inv * dwa - w_r.cross(&wa_in_r) + jr.times(&ddphi) + jr.rate_times(&dphi, &dphi);
}

/// The axis `n` about which the relative rotation `D = Q_a* Q_b` and both
/// sides' rates `ω_a, ω̇_a, ω_b, ω̇_b` all lie (to round-off: every component
/// off `n` below 1e-12 of the vector's size plus 1e-15 in SI units; `n` is
/// the direction of the largest), e.g. a planar platform's `z`;
/// `None` when they do not share one.
fn common_axis(d: &UnitQuaternion<f64>, a: &Motion, b: &Motion) -> Option<Vector3<f64>> {
    let vectors = [
        d.imag(),
        a.angular_velocity_rps,
        b.angular_velocity_rps,
        a.angular_acceleration_rps2,
        b.angular_acceleration_rps2,
    ];
    let n = vectors
        .iter()
        .max_by(|a, b| a.norm().total_cmp(&b.norm()))?;
    if n.norm() == 0.0 {
        return None;
    }
    let n = n.normalize();
    vectors
        .iter()
        .all(|v| v.cross(&n).norm() <= 1e-12 * v.norm() + 1e-15)
        .then_some(n)
}

/// [`blend_motion`]'s orientation for rotations about one axis `n`
/// ([`common_axis`]): there `R_φᵀ ω_a = ω_a`, `J_r(ψ) n = n` and
/// `J̇_r ψ̇ = 0`, so the quaternion blend is the blend of the angle about
/// `n`, `φ = U ψ` with `ψ` the angle of `D`, `ψ̇ = (ω_b − ω_a)·n`,
/// `ψ̈ = (ω̇_b − ω̇_a)·n` (Eq. 7.10 for one coordinate), `Q = Q_a Exp(φ n)`,
/// `ω = ω_a + φ̇ n`, `ω̇ = ω̇_a + φ̈ n`: the same values as the general
/// path (to round-off) without its Jacobians.
fn coaxial_rotation(
    m: &mut Motion,
    a: &Motion,
    b: &Motion,
    d: &UnitQuaternion<f64>,
    n: &Vector3<f64>,
    u: &BlendValue,
) {
    let psi = 2.0 * d.imag().dot(n).atan2(d.w);
    let dpsi = (b.angular_velocity_rps - a.angular_velocity_rps).dot(n);
    let ddpsi = (b.angular_acceleration_rps2 - a.angular_acceleration_rps2).dot(n);
    let phi = psi * u.u;
    let dphi = psi * u.du + dpsi * u.u;
    let ddphi = psi * u.ddu + dpsi * (2.0 * u.du) + ddpsi * u.u;
    m.pose.orientation = a.pose.orientation * quat::exp(&(n * (0.5 * phi)));
    m.angular_velocity_rps = a.angular_velocity_rps + n * dphi;
    m.angular_acceleration_rps2 = a.angular_acceleration_rps2 + n * ddphi;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::Pose;
    use approx::assert_relative_eq;

    #[test]
    fn boundary_conditions_7_9_and_7_11() {
        for blend in [Blend::Quintic, Blend::Septic] {
            let t = 1.7;
            let (lo, hi) = (blend.eval(1e-12, t), blend.eval(1.0 - 1e-12, t));
            assert_relative_eq!(lo.u, 0.0, epsilon = 1e-12);
            assert_relative_eq!(hi.u, 1.0, epsilon = 1e-12);
            for v in [lo, hi] {
                assert_relative_eq!(v.du, 0.0, epsilon = 1e-9);
                assert_relative_eq!(v.ddu, 0.0, epsilon = 1e-9);
                assert_relative_eq!(v.dddu * t.powi(3), blend.end_jerk(), epsilon = 1e-8);
            }
            // Monotone increasing on [0, 1] (Sec. 7.3).
            let mut prev = 0.0;
            for i in 1..=100 {
                let v = blend.eval(i as f64 / 100.0, t).u;
                assert!(v >= prev);
                prev = v;
            }
        }
    }

    /// Rotations about one axis (a planar platform's z, and a tilted
    /// axis): the coaxial path gives the general path's values.
    #[test]
    fn coaxial_rotation_equals_the_general_blend() {
        let axes = [Vector3::z(), Vector3::new(0.3, -0.5, 0.8).normalize()];
        let mut k = 0.0f64;
        for n in axes {
            for (theta_a, theta_b) in [(0.1, 1.2), (-2.5, 0.4), (3.0, -3.0), (0.7, 0.7)] {
                k += 1.0;
                let motion = |theta: f64, w: f64, dw: f64| {
                    let mut m = Motion::rest(Pose {
                        position_m: Vector3::new(0.2 * k, 0.0, -1.0),
                        orientation: UnitQuaternion::from_axis_angle(
                            &nalgebra::Unit::new_normalize(n),
                            theta,
                        ),
                    });
                    m.angular_velocity_rps = n * w;
                    m.angular_acceleration_rps2 = n * dw;
                    m
                };
                let a = motion(theta_a, 0.8 * k.sin(), -1.3);
                let b = motion(theta_b, -0.4, 2.1 * k.cos());
                for tau in [0.1, 0.35, 0.5, 0.9] {
                    let u = Blend::Quintic.eval(tau, 1.7);
                    let qa = a.pose.orientation;
                    let d = qa.inverse() * quat::shortest_arc(&qa, &b.pose.orientation);
                    let axis = common_axis(&d, &a, &b).expect("one axis");
                    let (mut fast, mut general) = (a, a);
                    coaxial_rotation(&mut fast, &a, &b, &d, &axis, &u);
                    general_rotation(&mut general, &a, &b, &d, &u);
                    assert!(fast.pose.orientation.angle_to(&general.pose.orientation) < 1e-12);
                    assert_relative_eq!(
                        fast.angular_velocity_rps,
                        general.angular_velocity_rps,
                        epsilon = 1e-11
                    );
                    assert_relative_eq!(
                        fast.angular_acceleration_rps2,
                        general.angular_acceleration_rps2,
                        epsilon = 1e-10
                    );
                }
            }
        }
        // Rates off the relative rotation's axis: the general path.
        let mut a = Motion::rest(Pose::at(Vector3::zeros()));
        a.pose.orientation = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.5);
        a.angular_velocity_rps = Vector3::new(0.1, 0.0, 0.3);
        let b = Motion::rest(Pose::at(Vector3::zeros()));
        let d = a.pose.orientation.inverse() * b.pose.orientation;
        assert!(common_axis(&d, &a, &b).is_none());
    }

    #[test]
    fn derivatives_match_finite_differences() {
        for blend in [Blend::Quintic, Blend::Septic] {
            let (t, h) = (2.3, 1e-6);
            for tau in [0.1, 0.37, 0.5, 0.81] {
                let f = |tt: f64| blend.eval(tt / t, t);
                let x = tau * t;
                let v = f(x);
                assert_relative_eq!(v.du, (f(x + h).u - f(x - h).u) / (2.0 * h), epsilon = 1e-7);
                assert_relative_eq!(
                    v.ddu,
                    (f(x + h).du - f(x - h).du) / (2.0 * h),
                    epsilon = 1e-7
                );
                assert_relative_eq!(
                    v.dddu,
                    (f(x + h).ddu - f(x - h).ddu) / (2.0 * h),
                    epsilon = 1e-6
                );
            }
        }
    }

    /// The matrix form of the right Jacobian and its rate (the header's
    /// closed form, as the blend computed it before [`RightJacobian`]).
    fn right_jacobian_matrices(
        phi: &Vector3<f64>,
        dphi: &Vector3<f64>,
    ) -> (nalgebra::Matrix3<f64>, nalgebra::Matrix3<f64>) {
        let (a, b, da, db) = jacobian_coefficients(phi.norm());
        let p = phi.cross_matrix();
        let dp = dphi.cross_matrix();
        let p2 = p * p;
        let rate = phi.dot(dphi);
        let j = nalgebra::Matrix3::identity() - p * a + p2 * b;
        let dj = -p * (da * rate) - dp * a + p2 * (db * rate) + (dp * p + p * dp) * b;
        (j, dj)
    }

    #[test]
    fn right_jacobian_by_cross_products_equals_the_matrices() {
        let v = Vector3::new(0.3, -1.1, 0.7);
        let dphi = Vector3::new(-0.4, 0.2, 0.9);
        for theta in [0.0, 1e-9, 2e-4, 0.04, 0.06, 0.3, 0.5, 1.0, 2.0, 3.1] {
            let phi = Vector3::new(0.6, -0.48, 0.64) * theta;
            let (j, dj) = right_jacobian_matrices(&phi, &dphi);
            let jr = RightJacobian::at(&phi);
            assert_relative_eq!(jr.times(&v), j * v, epsilon = 1e-14);
            assert_relative_eq!(jr.rate_times(&dphi, &v), dj * v, epsilon = 1e-13);
            let inv = j.try_inverse().unwrap();
            assert_relative_eq!(jr.solve(&v), inv * v, epsilon = 1e-13);
            assert_relative_eq!(jr.times(&jr.solve(&v)), v, epsilon = 1e-13);
        }
        // The series and the closed form of the inverse's coefficient agree.
        let (below, above) = (
            inverse_jacobian_coefficient(0.05 * (1.0 - 1e-12)),
            inverse_jacobian_coefficient(0.05 * (1.0 + 1e-12)),
        );
        assert_relative_eq!(below, above, epsilon = 1e-12);
    }

    #[test]
    fn jacobian_series_matches_closed_form_at_threshold() {
        let below = jacobian_coefficients(SERIES_ANGLE * (1.0 - 1e-12));
        let above = jacobian_coefficients(SERIES_ANGLE * (1.0 + 1e-12));
        assert_relative_eq!(below.0, above.0, epsilon = 1e-12);
        assert_relative_eq!(below.1, above.1, epsilon = 1e-12);
        assert_relative_eq!(below.2, above.2, epsilon = 1e-12);
        assert_relative_eq!(below.3, above.3, epsilon = 1e-12);
    }

    #[test]
    fn blending_a_motion_with_itself_is_the_motion() {
        let mut a = Motion::rest(Pose {
            position_m: Vector3::new(0.1, 0.2, -1.0),
            orientation: quat::from_tilt_torsion(0.3, 0.4, 0.5),
        });
        a.angular_velocity_rps = Vector3::new(0.3, -0.2, 0.7);
        a.angular_acceleration_rps2 = Vector3::new(-0.1, 0.4, 0.2);
        let m = blend_motion(&a, &a, &Blend::Quintic.eval(0.4, 1.0));
        assert_relative_eq!(
            m.angular_velocity_rps,
            a.angular_velocity_rps,
            epsilon = 1e-12
        );
        assert_relative_eq!(
            m.angular_acceleration_rps2,
            a.angular_acceleration_rps2,
            epsilon = 1e-12
        );
        assert!(m.pose.orientation.angle_to(&a.pose.orientation) < 1e-12);
    }
}
