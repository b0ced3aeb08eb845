//! Pick shapes, queries, flags, modes, and collision through the public API.

use glam::{Vec3, Vec4};
use scenegraph::pick::*;
use scenegraph::*;

/// Three unit cubes at x = 0, 3, 6 (the last under a Switch), a line strip at z = 5 and points at y = 4; the middle
/// cube through a Link.
struct Scene {
    u: VirtualUniverse,
    cubes: [NodeId; 3],
    line: NodeId,
    points: NodeId,
    switch: NodeId,
    link: NodeId,
}

fn scene() -> Scene {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let cube = u.add_geometry(color_cube(0.5));
    let mk = |u: &mut VirtualUniverse, x: f32| {
        let tg = u.new_transform_group(Transform3D::from_translation(Vec3::new(x, 0.0, 0.0)).unwrap());
        let s = u.new_shape(&[cube], None).unwrap();
        u.add_child(tg, s).unwrap();
        (tg, s)
    };
    let (t0, c0) = mk(&mut u, 0.0);
    u.add_child(root, t0).unwrap();
    let sg = u.new_shared_group();
    let c1 = u.new_shape(&[cube], None).unwrap();
    u.add_child(sg, c1).unwrap();
    let t1 = u.new_transform_group(Transform3D::from_translation(Vec3::new(3.0, 0.0, 0.0)).unwrap());
    let link = u.new_link(Some(sg)).unwrap();
    u.add_child(t1, link).unwrap();
    u.add_child(root, t1).unwrap();
    let switch = u.new_switch(WhichChild::All);
    u.set_capability(switch, Capability::AllowSwitchWrite).unwrap();
    let (t2, c2) = mk(&mut u, 6.0);
    u.add_child(switch, t2).unwrap();
    u.add_child(root, switch).unwrap();
    let lg = u.add_geometry(
        GeometryBuilder::new(Primitive::LineStrips(vec![3]))
            .coordinates(vec![-1.0, 0.0, 5.0, 1.0, 0.0, 5.0, 1.0, 2.0, 5.0])
            .colors3(vec![1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0])
            .build()
            .unwrap(),
    );
    let line = u.new_shape(&[lg], None).unwrap();
    u.add_child(root, line).unwrap();
    let pg = u.add_geometry(
        GeometryBuilder::new(Primitive::Points).coordinates(vec![0.0, 4.0, 0.0, 2.0, 4.0, 0.0]).build().unwrap(),
    );
    let points = u.new_shape(&[pg], None).unwrap();
    u.add_child(root, points).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    Scene { u, cubes: [c0, c1, c2], line, points, switch, link }
}

#[test]
fn ray_queries_any_closest_all_sorted() {
    let s = scene();
    let mut tool = PickTool::new(PickShape::ray(Vec3::new(-5.0, 0.1, 0.1), Vec3::X).unwrap());
    let closest = tool.pick_closest(&s.u).unwrap().unwrap();
    assert_eq!(closest.node, Some(s.cubes[0]));
    assert!((closest.closest_distance.unwrap() - 4.5).abs() < 1e-5);
    assert!((closest.closest_point.unwrap() - glam::DVec3::new(-0.5, 0.1, 0.1)).length() < 1e-5);
    let g = &closest.intersections[0];
    assert_eq!(g.vertex_indices.len(), 3);
    assert!((g.weights.iter().sum::<f32>() - 1.0).abs() < 1e-5);
    assert!((g.normal.unwrap() - Vec3::NEG_X).length() < 1e-5, "{:?}", g.normal);
    assert_eq!(g.color, Some(Vec4::new(1.0, 1.0, 0.0, 1.0)), "the -x face is yellow");
    let all = tool.pick_all_sorted(&s.u).unwrap();
    assert_eq!(all.iter().map(|p| p.node.unwrap()).collect::<Vec<_>>(), s.cubes.to_vec());
    let shared = &all[1];
    assert_eq!(shared.path.as_ref().unwrap().links, vec![s.link], "the path goes through the Link");
    assert!(tool.pick_any(&s.u).unwrap().is_some());
    // All geometry info lists entry and exit.
    tool.set_flags(PickFlags::ALL);
    let all = tool.pick_all_sorted(&s.u).unwrap();
    assert_eq!(all[0].intersections.len(), 2);
    assert!((all[0].intersections[1].distance - 5.5).abs() < 1e-5);
    // Flags leave fields out.
    tool.set_flags(PickFlags {
        scene_graph_path: false,
        closest_geometry_info: false,
        all_geometry_info: false,
        ..PickFlags::default()
    });
    let p = tool.pick_closest(&s.u).unwrap().unwrap();
    assert!(p.path.is_none() && p.intersections.is_empty() && p.closest_distance.is_some());
}

