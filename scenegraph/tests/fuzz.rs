//! Hostile fuzzing: random operation sequences (every node kind, add/insert/remove/detach/delete, SharedGroups and
//! Links including attempted cycles, live and compiled graphs, capabilities, transforms with extreme and non-finite
//! values, stale and foreign handles, picks with bad shapes, ticks of behaviors that change the graph) with, after
//! every operation, an independent recomputation of the invariants: one parent, no cycle (through Links), world
//! transforms equal to the product of the chain, bounds containing the geometry and their children, everything
//! stored finite, and a refused call changing nothing.
//!
//! The default run is about 10^4 operations from a fixed draw; `SCENEGRAPH_FUZZ_OPS=1000000` runs longer and
//! `PROPTEST_RNG_SEED=n` draws other sequences.

use std::cell::RefCell;
use std::rc::Rc;

use glam::{DMat4, DVec3, Mat4, Quat, Vec3};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use scenegraph::behavior::*;
use scenegraph::pick::{CollisionDetector, CollisionMode, PickMode, PickShape, PickTool};
use scenegraph::*;

const OPS_PER_CASE: usize = 200;

thread_local! { static STATS: RefCell<[[u32; 2]; 22]> = const { RefCell::new([[0; 2]; 22]) }; }

/// Transforms from tame to hostile (NaN, overflowing scales, far translations).
fn transform(k: u16) -> Transform3D {
    let m = match k % 10 {
        0 => Mat4::IDENTITY,
        1 => Mat4::from_rotation_y(k as f32 * 0.1),
        2 => Mat4::from_scale(Vec3::splat(1e20)),
        3 => Mat4::from_scale(Vec3::splat(1e-20)),
        4 => Mat4::from_translation(Vec3::new(3e38, 0.0, 0.0)),
        5 => Mat4::from_scale_rotation_translation(Vec3::splat(2.0), Quat::from_rotation_x(0.7), Vec3::splat(1.0)),
        6 => Mat4::from_rotation_z(f32::NAN),
        7 => Mat4::from_scale(Vec3::new(0.0, 1.0, 1.0)),
        8 => Mat4::from_scale(Vec3::splat(1e30)) * Mat4::from_scale(Vec3::splat(1e30)),
        _ => Mat4::from_translation(Vec3::new(-(k as f32), 1.0, 2.0)),
    };
    // Bypass the checks of from_mat4: rot_x of NaN and overflowing products are the infallible ways in.
    match Transform3D::from_mat4(m) {
        Ok(t) => t,
        Err(_) => Transform3D::rot_x(f32::NAN),
    }
}

fn geometry(k: u16) -> GeometryArray {
    match k % 6 {
        0 => color_cube(1.0),
        1 => color_cube(f32::INFINITY),
        2 => GeometryBuilder::new(Primitive::Triangles)
            .coordinates(vec![-3e38, -3e38, -3e38, 3e38, 3e38, 3e38, 3e38, -3e38, 0.0])
            .build()
            .unwrap(),
        3 => GeometryBuilder::new(Primitive::Triangles)
            .coordinates(vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 2.0, 1.0, 0.0, 1.0, 2.0, 0.0])
            .by_reference()
            .build()
            .unwrap(),
        // Lines and points, tame and spanning the f32 range.
        4 => GeometryBuilder::new(Primitive::Lines)
            .coordinates(vec![
                -2.0, 0.5, 0.0, 2.0, 0.5, 0.0, -3e38, 0.5, 1.0, 3e38, 0.5, 1.0, 0.0, -3e38, 3e38, 0.0, 3e38, -3e38,
            ])
            .build()
            .unwrap(),
        _ => GeometryBuilder::new(Primitive::Points)
            .coordinates(vec![0.0, 0.5, 0.0, 1.0, 0.5, 2.0, 3e38, 3e38, 3e38, -1.0, 0.5, -3e38])
            .build()
            .unwrap(),
    }
}

fn capability(k: u16) -> Capability {
    [
        Capability::AllowChildrenWrite,
        Capability::AllowChildrenExtend,
        Capability::AllowDetach,
        Capability::AllowTransformWrite,
        Capability::AllowSwitchWrite,
        Capability::AllowSharedGroupWrite,
    ][k as usize % 6]
}

