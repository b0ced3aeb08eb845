//! Lakes of particles (`LakeMode::Particles`, issue "Water II" §8): rain that runs into a closed pit stays in the
//! store as particles the fluid solver piles into a body with a flat top at the lake model's level; with
//! `convert_at_rest` the body hands its quanta to the lake model, so the particle count stays bounded; the balance
//! holds at every step and the result is the same for any thread count.

use glam::Vec3;
use terrain::HeightMap;
use terrain::lakes::LakeTree;
use water::*;

/// A paraboloid bowl `y = 0.2 r²` (r from the centre, m) on 41 × 41 vertices of 0.25 m: one pit, at (5, 5).
fn bowl() -> HeightMap {
    let n = 41;
    let data = (0..n * n)
        .map(|k| {
            let (x, z) = ((k % n) as f32 * 0.25 - 5.0, (k / n) as f32 * 0.25 - 5.0);
            0.2 * (x * x + z * z)
        })
        .collect();
    HeightMap::new(n, n, data, 0.25).unwrap()
}

const QUANTUM: f64 = 1e-3; // a rest spacing of 0.1 m

fn params(convert_at_rest: bool) -> WaterParams {
    WaterParams {
        capacity: 4000,
        quantum: QUANTUM,
        interaction: Some(Interaction::default()),
        lake_mode: LakeMode::Particles { convert_at_rest },
        ..WaterParams::default()
    }
}

/// Rain of 600 drops a second over the bowl's middle for `rain` seconds (a finite system), then `calm` seconds
/// without; every step's balance checked. Returns the simulation and its positions.
fn run(params: WaterParams, rain: f32, calm: f32, threads: usize) -> (Simulation, Vec<f32>) {
    let mut sim = Simulation::new(&bowl(), params).unwrap();
    sim.add_emitter(Emitter::Rain(RainEmitter {
        schedule: Schedule::Finite { drops: (600.0 * rain) as u64, seconds: rain },
        region: Some(Region { x0: 3.5, z0: 3.5, x1: 6.5, z1: 6.5 }),
        ..RainEmitter::default()
    }))
    .unwrap();
    let mut pos = sim.new_positions();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let dt = 1.0 / 30.0;
        for k in 0..((rain + calm) / dt).round() as u32 {
            sim.step(&mut pos, dt).unwrap();
            assert!(sim.balance().is_balanced(), "step {k}: {:?}", sim.balance());
        }
    });
    (sim, pos)
}

fn pooled(sim: &Simulation, pos: &[f32]) -> Vec<Vec3> {
    let d = sim.drops();
    (0..d.len()).filter(|&i| d.phase[i] == Phase::Resting).map(|i| Vec3::from_slice(&pos[3 * i..3 * i + 3])).collect()
}

#[test]
fn rain_in_a_pit_piles_into_a_body_at_the_lake_level() {
    let (sim, pos) = run(params(false), 2.0, 8.0, 2);
    let b = *sim.balance();
    let x = pooled(&sim, &pos);
    let spacing = QUANTUM.cbrt() as f32;
    let r = spacing / 2.0;
    eprintln!("{b:?}; {} pooled", x.len());
    let d = sim.drops();
    let fastest = (0..d.len()).map(|i| Vec3::from(d.velocity[i]).length()).fold(0.0, f32::max);
    assert!(x.len() > 800, "the pit's drops are pooled particles: {}", x.len());
    assert_eq!(b.settled.quanta + b.in_lakes.quanta, 0, "no water left the particles");
    assert!(x.iter().all(|p| p.is_finite()));
    // They occupy space: no pair closer than half the rest spacing.
    let mut closest = f32::INFINITY;
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            closest = closest.min(x[i].distance(x[j]));
        }
    }
    // A body, not a sheet: several layers deep over the minimum.
    let deepest = x.iter().map(|p| p.y).fold(f32::NEG_INFINITY, f32::max);
    // Its top at the lake model's level for the same volume: the highest particle of each column of one spacing
    // within the inner half of the flooded disc (its shore is a slope, the top is flat).
    let volume = x.len() as f64 * QUANTUM;
    let level = LakeTree::new(sim.map()).level_for(0, volume);
    let shore = (level / 0.2).sqrt();
    let mut tops = std::collections::BTreeMap::<(i32, i32), f32>::new();
    for p in &x {
        let (dx, dz) = (p.x - 5.0, p.z - 5.0);
        if (dx * dx + dz * dz).sqrt() < 0.5 * shore {
            let k = ((dx / spacing).floor() as i32, (dz / spacing).floor() as i32);
            let t = tops.entry(k).or_insert(f32::NEG_INFINITY);
            *t = t.max(p.y);
        }
    }
    let surface = tops.values().map(|t| t + r).sum::<f32>() / tops.len() as f32;
    let sd = (tops.values().map(|t| (t + r - surface).powi(2)).sum::<f32>() / tops.len() as f32).sqrt();
    eprintln!(
        "closest pair {closest:.4} m, highest centre {deepest:.3} m, surface {surface:.4} (sd {sd:.4}) against the \
         lake level {level:.4} over {} columns",
        tops.len()
    );
    assert!(fastest < 0.5, "at rest, give or take the solver's jitter: fastest {fastest} m/s");
    assert!(closest >= 0.5 * spacing, "closest pair {closest}");
    assert!(deepest > 3.0 * spacing, "piled up: highest centre {deepest}");
    assert!((surface - level).abs() <= spacing, "surface {surface} against the lake level {level}");
    assert!(sd <= 0.5 * spacing, "flat top: sd {sd}");
}

