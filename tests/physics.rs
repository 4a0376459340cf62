//! Physics cross-checks of the inverse dynamics, independent of its formulas:
//! - forward simulation: the platform driven by the planned tensions
//!   (applied along the simulated cables) follows the plan — point mass,
//!   spatial rigid body at constant orientation, and a tumbling rigid body;
//! - the natural trajectory's tensions are exactly `k_j ρ_j(t)` with the
//!   equilibrium stiffnesses (the linear-system claim of Sec. 2.3.2);
//! - property tests: inverse dynamics reproduces the wrench; static poses
//!   inside the workspace have positive tensions;
//! - a robot over pulleys follows its plan, its cable directions agree with
//!   CASPR's construction of the exit point, and its rates integrate to its
//!   wound lengths.

use approx::assert_relative_eq;
use cspr_core::dynamics::{cable_wrench, inverse_dynamics, static_tensions};
use cspr_core::equivalent_spring::at_equilibrium;
use cspr_core::kinematics::cable_kinematics;
use cspr_core::robot::MAX_CABLES;
use cspr_core::sim::{BodyState, rk4_step};
use cspr_core::trajectory::{Periodic, Trajectory, periodic};
use cspr_core::{Pose, Robot, quat};
use cspr_suite::{TumblingMotion, point_under_3dof, track, unit_quaternion};
use nalgebra::{UnitQuaternion, Vector3};
use proptest::prelude::*;

#[test]
fn point_mass_follows_elevated_ellipse() {
    let robot = Robot::laval_3dof();
    let center = Vector3::new(0.0, 0.0, -1.2);
    let omega = at_equilibrium(&robot, &Pose::at(center))
        .unwrap()
        .omega_n_rps;
    let traj = Periodic {
        center_m: center,
        cos_m: Vector3::new(0.9, 0.0, 0.0),
        sin_m: Vector3::new(0.0, 0.4, 0.6),
        omega_rps: omega,
        cycles: 1.0,
        orientation: UnitQuaternion::identity(),
    };
    let (e_pos, _) = track(&robot, &traj, traj.duration_s(), 1e-3);
    assert!(e_pos < 1e-6, "position error {e_pos}");
}

#[test]
fn rigid_body_follows_tilted_constant_orientation_ellipse() {
    let robot = Robot::laval_6dof(0.035);
    let (c, s) = periodic::ellipse(0.5, 0.3, 0.5, 0.2);
    let traj = Periodic {
        center_m: Vector3::new(0.05, -0.02, -1.5),
        cos_m: c,
        sin_m: s,
        omega_rps: 2.4,
        cycles: 1.0,
        orientation: quat::from_tilt_torsion(0.4, 0.2, 0.1),
    };
    let (e_pos, e_rot) = track(&robot, &traj, traj.duration_s(), 1e-3);
    assert!(
        e_pos < 1e-6 && e_rot < 1e-6,
        "errors {e_pos} m, {e_rot} rad"
    );
}

/// A planar body (Ch. 3 plane, x down) translating with a tilted constant
/// orientation: the in-plane force and the moment about z are balanced.
#[test]
fn planar_body_follows_translation_at_constant_tilt() {
    let robot = Robot::laval_planar(1.0);
    let traj = Periodic {
        center_m: Vector3::new(1.5, 0.1, 0.0),
        cos_m: Vector3::new(0.3, 0.0, 0.0),
        sin_m: Vector3::new(0.0, 1.2, 0.0),
        omega_rps: 2.3,
        cycles: 1.0,
        orientation: quat::planar(0.3),
    };
    let (e_pos, e_rot) = track(&robot, &traj, traj.duration_s(), 1e-3);
    assert!(
        e_pos < 1e-6 && e_rot < 1e-6,
        "errors {e_pos} m, {e_rot} rad"
    );
}

/// A rigid body with a non-diagonal inertia tumbling about two axes from a
/// non-identity orientation: exercises the fixed-frame moment balance
/// `Σ f_j e_j × Qa_j = Q(Iω̇ + ω × Iω)` and the gyroscopic term.
#[test]
fn rigid_body_follows_tumbling_motion() {
    let mut robot = Robot::laval_6dof(0.02);
    robot.inertia_kgm2 = nalgebra::Matrix3::new(
        0.003, 0.0004, -0.0002, 0.0004, 0.0025, 0.0001, -0.0002, 0.0001, 0.004,
    );
    let traj = TumblingMotion {
        center_m: Vector3::new(0.05, 0.0, -1.3),
        amplitude_m: Vector3::new(0.3, 0.2, 0.1),
        omega_rps: 2.0,
        q0: quat::from_tilt_torsion(0.7, 0.3, -0.2),
        u1: Vector3::new(1.0, 0.5, 0.2).normalize(),
        u2: Vector3::new(-0.3, 0.2, 1.0).normalize(),
        alpha_amp_rad: 0.5,
        beta_amp_rad: 0.4,
        duration_s: 3.0,
    };
    let (e_pos, e_rot) = track(&robot, &traj, traj.duration_s, 5e-4);
    assert!(
        e_pos < 1e-6 && e_rot < 1e-6,
        "errors {e_pos} m, {e_rot} rad"
    );
}

