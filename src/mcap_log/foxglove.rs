//! Serde structs for the few Foxglove well-known messages flatbed logs.
//!
//! Field names and enum values follow Foxglove's documented schemas exactly
//! (`foxglove.FrameTransform`, `foxglove.SceneUpdate`, `foxglove.Log`, and the
//! types they contain), so Foxglove recognises the messages when they are
//! written with message encoding `json` and the matching JSON schema from
//! [`super::schema`].
//!
//! Conventions used by flatbed: the world frame is z-up, lengths are metres,
//! quaternions are stored as (x, y, z, w), colours are RGBA components in
//! \[0, 1\], timestamps are simulation time.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Nanoseconds per second.
pub const NANOS_PER_SEC: u64 = 1_000_000_000;

/// A timestamp `{sec, nsec}` (Foxglove `time`), here simulation time since the run start.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
pub struct Time {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds within the second, 0 ..= 999 999 999.
    pub nsec: u32,
}

impl Time {
    /// Splits a time in nanoseconds into `{sec, nsec}`; seconds saturate at `u32::MAX` (≈136 years).
    pub fn from_nanos(ns: u64) -> Self {
        let sec = u32::try_from(ns / NANOS_PER_SEC).unwrap_or(u32::MAX);
        // The remainder is < 1e9 and always fits in u32.
        let nsec = u32::try_from(ns % NANOS_PER_SEC).unwrap_or(0);
        Self { sec, nsec }
    }

    /// The time in nanoseconds.
    pub fn as_nanos(self) -> u64 {
        u64::from(self.sec) * NANOS_PER_SEC + u64::from(self.nsec)
    }
}

/// A signed duration `{sec, nsec}` (Foxglove `duration`); zero means "forever" for lifetimes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct Duration {
    /// Whole seconds (may be negative).
    pub sec: i32,
    /// Nanoseconds added to `sec`, 0 ..= 999 999 999.
    pub nsec: u32,
}

impl Duration {
    /// The zero duration.
    pub const ZERO: Self = Self { sec: 0, nsec: 0 };

    /// A non-negative duration from nanoseconds; seconds saturate at `i32::MAX`.
    pub fn from_nanos(ns: u64) -> Self {
        let sec = i32::try_from(ns / NANOS_PER_SEC).unwrap_or(i32::MAX);
        let nsec = u32::try_from(ns % NANOS_PER_SEC).unwrap_or(0);
        Self { sec, nsec }
    }
}

/// A 3-vector (Foxglove `Vector3`), metres unless stated otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component (up in the world frame).
    pub z: f64,
}

/// A point in 3D space (Foxglove `Point3`), metres.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point3 {
    /// x coordinate, m.
    pub x: f64,
    /// y coordinate, m.
    pub y: f64,
    /// z coordinate, m (up in the world frame).
    pub z: f64,
}

/// A unit quaternion (Foxglove `Quaternion`), stored as (x, y, z, w).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x component of the vector part.
    pub x: f64,
    /// y component of the vector part.
    pub y: f64,
    /// z component of the vector part.
    pub z: f64,
    /// Scalar part.
    pub w: f64,
}

impl Quaternion {
    /// The identity rotation (0, 0, 0, 1).
    pub const IDENTITY: Self = Self {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };
}

impl Default for Quaternion {
    /// The identity rotation.
    fn default() -> Self {
        Self::IDENTITY
    }
}

/// A position and orientation (Foxglove `Pose`) relative to the entity's frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Position, m.
    pub position: Vector3,
    /// Orientation, quaternion (x, y, z, w).
    pub orientation: Quaternion,
}

/// An RGBA colour (Foxglove `Color`), each component in \[0, 1\].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Color {
    /// Red, 0 ..= 1.
    pub r: f64,
    /// Green, 0 ..= 1.
    pub g: f64,
    /// Blue, 0 ..= 1.
    pub b: f64,
    /// Alpha (opacity), 0 ..= 1.
    pub a: f64,
}

impl Color {
    /// An opaque colour from RGB components in \[0, 1\].
    pub const fn rgb(r: f64, g: f64, b: f64) -> Self {
        Self { r, g, b, a: 1.0 }
    }
}

/// A key/value string pair (Foxglove `KeyValuePair`).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct KeyValuePair {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// `foxglove.FrameTransform`: the pose of `child_frame_id` in `parent_frame_id`.
///
/// `translation` and `rotation` map child coordinates to parent coordinates
/// (`parent_from_child`), e.g. parent `world`, child `base_link`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FrameTransform {
    /// Timestamp of the transform (simulation time).
    pub timestamp: Time,
    /// Name of the parent frame, e.g. `world`.
    pub parent_frame_id: String,
    /// Name of the child frame, e.g. `base_link`.
    pub child_frame_id: String,
    /// Origin of the child frame in the parent frame, m.
    pub translation: Vector3,
    /// Orientation of the child frame in the parent frame, quaternion (x, y, z, w).
    pub rotation: Quaternion,
}

