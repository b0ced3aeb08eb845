//! PickCanvas: a canvas position becomes the pick shape through what the view draws there (Java3D's
//! `PickCanvas.setShapeLocation`, its cone spread and cylinder radius for a tolerance in pixels).

use glam::{DMat4, DVec3, DVec4, Quat, Vec3};
use scenegraph::pick::*;
use scenegraph::*;

/// A universe with a view whose platform is turned, moved and (optionally) scaled, and a 200 × 200 quad facing
/// the eye 5 units in front of it.
fn scene(policy: ProjectionPolicy, scale: f32) -> (VirtualUniverse, ViewId, NodeId, DMat4) {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let place = Transform3D::from_mat4(glam::Mat4::from_scale_rotation_translation(
        Vec3::splat(scale),
        Quat::from_euler(glam::EulerRot::YXZ, 0.7, -0.3, 0.1),
        Vec3::new(3.0, 4.0, -2.0),
    ))
    .unwrap();
    let platform = u.new_transform_group(place);
    let vp = u.new_view_platform(ViewPlatform::default()).unwrap();
    u.add_child(platform, vp).unwrap();
    // The quad lives in the platform's frame (so it faces the eye), 5 units down its −z.
    let s = 100.0;
    let quad = GeometryBuilder::new(Primitive::Triangles)
        .coordinates(vec![-s, -s, -5.0, s, -s, -5.0, s, s, -5.0, -s, -s, -5.0, s, s, -5.0, -s, s, -5.0])
        .build()
        .unwrap();
    let quad = u.add_geometry(quad);
    let shape = u.new_shape(&[quad], None).unwrap();
    u.add_child(platform, shape).unwrap();
    u.add_child(root, platform).unwrap();
    let view = u
        .add_view(View {
            view_platform: Some(vp),
            projection_policy: policy,
            parallel_half_width: 2.5,
            back_clip_distance: 100.0,
            ..View::default()
        })
        .unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let m = u.local_to_vworld_f64(vp).unwrap();
    (u, view, shape, m)
}

/// Where a world point lands on a `w × h` canvas, through the view's own projection and view matrices.
fn project(u: &VirtualUniverse, view: ViewId, (w, h): (u32, u32), p: DVec3) -> (f64, f64) {
    let proj = u.view(view).unwrap().projection_matrix(w as f32 / h as f32).as_dmat4();
    let clip = proj * u.view_matrix_f64(view).unwrap() * DVec4::from((p, 1.0));
    let ndc = clip.truncate() / clip.w;
    ((ndc.x + 1.0) * 0.5 * w as f64, (1.0 - ndc.y) * 0.5 * h as f64)
}

#[test]
fn a_position_picks_what_the_view_draws_there() {
    for policy in [ProjectionPolicy::Perspective, ProjectionPolicy::Parallel] {
        let (u, view, shape, _) = scene(policy, 1.0);
        let size = (640, 360);
        let mut canvas = PickCanvas::new(view, size.0, size.1).unwrap();
        canvas.set_tolerance(0.0).unwrap();
        for (x, y) in [(320.0, 180.0), (0.0, 0.0), (639.5, 359.5), (17.25, 301.0), (700.0, -20.0)] {
            canvas.set_shape_location(&u, x, y).unwrap();
            assert!(matches!(canvas.tool().shape(), PickShape::Ray { .. }), "tolerance 0 gives a ray");
            let hit = canvas.pick_closest(&u).unwrap().unwrap_or_else(|| panic!("{policy:?} ({x}, {y}) misses"));
            assert_eq!(hit.node, Some(shape));
            let (px, py) = project(&u, view, size, hit.closest_point.unwrap());
            assert!((px - x).abs() < 1e-3 && (py - y).abs() < 1e-3, "{policy:?}: ({x}, {y}) picked ({px}, {py})");
        }
    }
}

