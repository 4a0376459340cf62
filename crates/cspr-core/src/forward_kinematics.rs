//! Forward kinematics: the pose at which the cables have given lengths,
//! the inverse of `ρ_j = |p + Q a_j − b_j|` (Eq. 4.1; 2.5 with `a_j = 0`).
//! Used to find where the robot is from the winches' reported positions.
//!
//! - Cables over pulleys ([`crate::pulley`]): the length is the wound
//!   length and `e_j` the free segment's direction, which is still the
//!   length's gradient, so the same Jacobian rows serve (Newton always).
//! - Point mass: trilateration of the three spheres `|p − b_j| = ρ_j`; of
//!   the two mirror solutions the one below the anchors (along gravity) is
//!   the suspended robot.
//! - Planar and spatial platforms, and robots with more cables than degrees
//!   of freedom: Gauss–Newton iteration on the length equations from a guess
//!   (e.g. the plan's start pose). The length Jacobian row of cable `j` is
//!   `[e_jᵀ, (Q a_j × e_j)ᵀ]` for a position step `δp` and a fixed-frame
//!   rotation step `δφ` (`Q ← exp(δφ) Q`), since
//!   `δρ_j = e_j · (δp + δφ × Q a_j)`. Planar platforms step in `x, y` and
//!   about `z` only, point masses in `p` only. With more cables than
//!   unknowns the step is the least-squares one (SVD), and reported lengths
//!   that no pose has exactly (quantisation, stretch) converge to the
//!   best-fitting pose, accepted while its residual is within
//!   [`CONSISTENCY_M`].

use crate::dynamics::balanced_rows;
use crate::kinematics::cable_kinematics;
use crate::motion::{Motion, Pose};
use crate::robot::{PlatformKind, Robot};
use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector3};
use thiserror::Error;

/// Why no pose was found.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FkError {
    #[error("expected {expected} cable lengths, got {got}")]
    Count { expected: usize, got: usize },
    #[error(
        "the cable lengths {lengths_m:?} m do not meet at one point (the spheres around the anchors do not \
         intersect; off by {gap_m:.4} m)"
    )]
    NoIntersection { lengths_m: Vec<f64>, gap_m: f64 },
    #[error("the anchors are collinear: trilateration has no unique solution")]
    Collinear,
    #[error("the length equations are singular at iteration {iteration}")]
    Singular { iteration: usize },
    #[error(
        "Newton iteration did not converge in {iterations} iterations (largest length residual {residual_m:.2e} m)"
    )]
    NotConverged { iterations: usize, residual_m: f64 },
    #[error(
        "the cable lengths disagree: the best-fitting pose still misses a length by {residual_m:.4} m \
         (more than {max_m} m); a cable may be slack or a drive wrongly referenced"
    )]
    Inconsistent { residual_m: f64, max_m: f64 },
}

/// Largest length residual accepted [m].
pub const TOLERANCE_M: f64 = 1e-9;
/// Largest residual of a least-squares pose (more cables than unknowns) [m].
pub const CONSISTENCY_M: f64 = 1e-3;
/// Step below which the iteration has converged (least-squares case) [m, rad].
const STEP_TOLERANCE: f64 = 1e-13;
const MAX_ITERATIONS: usize = 50;

/// The pose with cable lengths `lengths_m`; `guess` starts the Newton
/// iteration (it is ignored for a point mass on three cables).
pub fn forward_kinematics(robot: &Robot, lengths_m: &[f64], guess: &Pose) -> Result<Pose, FkError> {
    let n = robot.cables.len();
    if lengths_m.len() != n {
        return Err(FkError::Count {
            expected: n,
            got: lengths_m.len(),
        });
    }
    match robot.kind {
        // Trilateration needs spheres about fixed points; pulleys move them.
        PlatformKind::PointMass if n == 3 && !robot.has_pulleys() => trilaterate(robot, lengths_m),
        _ => newton(robot, lengths_m, guess),
    }
}

/// Largest `|ρ_j(pose) − lengths_j|` [m].
pub fn length_residual_m(robot: &Robot, lengths_m: &[f64], pose: &Pose) -> f64 {
    let kin = cable_kinematics(robot, &Motion::rest(*pose));
    (0..robot.cables.len())
        .map(|j| (kin.length_m[j] - lengths_m[j]).abs())
        .fold(0.0, f64::max)
}

