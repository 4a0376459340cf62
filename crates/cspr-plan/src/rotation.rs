//! A periodic spec resolved with its rotation family: the planar pendulum
//! (Ch. 3) or the 6-DOF constant tilt (Ch. 4), with the conditions under
//! which the thesis' guarantee holds. Where the geometry differs from the
//! thesis' (e.g. a coupling `Σ k_j a_j ≠ 0`, another 6-DOF architecture),
//! the closed forms are still used to build the motion, the guarantee is
//! reported off, and the numeric verification decides.

use crate::document::{PeriodicDoc, RotationDoc};
use crate::document::{SpringsDoc, TrajectoryDoc};
use crate::family::{Documents, Guarantee, Prepared, check_below_anchors};
use crate::spec::{PendulumAmplitude, PeriodicSpec, RotationSpec, Spec, SpecError};
use cspr_core::equivalent_spring::{EquilibriumError, EquivalentSprings, at_equilibrium};
use cspr_core::trajectory::pendulum::{PendulumStart, pendulum_model, planar_angle};
use cspr_core::trajectory::tilt::{circle_amplitude, thesis_architecture};
use cspr_core::trajectory::{Periodic, PlanarPendulum, TiltPeriodic, Trajectory};
use serde_json::{Value, json};
use std::f64::consts::FRAC_PI_2;
use std::sync::Arc;

/// A periodic item ready to verify.
#[derive(Clone)]
pub struct ResolvedPeriodic {
    pub trajectory: Arc<dyn Trajectory>,
    /// The translation (and the constant orientation when there is no rotation).
    pub translation: Periodic,
    pub springs: Option<EquivalentSprings>,
    pub guarantee: Guarantee,
    pub doc: PeriodicDoc,
    /// The rotation's numbers for `report.json`.
    pub rotation_report: Option<Value>,
    /// The one period of the whole motion; `None` if rotation and
    /// translation have incommensurate periods.
    pub period_s: Option<f64>,
}

impl std::fmt::Debug for ResolvedPeriodic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ResolvedPeriodic")
            .field("translation", &self.translation)
            .field("guarantee", &self.guarantee)
            .field("period_s", &self.period_s)
            .finish_non_exhaustive()
    }
}

fn spec_err(path: String, message: String) -> SpecError {
    SpecError { path, message }
}

