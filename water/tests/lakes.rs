//! Lakes on real and generated terrain: full lakes equal priority-flood filling (richdem's FillDepressions), rain
//! raises lakes with the balance exact, and the `water lakes` command line.

use std::process::Command;

use terrain::HeightMap;
use terrain::depressions::fill_depressions;
use terrain::lakes::LakeTree;
use water::lakes::Lakes;
use water::*;

const DEM: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../terrain/tests/data/jacksboro_fault_dem.npy");

#[test]
fn lakes_filled_to_the_brim_equal_priority_flood_filling() {
    let map = terrain::io::load(DEM).unwrap();
    let filled = fill_depressions(&map);
    let mut lakes = Lakes::new(std::sync::Arc::new(LakeTree::new(&map)), 1e-3);
    let poured = lakes.pour_depth(50.0).unwrap();
    lakes.refresh();
    assert_eq!(lakes.stored() + lakes.off_map(), poured, "no quantum lost");
    assert!(lakes.lakes().iter().all(|l| l.full), "50 m of water fills every depression");
    let levels = lakes.levels(map.data());
    let mut flooded = 0;
    for (i, (&z, &f)) in map.data().iter().zip(filled.data()).enumerate() {
        if f > z {
            flooded += 1;
            assert_eq!(levels[i], f, "cell {i}: the lake's level is the filled height");
        } else {
            assert!(levels[i].is_nan(), "cell {i} is dry when filling leaves it");
        }
    }
    assert!(flooded > 1000, "{flooded} flooded cells");
    // The volume held is the filled volume (to the quanta's rounding, one quantum per node at most).
    let volume: f64 = map.data().iter().zip(filled.data()).map(|(&z, &f)| (f - z) as f64).sum::<f64>();
    let held = lakes.stored() as f64 * 1e-3;
    assert!((held - volume).abs() <= 1e-3 * lakes.tree().len() as f64, "{held} m³ vs {volume} m³");
}

#[test]
fn pouring_at_once_or_in_many_small_steps_gives_the_same_lakes() {
    let map = terrain::io::load(DEM).unwrap();
    let tree = std::sync::Arc::new(LakeTree::new(&map));
    let mut once = Lakes::new(tree.clone(), 1e-3);
    once.pour_depth(0.05).unwrap();
    once.refresh();
    let mut steps = Lakes::new(tree.clone(), 1e-3);
    for _ in 0..5 {
        steps.pour_depth(0.01).unwrap();
        steps.refresh();
    }
    assert!(once.own_water().eq(steps.own_water()));
    assert_eq!(once.lakes(), steps.lakes());
    assert_eq!(once.levels(map.data()).iter().map(|l| l.to_bits()).collect::<Vec<_>>(), {
        steps.levels(map.data()).iter().map(|l| l.to_bits()).collect::<Vec<_>>()
    });
}

/// A bowl: a 2 m deep L∞ pyramid pit in a flat 4 m high rim, 1 m cells.
fn bowl() -> HeightMap {
    let n = 41;
    let data = (0..n * n)
        .map(|i| {
            let (x, z) = ((i % n) as f32 - 20.0, (i / n) as f32 - 20.0);
            (x.abs().max(z.abs()) * 0.25).min(4.0)
        })
        .collect();
    HeightMap::new(n, n, data, 1.0).unwrap()
}

