//! Foxglove-ready MCAP, sans file IO: the well-known Foxglove JSON schemas
//! (`foxglove.SceneUpdate`, `foxglove.FrameTransform`), typed messages that
//! serialize exactly as those schemas say (enums as integers, times as
//! `{sec, nsec}`), and [`McapJson`], a writer that registers JSON channels
//! and logs messages into any `Write + Seek`.
//!
//! Used by `cspr plan` (`trajectory.mcap`, see [`crate::recording`]) and by
//! the real-time runner's log. The robot drawing itself lives in
//! [`crate::scene`].

use serde::Serialize;
use serde_json::json;
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use thiserror::Error;

/// Schema encoding of every channel cspr writes.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// Message encoding of every channel cspr writes.
pub const MESSAGE_ENCODING: &str = "json";

/// Name of the Foxglove scene schema.
pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";
/// Name of the Foxglove transform schema.
pub const FRAME_TRANSFORM: &str = "foxglove.FrameTransform";
/// Name of cspr's plot-friendly cable channel schema ([`CableSample`]).
pub const CABLE_SAMPLE: &str = "cspr.CableSample";

/// The official `foxglove.SceneUpdate` JSON schema (`@foxglove/schemas` 2.1.0).
pub const SCENE_UPDATE_SCHEMA: &str = include_str!("../schemas/foxglove.SceneUpdate.json");
/// The official `foxglove.FrameTransform` JSON schema (`@foxglove/schemas` 2.1.0).
pub const FRAME_TRANSFORM_SCHEMA: &str = include_str!("../schemas/foxglove.FrameTransform.json");

/// A failure while writing an MCAP file.
#[derive(Debug, Error)]
pub enum McapWriteError {
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    #[error("encoding a message: {0}")]
    Json(#[from] serde_json::Error),
}

// ------------------------------------------------------------------ times

/// A Foxglove time `{sec, nsec}` (also used for durations ≥ 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default, Serialize)]
pub struct Time {
    pub sec: u32,
    pub nsec: u32,
}

impl Time {
    /// The time `t_s` seconds after the epoch of the log (negative → 0).
    pub fn from_seconds(t_s: f64) -> Time {
        Time::from_nanos((t_s.max(0.0) * 1e9).round() as u64)
    }

    pub fn from_nanos(ns: u64) -> Time {
        Time {
            sec: (ns / 1_000_000_000) as u32,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }

    /// Nanoseconds, the MCAP `log_time` unit.
    pub fn nanos(self) -> u64 {
        self.sec as u64 * 1_000_000_000 + self.nsec as u64
    }
}

// --------------------------------------------------------------- geometry

/// `foxglove.Vector3` (also `foxglove.Point3`, same fields).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `foxglove.Point3`.
pub type Point3 = Vector3;

impl From<nalgebra::Vector3<f64>> for Vector3 {
    fn from(v: nalgebra::Vector3<f64>) -> Self {
        Vector3 {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

/// `foxglove.Quaternion` (note the `x, y, z, w` field names).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

impl From<nalgebra::UnitQuaternion<f64>> for Quaternion {
    fn from(q: nalgebra::UnitQuaternion<f64>) -> Self {
        Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        }
    }
}

/// `foxglove.Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Pose {
    pub position: Vector3,
    pub orientation: Quaternion,
}

impl Pose {
    /// A pose at `p` with the identity orientation.
    pub fn at(p: impl Into<Vector3>) -> Pose {
        Pose {
            position: p.into(),
            orientation: Quaternion::default(),
        }
    }
}

/// `foxglove.Color`, components in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Color {
    pub r: f64,
    pub g: f64,
    pub b: f64,
    pub a: f64,
}

impl Color {
    pub const fn rgb(r: f64, g: f64, b: f64) -> Color {
        Color { r, g, b, a: 1.0 }
    }

    pub const fn with_alpha(self, a: f64) -> Color {
        Color { a, ..self }
    }
}

// ------------------------------------------------------------- primitives

/// `foxglove.LineType`, serialized as its integer value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineType {
    /// 0-1, 1-2, …
    Strip = 0,
    /// 0-1, …, (n−1)-0
    Loop = 1,
    /// 0-1, 2-3, …
    List = 2,
}

impl Serialize for LineType {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(*self as u8)
    }
}

