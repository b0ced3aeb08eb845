//! glTF import: the hand-written assets under `tests/assets/gltf/` (made by `make_assets.py`, another writer than
//! the exporter), and one tiny hand-written file per kind of bad input.
#![cfg(feature = "gltf")]

use std::path::PathBuf;

use glam::{DVec3, Vec3, Vec4};
use scenegraph::gltf::{GltfError, ImportOptions, Imported, import_file, import_slice};
use scenegraph::pick::{PickShape, PickTool};
use scenegraph::*;

fn asset(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/assets/gltf").join(name)
}

fn load(u: &mut VirtualUniverse, name: &str) -> Imported {
    import_file(u, asset(name), &ImportOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The shapes directly below a TransformGroup, in order.
fn shapes(u: &VirtualUniverse, tg: NodeId) -> Vec<NodeId> {
    u.children(tg)
        .unwrap()
        .iter()
        .copied()
        .filter(|&c| matches!(u.node_kind(c).unwrap(), NodeKind::Shape3D(_)))
        .collect()
}

fn geometry_of(u: &VirtualUniverse, shape: NodeId) -> (GeometryId, &GeometryArray) {
    let NodeKind::Shape3D(s) = u.node_kind(shape).unwrap() else { panic!("not a shape") };
    (s.geometries[0], u.geometry(s.geometries[0]).unwrap())
}

fn appearance_of(u: &VirtualUniverse, shape: NodeId) -> &Appearance {
    let NodeKind::Shape3D(s) = u.node_kind(shape).unwrap() else { panic!("not a shape") };
    u.appearance(s.appearance.expect("an appearance")).unwrap()
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-5
}

#[test]
fn hierarchy_of_trs_and_matrix_nodes_with_an_instanced_mesh() {
    let mut u = VirtualUniverse::new();
    let s = load(&mut u, "hierarchy.gltf");
    let [root, child, leaf, twin] = ["root", "child", "leaf", "twin"].map(|n| s.nodes_by_name[n]);
    assert_eq!(u.parent(root).unwrap(), Some(s.root));
    assert_eq!(u.parent(child).unwrap(), Some(root));
    assert_eq!(u.parent(leaf).unwrap(), Some(child));
    assert_eq!(u.parent(twin).unwrap(), Some(s.root));
    assert_eq!(u.children(s.root).unwrap(), &[root, twin]);
    assert_eq!(s.nodes, vec![Some(root), Some(child), Some(leaf), Some(twin)]);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    // The mesh is one geometry, shared by both nodes' shapes.
    let (leaf_shape, twin_shape) = (shapes(&u, leaf)[0], shapes(&u, twin)[0]);
    let (g1, geom) = geometry_of(&u, leaf_shape);
    let (g2, _) = geometry_of(&u, twin_shape);
    assert_eq!(g1, g2);
    assert_eq!(s.meshes, vec![vec![g1]]);
    assert_eq!(u.geometry_users(g1).unwrap().len(), 2);
    assert_eq!(geom.java3d_class(), "IndexedTriangleArray");
    // World positions: the leaf's (1, 0, 0) moves by the child's +3 y, the root's scale 2, quarter turn about y
    // and +x; the twin's by −5 z only.
    let at = |shape: NodeId, p: Vec3| u.local_to_vworld(shape).unwrap().transform_point3(p);
    assert!(close(at(leaf_shape, Vec3::X), Vec3::new(1.0, 6.0, -2.0)), "{}", at(leaf_shape, Vec3::X));
    assert!(close(at(leaf_shape, Vec3::Y), Vec3::new(1.0, 8.0, 0.0)));
    assert!(close(at(twin_shape, Vec3::X), Vec3::new(1.0, 0.0, -5.0)));
    // A pick ray meets the leaf's triangle where the transforms put it.
    u.add_branch_graph(u.default_locale(), s.root).unwrap();
    let mut pick = PickTool::new(PickShape::ray(DVec3::new(5.0, 6.5, -0.5), DVec3::NEG_X).unwrap());
    let hit = pick.pick_closest(&u).unwrap().expect("the ray meets the leaf's triangle");
    assert_eq!(hit.node, Some(leaf_shape));
    assert!((hit.closest_distance.unwrap() - 4.0).abs() < 1e-9);
}

#[test]
fn interleaved_sparse_and_normalized_attributes() {
    let mut u = VirtualUniverse::new();
    let s = load(&mut u, "interleaved_sparse.gltf");
    let shape = shapes(&u, s.nodes_by_name["interleaved"])[0];
    let (_, g) = geometry_of(&u, shape);
    let d = g.data();
    assert_eq!(g.vertex_count(), 4);
    assert_eq!(g.triangles(), vec![[0, 1, 2], [0, 2, 3]]);
    for (i, p) in [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y].into_iter().enumerate() {
        assert_eq!(d.coordinate(i), p);
        assert_eq!(d.normal(i), Some(Vec3::Z));
    }
    // Normalized u8 RGBA: value / 255.
    let want = [
        Vec4::new(1.0, 0.0, 0.0, 1.0),
        Vec4::new(0.0, 1.0, 0.0, 128.0 / 255.0),
        Vec4::new(0.0, 0.0, 1.0, 0.0),
        Vec4::new(0.2, 0.4, 0.6, 0.8),
    ];
    for (i, c) in want.into_iter().enumerate() {
        assert!((d.color(i).unwrap() - c).abs().max_element() < 1e-6, "{i}: {:?}", d.color(i));
    }
    // Normalized u8 texture coordinates, v flipped into Java3D's t.
    let st: Vec<Vec3> = (0..4).map(|i| d.tex_coord(0, i).unwrap()).collect();
    assert_eq!(st, vec![Vec3::Y, Vec3::new(1.0, 1.0, 0.0), Vec3::X, Vec3::ZERO]);
    // The sparse accessor moves vertex 2 of the same interleaved positions; u16 RGB colours.
    let (_, g) = geometry_of(&u, shapes(&u, s.nodes_by_name["sparse"])[0]);
    let d = g.data();
    assert_eq!(d.coordinate(1), Vec3::X);
    assert_eq!(d.coordinate(2), Vec3::new(2.0, 2.0, 0.0));
    assert_eq!(d.coordinate(3), Vec3::Y);
    assert_eq!(d.format().color, ColorFormat::Rgb);
    assert!((d.color(3).unwrap() - Vec4::new(0.2, 0.4, 0.6, 1.0)).abs().max_element() < 1e-6);
    assert!(d.normal(0).is_none());
}

#[test]
fn every_primitive_mode() {
    let mut u = VirtualUniverse::new();
    let s = load(&mut u, "modes.gltf");
    let sh = shapes(&u, s.nodes_by_name["modes"]);
    assert_eq!(sh.len(), 7);
    let g: Vec<&GeometryArray> = sh.iter().map(|&x| geometry_of(&u, x).1).collect();
    let kinds: Vec<&str> = g.iter().map(|g| g.java3d_class()).collect();
    assert_eq!(
        kinds,
        [
            "PointArray",
            "IndexedLineArray",
            "IndexedLineStripArray",
            "IndexedLineStripArray",
            "IndexedTriangleArray",
            "IndexedTriangleStripArray",
            "TriangleFanArray"
        ]
    );
    let lines = |g: &GeometryArray| {
        let mut l = Vec::new();
        g.for_each_line(|s| l.push(s));
        l
    };
    assert_eq!(lines(g[1]), vec![[0, 1], [2, 3]]);
    assert_eq!(lines(g[2]), vec![[0, 1], [1, 2], [2, 3], [3, 0]], "a LINE_LOOP closes");
    assert_eq!(g[2].primitive(), &Primitive::LineStrips(vec![5]));
    assert_eq!(lines(g[3]), vec![[0, 1], [1, 2], [2, 3]]);
    // The three triangle kinds cover the square with both triangles facing +z.
    for t in &g[4..] {
        let tris = t.triangles();
        assert_eq!(tris.len(), 2, "{}", t.java3d_class());
        let area: f32 = tris
            .iter()
            .map(|&[a, b, c]| {
                let p = |i: u32| t.data().coordinate(i as usize);
                (p(b) - p(a)).cross(p(c) - p(a)).z / 2.0
            })
            .sum();
        assert!((area - 1.0).abs() < 1e-6, "{}: signed area {area}", t.java3d_class());
    }
    let mut pts = Vec::new();
    g[0].for_each_point(|i| pts.push(i));
    assert_eq!(pts, vec![0, 1, 2, 3]);
}

#[test]
fn materials_textures_lights_and_a_camera() {
    let mut u = VirtualUniverse::new();
    let s = load(&mut u, "materials.gltf");
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let masked = appearance_of(&u, shapes(&u, s.nodes_by_name["masked"])[0]);
    let m = masked.material.unwrap();
    assert_eq!(m.diffuse, Vec3::new(0.5, 0.6, 0.7));
    assert_eq!(m.emissive, Vec3::new(0.1, 0.2, 0.3));
    assert_eq!(m.specular, Vec3::splat(0.04), "a dielectric");
    assert!((m.shininess - 30.0).abs() < 1e-3, "roughness 0.5: {}", m.shininess);
    assert_eq!(masked.rendering.unwrap().alpha_test_value, 0.3, "MASK: an alpha test at the cutoff");
    assert!(masked.transparency.is_none());
    assert_eq!(masked.polygon.unwrap().cull_face, CullFace::None, "doubleSided: no culling");
    let tex = masked.texture.as_ref().unwrap();
    assert_eq!((tex.width(), tex.height()), (2, 2));
    assert_eq!(tex.image().get_pixel(0, 0).0, [255, 0, 0, 255]);
    assert_eq!(tex.image().get_pixel(1, 1).0, [255, 255, 255, 128]);
    use scenegraph::appearance::{BoundaryMode, Filter};
    assert_eq!((tex.boundary_s, tex.boundary_t), (BoundaryMode::Clamp, BoundaryMode::Wrap));
    assert_eq!((tex.mag_filter, tex.min_filter, tex.mipmaps), (Filter::Nearest, Filter::Linear, true));
    let ta = masked.texture_attributes.unwrap();
    assert_eq!(ta.mode, TextureMode::Modulate);
    // KHR_texture_transform (offset 0.5, 0; scale 2) maps glTF uv (0.25, 0.25) to (1, 0.5); in Java3D's flipped
    // t the same point is (0.25, 0.75) → (1, 0.5).
    let st = ta.transform * Vec4::new(0.25, 0.75, 0.0, 1.0);
    assert!((st - Vec4::new(1.0, 0.5, 0.0, 1.0)).abs().max_element() < 1e-6, "{st}");
    let blended = appearance_of(&u, shapes(&u, s.nodes_by_name["blended"])[0]);
    let t = blended.transparency.unwrap();
    assert_eq!((t.mode, t.transparency), (TransparencyMode::Blended, 0.75));
    assert_eq!(blended.material.unwrap().specular, Vec3::ONE, "a metal's highlight is its colour");
    assert!(blended.polygon.is_none(), "single-sided: default culling");
    // Lights: at their node's origin, shining down −z, colour × intensity; range as influencing bounds.
    let light = |name: &str| {
        let tg = s.nodes_by_name[name];
        let l = u.children(tg).unwrap()[0];
        let NodeKind::Light(l) = u.node_kind(l).unwrap().clone() else { panic!("{name}: not a light") };
        (l, tg)
    };
    let (sun, _) = light("sun");
    assert_eq!(sun.kind, LightKind::Directional { direction: Vec3::NEG_Z });
    assert_eq!(sun.color, Vec3::new(2.0, 1.0, 0.5));
    let (bulb, tg) = light("bulb");
    assert!(matches!(bulb.kind, LightKind::Point { position: Vec3::ZERO, .. }));
    assert_eq!(bulb.influencing_bounds, Some(BoundingSphere { center: Vec3::ZERO, radius: 10.0 }.into()));
    assert!(close(u.local_to_vworld(u.children(tg).unwrap()[0]).unwrap().transform_point3(Vec3::ZERO), 4.0 * Vec3::Y));
    let (spot, _) = light("spot");
    assert!(matches!(spot.kind, LightKind::Spot { spread_angle: 0.5, .. }));
    // The camera: a ViewPlatform at (0, 0, 5) and a View with the horizontal field of view.
    assert_eq!(s.views.len(), 1);
    let v = u.view(s.views[0]).unwrap().clone();
    assert!((v.field_of_view - 2.0 * ((0.4f32).tan() * 1.5).atan()).abs() < 1e-6);
    assert_eq!((v.front_clip_distance, v.back_clip_distance), (0.1, 100.0));
    assert!(close(u.view_matrix(s.views[0]).unwrap().transform_point3(Vec3::new(0.0, 0.0, 5.0)), Vec3::ZERO));
    // Texture coordinates flipped: glTF (0, 1) is Java3D's (0, 0).
    let (_, g) = geometry_of(&u, shapes(&u, s.nodes_by_name["masked"])[0]);
    assert_eq!(g.data().tex_coord(0, 0), Some(Vec3::ZERO));
    assert_eq!(g.data().tex_coord(0, 2), Some(Vec3::Y));
}

// ---- bad input ------------------------------------------------------------------------------------------------

/// The bytes of one triangle's corners, as the asset template's buffer holds them.
fn triangle_bytes() -> Vec<u8> {
    [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0].iter().flat_map(|f| f.to_le_bytes()).collect()
}

fn uri(bytes: &[u8]) -> String {
    format!("data:application/octet-stream;base64,{}", base64::encode(bytes))
}

/// A one-triangle asset; `edit` changes its JSON before it is written.
fn triangle_asset(edit: impl FnOnce(&mut serde_like::Json)) -> Vec<u8> {
    let mut j = serde_like::Json::parse(&format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
        "nodes":[{{"mesh":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}}],
        "bufferViews":[{{"buffer":0,"byteLength":36}}],
        "buffers":[{{"byteLength":36,"uri":"{}"}}]}}"#,
        uri(&triangle_bytes())
    ));
    edit(&mut j);
    j.to_string().into_bytes()
}

