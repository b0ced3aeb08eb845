//! The behavior scheduler's semantics and the interpolators, on an explicit clock.

use std::cell::RefCell;
use std::rc::Rc;

use glam::{Mat4, Quat, Vec3};
use scenegraph::behavior::*;
use scenegraph::interpolate::*;
use scenegraph::pick::CollisionMode;
use scenegraph::*;

type Log = Rc<RefCell<Vec<(u64, &'static str, Vec<WakeupCriterion>)>>>;

/// Logs every wake-up and re-arms the same condition; posts `post` each time when set.
struct Probe {
    name: &'static str,
    log: Log,
    cond: WakeupCondition,
    post: Option<i32>,
}

impl Behavior for Probe {
    fn initialize(&mut self, ctx: &mut BehaviorContext<'_>) -> Option<WakeupCondition> {
        self.log.borrow_mut().push((ctx.frame, "init", vec![]));
        Some(self.cond.clone())
    }
    fn process_stimulus(&mut self, ctx: &mut BehaviorContext<'_>, t: &[WakeupCriterion]) -> Option<WakeupCondition> {
        self.log.borrow_mut().push((ctx.frame, self.name, t.to_vec()));
        if let Some(id) = self.post {
            ctx.post_id(id);
        }
        Some(self.cond.clone())
    }
}

fn big() -> Option<Bounds> {
    Some(BoundingSphere::new(Vec3::ZERO, 1000.0).unwrap().into())
}

/// A live universe with a view platform under a movable TransformGroup.
fn world() -> (VirtualUniverse, NodeId, NodeId) {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    u.set_all_capabilities(root).unwrap();
    let eye = u.new_transform_group(Transform3D::IDENTITY);
    u.set_capability(eye, Capability::AllowTransformWrite).unwrap();
    u.set_capability(eye, Capability::AllowChildrenExtend).unwrap();
    let vp = u.new_view_platform(ViewPlatform { activation_radius: 10.0 }).unwrap();
    u.add_child(eye, vp).unwrap();
    u.add_child(root, eye).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    (u, root, eye)
}

fn attach(u: &mut VirtualUniverse, root: NodeId, nodes: &[NodeId]) {
    let bg = u.new_branch_group();
    for &n in nodes {
        u.add_child(bg, n).unwrap();
    }
    u.add_child(root, bg).unwrap();
}

fn probe(
    u: &mut VirtualUniverse,
    log: &Log,
    name: &'static str,
    cond: WakeupCondition,
    bounds: Option<Bounds>,
) -> NodeId {
    u.new_behavior(Box::new(Probe { name, log: log.clone(), cond, post: None }), bounds).unwrap()
}

#[test]
fn frames_time_order_and_disabling() {
    let (mut u, root, _) = world();
    let log: Log = Default::default();
    let every = probe(&mut u, &log, "every", WakeupCriterion::ElapsedFrames(0).into(), big());
    let third = probe(&mut u, &log, "third", WakeupCriterion::ElapsedFrames(2).into(), big());
    let timed = probe(&mut u, &log, "timed", WakeupCriterion::ElapsedTime(100).into(), big());
    let early = probe(&mut u, &log, "early", WakeupCriterion::ElapsedFrames(0).into(), big());
    u.set_scheduling_interval(early, 1).unwrap();
    assert!(u.set_scheduling_interval(early, 10).is_err());
    attach(&mut u, root, &[every, third, timed, early]);
    for f in 0..7 {
        u.tick(f * 40, &[]).unwrap();
    }
    let log = log.borrow();
    let at = |frame: u64| log.iter().filter(|e| e.0 == frame && e.1 != "init").map(|e| e.1).collect::<Vec<_>>();
    assert_eq!(log.iter().filter(|e| e.1 == "init").count(), 4, "all initialized on the first tick");
    assert!(log.iter().filter(|e| e.1 == "init").all(|e| e.0 == 1));
    // Frame 2: the every-frame ones, the lower scheduling interval first.
    assert_eq!(at(2), vec!["early", "every"]);
    // ElapsedFrames(2) armed at frame 1 fires at frame 4, then 7.
    assert!(at(4).contains(&"third") && at(7).contains(&"third") && !at(5).contains(&"third"));
    // ElapsedTime(100) armed at t = 0 fires at the first tick with t ≥ 100 (frame 4, t = 120), then t ≥ 220 (frame 7).
    assert!(at(4).contains(&"timed") && at(7).contains(&"timed") && !at(6).contains(&"timed"));
    drop(log);
    u.set_behavior_enable(every, false).unwrap();
    let r = u.tick(400, &[]).unwrap();
    assert!(!r.processed.contains(&every));
    assert!(u.tick(399, &[]).is_err(), "the clock never goes back");
}

#[test]
fn activation_follows_the_view_platform() {
    let (mut u, root, eye) = world();
    let log: Log = Default::default();
    let far: Bounds = BoundingSphere::new(Vec3::new(100.0, 0.0, 0.0), 5.0).unwrap().into();
    let b = probe(
        &mut u,
        &log,
        "act",
        WakeupCondition::Or(vec![WakeupCriterion::Activation, WakeupCriterion::Deactivation]),
        Some(far),
    );
    let never = probe(&mut u, &log, "never", WakeupCriterion::ElapsedFrames(0).into(), None);
    attach(&mut u, root, &[b, never]);
    u.tick(0, &[]).unwrap();
    u.tick(10, &[]).unwrap();
    assert!(!u.is_behavior_active(b).unwrap());
    u.set_transform(eye, Transform3D::from_translation(Vec3::new(90.0, 0.0, 0.0)).unwrap()).unwrap();
    let r = u.tick(20, &[]).unwrap();
    assert_eq!(r.processed, vec![b]);
    assert!(u.is_behavior_active(b).unwrap());
    u.set_transform(eye, Transform3D::IDENTITY).unwrap();
    let r = u.tick(30, &[]).unwrap();
    assert_eq!(r.processed, vec![b], "deactivation is delivered");
    let kinds: Vec<_> = log.borrow().iter().filter(|e| e.1 == "act").map(|e| e.2.clone()).collect();
    // A bounding leaf that moves with the eye keeps a behavior scheduled wherever the eye goes.
    let leaf = u.new_bounding_leaf(BoundingSphere::new(Vec3::ZERO, 1.0).unwrap().into()).unwrap();
    let follower = probe(&mut u, &log, "follower", WakeupCriterion::ElapsedFrames(0).into(), None);
    u.set_scheduling_bounding_leaf(follower, Some(leaf)).unwrap();
    assert!(u.set_scheduling_bounding_leaf(follower, Some(root)).is_err());
    let carrier = u.new_branch_group();
    u.add_child(carrier, leaf).unwrap();
    u.add_child(eye, carrier).unwrap();
    attach(&mut u, root, &[follower]);
    u.set_transform(eye, Transform3D::from_translation(Vec3::new(500.0, 0.0, 0.0)).unwrap()).unwrap();
    u.tick(40, &[]).unwrap();
    assert!(u.tick(50, &[]).unwrap().processed.contains(&follower));
    let log = log.borrow();
    assert_eq!(kinds, vec![vec![WakeupCriterion::Activation], vec![WakeupCriterion::Deactivation]]);
    assert!(!log.iter().any(|e| e.1 == "never"), "no scheduling bounds: never scheduled");
}

#[test]
fn posts_transform_changes_and_combinators() {
    let (mut u, root, eye) = world();
    let log: Log = Default::default();
    let sender = u
        .new_behavior(
            Box::new(Probe {
                name: "sender",
                log: log.clone(),
                cond: WakeupCriterion::ElapsedFrames(1).into(),
                post: Some(42),
            }),
            big(),
        )
        .unwrap();
    let listener =
        probe(&mut u, &log, "listener", WakeupCriterion::BehaviorPost { behavior: Some(sender), id: 42 }.into(), big());
    let other_id =
        probe(&mut u, &log, "wrong-id", WakeupCriterion::BehaviorPost { behavior: None, id: 7 }.into(), big());
    let watcher = probe(&mut u, &log, "watcher", WakeupCriterion::TransformChange(eye).into(), big());
    let both = probe(
        &mut u,
        &log,
        "both",
        WakeupCondition::And(vec![
            WakeupCriterion::TransformChange(eye),
            WakeupCriterion::BehaviorPost { behavior: None, id: 0 },
        ]),
        big(),
    );
    attach(&mut u, root, &[sender, listener, other_id, watcher, both]);
    for f in 0..6 {
        if f == 4 {
            u.set_transform(eye, Transform3D::rot_y(0.1)).unwrap();
        }
        u.tick(f * 10, &[]).unwrap();
    }
    let log = log.borrow();
    let frames = |name: &str| log.iter().filter(|e| e.1 == name).map(|e| e.0).collect::<Vec<_>>();
    // The sender runs at frames 3 and 5 (ElapsedFrames(1) armed at 1); its posts wake the listener a tick later.
    assert_eq!(frames("sender"), vec![3, 5]);
    assert_eq!(frames("listener"), vec![4, 6]);
    assert!(frames("wrong-id").is_empty());
    assert_eq!(frames("watcher"), vec![5]);
    // And: the post of frame 3 (seen at 4) and the transform change (seen at 5) are both remembered.
    assert_eq!(frames("both"), vec![5]);
}

#[test]
fn input_view_platform_regions_and_collisions() {
    let (mut u, root, eye) = world();
    let log: Log = Default::default();
    let keys = probe(&mut u, &log, "keys", WakeupCriterion::Input(InputMask::KEYS).into(), big());
    let region: Bounds = BoundingBox::new(Vec3::new(4.0, -1.0, -1.0), Vec3::new(6.0, 1.0, 1.0)).unwrap().into();
    let enter = probe(&mut u, &log, "enter", WakeupCriterion::ViewPlatformEntry(region.clone()).into(), big());
    let exit = probe(&mut u, &log, "exit", WakeupCriterion::ViewPlatformExit(region).into(), big());
    // A cube that the eye's cube will bump into.
    let cube = u.add_geometry(color_cube(0.5));
    let wall_tg = u.new_transform_group(Transform3D::from_translation(Vec3::new(5.0, 0.0, 0.0)).unwrap());
    let wall = u.new_shape(&[cube], None).unwrap();
    u.add_child(wall_tg, wall).unwrap();
    let body = u.new_shape(&[cube], None).unwrap();
    let hit = probe(
        &mut u,
        &log,
        "hit",
        WakeupCondition::Or(vec![
            WakeupCriterion::CollisionEntry(CollisionArmed::Node(body), CollisionMode::Geometry),
            WakeupCriterion::CollisionExit(CollisionArmed::Node(body), CollisionMode::Geometry),
        ]),
        big(),
    );
    attach(&mut u, root, &[keys, enter, exit, wall_tg, hit]);
    let body_bg = u.new_branch_group();
    u.add_child(body_bg, body).unwrap();
    u.add_child(eye, body_bg).unwrap();
    u.tick(0, &[]).unwrap();
    u.tick(10, &[InputEvent::MouseWheel { delta: 1.0 }]).unwrap();
    u.tick(20, &[InputEvent::KeyPressed(Key::Up)]).unwrap();
    u.set_transform(eye, Transform3D::from_translation(Vec3::new(5.0, 0.0, 0.0)).unwrap()).unwrap();
    u.tick(30, &[]).unwrap();
    u.set_transform(eye, Transform3D::IDENTITY).unwrap();
    u.tick(40, &[]).unwrap();
    let log = log.borrow();
    let frames = |name: &str| log.iter().filter(|e| e.1 == name).map(|e| e.0).collect::<Vec<_>>();
    assert_eq!(frames("keys"), vec![3], "mouse input does not wake a key mask");
    assert_eq!(frames("enter"), vec![4]);
    assert_eq!(frames("exit"), vec![5]);
    let hits: Vec<_> = log.iter().filter(|e| e.1 == "hit").map(|e| (e.0, e.2.clone())).collect();
    assert_eq!(hits.len(), 2, "{hits:?}");
    assert!(matches!(hits[0].1[0], WakeupCriterion::CollisionEntry(..)) && hits[0].0 == 4);
    assert!(matches!(hits[1].1[0], WakeupCriterion::CollisionExit(..)) && hits[1].0 == 5);
}

fn run_interpolator(u: &mut VirtualUniverse, root: NodeId, b: Box<dyn Behavior>, times: &[i64]) -> NodeId {
    let n = u.new_behavior(b, big()).unwrap();
    attach(u, root, &[n]);
    for &t in times {
        u.tick(t, &[]).unwrap();
    }
    n
}

#[test]
fn transform_interpolators_at_zero_one_and_between() {
    let axis = Transform3D::rot_z(std::f32::consts::FRAC_PI_2);
    let alpha = || Alpha::builder().loop_count(1).increasing(1000, 0).build().unwrap();
    type Make<'a> = Box<dyn Fn(NodeId) -> Box<dyn Behavior> + 'a>;
    type Case<'a> = (&'a str, Make<'a>, Vec<(f32, Mat4)>);
    let cases: Vec<Case> = vec![
        (
            "position",
            Box::new(move |t| Box::new(PositionInterpolator::new(alpha(), t, axis, 1.0, 3.0).unwrap())),
            // Along the axis's x, which the axis turns into world y.
            vec![
                (0.0, Mat4::from_translation(Vec3::Y)),
                (0.5, Mat4::from_translation(Vec3::Y * 2.0)),
                (1.0, Mat4::from_translation(Vec3::Y * 3.0)),
            ],
        ),
        (
            "rotation",
            Box::new(|t| {
                Box::new(
                    RotationInterpolator::new(alpha(), t, Transform3D::IDENTITY, 0.0, std::f32::consts::PI).unwrap(),
                )
            }),
            vec![
                (0.0, Mat4::IDENTITY),
                (0.5, Mat4::from_rotation_y(std::f32::consts::FRAC_PI_2)),
                (1.0, Mat4::from_rotation_y(std::f32::consts::PI)),
            ],
        ),
        (
            "scale",
            Box::new(|t| Box::new(ScaleInterpolator::new(alpha(), t, Transform3D::IDENTITY, 1.0, 3.0).unwrap())),
            vec![
                (0.0, Mat4::IDENTITY),
                (0.5, Mat4::from_scale(Vec3::splat(2.0))),
                (1.0, Mat4::from_scale(Vec3::splat(3.0))),
            ],
        ),
        (
            "position path",
            Box::new(|t| {
                Box::new(
                    PositionPathInterpolator::position_path(
                        alpha(),
                        t,
                        Transform3D::IDENTITY,
                        vec![0.0, 0.8, 1.0],
                        vec![Vec3::ZERO, Vec3::X * 8.0, Vec3::X * 9.0],
                    )
                    .unwrap(),
                )
            }),
            vec![
                (0.0, Mat4::IDENTITY),
                (0.4, Mat4::from_translation(Vec3::X * 4.0)),
                (0.9, Mat4::from_translation(Vec3::X * 8.5)),
                (1.0, Mat4::from_translation(Vec3::X * 9.0)),
            ],
        ),
        (
            "rotation path",
            Box::new(|t| {
                Box::new(
                    RotationPathInterpolator::rotation_path(
                        alpha(),
                        t,
                        Transform3D::IDENTITY,
                        vec![0.0, 1.0],
                        vec![Quat::IDENTITY, Quat::from_rotation_z(1.0)],
                    )
                    .unwrap(),
                )
            }),
            vec![(0.0, Mat4::IDENTITY), (0.5, Mat4::from_rotation_z(0.5)), (1.0, Mat4::from_rotation_z(1.0))],
        ),
        (
            "rot-pos path",
            Box::new(|t| {
                Box::new(
                    RotPosPathInterpolator::rot_pos_path(
                        alpha(),
                        t,
                        Transform3D::IDENTITY,
                        vec![0.0, 1.0],
                        vec![Quat::IDENTITY, Quat::from_rotation_y(1.0)],
                        vec![Vec3::ZERO, Vec3::Y],
                    )
                    .unwrap(),
                )
            }),
            vec![
                (0.0, Mat4::IDENTITY),
                (0.5, Mat4::from_rotation_translation(Quat::from_rotation_y(0.5), Vec3::Y * 0.5)),
            ],
        ),
        (
            "tcb spline",
            Box::new(|t| {
                let k = |knot: f32, x: f32| TcbKeyFrame {
                    tension: 1.0,
                    ..TcbKeyFrame::new(knot, Vec3::X * x, Quat::IDENTITY, Vec3::ONE)
                };
                Box::new(
                    TcbSplinePathInterpolator::tcb_spline(
                        alpha(),
                        t,
                        Transform3D::IDENTITY,
                        vec![k(0.0, 0.0), k(1.0, 2.0)],
                    )
                    .unwrap(),
                )
            }),
            // Tension 1: zero tangents, so the segment is a smoothstep: 2·(3u² − 2u³) at u = 0.5 is 1.
            vec![
                (0.0, Mat4::IDENTITY),
                (0.5, Mat4::from_translation(Vec3::X)),
                (1.0, Mat4::from_translation(Vec3::X * 2.0)),
            ],
        ),
        (
            "rot-pos-scale path",
            Box::new(|t| {
                Box::new(
                    RotPosScalePathInterpolator::rot_pos_scale_path(
                        alpha(),
                        t,
                        Transform3D::IDENTITY,
                        vec![0.0, 0.5, 1.0],
                        vec![Quat::IDENTITY, Quat::from_rotation_x(1.0), Quat::from_rotation_x(2.0)],
                        vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0)],
                        vec![1.0, 2.0, 4.0],
                    )
                    .unwrap(),
                )
            }),
            vec![
                (0.0, Mat4::IDENTITY),
                (
                    0.25,
                    Mat4::from_scale_rotation_translation(Vec3::splat(1.5), Quat::from_rotation_x(0.5), Vec3::X * 0.5),
                ),
                (
                    1.0,
                    Mat4::from_scale_rotation_translation(
                        Vec3::splat(4.0),
                        Quat::from_rotation_x(2.0),
                        Vec3::new(1.0, 1.0, 0.0),
                    ),
                ),
            ],
        ),
    ];
    for (name, make, expect) in cases {
        for (a, m) in expect {
            let (mut u, root, _) = world();
            let tg = u.new_transform_group(Transform3D::IDENTITY);
            u.set_capability(tg, Capability::AllowTransformWrite).unwrap();
            attach(&mut u, root, &[tg]);
            // Tick at 0 initializes; the next tick at alpha's time writes.
            run_interpolator(&mut u, root, make(tg), &[0, (a * 1000.0) as i64]);
            let got = u.transform(tg).unwrap().matrix();
            assert!(got.abs_diff_eq(m, 1e-5), "{name} at {a}: {got:?} vs {m:?}");
        }
    }
}