fn pick_shape(k: u16) -> PickShape {
    let o = Vec3::new((k % 7) as f32 - 3.0, 0.5, 10.0);
    match k % 12 {
        0 => PickShape::ray(o, Vec3::NEG_Z).unwrap(),
        1 => PickShape::Ray { origin: Vec3::NAN.into(), direction: Vec3::Z.into() },
        2 => PickShape::Segment { start: o.into(), end: o.into() },
        3 => PickShape::bounds(BoundingBox::new(Vec3::splat(-5.0), Vec3::splat(5.0)).unwrap()).unwrap(),
        4 => PickShape::ConeRay { origin: o.into(), direction: Vec3::ZERO.into(), half_angle: 0.2 },
        5 => PickShape::point(Vec3::new(0.5, 0.5, 0.0)).unwrap(),
        6 => PickShape::Bounds(Bounds::Sphere(BoundingSphere { center: Vec3::INFINITY, radius: 1.0 })),
        7 => PickShape::cylinder_ray(o, Vec3::NEG_Z, 0.5).unwrap(),
        8 => PickShape::segment(o, o - Vec3::Z * 20.0).unwrap(),
        9 => PickShape::cone_ray(o, Vec3::new(0.01, 0.0, -1.0), 0.2).unwrap(),
        10 => PickShape::bounds(BoundingSphere::new(Vec3::new(0.5, 0.5, 0.0), 1.5).unwrap()).unwrap(),
        _ => PickShape::cylinder_segment(o, o - Vec3::Z * 20.0, 1e-3).unwrap(),
    }
}

/// The handles the fuzzer knows, live or deleted, and shared with its behaviors.
#[derive(Default)]
struct Pool {
    nodes: Vec<NodeId>,
    geometries: Vec<GeometryId>,
    /// Handles of another universe.
    foreign: Vec<NodeId>,
    rng: u64,
}

impl Pool {
    fn next(&mut self) -> u64 {
        // xorshift: deterministic per case.
        self.rng ^= self.rng << 13;
        self.rng ^= self.rng >> 7;
        self.rng ^= self.rng << 17;
        self.rng
    }
}

/// A behavior that deletes, detaches or re-parents random nodes (its own branch included) when woken.
struct Vandal(Rc<RefCell<Pool>>);

impl Behavior for Vandal {
    fn initialize(&mut self, ctx: &mut BehaviorContext<'_>) -> Option<WakeupCondition> {
        self.strike(ctx);
        Some(WakeupCriterion::ElapsedFrames(0).into())
    }
    fn process_stimulus(&mut self, ctx: &mut BehaviorContext<'_>, _: &[WakeupCriterion]) -> Option<WakeupCondition> {
        self.strike(ctx);
        Some(WakeupCriterion::ElapsedTime(i64::MAX).into())
    }
}

impl Vandal {
    fn strike(&mut self, ctx: &mut BehaviorContext<'_>) {
        let mut p = self.0.borrow_mut();
        if p.nodes.is_empty() {
            return;
        }
        let r = p.next();
        let a = p.nodes[(r % p.nodes.len() as u64) as usize];
        let b = p.nodes[((r >> 20) % p.nodes.len() as u64) as usize];
        let u = &mut *ctx.universe;
        let _ = match r % 4 {
            0 => u.delete_subgraph(a),
            1 => u.detach(a),
            2 => u.add_child(a, b),
            _ => u.delete_subgraph(ctx.node),
        };
    }
}

/// What a refused call must leave unchanged.
fn fingerprint(u: &VirtualUniverse, pool: &Pool) -> String {
    let mut s = String::new();
    for &n in &pool.nodes {
        if !u.contains(n) {
            s.push_str("x;");
            continue;
        }
        let kind = u.node_kind(n).unwrap();
        let link = if let NodeKind::Link(t) = kind { format!("{t:?}") } else { String::new() };
        s.push_str(&format!(
            "{:?}{:?}{}{}{:?}{:?}{link}{:?};",
            u.parent(n).unwrap(),
            u.children(n).unwrap(),
            u.is_live(n).unwrap(),
            u.is_compiled(n).unwrap(),
            u.transform(n).ok(),
            u.attached_locale(n).unwrap(),
            u.bounds(n).unwrap().to_box(),
        ));
    }
    for &g in &pool.geometries {
        s.push_str(&format!("{:?};", u.geometry(g).map(|g| (g.vertex_count(), g.version())).ok()));
    }
    s
}

