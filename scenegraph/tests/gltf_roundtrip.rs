//! glTF export, and import(export(scene)): the same world-space primitives, attributes and hierarchy for every
//! geometry kind; the exported JSON is valid glTF 2.0; what glTF cannot hold is reported.
#![cfg(feature = "gltf")]

use std::collections::HashMap;

use glam::{Vec3, Vec4};
use scenegraph::geometry::format::VertexFormat;
use scenegraph::gltf::{ExportOptions, Imported, export_glb, export_gltf, import_slice};
use scenegraph::*;

/// One drawn vertex: world position, local normal, colour, first texture coordinate.
type V = (Vec3, Option<Vec3>, Option<Vec4>, Option<Vec3>);

/// Every point, line and triangle below `top`, in depth-first shape order, as world-space vertices.
#[derive(Debug, Default)]
struct Drawn {
    points: Vec<V>,
    lines: Vec<[V; 2]>,
    triangles: Vec<[V; 3]>,
}

fn drawn(u: &VirtualUniverse, top: NodeId) -> Drawn {
    let mut out = Drawn::default();
    let mut stack = vec![top];
    while let Some(n) = stack.pop() {
        // A shape's geometries, or a Morph's blend.
        let geometries: Vec<GeometryArray> = match u.node_kind(n).unwrap() {
            NodeKind::Shape3D(s) => s.geometries.iter().map(|g| u.geometry(*g).unwrap().clone()).collect(),
            NodeKind::Morph(_) => vec![u.blended_geometry(n).unwrap()],
            _ => Vec::new(),
        };
        if !geometries.is_empty() {
            let m = u.local_to_vworld(n).unwrap();
            for g in &geometries {
                let d = g.data();
                let v = |i: u32| -> V {
                    let i = i as usize;
                    (m.transform_point3(d.coordinate(i)), d.normal(i), d.color(i), d.tex_coord(0, i))
                };
                g.for_each_point(|i| out.points.push(v(i)));
                g.for_each_line(|[a, b]| out.lines.push([v(a), v(b)]));
                g.for_each_triangle(|[a, b, c]| out.triangles.push([v(a), v(b), v(c)]));
            }
        }
        stack.extend(u.children(n).unwrap().iter().rev());
    }
    out
}

fn same_vertex(a: &V, b: &V) -> bool {
    let near3 = |x: Vec3, y: Vec3| (x - y).abs().max_element() <= 1e-6;
    near3(a.0, b.0)
        && match (a.1, b.1) {
            (Some(x), Some(y)) => near3(x, y),
            (None, None) => true,
            _ => false,
        }
        && match (a.2, b.2) {
            (Some(x), Some(y)) => (x - y).abs().max_element() <= 1e-6,
            (None, None) => true,
            _ => false,
        }
        && match (a.3, b.3) {
            (Some(x), Some(y)) => near3(x, y),
            (None, None) => true,
            _ => false,
        }
}

fn assert_same(a: &Drawn, b: &Drawn) {
    assert_eq!(a.points.len(), b.points.len(), "points");
    assert_eq!(a.lines.len(), b.lines.len(), "lines");
    assert_eq!(a.triangles.len(), b.triangles.len(), "triangles");
    for (i, (x, y)) in a.points.iter().zip(&b.points).enumerate() {
        assert!(same_vertex(x, y), "point {i}: {x:?} vs {y:?}");
    }
    for (i, (x, y)) in a.lines.iter().zip(&b.lines).enumerate() {
        assert!(x.iter().zip(y).all(|(p, q)| same_vertex(p, q)), "line {i}: {x:?} vs {y:?}");
    }
    for (i, (x, y)) in a.triangles.iter().zip(&b.triangles).enumerate() {
        assert!(x.iter().zip(y).all(|(p, q)| same_vertex(p, q)), "triangle {i}: {x:?} vs {y:?}");
    }
}

/// The tree of TransformGroups (with their matrices) and shapes per TransformGroup below `top`.
fn hierarchy(u: &VirtualUniverse, top: NodeId) -> String {
    let mut s = String::new();
    let mut stack = vec![(top, 0usize)];
    while let Some((n, depth)) = stack.pop() {
        let kind = u.node_kind(n).unwrap();
        let label = match kind {
            NodeKind::TransformGroup(t) => {
                let m = t.matrix().to_cols_array().map(|x| (x * 1e4).round() / 1e4 + 0.0);
                format!("TG {m:?}")
            }
            NodeKind::Shape3D(_) => "Shape".into(),
            other => other.name().into(),
        };
        // A multi-strip geometry comes back as one shape per strip (glTF has one strip per primitive): the
        // drawn primitives are compared by `assert_same`, the tree here records which groups hold shapes.
        if label == "Shape" && s.ends_with(&format!("{}Shapes\n", "  ".repeat(depth))) {
            continue;
        }
        let label = if label == "Shape" { "Shapes".to_owned() } else { label };
        s += &format!("{}{label}\n", "  ".repeat(depth));
        // Shapes first, as the importer orders them.
        let children = u.children(n).unwrap();
        let (mut shapes, groups): (Vec<NodeId>, Vec<NodeId>) =
            children.iter().partition(|&&c| matches!(u.node_kind(c).unwrap(), NodeKind::Shape3D(_)));
        shapes.extend(groups);
        stack.extend(shapes.into_iter().rev().map(|c| (c, depth + 1)));
    }
    s
}

