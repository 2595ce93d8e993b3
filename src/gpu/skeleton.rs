//! Stage `shaders/skeleton.wgsl` (mirror `skeleton.rs`
//! `PackedSkeleton::joint_matrices`): joint matrices for many poses into a
//! palette buffer that stays on the GPU.

use super::dispatch::{pieces, workgroups};
use super::*;
use crate::packed::layout::{POSE_NO_BLEND, PackedPose, split};
use crate::skeleton::{PackedSkeleton, Pose, Skeleton, Space};

/// A skeleton uploaded once: its clips' tracks, its nodes and joints.
pub struct GpuSkeleton {
    pub(super) batch: GpuBatch,
    pub(super) f32s: wgpu::Buffer,
    pub(super) u32s: wgpu::Buffer,
    pub(super) nodes: usize,
    joints: usize,
    pub(super) ranges: Vec<(f64, f64)>,
    /// Each depth level's nodes: where their list starts in `u32s` and
    /// how many.
    levels: Vec<(u32, u32)>,
}

/// How the GPU composes the hierarchy ([`Gpu::joint_matrices_with`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hierarchy {
    /// One invocation per pose walks the nodes parents first (one
    /// dispatch).
    Walk,
    /// One dispatch per depth level, an invocation per pose and node of
    /// the level, then one per pose and joint for the joints.
    Levels,
}

impl GpuSkeleton {
    /// Its joints.
    pub fn joints(&self) -> usize {
        self.joints
    }

    /// The skeleton stage's buffers (the sample stage's layout after its
    /// parameters): the clips' tracks and segments, `palette` (4),
    /// `scratch` for the nodes' globals (5), its numbers (6), `poses` (7:
    /// the poses, or a crowd frame's instances) and its indices (8).
    pub(super) fn bindings<'a>(
        &'a self,
        palette: &'a wgpu::Buffer,
        scratch: &'a wgpu::Buffer,
        poses: &'a wgpu::Buffer,
    ) -> [Option<&'a wgpu::Buffer>; 9] {
        let chunk = &self.batch.chunks[0];
        [
            Some(&chunk.track_buf),
            Some(&chunk.segment_buf),
            None,
            Some(palette),
            Some(scratch),
            Some(&self.f32s),
            Some(poses),
            Some(&self.u32s),
            None,
        ]
    }
}

/// Joint matrices left on the GPU: for pose `p` and joint `j`, three
/// `vec4<f32>` rows (the top three rows of the joint's 4×4 matrix, the
/// fourth being `0 0 0 1`) at byte `48 (p · joints + j)`, 48 bytes a joint,
/// no padding between poses. A vertex shader binds the buffer as its
/// palette (WGSL `var<storage, read> palette: array<vec4<f32>>`, joint
/// `j` of pose `p` at `3 (p · joints + j)`; a point `x` goes to
/// `vec3(dot(r0, x), dot(r1, x), dot(r2, x))` with `x.w = 1`); the usage is
/// `STORAGE | COPY_SRC | VERTEX`.
pub struct GpuPalette {
    buffer: wgpu::Buffer,
    poses: usize,
    joints: usize,
}

impl GpuPalette {
    /// The buffer (at least one joint long).
    pub fn buffer(&self) -> &wgpu::Buffer {
        &self.buffer
    }
    /// Poses.
    pub fn poses(&self) -> usize {
        self.poses
    }
    /// Joints per pose.
    pub fn joints(&self) -> usize {
        self.joints
    }
    /// Bytes from one joint to the next (48).
    pub fn stride(&self) -> usize {
        48
    }
}

impl Gpu {
    /// A palette buffer of `matrices` joint matrices (48 bytes each, at
    /// least one; `STORAGE | COPY_SRC | VERTEX`) and the device's largest
    /// storage binding, or the error naming `what` where it does not fit.
    pub(super) fn palette_buffer(
        &self,
        matrices: usize,
        what: &str,
    ) -> Result<(wgpu::Buffer, u64)> {
        let l = self.device.limits();
        let max = l.max_storage_buffer_binding_size.min(l.max_buffer_size);
        let bytes = (matrices * 48) as u64;
        if bytes > max || bytes > self.limits.max_output_bytes {
            return Err(Error::OutOfMemory(format!(
                "{what} need {bytes} bytes of palette; this device binds at most {max} bytes in one storage buffer"
            )));
        }
        let usage =
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::VERTEX;
        Ok((self.buffer("joint palette", bytes.max(48), usage)?, max))
    }

    /// Uploads `skeleton`'s clips (one segment chunk: a skeleton whose
    /// tracks need more than [`ChunkLimits::max_segments`] segments is an
    /// [`Error::OutOfMemory`]), nodes and joints.
    ///
    /// Errors: those of [`Skeleton::packed`], [`Error::OutOfMemory`],
    /// [`Error::Gpu`].
    pub fn upload_skeleton(&self, skeleton: &Skeleton) -> Result<GpuSkeleton> {
        self.upload_skeleton_with(skeleton, &[], &[]).map(|s| s.0)
    }

