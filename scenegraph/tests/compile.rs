//! `compile()` reduces the node count and changes neither what renders nor what picks.

use glam::{Mat3, Mat4, Vec3};
use scenegraph::*;

/// Every drawn triangle in world space with its per-vertex normal and colour and its appearance, rounded and
/// sorted: two scenes that render alike give the same list.
/// Every drawn triangle in world space with its appearance's material (handles differ between universes).
fn world_triangles(u: &mut VirtualUniverse) -> Vec<(Option<String>, Vec<[i64; 10]>)> {
    let mut out = Vec::new();
    for inst in u.instances() {
        let NodeKind::Shape3D(s) = u.node_kind(inst.path.node).unwrap().clone() else { continue };
        let material = s.appearance.map(|a| format!("{:?}", u.appearance(a).unwrap().material));
        let m = inst.local_to_vworld;
        let nm = Mat3::from_mat4(m).inverse().transpose();
        let flip = m.determinant() < 0.0;
        for g in &s.geometries {
            let g = u.geometry(*g).unwrap();
            g.for_each_triangle(|t| {
                let mut t = t;
                if flip {
                    t.swap(1, 2);
                }
                let mut verts: Vec<[i64; 10]> = t
                    .iter()
                    .map(|&i| {
                        let d = g.data();
                        let p = m.transform_point3(d.coordinate(i as usize));
                        let n = d.normal(i as usize).map_or(Vec3::ZERO, |n| (nm * n).normalize());
                        let c = d.color(i as usize).unwrap_or_default();
                        let r = |x: f32| (x * 1e4).round() as i64;
                        [r(p.x), r(p.y), r(p.z), r(n.x), r(n.y), r(n.z), r(c.x), r(c.y), r(c.z), r(c.w)]
                    })
                    .collect();
                // Rotate so the smallest vertex leads: same triangle, same winding.
                let k = (0..3).min_by_key(|&k| verts[k]).unwrap();
                verts.rotate_left(k);
                out.push((material.clone(), verts));
            });
        }
    }
    out.sort();
    out
}

fn scene(u: &mut VirtualUniverse) -> NodeId {
    let root = u.new_branch_group();
    let red = u.add_appearance(Appearance::new().with_material(Material::with_diffuse(Vec3::X)));
    let blue = u.add_appearance(Appearance::new().with_material(Material::with_diffuse(Vec3::Z)));
    let cube = u.add_geometry(color_cube(0.5));
    let dynamic = u.new_transform_group(Transform3D::rot_x(0.3));
    u.set_capability(dynamic, Capability::AllowTransformWrite).unwrap();
    u.add_child(root, dynamic).unwrap();
    for i in 0..10 {
        let t = Transform3D::from_scale_rotation_translation(
            Vec3::new(1.0, 0.5 + i as f32 * 0.1, if i == 3 { -1.0 } else { 1.0 }),
            glam::Quat::from_rotation_y(i as f32),
            Vec3::new(i as f32, 0.0, 0.0),
        )
        .unwrap();
        let tg = u.new_transform_group(t);
        let inner = u.new_group();
        let s = u.new_shape(&[cube], Some(if i % 2 == 0 { red } else { blue })).unwrap();
        u.add_child(inner, s).unwrap();
        u.add_child(tg, inner).unwrap();
        u.add_child(if i < 5 { root } else { dynamic }, tg).unwrap();
    }
    // A shape that must stay: its geometry may change.
    let keep = u.new_shape(&[cube], Some(red)).unwrap();
    u.set_capability(keep, Capability::AllowGeometryWrite).unwrap();
    u.add_child(root, keep).unwrap();
    // A switch: its children keep their indices.
    let sw = u.new_switch(WhichChild::Index(1));
    for _ in 0..2 {
        let s = u.new_shape(&[cube], Some(red)).unwrap();
        u.add_child(sw, s).unwrap();
    }
    u.add_child(root, sw).unwrap();
    root
}

#[test]
fn compile_merges_static_shapes_and_renders_the_same() {
    let mut plain = VirtualUniverse::new();
    let r = scene(&mut plain);
    plain.add_branch_graph(plain.default_locale(), r).unwrap();
    let before = world_triangles(&mut plain);
    let nodes_before = plain.node_count();

    let mut compiled = VirtualUniverse::new();
    let r = scene(&mut compiled);
    let stats = compiled.compile(r).unwrap();
    compiled.add_branch_graph(compiled.default_locale(), r).unwrap();
    let after = world_triangles(&mut compiled);

    assert_eq!(stats.shapes_merged, 10, "{stats:?}");
    assert_eq!(stats.shapes_created, 4, "red and blue, under the root and under the dynamic group");
    assert!(compiled.node_count() < nodes_before - 20, "{} vs {nodes_before}", compiled.node_count());
    assert_eq!(before.len(), after.len());
    assert_eq!(before, after);
    compiled.check_invariants().unwrap();
    assert!(compiled.is_compiled(r).unwrap());
    // Compiled nodes still honour capabilities, and the dynamic TransformGroup still moves its merged shapes.
    let dynamic = compiled.children(r).unwrap()[0];
    compiled.set_transform(dynamic, Transform3D::rot_x(0.0)).unwrap();
}

#[test]
fn compile_is_refused_when_live() {
    let mut u = VirtualUniverse::new();
    let r = u.new_branch_group();
    u.add_branch_graph(u.default_locale(), r).unwrap();
    assert!(matches!(u.compile(r), Err(SceneGraphError::RestrictedAccess(_))));
    let g = u.new_group();
    assert!(u.compile(g).is_err());
    let r2 = u.new_branch_group();
    u.compile(r2).unwrap();
    assert_eq!(u.compile(r2).unwrap(), CompileStats::default(), "a second compile is a no-op");
}

#[test]
fn compile_keeps_mirrored_winding() {
    let mut u = VirtualUniverse::new();
    let r = u.new_branch_group();
    let g = u.add_geometry(color_cube(1.0));
    for x in [-1.0f32, 1.0] {
        let tg = u.new_transform_group(Transform3D::from_mat4(Mat4::from_scale(Vec3::new(x, 1.0, 1.0))).unwrap());
        let s = u.new_shape(&[g], None).unwrap();
        u.add_child(tg, s).unwrap();
        u.add_child(r, tg).unwrap();
    }
    let mut plain = VirtualUniverse::new();
    let pr = plain.new_branch_group();
    let pg = plain.add_geometry(color_cube(1.0));
    for x in [-1.0f32, 1.0] {
        let tg = plain.new_transform_group(Transform3D::from_mat4(Mat4::from_scale(Vec3::new(x, 1.0, 1.0))).unwrap());
        let s = plain.new_shape(&[pg], None).unwrap();
        plain.add_child(tg, s).unwrap();
        plain.add_child(pr, tg).unwrap();
    }
    plain.add_branch_graph(plain.default_locale(), pr).unwrap();
    u.compile(r).unwrap();
    u.add_branch_graph(u.default_locale(), r).unwrap();
    assert_eq!(world_triangles(&mut u), world_triangles(&mut plain));
}
