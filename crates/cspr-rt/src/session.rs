//! `cspr run` and `cspr winch-sim` end to end: load and check the plan,
//! prepare the program and its stops, open the transport, check the start
//! pose, set up real-time scheduling, log, run, report. The CLI only parses
//! arguments and maps the result to an exit code.

use crate::clock::MonotonicClock;
use crate::emulator::{self, Emulator, Faults, Protocol};
use crate::log::{self, McapLog};
use crate::move_to_start::{self, MoveOptions};
use crate::program::Program;
use crate::runner::{self, RunConfig, RunReport};
use crate::supervisor::{self, PrepareOptions, Refusal, StopOptions};
use crate::sys;
use crate::transport::canopen::{CanOpenConfig, CanOpenTransport};
use crate::transport::serial::SerialTransport;
use crate::transport::sim::{SimFaults, SimTransport};
use crate::transport::slcan::SlcanBus;
use crate::transport::socketcan::SocketCanBus;
use crate::transport::{Transport, TransportSpec};
use cspr_core::feasibility::VerifyOptions;
use cspr_core::robot::Robot;
use cspr_core::trajectory::Trajectory;
use cspr_core::winch::WinchModel;
use cspr_plan::document::{PLAN_FORMAT, PlanDoc};
use cspr_plan::spec;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Why `cspr run` did not run.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// Bad input or IO (exit 1).
    #[error("{0}")]
    Input(String),
    /// The supervisor refused the plan (exit 3).
    #[error("refused: {0}")]
    Refused(#[from] Refusal),
    /// The link or the drives did not come up: refused before moving (exit 3).
    #[error("refused before moving: {0}")]
    StartUp(String),
}

impl SessionError {
    pub fn exit_code(&self) -> u8 {
        match self {
            SessionError::Input(_) => 1,
            SessionError::Refused(_) | SessionError::StartUp(_) => 3,
        }
    }
}

/// `--realtime` settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Realtime {
    pub priority: i32,
    pub cpu: Option<usize>,
}

/// Everything `cspr run` takes.
#[derive(Debug, Clone)]
pub struct RunArgs {
    pub plan: PathBuf,
    pub transport: TransportSpec,
    /// Re-verify against (and take the winches of) the robot in this spec.
    pub spec: Option<PathBuf>,
    pub config: RunConfig,
    pub log: Option<PathBuf>,
    pub assume_at_start: bool,
    pub start_tolerance_m: f64,
    /// Off the start pose: move there first (`None`: refuse).
    pub move_to_start: Option<MoveOptions>,
    pub stops: StopOptions,
    /// Override every winch's following-error window [m] and time [s].
    pub following_window_m: Option<f64>,
    pub following_time_s: Option<f64>,
    pub realtime: Option<Realtime>,
    /// The CANopen network (`--canopen FILE`; defaults without it).
    pub canopen: Option<PathBuf>,
    pub quiet: bool,
}

/// A loaded plan: its document and the robot to run it on.
pub struct Loaded {
    pub doc: PlanDoc,
    /// The plan's trajectory, built from `doc.trajectory`; its duration is
    /// `doc.duration_s` (checked by [`from_doc`]).
    pub plan: Arc<dyn Trajectory>,
    pub robot: Robot,
    pub winches: Vec<WinchModel>,
    /// True when the winch model is the ideal default (no `winches` in the robot).
    pub ideal_winches: bool,
}

impl std::fmt::Debug for Loaded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Loaded")
            .field("doc", &self.doc)
            .field("robot", &self.robot)
            .field("winches", &self.winches)
            .field("ideal_winches", &self.ideal_winches)
            .finish_non_exhaustive()
    }
}

fn input<E: std::fmt::Display>(what: impl std::fmt::Display) -> impl FnOnce(E) -> SessionError {
    move |e| SessionError::Input(format!("{what}: {e}"))
}