    /// [`Gpu::upload_skeleton`] with `numbers` after the inverse bind
    /// matrices in its numbers and `words` after its indices: the
    /// skeleton and where `words` start.
    pub(super) fn upload_skeleton_with(
        &self,
        skeleton: &Skeleton,
        numbers: &[[f32; 4]],
        words: &[[u32; 4]],
    ) -> Result<(GpuSkeleton, u32)> {
        let p: PackedSkeleton = skeleton.packed()?;
        let batch = self.upload(&p.batch)?;
        if batch.chunks.len() > 1 {
            return Err(Error::OutOfMemory(format!(
                "skeleton '{}': its clips' {} segments need more than one segment binding",
                skeleton.name,
                p.batch.segments.len()
            )));
        }
        let (nodes, joints) = (p.rest.len(), p.joints.len());
        let mut f = Vec::with_capacity(3 * (nodes + joints));
        for (t, q, s) in &p.rest {
            f.push(t.extend(0.0).to_array());
            f.push(q.to_array());
            f.push(s.extend(0.0).to_array());
        }
        for m in &p.inverse_bind {
            let r = m.transpose().to_cols_array();
            for k in 0..3 {
                f.push([r[4 * k], r[4 * k + 1], r[4 * k + 2], r[4 * k + 3]]);
            }
        }
        let none = u32::MAX;
        let mut u: Vec<[u32; 4]> = p
            .parents
            .iter()
            .map(|q| [q.map_or(none, |q| q as u32), 0, 0, 0])
            .collect();
        for clip in &p.index {
            for ix in clip {
                u.push([
                    ix[0].unwrap_or(none),
                    ix[1].unwrap_or(none),
                    ix[2].unwrap_or(none),
                    0,
                ]);
            }
        }
        u.extend(p.joints.iter().map(|&k| [k as u32, 0, 0, 0]));
        // each depth level's nodes, root level first
        let mut depth = vec![0usize; nodes];
        for k in 0..nodes {
            if let Some(q) = p.parents[k] {
                depth[k] = depth[q] + 1;
            }
        }
        let deepest = depth.iter().copied().max().unwrap_or(0);
        let mut levels = vec![];
        for d in 0..=deepest {
            let start = u.len() as u32;
            u.extend(
                (0..nodes)
                    .filter(|&k| depth[k] == d)
                    .map(|k| [k as u32, 0, 0, 0]),
            );
            levels.push((start, u.len() as u32 - start));
        }
        f.extend_from_slice(numbers);
        let words_at = u.len() as u32;
        u.extend_from_slice(words);
        // (a binding is never empty)
        f.push([0.0; 4]);
        let storage = wgpu::BufferUsages::STORAGE;
        let s = GpuSkeleton {
            batch,
            f32s: self.buffer_init("skeleton numbers", bytemuck::cast_slice(&f), storage)?,
            u32s: self.buffer_init("skeleton indices", bytemuck::cast_slice(&u), storage)?,
            nodes,
            joints,
            ranges: p.ranges,
            levels: if nodes == 0 { vec![] } else { levels },
        };
        Ok((s, words_at))
    }

    /// Every pose's joint matrices into a new palette on the GPU (see
    /// [`GpuPalette`]; [`Gpu::read_palette`] reads it): the kernel
    /// evaluates each node's tracks with the crate's f32 evaluator, blends
    /// and composes the hierarchy root first, one invocation per pose.
    /// Accuracy against the f64 reference: within 1e-5 of the skeleton's
    /// extent (tested). The call returns once the work is submitted.
    ///
    /// Errors: those of the poses ([`Skeleton::joint_matrices`]),
    /// [`Error::OutOfMemory`] for a palette past the device's largest
    /// storage binding, [`Error::Gpu`].
    pub fn joint_matrices(
        &self,
        skeleton: &GpuSkeleton,
        poses: &[Pose],
        space: Space,
    ) -> Result<GpuPalette> {
        self.joint_matrices_with(skeleton, poses, space, Hierarchy::Walk)
    }

    /// [`Gpu::joint_matrices`] with the hierarchy composed as `hierarchy`
    /// says (the same matrices, bit for bit: the same operations per node).
    ///
    /// Errors: those of [`Gpu::joint_matrices`].
    pub fn joint_matrices_with(
        &self,
        skeleton: &GpuSkeleton,
        poses: &[Pose],
        space: Space,
        hierarchy: Hierarchy,
    ) -> Result<GpuPalette> {
        let (palette, jobs) = self.joint_jobs(skeleton, poses, space, hierarchy)?;
        let mut enc = self.device.create_command_encoder(&Default::default());
        self.record_jobs(&mut enc, &jobs, None)?;
        self.submit(enc)?;
        Ok(palette)
    }

