//! The change feed: every kind of change is recorded with what it touched, and the PickTool follows the feed
//! (a change that cannot move what it picks walks nothing; a Morph's blend is built once per change).

use glam::{DVec3, Vec3};
use scenegraph::graph::{Change, ChangeCursor, Changes};
use scenegraph::pick::{PickShape, PickTool};
use scenegraph::*;

fn read(u: &VirtualUniverse, c: &mut ChangeCursor) -> Vec<Change> {
    match u.changes(c) {
        Changes::Since(l) => l.to_vec(),
        Changes::Lost => panic!("the feed lost a cursor read every step"),
    }
}

/// A live scene: root → camera TG (with a view platform) and root → shape TG → cube.
struct Scene {
    u: VirtualUniverse,
    root: NodeId,
    camera: NodeId,
    place: NodeId,
    shape: NodeId,
}

fn scene() -> Scene {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    u.set_all_capabilities(root).unwrap();
    let camera = u.new_transform_group(Transform3D::IDENTITY);
    u.set_capability(camera, Capability::AllowTransformWrite).unwrap();
    let vp = u.new_view_platform(ViewPlatform::default()).unwrap();
    u.add_child(camera, vp).unwrap();
    let place = u.new_transform_group(Transform3D::IDENTITY);
    u.set_capability(place, Capability::AllowTransformWrite).unwrap();
    let cube = u.add_geometry(color_cube(1.0));
    let shape = u.new_shape(&[cube], None).unwrap();
    u.set_all_capabilities(shape).unwrap();
    u.add_child(place, shape).unwrap();
    u.add_child(root, camera).unwrap();
    u.add_child(root, place).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    Scene { u, root, camera, place, shape }
}

#[test]
fn every_kind_of_change_is_recorded_with_what_it_touched() {
    let Scene { mut u, root, place, shape, .. } = scene();
    let mut c = u.change_cursor();

    u.set_transform(place, Transform3D::rot_y(0.3)).unwrap();
    assert_eq!(read(&u, &mut c), vec![Change::Transform(place)]);

    u.set_pickable(shape, false).unwrap();
    assert_eq!(read(&u, &mut c), vec![Change::Flags(shape)]);

    // A branch added and taken away.
    let bg = u.new_branch_group();
    u.set_capability(bg, Capability::AllowDetach).unwrap();
    u.add_child(root, bg).unwrap();
    u.detach(bg).unwrap();
    assert_eq!(
        read(&u, &mut c),
        vec![Change::Attached { parent: Some(root), child: bg }, Change::Detached { parent: Some(root), child: bg }]
    );
    u.delete_subgraph(bg).unwrap();
    assert_eq!(read(&u, &mut c), vec![Change::NodeRemoved(bg)]);

    // Ranged by-reference updates report their range; an empty one reports nothing.
    let points = u.add_geometry(
        GeometryBuilder::new(Primitive::Points).coordinates(vec![0.0; 3 * 100]).by_reference().build().unwrap(),
    );
    u.set_geometry_capability(points, Capability::AllowRefDataWrite).unwrap();
    u.update_geometry(points, &mut |d: &mut VertexData| {
        d.set_coordinate(40, Vec3::ONE);
        d.set_coordinate(41, Vec3::ONE);
        40..42
    })
    .unwrap();
    u.update_geometry(points, &mut |_: &mut VertexData| 0..0).unwrap();
    u.set_valid_count(points, 50).unwrap();
    assert_eq!(
        read(&u, &mut c),
        vec![Change::GeometryData { geometry: points, range: 40..42 }, Change::GeometryTopology(points)]
    );
    // Copied geometry's setters report the vertices written.
    let copied = u.add_geometry(color_cube(1.0));
    u.set_coordinates(copied, 2, &[0.5; 6]).unwrap();
    assert_eq!(read(&u, &mut c), vec![Change::GeometryData { geometry: copied, range: 2..4 }]);
    u.remove_geometry(points).unwrap();
    assert_eq!(read(&u, &mut c), vec![Change::GeometryRemoved(points)]);

    // Appearances: a change and a removal.
    let look = u.add_appearance(Appearance::default());
    u.update_appearance(look, |a| a.coloring = Some(ColoringAttributes::default())).unwrap();
    u.remove_appearance(look).unwrap();
    assert_eq!(read(&u, &mut c), vec![Change::AppearanceChanged(look), Change::AppearanceRemoved(look)]);

    // A shape's components replaced: structural.
    let other = u.add_geometry(color_cube(2.0));
    u.set_geometries(shape, &[other]).unwrap();
    let changes = read(&u, &mut c);
    assert_eq!(changes, vec![Change::Components(shape)]);
    assert!(changes[0].is_structural());
    assert_eq!(changes[0].node(), Some(shape));
}

