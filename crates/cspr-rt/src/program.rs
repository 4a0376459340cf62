//! What the runner executes: the robot, its winches, the main trajectory
//! (which starts and ends at rest) and the precomputed stop trajectories,
//! one per departure time, each verified before the run starts.

use cspr_core::Pose;
use cspr_core::robot::Robot;
use cspr_core::trajectory::Trajectory;
use cspr_core::winch::WinchModel;
use std::sync::Arc;

/// A verified stop: leave the main trajectory at `depart_s` and come to
/// rest after `duration_s`. `trajectory` runs on its local time `[0, duration_s]`.
#[derive(Clone)]
pub struct Stop {
    pub depart_s: f64,
    pub duration_s: f64,
    /// Where it comes to rest.
    pub rest: Pose,
    pub trajectory: Arc<dyn Trajectory>,
}

impl std::fmt::Debug for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Stop")
            .field("depart_s", &self.depart_s)
            .field("duration_s", &self.duration_s)
            .finish_non_exhaustive()
    }
}

/// A verified program for the runner.
#[derive(Clone)]
pub struct Program {
    pub robot: Robot,
    /// One winch per cable.
    pub winches: Vec<WinchModel>,
    /// From rest to rest.
    pub main: Arc<dyn Trajectory>,
    /// Sorted by `depart_s`.
    pub stops: Vec<Stop>,
    /// Where the main trajectory starts and ends at rest (stops come to
    /// rest there or at another equilibrium of the plan, see [`Stop::rest`]).
    pub rest: Pose,
}

impl std::fmt::Debug for Program {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Program")
            .field("duration_s", &self.main.duration_s())
            .field("stops", &self.stops.len())
            .field("rest", &self.rest)
            .finish_non_exhaustive()
    }
}

impl Program {
    /// The first stop departing at or after `t_s` (`None`: past the last
    /// departure, where the main trajectory itself is the way to rest).
    #[inline]
    pub fn stop_after(&self, t_s: f64) -> Option<usize> {
        let i = self.stops.partition_point(|s| s.depart_s < t_s);
        (i < self.stops.len()).then_some(i)
    }

    pub fn n_cables(&self) -> usize {
        self.robot.cables.len()
    }

    /// Winch positions at the start of the main trajectory.
    pub fn start_counts(&self) -> [i32; cspr_core::robot::MAX_CABLES] {
        let kin = cspr_core::kinematics::cable_kinematics(&self.robot, &self.main.motion(0.0));
        let mut c = [0; cspr_core::robot::MAX_CABLES];
        for (j, w) in self.winches.iter().enumerate() {
            c[j] = w.counts(kin.length_m[j]).unwrap_or(0);
        }
        c
    }
}
