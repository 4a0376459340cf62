//! The loop on a stepped clock with simulated winches:
//!
//! - a clean run completes, every tick on time, every setpoint acknowledged;
//! - deadline misses are counted, the schedule shifts, the policy stops;
//! - SIGINT mid-trajectory (outside the static workspace) runs the
//!   precomputed stop to rest, departing at the next grid time;
//! - drive fault, missing acknowledgements, dropped setpoints and link loss;
//! - the commanded positions stay continuous through a stop;
//! - every stop trajectory joins the main trajectory and ends at rest; a
//!   stop that joins the lead-out is continuous there and verifies whole;
//! - refusals: unverified plan, winch speed limit, start pose mismatch;
//! - [`stop_wait`]: a Ch. 7 sequence whose transitions have departures
//!   without a verified stop: requests wait on the plan, bounded;
//! - [`move_to_start`]: `--move-to-start` from a reported pose off the start;
//! - [`feedback`]: following error (a silently stalling winch), rest
//!   confirmed from the drives' feedback, exit statuses 0/4/5/6;
//! - [`path_stop`]: stops of a `path` plan brake along the path.

mod support;

#[path = "runner/feedback.rs"]
mod feedback;
#[path = "runner/move_to_start.rs"]
mod move_to_start;
#[path = "runner/path_stop.rs"]
mod path_stop;
#[path = "runner/stop_wait.rs"]
mod stop_wait;

use cspr_core::dynamics::is_statically_feasible;
use cspr_core::kinematics::cable_kinematics;
use cspr_rt::clock::SteppedClock;
use cspr_rt::log::{Event, Record, StopReason};
use cspr_rt::program::Program;
use cspr_rt::rest::Unconfirmed;
use cspr_rt::runner::{Outcome, Rest, RunConfig, RunReport};
use cspr_rt::session::{self, SessionError};
use cspr_rt::supervisor::{self, Refusal, is_at_rest};
use cspr_rt::transport::fault;
use cspr_rt::transport::sim::{SimFaults, SimTransport};
use std::sync::OnceLock;

const RATE: f64 = 250.0;

fn program() -> &'static Program {
    static P: OnceLock<Program> = OnceLock::new();
    P.get_or_init(|| support::program(0.5))
}

fn sim(p: &Program, faults: SimFaults) -> SimTransport {
    support::sim_at(p, &p.start_counts(), RATE, faults)
}

fn cfg() -> RunConfig {
    RunConfig {
        rate_hz: RATE,
        ..RunConfig::default()
    }
}

/// Run with a stepped clock; returns the report and every logged record.
fn run_with(
    cfg: &RunConfig,
    clock: &mut SteppedClock,
    faults: SimFaults,
    signal_at_tick: Option<u64>,
) -> (RunReport, Vec<Record>) {
    let p = program();
    support::run_logged(p, cfg, clock, &mut sim(p, faults), signal_at_tick)
}

use support::{events, ticks};

/// Largest change of commanded position between consecutive ticks [counts].
fn max_step(ticks: &[cspr_rt::log::TickRecord], n: usize) -> i64 {
    ticks
        .windows(2)
        .flat_map(|w| {
            (0..n).map(move |j| (i64::from(w[1].counts[j]) - i64::from(w[0].counts[j])).abs())
        })
        .max()
        .unwrap()
}

#[test]
fn clean_run_completes_on_time() {
    let mut clock = SteppedClock::new(vec![], 1_000);
    let (r, rec) = run_with(&cfg(), &mut clock, SimFaults::default(), None);
    assert_eq!(r.outcome, Outcome::Completed);
    assert_eq!(r.exit_code(), 0);
    // The motion's ticks, then the final position held for the settle
    // time (0.1 s) until rest is confirmed.
    let settle = (RunConfig::default().rest.settle_s * RATE).ceil() as u64;
    let expected = (program().main.duration_s() * RATE).ceil() as u64 + 1 + settle;
    assert!(
        (r.stats.ticks as i64 - expected as i64).abs() <= 1,
        "{} vs {expected}",
        r.stats.ticks
    );
    assert_eq!(r.stats.deadline_misses, 0);
    assert_eq!(r.stats.lateness.max(), 0);
    // The stepped clock charges 1 µs per `now` call: one call inside the tick.
    assert_eq!(r.stats.compute.max(), 1_000);
    assert_eq!(r.last_feedback.ack_seq as u64, r.stats.ticks);
    let t = ticks(&rec);
    // Sequence numbers 1, 2, 3, … and the trajectory time k·P.
    for (i, tr) in t.iter().enumerate() {
        assert_eq!(tr.seq as usize, i + 1);
        assert!((tr.t_s - i as f64 / RATE).abs() < 1e-9);
    }
    // Ends at rest at the start's rest pose, commanded and reported.
    let last = t.last().unwrap();
    let p = program();
    let rest = cable_kinematics(&p.robot, &cspr_core::Motion::rest(p.rest));
    for j in 0..3 {
        let w = p.winches[j];
        assert_eq!(last.counts[j], w.counts(rest.length_m[j]).unwrap());
        assert_eq!(last.fb_position[j], last.counts[j]);
    }
    assert_eq!(events(&rec).last(), Some(&Event::Completed));
}

