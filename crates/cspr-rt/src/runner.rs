//! The fixed-rate loop. Tick `k` has the absolute deadline
//! `t₀ + k·P` on the clock and the trajectory time `k·P`: the plan is
//! evaluated in closed form at that time, cable lengths and rates are
//! computed (cspr-core kinematics) and converted to winch units, and the
//! setpoint is sent; then the winches' replies are taken in and the
//! supervisor's runtime checks run. Nothing here allocates, locks or
//! blocks (a counting-allocator test holds the loop to that).
//!
//! Deadline policy: a tick that wakes a whole period or more after its
//! deadline is a *miss*; the schedule is shifted by the whole periods lost
//! (the trajectory time stays tick-indexed, so the motion slows down
//! instead of jumping: after a late tick the rest of the motion comes
//! later by the skipped slots), and `max_misses` misses within
//! `miss_window_s` request a stop.
//!
//! Feedback: every acknowledgement is compared with its command
//! ([`crate::following`]: a winch out of its window for longer than its
//! time stops the robot), and when the commanded motion has come to rest
//! the loop holds the final position until the drives confirm rest
//! ([`crate::rest`], bounded). The exit status says both what ended the
//! motion and whether rest was confirmed ([`RunReport::exit_code`]).

use crate::clock::Clock;
use crate::following::FollowingMonitor;
use crate::log::{Event, LogTx, Record, StopReason, TickRecord};
use crate::program::Program;
use crate::rest::{RestCheck, RestOptions, RestState};
use crate::stats::TimingStats;
use crate::transport::{Feedback, LinkError, Setpoint, Transport};
use cspr_core::Motion;
use cspr_core::kinematics::{CableKinematics, cable_kinematics};
use cspr_core::robot::MAX_CABLES;
use cspr_core::trajectory::Trajectory;

/// Loop settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunConfig {
    pub rate_hz: f64,
    /// Misses within `miss_window_s` that request a stop.
    pub max_misses: u32,
    pub miss_window_s: f64,
    /// Missing acknowledgements for this long request a stop.
    pub ack_timeout_s: f64,
    /// How rest is confirmed at the end of the motion.
    pub rest: RestOptions,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            rate_hz: 500.0,
            max_misses: 10,
            miss_window_s: 1.0,
            ack_timeout_s: 0.1,
            rest: RestOptions::default(),
        }
    }
}

/// What ended the commanded motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// The main trajectory ran to its end.
    Completed,
    /// A stop on a signal brought the motion to rest.
    StoppedOnRequest(StopReason),
    /// A stop on a fault (drive fault, following error, deadline misses,
    /// missing acknowledgements) brought the motion to rest.
    StoppedOnFault(StopReason),
    /// The link is gone: nothing more could be commanded.
    LinkLost {
        error: LinkError,
        t_s: f64,
        during_stop: bool,
    },
}

impl Outcome {
    fn describe(&self) -> String {
        match self {
            Outcome::Completed => "completed: the plan ran to its end".into(),
            Outcome::StoppedOnRequest(r) => {
                format!("stopped safely on request ({r}): the stop trajectory ended")
            }
            Outcome::StoppedOnFault(r) => {
                format!("aborted on fault ({r}): the stop trajectory ended")
            }
            Outcome::LinkLost {
                error,
                t_s,
                during_stop,
            } => format!(
                "link to the winches lost at t = {t_s:.3} s ({error}){}; nothing more could be commanded",
                if *during_stop { " during a stop" } else { "" }
            ),
        }
    }
}

/// Whether the drives confirmed rest after the motion ended.
// One value per run, after the loop: its size (per-winch state for up to
// `MAX_CABLES` = 12 winches) costs nothing, and `Copy` keeps it plain.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rest {
    /// Every drive reported rest `wait_s` after the motion ended.
    Confirmed { wait_s: f64, max_offset_m: f64 },
    /// Not confirmed within the timeout (or the link was lost): why, per winch.
    NotConfirmed(RestState),
}

/// The end of a run.
#[derive(Debug, Clone)]
pub struct RunReport {
    pub outcome: Outcome,
    pub rest: Rest,
    pub stats: TimingStats,
    /// Setpoints that did not fit into the link.
    pub send_dropped: u64,
    pub last_feedback: Feedback,
}