/// Error returned when an integer does not name a variant of a Foxglove enum.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UnknownEnumValue {
    /// Name of the enum, e.g. `foxglove.LogLevel`.
    pub enum_name: &'static str,
    /// The value that was not recognised.
    pub value: u8,
}

impl fmt::Display for UnknownEnumValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} has no variant with value {}",
            self.enum_name, self.value
        )
    }
}

impl std::error::Error for UnknownEnumValue {}

/// Declares a Foxglove enum serialised as its integer value.
macro_rules! foxglove_enum {
    ($(#[$meta:meta])* $name:ident, $full:literal, { $($(#[$vmeta:meta])* $variant:ident = $value:literal),+ $(,)? }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
        #[serde(into = "u8", try_from = "u8")]
        #[repr(u8)]
        pub enum $name {
            $($(#[$vmeta])* $variant = $value),+
        }

        impl From<$name> for u8 {
            fn from(v: $name) -> u8 {
                v as u8
            }
        }

        impl TryFrom<u8> for $name {
            type Error = UnknownEnumValue;
            fn try_from(value: u8) -> Result<Self, UnknownEnumValue> {
                match value {
                    $($value => Ok(Self::$variant),)+
                    _ => Err(UnknownEnumValue { enum_name: $full, value }),
                }
            }
        }
    };
}

foxglove_enum!(
    /// `foxglove.SceneEntityDeletionType`: which entities a deletion removes.
    SceneEntityDeletionType, "foxglove.SceneEntityDeletionType", {
        /// Delete the entity on the same topic whose `id` matches.
        #[default]
        MatchingId = 0,
        /// Delete all entities on the same topic.
        All = 1,
    }
);

foxglove_enum!(
    /// `foxglove.LineType`: how the points of a [`LinePrimitive`] are joined.
    LineType, "foxglove.LineType", {
        /// Connected segments 0-1, 1-2, …, (n-1)-n.
        #[default]
        LineStrip = 0,
        /// Closed polygon 0-1, 1-2, …, (n-1)-n, n-0.
        LineLoop = 1,
        /// Separate segments 0-1, 2-3, 4-5, …
        LineList = 2,
    }
);

foxglove_enum!(
    /// `foxglove.LogLevel`: severity of a [`Log`] message.
    LogLevel, "foxglove.LogLevel", {
        /// Unknown level.
        #[default]
        Unknown = 0,
        /// Debug.
        Debug = 1,
        /// Information.
        Info = 2,
        /// Warning.
        Warning = 3,
        /// Error.
        Error = 4,
        /// Fatal.
        Fatal = 5,
    }
);

/// `foxglove.SceneUpdate`: entities to delete, then entities to add or replace.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SceneUpdate {
    /// Scene entities to delete.
    pub deletions: Vec<SceneEntityDeletion>,
    /// Scene entities to add or replace.
    pub entities: Vec<SceneEntity>,
}

/// `foxglove.SceneEntityDeletion`: removes previously published entities.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct SceneEntityDeletion {
    /// Only matching entities earlier than this timestamp are deleted.
    pub timestamp: Time,
    /// Which entities to delete (JSON field `type`).
    #[serde(rename = "type")]
    pub kind: SceneEntityDeletionType,
    /// Identifier that must match if `kind` is [`SceneEntityDeletionType::MatchingId`].
    pub id: String,
}

/// `foxglove.SceneEntity`: a visual element made of primitives sharing one frame.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SceneEntity {
    /// Timestamp of the entity (simulation time).
    pub timestamp: Time,
    /// Frame of reference, e.g. `world`.
    pub frame_id: String,
    /// Identifier; replaces any earlier entity on the same topic with the same id.
    pub id: String,
    /// Time after `timestamp` at which the entity is removed; zero keeps it until replaced.
    pub lifetime: Duration,
    /// Follow `frame_id` as it moves (true) or stay fixed in the fixed frame (false).
    pub frame_locked: bool,
    /// User metadata; keys must be unique.
    pub metadata: Vec<KeyValuePair>,
    /// Arrow primitives.
    pub arrows: Vec<ArrowPrimitive>,
    /// Cube primitives.
    pub cubes: Vec<CubePrimitive>,
    /// Sphere primitives.
    pub spheres: Vec<SpherePrimitive>,
    /// Cylinder primitives.
    pub cylinders: Vec<CylinderPrimitive>,
    /// Line primitives.
    pub lines: Vec<LinePrimitive>,
    /// Triangle list primitives.
    pub triangles: Vec<TriangleListPrimitive>,
    /// Text primitives.
    pub texts: Vec<TextPrimitive>,
    /// Model primitives.
    pub models: Vec<ModelPrimitive>,
}

/// `foxglove.ArrowPrimitive`: an arrow whose tail is at `pose`, pointing along +x of `pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ArrowPrimitive {
    /// Tail position and orientation; identity points along +x.
    pub pose: Pose,
    /// Shaft length, m.
    pub shaft_length: f64,
    /// Shaft diameter, m.
    pub shaft_diameter: f64,
    /// Head length, m.
    pub head_length: f64,
    /// Head diameter, m.
    pub head_diameter: f64,
    /// Colour.
    pub color: Color,
}