fn square(z: f32) -> Vec<f32> {
    vec![0.0, 0.0, z, 1.0, 0.0, z, 1.0, 1.0, z, 0.0, 1.0, z]
}

/// A scene with every geometry kind, indexed and not, with normals, RGB and RGBA colours, texture coordinates,
/// an interleaved array, shared geometry and a two-level transform hierarchy.
fn every_kind(u: &mut VirtualUniverse) -> (NodeId, HashMap<NodeId, String>) {
    let rgb: Vec<f32> = (0..4).flat_map(|i| [0.1 * i as f32, 0.5, 1.0 - 0.2 * i as f32]).collect();
    let rgba: Vec<f32> = (0..4).flat_map(|i| [0.25 * i as f32, 0.3, 0.7, 0.2 + 0.2 * i as f32]).collect();
    let normals: Vec<f32> = (0..4).flat_map(|i| Vec3::new(0.1 * i as f32, 0.2, 1.0).normalize().to_array()).collect();
    let uv: Vec<f32> = (0..4).flat_map(|i| [0.3 * i as f32, 1.0 - 0.15 * i as f32]).collect();
    let mut geoms = vec![
        GeometryBuilder::new(Primitive::Points).coordinates(square(0.0)).colors3(rgb.clone()).build(),
        GeometryBuilder::new(Primitive::Points).coordinates(square(0.5)).indices(vec![3, 1]).build(),
        GeometryBuilder::new(Primitive::Lines).coordinates(square(1.0)).colors4(rgba.clone()).build(),
        GeometryBuilder::new(Primitive::Lines).coordinates(square(1.5)).indices(vec![0, 2, 1, 3, 3, 0]).build(),
        GeometryBuilder::new(Primitive::LineStrips(vec![4])).coordinates(square(2.0)).build(),
        GeometryBuilder::new(Primitive::LineStrips(vec![2, 2])).coordinates(square(2.5)).build(),
        GeometryBuilder::new(Primitive::LineStrips(vec![3, 2]))
            .coordinates(square(3.0))
            .indices(vec![0, 1, 2, 2, 3])
            .build(),
        GeometryBuilder::new(Primitive::Triangles)
            .coordinates(square(3.5)[..9].to_vec())
            .normals(normals[..9].to_vec())
            .build(),
        GeometryBuilder::new(Primitive::Triangles)
            .coordinates(square(4.0))
            .normals(normals.clone())
            .colors4(rgba.clone())
            .tex_coords2(uv.clone())
            .indices(vec![0, 1, 2, 0, 2, 3])
            .build(),
        GeometryBuilder::new(Primitive::Quads).coordinates(square(4.5)).tex_coords2(uv.clone()).build(),
        GeometryBuilder::new(Primitive::Quads).coordinates(square(5.0)).indices(vec![0, 1, 2, 3, 3, 2, 1, 0]).build(),
        GeometryBuilder::new(Primitive::TriangleStrips(vec![4])).coordinates(square(5.5)).colors3(rgb.clone()).build(),
        GeometryBuilder::new(Primitive::TriangleStrips(vec![3, 3]))
            .coordinates(square(6.0))
            .indices(vec![0, 1, 2, 2, 3, 0])
            .build(),
        GeometryBuilder::new(Primitive::TriangleFans(vec![4]))
            .coordinates(square(6.5))
            .normals(normals.clone())
            .build(),
        GeometryBuilder::new(Primitive::TriangleFans(vec![3, 4]))
            .coordinates(square(7.0))
            .indices(vec![0, 1, 2, 0, 1, 2, 3])
            .build(),
    ];
    // Interleaved, Java3D's T2F_C4F_N3F_V3F.
    let f = VertexFormat {
        normals: true,
        color: ColorFormat::Rgba,
        tex_coord_dim: 2,
        tex_coord_sets: 1,
        ..VertexFormat::COORDINATES
    };
    let mut inter = Vec::new();
    for i in 0..4 {
        inter.extend_from_slice(&uv[2 * i..2 * i + 2]);
        inter.extend_from_slice(&rgba[4 * i..4 * i + 4]);
        inter.extend_from_slice(&normals[3 * i..3 * i + 3]);
        inter.extend_from_slice(&square(7.5)[3 * i..3 * i + 3]);
    }
    geoms.push(GeometryBuilder::new(Primitive::Quads).interleaved(f, inter).build());
    let ids: Vec<GeometryId> = geoms.into_iter().map(|g| u.add_geometry(g.unwrap())).collect();
    let lit = u.add_appearance(Appearance::new().with_material(scenegraph::gltf::material::pbr_to_phong(
        Vec3::new(0.8, 0.4, 0.2),
        0.5,
        0.6,
        Vec3::new(0.0, 0.1, 0.0),
    )));
    let glass = u.add_appearance(
        Appearance::new()
            .with_material(Material::with_diffuse(Vec3::new(0.2, 0.9, 0.9)))
            .with_transparency(TransparencyAttributes { mode: TransparencyMode::Blended, transparency: 0.5 })
            .with_polygon(PolygonAttributes { cull_face: CullFace::None, ..Default::default() }),
    );
    let root = u.new_branch_group();
    let a = u.new_transform_group(
        Transform3D::from_scale_rotation_translation(
            Vec3::new(1.5, 2.0, 0.5),
            glam::Quat::from_rotation_x(0.7) * glam::Quat::from_rotation_y(-0.3),
            Vec3::new(10.0, -3.0, 2.5),
        )
        .unwrap(),
    );
    u.add_child(root, a).unwrap();
    for (i, &g) in ids.iter().enumerate() {
        let s = u.new_shape(&[g], Some(if i % 2 == 0 { lit } else { glass })).unwrap();
        u.add_child(a, s).unwrap();
    }
    // Two nodes drawing the same shapes: one mesh, reused.
    let b = u.new_transform_group(Transform3D::from_translation(Vec3::new(0.0, 4.0, 0.0)).unwrap());
    let c = u.new_transform_group(Transform3D::rot_z(1.0));
    for tg in [b, c] {
        let s = u.new_shape(&[ids[8]], Some(lit)).unwrap();
        u.add_child(tg, s).unwrap();
        u.add_child(a, tg).unwrap();
    }
    let names = HashMap::from([(a, "a".to_owned()), (b, "b".to_owned()), (c, "c".to_owned())]);
    (root, names)
}

