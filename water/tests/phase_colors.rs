//! Colouring by phase: the scene's by-reference colour array holds each live drop's phase colour after every
//! frame's steps, written in the same update as the positions; switching it on live writes every colour at once.

use glam::Vec3;
use scenegraph::*;
use water::scene::{PHASE_COLORS, WaterLook, WaterScene};
use water::*;

/// A plane tilted along x (drops run off it, so some are always on the ground) under rain.
fn rain_scene(look: &WaterLook, colorable: bool) -> (VirtualUniverse, WaterScene) {
    let n = 33;
    let data = (0..n * n).map(|k| 0.25 * (k % n) as f32).collect();
    let map = terrain::HeightMap::new(n, n, data, 1.0).unwrap();
    let mut sim = Simulation::new(&map, WaterParams { capacity: 3000, ..WaterParams::default() }).unwrap();
    sim.add_emitter(Emitter::Rain(RainEmitter { start: StartHeight::AboveTerrain(8.0), ..RainEmitter::default() }))
        .unwrap();
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let water = if colorable {
        WaterScene::build_with_phase_colors(&mut u, sim, look).unwrap()
    } else {
        WaterScene::build(&mut u, sim, look).unwrap()
    };
    u.add_child(root, water.branch).unwrap();
    let vp = u.new_view_platform(ViewPlatform::default()).unwrap();
    u.add_child(root, vp).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    (u, water)
}

/// Checks that every live drop's colour is its phase's; returns the drops per phase.
fn check_colors(u: &VirtualUniverse, water: &WaterScene, palette: &[Vec3; 3]) -> [usize; 3] {
    let run = water.run.borrow();
    let g = u.geometry(water.geometry).unwrap();
    let colors = g.data().colors().expect("a colour array");
    let mut counts = [0; 3];
    for (i, p) in run.sim.drops().phase.iter().enumerate() {
        assert_eq!(&colors[3 * i..3 * i + 3], &palette[*p as usize].to_array(), "drop {i} ({p:?})");
        counts[*p as usize] += 1;
    }
    counts
}

#[test]
fn the_colour_array_follows_the_phases_frame_by_frame() {
    let look = WaterLook { color_by_phase: true, ..WaterLook::default() };
    let (mut u, water) = rain_scene(&look, false);
    assert!(water.phase_colors);
    let mut seen = [0; 3];
    for frame in 0..=240 {
        u.tick(frame * 1000 / 60, &[]).unwrap();
        if frame % 20 == 0 {
            let c = check_colors(&u, &water, &PHASE_COLORS);
            for (s, c) in seen.iter_mut().zip(c) {
                *s = (*s).max(c);
            }
        }
    }
    assert!(water.run.borrow().steps >= 239);
    assert!(seen[Phase::Air as usize] > 100 && seen[Phase::Ground as usize] > 100, "both phases seen: {seen:?}");
}

#[test]
fn switching_colour_by_phase_on_live_writes_every_colour_and_a_new_palette_too() {
    let off = WaterLook::default();
    let (mut u, water) = rain_scene(&off, true);
    water.advance(&mut u, 3.0).unwrap();
    let g = u.geometry(water.geometry).unwrap();
    assert!(g.data().colors().unwrap().iter().all(|c| *c == 0.0), "off: the colours are not written");
    let before = g.version();
    let on = WaterLook { color_by_phase: true, ..off };
    water.set_look(&mut u, &on).unwrap();
    let g = u.geometry(water.geometry).unwrap();
    assert!(g.version() > before, "the colours are one by-reference update");
    let counts = check_colors(&u, &water, &PHASE_COLORS);
    assert!(counts[0] > 0 && counts[1] > 0, "{counts:?}");
    let mut palette = PHASE_COLORS;
    palette[Phase::Ground as usize] = Vec3::new(1.0, 0.0, 0.0);
    water.set_look(&mut u, &WaterLook { phase_colors: palette, ..on }).unwrap();
    check_colors(&u, &water, &palette);
    water.advance(&mut u, 0.5).unwrap();
    check_colors(&u, &water, &palette);
    let a = u.appearance(water.appearance).unwrap();
    assert!(!a.rendering.unwrap().ignore_vertex_colors);
    water.set_look(&mut u, &off).unwrap();
    assert!(u.appearance(water.appearance).unwrap().rendering.unwrap().ignore_vertex_colors, "off: colours ignored");
}

#[test]
fn colouring_by_phase_is_refused_where_it_cannot_be_drawn() {
    let (mut u, water) = rain_scene(&WaterLook::default(), false);
    assert!(!water.phase_colors);
    assert!(u.geometry(water.geometry).unwrap().data().colors().is_none(), "no colour array unless asked for");
    let on = WaterLook { color_by_phase: true, ..WaterLook::default() };
    assert!(matches!(water.set_look(&mut u, &on), Err(WaterError::InvalidParameter { name: "color_by_phase", .. })));
    let mut bad = PHASE_COLORS;
    bad[2] = Vec3::new(f32::NAN, 0.0, 0.0);
    let (mut u, water) = rain_scene(&WaterLook::default(), true);
    let e = water.set_look(&mut u, &WaterLook { color_by_phase: true, phase_colors: bad, ..WaterLook::default() });
    assert!(matches!(e, Err(WaterError::InvalidParameter { name: "phase_colors", .. })), "{e:?}");
    let e = scene::appearance_for(&WaterLook { color: Vec3::splat(2.0), ..WaterLook::default() });
    assert!(matches!(e, Err(WaterError::InvalidParameter { name: "color", .. })), "{e:?}");
}