#[test]
fn the_middle_of_the_canvas_looks_down_the_view_axis_and_its_edge_at_half_the_field() {
    let (u, view, _, m) = scene(ProjectionPolicy::Perspective, 1.0);
    let canvas = PickCanvas::new(view, 400, 300).unwrap();
    let axis = m.transform_vector3(DVec3::NEG_Z).normalize();
    let eye = m.transform_point3(DVec3::ZERO);
    match canvas.shape_at(&u, 200.0, 150.0).unwrap() {
        PickShape::ConeRay { origin, direction, half_angle } => {
            assert!(origin.distance(eye) < 1e-9, "from the eye");
            assert!(direction.distance(axis) < 1e-9);
            // Java3D: atan(tolerance · pixel / distance to the image plate), pixel = 2 tan(fov/2) / width.
            let want = (2.0 * 2.0 * (std::f64::consts::FRAC_PI_8).tan() / 400.0).atan();
            assert!((half_angle as f64 - want).abs() < 1e-7, "{half_angle} vs {want}");
        }
        other => panic!("the default tolerance (2 pixels) gives a cone: {other:?}"),
    }
    let mut ray = PickCanvas::new(view, 400, 300).unwrap();
    ray.set_tolerance(0.0).unwrap();
    match ray.shape_at(&u, 400.0, 150.0).unwrap() {
        PickShape::Ray { direction, .. } => {
            let angle = direction.angle_between(axis);
            assert!((angle - std::f64::consts::FRAC_PI_8).abs() < 1e-7, "the right edge at fov/2: {angle}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_parallel_view_picks_with_a_cylinder_as_wide_as_the_tolerance() {
    let (u, view, _, m) = scene(ProjectionPolicy::Parallel, 3.0);
    let mut canvas = PickCanvas::new(view, 500, 250).unwrap();
    canvas.set_tolerance(1.5).unwrap();
    match canvas.shape_at(&u, 250.0, 125.0).unwrap() {
        PickShape::CylinderRay { origin, direction, radius } => {
            assert!(origin.distance(m.transform_point3(DVec3::ZERO)) < 1e-9);
            assert!(direction.distance(m.transform_vector3(DVec3::NEG_Z).normalize()) < 1e-9);
            // 1.5 pixels of a 5-unit-wide image plane, scaled ×3 by the platform.
            let want = 1.5 * 5.0 / 500.0 * 3.0;
            assert!((radius as f64 - want).abs() < 1e-6, "{radius} vs {want}");
        }
        other => panic!("{other:?}"),
    }
    // Parallel rays are parallel: two positions give the same direction, origins one pixel apart per pixel.
    let (a, b) = (canvas.shape_at(&u, 10.0, 10.0).unwrap(), canvas.shape_at(&u, 11.0, 10.0).unwrap());
    if let (
        PickShape::CylinderRay { origin: o1, direction: d1, .. },
        PickShape::CylinderRay { origin: o2, direction: d2, .. },
    ) = (a, b)
    {
        assert!(d1.distance(d2) < 1e-9);
        assert!((o1.distance(o2) - 5.0 / 500.0 * 3.0).abs() < 1e-6);
    } else {
        panic!("cylinders");
    }
}

#[test]
fn bad_canvases_and_positions_are_errors() {
    let (mut u, view, _, _) = scene(ProjectionPolicy::Perspective, 1.0);
    assert!(PickCanvas::new(view, 0, 10).is_err() && PickCanvas::new(view, 10, 0).is_err());
    let mut c = PickCanvas::new(view, 64, 64).unwrap();
    assert!(c.pick_closest(&u).is_err(), "no location yet");
    for t in [-1.0, f32::NAN, f32::INFINITY] {
        assert!(c.set_tolerance(t).is_err());
    }
    assert_eq!(c.tolerance(), 2.0, "a refused tolerance changes nothing");
    for (x, y) in [(f64::NAN, 1.0), (1.0, f64::INFINITY)] {
        assert!(c.set_shape_location(&u, x, y).is_err());
    }
    c.set_shape_location(&u, 32.0, 32.0).unwrap();
    assert!(c.pick_closest(&u).unwrap().is_some());
    assert!(c.set_size(0, 5).is_err());
    c.set_size(128, 64).unwrap();
    assert!(c.pick_any(&u).is_err(), "a new size needs a new location");
    // A tolerance so wide the cone would open past 90° is refused, not a panic.
    c.set_tolerance(f32::MAX).unwrap();
    assert!(c.set_shape_location(&u, 1.0, 1.0).is_err());
    u.remove_view(view).unwrap();
    c.set_tolerance(0.0).unwrap();
    assert!(matches!(c.set_shape_location(&u, 1.0, 1.0), Err(SceneGraphError::StaleHandle { .. })));
}
