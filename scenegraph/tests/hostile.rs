//! Hostile input: each test reproduces a way a user could panic the crate or break an invariant silently.

use std::cell::RefCell;
use std::rc::Rc;

use glam::Vec3;
use scenegraph::behavior::*;
use scenegraph::pick::PickMode;
use scenegraph::*;

fn big() -> Option<Bounds> {
    Some(BoundingSphere::new(Vec3::ZERO, 1000.0).unwrap().into())
}

/// A live universe with a view platform, and a root BranchGroup with every capability.
fn world() -> (VirtualUniverse, NodeId) {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    u.set_all_capabilities(root).unwrap();
    let vp = u.new_view_platform(ViewPlatform { activation_radius: 10.0 }).unwrap();
    u.add_child(root, vp).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    (u, root)
}

/// A detachable BranchGroup holding `nodes`, attached below `root`.
fn branch(u: &mut VirtualUniverse, root: NodeId, nodes: &[NodeId]) -> NodeId {
    let bg = u.new_branch_group();
    u.set_capability(bg, Capability::AllowDetach).unwrap();
    for &n in nodes {
        u.add_child(bg, n).unwrap();
    }
    u.add_child(root, bg).unwrap();
    bg
}

/// Deletes the branch in `target` when it runs (in `initialize` or in `process_stimulus`).
struct Deleter {
    target: Rc<RefCell<Option<NodeId>>>,
    in_init: bool,
}

impl Behavior for Deleter {
    fn initialize(&mut self, ctx: &mut BehaviorContext<'_>) -> Option<WakeupCondition> {
        if self.in_init
            && let Some(t) = *self.target.borrow()
        {
            let r = ctx.universe.delete_subgraph(t);
            ctx.check(r);
        }
        Some(WakeupCriterion::ElapsedFrames(0).into())
    }
    fn process_stimulus(&mut self, ctx: &mut BehaviorContext<'_>, _: &[WakeupCriterion]) -> Option<WakeupCondition> {
        if let Some(t) = self.target.borrow_mut().take() {
            let r = ctx.universe.delete_subgraph(t);
            ctx.check(r);
        }
        Some(WakeupCriterion::ElapsedFrames(0).into())
    }
}

fn deleter(u: &mut VirtualUniverse, target: &Rc<RefCell<Option<NodeId>>>, in_init: bool) -> NodeId {
    u.new_behavior(Box::new(Deleter { target: target.clone(), in_init }), big()).unwrap()
}

#[test]
fn behavior_deleting_its_own_branch_in_process_stimulus() {
    let (mut u, root) = world();
    let target = Rc::new(RefCell::new(None));
    let b = deleter(&mut u, &target, false);
    let bg = branch(&mut u, root, &[b]);
    u.tick(0, &[]).unwrap();
    *target.borrow_mut() = Some(bg);
    let r = u.tick(10, &[]).unwrap();
    assert!(r.errors.is_empty(), "{:?}", r.errors);
    assert!(!u.contains(b) && !u.contains(bg));
    u.tick(20, &[]).unwrap();
    u.check_invariants().unwrap();
}

#[test]
fn behavior_deleting_its_own_branch_in_initialize() {
    let (mut u, root) = world();
    let target = Rc::new(RefCell::new(None));
    let b = deleter(&mut u, &target, true);
    let bg = branch(&mut u, root, &[b]);
    *target.borrow_mut() = Some(bg);
    let r = u.tick(0, &[]).unwrap();
    assert!(r.errors.is_empty(), "{:?}", r.errors);
    assert!(!u.contains(b));
    u.tick(10, &[]).unwrap();
    u.check_invariants().unwrap();
}

