//! `--move-to-start`: the drives report the robot a few centimetres off
//! the plan's start; the pose is found from the reported cable lengths and
//! a slow verified static move to the start is prepended.
//!
//! - the run completes on simulated winches started off the pose; the
//!   first commanded positions are the reported ones, the plan's start is
//!   reached at the end of the move, every pose of the move is inside the
//!   static workspace, and the stop table covers the move;
//! - without the flag the mismatch is refused, naming the flag;
//! - a reported pose outside the static workspace is refused.

use crate::support;

use cspr_core::Motion;
use cspr_core::dynamics::is_statically_feasible;
use cspr_core::kinematics::cable_kinematics;
use cspr_core::robot::MAX_CABLES;
use cspr_rt::clock::SteppedClock;
use cspr_rt::log::Event;
use cspr_rt::move_to_start::{MoveOptions, prepend_move};
use cspr_rt::program::Program;
use cspr_rt::runner::{Outcome, RunConfig};
use cspr_rt::session::{self, Loaded, RunArgs, SessionError};
use cspr_rt::supervisor::{Refusal, StopOptions, is_at_rest};
use cspr_rt::transport::sim::SimFaults;
use nalgebra::Vector3;
use std::sync::OnceLock;

const RATE: f64 = 250.0;

fn loaded() -> &'static Loaded {
    static L: OnceLock<Loaded> = OnceLock::new();
    L.get_or_init(|| support::loaded(&support::circle_spec(0.5, 2.0, 3.0)).unwrap())
}

fn program() -> &'static Program {
    static P: OnceLock<Program> = OnceLock::new();
    P.get_or_init(|| session::prepare(loaded(), &StopOptions::default()).unwrap())
}

/// Winch positions with the platform at `offset_m` from the program's start.
fn counts_off(p: &Program, offset_m: Vector3<f64>) -> [i32; MAX_CABLES] {
    let mut pose = p.main.motion(0.0).pose;
    pose.position_m += offset_m;
    let kin = cable_kinematics(&p.robot, &Motion::rest(pose));
    let mut c = [0; MAX_CABLES];
    for (j, w) in p.winches.iter().enumerate() {
        c[j] = w.counts(kin.length_m[j]).unwrap();
    }
    c
}

fn args(move_to_start: Option<MoveOptions>) -> RunArgs {
    RunArgs {
        plan: "test".into(),
        transport: cspr_rt::transport::TransportSpec::Sim,
        spec: None,
        config: RunConfig::default(),
        log: None,
        assume_at_start: false,
        start_tolerance_m: 0.002,
        move_to_start,
        stops: StopOptions::default(),
        following_window_m: None,
        following_time_s: None,
        realtime: None,
        canopen: None,
        quiet: true,
    }
}

