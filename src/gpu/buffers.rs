//! Buffers: uploads, output buffers, submission, readback.

use super::*;

impl Gpu {
    /// The grid steps of `chunk`'s tracks, uploaded.
    pub(super) fn chunk_steps(
        &self,
        steps: &[layout::PackedGrid],
        chunk: &TrackChunk,
    ) -> Result<wgpu::Buffer> {
        self.buffer_init(
            "grids",
            bytemuck::cast_slice(&steps[chunk.tracks.clone()]),
            wgpu::BufferUsages::STORAGE,
        )
    }

    /// A read-only storage buffer holding `items`.
    pub(super) fn storage_of<T: bytemuck::Pod>(
        &self,
        label: &str,
        items: &[T],
    ) -> Result<wgpu::Buffer> {
        self.buffer_init(
            label,
            bytemuck::cast_slice(items),
            wgpu::BufferUsages::STORAGE,
        )
    }

    /// Creates a buffer with contents, reporting out-of-memory as an error.
    pub(super) fn buffer_init(
        &self,
        label: &str,
        contents: &[u8],
        usage: wgpu::BufferUsages,
    ) -> Result<wgpu::Buffer> {
        let size = if contents.is_empty() {
            256
        } else {
            contents.len() as u64
        };
        self.check_size(label, size)?;
        let scope = crate::gpu::wait::Scope::push(&self.device, wgpu::ErrorFilter::OutOfMemory);
        // not create_buffer_init: mapping at creation panics inside wgpu
        // when the device is lost; a queued write reports through the
        // error sink instead
        let buf = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: size.next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT),
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        if let Some(e) = scope.error() {
            return Err(Error::OutOfMemory(format!("{label} ({size} bytes): {e}")));
        }
        if !contents.is_empty() {
            let aligned = contents
                .len()
                .next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT as usize);
            if aligned == contents.len() {
                self.queue.write_buffer(&buf, 0, contents);
            } else {
                let mut padded = contents.to_vec();
                padded.resize(aligned, 0);
                self.queue.write_buffer(&buf, 0, &padded);
            }
        }
        self.take_error()?;
        Ok(buf)
    }

    pub(super) fn buffer(
        &self,
        label: &str,
        size: u64,
        usage: wgpu::BufferUsages,
    ) -> Result<wgpu::Buffer> {
        let size = size.max(16);
        self.check_size(label, size)?;
        let scope = crate::gpu::wait::Scope::push(&self.device, wgpu::ErrorFilter::OutOfMemory);
        let buf = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage,
            mapped_at_creation: false,
        });
        if let Some(e) = scope.error() {
            return Err(Error::OutOfMemory(format!("{label} ({size} bytes): {e}")));
        }
        Ok(buf)
    }

    pub(super) fn check_size(&self, label: &str, size: u64) -> Result<()> {
        let max = self.device.limits().max_buffer_size;
        if size > max {
            return Err(Error::OutOfMemory(format!(
                "{label}: {size} bytes is over the device's largest buffer ({max} bytes)"
            )));
        }
        Ok(())
    }

    /// Uploads a packed batch (split into segment chunks as the limits require).
    ///
    /// Errors: [`Error::OutOfMemory`], [`Error::Gpu`].
    pub fn upload(&self, batch: &Batch) -> Result<GpuBatch> {
        let storage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
        let mut chunks = vec![];
        for range in batch.segment_chunks(self.limits.max_segments) {
            let (tracks, segs) = batch.chunk(range.clone());
            let rotations = tracks
                .iter()
                .any(|t| (t.flags >> layout::ROT_SHIFT) & layout::ROT_MASK != 0);
            chunks.push(TrackChunk {
                tracks: range,
                track_buf: self.buffer_init("tracks", bytemuck::cast_slice(&tracks), storage)?,
                segment_buf: self.buffer_init("segments", bytemuck::cast_slice(segs), storage)?,
                rotations,
            });
        }
        self.take_error()?;
        Ok(GpuBatch {
            chunks,
            host: batch.clone(),
        })
    }

    /// Uploads any-degree Bezier curves.
    pub fn upload_curves(&self, curves: &CurveBatch) -> Result<GpuCurves> {
        let storage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
        Ok(GpuCurves {
            curves: self.buffer_init("curves", bytemuck::cast_slice(&curves.curves), storage)?,
            points: self.buffer_init("points", bytemuck::cast_slice(&curves.points), storage)?,
            host: curves.clone(),
        })
    }

    pub(super) fn out_buffers(
        &self,
        n: usize,
        derivative: bool,
    ) -> Result<(wgpu::Buffer, Option<wgpu::Buffer>)> {
        let usage =
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::VERTEX;
        let values = self.buffer("values", n as u64 * 16, usage)?;
        let derivs = if derivative {
            Some(self.buffer("derivatives", n as u64 * 16, usage)?)
        } else {
            None
        };
        Ok((values, derivs))
    }

    pub(super) fn submit(&self, enc: wgpu::CommandEncoder) -> Result<()> {
        self.queue.submit([enc.finish()]);
        self.take_error()
    }

    /// Copies buffers to mappable ones in one submission, waits, and returns
    /// their first `len` bytes each.
    pub(super) fn read_buffers(&self, bufs: &[(&wgpu::Buffer, u64)]) -> Result<Vec<Vec<u8>>> {
        self.read_buffers_with(bufs, &mut vec![])
    }

    /// [`Gpu::read_buffers`] through `keep`: its staging buffers are used
    /// where they are large enough, new ones replace the others, and all
    /// are unmapped and left in `keep` for the next read.
    pub(super) fn read_buffers_with(
        &self,
        bufs: &[(&wgpu::Buffer, u64)],
        keep: &mut Vec<wgpu::Buffer>,
    ) -> Result<Vec<Vec<u8>>> {
        let mut enc = self.device.create_command_encoder(&Default::default());
        self.stage_copies(&mut enc, bufs, keep)?;
        self.queue.submit([enc.finish()]);
        let lens: Vec<u64> = bufs.iter().map(|b| b.1).collect();
        let status = start_maps(keep, &lens);
        self.finish_maps(keep, &lens, &status, None)
    }

    /// Records copies of `bufs` (each its first `len` bytes) into the
    /// staging buffers of `keep`: used where large enough, replaced where
    /// not, one per buffer.
    pub(super) fn stage_copies(
        &self,
        enc: &mut wgpu::CommandEncoder,
        bufs: &[(&wgpu::Buffer, u64)],
        keep: &mut Vec<wgpu::Buffer>,
    ) -> Result<()> {
        keep.truncate(bufs.len());
        for (i, &(src, len)) in bufs.iter().enumerate() {
            if keep.get(i).is_none_or(|b| b.size() < len.max(16)) {
                let dst = self.buffer(
                    "readback",
                    len,
                    wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                )?;
                if i < keep.len() {
                    keep[i] = dst;
                } else {
                    keep.push(dst);
                }
            }
            if len > 0 {
                enc.copy_buffer_to_buffer(src, 0, &keep[i], 0, len);
            }
        }
        Ok(())
    }

    /// Waits for the maps that [`start_maps`] asked for (for submission
    /// `after` to finish, or for all work), copies the mapped bytes out and
    /// unmaps the staging buffers for their next use.
    pub(super) fn finish_maps(
        &self,
        staging: &[wgpu::Buffer],
        lens: &[u64],
        status: &Arc<Mutex<Vec<String>>>,
        after: Option<wgpu::SubmissionIndex>,
    ) -> Result<Vec<Vec<u8>>> {
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: after,
                timeout: None,
            })
            .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
        self.take_error()?;
        if let Some(e) = status.lock().ok().and_then(|s| s.first().cloned()) {
            return Err(Error::Gpu(format!("reading results back: {e}")));
        }
        let out = super::wait::copy_mapped(staging, lens);
        for (b, &len) in staging.iter().zip(lens) {
            if len > 0 {
                b.unmap();
            }
        }
        out
    }

    /// Reads every chunk of `out` back in one submission, in result order.
    ///
    /// Errors: [`Error::Gpu`] (device lost, mapping failed), [`Error::OutOfMemory`],
    /// [`Error::HostMemory`] when the host cannot hold the results.
    pub fn read(&self, out: &GpuOutput) -> Result<Samples> {
        self.read_with(out, &mut vec![])
    }

    /// [`Gpu::read`] through the staging buffers in `staging` (kept for the
    /// next read; see [`Gpu::read_buffers_with`]).
    pub(super) fn read_with(
        &self,
        out: &GpuOutput,
        staging: &mut Vec<wgpu::Buffer>,
    ) -> Result<Samples> {
        let bytes = self.read_buffers_with(&output_buffers(out, out.derivative), staging)?;
        assemble(out, out.derivative, &bytes)
    }
}