#[test]
fn converted_at_rest_the_body_becomes_the_lake_and_the_store_stays_small() {
    let (sim, pos) = run(params(true), 2.0, 6.0, 2);
    let b = *sim.balance();
    let x = pooled(&sim, &pos);
    eprintln!("{b:?}; {} still pooled", x.len());
    let emitted = b.emitted.quanta - b.off_map.quanta;
    assert!(b.in_lakes.quanta as f64 > 0.9 * emitted as f64, "the lake holds the water: {b:?}");
    assert!(x.len() < 100, "few particles left: {}", x.len());
    let lakes = sim.lakes().unwrap();
    let level = lakes.lake(0).level;
    let expected = LakeTree::new(sim.map()).level_for(0, b.in_lakes.quanta as f64 * QUANTUM);
    assert!((level - expected).abs() < 1e-4, "lake level {level} against {expected}");
}

#[test]
fn the_same_pool_for_one_and_two_threads() {
    let (a, pa) = run(params(true), 1.0, 3.0, 1);
    let (b, pb) = run(params(true), 1.0, 3.0, 2);
    assert_eq!(a.state_hash(&pa), b.state_hash(&pb));
    assert!(a.balance().resting.drops > 100, "{:?}", a.balance());
}

#[test]
fn leaving_particle_mode_settles_the_pool_into_its_lake() {
    let (mut sim, mut pos) = run(params(false), 1.0, 3.0, 2);
    let held = sim.balance().resting.quanta;
    assert!(held > 0);
    sim.set_physics(WaterParams { lake_mode: LakeMode::Levels, ..sim.params().clone() }).unwrap();
    sim.step(&mut pos, 1.0 / 30.0).unwrap();
    let b = *sim.balance();
    assert_eq!(b.resting.drops, 0, "{b:?}");
    assert!(b.in_lakes.quanta >= held && b.is_balanced(), "{b:?}");
}

#[test]
fn particles_without_the_interaction_are_refused() {
    let p = WaterParams { interaction: None, ..params(true) };
    assert!(matches!(Simulation::new(&bowl(), p), Err(WaterError::InvalidParameter { name: "lake mode", .. })));
}

#[test]
fn the_cli_pools_particles_and_converts_them() {
    let dir = std::env::temp_dir().join(format!("water-pool-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let map = dir.join("bowl.npy");
    terrain::io::save(&bowl(), &map).unwrap();
    let map = map.to_str().unwrap();
    let water = |extra: &[&str]| {
        let mut args =
            vec!["rain", map, "--seconds", "10", "--drops-per-second", "100", "--quantum", "1e-3", "--interact"];
        args.extend(extra);
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_water")).args(&args).output().unwrap();
        (out.status.code(), String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr))
    };
    let field = |text: &str, key: &str| -> u64 {
        let last = text.lines().last().unwrap_or_default();
        last.split_whitespace().find_map(|w| w.strip_prefix(&format!("{key}="))).unwrap().parse().unwrap()
    };
    let (code, kept) = water(&["--lake-mode", "particles"]);
    assert_eq!(code, Some(0), "{kept}");
    assert!(
        kept.contains("balanced=true") && field(&kept, "resting") > 300 && field(&kept, "in_lakes_q") == 0,
        "{kept}"
    );
    let (code, converted) = water(&["--lake-mode", "particles", "--convert-at-rest"]);
    assert_eq!(code, Some(0), "{converted}");
    assert!(converted.contains("balanced=true") && field(&converted, "in_lakes_q") > 0, "{converted}");
    assert!(field(&converted, "resting") < field(&kept, "resting"), "{converted}");
    for bad in [&["--convert-at-rest"][..], &["--lake-mode", "puddles"]] {
        let (code, text) = water(bad);
        assert_eq!(code, Some(2), "{bad:?}: {text}");
    }
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_water"))
        .args(["rain", map, "--seconds", "1", "--lake-mode", "particles"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "particles without --interact");
    assert!(String::from_utf8_lossy(&out.stderr).contains("lake mode"), "{}", String::from_utf8_lossy(&out.stderr));
    std::fs::remove_dir_all(&dir).ok();
}
