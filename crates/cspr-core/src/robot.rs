//! Robot models: platform kind, cable geometry, mass, inertia, gravity and
//! tension limits (thesis Sec. 1.5), with the thesis prototypes as presets.
//!
//! Every platform lives in a 3-D frame so one set of kinematics and
//! dynamics serves all three kinds:
//! - [`PlatformKind::PointMass`]: 3 translational DOF, `z` up, gravity `−z` (Ch. 2, 5).
//! - [`PlatformKind::Planar`]: the thesis' Ch. 3 plane, `x` vertical pointing
//!   down and `y` horizontal, so gravity is `+x`; the orientation is a
//!   rotation θ about `z`. Positions have `z = 0`.
//! - [`PlatformKind::Rigid`]: 6 DOF, `z` up, gravity `−z` (Ch. 4, 6).

use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;
use thiserror::Error;

/// Standard gravity used by the thesis (ω_n = √(9.81/1.2) = 2.8592 rad/s, Sec. 2.3.3).
pub const THESIS_GRAVITY_MPS2: f64 = 9.81;

/// Largest cable count of any robot: up to six redundant cables for a
/// 6-DOF platform (8-cable designs such as IPAnema and CoGiRo, SEGESTA's
/// 10, 12-cable frames), nine for a 3-DOF one (sizes the per-cable arrays
/// everywhere, including the real-time frames, `docs/protocol.md`).
pub const MAX_CABLES: usize = 12;

/// The kind of moving platform, which fixes its degrees of freedom and cable count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlatformKind {
    /// Point mass with 3 translational DOF (Ch. 2).
    PointMass,
    /// Planar rigid body (x, y, θ) in the Ch. 3 convention.
    Planar,
    /// Spatial rigid body with 6 DOF (Ch. 4).
    Rigid,
}

impl PlatformKind {
    /// Degrees of freedom: the number of cables of a fully actuated robot
    /// of this kind and the least any robot of the kind needs; more cables
    /// (up to [`MAX_CABLES`]) make it redundantly actuated.
    pub fn dof(self) -> usize {
        match self {
            PlatformKind::PointMass | PlatformKind::Planar => 3,
            PlatformKind::Rigid => 6,
        }
    }

    /// Name used in specs and reports.
    pub fn name(self) -> &'static str {
        match self {
            PlatformKind::PointMass => "point_mass",
            PlatformKind::Planar => "planar",
            PlatformKind::Rigid => "rigid",
        }
    }
}

/// One cable: base anchor `b_j` in the fixed frame and platform attachment
/// `a_j` in the moving frame (from the centre of mass), optionally fed over
/// a swivelling pulley at the base.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cable {
    /// Base anchor `b_j`, fixed frame [m]: the cable's exit point of the
    /// spool, or with a [`Pulley`] the point `D_j` where the cable enters
    /// the pulley (on the swivel axis).
    pub base_m: Vector3<f64>,
    /// Attachment point `a_j` on the platform, moving frame [m].
    pub attach_m: Vector3<f64>,
    /// The swivelling pulley the cable runs over, if any
    /// ([`crate::pulley`]; `None`: the cable leaves from `b_j` itself).
    pub pulley: Option<Pulley>,
}

impl Cable {
    /// A cable leaving from the point `base_m` (no pulley).
    pub fn new(base_m: Vector3<f64>, attach_m: Vector3<f64>) -> Cable {
        Cable {
            base_m,
            attach_m,
            pulley: None,
        }
    }
}

/// A swivelling base pulley (CASPR's `base_rotating_pulley`, WireX's pulley
/// model): the cable comes from the winch along the swivel axis `u`, enters
/// the pulley at the cable's `base_m` and wraps around a pulley of radius
/// `r` that turns about `u` to face the platform (equations in
/// [`crate::pulley`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pulley {
    /// Unit swivel axis `u`, the direction the cable travels as it enters
    /// the pulley (fixed frame; `[0, 0, 1]` for a pulley on top of a post
    /// fed from below).
    pub axis: Vector3<f64>,
    /// Pulley radius `r` [m] (to the cable's centre line).
    pub radius_m: f64,
}

