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
    let nodata = map.nodata();
    let (lo, hi) = map.min_max();
    let mut coords = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        for x in 0..w {
            let mut v = vertex(map, x, y);
            if nodata.is_some_and(|m| m[y * w + x]) {
                // Unused by any triangle; kept at the lowest data height so it does not stretch the bounds.
                v.y = lo;
            }
            coords.extend_from_slice(&v.to_array());
        }
    }
    let mut indices = Vec::with_capacity((w - 1) * (h - 1) * 6);
    let mut normals = vec![Vec3::ZERO; w * h];
    for y in 0..h - 1 {
        for x in 0..w - 1 {
            for t in cell_triangles(x, y, w) {
                // A nodata vertex is outside the map: no triangle touches one.
                if nodata.is_some_and(|m| t.iter().any(|&i| m[i as usize])) {
                    continue;
                }
                let p = t.map(|i| Vec3::from_slice(&coords[3 * i as usize..3 * i as usize + 3]));
                let n = (p[1] - p[0]).cross(p[2] - p[0]);
                for i in t {
                    normals[i as usize] += n;
                }
                indices.extend_from_slice(&t);
            }
        }
    }
    if indices.is_empty() {
        return Err(TerrainError::InvalidParameter {
            name: "map",
            reason: "no triangle has data at all three corners: nothing to mesh".into(),
        });
    }
    let normals: Vec<f32> = normals.iter().flat_map(|n| n.normalize_or(Vec3::Y).to_array()).collect();
    let span = if hi > lo { hi - lo } else { 1.0 };
    let colors: Vec<f32> = map.data().iter().flat_map(|v| ramp.at((v - lo) / span).to_array()).collect();
    indexed_triangles(coords, normals, colors, indices, None, "map")
}

/// An indexed triangle array of positions, normals and RGB colours (3 floats a vertex each), the builder's refusal
/// as a terrain error about `name`.
pub(crate) fn indexed_triangles(
    coords: Vec<f32>,
    normals: Vec<f32>,
    colors: Vec<f32>,
    indices: Vec<u32>,
    tex_coords: Option<Vec<f32>>,
    name: &'static str,
) -> Result<GeometryArray> {
    let b = GeometryBuilder::new(Primitive::Triangles).coordinates(coords).normals(normals).colors3(colors);
    let b = match tex_coords {
        Some(uv) => b.tex_coords2(uv),
        None => b,
    };
    b.indices(indices).build().map_err(|e| TerrainError::InvalidParameter { name, reason: e.to_string() })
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

/// Writes a terrain geometry (or any indexed triangle geometry with normals and RGB colours) as binary glTF: one
/// buffer holding positions, normals, colours and u32 indices, one mesh, one node, one scene.
pub fn write_glb(g: &GeometryArray, path: &std::path::Path) -> Result<()> {
    use gltf::json;
    use json::validation::Checked::Valid;
    use json::validation::USize64;

    let d = g.data();
    let n = g.vertex_count();
    let tris = g.triangles();
    let mut bin: Vec<u8> = Vec::new();
    let mut lo = [f32::MAX; 3];
    let mut hi = [f32::MIN; 3];
    // Sections: (bytes start, count, components, is_index)
    let put = |bin: &mut Vec<u8>, values: &mut dyn Iterator<Item = [u8; 4]>| -> (usize, usize) {
        let start = bin.len();
        for v in values {
            bin.extend_from_slice(&v);
        }
        (start, bin.len() - start)
    };
    let pos = put(
        &mut bin,
        &mut (0..n).flat_map(|i| {
            let p = d.coordinate(i);
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
            p.to_array().map(f32::to_le_bytes)
        }),
    );
    let nrm = put(&mut bin, &mut (0..n).flat_map(|i| d.normal(i).unwrap_or(Vec3::Y).to_array().map(f32::to_le_bytes)));
    let col = put(
        &mut bin,
        &mut (0..n).flat_map(|i| d.color(i).unwrap_or(glam::Vec4::ONE).truncate().to_array().map(f32::to_le_bytes)),
    );
    let idx = put(&mut bin, &mut tris.iter().flatten().map(|i| i.to_le_bytes()));
    let mut root = json::Root::default();
    let buffer = root.push(json::Buffer {
        byte_length: USize64::from(bin.len()),
        extensions: Default::default(),
        extras: Default::default(),
        name: None,
        uri: None,
    });
    let accessor = |root: &mut json::Root,
                    (offset, len): (usize, usize),
                    count: usize,
                    ty,
                    comp,
                    target,
                    bounds: Option<([f32; 3], [f32; 3])>| {
        let view = root.push(json::buffer::View {
            buffer,
            byte_length: USize64::from(len),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            extensions: Default::default(),
            extras: Default::default(),
            target: Some(Valid(target)),
            name: None,
        });
        root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(count),
            component_type: Valid(json::accessor::GenericComponentType(comp)),
            extensions: Default::default(),
            extras: Default::default(),
            type_: Valid(ty),
            min: bounds.map(|b| json::Value::from(b.0.to_vec())),
            max: bounds.map(|b| json::Value::from(b.1.to_vec())),
            normalized: false,
            sparse: None,
            name: None,
        })
    };
    use json::accessor::{ComponentType as C, Type as T};
    use json::buffer::Target;
    let positions = accessor(&mut root, pos, n, T::Vec3, C::F32, Target::ArrayBuffer, Some((lo, hi)));
    let normals = accessor(&mut root, nrm, n, T::Vec3, C::F32, Target::ArrayBuffer, None);
    let colors = accessor(&mut root, col, n, T::Vec3, C::F32, Target::ArrayBuffer, None);
    let indices = accessor(&mut root, idx, tris.len() * 3, T::Scalar, C::U32, Target::ElementArrayBuffer, None);
    let mut attributes = std::collections::BTreeMap::new();
    attributes.insert(Valid(json::mesh::Semantic::Positions), positions);
    attributes.insert(Valid(json::mesh::Semantic::Normals), normals);
    attributes.insert(Valid(json::mesh::Semantic::Colors(0)), colors);
    let mesh = root.push(json::Mesh {
        extensions: Default::default(),
        extras: Default::default(),
        primitives: vec![json::mesh::Primitive {
            attributes,
            extensions: Default::default(),
            extras: Default::default(),
            indices: Some(indices),
            material: None,
            mode: Valid(json::mesh::Mode::Triangles),
            targets: None,
        }],
        weights: None,
        name: None,
    });
    let node = root.push(json::Node { mesh: Some(mesh), ..Default::default() });
    root.push(json::Scene {
        extensions: Default::default(),
        extras: Default::default(),
        name: None,
        nodes: vec![node],
    });
    let text = json::serialize::to_string(&root)
        .map_err(|e| TerrainError::InvalidParameter { name: "glb", reason: e.to_string() })?;
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header { magic: *b"glTF", version: 2, length: 0 },
        json: std::borrow::Cow::Owned(text.into_bytes()),
        bin: Some(std::borrow::Cow::Owned(bin)),
    };
    let bytes = glb.to_vec().map_err(|e| TerrainError::InvalidParameter { name: "glb", reason: e.to_string() })?;
    std::fs::write(path, bytes).map_err(|source| TerrainError::Io { path: path.to_path_buf(), source })
}