fn reimport(u: &mut VirtualUniverse, bytes: &[u8]) -> Imported {
    import_slice(u, bytes, None, &Default::default()).unwrap_or_else(|e| panic!("re-import: {e}"))
}

fn json_of_glb(glb: &[u8]) -> ::gltf::json::Root {
    let g = ::gltf::binary::Glb::from_slice(glb).unwrap();
    ::gltf::json::deserialize::from_slice(&g.json).unwrap()
}

/// The checks a glTF validator makes that the `gltf` crate's own validation (run by the import) leaves out.
fn assert_valid_layout(root: &::gltf::json::Root, bin_len: usize) {
    assert_eq!(root.asset.version, "2.0");
    assert_eq!(root.buffers.len(), 1);
    let byte_length = root.buffers[0].byte_length.0 as usize;
    assert_eq!(byte_length % 4, 0, "buffer byteLength aligned to 4");
    assert!(bin_len >= byte_length);
    for v in &root.buffer_views {
        let offset = v.byte_offset.map_or(0, |o| o.0 as usize);
        assert_eq!(offset % 4, 0, "view offsets aligned to 4");
        assert!(offset + v.byte_length.0 as usize <= byte_length);
    }
    for mesh in &root.meshes {
        for p in &mesh.primitives {
            for (semantic, a) in &p.attributes {
                let acc = &root.accessors[a.value()];
                let view = &root.buffer_views[acc.buffer_view.unwrap().value()];
                assert_eq!(
                    view.target,
                    Some(::gltf::json::validation::Checked::Valid(::gltf::json::buffer::Target::ArrayBuffer))
                );
                if *semantic == ::gltf::json::validation::Checked::Valid(::gltf::json::mesh::Semantic::Positions) {
                    assert!(acc.min.is_some() && acc.max.is_some(), "POSITION min/max");
                }
            }
            if let Some(i) = p.indices {
                let view = &root.buffer_views[root.accessors[i.value()].buffer_view.unwrap().value()];
                assert_eq!(
                    view.target,
                    Some(::gltf::json::validation::Checked::Valid(::gltf::json::buffer::Target::ElementArrayBuffer))
                );
            }
        }
    }
}

