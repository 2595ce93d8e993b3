//! A crowd's characters on the GPU (`characters` in `shaders/skeleton.wgsl`,
//! mirror `src/crowd/characters.rs`): after the frame's path pass, which
//! writes each agent's position, heading and gait into the instance
//! buffer, one pass per character poses and places its agents into one
//! palette buffer. Nothing is read back and nothing is created per frame.

use super::dispatch::{pieces, workgroups};
use super::*;
use crate::crowd::CrowdFile;
use crate::packed::layout::POSE_NO_BLEND;

/// A crowd file's characters uploaded for its GPU crowd
/// ([`Gpu::upload_characters`]): their skeletons, the palette buffer all
/// of them write, and the frame's palette dispatches, built once.
///
/// The palette: character after character, each its agents (in agent
/// order, [`crate::crowd::characters::CrowdCharacters::agents_of`]) after
/// one another, each agent its joints' skinning matrices (three `vec4`
/// rows, 48 bytes, as [`super::GpuPalette`]); character `c`'s first
/// matrix is [`GpuCharacters::parts`]`[c].0`. Usage `STORAGE | COPY_SRC |
/// VERTEX`.
pub struct GpuCharacters {
    _skeletons: Vec<GpuSkeleton>,
    palette: wgpu::Buffer,
    jobs: Vec<(Kernel, wgpu::BindGroup, [u32; 2])>,
    _keep: Vec<wgpu::Buffer>,
    parts: Vec<(usize, usize, usize)>,
    matrices: usize,
}

impl GpuCharacters {
    /// The palette buffer (at least one matrix long).
    pub fn palette(&self) -> &wgpu::Buffer {
        &self.palette
    }
    /// Per character: its first matrix in the palette, its agents and its
    /// joints.
    pub fn parts(&self) -> &[(usize, usize, usize)] {
        &self.parts
    }
    /// Matrices in the palette.
    pub fn matrices(&self) -> usize {
        self.matrices
    }
    /// The palette dispatches of a frame.
    pub fn dispatches(&self) -> usize {
        self.jobs.len()
    }
}