#[test]
fn behavior_deleting_a_later_behaviors_branch_in_the_same_tick() {
    let (mut u, root) = world();
    let target = Rc::new(RefCell::new(None));
    let first = deleter(&mut u, &target, false);
    let other = Rc::new(RefCell::new(None));
    let victim = deleter(&mut u, &other, false);
    branch(&mut u, root, &[first]);
    let bg = branch(&mut u, root, &[victim]);
    u.tick(0, &[]).unwrap();
    *target.borrow_mut() = Some(bg);
    let r = u.tick(10, &[]).unwrap();
    assert!(r.errors.is_empty(), "{:?}", r.errors);
    assert!(!r.processed.contains(&victim), "a deleted behavior does not run");
    assert!(!u.contains(victim));
    u.tick(20, &[]).unwrap();
    u.check_invariants().unwrap();
}

use scenegraph::pick::{PickShape, PickTool};

/// A live shape of `tris` triangles in the z = 0 plane along x, by reference with ALLOW_REF_DATA_WRITE.
fn live_strip(tris: usize) -> (VirtualUniverse, GeometryId) {
    let (mut u, root) = world();
    let g = u.add_geometry(strip(tris));
    u.set_geometry_capability(g, Capability::AllowRefDataWrite).unwrap();
    let s = u.new_shape(&[g], None).unwrap();
    branch(&mut u, root, &[s]);
    (u, g)
}

fn strip(tris: usize) -> GeometryArray {
    let mut c = Vec::new();
    for t in 0..tris {
        let x = t as f32;
        c.extend_from_slice(&[x, 0.0, 0.0, x + 1.0, 0.0, 0.0, x, 1.0, 0.0]);
    }
    GeometryBuilder::new(Primitive::Triangles).coordinates(c).by_reference().build().unwrap()
}

fn pick_everything(u: &VirtualUniverse) -> usize {
    let mut tool = PickTool::new(PickShape::ray(Vec3::new(0.25, 0.25, 5.0), Vec3::NEG_Z).unwrap());
    tool.pick_all(u).unwrap().len()
}

#[test]
fn geometry_updater_cannot_change_the_vertex_count() {
    for (before, replacement) in [(4, 1), (1, 4)] {
        let (mut u, g) = live_strip(before);
        assert_eq!(pick_everything(&u), 1);
        let small = strip(replacement).data().clone();
        let r = u.update_geometry(g, &mut |d: &mut VertexData| {
            *d = small.clone();
            0..1
        });
        assert!(matches!(r, Err(SceneGraphError::InvalidGeometry(_))), "{r:?}");
        assert_eq!(u.geometry(g).unwrap().vertex_count(), 3 * before);
        pick_everything(&u);
        u.check_invariants().unwrap();
    }
}

#[test]
fn geometry_updater_replacing_with_the_same_shape_changes_everything() {
    let (mut u, g) = live_strip(2);
    let mut same = u.geometry(g).unwrap().data().clone();
    same.set_coordinate(5, Vec3::new(9.0, 9.0, 9.0));
    let r = u.update_geometry(g, &mut |d: &mut VertexData| {
        *d = same.clone();
        0..1
    });
    assert_eq!(r.unwrap(), 0..6);
    assert_eq!(u.geometry(g).unwrap().bounds().upper, Vec3::splat(9.0));
}

#[test]
fn color_cube_of_a_non_finite_scale_does_not_panic() {
    for s in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        assert!(matches!(try_color_cube(s), Err(SceneGraphError::NonFinite { .. })));
        let g = color_cube(s);
        assert!(g.bounds().lower.is_finite() && g.bounds().upper.is_finite());
    }
    assert_eq!(color_cube(f32::INFINITY).bounds().upper, Vec3::splat(f32::MAX));
    assert_eq!(color_cube(f32::NAN).bounds().upper, Vec3::ZERO);
    assert_eq!(try_color_cube(0.5).unwrap().bounds().upper, Vec3::splat(0.5));
}

#[test]
fn copying_setters_refuse_a_start_that_overflows() {
    let mut u = VirtualUniverse::new();
    let g = GeometryBuilder::new(Primitive::Points)
        .coordinates(vec![0.0; 6])
        .normals(vec![0.0; 6])
        .colors3(vec![0.0; 6])
        .build()
        .unwrap();
    let g = u.add_geometry(g);
    assert!(u.set_coordinates(g, usize::MAX, &[1.0, 2.0, 3.0]).is_err());
    assert!(u.set_normals(g, usize::MAX, &[1.0, 2.0, 3.0]).is_err());
    assert!(u.set_colors(g, usize::MAX, &[1.0, 2.0, 3.0]).is_err());
    assert!(u.set_coordinates(g, usize::MAX / 2, &[1.0, 2.0, 3.0]).is_err());
    assert_eq!(u.geometry(g).unwrap().changes_since(0), None, "nothing recorded");
}

