//! `cspr run` end to end against `cspr winch-sim` on pseudo-terminals
//! (both real binaries):
//!
//! - serial: every setpoint arrives exactly once, in order, equal to the
//!   plan's cable lengths within quantisation; exit 0 "completed";
//! - slcan + CiA 402 (emulated drives from factory settings): every tick's
//!   targets arrive once, in order; exit 0; `--canopen FILE` and its errors;
//! - eight winches (the largest frames) over both protocols;
//! - examples of each kind (and, `#[ignore]`d for its time, every shipped
//!   example) over both protocols, several at a time, from rest to rest
//!   with rest confirmed, both processes exiting 0, every setpoint once, in
//!   order, equal to the logged command (the ones `cspr run` refuses
//!   today: refused before moving, saying why);
//! - the time-optimal star path on `sim`: from rest to rest, and stopped
//!   mid-path by a stop that brakes along the path;
//! - faults: link drop (exit 6, alarm, `link_lost` in the log), drive fault
//!   (stop trajectory; the faulted drive cannot confirm rest: exit 6,
//!   `rest_alarm`), SIGINT mid-trajectory (stop, rest confirmed, exit 4),
//!   delayed replies (acknowledgement timeout, stop, rest confirmed, exit
//!   5), a corrupted reply (rejected, logged, run completes);
//! - refusals (exit 3): start pose mismatch, unverified plan, winch limit;
//!   a plan edited after planning (digest mismatch, exit 1).
//!
//! The machines are noisy: the tests relax the deadline-miss policy and the
//! acknowledgement timeout (except where a test needs them) and assert no timing.

use assert_cmd::cargo::cargo_bin;
use cspr_core::kinematics::cable_kinematics;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const RATE: &str = "200";

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/3dof-circle-winches.json")
}

