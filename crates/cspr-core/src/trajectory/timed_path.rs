//! A geometric path with a timing `s(t)` given on a grid: `x_i = ṡ²` at
//! `s_i`, `u = s̈` constant on each step, so on step `i`
//!
//! ```text
//! u_i = (x_{i+1} − x_i) / 2Δ_i,   Δt_i = 2Δ_i / (√x_i + √x_{i+1}),
//! s(t) = s_i + √x_i τ + u_i τ²/2,  ṡ = √x_i + u_i τ,  s̈ = u_i   (τ = t − t_i)
//! ```
//!
//! exactly (the timing [`crate::topp::parameterize`] plans, and what is
//! verified and run). A whole path ([`TimedPath::new`]) runs from rest at
//! `s = 0` to rest at its end; a stretch of it ([`TimedPath::from_state`])
//! may start at any `s₀` in motion (`x₀ > 0`) and ends at rest at any
//! `s* ≤ length` — a stop that brakes along the path
//! ([`crate::topp::brake`]). `s̈` is constant on each step and jumps at
//! grid points (the bang–bang of a time-optimal timing): the motion is
//! continuous in position and velocity, its acceleration piecewise
//! constant in `s̈`.

use crate::geometric_path::GeometricPath;
use crate::motion::{Motion, Seconds};
use crate::trajectory::{Segment, Trajectory};
use thiserror::Error;

/// Why a grid is not a timing.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TimingError {
    #[error(
        "the grid must have at least 2 points and as many ṡ² values as points (got {points} points, {values} values)"
    )]
    Size { points: usize, values: usize },
    #[error(
        "the grid must increase within [0, {length_m}] m, and a whole path's must start at 0 and end at the length (point {index})"
    )]
    Grid { index: usize, length_m: f64 },
    #[error(
        "ṡ² must be finite and non-negative, and zero at the end (and at the start of a whole path) (point {index})"
    )]
    Speed { index: usize },
    #[error("steps {index} and {next} are both at rest: the platform would never move on")]
    Stalled { index: usize, next: usize },
}

/// A path followed with a grid timing.
#[derive(Debug, Clone, PartialEq)]
pub struct TimedPath {
    path: GeometricPath,
    s_m: Vec<f64>,
    x: Vec<f64>,
    u: Vec<f64>,
    /// Time at each grid point [s].
    t_s: Vec<f64>,
}

impl TimedPath {
    /// The timing `x` (ṡ² at each grid point `s_m`) of `path`; it must start
    /// at rest at `s = 0` and end at rest at the path's end.
    pub fn new(path: GeometricPath, s_m: Vec<f64>, x: Vec<f64>) -> Result<TimedPath, TimingError> {
        let n = s_m.len();
        let len = path.length();
        let tol = 1e-9 * (1.0 + len);
        if n >= 2 && x.len() == n {
            if s_m[0].abs() > tol {
                return Err(TimingError::Grid {
                    index: 1,
                    length_m: len,
                });
            }
            if (s_m[n - 1] - len).abs() > tol {
                return Err(TimingError::Grid {
                    index: n,
                    length_m: len,
                });
            }
            if x[0] != 0.0 {
                return Err(TimingError::Speed { index: 1 });
            }
        }
        TimedPath::from_state(path, s_m, x)
    }

    /// The timing `x` of the stretch `[s_m[0], s_m[last]]` of `path`,
    /// starting at `ṡ = √x[0]` (in motion, or at rest) and ending at rest
    /// (`x[last] = 0`): time 0 is at `s_m[0]`.
    pub fn from_state(
        path: GeometricPath,
        s_m: Vec<f64>,
        x: Vec<f64>,
    ) -> Result<TimedPath, TimingError> {
        let n = s_m.len();
        if n < 2 || x.len() != n {
            return Err(TimingError::Size {
                points: n,
                values: x.len(),
            });
        }
        let len = path.length();
        let tol = 1e-9 * (1.0 + len);
        for i in 0..n {
            let bad = match i {
                0 => s_m[0] < -tol,
                _ => !(s_m[i] > s_m[i - 1]) || s_m[i] > len + tol,
            };
            if bad || !s_m[i].is_finite() {
                return Err(TimingError::Grid {
                    index: i + 1,
                    length_m: len,
                });
            }
            if !(x[i].is_finite() && x[i] >= 0.0) || (i == n - 1 && x[i] != 0.0) {
                return Err(TimingError::Speed { index: i + 1 });
            }
        }
        let mut u = Vec::with_capacity(n - 1);
        let mut t_s = Vec::with_capacity(n);
        t_s.push(0.0);
        for i in 0..n - 1 {
            let delta = s_m[i + 1] - s_m[i];
            let v = x[i].sqrt() + x[i + 1].sqrt();
            if !(v > 0.0) {
                return Err(TimingError::Stalled {
                    index: i + 1,
                    next: i + 2,
                });
            }
            u.push((x[i + 1] - x[i]) / (2.0 * delta));
            t_s.push(t_s[i] + 2.0 * delta / v);
        }
        Ok(TimedPath {
            path,
            s_m,
            x,
            u,
            t_s,
        })
    }

    pub fn path(&self) -> &GeometricPath {
        &self.path
    }

    /// The grid `s_i` [m].
    pub fn grid_m(&self) -> &[f64] {
        &self.s_m
    }

    /// `x_i = ṡ²` at the grid points.
    pub fn speed_squared(&self) -> &[f64] {
        &self.x
    }

    /// Time at each grid point [s].
    pub fn grid_times_s(&self) -> &[f64] {
        &self.t_s
    }