/// A cable-suspended parallel robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    pub kind: PlatformKind,
    pub mass_kg: f64,
    /// Inertia tensor about the centre of mass in the moving frame [kg m²].
    /// Only `I_zz` is used by planar platforms; ignored for point masses.
    pub inertia_kgm2: Matrix3<f64>,
    pub cables: Vec<Cable>,
    /// Gravity vector in the fixed frame [m/s²].
    pub gravity_mps2: Vector3<f64>,
    /// Largest admissible cable tension [N] (`f64::INFINITY` if unlimited).
    pub max_tension_n: f64,
    /// Each cable's own upper limit [N] (its winch's rating; `∞` where only
    /// [`Robot::max_tension_n`] applies): see [`Robot::tension_limit_n`].
    pub cable_max_tension_n: [f64; MAX_CABLES],
    /// Lower end of every cable's tension range [N] (the spec's
    /// `min_tension_n`; default 0): the tension distribution of redundant
    /// robots keeps every cable at or above it where it can.
    pub min_tension_n: f64,
}

/// Relative tolerance of every comparison against a tension limit: a
/// tension within `1e-9` of the limit's magnitude meets it (the
/// distribution's round-off, e.g. 720.000000000012 N against 720 N).
pub const LIMIT_TOLERANCE: f64 = 1e-9;

/// `value ≤ limit` within [`LIMIT_TOLERANCE`] of the limit (`∞`: always).
#[inline]
pub fn within_upper(value: f64, limit: f64) -> bool {
    value <= limit + LIMIT_TOLERANCE * limit.abs()
}

/// `value ≥ limit` within [`LIMIT_TOLERANCE`] of the limit.
#[inline]
pub fn within_lower(value: f64, limit: f64) -> bool {
    value >= limit - LIMIT_TOLERANCE * limit.abs()
}

/// Reasons a robot description is not usable.
#[derive(Debug, Error, PartialEq)]
pub enum RobotError {
    #[error("mass must be positive and finite, got {mass_kg} kg")]
    Mass { mass_kg: f64 },
    #[error("a {kind} platform needs {min} to {max} cables, got {got}")]
    CableCount {
        kind: &'static str,
        min: usize,
        max: usize,
        got: usize,
    },
    #[error("inertia tensor must be symmetric positive definite")]
    Inertia,
    /// Two cables with the same base anchor and the same attachment: one
    /// cable given twice (cables may share a base anchor, or an attachment,
    /// but not both).
    #[error(
        "cables {first} and {second} are the same cable (base anchor {anchor:?} and the same platform attachment)"
    )]
    DuplicateCable {
        first: usize,
        second: usize,
        anchor: [f64; 3],
    },
    #[error("planar cable {cable} must lie in the plane z = 0")]
    OffPlane { cable: usize },
    #[error("gravity must be finite and non-zero")]
    Gravity,
    #[error("max tension must be positive, got {max_tension_n} N")]
    MaxTension { max_tension_n: f64 },
    #[error(
        "the pulley of cable {cable} needs a finite positive radius and a non-zero swivel axis \
         (planar robots: in the plane z = 0)"
    )]
    Pulley { cable: usize },
}

