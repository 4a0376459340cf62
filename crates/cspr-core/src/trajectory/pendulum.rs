//! Planar natural motion with rotation (Ch. 3): the translation is the
//! natural harmonic motion of the equivalent springs (Eqs. 3.15–3.22) and
//! the rotation a free undamped pendulum (Eq. 3.23),
//! `I θ̈ + A cos θ + B sin θ = 0`, i.e. `Θ̈ + ω₁² sin Θ = 0` with
//! `Θ = θ + δ`, `δ = atan2(A, B)`, `ω₁² = √(A² + B²)/I` (Eqs. 3.12, 3.24),
//! solved exactly with Jacobi's `sn` (Eqs. 3.25–3.27).
//!
//! For a planar robot (Ch. 3 plane, `x` down) with the equivalent springs
//! `k_j` at the equilibrium, the moment of the springs about the centre of
//! mass is `τ = −Σ k_j (Q a_j)·(E b_j)` when `Σ k_j a_j = 0` (Eq. 3.9 with
//! the coupling condition 3.28), which gives, for any anchor geometry,
//! `A = Σ k_j a_j·(E b_j)` and `B = Σ k_j a_j·b_j` (body-frame `a_j`,
//! `E` the rotation by +90°). For the architecture of Fig. 3.4 this is
//! `A = 0`, `B = k₁ L L₁` (Eq. 3.31).
//!
//! Thesis typos: (3.35) and (3.38) omit the mass (`k₁ = m (L₂ − y_s) ω_n² /
//! (2L₂ + L₁)`, and `J` has `m` in the numerator), while (3.39) has an extra
//! `m` in the denominator (with `I = mL²/12` the mass cancels); all three are
//! right for the thesis' `m = 1 kg`.

use super::{Periodic, Segment, Trajectory};
use crate::elliptic::{complete_k, jacobi, parameter_for_k};
use crate::equivalent_spring::{EquilibriumError, EquivalentSprings, at_equilibrium};
use crate::motion::{Motion, Pose, Seconds};
use crate::quat;
use crate::robot::Robot;
use nalgebra::Vector3;
use std::f64::consts::{FRAC_PI_2, PI};

/// The pendulum of the rotational component at an equilibrium pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PendulumModel {
    pub springs: EquivalentSprings,
    /// `A`, `B` of Eq. 3.12 [N·m].
    pub a_nm: f64,
    pub b_nm: f64,
    /// Small-amplitude frequency `ω₁ = (√(A² + B²)/I)^½` [rad/s] (Eq. 3.24).
    pub omega_1_rps: f64,
    /// `δ = atan2(A, B)` (Eq. 3.23): the stable equilibrium is `θ = −δ`.
    pub delta_rad: f64,
    /// The equilibrium orientation is the stable one (`θ_c + δ = 0`, not π).
    pub stable: bool,
}

/// The pendulum model at the equilibrium `(p_s, θ_c)` of a planar robot.
pub fn pendulum_model(robot: &Robot, center: &Pose) -> Result<PendulumModel, EquilibriumError> {
    let springs = at_equilibrium(robot, center)?;
    let e = |v: &Vector3<f64>| Vector3::new(-v.y, v.x, 0.0);
    let (mut a, mut b) = (0.0, 0.0);
    for (j, c) in robot.cables.iter().enumerate() {
        let k = springs.stiffness_npm[j];
        a += k * c.attach_m.dot(&e(&c.base_m));
        b += k * c.attach_m.dot(&c.base_m);
    }
    let i = robot.inertia_kgm2[(2, 2)];
    let delta = a.atan2(b);
    let theta_c = planar_angle(center);
    let stable = (theta_c + delta).cos() > 0.0;
    Ok(PendulumModel {
        springs,
        a_nm: a,
        b_nm: b,
        omega_1_rps: ((a * a + b * b).sqrt() / i).sqrt(),
        delta_rad: delta,
        stable,
    })
}

/// The rotation angle θ of a planar pose (about `z`).
pub fn planar_angle(pose: &Pose) -> f64 {
    let q = pose.orientation;
    2.0 * q.k.atan2(q.w)
}

