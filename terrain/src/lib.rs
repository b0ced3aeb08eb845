//! Height maps and what is computed on them: fractal generation, height-map I/O, grey-scale morphology, and the grid
//! triangle split shared by the mesh and terrain following. Built on the `scenegraph` core; the algorithms work on
//! plain grids and need no scene.

pub mod d8_codes;
pub mod depressions;
pub mod error;
pub mod facet;
pub mod generate;
pub mod georeference;
pub mod grid;
pub mod heightmap;
pub mod io;
pub mod lakes;
pub mod lod;
pub mod mesh;
pub mod morphology;
pub mod watershed;

pub use error::{Result, TerrainError};
pub use generate::{FractalMethod, FractalParams, generate, generate_with_progress};
pub use heightmap::HeightMap;