#[test]
fn too_many_texture_coordinate_sets_are_refused() {
    let mut b = GeometryBuilder::new(Primitive::Points).coordinates(vec![0.0; 3]);
    for _ in 0..256 {
        b = b.tex_coords2(vec![0.0; 2]);
    }
    assert!(matches!(b.build(), Err(SceneGraphError::InvalidGeometry(_))));
    let mut b = GeometryBuilder::new(Primitive::Points).coordinates(vec![0.0; 3]);
    for _ in 0..255 {
        b = b.tex_coords2(vec![0.0; 2]);
    }
    assert_eq!(b.build().unwrap().format().tex_coord_sets, 255);
}

#[test]
fn adding_a_clone_of_a_live_geometry_resets_its_live_state() {
    let (mut u, g) = live_strip(1);
    assert!(u.geometry(g).unwrap().is_live());
    let copy = u.add_geometry(u.geometry(g).unwrap().clone());
    assert!(!u.geometry(copy).unwrap().is_live());
    u.set_geometry_capability(copy, Capability::AllowCountWrite).unwrap();
    u.check_invariants().unwrap();
}

#[test]
fn detach_of_a_compiled_child_needs_the_capabilities_remove_child_needs() {
    for (detach_cap, children_write) in [(false, false), (true, false), (false, true), (true, true)] {
        let mut u = VirtualUniverse::new();
        let root = u.new_branch_group();
        let child = u.new_branch_group();
        if detach_cap {
            u.set_capability(child, Capability::AllowDetach).unwrap();
        }
        if children_write {
            u.set_capability(root, Capability::AllowChildrenWrite).unwrap();
        }
        u.add_child(root, child).unwrap();
        u.compile(root).unwrap();
        let by_remove = {
            let mut v = VirtualUniverse::new();
            let r = v.new_branch_group();
            let c = v.new_branch_group();
            if detach_cap {
                v.set_capability(c, Capability::AllowDetach).unwrap();
            }
            if children_write {
                v.set_capability(r, Capability::AllowChildrenWrite).unwrap();
            }
            v.add_child(r, c).unwrap();
            v.compile(r).unwrap();
            v.remove_child(r, 0).is_ok()
        };
        let r = u.detach(child);
        assert_eq!(r.is_ok(), detach_cap && children_write, "{detach_cap} {children_write}: {r:?}");
        assert_eq!(r.is_ok(), by_remove);
        assert_eq!(u.parent(child).unwrap().is_none(), r.is_ok(), "a refused detach changes nothing");
    }
    // Not live, not compiled: no capability needed, as in Java3D.
    let mut u = VirtualUniverse::new();
    let (root, child) = (u.new_branch_group(), u.new_branch_group());
    u.add_child(root, child).unwrap();
    u.detach(child).unwrap();
}

#[test]
fn elapsed_time_of_i64_max_never_fires() {
    struct Once(Rc<RefCell<u32>>);
    impl Behavior for Once {
        fn initialize(&mut self, _: &mut BehaviorContext<'_>) -> Option<WakeupCondition> {
            Some(WakeupCriterion::ElapsedTime(i64::MAX).into())
        }
        fn process_stimulus(&mut self, _: &mut BehaviorContext<'_>, _: &[WakeupCriterion]) -> Option<WakeupCondition> {
            *self.0.borrow_mut() += 1;
            None
        }
    }
    let (mut u, root) = world();
    let runs = Rc::new(RefCell::new(0));
    let b = u.new_behavior(Box::new(Once(runs.clone())), big()).unwrap();
    branch(&mut u, root, &[b]);
    u.tick(1000, &[]).unwrap();
    u.tick(2000, &[]).unwrap();
    u.tick(i64::MAX - 1, &[]).unwrap();
    assert_eq!(*runs.borrow(), 0);
}

