//! A channel's keys as glTF stores them, the data every part of the
//! export hands on (the document writes them).

/// A channel's keys for glTF: times, and per key 1 (STEP, LINEAR) or 3
/// (CUBICSPLINE: in-tangent, value, out-tangent) elements of `width`.
pub(super) struct Keys {
    pub(super) sampler: &'static str,
    pub(super) times: Vec<f64>,
    pub(super) elements: Vec<Vec<f64>>,
    pub(super) exact: bool,
    pub(super) measured: Option<f64>,
    pub(super) resampled: bool,
}
