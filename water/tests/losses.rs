//! Evaporation from the lakes and infiltration of flowing drops: whole quanta with carried fractions, at the rates
//! asked, counted in the balance, which holds at every step.

use terrain::HeightMap;
use water::*;

/// A 21 × 21 bowl of 1 m cells: `z = ((x − 10)² + (z − 10)²) / 20` with a high rim.
fn bowl() -> HeightMap {
    let n = 21;
    let data = (0..n * n)
        .map(|k| {
            let (x, z) = ((k % n) as f32 - 10.0, (k / n) as f32 - 10.0);
            if k % n == 0 || k / n == 0 || k % n == n - 1 || k / n == n - 1 { 50.0 } else { (x * x + z * z) / 20.0 }
        })
        .collect();
    HeightMap::new(n, n, data, 1.0).unwrap()
}

#[test]
fn a_lake_evaporates_at_the_rate_over_its_area() {
    let map = bowl();
    let quantum = 1e-4;
    let e = 1e-4; // m/s
    let params = WaterParams { capacity: 100, quantum, evaporation: e as f32, ..WaterParams::default() };
    let mut sim = Simulation::new(&map, params).unwrap();
    let pit = sim.lakes().unwrap().tree().basin(10 * 21 + 10).unwrap();
    sim.pour(pit, 200_000).unwrap(); // 20 m³
    let mut pos = sim.new_positions();
    sim.step(&mut pos, 1e-3).unwrap();
    let lake = sim.lakes().unwrap().lakes()[0];
    let (level0, area0) = (lake.level, lake.area);
    let mut expected = 0.0;
    for _ in 0..600 {
        let area = sim.lakes().unwrap().lakes()[0].area;
        sim.step(&mut pos, 0.1).unwrap();
        expected += e * area * 0.1 / quantum;
        assert!(sim.balance().is_balanced(), "{:?}", sim.balance());
    }
    let b = sim.balance();
    let got = b.evaporated.quanta as f64;
    assert!((got - expected).abs() <= 1.0 + 1e-9 * expected, "evaporated {got} quanta, expected {expected:.3}");
    assert!(got > 1000.0, "{got}");
    let lake = sim.lakes().unwrap().lakes()[0];
    assert!(lake.level < level0 && lake.area <= area0, "the lake lowered: {level0} → {}", lake.level);
    assert_eq!(b.emitted.quanta, 200_000, "poured water counts as emitted");
    assert_eq!(b.in_lakes.quanta + b.evaporated.quanta + b.off_map.quanta, 200_000);
}

#[test]
fn evaporation_splits_a_merged_lake_and_dries_it_exactly() {
    // Two pits under one saddle: poured full and merged, then dried completely.
    let mut data = vec![9.0f32; 7 * 3];
    data[7..14].copy_from_slice(&[9.0, 1.0, 3.0, 2.0, 9.0, 9.0, 9.0]);
    let map = HeightMap::new(7, 3, data, 1.0).unwrap();
    let params = WaterParams { capacity: 10, quantum: 1.0 / 16.0, evaporation: 0.01, ..WaterParams::default() };
    let mut sim = Simulation::new(&map, params).unwrap();
    let a = sim.lakes().unwrap().tree().basin(8).unwrap();
    sim.pour(a, 64).unwrap();
    let mut pos = sim.new_positions();
    sim.step(&mut pos, 1e-3).unwrap();
    assert_eq!(sim.lakes().unwrap().lakes().len(), 1);
    let mut saw_two = false;
    for _ in 0..20_000 {
        sim.step(&mut pos, 0.5).unwrap();
        assert!(sim.balance().is_balanced());
        saw_two |= sim.lakes().unwrap().lakes().len() == 2;
        if sim.balance().in_lakes.quanta == 0 {
            break;
        }
    }
    assert!(saw_two, "the merged lake split in two on its way down");
    let b = sim.balance();
    assert_eq!((b.in_lakes.quanta, b.evaporated.quanta), (0, 64 - b.off_map.quanta));
    assert!(sim.lakes().unwrap().lakes().is_empty());
}

