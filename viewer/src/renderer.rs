//! A headless wgpu renderer of any scene graph of the core: every visible Shape3D instance with its world transform,
//! materials and vertex colours, ambient, directional and point lights, FLAT, GOURAUD and per-pixel PHONG shading,
//! FILL, LINE and POINT polygon modes, blended transparency drawn back to front after opaque shapes, back-face
//! culling, textures (MODULATE, REPLACE, DECAL, BLEND), the alpha test, fog, the background colour or image, Switch
//! masks (through the core's traversal), and point sprites: a point geometry whose appearance has a
//! [`PointSprite`](scenegraph::PointSprite) is drawn as one instanced call of a box, sphere or billboard per point,
//! in the point's own colour when the geometry has colours.
//!
//! A frame runs in three stages: the CPU *draw list* (`draw_list.rs`) built from the scene, *prepare* (the GPU
//! brought up to date from the list and the change feed: meshes, sprite points, one uniform buffer at dynamic
//! offsets, one instance buffer, texture groups — each written only where it changed) and *submit* (the prepared
//! frame recorded and submitted; a frame of an unchanged scene is this stage alone).

use std::collections::HashMap;
use std::sync::Arc;

use glam::{Mat4, Vec3};
use scenegraph::{CullFace, GeometryArray, GeometryId, NodeKind, SpriteShape, Texture2D, ViewId, VirtualUniverse};

use crate::draw_cache::{DiffBuffer, TextureGroups};
use crate::draw_list::{self, Draw, DrawList, PipelineKey};
use crate::error::ViewerError;
use crate::mesh::{self, GpuMesh, MeshPart, MeshSource, Topology, Vertex};
use crate::shadow::ShadowMap;
use crate::sprites::{self, COLOR_BYTES, POINT_BYTES, PointStreams, SCALE_BYTES};
use crate::textures::TextureCache;
use crate::uniforms::{Globals, InstanceData, MAX_LIGHTS, Object};

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// What the last frame cost, for tests and the FPS overlay.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderStats {
    /// Draw calls issued.
    pub draw_calls: usize,
    /// Triangles drawn.
    pub triangles: usize,
    /// Bytes of vertex, index and texture data uploaded to the GPU this frame.
    pub bytes_uploaded: usize,
    /// Shape instances left out because their bounds are outside the view frustum.
    pub culled: usize,
    /// Shadow passes drawn (0 where the shadow map still held what the frame casts into it).
    pub shadow_passes: usize,
}

/// What a frame is drawn for besides the scene: a frame of the same key over an unchanged scene is the last one.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FrameKey {
    view: Option<ViewId>,
    view_m: glam::DMat4,
    proj: Mat4,
    size: (u32, u32),
    msaa: bool,
    shadows: bool,
}

/// What one draw binds besides its mesh.
struct DrawResources {
    instances: wgpu::Buffer,
    /// The draw's part of `instances` (the frame's shared instance buffer), or all of it (a sprite's points).
    range: Option<std::ops::Range<u64>>,
    /// A coloured sprite's colour stream.
    colors: Option<wgpu::Buffer>,
    /// A scaled sprite's scale stream.
    scales: Option<wgpu::Buffer>,
    /// The draw's uniforms: their dynamic offset in the frame's object buffer.
    offset: u32,
    /// Its texture and sampler (a white texel without a texture).
    texture: wgpu::BindGroup,
}

/// A prepared frame: its draw list with every draw's GPU resources, ready to be recorded (and recorded again while
/// nothing changes).
struct GpuFrame {
    draws: Vec<Draw>,
    resources: Vec<DrawResources>,
    background: Vec3,
    /// The background image's draw: its pipeline, uniforms' offset and texture group.
    background_draw: Option<(PipelineKey, u32, wgpu::BindGroup)>,
    /// Whether its shadow pass must be drawn, and the signature of what it draws (see `shadow_signature`).
    shadow: bool,
    shadow_signature: Option<u64>,
}

/// When to use a feature that costs a software rasteriser dearly (MSAA, shadows): see [`Renderer::use_msaa`] and
/// [`Renderer::use_shadows`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Setting {
    /// On a GPU; off on a software rasteriser (Mesa's llvmpipe draws 4× samples about 3× slower).
    #[default]
    Auto,
    /// Always (4× MSAA wherever the adapter supports it).
    On,
    /// Never.
    Off,
}

impl Setting {
    fn on(self, software: bool) -> bool {
        match self {
            Setting::Auto => !software,
            Setting::On => true,
            Setting::Off => false,
        }
    }
}

impl DrawResources {
    /// The draw's instances.
    fn instance_slice(&self) -> wgpu::BufferSlice<'_> {
        match &self.range {
            Some(r) => self.instances.slice(r.clone()),
            None => self.instances.slice(..),
        }
    }
}

