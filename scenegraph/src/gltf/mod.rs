//! glTF 2.0 in and out of the scene graph (the default `gltf` feature), through the `gltf` crate.
//!
//! [`import_file`] and [`import_slice`] read `.gltf` (external files or base64 data URIs) and `.glb` into a
//! BranchGroup: each glTF node becomes a TransformGroup (matrix or TRS), each mesh primitive a Shape3D whose
//! geometry is of the matching kind (POINTS, LINES, LINE_STRIP, LINE_LOOP as a closed line strip, TRIANGLES,
//! TRIANGLE_STRIP, TRIANGLE_FAN; indexed or not) with POSITION, NORMAL, COLOR_0 and TEXCOORD_0. A mesh used by
//! several nodes is one set of geometries shared by their shapes. Materials become Appearances through the
//! mapping in [`material`]; `KHR_lights_punctual` lights become Lights, cameras a ViewPlatform and a View.
//! One animation, chosen by [`ImportOptions::animation`], becomes looping path interpolators (one per animated
//! node, its channels sampled at their common key times); skins, morph targets and the other animations are not
//! imported: [`Imported::warnings`] names them.
//!
//! Nothing a file holds makes the importer panic or allocate beyond what its buffers hold: buffers, views,
//! accessors and the node hierarchy are checked before the `gltf` crate's reader runs, and every refusal is a
//! [`GltfError`].
//!
//! ```
//! use scenegraph::VirtualUniverse;
//! use scenegraph::gltf::{ImportOptions, import_slice};
//!
//! // One triangle; the buffer is the nine floats of its corners in base64.
//! let json = r#"{
//!   "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
//!   "nodes": [{"name": "tri", "mesh": 0, "translation": [0, 0, -2]}],
//!   "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
//!   "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
//!                  "min": [0, 0, 0], "max": [1, 1, 0]}],
//!   "bufferViews": [{"buffer": 0, "byteLength": 36}],
//!   "buffers": [{"byteLength": 36,
//!     "uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA"}]
//! }"#;
//! let mut u = VirtualUniverse::new();
//! let scene = import_slice(&mut u, json.as_bytes(), None, &Default::default())?;
//! let tri = scene.nodes_by_name["tri"];
//! let shape = u.children(tri)?[0];
//! assert_eq!(u.local_to_vworld(shape)?.transform_point3(glam::Vec3::X), glam::Vec3::new(1.0, 0.0, -2.0));
//! # Ok::<(), scenegraph::gltf::GltfError>(())
//! ```

mod animation;
mod check;
pub mod error;
pub mod export;
mod export_animation;
pub mod import;
pub mod material;

pub use check::MAX_IMPLICIT_ELEMENTS;
pub use error::GltfError;
pub use export::{ExportOptions, ExportReport, Skipped, export_file, export_glb, export_gltf};
pub use import::{ImportOptions, Imported, import_file, import_slice};
