//! Run logging: the tick path pushes fixed-size [`Record`]s into a
//! wait-free single-producer ring (`rtrb`); a writer thread drains it into
//! an MCAP file with JSON messages (Foxglove-readable). A full ring drops
//! the record and counts it; it never blocks the loop.
//!
//! Topics: `/cspr/command` (commanded lengths, rates, counts),
//! `/cspr/feedback` (acknowledged sequence, reported positions, faults),
//! `/cspr/timing` (deadline, lateness, compute time), `/cspr/events`
//! (supervisor events), `/cspr/summary` (one message at the end).

use crate::stats::TimingSummary;
use crate::transport::LinkError;
use cspr_core::robot::MAX_CABLES;
use serde_json::{Value, json};
use std::collections::BTreeMap;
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
        }
    }
}

/// A supervisor event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    Started,
    StopRequested(StopReason),
    /// Left the main trajectory onto stop `index`, departing at `depart_s`.
    StopDeparted {
        index: usize,
        depart_s: f64,
    },
    /// Stop requested past the last departure: the main trajectory ends at rest.
    StopByMainEnd,
    /// Came to rest.
    AtRest,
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
            Event::Started => json!({"event": "started"}),
            Event::StopRequested(r) => {
                json!({"event": "stop_requested", "reason": r.to_string(), "on_request": r.on_request()})
            }
            Event::StopDeparted { index, depart_s } => {
                json!({"event": "stop_departed", "stop_index": index, "depart_s": depart_s})
            }
            Event::StopByMainEnd => json!({"event": "stop_by_main_end"}),
            Event::AtRest => json!({"event": "at_rest"}),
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
    /// 0 main trajectory, 1 stop trajectory.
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
}

/// What the loop pushes.
#[derive(Debug, Clone, Copy, PartialEq)]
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
        json!({"seq": r.seq, "t_s": r.t_s, "mode": if r.mode == 0 { "main" } else { "stop" },
            "length_m": &r.length_m[..n], "rate_mps": &r.rate_mps[..n], "counts": &r.counts[..n]}),
        json!({"seq": r.seq, "ack_seq": r.ack_seq, "position_counts": &r.fb_position[..n], "faults": &r.fb_faults[..n]}),
        json!({"seq": r.seq, "deadline_ns": r.deadline_ns, "lateness_us": r.lateness_ns as f64 / 1e3,
            "compute_us": r.compute_ns as f64 / 1e3}),
    ]
}

type Channels = [u16; 5];

fn open(path: &Path) -> Result<(mcap::Writer<BufWriter<File>>, Channels), String> {
    let file = File::create(path).map_err(|e| format!("creating log {}: {e}", path.display()))?;
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .profile("")
        .library("cspr-rt")
        .create(BufWriter::new(file))
        .map_err(|e| format!("writing log {}: {e}", path.display()))?;
    let mut ids = [0u16; 5];
    for (i, topic) in TOPICS.iter().enumerate() {
        let s = serde_json::to_vec(&schema(topic)).unwrap_or_default();
        let sid = w
            .add_schema(&topic[1..].replace('/', "."), "jsonschema", &s)
            .map_err(|e| e.to_string())?;
        ids[i] = w
            .add_channel(sid, topic, "json", &BTreeMap::new())
            .map_err(|e| e.to_string())?;
    }
    Ok((w, ids))
}

fn write(
    w: &mut mcap::Writer<BufWriter<File>>,
    channel: u16,
    seq: &mut u32,
    time_ns: u64,
    v: &Value,
) -> Result<(), String> {
    *seq += 1;
    let data = serde_json::to_vec(v).map_err(|e| e.to_string())?;
    w.write_to_known_channel(
        &mcap::records::MessageHeader {
            channel_id: channel,
            sequence: *seq,
            log_time: time_ns,
            publish_time: time_ns,
        },
        &data,
    )
    .map_err(|e| e.to_string())
}

impl McapLog {
    /// Create the file and start the writer thread draining `consumer`.
    pub fn start(path: &Path, mut consumer: rtrb::Consumer<Record>) -> Result<McapLog, String> {
        let (mut w, ids) = open(path)?;
        let done = Arc::new(AtomicBool::new(false));
        let summary = Arc::new(Mutex::new(None::<Value>));
        let (d, s) = (done.clone(), summary.clone());
        let thread = std::thread::Builder::new()
            .name("cspr-log".into())
            .spawn(move || {
                let mut seq = 0u32;
                let mut last_ns = 0u64;
                let mut written = 0u64;
                loop {
                    let finished = d.load(Ordering::Acquire);
                    let mut any = false;
                    while let Ok(r) = consumer.pop() {
                        any = true;
                        written += 1;
                        match r {
                            Record::Tick(t) => {
                                last_ns = t.deadline_ns;
                                for (k, m) in tick_messages(&t).iter().enumerate() {
                                    write(&mut w, ids[k], &mut seq, t.deadline_ns, m)?;
                                }
                            }
                            Record::Event {
                                seq: tick,
                                t_s,
                                event,
                            } => {
                                let mut v = event.to_json();
                                v["seq"] = json!(tick);
                                v["t_s"] = json!(t_s);
                                write(&mut w, ids[3], &mut seq, last_ns, &v)?;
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
                    write(&mut w, ids[4], &mut seq, last_ns, &v)?;
                }
                w.finish().map_err(|e| e.to_string())?;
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
