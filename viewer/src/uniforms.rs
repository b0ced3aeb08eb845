//! The GPU layout of the renderer's uniforms and instance data: plain `#[repr(C)]` structs mirroring the structs
//! of `shader.wgsl` (any change here is a change there).

use glam::Mat4;

/// Lights the scene may hold in its uniform (the mask of a draw is 32 bits); the shader's array takes this size.
pub(crate) const MAX_LIGHTS: usize = 32;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuLight {
    pub(crate) position: [f32; 4],
    pub(crate) color: [f32; 4],
    pub(crate) attenuation: [f32; 4],
    pub(crate) spot: [f32; 4],
    pub(crate) spot_extra: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct Globals {
    pub(crate) view_proj: [[f32; 4]; 4],
    pub(crate) eye: [f32; 4],
    /// The eye's right and up axes in world coordinates (billboards span them).
    pub(crate) cam_right: [f32; 4],
    pub(crate) cam_up: [f32; 4],
    pub(crate) ambient: [f32; 4],
    pub(crate) counts: [u32; 4],
    pub(crate) fog_color: [f32; 4],
    pub(crate) fog_params: [f32; 4],
    /// Eye-relative world to the shadow map's clip space (depth 0..1).
    pub(crate) shadow_matrix: [[f32; 4]; 4],
    /// x: depth bias, y: one texel of the map in its 0..1 coordinates.
    pub(crate) shadow_params: [f32; 4],
    pub(crate) lights: [GpuLight; MAX_LIGHTS],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct Object {
    pub(crate) ambient: [f32; 4],
    pub(crate) diffuse: [f32; 4],
    pub(crate) specular: [f32; 4],
    pub(crate) emissive: [f32; 4],
    pub(crate) flags: [u32; 4],
    pub(crate) extra: [u32; 4],
    pub(crate) blend_color: [f32; 4],
    pub(crate) tex_transform: [[f32; 4]; 4],
    /// A sprite draw's local-to-world matrix and normal matrix (columns); unused by other draws.
    pub(crate) model: [[f32; 4]; 4],
    pub(crate) normal: [[f32; 4]; 3],
    /// x: sprite size, y: shape (0 box, 1 sphere, 2 billboard), z: the world scale of a billboard's side.
    pub(crate) sprite: [f32; 4],
    /// x: the alpha-test value (fragments at or below it are discarded; 0 = off).
    pub(crate) alpha_test: [f32; 4],
}

impl Object {
    /// A material-less, texture-less object of one colour.
    pub(crate) fn plain(color: [f32; 4]) -> Self {
        Self {
            ambient: [0.0; 4],
            diffuse: color,
            specular: [0.0; 4],
            emissive: [0.0; 4],
            flags: [1, 0, 0, 0],
            extra: [0; 4],
            blend_color: [0.0; 4],
            tex_transform: Mat4::IDENTITY.to_cols_array_2d(),
            model: Mat4::IDENTITY.to_cols_array_2d(),
            normal: [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]],
            sprite: [0.0; 4],
            alpha_test: [0.0; 4],
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct InstanceData {
    pub(crate) model: [[f32; 4]; 4],
    pub(crate) normal: [[f32; 4]; 3],
}
