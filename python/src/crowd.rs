//! Crowds: agents on paths, frames of positions, headings and particles.

use crate::agents::{agents_of, particle_groups};
use crate::arclen::profile_of;
use crate::convert::{contiguous, py_err, shaped, value_error};
use crate::gpu::pick_device;
use crate::tracks::Track;
use inbetween::Profile;
use inbetween::crowd::LoopMode;
use inbetween::gpu::Gpu as CoreGpu;
use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLike1};
use pyo3::prelude::*;
use std::sync::{Arc, Mutex};

/// Agents on paths: each moves along its path at a velocity profile,
/// starting at its time, taking its duration, then stopping, repeating or
/// going back and forth.
/// (Safe from any number of threads at once: the CPU path shares the
/// crowd, and the GPU's frames of one crowd take their turn on its
/// upload.)
#[pyclass(module = "inbetween", frozen)]
pub(crate) struct Crowd {
    pub(crate) cf: inbetween::crowd::CrowdFile,
    pub(crate) gpu: Option<(Arc<CoreGpu>, Mutex<inbetween::gpu::GpuCrowd>)>,
    pub(crate) dim: usize,
    /// The characters' palettes on the GPU, uploaded on first use.
    pub(crate) characters: Mutex<Option<inbetween::gpu::GpuCharacters>>,
}

