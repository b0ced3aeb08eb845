//! `water`: rain and runoff on a height map, the analytic plane, Table 4.2 and falling drops, headless.
//!
//! The last line of every subcommand is `key=value` pairs separated by spaces, SI units. Bad input exits with
//! status 2 and one line on standard error.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use water::scenario::{closed_form_exit, plane_map, simulate_exit, table42, table42_ordering_holds};
use water::*;

#[derive(Parser)]
#[command(name = "water", version, about = "Rain and runoff particles on terrain (deterministic, headless)")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum Model {
    Plane,
    Thesis,
}

/// What becomes of drops that reach their pit.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Pooling {
    /// They become lake volume on arrival.
    Levels,
    /// They stay particles and pile up (needs --interact).
    Particles,
}

impl From<Model> for RunoffModel {
    fn from(m: Model) -> Self {
        match m {
            Model::Plane => RunoffModel::Plane,
            Model::Thesis => RunoffModel::ThesisPerAxis,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum Law {
    Atlas,
    Quadratic,
}

#[derive(Subcommand)]
enum Command {
    /// Rain on a height map (any format `terrain` reads). Last line: emitted= in_air= on_ground= resting= settled=
    /// off_map= refused= merged= split= evaporated= infiltrated= (drops) and the same in quanta (_q) and m³ (_m3), balanced= hash=.
    Rain {
        /// The height map.
        map: PathBuf,
        /// Simulated seconds.
        #[arg(long, default_value_t = 10.0)]
        seconds: f32,
        /// Step, s.
        #[arg(long, default_value_t = 1.0 / 60.0)]
        dt: f32,
        /// Rain rate, mm/h (default 50 mm/h when neither --rate nor --drops nor --drops-per-second is given).
        #[arg(long, conflicts_with_all = ["drops", "drops_per_second"])]
        rate: Option<f32>,
        /// A finite system: this many drops at random times over the run.
        #[arg(long, conflicts_with = "drops_per_second")]
        drops: Option<u64>,
        /// Drops per second.
        #[arg(long)]
        drops_per_second: Option<f32>,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// The store's capacity, drops.
        #[arg(long, default_value_t = 200_000)]
        capacity: usize,
        /// Steady wind "X,Z", m/s.
        #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
        wind: Option<[f32; 2]>,
        /// Gusts' RMS speed, m/s.
        #[arg(long, default_value_t = 0.0)]
        gusts: f32,
        /// Runoff model.
        #[arg(long, value_enum, default_value_t = Model::Plane)]
        runoff: Model,
        /// Friction coefficient.
        #[arg(long, default_value_t = 0.1)]
        mu: f32,
        /// Drop diameter, mm (Marshall–Palmer with --marshall-palmer).
        #[arg(long, default_value_t = 2.0)]
        diameter: f32,
        /// Draw diameters from the Marshall–Palmer distribution of the rain rate.
        #[arg(long)]
        marshall_palmer: bool,
        /// Volume of one quantum, m³.
        #[arg(long, default_value_t = 1e-3)]
        quantum: f64,
        /// Quanta per drop.
        #[arg(long, default_value_t = 1)]
        quanta: u16,
        /// Lakes (the default): settled drops raise their basin's lake, which fills, spills and merges.
        #[arg(long, conflicts_with = "no_lakes")]
        lakes: bool,
        /// No lakes (settled drops are credited to their pit and removed).
        #[arg(long)]
        no_lakes: bool,
        /// Write the final water level of every vertex (NaN where dry) as .npy.
        #[arg(long)]
        levels: Option<PathBuf>,
        /// Merging and splitting: drops that touch merge, big falling drops break, hard impacts splash.
        #[arg(long)]
        merge: bool,
        /// The critical Weber number of a splash (with --merge).
        #[arg(long, default_value_t = 100.0)]
        weber_critical: f32,
        /// Particle–particle interaction of the drops on the ground: Position Based Fluids with this many constraint
        /// passes per step (1 to 100; 3 when given without a value).
        #[arg(long, num_args = 0..=1, default_missing_value = "3", value_name = "ITERATIONS")]
        interact: Option<u32>,
        /// What becomes of drops that reach their pit: lake volume on arrival (levels), or particles that pile up
        /// into a body with a flat top (particles; needs --interact).
        #[arg(long, value_enum, default_value_t = Pooling::Levels)]
        lake_mode: Pooling,
        /// With --lake-mode particles: pooled particles at rest, or under a lake's level, join the lake model (the
        /// particle count stays bounded).
        #[arg(long)]
        convert_at_rest: bool,
        /// Evaporation from the lakes, m/s over their area.
        #[arg(long, default_value_t = 0.0)]
        evaporation: f32,
        /// Infiltration, m/s over each flowing drop's footprint.
        #[arg(long, default_value_t = 0.0)]
        infiltration: f32,
        /// Write the final state (drop arrays, pits, balance, hash) as JSON.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write per-step figures as CSV.
        #[arg(long)]
        stats: Option<PathBuf>,
    },
    /// Pours water on a height map — a volume at a point, or a uniform depth over the map — and lets it fill,
    /// spill and merge into lakes (Fill–Spill–Merge). One line per lake: lake pit_x= pit_z= level= volume_m3=
    /// area_m2= cells= full=; last line: lakes= volume_m3= off_map_m3= poured_m3= highest_level= balanced=.
    Lakes {
        /// The height map.
        map: PathBuf,
        /// Volume to pour at --at, m³.
        #[arg(long, requires = "at", conflicts_with = "depth", allow_hyphen_values = true)]
        volume: Option<f64>,
        /// Where to pour --volume: "X,Z" in world units.
        #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
        at: Option<[f32; 2]>,
        /// A uniform depth of water over every vertex with data, m.
        #[arg(long, allow_hyphen_values = true)]
        depth: Option<f64>,
        /// Volume of one quantum, m³.
        #[arg(long, default_value_t = 1e-6)]
        quantum: f64,
        /// Write the water level of every vertex (NaN where dry) as .npy.
        #[arg(long)]
        levels: Option<PathBuf>,
        /// Write the water depth of every vertex (0 where dry) as .npy.
        #[arg(long)]
        depths: Option<PathBuf>,
    },
    /// A drop on an inclined plane `h = x tan α_x + z tan α_z` (1 m cells), released at (x0, z0); prints the time
    /// it takes to reach x = 0. Last line: t_exit_s= closed_form_s= exit_speed_m_s=.
    Plane {
        /// α_x, degrees.
        #[arg(long, allow_hyphen_values = true)]
        alpha_x: f64,
        /// α_z, degrees.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        alpha_z: f64,
        /// Friction coefficient.
        #[arg(long)]
        mu: f64,
        /// Runoff model.
        #[arg(long, value_enum, default_value_t = Model::Plane)]
        model: Model,
        /// Start x, m.
        #[arg(long, default_value_t = 10.0)]
        x0: f32,
        /// Start z, m.
        #[arg(long, default_value_t = 100.0)]
        z0: f32,
        /// Release the drop this high above the plane instead of at rest on it.
        #[arg(long)]
        drop_height: Option<f32>,
        /// Step, s.
        #[arg(long, default_value_t = 1.0 / 60.0)]
        dt: f32,
    },
    /// The thesis's Table 4.2 in both models, with closed forms and the ordering verdict.
    Table42 {
        /// Step, s.
        #[arg(long, default_value_t = 1.0 / 60.0)]
        dt: f32,
    },
    /// A drop falling from rest, beside the still-air closed forms. Last line: t_s= v_m_s= closed_v_m_s= fallen_m=
    /// closed_fallen_m= terminal_m_s=.
    Fall {
        /// Diameter, mm.
        #[arg(long, default_value_t = 2.0)]
        diameter: f32,
        /// Drag law.
        #[arg(long, value_enum, default_value_t = Law::Atlas)]
        law: Law,
        /// Drag coefficient for the quadratic law.
        #[arg(long, default_value_t = 0.47)]
        cd: f32,
        /// Steady wind "X,Z", m/s.
        #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
        wind: Option<[f32; 2]>,
        /// Seconds.
        #[arg(long, default_value_t = 3.0)]
        seconds: f32,
        /// Step, s.
        #[arg(long, default_value_t = 1.0 / 60.0)]
        dt: f32,
    },
}

fn parse_pair(s: &str) -> Result<[f32; 2], String> {
    let parts: Vec<&str> = s.split(',').collect();
    match parts.as_slice() {
        [a, b] => {
            let a: f32 = a.trim().parse().map_err(|e| format!("{a}: {e}"))?;
            let b: f32 = b.trim().parse().map_err(|e| format!("{b}: {e}"))?;
            Ok([a, b])
        }
        _ => Err(format!("expected X,Z, got {s}")),
    }
}

fn opt(t: Option<f64>) -> String {
    t.map_or("none".to_string(), |t| format!("{t:.6}"))
}

fn run(cli: Cli) -> Result<String> {
    match cli.command {
        Command::Rain {
            map,
            seconds,
            dt,
            rate,
            drops,
            drops_per_second,
            seed,
            capacity,
            wind,
            gusts,
            runoff,
            mu,
            diameter,
            marshall_palmer,
            quantum,
            quanta,
            lakes: _,
            no_lakes,
            levels,
            merge,
            weber_critical,
            interact,
            lake_mode,
            convert_at_rest,
            evaporation,
            infiltration,
            out,
            stats,
        } => {
            if convert_at_rest && lake_mode != Pooling::Particles {
                return Err(WaterError::InvalidParameter {
                    name: "convert-at-rest",
                    reason: "only pooled particles convert: add --lake-mode particles".into(),
                });
            }
            if !(seconds.is_finite() && seconds > 0.0 && seconds <= 1e6) {
                return Err(WaterError::InvalidParameter { name: "seconds", reason: format!("{seconds}") });
            }
            let merge_params = Merge { weber_critical, ..Merge::default() };
            merge_params.validate()?;
            let map = terrain::io::load(&map)?;
            let params = WaterParams {
                capacity,
                seed,
                friction: mu,
                runoff: runoff.into(),
                quantum,
                wind: Wind { velocity: wind.unwrap_or([0.0, 0.0]), gustiness: gusts, ..Wind::default() },
                lakes: !no_lakes,
                merge: merge.then_some(merge_params),
                interaction: interact.map(|iterations| water::Interaction { iterations }),
                lake_mode: match lake_mode {
                    Pooling::Levels => LakeMode::Levels,
                    Pooling::Particles => LakeMode::Particles { convert_at_rest },
                },
                evaporation,
                infiltration,
                ..WaterParams::default()
            };
            let mut sim = Simulation::new(&map, params)?;
            let mm = rate.unwrap_or(50.0);
            let schedule = match (drops, drops_per_second) {
                (Some(n), _) => Schedule::Finite { drops: n, seconds },
                (None, Some(n)) => Schedule::Rate(Intensity::DropsPerSecond(n)),
                (None, None) => Schedule::Rate(Intensity::MmPerHour(mm)),
            };
            let diameter =
                if marshall_palmer { Diameter::MarshallPalmer { rate_mm_h: mm } } else { Diameter::Fixed(diameter) };
            sim.add_emitter(Emitter::Rain(RainEmitter { schedule, diameter, quanta, ..RainEmitter::default() }))?;
            let mut positions = sim.new_positions();
            let mut csv = match &stats {
                Some(p) => {
                    let f = std::fs::File::create(p).map_err(|e| file_error(p, e))?;
                    let mut w = std::io::BufWriter::new(f);
                    writeln!(w, "time_s,live,in_air,on_ground,settled,off_map,refused,step_ms")
                        .map_err(|e| file_error(p, e))?;
                    Some(w)
                }
                None => None,
            };
            let steps = water::scenario::steps_for(seconds as f64, dt)?;
            let mut step_seconds = 0.0;
            // Real progress: simulated time against the run's, with the live drops (drawn a few times a second;
            // indicatif hides it when standard error is not a terminal, so scripts see only the last line).
            let bar = indicatif::ProgressBar::new(steps)
                .with_style(
                    indicatif::ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} steps, {eta} left")
                        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                )
                .with_finish(indicatif::ProgressFinish::AndClear);
            for k in 0..steps {
                let r = sim.step(&mut positions, dt)?;
                step_seconds += r.seconds;
                bar.set_position(k + 1);
                if k % 16 == 0 {
                    bar.set_message(format!("raining: t = {:.2} s, {} drops", sim.time(), r.live));
                }
                if let (Some(w), Some(p)) = (csv.as_mut(), stats.as_ref()) {
                    let b = sim.balance();
                    writeln!(
                        w,
                        "{:.6},{},{},{},{},{},{},{:.4}",
                        sim.time(),
                        r.live,
                        b.in_air.drops,
                        b.on_ground.drops,
                        b.settled.drops,
                        b.off_map.drops,
                        b.refused.drops,
                        r.seconds * 1e3
                    )
                    .map_err(|e| file_error(p, e))?;
                }
            }
            bar.finish_and_clear();
            if let (Some(mut w), Some(p)) = (csv, stats.as_ref()) {
                w.flush().map_err(|e| file_error(p, e))?;
            }
            let hash = sim.state_hash(&positions);
            if let Some(p) = &out {
                write_state(&sim, &positions, hash, p)?;
            }
            let b = *sim.balance();
            let q = sim.params().quantum;
            let mut line = String::new();
            for (name, c) in [
                ("emitted", b.emitted),
                ("in_air", b.in_air),
                ("on_ground", b.on_ground),
                ("resting", b.resting),
                ("settled", b.settled),
                ("in_lakes", b.in_lakes),
                ("off_map", b.off_map),
                ("refused", b.refused),
                ("merged", b.merged),
                ("split", b.split),
                ("evaporated", b.evaporated),
                ("infiltrated", b.infiltrated),
            ] {
                line += &format!("{name}={} {name}_q={} {name}_m3={:.6e} ", c.drops, c.quanta, c.quanta as f64 * q);
            }
            let (mut lake_lines, mut highest) = (String::new(), f32::NAN);
            if let Some(l) = sim.lakes() {
                let lakes = l.lakes();
                highest = lakes.iter().map(|k| k.level).fold(f32::NAN, f32::max);
                let largest = lakes.iter().map(|k| k.area).fold(0.0, f64::max);
                let full = lakes.iter().filter(|k| k.full).count();
                lake_lines = format!(
                    "lakes={} full_lakes={full} highest_level={highest:.6} largest_area_m2={largest:.6e}\n",
                    lakes.len()
                );
                if let Some(p) = &levels {
                    write_grid(sim.map(), l.levels(sim.map().data()), p)?;
                }
            } else if levels.is_some() {
                return Err(WaterError::InvalidParameter { name: "levels", reason: "needs lakes on".into() });
            }
            let _ = highest;
            Ok(format!(
                "pits={} mean_step_ms={:.4}\n{lake_lines}{line}balanced={} hash={hash:016x}",
                sim.pits().len(),
                step_seconds * 1e3 / steps as f64,
                b.is_balanced()
            ))
        }
        Command::Lakes { map, volume, at, depth, quantum, levels, depths } => {
            let map = terrain::io::load(&map)?;
            WaterParams { quantum, ..WaterParams::default() }.validate()?;
            let started = std::time::Instant::now();
            let tree = std::sync::Arc::new(terrain::lakes::LakeTree::new(&map));
            let built = started.elapsed().as_secs_f64();
            let mut lakes = water::lakes::Lakes::new(tree, quantum);
            let poured = match (volume, at, depth) {
                (Some(v), Some([x, z]), None) => lakes.pour_at(x, z, map.cell_size(), v)?,
                (None, None, Some(d)) => lakes.pour_depth(d)?,
                _ => {
                    return Err(WaterError::InvalidParameter {
                        name: "lakes",
                        reason: "give --volume V --at X,Z, or --depth D".into(),
                    });
                }
            };
            lakes.refresh();
            let seconds = started.elapsed().as_secs_f64();
            let c = map.cell_size();
            let all = lakes.lakes();
            let mut out = String::new();
            for k in &all {
                let (px, pz) = lakes.tree().merge_tree().minima[k.pit].cells[0];
                out += &format!(
                    "lake pit_x={:.6} pit_z={:.6} level={:.6} volume_m3={:.6e} area_m2={:.6e} cells={} full={}\n",
                    px as f32 * c,
                    pz as f32 * c,
                    k.level,
                    k.volume,
                    k.area,
                    k.cells,
                    k.full
                );
            }
            let level_grid = lakes.levels(map.data());
            if let Some(p) = &depths {
                let d: Vec<f32> =
                    level_grid.iter().zip(map.data()).map(|(l, z)| if l.is_nan() { 0.0 } else { l - z }).collect();
                write_grid(&map, d, p)?;
            }
            if let Some(p) = &levels {
                write_grid(&map, level_grid, p)?;
            }
            let highest = all.iter().map(|k| k.level).fold(f32::NAN, f32::max);
            out += &format!(
                "lakes={} volume_m3={:.6e} off_map_m3={:.6e} poured_m3={:.6e} highest_level={highest:.6} \
                 tree_s={built:.4} seconds={seconds:.4} balanced={}",
                all.len(),
                lakes.stored() as f64 * quantum,
                lakes.off_map() as f64 * quantum,
                poured as f64 * quantum,
                lakes.stored() + lakes.off_map() == poured
            );
            Ok(out)
        }
        Command::Plane { alpha_x, alpha_z, mu, model, x0, z0, drop_height, dt } => {
            for (name, a) in [("alpha-x", alpha_x), ("alpha-z", alpha_z)] {
                if !(a.is_finite() && a > -89.0 && a < 89.0) {
                    return Err(WaterError::InvalidParameter {
                        name, reason: format!("{a}° is not in (−89°, 89°)")
                    });
                }
            }
            if !(x0.is_finite() && x0 > 0.0 && x0 < 4096.0 && z0.is_finite() && z0 > 0.0 && z0 < 4096.0) {
                return Err(WaterError::InvalidParameter {
                    name: "x0/z0",
                    reason: format!("({x0}, {z0}) must be inside (0, 4096)"),
                });
            }
            let map = plane_map(alpha_x, alpha_z, x0.ceil() as usize + 2, 2 * z0.ceil() as usize + 1)?;
            let params = WaterParams { friction: mu as f32, runoff: model.into(), ..WaterParams::default() };
            params.validate()?;
            let sim = simulate_exit(&map, &params, x0, z0, drop_height, dt, 600.0)?;
            let closed = match drop_height {
                None => closed_form_exit(model.into(), alpha_x, alpha_z, mu, 9.81, x0 as f64),
                Some(_) => None,
            };
            Ok(format!(
                "t_exit_s={} closed_form_s={} exit_speed_m_s={}",
                opt(sim.map(|s| s.0)),
                opt(closed),
                opt(sim.map(|s| s.1 as f64))
            ))
        }
        Command::Table42 { dt } => {
            let mut out = String::from("Table 4.2: time to leave the terrain (s), α_z = 45°, released at rest\n");
            out += "model   α_x   µ=0.1 (closed)      µ=0.25 (closed)     µ=0.5 (closed)\n";
            let rows = table42(dt, None)?;
            for model in [RunoffModel::Plane, RunoffModel::ThesisPerAxis] {
                for a in [30.0, 45.0] {
                    out += &format!("{:<7} {a:>3}°", if model == RunoffModel::Plane { "plane" } else { "thesis" });
                    for r in rows.iter().filter(|r| r.model == model && r.alpha_x == a) {
                        out += &format!("  {:>8} ({:>8})", opt(r.simulated), opt(r.closed_form));
                    }
                    out += "\n";
                }
            }
            out += "thesis (wall-clock ms, its unknown start): 30°: 1619 1812 2476; 45°: 1503 1595 1834\n";
            let at_rest = table42_ordering_holds(&rows);
            let dropped_rows = table42(dt, Some(10.0))?;
            let dropped = table42_ordering_holds(&dropped_rows);
            out += &format!(
                "released from 10 m: {}\n",
                dropped_rows.iter().map(|r| opt(r.simulated)).collect::<Vec<_>>().join(" ")
            );
            let max_err =
                rows.iter().filter_map(|r| Some((r.simulated? - r.closed_form?).abs())).fold(0.0f64, f64::max);
            out += &format!("ordering_holds={at_rest} ordering_holds_from_10m={dropped} max_abs_error_s={max_err:.6}");
            Ok(out)
        }
        Command::Fall { diameter, law, cd, wind, seconds, dt } => {
            let drag = match law {
                Law::Atlas => DragLaw::Atlas,
                Law::Quadratic => DragLaw::Quadratic { cd },
            };
            let g = 9.81;
            let vt = drag.terminal_velocity(diameter, g)?;
            if !(dt.is_finite() && dt > 0.0 && dt <= 1.0) {
                return Err(WaterError::InvalidParameter { name: "dt", reason: format!("{dt} is not in (0, 1]") });
            }
            if !(seconds.is_finite() && seconds > 0.0 && seconds <= 1e4) {
                return Err(WaterError::InvalidParameter { name: "seconds", reason: format!("{seconds}") });
            }
            let w = wind.unwrap_or([0.0, 0.0]);
            Wind { velocity: w, ..Wind::default() }.validate()?;
            let c = water::fall::FallConstants::new(vt, g, dt);
            let (mut v, mut y) = ([0.0f32; 3], 0.0f64);
            let steps = water::scenario::steps_for(seconds as f64, dt)?;
            let mut out = String::from("t_s v_down_m_s closed_v fallen_m closed_fallen vx vz\n");
            let every = (steps / 10).max(1);
            for k in 1..=steps {
                let (v1, d) = water::fall::fall_step(&c, v, w);
                v = v1;
                y -= d[1] as f64;
                if k % every == 0 || k == steps {
                    let t = k as f64 * dt as f64;
                    let (cv, cy) = water::fall::closed_form_fall(vt as f64, g as f64, t);
                    out += &format!("{t:.4} {:.6} {cv:.6} {y:.6} {cy:.6} {:.6} {:.6}\n", -v[1], v[0], v[2]);
                }
            }
            let t = steps as f64 * dt as f64;
            let (cv, cy) = water::fall::closed_form_fall(vt as f64, g as f64, t);
            out += &format!(
                "t_s={t:.6} v_m_s={:.6} closed_v_m_s={cv:.6} fallen_m={y:.6} closed_fallen_m={cy:.6} terminal_m_s={vt:.6}",
                -v[1]
            );
            Ok(out)
        }
    }
}

/// Writes a per-vertex grid of `map`'s size as .npy (f32, rows of the map's width).
fn write_grid(map: &terrain::HeightMap, values: Vec<f32>, path: &std::path::Path) -> Result<()> {
    use npyz::WriterBuilder;
    let f = std::fs::File::create(path).map_err(|e| file_error(path, e))?;
    let shape = [map.height() as u64, map.width() as u64];
    let mut w = npyz::WriteOptions::new()
        .default_dtype()
        .shape(&shape)
        .writer(std::io::BufWriter::new(f))
        .begin_nd()
        .map_err(|e| file_error(path, e))?;
    w.extend(values).map_err(|e| file_error(path, e))?;
    w.finish().map_err(|e| file_error(path, e))
}

fn file_error(p: &std::path::Path, e: std::io::Error) -> WaterError {
    WaterError::File { path: p.to_path_buf(), reason: e.to_string() }
}

#[derive(serde::Serialize)]
struct State<'a> {
    time_s: f64,
    live: usize,
    positions: &'a [f32],
    velocities: &'a [[f32; 3]],
    phases: &'a [Phase],
    quanta: &'a [u16],
    ids: &'a [u32],
    pit_quanta: &'a [u64],
    balance: &'a Balance,
    hash: String,
}

fn write_state(sim: &Simulation, positions: &[f32], hash: u64, path: &std::path::Path) -> Result<()> {
    let d = sim.drops();
    let state = State {
        time_s: sim.time(),
        live: sim.live(),
        positions: &positions[..3 * sim.live()],
        velocities: &d.velocity,
        phases: &d.phase,
        quanta: &d.quanta,
        ids: &d.id,
        pit_quanta: &sim.pits().quanta,
        balance: sim.balance(),
        hash: format!("{hash:016x}"),
    };
    let f = std::fs::File::create(path).map_err(|e| file_error(path, e))?;
    serde_json::to_writer(std::io::BufWriter::new(f), &state)
        .map_err(|e| WaterError::File { path: path.to_path_buf(), reason: e.to_string() })
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match run(cli) {
        Ok(msg) => {
            println!("{msg}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("water: error: {e}");
            ExitCode::from(2)
        }
    }
}
