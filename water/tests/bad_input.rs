//! Every bad parameter is a typed error, never a panic; the CLI exits 2 with one line.

use std::process::Command;

use water::*;

fn map() -> terrain::HeightMap {
    terrain::HeightMap::flat(9, 9, 0.0).unwrap()
}

fn refused(p: WaterParams) -> bool {
    matches!(Simulation::new(&map(), p), Err(WaterError::InvalidParameter { .. }))
}

#[test]
fn parameters_out_of_range_are_refused() {
    let d = WaterParams::default;
    for p in [
        WaterParams { dt_max: 0.0, ..d() },
        WaterParams { dt_max: f32::NAN, ..d() },
        WaterParams { dt_max: 2.0, ..d() },
        WaterParams { friction: -0.1, ..d() },
        WaterParams { friction: f32::NAN, ..d() },
        WaterParams { gravity: 0.0, ..d() },
        WaterParams { gravity: -9.81, ..d() },
        WaterParams { capacity: 0, ..d() },
        WaterParams { capacity: (1 << 24) + 1, ..d() },
        WaterParams { quantum: 0.0, ..d() },
        WaterParams { quantum: f64::INFINITY, ..d() },
        WaterParams { restitution: 1.5, ..d() },
        WaterParams { wind: Wind { velocity: [f32::INFINITY, 0.0], ..Wind::default() }, ..d() },
        WaterParams { wind: Wind { gustiness: f32::NAN, ..Wind::default() }, ..d() },
        WaterParams { wind: Wind { gust_length: 0.0, ..Wind::default() }, ..d() },
        WaterParams { drag: DragLaw::Quadratic { cd: 0.0 }, ..d() },
        WaterParams { drag: DragLaw::Terminal { vt: -1.0 }, ..d() },
    ] {
        assert!(refused(p.clone()), "{p:?}");
    }
}

#[test]
fn emitters_and_steps_out_of_range_are_refused() {
    let mut sim = Simulation::new(&map(), WaterParams { capacity: 10, ..WaterParams::default() }).unwrap();
    let rain = |f: fn(&mut RainEmitter)| {
        let mut r = RainEmitter::default();
        f(&mut r);
        Emitter::Rain(r)
    };
    for e in [
        rain(|r| r.diameter = Diameter::Fixed(7.0)),
        rain(|r| r.diameter = Diameter::Fixed(0.3)),
        rain(|r| r.diameter = Diameter::Fixed(f32::NAN)),
        rain(|r| r.schedule = Schedule::Rate(Intensity::MmPerHour(-1.0))),
        rain(|r| r.schedule = Schedule::Rate(Intensity::DropsPerSecond(f32::NAN))),
        rain(|r| r.region = Some(Region { x0: 20.0, z0: 20.0, x1: 30.0, z1: 30.0 })),
        rain(|r| r.region = Some(Region { x0: 2.0, z0: 2.0, x1: 2.0, z1: 5.0 })),
        rain(|r| r.quanta = 0),
        rain(|r| r.start = StartHeight::AboveTerrain(f32::INFINITY)),
        rain(|r| r.schedule = Schedule::Finite { drops: 10, seconds: 0.0 }),
        Emitter::Point(PointSource {
            position: [f32::NAN, 0.0, 0.0],
            rate: 1.0,
            velocity: [0.0; 3],
            spread_deg: 0.0,
            diameter: 2.0,
            quanta: 1,
        }),
    ] {
        assert!(sim.add_emitter(e).is_err(), "{e:?}");
    }
    let mut pos = sim.new_positions();
    assert!(matches!(sim.step(&mut pos, 0.0), Err(WaterError::InvalidParameter { .. })));
    assert!(matches!(sim.step(&mut pos, -1.0), Err(WaterError::InvalidParameter { .. })));
    assert!(matches!(sim.step(&mut pos, f32::NAN), Err(WaterError::InvalidParameter { .. })));
    assert!(matches!(sim.step(&mut pos, 1.5), Err(WaterError::StepTooLong { .. })));
    assert!(matches!(sim.step(&mut pos[..3], 0.1), Err(WaterError::PositionsTooShort { .. })));
    // A map smaller than 2 × 2 is the terrain's own error.
    let tiny = terrain::HeightMap::flat(1, 5, 0.0).unwrap();
    assert!(matches!(Simulation::new(&tiny, WaterParams::default()), Err(WaterError::Terrain(_))));
    // A step above dt_max substeps.
    sim.add_emitter(Emitter::Rain(RainEmitter::default())).unwrap();
    assert_eq!(sim.step(&mut pos, 0.1).unwrap().substeps, 6);
}

/// A real DEM (the terrain crate's test data).
const DEM: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../terrain/tests/data/jacksboro_fault_dem.npy");

