//! inbetween in the browser: the crate built for `wasm32-unknown-unknown`
//! with wgpu's WebGPU backend, bound to JavaScript by wasm-bindgen
//! (`web/build.sh` makes the ES module `web/pkg/inbetween_web.js` and its
//! TypeScript declarations).
//!
//! ```js
//! import init, { Crowd, evalTracks } from "./pkg/inbetween_web.js";
//! await init();
//! const crowd = Crowd.fromJson(await (await fetch("crowd.json")).text());
//! const f = await crowd.frame(1.5);   // WebGPU; crowd.frameCpu(1.5) on the CPU
//! f.positions; f.headings;            // Float32Array, 4 floats an agent
//! ```
//!
//! Errors are JavaScript exceptions whose message is the crate's
//! (`crowd.json:3:14: ...` for a bad file).

use inbetween::crowd::CrowdFile;
use inbetween::gpu::{Gpu, GpuCrowd};
use inbetween::render::{Renderer, View};
use wasm_bindgen::prelude::*;

fn js(e: inbetween::Error) -> JsError {
    JsError::new(&e.to_string())
}

/// A crowd file's crowd, on the CPU and (after the first [`Crowd::frame`]
/// or [`Crowd::draw`]) on the page's WebGPU device.
#[wasm_bindgen]
pub struct Crowd {
    file: CrowdFile,
    gpu: Option<State>,
}

/// The crowd on the page's device, and the canvas it draws into.
struct State {
    instance: wgpu::Instance,
    gpu: Gpu,
    up: GpuCrowd,
    canvas: Option<Canvas>,
}

/// A canvas configured for the crate's renderer.
struct Canvas {
    element: web_sys::HtmlCanvasElement,
    surface: wgpu::Surface<'static>,
    renderer: Renderer,
    size: (u32, u32),
}

/// One frame: every agent's position and heading, 4 floats each (`x, y,
/// z, w`; components past the path's are 0), in agent order; for a crowd
/// with particles who is alive (1 or 0 an agent; walkers always are) and
/// the particles' attributes.
#[wasm_bindgen]
pub struct Frame {
    positions: Vec<f32>,
    headings: Vec<f32>,
    particles: Option<inbetween::crowd::Particles>,
}

#[wasm_bindgen]
impl Frame {
    /// Positions, 4 floats an agent.
    #[wasm_bindgen(getter)]
    pub fn positions(&self) -> js_sys::Float32Array {
        js_sys::Float32Array::from(&self.positions[..])
    }
    /// Headings (unit tangents in the direction of travel), 4 floats an
    /// agent.
    #[wasm_bindgen(getter)]
    pub fn headings(&self) -> js_sys::Float32Array {
        js_sys::Float32Array::from(&self.headings[..])
    }
    /// Who is alive (1 or 0 an agent), for a crowd with particles;
    /// `undefined` otherwise.
    #[wasm_bindgen(getter)]
    pub fn alive(&self) -> Option<js_sys::Uint8Array> {
        let p = self.particles.as_ref()?;
        let a: Vec<u8> = p.alive.iter().map(|&a| a as u8).collect();
        Some(js_sys::Uint8Array::from(&a[..]))
    }
    /// The particles' attributes at the frame: `attributeWidth` numbers an
    /// agent, the crowd file's attributes in order (NaN where dead or
    /// without it); `undefined` without particles.
    #[wasm_bindgen(getter)]
    pub fn attributes(&self) -> Option<js_sys::Float32Array> {
        let p = self.particles.as_ref()?;
        Some(js_sys::Float32Array::from(&p.values[..]))
    }
    /// Numbers an agent in `attributes` (0 without particles).
    #[wasm_bindgen(getter, js_name = attributeWidth)]
    pub fn attribute_width(&self) -> usize {
        self.particles.as_ref().map_or(0, |p| p.width)
    }
}

