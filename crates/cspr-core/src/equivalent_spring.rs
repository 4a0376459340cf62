//! The passive equivalent system: each cable replaced by a spring of zero
//! free length and stiffness `k_j = f_j/ρ_j` (Secs. 2.3.1, 3.2.3, 4.2.3).
//!
//! At an equilibrium pose `(p_s, Q)` the stiffnesses come from the static
//! balance `Σ k_j ρ_j = m g` and the moment balance (Eqs. 2.7–2.9,
//! 4.24–4.26), solved for any anchor geometry — the shortcut
//! `ω_n = √(−g/z_s)` (2.15) is only the special case of anchors in `z = 0`.
//! With those constant stiffnesses the translation obeys
//! `m p̈_d + K p_d = 0` (2.10, 4.27) and `ω_n = √(K/m)` (2.13, 4.31),
//! provided the coupling term vanishes: `Σ k_j Q a_j = 0` (4.23, 3.28).
//!
//! Redundant robots (more cables than degrees of freedom, beyond the
//! thesis): the equilibrium stiffnesses are not unique. cspr takes those of
//! the continuous distribution ([`crate::tension_distribution`]) at the
//! pose. With all anchors in one plane `z = 0` every equilibrium
//! distribution has `K = −m g / z_s` (the vertical balance), so
//! `ω_n² = −g/z_s` whatever the choice; with anchors at different heights,
//! and in fully constrained frames (cables that pretension each other),
//! `K`, hence `ω_n`, depends on it. The thesis' argument (Eqs. 2.7–2.13,
//! 4.24–4.31) holds for the chosen distribution unchanged: constant springs
//! `k_j > 0` with `Σ k_j Q a_j = 0` reproduce the natural motion with
//! tensions `k_j ρ_j(t) > 0`, so a distribution with positive tensions
//! exists along it, and the continuous one (in its range wherever one
//! exists) is then never below a lower limit of 0 N; so
//! [`EquivalentSprings::is_linear`] is evaluated on the chosen `k_j`. The
//! guarantee says nothing about a positive lower limit or binding upper
//! limits (the verification does).

use crate::dynamics::{Singular, static_margin_n, static_tensions};
use crate::motion::Pose;
use crate::robot::{MAX_CABLES, Robot};
use nalgebra::Vector3;
use thiserror::Error;

/// Relative size of `|Σ k_j Q a_j|` (against `K · max|a_j|`) below which the
/// linearity condition (4.23) is taken to hold.
pub const COUPLING_TOLERANCE: f64 = 1e-9;

/// Equivalent springs at an equilibrium pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EquivalentSprings {
    pub n: usize,
    /// `k_j` [N/m] (Eq. 2.17 for the 3-DOF prototype).
    pub stiffness_npm: [f64; MAX_CABLES],
    /// Equilibrium tensions `f_j = k_j ρ_j` [N].
    pub tension_n: [f64; MAX_CABLES],
    /// `K = Σ k_j` [N/m] (Eq. 2.9, 4.26).
    pub total_npm: f64,
    /// Natural frequency `ω_n = √(K/m)` [rad/s] (Eq. 2.13, 4.31).
    pub omega_n_rps: f64,
    /// `w = Σ k_j b_j` [N] (Eq. 2.8, 4.15).
    pub w_n: Vector3<f64>,
    /// `|Σ k_j Q a_j| / (K max|a_j|)`: zero when the translation decouples
    /// from the rotation (4.23); always zero for a point mass.
    pub coupling: f64,
}

impl EquivalentSprings {
    /// Whether the linearity condition (2.10 / 4.22–4.23) holds, so that
    /// natural translations at `ω_n` keep every `k_j` constant.
    pub fn is_linear(&self) -> bool {
        self.coupling <= COUPLING_TOLERANCE
    }
}

