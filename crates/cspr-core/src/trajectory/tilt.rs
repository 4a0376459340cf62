//! 6-DOF combined linear trajectories with rotation (Sec. 4.3.2, 4.4.3):
//! constant tilt `θ₀` about the horizontal axis `s = [cos φ, sin φ, 0]` with
//! azimuth `φ = ω_n t − π/2` and zero torsion (Eq. 4.33),
//! `ω = ω_n [−sin θ₀ sin φ, sin θ₀ cos φ, cos θ₀ − 1]` (body, Eq. 4.36),
//! `ω̇ = −ω_n² sin θ₀ s` (Eq. 4.37), and the translation
//! `p = p_s + c cos ω_n t + s sin ω_n t + c_p cos 2ω_n t + s_p sin 2ω_n t`
//! (Eqs. 4.40, 4.56) with `c_p = μ_p [√3, −1, 0]`, `s_p = μ_p [−1, −√3, 0]`,
//! `c_I = −I_zz (1 − cos θ₀) − I_xx cos θ₀` (4.39) and — corrected, see
//! below — `μ_p = −c_I / (3 m r)`.
//!
//! The stiffnesses then vary (Eq. 4.52, corrected sign)
//! `k = mω_n²/6 + (2/(3Rr)) c_I ω_n² [−cos(2φ+π/3), cos(2φ−π/3), cos 2φ,
//! cos(2φ+π/3), −cos(2φ−π/3), −cos 2φ]` and stay positive for any `θ₀`
//! when `r/R < 1/3` (4.54) — for the prototype architecture of Sec. 4.4.1
//! with `d = 0` (Eq. 4.43), `I_xx = I_yy`, no products of inertia.
//!
//! Thesis typos, found by the full inverse dynamics (the test
//! `inverse_dynamics_gives_eq_4_52` reproduces every `k_j` to 1e-6 and
//! `Σ k_j Q a_j = 0` only with these corrections):
//! - (4.12) drops a minus sign: with `p × Σ k_j Q a_j = 0`, (4.10) leaves
//!   `−Σ k_j b_j × Q a_j`. This flips the variable part of (4.47)–(4.53)
//!   and of `w` (4.55), hence the sign of `μ_p` in (4.56)–(4.57): the `2ω_n`
//!   circle turns the other way. (4.53)'s bound (4.54) is unaffected.
//! - After (4.58), `s = [μ, 0, μ_zs]ᵀ` should read `s = [0, μ, μ_zs]ᵀ`
//!   (as (4.58) itself says, `y = μ sin ω_n t`).
//! - Sec. 4.4.3 gives `|μ_p| = 0.0187 m`; Eq. 4.56 gives
//!   `|μ_p| = r (2 − cos θ₀)/12 = 0.0108 m` for `θ₀ = π/4`, `r = 0.1 m`.
//!   0.0187 m is `√3 |μ_p|`, the x-amplitude of `c_p`.
//!
//! Because `s` is the axis of `Q`, `Q (c_w s) = c_w s`: the thesis' mixing of
//! body and fixed frames in the moment balance (4.10, 4.38) is harmless for
//! this family.

use super::{Periodic, Segment, Trajectory};
use crate::motion::{Motion, Seconds};
use crate::quat;
use crate::robot::{PlatformKind, Robot};
use nalgebra::Vector3;
use std::f64::consts::{FRAC_PI_2, PI};

/// `c_I = −I_zz (1 − cos θ₀) − I_xx cos θ₀` (Eq. 4.39) [kg·m²].
pub fn inertia_coefficient(robot: &Robot, tilt_rad: f64) -> f64 {
    let i = &robot.inertia_kgm2;
    let c = tilt_rad.cos();
    -i[(2, 2)] * (1.0 - c) - i[(0, 0)] * c
}

/// `μ_p = −c_I / (3 m r)` (Eq. 4.56 with the sign of (4.12) corrected) [m]
/// for attachment radius `r`.
pub fn circle_amplitude(robot: &Robot, tilt_rad: f64, r_m: f64) -> f64 {
    -inertia_coefficient(robot, tilt_rad) / (3.0 * robot.mass_kg * r_m)
}

