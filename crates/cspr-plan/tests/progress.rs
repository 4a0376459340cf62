//! Progress of every long search reaches the installed reporter (the
//! `cspr` binary draws it as bars on a terminal): the verification, the
//! `δ` sweep of each transition, the intermediate-point and swing searches,
//! and `cspr region`'s grid and reach map. Each task finishes, and the
//! tasks whose step counts are known in advance end exactly at their total
//! (a bar that ends at 100 %, whose ETA is then right).
//!
//! One test, because the reporter is installed once per process.

use cspr_plan::progress::{LoggedTask, TaskLog, set_reporter};
use cspr_plan::region::{RegionRequest, regions};
use serde_json::Value;
use std::path::PathBuf;

fn example(name: &str) -> (Value, PathBuf) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let text = std::fs::read_to_string(dir.join(name)).unwrap();
    (cspr_plan::parse_json(&text).unwrap(), dir)
}

fn spec(v: &Value, dir: &std::path::Path) -> cspr_plan::Spec {
    cspr_plan::validate_in(v, dir).unwrap()
}

#[test]
fn every_long_search_reports_progress_that_ends_at_its_total() {
    let log = TaskLog::default();
    assert!(set_reporter(Box::new(log.clone())));
    let take = || log.take();

    // A sequence: one task per transition, then the verification.
    let (mut v, dir) = example("3dof-sequence.json");
    v["trajectory"]["search"] = serde_json::json!({"departure_phases": 24});
    cspr_plan::plan(&spec(&v, &dir), "3dof-sequence.json").unwrap();
    let tasks = take();
    let labels: Vec<&str> = tasks.iter().map(|t| t.label.as_str()).collect();
    assert_eq!(
        labels,
        [
            "transition 1/5",
            "transition 2/5",
            "transition 3/5",
            "transition 4/5",
            "transition 5/5",
            "verifying"
        ]
    );
    for LoggedTask {
        label,
        total,
        done,
        finished,
    } in &tasks
    {
        assert!(*finished, "{label} finished");
        assert_eq!(done, total, "{label}: steps reported = announced");
    }

    // Point to point with an inserted point (the star's is a rest point
    // before the final target): the search shows one step per candidate.
    let (v, dir) = example("3dof-star-point-to-point.json");
    cspr_plan::plan(&spec(&v, &dir), "star").unwrap();
    let tasks = take();
    assert!(
        tasks
            .iter()
            .any(|t| t.label == "rest point" || t.label.starts_with("intermediate point at z = ")),
        "{tasks:?}"
    );
    for LoggedTask {
        label,
        total,
        done,
        finished,
    } in &tasks
    {
        assert!(
            *finished && done == total && *total > 0,
            "{label}: {done}/{total}"
        );
    }

    // A swing chain: one task per swing depth (its total fixed once the
    // arrivals to try are known); its nested rest-point searches (in
    // parallel) stay silent.
    let (v, dir) = example("3dof-swing-reach.json");
    cspr_plan::plan(&spec(&v, &dir), "swing").unwrap();
    let tasks = take();
    assert!(
        tasks.iter().any(|t| t.label.starts_with("swing point 1/6")),
        "{tasks:?}"
    );
    let swings: Vec<_> = tasks
        .iter()
        .filter(|t| t.label.starts_with("swing point"))
        .collect();
    assert!(swings.len() >= 2, "{tasks:?}");
    for LoggedTask {
        label,
        total,
        done,
        finished,
    } in &tasks
    {
        assert!(*finished && done == total, "{label}: {done}/{total}");
    }

    // `cspr region`: the reach map, level by level, and the grid.
    let request = |swings| RegionRequest {
        after: 1,
        z_m: None,
        axes: vec![],
        grid: Some(vec![12, 12]),
        swings,
    };
    let (v, dir) = example("3dof-swing-reach.json");
    regions(&spec(&v, &dir), "swing", &request(Some(1))).unwrap();
    let tasks = take();
    assert_eq!(tasks[0].label, "reach map: 0 of 1 swing(s)", "{tasks:?}");
    for LoggedTask {
        label,
        total,
        done,
        finished,
    } in &tasks
    {
        assert!(*finished && done == total, "{label}: {done}/{total}");
    }
    let (v, dir) = example("4cable-star-point-to-point.json");
    regions(&spec(&v, &dir), "4cable", &request(None)).unwrap();
    let tasks = take();
    assert_eq!(tasks.len(), 1, "{tasks:?}");
    assert_eq!(
        tasks[0],
        LoggedTask {
            label: "region grid".into(),
            total: 144,
            done: 144,
            finished: true
        }
    );
}
