//! Picking: Java3D's pick shapes and PickTool queries, accelerated by BVHs (obvhs) and made edge-robust by a
//! watertight ray–triangle test with one tie rule: a ray through a shared edge or vertex is reported exactly once.

mod bvh;
mod collision;
mod intersect;
mod shape;
mod tool;

pub use collision::{CollisionDetector, CollisionMode};
pub use shape::PickShape;
pub use tool::{IntersectionInfo, PickFlags, PickInfo, PickMode, PickRoot, PickTool};
