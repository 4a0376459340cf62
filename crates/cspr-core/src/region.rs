//! Attainable regions and intermediate-point regions of the point-mass
//! robot (thesis Sec. 5.5.1), computed exactly as polygons.
//!
//! Along a leg whose horizontal end point (or intermediate point) `C` is
//! unknown and whose heights are prescribed, the position `p(t)` and the
//! acceleration `p̈(t)` are affine in `C` (Eqs. 5.25, 5.28). Solving
//! `Σ k_j (b_j − p) = m(p̈ − g)` (5.3) by Cramer's rule,
//! `k_j = det A_j / det A` with `A = [b₁ − p, b₂ − p, b₃ − p]` and `A_j` its
//! `j`-th column replaced by `m(p̈ − g)`; terms with `C` twice vanish (a
//! determinant with two equal columns), so `det A_j` and `det A` are affine
//! in `C` too. This is Eq. 5.6–5.7 (`v = Adj(J)(…)`, linear boundaries 5.35)
//! for anchors at any heights. Below the anchors' plane `det A` keeps its
//! sign `s`, so `f_j ≥ 0 ⇔ s·det A_j(C, t) ≥ 0`: at each instant a half-plane
//! in `C`, and the region is their intersection over the leg, a convex
//! polygon.
//!
//! The polygon is clipped by the half-planes at every sample instant, then
//! each vertex is checked between samples (golden-section search for the
//! worst instant) and clipped again by the half-plane there until no vertex
//! violates any constraint by more than [`TOLERANCE_M`].

use crate::feasibility::golden_section_min;
use crate::motion::{Motion, Pose};
use crate::robot::{PlatformKind, Robot};
use crate::trajectory::Leg;
use nalgebra::{Matrix3, Vector2, Vector3};
use thiserror::Error;

/// Largest constraint violation (as a distance in the plane) accepted at a
/// polygon vertex [m].
pub const TOLERANCE_M: f64 = 1e-9;

/// Why a region cannot be computed exactly.
#[derive(Debug, Clone, Copy, Error, PartialEq)]
pub enum RegionError {
    /// The exact polygon exists for the point mass only (the six-DOF
    /// constraints are not linear in the unknown point: use a grid).
    #[error("exact polygon regions are for point-mass robots; use a grid for a {0} platform")]
    NotPointMass(&'static str),
    /// Cramer's rule (Eqs. 5.6–5.7, 5.35) needs exactly three cables: with
    /// more, `f ≥ 0` for some distribution is not a half-plane in `C`.
    #[error(
        "exact polygon regions need exactly 3 cables (Eq. 5.35 uses Cramer's rule on a square structure matrix); this robot has {cables}: use a grid"
    )]
    Redundant { cables: usize },
}

/// A convex polygon in the horizontal plane, vertices counter-clockwise.
#[derive(Debug, Clone, PartialEq)]
pub struct Polygon {
    pub vertices: Vec<Vector2<f64>>,
}

impl Polygon {
    /// The axis-aligned rectangle `[x₀, x₁] × [y₀, y₁]`.
    pub fn rectangle(x: [f64; 2], y: [f64; 2]) -> Polygon {
        Polygon {
            vertices: vec![
                Vector2::new(x[0], y[0]),
                Vector2::new(x[1], y[0]),
                Vector2::new(x[1], y[1]),
                Vector2::new(x[0], y[1]),
            ],
        }
    }

    pub fn is_empty(&self) -> bool {
        self.vertices.len() < 3 || self.area() <= 0.0
    }

    /// Area by the shoelace formula [m²].
    pub fn area(&self) -> f64 {
        let v = &self.vertices;
        (0..v.len())
            .map(|i| {
                let (a, b) = (v[i], v[(i + 1) % v.len()]);
                a.x * b.y - b.x * a.y
            })
            .sum::<f64>()
            / 2.0
    }

    /// The part where `n·x + c ≥ 0` (Sutherland–Hodgman on one half-plane).
    pub fn clip(&self, n: &Vector2<f64>, c: f64) -> Polygon {
        let v = &self.vertices;
        let mut out = Vec::with_capacity(v.len() + 1);
        for i in 0..v.len() {
            let (a, b) = (v[i], v[(i + 1) % v.len()]);
            let (fa, fb) = (n.dot(&a) + c, n.dot(&b) + c);
            if fa >= 0.0 {
                out.push(a);
            }
            if (fa >= 0.0) != (fb >= 0.0) {
                out.push(a + (b - a) * (fa / (fa - fb)));
            }
        }
        Polygon { vertices: out }
    }

