//! Exact picks (issue "Exact picks everywhere"): segments that end or start exactly on a surface hit it, zero-area
//! triangles are never reported, and `pick_all_sorted` sorts by distance whatever the flags.

use glam::Vec3;
use scenegraph::pick::*;
use scenegraph::*;

fn universe_with(geometries: &[GeometryArray]) -> (VirtualUniverse, Vec<NodeId>) {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let mut shapes = Vec::new();
    for g in geometries {
        let g = u.add_geometry(g.clone());
        let s = u.new_shape(&[g], None).unwrap();
        u.add_child(root, s).unwrap();
        shapes.push(s);
    }
    u.add_branch_graph(u.default_locale(), root).unwrap();
    (u, shapes)
}

fn triangles(coords: Vec<f32>) -> GeometryArray {
    GeometryBuilder::new(Primitive::Triangles).coordinates(coords).build().unwrap()
}

/// A 9 × 9 grid of 0.37 m cells with heights that are not dyadic, as triangles (two per cell).
fn grid() -> (GeometryArray, Vec<Vec3>) {
    let n = 9;
    let h = |x: usize, z: usize| 0.3 * ((x * 7 + z * 3) % 5) as f32 + 0.11 * x as f32;
    let v = |x: usize, z: usize| Vec3::new(x as f32 * 0.37, h(x, z), z as f32 * 0.37);
    let mut c = Vec::new();
    for z in 0..n - 1 {
        for x in 0..n - 1 {
            for p in [v(x, z), v(x + 1, z), v(x, z + 1), v(x + 1, z), v(x + 1, z + 1), v(x, z + 1)] {
                c.extend_from_slice(&p.to_array());
            }
        }
    }
    let vertices = (0..n).flat_map(|z| (0..n).map(move |x| v(x, z))).collect();
    (triangles(c), vertices)
}

#[test]
fn segments_ending_exactly_on_grid_vertices_hit_once() {
    let (g, vertices) = grid();
    let (u, _) = universe_with(&[g]);
    let mut misses = 0;
    for (k, p) in vertices.iter().enumerate() {
        // Vertical and slanted segments that end exactly on the vertex.
        let slant = Vec3::new(0.3 * (k % 3) as f32 - 0.3, 1.7, 0.2 * (k % 5) as f32 - 0.4);
        for start in [*p + Vec3::Y * 2.5, *p + slant] {
            let mut t = PickTool::new(PickShape::segment(start, *p).unwrap());
            t.set_flags(PickFlags { all_geometry_info: true, ..PickFlags::default() });
            let all = t.pick_all(&u).unwrap();
            match all.as_slice() {
                [one] => {
                    assert_eq!(one.intersections.len(), 1, "vertex {k}: one crossing, not one per triangle");
                    let want = start.as_dvec3().distance(p.as_dvec3());
                    assert!((one.closest_distance.unwrap() - want).abs() <= 1e-9 * want.max(1.0));
                }
                [] => misses += 1,
                _ => panic!("one shape"),
            }
        }
    }
    assert_eq!(misses, 0, "of {} segments ending on vertices", 2 * vertices.len());
}

#[test]
fn a_segment_starting_on_a_cube_face_and_the_issues_example_hit() {
    let (u, _) = universe_with(&[color_cube(1.0)]);
    // The issue's example: it ends exactly on the face y = 1 at (−0.625, 1, −0.375).
    let mut t = PickTool::new(
        PickShape::segment(Vec3::new(-0.249_148_34, 2.999_858_4, -3.125_080_3), Vec3::new(-0.625, 1.0, -0.375))
            .unwrap(),
    );
    let hit = t.pick_closest(&u).unwrap().expect("the segment ends on the top face");
    assert!(hit.closest_point.unwrap().distance(glam::DVec3::new(-0.625, 1.0, -0.375)) < 1e-9);
    // Segments starting exactly on a face, going out.
    for (k, start) in
        [Vec3::new(0.3, 1.0, -0.2), Vec3::new(1.0, 0.1, 0.7), Vec3::new(-0.45, -0.6, -1.0)].iter().enumerate()
    {
        let out = *start + Vec3::new(0.4, 2.0, -0.9) * if k == 1 { -1.0 } else { 1.0 };
        let mut t = PickTool::new(PickShape::segment(*start, out).unwrap());
        let hit = t.pick_closest(&u).unwrap().unwrap_or_else(|| panic!("segment {k} starts on the cube"));
        assert!(hit.closest_distance.unwrap() < 1e-5, "at its start");
    }
    // A segment that stops short of the surface does not hit it.
    let mut t = PickTool::new(PickShape::segment(Vec3::new(0.0, 3.0, 0.0), Vec3::new(0.0, 1.001, 0.0)).unwrap());
    assert!(t.pick_closest(&u).unwrap().is_none());
}

