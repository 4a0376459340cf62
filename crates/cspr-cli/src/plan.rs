//! `cspr plan`: resolve a validated spec into a trajectory, verify it by
//! inverse dynamics, and build every output document in memory.

use crate::spec::{PeriodicSpec, Spec, SpecError, TrajectorySpec};
use cspr_core::equivalent_spring::{EquilibriumError, EquivalentSprings, at_equilibrium};
use cspr_core::feasibility::{Sample, Verification, VerifyOptions, verify};
use cspr_core::robot::PlatformKind;
use cspr_core::trajectory::{Periodic, Trajectory};
use serde_json::{Value, json};
use std::fmt::Write as _;

/// Everything `plan` produces, before anything is written.
#[derive(Debug)]
pub struct Planned {
    pub plan: Value,
    pub report: Value,
    pub csv: String,
    pub summary: String,
    pub feasible: bool,
}

/// The analytic guarantee of the natural periodic family and its conditions.
#[derive(Debug, Clone)]
pub struct Guarantee {
    pub holds: bool,
    pub conditions: Vec<(String, bool)>,
}

fn periodic_guarantee(p: &PeriodicSpec, springs: Option<&EquivalentSprings>) -> Guarantee {
    let conditions = vec![
        ("equilibrium inside the static workspace (all k_j > 0, Eq. 2.17)".to_string(), springs.is_some()),
        (
            "translation decoupled from rotation: Σ k_j Q a_j = 0 (Eqs. 2.10, 4.22–4.23)".to_string(),
            springs.is_some_and(EquivalentSprings::is_linear),
        ),
        ("natural frequency ω = ω_n (no frequency override)".to_string(), p.omega_override_rps.is_none()),
    ];
    Guarantee { holds: conditions.iter().all(|c| c.1), conditions }
}

fn v3(v: &nalgebra::Vector3<f64>, kind: PlatformKind) -> Value {
    if kind == PlatformKind::Planar { json!([v.x, v.y]) } else { json!([v.x, v.y, v.z]) }
}

fn robot_json(spec: &Spec) -> Value {
    let r = &spec.robot;
    let i = &r.inertia_kgm2;
    json!({
        "name": spec.robot_name,
        "platform": r.kind.name(),
        "mass_kg": r.mass_kg,
        "inertia_kgm2": [[i[(0,0)], i[(0,1)], i[(0,2)]], [i[(1,0)], i[(1,1)], i[(1,2)]], [i[(2,0)], i[(2,1)], i[(2,2)]]],
        "gravity_mps2": [r.gravity_mps2.x, r.gravity_mps2.y, r.gravity_mps2.z],
        "max_tension_n": if r.max_tension_n.is_finite() { json!(r.max_tension_n) } else { Value::Null },
        "cables": r.cables.iter().map(|c| json!({"base": v3(&c.base_m, r.kind), "attach": v3(&c.attach_m, r.kind)})).collect::<Vec<_>>(),
    })
}

fn springs_json(s: &EquivalentSprings) -> Value {
    json!({
        "stiffness_npm": s.stiffness_npm[..s.n].to_vec(),
        "tension_n": s.tension_n[..s.n].to_vec(),
        "total_stiffness_npm": s.total_npm,
        "omega_n_rad_s": s.omega_n_rps,
        "w_n": [s.w_n.x, s.w_n.y, s.w_n.z],
        "coupling_residual": s.coupling,
    })
}