#[test]
fn interpolators_write_only_when_alpha_changes_and_need_capabilities() {
    let (mut u, root, _) = world();
    let tg = u.new_transform_group(Transform3D::IDENTITY);
    u.set_capability(tg, Capability::AllowTransformWrite).unwrap();
    attach(&mut u, root, &[tg]);
    let paused = {
        let mut a = Alpha::default();
        a.pause(250).unwrap();
        a
    };
    run_interpolator(
        &mut u,
        root,
        Box::new(RotationInterpolator::new(paused, tg, Transform3D::IDENTITY, 0.0, 4.0).unwrap()),
        &[0, 10],
    );
    let v = u.change_version();
    u.tick(20, &[]).unwrap();
    u.tick(30, &[]).unwrap();
    assert_eq!(u.change_version(), v, "a paused alpha does not change, so nothing is written");
    assert!(u.transform(tg).unwrap().matrix().abs_diff_eq(Mat4::from_rotation_y(1.0), 1e-6));
    // Without the capability the write is refused and reported.
    let locked = u.new_transform_group(Transform3D::IDENTITY);
    attach(&mut u, root, &[locked]);
    let n = u
        .new_behavior(
            Box::new(RotationInterpolator::new(Alpha::default(), locked, Transform3D::IDENTITY, 0.0, 1.0).unwrap()),
            big(),
        )
        .unwrap();
    attach(&mut u, root, &[n]);
    u.tick(40, &[]).unwrap();
    let r = u.tick(50, &[]).unwrap();
    assert!(r.errors.iter().any(|(b, e)| *b == n && matches!(e, SceneGraphError::CapabilityNotSet { .. })));
}

