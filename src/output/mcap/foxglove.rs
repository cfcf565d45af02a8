//! The Foxglove message types this export writes, as serde structs whose JSON matches the
//! official JSON Schemas in `schemas/` field for field (every field those schemas require
//! is always written). Lengths are metres, angles radians, colours RGBA in 0..1.

use serde::Serialize;

/// `time` / `duration`: seconds and nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub(super) struct Time {
    pub sec: u32,
    pub nsec: u32,
}

impl Time {
    pub const ZERO: Time = Time { sec: 0, nsec: 0 };

    /// From nanoseconds (the MCAP log time).
    pub fn from_ns(ns: u64) -> Self {
        Self {
            sec: u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX),
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// `foxglove.Vector3` / `foxglove.Point3`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub(super) struct Vec3 {
    pub x: f32,
    pub y: f32,
    pub z: f32,
}

/// A point of the z = 0 plane lifted to `z`.
pub(super) fn v3(x: f64, y: f64, z: f64) -> Vec3 {
    Vec3 {
        x: x as f32,
        y: y as f32,
        z: z as f32,
    }
}

/// `foxglove.Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub(super) struct Quat {
    pub x: f32,
    pub y: f32,
    pub z: f32,
    pub w: f32,
}

impl Quat {
    pub const IDENTITY: Quat = Quat {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };

    /// A rotation by `theta` (rad, counter-clockwise) about +z.
    pub fn yaw(theta: f64) -> Self {
        let h = 0.5 * theta;
        Self {
            x: 0.0,
            y: 0.0,
            z: h.sin() as f32,
            w: h.cos() as f32,
        }
    }
}

/// `foxglove.Color`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub(super) struct Color {
    pub r: f32,
    pub g: f32,
    pub b: f32,
    pub a: f32,
}

impl Color {
    /// From `0xRRGGBB` and an alpha.
    pub const fn hex(rgb: u32, a: f32) -> Self {
        Self {
            r: ((rgb >> 16) & 0xff) as f32 / 255.0,
            g: ((rgb >> 8) & 0xff) as f32 / 255.0,
            b: (rgb & 0xff) as f32 / 255.0,
            a,
        }
    }

    /// The same colour with another alpha.
    pub fn alpha(self, a: f32) -> Self {
        Self { a, ..self }
    }

    /// Mixed with `other` (`t` = 0: self, 1: other); alpha kept.
    pub fn mix(self, other: Color, t: f32) -> Self {
        Self {
            r: self.r + (other.r - self.r) * t,
            g: self.g + (other.g - self.g) * t,
            b: self.b + (other.b - self.b) * t,
            a: self.a,
        }
    }
}

/// `foxglove.Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub(super) struct Pose {
    pub position: Vec3,
    pub orientation: Quat,
}

/// An unrotated pose at `position`.
pub(super) fn at(position: Vec3) -> Pose {
    Pose {
        position,
        orientation: Quat::IDENTITY,
    }
}

/// `foxglove.KeyValuePair`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct KeyValue {
    pub key: &'static str,
    pub value: String,
}

/// `foxglove.ArrowPrimitive` (points along +x of its pose, tail at the pose).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct Arrow {
    pub pose: Pose,
    pub shaft_length: f32,
    pub shaft_diameter: f32,
    pub head_length: f32,
    pub head_diameter: f32,
    pub color: Color,
}

/// `foxglove.CubePrimitive` (centred on its pose).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct Cube {
    pub pose: Pose,
    pub size: Vec3,
    pub color: Color,
}

/// `foxglove.SpherePrimitive` (centred on its pose).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct Sphere {
    pub pose: Pose,
    pub size: Vec3,
    pub color: Color,
}

/// `foxglove.CylinderPrimitive` (centred on its pose, flat faces normal to z).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct Cylinder {
    pub pose: Pose,
    pub size: Vec3,
    pub bottom_scale: f32,
    pub top_scale: f32,
    pub color: Color,
}

/// `foxglove.LineType`.
pub(super) const LINE_STRIP: u8 = 0;
/// `foxglove.LineType`.
pub(super) const LINE_LOOP: u8 = 1;

/// `foxglove.LinePrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct Line {
    #[serde(rename = "type")]
    pub kind: u8,
    pub pose: Pose,
    pub thickness: f32,
    pub scale_invariant: bool,
    pub points: Vec<Vec3>,
    pub color: Color,
    pub colors: Vec<Color>,
    pub indices: Vec<u32>,
}

