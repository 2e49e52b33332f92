//! JSON schemas (encoding `jsonschema`) for flat records of named scalar fields. Every field
//! is `required` and no other field is allowed, so a schema check also catches a misspelt
//! field name. (The Foxglove well-known types and their schemas come from the Foxglove SDK.)

use serde_json::{Map, Value, json};

/// Encoding name of JSON-schema schemas in MCAP.
pub const JSON_SCHEMA_ENCODING: &str = "jsonschema";
/// Message encoding of JSON messages in MCAP.
pub const JSON_MESSAGE_ENCODING: &str = "json";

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

#[cfg(test)]
mod tests {
    use super::*;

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