impl RunReport {
    /// Exit status of `cspr run`: 0 completed and rest confirmed, 4 stopped
    /// on request and rest confirmed, 5 stopped on fault and rest
    /// confirmed, 6 alarm: rest not confirmed (whatever ended the motion).
    pub fn exit_code(&self) -> u8 {
        match (self.rest, self.outcome) {
            (Rest::NotConfirmed(_), _) | (_, Outcome::LinkLost { .. }) => 6,
            (Rest::Confirmed { .. }, Outcome::Completed) => 0,
            (Rest::Confirmed { .. }, Outcome::StoppedOnRequest(_)) => 4,
            (Rest::Confirmed { .. }, Outcome::StoppedOnFault(_)) => 5,
        }
    }

    pub fn describe(&self) -> String {
        let what = self.outcome.describe();
        match self.rest {
            Rest::Confirmed {
                wait_s,
                max_offset_m,
            } if !matches!(self.outcome, Outcome::LinkLost { .. }) => format!(
                "{what}; rest confirmed by the drives {:.0} ms later (largest offset {:.2} mm)",
                wait_s * 1e3,
                max_offset_m * 1e3
            ),
            Rest::NotConfirmed(r) if !matches!(self.outcome, Outcome::LinkLost { .. }) => {
                format!("ALARM: {what}, but rest is NOT confirmed: {r}; check the robot")
            }
            _ => format!("ALARM: {what}; rest is NOT confirmed: check the robot"),
        }
    }
}

/// Evaluate `traj` at `t_s` and fill `sp` with winch positions and rate
/// feed-forward: the whole per-tick computation (closed-form motion,
/// kinematics, unit conversion). Returns the commanded motion (for the
/// log's 3-D scene) and its cable kinematics.
#[inline]
pub fn command(
    program: &Program,
    traj: &dyn Trajectory,
    t_s: f64,
    sp: &mut Setpoint,
) -> (Motion, CableKinematics) {
    let motion = traj.motion(t_s);
    let kin = cable_kinematics(&program.robot, &motion);
    for (j, w) in program.winches.iter().enumerate() {
        // Ranges are checked before the run; saturate defensively.
        sp.position[j] =
            w.counts(kin.length_m[j])
                .unwrap_or(if kin.length_m[j] > w.home_length_m {
                    i32::MAX
                } else {
                    i32::MIN
                });
        sp.velocity[j] = w.counts_per_s(kin.rate_mps[j]);
    }
    sp.t_us = (t_s * 1e6).round() as u64;
    (motion, kin)
}

/// Where the loop is.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    Main,
    /// A stop is requested; the main trajectory plays on until stop
    /// `index` departs (the first departure with a verified stop).
    Pending {
        index: usize,
        reason: StopReason,
    },
    /// Requested past the last departure: finish the main trajectory.
    FinishMain {
        reason: StopReason,
    },
    Stopping {
        index: usize,
        reason: StopReason,
    },
}

/// A ring of the last `max_misses` miss tick numbers (fixed size).
#[derive(Debug, Clone, Copy)]
struct MissWindow {
    ticks: [u64; 64],
    len: usize,
    head: usize,
}

impl MissWindow {
    /// Record a miss at `tick`; true when `max` misses fall within `window` ticks.
    fn push(&mut self, tick: u64, max: usize, window: u64) -> bool {
        let max = max.clamp(1, self.ticks.len());
        self.ticks[self.head] = tick;
        self.head = (self.head + 1) % max;
        self.len = (self.len + 1).min(max);
        // The oldest of the last `max` misses.
        let oldest = self.ticks[self.head % max];
        self.len == max && tick - oldest < window
    }
}