fn frame_of(s: inbetween::Samples, particles: Option<inbetween::crowd::Particles>) -> Frame {
    Frame {
        positions: s.values.iter().flatten().copied().collect(),
        headings: s.derivs.iter().flatten().copied().collect(),
        particles,
    }
}

/// The page's WebGPU adapter and device (the adapter's own limits) and the
/// crowd uploaded to it.
async fn state(file: &CrowdFile) -> Result<State, JsError> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let gpu = Gpu::on_instance(&instance).await.map_err(js)?;
    let up = gpu.upload_crowd_file(file).map_err(js)?;
    Ok(State {
        instance,
        gpu,
        up,
        canvas: None,
    })
}

#[wasm_bindgen]
impl Crowd {
    /// The crowd of a crowd file's text. A page has no file system: the
    /// files its paths reference (`"file"`, `"gltf"`) come in `files`, an
    /// object from each name as the crowd file writes it to the file's
    /// text (a string) or bytes (a `Uint8Array`); a reference to anything
    /// else is an error.
    ///
    /// Throws the file's error with its line and column.
    #[wasm_bindgen(js_name = fromJson)]
    pub fn from_json(text: &str, files: Option<js_sys::Object>) -> Result<Crowd, JsError> {
        let mut given = std::collections::HashMap::new();
        if let Some(files) = files {
            for entry in js_sys::Object::entries(&files).iter() {
                let pair = js_sys::Array::from(&entry);
                let name = pair
                    .get(0)
                    .as_string()
                    .ok_or_else(|| JsError::new("files: a name that is not a string"))?;
                let value = pair.get(1);
                let bytes = match value.as_string() {
                    Some(text) => text.into_bytes(),
                    None if value.is_instance_of::<js_sys::Uint8Array>() => {
                        js_sys::Uint8Array::from(value).to_vec()
                    }
                    None => {
                        return Err(JsError::new(&format!(
                            "files: '{name}' is neither a string nor a Uint8Array"
                        )));
                    }
                };
                given.insert(name, bytes);
            }
        }
        let file =
            inbetween::crowd::file::parse_with_files("crowd.json", text, &given).map_err(js)?;
        Ok(Crowd { file, gpu: None })
    }

    /// Agents in the crowd.
    #[wasm_bindgen(getter)]
    pub fn agents(&self) -> usize {
        self.file.crowd.agents().len()
    }

    /// The frame at `time` on the page's WebGPU device (the crowd is
    /// uploaded on the first call; the frame is read back).
    ///
    /// Throws where the page has no WebGPU or the device fails.
    pub async fn frame(&mut self, time: f64) -> Result<Frame, JsError> {
        if self.gpu.is_none() {
            self.gpu = Some(state(&self.file).await?);
        }
        let st = self.gpu.as_mut().ok_or_else(|| JsError::new("no GPU"))?;
        st.gpu.crowd_frame(&mut st.up, time).map_err(js)?;
        let (s, p) = st
            .gpu
            .read_frame_particles_async(&st.up)
            .await
            .map_err(js)?;
        Ok(frame_of(s, p))
    }

    /// The frame at `time` on the CPU (the f32 mirror of the GPU kernel, on
    /// this thread).
    #[wasm_bindgen(js_name = frameCpu)]
    pub fn frame_cpu(&self, time: f64) -> Result<Frame, JsError> {
        let s = self.file.crowd.eval_cpu(time).map_err(js)?;
        let p = if self.file.has_particles() {
            Some(self.file.particles_at(time).map_err(js)?)
        } else {
            None
        };
        Ok(frame_of(s, p))
    }

