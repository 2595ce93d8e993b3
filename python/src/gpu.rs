//! The GPU context a call may share, and `device=` as the calls take it.

use crate::convert::{py_err, value_error};
use inbetween::Error;
use inbetween::gpu::Gpu as CoreGpu;
use pyo3::prelude::*;
use std::sync::{Arc, Mutex};

/// The GPU a call may share: created on first use and kept.
pub(crate) static SHARED_GPU: Mutex<Option<Arc<CoreGpu>>> = Mutex::new(None);

pub(crate) fn shared_gpu() -> Result<Arc<CoreGpu>, Error> {
    let mut g = SHARED_GPU.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(g) = g.as_ref() {
        return Ok(g.clone());
    }
    let new = Arc::new(CoreGpu::new()?);
    *g = Some(new.clone());
    Ok(new)
}

/// A GPU context (adapter and device), created once and shared by the
/// calls that are given it (`device=gpu`).
#[pyclass(module = "inbetween", frozen)]
pub(crate) struct Gpu {
    pub(crate) inner: Arc<CoreGpu>,
}

#[pymethods]
impl Gpu {
    /// Opens the default adapter. Raises `GpuError` where there is none.
    #[new]
    fn new(py: Python<'_>) -> PyResult<Self> {
        let inner = py.detach(shared_gpu).map_err(py_err)?;
        Ok(Self { inner })
    }
    /// The adapter's name (e.g. "llvmpipe (LLVM 15.0.6, 256 bits)").
    #[getter]
    fn name(&self) -> String {
        self.inner
            .adapter_info()
            .map(|i| i.name.clone())
            .unwrap_or_default()
    }
    /// The graphics API wgpu uses ("Vulkan", "Metal", ...).
    #[getter]
    fn backend(&self) -> String {
        self.inner
            .adapter_info()
            .map(|i| format!("{:?}", i.backend))
            .unwrap_or_default()
    }
    /// Whether the adapter is a CPU-type one (lavapipe, SwiftShader,
    /// WARP): its kernels run on the cores the CPU path uses, so
    /// `device="auto"` takes the CPU.
    #[getter]
    fn is_cpu_adapter(&self) -> bool {
        self.inner.is_cpu_adapter()
    }
    fn __repr__(&self) -> String {
        format!("Gpu({:?}, {})", self.name(), self.backend())
    }
}

/// Where to compute: `None` for the CPU.
pub(crate) fn pick_device(device: &Bound<'_, PyAny>) -> PyResult<Option<Arc<CoreGpu>>> {
    if let Ok(g) = device.cast::<Gpu>() {
        return Ok(Some(g.get().inner.clone()));
    }
    let name: String = device
        .extract()
        .map_err(|_| value_error("device: 'auto', 'cpu', 'gpu' or an inbetween.Gpu"))?;
    match name.as_str() {
        "cpu" => Ok(None),
        "gpu" => shared_gpu().map(Some).map_err(py_err),
        "auto" => match shared_gpu().ok() {
            // a CPU-type adapter (lavapipe, SwiftShader, WARP) runs on the
            // cores the CPU path uses, and slower: the CPU, with a warning
            Some(g) if g.is_cpu_adapter() => {
                let name = g.adapter_info().map(|i| i.name.clone()).unwrap_or_default();
                let msg = std::ffi::CString::new(format!(
                    "device='auto': the GPU adapter '{name}' is a CPU-type adapter (software, on this machine's cores), slower than the CPU path: using the CPU (device='gpu' runs on it)"
                ))
                .unwrap_or_default();
                let py = device.py();
                PyErr::warn(
                    py,
                    &py.get_type::<pyo3::exceptions::PyUserWarning>(),
                    &msg,
                    1,
                )?;
                Ok(None)
            }
            g => Ok(g),
        },
        other => Err(value_error(format!(
            "device '{other}': expected 'auto', 'cpu', 'gpu' or an inbetween.Gpu"
        ))),
    }
}
