//! Waiting for the GPU on both targets. Natively the library blocks
//! (`pollster`, `Device::poll`); in a browser nothing may block: WebGPU
//! answers through the page's event loop, so error scopes are not popped
//! there (their errors reach the device's uncaptured-error sink, which the
//! next readback reports) and readbacks are `async` ([`Gpu::read_instances_async`]).

use super::*;

/// An error scope: pushed natively, none in a browser.
pub(crate) struct Scope(#[cfg(not(target_arch = "wasm32"))] wgpu::ErrorScopeGuard);

impl Scope {
    /// Pushes a scope for `filter` on `device` (natively).
    pub(crate) fn push(device: &wgpu::Device, filter: wgpu::ErrorFilter) -> Self {
        #[cfg(not(target_arch = "wasm32"))]
        {
            Scope(device.push_error_scope(filter))
        }
        #[cfg(target_arch = "wasm32")]
        {
            let _ = (device, filter);
            Scope()
        }
    }

    /// The error the scope caught (natively; `None` in a browser, where it
    /// reaches the error sink instead).
    pub(crate) fn error(self) -> Option<wgpu::Error> {
        #[cfg(not(target_arch = "wasm32"))]
        {
            pollster::block_on(self.0.pop())
        }
        #[cfg(target_arch = "wasm32")]
        {
            None
        }
    }
}

impl Gpu {
    /// Reads `bufs` (each its first `len` bytes) back through new staging
    /// buffers, waiting without blocking: the future resolves when every
    /// map has completed (natively the device is polled to idle first; in
    /// a browser the maps complete in the event loop).
    ///
    /// Errors: [`Error::Gpu`] (an error the device reported, a failed map),
    /// [`Error::OutOfMemory`].
    pub(super) async fn read_buffers_async(
        &self,
        bufs: &[(&wgpu::Buffer, u64)],
    ) -> Result<Vec<Vec<u8>>> {
        let lens: Vec<u64> = bufs.iter().map(|b| b.1).collect();
        let mut staging = vec![];
        let mut enc = self.device.create_command_encoder(&Default::default());
        self.stage_copies(&mut enc, bufs, &mut staging)?;
        self.queue.submit([enc.finish()]);
        let mut done = vec![];
        for (b, &len) in staging.iter().zip(&lens) {
            if len == 0 {
                continue;
            }
            let (tx, rx) = futures_channel::oneshot::channel();
            b.slice(..len).map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
            done.push(rx);
        }
        #[cfg(not(target_arch = "wasm32"))]
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: None,
                timeout: None,
            })
            .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
        for rx in done {
            match rx.await {
                Ok(Ok(())) => {}
                Ok(Err(e)) => return Err(Error::Gpu(format!("reading results back: {e}"))),
                Err(_) => {
                    return Err(Error::Gpu(
                        "reading results back: the map was dropped".into(),
                    ));
                }
            }
        }
        self.take_error()?;
        copy_mapped(&staging, &lens)
    }
}

/// The first `len` bytes of each mapped staging buffer (nothing for a
/// length of 0), copied out.
pub(super) fn copy_mapped(staging: &[wgpu::Buffer], lens: &[u64]) -> Result<Vec<Vec<u8>>> {
    staging
        .iter()
        .zip(lens)
        .map(|(b, &len)| {
            if len == 0 {
                return Ok(vec![]);
            }
            let view = b
                .slice(..len)
                .get_mapped_range()
                .map_err(|e| Error::Gpu(format!("reading results back: {e}")))?;
            Ok(view.to_vec())
        })
        .collect()
}
