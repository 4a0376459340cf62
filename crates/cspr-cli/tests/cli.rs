//! The real `cspr` binary on the shipped examples and on bad inputs.
//!
//! - every example plans, is feasible, and writes the documented files and keys;
//! - bad inputs exit 1 naming the file and the JSON path, writing nothing;
//! - an infeasible plan exits 3 and says where; usage errors exit 2.

use assert_cmd::Command;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

fn examples() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    v.sort();
    v
}

fn cspr() -> Command {
    Command::cargo_bin("cspr").unwrap()
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn every_example_plans_feasibly_with_documented_outputs() {
    let examples = examples();
    assert!(examples.len() >= 4);
    for ex in examples {
        let out = tempfile::tempdir().unwrap();
        let assert = cspr()
            .arg("plan")
            .arg(&ex)
            .arg("-o")
            .arg(out.path())
            .assert();
        let output = assert.get_output();
        let stdout = String::from_utf8_lossy(&output.stdout);
        assert_eq!(
            output.status.code(),
            Some(0),
            "{}: {stdout}{}",
            ex.display(),
            String::from_utf8_lossy(&output.stderr)
        );
        assert!(stdout.contains("FEASIBLE"), "{stdout}");
        // stderr is a pipe here: no progress bars, nothing at all.
        assert!(
            output.stderr.is_empty(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let report = read_json(&out.path().join("report.json"));
        for key in [
            "feasible",
            "guaranteed",
            "duration_s",
            "sample_rate_hz",
            "tension_n",
            "cable_speed_mps_max",
            "static_workspace",
            "segments",
        ] {
            assert!(
                report.get(key).is_some(),
                "{}: report lacks {key}",
                ex.display()
            );
        }
        for key in ["min", "max", "min_at_s", "min_cable"] {
            assert!(
                report["tension_n"].get(key).is_some(),
                "tension_n lacks {key}"
            );
        }
        // Fully constrained frames (`*-frame.json`: anchors above and below
        // the platform) hold every pose inside the frame at rest: there is
        // no outside to leave.
        let frame = ex.to_string_lossy().ends_with("-frame.json");
        assert!(
            frame
                || report["static_workspace"]["fraction_outside"]
                    .as_f64()
                    .unwrap()
                    > 0.0,
            "{}: example never leaves the static workspace",
            ex.display()
        );
        assert_eq!(report["feasible"], json!(true));
        let plan = read_json(&out.path().join("plan.json"));
        assert_eq!(plan["verification"]["verified"], json!(true));
        let csv = std::fs::read_to_string(out.path().join("trajectory.csv")).unwrap();
        let rows = csv.lines().count() - 1;
        assert_eq!(rows as u64, report["samples"].as_u64().unwrap());
        let header = csv.lines().next().unwrap();
        assert!(
            header.starts_with("t_s,x_m,y_m,z_m,qw")
                && header.contains("tension1_n")
                && header.contains("length1_m")
        );
        // Viewable outputs (their contents: crates/cspr-plan/tests/outputs.rs).
        let mcap = std::fs::read(out.path().join("trajectory.mcap")).unwrap();
        assert!(mcap.starts_with(b"\x89MCAP0\r\n"), "{}", ex.display());
        for svg in ["tensions.svg", "motion.svg", "path.svg"] {
            let text = std::fs::read_to_string(out.path().join(svg)).unwrap();
            assert!(text.contains("<svg"), "{}: {svg}", ex.display());
            assert!(stdout.contains(svg), "summary lists {svg}");
        }
    }
}

#[test]
fn thesis_numbers_reach_plan_json() {
    let out = tempfile::tempdir().unwrap();
    let ex = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/3dof-horizontal-line.json");
    cspr()
        .arg("plan")
        .arg(ex)
        .arg("-o")
        .arg(out.path())
        .arg("-q")
        .assert()
        .code(0);
    let plan = read_json(&out.path().join("plan.json"));
    let t = &plan["trajectory"];
    assert!((t["omega_rad_s"].as_f64().unwrap() - 2.8592).abs() < 5e-5);
    for k in t["equilibrium"]["stiffness_npm"].as_array().unwrap() {
        assert!((k.as_f64().unwrap() - 0.3515).abs() < 5e-5);
    }
    assert_eq!(
        read_json(&out.path().join("report.json"))["guaranteed"],
        json!(true)
    );
}

/// A redundant robot says which tension distribution its numbers are; with
/// anchors in one plane its natural frequency is still √(−g/z_s) (Eq. 2.15),
/// and the CSV has one tension column per cable.
#[test]
fn redundant_robot_plans_with_max_margin_tensions() {
    let mut spec = read_json(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/4cable-point-mass-circle.json"),
    );
    for c in spec["robot"]["cables"].as_array_mut().unwrap() {
        c["base"][2] = json!(0.0);
    }
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("flat.json");
    std::fs::write(&file, spec.to_string()).unwrap();
    let out = dir.path().join("out");
    let assert = cspr()
        .arg("plan")
        .arg(&file)
        .arg("-o")
        .arg(&out)
        .assert()
        .code(0);
    let stdout = String::from_utf8_lossy(&assert.get_output().stdout).to_string();
    assert!(
        stdout.contains("4 cables, 1 kg; 1 redundant, tensions closest to mid-range"),
        "{stdout}"
    );
    let plan = read_json(&out.join("plan.json"));
    let w = plan["trajectory"]["omega_rad_s"].as_f64().unwrap();
    assert!((w - (9.81f64 / 1.5).sqrt()).abs() < 1e-9, "{w}");
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.contains("tension4_n") && !header.contains("tension5_n"),
        "{header}"
    );
}

/// Run `plan` on a spec given as JSON text; return (exit code, stderr, temp dir).
fn plan_text(text: &str) -> (i32, String, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("bad-spec.json");
    std::fs::write(&spec, text).unwrap();
    let out = dir.path().join("out");
    let o = cspr()
        .arg("plan")
        .arg(&spec)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        dir,
    )
}

fn base() -> Value {
    json!({"robot": "laval-3dof", "trajectory": {"type": "periodic", "center": [0.0, 0.0, -1.2], "sin": [0.8, 0.0, 0.0], "cycles": 1}})
}

fn custom(mass: Value, cables: Value) -> Value {
    json!({"robot": {"platform": {"type": "point_mass", "mass_kg": mass}, "cables": cables},
           "trajectory": {"type": "periodic", "center": [0.0, 0.0, -1.0], "sin": [0.1, 0.0, 0.0]}})
}

#[test]
fn bad_inputs_exit_1_naming_file_and_path() {
    let tri = json!([{"base": [0.7, 0.0, 0.0]}, {"base": [-0.35, 0.6, 0.0]}, {"base": [-0.35, -0.6, 0.0]}]);
    let mut cases: Vec<(String, String)> = Vec::new();
    let mut add = |v: Value, path: &str| cases.push((v.to_string(), path.to_string()));
    let mut v = base();
    v["trajectory"]["cyles"] = json!(2);
    add(v, "trajectory.cyles");
    let mut v = base();
    v["extra"] = json!(1);
    add(v, "extra");
    let mut v = base();
    v["trajectory"]["cycles"] = json!("two");
    add(v, "trajectory.cycles");
    let mut v = base();
    v["trajectory"]["center"] = json!([0.0, 0.0]);
    add(v, "trajectory.center");
    add(custom(json!(-1.0), tri.clone()), "robot.platform.mass_kg");
    add(custom(json!(0.0), tri.clone()), "robot.platform.mass_kg");
    add(
        custom(
            json!(1.0),
            json!([{"base": [0.7, 0.0, 0.0]}, {"base": [-0.35, 0.6, 0.0]}]),
        ),
        "robot.cables",
    );
    add(
        custom(
            json!(1.0),
            json!([{"base": [0.7, 0.0, 0.0]}, {"base": [-0.35, 0.6, 0.0]}, {"base": [0.7, 0.0, 0.0]}]),
        ),
        "`robot.cables[2]`: cables 1 and 3 are the same cable",
    );
    let thirteen: Vec<Value> = (0..13)
        .map(|j| json!({"base": [(j as f64).cos(), (j as f64).sin(), 0.0]}))
        .collect();
    add(custom(json!(1.0), json!(thirteen)), "robot.cables");
    let mut v = base();
    v["trajectory"]["sin"] = json!([0.0, 0.0, 1.5]);
    add(v, "trajectory");
    let mut v = base();
    v["trajectory"]["center"] = json!([-0.6, 0.0, -1.0]);
    add(v, "trajectory.center");
    let mut v = base();
    v["robot"] = json!("laval-9dof");
    add(v, "robot");
    let mut v = base();
    v["sample_rate_hz"] = json!(0);
    add(v, "sample_rate_hz");
    let mut v = base();
    v["trajectory"]["type"] = json!("spiral");
    add(v, "trajectory.type");
    let mut v = base();
    v["trajectory"]["omega_rad_s"] = json!(-2.0);
    add(v, "trajectory.omega_rad_s");
    // Infinity cannot be written in JSON; an overflowing literal is caught by the parser.
    cases.push((
        base().to_string().replace("-1.2", "-1e999"),
        "line 1".into(),
    ));
    cases.push(("{\"robot\": ".into(), "line 1".into()));
    for (text, path) in cases {
        let (code, stderr, dir) = plan_text(&text);
        assert_eq!(code, 1, "{text}\n{stderr}");
        assert!(stderr.contains("bad-spec.json"), "no file name: {stderr}");
        assert!(stderr.contains(&path), "expected `{path}` in: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(
            !dir.path().join("out").join("report.json").exists(),
            "wrote output for a bad spec"
        );
    }
}

#[test]
fn slack_equilibrium_names_the_cable() {
    let mut v = base();
    v["trajectory"]["center"] = json!([-0.6, 0.0, -1.0]);
    let (_, stderr, _) = plan_text(&v.to_string());
    assert!(stderr.contains("cable 1 would be slack"), "{stderr}");
}

#[test]
fn missing_file_exits_1() {
    let o = cspr().args(["plan", "no/such/spec.json"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no/such/spec.json"));
}

#[test]
fn infeasible_plan_exits_3_and_reports_where() {
    let mut v = base();
    v["trajectory"]["circle"] = json!({"radius_m": 0.8});
    v["trajectory"].as_object_mut().unwrap().remove("sin");
    v["trajectory"]["omega_rad_s"] = json!(4.5);
    let (code, stderr, dir) = plan_text(&v.to_string());
    assert_eq!(code, 3, "{stderr}");
    let report = read_json(&dir.path().join("out/report.json"));
    assert_eq!(report["feasible"], json!(false));
    assert_eq!(report["guaranteed"], json!(false));
    assert!(report["tension_n"]["min"].as_f64().unwrap() < 0.0);
    assert!(!report["problems"].as_array().unwrap().is_empty());
}

#[test]
fn usage_errors_exit_2() {
    assert_eq!(cspr().arg("plan").output().unwrap().status.code(), Some(2));
    assert_eq!(cspr().arg("fly").output().unwrap().status.code(), Some(2));
    assert_eq!(
        cspr().arg("--help").output().unwrap().status.code(),
        Some(0)
    );
}

#[test]
fn schema_prints_the_spec_schema() {
    let out = cspr().arg("schema").output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let schema: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(schema["title"], json!("cspr spec"));
    assert_eq!(
        schema["$schema"],
        json!("https://json-schema.org/draft/2020-12/schema")
    );
    assert!(schema["properties"]["trajectory"].is_object());
}
