//! Shared helpers: short verified programs built from in-memory specs.

#![allow(dead_code)]

use cspr_rt::clock::SteppedClock;
use cspr_rt::log::{self, Event, Record};
use cspr_rt::program::Program;
use cspr_rt::runner::{self, RunConfig, RunReport};
use cspr_rt::session::{self, Loaded, SessionError};
use cspr_rt::supervisor::StopOptions;
use cspr_rt::transport::sim::{SimFaults, SimTransport};
use serde_json::{Value, json};

/// A winch entry for the laval-3dof preset.
pub fn winch(max_speed_mps: f64) -> Value {
    json!({"drum_radius_m": 0.05, "counts_per_rev": 4096, "gear_ratio": 10,
           "home_length_m": 2.0, "max_speed_mps": max_speed_mps, "max_accel_mps2": 30.0})
}

/// A natural horizontal circle on laval-3dof (outside the static workspace
/// most of the time for radius ≥ 0.4 m).
pub fn circle_spec(radius_m: f64, cycles: f64, max_speed_mps: f64) -> Value {
    let w = winch(max_speed_mps);
    json!({"robot": {"preset": "laval-3dof", "winches": [w, w, w]},
           "trajectory": {"type": "periodic", "center": [0.0, 0.0, -1.2],
                          "circle": {"radius_m": radius_m}, "cycles": cycles},
           "sample_rate_hz": 500})
}

pub fn loaded(spec: &Value) -> Result<Loaded, SessionError> {
    let s = cspr_plan::spec::validate(spec).expect("valid spec");
    let planned = cspr_plan::plan(&s, "test").expect("plans");
    session::from_doc(planned.plan, None)
}

/// Program for a 2-cycle circle of `radius_m` with stops every 100 ms.
pub fn program(radius_m: f64) -> Program {
    let l = loaded(&circle_spec(radius_m, 2.0, 3.0)).unwrap();
    session::prepare(&l, &StopOptions::default()).unwrap()
}

/// The repository's examples directory.
pub fn example(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name)
}

/// Plan an example spec file.
pub fn loaded_example(name: &str) -> Loaded {
    let text = std::fs::read_to_string(example(name)).unwrap();
    loaded(&serde_json::from_str(&text).unwrap()).unwrap()
}

/// Simulated winches for `p` at `counts`, stepped at `rate_hz`.
pub fn sim_at(p: &Program, counts: &[i32], rate_hz: f64, faults: SimFaults) -> SimTransport {
    let (speed, accel) = session::count_limits(&p.winches);
    SimTransport::new(
        &counts[..p.n_cables()],
        &speed,
        &accel,
        1.0 / rate_hz,
        faults,
    )
}

/// Run `p` on `transport` with a stepped clock, a SIGINT from the
/// `signal_at`-th signal poll on (if any); the report and every logged
/// record (none may be dropped).
pub fn run_logged(
    p: &Program,
    cfg: &RunConfig,
    clock: &mut SteppedClock,
    transport: &mut SimTransport,
    signal_at: Option<u64>,
) -> (RunReport, Vec<Record>) {
    let (mut tx, mut rx) = log::ring(1 << 16);
    let mut calls = 0u64;
    let report = runner::run(p, cfg, clock, transport, Some(&mut tx), || {
        calls += 1;
        signal_at.filter(|&k| calls >= k).map(|_| libc::SIGINT)
    });
    let mut records = Vec::new();
    while let Ok(r) = rx.pop() {
        records.push(r);
    }
    assert_eq!(tx.dropped, 0);
    (report, records)
}

/// The logged events with their times.
pub fn timed_events(records: &[Record]) -> Vec<(f64, Event)> {
    records
        .iter()
        .filter_map(|r| match r {
            Record::Event { t_s, event, .. } => Some((*t_s, *event)),
            _ => None,
        })
        .collect()
}

/// The logged events.
pub fn events(records: &[Record]) -> Vec<Event> {
    timed_events(records).into_iter().map(|(_, e)| e).collect()
}

/// The logged ticks.
pub fn ticks(records: &[Record]) -> Vec<log::TickRecord> {
    records
        .iter()
        .filter_map(|r| match r {
            Record::Tick(t) => Some(*t),
            _ => None,
        })
        .collect()
}
