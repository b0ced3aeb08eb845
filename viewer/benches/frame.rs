//! Renderer benchmark on whatever adapter is present (Mesa's llvmpipe on machines without a GPU): frame time of the
//! demo terrain (513×513), of 100k and of 1M instances of a small shape, triangles per second, and the ratio to a
//! bare replay of the same frame's wgpu calls (same buffers, pipelines, uniforms and instance data) in the same run:
//! the renderer's own overhead; and 100k box drops (a by-reference PointArray drawn as Box sprites, every point
//! moved each frame) against the 100k cube instances, frames alternating in the same run.
//!
//! `cargo bench -p viewer --bench frame [-- NAME]` (NAME: terrain, 100k, 1m, drops, shadows or lod; all when left
//! out)

use std::time::Instant;

use scenegraph::*;
use viewer::Renderer;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Times `runs` frames of `u` and as many bare replays of the same frame's wgpu calls, taking turns (frame, replay,
/// frame, …), and prints both with the bytes a frame uploaded after the first.
/// A change made to the scene before frame `k`.
type Change = dyn FnMut(&mut VirtualUniverse, usize);

/// With `change`, called before each frame, the scene changes every frame: the whole draw list is built and
/// prepared again (without, an unchanged frame replays the last prepared one).
fn measure(r: &mut Renderer, u: &mut VirtualUniverse, runs: usize, label: &str, mut change: Option<&mut Change>) {
    r.render(u, None).unwrap();
    let (mut full, mut bare, mut uploaded) = (Vec::new(), Vec::new(), 0usize);
    for k in 0..runs {
        if let Some(f) = change.as_mut() {
            f(u, k);
        }
        let t = Instant::now();
        r.render(u, None).unwrap();
        full.push(t.elapsed().as_secs_f64());
        uploaded = uploaded.max(r.stats.bytes_uploaded);
        let t = Instant::now();
        drop(r.bare_frame().unwrap());
        bare.push(t.elapsed().as_secs_f64());
    }
    let (full, bare) = (median(full), median(bare));
    let (tris, calls) = (r.stats.triangles, r.stats.draw_calls);
    println!(
        "  {label}: {:.1} ms/frame ({calls} draw call(s), {tris} triangles, {:.1} M triangles/s, at most {uploaded} bytes uploaded a frame after the first); bare replay {:.1} ms: renderer overhead {:.2}x",
        full * 1e3,
        tris as f64 / full / 1e6,
        bare * 1e3,
        full / bare
    );
}

/// 100k cubes at the points of a grid over [-1, 1]², one TransformGroup each, sharing one geometry; and the first
/// cube's TransformGroup (writable).
fn cube_grid(n: usize) -> (VirtualUniverse, NodeId) {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let g = u.add_geometry(color_cube(0.002));
    let app =
        u.add_appearance(Appearance::new().with_coloring(ColoringAttributes {
            color: glam::Vec3::new(0.3, 0.5, 1.0),
            shade_model: ShadeModel::Flat,
        }));
    let mut first = None;
    for at in grid(n) {
        let tg = u.new_transform_group(Transform3D::from_translation(at).unwrap());
        if first.is_none() {
            u.set_capability(tg, Capability::AllowTransformWrite).unwrap();
            first = Some(tg);
        }
        let s = u.new_shape(&[g], Some(app)).unwrap();
        u.add_child(tg, s).unwrap();
        u.add_child(root, tg).unwrap();
    }
    u.add_branch_graph(u.default_locale(), root).unwrap();
    (u, first.expect("n > 0"))
}

fn grid(n: usize) -> impl Iterator<Item = glam::Vec3> {
    let side = (n as f32).sqrt().ceil() as usize;
    (0..n).map(move |k| {
        let (i, j) = (k % side, k / side);
        glam::Vec3::new(i as f32 / side as f32 * 2.0 - 1.0, j as f32 / side as f32 * 2.0 - 1.0, 0.0)
    })
}

