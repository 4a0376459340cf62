//! Redundantly actuated robots (more cables than degrees of freedom; beyond
//! the thesis), through the public API:
//! - forward simulation: a 4-cable point mass, a 4-cable planar body and an
//!   8-cable rigid body driven by the continuous tensions follow the plan;
//! - inverse dynamics reproduces the wrench (property test, all three kinds);
//! - the distribution lies in its range wherever one exists: along the
//!   equivalent springs `k_j ρ_j(t)` of a natural motion, which are an exact
//!   distribution (the guarantee argument of Sec. 2.3.2 for redundant robots);
//! - continuity along every shipped redundant example (no step between
//!   samples larger than a small multiple of its neighbours');
//! - per-winch (per-cable) upper limits honoured, and reported when impossible;
//! - a fully constrained frame (anchors above and below, IPAnema-like) and a
//!   robot with paired anchors (RoboCrane-like) plan; the frame's platform
//!   follows its plan in forward simulation;
//! - equivalent springs: with anchors in one plane `Σ k_j = −m g / z_s`;
//! - verification: the minimum tension found by the adaptive scan agrees
//!   with dense brute-force sampling despite the distribution's kinks;
//! - static workspace: a pose outside any three anchors' triangle holds.

use cspr_core::dynamics::{cable_wrench, inverse_dynamics, is_statically_feasible};
use cspr_core::equivalent_spring::at_equilibrium;
use cspr_core::feasibility::{VerifyOptions, verify};
use cspr_core::robot::{Cable, MAX_CABLES, PlatformKind};
use cspr_core::trajectory::{Periodic, Trajectory, periodic};
use cspr_core::{Motion, Pose, Robot, quat};
use cspr_suite::{TumblingMotion, rigid8, skycam, track, unit_quaternion};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use proptest::prelude::*;

/// A planar body (Ch. 3 plane, `x` down) hanging from four anchors.
fn planar4() -> Robot {
    let cable = |b: f64, a: f64| Cable::new(Vector3::new(0.0, b, 0.0), Vector3::new(0.0, a, 0.0));
    Robot::new(
        PlatformKind::Planar,
        1.0,
        Matrix3::from_diagonal(&Vector3::new(0.0, 0.0, 0.02)),
        vec![
            cable(-1.0, -0.2),
            cable(-0.4, 0.2),
            cable(0.4, -0.2),
            cable(1.0, 0.2),
        ],
        Robot::default_gravity(PlatformKind::Planar),
        f64::INFINITY,
    )
    .unwrap()
}

/// The natural circle of the example: ω from the equivalent springs of the
/// equilibrium distribution at the centre.
fn natural_circle(robot: &Robot, radius_m: f64) -> Periodic {
    let center = Vector3::new(0.0, 0.0, -1.5);
    let springs = at_equilibrium(robot, &Pose::at(center)).unwrap();
    let (c, s) = periodic::circle(&Vector3::z(), radius_m);
    Periodic {
        center_m: center,
        cos_m: c,
        sin_m: s,
        omega_rps: springs.omega_n_rps,
        cycles: 1.0,
        orientation: UnitQuaternion::identity(),
    }
}

#[test]
fn four_cable_point_mass_follows_natural_circle() {
    let robot = skycam([0.0, 0.2, 0.0, -0.1]);
    let traj = natural_circle(&robot, 1.3);
    let (e_pos, _) = track(&robot, &traj, traj.duration_s(), 1e-3);
    assert!(e_pos < 1e-6, "position error {e_pos} m");
}

#[test]
fn four_cable_planar_body_follows_tilted_translation() {
    let robot = planar4();
    let traj = Periodic {
        center_m: Vector3::new(1.2, 0.1, 0.0),
        cos_m: Vector3::new(0.2, 0.0, 0.0),
        sin_m: Vector3::new(0.0, 0.6, 0.0),
        omega_rps: 2.0,
        cycles: 1.0,
        orientation: quat::planar(0.2),
    };
    let (e_pos, e_rot) = track(&robot, &traj, traj.duration_s(), 1e-3);
    assert!(
        e_pos < 1e-6 && e_rot < 1e-6,
        "errors {e_pos} m, {e_rot} rad"
    );
}

