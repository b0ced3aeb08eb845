//! Renderer benchmark on whatever adapter is present (Mesa's llvmpipe on machines without a GPU): frame time of the
//! demo terrain (513×513), triangles per second, and the ratio to a bare wgpu draw of the same vertex buffer in the
//! same run (the renderer's own overhead).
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

fn main() {
    let (w, h) = (1280, 720);
    let mut r = Renderer::new_headless(w, h).expect("an adapter");
    println!("viewer benchmark at {w}×{h} on {}", r.adapter_info);

    // The demo terrain.
    let mut demo = viewer::demo::build(&viewer::demo::DemoParams::default()).unwrap();
    demo.universe.tick(0, &[]).unwrap();
    r.render(&mut demo.universe, None).unwrap();
    let full = time(5, || drop(r.render(&mut demo.universe, None).unwrap()));
    let tris = r.stats.triangles;
    let NodeKind::Shape3D(s) = demo.universe.node_kind(demo.terrain).unwrap().clone() else { unreachable!() };
    let bare = time(5, || drop(r.bare_frame(&demo.universe, s.geometries[0], 1).unwrap()));
    println!(
        "  demo terrain 513²: {:.1} ms/frame ({tris} triangles, {:.1} M triangles/s); bare wgpu draw {:.1} ms: renderer overhead {:.2}x",
        full * 1e3,
        tris as f64 / full / 1e6,
        bare * 1e3,
        full / bare
    );

    // Many-instance frames (100k, 1M) are not measured yet: a scene of 1k separate instanced cubes without a View
    // did not finish a frame in this benchmark on llvmpipe (the tests' 100 cubes do); to investigate next.
}
