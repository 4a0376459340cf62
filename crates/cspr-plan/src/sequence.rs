//! `sequence` specs (Ch. 7): from rest, through periodic items, back to
//! rest. Every transition's departure phase `δ` and duration `T` is
//! optimised ([`cspr_core::transition_search::optimise`]); each item plays
//! its cycles from its arrival ("one turn since its arrival", Sec. 7.4.2),
//! then keeps going until the optimal departure phase comes round (the
//! preparation stage, Eq. 7.7). The whole piecewise trajectory is then
//! verified as one.

use crate::document::{
    HoldDoc, MotionRef, PieceDoc, PoseDoc, SequenceDoc, TrajectoryDoc, TransitionDoc,
};
use crate::family::{Documents, Figure, Guarantee, Prepared, TransitionSweep, check_below_anchors};
use crate::rotation::{ResolvedPeriodic, resolve_item};
use crate::spec::{SequenceSpec, Spec, SpecError};
use crate::view::{Marker, MarkerKind};
use cspr_core::dynamics::static_tensions;
use cspr_core::feasibility::VerifyOptions;
use cspr_core::motion::Pose;
use cspr_core::trajectory::{Piece, Piecewise, Rest, Trajectory, Transition};
use cspr_core::transition_search::{SearchOptions, optimise};
use serde_json::json;
use std::f64::consts::TAU;
use std::sync::Arc;

/// Name of the `(δ, T_min)` curve file of transition `k` (from 1).
pub fn curve_file(k: usize) -> String {
    format!("transition-{k}-curve.csv")
}

fn check_rest(spec: &Spec, pose: &Pose, path: &str, defaulted: &str) -> Result<(), SpecError> {
    let ok = static_tensions(&spec.robot, pose).map(|(_, t)| t.min());
    match ok {
        Ok((_, f)) if f >= spec.min_tension_n && f > 0.0 => Ok(()),
        Ok((j, f)) => Err(SpecError {
            path: path.into(),
            message: format!(
                "the robot cannot rest here{defaulted}: holding it needs {f:.4} N in cable {} \
                 (minimum {:.4} N); give a `position` inside the static workspace",
                j + 1,
                spec.min_tension_n
            ),
        }),
        Err(_) => Err(SpecError {
            path: path.into(),
            message: format!(
                "the rest pose{defaulted} is singular; move it away from the anchors' plane"
            ),
        }),
    }
}

fn name(r: MotionRef) -> String {
    match r {
        MotionRef::Start => "rest (start)".into(),
        MotionRef::End => "rest (end)".into(),
        MotionRef::Item(i) => format!("item {}", i + 1),
    }
}

