//! The same parameters, seed and steps give the same state hash on every run and thread count.

use terrain::{FractalParams, generate};
use water::*;

fn run(threads: usize) -> u64 {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let map = generate(&FractalParams { amplitude: 30.0, ..FractalParams::new(6, 5) }).unwrap();
        let params = WaterParams {
            capacity: 30_000,
            seed: 42,
            wind: Wind { velocity: [3.0, 1.0], gustiness: 2.0, ..Wind::default() },
            ..WaterParams::default()
        };
        let mut sim = Simulation::new(&map, params).unwrap();
        sim.add_emitter(Emitter::Rain(RainEmitter {
            schedule: Schedule::Rate(Intensity::DropsPerSecond(20_000.0)),
            diameter: Diameter::MarshallPalmer { rate_mm_h: 10.0 },
            ..RainEmitter::default()
        }))
        .unwrap();
        let mut pos = sim.new_positions();
        for k in 0..150 {
            sim.step(&mut pos, if k % 7 == 0 { 0.05 } else { 1.0 / 60.0 }).unwrap();
        }
        assert!(sim.live() > 3 * 4096, "several chunks: {}", sim.live());
        sim.state_hash(&pos)
    })
}

#[test]
fn state_hash_is_the_same_for_1_2_and_3_threads() {
    let one = run(1);
    assert_eq!(one, run(1), "the same run twice");
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}

/// Whether the live drops' ids are in rising order (the store as emitted, never reordered).
fn ids_in_order(sim: &Simulation) -> bool {
    sim.drops().id.windows(2).all(|w| w[0] < w[1])
}

#[test]
fn the_store_is_reordered_by_place_only_when_drops_are_on_the_ground() {
    let map = generate(&FractalParams { amplitude: 30.0, ..FractalParams::new(6, 5) }).unwrap();
    let extent = (map.width() - 1) as f32;
    // Falling far above the map for 40 steps (past a reordering's turn): the store keeps its order.
    let mut sim = Simulation::new(&map, WaterParams { capacity: 10_000, ..WaterParams::default() }).unwrap();
    sim.add_emitter(Emitter::Rain(RainEmitter {
        schedule: Schedule::Finite { drops: 10_000, seconds: 0.001 },
        start: StartHeight::Absolute(5_000.0),
        ..RainEmitter::default()
    }))
    .unwrap();
    let mut pos = sim.new_positions();
    for _ in 0..40 {
        sim.step(&mut pos, 1.0 / 60.0).unwrap();
    }
    assert_eq!((sim.live(), sim.balance().in_air.drops), (10_000, 10_000));
    assert!(ids_in_order(&sim), "a store of falling drops is not reordered");
    // The same number of drops placed on the ground at scattered places: reordered by place.
    let mut sim = Simulation::new(&map, WaterParams { capacity: 10_000, ..WaterParams::default() }).unwrap();
    let mut pos = sim.new_positions();
    for k in 0..10_000u32 {
        let (x, z) = ((k * 7919 % 6007) as f32 / 6007.0 * extent, (k * 104_729 % 7001) as f32 / 7001.0 * extent);
        sim.place_drop(&mut pos, [x, 0.0, z], [0.0; 3], true, 1).unwrap();
    }
    assert!(ids_in_order(&sim));
    for _ in 0..40 {
        sim.step(&mut pos, 1.0 / 60.0).unwrap();
    }
    assert!(sim.live() > 8_192 && !ids_in_order(&sim), "grounded drops are reordered by place: {}", sim.live());
}
