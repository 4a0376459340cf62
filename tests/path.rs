//! The `path` family against physics: a forward simulation of the platform
//! driven by the tensions planned along a time-optimal path follows the
//! timed path (point mass through a U-turn outside the static workspace;
//! 6-DOF platform turning while it moves).

use cspr_core::geometric_path::{Curve, GeometricPath};
use cspr_core::topp::{Limits, parameterize};
use cspr_core::trajectory::{TimedPath, Trajectory};
use cspr_core::{Pose, Robot, quat};
use cspr_suite::track;
use nalgebra::Vector3;

fn timed(robot: &Robot, poses: &[Pose], curve: Curve, min_tension_n: f64) -> TimedPath {
    let path = GeometricPath::new(poses, curve, 0.1).unwrap();
    let p = parameterize(
        robot,
        &path,
        &Limits::tensions(min_tension_n, f64::INFINITY),
        400,
    )
    .unwrap();
    TimedPath::new(path, p.s_m, p.x).unwrap()
}

#[test]
fn point_mass_follows_a_time_optimal_u_turn() {
    let robot = Robot::laval_3dof();
    let poses: Vec<Pose> = [[0.1, 0.3, -1.2], [-0.48, 0.0, -1.15], [0.1, -0.3, -1.2]]
        .iter()
        .map(|p| Pose::at(Vector3::from(*p)))
        .collect();
    let traj = timed(&robot, &poses, Curve::Spline, 0.0);
    // s̈ jumps at each of the 400 grid points, where fixed-step RK4 is only
    // first order: errors of a few 1e-5 m; wrong dynamics would be cm.
    let (e_pos, _) = track(&robot, &traj, traj.duration_s(), 1e-4);
    assert!(e_pos < 1e-4, "position error {e_pos} m");
}

#[test]
fn rigid_body_follows_a_time_optimal_turning_path() {
    let robot = Robot::laval_6dof(0.035);
    let poses: Vec<Pose> = [
        ([0.0, 0.0, -1.5], [0.0, 0.0, 0.0]),
        ([0.15, 0.1, -1.45], [1.0, 0.3, 0.1]),
        ([0.0, 0.2, -1.5], [2.0, 0.2, -0.1]),
    ]
    .iter()
    .map(|(p, t)| Pose {
        position_m: Vector3::from(*p),
        orientation: quat::from_tilt_torsion(t[0], t[1], t[2]),
    })
    .collect();
    let traj = timed(&robot, &poses, Curve::Blended { radius_m: 0.05 }, 0.02);
    let (e_pos, e_rot) = track(&robot, &traj, traj.duration_s(), 1e-4);
    assert!(
        e_pos < 1e-4 && e_rot < 1e-4,
        "errors {e_pos} m, {e_rot} rad"
    );
}