#[test]
fn deadline_misses_are_counted_without_stopping_below_the_policy() {
    // Every 50th wake-up is 2.5 periods late; policy 3 misses per 0.1 s (25 ticks).
    let period = (1e9 / RATE) as u64;
    let mut pattern = vec![0; 50];
    pattern[49] = period * 5 / 2;
    let mut clock = SteppedClock::new(pattern, 0);
    let c = RunConfig {
        max_misses: 3,
        miss_window_s: 0.1,
        ..cfg()
    };
    let (r, rec) = run_with(&c, &mut clock, SimFaults::default(), None);
    assert_eq!(r.outcome, Outcome::Completed);
    assert_eq!(r.stats.deadline_misses, r.stats.ticks / 50);
    assert_eq!(r.stats.lateness.max(), period * 5 / 2);
    let miss_events = events(&rec)
        .iter()
        .filter(|e| matches!(e, Event::DeadlineMiss { .. }))
        .count() as u64;
    assert_eq!(miss_events, r.stats.deadline_misses);
    // The schedule shifted by two whole periods per miss, so the tick after
    // a miss is on time again: only the missed ticks are late.
    let late = ticks(&rec).iter().filter(|t| t.lateness_ns > 0).count() as u64;
    assert_eq!(late, r.stats.deadline_misses);
}

#[test]
fn too_many_deadline_misses_stop_the_robot() {
    let period = (1e9 / RATE) as u64;
    // From the 300th wake-up on, every 4th is late by 1.5 periods.
    let mut pattern = vec![0; 300];
    pattern.extend([0, 0, 0, period * 3 / 2].repeat(200));
    let mut clock = SteppedClock::new(pattern, 0);
    let c = RunConfig {
        max_misses: 5,
        miss_window_s: 0.5,
        ..cfg()
    };
    let (r, rec) = run_with(&c, &mut clock, SimFaults::default(), None);
    assert_eq!(
        r.outcome,
        Outcome::StoppedOnFault(StopReason::DeadlineMisses { count: 5 })
    );
    let ev = events(&rec);
    assert!(ev.iter().any(|e| matches!(e, Event::StopDeparted { .. })));
    assert!(
        matches!(ev.last(), Some(Event::RestConfirmed { .. })),
        "{ev:?}"
    );
    assert_eq!(r.exit_code(), 5);
}

#[test]
fn sigint_outside_the_static_workspace_runs_the_stop() {
    let p = program();
    // Tick 1000 at 250 Hz: t ≈ 4 s, in the plan part of the circle.
    let mut clock = SteppedClock::new(vec![], 0);
    let (r, rec) = run_with(&cfg(), &mut clock, SimFaults::default(), Some(1000));
    assert_eq!(
        r.outcome,
        Outcome::StoppedOnRequest(StopReason::Signal(libc::SIGINT))
    );
    let t_req = 999.0 / RATE;
    let req_pose = p.main.motion(t_req).pose;
    assert!(
        !is_statically_feasible(&p.robot, &req_pose, 0.0),
        "the request should come outside the static workspace"
    );
    let ev = events(&rec);
    let depart = ev
        .iter()
        .find_map(|e| match e {
            Event::StopDeparted { depart_s, .. } => Some(*depart_s),
            _ => None,
        })
        .expect("departed");
    assert!(
        depart >= t_req && depart < t_req + 0.1 + 1e-9,
        "{depart} vs {t_req}"
    );
    // Continuous commands: no step larger than the plan's own.
    let tk = ticks(&rec);
    let (mut clean_clock, n) = (SteppedClock::new(vec![], 0), p.n_cables());
    let (_, clean) = run_with(&cfg(), &mut clean_clock, SimFaults::default(), None);
    assert!(max_step(&tk, n) <= max_step(&ticks(&clean), n) * 2);
    // Ended at rest at the rest pose.
    let last = tk.last().unwrap();
    let rest = cable_kinematics(&p.robot, &cspr_core::Motion::rest(p.rest));
    for j in 0..n {
        assert_eq!(
            last.counts[j],
            p.winches[j].counts(rest.length_m[j]).unwrap()
        );
    }
    assert!(tk.len() < clean.len(), "the stop ends the run early");
}