/// Run `program` to its end (or to rest after a stop) through `transport`,
/// then wait for the drives to confirm rest.
///
/// `stop_signal` reports a pending SIGINT/SIGTERM (see [`crate::sys::stop_signal`]).
pub fn run<C: Clock, T: Transport + ?Sized>(
    program: &Program,
    cfg: &RunConfig,
    clock: &mut C,
    transport: &mut T,
    mut log: Option<&mut LogTx>,
    mut stop_signal: impl FnMut() -> Option<i32>,
) -> RunReport {
    let n = program.n_cables();
    let period_ns = (1e9 / cfg.rate_hz).round() as u64;
    let dt = period_ns as f64 * 1e-9;
    let main_end = program.main.duration_s();
    let ack_timeout_ticks = (cfg.ack_timeout_s / dt).ceil().max(1.0) as u32;
    let window_ticks = (cfg.miss_window_s / dt).ceil() as u64;
    let rest_timeout_ticks = (cfg.rest.timeout_s / dt).ceil() as u64;

    let mut stats = TimingStats::default();
    let mut fb = Feedback::new(n);
    let mut sp = Setpoint::zero(n);
    let mut misses = MissWindow {
        ticks: [0; 64],
        len: 0,
        head: 0,
    };
    let mut following = FollowingMonitor::new(&program.winches, dt);
    let mut following_logged = [false; MAX_CABLES];
    let mut rest = RestCheck::new(&program.winches, &cfg.rest, dt);
    // Rejected replies: seen so far, and when the last acknowledgement arrived.
    let mut bad_seen = 0u64;
    let mut bad_at_ack = 0u64;
    let mut last_ack = 0u32;
    let mut mode = Mode::Main;
    // Once the motion has ended: how, and the tick it ended at.
    let mut ended: Option<(Outcome, u64)> = None;
    let mut held = (
        program.main.motion(0.0),
        cable_kinematics(&program.robot, &program.main.motion(0.0)),
    );
    let mut send_dropped = 0u64;
    let mut shift_ns = 0u64;
    let t0 = clock.now_ns() + period_ns;
    let emit = |log: &mut Option<&mut LogTx>, seq: u32, t_s: f64, event: Event| {
        if let Some(l) = log.as_deref_mut() {
            l.push(Record::Event { seq, t_s, event });
        }
    };
    emit(
        &mut log,
        0,
        0.0,
        Event::Started {
            longest_stop_wait_s: program.longest_stop_wait().wait_s,
        },
    );

    let mut k: u64 = 0;
    let (outcome, rest_result) = loop {
        k += 1;
        let seq = k as u32;
        let deadline = t0 + k * period_ns + shift_ns;
        clock.sleep_until_ns(deadline);
        let woke = clock.now_ns();
        let late = woke.saturating_sub(deadline);
        let t = (k - 1) as f64 * dt;
        stats.ticks += 1;
        stats.lateness.record(late);
        let mut request: Option<StopReason> = None;
        if late >= period_ns {
            stats.deadline_misses += 1;
            shift_ns += late / period_ns * period_ns;
            emit(&mut log, seq, t, Event::DeadlineMiss { late_ns: late });
            if misses.push(k, cfg.max_misses as usize, window_ticks) && ended.is_none() {
                request = Some(StopReason::DeadlineMisses {
                    count: cfg.max_misses,
                });
            }
        }

        // Which trajectory plays now.
        if let Mode::Pending { index, reason } = mode
            && t >= program.stops[index].depart_s
        {
            mode = Mode::Stopping { index, reason };
            emit(
                &mut log,
                seq,
                t,
                Event::StopDeparted {
                    index,
                    depart_s: program.stops[index].depart_s,
                },
            );
        }
        let (traj, local_t, end, flags): (&dyn Trajectory, f64, f64, u8) = match mode {
            Mode::Stopping { index, .. } => {
                let s = &program.stops[index];
                (
                    &*s.trajectory,
                    t - s.depart_s,
                    s.duration_s,
                    Setpoint::STOPPING,
                )
            }
            Mode::FinishMain { .. } => (&*program.main, t, main_end, Setpoint::STOPPING),
            _ => (&*program.main, t, main_end, 0),
        };
        sp.seq = seq;
        let last = ended.is_none() && local_t >= end;
        if ended.is_none() {
            // The motion: evaluated in closed form at this tick.
            sp.flags = flags | if last { Setpoint::FINAL } else { 0 };
            held = command(program, traj, local_t.min(end), &mut sp);
        }
        // (After the motion ended: the final position again, flagged FINAL.)
        // The run's time on the tick grid (monotonic through stops).
        sp.t_us = (t * 1e6).round() as u64;
        following.commanded(seq, &sp.position);
        let (motion, kin) = held;
        if let Err(e) = transport.send(&sp) {
            if e == LinkError::Busy {
                // The winches miss this setpoint and will see a jump: a
                // fault (the robot is stopped; the stop's setpoints get
                // through once the winches read again, and rest is
                // confirmed from their feedback).
                send_dropped += 1;
                emit(&mut log, seq, t, Event::SendDropped);
                request = request.or(Some(StopReason::SetpointDropped { seq }));
            } else {
                emit(&mut log, seq, t, Event::LinkLost(e));
                break link_lost(e, t, mode != Mode::Main, &rest);
            }
        }
        if let Err(e) = transport.poll(&mut fb) {
            emit(&mut log, seq, t, Event::LinkLost(e));
            break link_lost(e, t, mode != Mode::Main, &rest);
        }
        if fb.bad_replies > bad_seen {
            bad_seen = fb.bad_replies;
            emit(
                &mut log,
                seq,
                t,
                Event::BadReplies {
                    total: bad_seen,
                    error: fb.last_error,
                },
            );
        }
        if fb.ack_seq != last_ack {
            last_ack = fb.ack_seq;
            bad_at_ack = fb.bad_replies;
        }

        // Supervisor: runtime checks.
        if let Some(e) = following.check(&fb, seq) {
            if !following_logged[e.cable - 1] {
                following_logged[e.cable - 1] = true;
                emit(&mut log, seq, t, Event::FollowingError(e));
            }
            request = request.or(Some(StopReason::FollowingError(e)));
        }
        if let Some(s) = stop_signal() {
            request = request.or(Some(StopReason::Signal(s)));
        }
        if let Some((cable, bits)) = fb.first_fault() {
            request = request.or(Some(StopReason::DriveFault { cable, bits }));
        }
        let unacked = seq.saturating_sub(fb.ack_seq);
        if unacked > ack_timeout_ticks {
            let rejected = fb.bad_replies - bad_at_ack;
            request = request.or(Some(match fb.last_error {
                Some(error) if rejected > 0 => StopReason::ProtocolErrors {
                    ticks: unacked,
                    count: rejected,
                    error,
                },
                _ => StopReason::AckTimeout { ticks: unacked },
            }));
        }
        if let (Some(reason), Mode::Main, None) = (request, mode, ended) {
            emit(&mut log, seq, t, Event::StopRequested(reason));
            // The first stop departing from the next tick on; until it
            // departs the main trajectory plays on (grid times without a
            // verified stop have none in the table).
            mode = match program.stop_after(t + dt) {
                Some(index) => {
                    let depart_s = program.stops[index].depart_s;
                    emit(
                        &mut log,
                        seq,
                        t,
                        Event::StopScheduled {
                            index,
                            depart_s,
                            wait_s: depart_s - t,
                        },
                    );
                    Mode::Pending { index, reason }
                }
                None => {
                    emit(&mut log, seq, t, Event::StopByMainEnd);
                    Mode::FinishMain { reason }
                }
            };
        }

        let compute = clock.now_ns().saturating_sub(woke);
        stats.compute.record(compute);
        if let Some(l) = log.as_deref_mut() {
            let mut r = TickRecord {
                seq,
                t_s: t,
                mode: if ended.is_some() {
                    2
                } else {
                    u8::from(flags != 0)
                },
                deadline_ns: deadline,
                lateness_ns: late,
                compute_ns: compute,
                n: n as u8,
                length_m: [0.0; MAX_CABLES],
                rate_mps: [0.0; MAX_CABLES],
                counts: sp.position,
                ack_seq: fb.ack_seq,
                fb_position: fb.position,
                fb_faults: fb.faults,
                motion,
            };
            r.length_m[..n].copy_from_slice(&kin.length_m[..n]);
            if ended.is_none() {
                r.rate_mps[..n].copy_from_slice(&kin.rate_mps[..n]);
            }
            l.push(Record::Tick(r));
        }

        if last {
            emit(&mut log, seq, t, Event::MotionEnded);
            let outcome = match mode {
                Mode::Main => Outcome::Completed,
                Mode::Pending { reason, .. }
                | Mode::FinishMain { reason }
                | Mode::Stopping { reason, .. } => {
                    if reason.on_request() {
                        Outcome::StoppedOnRequest(reason)
                    } else {
                        Outcome::StoppedOnFault(reason)
                    }
                }
            };
            ended = Some((outcome, k));
            rest.begin(&sp.position, seq);
            // The feed-forward of a motion at rest.
            sp.velocity = [0; MAX_CABLES];
        }
        if let Some((outcome, at)) = ended {
            if rest.update(&fb) {
                let r = rest.state();
                let wait_s = (k - at) as f64 * dt;
                let max_offset_m = r.max_offset_m();
                emit(
                    &mut log,
                    seq,
                    t,
                    Event::RestConfirmed {
                        wait_s,
                        max_offset_m,
                    },
                );
                if outcome == Outcome::Completed {
                    emit(&mut log, seq, t, Event::Completed);
                }
                break (
                    outcome,
                    Rest::Confirmed {
                        wait_s,
                        max_offset_m,
                    },
                );
            }
            if k - at >= rest_timeout_ticks {
                emit(&mut log, seq, t, Event::RestAlarm(*rest.state()));
                break (outcome, Rest::NotConfirmed(*rest.state()));
            }
        }
    };
    RunReport {
        outcome,
        rest: rest_result,
        stats,
        send_dropped,
        last_feedback: fb,
    }
}

/// The end of a run whose link failed: rest cannot be confirmed.
fn link_lost(error: LinkError, t_s: f64, during_stop: bool, rest: &RestCheck) -> (Outcome, Rest) {
    (
        Outcome::LinkLost {
            error,
            t_s,
            during_stop,
        },
        Rest::NotConfirmed(*rest.state()),
    )
}
