//! The output stage: one pass over a planned trajectory's samples for
//! every family. [`render`] verifies the [`Prepared`] trajectory by inverse
//! dynamics and, while it does, streams each sample into
//! `trajectory.csv`, `trajectory.mcap` and a decimated [`Series`] for the
//! plots; then it asks the family for its documents and renders the plots,
//! the report and the summary. Memory stays flat in the plan's length: the
//! samples go to the [`Store`]'s files as they come, the plots keep a fixed
//! number of columns.
//!
//! Where the files go is the [`Store`]'s business: [`Staging`] writes
//! temporary files into the output directory and renames them into place
//! only when everything succeeded (`cspr plan`); [`MemoryStore`] keeps
//! them in memory (tests, benches, [`crate::plan`]).

pub mod staging;

pub use staging::{MANIFEST, Staging};

use crate::document::{PLAN_FORMAT, PlanDoc, RobotDoc, TrajectoryDoc, VerificationDoc};
use crate::family::{Documents, Figure, Prepared, TransitionSweep};
use crate::foxglove::Time;
use crate::plots::{Series, SweepCurve, path_speed_svg, plan_plots, sweep_svg};
use crate::recording::Recording;
use crate::report;
use crate::scene::TensionScale;
use crate::spec::{Spec, SpecError};
use crate::view::View;
use cspr_core::dynamics::tensions;
use cspr_core::feasibility::{Verification, VerifyOptions, verify};
use cspr_core::kinematics::cable_kinematics;
use cspr_core::transition_search::CurvePoint;
use serde_json::Value;
use std::fmt::Write as _;
use std::io::{Seek, Write};
use std::path::Path;

/// Why the outputs could not be made. Nothing is left behind: the store's
/// files are only renamed into place after every step succeeded.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The plan itself is wrong (bad input, exit 1).
    #[error(transparent)]
    Spec(#[from] SpecError),
    #[error("{action} {path}: {source}")]
    Io {
        path: String,
        action: &'static str,
        source: std::io::Error,
    },
    #[error("building {file}: {message}")]
    Build { file: String, message: String },
}

impl RenderError {
    pub fn io(path: &Path, action: &'static str, source: std::io::Error) -> RenderError {
        RenderError::Io {
            path: path.display().to_string(),
            action,
            source,
        }
    }

    fn build(file: &str, e: impl std::fmt::Display) -> RenderError {
        RenderError::Build {
            file: file.into(),
            message: e.to_string(),
        }
    }
}

/// An output file being written.
pub trait OutFile: Write + Seek {
    /// Flush and close; the file is complete when this returns `Ok`.
    fn close(self: Box<Self>) -> std::io::Result<()>;
}

/// Where output files go.
pub trait Store {
    /// A new file `name` (a plain file name).
    fn create(&mut self, name: &str) -> Result<Box<dyn OutFile>, RenderError>;
    /// How to name `name` in messages (e.g. its path).
    fn path(&self, name: &str) -> String;
}

/// Write `bytes` as the file `name` of `store`.
pub fn put(store: &mut dyn Store, name: &str, bytes: &[u8]) -> Result<(), RenderError> {
    let mut f = store.create(name)?;
    let io = |e| RenderError::Io {
        path: store.path(name),
        action: "writing",
        source: e,
    };
    f.write_all(bytes).map_err(io)?;
    f.close().map_err(io)
}

/// Output files `(name, contents)`.
pub type Files = Vec<(String, Vec<u8>)>;

type SharedFiles = std::rc::Rc<std::cell::RefCell<Files>>;

/// Files kept in memory, in the order they were closed.
#[derive(Debug, Default)]
pub struct MemoryStore {
    files: SharedFiles,
}

struct MemoryFile {
    name: String,
    buf: std::io::Cursor<Vec<u8>>,
    files: SharedFiles,
}

impl Write for MemoryFile {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.buf.write(b)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for MemoryFile {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.buf.seek(pos)
    }
}

impl OutFile for MemoryFile {
    fn close(self: Box<Self>) -> std::io::Result<()> {
        let mut files = self.files.borrow_mut();
        files.retain(|f| f.0 != self.name);
        files.push((self.name, self.buf.into_inner()));
        Ok(())
    }
}

