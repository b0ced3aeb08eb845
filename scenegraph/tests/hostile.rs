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
