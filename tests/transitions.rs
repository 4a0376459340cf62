//! Transitions (Ch. 7): blend derivatives, continuity at departure and
//! arrival, jerk of the quintic vs septic blend (7.16), the δ/T search
//! (minimality of T), stops to rest, and a forward-simulation cross-check.

use approx::assert_relative_eq;
use cspr_core::blend::Blend;
use cspr_core::dynamics::inverse_dynamics;
use cspr_core::feasibility::{VerifyOptions, verify};
use cspr_core::motion::{Motion, Pose};
use cspr_core::robot::{MAX_CABLES, Robot};
use cspr_core::sim::{BodyState, rk4_step};
use cspr_core::trajectory::periodic::ellipse;
use cspr_core::trajectory::{Periodic, Piece, Piecewise, Rest, Trajectory, Transition};
use cspr_core::transition_search::{SearchOptions, optimise, stop_to_rest};
use cspr_core::{equivalent_spring, quat};
use cspr_suite::TumblingMotion;
use nalgebra::{UnitQuaternion, Vector3};
use std::sync::Arc;

fn tumbling(center: Vector3<f64>, w: f64, q0: UnitQuaternion<f64>) -> TumblingMotion {
    TumblingMotion {
        center_m: center,
        amplitude_m: Vector3::new(0.1, 0.05, 0.02),
        omega_rps: w,
        q0,
        u1: Vector3::new(1.0, 0.0, 0.0),
        u2: Vector3::new(0.0, 0.6, 0.8),
        alpha_amp_rad: 0.4,
        beta_amp_rad: 0.3,
        duration_s: 10.0,
    }
}

/// Body-frame `ω = 2 Im(q* q̇)` by central differences.
fn fd_omega(tr: &dyn Trajectory, t: f64, h: f64) -> Vector3<f64> {
    let q = tr.motion(t).pose.orientation;
    let (qp, qm) = (
        tr.motion(t + h).pose.orientation,
        tr.motion(t - h).pose.orientation,
    );
    let qdot = (qp.into_inner() - qm.into_inner()) / (2.0 * h);
    (q.into_inner().conjugate() * qdot).imag() * 2.0
}

#[test]
fn orientation_blend_rates_match_finite_differences() {
    let a = tumbling(
        Vector3::new(0.0, 0.0, -1.2),
        2.0,
        quat::from_tilt_torsion(0.2, 0.3, 0.1),
    );
    let b = tumbling(
        Vector3::new(0.1, 0.0, -1.0),
        2.7,
        quat::from_tilt_torsion(1.2, 0.5, -0.4),
    );
    for blend in [Blend::Quintic, Blend::Septic] {
        let tr = Transition {
            source: Arc::new(a),
            goal: Arc::new(b),
            depart_s: 0.3,
            goal_start_s: 0.1,
            duration_s: 1.5,
            blend,
        };
        let h = 1e-5;
        for t in [0.05, 0.4, 0.75, 1.2, 1.45] {
            let m = tr.motion(t);
            assert_relative_eq!(m.angular_velocity_rps, fd_omega(&tr, t, h), epsilon = 1e-7);
            let dw = (tr.motion(t + h).angular_velocity_rps
                - tr.motion(t - h).angular_velocity_rps)
                / (2.0 * h);
            assert_relative_eq!(m.angular_acceleration_rps2, dw, epsilon = 1e-6);
            let v =
                (tr.motion(t + h).pose.position_m - tr.motion(t - h).pose.position_m) / (2.0 * h);
            let acc = (tr.motion(t + h).velocity_mps - tr.motion(t - h).velocity_mps) / (2.0 * h);
            assert_relative_eq!(m.velocity_mps, v, epsilon = 1e-8);
            assert_relative_eq!(m.acceleration_mps2, acc, epsilon = 1e-6);
        }
    }
}

fn assert_same_motion(a: &Motion, b: &Motion, eps: f64) {
    assert_relative_eq!(a.pose.position_m, b.pose.position_m, epsilon = eps);
    assert_relative_eq!(a.velocity_mps, b.velocity_mps, epsilon = eps);
    assert_relative_eq!(a.acceleration_mps2, b.acceleration_mps2, epsilon = eps);
    assert!(a.pose.orientation.angle_to(&b.pose.orientation) < eps);
    assert_relative_eq!(
        a.angular_velocity_rps,
        b.angular_velocity_rps,
        epsilon = eps
    );
    assert_relative_eq!(
        a.angular_acceleration_rps2,
        b.angular_acceleration_rps2,
        epsilon = eps
    );
}

