//! Transforms and bounding volumes.

pub mod bounds;
mod svd;
pub mod transform;
pub mod transform_type;
