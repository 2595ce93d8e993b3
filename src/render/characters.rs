//! Characters drawn skinned: each character's mesh instanced for all its
//! agents, skinned in the vertex shader from the frame's palette, flat
//! shaded, depth-tested ([`Renderer::set_characters`]).

use super::pipelines::{DEPTH, FORMAT, buffer_with};
use super::{CharacterDraw, MeshDraw, Renderer};
use crate::error::{Error, Result};
use crate::gpu::Gpu;

/// The per-character uniform of `character_vs` (WGSL `Mesh`).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct PackedMesh {
    base: u32,
    joints: u32,
    _pad: [u32; 2],
    color: [f32; 4],
}

/// One vertex of a character's mesh (WGSL `character_vs`'s inputs).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct MeshVertex {
    position: [f32; 3],
    joints: [u32; 4],
    weights: [f32; 4],
}

impl Renderer {
    /// Draws `cf`'s characters from now on: each character's mesh (its
    /// first skinned primitive, four influences a vertex) instanced in one
    /// draw for all its agents, skinned in the vertex shader from `chars`'
    /// palette (the frame's, [`Gpu::encode_characters`] in the same
    /// encoder before [`Renderer::draw`]), flat shaded by one directional
    /// light in the material's base colour, depth-tested; the agents of a
    /// character are no longer drawn as arrowheads (the others still are;
    /// [`Renderer::set_visible`] hides arrowheads only). A character
    /// without a mesh is not drawn. Their instances are the characters'
    /// crowd's (48 bytes: [`Gpu::upload_crowd_file`]).
    ///
    /// Errors: [`Error::Usage`] when `cf` has another count of agents than
    /// this renderer's crowd; [`Error::OutOfMemory`], [`Error::Gpu`].
    pub fn set_characters(
        &mut self,
        gpu: &Gpu,
        cf: &crate::crowd::CrowdFile,
        chars: &crate::gpu::GpuCharacters,
    ) -> Result<()> {
        let device = gpu.device();
        if cf.crowd.agents().len() != self.agents {
            return Err(Error::Usage(format!(
                "characters of {} agents for a renderer of {}",
                cf.crowd.agents().len(),
                self.agents
            )));
        }
        let scope = crate::gpu::wait::Scope::push(device, wgpu::ErrorFilter::Validation);
        let oom = crate::gpu::wait::Scope::push(device, wgpu::ErrorFilter::OutOfMemory);
        let (mesh_layout, pipeline) = self.character_pipeline(device);
        let mut meshes = vec![];
        for (c, &(base, agents, joints)) in chars.parts().iter().enumerate() {
            let Some(mesh) = &cf.characters.characters[c].mesh else {
                continue;
            };
            meshes.push(mesh_draw(
                gpu,
                &mesh_layout,
                mesh,
                (base, agents, joints),
                chars.palette(),
            ));
        }
        if let Some(e) = oom.error() {
            return Err(Error::OutOfMemory(format!("characters: {e}")));
        }
        if let Some(e) = scope.error() {
            return Err(Error::Gpu(format!("characters: {e}")));
        }
        let hidden: Vec<bool> = (0..self.agents)
            .map(|i| cf.characters.of_agent.get(i).copied().flatten().is_none())
            .collect();
        self.set_visible(gpu, &hidden)?;
        self.characters = Some(CharacterDraw { pipeline, meshes });
        Ok(())
    }

    /// The characters' bind group layout (group 1: the palette, the mesh's
    /// uniform) and their depth-tested pipeline.
    fn character_pipeline(
        &self,
        device: &wgpu::Device,
    ) -> (wgpu::BindGroupLayout, wgpu::RenderPipeline) {
        let storage = |binding, ty, visibility| wgpu::BindGroupLayoutEntry {
            binding,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let mesh_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("character mesh"),
            entries: &[
                storage(
                    0,
                    wgpu::BufferBindingType::Storage { read_only: true },
                    wgpu::ShaderStages::VERTEX,
                ),
                storage(
                    1,
                    wgpu::BufferBindingType::Uniform,
                    wgpu::ShaderStages::VERTEX_FRAGMENT,
                ),
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("characters"),
            bind_group_layouts: &[Some(&self.view_layout), Some(&mesh_layout)],
            immediate_size: 0,
        });
        let vertex = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<MeshVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Uint32x4, 2 => Float32x4],
        };
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("characters"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &self.module,
                entry_point: Some("character_vs"),
                compilation_options: Default::default(),
                buffers: &[Some(vertex)],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &self.module,
                entry_point: Some("character_fs"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: FORMAT,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        (mesh_layout, pipeline)
    }
}

/// One character's mesh ready to draw: its vertices and triangles, and
/// the bind group of the palette with its part `(base, agents, joints)`.
fn mesh_draw(
    gpu: &Gpu,
    mesh_layout: &wgpu::BindGroupLayout,
    mesh: &crate::crowd::characters::CharacterMesh,
    (base, agents, joints): (usize, usize, usize),
    palette: &wgpu::Buffer,
) -> MeshDraw {
    let device = gpu.device();
    let verts: Vec<MeshVertex> = (0..mesh.positions.len())
        .map(|v| MeshVertex {
            position: mesh.positions[v],
            joints: mesh.joints[v],
            weights: mesh.weights[v],
        })
        .collect();
    let uniform = buffer_with(
        gpu,
        "character mesh",
        bytemuck::bytes_of(&PackedMesh {
            base: base as u32,
            joints: joints as u32,
            _pad: [0; 2],
            color: mesh.color,
        }),
        wgpu::BufferUsages::UNIFORM,
    );
    let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("character mesh"),
        layout: mesh_layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: palette.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: uniform.as_entire_binding(),
            },
        ],
    });
    MeshDraw {
        vertices: buffer_with(
            gpu,
            "character vertices",
            bytemuck::cast_slice(&verts),
            wgpu::BufferUsages::VERTEX,
        ),
        indices: buffer_with(
            gpu,
            "character triangles",
            bytemuck::cast_slice(&mesh.triangles),
            wgpu::BufferUsages::INDEX,
        ),
        triangles: mesh.triangles.len() as u32,
        agents: agents as u32,
        bind,
        _uniform: uniform,
    }
}