#[test]
fn zero_area_triangles_are_never_reported() {
    // A quad on y = 0 and, on its diagonal a–b, the zero-area triangle (a, (a + b)/2, b).
    let (a, b) = (Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 1.0));
    let m = (a + b) * 0.5;
    let mut c = Vec::new();
    for p in [a, Vec3::new(1.0, 0.0, 0.0), b, a, b, Vec3::new(0.0, 0.0, 1.0), a, m, b] {
        c.extend_from_slice(&p.to_array());
    }
    let (u, _) = universe_with(&[triangles(c)]);
    let mut doubles = 0;
    for k in 0..400 {
        let dir = Vec3::new((k % 20) as f32 * 0.1 - 1.0, -1.0, (k / 20) as f32 * 0.1 - 1.0).normalize();
        let mut t = PickTool::new(PickShape::ray(m - dir * 3.0, dir).unwrap());
        t.set_flags(PickFlags { all_geometry_info: true, ..PickFlags::default() });
        let all = t.pick_all(&u).unwrap();
        assert_eq!(all.len(), 1, "ray {k} hits the quad");
        if all[0].intersections.len() != 1 {
            doubles += 1;
        }
        assert!(
            all[0].intersections.iter().all(|i| i.primitive_index < 2),
            "the degenerate triangle (2) is not reported"
        );
    }
    assert_eq!(doubles, 0);
    // Alone, a zero-area triangle is never hit, by a ray along it or across it, nor by a point on it.
    let mut c = Vec::new();
    for p in [a, m, b] {
        c.extend_from_slice(&p.to_array());
    }
    let (u, _) = universe_with(&[triangles(c)]);
    for dir in [Vec3::new(0.0, -1.0, 0.0), Vec3::new(0.3, -1.0, -0.2).normalize()] {
        let mut t = PickTool::new(PickShape::ray(m - dir * 2.0, dir).unwrap());
        assert!(t.pick_any(&u).unwrap().is_none());
    }
    let mut t = PickTool::new(PickShape::point(m).unwrap());
    assert!(t.pick_any(&u).unwrap().is_none());
}

#[test]
fn a_triangle_that_stops_being_degenerate_becomes_pickable() {
    // By-reference style: the geometry starts collapsed at the origin and is moved into place later.
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let g = u.add_geometry(triangles(vec![0.0; 9]));
    u.set_geometry_capability(g, Capability::AllowCoordinateWrite).unwrap();
    let s = u.new_shape(&[g], None).unwrap();
    u.add_child(root, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut t = PickTool::new(PickShape::ray(Vec3::new(0.2, 5.0, 0.2), -Vec3::Y).unwrap());
    assert!(t.pick_any(&u).unwrap().is_none());
    u.set_coordinates(g, 0, &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]).unwrap();
    assert!(t.pick_any(&u).unwrap().is_some(), "refitting alone would never add the triangle");
}

#[test]
fn pick_all_sorted_sorts_by_distance_whatever_the_flags() {
    // Five squares at y = 0, 4, 1, 3, 2, added in that order.
    let sq = |y: f32| triangles(vec![-1.0, y, -1.0, 1.0, y, -1.0, 0.0, y, 1.0]);
    let heights = [0.0, 4.0, 1.0, 3.0, 2.0];
    let gs: Vec<GeometryArray> = heights.iter().map(|&y| sq(y)).collect();
    let (u, shapes) = universe_with(&gs);
    let mut t = PickTool::new(PickShape::ray(Vec3::new(0.0, 10.0, 0.0), -Vec3::Y).unwrap());
    t.set_flags(PickFlags::NODE);
    let sorted: Vec<NodeId> = t.pick_all_sorted(&u).unwrap().iter().map(|p| p.node.unwrap()).collect();
    let want: Vec<NodeId> = [1, 3, 4, 2, 0].iter().map(|&k| shapes[k]).collect();
    assert_eq!(sorted, want, "nearest first: y = 4, 3, 2, 1, 0");
}