/// A tiny JSON editor for the test files: set a value at a path of keys and indices (an index one past the end
/// appends).
mod serde_like {
    use gltf::json::Value;

    pub struct Json(Value);

    impl Json {
        pub fn parse(s: &str) -> Self {
            Json(gltf::json::deserialize::from_str(s).expect("test JSON parses"))
        }

        pub fn set(&mut self, path: &str, value: &str) {
            let v: Value = gltf::json::deserialize::from_str(value).expect("value parses");
            let mut cur = &mut self.0;
            for key in path.split('/') {
                cur = match (key.parse::<usize>(), cur) {
                    (Ok(i), Value::Array(a)) => {
                        if i == a.len() {
                            a.push(Value::Null);
                        }
                        &mut a[i]
                    }
                    (_, c) => &mut c[key],
                };
            }
            *cur = v;
        }
    }

    impl std::fmt::Display for Json {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "{}", self.0)
        }
    }
}

/// The bytes of a JSON list of small integers, e.g. "[2, 1]".
fn gltf_json_u8s(list: &str) -> Vec<u8> {
    list.trim_matches(['[', ']']).split(',').map(|x| x.trim().parse().unwrap()).collect()
}

fn import(bytes: &[u8]) -> Result<Imported, GltfError> {
    let mut u = VirtualUniverse::new();
    let before = u.node_count();
    let r = import_slice(&mut u, bytes, None, &ImportOptions::default());
    if r.is_err() {
        assert_eq!(u.node_count(), before, "a failed import leaves nothing behind");
    }
    r
}

