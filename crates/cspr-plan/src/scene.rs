//! The robot drawn for Foxglove's 3-D panel, from cspr-core values only (so
//! `cspr plan` and the real-time run log draw the same robot):
//!
//! - frames: `world` (display, z up) → `base` (the robot's fixed frame;
//!   rotated so gravity points down on screen, which stands the Ch. 3 plane,
//!   x down, upright) → `platform` (the moving frame, per sample);
//! - [`robot_scene`]: the cables as a line list coloured by tension (slack
//!   cables magenta) and the platform (attachment polygon, or a sphere for a
//!   point mass) with its axes;
//! - [`static_scene`]: anchors with their cable numbers, the base axes, the
//!   planned path, the static-workspace slices and the markers.

use crate::foxglove::{
    ArrowPrimitive, Color, FrameTransform, LinePrimitive, LineType, Point3, Pose, Quaternion,
    SceneEntity, SceneUpdate, SpherePrimitive, TextPrimitive, Time, TriangleListPrimitive,
};
use crate::view::View;
use cspr_core::kinematics::CableKinematics;
use cspr_core::{PlatformKind, Robot};
use nalgebra::{UnitQuaternion, Vector3};

/// Display frame (z up).
pub const WORLD_FRAME: &str = "world";
/// The robot's fixed frame.
pub const BASE_FRAME: &str = "base";
/// The moving platform frame.
pub const PLATFORM_FRAME: &str = "platform";

const ANCHOR: Color = Color::rgb(0.25, 0.25, 0.25);
const PATH: Color = Color::rgb(0.12, 0.47, 0.71);
const WORKSPACE: Color = Color::rgb(0.17, 0.63, 0.17);
const PLATFORM: Color = Color::rgb(0.55, 0.55, 0.6);
const SLACK: Color = Color::rgb(1.0, 0.0, 1.0);
const SINGULAR: Color = Color::rgb(0.5, 0.5, 0.5);

/// How cable tensions map to colours: blue at `low_n`, red at `high_n`,
/// magenta below `min_n` (slack or below the admissible minimum).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TensionScale {
    /// The admissible minimum: below it a cable is drawn magenta.
    pub min_n: f64,
    /// Tension drawn blue.
    pub low_n: f64,
    /// Tension drawn red.
    pub high_n: f64,
}

impl TensionScale {
    /// Blue at the lowest tension `lo_n` a plan reaches, red at its highest
    /// `hi_n`, so the colours spread over what the cables really carry;
    /// below the admissible `min_tension_n` magenta.
    pub fn for_range(min_tension_n: f64, lo_n: f64, hi_n: f64) -> TensionScale {
        if !(lo_n.is_finite() && hi_n.is_finite()) {
            return TensionScale {
                min_n: min_tension_n,
                low_n: min_tension_n,
                high_n: min_tension_n + 1.0,
            };
        }
        let low_n = lo_n.max(min_tension_n);
        TensionScale {
            min_n: min_tension_n,
            low_n,
            high_n: hi_n.max(low_n + 1e-6 * (1.0 + low_n.abs())),
        }
    }

    /// The admissible range of `robot`; without a tension limit the top of
    /// the scale is `2 m |g|` (twice the platform's weight).
    pub fn for_robot(robot: &Robot, min_tension_n: f64) -> TensionScale {
        let max_n = if robot.max_tension_n.is_finite() {
            robot.max_tension_n
        } else {
            2.0 * robot.mass_kg * robot.gravity_mps2.norm()
        };
        TensionScale {
            min_n: min_tension_n,
            low_n: min_tension_n,
            high_n: max_n.max(min_tension_n + 1e-9),
        }
    }

    pub fn color(&self, tension_n: f64) -> Color {
        if tension_n < self.min_n {
            return SLACK;
        }
        let r = ((tension_n - self.low_n) / (self.high_n - self.low_n)).clamp(0.0, 1.0);
        Color::rgb(
            0.1 + 0.85 * r,
            0.45 * (1.0 - r) + 0.1,
            0.95 * (1.0 - r) + 0.05,
        )
    }
}

fn rgb8((r, g, b): (u8, u8, u8)) -> Color {
    Color::rgb(r as f64 / 255.0, g as f64 / 255.0, b as f64 / 255.0)
}

