//! The trajectory abstraction and its families. A trajectory evaluates the
//! platform motion (pose, velocity, acceleration) at any time in
//! `[0, duration]`; piecewise trajectories are compositions.

pub mod pendulum;
pub mod periodic;
pub mod piecewise;
pub mod point_to_point;
pub mod rest;
pub mod tilt;
pub mod timed_path;
pub mod transition;

pub use pendulum::PlanarPendulum;
pub use periodic::Periodic;
pub use piecewise::{Piece, Piecewise};
pub use point_to_point::{Leg, PointToPoint};
pub use rest::Rest;
pub use tilt::TiltPeriodic;
pub use timed_path::TimedPath;
pub use transition::Transition;

use crate::motion::{Motion, Seconds};

/// One named stretch of a trajectory, for reports.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// What this stretch is, e.g. `"periodic"`.
    pub kind: String,
    pub start_s: Seconds,
    pub duration_s: Seconds,
}

impl Segment {
    /// The segment list of a trajectory that is one stretch of `kind`.
    pub fn whole(kind: &str, duration_s: Seconds) -> Vec<Segment> {
        vec![Segment {
            kind: kind.into(),
            start_s: 0.0,
            duration_s,
        }]
    }
}

/// A planned platform motion.
pub trait Trajectory: Send + Sync {
    /// Total duration [s]; the motion is defined on `[0, duration_s]`.
    fn duration_s(&self) -> Seconds;
    /// Pose, velocity and acceleration at `t_s` (clamped to the domain by
    /// implementations that are not defined outside it).
    fn motion(&self, t_s: Seconds) -> Motion;
    /// The motions on the sample grid `t_k = k·dt` (computed as
    /// `k as f64 * dt_s`, as verification does) for `k = first, …,
    /// first + out.len() − 1`, written into `out`. By default each is
    /// [`Trajectory::motion`]; a family with a cheaper recurrence overrides
    /// [`Trajectory::motions_on_shifted_grid`], equal to the direct
    /// evaluation within ~1e-12 relative. This is that with shift 0 (`x +
    /// 0.0` is `x` for every grid time), so there is one way to evaluate a
    /// grid; implementations override the shifted one.
    fn motions_on_grid(&self, dt_s: Seconds, first: usize, out: &mut [Motion]) {
        self.motions_on_shifted_grid(dt_s, first, 0.0, out)
    }
    /// [`Trajectory::motions_on_grid`] shifted by `shift_s`: the motions at
    /// `k·dt + shift_s` (computed so) for `k = first, …`. By default each
    /// is [`Trajectory::motion`]; a family with a recurrence overrides it,
    /// equal to the direct evaluation within ~1e-12 relative (verification
    /// evaluates the rates' partners and the interval midpoints so).
    fn motions_on_shifted_grid(
        &self,
        dt_s: Seconds,
        first: usize,
        shift_s: Seconds,
        out: &mut [Motion],
    ) {
        for (i, m) in out.iter_mut().enumerate() {
            *m = self.motion((first + i) as f64 * dt_s + shift_s);
        }
    }
    /// The stretches that make up the trajectory, in time order.
    fn segments(&self) -> Vec<Segment>;
    /// The timed geometric path (a `path` plan) this trajectory follows at
    /// `t_s`, and that path's own time there, when it follows one: a stop
    /// departing then may brake along the path ([`crate::topp::brake`])
    /// instead of blending away from it.
    fn timed_path_at(&self, _t_s: Seconds) -> Option<(&TimedPath, Seconds)> {
        None
    }
    /// The times in `(a_s, b_s)`, ascending, where the acceleration jumps
    /// (a timed path's grid points: `s̈` is constant on each step and
    /// changes between steps). The verification checks the motion's
    /// one-sided limits there ([`Trajectory::motion_before`] and
    /// [`Trajectory::motion`]) instead of bisecting across the jump. None
    /// for the smooth families.
    fn acceleration_jumps(&self, _a_s: Seconds, _b_s: Seconds) -> &[Seconds] {
        &[]
    }
    /// The motion's limit from the left at `t_s`: [`Trajectory::motion`]
    /// except at an acceleration jump ([`Trajectory::acceleration_jumps`]).
    fn motion_before(&self, t_s: Seconds) -> Motion {
        self.motion(t_s)
    }
    /// The period `T` of a motion that repeats, `motion(t + T) = motion(t)`
    /// on its domain (the periodic families of Chs. 2–4), or `None` when it
    /// does not repeat (or its period is not known). A hint for work that
    /// repeats with the motion (`cspr run`'s stop table): users check the
    /// states they rely on.
    fn repeat_period_s(&self) -> Option<Seconds> {
        None
    }
}