#[test]
fn alpha_arithmetic_does_not_wrap() {
    use scenegraph::interpolate::Alpha;
    let mut a = Alpha::new(-1, 1000).unwrap();
    a.set_start_time(1000);
    assert_eq!(a.value(i64::MIN), a.value(-1_000_000));
    assert_eq!(a.value(i64::MIN), 0.0);
    a.set_start_time(i64::MIN);
    assert!(a.value(i64::MAX).is_finite());
    let mut once = Alpha::new(1, 1000).unwrap();
    once.set_start_time(i64::MAX);
    assert!(!once.finished(i64::MIN), "before the start");
    // Resuming would move the start time past i64::MAX: refused, nothing changes.
    let mut p = Alpha::new(-1, 1000).unwrap();
    p.set_start_time(i64::MAX - 10);
    p.pause(1).unwrap();
    assert!(p.resume(i64::MAX).is_err());
    assert_eq!(p.start_time(), i64::MAX - 10);
    assert!(p.is_paused());
    p.resume(5).unwrap();
    assert_eq!(p.start_time(), i64::MAX - 6);
}

#[test]
fn one_nan_mouse_position_does_not_poison_the_orbit() {
    let mut o = OrbitBehavior::new(NodeId::default(), Vec3::ZERO, 5.0);
    let before = o.transform();
    o.handle(&InputEvent::MouseButton { button: MouseButton::Left, pressed: true, x: 10.0, y: 10.0 });
    o.handle(&InputEvent::MouseMoved { x: f32::NAN, y: 10.0 });
    o.handle(&InputEvent::MouseWheel { delta: f32::INFINITY });
    o.handle(&InputEvent::MouseMoved { x: f32::INFINITY, y: f32::NEG_INFINITY });
    assert!(o.transform().is_finite());
    assert_eq!(o.transform(), before);
    o.handle(&InputEvent::MouseMoved { x: 20.0, y: 10.0 });
    assert!(o.transform().is_finite() && o.transform() != before, "still responds");
    for b in [MouseButton::Right, MouseButton::Middle] {
        o.handle(&InputEvent::MouseButton { button: b, pressed: true, x: f32::NAN, y: 0.0 });
        o.handle(&InputEvent::MouseMoved { x: 1e38, y: -1e38 });
        o.handle(&InputEvent::MouseMoved { x: -1e38, y: 1e38 });
        assert!(o.transform().is_finite());
    }
}

#[test]
fn pick_shape_literals_are_validated_at_the_pick() {
    use scenegraph::pick::PickMode;
    let (u, _) = live_strip(2);
    let nan = Vec3::new(f32::NAN, 0.0, 0.0);
    let inf = Vec3::new(0.0, f32::INFINITY, 0.0);
    let bad = [
        PickShape::Ray { origin: nan.into(), direction: Vec3::Z.into() },
        PickShape::Ray { origin: Vec3::ZERO.into(), direction: inf.into() },
        PickShape::Ray { origin: Vec3::ZERO.into(), direction: Vec3::ZERO.into() },
        PickShape::Ray { origin: Vec3::ZERO.into(), direction: Vec3::splat(3.0).into() },
        PickShape::Segment { start: Vec3::ONE.into(), end: Vec3::ONE.into() },
        PickShape::Segment { start: Vec3::splat(-3e38).into(), end: Vec3::splat(3e38).into() },
        PickShape::Point { point: inf.into() },
        PickShape::CylinderRay { origin: Vec3::ZERO.into(), direction: Vec3::Z.into(), radius: f32::NAN },
        PickShape::CylinderSegment { start: nan.into(), end: Vec3::ONE.into(), radius: 1.0 },
        PickShape::ConeRay { origin: Vec3::ZERO.into(), direction: Vec3::ZERO.into(), half_angle: 0.3 },
        PickShape::ConeRay { origin: Vec3::ZERO.into(), direction: Vec3::Z.into(), half_angle: f32::NAN },
        PickShape::ConeSegment { start: Vec3::ONE.into(), end: Vec3::ONE.into(), half_angle: 0.3 },
        PickShape::Bounds(Bounds::Sphere(BoundingSphere { center: nan, radius: 1.0 })),
    ];
    for shape in bad {
        for mode in [PickMode::Bounds, PickMode::Geometry] {
            let mut tool = PickTool::new(shape.clone());
            tool.set_mode(mode);
            assert!(tool.pick_all(&u).is_err(), "{shape:?} {mode:?}");
            assert!(tool.pick_any(&u).is_err(), "{shape:?} {mode:?}");
            assert!(tool.pick_closest(&u).is_err(), "{shape:?} {mode:?}");
            assert!(shape.validate().is_err());
        }
    }
    let good = PickShape::ray(Vec3::new(0.25, 0.25, 5.0), Vec3::new(0.0, 0.0, -2.0)).unwrap();
    good.validate().unwrap();
    assert_eq!(PickTool::new(good).pick_all(&u).unwrap().len(), 1);
}

