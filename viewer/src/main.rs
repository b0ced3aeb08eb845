//! `viewer`: the terrain demo in a window (orbit, panel, screenshots, recording), or headless into image files.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, ValueEnum};
use scenegraph::{PolygonMode, ShadeModel, SpriteShape};
use terrain::morphology::{MorphOp, StructuringElement};
use viewer::Renderer;
use viewer::app::{WindowError, WindowOptions, run_window};
use viewer::demo::{DemoParams, DemoScene, WaterDemo, WatershedMethod};
use viewer::overlay::{Overlay, still_input};
use viewer::panel::{PanelStatus, demo_panel};
use viewer::record::RecordTarget;
use viewer::renderer::Setting;

#[derive(Clone, Copy, ValueEnum)]
enum SettingArg {
    Auto,
    On,
    Off,
}

impl From<SettingArg> for Setting {
    fn from(m: SettingArg) -> Setting {
        match m {
            SettingArg::Auto => Setting::Auto,
            SettingArg::On => Setting::On,
            SettingArg::Off => Setting::Off,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum MethodArg {
    Midpoint,
    DiamondSquare,
}

#[derive(Clone, Copy, ValueEnum)]
enum WatershedArg {
    RainLowest,
    RainSteepest,
    Flooding,
}

#[derive(Clone, Copy, ValueEnum)]
enum Mode {
    Fill,
    Line,
    Point,
}

#[derive(Clone, Copy, ValueEnum)]
enum Shading {
    Flat,
    Gouraud,
    Phong,
}

#[derive(Clone, Copy, ValueEnum)]
enum DropShape {
    Sprite,
    Box,
    Sphere,
}

/// What becomes of drops that reach their pit.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum LakeModeArg {
    /// Lake volume on arrival.
    Levels,
    /// Particles that pile up.
    Particles,
}

#[derive(Clone, Copy, ValueEnum)]
enum Runoff {
    Plane,
    Thesis,
}

#[derive(Parser)]
#[command(name = "viewer", about = "The terrain demo, in a window or headless, rendered with wgpu")]
struct Cli {
    /// A model to show instead of the demo (.gltf, .glb or .obj), framed by its bounds, its first animation
    /// playing, in a window (orbit with the mouse) or headless.
    model: Option<PathBuf>,
    /// Render without a window (also what happens when no display is available).
    #[arg(long)]
    headless: bool,
    /// Frames to run (behaviors advance 16 ms a frame headless); the last is written to --out. Headless default
    /// 1; a window runs until closed unless this is given.
    #[arg(long, allow_hyphen_values = true)]
    frames: Option<i64>,
    /// Where the last frame goes.
    #[arg(long, default_value = "frame.png")]
    out: PathBuf,
    /// Frame (window) size, WxH.
    #[arg(long, default_value = "1280x720")]
    size: String,
    /// Record every frame as numbered PNGs into this directory (in a window: from the start; R toggles).
    #[arg(long, conflicts_with = "gif")]
    record: Option<PathBuf>,
    /// Record every frame into this animated GIF.
    #[arg(long)]
    gif: Option<PathBuf>,
    /// Draw the control panel over headless frames too.
    #[arg(long)]
    panel: bool,
    /// Write the demo scene (terrain, water, lights, camera) as glTF 2.0 (.glb or .gltf) after --frames frames
    /// of simulation, and list what glTF cannot hold; nothing is rendered.
    #[arg(long)]
    export: Option<PathBuf>,
    /// Show this height-map file (a DEM, PNG16, .npy, .asc: anything `terrain` reads) instead of a fractal.
    #[arg(long)]
    terrain: Option<PathBuf>,
    /// Terrain subdivisions (2^n + 1 samples square).
    #[arg(long, default_value_t = 9)]
    iterations: u32,
    /// Terrain roughness, 0..1.
    #[arg(long, default_value_t = 0.55)]
    roughness: f32,
    /// Terrain seed.
    #[arg(long, default_value_t = 2008)]
    seed: u64,
    /// Morphology operation on the terrain: erosion, dilation, opening, closing, white-tophat, black-tophat,
    /// gradient.
    #[arg(long)]
    morphology: Option<MorphOp>,
    /// Structuring element: disc:R, square:N or ball:R.
    #[arg(long, default_value = "disc:1.5")]
    element: String,
    /// Colour by rain-watershed basin.
    #[arg(long)]
    basins: bool,
    /// Polygon mode.
    #[arg(long, value_enum, default_value = "fill")]
    mode: Mode,
    /// Shading model.
    #[arg(long, value_enum, default_value = "phong")]
    shading: Shading,
    /// Terrain transparency, 0..1.
    #[arg(long, default_value_t = 0.0)]
    transparency: f32,
    /// Turn the terrain (one turn a minute).
    #[arg(long)]
    spin: bool,
    /// Draw the terrain by level of detail: chunks chosen every frame within a pixel of height error.
    #[arg(long)]
    lod: bool,
    /// Fractal method.
    #[arg(long, value_enum, default_value = "midpoint")]
    method: MethodArg,
    /// How `--basins` finds the basins.
    #[arg(long, value_enum, default_value = "rain-lowest")]
    watershed: WatershedArg,
    /// Tint the depressions (the filled map's lakes at the brim) blue.
    #[arg(long)]
    lakes_tinted: bool,
    /// The height colour ramp: stops `POSITION:RRGGBB`, comma-separated, positions in 0..1 (0 the lowest height),
    /// e.g. `0:1f5c29,0.6:8c7350,1:f7f7fa`.
    #[arg(long)]
    ramp: Option<String>,
    /// Morph towards the terrain of this seed (same size, roughness and filter) through the core's Morph.
    #[arg(long)]
    morph_seed: Option<u64>,
    /// The morph's weight of the second terrain, 0..1.
    #[arg(long, default_value_t = 0.5)]
    morph_weight: f32,
    /// Animate the morph (with --morph-seed): the core's MorphInterpolator on an Alpha, 0 → 1 → 0 every SECONDS
    /// (0.2 to 3600).
    #[arg(long, value_name = "SECONDS")]
    morph_animate: Option<f32>,
    /// Anti-aliasing: auto (4× MSAA on a GPU, none on a software rasteriser, where it costs 3× the frame time),
    /// on (4× wherever supported) or off.
    #[arg(long, value_enum, default_value = "auto")]
    msaa: SettingArg,
    /// The sun's shadows: on (the default; they cost a software rasteriser about a fifth of the frame time), off, or
    /// auto (on a GPU only).
    #[arg(long, value_enum, default_value = "on")]
    shadows: SettingArg,
    /// Rain rate, mm/h.
    #[arg(long, default_value_t = WaterDemo::default().rate_mm_h)]
    rain: f32,
    /// No rain.
    #[arg(long)]
    no_rain: bool,
    /// The water store's capacity, drops.
    #[arg(long, default_value_t = WaterDemo::default().capacity)]
    drops: usize,
    /// Drop shape.
    #[arg(long, value_enum, default_value = "sprite")]
    drop_shape: DropShape,
    /// Drawn drop size, m.
    #[arg(long, default_value_t = WaterDemo::default().size)]
    drop_size: f32,
    /// Colour the drops by phase: in the air blue-white, on the ground deep blue, resting orange.
    #[arg(long)]
    color_by_phase: bool,
    /// Friction coefficient of runoff.
    #[arg(long, default_value_t = WaterDemo::default().mu)]
    mu: f32,
    /// Runoff model.
    #[arg(long, value_enum, default_value = "plane")]
    runoff: Runoff,
    /// Wind "SPEED,DEG" (m/s, towards degrees from +x).
    #[arg(long)]
    wind: Option<String>,
    /// Gusts' RMS speed, m/s.
    #[arg(long, default_value_t = 0.0)]
    gusts: f32,
    /// The water's seed.
    #[arg(long, default_value_t = 1)]
    water_seed: u64,
    /// Simulated seconds of rain before the first frame.
    #[arg(long, default_value_t = WaterDemo::default().warmup_s)]
    warmup: f32,
    /// The thesis's system: recycled boxes, per-axis runoff, no lakes.
    #[arg(long)]
    thesis_mode: bool,
    /// No lakes: settled drops are only tallied per pit (and recycled in thesis mode).
    #[arg(long)]
    no_lakes: bool,
    /// Water time-lapse: each drop carries this many times its share of the rain, so lakes fill faster (1..=1000).
    #[arg(long, default_value_t = WaterDemo::default().time_lapse)]
    time_lapse: f32,
    /// Merging and splitting: drops that touch merge, big falling drops break, hard impacts splash.
    #[arg(long)]
    merge: bool,
    /// The critical Weber number of a splash (with --merge).
    #[arg(long, default_value_t = WaterDemo::default().weber_critical)]
    weber_critical: f32,
    /// Drops on the ground interact (Position Based Fluids) with this many constraint passes a step (1..=100; 3
    /// when given without a number).
    #[arg(long, num_args = 0..=1, default_missing_value = "3")]
    interact: Option<u32>,
    /// What becomes of drops that reach their pit: lake volume (levels) or particles piling up (particles, with
    /// --interact).
    #[arg(long, value_enum, default_value_t = LakeModeArg::Levels)]
    lake_mode: LakeModeArg,
    /// With --lake-mode particles: pooled particles at rest join the lake model.
    #[arg(long)]
    convert_at_rest: bool,
    /// Evaporation from the lakes, mm/h.
    #[arg(long, default_value_t = 0.0)]
    evaporation: f32,
    /// Infiltration under flowing drops, mm/h.
    #[arg(long, default_value_t = 0.0)]
    infiltration: f32,
}

fn water(cli: &Cli) -> Result<WaterDemo, String> {
    let base = if cli.thesis_mode { WaterDemo::thesis() } else { WaterDemo::default() };
    let (wind_speed, wind_deg) = match &cli.wind {
        Some(s) => {
            let bad = || format!("--wind {s:?}: use SPEED,DEG");
            let (a, b) = s.split_once(',').ok_or_else(bad)?;
            (a.trim().parse::<f32>().map_err(|_| bad())?, b.trim().parse::<f32>().map_err(|_| bad())?)
        }
        None => (0.0, 0.0),
    };
    let w = WaterDemo {
        rain: !cli.no_rain,
        rate_mm_h: cli.rain,
        capacity: cli.drops,
        shape: match (cli.thesis_mode, cli.drop_shape) {
            (true, DropShape::Sprite) => SpriteShape::Box,
            (_, DropShape::Sprite) => SpriteShape::Billboard,
            (_, DropShape::Box) => SpriteShape::Box,
            (_, DropShape::Sphere) => SpriteShape::Sphere,
        },
        size: cli.drop_size,
        color_by_phase: cli.color_by_phase,
        mu: cli.mu,
        runoff: match (cli.thesis_mode, cli.runoff) {
            (true, _) | (_, Runoff::Thesis) => water::RunoffModel::ThesisPerAxis,
            _ => water::RunoffModel::Plane,
        },
        wind_speed,
        wind_deg,
        gustiness: cli.gusts,
        seed: cli.water_seed,
        warmup_s: cli.warmup,
        lakes: base.lakes && !cli.no_lakes,
        time_lapse: cli.time_lapse,
        merge: cli.merge,
        weber_critical: cli.weber_critical,
        interact: cli.interact,
        pool_particles: cli.lake_mode == LakeModeArg::Particles,
        convert_at_rest: cli.convert_at_rest,
        evaporation_mm_h: cli.evaporation,
        infiltration_mm_h: cli.infiltration,
        ..base
    };
    if !(w.time_lapse.is_finite() && (1.0..=1000.0).contains(&w.time_lapse)) {
        return Err(format!("--time-lapse {} must be in 1..=1000", w.time_lapse));
    }
    if w.pool_particles && w.interact.is_none() {
        return Err("--lake-mode particles needs --interact (the particles pile up by Position Based Fluids)".into());
    }
    if w.convert_at_rest && !w.pool_particles {
        return Err("--convert-at-rest needs --lake-mode particles".into());
    }
    if w.interact.is_some_and(|n| !(1..=100).contains(&n)) {
        return Err(format!("--interact {} must be in 1..=100 passes", w.interact.unwrap_or(0)));
    }
    if !(w.warmup_s.is_finite() && (0.0..=600.0).contains(&w.warmup_s)) {
        return Err(format!("--warmup {} must be in 0..=600 s", w.warmup_s));
    }
    w.physics().validate().map_err(|e| e.to_string())?;
    water::Merge { weber_critical: w.weber_critical, ..water::Merge::default() }
        .validate()
        .map_err(|e| e.to_string())?;
    Ok(w)
}

/// `--element`, parsed and validated by the terrain crate (the same syntax and checks as `terrain filter --se`).
fn element(s: &str) -> Result<StructuringElement, String> {
    s.parse::<StructuringElement>().map_err(|e| format!("--element: {e}"))
}

/// Parses `--ramp`: `POSITION:RRGGBB` stops, comma-separated.
fn ramp(text: &str) -> Result<terrain::grid::ColorRamp, String> {
    let stop = |s: &str| -> Option<(f32, glam::Vec3)> {
        let (t, hex) = s.trim().split_once(':')?;
        let t: f32 = t.trim().parse().ok().filter(|t: &f32| (0.0..=1.0).contains(t))?;
        let hex = hex.trim().trim_start_matches('#');
        if hex.len() != 6 || !hex.is_ascii() {
            return None;
        }
        let byte = |k: usize| u8::from_str_radix(&hex[k..k + 2], 16).ok().map(|b| b as f32 / 255.0);
        Some((t, glam::Vec3::new(byte(0)?, byte(2)?, byte(4)?)))
    };
    let stops = text
        .split(',')
        .map(|s| stop(s).ok_or_else(|| format!("--ramp: '{s}' is not POSITION:RRGGBB with a position in 0..1")))
        .collect::<Result<Vec<_>, _>>()?;
    terrain::grid::ColorRamp::new(stops).map_err(|e| format!("--ramp: {e}"))
}

fn params(cli: &Cli) -> Result<DemoParams, String> {
    if let Some(p) = cli.morph_animate
        && !(p.is_finite() && (0.2..=3600.0).contains(&p))
    {
        return Err(format!("--morph-animate {p} is outside 0.2..3600 seconds"));
    }
    if cli.morph_animate.is_some() && cli.morph_seed.is_none() {
        return Err("--morph-animate needs --morph-seed (the terrain to morph to)".into());
    }
    if !(0.0..=1.0).contains(&cli.morph_weight) {
        return Err(format!("--morph-weight {} is outside 0..1", cli.morph_weight));
    }
    if !(0.0..=1.0).contains(&cli.transparency) {
        return Err(format!("--transparency {} is outside 0..1", cli.transparency));
    }
    Ok(DemoParams {
        terrain_file: cli.terrain.clone(),
        iterations: cli.iterations,
        roughness: cli.roughness,
        seed: cli.seed,
        morphology: cli.morphology,
        element: element(&cli.element)?,
        basins: cli.basins,
        polygon_mode: match cli.mode {
            Mode::Fill => PolygonMode::Fill,
            Mode::Line => PolygonMode::Line,
            Mode::Point => PolygonMode::Point,
        },
        shading: match cli.shading {
            Shading::Flat => ShadeModel::Flat,
            Shading::Gouraud => ShadeModel::Gouraud,
            Shading::Phong => ShadeModel::Phong,
        },
        transparency: cli.transparency,
        spin: cli.spin,
        lod: cli.lod,
        method: match cli.method {
            MethodArg::Midpoint => terrain::FractalMethod::Midpoint,
            MethodArg::DiamondSquare => terrain::FractalMethod::DiamondSquare,
        },
        watershed: match cli.watershed {
            WatershedArg::RainLowest => WatershedMethod::RainLowest,
            WatershedArg::RainSteepest => WatershedMethod::RainSteepest,
            WatershedArg::Flooding => WatershedMethod::Flooding,
        },
        lakes_tinted: cli.lakes_tinted,
        ramp: match &cli.ramp {
            Some(r) => ramp(r)?,
            None => terrain::grid::ColorRamp::default(),
        },
        morph_seed: cli.morph_seed,
        morph_weight: cli.morph_weight,
        morph_animate: cli.morph_animate.is_some(),
        morph_period_s: cli.morph_animate.unwrap_or(8.0),
        water: water(cli)?,
    })
}

fn headless(
    cli: &Cli,
    w: u32,
    h: u32,
    params: &DemoParams,
    record: Option<&RecordTarget>,
) -> Result<String, Box<dyn std::error::Error>> {
    let mut scene = DemoScene::build(params)?;
    scene.set_viewport(w, h);
    let mut renderer = Renderer::new_headless(w, h)?;
    let samples = renderer.use_msaa(cli.msaa.into());
    let shadows = renderer.use_shadows(cli.shadows.into());
    let mut recorder = record.map(|t| t.open(16)).transpose()?;
    let mut overlay = cli.panel.then(|| Overlay::new(renderer.device(), wgpu::TextureFormat::Rgba8Unorm));
    let frames = cli.frames.unwrap_or(1) as u32;
    let mut img = None;
    for f in 0..frames {
        scene.universe.tick(f as i64 * 16, &[])?;
        renderer.draw(&mut scene.universe, None)?;
        if let Some(o) = &mut overlay {
            let status = PanelStatus {
                triangles: renderer.stats.triangles,
                draw_calls: renderer.stats.draw_calls,
                water: scene.water_status(),
                ..Default::default()
            };
            let mut shown = scene.params.clone();
            let view = renderer.color_texture().create_view(&Default::default());
            o.paint(renderer.device(), renderer.queue(), &view, [w, h], 1.0, still_input(w, h), |ctx| {
                demo_panel(ctx, &mut shown, &status)
            })?;
        }
        let frame = renderer.read_frame()?;
        if let Some(r) = &mut recorder {
            r.push(&frame)?;
        }
        img = Some(frame);
    }
    let img = img.expect("at least one frame");
    img.save(&cli.out).map_err(|e| format!("cannot write {}: {e}", cli.out.display()))?;
    let recorded =
        recorder.map_or(String::new(), |r| format!("; {} frames recorded to {}", r.frames(), r.target().display()));
    Ok(format!(
        "wrote {} ({w}×{h}, {} triangles, {} draw calls, {:.1} MB of meshes on the GPU, {:.1} MB of textures, {}, {}) \
         on {}{recorded}",
        cli.out.display(),
        renderer.stats.triangles,
        renderer.stats.draw_calls,
        renderer.cached_mesh_bytes() as f64 / 1e6,
        renderer.cached_texture_bytes() as f64 / 1e6,
        msaa_text(samples),
        if shadows { "shadows" } else { "no shadows" },
        renderer.adapter_info
    ))
}

/// A model in its own scene, `--frames` frames of 16 ms (its animation playing), the last written to `--out`.
fn show_model(cli: &Cli, path: &std::path::Path, w: u32, h: u32) -> Result<String, Box<dyn std::error::Error>> {
    let mut scene = viewer::model::ModelScene::open(path)?;
    for warning in &scene.warnings {
        eprintln!("viewer: {}: {warning}", path.display());
    }
    let mut renderer = Renderer::new_headless(w, h)?;
    renderer.use_msaa(cli.msaa.into());
    renderer.use_shadows(cli.shadows.into());
    let mut img = None;
    for f in 0..cli.frames.unwrap_or(1) {
        scene.universe.tick(f * 16, &[])?;
        renderer.draw(&mut scene.universe, None)?;
        img = Some(renderer.read_frame()?);
    }
    let img = img.expect("at least one frame");
    img.save(&cli.out).map_err(|e| format!("cannot write {}: {e}", cli.out.display()))?;
    Ok(format!(
        "wrote {} ({w}×{h}, {} triangles, {} draw calls) of {} on {}",
        cli.out.display(),
        renderer.stats.triangles,
        renderer.stats.draw_calls,
        path.display(),
        renderer.adapter_info
    ))
}

/// `--export`: the demo scene after `frames` frames of 16 ms, written as glTF.
fn export(cli: &Cli, params: &DemoParams, path: &std::path::Path) -> Result<String, Box<dyn std::error::Error>> {
    let mut scene = DemoScene::build(params)?;
    for f in 0..cli.frames.unwrap_or(1) {
        scene.universe.tick(f * 16, &[])?;
    }
    let report =
        scenegraph::gltf::export_file(&scene.universe, scene.root, path, &scenegraph::gltf::ExportOptions::default())?;
    let mut lines = vec![format!(
        "exported {} ({} node(s) not in the file, {} approximation(s))",
        path.display(),
        report.skipped.len(),
        report.approximations.len()
    )];
    lines.extend(report.skipped.iter().map(|s| format!("  not in the file: {}: {}", s.kind, s.reason)));
    lines.extend(report.approximations.iter().map(|a| format!("  approximated: {a}")));
    Ok(lines.join("\n"))
}

fn run(cli: Cli) -> Result<String, Box<dyn std::error::Error>> {
    let (w, h) = cli
        .size
        .split_once('x')
        .and_then(|(a, b)| Some((a.parse().ok()?, b.parse().ok()?)))
        .ok_or("--size must be WxH, e.g. 1280x720")?;
    if let Some(f) = cli.frames
        && !(1..=1_000_000).contains(&f)
    {
        return Err(format!("--frames {f} must be ≥ 1 (and at most 1000000)").into());
    }
    if let Some(dir) = cli.out.parent().filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        return Err(format!("--out {}: the directory {} does not exist", cli.out.display(), dir.display()).into());
    }
    let params = params(&cli)?;
    if let Some(path) = &cli.export {
        return export(&cli, &params, path);
    }
    let record = match (&cli.record, &cli.gif) {
        (Some(d), _) => Some(RecordTarget::Directory(d.clone())),
        (None, Some(g)) => Some(RecordTarget::Gif(g.clone())),
        _ => None,
    };
    if !cli.headless {
        let options = WindowOptions {
            width: w,
            height: h,
            frames: cli.frames.map(|f| f as u32),
            out: Some(cli.out.clone()),
            record: record.clone(),
            record_dir: cli.record.clone().unwrap_or_else(|| PathBuf::from("recording")),
            params: params.clone(),
            model: cli.model.clone(),
            msaa: cli.msaa.into(),
            shadows: cli.shadows.into(),
        };
        match run_window(options) {
            Ok(summary) => return Ok(summary),
            Err(WindowError::NoDisplay(why)) => eprintln!("viewer: no display available ({why}); rendering headless"),
            Err(WindowError::Failed(e)) => return Err(e),
        }
    }
    match &cli.model {
        Some(model) => show_model(&cli, model, w, h),
        None => headless(&cli, w, h, &params, record.as_ref()),
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(m) => {
            println!("{m}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("viewer: error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// How a frame was anti-aliased, for the summary line.
fn msaa_text(samples: u32) -> String {
    if samples > 1 { format!("MSAA {samples}×") } else { "no MSAA".to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_element_flag_uses_the_terrain_crates_parser_and_its_validation() {
        assert_eq!(element("disc:1.5").unwrap(), StructuringElement::Disc(1.5));
        assert_eq!(element("square:3").unwrap(), StructuringElement::Square(3));
        // Values the old hand-written parser took without validation.
        for bad in ["disc:-1", "disc:NaN", "ball:inf", "square:0", "ring:2", "disc"] {
            assert!(element(bad).is_err(), "{bad}");
        }
    }
}