impl Gpu {
    /// Uploads `cf`'s characters for `crowd`, which must be `cf`'s crowd
    /// uploaded with [`Gpu::upload_crowd_file`] (whose frames then carry
    /// each agent's gait): each character's skeleton with its gait and
    /// placement and its agents' instances, the palette, and the palette
    /// pass of every frame (bound to the crowd's instance buffer, built
    /// here if no frame has been).
    ///
    /// Errors: [`Error::Usage`] for a crowd file without characters or a
    /// crowd uploaded without them; those of [`Gpu::upload_skeleton`];
    /// [`Error::OutOfMemory`] for a palette past the device's largest
    /// storage binding; [`Error::Gpu`].
    pub fn upload_characters(&self, cf: &CrowdFile, crowd: &mut GpuCrowd) -> Result<GpuCharacters> {
        if !cf.characters.any() || !crowd.characters {
            return Err(Error::Usage(
                "upload_characters: the crowd file has no characters, or its crowd was not uploaded with upload_crowd_file".into(),
            ));
        }
        if crowd.instances().is_none() {
            crowd.build_resident(self)?;
        }
        let Some(instances) = crowd.instances() else {
            return Err(Error::Gpu("no frame resources".into()));
        };
        let chars = &cf.characters;
        let lists = chars.agents_of();
        let up = cf.crowd.up().as_vec3();
        let mut parts = vec![];
        let mut base = 0usize;
        for (c, list) in lists.iter().enumerate() {
            let j = chars.characters[c].skeleton.joints.len();
            parts.push((base, list.len(), j));
            base += list.len() * j;
        }
        let matrices = base;
        let (palette, max) =
            self.palette_buffer(matrices, &format!("the characters' {matrices} matrices"))?;
        let mut skeletons = vec![];
        let mut jobs = vec![];
        let mut keep = vec![];
        for (c, list) in lists.iter().enumerate() {
            if list.is_empty() {
                continue;
            }
            let ch = &chars.characters[c];
            let (blend_clip, from, to, broot, bclip) = match &ch.blend {
                Some(b) => (
                    b.clip.clip as u32,
                    b.from_speed as f32,
                    b.to_speed as f32,
                    (b.clip.root_start, b.clip.root_advance),
                    b.clip.range,
                ),
                None => (POSE_NO_BLEND, 0.0, 1.0, (0.0, 0.0), (0.0, 0.0)),
            };
            let w = &ch.walk;
            let f = ch.forward.as_vec3();
            let uc = ch.up.as_vec3();
            let numbers = [
                [f.x, f.y, f.z, ch.scale as f32],
                [uc.x, uc.y, uc.z, from],
                [
                    w.root_start as f32,
                    w.root_advance as f32,
                    broot.0 as f32,
                    broot.1 as f32,
                ],
                [
                    w.range.0 as f32,
                    (w.range.1 - w.range.0) as f32,
                    bclip.0 as f32,
                    (bclip.1 - bclip.0) as f32,
                ],
                [up.x, up.y, up.z, to],
            ];
            let mut words = vec![[w.clip as u32, blend_clip, parts[c].0 as u32, 0]];
            words.extend(list.iter().map(|&i| {
                let plane =
                    cf.crowd.paths()[cf.crowd.agents()[i as usize].path as usize].dim() == 2;
                let stride = chars.constants(&cf.crowd, i as usize).stride as f32;
                [i, u32::from(plane), stride.to_bits(), 0]
            }));
            let (sk, at) = self.upload_skeleton_with(&ch.skeleton, &numbers, &words)?;
            let (k, j) = (sk.nodes, sk.joints());
            // the globals of one dispatch's agents
            let per = ((max / (48 * k.max(1) as u64)).max(1) as usize)
                .min(self.limits.max_queries)
                .max(1);
            let scratch = self.buffer(
                "character node globals",
                (48 * k.max(1) * per.min(list.len())) as u64,
                wgpu::BufferUsages::STORAGE,
            )?;
            let chunk = &sk.batch.chunks[0];
            for (first, count) in pieces(list.len(), per) {
                let pbuf = self.params_buffer(PackedParams {
                    count: count as u32,
                    first: first as u32,
                    samples: k as u32,
                    base: j as u32,
                    lanes: sk.ranges.len() as u32,
                    flags: at,
                    ..Default::default()
                })?;
                let bufs = sk.bindings(&palette, &scratch, instances.buffer());
                let bind = self.bind(&self.sample_layout, &pbuf, &bufs);
                jobs.push((
                    Kernel::new(Stage::Characters, chunk.rotations),
                    bind,
                    workgroups(count, false),
                ));
                keep.push(pbuf);
            }
            keep.push(scratch);
            skeletons.push(sk);
        }
        for (kernel, _, _) in &jobs {
            self.pipeline(*kernel)?;
        }
        self.take_error()?;
        Ok(GpuCharacters {
            _skeletons: skeletons,
            palette,
            jobs,
            _keep: keep,
            parts,
            matrices,
        })
    }

    /// Records a frame of characters at `time` into `encoder`: the crowd's
    /// path pass ([`Gpu::encode_frame`]) and the palette pass of every
    /// character, reading the instances the path pass wrote (passes in one
    /// encoder run in order). A render pass recorded after it in the same
    /// encoder draws this frame. Nothing is created: one buffer write (the
    /// frame time) and a dispatch per pass.
    ///
    /// Errors: as [`Gpu::encode_frame`].
    pub fn encode_characters(
        &self,
        crowd: &mut GpuCrowd,
        characters: &GpuCharacters,
        encoder: &mut wgpu::CommandEncoder,
        time: f64,
    ) -> Result<()> {
        self.encode_frame(crowd, encoder, time)?;
        self.record_jobs(encoder, &characters.jobs, None)
    }