fn close(a: Mat4, b: Mat4) -> bool {
    let scale = b.to_cols_array().iter().fold(1.0f32, |m, x| m.max(x.abs()));
    a.to_cols_array().iter().zip(b.to_cols_array()).all(|(x, y)| (x - y).abs() <= 1e-3 * scale)
}

fn inside(b: &BoundingBox, p: Vec3) -> bool {
    let tol = 1e-3 * (1.0 + p.abs().max_element());
    (b.lower - tol).cmple(p).all() && p.cmple(b.upper + tol).all()
}

/// Every invariant, recomputed from the public API alone.
fn check(u: &mut VirtualUniverse, pool: &Pool) -> Result<(), String> {
    let alive: Vec<NodeId> = pool.nodes.iter().copied().filter(|n| u.contains(*n)).collect();
    // One parent: each child's parent names the group, and no node is listed twice.
    let mut seen = std::collections::HashSet::new();
    for &n in &alive {
        for &c in u.children(n).unwrap() {
            if u.parent(c).unwrap() != Some(n) {
                return Err(format!("{c:?} is a child of {n:?} but names {:?}", u.parent(c).unwrap()));
            }
            if !seen.insert(c) {
                return Err(format!("{c:?} has two parents"));
            }
        }
    }
    // No cycle, following children and Links (three-colour DFS).
    let mut colour = std::collections::HashMap::new();
    fn dfs(
        u: &VirtualUniverse,
        n: NodeId,
        colour: &mut std::collections::HashMap<NodeId, u8>,
        depth: usize,
    ) -> Result<(), String> {
        match colour.get(&n) {
            Some(1) => return Err(format!("cycle through {n:?}")),
            Some(2) => return Ok(()),
            _ => {}
        }
        if depth > 10_000 {
            return Err("too deep".into());
        }
        colour.insert(n, 1);
        let mut next: Vec<NodeId> = u.children(n).unwrap().to_vec();
        if let NodeKind::Link(Some(sg)) = u.node_kind(n).unwrap() {
            next.push(*sg);
        }
        for c in next {
            dfs(u, c, colour, depth + 1)?;
        }
        colour.insert(n, 2);
        Ok(())
    }
    for &n in &alive {
        dfs(u, n, &mut colour, 0)?;
    }
    // World transforms: the locale's origin times the TransformGroups above, finite.
    for &n in &alive {
        let root = u.root_of(n).unwrap();
        if matches!(u.node_kind(root).unwrap(), NodeKind::SharedGroup(_)) {
            continue;
        }
        // In double precision, as Java3D composes it: a far translation under a huge scale and its inverse
        // overflows f32 on the way but not the product.
        let mut m = DMat4::IDENTITY;
        let mut cur = u.parent(n).unwrap();
        while let Some(p) = cur {
            if let Ok(t) = u.transform(p) {
                m = t.matrix_f64() * m;
            }
            cur = u.parent(p).unwrap();
        }
        if let Some(l) = u.attached_locale(root).unwrap() {
            m = DMat4::from_translation(u.locale(l).unwrap().origin) * m;
        }
        let m = m.as_mat4();
        let got = u.local_to_vworld(n).unwrap();
        if !got.is_finite() || !close(got, m) {
            return Err(format!("local_to_vworld({n:?}) = {got:?}, the chain gives {m:?}"));
        }
        if let Ok(t) = u.transform(n)
            && !t.is_finite()
        {
            return Err(format!("stored transform of {n:?} is not finite"));
        }
    }
    // Bounds: finite, holding the shape's vertices and every (selected) child's transformed bounds.
    for &n in &alive {
        let b = u.bounds(n).unwrap().to_box();
        if !(b.is_empty() || b.lower.is_finite() && b.upper.is_finite()) {
            return Err(format!("bounds of {n:?} not finite: {b:?}"));
        }
        let kind = u.node_kind(n).unwrap().clone();
        let contain = |inner: BoundingBox, m: Mat4| -> bool {
            inner.is_empty()
                || inner.corners().iter().all(|c| {
                    let p = (m.as_dmat4().transform_point3(c.as_dvec3()))
                        .clamp(DVec3::splat(-f32::MAX as f64), DVec3::splat(f32::MAX as f64))
                        .as_vec3();
                    inside(&b, p)
                })
        };
        match &kind {
            NodeKind::Shape3D(s) => {
                for &g in &s.geometries {
                    let d = u.geometry(g).unwrap().data().clone();
                    for i in 0..d.vertex_count() {
                        let p = d.coordinate(i);
                        if p.is_finite() && !inside(&b, p) {
                            return Err(format!("bounds {b:?} of {n:?} miss vertex {p:?}"));
                        }
                    }
                }
            }
            NodeKind::Switch(_) => {}
            NodeKind::Link(Some(sg)) => {
                if !contain(u.bounds(*sg).unwrap().to_box(), Mat4::IDENTITY) {
                    return Err(format!("Link {n:?} bounds miss its SharedGroup's"));
                }
            }
            _ => {
                let m = u.transform(n).map(|t| t.matrix()).unwrap_or(Mat4::IDENTITY);
                for &c in u.children(n).unwrap() {
                    let inner = u.bounds(c).unwrap().to_box();
                    if !contain(inner, m) {
                        return Err(format!("bounds {b:?} of {n:?} miss child {c:?}'s {inner:?} under {m:?}"));
                    }
                }
            }
        }
    }
    for i in u.instances() {
        if !i.local_to_vworld.is_finite() {
            return Err(format!("instance {i:?} has a non-finite world transform"));
        }
    }
    u.check_invariants()
}

