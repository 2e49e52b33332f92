//! JSON schemas (encoding `jsonschema`) for the Foxglove well-known messages and
//! for flat records of named scalar fields.
//!
//! The Foxglove schemas are written from Foxglove's documented field lists,
//! with their exact schema names (`foxglove.FrameTransform`, …). Every nested
//! type is inlined (no `$ref`), every field is `required` and no other field is
//! allowed, so a schema check also catches a misspelt field name.

use super::foxglove::{FrameTransform, Log, SceneUpdate};
use serde_json::{Map, Value, json};

/// Encoding name of JSON-schema schemas in MCAP.
pub const JSON_SCHEMA_ENCODING: &str = "jsonschema";
/// Message encoding of JSON messages in MCAP.
pub const JSON_MESSAGE_ENCODING: &str = "json";

/// A message type with a Foxglove well-known JSON schema.
pub trait WellKnownSchema {
    /// The schema name Foxglove recognises, e.g. `foxglove.FrameTransform`.
    const SCHEMA_NAME: &'static str;
    /// The JSON schema of the message.
    fn json_schema() -> Value;
}

impl WellKnownSchema for FrameTransform {
    const SCHEMA_NAME: &'static str = "foxglove.FrameTransform";
    fn json_schema() -> Value {
        let mut s = object(
            "foxglove.FrameTransform",
            "A transform between two reference frames in 3D space",
            vec![
                ("timestamp", time("Timestamp of transform")),
                ("parent_frame_id", string("Name of the parent frame")),
                ("child_frame_id", string("Name of the child frame")),
                (
                    "translation",
                    vector3("Translation component of the transform"),
                ),
                (
                    "rotation",
                    quaternion("Rotation component of the transform"),
                ),
            ],
        );
        top_level(&mut s);
        s
    }
}

impl WellKnownSchema for SceneUpdate {
    const SCHEMA_NAME: &'static str = "foxglove.SceneUpdate";
    fn json_schema() -> Value {
        let mut s = object(
            "foxglove.SceneUpdate",
            "An update to the entities displayed in a 3D scene",
            vec![
                (
                    "deletions",
                    array("Scene entities to delete", scene_entity_deletion()),
                ),
                (
                    "entities",
                    array("Scene entities to add or replace", scene_entity()),
                ),
            ],
        );
        top_level(&mut s);
        s
    }
}

impl WellKnownSchema for Log {
    const SCHEMA_NAME: &'static str = "foxglove.Log";
    fn json_schema() -> Value {
        let mut s = object(
            "foxglove.Log",
            "A log message",
            vec![
                ("timestamp", time("Timestamp of log message")),
                (
                    "level",
                    enumeration(
                        "foxglove.LogLevel",
                        "Log level",
                        &[
                            ("UNKNOWN", 0, "Unknown log level"),
                            ("DEBUG", 1, "Debug log level"),
                            ("INFO", 2, "Info log level"),
                            ("WARNING", 3, "Warning log level"),
                            ("ERROR", 4, "Error log level"),
                            ("FATAL", 5, "Fatal log level"),
                        ],
                    ),
                ),
                ("message", string("Log message")),
                ("name", string("Process or node name")),
                ("file", string("Filename")),
                ("line", uint("Line number in the file")),
            ],
        );
        top_level(&mut s);
        s
    }
}

/// The kind of one field of a flat record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FieldKind {
    /// A 64-bit float. Non-finite values (NaN, ±∞) are written as JSON `null`
    /// by `serde_json`, so the schema allows `null` too.
    F64,
    /// A signed integer (e.g. a mode index or a count).
    I64,
    /// A boolean (e.g. a fault flag).
    Bool,
    /// A string (e.g. a mode name).
    Str,
}

/// One named field of a flat record, with its unit/frame in `description`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct FlatField {
    /// JSON field name, e.g. `x` or `r1x_alpha`.
    pub name: String,
    /// Field type.
    pub kind: FieldKind,
    /// Human description including unit and frame, e.g. `position x, m, world frame`.
    pub description: String,
}

impl FlatField {
    /// A field of any kind.
    pub fn new(name: impl Into<String>, kind: FieldKind, description: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            kind,
            description: description.into(),
        }
    }

    /// An `f64` field.
    pub fn f64(name: impl Into<String>, description: impl Into<String>) -> Self {
        Self::new(name, FieldKind::F64, description)
    }

    /// An `i64` field.
    pub fn i64(name: impl Into<String>, description: impl Into<String>) -> Self {
        Self::new(name, FieldKind::I64, description)
    }

    /// A `bool` field.
    pub fn bool(name: impl Into<String>, description: impl Into<String>) -> Self {
        Self::new(name, FieldKind::Bool, description)
    }

    /// A string field.
    pub fn string(name: impl Into<String>, description: impl Into<String>) -> Self {
        Self::new(name, FieldKind::Str, description)
    }

    /// Two `f64` fields per residual: `<name>` (the residual normalised by its
    /// threshold scale, dimensionless) and `<name>_threshold` (its threshold,
    /// same scale), so both plot on one axis.
    pub fn residual_pairs<'a>(names: impl IntoIterator<Item = &'a str>) -> Vec<Self> {
        names
            .into_iter()
            .flat_map(|n| {
                [
                    Self::f64(n, format!("residual {n}, normalised (dimensionless)")),
                    Self::f64(
                        format!("{n}_threshold"),
                        format!("detection threshold of {n}, same scale"),
                    ),
                ]
            })
            .collect()
    }
}