#[test]
fn rain_raises_a_lake_and_the_balance_holds_at_every_step() {
    let map = bowl();
    let params = WaterParams { capacity: 20_000, quantum: 1e-3, ..WaterParams::default() };
    let mut sim = Simulation::new(&map, params).unwrap();
    sim.add_emitter(Emitter::Rain(RainEmitter {
        schedule: Schedule::Rate(Intensity::DropsPerSecond(3000.0)),
        quanta: 10,
        start: StartHeight::AboveTerrain(2.0),
        ..RainEmitter::default()
    }))
    .unwrap();
    let mut pos = sim.new_positions();
    let mut last_level = f32::NEG_INFINITY;
    for step in 0..600 {
        sim.step(&mut pos, 1.0 / 60.0).unwrap();
        let b = sim.balance();
        assert!(b.is_balanced(), "step {step}: {b:?}");
        if let Some(l) = sim.lakes().unwrap().lakes().first() {
            assert!(l.level >= last_level, "a lake without outflow only rises");
            last_level = l.level;
        }
    }
    let b = *sim.balance();
    assert!(b.in_lakes.drops > 10_000, "{b:?}");
    let lakes = sim.lakes().unwrap().lakes();
    assert_eq!(lakes.len(), 1, "one bowl, one lake");
    let lake = lakes[0];
    assert_eq!(lake.quanta, b.in_lakes.quanta);
    assert!(lake.level > 0.3 && lake.level < 4.0, "{lake:?}");
    // Drops that fall on the lake join it: nothing stays in the store under the water.
    let tree = sim.lakes().unwrap().tree();
    for i in 0..sim.live() {
        let (x, y, z) = (pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
        let v = (z.round() as usize) * 41 + x.round() as usize;
        if tree.basin(v).is_some() && sim.drops().phase[i] == Phase::Ground {
            assert!(y >= lake.level - 0.3, "a drop running under the lake at {x},{y},{z}: {}", lake.level);
        }
    }
    // A reset empties the lakes and keeps the balance.
    sim.reset();
    assert!(sim.lakes().unwrap().lakes().is_empty());
    sim.step(&mut pos, 1.0 / 60.0).unwrap();
    assert!(sim.balance().is_balanced());
}

#[test]
fn a_drop_falling_on_a_lake_joins_it_at_its_surface() {
    // The bowl filled 3 m deep (575 m³: the cells within 11 of the centre, 3 − 0.25 k deep each), and a drop
    // falling at terminal speed onto the lake's middle, far above the bowl's floor: it settles where it meets the
    // water, within one step's fall of the level, not at the floor.
    let map = bowl();
    let params = WaterParams { capacity: 100, quantum: 1e-3, ..WaterParams::default() };
    let mut sim = Simulation::new(&map, params).unwrap();
    let mut pos = sim.new_positions();
    sim.pour(0, 575_000).unwrap();
    let level = sim.lakes().unwrap().lakes()[0].level;
    assert!((level - 3.0).abs() < 1e-3, "{level}");
    let id = sim.place_drop(&mut pos, [20.3, 9.0, 19.6], [0.0, -6.5, 0.0], false, 1).unwrap().unwrap();
    let mut settled = None;
    for _ in 0..120 {
        sim.step(&mut pos, 1.0 / 60.0).unwrap();
        settled = settled.or(sim.events().iter().find(|e| e.id == id && e.kind == EventKind::Settle).copied());
    }
    let e = settled.expect("it joined the lake");
    let fall = 6.6 / 60.0;
    assert!(
        e.position[1] <= level && e.position[1] >= level - fall - 1e-3,
        "settled at {:?}, level {level}",
        e.position
    );
    assert!(sim.balance().is_balanced());
}

#[test]
fn lakes_off_tallies_pits_as_the_thesis_did() {
    let map = bowl();
    let params = WaterParams { capacity: 5_000, lakes: false, ..WaterParams::default() };
    let mut sim = Simulation::new(&map, params).unwrap();
    sim.add_emitter(Emitter::Rain(RainEmitter {
        schedule: Schedule::Rate(Intensity::DropsPerSecond(2000.0)),
        start: StartHeight::AboveTerrain(2.0),
        ..RainEmitter::default()
    }))
    .unwrap();
    let mut pos = sim.new_positions();
    for _ in 0..300 {
        sim.step(&mut pos, 1.0 / 60.0).unwrap();
    }
    let b = sim.balance();
    assert!(sim.lakes().is_none());
    assert_eq!(b.in_lakes.drops, 0);
    assert!(b.settled.drops > 0 && b.is_balanced());
}

#[test]
fn the_lakes_command_prints_each_lake_and_a_balanced_last_line() {
    let out = Command::new(env!("CARGO_BIN_EXE_water")).args(["lakes", DEM, "--depth", "0.01"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap();
    assert!(last.starts_with("lakes=") && last.contains("balanced=true"), "{last}");
    let n: usize = last.split(' ').next().unwrap()["lakes=".len()..].parse().unwrap();
    assert_eq!(text.lines().filter(|l| l.starts_with("lake pit_x=")).count(), n);
    let poured: f64 = last.split("poured_m3=").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!((poured - 0.01 * 403.0 * 344.0).abs() < 1e-6 * poured, "{poured}");
}