#[test]
fn color_transparency_switch_and_morph_interpolators() {
    let (mut u, root, _) = world();
    let app = u.add_appearance(Appearance::new());
    u.set_appearance_capability(app, Capability::AllowMaterialWrite).unwrap();
    u.set_appearance_capability(app, Capability::AllowTransparencyAttributesWrite).unwrap();
    let g = u.add_geometry(color_cube(1.0));
    let shape = u.new_shape(&[g], Some(app)).unwrap();
    let sw = u.new_switch(WhichChild::None);
    u.set_capability(sw, Capability::AllowSwitchWrite).unwrap();
    for _ in 0..5 {
        let c = u.new_group();
        u.add_child(sw, c).unwrap();
    }
    let tri = |z: f32| {
        GeometryBuilder::new(Primitive::Triangles)
            .coordinates(vec![0.0, 0.0, z, 1.0, 0.0, z, 0.0, 1.0, z])
            .build()
            .unwrap()
    };
    let gs: Vec<GeometryId> = (0..3).map(|i| u.add_geometry(tri(i as f32))).collect();
    let morph = u.new_morph(&gs, &[1.0, 0.0, 0.0], None).unwrap();
    u.set_capability(morph, Capability::AllowWeightsWrite).unwrap();
    attach(&mut u, root, &[shape, sw, morph]);
    let alpha = || Alpha::builder().loop_count(1).increasing(1000, 0).build().unwrap();
    let ci = ColorInterpolator::new(alpha(), app, Vec3::X, Vec3::Z).unwrap();
    assert_eq!(ci.color_at(0.25), Vec3::new(0.75, 0.0, 0.25));
    let ti = TransparencyInterpolator::new(alpha(), app, 0.0, 0.8).unwrap();
    assert!(TransparencyInterpolator::new(alpha(), app, 0.0, 1.5).is_err());
    let si = SwitchValueInterpolator::new(&u, alpha(), sw, 0, 4).unwrap();
    assert!(SwitchValueInterpolator::new(&u, alpha(), sw, 0, 5).is_err(), "range outside the Switch's children");
    // Java3D's rounding: (int)(alpha·4 + 0.5).
    assert_eq!([0.0, 0.124, 0.125, 0.5, 0.874, 0.875, 1.0].map(|a| si.child_at(a)), [0, 0, 1, 2, 3, 4, 4]);
    let down = SwitchValueInterpolator::new(&u, alpha(), sw, 4, 1).unwrap();
    assert_eq!([0.0, 0.5, 1.0].map(|a| down.child_at(a)), [4, 2, 1]);
    let mi = MorphInterpolator::new(&u, alpha(), morph).unwrap();
    assert_eq!(mi.weights_at(0.0), vec![1.0, 0.0, 0.0]);
    assert_eq!(mi.weights_at(0.75), vec![0.0, 0.5, 0.5]);
    assert_eq!(mi.weights_at(1.0), vec![0.0, 0.0, 1.0]);
    for b in [Box::new(ci) as Box<dyn Behavior>, Box::new(ti), Box::new(si), Box::new(mi)] {
        let n = u.new_behavior(b, big()).unwrap();
        attach(&mut u, root, &[n]);
    }
    u.tick(0, &[]).unwrap();
    let r = u.tick(500, &[]).unwrap();
    assert!(r.errors.is_empty(), "{:?}", r.errors);
    let a = u.appearance(app).unwrap();
    assert_eq!(a.material.unwrap().diffuse, Vec3::new(0.5, 0.0, 0.5));
    assert!((a.transparency.unwrap().transparency - 0.4).abs() < 1e-6);
    assert_eq!(u.which_child(sw).unwrap(), &WhichChild::Index(2));
    assert_eq!(u.blended_geometry(morph).unwrap().data().coordinate(0).z, 1.0, "half-way: the middle terrain");
}

