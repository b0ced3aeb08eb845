//! glTF speed: import and export of a 1M-triangle `.glb`, each beside its floor measured in the same run, taking
//! turns: import against the `gltf` crate's own `gltf::import_slice` of the same file (parsing and reading the
//! buffers), export against writing the same number of bytes.
//!
//! Run with `cargo bench -p scenegraph --bench gltf`. Prints medians of 5 rounds and both ratios (targets: ≤ 2×).

use std::hint::black_box;
use std::time::{Duration, Instant};

use scenegraph::gltf::{ExportOptions, ImportOptions, export_glb, import_slice};
use scenegraph::*;

/// Medians of `f(false)` and `f(true)` over `rounds` rounds taking turns, each the median of `runs` calls.
fn in_turns(rounds: usize, runs: usize, mut f: impl FnMut(bool)) -> (Duration, Duration) {
    let median = |mut v: Vec<Duration>| {
        v.sort();
        v[v.len() / 2]
    };
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..rounds {
        for (which, out) in [(false, &mut a), (true, &mut b)] {
            let times: Vec<Duration> = (0..runs)
                .map(|_| {
                    let t = Instant::now();
                    f(which);
                    t.elapsed()
                })
                .collect();
            out.push(median(times));
        }
    }
    (median(a), median(b))
}

/// A height grid of `side`² vertices with normals, indexed: 2·(side − 1)² triangles.
fn grid(u: &mut VirtualUniverse, side: usize) -> NodeId {
    let mut coords = Vec::with_capacity(3 * side * side);
    let mut normals = Vec::with_capacity(3 * side * side);
    for z in 0..side {
        for x in 0..side {
            let (fx, fz) = (x as f32 * 0.05, z as f32 * 0.05);
            coords.extend_from_slice(&[x as f32, fx.sin() * fz.cos() * 3.0, z as f32]);
            normals.extend_from_slice(&[0.0, 1.0, 0.0]);
        }
    }
    let s = side as u32;
    let mut indices = Vec::with_capacity(6 * (side - 1) * (side - 1));
    for z in 0..s - 1 {
        for x in 0..s - 1 {
            let i = z * s + x;
            indices.extend_from_slice(&[i, i + s, i + 1, i + 1, i + s, i + s + 1]);
        }
    }
    let g = GeometryBuilder::new(Primitive::Triangles).coordinates(coords).normals(normals).indices(indices).build();
    let g = u.add_geometry(g.expect("a grid"));
    let shape = u.new_shape(&[g], None).expect("a shape");
    let root = u.new_branch_group();
    u.add_child(root, shape).expect("an edge");
    root
}

fn main() {
    let mut u = VirtualUniverse::new();
    let side = 708;
    let root = grid(&mut u, side);
    let triangles = 2 * (side - 1) * (side - 1);
    let (glb, _) = export_glb(&u, root, &ExportOptions::default()).expect("an export");
    println!(
        "glTF benchmark: a grid of {triangles} triangles, {:.1} MB as .glb (medians of 5 rounds taking turns)",
        glb.len() as f64 / 1e6
    );

    // `-- import` or `-- export` runs one half alone (for a profiler).
    let only = std::env::args().skip(1).find(|a| a == "import" || a == "export");
    let run = |half: &str| only.as_deref().is_none_or(|o| o == half);
    if run("import") {
        import_bench(&glb);
    }
    if run("export") {
        export_bench(&u, root, &glb);
    }
}

fn import_bench(glb: &[u8]) {
    let (ours, floor) = in_turns(5, 3, |floor| {
        if floor {
            black_box(::gltf::import_slice(glb).expect("the gltf crate reads it"));
        } else {
            let mut v = VirtualUniverse::new();
            black_box(import_slice(&mut v, glb, None, &ImportOptions::default()).expect("an import"));
        }
    });
    println!(
        "  import: ours {:.1} ms, gltf::import_slice {:.1} ms: {:.2}x (target <= 2x)",
        ours.as_secs_f64() * 1e3,
        floor.as_secs_f64() * 1e3,
        ours.as_secs_f64() / floor.as_secs_f64()
    );
}

fn export_bench(u: &VirtualUniverse, root: NodeId, glb: &[u8]) {
    let mut sink = Vec::new();
    let (ours, floor) = in_turns(5, 3, |floor| {
        if floor {
            sink.clear();
            sink.extend_from_slice(glb);
            black_box(&sink);
        } else {
            black_box(export_glb(u, root, &ExportOptions::default()).expect("an export"));
        }
    });
    println!(
        "  export: ours {:.1} ms, writing the same {:.1} MB {:.1} ms: {:.2}x (target <= 2x)",
        ours.as_secs_f64() * 1e3,
        glb.len() as f64 / 1e6,
        floor.as_secs_f64() * 1e3,
        ours.as_secs_f64() / floor.as_secs_f64()
    );
}
