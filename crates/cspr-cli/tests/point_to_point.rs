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

/// The 6-DOF 19-point example (like Figs. 6.5–6.8): large tilts, well
/// outside the static workspace, back to rest through an inserted point.
#[test]
fn six_dof_example_leaves_static_workspace_and_returns_to_rest() {
    use cspr_core::dynamics::is_statically_feasible;
    use cspr_core::{Pose, Robot, quat};
    let out = tempfile::tempdir().unwrap();
    cspr()
        .arg("plan")
        .arg(root().join("examples/6dof-19-point-tilts.json"))
        .arg("-o")
        .arg(out.path())
        .assert()
        .code(0);
    let plan = read_json(&out.path().join("plan.json"));
    let report = read_json(&out.path().join("report.json"));
    let t = &plan["trajectory"];
    assert_eq!(t["ends_at_rest"], true);
    let points = t["points"].as_array().unwrap();
    let targets = points.iter().filter(|p| p["origin"] == "target").count();
    assert_eq!(targets, 20, "19 points and the return to point 1");
    assert_eq!(points[points.len() - 2]["origin"], "rest");
    // Holding many of the targets at rest would need a negative tension.
    let robot = Robot::laval_6dof(0.035);
    let v = |p: &Value, k: &str, i: usize| p[k][i].as_f64().unwrap();
    let outside = points
        .iter()
        .filter(|p| {
            let pose = Pose {
                position_m: nalgebra::Vector3::new(
                    v(p, "position", 0),
                    v(p, "position", 1),
                    v(p, "position", 2),
                ),
                orientation: quat::from_tilt_torsion(
                    v(p, "tilt_torsion_rad", 0),
                    v(p, "tilt_torsion_rad", 1),
                    v(p, "tilt_torsion_rad", 2),
                ),
            };
            !is_statically_feasible(&robot, &pose, 0.0)
        })
        .count();
    assert!(
        outside >= 8,
        "only {outside} points outside the static workspace"
    );
    let max_tilt = points
        .iter()
        .map(|p| v(p, "tilt_torsion_rad", 1))
        .fold(0.0, f64::max);
    assert!(max_tilt >= 0.5, "largest tilt {max_tilt} rad");
    assert!(
        report["static_workspace"]["fraction_outside"]
            .as_f64()
            .unwrap()
            > 0.2
    );
    assert_eq!(report["feasible"], true);
    for seg in report["segments"].as_array().unwrap() {
        assert!(seg["min_tension_n"].as_f64().unwrap() >= 0.02);
    }
}

fn write_spec(dir: &Path, spec: &Value) -> PathBuf {
    let path = dir.join("spec.json");
    std::fs::write(&path, spec.to_string()).unwrap();
    path
}

/// A target outside the attainable triangle of the first leg needs an
/// intermediate point; `"auto"` inserts one, without it the plan fails and
/// says which leg.
#[test]
fn auto_inserts_an_intermediate_point_where_needed() {
    let dir = tempfile::tempdir().unwrap();
    let mut spec = spec_with_points(
        "laval-3dof",
        json!([{"position": [0.0, 0.0, -1.2]}, {"position": [-0.6, 0.0, -1.2]}]),
    );
    let path = write_spec(dir.path(), &spec);
    let out = dir.path().join("direct");
    cspr()
        .arg("plan")
        .arg(&path)
        .arg("-o")
        .arg(&out)
        .assert()
        .code(3);
    let report = read_json(&out.join("report.json"));
    assert_eq!(report["segments"][0]["feasible"], false);
    assert!(
        report["problems"]
            .as_array()
            .unwrap()
            .iter()
            .any(|p| p.as_str().unwrap().contains("leg 1"))
    );

    spec["trajectory"]["intermediate_points"] = json!("auto");
    let path = write_spec(dir.path(), &spec);
    let out = dir.path().join("auto");
    cspr()
        .arg("plan")
        .arg(&path)
        .arg("-o")
        .arg(&out)
        .assert()
        .code(0);
    let plan = read_json(&out.join("plan.json"));
    let points = plan["trajectory"]["points"].as_array().unwrap();
    assert_eq!(points.len(), 3);
    assert_eq!(points[1]["origin"], "intermediate");
    let report = read_json(&out.join("report.json"));
    assert_eq!(report["point_to_point"]["inserted_points"][0]["point"], 2);
}