/// Why a flat field list was rejected; see [`flat_record_schema`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FlatSchemaProblem {
    /// A field name is empty.
    EmptyName {
        /// Position of the field in the list.
        index: usize,
    },
    /// A field name occurs twice.
    DuplicateName(String),
}

/// The JSON schema of a flat object whose fields are exactly `fields`.
pub fn flat_record_schema(
    schema_name: &str,
    fields: &[FlatField],
) -> Result<Value, FlatSchemaProblem> {
    let mut props = Vec::with_capacity(fields.len());
    for (index, f) in fields.iter().enumerate() {
        if f.name.is_empty() {
            return Err(FlatSchemaProblem::EmptyName { index });
        }
        if fields[..index].iter().any(|g| g.name == f.name) {
            return Err(FlatSchemaProblem::DuplicateName(f.name.clone()));
        }
        let ty = match f.kind {
            FieldKind::F64 => json!(["number", "null"]),
            FieldKind::I64 => json!("integer"),
            FieldKind::Bool => json!("boolean"),
            FieldKind::Str => json!("string"),
        };
        props.push((
            f.name.as_str(),
            json!({ "type": ty, "description": f.description }),
        ));
    }
    let mut s = object(
        schema_name,
        "flat record of named scalar fields (flatbed)",
        props,
    );
    top_level(&mut s);
    Ok(s)
}

// ---- builders -------------------------------------------------------------

/// Marks a schema as a top-level JSON Schema (draft 2020-12).
fn top_level(s: &mut Value) {
    if let Value::Object(m) = s {
        m.insert(
            "$schema".into(),
            json!("https://json-schema.org/draft/2020-12/schema"),
        );
    }
}

/// A closed object: every listed property is required, no others allowed.
fn object(title: &str, description: &str, props: Vec<(&str, Value)>) -> Value {
    let required: Vec<Value> = props.iter().map(|(k, _)| json!(k)).collect();
    let properties: Map<String, Value> =
        props.into_iter().map(|(k, v)| (k.to_owned(), v)).collect();
    json!({
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "required": required,
        "additionalProperties": false,
    })
}

fn with_description(mut v: Value, description: &str) -> Value {
    if let Value::Object(m) = &mut v {
        m.insert("description".into(), json!(description));
    }
    v
}

fn number(description: &str) -> Value {
    json!({ "type": "number", "description": description })
}

fn uint(description: &str) -> Value {
    json!({ "type": "integer", "minimum": 0, "description": description })
}

fn string(description: &str) -> Value {
    json!({ "type": "string", "description": description })
}

fn boolean(description: &str) -> Value {
    json!({ "type": "boolean", "description": description })
}

fn array(description: &str, items: Value) -> Value {
    json!({ "type": "array", "description": description, "items": items })
}

/// An integer enum: exactly one `const` alternative per documented value.
fn enumeration(title: &str, description: &str, values: &[(&str, u8, &str)]) -> Value {
    let one_of: Vec<Value> = values
        .iter()
        .map(|(name, v, d)| json!({ "title": name, "const": v, "description": d }))
        .collect();
    json!({ "title": title, "description": description, "oneOf": one_of })
}

fn time(description: &str) -> Value {
    object(
        "time",
        description,
        vec![
            ("sec", uint("Whole seconds")),
            (
                "nsec",
                json!({ "type": "integer", "minimum": 0, "maximum": 999_999_999, "description": "Nanoseconds within the second" }),
            ),
        ],
    )
}

fn duration(description: &str) -> Value {
    object(
        "duration",
        description,
        vec![
            (
                "sec",
                json!({ "type": "integer", "description": "Whole seconds (signed)" }),
            ),
            (
                "nsec",
                json!({ "type": "integer", "minimum": 0, "maximum": 999_999_999, "description": "Nanoseconds added to sec" }),
            ),
        ],
    )
}

fn xyz(title: &str, description: &str) -> Value {
    object(
        title,
        description,
        vec![
            ("x", number("x coordinate")),
            ("y", number("y coordinate")),
            ("z", number("z coordinate")),
        ],
    )
}

fn vector3(description: &str) -> Value {
    xyz("foxglove.Vector3", description)
}

