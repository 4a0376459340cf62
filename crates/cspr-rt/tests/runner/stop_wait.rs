//! Stops that wait on the main trajectory (thesis Ch. 7 sequences): inside
//! the transitions of `examples/3dof-sequence.json` some departure times
//! have no verified stop to rest, so a request there waits on the verified
//! main trajectory for the next departure that has one.
//!
//! - the program leaves those grid times out, bounds the wait, and runs to
//!   completion on the simulated winches;
//! - a SIGINT in a stretch without an immediate stop follows the main
//!   trajectory until the scheduled stop departs, then comes to rest; the
//!   motion as commanded (main up to the departure, then the stop) verifies;
//! - a wait limit below the longest gap refuses the plan, naming the gap.

use crate::support;

use cspr_core::feasibility::VerifyOptions;
use cspr_core::kinematics::cable_kinematics;
use cspr_core::trajectory::{Piece, Piecewise};
use cspr_rt::clock::SteppedClock;
use cspr_rt::log::{Event, Record, StopReason};
use cspr_rt::program::Program;
use cspr_rt::runner::{Outcome, RunConfig};
use cspr_rt::session::{self, Loaded, SessionError};
use cspr_rt::supervisor::{self, Refusal, StopOptions, is_at_rest};
use cspr_rt::transport::sim::SimFaults;
use std::sync::OnceLock;

const RATE: f64 = 250.0;

fn loaded() -> &'static Loaded {
    static L: OnceLock<Loaded> = OnceLock::new();
    L.get_or_init(|| support::loaded_example("3dof-sequence.json"))
}

fn program() -> &'static Program {
    static P: OnceLock<Program> = OnceLock::new();
    P.get_or_init(|| session::prepare(loaded(), &StopOptions::default()).unwrap())
}

/// Run on the simulated winches; SIGINT from the `signal_at`-th tick on.
fn run(signal_at: Option<u64>) -> (Outcome, Vec<Record>) {
    let p = program();
    let cfg = RunConfig {
        rate_hz: RATE,
        ..RunConfig::default()
    };
    let mut t = support::sim_at(p, &p.start_counts(), RATE, SimFaults::default());
    let mut clock = SteppedClock::new(vec![], 0);
    let (report, records) = support::run_logged(p, &cfg, &mut clock, &mut t, signal_at);
    (report.outcome, records)
}

use support::{ticks, timed_events as events};

#[test]
fn departures_without_a_stop_are_left_out_and_the_wait_is_bounded() {
    let p = program();
    let grid = StopOptions::default().grid_s;
    let wait = p.longest_stop_wait();
    // Some grid times inside the transitions have no verified stop ...
    assert!(
        wait.wait_s > 2.5 * grid,
        "expected a gap in the stop grid: {wait:?}"
    );
    // ... but no stretch is longer than the limit.
    assert!(wait.wait_s <= StopOptions::default().max_wait_s);
    assert!(p.stops.len() < (p.stops_end_s / grid).ceil() as usize);
    // Sorted, on the grid, before the end of the stops; each joins the
    // main trajectory and ends at rest.
    for w in p.stops.windows(2) {
        assert!(w[1].depart_s > w[0].depart_s);
    }
    for s in &p.stops {
        let k = s.depart_s / grid;
        assert!((k - k.round()).abs() < 1e-9);
        assert!(s.depart_s < p.stops_end_s);
        let a = p.main.motion(s.depart_s);
        let b = s.trajectory.motion(0.0);
        assert!((a.pose.position_m - b.pose.position_m).norm() < 1e-9);
        assert!((a.velocity_mps - b.velocity_mps).norm() < 1e-9);
        assert!(is_at_rest(&s.trajectory.motion(s.duration_s)));
    }
    // The stops end where the final transition to rest begins.
    let last = p.main.segments().last().cloned().unwrap();
    assert!(p.stops_end_s < p.main.duration_s());
    assert!(is_at_rest(&p.main.motion(p.main.duration_s())));
    assert!(last.start_s <= p.stops_end_s + 1e-9);
}

#[test]
fn the_sequence_runs_to_completion_on_sim() {
    let (outcome, rec) = run(None);
    assert_eq!(outcome, Outcome::Completed);
    let ev = events(&rec);
    match ev[0].1 {
        Event::Started {
            longest_stop_wait_s,
        } => assert_eq!(longest_stop_wait_s, program().longest_stop_wait().wait_s),
        e => panic!("{e:?}"),
    }
    assert_eq!(ev.last().map(|e| e.1), Some(Event::Completed));
    let t = ticks(&rec);
    // The motion's ticks, then the final position held until rest is confirmed.
    let expected = (program().main.duration_s() * RATE).ceil() as usize + 1;
    let motion = t.iter().filter(|r| r.mode != 2).count();
    assert!((motion as i64 - expected as i64).abs() <= 1);
    assert!(t.iter().take(motion).all(|r| r.mode == 0));
}