/// An unreachable target with no intermediate point on the grid is named.
#[test]
fn unreachable_target_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let mut spec = spec_with_points(
        "laval-3dof",
        json!([{"position": [0.0, 0.0, -1.2]}, {"position": [-3.0, 0.0, -1.2]}]),
    );
    spec["trajectory"]["intermediate_points"] = json!("auto");
    spec["trajectory"]["search"] = json!({"grid": [6, 6, 1], "heights_m": [-1.2]});
    let path = write_spec(dir.path(), &spec);
    let out = dir.path().join("o");
    let o = cspr()
        .arg("plan")
        .arg(&path)
        .arg("-o")
        .arg(&out)
        .assert()
        .code(3)
        .get_output()
        .clone();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("target 2"), "{text}");
}

#[test]
fn region_writes_exact_polygons_for_the_point_mass() {
    let out = tempfile::tempdir().unwrap();
    cspr()
        .args(["region", "--after", "9", "-o"])
        .arg(out.path())
        .arg(root().join("examples/3dof-star-point-to-point.json"))
        .assert()
        .code(0);
    let doc = read_json(&out.path().join("region.json"));
    assert_eq!(doc["kind"], "polygons");
    let regions = doc["regions"].as_array().unwrap();
    assert_eq!(regions.len(), 3);
    for r in regions {
        assert!(r["area_m2"].as_f64().unwrap() > 0.0);
    }
    let csv = std::fs::read_to_string(out.path().join("attainable.csv")).unwrap();
    assert!(csv.starts_with("x_m,y_m\n") && csv.lines().count() >= 4);
    let svg = region_svg_checked(out.path());
    for l in [
        "previous point (P…)",
        "target (P…)",
        "intersection",
        "static workspace at this height",
    ] {
        assert!(svg.contains(l), "region.svg lacks {l}");
    }
}

/// region.svg is well-formed, no two labels overlap, and every fill shown
/// is a legend swatch's colour (fills are opaque, so overlaps show the
/// later region's colour, the legend's).
fn region_svg_checked(dir: &Path) -> String {
    let svg = std::fs::read_to_string(dir.join("region.svg")).unwrap();
    let overlaps = cspr_plan::svg_check::overlapping_texts(&svg).unwrap();
    assert!(overlaps.is_empty(), "{overlaps:?}");
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let fills = |tag: &str| -> std::collections::BTreeSet<String> {
        doc.descendants()
            .filter(|n| n.has_tag_name(tag))
            .filter_map(|n| n.attribute("fill").map(str::to_string))
            .filter(|f| f != "none" && f != "#FFFFFF")
            .collect()
    };
    let legend = fills("rect");
    for f in fills("polygon") {
        // Anchor triangles (grey) and marker dots are not region fills.
        if f != "#3C3C3C" {
            assert!(legend.contains(&f), "fill {f} not in the legend {legend:?}");
        }
    }
    svg
}

#[test]
fn region_grid_for_the_rigid_platform() {
    let out = tempfile::tempdir().unwrap();
    cspr()
        .args(["region", "--after", "19", "--grid", "8,8,3", "-o"])
        .arg(out.path())
        .arg(root().join("examples/6dof-19-point-tilts.json"))
        .assert()
        .code(0);
    let doc = read_json(&out.path().join("region.json"));
    assert_eq!(doc["kind"], "grid");
    assert_eq!(doc["candidates"], 8 * 8 * 3);
    assert!(doc["both"].as_u64().unwrap() > 0);
    assert!(doc["attainable"].as_u64().unwrap() < 8 * 8 * 3);
    let csv = std::fs::read_to_string(out.path().join("grid.csv")).unwrap();
    assert_eq!(csv.lines().count(), 8 * 8 * 3 + 1);
    let svg = region_svg_checked(out.path());
    assert!(svg.contains("attainable and reaches the next target"));
}

/// A redundant point mass (4 cables) has no exact polygons (Eq. 5.35 needs
/// a square structure matrix): `cspr region` screens an x, y grid.
#[test]
fn region_grid_for_the_redundant_point_mass() {
    let out = tempfile::tempdir().unwrap();
    cspr()
        .args(["region", "--after", "2", "--grid", "12,12", "-o"])
        .arg(out.path())
        .arg(root().join("examples/4cable-star-point-to-point.json"))
        .assert()
        .code(0);
    let doc = read_json(&out.path().join("region.json"));
    assert_eq!(doc["kind"], "grid");
    assert_eq!(doc["axes"], serde_json::json!(["x_m", "y_m"]));
    assert_eq!(doc["candidates"], 12 * 12);
    let both = doc["both"].as_u64().unwrap();
    assert!(both > 0 && both < 12 * 12, "{both}");
    let svg = region_svg_checked(out.path());
    assert!(svg.contains("attainable and reaches the next target"));
}