#[test]
fn off_the_start_with_move_to_start_the_run_completes_from_the_reported_pose() {
    let p = program();
    let n = p.n_cables();
    let offset = Vector3::new(0.03, -0.02, 0.025);
    let reported = counts_off(p, offset);
    let (moved, line) = session::from_reported(
        loaded(),
        p.clone(),
        Some(&reported),
        &args(Some(MoveOptions::default())),
    )
    .unwrap();
    let line = line.expect("a move");
    assert!(line.contains("static and verified"), "{line}");

    // The move: from the reported pose to the start, at rest at both ends,
    // slow (every point below 0.05 m/s), inside the static workspace.
    let mv = moved.main.segments()[0].clone();
    assert_eq!(mv.kind, "move to start");
    let t_move = mv.duration_s;
    let start = p.main.motion(0.0).pose.position_m;
    let m0 = moved.main.motion(0.0);
    assert!(is_at_rest(&m0));
    assert!((m0.pose.position_m - (start + offset)).norm() < 1e-4);
    let m1 = moved.main.motion(t_move);
    assert!(is_at_rest(&m1));
    assert!((m1.pose.position_m - start).norm() < 1e-12);
    let dir = (m0.pose.position_m - start).normalize();
    let samples = 400;
    for i in 0..=samples {
        let m = moved.main.motion(t_move * i as f64 / samples as f64);
        assert!(m.velocity_mps.norm() <= 0.05 + 1e-9);
        assert!(m.acceleration_mps2.norm() <= 0.02 * 9.81 + 1e-9);
        assert!(is_statically_feasible(
            &p.robot,
            &m.pose,
            loaded().doc.min_tension_n
        ));
        // On the straight line.
        let d = m.pose.position_m - start;
        assert!(d.cross(&dir).norm() < 1e-12);
    }
    // After the move: the plan as run, shifted.
    for t in [0.0, 1.0, 3.3, p.main.duration_s()] {
        let a = p.main.motion(t).pose.position_m;
        let b = moved.main.motion(t + t_move).pose.position_m;
        assert!((a - b).norm() < 1e-12);
    }
    // The stop table covers the move (every 100 ms), the lead-in (every
    // `lead_in_stride` grid steps) and the plan.
    let wait = moved.longest_stop_wait();
    assert!(
        (wait.wait_s - p.longest_stop_wait().wait_s).abs() < 1e-9,
        "{wait:?}"
    );
    let stops = StopOptions::default();
    assert!(
        wait.wait_s <= stops.lead_in_stride() as f64 * stops.grid_s + 1e-9,
        "{wait:?}"
    );
    assert!(moved.stops.iter().filter(|s| s.depart_s < t_move).count() >= (t_move / 0.1) as usize);
    for s in moved.stops.iter().filter(|s| s.depart_s < t_move) {
        let a = moved.main.motion(s.depart_s);
        let b = s.trajectory.motion(0.0);
        assert!((a.pose.position_m - b.pose.position_m).norm() < 1e-9);
        assert!(is_at_rest(&s.trajectory.motion(s.duration_s)));
    }

    // Run it on winches that start where they reported.
    let mut t = support::sim_at(&moved, &reported, RATE, SimFaults::default());
    let cfg = RunConfig {
        rate_hz: RATE,
        ..RunConfig::default()
    };
    let mut clock = SteppedClock::new(vec![], 0);
    let (report, records) = support::run_logged(&moved, &cfg, &mut clock, &mut t, None);
    assert_eq!(report.outcome, Outcome::Completed);
    let (ticks, events) = (support::ticks(&records), support::events(&records));
    assert_eq!(events.last(), Some(&Event::Completed));
    // The first command is where the drives are (within quantisation).
    for j in 0..n {
        assert!(
            (ticks[0].counts[j] - reported[j]).abs() <= 1,
            "winch {}: {} vs {}",
            j + 1,
            ticks[0].counts[j],
            reported[j]
        );
    }
    // The plan's start is commanded at the end of the move.
    let at_start = ticks
        .iter()
        .find(|r| r.t_s >= t_move - 1e-9)
        .expect("past the move");
    let plan_start = p.start_counts();
    for j in 0..n {
        assert!((at_start.counts[j] - plan_start[j]).abs() <= 1);
    }
    // No jumps: the largest step per tick stays below the plan's speed.
    let max_step = ticks
        .windows(2)
        .flat_map(|w| (0..n).map(move |j| (w[1].counts[j] - w[0].counts[j]).abs()))
        .max()
        .unwrap();
    let max_rate = 3.0 / p.winches[0].metres_per_count / RATE;
    assert!(f64::from(max_step) <= max_rate, "{max_step}");
}

#[test]
fn off_the_start_without_move_to_start_is_refused_naming_the_flag() {
    let p = program();
    let reported = counts_off(p, Vector3::new(0.03, -0.02, 0.025));
    let e = session::from_reported(loaded(), p.clone(), Some(&reported), &args(None)).unwrap_err();
    assert!(
        matches!(e, SessionError::Refused(Refusal::StartMismatch { .. })),
        "{e}"
    );
    assert!(e.to_string().contains("--move-to-start"), "{e}");
    // At the start: no move.
    let (same, line) = session::from_reported(
        loaded(),
        p.clone(),
        Some(&p.start_counts()),
        &args(Some(MoveOptions::default())),
    )
    .unwrap();
    assert!(line.is_none());
    assert_eq!(same.main.duration_s(), p.main.duration_s());
    // No feedback: nothing to move from.
    let e = session::from_reported(
        loaded(),
        p.clone(),
        None,
        &args(Some(MoveOptions::default())),
    )
    .unwrap_err();
    assert!(
        matches!(e, SessionError::Refused(Refusal::NoStartFeedback)),
        "{e}"
    );
}

#[test]
fn a_reported_pose_outside_the_static_workspace_is_refused() {
    let p = program();
    // Beyond the anchor triangle's edge opposite anchor 1 (x = −0.346 m).
    let reported = counts_off(p, Vector3::new(-0.45, 0.0, 0.0));
    let e = prepend_move(
        p,
        &reported,
        &MoveOptions::default(),
        &session::prepare_options(loaded(), &StopOptions::default()),
    )
    .unwrap_err();
    match &e {
        Refusal::StartNotStatic { position_m, .. } => {
            assert!((position_m[0] + 0.45).abs() < 1e-4, "{position_m:?}")
        }
        e => panic!("{e}"),
    }
    assert!(e.to_string().contains("outside the static workspace"));
    // Lengths no pose has.
    let mut bad = p.start_counts();
    bad[0] = p.winches[0].counts(0.05).unwrap();
    let e = prepend_move(
        p,
        &bad,
        &MoveOptions::default(),
        &session::prepare_options(loaded(), &StopOptions::default()),
    )
    .unwrap_err();
    assert!(matches!(e, Refusal::ForwardKinematics { .. }), "{e}");
}

