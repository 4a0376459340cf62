//! Exact polygon regions of the point mass (Sec. 5.5.1) against sampled
//! feasibility: points inside verify feasible, points just outside do not.
//! - attainable region of the next target (the Eq. 5.36–5.37 triangle on a
//!   horizontal plane at the natural frequency, and a general case with
//!   height changes and uneven anchors);
//! - the intersection region of an intermediate point (Eq. 5.28).

use cspr_core::feasibility::{VerifyOptions, verify};
use cspr_core::region::{Polygon, attainable_region, intermediate_region};
use cspr_core::trajectory::point_to_point::natural_frequency_rps;
use cspr_core::trajectory::{Leg, PointToPoint};
use cspr_core::{Pose, Robot};
use nalgebra::{Vector2, Vector3};

fn min_tension(robot: &Robot, legs: Vec<Leg>) -> f64 {
    let traj = PointToPoint::new(legs);
    let opts = VerifyOptions {
        sample_rate_hz: 400.0,
        min_tension_n: 0.0,
    };
    verify(robot, &traj, &opts, |_| {}).min_tension.value_n
}

/// Points on a grid, classified by the polygon (with a margin), must agree
/// with the verification of their legs.
fn check_against_sampling(
    robot: &Robot,
    poly: &Polygon,
    legs: impl Fn(Vector2<f64>) -> Vec<Leg>,
) -> (usize, usize) {
    assert!(!poly.is_empty());
    let (lo, hi) = poly.vertices.iter().fold(
        (
            Vector2::repeat(f64::INFINITY),
            Vector2::repeat(f64::NEG_INFINITY),
        ),
        |(a, b), v| (a.inf(v), b.sup(v)),
    );
    let (mut inside, mut outside) = (0, 0);
    let n = 7;
    for i in 0..n {
        for j in 0..n {
            let p = Vector2::new(
                lo.x - 0.1 + (hi.x - lo.x + 0.2) * i as f64 / (n - 1) as f64,
                lo.y - 0.1 + (hi.y - lo.y + 0.2) * j as f64 / (n - 1) as f64,
            );
            let margin = 2e-3;
            let is_in = poly.contains(&p, -margin);
            let is_out = !poly.contains(&p, margin);
            if !(is_in || is_out) {
                continue;
            }
            let f = min_tension(robot, legs(p));
            if is_in {
                inside += 1;
                assert!(f >= -1e-9, "{p:?} inside the region but min tension {f}");
            } else {
                outside += 1;
                assert!(f < 0.0, "{p:?} outside the region but min tension {f}");
            }
        }
    }
    assert!(
        inside > 5 && outside > 5,
        "{inside} inside, {outside} outside"
    );
    (inside, outside)
}

fn at(c: Vector2<f64>, z: f64) -> Pose {
    Pose::at(Vector3::new(c.x, c.y, z))
}

#[test]
fn triangle_of_eqs_5_36_5_37_matches_sampled_feasibility() {
    let robot = Robot::laval_3dof();
    let z = -1.2;
    let w = natural_frequency_rps(&robot, z).unwrap();
    // From c₁ (static workspace) to c₂, then the region of c₃.
    let (c1, c2) = (Vector2::new(0.05, 0.0), Vector2::new(-0.4, 0.25));
    let first = Leg::new(at(c1, z), at(c2, z), w, Vector3::zeros());
    let accel = first.end_accel_mps2();
    let window = Polygon::rectangle([-3.0, 3.0], [-3.0, 3.0]);
    let poly = attainable_region(&robot, &first.end, &accel, z, w, &window, 1000.0).unwrap();
    assert_eq!(poly.vertices.len(), 3);
    let r = robot.cables[0].base_m.norm();
    let centre = -c2 + c1 * (2.0 / 3.0);
    for v in &poly.vertices {
        assert!(((v - centre).norm() - 4.0 * r / 3.0).abs() < 1e-6);
    }
    check_against_sampling(&robot, &poly, |c| {
        vec![Leg::new(first.end, at(c, z), w, accel)]
    });
}

#[test]
fn general_attainable_region_matches_sampled_feasibility() {
    let mut robot = Robot::laval_3dof();
    robot.cables[1].base_m.z = 0.25;
    robot.cables[2].base_m.z = -0.15;
    let from = Pose::at(Vector3::new(0.3, -0.1, -1.0));
    let accel = Vector3::new(-2.0, 1.0, 0.0);
    let z_next = -1.3;
    let w = 2.7;
    let window = Polygon::rectangle([-3.0, 3.0], [-3.0, 3.0]);
    let poly = attainable_region(&robot, &from, &accel, z_next, w, &window, 1000.0).unwrap();
    check_against_sampling(&robot, &poly, |c| {
        vec![Leg::new(from, at(c, z_next), w, accel)]
    });
}

#[test]
fn intermediate_region_matches_sampled_feasibility() {
    let robot = Robot::laval_3dof();
    let from = Pose::at(Vector3::new(0.0, 0.0, -1.2));
    let to = Pose::at(Vector3::new(-0.6, 0.0, -1.2));
    let z_mid = -1.1;
    let (w_in, w_out) = (
        natural_frequency_rps(&robot, -1.15).unwrap(),
        natural_frequency_rps(&robot, -1.15).unwrap(),
    );
    let window = Polygon::rectangle([-3.0, 3.0], [-3.0, 3.0]);
    let poly = intermediate_region(
        &robot,
        &from,
        &Vector3::zeros(),
        z_mid,
        w_in,
        &to,
        w_out,
        true,
        &window,
        1000.0,
    )
    .unwrap();
    check_against_sampling(&robot, &poly, |c| {
        let first = Leg::new(from, at(c, z_mid), w_in, Vector3::zeros());
        let second = Leg::new(first.end, to, w_out, first.end_accel_mps2());
        vec![first, second]
    });
}
