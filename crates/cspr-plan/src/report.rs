//! Renderers of the output stage ([`crate::output`]): `report.json`'s
//! common keys, `trajectory.csv`'s rows and the summary lines every plan
//! shares.

use crate::family::Guarantee;
use crate::spec::Spec;
use crate::violations::Violations;
use cspr_core::feasibility::{Sample, Verification};
use serde_json::{Value, json};
use std::fmt::Write as _;

pub fn csv_header(n: usize) -> String {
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

pub fn csv_row(out: &mut String, s: &Sample) {
    let m = &s.motion;
    let p = m.pose.position_m;
    let q = m.pose.orientation;
    let _ = write!(
        out,
        "{:.6},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9},{:.9}",
        s.t_s, p.x, p.y, p.z, q.w, q.i, q.j, q.k
    );
    for v in [
        m.velocity_mps,
        m.angular_velocity_rps,
        m.acceleration_mps2,
        m.angular_acceleration_rps2,
    ] {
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

pub fn extremum_json(v: &Verification) -> Value {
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

/// What the analytic guarantee proves (thesis Sec. 2.3.2 / 4.3.1).
pub const GUARANTEE_SCOPE: &str = "every tension stays positive (> 0 N) along the natural trajectory; it does not cover a \
     minimum tension above 0 N, the maximum tension, winch limits or the family's own checks";

/// What a plan that holds the guarantee and still fails violates, in words
/// (`None` when it is feasible). `family_failed`: the family's own checks
/// failed (its problems are listed with the plan's).
pub fn beyond_guarantee(v: &Verification, family_failed: bool) -> Option<String> {
    let mut what = Vec::new();
    if !cspr_core::robot::within_lower(v.min_tension.value_n, v.min_tension_limit_n) {
        what.push(if v.min_tension_limit_n > 0.0 {
            format!(
                "the minimum tension of {:.4} N (above the guaranteed 0 N)",
                v.min_tension_limit_n
            )
        } else {
            "positive tensions — a tension at or below 0 N contradicts the guarantee \
             (please report it with the spec)"
                .to_string()
        });
    }
    if v.over_limit.is_some() {
        what.push("the maximum tension".to_string());
    }
    if v.singular.is_some() {
        what.push("a regular structure matrix".to_string());
    }
    if v.above_anchor.is_some() {
        what.push("attachments below their anchors".to_string());
    }
    if family_failed && what.is_empty() {
        what.push("the family's checks listed as problems".to_string());
    }
    (!what.is_empty()).then(|| what.join(", "))
}

/// `report.json` (the DESIGN.md contract, plus details). `v.feasible` is
/// the plan's verdict (the verification's and the family's checks).
pub fn report_json(
    v: &Verification,
    guarantee: &Guarantee,
    equilibrium_inside: bool,
    violations: &Violations,
) -> Value {
    let not_covered = guarantee
        .holds
        .then(|| beyond_guarantee(v, !v.feasible))
        .flatten();
    json!({
        "feasible": v.feasible,
        "guaranteed": guarantee.holds,
        "guarantee": {
            "holds": guarantee.holds,
            "scope": GUARANTEE_SCOPE,
            "infeasible_beyond_scope": not_covered,
            "conditions": guarantee.conditions.iter().map(|(c, ok)| json!({"condition": c, "holds": ok})).collect::<Vec<_>>(),
        },
        "duration_s": v.duration_s,
        "sample_rate_hz": v.sample_rate_hz,
        "samples": v.samples,
        "tension_n": extremum_json(v),
        "cable_speed_mps_max": v.cable_speed_max_mps,
        "cable_accel_mps2_max": v.cable_accel_max_mps2,
        "static_workspace": {
            "fraction_outside": v.fraction_outside_static,
            "equilibrium_inside": equilibrium_inside,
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
        "problems": problems(v),
        "violations": violations.json(),
    })
}

/// Human-readable reasons the verification failed.
pub fn problems(v: &Verification) -> Vec<String> {
    let mut out = Vec::new();
    if let Some(s) = v.singular {
        out.push(format!(
            "singular structure matrix at t = {:.4} s, position {:?} (pivot ratio {:.2e})",
            s.t_s, s.position_m, s.pivot_ratio
        ));
    }
    if !cspr_core::robot::within_lower(v.min_tension.value_n, v.min_tension_limit_n) {
        out.push(format!(
            "cable {} tension {:.4} N at t = {:.4} s is below the minimum {:.4} N",
            v.min_tension.cable, v.min_tension.value_n, v.min_tension.t_s, v.min_tension_limit_n
        ));
    }
    if let Some(o) = v.over_limit {
        out.push(format!(
            "cable {} tension {:.4} N at t = {:.4} s exceeds its maximum {:.4} N",
            o.tension.cable, o.tension.value_n, o.tension.t_s, o.limit_n
        ));
    }
    out
}

/// The first summary line: which robot (and, for a redundant one, which
/// tension distribution the numbers below are).
pub fn robot_line(spec: &Spec) -> String {
    let r = &spec.robot;
    let redundancy = r.cables.len() - r.kind.dof();
    let distribution = if redundancy > 0 {
        format!("; {redundancy} redundant, tensions closest to mid-range")
    } else {
        String::new()
    };
    format!(
        "robot       {} ({}, {} cables, {} kg{distribution})\n",
        spec.robot_name,
        r.kind.name(),
        r.cables.len(),
        r.mass_kg
    )
}

/// The summary lines every trajectory shares: verdict, problems, every
/// violated interval per cable, guarantee, static workspace. `v.feasible`
/// is the plan's verdict (the verification's and the family's checks).
pub fn verification_lines(
    s: &mut String,
    g: &Guarantee,
    v: &Verification,
    violations: &Violations,
) {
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
    violations.lines(s);
    let guarantee = match (g.holds, beyond_guarantee(v, !v.feasible)) {
        (false, _) => "no (numeric verification only)".to_string(),
        (true, None) => {
            "yes: tensions > 0 N (natural trajectory, thesis Sec. 2.3.2 / 4.3.1)".into()
        }
        (true, Some(what)) => format!(
            "tensions > 0 N only (natural trajectory, thesis Sec. 2.3.2 / 4.3.1); \
             the plan is INFEASIBLE because it violates {what}, which the guarantee does not cover"
        ),
    };
    let _ = writeln!(s, "guarantee   {guarantee}");
    let _ = writeln!(
        s,
        "workspace   outside the static workspace {:.1} % of the time; cable speed ≤ {:.3} m/s",
        100.0 * v.fraction_outside_static,
        v.cable_speed_max_mps
    );
}
