//! `trajectory.mcap`: a verified trajectory as a Foxglove recording, fed by
//! the verification's sample stream (any trajectory family).
//!
//! | topic | schema | rate |
//! |---|---|---|
//! | `/cables` | `cspr.CableSample`: tensions, lengths, speeds, accelerations, minimum-tension margin | every sample |
//! | `/tf` | `foxglove.FrameTransform`: `world → base` once, `base → platform` | [`SCENE_RATE_HZ`] |
//! | `/robot` | `foxglove.SceneUpdate`: cables coloured by tension, platform | [`SCENE_RATE_HZ`] |
//! | `/workspace` | `foxglove.SceneUpdate`: anchors, axes, path, static workspace, markers | once, at t = 0 |
//!
//! Log times are the trajectory time (t = 0 at the start).

use crate::foxglove::{Channel, McapJson, McapWriteError, Time};
use crate::scene::{TensionScale, base_transform, platform_transform, robot_scene, static_scene};
use crate::view::View;
use cspr_core::Robot;
use cspr_core::feasibility::Sample;
use std::io::{Seek, Write};

/// Rate of the 3-D scene and the platform transform [Hz]; numeric
/// channels keep the full sample rate.
pub const SCENE_RATE_HZ: f64 = 30.0;

pub const TOPIC_CABLES: &str = "/cables";
pub const TOPIC_TF: &str = "/tf";
pub const TOPIC_ROBOT: &str = "/robot";
pub const TOPIC_WORKSPACE: &str = "/workspace";

/// An MCAP recording being written into `W` (a file, a `Cursor`).
pub struct Recording<W: Write + Seek> {
    mcap: McapJson<W>,
    robot: Robot,
    scale: TensionScale,
    cables: Channel,
    tf: Channel,
    scene: Channel,
    next_scene_s: f64,
    /// The first write error (the sample callback cannot return one).
    error: Option<McapWriteError>,
}

impl<W: Write + Seek> std::fmt::Debug for Recording<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recording")
            .field("next_scene_s", &self.next_scene_s)
            .finish_non_exhaustive()
    }
}

impl<W: Write + Seek> Recording<W> {
    /// Start a recording of `robot` into `out` with the overlays of
    /// `view`; tensions below `min_tension_n` count as slack.
    pub fn start(
        out: W,
        robot: &Robot,
        view: &View,
        min_tension_n: f64,
    ) -> Result<Self, McapWriteError> {
        let mut mcap = McapJson::new(out)?;
        let cables = mcap.cable_channel(TOPIC_CABLES)?;
        let tf = mcap.transform_channel(TOPIC_TF)?;
        let scene = mcap.scene_channel(TOPIC_ROBOT)?;
        let workspace = mcap.scene_channel(TOPIC_WORKSPACE)?;
        let t0 = Time::default();
        mcap.log(tf, t0, &base_transform(robot, t0))?;
        mcap.log(workspace, t0, &static_scene(robot, view, t0))?;
        Ok(Recording {
            mcap,
            robot: robot.clone(),
            scale: TensionScale::for_robot(robot, min_tension_n),
            cables,
            tf,
            scene,
            next_scene_s: 0.0,
            error: None,
        })
    }

    /// Record one verification sample (pass it to `verify`'s `on_sample`).
    pub fn record(&mut self, s: &Sample) {
        if self.error.is_none()
            && let Err(e) = self.try_record(s)
        {
            self.error = Some(e);
        }
    }

    fn try_record(&mut self, s: &Sample) -> Result<(), McapWriteError> {
        let time = Time::from_seconds(s.t_s);
        let n = s.kin.n;
        let tension = s.tensions.map(|t| t.tension_n[..n].to_vec());
        let min = s.tensions.map(|t| t.min());
        let msg = crate::foxglove::CableSample {
            timestamp: time,
            t_s: s.t_s,
            tension_n: tension.clone().unwrap_or_default(),
            length_m: s.kin.length_m[..n].to_vec(),
            speed_mps: s.kin.rate_mps[..n].to_vec(),
            accel_mps2: s.kin.accel_mps2[..n].to_vec(),
            min_tension_margin_n: min.map(|(_, f)| f - self.scale.min_n),
            min_cable: min.map(|(j, _)| j as u32 + 1),
            outside_static_workspace: s.outside_static_workspace,
        };
        self.mcap.log(self.cables, time, &msg)?;
        if s.t_s + 1e-9 >= self.next_scene_s {
            self.next_scene_s += 1.0 / SCENE_RATE_HZ;
            self.mcap
                .log(self.tf, time, &platform_transform(&s.motion.pose, time))?;
            let scene = robot_scene(
                &self.robot,
                &s.motion.pose.position_m,
                &s.kin,
                tension.as_deref(),
                &self.scale,
                time,
            );
            self.mcap.log(self.scene, time, &scene)?;
        }
        Ok(())
    }

    /// Write the summary and index; returns the writer.
    pub fn finish(self) -> Result<W, McapWriteError> {
        if let Some(e) = self.error {
            return Err(e);
        }
        self.mcap.finish()
    }
}