/// `foxglove.LinePrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinePrimitive {
    #[serde(rename = "type")]
    pub kind: LineType,
    pub pose: Pose,
    /// Width in pixels when `scale_invariant`, else in metres.
    pub thickness: f64,
    pub scale_invariant: bool,
    pub points: Vec<Point3>,
    pub color: Color,
    /// Per-point colours (empty: `color` for all).
    pub colors: Vec<Color>,
    pub indices: Vec<u32>,
}

impl LinePrimitive {
    /// A line of `kind` through world points, `thickness_px` pixels wide.
    pub fn new(kind: LineType, points: Vec<Point3>, thickness_px: f64, color: Color) -> Self {
        LinePrimitive {
            kind,
            pose: Pose::default(),
            thickness: thickness_px,
            scale_invariant: true,
            points,
            color,
            colors: Vec::new(),
            indices: Vec::new(),
        }
    }
}

/// `foxglove.SpherePrimitive` (`size` is the diameter along each axis).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpherePrimitive {
    pub pose: Pose,
    pub size: Vector3,
    pub color: Color,
}

impl SpherePrimitive {
    pub fn new(center: impl Into<Vector3>, diameter_m: f64, color: Color) -> Self {
        SpherePrimitive {
            pose: Pose::at(center),
            size: Vector3 {
                x: diameter_m,
                y: diameter_m,
                z: diameter_m,
            },
            color,
        }
    }
}

/// `foxglove.CubePrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CubePrimitive {
    pub pose: Pose,
    pub size: Vector3,
    pub color: Color,
}

/// `foxglove.ArrowPrimitive` (points along the pose's +x axis).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArrowPrimitive {
    pub pose: Pose,
    pub shaft_length: f64,
    pub shaft_diameter: f64,
    pub head_length: f64,
    pub head_diameter: f64,
    pub color: Color,
}

/// `foxglove.TriangleListPrimitive` (every 3 points one triangle).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TriangleListPrimitive {
    pub pose: Pose,
    pub points: Vec<Point3>,
    pub color: Color,
    pub colors: Vec<Color>,
    pub indices: Vec<u32>,
}

/// `foxglove.TextPrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TextPrimitive {
    pub pose: Pose,
    pub billboard: bool,
    /// Pixels when `scale_invariant`.
    pub font_size: f64,
    pub scale_invariant: bool,
    pub color: Color,
    pub text: String,
}

impl TextPrimitive {
    /// A billboard label at `at`, `font_px` pixels high.
    pub fn label(
        at: impl Into<Vector3>,
        text: impl Into<String>,
        font_px: f64,
        color: Color,
    ) -> Self {
        TextPrimitive {
            pose: Pose::at(at),
            billboard: true,
            font_size: font_px,
            scale_invariant: true,
            color,
            text: text.into(),
        }
    }
}

/// Primitive kinds cspr never draws (cylinders, models); always empty.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Unused {}

/// `foxglove.KeyValuePair`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KeyValuePair {
    pub key: String,
    pub value: String,
}

/// `foxglove.SceneEntity`: a named group of primitives in one frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneEntity {
    pub timestamp: Time,
    pub frame_id: String,
    /// Replaces the entity with the same id on the same topic.
    pub id: String,
    /// Zero: visible until replaced or deleted.
    pub lifetime: Time,
    pub frame_locked: bool,
    pub metadata: Vec<KeyValuePair>,
    pub arrows: Vec<ArrowPrimitive>,
    pub cubes: Vec<CubePrimitive>,
    pub spheres: Vec<SpherePrimitive>,
    pub cylinders: Vec<Unused>,
    pub lines: Vec<LinePrimitive>,
    pub triangles: Vec<TriangleListPrimitive>,
    pub texts: Vec<TextPrimitive>,
    pub models: Vec<Unused>,
}

impl SceneEntity {
    /// An empty entity `id` in `frame_id` at `timestamp`, kept until replaced.
    pub fn new(timestamp: Time, frame_id: &str, id: &str) -> Self {
        SceneEntity {
            timestamp,
            frame_id: frame_id.into(),
            id: id.into(),
            lifetime: Time::default(),
            frame_locked: false,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: Vec::new(),
            texts: Vec::new(),
            models: Vec::new(),
        }
    }
}

/// `foxglove.SceneEntityDeletion`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneEntityDeletion {
    pub timestamp: Time,
    /// 0: the entity `id`; 1: all entities of the topic.
    #[serde(rename = "type")]
    pub kind: u8,
    pub id: String,
}

/// `foxglove.SceneUpdate`.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct SceneUpdate {
    pub deletions: Vec<SceneEntityDeletion>,
    pub entities: Vec<SceneEntity>,
}