impl PendulumModel {
    /// Rotation frequency `ω_r = ω₁ π / (2 K(sin²(Θ₀/2)))` (Eq. 3.27).
    pub fn rotation_frequency(&self, amplitude_rad: f64) -> f64 {
        let m = (0.5 * amplitude_rad).sin().powi(2);
        self.omega_1_rps * PI / (2.0 * complete_k(m))
    }

    /// `J = ω_r²/ω_n²` for the amplitude `Θ₀` (Eqs. 3.37–3.38).
    pub fn frequency_ratio(&self, amplitude_rad: f64, omega_n_rps: f64) -> f64 {
        (self.rotation_frequency(amplitude_rad) / omega_n_rps).powi(2)
    }

    /// The amplitude `Θ₀ ∈ (0, π/2]` with `ω_r² = J ω_n²` (Eq. 3.38 solved
    /// for θ₀), or the open range of `J` that has a solution.
    pub fn amplitude_for_ratio(&self, ratio: f64, omega_n_rps: f64) -> Result<f64, (f64, f64)> {
        let range = (
            self.frequency_ratio(FRAC_PI_2, omega_n_rps),
            (self.omega_1_rps / omega_n_rps).powi(2),
        );
        if !(ratio > 0.0) {
            return Err(range);
        }
        // K(m) = π ω₁ / (2 ω_r), m = sin²(Θ₀/2) ≤ 1/2 for Θ₀ ≤ π/2.
        let k = PI * self.omega_1_rps / (2.0 * ratio.sqrt() * omega_n_rps);
        match parameter_for_k(k, 0.5) {
            Some(m) if m > 0.0 => Ok(2.0 * m.sqrt().asin()),
            _ => Err(range),
        }
    }
}

/// Where the pendulum starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PendulumStart {
    /// `Θ(0) = 0`, `Θ̇(0) > 0` (Eq. 3.25).
    Zero,
    /// `Θ(0) = Θ₀`, `Θ̇(0) = 0` (Eq. 3.26).
    Amplitude,
}

/// A planar natural translation with a pendulum rotation about the
/// equilibrium orientation `θ_c`:
/// `θ = θ_c + 2 asin(k sn(ω₁ t + u₀, k²))`, `k = sin(Θ₀/2)`, `u₀ = 0` (3.25)
/// or `K(k²)` (3.26, since `sn(K − x) = sn(K + x)`), with
/// `θ̇ = 2kω₁ cn`, `θ̈ = −ω₁² sin Θ = −2ω₁² k sn dn`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarPendulum {
    /// The translation; its `orientation` is `θ_c`, its cycles the duration.
    pub translation: Periodic,
    pub theta_center_rad: f64,
    /// `Θ₀` [rad], `0 < Θ₀ ≤ π/2`.
    pub amplitude_rad: f64,
    pub omega_1_rps: f64,
    pub start: PendulumStart,
}

impl PlanarPendulum {
    /// Rotation period `4K/ω₁ = 2π/ω_r` [s].
    pub fn rotation_period_s(&self) -> Seconds {
        let m = (0.5 * self.amplitude_rad).sin().powi(2);
        4.0 * complete_k(m) / self.omega_1_rps
    }

    /// `(Θ, Θ̇, Θ̈)` at `t`.
    pub fn angle(&self, t_s: Seconds) -> (f64, f64, f64) {
        let k = (0.5 * self.amplitude_rad).sin();
        let m = k * k;
        let u0 = match self.start {
            PendulumStart::Zero => 0.0,
            PendulumStart::Amplitude => complete_k(m),
        };
        let w = self.omega_1_rps;
        let j = jacobi(w * t_s + u0, m);
        (
            2.0 * (k * j.sn).clamp(-1.0, 1.0).asin(),
            2.0 * k * w * j.cn,
            -2.0 * w * w * k * j.sn * j.dn,
        )
    }
}

impl Trajectory for PlanarPendulum {
    fn duration_s(&self) -> Seconds {
        self.translation.duration_s()
    }

    fn motion(&self, t_s: Seconds) -> Motion {
        let mut m = self.translation.motion(t_s);
        let (th, dth, ddth) = self.angle(t_s);
        m.pose.orientation = quat::planar(self.theta_center_rad + th);
        m.angular_velocity_rps = Vector3::new(0.0, 0.0, dth);
        m.angular_acceleration_rps2 = Vector3::new(0.0, 0.0, ddth);
        m
    }

