//! Merging and splitting: drops that touch merge with quanta and momentum kept, falling drops above the largest
//! diameter break in two, hard impacts splash; the balance holds and results do not depend on the thread count.

use glam::Vec3;
use terrain::HeightMap;
use water::*;

/// One quantum fills a sphere of 1 cm radius.
const QUANTUM: f64 = 4.0 / 3.0 * std::f64::consts::PI * 1e-6;

fn sim_on(map: &HeightMap, merge: Option<Merge>, first_diameter: f32) -> Simulation {
    let params = WaterParams { capacity: 1000, quantum: QUANTUM, lakes: false, merge, ..WaterParams::default() };
    let mut sim = Simulation::new(map, params).unwrap();
    // A silent point source defines size class 0, the class of placed drops.
    sim.add_emitter(Emitter::Point(PointSource {
        position: [1.0, 5.0, 1.0],
        rate: 0.0,
        velocity: [0.0; 3],
        spread_deg: 0.0,
        diameter: first_diameter,
        quanta: 1,
    }))
    .unwrap();
    sim
}

fn drop_state(sim: &Simulation, pos: &[f32], i: usize) -> (Vec3, Vec3, u16, f32) {
    let d = sim.drops();
    (
        Vec3::from_slice(&pos[3 * i..3 * i + 3]),
        Vec3::from(d.velocity[i]),
        d.quanta[i],
        sim.classes()[d.class[i] as usize].0,
    )
}

#[test]
fn two_falling_drops_that_touch_merge_with_momentum_kept() {
    let map = HeightMap::flat(33, 33, 0.0).unwrap();
    let mut sim = sim_on(&map, Some(Merge::default()), 2.0);
    let mut pos = sim.new_positions();
    // Radii 1 cm and 1.26 cm (1 and 2 quanta), 1.5 cm apart, both at terminal speed.
    let vt = DragLaw::Atlas.terminal_velocity(2.0, 9.81).unwrap();
    sim.place_drop(&mut pos, [10.0, 20.0, 10.0], [0.5, -vt, 0.0], false, 1).unwrap();
    sim.place_drop(&mut pos, [10.015, 20.0, 10.0], [-0.1, -vt, 0.2], false, 2).unwrap();
    // A third drop far away stays alone.
    sim.place_drop(&mut pos, [20.0, 20.0, 20.0], [0.0, -vt, 0.0], false, 1).unwrap();
    let dt = 1e-4;
    // Where each would be after the step, falling alone.
    let mut alone = sim_on(&map, None, 2.0);
    let mut apos = alone.new_positions();
    alone.place_drop(&mut apos, [10.0, 20.0, 10.0], [0.5, -vt, 0.0], false, 1).unwrap();
    alone.place_drop(&mut apos, [10.015, 20.0, 10.0], [-0.1, -vt, 0.2], false, 2).unwrap();
    alone.step(&mut apos, dt).unwrap();
    let (pa, va, _, _) = drop_state(&alone, &apos, 0);
    let (pb, vb, _, _) = drop_state(&alone, &apos, 1);

    sim.step(&mut pos, dt).unwrap();
    assert_eq!(sim.live(), 2);
    let b = sim.balance();
    assert_eq!((b.merged.drops, b.split.drops), (1, 0));
    assert!(b.is_balanced(), "{b:?}");
    let (p, v, q, d) = drop_state(&sim, &pos, 0);
    assert_eq!(q, 3);
    assert_eq!(sim.drops().id[0], 0, "the lower id survives");
    let want_v = (va + 2.0 * vb) / 3.0;
    assert!(v.distance(want_v) < 1e-5, "momentum: {v} vs {want_v}");
    let want_p = (pa + 2.0 * pb) / 3.0;
    assert!(p.distance(want_p) < 1e-5, "centre of mass: {p} vs {want_p}");
    let want_d = (2.0f32.powi(3) * 2.0).cbrt();
    assert!((d - want_d).abs() <= 0.01 * want_d, "two 2 mm drops make a {want_d} mm one: {d}");
    assert_eq!(drop_state(&sim, &pos, 1).2, 1);
}

