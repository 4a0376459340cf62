//! The `path` family through the real binary:
//! - a path with winch limits plans feasibly, writes `path_speed.svg` and
//!   the `path` report, and `cspr run --transport sim` runs it to the end;
//! - bad paths exit 1 naming the JSON path: a start outside the static
//!   workspace, a blend without a radius, a duplicate waypoint.

use assert_cmd::Command;
use serde_json::{Value, json};

fn cspr() -> Command {
    Command::cargo_bin("cspr").unwrap()
}

fn winch(max_speed_mps: f64) -> Value {
    json!({"metres_per_count": 1e-6, "direction": 1, "home_length_m": 1.5,
           "max_speed_mps": max_speed_mps, "max_accel_mps2": 30.0})
}

fn spec(points: Value, extra: Value) -> Value {
    let mut trajectory = json!({"type": "path", "points": points, "grid_points": 300});
    for (k, v) in extra.as_object().unwrap() {
        trajectory[k] = v.clone();
    }
    json!({
        "robot": {"preset": "laval-3dof", "winches": [winch(0.4), winch(0.4), winch(0.4)]},
        "trajectory": trajectory,
        "sample_rate_hz": 500
    })
}

fn write(dir: &std::path::Path, v: &Value) -> std::path::PathBuf {
    let p = dir.join("spec.json");
    std::fs::write(&p, serde_json::to_string_pretty(v).unwrap()).unwrap();
    p
}

fn turn() -> Value {
    json!([{"position": [0.1, 0.2, -1.2]}, {"position": [-0.4, 0.0, -1.15]}, {"position": [0.1, -0.2, -1.2]}])
}

#[test]
fn a_path_with_winch_limits_plans_and_runs_on_sim() {
    let dir = tempfile::tempdir().unwrap();
    let spec_path = write(
        dir.path(),
        &spec(turn(), json!({"curve": "blend", "blend_radius_m": 0.1})),
    );
    let out_dir = dir.path().join("out");
    let out = cspr()
        .arg("plan")
        .arg(&spec_path)
        .arg("-o")
        .arg(&out_dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("trajectory  path (blend)") && text.contains("winches"),
        "{text}"
    );
    assert!(out_dir.join("path_speed.svg").exists());
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("report.json")).unwrap())
            .unwrap();
    let path = &report["path"];
    assert_eq!(path["curve"], "blend");
    let attempts = path["attempts"].as_array().unwrap();
    let last = attempts.last().unwrap();
    assert!(last["ok"].as_bool().unwrap());
    assert!(last["winch_speed_ratio"].as_f64().unwrap() <= 1.0);
    // The winch speed limit is what bounds part of the motion.
    let active = path["active"].as_array().unwrap();
    assert!(
        active.iter().any(|a| a["constraint"] == "winch_speed"),
        "{active:?}"
    );
    let log = dir.path().join("run.mcap");
    let run = cspr()
        .arg("run")
        .arg(out_dir.join("plan.json"))
        .args([
            "--transport",
            "sim",
            "--rate",
            "200",
            "--miss-window-s",
            "0.000001",
            "--log",
        ])
        .arg(&log)
        .output()
        .unwrap();
    let run_text = format!(
        "{}{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    assert_eq!(run.status.code(), Some(0), "{run_text}");
    assert!(run_text.contains("completed"), "{run_text}");
}

#[test]
fn bad_paths_name_their_field() {
    let cases = [
        (
            spec(
                json!([{"position": [-0.6, 0.0, -1.0]}, {"position": [0.0, 0.0, -1.2]}]),
                json!({}),
            ),
            "trajectory.points[0]",
            "statically feasible",
        ),
        (
            spec(turn(), json!({"curve": "blend"})),
            "trajectory.blend_radius_m",
            "needs `blend_radius_m`",
        ),
        (
            spec(
                json!([{"position": [0.0, 0.0, -1.2]}, {"position": [0.1, 0.0, -1.2]}, {"position": [0.1, 0.0, -1.2]}]),
                json!({}),
            ),
            "trajectory.points[2]",
            "same pose",
        ),
    ];
    for (v, field, words) in cases {
        let dir = tempfile::tempdir().unwrap();
        let p = write(dir.path(), &v);
        let out_dir = dir.path().join("out");
        let out = cspr()
            .arg("plan")
            .arg(&p)
            .arg("-o")
            .arg(&out_dir)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(err.contains(field) && err.contains(words), "{err}");
        assert!(!out_dir.join("plan.json").exists());
    }
}