/// The same grid as one by-reference PointArray drawn as Box sprites of the cubes' size (the thesis's drops).
fn box_drops(n: usize) -> (VirtualUniverse, GeometryId) {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let coords: Vec<f32> = grid(n).flat_map(|p| p.to_array()).collect();
    let mut g = GeometryBuilder::new(Primitive::Points).coordinates(coords).by_reference().build().unwrap();
    g.set_capability(Capability::AllowRefDataWrite).unwrap();
    let g = u.add_geometry(g);
    let app = u.add_appearance(
        Appearance::new()
            .with_coloring(ColoringAttributes { color: glam::Vec3::new(0.3, 0.5, 1.0), shade_model: ShadeModel::Flat })
            .with_point(PointAttributes {
                sprite: Some(PointSprite::new(SpriteShape::Box, 0.004)),
                ..Default::default()
            }),
    );
    let s = u.new_shape(&[g], Some(app)).unwrap();
    u.add_child(root, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    (u, g)
}

/// Moves every drop down a little (wrapping at the bottom), as the water module will each frame.
fn fall(u: &mut VirtualUniverse, g: GeometryId) {
    u.update_geometry(g, &mut |d: &mut VertexData| {
        let c = d.coordinates_mut().expect("separate arrays");
        for y in c.iter_mut().skip(1).step_by(3) {
            *y = if *y < -1.0 { *y + 2.0 } else { *y - 0.001 };
        }
        0..c.len() / 3
    })
    .unwrap();
}

/// 100k box drops moved every frame against 100k static cube instances, frames alternating, medians over rounds.
fn drops_vs_cubes(w: u32, h: u32, rounds: usize) {
    let n = 100_000;
    let (mut cubes, _) = cube_grid(n);
    let (mut drops, g) = box_drops(n);
    let mut rc = Renderer::new_headless(w, h).expect("an adapter");
    let mut rd = Renderer::new_headless(w, h).expect("an adapter");
    rc.render(&mut cubes, None).unwrap();
    rd.render(&mut drops, None).unwrap();
    let (mut tc, mut td, mut bytes) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..rounds {
        let t = Instant::now();
        drop(rc.render(&mut cubes, None).unwrap());
        tc.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        fall(&mut drops, g);
        drop(rd.render(&mut drops, None).unwrap());
        td.push(t.elapsed().as_secs_f64());
        bytes.push(rd.stats.bytes_uploaded as f64);
    }
    let (c, d) = (median(tc), median(td));
    println!(
        "  {n} cube instances: {:.1} ms/frame ({} draw call(s), {} triangles, {} bytes uploaded)",
        c * 1e3,
        rc.stats.draw_calls,
        rc.stats.triangles,
        rc.stats.bytes_uploaded
    );
    println!(
        "  {n} box drops (all moved each frame): {:.1} ms/frame ({} draw call(s), {} triangles, {:.0} bytes uploaded/frame)",
        d * 1e3,
        rd.stats.draw_calls,
        rd.stats.triangles,
        median(bytes)
    );
    println!("  drops / cubes: {:.2}x (medians over {rounds} alternating rounds)", d / c);
}

fn main() {
    // `cargo bench -p viewer --bench frame -- drops` runs only the cases whose name holds "drops".
    let filter: Option<String> = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    let run = |name: &str| filter.as_ref().is_none_or(|f| name.contains(f.as_str()));
    let (w, h) = (1280, 720);
    let mut r = Renderer::new_headless(w, h).expect("an adapter");
    println!("viewer benchmark at {w}×{h} on {}", r.adapter_info);

    if run("terrain") {
        let mut demo = viewer::demo::build(&viewer::demo::DemoParams::default()).unwrap();
        demo.universe.tick(0, &[]).unwrap();
        measure(&mut r, &mut demo.universe, 5, "demo terrain 513²", None);
    }
    for (n, name) in [(100_000usize, "100k"), (1_000_000, "1m")] {
        if run(name) {
            let (mut u, first) = cube_grid(n);
            measure(&mut r, &mut u, 3, &format!("{n} instances, static"), None);
            let mut nudge = move |u: &mut VirtualUniverse, k: usize| {
                let at = glam::Vec3::new(-1.0, -1.0, 0.001 * (k % 2) as f32);
                u.set_transform(first, Transform3D::from_translation(at).unwrap()).unwrap();
            };
            measure(&mut r, &mut u, 3, &format!("{n} instances, one moved a frame"), Some(&mut nudge));
        }
    }
    if run("drops") {
        drops_vs_cubes(w, h, 7);
    }
    if run("shadows") {
        shadows(w, h);
    }
    if run("lod") {
        lod_vs_full(&mut r, w, h);
    }
}

/// The 513² demo terrain (no rain) with the sun's shadows, frames taking turns: a still view, the eye orbiting
/// the terrain (the casters and the light stay: the shadow map can be kept) and the terrain turning under a still
/// eye (the casters move: the map is drawn every frame); medians of 7 rounds.
fn shadows(w: u32, h: u32) {
    let mut p = viewer::demo::DemoParams::default();
    p.water.rain = false;
    let mut demo = viewer::demo::DemoScene::build(&p).unwrap();
    demo.set_viewport(w, h);
    demo.universe.tick(0, &[]).unwrap();
    let u = &mut demo.universe;
    let mut r = Renderer::new_headless(w, h).expect("an adapter");
    r.set_shadows(true);
    let (eye, turntable) = (demo.eye, demo.turntable);
    let eye0 = u.transform(eye).unwrap();
    let table0 = u.transform(turntable).unwrap();
    r.render(u, None).unwrap();
    let (mut still, mut orbit, mut turn) = (Vec::new(), Vec::new(), Vec::new());
    let frame = |r: &mut Renderer, u: &mut VirtualUniverse, times: &mut Vec<f64>| {
        let t = Instant::now();
        r.render(u, None).unwrap();
        times.push(t.elapsed().as_secs_f64());
    };
    for k in 1..=7 {
        let angle = 0.01 * k as f32;
        frame(&mut r, u, &mut still);
        u.set_transform(eye, Transform3D::rot_y(angle) * eye0).unwrap();
        frame(&mut r, u, &mut orbit);
        u.set_transform(eye, eye0).unwrap();
        u.set_transform(turntable, Transform3D::rot_y(angle) * table0).unwrap();
        frame(&mut r, u, &mut turn);
        u.set_transform(turntable, table0).unwrap();
        // Back to the still view's scene, drawn once untimed.
        r.render(u, None).unwrap();
    }
    println!(
        "  513² demo with shadows: still view {:.0} ms/frame, eye orbiting {:.0} ms, terrain turning {:.0} ms",
        median(still) * 1e3,
        median(orbit) * 1e3,
        median(turn) * 1e3
    );
}

/// The demo terrain by level of detail against its full mesh, at 513², 2049², 4097² and 16385² (generated from its
/// seed; the full 4097² mesh only with `LOD_FULL_4097=1`: 800 MB of vertices, none at 16385²), frames taking turns
/// (full, LOD, full, …), each frame a tick (the LOD's choice of chunks) and a render; medians of 5 rounds; with the
/// issue's targets (the 513² demo 3× faster than its full mesh, 4097² and 16385² at 5 fps or more).
fn lod_vs_full(r: &mut Renderer, w: u32, h: u32) {
    println!("  level of detail against the full mesh (one pixel of error at {w}×{h}):");
    for iterations in [9u32, 11, 12, 14] {
        let side = (1usize << iterations) + 1;
        let full_too = iterations < 12 || (iterations == 12 && std::env::var_os("LOD_FULL_4097").is_some());
        let build = |lod: bool| {
            let mut p = viewer::demo::DemoParams { iterations, lod, ..Default::default() };
            p.water.rain = false;
            let t = Instant::now();
            let mut s = viewer::demo::DemoScene::build(&p).unwrap();
            s.set_viewport(w, h);
            s.universe.tick(0, &[]).unwrap();
            (s, t.elapsed().as_secs_f64())
        };
        let mut lod = build(true);
        let mut full = full_too.then(|| build(false));
        let (mut tf, mut tl, mut clock) = (Vec::new(), Vec::new(), 16);
        let (mut tris_full, mut tris_lod) = (0, 0);
        for _ in 0..5 {
            if let Some((f, _)) = &mut full {
                let t = Instant::now();
                f.universe.tick(clock, &[]).unwrap();
                drop(r.render(&mut f.universe, None).unwrap());
                tf.push(t.elapsed().as_secs_f64());
                tris_full = r.stats.triangles;
            }
            let t = Instant::now();
            lod.0.universe.tick(clock, &[]).unwrap();
            drop(r.render(&mut lod.0.universe, None).unwrap());
            tl.push(t.elapsed().as_secs_f64());
            tris_lod = r.stats.triangles;
            clock += 16;
        }
        let l = median(tl);
        match full {
            Some((_, built)) => {
                let f = median(tf);
                let target =
                    if iterations == 9 { format!(" (target 3x: {})", verdict(f / l >= 3.0)) } else { String::new() };
                println!(
                    "    {side}²: full {:.0} ms/frame ({tris_full} triangles, built in {built:.1} s), LOD {:.0} ms/frame \
                     ({tris_lod} triangles, built in {:.1} s): {:.2}x faster{target}",
                    f * 1e3,
                    l * 1e3,
                    lod.1,
                    f / l
                );
            }
            None => println!(
                "    {side}²: LOD {:.0} ms/frame ({tris_lod} triangles, {:.1} fps, target 5 fps: {}, built in {:.1} s); full \
                 mesh not drawn",
                l * 1e3,
                1.0 / l,
                verdict(l <= 0.2),
                lod.1
            ),
        }
    }
}

fn verdict(met: bool) -> &'static str {
    if met { "met" } else { "not met" }
}
