//! `cargo bench -p water --features anchors --bench neighbours`: the neighbour search PBF runs every step — the
//! crate's grid with cells of the radius (a query reads its cell's nine runs of slots, as PBF's passes do) built and
//! queried into flat lists — against splashsurf_lib 0.14's spatial hashing, in its parallel
//! mode (`neighborhood_search_spatial_hashing_parallel`, lists per particle) and its sequential flat mode, on the
//! dam break's 97 336 positions (a 46³ block, spacing 0.1 m, slightly jittered), radius h = 0.2 m.
//!
//! Rounds take turns (ours, theirs, ours…); medians. With `RAYON_NUM_THREADS=1`, ours runs on one thread against
//! the sequential peer as well.

use std::time::Instant;

use glam::Vec3;
use splashsurf_lib::nalgebra::Vector3;
use splashsurf_lib::neighborhood_search::{
    FlatNeighborhoodList, neighborhood_search_spatial_hashing_flat, neighborhood_search_spatial_hashing_parallel,
};
use water::grid_hash::NeighbourGrid;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn time(f: &mut impl FnMut()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64()
}

fn main() {
    let (side, spacing, h) = (46usize, 0.1f32, 0.2f32);
    let mut s = 0x9e37_79b9_7f4a_7c15u64;
    let mut jitter = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        ((s >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.02
    };
    let positions: Vec<Vec3> = (0..side * side * side)
        .map(|i| {
            let (x, y, z) = (i % side, (i / side) % side, i / (side * side));
            Vec3::new(x as f32, y as f32, z as f32) * spacing + Vec3::new(jitter(), jitter(), jitter())
        })
        .collect();
    let n = positions.len();
    let flat: Vec<f32> = positions.iter().flat_map(|p| p.to_array()).collect();
    let theirs_pos: Vec<Vector3<f32>> = positions.iter().map(|p| Vector3::new(p.x, p.y, p.z)).collect();
    let domain = splashsurf_lib::Aabb3d::from_points(&theirs_pos);
    let threads = rayon::current_num_threads();
    println!("neighbour search: {n} positions, radius {h} m, {threads} threads");

    let (mut grid, mut starts, mut near) = (NeighbourGrid::default(), Vec::new(), Vec::new());
    let mut lists: Vec<Vec<usize>> = Vec::new();
    let mut flat_list = FlatNeighborhoodList::default();
    let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
    // Round 0 warms up and is not counted.
    for round in 0..8 {
        let ours = time(&mut || {
            grid.build(&flat, n, |_| true, h);
            grid.neighbour_lists(&positions, h, &mut starts, &mut near);
        });
        let parallel =
            time(&mut || neighborhood_search_spatial_hashing_parallel::<i64, f32>(&domain, &theirs_pos, h, &mut lists));
        let sequential =
            time(&mut || neighborhood_search_spatial_hashing_flat::<i64, f32>(&domain, &theirs_pos, h, &mut flat_list));
        if round == 0 {
            // Both find the same pairs (splashsurf leaves a particle out of its own list).
            let theirs: usize = lists.iter().map(Vec::len).sum();
            println!(
                "  pairs: ours {} (itself left out), splashsurf {theirs}, flat {}",
                near.len() - n,
                flat_list.neighbors.len()
            );
            continue;
        }
        a.push(ours);
        b.push(parallel);
        c.push(sequential);
    }
    let (a, b, c) = (median(a) * 1e3, median(b) * 1e3, median(c) * 1e3);
    println!("  ours (grid build + flat lists)        {a:8.2} ms");
    println!("  splashsurf_lib parallel (Vec<Vec>)    {b:8.2} ms   ours {:.2}× faster", b / a);
    println!("  splashsurf_lib sequential flat        {c:8.2} ms   ours {:.2}× faster", c / a);
    if threads > 1 {
        println!("  (run with RAYON_NUM_THREADS=1 for ours on one thread against the sequential peer)");
    }
}
