//! `inbetween info`: the GPU wgpu finds (or why none), or a glTF file's
//! animations and channels.

use super::outln;
use inbetween::gpu::Gpu;
use inbetween::{Error, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub(super) struct InfoArgs {
    /// A .gltf or .glb file to list (without one: the GPU).
    pub(super) file: Option<PathBuf>,
    /// Normalise rotation keys that are not unit length instead of failing.
    #[arg(long)]
    pub(super) normalize: bool,
    /// Read buffer files wherever their URIs point (trusted files only).
    #[arg(long)]
    pub(super) allow_outside_folder: bool,
    /// Refuse what the glTF specification forbids but players accept.
    #[arg(long)]
    pub(super) strict: bool,
}

pub(super) fn info() -> Result<()> {
    let g = Gpu::new()?;
    let d = g.device();
    if let Some(i) = g.adapter_info() {
        outln!("adapter: {} ({:?}, {:?})", i.name, i.device_type, i.backend);
        outln!("driver: {} {}", i.driver, i.driver_info);
    }
    let l = d.limits();
    outln!(
        "max_storage_buffer_binding_size: {}",
        l.max_storage_buffer_binding_size
    );
    outln!("max_buffer_size: {}", l.max_buffer_size);
    outln!(
        "max_compute_workgroups_per_dimension: {}",
        l.max_compute_workgroups_per_dimension
    );
    outln!(
        "max_compute_invocations_per_workgroup: {}",
        l.max_compute_invocations_per_workgroup
    );
    outln!(
        "timestamp queries: {}",
        d.features().contains(wgpu::Features::TIMESTAMP_QUERY)
    );
    let c = g.chunk_limits();
    outln!(
        "chunks: at most {} queries per dispatch, {} segments per binding",
        c.max_queries,
        c.max_segments
    );
    Ok(())
}

/// Runs `info`: the GPU, or the glTF file given.
pub(super) fn run(a: &InfoArgs) -> Result<()> {
    match &a.file {
        Some(f) if super::gltf::is_gltf(f) => super::gltf::info(
            f,
            inbetween::gltf::GltfOptions {
                normalize_rotations: a.normalize,
                allow_outside_folder: a.allow_outside_folder,
                strict: a.strict,
            },
        ),
        Some(f) => Err(Error::Usage(format!(
            "{}: info reads .gltf and .glb files",
            f.display()
        ))),
        None => info(),
    }
}
