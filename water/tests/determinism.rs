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
