//! A directional shadow map: the brightest directional light's view of the opaque triangles, drawn depth-only into
//! a square depth texture before the frame, and sampled (3 × 3 percentage-closer filtering) where that light's
//! diffuse and specular terms are added. Java3D had no shadows; a three.js user turns them on per light — here
//! [`Renderer::set_shadows`](crate::Renderer::set_shadows) turns them on for the scene's sun.

use glam::{Mat4, Vec3};

/// The depth format of the map.
const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The shadow map: its depth texture, the comparison sampler and the depth-only pipeline.
pub(crate) struct ShadowMap {
    /// Texels a side (1 while shadows are off: a texture must be bound all the same).
    pub(crate) size: u32,
    pub(crate) view: wgpu::TextureView,
    pub(crate) sampler: wgpu::Sampler,
    pub(crate) pipeline: Option<wgpu::RenderPipeline>,
}

impl ShadowMap {
    /// A map of `size × size` texels.
    pub(crate) fn new(device: &wgpu::Device, size: u32) -> ShadowMap {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("shadow map"),
            size: wgpu::Extent3d { width: size, height: size, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("shadow"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        ShadowMap { size, view: texture.create_view(&Default::default()), sampler, pipeline: None }
    }

    /// The bind group layout entries of the map in the globals group (bindings 1 and 2).
    pub(crate) fn layout_entries(visibility: wgpu::ShaderStages) -> [wgpu::BindGroupLayoutEntry; 2] {
        [
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Depth,
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 2,
                visibility,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                count: None,
            },
        ]
    }

    /// The depth-only pipeline (`vs_shadow`), made once: no culling (a height field is one-sided), slope-scaled
    /// depth bias against acne.
    pub(crate) fn pipeline(
        &mut self,
        device: &wgpu::Device,
        shader: &wgpu::ShaderModule,
        layout: &wgpu::PipelineLayout,
        vertex_stride: u64,
        instance_stride: u64,
    ) -> &wgpu::RenderPipeline {
        self.pipeline.get_or_insert_with(|| {
            let position = wgpu::vertex_attr_array![0 => Float32x3];
            let instance = wgpu::vertex_attr_array![
                3 => Float32x4, 4 => Float32x4, 5 => Float32x4, 6 => Float32x4, 7 => Float32x4, 8 => Float32x4, 9 => Float32x4
            ];
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("shadow"),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module: shader,
                    entry_point: Some("vs_shadow"),
                    compilation_options: Default::default(),
                    buffers: &[
                        Some(wgpu::VertexBufferLayout {
                            array_stride: vertex_stride,
                            step_mode: wgpu::VertexStepMode::Vertex,
                            attributes: &position,
                        }),
                        Some(wgpu::VertexBufferLayout {
                            array_stride: instance_stride,
                            step_mode: wgpu::VertexStepMode::Instance,
                            attributes: &instance,
                        }),
                    ],
                },
                primitive: wgpu::PrimitiveState { topology: wgpu::PrimitiveTopology::TriangleList, ..Default::default() },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: wgpu::DepthBiasState { constant: 2, slope_scale: 2.0, clamp: 0.0 },
                }),
                multisample: Default::default(),
                fragment: None,
                multiview_mask: None,
                cache: None,
            })
        })
    }

    /// The depth bias the shader subtracts before comparing (1.5 texels of depth across the map's range).
    pub(crate) fn bias(&self) -> f32 {
        1.5 / self.size as f32
    }
}

/// The light's view-projection that holds the box `lower..upper` (eye-relative world coordinates): an
/// orthographic box along `direction` (the way the light travels) around the box's bounding sphere, depth 0..1.
pub(crate) fn light_matrix(direction: Vec3, lower: Vec3, upper: Vec3) -> Option<Mat4> {
    let d = direction.try_normalize()?;
    if !(lower.is_finite() && upper.is_finite()) || lower.cmpgt(upper).any() {
        return None;
    }
    let centre = (lower + upper) * 0.5;
    let radius = ((upper - lower).length() * 0.5).max(1e-3);
    let up = if d.y.abs() > 0.99 { Vec3::X } else { Vec3::Y };
    let view = glam::camera::rh::view::look_at_mat4(centre - d * 2.0 * radius, centre, up);
    // Depth 0..1 (wgpu's), as the view projection's.
    let proj = glam::camera::rh::proj::directx::orthographic(-radius, radius, -radius, radius, radius, 3.0 * radius);
    Some(proj * view).filter(|m| m.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_light_box_holds_the_scene_in_depth_and_across() {
        let (lower, upper) = (Vec3::new(-10.0, 0.0, -20.0), Vec3::new(30.0, 5.0, 20.0));
        for d in [Vec3::new(-0.5, -0.8, -0.3), Vec3::NEG_Y, Vec3::new(1.0, -0.1, 0.0)] {
            let m = light_matrix(d, lower, upper).unwrap();
            for x in [lower.x, upper.x] {
                for y in [lower.y, upper.y] {
                    for z in [lower.z, upper.z] {
                        let p = m.project_point3(Vec3::new(x, y, z));
                        assert!(p.x.abs() <= 1.0 && p.y.abs() <= 1.0, "{d}: corner across at {p}");
                        assert!((0.0..=1.0).contains(&p.z), "{d}: corner depth {p}");
                    }
                }
            }
            // Nearer the light is smaller depth.
            let c = (lower + upper) * 0.5;
            assert!(m.project_point3(c - d.normalize()).z < m.project_point3(c).z);
        }
        assert!(light_matrix(Vec3::ZERO, lower, upper).is_none());
        assert!(light_matrix(Vec3::NEG_Y, upper, lower).is_none(), "an empty box");
    }
}