/// The buffers to read back for `out`, each with its length in bytes:
/// values, and derivatives when `derivative` (and `out` has them), chunk
/// after chunk.
pub(super) fn output_buffers(out: &GpuOutput, derivative: bool) -> Vec<(&wgpu::Buffer, u64)> {
    let mut bufs = vec![];
    for c in &out.chunks {
        let len = c.indices.len() as u64 * 16;
        bufs.push((&c.values, len));
        if let Some(d) = c.derivs.as_ref().filter(|_| derivative) {
            bufs.push((d, len));
        }
    }
    bufs
}

/// Asks for every staging buffer with a non-zero length to be mapped once
/// the GPU is done with it; failures land in the returned list.
pub(super) fn start_maps(staging: &[wgpu::Buffer], lens: &[u64]) -> Arc<Mutex<Vec<String>>> {
    let status: Arc<Mutex<Vec<String>>> = Arc::default();
    for (b, &len) in staging.iter().zip(lens) {
        if len == 0 {
            continue;
        }
        let s = status.clone();
        b.slice(..len).map_async(wgpu::MapMode::Read, move |r| {
            if let Err(e) = r
                && let Ok(mut s) = s.lock()
            {
                s.push(e.to_string());
            }
        });
    }
    status
}

/// The results of `out` from the bytes of [`output_buffers`] (read with
/// `derivative`), in result order.
pub(super) fn assemble(out: &GpuOutput, derivative: bool, bytes: &[Vec<u8>]) -> Result<Samples> {
    // chunks whose ranges tile 0..len in order are appended as they
    // come; otherwise each is placed at its indices in a zeroed vector
    let mut next = 0;
    let in_order = out.chunks.iter().all(|c| match &c.indices {
        ChunkIndices::Range(r) if r.start == next => {
            next = r.end;
            true
        }
        _ => false,
    }) && next == out.len;
    let start = |what: &str| -> Result<Vec<[f32; 4]>> {
        let mut v = crate::error::try_vec(out.len, what)?;
        if !in_order {
            v.resize(out.len, [0.0; 4]);
        }
        Ok(v)
    };
    let mut res = Samples {
        values: start("GPU results read back")?,
        derivs: if derivative {
            start("GPU derivatives read back")?
        } else {
            vec![]
        },
    };
    let mut it = bytes.iter();
    for c in &out.chunks {
        let place = |dst: &mut Vec<[f32; 4]>, src: &[u8]| {
            let src: &[[f32; 4]] = bytemuck::cast_slice(src);
            match &c.indices {
                ChunkIndices::Range(_) if in_order => dst.extend_from_slice(src),
                ChunkIndices::Range(r) => dst[r.clone()].copy_from_slice(src),
                ChunkIndices::List(l) => {
                    for (&i, s) in l.iter().zip(src) {
                        dst[i as usize] = *s;
                    }
                }
            }
        };
        if let Some(v) = it.next() {
            place(&mut res.values, v);
        }
        if c.derivs.is_some()
            && derivative
            && let Some(d) = it.next()
        {
            place(&mut res.derivs, d);
        }
    }
    // (a no-op unless a chunk came back without its buffers)
    res.values.resize(out.len, [0.0; 4]);
    if derivative {
        res.derivs.resize(out.len, [0.0; 4]);
    }
    Ok(res)
}
