//! Hot paths of planning: one sample (evaluate + inverse kinematics +
//! inverse dynamics; returned by value, and written in place as
//! verification does) for the 3-DOF and 6-DOF prototypes and for redundant
//! robots (4-cable point mass, 8-cable rigid platform: the continuous
//! tension distribution), and whole trajectory verification at 1 kHz,
//! including the shipped `examples/8cable-rigid-ellipse.json` (its tension
//! plateaus once made the extremum scan refine every interval), in one
//! pass and split across the cores.
//!
//! Measured 2026-12-22 (2-core VM shared by four engineers, so wall-clock
//! numbers are noisy; callgrind instructions per sample from
//! `crates/cspr-core/examples/sample_cost.rs` are the A/B):
//!
//! | per sample            | 3-DOF | 6-DOF | 4-cable | 8-cable |
//! |-----------------------|-------|-------|---------|---------|
//! | grid64, instructions  | 549 → 548 | 1971 → 1972 | 2901 → 2909 | 19533 → 19547 |
//! | verify, instructions  | 3343 → 2887 | 8549 → 7343 | 15640 → 15500 | 152320 → 152178 |
//! | grid64, criterion     | 121 → 112 ns | 417 → 385 ns | 644 → 696 ns | 4.8 → 4.5 µs |
//!
//! (criterion before at load 12.7, after at load 7.3; verify after:
//! 3-DOF 679 ns/sample, 6-DOF 1.48 µs one pass, 1.10 µs split across the
//! cores with the other engineers' load on them.) The verify gain: the
//! square robots' tension rates from the derivative of the balance instead
//! of a second inverse dynamics at t + 1 µs, and the rate partners and
//! interval midpoints from the grid recurrence instead of a `sin_cos` each.
//!
//! Then (same day, second session) the square robots' block kernel
//! (`cspr_core::square_block`: a block of 64 samples across SIMD lanes,
//! AVX2 by runtime dispatch, bit for bit the scalar path), used by the
//! grid64 bench and by verification for the interval midpoints:
//!
//! | per sample              | 3-DOF | 6-DOF |
//! |-------------------------|-------|-------|
//! | grid64, instructions    | 548 → 223 | 1972 → 1107 |
//! | grid64, criterion       | 125 → 79 ns | 464 → 344 ns |
//! | verify 1 kHz, criterion | 608 → 579 ns | 1.58 → 1.47 µs |
//!
//! (criterion: the binaries before and after run alternately, twice for
//! grid64, at load 6.4–7.2 on the 2 cores; the lead's quiet-machine
//! grid64 before was 55.8 and 226 ns. Verify instruction counts are not
//! an A/B for the square robots any more: under valgrind the AVX2 kernel's
//! results differ from the native ones, which changes the extremum scan's
//! bisection there; natively they are the scalar path's bits, and
//! verification's output is unchanged.)
//!
//! And the redundant robots' distribution (same session): the kernels'
//! row count a const generic, the previous sample's active set as a
//! certified warm start (`tension_distribution::ActiveSet`, used by the
//! grid64 bench's stream and by verification's samples, rate partners,
//! midpoints and refinements), the certified max-margin walk bounded:
//!
//! | per sample            | 4-cable | 8-cable |
//! |-----------------------|---------|---------|
//! | grid64, instructions  | 2909 → 2594 | 19549 → 7787 |
//! | verify, instructions  | 15500 → 12069 | 146299 → 59102 |
//! | grid64, criterion     | 325 → 314 ns | 2.14 µs → 795 ns |
//! | grid64, instructions, then issue 13 (pivot ratio, margin LU unrolled) | 2594 → 2054 | 7786 → 5053 |
//! | grid64, issue 13 round 2 (warm pivot orders, load ≈ 1.4): instructions; native `sample_cost`; criterion | 2061 → 2000; 303 → 251 ns; — | 5066 → 4618; 714 → 526 ns; 713 → 501 ns |
//!
//! (criterion before: the lead's quiet machine; after at load 7.6 on the
//! 2 cores. The 8-cable case is outside its wrench-feasible set at every
//! sample, so every sample is a max-margin LP: warm, one certified vertex
//! instead of the sorted guess's walk. `cspr plan
//! examples/8cable-rigid-ellipse.json`: 12.59 G → 7.15 G instructions,
//! 88 % of it the plots' static-workspace slices.)
//!
//! All of the above on the quiet machine (load 0.5–1.3, nothing else
//! running; one criterion run each, grid64, per sample = time / 64),
//! main at the start of the session (06:50) and at its end (08:45), and
//! the targets of issue 13:
//!
//! | per sample | 3-DOF | 6-DOF | 4-cable | 8-cable |
//! |------------|-------|-------|---------|---------|
//! | start      | 55.8 ns | 226 ns | 325 ns | 2.14 µs |
//! | end        | 38.8 ns | 147 ns | 296 ns | 773 ns |
//! | target     | 30 ns | 80 ns | — | 600 ns |
//!
//! Third session (2026-12-22, 09:53–12:10; the quiet-machine start on a
//! fresh VM, then a helper's builds at load 1–5, then quiet again). The
//! square robots' kernel: the elimination only over the columns it reads,
//! a column at a time in registers (LLVM had made every row swap a
//! `vmaskmovpd` store), whole-vector inputs for the periodic family, the
//! chunk's matrix not zeroed per chunk; verification's samples through
//! the kernel with their rates (`inverse_dynamics_rates_block`). The
//! redundant robots: the pivot ratio and the margin vertex's LU unrolled
//! and warm-started from the previous sample's pivot order (the same bits).
//! Callgrind grid instructions per 14,720-sample run: 6-DOF 16.70 M →
//! 8.42 M, 3-DOF 3.33 M → 2.6 M (8-cable per sample: 7786 → 4618).
//! The one-hour 6-DOF plan (`tests/memory.rs`, release): 3,600,004
//! samples in 56.5 s, peak memory 59.0 MB.
//! Criterion, per sample, start of session (quiet, 09:56) and end (11:53–
//! 11:59, `main` and the start's commit 71221b2 run alternately: four
//! runs of main (one more of the square robots at 11:49), two of 71221b2;
//! the VM's noise spreads single runs by up to 50 %, so every run is
//! given; the slow ones came in one minute, all cases at once):
//!
//! | per sample | 3-DOF | 6-DOF | 4-cable | 8-cable |
//! |------------|-------|-------|---------|---------|
//! | start (71221b2) | 40.8 ns | 153 ns | 293 ns | 767 ns |
//! | 71221b2, end runs | 38.1–44.2 ns | 171–203 ns | 308–327 ns | 791–820 ns |
//! | main, end runs | 21.3–22.9 ns | 64, 69, 70, 93, 103 ns | 220–252 ns | 525, 537, 551, 779 ns |
//! | target     | 30 ns | 80 ns | — | 600 ns |
//!
//! verify/1kHz (one pass, per run of the trajectory; 71221b2 → main,
//! alternately): 3-DOF 2.20 → 1.43 ms, 4-cable 15.3 → 8.7 ms, the shipped
//! 8-cable example 35.3 → 31.2 ms.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use cspr_core::dynamics::{inverse_dynamics, inverse_dynamics_into, inverse_dynamics_warm};
use cspr_core::feasibility::{VerifyOptions, verify, verify_parallel};
use cspr_core::kinematics::CableKinematics;
use cspr_core::square_block::{self, SampleBlock, inverse_dynamics_block};
use cspr_core::tension_distribution::ActiveSet;
use cspr_core::trajectory::{Periodic, Trajectory, periodic};
use cspr_core::{Robot, quat};
use cspr_suite::{rigid8, skycam};
use nalgebra::{UnitQuaternion, Vector3};
use std::hint::black_box;

