//! The 3D viewport's wgpu renderer: a lit mesh and a ground grid drawn into the viewport's own colour +
//! depth textures in `prepare` (egui's pass has no depth attachment), then copied into egui's pass in
//! `paint` with a full-screen triangle.

use eframe::egui_wgpu::{self, CallbackResources, CallbackTrait, ScreenDescriptor, wgpu};
use glam::{Mat4, Vec3};
use std::sync::Arc;

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Most handles a skinned mesh may have on the GPU.
pub const MAX_HANDLES: usize = 64;

/// One rest-pose vertex as the shader reads it: skinned on the GPU by its top-4 handles.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub color: [f32; 3],
    pub handles: [u32; 4],
    pub weights: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Uniforms {
    clip_from_world: [[f32; 4]; 4],
    eye: [f32; 4],
    light: [f32; 4],
}

/// The rest mesh as GPU vertices: positions, normals (computed when the file has none), `colors`, and
/// each vertex's top-4 handles of `rig` (the GPU skins with those).
pub fn gpu_vertices(
    mesh: &tapmo::mesh::Mesh,
    rig: Option<&tapmo::motion::HandleRig>,
    colors: &[[f32; 3]],
) -> Vec<GpuVertex> {
    let normals = if mesh.normals.len() == mesh.vertex_count() {
        mesh.normals.clone()
    } else {
        let t = tapmo::mesh::Topology::build(mesh);
        t.welded_from_vertex
            .iter()
            .map(|&w| t.normals[w as usize])
            .collect()
    };
    (0..mesh.vertex_count())
        .map(|v| {
            let (mut handles, mut weights) = ([0u32; 4], [1.0f32, 0.0, 0.0, 0.0]);
            if let Some(rig) = rig {
                for (slot, (h, w)) in tapmo::export::top_weights(rig.row(v), 4)
                    .into_iter()
                    .enumerate()
                {
                    handles[slot] = h as u32;
                    weights[slot] = w;
                }
            }
            GpuVertex {
                position: mesh.positions[v].to_array(),
                normal: normals[v].to_array(),
                color: colors.get(v).copied().unwrap_or([0.7, 0.7, 0.7]),
                handles,
                weights,
            }
        })
        .collect()
}

/// What the viewport shows this frame. `version` changes whenever `vertices` or `indices` do, so the
/// buffers are written only then; the handle transforms of the frame are written every frame.
#[derive(Clone)]
pub struct Scene {
    pub version: u64,
    pub vertices: Arc<Vec<GpuVertex>>,
    pub indices: Arc<Vec<u32>>,
    /// `world_from_rest` of every handle this frame (identity when nothing plays).
    pub handle_matrices: Vec<Mat4>,
    pub clip_from_world: Mat4,
    pub eye: Vec3,
    pub grid: bool,
    pub wireframe: bool,
    /// A second copy of the mesh driven by these transforms (comparing two takes side by side).
    pub compare_matrices: Option<Vec<Mat4>>,
}

/// GPU state kept in egui's callback resources.
pub struct Renderer {
    mesh_pipeline: wgpu::RenderPipeline,
    wire_pipeline: Option<wgpu::RenderPipeline>,
    grid_pipeline: wgpu::RenderPipeline,
    blit_pipeline: wgpu::RenderPipeline,
    blit_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    uniforms: wgpu::Buffer,
    handle_buffer: wgpu::Buffer,
    uniform_group: wgpu::BindGroup,
    /// The same uniforms with the compared take's handle transforms.
    compare_buffer: wgpu::Buffer,
    compare_group: wgpu::BindGroup,
    grid: wgpu::Buffer,
    grid_count: u32,
    mesh: Option<(u64, wgpu::Buffer, wgpu::Buffer, u32)>,
    target: Option<Target>,
}

struct Target {
    size: [u32; 2],
    color: wgpu::TextureView,
    depth: wgpu::TextureView,
    blit_group: wgpu::BindGroup,
}

const SHADER: &str = include_str!("../../../../shaders/viewport.wgsl");
const BLIT_SHADER: &str = include_str!("../../../../shaders/blit.wgsl");

fn grid_lines() -> Vec<GpuVertex> {
    let mut v = Vec::new();
    let n = 10;
    for i in -n..=n {
        let x = i as f32 * 0.5;
        let c = if i == 0 {
            [0.45, 0.45, 0.5]
        } else {
            [0.28, 0.29, 0.32]
        };
        let e = n as f32 * 0.5;
        for (a, b) in [([x, 0.0, -e], [x, 0.0, e]), ([-e, 0.0, x], [e, 0.0, x])] {
            for position in [a, b] {
                v.push(GpuVertex {
                    position,
                    normal: [0.0, 1.0, 0.0],
                    color: c,
                    handles: [0; 4],
                    weights: [1.0, 0.0, 0.0, 0.0],
                });
            }
        }
    }
    v
}