/// Plan `spec` into `dir`; returns plan.json.
fn plan(spec: &Path, dir: &Path) -> PathBuf {
    let out = Command::new(cargo_bin("cspr"))
        .args(["plan", "-q"])
        .arg(spec)
        .arg("-o")
        .arg(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir.join("plan.json")
}

struct Sim {
    child: Child,
    path: String,
    record: PathBuf,
}

/// Start `cspr winch-sim` and wait for its pty path (the child is waited
/// for in [`finish`], or killed and waited for by the test).
#[allow(clippy::zombie_processes)]
fn winch_sim(dir: &Path, plan: &Path, extra: &[&str]) -> Sim {
    let path_file = dir.join(format!("pty-{}", extra.join("_").replace([':', '/'], "-")));
    let record = dir.join("record.csv");
    let mut child = Command::new(cargo_bin("cspr"))
        .arg("winch-sim")
        .arg("--plan")
        .arg(plan)
        .arg("--once")
        .arg("--record")
        .arg(&record)
        .arg("--path-file")
        .arg(&path_file)
        .args(["--can-rate", RATE])
        .args(extra)
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let end = Instant::now() + Duration::from_secs(60);
    loop {
        if let Ok(p) = std::fs::read_to_string(&path_file)
            && !p.is_empty()
        {
            return Sim {
                child,
                path: p,
                record,
            };
        }
        if Instant::now() > end {
            let _ = child.kill();
            let _ = child.wait();
            panic!("winch-sim did not start");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn run_cmd(plan: &Path, transport: &str, log: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(cargo_bin("cspr"));
    c.arg("run")
        .arg(plan)
        .args(["--transport", transport, "--rate", RATE])
        .arg("--log")
        .arg(log)
        // Noisy shared machines: misses are counted, not acted on.
        .args(["--miss-window-s", "0.000001"])
        .args(extra);
    c
}

fn finish(sim: Sim) -> Vec<Vec<i64>> {
    let (status, rows) = ended(sim).expect("winch-sim did not end");
    assert!(status.success(), "winch-sim: {status}");
    rows
}

/// How `winch-sim` ended and the setpoints it recorded (`None`: it did not
/// end within 20 s, and was killed).
fn ended(mut sim: Sim) -> Option<(std::process::ExitStatus, Vec<Vec<i64>>)> {
    let end = Instant::now() + Duration::from_secs(20);
    let status = loop {
        if let Some(s) = sim.child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > end {
            let _ = sim.child.kill();
            let _ = sim.child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let text = std::fs::read_to_string(&sim.record).unwrap_or_default();
    let rows = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    Some((status, rows))
}

fn log(path: &Path) -> Vec<(String, Value)> {
    cspr_rt::log::read_log(path).unwrap()
}

fn topic<'a>(log: &'a [(String, Value)], t: &str) -> Vec<&'a Value> {
    log.iter().filter(|(k, _)| k == t).map(|(_, v)| v).collect()
}

/// The counts of a logged `/cspr/command`.
fn command_counts(c: &Value) -> Vec<i64> {
    c["counts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_i64().unwrap())
        .collect()
}

fn event_names(log: &[(String, Value)]) -> Vec<String> {
    topic(log, "/cspr/events")
        .iter()
        .map(|v| v["event"].as_str().unwrap().to_string())
        .collect()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A whole session: plan the example, start `winch-sim` with `sim_args`,
/// run `cspr run` over `kind` (`serial` or `slcan`) to its end.
struct Session {
    dir: tempfile::TempDir,
    plan: PathBuf,
    out: Output,
    /// The setpoints the emulator received.
    rows: Vec<Vec<i64>>,
    log: Vec<(String, Value)>,
}

fn session(kind: &str, sim_args: &[&str]) -> Session {
    session_with(kind, sim_args, &["--ack-timeout-ms", "5000"])
}

fn session_with(kind: &str, sim_args: &[&str], run_args: &[&str]) -> Session {
    session_for(&example(), kind, sim_args, run_args)
}

fn session_for(spec: &Path, kind: &str, sim_args: &[&str], run_args: &[&str]) -> Session {
    session_or(spec, kind, sim_args, run_args).unwrap_or_else(|e| panic!("{e}"))
}

/// [`session_for`], or `cspr run`'s output when it failed and `winch-sim`
/// did not end (e.g. refused before it connected).
fn session_or(
    spec: &Path,
    kind: &str,
    sim_args: &[&str],
    run_args: &[&str],
) -> Result<Session, String> {
    let dir = tempfile::tempdir().unwrap();
    let plan = plan(spec, dir.path());
    let mut args = vec!["--protocol", kind];
    args.extend_from_slice(sim_args);
    let sim = winch_sim(dir.path(), &plan, &args);
    let log_path = dir.path().join("run.mcap");
    // CAN: the machines stall for a second or two at times (the emulator
    // not scheduled); a heartbeat consumer time of 5 s (instead of 350 ms)
    // keeps that from being a lost drive, as --ack-timeout-ms does for the
    // acknowledgements, and 5 s SDO, state and boot timeouts (instead of
    // 500, 1000 and 2000 ms) keep it from refusing the start-up.
    let net = dir.path().join("net.json");
    let mut run_args = run_args.to_vec();
    if kind == "slcan" && !run_args.contains(&"--canopen") {
        std::fs::write(
            &net,
            r#"{"heartbeat_timeout_ms": 5000, "sdo_timeout_ms": 5000, "state_timeout_ms": 5000,
                "boot_timeout_ms": 5000}"#,
        )
        .unwrap();
        run_args.extend(["--canopen", net.to_str().unwrap()]);
    }
    let out = run_cmd(&plan, &format!("{kind}:{}", sim.path), &log_path, &run_args)
        .output()
        .unwrap();
    let Some((sim_status, rows)) = ended(sim) else {
        return Err(format!(
            "winch-sim did not end within 20 s of cspr run ({:?}): {}",
            out.status.code(),
            text(&out)
        ));
    };
    // winch-sim ends with 0 at the end of its session (BYE / slcan close,
    // or an injected link drop), non-zero on an error.
    if out.status.success() && !sim_status.success() {
        return Err(format!(
            "winch-sim ended with {sim_status} after cspr run completed: {}",
            text(&out)
        ));
    }
    if !log_path.exists() {
        return Err(format!("no log; cspr run: {}", text(&out)));
    }
    let log = log(&log_path);
    Ok(Session {
        dir,
        plan,
        out,
        rows,
        log,
    })
}

#[test]
fn serial_end_to_end_every_frame_once_in_order_equal_to_the_plan() {
    let Session {
        plan,
        out,
        rows,
        log: l,
        dir: _dir,
    } = session("serial", &[]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    assert!(text(&out).contains("completed"));
    let commands = topic(&l, "/cspr/command");
    assert_eq!(rows.len(), commands.len());
    // Exactly once, in order: sequence numbers 1, 2, 3, …
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r[0], i as i64 + 1);
    }
    // Equal to the plan's cable lengths (as run: from rest, plan, back to
    // rest) within quantisation.
    let loaded = cspr_rt::session::load(&plan, None).unwrap();
    let program =
        cspr_rt::session::prepare(&loaded, &cspr_rt::supervisor::StopOptions::none()).unwrap();
    for r in &rows {
        let t = r[1] as f64 * 1e-6;
        let kin = cable_kinematics(&program.robot, &program.main.motion(t));
        for j in 0..3 {
            let w = program.winches[j];
            let len = w.length_m(r[3 + j] as i32);
            assert!(
                (len - kin.length_m[j]).abs() <= w.quantisation_m() + 1e-9,
                "t = {t}: cable {} {len} vs {}",
                j + 1,
                kin.length_m[j]
            );
        }
    }
    // The last setpoint is flagged final and at rest.
    assert_eq!(rows.last().unwrap()[2] & 0x02, 0x02);
    let summary = topic(&l, "/cspr/summary");
    assert_eq!(summary.len(), 1);
    assert_eq!(
        summary[0]["timing"]["ticks"].as_u64().unwrap() as usize,
        rows.len()
    );
    assert_eq!(
        event_names(&l).last().map(String::as_str),
        Some("completed")
    );
    // The robot for Foxglove's 3-D panel, drawn at 30 Hz of the commanded
    // motion: cables from the anchors to the commanded attachment points.
    // The scene grid runs on the tick deadlines, which shift when a tick is
    // missed, so the expected count comes from the deadline span.
    let scenes = topic(&l, "/robot");
    let timing = topic(&l, "/cspr/timing");
    let deadline = |m: &Value| m["deadline_ns"].as_f64().unwrap() * 1e-9;
    let span_s = deadline(timing.last().unwrap()) - deadline(timing[0]);
    let expected = span_s * 30.0 + 1.0;
    assert!(
        (scenes.len() as f64 - expected).abs() <= 0.03 * expected + 2.0,
        "{} scenes for {} ticks",
        scenes.len(),
        commands.len()
    );
    assert_eq!(topic(&l, "/workspace").len(), 1);
    assert_eq!(topic(&l, "/tf").len(), scenes.len() + 1);
    let first = scenes[0];
    assert_eq!(first["entities"][0]["id"], "cables");
    let cables = &first["entities"][0]["lines"][0]["points"];
    let start = program.main.motion(0.0).pose.position_m;
    for j in 0..3 {
        let b = program.robot.cables[j].base_m;
        assert!((cables[2 * j]["x"].as_f64().unwrap() - b.x).abs() < 1e-12);
        let end = &cables[2 * j + 1];
        let p = ["x", "y", "z"].map(|k| end[k].as_f64().unwrap());
        let d = (0..3).map(|k| (p[k] - start[k]).powi(2)).sum::<f64>();
        assert!(d.sqrt() < 1e-9, "cable {} ends at {p:?}", j + 1);
    }
}

#[test]
fn slcan_cia402_end_to_end_every_tick_once_in_order() {
    let Session {
        out, rows, log: l, ..
    } = session("slcan", &[]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    let commands = topic(&l, "/cspr/command");
    // The start-up's last SYNCs (in Operation enabled, target = actual
    // position: usually one, more when a statusword came late), then one per tick.
    assert!(rows.len() > commands.len(), "{} rows", rows.len());
    let startup = rows.len() - commands.len();
    for r in &rows[..startup] {
        assert_eq!(
            &r[3..],
            &rows[startup][3..],
            "start-up SYNCs hold the start"
        );
    }
    for (r, c) in rows[startup..].iter().zip(&commands) {
        let counts = command_counts(c);
        assert_eq!(&r[3..], &counts[..]);
    }
    // Feedback came back through TPDO1: the last reported positions are the commanded rest.
    let fb = topic(&l, "/cspr/feedback");
    assert!(fb.last().unwrap()["ack_seq"].as_u64().unwrap() > commands.len() as u64 - 10);
}

/// `--canopen FILE`: another bit rate, heartbeat, following-error window
/// and, for cable 1, TPDO1 (remapped from the factory's statusword-only
/// mapping) run to the end; a bad file is refused naming the field, before
/// the device is opened; with a serial transport the flag is an error.
#[test]
fn canopen_network_file() {
    let dir = tempfile::tempdir().unwrap();
    let net = dir.path().join("net.json");
    std::fs::write(
        &net,
        r#"{"bit_rate": 500000, "heartbeat_ms": 50, "heartbeat_timeout_ms": 5000, "following_error_window": 20000,
            "drives": [{"cable": 1, "tpdo": 1}]}"#,
    )
    .unwrap();
    let net = net.to_str().unwrap();
    let s = session_with(
        "slcan",
        &[],
        &["--ack-timeout-ms", "5000", "--canopen", net],
    );
    assert_eq!(s.out.status.code(), Some(0), "{}", text(&s.out));
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, r#"{"drives": [{"cable": 1, "node": 200}]}"#).unwrap();
    let log = dir.path().join("x.mcap");
    let out = run_cmd(
        &s.plan,
        "slcan:/nonexistent/tty",
        &log,
        &["--canopen", bad.to_str().unwrap()],
    )
    .output()
    .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let t = text(&out);
    assert!(
        t.contains("bad.json") && t.contains("drives[0].node") && t.contains("1 to 127"),
        "{t}"
    );
    let out = run_cmd(
        &s.plan,
        "serial:/nonexistent/tty",
        &log,
        &["--canopen", net],
    )
    .output()
    .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(
        text(&out).contains("--canopen describes CANopen drives"),
        "{}",
        text(&out)
    );
}

/// Eight winches (`MAX_CABLES`, the largest frames: 82-byte setpoints,
/// CANopen nodes 1…8): an 8-cable point mass on a small circle runs to its
/// end over both protocols, every setpoint carrying all eight counts.
#[test]
fn eight_winches_end_to_end_over_serial_and_slcan() {
    let winch = serde_json::json!({"drum_radius_m": 0.05, "counts_per_rev": 4096, "gear_ratio": 10,
        "direction": 1, "home_length_m": 2.0, "max_speed_mps": 3.0, "max_accel_mps2": 30.0});
    let cables: Vec<Value> = (0..8)
        .map(|j| {
            let a = std::f64::consts::FRAC_PI_4 * j as f64;
            serde_json::json!({"base": [a.cos(), a.sin(), 0.0]})
        })
        .collect();
    let spec = serde_json::json!({
        "robot": {"platform": {"type": "point_mass", "mass_kg": 1.0}, "cables": cables,
                  "winches": vec![winch; 8]},
        "trajectory": {"type": "periodic", "center": [0.0, 0.0, -1.2],
                       "circle": {"radius_m": 0.3}, "cycles": 1},
        "min_tension_n": 0.1});
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("eight.json");
    std::fs::write(&file, spec.to_string()).unwrap();
    for (kind, sync) in [("serial", 0), ("slcan", 1)] {
        let Session {
            out, rows, log: l, ..
        } = session_for(&file, kind, &[], &["--ack-timeout-ms", "5000"]);
        assert_eq!(out.status.code(), Some(0), "{kind}: {}", text(&out));
        assert!(text(&out).contains("8 cables"), "{}", text(&out));
        let commands = topic(&l, "/cspr/command");
        // slcan: the start-up's last SYNC(s) come first (see the slcan test).
        assert!(rows.len() >= commands.len() + sync, "{kind}");
        let startup = rows.len() - commands.len();
        assert!(kind == "slcan" || startup == 0, "{kind}");
        for (r, c) in rows[startup..].iter().zip(&commands) {
            let counts = command_counts(c);
            assert_eq!(counts.len(), 8);
            assert_eq!(&r[3..], &counts[..], "{kind}");
        }
    }
}

/// Shipped examples `cspr run` refuses today, with the reason: the sweep
/// checks that each is refused before moving (exit 3) for that reason, so
/// a fix fails here until the example moves into the sweep.
/// Examples `cspr run` refuses before moving, and why (none today: the
/// time-optimal `3dof-star-path`, once refused for want of a Ch. 7 blend
/// to rest, stops by braking along its path, issue 9).
const REFUSED_EXAMPLES: &[(&str, &str)] = &[];

/// Examples whose stop table takes too long in a test build for the sweep
/// (none today: the path examples' stops brake along the path, issue 9);
/// the sweep gives them a 1 s stop grid.
const COARSE_STOP_GRID: &[&str] = &[];

/// Sessions of the sweep run at once (each a `cspr run` and a `winch-sim`;
/// the loop sleeps between ticks, so more sessions than cores fit).
const SWEEP_SESSIONS: usize = 4;

/// How a sweep session failed: `Stalled` when `cspr run` itself reported
/// that the emulator stopped reading or answering — setpoints dropped
/// (exit 5), or a start-up wait with a fixed 1 s bound that ran out (HELLO,
/// an slcan adapter command; exit 3) — which on a loaded machine means the
/// emulator was not scheduled for a second or more (the send queue and the
/// pty buffer hold ~1.5 s of 6-cable setpoints at 200 Hz); the session is
/// then run once more.
enum SweepFailure {
    Stalled(String),
    Failed(String),
}

/// What `cspr run` says when its peer did not read or answer in time.
const STALLED: &[&str] = &[
    "did not fit into the link and was dropped (the winches are not reading)",
    "refused before moving: serial: no reply from the winches on ",
    "no answer from the slcan adapter to ",
];

fn classify(m: String) -> SweepFailure {
    match STALLED.iter().any(|s| m.contains(s)) {
        true => SweepFailure::Stalled(m),
        false => SweepFailure::Failed(m),
    }
}

/// One example of the sweep over `kind`: `cspr run` exits 0, completed,
/// rest confirmed from the drives' feedback; `winch-sim` exits 0; the
/// emulator received every tick's setpoint once, in order, equal to the
/// logged command (serial: sequence numbers 1, 2, … and `t_us` equal to
/// the tick's time; slcan: after the CiA 402 start-up's SYNCs, one SYNC
/// per tick, none missing).
fn sweep_one(spec: &Path, kind: &str) -> Result<(), SweepFailure> {
    use SweepFailure::Failed;
    let name = spec.file_name().unwrap().to_string_lossy();
    // Noisy, loaded machine: generous acknowledgement and following times
    // (a following error still needs the window exceeded for 2 s).
    let mut run_args = vec!["--ack-timeout-ms", "5000", "--following-time-ms", "2000"];
    if COARSE_STOP_GRID.iter().any(|n| name == *n) {
        run_args.extend(["--stop-grid-ms", "1000"]);
    }
    let Session {
        out, rows, log: l, ..
    } = session_or(spec, kind, &[], &run_args)
        .map_err(|e| classify(format!("{name} over {kind}: {e}")))?;
    let t = text(&out);
    let ev = event_names(&l);
    if out.status.code() != Some(0) || !t.contains("completed") || !t.contains("rest confirmed") {
        let m = format!("{name} over {kind}: {:?}\n{t}", out.status.code());
        let dropped = out.status.code() == Some(5) && ev.iter().any(|e| e == "send_dropped");
        return Err(if dropped { classify(m) } else { Failed(m) });
    }
    let commands = topic(&l, "/cspr/command");
    let startup = rows
        .len()
        .checked_sub(commands.len())
        .ok_or(Failed(format!(
            "{name} over {kind}: {} setpoints arrived, {} commanded; events {ev:?}\n{t}",
            rows.len(),
            commands.len(),
        )))?;
    if kind == "serial" && startup != 0 {
        return Err(Failed(format!(
            "{name} over serial: {startup} setpoints too many"
        )));
    }
    let first_sync = rows.get(startup).map_or(0, |r| r[0]);
    for (i, (r, c)) in rows[startup..].iter().zip(&commands).enumerate() {
        let counts = command_counts(c);
        let t_us = (c["t_s"].as_f64().unwrap() * 1e6).round() as i64;
        let in_order = match kind {
            "serial" => r[0] == i as i64 + 1 && r[1] == t_us,
            _ => r[0] == first_sync + i as i64,
        };
        if r[3..] != counts[..] || !in_order {
            return Err(Failed(format!(
                "{name} over {kind}: setpoint {i} arrived as {r:?}, commanded {counts:?} at \
                 {t_us} µs"
            )));
        }
    }
    Ok(())
}

/// Run `jobs` ([`sweep_one`]) [`SWEEP_SESSIONS`] at a time; a session the
/// emulator's stall ended ([`SweepFailure::Stalled`]) runs once more.
/// Returns the failures, and prints the reruns.
fn sweep(jobs: &[(&Path, &str)]) -> Vec<String> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let failures = std::sync::Mutex::new(Vec::new());
    let one = |spec: &Path, kind: &str| {
        std::panic::catch_unwind(|| sweep_one(spec, kind)).unwrap_or_else(|p| {
            let m = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            Err(SweepFailure::Failed(format!(
                "{} over {kind}: panicked: {m}",
                spec.display()
            )))
        })
    };
    std::thread::scope(|s| {
        for _ in 0..SWEEP_SESSIONS {
            s.spawn(|| {
                while let Some(&(spec, kind)) =
                    jobs.get(next.fetch_add(1, std::sync::atomic::Ordering::Relaxed))
                {
                    let r = match one(spec, kind) {
                        Err(SweepFailure::Stalled(m)) => {
                            eprintln!("sweep: emulator stalled, running again: {m}");
                            one(spec, kind)
                        }
                        r => r,
                    };
                    if let Err(SweepFailure::Stalled(m) | SweepFailure::Failed(m)) = r {
                        failures.lock().unwrap().push(m);
                    }
                }
            });
        }
    });
    failures.into_inner().unwrap()
}

fn shipped(name: &str) -> PathBuf {
    example().parent().unwrap().join(name)
}

/// The sweep's fast subset, in the normal suite: one example of each kind
/// over both protocols — a point mass, a 6-DOF platform, a redundant robot
/// with pulleys, a Ch. 7 sequence, a point-to-point motion, a periodic
/// motion with a lead-in from rest — each from rest to rest with rest
/// confirmed and every setpoint checked ([`sweep_one`]). The whole sweep
/// is [`every_shipped_example_runs_over_serial_and_slcan`].
#[test]
fn examples_of_each_kind_run_over_serial_and_slcan() {
    let specs = [
        "4cable-point-mass-circle.json",
        "6dof-constant-orientation-ellipse.json",
        "cogiro-pulleys-ellipse.json",
        "3dof-sequence.json",
        "4cable-star-point-to-point.json",
        "3dof-elevated-ellipse.json",
    ]
    .map(shipped);
    let jobs: Vec<(&Path, &str)> = specs
        .iter()
        .flat_map(|p| [(p.as_path(), "serial"), (p.as_path(), "slcan")])
        .collect();
    let failures = sweep(&jobs);
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

/// Every shipped example over serial against `cspr winch-sim` and over
/// slcan against its CiA 402 drives (configured from factory settings),
/// [`SWEEP_SESSIONS`] at a time: each runs from rest to rest with rest
/// confirmed ([`sweep_one`]); the [`REFUSED_EXAMPLES`] are refused before
/// moving, saying why.
#[test]
#[ignore = "about 8 min on the loaded 2-core VM (too long for the normal suite, which runs a \
            subset: examples_of_each_kind_run_over_serial_and_slcan); run with `cargo test -p \
            cspr-cli --test run -- --ignored every_shipped_example`"]
fn every_shipped_example_runs_over_serial_and_slcan() {
    let dir = example().parent().unwrap().to_path_buf();
    let mut specs: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    specs.sort();
    assert!(specs.len() >= 20, "{} examples", specs.len());
    let refused = |p: &Path| {
        REFUSED_EXAMPLES
            .iter()
            .find(|(n, _)| p.file_name().is_some_and(|f| f == *n))
    };
    let jobs: Vec<(&Path, &str)> = specs
        .iter()
        .filter(|p| refused(p).is_none())
        .flat_map(|p| [(p.as_path(), "serial"), (p.as_path(), "slcan")])
        .collect();
    let failures = sweep(&jobs);
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    for spec in specs.iter().filter(|p| refused(p).is_some()) {
        let (_, why) = refused(spec).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let plan = plan(spec, dir.path());
        let t = refused_against_winch_sim(dir.path(), &plan, &[]);
        assert!(t.contains(why), "{}: {t}", spec.display());
    }
}

#[test]
fn link_drop_aborts_with_an_alarm_and_is_logged() {
    let Session { out, log: l, .. } = session("serial", &["--drop-after", "500"]);
    assert_eq!(out.status.code(), Some(6), "{}", text(&out));
    assert!(text(&out).contains("ALARM"), "{}", text(&out));
    let ev = event_names(&l);
    assert!(ev.contains(&"link_lost".to_string()), "{ev:?}");
}

#[test]
fn drive_fault_runs_the_stop_trajectory() {
    let Session {
        out, rows, log: l, ..
    } = session("serial", &["--fault-after", "600:2"]);
    // The drive still reports its fault at the end: rest is not confirmed.
    assert_eq!(out.status.code(), Some(6), "{}", text(&out));
    let t = text(&out);
    assert!(t.contains("winch 2 reported a fault"), "{t}");
    assert!(
        t.contains("rest is NOT confirmed: winch 2 reports a fault"),
        "{t}"
    );
    let ev = event_names(&l);
    for e in [
        "stop_requested",
        "stop_departed",
        "motion_ended",
        "rest_alarm",
    ] {
        assert!(ev.contains(&e.to_string()), "{e} missing: {ev:?}");
    }
    // The stop was commanded to the end: flagged stopping, then final.
    let last = rows.last().unwrap();
    assert_eq!(last[2], 0x03);
}

#[test]
fn delayed_replies_time_out_and_stop() {
    // Replies 300 ms late against the default 100 ms acknowledgement timeout.
    let Session { out, log: l, .. } = session_with("serial", &["--delay-ms", "300"], &[]);
    assert_eq!(out.status.code(), Some(5), "{}", text(&out));
    assert!(text(&out).contains("no acknowledgement"), "{}", text(&out));
    let ev = event_names(&l);
    assert!(ev.contains(&"stop_departed".to_string()), "{ev:?}");
}

#[test]
fn a_corrupted_reply_is_rejected_and_the_run_completes() {
    let Session { out, log: l, .. } = session("serial", &["--corrupt-at", "300"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    assert!(
        text(&out).contains("1 replies rejected (the last: a frame failing its CRC)"),
        "{}",
        text(&out)
    );
    // Logged too.
    let bad: Vec<_> = topic(&l, "/cspr/events")
        .into_iter()
        .filter(|e| e["event"] == "bad_replies")
        .collect();
    assert_eq!(bad.len(), 1, "{bad:?}");
    assert_eq!(bad[0]["error"], "a frame failing its CRC");
}

#[test]
fn sigint_mid_trajectory_stops_safely() {
    let dir = tempfile::tempdir().unwrap();
    let plan = plan(&example(), dir.path());
    let sim = winch_sim(dir.path(), &plan, &[]);
    let log_path = dir.path().join("run.mcap");
    let mut child = run_cmd(
        &plan,
        &format!("serial:{}", sim.path),
        &log_path,
        &["--ack-timeout-ms", "5000"],
    )
    .stdout(Stdio::piped())
    .spawn()
    .unwrap();
    // Wait until the loop runs, then into the plan (past the ~2 s start from rest).
    let end = Instant::now() + Duration::from_secs(60);
    while !log_path.exists() {
        assert!(Instant::now() < end);
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(3200));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(4));
    finish(sim);
    let l = log(&log_path);
    let events = topic(&l, "/cspr/events");
    let req = events
        .iter()
        .find(|e| e["event"] == "stop_requested")
        .expect("stop requested");
    assert!(req["on_request"].as_bool().unwrap());
    let dep = events
        .iter()
        .find(|e| e["event"] == "stop_departed")
        .expect("stop departed");
    let (t_req, t_dep) = (
        req["t_s"].as_f64().unwrap(),
        dep["depart_s"].as_f64().unwrap(),
    );
    assert!(
        t_dep >= t_req && t_dep <= t_req + 0.1 + 1e-6,
        "{t_req} {t_dep}"
    );
    assert_eq!(
        event_names(&l).last().map(String::as_str),
        Some("rest_confirmed")
    );
}

/// The time-optimal `3dof-star-path` (outside the static workspace half
/// of the time, no margin for a blend to rest) runs on `sim` from rest to
/// rest; stopped by SIGINT mid-path, its stop brakes along the path to
/// rest (issue 9).
#[test]
fn the_star_path_runs_on_sim_and_its_stops_brake_along_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let star = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/3dof-star-path.json");
    let plan = plan(&star, dir.path());
    let log_path = dir.path().join("star.mcap");
    let out = run_cmd(&plan, "sim", &log_path, &[]).output().unwrap();
    let t = text(&out);
    assert_eq!(out.status.code(), Some(0), "{t}");
    assert!(
        t.contains("completed") && t.contains("rest confirmed"),
        "{t}"
    );
    let stopped_log = dir.path().join("stopped.mcap");
    let mut child = run_cmd(&plan, "sim", &stopped_log, &[])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let end = Instant::now() + Duration::from_secs(120);
    while !stopped_log.exists() {
        assert!(Instant::now() < end);
        std::thread::sleep(Duration::from_millis(10));
    }
    // Into the path (after its 0.2 s lead-in), well before its end (6.5 s).
    std::thread::sleep(Duration::from_millis(2000));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    assert_eq!(child.wait().unwrap().code(), Some(4));
    let l = log(&stopped_log);
    let events = topic(&l, "/cspr/events");
    assert!(events.iter().any(|e| e["event"] == "stop_departed"));
    assert_eq!(
        event_names(&l).last().map(String::as_str),
        Some("rest_confirmed")
    );
}

#[test]
fn start_pose_mismatch_is_refused_before_moving() {
    let dir = tempfile::tempdir().unwrap();
    let plan = plan(&example(), dir.path());
    let t = refused_against_winch_sim(dir.path(), &plan, &["--initial-counts", "0,0,0"]);
    assert!(t.contains("start pose mismatch: winch 1"), "{t}");
}

/// `cspr run` over serial against a `winch-sim` started with `sim_args`:
/// it must be refused before moving (exit 3); returns its output.
fn refused_against_winch_sim(dir: &Path, plan: &Path, sim_args: &[&str]) -> String {
    let mut sim = winch_sim(dir, plan, sim_args);
    let out = run_cmd(
        plan,
        &format!("serial:{}", sim.path),
        &dir.join("x.mcap"),
        &[],
    )
    .output()
    .unwrap();
    let _ = sim.child.kill();
    let _ = sim.child.wait();
    assert_eq!(out.status.code(), Some(3), "{}", text(&out));
    text(&out)
}

#[test]
fn unverified_plan_and_winch_limits_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let plan = plan(&example(), dir.path());
    // A plan `cspr plan` found infeasible (exit 3 there) is refused.
    let mut spec: Value =
        serde_json::from_str(&std::fs::read_to_string(example()).unwrap()).unwrap();
    spec["trajectory"]["circle"]["radius_m"] = serde_json::json!(0.8);
    spec["trajectory"]["omega_rad_s"] = serde_json::json!(4.5);
    let wide = dir.path().join("wide.json");
    std::fs::write(&wide, spec.to_string()).unwrap();
    let wide_dir = dir.path().join("wide");
    let out = Command::new(cargo_bin("cspr"))
        .args(["plan", "-q"])
        .arg(&wide)
        .arg("-o")
        .arg(&wide_dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", text(&out));
    let out = run_cmd(
        &wide_dir.join("plan.json"),
        "sim",
        &dir.path().join("x.mcap"),
        &[],
    )
    .output()
    .unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", text(&out));
    assert!(text(&out).contains("not verified"), "{}", text(&out));

    // Edited after planning: the digest no longer matches (exit 1, bad input),
    // whether the edit claims verification or stretches a duration.
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    for (field, value) in [
        ("verified", Value::Bool(false)),
        ("max_tension_n", serde_json::json!(1.0)),
    ] {
        let mut d = doc.clone();
        d["verification"][field] = value;
        let bad = dir.path().join(format!("edited-{field}.json"));
        std::fs::write(&bad, d.to_string()).unwrap();
        let out = run_cmd(&bad, "sim", &dir.path().join("x.mcap"), &[])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{}", text(&out));
        assert!(
            text(&out).contains("changed after `cspr plan` wrote it"),
            "{}",
            text(&out)
        );
    }
    let mut d = doc.clone();
    d.as_object_mut().unwrap().remove("digest");
    let bare = dir.path().join("no-digest.json");
    std::fs::write(&bare, d.to_string()).unwrap();
    let out = run_cmd(&bare, "sim", &dir.path().join("x.mcap"), &[])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(
        text(&out).contains("at `digest`: missing"),
        "{}",
        text(&out)
    );

    // A winch slower than the plan's cables.
    let mut spec: Value =
        serde_json::from_str(&std::fs::read_to_string(example()).unwrap()).unwrap();
    for w in spec["robot"]["winches"].as_array_mut().unwrap() {
        w["max_speed_mps"] = serde_json::json!(0.4);
    }
    let slow = dir.path().join("slow.json");
    std::fs::write(&slow, spec.to_string()).unwrap();
    let out = run_cmd(&plan, "sim", &dir.path().join("y.mcap"), &[])
        .arg("--spec")
        .arg(&slow)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", text(&out));
    let t = text(&out);
    assert!(
        t.contains("exceeds the winch limit 0.4000 m/s") && t.contains("cable "),
        "{t}"
    );
}

/// Winch positions of the plan's start pose displaced by `offset_m`.
fn counts_off(plan: &Path, offset_m: [f64; 3]) -> (Vec<i64>, Vec<i64>) {
    let loaded = cspr_rt::session::load(plan, None).unwrap();
    let program =
        cspr_rt::session::prepare(&loaded, &cspr_rt::supervisor::StopOptions::none()).unwrap();
    let mut pose = program.main.motion(0.0).pose;
    pose.position_m += nalgebra::Vector3::from(offset_m);
    let kin = cable_kinematics(&program.robot, &cspr_core::Motion::rest(pose));
    let off = (0..3)
        .map(|j| i64::from(program.winches[j].counts(kin.length_m[j]).unwrap()))
        .collect();
    let start = program.start_counts()[..3]
        .iter()
        .map(|&c| i64::from(c))
        .collect();
    (off, start)
}

#[test]
fn off_the_start_pose_move_to_start_moves_there_first_and_completes() {
    let dir = tempfile::tempdir().unwrap();
    let plan = plan(&example(), dir.path());
    let offset = ["--start-offset-mm", "30,-20,25"];
    // Without the flag: refused, naming it.
    let t = refused_against_winch_sim(dir.path(), &plan, &offset);
    assert!(
        t.contains("start pose mismatch") && t.contains("--move-to-start"),
        "{t}"
    );

    // With it: the move, then the plan, to the end.
    let sim = winch_sim(dir.path(), &plan, &offset);
    let log_path = dir.path().join("run.mcap");
    let out = run_cmd(
        &plan,
        &format!("serial:{}", sim.path),
        &log_path,
        &["--ack-timeout-ms", "5000", "--move-to-start"],
    )
    .output()
    .unwrap();
    let rows = finish(sim);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    let t = text(&out);
    assert!(t.contains("move        to the start first"), "{t}");
    let (off, start) = counts_off(&plan, [0.03, -0.02, 0.025]);
    // The first setpoint is where the drives reported (within quantisation).
    for j in 0..3 {
        assert!(
            (rows[0][3 + j] - off[j]).abs() <= 1,
            "{:?} vs {off:?}",
            rows[0]
        );
    }
    assert_ne!(off, start);
    // The plan's start is reached (commanded at rest between move and plan).
    assert!(
        rows.iter()
            .any(|r| (0..3).all(|j| (r[3 + j] - start[j]).abs() <= 1)),
        "the start pose {start:?} is never commanded"
    );
    assert_eq!(
        event_names(&log(&log_path)).last().map(String::as_str),
        Some("completed")
    );
}

fn sequence_plan(dir: &Path) -> PathBuf {
    plan(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/3dof-sequence.json"),
        dir,
    )
}

#[test]
fn the_sequence_example_runs_on_sim_with_stops_that_wait() {
    let dir = tempfile::tempdir().unwrap();
    let plan = sequence_plan(dir.path());
    let log_path = dir.path().join("seq.mcap");
    let out = run_cmd(&plan, "sim", &log_path, &[]).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    let t = text(&out);
    assert!(
        t.contains("longest stop wait") && t.contains("completed"),
        "{t}"
    );
    let l = log(&log_path);
    let started = topic(&l, "/cspr/events")
        .into_iter()
        .find(|e| e["event"] == "started")
        .unwrap()
        .clone();
    let wait = started["longest_stop_wait_s"].as_f64().unwrap();
    assert!(wait > 0.1 && wait <= 2.0, "{wait}");
}

#[test]
fn a_stop_wait_limit_too_small_for_the_sequence_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let plan = sequence_plan(dir.path());
    let out = run_cmd(
        &plan,
        "sim",
        &dir.path().join("x.mcap"),
        &["--max-stop-wait-s", "0.3"],
    )
    .output()
    .unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", text(&out));
    let t = text(&out);
    assert!(
        t.contains("no verified stop to rest departs between t = ")
            && t.contains("raise `--max-stop-wait-s`"),
        "{t}"
    );
    // A limit below the grid spacing is a usage error.
    let out = run_cmd(
        &plan,
        "sim",
        &dir.path().join("y.mcap"),
        &["--max-stop-wait-s", "0.05"],
    )
    .output()
    .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(
        text(&out).contains("shorter than the stop grid"),
        "{}",
        text(&out)
    );
    let out = run_cmd(
        &plan,
        "sim",
        &dir.path().join("z.mcap"),
        &["--max-stop-wait-s", "nan"],
    )
    .output()
    .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(
        text(&out).contains("--max-stop-wait-s NaN: give a number between"),
        "{}",
        text(&out)
    );
}

#[test]
fn a_silently_stalling_winch_is_a_following_error_and_an_alarm() {
    // Winch 3 stops moving after 600 setpoints (3 s, in the plan), with no
    // fault bit: the following error stops the robot; winch 3 cannot reach
    // its rest length, so rest is not confirmed (exit 6), on both media.
    for kind in ["serial", "slcan"] {
        let Session { out, log: l, .. } = session(kind, &["--stall-after", "600:3"]);
        let t = text(&out);
        assert_eq!(out.status.code(), Some(6), "{kind}: {t}");
        assert!(t.contains("following error: winch 3 was"), "{kind}: {t}");
        assert!(
            t.contains("rest is NOT confirmed: winch 3 at "),
            "{kind}: {t}"
        );
        let ev = event_names(&l);
        for e in [
            "following_error",
            "stop_requested",
            "stop_departed",
            "motion_ended",
            "rest_alarm",
        ] {
            assert!(ev.contains(&e.to_string()), "{kind}: {e} missing: {ev:?}");
        }
        let alarm = topic(&l, "/cspr/events")
            .into_iter()
            .find(|e| e["event"] == "rest_alarm")
            .unwrap();
        let w = &alarm["winches"];
        assert_eq!(w[0]["confirmed"], true, "{kind}: {alarm}");
        assert_eq!(w[1]["confirmed"], true, "{kind}: {alarm}");
        assert_eq!(w[2]["confirmed"], false, "{kind}: {alarm}");
        assert!(
            w[2]["offset_m"].as_f64().unwrap().abs() > 0.002,
            "{kind}: {alarm}"
        );
    }
}

#[test]
fn a_status_for_the_wrong_winch_count_is_refused_saying_what_was_received() {
    let dir = tempfile::tempdir().unwrap();
    let plan = plan(&example(), dir.path());
    let t = refused_against_winch_sim(dir.path(), &plan, &["--status-cables", "2"]);
    assert!(
        t.contains("refused before moving: serial: the winches on "),
        "{t}"
    );
    assert!(
        t.contains("answered HELLO (for 3 winches) with")
            && t.contains("a STATUS for 2 winches where 3 are driven"),
        "{t}"
    );
}

/// A serial line too slow for the loop rate is refused before moving (exit
/// 3) with the numbers and the fix, before the port is even opened.
#[test]
fn serial_line_too_slow_for_the_rate_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let plan = plan(&example(), dir.path());
    let out = Command::new(cargo_bin("cspr"))
        .arg("run")
        .arg(&plan)
        .args([
            "--transport",
            "serial:/nonexistent/tty?baud=9600",
            "--rate",
            "200",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(
        err.contains("serial line budget") && err.contains("9600 baud"),
        "{err}"
    );
    assert!(err.contains("lower `--rate` to at most 17 Hz"), "{err}");
}