fn trilaterate(robot: &Robot, r: &[f64]) -> Result<Pose, FkError> {
    let b: Vec<Vector3<f64>> = robot.cables.iter().map(|c| c.base_m).collect();
    // A frame at b₁: x towards b₂, y in the plane of the anchors.
    let d = (b[1] - b[0]).norm();
    let ex = (b[1] - b[0]) / d;
    let i = ex.dot(&(b[2] - b[0]));
    let ey_raw = b[2] - b[0] - i * ex;
    let j = ey_raw.norm();
    if j < 1e-9 * d {
        return Err(FkError::Collinear);
    }
    let ey = ey_raw / j;
    let ez = ex.cross(&ey);
    let x = (r[0] * r[0] - r[1] * r[1] + d * d) / (2.0 * d);
    let y = (r[0] * r[0] - r[2] * r[2] + i * i + j * j) / (2.0 * j) - i * x / j;
    let z2 = r[0] * r[0] - x * x - y * y;
    // Rounding of the reported lengths may push a pose in the anchors'
    // plane slightly negative.
    let tol = 1e-12 * r[0] * r[0];
    if z2 < -tol {
        return Err(FkError::NoIntersection {
            lengths_m: r.to_vec(),
            gap_m: r[0] - (x * x + y * y).sqrt(),
        });
    }
    let z = z2.max(0.0).sqrt();
    let down = robot.down();
    let sign = if ez.dot(&down) >= 0.0 { 1.0 } else { -1.0 };
    Ok(Pose::at(b[0] + x * ex + y * ey + sign * z * ez))
}