#[test]
fn a_stop_requested_in_a_stretch_without_one_waits_on_the_plan_then_stops_at_rest() {
    let p = program();
    let wait = p.longest_stop_wait();
    // The first tick after the last departure before the gap, plus a bit:
    // the next stop is more than half the gap away.
    let k_req = ((wait.after_s + 0.2 * wait.wait_s) * RATE).ceil() as u64;
    let t_req = k_req as f64 / RATE;
    assert!(
        p.stops.iter().all(|s| s.depart_s <= wait.after_s + 1e-9
            || s.depart_s >= wait.after_s + wait.wait_s - 1e-9)
    );
    // Tick k+1 runs at t = k/RATE; the signal is seen on that tick.
    let (outcome, rec) = run(Some(k_req + 1));
    assert_eq!(
        outcome,
        Outcome::StoppedOnRequest(StopReason::Signal(libc::SIGINT))
    );
    let ev = events(&rec);
    let (t_sched, index, depart_s, wait_s) = ev
        .iter()
        .find_map(|(t, e)| match e {
            Event::StopScheduled {
                index,
                depart_s,
                wait_s,
            } => Some((*t, *index, *depart_s, *wait_s)),
            _ => None,
        })
        .expect("stop scheduled");
    assert!((t_sched - t_req).abs() < 1e-9, "{t_sched} vs {t_req}");
    assert!((depart_s - (wait.after_s + wait.wait_s)).abs() < 1e-9);
    assert!((wait_s - (depart_s - t_req)).abs() < 1e-9);
    assert!(wait_s > 0.5 * wait.wait_s, "a real wait: {wait_s}");
    let departed = ev
        .iter()
        .find_map(|(t, e)| match e {
            Event::StopDeparted { index: i, .. } => Some((*t, *i)),
            _ => None,
        })
        .expect("departed");
    assert_eq!(departed.1, index);
    assert!(departed.0 >= depart_s && departed.0 < depart_s + 1.0 / RATE + 1e-9);

    // While waiting the main trajectory plays on, commanded as in a clean run.
    let tk = ticks(&rec);
    let (_, clean) = run(None);
    let clean = ticks(&clean);
    let n = p.n_cables();
    for (a, b) in tk.iter().zip(&clean).filter(|(a, _)| a.t_s < departed.0) {
        assert_eq!(a.mode, 0);
        assert_eq!(&a.counts[..n], &b.counts[..n], "t = {}", a.t_s);
    }
    assert!(
        tk.iter()
            .filter(|r| r.t_s >= departed.0)
            .all(|r| r.mode == 1 || r.mode == 2)
    );
    // Ends at rest at the stop's rest pose.
    let s = &p.stops[index];
    let rest = cable_kinematics(&p.robot, &cspr_core::Motion::rest(s.rest));
    let last = tk.last().unwrap();
    for j in 0..n {
        assert_eq!(
            last.counts[j],
            p.winches[j].counts(rest.length_m[j]).unwrap()
        );
        assert_eq!(last.fb_position[j], last.counts[j]);
    }
    let motion_end = tk.iter().rfind(|r| r.mode != 2).unwrap();
    assert!((motion_end.t_s - (s.depart_s + s.duration_s)).abs() < 1.0 / RATE + 1e-9);
    // The motion as commanded, main until the departure and then the stop,
    // verifies (inverse dynamics, positive tensions, winch limits).
    let as_run = Piecewise::new(vec![
        Piece {
            kind: "plan".into(),
            trajectory: p.main.clone(),
            local_start_s: 0.0,
            duration_s: s.depart_s,
        },
        Piece {
            kind: "stop".into(),
            trajectory: s.trajectory.clone(),
            local_start_s: 0.0,
            duration_s: s.duration_s,
        },
    ])
    .unwrap();
    let opts = VerifyOptions {
        sample_rate_hz: loaded().doc.sample_rate_hz,
        min_tension_n: loaded().doc.min_tension_n,
    };
    let v =
        supervisor::verify_with_winches(&p.robot, &p.winches, &as_run, &opts, "as run").unwrap();
    assert!(v.feasible);
}

#[test]
fn a_wait_limit_below_the_longest_gap_is_refused_naming_the_gap() {
    let longest = program().longest_stop_wait();
    let stops = StopOptions {
        max_wait_s: 0.5 * longest.wait_s,
        ..StopOptions::default()
    };
    let e = session::prepare(loaded(), &stops).unwrap_err();
    match &e {
        SessionError::Refused(Refusal::StopWait {
            from_s,
            to_s,
            wait_s,
            max_wait_s,
            ..
        }) => {
            assert!(*wait_s > *max_wait_s);
            assert!((to_s - from_s - wait_s).abs() < 1e-9);
            // The first gap longer than the limit: at most the longest one.
            assert!(*wait_s <= longest.wait_s + 1e-9);
        }
        e => panic!("{e}"),
    }
    assert_eq!(e.exit_code(), 3);
    let msg = e.to_string();
    assert!(
        msg.contains("no verified stop to rest departs between")
            && msg.contains("--max-stop-wait-s"),
        "{msg}"
    );
}
