//! The whole verified plan, from rest to rest, for every shipped example
//! (examples/*.json) on simulated winches and a stepped clock: the
//! commanded lengths are a lead-in from rest, then the plan's own
//! `trajectory.csv` lengths sample for sample, then a lead-out to rest
//! (at rest at both ends, at the plan's rest pose).

mod support;

use cspr_core::kinematics::cable_kinematics;
use cspr_rt::clock::SteppedClock;
use cspr_rt::runner::{Outcome, RunConfig};
use cspr_rt::session;
use cspr_rt::supervisor::{LEAD_IN_GRID_S, StopOptions, is_at_rest};
use cspr_rt::transport::sim::SimFaults;

/// The loop rate: plan time 0 falls on a tick (lead-ins are whole multiples
/// of 10 ms) and every tick meets a `trajectory.csv` sample.
const RATE: f64 = 500.0;

/// The lengths columns of `trajectory.csv`: `(t, lengths)` per sample.
fn csv_lengths(csv: &str, n: usize) -> Vec<(f64, Vec<f64>)> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let first = header.iter().position(|h| *h == "length1_m").unwrap();
    lines
        .map(|l| {
            let v: Vec<f64> = l
                .split(',')
                .take(first + n)
                .map(|x| x.parse().unwrap())
                .collect();
            (v[0], v[first..first + n].to_vec())
        })
        .collect()
}

fn whole_plan(name: &str) {
    let path = support::example(name);
    let text = std::fs::read_to_string(&path).unwrap();
    let dir = path.parent().unwrap();
    let spec = cspr_plan::spec::validate_in(&serde_json::from_str(&text).unwrap(), dir).unwrap();
    let planned = cspr_plan::plan(&spec, name).unwrap();
    assert!(planned.feasible, "{name}: the example plans feasible");
    let csv = String::from_utf8(planned.file("trajectory.csv").unwrap().to_vec()).unwrap();
    let loaded = session::from_doc(planned.plan, None).unwrap();
    let n = loaded.robot.cables.len();
    let samples = csv_lengths(&csv, n);
    // The lead-in/lead-out here; the stop table is the runner tests' concern.
    let p = session::prepare(&loaded, &StopOptions::none()).unwrap();
    let (lead_in_s, plan_s) = (p.plan_start_s, p.plan_end_s - p.plan_start_s);
    let lead_out_s = p.main.duration_s() - p.plan_end_s;
    assert!(
        (plan_s - loaded.doc.duration_s).abs() < 1e-9,
        "{name}: the whole plan plays"
    );
    let on_grid = (lead_in_s / LEAD_IN_GRID_S).round() * LEAD_IN_GRID_S;
    assert!((lead_in_s - on_grid).abs() < 1e-9, "{name}: {lead_in_s}");
    // From rest (at the program's rest pose) to rest (there too, or at a
    // sequence's end pose).
    let d = p.main.duration_s();
    for t in [0.0, d] {
        assert!(is_at_rest(&p.main.motion(t)), "{name}: at rest at t = {t}");
    }
    let start = p.main.motion(0.0).pose;
    assert!((start.position_m - p.rest.position_m).norm() < 1e-9);
    // A plan that does not start (end) at rest has a lead-in (lead-out).
    let plan = &loaded.plan;
    assert_eq!(lead_in_s > 0.0, !is_at_rest(&plan.motion(0.0)), "{name}");
    let end = plan.motion(plan.duration_s());
    assert_eq!(lead_out_s > 0.0, !is_at_rest(&end), "{name}");

    let cfg = RunConfig {
        rate_hz: RATE,
        ..RunConfig::default()
    };
    let mut clock = SteppedClock::new(vec![], 0);
    let mut sim = support::sim_at(&p, &p.start_counts(), RATE, SimFaults::default());
    let (report, records) = support::run_logged(&p, &cfg, &mut clock, &mut sim, None);
    assert_eq!(report.outcome, Outcome::Completed, "{name}");
    // The simulated drives confirm rest at the end.
    assert_eq!(report.exit_code(), 0, "{name}: {}", report.describe());
    let ticks = support::ticks(&records);

    // Commanded lengths at rest at both ends.
    for (tick, pose) in [
        (ticks.first().unwrap(), start),
        (ticks.last().unwrap(), p.main.motion(d).pose),
    ] {
        let rest = cable_kinematics(&p.robot, &cspr_core::Motion::rest(pose));
        for j in 0..n {
            assert!(
                (tick.length_m[j] - rest.length_m[j]).abs() < 1e-9,
                "{name}: cable {} at t = {} s: {} m, rest {} m",
                j + 1,
                tick.t_s,
                tick.length_m[j],
                rest.length_m[j]
            );
        }
    }
    // Between lead-in and lead-out: the plan's samples themselves.
    let rate = loaded.doc.sample_rate_hz;
    let mut compared = 0;
    for tick in &ticks {
        let t_plan = tick.t_s - lead_in_s;
        if !(-1e-9..=plan_s + 1e-9).contains(&t_plan) {
            continue;
        }
        let i = (t_plan * rate).round() as usize;
        let (t_csv, lengths) = &samples[i.min(samples.len() - 1)];
        if (t_csv - t_plan).abs() > 1e-6 {
            continue; // this tick falls between two samples
        }
        for j in 0..n {
            assert!(
                (tick.length_m[j] - lengths[j]).abs() < 2e-9,
                "{name}: plan t = {t_plan:.4} s, cable {}: commanded {} m, trajectory.csv {} m",
                j + 1,
                tick.length_m[j],
                lengths[j]
            );
            let w = &p.winches[j];
            assert!((w.length_m(tick.counts[j]) - lengths[j]).abs() <= w.quantisation_m() + 1e-9);
        }
        compared += 1;
    }
    // Every tick of the plan met a sample (the csv is at least as dense).
    let expected = (plan_s * RATE.min(rate)).floor() as usize;
    assert!(
        compared >= expected,
        "{name}: {compared} ticks compared with trajectory.csv, expected {expected}"
    );
}

