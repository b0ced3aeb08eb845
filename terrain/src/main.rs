//! `terrain`: generate, filter, inspect and mesh height maps from the command line.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand, ValueEnum};
use terrain::grid::ColorRamp;
use terrain::morphology::{MorphOp, StructuringElement, apply};
use terrain::{FractalMethod, FractalParams, HeightMap, TerrainError, generate, io};

#[derive(Parser)]
#[command(name = "terrain", version, about = "Fractal terrains, height-map files and grey-scale morphology")]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// The band (from 1) to read from a multi-band GeoTIFF (one is refused without it).
    #[arg(long, global = true)]
    band: Option<u16>,
}

#[derive(Clone, Copy, ValueEnum)]
enum Method {
    Midpoint,
    DiamondSquare,
}

#[derive(Subcommand)]
enum Command {
    /// Generate a fractal terrain (size 2^n + 1) and save it (.png 16-bit, .r32, .npy) or its parameters (.json).
    Generate {
        /// Side of the map: 2^n + 1 (5, 9, 17, ..., 16385).
        #[arg(long)]
        size: usize,
        /// Seed of the ChaCha8 stream.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Perturbation factor per iteration, in (0, 1].
        #[arg(long, default_value_t = 0.5)]
        roughness: f32,
        /// Perturbation of the first iteration.
        #[arg(long, default_value_t = 1.0)]
        amplitude: f32,
        /// Subdivision method.
        #[arg(long, value_enum, default_value_t = Method::Midpoint)]
        method: Method,
        /// Output file.
        #[arg(long)]
        out: PathBuf,
    },
    /// Apply a morphological operation: erosion, dilation, opening, closing, white-tophat, black-tophat, gradient.
    Filter {
        /// The operation.
        op: String,
        /// Structuring element: disc:R, square:N or ball:R.
        #[arg(long)]
        se: String,
        /// Input map.
        input: PathBuf,
        /// Output map.
        output: PathBuf,
    },
    /// Segment into basins: by rain (each cell drains to its lowest neighbour, or steepest with --steepest) or by
    /// flooding (Meyer, as scikit-image). Writes the labels as a map (.npy keeps them exact).
    Watershed {
        /// The map.
        input: PathBuf,
        /// Output labels.
        #[arg(long)]
        out: PathBuf,
        /// rain or flood.
        #[arg(long, default_value = "rain")]
        method: String,
        /// Rain: drain to the steepest drop per distance (D8) instead of the lowest neighbour.
        #[arg(long)]
        steepest: bool,
        /// Also write the watershed lines (1 on a line, 0 elsewhere).
        #[arg(long)]
        lines: Option<PathBuf>,
    },
    /// Fill depressions (priority flood, as richdem.FillDepressions) and list the lakes.
    Fill {
        /// The map.
        input: PathBuf,
        /// Output filled map.
        #[arg(long)]
        out: PathBuf,
    },
    /// D8 flow directions (steepest descent; flats drain towards their outlet; cells beside the border or nodata
    /// with no lower neighbour drain off the map) as codes: esri (1 E, 2 SE, 4 S, ..., 128 NE) or richdem (1 W,
    /// 2 NW, 3 N, ..., 8 SW); 0 is no flow (a pit, or off the map). Nodata stays nodata. Run it on a filled map
    /// (`terrain fill`) so that every cell drains off the map.
    D8 {
        /// The map.
        input: PathBuf,
        /// Output directions (.npy keeps them exact).
        #[arg(long)]
        out: PathBuf,
        /// esri or richdem.
        #[arg(long, default_value = "esri")]
        encoding: String,
    },
    /// D8 flow accumulation: how many data cells drain through each cell, itself included. Nodata stays nodata.
    /// Run it on a filled map (`terrain fill`).
    Accumulation {
        /// The map.
        input: PathBuf,
        /// Output accumulation (.npy as float64, exact for every count, as richdem's; other formats as float32,
        /// exact up to 2^24).
        #[arg(long)]
        out: PathBuf,
    },
    /// Print a map's size, cell size, height range and nodata count.
    Info {
        /// The map.
        input: PathBuf,
    },
    /// Write the terrain mesh (the grid's triangle split, normals, height colours) as Wavefront .obj or binary glTF .glb.
    Mesh {
        /// The map.
        input: PathBuf,
        /// Output .obj or .glb file.
        #[arg(long)]
        out: PathBuf,
    },
}

/// The steps of a command, counted ("filtering (2/3)") with a spinner while each runs: `next` starts the next.
fn stages(count: u64, first: &str) -> indicatif::ProgressBar {
    let style = indicatif::ProgressStyle::with_template("{spinner} {msg} ({pos}/{len})")
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner());
    // Cleared when finished or dropped (an error then prints on a clean line).
    let pb = indicatif::ProgressBar::new(count)
        .with_style(style)
        .with_message(first.to_string())
        .with_finish(indicatif::ProgressFinish::AndClear);
    pb.set_position(1);
    pb.enable_steady_tick(Duration::from_millis(100));
    pb
}