#[pymethods]
impl Crowd {
    /// `paths`: a list of `Track`s (piecewise, 1 to 4 components);
    /// `profiles`: names ("constant", "ease-sine", "ease:A,B") or `(τ, s)`
    /// tables; `agents`: a dict of arrays or a structured array with fields
    /// `path`, `profile` (indices), `start`, `duration` (seconds) and
    /// optionally `loop` (0 once, 1 repeat, 2 ping-pong) and `offset`
    /// (length units to the left of the heading: the left normal on 2-D
    /// paths, `up × heading` on 3-D ones; `up` a 3-vector, +Y by default)
    /// and `particle` (an index into `particles`, -1 for a walker: a
    /// particle lives on `[start, start + duration)`, loop 0). `particles`:
    /// a list of groups, each a dict of attribute name to `Track` over the
    /// particle's age in `[0, 1]` (what `frames` returns with `alive`).
    /// The GPU (`device`) gets the crowd uploaded once; frames reuse it.
    /// `table`: arc-length table intervals per path (256 by default), or
    /// `"auto"` for each path's own count, the fewest (a power of two
    /// from 8, at most 4096) that put agents within `table_tolerance` of
    /// the path's length (1e-6 by default) of the exact constant-speed
    /// point with `newton` Newton steps (1 by default, 0 to 255); the
    /// counts are in `table_intervals`.
    #[new]
    #[pyo3(signature = (paths, profiles, agents, device = None, up = None, particles = None, table = None, newton = None, table_tolerance = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        paths: Vec<PyRef<'_, Track>>,
        profiles: &Bound<'_, PyAny>,
        agents: &Bound<'_, PyAny>,
        device: Option<&Bound<'_, PyAny>>,
        up: Option<[f64; 3]>,
        particles: Option<Vec<std::collections::HashMap<String, PyRef<'_, Track>>>>,
        table: Option<&Bound<'_, PyAny>>,
        newton: Option<u32>,
        table_tolerance: Option<f64>,
    ) -> PyResult<Self> {
        let table = table_size_of(table, table_tolerance)?;
        let newton = newton.unwrap_or(inbetween::crowd::Crowd::DEFAULT_NEWTON);
        let paths: Vec<inbetween::Track> = paths.iter().map(|t| t.inner.clone()).collect();
        let dim = paths.iter().map(|t| t.dim()).max().unwrap_or(1);
        let profs: Vec<Profile> = profiles
            .try_iter()?
            .map(|p| profile_of(&p?))
            .collect::<PyResult<_>>()?;
        let (agents, kind) = agents_of(agents)?;
        let loops: Vec<LoopMode> = agents.iter().map(|a| a.loop_mode).collect();
        let crowd = py
            .detach(|| {
                let c = inbetween::crowd::Crowd::with_table(paths, profs, agents, table, newton)?;
                match up {
                    Some(u) => c.with_up(glam::DVec3::from_array(u)),
                    None => Ok(c),
                }
            })
            .map_err(py_err)?;
        let (attributes, groups, group) =
            particle_groups(particles.unwrap_or_default(), &loops, &kind)?;
        let cf = inbetween::crowd::CrowdFile {
            paths: (0..crowd.paths().len())
                .map(|i| format!("path{i}"))
                .collect(),
            profiles: (0..crowd.profiles().len())
                .map(|i| format!("profile{i}"))
                .collect(),
            attributes,
            group,
            groups,
            crowd,
            source: None,
            characters: Default::default(),
        };
        cf.check().map_err(py_err)?;
        Self::with_device(py, cf, device, dim)
    }

    /// A crowd file (JSON, `"version": 1`: paths inline or referenced,
    /// profiles, agents and seeded emitters; see the README's "Crowd
    /// files"). References are read from the file's folder only unless
    /// `allow_outside_folder`. Raises `ValueError` at the line and column
    /// of what is wrong, `OSError` when a file cannot be read.
    #[staticmethod]
    #[pyo3(signature = (path, device = None, allow_outside_folder = false))]
    fn from_file(
        py: Python<'_>,
        path: std::path::PathBuf,
        device: Option<&Bound<'_, PyAny>>,
        allow_outside_folder: bool,
    ) -> PyResult<Self> {
        let cf = py
            .detach(|| inbetween::crowd::file::load(&path, allow_outside_folder))
            .map_err(py_err)?;
        let dim = cf.crowd.paths().iter().map(|t| t.dim()).max().unwrap_or(1);
        Self::with_device(py, cf, device, dim)
    }

    /// Each path's arc-length table intervals (all the same unless the
    /// crowd was made with `table="auto"` or from a file with
    /// `"table": "auto"`).
    #[getter]
    fn table_intervals(&self) -> Vec<usize> {
        self.cf.crowd.table_intervals().to_vec()
    }

    /// With `table="auto"`, the largest position error (of the path's
    /// length) measured with each path's chosen table; empty otherwise.
    #[getter]
    fn table_errors(&self) -> Vec<f64> {
        self.cf
            .crowd
            .auto_choices()
            .iter()
            .map(|c| c.error)
            .collect()
    }

    /// Each agent's offset where its lane is narrowest: the given one, or
    /// less where its path turns too tightly for all of its side's lanes
    /// (the widest narrowed to 0.9 of the turn's radius, the others with
    /// it), so that no lane folds back.
    #[getter]
    fn lane_narrowest(&self) -> Vec<f64> {
        let c = &self.cf.crowd;
        (0..c.agents().len()).map(|i| c.lane_narrowest(i)).collect()
    }

    /// Number of agents.
    fn __len__(&self) -> usize {
        self.cf.crowd.agents().len()
    }

    /// Pickles by the crowd's description (paths by their keys, profiles,
    /// agents, up, table size, Newton steps, particle attributes), not by
    /// its tables or GPU buffers: `pickle.loads` builds the same crowd on
    /// the CPU, whose frames equal this one's CPU frames bit for bit.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let cf = &self.cf;
        if cf.characters.any() {
            return Err(value_error(
                "a crowd with characters does not pickle (its characters are glTF skins): load it again with Crowd.from_file".to_owned(),
            ));
        }
        let c = &cf.crowd;
        let paths: Vec<Track> = c
            .paths()
            .iter()
            .map(|t| Track { inner: t.clone() })
            .collect();
        let profiles: Vec<(u8, Vec<f64>)> = c
            .profiles()
            .iter()
            .map(|p| match p {
                Profile::Constant => (0, vec![]),
                Profile::EaseInOutSine => (1, vec![]),
                Profile::Ease { ease_in, ease_out } => (2, vec![*ease_in, *ease_out]),
                Profile::Table(pts) => (3, pts.iter().flat_map(|&(a, b)| [a, b]).collect()),
            })
            .collect();
        let mut rows = Vec::with_capacity(c.agents().len() * 7);
        for (a, g) in c.agents().iter().zip(&cf.group) {
            rows.extend([
                a.path as f64,
                a.profile as f64,
                a.start,
                a.duration,
                match a.loop_mode {
                    LoopMode::Once => 0.0,
                    LoopMode::Loop => 1.0,
                    LoopMode::PingPong => 2.0,
                },
                a.offset,
                g.map_or(-1.0, |g| g as f64),
            ]);
        }
        let agents = Array2::from_shape_vec((c.agents().len(), 7), rows)
            .map_err(|e| value_error(e.to_string()))?
            .into_pyarray(py);
        let attributes: Vec<(String, usize)> = cf
            .attributes
            .iter()
            .map(|a| (a.name.clone(), a.dim))
            .collect();
        let groups: Vec<Vec<Option<Track>>> = cf
            .groups
            .iter()
            .map(|g| {
                g.iter()
                    .map(|t| t.as_ref().map(|t| Track { inner: t.clone() }))
                    .collect()
            })
            .collect();
        let names = (cf.paths.clone(), cf.profiles.clone());
        let f = py.import("inbetween")?.getattr("_crowd_from_state")?;
        let options = (c.up().to_array(), table_state(c.table()), c.newton());
        let args = (paths, profiles, agents, options, attributes, groups, names);
        (f, args).into_pyobject(py).map(|o| o.into_any())
    }

    /// Agents `start .. stop` as a crowd of their own (the same paths,
    /// profiles and particle attributes; uploaded to `device` as the
    /// constructor's), for evaluating a crowd in chunks of agents.
    #[pyo3(signature = (start, stop, device = None))]
    fn _agents(
        &self,
        py: Python<'_>,
        start: usize,
        stop: usize,
        device: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let cf = &self.cf;
        let n = cf.crowd.agents().len();
        if start > stop || stop > n {
            return Err(value_error(format!("agents {start}..{stop} of {n}")));
        }
        let c = &cf.crowd;
        let crowd = py
            .detach(|| c.with_agents(c.agents()[start..stop].to_vec()))
            .map_err(py_err)?;
        let sub = inbetween::crowd::CrowdFile {
            crowd,
            paths: cf.paths.clone(),
            profiles: cf.profiles.clone(),
            attributes: cf.attributes.clone(),
            group: cf.group[start..stop].to_vec(),
            groups: cf.groups.clone(),
            source: cf.source.clone(),
            characters: inbetween::crowd::characters::CrowdCharacters {
                characters: cf.characters.characters.clone(),
                of_agent: cf
                    .characters
                    .of_agent
                    .get(start..stop)
                    .map(<[_]>::to_vec)
                    .unwrap_or_default(),
            },
        };
        Self::with_device(py, sub, device, self.dim)
    }

    /// The crowd file's characters' names (empty without any).
    #[getter]
    fn characters(&self) -> Vec<String> {
        self.cf
            .characters
            .characters
            .iter()
            .map(|c| c.name.clone())
            .collect()
    }

    /// The skinning matrices of every character's agents at `time`: a dict
    /// from the character's name to `(agents, matrices)`, the agents'
    /// indices (int64, agent order) and their matrices, `(n, joints, 3,
    /// 4)` (the top three rows of each joint's skinning matrix in the
    /// crowd's space: `matrices[a, j] @ [x, y, z, 1]` places a bind-pose
    /// vertex of joint `j`): float32 from the GPU when the crowd has one,
    /// else the f32 mirror; `reference=True`: float64 from the f64
    /// reference (its path by quadrature and root finding: slow).
    #[pyo3(signature = (time, reference = false))]
    fn palettes<'py>(
        &self,
        py: Python<'py>,
        time: f64,
        reference: bool,
    ) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let chars = &self.cf.characters;
        if reference {
            let (pal, _) = py
                .detach(|| chars.palettes_f64(&self.cf.crowd, time))
                .map_err(py_err)?;
            return palette_dict(py, chars, pal);
        }
        let pal = match &self.gpu {
            Some((g, up)) => py
                .detach(|| {
                    let mut up = up.lock().unwrap_or_else(|p| p.into_inner());
                    let mut ch = self.characters.lock().unwrap_or_else(|p| p.into_inner());
                    if ch.is_none() {
                        *ch = Some(g.upload_characters(&self.cf, &mut up)?);
                    }
                    let Some(ch) = ch.as_ref() else {
                        return Err(inbetween::Error::Gpu("no characters".into()));
                    };
                    g.characters_frame(&mut up, ch, time)?;
                    g.read_character_palettes(ch)
                })
                .map_err(py_err)?,
            None => {
                py.detach(|| {
                    chars.palettes_f32(&self.cf.crowd, time, inbetween::cpu::fast::Threads::All)
                })
                .map_err(py_err)?
                .0
            }
        };
        palette_dict(py, chars, pal)
    }

    /// Every agent at `time` (seconds): `(positions, headings)`, float32
    /// arrays `(n_agents, dim)`, headings unit tangents (zero where the
    /// path has none), on the GPU when the crowd was made with one.
    fn frame<'py>(&self, py: Python<'py>, time: f64) -> PyResult<Py<PyAny>> {
        let s = self.sample(py, time)?;
        let dim = self.dim;
        let n = s.values.len();
        let v: Vec<f32> = s.values.iter().flat_map(|x| x[..dim].to_vec()).collect();
        let d: Vec<f32> = s.derivs.iter().flat_map(|x| x[..dim].to_vec()).collect();
        shaped(py, v, d, n, dim, dim, false, true)
    }

    /// Every agent at every one of `times`, as the structured array that
    /// `inbetween crowd FILE --format npy` writes: one row per (frame,
    /// agent), frame-major, fields `frame`, `t`, `agent` (float64), then
    /// `position.x …`, `heading.x …`, each particle attribute (`size`,
    /// `color.x …`) and, with particles, `alive` (float32; NaN where a
    /// particle is not alive); with characters `character` (its index in
    /// `characters`), `clip` (the glTF animation it walks with), `phase`
    /// (cycles, in [0, 1]) and `blend` (the weight towards its blend clip),
    /// NaN for agents without one. All rows in memory: `len(times) ×
    /// len(self)`.
    fn frames<'py>(&self, py: Python<'py>, times: &Bound<'py, PyAny>) -> PyResult<Py<PyAny>> {
        let times: PyArrayLike1<'_, f64, AllowTypeChange> =
            contiguous(times, "times", Some(1))?.extract()?;
        let times = times.as_array().to_vec();
        // every time checked before any frame is computed (the error named
        // the first frame, query 0, whichever time it was)
        let bad = times
            .iter()
            .enumerate()
            .find(|(_, t)| inbetween::crowd::check_frame_time(**t).is_err());
        if let Some((i, t)) = bad {
            return Err(value_error(format!(
                "times[{i}] is {t}: frame times are finite and at most {:e} in magnitude",
                inbetween::packed::layout::MAX_TIME
            )));
        }
        let n = self.cf.crowd.agents().len();
        let rows = times
            .len()
            .checked_mul(n)
            .ok_or_else(|| value_error("too many rows"))?;
        let dim = self.dim;
        let xyzw = ["x", "y", "z", "w"];
        let mut names: Vec<String> = ["frame", "t", "agent"].map(String::from).to_vec();
        for what in ["position", "heading"] {
            names.extend(xyzw[..dim].iter().map(|c| format!("{what}.{c}")));
        }
        for a in &self.cf.attributes {
            if a.dim == 1 {
                names.push(a.name.clone());
            } else {
                names.extend(xyzw[..a.dim].iter().map(|c| format!("{}.{c}", a.name)));
            }
        }
        let particles = self.cf.has_particles();
        if particles {
            names.push("alive".into());
        }
        let chars = &self.cf.characters;
        if chars.any() {
            names.extend(["character", "clip", "phase", "blend"].map(String::from));
        }
        // the output first: where it does not fit, NumPy's MemoryError
        // comes before any work
        let np = py.import("numpy")?;
        let dtype: Vec<(String, &str)> = names
            .iter()
            .enumerate()
            .map(|(j, n)| (n.clone(), if j < 3 { "<f8" } else { "<f4" }))
            .collect();
        let out = np.call_method1("empty", (rows, dtype))?;
        let try_col = |what: &str| inbetween::error::try_vec::<f32>(rows, what).map_err(py_err);
        let mut wide: Vec<Vec<f64>> = vec![];
        for what in ["frame", "t", "agent"] {
            wide.push(inbetween::error::try_vec(rows, what).map_err(py_err)?);
        }
        let mut narrow: Vec<Vec<f32>> = vec![];
        for name in &names[3..] {
            narrow.push(try_col(name)?);
        }
        for (f, &t) in times.iter().enumerate() {
            // (with characters, one frame gives the positions and the gaits)
            let (s, life, gaits) = if chars.any() {
                let (s, g) = self.frame_gaits(py, t)?;
                let life = py.detach(|| self.cf.particles_at(t)).map_err(py_err)?;
                (s, life, Some(g))
            } else {
                let (s, life) = self.sample_particles(py, t)?;
                (s, life, None)
            };
            for i in 0..n {
                wide[0].push(f as f64);
                wide[1].push(t);
                wide[2].push(i as f64);
                let alive = life.alive[i];
                let nan = |x: f32| if alive { x } else { f32::NAN };
                let mut k = 0;
                for c in 0..dim {
                    narrow[k].push(nan(s.values[i][c]));
                    narrow[k + dim].push(nan(s.derivs[i][c]));
                    k += 1;
                }
                k += dim;
                for &x in &life.values[i * life.width..(i + 1) * life.width] {
                    narrow[k].push(x);
                    k += 1;
                }
                if particles {
                    narrow[k].push(if alive { 1.0 } else { 0.0 });
                    k += 1;
                }
                if let Some(g) = &gaits {
                    let row = match chars.of_agent.get(i).copied().flatten() {
                        Some(c) => [
                            c as f32,
                            chars.characters[c as usize].walk.clip as f32,
                            g[i][0],
                            g[i][2],
                        ],
                        None => [f32::NAN; 4],
                    };
                    for (j, x) in row.into_iter().enumerate() {
                        narrow[k + j].push(x);
                    }
                }
            }
        }
        for (name, col) in names.iter().zip(wide) {
            out.set_item(name, numpy::PyArray1::from_vec(py, col))?;
        }
        for (name, col) in names[3..].iter().zip(narrow) {
            out.set_item(name, numpy::PyArray1::from_vec(py, col))?;
        }
        Ok(out.unbind())
    }
}