macro_rules! examples {
    ($($test:ident => $file:literal,)*) => {
        $(#[test] fn $test() { whole_plan($file); })*

        #[test]
        fn every_shipped_example_is_listed() {
            let mut listed = vec![$($file),*];
            listed.sort();
            let dir = support::example("");
            let mut shipped: Vec<String> = std::fs::read_dir(dir)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .filter(|f| f.ends_with(".json"))
                .collect();
            shipped.sort();
            assert_eq!(listed, shipped);
        }
    };
}

examples! {
    segesta_frame_10cable => "10cable-segesta-frame.json",
    circle_winches_3dof => "3dof-circle-winches.json",
    elevated_ellipse_3dof => "3dof-elevated-ellipse.json",
    horizontal_circle_3dof => "3dof-horizontal-circle.json",
    horizontal_line_3dof => "3dof-horizontal-line.json",
    sequence_3dof => "3dof-sequence.json",
    star_point_to_point_3dof => "3dof-star-point-to-point.json",
    swing_reach_3dof => "3dof-swing-reach.json",
    star_path_3dof => "3dof-star-path.json",
    uneven_anchors_circle_3dof => "3dof-uneven-anchors-circle.json",
    planar_line_4cable => "4cable-planar-line.json",
    point_mass_circle_4cable => "4cable-point-mass-circle.json",
    star_point_to_point_4cable => "4cable-star-point-to-point.json",
    tilts_19_point_6dof => "6dof-19-point-tilts.json",
    path_19_point_6dof => "6dof-19-point-path.json",
    constant_orientation_ellipse_6dof => "6dof-constant-orientation-ellipse.json",
    sequence_6dof => "6dof-sequence.json",
    tilt_combined_6dof => "6dof-tilt-combined.json",
    robocrane_ellipse_6cable => "6cable-robocrane-ellipse.json",
    ipanema_frame_8cable => "8cable-ipanema-frame.json",
    rigid_ellipse_8cable => "8cable-rigid-ellipse.json",
    rigid_path_8cable => "8cable-rigid-path.json",
    cogiro_pulleys_ellipse => "cogiro-pulleys-ellipse.json",
    planar_circle_rotation => "planar-circle-rotation.json",
    planar_horizontal_rotation => "planar-horizontal-rotation.json",
    planar_pure_rotation => "planar-pure-rotation.json",
    planar_translation_line => "planar-translation-line.json",
}