#[test]
fn continuous_up_to_acceleration_at_departure_and_arrival() {
    let a: Arc<dyn Trajectory> = Arc::new(tumbling(
        Vector3::new(0.0, 0.0, -1.2),
        2.0,
        quat::from_tilt_torsion(0.2, 0.3, 0.1),
    ));
    let b: Arc<dyn Trajectory> = Arc::new(tumbling(
        Vector3::new(0.2, -0.1, -1.0),
        3.1,
        quat::from_tilt_torsion(-0.7, 0.6, 0.9),
    ));
    for blend in [Blend::Quintic, Blend::Septic] {
        let tr = Transition {
            source: a.clone(),
            goal: b.clone(),
            depart_s: 1.1,
            goal_start_s: 0.4,
            duration_s: 0.9,
            blend,
        };
        assert_same_motion(&tr.motion(0.0), &a.motion(1.1), 1e-12);
        assert_same_motion(&tr.motion(0.9), &b.motion(tr.arrive_s()), 1e-12);
    }
}

fn ellipse_3dof(center_z: f64, major: f64, minor: f64, angle: f64) -> Periodic {
    let robot = Robot::laval_3dof();
    let center = Vector3::new(0.0, 0.0, center_z);
    let w = equivalent_spring::at_equilibrium(&robot, &Pose::at(center))
        .unwrap()
        .omega_n_rps;
    let (c, s) = ellipse(major, minor, angle, 0.0);
    Periodic {
        center_m: center,
        cos_m: c,
        sin_m: s,
        omega_rps: w,
        cycles: 1.0,
        orientation: UnitQuaternion::identity(),
    }
}

/// Jerk (7.13): with the septic blend the jerk is continuous at both ends;
/// with the quintic it jumps by `U⃛ s = 60/T³ · (p_{i+1} − p_i)` (7.16).
#[test]
fn jerk_is_continuous_with_septic_and_jumps_with_quintic() {
    let src: Arc<dyn Trajectory> = Arc::new(ellipse_3dof(-1.2, 0.8, 0.4, 0.0));
    let goal: Arc<dyn Trajectory> = Arc::new(ellipse_3dof(-1.0, 0.6, 0.6, 1.0));
    let (delta, big_t) = (0.7, 1.3);
    for blend in [Blend::Quintic, Blend::Septic] {
        let tr = Transition {
            source: src.clone(),
            goal: goal.clone(),
            depart_s: delta,
            goal_start_s: 0.0,
            duration_s: big_t,
            blend,
        };
        let h = 1e-4;
        // Second-order one-sided jerk inside the transition at its ends.
        let jerk_in = |t: f64, dir: f64| {
            let a = |k: f64| tr.motion(t + dir * k * h).acceleration_mps2;
            (a(0.0) * -3.0 + a(1.0) * 4.0 - a(2.0)) / (2.0 * dir * h)
        };
        let jerk_of = |traj: &Arc<dyn Trajectory>, t: f64| {
            (traj.motion(t + h).acceleration_mps2 - traj.motion(t - h).acceleration_mps2)
                / (2.0 * h)
        };
        let s0 = goal.motion(0.0).pose.position_m - src.motion(delta).pose.position_m;
        let s1 = goal.motion(big_t).pose.position_m - src.motion(delta + big_t).pose.position_m;
        let jump0 = jerk_in(0.0, 1.0) - jerk_of(&src, delta);
        let jump1 = jerk_in(big_t, -1.0) - jerk_of(&goal, big_t);
        let k = blend.end_jerk() / big_t.powi(3);
        assert_relative_eq!(jump0, s0 * k, epsilon = 2e-3);
        assert_relative_eq!(jump1, s1 * k, epsilon = 2e-3);
        if blend == Blend::Quintic {
            assert!(jump0.norm() > 1.0, "quintic jerk jump {jump0}");
        }
    }
}