#[test]
fn the_template_itself_imports() {
    let s = import(&triangle_asset(|_| {})).unwrap();
    assert_eq!(s.nodes.len(), 1);
}

#[test]
fn malformed_json_and_glb() {
    assert!(matches!(import(br#"{"asset": {"version": "2.0"}, "nodes": ["#), Err(GltfError::Malformed(_))));
    assert!(matches!(import(b""), Err(GltfError::Malformed(_))));
    // A GLB header claiming more bytes than there are.
    let mut glb = b"glTF".to_vec();
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&1000u32.to_le_bytes());
    glb.extend_from_slice(b"short");
    assert!(matches!(import(&glb), Err(GltfError::Malformed(_))), "{:?}", import(&glb).err());
    // Schema errors: a node naming a mesh that does not exist.
    let e = import(&triangle_asset(|j| j.set("nodes/0/mesh", "7"))).unwrap_err();
    assert!(matches!(e, GltfError::Invalid(_)), "{e}");
}

#[test]
fn missing_and_short_buffers() {
    let e = import(&triangle_asset(|j| j.set("buffers/0", r#"{"byteLength":36}"#))).unwrap_err();
    assert!(matches!(e, GltfError::MissingBuffer { buffer: 0, .. }), "{e}");
    let e = import(&triangle_asset(|j| j.set("buffers/0/byteLength", "72"))).unwrap_err();
    assert!(matches!(e, GltfError::BufferTooShort { buffer: 0, expected: 72, actual: 36 }), "{e}");
    // An absurd byteLength is only compared, never allocated.
    let e = import(&triangle_asset(|j| j.set("buffers/0/byteLength", "1000000000000"))).unwrap_err();
    assert!(matches!(e, GltfError::BufferTooShort { .. }), "{e}");
}

#[test]
fn views_and_accessors_out_of_bounds() {
    let e = import(&triangle_asset(|j| j.set("bufferViews/0/byteOffset", "12"))).unwrap_err();
    assert!(matches!(e, GltfError::ViewOutOfBounds { view: 0, end: 48, len: 36, .. }), "{e}");
    let e = import(&triangle_asset(|j| j.set("accessors/0/count", "4"))).unwrap_err();
    assert!(matches!(e, GltfError::BadAccessor { accessor: 0, .. }), "{e}");
    let e = import(&triangle_asset(|j| j.set("accessors/0/byteOffset", "4"))).unwrap_err();
    assert!(matches!(e, GltfError::BadAccessor { accessor: 0, .. }), "{e}");
    // Absurd counts are refused by the bounds check, before any allocation.
    for count in ["1000000000", "4611686018427387904", "18446744073709551615"] {
        let e = import(&triangle_asset(|j| j.set("accessors/0/count", count))).unwrap_err();
        assert!(matches!(e, GltfError::BadAccessor { accessor: 0, .. } | GltfError::Invalid(_)), "{count}: {e}");
    }
    let e = import(&triangle_asset(|j| j.set("accessors/0/count", "0"))).unwrap_err();
    assert!(matches!(e, GltfError::BadAccessor { .. } | GltfError::Invalid(_)), "{e}");
    // A byte stride smaller than the elements it strides over.
    let e = import(&triangle_asset(|j| j.set("bufferViews/0/byteStride", "4"))).unwrap_err();
    assert!(matches!(e, GltfError::BadAccessor { accessor: 0, .. }), "{e}");
    // A sparse accessor over zeros with a huge count.
    let e = import(&triangle_asset(|j| {
        j.set(
            "accessors/0",
            r#"{"componentType":5126,"count":100000000,"type":"VEC3","min":[0,0,0],"max":[1,1,0],
                "sparse":{"count":1,"indices":{"bufferView":0,"componentType":5125},"values":{"bufferView":0}}}"#,
        )
    }))
    .unwrap_err();
    assert!(matches!(e, GltfError::BadAccessor { accessor: 0, .. }), "{e}");
    // Sparse indices that do not increase, that point past the accessor, or that are not integers.
    for (indices, count) in [("[2, 1]", 2), ("[7]", 1)] {
        let mut b = triangle_bytes();
        let ix: Vec<u8> = gltf_json_u8s(indices);
        b.extend_from_slice(&ix);
        while !b.len().is_multiple_of(4) {
            b.push(0);
        }
        let e = import(&triangle_asset(|j| {
            j.set("buffers/0", &format!(r#"{{"byteLength":{},"uri":"{}"}}"#, b.len(), uri(&b)));
            j.set("bufferViews/1", &format!(r#"{{"buffer":0,"byteOffset":36,"byteLength":{}}}"#, ix.len()));
            j.set(
                "accessors/0/sparse",
                &format!(
                    r#"{{"count":{count},"indices":{{"bufferView":1,"componentType":5121}},"values":{{"bufferView":0}}}}"#
                ),
            );
        }))
        .unwrap_err();
        assert!(matches!(e, GltfError::BadAccessor { accessor: 0, .. }), "{indices}: {e}");
    }
    let e = import(&triangle_asset(|j| {
        j.set(
            "accessors/0/sparse",
            r#"{"count":1,"indices":{"bufferView":0,"componentType":5126},"values":{"bufferView":0}}"#,
        )
    }))
    .unwrap_err();
    assert!(matches!(e, GltfError::Invalid(_) | GltfError::Malformed(_)), "float sparse indices: {e}");
    // Sparse indices past their view.
    let e = import(&triangle_asset(|j| {
        j.set(
            "accessors/0/sparse",
            r#"{"count":3,"indices":{"bufferView":0,"byteOffset":32,"componentType":5125},"values":{"bufferView":0}}"#,
        )
    }))
    .unwrap_err();
    assert!(matches!(e, GltfError::BadAccessor { accessor: 0, .. }), "{e}");
}

#[test]
fn attributes_of_the_wrong_type() {
    let e = import(&triangle_asset(|j| j.set("accessors/0/type", r#""VEC2""#))).unwrap_err();
    assert!(matches!(e, GltfError::BadPrimitive { .. } | GltfError::Invalid(_)), "{e}");
    // POSITION naming an accessor that does not exist (the gltf crate's validation would index it unchecked).
    let e = import(&triangle_asset(|j| j.set("meshes/0/primitives/0/attributes/POSITION", "9"))).unwrap_err();
    assert!(matches!(e, GltfError::BadPrimitive { mesh: 0, primitive: 0, .. }), "{e}");
    // NORMAL with another count than POSITION.
    let e = import(&triangle_asset(|j| {
        j.set("meshes/0/primitives/0/attributes/NORMAL", "1");
        j.set("accessors/1", r#"{"bufferView":0,"componentType":5126,"count":2,"type":"VEC3"}"#);
    }))
    .unwrap_err();
    assert!(matches!(e, GltfError::BadPrimitive { .. }), "{e}");
    // Integer colours that are not normalized.
    let e = import(&triangle_asset(|j| {
        j.set("meshes/0/primitives/0/attributes/COLOR_0", "1");
        j.set("accessors/1", r#"{"bufferView":0,"componentType":5121,"count":3,"type":"VEC4"}"#);
    }))
    .unwrap_err();
    assert!(matches!(e, GltfError::BadPrimitive { .. }), "{e}");
    // Two vertices cannot make a TRIANGLES primitive.
    let e = import(&triangle_asset(|j| {
        j.set("accessors/0/count", "2");
        j.set("accessors/0/max", "[1,0,0]");
    }))
    .unwrap_err();
    assert!(matches!(e, GltfError::BadPrimitive { .. }), "{e}");
}

#[test]
fn an_index_out_of_range() {
    let mut bytes = triangle_bytes();
    bytes.extend_from_slice(&[0, 1, 5, 0]);
    let e = import(&triangle_asset(|j| {
        j.set("buffers/0", &format!(r#"{{"byteLength":40,"uri":"{}"}}"#, uri(&bytes)));
        j.set("bufferViews/1", r#"{"buffer":0,"byteOffset":36,"byteLength":3}"#);
        j.set("accessors/1", r#"{"bufferView":1,"componentType":5121,"count":3,"type":"SCALAR"}"#);
        j.set("meshes/0/primitives/0/indices", "1");
    }))
    .unwrap_err();
    assert!(
        matches!(e, GltfError::IndexOutOfRange { mesh: 0, primitive: 0, position: 2, value: 5, vertex_count: 3 }),
        "{e}"
    );
}

#[test]
fn cycles_and_shared_children_in_the_hierarchy() {
    let e = import(&triangle_asset(|j| {
        j.set("nodes", r#"[{"mesh":0},{"children":[2]},{"children":[1]}]"#);
    }))
    .unwrap_err();
    assert!(matches!(e, GltfError::BadNode { .. }), "{e}");
    assert!(e.to_string().contains("cycle"), "{e}");
    let e = import(&triangle_asset(|j| j.set("nodes", r#"[{"mesh":0,"children":[0]}]"#))).unwrap_err();
    assert!(matches!(e, GltfError::BadNode { node: 0, .. }), "{e}");
    let e = import(&triangle_asset(|j| {
        j.set("nodes", r#"[{"children":[2]},{"children":[2]},{"mesh":0}]"#);
        j.set("scenes/0/nodes", "[0,1]");
    }))
    .unwrap_err();
    assert!(matches!(e, GltfError::BadNode { node: 2, .. }), "{e}");
    // A scene root that is some node's child.
    let e = import(&triangle_asset(|j| {
        j.set("nodes", r#"[{"children":[1]},{"mesh":0}]"#);
        j.set("scenes/0/nodes", "[0,1]");
    }))
    .unwrap_err();
    assert!(matches!(e, GltfError::BadNode { node: 1, .. }), "{e}");
    // A chain 10 000 nodes deep imports without recursion.
    let n = 10_000;
    let nodes: Vec<String> = (0..n)
        .map(|i| if i + 1 < n { format!(r#"{{"children":[{}]}}"#, i + 1) } else { r#"{"mesh":0}"#.into() })
        .collect();
    let s = import(&triangle_asset(|j| j.set("nodes", &format!("[{}]", nodes.join(","))))).unwrap();
    assert_eq!(s.nodes.iter().flatten().count(), n);
}

#[test]
fn unusable_uris() {
    let e = import(&triangle_asset(|j| j.set("buffers/0/uri", r#""data:application/octet-stream,AAAA""#))).unwrap_err();
    assert!(matches!(e, GltfError::BadUri { .. }), "{e}");
    assert!(e.to_string().contains("not base64"), "{e}");
    let e = import(&triangle_asset(|j| j.set("buffers/0/uri", r#""data:application/octet-stream;base64,@@@@""#)))
        .unwrap_err();
    assert!(matches!(e, GltfError::BadUri { .. }), "{e}");
    let e = import(&triangle_asset(|j| j.set("buffers/0/uri", r#""triangle.bin""#))).unwrap_err();
    assert!(matches!(e, GltfError::BadUri { .. }), "from memory, an external file: {e}");
    let e = import(&triangle_asset(|j| j.set("buffers/0/uri", r#""https://example.com/x.bin""#))).unwrap_err();
    assert!(matches!(e, GltfError::BadUri { .. }), "{e}");
    // With a base folder: invalid percent-encoding, and a file that is not there.
    let mut u = VirtualUniverse::new();
    let dir = std::env::temp_dir();
    let bytes = triangle_asset(|j| j.set("buffers/0/uri", r#""%FF%FE.bin""#));
    let e = import_slice(&mut u, &bytes, Some(&dir), &ImportOptions::default()).unwrap_err();
    assert!(matches!(e, GltfError::BadUri { .. }), "{e}");
    let bytes = triangle_asset(|j| j.set("buffers/0/uri", r#""no-such-file-here.bin""#));
    let e = import_slice(&mut u, &bytes, Some(&dir), &ImportOptions::default()).unwrap_err();
    assert!(matches!(e, GltfError::Io { .. }), "{e}");
    assert_eq!(u.node_count(), 0);
}

#[test]
fn required_extensions_we_do_not_implement() {
    let e = import(&triangle_asset(|j| {
        j.set("extensionsUsed", r#"["KHR_draco_mesh_compression","EXT_meshopt_compression"]"#);
        j.set("extensionsRequired", r#"["KHR_draco_mesh_compression","EXT_meshopt_compression"]"#);
    }))
    .unwrap_err();
    match e {
        GltfError::UnsupportedExtensions(names) => {
            assert_eq!(names, ["KHR_draco_mesh_compression", "EXT_meshopt_compression"])
        }
        other => panic!("{other}"),
    }
    // Required but implemented: fine.
    let s = import(&triangle_asset(|j| {
        j.set("extensionsUsed", r#"["KHR_texture_transform"]"#);
        j.set("extensionsRequired", r#"["KHR_texture_transform"]"#);
    }))
    .unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    // Used but not required: imported, with a warning.
    let s = import(&triangle_asset(|j| j.set("extensionsUsed", r#"["KHR_materials_clearcoat"]"#))).unwrap();
    assert!(s.warnings.iter().any(|w| w.contains("KHR_materials_clearcoat")), "{:?}", s.warnings);
}

#[test]
fn bad_transforms_scenes_and_skipped_features() {
    let e = import(&triangle_asset(|j| j.set("nodes/0/matrix", "[1,0,0,1, 0,1,0,0, 0,0,1,0, 0,0,0,1]"))).unwrap_err();
    assert!(matches!(e, GltfError::BadNode { node: 0, .. }), "not affine: {e}");
    let mut u = VirtualUniverse::new();
    let e =
        import_slice(&mut u, &triangle_asset(|_| {}), None, &ImportOptions { scene: Some(3), ..Default::default() })
            .unwrap_err();
    assert!(matches!(e, GltfError::NoScene { index: Some(3), count: 1 }), "{e}");
    let e = import(&triangle_asset(|j| {
        j.set("scenes", "[]");
        j.set("scene", "null");
    }))
    .unwrap_err();
    assert!(matches!(e, GltfError::NoScene { index: None, count: 0 }), "{e}");
    // Animations are named in the result and warned about.
    let s = import(&triangle_asset(|j| {
        j.set(
            "animations",
            r#"[{"name":"spin","channels":[{"sampler":0,"target":{"node":0,"path":"translation"}}],
                "samplers":[{"input":1,"output":2}]}]"#,
        );
        j.set("accessors/1", r#"{"bufferView":0,"componentType":5126,"count":1,"type":"SCALAR","min":[0],"max":[0]}"#);
        j.set("accessors/2", r#"{"bufferView":0,"componentType":5126,"count":1,"type":"VEC3"}"#);
    }))
    .unwrap();
    assert_eq!(s.animations, ["spin"]);
    assert!(s.warnings.iter().any(|w| w.contains("spin")), "{:?}", s.warnings);
}

#[test]
fn a_glb_imports_like_its_json() {
    // Pack the template as a .glb by hand: JSON chunk + BIN chunk, the buffer without a uri.
    let json = triangle_asset(|j| j.set("buffers/0", r#"{"byteLength":36}"#));
    let mut json = json;
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let bin = triangle_bytes();
    let mut glb = b"glTF".to_vec();
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
    glb.extend_from_slice(&(json.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"JSON");
    glb.extend_from_slice(&json);
    glb.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"BIN\0");
    glb.extend_from_slice(&bin);
    let mut u = VirtualUniverse::new();
    let s = import_slice(&mut u, &glb, None, &ImportOptions::default()).unwrap();
    let shape = shapes(&u, s.nodes[0].unwrap())[0];
    assert_eq!(geometry_of(&u, shape).1.data().coordinate(2), Vec3::Y);
    // Without its BIN chunk, the buffer is missing.
    let cut = glb.len() - bin.len() - 8;
    let mut no_bin = glb[..cut].to_vec();
    no_bin[8..12].copy_from_slice(&(cut as u32).to_le_bytes());
    let e = import(&no_bin).unwrap_err();
    assert!(matches!(e, GltfError::MissingBuffer { buffer: 0, .. }), "{e}");
    // Every truncation and every single-byte change is an error or an import, never a panic.
    for cut in 0..glb.len() {
        let _ = import(&glb[..cut]);
    }
    for i in 0..glb.len() {
        for b in [0u8, 0xFF, b'9', b'"'] {
            let mut m = glb.clone();
            m[i] = b;
            let _ = import(&m);
        }
    }
}

#[test]
fn cameras_and_images_the_gltf_crate_would_unwrap() {
    let e = import(&triangle_asset(|j| {
        j.set("cameras", r#"[{"type":"perspective","orthographic":{"xmag":1,"ymag":1,"znear":0.1,"zfar":10}}]"#);
        j.set("nodes/0/camera", "0");
    }))
    .unwrap_err();
    assert!(matches!(e, GltfError::Invalid(_)), "{e}");
    let e = import(&triangle_asset(|j| j.set("images", r#"[{"bufferView":0}]"#))).unwrap_err();
    assert!(matches!(e, GltfError::Invalid(_)), "{e}");
    let e = import(&triangle_asset(|j| j.set("images", r#"[{"name":"nothing"}]"#))).unwrap_err();
    assert!(matches!(e, GltfError::Invalid(_)), "{e}");
    // An image that does not decode.
    let e = import(&triangle_asset(|j| {
        j.set("images", r#"[{"bufferView":0,"mimeType":"image/png"}]"#);
        j.set("textures", r#"[{"source":0}]"#);
        j.set("materials", r#"[{"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}}]"#);
        j.set("meshes/0/primitives/0/material", "0");
    }))
    .unwrap_err();
    assert!(matches!(e, GltfError::Image { image: 0, .. }), "{e}");
    // An orthographic camera imports as a parallel View.
    let s = import(&triangle_asset(|j| {
        j.set("cameras", r#"[{"type":"orthographic","orthographic":{"xmag":2,"ymag":1,"znear":0.1,"zfar":10}}]"#);
        j.set("nodes/0/camera", "0");
    }))
    .unwrap();
    assert_eq!(s.views.len(), 1);
}

#[test]
fn changed_numbers_in_the_assets_never_panic() {
    // Every number in the hand-written assets' JSON (outside the data URIs) turned into 0, 9, 99999999999 and -1:
    // counts, offsets, strides, indices and modes out of range, each an import or an error.
    for name in ["hierarchy.gltf", "interleaved_sparse.gltf", "modes.gltf", "materials.gltf"] {
        let text = std::fs::read_to_string(asset(name)).unwrap();
        let bytes = text.as_bytes();
        let mut numbers = Vec::new();
        let mut i = 0;
        let mut in_string = false;
        while i < bytes.len() {
            match bytes[i] {
                b'"' => in_string = !in_string,
                b'0'..=b'9' if !in_string => {
                    let start = i;
                    while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.') {
                        i += 1;
                    }
                    numbers.push(start..i);
                    continue;
                }
                _ => {}
            }
            i += 1;
        }
        assert!(numbers.len() > 20, "{name}: {} numbers", numbers.len());
        let mut refused = 0;
        for r in &numbers {
            for replacement in ["0", "9", "99999999999", "-1"] {
                let changed = format!("{}{replacement}{}", &text[..r.start], &text[r.end..]);
                let mut u = VirtualUniverse::new();
                if import_slice(&mut u, changed.as_bytes(), None, &ImportOptions::default()).is_err() {
                    refused += 1;
                    assert_eq!(u.node_count(), 0);
                }
            }
        }
        assert!(refused > 0, "{name}: some changes must be refused");
    }
}

#[test]
fn external_files_beside_the_gltf() {
    let dir = std::env::temp_dir().join(format!("scenegraph-gltf-external-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("sub dir")).unwrap();
    std::fs::write(dir.join("sub dir/tri angle.bin"), triangle_bytes()).unwrap();
    let mut png = Vec::new();
    image::RgbaImage::from_pixel(1, 1, image::Rgba([9, 8, 7, 255]))
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    std::fs::write(dir.join("pixel.png"), &png).unwrap();
    let json = triangle_asset(|j| {
        // A percent-encoded relative path, as glTF writes spaces.
        j.set("buffers/0/uri", r#""sub%20dir/tri%20angle.bin""#);
        j.set("images", r#"[{"uri":"pixel.png"}]"#);
        j.set("textures", r#"[{"source":0}]"#);
        j.set("materials", r#"[{"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}}]"#);
        j.set("meshes/0/primitives/0/material", "0");
    });
    std::fs::write(dir.join("model.gltf"), &json).unwrap();
    let mut u = VirtualUniverse::new();
    let s = import_file(&mut u, dir.join("model.gltf"), &ImportOptions::default()).unwrap();
    let shape = shapes(&u, s.nodes[0].unwrap())[0];
    assert_eq!(geometry_of(&u, shape).1.data().coordinate(1), Vec3::X);
    let tex = appearance_of(&u, shape).texture.clone().unwrap();
    assert_eq!(tex.image().get_pixel(0, 0).0, [9, 8, 7, 255]);
    // The same bytes from memory cannot reach the files without a base folder, and can with one.
    assert!(matches!(import(&json), Err(GltfError::BadUri { .. })));
    assert!(import_slice(&mut u, &json, Some(&dir), &ImportOptions::default()).is_ok());
    // A missing file is an I/O error naming it.
    let e = import_file(&mut u, dir.join("absent.gltf"), &ImportOptions::default()).unwrap_err();
    assert!(matches!(e, GltfError::Io { .. }) && e.to_string().contains("absent.gltf"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_animation_as_path_interpolators() {
    let mut u = VirtualUniverse::new();
    let path = asset("animated.gltf");
    // Not asked for: named and warned about, nothing runs.
    let plain = import_file(&mut u, &path, &ImportOptions::default()).unwrap();
    assert_eq!(plain.animations, ["walk", "idle"]);
    assert!(plain.behaviors.is_empty());
    assert!(plain.warnings.iter().any(|w| w.contains("walk") && w.contains("idle")), "{:?}", plain.warnings);
    let s = import_file(&mut u, &path, &ImportOptions { animation: Some(0), ..Default::default() }).unwrap();
    assert_eq!(s.behaviors.len(), 2, "one interpolator per animated node");
    assert!(s.warnings.iter().any(|w| w.contains("CUBICSPLINE")), "{:?}", s.warnings);
    assert!(s.warnings.iter().any(|w| w.contains("idle")) && !s.warnings.iter().any(|w| w.contains("walk")));
    u.add_branch_graph(u.default_locale(), s.root).unwrap();
    let view = u.new_branch_group();
    let vp = u.new_view_platform(ViewPlatform::default()).unwrap();
    u.add_child(view, vp).unwrap();
    u.add_branch_graph(u.default_locale(), view).unwrap();
    let (mover, spinner) = (s.nodes_by_name["mover"], s.nodes_by_name["spinner"]);
    let mut at = |ms: i64| {
        u.tick(ms, &[]).unwrap();
        u.tick(ms, &[]).unwrap();
        (u.transform(mover).unwrap(), u.transform(spinner).unwrap())
    };
    // Before the rotation's first key (0.5 s) it holds that key: the identity; the node keeps its translation.
    let (_, sp) = at(250);
    assert!(sp.rotation().angle_between(glam::Quat::IDENTITY) < 1e-4, "{}", sp.rotation());
    assert!(close(sp.translation(), Vec3::new(0.0, 0.0, -3.0)));
    let (m, _) = at(500);
    assert!(close(m.translation(), Vec3::new(1.0, 0.0, 0.0)), "{}", m.translation());
    let (m, sp) = at(1000);
    assert!(close(m.translation(), Vec3::new(2.0, 0.0, 0.0)));
    // Halfway between the rotation's keys: 45° about z; the cubic spline's values blended: scale (1, 2, 1).
    let q = sp.rotation();
    assert!(q.angle_between(glam::Quat::from_rotation_z(std::f32::consts::FRAC_PI_4)) < 1e-4, "{q}");
    assert!(close(sp.scale(), Vec3::new(1.0, 2.0, 1.0)), "{}", sp.scale());
    let (m, _) = at(1500);
    assert!(close(m.translation(), Vec3::new(2.0, 1.0, 0.0)), "{}", m.translation());
    // It loops: 2.5 s is 0.5 s again.
    let (m, _) = at(2500);
    assert!(close(m.translation(), Vec3::new(1.0, 0.0, 0.0)), "{}", m.translation());
    // An animation that does not exist, and one whose key times go backwards.
    let e = import_file(&mut u, &path, &ImportOptions { animation: Some(7), ..Default::default() }).unwrap_err();
    assert!(matches!(e, GltfError::BadAnimation { animation: 7, .. }), "{e}");
    let e = import(&triangle_asset(|j| {
        j.set(
            "animations",
            r#"[{"channels":[{"sampler":0,"target":{"node":0,"path":"translation"}}],
                "samplers":[{"input":1,"output":2}]}]"#,
        );
        j.set("accessors/1", r#"{"bufferView":0,"componentType":5126,"count":3,"type":"SCALAR","min":[0],"max":[1]}"#);
        j.set("accessors/2", r#"{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}"#);
    }));
    assert!(e.is_ok(), "not asked for, not read");
    let mut v = VirtualUniverse::new();
    let bytes = triangle_asset(|j| {
        j.set(
            "animations",
            r#"[{"channels":[{"sampler":0,"target":{"node":0,"path":"translation"}}],
                "samplers":[{"input":1,"output":2}]}]"#,
        );
        // Key times 1, 0, 0 (the triangle's second corner read as floats): not increasing.
        j.set(
            "accessors/1",
            r#"{"bufferView":0,"byteOffset":12,"componentType":5126,"count":3,"type":"SCALAR","min":[0],"max":[1]}"#,
        );
        j.set("accessors/2", r#"{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}"#);
    });
    let e = import_slice(&mut v, &bytes, None, &ImportOptions { animation: Some(0), ..Default::default() });
    assert!(matches!(e, Err(GltfError::BadAnimation { animation: 0, .. })), "{:?}", e.err());
    assert_eq!(v.node_count(), 0);
}

/// A GLB of one triangle with one morph target (z + 2), mesh weight 0.5, and an animation of its weight from 0 to
/// 1 over a second; `tamper` edits the JSON first.
fn morph_glb(tamper: impl Fn(&mut String)) -> Vec<u8> {
    let mut bin = Vec::new();
    for f in [
        0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.0, 0.0, 1.0, 0.0, 1.0,
    ] {
        bin.extend_from_slice(&f.to_le_bytes());
    }
    let mut json = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
        "meshes":[{"primitives":[{"attributes":{"POSITION":0},"targets":[{"POSITION":1}]}],"weights":[0.5]}],
        "buffers":[{"byteLength":88}],
        "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":72},{"buffer":0,"byteOffset":72,"byteLength":16}],
        "accessors":[
          {"bufferView":0,"byteOffset":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
          {"bufferView":0,"byteOffset":36,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,2],"max":[0,0,2]},
          {"bufferView":1,"byteOffset":0,"componentType":5126,"count":2,"type":"SCALAR","min":[0],"max":[1]},
          {"bufferView":1,"byteOffset":8,"componentType":5126,"count":2,"type":"SCALAR"}],
        "animations":[{"channels":[{"sampler":0,"target":{"node":0,"path":"weights"}}],
          "samplers":[{"input":2,"output":3}]}]}"#
        .to_string();
    tamper(&mut json);
    while !json.len().is_multiple_of(4) {
        json.push(' ');
    }
    let mut glb = b"glTF".to_vec();
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
    glb.extend_from_slice(&(json.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"JSON");
    glb.extend_from_slice(json.as_bytes());
    glb.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"BIN\0");
    glb.extend_from_slice(&bin);
    glb
}

#[test]
fn morph_targets_become_a_morph_and_their_weight_channel_animates_it() {
    let mut u = VirtualUniverse::new();
    let options = ImportOptions { animation: Some(0), ..Default::default() };
    let s = import_slice(&mut u, &morph_glb(|_| {}), None, &options).unwrap();
    assert!(!s.warnings.iter().any(|w| w.contains("morph")), "{:?}", s.warnings);
    let tg = s.nodes[0].unwrap();
    let morph = u.children(tg).unwrap()[0];
    let NodeKind::Morph(m) = u.node_kind(morph).unwrap() else { panic!("not a Morph") };
    assert_eq!(m.geometries.len(), 2);
    assert_eq!(m.weights, vec![0.5, 0.5], "the mesh's weight 0.5: base 0.5, target 0.5");
    let z = |u: &VirtualUniverse| u.blended_geometry(morph).unwrap().data().coordinate(1).z;
    assert!((z(&u) - 1.0).abs() < 1e-6);
    // The animation's weight runs 0 → 1 over a second.
    u.add_branch_graph(u.default_locale(), s.root).unwrap();
    assert_eq!(s.behaviors.len(), 1, "one weights path, no transform path");
    // Behaviors run where a view platform's activation volume meets their scheduling bounds.
    let view = u.new_branch_group();
    let vp = u.new_view_platform(ViewPlatform::default()).unwrap();
    u.add_child(view, vp).unwrap();
    u.add_branch_graph(u.default_locale(), view).unwrap();
    for _ in 0..2 {
        u.tick(0, &[]).unwrap();
    }
    assert!(z(&u).abs() < 1e-6, "at the start the base: {}", z(&u));
    u.tick(250, &[]).unwrap();
    assert!((z(&u) - 0.5).abs() < 1e-3, "at 0.25 s a quarter of the way: {}", z(&u));
    // Bad morph data is a typed error.
    let short = morph_glb(|j| {
        *j = j.replacen(r#""count":3,"type":"VEC3","min":[0,0,2]"#, r#""count":2,"type":"VEC3","min":[0,0,2]"#, 1)
    });
    let e = import_slice(&mut u, &short, None, &options).unwrap_err();
    assert!(matches!(e, GltfError::BadPrimitive { .. }), "{e}");
    let odd = morph_glb(|j| *j = j.replace(r#""count":2,"type":"SCALAR"}"#, r#""count":1,"type":"SCALAR"}"#));
    let e = import_slice(&mut u, &odd, None, &options).unwrap_err();
    assert!(matches!(e, GltfError::BadAnimation { .. }), "{e}");
}

#[test]
fn random_byte_mutations_of_a_seed_corpus_never_panic() {
    // A fuzz target over the importer: the hand-written assets (JSON) and their exports as .glb (binary chunks,
    // headers, lengths) are the seed corpus; each case flips bytes, overwrites a word with an extreme value,
    // truncates or repeats a run, from a fixed seed. Every case imports or is a typed error that adds nothing.
    let mut corpus: Vec<Vec<u8>> = Vec::new();
    for name in ["hierarchy.gltf", "interleaved_sparse.gltf", "modes.gltf", "materials.gltf", "animated.gltf"] {
        let text = std::fs::read(asset(name)).unwrap();
        let mut u = VirtualUniverse::new();
        let imported = import_slice(&mut u, &text, None, &ImportOptions::default()).unwrap();
        let (glb, _) = scenegraph::gltf::export_glb(&u, imported.root, &Default::default()).unwrap();
        corpus.push(text);
        corpus.push(glb);
    }
    let cases: usize = std::env::var("SCENEGRAPH_GLTF_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(3000);
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        // xorshift64*: a fixed, dependency-free stream.
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        state.wrapping_mul(0x2545_f491_4f6c_dd1d)
    };
    let (mut imported, mut refused) = (0usize, 0usize);
    for case in 0..cases {
        let mut bytes = corpus[case % corpus.len()].clone();
        for _ in 0..1 + next() % 4 {
            if bytes.is_empty() {
                break;
            }
            let at = (next() as usize) % bytes.len();
            match next() % 5 {
                0 => bytes[at] ^= 1 << (next() % 8),
                1 => {
                    let word = [0u32, u32::MAX, 0x7fff_ffff, 0x8000_0000, 4, 0x4e4f_534a][(next() % 6) as usize];
                    for (k, b) in word.to_le_bytes().into_iter().enumerate() {
                        if let Some(x) = bytes.get_mut(at + k) {
                            *x = b;
                        }
                    }
                }
                2 => bytes.truncate(at),
                3 => {
                    let end = (at + 1 + (next() as usize) % 64).min(bytes.len());
                    let run = bytes[at..end].to_vec();
                    bytes.splice(at..at, run);
                }
                _ => bytes[at] = b"{}[]\",:0-e9"[(next() % 11) as usize],
            }
        }
        let mut u = VirtualUniverse::new();
        match import_slice(&mut u, &bytes, None, &ImportOptions::default()) {
            Ok(_) => imported += 1,
            Err(_) => {
                refused += 1;
                assert_eq!(u.node_count(), 0, "case {case}: a refused import added nodes");
            }
        }
    }
    assert!(refused > cases / 10 && imported > 0, "{imported} imported, {refused} refused");
}

#[test]
fn a_glb_header_length_below_its_own_size_is_an_error() {
    // Found by the byte fuzzer: the `gltf` crate's reader subtracted 12 from this length unchecked.
    for length in [0u32, 11, u32::MAX] {
        let mut bytes = b"glTF".to_vec();
        bytes.extend_from_slice(&2u32.to_le_bytes());
        bytes.extend_from_slice(&length.to_le_bytes());
        bytes.extend_from_slice(&[0; 16]);
        let mut u = VirtualUniverse::new();
        match import_slice(&mut u, &bytes, None, &ImportOptions::default()) {
            Err(GltfError::Malformed(m)) => assert!(m.contains("length"), "{m}"),
            other => panic!("length {length}: {other:?}"),
        }
    }
}