#[test]
fn eight_cable_rigid_body_follows_tumbling_motion() {
    let robot = rigid8();
    let traj = TumblingMotion {
        center_m: Vector3::new(0.05, 0.0, -1.2),
        amplitude_m: Vector3::new(0.2, 0.15, 0.1),
        omega_rps: 1.5,
        q0: quat::from_tilt_torsion(0.3, 0.2, -0.1),
        u1: Vector3::new(1.0, 0.5, 0.2).normalize(),
        u2: Vector3::new(-0.3, 0.2, 1.0).normalize(),
        alpha_amp_rad: 0.3,
        beta_amp_rad: 0.2,
        duration_s: 2.0,
    };
    let (e_pos, e_rot) = track(&robot, &traj, traj.duration_s, 5e-4);
    assert!(
        e_pos < 1e-6 && e_rot < 1e-6,
        "errors {e_pos} m, {e_rot} rad"
    );
}

/// The equivalent springs of the equilibrium distribution, kept constant,
/// give the exact tensions `k_j ρ_j(t)` of the natural motion (the linear
/// system of Sec. 2.3.2 holds for any equilibrium distribution of a point
/// mass), all positive: a distribution in the range exists at every
/// instant, so the continuous one lies in it (never below the lower limit).
#[test]
fn distribution_is_in_range_along_the_natural_springs_motion() {
    let robot = skycam([0.0, 0.2, 0.0, -0.1]);
    let traj = natural_circle(&robot, 1.3);
    let springs = at_equilibrium(&robot, &Pose::at(traj.center_m)).unwrap();
    assert!(springs.is_linear());
    for i in 0..200 {
        let m = traj.motion(traj.duration_s() * i as f64 / 200.0);
        let (kin, ten) = inverse_dynamics(&robot, &m).unwrap();
        let spring_f: Vec<f64> = (0..4)
            .map(|j| springs.stiffness_npm[j] * kin.length_m[j])
            .collect();
        let (force, _) = cable_wrench(&kin, &spring_f);
        let want = (m.acceleration_mps2 - robot.gravity_mps2) * robot.mass_kg;
        assert!((force - want).norm() < 1e-9, "springs miss the wrench");
        let spring_min = spring_f.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(spring_min > 0.0);
        assert!(
            ten.min().1 >= robot.min_tension_n,
            "{} < {}",
            ten.min().1,
            robot.min_tension_n
        );
    }
}

/// With the anchors in one plane `z = 0` every equilibrium distribution has
/// `Σ k_j = −m g / z_s` (Eq. 2.14), so `ω_n² = −g/z_s` as for three cables.
#[test]
fn anchors_in_one_plane_keep_the_thesis_frequency() {
    let robot = skycam([0.0; 4]);
    for p in [
        Vector3::new(0.0, 0.0, -1.5),
        Vector3::new(0.4, -0.3, -1.1),
        Vector3::new(-0.7, 0.6, -2.0),
    ] {
        let s = at_equilibrium(&robot, &Pose::at(p)).unwrap();
        assert!((s.omega_n_rps.powi(2) - 9.81 / -p.z).abs() < 1e-10);
        assert!((s.total_npm - robot.mass_kg * s.omega_n_rps.powi(2)).abs() < 1e-12);
    }
}

/// Min tension of the adaptive verification against brute force at 100 kHz
/// (the tensions have kinks where a cable reaches or leaves a limit).
#[test]
fn verification_minimum_matches_dense_sampling() {
    let robot = skycam([0.0, 0.2, 0.0, -0.1]);
    let traj = natural_circle(&robot, 1.3);
    let v = verify(
        &robot,
        &traj,
        &VerifyOptions {
            sample_rate_hz: 100.0,
            min_tension_n: 0.0,
        },
        |_| {},
    );
    let steps = (traj.duration_s() * 1e5) as usize;
    let dt = traj.duration_s() / steps as f64;
    let (mut lo, mut hi, mut step_max) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    let mut prev: Option<[f64; MAX_CABLES]> = None;
    for i in 0..=steps {
        let (_, ten) = inverse_dynamics(&robot, &traj.motion(dt * i as f64)).unwrap();
        lo = lo.min(ten.min().1);
        hi = hi.max(ten.max().1);
        if let Some(p) = prev {
            for j in 0..4 {
                step_max = step_max.max((ten.tension_n[j] - p[j]).abs());
            }
        }
        prev = Some(ten.tension_n);
    }
    assert!(v.feasible);
    // Never beyond what sampling finds, and within its error (an extremum at
    // a kink is missed by up to one step's change).
    assert!(
        v.min_tension.value_n <= lo + 1e-9,
        "{} > {lo}",
        v.min_tension.value_n
    );
    assert!(
        lo - v.min_tension.value_n <= step_max,
        "{} vs {lo}",
        v.min_tension.value_n
    );
    assert!(
        v.max_tension.value_n >= hi - 1e-9,
        "{} < {hi}",
        v.max_tension.value_n
    );
    assert!(
        v.max_tension.value_n - hi <= step_max,
        "{} vs {hi}",
        v.max_tension.value_n
    );
    assert!(step_max < 1e-4, "dense sampling too coarse: {step_max}");
}