fn point3(description: &str) -> Value {
    xyz("foxglove.Point3", description)
}

fn quaternion(description: &str) -> Value {
    object(
        "foxglove.Quaternion",
        description,
        vec![
            ("x", number("x value")),
            ("y", number("y value")),
            ("z", number("z value")),
            ("w", number("w value")),
        ],
    )
}

fn pose(description: &str) -> Value {
    object(
        "foxglove.Pose",
        description,
        vec![
            ("position", vector3("Point denoting position in 3D space")),
            (
                "orientation",
                quaternion("Quaternion denoting orientation in 3D space"),
            ),
        ],
    )
}

fn color(description: &str) -> Value {
    object(
        "foxglove.Color",
        description,
        vec![
            ("r", number("Red value between 0 and 1")),
            ("g", number("Green value between 0 and 1")),
            ("b", number("Blue value between 0 and 1")),
            ("a", number("Alpha value between 0 and 1")),
        ],
    )
}

fn indices(description: &str) -> Value {
    array(description, uint("Index"))
}

fn scene_entity_deletion() -> Value {
    object(
        "foxglove.SceneEntityDeletion",
        "Command to remove previously published entities",
        vec![
            (
                "timestamp",
                time(
                    "Timestamp of the deletion. Only matching entities earlier than this timestamp will be deleted.",
                ),
            ),
            (
                "type",
                enumeration(
                    "foxglove.SceneEntityDeletionType",
                    "Type of deletion action to perform",
                    &[
                        (
                            "MATCHING_ID",
                            0,
                            "Delete the existing entity on the same topic that has the provided id",
                        ),
                        ("ALL", 1, "Delete all existing entities on the same topic"),
                    ],
                ),
            ),
            (
                "id",
                string("Identifier which must match if type is MATCHING_ID"),
            ),
        ],
    )
}

fn scene_entity() -> Value {
    object(
        "foxglove.SceneEntity",
        "A visual element in a 3D scene",
        vec![
            ("timestamp", time("Timestamp of the entity")),
            ("frame_id", string("Frame of reference")),
            ("id", string("Identifier for the entity")),
            (
                "lifetime",
                duration("Length of time after which the entity is removed; zero means never"),
            ),
            (
                "frame_locked",
                boolean("Whether the entity follows frame_id as it moves"),
            ),
            (
                "metadata",
                array(
                    "Additional user-provided metadata",
                    object(
                        "foxglove.KeyValuePair",
                        "A key with its associated value",
                        vec![("key", string("Key")), ("value", string("Value"))],
                    ),
                ),
            ),
            ("arrows", array("Arrow primitives", arrow_primitive())),
            (
                "cubes",
                array(
                    "Cube primitives",
                    sized_primitive(
                        "foxglove.CubePrimitive",
                        "A primitive representing a cube or rectangular prism",
                        "Size of the cube along each axis",
                    ),
                ),
            ),
            (
                "spheres",
                array(
                    "Sphere primitives",
                    sized_primitive(
                        "foxglove.SpherePrimitive",
                        "A primitive representing a sphere or ellipsoid",
                        "Size (diameter) of the sphere along each axis",
                    ),
                ),
            ),
            (
                "cylinders",
                array("Cylinder primitives", cylinder_primitive()),
            ),
            ("lines", array("Line primitives", line_primitive())),
            (
                "triangles",
                array("Triangle list primitives", triangle_list_primitive()),
            ),
            ("texts", array("Text primitives", text_primitive())),
            ("models", array("Model primitives", model_primitive())),
        ],
    )
}

fn arrow_primitive() -> Value {
    object(
        "foxglove.ArrowPrimitive",
        "A primitive representing an arrow",
        vec![
            (
                "pose",
                pose(
                    "Position of the arrow's tail and orientation of the arrow; identity points along +x",
                ),
            ),
            ("shaft_length", number("Length of the arrow shaft")),
            ("shaft_diameter", number("Diameter of the arrow shaft")),
            ("head_length", number("Length of the arrow head")),
            ("head_diameter", number("Diameter of the arrow head")),
            ("color", color("Color of the arrow")),
        ],
    )
}

fn sized_primitive(title: &str, description: &str, size_description: &str) -> Value {
    object(
        title,
        description,
        vec![
            ("pose", pose("Position of the center and orientation")),
            ("size", vector3(size_description)),
            ("color", color("Color")),
        ],
    )
}

fn cylinder_primitive() -> Value {
    object(
        "foxglove.CylinderPrimitive",
        "A primitive representing a cylinder, elliptic cylinder, or truncated cone",
        vec![
            (
                "pose",
                pose(
                    "Position of the center and orientation; the flat faces are perpendicular to the z-axis",
                ),
            ),
            ("size", vector3("Size of the cylinder's bounding box")),
            (
                "bottom_scale",
                number("0-1, ratio of the diameter of the bottom face to size.x/size.y"),
            ),
            (
                "top_scale",
                number("0-1, ratio of the diameter of the top face to size.x/size.y"),
            ),
            ("color", color("Color of the cylinder")),
        ],
    )
}