/// The thesis' body-frame right-hand side (4.3) without the leading `Q`
/// would not be followed: the simulation must catch a wrong moment frame.
#[test]
fn simulation_detects_a_wrong_moment_frame() {
    let robot = Robot::laval_6dof(0.02);
    let traj = TumblingMotion {
        center_m: Vector3::new(0.0, 0.0, -1.3),
        amplitude_m: Vector3::new(0.1, 0.1, 0.05),
        omega_rps: 2.0,
        q0: quat::from_tilt_torsion(0.7, 0.6, 0.0),
        u1: Vector3::x(),
        u2: Vector3::y(),
        alpha_amp_rad: 0.6,
        beta_amp_rad: 0.5,
        duration_s: 2.0,
    };
    // Tensions from a balance that puts the body-frame moment on the
    // fixed-frame side: solve with a motion whose angular terms are rotated
    // by Qᵀ, i.e. pretend Q(Iω̇ + ω×Iω) = Iω̇ + ω×Iω.
    let wrong = |t: f64| -> [f64; MAX_CABLES] {
        let mut m = traj.motion(t);
        let qt = m.pose.orientation.inverse();
        m.angular_acceleration_rps2 = qt * m.angular_acceleration_rps2;
        m.angular_velocity_rps = qt * m.angular_velocity_rps;
        inverse_dynamics(&robot, &m).unwrap().1.tension_n
    };
    let mut s = BodyState::from_motion(&traj.motion(0.0));
    let h = 1e-3;
    for i in 0..2000 {
        s = rk4_step(&robot, &s, i as f64 * h, h, &wrong);
    }
    let err = s.orientation.angle_to(&traj.motion(2.0).pose.orientation);
    assert!(
        err > 1e-3,
        "a wrong moment frame went unnoticed ({err} rad)"
    );
}

/// Along a natural trajectory the equivalent springs are constant:
/// `f_j(t) = k_j ρ_j(t)` (Sec. 2.3.2), here for anchors at different heights.
#[test]
fn natural_trajectory_tensions_are_constant_springs() {
    let mut robot = Robot::laval_3dof();
    robot.cables[0].base_m.z = 0.3;
    robot.cables[2].base_m.z = -0.2;
    let center = Vector3::new(0.05, 0.0, -1.4);
    let springs = at_equilibrium(&robot, &Pose::at(center)).unwrap();
    let (c, s) = periodic::circle(&Vector3::new(0.3, 0.0, 1.0), 1.1);
    let traj = Periodic {
        center_m: center,
        cos_m: c,
        sin_m: s,
        omega_rps: springs.omega_n_rps,
        cycles: 1.0,
        orientation: UnitQuaternion::identity(),
    };
    for i in 0..100 {
        let t = traj.duration_s() * i as f64 / 100.0;
        let (kin, ten) = inverse_dynamics(&robot, &traj.motion(t)).unwrap();
        for j in 0..3 {
            assert_relative_eq!(
                ten.tension_n[j],
                springs.stiffness_npm[j] * kin.length_m[j],
                epsilon = 1e-10
            );
        }
    }
}

proptest! {
    /// Inverse dynamics reproduces the wrench: the cable wrench of the
    /// solved tensions plus gravity equals the required rate of momentum.
    #[test]
    fn inverse_dynamics_reproduces_the_wrench(
        q in unit_quaternion(),
        p in (-0.3..0.3f64, -0.3..0.3f64, -1.8..-0.8f64),
        a in (-3.0..3.0f64, -3.0..3.0f64, -3.0..3.0f64),
        w in (-2.0..2.0f64, -2.0..2.0f64, -2.0..2.0f64),
        dw in (-5.0..5.0f64, -5.0..5.0f64, -5.0..5.0f64),
    ) {
        let robot = Robot::laval_6dof(0.035);
        let mut m = cspr_core::Motion::rest(Pose { position_m: Vector3::new(p.0, p.1, p.2), orientation: q });
        m.acceleration_mps2 = Vector3::new(a.0, a.1, a.2);
        m.angular_velocity_rps = Vector3::new(w.0, w.1, w.2);
        m.angular_acceleration_rps2 = Vector3::new(dw.0, dw.1, dw.2);
        let Ok((kin, ten)) = inverse_dynamics(&robot, &m) else { return Ok(()) };
        let (force, moment) = cable_wrench(&kin, &ten.tension_n);
        let i = robot.inertia_kgm2;
        let (wv, dwv) = (m.angular_velocity_rps, m.angular_acceleration_rps2);
        let want_force = (m.acceleration_mps2 - robot.gravity_mps2) * robot.mass_kg;
        let want_moment = q * (i * dwv + wv.cross(&(i * wv)));
        let scale = 1.0 + ten.tension_n[..6].iter().fold(0.0f64, |a, f| a.max(f.abs()));
        prop_assert!((force - want_force).norm() < 1e-9 * scale);
        prop_assert!((moment - want_moment).norm() < 1e-9 * scale);
    }

    /// Poses well inside the anchor triangle hold with positive tensions.
    #[test]
    fn static_poses_inside_have_positive_tensions(p in point_under_3dof()) {
        let robot = Robot::laval_3dof();
        let (_, t) = static_tensions(&robot, &Pose::at(p)).unwrap();
        prop_assert!(t.min().1 > 0.0);
    }
}