#[test]
fn drive_fault_stops_and_says_which_winch() {
    let mut clock = SteppedClock::new(vec![], 0);
    let faults = SimFaults {
        drive_fault_at: Some((600, 2)),
        ..SimFaults::default()
    };
    let (r, rec) = run_with(&cfg(), &mut clock, faults, None);
    match r.outcome {
        Outcome::StoppedOnFault(StopReason::DriveFault { cable: 2, bits }) => {
            assert_ne!(bits & cspr_rt::transport::fault::DRIVE, 0)
        }
        o => panic!("{o:?}"),
    }
    assert!(
        events(&rec)
            .iter()
            .any(|e| matches!(e, Event::StopDeparted { .. }))
    );
    // The drive still reports its fault at the end: it does not hold its
    // position under control, so rest is not confirmed (alarm, exit 6).
    match r.rest {
        Rest::NotConfirmed(s) => {
            assert_eq!(s.unconfirmed[1], Some(Unconfirmed::Fault(fault::DRIVE)));
            assert_eq!(s.unconfirmed[0], None);
        }
        r => panic!("{r:?}"),
    }
    assert_eq!(r.exit_code(), 6);
    assert!(matches!(events(&rec).last(), Some(Event::RestAlarm(_))));
}

#[test]
fn missing_acknowledgements_stop() {
    let mut clock = SteppedClock::new(vec![], 0);
    let faults = SimFaults {
        silent_from: Some(400),
        ..SimFaults::default()
    };
    let (r, _) = run_with(&cfg(), &mut clock, faults, None);
    // 0.1 s at 250 Hz = 25 ticks.
    assert_eq!(
        r.outcome,
        Outcome::StoppedOnFault(StopReason::AckTimeout { ticks: 26 })
    );
    // Nothing heard since: rest cannot be confirmed.
    match r.rest {
        Rest::NotConfirmed(s) => assert_eq!(s.unconfirmed[0], Some(Unconfirmed::NoFeedback)),
        r => panic!("{r:?}"),
    }
    assert_eq!(r.exit_code(), 6);
}

/// Setpoints that do not fit into the link (the winches stopped reading
/// for a while) are dropped, logged, and a fault: the winches would see a
/// jump over the lost ones, so the run does not claim "completed" but
/// stops, confirms rest from the feedback and ends with exit 5.
#[test]
fn dropped_setpoints_stop_the_robot() {
    let mut clock = SteppedClock::new(vec![], 0);
    let faults = SimFaults {
        busy: Some((500, 505)),
        ..SimFaults::default()
    };
    let (r, rec) = run_with(&cfg(), &mut clock, faults, None);
    assert_eq!(
        r.outcome,
        Outcome::StoppedOnFault(StopReason::SetpointDropped { seq: 500 })
    );
    assert_eq!(r.send_dropped, 5);
    let dropped: Vec<u32> = rec
        .iter()
        .filter_map(|x| match x {
            Record::Event {
                seq,
                event: Event::SendDropped,
                ..
            } => Some(*seq),
            _ => None,
        })
        .collect();
    assert_eq!(dropped, [500, 501, 502, 503, 504]);
    assert!(
        events(&rec)
            .iter()
            .any(|e| matches!(e, Event::StopDeparted { .. }))
    );
    assert!(matches!(r.rest, Rest::Confirmed { .. }), "{:?}", r.rest);
    assert_eq!(r.exit_code(), 5);
    assert!(
        r.describe()
            .starts_with("aborted on fault (setpoint 500 did not fit into the link"),
        "{}",
        r.describe()
    );
}

#[test]
fn link_loss_aborts_and_is_recorded() {
    let mut clock = SteppedClock::new(vec![], 0);
    let faults = SimFaults {
        drop_link_at: Some(500),
        ..SimFaults::default()
    };
    let (r, rec) = run_with(&cfg(), &mut clock, faults, None);
    assert!(
        matches!(
            r.outcome,
            Outcome::LinkLost {
                during_stop: false,
                ..
            }
        ),
        "{:?}",
        r.outcome
    );
    assert_eq!(r.exit_code(), 6);
    assert_eq!(r.stats.ticks, 500);
    assert!(matches!(events(&rec).last(), Some(Event::LinkLost(_))));
}

