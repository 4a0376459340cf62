//! Stops of a `path` plan brake along the path (issue 9,
//! `cspr_rt::path_stop`): from several departures of a time-optimal path
//! that leaves the static workspace, the stop starts in the plan's state,
//! stays on the path, ends at rest at a statically feasible pose and
//! passes `verify_with_winches`; its tensions agree with the affine form
//! the braking profile was planned with, and a forward simulation under
//! them follows it.

use crate::support;
use cspr_core::dynamics::{inverse_dynamics, is_statically_feasible};
use cspr_core::sim::{BodyState, rk4_step};
use cspr_core::topp::affine_tensions;
use cspr_core::trajectory::{TimedPath, Trajectory};
use cspr_rt::path_stop::{braking_stop, runner_limits};
use cspr_rt::program::Program;
use cspr_rt::session::{self, Loaded};
use cspr_rt::supervisor::{StopOptions, is_at_rest, verify_with_winches};
use serde_json::json;
use std::sync::OnceLock;

/// A U-turn on laval-3dof whose apex is outside the static workspace
/// (there the platform is held up by its speed), with winch limits.
fn spec() -> serde_json::Value {
    let w = support::winch(3.0);
    json!({"robot": {"preset": "laval-3dof", "winches": [w, w, w]},
           "trajectory": {"type": "path", "points": [
               {"position": [0.1, 0.3, -1.2]}, {"position": [-0.48, 0.0, -1.15]},
               {"position": [0.1, -0.3, -1.2]}, {"position": [0.3, 0.0, -1.2]}],
               "grid_points": 400},
           "sample_rate_hz": 500})
}

fn planned() -> &'static (Loaded, Program) {
    static P: OnceLock<(Loaded, Program)> = OnceLock::new();
    P.get_or_init(|| {
        let l = support::loaded(&spec()).unwrap();
        let p = session::prepare(&l, &StopOptions::default()).unwrap();
        (l, p)
    })
}

fn plan_path(l: &Loaded) -> TimedPath {
    match &l.doc.trajectory {
        cspr_plan::document::TrajectoryDoc::Path(p) => p.to_timed_path().unwrap(),
        _ => unreachable!("a path plan"),
    }
}

fn close(a: &nalgebra::Vector3<f64>, b: &nalgebra::Vector3<f64>, tol: f64) -> bool {
    (a - b).norm() <= tol * (1.0 + b.norm())
}

/// Every stop departing on the plan brakes along it: it starts in the
/// main trajectory's state (position, velocity and acceleration), its
/// path coordinate only grows, and it ends at rest at a statically
/// feasible pose on the path, verified with the winch limits.
#[test]
fn braking_stops_start_in_the_plans_state_and_end_at_rest_on_the_path() {
    let (l, p) = planned();
    let path = plan_path(l);
    let on_plan: Vec<_> = p
        .stops
        .iter()
        .filter(|s| s.depart_s > p.plan_start_s && s.depart_s < p.plan_end_s)
        .collect();
    assert!(on_plan.len() >= 5, "{} stops on the plan", on_plan.len());
    let opts = session::prepare_options(l, &StopOptions::default());
    let mut outside = 0;
    for stop in &on_plan {
        let tr = &*stop.trajectory;
        let braking = tr.timed_path_at(0.0).map(|(b, _)| b);
        let braking = braking.unwrap_or_else(|| {
            panic!(
                "the stop at {:.3} s does not brake along the path",
                stop.depart_s
            )
        });
        let (a, b) = (tr.motion(0.0), p.main.motion(stop.depart_s));
        assert!(close(&a.pose.position_m, &b.pose.position_m, 1e-9));
        assert!(close(&a.velocity_mps, &b.velocity_mps, 1e-9));
        assert!(
            close(&a.acceleration_mps2, &b.acceleration_mps2, 1e-6),
            "at {:.3} s: {} vs {}",
            stop.depart_s,
            a.acceleration_mps2,
            b.acceleration_mps2
        );
        // On the path, moving forward, at rest at the end.
        let grid = braking.grid_m();
        assert!(grid.windows(2).all(|w| w[1] > w[0]));
        let end = tr.motion(stop.duration_s);
        assert!(is_at_rest(&cspr_core::motion::Motion {
            acceleration_mps2: nalgebra::Vector3::zeros(),
            angular_acceleration_rps2: nalgebra::Vector3::zeros(),
            ..end
        }));
        let s_end = grid[grid.len() - 1];
        let on_path = path.path().point(s_end).pose.position_m;
        assert!(close(&end.pose.position_m, &on_path, 1e-12));
        assert!(close(&stop.rest.position_m, &on_path, 1e-12));
        assert!(is_statically_feasible(
            &l.robot,
            &stop.rest,
            opts.verify.min_tension_n
        ));
        verify_with_winches(&l.robot, &l.winches, tr, &opts.verify, "stop").unwrap();
        if !is_statically_feasible(&l.robot, &b.pose, opts.verify.min_tension_n) {
            outside += 1;
        }
    }
    assert!(
        outside >= 1,
        "some stops depart outside the static workspace"
    );
}

