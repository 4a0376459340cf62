//! Special functions of the pendulum (Jacobi sn/cn/dn, K; Ch. 3) and
//! transitions (Ch. 7): one δ/T optimisation over 360 departure phases for
//! the 3-DOF example (ellipse → ellipse; target < 0.5 s on the build
//! machine), a stop-to-rest search, and the whole shipped sequence planned
//! and verified.

use criterion::{Criterion, criterion_group, criterion_main};
use cspr_core::blend::Blend;
use cspr_core::equivalent_spring::at_equilibrium;
use cspr_core::feasibility::VerifyOptions;
use cspr_core::trajectory::{Periodic, periodic};
use cspr_core::transition_search::{SearchOptions, optimise, stop_to_rest};
use cspr_core::{Pose, Robot};
use nalgebra::{UnitQuaternion, Vector3};
use std::hint::black_box;
use std::sync::Arc;

fn ellipse(
    robot: &Robot,
    center: Vector3<f64>,
    major: f64,
    minor: f64,
    angle: f64,
    vz: f64,
) -> Periodic {
    let (c, s) = periodic::ellipse(major, minor, angle, vz);
    Periodic {
        center_m: center,
        cos_m: c,
        sin_m: s,
        omega_rps: at_equilibrium(robot, &Pose::at(center))
            .unwrap()
            .omega_n_rps,
        cycles: 1.0,
        orientation: UnitQuaternion::identity(),
    }
}

fn elliptic(c: &mut Criterion) {
    use cspr_core::elliptic::{complete_k, jacobi};
    let mut g = c.benchmark_group("elliptic");
    g.bench_function("jacobi_sn_cn_dn", |b| {
        b.iter(|| jacobi(black_box(1.5), black_box(0.3116)))
    });
    g.bench_function("complete_k", |b| b.iter(|| complete_k(black_box(0.3116))));
    g.finish();
}

fn transitions(c: &mut Criterion) {
    let robot = Robot::laval_3dof();
    // Items 1 and 2 of examples/3dof-sequence.json.
    let a = ellipse(&robot, Vector3::new(0.0, 0.0, -1.2), 0.9, 0.5, 0.0, 0.0);
    let b = ellipse(&robot, Vector3::new(0.05, 0.0, -1.0), 0.8, 0.3, 1.0, 0.3);
    let verify = VerifyOptions {
        sample_rate_hz: 1000.0,
        min_tension_n: 0.05,
    };
    let opts = SearchOptions::for_period(verify, a.period_s().max(b.period_s()));
    let mut g = c.benchmark_group("transition");
    g.sample_size(10);
    g.bench_function("optimise_360_phases_3dof", |bench| {
        bench.iter(|| {
            optimise(
                &robot,
                Arc::new(a),
                Some(a.period_s()),
                0.0,
                Arc::new(b),
                Some(b.period_s()),
                Blend::Quintic,
                black_box(&opts),
            )
            .unwrap()
        })
    });
    g.bench_function("stop_to_rest_3dof", |bench| {
        bench.iter(|| {
            stop_to_rest(
                &robot,
                Arc::new(a),
                black_box(0.3),
                Pose::at(a.center_m),
                Blend::Septic,
                &opts,
            )
            .unwrap()
        })
    });
    g.finish();

    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/3dof-sequence.json"),
    )
    .unwrap();
    let spec = cspr_plan::validate(&cspr_plan::parse_json(&text).unwrap()).unwrap();
    let mut g = c.benchmark_group("sequence");
    g.sample_size(10);
    g.bench_function("plan_shipped_3dof_sequence", |bench| {
        bench.iter(|| {
            let p = cspr_plan::plan(black_box(&spec), "3dof-sequence.json").unwrap();
            assert!(p.feasible);
        })
    });
    g.finish();
}

criterion_group!(benches, elliptic, transitions);
criterion_main!(benches);