    /// The palette [`Gpu::joint_matrices`] writes and its dispatches, each
    /// with its bind group and workgroups.
    #[allow(clippy::type_complexity)]
    fn joint_jobs(
        &self,
        skeleton: &GpuSkeleton,
        poses: &[Pose],
        space: Space,
        hierarchy: Hierarchy,
    ) -> Result<(GpuPalette, Vec<(Kernel, wgpu::BindGroup, [u32; 2])>)> {
        crate::skeleton::check_poses(poses, skeleton.ranges.len())?;
        let packed: Vec<PackedPose> = poses
            .iter()
            .map(|p| {
                let (t, second) = p.times(|c| skeleton.ranges[c]);
                let (t_hi, t_lo) = split(t);
                let (blend_clip, weight, (b_hi, b_lo)) = match second {
                    Some((b, tb)) => (b.clip as u32, b.weight as f32, split(tb)),
                    None => (POSE_NO_BLEND, 0.0, (0.0, 0.0)),
                };
                PackedPose {
                    clip: p.clip as u32,
                    blend_clip,
                    weight,
                    _pad: 0,
                    t_hi,
                    t_lo,
                    b_hi,
                    b_lo,
                }
            })
            .collect();
        let (n, j, k) = (poses.len(), skeleton.joints, skeleton.nodes);
        let (palette, max) = self.palette_buffer(n * j, &format!("{n} poses of {j} joints"))?;
        // the globals of one dispatch's poses, reused by the next
        let per = (max / (48 * k.max(1) as u64)).max(1) as usize;
        // (each dispatch's invocations within the limit: with levels, a
        // pose's widest level or its joints)
        let widest = match hierarchy {
            Hierarchy::Walk => 1,
            Hierarchy::Levels => skeleton
                .levels
                .iter()
                .map(|l| l.1 as usize)
                .max()
                .unwrap_or(1)
                .max(j),
        };
        let per = per.min(self.limits.max_queries / widest.max(1)).max(1);
        let scratch = self.buffer(
            "node globals",
            (48 * k.max(1) * per.min(n.max(1))) as u64,
            wgpu::BufferUsages::STORAGE,
        )?;
        let pose_buf = self.storage_of("poses", &packed)?;
        let chunk = &skeleton.batch.chunks[0];
        let mut jobs = vec![];
        let rot = chunk.rotations;
        for (first, count) in pieces(n, per) {
            let base = PackedParams {
                count: count as u32,
                first: first as u32,
                samples: k as u32,
                flags: u32::from(space == Space::Skin),
                base: j as u32,
                lanes: skeleton.ranges.len() as u32,
                ..Default::default()
            };
            let mut job = |kernel: Kernel, params: PackedParams, threads: usize| -> Result<()> {
                let bufs = skeleton.bindings(&palette, &scratch, &pose_buf);
                let pbuf = self.params_buffer(params)?;
                let bind = self.bind(&self.sample_layout, &pbuf, &bufs);
                jobs.push((kernel, bind, workgroups(threads, false)));
                Ok(())
            };
            match hierarchy {
                Hierarchy::Walk => job(Kernel::new(Stage::Joints, rot), base, count)?,
                Hierarchy::Levels => {
                    for &(start, len) in &skeleton.levels {
                        let threads = count * len as usize;
                        let params = PackedParams {
                            count: threads as u32,
                            base: len,
                            flags: start,
                            ..base
                        };
                        job(Kernel::new(Stage::JointsLevel, rot), params, threads)?;
                    }
                    let threads = count * j;
                    let params = PackedParams {
                        count: threads as u32,
                        ..base
                    };
                    job(Kernel::new(Stage::JointsOut, rot), params, threads)?;
                }
            }
        }
        Ok((
            GpuPalette {
                buffer: palette,
                poses: n,
                joints: j,
            },
            jobs,
        ))
    }

    /// Times [`Gpu::joint_matrices`]: `repeats` runs of its dispatches into
    /// one palette (buffers and bind groups made once), the best kernel
    /// time from timestamps and the best wall time around submit and wait.
    ///
    /// Errors: those of [`Gpu::joint_matrices`].
    pub fn time_joint_matrices(
        &self,
        skeleton: &GpuSkeleton,
        poses: &[Pose],
        (space, hierarchy): (Space, Hierarchy),
        repeats: usize,
    ) -> Result<GpuTiming> {
        let (_palette, jobs) = self.joint_jobs(skeleton, poses, space, hierarchy)?;
        self.time_recorded(repeats, |enc, q| self.record_jobs(enc, &jobs, q))
    }

    /// Reads a palette back: pose after pose, joint after joint, each the
    /// top three rows row by row (as [`Skeleton::joint_matrices`]).
    ///
    /// Errors: [`Error::Gpu`].
    pub fn read_palette(&self, palette: &GpuPalette) -> Result<Vec<[f32; 12]>> {
        let n = palette.poses * palette.joints;
        if n == 0 {
            return Ok(vec![]);
        }
        let bytes = self.read_buffers(&[(&palette.buffer, (n * 48) as u64)])?;
        Ok(bytes[0][..n * 48]
            .chunks_exact(48)
            .map(|c| {
                std::array::from_fn(|i| {
                    f32::from_le_bytes([c[4 * i], c[4 * i + 1], c[4 * i + 2], c[4 * i + 3]])
                })
            })
            .collect())
    }
}