#[test]
fn drops_apart_or_in_different_phases_do_not_merge_and_merging_is_off_by_default() {
    let map = HeightMap::flat(33, 33, 0.0).unwrap();
    for merge in [None, Some(Merge::default())] {
        let mut sim = sim_on(&map, merge, 2.0);
        let mut pos = sim.new_positions();
        sim.place_drop(&mut pos, [10.0, 0.0, 10.0], [0.0; 3], true, 1).unwrap();
        sim.place_drop(&mut pos, [10.0, 0.015, 10.0], [0.0; 3], false, 1).unwrap(); // in the air, just above
        sim.place_drop(&mut pos, [10.05, 0.0, 10.0], [0.0; 3], true, 1).unwrap(); // 5 cm away
        sim.step(&mut pos, 1e-4).unwrap();
        assert_eq!(sim.live(), 3, "{merge:?}");
        assert_eq!(sim.balance().merged.drops, 0);
    }
    // With merging off, touching drops pass through each other.
    let mut sim = sim_on(&map, None, 2.0);
    let mut pos = sim.new_positions();
    sim.place_drop(&mut pos, [10.0, 0.0, 10.0], [0.0; 3], true, 1).unwrap();
    sim.place_drop(&mut pos, [10.005, 0.0, 10.0], [0.0; 3], true, 1).unwrap();
    sim.step(&mut pos, 1e-4).unwrap();
    assert_eq!(sim.live(), 2);
}

#[test]
fn drops_on_the_ground_merge_onto_the_surface_and_chains_resolve_by_ascending_ids() {
    let data = (0..33 * 33).map(|k| 0.1 * (k % 33) as f32 + 0.05 * (k / 33) as f32).collect();
    let map = HeightMap::new(33, 33, data, 1.0).unwrap();
    let mut sim = sim_on(&map, Some(Merge::default()), 2.0);
    let mut pos = sim.new_positions();
    // A chain of three: 0–1 and 1–2 touch, 0–2 do not. 0 and 1 merge first (lowest ids); 2 waits a substep.
    for k in 0..3 {
        sim.place_drop(&mut pos, [10.0 + 0.012 * k as f32, 0.0, 10.0], [0.0; 3], true, 1).unwrap();
    }
    sim.step(&mut pos, 1e-4).unwrap();
    assert_eq!(sim.live(), 2);
    let (p, _, q, _) = drop_state(&sim, &pos, 0);
    assert_eq!(q, 2);
    let f = terrain::facet::facet_at(&map, p.x, p.z).unwrap();
    assert!((p.y - f.height(&map, p.x, p.z)).abs() < 1e-5, "on the surface");
    sim.step(&mut pos, 1e-4).unwrap();
    assert_eq!(sim.live(), 1, "the merged drop (radius 1.26 cm) now reaches the third");
    assert_eq!(sim.drops().quanta[0], 3);
    assert!(sim.balance().is_balanced());
}

#[test]
fn a_merge_past_the_quanta_cap_does_not_happen() {
    let map = HeightMap::flat(33, 33, 0.0).unwrap();
    let mut sim = sim_on(&map, Some(Merge { max_quanta: 5, ..Merge::default() }), 2.0);
    let mut pos = sim.new_positions();
    sim.place_drop(&mut pos, [10.0, 0.0, 10.0], [0.0; 3], true, 3).unwrap();
    sim.place_drop(&mut pos, [10.01, 0.0, 10.0], [0.0; 3], true, 3).unwrap();
    sim.step(&mut pos, 1e-4).unwrap();
    assert_eq!(sim.live(), 2);
}

