//! The JSON Schema of the spec (`cspr schema`), for editors and checks.
//!
//! The serde raw types of [`crate::spec`] derive their schemas; the two
//! fields that `validate` dispatches by hand (`robot`, `trajectory`, both
//! `serde_json::Value`) get theirs here, mirroring that dispatch:
//! - `robot`: a preset name | a preset object (has `preset`) | a custom robot;
//! - `trajectory`: one of the families, selected by `type` (`if`/`then`
//!   branches, so errors point inside the chosen family).
//!
//! A new trajectory family adds one line to [`trajectory`].

use crate::spec::{
    PLATFORM_TYPES, PRESET_NAMES, RawPath, RawPeriodic, RawPointToPoint, RawPreset, RawRobot,
    RawSequence, RawSpec,
};
use schemars::{JsonSchema, Schema, SchemaGenerator, json_schema};
use serde_json::{Value, json};

/// The spec's schema (JSON Schema 2020-12), as printed by `cspr schema`.
pub fn spec_schema() -> Value {
    schemars::generate::SchemaSettings::draft2020_12()
        .into_generator()
        .into_root_schema_for::<RawSpec>()
        .to_value()
}

/// `if type == name then schema`: a discriminated branch, so validators
/// report errors inside the chosen branch (not just "no `oneOf` matched").
fn branch(name: &str, schema: Schema) -> Value {
    let mut then = schema.to_value();
    then["properties"]["type"] = json!({"const": name});
    json!({
        "if": {"properties": {"type": {"const": name}}, "required": ["type"]},
        "then": then,
    })
}

/// `trajectory`: one of the families, by `type`.
pub(crate) fn trajectory(g: &mut SchemaGenerator) -> Schema {
    let families = [
        ("periodic", RawPeriodic::json_schema(g)),
        ("sequence", RawSequence::json_schema(g)),
        ("point_to_point", RawPointToPoint::json_schema(g)),
        ("path", RawPath::json_schema(g)),
    ];
    let names: Vec<&str> = families.iter().map(|f| f.0).collect();
    let branches: Vec<Value> = families.into_iter().map(|(n, s)| branch(n, s)).collect();
    json_schema!({
        "description": "The motion to plan; `type` selects the family.",
        "type": "object",
        "required": ["type"],
        "properties": {"type": {"enum": names, "description":
            "the trajectory family: `periodic` (Ch. 2–4), `sequence` (Ch. 7: from rest through periodic items back to rest) or `point_to_point` (Ch. 5–6)"}},
        "allOf": branches,
    })
}

/// `robot`: a preset name, a preset object (has `preset`), or a custom robot.
pub(crate) fn robot(g: &mut SchemaGenerator) -> Schema {
    let preset = RawPreset::json_schema(g).to_value();
    let custom = RawRobot::json_schema(g).to_value();
    json_schema!({
        "if": {"type": "string"},
        "then": {"enum": PRESET_NAMES, "description":
            "a robot preset: `laval-3dof` (point mass on 3 cables, Table 2.1), `laval-planar` (planar platform, Fig. 3.4, L = 1 m) or `laval-6dof` (6 cables, Table 4.1, d = 0.035 m)"},
        "else": {
            "if": {"type": "object", "required": ["preset"]},
            "then": preset,
            "else": {
                "if": {"type": "object", "required": ["file"]},
                "then": {"type": "object", "additionalProperties": false,
                    "properties": {"file": {"type": "string",
                        "description": "a robot file (the robot object, e.g. written by `cspr import`), relative to the spec's folder"}},
                    "required": ["file"]},
                "else": custom,
            },
        },
    })
}

pub(crate) fn blend(_: &mut SchemaGenerator) -> Schema {
    json_schema!({"type": "string", "enum": ["quintic", "septic"]})
}

pub(crate) fn intermediate_points(_: &mut SchemaGenerator) -> Schema {
    json_schema!({"type": "string", "enum": ["auto", "none"]})
}

pub(crate) fn swing_choice(_: &mut SchemaGenerator) -> Schema {
    json_schema!({"type": "string", "enum": ["margin", "time"]})
}

pub(crate) fn path_curve(_: &mut SchemaGenerator) -> Schema {
    json_schema!({"type": "string", "enum": ["spline", "blend"]})
}

pub(crate) fn preset_name(_: &mut SchemaGenerator) -> Schema {
    json_schema!({"type": "string", "enum": PRESET_NAMES, "description":
        "`laval-3dof` (Table 2.1), `laval-planar` (Fig. 3.4; `l_m`) or `laval-6dof` (Table 4.1; `d_m`)"})
}

pub(crate) fn platform_type(_: &mut SchemaGenerator) -> Schema {
    json_schema!({"type": "string", "enum": PLATFORM_TYPES,
        "description": "point_mass (3 DOF), planar (x, y, θ; x down) or rigid (6 DOF)"})
}

pub(crate) fn inertia(_: &mut SchemaGenerator) -> Schema {
    let row = json!({"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3});
    json_schema!({
        "oneOf": [
            {"type": "number", "exclusiveMinimum": 0, "description": "I_zz (planar)"},
            {"type": "array", "items": {"type": "number", "exclusiveMinimum": 0}, "minItems": 3, "maxItems": 3,
             "description": "principal moments [I_xx, I_yy, I_zz]"},
            {"type": "array", "items": row, "minItems": 3, "maxItems": 3, "description": "3×3 symmetric matrix"},
        ]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_and_trajectory_are_composed() {
        let s = spec_schema();
        let props = &s["properties"];
        assert_eq!(props["robot"]["then"]["enum"][0], json!("laval-3dof"));
        let fams = props["trajectory"]["allOf"].as_array().unwrap();
        assert!(
            fams.iter()
                .any(|f| f["then"]["properties"]["type"]["const"] == "periodic")
        );
        assert_eq!(s["additionalProperties"], json!(false));
    }
}
