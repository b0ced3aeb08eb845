//! The README's demo command renders the terrain scene headless and writes a frame.

use std::process::Command;

#[test]
fn the_demo_writes_a_terrain_frame() {
    let out = std::env::temp_dir().join(format!("viewer-demo-{}.png", std::process::id()));
    let run = Command::new(env!("CARGO_BIN_EXE_viewer"))
        .args(["--headless", "--frames", "2", "--iterations", "6", "--size", "160x90", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let img = image::open(&out).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (160, 90));
    let sky = img.get_pixel(0, 0).0;
    let terrain = img.pixels().filter(|p| p.0 != sky).count();
    assert!(terrain > 160 * 90 / 5, "the terrain fills a good part of the frame ({terrain} pixels)");
    let bad = Command::new(env!("CARGO_BIN_EXE_viewer")).args(["--headless", "--size", "0x0"]).output().unwrap();
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("invalid frame size"));
}

fn headless(args: &[&str], out: &std::path::Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_viewer"))
        .args(["--headless", "--iterations", "5", "--size", "400x300"])
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn the_panel_draws_over_headless_frames() {
    let dir = std::env::temp_dir().join(format!("viewer-panel-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (plain, panel) = (dir.join("plain.png"), dir.join("panel.png"));
    assert!(headless(&[], &plain).status.success());
    let run = headless(&["--panel"], &panel);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let (a, b) = (image::open(&plain).unwrap().to_rgba8(), image::open(&panel).unwrap().to_rgba8());
    // The panel sits at the top left: dark where the sky was.
    let p = b.get_pixel(100, 40).0;
    assert!(p[0] < 80 && p[1] < 80 && p[2] < 80, "panel pixel {p:?}");
    assert_eq!(a.get_pixel(390, 290), b.get_pixel(390, 290), "the rest of the frame is unchanged");
}

#[test]
fn record_and_gif_keep_every_frame() {
    let dir = std::env::temp_dir().join(format!("viewer-rec-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let frames = dir.join("frames");
    let run = headless(&["--frames", "3", "--spin", "--record", frames.to_str().unwrap()], &dir.join("a.png"));
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert_eq!(std::fs::read_dir(&frames).unwrap().count(), 3);
    let gif = dir.join("run.gif");
    let run = headless(&["--frames", "3", "--gif", gif.to_str().unwrap()], &dir.join("b.png"));
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let decoder = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(std::fs::File::open(&gif).unwrap()));
    let n = image::AnimationDecoder::into_frames(decoder.unwrap()).count();
    assert_eq!(n, 3);
}

#[test]
fn an_animated_morph_moves_the_terrain_between_frames() {
    // `--morph-animate 2`: 0 → 1 → 0 every 2 s of the universe clock (headless frames are 16 ms apart), so after
    // 40 frames the weight is about 0.64; the still morph at weight 0 shows the first terrain.
    let dir = std::env::temp_dir().join(format!("viewer-morph-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (still, animated, again) = (dir.join("still.png"), dir.join("animated.png"), dir.join("again.png"));
    let morph = ["--morph-seed", "3", "--morph-weight", "0", "--frames", "40"];
    assert!(headless(&morph, &still).status.success());
    let run = headless(&[&morph[..], &["--morph-animate", "2"]].concat(), &animated);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(headless(&[&morph[..], &["--morph-animate", "2"]].concat(), &again).status.success());
    let img = |p: &std::path::Path| image::open(p).unwrap().to_rgba8();
    let differing = img(&still).pixels().zip(img(&animated).pixels()).filter(|(a, b)| a != b).count();
    assert!(differing > 1000, "the animated terrain moved: {differing} pixels");
    assert_eq!(img(&animated), img(&again), "the same frames on the same clock");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_parameters_are_errors_not_panics() {
    let out = std::env::temp_dir().join(format!("viewer-bad-{}.png", std::process::id()));
    for (args, message) in [
        (&["--element", "hexagon:3"][..], "--element"),
        (&["--transparency", "1.5"][..], "--transparency"),
        (&["--iterations", "0"][..], "iterations"),
        (&["--gif", "/nonexistent-dir/x.gif"][..], "/nonexistent-dir/x.gif"),
        (&["--interact", "0"][..], "--interact"),
        (&["--lake-mode", "particles"][..], "--interact"),
        (&["--convert-at-rest"][..], "--lake-mode"),
        (&["--morph-seed", "3", "--morph-weight", "1.5"][..], "--morph-weight"),
        (&["--morph-seed", "3", "--morph-animate", "0.01"][..], "--morph-animate"),
        (&["--morph-seed", "3", "--morph-animate", "NaN"][..], "--morph-animate"),
        (&["--morph-animate", "5"][..], "--morph-animate"),
        (&["--msaa", "often"][..], "--msaa"),
        (&["--ramp", "0:zz0000,1:ffffff"][..], "--ramp"),
        (&["--ramp", "1.5:ff0000"][..], "--ramp"),
        (&["--ramp", "NaN:ff0000"][..], "--ramp"),
        (&["--ramp", "0:ffé000"][..], "--ramp"),
    ] {
        let run = headless(args, &out);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success() && stderr.contains(message), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}

/// `viewer --export scene.glb`: the demo scene (terrain, rain after 30 frames, lights, camera) as glTF, what it
/// cannot hold listed; the file imports back with the terrain's triangles, and the Khronos glTF-Validator (where
/// node finds it: `scripts/validate_gltf.sh`) reports no error and no warning.
#[test]
fn the_demo_scene_exports_to_gltf() {
    let dir = std::env::temp_dir().join(format!("viewer-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let glb = dir.join("scene.glb");
    let run = Command::new(env!("CARGO_BIN_EXE_viewer"))
        .args(["--iterations", "5", "--frames", "30", "--export"])
        .arg(&glb)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(stdout.contains("not in the file: Background") && stdout.contains("Behavior"), "{stdout}");
    let mut u = scenegraph::VirtualUniverse::new();
    let back = scenegraph::gltf::import_file(&mut u, &glb, &Default::default()).unwrap();
    let (mut triangles, mut stack) = (0, vec![back.root]);
    while let Some(n) = stack.pop() {
        if let Ok(scenegraph::NodeKind::Shape3D(s)) = u.node_kind(n) {
            for g in &s.geometries {
                u.geometry(*g).unwrap().for_each_triangle(|_| triangles += 1);
            }
        }
        stack.extend(u.children(n).map(|c| c.to_vec()).unwrap_or_default());
    }
    assert!(triangles >= 2 * 32 * 32, "the 33² terrain's triangles come back: {triangles}");
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/gltf_validate.js");
    match Command::new("node").arg(&script).arg(&glb).output() {
        Ok(o) if o.status.success() => {
            let report = String::from_utf8_lossy(&o.stdout);
            assert!(report.contains(r#""errors":0,"warnings":0,"#), "the validator reports problems: {report}");
        }
        Ok(o) => {
            eprintln!("glTF-Validator not run: {}", String::from_utf8_lossy(&o.stderr).lines().next().unwrap_or(""))
        }
        Err(e) => eprintln!("glTF-Validator not run: node not found ({e})"),
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `viewer MODEL --headless`: a glTF asset and an OBJ file framed by their bounds (the model covers a good part of
/// the frame, the background the rest); an animated asset's frames differ as its animation plays; an unknown
/// extension is a clear error.
#[test]
fn models_open_headless_framed_by_their_bounds() {
    let dir = std::env::temp_dir().join(format!("viewer-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let assets = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenegraph/tests/assets/gltf");
    let obj = dir.join("cube.obj");
    std::fs::write(
        &obj,
        "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n\
         f 1 4 3 2\nf 5 6 7 8\nf 1 5 8 4\nf 2 3 7 6\nf 1 2 6 5\nf 4 8 7 3\n",
    )
    .unwrap();
    let render = |model: &std::path::Path, frames: &str, out: &std::path::Path| {
        let run = Command::new(env!("CARGO_BIN_EXE_viewer"))
            .arg(model)
            .args(["--headless", "--size", "160x120", "--frames", frames, "--out"])
            .arg(out)
            .output()
            .unwrap();
        assert!(run.status.success(), "{}: {}", model.display(), String::from_utf8_lossy(&run.stderr));
        image::open(out).unwrap().to_rgba8()
    };
    for model in [obj.clone(), assets.join("hierarchy.gltf")] {
        let img = render(&model, "1", &dir.join("frame.png"));
        // The model's pixels span a good part of the frame, around its centre, without filling it.
        let sky = img.get_pixel(0, 0).0;
        let covered: Vec<(u32, u32)> =
            img.enumerate_pixels().filter(|(_, _, p)| p.0 != sky).map(|(x, y, _)| (x, y)).collect();
        let (x0, x1) = (covered.iter().map(|c| c.0).min().unwrap(), covered.iter().map(|c| c.0).max().unwrap());
        let (y0, y1) = (covered.iter().map(|c| c.1).min().unwrap(), covered.iter().map(|c| c.1).max().unwrap());
        let what = format!("{}: {} pixels in x {x0}..{x1}, y {y0}..{y1}", model.display(), covered.len());
        assert!(x1 - x0 > 160 * 3 / 10 || y1 - y0 > 120 * 3 / 10, "{what}");
        assert!(x0 > 0 && y0 > 0 && x1 < 159 && y1 < 119, "framed, not cropped: {what}");
        assert!(((x0 + x1) as i32 - 160).abs() < 40 && ((y0 + y1) as i32 - 120).abs() < 30, "centred: {what}");
    }
    let (a, b) = (
        render(&assets.join("animated.gltf"), "2", &dir.join("a.png")),
        render(&assets.join("animated.gltf"), "40", &dir.join("b.png")),
    );
    assert_ne!(a, b, "the animation moves the model between frame 2 and frame 40");
    let bad = Command::new(env!("CARGO_BIN_EXE_viewer")).args(["x.stl", "--headless"]).output().unwrap();
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains(".gltf, .glb or .obj"));
    std::fs::remove_dir_all(&dir).ok();
}

/// `--msaa on` draws 4× samples (the terrain's silhouette against the sky gets blended pixels), `off` one, and
/// `auto` none on the software rasteriser CI has (4× costs it about three times the frame time).
#[test]
fn msaa_is_chosen_by_flag_and_by_adapter() {
    let dir = std::env::temp_dir().join(format!("viewer-msaa-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |mode: &str| {
        let out = dir.join(format!("{mode}.png"));
        let r = headless(&["--no-rain", "--msaa", mode], &out);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        (String::from_utf8_lossy(&r.stdout).to_string(), image::open(&out).unwrap().to_rgba8())
    };
    let (on, smooth) = run("on");
    let (off, hard) = run("off");
    let (auto, _) = run("auto");
    assert!(off.contains("no MSAA"), "{off}");
    if on.contains("MSAA 4×") {
        assert_ne!(smooth, hard, "4× samples change the edges");
    } else {
        assert!(on.contains("no MSAA"), "an adapter without 4× samples draws one: {on}");
    }
    if auto.contains("llvmpipe") || auto.contains("lavapipe") {
        assert!(auto.contains("no MSAA"), "auto is off on a software rasteriser: {auto}");
    }
    assert!(run_bad().contains("--msaa"));
}

fn run_bad() -> String {
    let r = Command::new(env!("CARGO_BIN_EXE_viewer")).args(["--headless", "--msaa", "sometimes"]).output().unwrap();
    assert!(!r.status.success());
    String::from_utf8_lossy(&r.stderr).to_string()
}

/// The sun's shadows on the demo terrain: the lee sides of its ridges get darker, nothing gets lighter.
#[test]
fn shadows_darken_the_lee_of_the_terrains_ridges() {
    let dir = std::env::temp_dir().join(format!("viewer-shadows-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |mode: &str| {
        let out = dir.join(format!("{mode}.png"));
        let r = Command::new(env!("CARGO_BIN_EXE_viewer"))
            .args([
                "--headless",
                "--iterations",
                "8",
                "--size",
                "400x300",
                "--no-rain",
                "--msaa",
                "off",
                "--shadows",
                mode,
            ])
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        (String::from_utf8_lossy(&r.stdout).to_string(), image::open(&out).unwrap().to_rgba8())
    };
    let (on, shadowed) = run("on");
    let (off, plain) = run("off");
    assert!(on.contains(", shadows)") && off.contains("no shadows"), "{on}\n{off}");
    let (mut darker, mut lighter) = (0, 0);
    for (a, b) in plain.pixels().zip(shadowed.pixels()) {
        let (sum_a, sum_b) =
            (a.0[..3].iter().map(|&c| c as i32).sum::<i32>(), b.0[..3].iter().map(|&c| c as i32).sum::<i32>());
        if sum_b < sum_a - 9 {
            darker += 1;
        }
        if sum_b > sum_a + 3 {
            lighter += 1;
        }
    }
    // The demo's sun stands 53° high: the steeper lee slopes of a 257² fractal (about 0.2 % of this frame).
    assert!(darker > 100, "{darker} pixels in shadow");
    assert_eq!(lighter, 0, "a shadow never lights");
}

/// Level of detail against the full mesh: at 320×180 a 513² terrain has two cells a pixel, so the chunks drawn are
/// coarser and far fewer triangles, with the same outline (sky against terrain, within a pixel of error) and the
/// same colours on average; the coarse chunks' normal maps give back the full grid's shading detail (without them
/// 17 % of the pixels differed by more than 8/255, with them 6.4 %). Not met: the issue's bound of 0.5 % — at two
/// cells a pixel the full mesh's shading is aliased (each pixel shows the normal of whichever cell its centre
/// hits), and a surface within a pixel of it hits other cells.
#[test]
fn level_of_detail_looks_like_the_full_mesh_with_fewer_triangles() {
    let dir = std::env::temp_dir().join(format!("viewer-lod-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |lod: bool| {
        let out = dir.join(format!("lod-{lod}.png"));
        let mut c = Command::new(env!("CARGO_BIN_EXE_viewer"));
        c.args([
            "--headless",
            "--iterations",
            "9",
            "--size",
            "320x180",
            "--no-rain",
            "--msaa",
            "off",
            "--shadows",
            "off",
        ]);
        if lod {
            c.arg("--lod");
        }
        let r = c.arg("--out").arg(&out).output().unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let stdout = String::from_utf8_lossy(&r.stdout).to_string();
        let triangles: usize = stdout.split(", ").nth(1).and_then(|t| t.split(' ').next()?.parse().ok()).unwrap();
        let megabytes = |what: &str| -> f64 {
            let field = stdout.split(", ").find(|f| f.ends_with(what)).unwrap_or_default();
            field.split(' ').next().and_then(|m| m.parse().ok()).unwrap()
        };
        // Meshes, and textures (the coarse chunks' normal maps), on the GPU.
        let megabytes = (megabytes("MB of meshes on the GPU"), megabytes("MB of textures"));
        (triangles, megabytes, image::open(&out).unwrap().to_rgba8())
    };
    let (full_triangles, (full_mb, _), full) = run(false);
    let (lod_triangles, (lod_mb, maps_mb), lod) = run(true);
    assert!(lod_triangles * 2 < full_triangles, "{lod_triangles} triangles drawn against {full_triangles}");
    // GPU memory: the meshes of the chunks drawn and cached below twice the height map's own bytes (513² floats:
    // 1.05 MB), and the normal maps (visible chunks' only) as much again at most.
    let map_mb = 513.0 * 513.0 * 4.0 / 1e6;
    assert!(lod_mb < full_mb && lod_mb > 0.0, "{lod_mb} MB of meshes against {full_mb}");
    assert!(lod_mb <= 2.0 * map_mb, "the issue's bound: {lod_mb} MB of meshes");
    assert!(maps_mb > 0.0 && maps_mb <= 2.0 * map_mb, "{maps_mb} MB of normal maps");
    eprintln!(
        "GPU: {lod_mb} MB of meshes and {maps_mb} MB of normal maps by LOD, {full_mb} MB in full; the height map is \
         {map_mb:.2} MB"
    );
    let sky = *full.get_pixel(0, 0);
    let outline = full.pixels().zip(lod.pixels()).filter(|(a, b)| (**a == sky) != (**b == sky)).count();
    let pixels = 320.0 * 180.0;
    assert!(outline as f64 / pixels <= 0.005, "{outline} pixels are sky in one frame only");
    let mean = full
        .pixels()
        .zip(lod.pixels())
        .map(|(a, b)| a.0[..3].iter().zip(&b.0[..3]).map(|(x, y)| x.abs_diff(*y) as f64).sum::<f64>() / 3.0)
        .sum::<f64>()
        / pixels;
    assert!(mean < 5.0, "the mean difference is {mean:.2}/255");
    let differ = full
        .pixels()
        .zip(lod.pixels())
        .filter(|(a, b)| a.0.iter().zip(b.0.iter()).any(|(x, y)| x.abs_diff(*y) > 8))
        .count();
    eprintln!(
        "LOD: {lod_triangles} triangles against {full_triangles}; {outline} outline pixels, mean difference \
         {mean:.2}/255, {:.1} % of the pixels more than 8/255 apart",
        differ as f64 / pixels * 100.0
    );
    assert!(differ as f64 / pixels <= 0.10, "the normal maps keep the shading within 10 % of the pixels");
}

/// The issue's bound where the full mesh is not aliased: a 129² terrain at 320×180 (the 513² demo's pixels a cell
/// at 1280×720) by level of detail, shadows on, differs from the full mesh in at most 0.5 % of the pixels by more
/// than 8/255 (0.22 % here). The chunks, their skirts and the chunks still morphing in the still view are what
/// could differ: with the morph region reaching twice the pixel error, 0.70 % did.
#[test]
fn where_cells_are_pixels_the_level_of_detail_is_the_full_mesh_within_the_bound() {
    let dir = std::env::temp_dir().join(format!("viewer-lod-bound-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |lod: bool| {
        let out = dir.join(format!("lod-{lod}.png"));
        let mut c = Command::new(env!("CARGO_BIN_EXE_viewer"));
        c.args(["--headless", "--iterations", "7", "--size", "320x180", "--no-rain", "--msaa", "off"]);
        if lod {
            c.arg("--lod");
        }
        let r = c.arg("--out").arg(&out).output().unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        // "… (W×H, N triangles, K draw calls, …"
        let stdout = String::from_utf8_lossy(&r.stdout).to_string();
        let draws: usize = stdout.split(", ").nth(2).and_then(|t| t.split(' ').next()?.parse().ok()).unwrap();
        (draws, image::open(&out).unwrap().to_rgba8())
    };
    let ((full_draws, full), (lod_draws, lod)) = (run(false), run(true));
    // The LOD drew its chunks (4 × 4 of 32 cells), the full mesh one shape.
    assert!(lod_draws > full_draws, "{lod_draws} draws by LOD against {full_draws}");
    let differ = full
        .pixels()
        .zip(lod.pixels())
        .filter(|(a, b)| a.0.iter().zip(b.0.iter()).any(|(x, y)| x.abs_diff(*y) > 8))
        .count();
    let share = differ as f64 / (320.0 * 180.0);
    eprintln!("LOD against the full mesh at a cell a pixel or more: {:.2} % of the pixels apart", share * 100.0);
    assert!(share <= 0.005, "{:.2} % of the pixels differ by more than 8/255", share * 100.0);
}

#[test]
fn a_hundred_terrain_changes_leave_only_the_live_terrain_in_the_caches() {
    use scenegraph::pick::{PickShape, PickTool};
    let mut params = viewer::demo::DemoParams { iterations: 4, ..Default::default() };
    params.water.rain = false;
    let mut scene = viewer::demo::build(&params).unwrap();
    let mut r = viewer::Renderer::new_headless(32, 32).unwrap();
    let mut tool = PickTool::new(PickShape::ray(glam::DVec3::new(0.1, 1e4, 0.1), glam::DVec3::NEG_Y).unwrap());
    r.render(&mut scene.universe, None).unwrap();
    let one_terrain = (r.cached_mesh_count(), r.cached_mesh_bytes());
    for seed in 0..100 {
        params.seed = 1000 + seed;
        scene.apply(&params).unwrap();
        r.render(&mut scene.universe, None).unwrap();
        assert!(tool.pick_closest(&scene.universe).unwrap().is_some(), "the terrain under the ray");
    }
    assert_eq!((r.cached_mesh_count(), r.cached_mesh_bytes()), one_terrain, "GPU meshes of the live terrain only");
    assert_eq!(tool.cached_geometry_count(), 1, "the BVH of the live terrain only");
}

#[test]
fn the_largest_generated_terrain_renders_headless() {
    // 4097² (`--iterations 12`, what `terrain generate` makes at its largest): 800 MB of vertices, beyond one
    // buffer of the device, drawn in parts (this panicked once).
    let out = std::env::temp_dir().join(format!("viewer-4097-{}.png", std::process::id()));
    let run = Command::new(env!("CARGO_BIN_EXE_viewer"))
        .args([
            "--headless",
            "--iterations",
            "12",
            "--no-rain",
            "--size",
            "160x90",
            "--msaa",
            "off",
            "--shadows",
            "off",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let said = String::from_utf8_lossy(&run.stdout);
    assert!(said.contains("33554432 triangles"), "{said}");
    let img = image::open(&out).unwrap().to_rgba8();
    let sky = img.get_pixel(0, 0).0;
    let terrain = img.pixels().filter(|p| p.0 != sky).count();
    assert!(terrain > 160 * 90 / 5, "the terrain fills a good part of the frame ({terrain} pixels)");
    std::fs::remove_file(&out).ok();
}

#[test]
fn a_colour_ramp_from_the_command_line_colours_the_terrain() {
    let out = std::env::temp_dir().join(format!("viewer-ramp-{}.png", std::process::id()));
    let run = headless(&["--no-rain", "--shadows", "off", "--ramp", "0:ff0000, 1:#ff0000"], &out);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let img = image::open(&out).unwrap().to_rgba8();
    let sky = img.get_pixel(0, 0).0;
    let terrain: Vec<_> = img.pixels().filter(|p| p.0 != sky).collect();
    assert!(!terrain.is_empty());
    let red = terrain.iter().filter(|p| p.0[0] > 2 * p.0[1].max(p.0[2])).count();
    assert!(red * 10 >= terrain.len() * 9, "{red} of {} terrain pixels are red", terrain.len());
    std::fs::remove_file(&out).ok();
}
