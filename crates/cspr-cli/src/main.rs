//! `cspr`: plan, verify and write dynamic trajectories for cable-suspended
//! parallel robots.
//!
//! Exit codes: 0 feasible, 3 planned but infeasible, 1 bad input or IO
//! error, 2 usage error. `cspr run`: 0 completed and rest confirmed, 3
//! refused before moving, 4 stopped on request and rest confirmed, 5 stopped
//! on fault and rest confirmed, 6 alarm: rest not confirmed, 1, 2 as above.

mod output;
mod progress;

use cspr_plan::spec;

use anyhow::Context;
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(
    name = "cspr",
    version,
    about = "Dynamic trajectory planning for cable-suspended parallel robots"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Plan a trajectory from a JSON spec, verify it by inverse dynamics and
    /// write plan.json, report.json, trajectory.csv, trajectory.mcap (open it in
    /// Foxglove) and the SVG plots (tensions, motion, path) into the output directory.
    ///
    /// Exit status: 0 feasible, 3 planned but infeasible (report.json says
    /// where), 1 bad input or IO error.
    Plan {
        /// The spec file (see README.md and examples/).
        spec: PathBuf,
        /// Output directory (created if missing; existing outputs are replaced).
        #[arg(short, long, default_value = "out")]
        out: PathBuf,
        /// Do not print the summary.
        #[arg(short, long)]
        quiet: bool,
    },
    /// Regions for the target after point N of a point-to-point spec (thesis
    /// Sec. 5.5.1, 6.4.2): where the next target can be reached in one leg,
    /// and where an intermediate point before the spec's next target may go.
    /// Three-cable point mass: exact polygons (attainable.csv,
    /// intermediate.csv, intersection.csv, region.svg); rigid platform or
    /// redundant robot (more cables than DOF): a screened grid (grid.csv).
    /// Both write region.json.
    Region {
        /// A spec with a `point_to_point` trajectory.
        spec: PathBuf,
        /// The previous point (numbered from 1 as in the spec's `points`).
        #[arg(long)]
        after: usize,
        /// Output directory (created if missing).
        #[arg(short, long, default_value = "out-region")]
        out: PathBuf,
        /// Height of the next point [m] (default: the spec's next target).
        #[arg(long, allow_negative_numbers = true)]
        z: Option<f64>,
        /// Grid axes, comma-separated from x, y, z, tilt, azimuth, torsion
        /// (default x,y,tilt; x,y for a point mass; unset azimuth follows the position).
        #[arg(long, value_delimiter = ',')]
        axes: Vec<String>,
        /// Candidates per grid axis, comma-separated (default: the spec's `search.grid`).
        #[arg(long, value_delimiter = ',')]
        grid: Vec<usize>,
        /// Instead: the reach map — the cells of an x,y grid on the plane of
        /// point N where the platform can be brought to rest with at most
        /// K swing points (reach.csv, reach.svg, region.json).
        #[arg(long)]
        swings: Option<usize>,
        /// Do not print the summary.
        #[arg(short, long)]
        quiet: bool,
    },
    /// Print the JSON Schema of the spec (point your editor at it for
    /// completion and checks: `cspr schema > cspr-spec.schema.json`).
    Schema,
    /// Stream a verified plan to the winches at a fixed rate, with the
    /// safety supervisor: verified stop trajectories to rest on SIGINT/SIGTERM,
    /// drive faults, missing acknowledgements or missed deadlines. A stop
    /// request waits on the plan for the next departure with a verified stop
    /// (at most --max-stop-wait-s). The drives must report the plan's start
    /// pose; --move-to-start moves the robot there first. Every tick each
    /// winch's reported position is compared with its command (a following
    /// error stops the robot); when the motion has ended the final position
    /// is held until every drive reports its rest length within
    /// --rest-tolerance-mm at standstill (at most --rest-timeout-s).
    ///
    /// Exit status: 0 completed and rest confirmed; 3 refused before moving
    /// (plan checks, start pose, every start-up failure of the link or the
    /// drives; the message says why); 4 stopped on request and rest
    /// confirmed; 5 stopped on fault (drive fault, following error, protocol
    /// errors, missing acknowledgements, deadline misses) and rest
    /// confirmed; 6 ALARM: rest not confirmed (link lost, a drive faulted,
    /// stalled or off its rest length; the message names the winches and
    /// their offsets); 1 bad input or IO error.
    Run(RunCmd),
    /// Emulate the winches on a pseudo-terminal (cspr serial protocol, or
    /// slcan with CiA 402 drives); prints the pty path for `cspr run`.
    WinchSim(WinchSimCmd),
    /// Import a robot from another tool's model files and write the spec's
    /// `robot` object (platform mass and inertia about the centre of mass,
    /// cables with base, attachment from the centre of mass, pulleys, tension
    /// limit). Use it in a spec as `"robot": {"file": "robot.json"}`.
    /// Models cspr cannot represent (several links, spring cables, joints
    /// other than 6-DOF spatial or 3-DOF translational) are refused naming
    /// the element.
    #[command(subcommand)]
    Import(ImportCmd),
}