/// Rotation `world ← base` that draws gravity as −z: the identity for
/// z-up robots, a quarter turn for the planar robot's x-down plane.
pub fn display_rotation(robot: &Robot) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&robot.down(), &-Vector3::z()).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    })
}

/// The static transform `world → base`.
pub fn base_transform(robot: &Robot, time: Time) -> FrameTransform {
    FrameTransform {
        timestamp: time,
        parent_frame_id: WORLD_FRAME.into(),
        child_frame_id: BASE_FRAME.into(),
        translation: Vector3::zeros().into(),
        rotation: display_rotation(robot).into(),
    }
}

/// The platform pose as the transform `base → platform`.
pub fn platform_transform(pose: &cspr_core::Pose, time: Time) -> FrameTransform {
    FrameTransform {
        timestamp: time,
        parent_frame_id: BASE_FRAME.into(),
        child_frame_id: PLATFORM_FRAME.into(),
        translation: pose.position_m.into(),
        rotation: pose.orientation.into(),
    }
}

/// Three arrows along the frame's x (red), y (green), z (blue) axes.
fn axes(length_m: f64) -> Vec<ArrowPrimitive> {
    let turn = |axis: &nalgebra::Unit<Vector3<f64>>, a: f64| -> Quaternion {
        UnitQuaternion::from_axis_angle(axis, a).into()
    };
    let rotations = [
        (Quaternion::default(), Color::rgb(0.9, 0.1, 0.1)),
        (
            turn(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2),
            Color::rgb(0.1, 0.7, 0.1),
        ),
        (
            turn(&Vector3::y_axis(), -std::f64::consts::FRAC_PI_2),
            Color::rgb(0.1, 0.2, 0.9),
        ),
    ];
    rotations
        .into_iter()
        .map(|(orientation, color)| ArrowPrimitive {
            pose: Pose {
                position: Vector3::zeros().into(),
                orientation,
            },
            shaft_length: 0.8 * length_m,
            shaft_diameter: 0.05 * length_m,
            head_length: 0.2 * length_m,
            head_diameter: 0.12 * length_m,
            color,
        })
        .collect()
}

/// The cables and the platform at one sample. `tension_n` is `None` where
/// the structure matrix is singular (cables drawn grey).
pub fn robot_scene(
    robot: &Robot,
    position_m: &Vector3<f64>,
    kin: &CableKinematics,
    tension_n: Option<&[f64]>,
    scale: &TensionScale,
    time: Time,
) -> SceneUpdate {
    let mut cables = SceneEntity::new(time, BASE_FRAME, "cables");
    let mut line = LinePrimitive::new(LineType::List, Vec::new(), 3.0, SINGULAR);
    for (j, c) in robot.cables.iter().enumerate() {
        let color = tension_n.map_or(SINGULAR, |f| scale.color(f[j]));
        let attach = position_m + kin.attach_world_m[j];
        let from = attach - kin.rho_m(j);
        if c.pulley.is_some() {
            // Over a pulley: the entry point to the exit point (the chord
            // of the wrapped arc), then the free segment.
            line.points.push(c.base_m.into());
            line.points.push(from.into());
            line.colors.extend([color, color]);
        }
        line.points.push(from.into());
        line.points.push(attach.into());
        line.colors.extend([color, color]);
    }
    cables.lines.push(line);

    let mut platform = SceneEntity::new(time, PLATFORM_FRAME, "platform");
    platform.frame_locked = true;
    // Platform size: the farthest attachment from the centre of mass.
    let r = robot
        .cables
        .iter()
        .map(|c| c.attach_m.norm())
        .fold(0.0, f64::max)
        .max(0.05);
    if robot.kind == PlatformKind::PointMass {
        platform
            .spheres
            .push(SpherePrimitive::new(Vector3::zeros(), 0.06, PLATFORM));
    } else {
        let outline = attachment_polygon(robot);
        if outline.len() >= 3 {
            let mut tri = TriangleListPrimitive {
                pose: Pose::default(),
                points: Vec::new(),
                color: PLATFORM.with_alpha(0.6),
                colors: Vec::new(),
                indices: Vec::new(),
            };
            for k in 1..outline.len() - 1 {
                tri.points
                    .extend([outline[0], outline[k], outline[k + 1]].map(Point3::from));
            }
            platform.triangles.push(tri);
        }
        platform.lines.push(LinePrimitive::new(
            LineType::Loop,
            outline.into_iter().map(Point3::from).collect(),
            2.0,
            PLATFORM,
        ));
        platform
            .spheres
            .push(SpherePrimitive::new(Vector3::zeros(), 0.2 * r, PLATFORM));
        platform.arrows = axes(r);
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![cables, platform],
    }
}