/// `foxglove.FrameTransform`: the pose of `child_frame_id` in `parent_frame_id`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameTransform {
    pub timestamp: Time,
    pub parent_frame_id: String,
    pub child_frame_id: String,
    pub translation: Vector3,
    pub rotation: Quaternion,
}

// ------------------------------------------------------- cable plot channel

/// One sample of the plot-friendly cable channel: per-cable arrays (index
/// 0 is cable 1) so Foxglove's Plot panel takes paths like
/// `/cables.tension_n[0]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CableSample {
    pub timestamp: Time,
    pub t_s: f64,
    /// `f_j` [N]; empty where the structure matrix is singular.
    pub tension_n: Vec<f64>,
    pub length_m: Vec<f64>,
    /// `ρ̇_j` [m/s].
    pub speed_mps: Vec<f64>,
    /// `ρ̈_j` [m/s²].
    pub accel_mps2: Vec<f64>,
    /// `min_j f_j − f_min` [N]: negative means a cable is below the
    /// admissible minimum; `None` where the structure matrix is singular.
    pub min_tension_margin_n: Option<f64>,
    /// Cable (from 1) with the smallest tension.
    pub min_cable: Option<u32>,
    /// Holding this pose at rest would need a negative tension.
    pub outside_static_workspace: bool,
}

/// The JSON schema of [`CableSample`] (flat, no references, so any
/// JSON-schema consumer understands it).
pub fn cable_sample_schema() -> String {
    let time = json!({"type": "object", "title": "time", "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}},
        "required": ["sec", "nsec"]});
    let per_cable =
        |d: &str| json!({"type": "array", "items": {"type": "number"}, "description": d});
    json!({
        "title": CABLE_SAMPLE,
        "description": "Cable tensions, lengths and length rates of a cable-suspended parallel robot at one sample (index 0 is cable 1).",
        "type": "object",
        "properties": {
            "timestamp": time,
            "t_s": {"type": "number", "description": "time since the start of the trajectory [s]"},
            "tension_n": per_cable("cable tensions f_j [N]; empty where the structure matrix is singular"),
            "length_m": per_cable("cable lengths ρ_j [m]"),
            "speed_mps": per_cable("cable length rates ρ̇_j [m/s]"),
            "accel_mps2": per_cable("cable length accelerations ρ̈_j [m/s²]"),
            "min_tension_margin_n": {"type": ["number", "null"], "description": "min_j f_j − f_min [N]; negative: below the admissible minimum; null where singular"},
            "min_cable": {"type": ["integer", "null"], "minimum": 1, "description": "cable with the smallest tension (from 1); null where singular"},
            "outside_static_workspace": {"type": "boolean", "description": "holding this pose at rest would need a negative tension"}
        },
        "required": ["timestamp", "t_s", "tension_n", "length_m", "speed_mps", "accel_mps2", "min_tension_margin_n", "min_cable", "outside_static_workspace"]
    })
    .to_string()
}

// ------------------------------------------------------------------ writer

/// A channel registered with [`McapJson::channel`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Channel {
    id: u16,
}

/// An MCAP writer for JSON channels. Messages are serialized into one
/// reused buffer; the output is any `Write + Seek` (a file, a `Cursor`).
pub struct McapJson<W: Write + Seek> {
    writer: mcap::Writer<W>,
    sequence: BTreeMap<u16, u32>,
    buf: Vec<u8>,
}

impl<W: Write + Seek> std::fmt::Debug for McapJson<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapJson")
            .field("channels", &self.sequence.len())
            .finish()
    }
}

impl<W: Write + Seek> McapJson<W> {
    /// Start an MCAP file (profile empty, library `cspr`, chunked, each
    /// chunk zstd-compressed).
    pub fn new(out: W) -> Result<Self, McapWriteError> {
        let writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .library(concat!("cspr ", env!("CARGO_PKG_VERSION")))
            .create(out)?;
        Ok(McapJson {
            writer,
            sequence: BTreeMap::new(),
            buf: Vec::with_capacity(4096),
        })
    }