#[test]
fn segments_switches_pickable_and_roots() {
    let mut s = scene();
    let mut tool = PickTool::new(PickShape::segment(Vec3::new(-5.0, 0.0, 0.0), Vec3::new(4.0, 0.0, 0.0)).unwrap());
    assert_eq!(tool.pick_all(&s.u).unwrap().len(), 2, "the segment ends inside the second cube");
    tool.set_shape(PickShape::ray(Vec3::new(-5.0, 0.0, 0.0), Vec3::X).unwrap());
    s.u.set_which_child(s.switch, WhichChild::None).unwrap();
    assert_eq!(tool.pick_all(&s.u).unwrap().len(), 2, "a Switch hides its child from picking");
    s.u.set_which_child(s.switch, WhichChild::All).unwrap();
    assert_eq!(tool.pick_all(&s.u).unwrap().len(), 3);
    tool.set_root(PickRoot::Branch(s.link));
    let only = tool.pick_all(&s.u).unwrap();
    assert_eq!(only.len(), 1);
    assert_eq!(only[0].node, Some(s.cubes[1]));
    // Not pickable: a fresh universe where the flag can be set before going live.
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let g = u.add_geometry(color_cube(1.0));
    let a = u.new_shape(&[g], None).unwrap();
    u.set_pickable(a, false).unwrap();
    u.add_child(root, a).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut t = PickTool::new(PickShape::ray(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z).unwrap());
    assert!(t.pick_closest(&u).unwrap().is_none());
}

#[test]
fn lines_and_points_within_tolerance_cylinders_and_cones() {
    let s = scene();
    // A ray through the strip's corner region, 0.0005 from the first segment.
    let mut tool = PickTool::new(PickShape::ray(Vec3::new(0.0, 0.0005, -10.0), Vec3::Z).unwrap());
    tool.set_root(PickRoot::Branch(s.line));
    let hit = tool.pick_closest(&s.u).unwrap().expect("within the default tolerance");
    let info = &hit.intersections[0];
    assert_eq!(info.vertex_indices, vec![0, 1]);
    assert!((info.weights[0] - 0.5).abs() < 1e-4);
    let c = info.color.unwrap();
    assert!((c - Vec4::new(0.5, 0.0, 0.5, 1.0)).abs().max_element() < 1e-3, "{c:?}");
    tool.set_tolerance(0.0001).unwrap();
    assert!(tool.pick_closest(&s.u).unwrap().is_none());
    assert!(tool.set_tolerance(-1.0).is_err());
    // A cylinder of radius 0.3 passing 0.2 from the points.
    let mut cyl = PickTool::new(PickShape::cylinder_ray(Vec3::new(-5.0, 4.2, 0.0), Vec3::X, 0.3).unwrap());
    cyl.set_root(PickRoot::Branch(s.points));
    cyl.set_flags(PickFlags::ALL);
    let hit = cyl.pick_closest(&s.u).unwrap().unwrap();
    assert_eq!(hit.intersections.len(), 2);
    assert!((hit.closest_distance.unwrap() - 5.0).abs() < 1e-5);
    // A cylinder grazing the first cube's top face.
    let mut cyl =
        PickTool::new(PickShape::cylinder_segment(Vec3::new(-2.0, 0.7, 0.0), Vec3::new(-1.0, 0.7, 0.0), 0.25).unwrap());
    assert!(cyl.pick_closest(&s.u).unwrap().is_none(), "segment ends before the cube");
    cyl.set_shape(PickShape::cylinder_segment(Vec3::new(-2.0, 0.7, 0.0), Vec3::new(0.0, 0.7, 0.0), 0.25).unwrap());
    assert_eq!(cyl.pick_closest(&s.u).unwrap().unwrap().node, Some(s.cubes[0]));
    // A cone from far away widens enough to reach the cube just off its axis.
    let mut cone = PickTool::new(PickShape::cone_ray(Vec3::new(-10.0, 1.5, 0.0), Vec3::X, 0.15).unwrap());
    assert_eq!(cone.pick_closest(&s.u).unwrap().unwrap().node, Some(s.cubes[0]));
    cone.set_shape(PickShape::cone_ray(Vec3::new(-10.0, 1.5, 0.0), Vec3::X, 0.05).unwrap());
    assert!(cone.pick_closest(&s.u).unwrap().map(|p| p.node) != Some(Some(s.cubes[0])));
}

