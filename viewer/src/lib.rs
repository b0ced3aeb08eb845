//! The wgpu renderer of any scene graph of the core, headless for now (issue 5): it draws what the core's traversal
//! yields, lit, with FLAT, GOURAUD and PHONG shading, FILL, LINE and POINT modes and blended transparency, and reads the
//! frame back. Not yet here: the window (winit) and egui panel, textures, fog, screen-door transparency, spot cones,
//! instanced drawing, recording, and the demo's water.

pub mod demo;
pub mod error;
pub mod renderer;

pub use error::ViewerError;
pub use renderer::{RenderStats, Renderer};