impl MemoryStore {
    /// The files written, `(name, contents)`.
    pub fn into_files(self) -> Files {
        std::mem::take(&mut *self.files.borrow_mut())
    }
}

impl Store for MemoryStore {
    fn create(&mut self, name: &str) -> Result<Box<dyn OutFile>, RenderError> {
        Ok(Box::new(MemoryFile {
            name: name.into(),
            buf: std::io::Cursor::new(Vec::new()),
            files: self.files.clone(),
        }))
    }

    fn path(&self, name: &str) -> String {
        name.into()
    }
}

/// What rendering produced besides the files: the documents, still open
/// to additions (`cspr plan` adds whether the plan runs from rest) before
/// [`write_documents`] stores them.
#[derive(Debug, Clone)]
pub struct Rendered {
    pub plan: PlanDoc,
    pub report: Value,
    pub summary: String,
    /// The plan's verdict (exit 0 or 3).
    pub feasible: bool,
}

/// The name plots are titled with: the spec file's stem.
pub fn display_name(spec_file: &str) -> String {
    Path::new(spec_file).file_stem().map_or_else(
        || spec_file.to_string(),
        |s| s.to_string_lossy().into_owned(),
    )
}

/// `plan.json` for `spec` (the robot with its winches, the sampling) with
/// the planned `trajectory` and its verification summary.
pub fn plan_doc(
    spec: &Spec,
    spec_file: &str,
    duration_s: f64,
    trajectory: TrajectoryDoc,
    verification: VerificationDoc,
) -> PlanDoc {
    PlanDoc {
        format: PLAN_FORMAT.into(),
        spec_file: spec_file.into(),
        robot: RobotDoc::from_robot(&spec.robot_name, &spec.robot)
            .with_winches(spec.winches.as_deref()),
        sample_rate_hz: spec.sample_rate_hz,
        min_tension_n: spec.min_tension_n,
        duration_s,
        trajectory,
        verification,
        digest: None,
    }
}

/// The verification summary stored in `plan.json`.
pub fn verification_doc(v: &Verification, feasible: bool, guaranteed: bool) -> VerificationDoc {
    VerificationDoc {
        verified: feasible,
        guaranteed,
        min_tension_n: v.min_tension.value_n,
        max_tension_n: v.max_tension.value_n,
        cable_speed_mps_max: v.cable_speed_max_mps,
        cable_accel_mps2_max: v.cable_accel_max_mps2,
    }
}

/// `trajectory.csv`, written row by row as the samples come.
struct CsvSink {
    file: Option<Box<dyn OutFile>>,
    row: String,
    error: Option<std::io::Error>,
}

impl CsvSink {
    fn new(mut file: Box<dyn OutFile>, cables: usize) -> CsvSink {
        let error = file.write_all(report::csv_header(cables).as_bytes()).err();
        CsvSink {
            file: Some(file),
            row: String::with_capacity(1024),
            error,
        }
    }

    fn push(&mut self, s: &cspr_core::feasibility::Sample) {
        if self.error.is_some() {
            return;
        }
        self.row.clear();
        report::csv_row(&mut self.row, s);
        if let Some(f) = &mut self.file
            && let Err(e) = f.write_all(self.row.as_bytes())
        {
            self.error = Some(e);
        }
    }

    fn close(mut self) -> std::io::Result<()> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        match self.file.take() {
            Some(f) => f.close(),
            None => Ok(()),
        }
    }
}

/// Samples between progress updates.
const PROGRESS_STEP: u64 = 4096;