#[test]
fn bounds_and_point_picks_and_bounds_mode() {
    let s = scene();
    let b: Bounds = BoundingBox::new(Vec3::new(2.4, -0.1, -0.1), Vec3::new(2.6, 0.1, 0.1)).unwrap().into();
    let mut tool = PickTool::new(PickShape::bounds(b).unwrap());
    let hit = tool.pick_closest(&s.u).unwrap().unwrap();
    assert_eq!(hit.node, Some(s.cubes[1]), "the box crosses the -x face of the second cube");
    let inside: Bounds = BoundingSphere::new(Vec3::new(3.0, 0.0, 0.0), 0.1).unwrap().into();
    tool.set_shape(PickShape::bounds(inside.clone()).unwrap());
    assert!(tool.pick_closest(&s.u).unwrap().is_none(), "strictly inside the cube touches no face");
    tool.set_mode(PickMode::Bounds);
    assert_eq!(tool.pick_closest(&s.u).unwrap().unwrap().node, Some(s.cubes[1]), "but it is inside its bounds");
    let poly: Bounds =
        BoundingPolytope::from_box(&BoundingBox::new(Vec3::new(5.0, -2.0, -2.0), Vec3::new(5.6, 2.0, 2.0)).unwrap())
            .into();
    tool.set_mode(PickMode::Geometry);
    tool.set_shape(PickShape::bounds(poly).unwrap());
    assert_eq!(tool.pick_closest(&s.u).unwrap().unwrap().node, Some(s.cubes[2]));
    tool.set_shape(PickShape::point(Vec3::new(0.5, 0.2, 0.2)).unwrap());
    let p = tool.pick_closest(&s.u).unwrap().unwrap();
    assert_eq!(p.node, Some(s.cubes[0]));
    assert!(p.closest_distance.unwrap() < 1e-6);
}

#[test]
fn by_reference_updates_refit_and_degenerate_triangles_never_hit() {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let tri = GeometryBuilder::new(Primitive::Triangles)
        .coordinates(vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 5.0, 5.0, 0.0, 6.0, 6.0, 0.0, 7.0, 7.0, 0.0])
        .by_reference()
        .build()
        .unwrap();
    let g = u.add_geometry(tri);
    u.set_geometry_capability(g, Capability::AllowRefDataWrite).unwrap();
    let s = u.new_shape(&[g], None).unwrap();
    u.add_child(root, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut tool = PickTool::new(PickShape::ray(Vec3::new(0.2, 0.2, 5.0), -Vec3::Z).unwrap());
    assert!((tool.pick_closest(&u).unwrap().unwrap().closest_distance.unwrap() - 5.0).abs() < 1e-6);
    // The degenerate (collinear) second triangle is never reported, even by a ray through it.
    tool.set_shape(PickShape::ray(Vec3::new(6.0, 6.0, 5.0), -Vec3::Z).unwrap());
    assert!(tool.pick_closest(&u).unwrap().is_none());
    // Move the triangle up by reference: the cached BVH follows.
    u.update_geometry(g, &mut |d: &mut VertexData| {
        for i in 0..3 {
            let p = d.coordinate(i);
            d.set_coordinate(i, p + Vec3::Z * 2.0);
        }
        0..3
    })
    .unwrap();
    tool.set_shape(PickShape::ray(Vec3::new(0.2, 0.2, 5.0), -Vec3::Z).unwrap());
    assert!((tool.pick_closest(&u).unwrap().unwrap().closest_distance.unwrap() - 3.0).abs() < 1e-6);
}