#[test]
fn every_geometry_kind_survives_a_glb_round_trip() {
    let mut u = VirtualUniverse::new();
    let (root, names) = every_kind(&mut u);
    let (glb, report) = export_glb(&u, root, &ExportOptions { names }).unwrap();
    assert!(report.is_lossless(), "{report:?}");
    let json = json_of_glb(&glb);
    assert_valid_layout(&json, ::gltf::binary::Glb::from_slice(&glb).unwrap().bin.unwrap().len());
    // Nodes b and c draw the same shape: one mesh.
    let mesh_of = |name: &str| json.nodes.iter().find(|n| n.name.as_deref() == Some(name)).unwrap().mesh;
    assert_eq!(mesh_of("b"), mesh_of("c"));
    assert_ne!(mesh_of("a"), mesh_of("b"));
    let back = reimport(&mut u, &glb);
    assert_same(&drawn(&u, root), &drawn(&u, back.root));
    assert_eq!(hierarchy(&u, root), hierarchy(&u, back.root));
    // The reused mesh is shared geometry again, and the original's geometry kinds come back.
    let shape_geometry = |tg: NodeId| match u.node_kind(u.children(tg).unwrap()[0]).unwrap() {
        NodeKind::Shape3D(s) => s.geometries[0],
        _ => panic!(),
    };
    assert_eq!(shape_geometry(back.nodes_by_name["b"]), shape_geometry(back.nodes_by_name["c"]));
    let classes: Vec<&str> = u
        .children(back.nodes_by_name["a"])
        .unwrap()
        .iter()
        .filter_map(|&s| match u.node_kind(s).unwrap() {
            NodeKind::Shape3D(s) => Some(u.geometry(s.geometries[0]).unwrap().java3d_class()),
            _ => None,
        })
        .collect();
    for want in [
        "PointArray",
        "IndexedPointArray",
        "LineArray",
        "IndexedLineArray",
        "LineStripArray",
        "IndexedLineStripArray",
        "TriangleArray",
        "IndexedTriangleArray",
        "TriangleStripArray",
        "IndexedTriangleStripArray",
        "TriangleFanArray",
        "IndexedTriangleFanArray",
    ] {
        assert!(classes.contains(&want), "{want} missing from {classes:?}");
    }
    // The material maps back.
    let m = |tg: NodeId| match u.node_kind(u.children(tg).unwrap()[0]).unwrap() {
        NodeKind::Shape3D(s) => u.appearance(s.appearance.unwrap()).unwrap().material.unwrap(),
        _ => panic!(),
    };
    let (orig, copy) = (m(u.children(root).unwrap()[0]), m(back.nodes_by_name["a"]));
    assert_eq!(orig.diffuse, copy.diffuse);
    assert_eq!(orig.emissive, copy.emissive);
    assert!((orig.specular - copy.specular).abs().max_element() < 1e-5);
    assert!((orig.shininess - copy.shininess).abs() < 1e-3);
}

#[test]
fn the_json_form_round_trips_too_and_twice_is_stable() {
    let mut u = VirtualUniverse::new();
    let (root, names) = every_kind(&mut u);
    let (text, report) = export_gltf(&u, root, &ExportOptions { names }).unwrap();
    assert!(report.is_lossless(), "{report:?}");
    assert!(text.contains("data:application/octet-stream;base64,"));
    let back = reimport(&mut u, text.as_bytes());
    assert_same(&drawn(&u, root), &drawn(&u, back.root));
    // Export the import again (names from the import): the same file.
    let names: HashMap<NodeId, String> = back.nodes_by_name.iter().map(|(k, &v)| (v, k.clone())).collect();
    let (again, _) = export_gltf(&u, back.root, &ExportOptions { names }).unwrap();
    let twice = reimport(&mut u, again.as_bytes());
    assert_same(&drawn(&u, root), &drawn(&u, twice.root));
    assert_eq!(hierarchy(&u, back.root), hierarchy(&u, twice.root));
}