/// `(R, r)` when `robot` has the architecture of Sec. 4.4.1 (Eqs. 4.41–4.42
/// with `d = 0`, Eq. 4.43) and the inertia the family needs (`I_xx = I_yy`,
/// no products of inertia); `None` otherwise.
pub fn thesis_architecture(robot: &Robot) -> Option<(f64, f64)> {
    if robot.kind != PlatformKind::Rigid || robot.cables.len() != 6 {
        return None;
    }
    let big_r = robot.cables[0].base_m.norm();
    let r = robot.cables[0].attach_m.norm();
    let tol = 1e-9 * (1.0 + big_r);
    for (j, c) in robot.cables.iter().enumerate() {
        let bb = j as f64 * PI / 3.0 + PI / 6.0;
        let ba = -2.0 * j as f64 * PI / 3.0 + FRAC_PI_2;
        let b = Vector3::new(big_r * bb.cos(), big_r * bb.sin(), 0.0);
        let a = Vector3::new(r * ba.cos(), r * ba.sin(), 0.0);
        if (c.base_m - b).norm() > tol || (c.attach_m - a).norm() > tol {
            return None;
        }
    }
    let i = &robot.inertia_kgm2;
    let scale = i.norm();
    let off = i[(0, 1)].abs() + i[(0, 2)].abs() + i[(1, 2)].abs();
    if off > 1e-12 * scale || (i[(0, 0)] - i[(1, 1)]).abs() > 1e-12 * scale {
        return None;
    }
    // The gravity must be along −z for z_s = −g/ω_n² (Eq. 4.18).
    let g = robot.down();
    if (g - Vector3::new(0.0, 0.0, -1.0)).norm() > 1e-12 {
        return None;
    }
    Some((big_r, r))
}

/// The stiffnesses of Eq. 4.52 (sign corrected) at azimuth `φ` for the
/// thesis architecture.
pub fn stiffnesses(
    robot: &Robot,
    tilt_rad: f64,
    omega_n_rps: f64,
    big_r_m: f64,
    r_m: f64,
    phi: f64,
) -> [f64; 6] {
    let ci = inertia_coefficient(robot, tilt_rad);
    let base = robot.mass_kg * omega_n_rps.powi(2) / 6.0;
    let f = 2.0 / (3.0 * big_r_m * r_m) * ci * omega_n_rps.powi(2);
    let (p3, m3) = ((2.0 * phi + PI / 3.0).cos(), (2.0 * phi - PI / 3.0).cos());
    let c2 = (2.0 * phi).cos();
    [-p3, m3, c2, p3, -m3, -c2].map(|v| base + f * v)
}

/// Constant tilt with rotating azimuth plus the translation of Eq. 4.56.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiltPeriodic {
    /// `p_s + c cos ω_n t + s sin ω_n t` at ω_n (its orientation is unused).
    pub translation: Periodic,
    /// `θ₀` [rad].
    pub tilt_rad: f64,
    /// `μ_p` [m] of the `2ω_n` circle (Eq. 4.56).
    pub circle_m: f64,
}

impl Trajectory for TiltPeriodic {
    fn duration_s(&self) -> Seconds {
        self.translation.duration_s()
    }

    fn motion(&self, t_s: Seconds) -> Motion {
        let w = self.translation.omega_rps;
        let mut m = self.translation.motion(t_s);
        let s3 = 3f64.sqrt();
        let cp = Vector3::new(s3, -1.0, 0.0) * self.circle_m;
        let sp = Vector3::new(-1.0, -s3, 0.0) * self.circle_m;
        let (s2, c2) = (2.0 * w * t_s).sin_cos();
        let d = cp * c2 + sp * s2;
        m.pose.position_m += d;
        m.velocity_mps += (sp * c2 - cp * s2) * (2.0 * w);
        m.acceleration_mps2 -= d * (4.0 * w * w);
        let phi = w * t_s - FRAC_PI_2;
        let (sf, cf) = phi.sin_cos();
        let (s0, c0) = self.tilt_rad.sin_cos();
        m.pose.orientation = quat::from_tilt_torsion(phi, self.tilt_rad, 0.0);
        m.angular_velocity_rps = Vector3::new(-s0 * sf, s0 * cf, c0 - 1.0) * w;
        m.angular_acceleration_rps2 = Vector3::new(cf, sf, 0.0) * (-w * w * s0);
        m
    }

    fn segments(&self) -> Vec<Segment> {
        Segment::whole("periodic", self.duration_s())
    }