/// `foxglove.CubePrimitive`: a box centred at `pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CubePrimitive {
    /// Centre position and orientation.
    pub pose: Pose,
    /// Edge lengths along x, y, z, m.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.SpherePrimitive`: an ellipsoid centred at `pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SpherePrimitive {
    /// Centre position and orientation.
    pub pose: Pose,
    /// Diameters along x, y, z, m.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.CylinderPrimitive`: a cylinder or cone centred at `pose`, axis along z.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CylinderPrimitive {
    /// Centre position and orientation.
    pub pose: Pose,
    /// Bounding-box size: diameters along x and y, height along z, m.
    pub size: Vector3,
    /// Ratio of the bottom diameter to `size` x/y (1 for a cylinder).
    pub bottom_scale: f64,
    /// Ratio of the top diameter to `size` x/y (0 for a cone).
    pub top_scale: f64,
    /// Colour.
    pub color: Color,
}

/// `foxglove.LinePrimitive`: points joined by lines.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct LinePrimitive {
    /// How points are joined (JSON field `type`).
    #[serde(rename = "type")]
    pub kind: LineType,
    /// Origin of the points relative to the entity frame.
    pub pose: Pose,
    /// Line thickness: pixels if `scale_invariant`, else metres.
    pub thickness: f64,
    /// Thickness in screen pixels (true) or metres (false).
    pub scale_invariant: bool,
    /// Points along the line, m.
    pub points: Vec<Point3>,
    /// Colour of the whole line (used when `colors` is empty).
    pub color: Color,
    /// Per-point colours; empty or the same length as `points`.
    pub colors: Vec<Color>,
    /// Indices into `points`/`colors`; empty means all points in order.
    pub indices: Vec<u32>,
}

/// `foxglove.TriangleListPrimitive`: triangles, three points each.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TriangleListPrimitive {
    /// Origin of the points relative to the entity frame.
    pub pose: Pose,
    /// Vertices, three per triangle, m.
    pub points: Vec<Point3>,
    /// Colour of the whole shape (used when `colors` is empty).
    pub color: Color,
    /// Per-vertex colours; empty or the same length as `points`.
    pub colors: Vec<Color>,
    /// Indices into `points`/`colors`; empty means all points in order.
    pub indices: Vec<u32>,
}

/// `foxglove.TextPrimitive`: a text label.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TextPrimitive {
    /// Centre of the text box; identity orientation flows from -x to +x in the xy-plane.
    pub pose: Pose,
    /// Always face the camera (true) or follow `pose.orientation` (false).
    pub billboard: bool,
    /// Height of one line: pixels if `scale_invariant`, else metres.
    pub font_size: f64,
    /// Font size in screen pixels (true) or metres (false).
    pub scale_invariant: bool,
    /// Colour.
    pub color: Color,
    /// The text.
    pub text: String,
}

/// `foxglove.ModelPrimitive`: a 3D model from a URL or embedded data.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ModelPrimitive {
    /// Origin of the model relative to the entity frame.
    pub pose: Pose,
    /// Scale factors along x, y, z (dimensionless).
    pub scale: Vector3,
    /// Colour used for the whole model if `override_color`.
    pub color: Color,
    /// Use `color` instead of the model's own materials.
    pub override_color: bool,
    /// URL of the model file; one of `url` or `data` should be non-empty.
    pub url: String,
    /// Media type, e.g. `model/gltf-binary`; required when `data` is used.
    pub media_type: String,
    /// Embedded model bytes, base64-encoded (JSON encoding of `bytes`); empty if `url` is used.
    pub data: String,
}

/// `foxglove.Log`: a log message, shown in Foxglove's Log panel.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Log {
    /// Timestamp (simulation time).
    pub timestamp: Time,
    /// Severity.
    pub level: LogLevel,
    /// The message.
    pub message: String,
    /// Process or node name, e.g. `flatbed`.
    pub name: String,
    /// Source file name.
    pub file: String,
    /// Line number in `file`.
    pub line: u32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_splits_and_joins_nanoseconds() {
        let t = Time::from_nanos(3_250_000_001);
        assert_eq!(
            t,
            Time {
                sec: 3,
                nsec: 250_000_001
            }
        );
        assert_eq!(t.as_nanos(), 3_250_000_001);
    }

    #[test]
    fn enums_serialise_as_their_documented_integers() -> Result<(), serde_json::Error> {
        assert_eq!(serde_json::to_string(&LogLevel::Error)?, "4");
        assert_eq!(serde_json::to_string(&LineType::LineList)?, "2");
        assert_eq!(serde_json::from_str::<LogLevel>("5")?, LogLevel::Fatal);
        assert!(serde_json::from_str::<LogLevel>("6").is_err());
        let line = serde_json::to_value(LinePrimitive::default())?;
        assert_eq!(line["type"], 0);
        Ok(())
    }
}