impl Crowd {
    /// Every agent at `time` and the particles: on the GPU, in the same
    /// dispatch, when the crowd has one; else the f32 mirror and the
    /// particles on the host in f64.
    fn sample_particles(
        &self,
        py: Python<'_>,
        time: f64,
    ) -> PyResult<(inbetween::Samples, inbetween::crowd::Particles)> {
        let (s, p) = self.gpu_frame(py, time)?;
        let s = match s {
            Some(s) => s,
            None => self.sample(py, time)?,
        };
        let p = match p {
            Some(p) => p,
            None => py.detach(|| self.cf.particles_at(time)).map_err(py_err)?,
        };
        Ok((s, p))
    }

    /// The GPU's frame at `time` and its particles (where uploaded with
    /// them); `(None, None)` for a crowd on the CPU. The upload is locked
    /// while its frame is computed and read, without the GIL.
    #[allow(clippy::type_complexity)]
    fn gpu_frame(
        &self,
        py: Python<'_>,
        time: f64,
    ) -> PyResult<(
        Option<inbetween::Samples>,
        Option<inbetween::crowd::Particles>,
    )> {
        let Some((g, up)) = &self.gpu else {
            return Ok((None, None));
        };
        py.detach(|| {
            let mut up = up.lock().unwrap_or_else(|p| p.into_inner());
            g.crowd_frame(&mut up, time)?;
            g.read_frame_particles(&mut up)
        })
        .map(|(s, p)| (Some(s), p))
        .map_err(py_err)
    }

