//! Side by side with the Python libraries terrain people use, in one run: grey erosion (3×3 square and radius-10
//! disc on 4096×4096) against scipy.ndimage, the flooding watershed against scikit-image and depression filling
//! against richdem (1024×1024), plus the 3×3 erosion against memory bandwidth (a plain copy of the map) and on the
//! same map with nodata (the masked path; no Python counterpart).
//!
//! `cargo bench -p terrain --bench vs_python` (the Python side needs numpy, scipy, scikit-image and py-richdem;
//! without them only our figures print).

use std::process::Command;
use std::time::Instant;

use terrain::depressions::fill_depressions;
use terrain::morphology::{MorphOp, StructuringElement, apply};
use terrain::watershed::{Connectivity, flood_watershed};
use terrain::{FractalParams, HeightMap, generate};

fn best(runs: usize, mut f: impl FnMut()) -> f64 {
    (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn crop(m: &HeightMap, n: usize) -> HeightMap {
    let data: Vec<f32> = (0..n * n).map(|i| m.at(i % n, i / n)).collect();
    HeightMap::new(n, n, data, 1.0).unwrap()
}

/// `m` with nodata: an 8-cell frame and about one cell in twenty inside (the masked morphology path).
fn holed(m: &HeightMap) -> HeightMap {
    let (w, h) = (m.width(), m.height());
    let mask = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            x < 8 || y < 8 || x + 8 >= w || y + 8 >= h || (i as u64).wrapping_mul(2_654_435_761).is_multiple_of(20)
        })
        .collect();
    m.clone().with_nodata(mask).unwrap()
}

fn main() {
    let params = FractalParams { amplitude: 200.0, roughness: 0.55, ..FractalParams::new(12, 2026) };
    let big = crop(&generate(&params).unwrap(), 4096);
    let small = crop(&generate(&FractalParams { iterations: 10, ..params.clone() }).unwrap(), 1024);
    let dir = std::env::temp_dir().join(format!("terrain-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (pb, ps) = (dir.join("big.npy"), dir.join("small.npy"));
    terrain::io::save(&big, &pb).unwrap();
    terrain::io::save(&small, &ps).unwrap();

    let holed_big = holed(&big);
    let threads = rayon::current_num_threads();
    println!("terrain vs Python, {threads} threads (best of several runs)");
    let copy = best(5, || {
        let v = big.data().to_vec();
        std::hint::black_box(v);
    });
    let ours = [
        ("erosion_3x3_4096", best(3, || drop(apply(&big, MorphOp::Erosion, &StructuringElement::Square(3)).unwrap()))),
        (
            "erosion_3x3_nodata",
            best(3, || drop(apply(&holed_big, MorphOp::Erosion, &StructuringElement::Square(3)).unwrap())),
        ),
        (
            "erosion_disc10_4096",
            best(1, || drop(apply(&big, MorphOp::Erosion, &StructuringElement::Disc(10.0)).unwrap())),
        ),
        (
            "erosion_3x3_1024",
            best(5, || drop(apply(&small, MorphOp::Erosion, &StructuringElement::Square(3)).unwrap())),
        ),
        ("flood_watershed_1024", best(2, || drop(flood_watershed(&small, None, Connectivity::Eight).unwrap()))),
        ("fill_1024", best(3, || drop(fill_depressions(&small)))),
    ];
    let py = Command::new("python3")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/benches/compare.py"))
        .args([&pb, &ps])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .and_then(|s| {
            s.lines().rev().find(|l| l.starts_with('{')).and_then(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        });
    println!("{:<22} {:>12} {:>12} {:>10}", "", "ours (ms)", "python (ms)", "speed-up");
    for (name, t) in ours {
        let theirs = py.as_ref().and_then(|v| v.get(name)).and_then(|v| v.as_f64());
        match theirs {
            Some(p) => println!("{name:<22} {:>12.1} {:>12.1} {:>9.2}x", t * 1e3, p * 1e3, p / t),
            None => println!("{name:<22} {:>12.1} {:>12} {:>10}", t * 1e3, "-", "-"),
        }
    }
    if py.is_none() {
        println!("(python3 with numpy, scipy, scikit-image and py-richdem not found: no side-by-side figures)");
    }
    let e3 = ours[0].1;
    println!(
        "memory bandwidth: copying the 4096² map takes {:.1} ms; the 3×3 erosion takes {:.2}× that",
        copy * 1e3,
        e3 / copy
    );
    let _ = std::fs::remove_dir_all(&dir);
}
