//! One device-aware bake: the values (and derivatives) of many channels at
//! many times, on the CPU or the GPU, in f32.
//!
//! ```
//! use inbetween::bake::{BakeChannel, Baker, Device};
//! use inbetween::{Interpolation, Track};
//! use glam::DVec2;
//!
//! let path = Track::from_pairs("path", &[(0.0, DVec2::ZERO), (1.0, DVec2::new(2.0, 1.0)), (3.0, DVec2::new(4.0, 0.0))], Interpolation::CatmullRom)?;
//! let gpu = inbetween::gpu::Gpu::new().ok();
//! let device = gpu.as_ref().map_or(Device::Cpu, Device::Gpu);
//! let baker = Baker::new(vec![BakeChannel::track(&path)], device)?;
//! let baked = baker.bake(&[0.0, 0.5, 1.0, 2.0], true)?;
//! let p = baked.channel("path").unwrap();
//! assert_eq!(p.value(2), [2.0, 1.0]); // a key: exact in f32
//! assert_eq!(p.derivative(0).len(), 2);
//! # Ok::<(), inbetween::Error>(())
//! ```

use crate::error::{At, Error, Result};
use crate::gpu::{Gpu, GpuBatch};
use crate::packed::Batch;
use crate::rotation::RotationTrack;
use crate::track::Track;
use glam::DVec4;

/// Where to evaluate.
#[derive(Clone, Copy)]
pub enum Device<'a> {
    /// On the calling thread, in f64, rounded to f32.
    Cpu,
    /// On this GPU, in f32 (the global polynomials, which are not cubic
    /// segments, still run on the CPU).
    Gpu(&'a Gpu),
}

/// One component source of a baked channel.
#[derive(Debug, Clone, Copy)]
pub enum Part<'a> {
    /// A value track: its `dim` components, derivative d/dt.
    Track(&'a Track),
    /// A rotation track: `[x, y, z, w]`, derivative the angular velocity
    /// `[ωx, ωy, ωz]`.
    Rotation(&'a RotationTrack),
}

impl Part<'_> {
    fn components(&self) -> usize {
        match self {
            Self::Track(t) => t.dim(),
            Self::Rotation(_) => 4,
        }
    }
    fn deriv_components(&self) -> usize {
        match self {
            Self::Track(t) => t.dim(),
            Self::Rotation(_) => 3,
        }
    }
    fn name(&self) -> &str {
        match self {
            Self::Track(t) => t.name(),
            Self::Rotation(r) => r.name(),
        }
    }
}

/// A channel to bake: a name and its parts, whose components are laid
/// side by side (a glTF weights channel is several tracks of up to four).
#[derive(Debug, Clone)]
pub struct BakeChannel<'a> {
    /// The name in [`Baked::channel`].
    pub name: String,
    /// Its sources, in component order.
    pub parts: Vec<Part<'a>>,
}

impl<'a> BakeChannel<'a> {
    /// A channel of one value track, named after it.
    pub fn track(t: &'a Track) -> Self {
        Self {
            name: t.name().to_owned(),
            parts: vec![Part::Track(t)],
        }
    }
    /// A channel of one rotation track, named after it.
    pub fn rotation(r: &'a RotationTrack) -> Self {
        Self {
            name: r.name().to_owned(),
            parts: vec![Part::Rotation(r)],
        }
    }
}

/// One channel at every baked time.
#[derive(Debug, Clone, PartialEq)]
pub struct BakedChannel {
    /// The channel's name.
    pub name: String,
    /// Components per value.
    pub components: usize,
    /// Components per derivative (3 for a rotation's angular velocity).
    pub deriv_components: usize,
    /// Time after time, `components` numbers each.
    pub values: Vec<f32>,
    /// Time after time, `deriv_components` each; empty unless asked for.
    pub derivs: Vec<f32>,
}

impl BakedChannel {
    /// The value at time index `k`. Panics past the baked times.
    pub fn value(&self, k: usize) -> &[f32] {
        &self.values[k * self.components..(k + 1) * self.components]
    }
    /// The derivative at time index `k`; empty when derivatives were not
    /// baked.
    pub fn derivative(&self, k: usize) -> &[f32] {
        let d = self.deriv_components;
        self.derivs.get(k * d..(k + 1) * d).unwrap_or(&[])
    }
}

/// The result of [`Baker::bake`]: every channel, in the order given.
#[derive(Debug, Clone, PartialEq)]
pub struct Baked {
    /// The channels.
    pub channels: Vec<BakedChannel>,
}

impl Baked {
    /// The channel of that name.
    pub fn channel(&self, name: &str) -> Option<&BakedChannel> {
        self.channels.iter().find(|c| c.name == name)
    }
}

/// Channels packed (and, for the GPU, uploaded) once, baked at any number
/// of time lists.
pub struct Baker<'a> {
    channels: Vec<BakeChannel<'a>>,
    /// Per channel, per part: its track in the batch (None: CPU only).
    slots: Vec<Vec<Option<usize>>>,
    batch: Batch,
    gpu: Option<(&'a Gpu, GpuBatch)>,
}

