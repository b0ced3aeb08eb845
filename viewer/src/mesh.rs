//! Geometry on the GPU: one vertex buffer per geometry and topology, holding the geometry's vertices one to one, and
//! an index buffer of the triangles, edges or points drawn. When by-reference data changes without a change of
//! topology, only the vertex range the updater reported is written again. A geometry too big for one buffer of the
//! device (a 4097² terrain is 800 MB of vertices) is split into parts, each under the device's buffer limit.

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

/// One vertex buffer and the index buffer drawn from it.
pub(crate) struct MeshPart {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    pub index_count: u32,
}

/// A geometry uploaded for one topology: one part holding every vertex one to one (partial updates write into it),
/// or, for geometry beyond the device's buffer limit, several parts of whole primitives with their own vertices.
pub(crate) struct GpuMesh {
    /// The geometry version the buffers hold.
    pub version: u64,
    /// The topology version the index buffer was built for.
    pub topology_version: u64,
    pub parts: Vec<MeshPart>,
    pub vertex_count: usize,
    pub index_count: u32,
}

impl GpuMesh {
    /// Whether the vertices sit one to one in a single buffer (so a changed range can be written in place).
    pub fn is_whole(&self) -> bool {
        self.parts.len() == 1
    }
}

/// Splits an index list of primitives of `group` indices into parts whose vertex and index bytes each stay within
/// `max_bytes`: per part, the global vertex indices it uses (in first-use order) and its indices into them.
pub(crate) fn split(indices: &[u32], group: usize, vertex_count: usize, max_bytes: usize) -> Vec<(Vec<u32>, Vec<u32>)> {
    let vsize = std::mem::size_of::<Vertex>();
    let max_vertices = (max_bytes / vsize).max(group);
    let max_indices = (max_bytes / 4).max(group) / group * group;
    let mut local = vec![u32::MAX; vertex_count];
    let mut parts = Vec::new();
    let (mut used, mut idx): (Vec<u32>, Vec<u32>) = (Vec::new(), Vec::new());
    for prim in indices.chunks(group) {
        let new = prim.iter().filter(|&&v| local[v as usize] == u32::MAX).count();
        if !idx.is_empty() && (used.len() + new > max_vertices || idx.len() + group > max_indices) {
            for &v in &used {
                local[v as usize] = u32::MAX;
            }
            parts.push((std::mem::take(&mut used), std::mem::take(&mut idx)));
        }
        for &v in prim {
            if local[v as usize] == u32::MAX {
                local[v as usize] = used.len() as u32;
                used.push(v);
            }
            idx.push(local[v as usize]);
        }
    }
    if !idx.is_empty() {
        parts.push((used, idx));
    }
    parts
}

/// The vertices of a geometry at the given indices, in the shader's layout.
pub(crate) fn vertices_at(g: &GeometryArray, at: &[u32]) -> Vec<Vertex> {
    let d = g.data();
    at.iter()
        .map(|&i| {
            let i = i as usize;
            Vertex {
                position: d.coordinate(i).to_array(),
                normal: d.normal(i).unwrap_or(Vec3::Z).to_array(),
                color: d.color(i).unwrap_or(Vec4::ONE).to_array(),
                uv: d.tex_coord(0, i).map_or([0.0; 2], |t| [t.x, t.y]),
            }
        })
        .collect()
}

/// How many indices make one primitive of a topology.
pub(crate) fn group(topology: Topology) -> usize {
    match topology {
        Topology::Triangles => 3,
        Topology::Lines => 2,
        Topology::Points => 1,
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_keeps_whole_primitives_within_the_limit_and_every_index() {
        // A strip of 100 triangles over 102 vertices, parts of at most 10 vertices.
        let indices: Vec<u32> = (0..100u32).flat_map(|k| [k, k + 1, k + 2]).collect();
        let max = 10 * std::mem::size_of::<Vertex>();
        let parts = split(&indices, 3, 102, max);
        assert!(parts.len() > 10);
        let mut back = Vec::new();
        for (used, idx) in &parts {
            assert!(used.len() <= 10 && idx.len() % 3 == 0 && idx.len() * 4 <= max);
            back.extend(idx.iter().map(|&i| used[i as usize]));
        }
        assert_eq!(back, indices, "the same primitives, in order");
        assert_eq!(split(&indices, 3, 102, usize::MAX).len(), 1);
    }
}
