//! Geometric paths through waypoints: the curve a `path` trajectory follows,
//! parameterised by a path coordinate `s ∈ [0, L]` (beyond the thesis).
//!
//! Each waypoint pose becomes a configuration `c = [p; r]` with `r` the
//! rotation vector of the orientation relative to the first waypoint's,
//! `r = 2 log(q₀* q)` ([`crate::quat::log`], Eq. 6.11), so the orientation
//! along the path is `q(s) = q₀ exp(r(s)/2)` (Eq. 6.12): one smooth
//! quaternion curve built from the crate's own log/exp, exact at every
//! waypoint. The configuration curve `c(s)` is either
//!
//! - [`Curve::Spline`]: the natural cubic spline through the waypoints
//!   (C², zero curvature at the ends), or
//! - [`Curve::Blended`]: straight segments joined at each inner waypoint by
//!   a blend of radius `r_b` that starts `r_b` before the corner and ends
//!   `r_b` after it, `c′(σ) = d₁ + (d₂ − d₁) U(σ/2r_b)` with the quintic
//!   `U` of Eq. 7.15 (so `c″` is continuous: C²); the blend passes near,
//!   not through, the corner.
//!
//! The knots are spaced by the length of the step in the metric
//! `ds² = |dp|² + ℓ²|dr|²` (`ℓ` a lever arm, e.g. the platform's largest
//! attachment radius), so `s` is a length [m] and straight segments of the
//! blended curve are arc-length parameterised.
//!
//! [`GeometricPath::point`] gives the pose and the derivatives with respect
//! to `s`: `p′`, `p″` and the body-frame rates `ω_s = 2 Im(q* q′)`,
//! `ω_s′ = 2 Im(q* q″)` (Eqs. 6.16–6.17 with `s` for `t`), so a timing
//! `s(t)` gives `ṗ = p′ṡ`, `p̈ = p′s̈ + p″ṡ²`, `ω = ω_s ṡ`,
//! `ω̇ = ω_s s̈ + ω_s′ ṡ²`.

use crate::blend::Blend;
use crate::motion::{Motion, Pose};
use crate::quat;
use nalgebra::{Quaternion, UnitQuaternion, Vector3, Vector6};
use thiserror::Error;

/// How the waypoints are joined.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Curve {
    /// Natural cubic spline through every waypoint (C²).
    Spline,
    /// Straight segments with C² blends of this radius [m of `s`] at the
    /// inner waypoints (shrunk to half the shorter neighbouring segment).
    Blended { radius_m: f64 },
}

/// Largest angle between a waypoint's orientation and the first one's:
/// the rotation-vector coordinates stay away from their `2π` wrap.
pub const MAX_ROTATION_RAD: f64 = 0.9 * std::f64::consts::PI;

/// Why waypoints do not make a path.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PathError {
    #[error("a path needs at least 2 waypoints, got {got}")]
    TooFew { got: usize },
    #[error("waypoint {index} has the same pose as waypoint {previous}; remove the duplicate")]
    Duplicate { index: usize, previous: usize },
    #[error(
        "waypoint {index} is turned {angle_rad:.3} rad from the first waypoint; keep every orientation within {max:.3} rad of the first (split the motion into several paths)",
        max = MAX_ROTATION_RAD
    )]
    TooFarTurned { index: usize, angle_rad: f64 },
    #[error("the blend radius must be positive and finite, got {radius_m}")]
    BlendRadius { radius_m: f64 },
}

/// One piece of a blended curve on `[s0, s0 + len]`.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Piece {
    /// `c = start + d (s − s0)`.
    Line {
        start: Vector6<f64>,
        d: Vector6<f64>,
    },
    /// `c = start + d₁σ + (d₂ − d₁) len · I(σ/len)`, `I = ∫U`.
    Blend {
        start: Vector6<f64>,
        d1: Vector6<f64>,
        d2: Vector6<f64>,
    },
}

/// The configuration curve, by kind.
#[derive(Debug, Clone, PartialEq)]
enum Shape {
    /// Knot values and second derivatives of the natural cubic spline.
    Spline {
        values: Vec<Vector6<f64>>,
        second: Vec<Vector6<f64>>,
    },
    Pieces(Vec<Piece>),
}

