//! The thesis's Table 4.1 again (issue "Water I" §10.2): frames per second for 100 to 1 000 000 drops drawn as
//! boxes, spheres and billboards ("sprite") from one by-reference PointArray at 1280×720, every drop moved each
//! frame through `update_geometry` (as the simulation writes them), beside the thesis's figures; and the bytes
//! uploaded per frame, checked against 16 per moved drop. A fourth column, "sprite+rgb", gives every drop a colour
//! too (rewritten each frame, as colouring by phase does).
//!
//! A frame is the drops' update, the renderer's frame and the wait for the device to finish it (no read-back: a
//! window presents from the target). FPS is 1 / the median frame time over a few frames (at most 60, about 2 s a
//! case; at least 3, or 2 where a warm-up frame took over 10 s: 1M spheres) after warm-up frames (2; 1 from 100k
//! drops on).
//!
//! `cargo bench -p viewer --bench table41 [-- rows=100,1000 shapes=box,sphere,sprite,sprite+rgb]`, or the
//! variables `TABLE41_ROWS` and `TABLE41_SHAPES`. Exits with 1 when a case uploads more than 16 bytes per drop.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use glam::Vec3;
use scenegraph::*;
use viewer::Renderer;

/// The thesis's Table 4.1 (Pentium M 1.73 GHz, Intel 915GM, Java3D 1.5.1): drops, then average FPS of boxes from
/// one QuadArray, of Box primitives and of Sphere primitives (`None`: not responding).
const THESIS: [(usize, [Option<u32>; 3]); 8] = [
    (100, [Some(154), Some(88), Some(24)]),
    (200, [Some(140), Some(50), Some(12)]),
    (500, [Some(109), Some(21), Some(5)]),
    (1_000, [Some(79), Some(10), Some(2)]),
    (5_000, [Some(26), Some(2), Some(1)]),
    (10_000, [Some(15), Some(1), Some(0)]),
    (50_000, [Some(3), Some(0), None]),
    (100_000, [Some(1), None, None]),
];

const ROWS: [usize; 5] = [100, 1_000, 10_000, 100_000, 1_000_000];
const BUDGET_BYTES_PER_DROP: f64 = 16.0;

#[derive(Clone, Copy, Debug, PartialEq)]
struct Case {
    name: &'static str,
    shape: SpriteShape,
    colored: bool,
}

const SHAPES: [Case; 4] = [
    Case { name: "box", shape: SpriteShape::Box, colored: false },
    Case { name: "sphere", shape: SpriteShape::Sphere, colored: false },
    Case { name: "sprite", shape: SpriteShape::Billboard, colored: false },
    Case { name: "sprite+rgb", shape: SpriteShape::Billboard, colored: true },
];

/// Drop size, world units: about 4 pixels at the volume's centre (camera 3 back, 45° vertical field of view).
const DROP_SIZE: f32 = 0.015;

/// What one case measured.
struct Measured {
    fps: f64,
    frame_ms: f64,
    frames: usize,
    bytes: f64,
}

/// The cases to run, from the arguments (`rows=…`, `shapes=…`) or the environment.
fn selection() -> Result<(Vec<usize>, Vec<Case>), String> {
    let mut rows = std::env::var("TABLE41_ROWS").ok();
    let mut shapes = std::env::var("TABLE41_SHAPES").ok();
    // `cargo bench` passes `--bench`; other flags are refused.
    for a in std::env::args().skip(1).filter(|a| a != "--bench") {
        match a.split_once('=') {
            Some(("rows", v)) => rows = Some(v.to_string()),
            Some(("shapes", v)) => shapes = Some(v.to_string()),
            _ => return Err(format!("unknown argument {a:?} (rows=100,1000 shapes=box,sphere,sprite,sprite+rgb)")),
        }
    }
    let rows = match rows {
        None => ROWS.to_vec(),
        Some(v) => v
            .split(',')
            .map(|r| match r.trim().replace('_', "").parse::<usize>() {
                Ok(n) if (1..=10_000_000).contains(&n) => Ok(n),
                _ => Err(format!("rows: {r:?} is not a drop count in 1..=10000000")),
            })
            .collect::<Result<_, _>>()?,
    };
    let shapes = match shapes {
        None => SHAPES.to_vec(),
        Some(v) => v
            .split(',')
            .map(|s| {
                SHAPES
                    .iter()
                    .copied()
                    .find(|c| c.name == s.trim())
                    .ok_or_else(|| format!("shapes: {s:?} is not one of {:?}", SHAPES.map(|c| c.name)))
            })
            .collect::<Result<_, _>>()?,
    };
    Ok((rows, shapes))
}