#[test]
fn every_stop_joins_the_main_trajectory_and_ends_at_rest() {
    let p = program();
    assert!(p.stops.len() >= 40);
    assert!(is_at_rest(&p.main.motion(0.0)));
    assert!(is_at_rest(&p.main.motion(p.main.duration_s())));
    for s in &p.stops {
        let a = p.main.motion(s.depart_s);
        let b = s.trajectory.motion(0.0);
        assert!((a.pose.position_m - b.pose.position_m).norm() < 1e-9);
        assert!((a.velocity_mps - b.velocity_mps).norm() < 1e-9);
        assert!((a.acceleration_mps2 - b.acceleration_mps2).norm() < 1e-6);
        let end = s.trajectory.motion(s.duration_s);
        assert!(is_at_rest(&end));
        assert!((end.pose.position_m - s.rest.position_m).norm() < 1e-12);
    }
}

#[test]
fn stops_that_join_the_lead_out_are_continuous_and_verify_as_a_whole() {
    let l = support::loaded(&support::circle_spec(0.5, 2.0, 3.0)).unwrap();
    let stops = supervisor::StopOptions::default();
    let p = session::prepare(&l, &stops).unwrap();
    let verify = session::prepare_options(&l, &stops).verify;
    let joined: Vec<_> = p
        .stops
        .iter()
        .filter(|s| s.trajectory.segments()[0].kind == "stop joining the lead-out")
        .collect();
    assert!(
        joined.len() >= 5,
        "{} of {} stops join",
        joined.len(),
        p.stops.len()
    );
    // Departures where no join verifies get a stop straight to rest where
    // the stretch without one would exceed 1 s: no request waits longer.
    let w = p.longest_stop_wait();
    assert!(w.wait_s <= 1.0 + 1e-9, "{w:?}");
    for s in joined {
        let segs = s.trajectory.segments();
        assert_eq!(segs.len(), 2, "a blend, then the rest of the lead-out");
        assert_eq!(segs[1].kind, "lead-out to rest");
        // Continuous up to acceleration where the blend meets the lead-out.
        let t = segs[1].start_s;
        let (a, b) = (s.trajectory.motion(t - 1e-7), s.trajectory.motion(t + 1e-7));
        assert!((a.pose.position_m - b.pose.position_m).norm() < 1e-6);
        assert!((a.velocity_mps - b.velocity_mps).norm() < 1e-5);
        assert!((a.acceleration_mps2 - b.acceleration_mps2).norm() < 1e-3);
        // The lead-out's end is the program's rest.
        let end = s.trajectory.motion(s.duration_s);
        assert!(is_at_rest(&end));
        assert!((end.pose.position_m - p.rest.position_m).norm() < 1e-12);
        // Only the blend was verified in preparation (the rest is part of
        // the verified lead-out): the whole stop verifies too.
        let what = format!("stop at {}", s.depart_s);
        supervisor::verify_with_winches(&p.robot, &p.winches, &*s.trajectory, &verify, &what)
            .unwrap();
    }
}

/// A periodic plan repeats: the stops departing after its first period
/// are that period's verified stops (the same trajectories), each departing
/// where the main trajectory is in the state it starts from, the
/// departures at most one grid step apart on the plan (on the lead-in
/// every `lead_in_stride` steps), up to where the stops end.
#[test]
fn stops_of_a_repeating_plan_repeat_with_its_period() {
    let l = support::loaded(&support::circle_spec(0.5, 6.0, 3.0)).unwrap();
    let stops = supervisor::StopOptions::default();
    let p = session::prepare(&l, &stops).unwrap();
    // Six cycles.
    let period_s = (p.plan_end_s - p.plan_start_s) / 6.0;
    let first_end_s = p.plan_start_s + period_s;
    let first: Vec<_> = p
        .stops
        .iter()
        .filter(|s| s.depart_s >= p.plan_start_s && s.depart_s < first_end_s)
        .collect();
    assert!(
        first.len() >= 10,
        "{} stops in the first period",
        first.len()
    );
    let mut repeated = 0;
    for s in p.stops.iter().filter(|s| s.depart_s >= first_end_s) {
        let k = ((s.depart_s - p.plan_start_s) / period_s).floor();
        let phase_s = s.depart_s - k * period_s;
        let original = first
            .iter()
            .find(|f| (f.depart_s - phase_s).abs() < 1e-9)
            .unwrap_or_else(|| {
                panic!(
                    "the stop at {} repeats none of the first period",
                    s.depart_s
                )
            });
        assert!(std::sync::Arc::ptr_eq(&original.trajectory, &s.trajectory));
        let (a, b) = (p.main.motion(s.depart_s), s.trajectory.motion(0.0));
        assert!((a.pose.position_m - b.pose.position_m).norm() < 1e-9);
        assert!((a.velocity_mps - b.velocity_mps).norm() < 1e-9);
        assert!((a.acceleration_mps2 - b.acceleration_mps2).norm() < 1e-8);
        repeated += 1;
    }
    assert!(repeated >= 4 * first.len(), "{repeated} repeated stops");
    let departures: Vec<f64> = p.stops.iter().map(|s| s.depart_s).collect();
    let on_lead_in = stops.lead_in_stride() as f64 * stops.grid_s;
    assert!(p.plan_start_s > 1.0, "a lead-in of {} s", p.plan_start_s);
    for w in departures.windows(2) {
        let step = if w[0] < p.plan_start_s {
            on_lead_in
        } else {
            stops.grid_s
        };
        assert!(w[1] > w[0] && w[1] - w[0] <= step + 1e-9, "{w:?}");
    }
    assert!(p.stops_end_s - departures.last().unwrap() <= stops.grid_s + 1e-9);
}