/// A geometric path: pose as a function of the path coordinate `s`.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometricPath {
    /// Orientation of the first waypoint, `q₀`.
    reference: UnitQuaternion<f64>,
    /// Start of each spline interval or piece [m]; the last entry is `L`.
    knots: Vec<f64>,
    shape: Shape,
    /// Metric weight of the rotation coordinates, `ℓ` [m/rad].
    lever_m: f64,
    /// `s` of each waypoint (blended curves: of the corner it rounds).
    waypoint_s: Vec<f64>,
}

/// The pose and its derivatives with respect to `s` at one path point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    pub pose: Pose,
    /// `p′ = dp/ds`.
    pub dp: Vector3<f64>,
    /// `p″`.
    pub ddp: Vector3<f64>,
    /// `ω_s = 2 Im(q* q′)`, body frame.
    pub w: Vector3<f64>,
    /// `ω_s′ = 2 Im(q* q″)`, body frame.
    pub dw: Vector3<f64>,
}

impl PathPoint {
    /// The motion at path speed `ṡ` and acceleration `s̈`.
    #[inline]
    pub fn motion(&self, ds: f64, dds: f64) -> Motion {
        let x = ds * ds;
        Motion {
            pose: self.pose,
            velocity_mps: self.dp * ds,
            acceleration_mps2: self.dp * dds + self.ddp * x,
            angular_velocity_rps: self.w * ds,
            angular_acceleration_rps2: self.w * dds + self.dw * x,
        }
    }
}

fn configuration(reference: &UnitQuaternion<f64>, pose: &Pose) -> Vector6<f64> {
    let rel = quat::shortest_arc(
        &UnitQuaternion::identity(),
        &(reference.inverse() * pose.orientation),
    );
    let r = quat::log(&rel) * 2.0;
    let p = pose.position_m;
    Vector6::new(p.x, p.y, p.z, r.x, r.y, r.z)
}

/// `∫₀^τ U` for the quintic `U = 10τ³ − 15τ⁴ + 6τ⁵` (Eq. 7.15).
fn quintic_integral(t: f64) -> f64 {
    t.powi(4) * (2.5 + t * (-3.0 + t))
}

/// Second derivatives of the natural cubic spline through `(knots, values)`
/// (tridiagonal system, Thomas algorithm).
fn natural_spline(knots: &[f64], values: &[Vector6<f64>]) -> Vec<Vector6<f64>> {
    let n = values.len();
    let mut m = vec![Vector6::zeros(); n];
    if n < 3 {
        return m;
    }
    // Unknowns M_1..M_{n−2}: h_{i−1} M_{i−1} + 2(h_{i−1}+h_i) M_i + h_i M_{i+1} = 6(Δ_i − Δ_{i−1}).
    let h: Vec<f64> = knots.windows(2).map(|w| w[1] - w[0]).collect();
    let k = n - 2;
    let mut diag = vec![0.0; k];
    let mut rhs = vec![Vector6::zeros(); k];
    for i in 1..n - 1 {
        diag[i - 1] = 2.0 * (h[i - 1] + h[i]);
        rhs[i - 1] =
            ((values[i + 1] - values[i]) / h[i] - (values[i] - values[i - 1]) / h[i - 1]) * 6.0;
    }
    // Forward sweep (sub- and super-diagonal entries h_i).
    for i in 1..k {
        let w = h[i] / diag[i - 1];
        diag[i] -= w * h[i];
        let prev = rhs[i - 1];
        rhs[i] -= prev * w;
    }
    m[k] = rhs[k - 1] / diag[k - 1];
    for i in (0..k - 1).rev() {
        m[i + 1] = (rhs[i] - m[i + 2] * h[i + 1]) / diag[i];
    }
    m
}

