//! A crowd's frames as a stream: one frame resident at a time, on the CPU
//! or the GPU, for whatever consumes them (a table, a USD layer, trails, a
//! renderer).

use super::{Crowd, CrowdFile, Particles};
use crate::bake::Device;
use crate::cpu::fast::Threads;
use crate::error::{Error, Result};
use crate::gpu::{Gpu, GpuCharacters, GpuCrowd, GpuInstances};
use crate::packed::batch::Samples;

/// One frame of a crowd.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Its place in the stream: 0, 1, …
    pub index: usize,
    /// Its time.
    pub time: f64,
    /// Every agent, in agent order: positions in `values`, headings in
    /// `derivs` (f32; see [`Crowd::eval_cpu`]).
    pub samples: Samples,
    /// Who is alive and the particles' attributes, for a crowd file with
    /// particles ([`CrowdFile::particles_at`]); `None` otherwise.
    pub particles: Option<Particles>,
    /// Each agent's gait `(phase, speed, blend weight)`, for a crowd file
    /// with characters ([`super::characters::CrowdCharacters::palettes_f32`]'s
    /// gaits; zero for agents without a character); `None` otherwise.
    pub gaits: Option<Vec<[f32; 3]>>,
}

/// The frames of a crowd at a sequence of times, computed one at a time
/// as they are asked for: [`Crowd::frames`], [`CrowdFile::frames`].
///
/// As an [`Iterator`] each item is a [`Frame`] read back to the host (on
/// the GPU: computed into the crowd's instance buffer, then read). A
/// renderer that draws from the GPU's buffer instead takes
/// [`Frames::encode_next`] and [`Frames::instances`]. An error (a time that
/// is not finite or past [`crate::packed::layout::MAX_TIME`], the GPU, host
/// memory) is that frame's item; the stream goes on with the next time.
pub struct Frames<'a, I> {
    crowd: &'a Crowd,
    /// The crowd file, when its particles are to be computed too.
    file: Option<&'a CrowdFile>,
    /// The crowd file, when its characters' gaits are to be computed too.
    characters: Option<&'a CrowdFile>,
    times: I,
    next: usize,
    engine: Engine<'a>,
}

enum Engine<'a> {
    /// The f32 mirror on all of rayon's threads.
    Cpu,
    /// The crowd uploaded once, its frames into its instance buffer (and
    /// its characters' palettes).
    Gpu(&'a Gpu, Box<GpuCrowd>, Option<Box<GpuCharacters>>),
}

impl Crowd {
    /// The crowd at each of `times`, a frame at a time: on the CPU the f32
    /// mirror on all threads ([`Crowd::eval_cpu_threads`]); on the GPU the
    /// crowd is uploaded once here ([`Gpu::upload_crowd`]) and each frame
    /// computed into its instance buffer. Both give the same numbers as
    /// those calls do one frame at a time.
    ///
    /// Errors: those of [`Gpu::upload_crowd`] (the frames' own errors are
    /// their items).
    pub fn frames<'a, I: IntoIterator<Item = f64>>(
        &'a self,
        times: I,
        device: Device<'a>,
    ) -> Result<Frames<'a, I::IntoIter>> {
        Frames::new(self, None, times.into_iter(), device)
    }
}

impl CrowdFile {
    /// [`Crowd::frames`] of the file's crowd, with each frame's particles
    /// when it has any ([`Frame::particles`]: on the CPU in f64 on the
    /// host, [`CrowdFile::particles_at`]; on the GPU in the frame's own
    /// dispatch, [`Gpu::upload_crowd_file`]).
    ///
    /// ```
    /// use inbetween::bake::Device;
    /// let cf = inbetween::crowd::file::load("examples/crowd.json".as_ref(), false)?;
    /// for frame in cf.frames((0..3).map(|f| f as f64 / 24.0), Device::Cpu)? {
    ///     let frame = frame?;
    ///     assert_eq!(frame.samples.values.len(), cf.crowd.agents().len());
    ///     assert!(frame.particles.is_some()); // the file has a particle emitter
    /// }
    /// # Ok::<(), inbetween::Error>(())
    /// ```
    ///
    /// Errors: those of [`Gpu::upload_crowd_file`].
    pub fn frames<'a, I: IntoIterator<Item = f64>>(
        &'a self,
        times: I,
        device: Device<'a>,
    ) -> Result<Frames<'a, I::IntoIter>> {
        Frames::new(&self.crowd, Some(self), times.into_iter(), device)
    }
}

