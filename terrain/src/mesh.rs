//! Turning a height map into scene-graph geometry: an indexed triangle array on the grid's split, with per-vertex
//! normals and colours from a height ramp, and a Morph between two terrains of one size.

use glam::Vec3;
use scenegraph::{AppearanceId, GeometryArray, GeometryBuilder, GeometryId, NodeId, Primitive, VirtualUniverse};

use crate::error::{Result, TerrainError};
use crate::grid::{ColorRamp, cell_triangles, vertex};
use crate::heightmap::HeightMap;

/// The terrain as Java3D's `IndexedTriangleArray`: one vertex per grid point, the two triangles of each cell as
/// [`cell_triangles`] splits them, normals averaged from the faces around each vertex, colours from `ramp`.
///
/// ```
/// use terrain::{HeightMap, grid::ColorRamp, mesh::terrain_geometry};
///
/// let m = HeightMap::new(3, 2, vec![0.0, 1.0, 0.0, 1.0, 2.0, 1.0], 1.0).unwrap();
/// let g = terrain_geometry(&m, &ColorRamp::default()).unwrap();
/// assert_eq!(g.vertex_count(), 6);
/// assert_eq!(g.triangles().len(), 4);
/// ```
pub fn terrain_geometry(map: &HeightMap, ramp: &ColorRamp) -> Result<GeometryArray> {
    let (w, h) = (map.width(), map.height());
    if w < 2 || h < 2 {
        return Err(TerrainError::InvalidParameter {
            name: "map",
            reason: format!("a mesh needs at least 2×2 cells, got {w}×{h}"),
        });
    }
    let mut coords = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        for x in 0..w {
            coords.extend_from_slice(&vertex(map, x, y).to_array());
        }
    }
    let mut indices = Vec::with_capacity((w - 1) * (h - 1) * 6);
    let mut normals = vec![Vec3::ZERO; w * h];
    for y in 0..h - 1 {
        for x in 0..w - 1 {
            for t in cell_triangles(x, y, w) {
                let p = t.map(|i| Vec3::from_slice(&coords[3 * i as usize..3 * i as usize + 3]));
                let n = (p[1] - p[0]).cross(p[2] - p[0]);
                for i in t {
                    normals[i as usize] += n;
                }
                indices.extend_from_slice(&t);
            }
        }
    }
    let normals: Vec<f32> = normals.iter().flat_map(|n| n.normalize_or(Vec3::Y).to_array()).collect();
    let (lo, hi) = map.min_max();
    let span = if hi > lo { hi - lo } else { 1.0 };
    let colors: Vec<f32> = map.data().iter().flat_map(|v| ramp.at((v - lo) / span).to_array()).collect();
    GeometryBuilder::new(Primitive::Triangles)
        .coordinates(coords)
        .normals(normals)
        .colors3(colors)
        .indices(indices)
        .build()
        .map_err(|e| TerrainError::InvalidParameter { name: "map", reason: e.to_string() })
}

/// Adds the terrain's geometry to the universe and a Shape3D drawing it.
pub fn terrain_shape(
    u: &mut VirtualUniverse,
    map: &HeightMap,
    ramp: &ColorRamp,
    appearance: Option<AppearanceId>,
) -> Result<(NodeId, GeometryId)> {
    let g = u.add_geometry(terrain_geometry(map, ramp)?);
    let s = u
        .new_shape(&[g], appearance)
        .map_err(|e| TerrainError::InvalidParameter { name: "appearance", reason: e.to_string() })?;
    Ok((s, g))
}

/// A Morph node blending terrain `a` into terrain `b` (the thesis's morphing animation); drive it with a
/// `MorphInterpolator`. The maps must have the same size.
pub fn terrain_morph(
    u: &mut VirtualUniverse,
    a: &HeightMap,
    b: &HeightMap,
    ramp: &ColorRamp,
    appearance: Option<AppearanceId>,
) -> Result<NodeId> {
    if (a.width(), a.height()) != (b.width(), b.height()) {
        return Err(TerrainError::InvalidParameter {
            name: "maps",
            reason: format!("{}×{} and {}×{} differ in size", a.width(), a.height(), b.width(), b.height()),
        });
    }
    let ga = u.add_geometry(terrain_geometry(a, ramp)?);
    let gb = u.add_geometry(terrain_geometry(b, ramp)?);
    u.new_morph(&[ga, gb], &[1.0, 0.0], appearance)
        .map_err(|e| TerrainError::InvalidParameter { name: "morph", reason: e.to_string() })
}
