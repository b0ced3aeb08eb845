//! Terrain following: drops over vertices, edge midpoints and diagonals land (no miss); contact points equal the
//! terrain's own ray cast; nodata is off the map.

use glam::Vec3;
use terrain::{FractalParams, HeightMap, generate};
use water::*;

fn map() -> HeightMap {
    generate(&FractalParams { roughness: 0.55, amplitude: 8.0, ..FractalParams::new(5, 11) }).unwrap()
}

#[test]
fn drops_over_vertices_edges_and_diagonals_all_land_on_the_surface() {
    let m = map();
    let n = m.width();
    let c = m.cell_size();
    // Every vertex, edge midpoint and cell centre (the diagonal's midpoint), the far borders included.
    let mut spots = Vec::new();
    for i in 0..(2 * n - 1) {
        for j in 0..(2 * n - 1) {
            spots.push((i as f32 * 0.5 * c, j as f32 * 0.5 * c));
        }
    }
    let params = WaterParams { capacity: spots.len(), settle_time: 60.0, ..WaterParams::default() };
    let mut sim = Simulation::new(&m, params).unwrap();
    let mut pos = sim.new_positions();
    for &(x, z) in &spots {
        sim.place_drop(&mut pos, [x, 12.0, z], [0.0; 3], false, 1).unwrap();
    }
    let mut contacts = std::collections::HashMap::new();
    for _ in 0..600 {
        sim.step(&mut pos, 1.0 / 60.0).unwrap();
        for e in sim.events().iter().filter(|e| e.kind == EventKind::Contact) {
            contacts.insert(e.id, e.position);
        }
        if sim.balance().in_air.drops == 0 {
            break;
        }
    }
    assert_eq!(contacts.len(), spots.len(), "every drop lands: 0 misses");
    for (id, p) in contacts {
        let (x, z) = spots[id as usize];
        assert_eq!((p[0], p[2]), (x, z), "straight down in still air: drop {id}");
        let s = terrain::grid::surface_at(&m, x, z).unwrap();
        assert!((p[1] - s.height).abs() < 1e-4, "({x}, {z}): {} vs {}", p[1], s.height);
    }
}

#[test]
fn contact_points_equal_the_grid_ray_cast_in_wind() {
    let m = map();
    let wind = Wind { velocity: [7.0, -4.0], ..Wind::default() };
    let params = WaterParams { capacity: 2000, wind, settle_time: 60.0, ..WaterParams::default() };
    let mut sim = Simulation::new(&m, params).unwrap();
    sim.add_emitter(Emitter::Rain(RainEmitter {
        schedule: Schedule::Finite { drops: 2000, seconds: 1.0 },
        start: StartHeight::AboveTerrain(5.0),
        ..RainEmitter::default()
    }))
    .unwrap();
    let mut pos = sim.new_positions();
    let mut before: std::collections::HashMap<u32, Vec3> = Default::default();
    let mut checked = 0;
    for _ in 0..240 {
        // Each drop's position before the step, by id.
        before.clear();
        for i in 0..sim.live() {
            if sim.drops().phase[i] == Phase::Air {
                before.insert(sim.drops().id[i], Vec3::from_slice(&pos[3 * i..3 * i + 3]));
            }
        }
        sim.step(&mut pos, 1.0 / 60.0).unwrap();
        for e in sim.events().iter().filter(|e| e.kind == EventKind::Contact) {
            let Some(p0) = before.get(&e.id) else { continue };
            let hit = Vec3::from(e.position);
            // The drop's path in the step passes through the contact: cast from its start towards it.
            let dir = (hit - *p0).normalize();
            let (_, q) = terrain::grid::raycast(&m, *p0, dir).expect("the ray cast finds the surface too");
            assert!(q.distance(hit) < 1e-3, "{p0} → {hit}: ray cast {q}");
            checked += 1;
        }
    }
    assert!(checked > 1000, "{checked}");
}