/// The tensions along a braking stop, from the inverse dynamics of its
/// motion, equal the affine form `A u + B x + C` of the TOPP constraints
/// at its grid points (with `u` the step's `s̈`); and the platform,
/// forward-simulated (RK4) under the inverse-dynamics tensions, follows
/// the stop to rest.
#[test]
fn braking_tensions_match_the_affine_form_and_drive_the_platform_to_rest() {
    let (l, _) = planned();
    let plan = plan_path(l);
    let opts = session::prepare_options(l, &StopOptions::default());
    let limits = runner_limits(&l.robot, &l.winches, opts.verify.min_tension_n);
    for frac in [0.3, 0.5, 0.7] {
        let depart = frac * plan.duration_s();
        let stop =
            braking_stop(&l.robot, &l.winches, &plan, depart, depart, &opts, "stop").unwrap();
        let tr = stop.trajectory.clone();
        let braking = tr.timed_path_at(0.0).unwrap().0;
        let (grid, xs) = (braking.grid_m(), braking.speed_squared());
        for i in 0..grid.len() - 1 {
            // Just after grid point i, on step i.
            let u = (xs[i + 1] - xs[i]) / (2.0 * (grid[i + 1] - grid[i]));
            let pt = plan.path().point(grid[i]);
            let f = affine_tensions(&l.robot, &pt, &limits, grid[i]).unwrap();
            let m = plan.path().motion(grid[i], xs[i].sqrt(), u);
            let (_, t) = inverse_dynamics(&l.robot, &m).unwrap();
            for j in 0..3 {
                let affine = f[j][0] * u + f[j][1] * xs[i] + f[j][2];
                assert!(
                    (affine - t.tension_n[j]).abs() < 1e-9 * (1.0 + affine.abs()),
                    "step {i} cable {}: {affine} vs {}",
                    j + 1,
                    t.tension_n[j]
                );
            }
        }
        let tension_at = |t: f64| {
            inverse_dynamics(&l.robot, &tr.motion(t))
                .unwrap()
                .1
                .tension_n
        };
        let mut s = BodyState::from_motion(&tr.motion(0.0));
        let h = 1e-4;
        let steps = (stop.duration_s / h).ceil() as usize;
        let mut worst = 0.0f64;
        for i in 0..steps {
            let t = i as f64 * h;
            s = rk4_step(&l.robot, &s, t, h, &tension_at);
            let want = tr.motion(t + h).pose.position_m;
            worst = worst.max((s.position_m - want).norm());
        }
        assert!(
            worst < 1e-3,
            "departing at {depart:.3} s: the simulated platform is {worst:.2e} m off the stop"
        );
        assert!(s.velocity_mps.norm() < 1e-2, "{}", s.velocity_mps.norm());
    }
}
