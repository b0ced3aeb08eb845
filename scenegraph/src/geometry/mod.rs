//! Geometry arrays: vertex formats, separate or interleaved data, by-reference storage and the updater, and the one
//! triangle split every consumer uses.

pub mod array;
pub mod format;
pub mod vertex_data;