/// The 8-cable example robot on a small ellipse through its symmetry plane
/// `y = 0`, where several cables share the smallest tension (a degenerate
/// LP vertex; pivoting on round-off there once gave wrong tensions between
/// samples): the verification agrees with dense sampling around it.
#[test]
fn eight_cable_symmetry_plane_is_verified_like_dense_sampling() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/8cable-rigid-ellipse.json"
    );
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["trajectory"]["ellipse"] =
        serde_json::json!({"major_m": 0.4, "minor_m": 0.25, "angle_rad": 0.3, "vertical_m": 0.1});
    let spec = cspr_plan::spec::validate(&v).unwrap();
    let robot = &spec.robot;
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
    let ver = verify(
        robot,
        &traj,
        &VerifyOptions {
            sample_rate_hz: 1000.0,
            min_tension_n: 0.2,
        },
        |_| {},
    );
    assert!(ver.feasible, "{:?} {:?}", ver.min_tension, ver.max_tension);
    // Dense sampling, finest across the symmetry plane (y = 0 near t = 0.938 s).
    let mut lo = f64::INFINITY;
    let mut check = |t: f64| {
        let (_, ten) = inverse_dynamics(robot, &traj.motion(t)).unwrap();
        lo = lo.min(ten.min().1);
    };
    for i in 0..=20_000 {
        check(traj.duration_s() * i as f64 / 20_000.0);
    }
    for i in 0..=20_000 {
        check(0.938 + 1e-4 * i as f64 / 20_000.0);
    }
    assert!(ver.min_tension.value_n <= lo + 1e-9);
    assert!(
        lo - ver.min_tension.value_n < 1e-3,
        "{} vs {lo}",
        ver.min_tension.value_n
    );
}

/// A finite upper limit shapes the distribution: where the unlimited
/// tensions would exceed it but a distribution within it exists, the
/// tensions respect it.
#[test]
fn upper_limit_is_respected_where_possible() {
    let mut robot = skycam([0.0; 4]);
    let p = Pose::at(Vector3::new(0.6, 0.5, -0.4));
    let (_, free) = inverse_dynamics(&robot, &Motion::rest(p)).unwrap();
    let (_, top) = free.max();
    robot.max_tension_n = 0.9 * top;
    let (kin, ten) = inverse_dynamics(&robot, &Motion::rest(p)).unwrap();
    assert!(ten.max().1 <= robot.max_tension_n + 1e-9, "{:?}", ten);
    assert!(ten.min().1 >= 0.0, "{:?}", ten);
    let (force, _) = cable_wrench(&kin, &ten.tension_n);
    assert!((force + robot.gravity_mps2 * robot.mass_kg).norm() < 1e-9);
}

#[test]
fn static_workspace_is_the_square_prism() {
    let robot = skycam([0.0; 4]);
    // Outside the triangle of anchors 1–3 (beyond their diagonal), inside the square.
    for p in [[0.8, -0.8], [-0.9, 0.9], [0.95, 0.95], [0.0, 0.0]] {
        assert!(is_statically_feasible(
            &robot,
            &Pose::at(Vector3::new(p[0], p[1], -1.0)),
            1e-6
        ));
    }
    for p in [[1.05, 0.0], [0.0, -1.1], [1.2, 1.2]] {
        assert!(!is_statically_feasible(
            &robot,
            &Pose::at(Vector3::new(p[0], p[1], -1.0)),
            0.0
        ));
    }
}