impl Renderer {
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        target_format: wgpu::TextureFormat,
    ) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("viewport"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let uniform_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewport uniforms"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::VERTEX,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("viewport uniforms"),
            size: std::mem::size_of::<Uniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let handle_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("handle transforms"),
            size: (MAX_HANDLES * 64) as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let group = |handles: &wgpu::Buffer| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("viewport uniforms"),
                layout: &uniform_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: uniforms.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: handles.as_entire_binding(),
                    },
                ],
            })
        };
        let uniform_group = group(&handle_buffer);
        let compare_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("compared take's handle transforms"),
            size: (MAX_HANDLES * 64) as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let compare_group = group(&compare_buffer);
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("viewport"),
            bind_group_layouts: &[Some(&uniform_layout)],
            immediate_size: 0,
        });
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<GpuVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3, 3 => Uint32x4, 4 => Float32x4],
        };
        let pipeline = |label: &str,
                        fs: &str,
                        topology: wgpu::PrimitiveTopology,
                        polygon: wgpu::PolygonMode,
                        bias: i32| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(vertex_layout.clone())],
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    polygon_mode: polygon,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: wgpu::DepthBiasState {
                        constant: bias,
                        ..Default::default()
                    },
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(COLOR_FORMAT.into())],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let mesh_pipeline = pipeline(
            "mesh",
            "fs_lit",
            wgpu::PrimitiveTopology::TriangleList,
            wgpu::PolygonMode::Fill,
            0,
        );
        let grid_pipeline = pipeline(
            "grid",
            "fs_flat",
            wgpu::PrimitiveTopology::LineList,
            wgpu::PolygonMode::Fill,
            0,
        );
        // Wireframe needs POLYGON_MODE_LINE; without it the toggle does nothing.
        let wire_pipeline = device
            .features()
            .contains(wgpu::Features::POLYGON_MODE_LINE)
            .then(|| {
                pipeline(
                    "wire",
                    "fs_wire",
                    wgpu::PrimitiveTopology::TriangleList,
                    wgpu::PolygonMode::Line,
                    -2,
                )
            });
        let blit_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewport blit"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let blit_pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("viewport blit"),
            bind_group_layouts: &[Some(&blit_layout)],
            immediate_size: 0,
        });
        let blit_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("viewport blit"),
            source: wgpu::ShaderSource::Wgsl(BLIT_SHADER.into()),
        });
        let blit_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("viewport blit"),
            layout: Some(&blit_pipeline_layout),
            vertex: wgpu::VertexState {
                module: &blit_module,
                entry_point: Some("vs_blit"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &blit_module,
                entry_point: Some("fs_blit"),
                compilation_options: Default::default(),
                targets: &[Some(target_format.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("viewport blit"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let lines = grid_lines();
        let grid = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("grid"),
            size: (lines.len() * std::mem::size_of::<GpuVertex>()) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        queue.write_buffer(&grid, 0, bytemuck::cast_slice(&lines));
        let identity = vec![Mat4::IDENTITY.to_cols_array(); MAX_HANDLES];
        queue.write_buffer(&handle_buffer, 0, bytemuck::cast_slice(&identity));
        Self {
            mesh_pipeline,
            wire_pipeline,
            grid_pipeline,
            blit_pipeline,
            blit_layout,
            sampler,
            uniforms,
            handle_buffer,
            uniform_group,
            compare_buffer,
            compare_group,
            grid_count: lines.len() as u32,
            grid,
            mesh: None,
            target: None,
        }
    }

    fn ensure_target(&mut self, device: &wgpu::Device, size: [u32; 2]) {
        if self.target.as_ref().is_some_and(|t| t.size == size) {
            return;
        }
        let tex = |format, usage| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some("viewport target"),
                    size: wgpu::Extent3d {
                        width: size[0],
                        height: size[1],
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
                .create_view(&Default::default())
        };
        let color = tex(
            COLOR_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let depth = tex(DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let blit_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("viewport blit"),
            layout: &self.blit_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&color),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
            ],
        });
        self.target = Some(Target {
            size,
            color,
            depth,
            blit_group,
        });
    }

    fn upload(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, scene: &Scene) {
        let fresh = match &self.mesh {
            Some((v, ..)) => *v != scene.version,
            None => true,
        };
        if !fresh || scene.vertices.is_empty() {
            return;
        }
        let vb_size = (scene.vertices.len() * std::mem::size_of::<GpuVertex>()) as u64;
        let ib_size = (scene.indices.len() * 4) as u64;
        let reuse = self
            .mesh
            .as_ref()
            .is_some_and(|(_, vb, ib, _)| vb.size() == vb_size && ib.size() == ib_size);
        if !reuse {
            let buf = |label, size, usage| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size,
                    usage: usage | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                })
            };
            self.mesh = Some((
                scene.version,
                buf("mesh vertices", vb_size, wgpu::BufferUsages::VERTEX),
                buf("mesh indices", ib_size.max(4), wgpu::BufferUsages::INDEX),
                scene.indices.len() as u32,
            ));
        }
        if let Some((v, vb, ib, n)) = &mut self.mesh {
            queue.write_buffer(vb, 0, bytemuck::cast_slice(&scene.vertices));
            queue.write_buffer(ib, 0, bytemuck::cast_slice(&scene.indices));
            *v = scene.version;
            *n = scene.indices.len() as u32;
        }
    }
}