/// `n` drops at keyed random places in a 4 × 2.4 × 2 volume around the origin (what the camera sees).
fn drop_positions(n: usize) -> Vec<f32> {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        // SplitMix64.
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    };
    (0..n).flat_map(|_| [4.0 * next() - 2.0, 2.4 * next() - 1.2, 2.0 * next() - 1.0]).collect()
}

/// A universe with a camera 3 back on +z, a light, and `n` drops as one by-reference PointArray of sprites.
fn scene(n: usize, case: Case) -> Result<(VirtualUniverse, GeometryId), SceneGraphError> {
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let eye = u.new_transform_group(Transform3D::from_translation(Vec3::new(0.0, 0.0, 3.0))?);
    let vp = u.new_view_platform(ViewPlatform::default())?;
    u.add_child(eye, vp)?;
    u.add_child(root, eye)?;
    u.add_view(View { view_platform: Some(vp), back_clip_distance: 10.0, ..View::default() })?;
    let everywhere = BoundingSphere::new(Vec3::ZERO, 100.0)?;
    let sun =
        u.new_light(Light::directional(Vec3::ONE, Vec3::new(-1.0, -1.0, -1.0)).with_influencing_bounds(everywhere))?;
    u.add_child(root, sun)?;
    let mut b = GeometryBuilder::new(Primitive::Points).coordinates(drop_positions(n));
    if case.colored {
        b = b.colors3(
            (0..n).flat_map(|i| if i.is_multiple_of(2) { [0.55, 0.85, 1.0] } else { [0.1, 0.3, 0.95] }).collect(),
        );
    }
    let mut g = b.by_reference().build()?;
    g.set_capability(Capability::AllowRefDataWrite)?;
    let g = u.add_geometry(g);
    let blue = Vec3::new(0.55, 0.72, 1.0);
    let app = u.add_appearance(
        Appearance::new()
            .with_material(Material { ambient: blue * 0.6, diffuse: blue, ..Material::default() })
            .with_point(PointAttributes {
                sprite: Some(PointSprite::new(case.shape, DROP_SIZE)),
                ..Default::default()
            }),
    );
    let s = u.new_shape(&[g], Some(app))?;
    u.add_child(root, s)?;
    u.add_branch_graph(u.default_locale(), root)?;
    Ok((u, g))
}

