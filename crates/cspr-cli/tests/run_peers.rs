//! `cspr run` (the real binary) against the independent protocol peers of
//! crates/cspr-rt/tests/peers (written from docs/protocol.md and CiA 301/402,
//! not from cspr's own encoders):
//!
//! - serial: a normal run completes; every setpoint arrives once, in order,
//!   the last FINAL, then BYE; the commanded counts contain the plan's
//!   `trajectory.csv` lengths to half a count (through the doc's winch
//!   model), sample for sample, between a lead-in and a lead-out;
//! - slcan, drives from factory settings (CiA 402 predefined PDOs,
//!   event-driven TPDOs, heartbeat 0, three SYNCs per state change): the
//!   master configures them by SDO without an abort before enabling, the
//!   run completes, the targets equal the plan's lengths, the adapter is
//!   closed;
//! - slcan, drives pre-configured the way docs/protocol.md used to ask
//!   (TPDO1 on every SYNC, heartbeat 50 ms, switching at once): same;
//! - the bus budget measured on the bus by the peer: eight drives at 250 Hz
//!   fit the master's 60 % and run; at 500 Hz they would not, and the
//!   master refuses before touching the bus;
//! - serial, misbehaving winch: HELLO "not ready" refused (exit 3); a wrong
//!   acknowledgement (protocol error, logged) stops the robot, rest not
//!   confirmed (exit 6); a silent stall is a following error (exit 6).
//! - slcan, a drive faulting mid-run: stop, alarm naming it (exit 6).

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
/// sample. Point mass: ρ_j = |p − b_j| (the laval-3dof preset's anchors, or
/// the spec's `cables[j].base`).
fn rest_counts(spec: &Path, w: &[Winch]) -> Vec<i32> {
    let v: Value = serde_json::from_str(&std::fs::read_to_string(spec).unwrap()).unwrap();
    let c = &v["trajectory"]["center"];
    let p = nalgebra::Vector3::new(
        c[0].as_f64().unwrap(),
        c[1].as_f64().unwrap(),
        c[2].as_f64().unwrap(),
    );
    let bases: Vec<nalgebra::Vector3<f64>> = match v["robot"]["cables"].as_array() {
        Some(cables) => cables
            .iter()
            .map(|c| {
                nalgebra::Vector3::from_iterator(
                    c["base"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|x| x.as_f64().unwrap()),
                )
            })
            .collect(),
        None => {
            assert_eq!(v["robot"]["preset"], "laval-3dof");
            let robot = cspr_core::robot::Robot::laval_3dof();
            robot.cables.iter().map(|c| c.base_m - c.attach_m).collect()
        }
    };
    bases
        .iter()
        .zip(w)
        .map(|(b, w)| w.counts((p - b).norm()).round() as i32)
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
        // Noisy shared machines: misses are counted, not acted on; a
        // following error needs the window exceeded for 1 s (a stalled
        // winch stays stalled: the stall test still sees it).
        .args(["--miss-window-s", "0.000001", "--ack-timeout-ms", "5000"])
        .args(["--following-time-ms", "1000"])
        .args(extra)
        .output()
        .unwrap()
}

