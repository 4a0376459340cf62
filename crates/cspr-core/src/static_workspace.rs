//! The static workspace: the poses the platform can hold at rest with every
//! cable in tension (Sec. 2.3.2: the region where all equivalent stiffnesses
//! `k_j > 0`, Riechel and Ebert-Uphoff 2004). Used to draw the workspace
//! that dynamic trajectories leave. For a redundant robot a pose holds when
//! some distribution does (exactly: [`crate::dynamics::holds_statically`]).
//! A fully constrained frame may hold every pose inside it: its static
//! workspace then has no "outside" to leave.
//!
//! The region is traced on a plane by rays from an interior point, each ray
//! cut at the boundary by bisection on [`is_statically_feasible`]. This is
//! exact for star-shaped slices (the point-mass workspace is the prism under
//! the anchors when they share a height, and convex in general); for a
//! 6-DOF platform at a fixed orientation it is a sampled slice.

use crate::dynamics::is_statically_feasible;
use crate::motion::Pose;
use crate::robot::{PlatformKind, Robot};
use nalgebra::{UnitQuaternion, Vector3};

const BISECTIONS: usize = 40;

/// Whether the platform can be held at rest at `p` with every tension ≥ 0.
fn holds_at_rest(robot: &Robot, orientation: &UnitQuaternion<f64>, p: &Vector3<f64>) -> bool {
    is_statically_feasible(
        robot,
        &Pose {
            position_m: *p,
            orientation: *orientation,
        },
        0.0,
    )
}

/// Boundary points of the static workspace at `orientation` in the plane
/// through `center` spanned by the orthonormal `u`, `v`, one per ray
/// (`rays` evenly spaced angles), each at most `max_radius_m` from
/// `center`. `None` if `center` itself is outside the static workspace.
pub fn slice(
    robot: &Robot,
    orientation: &UnitQuaternion<f64>,
    center: &Vector3<f64>,
    (u, v): (&Vector3<f64>, &Vector3<f64>),
    rays: usize,
    max_radius_m: f64,
) -> Option<Vec<Vector3<f64>>> {
    let inside = |p: Vector3<f64>| holds_at_rest(robot, orientation, &p);
    if !inside(*center) {
        return None;
    }
    let points = (0..rays)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / rays as f64;
            let dir = u * a.cos() + v * a.sin();
            let (mut lo, mut hi) = (0.0, max_radius_m);
            if inside(center + dir * hi) {
                return center + dir * hi;
            }
            for _ in 0..BISECTIONS {
                let mid = 0.5 * (lo + hi);
                if inside(center + dir * mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            center + dir * lo
        })
        .collect();
    Some(points)
}

/// Two orthonormal vectors spanning the plane of the workspace slices:
/// horizontal (perpendicular to gravity) for spatial robots, the motion
/// plane (`x`, `y`) for planar ones.
pub fn slice_plane(robot: &Robot) -> (Vector3<f64>, Vector3<f64>) {
    if robot.kind == PlatformKind::Planar {
        return (Vector3::x(), Vector3::y());
    }
    // The unit circle about gravity spans the horizontal plane.
    crate::trajectory::periodic::circle(&robot.down(), 1.0)
}

/// A point to trace a slice from: the first of `candidates` inside the
/// static workspace, else the anchors' centroid moved onto the slice plane
/// through `candidates[0]`.
pub fn interior_point(
    robot: &Robot,
    orientation: &UnitQuaternion<f64>,
    candidates: &[Vector3<f64>],
) -> Option<Vector3<f64>> {
    let inside = |p: &Vector3<f64>| holds_at_rest(robot, orientation, p);
    if let Some(p) = candidates.iter().find(|p| inside(p)) {
        return Some(*p);
    }
    let first = candidates.first()?;
    let n = robot.cables.len() as f64;
    let centroid = robot.cables.iter().map(|c| c.base_m).sum::<Vector3<f64>>() / n;
    let p = if robot.kind == PlatformKind::Planar {
        // The planar workspace is one plane: go below the anchors' centroid.
        centroid + robot.down() * (first - centroid).dot(&robot.down()).abs()
    } else {
        let down = robot.down();
        centroid + down * (first - centroid).dot(&down)
    };
    inside(&p).then_some(p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Anchors at one height: every slice is the anchors' triangle (the
    /// prism of Sec. 2.3.2), so each boundary point lies on a triangle edge.
    #[test]
    fn point_mass_slice_is_the_anchor_triangle() {
        let r = Robot::laval_3dof();
        let (u, v) = slice_plane(&r);
        let c = Vector3::new(0.0, 0.0, -1.2);
        let pts = slice(&r, &UnitQuaternion::identity(), &c, (&u, &v), 36, 5.0).unwrap();
        let b: Vec<Vector3<f64>> = r.cables.iter().map(|c| c.base_m).collect();
        for p in &pts {
            assert_relative_eq!(p.z, -1.2, epsilon = 1e-12);
            // Distance to the nearest edge of the anchor triangle (in xy).
            let d = (0..3)
                .map(|i| {
                    let (a, e) = (b[i].xy(), b[(i + 1) % 3].xy());
                    let t = ((p.xy() - a).dot(&(e - a)) / (e - a).norm_squared()).clamp(0.0, 1.0);
                    (p.xy() - (a + (e - a) * t)).norm()
                })
                .fold(f64::INFINITY, f64::min);
            assert!(d < 1e-6, "boundary point {p:?} is {d} m off the triangle");
        }
    }

    #[test]
    fn outside_center_gives_none() {
        let r = Robot::laval_3dof();
        let (u, v) = slice_plane(&r);
        let c = Vector3::new(5.0, 0.0, -1.2);
        assert!(slice(&r, &UnitQuaternion::identity(), &c, (&u, &v), 8, 1.0).is_none());
        let p = interior_point(&r, &UnitQuaternion::identity(), &[c]).unwrap();
        assert_relative_eq!(p.z, -1.2, epsilon = 1e-12);
    }
}
