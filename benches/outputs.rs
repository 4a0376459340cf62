//! What the viewable outputs cost on top of the verification, for the
//! 6-DOF ellipse example (7.3 s at 1 kHz, 7300 samples):
//! - `verify`: the bare verification;
//! - `verify_and_record`: the same plus `trajectory.csv`, `trajectory.mcap`
//!   (cable channel per sample, scene at 30 Hz) and the SVG plots;
//! - `plots`: the three SVGs alone from the recorded series.

use criterion::{Criterion, criterion_group, criterion_main};
use cspr_core::feasibility::{VerifyOptions, verify};
use cspr_core::trajectory::Trajectory;
use cspr_plan::plots::{Series, plan_plots};
use cspr_plan::resolve::verify_and_record;
use std::hint::black_box;

fn outputs(c: &mut Criterion) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/6dof-constant-orientation-ellipse.json"
    );
    let text = std::fs::read_to_string(path).unwrap();
    let spec = cspr_plan::validate(&cspr_plan::parse_json(&text).unwrap()).unwrap();
    let planned = cspr_plan::plan(&spec, path).unwrap();
    let traj: Box<dyn Trajectory> = planned.plan.trajectory.build();
    let opts = VerifyOptions {
        sample_rate_hz: spec.sample_rate_hz,
        min_tension_n: spec.min_tension_n,
    };
    let mut g = c.benchmark_group("outputs");
    g.sample_size(10);
    g.bench_function("verify", |b| {
        b.iter(|| black_box(verify(&spec.robot, &*traj, &opts, |_| {})))
    });
    g.bench_function("verify_and_record", |b| {
        b.iter(|| black_box(verify_and_record(&spec, &*traj, Vec::new(), "bench").unwrap()))
    });
    let mut series = Series::new(8000);
    let v = verify(&spec.robot, &*traj, &opts, |s| series.push(s));
    g.bench_function("plots", |b| {
        b.iter(|| {
            black_box(
                plan_plots(
                    &series,
                    &spec.robot,
                    &planned.view,
                    &v,
                    spec.winches.as_deref(),
                    "bench",
                )
                .unwrap(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, outputs);
criterion_main!(benches);