#[test]
fn a_rigid_platform_off_in_position_and_orientation_moves_back_by_newton_fk() {
    // The 6-DOF sequence example: Newton iteration from the plan's start.
    let l = support::loaded_example("6dof-sequence.json");
    let p = session::prepare(&l, &StopOptions::none()).unwrap();
    let n = p.n_cables();
    let start = p.main.motion(0.0).pose;
    let truth = cspr_core::Pose {
        position_m: start.position_m + Vector3::new(0.02, 0.015, -0.01),
        orientation: nalgebra::UnitQuaternion::from_euler_angles(0.03, -0.02, 0.04)
            * start.orientation,
    };
    let kin = cable_kinematics(&p.robot, &Motion::rest(truth));
    let mut reported = [0; MAX_CABLES];
    for j in 0..n {
        reported[j] = p.winches[j].counts(kin.length_m[j]).unwrap();
    }
    // Stops for the move only (the plan part has none here).
    let opts = session::prepare_options(
        &l,
        &StopOptions {
            max_wait_s: f64::INFINITY,
            ..StopOptions::default()
        },
    );
    let (moved, mv) = prepend_move(&p, &reported, &MoveOptions::default(), &opts).unwrap();
    assert!((mv.from.position_m - truth.position_m).norm() < 1e-5);
    assert!(mv.from.orientation.angle_to(&truth.orientation) < 1e-4);
    assert!(mv.angle_rad > 0.03, "{}", mv.angle_rad);
    // First command = the reported lengths, within quantisation.
    let k0 = cable_kinematics(&p.robot, &moved.main.motion(0.0));
    for j in 0..n {
        let w = p.winches[j];
        assert!((k0.length_m[j] - w.length_m(reported[j])).abs() <= w.quantisation_m());
    }
    // The plan's start pose at the end of the move.
    let end = moved.main.motion(mv.duration_s);
    assert!(is_at_rest(&end));
    assert!((end.pose.position_m - start.position_m).norm() < 1e-12);
    assert!(end.pose.orientation.angle_to(&start.orientation) < 1e-9);
    assert!(mv.stops >= (mv.duration_s / 0.1) as usize);
    // The platform's attachment points move at most the move speed.
    for i in 0..=200 {
        let m = moved.main.motion(mv.duration_s * i as f64 / 200.0);
        let w = m.pose.orientation * m.angular_velocity_rps;
        for c in &p.robot.cables {
            let v = m.velocity_mps + w.cross(&(m.pose.orientation * c.attach_m));
            assert!(v.norm() <= 0.05 + 1e-9, "{}", v.norm());
        }
    }
}

#[test]
fn the_move_is_followed_under_its_tensions_which_stay_near_the_static_ones() {
    use cspr_core::dynamics::{inverse_dynamics, static_tensions};
    use cspr_core::sim::{BodyState, rk4_step};
    let p = program();
    let reported = counts_off(p, Vector3::new(-0.04, 0.03, -0.03));
    let opts = session::prepare_options(loaded(), &StopOptions::default());
    let (moved, mv) = prepend_move(p, &reported, &MoveOptions::default(), &opts).unwrap();
    let tension_at = |t: f64| {
        let m = moved.main.motion(t);
        inverse_dynamics(&p.robot, &m).unwrap().1.tension_n
    };
    // Dynamic vs static tensions along the move: within 5 % (peak
    // acceleration 2 % of gravity).
    let mut worst = 0.0f64;
    for i in 0..=400 {
        let t = mv.duration_s * i as f64 / 400.0;
        let dynamic = tension_at(t);
        let (_, st) = static_tensions(&p.robot, &moved.main.motion(t).pose).unwrap();
        for j in 0..3 {
            worst = worst.max((dynamic[j] - st.tension_n[j]).abs() / st.tension_n[j]);
        }
    }
    assert!(
        worst < 0.05,
        "dynamic tensions {:.1} % off the static ones",
        worst * 100.0
    );
    // Forward simulation under those tensions follows the move to the start.
    let mut s = BodyState::from_motion(&moved.main.motion(0.0));
    let steps = 4000;
    let h = mv.duration_s / steps as f64;
    for i in 0..steps {
        s = rk4_step(&p.robot, &s, i as f64 * h, h, &tension_at);
    }
    let start = p.main.motion(0.0).pose.position_m;
    assert!(
        (s.position_m - start).norm() < 1e-6,
        "{:?}",
        s.position_m - start
    );
    assert!(s.velocity_mps.norm() < 1e-6);
}
