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
        // `cspr run` finds a verified lead-in and lead-out for every example.
        assert_eq!(
            report["runnable_from_rest"],
            json!(true),
            "{}: {}",
            ex.display(),
            report["run_from_rest"]
        );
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
        for svg in ["tensions.svg", "motion.svg", "cables.svg", "path.svg"] {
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

/// The shared corpus of bad specs (tests/corpus/bad-specs.json): what
/// each must be rejected for, and the JSON path or text its error names.
fn bad_corpus() -> Vec<(String, String, String)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/corpus/bad-specs.json");
    let doc = read_json(&path);
    let mut out = Vec::new();
    for c in doc["specs"].as_array().unwrap() {
        out.push((
            c["name"].as_str().unwrap().to_string(),
            c["spec"].to_string(),
            c["path"].as_str().unwrap().to_string(),
        ));
    }
    for c in doc["texts"].as_array().unwrap() {
        out.push((
            c["name"].as_str().unwrap().to_string(),
            c["text"].as_str().unwrap().to_string(),
            c["path"].as_str().unwrap().to_string(),
        ));
    }
    out
}

#[test]
fn bad_inputs_exit_1_naming_file_and_path() {
    let cases = bad_corpus();
    assert!(cases.len() >= 30, "corpus read: {}", cases.len());
    for (name, text, path) in cases {
        let (code, stderr, dir) = plan_text(&text);
        assert_eq!(code, 1, "{name}: {text}\n{stderr}");
        assert!(
            stderr.contains("bad-spec.json"),
            "{name}: no file name: {stderr}"
        );
        assert!(
            stderr.contains(&format!("`{path}`")) || stderr.contains(&path),
            "{name}: expected `{path}` in: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        assert!(
            !dir.path().join("out").exists(),
            "{name}: wrote output for a bad spec"
        );
    }
}

/// Invalid UTF-8 is refused with its position and the fix.
#[test]
fn invalid_utf8_names_the_position() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("latin1.json");
    std::fs::write(&spec, b"{\"robot\": \"laval-3dof\",\n \"x\": \"caf\xE9\"}").unwrap();
    let o = cspr()
        .arg("plan")
        .arg(&spec)
        .arg("-o")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("not UTF-8") && e.contains("line 2") && e.contains("save the file as UTF-8"),
        "{e}"
    );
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

/// A feasible plan that cannot be run from rest: the 3-DOF natural line
/// with a lower tension limit a hair under its own minimum (0.42183 N)
/// verifies, but every lead-in from rest dips below the limit (its ramp
/// adds accelerations the plan has no margin for). `cspr plan` says so in
/// report.json (`runnable_from_rest: false` with the reason) and in its
/// summary; `cspr run` refuses it before moving (exit 3).
#[test]
fn a_plan_without_a_verified_lead_in_reports_runnable_from_rest_false() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("no-lead-in.json");
    let text = json!({"robot": "laval-3dof",
        "trajectory": {"type": "periodic", "center": [0.0, 0.0, -1.2],
                       "line": {"direction": [1.0, 0.0, 0.0], "amplitude_m": 0.8}, "cycles": 1},
        "sample_rate_hz": 1000, "min_tension_n": 0.42182});
    std::fs::write(&spec, text.to_string()).unwrap();
    let out = dir.path().join("out");
    let o = cspr()
        .arg("plan")
        .arg(&spec)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{stdout}");
    assert!(stdout.contains("from rest   not runnable"), "{stdout}");
    let report = read_json(&out.join("report.json"));
    assert_eq!(report["feasible"], json!(true));
    assert_eq!(report["runnable_from_rest"], json!(false));
    let r = &report["run_from_rest"];
    let reason = r["reason"].as_str().unwrap();
    assert!(reason.contains("no verified lead-in from rest"), "{reason}");
    assert!(reason.contains("--max-lead-s"), "{reason}");
    for key in ["lead_in_s", "lead_out_s", "duration_s"] {
        assert_eq!(r[key], Value::Null, "{key}");
    }
    let run = cspr()
        .arg("run")
        .arg(out.join("plan.json"))
        .args(["--transport", "sim"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(3), "{err}");
    assert!(err.contains("no verified lead-in from rest"), "{err}");
}

fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// A sequence, then a periodic plan into the same folder: only the second
/// plan's files remain (issue 12, "outputs mixing runs"), and the
/// manifest lists exactly them.
#[test]
fn a_second_plan_removes_the_first_plans_files() {
    let ex = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let out = tempfile::tempdir().unwrap();
    let plan = |spec: &str| {
        cspr()
            .args(["plan", "-q", "-o"])
            .arg(out.path())
            .arg(ex.join(spec))
            .assert()
            .code(0);
        listing(out.path())
    };
    let first = plan("3dof-sequence.json");
    assert!(first.iter().any(|f| f == "sweep.svg"), "{first:?}");
    assert!(first.iter().any(|f| f.starts_with("transition-")));
    std::fs::write(out.path().join("notes.txt"), "mine").unwrap();
    let second = plan("3dof-horizontal-line.json");
    let manifest = std::fs::read_to_string(out.path().join(".cspr-outputs")).unwrap();
    let mut listed: Vec<String> = manifest
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(String::from)
        .chain([".cspr-outputs".to_string(), "notes.txt".to_string()])
        .collect();
    listed.sort();
    assert_eq!(second, listed, "only the second plan's files (and ours)");
    for f in [
        "plan.json",
        "report.json",
        "trajectory.csv",
        "trajectory.mcap",
        "tensions.svg",
    ] {
        assert!(second.iter().any(|s| s == f), "{f} missing: {second:?}");
    }
    assert!(
        !second
            .iter()
            .any(|f| f == "sweep.svg" || f.starts_with("transition-"))
    );
}

/// A plan that fails after its samples were streamed (the platform rises
/// to an anchor's height, found by the verification) leaves the output
/// folder as it was: no temporary, no half-written file.
#[test]
fn a_plan_failing_after_streaming_leaves_the_folder_untouched() {
    let mut spec = base();
    spec["trajectory"]["cos"] = json!([0.0, 0.0, 1.0]);
    spec["trajectory"]["center"] = json!([0.0, 0.0, -0.6]);
    spec["trajectory"]["omega_rad_s"] = json!(1.0);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("up.json");
    std::fs::write(&path, spec.to_string()).unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("old.txt"), "before").unwrap();
    let o = cspr()
        .args(["plan", "-q", "-o"])
        .arg(&out)
        .arg(&path)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("anchor"), "{stderr}");
    assert_eq!(listing(&out), ["old.txt"]);
}
