//! Transition between a source and a goal trajectory (Eqs. 7.7–7.8):
//! `p(t) = p_i(t) + U(τ) (p_{i+1}(t − δ) − p_i(t))`, `τ = (t − δ)/T`.
//!
//! Here the transition is its own trajectory on `[0, T]` (local time
//! `t' = t − δ`): it plays the source from its local time `δ` (the
//! departure) and the goal from its local time `γ` (the thesis fixes
//! `γ = 0`, "no time offset for p_{i+1}"; a non-zero `γ` is the arrival
//! phase, the thesis' future work). At `t' = T` the motion equals the goal
//! at `γ + T` up to acceleration (and jerk with the septic blend).
//!
//! Source and goal must be evaluable at those local times: periodic and
//! rest trajectories are defined for every `t`.

use super::rest::Rest;
use super::{Segment, Trajectory};
use crate::blend::{Blend, blend_motion};
use crate::motion::{Motion, Pose, Seconds};
use std::sync::Arc;

/// A blend from `source` (departing at its local time `depart_s`) to `goal`
/// (joined at its local time `goal_start_s`) over `duration_s`.
#[derive(Clone)]
pub struct Transition {
    pub source: Arc<dyn Trajectory>,
    pub goal: Arc<dyn Trajectory>,
    /// `δ`: source local time at departure [s].
    pub depart_s: Seconds,
    /// `γ`: goal local time at departure [s] (0 in the thesis).
    pub goal_start_s: Seconds,
    /// `T` [s], positive.
    pub duration_s: Seconds,
    pub blend: Blend,
}

impl std::fmt::Debug for Transition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Transition")
            .field("depart_s", &self.depart_s)
            .field("goal_start_s", &self.goal_start_s)
            .field("duration_s", &self.duration_s)
            .field("blend", &self.blend)
            .finish_non_exhaustive()
    }
}

impl Transition {
    /// A transition from `source` at its local time `depart_s` to rest at
    /// `pose`, lasting `duration_s` — the shape of a safety stop. Find the
    /// shortest feasible `duration_s` with
    /// [`crate::transition_search::min_duration`].
    pub fn to_rest(
        source: Arc<dyn Trajectory>,
        depart_s: Seconds,
        pose: Pose,
        duration_s: Seconds,
        blend: Blend,
    ) -> Transition {
        Transition {
            source,
            goal: Arc::new(Rest {
                pose,
                duration_s: 0.0,
            }),
            depart_s,
            goal_start_s: 0.0,
            duration_s,
            blend,
        }
    }

    /// The lead-in from rest at `pose` into `goal`, arriving at the goal's
    /// local time `arrive_s` after `duration_s`: Eq. 7.8 with a rest
    /// source and the goal shifted to start at `γ = arrive_s − T`,
    /// `p(t) = p_rest + U(t/T) (p_goal(arrive_s − T + t) − p_rest)`, and
    /// likewise the orientation. At `t = T` (`U = 1`, `U̇ = Ü = 0`) the
    /// motion is the goal's at `arrive_s`: position, velocity,
    /// acceleration, orientation and angular rates (jerk too with the
    /// septic blend). For a natural periodic goal this ramps the
    /// amplitude of the motion from 0 to 1 with `U`. The goal must be
    /// defined before `arrive_s` (periodic motions are defined for all `t`).
    pub fn from_rest(
        pose: Pose,
        goal: Arc<dyn Trajectory>,
        arrive_s: Seconds,
        duration_s: Seconds,
        blend: Blend,
    ) -> Transition {
        Transition {
            source: Arc::new(Rest {
                pose,
                duration_s: 0.0,
            }),
            goal,
            depart_s: 0.0,
            goal_start_s: arrive_s - duration_s,
            duration_s,
            blend,
        }
    }

    /// Goal local time at arrival, `γ + T` [s].
    pub fn arrive_s(&self) -> Seconds {
        self.goal_start_s + self.duration_s
    }

    /// The same transition with another duration.
    pub fn with_duration(&self, duration_s: Seconds) -> Transition {
        Transition {
            duration_s,
            ..self.clone()
        }
    }
}

impl Trajectory for Transition {
    fn duration_s(&self) -> Seconds {
        self.duration_s
    }

    /// Clamped to `[0, T]`.
    fn motion(&self, t_s: Seconds) -> Motion {
        let t = t_s.clamp(0.0, self.duration_s);
        let a = self.source.motion(self.depart_s + t);
        let b = self.goal.motion(self.goal_start_s + t);
        blend_motion(
            &a,
            &b,
            &self.blend.eval(t / self.duration_s, self.duration_s),
        )
    }

    fn segments(&self) -> Vec<Segment> {
        Segment::whole("transition", self.duration_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::{Periodic, TiltPeriodic};
    use nalgebra::{UnitQuaternion, Vector3};

    /// A tilted natural motion (Ch. 4): translation and rotation both move.
    fn goal() -> Arc<dyn Trajectory> {
        Arc::new(TiltPeriodic {
            translation: Periodic {
                center_m: Vector3::new(0.0, 0.0, -1.2),
                cos_m: Vector3::new(0.3, 0.0, 0.0),
                sin_m: Vector3::new(0.0, 0.3, 0.2),
                omega_rps: 2.0,
                cycles: 2.0,
                orientation: UnitQuaternion::identity(),
            },
            tilt_rad: 0.4,
            circle_m: 0.01,
        })
    }

    #[test]
    fn lead_in_starts_at_rest_and_arrives_in_the_goal_state() {
        let g = goal();
        let rest = Pose::at(Vector3::new(0.0, 0.0, -1.2));
        for blend in [Blend::Quintic, Blend::Septic] {
            let t = 3.7;
            let lead = Transition::from_rest(rest, g.clone(), 0.0, t, blend);
            let a = lead.motion(0.0);
            assert_eq!(a.pose, rest);
            assert_eq!(a.velocity_mps, Vector3::zeros());
            assert_eq!(a.acceleration_mps2, Vector3::zeros());
            assert_eq!(a.angular_velocity_rps, Vector3::zeros());
            assert_eq!(a.angular_acceleration_rps2, Vector3::zeros());
            // At T: the goal at its t = 0, every derivative.
            let (b, want) = (lead.motion(t), g.motion(0.0));
            let close = |x: Vector3<f64>, y: Vector3<f64>| (x - y).norm() < 1e-12;
            assert!(close(b.pose.position_m, want.pose.position_m));
            assert!(b.pose.orientation.angle_to(&want.pose.orientation) < 1e-12);
            assert!(close(b.velocity_mps, want.velocity_mps));
            assert!(close(b.acceleration_mps2, want.acceleration_mps2));
            assert!(close(b.angular_velocity_rps, want.angular_velocity_rps));
            assert!(close(
                b.angular_acceleration_rps2,
                want.angular_acceleration_rps2
            ));
            // Halfway: the goal's motion at negative time, half blended.
            let m = lead.motion(0.5 * t).pose.position_m;
            let p = g.motion(-0.5 * t).pose.position_m;
            assert!(close(m, rest.position_m + 0.5 * (p - rest.position_m)));
        }
    }
}