/// Resolve the periodic item at `path` with its rotation family.
pub fn resolve_item(
    spec: &Spec,
    p: &PeriodicSpec,
    path: &str,
) -> Result<ResolvedPeriodic, SpecError> {
    let (mut translation, springs) = resolve_periodic(spec, p, path)?;
    let mut guarantee = periodic_guarantee(&spec.robot, p, springs.as_ref());
    let mut doc = PeriodicDoc::from_periodic(
        &translation,
        p.shape,
        p.omega_override_rps.is_none(),
        springs.as_ref().map(springs_doc),
    );
    let period = translation.period_s();
    let rpath = format!("{path}.rotation");
    let (trajectory, rotation_report, period_s, conditions): (Arc<dyn Trajectory>, _, _, _) =
        match p.rotation {
            None => (Arc::new(translation), None, Some(period), Vec::new()),
            Some(RotationSpec::Pendulum { amplitude, start }) => {
                let center = p.center_pose();
                let model = pendulum_model(&spec.robot, &center).map_err(|e| {
                    spec_err(
                        format!("{path}.center"),
                        format!(
                            "a pendulum rotation needs the equivalent springs at the centre: {e}"
                        ),
                    )
                })?;
                let w = translation.omega_rps;
                let theta_c = planar_angle(&center);
                let (theta0, field) = match amplitude {
                    PendulumAmplitude::Angle(a) => (a, "amplitude_rad"),
                    PendulumAmplitude::Ratio(j) => (
                        model.amplitude_for_ratio(j, w).map_err(|(lo, hi)| {
                            spec_err(
                                format!("{rpath}.frequency_ratio"),
                                format!(
                                    "J = {j} has no amplitude θ₀ in (0, π/2] (Eq. 3.38): for this robot \
                                     and centre J must lie in [{lo:.4}, {hi:.4})"
                                ),
                            )
                        })?,
                        "frequency_ratio",
                    ),
                };
                if theta_c.abs() + theta0 > FRAC_PI_2 + 1e-12 {
                    return Err(spec_err(
                        format!("{rpath}.{field}"),
                        format!(
                            "θ_c ± θ₀ = {theta_c:.4} ± {theta0:.4} rad leaves [−π/2, π/2]: the platform \
                             would flip (Eq. 3.3); reduce the amplitude or the centre orientation"
                        ),
                    ));
                }
                // `cycles` counts whole periods of the slower motion, so a
                // coupled plan ends where it began on that motion (issue 11:
                // counted in translation periods, a pure rotation ended
                // mid-swing). A pure rotation (no translation amplitude)
                // counts rotation periods; the faster motion of a coupled
                // pair with other periods ends where it is then (reported).
                let t_rot = std::f64::consts::TAU / model.rotation_frequency(theta0);
                let moving = translation.cos_m.norm() > 0.0 || translation.sin_m.norm() > 0.0;
                let counts_rotation = !moving || t_rot > period;
                let counted_s = if counts_rotation { t_rot } else { period };
                translation.cycles = p.cycles * counted_s / period;
                doc.cycles = translation.cycles;
                doc.duration_s = translation.duration_s();
                let traj = PlanarPendulum {
                    translation,
                    theta_center_rad: theta_c,
                    amplitude_rad: theta0,
                    omega_1_rps: model.omega_1_rps,
                    start,
                };
                let omega_r = model.rotation_frequency(theta0);
                let ratio = (omega_r / w).powi(2);
                debug_assert!((traj.rotation_period_s() - t_rot).abs() <= 1e-9 * t_rot);
                let start_name = match start {
                    PendulumStart::Zero => "zero",
                    PendulumStart::Amplitude => "amplitude",
                };
                doc.rotation = Some(RotationDoc::Pendulum {
                    theta_center_rad: theta_c,
                    amplitude_rad: theta0,
                    omega_1_rad_s: model.omega_1_rps,
                    omega_r_rad_s: omega_r,
                    frequency_ratio: ratio,
                    start: start_name.into(),
                });
                let report = json!({
                    "family": "pendulum",
                    "amplitude_rad": theta0,
                    "theta_center_rad": theta_c,
                    "omega_1_rad_s": model.omega_1_rps,
                    "omega_r_rad_s": omega_r,
                    "frequency_ratio": ratio,
                    "rotation_period_s": t_rot,
                    "cycles": p.cycles,
                    "cycles_count": if counts_rotation { "rotation periods" } else { "translation periods" },
                    "A_nm": model.a_nm,
                    "B_nm": model.b_nm,
                    "start": start_name,
                });
                let conditions = vec![
                    (
                        "rotation decoupled: Σ k_j a_j = 0 (Eqs. 3.10, 3.28)".to_string(),
                        model.springs.is_linear(),
                    ),
                    (
                        "centre orientation is the stable pendulum equilibrium θ_c = −δ (Eq. 3.23)"
                            .to_string(),
                        model.stable,
                    ),
                ];
                let common = ((t_rot - period).abs() <= 1e-9 * period).then_some(period);
                (Arc::new(traj), Some(report), common, conditions)
            }
            Some(RotationSpec::Tilt { tilt_rad }) => {
                let arch = thesis_architecture(&spec.robot);
                let r = arch.map_or_else(
                    || {
                        spec.robot
                            .cables
                            .iter()
                            .map(|c| c.attach_m.norm())
                            .fold(0.0, f64::max)
                    },
                    |a| a.1,
                );
                if !(r > 0.0) {
                    return Err(spec_err(
                        rpath,
                        "the tilt family needs attachments away from the centre of mass".into(),
                    ));
                }
                let mu_p = circle_amplitude(&spec.robot, tilt_rad, r);
                let c = translation.center_m;
                let ratio = arch.map(|(big_r, r)| r / big_r);
                doc.rotation = Some(RotationDoc::Tilt {
                    tilt_rad,
                    circle_m: mu_p,
                });
                let report = json!({
                    "family": "tilt",
                    "tilt_rad": tilt_rad,
                    "circle_mu_p_m": mu_p,
                    "circle_radius_m": 2.0 * mu_p.abs(),
                    "r_over_R": ratio,
                });
                let conditions = vec![
                    (
                        "architecture of Sec. 4.4.1 with d = 0, I_xx = I_yy, no products of inertia (Eqs. 4.41–4.43)"
                            .to_string(),
                        arch.is_some(),
                    ),
                    (
                        "r/R < 1/3 (Eq. 4.54)".to_string(),
                        ratio.is_some_and(|q| q < 1.0 / 3.0),
                    ),
                    (
                        "centre on the anchors' axis, p_s = [0, 0, z_s] (Eq. 4.56)".to_string(),
                        c.x.abs() < 1e-12 && c.y.abs() < 1e-12,
                    ),
                ];
                let traj = TiltPeriodic {
                    translation,
                    tilt_rad,
                    circle_m: mu_p,
                };
                (Arc::new(traj), Some(report), Some(period), conditions)
            }
        };
    guarantee.conditions.extend(conditions);
    guarantee.holds = guarantee.conditions.iter().all(|c| c.1);
    Ok(ResolvedPeriodic {
        trajectory,
        translation,
        springs,
        guarantee,
        doc,
        rotation_report,
        period_s,
    })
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

/// The periodic family: the item resolved with its rotation, verified as is.
pub fn prepare<'a>(spec: &'a Spec, p: &'a PeriodicSpec) -> Result<Prepared<'a>, SpecError> {
    let item = resolve_item(spec, p, "trajectory")?;
    Ok(Prepared {
        trajectory: item.trajectory.clone(),
        markers: Vec::new(),
        figures: Vec::new(),
        finish: Box::new(move |v| {
            check_below_anchors(
                v,
                "lower `trajectory.center` or reduce the vertical amplitude",
            )?;
            let (traj, springs) = (&item.translation, item.springs.as_ref());
            let freq = if springs.is_some() && p.omega_override_rps.is_none() {
                "natural"
            } else {
                "override"
            };
            let mut description = vec![format!(
                "trajectory  periodic, ω = {:.4} rad/s ({freq}), {} cycles, {:.3} s",
                traj.omega_rps,
                // Whole counts as given; a pendulum's `cycles` of the slower
                // motion become fractional translation periods (to 1e-6).
                (traj.cycles * 1e6).round() / 1e6,
                v.duration_s
            )];
            if let Some(k) = springs {
                let ks: Vec<String> = k.stiffness_npm[..k.n]
                    .iter()
                    .map(|x| format!("{x:.4}"))
                    .collect();
                description.push(format!(
                    "springs     k = [{}] N/m, ω_n = {:.4} rad/s",
                    ks.join(", "),
                    k.omega_n_rps
                ));
            }
            if let Some(r) = &item.rotation_report
                && let Some(count) = r["cycles_count"].as_str()
            {
                let end = item.trajectory.motion(item.trajectory.duration_s());
                description.push(format!(
                    "rotation    `cycles` {} counts {count} (the slower motion): {:.3} translation periods; ends at θ = {:.4} rad, θ̇ = {:.4} rad/s",
                    r["cycles"],
                    traj.cycles,
                    planar_angle(&end.pose),
                    end.angular_velocity_rps.z
                ));
            }
            let mut docs = Documents::new(
                TrajectoryDoc::Periodic(item.doc.clone()),
                v,
                item.guarantee.clone(),
                description,
            );
            docs.equilibrium_inside = springs.is_some();
            if let Some(r) = &item.rotation_report {
                docs.report.insert("rotation".into(), r.clone());
            }
            Ok(docs)
        }),
    })
}

#[cfg(test)]
mod tests {
    use crate::document::{PlanDoc, RotationDoc, TrajectoryDoc};
    use crate::spec::validate;
    use serde_json::{Value, json};

    fn planar(rotation: Value) -> Value {
        json!({"robot": {"preset": "laval-planar", "l_m": 0.5}, "sample_rate_hz": 200,
            "trajectory": {"type": "periodic", "center": [1.5, 0.0],
                "line": {"direction": [0.0, 1.0], "amplitude_m": 2.0}, "rotation": rotation}})
    }

    fn plan(v: &Value) -> Result<crate::Planned, crate::SpecError> {
        crate::plan(&validate(v)?, "t.json")
    }

    /// Sec. 3.4.2 through the whole planner: J = 1 ⇒ θ₀ = 1.1844 rad,
    /// guaranteed and verified; the plan rebuilds the same motion.
    #[test]
    fn planar_rotation_plans_and_round_trips() {
        let p = plan(&planar(json!({"frequency_ratio": 1.0}))).unwrap();
        assert!(p.feasible && p.report["guaranteed"] == json!(true));
        let theta0 = p.report["rotation"]["amplitude_rad"].as_f64().unwrap();
        assert!((theta0 - 1.1844).abs() < 5e-5, "{theta0}");
        let back: PlanDoc = serde_json::from_str(&serde_json::to_string(&p.plan).unwrap()).unwrap();
        assert_eq!(back, p.plan);
        let TrajectoryDoc::Periodic(doc) = &back.trajectory else {
            panic!("periodic")
        };
        assert!(matches!(doc.rotation, Some(RotationDoc::Pendulum { .. })));
        let m = back.trajectory.build().motion(0.3);
        assert!(m.angular_velocity_rps.z.abs() > 0.1);
    }

    /// `cycles` of a pendulum rotation counts whole periods of the slower
    /// motion (issue 11): the pure rotation of the shipped example (no
    /// translation) ends where it began — at θ_c with its starting θ̇ —
    /// not mid-swing after 2 translation periods; a coupled motion counts
    /// the slower of the two, and plan.json rebuilds the same duration.
    #[test]
    fn pendulum_cycles_count_whole_periods_of_the_slower_motion() {
        let path = format!(
            "{}/../../examples/planar-pure-rotation.json",
            env!("CARGO_MANIFEST_DIR")
        );
        let v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let p = plan(&v).unwrap();
        let r = &p.report["rotation"];
        assert_eq!(r["cycles_count"], "rotation periods");
        let t_rot = r["rotation_period_s"].as_f64().unwrap();
        let traj = p.plan.trajectory.build();
        assert!((traj.duration_s() - 2.0 * t_rot).abs() < 1e-9 * t_rot);
        let (a, b) = (traj.motion(0.0), traj.motion(traj.duration_s()));
        assert!(a.pose.orientation.angle_to(&b.pose.orientation) < 1e-9);
        assert!((a.angular_velocity_rps.z - b.angular_velocity_rps.z).abs() < 1e-9);
        assert!(
            b.angular_velocity_rps.z.abs() > 0.1,
            "a pendulum at full speed through θ_c"
        );
        assert!(
            p.summary.contains("counts rotation periods"),
            "{}",
            p.summary
        );
        // A coupled line and rotation with other periods: the slower counts.
        let p = plan(&planar(json!({"amplitude_rad": 1.5}))).unwrap();
        let r = &p.report["rotation"];
        let t_rot = r["rotation_period_s"].as_f64().unwrap();
        let TrajectoryDoc::Periodic(doc) = &p.plan.trajectory else {
            panic!("periodic")
        };
        let slower = t_rot.max(doc.period_s);
        assert!((p.plan.trajectory.build().duration_s() - slower).abs() < 1e-9 * slower);
        assert!((doc.duration_s - slower).abs() < 1e-9 * slower);
    }

    #[test]
    fn bad_rotations_name_the_field() {
        let e = validate(&planar(json!({"amplitude_rad": 1.7}))).unwrap_err();
        assert_eq!(e.path, "trajectory.rotation.amplitude_rad");
        let e = validate(&planar(
            json!({"amplitude_rad": 1.0, "frequency_ratio": 1.0}),
        ))
        .unwrap_err();
        assert_eq!(e.path, "trajectory.rotation");
        let e = validate(&planar(json!({"tilt_rad": 0.3}))).unwrap_err();
        assert_eq!(e.path, "trajectory.rotation.tilt_rad");
        // J with no solution θ₀ ∈ (0, π/2] (ω_r would exceed ω₁).
        let e = plan(&planar(json!({"frequency_ratio": 1.5})))
            .err()
            .unwrap();
        assert_eq!(e.path, "trajectory.rotation.frequency_ratio");
        assert!(e.message.contains("must lie in"), "{e}");
        let v = json!({"robot": "laval-6dof", "trajectory": {"type": "periodic",
            "center": [0, 0, -1.2], "sin": [0.5, 0, 0], "rotation": {"tilt_rad": 1.6}}});
        assert_eq!(
            validate(&v).unwrap_err().path,
            "trajectory.rotation.tilt_rad"
        );
        let v = json!({"robot": "laval-3dof", "trajectory": {"type": "periodic",
            "center": [0, 0, -1.2], "sin": [0.5, 0, 0], "rotation": {"tilt_rad": 0.5}}});
        assert_eq!(validate(&v).unwrap_err().path, "trajectory.rotation");
    }

    /// Away from the prototype (d ≠ 0) the tilt family's guarantee is off,
    /// and the numeric verification still runs.
    #[test]
    fn tilt_off_prototype_is_not_guaranteed() {
        let v = json!({"robot": {"preset": "laval-6dof", "d_m": 0.035}, "sample_rate_hz": 200,
            "trajectory": {"type": "periodic", "center": [0, 0, -1.2],
                "cos": [0.5, 0, 0], "sin": [0, 0.5, 0.2], "rotation": {"tilt_rad": 0.4}}});
        let p = plan(&v).unwrap();
        assert_eq!(p.report["guaranteed"], json!(false));
        assert!(p.report["tension_n"]["min"].is_number());
    }
}
