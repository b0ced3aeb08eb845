//! Picking benchmark, side by side in one run: closest-hit rays per second on a 1025×1025 fractal height grid
//! (2M triangles) and on a 1M-triangle random soup, for (a) this crate's PickTool (watertight test, conservative
//! traversal, f64 ray set-up), (b) obvhs's own BVH2 traversal with its Möller–Trumbore test on a BVH of the same
//! build parameters, (c) parry3d's `TriMesh` ray cast, (d) obvhs's 8-wide compressed CWBVH (its fastest traversal,
//! the fair peer of a wide BVH); plus our BVH build and refit times. `cargo bench -p scenegraph --bench pick`

use std::hint::black_box;
use std::time::{Duration, Instant};

use glam::{Vec3, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;
use scenegraph::pick::{PickShape, PickTool};
use scenegraph::*;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn f(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
}

fn height_grid(n: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    // Sum of octaves of sines: a smooth fractal-like surface, deterministic.
    let mut v = Vec::with_capacity(n * n);
    for r in 0..n {
        for c in 0..n {
            let (x, z) = (c as f32, r as f32);
            let mut h = 0.0;
            let mut f = 0.01;
            let mut a = 40.0;
            for _ in 0..6 {
                h += a * ((x * f + 1.3).sin() * (z * f * 1.7 + 0.4).cos());
                f *= 2.1;
                a *= 0.5;
            }
            v.push(Vec3::new(x, h, z));
        }
    }
    let mut t = Vec::with_capacity(2 * (n - 1) * (n - 1));
    for r in 0..n - 1 {
        for c in 0..n - 1 {
            let (a, b, cc, d) =
                ((r * n + c) as u32, (r * n + c + 1) as u32, ((r + 1) * n + c + 1) as u32, ((r + 1) * n + c) as u32);
            t.push([a, d, cc]);
            t.push([a, cc, b]);
        }
    }
    (v, t)
}

fn soup(count: usize, rng: &mut Rng) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut v = Vec::with_capacity(count * 3);
    for _ in 0..count {
        let c = Vec3::new(rng.f(), rng.f(), rng.f()) * 100.0;
        for _ in 0..3 {
            v.push(c + Vec3::new(rng.f() - 0.5, rng.f() - 0.5, rng.f() - 0.5) * 2.0);
        }
    }
    let t = (0..count as u32).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
    (v, t)
}

fn rays_for(name: &str, n: usize, rng: &mut Rng) -> Vec<(Vec3, Vec3)> {
    (0..n)
        .map(|_| {
            if name == "grid" {
                let o = Vec3::new(rng.f() * 1024.0, 200.0, rng.f() * 1024.0);
                let d = Vec3::new(rng.f() - 0.5, -1.0, rng.f() - 0.5).normalize();
                (o, d)
            } else {
                let o = Vec3::new(rng.f() - 0.5, rng.f() - 0.5, rng.f() - 0.5).normalize() * 200.0 + Vec3::splat(50.0);
                let target = Vec3::new(rng.f(), rng.f(), rng.f()) * 100.0;
                (o, (target - o).normalize())
            }
        })
        .collect()
}

fn per_sec(n: usize, d: Duration) -> f64 {
    n as f64 / d.as_secs_f64()
}

/// One round of closest-hit rays through an obvhs traversal: its time and hit count.
fn obvhs_round(rays: &[(Vec3, Vec3)], traverse: impl Fn(Ray, &mut RayHit) -> bool) -> (Duration, usize) {
    let t = Instant::now();
    let mut hits = 0;
    for &(o, d) in rays {
        let mut hit = RayHit::none();
        if traverse(Ray::new_inf(Vec3A::from(o), Vec3A::from(d)), &mut hit) {
            hits += 1;
        }
        black_box(hit.t);
    }
    (t.elapsed(), hits)
}