#[test]
fn a_nan_vertex_is_skipped_by_the_pick_bvh() {
    for bad in [f32::NAN, f32::INFINITY] {
        let (mut u, g) = live_strip(8);
        assert_eq!(pick_everything(&u), 1, "the BVH before the NaN");
        let r = u.update_geometry(g, &mut |d: &mut VertexData| {
            d.set_coordinate(4, Vec3::new(bad, 0.0, 0.0));
            d.set_coordinate(20, Vec3::splat(bad));
            0..24
        });
        assert!(matches!(r, Err(SceneGraphError::NonFinite { .. })));
        // Refitted, then rebuilt from scratch by a fresh tool.
        assert_eq!(pick_everything(&u), 1);
        let mut tool = PickTool::new(PickShape::ray(Vec3::new(1.25, 0.25, 5.0), Vec3::NEG_Z).unwrap());
        let hits = tool.pick_all(&u).unwrap();
        assert!(hits.iter().all(|h| h.closest_distance.is_none_or(f64::is_finite)));
        let mut tool = PickTool::new(PickShape::ray(Vec3::new(7.25, 0.25, 5.0), Vec3::NEG_Z).unwrap());
        assert_eq!(tool.pick_all(&u).unwrap().len(), 1, "the other triangles are still there");
    }
}

/// A root-relative and world check of every stored transform and bound (what the fuzz test checks too).
fn all_finite(u: &mut VirtualUniverse) {
    for i in u.instances() {
        assert!(i.local_to_vworld.is_finite(), "{i:?}");
        let b = u.bounds(i.path.node).unwrap().to_box();
        assert!(b.is_empty() || (b.lower.is_finite() && b.upper.is_finite()), "{b:?}");
    }
}

#[test]
fn non_finite_transforms_are_refused_or_replaced() {
    let mut u = VirtualUniverse::new();
    let nan = Transform3D::rot_x(f32::NAN);
    assert!(!nan.is_finite());
    assert!(matches!(u.try_new_transform_group(nan), Err(SceneGraphError::NonFinite { .. })));
    let tg = u.new_transform_group(nan);
    assert_eq!(u.transform(tg).unwrap(), Transform3D::IDENTITY, "replaced by the identity");
    // Transforms are f64: 1e30² is a value; the graph refuses it as a world transform f32 cannot hold.
    let big = Transform3D::from_scale(1e30).unwrap();
    assert!((big * big).is_finite());
    assert!(matches!(u.set_transform(tg, big * big), Err(SceneGraphError::NonFinite { .. })));
    let huge = Transform3D::from_dmat4(glam::DMat4::from_scale(glam::DVec3::splat(1e200))).unwrap();
    assert!(!(huge * huge).is_finite());
    assert!(matches!(huge.checked_mul(&huge), Err(SceneGraphError::NonFinite { .. })));
    assert!(u.set_transform(tg, huge * huge).is_err());
}