    /// The same polygon without repeated or collinear vertices (within
    /// `tol` metres).
    pub fn simplified(&self, tol: f64) -> Polygon {
        let mut v = self.vertices.clone();
        let mut changed = true;
        while changed && v.len() >= 3 {
            changed = false;
            for i in 0..v.len() {
                let (a, b, c) = (v[(i + v.len() - 1) % v.len()], v[i], v[(i + 1) % v.len()]);
                let ac = c - a;
                let off_line = if ac.norm() > 0.0 {
                    (ac.x * (b.y - a.y) - ac.y * (b.x - a.x)).abs() / ac.norm()
                } else {
                    0.0
                };
                if (b - a).norm() <= tol || off_line <= tol {
                    v.remove(i);
                    changed = true;
                    break;
                }
            }
        }
        if v.len() < 3 {
            v.clear();
        }
        Polygon { vertices: v }
    }

    /// The intersection with another convex polygon.
    pub fn intersect(&self, other: &Polygon) -> Polygon {
        let w = &other.vertices;
        let mut out = self.clone();
        for i in 0..w.len() {
            let (a, b) = (w[i], w[(i + 1) % w.len()]);
            let e = b - a;
            // Inside of a counter-clockwise edge: left of it.
            let n = Vector2::new(-e.y, e.x);
            out = out.clip(&n, -n.dot(&a));
            if out.vertices.is_empty() {
                break;
            }
        }
        out
    }

    /// Whether `p` lies inside (or within `tol` metres of) the polygon.
    pub fn contains(&self, p: &Vector2<f64>, tol: f64) -> bool {
        let v = &self.vertices;
        !v.is_empty()
            && (0..v.len()).all(|i| {
                let (a, b) = (v[i], v[(i + 1) % v.len()]);
                let e = b - a;
                let len = e.norm();
                len == 0.0 || (e.x * (p.y - a.y) - e.y * (p.x - a.x)) / len >= -tol
            })
    }
}

/// `[det A₁, det A₂, det A₃, det A]` of the point-mass dynamics at `motion`
/// (see the module docs).
fn cramer(robot: &Robot, m: &Motion) -> [f64; 4] {
    let p = m.pose.position_m;
    let w = (m.acceleration_mps2 - robot.gravity_mps2) * robot.mass_kg;
    let cols: [Vector3<f64>; 3] = std::array::from_fn(|j| robot.cables[j].base_m - p);
    let det = |c: [Vector3<f64>; 3]| Matrix3::from_columns(&c).determinant();
    let mut out = [0.0; 4];
    for (j, o) in out.iter_mut().take(3).enumerate() {
        let mut c = cols;
        c[j] = w;
        *o = det(c);
    }
    out[3] = det(cols);
    out
}

/// The four constraints at one instant as half-planes `n·C + c ≥ 0`
/// (normalised so that the value is a distance [m] where `n ≠ 0`).
type HalfPlanes = [(Vector2<f64>, f64); 4];

/// The leg family `legs(C)` (affine in `C`) and the sign `s` of `det A`.
struct Family<'a, F: Fn(&Vector2<f64>) -> Vec<Leg>> {
    robot: &'a Robot,
    legs: F,
    sign: f64,
}

impl<F: Fn(&Vector2<f64>) -> Vec<Leg>> Family<'_, F> {
    /// The half-planes of leg `k` at `tau` seconds into it.
    fn half_planes(&self, k: usize, tau: f64) -> HalfPlanes {
        let at = |c: Vector2<f64>| cramer(self.robot, &(self.legs)(&c)[k].motion(tau));
        let (o, ex, ey) = (
            at(Vector2::zeros()),
            at(Vector2::new(1.0, 0.0)),
            at(Vector2::new(0.0, 1.0)),
        );
        std::array::from_fn(|i| {
            let n = Vector2::new(ex[i] - o[i], ey[i] - o[i]) * self.sign;
            let c = o[i] * self.sign;
            let scale = n.norm();
            if scale > 0.0 {
                (n / scale, c / scale)
            } else {
                (n, c)
            }
        })
    }

    /// The worst constraint value at `C` over leg `k`, refined around the
    /// sampled minimum: `(value [m], leg, τ)`.
    fn worst(&self, c: &Vector2<f64>, k: usize, samples: usize) -> (f64, f64) {
        let legs = (self.legs)(c);
        let leg = &legs[k];
        let duration = leg.duration_s();
        let value = |tau: f64| {
            let h = self.half_planes(k, tau);
            h.iter()
                .map(|(n, c0)| n.dot(c) + c0)
                .fold(f64::INFINITY, f64::min)
        };
        let dt = duration / samples as f64;
        let (mut best_t, mut best) = (0.0, f64::INFINITY);
        for i in 0..=samples {
            let t = i as f64 * dt;
            let v = value(t);
            if v < best {
                (best_t, best) = (t, v);
            }
        }
        // Refine on the bracket around the sampled minimum.
        let (t, v) = golden_section_min(
            value,
            (best_t - dt).max(0.0),
            (best_t + dt).min(duration),
            50,
        );
        if v < best { (v, t) } else { (best, best_t) }
    }
}