#[test]
fn orbit_and_key_navigation() {
    let (mut u, root, eye) = world();
    let orbit = OrbitBehavior::new(eye, Vec3::ZERO, 10.0);
    let start = orbit.transform();
    let n = u.new_behavior(Box::new(orbit), big()).unwrap();
    attach(&mut u, root, &[n]);
    u.tick(0, &[]).unwrap();
    assert!(u.transform(eye).unwrap().matrix().abs_diff_eq(start, 1e-5));
    let drag = [
        InputEvent::MouseButton { button: MouseButton::Left, pressed: true, x: 100.0, y: 100.0 },
        InputEvent::MouseMoved { x: 150.0, y: 100.0 },
        InputEvent::MouseButton { button: MouseButton::Left, pressed: false, x: 150.0, y: 100.0 },
        InputEvent::MouseWheel { delta: 2.0 },
    ];
    u.tick(10, &drag).unwrap();
    let m = u.transform(eye).unwrap().matrix();
    let eye_pos = m.transform_point3(Vec3::ZERO);
    assert!((eye_pos.length() - 10.0 * (-0.2f32).exp()).abs() < 1e-3, "zoomed in by the wheel: {eye_pos:?}");
    assert!(m.transform_vector3(-Vec3::Z).dot(-eye_pos.normalize()) > 0.999, "still looking at the centre");
    let mut o = OrbitBehavior::new(eye, Vec3::ZERO, 10.0);
    let y0 = o.yaw;
    for e in &drag[..3] {
        o.handle(e);
    }
    assert!((o.yaw - (y0 - 0.5)).abs() < 1e-6);

    let (mut u, root, eye) = world();
    let nav = u.new_behavior(Box::new(KeyNavigatorBehavior::new(eye, Vec3::ZERO)), big()).unwrap();
    attach(&mut u, root, &[nav]);
    u.tick(0, &[]).unwrap();
    u.tick(100, &[InputEvent::KeyPressed(Key::Up)]).unwrap();
    u.tick(1100, &[InputEvent::KeyReleased(Key::Up)]).unwrap();
    u.tick(2100, &[]).unwrap();
    let p = u.transform(eye).unwrap().translation();
    assert!((p - Vec3::new(0.0, 0.0, -5.0)).length() < 1e-4, "one second of Up at 5 units/s: {p:?}");
    // Home goes back to the start.
    u.tick(2200, &[InputEvent::KeyPressed(Key::Home), InputEvent::KeyReleased(Key::Home)]).unwrap();
    assert!(u.transform(eye).unwrap().translation().length() < 1e-6);
}