/// Starts the next of a command's steps.
fn next(pb: &indicatif::ProgressBar, step: &str) {
    pb.inc(1);
    pb.set_message(step.to_string());
}

/// A bar of real progress: `len` units of the step `msg`.
fn bar(msg: &str, len: u64) -> indicatif::ProgressBar {
    let style = indicatif::ProgressStyle::with_template("{msg} [{bar:30}] {percent:>3}%, {eta} left")
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    indicatif::ProgressBar::new(len)
        .with_style(style)
        .with_message(msg.to_string())
        .with_finish(indicatif::ProgressFinish::AndClear)
}

fn run(cli: Cli) -> Result<String, TerrainError> {
    let limits = io::ReadLimits { band: cli.band, ..io::ReadLimits::default() };
    let load = |path: &PathBuf| io::load_with(path, &limits);
    match cli.command {
        Command::Generate { size, seed, roughness, amplitude, method, out } => {
            let n = size.checked_sub(1).filter(|n| n.is_power_of_two()).ok_or_else(|| {
                TerrainError::InvalidParameter { name: "size", reason: format!("{size} is not 2^n + 1") }
            })?;
            let method = match method {
                Method::Midpoint => FractalMethod::Midpoint,
                Method::DiamondSquare => FractalMethod::DiamondSquare,
            };
            let params = FractalParams { method, roughness, amplitude, ..FractalParams::new(n.trailing_zeros(), seed) };
            if out.extension().is_some_and(|e| e == "json") {
                generate(&params)?;
                io::save_params(&params, &out)?;
            } else {
                // Real progress: the generator reports each row of each level.
                let pb = bar("generating", 1);
                let map = terrain::generate_with_progress(&params, &mut |done, total| {
                    pb.set_length(total);
                    pb.set_position(done);
                })?;
                pb.finish_and_clear();
                io::save(&map, &out).map_err(|e| match e {
                    TerrainError::UnknownFormat { path, .. } => {
                        TerrainError::UnknownFormat { path, known: ".png, .r32, .npy, .tif, .asc or .json" }
                    }
                    e => e,
                })?;
            }
            Ok(format!("wrote {} ({size}×{size})", out.display()))
        }
        Command::Filter { op, se, input, output } => {
            let op: MorphOp = op.parse()?;
            let se: StructuringElement = se.parse()?;
            let pb = stages(3, "reading");
            let map = load(&input)?;
            next(&pb, "filtering");
            let out = apply(&map, op, &se)?;
            next(&pb, "writing");
            io::save(&out, &output)?;
            pb.finish_and_clear();
            Ok(format!("wrote {}", output.display()))
        }
        Command::Watershed { input, out, method, steepest, lines } => {
            use terrain::watershed::{Connectivity, Drain, flood_watershed, rain_watershed, watershed_lines};
            let pb = stages(3, "reading");
            let m = load(&input)?;
            next(&pb, "segmenting");
            let labels = match method.as_str() {
                "rain" => rain_watershed(&m, if steepest { Drain::Steepest } else { Drain::Lowest }).0,
                "flood" => flood_watershed(&m, None, Connectivity::Eight)?,
                other => {
                    return Err(TerrainError::InvalidParameter {
                        name: "method",
                        reason: format!("{other:?} (use rain or flood)"),
                    });
                }
            };
            next(&pb, "writing");
            let basins = labels.iter().max().copied().unwrap_or(0);
            io::save(&m.with_data(labels.iter().map(|l| *l as f32).collect())?, &out)?;
            if let Some(path) = lines {
                let l = watershed_lines(&labels, m.width());
                io::save(&m.with_data(l.iter().map(|b| *b as u8 as f32).collect())?, &path)?;
            }
            pb.finish_and_clear();
            Ok(format!("{basins} basins; wrote {}", out.display()))
        }
        Command::Fill { input, out } => {
            let pb = stages(4, "reading");
            let m = load(&input)?;
            // One fill serves the output and the list of lakes.
            next(&pb, "filling");
            let filled = terrain::depressions::fill_depressions(&m);
            next(&pb, "listing depressions");
            let lakes = terrain::depressions::depressions_in(&m, &filled)?;
            next(&pb, "writing");
            io::save(&filled, &out)?;
            pb.finish_and_clear();
            let volume: f64 = lakes.iter().map(|d| d.volume).sum();
            Ok(format!("{} depressions, {volume:.3} of water when full; wrote {}", lakes.len(), out.display()))
        }
        Command::D8 { input, out, encoding } => {
            let encoding: terrain::d8_codes::D8Encoding = encoding.parse()?;
            let pb = stages(3, "reading");
            let m = load(&input)?;
            next(&pb, "directing");
            let to = terrain::depressions::d8_directions(&m);
            let codes = terrain::d8_codes::d8_codes(&to, m.width(), encoding)?;
            next(&pb, "writing");
            let outlets = (0..to.len()).filter(|&i| to[i] == i && !m.nodata().is_some_and(|k| k[i])).count();
            io::save(&m.with_data(codes.iter().map(|c| *c as f32).collect())?, &out)?;
            pb.finish_and_clear();
            Ok(format!("{outlets} cells without a downstream neighbour; wrote {}", out.display()))
        }
        Command::Accumulation { input, out } => {
            let pb = stages(3, "reading");
            let m = load(&input)?;
            next(&pb, "accumulating");
            let acc = terrain::depressions::flow_accumulation(&m);
            next(&pb, "writing");
            let most = acc.iter().copied().max().unwrap_or(0);
            if out.extension().is_some_and(|e| e.eq_ignore_ascii_case("npy")) {
                io::save_npy_f64(&m, &acc.iter().map(|a| *a as f64).collect::<Vec<_>>(), &out)?;
            } else {
                io::save(&m.with_data(acc.iter().map(|a| *a as f32).collect())?, &out)?;
            }
            pb.finish_and_clear();
            Ok(format!("at most {most} cells through one cell; wrote {}", out.display()))
        }
        Command::Info { input } => {
            let m = load(&input)?;
            Ok(describe(&input, &m))
        }
        Command::Mesh { input, out } => {
            let m = load(&input)?;
            match out.extension().and_then(|e| e.to_str()) {
                Some("obj") => write_obj(&m, &out)?,
                Some("glb") => {
                    terrain::mesh::write_glb(&terrain::mesh::terrain_geometry(&m, &ColorRamp::default())?, &out)?
                }
                _ => return Err(TerrainError::UnknownFormat { path: out, known: ".obj or .glb" }),
            }
            Ok(format!("wrote {}", out.display()))
        }
    }
}