impl Robot {
    /// Build and check a robot. Cables are numbered from 1 in errors, as in the thesis.
    pub fn new(
        kind: PlatformKind,
        mass_kg: f64,
        inertia_kgm2: Matrix3<f64>,
        cables: Vec<Cable>,
        gravity_mps2: Vector3<f64>,
        max_tension_n: f64,
    ) -> Result<Self, RobotError> {
        if !(mass_kg.is_finite() && mass_kg > 0.0) {
            return Err(RobotError::Mass { mass_kg });
        }
        if !(kind.dof()..=MAX_CABLES).contains(&cables.len()) {
            return Err(RobotError::CableCount {
                kind: kind.name(),
                min: kind.dof(),
                max: MAX_CABLES,
                got: cables.len(),
            });
        }
        let inertia_ok = match kind {
            PlatformKind::PointMass => true,
            PlatformKind::Planar => inertia_kgm2[(2, 2)] > 0.0 && inertia_kgm2[(2, 2)].is_finite(),
            PlatformKind::Rigid => {
                (inertia_kgm2 - inertia_kgm2.transpose()).norm() <= 1e-12 * inertia_kgm2.norm()
                    && inertia_kgm2.iter().all(|v| v.is_finite())
                    && inertia_kgm2.cholesky().is_some()
            }
        };
        if !inertia_ok {
            return Err(RobotError::Inertia);
        }
        for (i, a) in cables.iter().enumerate() {
            for (j, b) in cables.iter().enumerate().skip(i + 1) {
                if (a.base_m - b.base_m).norm() < 1e-9 && (a.attach_m - b.attach_m).norm() < 1e-9 {
                    return Err(RobotError::DuplicateCable {
                        first: i + 1,
                        second: j + 1,
                        anchor: [a.base_m.x, a.base_m.y, a.base_m.z],
                    });
                }
            }
            if kind == PlatformKind::Planar && (a.base_m.z != 0.0 || a.attach_m.z != 0.0) {
                return Err(RobotError::OffPlane { cable: i + 1 });
            }
        }
        let mut cables = cables;
        for (i, c) in cables.iter_mut().enumerate() {
            if let Some(p) = &mut c.pulley {
                let n = p.axis.norm();
                if !(p.radius_m.is_finite()
                    && p.radius_m > 0.0
                    && n.is_finite()
                    && n > 0.0
                    && (kind != PlatformKind::Planar || p.axis.z == 0.0))
                {
                    return Err(RobotError::Pulley { cable: i + 1 });
                }
                p.axis /= n;
            }
        }
        if !(gravity_mps2.iter().all(|g| g.is_finite()) && gravity_mps2.norm() > 0.0) {
            return Err(RobotError::Gravity);
        }
        if !(max_tension_n > 0.0) {
            return Err(RobotError::MaxTension { max_tension_n });
        }
        Ok(Robot {
            kind,
            mass_kg,
            inertia_kgm2,
            cables,
            gravity_mps2,
            max_tension_n,
            cable_max_tension_n: [f64::INFINITY; MAX_CABLES],
            min_tension_n: 0.0,
        })
    }

    /// Whether any cable runs over a pulley.
    pub fn has_pulleys(&self) -> bool {
        self.cables.iter().any(|c| c.pulley.is_some())
    }

    /// Upper tension limit of cable `j` (0-based): the smaller of the
    /// robot's [`Robot::max_tension_n`] and the cable's own limit.
    #[inline]
    pub fn tension_limit_n(&self, j: usize) -> f64 {
        self.max_tension_n.min(self.cable_max_tension_n[j])
    }

    /// Give each cable its winch's tension rating (`winches[j]` drives
    /// cable `j`), so the distribution keeps within it.
    pub fn set_winch_limits(&mut self, winches: &[crate::winch::WinchModel]) {
        for (j, w) in winches.iter().enumerate().take(self.cables.len()) {
            self.cable_max_tension_n[j] = w.max_tension_n;
        }
    }

    /// The reference tension of cable `j` the distribution stays closest
    /// to: the middle of its range `[min_tension_n, tension_limit_n(j)]`, or
    /// without an upper limit `min_tension_n` plus the platform's weight
    /// shared equally, `m‖g‖/n`.
    pub fn reference_tension_n(&self, j: usize) -> f64 {
        self.reference_with_share_n(j, self.weight_share_n())
    }

