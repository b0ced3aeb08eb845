//! `cargo bench -p water --bench lakes`: the lake tree and Fill–Spill–Merge on a 4097 × 4097 fractal (1 m cells).
//!
//! - building the lake tree against `terrain::depressions::merge_tree` alone (which it includes), taking turns;
//! - 10⁴ settle events (one quantum each, into random pits) poured and refreshed per step, after `Lakes::new`
//!   (which finds each pit's first level piece: timed with the fill below);
//! - a uniform 0.01 m of water over the map poured, spilled and merged to equilibrium (what `water lakes --depth`
//!   does after loading).
//!
//! Medians over rounds. `LAKES_BENCH_SIZE=n` uses a 2ⁿ + 1 map instead (default 12).

use std::sync::Arc;
use std::time::Instant;

use terrain::depressions::merge_tree;
use terrain::lakes::LakeTree;
use terrain::{FractalParams, generate};
use water::lakes::Lakes;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let n: u32 = std::env::var("LAKES_BENCH_SIZE").ok().and_then(|s| s.parse().ok()).unwrap_or(12);
    let side = (1usize << n) as f32;
    let t = Instant::now();
    let map = generate(&FractalParams { roughness: 0.55, amplitude: side * 0.12, ..FractalParams::new(n, 2008) })
        .expect("a valid fractal");
    println!(
        "map {}×{} generated in {:.2} s, {} threads",
        map.width(),
        map.height(),
        t.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
    let rounds = 3;
    let (mut mt, mut lt) = (Vec::new(), Vec::new());
    let mut tree = None;
    for _ in 0..rounds {
        let t = Instant::now();
        let m = merge_tree(&map);
        mt.push(t.elapsed().as_secs_f64());
        drop(m);
        let t = Instant::now();
        let l = LakeTree::new(&map);
        lt.push(t.elapsed().as_secs_f64());
        tree = Some(l);
    }
    let tree = Arc::new(tree.expect("built"));
    let (m, l) = (median(mt), median(lt));
    println!(
        "lake tree: {:.3} s, merge_tree alone {:.3} s: {:.2}× (target ≤ 1.5×); {} pits, {} nodes",
        l,
        m,
        l / m,
        tree.pits(),
        tree.len()
    );
    // Settle events: 10⁴ pours a step into pits drawn by a fixed LCG, then the refresh.
    let mut lakes = Lakes::new(tree.clone(), 1e-3);
    let mut x = 12345u64;
    let mut steps = Vec::new();
    let mut events = Vec::with_capacity(10_000);
    for _ in 0..200 {
        let t = Instant::now();
        events.clear();
        for _ in 0..10_000 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            events.push((((x >> 33) as usize) % tree.pits(), 1));
        }
        lakes.pour_many(&events);
        lakes.refresh();
        steps.push(t.elapsed().as_secs_f64());
    }
    println!("10⁴ settle events poured and refreshed: {:.3} ms a step (target ≤ 0.5 ms)", median(steps) * 1e3);
    let mut fills = Vec::new();
    let mut news = Vec::new();
    let mut last = None;
    for _ in 0..rounds {
        // The lakes' own set-up (each pit's first level piece) counts as part of the fill.
        let t = Instant::now();
        let mut lakes = Lakes::new(tree.clone(), 1e-6);
        news.push(t.elapsed().as_secs_f64());
        let poured = lakes.pour_depth(0.01).expect("a valid depth");
        lakes.refresh();
        fills.push(t.elapsed().as_secs_f64());
        last = Some((poured, lakes.stored(), lakes.off_map(), lakes.lakes().len()));
    }
    let (poured, stored, off, count) = last.expect("ran");
    println!("Lakes::new (each pit's first level piece): {:.3} s", median(news));
    println!(
        "0.01 m over the map: {:.3} s to equilibrium after the tree (Lakes::new included); tree + fill {:.3} s (target ≤ 2 s); \
         {count} lakes, {:.1} m³ held, {:.1} m³ off the map, balanced={}",
        median(fills.clone()),
        median(fills) + l,
        stored as f64 * 1e-6,
        off as f64 * 1e-6,
        stored + off == poured
    );
}