proptest! {
    /// Inverse dynamics reproduces the wrench for every redundant kind.
    #[test]
    fn redundant_inverse_dynamics_reproduces_the_wrench(
        kind in 0usize..3,
        q in unit_quaternion(),
        p in (-0.3..0.3f64, -0.3..0.3f64, -1.8..-0.8f64),
        a in (-3.0..3.0f64, -3.0..3.0f64, -3.0..3.0f64),
        w in (-2.0..2.0f64, -2.0..2.0f64, -2.0..2.0f64),
        dw in (-5.0..5.0f64, -5.0..5.0f64, -5.0..5.0f64),
    ) {
        let (robot, pose) = match kind {
            0 => (skycam([0.0, 0.2, 0.0, -0.1]), Pose::at(Vector3::new(p.0, p.1, p.2))),
            1 => (planar4(), Pose { position_m: Vector3::new(-p.2, p.0, 0.0), orientation: quat::planar(p.1) }),
            _ => (rigid8(), Pose { position_m: Vector3::new(p.0, p.1, p.2), orientation: q }),
        };
        let mut m = Motion::rest(pose);
        m.acceleration_mps2 = Vector3::new(a.0, a.1, a.2);
        match robot.kind {
            PlatformKind::PointMass => {}
            PlatformKind::Planar => {
                m.acceleration_mps2.z = 0.0;
                m.angular_velocity_rps = Vector3::new(0.0, 0.0, w.2);
                m.angular_acceleration_rps2 = Vector3::new(0.0, 0.0, dw.2);
            }
            PlatformKind::Rigid => {
                m.angular_velocity_rps = Vector3::new(w.0, w.1, w.2);
                m.angular_acceleration_rps2 = Vector3::new(dw.0, dw.1, dw.2);
            }
        }
        let Ok((kin, ten)) = inverse_dynamics(&robot, &m) else { return Ok(()) };
        let (force, moment) = cable_wrench(&kin, &ten.tension_n);
        let i = robot.inertia_kgm2;
        let (wv, dwv) = (m.angular_velocity_rps, m.angular_acceleration_rps2);
        let want_force = (m.acceleration_mps2 - robot.gravity_mps2) * robot.mass_kg;
        let scale = 1.0 + ten.tension_n[..ten.n].iter().fold(0.0f64, |a, f| a.max(f.abs()));
        prop_assert!((force - want_force).norm() < 1e-9 * scale, "force {force} vs {want_force}");
        match robot.kind {
            PlatformKind::PointMass => {}
            PlatformKind::Planar => {
                let want = i[(2, 2)] * dwv.z;
                prop_assert!((moment.z - want).abs() < 1e-9 * scale);
            }
            PlatformKind::Rigid => {
                let want = pose.orientation * (i * dwv + wv.cross(&(i * wv)));
                prop_assert!((moment - want).norm() < 1e-9 * scale);
            }
        }
    }
}

/// Every shipped example with more cables than degrees of freedom, planned.
fn redundant_examples() -> Vec<(String, cspr_plan::spec::Spec, cspr_plan::resolve::Planned)> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/examples");
    let mut out = Vec::new();
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    paths.sort();
    for path in paths {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let spec = cspr_plan::spec::validate_in(&v, path.parent().unwrap()).unwrap();
        if spec.robot.cables.len() == spec.robot.kind.dof() {
            continue;
        }
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let planned = cspr_plan::resolve::plan(&spec, &name).unwrap();
        assert!(planned.feasible, "{name}");
        out.push((name, spec, planned));
    }
    out
}