fn run(name: &str, verts: &[Vec3], tris: &[[u32; 3]], rays: &[(Vec3, Vec3)]) {
    println!("\n{name}: {} triangles, {} rays", tris.len(), rays.len());
    // (a) ours, through the public API.
    let mut u = VirtualUniverse::new();
    let root = u.new_branch_group();
    let coords: Vec<f32> = verts.iter().flat_map(|v| v.to_array()).collect();
    let idx: Vec<u32> = tris.iter().flatten().copied().collect();
    let g = u.add_geometry(
        GeometryBuilder::new(Primitive::Triangles).coordinates(coords).indices(idx).by_reference().build().unwrap(),
    );
    u.set_geometry_capability(g, Capability::AllowRefDataWrite).unwrap();
    let s = u.new_shape(&[g], None).unwrap();
    u.add_child(root, s).unwrap();
    u.add_branch_graph(u.default_locale(), root).unwrap();
    let mut tool = PickTool::new(PickShape::ray(Vec3::ZERO, Vec3::X).unwrap());
    let t = Instant::now();
    tool.pick_closest(&u).unwrap();
    let build = t.elapsed();
    // Refit: move every vertex a little through the updater, then the next pick refits.
    u.update_geometry(g, &mut |d: &mut VertexData| {
        for c in d.coordinates_mut().unwrap().iter_mut().skip(1).step_by(3) {
            *c += 0.01;
        }
        0..d.vertex_count()
    })
    .unwrap();
    let t = Instant::now();
    tool.pick_closest(&u).unwrap();
    let refit = t.elapsed();
    // (b) obvhs with its own Möller–Trumbore test (on the same, moved, vertices).
    let moved: Vec<Vec3> = verts.iter().map(|v| *v + Vec3::Y * 0.01).collect();
    let otris: Vec<Triangle> = tris
        .iter()
        .map(|t| Triangle {
            v0: moved[t[0] as usize].into(),
            v1: moved[t[1] as usize].into(),
            v2: moved[t[2] as usize].into(),
        })
        .collect();
    let t = Instant::now();
    let bvh = build_bvh2_from_tris(
        &otris,
        BvhBuildParams { max_prims_per_leaf: 4, ..BvhBuildParams::fast_build() },
        &mut Duration::default(),
    );
    let obvhs_build = t.elapsed();
    let t = Instant::now();
    let cw = build_cwbvh_from_tris(
        &otris,
        BvhBuildParams { max_prims_per_leaf: 3, ..BvhBuildParams::fast_build() },
        &mut Duration::default(),
    );
    let cw_build = t.elapsed();
    // (c) parry3d.
    use parry3d::query::RayCast;
    let pv: Vec<parry3d::math::Vector> = moved.iter().map(|v| parry3d::math::Vector::new(v.x, v.y, v.z)).collect();
    let t = Instant::now();
    let mesh = parry3d::shape::TriMesh::new(pv, tris.to_vec()).unwrap();
    let parry_build = t.elapsed();

    // The three take turns, ROUNDS times over all rays, so that a slow moment of the machine hits them alike; each
    // figure is the median of its rounds.
    const ROUNDS: usize = 5;
    let (mut ours, mut theirs, mut parry, mut overhead) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut wide = Vec::new();
    let (mut hits_a, mut hits_b, mut hits_c, mut hits_d, mut sum_a) = (0usize, 0usize, 0usize, 0usize, 0.0f64);
    for _ in 0..ROUNDS {
        (hits_a, hits_c, sum_a) = (0, 0, 0.0);
        let t = Instant::now();
        for &(o, d) in rays {
            tool.set_shape(PickShape::ray(o, d).unwrap());
            if let Some(p) = tool.pick_closest(&u).unwrap() {
                hits_a += 1;
                sum_a += p.closest_distance.unwrap();
            }
        }
        ours.push(t.elapsed());
        let (took, hits) = obvhs_round(rays, |ray, hit| {
            bvh.ray_traverse(ray, hit, |r, id| otris[bvh.primitive_indices[id] as usize].intersect(r))
        });
        theirs.push(took);
        hits_b = hits;
        let t = Instant::now();
        for &(o, d) in rays {
            let ray = parry3d::query::Ray::new(
                parry3d::math::Vector::new(o.x, o.y, o.z),
                parry3d::math::Vector::new(d.x, d.y, d.z),
            );
            if let Some(toi) = mesh.cast_local_ray(&ray, f32::MAX, false) {
                hits_c += 1;
                black_box(toi);
            }
        }
        parry.push(t.elapsed());
        let (took, hits) = obvhs_round(rays, |ray, hit| {
            cw.ray_traverse(ray, hit, |r, id| otris[cw.primitive_indices[id] as usize].intersect(r))
        });
        wide.push(took);
        hits_d = hits;
        // The API's fixed cost: rays that miss the whole scene (pointing away from it).
        let t = Instant::now();
        for &(o, d) in rays {
            tool.set_shape(PickShape::ray(o + Vec3::Y * 1000.0, Vec3::Y + d * 0.01).unwrap());
            black_box(tool.pick_closest(&u).unwrap());
        }
        overhead.push(t.elapsed());
    }
    let median = |mut v: Vec<Duration>| {
        v.sort();
        v[v.len() / 2]
    };
    let (ours, theirs, parry, overhead) = (median(ours), median(theirs), median(parry), median(overhead));
    let wide = median(wide);

    let n = rays.len();
    println!(
        "  BVH build: ours {:.0} ms (first pick), refit after a by-reference update {:.0} ms; obvhs build {:.0} ms (CWBVH {:.0} ms); parry3d build {:.0} ms",
        build.as_secs_f64() * 1e3,
        refit.as_secs_f64() * 1e3,
        obvhs_build.as_secs_f64() * 1e3,
        cw_build.as_secs_f64() * 1e3,
        parry_build.as_secs_f64() * 1e3
    );
    println!(
        "  (a) PickTool (watertight):     {:>12.0} rays/s  hits {hits_a}  mean distance {:.3}",
        per_sec(n, ours),
        sum_a / hits_a.max(1) as f64
    );
    println!("  (a) fixed cost per pick (rays missing everything): {:.0} ns", overhead.as_secs_f64() * 1e9 / n as f64);
    println!("  (b) obvhs + Möller–Trumbore:   {:>12.0} rays/s  hits {hits_b}", per_sec(n, theirs));
    println!("  (c) parry3d TriMesh:           {:>12.0} rays/s  hits {hits_c}", per_sec(n, parry));
    println!("  (d) obvhs CWBVH + M–T:         {:>12.0} rays/s  hits {hits_d}", per_sec(n, wide));
    println!(
        "  ratios: (a)/(b) = {:.2}, (a)/(c) = {:.2}, (a)/(d) = {:.2}",
        per_sec(n, ours) / per_sec(n, theirs),
        per_sec(n, ours) / per_sec(n, parry),
        per_sec(n, ours) / per_sec(n, wide)
    );
}

fn main() {
    // `cargo bench -p scenegraph --bench pick -- grid` (or `soup`) runs one case only.
    let only: Option<String> = std::env::args().skip(1).find(|a| a == "grid" || a == "soup");
    let mut rng = Rng(0x1234_5678_9ABC_DEF1);
    let (v, t) = height_grid(1025);
    let rays = rays_for("grid", 200_000, &mut rng);
    if only.as_deref() != Some("soup") {
        run("1025×1025 height grid", &v, &t, &rays);
    }
    let (v, t) = soup(1_000_000, &mut rng);
    let rays = rays_for("soup", 200_000, &mut rng);
    if only.as_deref() != Some("grid") {
        run("random soup", &v, &t, &rays);
    }
}