/// The renderer: a device, an offscreen target, and caches of pipelines and uploaded geometry.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    width: u32,
    height: u32,
    color: wgpu::Texture,
    depth: wgpu::Texture,
    /// The multisampled colour target the passes draw into and resolve to `color` (with MSAA on).
    msaa_color: Option<wgpu::Texture>,
    /// Samples per pixel of the passes (1, or 4 with MSAA on).
    samples: u32,
    /// The largest of 4 and 1 that both target formats support with this adapter.
    max_samples: u32,
    /// Whether the adapter is a software rasteriser (a CPU).
    software: bool,
    shader: wgpu::ShaderModule,
    layout: wgpu::PipelineLayout,
    globals: wgpu::Buffer,
    globals_layout: wgpu::BindGroupLayout,
    globals_group: wgpu::BindGroup,
    object_layout: wgpu::BindGroupLayout,
    texture_layout: wgpu::BindGroupLayout,
    /// The sun's shadow map (1 texel while shadows are off), its pass's layout and bind group (the uniforms only).
    shadow: ShadowMap,
    shadows: bool,
    /// The last frame's lights held a point or spot light (the pipelines are made for it or not).
    positional_lights: bool,
    shadow_layout: wgpu::PipelineLayout,
    shadow_group: wgpu::BindGroup,
    pipelines: HashMap<PipelineKey, wgpu::RenderPipeline>,
    meshes: HashMap<(MeshSource, Topology), GpuMesh>,
    /// The points of sprite geometries, one instance stream per geometry.
    points: PointStreams,
    textures: TextureCache,
    /// The universe the mesh cache belongs to (handles of two universes can be equal).
    universe: u64,
    /// The renderer's place in the universe's change feed (removals free GPU buffers).
    cursor: Option<scenegraph::graph::ChangeCursor>,
    /// The global uniforms' bytes last written.
    last_globals: Option<Vec<u8>>,
    /// What the shadow map holds: the signature of the last shadow pass's casters and light (see
    /// `shadow_signature`); None when it must be drawn. Only shadow passes write the map.
    last_shadow: Option<u64>,
    /// Statistics of the last frame.
    pub stats: RenderStats,
    /// The last prepared frame (replayed over an unchanged scene, and by the benchmark's bare frame).
    last_frame: Option<GpuFrame>,
    /// What the last frame was drawn for, and its statistics (a frame of the same key over an unchanged scene
    /// replays it).
    last_key: Option<FrameKey>,
    last_stats: RenderStats,
    /// Shape instances of the last frame (the next frame's list starts that large).
    last_shapes: usize,
    warned_no_view: bool,
    /// Describes the adapter in use.
    pub adapter_info: String,
    /// The largest buffer a mesh part may take (the device's `max_buffer_size`, at most 2³² − 4 bytes).
    max_buffer_bytes: usize,
    /// Every draw's instances of a frame, in one buffer kept between frames.
    arena: DiffBuffer,
    /// Every draw's uniforms of a frame, one `object_stride` apart, in one buffer bound at dynamic offsets.
    objects: DiffBuffer,
    object_stride: usize,
    /// The bind group of `objects` (made again when the buffer grows).
    objects_group: Option<wgpu::BindGroup>,
    /// Texture bind groups reused while their draws keep coming.
    groups: TextureGroups,
}