impl GeometricPath {
    /// The path through `waypoints` joined by `curve`, with rotation
    /// weighted by the lever arm `lever_m` in the metric (`≤ 0`: 0.1 m).
    pub fn new(waypoints: &[Pose], curve: Curve, lever_m: f64) -> Result<GeometricPath, PathError> {
        if waypoints.len() < 2 {
            return Err(PathError::TooFew {
                got: waypoints.len(),
            });
        }
        let lever_m = if lever_m > 0.0 && lever_m.is_finite() {
            lever_m
        } else {
            0.1
        };
        let reference = waypoints[0].orientation;
        let configs: Vec<Vector6<f64>> = waypoints
            .iter()
            .map(|w| configuration(&reference, w))
            .collect();
        for (i, c) in configs.iter().enumerate() {
            let angle = c.fixed_rows::<3>(3).norm();
            if angle > MAX_ROTATION_RAD {
                return Err(PathError::TooFarTurned {
                    index: i + 1,
                    angle_rad: angle,
                });
            }
        }
        let metric = |d: &Vector6<f64>| {
            (d.fixed_rows::<3>(0).norm_squared()
                + lever_m * lever_m * d.fixed_rows::<3>(3).norm_squared())
            .sqrt()
        };
        let mut lengths = Vec::with_capacity(configs.len() - 1);
        for (i, w) in configs.windows(2).enumerate() {
            let l = metric(&(w[1] - w[0]));
            if !(l > 1e-9) {
                return Err(PathError::Duplicate {
                    index: i + 2,
                    previous: i + 1,
                });
            }
            lengths.push(l);
        }
        match curve {
            Curve::Spline => {
                let mut knots = vec![0.0];
                for l in &lengths {
                    knots.push(knots.last().unwrap() + l);
                }
                let second = natural_spline(&knots, &configs);
                Ok(GeometricPath {
                    reference,
                    waypoint_s: knots.clone(),
                    knots,
                    shape: Shape::Spline {
                        values: configs,
                        second,
                    },
                    lever_m,
                })
            }
            Curve::Blended { radius_m } => {
                if !(radius_m > 0.0 && radius_m.is_finite()) {
                    return Err(PathError::BlendRadius { radius_m });
                }
                let dirs: Vec<Vector6<f64>> = configs
                    .windows(2)
                    .zip(&lengths)
                    .map(|(w, l)| (w[1] - w[0]) / *l)
                    .collect();
                let n = configs.len();
                // Blend radius at each inner corner.
                let radius: Vec<f64> = (0..n)
                    .map(|i| {
                        if i == 0 || i == n - 1 {
                            0.0
                        } else {
                            radius_m.min(0.5 * lengths[i - 1]).min(0.5 * lengths[i])
                        }
                    })
                    .collect();
                let (mut knots, mut pieces, mut waypoint_s) = (vec![0.0], Vec::new(), vec![0.0]);
                let mut push = |knots: &mut Vec<f64>, piece: Piece, len: f64| {
                    if len > 1e-12 {
                        pieces.push(piece);
                        knots.push(knots.last().unwrap() + len);
                    }
                };
                for k in 0..n - 1 {
                    let start = configs[k] + dirs[k] * radius[k];
                    let len = lengths[k] - radius[k] - radius[k + 1];
                    push(&mut knots, Piece::Line { start, d: dirs[k] }, len);
                    if k + 1 < n - 1 {
                        let r = radius[k + 1];
                        let a = configs[k + 1] - dirs[k] * r;
                        waypoint_s.push(knots.last().unwrap() + r);
                        push(
                            &mut knots,
                            Piece::Blend {
                                start: a,
                                d1: dirs[k],
                                d2: dirs[k + 1],
                            },
                            2.0 * r,
                        );
                    }
                }
                waypoint_s.push(*knots.last().unwrap());
                Ok(GeometricPath {
                    reference,
                    knots,
                    shape: Shape::Pieces(pieces),
                    lever_m,
                    waypoint_s,
                })
            }
        }
    }

    /// Path length `L` [m of `s`].
    pub fn length(&self) -> f64 {
        *self.knots.last().unwrap()
    }

    /// `s` of each waypoint (of the corner for blended curves), in order.
    pub fn waypoint_s(&self) -> &[f64] {
        &self.waypoint_s
    }

    /// The rotation weight `ℓ` of the metric [m/rad].
    pub fn lever_m(&self) -> f64 {
        self.lever_m
    }

    /// `c(s)`, `c′(s)`, `c″(s)`, `s` clamped to `[0, L]`.
    fn configuration(&self, s: f64) -> (Vector6<f64>, Vector6<f64>, Vector6<f64>) {
        let s = s.clamp(0.0, self.length());
        let last = self.knots.len() - 2;
        let i = self
            .knots
            .partition_point(|&k| k <= s)
            .saturating_sub(1)
            .min(last);
        let (s0, s1) = (self.knots[i], self.knots[i + 1]);
        match &self.shape {
            Shape::Spline { values, second } => {
                let h = s1 - s0;
                let (a, b) = ((s1 - s) / h, (s - s0) / h);
                let (y0, y1, m0, m1) = (values[i], values[i + 1], second[i], second[i + 1]);
                let c =
                    y0 * a + y1 * b + (m0 * (a * a * a - a) + m1 * (b * b * b - b)) * (h * h / 6.0);
                let dc = (y1 - y0) / h
                    + (m1 * (3.0 * b * b - 1.0) - m0 * (3.0 * a * a - 1.0)) * (h / 6.0);
                let ddc = m0 * a + m1 * b;
                (c, dc, ddc)
            }
            Shape::Pieces(pieces) => {
                let sigma = s - s0;
                match pieces[i] {
                    Piece::Line { start, d } => (start + d * sigma, d, Vector6::zeros()),
                    Piece::Blend { start, d1, d2 } => {
                        let len = s1 - s0;
                        let tau = sigma / len;
                        let u = Blend::Quintic.eval(tau, len);
                        let c = start + d1 * sigma + (d2 - d1) * (len * quintic_integral(tau));
                        (c, d1 + (d2 - d1) * u.u, (d2 - d1) * u.du)
                    }
                }
            }
        }
    }