fn ellipse_3dof() -> Periodic {
    Periodic {
        center_m: Vector3::new(0.0, 0.0, -1.2),
        cos_m: Vector3::new(0.9, 0.0, 0.0),
        sin_m: Vector3::new(0.0, 0.4, 0.6),
        omega_rps: (9.81f64 / 1.2).sqrt(),
        cycles: 3.0,
        orientation: UnitQuaternion::identity(),
    }
}

fn ellipse_6dof() -> Periodic {
    let (c, s) = periodic::ellipse(1.0, 0.6, std::f64::consts::FRAC_PI_6, 0.4);
    Periodic {
        center_m: Vector3::new(0.0, 0.0, -1.5),
        cos_m: c,
        sin_m: s,
        omega_rps: 2.5573,
        cycles: 3.0,
        orientation: quat::from_tilt_torsion(0.3, 0.2, 0.0),
    }
}

fn circle_4cable() -> Periodic {
    let (c, s) = periodic::circle(&Vector3::z(), 1.3);
    Periodic {
        center_m: Vector3::new(0.0, 0.0, -1.5),
        cos_m: c,
        sin_m: s,
        omega_rps: 2.5359,
        cycles: 3.0,
        orientation: UnitQuaternion::identity(),
    }
}

fn cases() -> [(&'static str, Robot, Periodic); 4] {
    [
        ("3dof", Robot::laval_3dof(), ellipse_3dof()),
        ("6dof", Robot::laval_6dof(0.035), ellipse_6dof()),
        ("4cable", skycam([0.0, 0.2, 0.0, -0.1]), circle_4cable()),
        ("8cable", rigid8(), ellipse_6dof()),
    ]
}

fn per_sample(c: &mut Criterion) {
    let mut g = c.benchmark_group("sample");
    for (name, robot, traj) in cases() {
        let mut t = 0.0;
        g.bench_function(format!("evaluate+ik+id/{name}"), |b| {
            b.iter(|| {
                t += 1e-3;
                if t > traj.duration_s() {
                    t = 0.0;
                }
                black_box(
                    inverse_dynamics(&robot, &traj.motion(black_box(t))).map(|r| r.1.tension_n[0]),
                )
            })
        });
        // The same work with the kinematics written into one value per
        // stream, as verification and the runner keep them.
        let mut kin = CableKinematics::ZERO;
        let mut t = 0.0;
        g.throughput(Throughput::Elements(1));
        g.bench_function(format!("evaluate+ik+id/in-place/{name}"), |b| {
            b.iter(|| {
                t += 1e-3;
                if t > traj.duration_s() {
                    t = 0.0;
                }
                black_box(
                    inverse_dynamics_into(&robot, &traj.motion(black_box(t)), &mut kin)
                        .map(|r| r.tension_n[0]),
                )
            })
        });
        // Verification's way: the 1 kHz grid's motions a block at a time
        // (`Trajectory::motions_on_grid`, a recurrence for the periodic
        // family), then the inverse kinematics and dynamics of the block
        // across SIMD lanes for the square robots (`square_block`), of each
        // motion in place for the others, a redundant robot's distribution
        // warm-started from the previous sample's active set (one stream).
        // Per sample: the time over GRID.
        const GRID: usize = square_block::BLOCK;
        let mut guess = ActiveSet::default();
        let mut motions = [traj.motion(0.0); GRID];
        let mut block = SampleBlock::new();
        let steps = (traj.duration_s() / 1e-3) as usize;
        let mut first = 0;
        g.throughput(Throughput::Elements(GRID as u64));
        g.bench_function(format!("evaluate+ik+id/grid{GRID}/{name}"), |b| {
            b.iter(|| {
                if first + GRID > steps {
                    first = 0;
                }
                traj.motions_on_grid(1e-3, black_box(first), &mut motions);
                first += GRID;
                let mut sum = 0.0;
                if square_block::applies(&robot) {
                    inverse_dynamics_block(&robot, &motions, &mut block);
                    for i in 0..GRID {
                        if block.solved(i) {
                            sum += block.tension_n(i, 0);
                        }
                    }
                } else {
                    for m in &motions {
                        if let Ok(f) = inverse_dynamics_warm(&robot, m, &mut kin, &mut guess) {
                            sum += f.tension_n[0];
                        }
                    }
                }
                black_box(sum)
            })
        });
        g.throughput(Throughput::Elements(1));
    }
    g.finish();
}

/// The shipped 8-cable example as `cspr plan` verifies it: its robot, its
/// planned trajectory and its options.
fn example_8cable() -> (Robot, Box<dyn Trajectory>, VerifyOptions) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/8cable-rigid-ellipse.json"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let spec = cspr_plan::spec::validate(&v).unwrap();
    let planned = cspr_plan::plan(&spec, "8cable-rigid-ellipse.json").unwrap();
    let opts = VerifyOptions {
        sample_rate_hz: spec.sample_rate_hz,
        min_tension_n: spec.min_tension_n,
    };
    (spec.robot, planned.plan.trajectory.build(), opts)
}

