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
//! instead of jumping), and `max_misses` misses within `miss_window_s`
//! request a stop.

use crate::clock::Clock;
use crate::log::{Event, LogTx, Record, StopReason, TickRecord};
use crate::program::Program;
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
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            rate_hz: 500.0,
            max_misses: 10,
            miss_window_s: 1.0,
            ack_timeout_s: 0.1,
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// The main trajectory ran to its end at rest.
    Completed,
    /// Stopped at rest on a signal.
    StoppedOnRequest(StopReason),
    /// Stopped at rest on a fault (drive fault, deadline misses, missing acks).
    StoppedOnFault(StopReason),
    /// The link is gone: nothing more could be commanded.
    LinkLost {
        error: LinkError,
        t_s: f64,
        during_stop: bool,
    },
}

impl Outcome {
    /// Exit status of `cspr run`: 0 completed, 4 stopped on request, 5 aborted on fault.
    pub fn exit_code(&self) -> u8 {
        match self {
            Outcome::Completed => 0,
            Outcome::StoppedOnRequest(_) => 4,
            Outcome::StoppedOnFault(_) | Outcome::LinkLost { .. } => 5,
        }
    }

    pub fn describe(&self) -> String {
        match self {
            Outcome::Completed => "completed: the plan ran to its end at rest".into(),
            Outcome::StoppedOnRequest(r) => {
                format!(
                    "stopped safely on request ({r}): the stop trajectory brought the robot to rest"
                )
            }
            Outcome::StoppedOnFault(r) => {
                format!("aborted on fault ({r}): the stop trajectory brought the robot to rest")
            }
            Outcome::LinkLost {
                error,
                t_s,
                during_stop,
            } => format!(
                "ALARM: aborted, link to the winches lost at t = {t_s:.3} s ({error}){}; \
                 nothing more could be commanded: check the robot",
                if *during_stop { " during a stop" } else { "" }
            ),
        }
    }
}

/// The end of a run.
#[derive(Debug, Clone)]
pub struct RunReport {
    pub outcome: Outcome,
    pub stats: TimingStats,
    /// Setpoints that did not fit into the link.
    pub send_dropped: u64,
    pub last_feedback: Feedback,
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

/// Run `program` to its end (or to rest after a stop) through `transport`.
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

    let mut stats = TimingStats::default();
    let mut fb = Feedback::new(n);
    let mut sp = Setpoint::zero(n);
    let mut misses = MissWindow {
        ticks: [0; 64],
        len: 0,
        head: 0,
    };
    let mut mode = Mode::Main;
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
    let outcome = loop {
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
            if misses.push(k, cfg.max_misses as usize, window_ticks) {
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
        let last = local_t >= end;
        sp.seq = seq;
        sp.flags = flags | if last { Setpoint::FINAL } else { 0 };
        let (motion, kin) = command(program, traj, local_t.min(end), &mut sp);
        if let Err(e) = transport.send(&sp) {
            if e == LinkError::Busy {
                send_dropped += 1;
                emit(&mut log, seq, t, Event::SendDropped);
            } else {
                emit(&mut log, seq, t, Event::LinkLost(e));
                break Outcome::LinkLost {
                    error: e,
                    t_s: t,
                    during_stop: mode != Mode::Main,
                };
            }
        }
        if let Err(e) = transport.poll(&mut fb) {
            emit(&mut log, seq, t, Event::LinkLost(e));
            break Outcome::LinkLost {
                error: e,
                t_s: t,
                during_stop: mode != Mode::Main,
            };
        }

        // Supervisor: runtime checks.
        if let Some(s) = stop_signal() {
            request = request.or(Some(StopReason::Signal(s)));
        }
        if let Some((cable, bits)) = fb.first_fault() {
            request = request.or(Some(StopReason::DriveFault { cable, bits }));
        }
        let unacked = seq.saturating_sub(fb.ack_seq);
        if unacked > ack_timeout_ticks {
            request = request.or(Some(StopReason::AckTimeout { ticks: unacked }));
        }
        if let (Some(reason), Mode::Main) = (request, mode) {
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
                mode: u8::from(flags != 0),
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
            r.rate_mps[..n].copy_from_slice(&kin.rate_mps[..n]);
            l.push(Record::Tick(r));
        }

        if last {
            emit(&mut log, seq, t, Event::AtRest);
            break match mode {
                Mode::Main => {
                    emit(&mut log, seq, t, Event::Completed);
                    Outcome::Completed
                }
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
        }
    };
    RunReport {
        outcome,
        stats,
        send_dropped,
        last_feedback: fb,
    }
}
