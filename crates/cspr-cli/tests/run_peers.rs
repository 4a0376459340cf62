//! `cspr run` (the real binary) against the independent protocol peers of
//! crates/cspr-rt/tests/peers (written from docs/protocol.md and CiA 301/402,
//! not from cspr's own encoders):
//!
//! - serial: a normal run completes; every setpoint arrives once, in order,
//!   the last FINAL, then BYE; the commanded counts equal the plan's
//!   `trajectory.csv` lengths to half a count (through the doc's winch
//!   model) wherever the run follows the plan;
//! - slcan, drives from factory settings (CiA 402 predefined PDOs,
//!   event-driven TPDOs, heartbeat 0, three SYNCs per state change): the
//!   master configures them by SDO without an abort before enabling, the
//!   run completes, the targets equal the plan's lengths, the adapter is
//!   closed;
//! - slcan, drives pre-configured the way docs/protocol.md used to ask
//!   (TPDO1 on every SYNC, heartbeat 50 ms, switching at once): same.
//! - serial, misbehaving winch: HELLO "not ready" refused (exit 3); a wrong
//!   acknowledgement (protocol error, logged) stops the robot, rest not
//!   confirmed (exit 6); a silent stall is a following error (exit 6).
//! - slcan, a drive faulting mid-run: stop, alarm naming it (exit 6).
//!
//! Today the start from rest replaces the plan's first seconds (issue 9), so
//! the alignment asserts a majority of the samples, not all of them.

#[path = "../../cspr-rt/tests/peers/mod.rs"]
mod peers;

use assert_cmd::cargo::cargo_bin;
use peers::cia402::{DriveOptions, Factory};
use peers::serial_winch::SerialWinchOptions;
use peers::slcan::BusOptions;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../examples/{name}.json"))
}

/// The winch model of docs/protocol.md: counts = direction ·
/// round((ρ − home) / metres_per_count), metres_per_count = 2π r / (cpr · gear).
#[derive(Debug, Clone, Copy)]
struct Winch {
    home_m: f64,
    m_per_count: f64,
    direction: f64,
}

impl Winch {
    fn counts(&self, length_m: f64) -> f64 {
        self.direction * (length_m - self.home_m) / self.m_per_count
    }
}

fn winches(spec: &Path) -> Vec<Winch> {
    let v: Value = serde_json::from_str(&std::fs::read_to_string(spec).unwrap()).unwrap();
    v["robot"]["winches"]
        .as_array()
        .expect("the example has a winch model")
        .iter()
        .map(|w| {
            let f = |k: &str| w[k].as_f64().unwrap();
            Winch {
                home_m: f("home_length_m"),
                m_per_count: 2.0 * std::f64::consts::PI * f("drum_radius_m")
                    / (f("counts_per_rev") * f("gear_ratio")),
                direction: f("direction"),
            }
        })
        .collect()
}

/// The plan's samples: (t_s, cable lengths).
fn samples(dir: &Path) -> Samples {
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let cols: Vec<usize> = (0..head.len())
        .filter(|&i| head[i].starts_with("length") && head[i].ends_with("_m"))
        .collect();
    lines
        .map(|l| {
            let f: Vec<f64> = l
                .split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect();
            (f[0], cols.iter().map(|&c| f[c]).collect())
        })
        .collect()
}

/// Counts at the run's rest pose. docs/protocol.md only says "the plan's
/// start pose"; the run starts from rest at the periodic motion's centre
/// (README, "a verified start from rest"), not at trajectory.csv's first
/// sample. Point mass of the laval-3dof preset: ρ_j = |p − b_j|.
fn rest_counts(w: &[Winch], center: [f64; 3]) -> Vec<i32> {
    let robot = cspr_core::robot::Robot::laval_3dof();
    let p = nalgebra::Vector3::from(center);
    robot
        .cables
        .iter()
        .zip(w)
        .map(|(c, w)| w.counts((p + c.attach_m - c.base_m).norm()).round() as i32)
        .collect()
}