    /// Every cable's upper limit ([`Self::tension_limit_n`]) and reference
    /// tension ([`Self::reference_tension_n`]), the weight's share computed
    /// once; `∞` and 0 past the robot's cables.
    pub fn tension_ranges_n(&self) -> ([f64; MAX_CABLES], [f64; MAX_CABLES]) {
        let mut upper = [f64::INFINITY; MAX_CABLES];
        let mut reference = [0.0; MAX_CABLES];
        let share = self.weight_share_n();
        for j in 0..self.cables.len().min(MAX_CABLES) {
            upper[j] = self.tension_limit_n(j);
            reference[j] = self.reference_with_share_n(j, share);
        }
        (upper, reference)
    }

    /// The platform's weight shared equally among the cables, `m‖g‖/n`.
    fn weight_share_n(&self) -> f64 {
        self.mass_kg * self.gravity_mps2.norm() / self.cables.len() as f64
    }

    /// [`Self::reference_tension_n`] given [`Self::weight_share_n`].
    #[inline(always)]
    fn reference_with_share_n(&self, j: usize, share_n: f64) -> f64 {
        let upper = self.tension_limit_n(j);
        if upper.is_finite() {
            0.5 * (self.min_tension_n + upper)
        } else {
            self.min_tension_n + share_n
        }
    }

    /// Whether any cable has an upper tension limit.
    pub fn has_tension_limit(&self) -> bool {
        (0..self.cables.len()).any(|j| self.tension_limit_n(j).is_finite())
    }

    /// Unit vector of gravity ("down").
    pub fn down(&self) -> Vector3<f64> {
        self.gravity_mps2.normalize()
    }

    /// The default gravity for a platform kind: `−z` in space, `+x` in the Ch. 3 plane.
    pub fn default_gravity(kind: PlatformKind) -> Vector3<f64> {
        match kind {
            PlatformKind::Planar => Vector3::new(THESIS_GRAVITY_MPS2, 0.0, 0.0),
            _ => Vector3::new(0.0, 0.0, -THESIS_GRAVITY_MPS2),
        }
    }

    /// `laval-3dof`: the point-mass prototype of Sec. 2.3.3 (Table 2.1): base
    /// anchors on an equilateral triangle of side `a = 1.2 m` (circumradius
    /// `R = a/√3`) at `z = 0`, Eq. 2.16, and `m = 0.129 kg`.
    pub fn laval_3dof() -> Robot {
        let r = 1.2 / 3f64.sqrt();
        let cables = (0..3)
            .map(|j| {
                let th = 2.0 * PI * j as f64 / 3.0;
                Cable::new(
                    Vector3::new(r * th.cos(), r * th.sin(), 0.0),
                    Vector3::zeros(),
                )
            })
            .collect();
        Robot::new(
            PlatformKind::PointMass,
            0.129,
            Matrix3::zeros(),
            cables,
            Robot::default_gravity(PlatformKind::PointMass),
            f64::INFINITY,
        )
        .expect("preset is valid")
    }

    /// `laval-6dof`: the 6-DOF prototype of Sec. 4.4.1 (Eqs. 4.41–4.42, Table
    /// 4.1): spools on a circle `R = 0.68 m` at `β_bj = (j−1)π/3 + π/6`,
    /// cables attached in pairs to a triangle of circumradius `r = 0.1 m` at
    /// `β_aj = −2(j−1)π/3 + π/2`, centre of mass a distance `d` below the
    /// attachment plane (`a_j,z = d`), `m = 0.316 kg`, `I_xx = I_yy = mr²/4`,
    /// `I_zz = mr²/2`. The thesis' examples use `d = 0.035 m`.
    pub fn laval_6dof(d_m: f64) -> Robot {
        let (big_r, r, m) = (0.68, 0.1, 0.316);
        let cables = (0..6)
            .map(|j| {
                let bb = j as f64 * PI / 3.0 + PI / 6.0;
                let ba = -2.0 * j as f64 * PI / 3.0 + PI / 2.0;
                Cable::new(
                    Vector3::new(big_r * bb.cos(), big_r * bb.sin(), 0.0),
                    Vector3::new(r * ba.cos(), r * ba.sin(), d_m),
                )
            })
            .collect();
        let ixx = m * r * r / 4.0;
        Robot::new(
            PlatformKind::Rigid,
            m,
            Matrix3::from_diagonal(&Vector3::new(ixx, ixx, m * r * r / 2.0)),
            cables,
            Robot::default_gravity(PlatformKind::Rigid),
            f64::INFINITY,
        )
        .expect("preset is valid")
    }