/// Resolve the periodic trajectory: the natural frequency from the
/// equivalent springs at the centre, unless overridden.
fn resolve_periodic(spec: &Spec, p: &PeriodicSpec) -> Result<(Periodic, Option<EquivalentSprings>), SpecError> {
    let (springs, omega) = match (at_equilibrium(&spec.robot, &p.center_pose()), p.omega_override_rps) {
        (Ok(s), w) => (Some(s), w.unwrap_or(s.omega_n_rps)),
        // With an explicit frequency the centre need not be an equilibrium;
        // the guarantee is then off and only the numeric check speaks.
        (Err(_), Some(w)) => (None, w),
        (Err(EquilibriumError::Slack { cable, tension_n }), None) => {
            return Err(SpecError {
                path: "trajectory.center".into(),
                message: format!(
                    "the equilibrium is outside the static workspace: cable {cable} would be slack \
                     (holding it needs {tension_n:.4} N); move the centre inside the anchors' footprint, \
                     or set `omega_rad_s` to plan a non-natural motion"
                ),
            });
        }
        (Err(EquilibriumError::Singular(s)), None) => {
            return Err(SpecError {
                path: "trajectory.center".into(),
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

fn csv_header(n: usize) -> String {
    let mut h = String::from(
        "t_s,x_m,y_m,z_m,qw,qx,qy,qz,vx_mps,vy_mps,vz_mps,wx_rps,wy_rps,wz_rps,ax_mps2,ay_mps2,az_mps2,dwx_rps2,dwy_rps2,dwz_rps2",
    );
    for j in 1..=n {
        let _ = write!(h, ",length{j}_m");
    }
    for j in 1..=n {
        let _ = write!(h, ",rate{j}_mps");
    }
    for j in 1..=n {
        let _ = write!(h, ",tension{j}_n");
    }
    h.push_str(",outside_static\n");
    h
}

fn csv_row(out: &mut String, s: &Sample) {
    let m = &s.motion;
    let p = m.pose.position_m;
    let q = m.pose.orientation;
    let _ = write!(out, "{:.6},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9}", s.t_s, p.x, p.y, p.z, q.w, q.i, q.j, q.k);
    for v in [m.velocity_mps, m.angular_velocity_rps, m.acceleration_mps2, m.angular_acceleration_rps2] {
        let _ = write!(out, ",{:.9},{:.9},{:.9}", v.x, v.y, v.z);
    }
    for j in 0..s.kin.n {
        let _ = write!(out, ",{:.9}", s.kin.length_m[j]);
    }
    for j in 0..s.kin.n {
        let _ = write!(out, ",{:.9}", s.kin.rate_mps[j]);
    }
    for j in 0..s.kin.n {
        match s.tensions {
            Some(t) => {
                let _ = write!(out, ",{:.9}", t.tension_n[j]);
            }
            None => out.push_str(",nan"),
        }
    }
    let _ = writeln!(out, ",{}", s.outside_static_workspace as u8);
}

fn extremum_json(v: &Verification) -> Value {
    json!({
        "min": v.min_tension.value_n,
        "min_at_s": v.min_tension.t_s,
        "min_cable": v.min_tension.cable,
        "max": v.max_tension.value_n,
        "max_at_s": v.max_tension.t_s,
        "max_cable": v.max_tension.cable,
        "limit_min": v.min_tension_limit_n,
        "limit_max": if v.max_tension_limit_n.is_finite() { json!(v.max_tension_limit_n) } else { Value::Null },
    })
}

/// Human-readable reasons the verification failed.
fn problems(v: &Verification) -> Vec<String> {
    let mut out = Vec::new();
    if let Some(s) = v.singular {
        out.push(format!(
            "singular structure matrix at t = {:.4} s, position {:?} (pivot ratio {:.2e})",
            s.t_s, s.position_m, s.pivot_ratio
        ));
    }
    if v.min_tension.value_n < v.min_tension_limit_n {
        out.push(format!(
            "cable {} tension {:.4} N at t = {:.4} s is below the minimum {:.4} N",
            v.min_tension.cable, v.min_tension.value_n, v.min_tension.t_s, v.min_tension_limit_n
        ));
    }
    if v.max_tension.value_n > v.max_tension_limit_n {
        out.push(format!(
            "cable {} tension {:.4} N at t = {:.4} s exceeds the maximum {:.4} N",
            v.max_tension.cable, v.max_tension.value_n, v.max_tension.t_s, v.max_tension_limit_n
        ));
    }
    out
}

/// Plan and verify `spec`. Errors are spec errors (exit 1).
pub fn plan(spec: &Spec, spec_file: &str) -> Result<Planned, SpecError> {
    let TrajectorySpec::Periodic(p) = &spec.trajectory;
    let (traj, springs) = resolve_periodic(spec, p)?;
    let guarantee = periodic_guarantee(p, springs.as_ref());
    let opts = VerifyOptions { sample_rate_hz: spec.sample_rate_hz, min_tension_n: spec.min_tension_n };
    let n = spec.robot.cables.len();
    let mut csv = csv_header(n);
    let v = verify(&spec.robot, &traj, &opts, |s| csv_row(&mut csv, s));
    if let Some(a) = v.above_anchor {
        return Err(SpecError {
            path: "trajectory".into(),
            message: format!(
                "the platform reaches the height of cable {}'s anchor at t = {:.4} s (position {:.3?}); \
                 the robot must stay suspended below its anchors: lower `trajectory.center` or reduce the vertical amplitude",
                a.cable, a.t_s, a.position_m
            ),
        });
    }
    let kind = spec.robot.kind;
    let period = traj.period_s();
    let plan = json!({
        "format": "cspr-plan/1",
        "spec_file": spec_file,
        "robot": robot_json(spec),
        "sample_rate_hz": spec.sample_rate_hz,
        "min_tension_n": spec.min_tension_n,
        "duration_s": traj.duration_s(),
        "trajectory": {
            "type": "periodic",
            "shape": p.shape,
            "center": v3(&traj.center_m, kind),
            "cos": v3(&traj.cos_m, kind),
            "sin": v3(&traj.sin_m, kind),
            "omega_rad_s": traj.omega_rps,
            "frequency": if p.omega_override_rps.is_some() { "override" } else { "natural" },
            "period_s": period,
            "cycles": traj.cycles,
            "duration_s": traj.duration_s(),
            "orientation_quaternion": [traj.orientation.w, traj.orientation.i, traj.orientation.j, traj.orientation.k],
            "equilibrium": springs.as_ref().map(springs_json),
        },
        "verification": {
            "verified": v.feasible,
            "guaranteed": guarantee.holds,
            "min_tension_n": v.min_tension.value_n,
            "max_tension_n": v.max_tension.value_n,
            "cable_speed_mps_max": v.cable_speed_max_mps,
            "cable_accel_mps2_max": v.cable_accel_max_mps2,
        },
    });
    let report = json!({
        "feasible": v.feasible,
        "guaranteed": guarantee.holds,
        "guarantee": {
            "holds": guarantee.holds,
            "conditions": guarantee.conditions.iter().map(|(c, ok)| json!({"condition": c, "holds": ok})).collect::<Vec<_>>(),
        },
        "duration_s": v.duration_s,
        "sample_rate_hz": v.sample_rate_hz,
        "samples": v.samples,
        "tension_n": extremum_json(&v),
        "cable_speed_mps_max": v.cable_speed_max_mps,
        "cable_accel_mps2_max": v.cable_accel_max_mps2,
        "static_workspace": {
            "fraction_outside": v.fraction_outside_static,
            "equilibrium_inside": springs.is_some(),
        },
        "segments": v.segments.iter().map(|s| json!({
            "kind": s.kind,
            "start_s": s.start_s,
            "duration_s": s.duration_s,
            "min_tension_n": s.min_tension.value_n,
            "min_at_s": s.min_tension.t_s,
            "min_cable": s.min_tension.cable,
        })).collect::<Vec<_>>(),
        "singular": v.singular.map(|s| json!({"t_s": s.t_s, "position_m": s.position_m, "pivot_ratio": s.pivot_ratio})),
        "problems": problems(&v),
    });
    let summary = summary(spec, &traj, springs.as_ref(), &guarantee, &v);
    Ok(Planned { plan, report, csv, summary, feasible: v.feasible })
}

fn summary(
    spec: &Spec,
    traj: &Periodic,
    springs: Option<&EquivalentSprings>,
    g: &Guarantee,
    v: &Verification,
) -> String {
    let mut s = String::new();
    let r = &spec.robot;
    let _ = writeln!(s, "robot       {} ({}, {} cables, {} kg)", spec.robot_name, r.kind.name(), r.cables.len(), r.mass_kg);
    let freq = if springs.is_some() && g.conditions[2].1 { "natural" } else { "override" };
    let _ = writeln!(
        s,
        "trajectory  periodic, ω = {:.4} rad/s ({freq}), {} cycles, {:.3} s",
        traj.omega_rps, traj.cycles, v.duration_s
    );
    if let Some(k) = springs {
        let ks: Vec<String> = k.stiffness_npm[..k.n].iter().map(|x| format!("{x:.4}")).collect();
        let _ = writeln!(s, "springs     k = [{}] N/m, ω_n = {:.4} rad/s", ks.join(", "), k.omega_n_rps);
    }
    let verdict = if v.feasible { "FEASIBLE" } else { "INFEASIBLE" };
    let _ = writeln!(
        s,
        "{verdict:<11} min tension {:.4} N (cable {} at {:.3} s), max {:.4} N (cable {} at {:.3} s)",
        v.min_tension.value_n,
        v.min_tension.cable,
        v.min_tension.t_s,
        v.max_tension.value_n,
        v.max_tension.cable,
        v.max_tension.t_s
    );
    for p in problems(v) {
        let _ = writeln!(s, "  problem   {p}");
    }
    let _ = writeln!(s, "guarantee   {}", if g.holds { "yes (natural trajectory, thesis Sec. 2.3.2 / 4.3.1)" } else { "no (numeric verification only)" });
    let _ = writeln!(
        s,
        "workspace   outside the static workspace {:.1} % of the time; cable speed ≤ {:.3} m/s",
        100.0 * v.fraction_outside_static,
        v.cable_speed_max_mps
    );
    s
}