#[test]
fn unverified_plan_is_refused() {
    let s = cspr_plan::spec::validate(&support::circle_spec(0.5, 2.0, 3.0)).unwrap();
    let mut doc = cspr_plan::plan(&s, "test").unwrap().plan;
    doc.verification.verified = false;
    let e = session::from_doc(doc, None).unwrap_err();
    assert!(
        matches!(e, SessionError::Refused(Refusal::NotVerified)),
        "{e}"
    );
    assert_eq!(e.exit_code(), 3);
}

/// A document assembled in memory (no digest to check) whose trajectory
/// lasts longer than its `duration_s` says is refused before any work: the
/// fuzz target found one with `cycles` 1.8e19 that preparation verified
/// without end.
#[test]
fn plan_longer_than_its_duration_is_refused() {
    let s = cspr_plan::spec::validate(&support::circle_spec(0.5, 2.0, 3.0)).unwrap();
    let doc = cspr_plan::plan(&s, "test").unwrap().plan;
    for cycles in [1.8446744073709552e19, 4.0] {
        let mut v = serde_json::to_value(&doc).unwrap();
        v["trajectory"]["cycles"] = serde_json::json!(cycles);
        let edited: cspr_plan::PlanDoc = serde_json::from_value(v).unwrap();
        let e = session::from_doc(edited, None).unwrap_err();
        assert_eq!(e.exit_code(), 1, "{e}");
        let m = e.to_string();
        assert!(m.contains("`duration_s`") && m.contains("re-plan"), "{m}");
    }
    assert!(session::from_doc(doc, None).is_ok());
}

#[test]
fn winch_speed_limit_is_refused_naming_cable_time_and_excess() {
    let l = support::loaded(&support::circle_spec(0.5, 2.0, 0.3)).unwrap();
    let e = session::prepare(&l, &supervisor::StopOptions::default()).unwrap_err();
    match &e {
        SessionError::Refused(Refusal::WinchLimit {
            cable,
            t_s,
            value,
            limit,
            excess,
            quantity,
            ..
        }) => {
            assert!((1..=3).contains(cable));
            assert!(*t_s >= 0.0);
            assert_eq!(*limit, 0.3);
            assert!((value - limit - excess).abs() < 1e-12 && *excess > 0.0);
            assert_eq!(*quantity, "cable speed");
        }
        e => panic!("{e}"),
    }
    let msg = e.to_string();
    assert!(
        msg.contains("max_speed_mps") && msg.contains("exceeds"),
        "{msg}"
    );
}

#[test]
fn start_pose_mismatch_is_refused() {
    let p = program();
    let mut at = p.start_counts();
    assert!(supervisor::check_start(p, Some(&at), false, 0.002).is_ok());
    // 5 mm of cable on winch 2.
    at[1] += (0.005 / p.winches[1].metres_per_count) as i32;
    match supervisor::check_start(p, Some(&at), false, 0.002) {
        Err(Refusal::StartMismatch {
            cable: 2, diff_mm, ..
        }) => assert!((diff_mm - 5.0).abs() < 0.1),
        r => panic!("{r:?}"),
    }
    assert!(supervisor::check_start(p, Some(&at), true, 0.002).is_ok());
    assert!(matches!(
        supervisor::check_start(p, None, false, 0.002),
        Err(Refusal::NoStartFeedback)
    ));
}