#[test]
fn orbit_goes_home_with_the_home_key() {
    let (mut u, root, eye) = world();
    let mut orbit = OrbitBehavior::new(eye, Vec3::new(1.0, 2.0, 3.0), 10.0);
    orbit.yaw = 0.3;
    let start = orbit.transform();
    let n = u.new_behavior(Box::new(orbit), big()).unwrap();
    attach(&mut u, root, &[n]);
    u.tick(0, &[]).unwrap();
    let drag = [
        InputEvent::MouseButton { button: MouseButton::Right, pressed: true, x: 100.0, y: 100.0 },
        InputEvent::MouseMoved { x: 180.0, y: 130.0 },
        InputEvent::MouseButton { button: MouseButton::Right, pressed: false, x: 180.0, y: 130.0 },
        InputEvent::MouseWheel { delta: 3.0 },
    ];
    u.tick(10, &drag).unwrap();
    assert!(!u.transform(eye).unwrap().matrix().abs_diff_eq(start, 1e-3), "moved away");
    u.tick(20, &[InputEvent::KeyPressed(Key::Home)]).unwrap();
    assert!(u.transform(eye).unwrap().matrix().abs_diff_eq(start, 1e-5), "home is where it started");
    // A home set later is the one Home goes to.
    let mut o = OrbitBehavior::new(eye, Vec3::ZERO, 10.0);
    o.distance = 4.0;
    o.set_home();
    o.handle(&InputEvent::MouseWheel { delta: 5.0 });
    assert!(o.distance < 4.0);
    o.go_home();
    assert_eq!(o.distance, 4.0);
}