/// Why no natural frequency exists at a pose.
#[derive(Debug, Clone, Copy, Error, PartialEq)]
pub enum EquilibriumError {
    #[error(transparent)]
    Singular(#[from] Singular),
    /// Holding the pose needs a non-positive tension: it is outside the static workspace.
    #[error(
        "equilibrium is outside the static workspace: cable {cable} would need {tension_n:.4} N"
    )]
    Slack { cable: usize, tension_n: f64 },
}

/// Equivalent springs holding the platform at rest at `pose`.
///
/// A redundant robot's distribution may hold a cable at its lower limit
/// (0 N by default) where distributions with every tension positive exist
/// (the max-margin margin `t* > 0`): the springs then come from the
/// distribution with the lower limit raised to `t*/2`, so every `k_j > 0`.
pub fn at_equilibrium(robot: &Robot, pose: &Pose) -> Result<EquivalentSprings, EquilibriumError> {
    let (kin, mut t) = static_tensions(robot, pose)?;
    if !(t.min().1 > 0.0)
        && t.n > robot.kind.dof()
        && let Some(margin) = static_margin_n(robot, &kin, pose)
        && margin > 0.0
    {
        let mut raised = robot.clone();
        raised.min_tension_n = robot.min_tension_n.max(0.5 * margin);
        t = static_tensions(&raised, pose)?.1;
    }
    let (j, fmin) = t.min();
    if !(fmin > 0.0) {
        return Err(EquilibriumError::Slack {
            cable: j + 1,
            tension_n: fmin,
        });
    }
    let k = t.stiffness_npm(&kin);
    let total: f64 = k[..t.n].iter().sum();
    let mut w = Vector3::zeros();
    let mut coupling = Vector3::zeros();
    let lever = robot
        .cables
        .iter()
        .map(|c| c.attach_m.norm())
        .fold(0.0, f64::max);
    for (j, cable) in robot.cables.iter().enumerate() {
        // A spring's fixed end: the anchor, or over a pulley the exit point
        // at this pose (which moves as the platform does: no guarantee then).
        let end = match cable.pulley {
            None => cable.base_m,
            Some(_) => pose.position_m + kin.attach_world_m[j] - kin.rho_m(j),
        };
        w += end * k[j];
        coupling += kin.attach_world_m[j] * k[j];
    }
    Ok(EquivalentSprings {
        n: t.n,
        stiffness_npm: k,
        tension_n: t.tension_n,
        total_npm: total,
        omega_n_rps: (total / robot.mass_kg).sqrt(),
        w_n: w,
        coupling: if lever > 0.0 {
            coupling.norm() / (total * lever)
        } else {
            0.0
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Sec. 2.3.3: ω_n = 2.8592 rad/s, k_j = 0.3515 N/m at z_s = −1.2 m.
    #[test]
    fn thesis_3dof_natural_frequency() {
        let s = at_equilibrium(
            &Robot::laval_3dof(),
            &Pose::at(Vector3::new(0.0, 0.0, -1.2)),
        )
        .unwrap();
        assert_relative_eq!(s.omega_n_rps, 2.8592, epsilon = 5e-5);
        for k in &s.stiffness_npm[..3] {
            assert_relative_eq!(*k, 0.3515, epsilon = 5e-5);
        }
        assert!(s.is_linear());
    }

    /// Eq. 2.17 off-centre: k_1 = mω²(2x_s + R)/(3R) and so on.
    #[test]
    fn eq_2_17_off_centre() {
        let robot = Robot::laval_3dof();
        let (xs, ys, zs) = (0.1, -0.05, -0.9);
        let s = at_equilibrium(&robot, &Pose::at(Vector3::new(xs, ys, zs))).unwrap();
        let r = 1.2 / 3f64.sqrt();
        let c = robot.mass_kg * s.omega_n_rps.powi(2) / (3.0 * r);
        assert_relative_eq!(s.omega_n_rps, (9.81 / 0.9f64).sqrt(), epsilon = 1e-12);
        assert_relative_eq!(s.stiffness_npm[0], c * (2.0 * xs + r), epsilon = 1e-12);
        assert_relative_eq!(
            s.stiffness_npm[1],
            c * (r - xs + 3f64.sqrt() * ys),
            epsilon = 1e-12
        );
        assert_relative_eq!(
            s.stiffness_npm[2],
            c * (r - xs - 3f64.sqrt() * ys),
            epsilon = 1e-12
        );
    }

    /// Sec. 4.4.2 with d = 0: k_j = mω_n²/6 and ω_n = √(−g/z_s).
    #[test]
    fn thesis_6dof_natural_translation() {
        let robot = Robot::laval_6dof(0.0);
        let s = at_equilibrium(&robot, &Pose::at(Vector3::new(0.0, 0.0, -1.5))).unwrap();
        assert_relative_eq!(s.omega_n_rps, 2.5573, epsilon = 5e-5);
        for k in &s.stiffness_npm[..6] {
            assert_relative_eq!(
                *k,
                robot.mass_kg * s.omega_n_rps.powi(2) / 6.0,
                epsilon = 1e-12
            );
        }
        assert!(s.is_linear());
        // With the centre of mass below the attachment plane (d ≠ 0), Σ k_j a_j ≠ 0:
        // the natural-translation guarantee does not apply (Sec. 4.3.1).
        let s = at_equilibrium(
            &Robot::laval_6dof(0.035),
            &Pose::at(Vector3::new(0.0, 0.0, -1.5)),
        )
        .unwrap();
        assert!(!s.is_linear());
    }

    /// Anchors at different heights: ω_n comes from the equilibrium, not from √(−g/z_s).
    #[test]
    fn uneven_anchors_use_general_equilibrium() {
        let mut robot = Robot::laval_3dof();
        robot.cables[0].base_m.z = 0.3;
        let p = Vector3::new(0.0, 0.0, -1.2);
        let s = at_equilibrium(&robot, &Pose::at(p)).unwrap();
        assert!((s.omega_n_rps - (9.81 / 1.2f64).sqrt()).abs() > 1e-3);
        // Equilibrium: w + m g = K p_s (Eq. 2.7).
        let lhs = s.w_n + robot.gravity_mps2 * robot.mass_kg;
        assert_relative_eq!(lhs, p * s.total_npm, epsilon = 1e-12);
    }

    /// Sec. 3.4.2 (planar, L₁ = L/4, L₂ = L/2, m = 1 kg, x_s = 1.5 m):
    /// ω_n = 2.5573 rad/s, k₁ = k₂ = 2.616 N/m, k₃ = 1.308 N/m, from the
    /// general equilibrium (Eq. 3.35 as printed lacks the factor m; with
    /// m = 1 kg the numbers agree).
    #[test]
    fn thesis_planar_stiffnesses() {
        let s = at_equilibrium(
            &Robot::laval_planar(1.0),
            &Pose::at(Vector3::new(1.5, 0.0, 0.0)),
        )
        .unwrap();
        assert_relative_eq!(s.omega_n_rps, 2.5573, epsilon = 5e-5);
        assert_relative_eq!(s.stiffness_npm[0], 2.616, epsilon = 5e-4);
        assert_relative_eq!(s.stiffness_npm[1], 2.616, epsilon = 5e-4);
        assert_relative_eq!(s.stiffness_npm[2], 1.308, epsilon = 5e-4);
        assert!(s.is_linear());
    }

    #[test]
    fn equilibrium_outside_static_workspace_names_cable() {
        let err = at_equilibrium(
            &Robot::laval_3dof(),
            &Pose::at(Vector3::new(-0.5, 0.0, -1.0)),
        )
        .unwrap_err();
        assert!(
            matches!(err, EquilibriumError::Slack { cable: 1, .. }),
            "{err:?}"
        );
    }
}
