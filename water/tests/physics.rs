//! Closed forms: the inclined plane at several angles, µ and dt; static friction; Table 4.2's ordering.

use water::scenario::{closed_form_exit, plane_map, simulate_exit, table42, table42_ordering_holds};
use water::*;

#[test]
fn one_way_slope_times_match_the_closed_form_at_any_dt() {
    // The reference: α = 30°, µ = 0.1, D = 10 m → 2.3863 s, exit speed 8.381 m/s.
    let map = plane_map(30.0, 0.0, 13, 9).unwrap();
    for dt in [1.0 / 60.0, 1.0 / 30.0, 0.1] {
        let params = WaterParams { friction: 0.1, ..WaterParams::default() };
        let (t, v) = simulate_exit(&map, &params, 10.0, 4.0, None, dt, 10.0).unwrap().unwrap();
        assert!((t - 2.3863).abs() < 1e-3, "dt {dt}: {t}");
        // The exit speed: 8.381 m/s horizontally, 9.678 m/s along the slope (the event's speed).
        let horizontal = v * 30f32.to_radians().cos();
        assert!((horizontal - 8.381).abs() < 2e-3 && (v - 9.678).abs() < 2e-3, "dt {dt}: {v}");
    }
    for (alpha, mu) in [(15.0, 0.1), (25.0, 0.3), (40.0, 0.5), (60.0, 0.9)] {
        let map = plane_map(alpha, 0.0, 23, 9).unwrap();
        let expect = closed_form_exit(RunoffModel::Plane, alpha, 0.0, mu, 9.81, 20.0).unwrap();
        for dt in [1.0 / 60.0, 0.1] {
            let params = WaterParams { friction: mu as f32, ..WaterParams::default() };
            let (t, _) = simulate_exit(&map, &params, 20.0, 4.0, None, dt, 60.0).unwrap().unwrap();
            assert!((t - expect).abs() < 1e-3, "{alpha}° µ {mu} dt {dt}: {t} vs {expect}");
        }
    }
}

#[test]
fn static_friction_holds_a_drop() {
    // tan 20° = 0.364 ≤ µ = 0.5: it never moves.
    let map = plane_map(20.0, 0.0, 13, 9).unwrap();
    for model in [RunoffModel::Plane, RunoffModel::ThesisPerAxis] {
        let params = WaterParams { friction: 0.5, runoff: model, settle_time: 60.0, ..WaterParams::default() };
        assert_eq!(simulate_exit(&map, &params, 10.0, 4.0, None, 0.1, 20.0).unwrap(), None);
    }
    assert!(closed_form_exit(RunoffModel::Plane, 20.0, 0.0, 0.5, 9.81, 10.0).is_none());
}

#[test]
fn two_way_plane_matches_both_closed_forms() {
    let map = plane_map(30.0, 45.0, 33, 257).unwrap();
    for model in [RunoffModel::Plane, RunoffModel::ThesisPerAxis] {
        for mu in [0.1, 0.25, 0.5] {
            let expect = closed_form_exit(model, 30.0, 45.0, mu, 9.81, 30.5).unwrap();
            let params = WaterParams { friction: mu as f32, runoff: model, ..WaterParams::default() };
            for dt in [1.0 / 60.0, 0.1] {
                let (t, _) = simulate_exit(&map, &params, 30.5, 200.0, None, dt, 60.0).unwrap().unwrap();
                assert!((t - expect).abs() < 1e-3, "{model:?} µ {mu} dt {dt}: {t} vs {expect}");
            }
        }
    }
}

#[test]
fn table_4_2_ordering_holds_in_both_models() {
    let rows = table42(1.0 / 60.0, None).unwrap();
    assert_eq!(rows.len(), 12);
    assert!(table42_ordering_holds(&rows), "{rows:#?}");
    for r in &rows {
        assert!((r.simulated.unwrap() - r.closed_form.unwrap()).abs() < 1e-3, "{r:?}");
    }
    let dropped = table42(1.0 / 60.0, Some(10.0)).unwrap();
    assert!(table42_ordering_holds(&dropped), "{dropped:#?}");
}

#[test]
fn a_falling_drop_reaches_terminal_velocity_and_lands() {
    let map = terrain::HeightMap::flat(17, 17, 0.0).unwrap();
    let mut sim = Simulation::new(&map, WaterParams { capacity: 1, ..WaterParams::default() }).unwrap();
    let mut pos = sim.new_positions();
    sim.place_drop(&mut pos, [8.0, 100.0, 8.0], [0.0; 3], false, 1).unwrap();
    let mut landed = None;
    for k in 0..1200 {
        sim.step(&mut pos, 1.0 / 60.0).unwrap();
        if let Some(e) = sim.events().iter().find(|e| e.kind == EventKind::Contact) {
            landed = Some((k, *e));
            break;
        }
    }
    let (_, e) = landed.expect("lands");
    // Fallen 100 m: t solves (v_t²/g) ln cosh(g t / v_t) = 100.
    let (vt, g) = (6.548f64, 9.81f64);
    let t = vt / g * ((100.0 * g / (vt * vt)).exp().acosh());
    assert!((e.time - t).abs() < 2e-3, "{} vs {t}", e.time);
    assert!((e.speed as f64 - vt).abs() < 1e-3);
    assert_eq!(e.position[1], 0.0);
}
