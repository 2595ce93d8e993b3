//! `import inbetween`: tracks, baking, arc length, velocity control and
//! crowds with NumPy arrays in and out. Inputs of any float dtype and any
//! memory order are converted once; outputs are float64 from the CPU
//! reference (`Track.__call__`, `arc_length`, `sample` on the CPU) and
//! float32 from the f32 engines (`bake`, `grid`, the GPU, crowds). The GIL
//! is released while the engines run. Errors: `ValueError` for bad input
//! (the message names the channel and key as the command does), `OSError`
//! for files, `GpuError` (a `RuntimeError`) for the device.

use pyo3::prelude::*;

mod agents;
mod arclen;
mod batch;
mod convert;
mod crowd;
mod gltf;
mod gpu;
mod pickle;
mod skeleton;
mod tracks;

#[pymodule]
#[pyo3(name = "_inbetween")]
fn inbetween_py(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<tracks::Track>()?;
    m.add_class::<tracks::Rotation>()?;
    m.add_class::<gpu::Gpu>()?;
    m.add_class::<crowd::Crowd>()?;
    m.add_class::<batch::Batch>()?;
    m.add_class::<skeleton::Skeleton>()?;
    m.add_function(wrap_pyfunction!(skeleton::_skeleton_from_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(batch::bake, m)?)?;
    m.add_function(wrap_pyfunction!(batch::grid, m)?)?;
    m.add_function(wrap_pyfunction!(batch::_time_grid, m)?)?;
    m.add_function(wrap_pyfunction!(arclen::arc_length, m)?)?;
    m.add_function(wrap_pyfunction!(arclen::cubic_lengths, m)?)?;
    m.add_function(wrap_pyfunction!(arclen::sample, m)?)?;
    m.add_function(wrap_pyfunction!(arclen::table_intervals, m)?)?;
    m.add_function(wrap_pyfunction!(gltf::load_json, m)?)?;
    m.add_function(wrap_pyfunction!(gltf::load_gltf, m)?)?;
    m.add_function(wrap_pyfunction!(gltf::bake_gltf, m)?)?;
    m.add_function(wrap_pyfunction!(pickle::_track_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(pickle::_rotation_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(pickle::_crowd_from_state, m)?)?;
    m.add("GpuError", m.py().get_type::<convert::GpuError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