impl<'a, I: Iterator<Item = f64>> Frames<'a, I> {
    /// The stream of `crowd` (of `file`, whose particles it computes too)
    /// at `times`, uploaded once where `device` is a GPU.
    fn new(
        crowd: &'a Crowd,
        file: Option<&'a CrowdFile>,
        times: I,
        device: Device<'a>,
    ) -> Result<Self> {
        let engine = match (device, file) {
            (Device::Cpu, _) => Engine::Cpu,
            (Device::Gpu(g), Some(f)) => {
                let mut up = Box::new(g.upload_crowd_file(f)?);
                let chars = if f.characters.any() {
                    Some(Box::new(g.upload_characters(f, &mut up)?))
                } else {
                    None
                };
                Engine::Gpu(g, up, chars)
            }
            (Device::Gpu(g), None) => Engine::Gpu(g, Box::new(g.upload_crowd(crowd)?), None),
        };
        let characters = file.filter(|f| f.characters.any());
        Ok(Frames {
            crowd,
            characters,
            file: file.filter(|f| f.has_particles()),
            times,
            next: 0,
            engine,
        })
    }

    /// The crowd the frames are of.
    pub fn crowd(&self) -> &'a Crowd {
        self.crowd
    }

    /// The GPU the frames are computed on, or `None` on the CPU.
    pub fn gpu(&self) -> Option<&'a Gpu> {
        match &self.engine {
            Engine::Gpu(g, ..) => Some(*g),
            Engine::Cpu => None,
        }
    }

    /// The characters' palettes on the GPU (a GPU stream of a crowd file
    /// with characters; each frame's after [`Frames::encode_next`] or the
    /// frame's item), or `None`.
    pub fn characters(&self) -> Option<&GpuCharacters> {
        match &self.engine {
            Engine::Gpu(_, _, c) => c.as_deref(),
            Engine::Cpu => None,
        }
    }

    /// The next time and its index, or `None` at the end.
    fn next_time(&mut self) -> Option<(usize, f64)> {
        let t = self.times.next()?;
        self.next += 1;
        Some((self.next - 1, t))
    }

    /// The frame at `time`, read back.
    fn compute(&mut self, index: usize, time: f64) -> Result<Frame> {
        let mut gaits = None;
        let (samples, particles) = match &mut self.engine {
            Engine::Gpu(g, up, Some(chars)) => {
                g.characters_frame(up, chars, time)?;
                match self.characters {
                    Some(f) => {
                        let (s, gs) = g.read_frame_gaits(up, f)?;
                        gaits = Some(gs);
                        (s, None)
                    }
                    None => (g.read_frame(up)?, None),
                }
            }
            Engine::Gpu(g, up, None) => {
                g.crowd_frame(up, time)?;
                g.read_frame_particles(up)?
            }
            Engine::Cpu => (self.crowd.eval_cpu_threads(time, Threads::All)?, None),
        };
        if let (None, Some(f)) = (&gaits, self.characters) {
            gaits = Some(f.characters.gaits_f32(self.crowd, time)?);
        }
        let particles = match (self.file, particles) {
            (Some(_), Some(p)) => Some(p),
            (Some(f), None) => Some(f.particles_at(time)?),
            (None, _) => None,
        };
        Ok(Frame {
            index,
            time,
            samples,
            particles,
            gaits,
        })
    }

    /// Records the next frame's dispatch into `encoder` (GPU streams only)
    /// instead of computing and reading it: once the encoder is submitted
    /// the frame is in [`Frames::instances`], where a render pass recorded
    /// after it draws it from without a readback ([`Gpu::encode_frame`]).
    /// Returns the frame's index and time; `None` past the last time.
    ///
    /// Errors: [`Error::Usage`] on a CPU stream; those of
    /// [`Gpu::encode_frame`].
    pub fn encode_next(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
    ) -> Option<Result<(usize, f64)>> {
        let (index, time) = self.next_time()?;
        Some(match &mut self.engine {
            Engine::Gpu(g, up, None) => g.encode_frame(up, encoder, time).map(|()| (index, time)),
            Engine::Gpu(g, up, Some(c)) => g
                .encode_characters(up, c, encoder, time)
                .map(|()| (index, time)),
            Engine::Cpu => Err(Error::Usage(
                "encode_next records a GPU dispatch: this stream runs on the CPU".into(),
            )),
        })
    }

    /// The instance buffer the GPU's frames are written to (one
    /// [`crate::packed::layout::CrowdInstance`] per agent); `None` on the CPU and
    /// before the first frame.
    pub fn instances(&self) -> Option<&GpuInstances> {
        match &self.engine {
            Engine::Gpu(_, up, _) => up.instances(),
            Engine::Cpu => None,
        }
    }
}

impl<I: Iterator<Item = f64>> Iterator for Frames<'_, I> {
    type Item = Result<Frame>;

    fn next(&mut self) -> Option<Self::Item> {
        let (index, time) = self.next_time()?;
        Some(self.compute(index, time))
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        self.times.size_hint()
    }
}