/// Ch. 3 circle with pendulum rotation (J = 1, θ₀ = 1.1844 rad) on
/// laval-planar: the planar body under the planned tensions follows it.
#[test]
fn planar_body_follows_pendulum_rotation() {
    use cspr_core::trajectory::PlanarPendulum;
    use cspr_core::trajectory::pendulum::{PendulumStart, pendulum_model};
    let robot = Robot::laval_planar(0.5);
    let center = Pose::at(Vector3::new(1.5, 0.0, 0.0));
    let model = pendulum_model(&robot, &center).unwrap();
    let w = model.springs.omega_n_rps;
    let theta0 = model.amplitude_for_ratio(1.0, w).unwrap();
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
        amplitude_rad: theta0,
        omega_1_rps: model.omega_1_rps,
        start: PendulumStart::Zero,
    };
    // The fast, large pendulum needs a finer RK4 step than the translations.
    let (e_pos, e_rot) = track(&robot, &traj, traj.duration_s(), 2.5e-4);
    assert!(
        e_pos < 1e-6 && e_rot < 1e-6,
        "errors {e_pos} m, {e_rot} rad"
    );
}

/// Sec. 4.4.3 combined linear trajectory with constant tilt π/4 on the
/// prototype (d = 0): the rigid body under the planned tensions follows it.
#[test]
fn rigid_body_follows_constant_tilt_family() {
    use cspr_core::trajectory::TiltPeriodic;
    use cspr_core::trajectory::tilt::{circle_amplitude, thesis_architecture};
    let robot = Robot::laval_6dof(0.0);
    let (_, r) = thesis_architecture(&robot).unwrap();
    let tilt = std::f64::consts::FRAC_PI_4;
    let traj = TiltPeriodic {
        translation: Periodic {
            center_m: Vector3::new(0.0, 0.0, -1.2),
            cos_m: Vector3::new(1.2, 0.0, 0.0),
            sin_m: Vector3::new(0.0, 1.2, 0.72),
            omega_rps: (9.81f64 / 1.2).sqrt(),
            cycles: 1.0,
            orientation: UnitQuaternion::identity(),
        },
        tilt_rad: tilt,
        circle_m: circle_amplitude(&robot, tilt, r),
    };
    let (e_pos, e_rot) = track(&robot, &traj, traj.duration_s(), 1e-3);
    assert!(
        e_pos < 1e-6 && e_rot < 1e-6,
        "errors {e_pos} m, {e_rot} rad"
    );
}

/// A point-to-point leg (Ch. 6) with a large rotation between two
/// non-identity orientations, carrying a horizontal acceleration in: the
/// body driven by the planned tensions follows the modified SLERP (this
/// catches frame errors in ω = 2Eᵀq̇ and in the moment balance).
#[test]
fn rigid_body_follows_point_to_point_leg_with_large_rotation() {
    use cspr_core::trajectory::Leg;
    let robot = Robot::laval_6dof(0.035);
    let start = Pose {
        position_m: Vector3::new(0.1, -0.05, -1.5),
        orientation: quat::from_tilt_torsion(0.3, 0.5, 0.2),
    };
    let end = Pose {
        position_m: Vector3::new(-0.25, 0.2, -1.35),
        orientation: quat::from_tilt_torsion(2.0, 0.6, -0.3),
    };
    let leg = Leg::new(start, end, 2.5, Vector3::new(0.8, -0.5, 0.0));
    assert!(leg.slerp().phi.norm() > 0.4, "rotation is large");
    let (e_pos, e_rot) = track(&robot, &leg, leg.duration_s(), 5e-4);
    assert!(
        e_pos < 1e-6 && e_rot < 1e-6,
        "errors {e_pos} m, {e_rot} rad"
    );
}

