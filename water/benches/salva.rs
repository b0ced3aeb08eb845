//! `cargo bench -p water --features anchors --bench salva`: the PBF dam break side by side with salva3d 0.11's
//! DFSPH (`parallel`) on the same scene (issue "Water II", §10): a 46³ block (97 336 particles, r = 0.05 m,
//! h = 4r) released over the valley `y = 0.05 (x² + z²)` inside walls at |x|, |z| = 3 m, for the first simulated
//! second (60 steps of 1/60 s; salva sub-steps as its CFL condition asks). Prints each run's wall time, simulated
//! seconds per wall second and the ratio, and both final states' rest density error from one estimator (poly6
//! over fluid neighbours within h, against the rest lattice's density; mean compression `max(ρ/ρ₀ − 1, 0)`).
//!
//! Salva's boundary is particles: the valley and the walls sampled at spacing r (one layer, its boundary volumes
//! computed by salva). Runs take turns: ours, salva, ours (`SALVA_ROUNDS=k` for k rounds); `PBF_SIDE=n` for an
//! n³ block.

use std::time::Instant;

use glam::Vec3;
use salva3d::LiquidWorld;
use salva3d::math::Vector;
use salva3d::object::{Boundary, Fluid, interaction_groups::InteractionGroups};
use salva3d::solver::DFSPHSolver;
use water::grid_hash::NeighbourGrid;
use water::pbf::{Pbf, PbfParams};

const WALL: f32 = 3.0;

fn valley(x: f32, z: f32) -> f32 {
    0.05 * (x * x + z * z)
}

/// The block, its lowest layer a particle spacing above the valley's highest point under it.
fn block(side: usize, s: f32) -> Vec<Vec3> {
    let far = (side - 1) as f32 * s - 2.0;
    let base = valley(far.max(2.0), far.max(2.0)) + s;
    let mut x = Vec::with_capacity(side * side * side);
    for y in 0..side {
        for z in 0..side {
            for xx in 0..side {
                x.push(Vec3::new(xx as f32 * s - 2.0, base + y as f32 * s, z as f32 * s - 2.0));
            }
        }
    }
    x
}

/// Our run: seconds of wall time for the first simulated second, and the final positions.
fn ours(start: &[Vec3]) -> (f64, Vec<Vec3>) {
    let params = PbfParams::default();
    // The valley and its walls as the height field PBF takes: the walls rise 20 m a metre past |x|, |z| = 3.
    let ground = |p: Vec3| -> Option<(f32, Vec3)> {
        let out = (p.x.abs() - WALL).max(p.z.abs() - WALL).max(0.0);
        let (wx, wz) = if out > 0.0 {
            if p.x.abs() - WALL >= p.z.abs() - WALL { (20.0 * p.x.signum(), 0.0) } else { (0.0, 20.0 * p.z.signum()) }
        } else {
            (0.0, 0.0)
        };
        let normal = Vec3::new(-(0.1 * p.x + wx), 1.0, -(0.1 * p.z + wz)).normalize();
        Some((valley(p.x, p.z) + 20.0 * out, normal))
    };
    let mut pbf = Pbf::new(params).unwrap();
    let mut x = start.to_vec();
    let mut v = vec![Vec3::ZERO; x.len()];
    let t = Instant::now();
    for _ in 0..60 {
        pbf.step(&mut x, &mut v, 1.0 / 60.0, &ground).unwrap();
    }
    let wall = t.elapsed().as_secs_f64();
    let rho = pbf.relative_densities();
    let own = rho.iter().map(|r| (r - 1.0).max(0.0)).sum::<f32>() / rho.len() as f32;
    println!("    (PBF's own measure, the ground's share included: mean compression {:.2} %)", own * 100.0);
    (wall, x)
}

/// The valley and the walls as boundary particles at spacing `r`.
fn boundary_particles(r: f32) -> Vec<Vector<f32>> {
    let n = (2.0 * WALL / r).round() as i32;
    let at = |k: i32| -WALL + k as f32 * r;
    let mut b = Vec::new();
    for i in 0..=n {
        for k in 0..=n {
            let (x, z) = (at(i), at(k));
            b.push(Vector::new(x, valley(x, z), z));
        }
    }
    let top = 7.0;
    for i in 0..=n {
        let u = at(i);
        for (x, z) in [(-WALL, u), (WALL, u), (u, -WALL), (u, WALL)] {
            let mut y = valley(x, z) + r;
            while y <= top {
                b.push(Vector::new(x, y, z));
                y += r;
            }
        }
    }
    b
}