#[test]
fn two_cursors_read_the_same_changes_and_a_late_cursor_only_later_ones() {
    let Scene { mut u, place, .. } = scene();
    let mut a = u.change_cursor();
    u.set_transform(place, Transform3D::rot_x(0.1)).unwrap();
    let mut b = u.change_cursor();
    u.set_transform(place, Transform3D::rot_x(0.2)).unwrap();
    assert_eq!(read(&u, &mut a).len(), 2);
    assert_eq!(read(&u, &mut b).len(), 1);
    assert!(read(&u, &mut a).is_empty());
}

#[test]
fn the_pick_tool_walks_nothing_when_only_the_camera_moves() {
    let Scene { mut u, camera, place, .. } = scene();
    let mut tool = PickTool::new(PickShape::ray(DVec3::new(0.0, 0.0, 5.0), DVec3::NEG_Z).unwrap());
    let first = tool.pick_closest(&u).unwrap().expect("the cube");
    assert_eq!(tool.instance_walks(), 1);
    // An orbiting camera: its transform changes every frame, nothing the tool picks moves.
    for k in 0..100 {
        u.set_transform(camera, Transform3D::rot_y(k as f32 * 0.01)).unwrap();
        let hit = tool.pick_closest(&u).unwrap().expect("the cube");
        assert_eq!(hit.closest_distance, first.closest_distance);
    }
    assert_eq!(tool.instance_walks(), 1, "the camera's transform is on no picked path");
    // The shape's own transform moves it: walked again, and the pick follows.
    u.set_transform(place, Transform3D::from_translation(Vec3::new(0.0, 0.0, 2.0)).unwrap()).unwrap();
    let moved = tool.pick_closest(&u).unwrap().expect("the moved cube");
    assert_eq!(tool.instance_walks(), 2);
    assert!((moved.closest_distance.unwrap() - (first.closest_distance.unwrap() - 2.0)).abs() < 1e-9);
}

#[test]
fn the_pick_tool_follows_geometry_data_under_its_instances_only() {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let quad = |z: f32| {
        let mut g = GeometryBuilder::new(Primitive::Triangles)
            .coordinates(vec![-1.0, -1.0, z, 1.0, -1.0, z, 0.0, 1.0, z])
            .by_reference()
            .build()
            .unwrap();
        g.set_capability(Capability::AllowRefDataWrite).unwrap();
        g
    };
    let drawn = u.add_geometry(quad(0.0));
    let unused = u.add_geometry(quad(0.0));
    let shape = u.new_shape(&[drawn], None).unwrap();
    u.add_child(root, shape).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut tool = PickTool::new(PickShape::ray(DVec3::new(0.0, 0.0, 5.0), DVec3::NEG_Z).unwrap());
    assert!((tool.pick_closest(&u).unwrap().unwrap().closest_distance.unwrap() - 5.0).abs() < 1e-9);
    let lift = |z: f32| {
        move |d: &mut VertexData| {
            for i in 0..3 {
                let p = d.coordinate(i);
                d.set_coordinate(i, Vec3::new(p.x, p.y, z));
            }
            0..3
        }
    };
    // A geometry no instance draws: nothing walked.
    u.update_geometry(unused, &mut lift(3.0)).unwrap();
    tool.pick_closest(&u).unwrap();
    assert_eq!(tool.instance_walks(), 1);
    // The drawn one: its new place is picked.
    u.update_geometry(drawn, &mut lift(3.0)).unwrap();
    let hit = tool.pick_closest(&u).unwrap().unwrap();
    assert_eq!(tool.instance_walks(), 2);
    assert!((hit.closest_distance.unwrap() - 2.0).abs() < 1e-6);
}

#[test]
fn a_morphs_blend_is_built_once_and_again_after_its_weights_change() {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let mut tri = |z: f32| {
        u.add_geometry(
            GeometryBuilder::new(Primitive::Triangles)
                .coordinates(vec![-1.0, -1.0, z, 1.0, -1.0, z, 0.0, 1.0, z])
                .build()
                .unwrap(),
        )
    };
    let (a, b) = (tri(0.0), tri(2.0));
    let morph = u.new_morph(&[a, b], &[1.0, 0.0], None).unwrap();
    u.set_capability(morph, Capability::AllowWeightsWrite).unwrap();
    u.add_child(root, morph).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut tool = PickTool::new(PickShape::ray(DVec3::new(0.0, 0.0, 5.0), DVec3::NEG_Z).unwrap());
    for _ in 0..5 {
        let d = tool.pick_closest(&u).unwrap().unwrap().closest_distance.unwrap();
        assert!((d - 5.0).abs() < 1e-6);
    }
    assert_eq!(tool.cached_morph_count(), 1, "one blend for five picks");
    u.set_morph_weights(morph, &[0.5, 0.5]).unwrap();
    let d = tool.pick_closest(&u).unwrap().unwrap().closest_distance.unwrap();
    assert!((d - 4.0).abs() < 1e-6, "the blend follows the weights: {d}");
    assert_eq!(tool.cached_morph_count(), 1);
}