    /// Draws the frame at `time` into `canvas` (a WebGPU canvas context,
    /// configured here for the crate's renderer at the canvas's size): the
    /// crowd's frame is computed and drawn on the GPU, nothing is read
    /// back. The first call sets the device up; a canvas of another size
    /// (or another canvas) gets a new renderer.
    ///
    /// Throws where the page has no WebGPU or the device fails.
    pub async fn draw(
        &mut self,
        canvas: web_sys::HtmlCanvasElement,
        time: f64,
    ) -> Result<(), JsError> {
        if self.gpu.is_none() {
            self.gpu = Some(state(&self.file).await?);
        }
        let st = self.gpu.as_mut().ok_or_else(|| JsError::new("no GPU"))?;
        let size = (canvas.width().max(1), canvas.height().max(1));
        let stale = st
            .canvas
            .as_ref()
            .is_none_or(|c| c.size != size || c.element != canvas);
        if stale {
            let surface = st
                .instance
                .create_surface(wgpu::SurfaceTarget::Canvas(canvas.clone()))
                .map_err(|e| JsError::new(&format!("canvas: {e}")))?;
            surface.configure(
                st.gpu.device(),
                &wgpu::SurfaceConfiguration {
                    usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                    format: inbetween::render::FORMAT,
                    width: size.0,
                    height: size.1,
                    present_mode: wgpu::PresentMode::Fifo,
                    desired_maximum_frame_latency: 2,
                    alpha_mode: wgpu::CompositeAlphaMode::Auto,
                    view_formats: vec![],
                    color_space: wgpu::SurfaceColorSpace::Auto,
                },
            );
            let view = View {
                width: size.0,
                height: size.1,
                glyph: None,
                paths: true,
                tilt: 0.0,
            };
            let renderer = Renderer::new(&st.gpu, &self.file.crowd, view).map_err(js)?;
            st.canvas = Some(Canvas {
                element: canvas,
                surface,
                renderer,
                size,
            });
        }
        let c = st
            .canvas
            .as_ref()
            .ok_or_else(|| JsError::new("no canvas"))?;
        let texture = match c.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            other => return Err(JsError::new(&format!("canvas texture: {other:?}"))),
        };
        let target = texture.texture.create_view(&Default::default());
        let mut enc = st.gpu.device().create_command_encoder(&Default::default());
        st.gpu
            .encode_frame(&mut st.up, &mut enc, time)
            .map_err(js)?;
        let instances = st.up.instances().ok_or_else(|| JsError::new("no frame"))?;
        c.renderer.draw_into(&mut enc, instances, &target);
        st.gpu.queue().submit([enc.finish()]);
        st.gpu.queue().present(texture);
        Ok(())
    }
}

/// Every channel of a keyframe file's text at each of `times`, in the f64
/// reference: an object `{ names, dims, values }`, `values` a
/// `Float64Array` of `times.length` rows, each the channels' components
/// in file order (`dims[i]` for channel `i`).
///
/// Throws the file's error with its line and column.
#[wasm_bindgen(js_name = evalTracks)]
pub fn eval_tracks(json: &str, times: &[f64]) -> Result<JsValue, JsError> {
    let doc = inbetween::json::parse("tracks.json", json).map_err(js)?;
    let tracks: Vec<&inbetween::Track> = doc.clip.channels().collect();
    let names = js_sys::Array::new();
    let dims = js_sys::Array::new();
    for t in &tracks {
        names.push(&JsValue::from_str(t.name()));
        dims.push(&JsValue::from(t.dim() as u32));
    }
    let mut values =
        Vec::with_capacity(times.len() * tracks.iter().map(|t| t.dim()).sum::<usize>());
    for &time in times {
        for t in &tracks {
            let v = t.eval(time);
            values.extend_from_slice(&v.to_array()[..t.dim()]);
        }
    }
    let out = js_sys::Object::new();
    let set = |k: &str, v: &JsValue| js_sys::Reflect::set(&out, &JsValue::from_str(k), v);
    set("names", &names).map_err(|_| JsError::new("evalTracks: result"))?;
    set("dims", &dims).map_err(|_| JsError::new("evalTracks: result"))?;
    set("values", &js_sys::Float64Array::from(&values[..]))
        .map_err(|_| JsError::new("evalTracks: result"))?;
    Ok(out.into())
}
