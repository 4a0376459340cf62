//! Rest: a pose held with zero velocity and acceleration. As a trajectory it
//! lets start-from-rest and back-to-rest be ordinary transitions (Sec. 7.4.2).

use super::{Segment, Trajectory};
use crate::motion::{Motion, Pose, Seconds};

/// The platform held at rest at `pose` for `duration_s` (defined for any `t`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rest {
    pub pose: Pose,
    pub duration_s: Seconds,
}

impl Trajectory for Rest {
    fn duration_s(&self) -> Seconds {
        self.duration_s
    }

    fn motion(&self, _t_s: Seconds) -> Motion {
        Motion::rest(self.pose)
    }

    fn segments(&self) -> Vec<Segment> {
        Segment::whole("rest", self.duration_s)
    }
}
