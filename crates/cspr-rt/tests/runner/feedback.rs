//! Feedback on a stepped clock with simulated winches: a winch that
//! silently stops moving (it keeps acknowledging, no fault bit) is a
//! following error; the stop brings the others to rest, and the stalled
//! winch, off its rest length, makes the run end in an alarm (exit 6)
//! naming it. Without the following check the rest check alone catches it.

use super::{RATE, cfg, program, sim};
use crate::support::{self, events, ticks};
use cspr_rt::clock::SteppedClock;
use cspr_rt::log::{Event, StopReason};
use cspr_rt::rest::Unconfirmed;
use cspr_rt::runner::{Outcome, Rest};
use cspr_rt::transport::sim::SimFaults;

const STALL_SEQ: u32 = 600;

fn stalled(cable: usize) -> SimFaults {
    SimFaults {
        stall_at: Some((STALL_SEQ, cable)),
        ..SimFaults::default()
    }
}

#[test]
fn a_silent_stall_is_a_following_error_and_rest_is_not_confirmed() {
    let p = program();
    let mut clock = SteppedClock::new(vec![], 0);
    let (r, rec) = support::run_logged(p, &cfg(), &mut clock, &mut sim(p, stalled(3)), None);
    let e = match r.outcome {
        Outcome::StoppedOnFault(StopReason::FollowingError(e)) => e,
        o => panic!("{o:?}"),
    };
    assert_eq!(e.cable, 3);
    assert!(e.error_m > e.window_m && e.for_s >= 0.05 - 1e-9, "{e:?}");
    let ev = events(&rec);
    let (requested_at, _) = support::timed_events(&rec)
        .into_iter()
        .find(|(_, e)| matches!(e, Event::StopRequested(_)))
        .unwrap();
    // Found within a fraction of a second of the stall.
    let stall_t = f64::from(STALL_SEQ - 1) / RATE;
    assert!(
        requested_at > stall_t && requested_at < stall_t + 0.5,
        "{requested_at}"
    );
    assert!(
        ev.iter()
            .any(|e| matches!(e, Event::FollowingError(f) if f.cable == 3))
    );
    assert!(ev.iter().any(|e| matches!(e, Event::StopDeparted { .. })));
    assert!(ev.iter().any(|e| matches!(e, Event::MotionEnded)));
    // The others reached rest; winch 3 is named with its offset.
    let s = match r.rest {
        Rest::NotConfirmed(s) => s,
        r => panic!("{r:?}"),
    };
    assert_eq!(s.unconfirmed[0], None);
    assert_eq!(s.unconfirmed[1], None);
    assert_eq!(s.unconfirmed[2], Some(Unconfirmed::Off));
    assert!(s.offset_m[2].abs() > 0.002, "{:?}", s.offset_m);
    let msg = r.describe();
    assert!(
        msg.starts_with("ALARM") && msg.contains("winch 3 at "),
        "{msg}"
    );
    assert_eq!(r.exit_code(), 6);
    assert!(matches!(ev.last(), Some(Event::RestAlarm(_))));
    // The wait is bounded: the rest timeout after the motion ended.
    let t = ticks(&rec);
    let held = t.iter().filter(|t| t.mode == 2).count() as f64;
    assert!(
        (held / RATE - cfg().rest.timeout_s).abs() <= 1.0 / RATE + 1e-9,
        "{held}"
    );
}

#[test]
fn without_a_following_window_the_rest_check_still_catches_a_stall() {
    let mut p = program().clone();
    for w in &mut p.winches {
        w.following_window_m = 10.0;
    }
    let mut clock = SteppedClock::new(vec![], 0);
    let (r, rec) = support::run_logged(&p, &cfg(), &mut clock, &mut sim(&p, stalled(1)), None);
    // The plan ran to its end, but winch 1 never got there.
    assert_eq!(r.outcome, Outcome::Completed);
    match r.rest {
        Rest::NotConfirmed(s) => {
            assert_eq!(s.unconfirmed[0], Some(Unconfirmed::Off));
            assert_eq!(s.unconfirmed[1..3], [None, None]);
        }
        r => panic!("{r:?}"),
    }
    assert_eq!(r.exit_code(), 6);
    assert!(!events(&rec).contains(&Event::Completed));
}

#[test]
fn sigint_stops_and_rest_is_confirmed_exit_4() {
    let p = program();
    let mut clock = SteppedClock::new(vec![], 0);
    let (r, rec) = support::run_logged(
        p,
        &cfg(),
        &mut clock,
        &mut sim(p, SimFaults::default()),
        Some(700),
    );
    assert_eq!(
        r.outcome,
        Outcome::StoppedOnRequest(StopReason::Signal(libc::SIGINT))
    );
    match r.rest {
        Rest::Confirmed {
            wait_s,
            max_offset_m,
        } => {
            assert!(
                (wait_s - cfg().rest.settle_s).abs() <= 1.0 / RATE + 1e-9,
                "{wait_s}"
            );
            assert!(max_offset_m < 1e-5, "{max_offset_m}");
        }
        r => panic!("{r:?}"),
    }
    assert_eq!(r.exit_code(), 4);
    assert!(matches!(
        events(&rec).last(),
        Some(Event::RestConfirmed { .. })
    ));
    assert!(
        r.describe().contains("rest confirmed by the drives"),
        "{}",
        r.describe()
    );
}
