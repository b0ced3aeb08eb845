//! Terrain by level of detail: a quadtree of chunks ([`ChunkTree`]) whose levels sample the grid every 1, 2, 4, …
//! cells, each node knowing the largest height error its samples make; a view draws the coarsest nodes whose error
//! stays within a pixel ([`ChunkTree::select`]), and [`TerrainLod`] keeps the scene's chunks to that choice every
//! frame. Skirts hang from the chunks' inner edges so that neighbours of different levels leave no crack, and a
//! chunk morphs from its parent's surface to its own heights over a pixel of its parent's error, so that a change
//! of level does not pop.
//!
//! ```
//! use terrain::lod::ChunkTree;
//! use terrain::{FractalParams, generate};
//!
//! let map = generate(&FractalParams::new(7, 1))?; // 129 × 129
//! let tree = ChunkTree::new(&map, 16)?;
//! let mut near = Vec::new();
//! let mut far = Vec::new();
//! tree.select(glam::Vec3::new(64.0, 10.0, 64.0), 1280.0, 1.0, &mut near);
//! tree.select(glam::Vec3::new(64.0, 1e6, 64.0), 1280.0, 1.0, &mut far);
//! assert!(near.len() > 1, "close by, the finer chunks");
//! assert_eq!(far, vec![0], "far away, the root alone");
//! # Ok::<(), terrain::TerrainError>(())
//! ```

mod scene;
mod tree;

pub use scene::{LodParams, LodStats, TerrainLod, VertexColors};
pub use tree::{ChunkNode, ChunkTree, MAX_MAP_SIDE, vertex_normal};