/// Java3D `setRotationCenter`: the view does not move when the centre does; later drags turn the eye about the new
/// centre (its distance to it kept); Home undoes it. The universe hands the behavior back by type.
#[test]
fn a_new_rotation_center_keeps_the_view_and_later_turns_about_it() {
    let (mut u, root, eye) = world();
    let mut orbit = OrbitBehavior::new(eye, Vec3::ZERO, 10.0);
    orbit.yaw = 0.4;
    let n = u.new_behavior(Box::new(orbit), big()).unwrap();
    attach(&mut u, root, &[n]);
    u.tick(0, &[]).unwrap();
    let before = u.transform(eye).unwrap().matrix();
    // A point in front of the eye, off the view's axis.
    let center = before.transform_point3(Vec3::new(1.5, -0.5, -6.0));
    assert!(u.behavior_mut::<OrbitBehavior>(n).unwrap().set_rotation_center(center));
    let o = u.behavior::<OrbitBehavior>(n).unwrap();
    assert_eq!(o.rotation_center(), center);
    assert!((o.distance - 6.0).abs() < 1e-4, "the centre's depth along the view: {}", o.distance);
    assert!(o.transform().abs_diff_eq(before, 1e-4), "the view stays where it was");
    let drag = [
        InputEvent::MouseButton { button: MouseButton::Left, pressed: true, x: 100.0, y: 100.0 },
        InputEvent::MouseMoved { x: 160.0, y: 120.0 },
        InputEvent::MouseButton { button: MouseButton::Left, pressed: false, x: 160.0, y: 120.0 },
    ];
    u.tick(10, &drag).unwrap();
    let after = u.transform(eye).unwrap().matrix();
    let (e0, e1) = (before.transform_point3(Vec3::ZERO), after.transform_point3(Vec3::ZERO));
    assert!((e0 - e1).length() > 0.5, "the drag moved the eye");
    assert!(((e0 - center).length() - (e1 - center).length()).abs() < 1e-3, "about the new centre");
    // A centre behind the eye, or not finite, is refused and changes nothing.
    let o = u.behavior_mut::<OrbitBehavior>(n).unwrap();
    let kept = o.transform();
    assert!(!o.set_rotation_center(after.transform_point3(Vec3::new(0.0, 0.0, 3.0))));
    assert!(!o.set_rotation_center(Vec3::NAN));
    assert_eq!(o.transform(), kept);
    o.go_home();
    assert!(o.transform().abs_diff_eq(before, 1e-4), "home drops the offset");
    // The wrong type, or a node that is not a behavior, is an error.
    assert!(u.behavior::<KeyNavigatorBehavior>(n).is_err());
    assert!(u.behavior_mut::<OrbitBehavior>(eye).is_err());
}

