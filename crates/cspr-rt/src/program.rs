//! What the runner executes: the robot, its winches, the main trajectory
//! (which starts and ends at rest) and the precomputed stop trajectories,
//! one per departure time, each verified before the run starts. A stop
//! requested at `t` leaves at the first departure at or after `t`; until
//! then the main trajectory plays on ([`Program::longest_stop_wait`]).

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
    /// From rest to rest: the lead-in, the plan, the lead-out (and a move
    /// to the start before them with `--move-to-start`).
    pub main: Arc<dyn Trajectory>,
    /// Sorted by `depart_s`.
    pub stops: Vec<Stop>,
    /// From here on the main trajectory itself comes to rest (its
    /// lead-out, or its end at rest): a stop requested later finishes it.
    pub stops_end_s: f64,
    /// Where the main trajectory starts and ends at rest (stops come to
    /// rest there or at another equilibrium of the plan, see [`Stop::rest`]).
    pub rest: Pose,
    /// Main-trajectory time at which the verified plan's time 0 plays
    /// (after the lead-in) [s]; the plan plays unchanged until
    /// [`Program::plan_end_s`], where the lead-out (if any) begins.
    pub plan_start_s: f64,
    pub plan_end_s: f64,
}

impl std::fmt::Debug for Program {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Program")
            .field("duration_s", &self.main.duration_s())
            .field("stops", &self.stops.len())
            .field("rest", &self.rest)
            .field("plan_start_s", &self.plan_start_s)
            .field("plan_end_s", &self.plan_end_s)
            .finish_non_exhaustive()
    }
}

/// The longest a stop request may wait for a stop to depart: a request
/// just after `after_s` waits `wait_s` (until the next departure, or
/// until [`Program::stops_end_s`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StopWait {
    pub wait_s: f64,
    pub after_s: f64,
}

impl Program {
    /// The longest gap between consecutive stop departures (from the start,
    /// to [`Program::stops_end_s`]).
    pub fn longest_stop_wait(&self) -> StopWait {
        let mut w = StopWait {
            wait_s: 0.0,
            after_s: 0.0,
        };
        let mut prev = 0.0;
        let departures = self.stops.iter().map(|s| s.depart_s);
        for next in departures.chain(std::iter::once(self.stops_end_s)) {
            if next - prev > w.wait_s {
                w = StopWait {
                    wait_s: next - prev,
                    after_s: prev,
                };
            }
            prev = next.max(prev);
        }
        w
    }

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