/// The tensions along every shipped redundant example, sampled at 1 kHz,
/// never step by more than a small multiple of the neighbouring steps (the
/// max-margin LP stepped by 100× its usual rate where its vertex switched):
/// the motion is smooth between segment joins, so a tension's change per
/// sample varies slowly, and at a kink it lies between its neighbours'.
#[test]
fn tensions_are_continuous_along_every_redundant_example() {
    let examples = redundant_examples();
    assert!(examples.len() >= 5, "{} redundant examples", examples.len());
    for (name, spec, planned) in &examples {
        // A time-optimal path's s̈ is bang–bang: its acceleration, hence
        // the required wrench, jumps where the active limit switches, so
        // its tensions jump there with any distribution.
        if matches!(
            planned.plan.trajectory,
            cspr_plan::document::TrajectoryDoc::Path(_)
        ) {
            continue;
        }
        let traj = planned.plan.trajectory.build();
        let robot = &spec.robot;
        let n = robot.cables.len();
        let dt = 1e-3;
        let steps = ((traj.duration_s() / dt) as usize).min(20_000);
        let f: Vec<[f64; MAX_CABLES]> = (0..=steps)
            .map(|i| {
                inverse_dynamics(robot, &traj.motion(i as f64 * dt))
                    .unwrap()
                    .1
                    .tension_n
            })
            .collect();
        let joins: Vec<f64> = traj.segments().iter().map(|s| s.start_s).collect();
        let scale = f
            .iter()
            .flat_map(|x| x[..n].iter())
            .fold(0.0f64, |s, v| s.max(v.abs()));
        for j in 0..n {
            let step = |k: usize| (f[k + 1][j] - f[k][j]).abs();
            for k in 1..steps - 1 {
                let t = k as f64 * dt;
                if joins.iter().any(|&s| (s - t).abs() < 3.0 * dt) {
                    continue;
                }
                let near = step(k - 1).max(step(k + 1));
                assert!(
                    step(k) <= 3.0 * near + 1e-7 * scale,
                    "{name}: cable {} steps {:.3e} N at t = {t:.3} s, neighbours {near:.3e} N",
                    j + 1,
                    step(k)
                );
            }
        }
    }
}

/// Per-cable limits (each winch's rating) bound the distribution where a
/// distribution within them exists, and verification names the cable
/// where none does.
#[test]
fn per_cable_limits_are_honoured() {
    let mut robot = skycam([0.0; 4]);
    let p = Vector3::new(0.6, 0.5, -0.4);
    let hold = Periodic {
        center_m: p,
        cos_m: Vector3::zeros(),
        sin_m: Vector3::zeros(),
        omega_rps: 1.0,
        cycles: 1.0,
        orientation: UnitQuaternion::identity(),
    };
    let (_, free) = inverse_dynamics(&robot, &Motion::rest(Pose::at(p))).unwrap();
    let (top, f_top) = free.max();
    robot.cable_max_tension_n[top] = 0.9 * f_top;
    let (kin, ten) = inverse_dynamics(&robot, &Motion::rest(Pose::at(p))).unwrap();
    assert!(ten.tension_n[top] <= 0.9 * f_top * (1.0 + 1e-9), "{ten:?}");
    assert!(ten.min().1 >= 0.0, "{ten:?}");
    let (force, _) = cable_wrench(&kin, &ten.tension_n);
    assert!((force + robot.gravity_mps2 * robot.mass_kg).norm() < 1e-9);
    let opts = VerifyOptions {
        sample_rate_hz: 100.0,
        min_tension_n: 0.0,
    };
    let v = verify(&robot, &hold, &opts, |_| {});
    assert!(v.feasible && v.over_limit.is_none(), "{:?}", v.over_limit);
    // Limits below what the platform's weight needs: refused, naming a cable.
    robot.cable_max_tension_n[..4].copy_from_slice(&[1e-3; 4]);
    let v = verify(&robot, &hold, &opts, |_| {});
    assert!(!v.feasible);
    let over = v.over_limit.expect("over a cable's limit");
    assert!((1..=4).contains(&over.tension.cable), "{over:?}");
    assert!((over.limit_n - 1e-3).abs() < 1e-15);
}

/// A fully constrained frame (IPAnema-like: anchors above and below the
/// platform, crossed cables) is accepted, plans its example, and its
/// platform follows the plan under the planned tensions.
#[test]
fn fully_constrained_frame_follows_its_plan() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/8cable-ipanema-frame.json"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let spec = cspr_plan::spec::validate(&v).unwrap();
    let robot = &spec.robot;
    assert!(
        robot.cables.iter().any(|c| c.base_m.z < 2.0)
            && robot.cables.iter().any(|c| c.base_m.z > 4.0)
    );
    let planned = cspr_plan::resolve::plan(&spec, "8cable-ipanema-frame.json").unwrap();
    assert!(planned.feasible);
    let traj = planned.plan.trajectory.build();
    let t_end = traj.duration_s().min(2.0);
    let (e_pos, e_rot) = track(robot, traj.as_ref(), t_end, 5e-4);
    assert!(
        e_pos < 1e-6 && e_rot < 1e-6,
        "errors {e_pos} m, {e_rot} rad"
    );
}
