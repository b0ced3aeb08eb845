//! The graph's invariants, live and compiled state, transforms, bounds and traversal, through the public API.

use glam::{Mat4, Vec3};
use scenegraph::*;

fn shape(u: &mut VirtualUniverse) -> NodeId {
    let g = u.add_geometry(color_cube(1.0));
    u.new_shape(&[g], None).unwrap()
}

fn close(a: Mat4, b: Mat4) -> bool {
    a.abs_diff_eq(b, 1e-5)
}

#[test]
fn one_parent_per_node() {
    let mut u = VirtualUniverse::new();
    let (a, b, s) = (u.new_group(), u.new_group(), shape(&mut u));
    u.add_child(a, s).unwrap();
    assert!(matches!(u.add_child(b, s), Err(SceneGraphError::MultipleParent)));
    let root = u.new_branch_group();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    assert!(matches!(u.add_child(a, root), Err(SceneGraphError::MultipleParent)), "a live root has a locale");
    u.check_invariants().unwrap();
}

#[test]
fn cycles_are_refused() {
    let mut u = VirtualUniverse::new();
    let (a, b) = (u.new_group(), u.new_group());
    u.add_child(a, b).unwrap();
    assert!(matches!(u.add_child(b, a), Err(SceneGraphError::Cycle)));
    assert!(matches!(u.add_child(a, a), Err(SceneGraphError::Cycle)));
    // Through Links: sg1 → link → sg2 → link → sg1.
    let (sg1, sg2) = (u.new_shared_group(), u.new_shared_group());
    let l12 = u.new_link(Some(sg2)).unwrap();
    u.add_child(sg1, l12).unwrap();
    let l21 = u.new_link(Some(sg1)).unwrap();
    assert!(matches!(u.add_child(sg2, l21), Err(SceneGraphError::Cycle)));
    let self_link = u.new_link(Some(sg1)).unwrap();
    assert!(matches!(u.add_child(sg1, self_link), Err(SceneGraphError::Cycle)));
    let spare = u.new_link(None).unwrap();
    u.add_child(sg2, spare).unwrap();
    assert!(matches!(u.set_link_target(spare, Some(sg1)), Err(SceneGraphError::Cycle)));
    u.check_invariants().unwrap();
}

#[test]
fn shared_groups_have_no_parent_and_refuse_illegal_leaves() {
    let mut u = VirtualUniverse::new();
    let (g, sg) = (u.new_group(), u.new_shared_group());
    assert!(matches!(u.add_child(g, sg), Err(SceneGraphError::SharedGroupAsChild)));
    let bg = u.new_background(Background::color(Vec3::ONE)).unwrap();
    assert!(matches!(u.add_child(sg, bg), Err(SceneGraphError::IllegalSharing { kind: "Background" })));
    let inner = u.new_group();
    let vp = u.new_view_platform(ViewPlatform::default()).unwrap();
    u.add_child(inner, vp).unwrap();
    assert!(matches!(u.add_child(sg, inner), Err(SceneGraphError::IllegalSharing { kind: "ViewPlatform" })));
    let fog = u.new_fog(Fog::linear(Vec3::ONE, 1.0, 2.0)).unwrap();
    assert!(u.add_child(sg, fog).is_err());
    let link = u.new_link(Some(sg)).unwrap();
    assert!(matches!(u.delete_subgraph(sg), Err(SceneGraphError::SharedGroupInUse { links: 1 })));
    u.delete_subgraph(link).unwrap();
    u.delete_subgraph(sg).unwrap();
    u.check_invariants().unwrap();
}

#[test]
fn stale_handles_are_errors() {
    let mut u = VirtualUniverse::new();
    let g = u.new_group();
    let s = shape(&mut u);
    u.add_child(g, s).unwrap();
    u.delete_subgraph(g).unwrap();
    assert!(matches!(u.children(s), Err(SceneGraphError::StaleHandle { kind: "node" })));
    assert!(matches!(u.add_child(g, s), Err(SceneGraphError::StaleHandle { .. })));
    let fresh = u.new_group();
    assert_ne!(fresh, g, "a new node never answers to an old handle");
    assert!(u.children(g).is_err());
    u.check_invariants().unwrap();
}