    /// Every agent at `time` and its gait (`(phase, speed, weight)`, zero
    /// without a character), from one frame: the GPU's (one readback) when
    /// the crowd has one, else the f32 mirror.
    fn frame_gaits(
        &self,
        py: Python<'_>,
        time: f64,
    ) -> PyResult<(inbetween::Samples, Vec<[f32; 3]>)> {
        let cf = &self.cf;
        if let Some((g, up)) = &self.gpu {
            return py
                .detach(|| {
                    let mut up = up.lock().unwrap_or_else(|p| p.into_inner());
                    g.crowd_frame(&mut up, time)?;
                    g.read_frame_gaits(&up, cf)
                })
                .map_err(py_err);
        }
        let s = self.sample(py, time)?;
        let g = py
            .detach(|| cf.characters.gaits_f32(&cf.crowd, time))
            .map_err(py_err)?;
        Ok((s, g))
    }

    /// Every agent at `time`, on the GPU when the crowd has one.
    fn sample(&self, py: Python<'_>, time: f64) -> PyResult<inbetween::Samples> {
        if let (Some(s), _) = self.gpu_frame(py, time)? {
            return Ok(s);
        }
        let c = &self.cf.crowd;
        py.detach(|| c.eval_cpu_threads(time, inbetween::cpu::fast::Threads::All))
            .map_err(py_err)
    }