/// Salva's run: seconds of wall time for the first simulated second, and the final positions.
fn salva(start: &[Vec3], r: f32) -> (f64, Vec<Vec3>) {
    let solver: DFSPHSolver = DFSPHSolver::new();
    // h = r · smoothing · 2 = 4r.
    let mut world = LiquidWorld::new(solver, r, 2.0, 1.0);
    let fluid =
        Fluid::new(start.iter().map(|p| Vector::new(p.x, p.y, p.z)).collect(), r, 1000.0, InteractionGroups::default());
    let handle = world.add_fluid(fluid);
    world.add_boundary(Boundary::new(boundary_particles(r), InteractionGroups::default()));
    let gravity = Vector::new(0.0, -9.81, 0.0);
    let t = Instant::now();
    for _ in 0..60 {
        world.step(1.0 / 60.0, &gravity);
    }
    let wall = t.elapsed().as_secs_f64();
    let x = world.fluids()[handle].positions.iter().map(|p| Vec3::new(p.x, p.y, p.z)).collect();
    (wall, x)
}

/// Mean compression `max(ρ/ρ₀ − 1, 0)` of `x` from fluid neighbours within `h` (poly6), ρ₀ the rest lattice's
/// density at spacing `s`; and how many particles are not finite.
fn compression(x: &[Vec3], h: f32, s: f32) -> (f32, usize) {
    let poly6 = 315.0 / (64.0 * std::f32::consts::PI * h.powi(9));
    let w = |r2: f32| if r2 < h * h { poly6 * (h * h - r2).powi(3) } else { 0.0 };
    let reach = (h / s).ceil() as i32;
    let mut rho0 = 0.0;
    for i in -reach..=reach {
        for j in -reach..=reach {
            for k in -reach..=reach {
                rho0 += w((Vec3::new(i as f32, j as f32, k as f32) * s).length_squared());
            }
        }
    }
    let finite: Vec<Vec3> = x.iter().copied().filter(|p| p.is_finite()).collect();
    let flat: Vec<f32> = finite.iter().flat_map(|p| p.to_array()).collect();
    let mut grid = NeighbourGrid::with_half_cells();
    grid.build(&flat, finite.len(), |_| true, h);
    let mut sum = 0.0f64;
    for p in &finite {
        let mut rho = 0.0;
        grid.for_each_near(*p, h, |j| rho += w(p.distance_squared(finite[j])));
        sum += (rho / rho0 - 1.0).max(0.0) as f64;
    }
    ((sum / finite.len().max(1) as f64) as f32, x.len() - finite.len())
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let side: usize = std::env::var("PBF_SIDE").ok().and_then(|v| v.parse().ok()).unwrap_or(46);
    let rounds: usize = std::env::var("SALVA_ROUNDS").ok().and_then(|v| v.parse().ok()).unwrap_or(1);
    let params = PbfParams::default();
    let (r, h) = (params.radius, params.h());
    let start = block(side, 2.0 * r);
    let threads = rayon::current_num_threads();
    println!(
        "PBF against salva3d 0.11 DFSPH: {} particles (side {side}), r = {r} m, h = {h} m, first simulated second, \
         {threads} threads; salva's boundary {} particles",
        start.len(),
        boundary_particles(r).len()
    );
    let (mut our_walls, mut their_walls) = (Vec::new(), Vec::new());
    let (mut our_end, mut their_end) = (Vec::new(), Vec::new());
    let run_ours = |walls: &mut Vec<f64>, end: &mut Vec<Vec3>| {
        let (t, x) = ours(&start);
        println!("  ours (PBF, {} iterations): {t:.2} s", params.iterations);
        walls.push(t);
        *end = x;
    };
    run_ours(&mut our_walls, &mut our_end);
    for _ in 0..rounds {
        let (t, x) = salva(&start, r);
        println!("  salva3d (DFSPH):           {t:.2} s");
        their_walls.push(t);
        their_end = x;
        run_ours(&mut our_walls, &mut our_end);
    }
    let (o, t) = (median(our_walls), median(their_walls));
    println!(
        "  simulated seconds per wall second: ours {:.3}, salva3d {:.4} → ours {:.1}× (target ≥ 10×)",
        1.0 / o,
        1.0 / t,
        t / o
    );
    for (name, x) in [("ours", &our_end), ("salva3d", &their_end)] {
        let (c, lost) = compression(x, h, 2.0 * r);
        println!("  rest density error after 1 s, {name}: mean compression {:.2} % ({lost} not finite)", c * 100.0);
    }
}