/// The region of `C` for which every leg of `legs(C)` keeps every tension
/// non-negative (and the platform below the anchors), inside `window`.
/// `legs(C)` must be affine in `C` (as the legs of Eqs. 5.25/5.28 with
/// prescribed heights and frequencies are). `sample_rate_hz` sets the
/// instants of the first clipping pass.
pub fn exact_region(
    robot: &Robot,
    legs: impl Fn(&Vector2<f64>) -> Vec<Leg>,
    window: &Polygon,
    sample_rate_hz: f64,
) -> Result<Polygon, RegionError> {
    if robot.kind != PlatformKind::PointMass {
        return Err(RegionError::NotPointMass(robot.kind.name()));
    }
    if robot.cables.len() != 3 {
        return Err(RegionError::Redundant {
            cables: robot.cables.len(),
        });
    }
    // The sign of det A well below the anchors (it holds wherever the
    // platform is below the anchors' plane).
    let n = robot.cables.len() as f64;
    let centre = robot.cables.iter().map(|c| c.base_m).sum::<Vector3<f64>>() / n;
    let probe = Motion::rest(Pose::at(centre + robot.down() * 10.0));
    let sign = cramer(robot, &probe)[3].signum();
    let family = Family { robot, legs, sign };
    let reference = (family.legs)(&Vector2::zeros());
    let mut poly = window.clone();
    for (k, leg) in reference.iter().enumerate() {
        let steps = (leg.duration_s() * sample_rate_hz).ceil().max(1.0) as usize;
        for i in 0..=steps {
            let tau = leg.duration_s() * i as f64 / steps as f64;
            for (nv, c) in family.half_planes(k, tau) {
                if nv == Vector2::zeros() {
                    // Independent of C: either always or never satisfied.
                    if c < 0.0 {
                        return Ok(Polygon { vertices: vec![] });
                    }
                    continue;
                }
                poly = poly.clip(&nv, c);
            }
            if poly.vertices.is_empty() {
                return Ok(poly);
            }
        }
        // Between samples: cut at the worst instant of any violating vertex.
        for _round in 0..8 {
            let mut cut = false;
            for v in poly.vertices.clone() {
                let (worst, tau) = family.worst(&v, k, steps);
                if worst < -TOLERANCE_M {
                    for (nv, c) in family.half_planes(k, tau) {
                        if nv != Vector2::zeros() {
                            poly = poly.clip(&nv, c);
                        }
                    }
                    cut = true;
                }
            }
            if !cut || poly.vertices.is_empty() {
                break;
            }
        }
    }
    Ok(poly.simplified(TOLERANCE_M))
}

/// The attainable region of the next target at height `z_next` (Sec.
/// 5.5.1, Fig. 5.3): the horizontal positions reachable from `from`
/// carrying `accel` in one leg at `omega`.
pub fn attainable_region(
    robot: &Robot,
    from: &Pose,
    accel: &Vector3<f64>,
    z_next: f64,
    omega: f64,
    window: &Polygon,
    sample_rate_hz: f64,
) -> Result<Polygon, RegionError> {
    exact_region(
        robot,
        |c| {
            let end = Pose::at(Vector3::new(c.x, c.y, z_next));
            vec![Leg::new(*from, end, omega, *accel)]
        },
        window,
        sample_rate_hz,
    )
}

