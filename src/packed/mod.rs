//! The packed level: the data contract between the tracks above and the two
//! engines below. Tracks, curves, profiles and queries are packed here into
//! `#[repr(C)]` structs (mirrored field for field by `shaders/shared/*.wgsl`,
//! checked by `tests/layout.rs`) with times as two-floats; the CPU engine
//! ([`crate::cpu`]) and the GPU engine ([`crate::gpu`]) both read this form
//! and neither imports the other.

pub mod batch;
pub mod curves;
pub mod layout;
pub mod profiles;
pub mod sample;

pub use batch::{Batch, Query, Samples, TrackInfo};
pub use curves::{CurveBatch, MAX_POINTS};
pub use profiles::{pack_profiles, profile_words};
pub use sample::check_sample_queries;
