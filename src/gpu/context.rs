//! The context: adapter, device, error sink, chunk limits, and the pipelines built once.

use super::*;

/// The largest chunks the device's limits allow: queries per dispatch
/// (one 16-byte result each per binding, and the workgroup count), segments
/// per binding.
fn device_limits(device: &wgpu::Device) -> ChunkLimits {
    let l = device.limits();
    let binding = l.max_storage_buffer_binding_size.min(l.max_buffer_size) as usize;
    ChunkLimits {
        max_queries: (binding / 16).min(WORKGROUP as usize * 65535 * 1024).max(1),
        max_segments: (binding / std::mem::size_of::<layout::PackedSegment>()).max(1),
        max_output_bytes: DEFAULT_MAX_OUTPUT,
    }
}

/// The layout entry of one slot of [`layout::STAGE_BINDINGS`] or
/// [`layout::SAMPLE_BINDINGS`].
fn layout_entry(binding: u32, slot: layout::Slot) -> wgpu::BindGroupLayoutEntry {
    let ty = match slot {
        layout::Slot::Uniform => wgpu::BufferBindingType::Uniform,
        layout::Slot::Read => wgpu::BufferBindingType::Storage { read_only: true },
        layout::Slot::ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
    };
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

async fn pick_adapter(instance: &wgpu::Instance) -> Result<wgpu::Adapter> {
    let adapters = instance.enumerate_adapters(wgpu::Backends::all()).await;
    if let Ok(want) = std::env::var("WGPU_ADAPTER_NAME") {
        let want = want.to_lowercase();
        let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
        return adapters
            .into_iter()
            .find(|a| a.get_info().name.to_lowercase().contains(&want))
            .ok_or_else(|| {
                Error::NoAdapter(format!(
                    "WGPU_ADAPTER_NAME={want} matches none of the adapters found: {names:?}"
                ))
            });
    }
    let opts = wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::from_env()
            .unwrap_or(wgpu::PowerPreference::HighPerformance),
        ..Default::default()
    };
    match instance.request_adapter(&opts).await {
        Ok(a) => Ok(a),
        Err(e) => adapters
            .into_iter()
            .next()
            .ok_or_else(|| Error::NoAdapter(e.to_string())),
    }
}