impl Renderer {
    /// A renderer drawing into an offscreen `width × height` target, on any adapter (a software one included).
    pub fn new_headless(width: u32, height: u32) -> Result<Self, ViewerError> {
        check_size(width, height)?;
        let instance = wgpu::Instance::new(instance_descriptor());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|e| ViewerError::NoAdapter(e.to_string()))?;
        Self::from_adapter(&adapter, width, height)
    }

    /// A renderer on a given adapter (the window's, which can present to its surface).
    pub fn from_adapter(adapter: &wgpu::Adapter, width: u32, height: u32) -> Result<Self, ViewerError> {
        check_size(width, height)?;
        let info = adapter.get_info();
        let adapter_info = format!("{} ({:?})", info.name, info.backend);
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("viewer"),
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .map_err(|e| ViewerError::Device(e.to_string()))?;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shape shader"),
            source: wgpu::ShaderSource::Wgsl(
                include_str!("shader.wgsl").replace("SCENE_LIGHTS", &MAX_LIGHTS.to_string()).into(),
            ),
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(ViewerError::Pipeline(e.to_string()));
        }
        let uniform_entry = |visibility| wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let stages = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
        let [shadow_texture, shadow_sampler] = ShadowMap::layout_entries(stages);
        let globals_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("globals"),
            entries: &[uniform_entry(stages), shadow_texture, shadow_sampler],
        });
        let shadow_uniforms = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadow pass"),
            entries: &[uniform_entry(wgpu::ShaderStages::VERTEX)],
        });
        let shadow_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("shadow pass"),
            bind_group_layouts: &[Some(&shadow_uniforms)],
            immediate_size: 0,
        });
        // Group 1: a draw's uniforms, at its dynamic offset in the frame's one object buffer.
        let object_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("object"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: stages,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: true,
                    min_binding_size: std::num::NonZeroU64::new(std::mem::size_of::<Object>() as u64),
                },
                count: None,
            }],
        });
        // Group 2: a draw's texture, sampler and normal map.
        let texture_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("texture"),
            entries: &[
                texture_entry(0),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
                texture_entry(2),
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("shapes"),
            bind_group_layouts: &[Some(&globals_layout), Some(&object_layout), Some(&texture_layout)],
            immediate_size: 0,
        });
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let shadow = ShadowMap::new(&device, 1);
        let globals_group = globals_group(&device, &globals_layout, &globals, &shadow);
        let shadow_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow pass"),
            layout: &shadow_uniforms,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: globals.as_entire_binding() }],
        });
        let (color, depth, msaa_color) = targets(&device, width, height, 1);
        let max_samples = supported_samples(adapter);
        let textures = TextureCache::new(&device, &queue);
        let alignment = device.limits().min_uniform_buffer_offset_alignment.max(1) as usize;
        let object_stride = std::mem::size_of::<Object>().div_ceil(alignment) * alignment;
        let max_buffer_bytes =
            usize::try_from(device.limits().max_buffer_size.min(u32::MAX as u64 - 3)).unwrap_or(usize::MAX);
        Ok(Self {
            device,
            queue,
            width,
            height,
            color,
            depth,
            msaa_color,
            samples: 1,
            max_samples,
            software: info.device_type == wgpu::DeviceType::Cpu,
            shader,
            layout,
            globals,
            globals_layout,
            globals_group,
            object_layout,
            texture_layout,
            shadow,
            shadows: false,
            positional_lights: false,
            shadow_layout,
            shadow_group,
            pipelines: HashMap::new(),
            meshes: HashMap::new(),
            points: PointStreams::default(),
            textures,
            universe: 0,
            cursor: None,
            last_globals: None,
            last_shadow: None,
            max_buffer_bytes,
            arena: DiffBuffer::new("instances", wgpu::BufferUsages::VERTEX),
            objects: DiffBuffer::new("objects", wgpu::BufferUsages::UNIFORM),
            object_stride,
            objects_group: None,
            groups: TextureGroups::default(),
            stats: RenderStats::default(),
            last_frame: None,
            last_key: None,
            last_stats: RenderStats::default(),
            last_shapes: 0,
            warned_no_view: false,
            adapter_info,
        })
    }

    /// The device (shared with the window's surface and overlay).
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// The queue.
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// The frame size.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The offscreen colour target (RGBA8, linear), which a window presents.
    pub fn color_texture(&self) -> &wgpu::Texture {
        &self.color
    }

    /// Changes the frame size.
    pub fn resize(&mut self, width: u32, height: u32) -> Result<(), ViewerError> {
        check_size(width, height)?;
        if (width, height) != (self.width, self.height) {
            (self.color, self.depth, self.msaa_color) = targets(&self.device, width, height, self.samples);
            (self.width, self.height) = (width, height);
        }
        Ok(())
    }

    /// Multisample anti-aliasing: 4 samples a pixel (`true`) where the adapter supports them for the colour and
    /// depth targets, else 1; returns the samples now in use. Off by default for the library (frames are then
    /// exact to compare); the viewer turns it on unless `--no-msaa`.
    pub fn set_msaa(&mut self, on: bool) -> u32 {
        let samples = if on { self.max_samples } else { 1 };
        if samples != self.samples {
            self.samples = samples;
            (self.color, self.depth, self.msaa_color) = targets(&self.device, self.width, self.height, samples);
            // Pipelines carry their sample count.
            self.pipelines.clear();
        }
        samples
    }

    /// Samples per pixel the frames are drawn with (1 without MSAA).
    pub fn samples(&self) -> u32 {
        self.samples
    }

    /// Shadows from the scene's brightest directional light (a 2048² shadow map of the opaque triangles in view,
    /// 3 × 3 percentage-closer filtered); off by default for the library, on in the viewer (`--shadows`).
    pub fn set_shadows(&mut self, on: bool) {
        if on != self.shadows {
            self.shadows = on;
            self.shadow = ShadowMap::new(&self.device, if on { SHADOW_MAP_SIZE } else { 1 });
            self.last_shadow = None;
            // Pipelines carry whether they sample the map.
            self.pipelines.clear();
            self.globals_group = globals_group(&self.device, &self.globals_layout, &self.globals, &self.shadow);
        }
    }

    /// Whether shadows are on.
    pub fn shadows(&self) -> bool {
        self.shadows
    }

    /// Applies a [`Setting`] to MSAA; returns the samples now in use.
    pub fn use_msaa(&mut self, msaa: Setting) -> u32 {
        self.set_msaa(msaa.on(self.software))
    }

    /// Applies a [`Setting`] to shadows; returns whether they are on.
    pub fn use_shadows(&mut self, shadows: Setting) -> bool {
        self.set_shadows(shadows.on(self.software));
        self.shadows
    }

    /// Whether the adapter is a software rasteriser (Mesa's llvmpipe on a machine without a GPU).
    pub fn is_software(&self) -> bool {
        self.software
    }

    fn pipeline(&mut self, key: PipelineKey) -> Result<&wgpu::RenderPipeline, ViewerError> {
        if !self.pipelines.contains_key(&key) {
            let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
            let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 10 => Float32x2];
            let instance_attributes = wgpu::vertex_attr_array![
                3 => Float32x4, 4 => Float32x4, 5 => Float32x4, 6 => Float32x4, 7 => Float32x4, 8 => Float32x4, 9 => Float32x4
            ];
            let point_attributes = wgpu::vertex_attr_array![11 => Float32x3];
            let color_attributes = wgpu::vertex_attr_array![12 => Unorm8x4];
            let scale_attributes = wgpu::vertex_attr_array![13 => Float32];
            let scale_buffer = wgpu::VertexBufferLayout {
                array_stride: SCALE_BYTES as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &scale_attributes,
            };
            let per_vertex = wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<Vertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &attributes,
            };
            let vertex_buffers = [
                Some(per_vertex.clone()),
                Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<InstanceData>() as u64,
                    step_mode: wgpu::VertexStepMode::Instance,
                    attributes: &instance_attributes,
                }),
            ];
            // Template, points, then the colours and the scales where the sprite has them, in that order.
            let mut sprite_buffers = vec![
                Some(per_vertex),
                Some(wgpu::VertexBufferLayout {
                    array_stride: POINT_BYTES as u64,
                    step_mode: wgpu::VertexStepMode::Instance,
                    attributes: &point_attributes,
                }),
            ];
            if key.sprite_colors {
                sprite_buffers.push(Some(wgpu::VertexBufferLayout {
                    array_stride: COLOR_BYTES as u64,
                    step_mode: wgpu::VertexStepMode::Instance,
                    attributes: &color_attributes,
                }));
            }
            if key.sprite_scaled {
                sprite_buffers.push(Some(scale_buffer));
            }
            let constants = key.constants(self.shadows, self.positional_lights);
            let compilation = wgpu::PipelineCompilationOptions { constants: &constants, ..Default::default() };
            let p = self.device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("shape"),
                layout: Some(&self.layout),
                vertex: wgpu::VertexState {
                    module: &self.shader,
                    entry_point: Some(match (key.background, key.sprite, key.sprite_colors, key.sprite_scaled) {
                        (true, ..) => "vs_background",
                        (false, true, true, true) => "vs_sprite_colored_scaled",
                        (false, true, true, false) => "vs_sprite_colored",
                        (false, true, false, true) => "vs_sprite_scaled",
                        (false, true, false, false) => "vs_sprite",
                        (false, false, ..) => "vs_main",
                    }),
                    compilation_options: compilation.clone(),
                    buffers: match (key.background, key.sprite) {
                        (true, _) => &[],
                        (false, true) => &sprite_buffers,
                        (false, false) => &vertex_buffers,
                    },
                },
                primitive: wgpu::PrimitiveState {
                    topology: match key.topology {
                        Topology::Triangles => wgpu::PrimitiveTopology::TriangleList,
                        Topology::Lines => wgpu::PrimitiveTopology::LineList,
                        Topology::Points => wgpu::PrimitiveTopology::PointList,
                    },
                    front_face: wgpu::FrontFace::Ccw,
                    cull_mode: match (key.topology, key.cull) {
                        (Topology::Triangles, CullFace::Back) => Some(wgpu::Face::Back),
                        (Topology::Triangles, CullFace::Front) => Some(wgpu::Face::Front),
                        _ => None,
                    },
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(key.depth_write),
                    depth_compare: Some(if key.depth_test {
                        wgpu::CompareFunction::LessEqual
                    } else {
                        wgpu::CompareFunction::Always
                    }),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState { count: self.samples, ..Default::default() },
                fragment: Some(wgpu::FragmentState {
                    module: &self.shader,
                    entry_point: Some(if key.background { "fs_background" } else { "fs_main" }),
                    compilation_options: compilation,
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOR_FORMAT,
                        blend: key.blend.then_some(wgpu::BlendState::ALPHA_BLENDING),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            });
            if let Some(e) = pollster::block_on(scope.pop()) {
                return Err(ViewerError::Pipeline(e.to_string()));
            }
            self.pipelines.insert(key, p);
        }
        Ok(&self.pipelines[&key])
    }

    /// How many meshes the GPU cache holds (for tests of its eviction).
    #[doc(hidden)]
    pub fn cached_mesh_count(&self) -> usize {
        self.meshes.len()
    }

    /// The bytes of the vertex and index buffers the GPU mesh cache holds (for tests of its eviction).
    #[doc(hidden)]
    pub fn cached_mesh_bytes(&self) -> u64 {
        self.meshes.values().flat_map(|m| &m.parts).map(|p| p.vertices.size() + p.indices.size()).sum()
    }

    /// The bytes of the textures the GPU cache holds (normal maps included).
    #[doc(hidden)]
    pub fn cached_texture_bytes(&self) -> u64 {
        self.textures.bytes() as u64
    }

    /// Lowers the largest buffer a mesh part may take (tests split small meshes as big ones are split).
    #[doc(hidden)]
    pub fn set_max_buffer_bytes(&mut self, bytes: usize) {
        self.max_buffer_bytes = bytes.clamp(1024, self.max_buffer_bytes.max(1024));
        self.meshes.clear();
        self.last_key = None;
        // The last prepared frame draws meshes just freed: it is not replayed.
        self.last_frame = None;
    }

    /// A GPU buffer holding `bytes`.
    fn buffer_with(&self, label: &str, usage: wgpu::BufferUsages, bytes: &[u8]) -> wgpu::Buffer {
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes.len() as u64,
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        self.queue.write_buffer(&buffer, 0, bytes);
        buffer
    }

    /// The bind group of a texture, its sampler and a normal map (a white texel for either missing), kept from
    /// earlier frames while draws keep using them; counts the textures' bytes when they are uploaded now.
    fn texture_group(
        &mut self,
        texture: Option<&Arc<Texture2D>>,
        normal_map: Option<&Arc<Texture2D>>,
    ) -> wgpu::BindGroup {
        let mut groups = std::mem::take(&mut self.groups);
        let group = groups.get(texture, normal_map, || {
            let mut view = |t: Option<&Arc<Texture2D>>| match t {
                Some(t) => {
                    let (view, bytes) = self.textures.view(&self.device, &self.queue, t);
                    self.stats.bytes_uploaded += bytes;
                    view
                }
                None => self.textures.white.clone(),
            };
            let (view, normals) = (view(texture), view(normal_map));
            // The normal map shares the texture's sampler (its own settings without a texture).
            let sampler = self.textures.sampler(&self.device, texture.or(normal_map).map(|t| &**t));
            self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("texture"),
                layout: &self.texture_layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&view) },
                    wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&sampler) },
                    wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(&normals) },
                ],
            })
        });
        self.groups = groups;
        group
    }

    /// How many texture bind groups are kept (for tests of their reuse).
    #[doc(hidden)]
    pub fn cached_group_count(&self) -> usize {
        self.groups.len()
    }

    /// Records one render pass into the offscreen target, cleared to `clear`, with the globals bound, and lets `draw`
    /// issue the draws.
    fn record_pass(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        clear: Vec3,
        draw: impl FnOnce(&mut wgpu::RenderPass<'_>),
    ) {
        let color_view = self.color.create_view(&Default::default());
        let depth_view = self.depth.create_view(&Default::default());
        // With MSAA the pass draws into the multisampled target and resolves into the colour target at its end
        // (every pass clears, so the samples need not be kept).
        let msaa_view = self.msaa_color.as_ref().map(|t| t.create_view(&Default::default()));
        let (view, resolve_target, store) = match &msaa_view {
            Some(m) => (m, Some(&color_view), wgpu::StoreOp::Discard),
            None => (&color_view, None, wgpu::StoreOp::Store),
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("shapes"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: clear.x as f64,
                        g: clear.y as f64,
                        b: clear.z as f64,
                        a: 1.0,
                    }),
                    store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth_view,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &self.globals_group, &[]);
        draw(&mut pass);
    }

    /// Drops the geometry cache when another universe is drawn, and frees the GPU buffers of geometries and
    /// Morphs the universe's change feed reports removed (every terrain change of the panel removes the old
    /// terrain's geometry).
    /// Returns whether anything changed since the last frame.
    fn use_universe(&mut self, u: &VirtualUniverse) -> bool {
        use scenegraph::graph::{Change, Changes};
        if self.universe != u.id() || self.cursor.is_none() {
            self.meshes.clear();
            self.points.clear();
            self.universe = u.id();
            self.cursor = Some(u.change_cursor());
            return true;
        }
        let cursor = self.cursor.as_mut().expect("set above");
        match u.changes(cursor) {
            Changes::Lost => {
                self.meshes.retain(|(source, _), _| match source {
                    MeshSource::Geometry(id) => u.geometry(*id).is_ok(),
                    MeshSource::Morph(node) => u.node_kind(*node).is_ok(),
                    MeshSource::Sprite(_) => true,
                });
                self.points.retain(|id| u.geometry(id).is_ok());
                true
            }
            Changes::Since(list) => {
                let removed: Vec<&Change> =
                    list.iter().filter(|c| matches!(c, Change::GeometryRemoved(_) | Change::NodeRemoved(_))).collect();
                if removed.is_empty() {
                    return !list.is_empty();
                }
                let geometries: std::collections::HashSet<GeometryId> =
                    removed.iter().filter_map(|c| c.geometry()).collect();
                let nodes: std::collections::HashSet<scenegraph::NodeId> = removed
                    .iter()
                    .filter_map(|c| match c {
                        Change::NodeRemoved(n) => Some(*n),
                        _ => None,
                    })
                    .collect();
                self.meshes.retain(|(source, _), _| match source {
                    MeshSource::Geometry(id) => !geometries.contains(id),
                    MeshSource::Morph(node) => !nodes.contains(node),
                    MeshSource::Sprite(_) => true,
                });
                self.points.retain(|id| !geometries.contains(&id));
                true
            }
        }
    }

    /// Uploads (or reuses) a geometry for a topology and returns its index count. Unchanged geometry uploads
    /// nothing; a vertex change under the same topology writes only the changed vertex range; a topology change
    /// (or a consumer older than the change log) uploads everything.
    fn mesh(&mut self, id: GeometryId, g: &GeometryArray, topology: Topology) -> Option<u32> {
        let key = (MeshSource::Geometry(id), topology);
        match self.meshes.get(&key) {
            Some(m) if m.version == g.version() && m.topology_version == g.topology_version() => {}
            Some(m)
                if m.is_whole() && m.topology_version == g.topology_version() && m.vertex_count == g.vertex_count() =>
            {
                let range = g.changes_since(m.version).unwrap_or(0..0);
                let verts = mesh::vertices(g, range.clone());
                let bytes: &[u8] = bytemuck::cast_slice(&verts);
                let offset = (range.start * std::mem::size_of::<Vertex>()) as u64;
                self.queue.write_buffer(&m.parts[0].vertices, offset, bytes);
                self.stats.bytes_uploaded += bytes.len();
                self.meshes.get_mut(&key).expect("present").version = g.version();
            }
            _ => self.upload(key, g, (g.version(), g.topology_version())),
        }
        self.meshes.get(&key).map(|m| m.index_count)
    }

    /// A Morph node's blended geometry for a topology, blended and uploaded again only when its weights or one
    /// of its geometries changed.
    fn morph_mesh(
        &mut self,
        u: &VirtualUniverse,
        node: scenegraph::NodeId,
        topology: Topology,
    ) -> Result<Option<u32>, ViewerError> {
        let NodeKind::Morph(m) = u.node_kind(node)? else { return Ok(None) };
        let mut version = std::hash::DefaultHasher::new();
        let mut topology_version = std::hash::DefaultHasher::new();
        for (g, w) in m.geometries.iter().zip(&m.weights) {
            let g = u.geometry(*g)?;
            std::hash::Hash::hash(&(g.version(), w.to_bits()), &mut version);
            std::hash::Hash::hash(&g.topology_version(), &mut topology_version);
        }
        let versions = (std::hash::Hasher::finish(&version), std::hash::Hasher::finish(&topology_version));
        let key = (MeshSource::Morph(node), topology);
        if self.meshes.get(&key).is_none_or(|m| (m.version, m.topology_version) != versions) {
            let blended = u.blended_geometry(node)?;
            self.upload(key, &blended, versions);
        }
        Ok(self.meshes.get(&key).map(|m| m.index_count))
    }

    /// The template mesh of a sprite shape (uploaded once); returns its index count.
    fn sprite_template(&mut self, shape: SpriteShape) -> u32 {
        let key = (MeshSource::Sprite(shape), Topology::Triangles);
        if !self.meshes.contains_key(&key) {
            let (verts, indices) = sprites::template(shape);
            let vbytes: &[u8] = bytemuck::cast_slice(&verts);
            let ibytes: &[u8] = bytemuck::cast_slice(&indices);
            let mesh = GpuMesh {
                version: 0,
                topology_version: 0,
                parts: vec![MeshPart {
                    vertices: self.buffer_with("sprite template", wgpu::BufferUsages::VERTEX, vbytes),
                    indices: self.buffer_with("sprite template indices", wgpu::BufferUsages::INDEX, ibytes),
                    index_count: indices.len() as u32,
                }],
                vertex_count: verts.len(),
                index_count: indices.len() as u32,
            };
            self.stats.bytes_uploaded += vbytes.len() + ibytes.len();
            self.meshes.insert(key, mesh);
        }
        self.meshes[&key].index_count
    }

    /// Uploads all of a geometry's vertices and indices for `key` (or forgets it when nothing is drawn).
    fn upload(&mut self, key: (MeshSource, Topology), g: &GeometryArray, versions: (u64, u64)) {
        let indices = mesh::indices(g, key.1);
        if indices.is_empty() || g.vertex_count() == 0 {
            self.meshes.remove(&key);
            return;
        }
        let vertex_bytes = g.vertex_count().saturating_mul(std::mem::size_of::<Vertex>());
        let max = self.max_buffer_bytes;
        let parts = if vertex_bytes <= max && indices.len().saturating_mul(4) <= max {
            let verts = mesh::vertices(g, 0..g.vertex_count());
            vec![self.part(bytemuck::cast_slice(&verts), &indices)]
        } else {
            // Beyond one buffer of the device: parts of whole primitives, each with its own vertices.
            mesh::split(&indices, mesh::group(key.1), g.vertex_count(), max)
                .into_iter()
                .map(|(used, idx)| self.part(bytemuck::cast_slice(&mesh::vertices_at(g, &used)), &idx))
                .collect()
        };
        self.meshes.insert(
            key,
            GpuMesh {
                version: versions.0,
                topology_version: versions.1,
                parts,
                vertex_count: g.vertex_count(),
                index_count: u32::try_from(indices.len()).unwrap_or(u32::MAX),
            },
        );
    }

    /// One mesh part's buffers.
    fn part(&mut self, vbytes: &[u8], indices: &[u32]) -> MeshPart {
        let ibytes: &[u8] = bytemuck::cast_slice(indices);
        self.stats.bytes_uploaded += vbytes.len() + ibytes.len();
        MeshPart {
            vertices: self.buffer_with("vertices", wgpu::BufferUsages::VERTEX, vbytes),
            indices: self.buffer_with("indices", wgpu::BufferUsages::INDEX, ibytes),
            index_count: indices.len() as u32,
        }
    }

    /// Renders a frame of the universe through `view` (the first view when `None`; a default view, with a
    /// warning, when the universe has none) and returns it.
    pub fn render(&mut self, u: &mut VirtualUniverse, view: Option<ViewId>) -> Result<image::RgbaImage, ViewerError> {
        self.draw(u, view)?;
        self.read_frame()
    }

    /// Renders a frame into the offscreen target without reading it back (a window presents it from there).
    pub fn draw(&mut self, u: &mut VirtualUniverse, view: Option<ViewId>) -> Result<(), ViewerError> {
        self.stats = RenderStats::default();
        let changed = self.use_universe(u);
        if changed {
            // Its meshes may have been freed: the last prepared frame is not replayed.
            self.last_frame = None;
        }
        u.update();
        let aspect = self.width as f32 / self.height as f32;
        let view = view.or_else(|| u.views().next().map(|(id, _)| id));
        let (view_m, proj) = match view {
            Some(v) => (u.view_matrix_f64(v)?, u.view(v)?.projection_matrix(aspect)),
            None => {
                if !self.warned_no_view {
                    eprintln!("viewer: warning: the scene has no view; rendering from a default view");
                    self.warned_no_view = true;
                }
                let v = scenegraph::View { back_clip_distance: 100.0, ..Default::default() };
                (
                    glam::dcamera::rh::view::look_at_mat4(
                        glam::DVec3::new(0.0, 0.0, 5.0),
                        glam::DVec3::ZERO,
                        glam::DVec3::Y,
                    ),
                    v.projection_matrix(aspect),
                )
            }
        };
        // Nothing changed in the scene (its change feed is empty), and the view, the target and the settings are
        // the last frame's: submit the last frame's draw list again (nothing is walked, batched or uploaded).
        let key = FrameKey {
            view,
            view_m,
            proj,
            size: (self.width, self.height),
            msaa: self.msaa_color.is_some(),
            shadows: self.shadows,
        };
        if self.last_key == Some(key)
            && let Some(frame) = self.last_frame.take()
        {
            self.stats = RenderStats { draw_calls: 0, bytes_uploaded: 0, shadow_passes: 0, ..self.last_stats };
            // The shadow map still holds this frame's: only this frame's submits wrote it since.
            self.submit(&frame, false);
            self.last_frame = Some(frame);
            return Ok(());
        }
        self.last_key = None;
        self.last_frame = None;
        // 1. The draw list, on the CPU from the scene alone.
        let input = draw_list::FrameInput {
            view_m,
            proj,
            shadows: self.shadows,
            shadow_params: [self.shadow.bias(), 1.0 / self.shadow.size as f32, 0.0, 0.0],
            shapes_hint: self.last_shapes,
        };
        let list = draw_list::build(u, &input)?;
        self.last_shapes = list.shapes;
        self.stats.culled = list.culled;
        // 2. Its GPU resources, synced where they changed.
        let frame = self.prepare(u, list)?;
        // 3. Recorded and submitted.
        self.submit(&frame, frame.shadow);
        self.last_frame = Some(frame);
        self.last_key = Some(key);
        self.last_stats = self.stats;
        Ok(())
    }

    /// The prepare stage: brings the GPU up to date for a draw list — meshes uploaded (or their changed vertex
    /// range written) and draws of nothing left out, sprite points written by changed range, pipelines made, the
    /// globals written when they changed, every draw's uniforms in one buffer at dynamic offsets and every draw's
    /// instances in another (both written only in the blocks that changed), texture bind groups reused.
    fn prepare(&mut self, u: &VirtualUniverse, list: DrawList) -> Result<GpuFrame, ViewerError> {
        let DrawList { draws: listed, globals, background, background_image, shadow, shadow_key, .. } = list;
        // Pipelines leave out the point and spot lights' work while the scene has none.
        let lights = &globals.lights[..(globals.counts[0] as usize).min(globals.lights.len())];
        let positional = lights.iter().any(|l| l.position[3] != 0.0);
        if positional != self.positional_lights {
            self.positional_lights = positional;
            self.pipelines.clear();
        }
        let mut draws = Vec::with_capacity(listed.len());
        for mut d in listed {
            let count = match (d.mesh.0, d.sprite) {
                (MeshSource::Sprite(shape), Some((id, points))) => {
                    let streams = sprites::Streams { colors: d.key.sprite_colors, scale_attr: d.scale_attr };
                    let written = self.points.update(&self.device, &self.queue, id, u.geometry(id)?, streams);
                    self.stats.bytes_uploaded += written;
                    let count = self.sprite_template(shape);
                    self.stats.triangles += count as usize / 3 * points as usize;
                    Some(count)
                }
                (MeshSource::Geometry(id), _) => {
                    let count = self.mesh(id, u.geometry(id)?, d.mesh.1);
                    if d.mesh.1 == Topology::Triangles {
                        self.stats.triangles += count.unwrap_or(0) as usize / 3 * d.instances.len();
                    }
                    count
                }
                (MeshSource::Morph(node), _) => {
                    let count = self.morph_mesh(u, node, d.mesh.1)?;
                    if d.mesh.1 == Topology::Triangles {
                        self.stats.triangles += count.unwrap_or(0) as usize / 3 * d.instances.len();
                    }
                    count
                }
                (MeshSource::Sprite(_), None) => None,
            };
            let Some(count) = count else { continue };
            d.count = count;
            self.pipeline(d.key)?;
            draws.push(d);
        }
        if shadow {
            self.shadow.pipeline(
                &self.device,
                &self.shader,
                &self.shadow_layout,
                std::mem::size_of::<Vertex>() as u64,
                std::mem::size_of::<InstanceData>() as u64,
            );
        }
        // Written only when it changed (a still camera over a still scene uploads nothing).
        let globals_bytes = bytemuck::bytes_of(&globals);
        // The shadow pass only when what it draws changed: the map keeps the last pass's depths.
        let (shadow, shadow_signature) = match shadow {
            true => {
                let signature = self.shadow_signature(&draws, shadow_key);
                (signature.is_none() || signature != self.last_shadow, signature)
            }
            false => (false, None),
        };
        if self.last_globals.as_deref() != Some(globals_bytes) {
            self.queue.write_buffer(&self.globals, 0, globals_bytes);
            self.stats.bytes_uploaded += globals_bytes.len();
            self.last_globals = Some(globals_bytes.to_vec());
        }
        // A background image covers the viewport (stretched to it) before any shape: one more draw's uniforms.
        let background_key = PipelineKey {
            topology: Topology::Triangles,
            cull: CullFace::None,
            blend: false,
            depth_test: false,
            depth_write: false,
            background: true,
            sprite: false,
            sprite_colors: false,
            sprite_scaled: false,
            billboard: false,
            fragment: Default::default(),
        };
        if background_image.is_some() {
            self.pipeline(background_key)?;
        }
        // Every draw's uniforms at its dynamic offset in one buffer, the background's last.
        let stride = self.object_stride;
        let plain = Object::plain([1.0; 4]);
        let objects: Vec<&Object> =
            draws.iter().map(|d| &d.object).chain(background_image.as_ref().map(|_| &plain)).collect();
        let mut bytes = vec![0u8; objects.len().max(1) * stride];
        for (k, o) in objects.iter().enumerate() {
            bytes[k * stride..k * stride + std::mem::size_of::<Object>()].copy_from_slice(bytemuck::bytes_of(*o));
        }
        let (buffer, written, remade) = self.objects.upload(&self.device, &self.queue, &bytes);
        self.stats.bytes_uploaded += written;
        if remade || self.objects_group.is_none() {
            self.objects_group = Some(self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("objects"),
                layout: &self.object_layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &buffer,
                        offset: 0,
                        size: std::num::NonZeroU64::new(std::mem::size_of::<Object>() as u64),
                    }),
                }],
            }));
        }
        // Every draw's instances back to back, in one buffer.
        let mut bytes: Vec<u8> = Vec::with_capacity(
            draws.iter().map(|d| d.instances.len()).sum::<usize>() * std::mem::size_of::<InstanceData>(),
        );
        let ranges: Vec<std::ops::Range<u64>> = draws
            .iter()
            .map(|d| {
                let start = bytes.len() as u64;
                bytes.extend_from_slice(bytemuck::cast_slice(&d.instances));
                start..bytes.len() as u64
            })
            .collect();
        let (arena, written, _) = self.arena.upload(&self.device, &self.queue, &bytes);
        self.stats.bytes_uploaded += written;
        self.textures.prune();
        let mut resources = Vec::with_capacity(draws.len());
        for (k, (d, range)) in draws.iter().zip(ranges).enumerate() {
            let (instances, range, colors, scales) = match d.sprite.and_then(|(g, _)| self.points.buffers(g)) {
                Some((points, colors, scales)) => (points, None, colors, scales),
                None => (arena.clone(), Some(range), None, None),
            };
            let texture = self.texture_group(d.texture.as_ref(), d.normal_map.as_ref());
            let offset = (k * stride) as u32;
            resources.push(DrawResources { instances, range, colors, scales, offset, texture });
        }
        let background_draw = background_image
            .as_ref()
            .map(|image| (background_key, (draws.len() * stride) as u32, self.texture_group(Some(image), None)));
        self.groups.end_frame();
        Ok(GpuFrame { draws, resources, background, background_draw, shadow, shadow_signature })
    }

    /// The submit stage: records a prepared frame — the shadow pass when asked (a frame submitted again finds the
    /// map it drew), the background, the draws — and submits it.
    fn submit(&mut self, frame: &GpuFrame, shadow_pass: bool) {
        let mut encoder = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        let mut calls = 0;
        if shadow_pass {
            calls += self.record_shadow_pass(&mut encoder, &frame.draws, &frame.resources);
            self.stats.shadow_passes += 1;
            // Set where the pass is recorded: a frame whose preparation failed drew nothing into the map.
            self.last_shadow = frame.shadow_signature;
        }
        let objects = self.objects_group.as_ref().expect("made by prepare");
        self.record_pass(&mut encoder, frame.background, |pass| {
            if let Some((key, offset, group)) = &frame.background_draw {
                pass.set_pipeline(&self.pipelines[key]);
                pass.set_bind_group(1, objects, &[*offset]);
                pass.set_bind_group(2, group, &[]);
                pass.draw(0..3, 0..1);
                calls += 1;
            }
            calls += self.issue(pass, objects, &frame.draws, &frame.resources);
        });
        self.stats.draw_calls += calls;
        self.queue.submit([encoder.finish()]);
    }

    /// Draws the opaque triangles of the draw list depth-only from the sun into the shadow map; returns the draw
    /// calls.
    fn record_shadow_pass(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        draws: &[Draw],
        resources: &[DrawResources],
    ) -> usize {
        let Some(pipeline) = self.shadow.pipeline.as_ref() else { return 0 };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("shadow map"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.shadow.view,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &self.shadow_group, &[]);
        let mut calls = 0;
        for (d, r) in draws.iter().zip(resources) {
            if !casts_shadow(d) {
                continue;
            }
            let mesh = &self.meshes[&d.mesh];
            pass.set_vertex_buffer(1, r.instance_slice());
            for part in &mesh.parts {
                pass.set_vertex_buffer(0, part.vertices.slice(..));
                pass.set_index_buffer(part.indices.slice(..), wgpu::IndexFormat::Uint32);
                let count = if mesh.is_whole() { d.count } else { part.index_count };
                pass.draw_indexed(0..count, 0, 0..d.instances.len() as u32);
            }
            calls += 1;
        }
        calls
    }

    /// What a shadow pass over `draws` would draw, hashed, the same for any eye: the universe, the light's box and
    /// direction (`shadow_key`, from the draw list) and every casting draw's mesh, versions, index count and its
    /// instances' world transforms.
    fn shadow_signature(&self, draws: &[Draw], shadow_key: u64) -> Option<u64> {
        use std::hash::{Hash, Hasher};
        let mut hasher = std::hash::DefaultHasher::new();
        (self.universe, shadow_key).hash(&mut hasher);
        for d in draws.iter().filter(|d| casts_shadow(d)) {
            let mesh = self.meshes.get(&d.mesh)?;
            (d.mesh, mesh.version, mesh.topology_version, d.count, d.instances.len(), d.world_key).hash(&mut hasher);
        }
        Some(hasher.finish())
    }

    /// Records a draw list into a pass; returns the number of draw calls.
    fn issue(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        objects: &wgpu::BindGroup,
        draws: &[Draw],
        resources: &[DrawResources],
    ) -> usize {
        for (d, r) in draws.iter().zip(resources) {
            let mesh = &self.meshes[&d.mesh];
            pass.set_pipeline(&self.pipelines[&d.key]);
            pass.set_bind_group(1, objects, &[r.offset]);
            pass.set_bind_group(2, &r.texture, &[]);
            pass.set_vertex_buffer(1, r.instance_slice());
            if let (true, Some(colors)) = (d.key.sprite_colors, &r.colors) {
                pass.set_vertex_buffer(2, colors.slice(..));
            }
            if let (true, Some(scales)) = (d.key.sprite_scaled, &r.scales) {
                pass.set_vertex_buffer(2 + d.key.sprite_colors as u32, scales.slice(..));
            }
            let instances = d.sprite.map_or(d.instances.len() as u32, |(_, n)| n);
            for part in &mesh.parts {
                pass.set_vertex_buffer(0, part.vertices.slice(..));
                pass.set_index_buffer(part.indices.slice(..), wgpu::IndexFormat::Uint32);
                let count = if mesh.is_whole() { d.count } else { part.index_count };
                pass.draw_indexed(0..count, 0, 0..instances);
            }
        }
        draws.len()
    }

    /// A bare frame, for the benchmark: the submit stage alone — the last frame's prepared draws recorded and
    /// submitted again with the same buffers, pipelines and bind groups, without the draw list or the prepare
    /// stage — what wgpu alone costs for the same picture, so that `render / bare_frame` is the renderer's own
    /// overhead. Leaves the statistics as they were.
    #[doc(hidden)]
    pub fn bare_frame(&mut self) -> Result<image::RgbaImage, ViewerError> {
        if let Some(frame) = self.last_frame.take() {
            let stats = self.stats;
            self.submit(&frame, false);
            self.stats = stats;
            self.last_frame = Some(frame);
        }
        self.read_frame()
    }

    /// Reads the last frame back from the offscreen target.
    pub fn read_frame(&mut self) -> Result<image::RgbaImage, ViewerError> {
        let mut encoder =
            self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback") });
        let (w, h) = (self.width, self.height);
        let row = (w * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: (row * h) as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.color,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(row), rows_per_image: Some(h) },
            },
            wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
        );
        self.queue.submit([encoder.finish()]);
        let slice = buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::Wait { submission_index: None, timeout: None })
            .map_err(|e| ViewerError::Readback(e.to_string()))?;
        rx.recv()
            .map_err(|e| ViewerError::Readback(e.to_string()))?
            .map_err(|e| ViewerError::Readback(e.to_string()))?;
        let data = slice.get_mapped_range().map_err(|e| ViewerError::Readback(format!("{e:?}")))?;
        let mut pixels = Vec::with_capacity((w * h * 4) as usize);
        for y in 0..h as usize {
            pixels.extend_from_slice(&data[y * row as usize..y * row as usize + (w * 4) as usize]);
        }
        drop(data);
        buffer.unmap();
        image::RgbaImage::from_raw(w, h, pixels).ok_or_else(|| ViewerError::Readback("short frame".into()))
    }
}

