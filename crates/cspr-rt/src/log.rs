//! Run logging: the tick path pushes fixed-size [`Record`]s into a
//! wait-free single-producer ring (`rtrb`); a writer thread drains it into
//! an MCAP file with JSON messages (Foxglove-readable). A full ring drops
//! the record and counts it; it never blocks the loop.
//!
//! Topics: `/cspr/command` (commanded lengths, rates, counts),
//! `/cspr/feedback` (acknowledged sequence, reported positions, faults),
//! `/cspr/timing` (deadline, lateness, compute time), `/cspr/events`
//! (supervisor events), `/cspr/summary` (one message at the end); with a
//! [`LogScene`] also `/tf`, `/robot` and `/workspace`, the robot drawn as
//! in `trajectory.mcap` ([`cspr_plan::scene`], 30 Hz, off the tick path).

use crate::following::FollowingError;
use crate::program::Program;
use crate::rest::RestState;
use crate::stats::TimingSummary;
use crate::transport::{LinkError, ReplyError};
use cspr_core::Motion;
use cspr_core::dynamics::tensions;
use cspr_core::kinematics::cable_kinematics;
use cspr_core::robot::MAX_CABLES;
use cspr_core::robot::Robot;
use cspr_plan::foxglove::{Channel, McapJson, McapWriteError, Time};
use cspr_plan::recording::{SCENE_RATE_HZ, TOPIC_ROBOT, TOPIC_TF, TOPIC_WORKSPACE};
use cspr_plan::scene::{
    TensionScale, base_transform, platform_transform, robot_scene, static_scene,
};
use cspr_plan::view::View;
use serde_json::{Value, json};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

/// Why a stop was requested.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StopReason {
    /// SIGINT (2) or SIGTERM (15).
    Signal(i32),
    /// A winch (numbered from 1) reported fault bits.
    DriveFault { cable: usize, bits: u8 },
    /// `count` deadline misses within the policy window.
    DeadlineMisses { count: u32 },
    /// No acknowledgement for `ticks` ticks.
    AckTimeout { ticks: u32 },
    /// No acknowledgement for `ticks` ticks while `count` replies were
    /// rejected, the last for `error` (a protocol error that persists).
    ProtocolErrors {
        ticks: u32,
        count: u64,
        error: ReplyError,
    },
    /// A winch did not follow its command (see [`crate::following`]).
    FollowingError(FollowingError),
    /// Setpoint `seq` did not fit into the link and was dropped: the
    /// winches have not read for as long as the OS buffer and the send
    /// queue last (docs/protocol.md), and the next setpoint they read is a
    /// jump over the lost ones.
    SetpointDropped { seq: u32 },
}

impl StopReason {
    /// A stop on request (signal) rather than on a fault.
    pub fn on_request(&self) -> bool {
        matches!(self, StopReason::Signal(_))
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Signal(s) => write!(
                f,
                "{} received",
                match *s {
                    libc::SIGINT => "SIGINT",
                    libc::SIGTERM => "SIGTERM",
                    _ => "signal",
                }
            ),
            StopReason::DriveFault { cable, bits } => {
                write!(f, "winch {cable} reported a fault (bits {bits:#04x})")
            }
            StopReason::DeadlineMisses { count } => {
                write!(f, "{count} deadline misses within the policy window")
            }
            StopReason::AckTimeout { ticks } => {
                write!(f, "no acknowledgement from the winches for {ticks} ticks")
            }
            StopReason::ProtocolErrors {
                ticks,
                count,
                error,
            } => write!(
                f,
                "no valid acknowledgement for {ticks} ticks: {count} replies rejected, the last {error}"
            ),
            StopReason::FollowingError(e) => write!(
                f,
                "following error: winch {} was {:.1} mm off its command for {:.0} ms (window {:.1} mm)",
                e.cable,
                e.error_m * 1e3,
                e.for_s * 1e3,
                e.window_m * 1e3
            ),
            StopReason::SetpointDropped { seq } => write!(
                f,
                "setpoint {seq} did not fit into the link and was dropped (the winches are not reading)"
            ),
        }
    }
}

