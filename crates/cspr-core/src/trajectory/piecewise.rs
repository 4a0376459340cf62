//! Piecewise composition: consecutive windows of other trajectories, each
//! played from a chosen local start time. A sequence (Ch. 7) is a piecewise
//! trajectory of rest, periodic and transition pieces.

use super::{Segment, TimedPath, Trajectory};
use crate::motion::{Motion, Seconds};
use std::sync::Arc;

/// One window `[local_start_s, local_start_s + duration_s]` of `trajectory`.
#[derive(Clone)]
pub struct Piece {
    /// What the piece is, for reports (`"periodic"`, `"transition"`, `"rest"`).
    pub kind: String,
    pub trajectory: Arc<dyn Trajectory>,
    /// Local time of `trajectory` at the start of the piece [s].
    pub local_start_s: Seconds,
    pub duration_s: Seconds,
}

impl std::fmt::Debug for Piece {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Piece")
            .field("kind", &self.kind)
            .field("local_start_s", &self.local_start_s)
            .field("duration_s", &self.duration_s)
            .finish_non_exhaustive()
    }
}

/// Pieces played one after the other. Continuity at the joins is the
/// caller's responsibility (transitions provide it up to acceleration).
#[derive(Debug, Clone)]
pub struct Piecewise {
    pieces: Vec<Piece>,
    /// Global start time of each piece.
    starts_s: Vec<Seconds>,
    duration_s: Seconds,
}

impl Piecewise {
    /// Compose `pieces` in order (`None` if there are none). Pieces of zero
    /// duration are kept (they show up in reports) but are evaluated only
    /// at their instant.
    pub fn new(pieces: Vec<Piece>) -> Option<Piecewise> {
        if pieces.is_empty() {
            return None;
        }
        let mut starts_s = Vec::with_capacity(pieces.len());
        let mut t = 0.0;
        for p in &pieces {
            starts_s.push(t);
            t += p.duration_s;
        }
        Some(Piecewise {
            pieces,
            starts_s,
            duration_s: t,
        })
    }

    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// Global start time of piece `i` [s].
    pub fn start_of(&self, i: usize) -> Seconds {
        self.starts_s[i]
    }

    /// Index of the piece that plays at `t_s` (the later one at a join).
    pub fn piece_at(&self, t_s: Seconds) -> usize {
        let i = self.starts_s.partition_point(|&s| s <= t_s);
        i.saturating_sub(1).min(self.pieces.len() - 1)
    }
}

impl Trajectory for Piecewise {
    fn duration_s(&self) -> Seconds {
        self.duration_s
    }

    /// Clamped to `[0, duration]`.
    fn motion(&self, t_s: Seconds) -> Motion {
        let t = t_s.clamp(0.0, self.duration_s);
        let i = self.piece_at(t);
        let p = &self.pieces[i];
        let local = (t - self.starts_s[i]).min(p.duration_s);
        p.trajectory.motion(p.local_start_s + local)
    }

    /// The path the piece playing at `t_s` follows, at its local time.
    fn timed_path_at(&self, t_s: Seconds) -> Option<(&TimedPath, Seconds)> {
        if !(0.0..=self.duration_s).contains(&t_s) {
            return None;
        }
        let i = self.piece_at(t_s);
        let p = &self.pieces[i];
        let local = t_s - self.starts_s[i];
        (local <= p.duration_s)
            .then(|| p.trajectory.timed_path_at(p.local_start_s + local))
            .flatten()
    }

    fn segments(&self) -> Vec<Segment> {
        self.pieces
            .iter()
            .zip(&self.starts_s)
            .map(|(p, &s)| Segment {
                kind: p.kind.clone(),
                start_s: s,
                duration_s: p.duration_s,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::Pose;
    use crate::trajectory::Rest;
    use nalgebra::Vector3;

    fn rest_at(x: f64) -> Piece {
        Piece {
            kind: "rest".into(),
            trajectory: Arc::new(Rest {
                pose: Pose::at(Vector3::new(x, 0.0, -1.0)),
                duration_s: 1.0,
            }),
            local_start_s: 0.0,
            duration_s: 1.0,
        }
    }

    #[test]
    fn pieces_play_in_order_and_clamp() {
        assert!(Piecewise::new(vec![]).is_none());
        let p = Piecewise::new(vec![rest_at(0.0), rest_at(1.0), rest_at(2.0)]).unwrap();
        assert_eq!(p.duration_s(), 3.0);
        assert_eq!(p.piece_at(0.5), 0);
        assert_eq!(p.piece_at(1.0), 1);
        assert_eq!(p.piece_at(9.0), 2);
        assert_eq!(p.motion(2.5).pose.position_m.x, 2.0);
        assert_eq!(p.motion(-1.0).pose.position_m.x, 0.0);
        let segs = p.segments();
        assert_eq!(segs.len(), 3);
        assert_eq!(segs[2].start_s, 2.0);
    }
}
