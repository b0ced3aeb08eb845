//! Scene-graph benchmark: cached world-transform updates and the instance traversal on ~100k-node graphs, and the
//! caches that follow the change feed (by-reference updates, a pick after a transform change, a ranged refit).
//!
//! Run with `cargo bench -p scenegraph --bench graph`. Prints ns per node and the ratio to the anchor measured here
//! for three.js (`updateMatrixWorld` on a 101k-node tree: about 17 ms, whether the root or one leaf changed), and
//! each feed figure beside its target.

use std::hint::black_box;
use std::time::{Duration, Instant};

use glam::{DVec3, Vec3};
use scenegraph::pick::{PickShape, PickTool};
use scenegraph::*;

const THREE_JS_UPDATE_MS: f64 = 17.0;

/// Median time of `runs` calls of `f`.
fn median(runs: usize, mut f: impl FnMut()) -> Duration {
    let mut t: Vec<Duration> = (0..runs)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed()
        })
        .collect();
    t.sort();
    t[runs / 2]
}

fn translate(x: f32) -> Transform3D {
    Transform3D::from_translation(Vec3::new(x, 0.0, 0.0)).unwrap()
}

struct Scene {
    u: VirtualUniverse,
    root_tg: NodeId,
    leaf_tg: NodeId,
}

/// Java3D style: root TG → 100 TGs → 10 TGs each; under each of those 1000: 89 shapes, one TG → shape pair, and a
/// Link to a SharedGroup of 10 shapes. 100k shape instances, 10k of them through Links.
fn java3d_scene() -> Scene {
    let mut u = VirtualUniverse::new();
    let geom = u.add_geometry(color_cube(0.1));
    let sg = u.new_shared_group();
    for c in 0..10 {
        let s = u.new_shape(&[geom], None).unwrap();
        let tc = u.new_transform_group(translate(c as f32 * 0.01));
        u.add_child(tc, s).unwrap();
        u.add_child(sg, tc).unwrap();
    }
    let root = u.new_branch_group();
    let root_tg = u.new_transform_group(Transform3D::IDENTITY);
    u.set_capability(root_tg, Capability::AllowTransformWrite).unwrap();
    u.add_child(root, root_tg).unwrap();
    let mut leaf_tg = root_tg;
    for a in 0..100 {
        let ta = u.new_transform_group(translate(a as f32));
        u.add_child(root_tg, ta).unwrap();
        for b in 0..10 {
            let tb = u.new_transform_group(translate(b as f32 * 0.1));
            u.add_child(ta, tb).unwrap();
            for _ in 0..89 {
                let s = u.new_shape(&[geom], None).unwrap();
                u.add_child(tb, s).unwrap();
            }
            let tc = u.new_transform_group(translate(0.5));
            u.set_capability(tc, Capability::AllowTransformWrite).unwrap();
            let s = u.new_shape(&[geom], None).unwrap();
            u.add_child(tc, s).unwrap();
            u.add_child(tb, tc).unwrap();
            leaf_tg = tc;
            let l = u.new_link(Some(sg)).unwrap();
            u.add_child(tb, l).unwrap();
        }
    }
    u.add_branch_graph(u.default_locale(), root).unwrap();
    u.update();
    Scene { u, root_tg, leaf_tg }
}

/// three.js style: `n` nodes, every one a TransformGroup (an `Object3D` with a matrix), fan-out 10.
fn all_transform_scene(n: usize) -> Scene {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let root_tg = u.new_transform_group(Transform3D::IDENTITY);
    u.set_capability(root_tg, Capability::AllowTransformWrite).unwrap();
    u.add_child(root, root_tg).unwrap();
    let mut frontier = vec![root_tg];
    let mut count = 2usize;
    let mut leaf_tg = root_tg;
    'outer: while !frontier.is_empty() {
        let mut next = Vec::new();
        for p in frontier {
            for _ in 0..10 {
                if count >= n {
                    break 'outer;
                }
                let tg = u.new_transform_group(Transform3D::rot_z(0.01));
                u.set_capability(tg, Capability::AllowTransformWrite).unwrap();
                u.add_child(p, tg).unwrap();
                next.push(tg);
                leaf_tg = tg;
                count += 1;
            }
        }
        frontier = next;
    }
    u.add_branch_graph(u.default_locale(), root).unwrap();
    u.update();
    Scene { u, root_tg, leaf_tg }
}