    /// `(s, ṡ, s̈)` at time `t` (clamped to the duration).
    pub fn timing(&self, t_s: Seconds) -> (f64, f64, f64) {
        let t = t_s.clamp(0.0, self.duration_s());
        let last = self.u.len() - 1;
        let i = self
            .t_s
            .partition_point(|&ti| ti <= t)
            .saturating_sub(1)
            .min(last);
        let tau = t - self.t_s[i];
        let (v0, u) = (self.x[i].sqrt(), self.u[i]);
        let s = (self.s_m[i] + v0 * tau + 0.5 * u * tau * tau).min(self.s_m[i + 1]);
        (s, (v0 + u * tau).max(0.0), u)
    }

    /// The time at which the path coordinate reaches `s` [s] (clamped to
    /// the grid).
    pub fn time_at(&self, s: f64) -> Seconds {
        let s = s.clamp(self.s_m[0], self.s_m[self.s_m.len() - 1]);
        let last = self.u.len() - 1;
        let i = self
            .s_m
            .partition_point(|&si| si <= s)
            .saturating_sub(1)
            .min(last);
        let d = s - self.s_m[i];
        // d = √x τ + u τ²/2 ⇒ τ = 2d / (√x + √(x + 2ud)) (stable form).
        let (v0, u) = (self.x[i].sqrt(), self.u[i]);
        let v1 = (self.x[i] + 2.0 * u * d).max(0.0).sqrt();
        let tau = if v0 + v1 > 0.0 {
            2.0 * d / (v0 + v1)
        } else {
            0.0
        };
        self.t_s[i] + tau
    }
}

impl Trajectory for TimedPath {
    fn duration_s(&self) -> Seconds {
        *self.t_s.last().unwrap()
    }

    fn motion(&self, t_s: Seconds) -> Motion {
        let (s, ds, dds) = self.timing(t_s);
        self.path.motion(s, ds, dds)
    }

    /// One `path` segment per stretch between consecutive waypoints (and
    /// the grid's ends).
    fn segments(&self) -> Vec<Segment> {
        let (first, last) = (self.s_m[0], self.s_m[self.s_m.len() - 1]);
        let tol = 1e-12 * (1.0 + last);
        let inner = self
            .path
            .waypoint_s()
            .iter()
            .copied()
            .filter(|&s| s > first + tol && s < last - tol);
        let times: Vec<f64> = std::iter::once(first)
            .chain(inner)
            .chain(std::iter::once(last))
            .map(|s| self.time_at(s))
            .collect();
        times
            .windows(2)
            .map(|w| Segment {
                kind: "path".into(),
                start_s: w[0],
                duration_s: w[1] - w[0],
            })
            .collect()
    }

    /// Itself, in `[0, duration)` (at its end it is at rest).
    fn timed_path_at(&self, t_s: Seconds) -> Option<(&TimedPath, Seconds)> {
        (0.0..self.duration_s())
            .contains(&t_s)
            .then_some((self, t_s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometric_path::Curve;
    use crate::motion::Pose;
    use approx::assert_relative_eq;
    use nalgebra::Vector3;

    fn line() -> GeometricPath {
        GeometricPath::new(
            &[
                Pose::at(Vector3::new(0.0, 0.0, -1.2)),
                Pose::at(Vector3::new(0.3, 0.0, -1.2)),
            ],
            Curve::Spline,
            0.1,
        )
        .unwrap()
    }

    /// Constant acceleration then constant deceleration: the closed forms
    /// of a triangular speed profile, and time_at inverts timing.
    #[test]
    fn bang_bang_timing_is_exact() {
        let (path, a) = (line(), 2.0);
        let s = vec![0.0, 0.15, 0.3];
        let x = vec![0.0, 2.0 * a * 0.15, 0.0];
        let tp = TimedPath::new(path, s, x).unwrap();
        let half = (2.0 * 0.15 / a).sqrt();
        assert_relative_eq!(tp.duration_s(), 2.0 * half, epsilon = 1e-12);
        let (s1, v1, u1) = tp.timing(0.5 * half);
        assert_relative_eq!(s1, 0.5 * a * (0.5 * half).powi(2), epsilon = 1e-12);
        assert_relative_eq!(v1, a * 0.5 * half, epsilon = 1e-12);
        assert_relative_eq!(u1, a, epsilon = 1e-12);
        for t in [0.0, 0.1, half, 1.3 * half, 2.0 * half] {
            assert_relative_eq!(tp.time_at(tp.timing(t).0), t, epsilon = 1e-9);
        }
        let m = tp.motion(0.5 * half);
        assert_relative_eq!(m.acceleration_mps2.x, a, epsilon = 1e-12);
    }

    #[test]
    fn bad_grids_are_refused() {
        assert!(matches!(
            TimedPath::new(line(), vec![0.0, 0.3], vec![0.0, 0.0]),
            Err(TimingError::Stalled { .. })
        ));
        assert!(matches!(
            TimedPath::new(line(), vec![0.0, 0.2, 0.3], vec![0.0, 1.0, 1.0]),
            Err(TimingError::Speed { index: 3 })
        ));
        assert!(matches!(
            TimedPath::new(line(), vec![0.0, 0.2, 0.2], vec![0.0, 1.0, 0.0]),
            Err(TimingError::Grid { .. })
        ));
        assert!(matches!(
            TimedPath::new(line(), vec![0.0], vec![0.0]),
            Err(TimingError::Size { .. })
        ));
    }
}