#[test]
fn nested_scales_that_overflow_the_world_transform_are_refused() {
    let (mut u, root) = world();
    let big = Transform3D::from_scale(1e20).unwrap();
    let outer = u.new_transform_group(big);
    let inner = u.new_transform_group(big);
    u.set_capability(inner, Capability::AllowTransformWrite).unwrap();
    let leaf = u.new_transform_group(Transform3D::IDENTITY);
    let cube = u.add_geometry(color_cube(1.0));
    let shape = u.new_shape(&[cube], None).unwrap();
    u.add_child(leaf, shape).unwrap();
    u.add_child(inner, leaf).unwrap();
    assert!(matches!(u.add_child(outer, inner), Err(SceneGraphError::NonFinite { .. })));
    assert!(u.parent(inner).unwrap().is_none(), "a refused add changes nothing");
    // With a small inner transform the branch goes in; growing it later is refused.
    u.set_transform(inner, Transform3D::from_scale(10.0).unwrap()).unwrap();
    u.add_child(outer, inner).unwrap();
    branch(&mut u, root, &[outer]);
    assert!(matches!(u.set_transform(inner, big), Err(SceneGraphError::NonFinite { .. })));
    assert_eq!(u.transform(inner).unwrap(), Transform3D::from_scale(10.0).unwrap());
    u.update();
    all_finite(&mut u);
    assert!(u.local_to_vworld(shape).unwrap().is_finite());
}

#[test]
fn far_locales_and_links_that_overflow_are_refused() {
    let mut u = VirtualUniverse::new();
    assert!(u.add_locale(glam::DVec3::new(1e39, 0.0, 0.0)).is_err());
    let far = u.add_locale(glam::DVec3::new(3e38, 0.0, 0.0)).unwrap();
    let bg = u.new_branch_group();
    let tg = u.new_transform_group(Transform3D::from_translation(Vec3::new(3e38, 0.0, 0.0)).unwrap());
    u.add_child(bg, tg).unwrap();
    assert!(matches!(u.add_branch_graph(far, bg), Err(SceneGraphError::NonFinite { .. })));
    assert!(!u.is_live(bg).unwrap());
    u.add_branch_graph(u.default_locale(), bg).unwrap();
    // A SharedGroup with a big scale, reached through a Link under another big scale.
    let mut u = VirtualUniverse::new();
    let sg = u.new_shared_group();
    let inside = u.new_transform_group(Transform3D::from_scale(1e20).unwrap());
    u.add_child(sg, inside).unwrap();
    let root = u.new_branch_group();
    let outer = u.new_transform_group(Transform3D::from_scale(1e20).unwrap());
    let link = u.new_link(None).unwrap();
    u.add_child(outer, link).unwrap();
    u.add_child(root, outer).unwrap();
    assert!(matches!(u.set_link_target(link, Some(sg)), Err(SceneGraphError::NonFinite { .. })));
    assert!(u.links_of(sg).unwrap().is_empty());
}

#[test]
fn bounds_of_a_huge_shape_under_a_rotation_stay_finite() {
    let (mut u, root) = world();
    let g = GeometryBuilder::new(Primitive::Triangles)
        .coordinates(vec![-3e38, -3e38, -3e38, 3e38, 3e38, 3e38, 3e38, -3e38, 0.0])
        .build()
        .unwrap();
    let g = u.add_geometry(g);
    let shape = u.new_shape(&[g], None).unwrap();
    let tg = u.new_transform_group(Transform3D::rot_y(0.7));
    u.add_child(tg, shape).unwrap();
    branch(&mut u, root, &[tg]);
    u.update();
    let b = u.bounds(tg).unwrap().to_box();
    assert!(b.lower.is_finite() && b.upper.is_finite(), "{b:?}");
    assert_eq!(b.upper.x, f32::MAX, "saturated");
    let s = BoundingSphere { center: Vec3::splat(3e38), radius: 3e38 };
    let t = s.transformed(&Transform3D::from_scale(10.0).unwrap().matrix());
    assert!(t.center.is_finite() && t.radius.is_finite());
    all_finite(&mut u);
}

