//! The mass balance holds exactly at every step (merging and splitting, evaporating and soaking in, interacting and
//! pooling as particles, or not), and no state is ever non-finite, for random parameter sets and
//! random step sequences (dt up to 1 s), through resets.

use proptest::prelude::*;
use terrain::{FractalParams, generate};
use water::*;

fn check(sim: &Simulation, pos: &[f32]) -> Result<(), TestCaseError> {
    let b = sim.balance();
    prop_assert!(b.is_balanced(), "{b:?}");
    for i in 0..sim.live() {
        prop_assert!(pos[3 * i..3 * i + 3].iter().all(|v| v.is_finite()), "position {i}");
        prop_assert!(sim.drops().velocity[i].iter().all(|v| v.is_finite()), "velocity {i}");
    }
    Ok(())
}

/// A fixed draw, so that a CI run never fails by chance; `PROPTEST_RNG_SEED=n` draws another.
fn seed() -> proptest::test_runner::RngSeed {
    let n = std::env::var("PROPTEST_RNG_SEED").ok().and_then(|s| s.parse().ok());
    proptest::test_runner::RngSeed::Fixed(n.unwrap_or(0x5eed_f022))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, rng_seed: seed(), ..ProptestConfig::default() })]
    #[test]
    fn balance_and_finiteness(
        seed in 0u64..1000,
        mu in 0.0f32..1.5,
        wind_x in -20.0f32..20.0,
        wind_z in -20.0f32..20.0,
        gusts in 0.0f32..8.0,
        thesis in any::<bool>(),
        restitution in 0.0f32..0.9,
        mp in any::<bool>(),
        quanta in 1u16..5,
        capacity in 50usize..400,
        merge in any::<bool>(),
        weber_critical in 10.0f32..2000.0,
        losses in any::<bool>(),
        pool in 0u8..4,
        dts in proptest::collection::vec(0.001f32..1.0, 5..40),
    ) {
        let map = generate(&FractalParams { amplitude: 6.0, ..FractalParams::new(4, seed) }).unwrap();
        let params = WaterParams {
            seed,
            friction: mu,
            runoff: if thesis { RunoffModel::ThesisPerAxis } else { RunoffModel::Plane },
            restitution,
            wind: Wind { velocity: [wind_x, wind_z], gustiness: gusts, ..Wind::default() },
            capacity,
            // Big parcels (10 cm³ a quantum) so that drops touch often.
            merge: merge.then_some(Merge { weber_critical, max_quanta: 40, ..Merge::default() }),
            quantum: if merge { 1e-5 } else { 1e-6 },
            evaporation: if losses { 1e-3 } else { 0.0 },
            infiltration: if losses { 5e-3 } else { 0.0 },
            // 1: interaction; 2: particles kept in pools; 3: and converted at rest.
            interaction: (pool > 0).then_some(Interaction::default()),
            lake_mode: match pool {
                0 | 1 => LakeMode::Levels,
                _ => LakeMode::Particles { convert_at_rest: pool == 3 },
            },
            ..WaterParams::default()
        };
        let mut sim = Simulation::new(&map, params).unwrap();
        sim.add_emitter(Emitter::Rain(RainEmitter {
            schedule: Schedule::Rate(Intensity::DropsPerSecond(300.0)),
            diameter: if mp { Diameter::MarshallPalmer { rate_mm_h: 20.0 } } else { Diameter::Fixed(2.0) },
            quanta,
            ..RainEmitter::default()
        })).unwrap();
        sim.add_emitter(Emitter::Point(PointSource {
            position: [8.0, 10.0, 8.0],
            rate: 50.0,
            velocity: [1.0, 3.0, 0.0],
            spread_deg: 30.0,
            diameter: 3.0,
            quanta: 2,
        })).unwrap();
        let mut pos = sim.new_positions();
        for (k, dt) in dts.iter().enumerate() {
            sim.step(&mut pos, *dt).unwrap();
            check(&sim, &pos)?;
            if k == dts.len() / 2 {
                sim.reset();
                check(&sim, &pos)?;
                prop_assert_eq!(sim.balance().emitted.drops, 0);
            }
        }
    }
}