#[derive(Debug, Subcommand)]
enum ImportCmd {
    /// A CASPR model (darwinlau/CASPR data/model_config/models): the bodies
    /// and cables XML files; `base_rotating_pulley` attachments become pulleys.
    Caspr {
        /// The `X_bodies.xml` file (one `link_rigid`).
        #[arg(long)]
        bodies: PathBuf,
        /// The `X_cables.xml` file.
        #[arg(long)]
        cables: PathBuf,
        /// The `cable_set` id (default: the file's `default_cable_set`).
        #[arg(long)]
        cable_set: Option<String>,
        /// Write the robot object here (atomically; default: standard output).
        #[arg(short, long)]
        out: Option<PathBuf>,
    },
    /// A WireX robot file (`.wcrfx`, WireX config/robots); a base `radius`
    /// becomes a pulley swivelling about the base frame's z axis.
    Wirex {
        /// The `.wcrfx` file.
        file: PathBuf,
        /// Write the robot object here (atomically; default: standard output).
        #[arg(short, long)]
        out: Option<PathBuf>,
    },
}

#[derive(Debug, clap::Args)]
struct RunCmd {
    /// The plan (plan.json written by `cspr plan`).
    plan: PathBuf,
    /// `sim`, `serial:PATH[?baud=N]`, `slcan:PATH[?baud=N]` or `socketcan:IFACE`.
    #[arg(short, long, default_value = "sim")]
    transport: cspr_rt::transport::TransportSpec,
    /// Loop rate [Hz].
    #[arg(short, long, default_value_t = 500.0)]
    rate: f64,
    /// Re-verify against the robot (and winches) of this spec instead of the plan's.
    #[arg(long)]
    spec: Option<PathBuf>,
    /// Write the MCAP log here.
    #[arg(long)]
    log: Option<PathBuf>,
    /// Skip the start-pose check against the drives' positions.
    #[arg(long)]
    assume_at_start: bool,
    /// Start-pose tolerance per cable [mm].
    #[arg(long, default_value_t = 2.0)]
    start_tolerance_mm: f64,
    /// When the drives report the robot off the plan's start pose: find its
    /// pose from the reported cable lengths and move it to the start first,
    /// slowly along a straight line inside the static workspace (verified
    /// like the plan). Without it the run is refused.
    #[arg(long)]
    move_to_start: bool,
    /// Fastest any platform point moves during --move-to-start [m/s]
    /// (accelerations stay below 2 % of gravity).
    #[arg(long, default_value_t = 0.05)]
    move_speed_mps: f64,
    /// Spacing of the precomputed stop departures [ms] (departures without a
    /// verified stop are left out, see --max-stop-wait-s).
    #[arg(long, default_value_t = 100.0)]
    stop_grid_ms: f64,
    /// Longest stop trajectory searched [s].
    #[arg(long, default_value_t = 12.0)]
    max_stop_s: f64,
    /// Longest lead-in from rest (before plan time 0, arriving in the plan's
    /// initial state) and lead-out to rest (from its final state) searched [s].
    #[arg(long, default_value_t = 60.0)]
    max_lead_s: f64,
    /// Longest the robot may keep following the plan after a stop request
    /// before a verified stop departs [s]. Departures inside transitions may
    /// have no verified stop; a plan with a longer stretch without one is refused.
    #[arg(long, default_value_t = 2.0)]
    max_stop_wait_s: f64,
    /// Missed deadlines (1–64) within --miss-window-s that trigger a stop.
    #[arg(long, default_value_t = 10)]
    max_misses: u32,
    #[arg(long, default_value_t = 1.0)]
    miss_window_s: f64,
    /// Missing acknowledgements for this long trigger a stop [ms].
    #[arg(long, default_value_t = 100.0)]
    ack_timeout_ms: f64,
    /// Following-error window for every winch [mm of cable]: a reported
    /// position further than this from its command, for longer than
    /// --following-time-ms, stops the robot (default: each winch's
    /// `following_window_m` in the spec, else 20 mm).
    #[arg(long)]
    following_window_mm: Option<f64>,
    /// How long the following window may be exceeded [ms] (default: each
    /// winch's `following_time_s`, else 50 ms).
    #[arg(long)]
    following_time_ms: Option<f64>,
    /// Rest is confirmed when every winch reports its rest length within
    /// this [mm]...
    #[arg(long, default_value_t = 2.0)]
    rest_tolerance_mm: f64,
    /// ...at standstill: moving less than this on average [mm/s]...
    #[arg(long, default_value_t = 5.0)]
    standstill_mmps: f64,
    /// ...for this long [ms].
    #[arg(long, default_value_t = 100.0)]
    rest_settle_ms: f64,
    /// Longest wait for the drives to confirm rest after the motion ended
    /// [s]; then the run ends in an alarm (exit 6).
    #[arg(long, default_value_t = 2.0)]
    rest_timeout_s: f64,
    /// mlockall, SCHED_FIFO and (with --cpu) CPU pinning.
    #[arg(long)]
    realtime: bool,
    /// SCHED_FIFO priority with --realtime.
    #[arg(long, default_value_t = 80)]
    priority: i32,
    /// Pin the loop to this CPU with --realtime.
    #[arg(long)]
    cpu: Option<usize>,
    /// CANopen network (JSON: bit rate, node ids, PDO numbers, heartbeat,
    /// timeouts, following-error windows; docs/canopen.md). Without it:
    /// nodes 1…n = cables, RPDO3/TPDO3, 1 Mbit/s, heartbeat 100 ms.
    #[arg(long, value_name = "FILE")]
    canopen: Option<PathBuf>,
    #[arg(short, long)]
    quiet: bool,
}

