//! Files: JSON keyframe files, glTF animations in and bakes out.

use crate::arclen::profile_of;
use crate::convert::{py_err, value_error};
use crate::tracks::{Rotation, Track};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// Every channel and rotation channel of a JSON keyframe file, by name.
#[pyfunction]
pub(crate) fn load_json<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
) -> PyResult<Bound<'py, PyDict>> {
    let doc = py.detach(|| inbetween::json::load(&path)).map_err(py_err)?;
    let d = PyDict::new(py);
    for t in doc.clip.channels() {
        d.set_item(t.name(), Track { inner: t.clone() })?;
    }
    for r in &doc.rotations {
        d.set_item(r.name(), Rotation { inner: r.clone() })?;
    }
    Ok(d)
}

/// Bakes a JSON keyframe file into a glTF animation at `output` (`.glb`
/// or `.gltf`), as `inbetween bake` does, and returns its report: one dict
/// per channel (`channel`, `node`, `path`, `sampler`, `keys`, `exact`,
/// `resampled`, `measured_error`, `note`). `target`: "generic" (CUBICSPLINE
/// keys, as the specification plays them) or "blender" (LINEAR keys placed
/// so that Blender's importer, which drops CUBICSPLINE tangents and
/// interpolates quaternions component-wise, plays them within
/// `max_error`). `profile`: a name or `(τ, s)` points re-timing the
/// translations.
#[pyfunction]
#[pyo3(signature = (path, output, max_error = 1e-4, rate = None, profile = None, name = "animation", target = "generic"))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn bake_gltf<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    output: std::path::PathBuf,
    max_error: f64,
    rate: Option<f64>,
    profile: Option<Bound<'py, PyAny>>,
    name: &str,
    target: &str,
) -> PyResult<Bound<'py, PyList>> {
    use inbetween::gltf::{ExportOptions, ExportTarget, GltfExport};
    let target = match target {
        "generic" => ExportTarget::Generic,
        "blender" => ExportTarget::Blender,
        other => {
            return Err(value_error(format!(
                "target '{other}': expected 'generic' or 'blender'"
            )));
        }
    };
    let glb = match output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
    {
        Some(e) if e == "glb" => true,
        Some(e) if e == "gltf" => false,
        _ => {
            return Err(value_error(format!(
                "output {}: a .glb or .gltf file",
                output.display()
            )));
        }
    };
    let options = ExportOptions {
        max_error,
        rate,
        profile: profile.as_ref().map(profile_of).transpose()?,
        name: name.to_owned(),
        target,
    };
    let export = py
        .detach(|| {
            let doc = inbetween::json::load(&path)?;
            let export = GltfExport::from_document(&doc, &options)?;
            let bytes = if glb {
                export.to_glb()?
            } else {
                export.to_gltf()?
            };
            std::fs::write(&output, bytes).map_err(|e| inbetween::Error::io(&output, e))?;
            Ok::<_, inbetween::Error>(export)
        })
        .map_err(py_err)?;
    let list = PyList::empty(py);
    for r in &export.report {
        let d = PyDict::new(py);
        d.set_item("channel", &r.channel)?;
        d.set_item("node", &r.node)?;
        d.set_item("path", r.path.name())?;
        d.set_item("sampler", r.sampler)?;
        d.set_item("keys", r.keys)?;
        d.set_item("exact", r.exact)?;
        d.set_item("resampled", r.resampled)?;
        d.set_item("measured_error", r.measured_error)?;
        d.set_item("note", r.note.as_deref())?;
        list.append(d)?;
    }
    Ok(list)
}

/// The channels of one animation of a glTF file (`.gltf`, `.glb`), by
/// name: `node/translation` and `node/scale` as `Track`s, `node/rotation`
/// as `Rotation`s, `node/weights` as a list of `Track`s of up to four
/// weights each. `animation`: a name or index (needed when the file has
/// several). What was not imported, and what the specification forbids
/// but was read, come as `UserWarning`s; `strict=True` refuses the latter.
#[pyfunction]
#[pyo3(signature = (path, animation = None, normalize = false, strict = false))]
pub(crate) fn load_gltf<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    animation: Option<&str>,
    normalize: bool,
    strict: bool,
) -> PyResult<Bound<'py, PyDict>> {
    use inbetween::gltf::{ChannelTracks, GltfOptions};
    let opts = GltfOptions {
        normalize_rotations: normalize,
        strict,
        ..Default::default()
    };
    let f = py
        .detach(|| inbetween::gltf::load(&path, opts))
        .map_err(py_err)?;
    // what was not imported, and what the specification forbids but was
    // read anyway, as Python warnings
    let warn = py.import("warnings")?;
    for (what, list) in [
        ("not imported", &f.unsupported),
        (
            "read although the glTF specification forbids it (strict=True refuses it)",
            &f.notices,
        ),
    ] {
        for item in list {
            warn.call_method1("warn", (format!("{}: {what}: {item}", path.display()),))?;
        }
    }
    let anim = match animation {
        Some(a) => f
            .animation(a)
            .ok_or_else(|| value_error(format!("{}: no animation '{a}'", path.display())))?,
        None if f.animations.len() == 1 => &f.animations[0],
        None => {
            return Err(value_error(format!(
                "{}: {} animations; name one with animation=",
                path.display(),
                f.animations.len()
            )));
        }
    };
    let d = PyDict::new(py);
    for c in &anim.channels {
        match &c.tracks {
            ChannelTracks::Vector(t) => d.set_item(c.name(), Track { inner: t.clone() })?,
            ChannelTracks::Rotation(r) => d.set_item(c.name(), Rotation { inner: r.clone() })?,
            ChannelTracks::Weights { tracks, .. } => {
                let list: Vec<Track> = tracks.iter().map(|t| Track { inner: t.clone() }).collect();
                d.set_item(c.name(), list)?
            }
        }
    }
    Ok(d)
}
