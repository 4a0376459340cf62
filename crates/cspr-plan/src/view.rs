//! What every picture of a result shows besides the samples themselves:
//! the planned path, slices of the static workspace, and markers (targets,
//! inserted intermediate points, transition starts and arrivals). Built
//! once per result and shared by the MCAP scene ([`crate::scene`]) and the
//! SVG plots ([`crate::plots`]), so both show the same thing. Family
//! agnostic: any [`Trajectory`] plus whatever markers its planner produced.

use cspr_core::Robot;
use cspr_core::static_workspace::{interior_point, slice, slice_plane};
use cspr_core::trajectory::Trajectory;
use nalgebra::{UnitQuaternion, Vector3};

/// Samples of the path drawn per second of trajectory (capped in total).
const PATH_RATE_HZ: f64 = 200.0;
const PATH_MAX_POINTS: usize = 20_000;
/// Rays per static-workspace slice.
const SLICE_RAYS: usize = 96;

/// The kind of a marked point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkerKind {
    /// A target point of a point-to-point trajectory.
    Target,
    /// An intermediate point inserted because a target was not attainable.
    Intermediate,
    /// A swing point of a chain that pumps the platform out to a target no
    /// single inserted point reaches (`crate::swing`).
    Swing,
    /// Where a transition leaves its source trajectory.
    TransitionStart,
    /// Where a transition arrives on its goal trajectory.
    TransitionArrival,
    /// The point a region is computed from (`cspr region --after N`).
    Previous,
}

impl MarkerKind {
    /// Legend text.
    pub fn name(self) -> &'static str {
        match self {
            MarkerKind::Target => "target",
            MarkerKind::Intermediate => "inserted point",
            MarkerKind::Swing => "swing point",
            MarkerKind::TransitionStart => "transition start",
            MarkerKind::TransitionArrival => "transition arrival",
            MarkerKind::Previous => "previous point",
        }
    }

    /// RGB colour, the same in plots and in Foxglove.
    pub fn rgb(self) -> (u8, u8, u8) {
        match self {
            MarkerKind::Target => (214, 39, 40),
            MarkerKind::Intermediate => (255, 127, 14),
            MarkerKind::Swing => (44, 160, 44),
            MarkerKind::TransitionStart => (148, 103, 189),
            MarkerKind::TransitionArrival => (23, 190, 207),
            MarkerKind::Previous => (40, 40, 160),
        }
    }
}

/// A marked point of a result.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    pub kind: MarkerKind,
    pub position_m: Vector3<f64>,
    /// When the trajectory passes it, if it does.
    pub t_s: Option<f64>,
    /// Short label, e.g. `P2`.
    pub label: String,
}

/// One slice of the static workspace: its boundary and where it lies along
/// gravity (the height below the anchors' plane is `−height_m` for z-up robots).
#[derive(Debug, Clone, PartialEq)]
pub struct WorkspaceSlice {
    /// Position along `−down` [m] (the z coordinate for z-up robots).
    pub height_m: f64,
    pub boundary_m: Vec<Vector3<f64>>,
}

/// The overlays of one result.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// Platform positions along the trajectory (fixed frame).
    pub path_m: Vec<Vector3<f64>>,
    /// Static-workspace slices at the orientation the trajectory starts
    /// with: at the lowest, middle and highest point of the path for
    /// spatial robots, the motion plane for planar ones.
    pub workspace: Vec<WorkspaceSlice>,
    /// Slices at the same orientation over the whole height a side view
    /// shows, from the anchors to below the path (spatial robots; empty
    /// for planar ones), so the static workspace's outline is drawn where
    /// the path is not too.
    pub profile: Vec<WorkspaceSlice>,
    /// The orientation the slices are traced at.
    pub slice_orientation: UnitQuaternion<f64>,
    pub markers: Vec<Marker>,
}