/// Read `plan.json` (and the robot override), refusing unverified plans.
pub fn load(plan: &Path, spec_path: Option<&Path>) -> Result<Loaded, SessionError> {
    let what = format!("plan {}", plan.display());
    let bytes = std::fs::read(plan).map_err(input(format!("reading {what}")))?;
    let value = spec::parse_json_bytes(&bytes).map_err(input(&what))?;
    let doc: PlanDoc = spec::from_value(&value, "").map_err(input(&what))?;
    if doc.format != PLAN_FORMAT {
        return Err(SessionError::Input(format!(
            "{what}: at `format`: `{}` is not a plan this version reads (`{PLAN_FORMAT}`); re-plan with `cspr plan`",
            doc.format
        )));
    }
    doc.check_digest().map_err(input(&what))?;
    let robot = match spec_path {
        Some(p) => {
            let what = format!("spec {}", p.display());
            let bytes = std::fs::read(p).map_err(input(format!("reading {what}")))?;
            let v = spec::parse_json_bytes(&bytes).map_err(input(&what))?;
            let s = spec::validate(&v).map_err(input(&what))?;
            Some((s.robot, s.winches))
        }
        None => None,
    };
    from_doc(doc, robot).map_err(|e| match e {
        SessionError::Input(m) => SessionError::Input(format!("{what}: {m}")),
        r => r,
    })
}

/// Check a plan document and pick the robot to run it on: `robot` (from
/// a spec) or the plan's own, with its winches (ideal ones when it has none).
pub fn from_doc(
    doc: PlanDoc,
    robot: Option<(Robot, Option<Vec<WinchModel>>)>,
) -> Result<Loaded, SessionError> {
    if !doc.verification.verified {
        return Err(Refusal::NotVerified.into());
    }
    if let Some(m) = cspr_plan::limits::samples_error(doc.duration_s, doc.sample_rate_hz) {
        return Err(SessionError::Input(format!("at `duration_s`: {m}")));
    }
    // The trajectory the run will execute is built from its definition;
    // its own length (not only the stored `duration_s`) must agree and be
    // within the sample limit, so a document assembled in memory cannot
    // make preparation verify 10¹⁹ s (found by the fuzz target).
    let plan: Arc<dyn Trajectory> = Arc::from(doc.trajectory.build());
    let built_s = plan.duration_s();
    if !((built_s - doc.duration_s).abs() <= 1e-9 * doc.duration_s.abs().max(1.0)) {
        return Err(SessionError::Input(format!(
            "at `duration_s`: the plan says {} s but its `trajectory` lasts {built_s:.6e} s; re-plan with `cspr plan`",
            doc.duration_s
        )));
    }
    let (mut robot, winches) = match robot {
        Some(r) => r,
        None => (
            doc.robot.to_robot().map_err(input("at `robot`"))?,
            doc.robot.winch_models(),
        ),
    };
    // The distribution's lower limit is the plan's (what it was verified with).
    robot.min_tension_n = doc.min_tension_n;
    let n = robot.cables.len();
    if n != doc.robot.cables.len() {
        return Err(SessionError::Input(format!(
            "the robot has {n} cables but the plan's has {}",
            doc.robot.cables.len()
        )));
    }
    if let Some(w) = &winches
        && w.len() != n
    {
        return Err(SessionError::Input(format!(
            "{} winches for {n} cables",
            w.len()
        )));
    }
    let ideal_winches = winches.is_none();
    let winches = winches.unwrap_or_else(|| vec![WinchModel::ideal(); n]);
    Ok(Loaded {
        doc,
        plan,
        robot,
        winches,
        ideal_winches,
    })
}

/// The supervisor's settings for `loaded`: verified at the plan's own
/// sample rate and minimum tension.
pub fn prepare_options(loaded: &Loaded, stops: &StopOptions) -> PrepareOptions {
    let mut opts = PrepareOptions::new(VerifyOptions {
        sample_rate_hz: loaded.doc.sample_rate_hz,
        min_tension_n: loaded.doc.min_tension_n,
    });
    opts.stops = *stops;
    opts
}