#[test]
fn hand_written_assets_survive_export() {
    for name in ["hierarchy.gltf", "interleaved_sparse.gltf", "modes.gltf", "materials.gltf"] {
        let mut u = VirtualUniverse::new();
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/assets/gltf").join(name);
        let first = scenegraph::gltf::import_file(&mut u, &path, &Default::default()).unwrap();
        let names: HashMap<NodeId, String> = first.nodes_by_name.iter().map(|(k, &v)| (v, k.clone())).collect();
        let (glb, report) = export_glb(&u, first.root, &ExportOptions { names }).unwrap();
        let back = reimport(&mut u, &glb);
        assert_same(&drawn(&u, first.root), &drawn(&u, back.root));
        if name == "materials.gltf" {
            // The alpha modes, double-sidedness, texture and its transform come back.
            let app = |s: &Imported, n: &str| {
                let shape = u.children(s.nodes_by_name[n]).unwrap()[0];
                match u.node_kind(shape).unwrap() {
                    NodeKind::Shape3D(sh) => u.appearance(sh.appearance.unwrap()).unwrap().clone(),
                    _ => panic!(),
                }
            };
            for n in ["masked", "blended"] {
                let (a, b) = (app(&first, n), app(&back, n));
                assert_eq!(a.rendering, b.rendering, "{n}");
                assert_eq!(a.transparency, b.transparency, "{n}");
                assert_eq!(a.polygon, b.polygon, "{n}");
                assert_eq!(
                    a.texture.as_deref().map(|t| t.image().clone()),
                    b.texture.as_deref().map(|t| t.image().clone())
                );
                let (ta, tb) = (a.texture_attributes.unwrap_or_default(), b.texture_attributes.unwrap_or_default());
                assert!(ta.transform.abs_diff_eq(tb.transform, 1e-6), "{n}: {} vs {}", ta.transform, tb.transform);
            }
            // Lights keep kind, colour and where they are; the camera its view and place.
            assert!(report.is_lossless(), "{report:?}");
            assert_eq!(back.views.len(), 1);
            let (va, vb) = (u.view(first.views[0]).unwrap().clone(), u.view(back.views[0]).unwrap().clone());
            assert!((va.field_of_view - vb.field_of_view).abs() < 1e-6);
            assert_eq!(
                (va.front_clip_distance, va.back_clip_distance),
                (vb.front_clip_distance, vb.back_clip_distance)
            );
            assert!(u.view_matrix(first.views[0]).unwrap().abs_diff_eq(u.view_matrix(back.views[0]).unwrap(), 1e-6));
            assert!(back.nodes_by_name.contains_key("sun") && back.nodes_by_name.contains_key("bulb"));
            let light_at = |s: &Imported, n: &str| {
                let l = u.children(s.nodes_by_name[n]).unwrap()[0];
                (u.node_kind(l).unwrap().clone(), u.local_to_vworld(l).unwrap())
            };
            for n in ["sun", "bulb", "spot"] {
                let ((ka, ma), (kb, mb)) = (light_at(&first, n), light_at(&back, n));
                assert_eq!(ka, kb, "{n}");
                assert!(ma.abs_diff_eq(mb, 1e-6), "{n}");
            }
        } else {
            assert!(report.is_lossless(), "{name}: {report:?}");
        }
    }
}

#[test]
fn what_gltf_cannot_hold_is_reported() {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let g = u.add_geometry(color_cube(1.0));
    let bg = u.new_background(Background::color(Vec3::ONE)).unwrap();
    let fog = u.new_fog(Fog::linear(Vec3::ONE, 1.0, 10.0)).unwrap();
    let ambient = u.new_light(Light::ambient(Vec3::splat(0.2))).unwrap();
    let point = u.new_light(Light::point(Vec3::ONE, Vec3::new(1.0, 2.0, 3.0))).unwrap();
    let switch = u.new_switch(WhichChild::Mask(vec![true, false]));
    let (on, off) = (u.new_shape(&[g], None).unwrap(), u.new_shape(&[g], None).unwrap());
    u.add_child(switch, on).unwrap();
    u.add_child(switch, off).unwrap();
    let vp = u.new_view_platform(ViewPlatform::default()).unwrap();
    for n in [bg, fog, ambient, point, switch, vp] {
        u.add_child(root, n).unwrap();
    }
    let (glb, report) = export_glb(&u, root, &ExportOptions::default()).unwrap();
    let skipped: Vec<(NodeId, &str)> = report.skipped.iter().map(|s| (s.node, s.kind)).collect();
    for want in [(bg, "Background"), (fog, "Fog"), (ambient, "AmbientLight"), (off, "Shape3D"), (vp, "ViewPlatform")] {
        // (The ViewPlatform has no View looking through it: no camera to write.)
        assert!(skipped.contains(&want), "{want:?} not in {skipped:?}");
    }
    assert!(!skipped.iter().any(|(n, _)| *n == on || *n == point || *n == switch), "{report:?}");
    // The point light's attenuation (Java3D's default, none) is not glTF's inverse square: said so.
    assert!(report.approximations.iter().any(|a| a.contains("attenuation")), "{report:?}");
    let back = reimport(&mut u, &glb);
    let lights: Vec<Instance> = {
        u.add_branch_graph(u.default_locale(), back.root).unwrap();
        u.instances().into_iter().filter(|i| i.leaf == LeafKind::Light).collect()
    };
    assert_eq!(lights.len(), 1);
    assert!((lights[0].local_to_vworld.transform_point3(Vec3::ZERO) - Vec3::new(1.0, 2.0, 3.0)).length() < 1e-6);
    let shapes = u.instances().into_iter().filter(|i| i.leaf == LeafKind::Shape).count();
    assert_eq!(shapes, 1, "only the selected child of the Switch");
}