#[test]
fn nodata_is_off_the_map() {
    let mut mask = vec![false; 9 * 9];
    for z in 0..9 {
        for x in 0..4 {
            mask[z * 9 + x] = true;
        }
    }
    let m = HeightMap::flat(9, 9, 0.0).unwrap().with_nodata(mask).unwrap();
    let params = WaterParams { capacity: 1000, ..WaterParams::default() };
    let mut sim = Simulation::new(&m, params).unwrap();
    sim.add_emitter(Emitter::Rain(RainEmitter {
        schedule: Schedule::Finite { drops: 1000, seconds: 0.5 },
        start: StartHeight::AboveTerrain(2.0),
        ..RainEmitter::default()
    }))
    .unwrap();
    let mut pos = sim.new_positions();
    for _ in 0..120 {
        sim.step(&mut pos, 1.0 / 60.0).unwrap();
    }
    let b = sim.balance();
    assert!(b.is_balanced());
    // Columns 0..=3 are nodata: every triangle of cells 0..=3 touches one, so x < 4 is off the map.
    let off = b.off_map.drops as f64 / 1000.0;
    assert!((off - 0.5).abs() < 0.06, "{off}");
    for i in 0..sim.live() {
        assert!(pos[3 * i] >= 4.0, "a drop over nodata: {}", pos[3 * i]);
    }
}

#[test]
fn a_flat_map_settles_everything_in_its_one_plateau_pit() {
    let m = HeightMap::flat(9, 9, 1.0).unwrap();
    for lakes in [false, true] {
        let params = WaterParams { capacity: 500, lakes, ..WaterParams::default() };
        let mut sim = Simulation::new(&m, params).unwrap();
        sim.add_emitter(Emitter::Rain(RainEmitter {
            schedule: Schedule::Finite { drops: 500, seconds: 0.5 },
            start: StartHeight::AboveTerrain(1.0),
            ..RainEmitter::default()
        }))
        .unwrap();
        let mut pos = sim.new_positions();
        for _ in 0..200 {
            sim.step(&mut pos, 1.0 / 60.0).unwrap();
        }
        assert_eq!(sim.pits().len(), 1);
        let b = sim.balance();
        assert!(b.is_balanced());
        if lakes {
            // The plateau's lake has no room: its water spills off the map at once.
            assert_eq!((b.in_lakes.drops, b.in_lakes.quanta, b.off_map.quanta), (500, 0, 500));
        } else {
            assert_eq!(b.settled.drops, 500);
            assert_eq!(sim.pits().quanta[0], 500);
        }
    }
}

/// A sink of the mesh that is no regional minimum — a vertex below the six it shares triangles with, above a
/// diagonal neighbour across a cell's other diagonal — holds every drop that reaches it: they settle there into
/// its basin's pit (the lower neighbour's), where before they went round and round the vertex for ever.
#[test]
fn a_sink_of_the_mesh_settles_the_drops_it_holds_into_its_basins_pit() {
    let w = 9;
    let mut data: Vec<f32> = (0..w * w)
        .map(|i| {
            let (x, y) = ((i % w) as f32 - 4.0, (i / w) as f32 - 4.0);
            x * x + y * y
        })
        .collect();
    // (5, 3) is a diagonal neighbour of (4, 4) on no shared triangle (the cells' diagonals run from (x, y) to
    // (x + 1, y + 1)): lower than (4, 4), it is the basin's minimum; (4, 4) stays below its six mesh neighbours.
    data[3 * w + 5] = -1.0;
    let map = HeightMap::new(w, w, data, 1.0).unwrap();
    for lakes in [false, true] {
        let params = WaterParams { capacity: 8, lakes, ..WaterParams::default() };
        let mut sim = Simulation::new(&map, params).unwrap();
        let pit = sim.pits().basin_at(4.0, 4.0).unwrap();
        assert_eq!(sim.pits().basin_at(5.0, 3.0), Some(pit), "(4, 4) drains to (5, 3)");
        let mut pos = sim.new_positions();
        for (x, z, vx, vz) in [(4.3, 4.6, 0.0, 0.0), (3.6, 4.2, 0.3, 0.0), (4.5, 4.1, 0.0, -0.2), (4.05, 3.5, 0.0, 0.0)]
        {
            sim.place_drop(&mut pos, [x, 0.0, z], [vx, 0.0, vz], true, 1).unwrap();
        }
        for _ in 0..180 {
            sim.step(&mut pos, 1.0 / 60.0).unwrap();
        }
        let b = sim.balance();
        assert!(b.is_balanced());
        assert_eq!(b.on_ground.drops, 0, "lakes {lakes}: every drop settled, none left circling the sink");
        if lakes {
            assert_eq!(b.in_lakes.quanta + b.off_map.quanta, 4);
        } else {
            assert_eq!((b.settled.drops, sim.pits().quanta[pit]), (4, 4));
        }
    }
}