/// The program to run from where the drives are: `program` when they
/// report its start (or `assume_at_start`); else, with `move_to`, the
/// program with a verified slow move from the reported pose prepended
/// (and a line for the summary); else the refusal.
pub fn from_reported(
    loaded: &Loaded,
    program: Program,
    reported: Option<&[i32; cspr_core::robot::MAX_CABLES]>,
    args: &RunArgs,
) -> Result<(Program, Option<String>), SessionError> {
    let tol = args.start_tolerance_m;
    match supervisor::check_start(&program, reported, args.assume_at_start, tol) {
        Ok(()) => Ok((program, None)),
        Err(Refusal::StartMismatch { .. })
            if let (Some(m), Some(r)) = (&args.move_to_start, reported) =>
        {
            let opts = prepare_options(loaded, &args.stops);
            let (moved, mv) = move_to_start::prepend_move(&program, r, m, &opts)?;
            // The move starts where the drives are.
            supervisor::check_start(&moved, Some(r), false, tol)?;
            let (a, b) = (mv.from.position_m, mv.to.position_m);
            let line = format!(
                "move        to the start first: from [{:.4}, {:.4}, {:.4}] m to [{:.4}, {:.4}, {:.4}] m \
                 ({:.1} mm, {:.2}°) in {:.2} s, static and verified, {} stops",
                a.x,
                a.y,
                a.z,
                b.x,
                b.y,
                b.z,
                mv.distance_m * 1e3,
                mv.angle_rad.to_degrees(),
                mv.duration_s,
                mv.stops
            );
            Ok((moved, Some(line)))
        }
        Err(e) => Err(e.into()),
    }
}

/// Build and check the program (main trajectory + verified stops).
pub fn prepare(loaded: &Loaded, stops: &StopOptions) -> Result<Program, SessionError> {
    let opts = prepare_options(loaded, stops);
    Ok(supervisor::prepare(
        loaded.plan.clone(),
        &loaded.doc.trajectory.rest_poses(),
        &loaded.robot,
        &loaded.winches,
        &opts,
    )?)
}

/// The verified lead-in from rest and lead-out to rest of `loaded`'s plan,
/// as `cspr run` finds them (the same search, [`supervisor::rest_to_rest`]);
/// `cspr plan` reports them as `runnable_from_rest`.
pub fn rest_to_rest(
    loaded: &Loaded,
    stops: &StopOptions,
) -> Result<supervisor::RestToRest, Refusal> {
    supervisor::rest_to_rest(
        &loaded.plan,
        &loaded.doc.trajectory.rest_poses(),
        &loaded.robot,
        &loaded.winches,
        &prepare_options(loaded, stops),
    )
}

/// The pre-run summary of the main trajectory: lead-in, plan, lead-out.
pub fn lead_summary(program: &Program) -> String {
    let lead_out_s = program.main.duration_s() - program.plan_end_s;
    format!(
        "main        lead-in from rest {:.3} s (arrives in the plan's state at its t = 0), plan {:.3} s \
         unchanged, lead-out to rest {:.3} s",
        program.plan_start_s,
        program.plan_end_s - program.plan_start_s,
        lead_out_s
    )
}

/// The pre-run summary of a program's stops: how many, how long, and the
/// longest a stop request waits on the main trajectory for one to depart.
pub fn stop_summary(program: &Program, stops: &StopOptions) -> String {
    let longest = program
        .stops
        .iter()
        .map(|s| s.duration_s)
        .fold(0.0, f64::max);
    let wait = program.longest_stop_wait();
    format!(
        "verified    {:.3} s from rest to rest; {} stop trajectories to rest (grid {:.0} ms, longest {:.2} s); \
         longest stop wait {:.3} s (after t = {:.3} s, limit {:.3} s)",
        program.main.duration_s(),
        program.stops.len(),
        stops.grid_s * 1e3,
        longest,
        wait.wait_s,
        wait.after_s,
        stops.max_wait_s
    )
}

