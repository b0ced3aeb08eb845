//! `viewer`: renders the terrain demo (or, later, any scene) and writes the frame.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use viewer::Renderer;
use viewer::demo::{DemoParams, build};

#[derive(Parser)]
#[command(name = "viewer", about = "Renders the terrain demo with wgpu")]
struct Cli {
    /// Render without a window (the window is not built yet, so this is always the case for now).
    #[arg(long)]
    headless: bool,
    /// Frames to run (behaviors advance 16 ms a frame); the last is written.
    #[arg(long, default_value_t = 1)]
    frames: u32,
    /// Output image.
    #[arg(long, default_value = "frame.png")]
    out: PathBuf,
    /// Frame size, WxH.
    #[arg(long, default_value = "1280x720")]
    size: String,
    /// Terrain subdivisions (2^n + 1 cells square).
    #[arg(long, default_value_t = 9)]
    iterations: u32,
    /// Terrain seed.
    #[arg(long, default_value_t = 2008)]
    seed: u64,
}

fn run(cli: Cli) -> Result<String, Box<dyn std::error::Error>> {
    let (w, h) = cli
        .size
        .split_once('x')
        .and_then(|(a, b)| Some((a.parse().ok()?, b.parse().ok()?)))
        .ok_or("--size must be WxH, e.g. 1280x720")?;
    if !cli.headless {
        eprintln!("viewer: the window is not built yet; rendering headless");
    }
    let mut scene = build(&DemoParams { iterations: cli.iterations, seed: cli.seed, ..DemoParams::default() })?;
    let mut renderer = Renderer::new_headless(w, h)?;
    let mut img = None;
    for f in 0..cli.frames.max(1) {
        scene.universe.tick(f as i64 * 16, &[])?;
        img = Some(renderer.render(&mut scene.universe, None)?);
    }
    let img = img.expect("at least one frame");
    img.save(&cli.out).map_err(|e| format!("cannot write {}: {e}", cli.out.display()))?;
    Ok(format!(
        "wrote {} ({w}×{h}, {} triangles, {} draw calls) on {}",
        cli.out.display(),
        renderer.stats.triangles,
        renderer.stats.draw_calls,
        renderer.adapter_info
    ))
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