/// Sec. 7.4.2 shape: the optimised T at the chosen δ verifies, and a
/// slightly shorter one does not.
#[test]
fn optimised_duration_is_minimal() {
    let robot = Robot::laval_3dof();
    let src: Arc<dyn Trajectory> = Arc::new(ellipse_3dof(-1.2, 0.9, 0.5, 0.0));
    let goal: Arc<dyn Trajectory> = Arc::new(ellipse_3dof(-1.0, 0.7, 0.3, 1.2));
    let verify_opts = VerifyOptions {
        sample_rate_hz: 1000.0,
        min_tension_n: 0.05,
    };
    let p = ellipse_3dof(-1.2, 0.9, 0.5, 0.0).period_s();
    let mut opts = SearchOptions::for_period(verify_opts, p);
    opts.departure_phases = 90;
    let found = optimise(
        &robot,
        src.clone(),
        Some(p),
        0.0,
        goal.clone(),
        Some(ellipse_3dof(-1.0, 0.7, 0.3, 1.2).period_s()),
        Blend::Quintic,
        &opts,
    )
    .unwrap();
    assert!(found.verification.feasible);
    assert!(found.verification.min_tension.value_n >= 0.05);
    let t = found.transition.duration_s;
    let shorter = found.transition.with_duration(t * (1.0 - 1e-3));
    assert!(!verify(&robot, &shorter, &verify_opts, |_| {}).feasible);
    // The chosen δ is (near) the best of the curve.
    let curve_best = found
        .curve
        .iter()
        .filter_map(|c| c.min_duration.map(|d| d.duration_s))
        .fold(f64::INFINITY, f64::min);
    assert!(t <= curve_best * (1.0 + 1e-2), "{t} vs {curve_best}");
    assert_eq!(found.curve.len(), 90);
}

#[test]
fn stop_to_rest_from_beyond_the_static_workspace() {
    let robot = Robot::laval_3dof();
    let src = ellipse_3dof(-1.2, 0.9, 0.5, 0.0);
    let verify_opts = VerifyOptions {
        sample_rate_hz: 1000.0,
        min_tension_n: 0.01,
    };
    let opts = SearchOptions::for_period(verify_opts, src.period_s());
    // Start the stop at the far end of the major axis (outside the static workspace).
    let rest = Pose::at(src.center_m);
    let (tr, v) = stop_to_rest(&robot, Arc::new(src), 0.0, rest, Blend::Septic, &opts)
        .expect("a stop exists");
    assert!(v.feasible);
    assert!(v.fraction_outside_static > 0.0);
    let end = tr.motion(tr.duration_s);
    assert_same_motion(&end, &Motion::rest(rest), 1e-12);
}

/// Forward simulation of rest → ellipse under the planned tensions follows
/// the plan (the inverse dynamics of a transition are consistent).
#[test]
fn forward_simulation_follows_a_transition_from_rest() {
    let robot = Robot::laval_3dof();
    let goal = ellipse_3dof(-1.2, 0.8, 0.4, 0.3);
    let rest = Rest {
        pose: Pose::at(goal.center_m),
        duration_s: 0.0,
    };
    let tr = Transition {
        source: Arc::new(rest),
        goal: Arc::new(goal),
        depart_s: 0.0,
        goal_start_s: 0.0,
        duration_s: 2.5,
        blend: Blend::Septic,
    };
    let seq = Piecewise::new(vec![
        Piece {
            kind: "transition".into(),
            trajectory: Arc::new(tr.clone()),
            local_start_s: 0.0,
            duration_s: tr.duration_s,
        },
        Piece {
            kind: "periodic".into(),
            trajectory: Arc::new(goal),
            local_start_s: tr.arrive_s(),
            duration_s: goal.period_s(),
        },
    ])
    .unwrap();
    let (e_pos, _) = simulate(&robot, &seq, 1e-3);
    assert!(e_pos < 1e-6, "position error {e_pos}");
}

/// Largest position and orientation errors of the platform simulated
/// under the tensions planned for `traj` (RK4 with step `h`).
fn simulate(robot: &Robot, traj: &dyn Trajectory, h: f64) -> (f64, f64) {
    let tension_at = |t: f64| -> [f64; MAX_CABLES] {
        inverse_dynamics(robot, &traj.motion(t))
            .unwrap()
            .1
            .tension_n
    };
    let mut s = BodyState::from_motion(&traj.motion(0.0));
    let steps = (traj.duration_s() / h) as usize;
    let (mut e_pos, mut e_rot) = (0.0f64, 0.0f64);
    for i in 0..steps {
        s = rk4_step(robot, &s, i as f64 * h, h, &tension_at);
        let want = traj.motion((i + 1) as f64 * h).pose;
        e_pos = e_pos.max((s.position_m - want.position_m).norm());
        e_rot = e_rot.max(s.orientation.angle_to(&want.orientation));
    }
    (e_pos, e_rot)
}