/// Median time of a transform change followed by `step`.
fn change_then(u: &mut VirtualUniverse, tg: NodeId, runs: usize, step: fn(&mut VirtualUniverse)) -> Duration {
    let mut angle = 0.0f32;
    median(runs, || {
        angle += 0.001;
        u.set_transform(tg, Transform3D::rot_y(angle)).unwrap();
        step(u);
    })
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn ns(d: Duration) -> f64 {
    d.as_secs_f64() * 1e9
}

fn main() {
    println!("scenegraph benchmark (median of repeated runs, this machine)");
    // `cargo bench -p scenegraph --bench graph -- feed` runs the change feed's section alone.
    if std::env::args().skip(1).any(|a| a == "feed") {
        feed_benches();
        return;
    }
    let Scene { mut u, root_tg, leaf_tg } = java3d_scene();
    let nodes = u.node_count();
    let mut shapes = 0usize;
    let mut linked = 0usize;
    u.for_each_instance(|i| {
        shapes += (i.leaf == LeafKind::Shape) as usize;
        linked += !i.links.is_empty() as usize;
    });
    println!("\nJava3D-style graph: {nodes} nodes, {shapes} shape instances ({linked} through Links)");
    let leaf = change_then(&mut u, leaf_tg, 5001, VirtualUniverse::update_transforms);
    let leaf_all = change_then(&mut u, leaf_tg, 5001, VirtualUniverse::update);
    let root = change_then(&mut u, root_tg, 51, VirtualUniverse::update_transforms);
    let root_all = change_then(&mut u, root_tg, 51, VirtualUniverse::update);
    let traverse = median(31, || {
        let mut n = 0usize;
        u.for_each_instance(|i| n += black_box(i.local_to_vworld.w_axis.x) as usize & 1);
        black_box(n);
    });
    println!("  leaf TG change, world-transform update: {:>9.0} ns", ns(leaf));
    println!("  leaf TG change, transforms + bounds:    {:>9.0} ns", ns(leaf_all));
    println!(
        "  root TG change, world-transform update: {:>9.3} ms  ({:.1} ns/node; three.js {THREE_JS_UPDATE_MS} ms: {:.0}x faster)",
        ms(root),
        ns(root) / nodes as f64,
        THREE_JS_UPDATE_MS / ms(root)
    );
    println!(
        "  root TG change, transforms + bounds:    {:>9.3} ms  ({:.1} ns/node)",
        ms(root_all),
        ns(root_all) / nodes as f64
    );
    println!(
        "  full instance traversal:                {:>9.3} ms  ({:.1} ns/instance)",
        ms(traverse),
        ns(traverse) / shapes as f64
    );

    println!("\nthree.js-style graphs: every node a TransformGroup, fan-out 10");
    println!(
        "  {:>9} {:>16} {:>16} {:>18} {:>14}",
        "nodes", "leaf change ns", "root change ms", "root ns/node", "vs three.js"
    );
    for n in [1_111usize, 11_111, 101_101, 1_111_111] {
        let Scene { mut u, root_tg, leaf_tg } = all_transform_scene(n);
        let nodes = u.node_count();
        let leaf = change_then(&mut u, leaf_tg, 5001, VirtualUniverse::update_transforms);
        let root = change_then(&mut u, root_tg, if n > 200_000 { 11 } else { 51 }, VirtualUniverse::update_transforms);
        let vs = if n == 101_101 { format!("{:.0}x faster", THREE_JS_UPDATE_MS / ms(root)) } else { String::new() };
        println!("  {nodes:>9} {:>16.0} {:>16.3} {:>18.1} {vs:>14}", ns(leaf), ms(root), ns(root) / nodes as f64);
    }

    feed_benches();
}

/// Medians of `f(false)` and `f(true)` over `rounds` rounds taking turns (first, second, first, …), each the
/// median of `runs` calls.
fn in_turns(rounds: usize, runs: usize, mut f: impl FnMut(bool)) -> (Duration, Duration) {
    let (mut ta, mut tb) = (Vec::new(), Vec::new());
    for _ in 0..rounds {
        ta.push(median(runs, || f(false)));
        tb.push(median(runs, || f(true)));
    }
    ta.sort();
    tb.sort();
    (ta[rounds / 2], tb[rounds / 2])
}

fn feed_benches() {
    println!("\nchange feed and the caches on it (medians of 5 rounds taking turns)");
    // 1. By-reference updates of a 1M-point array: empty, and 1 % of it, beside writing that range into a Vec.
    let n = 1_000_000usize;
    let mut u = VirtualUniverse::new();
    let _cursor = u.change_cursor();
    let mut g = GeometryBuilder::new(Primitive::Points).coordinates(vec![0.0; 3 * n]).by_reference().build().unwrap();
    g.set_capability(Capability::AllowRefDataWrite).unwrap();
    let points = u.add_geometry(g);
    let range = n / 2..n / 2 + n / 100;
    let mut plain = vec![0.0f32; 3 * n];
    let mut value = 0.0f32;
    let empty = median(20001, || {
        u.update_geometry(points, &mut |_: &mut VertexData| 0..0).unwrap();
    });
    let (ranged, written) = in_turns(5, 101, |bare| {
        value += 1.0;
        let r = range.clone();
        if bare {
            for x in &mut plain[3 * r.start..3 * r.end] {
                *x = value;
            }
            black_box(&plain);
            return;
        }
        u.update_geometry(points, &mut |d: &mut VertexData| {
            let c = d.coordinates_mut().expect("separate arrays");
            for x in &mut c[3 * r.start..3 * r.end] {
                *x = value;
            }
            r.clone()
        })
        .unwrap();
    });
    println!("  empty by-reference update, 1M points:   {:>9.0} ns  (target <= 1000 ns)", ns(empty));
    println!(
        "  1% by-reference update, 1M points:      {:>9.1} us  (writing the range alone {:.1} us: {:.2}x; target <= 2x)",
        ns(ranged) / 1e3,
        ns(written) / 1e3,
        ranged.as_secs_f64() / written.as_secs_f64()
    );

    // 2. A pick in the 100k-instance scene, with nothing changed and after one leaf transform change.
    let Scene { mut u, leaf_tg, .. } = java3d_scene();
    let mut tool = PickTool::new(PickShape::ray(DVec3::new(50.0, 0.05, 10.0), DVec3::NEG_Z).unwrap());
    tool.pick_closest(&u).unwrap();
    let walks = tool.instance_walks();
    let mut angle = 0.0f32;
    let (still, changed) = in_turns(5, 201, |change| {
        if change {
            angle += 0.001;
            u.set_transform(leaf_tg, Transform3D::rot_y(angle)).unwrap();
        }
        black_box(tool.pick_closest(&u).unwrap());
    });
    let walked = tool.instance_walks() - walks;
    println!(
        "  pick, 100k instances, nothing changed:  {:>9.1} us\n  pick after one transform change:        {:>9.1} us  ({:.2}x; target <= 2x; {walked} walks of the instances)",
        ns(still) / 1e3,
        ns(changed) / 1e3,
        changed.as_secs_f64() / still.as_secs_f64()
    );

    // 3. A pick after a 1 % range update of a 2M-triangle grid, against one after the whole grid changed.
    let side = 1025usize;
    let mut coords = Vec::with_capacity(3 * side * side);
    for z in 0..side {
        for x in 0..side {
            coords.extend_from_slice(&[x as f32, ((x * 7 + z * 13) % 17) as f32 * 0.1, z as f32]);
        }
    }
    let mut indices = Vec::with_capacity(6 * (side - 1) * (side - 1));
    for z in 0..side - 1 {
        for x in 0..side - 1 {
            let i = (z * side + x) as u32;
            let s = side as u32;
            indices.extend_from_slice(&[i, i + s, i + 1, i + 1, i + s, i + s + 1]);
        }
    }
    let mut g =
        GeometryBuilder::new(Primitive::Triangles).coordinates(coords).indices(indices).by_reference().build().unwrap();
    g.set_capability(Capability::AllowRefDataWrite).unwrap();
    let mut u = VirtualUniverse::new();
    let grid = u.add_geometry(g);
    let shape = u.new_shape(&[grid], None).unwrap();
    let root = u.new_branch_group();
    u.add_child(root, shape).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut tool = PickTool::new(PickShape::ray(DVec3::new(512.3, 100.0, 512.7), DVec3::NEG_Y).unwrap());
    tool.pick_closest(&u).unwrap();
    let vertices = side * side;
    let part = vertices / 2..vertices / 2 + vertices / 100;
    let mut lift = 0.0f32;
    let (one_percent, whole) = in_turns(5, 3, |all| {
        lift = if lift > 0.0 { 0.0 } else { 0.01 };
        let l = lift;
        let r = if all { 0..vertices } else { part.clone() };
        u.update_geometry(grid, &mut |d: &mut VertexData| {
            let c = d.coordinates_mut().expect("separate arrays");
            for v in r.clone() {
                c[3 * v + 1] = ((v * 7) % 17) as f32 * 0.1 + l;
            }
            r.clone()
        })
        .unwrap();
        black_box(tool.pick_closest(&u).unwrap());
    });
    println!(
        "  2M-triangle grid, 1% update + pick:     {:>9.2} ms\n  whole grid update + pick (full refit):  {:>9.2} ms  ({:.1}%; target <= 10%)",
        ms(one_percent),
        ms(whole),
        100.0 * one_percent.as_secs_f64() / whole.as_secs_f64()
    );
}