/// Plan a sequence: every transition optimised, the items held until
/// their departure phases, one piecewise trajectory.
pub fn prepare<'a>(spec: &'a Spec, seq: &'a SequenceSpec) -> Result<Prepared<'a>, SpecError> {
    let robot = &spec.robot;
    let mut items: Vec<ResolvedPeriodic> = Vec::new();
    let mut item_docs = Vec::new();
    let mut guarantee_conditions = vec![(
        "transitions (Ch. 7) have no analytic guarantee: numeric verification only".to_string(),
        false,
    )];
    for (i, it) in seq.items.iter().enumerate() {
        let path = format!("trajectory.items[{i}]");
        let item = resolve_item(spec, it, &path)?;
        if item.period_s.is_none() {
            return Err(SpecError {
                path: format!("{path}.rotation"),
                message: "the rotation and the translation have different periods (J ≠ 1): a \
                          sequence item needs one period so that its departure phase is defined; \
                          use `frequency_ratio: 1`"
                    .into(),
            });
        }
        guarantee_conditions.push((
            format!("item {i}: natural periodic guarantee"),
            item.guarantee.holds,
        ));
        item_docs.push(TrajectoryDoc::Periodic(item.doc.clone()));
        items.push(item);
    }
    let hint = |which: &str| format!(" (when omitted it is the centre of the {which} item)");
    check_rest(spec, &seq.start, "trajectory.start", &hint("first"))?;
    check_rest(spec, &seq.end, "trajectory.end", &hint("last"))?;

    let n = items.len();
    let refs: Vec<MotionRef> = std::iter::once(MotionRef::Start)
        .chain((0..n).map(MotionRef::Item))
        .chain(std::iter::once(MotionRef::End))
        .collect();
    let rest = |pose: Pose| -> Arc<dyn Trajectory> {
        Arc::new(Rest {
            pose,
            duration_s: 0.0,
        })
    };
    let motions: Vec<Arc<dyn Trajectory>> = std::iter::once(rest(seq.start))
        .chain(items.iter().map(|p| p.trajectory.clone()))
        .chain(std::iter::once(rest(seq.end)))
        .collect();
    let periods: Vec<Option<f64>> = std::iter::once(None)
        .chain(items.iter().map(|p| p.period_s))
        .chain(std::iter::once(None))
        .collect();
    let verify_opts = VerifyOptions {
        sample_rate_hz: spec.sample_rate_hz,
        min_tension_n: spec.min_tension_n,
    };

    let mut pieces = Vec::new();
    let mut piece_docs = Vec::new();
    let mut transitions_report = Vec::new();
    let mut markers = Vec::new();
    let mut sweeps = Vec::new();
    let mut t_global = 0.0;
    let mut arrival_local = 0.0;
    for k in 0..=n {
        let (src, dst) = (refs[k], refs[k + 1]);
        let p_ref = periods[k]
            .into_iter()
            .chain(periods[k + 1])
            .fold(0.0, f64::max);
        let mut opts = SearchOptions::for_period(verify_opts, p_ref);
        opts.departure_phases = seq.search.departure_phases;
        opts.arrival_phases = seq.search.arrival_phases;
        if let Some(t) = seq.search.min_duration_s {
            opts.min_duration_s = t;
        }
        if let Some(t) = seq.search.max_duration_s {
            opts.max_duration_s = t;
        }
        let found = optimise(
            robot,
            motions[k].clone(),
            periods[k],
            0.0,
            motions[k + 1].clone(),
            periods[k + 1],
            seq.blend,
            &opts,
        )
        .map_err(|e| SpecError {
            path: "trajectory.search".into(),
            message: format!("transition {} ({} → {}): {e}", k + 1, name(src), name(dst)),
        })?;
        let delta = found.transition.depart_s;
        // Hold the source for its cycles, then until the phase δ comes round.
        let depart_local = match (src, periods[k]) {
            (MotionRef::Item(i), Some(p)) => {
                let earliest = arrival_local + seq.items[i].cycles * p;
                let m = ((earliest - delta) / p - 1e-9).ceil().max(0.0);
                let d = delta + m * p;
                pieces.push(Piece {
                    kind: "periodic".into(),
                    trajectory: motions[k].clone(),
                    local_start_s: arrival_local,
                    duration_s: d - arrival_local,
                });
                piece_docs.push(PieceDoc::Periodic(HoldDoc {
                    item: i,
                    start_s: t_global,
                    local_start_s: arrival_local,
                    duration_s: d - arrival_local,
                }));
                t_global += d - arrival_local;
                d
            }
            _ => delta,
        };
        let tr = Transition {
            depart_s: depart_local,
            ..found.transition.clone()
        };
        let big_t = tr.duration_s;
        let file = curve_file(k + 1);
        let phase = periods[k].map_or(0.0, |p| (TAU * delta / p).rem_euclid(TAU));
        let vmin = found.verification.min_tension;
        sweeps.push(TransitionSweep {
            label: format!("transition {}: {} → {}", k + 1, name(src), name(dst)),
            file: file.clone(),
            curve: found.curve.clone(),
            chosen: (phase, big_t),
        });
        transitions_report.push(json!({
            "index": k + 1,
            "from": name(src),
            "to": name(dst),
            "start_s": t_global,
            "depart_s": depart_local,
            "depart_phase_rad": phase,
            "goal_start_s": tr.goal_start_s,
            "duration_s": big_t,
            "min_tension_n": vmin.value_n,
            "min_at_s": t_global + vmin.t_s,
            "min_cable": vmin.cable,
            "monotone_in_duration": found.monotone,
            "curve_file": file,
        }));
        piece_docs.push(PieceDoc::Transition(TransitionDoc {
            from: src,
            to: dst,
            start_s: t_global,
            depart_s: depart_local,
            depart_phase_rad: phase,
            goal_start_s: tr.goal_start_s,
            duration_s: big_t,
            min_tension_n: vmin.value_n,
            monotone_in_duration: found.monotone,
            curve_file: curve_file(k + 1),
        }));
        arrival_local = tr.arrive_s();
        markers.push(Marker {
            kind: MarkerKind::TransitionStart,
            position_m: tr.motion(0.0).pose.position_m,
            t_s: Some(t_global),
            label: format!("T{}", k + 1),
        });
        markers.push(Marker {
            kind: MarkerKind::TransitionArrival,
            position_m: tr.motion(big_t).pose.position_m,
            t_s: Some(t_global + big_t),
            label: format!("A{}", k + 1),
        });
        pieces.push(Piece {
            kind: "transition".into(),
            trajectory: Arc::new(tr),
            local_start_s: 0.0,
            duration_s: big_t,
        });
        t_global += big_t;
    }
    let traj = Piecewise::new(pieces).expect("a sequence has at least two transitions");
    let trajectory_doc = TrajectoryDoc::Sequence(SequenceDoc {
        blend: seq.blend.into(),
        start: PoseDoc::from_pose(&seq.start),
        end: PoseDoc::from_pose(&seq.end),
        items: item_docs,
        pieces: piece_docs,
    });
    Ok(Prepared {
        trajectory: Arc::new(traj),
        markers,
        figures: vec![Figure::Sweeps(sweeps)],
        finish: Box::new(move |v| {
            check_below_anchors(
                v,
                "lower `trajectory.items` centres or reduce their vertical amplitudes",
            )?;
            let guarantee = Guarantee {
                holds: false,
                conditions: guarantee_conditions,
            };
            let mut description = vec![format!(
                "trajectory  sequence: rest → {} periodic item(s) → rest, {} blend, {:.3} s",
                n,
                seq.blend.name(),
                v.duration_s
            )];
            for t in &transitions_report {
                description.push(format!(
                    "transition  {}: {} → {}, δ phase {:.3} rad, T = {:.4} s, min tension {:.4} N",
                    t["index"],
                    t["from"].as_str().unwrap_or_default(),
                    t["to"].as_str().unwrap_or_default(),
                    t["depart_phase_rad"].as_f64().unwrap_or_default(),
                    t["duration_s"].as_f64().unwrap_or_default(),
                    t["min_tension_n"].as_f64().unwrap_or_default(),
                ));
            }
            let mut docs = Documents::new(trajectory_doc, v, guarantee, description);
            docs.report
                .insert("transitions".into(), json!(transitions_report));
            Ok(docs)
        }),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::validate;
    use serde_json::{Value, json};

    fn spec(items: Value, extra: Value) -> Value {
        let mut t = json!({"type": "sequence", "items": items, "search": {"departure_phases": 24}});
        if let (Some(t), Some(e)) = (t.as_object_mut(), extra.as_object()) {
            for (k, v) in e {
                t.insert(k.clone(), v.clone());
            }
        }
        json!({"robot": "laval-3dof", "trajectory": t, "min_tension_n": 0.05, "sample_rate_hz": 500})
    }

    fn two_items() -> Value {
        json!([
            {"type": "periodic", "center": [0.0, 0.0, -1.2], "ellipse": {"major_m": 0.9, "minor_m": 0.4}},
            {"type": "periodic", "center": [0.0, 0.0, -1.1], "circle": {"radius_m": 0.75}, "cycles": 2}
        ])
    }

    fn planned(v: Value) -> Result<crate::Planned, SpecError> {
        plan_sequence_value(&v)
    }

    fn plan_sequence_value(v: &Value) -> Result<crate::Planned, SpecError> {
        let s = validate(v)?;
        crate::plan(&s, "test.json")
    }

    #[test]
    fn sequence_plans_verifies_and_round_trips() {
        let p = planned(spec(two_items(), json!({"blend": "septic"}))).unwrap();
        assert!(p.feasible, "{}", p.summary);
        let text = serde_json::to_string(&p.plan).unwrap();
        let back: crate::document::PlanDoc = serde_json::from_str(&text).unwrap();
        assert_eq!(back, p.plan);
        back.trajectory.check().unwrap();
        let TrajectoryDoc::Sequence(seq) = &back.trajectory else {
            panic!("not a sequence");
        };
        // rest → item 0 → hold → item 1 → hold → rest: 3 transitions, 2 holds.
        assert_eq!(seq.pieces.len(), 5);
        let transitions: Vec<&TransitionDoc> = seq
            .pieces
            .iter()
            .filter_map(|p| match p {
                PieceDoc::Transition(t) => Some(t),
                PieceDoc::Periodic(_) => None,
            })
            .collect();
        assert_eq!(transitions.len(), 3);
        assert!(transitions.iter().all(|t| t.duration_s > 0.0));
        let curves: Vec<&(String, Vec<u8>)> = p
            .files
            .iter()
            .filter(|f| f.0.starts_with("transition-"))
            .collect();
        assert_eq!(curves.len(), 3);
        assert_eq!(p.report["transitions"].as_array().unwrap().len(), 3);
        // The rebuilt trajectory is continuous at every join and starts and ends at rest.
        let traj = back.trajectory.build();
        let mut t = 0.0;
        for piece in &seq.pieces {
            let d = match piece {
                PieceDoc::Transition(t) => t.duration_s,
                PieceDoc::Periodic(h) => h.duration_s,
            };
            t += d;
            let (a, b) = (traj.motion(t - 1e-9), traj.motion(t + 1e-9));
            assert!((a.pose.position_m - b.pose.position_m).norm() < 1e-6);
            assert!((a.velocity_mps - b.velocity_mps).norm() < 1e-6);
            assert!((a.acceleration_mps2 - b.acceleration_mps2).norm() < 1e-5);
        }
        assert!((t - back.duration_s).abs() < 1e-9);
        for m in [traj.motion(0.0), traj.motion(back.duration_s)] {
            assert!(m.velocity_mps.norm() < 1e-12);
            assert!(m.acceleration_mps2.norm() < 1e-12);
        }
        // Each item plays at least its cycles.
        let holds: Vec<&HoldDoc> = seq
            .pieces
            .iter()
            .filter_map(|p| match p {
                PieceDoc::Periodic(h) => Some(h),
                PieceDoc::Transition(_) => None,
            })
            .collect();
        let period = |i: usize| match &seq.items[i] {
            TrajectoryDoc::Periodic(p) => p.period_s,
            _ => unreachable!(),
        };
        assert!(holds[0].duration_s >= period(0) - 1e-9);
        assert!(holds[1].duration_s >= 2.0 * period(1) - 1e-9);
        assert!(holds[1].duration_s < 3.0 * period(1));
        // The curve files are CSV with one row per departure phase.
        let curve = std::str::from_utf8(p.file(&curve_file(2)).unwrap()).unwrap();
        assert_eq!(curve.lines().count(), 1 + 24);
    }

    #[test]
    fn bad_sequences_name_the_field() {
        let e = validate(&spec(json!([]), json!({}))).unwrap_err();
        assert_eq!(e.path, "trajectory.items");
        let e = validate(&spec(two_items(), json!({"blend": "cubic"}))).unwrap_err();
        assert_eq!(e.path, "trajectory.blend");
        let e = validate(&spec(json!([{"center": [0, 0, -1]}]), json!({}))).unwrap_err();
        assert_eq!(e.path, "trajectory.items[0].type");
        let e = validate(&spec(
            two_items(),
            json!({"search": {"departure_phases": 0}}),
        ))
        .unwrap_err();
        assert_eq!(e.path, "trajectory.search.departure_phases");
        // An item whose centre is outside the static workspace has no natural motion.
        let mut items = two_items();
        items[1]["center"] = json!([-0.6, 0.0, -1.0]);
        let e = planned(spec(items, json!({}))).unwrap_err();
        assert_eq!(e.path, "trajectory.items[1].center");
        assert!(e.message.contains("static workspace"), "{e}");
        // The robot cannot rest outside the static workspace.
        let e = planned(spec(
            two_items(),
            json!({"start": {"position": [0.0, 0.6, -1.0]}}),
        ))
        .unwrap_err();
        assert_eq!(e.path, "trajectory.start");
    }
}