/// Align the commanded counts (one per tick at `rate_hz`) with the plan's
/// samples at the same rate (every k-th row of trajectory.csv, from any of
/// the k phases; a last row at the plan's exact end, off the grid, is left
/// out): the tick offset at which most samples equal the plan's lengths to
/// half a count, how many do there, and how many samples there are.
fn best_alignment(
    commanded: &[Vec<i32>],
    samples: &[(f64, Vec<f64>)],
    winches: &[Winch],
    rate_hz: f64,
) -> (usize, usize, usize) {
    let dt = samples[1].0 - samples[0].0;
    let stride = (1.0 / (rate_hz * dt)).round() as usize;
    assert!(
        stride >= 1 && ((1.0 / rate_hz) - stride as f64 * dt).abs() < 1e-9,
        "tick not on the sample grid"
    );
    let on_grid = |i: usize| (samples[i].0 - samples[0].0 - i as f64 * dt).abs() < 1e-7;
    let mut best = (0, 0, 1);
    for phase in 0..stride {
        let want: Vec<Vec<f64>> = (phase..samples.len())
            .step_by(stride)
            .filter(|&i| on_grid(i))
            .map(|i| {
                (0..winches.len())
                    .map(|j| winches[j].counts(samples[i].1[j]))
                    .collect()
            })
            .collect();
        for offset in 0..commanded.len() {
            let matched = want
                .iter()
                .zip(&commanded[offset..])
                .filter(|(w, c)| (0..w.len()).all(|j| (f64::from(c[j]) - w[j]).abs() <= 0.5 + 1e-6))
                .count();
            if matched > best.1 {
                best = (offset, matched, want.len());
            }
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
    let start = rest_counts(&spec, &w);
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
    let (offset, matched, total) = best_alignment(&commanded, &s, &w, 500.0);
    eprintln!(
        "serial: {matched} of {total} plan samples commanded to half a count (from tick {offset} of {})",
        commanded.len()
    );
    // The whole plan, sample for sample, after a lead-in from rest and
    // before a lead-out to rest.
    assert_eq!(matched, total);
    assert!(offset > 0 && commanded.len() > offset + total);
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
fn bus_session(
    spec: &Path,
    rate: &str,
    each: impl Fn(u8) -> DriveOptions,
    extra: &[&str],
) -> BusSession {
    let dir = tempfile::tempdir().unwrap();
    let plan = plan(spec, dir.path());
    let w = winches(spec);
    let samples = samples(dir.path());
    let start = rest_counts(spec, &w);
    let mut bus = peers::slcan::start(BusOptions::drives(w.len() as u8, |node| DriveOptions {
        initial_position: start[node as usize - 1],
        ..each(node)
    }));
    let out = run(&plan, &format!("slcan:{}", bus.path()), rate, extra);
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
        &example("3dof-circle-winches"),
        "500",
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
    assert_targets_follow_the_plan(&st, &s, &w, 500.0, "factory");
    // The adapter was closed at the end.
    assert_eq!(st.record.commands.last().map(|c| c.1.as_str()), Some("C"));
}

/// One target per SYNC in *Operation enabled*, the same count on every
/// node, equal to the plan's lengths (see [`best_alignment`]); each drive
/// ends at its last target.
fn assert_targets_follow_the_plan(
    st: &peers::slcan::Bus,
    s: &Samples,
    w: &[Winch],
    rate_hz: f64,
    label: &str,
) {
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
    let (offset, matched, total) = best_alignment(&commanded, s, w, rate_hz);
    eprintln!(
        "slcan ({label}): {matched} of {total} plan samples to half a count (from SYNC {offset} of {n})"
    );
    assert_eq!(matched, total, "the whole plan, sample for sample");
    assert!(offset > 0 && n > offset + total, "a lead-in and a lead-out");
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
        &example("3dof-circle-winches"),
        "500",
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
    assert_targets_follow_the_plan(&st, &s, &w, 500.0, "pre-configured");
}

/// An 8-cable point mass (the largest network: 8 nodes) on a small circle,
/// with the 3-cable example's winch model.
fn eight_cable_spec(dir: &Path) -> PathBuf {
    let winch = serde_json::json!({"drum_radius_m": 0.05, "counts_per_rev": 4096, "gear_ratio": 10,
        "direction": 1, "home_length_m": 2.0, "max_speed_mps": 3.0, "max_accel_mps2": 30.0});
    let cables: Vec<Value> = (0..8)
        .map(|j| {
            let a = std::f64::consts::FRAC_PI_4 * f64::from(j);
            serde_json::json!({"base": [a.cos(), a.sin(), 0.0]})
        })
        .collect();
    let spec = serde_json::json!({
        "robot": {"platform": {"type": "point_mass", "mass_kg": 1.0}, "cables": cables,
                  "winches": vec![winch; 8]},
        "trajectory": {"type": "periodic", "center": [0.0, 0.0, -1.2],
                       "circle": {"radius_m": 0.3}, "cycles": 1},
        "min_tension_n": 0.1});
    let file = dir.join("eight.json");
    std::fs::write(&file, spec.to_string()).unwrap();
    file
}

/// The bus budget, measured on the bus by the peer (its own frame-bit
/// count, CiA 301 frames with worst-case stuffing): eight factory drives at
/// 250 Hz run, and what one tick put on the bus fits the budget the master
/// claims (60 % of the cycle at 1 Mbit/s); the same network at 500 Hz
/// would need more than that, and the master refuses it before moving.
#[test]
fn slcan_bus_budget_of_eight_drives_measured_on_the_bus() {
    let dir = tempfile::tempdir().unwrap();
    let spec = eight_cable_spec(dir.path());
    let drive = |node| DriveOptions {
        node,
        syncs_per_transition: 2,
        ..Default::default()
    };
    let BusSession {
        out,
        bus,
        samples: s,
        winches: w,
    } = bus_session(&spec, "250", drive, &[]);
    let st = bus.state();
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    assert_targets_follow_the_plan(&st, &s, &w, 250.0, "8 drives, 250 Hz");
    // Bits of every frame from the first enabled SYNC to the last, per SYNC.
    let frames = &st.record.frames;
    let first = st
        .drives
        .iter()
        .map(|d| {
            d.record
                .states
                .iter()
                .find(|x| x.1 == peers::cia402::State::OperationEnabled)
                .unwrap()
                .0
        })
        .max()
        .unwrap();
    let run: Vec<_> = frames.iter().filter(|f| f.0 > first).collect();
    let syncs = run
        .iter()
        .filter(|f| f.2.id == 0x80 && f.2.len == 0)
        .count();
    let bits: u32 = run.iter().map(|f| f.2.bits_worst_case()).sum();
    let per_tick = f64::from(bits) / syncs as f64;
    let load = |rate_hz: f64| per_tick * rate_hz / 1e6;
    eprintln!(
        "8 drives: {per_tick:.0} bits per tick: {:.0} % of 4 ms, {:.0} % of 2 ms",
        100.0 * load(250.0),
        100.0 * load(500.0)
    );
    assert!(load(250.0) <= 0.6, "{per_tick} bits per tick at 250 Hz");
    assert!(load(500.0) > 0.6);
    drop(st);
    let BusSession { out, bus, .. } = bus_session(&spec, "500", drive, &[]);
    assert_ne!(out.status.code(), Some(0), "{}", text(&out));
    eprintln!("500 Hz: exit {:?}: {}", out.status.code(), text(&out));
    assert!(
        bus.state().record.host_syncs == 0,
        "refused before the bus was used"
    );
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
    let start = rest_counts(&spec, &winches(&spec));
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
        &example("3dof-circle-winches"),
        "500",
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