#[test]
fn a_falling_drop_above_the_largest_diameter_breaks_in_two() {
    let map = HeightMap::flat(33, 33, 0.0).unwrap();
    let mut sim = sim_on(&map, Some(Merge::default()), 5.0);
    let mut pos = sim.new_positions();
    // Two 5 mm drops of 2 quanta: together 6.3 mm, above 6 mm: merged, then broken into two of 2 quanta.
    sim.place_drop(&mut pos, [10.0, 20.0, 10.0], [0.0, -5.0, 0.0], false, 2).unwrap();
    sim.place_drop(&mut pos, [10.02, 20.0, 10.0], [0.0, -5.0, 0.0], false, 2).unwrap();
    sim.step(&mut pos, 1e-4).unwrap();
    let b = *sim.balance();
    assert_eq!((b.merged.drops, b.split.drops), (1, 1), "{b:?}");
    assert!(b.is_balanced());
    assert_eq!(sim.live(), 2);
    let (p0, v0, q0, d0) = drop_state(&sim, &pos, 0);
    let (p1, v1, q1, d1) = drop_state(&sim, &pos, 1);
    assert_eq!((q0, q1), (2, 2));
    assert!(v0.distance(v1) < 1e-6, "both keep the merged velocity");
    assert!((d0 - 5.0).abs() < 0.06 && (d1 - 5.0).abs() < 0.06, "{d0} {d1}");
    let r = merge::contact_radius(2, QUANTUM);
    assert!(p0.distance(p1) > 2.0 * r, "side by side, not overlapping");
    // Drops of 1 quantum cannot break.
    let mut sim = sim_on(&map, Some(Merge { max_diameter_mm: 1.0, ..Merge::default() }), 2.0);
    let mut pos = sim.new_positions();
    sim.place_drop(&mut pos, [10.0, 20.0, 10.0], [0.0, -5.0, 0.0], false, 1).unwrap();
    sim.step(&mut pos, 1e-4).unwrap();
    assert_eq!(sim.live(), 1);
}

/// A 2 mm drop of `q` quanta hitting flat ground at 6.5 m/s (We ≈ 1160) with 1 m/s along it.
fn impact(merge: Option<Merge>, q: u16) -> (Simulation, Vec<f32>) {
    let map = HeightMap::flat(33, 33, 0.0).unwrap();
    let mut sim = sim_on(&map, merge, 2.0);
    let mut pos = sim.new_positions();
    sim.place_drop(&mut pos, [10.0, 0.02, 10.0], [1.0, -6.5, 0.0], false, q).unwrap();
    sim.step(&mut pos, 1.0 / 120.0).unwrap();
    (sim, pos)
}

#[test]
fn a_hard_impact_splashes_into_drops_around_it_with_the_parents_mean_velocity() {
    let (alone, apos) = impact(None, 7);
    assert_eq!(alone.live(), 1);
    let (p, v, _, _) = drop_state(&alone, &apos, 0);
    assert_eq!(alone.drops().phase[0], Phase::Ground);

    let (sim, pos) = impact(Some(Merge::default()), 7);
    assert_eq!(sim.live(), 4, "k = min(q, k_max) = 4");
    let b = sim.balance();
    assert_eq!(b.split.drops, 3);
    assert!(b.is_balanced(), "{b:?}");
    let drops: Vec<_> = (0..4).map(|i| drop_state(&sim, &pos, i)).collect();
    let mut quanta: Vec<u16> = drops.iter().map(|d| d.2).collect();
    quanta.sort();
    assert_eq!(quanta, vec![1, 2, 2, 2], "an integer partition of 7");
    let mean_v = drops.iter().map(|d| d.1 * d.2 as f32).sum::<Vec3>() / 7.0;
    assert!(mean_v.distance(v) < 1e-4, "mean velocity {mean_v} vs the parent's {v}");
    let mean_p = drops.iter().map(|d| d.0 * d.2 as f32).sum::<Vec3>() / 7.0;
    assert!(mean_p.distance(p) < 0.02, "around the parent");
    for (i, a) in drops.iter().enumerate() {
        assert_eq!(a.0.y, 0.0, "on the ground");
        assert!(a.1.distance(v) > 0.5, "thrown off at a fraction of the impact speed");
        for c in &drops[i + 1..] {
            let reach = merge::contact_radius(a.2, QUANTUM) + merge::contact_radius(c.2, QUANTUM);
            assert!(a.0.distance(c.0) > reach, "placed without overlap");
        }
        let want = 2.0 * (a.2 as f32 / 7.0).cbrt();
        assert!((a.3 - want).abs() <= 0.011 * want, "diameter {} for {} quanta", a.3, a.2);
    }

    // Below the critical Weber number, or with one quantum, it does not splash.
    let (sim, _) = impact(Some(Merge { weber_critical: 2000.0, ..Merge::default() }), 7);
    assert_eq!(sim.live(), 1);
    let (sim, _) = impact(Some(Merge::default()), 1);
    assert_eq!(sim.live(), 1);
    let (sim, _) = impact(Some(Merge::default()), 2);
    assert_eq!(sim.live(), 2);
}