#[test]
fn an_elapsed_time_of_zero_or_less_is_an_error_not_a_wakeup_every_frame() {
    // Java3D's WakeupOnElapsedTime throws for ms <= 0; a behavior asking for it is reported and waits for nothing.
    assert!(WakeupCriterion::elapsed_time(0).is_err() && WakeupCriterion::elapsed_time(-5).is_err());
    assert_eq!(WakeupCriterion::elapsed_time(1).unwrap(), WakeupCriterion::ElapsedTime(1));
    let (mut u, root, _) = world();
    let log: Log = Default::default();
    let zero = probe(&mut u, &log, "zero", WakeupCriterion::ElapsedTime(0).into(), big());
    let inside = probe(
        &mut u,
        &log,
        "or",
        WakeupCondition::Or(vec![WakeupCriterion::ElapsedFrames(0), WakeupCriterion::ElapsedTime(-1)]),
        big(),
    );
    attach(&mut u, root, &[zero, inside]);
    let first = u.tick(0, &[]).unwrap();
    assert_eq!(first.errors.len(), 2, "{:?}", first.errors);
    assert!(first.errors.iter().any(|(n, _)| *n == zero) && first.errors.iter().any(|(n, _)| *n == inside));
    for f in 1..5 {
        let r = u.tick(f * 40, &[]).unwrap();
        assert!(r.processed.is_empty());
    }
    assert!(log.borrow().iter().all(|e| e.1 == "init"), "initialized, never woken");
}

/// Posts `id` once, on its first wake-up, then waits for nothing.
struct PostOnce(i32);

impl Behavior for PostOnce {
    fn initialize(&mut self, _: &mut BehaviorContext<'_>) -> Option<WakeupCondition> {
        Some(WakeupCriterion::ElapsedFrames(0).into())
    }
    fn process_stimulus(&mut self, ctx: &mut BehaviorContext<'_>, _: &[WakeupCriterion]) -> Option<WakeupCondition> {
        ctx.post_id(self.0);
        None
    }
}

fn fired(log: &Log, name: &str) -> Vec<u64> {
    log.borrow().iter().filter(|e| e.1 == name).map(|e| e.0).collect()
}

#[test]
fn java3d_scheduling_activation_at_go_live_on_re_enable_and_disabled_initialization() {
    let (mut u, root, _) = world();
    let log: Log = Default::default();
    // 1. Live already inside the activation volume: activated on its first scheduling.
    let a = probe(&mut u, &log, "activated", WakeupCriterion::Activation.into(), big());
    // 3. Disabled before going live: still initialized.
    let d = probe(&mut u, &log, "disabled", WakeupCriterion::ElapsedFrames(0).into(), big());
    u.set_behavior_enable(d, false).unwrap();
    attach(&mut u, root, &[a, d]);
    let r = u.tick(0, &[]).unwrap();
    assert!(r.initialized.contains(&a) && r.initialized.contains(&d), "both initialized at go-live");
    u.tick(40, &[]).unwrap();
    assert_eq!(fired(&log, "activated"), vec![2]);
    assert!(fired(&log, "disabled").is_empty(), "initialized but not run while disabled");
    u.tick(80, &[]).unwrap();
    assert_eq!(fired(&log, "activated"), vec![2], "once");
    // 2. Disabled and enabled again inside the region: activated again.
    u.set_behavior_enable(a, false).unwrap();
    u.tick(120, &[]).unwrap();
    u.set_behavior_enable(a, true).unwrap();
    u.tick(160, &[]).unwrap();
    assert_eq!(fired(&log, "activated"), vec![2, 5]);
}

#[test]
fn java3d_scheduling_drops_what_happens_while_inactive() {
    let (mut u, root, eye) = world();
    let log: Log = Default::default();
    let far: Bounds = BoundingSphere::new(Vec3::new(100.0, 0.0, 0.0), 5.0).unwrap().into();
    // 4a. A post seen while out of range does not wake the listener later.
    let listener =
        probe(&mut u, &log, "post", WakeupCriterion::BehaviorPost { behavior: None, id: 7 }.into(), Some(far.clone()));
    let poster = u.new_behavior(Box::new(PostOnce(7)), big()).unwrap();
    // 4b. An elapsed time that expires while inactive starts over on reactivation.
    let timer = probe(&mut u, &log, "timer", WakeupCriterion::ElapsedTime(100).into(), Some(far));
    attach(&mut u, root, &[listener, poster, timer]);
    for k in 0..6 {
        u.tick(k * 40, &[]).unwrap(); // the post is made at frame 2 and seen at frame 3, out of range
    }
    assert!(!u.is_behavior_active(listener).unwrap());
    u.set_transform(eye, Transform3D::from_translation(Vec3::new(100.0, 0.0, 0.0)).unwrap()).unwrap();
    for k in 6..12 {
        u.tick(k * 40, &[]).unwrap(); // active from frame 7 (t = 240)
    }
    assert!(fired(&log, "post").is_empty(), "the post made while out of range is gone");
    // Re-armed at t = 240: fires at the first tick at or after 340 (t = 360, frame 10), not at 240.
    assert_eq!(fired(&log, "timer"), vec![10]);
}

#[test]
fn java3d_scheduling_detach_clears_and_re_attach_initializes_again() {
    let (mut u, root, _) = world();
    let log: Log = Default::default();
    let b = probe(&mut u, &log, "every", WakeupCriterion::ElapsedFrames(0).into(), big());
    let bg = u.new_branch_group();
    u.set_capability(bg, Capability::AllowDetach).unwrap();
    u.add_child(bg, b).unwrap();
    u.add_child(root, bg).unwrap();
    u.tick(0, &[]).unwrap();
    u.tick(40, &[]).unwrap();
    u.detach(bg).unwrap();
    u.tick(80, &[]).unwrap();
    u.tick(120, &[]).unwrap();
    u.add_child(root, bg).unwrap();
    let r = u.tick(160, &[]).unwrap();
    assert!(r.initialized.contains(&b), "initialized again when live again");
    u.tick(200, &[]).unwrap();
    let inits: Vec<u64> = log.borrow().iter().filter(|e| e.1 == "init").map(|e| e.0).collect();
    assert_eq!(inits, vec![1, 5]);
    assert_eq!(fired(&log, "every"), vec![2, 6], "nothing while detached");
}

