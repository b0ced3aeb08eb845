//! Geometry on the GPU: one vertex buffer per geometry and topology, holding the geometry's vertices one to one, and
//! an index buffer of the triangles, edges or points drawn. When by-reference data changes without a change of
//! topology, only the vertex range the updater reported is written again.

use glam::{Vec3, Vec4};
use scenegraph::{GeometryArray, GeometryId, NodeId, PrimitiveClass, SpriteShape};

/// Where a mesh's vertices come from: a geometry of the universe, a Morph node's blend of its geometries, or the
/// template a point sprite draws at every point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum MeshSource {
    Geometry(GeometryId),
    Morph(NodeId),
    Sprite(SpriteShape),
}

/// How a geometry is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Topology {
    Triangles,
    Lines,
    Points,
}

/// One vertex as the shader reads it.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub color: [f32; 4],
    pub uv: [f32; 2],
}

/// A geometry uploaded for one topology.
pub(crate) struct GpuMesh {
    /// The geometry version the buffers hold.
    pub version: u64,
    /// The topology version the index buffer was built for.
    pub topology_version: u64,
    pub vertices: wgpu::Buffer,
    pub vertex_count: usize,
    pub indices: wgpu::Buffer,
    pub index_count: u32,
}

/// Vertices `range` of a geometry in the shader's layout.
pub(crate) fn vertices(g: &GeometryArray, range: std::ops::Range<usize>) -> Vec<Vertex> {
    let d = g.data();
    range
        .map(|i| Vertex {
            position: d.coordinate(i).to_array(),
            normal: d.normal(i).unwrap_or(Vec3::Z).to_array(),
            color: d.color(i).unwrap_or(Vec4::ONE).to_array(),
            uv: d.tex_coord(0, i).map_or([0.0; 2], |t| [t.x, t.y]),
        })
        .collect()
}

/// The vertex indices drawn for a geometry in a topology: its triangles, their edges, or its points (lines of line
/// geometry, points of point geometry).
pub(crate) fn indices(g: &GeometryArray, topology: Topology) -> Vec<u32> {
    let mut out = Vec::new();
    match (g.primitive().class(), topology) {
        (PrimitiveClass::Triangles, Topology::Triangles) => g.for_each_triangle(|t| out.extend(t)),
        (PrimitiveClass::Triangles, Topology::Lines) => g.for_each_triangle(|[a, b, c]| out.extend([a, b, b, c, c, a])),
        (PrimitiveClass::Triangles, Topology::Points) => {
            g.for_each_triangle(|t| out.extend(t));
            out.sort_unstable();
            out.dedup();
        }
        (PrimitiveClass::Lines, _) => g.for_each_line(|l| out.extend(l)),
        (PrimitiveClass::Points, _) => g.for_each_point(|p| out.push(p)),
    }
    out
}