/// Vulkan, Metal or DX12 (Mesa's llvmpipe serves Vulkan on machines without a GPU).
pub(crate) fn instance_descriptor() -> wgpu::InstanceDescriptor {
    wgpu::InstanceDescriptor {
        backends: wgpu::Backends::PRIMARY,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    }
}

fn check_size(width: u32, height: u32) -> Result<(), ViewerError> {
    if width == 0 || height == 0 || width > 8192 || height > 8192 {
        return Err(ViewerError::Size(width, height));
    }
    Ok(())
}

/// A filterable 2-D texture for the fragment stage at `binding` (a draw's texture and its normal map).
fn texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: true },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

/// Whether a draw casts a shadow: opaque triangles drawn in the scene (not sprites, not the background).
fn casts_shadow(d: &Draw) -> bool {
    d.key.topology == Topology::Triangles
        && !d.key.blend
        && !d.key.sprite
        && !d.key.background
        && !d.instances.is_empty()
}

/// Texels a side of the shadow map.
const SHADOW_MAP_SIZE: u32 = 2048;

/// The globals group: the uniforms, the shadow map and its comparison sampler.
fn globals_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    globals: &wgpu::Buffer,
    shadow: &ShadowMap,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("globals"),
        layout,
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: globals.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&shadow.view) },
            wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(&shadow.sampler) },
        ],
    })
}

/// 4 when the adapter can multisample both targets 4×, else 1.
fn supported_samples(adapter: &wgpu::Adapter) -> u32 {
    let ok = |f| adapter.get_texture_format_features(f).flags.sample_count_supported(4);
    if ok(COLOR_FORMAT) && ok(DEPTH_FORMAT) { 4 } else { 1 }
}

/// The offscreen colour target (also sampled when a window presents it), the depth target, and with `samples` > 1
/// the multisampled colour target that resolves into the first (the depth target then has `samples` too).
fn targets(
    device: &wgpu::Device,
    width: u32,
    height: u32,
    samples: u32,
) -> (wgpu::Texture, wgpu::Texture, Option<wgpu::Texture>) {
    let target = |format, usage, sample_count| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: None,
            size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
    };
    let usage =
        wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC | wgpu::TextureUsages::TEXTURE_BINDING;
    let attachment = wgpu::TextureUsages::RENDER_ATTACHMENT;
    let msaa = (samples > 1).then(|| target(COLOR_FORMAT, attachment, samples));
    (target(COLOR_FORMAT, usage, 1), target(DEPTH_FORMAT, attachment, samples), msaa)
}