#[test]
fn links_are_written_as_copies_sharing_one_mesh() {
    let mut u = VirtualUniverse::new();
    let shared = u.new_shared_group();
    let g = u.add_geometry(color_cube(0.5));
    let look = u.add_appearance(Appearance::new().with_material(Material::default()));
    let s = u.new_shape(&[g], Some(look)).unwrap();
    let holder = u.new_transform_group(Transform3D::from_translation(Vec3::X).unwrap());
    u.add_child(holder, s).unwrap();
    u.add_child(shared, holder).unwrap();
    let root = u.new_branch_group();
    for x in [0.0, 5.0] {
        let tg = u.new_transform_group(Transform3D::from_translation(Vec3::new(0.0, x, 0.0)).unwrap());
        let link = u.new_link(Some(shared)).unwrap();
        u.add_child(tg, link).unwrap();
        u.add_child(root, tg).unwrap();
    }
    let (glb, report) = export_glb(&u, root, &ExportOptions::default()).unwrap();
    assert!(report.is_lossless(), "{report:?}");
    let json = json_of_glb(&glb);
    let meshes: Vec<_> = json.nodes.iter().filter_map(|n| n.mesh).collect();
    assert_eq!(meshes.len(), 2);
    assert_eq!(meshes[0], meshes[1]);
    assert_eq!(json.meshes.len(), 1);
    let mut v = VirtualUniverse::new();
    let back = reimport(&mut v, &glb);
    v.add_branch_graph(v.default_locale(), back.root).unwrap();
    let mut at: Vec<Vec3> = v
        .instances()
        .into_iter()
        .filter(|i| i.leaf == LeafKind::Shape)
        .map(|i| i.local_to_vworld.transform_point3(Vec3::ZERO))
        .collect();
    at.sort_by(|a, b| a.y.total_cmp(&b.y));
    assert_eq!(at, vec![Vec3::new(1.0, 0.0, 0.0), Vec3::new(1.0, 5.0, 0.0)]);
}

