//! Point-to-point planning (thesis Ch. 5–6):
//! - plan and verify the 6-DOF 19-point example at 1 kHz (legs, rest-point
//!   search, full verification; and the whole `cspr plan` pipeline);
//! - a 6-DOF intermediate-point search over a 40 × 40 × 20 grid of (x, y, θ)
//!   candidates, both legs of each candidate screened (target < 1 s);
//! - the exact attainable polygon of the point mass.

use criterion::{Criterion, criterion_group, criterion_main};
use cspr_core::feasibility::{VerifyOptions, verify};
use cspr_core::region::{Polygon, attainable_region};
use cspr_core::trajectory::point_to_point::natural_frequency_rps;
use cspr_core::{Pose, Robot};
use cspr_plan::budget::Work;
use cspr_plan::point_to_point::{best_intermediate, candidate_grid, plan_legs};
use cspr_plan::spec::{PointSearch, Spec, TrajectorySpec, parse_json, validate};
use nalgebra::Vector3;
use std::hint::black_box;
use std::time::Duration;

fn example(name: &str) -> Spec {
    let path = format!("{}/examples/{name}", env!("CARGO_MANIFEST_DIR"));
    validate(&parse_json(&std::fs::read_to_string(path).unwrap()).unwrap()).unwrap()
}

fn nineteen_points(c: &mut Criterion) {
    let spec = example("6dof-19-point-tilts.json");
    let TrajectorySpec::PointToPoint(p) = &spec.trajectory else {
        unreachable!()
    };
    let opts = VerifyOptions {
        sample_rate_hz: 1000.0,
        min_tension_n: spec.min_tension_n,
    };
    let mut g = c.benchmark_group("point_to_point");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    g.bench_function("6dof_19_points_plan_and_verify_1khz", |b| {
        b.iter(|| {
            let plan = plan_legs(&spec.robot, p).unwrap();
            let v = verify(&spec.robot, &plan.trajectory(), &opts, |_| {});
            black_box(v.feasible)
        })
    });
    g.bench_function("6dof_19_points_cspr_plan_all_outputs", |b| {
        b.iter(|| black_box(cspr_plan::plan(&spec, "bench.json").unwrap().feasible))
    });
    g.finish();
}

fn intermediate_search(c: &mut Criterion) {
    // The return after point 19 of the example: outside the static
    // workspace with a carried acceleration, towards the centre.
    let robot = Robot::laval_6dof(0.035);
    let from = Pose::at(Vector3::new(-0.27, -0.27, -1.55));
    let accel = Vector3::new(1.965, 1.916, 0.0);
    let to = Pose::at(Vector3::new(0.0, 0.0, -1.5));
    let search = PointSearch {
        grid: [40, 40, 20],
        ..PointSearch::default()
    };
    let cands = candidate_grid(&robot, &search, -1.5);
    assert_eq!(cands.len(), 32_000);
    let opts = VerifyOptions {
        sample_rate_hz: search.sample_rate_hz,
        min_tension_n: 0.0,
    };
    let mut g = c.benchmark_group("point_to_point");
    g.sample_size(10).measurement_time(Duration::from_secs(15));
    g.bench_function("6dof_intermediate_search_40x40x20", |b| {
        b.iter(|| {
            let work = Work::new(u64::MAX);
            let found = best_intermediate(&robot, &from, &accel, &to, &cands, &opts, &work);
            black_box(found.is_ok_and(|f| f.is_some()))
        })
    });
    g.finish();
}

fn exact_polygon(c: &mut Criterion) {
    let robot = Robot::laval_3dof();
    let from = Pose::at(Vector3::new(0.35, -0.35, -1.3));
    let accel = Vector3::new(-2.89, 2.71, 0.0);
    let w = natural_frequency_rps(&robot, -1.25).unwrap();
    let window = Polygon::rectangle([-3.0, 3.0], [-3.0, 3.0]);
    c.bench_function("point_to_point/3dof_attainable_polygon_1khz", |b| {
        b.iter(|| {
            black_box(
                attainable_region(&robot, &from, &accel, -1.2, w, &window, 1000.0)
                    .unwrap()
                    .area(),
            )
        })
    });
}

criterion_group!(benches, nineteen_points, intermediate_search, exact_polygon);
criterion_main!(benches);