    /// The crowd, uploaded to the GPU where `device` says so.
    fn with_device(
        py: Python<'_>,
        cf: inbetween::crowd::CrowdFile,
        device: Option<&Bound<'_, PyAny>>,
        dim: usize,
    ) -> PyResult<Self> {
        let gpu = match device {
            Some(d) => pick_device(d)?,
            None => None,
        };
        let gpu = match gpu {
            Some(g) => {
                let up = py.detach(|| g.upload_crowd_file(&cf)).map_err(py_err)?;
                Some((g, Mutex::new(up)))
            }
            None => None,
        };
        Ok(Self {
            cf,
            gpu,
            dim,
            characters: Mutex::new(None),
        })
    }
}

/// Per character (by name), its agents' indices and their palettes as a
/// `(n, joints, 3, 4)` array.
fn palette_dict<'py, T: numpy::Element + Copy>(
    py: Python<'py>,
    chars: &inbetween::crowd::characters::CrowdCharacters,
    pal: Vec<Vec<[T; 12]>>,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let out = pyo3::types::PyDict::new(py);
    for (c, (m, list)) in pal.into_iter().zip(chars.agents_of()).enumerate() {
        let j = chars.characters[c].skeleton.joints.len();
        let flat: Vec<T> = m.into_iter().flatten().collect();
        let a = numpy::ndarray::Array::from_shape_vec([list.len(), j, 3, 4], flat)
            .map_err(|e| value_error(e.to_string()))?;
        let idx: Vec<i64> = list.iter().map(|&i| i as i64).collect();
        out.set_item(
            &chars.characters[c].name,
            (numpy::PyArray1::from_vec(py, idx), a.into_pyarray(py)),
        )?;
    }
    Ok(out)
}

