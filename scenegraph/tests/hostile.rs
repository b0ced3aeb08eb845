//! Hostile input: each test reproduces a way a user could panic the crate or break an invariant silently.

use std::cell::RefCell;
use std::rc::Rc;

use glam::Vec3;
use scenegraph::behavior::*;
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