/// Verify `prepared` (one pass over its samples, streamed into
/// `trajectory.csv`, `trajectory.mcap` and the plots' series), then make
/// the family's documents and render the plots, the report and the
/// summary into `store`. `plan.json` and `report.json` are left to
/// [`write_documents`].
pub fn render(
    spec: &Spec,
    spec_file: &str,
    prepared: Prepared<'_>,
    store: &mut dyn Store,
) -> Result<Rendered, RenderError> {
    let Prepared {
        trajectory: traj,
        markers,
        figures,
        finish,
    } = prepared;
    let duration_s = traj.duration_s();
    if let Some(m) = crate::limits::samples_error(duration_s, spec.sample_rate_hz) {
        return Err(SpecError {
            path: "trajectory".into(),
            message: m,
        }
        .into());
    }
    let name = display_name(spec_file);
    let opts = VerifyOptions {
        sample_rate_hz: spec.sample_rate_hz,
        min_tension_n: spec.min_tension_n,
    };
    let view = View::new(&spec.robot, traj.as_ref(), markers);
    let mut csv = CsvSink::new(store.create("trajectory.csv")?, spec.robot.cables.len());
    let mut recording = Recording::start(
        store.create("trajectory.mcap")?,
        &spec.robot,
        &view,
        tension_scale(spec, traj.as_ref()),
        wall_clock(),
    )
    .map_err(|e| RenderError::build(&store.path("trajectory.mcap"), e))?;
    let samples = (duration_s * spec.sample_rate_hz).ceil() as u64 + 1;
    let mut series = Series::new(samples as usize);
    let task = crate::progress::task("verifying", samples);
    let mut pending = 0;
    let verification = verify(&spec.robot, traj.as_ref(), &opts, |s| {
        csv.push(s);
        recording.record(s);
        series.push(s);
        pending += 1;
        if pending == PROGRESS_STEP {
            task.advance(std::mem::take(&mut pending));
        }
    });
    task.advance(pending);
    drop(task);
    series.finish();
    csv.close().map_err(|e| RenderError::Io {
        path: store.path("trajectory.csv"),
        action: "writing",
        source: e,
    })?;
    recording
        .finish()
        .map_err(|e| RenderError::build(&store.path("trajectory.mcap"), e))?
        .close()
        .map_err(|e| RenderError::Io {
            path: store.path("trajectory.mcap"),
            action: "writing",
            source: e,
        })?;

    let docs = finish(&verification)?;
    let mut v = verification;
    v.feasible = docs.feasible;

    let plots = plan_plots(
        &series,
        &spec.robot,
        &view,
        &v,
        spec.winches.as_deref(),
        &name,
    )
    .map_err(|e| RenderError::build("the plots", e))?;
    for (file, svg) in plots {
        put(store, &file, svg.as_bytes())?;
    }
    for fig in &figures {
        render_figure(fig, &name, store)?;
    }

    let report = report_json(&v, &docs);
    let summary = summary(spec, &v, &docs);
    let plan = plan_doc(
        spec,
        spec_file,
        duration_s,
        docs.trajectory,
        verification_doc(&v, docs.feasible, docs.guarantee.holds),
    );
    Ok(Rendered {
        plan,
        report,
        summary,
        feasible: docs.feasible,
    })
}

/// Times sampled for the recording's colour scale.
const SCALE_SAMPLES: usize = 2000;

/// The recording's colour scale: the plan's tension range, from
/// [`SCALE_SAMPLES`] evenly spaced instants (before the verification, which
/// streams the recording; between them a cable may go a little beyond,
/// and is drawn at the end colour).
fn tension_scale(spec: &Spec, traj: &dyn cspr_core::Trajectory) -> TensionScale {
    let robot = &spec.robot;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..=SCALE_SAMPLES {
        let m = traj.motion(traj.duration_s() * k as f64 / SCALE_SAMPLES as f64);
        let kin = cable_kinematics(robot, &m);
        if let Ok(t) = tensions(robot, &kin, &m) {
            lo = lo.min(t.min().1);
            hi = hi.max(t.max().1);
        }
    }
    TensionScale::for_range(spec.min_tension_n, lo, hi)
}

/// Now, as a log time (the recording's `t = 0`).
fn wall_clock() -> Time {
    let ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    Time::from_nanos(ns)
}

/// `plan.json` (sealed with its digest) and `report.json`.
pub fn write_documents(store: &mut dyn Store, r: &Rendered) -> Result<(), RenderError> {
    put(store, "plan.json", &json_bytes(&r.plan.clone().sealed()))?;
    put(store, "report.json", &json_bytes(&r.report))
}