#[test]
fn handles_of_another_universe_are_refused() {
    let mut a = VirtualUniverse::new();
    let mut b = VirtualUniverse::new();
    let (na, nb) = (a.new_group(), b.new_group());
    let (ga, gb) = (a.add_geometry(color_cube(1.0)), b.add_geometry(color_cube(2.0)));
    let aa = a.add_appearance(Appearance::default());
    b.add_appearance(Appearance::default());
    assert_ne!(na, nb, "equal slots, different universes");
    assert!(matches!(b.node_kind(na), Err(SceneGraphError::StaleHandle { kind: "node" })));
    assert!(!b.contains(na));
    assert!(b.add_child(nb, na).is_err());
    assert!(b.delete_subgraph(na).is_err());
    assert!(matches!(b.geometry(ga), Err(SceneGraphError::StaleHandle { .. })));
    assert!(b.geometry_users(ga).is_err());
    assert!(b.remove_geometry(ga).is_err());
    assert!(b.new_shape(&[ga], None).is_err());
    assert!(b.appearance(aa).is_err());
    assert!(b.locale(a.default_locale()).is_err());
    let bg = b.new_branch_group();
    assert!(b.add_branch_graph(a.default_locale(), bg).is_err());
    assert!(b.node_kind(NodeId::default()).is_err());
    // Their own handles still work.
    assert!(b.node_kind(nb).is_ok() && b.geometry(gb).is_ok() && a.node_kind(na).is_ok());
    b.check_invariants().unwrap();
}

#[test]
fn geometry_spanning_the_f32_range_picks_on_itself_with_finite_distances() {
    // Each of these gave a NaN distance, the pick's origin as a hit, or a panic in the BVH builder.
    let (mut u, root) = world();
    let line =
        GeometryBuilder::new(Primitive::Lines).coordinates(vec![-3e38, 0.5, 1.0, 3e38, 0.5, 1.0]).build().unwrap();
    let tri = GeometryBuilder::new(Primitive::Triangles)
        .coordinates(vec![-3e38, -3e38, -3e38, 3e38, 3e38, 3e38, 3e38, -3e38, 0.0])
        .build()
        .unwrap();
    let cube = color_cube(f32::INFINITY);
    let mut shapes = Vec::new();
    for g in [line, tri, cube] {
        let g = u.add_geometry(g);
        shapes.push(u.new_shape(&[g], None).unwrap());
    }
    branch(&mut u, root, &shapes);
    let shapes_and_points = [
        (PickShape::bounds(BoundingBox::new(Vec3::new(-1.0, 0.0, 0.5), Vec3::new(1.0, 1.0, 1.5)).unwrap()).unwrap(), 0),
        (PickShape::bounds(BoundingSphere::new(Vec3::new(0.2, 0.5, 1.0), 0.5).unwrap()).unwrap(), 0),
        (PickShape::cylinder_ray(Vec3::new(0.0, 0.5, 10.0), Vec3::NEG_Z, 0.1).unwrap(), 0),
        (PickShape::segment(Vec3::new(0.0, 0.0, 10.0), Vec3::new(0.0, 0.0, -10.0)).unwrap(), 1),
    ];
    for (shape, on) in shapes_and_points {
        let mut tool = PickTool::new(shape.clone());
        tool.set_mode(PickMode::Geometry);
        let hits = tool.pick_all(&u).unwrap();
        assert!(hits.iter().any(|h| h.node == Some(shapes[on])), "{shape:?}: {hits:?}");
        for h in &hits {
            assert!(h.closest_distance.is_some_and(f64::is_finite), "{shape:?}: {h:?}");
            for i in &h.intersections {
                assert!(i.point.is_finite() && i.distance.is_finite(), "{shape:?}: {i:?}");
                // The shape met is met near the origin (the cube's faces lie at ±f32::MAX).
                if h.node == Some(shapes[on]) {
                    assert!(i.point.abs().max_element() < 20.0, "{shape:?}: {i:?}");
                }
            }
        }
    }
}
