//! What the viewable outputs cost on top of the verification, for the
//! 6-DOF ellipse example (7.3 s at 1 kHz, 7300 samples):
//! - `verify`: the bare verification;
//! - `render`: the output stage, the same verification streaming
//!   `trajectory.csv`, `trajectory.mcap` (cable channel per sample, scene at
//!   30 Hz) and the plots' series into memory, then the SVG plots;
//! - `plots`: the three SVGs alone from the recorded series.

use criterion::{Criterion, criterion_group, criterion_main};
use cspr_core::feasibility::{VerifyOptions, verify};
use cspr_core::trajectory::Trajectory;
use cspr_plan::output::{MemoryStore, render};
use cspr_plan::plots::{Series, plan_plots};
use cspr_plan::view::View;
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
    g.bench_function("render", |b| {
        b.iter(|| {
            let prepared = cspr_plan::prepare(&spec).unwrap();
            let mut store = MemoryStore::default();
            black_box(render(&spec, "bench", prepared, &mut store).unwrap());
            black_box(store.into_files())
        })
    });
    let mut series = Series::new(8000);
    let v = verify(&spec.robot, &*traj, &opts, |s| series.push(s));
    series.finish();
    let view = View::new(&spec.robot, &*traj, Vec::new());
    g.bench_function("plots", |b| {
        b.iter(|| {
            black_box(
                plan_plots(
                    &series,
                    &spec.robot,
                    &view,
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