#[test]
fn impossible_merge_parameters_are_refused() {
    let map = HeightMap::flat(9, 9, 0.0).unwrap();
    for bad in [
        Merge { weber_critical: 0.0, ..Merge::default() },
        Merge { weber_critical: -1.0, ..Merge::default() },
        Merge { weber_critical: f32::NAN, ..Merge::default() },
        Merge { max_quanta: 0, ..Merge::default() },
        Merge { max_children: 0, ..Merge::default() },
        Merge { max_children: 17, ..Merge::default() },
        Merge { max_diameter_mm: 0.0, ..Merge::default() },
        Merge { splash_speed: 1.5, ..Merge::default() },
    ] {
        let params = WaterParams { merge: Some(bad), ..WaterParams::default() };
        assert!(matches!(Simulation::new(&map, params), Err(WaterError::InvalidParameter { .. })), "{bad:?}");
    }
}

fn storm(threads: usize) -> (u64, Balance) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let map =
            terrain::generate(&terrain::FractalParams { amplitude: 8.0, ..terrain::FractalParams::new(5, 3) }).unwrap();
        let params = WaterParams {
            capacity: 20_000,
            seed: 9,
            quantum: 2e-6,
            merge: Some(Merge { weber_critical: 300.0, ..Merge::default() }),
            evaporation: 1e-4,
            infiltration: 1e-3,
            ..WaterParams::default()
        };
        let mut sim = Simulation::new(&map, params).unwrap();
        sim.add_emitter(Emitter::Rain(RainEmitter {
            schedule: Schedule::Rate(Intensity::DropsPerSecond(12_000.0)),
            diameter: Diameter::MarshallPalmer { rate_mm_h: 40.0 },
            quanta: 3,
            start: StartHeight::AboveTerrain(3.0),
            ..RainEmitter::default()
        }))
        .unwrap();
        let mut pos = sim.new_positions();
        for k in 0..120 {
            sim.step(&mut pos, if k % 5 == 0 { 0.05 } else { 1.0 / 60.0 }).unwrap();
            assert!(sim.balance().is_balanced(), "step {k}: {:?}", sim.balance());
        }
        (sim.state_hash(&pos), *sim.balance())
    })
}

#[test]
fn a_storm_with_merging_and_losses_is_balanced_and_the_same_on_1_2_and_3_threads() {
    let (one, b) = storm(1);
    assert!(b.merged.drops > 0 && b.split.drops > 0, "the storm merges and splits: {b:?}");
    assert!(b.evaporated.quanta > 0 && b.infiltrated.quanta > 0, "and loses water: {b:?}");
    assert_eq!(storm(2).0, one);
    assert_eq!(storm(3).0, one);
}

#[test]
fn the_cli_merges_and_refuses_a_bad_weber_number() {
    let dir = std::env::temp_dir().join(format!("water-merge-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let map = dir.join("map.npy");
    let m = terrain::generate(&terrain::FractalParams::new(5, 2)).unwrap();
    terrain::io::save(&m, &map).unwrap();
    let exe = env!("CARGO_BIN_EXE_water");
    let out = std::process::Command::new(exe)
        .args(["rain", map.to_str().unwrap(), "--seconds", "2", "--drops-per-second", "5000", "--quantum", "1e-6"])
        .args(["--quanta", "3", "--merge"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text} {}", String::from_utf8_lossy(&out.stderr));
    let last = text.lines().last().unwrap();
    assert!(last.contains("balanced=true") && last.contains(" merged=") && last.contains(" split="), "{last}");
    let out = std::process::Command::new(exe)
        .args(["rain", map.to_str().unwrap(), "--merge", "--weber-critical", "0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).ok();
}
