//! `inbetween info`: the GPU wgpu finds (or why none), or a glTF file's
//! animations and channels.

use super::output::outln;
use inbetween::gpu::Gpu;
use inbetween::{Error, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub(super) struct InfoArgs {
    /// A .gltf or .glb file to list (without one: the GPU).
    pub(super) file: Option<PathBuf>,
    #[command(flatten)]
    pub(super) gltf: super::gltf::GltfArgs,
    /// Write every WGSL module the crate composes into this folder (one
    /// `.wgsl` file each, `render.wgsl` among them) with `pipelines.json`,
    /// the compute pipelines made from them (module, entry point, bind group
    /// layout, whether a `ROTATIONS = 0` variant is made), for checking them
    /// under another WebGPU's compiler. Needs no GPU.
    #[arg(long, value_name = "DIR", conflicts_with = "file")]
    pub(super) wgsl: Option<PathBuf>,
}

/// `info --wgsl DIR`: the composed modules and the pipelines made of them.
fn write_wgsl(dir: &std::path::Path) -> Result<()> {
    use inbetween::gpu::shaders;
    use inbetween::packed::layout::Slot;
    let io = |e: std::io::Error| {
        let why = if dir.exists() && !dir.is_dir() {
            "not a folder".to_owned()
        } else {
            e.to_string()
        };
        Error::Output(format!("--wgsl {}: {why}", dir.display()))
    };
    std::fs::create_dir_all(dir).map_err(io)?;
    let mut modules = shaders::all();
    modules.push(("render.wgsl", inbetween::render::SHADER.to_string()));
    // each file written beside its place and renamed into it ([`Output`]):
    // a module that cannot be written whole leaves the one there as it was
    for (name, src) in &modules {
        super::output::emit(Some(&dir.join(name)), src)?;
    }
    let pipelines: Vec<serde_json::Value> = shaders::pipelines()
        .iter()
        .map(|p| {
            let bindings: Vec<serde_json::Value> = p
                .bindings
                .iter()
                .map(|&(b, slot)| {
                    let kind = match slot {
                        Slot::Uniform => "uniform",
                        Slot::Read => "read-only-storage",
                        Slot::ReadWrite => "storage",
                    };
                    serde_json::json!({"binding": b, "type": kind})
                })
                .collect();
            serde_json::json!({
                "module": p.module,
                "entry": p.entry,
                "bindings": bindings,
                "rotation_free": p.rotation_free,
            })
        })
        .collect();
    let names: Vec<&str> = modules.iter().map(|m| m.0).collect();
    let manifest = serde_json::json!({"modules": names, "pipelines": pipelines});
    let text = serde_json::to_string_pretty(&manifest).map_err(|e| Error::Output(e.to_string()))?;
    super::output::emit(Some(&dir.join("pipelines.json")), &text)?;
    outln!(
        "{}: {} modules, {} compute pipelines",
        dir.display(),
        modules.len(),
        pipelines.len()
    );
    Ok(())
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
    if let Some(dir) = &a.wgsl {
        return write_wgsl(dir);
    }
    match &a.file {
        Some(f) if super::gltf::is_gltf(f) => super::gltf::info(f, a.gltf.options()),
        Some(f) => Err(Error::Usage(format!(
            "{}: info reads .gltf and .glb files",
            f.display()
        ))),
        None => info(),
    }
}
