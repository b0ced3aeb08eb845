//! Helpers shared by the rendering tests.
#![allow(dead_code)]

use glam::Vec3;
use scenegraph::*;
use viewer::Renderer;

/// The frame size of the probes.
pub const SIZE: u32 = 64;

/// A universe with a camera 3 units back on +z looking at the origin, and a black background.
pub fn world() -> (VirtualUniverse, NodeId) {
    let (u, root, _) = world_with_eye();
    (u, root)
}

/// [`world`], and the camera's TransformGroup (which may be moved).
pub fn world_with_eye() -> (VirtualUniverse, NodeId, NodeId) {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let eye = u.new_transform_group(Transform3D::from_translation(Vec3::new(0.0, 0.0, 3.0)).unwrap());
    u.set_capability(eye, Capability::AllowTransformWrite).unwrap();
    let vp = u.new_view_platform(ViewPlatform::default()).unwrap();
    u.add_child(eye, vp).unwrap();
    u.add_child(root, eye).unwrap();
    u.add_view(View { view_platform: Some(vp), ..View::default() }).unwrap();
    (u, root, eye)
}

pub fn unlit(u: &mut VirtualUniverse, color: Vec3) -> AppearanceId {
    u.add_appearance(Appearance::new().with_coloring(ColoringAttributes { color, shade_model: ShadeModel::Gouraud }))
}

pub fn render(u: &mut VirtualUniverse, root: NodeId) -> image::RgbaImage {
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut r = match Renderer::new_headless(SIZE, SIZE) {
        Ok(r) => r,
        Err(e) => panic!("{e}"),
    };
    r.render(u, None).unwrap()
}

pub fn centre(img: &image::RgbaImage) -> [u8; 4] {
    img.get_pixel(SIZE / 2, SIZE / 2).0
}

/// A UV sphere of radius 1 with `stacks` stacks, as a plain triangle array with normals.
pub fn sphere(u: &mut VirtualUniverse, stacks: usize) -> GeometryId {
    let (mut coords, mut normals) = (Vec::new(), Vec::new());
    let p = |i: usize, j: usize| {
        let (th, ph) =
            (std::f32::consts::PI * i as f32 / stacks as f32, std::f32::consts::TAU * j as f32 / (2 * stacks) as f32);
        Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin())
    };
    for i in 0..stacks {
        for j in 0..2 * stacks {
            let q = [p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1)];
            for k in [0, 1, 2, 0, 2, 3] {
                coords.extend_from_slice(&q[k].to_array());
                normals.extend_from_slice(&q[k].to_array());
            }
        }
    }
    // Quads were listed clockwise seen from outside in this parametrisation: flip the winding.
    let mut c2 = Vec::new();
    let mut n2 = Vec::new();
    for t in 0..coords.len() / 9 {
        for k in [0usize, 2, 1] {
            c2.extend_from_slice(&coords[9 * t + 3 * k..9 * t + 3 * k + 3]);
            n2.extend_from_slice(&normals[9 * t + 3 * k..9 * t + 3 * k + 3]);
        }
    }
    u.add_geometry(GeometryBuilder::new(Primitive::Triangles).coordinates(c2).normals(n2).build().unwrap())
}