/// Runs one operation; `Err(())` when the universe refused it. `strict`: a refusal must change nothing.
fn apply(u: &mut VirtualUniverse, pool: &Rc<RefCell<Pool>>, op: (u8, u16, u16, u16)) -> (bool, bool) {
    let (code, a, b, c) = op;
    let p = pool.borrow();
    let node = |k: u16| -> NodeId {
        if k.is_multiple_of(17) && !p.foreign.is_empty() {
            return p.foreign[k as usize % p.foreign.len()];
        }
        if p.nodes.is_empty() { NodeId::default() } else { p.nodes[k as usize % p.nodes.len()] }
    };
    let geom = |k: u16| -> GeometryId {
        if p.geometries.is_empty() { GeometryId::default() } else { p.geometries[k as usize % p.geometries.len()] }
    };
    let (na, nb, ga) = (node(a), node(b), geom(a));
    drop(p);
    let new = |pool: &Rc<RefCell<Pool>>, r: Result<NodeId>| {
        if let Ok(n) = r {
            pool.borrow_mut().nodes.push(n);
        }
        r.is_ok()
    };
    let mut strict = true;
    let ok = match code % 22 {
        0 => new(pool, Ok(u.new_group())),
        1 => new(pool, Ok(u.new_branch_group())),
        2 => new(pool, Ok(u.new_transform_group(transform(b)))),
        3 => new(pool, u.try_new_transform_group(transform(b))),
        4 => new(pool, Ok(u.new_switch(WhichChild::Index(b as usize % 3)))),
        5 => new(pool, Ok(u.new_shared_group())),
        6 => new(pool, u.new_link(if b % 2 == 0 { Some(nb) } else { None })),
        7 => {
            let g = u.add_geometry(geometry(b));
            pool.borrow_mut().geometries.push(g);
            new(pool, u.new_shape(&[g], None))
        }
        8 => new(
            pool,
            u.new_behavior(Box::new(Vandal(pool.clone())), Some(BoundingSphere::new(Vec3::ZERO, 1e6).unwrap().into())),
        ),
        9 | 10 => u.add_child(na, nb).is_ok(),
        11 => u.insert_child(na, c as usize % 3, nb).is_ok(),
        12 => u.remove_child(na, c as usize % 3).is_ok(),
        13 => u.detach(na).is_ok(),
        14 => u.delete_subgraph(na).is_ok(),
        15 => u.set_link_target(na, if c % 3 == 0 { None } else { Some(nb) }).is_ok(),
        16 => {
            let locale = match c % 3 {
                0 => Some(u.default_locale()),
                1 => u.add_locale(DVec3::new(3e38, 0.0, 0.0)).ok(),
                _ => u.add_locale(DVec3::new(c as f64, 1e39 * (c % 2) as f64, 0.0)).ok(),
            };
            locale.is_some_and(|l| u.add_branch_graph(l, na).is_ok())
        }
        17 => u.compile(na).is_ok(),
        18 => u.set_capability(na, capability(c)).is_ok(),
        19 => u.set_transform(na, transform(c)).is_ok(),
        20 => {
            // Geometry updates may report a NaN they keep (documented), or restore the shape of the data.
            strict = false;
            let bad = [f32::NAN, f32::INFINITY, 1.0][c as usize % 3];
            let _ = u.set_geometry_capability(ga, Capability::AllowRefDataWrite);
            u.update_geometry(ga, &mut |d: &mut VertexData| {
                if c % 5 == 0 {
                    *d = color_cube(1.0).data().clone();
                } else if d.vertex_count() > 0 {
                    d.set_coordinate(c as usize % d.vertex_count(), Vec3::splat(bad));
                }
                0..1
            })
            .is_ok()
        }
        _ => {
            // Picks (read-only) and ticks (behaviors change the graph: not a refused call).
            strict = false;
            let mut tool = PickTool::new(pick_shape(b));
            tool.set_mode(if c % 2 == 0 { PickMode::Bounds } else { PickMode::Geometry });
            let shape = pick_shape(b);
            let picked = tool.pick_all(u);
            if let Ok(hits) = &picked {
                assert!(hits.iter().all(|h| h.closest_distance.is_none_or(f64::is_finite)), "{hits:?}");
                hits_are_where_the_shape_is(u, hits, &shape);
                // pickAny, pickClosest and pickAllSorted agree with pickAll.
                let any = tool.pick_any(u).unwrap();
                assert_eq!(any.is_some(), !hits.is_empty());
                let closest = tool.pick_closest(u).unwrap();
                let sorted = tool.pick_all_sorted(u).unwrap();
                assert_eq!(sorted.len(), hits.len());
                let least = hits.iter().filter_map(|h| h.closest_distance).min_by(f64::total_cmp);
                assert_eq!(closest.as_ref().and_then(|c| c.closest_distance), least, "{closest:?} vs {hits:?}");
                assert!(sorted.windows(2).all(|w| w[0].closest_distance <= w[1].closest_distance), "{sorted:?}");
            }
            collisions_by_geometry_are_collisions_by_bounds(u, na);
            let t = u.time_ms().saturating_add([1, 1000, i64::MAX / 4][c as usize % 3]);
            let _ = u.tick(t, &[]);
            picked.is_ok()
        }
    };
    (ok, strict)
}

