//! Instruction counts per sample for callgrind A/B comparisons (the
//! criterion benches in `benches/hot_paths.rs` are the timed ones; this
//! builds with cspr-core alone, so it recompiles in seconds):
//!
//! ```text
//! cargo build --release -p cspr-core --example sample_cost
//! valgrind --tool=callgrind target/release/examples/sample_cost verify 3dof 3
//! valgrind --tool=callgrind target/release/examples/sample_cost verify 3dof 6
//! ```
//!
//! The difference of the two runs' instruction counts over the difference of
//! their sample counts (printed) is the cost of one sample, without setup.
//! (The square robots' block kernel, `cspr_core::square_block`, runs its
//! AVX2 compilation where the CPU has it; under valgrind its results are
//! not always the native bits, so `verify`/`dynamics` counts of those
//! robots include extra bisection there; `grid` has no such feedback.)
//! Modes: `grid` (the grid64 bench's loop: `motions_on_grid` then
//! `inverse_dynamics_block` for the square robots, `inverse_dynamics_warm`
//! for the others, one stream), `verify` ([`verify`]), `dynamics`
//! ([`verify_dynamics`]), `screen` ([`screen`]). Cases: the hot-path
//! bench's `3dof`, `6dof`, `4cable`, `8cable`.

use cspr_core::dynamics::inverse_dynamics_warm;
use cspr_core::feasibility::{VerifyOptions, screen, verify, verify_dynamics};
use cspr_core::kinematics::CableKinematics;
use cspr_core::robot::{Cable, PlatformKind};
use cspr_core::square_block::{self, SampleBlock, inverse_dynamics_block};
use cspr_core::tension_distribution::ActiveSet;
use cspr_core::trajectory::{Periodic, Trajectory, periodic};
use cspr_core::{Robot, quat};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use std::hint::black_box;

/// The hot-path bench's robots and trajectories (`benches/hot_paths.rs`,
/// `tests/support`'s `skycam` and `rigid8`).
fn case(name: &str, cycles: f64) -> (Robot, Periodic) {
    let (c6, s6) = periodic::ellipse(1.0, 0.6, std::f64::consts::FRAC_PI_6, 0.4);
    let ellipse_6dof = Periodic {
        center_m: Vector3::new(0.0, 0.0, -1.5),
        cos_m: c6,
        sin_m: s6,
        omega_rps: 2.5573,
        cycles,
        orientation: quat::from_tilt_torsion(0.3, 0.2, 0.0),
    };
    let robot = |kind, mass, inertia, cables: Vec<Cable>| {
        Robot::new(
            kind,
            mass,
            inertia,
            cables,
            Robot::default_gravity(kind),
            f64::INFINITY,
        )
        .unwrap()
    };
    match name {
        "3dof" => (
            Robot::laval_3dof(),
            Periodic {
                center_m: Vector3::new(0.0, 0.0, -1.2),
                cos_m: Vector3::new(0.9, 0.0, 0.0),
                sin_m: Vector3::new(0.0, 0.4, 0.6),
                omega_rps: (9.81f64 / 1.2).sqrt(),
                cycles,
                orientation: UnitQuaternion::identity(),
            },
        ),
        "6dof" => (Robot::laval_6dof(0.035), ellipse_6dof),
        "4cable" => {
            let corners = [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]];
            let heights = [0.0, 0.2, 0.0, -0.1];
            let cables = (0..4)
                .map(|j| {
                    let b = Vector3::new(corners[j][0], corners[j][1], heights[j]);
                    Cable::new(b, Vector3::zeros())
                })
                .collect();
            let (c, s) = periodic::circle(&Vector3::z(), 1.3);
            let traj = Periodic {
                center_m: Vector3::new(0.0, 0.0, -1.5),
                cos_m: c,
                sin_m: s,
                omega_rps: 2.5359,
                cycles,
                orientation: UnitQuaternion::identity(),
            };
            (
                robot(PlatformKind::PointMass, 1.0, Matrix3::zeros(), cables),
                traj,
            )
        }
        "8cable" => {
            let cables = (0..8usize)
                .map(|j| {
                    let b = std::f64::consts::FRAC_PI_4 * j as f64 + std::f64::consts::PI / 8.0;
                    let corner =
                        [[0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1], [0.1, -0.1]][j.div_ceil(2) % 4];
                    let a = Vector3::new(corner[0], corner[1], 0.05 * (j % 2) as f64);
                    Cable::new(Vector3::new(b.cos(), b.sin(), 0.0), a)
                })
                .collect();
            let inertia = Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.015));
            (
                robot(PlatformKind::Rigid, 2.0, inertia, cables),
                ellipse_6dof,
            )
        }
        _ => panic!("case: 3dof, 6dof, 4cable or 8cable"),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let [_, mode, name, cycles] = &args[..] else {
        panic!("usage: sample_cost grid|verify|dynamics|screen CASE CYCLES");
    };
    let (robot, traj) = case(name, cycles.parse().unwrap());
    let opts = VerifyOptions {
        sample_rate_hz: 1000.0,
        min_tension_n: 0.0,
    };
    let samples = (traj.duration_s() * 1000.0).ceil() as usize + 1;
    match mode.as_str() {
        "grid" => {
            let mut motions = [traj.motion(0.0); 64];
            let mut kin = CableKinematics::ZERO;
            let mut guess = ActiveSet::default();
            let mut block = SampleBlock::new();
            let mut sum = 0.0;
            for first in (0..samples / 64).map(|b| b * 64) {
                traj.motions_on_grid(1e-3, black_box(first), &mut motions);
                if square_block::applies(&robot) {
                    inverse_dynamics_block(&robot, &motions, &mut block);
                    for i in 0..motions.len() {
                        if block.solved(i) {
                            sum += block.tension_n(i, 0);
                        }
                    }
                    continue;
                }
                for m in &motions {
                    if let Ok(f) = inverse_dynamics_warm(&robot, m, &mut kin, &mut guess) {
                        sum += f.tension_n[0];
                    }
                }
            }
            println!("{} samples, sum {sum}", samples / 64 * 64);
        }
        "verify" => {
            let v = verify(&robot, &traj, &opts, |_| {});
            println!("{samples} samples, min {:?}", v.min_tension);
        }
        "dynamics" => {
            let v = verify_dynamics(&robot, &traj, &opts, |_| {});
            println!("{samples} samples, min {:?}", v.min_tension);
        }
        "screen" => {
            let s = screen(&robot, &traj, &opts);
            println!("{samples} samples, min {}", s.min_tension_n);
        }
        _ => panic!("mode: grid, verify, dynamics or screen"),
    }
}
