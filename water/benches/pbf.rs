//! Position Based Fluids dam break (issue "Water II", §8): a 46³ block (97,336 particles, r = 0.05 m, h = 4r,
//! 3 iterations) released over a height field; milliseconds per 1/60 s step over the first simulated second with
//! neighbours found every pass (the default) and once a step (in turns), the neighbour search alone, and the rest
//! density error at the end. `cargo bench -p water --bench pbf`
//! (`PBF_SIDE=24` for a smaller block; `RAYON_NUM_THREADS=1` for one thread).
//!
//! Peers (salva3d's DFSPH, splashsurf_lib's neighbour search) are not built here yet: their figures are the issue's
//! (salva3d 0.11: 0.9–2.1 s a step for this block on this machine).

use std::time::Instant;

use glam::Vec3;
use water::grid_hash::NeighbourGrid;
use water::pbf::{NeighbourSearch, Pbf, PbfParams};

fn main() {
    let side: usize = std::env::var("PBF_SIDE").ok().and_then(|v| v.parse().ok()).unwrap_or(46);
    let params = PbfParams::default();
    let s = 2.0 * params.radius;
    let mut x = Vec::with_capacity(side * side * side);
    for y in 0..side {
        for z in 0..side {
            for xx in 0..side {
                x.push(Vec3::new(xx as f32 * s - 2.0, 0.3 + y as f32 * s, z as f32 * s - 2.0));
            }
        }
    }
    let mut v = vec![Vec3::ZERO; x.len()];
    // A gentle valley: y = 0.05 (x² + z²), walls of a 6 m box around it.
    let ground = |p: Vec3| -> Option<(f32, Vec3)> {
        let (gx, gz) = (0.1 * p.x, 0.1 * p.z);
        let out = (p.x.abs() - 3.0).max(p.z.abs() - 3.0).max(0.0);
        let (wx, wz) = if out > 0.0 {
            if p.x.abs() - 3.0 >= p.z.abs() - 3.0 { (20.0 * p.x.signum(), 0.0) } else { (0.0, 20.0 * p.z.signum()) }
        } else {
            (0.0, 0.0)
        };
        Some((0.05 * (p.x * p.x + p.z * p.z) + 20.0 * out, Vec3::new(-(gx + wx), 1.0, -(gz + wz)).normalize()))
    };
    let mut pbf = Pbf::new(params).unwrap();
    let threads = rayon::current_num_threads();
    println!(
        "PBF dam break: {} particles (side {side}), r = {} m, h = 4r, {} iterations, {threads} threads",
        x.len(),
        params.radius,
        params.iterations
    );
    // Neighbour search alone, on the initial block (build + every particle's query), median of 5.
    let flat: Vec<f32> = x.iter().flat_map(|p| p.to_array()).collect();
    let mut grid = NeighbourGrid::default();
    let mut times = Vec::new();
    let mut pairs = 0usize;
    for _ in 0..5 {
        let t = Instant::now();
        grid.build(&flat, x.len(), |_| true, params.h());
        pairs = 0;
        for p in &x {
            grid.for_each_near(*p, params.h(), |_| pairs += 1);
        }
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    println!("  neighbour search (one thread, build + {pairs} pairs): {:.1} ms", times[2]);
    // The default search (every pass) and the once-a-step one (Verlet lists reaching 0.1 h past h), taking turns
    // step by step over the same first simulated second.
    let mut once = Pbf::new(PbfParams { search: NeighbourSearch::OncePerStep, ..params }).unwrap();
    let (mut x1, mut v1) = (x.clone(), v.clone());
    let (mut steps, mut steps1) = (Vec::new(), Vec::new());
    for _ in 0..60 {
        let t = Instant::now();
        pbf.step(&mut x, &mut v, 1.0 / 60.0, &ground).unwrap();
        steps.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        once.step(&mut x1, &mut v1, 1.0 / 60.0, &ground).unwrap();
        steps1.push(t.elapsed().as_secs_f64() * 1e3);
    }
    for (name, steps, pbf) in [("found every pass", steps, &pbf), ("found once a step, skin 0.1 h", steps1, &once)] {
        let mut sorted = steps.clone();
        sorted.sort_by(f64::total_cmp);
        let rho = pbf.relative_densities();
        let compression = rho.iter().map(|r| (r - 1.0).max(0.0)).sum::<f32>() / rho.len() as f32;
        println!(
            "  step (1/60 s), neighbours {name}: median {:.1} ms, min {:.1}, max {:.1}  (target ≤ 40 ms)",
            sorted[sorted.len() / 2],
            sorted[0],
            sorted[sorted.len() - 1]
        );
        println!("    simulated seconds per wall second: {:.3}", 1.0 / (steps.iter().sum::<f64>() / 1e3));
        println!("    mean compression after 1 s: {:.2} %  (target ≤ 2 %)", compression * 100.0);
    }
}
