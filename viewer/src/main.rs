//! `viewer`: the terrain demo in a window (orbit, panel, screenshots, recording), or headless into image files.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, ValueEnum};
use scenegraph::{PolygonMode, ShadeModel};
use terrain::morphology::{MorphOp, StructuringElement};
use viewer::Renderer;
use viewer::app::{WindowError, WindowOptions, run_window};
use viewer::demo::{DemoParams, DemoScene};
use viewer::overlay::{Overlay, still_input};
use viewer::panel::{PanelStatus, demo_panel};
use viewer::record::RecordTarget;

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

#[derive(Parser)]
#[command(name = "viewer", about = "The terrain demo, in a window or headless, rendered with wgpu")]
struct Cli {
    /// Render without a window (also what happens when no display is available).
    #[arg(long)]
    headless: bool,
    /// Frames to run (behaviors advance 16 ms a frame headless); the last is written to --out. Headless default
    /// 1; a window runs until closed unless this is given.
    #[arg(long)]
    frames: Option<u32>,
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
}

fn element(s: &str) -> Result<StructuringElement, String> {
    let bad = || format!("--element {s:?}: use disc:R, square:N or ball:R");
    let (kind, size) = s.split_once(':').ok_or_else(bad)?;
    Ok(match kind {
        "disc" => StructuringElement::Disc(size.parse().map_err(|_| bad())?),
        "square" => StructuringElement::Square(size.parse().map_err(|_| bad())?),
        "ball" => StructuringElement::Ball(size.parse().map_err(|_| bad())?),
        _ => return Err(bad()),
    })
}

fn params(cli: &Cli) -> Result<DemoParams, String> {
    if !(0.0..=1.0).contains(&cli.transparency) {
        return Err(format!("--transparency {} is outside 0..1", cli.transparency));
    }
    Ok(DemoParams {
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
    let mut renderer = Renderer::new_headless(w, h)?;
    let mut recorder = record.map(|t| t.open(16)).transpose()?;
    let mut overlay = cli.panel.then(|| Overlay::new(renderer.device(), wgpu::TextureFormat::Rgba8Unorm));
    let frames = cli.frames.unwrap_or(1).max(1);
    let mut img = None;
    for f in 0..frames {
        scene.universe.tick(f as i64 * 16, &[])?;
        renderer.draw(&mut scene.universe, None)?;
        if let Some(o) = &mut overlay {
            let status = PanelStatus {
                triangles: renderer.stats.triangles,
                draw_calls: renderer.stats.draw_calls,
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
        "wrote {} ({w}×{h}, {} triangles, {} draw calls) on {}{recorded}",
        cli.out.display(),
        renderer.stats.triangles,
        renderer.stats.draw_calls,
        renderer.adapter_info
    ))
}

fn run(cli: Cli) -> Result<String, Box<dyn std::error::Error>> {
    let (w, h) = cli
        .size
        .split_once('x')
        .and_then(|(a, b)| Some((a.parse().ok()?, b.parse().ok()?)))
        .ok_or("--size must be WxH, e.g. 1280x720")?;
    let params = params(&cli)?;
    let record = match (&cli.record, &cli.gif) {
        (Some(d), _) => Some(RecordTarget::Directory(d.clone())),
        (None, Some(g)) => Some(RecordTarget::Gif(g.clone())),
        _ => None,
    };
    if !cli.headless {
        let options = WindowOptions {
            width: w,
            height: h,
            frames: cli.frames,
            out: Some(cli.out.clone()),
            record: record.clone(),
            record_dir: cli.record.clone().unwrap_or_else(|| PathBuf::from("recording")),
            params: params.clone(),
        };
        match run_window(options) {
            Ok(summary) => return Ok(summary),
            Err(WindowError::NoDisplay(why)) => eprintln!("viewer: no display available ({why}); rendering headless"),
            Err(WindowError::Failed(e)) => return Err(e),
        }
    }
    headless(&cli, w, h, &params, record.as_ref())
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