/// A supervisor event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// The loop starts; a stop request waits at most `longest_stop_wait_s`
    /// on the main trajectory for a stop to depart.
    Started {
        longest_stop_wait_s: f64,
    },
    StopRequested(StopReason),
    /// The requested stop `index` departs at `depart_s`, `wait_s` after the
    /// request; until then the main trajectory plays on.
    StopScheduled {
        index: usize,
        depart_s: f64,
        wait_s: f64,
    },
    /// Left the main trajectory onto stop `index`, departing at `depart_s`.
    StopDeparted {
        index: usize,
        depart_s: f64,
    },
    /// Stop requested past the last departure: the main trajectory ends at rest.
    StopByMainEnd,
    /// The commanded motion came to rest (the plan's end or a stop's):
    /// the wait for the drives to confirm rest begins.
    MotionEnded,
    /// Every drive reported rest (lengths within the tolerance, at
    /// standstill) `wait_s` after the motion ended.
    RestConfirmed {
        wait_s: f64,
        max_offset_m: f64,
    },
    /// Rest not confirmed (timeout, link lost): the winches and why.
    RestAlarm(RestState),
    /// A winch did not follow its command (logged once per winch).
    FollowingError(FollowingError),
    /// Replies were rejected since the last tick (`total` so far, the last for `error`).
    BadReplies {
        total: u64,
        error: Option<ReplyError>,
    },
    Completed,
    LinkLost(LinkError),
    DeadlineMiss {
        late_ns: u64,
    },
    /// A setpoint did not fit into the link and was dropped.
    SendDropped,
}

impl Event {
    fn to_json(self) -> Value {
        match self {
            Event::Started {
                longest_stop_wait_s,
            } => json!({"event": "started", "longest_stop_wait_s": longest_stop_wait_s}),
            Event::StopScheduled {
                index,
                depart_s,
                wait_s,
            } => json!({"event": "stop_scheduled", "stop_index": index, "depart_s": depart_s,
                        "wait_s": wait_s}),
            Event::StopRequested(r) => {
                json!({"event": "stop_requested", "reason": r.to_string(), "on_request": r.on_request()})
            }
            Event::StopDeparted { index, depart_s } => {
                json!({"event": "stop_departed", "stop_index": index, "depart_s": depart_s})
            }
            Event::StopByMainEnd => json!({"event": "stop_by_main_end"}),
            Event::MotionEnded => json!({"event": "motion_ended"}),
            Event::RestConfirmed {
                wait_s,
                max_offset_m,
            } => json!({"event": "rest_confirmed", "wait_s": wait_s, "max_offset_m": max_offset_m}),
            Event::RestAlarm(r) => {
                let n = r.n as usize;
                let winches: Vec<Value> = (0..n)
                    .map(|j| {
                        json!({"winch": j + 1, "confirmed": r.unconfirmed[j].is_none(),
                               "why": r.unconfirmed[j].map(|u| format!("{u:?}")),
                               "reported_m": r.reported_m[j], "offset_m": r.offset_m[j]})
                    })
                    .collect();
                json!({"event": "rest_alarm", "message": r.to_string(), "winches": winches})
            }
            Event::FollowingError(e) => json!({"event": "following_error", "winch": e.cable,
                "error_m": e.error_m, "window_m": e.window_m, "for_s": e.for_s}),
            Event::BadReplies { total, error } => json!({"event": "bad_replies", "total": total,
                "error": error.map(|e| e.to_string())}),
            Event::Completed => json!({"event": "completed"}),
            Event::LinkLost(e) => json!({"event": "link_lost", "error": e.to_string()}),
            Event::DeadlineMiss { late_ns } => {
                json!({"event": "deadline_miss", "late_us": late_ns as f64 / 1e3})
            }
            Event::SendDropped => json!({"event": "send_dropped"}),
        }
    }
}

/// One tick, as logged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickRecord {
    pub seq: u32,
    pub t_s: f64,
    /// 0 main trajectory, 1 stop trajectory, 2 holding the final position
    /// while rest is confirmed.
    pub mode: u8,
    pub deadline_ns: u64,
    pub lateness_ns: u64,
    pub compute_ns: u64,
    pub n: u8,
    pub length_m: [f64; MAX_CABLES],
    pub rate_mps: [f64; MAX_CABLES],
    pub counts: [i32; MAX_CABLES],
    pub ack_seq: u32,
    pub fb_position: [i32; MAX_CABLES],
    pub fb_faults: [u8; MAX_CABLES],
    /// The commanded motion (drawn in the 3-D scene by the writer thread).
    pub motion: Motion,
}

/// What the loop pushes.
#[derive(Debug, Clone, Copy, PartialEq)]
// Fixed-size records in a preallocated ring: boxing the large variant
// would allocate on the tick path.
#[allow(clippy::large_enum_variant)]
pub enum Record {
    Tick(TickRecord),
    Event { seq: u32, t_s: f64, event: Event },
}

/// The loop's end of the ring.
#[derive(Debug)]
pub struct LogTx {
    producer: rtrb::Producer<Record>,
    pub dropped: u64,
}

