//! Scene-graph benchmark: cached world-transform updates and the instance traversal on ~100k-node graphs.
//!
//! Run with `cargo bench -p scenegraph --bench graph`. Prints ns per node and the ratio to the anchor measured here
//! for three.js (`updateMatrixWorld` on a 101k-node tree: about 17 ms, whether the root or one leaf changed).

use std::hint::black_box;
use std::time::{Duration, Instant};

use glam::Vec3;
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
}
