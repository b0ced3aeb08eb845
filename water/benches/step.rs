//! `cargo bench -p water --bench step`: the simulation step against the memory floor and a straightforward
//! baseline, on the demo's 513 × 513 terrain (1 m cells), dt = 1/60 s.
//!
//! - the floor: in-place read-modify-write bandwidth measured here on arrays of the store's size, times the bytes a
//!   step must touch per drop (position 12 + 12, velocity 12 + 12, phase 1, quanta 2 ≈ 50 B), measured again in
//!   each round (in turns with ours and the baseline) and its median taken;
//! - rain at steady state (a recycled system: half the drops in the air, half on the ground, roughly), falling only,
//!   runoff only, for 1M and 100k drops;
//! - the baseline, in the same run, taking turns: an array-of-structs loop calling `terrain::grid::surface_at` per
//!   drop, explicit Euler with drag in the air and the thesis's per-axis runoff on the ground.
//!
//! Medians over rounds; for 1M drops ours also runs on one thread, in the same turns (the baseline is
//! single-threaded), and the line prints both ratios;
//! `WATER_BENCH=rain|fall|runoff` runs one case.

use std::time::Instant;

use rayon::prelude::*;
use terrain::{FractalParams, HeightMap, generate};
use water::*;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn demo_map() -> HeightMap {
    generate(&FractalParams { roughness: 0.55, amplitude: 512.0 * 0.12, ..FractalParams::new(9, 2008) }).unwrap()
}

/// In-place read-modify-write bandwidth, bytes/s, on `bytes` of memory (all threads).
fn bandwidth(bytes: usize) -> f64 {
    let mut a = vec![1u64; bytes / 8];
    let mut best = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        a.par_chunks_mut(1 << 16).for_each(|c| c.iter_mut().for_each(|x| *x = x.wrapping_mul(3).wrapping_add(1)));
        best.push(t.elapsed().as_secs_f64());
    }
    std::hint::black_box(&a);
    // Read and written.
    2.0 * bytes as f64 / median(best)
}

/// A simulation of `n` drops in the given mix, warmed up.
fn scenario(map: &HeightMap, n: usize, kind: &str) -> (Simulation, Vec<f32>) {
    let params = WaterParams { capacity: n, quantum: 1e-3, ..WaterParams::default() };
    let mut sim = Simulation::new(map, params).unwrap();
    let mut pos = sim.new_positions();
    let extent = (map.width() - 1) as f32;
    match kind {
        "rain" => {
            sim.add_emitter(Emitter::Rain(RainEmitter {
                schedule: Schedule::Recycle { drops: n as u64, seconds: 3.0 },
                start: StartHeight::AboveTerrain(20.0),
                ..RainEmitter::default()
            }))
            .unwrap();
            for _ in 0..300 {
                sim.step(&mut pos, 1.0 / 60.0).unwrap();
            }
        }
        "fall" => {
            sim.add_emitter(Emitter::Rain(RainEmitter {
                schedule: Schedule::Finite { drops: n as u64, seconds: 0.001 },
                start: StartHeight::Absolute(50_000.0),
                ..RainEmitter::default()
            }))
            .unwrap();
            for _ in 0..30 {
                sim.step(&mut pos, 1.0 / 60.0).unwrap();
            }
        }
        _ => {
            // On the ground at keyed-random places, at rest.
            let mut s = 0x9e37_79b9_7f4a_7c15u64;
            let mut next = || {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 40) as f32 / (1u64 << 24) as f32
            };
            for _ in 0..n {
                let (x, z) = (next() * extent, next() * extent);
                sim.place_drop(&mut pos, [x, 0.0, z], [0.0; 3], true, 1).unwrap();
            }
            // Past the first reordering by place, as a running simulation is.
            for _ in 0..40 {
                sim.step(&mut pos, 1.0 / 60.0).unwrap();
            }
        }
    }
    (sim, pos)
}

/// The straightforward baseline: AoS drops, `surface_at` per drop, explicit Euler.
#[derive(Clone, Copy)]
struct Naive {
    p: [f32; 3],
    v: [f32; 3],
    ground: bool,
}