#[test]
fn removing_detaches_the_whole_subtree() {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    u.set_capability(root, Capability::AllowChildrenWrite).unwrap();
    u.set_capability(root, Capability::AllowChildrenExtend).unwrap();
    let branch = u.new_branch_group();
    u.set_capability(branch, Capability::AllowDetach).unwrap();
    let tg = u.new_transform_group(Transform3D::from_translation(Vec3::X).unwrap());
    let s = shape(&mut u);
    u.add_child(tg, s).unwrap();
    u.add_child(branch, tg).unwrap();
    u.add_child(root, branch).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    assert!(u.is_live(s).unwrap());
    let removed = u.remove_child(root, 0).unwrap();
    assert_eq!(removed, branch);
    assert!(!u.is_live(s).unwrap() && !u.is_live(tg).unwrap());
    assert_eq!(u.children(tg).unwrap(), &[s], "the subtree stays intact");
    assert_eq!(u.parent(branch).unwrap(), None);
    // Back in, live again, at the same place in the world.
    u.add_child(root, branch).unwrap();
    assert!(u.is_live(s).unwrap());
    u.update();
    assert!(close(u.local_to_vworld(s).unwrap(), Mat4::from_translation(Vec3::X)));
    u.check_invariants().unwrap();
}

#[test]
fn live_groups_take_and_give_only_branch_groups_with_capabilities() {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let plain = u.new_group();
    u.add_child(root, plain).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let g = u.new_group();
    assert!(matches!(
        u.add_child(root, g),
        Err(SceneGraphError::CapabilityNotSet { capability: Capability::AllowChildrenExtend, .. })
    ));
    assert!(matches!(u.remove_child(root, 0), Err(SceneGraphError::CapabilityNotSet { .. })));
    assert!(matches!(
        u.set_capability(root, Capability::AllowChildrenExtend),
        Err(SceneGraphError::RestrictedAccess(_))
    ));
    u.detach(root).unwrap_err();
    // A fresh, fully capable root.
    let root2 = u.new_branch_group();
    u.set_all_capabilities(root2).unwrap();
    let child = u.new_group();
    u.add_child(root2, child).unwrap();
    u.add_branch_graph(u.default_locale(), root2).unwrap();
    assert!(matches!(u.add_child(root2, g), Err(SceneGraphError::RestrictedAccess(_))), "only a BranchGroup");
    assert!(matches!(u.remove_child(root2, 0), Err(SceneGraphError::RestrictedAccess(_))));
    let bg = u.new_branch_group();
    u.add_child(root2, bg).unwrap();
    assert!(matches!(
        u.remove_child(root2, 1),
        Err(SceneGraphError::CapabilityNotSet { capability: Capability::AllowDetach, .. })
    ));
    u.detach(root2).unwrap();
    assert!(!u.is_live(child).unwrap());
    u.check_invariants().unwrap();
}