/// `table=` and `table_tolerance=` of `Crowd(...)`: an int of intervals or
/// `"auto"` (a tolerance only with `"auto"`).
fn table_size_of(
    table: Option<&Bound<'_, PyAny>>,
    tolerance: Option<f64>,
) -> PyResult<inbetween::arclen::TableSize> {
    use inbetween::arclen::{AutoTable, TableSize};
    let auto = match table {
        None => false,
        Some(t) => match t.extract::<String>() {
            Ok(s) if s == "auto" => true,
            Ok(s) => {
                return Err(value_error(format!(
                    "table {s:?}: expected a number of intervals or \"auto\""
                )));
            }
            Err(_) => false,
        },
    };
    if !auto {
        if tolerance.is_some() {
            return Err(value_error(
                "table_tolerance needs table=\"auto\"".to_owned(),
            ));
        }
        let k = match table {
            Some(t) => t.extract::<usize>().map_err(|_| {
                value_error(format!(
                    "table {t}: expected a number of intervals (1 or more) or \"auto\""
                ))
            })?,
            None => inbetween::crowd::Crowd::DEFAULT_TABLE,
        };
        return Ok(TableSize::Fixed(k));
    }
    let mut rule = AutoTable::default();
    if let Some(t) = tolerance {
        if !(t.is_finite() && t > 0.0) {
            return Err(value_error(format!(
                "table_tolerance {t}: expected a finite number > 0"
            )));
        }
        rule.tolerance = t;
    }
    Ok(TableSize::Auto(rule))
}

/// A table size as pickled: (0, intervals, 0, 0, 0) or (1, 0, tolerance,
/// min, cap).
pub(crate) type TableState = (u8, usize, f64, usize, usize);

pub(crate) fn table_state(t: inbetween::arclen::TableSize) -> TableState {
    match t {
        inbetween::arclen::TableSize::Fixed(k) => (0, k, 0.0, 0, 0),
        inbetween::arclen::TableSize::Auto(r) => (1, 0, r.tolerance, r.min, r.cap),
    }
}

pub(crate) fn table_of_state(s: TableState) -> PyResult<inbetween::arclen::TableSize> {
    match s {
        (0, k, ..) => Ok(inbetween::arclen::TableSize::Fixed(k)),
        (1, _, tolerance, min, cap) => Ok(inbetween::arclen::TableSize::Auto(
            inbetween::arclen::AutoTable {
                tolerance,
                min,
                cap,
            },
        )),
        (kind, ..) => Err(value_error(format!("a pickled table size of kind {kind}"))),
    }
}