/// One drop of `q` quanta sliding down a 30° plane of 200 m.
fn slide(q: u16, infiltration: f32, quantum: f64) -> (Simulation, Vec<f32>) {
    let n = 201;
    let data = (0..n * n).map(|k| 0.577 * (n - 1 - k % n) as f32).collect();
    let map = HeightMap::new(n, n, data, 1.0).unwrap();
    let params = WaterParams { capacity: 10, quantum, infiltration, lakes: false, ..WaterParams::default() };
    let mut sim = Simulation::new(&map, params).unwrap();
    let mut pos = sim.new_positions();
    sim.place_drop(&mut pos, [20.0, 0.0, 100.0], [0.0; 3], true, q).unwrap();
    (sim, pos)
}

#[test]
fn flowing_drops_soak_in_at_the_rate_over_their_footprint() {
    let quantum = 1e-6;
    let f: f32 = 2e-3; // m/s
    let (mut sim, mut pos) = slide(400, f, quantum);
    let mut expected = 0.0;
    for _ in 0..120 {
        if sim.live() == 0 {
            break;
        }
        let r = merge::contact_radius(sim.drops().quanta[0], quantum) as f64;
        sim.step(&mut pos, 1.0 / 60.0).unwrap();
        expected += f as f64 * std::f64::consts::PI * r * r * (1.0 / 60.0) / quantum;
        assert!(sim.balance().is_balanced(), "{:?}", sim.balance());
    }
    let b = sim.balance();
    let got = b.infiltrated.quanta as f64;
    // The footprint shrinks as the drop loses water, within one step's change.
    assert!((got - expected).abs() <= 0.02 * expected + 1.0, "soaked {got} quanta, expected {expected:.2}");
    assert!(got > 20.0 && b.on_ground.quanta == 400 - b.infiltrated.quanta, "{b:?}");

    // A small drop soaks in whole and is gone, counted.
    let (mut sim, mut pos) = slide(3, 0.05, quantum);
    for _ in 0..600 {
        sim.step(&mut pos, 1.0 / 60.0).unwrap();
        assert!(sim.balance().is_balanced());
    }
    let b = sim.balance();
    assert_eq!((sim.live(), b.infiltrated.drops, b.infiltrated.quanta), (0, 1, 3), "{b:?}");

    // Off by default: nothing soaks in.
    let (mut sim, mut pos) = slide(400, 0.0, quantum);
    for _ in 0..60 {
        sim.step(&mut pos, 1.0 / 60.0).unwrap();
    }
    assert_eq!(sim.balance().infiltrated, Counter::default());
}

#[test]
fn negative_or_non_finite_rates_are_refused() {
    let map = bowl();
    for (e, f) in [(-1e-6, 0.0), (0.0, -1.0), (f32::NAN, 0.0), (0.0, f32::INFINITY), (2.0, 0.0)] {
        let params = WaterParams { evaporation: e, infiltration: f, ..WaterParams::default() };
        assert!(matches!(Simulation::new(&map, params), Err(WaterError::InvalidParameter { .. })), "{e} {f}");
    }
    let dir = std::env::temp_dir().join(format!("water-losses-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("bowl.npy");
    terrain::io::save(&map, &p).unwrap();
    let exe = env!("CARGO_BIN_EXE_water");
    let out = std::process::Command::new(exe).args(["rain", p.to_str().unwrap(), "--evaporation", "-1"]).output();
    assert_eq!(out.unwrap().status.code(), Some(2));
    let out = std::process::Command::new(exe)
        .args(["rain", p.to_str().unwrap(), "--seconds", "3", "--drops-per-second", "2000", "--quantum", "1e-5"])
        .args(["--evaporation", "1e-4", "--infiltration", "1e-3"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap_or("");
    assert!(out.status.success() && last.contains("balanced=true"), "{text}");
    assert!(last.contains(" evaporated_q=") && last.contains(" infiltrated_q="), "{last}");
    std::fs::remove_dir_all(&dir).ok();
}