fn describe(path: &std::path::Path, m: &HeightMap) -> String {
    // Statistics over the data cells only: a nodata cell is outside the map.
    let (lo, hi) = m.min_max();
    let mask = m.nodata();
    let (sum, count) = m
        .data()
        .iter()
        .enumerate()
        .filter(|(i, _)| !mask.is_some_and(|k| k[*i]))
        .fold((0.0f64, 0usize), |(s, n), (_, v)| (s + *v as f64, n + 1));
    let nodata = m.data().len() - count;
    let share = 100.0 * nodata as f64 / m.data().len() as f64;
    let heights = if count == 0 {
        "no data cells".to_string()
    } else {
        format!("heights {lo} .. {hi} (mean {:.4} over {count} data cells)", sum / count as f64)
    };
    // A geographic raster's cell size is in metres at its centre latitude; say so.
    let geographic = m
        .georeference()
        .filter(|g| g.is_geographic())
        .and_then(|g| g.centre_latitude(m.height()))
        .map(|lat| format!(" m (geographic: degrees converted at latitude {lat:.4})"))
        .unwrap_or_default();
    format!(
        "{}: {}×{} cells, cell size {}{geographic}, {heights}, {nodata} nodata cells ({share:.2} %)",
        path.display(),
        m.width(),
        m.height(),
        m.cell_size()
    )
}

fn write_obj(m: &HeightMap, path: &std::path::Path) -> Result<(), TerrainError> {
    use std::io::Write;
    let g = terrain::mesh::terrain_geometry(m, &ColorRamp::default())?;
    let file = std::fs::File::create(path).map_err(|source| TerrainError::Io { path: path.to_path_buf(), source })?;
    let mut w = std::io::BufWriter::new(file);
    let err = |source| TerrainError::Io { path: path.to_path_buf(), source };
    let d = g.data();
    for i in 0..g.vertex_count() {
        let (p, c) = (d.coordinate(i), d.color(i).unwrap_or_default());
        writeln!(w, "v {} {} {} {} {} {}", p.x, p.y, p.z, c.x, c.y, c.z).map_err(err)?;
    }
    for i in 0..g.vertex_count() {
        let n = d.normal(i).unwrap_or_default();
        writeln!(w, "vn {} {} {}", n.x, n.y, n.z).map_err(err)?;
    }
    for [a, b, c] in g.triangles() {
        writeln!(w, "f {0}//{0} {1}//{1} {2}//{2}", a + 1, b + 1, c + 1).map_err(err)?;
    }
    w.flush().map_err(err)
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(msg) => {
            println!("{msg}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("terrain: error: {e}");
            ExitCode::FAILURE
        }
    }
}