/// Whole verification at 1 kHz (throughput: per grid sample, so the
/// time shown per element is what verification spends per sample, rates,
/// midpoint scan and refinement included), in one pass and split across
/// the cores (`verify_parallel`, same answers).
fn whole_trajectory(c: &mut Criterion) {
    let mut g = c.benchmark_group("verify");
    g.sample_size(20);
    let opts = VerifyOptions {
        sample_rate_hz: 1000.0,
        min_tension_n: 0.0,
    };
    let samples = |traj: &dyn Trajectory| (traj.duration_s() * 1000.0).ceil() as u64 + 1;
    for (name, robot, traj) in cases() {
        g.throughput(Throughput::Elements(samples(&traj)));
        g.bench_function(format!("1kHz/{name}"), |b| {
            b.iter(|| black_box(verify(&robot, &traj, &opts, |_| {}).feasible))
        });
        g.bench_function(format!("1kHz-parallel/{name}"), |b| {
            b.iter(|| {
                let (v, _) = verify_parallel(&robot, &traj, &opts, true, || (), |_, _| {});
                black_box(v.feasible)
            })
        });
    }
    let (robot, traj, opts) = example_8cable();
    g.throughput(Throughput::Elements(
        (traj.duration_s() * opts.sample_rate_hz).ceil() as u64 + 1,
    ));
    g.bench_function("1kHz/8cable-example", |b| {
        b.iter(|| black_box(verify(&robot, traj.as_ref(), &opts, |_| {}).feasible))
    });
    g.bench_function("1kHz-parallel/8cable-example", |b| {
        b.iter(|| {
            let (v, _) = verify_parallel(&robot, traj.as_ref(), &opts, true, || (), |_, _| {});
            black_box(v.feasible)
        })
    });
    g.finish();
}

criterion_group!(benches, per_sample, whole_trajectory);
criterion_main!(benches);