/// Every geometry hit's weights give its point on its primitive, and the point is where the shape says: on a ray
/// at its distance, inside a pick box.
fn hits_are_where_the_shape_is(u: &VirtualUniverse, hits: &[scenegraph::pick::PickInfo], shape: &PickShape) {
    for h in hits {
        let Some(world) = h.local_to_vworld else { continue };
        for i in &h.intersections {
            let Some(g) = i.geometry else { continue };
            let Ok(geometry) = u.geometry(g) else { continue };
            let d = geometry.data();
            let mut on = DVec3::ZERO;
            let mut size = 0.0f64;
            for (&v, &w) in i.vertex_indices.iter().zip(&i.weights) {
                let p = world.transform_point3(d.coordinate(v as usize).as_dvec3());
                on += p * w as f64;
                size = size.max(p.abs().max_element());
            }
            let tol = 1e-4 * (1.0 + size);
            assert!(i.point.distance(on) <= tol, "hit {i:?}: its weights give {on:?}");
            match shape {
                PickShape::Ray { origin, direction } => {
                    let along = *origin + direction.normalize() * i.distance;
                    assert!(i.point.distance(along) <= tol, "hit {i:?} is not on the ray at its distance ({along:?})");
                }
                PickShape::Segment { start, end } => {
                    let along = *start + (*end - *start).normalize() * i.distance;
                    assert!(i.point.distance(along) <= tol, "hit {i:?} is not on the segment at its distance");
                    assert!(i.distance <= start.distance(*end) * (1.0 + 1e-9), "hit {i:?} is past the segment's end");
                }
                PickShape::Bounds(Bounds::Sphere(sp)) => {
                    let off = i.point.distance(sp.center.as_dvec3());
                    assert!(off <= sp.radius as f64 + tol, "hit {i:?} is outside {sp:?}");
                }
                PickShape::Bounds(Bounds::Box(b)) => {
                    let (lo, hi) = (b.lower.as_dvec3() - tol, b.upper.as_dvec3() + tol);
                    assert!(lo.cmple(i.point).all() && i.point.cmple(hi).all(), "hit {i:?} is outside {b:?}");
                }
                _ => {}
            }
        }
    }
}