#[test]
fn files_by_extension() {
    let mut u = VirtualUniverse::new();
    let (root, names) = every_kind(&mut u);
    let dir = std::env::temp_dir().join(format!("scenegraph-gltf-files-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["scene.glb", "scene.gltf"] {
        let path = dir.join(name);
        let report = scenegraph::gltf::export_file(&u, root, &path, &ExportOptions { names: names.clone() }).unwrap();
        assert!(report.is_lossless(), "{report:?}");
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(bytes.starts_with(b"glTF"), name.ends_with(".glb"), "{name}");
        let back = scenegraph::gltf::import_file(&mut u, &path, &Default::default()).unwrap();
        assert_same(&drawn(&u, root), &drawn(&u, back.root));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn morphs_keep_their_targets_and_ordered_groups_are_written_approximately() {
    let mut u = VirtualUniverse::new();
    let a = u.add_geometry(
        GeometryBuilder::new(Primitive::Triangles).coordinates(square(0.0)[..9].to_vec()).build().unwrap(),
    );
    let b = u.add_geometry(
        GeometryBuilder::new(Primitive::Triangles).coordinates(square(2.0)[..9].to_vec()).build().unwrap(),
    );
    let look = u.add_appearance(Appearance::new().with_material(Material::default()));
    let morph = u.new_morph(&[a, b], &[0.25, 0.75], Some(look)).unwrap();
    let ordered = u.new_ordered_group();
    u.add_child(ordered, morph).unwrap();
    let root = u.new_branch_group();
    u.add_child(root, ordered).unwrap();
    let (glb, report) = export_glb(&u, root, &ExportOptions::default()).unwrap();
    assert!(report.skipped.is_empty(), "{report:?}");
    assert!(!report.approximations.iter().any(|a| a.starts_with("Morph")), "{report:?}");
    assert!(report.approximations.iter().any(|a| a.starts_with("OrderedGroup")), "{report:?}");
    // A mesh with one morph target comes back as a Morph of the same two geometries and weights: z = 0.25·0 +
    // 0.75·2 now, and any other weights later.
    let back = reimport(&mut u, &glb);
    let d = drawn(&u, back.root);
    assert_eq!(d.triangles.len(), 1);
    assert!(d.triangles[0].iter().all(|v| (v.0.z - 1.5).abs() < 1e-6), "{:?}", d.triangles);
    let mut found = None;
    let mut stack = vec![back.root];
    while let Some(n) = stack.pop() {
        if let NodeKind::Morph(m) = u.node_kind(n).unwrap() {
            found = Some((n, m.geometries.clone(), m.weights.clone()));
        }
        stack.extend(u.children(n).unwrap());
    }
    let (node, geometries, weights) = found.expect("a Morph");
    assert_eq!(geometries.len(), 2);
    assert!((weights[0] - 0.25).abs() < 1e-6 && (weights[1] - 0.75).abs() < 1e-6, "{weights:?}");
    let z = |g: GeometryId| u.geometry(g).unwrap().data().coordinate(0).z;
    assert!((z(geometries[0]) - 0.0).abs() < 1e-6 && (z(geometries[1]) - 2.0).abs() < 1e-6);
    u.set_morph_weights(node, &[1.0, 0.0]).unwrap();
    assert!(drawn(&u, back.root).triangles[0].iter().all(|v| v.0.z.abs() < 1e-6));
}

/// The Khronos glTF-Validator (npm `gltf-validator`, run by `scripts/gltf_validate.js` under node) finds no error
/// and no warning in the exports: every geometry kind (GLB and JSON with embedded buffers), the hand-written assets
/// (hierarchy, all modes, materials with a texture, lights and a camera) written back, and a Morph in an
/// OrderedGroup. Runs where node finds the validator (`scripts/validate_gltf.sh` installs it and sets `NODE_PATH`);
/// elsewhere it says so and checks nothing more.
#[test]
fn exports_pass_the_khronos_validator() {
    let dir = std::env::temp_dir().join(format!("gltf-validate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut files = Vec::new();
    let mut write = |name: &str, bytes: &[u8]| {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        files.push(p);
    };
    let mut u = VirtualUniverse::new();
    let (root, names) = every_kind(&mut u);
    let options = ExportOptions { names };
    write("every_kind.glb", &export_glb(&u, root, &options).unwrap().0);
    write("every_kind.gltf", export_gltf(&u, root, &options).unwrap().0.as_bytes());
    for name in ["hierarchy.gltf", "interleaved_sparse.gltf", "modes.gltf", "materials.gltf"] {
        let mut u = VirtualUniverse::new();
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/assets/gltf").join(name);
        let first = scenegraph::gltf::import_file(&mut u, &path, &Default::default()).unwrap();
        let names: HashMap<NodeId, String> = first.nodes_by_name.iter().map(|(k, &v)| (v, k.clone())).collect();
        let glb = export_glb(&u, first.root, &ExportOptions { names }).unwrap().0;
        write(&format!("{}.glb", name.trim_end_matches(".gltf")), &glb);
    }
    let mut u = VirtualUniverse::new();
    let a = u.add_geometry(
        GeometryBuilder::new(Primitive::Triangles).coordinates(square(0.0)[..9].to_vec()).build().unwrap(),
    );
    let b = u.add_geometry(
        GeometryBuilder::new(Primitive::Triangles).coordinates(square(2.0)[..9].to_vec()).build().unwrap(),
    );
    let morph = u.new_morph(&[a, b], &[0.25, 0.75], None).unwrap();
    let ordered = u.new_ordered_group();
    u.add_child(ordered, morph).unwrap();
    let root = u.new_branch_group();
    u.add_child(root, ordered).unwrap();
    write("morph.glb", &export_glb(&u, root, &ExportOptions::default()).unwrap().0);
    let mut u = VirtualUniverse::new();
    let root = animated_scene(&mut u);
    write("animated.glb", &export_glb(&u, root, &ExportOptions::default()).unwrap().0);

    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/gltf_validate.js");
    let out = match std::process::Command::new("node").arg(&script).args(&files).output() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("glTF-Validator not run: node not found ({e}); scripts/validate_gltf.sh installs both");
            return;
        }
    };
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() && stderr.contains("Cannot find module") {
        eprintln!("glTF-Validator not run: the npm package gltf-validator is not installed (scripts/validate_gltf.sh)");
        return;
    }
    assert!(out.status.success(), "the validator failed: {stderr}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), files.len(), "one report a file: {stdout}");
    for line in lines {
        assert!(line.contains(r#""errors":0,"warnings":0,"#), "the validator reports problems: {line}");
    }
    eprintln!("glTF-Validator: {} exports, 0 errors, 0 warnings", files.len());
    std::fs::remove_dir_all(&dir).ok();
}

/// A live universe of `root` with a view platform, so that behaviors run, ticked twice at `ms`.
fn run_at(u: &mut VirtualUniverse, ms: i64) {
    u.tick(ms, &[]).unwrap();
    u.tick(ms, &[]).unwrap();
}

fn with_view(u: &mut VirtualUniverse, root: NodeId) {
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let view = u.new_branch_group();
    let vp = u.new_view_platform(ViewPlatform::default()).unwrap();
    u.add_child(view, vp).unwrap();
    u.add_branch_graph(u.default_locale(), view).unwrap();
}

fn first_shape(u: &VirtualUniverse, top: NodeId) -> NodeId {
    let mut stack = vec![top];
    while let Some(n) = stack.pop() {
        if matches!(u.node_kind(n).unwrap(), NodeKind::Shape3D(_)) {
            return n;
        }
        stack.extend(u.children(n).unwrap());
    }
    panic!("no shape")
}

/// Two cubes: one moved out and back (and scaled) by a path over 2 s, one spun by a RotationInterpolator over 4 s,
/// both looping.
fn animated_scene(u: &mut VirtualUniverse) -> NodeId {
    use glam::Quat;
    use scenegraph::interpolate::{Alpha, RotPosScalePathInterpolator, RotationBlend, RotationInterpolator};
    let root = u.new_branch_group();
    // A path moving a cube out and back, and a turntable spinning another, both looping.
    let (mover, spinner) = (u.new_transform_group(Transform3D::IDENTITY), u.new_transform_group(Transform3D::IDENTITY));
    for tg in [mover, spinner] {
        u.set_capability(tg, Capability::AllowTransformWrite).unwrap();
        let cube = u.add_geometry(color_cube(0.25));
        let s = u.new_shape(&[cube], None).unwrap();
        u.add_child(tg, s).unwrap();
        u.add_child(root, tg).unwrap();
    }
    let path = RotPosScalePathInterpolator::trs_path(
        Alpha::new(-1, 2000).unwrap(),
        mover,
        Transform3D::IDENTITY,
        vec![0.0, 0.5, 1.0],
        vec![Vec3::ZERO, Vec3::new(2.0, 0.0, 0.0), Vec3::ZERO],
        vec![Quat::IDENTITY; 3],
        vec![Vec3::ONE, Vec3::splat(2.0), Vec3::ONE],
        RotationBlend::Slerp,
    )
    .unwrap();
    let spin =
        RotationInterpolator::new(Alpha::new(-1, 4000).unwrap(), spinner, Transform3D::IDENTITY, 0.0, 6.0).unwrap();
    let everywhere: Bounds = BoundingSphere::new(Vec3::ZERO, 1e6).unwrap().into();
    for b in
        [u.new_behavior(Box::new(path), Some(everywhere.clone())), u.new_behavior(Box::new(spin), Some(everywhere))]
    {
        let b = b.unwrap();
        u.add_child(root, b).unwrap();
    }
    root
}

#[test]
fn interpolators_are_written_as_an_animation_and_come_back() {
    let mut u = VirtualUniverse::new();
    let root = animated_scene(&mut u);
    let (glb, report) = export_glb(&u, root, &ExportOptions::default()).unwrap();
    assert!(!report.skipped.iter().any(|s| s.kind == "Behavior"), "{report:?}");
    let json = json_of_glb(&glb);
    assert_eq!(json.animations.len(), 1);
    assert_eq!(json.animations[0].channels.len(), 6, "translation, rotation and scale of two nodes");
    let mut v = VirtualUniverse::new();
    let options = scenegraph::gltf::ImportOptions { animation: Some(0), ..Default::default() };
    let back = import_slice(&mut v, &glb, None, &options).unwrap();
    assert_eq!(back.behaviors.len(), 2);
    let shapes = |u: &VirtualUniverse, r: NodeId| {
        let s = first_shape(u, r);
        let others: Vec<NodeId> = {
            let mut out = Vec::new();
            let mut stack = vec![r];
            while let Some(n) = stack.pop() {
                if matches!(u.node_kind(n).unwrap(), NodeKind::Shape3D(_)) && n != s {
                    out.push(n);
                }
                stack.extend(u.children(n).unwrap());
            }
            out
        };
        [s, others[0]]
    };
    let ours = shapes(&u, root);
    with_view(&mut u, root);
    let theirs = shapes(&v, back.root);
    with_view(&mut v, back.root);
    for ms in [0, 300, 500, 1000, 1700, 2500, 3900] {
        run_at(&mut u, ms);
        run_at(&mut v, ms);
        for (a, b) in ours.iter().zip(&theirs) {
            let (ma, mb) = (u.local_to_vworld(*a).unwrap(), v.local_to_vworld(*b).unwrap());
            let d = (ma - mb).to_cols_array().iter().map(|x| x.abs()).fold(0.0f32, f32::max);
            // Sampled at 30 a second and blended linearly: within a few hundredths of the original.
            assert!(d < 0.03, "at {ms} ms the transforms differ by {d}:\n{ma}\n{mb}");
        }
    }
}