impl LogTx {
    /// Push without blocking; a full ring drops the record and counts it.
    #[inline]
    pub fn push(&mut self, r: Record) {
        if self.producer.push(r).is_err() {
            self.dropped += 1;
        }
    }
}

/// A ring with no writer (tests, benches): records are discarded by the caller.
pub fn ring(capacity: usize) -> (LogTx, rtrb::Consumer<Record>) {
    let (producer, consumer) = rtrb::RingBuffer::new(capacity);
    (
        LogTx {
            producer,
            dropped: 0,
        },
        consumer,
    )
}

/// The writer thread and its MCAP file.
#[derive(Debug)]
pub struct McapLog {
    done: Arc<AtomicBool>,
    summary: Arc<Mutex<Option<Value>>>,
    thread: Option<JoinHandle<Result<u64, String>>>,
    pub path: PathBuf,
}

const TOPICS: [&str; 5] = [
    "/cspr/command",
    "/cspr/feedback",
    "/cspr/timing",
    "/cspr/events",
    "/cspr/summary",
];

fn schema(topic: &str) -> Value {
    let num = json!({"type": "number"});
    let arr = json!({"type": "array", "items": {"type": "number"}});
    let props = match topic {
        "/cspr/command" => {
            json!({"seq": num, "t_s": num, "mode": {"type": "string"}, "length_m": arr, "rate_mps": arr, "counts": arr})
        }
        "/cspr/feedback" => {
            json!({"seq": num, "ack_seq": num, "position_counts": arr, "faults": arr})
        }
        "/cspr/timing" => {
            json!({"seq": num, "deadline_ns": num, "lateness_us": num, "compute_us": num})
        }
        "/cspr/events" => json!({"event": {"type": "string"}, "seq": num, "t_s": num}),
        _ => json!({}),
    };
    json!({"type": "object", "properties": props})
}

fn tick_messages(r: &TickRecord) -> [Value; 3] {
    let n = r.n as usize;
    [
        json!({"seq": r.seq, "t_s": r.t_s, "mode": match r.mode { 0 => "main", 1 => "stop", _ => "rest" },
            "length_m": &r.length_m[..n], "rate_mps": &r.rate_mps[..n], "counts": &r.counts[..n]}),
        json!({"seq": r.seq, "ack_seq": r.ack_seq, "position_counts": &r.fb_position[..n], "faults": &r.fb_faults[..n]}),
        json!({"seq": r.seq, "deadline_ns": r.deadline_ns, "lateness_us": r.lateness_ns as f64 / 1e3,
            "compute_us": r.compute_ns as f64 / 1e3}),
    ]
}

/// The 3-D view a run log draws (`/tf`, `/robot`, `/workspace`, as in
/// `trajectory.mcap`): the robot, and the overlays of the main trajectory.
#[derive(Debug)]
pub struct LogScene {
    robot: Robot,
    view: View,
    scale: TensionScale,
}

impl LogScene {
    /// The scene of `program` (traces the static workspace: call before the loop).
    pub fn new(program: &Program) -> LogScene {
        LogScene {
            robot: program.robot.clone(),
            view: View::new(&program.robot, &*program.main, Vec::new()),
            scale: TensionScale::for_robot(&program.robot, 0.0),
        }
    }
}

/// The MCAP file and its channels, owned by the writer thread.
struct LogWriter {
    mcap: McapJson<BufWriter<File>>,
    /// [`TOPICS`], in order.
    ids: [Channel; 5],
    /// The scene, its channels `/tf`, `/robot`, `/workspace`, the next scene time.
    scene: Option<(LogScene, [Channel; 3], Option<u64>)>,
}

impl LogWriter {
    fn open(path: &Path, scene: Option<LogScene>) -> Result<LogWriter, McapWriteError> {
        let file = File::create(path).map_err(mcap::McapError::Io)?;
        let mut mcap = McapJson::new(BufWriter::new(file))?;
        let mut ids = Vec::new();
        for topic in TOPICS {
            let schema = schema(topic).to_string();
            ids.push(mcap.channel(topic, &topic[1..].replace('/', "."), &schema)?);
        }
        let scene = match scene {
            Some(s) => Some((
                s,
                [
                    mcap.transform_channel(TOPIC_TF)?,
                    mcap.scene_channel(TOPIC_ROBOT)?,
                    mcap.scene_channel(TOPIC_WORKSPACE)?,
                ],
                None,
            )),
            None => None,
        };
        Ok(LogWriter {
            mcap,
            ids: [ids[0], ids[1], ids[2], ids[3], ids[4]],
            scene,
        })
    }

