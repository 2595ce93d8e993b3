//! WGSL sources, each stage with its shared parts prepended (WGSL has no
//! includes): `shaders/shared/types.wgsl` always, `shaders/shared/rotation.wgsl`
//! and `shaders/shared/track.wgsl` for the stages that evaluate tracks,
//! `shaders/shared/output.wgsl` (the output bindings, `store`, `WORKGROUP`)
//! for the stages that write values and derivatives.

/// The shared structs and functions.
pub const TYPES: &str = include_str!("../../shaders/shared/types.wgsl");
/// Track bindings and `eval_track`.
pub const TRACK: &str = include_str!("../../shaders/shared/track.wgsl");
/// Rotation segments (`rotation_eval`), used by `eval_track`.
pub const ROTATION: &str = include_str!("../../shaders/shared/rotation.wgsl");
/// The value and derivative outputs, `store`, `flat_index` and `WORKGROUP`.
pub const OUTPUT: &str = include_str!("../../shaders/shared/output.wgsl");

fn with_track(stage: &str) -> String {
    format!("{TYPES}\n{ROTATION}\n{TRACK}\n{stage}")
}

/// `shaders/eval.wgsl`: entry points `grid` and `query`.
pub fn eval() -> String {
    with_track(&format!(
        "{OUTPUT}\n{}",
        include_str!("../../shaders/eval.wgsl")
    ))
}

/// `shaders/arclen.wgsl`: entry point `build_tables`.
pub fn arclen() -> String {
    with_track(include_str!("../../shaders/arclen.wgsl"))
}

/// `shaders/sample.wgsl`: entry point `sample`.
pub fn sample() -> String {
    with_track(&format!(
        "{OUTPUT}\n{}",
        include_str!("../../shaders/sample.wgsl")
    ))
}

/// `shaders/skeleton.wgsl`: entry point `joints`.
pub fn skeleton() -> String {
    with_track(&format!(
        "{OUTPUT}\n{}",
        include_str!("../../shaders/skeleton.wgsl")
    ))
}

/// `shaders/bezier.wgsl`: entry point `curve_points`.
pub fn bezier() -> String {
    format!(
        "{TYPES}\n{OUTPUT}\n{}",
        include_str!("../../shaders/bezier.wgsl")
    )
}

/// Every stage by name, for validation.
pub fn all() -> Vec<(&'static str, String)> {
    vec![
        ("eval.wgsl", eval()),
        ("arclen.wgsl", arclen()),
        ("sample.wgsl", sample()),
        ("bezier.wgsl", bezier()),
        ("skeleton.wgsl", skeleton()),
    ]
}

/// A compute pipeline the crate creates ([`pipelines`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pipeline {
    /// Its module, a name of [`all`].
    pub module: &'static str,
    /// Its entry point.
    pub entry: &'static str,
    /// Its bind group's layout (group 0): binding and kind.
    pub bindings: &'static [(u32, crate::packed::layout::Slot)],
    /// Whether it is also made with the override `ROTATIONS` set to 0 (the
    /// variant for batches without rotation tracks).
    pub rotation_free: bool,
}

/// Every compute pipeline the crate creates, from the table its GPU
/// context builds them by, so that a check of these (another WebGPU
/// implementation's compiler, say) checks what runs.
pub fn pipelines() -> Vec<Pipeline> {
    super::Stage::ALL
        .iter()
        .map(|&s| Pipeline {
            module: s.module(),
            entry: s.entry(),
            bindings: s.bindings(),
            rotation_free: s.has_tracks(),
        })
        .collect()
}