fn newton(robot: &Robot, lengths_m: &[f64], guess: &Pose) -> Result<Pose, FkError> {
    let n = robot.cables.len();
    let kind = robot.kind;
    // Unknowns: point mass p; planar (x, y, φ_z); rigid (p, φ).
    let unknowns = kind.dof();
    let mut pose = *guess;
    let mut residual = f64::INFINITY;
    for iteration in 0..MAX_ITERATIONS {
        let kin = cable_kinematics(robot, &Motion::rest(pose));
        let mut jac = DMatrix::zeros(n, unknowns);
        let mut rhs = DVector::zeros(n);
        residual = 0.0;
        for j in 0..n {
            let e = kin.unit[j];
            let m = kin.attach_world_m[j].cross(&e);
            let row = [e.x, e.y, e.z, m.x, m.y, m.z];
            for (k, &c) in balanced_rows(kind).iter().enumerate() {
                jac[(j, k)] = row[c];
            }
            rhs[j] = lengths_m[j] - kin.length_m[j];
            if !rhs[j].is_finite() {
                // A pose where a pulley's geometry does not exist.
                return Err(FkError::Singular { iteration });
            }
            residual = f64::max(residual, rhs[j].abs());
        }
        if residual <= TOLERANCE_M {
            return Ok(pose);
        }
        let svd = jac.svd(true, true);
        let rank_ok = svd.singular_values.min() > 1e-9 * svd.singular_values.max().max(1e-300);
        let step = match svd.solve(&rhs, 0.0) {
            Ok(step) if rank_ok && step.iter().all(|s| s.is_finite()) => step,
            _ => return Err(FkError::Singular { iteration }),
        };
        let (dp, dphi) = match kind {
            PlatformKind::PointMass => (Vector3::new(step[0], step[1], step[2]), Vector3::zeros()),
            PlatformKind::Planar => (
                Vector3::new(step[0], step[1], 0.0),
                Vector3::new(0.0, 0.0, step[2]),
            ),
            PlatformKind::Rigid => (
                Vector3::new(step[0], step[1], step[2]),
                Vector3::new(step[3], step[4], step[5]),
            ),
        };
        pose = Pose {
            position_m: pose.position_m + dp,
            orientation: UnitQuaternion::from_scaled_axis(dphi) * pose.orientation,
        };
        if n > unknowns && step.norm() < STEP_TOLERANCE {
            // The least-squares pose: as close as the lengths allow.
            let residual_m = length_residual_m(robot, lengths_m, &pose);
            return if residual_m <= CONSISTENCY_M {
                Ok(pose)
            } else {
                Err(FkError::Inconsistent {
                    residual_m,
                    max_m: CONSISTENCY_M,
                })
            };
        }
    }
    Err(FkError::NotConverged {
        iterations: MAX_ITERATIONS,
        residual_m: residual,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quat;
    use approx::assert_relative_eq;

    fn lengths(robot: &Robot, pose: &Pose) -> Vec<f64> {
        let kin = cable_kinematics(robot, &Motion::rest(*pose));
        kin.length_m[..robot.cables.len()].to_vec()
    }

    #[test]
    fn point_mass_trilateration_inverts_the_lengths_below_the_anchors() {
        let robot = Robot::laval_3dof();
        for p in [
            Vector3::new(0.0, 0.0, -1.2),
            Vector3::new(0.23, -0.11, -0.9),
            Vector3::new(-0.4, 0.3, -1.6),
        ] {
            let l = lengths(&robot, &Pose::at(p));
            // The guess plays no part for a point mass.
            let got =
                forward_kinematics(&robot, &l, &Pose::at(Vector3::new(5.0, 5.0, 5.0))).unwrap();
            assert!((got.position_m - p).norm() < 1e-12, "{got:?} vs {p}");
        }
        // The mirror image above the anchors has the same lengths.
        let up = lengths(&robot, &Pose::at(Vector3::new(0.1, 0.0, 0.8)));
        let got = forward_kinematics(&robot, &up, &Pose::at(Vector3::zeros())).unwrap();
        assert!((got.position_m - Vector3::new(0.1, 0.0, -0.8)).norm() < 1e-12);
    }

    #[test]
    fn lengths_that_do_not_meet_are_reported() {
        let robot = Robot::laval_3dof();
        let e = forward_kinematics(&robot, &[0.1, 0.1, 0.1], &Pose::at(Vector3::zeros()));
        assert!(matches!(e, Err(FkError::NoIntersection { .. })), "{e:?}");
        assert!(matches!(
            forward_kinematics(&robot, &[1.0, 1.0], &Pose::at(Vector3::zeros())),
            Err(FkError::Count {
                expected: 3,
                got: 2
            })
        ));
    }

    /// A point mass on four cables (anchors at different heights): the
    /// least-squares iteration finds the pose, also from lengths rounded to
    /// 1 µm that no pose has exactly; lengths that disagree are reported.
    #[test]
    fn point_mass_on_four_cables() {
        use crate::robot::{Cable, PlatformKind};
        let anchors = [
            [1.0, 1.0, 0.0],
            [-1.0, 1.0, 0.2],
            [-1.0, -1.0, 0.0],
            [1.0, -1.0, 0.1],
        ];
        let cables = anchors
            .iter()
            .map(|b| Cable::new(Vector3::from(*b), Vector3::zeros()))
            .collect();
        let robot = Robot::new(
            PlatformKind::PointMass,
            1.0,
            nalgebra::Matrix3::zeros(),
            cables,
            Vector3::new(0.0, 0.0, -9.81),
            100.0,
        )
        .unwrap();
        let truth = Pose::at(Vector3::new(0.2, -0.3, -1.1));
        let guess = Pose::at(Vector3::new(0.0, 0.0, -1.0));
        let exact = lengths(&robot, &truth);
        let got = forward_kinematics(&robot, &exact, &guess).unwrap();
        assert!((got.position_m - truth.position_m).norm() < 1e-9);
        let rounded: Vec<f64> = exact.iter().map(|l| (l * 1e6).round() / 1e6).collect();
        let got = forward_kinematics(&robot, &rounded, &guess).unwrap();
        assert!((got.position_m - truth.position_m).norm() < 2e-6);
        let mut off = exact.clone();
        off[3] += 0.05;
        let e = forward_kinematics(&robot, &off, &guess);
        assert!(matches!(e, Err(FkError::Inconsistent { .. })), "{e:?}");
    }

    /// Over pulleys the lengths are the wound lengths; Newton recovers the
    /// pose from them (CAROCA's pulley set, a tilted pose), and a point
    /// mass on three pulleys is not trilaterated from the entry points.
    #[test]
    fn pulleys_round_trip() {
        let robot = crate::kinematics::tests::caroca_pulleys();
        let truth = Pose {
            position_m: Vector3::new(0.4, -0.3, 1.3),
            orientation: crate::quat::axis_angle(&Vector3::new(0.2, 1.0, 0.3).normalize(), 0.15),
        };
        let l = lengths(&robot, &truth);
        let got = forward_kinematics(&robot, &l, &Pose::at(Vector3::new(0.0, 0.0, 1.0))).unwrap();
        assert_relative_eq!(got.position_m, truth.position_m, epsilon = 1e-9);
        assert!(got.orientation.angle_to(&truth.orientation) < 1e-9);
        let mut point = Robot::laval_3dof();
        for c in &mut point.cables {
            c.pulley = Some(crate::robot::Pulley {
                axis: Vector3::z(),
                radius_m: 0.03,
            });
        }
        let truth = Pose::at(Vector3::new(0.1, -0.05, -1.0));
        let l = lengths(&point, &truth);
        let got = forward_kinematics(&point, &l, &Pose::at(Vector3::new(0.0, 0.0, -1.2))).unwrap();
        assert_relative_eq!(got.position_m, truth.position_m, epsilon = 1e-9);
    }

    #[test]
    fn rigid_newton_recovers_position_and_orientation() {
        let robot = Robot::laval_6dof(0.035);
        let start = Pose::at(Vector3::new(0.0, 0.0, -1.0));
        let truth = Pose {
            position_m: Vector3::new(0.03, -0.02, -0.97),
            orientation: UnitQuaternion::from_euler_angles(0.04, -0.03, 0.05),
        };
        let got = forward_kinematics(&robot, &lengths(&robot, &truth), &start).unwrap();
        assert!((got.position_m - truth.position_m).norm() < 1e-9);
        assert!(got.orientation.angle_to(&truth.orientation) < 1e-9);
    }

    #[test]
    fn planar_newton_recovers_position_and_angle() {
        // x points down in the Ch. 3 plane.
        let robot = Robot::laval_planar(1.0);
        let start = Pose::at(Vector3::new(1.0, 0.1, 0.0));
        let truth = Pose {
            position_m: Vector3::new(1.04, 0.07, 0.0),
            orientation: quat::planar(0.05),
        };
        let got = forward_kinematics(&robot, &lengths(&robot, &truth), &start).unwrap();
        assert!(length_residual_m(&robot, &lengths(&robot, &truth), &got) < 1e-9);
        assert!((got.position_m - truth.position_m).norm() < 1e-9);
        assert!(got.orientation.angle_to(&truth.orientation) < 1e-9);
    }
}
