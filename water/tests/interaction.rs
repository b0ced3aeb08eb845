//! Particle–particle interaction in the rain (`WaterParams::interaction`): the drops on the ground are relaxed by
//! Position Based Fluids after each substep, so they keep their rest spacing instead of passing through each other;
//! the balance holds at every step and the result is the same for any thread count.

use terrain::HeightMap;
use water::*;

/// A tilted plane of 1 m cells (slope 0.2 along x), 21 × 21, draining off its low edge.
fn slope() -> HeightMap {
    let n = 21;
    let data = (0..n * n).map(|k| 0.2 * (n - 1 - k % n) as f32).collect();
    HeightMap::new(n, n, data, 1.0).unwrap()
}

/// Rain for a few seconds; returns the closest pair of ground drops (in spacings), the state hash and whether the
/// balance held at every step.
fn run(interaction: Option<Interaction>, threads: usize) -> (f32, u64, bool) {
    let quantum = 1e-3; // a spacing of 0.1 m
    let params = WaterParams { capacity: 20_000, quantum, lakes: false, interaction, ..WaterParams::default() };
    let mut sim = Simulation::new(&slope(), params).unwrap();
    sim.add_emitter(Emitter::Rain(RainEmitter {
        schedule: Schedule::Rate(Intensity::DropsPerSecond(2000.0)),
        region: Some(Region { x0: 8.0, z0: 8.0, x1: 12.0, z1: 12.0 }),
        ..RainEmitter::default()
    }))
    .unwrap();
    let mut pos = sim.new_positions();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let mut balanced = true;
    pool.install(|| {
        for _ in 0..120 {
            sim.step(&mut pos, 1.0 / 30.0).unwrap();
            balanced &= sim.balance().is_balanced();
        }
    });
    let d = sim.drops();
    let ground: Vec<glam::Vec3> = (0..d.len())
        .filter(|&i| d.phase[i] == Phase::Ground)
        .map(|i| glam::Vec3::from_slice(&pos[3 * i..3 * i + 3]))
        .collect();
    assert!(ground.len() > 200, "{} drops on the ground", ground.len());
    let mut closest = f32::INFINITY;
    for i in 0..ground.len() {
        for j in i + 1..ground.len() {
            closest = closest.min(ground[i].distance(ground[j]));
        }
    }
    (closest / quantum.cbrt() as f32, sim.state_hash(&pos), balanced)
}

#[test]
fn drops_on_the_ground_keep_their_spacing_and_the_balance() {
    let (free, _, balanced_free) = run(None, 2);
    let (interacting, _, balanced) = run(Some(Interaction::default()), 2);
    eprintln!("closest pair on the ground: {free:.3} spacings without interaction, {interacting:.3} with");
    assert!(balanced && balanced_free, "the balance holds at every step");
    assert!(free < 0.2, "without interaction drops overlap ({free})");
    assert!(interacting > 0.4, "with interaction they keep apart ({interacting})");
}

#[test]
fn interaction_is_the_same_for_one_and_two_threads() {
    let (_, a, _) = run(Some(Interaction::default()), 1);
    let (_, b, _) = run(Some(Interaction::default()), 2);
    assert_eq!(a, b);
}

#[test]
fn bad_interaction_parameters_are_refused() {
    for iterations in [0, 101] {
        let params = WaterParams { interaction: Some(Interaction { iterations }), ..WaterParams::default() };
        assert!(params.validate().is_err(), "{iterations}");
    }
}