    /// `laval-planar`: the planar architecture of Fig. 3.4 in the Ch. 3
    /// convention (x down, y horizontal, origin at `B₂`): base anchors
    /// `b₁ = [0, −L₁]`, `b₂ = [0, 0]`, `b₃ = [0, L₂]` (Eq. 3.1) with
    /// `L₁ = L/4`, `L₂ = L/2`; cables 1 and 2 at the ends of the platform,
    /// `a₁ = −a₂ = [0, −L]`, cable 3 at the centre of mass, `a₃ = 0`;
    /// `m = 1 kg`, `I = mL²/12`.
    ///
    /// The thesis gives no value of `L`; cspr uses `L = 1 m` by default. The
    /// attachment half-span is `L` (not `L/2`) because that is what the
    /// pendulum frequency `ω₁² = k₁ L L₁ / I` (Eq. 3.31) implies with `B` of
    /// Eq. 3.12; with `I = mL²/12` the thesis is then not a uniform rod of the
    /// attachment span (it would be `I = m(2L)²/12`) — a discrepancy we keep
    /// so that θ₀ = 1.1844 rad (Sec. 3.4.2) is reproduced.
    pub fn laval_planar(l_m: f64) -> Robot {
        let (l1, l2, m) = (l_m / 4.0, l_m / 2.0, 1.0);
        let cable =
            |b: f64, a: f64| Cable::new(Vector3::new(0.0, b, 0.0), Vector3::new(0.0, a, 0.0));
        Robot::new(
            PlatformKind::Planar,
            m,
            Matrix3::from_diagonal(&Vector3::new(0.0, 0.0, m * l_m * l_m / 12.0)),
            vec![cable(-l1, -l_m), cable(0.0, l_m), cable(l2, 0.0)],
            Robot::default_gravity(PlatformKind::Planar),
            f64::INFINITY,
        )
        .expect("preset is valid")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// The ranges of every cable at once are the per-cable methods' bit
    /// for bit, and the reference is the formula as first written, with
    /// and without upper limits.
    #[test]
    fn tension_ranges_are_the_per_cable_ones() {
        let mut robots = vec![Robot::laval_3dof(), Robot::laval_6dof(0.035)];
        let mut limited = Robot::laval_6dof(0.035);
        limited.max_tension_n = 120.0;
        limited.cable_max_tension_n[2] = 80.0;
        limited.min_tension_n = 3.0;
        robots.push(limited);
        for robot in &robots {
            let (upper, reference) = robot.tension_ranges_n();
            for j in 0..MAX_CABLES {
                if j < robot.cables.len() {
                    assert_eq!(upper[j].to_bits(), robot.tension_limit_n(j).to_bits());
                    assert_eq!(
                        reference[j].to_bits(),
                        robot.reference_tension_n(j).to_bits()
                    );
                    let limit = robot.tension_limit_n(j);
                    let first = if limit.is_finite() {
                        0.5 * (robot.min_tension_n + limit)
                    } else {
                        robot.min_tension_n
                            + robot.mass_kg * robot.gravity_mps2.norm() / robot.cables.len() as f64
                    };
                    assert_eq!(reference[j].to_bits(), first.to_bits());
                } else {
                    assert_eq!((upper[j], reference[j]), (f64::INFINITY, 0.0));
                }
            }
        }
    }

    #[test]
    fn table_2_1_anchors() {
        let r = Robot::laval_3dof();
        assert_relative_eq!(
            r.cables[0].base_m,
            Vector3::new(0.6928, 0.0, 0.0),
            epsilon = 1e-4
        );
        assert_relative_eq!(
            r.cables[1].base_m,
            Vector3::new(-0.3464, 0.6, 0.0),
            epsilon = 1e-4
        );
        assert_relative_eq!(
            r.cables[2].base_m,
            Vector3::new(-0.3464, -0.6, 0.0),
            epsilon = 1e-4
        );
    }

    #[test]
    fn table_4_1_attachments() {
        let r = Robot::laval_6dof(0.0);
        let expect_b = [
            [0.589, 0.34],
            [0.0, 0.68],
            [-0.589, 0.34],
            [-0.589, -0.34],
            [0.0, -0.68],
            [0.589, -0.34],
        ];
        let expect_a = [
            [0.0, 0.1],
            [0.087, -0.05],
            [-0.087, -0.05],
            [0.0, 0.1],
            [0.087, -0.05],
            [-0.087, -0.05],
        ];
        for j in 0..6 {
            assert_relative_eq!(r.cables[j].base_m.x, expect_b[j][0], epsilon = 1e-3);
            assert_relative_eq!(r.cables[j].base_m.y, expect_b[j][1], epsilon = 1e-3);
            assert_relative_eq!(r.cables[j].attach_m.x, expect_a[j][0], epsilon = 1e-3);
            assert_relative_eq!(r.cables[j].attach_m.y, expect_a[j][1], epsilon = 1e-3);
        }
    }

    #[test]
    fn bad_robots_are_rejected() {
        let good = Robot::laval_3dof();
        let new = |mass: f64, cables: Vec<Cable>| {
            Robot::new(
                PlatformKind::PointMass,
                mass,
                Matrix3::zeros(),
                cables,
                good.gravity_mps2,
                f64::INFINITY,
            )
        };
        assert_eq!(
            new(0.0, good.cables.clone()),
            Err(RobotError::Mass { mass_kg: 0.0 })
        );
        assert!(matches!(
            new(1.0, good.cables[..2].to_vec()),
            Err(RobotError::CableCount { .. })
        ));
        // A point mass's cables all attach at the centre: a shared base
        // anchor makes the same cable twice.
        let mut dup = good.cables.clone();
        dup[2].base_m = dup[0].base_m;
        assert!(matches!(
            new(1.0, dup),
            Err(RobotError::DuplicateCable {
                first: 1,
                second: 3,
                ..
            })
        ));
    }

    /// Cables may share a base anchor (NIST RoboCrane pairs them) when
    /// their attachments differ; the same base and attachment twice is refused.
    #[test]
    fn shared_anchor_with_different_attachments_is_accepted() {
        let mut cables = Robot::laval_6dof(0.0).cables;
        cables[1].base_m = cables[0].base_m;
        let rigid = |cables: Vec<Cable>| {
            Robot::new(
                PlatformKind::Rigid,
                1.0,
                Matrix3::identity(),
                cables,
                Robot::default_gravity(PlatformKind::Rigid),
                f64::INFINITY,
            )
        };
        assert!(rigid(cables.clone()).is_ok());
        cables[1].attach_m = cables[0].attach_m;
        let err = rigid(cables).unwrap_err();
        assert!(
            matches!(
                err,
                RobotError::DuplicateCable {
                    first: 1,
                    second: 2,
                    ..
                }
            ),
            "{err:?}"
        );
        assert!(err.to_string().contains("cables 1 and 2"), "{err}");
    }

    #[test]
    fn limits_compare_relative_to_the_limit() {
        assert!(within_upper(720.000000000012, 720.0));
        assert!(!within_upper(720.001, 720.0));
        assert!(within_upper(1e300, f64::INFINITY));
        assert!(within_lower(-0.0, 0.0));
        assert!(!within_lower(-1e-12, 0.0));
        assert!(within_lower(0.999_999_999_5, 1.0));
    }
}