impl<'a> Baker<'a> {
    /// Packs every piecewise and rotation track into one batch (on either
    /// device, so a value that does not fit in f32 is the same error,
    /// naming the channel and key, wherever it runs) and uploads it to the
    /// GPU when one is given.
    ///
    /// Errors: those of [`Batch::push`] and [`Batch::push_rotation`], and
    /// the GPU's upload errors.
    pub fn new(channels: Vec<BakeChannel<'a>>, device: Device<'a>) -> Result<Self> {
        let mut batch = Batch::new();
        let mut slots = Vec::with_capacity(channels.len());
        for c in &channels {
            let mut s = Vec::with_capacity(c.parts.len());
            for p in &c.parts {
                s.push(match p {
                    Part::Track(t) if t.interpolation().is_piecewise() => {
                        Some(batch.push(t)? as usize)
                    }
                    Part::Track(t) => {
                        check_keys_f32(t)?;
                        None
                    }
                    Part::Rotation(r) => Some(batch.push_rotation(r)? as usize),
                });
            }
            slots.push(s);
        }
        let gpu = match device {
            Device::Gpu(g) if !batch.is_empty() => Some((g, g.upload(&batch)?)),
            _ => None,
        };
        Ok(Self {
            channels,
            slots,
            batch,
            gpu,
        })
    }

    /// The tracks that run on the CPU although a GPU was given (the global
    /// polynomials), by name.
    pub fn cpu_only(&self) -> Vec<&str> {
        if self.gpu.is_none() {
            return vec![];
        }
        self.channels
            .iter()
            .zip(&self.slots)
            .flat_map(|(c, s)| c.parts.iter().zip(s).filter(|(_, s)| s.is_none()))
            .map(|(p, _)| p.name())
            .collect()
    }

    /// Every channel at every one of `times`; with `derivative` also d/dt
    /// (angular velocity for rotations). Outside a track's keys its
    /// extrapolation applies. Accuracy: the CPU rounds the f64 reference to
    /// f32 (half an ulp); the GPU is within 4e-6 of the track's extent
    /// (1e-6 rad for rotations), see docs/precision.md.
    ///
    /// Errors: [`Error::NonFiniteQuery`] for a NaN or infinite time, the
    /// packing errors of [`Batch::pack_queries`] on the GPU,
    /// [`Error::Overflow`] for a result past f32's range (naming channel
    /// and time, the same on both devices), and the GPU's.
    pub fn bake(&self, times: &[f64], derivative: bool) -> Result<Baked> {
        if let Some((query, &value)) = times.iter().enumerate().find(|(_, t)| !t.is_finite()) {
            return Err(Error::NonFiniteQuery { query, value });
        }
        let nt = times.len();
        let mut out = Vec::with_capacity(self.channels.len());
        for c in &self.channels {
            let components: usize = c.parts.iter().map(Part::components).sum();
            let deriv_components: usize = c.parts.iter().map(Part::deriv_components).sum();
            out.push(BakedChannel {
                name: c.name.clone(),
                components,
                deriv_components,
                values: crate::error::try_vec(nt * components, "baked values")?,
                derivs: if derivative {
                    crate::error::try_vec(nt * deriv_components, "baked derivatives")?
                } else {
                    vec![]
                },
            });
        }
        // the GPU's queries and results a bounded stretch of times at a
        // time (all at once took 16 bytes a query and again the results:
        // 2 × 10^8 times of two tracks aborted for 6.4 GB)
        let tracks = self.batch.len().max(1);
        let stretch = match &self.gpu {
            Some(_) => (GPU_QUERIES / tracks).max(1),
            None => nt.max(1),
        };
        for from in (0..nt).step_by(stretch) {
            let ts = &times[from..nt.min(from + stretch)];
            let read = match &self.gpu {
                Some((g, up)) => {
                    let queries = self.batch.every_track_at(ts);
                    Some(g.read(&g.queries(up, &queries, derivative)?)?)
                }
                None => None,
            };
            let n = ts.len();
            for ((c, slots), o) in self.channels.iter().zip(&self.slots).zip(&mut out) {
                for (k, &t) in ts.iter().enumerate() {
                    for (p, slot) in c.parts.iter().zip(slots) {
                        let (v, d) = match (&read, slot) {
                            (Some(r), Some(j)) => (
                                r.values[j * n + k],
                                r.derivs.get(j * n + k).copied().unwrap_or_default(),
                            ),
                            _ => cpu_eval(p, t),
                        };
                        let (nv, nd) = (p.components(), p.deriv_components());
                        push_checked(&mut o.values, &v[..nv], &c.name, t, "value")?;
                        if derivative {
                            push_checked(&mut o.derivs, &d[..nd], &c.name, t, "derivative")?;
                        }
                    }
                }
            }
        }
        Ok(Baked { channels: out })
    }
}

/// Most GPU queries of one bake submitted at once (tracks × times; 16
/// bytes each, and the results again).
const GPU_QUERIES: usize = 1 << 22;

/// A global-polynomial track's key values fit in f32.
fn check_keys_f32(t: &Track) -> Result<()> {
    for (i, k) in t.keys().iter().enumerate() {
        if !k.v.as_vec4().is_finite() {
            return Err(Error::NonFinite {
                at: At::key(t.name(), i),
                what: "value in f32",
                value: k.v.abs().max_element(),
            });
        }
    }
    Ok(())
}

/// The f64 reference of one part at `t`, rounded to f32.
fn cpu_eval(p: &Part, t: f64) -> ([f32; 4], [f32; 4]) {
    match p {
        Part::Track(tr) => {
            let e = tr.eval_full(t);
            (e.value.as_vec4().to_array(), e.d1.as_vec4().to_array())
        }
        Part::Rotation(r) => {
            let e = r.eval_full(t);
            (
                DVec4::from(e.q).as_vec4().to_array(),
                e.omega.extend(0.0).as_vec4().to_array(),
            )
        }
    }
}

fn push_checked(
    out: &mut Vec<f32>,
    xs: &[f32],
    channel: &str,
    time: f64,
    what: &'static str,
) -> Result<()> {
    if xs.iter().any(|x| !x.is_finite()) {
        return Err(Error::Overflow {
            at: At::channel(channel),
            time,
            what,
        });
    }
    out.extend_from_slice(xs);
    Ok(())
}
