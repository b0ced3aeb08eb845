//! What a by-reference `update_geometry` of a 1M-point PointArray costs when the updater changes 0 or 100 points:
//! the bounds are only reset, so the cost does not grow with the array. Then the one bounds pass a reader pays.
//!
//! `cargo run --release -p scenegraph --example update_cost`

use std::time::Instant;

use glam::Vec3;
use scenegraph::*;

const POINTS: usize = 1_000_000;
const ROUNDS: usize = 200;

fn main() -> Result<()> {
    let mut u = VirtualUniverse::new();
    let coords: Vec<f32> = (0..POINTS * 3).map(|i| (i % 1000) as f32 * 0.01).collect();
    let mut g = GeometryBuilder::new(Primitive::Points).coordinates(coords).by_reference().build()?;
    g.set_capability(Capability::AllowRefDataWrite)?;
    let geom = u.add_geometry(g);
    let scene = u.new_branch_group();
    let shape = u.new_shape(&[geom], None)?;
    u.add_child(scene, shape)?;
    u.add_branch_graph(u.default_locale(), scene)?;
    u.update();

    // (changed points, spacing): none; 100 in a row; 100 spread over 100k (the range reported spans them all).
    for (changed, step) in [(0usize, 1usize), (100, 1), (100, 1000)] {
        let mut times = Vec::with_capacity(ROUNDS);
        for round in 0..ROUNDS {
            let t = Instant::now();
            u.update_geometry(geom, &mut |d: &mut VertexData| {
                let c = d.coordinates_mut().expect("separate arrays");
                for k in 0..changed {
                    c[3 * (step * k) + 1] = round as f32 * 0.001;
                }
                0..if changed == 0 { 0 } else { step * (changed - 1) + 1 }
            })?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        times.sort_by(f64::total_cmp);
        println!(
            "update_geometry of a {POINTS}-point by-reference PointArray, {changed:>3} points changed \
             (every {step}): median {:.4} ms, max {:.4} ms over {ROUNDS} rounds",
            times[ROUNDS / 2],
            times[ROUNDS - 1]
        );
    }
    // The one pass a reader pays after a change (the renderer's culling, once a frame), median of 20.
    let mut reads = Vec::new();
    let mut b = BoundingBox::EMPTY;
    for _ in 0..20 {
        u.update_geometry(geom, &mut |_: &mut VertexData| 0..1)?;
        let t = Instant::now();
        b = u.geometry(geom)?.bounds();
        reads.push(t.elapsed().as_secs_f64() * 1e3);
    }
    reads.sort_by(f64::total_cmp);
    println!("first bounds() read after an update: median {:.2} ms over 20 (upper {:?})", reads[10], b.upper);
    assert!(b.upper.cmple(Vec3::splat(10.0)).all());
    Ok(())
}