    /// Register `topic` with the JSON schema `schema` named `schema_name`.
    pub fn channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &str,
    ) -> Result<Channel, McapWriteError> {
        let schema_id = self
            .writer
            .add_schema(schema_name, SCHEMA_ENCODING, schema.as_bytes())?;
        let id = self
            .writer
            .add_channel(schema_id, topic, MESSAGE_ENCODING, &BTreeMap::new())?;
        self.sequence.insert(id, 0);
        Ok(Channel { id })
    }

    /// `topic` as a `foxglove.SceneUpdate` channel.
    pub fn scene_channel(&mut self, topic: &str) -> Result<Channel, McapWriteError> {
        self.channel(topic, SCENE_UPDATE, SCENE_UPDATE_SCHEMA)
    }

    /// `topic` as a `foxglove.FrameTransform` channel.
    pub fn transform_channel(&mut self, topic: &str) -> Result<Channel, McapWriteError> {
        self.channel(topic, FRAME_TRANSFORM, FRAME_TRANSFORM_SCHEMA)
    }

    /// `topic` as a [`CableSample`] channel.
    pub fn cable_channel(&mut self, topic: &str) -> Result<Channel, McapWriteError> {
        self.channel(topic, CABLE_SAMPLE, &cable_sample_schema())
    }

    /// Log `message` on `channel` at `time` (log and publish time).
    pub fn log(
        &mut self,
        channel: Channel,
        time: Time,
        message: &impl Serialize,
    ) -> Result<(), McapWriteError> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, message)?;
        let seq = self.sequence.entry(channel.id).or_insert(0);
        *seq += 1;
        let header = mcap::records::MessageHeader {
            channel_id: channel.id,
            sequence: *seq,
            log_time: time.nanos(),
            publish_time: time.nanos(),
        };
        self.writer.write_to_known_channel(&header, &self.buf)?;
        Ok(())
    }

    /// Write the summary and return the output.
    pub fn finish(mut self) -> Result<W, McapWriteError> {
        self.writer.finish()?;
        Ok(self.writer.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;
    use std::io::Cursor;

    fn to_value(m: &impl Serialize) -> Value {
        serde_json::to_value(m).unwrap()
    }

    #[test]
    fn times_split_into_sec_nsec() {
        let t = Time::from_seconds(12.345_678_901);
        assert_eq!((t.sec, t.nsec), (12, 345_678_901));
        assert_eq!(t.nanos(), 12_345_678_901);
        assert_eq!(Time::from_seconds(-1.0), Time::default());
        assert_eq!(to_value(&t), json!({"sec": 12, "nsec": 345_678_901}));
    }

    #[test]
    fn enums_serialize_as_integers() {
        let l = LinePrimitive::new(LineType::List, vec![], 2.0, Color::rgb(1.0, 0.0, 0.0));
        assert_eq!(to_value(&l)["type"], json!(2));
    }

    #[test]
    fn shipped_schemas_are_the_foxglove_ones() {
        for (s, title) in [
            (SCENE_UPDATE_SCHEMA, SCENE_UPDATE),
            (FRAME_TRANSFORM_SCHEMA, FRAME_TRANSFORM),
        ] {
            let v: Value = serde_json::from_str(s).unwrap();
            assert_eq!(v["title"], json!(title));
        }
        let c: Value = serde_json::from_str(&cable_sample_schema()).unwrap();
        assert_eq!(c["title"], json!(CABLE_SAMPLE));
    }

    #[test]
    fn channels_and_messages_read_back() {
        let mut w = McapJson::new(Cursor::new(Vec::new())).unwrap();
        let tf = w.transform_channel("/tf").unwrap();
        let sc = w.scene_channel("/scene").unwrap();
        for i in 0..3 {
            let t = Time::from_seconds(i as f64 * 0.1);
            let m = FrameTransform {
                timestamp: t,
                parent_frame_id: "world".into(),
                child_frame_id: "platform".into(),
                translation: Vector3::default(),
                rotation: Quaternion::default(),
            };
            w.log(tf, t, &m).unwrap();
        }
        let scene = SceneUpdate {
            deletions: vec![],
            entities: vec![SceneEntity::new(Time::default(), "world", "e")],
        };
        w.log(sc, Time::default(), &scene).unwrap();
        let bytes = w.finish().unwrap().into_inner();
        let mut counts = BTreeMap::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            let schema = m.channel.schema.as_ref().unwrap();
            assert_eq!(schema.encoding, SCHEMA_ENCODING);
            assert_eq!(m.channel.message_encoding, MESSAGE_ENCODING);
            let v: Value = serde_json::from_slice(&m.data).unwrap();
            assert!(v.is_object());
            *counts.entry(schema.name.clone()).or_insert(0) += 1;
        }
        assert_eq!(counts[FRAME_TRANSFORM], 3);
        assert_eq!(counts[SCENE_UPDATE], 1);
    }
}
