//! Time-optimal path parameterisation (TOPP-RA, `cspr_core::topp`):
//! - a 1,000-point grid on a 6-DOF path (six waypoints of the 19-point
//!   tilt example, C² spline, tensions only; target < 10 ms);
//! - the same with winch speed and acceleration limits on every cable;
//! - the constraints alone (three inverse-dynamics solves per grid point).

use criterion::{Criterion, criterion_group, criterion_main};
use cspr_core::geometric_path::{Curve, GeometricPath};
use cspr_core::robot::MAX_CABLES;
use cspr_core::topp::{Limits, grid_constraints, parameterize};
use cspr_core::{Pose, Robot, quat};
use nalgebra::Vector3;
use std::hint::black_box;

fn six_dof_path() -> GeometricPath {
    let w = [
        ([0.0, 0.0, -1.5], [0.0, 0.0, 0.0]),
        ([0.0, 0.25, -1.45], [1.571, 0.3, 0.0]),
        ([-0.27, -0.27, -1.6], [-2.356, 0.25, 0.0]),
        ([0.3, 0.0, -1.5], [0.0, 0.3, 0.0]),
        ([-0.2, 0.2, -1.4], [2.356, 0.2, 0.0]),
        ([0.0, 0.0, -1.5], [0.0, 0.0, 0.0]),
    ];
    let poses: Vec<Pose> = w
        .iter()
        .map(|(p, t)| Pose {
            position_m: Vector3::from(*p),
            orientation: quat::from_tilt_torsion(t[0], t[1], t[2]),
        })
        .collect();
    GeometricPath::new(&poses, Curve::Spline, 0.1).unwrap()
}

fn topp(c: &mut Criterion) {
    let robot = Robot::laval_6dof(0.035);
    let path = six_dof_path();
    let tensions = Limits::tensions(0.05, f64::INFINITY);
    let mut winches = tensions;
    winches.max_speed_mps = [1.0; MAX_CABLES];
    winches.max_accel_mps2 = [10.0; MAX_CABLES];
    let mut g = c.benchmark_group("topp");
    g.bench_function("6dof_1000_points", |b| {
        b.iter(|| black_box(parameterize(&robot, &path, &tensions, 1000).map(|p| p.x[500])))
    });
    g.bench_function("6dof_1000_points_winch_limits", |b| {
        b.iter(|| black_box(parameterize(&robot, &path, &winches, 1000).map(|p| p.x[500])))
    });
    g.bench_function("6dof_1000_points_constraints_only", |b| {
        b.iter(|| black_box(grid_constraints(&robot, &path, &tensions, 1000).map(|c| c.1.len())))
    });
    g.finish();
}

criterion_group!(benches, topp);
criterion_main!(benches);