#[test]
fn java3d_scheduling_scales_the_activation_radius_with_the_platform() {
    let (mut u, root, eye) = world();
    let log: Log = Default::default();
    let at_60: Bounds = BoundingSphere::new(Vec3::new(60.0, 0.0, 0.0), 1.0).unwrap().into();
    let b = probe(&mut u, &log, "far", WakeupCriterion::ElapsedFrames(0).into(), Some(at_60));
    attach(&mut u, root, &[b]);
    u.tick(0, &[]).unwrap();
    u.tick(40, &[]).unwrap();
    assert!(!u.is_behavior_active(b).unwrap(), "radius 10 does not reach x = 59");
    u.set_transform(eye, Transform3D::from_scale(10.0).unwrap()).unwrap();
    u.tick(80, &[]).unwrap();
    assert!(u.is_behavior_active(b).unwrap(), "under a scale of 10 the radius is 100");
}

#[test]
fn an_interpolators_alpha_pauses_and_resumes_on_the_universe_clock() {
    // Java3D `alpha.pause()` / `alpha.resume()`: the motion stops at the pause and continues from there.
    let (mut u, root, _) = world();
    let tg = u.new_transform_group(Transform3D::IDENTITY);
    u.set_capability(tg, Capability::AllowTransformWrite).unwrap();
    attach(&mut u, root, &[tg]);
    let alpha = Alpha::builder().loop_count(1).increasing(1000, 0).build().unwrap();
    let n = run_interpolator(
        &mut u,
        root,
        Box::new(PositionInterpolator::new(alpha, tg, Transform3D::IDENTITY, 0.0, 10.0).unwrap()),
        &[0, 200],
    );
    let x = |u: &VirtualUniverse| u.transform(tg).unwrap().translation().x;
    assert!((x(&u) - 2.0).abs() < 1e-5);
    u.pause_alpha(n).unwrap();
    assert!(u.is_alpha_paused(n).unwrap());
    u.tick(600, &[]).unwrap();
    assert!((x(&u) - 2.0).abs() < 1e-5, "held while paused: {}", x(&u));
    u.resume_alpha(n).unwrap();
    u.tick(900, &[]).unwrap();
    assert!((x(&u) - 5.0).abs() < 1e-5, "300 ms after resuming at 600 from 200 → 0.5: {}", x(&u));
    assert!(!u.is_alpha_paused(n).unwrap());
    // A behavior without an Alpha, and a clock that has not ticked, are errors.
    assert!(u.pause_alpha(root).is_err());
    let (mut fresh, root2, _) = world();
    let tg2 = fresh.new_transform_group(Transform3D::IDENTITY);
    attach(&mut fresh, root2, &[tg2]);
    let b = fresh.new_behavior(Box::new(PositionInterpolator::with_defaults(Alpha::default(), tg2)), big()).unwrap();
    assert!(fresh.pause_alpha(b).is_err(), "Java3D refuses a pause time ≤ 0");
}

#[test]
fn distance_lod_switches_by_the_viewers_distance_in_local_units() {
    use scenegraph::behavior::DistanceLod;
    let (mut u, root, eye) = world();
    // The LOD and its Switch under a scale-2 TransformGroup: distances are in its local units (world / 2).
    let scaled = u.new_transform_group(Transform3D::from_scale(2.0).unwrap());
    let sw = u.new_switch(WhichChild::None);
    u.set_capability(sw, Capability::AllowSwitchWrite).unwrap();
    for _ in 0..3 {
        let g = u.new_group();
        u.add_child(sw, g).unwrap();
    }
    let lod =
        u.new_behavior(Box::new(DistanceLod::new(vec![10.0, 50.0], Vec3::ZERO, vec![sw]).unwrap()), big()).unwrap();
    u.add_child(scaled, sw).unwrap();
    u.add_child(scaled, lod).unwrap();
    attach(&mut u, root, &[scaled]);
    let mut t = 0;
    let mut at = |u: &mut VirtualUniverse, z: f32| {
        u.set_transform(eye, Transform3D::from_translation(Vec3::new(0.0, 0.0, z)).unwrap()).unwrap();
        // Two frames: the first initializes the behavior (Java3D's too), the next processes its frame wakeup.
        for _ in 0..2 {
            t += 10;
            u.tick(t, &[]).unwrap();
        }
        u.which_child(sw).unwrap().clone()
    };
    assert_eq!(at(&mut u, 19.0), WhichChild::Index(0), "19 world = 9.5 local ≤ 10");
    assert_eq!(at(&mut u, 21.0), WhichChild::Index(1));
    assert_eq!(at(&mut u, 100.0), WhichChild::Index(1), "50 local is still level 1 (≤)");
    assert_eq!(at(&mut u, 101.0), WhichChild::Index(2));
    assert!(DistanceLod::new(vec![5.0, 1.0], Vec3::ZERO, vec![]).is_err(), "distances must ascend");
    assert!(DistanceLod::new(vec![f32::NAN], Vec3::ZERO, vec![]).is_err());
    assert!(DistanceLod::new(vec![], Vec3::ZERO, vec![]).is_err());
}