impl Line {
    /// A line in the parent frame, one colour, `thickness` in screen pixels.
    pub fn pixels(kind: u8, thickness: f32, points: Vec<Vec3>, color: Color) -> Self {
        Self {
            kind,
            pose: at(v3(0.0, 0.0, 0.0)),
            thickness,
            scale_invariant: true,
            points,
            color,
            colors: Vec::new(),
            indices: Vec::new(),
        }
    }
}

/// `foxglove.TriangleListPrimitive` (every three points one triangle).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct Triangles {
    pub pose: Pose,
    pub points: Vec<Vec3>,
    pub color: Color,
    pub colors: Vec<Color>,
    pub indices: Vec<u32>,
}

/// `foxglove.TextPrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct Text {
    pub pose: Pose,
    pub billboard: bool,
    pub font_size: f32,
    pub scale_invariant: bool,
    pub color: Color,
    pub text: String,
}

impl Text {
    /// A label facing the camera, `px` pixels high.
    pub fn label(position: Vec3, px: f32, color: Color, text: String) -> Self {
        Self {
            pose: at(position),
            billboard: true,
            font_size: px,
            scale_invariant: true,
            color,
            text,
        }
    }
}

/// `foxglove.SceneEntity`. Model primitives are never written (always `[]`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct Entity {
    pub timestamp: Time,
    pub frame_id: String,
    pub id: String,
    pub lifetime: Time,
    pub frame_locked: bool,
    pub metadata: Vec<KeyValue>,
    pub arrows: Vec<Arrow>,
    pub cubes: Vec<Cube>,
    pub spheres: Vec<Sphere>,
    pub cylinders: Vec<Cylinder>,
    pub lines: Vec<Line>,
    pub triangles: Vec<Triangles>,
    pub texts: Vec<Text>,
    /// Always empty (`foxglove.ModelPrimitive` is not used).
    pub models: [u8; 0],
}

impl Entity {
    /// An empty entity `id` in `frame_id`, stamped `timestamp`, kept until replaced.
    pub fn new(timestamp: Time, frame_id: &str, id: String) -> Self {
        Self {
            timestamp,
            frame_id: frame_id.to_string(),
            id,
            lifetime: Time::ZERO,
            frame_locked: false,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: Vec::new(),
            texts: Vec::new(),
            models: [],
        }
    }
}

/// `foxglove.SceneEntityDeletionType`: the entity with the given id.
pub(super) const DELETE_MATCHING_ID: u8 = 0;

/// `foxglove.SceneEntityDeletion`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct Deletion {
    pub timestamp: Time,
    #[serde(rename = "type")]
    pub kind: u8,
    pub id: String,
}

/// `foxglove.SceneUpdate`.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub(super) struct SceneUpdate {
    pub deletions: Vec<Deletion>,
    pub entities: Vec<Entity>,
}

/// `foxglove.FrameTransform`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct FrameTransform<'a> {
    pub timestamp: Time,
    pub parent_frame_id: &'a str,
    pub child_frame_id: &'a str,
    pub translation: Vec3,
    pub rotation: Quat,
}

/// `foxglove.FrameTransforms`.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub(super) struct FrameTransforms<'a> {
    pub transforms: Vec<FrameTransform<'a>>,
}

/// `foxglove.LogLevel`.
pub(super) const LOG_INFO: u8 = 2;
/// `foxglove.LogLevel`.
pub(super) const LOG_ERROR: u8 = 4;

/// `foxglove.Log`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub(super) struct Log<'a> {
    pub timestamp: Time,
    pub level: u8,
    pub message: String,
    pub name: &'a str,
    pub file: &'a str,
    pub line: u32,
}

/// The JSON Schemas (`jsonschema` encoding), copied unchanged from foxglove/foxglove-sdk
/// `schemas/jsonschema/` (MIT licence; see `schemas/README.md`).
pub(super) const SCENE_UPDATE_SCHEMA: &str = include_str!("schemas/foxglove.SceneUpdate.json");
/// See [`SCENE_UPDATE_SCHEMA`].
pub(super) const FRAME_TRANSFORMS_SCHEMA: &str =
    include_str!("schemas/foxglove.FrameTransforms.json");
/// See [`SCENE_UPDATE_SCHEMA`].
pub(super) const LOG_SCHEMA: &str = include_str!("schemas/foxglove.Log.json");
