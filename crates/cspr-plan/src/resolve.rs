//! `cspr plan`: resolve a validated spec into a trajectory, verify it by
//! inverse dynamics, and build every output document in memory.

use crate::document::{PLAN_FORMAT, PlanDoc, RobotDoc, SpringsDoc, TrajectoryDoc, VerificationDoc};
use crate::plots::{Series, plan_plots};
use crate::recording::Recording;
use crate::report;
use crate::spec::{PeriodicSpec, Spec, SpecError, TrajectorySpec};
use crate::view::{Marker, View};
use cspr_core::equivalent_spring::{EquilibriumError, EquivalentSprings, at_equilibrium};
use cspr_core::feasibility::{Verification, VerifyOptions, verify};
use cspr_core::trajectory::{Periodic, Trajectory};
use serde_json::Value;

/// Everything `plan` produces, before anything is written.
#[derive(Debug)]
pub struct Planned {
    pub plan: PlanDoc,
    pub report: Value,
    pub csv: String,
    /// `trajectory.mcap` (Foxglove recording).
    pub mcap: Vec<u8>,
    /// The overlays drawn in the recording and the plots.
    pub view: View,
    /// SVG plots `(file name, document)`.
    pub plots: Vec<(String, String)>,
    pub summary: String,
    pub feasible: bool,
    /// Further outputs `(file name, contents)`, e.g. the `(δ, T_min)`
    /// curve of each transition of a sequence.
    pub extra_files: Vec<(String, String)>,
}

/// The analytic guarantee of the natural periodic family and its conditions.
#[derive(Debug, Clone)]
pub struct Guarantee {
    pub holds: bool,
    pub conditions: Vec<(String, bool)>,
}

pub(crate) fn periodic_guarantee(
    robot: &cspr_core::Robot,
    p: &PeriodicSpec,
    springs: Option<&EquivalentSprings>,
) -> Guarantee {
    let conditions = vec![
        (
            "equilibrium inside the static workspace (all k_j > 0, Eq. 2.17)".to_string(),
            springs.is_some(),
        ),
        (
            "translation decoupled from rotation: Σ k_j Q a_j = 0 (Eqs. 2.10, 4.22–4.23)"
                .to_string(),
            springs.is_some_and(EquivalentSprings::is_linear),
        ),
        (
            "natural frequency ω = ω_n (no frequency override)".to_string(),
            p.omega_override_rps.is_none(),
        ),
        (
            "cables leave from fixed anchors (no pulleys: their exit points move, Eq. 2.17 assumes fixed b_j)"
                .to_string(),
            !robot.has_pulleys(),
        ),
    ];
    Guarantee {
        holds: conditions.iter().all(|c| c.1),
        conditions,
    }
}

pub(crate) fn springs_doc(s: &EquivalentSprings) -> SpringsDoc {
    SpringsDoc {
        stiffness_npm: s.stiffness_npm[..s.n].to_vec(),
        tension_n: s.tension_n[..s.n].to_vec(),
        total_stiffness_npm: s.total_npm,
        omega_n_rad_s: s.omega_n_rps,
        w_n: [s.w_n.x, s.w_n.y, s.w_n.z],
        coupling_residual: s.coupling,
    }
}

/// Resolve the periodic trajectory: the natural frequency from the
/// equivalent springs at the centre, unless overridden.
pub(crate) fn resolve_periodic(
    spec: &Spec,
    p: &PeriodicSpec,
    path: &str,
) -> Result<(Periodic, Option<EquivalentSprings>), SpecError> {
    let (springs, omega) = match (
        at_equilibrium(&spec.robot, &p.center_pose()),
        p.omega_override_rps,
    ) {
        (Ok(s), w) => (Some(s), w.unwrap_or(s.omega_n_rps)),
        // With an explicit frequency the centre need not be an equilibrium;
        // the guarantee is then off and only the numeric check speaks.
        (Err(_), Some(w)) => (None, w),
        (Err(EquilibriumError::Slack { cable, tension_n }), None) => {
            return Err(SpecError {
                path: format!("{path}.center"),
                message: format!(
                    "the equilibrium is outside the static workspace: cable {cable} would be slack \
                     (holding it needs {tension_n:.4} N); move the centre inside the anchors' footprint, \
                     or set `omega_rad_s` to plan a non-natural motion"
                ),
            });
        }
        (Err(EquilibriumError::Singular(s)), None) => {
            return Err(SpecError {
                path: format!("{path}.center"),
                message: format!(
                    "the structure matrix is singular at the centre (pivot ratio {:.2e}); move the centre away from the anchors' plane",
                    s.pivot_ratio
                ),
            });
        }
    };
    Ok((
        Periodic {
            center_m: p.center_m,
            cos_m: p.cos_m,
            sin_m: p.sin_m,
            omega_rps: omega,
            cycles: p.cycles,
            orientation: p.orientation,
        },
        springs,
    ))
}

/// A verified trajectory with its sample-stream outputs.
#[derive(Debug)]
pub struct Verified {
    pub verification: Verification,
    pub outputs: Outputs,
}

/// The recorded samples of a verification, as written to disk.
#[derive(Debug)]
pub struct Outputs {
    pub csv: String,
    pub mcap: Vec<u8>,
    pub view: View,
    /// SVG plots `(file name, document)`.
    pub plots: Vec<(String, String)>,
}