/// Collision queries on any node: no panic, and what collides by geometry collides by bounds.
fn collisions_by_geometry_are_collisions_by_bounds(u: &VirtualUniverse, armed: NodeId) {
    let mut detector = CollisionDetector::new();
    let by_bounds = detector.colliding_with_node(u, armed, CollisionMode::Bounds);
    let by_geometry = detector.colliding_with_node(u, armed, CollisionMode::Geometry);
    match (by_bounds, by_geometry) {
        (Ok(b), Ok(g)) => assert!(g.iter().all(|p| b.contains(p)), "by geometry {g:?}, by bounds {b:?}"),
        (b, g) => assert_eq!(b.is_ok(), g.is_ok(), "{b:?} {g:?}"),
    }
}

fn run(ops: &[(u8, u16, u16, u16)], seed: u64) -> Result<(), TestCaseError> {
    let mut u = VirtualUniverse::new();
    let mut other = VirtualUniverse::new();
    let pool = Rc::new(RefCell::new(Pool { rng: seed | 1, ..Pool::default() }));
    // A view platform so behaviors are active, and a few foreign nodes (same slots as ours).
    let vp_root = u.new_branch_group();
    let vp = u.new_view_platform(ViewPlatform { activation_radius: 1e6 }).unwrap();
    u.add_child(vp_root, vp).unwrap();
    u.add_branch_graph(u.default_locale(), vp_root).unwrap();
    pool.borrow_mut().foreign = (0..4).map(|_| other.new_group()).collect();
    // A live scene the picks meet from the start (each geometry kind under a writable TransformGroup), which the
    // operations then move, detach and delete.
    let scene = u.new_branch_group();
    let tg = u.new_transform_group(Transform3D::IDENTITY);
    for n in [scene, tg] {
        for c in [Capability::AllowChildrenWrite, Capability::AllowChildrenExtend, Capability::AllowDetach] {
            u.set_capability(n, c).unwrap();
        }
    }
    u.set_capability(tg, Capability::AllowTransformWrite).unwrap();
    u.add_child(scene, tg).unwrap();
    for k in 0..6 {
        let g = u.add_geometry(geometry(k));
        let shape = u.new_shape(&[g], None).unwrap();
        u.add_child(tg, shape).unwrap();
        pool.borrow_mut().geometries.push(g);
        pool.borrow_mut().nodes.push(shape);
    }
    u.add_branch_graph(u.default_locale(), scene).unwrap();
    pool.borrow_mut().nodes.extend([scene, tg]);
    for (k, &op) in ops.iter().enumerate() {
        let before = fingerprint(&u, &pool.borrow());
        let (ok, strict) = apply(&mut u, &pool, op);
        if std::env::var("FUZZ_STATS").is_ok() {
            STATS.with(|s| s.borrow_mut()[(op.0 % 22) as usize][ok as usize] += 1);
        }
        if !ok && strict {
            let after = fingerprint(&u, &pool.borrow());
            prop_assert_eq!(&before, &after, "refused op {} {:?} changed the universe", k, op);
        }
        if let Err(e) = check(&mut u, &pool.borrow()) {
            return Err(TestCaseError::fail(format!("after op {k} {op:?}: {e}")));
        }
    }
    Ok(())
}

/// A fixed draw, so that a CI run never fails by chance; `PROPTEST_RNG_SEED=n` draws another.
fn seed() -> RngSeed {
    std::env::var("PROPTEST_RNG_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .map_or(RngSeed::Fixed(0x5eed_f022), RngSeed::Fixed)
}

#[test]
fn hostile_operation_sequences_keep_every_invariant() {
    let total: usize = std::env::var("SCENEGRAPH_FUZZ_OPS").ok().and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let cases = (total / OPS_PER_CASE).max(1) as u32;
    let mut runner = TestRunner::new(Config { cases, max_shrink_iters: 500, rng_seed: seed(), ..Config::default() });
    let strategy = (proptest::collection::vec(any::<(u8, u16, u16, u16)>(), OPS_PER_CASE), any::<u64>());
    runner.run(&strategy, |(ops, seed)| run(&ops, seed)).unwrap();
    if std::env::var("FUZZ_STATS").is_ok() {
        STATS.with(|s| eprintln!("refused/accepted per op: {:?}", s.borrow()));
    }
}