/// Moves every drop down a little (wrapping at the bottom) and, for coloured drops, swaps each drop's colour: the
/// whole array written in place, its whole range reported.
fn fall(u: &mut VirtualUniverse, g: GeometryId, frame: usize) -> Result<(), SceneGraphError> {
    u.update_geometry(g, &mut |d: &mut VertexData| {
        let Some(c) = d.coordinates_mut() else { return 0..0 };
        for y in c.iter_mut().skip(1).step_by(3) {
            *y = if *y < -1.2 { *y + 2.4 } else { *y - 0.004 };
        }
        let n = c.len() / 3;
        if let Some(colors) = d.colors_mut() {
            for (i, rgb) in colors.chunks_exact_mut(3).enumerate() {
                let air = (i + frame).is_multiple_of(2);
                rgb.copy_from_slice(if air { &[0.55, 0.85, 1.0] } else { &[0.1, 0.3, 0.95] });
            }
        }
        0..n
    })?;
    Ok(())
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Frames of `n` drops of `case`: warm-up frames, then a few (see the module's comment).
fn measure(r: &mut Renderer, n: usize, case: Case) -> Result<Measured, Box<dyn std::error::Error>> {
    let (mut u, g) = scene(n, case)?;
    // One frame: its time, s, and the bytes it uploaded.
    let mut frame = |u: &mut VirtualUniverse, k: usize| -> Result<(f64, usize), Box<dyn std::error::Error>> {
        let t = Instant::now();
        fall(u, g, k)?;
        r.draw(u, None)?;
        r.device().poll(wgpu::PollType::Wait { submission_index: None, timeout: None })?;
        Ok((t.elapsed().as_secs_f64(), r.stats.bytes_uploaded))
    };
    let warmup = if n >= 100_000 { 1 } else { 2 };
    let mut slow = false;
    for k in 0..warmup {
        slow |= frame(&mut u, k)?.0 > 10.0;
    }
    let least = if slow { 2 } else { 3 };
    let (mut times, mut bytes) = (Vec::new(), Vec::new());
    let started = Instant::now();
    while times.len() < 60 && (times.len() < least || started.elapsed() < Duration::from_secs(2)) {
        let (t, b) = frame(&mut u, times.len() + warmup)?;
        times.push(t);
        bytes.push(b as f64);
    }
    let frame_s = median(times.clone());
    Ok(Measured { fps: 1.0 / frame_s, frame_ms: frame_s * 1e3, frames: times.len(), bytes: median(bytes) })
}

fn thesis(n: usize, column: usize) -> String {
    match THESIS.iter().find(|t| t.0 == n) {
        Some((_, v)) => v[column].map_or("n.r.".to_string(), |f| f.to_string()),
        None => "–".to_string(),
    }
}

fn run() -> Result<bool, Box<dyn std::error::Error>> {
    let (rows, shapes) = selection()?;
    let (w, h) = (1280, 720);
    let mut r = Renderer::new_headless(w, h)?;
    println!("Table 4.1 again at {w}×{h} on {}", r.adapter_info);
    println!(
        "drops of {DROP_SIZE} in a 4 × 2.4 × 2 volume 3 in front of the eye, one directional light, every drop \
         moved each frame through update_geometry; FPS = 1 / median frame (update + draw + device wait)"
    );
    let mut results: Vec<(usize, Vec<Measured>)> = Vec::new();
    for &n in &rows {
        let mut row = Vec::new();
        for &case in &shapes {
            let m = measure(&mut r, n, case)?;
            eprintln!("  {n} {}: {:.2} ms/frame over {} frames", case.name, m.frame_ms, m.frames);
            row.push(m);
        }
        results.push((n, row));
    }
    println!();
    let header: String = shapes.iter().map(|c| format!(" {:>10}", c.name)).collect();
    println!("{:>9} |{header} | thesis: QuadArray boxes  Box prim.  Sphere prim.", "drops");
    for (n, row) in &results {
        let fps: String = row
            .iter()
            .map(|m| if m.fps >= 10.0 { format!(" {:>10.1}", m.fps) } else { format!(" {:>10.2}", m.fps) })
            .collect();
        println!("{n:>9} |{fps} | {:>23} {:>10} {:>13}", thesis(*n, 0), thesis(*n, 1), thesis(*n, 2));
    }
    println!("(FPS; thesis: Pentium M 1.73 GHz, Intel 915GM, Java3D 1.5.1; n.r. = not responding, – = not measured)");
    println!();
    println!("bytes uploaded per frame / per moved drop (budget {BUDGET_BYTES_PER_DROP} B a drop):");
    let mut within = true;
    for (n, row) in &results {
        let cells: Vec<String> = row
            .iter()
            .zip(&shapes)
            .map(|(m, c)| {
                let per = m.bytes / *n as f64;
                let ok = per <= BUDGET_BYTES_PER_DROP;
                within &= ok;
                let over = if ok { "" } else { " OVER" };
                format!("{} {:.0} B / {per:.1} B{over} ({} frames)", c.name, m.bytes, m.frames)
            })
            .collect();
        println!("{n:>9} | {}", cells.join(" · "));
    }
    println!("upload ≤ {BUDGET_BYTES_PER_DROP} B per changed drop: {}", if within { "yes" } else { "NO" });
    Ok(within)
}

fn main() -> ExitCode {
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("table41: {e}");
            ExitCode::from(2)
        }
    }
}
