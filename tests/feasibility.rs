//! Verification behaviour: thin dips between samples are found by the
//! refinement; limits and singular poses make a plan infeasible.

use cspr_core::Robot;
use cspr_core::feasibility::{VerifyOptions, verify};
use cspr_core::motion::{Motion, Pose, Seconds};
use cspr_core::trajectory::{Periodic, Segment, Trajectory};
use nalgebra::{UnitQuaternion, Vector3};

/// A point-mass trajectory at rest except for a sharp vertical "kick" of
/// acceleration lasting far less than one sample period, centred between
/// two samples: the tensions dip there and nowhere else.
struct Kick {
    center: Vector3<f64>,
    t0: f64,
    width: f64,
    depth: f64,
}

impl Trajectory for Kick {
    fn duration_s(&self) -> Seconds {
        0.1
    }
    fn motion(&self, t: Seconds) -> Motion {
        // z(t) = z_c − A·w²·exp(−((t−t0)/w)²/2)·… : use a Gaussian bump in
        // position whose acceleration is large only within ±3w of t0.
        let u = (t - self.t0) / self.width;
        let g = (-0.5 * u * u).exp();
        let a = self.depth;
        let mut m = Motion::rest(Pose::at(
            self.center + Vector3::new(0.0, 0.0, a * self.width * self.width * g),
        ));
        m.velocity_mps = Vector3::new(0.0, 0.0, -a * self.width * u * g);
        m.acceleration_mps2 = Vector3::new(0.0, 0.0, a * (u * u - 1.0) * g);
        m
    }
    fn segments(&self) -> Vec<Segment> {
        vec![Segment {
            kind: "kick".into(),
            start_s: 0.0,
            duration_s: 0.1,
        }]
    }
}

#[test]
fn thin_dip_between_samples_is_found() {
    let robot = Robot::laval_3dof();
    // At 1 kHz, a dip of width 0.15 ms centred at 50.5 ms: the downward
    // acceleration peak (−depth at u = 0) lowers every tension.
    let traj = Kick {
        center: Vector3::new(0.0, 0.0, -1.2),
        t0: 0.0505,
        width: 1.5e-4,
        depth: 8.0,
    };
    let v = verify(
        &robot,
        &traj,
        &VerifyOptions {
            sample_rate_hz: 1000.0,
            min_tension_n: 0.0,
        },
        |_| {},
    );
    // Tension at the dip: the platform accelerates down at 8 m/s², so the
    // cables carry m(g − 8)/… ; at rest they carry m g/…: the minimum must be
    // well below the rest value.
    let rest = cspr_core::dynamics::static_tensions(&robot, &Pose::at(traj.center))
        .unwrap()
        .1
        .tension_n[0];
    assert!(
        v.min_tension.value_n < 0.3 * rest,
        "min {} vs rest {rest}",
        v.min_tension.value_n
    );
    assert!(
        (v.min_tension.t_s - 0.0505).abs() < 1e-4,
        "at {}",
        v.min_tension.t_s
    );
}

#[test]
fn tension_limit_makes_plan_infeasible() {
    let mut robot = Robot::laval_3dof();
    let traj = Periodic {
        center_m: Vector3::new(0.0, 0.0, -1.2),
        cos_m: Vector3::new(0.8, 0.0, 0.0),
        sin_m: Vector3::new(0.0, 0.8, 0.0),
        omega_rps: (9.81f64 / 1.2).sqrt(),
        cycles: 1.0,
        orientation: UnitQuaternion::identity(),
    };
    let opts = VerifyOptions {
        sample_rate_hz: 500.0,
        min_tension_n: 0.0,
    };
    let ok = verify(&robot, &traj, &opts, |_| {});
    assert!(ok.feasible);
    robot.max_tension_n = 0.5 * ok.max_tension.value_n;
    assert!(!verify(&robot, &traj, &opts, |_| {}).feasible);
    robot.max_tension_n = f64::INFINITY;
    let strict = VerifyOptions {
        min_tension_n: ok.min_tension.value_n + 0.01,
        ..opts
    };
    assert!(!verify(&robot, &traj, &strict, |_| {}).feasible);
}

/// Off the natural frequency the tensions are no longer guaranteed: a
/// large horizontal circle driven too fast slackens a cable.
#[test]
fn too_fast_circle_is_infeasible_and_located() {
    let robot = Robot::laval_3dof();
    let traj = Periodic {
        center_m: Vector3::new(0.0, 0.0, -1.2),
        cos_m: Vector3::new(0.8, 0.0, 0.0),
        sin_m: Vector3::new(0.0, 0.8, 0.0),
        omega_rps: 4.5,
        cycles: 1.0,
        orientation: UnitQuaternion::identity(),
    };
    let v = verify(
        &robot,
        &traj,
        &VerifyOptions {
            sample_rate_hz: 1000.0,
            min_tension_n: 0.0,
        },
        |_| {},
    );
    assert!(!v.feasible);
    assert!(v.min_tension.value_n < 0.0);
    assert!((1..=3).contains(&v.min_tension.cable));
}