/// The feasible region of an intermediate point at height `z_mid` between
/// `from` (carrying `accel`) and `to` (Eq. 5.28, Fig. 5.5): the positions
/// from which the leg to `to` is feasible, given the acceleration the leg
/// from `from` brings in (`omega_in`, `omega_out` the two legs' frequencies).
/// With `include_first`, the first leg must be feasible as well (the
/// intersection of both regions, where the point can go).
#[allow(clippy::too_many_arguments)]
pub fn intermediate_region(
    robot: &Robot,
    from: &Pose,
    accel: &Vector3<f64>,
    z_mid: f64,
    omega_in: f64,
    to: &Pose,
    omega_out: f64,
    include_first: bool,
    window: &Polygon,
    sample_rate_hz: f64,
) -> Result<Polygon, RegionError> {
    exact_region(
        robot,
        |c| {
            let mid = Pose::at(Vector3::new(c.x, c.y, z_mid));
            let first = Leg::new(*from, mid, omega_in, *accel);
            let second = Leg::new(mid, *to, omega_out, first.end_accel_mps2());
            if include_first {
                vec![first, second]
            } else {
                vec![second]
            }
        },
        window,
        sample_rate_hz,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::inverse_dynamics;
    use crate::trajectory::point_to_point::natural_frequency_rps;
    use approx::assert_relative_eq;

    /// Cramer's numerators reproduce the inverse dynamics for any anchors.
    #[test]
    fn cramer_matches_inverse_dynamics() {
        let mut robot = Robot::laval_3dof();
        robot.cables[1].base_m.z = 0.3;
        robot.cables[2].base_m.z = -0.2;
        let m = Motion {
            acceleration_mps2: Vector3::new(1.5, -0.7, 2.0),
            ..Motion::rest(Pose::at(Vector3::new(0.1, 0.05, -1.1)))
        };
        let (kin, t) = inverse_dynamics(&robot, &m).unwrap();
        let d = cramer(&robot, &m);
        for j in 0..3 {
            assert_relative_eq!(
                d[j] / d[3],
                t.tension_n[j] / kin.free_length_m[j],
                epsilon = 1e-12
            );
        }
    }

    #[test]
    fn clipping_a_square() {
        let sq = Polygon::rectangle([0.0, 1.0], [0.0, 1.0]);
        let half = sq.clip(&Vector2::new(-1.0, 0.0), 0.5);
        assert_relative_eq!(half.area(), 0.5, epsilon = 1e-15);
        assert!(half.contains(&Vector2::new(0.25, 0.5), 0.0));
        assert!(!half.contains(&Vector2::new(0.75, 0.5), 0.0));
        let tri = Polygon {
            vertices: vec![
                Vector2::new(0.0, 0.0),
                Vector2::new(2.0, 0.0),
                Vector2::new(0.0, 2.0),
            ],
        };
        assert_relative_eq!(sq.intersect(&tri).area(), 1.0, epsilon = 1e-15);
    }

    /// Four cables: Cramer's rule does not apply; the error says so.
    #[test]
    fn redundant_point_mass_is_refused() {
        let mut robot = Robot::laval_3dof();
        let mut extra = robot.cables[0];
        extra.base_m = Vector3::new(0.0, 0.0, 0.5);
        robot.cables.push(extra);
        let from = Pose::at(Vector3::new(0.0, 0.0, -1.2));
        let window = Polygon::rectangle([-1.0, 1.0], [-1.0, 1.0]);
        let err = attainable_region(&robot, &from, &Vector3::zeros(), -1.2, 2.8, &window, 100.0)
            .unwrap_err();
        assert_eq!(err, RegionError::Redundant { cables: 4 });
        assert!(err.to_string().contains("use a grid"), "{err}");
    }

    /// Eqs. 5.36–5.37: on the plane z = z_s at the natural frequency, the
    /// attainable region of point i+1 is the triangle of circumradius 4R/3
    /// centred at −c_i + 2c₁/3, with the anchors' orientation.
    #[test]
    fn attainable_triangle_of_eqs_5_36_5_37() {
        let robot = Robot::laval_3dof();
        let r = robot.cables[0].base_m.norm();
        let z = -1.2;
        let w = natural_frequency_rps(&robot, z).unwrap();
        let c1 = Vector2::new(0.1, -0.05);
        // History c₁ → c₂ → c₃ on the plane, all legs at ω.
        let pts = [c1, Vector2::new(-0.3, 0.2), Vector2::new(0.35, 0.1)];
        let mut accel = Vector3::zeros();
        for p in pts.windows(2) {
            let leg = Leg::new(
                Pose::at(Vector3::new(p[0].x, p[0].y, z)),
                Pose::at(Vector3::new(p[1].x, p[1].y, z)),
                w,
                accel,
            );
            accel = leg.end_accel_mps2();
        }
        let ci = pts[2];
        let from = Pose::at(Vector3::new(ci.x, ci.y, z));
        let window = Polygon::rectangle([-3.0, 3.0], [-3.0, 3.0]);
        let region = attainable_region(&robot, &from, &accel, z, w, &window, 1000.0).unwrap();
        let centre = -ci + c1 * (2.0 / 3.0);
        let expected: Vec<Vector2<f64>> = robot
            .cables
            .iter()
            .map(|c| centre + Vector2::new(c.base_m.x, c.base_m.y) * (4.0 / 3.0))
            .collect();
        assert_eq!(region.vertices.len(), 3, "{:?}", region.vertices);
        for e in &expected {
            let d = region
                .vertices
                .iter()
                .map(|v| (v - e).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(d < 1e-6, "vertex {e:?} missing (distance {d:e})");
        }
        assert_relative_eq!(
            region.area(),
            3.0 * 3f64.sqrt() / 4.0 * (4.0 * r / 3.0).powi(2),
            max_relative = 1e-6
        );
    }
}
