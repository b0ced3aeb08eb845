//! The wgpu renderer of any scene graph of the core, headless for now (issue 5): it draws what the core's traversal
//! yields, culled by the view frustum, lit by ambient, directional, point and spot lights within their influencing
//! bounds and scopes, with FLAT, GOURAUD and PHONG shading, FILL, LINE and POINT modes, blended and screen-door
//! transparency and linear or exponential fog, and reads the frame back. Not yet here: the window (winit) and egui
//! panel, textures, background images, instanced drawing, recording, and the demo's water.

pub mod app;
pub mod demo;
pub mod error;
mod mesh;
pub mod overlay;
pub mod panel;
mod present;
pub mod record;
pub mod renderer;
mod textures;

pub use error::ViewerError;
pub use renderer::{RenderStats, Renderer};