#[derive(Debug, clap::Args)]
struct WinchSimCmd {
    /// `serial` (cspr protocol) or `slcan` (CiA 402 drives behind an slcan adapter).
    #[arg(long, default_value = "serial")]
    protocol: String,
    /// Take the cable count, winch limits and start pose from this plan.
    #[arg(long)]
    plan: Option<PathBuf>,
    /// Number of winches (without --plan).
    #[arg(long)]
    cables: Option<usize>,
    /// Start positions [counts], comma-separated (overrides --plan's start pose).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    initial_counts: Option<Vec<i32>>,
    /// Start with the platform displaced by X,Y,Z [mm] from --plan's start
    /// pose (the drives report the matching cable lengths), e.g. to try
    /// `cspr run --move-to-start`.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, num_args = 1)]
    start_offset_mm: Option<Vec<f64>>,
    /// Fault: close the link after N setpoints (serial) or SYNCs (slcan).
    #[arg(long)]
    drop_after: Option<u64>,
    /// Fault: delay every reply by this many milliseconds.
    #[arg(long)]
    delay_ms: Option<u64>,
    /// Fault: report a drive fault after N setpoints, as `N` (winch 1) or `N:WINCH`.
    #[arg(long)]
    fault_after: Option<String>,
    /// Fault: corrupt the reply to setpoint N.
    #[arg(long)]
    corrupt_at: Option<u64>,
    /// Fault: a winch stops moving after N setpoints, silently (no fault
    /// bit; it keeps answering with its stuck position), as `N` (winch 1) or `N:WINCH`.
    #[arg(long)]
    stall_after: Option<String>,
    /// Fault (serial): every STATUS claims this many winches (a
    /// misconfigured controller).
    #[arg(long)]
    status_cables: Option<usize>,
    /// Loop rate assumed on CAN, which carries no timestamps [Hz].
    #[arg(long, default_value_t = 500.0)]
    can_rate: f64,
    /// SYNCs each CiA 402 state transition of an emulated drive takes (slcan, 1–100).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100))]
    state_syncs: u32,
    /// Write every setpoint received (CSV) here when the session ends.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Exit when the first session ends (BYE, or slcan close).
    #[arg(long)]
    once: bool,
    /// Also write the pty path into this file.
    #[arg(long)]
    path_file: Option<PathBuf>,
}

