//! Transforms and bounding volumes.

pub mod bounds;
pub mod transform;