#[test]
fn bad_pick_shapes_are_errors() {
    assert!(PickShape::ray(Vec3::ZERO, Vec3::ZERO).is_err());
    assert!(PickShape::ray(Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 1.0)).is_err());
    assert!(PickShape::ray(Vec3::splat(f32::INFINITY), Vec3::X).is_err());
    assert!(PickShape::segment(Vec3::ONE, Vec3::ONE).is_err());
    assert!(PickShape::cylinder_ray(Vec3::ZERO, Vec3::X, -0.1).is_err());
    assert!(PickShape::cone_ray(Vec3::ZERO, Vec3::X, 0.0).is_err());
    assert!(PickShape::cone_segment(Vec3::ZERO, Vec3::X, std::f32::consts::FRAC_PI_2).is_err());
    assert!(PickShape::point(Vec3::NAN).is_err());
}

#[test]
fn collisions_by_bounds_and_by_geometry() {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let cube = u.add_geometry(color_cube(1.0));
    let armed = u.new_shape(&[cube], None).unwrap();
    u.add_child(root, armed).unwrap();
    // Touching by geometry (overlap), touching by bounds only (a rotated cube whose box reaches but faces do not),
    // and far away.
    let near = u.new_transform_group(Transform3D::from_translation(Vec3::new(1.8, 0.0, 0.0)).unwrap());
    let a = u.new_shape(&[cube], None).unwrap();
    u.add_child(near, a).unwrap();
    let mut rot = Transform3D::from_axis_angle(Vec3::Z, std::f32::consts::FRAC_PI_4).unwrap();
    rot.set_translation(Vec3::new(-2.3, 2.3, 0.0)).unwrap();
    let diag = u.new_transform_group(rot);
    let b = u.new_shape(&[cube], None).unwrap();
    u.add_child(diag, b).unwrap();
    let far = u.new_transform_group(Transform3D::from_translation(Vec3::new(10.0, 0.0, 0.0)).unwrap());
    let c = u.new_shape(&[cube], None).unwrap();
    u.add_child(far, c).unwrap();
    for n in [near, diag, far] {
        u.add_child(root, n).unwrap();
    }
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut d = CollisionDetector::new();
    let by_bounds: Vec<NodeId> =
        d.colliding_with_node(&u, armed, CollisionMode::Bounds).unwrap().into_iter().map(|p| p.node).collect();
    assert_eq!(by_bounds, vec![a, b]);
    let by_geometry: Vec<NodeId> =
        d.colliding_with_node(&u, armed, CollisionMode::Geometry).unwrap().into_iter().map(|p| p.node).collect();
    assert_eq!(by_geometry, vec![a]);
    let vol: Bounds = BoundingSphere::new(Vec3::new(10.0, 0.0, 0.0), 1.2).unwrap().into();
    let hits: Vec<NodeId> =
        d.colliding_with_bounds(&u, &vol, CollisionMode::Geometry).unwrap().into_iter().map(|p| p.node).collect();
    assert_eq!(hits, vec![c]);
}

#[test]
fn removed_geometry_leaves_the_pick_tools_cache_and_empty_updates_change_nothing() {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    u.set_all_capabilities(root).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut tool = PickTool::new(PickShape::ray(Vec3::new(0.0, 0.0, 5.0), Vec3::NEG_Z).unwrap());
    // Ten terrain changes: each replaces the shape and its geometry, as the demo's panel does.
    for k in 0..10 {
        let bg = u.new_branch_group();
        u.set_capability(bg, Capability::AllowDetach).unwrap();
        let g = u.add_geometry(color_cube(1.0 + k as f32 * 0.1));
        let s = u.new_shape(&[g], None).unwrap();
        u.add_child(bg, s).unwrap();
        u.add_child(root, bg).unwrap();
        assert!(tool.pick_closest(&u).unwrap().is_some());
        u.delete_subgraph(bg).unwrap();
        u.remove_geometry(g).unwrap();
    }
    assert!(tool.pick_closest(&u).unwrap().is_none());
    assert_eq!(tool.cached_geometry_count(), 0, "no BVH of a removed geometry is kept");
    // An empty by-reference update: no new version, bounds and caches stay.
    let g = u.add_geometry(
        GeometryBuilder::new(Primitive::Points).coordinates(vec![0.0; 3 * 1000]).by_reference().build().unwrap(),
    );
    let v = u.geometry(g).unwrap().version();
    let changes = u.change_version();
    let r = u.update_geometry(g, &mut |_: &mut VertexData| 0..0).unwrap();
    assert!(r.is_empty());
    assert_eq!(u.geometry(g).unwrap().version(), v);
    assert_eq!(u.change_version(), changes);
}
