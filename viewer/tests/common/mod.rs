//! Helpers shared by the rendering tests.
#![allow(dead_code)]

use glam::Vec3;
use scenegraph::*;
use viewer::Renderer;

/// The frame size of the probes.
pub const SIZE: u32 = 64;

/// A universe with a camera 3 units back on +z looking at the origin, and a black background.
pub fn world() -> (VirtualUniverse, NodeId) {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let eye = u.new_transform_group(Transform3D::from_translation(Vec3::new(0.0, 0.0, 3.0)).unwrap());
    let vp = u.new_view_platform(ViewPlatform::default()).unwrap();
    u.add_child(eye, vp).unwrap();
    u.add_child(root, eye).unwrap();
    u.add_view(View { view_platform: Some(vp), ..View::default() }).unwrap();
    (u, root)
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