#[test]
fn an_edge_shared_by_two_geometries_of_one_shape_is_one_crossing() {
    // Two triangles sharing the edge (0,0,0)–(1,0,1), each in its own geometry of one Shape3D.
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let g0 = u.add_geometry(triangles(vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0]));
    let g1 = u.add_geometry(triangles(vec![0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 1.0]));
    let s = u.new_shape(&[g0, g1], None).unwrap();
    u.add_child(root, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut t = PickTool::new(PickShape::ray(Vec3::new(0.5, 5.0, 0.5), -Vec3::Y).unwrap());
    t.set_flags(PickFlags { all_geometry_info: true, ..PickFlags::default() });
    let all = t.pick_all(&u).unwrap();
    assert_eq!(all.len(), 1);
    assert_eq!(all[0].intersections.len(), 1, "{:?}", all[0].intersections);
    assert_eq!(all[0].intersections[0].distance, 5.0);
    // Off the edge, each triangle is hit on its own.
    t.set_shape(PickShape::ray(Vec3::new(0.7, 5.0, 0.2), -Vec3::Y).unwrap());
    let all = t.pick_all(&u).unwrap();
    assert_eq!(all[0].intersections.len(), 1);
    assert_eq!(all[0].intersections[0].geometry_index, 0);
}

/// Issue item 1: under scale 3.3 and a translation of ~1e5, a ray on the border of a triangle as the graph places
/// it hits (the f32 inverse moved it to z = −0.000977), at the f64 distance.
#[test]
fn a_ray_far_from_the_origin_on_a_border_hits_in_double_precision() {
    use glam::{DMat4, DVec3};
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let t = DVec3::new(98765.4321, 0.0, 43210.987);
    let tg = u.new_transform_group(
        Transform3D::from_dmat4(DMat4::from_translation(t) * DMat4::from_scale(DVec3::splat(3.3))).unwrap(),
    );
    let g = u.add_geometry(triangles(vec![0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0]));
    let s = u.new_shape(&[g], None).unwrap();
    u.add_child(root, tg).unwrap();
    u.add_child(tg, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut tool = PickTool::new(PickShape::ray(DVec3::new(98766.26, 500.0, 43210.987), DVec3::NEG_Y).unwrap());
    let all = tool.pick_all(&u).unwrap();
    assert_eq!(all.len(), 1, "the border ray hits");
    assert!((all[0].closest_distance.unwrap() - 500.0).abs() < 1e-12, "{:?}", all[0].closest_distance);
    let p = all[0].closest_point.unwrap();
    assert!((p - DVec3::new(98766.26, 0.0, 43210.987)).length() < 1e-9, "{p}");
    // The f32 conveniences give the same pick (the origin is widened, not rounded again).
    let w = u.local_to_vworld_f64(s).unwrap();
    assert!(w.abs_diff_eq(DMat4::from_translation(t) * DMat4::from_scale(DVec3::splat(3.3)), 0.0));
}

/// Tubes, cones and points keep their precision far from the origin too: they are tested relative to their own
/// origin, the geometry placed in f64 (in f32 world coordinates, steps of 0.0078 at 1e5 exceed the 0.001 tolerance).
#[test]
fn points_and_tubes_far_from_the_origin_pick_within_their_tolerance() {
    use glam::{DMat4, DVec3};
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let m = DMat4::from_translation(DVec3::new(98765.4321, 12.3456, 43210.987)) * DMat4::from_scale(DVec3::splat(3.3));
    let tg = u.new_transform_group(Transform3D::from_dmat4(m).unwrap());
    let g = u.add_geometry(triangles(vec![0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0]));
    let s = u.new_shape(&[g], None).unwrap();
    u.add_child(root, tg).unwrap();
    u.add_child(tg, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let corner = m.transform_point3(DVec3::new(0.0, 0.0, 1.0));
    let mut tool = PickTool::new(PickShape::point(corner).unwrap());
    let hit = tool.pick_closest(&u).unwrap().expect("a point on the corner picks it");
    assert!(hit.closest_distance.unwrap() < 1e-6, "{:?}", hit.closest_distance);
    for (offset, expect) in [(0.0005, true), (0.0009, true), (0.0015, false)] {
        tool.set_shape(PickShape::point(corner + DVec3::new(0.0, offset, 0.0)).unwrap());
        assert_eq!(tool.pick_closest(&u).unwrap().is_some(), expect, "point {offset} above the corner");
        // A vertical tube of radius 0.001 beside the triangle's border edge x = 0.
        let edge = m.transform_point3(DVec3::new(0.0, 0.0, 0.5)) - DVec3::new(offset, 0.0, 0.0);
        let tube = PickShape::cylinder_ray(edge + DVec3::Y * 10.0, DVec3::NEG_Y, 0.001).unwrap();
        tool.set_shape(tube);
        assert_eq!(tool.pick_closest(&u).unwrap().is_some(), expect, "tube {offset} beside the edge");
    }
}