#[test]
fn region_rejects_a_point_that_does_not_exist() {
    let out = tempfile::tempdir().unwrap();
    let o = cspr()
        .args(["region", "--after", "40", "-o"])
        .arg(out.path())
        .arg(root().join("examples/3dof-star-point-to-point.json"))
        .assert()
        .code(1)
        .get_output()
        .clone();
    assert!(String::from_utf8_lossy(&o.stderr).contains("--after 40"));
}

/// `max_swings` outside its range, an unknown `swing_choice`, or swing
/// settings without automatic points are refused naming the field.
#[test]
fn bad_swing_settings_are_rejected() {
    let base = || {
        let mut spec = spec_with_points(
            "laval-3dof",
            json!([{"position": [0, 0, -1.2]}, {"position": [0.1, 0, -1.2]}]),
        );
        spec["trajectory"]["intermediate_points"] = json!("auto");
        spec
    };
    let mut spec = base();
    spec["trajectory"]["max_swings"] = json!(0);
    rejects(spec, "trajectory.max_swings");
    let mut spec = base();
    spec["trajectory"]["max_swings"] = json!(21);
    rejects(spec, "trajectory.max_swings");
    let mut spec = base();
    spec["trajectory"]["swing_choice"] = json!("fastest");
    rejects(spec, "trajectory.swing_choice");
    let mut spec = base();
    spec["trajectory"]["intermediate_points"] = json!("none");
    spec["trajectory"]["max_swings"] = json!(3);
    rejects(spec, "trajectory.max_swings");
}

/// The swing example through the binary: feasible, its swing points in
/// plan.json and report.json, a `swings` line in the summary.
#[test]
fn swing_example_reports_its_swings() {
    let out = tempfile::tempdir().unwrap();
    let o = cspr()
        .arg("plan")
        .arg(root().join("examples/3dof-swing-reach.json"))
        .arg("-o")
        .arg(out.path())
        .assert()
        .code(0)
        .get_output()
        .clone();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("swings    target 2: 2 swing point(s) S1–S2"),
        "{text}"
    );
    let plan = read_json(&out.path().join("plan.json"));
    let swing_points = plan["trajectory"]["points"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["origin"] == "swing")
        .count();
    assert!(swing_points >= 2, "{swing_points}");
    let report = read_json(&out.path().join("report.json"));
    let swings = report["point_to_point"]["swings"].as_array().unwrap();
    assert_eq!(swings[0]["target"], 2);
    assert_eq!(swings[0]["swing_points"], 2);
}

/// `cspr region --swings K`: the reach map, more cells with more swings.
#[test]
fn region_swings_writes_a_reach_map() {
    let out = tempfile::tempdir().unwrap();
    cspr()
        .args([
            "region", "--after", "1", "--swings", "2", "--grid", "15,15", "-o",
        ])
        .arg(out.path())
        .arg(root().join("examples/3dof-swing-reach.json"))
        .assert()
        .code(0);
    let doc = read_json(&out.path().join("region.json"));
    assert_eq!(doc["kind"], "reach");
    let per: Vec<u64> = doc["cells_per_swings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(per.len(), 3);
    assert!(per.iter().all(|&n| n > 0), "{per:?}");
    let csv = std::fs::read_to_string(out.path().join("reach.csv")).unwrap();
    assert!(csv.starts_with("x_m,y_m,z_m,swings\n"));
    assert_eq!(csv.lines().count(), 1 + 15 * 15);
    assert!(out.path().join("reach.svg").exists());
    // --z off the plane is refused (exit 1), naming the flag.
    let o = cspr()
        .args([
            "region", "--after", "1", "--swings", "2", "--z", "-1.0", "-o",
        ])
        .arg(out.path())
        .arg(root().join("examples/3dof-swing-reach.json"))
        .assert()
        .code(1)
        .get_output()
        .clone();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--z"), "{err}");
}
