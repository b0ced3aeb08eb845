//! A retained scene graph in Java3D's model, without the GPU.
//!
//! A [`VirtualUniverse`] owns every node, geometry and appearance, addressed by generational handles. Nodes are
//! Java3D's: [`Group`](NodeKind::Group), [`BranchGroup`](NodeKind::BranchGroup), `TransformGroup`, `Switch`,
//! `OrderedGroup`, `SharedGroup` and `Link`, `Shape3D`, `Morph`, lights, `Background`, `Fog` and `ViewPlatform`.
//! BranchGroups attached to a [`Locale`] are live; live and compiled nodes refuse changes whose [`Capability`] is
//! not set, as Java3D does. World transforms and bounds are cached and recomputed only where something changed.
//! [`VirtualUniverse::for_each_instance`] is the one walk renderers and picking use: every visible leaf, once per
//! path through Links, with its local-to-world transform. With the default `gltf` feature, [`gltf`] reads glTF 2.0
//! assets into BranchGroups and writes subgraphs back.
//!
//! # HelloUniverse
//!
//! A coloured cube under a rotated TransformGroup, as in Java3D's first example:
//!
//! ```
//! use scenegraph::*;
//! use glam::{Mat4, Vec3};
//!
//! let mut universe = VirtualUniverse::new();
//! let scene = universe.new_branch_group();
//! let spin = universe.new_transform_group(Transform3D::rot_y(std::f32::consts::FRAC_PI_4));
//! universe.set_capability(spin, Capability::AllowTransformWrite)?;
//! let cube = universe.add_geometry(color_cube(0.4));
//! let shape = universe.new_shape(&[cube], None)?;
//! universe.add_child(spin, shape)?;
//! universe.add_child(scene, spin)?;
//! universe.compile(scene)?;
//! universe.add_branch_graph(universe.default_locale(), scene)?;
//!
//! // The viewer side: a ViewPlatform 3 units back, and a View looking through it.
//! let view_root = universe.new_branch_group();
//! let eye = universe.new_transform_group(Transform3D::from_translation(Vec3::new(0.0, 0.0, 3.0))?);
//! let platform = universe.new_view_platform(ViewPlatform::default())?;
//! universe.add_child(eye, platform)?;
//! universe.add_child(view_root, eye)?;
//! universe.add_branch_graph(universe.default_locale(), view_root)?;
//! let view = universe.add_view(View { view_platform: Some(platform), ..View::default() })?;
//!
//! let shapes: Vec<Instance> = universe.instances().into_iter().filter(|i| i.leaf == LeafKind::Shape).collect();
//! assert_eq!(shapes.len(), 1);
//! assert_eq!(shapes[0].local_to_vworld, Mat4::from_rotation_y(std::f32::consts::FRAC_PI_4));
//! assert_eq!(universe.view_matrix(view)?.transform_point3(Vec3::ZERO), Vec3::new(0.0, 0.0, -3.0));
//! # Ok::<(), SceneGraphError>(())
//! ```

pub mod appearance;
pub mod behavior;
mod capability;
pub mod compile;
pub mod error;
pub mod geometry;
#[cfg(feature = "gltf")]
pub mod gltf;
pub mod graph;
mod handles;
pub mod interpolate;
pub mod math;
pub mod node;
#[cfg(feature = "obj")]
pub mod obj;
pub mod pick;
pub mod shapes;
pub mod traverse;

pub use appearance::{
    Appearance, ColorTarget, ColoringAttributes, CullFace, Material, PointAttributes, PointSprite, PolygonAttributes,
    PolygonMode, RenderingAttributes, ShadeModel, SpriteShape, Texture2D, TextureAttributes, TextureMode,
    TransparencyAttributes, TransparencyMode,
};
pub use behavior::{Behavior, BehaviorContext};
pub use compile::CompileStats;
pub use error::{Result, SceneGraphError};
pub use geometry::array::{GeometryArray, GeometryBuilder, GeometryUpdater, Primitive, PrimitiveClass};
pub use geometry::format::{ColorFormat, MAX_VERTEX_ATTRS, VertexAttrs, VertexFormat};
pub use geometry::vertex_data::{SeparateArrays, VertexData};
pub use graph::{
    AppearanceId, Capabilities, Capability, GeometryId, Locale, LocaleId, NodeId, ViewId, VirtualUniverse,
};
pub use math::bounds::{BoundingBox, BoundingPolytope, BoundingSphere, Bounds};
pub use math::transform::Transform3D;
pub use node::{
    Background, Fog, FogKind, Light, LightKind, Morph, NodeKind, ProjectionPolicy, Shape3D, View, ViewPlatform,
    WhichChild,
};
pub use shapes::{color_cube, try_color_cube};
pub use traverse::{Instance, InstanceRef, LeafKind, ScenePath};