/// Winch limits in counts/s and counts/s² (for simulated drives).
pub fn count_limits(winches: &[WinchModel]) -> (Vec<f64>, Vec<f64>) {
    (
        winches
            .iter()
            .map(|w| w.max_speed_mps / w.metres_per_count)
            .collect(),
        winches
            .iter()
            .map(|w| w.max_accel_mps2 / w.metres_per_count)
            .collect(),
    )
}

/// The CANopen network for `n` cables: `path` (`--canopen`) or the defaults.
pub fn canopen_config(path: Option<&Path>, n: usize) -> Result<CanOpenConfig, SessionError> {
    match path {
        None => Ok(CanOpenConfig::defaults(n)),
        Some(p) => {
            let what = format!("--canopen {}", p.display());
            let text = std::fs::read_to_string(p).map_err(input(format!("reading {what}")))?;
            CanOpenConfig::from_json(&text, n).map_err(input(what))
        }
    }
}

fn open_transport(
    spec: &TransportSpec,
    program: &Program,
    rate_hz: f64,
    canopen: Option<&Path>,
) -> Result<Box<dyn Transport>, SessionError> {
    let n = program.n_cables();
    let io = |e: crate::transport::StartError| SessionError::StartUp(e.0);
    if canopen.is_some() && matches!(spec, TransportSpec::Sim | TransportSpec::Serial { .. }) {
        return Err(SessionError::Input(
            "--canopen describes CANopen drives: use it with `--transport slcan:PATH` or `socketcan:IFACE`".into(),
        ));
    }
    Ok(match spec {
        TransportSpec::Sim => {
            let (speed, accel) = count_limits(&program.winches);
            Box::new(SimTransport::new(
                &program.start_counts()[..n],
                &speed,
                &accel,
                1.0 / rate_hz,
                SimFaults::default(),
            ))
        }
        TransportSpec::Serial { path, baud } => {
            crate::transport::serial::check_line_budget(*baud, n, rate_hz).map_err(io)?;
            Box::new(SerialTransport::open(path, *baud, n).map_err(io)?)
        }
        TransportSpec::Slcan { path, baud } => {
            let cfg = canopen_config(canopen, n)?;
            Box::new(CanOpenTransport::new(
                SlcanBus::open(path, *baud).map_err(io)?,
                cfg,
                rate_hz,
            ))
        }
        TransportSpec::SocketCan { iface } => {
            let cfg = canopen_config(canopen, n)?;
            Box::new(CanOpenTransport::new(
                SocketCanBus::open(iface).map_err(io)?,
                cfg,
                rate_hz,
            ))
        }
    })
}

fn realtime(rt: &Realtime) -> Result<(), SessionError> {
    let fix = "run as root, or grant the capability (e.g. `setcap cap_sys_nice,cap_ipc_lock+ep $(which cspr)`) \
               or raise the limits in /etc/security/limits.conf (rtprio, memlock); or run without --realtime";
    sys::lock_memory().map_err(|e| {
        SessionError::Input(format!("--realtime: mlockall failed ({e}): locking memory needs CAP_IPC_LOCK or a memlock limit; {fix}"))
    })?;
    sys::set_fifo_priority(rt.priority).map_err(|e| {
        SessionError::Input(format!(
            "--realtime: SCHED_FIFO priority {} failed ({e}): needs CAP_SYS_NICE or an rtprio limit ≥ {}; {fix}",
            rt.priority, rt.priority
        ))
    })?;
    if let Some(cpu) = rt.cpu {
        sys::pin_to_cpu(cpu)
            .map_err(|e| SessionError::Input(format!("--cpu {cpu}: pinning failed ({e})")))?;
    }
    Ok(())
}

