//! Skeletons: a glTF skin's joint and skinning matrices for many times.

use crate::convert::{py_err, value_error};
use crate::gpu::pick_device;
use inbetween::cpu::fast::Threads;
use inbetween::skeleton::{Blend, Pose, Skeleton as Core, Space, Wrap};
use numpy::ndarray::Array4;
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLike1};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

/// A glTF skin: its joints, the nodes above them, and the file's
/// animations as clips. Pickles by the file's bytes and the skin's index.
#[pyclass(module = "inbetween", frozen)]
pub(crate) struct Skeleton {
    inner: Core,
    bytes: Vec<u8>,
    skin: usize,
}

/// The skeleton of skin `skin` (a name, an index, or None for the only
/// one) of a glTF file's bytes.
fn build(
    py: Python<'_>,
    bytes: Vec<u8>,
    label: &str,
    skin: Option<&Bound<'_, PyAny>>,
) -> PyResult<Skeleton> {
    let file = py
        .detach(|| {
            inbetween::gltf::from_slice(
                &bytes,
                None,
                label,
                inbetween::gltf::GltfOptions::default(),
            )
        })
        .map_err(py_err)?;
    let names = || {
        file.skins
            .iter()
            .map(|s| format!("'{}'", s.name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let index = match skin {
        None if file.skins.len() == 1 => 0,
        None => {
            return Err(value_error(format!(
                "{label}: {} skins ({}); choose one with skin=",
                file.skins.len(),
                names()
            )));
        }
        Some(s) => {
            if let Ok(i) = s.extract::<usize>() {
                i
            } else {
                let n: String = s
                    .extract()
                    .map_err(|_| value_error("skin: a name or an index"))?;
                file.skins.iter().position(|x| x.name == n).ok_or_else(|| {
                    value_error(format!("{label}: no skin '{n}'; it has {}", names()))
                })?
            }
        }
    };
    let inner = Core::from_gltf(&file, index).map_err(py_err)?;
    Ok(Skeleton {
        inner,
        bytes,
        skin: index,
    })
}

#[pymethods]
impl Skeleton {
    /// The skin `skin` (name or index; None: the file's only skin) of a
    /// `.gltf` with embedded buffers or a `.glb`.
    #[staticmethod]
    #[pyo3(signature = (path, skin = None))]
    fn from_gltf(
        py: Python<'_>,
        path: std::path::PathBuf,
        skin: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let bytes = std::fs::read(&path).map_err(|e| py_err(inbetween::Error::io(&path, e)))?;
        build(py, bytes, &path.display().to_string(), skin)
    }

    /// The clips' names (the file's animations, in order).
    #[getter]
    fn clips(&self) -> Vec<String> {
        self.inner.clips.iter().map(|c| c.name.clone()).collect()
    }

    /// The joints' names, in the skin's order.
    #[getter]
    fn joints(&self) -> Vec<String> {
        self.inner
            .joint_names()
            .into_iter()
            .map(str::to_owned)
            .collect()
    }

    /// Number of joints.
    fn __len__(&self) -> usize {
        self.inner.joints.len()
    }

    /// Every joint's matrix at each of `times` under `clip` (a name or an
    /// index): a `(T, J, 3, 4)` array, the top three rows of each 4×4.
    /// `space`: "skin" (world × inverse bind matrix) or "world"; `wrap`:
    /// "clamp" or "loop" into the clip's range; `blend`: `(clip, times,
    /// weight)` blends each pose towards another clip (its own times, one
    /// per time; weight 0..1). `device`: "cpu" (the f32 mirror on all
    /// threads; float32), "reference" (f64), "gpu", "auto" or an
    /// `inbetween.Gpu` (float32).
    #[pyo3(signature = (clip, times, space = "skin", wrap = "clamp", blend = None, device = None))]
    #[allow(clippy::too_many_arguments)]
    fn joint_matrices<'py>(
        &self,
        py: Python<'py>,
        clip: &Bound<'py, PyAny>,
        times: PyArrayLike1<'py, f64, AllowTypeChange>,
        space: &str,
        wrap: &str,
        blend: Option<(
            Bound<'py, PyAny>,
            PyArrayLike1<'py, f64, AllowTypeChange>,
            f64,
        )>,
        device: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let sk = &self.inner;
        let clip_of = |c: &Bound<'py, PyAny>| -> PyResult<usize> {
            if let Ok(i) = c.extract::<usize>() {
                return Ok(i);
            }
            let n: String = c
                .extract()
                .map_err(|_| value_error("clip: a name or an index"))?;
            sk.clip(&n).ok_or_else(|| {
                value_error(format!("no clip '{n}'; the clips are {:?}", self.clips()))
            })
        };
        let space = match space {
            "skin" => Space::Skin,
            "world" => Space::World,
            o => {
                return Err(value_error(format!(
                    "space '{o}': expected 'skin' or 'world'"
                )));
            }
        };
        let wrap = match wrap {
            "clamp" => Wrap::Clamp,
            "loop" => Wrap::Loop,
            o => {
                return Err(value_error(format!(
                    "wrap '{o}': expected 'clamp' or 'loop'"
                )));
            }
        };
        let c = clip_of(clip)?;
        let ts = times.as_array();
        let blend = match &blend {
            Some((bc, bt, w)) => {
                let bt = bt.as_array();
                if bt.len() != ts.len() {
                    return Err(value_error(format!(
                        "blend: {} times for {} times",
                        bt.len(),
                        ts.len()
                    )));
                }
                Some((clip_of(bc)?, bt.to_vec(), *w))
            }
            None => None,
        };
        let poses: Vec<Pose> = ts
            .iter()
            .enumerate()
            .map(|(i, &t)| Pose {
                blend: blend.as_ref().map(|(bc, bt, w)| Blend {
                    clip: *bc,
                    time: bt[i],
                    weight: *w,
                }),
                ..Pose::new(c, t, wrap)
            })
            .collect();
        let j = sk.joints.len();
        let shape = (poses.len(), j, 3, 4);
        let reference = device
            .map(|d| d.extract::<String>().is_ok_and(|s| s == "reference"))
            .unwrap_or(false);
        if reference {
            let m = py
                .detach(|| sk.joint_matrices_f64(&poses, space))
                .map_err(py_err)?;
            let flat: Vec<f64> = m.into_iter().flatten().collect();
            let a = Array4::from_shape_vec(shape, flat).map_err(|e| value_error(e.to_string()))?;
            return Ok(a.into_pyarray(py).into_any());
        }
        let gpu = match device {
            Some(d) => pick_device(d)?,
            None => None,
        };
        let m = py
            .detach(|| match &gpu {
                Some(g) => {
                    let up = g.upload_skeleton(sk)?;
                    g.read_palette(&g.joint_matrices(&up, &poses, space)?)
                }
                None => sk.joint_matrices(&poses, space, Threads::All),
            })
            .map_err(py_err)?;
        let flat: Vec<f32> = m.into_iter().flatten().collect();
        let a = Array4::from_shape_vec(shape, flat).map_err(|e| value_error(e.to_string()))?;
        Ok(a.into_pyarray(py).into_any())
    }

    fn __repr__(&self) -> String {
        format!(
            "Skeleton('{}', {} joints, clips {:?})",
            self.inner.name,
            self.inner.joints.len(),
            self.clips()
        )
    }

    /// Pickles by the file's bytes and the skin's index.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let f = py.import("inbetween")?.getattr("_skeleton_from_bytes")?;
        let args = (PyBytes::new(py, &self.bytes), self.skin);
        (f, args).into_pyobject(py).map(Bound::into_any)
    }
}

/// Rebuilds a skeleton pickled by `Skeleton.__reduce__` (not API).
#[pyfunction]
pub(crate) fn _skeleton_from_bytes(
    py: Python<'_>,
    data: Vec<u8>,
    skin: usize,
) -> PyResult<Skeleton> {
    let index = skin.into_pyobject(py)?.into_any();
    build(py, data, "pickled skeleton", Some(&index))
}