/// A 6-DOF transition from the tilt family (rotating) to rest, orientation
/// blended with the same U: the simulated rigid body follows it.
#[test]
fn forward_simulation_follows_a_rigid_transition_with_rotation() {
    use cspr_core::trajectory::TiltPeriodic;
    use cspr_core::trajectory::tilt::{circle_amplitude, thesis_architecture};
    let robot = Robot::laval_6dof(0.0);
    let (_, r) = thesis_architecture(&robot).unwrap();
    let source = TiltPeriodic {
        translation: Periodic {
            center_m: Vector3::new(0.0, 0.0, -1.2),
            cos_m: Vector3::new(0.8, 0.0, 0.0),
            sin_m: Vector3::new(0.0, 0.8, 0.4),
            omega_rps: (9.81f64 / 1.2).sqrt(),
            cycles: 1.0,
            orientation: UnitQuaternion::identity(),
        },
        tilt_rad: 0.5,
        circle_m: circle_amplitude(&robot, 0.5, r),
    };
    let tr = Transition::to_rest(
        Arc::new(source),
        0.4,
        Pose::at(Vector3::new(0.0, 0.0, -1.2)),
        3.0,
        Blend::Septic,
    );
    // RK4 error scales as h⁴ here (9e-6, 6e-7, 4e-8 rad at 1, 0.5, 0.25 ms):
    // integration error, not a model mismatch.
    let (e_pos, e_rot) = simulate(&robot, &tr, 2.5e-4);
    assert!(
        e_pos < 1e-6 && e_rot < 1e-6,
        "errors {e_pos} m, {e_rot} rad"
    );
}

/// Beyond the thesis: optimising the arrival phase γ on the goal as well
/// never gives a longer transition than the thesis' γ = 0, and verifies.
#[test]
fn arrival_phase_search_is_no_worse_than_the_thesis() {
    let robot = Robot::laval_3dof();
    let src = ellipse_3dof(-1.2, 0.9, 0.5, 0.0);
    let goal = ellipse_3dof(-1.0, 0.7, 0.3, 1.2);
    let verify_opts = VerifyOptions {
        sample_rate_hz: 500.0,
        min_tension_n: 0.05,
    };
    let mut opts = SearchOptions::for_period(verify_opts, src.period_s());
    opts.departure_phases = 36;
    let run = |arrival: usize| {
        let mut o = opts;
        o.arrival_phases = arrival;
        optimise(
            &robot,
            Arc::new(src),
            Some(src.period_s()),
            0.0,
            Arc::new(goal),
            Some(goal.period_s()),
            Blend::Quintic,
            &o,
        )
        .unwrap()
    };
    let (thesis, both) = (run(1), run(12));
    assert_eq!(thesis.transition.goal_start_s, 0.0);
    assert!(both.verification.feasible);
    assert!(
        both.transition.duration_s <= thesis.transition.duration_s * (1.0 + 1e-3),
        "{} vs {}",
        both.transition.duration_s,
        thesis.transition.duration_s
    );
}

/// Issue 13: every transition search has a work budget; reached, it ends
/// with a clear error naming the fields that size the search, quickly
/// (here a budget far below the 90-phase sweep's need; the default budget
/// bounds a release search to seconds).
#[test]
fn a_search_beyond_its_work_budget_ends_with_a_clear_error() {
    use cspr_core::transition_search::SearchError;
    let robot = Robot::laval_3dof();
    let src: Arc<dyn Trajectory> = Arc::new(ellipse_3dof(-1.2, 0.9, 0.5, 0.0));
    let goal: Arc<dyn Trajectory> = Arc::new(ellipse_3dof(-1.0, 0.7, 0.3, 1.2));
    let verify_opts = VerifyOptions {
        sample_rate_hz: 1000.0,
        min_tension_n: 0.05,
    };
    let p = ellipse_3dof(-1.2, 0.9, 0.5, 0.0).period_s();
    let mut opts = SearchOptions::for_period(verify_opts, p);
    opts.departure_phases = 90;
    opts.max_evaluations = 20_000;
    let e = optimise(
        &robot,
        src,
        Some(p),
        0.0,
        goal.clone(),
        Some(ellipse_3dof(-1.0, 0.7, 0.3, 1.2).period_s()),
        Blend::Quintic,
        &opts,
    )
    .unwrap_err();
    let SearchError::Budget {
        max_evaluations,
        spent,
        phases,
    } = e
    else {
        panic!("expected the budget error, got {e}")
    };
    assert_eq!((max_evaluations, phases), (20_000, 90));
    // The last screen or verification (≤ 4 periods at 1 kHz) overshoots it.
    assert!((20_000..40_000).contains(&spent), "{spent}");
    let m = e.to_string();
    assert!(
        m.contains("departure_phases") && m.contains("max_duration_s"),
        "{m}"
    );
}