/// The distinct attachment points in the platform frame, ordered by angle
/// about their centroid in the platform's xy-plane (the plane of the
/// Ch. 3 platform and of the Table 4.1 triangle).
fn attachment_polygon(robot: &Robot) -> Vec<Vector3<f64>> {
    let mut pts: Vec<Vector3<f64>> = Vec::new();
    for c in &robot.cables {
        if pts.iter().all(|p| (p - c.attach_m).norm() > 1e-9) {
            pts.push(c.attach_m);
        }
    }
    let c = pts.iter().sum::<Vector3<f64>>() / pts.len().max(1) as f64;
    pts.sort_by(|a, b| {
        let (a, b) = (a - c, b - c);
        a.y.atan2(a.x).total_cmp(&b.y.atan2(b.x))
    });
    pts
}

/// Steps of the colour key's bar.
const KEY_STEPS: usize = 9;

/// The colour key of the cable tensions: a bar of `KEY_STEPS` spheres
/// beside the anchors, from the scale's blue (bottom, its lowest tension)
/// to red (top, its highest), labelled in newtons, and the magenta of a
/// slack cable.
pub fn tension_key(robot: &Robot, scale: &TensionScale, time: Time) -> SceneUpdate {
    let up = -robot.down();
    let n = robot.cables.len().max(1) as f64;
    let centroid = robot.cables.iter().map(|c| c.base_m).sum::<Vector3<f64>>() / n;
    let span = robot
        .cables
        .iter()
        .map(|c| (c.base_m - centroid).norm())
        .fold(0.0, f64::max)
        .max(0.5);
    // Beside the frame, horizontally: the first axis not along gravity.
    let side = [Vector3::x(), Vector3::y()]
        .into_iter()
        .map(|a| a - up * a.dot(&up))
        .find(|a| a.norm() > 0.5)
        .map_or(Vector3::x(), |a| a.normalize());
    let height = 0.8 * span;
    let foot = centroid + side * 1.4 * span - up * height;
    let mut key = SceneEntity::new(time, BASE_FRAME, "tension_key");
    for k in 0..KEY_STEPS {
        let f = k as f64 / (KEY_STEPS - 1) as f64;
        let tension = scale.low_n + f * (scale.high_n - scale.low_n);
        key.spheres.push(SpherePrimitive::new(
            foot + up * (f * height),
            0.07 * span,
            scale.color(tension),
        ));
    }
    let label = |at: Vector3<f64>, text: String| TextPrimitive::label(at, text, 13.0, ANCHOR);
    let right = side * 0.1 * span;
    key.texts
        .push(label(foot + right, format!("{:.3} N", scale.low_n)));
    key.texts.push(label(
        foot + up * height + right,
        format!("{:.3} N", scale.high_n),
    ));
    key.texts.push(label(
        foot + up * (height + 0.15 * span),
        "cable tension".into(),
    ));
    key.spheres.push(SpherePrimitive::new(
        foot - up * (0.2 * span),
        0.07 * span,
        SLACK,
    ));
    key.texts.push(label(
        foot - up * (0.2 * span) + right,
        format!("below the minimum {:.3} N", scale.min_n),
    ));
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![key],
    }
}