    /// Pose and derivatives at `s` (clamped to `[0, L]`).
    pub fn point(&self, s: f64) -> PathPoint {
        let (c, dc, ddc) = self.configuration(s);
        let (v, dv, ddv) = (
            c.fixed_rows::<3>(3) * 0.5,
            dc.fixed_rows::<3>(3) * 0.5,
            ddc.fixed_rows::<3>(3) * 0.5,
        );
        let (z, dz, ddz) = exp_derivatives(&v, &dv, &ddv);
        let q = self.reference * z;
        let (dq, ddq) = (
            self.reference.into_inner() * dz,
            self.reference.into_inner() * ddz,
        );
        PathPoint {
            pose: Pose {
                position_m: c.fixed_rows::<3>(0).into(),
                orientation: q,
            },
            dp: dc.fixed_rows::<3>(0).into(),
            ddp: ddc.fixed_rows::<3>(0).into(),
            w: quat::body_rate(&q, &dq),
            dw: quat::body_rate(&q, &ddq),
        }
    }

    /// The motion at `s` with path speed `ṡ` and acceleration `s̈`.
    pub fn motion(&self, s: f64, ds: f64, dds: f64) -> Motion {
        self.point(s).motion(ds, dds)
    }
}

/// `ζ = exp(v)` and its first two derivatives along a curve `v(s)` with
/// `v′`, `v″` given: with `r = |v|²`, `ζ = (C(r), S(r) v)`, `C = cos √r`,
/// `S = sin √r / √r`, so `ζ′ = (C_r r′, S_r r′ v + S v′)` and
/// `ζ″ = (C_rr r′² + C_r r″, (S_rr r′² + S_r r″) v + 2 S_r r′ v′ + S v″)`,
/// `r′ = 2 v·v′`, `r″ = 2(v′·v′ + v·v″)`, `C_r = −S/2`, `C_rr = −S_r/2`.
fn exp_derivatives(
    v: &Vector3<f64>,
    dv: &Vector3<f64>,
    ddv: &Vector3<f64>,
) -> (UnitQuaternion<f64>, Quaternion<f64>, Quaternion<f64>) {
    let r = v.norm_squared();
    let a = r.sqrt();
    // S, S_r, S_rr: series below a = 0.1 (error < 1e-13), closed forms above.
    let (s, s_r, s_rr) = if a < 0.1 {
        (
            1.0 - r / 6.0 + r * r / 120.0 - r * r * r / 5040.0,
            -1.0 / 6.0 + r / 60.0 - r * r / 1680.0 + r * r * r / 90720.0,
            1.0 / 60.0 - r / 840.0 + r * r / 30240.0,
        )
    } else {
        let (sn, cs) = a.sin_cos();
        (
            sn / a,
            (a * cs - sn) / (2.0 * a * a * a),
            (3.0 * sn - 3.0 * a * cs - a * a * sn) / (4.0 * a.powi(5)),
        )
    };
    let c = a.cos();
    let (c_r, c_rr) = (-s / 2.0, -s_r / 2.0);
    let dr = 2.0 * v.dot(dv);
    let ddr = 2.0 * (dv.norm_squared() + v.dot(ddv));
    let z = UnitQuaternion::new_unchecked(Quaternion::from_parts(c, v * s));
    let dz = Quaternion::from_parts(c_r * dr, v * (s_r * dr) + dv * s);
    let ddz = Quaternion::from_parts(
        c_rr * dr * dr + c_r * ddr,
        v * (s_rr * dr * dr + s_r * ddr) + dv * (2.0 * s_r * dr) + ddv * s,
    );
    (z, dz, ddz)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn waypoints() -> Vec<Pose> {
        [
            ([0.0, 0.0, -1.5], [0.0, 0.0, 0.0]),
            ([0.2, 0.1, -1.4], [1.2, 0.4, 0.1]),
            ([0.1, -0.3, -1.6], [-2.0, 0.3, -0.2]),
            ([-0.2, 0.0, -1.5], [0.5, 0.05, 0.0]),
        ]
        .iter()
        .map(|(p, tt)| Pose {
            position_m: Vector3::from(*p),
            orientation: quat::from_tilt_torsion(tt[0], tt[1], tt[2]),
        })
        .collect()
    }

    /// Derivatives with respect to `s` agree with finite differences, for
    /// both curves, away from and across knots.
    #[test]
    fn derivatives_match_finite_differences() {
        for curve in [Curve::Spline, Curve::Blended { radius_m: 0.08 }] {
            let path = GeometricPath::new(&waypoints(), curve, 0.1).unwrap();
            let h = 1e-5;
            for k in 1..40 {
                let s = path.length() * k as f64 / 40.0;
                let (p, pp, pm) = (path.point(s), path.point(s + h), path.point(s - h));
                assert_relative_eq!(
                    p.dp,
                    (pp.pose.position_m - pm.pose.position_m) / (2.0 * h),
                    epsilon = 1e-6
                );
                assert_relative_eq!(p.ddp, (pp.dp - pm.dp) / (2.0 * h), epsilon = 1e-4);
                // ω_s from q′ ≈ (q(s+h) − q(s−h))/2h: ω_s = 2 Im(q* q′).
                let dq = (pp.pose.orientation.into_inner() - pm.pose.orientation.into_inner())
                    / (2.0 * h);
                let w = (p.pose.orientation.inverse().into_inner() * dq).imag() * 2.0;
                assert_relative_eq!(p.w, w, epsilon = 1e-6);
                assert_relative_eq!(p.dw, (pp.w - pm.w) / (2.0 * h), epsilon = 1e-4);
            }
        }
    }

    #[test]
    fn spline_interpolates_the_waypoints() {
        let w = waypoints();
        let path = GeometricPath::new(&w, Curve::Spline, 0.1).unwrap();
        for (pose, &s) in w.iter().zip(path.waypoint_s()) {
            let p = path.point(s);
            assert_relative_eq!(p.pose.position_m, pose.position_m, epsilon = 1e-12);
            assert!(p.pose.orientation.angle_to(&pose.orientation) < 1e-12);
        }
        // Natural ends: zero curvature.
        assert!(path.point(0.0).ddp.norm() < 1e-12);
        assert!(path.point(path.length()).ddp.norm() < 1e-12);
    }

    /// The blended curve is C² at every piece join and ends on the waypoints.
    #[test]
    fn blends_join_smoothly() {
        let w = waypoints();
        let path = GeometricPath::new(&w, Curve::Blended { radius_m: 0.08 }, 0.1).unwrap();
        for &k in &path.knots[1..path.knots.len() - 1] {
            let (a, b) = (path.configuration(k - 1e-10), path.configuration(k + 1e-10));
            assert_relative_eq!(a.0, b.0, epsilon = 1e-8);
            assert_relative_eq!(a.1, b.1, epsilon = 1e-7);
            assert_relative_eq!(a.2, b.2, epsilon = 1e-6);
        }
        let end = path.point(path.length());
        assert_relative_eq!(end.pose.position_m, w[3].position_m, epsilon = 1e-12);
        assert!(end.pose.orientation.angle_to(&w[3].orientation) < 1e-12);
    }

    #[test]
    fn bad_waypoints_are_refused() {
        let w = waypoints();
        assert!(matches!(
            GeometricPath::new(&w[..1], Curve::Spline, 0.1),
            Err(PathError::TooFew { got: 1 })
        ));
        let dup = vec![w[0], w[1], w[1]];
        assert!(matches!(
            GeometricPath::new(&dup, Curve::Spline, 0.1),
            Err(PathError::Duplicate {
                index: 3,
                previous: 2
            })
        ));
        let turned = vec![
            w[0],
            Pose {
                position_m: w[1].position_m,
                orientation: quat::axis_angle(&Vector3::x(), 3.0),
            },
        ];
        assert!(matches!(
            GeometricPath::new(&turned, Curve::Spline, 0.1),
            Err(PathError::TooFarTurned { index: 2, .. })
        ));
    }
}