/// Pretty JSON (fields in declaration order) with a trailing newline.
pub fn json_bytes(v: &impl serde::Serialize) -> Vec<u8> {
    let mut b = serde_json::to_vec_pretty(v).unwrap_or_default();
    b.push(b'\n');
    b
}

fn render_figure(fig: &Figure, name: &str, store: &mut dyn Store) -> Result<(), RenderError> {
    match fig {
        Figure::Sweeps(sweeps) => {
            for s in sweeps {
                put(store, &s.file, curve_csv(&s.curve).as_bytes())?;
            }
            let curves: Vec<SweepCurve> = sweeps.iter().map(sweep_curve).collect();
            let svg = sweep_svg(&curves, &format!("{name}: T_min(δ) per transition"))
                .map_err(|e| RenderError::build("sweep.svg", e))?;
            put(store, "sweep.svg", svg.as_bytes())
        }
        Figure::PathSpeed(c) => {
            let svg = path_speed_svg(c, &format!("{name}: path speed and its limits"))
                .map_err(|e| RenderError::build("path_speed.svg", e))?;
            put(store, "path_speed.svg", svg.as_bytes())
        }
    }
}

fn sweep_curve(s: &TransitionSweep) -> SweepCurve {
    SweepCurve {
        label: s.label.clone(),
        points: s
            .curve
            .iter()
            .map(|c| (c.depart_phase_rad, c.min_duration.map(|d| d.duration_s)))
            .collect(),
        chosen: s.chosen,
    }
}

/// The `(δ, T_min)` curve as CSV (Fig. 7.4 analogue); an empty
/// `min_duration_s` means no feasible `T` up to the longest searched.
pub fn curve_csv(curve: &[CurvePoint]) -> String {
    let mut s = String::from("depart_phase_rad,depart_s,goal_start_s,min_duration_s,monotone\n");
    for c in curve {
        let (t, m) = match c.min_duration {
            Some(d) => (format!("{:.9}", d.duration_s), d.monotone as u8),
            None => (String::new(), 0),
        };
        let _ = writeln!(
            s,
            "{:.9},{:.9},{:.9},{t},{m}",
            c.depart_phase_rad, c.depart_s, c.goal_start_s
        );
    }
    s
}

/// `report.json`: the common keys, the family's problems, keys and
/// per-segment fields.
fn report_json(v: &Verification, docs: &Documents) -> Value {
    let mut r = report::report_json(v, &docs.guarantee, docs.equilibrium_inside);
    if let Some(segs) = r["segments"].as_array_mut() {
        for (seg, extra) in segs.iter_mut().zip(&docs.segments) {
            if let Some(seg) = seg.as_object_mut() {
                seg.extend(extra.clone());
            }
        }
    }
    if let Some(list) = r["problems"].as_array_mut() {
        list.extend(docs.problems.iter().map(|p| Value::from(p.as_str())));
    }
    if let Some(obj) = r.as_object_mut() {
        obj.extend(docs.report.clone());
    }
    r
}

/// The human summary: the robot, the family's description and problems,
/// then the verdict lines every plan shares.
fn summary(spec: &Spec, v: &Verification, docs: &Documents) -> String {
    let mut s = report::robot_line(spec);
    for line in &docs.description {
        s.push_str(line);
        s.push('\n');
    }
    for p in &docs.problems {
        let _ = writeln!(s, "  problem   {p}");
    }
    report::verification_lines(&mut s, &docs.guarantee, v);
    s
}

