//! WGSL sources, each stage with `shaders/shared/types.wgsl` prepended (WGSL
//! has no includes).

/// The shared structs and functions.
pub const TYPES: &str = include_str!("../../shaders/shared/types.wgsl");

/// `shaders/eval.wgsl` with the shared part: entry points `grid` and `query`.
pub fn eval() -> String {
    format!("{TYPES}\n{}", include_str!("../../shaders/eval.wgsl"))
}

/// `shaders/bezier.wgsl` with the shared part: entry point `curve_points`.
pub fn bezier() -> String {
    format!("{TYPES}\n{}", include_str!("../../shaders/bezier.wgsl"))
}

/// Every stage by name, for validation.
pub fn all() -> Vec<(&'static str, String)> {
    vec![("eval.wgsl", eval()), ("bezier.wgsl", bezier())]
}