fn naive_step(map: &HeightMap, drops: &mut [Naive], dt: f32) {
    let (g, mu, vt) = (9.81f32, 0.1f32, 6.548f32);
    let k = g / (vt * vt);
    for d in drops.iter_mut() {
        if !d.ground {
            let s = (d.v[0] * d.v[0] + d.v[1] * d.v[1] + d.v[2] * d.v[2]).sqrt();
            d.v[1] += (-g - k * s * d.v[1]) * dt;
            d.v[0] -= k * s * d.v[0] * dt;
            d.v[2] -= k * s * d.v[2] * dt;
            for c in 0..3 {
                d.p[c] += d.v[c] * dt;
            }
            if let Some(su) = terrain::grid::surface_at(map, d.p[0], d.p[2])
                && d.p[1] <= su.height
            {
                d.p[1] = su.height;
                d.ground = true;
            }
        } else if let Some(su) = terrain::grid::surface_at(map, d.p[0], d.p[2]) {
            for (c, a) in [(0, su.slope_x), (2, su.slope_z)] {
                let acc = -(a.sin() * a.cos() + mu * a.cos() * a.cos() * d.v[c].signum()) * g;
                d.v[c] += acc * dt;
                d.p[c] += d.v[c] * dt + 0.5 * acc * dt * dt;
            }
            d.p[1] = su.height;
        }
    }
}

fn main() {
    let map = demo_map();
    let threads = rayon::current_num_threads();
    println!("water step bench: 513×513 demo terrain, dt = 1/60 s, {threads} threads");
    let per_drop = 50.0;
    // The baseline is single-threaded: ours on one thread too, in the same turns (when there are more).
    let one = (threads > 1).then(|| rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap());
    for &n in &[1_000_000usize, 100_000] {
        let bytes = n as f64 * per_drop;
        // The floor in ms, measured again in every round (this VM's bandwidth moves from minute to minute).
        let floor = || bytes / bandwidth(bytes as usize) * 1e3;
        let first = floor();
        println!(
            "\n{n} drops: in-place RMW bandwidth {:.1} GB/s on {:.0} MB → floor {first:.2} ms a step, measured again \
             in each round (store {} B/drop resident)",
            bytes / first / 1e6,
            bytes / 1e6,
            Drops::BYTES_PER_DROP
        );
        let only = std::env::var("WATER_BENCH").ok();
        for kind in ["rain", "fall", "runoff"] {
            if (n < 1_000_000 && kind != "rain") || only.as_deref().is_some_and(|o| o != kind) {
                continue;
            }
            let (mut sim, mut pos) = scenario(&map, n, kind);
            let b = *sim.balance();
            let mut naive: Vec<Naive> = (0..sim.live())
                .map(|i| Naive {
                    p: [pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]],
                    v: sim.drops().velocity[i],
                    ground: sim.drops().phase[i] != Phase::Air,
                })
                .collect();
            let (mut ours, mut ours_one, mut theirs, mut floors) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            let timed = |sim: &mut Simulation, pos: &mut Vec<f32>| {
                let t = Instant::now();
                for _ in 0..4 {
                    sim.step(pos, 1.0 / 60.0).unwrap();
                }
                t.elapsed().as_secs_f64() / 4.0
            };
            for _ in 0..5 {
                // Taking turns: the floor, all threads, one thread (the baseline's), the baseline.
                floors.push(floor());
                ours.push(timed(&mut sim, &mut pos));
                if n == 1_000_000 {
                    if let Some(one) = &one {
                        ours_one.push(one.install(|| timed(&mut sim, &mut pos)));
                    }
                    let t = Instant::now();
                    naive_step(&map, &mut naive, 1.0 / 60.0);
                    theirs.push(t.elapsed().as_secs_f64());
                }
            }
            let o = median(ours) * 1e3;
            let (lo, hi) = floors.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &f| (a.min(f), b.max(f)));
            let floor_ms = median(floors);
            print!(
                "  {kind:<7} {o:>8.2} ms a step ({:.2}× the floor of {floor_ms:.2} ms, {lo:.2}–{hi:.2} over the rounds; \
                 {} in air, {} on ground at start)",
                o / floor_ms,
                b.in_air.drops,
                b.on_ground.drops
            );
            if !theirs.is_empty() {
                let t = median(theirs) * 1e3;
                print!("; baseline {t:.2} ms, ours {:.2}× faster", t / o);
                if !ours_one.is_empty() {
                    let o1 = median(ours_one) * 1e3;
                    print!("; one thread {o1:.2} ms, {:.2}× faster", t / o1);
                }
            }
            println!();
        }
    }
}
