//! `cspr plan` on point-to-point specs (thesis Ch. 5–6): the shipped
//! examples and bad inputs, through the real binary.

use assert_cmd::Command;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn cspr() -> Command {
    Command::cargo_bin("cspr").unwrap()
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// The 3-DOF star (Fig. 5.4): feasible, beyond the static workspace, back
/// at rest through an inserted point.
#[test]
fn star_example_plans_leaves_static_workspace_and_returns_to_rest() {
    let out = tempfile::tempdir().unwrap();
    cspr()
        .arg("plan")
        .arg(root().join("examples/3dof-star-point-to-point.json"))
        .arg("-o")
        .arg(out.path())
        .assert()
        .code(0);
    let plan = read_json(&out.path().join("plan.json"));
    let report = read_json(&out.path().join("report.json"));
    let t = &plan["trajectory"];
    assert_eq!(t["type"], "point_to_point");
    assert_eq!(t["ends_at_rest"], true);
    let points = t["points"].as_array().unwrap();
    assert_eq!(points[points.len() - 2]["origin"], "rest");
    let last = t["segments"].as_array().unwrap().last().unwrap().clone();
    for a in last["end_accel_mps2"].as_array().unwrap() {
        assert!(a.as_f64().unwrap().abs() < 1e-9);
    }
    assert_eq!(report["feasible"], true);
    // A pose is outside the static workspace when holding it needs a
    // negative tension; the star spends a good part of its time there.
    let outside = report["static_workspace"]["fraction_outside"]
        .as_f64()
        .unwrap();
    assert!(outside > 0.1, "fraction outside {outside}");
    for seg in report["segments"].as_array().unwrap() {
        assert!(seg["min_tension_n"].as_f64().unwrap() >= 0.0);
        assert!(seg["from_point"].as_u64().is_some());
    }
    let csv = std::fs::read_to_string(out.path().join("trajectory.csv")).unwrap();
    assert!(csv.lines().next().unwrap().contains("qw,qx,qy,qz"));
    assert!(csv.lines().next().unwrap().contains("wx_rps"));
}

fn spec_with_points(robot: &str, points: Value) -> Value {
    json!({"robot": robot, "trajectory": {"type": "point_to_point", "points": points}})
}

/// Run `cspr plan` on `spec`, expect exit 1 with `needle` in the message.
fn rejects(spec: Value, needle: &str) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("spec.json");
    std::fs::write(&path, spec.to_string()).unwrap();
    let out = cspr()
        .arg("plan")
        .arg(&path)
        .arg("-o")
        .arg(dir.path().join("out"))
        .assert()
        .code(1)
        .get_output()
        .clone();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(needle), "{needle:?} not in {err}");
    assert!(err.contains("spec.json"), "file not named: {err}");
    assert!(!dir.path().join("out/plan.json").exists());
}

#[test]
fn unknown_orientation_key_is_rejected() {
    rejects(
        spec_with_points(
            "laval-6dof",
            json!([{"position": [0, 0, -1.5]}, {"position": [0.2, 0, -1.5], "euler_rad": [0, 0.2, 0]}]),
        ),
        "trajectory.points[1]",
    );
}

#[test]
fn non_unit_quaternion_is_rejected() {
    rejects(
        spec_with_points(
            "laval-6dof",
            json!([{"position": [0, 0, -1.5]}, {"position": [0.2, 0, -1.5], "quaternion": [1, 0.2, 0, 0]}]),
        ),
        "trajectory.points[1].quaternion",
    );
}

#[test]
fn identical_consecutive_targets_are_rejected() {
    rejects(
        spec_with_points(
            "laval-3dof",
            json!([{"position": [0, 0, -1.2]}, {"position": [0.1, 0, -1.2]}, {"position": [0.1, 0, -1.2]}]),
        ),
        "same pose as point 2",
    );
}

#[test]
fn target_above_the_anchors_is_rejected() {
    rejects(
        spec_with_points(
            "laval-3dof",
            json!([{"position": [0, 0, -1.2]}, {"position": [0.1, 0, 0.2]}]),
        ),
        "trajectory.points[1].position",
    );
}

#[test]
fn orientation_on_a_point_mass_is_rejected() {
    rejects(
        spec_with_points(
            "laval-3dof",
            json!([{"position": [0, 0, -1.2]}, {"position": [0.1, 0, -1.2], "tilt_torsion_rad": [0, 0.1, 0]}]),
        ),
        "point mass has no orientation",
    );
}

#[test]
fn bad_intermediate_points_value_is_rejected() {
    let mut spec = spec_with_points(
        "laval-3dof",
        json!([{"position": [0, 0, -1.2]}, {"position": [0.1, 0, -1.2]}]),
    );
    spec["trajectory"]["intermediate_points"] = json!("sometimes");
    rejects(spec, "trajectory.intermediate_points");
}