    fn segments(&self) -> Vec<Segment> {
        Segment::whole("periodic", self.duration_s())
    }

    /// The translation's period `2π/ω`, the rotation's `4K/ω₁`, or their
    /// least common multiple when they are commensurate (`p·2π/ω = q·4K/ω₁`
    /// for integers up to [`COMMENSURATE_MAX`], to 1e-12); `None` otherwise.
    fn repeat_period_s(&self) -> Option<Seconds> {
        let t = &self.translation;
        let moves = t.cos_m != Vector3::zeros() || t.sin_m != Vector3::zeros();
        let translation = if moves { t.repeat_period_s() } else { None };
        let rotation = self.rotation_period_s();
        let rotation = (self.amplitude_rad != 0.0 && rotation.is_finite() && rotation > 0.0)
            .then_some(rotation);
        match (translation, rotation) {
            (Some(a), Some(b)) => (1..=COMMENSURATE_MAX).find_map(|p| {
                let pa = p as f64 * a;
                let q = (pa / b).round();
                (q >= 1.0 && (pa - q * b).abs() <= 1e-12 * pa).then_some(pa)
            }),
            (a, b) => a.or(b),
        }
    }
}

/// Largest multiple of the translation period searched for a common
/// period with the rotation ([`PlanarPendulum::repeat_period_s`]).
const COMMENSURATE_MAX: u32 = 16;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::inverse_dynamics;
    use approx::assert_relative_eq;
    use nalgebra::UnitQuaternion;

    fn thesis() -> (Robot, Pose) {
        (
            Robot::laval_planar(1.0),
            Pose {
                position_m: Vector3::new(1.5, 0.0, 0.0),
                orientation: UnitQuaternion::identity(),
            },
        )
    }

    /// The motion repeats with the translation's period, the rotation's,
    /// or their common multiple, and `repeat_period_s` finds it.
    #[test]
    fn repeat_period_is_common_to_translation_and_rotation() {
        let translation = |amplitude_m: f64, omega_rps: f64| Periodic {
            center_m: Vector3::new(1.5, 0.0, 0.0),
            cos_m: Vector3::zeros(),
            sin_m: Vector3::new(amplitude_m, 0.0, 0.0),
            omega_rps,
            cycles: 4.0,
            orientation: UnitQuaternion::identity(),
        };
        let pendulum = |amplitude_m: f64, omega_t: f64, amplitude_rad: f64| {
            let mut p = PlanarPendulum {
                translation: translation(amplitude_m, omega_t),
                theta_center_rad: 0.0,
                amplitude_rad,
                omega_1_rps: 1.0,
                start: PendulumStart::Zero,
            };
            // ω₁ so that the rotation's period is exactly 2 s.
            p.omega_1_rps = 4.0 * complete_k((0.5 * amplitude_rad).sin().powi(2)) / 2.0;
            p
        };
        let tau = std::f64::consts::TAU;
        let check = |p: &PlanarPendulum, expected: Option<f64>| {
            let got = p.repeat_period_s();
            match (got, expected) {
                (Some(g), Some(e)) => {
                    assert_relative_eq!(g, e, max_relative = 1e-12);
                    for t in [0.0, 0.37, 1.9] {
                        let (a, b) = (p.motion(t), p.motion(t + g));
                        assert!((a.pose.position_m - b.pose.position_m).norm() < 1e-9);
                        assert!(a.pose.orientation.angle_to(&b.pose.orientation) < 1e-9);
                        assert!((a.angular_velocity_rps - b.angular_velocity_rps).norm() < 1e-9);
                    }
                }
                (g, e) => assert_eq!(g, e),
            }
        };
        // Rotation only (no translation), translation only (no rotation).
        check(&pendulum(0.0, 1.0, 1.0), Some(2.0));
        check(&pendulum(0.2, tau / 3.0, 0.0), Some(3.0));
        // 3 s and 2 s: common period 6 s; 2 s and 2 s: 2 s.
        check(&pendulum(0.2, tau / 3.0, 1.0), Some(6.0));
        check(&pendulum(0.2, tau / 2.0, 1.0), Some(2.0));
        // Incommensurate (√2 s and 2 s): no period.
        check(&pendulum(0.2, tau / 2f64.sqrt(), 1.0), None);
    }

    /// Sec. 3.4.2: x_s = 1.5 m → ω_n = 2.5573 rad/s, k₁ = k₂ = 2.616 N/m,
    /// k₃ = 1.308 N/m, and J = 1 ⇔ θ₀ = 1.1844 rad (Eq. 3.39).
    #[test]
    fn thesis_values_sec_3_4_2() {
        let (robot, center) = thesis();
        let p = pendulum_model(&robot, &center).unwrap();
        let s = p.springs;
        assert_relative_eq!(s.omega_n_rps, 2.5573, epsilon = 5e-5);
        assert_relative_eq!(s.stiffness_npm[0], 2.616, epsilon = 5e-4);
        assert_relative_eq!(s.stiffness_npm[1], 2.616, epsilon = 5e-4);
        assert_relative_eq!(s.stiffness_npm[2], 1.308, epsilon = 5e-4);
        assert!(s.is_linear() && p.stable);
        // Eq. 3.31: ω₁² = k₁ L L₁ / I.
        assert_relative_eq!(
            p.omega_1_rps.powi(2),
            s.stiffness_npm[0] * 0.25 / (1.0 / 12.0),
            max_relative = 1e-12
        );
        let theta0 = p.amplitude_for_ratio(1.0, s.omega_n_rps).unwrap();
        assert_relative_eq!(theta0, 1.1844, epsilon = 5e-5);
        assert_relative_eq!(
            p.frequency_ratio(theta0, s.omega_n_rps),
            1.0,
            epsilon = 1e-12
        );
        // Eq. 3.39 closed form: J = 3π² / ((2L/L₁ + L/L₂) K²).
        let k = complete_k((0.5 * theta0).sin().powi(2));
        assert_relative_eq!(3.0 * PI * PI / (10.0 * k * k), 1.0, epsilon = 1e-12);
        // J with no solution: above ω₁²/ω_n² or below the θ₀ = π/2 value.
        assert!(p.amplitude_for_ratio(1.3, s.omega_n_rps).is_err());
        assert!(p.amplitude_for_ratio(0.5, s.omega_n_rps).is_err());
    }

    /// The pendulum solves Θ̈ = −ω₁² sin Θ and the natural motion keeps
    /// every k_j = f_j/ρ_j constant (the equivalent springs are exact).
    #[test]
    fn natural_motion_keeps_stiffnesses_constant() {
        let (robot, center) = thesis();
        let p = pendulum_model(&robot, &center).unwrap();
        let w = p.springs.omega_n_rps;
        for start in [PendulumStart::Zero, PendulumStart::Amplitude] {
            let traj = PlanarPendulum {
                translation: Periodic {
                    center_m: center.position_m,
                    cos_m: Vector3::new(1.2, 0.0, 0.0),
                    sin_m: Vector3::new(0.0, 1.2, 0.0),
                    omega_rps: w,
                    cycles: 1.0,
                    orientation: center.orientation,
                },
                theta_center_rad: 0.0,
                amplitude_rad: 1.1844,
                omega_1_rps: p.omega_1_rps,
                start,
            };
            for i in 0..40 {
                let t = i as f64 * 0.061;
                let (th, dth, ddth) = traj.angle(t);
                assert_relative_eq!(ddth, -p.omega_1_rps.powi(2) * th.sin(), epsilon = 1e-10);
                let h = 1e-6;
                let fd = (traj.angle(t + h).0 - traj.angle(t - h).0) / (2.0 * h);
                assert_relative_eq!(dth, fd, epsilon = 1e-7);
                let (kin, ten) = inverse_dynamics(&robot, &traj.motion(t)).unwrap();
                let k = ten.stiffness_npm(&kin);
                for j in 0..3 {
                    assert_relative_eq!(k[j], p.springs.stiffness_npm[j], epsilon = 1e-9);
                }
            }
            let (th0, _, _) = traj.angle(0.0);
            match start {
                PendulumStart::Zero => assert_relative_eq!(th0, 0.0, epsilon = 1e-14),
                PendulumStart::Amplitude => assert_relative_eq!(th0, 1.1844, epsilon = 1e-12),
            }
        }
    }
}
