//! `trajectory.mcap`: a verified trajectory as a Foxglove recording, fed by
//! the verification's sample stream (any trajectory family).
//!
//! | topic | schema | rate |
//! |---|---|---|
//! | `/cables` | `cspr.CableSample`: tensions, lengths, speeds, accelerations, minimum-tension margin | every sample |
//! | `/tf` | `foxglove.FrameTransform`: `world → base` every second of log time ([`STATIC_PERIOD_S`]), `base → platform` | [`SCENE_RATE_HZ`] |
//! | `/robot` | `foxglove.SceneUpdate`: cables coloured by tension, platform | [`SCENE_RATE_HZ`] |
//! | `/workspace` | `foxglove.SceneUpdate`: anchors, axes, path, static workspace, markers; the tension colour key | once, at t = 0 |
//!
//! Log times are the wall-clock time of planning plus the trajectory time
//! (the trajectory's `t = 0` is when `cspr plan` ran); `/cables.t_s` is the
//! trajectory time. Chunks are zstd-compressed. The cables' colours span
//! the plan's own tension range (blue its lowest, red its highest, magenta
//! below the admissible minimum), shown by the colour key.

use crate::foxglove::{Channel, McapJson, McapWriteError, Time};
use crate::scene::{
    TensionScale, base_transform, platform_transform, robot_scene, static_scene, tension_key,
};
use crate::view::View;
use cspr_core::Robot;
use cspr_core::feasibility::Sample;
use std::io::{Seek, Write};

/// Rate of the 3-D scene and the platform transform [Hz]; numeric
/// channels keep the full sample rate.
pub const SCENE_RATE_HZ: f64 = 30.0;

/// Period of the static `world → base` transform [s]: a viewer that seeks
/// finds one within every second of log time.
pub const STATIC_PERIOD_S: f64 = 1.0;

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
    next_static_s: f64,
    /// Log time of the trajectory's `t = 0`.
    epoch: Time,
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
    /// `view`; cables are coloured on `scale`; the trajectory's `t = 0` is
    /// logged at `epoch`.
    pub fn start(
        out: W,
        robot: &Robot,
        view: &View,
        scale: TensionScale,
        epoch: Time,
    ) -> Result<Self, McapWriteError> {
        let mut mcap = McapJson::new(out)?;
        let cables = mcap.cable_channel(TOPIC_CABLES)?;
        let tf = mcap.transform_channel(TOPIC_TF)?;
        let scene = mcap.scene_channel(TOPIC_ROBOT)?;
        let workspace = mcap.scene_channel(TOPIC_WORKSPACE)?;
        mcap.log(workspace, epoch, &static_scene(robot, view, epoch))?;
        mcap.log(workspace, epoch, &tension_key(robot, &scale, epoch))?;
        Ok(Recording {
            mcap,
            robot: robot.clone(),
            scale,
            cables,
            tf,
            scene,
            next_scene_s: 0.0,
            next_static_s: 0.0,
            epoch,
            error: None,
        })
    }

    /// Log time of trajectory time `t_s`.
    fn time(&self, t_s: f64) -> Time {
        Time::from_nanos(self.epoch.nanos() + Time::from_seconds(t_s).nanos())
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
        let time = self.time(s.t_s);
        if s.t_s + 1e-9 >= self.next_static_s {
            self.next_static_s += STATIC_PERIOD_S;
            self.mcap
                .log(self.tf, time, &base_transform(&self.robot, time))?;
        }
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