/// A robot over pulleys (the CoGiRo-sized example: robot file imported from
/// CASPR XML, 8 cables over swivelling pulleys) follows its planned
/// ellipse when forward-simulated under the planned tensions; the cable
/// directions the simulation pulls along agree with CASPR's construction of
/// the pulley exit point (`r_A = r_C + ρ²(r_B − r_C) − ρ√(1 − ρ²) n̂ × (r_B − r_C)`,
/// independent of cspr's formulas), and the wound lengths' rates integrate
/// to the lengths.
#[test]
fn pulley_robot_follows_its_plan() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/cogiro-pulleys-ellipse.json"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let spec = cspr_plan::validate_in(&v, std::path::Path::new(path).parent().unwrap()).unwrap();
    let robot = &spec.robot;
    assert!(robot.has_pulleys());
    let cspr_plan::spec::TrajectorySpec::Periodic(p) = &spec.trajectory else {
        panic!("periodic example")
    };
    let springs = at_equilibrium(robot, &p.center_pose()).unwrap();
    let traj = Periodic {
        center_m: p.center_m,
        cos_m: p.cos_m,
        sin_m: p.sin_m,
        omega_rps: springs.omega_n_rps,
        cycles: 1.0,
        orientation: p.orientation,
    };
    let (e_pos, e_rot) = track(robot, &traj, traj.duration_s(), 1e-3);
    assert!(
        e_pos < 1e-6 && e_rot < 1e-6,
        "errors {e_pos} m, {e_rot} rad"
    );
    // Directions against CASPR's construction, and ∫ L̇ dt = ΔL (trapezoids).
    let h = 1e-3;
    let steps = (traj.duration_s() / h).round() as usize;
    let k0 = cable_kinematics(robot, &traj.motion(0.0));
    let mut integral = [0.0; MAX_CABLES];
    let mut prev = k0;
    for i in 1..=steps {
        let m = traj.motion(i as f64 * h);
        let k = cable_kinematics(robot, &m);
        for (j, c) in robot.cables.iter().enumerate() {
            integral[j] += 0.5 * h * (prev.rate_mps[j] + k.rate_mps[j]);
            if i % 100 == 0 {
                let pulley = c.pulley.unwrap();
                let (r_f, v_f, r) = (c.base_m, pulley.axis, pulley.radius_m);
                let r_b = m.pose.position_m + m.pose.orientation * c.attach_m;
                let v_fb = r_b - r_f;
                let n_plane = v_f.cross(&v_fb);
                let n_unit = n_plane.normalize();
                let v_fc = n_plane.cross(&v_f);
                let r_c = r_f + v_fc.normalize() * r;
                let rho = r / (r_b - r_c).norm();
                let r_a = r_c + (r_b - r_c) * rho * rho
                    - n_unit.cross(&(r_b - r_c)) * (rho * (1.0 - rho * rho).sqrt());
                let e = (r_b - r_a).normalize();
                assert!(
                    (e - k.unit[j]).norm() < 1e-9,
                    "cable {}: {e} vs {}",
                    j + 1,
                    k.unit[j]
                );
            }
        }
        prev = k;
    }
    for j in 0..robot.cables.len() {
        let dl = prev.length_m[j] - k0.length_m[j];
        assert!(
            (integral[j] - dl).abs() < 1e-4,
            "cable {}: {} vs {dl}",
            j + 1,
            integral[j]
        );
    }
}

/// The multi-swing example (issue 11): the platform driven by the planned
/// tensions follows the verified chain of swings out to the far target and
/// back to rest — the swings are physically consistent, not an artefact of
/// the inverse dynamics.
#[test]
fn point_mass_follows_a_chain_of_swings() {
    use cspr_plan::point_to_point::{PointOrigin, plan_legs};
    use cspr_plan::spec::TrajectorySpec;
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/3dof-swing-reach.json"
    );
    let spec = cspr_plan::validate(
        &cspr_plan::parse_json(&std::fs::read_to_string(path).unwrap()).unwrap(),
    )
    .unwrap();
    let TrajectorySpec::PointToPoint(p) = &spec.trajectory else {
        panic!("a point-to-point example")
    };
    let planned = plan_legs(&spec.robot, p).unwrap();
    let swings = planned
        .points
        .iter()
        .filter(|pt| matches!(pt.origin, PointOrigin::Swing(_)))
        .count();
    assert!(swings >= 2, "{swings} swing points");
    let traj = planned.trajectory();
    let (e_pos, _) = track(&spec.robot, &traj, traj.duration_s(), 1e-3);
    assert!(e_pos < 1e-5, "position error {e_pos} m");
}