fn line_primitive() -> Value {
    object(
        "foxglove.LinePrimitive",
        "A primitive representing a series of points connected by lines",
        vec![
            (
                "type",
                enumeration(
                    "foxglove.LineType",
                    "Drawing primitive to use for lines",
                    &[
                        (
                            "LINE_STRIP",
                            0,
                            "Connected line segments: 0-1, 1-2, ..., (n-1)-n",
                        ),
                        (
                            "LINE_LOOP",
                            1,
                            "Closed polygon: 0-1, 1-2, ..., (n-1)-n, n-0",
                        ),
                        (
                            "LINE_LIST",
                            2,
                            "Individual line segments: 0-1, 2-3, 4-5, ...",
                        ),
                    ],
                ),
            ),
            ("pose", pose("Origin of lines relative to reference frame")),
            ("thickness", number("Line thickness")),
            (
                "scale_invariant",
                boolean("Whether thickness is in screen pixels (true) or world units (false)"),
            ),
            ("points", array("Points along the line", point3("Point"))),
            ("color", color("Solid color to use for the whole line")),
            ("colors", array("Per-point colors", color("Color"))),
            (
                "indices",
                indices("Indices into the points and colors attribute arrays"),
            ),
        ],
    )
}

fn triangle_list_primitive() -> Value {
    object(
        "foxglove.TriangleListPrimitive",
        "A primitive representing a set of triangles or a surface tiled by triangles",
        vec![
            (
                "pose",
                pose("Origin of triangles relative to reference frame"),
            ),
            (
                "points",
                array(
                    "Vertices to use for triangles, interpreted as a list of triples",
                    point3("Point"),
                ),
            ),
            ("color", color("Solid color to use for the whole shape")),
            ("colors", array("Per-vertex colors", color("Color"))),
            (
                "indices",
                indices("Indices into the points and colors attribute arrays"),
            ),
        ],
    )
}

fn text_primitive() -> Value {
    object(
        "foxglove.TextPrimitive",
        "A primitive representing a text label",
        vec![
            (
                "pose",
                pose("Position of the center of the text box and orientation of the text"),
            ),
            (
                "billboard",
                boolean("Whether the text always faces the camera"),
            ),
            (
                "font_size",
                number("Font size (height of one line of text)"),
            ),
            (
                "scale_invariant",
                boolean("Whether font_size is in screen pixels (true) or world units (false)"),
            ),
            ("color", color("Color of the text")),
            ("text", string("Text")),
        ],
    )
}

fn model_primitive() -> Value {
    object(
        "foxglove.ModelPrimitive",
        "A primitive representing a 3D model file loaded from an external URL or embedded data",
        vec![
            ("pose", pose("Origin of model relative to reference frame")),
            (
                "scale",
                vector3("Scale factor to apply to the model along each axis"),
            ),
            (
                "color",
                color("Solid color to use for the whole model if override_color is true"),
            ),
            (
                "override_color",
                boolean("Whether to use color instead of the model's materials"),
            ),
            ("url", string("URL pointing to model file")),
            (
                "media_type",
                string("Media type of embedded model (e.g. model/gltf-binary)"),
            ),
            (
                "data",
                with_description(
                    json!({ "type": "string", "contentEncoding": "base64" }),
                    "Embedded model, base64-encoded",
                ),
            ),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schema_titles_are_the_well_known_names() {
        assert_eq!(
            FrameTransform::json_schema()["title"],
            FrameTransform::SCHEMA_NAME
        );
        assert_eq!(
            SceneUpdate::json_schema()["title"],
            SceneUpdate::SCHEMA_NAME
        );
        assert_eq!(Log::json_schema()["title"], Log::SCHEMA_NAME);
    }

    #[test]
    fn flat_schema_rejects_duplicate_and_empty_names() {
        let dup = [FlatField::f64("x", "m"), FlatField::bool("x", "")];
        assert_eq!(
            flat_record_schema("t", &dup),
            Err(FlatSchemaProblem::DuplicateName("x".into()))
        );
        let empty = [FlatField::f64("", "m")];
        assert_eq!(
            flat_record_schema("t", &empty),
            Err(FlatSchemaProblem::EmptyName { index: 0 })
        );
    }

    #[test]
    fn residual_pairs_add_a_threshold_per_residual() {
        let f = FlatField::residual_pairs(["r1x_alpha", "r2"]);
        let names: Vec<&str> = f.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(
            names,
            ["r1x_alpha", "r1x_alpha_threshold", "r2", "r2_threshold"]
        );
    }
}