    fn tick(&mut self, r: &TickRecord) -> Result<(), McapWriteError> {
        let time = Time::from_nanos(r.deadline_ns);
        for (k, m) in tick_messages(r).iter().enumerate() {
            self.mcap.log(self.ids[k], time, m)?;
        }
        let Some((scene, [tf, robot, workspace], next)) = &mut self.scene else {
            return Ok(());
        };
        if next.is_none() {
            // The overlays and the static transform, once, at the first tick.
            self.mcap
                .log(*tf, time, &base_transform(&scene.robot, time))?;
            self.mcap.log(
                *workspace,
                time,
                &static_scene(&scene.robot, &scene.view, time),
            )?;
        }
        if next.is_none_or(|n| r.deadline_ns >= n) {
            // On a fixed 30 Hz grid from the first tick (no drift to the tick grid).
            *next = Some(next.unwrap_or(r.deadline_ns) + (1e9 / SCENE_RATE_HZ) as u64);
            let m = &r.motion;
            let kin = cable_kinematics(&scene.robot, m);
            let f = tensions(&scene.robot, &kin, m).ok();
            let n = kin.n;
            self.mcap
                .log(*tf, time, &platform_transform(&m.pose, time))?;
            let update = robot_scene(
                &scene.robot,
                &m.pose.position_m,
                &kin,
                f.as_ref().map(|f| &f.tension_n[..n]),
                &scene.scale,
                time,
            );
            self.mcap.log(*robot, time, &update)?;
        }
        Ok(())
    }
}

impl McapLog {
    /// Create the file and start the writer thread draining `consumer`;
    /// with `scene`, the log also draws the robot for Foxglove's 3-D panel.
    pub fn start(
        path: &Path,
        mut consumer: rtrb::Consumer<Record>,
        scene: Option<LogScene>,
    ) -> Result<McapLog, String> {
        let err = |e: McapWriteError| format!("writing log {}: {e}", path.display());
        let mut w = LogWriter::open(path, scene).map_err(err)?;
        let done = Arc::new(AtomicBool::new(false));
        let summary = Arc::new(Mutex::new(None::<Value>));
        let (d, s) = (done.clone(), summary.clone());
        let thread = std::thread::Builder::new()
            .name("cspr-log".into())
            .spawn(move || {
                let mut last = Time::default();
                let mut written = 0u64;
                loop {
                    let finished = d.load(Ordering::Acquire);
                    let mut any = false;
                    while let Ok(r) = consumer.pop() {
                        any = true;
                        written += 1;
                        match r {
                            Record::Tick(t) => {
                                last = Time::from_nanos(t.deadline_ns);
                                w.tick(&t).map_err(|e| e.to_string())?;
                            }
                            Record::Event {
                                seq: tick,
                                t_s,
                                event,
                            } => {
                                let mut v = event.to_json();
                                v["seq"] = json!(tick);
                                v["t_s"] = json!(t_s);
                                w.mcap.log(w.ids[3], last, &v).map_err(|e| e.to_string())?;
                            }
                        }
                    }
                    if finished && !any {
                        break;
                    }
                    if !any {
                        std::thread::sleep(std::time::Duration::from_millis(2));
                    }
                }
                if let Some(v) = s.lock().map_err(|e| e.to_string())?.take() {
                    w.mcap.log(w.ids[4], last, &v).map_err(|e| e.to_string())?;
                }
                w.mcap.finish().map_err(|e| e.to_string())?;
                Ok(written)
            })
            .map_err(|e| format!("starting the log writer: {e}"))?;
        Ok(McapLog {
            done,
            summary,
            thread: Some(thread),
            path: path.to_path_buf(),
        })
    }

    /// Write the end-of-run summary, drain the ring and close the file.
    pub fn finish(
        mut self,
        outcome: &str,
        timing: &TimingSummary,
        dropped: u64,
    ) -> Result<u64, String> {
        if let Ok(mut s) = self.summary.lock() {
            *s =
                Some(json!({"outcome": outcome, "timing": timing, "log_records_dropped": dropped}));
        }
        self.done.store(true, Ordering::Release);
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(r)) => r.map_err(|e| format!("writing log {}: {e}", self.path.display())),
            Some(Err(_)) => Err("the log writer thread panicked".into()),
            None => Ok(0),
        }
    }
}

/// Read back an MCAP log: `(topic, JSON message)` in file order (for tests and tools).
pub fn read_log(path: &Path) -> Result<Vec<(String, Value)>, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("reading {}: {e}", path.display()))?;
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(&bytes).map_err(|e| e.to_string())? {
        let m = m.map_err(|e| e.to_string())?;
        let v: Value = serde_json::from_slice(&m.data).map_err(|e| e.to_string())?;
        out.push((m.channel.topic.clone(), v));
    }
    Ok(out)
}