/// Render `prepared` into memory, documents included: every file `cspr
/// plan` would write, `(name, contents)`.
pub fn render_in_memory(
    spec: &Spec,
    spec_file: &str,
    prepared: Prepared<'_>,
) -> Result<(Rendered, Files), RenderError> {
    let mut store = MemoryStore::default();
    let r = render(spec, spec_file, prepared, &mut store)?;
    write_documents(&mut store, &r)?;
    Ok((r, store.into_files()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn spec(cycles: f64) -> Spec {
        crate::spec::validate(&json!({
            "robot": "laval-3dof",
            "trajectory": {"type": "periodic", "center": [0.0, 0.0, -1.2],
                "cos": [0.8, 0.0, 0.0], "sin": [0.0, 0.8, 0.0], "cycles": cycles},
            "sample_rate_hz": 200
        }))
        .unwrap()
    }

    /// A file that fails once `budget` bytes were written (a full disk).
    struct Failing {
        inner: Box<dyn OutFile>,
        budget: usize,
    }

    impl Write for Failing {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            if b.len() > self.budget {
                return Err(std::io::Error::other("no space left on device"));
            }
            self.budget -= b.len();
            self.inner.write(b)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            self.inner.flush()
        }
    }

    impl Seek for Failing {
        fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
            self.inner.seek(pos)
        }
    }

    impl OutFile for Failing {
        fn close(self: Box<Self>) -> std::io::Result<()> {
            self.inner.close()
        }
    }

    /// Real staging, with one file failing after `budget` bytes.
    struct FailOne {
        staging: Staging,
        name: &'static str,
        budget: usize,
    }

    impl Store for FailOne {
        fn create(&mut self, name: &str) -> Result<Box<dyn OutFile>, RenderError> {
            let f = self.staging.create(name)?;
            Ok(if name == self.name {
                Box::new(Failing {
                    inner: f,
                    budget: self.budget,
                })
            } else {
                f
            })
        }
        fn path(&self, name: &str) -> String {
            self.staging.path(name)
        }
    }

    use super::staging::tests::listing;

    /// A write failing in the middle of the stream (CSV, MCAP) or at the
    /// end (a plot) is an error naming the file, and leaves the output
    /// folder as it was: every staged file is removed.
    #[test]
    fn a_failing_write_names_the_file_and_leaves_nothing() {
        let spec = spec(2.0);
        for (name, budget) in [
            ("trajectory.csv", 50_000),
            ("trajectory.mcap", 200_000),
            ("tensions.svg", 1000),
        ] {
            let dir = tempfile::tempdir().unwrap();
            std::fs::write(dir.path().join("keep.txt"), "x").unwrap();
            let mut store = FailOne {
                staging: Staging::new(dir.path()).unwrap(),
                name,
                budget,
            };
            let prepared = crate::prepare(&spec).unwrap();
            let e = render(&spec, "t.json", prepared, &mut store).unwrap_err();
            assert!(e.to_string().contains(name), "{name}: {e}");
            assert!(listing(dir.path()).len() > 1, "temporaries while staged");
            drop(store);
            assert_eq!(listing(dir.path()), ["keep.txt"], "{name}");
        }
    }

    /// The plots keep a bounded number of samples however long the plan,
    /// and every extremum of every tension survives the decimation.
    #[test]
    fn plot_series_is_bounded_and_keeps_every_extremum() {
        let spec = spec(40.0);
        let traj = crate::prepare(&spec).unwrap().trajectory;
        let opts = VerifyOptions {
            sample_rate_hz: spec.sample_rate_hz,
            min_tension_n: spec.min_tension_n,
        };
        let samples = (traj.duration_s() * spec.sample_rate_hz).ceil() as usize + 1;
        let mut series = Series::new(samples);
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        let mut z_lo = f64::INFINITY;
        verify(&spec.robot, traj.as_ref(), &opts, |s| {
            series.push(s);
            let f = s.tensions.unwrap().tension_n;
            for j in 0..3 {
                lo[j] = lo[j].min(f[j]);
                hi[j] = hi[j].max(f[j]);
            }
            z_lo = z_lo.min(s.motion.velocity_mps.x);
        });
        series.finish();
        assert!(samples > 5 * crate::plots::PLOT_COLUMNS, "{samples}");
        assert!(series.t_s.len() < samples / 2, "{}", series.t_s.len());
        assert!(series.t_s.windows(2).all(|w| w[0] < w[1]), "time order");
        for j in 0..3 {
            let kept = series.tension_n.iter().map(|f| f.as_ref().unwrap()[j]);
            let (a, b) = kept.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
            assert_eq!((a, b), (lo[j], hi[j]), "cable {}", j + 1);
        }
        let vx = series
            .velocity_mps
            .iter()
            .map(|v| v.x)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(vx, z_lo);
    }
}