/// The paint callback of one viewport frame.
pub struct ViewportCallback {
    pub scene: Scene,
    pub size_px: [u32; 2],
}

impl CallbackTrait for ViewportCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(r) = resources.get_mut::<Renderer>() else {
            return Vec::new();
        };
        let size = [self.size_px[0].max(1), self.size_px[1].max(1)];
        r.ensure_target(device, size);
        r.upload(device, queue, &self.scene);
        let u = Uniforms {
            clip_from_world: self.scene.clip_from_world.to_cols_array_2d(),
            eye: self.scene.eye.extend(1.0).to_array(),
            light: Vec3::new(0.35, 0.8, 0.5).normalize().extend(0.0).to_array(),
        };
        queue.write_buffer(&r.uniforms, 0, bytemuck::bytes_of(&u));
        let mut m = vec![Mat4::IDENTITY.to_cols_array(); MAX_HANDLES];
        for (slot, h) in m.iter_mut().zip(&self.scene.handle_matrices) {
            *slot = h.to_cols_array();
        }
        queue.write_buffer(&r.handle_buffer, 0, bytemuck::cast_slice(&m));
        if let Some(c) = &self.scene.compare_matrices {
            let mut m = vec![Mat4::IDENTITY.to_cols_array(); MAX_HANDLES];
            for (slot, h) in m.iter_mut().zip(c) {
                *slot = h.to_cols_array();
            }
            queue.write_buffer(&r.compare_buffer, 0, bytemuck::cast_slice(&m));
        }
        let Some(t) = &r.target else {
            return Vec::new();
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("viewport"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &t.color,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: 0.16,
                        g: 0.165,
                        b: 0.19,
                        a: 1.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &t.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &r.uniform_group, &[]);
        if self.scene.grid {
            pass.set_pipeline(&r.grid_pipeline);
            pass.set_vertex_buffer(0, r.grid.slice(..));
            pass.draw(0..r.grid_count, 0..1);
        }
        if let Some((_, vb, ib, n)) = &r.mesh {
            pass.set_pipeline(&r.mesh_pipeline);
            pass.set_vertex_buffer(0, vb.slice(..));
            pass.set_index_buffer(ib.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..*n, 0, 0..1);
            if let (true, Some(w)) = (self.scene.wireframe, &r.wire_pipeline) {
                pass.set_pipeline(w);
                pass.draw_indexed(0..*n, 0, 0..1);
            }
            if self.scene.compare_matrices.is_some() {
                pass.set_pipeline(&r.mesh_pipeline);
                pass.set_bind_group(0, &r.compare_group, &[]);
                pass.draw_indexed(0..*n, 0, 0..1);
            }
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &CallbackResources,
    ) {
        let Some(r) = resources.get::<Renderer>() else {
            return;
        };
        let Some(t) = &r.target else { return };
        pass.set_pipeline(&r.blit_pipeline);
        pass.set_bind_group(0, &t.blit_group, &[]);
        pass.draw(0..3, 0..1);
    }
}

use eframe::egui;

/// Installs the renderer once (from the app's creation context).
pub fn install(render_state: &egui_wgpu::RenderState) {
    let r = Renderer::new(
        &render_state.device,
        &render_state.queue,
        render_state.target_format,
    );
    render_state.renderer.write().callback_resources.insert(r);
}
