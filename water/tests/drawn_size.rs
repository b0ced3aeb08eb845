//! Drawing by volume (`WaterLook::size_by_volume`, issue "Water II" §9): each drop's drawn scale, a generic vertex
//! attribute of the scene's PointArray written with the positions, is `∛q` — merged drops are drawn larger
//! by the radius law, `D = ∛(D_a³ + D_b³)` — and the sprite reads it; off, the sprite ignores it.

use scenegraph::*;
use water::scene::{WaterLook, WaterScene};
use water::*;

/// Rain of big parcels that merge on a flat map, drawn by `look`.
fn merging_scene(look: &WaterLook) -> (VirtualUniverse, WaterScene) {
    let map = terrain::HeightMap::flat(17, 17, 0.0).unwrap();
    let params = WaterParams {
        capacity: 4000,
        quantum: 1e-5,
        merge: Some(Merge { max_quanta: 64, ..Merge::default() }),
        lakes: false,
        ..WaterParams::default()
    };
    let mut sim = Simulation::new(&map, params).unwrap();
    sim.add_emitter(Emitter::Rain(RainEmitter {
        schedule: Schedule::Rate(Intensity::DropsPerSecond(3000.0)),
        region: Some(Region { x0: 7.0, z0: 7.0, x1: 9.0, z1: 9.0 }),
        start: StartHeight::AboveTerrain(2.0),
        quanta: 2,
        ..RainEmitter::default()
    }))
    .unwrap();
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let water = WaterScene::build(&mut u, sim, look).unwrap();
    u.add_child(root, water.branch).unwrap();
    let vp = u.new_view_platform(ViewPlatform::default()).unwrap();
    u.add_child(root, vp).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    (u, water)
}

#[test]
fn merged_drops_are_drawn_by_the_cube_root_of_their_water() {
    let (mut u, water) = merging_scene(&WaterLook::default());
    for frame in 0..=90 {
        u.tick(frame * 1000 / 60, &[]).unwrap();
    }
    let run = water.run.borrow();
    let d = run.sim.drops();
    let g = u.geometry(water.geometry).unwrap();
    let scales = g.data().vertex_attrs(0).expect("the scale attribute");
    let mut grown = 0;
    for (i, (&q, &s)) in d.quanta.iter().zip(scales).enumerate() {
        // The size is a one-quantum drop's; these were emitted with 2.
        let want = (q as f32).cbrt();
        assert!((s - want).abs() < 1e-5, "drop {i}: {q} quanta drawn at {s}");
        grown += (q >= 4) as usize;
    }
    assert!(run.sim.balance().merged.drops > 0 && grown > 0, "some drops merged: {:?}", run.sim.balance());
    // Two equal drops make one ∛2 as wide: the radius law.
    assert!((water::merge::merged_diameter(2.0, 2.0) / 2.0 - 2f32.cbrt()).abs() < 1e-5);
    let app = u.appearance(water.appearance).unwrap();
    assert_eq!(app.point.and_then(|p| p.sprite).and_then(|s| s.scale_attr), Some(0), "the sprite reads attribute 0");
}

#[test]
fn off_the_sprite_ignores_the_scales_and_on_again_they_are_all_written() {
    let off = WaterLook { size_by_volume: false, ..WaterLook::default() };
    let (mut u, water) = merging_scene(&off);
    for frame in 0..=60 {
        u.tick(frame * 1000 / 60, &[]).unwrap();
    }
    let app = u.appearance(water.appearance).unwrap();
    assert_eq!(app.point.and_then(|p| p.sprite).and_then(|s| s.scale_attr), None);
    let untouched = u.geometry(water.geometry).unwrap().data().vertex_attrs(0).unwrap().iter().all(|s| *s == 1.0);
    assert!(untouched, "not written while off");
    water.set_look(&mut u, &WaterLook::default()).unwrap();
    let run = water.run.borrow();
    let d = run.sim.drops();
    let scales = u.geometry(water.geometry).unwrap().data().vertex_attrs(0).unwrap().to_vec();
    assert!((0..d.len()).all(|i| (scales[i] - (d.quanta[i] as f32).cbrt()).abs() < 1e-5));
}