impl Planned {
    /// A plan with its report, summary and recorded outputs; feasible as
    /// `plan.json` records it.
    pub fn new(plan: PlanDoc, report: Value, summary: String, outputs: Outputs) -> Planned {
        let Outputs {
            csv,
            mcap,
            view,
            plots,
        } = outputs;
        Planned {
            feasible: plan.verification.verified,
            plan,
            report,
            csv,
            mcap,
            view,
            plots,
            summary,
            extra_files: Vec::new(),
        }
    }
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

/// Verify `traj` (any family) and record its samples as `trajectory.csv`,
/// `trajectory.mcap` and the SVG plots (titled with `name`), with
/// `markers` (targets, inserted points, transition starts/arrivals) drawn
/// in the recording and the plots.
pub fn verify_and_record(
    spec: &Spec,
    traj: &dyn Trajectory,
    markers: Vec<Marker>,
    name: &str,
) -> Result<Verified, SpecError> {
    if let Some(m) = crate::limits::samples_error(traj.duration_s(), spec.sample_rate_hz) {
        return Err(SpecError {
            path: "trajectory".into(),
            message: m,
        });
    }
    let opts = VerifyOptions {
        sample_rate_hz: spec.sample_rate_hz,
        min_tension_n: spec.min_tension_n,
    };
    fn output_error(e: impl std::fmt::Display) -> SpecError {
        SpecError {
            path: String::new(),
            message: format!("building the outputs: {e}"),
        }
    }
    let view = View::new(&spec.robot, traj, markers);
    let mut recording =
        Recording::start(&spec.robot, &view, spec.min_tension_n).map_err(output_error)?;
    let mut csv = report::csv_header(spec.robot.cables.len());
    let samples = (traj.duration_s() * spec.sample_rate_hz).ceil() as u64 + 1;
    let mut series = Series::new(samples as usize);
    let task = crate::progress::task("verifying", samples);
    let mut pending = 0;
    let verification = verify(&spec.robot, traj, &opts, |s| {
        report::csv_row(&mut csv, s);
        recording.record(s);
        series.push(s);
        pending += 1;
        if pending == 1024 {
            task.advance(std::mem::take(&mut pending));
        }
    });
    task.advance(pending);
    drop(task);
    let plots =
        plan_plots(&series, &spec.robot, &view, &verification, name).map_err(output_error)?;
    Ok(Verified {
        verification,
        outputs: Outputs {
            csv,
            mcap: recording.finish().map_err(output_error)?,
            view,
            plots,
        },
    })
}

/// The name plots are titled with: the spec file's stem.
pub fn display_name(spec_file: &str) -> String {
    std::path::Path::new(spec_file).file_stem().map_or_else(
        || spec_file.to_string(),
        |s| s.to_string_lossy().into_owned(),
    )
}

/// Plan and verify `spec`. Errors are spec errors (exit 1).
pub fn plan(spec: &Spec, spec_file: &str) -> Result<Planned, SpecError> {
    match &spec.trajectory {
        TrajectorySpec::Periodic(p) => plan_periodic(spec, p, spec_file),
        TrajectorySpec::Sequence(s) => crate::sequence::plan_sequence(spec, s, spec_file),
        TrajectorySpec::PointToPoint(p) => crate::point_to_point::plan(spec, p, spec_file),
        TrajectorySpec::Path(p) => crate::path::plan(spec, p, spec_file),
    }
}

/// A platform that rises to an anchor is a spec error whose fix is `fix`.
pub fn check_below_anchors(v: &Verification, fix: &str) -> Result<(), SpecError> {
    match v.above_anchor {
        Some(a) => Err(SpecError {
            path: "trajectory".into(),
            message: format!(
                "the platform reaches the height of cable {}'s anchor at t = {:.4} s (position {:.3?}); \
                 the robot must stay suspended below its anchors: {fix}",
                a.cable, a.t_s, a.position_m
            ),
        }),
        None => Ok(()),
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

fn plan_periodic(spec: &Spec, p: &PeriodicSpec, spec_file: &str) -> Result<Planned, SpecError> {
    let item = crate::rotation::resolve_item(spec, p, "trajectory")?;
    let (traj, springs, guarantee) = (&item.translation, &item.springs, &item.guarantee);
    let Verified {
        verification: v,
        outputs,
    } = verify_and_record(
        spec,
        item.trajectory.as_ref(),
        Vec::new(),
        &display_name(spec_file),
    )?;
    check_below_anchors(
        &v,
        "lower `trajectory.center` or reduce the vertical amplitude",
    )?;
    let plan = plan_doc(
        spec,
        spec_file,
        item.trajectory.duration_s(),
        TrajectoryDoc::Periodic(item.doc.clone()),
        verification_doc(&v, v.feasible, guarantee.holds),
    );
    let mut report = report::report_json(&v, guarantee, springs.is_some());
    if let Some(r) = &item.rotation_report {
        report["rotation"] = r.clone();
    }
    let mut summary = report::summary(
        spec,
        traj.omega_rps,
        traj.cycles,
        springs.as_ref(),
        guarantee,
        &v,
    );
    if let Some(r) = &item.rotation_report
        && let Some(count) = r["cycles_count"].as_str()
    {
        let end = item.trajectory.motion(item.trajectory.duration_s());
        let _ = std::fmt::Write::write_fmt(
            &mut summary,
            format_args!(
                "rotation    `cycles` {} counts {count} (the slower motion): {:.3} translation periods; ends at θ = {:.4} rad, θ̇ = {:.4} rad/s\n",
                r["cycles"],
                traj.cycles,
                cspr_core::trajectory::pendulum::planar_angle(&end.pose),
                end.angular_velocity_rps.z
            ),
        );
    }
    Ok(Planned::new(plan, report, summary, outputs))
}