    /// The azimuth turns once and the `2ω_n` circle twice per `2π/ω_n` (Eq. 4.56).
    fn repeat_period_s(&self) -> Option<Seconds> {
        self.translation.repeat_period_s()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::inverse_dynamics;
    use approx::assert_relative_eq;
    use nalgebra::UnitQuaternion;

    /// Sec. 4.4.3: z_s = −1.2 m, μ = 1.2 m, θ₀ = π/4, μ_zs = 0.72 m on the
    /// prototype with d = 0.
    fn example() -> (Robot, TiltPeriodic) {
        let robot = Robot::laval_6dof(0.0);
        let w = (9.81f64 / 1.2).sqrt();
        let (_, r) = thesis_architecture(&robot).unwrap();
        let tilt = PI / 4.0;
        let traj = TiltPeriodic {
            translation: Periodic {
                center_m: Vector3::new(0.0, 0.0, -1.2),
                cos_m: Vector3::new(1.2, 0.0, 0.0),
                sin_m: Vector3::new(0.0, 1.2, 0.72),
                omega_rps: w,
                cycles: 1.0,
                orientation: UnitQuaternion::identity(),
            },
            tilt_rad: tilt,
            circle_m: circle_amplitude(&robot, tilt, r),
        };
        (robot, traj)
    }

    #[test]
    fn rates_match_finite_differences() {
        let (_, traj) = example();
        let h = 1e-6;
        for t in [0.1, 0.7, 1.3] {
            let m = traj.motion(t);
            let (qp, qm) = (
                traj.motion(t + h).pose.orientation,
                traj.motion(t - h).pose.orientation,
            );
            let qdot = (qp.into_inner() - qm.into_inner()) / (2.0 * h);
            let w = (m.pose.orientation.into_inner().conjugate() * qdot).imag() * 2.0;
            assert_relative_eq!(m.angular_velocity_rps, w, epsilon = 1e-7);
            let dw = (traj.motion(t + h).angular_velocity_rps
                - traj.motion(t - h).angular_velocity_rps)
                / (2.0 * h);
            assert_relative_eq!(m.angular_acceleration_rps2, dw, epsilon = 1e-6);
            let a = (traj.motion(t + h).velocity_mps - traj.motion(t - h).velocity_mps) / (2.0 * h);
            assert_relative_eq!(m.acceleration_mps2, a, epsilon = 1e-6);
        }
    }

    /// The full inverse dynamics reproduces the variable stiffnesses of
    /// Eq. 4.52 along the whole motion, so the closed form is exact here.
    #[test]
    fn inverse_dynamics_gives_eq_4_52() {
        let (robot, traj) = example();
        let (big_r, r) = thesis_architecture(&robot).unwrap();
        assert!(r / big_r < 1.0 / 3.0);
        let w = traj.translation.omega_rps;
        for i in 0..50 {
            let t = i as f64 * 0.043;
            let (kin, ten) = inverse_dynamics(&robot, &traj.motion(t)).unwrap();
            let k = ten.stiffness_npm(&kin);
            let phi = w * t - FRAC_PI_2;
            let expect = stiffnesses(&robot, traj.tilt_rad, w, big_r, r, phi);
            let mut coupling = Vector3::zeros();
            for j in 0..6 {
                assert_relative_eq!(k[j], expect[j], max_relative = 1e-6);
                assert!(k[j] > 0.0);
                coupling += kin.attach_world_m[j] * k[j];
            }
            // H = 0 (Eq. 4.43) holds along the motion.
            assert!(coupling.norm() < 1e-12, "{coupling}");
        }
    }

    #[test]
    fn mu_p_of_the_example() {
        let (_, traj) = example();
        // c_I = −m r² (2 − cos θ₀)/4 ⇒ μ_p = r (2 − cos θ₀)/12 = 0.010774 m;
        // the thesis' 0.0187 m is √3 μ_p (the x-amplitude of c_p).
        assert_relative_eq!(
            traj.circle_m,
            0.1 * (2.0 - (PI / 4.0).cos()) / 12.0,
            epsilon = 1e-12
        );
        assert_relative_eq!(traj.circle_m, 0.010774, epsilon = 1e-6);
        assert_relative_eq!(3f64.sqrt() * traj.circle_m, 0.0187, epsilon = 5e-5);
    }
}