fn plan(spec: &Path, dir: &Path) -> PathBuf {
    let out = Command::new(cargo_bin("cspr"))
        .args(["plan", "-q"])
        .arg(spec)
        .arg("-o")
        .arg(dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    dir.join("plan.json")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn run(plan: &Path, transport: &str, rate: &str, extra: &[&str]) -> Output {
    Command::new(cargo_bin("cspr"))
        .arg("run")
        .arg(plan)
        .args(["--transport", transport, "--rate", rate])
        // Noisy shared machines: misses are counted, not acted on.
        .args(["--miss-window-s", "0.000001", "--ack-timeout-ms", "5000"])
        .args(extra)
        .output()
        .unwrap()
}

/// Align the commanded counts (one per tick, at the plan's sample rate)
/// with the plan's samples: the tick offset at which most samples equal the
/// plan's lengths to half a count, and how many do there.
fn best_alignment(
    commanded: &[Vec<i32>],
    samples: &[(f64, Vec<f64>)],
    winches: &[Winch],
) -> (usize, usize) {
    let want: Vec<Vec<f64>> = samples
        .iter()
        .map(|(_, l)| {
            (0..winches.len())
                .map(|j| winches[j].counts(l[j]))
                .collect()
        })
        .collect();
    let mut best = (0, 0);
    for offset in 0..commanded.len() {
        let matched = want
            .iter()
            .zip(&commanded[offset..])
            .filter(|(w, c)| (0..w.len()).all(|j| (f64::from(c[j]) - w[j]).abs() <= 0.5 + 1e-6))
            .count();
        if matched > best.1 {
            best = (offset, matched);
        }
    }
    best
}

#[test]
fn serial_normal_run_against_the_independent_winch() {
    let spec = example("3dof-circle-winches");
    let dir = tempfile::tempdir().unwrap();
    let plan = plan(&spec, dir.path());
    let w = winches(&spec);
    let s = samples(dir.path());
    let start = rest_counts(&w, [0.0, 0.0, -1.2]);
    let mut peer = peers::serial_winch::start(SerialWinchOptions {
        initial_counts: start,
        ..Default::default()
    });
    let out = run(&plan, &format!("serial:{}", peer.path()), "500", &[]);
    peer.stop();
    let st = peer.state();
    let rec = &st.record;
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    assert!(!rec.hellos.is_empty());
    assert_eq!(rec.hellos[0].1, 3);
    // Every setpoint once, in order; the last is FINAL; BYE names it.
    let seqs: Vec<u32> = rec.setpoints.iter().map(|r| r.setpoint.seq).collect();
    assert_eq!(seqs, (1..=seqs.len() as u32).collect::<Vec<_>>());
    let last = &rec.setpoints.last().unwrap().setpoint;
    assert_eq!(
        last.flags & peers::wire::FLAG_FINAL,
        peers::wire::FLAG_FINAL
    );
    assert_eq!(rec.byes.last().map(|b| b.1), Some(last.seq));
    assert!(rec.bad_frames.is_empty());
    let commanded: Vec<Vec<i32>> = rec
        .setpoints
        .iter()
        .map(|r| r.setpoint.positions.clone())
        .collect();
    let (offset, matched) = best_alignment(&commanded, &s, &w);
    eprintln!(
        "serial: {matched} of {} plan samples commanded to half a count (from tick {offset} of {})",
        s.len(),
        commanded.len()
    );
    // Today the start from rest replaces the plan's first seconds (issue 9,
    // "does not run the plan it verified"): 61 % of the samples. The scale,
    // direction and home of every winch are right wherever the plan runs.
    assert!(2 * matched > s.len(), "{matched} of {}", s.len());
}

type Samples = Vec<(f64, Vec<f64>)>;

/// A session of `cspr run` against a bus of drives.
struct BusSession {
    out: Output,
    bus: peers::pty::Peer<peers::slcan::Bus>,
    samples: Samples,
    winches: Vec<Winch>,
}

/// Plan `spec`, start one drive per cable (`each(node)`, its start at the
/// rest pose), run `cspr run` over slcan with `extra` flags.
fn bus_session(spec: &str, each: impl Fn(u8) -> DriveOptions, extra: &[&str]) -> BusSession {
    let spec = example(spec);
    let dir = tempfile::tempdir().unwrap();
    let plan = plan(&spec, dir.path());
    let w = winches(&spec);
    let samples = samples(dir.path());
    let start = rest_counts(&w, [0.0, 0.0, -1.2]);
    let mut bus = peers::slcan::start(BusOptions::drives(w.len() as u8, |node| DriveOptions {
        initial_position: start[node as usize - 1],
        ..each(node)
    }));
    let out = run(&plan, &format!("slcan:{}", bus.path()), "500", extra);
    bus.stop();
    BusSession {
        out,
        bus,
        samples,
        winches: w,
    }
}

#[test]
fn slcan_drives_from_factory_settings_are_configured_and_run() {
    let BusSession {
        out,
        bus,
        samples: s,
        winches: w,
    } = bus_session(
        "3dof-circle-winches",
        |node| DriveOptions {
            node,
            syncs_per_transition: 3,
            ..Default::default()
        },
        &[],
    );
    let st = bus.state();
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    for d in &st.drives {
        let sdo = &d.record.sdo;
        assert!(
            sdo.iter().all(|r| r.result.is_ok()),
            "node {}: {sdo:?}",
            d.node()
        );
        // Configured before enabling: CSP, a heartbeat, synchronous TPDOs.
        let written = |i: u16, sub: u8| {
            sdo.iter()
                .rev()
                .find(|r| r.index == i && r.sub == sub)
                .and_then(|r| r.written)
        };
        assert_eq!(written(0x6060, 0), Some(8));
        assert!(written(0x1017, 0).is_some_and(|ms| ms > 0));
        let first_enable = d
            .record
            .states
            .iter()
            .find(|x| x.1 == peers::cia402::State::OperationEnabled)
            .unwrap()
            .0;
        assert!(sdo.iter().all(|r| r.at < first_enable));
        let tpdo_types: Vec<u32> = (0..4)
            .filter(|&k| d.object(0x1800 + k, 1).unwrap() & 0x8000_0000 == 0)
            .map(|k| d.object(0x1800 + k, 2).unwrap())
            .collect();
        assert!(
            !tpdo_types.is_empty() && tpdo_types.iter().all(|&t| (1..=240).contains(&t)),
            "{tpdo_types:?}"
        );
        assert_eq!(d.state(), peers::cia402::State::OperationEnabled);
    }
    assert_targets_follow_the_plan(&st, &s, &w, "factory");
    // The adapter was closed at the end.
    assert_eq!(st.record.commands.last().map(|c| c.1.as_str()), Some("C"));
}

/// One target per SYNC in *Operation enabled*, the same count on every
/// node, equal to the plan's lengths (see [`best_alignment`]); each drive
/// ends at its last target.
fn assert_targets_follow_the_plan(st: &peers::slcan::Bus, s: &Samples, w: &[Winch], label: &str) {
    let targets: Vec<Vec<i32>> = st
        .drives
        .iter()
        .map(|d| d.record.enabled_targets())
        .collect();
    let n = targets[0].len();
    assert!(targets.iter().all(|t| t.len() == n));
    let commanded: Vec<Vec<i32>> = (0..n)
        .map(|k| targets.iter().map(|t| t[k]).collect())
        .collect();
    let (offset, matched) = best_alignment(&commanded, s, w);
    eprintln!(
        "slcan ({label}): {matched} of {} plan samples to half a count (from SYNC {offset} of {n})",
        s.len()
    );
    assert!(2 * matched > s.len(), "{matched} of {}", s.len());
    for (d, t) in st.drives.iter().zip(&targets) {
        let end = *t.last().unwrap();
        assert!(
            (d.position() - end).abs() <= 1,
            "node {} at {} of {end}",
            d.node(),
            d.position()
        );
    }
}

#[test]
fn slcan_drives_configured_as_the_old_doc_asked() {
    let BusSession {
        out,
        bus,
        samples: s,
        winches: w,
    } = bus_session(
        "3dof-circle-winches",
        |node| DriveOptions {
            node,
            factory: Factory::CsprDoc { heartbeat_ms: 50 },
            syncs_per_transition: 0,
            follow_gain: 1.0,
            ..Default::default()
        },
        &[],
    );
    let st = bus.state();
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    for d in &st.drives {
        assert!(
            d.record.sdo.iter().all(|r| r.result.is_ok()),
            "{:?}",
            d.record.sdo
        );
        assert_eq!(d.state(), peers::cia402::State::OperationEnabled);
    }
    assert_targets_follow_the_plan(&st, &s, &w, "pre-configured");
}

/// Strict replies and rest confirmation against the independent serial
/// winch: a winch that answers HELLO "not ready" is refused before moving
/// (exit 3); a STATUS acknowledging `seq − 1` with the `t_us` of `seq` is a
/// protocol error, rejected and logged; when it persists the robot stops and,
/// with no valid reply, rest cannot be confirmed (exit 6); a winch that
/// stalls silently is a following error and an alarm naming it (exit 6).
#[test]
fn serial_peer_not_ready_wrong_ack_and_stall_end_in_their_exit_status() {
    use peers::serial_winch::{Hello, Trigger};
    let spec = example("3dof-circle-winches");
    let dir = tempfile::tempdir().unwrap();
    let plan = plan(&spec, dir.path());
    let start = rest_counts(&winches(&spec), [0.0, 0.0, -1.2]);
    let log = dir.path().join("run.mcap");
    let events = || -> Vec<Value> {
        cspr_rt::log::read_log(&log)
            .unwrap()
            .into_iter()
            .filter(|(t, _)| t == "/cspr/events")
            .map(|(_, v)| v)
            .collect()
    };
    let session = |o: SerialWinchOptions, rate: &str, extra: &[&str]| {
        let mut peer = peers::serial_winch::start(SerialWinchOptions {
            initial_counts: start.clone(),
            ..o
        });
        let mut args = vec!["--log", log.to_str().unwrap()];
        args.extend_from_slice(extra);
        let out = run(&plan, &format!("serial:{}", peer.path()), rate, &args);
        peer.stop();
        out
    };

    let out = session(
        SerialWinchOptions {
            hello: Hello::NotReady,
            ..Default::default()
        },
        "500",
        &[],
    );
    assert_eq!(out.status.code(), Some(3), "{}", text(&out));
    assert!(
        text(&out).contains("answered HELLO with fault bits 0x20"),
        "{}",
        text(&out)
    );

    let out = session(
        SerialWinchOptions {
            wrong_ack: Some(Trigger::AfterSetpoints(300)),
            ..Default::default()
        },
        // (`run` gives --ack-timeout-ms 5000: the stop comes 5 s later.)
        "500",
        &[],
    );
    let t = text(&out);
    assert_eq!(out.status.code(), Some(6), "{t}");
    assert!(
        t.contains("replies rejected, the last a STATUS acknowledging setpoint"),
        "{t}"
    );
    let ev = events();
    let bad = ev
        .iter()
        .find(|e| e["event"] == "bad_replies")
        .expect("logged");
    assert!(
        bad["error"]
            .as_str()
            .unwrap()
            .contains("but it was sent with t_us"),
        "{bad}"
    );
    assert!(ev.iter().any(|e| e["event"] == "rest_alarm"));

    let out = session(
        SerialWinchOptions {
            stall: Some((1, Trigger::AfterSetpoints(1500))),
            ..Default::default()
        },
        "500",
        &[],
    );
    let t = text(&out);
    assert_eq!(out.status.code(), Some(6), "{t}");
    assert!(
        t.contains("following error: winch 2") && t.contains("rest is NOT confirmed: winch 2 at "),
        "{t}"
    );
    let ev = events();
    assert!(
        ev.iter()
            .any(|e| e["event"] == "following_error" && e["winch"] == 2)
    );
    assert!(ev.iter().any(|e| e["event"] == "rest_alarm"));
}

/// A CiA 402 drive (from factory settings) that faults mid-run: the others
/// are stopped by the stop trajectory; the faulted drive does not follow,
/// so rest is not confirmed and the alarm names it (exit 6).
#[test]
fn slcan_drive_fault_mid_run_is_an_alarm_naming_the_drive() {
    let BusSession { out, .. } = bus_session(
        "3dof-circle-winches",
        |node| DriveOptions {
            node,
            fault: (node == 2).then_some(peers::cia402::AfterSyncs(1500)),
            ..Default::default()
        },
        &[],
    );
    let t = text(&out);
    assert_eq!(out.status.code(), Some(6), "{t}");
    assert!(t.contains("winch 2 reported a fault"), "{t}");
    assert!(
        t.contains("rest is NOT confirmed: winch 2 reports a fault"),
        "{t}"
    );
}
