//! The wgpu viewer of the scene graph (issue 5).
//!
//! - [`Renderer`] draws any universe of the core, headless or for a window: the traversal's visible Shape3D and
//!   Morph instances culled by the view frustum, lights within their influencing bounds and scopes,
//!   FLAT/GOURAUD/PHONG shading, FILL/LINE/POINT, blended and screen-door transparency, textures (MODULATE,
//!   REPLACE, DECAL, BLEND), fog, background colour or image, automatic instancing, and by-reference geometry
//!   re-uploaded by changed range; point geometry with a [`scenegraph::PointSprite`] drawn as one instanced box,
//!   sphere or billboard per point.
//! - [`app`] is the winit window: orbit through the core's `OrbitBehavior`, the egui [`panel`], screenshots and
//!   recording ([`record`]); [`overlay`] paints egui over windowed or headless frames.
//! - [`hover`] reads the terrain under the cursor through the core's `PickCanvas` (a click sets the orbit's
//!   centre).
//! - [`prepare`] makes new terrains and rains on a worker thread, with progress and cancel, for the window.
//! - [`demo`] is the default scene: a fractal terrain, lit and Phong-shaded, with a place for the water module.

pub mod app;
pub mod demo;
mod draw_cache;
mod draw_list;
pub mod error;
pub mod hover;
mod mesh;
pub mod model;
pub mod overlay;
mod pacing;
pub mod panel;
pub mod prepare;
mod present;
pub mod record;
pub mod renderer;
mod shadow;
mod sprites;
mod textures;
mod uniforms;

pub use error::ViewerError;
pub use renderer::{RenderStats, Renderer};
