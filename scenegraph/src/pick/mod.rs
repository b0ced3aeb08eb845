//! Picking: Java3D's pick shapes and PickTool queries, accelerated by BVHs (obvhs) and made edge-robust by a
//! watertight ray–triangle test with one tie rule: a ray through a shared edge or vertex is reported exactly once.

mod bvh;
mod cache;
mod canvas;
mod collision;
mod info;
mod intersect;
mod narrow;
mod shape;
mod tool;

pub use canvas::PickCanvas;
pub use collision::{CollisionDetector, CollisionMode};
pub use info::{IntersectionInfo, PickFlags, PickInfo, PickMode, PickRoot};
pub use shape::PickShape;
pub use tool::PickTool;

/// The watertight two-sided ray–triangle test picking uses (Woop, Benthin, Wald 2013, with exact edge-function signs):
/// the ray parameter `t` in `[0, t_max]` and the barycentric weights of `v[0]`, `v[1]`, `v[2]`. Other code that must
/// agree with picking (terrain's grid ray cast) calls this; degenerate triangles and zero directions never hit.
pub fn ray_triangle(
    origin: glam::Vec3,
    direction: glam::Vec3,
    v: [glam::Vec3; 3],
    t_max: f32,
) -> Option<(f32, [f32; 3])> {
    if direction == glam::Vec3::ZERO || !direction.is_finite() || !origin.is_finite() {
        return None;
    }
    intersect::WatertightRay::new(origin, direction).intersect(v[0], v[1], v[2], 0.0, t_max).map(|h| (h.t, h.weights))
}