/// Most stop departures precomputed for one run (plan duration over
/// `--stop-grid-ms`): each is a verified search, so this bounds preparation.
pub const MAX_STOP_DEPARTURES: f64 = 20_000.0;

/// `v` finite and inside `lo..=hi` (above `lo` when `open`), or an input
/// error naming `flag` and the range.
fn flag_range(
    flag: &str,
    v: f64,
    lo: f64,
    hi: f64,
    open: bool,
    unit: &str,
) -> Result<(), SessionError> {
    let above = if open { v > lo } else { v >= lo };
    if v.is_finite() && above && v <= hi {
        Ok(())
    } else {
        let from = if open { "above" } else { "between" };
        let and = if open { "and up to" } else { "and" };
        Err(SessionError::Input(format!(
            "{flag} {v}: give a number {from} {lo} {and} {hi} {unit}"
        )))
    }
}

/// [`flag_range`] with a closed range.
fn flag_in(flag: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<(), SessionError> {
    flag_range(flag, v, lo, hi, false, unit)
}

/// Every command-line number of `cspr run` in its range (finite; NaN and
/// infinity refused): the loop, the start, the stops, the following-error
/// and rest-confirmation flags; and the work they size bounded, for a plan
/// of `duration_s`.
pub fn check_args(args: &RunArgs, duration_s: f64) -> Result<(), SessionError> {
    let c = &args.config;
    // Below 50 Hz a dynamic plan is no longer followed between setpoints.
    flag_in("--rate", c.rate_hz, 50.0, 20_000.0, "Hz")?;
    if !(1..=64).contains(&c.max_misses) {
        return Err(SessionError::Input(format!(
            "--max-misses {}: give 1 to 64 (or widen/narrow --miss-window-s)",
            c.max_misses
        )));
    }
    flag_in("--miss-window-s", c.miss_window_s, 1e-6, 60.0, "s")?;
    flag_in(
        "--ack-timeout-ms",
        c.ack_timeout_s * 1e3,
        1.0,
        10_000.0,
        "ms",
    )?;
    flag_in(
        "--start-tolerance-mm",
        args.start_tolerance_m * 1e3,
        1e-3,
        100.0,
        "mm",
    )?;
    if let Some(m) = &args.move_to_start {
        flag_in("--move-speed-mps", m.max_speed_mps, 1e-4, 2.0, "m/s")?;
    }
    // Following error and rest confirmation (the drives' feedback).
    if let Some(w) = args.following_window_m {
        flag_range("--following-window-mm", w * 1e3, 0.0, 10_000.0, true, "mm")?;
    }
    if let Some(t) = args.following_time_s {
        flag_in("--following-time-ms", t * 1e3, 0.0, 10_000.0, "ms")?;
    }
    let r = &c.rest;
    flag_range(
        "--rest-tolerance-mm",
        r.tolerance_m * 1e3,
        0.0,
        1000.0,
        true,
        "mm",
    )?;
    flag_range(
        "--standstill-mmps",
        r.standstill_mps * 1e3,
        0.0,
        1000.0,
        true,
        "mm/s",
    )?;
    flag_range("--rest-timeout-s", r.timeout_s, 0.0, 600.0, true, "s")?;
    flag_in("--rest-settle-ms", r.settle_s * 1e3, 0.0, 600_000.0, "ms")?;
    if !(r.settle_s < r.timeout_s) {
        return Err(SessionError::Input(format!(
            "--rest-settle-ms {}: give less than --rest-timeout-s {} s (the drives must stay at rest \
             that long within it)",
            r.settle_s * 1e3,
            r.timeout_s
        )));
    }
    let st = &args.stops;
    flag_in("--stop-grid-ms", st.grid_s * 1e3, 10.0, 10_000.0, "ms")?;
    flag_in("--max-stop-s", st.max_duration_s, 0.1, 120.0, "s")?;
    flag_in("--max-stop-wait-s", st.max_wait_s, 0.0, 60.0, "s")?;
    flag_in("--max-lead-s", st.max_lead_s, 0.2, 600.0, "s")?;
    if !(st.max_wait_s >= st.grid_s) {
        return Err(SessionError::Input(format!(
            "--max-stop-wait-s {} is shorter than the stop grid (--stop-grid-ms {}): a request may wait \
             up to one grid spacing for the next departure; give a longer wait or a finer grid",
            st.max_wait_s,
            st.grid_s * 1e3
        )));
    }
    let departures = duration_s / st.grid_s;
    if !(departures <= MAX_STOP_DEPARTURES) {
        return Err(SessionError::Input(format!(
            "--stop-grid-ms {}: {departures:.0} stop departures over the {duration_s} s plan, more than \
             {MAX_STOP_DEPARTURES}; give a coarser grid (at least {:.0} ms)",
            st.grid_s * 1e3,
            (duration_s / MAX_STOP_DEPARTURES * 1e3).ceil()
        )));
    }
    Ok(())
}

/// `cspr run`: returns the run's report (its outcome gives the exit code).
pub fn run(args: &RunArgs) -> Result<RunReport, SessionError> {
    let say = |s: String| {
        if !args.quiet {
            println!("{s}");
        }
    };
    let mut loaded = load(&args.plan, args.spec.as_deref())?;
    check_args(args, loaded.doc.duration_s)?;
    for w in &mut loaded.winches {
        w.following_window_m = args.following_window_m.unwrap_or(w.following_window_m);
        w.following_time_s = args.following_time_s.unwrap_or(w.following_time_s);
    }
    say(format!(
        "cspr run {} ({} s planned, {} cables, {} Hz){}",
        args.plan.display(),
        loaded.doc.duration_s,
        loaded.robot.cables.len(),
        args.config.rate_hz,
        if loaded.ideal_winches {
            "; no winch model in the robot: positions in µm of cable length, no winch limits"
        } else {
            ""
        }
    ));
    let started = std::time::Instant::now();
    let program = prepare(&loaded, &args.stops)?;
    say(lead_summary(&program));
    say(stop_summary(&program, &args.stops));
    say(format!(
        "prepared    in {:.3} s (re-verification, lead-in, lead-out, stop table; {} threads)",
        started.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    ));
    let mut transport = open_transport(
        &args.transport,
        &program,
        args.config.rate_hz,
        args.canopen.as_deref(),
    )?;
    // Every failure from here to the first tick closes the link first.
    let started = transport
        .start()
        .map_err(|e| SessionError::StartUp(format!("{}: {}", transport.name(), e.0)))
        .and_then(|reported| from_reported(&loaded, program, reported.as_ref(), args));
    let (program, moved) = match started {
        Ok(p) => p,
        Err(e) => {
            let _ = transport.finish();
            return Err(e);
        }
    };
    if let Some(line) = moved {
        say(line);
        say(stop_summary(&program, &args.stops));
    }
    let ready = (|| {
        sys::install_stop_handler().map_err(|e| {
            SessionError::Input(format!("installing the SIGINT/SIGTERM handler: {e}"))
        })?;
        if let Some(rt) = &args.realtime {
            realtime(rt)?;
        }
        Ok(())
    })();
    let (mut tx, rx) = log::ring(1 << 15);
    let logger = ready.and_then(|()| match &args.log {
        Some(p) => McapLog::start(p, rx, Some(log::LogScene::new(&program)))
            .map(Some)
            .map_err(SessionError::Input),
        None => Ok(None),
    });
    let logger = match logger {
        Ok(l) => l,
        Err(e) => {
            let _ = transport.finish();
            return Err(e);
        }
    };
    say(format!("running     on {}", transport.name()));
    let report = runner::run(
        &program,
        &args.config,
        &mut MonotonicClock,
        transport.as_mut(),
        Some(&mut tx),
        sys::stop_signal,
    );
    let finish = transport.finish();
    let summary = report.stats.summary();
    say(format!("timing      {summary}"));
    let fb = &report.last_feedback;
    if fb.bad_replies > 0 {
        say(format!(
            "link        {} replies rejected{}",
            fb.bad_replies,
            fb.last_error
                .map_or(String::new(), |e| format!(" (the last: {e})"))
        ));
    }
    if report.send_dropped > 0 {
        say(format!(
            "link        {} setpoints did not fit and were dropped",
            report.send_dropped
        ));
    }
    if let Some(l) = logger {
        let outcome = report.describe();
        let records = l
            .finish(&outcome, &summary, tx.dropped)
            .map_err(SessionError::Input)?;
        say(format!(
            "log         {} ({records} records, {} dropped)",
            args.log
                .as_ref()
                .map_or(String::new(), |p| p.display().to_string()),
            tx.dropped
        ));
    }
    if let Err(e) = finish {
        // The run's exit status stands; the user learns the link did not close cleanly.
        eprintln!("warning: closing the link: {e}");
    }
    Ok(report)
}

/// Everything `cspr winch-sim` takes.
#[derive(Debug, Clone)]
pub struct SimArgs {
    pub protocol: Protocol,
    /// Take cable count, limits and start positions from this plan.
    pub plan: Option<PathBuf>,
    pub cables: Option<usize>,
    pub initial: Option<Vec<i32>>,
    /// Start this far [m] from the plan's start position (with `plan`).
    pub start_offset_m: Option<[f64; 3]>,
    pub faults: Faults,
    pub can_rate_hz: f64,
    /// SYNCs each CiA 402 state transition takes (slcan).
    pub state_syncs: u32,
    pub record: Option<PathBuf>,
    pub once: bool,
    /// Write the pty path here too (for scripts).
    pub path_file: Option<PathBuf>,
}

/// Winch positions with the platform displaced by `offset_m` from the
/// start pose of `program` (orientation kept).
fn offset_counts(
    program: &Program,
    offset_m: [f64; 3],
) -> Result<[i32; cspr_core::robot::MAX_CABLES], SessionError> {
    let mut pose = program.main.motion(0.0).pose;
    pose.position_m += nalgebra::Vector3::from(offset_m);
    let kin =
        cspr_core::kinematics::cable_kinematics(&program.robot, &cspr_core::Motion::rest(pose));
    let mut c = [0; cspr_core::robot::MAX_CABLES];
    for (j, w) in program.winches.iter().enumerate() {
        c[j] = w.counts(kin.length_m[j]).map_err(|_| {
            SessionError::Input(format!(
                "--start-offset-mm: cable {} length {:.4} m does not fit the winch's position range",
                j + 1,
                kin.length_m[j]
            ))
        })?;
    }
    Ok(c)
}

/// `cspr winch-sim`: serve until the session ends.
pub fn winch_sim(args: &SimArgs) -> Result<emulator::End, SessionError> {
    let (n, initial, speed, accel) = match &args.plan {
        Some(p) => {
            let loaded = load(p, None)?;
            let n = loaded.robot.cables.len();
            // The start pose of the program as run: prepare it like `cspr run`.
            let program = prepare(&loaded, &StopOptions::none())?;
            let (s, a) = count_limits(&loaded.winches);
            let counts = match args.start_offset_m {
                None => program.start_counts(),
                Some(d) => offset_counts(&program, d)?,
            };
            (n, counts[..n].to_vec(), s, a)
        }
        None if args.start_offset_m.is_some() => {
            return Err(SessionError::Input(
                "--start-offset-mm needs --plan (the offset is from the plan's start pose)".into(),
            ));
        }
        None => {
            let n = args.cables.unwrap_or(3);
            (
                n,
                vec![0; n],
                vec![f64::INFINITY; n],
                vec![f64::INFINITY; n],
            )
        }
    };
    if let Some(c) = args.cables
        && c != n
    {
        return Err(SessionError::Input(format!(
            "--cables {c} disagrees with the plan's {n} cables"
        )));
    }
    if !(1..=cspr_core::robot::MAX_CABLES).contains(&n) {
        return Err(SessionError::Input(format!("--cables {n}: give 1 to 6")));
    }
    let initial = match &args.initial {
        Some(v) if v.len() != n => {
            return Err(SessionError::Input(format!(
                "--initial-counts has {} values for {n} cables",
                v.len()
            )));
        }
        Some(v) => v.clone(),
        None => initial,
    };
    let emu = Emulator::open(emulator::Options {
        protocol: args.protocol,
        n,
        initial,
        max_speed: speed,
        max_accel: accel,
        can_period_s: 1.0 / args.can_rate_hz,
        state_syncs: args.state_syncs,
        faults: args.faults,
        record: args.record.clone(),
        once: args.once,
    })
    .map_err(SessionError::Input)?;
    let kind = match args.protocol {
        Protocol::Serial => "serial",
        Protocol::Slcan => "slcan",
    };
    println!("{}", emu.path());
    println!(
        "winch-sim: {n} winches ({kind}); run `cspr run PLAN --transport {kind}:{}`",
        emu.path()
    );
    if let Some(f) = &args.path_file {
        std::fs::write(f, emu.path()).map_err(input(format!("writing {}", f.display())))?;
    }
    use std::io::Write;
    let _ = std::io::stdout().flush();
    emu.run().map_err(SessionError::Input)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args() -> RunArgs {
        RunArgs {
            plan: PathBuf::from("plan.json"),
            transport: TransportSpec::Sim,
            spec: None,
            config: RunConfig::default(),
            log: None,
            assume_at_start: false,
            start_tolerance_m: 0.005,
            move_to_start: None,
            stops: StopOptions::default(),
            following_window_m: None,
            following_time_s: None,
            realtime: None,
            canopen: None,
            quiet: true,
        }
    }

    fn refused(a: &RunArgs, flag: &str) {
        match check_args(a, 10.0) {
            Err(SessionError::Input(m)) => assert!(m.starts_with(flag), "{flag}: {m}"),
            other => panic!("{flag}: expected a refusal, got {other:?}"),
        }
    }

    #[test]
    fn one_check_covers_loop_stop_and_feedback_flags() {
        assert!(check_args(&args(), 10.0).is_ok());
        let mut a = args();
        a.config.rate_hz = f64::NAN;
        refused(&a, "--rate");
        let mut a = args();
        a.stops.grid_s = 1e-6;
        refused(&a, "--stop-grid-ms");
        for w in [0.0, -1.0, f64::INFINITY, 11.0] {
            let mut a = args();
            a.following_window_m = Some(w);
            refused(&a, "--following-window-mm");
        }
        let mut a = args();
        a.following_time_s = Some(f64::NAN);
        refused(&a, "--following-time-ms");
        let mut a = args();
        a.config.rest.tolerance_m = 0.0;
        refused(&a, "--rest-tolerance-mm");
        let mut a = args();
        a.config.rest.standstill_mps = f64::NAN;
        refused(&a, "--standstill-mmps");
        let mut a = args();
        a.config.rest.timeout_s = f64::INFINITY;
        refused(&a, "--rest-timeout-s");
        let mut a = args();
        a.config.rest.settle_s = a.config.rest.timeout_s;
        refused(&a, "--rest-settle-ms");
        // The range is said in the message.
        let mut a = args();
        a.config.rest.tolerance_m = -1.0;
        let Err(SessionError::Input(m)) = check_args(&a, 10.0) else {
            panic!("refused")
        };
        assert!(m.contains("above 0 and up to 1000 mm"), "{m}");
    }
}