    /// [`Gpu::encode_characters`] and a submit.
    ///
    /// Errors: as [`Gpu::encode_frame`].
    pub fn characters_frame(
        &self,
        crowd: &mut GpuCrowd,
        characters: &GpuCharacters,
        time: f64,
    ) -> Result<()> {
        let mut enc = self.device.create_command_encoder(&Default::default());
        self.encode_characters(crowd, characters, &mut enc, time)?;
        self.submit(enc)
    }

    /// Times the palette pass alone (on the instances of the last frame):
    /// `repeats` runs, as [`Gpu::time_joint_matrices`].
    ///
    /// Errors: [`Error::Gpu`].
    pub fn time_character_palettes(
        &self,
        characters: &GpuCharacters,
        repeats: usize,
    ) -> Result<GpuTiming> {
        self.time_recorded(repeats, |enc, q| self.record_jobs(enc, &characters.jobs, q))
    }

    /// Reads each agent's gait of the last frame of `crowd`, `cf`'s crowd
    /// of characters uploaded with [`Gpu::upload_crowd_file`]: `(phase,
    /// speed, blend weight)` in agent order (zero for agents without a
    /// character), as
    /// [`crate::crowd::characters::CrowdCharacters::palettes_f32`] gives
    /// them (the speed and the weight from the frame's rate on the host).
    ///
    /// Errors: [`Error::Usage`] for a crowd without characters or before
    /// its first frame, [`Error::Gpu`].
    pub fn read_gaits(&self, crowd: &GpuCrowd, cf: &CrowdFile) -> Result<Vec<[f32; 3]>> {
        self.read_frame_gaits(crowd, cf).map(|f| f.1)
    }

    /// The last frame of `crowd` in one readback: positions and headings
    /// (as [`Gpu::read_frame`]) and the gaits (as [`Gpu::read_gaits`]).
    ///
    /// Errors: those of [`Gpu::read_gaits`].
    #[allow(clippy::type_complexity)]
    pub fn read_frame_gaits(
        &self,
        crowd: &GpuCrowd,
        cf: &CrowdFile,
    ) -> Result<(crate::packed::batch::Samples, Vec<[f32; 3]>)> {
        let Some(inst) = crowd.instances().filter(|_| crowd.characters) else {
            return Err(Error::Usage(
                "read_gaits: a crowd of characters after its first frame".into(),
            ));
        };
        let bytes = self.read_buffers(&[(inst.buffer(), inst.bytes())])?;
        let samples = super::crowd::split_instances(&bytes[0], inst.len(), inst.stride() / 16)?;
        let f: &[f32] = bytemuck::cast_slice(&bytes[0][..inst.len() * 48]);
        let gaits = f
            .chunks_exact(12)
            .enumerate()
            .map(|(i, c)| cf.characters.gait_of_rate(&cf.crowd, i, c[8], c[9]))
            .collect();
        Ok((samples, gaits))
    }

    /// Reads the palette back: per character, its agents' matrices (agent
    /// after agent, joint after joint, each the top three rows row by
    /// row), as [`crate::crowd::characters::CrowdCharacters::palettes_f32`]
    /// gives them.
    ///
    /// Errors: [`Error::Gpu`].
    pub fn read_character_palettes(
        &self,
        characters: &GpuCharacters,
    ) -> Result<Vec<Vec<[f32; 12]>>> {
        if characters.matrices == 0 {
            return Ok(characters.parts.iter().map(|_| vec![]).collect());
        }
        let bytes =
            self.read_buffers(&[(&characters.palette, (characters.matrices * 48) as u64)])?;
        let all: Vec<[f32; 12]> = bytes[0][..characters.matrices * 48]
            .chunks_exact(48)
            .map(|c| {
                std::array::from_fn(|i| {
                    f32::from_le_bytes([c[4 * i], c[4 * i + 1], c[4 * i + 2], c[4 * i + 3]])
                })
            })
            .collect();
        Ok(characters
            .parts
            .iter()
            .map(|&(base, n, j)| all[base..base + n * j].to_vec())
            .collect())
    }
}