#[test]
fn a_full_store_refuses_and_counts() {
    let map = terrain::HeightMap::flat(9, 9, 0.0).unwrap();
    let mut sim = Simulation::new(&map, WaterParams { capacity: 10, ..WaterParams::default() }).unwrap();
    sim.add_emitter(Emitter::Rain(RainEmitter {
        schedule: Schedule::Rate(Intensity::DropsPerSecond(600.0)),
        start: StartHeight::AboveTerrain(100.0),
        quanta: 3,
        ..RainEmitter::default()
    }))
    .unwrap();
    let mut pos = sim.new_positions();
    sim.step(&mut pos, 0.1).unwrap();
    let b = sim.balance();
    assert_eq!((b.emitted.drops, b.refused.drops, b.refused.quanta), (10, 50, 150));
    assert!(b.is_balanced());
}

#[test]
fn rain_rate_in_mm_per_hour_gives_the_volume() {
    // 36 mm/h over a 10 m × 10 m map for 10 s is 1e-5 m/s · 100 m² · 10 s = 0.01 m³.
    let map = terrain::HeightMap::flat(11, 11, 0.0).unwrap();
    let params = WaterParams { capacity: 20_000, quantum: 1e-6, ..WaterParams::default() };
    let mut sim = Simulation::new(&map, params).unwrap();
    sim.add_emitter(Emitter::Rain(RainEmitter {
        schedule: Schedule::Rate(Intensity::MmPerHour(36.0)),
        ..RainEmitter::default()
    }))
    .unwrap();
    let mut pos = sim.new_positions();
    for _ in 0..600 {
        sim.step(&mut pos, 1.0 / 60.0).unwrap();
    }
    let v = sim.balance().emitted.quanta as f64 * 1e-6;
    assert!((v - 0.01).abs() < 2e-6, "{v}");
}

#[test]
fn recycled_systems_keep_their_population() {
    let map = generate(&FractalParams { amplitude: 4.0, ..FractalParams::new(4, 3) }).unwrap();
    let mut sim = Simulation::new(&map, WaterParams { capacity: 300, ..WaterParams::default() }).unwrap();
    sim.add_emitter(Emitter::Rain(RainEmitter {
        schedule: Schedule::Recycle { drops: 300, seconds: 1.0 },
        start: StartHeight::AboveTerrain(3.0),
        ..RainEmitter::default()
    }))
    .unwrap();
    let mut pos = sim.new_positions();
    for _ in 0..600 {
        sim.step(&mut pos, 1.0 / 60.0).unwrap();
    }
    let b = sim.balance();
    assert_eq!(sim.live(), 300, "every drop that left or settled was re-created");
    assert!(b.emitted.drops > 600 && b.is_balanced(), "{b:?}");
}

#[test]
fn ten_thousand_random_steps_up_to_one_second_stay_finite_and_balanced() {
    // Every feature on (wind, gusts, ground shear, restitution, Marshall–Palmer, a point source, the thesis model
    // half way), step lengths log-uniform in [1 ms, 1 s].
    let map = generate(&FractalParams { amplitude: 5.0, ..FractalParams::new(4, 77) }).unwrap();
    let wind = Wind { velocity: [4.0, -3.0], gustiness: 3.0, ground_shear: 0.5, ..Wind::default() };
    let params = WaterParams { capacity: 150, wind, restitution: 0.3, friction: 0.3, ..WaterParams::default() };
    let mut sim = Simulation::new(&map, params.clone()).unwrap();
    sim.add_emitter(Emitter::Rain(RainEmitter {
        schedule: Schedule::Rate(Intensity::DropsPerSecond(40.0)),
        diameter: Diameter::MarshallPalmer { rate_mm_h: 5.0 },
        ..RainEmitter::default()
    }))
    .unwrap();
    sim.add_emitter(Emitter::Point(PointSource {
        position: [7.5, 6.0, 7.5],
        rate: 10.0,
        velocity: [0.0, 4.0, 2.0],
        spread_deg: 45.0,
        diameter: 4.0,
        quanta: 3,
    }))
    .unwrap();
    let mut pos = sim.new_positions();
    let mut state = 0x2545_f491_4f6c_dd1du64;
    for k in 0..10_000 {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let u = (state >> 40) as f32 / (1u64 << 24) as f32;
        let dt = 10f32.powf(-3.0 + 3.0 * u).min(1.0);
        sim.step(&mut pos, dt).unwrap();
        if k == 5000 {
            sim.set_physics(WaterParams { runoff: RunoffModel::ThesisPerAxis, ..params.clone() }).unwrap();
        }
        let b = sim.balance();
        assert!(b.is_balanced(), "step {k}: {b:?}");
        for i in 0..sim.live() {
            assert!(pos[3 * i..3 * i + 3].iter().chain(&sim.drops().velocity[i]).all(|v| v.is_finite()), "step {k}");
        }
    }
    assert!(sim.balance().emitted.drops > 10_000);
}