impl View {
    /// Sample the path of `traj` and trace the static workspace around it.
    pub fn new(robot: &Robot, traj: &dyn Trajectory, markers: Vec<Marker>) -> View {
        let duration = traj.duration_s();
        let n = ((duration * PATH_RATE_HZ).ceil() as usize).clamp(2, PATH_MAX_POINTS);
        let path_m: Vec<Vector3<f64>> = (0..=n)
            .map(|i| traj.motion(duration * i as f64 / n as f64).pose.position_m)
            .collect();
        let orientation = traj.motion(0.0).pose.orientation;
        let workspace = workspace_slices(robot, &orientation, &path_m, None);
        let profile = if robot.kind == cspr_core::PlatformKind::Planar {
            Vec::new()
        } else {
            workspace_slices(robot, &orientation, &path_m, Some(PROFILE_SLICES))
        };
        View {
            path_m,
            workspace,
            profile,
            slice_orientation: orientation,
            markers,
        }
    }
}

/// Slices in [`View::profile`].
const PROFILE_SLICES: usize = 24;

/// Static-workspace slices around `path` (see [`View::workspace`]); with
/// `profile: Some(n)`, `n` slices from the highest anchor to below the
/// path's lowest point instead (see [`View::profile`]).
pub fn workspace_slices(
    robot: &Robot,
    orientation: &UnitQuaternion<f64>,
    path: &[Vector3<f64>],
    profile: Option<usize>,
) -> Vec<WorkspaceSlice> {
    let up = -robot.down();
    let plane = slice_plane(robot);
    let n = robot.cables.len() as f64;
    let centroid = robot.cables.iter().map(|c| c.base_m).sum::<Vector3<f64>>() / n;
    let span = robot
        .cables
        .iter()
        .map(|c| (c.base_m - centroid).norm())
        .fold(0.0, f64::max);
    let mean = path.iter().sum::<Vector3<f64>>() / path.len().max(1) as f64;
    let reach = path.iter().map(|p| (p - mean).norm()).fold(0.0, f64::max);
    let max_radius = 3.0 * span + 2.0 * reach + 1.0;
    let heights: Vec<f64> = if let Some(n) = profile {
        let top = robot
            .cables
            .iter()
            .map(|c| c.base_m.dot(&up))
            .fold(f64::NEG_INFINITY, f64::max);
        let low = path.iter().map(|p| p.dot(&up)).fold(top, f64::min);
        let bottom = low - 0.1 * (top - low).max(0.1);
        (0..n)
            .map(|k| top + (bottom - top) * k as f64 / (n - 1) as f64)
            .collect()
    } else if robot.kind == cspr_core::PlatformKind::Planar {
        vec![mean.dot(&up)]
    } else {
        let (lo, hi) = path
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.dot(&up)), hi.max(p.dot(&up)))
            });
        if hi - lo < 1e-2 {
            vec![0.5 * (lo + hi)]
        } else {
            vec![lo, 0.5 * (lo + hi), hi]
        }
    };
    heights
        .into_iter()
        .filter_map(|h| {
            let on_plane = |p: Vector3<f64>| p + up * (h - p.dot(&up));
            let candidates = if robot.kind == cspr_core::PlatformKind::Planar {
                vec![mean]
            } else {
                vec![on_plane(centroid), on_plane(mean)]
            };
            let c = interior_point(robot, orientation, &candidates)?;
            let boundary_m = slice(
                robot,
                orientation,
                &c,
                (&plane.0, &plane.1),
                SLICE_RAYS,
                max_radius,
            )?;
            Some(WorkspaceSlice {
                height_m: h,
                boundary_m,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use cspr_core::trajectory::Periodic;

    #[test]
    fn view_of_a_circle_has_path_and_three_slices() {
        let r = Robot::laval_3dof();
        let (c, s) = cspr_core::trajectory::periodic::circle(&Vector3::z(), 0.8);
        let traj = Periodic {
            center_m: Vector3::new(0.0, 0.0, -1.2),
            cos_m: c + Vector3::new(0.0, 0.0, 0.3),
            sin_m: s,
            omega_rps: 2.0,
            cycles: 1.0,
            orientation: UnitQuaternion::identity(),
        };
        let v = View::new(&r, &traj, vec![]);
        assert!(v.path_m.len() > 100);
        assert_eq!(v.workspace.len(), 3);
        for w in &v.workspace {
            assert_eq!(w.boundary_m.len(), SLICE_RAYS);
            assert!(w.boundary_m.iter().all(|p| (p.z - w.height_m).abs() < 1e-9));
        }
    }
}