impl Gpu {
    /// Finds an adapter (honouring `WGPU_BACKEND`, `WGPU_ADAPTER_NAME` and
    /// `WGPU_POWER_PREF`), creates a device with the adapter's own limits and
    /// builds the pipelines.
    ///
    /// Errors: [`Error::NoAdapter`] (with how to get lavapipe),
    /// [`Error::Gpu`] when the device cannot be created.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn new() -> Result<Self> {
        pollster::block_on(Self::new_async())
    }

    /// [`Gpu::new`] without blocking, for both targets: natively any
    /// adapter wgpu finds, in a browser its WebGPU adapter (the page's
    /// `navigator.gpu`), with the adapter's own limits.
    ///
    /// Errors: [`Error::NoAdapter`] (natively with how to get lavapipe; in
    /// a browser without WebGPU), [`Error::Gpu`] when the device cannot be
    /// created.
    pub async fn new_async() -> Result<Self> {
        let desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        Self::on_instance(&wgpu::Instance::new(desc)).await
    }

    /// [`Gpu::new_async`] on the caller's wgpu instance (a page's, whose
    /// canvas surfaces must come from the instance the device does).
    ///
    /// Errors: as [`Gpu::new_async`].
    pub async fn on_instance(instance: &wgpu::Instance) -> Result<Self> {
        let adapter = pick_adapter(instance).await?;
        let info = adapter.get_info();
        let desc = wgpu::DeviceDescriptor {
            label: Some("inbetween"),
            // timestamps where the adapter has them (kernel-only timings)
            required_features: adapter.features() & wgpu::Features::TIMESTAMP_QUERY,
            required_limits: adapter.limits(),
            ..Default::default()
        };
        let (device, queue) = adapter
            .request_device(&desc)
            .await
            .map_err(|e| Error::Gpu(format!("cannot create a device on {}: {e}", info.name)))?;
        Self::build(device, queue, Some(info))
    }

    /// Uses the caller's device and queue (pipelines are built on them).
    pub fn from_device(device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Self> {
        Self::build(device.clone(), queue.clone(), None)
    }

    pub(super) fn build(
        device: wgpu::Device,
        queue: wgpu::Queue,
        info: Option<wgpu::AdapterInfo>,
    ) -> Result<Self> {
        let errors: Arc<Mutex<Vec<String>>> = Arc::default();
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut v) = sink.lock() {
                v.push(e.to_string());
            }
        }));
        let lost = errors.clone();
        device.set_device_lost_callback(move |reason, msg| {
            if let Ok(mut v) = lost.lock() {
                v.push(format!("device lost ({reason:?}): {msg}"));
            }
        });
        let scope = crate::gpu::wait::Scope::push(&device, wgpu::ErrorFilter::Validation);
        let bind_layout = |label: &str, table: &[(u32, layout::Slot)]| {
            let entries: Vec<wgpu::BindGroupLayoutEntry> = table
                .iter()
                .map(|&(b, slot)| layout_entry(b, slot))
                .collect();
            device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries: &entries,
            })
        };
        let layout = bind_layout("inbetween stage", &layout::STAGE_BINDINGS);
        let sample_layout = bind_layout("inbetween sample stage", &layout::SAMPLE_BINDINGS);
        let pipeline_layout = |l: &wgpu::BindGroupLayout| {
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("inbetween stage"),
                bind_group_layouts: &[Some(l)],
                immediate_size: 0,
            })
        };
        let (pl, spl) = (pipeline_layout(&layout), pipeline_layout(&sample_layout));
        let module = |name: &str, src: String| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(name),
                source: wgpu::ShaderSource::Wgsl(src.into()),
            })
        };
        let modules = Modules {
            eval: module("eval.wgsl", shaders::eval()),
            bezier: module("bezier.wgsl", shaders::bezier()),
            arclen: module("arclen.wgsl", shaders::arclen()),
            sample: module("sample.wgsl", shaders::sample()),
            skeleton: module("skeleton.wgsl", shaders::skeleton()),
            stage_layout: pl,
            sample_layout: spl,
        };
        if let Some(e) = scope.error() {
            return Err(Error::Gpu(format!("shader creation failed: {e}")));
        }
        let limits = device_limits(&device);
        let placeholder = || {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("unused binding"),
                size: 256,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::UNIFORM,
                mapped_at_creation: false,
            })
        };
        let placeholders = [placeholder(), placeholder()];
        let mapping = match info.as_ref().map(|i| i.device_type) {
            Some(wgpu::DeviceType::Cpu) => Mapping::Runs,
            _ => Mapping::Lanes,
        };
        Ok(Self {
            device,
            queue,
            info,
            layout,
            sample_layout,
            modules,
            pipelines: Default::default(),
            placeholders,
            mapping,
            limits,
            errors,
        })
    }

    /// The pipeline of `kernel`, built on first use (with `ROTATIONS`
    /// overridden to false for [`Kernel::rotations`] false).
    ///
    /// Errors: [`Error::Gpu`] when the driver refuses it.
    pub(super) fn pipeline(&self, kernel: Kernel) -> Result<&wgpu::ComputePipeline> {
        let cell = &self.pipelines[kernel.slot()];
        if let Some(p) = cell.get() {
            return Ok(p);
        }
        let m = &self.modules;
        let module = match kernel.stage.module() {
            "eval.wgsl" => &m.eval,
            "bezier.wgsl" => &m.bezier,
            "arclen.wgsl" => &m.arclen,
            "skeleton.wgsl" => &m.skeleton,
            _ => &m.sample,
        };
        let layout = if kernel.stage.bindings() == layout::SAMPLE_BINDINGS {
            &m.sample_layout
        } else {
            &m.stage_layout
        };
        let constants: &[(&str, f64)] = if kernel.rotations || !kernel.stage.has_tracks() {
            &[]
        } else {
            &[("ROTATIONS", 0.0)]
        };
        let scope = crate::gpu::wait::Scope::push(&self.device, wgpu::ErrorFilter::Validation);
        let p = self
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(kernel.stage.entry()),
                layout: Some(layout),
                module,
                entry_point: Some(kernel.stage.entry()),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants,
                    ..Default::default()
                },
                cache: None,
            });
        if let Some(e) = scope.error() {
            return Err(Error::Gpu(format!(
                "pipeline {} creation failed: {e}",
                kernel.stage.entry()
            )));
        }
        let _ = cell.set(p);
        cell.get()
            .ok_or_else(|| Error::Gpu("pipeline cache".into()))
    }

    /// How the grid and the tables map work to invocations (chosen from the
    /// adapter: [`Mapping::Runs`] on CPU-type adapters such as lavapipe,
    /// [`Mapping::Lanes`] elsewhere and for [`Gpu::from_device`]).
    pub fn mapping(&self) -> Mapping {
        self.mapping
    }

    /// Chooses the mapping (both give results equal to the f64 reference
    /// within the same bounds; the grid's are identical bit for bit).
    pub fn set_mapping(&mut self, mapping: Mapping) {
        self.mapping = mapping;
    }

    /// Whether the adapter is a CPU (lavapipe, SwiftShader, WARP): its
    /// kernels run on the cores the CPU paths use.
    pub fn is_cpu_adapter(&self) -> bool {
        self.info
            .as_ref()
            .is_some_and(|i| i.device_type == wgpu::DeviceType::Cpu)
    }

    /// The device.
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// The queue.
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// The adapter's description, when this context found it itself.
    pub fn adapter_info(&self) -> Option<&wgpu::AdapterInfo> {
        self.info.as_ref()
    }

    /// The chunk limits in force.
    pub fn chunk_limits(&self) -> ChunkLimits {
        self.limits
    }

    /// Sets smaller chunk limits (values are clamped to at least 1 and at
    /// most the device's own limits).
    pub fn set_chunk_limits(&mut self, limits: ChunkLimits) {
        let l = self.limits_from_device();
        self.limits = ChunkLimits {
            max_queries: limits.max_queries.clamp(1, l.max_queries),
            max_segments: limits.max_segments.clamp(1, l.max_segments),
            max_output_bytes: limits.max_output_bytes,
        };
    }

    pub(super) fn limits_from_device(&self) -> ChunkLimits {
        device_limits(&self.device)
    }

    pub(super) fn take_error(&self) -> Result<()> {
        let mut v = self
            .errors
            .lock()
            .map_err(|_| Error::Gpu("error sink poisoned".into()))?;
        if v.is_empty() {
            return Ok(());
        }
        let msg = v.join("; ");
        v.clear();
        Err(Error::Gpu(msg))
    }
}