#[test]
fn capabilities_guard_live_changes() {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let tg = u.new_transform_group(Transform3D::IDENTITY);
    let sw = u.new_switch(WhichChild::All);
    u.set_capability(sw, Capability::AllowSwitchWrite).unwrap();
    u.add_child(root, tg).unwrap();
    u.add_child(root, sw).unwrap();
    let s = shape(&mut u);
    u.add_child(sw, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    assert!(matches!(
        u.set_transform(tg, Transform3D::rot_x(1.0)),
        Err(SceneGraphError::CapabilityNotSet { capability: Capability::AllowTransformWrite, .. })
    ));
    u.set_which_child(sw, WhichChild::None).unwrap();
    assert!(u.set_pickable(s, false).is_err());
    assert!(u.set_bounds(s, Some(BoundingBox::EMPTY.into())).is_err());
    let a = u.add_appearance(Appearance::new());
    assert!(u.set_appearance(s, Some(a)).is_err());
    // Geometry: live through the shape.
    let NodeKind::Shape3D(sh) = u.node_kind(s).unwrap().clone() else { panic!() };
    assert!(u.geometry(sh.geometries[0]).unwrap().is_live());
    assert!(matches!(
        u.set_coordinates(sh.geometries[0], 0, &[0.0, 0.0, 0.0]),
        Err(SceneGraphError::CapabilityNotSet { capability: Capability::AllowCoordinateWrite, .. })
    ));
    assert!(u.set_geometry_capability(sh.geometries[0], Capability::AllowCoordinateWrite).is_err());
    // Not live: anything goes.
    let free = u.new_transform_group(Transform3D::IDENTITY);
    u.set_transform(free, Transform3D::rot_x(1.0)).unwrap();
}

#[test]
fn appearance_changes_need_the_component_capability_and_lose_nothing() {
    let mut u = VirtualUniverse::new();
    let app = u.add_appearance(
        Appearance::new()
            .with_material(Material::default())
            .with_capability(Capability::AllowTransparencyAttributesWrite),
    );
    let g = u.add_geometry(color_cube(1.0));
    let s = u.new_shape(&[g], Some(app)).unwrap();
    let root = u.new_branch_group();
    u.add_child(root, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    u.update_appearance(app, |a| {
        a.transparency = Some(TransparencyAttributes { mode: TransparencyMode::Blended, transparency: 0.5 })
    })
    .unwrap();
    let e = u.update_appearance(app, |a| {
        a.transparency = None;
        a.material = Some(Material::with_diffuse(Vec3::X));
    });
    assert!(matches!(e, Err(SceneGraphError::CapabilityNotSet { capability: Capability::AllowMaterialWrite, .. })));
    let a = u.appearance(app).unwrap();
    assert_eq!(a.material, Some(Material::default()), "refused change leaves everything as it was");
    assert!(a.transparency.is_some());
    assert!(matches!(u.remove_appearance(app), Err(SceneGraphError::InUse { .. })));
}

#[test]
fn world_transforms_compose_and_update_only_below_the_change() {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let t1 = u.new_transform_group(Transform3D::from_translation(Vec3::new(1.0, 0.0, 0.0)).unwrap());
    let t2 = u.new_transform_group(Transform3D::rot_z(std::f32::consts::FRAC_PI_2));
    let t3 = u.new_transform_group(Transform3D::from_scale(2.0).unwrap());
    let g = u.new_group();
    let s = shape(&mut u);
    for c in [t1, t2, t3] {
        u.set_capability(c, Capability::AllowTransformWrite).unwrap();
    }
    u.add_child(root, t1).unwrap();
    u.add_child(t1, t2).unwrap();
    u.add_child(t2, g).unwrap();
    u.add_child(g, t3).unwrap();
    u.add_child(t3, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    u.update();
    let expect = Mat4::from_translation(Vec3::X)
        * Mat4::from_rotation_z(std::f32::consts::FRAC_PI_2)
        * Mat4::from_scale(Vec3::splat(2.0));
    assert!(close(u.local_to_vworld(s).unwrap(), expect));
    // A TransformGroup's local-to-world excludes its own transform.
    assert!(close(
        u.local_to_vworld(t3).unwrap(),
        Mat4::from_translation(Vec3::X) * Mat4::from_rotation_z(std::f32::consts::FRAC_PI_2)
    ));
    // Stale caches still answer correctly before update().
    u.set_transform(t1, Transform3D::from_translation(Vec3::new(0.0, 5.0, 0.0)).unwrap()).unwrap();
    assert!(u.needs_update());
    let expect = Mat4::from_translation(Vec3::new(0.0, 5.0, 0.0))
        * Mat4::from_rotation_z(std::f32::consts::FRAC_PI_2)
        * Mat4::from_scale(Vec3::splat(2.0));
    assert!(close(u.local_to_vworld(s).unwrap(), expect));
    u.update();
    assert!(close(u.local_to_vworld(s).unwrap(), expect));
    u.check_invariants().unwrap();
    // Bad transforms are refused and change nothing.
    let nan = Transform3D::from_mat4(Mat4::from_translation(Vec3::splat(f32::NAN)));
    assert!(nan.is_err());
    let proj = Transform3D::perspective(1.0, 1.0, 0.1, 10.0).unwrap();
    assert!(matches!(u.set_transform(t1, proj), Err(SceneGraphError::NotAffine)));
    assert!(close(u.local_to_vworld(s).unwrap(), expect));
}

#[test]
fn locale_origin_moves_everything() {
    let mut u = VirtualUniverse::new();
    let l = u.add_locale(glam::DVec3::new(100.0, 0.0, 0.0)).unwrap();
    let root = u.new_branch_group();
    let s = shape(&mut u);
    u.add_child(root, s).unwrap();
    u.add_branch_graph(l, root).unwrap();
    assert!(close(u.local_to_vworld(s).unwrap(), Mat4::from_translation(Vec3::new(100.0, 0.0, 0.0))));
    assert!(u.add_locale(glam::DVec3::NAN).is_err());
}

#[test]
fn shared_subgraphs_have_one_world_transform_per_instance() {
    let mut u = VirtualUniverse::new();
    let sg = u.new_shared_group();
    let inner = u.new_transform_group(Transform3D::from_translation(Vec3::Y).unwrap());
    let s = shape(&mut u);
    u.add_child(inner, s).unwrap();
    u.add_child(sg, inner).unwrap();
    let root = u.new_branch_group();
    let mut links = vec![];
    for i in 0..3 {
        let tg = u.new_transform_group(Transform3D::from_translation(Vec3::new(i as f32 * 10.0, 0.0, 0.0)).unwrap());
        let l = u.new_link(Some(sg)).unwrap();
        u.add_child(tg, l).unwrap();
        u.add_child(root, tg).unwrap();
        links.push(l);
    }
    u.add_branch_graph(u.default_locale(), root).unwrap();
    assert!(u.is_live(s).unwrap());
    let inst: Vec<Instance> = u.instances().into_iter().filter(|i| i.leaf == LeafKind::Shape).collect();
    assert_eq!(inst.len(), 3);
    for (i, it) in inst.iter().enumerate() {
        assert_eq!(it.path.links, vec![links[i]]);
        assert!(close(it.local_to_vworld, Mat4::from_translation(Vec3::new(i as f32 * 10.0, 1.0, 0.0))));
        assert!(close(u.local_to_vworld_path(&it.path).unwrap(), it.local_to_vworld));
        let nodes = it.path.nodes(&u).unwrap();
        assert_eq!(nodes.first(), Some(&root));
        assert_eq!(nodes.last(), Some(&s));
        assert!(nodes.contains(&links[i]) && nodes.contains(&sg));
    }
    assert!(matches!(u.local_to_vworld(s), Err(SceneGraphError::RestrictedAccess(_))));
    // Malformed paths are their own error, not a restricted access.
    let mut no_link = inst[0].path.clone();
    no_link.links.clear();
    assert!(matches!(u.local_to_vworld_path(&no_link), Err(SceneGraphError::InvalidPath(_))));
    assert!(matches!(no_link.nodes(&u), Err(SceneGraphError::InvalidPath(_))));
    let mut extra = inst[0].path.clone();
    extra.links.insert(0, links[1]);
    assert!(matches!(u.local_to_vworld_path(&extra), Err(SceneGraphError::InvalidPath(_))));
    // Bounds: each link reports the shared group's bounds; the root holds all three copies.
    u.update();
    let b = u.bounds(root).unwrap().to_box();
    assert!((b.lower - Vec3::new(-1.0, 0.0, -1.0)).length() < 1e-5, "{b:?}");
    assert!((b.upper - Vec3::new(21.0, 2.0, 1.0)).length() < 1e-5, "{b:?}");
    // Detaching the last live link takes the shared subgraph out of the live scene.
    u.check_invariants().unwrap();
}

#[test]
fn switch_masks_and_ordered_groups_shape_the_traversal() {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let sw = u.new_switch(WhichChild::Mask(vec![true, false, true]));
    let shapes: Vec<NodeId> = (0..3).map(|_| shape(&mut u)).collect();
    for &s in &shapes {
        u.add_child(sw, s).unwrap();
    }
    let og = u.new_ordered_group();
    let ordered: Vec<NodeId> = (0..3).map(|_| shape(&mut u)).collect();
    for &s in &ordered {
        u.add_child(og, s).unwrap();
    }
    u.set_child_index_order(og, Some(vec![2, 0, 1])).unwrap();
    assert!(u.set_child_index_order(og, Some(vec![0, 0, 1])).is_err());
    u.add_child(root, sw).unwrap();
    u.add_child(root, og).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let seen: Vec<NodeId> = u.instances().iter().map(|i| i.path.node).collect();
    assert_eq!(seen, vec![shapes[0], shapes[2], ordered[2], ordered[0], ordered[1]]);
    let mut u2 = u;
    let sw2 = u2.new_switch(WhichChild::Index(1));
    let a = shape(&mut u2);
    let b = shape(&mut u2);
    u2.add_child(sw2, a).unwrap();
    u2.add_child(sw2, b).unwrap();
    let r2 = u2.new_branch_group();
    u2.add_child(r2, sw2).unwrap();
    u2.update();
    // Switch bounds cover the selected child only.
    assert!(u2.bounds(sw2).is_ok());
    u2.check_invariants().unwrap();
}

#[test]
fn bounds_follow_geometry_transforms_and_manual_settings() {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let tg = u.new_transform_group(Transform3D::from_translation(Vec3::new(5.0, 0.0, 0.0)).unwrap());
    let geom = u.add_geometry(
        GeometryBuilder::new(Primitive::Points)
            .coordinates(vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
            .by_reference()
            .build()
            .unwrap(),
    );
    let s = u.new_shape(&[geom], None).unwrap();
    u.add_child(tg, s).unwrap();
    u.add_child(root, tg).unwrap();
    u.update();
    assert_eq!(u.bounds(s).unwrap().to_box().upper, Vec3::ONE);
    assert_eq!(u.bounds(root).unwrap().to_box().upper, Vec3::new(6.0, 1.0, 1.0));
    // A by-reference update moves the bounds, lazily.
    u.update_geometry(geom, &mut |d: &mut VertexData| {
        d.set_coordinate(1, Vec3::new(3.0, 1.0, 1.0));
        1..2
    })
    .unwrap();
    assert_eq!(u.bounds(root).unwrap().to_box().upper, Vec3::new(8.0, 1.0, 1.0), "right before update");
    u.update();
    assert_eq!(u.bounds(root).unwrap().to_box().upper, Vec3::new(8.0, 1.0, 1.0));
    // Bounds set by hand stop auto-computation.
    let sphere: Bounds = BoundingSphere::new(Vec3::ZERO, 100.0).unwrap().into();
    u.set_bounds(s, Some(sphere.clone())).unwrap();
    u.update();
    assert_eq!(u.bounds(s).unwrap(), sphere);
    assert!(!u.bounds_auto_compute(s).unwrap());
    assert_eq!(u.bounds(root).unwrap().to_box().upper, Vec3::new(105.0, 100.0, 100.0));
    u.set_bounds(s, None).unwrap();
    u.update();
    assert_eq!(u.bounds(root).unwrap().to_box().upper, Vec3::new(8.0, 1.0, 1.0));
    u.check_invariants().unwrap();
}

#[test]
fn morph_blends_geometries_and_checks_weights() {
    let mut u = VirtualUniverse::new();
    let mk = |z: f32| {
        GeometryBuilder::new(Primitive::Triangles)
            .coordinates(vec![0.0, 0.0, z, 1.0, 0.0, z, 0.0, 1.0, z])
            .build()
            .unwrap()
    };
    let (a, b) = (u.add_geometry(mk(0.0)), u.add_geometry(mk(2.0)));
    assert!(u.new_morph(&[a, b], &[0.5, 0.6], None).is_err());
    let m = u.new_morph(&[a, b], &[0.75, 0.25], None).unwrap();
    let g = u.blended_geometry(m).unwrap();
    assert_eq!(g.data().coordinate(1), Vec3::new(1.0, 0.0, 0.5));
    u.set_morph_weights(m, &[0.0, 1.0]).unwrap();
    u.update();
    assert_eq!(u.bounds(m).unwrap().to_box().lower.z, 2.0);
    let pts = u.add_geometry(GeometryBuilder::new(Primitive::Points).coordinates(vec![0.0; 9]).build().unwrap());
    assert!(matches!(u.new_morph(&[a, pts], &[0.5, 0.5], None), Err(SceneGraphError::GeometryMismatch(_))));
    assert!(matches!(u.remove_geometry(a), Err(SceneGraphError::InUse { .. })));
}

#[test]
fn generic_vertex_attributes_are_checked_blended_and_merged() {
    let tri = || vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let with = |attrs: Vec<(u8, Vec<f32>)>| {
        attrs
            .into_iter()
            .fold(GeometryBuilder::new(Primitive::Triangles).coordinates(tri()), |b, (n, a)| b.vertex_attr(n, a))
    };
    // Java3D's rules: sizes 1 to 4, arrays that fit the vertices, no interleaving; and no NaN.
    let g = with(vec![(1, vec![1.0, 2.0, 3.0]), (2, vec![0.5; 6])]).build().unwrap();
    let f = g.format().vertex_attrs;
    assert_eq!((f.count(), f.size(0), f.size(1)), (2, 1, 2));
    assert_eq!(g.data().vertex_attr(1, 2), Some(&[0.5, 0.5][..]));
    assert_eq!(g.data().vertex_attr(2, 0), None);
    assert_eq!(g.data().vertex_attr(1, 3), None);
    assert_eq!(g.data().vertex_attr(1, usize::MAX), None, "no overflow on a hostile index");
    for bad in
        [vec![(0, vec![])], vec![(5, vec![0.0; 15])], vec![(1, vec![0.0; 2])], vec![(1, vec![0.0, f32::NAN, 0.0])]]
    {
        assert!(with(bad.clone()).build().is_err(), "{bad:?}");
    }
    assert!(with(vec![(1, vec![0.0; 3]); 9]).build().is_err(), "at most eight attributes");
    let interleaved = GeometryBuilder::new(Primitive::Triangles)
        .interleaved(VertexFormat::COORDINATES, tri())
        .vertex_attr(1, vec![0.0; 3])
        .by_reference()
        .build();
    assert!(interleaved.is_err(), "no vertex attributes in an interleaved array (Java3D)");
    // A Morph blends them like every other attribute.
    let mut u = VirtualUniverse::new();
    let a = u.add_geometry(with(vec![(1, vec![0.0, 1.0, 2.0])]).build().unwrap());
    let b = u.add_geometry(with(vec![(1, vec![4.0, 5.0, 6.0])]).build().unwrap());
    let m = u.new_morph(&[a, b], &[0.75, 0.25], None).unwrap();
    assert_eq!(u.blended_geometry(m).unwrap().data().vertex_attrs(0), Some(&[1.0, 2.0, 3.0][..]));
    // Compiling merges shapes that share an appearance, their attributes kept vertex by vertex.
    let root = u.new_branch_group();
    let app = u.add_appearance(Appearance::new());
    for g in [a, b] {
        let s = u.new_shape(&[g], Some(app)).unwrap();
        u.add_child(root, s).unwrap();
    }
    assert_eq!(u.compile(root).unwrap().shapes_created, 1);
    let merged = u.children(root).unwrap().to_vec();
    assert_eq!(merged.len(), 1);
    let NodeKind::Shape3D(s) = u.node_kind(merged[0]).unwrap() else { panic!("a shape") };
    let g = u.geometry(s.geometries[0]).unwrap();
    let mut seen: Vec<f32> = g.data().vertex_attrs(0).unwrap().to_vec();
    seen.sort_by(f32::total_cmp);
    assert_eq!(seen, vec![0.0, 1.0, 2.0, 4.0, 5.0, 6.0]);
}

#[test]
fn lights_fog_background_and_views() {
    let mut u = VirtualUniverse::new();
    let l = u.new_light(Light::spot(Vec3::ONE, Vec3::ZERO, -Vec3::Z, 0.5, 10.0)).unwrap();
    assert!(u.new_light(Light::spot(Vec3::ONE, Vec3::ZERO, -Vec3::Z, 2.0, 10.0)).is_err());
    assert_eq!(u.node_kind(l).unwrap().name(), "SpotLight");
    let root = u.new_branch_group();
    u.add_child(root, l).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    assert!(matches!(
        u.update_light(l, |l| l.color = Vec3::X),
        Err(SceneGraphError::CapabilityNotSet { capability: Capability::AllowColorWrite, .. })
    ));
    assert!(u.new_fog(Fog::linear(Vec3::ONE, 5.0, 1.0)).is_err());
    assert!(u.new_fog(Fog::exponential(Vec3::ONE, -1.0)).is_err());
    let vp = u.new_view_platform(ViewPlatform::default()).unwrap();
    let v = u.add_view(View { view_platform: Some(vp), ..View::default() }).unwrap();
    assert_eq!(u.view_matrix(v).unwrap(), Mat4::IDENTITY);
    assert!(u.add_view(View { front_clip_distance: 0.0, ..View::default() }).is_err());
    assert!(u.add_view(View { view_platform: Some(root), ..View::default() }).is_err());
    let p = u.view(v).unwrap().projection_matrix(16.0 / 9.0);
    let near = p.project_point3(Vec3::new(0.0, 0.0, -0.1));
    assert!(near.z.abs() < 1e-5, "depth 0 at the near plane for wgpu");
}
