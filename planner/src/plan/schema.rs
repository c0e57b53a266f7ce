//! The published JSON Schema of the plan format, generated from the serde types.

use super::format::Plan;

/// Path of the committed schema, relative to the workspace root.
pub const PLAN_SCHEMA_PATH: &str = "plans/plan.schema.json";

/// The JSON Schema of [`Plan`], pretty-printed with a final newline (the committed file's text).
pub fn plan_schema_json() -> String {
    let schema = schemars::schema_for!(Plan);
    let mut text = serde_json::to_string_pretty(&schema).unwrap_or_default();
    text.push('\n');
    text
}