/// What does not move: anchors, base axes, the planned path, the static
/// workspace slices (each slice a loop, joined by vertical edges) and the
/// markers with their labels.
pub fn static_scene(robot: &Robot, view: &View, time: Time) -> SceneUpdate {
    let mut anchors = SceneEntity::new(time, BASE_FRAME, "anchors");
    let span = robot
        .cables
        .iter()
        .map(|c| c.base_m.norm())
        .fold(0.0, f64::max)
        .max(0.5);
    let up = -robot.down();
    for (j, c) in robot.cables.iter().enumerate() {
        anchors
            .spheres
            .push(SpherePrimitive::new(c.base_m, 0.03 * span, ANCHOR));
        anchors.texts.push(TextPrimitive::label(
            c.base_m + up * 0.06 * span,
            format!("B{}", j + 1),
            14.0,
            ANCHOR,
        ));
    }
    anchors.arrows = axes(0.25 * span);

    let mut path = SceneEntity::new(time, BASE_FRAME, "path");
    path.lines.push(LinePrimitive::new(
        LineType::Strip,
        view.path_m.iter().copied().map(Point3::from).collect(),
        1.5,
        PATH,
    ));

    let mut workspace = SceneEntity::new(time, BASE_FRAME, "static_workspace");
    for s in &view.workspace {
        workspace.lines.push(LinePrimitive::new(
            LineType::Loop,
            s.boundary_m.iter().copied().map(Point3::from).collect(),
            1.5,
            WORKSPACE,
        ));
    }
    for pair in view.workspace.windows(2) {
        let (a, b) = (&pair[0].boundary_m, &pair[1].boundary_m);
        let step = (a.len() / 12).max(1);
        let points = (0..a.len().min(b.len()))
            .step_by(step)
            .flat_map(|k| [Point3::from(a[k]), Point3::from(b[k])])
            .collect();
        workspace.lines.push(LinePrimitive::new(
            LineType::List,
            points,
            1.0,
            WORKSPACE.with_alpha(0.6),
        ));
    }
    workspace.metadata.push(crate::foxglove::KeyValuePair {
        key: "orientation".into(),
        value: "slices traced at the trajectory's starting orientation".into(),
    });

    let mut markers = SceneEntity::new(time, BASE_FRAME, "markers");
    for m in &view.markers {
        let color = rgb8(m.kind.rgb());
        markers
            .spheres
            .push(SpherePrimitive::new(m.position_m, 0.02 * span, color));
        markers.texts.push(TextPrimitive::label(
            m.position_m + up * 0.04 * span,
            m.label.clone(),
            12.0,
            color,
        ));
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![anchors, path, workspace, markers],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cspr_core::kinematics::cable_kinematics;
    use cspr_core::{Motion, Pose};

    /// The cable lines run from each anchor `b_j` to the attachment
    /// `p + Q a_j`, and the platform frame sits at the pose.
    #[test]
    fn cables_join_anchors_to_attachments() {
        let robot = Robot::laval_6dof(0.035);
        let pose = Pose {
            position_m: Vector3::new(0.1, -0.2, -1.3),
            orientation: UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3),
        };
        let kin = cable_kinematics(&robot, &Motion::rest(pose));
        let scale = TensionScale::for_robot(&robot, 0.0);
        let f = [1.0, 2.0, -0.5, 3.0, 4.0, 5.0];
        let scene = robot_scene(
            &robot,
            &pose.position_m,
            &kin,
            Some(&f),
            &scale,
            Time::default(),
        );
        let line = &scene.entities[0].lines[0];
        assert_eq!(line.points.len(), 2 * robot.cables.len());
        for (j, c) in robot.cables.iter().enumerate() {
            let a = pose.position_m + pose.orientation * c.attach_m;
            let (p0, p1) = (line.points[2 * j], line.points[2 * j + 1]);
            assert!((Vector3::new(p0.x, p0.y, p0.z) - c.base_m).norm() < 1e-12);
            assert!((Vector3::new(p1.x, p1.y, p1.z) - a).norm() < 1e-12);
        }
        // Cable 3 is slack: magenta; the others on the blue→red scale.
        assert_eq!(line.colors[4], SLACK);
        assert_ne!(line.colors[0], SLACK);
        let tf = platform_transform(&pose, Time::default());
        assert_eq!(tf.child_frame_id, PLATFORM_FRAME);
        assert_eq!(tf.translation, pose.position_m.into());
    }

    /// The planar robot's plane (x down) is stood upright: gravity → −z.
    #[test]
    fn display_rotation_points_gravity_down() {
        for robot in [Robot::laval_3dof(), Robot::laval_planar(1.0)] {
            let down = display_rotation(&robot) * robot.down();
            assert!((down + Vector3::z()).norm() < 1e-12, "{down:?}");
        }
    }
}