fn water(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_water")).args(args).output().unwrap()
}

#[test]
fn the_cli_exits_2_with_one_line_on_bad_input() {
    for args in [
        &["plane", "--alpha-x", "nan", "--mu", "0.1"][..],
        &["plane", "--alpha-x", "30", "--mu", "-1"],
        &["fall", "--diameter", "9"],
        &["fall", "--dt", "0"],
        // Steps so small the run would not end: more than 10⁸ of them.
        &["fall", "--seconds", "1e4", "--dt", "1e-9"],
        &["plane", "--alpha-x", "30", "--mu", "0.1", "--dt", "1e-12"],
        &["table42", "--dt", "1e-9"],
        &["rain", DEM, "--dt", "1e-12"],
        &["rain", "/nonexistent/map.png"],
        &["rain", "x.png", "--lakes"],
        &["rain"],
        &["bogus"],
        &["lakes", "/nonexistent/map.npy", "--depth", "0.1"],
        &["lakes", DEM],
        &["lakes", DEM, "--depth", "-1"],
        &["lakes", DEM, "--depth", "nan"],
        &["lakes", DEM, "--depth", "1e300"],
        &["lakes", DEM, "--volume", "5", "--at", "-3,1"],
        &["lakes", DEM, "--volume", "inf", "--at", "3,1"],
        &["lakes", DEM, "--depth", "0.1", "--quantum", "0"],
    ] {
        let out = water(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn the_cli_prints_key_value_lines() {
    let out = water(&["plane", "--alpha-x", "30", "--mu", "0.1", "--dt", "0.1"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap();
    assert!(last.starts_with("t_exit_s=2.386"), "{last}");
    assert!(last.contains("closed_form_s=2.386334"), "{last}");
    let out = water(&["fall", "--diameter", "2", "--seconds", "3"]);
    let text = String::from_utf8_lossy(&out.stdout);
    let vt: f64 = text.lines().last().unwrap().split("terminal_m_s=").nth(1).unwrap().parse().unwrap();
    assert!((vt - 6.548).abs() < 1e-3, "{text}");
    let dir = std::env::temp_dir().join(format!("water-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let map = dir.join("m.npy");
    let m = terrain::generate(&terrain::FractalParams { amplitude: 5.0, ..terrain::FractalParams::new(5, 2) }).unwrap();
    terrain::io::save(&m, &map).unwrap();
    let state = dir.join("state.json");
    let args = [
        "rain",
        map.to_str().unwrap(),
        "--seconds",
        "2",
        "--drops-per-second",
        "500",
        "--out",
        state.to_str().unwrap(),
    ];
    let a = water(&args);
    let b = water(&args);
    let (la, lb) = (String::from_utf8_lossy(&a.stdout), String::from_utf8_lossy(&b.stdout));
    let last = la.lines().last().unwrap().to_string();
    assert!(last.contains("emitted=1000 ") && last.contains("balanced=true") && last.contains("hash="), "{last}");
    assert_eq!(last, lb.lines().last().unwrap(), "deterministic: the same balance and hash");
    assert!(std::fs::metadata(&state).unwrap().len() > 100);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn strange_values_of_every_rain_flag_give_an_answer_or_exit_2_never_a_crash() {
    let dir = std::env::temp_dir().join(format!("water-cli-odd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let map = dir.join("m.npy");
    let m = terrain::generate(&terrain::FractalParams { amplitude: 3.0, ..terrain::FractalParams::new(3, 4) }).unwrap();
    terrain::io::save(&m, &map).unwrap();
    let map = map.to_str().unwrap().to_string();
    let flags = [
        "--seconds",
        "--dt",
        "--rate",
        "--drops-per-second",
        "--capacity",
        "--gusts",
        "--mu",
        "--diameter",
        "--quantum",
        "--quanta",
        "--weber-critical",
        "--evaporation",
        "--infiltration",
        "--interact",
        "--wind",
        "--seed",
    ];
    let values = ["0", "-1", "nan", "inf", "-inf", "1e30", "18446744073709551616", "", "x", "1,nan", "3"];
    for flag in flags {
        for v in values {
            let mut args = vec!["rain", map.as_str(), flag, v, "--merge"];
            if flag != "--seconds" {
                args.extend(["--seconds", "0.5"]);
            }
            let out = water(&args);
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(matches!(out.status.code(), Some(0) | Some(2)), "{args:?}: {:?} {err}", out.status);
            assert!(!err.contains("panicked"), "{args:?}: {err}");
            if out.status.success() {
                let text = String::from_utf8_lossy(&out.stdout);
                assert!(text.lines().last().unwrap_or("").contains("balanced=true"), "{args:?}: {text}");
            }
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