/// A failure with its exit code.
#[derive(Debug)]
enum Failure {
    /// Bad input or IO error: exit 1.
    Input(anyhow::Error),
    /// `cspr run` / `winch-sim` ended with this code.
    Code(u8),
}

fn run_run(c: RunCmd) -> Result<bool, Failure> {
    use cspr_rt::session;
    let args = session::RunArgs {
        plan: c.plan,
        transport: c.transport,
        spec: c.spec,
        config: cspr_rt::runner::RunConfig {
            rate_hz: c.rate,
            max_misses: c.max_misses,
            miss_window_s: c.miss_window_s,
            ack_timeout_s: c.ack_timeout_ms * 1e-3,
            rest: cspr_rt::rest::RestOptions {
                tolerance_m: c.rest_tolerance_mm * 1e-3,
                standstill_mps: c.standstill_mmps * 1e-3,
                settle_s: c.rest_settle_ms * 1e-3,
                timeout_s: c.rest_timeout_s,
            },
        },
        log: c.log,
        assume_at_start: c.assume_at_start,
        start_tolerance_m: c.start_tolerance_mm * 1e-3,
        move_to_start: c
            .move_to_start
            .then_some(cspr_rt::move_to_start::MoveOptions {
                max_speed_mps: c.move_speed_mps,
            }),
        stops: cspr_rt::supervisor::StopOptions {
            grid_s: c.stop_grid_ms * 1e-3,
            max_duration_s: c.max_stop_s,
            max_lead_s: c.max_lead_s,
            max_wait_s: c.max_stop_wait_s,
        },
        following_window_m: c.following_window_mm.map(|w| w * 1e-3),
        following_time_s: c.following_time_ms.map(|t| t * 1e-3),
        realtime: c.realtime.then_some(session::Realtime {
            priority: c.priority,
            cpu: c.cpu,
        }),
        canopen: c.canopen,
        quiet: c.quiet,
    };
    match session::run(&args) {
        Ok(report) => {
            let code = report.exit_code();
            let msg = report.describe();
            if code == 0 {
                if !c.quiet {
                    println!("outcome     {msg}");
                }
                Ok(true)
            } else {
                eprintln!("{msg}");
                Err(Failure::Code(code))
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            Err(Failure::Code(e.exit_code()))
        }
    }
}

/// A winch-sim fault given as `N` (winch 1) or `N:WINCH`.
fn count_and_winch(flag: &str, v: Option<&str>) -> Result<Option<(u64, usize)>, Failure> {
    let Some(s) = v else {
        return Ok(None);
    };
    let (n, w) = s.split_once(':').unwrap_or((s, "1"));
    match (n.parse(), w.parse()) {
        (Ok(n), Ok(w)) => Ok(Some((n, w))),
        _ => Err(Failure::Input(anyhow::anyhow!(
            "{flag} `{s}`: give N or N:WINCH (winches numbered from 1)"
        ))),
    }
}

fn run_winch_sim(c: WinchSimCmd) -> Result<bool, Failure> {
    use cspr_rt::emulator::{Faults, Protocol};
    let protocol = match c.protocol.as_str() {
        "serial" => Protocol::Serial,
        "slcan" => Protocol::Slcan,
        other => {
            return Err(Failure::Input(anyhow::anyhow!(
                "--protocol `{other}`: use `serial` or `slcan`"
            )));
        }
    };
    let fault_after = count_and_winch("--fault-after", c.fault_after.as_deref())?;
    let stall_after = count_and_winch("--stall-after", c.stall_after.as_deref())?;
    if let Some(n) = c.status_cables
        && !(1..=8).contains(&n)
    {
        return Err(Failure::Input(anyhow::anyhow!(
            "--status-cables {n}: give 1 to 8"
        )));
    }
    let start_offset_m = match c.start_offset_mm.as_deref() {
        None => None,
        Some(&[x, y, z]) if [x, y, z].iter().all(|v| v.is_finite()) => {
            Some([x * 1e-3, y * 1e-3, z * 1e-3])
        }
        Some(_) => {
            return Err(Failure::Input(anyhow::anyhow!(
                "--start-offset-mm: give three finite values X,Y,Z in millimetres"
            )));
        }
    };
    if start_offset_m.is_some() && c.initial_counts.is_some() {
        return Err(Failure::Input(anyhow::anyhow!(
            "--start-offset-mm and --initial-counts both set the start positions: give one"
        )));
    }
    let args = cspr_rt::session::SimArgs {
        protocol,
        plan: c.plan,
        cables: c.cables,
        initial: c.initial_counts,
        start_offset_m,
        faults: Faults {
            drop_after: c.drop_after,
            delay: c.delay_ms.map(std::time::Duration::from_millis),
            fault_after,
            corrupt_at: c.corrupt_at,
            stall_after,
            status_cables: c.status_cables,
        },
        can_rate_hz: c.can_rate,
        state_syncs: c.state_syncs,
        record: c.record,
        once: c.once,
        path_file: c.path_file,
    };
    match cspr_rt::session::winch_sim(&args) {
        Ok(end) => {
            println!("winch-sim: {end:?}");
            Ok(true)
        }
        Err(e) => {
            eprintln!("error: {e}");
            Err(Failure::Code(e.exit_code()))
        }
    }
}

fn run_import(c: ImportCmd) -> Result<bool, Failure> {
    let read = |p: &Path| {
        std::fs::read_to_string(p)
            .with_context(|| format!("reading {}", p.display()))
            .map_err(Failure::Input)
    };
    let (imported, out) = match &c {
        ImportCmd::Caspr {
            bodies,
            cables,
            cable_set,
            out,
        } => {
            let (b, k) = (read(bodies)?, read(cables)?);
            let imported = cspr_plan::import::caspr(&b, &k, cable_set.as_deref())
                .with_context(|| {
                    format!(
                        "importing CASPR model {} + {}",
                        bodies.display(),
                        cables.display()
                    )
                })
                .map_err(Failure::Input)?;
            (imported, out)
        }
        ImportCmd::Wirex { file, out } => {
            let imported = cspr_plan::import::wirex(&read(file)?)
                .with_context(|| format!("importing WireX robot {}", file.display()))
                .map_err(Failure::Input)?;
            (imported, out)
        }
    };
    let bytes = output::json_bytes(&imported.robot);
    match out {
        None => print!("{}", String::from_utf8_lossy(&bytes)),
        Some(path) => {
            let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
            let name = path
                .file_name()
                .with_context(|| format!("-o {}: not a file name", path.display()))
                .map_err(Failure::Input)?
                .to_string_lossy()
                .into_owned();
            output::write_all(dir.unwrap_or(Path::new(".")), &[(name, bytes)], false)
                .map_err(Failure::Input)?;
            eprintln!("wrote {}", path.display());
        }
    }
    for n in &imported.notes {
        eprintln!("note: {n}");
    }
    Ok(true)
}

fn read_spec(path: &Path) -> anyhow::Result<spec::Spec> {
    let bytes = std::fs::read(path).with_context(|| format!("reading spec {}", path.display()))?;
    let value =
        spec::parse_json_bytes(&bytes).with_context(|| format!("spec {}", path.display()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    spec::validate_in(&value, dir).with_context(|| format!("spec {}", path.display()))
}

fn run_plan(spec_path: &Path, out: &Path, quiet: bool) -> Result<bool, Failure> {
    use cspr_plan::output::{RenderError, Staging, render, write_documents};
    let spec = read_spec(spec_path).map_err(Failure::Input)?;
    let spec_file = spec_path.display().to_string();
    let context = || format!("spec {}", spec_path.display());
    let prepared = cspr_plan::prepare(&spec)
        .with_context(context)
        .map_err(Failure::Input)?;
    // Dropped on any error below: every staged file is removed.
    let mut staging = Staging::new(out).map_err(|e| Failure::Input(e.into()))?;
    let failure = |e: RenderError| match e {
        RenderError::Spec(e) => Failure::Input(anyhow::Error::from(e).context(context())),
        e => Failure::Input(e.into()),
    };
    let mut rendered = render(&spec, &spec_file, prepared, &mut staging).map_err(failure)?;
    let from_rest = runnable_from_rest(&rendered.plan);
    if let Some(r) = rendered.report.as_object_mut() {
        r.insert("runnable_from_rest".into(), from_rest.runnable.into());
        r.insert("run_from_rest".into(), from_rest.json);
    }
    rendered.summary.push_str(&from_rest.line);
    write_documents(&mut staging, &rendered).map_err(failure)?;
    let names = staging.commit().map_err(failure)?;
    if !quiet {
        println!("cspr plan {}", spec_path.display());
        print!("{}", rendered.summary);
        let names: Vec<String> = names
            .iter()
            .map(|n| out.join(n).display().to_string())
            .collect();
        println!("wrote       {}", names.join(", "));
    }
    Ok(rendered.feasible)
}

/// Whether `cspr run` can run a plan from rest to rest: its verified
/// lead-in and lead-out, found by the very search `cspr run` uses.
struct FromRest {
    runnable: bool,
    json: serde_json::Value,
    line: String,
}

fn runnable_from_rest(plan: &cspr_plan::document::PlanDoc) -> FromRest {
    let stops = cspr_rt::supervisor::StopOptions::default();
    let found = cspr_rt::session::from_doc(plan.clone(), None)
        .map_err(|e| e.to_string())
        .and_then(|l| cspr_rt::session::rest_to_rest(&l, &stops).map_err(|e| e.to_string()));
    match found {
        Ok(r) => FromRest {
            runnable: true,
            json: serde_json::json!({
                "reason": null,
                "lead_in_s": r.lead_in_s(),
                "lead_out_s": r.lead_out_s(),
                "duration_s": r.lead_in_s() + plan.duration_s + r.lead_out_s(),
            }),
            line: format!(
                "from rest   runnable: lead-in {:.3} s before t = 0, lead-out {:.3} s after the end (`cspr run`)\n",
                r.lead_in_s(),
                r.lead_out_s()
            ),
        },
        Err(reason) => FromRest {
            runnable: false,
            line: format!("from rest   not runnable: {reason}\n"),
            json: serde_json::json!({
                "reason": reason,
                "lead_in_s": null,
                "lead_out_s": null,
                "duration_s": null,
            }),
        },
    }
}

fn run_region(
    spec_path: &Path,
    req: &cspr_plan::region::RegionRequest,
    out: &Path,
    quiet: bool,
) -> Result<bool, Failure> {
    let spec = read_spec(spec_path).map_err(Failure::Input)?;
    let result = cspr_plan::region::regions(&spec, &spec_path.display().to_string(), req)
        .with_context(|| format!("spec {}", spec_path.display()))
        .map_err(Failure::Input)?;
    output::write_all(out, &result.files, true).map_err(Failure::Input)?;
    if !quiet {
        print!("{}", result.summary);
        let names: Vec<String> = result
            .files
            .iter()
            .map(|(n, _)| out.join(n).display().to_string())
            .collect();
        println!("wrote         {}", names.join(", "));
    }
    Ok(true)
}

fn region_request(
    after: usize,
    z: Option<f64>,
    axes: &[String],
    grid: Vec<usize>,
    swings: Option<usize>,
) -> Result<cspr_plan::region::RegionRequest, Failure> {
    let axes = axes
        .iter()
        .map(|a| {
            cspr_plan::region::Axis::parse(a.trim()).ok_or_else(|| {
                Failure::Input(anyhow::anyhow!(
                    "--axes: unknown axis `{a}`; use x, y, z, tilt, azimuth or torsion"
                ))
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    if !(axes.is_empty() || (2..=3).contains(&axes.len())) {
        return Err(Failure::Input(anyhow::anyhow!(
            "--axes: give two or three axes"
        )));
    }
    if grid.iter().any(|&n| !(1..=400).contains(&n)) {
        return Err(Failure::Input(anyhow::anyhow!(
            "--grid: each count must be between 1 and 400"
        )));
    }
    Ok(cspr_plan::region::RegionRequest {
        after,
        z_m: z,
        axes,
        grid: (!grid.is_empty()).then_some(grid),
        swings,
    })
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Plan { spec, out, quiet } => {
            progress::install(quiet);
            run_plan(&spec, &out, quiet)
        }
        Command::Region {
            spec,
            after,
            out,
            z,
            axes,
            grid,
            swings,
            quiet,
        } => region_request(after, z, &axes, grid, swings)
            .and_then(|req| run_region(&spec, &req, &out, quiet)),
        Command::Schema => {
            let schema = cspr_plan::schema::spec_schema();
            print!("{}", String::from_utf8_lossy(&output::json_bytes(&schema)));
            Ok(true)
        }
        Command::Run(c) => run_run(c),
        Command::WinchSim(c) => run_winch_sim(c),
        Command::Import(c) => run_import(c),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(3),
        Err(Failure::Input(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
        Err(Failure::Code(c)) => ExitCode::from(c),
    }
}
