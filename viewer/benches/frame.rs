//! Renderer benchmark on whatever adapter is present (Mesa's llvmpipe on machines without a GPU): frame time of the
//! demo terrain (513×513), of 100k and of 1M instances of a small shape, triangles per second, and the ratio to a
//! bare replay of the same frame's wgpu calls (same buffers, pipelines, uniforms and instance data) in the same run:
//! the renderer's own overhead.
//!
//! `cargo bench -p viewer --bench frame`

use std::time::Instant;

use scenegraph::*;
use viewer::Renderer;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn time(runs: usize, mut f: impl FnMut()) -> f64 {
    median(
        (0..runs)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

/// Times `runs` frames of `u` and as many bare replays of the same frame's wgpu calls, and prints both.
fn measure(r: &mut Renderer, u: &mut VirtualUniverse, runs: usize, label: &str) {
    r.render(u, None).unwrap();
    let full = time(runs, || drop(r.render(u, None).unwrap()));
    let (tris, calls) = (r.stats.triangles, r.stats.draw_calls);
    let bare = time(runs, || drop(r.bare_frame().unwrap()));
    println!(
        "  {label}: {:.1} ms/frame ({calls} draw call(s), {tris} triangles, {:.1} M triangles/s); bare replay {:.1} ms: renderer overhead {:.2}x",
        full * 1e3,
        tris as f64 / full / 1e6,
        bare * 1e3,
        full / bare
    );
}

fn main() {
    let (w, h) = (1280, 720);
    let mut r = Renderer::new_headless(w, h).expect("an adapter");
    println!("viewer benchmark at {w}×{h} on {}", r.adapter_info);

    // The demo terrain.
    let mut demo = viewer::demo::build(&viewer::demo::DemoParams::default()).unwrap();
    demo.universe.tick(0, &[]).unwrap();
    measure(&mut r, &mut demo.universe, 5, "demo terrain 513²");

    for n in [100_000usize, 1_000_000] {
        let mut u = VirtualUniverse::new();
        let root = u.new_branch_group();
        let g = u.add_geometry(color_cube(0.002));
        let app = u.add_appearance(Appearance::new().with_coloring(ColoringAttributes {
            color: glam::Vec3::new(0.3, 0.5, 1.0),
            shade_model: ShadeModel::Flat,
        }));
        let side = (n as f32).sqrt().ceil() as usize;
        for k in 0..n {
            let (i, j) = (k % side, k / side);
            let at = glam::Vec3::new(i as f32 / side as f32 * 2.0 - 1.0, j as f32 / side as f32 * 2.0 - 1.0, 0.0);
            let tg = u.new_transform_group(Transform3D::from_translation(at).unwrap());
            let s = u.new_shape(&[g], Some(app)).unwrap();
            u.add_child(tg, s).unwrap();
            u.add_child(root, tg).unwrap();
        }
        u.add_branch_graph(u.default_locale(), root).unwrap();
        measure(&mut r, &mut u, 3, &format!("{n} instances"));
    }
}
