//! Side by side with the Python libraries terrain people use, in one run: grey erosion (3×3 square and radius-10
//! disc on 4096×4096) and the 3×3 white top-hat against scipy.ndimage, the flooding watershed against scikit-image
//! and depression filling against richdem (both on 1024×1024 and 4096×4096), steepest-descent basins against
//! fastscapelib 0.3 (4096×4096: its receivers and basins with the border as base level, ours by rain to the regional
//! minima — the same work, a different outlet rule, so a timing only), plus the 3×3 erosion against memory
//! bandwidth (a plain copy of the map) and on the same map with nodata (the masked path; no Python counterpart).
//!
//! Each case takes turns, round after round: ours on every rayon thread, ours on one thread (as
//! `RAYON_NUM_THREADS=1`: a one-thread pool), then the Python library (single-threaded) in a process that stays up
//! between turns; the figures are medians over the rounds (`VS_PYTHON_ROUNDS`, default 3, at least 3).
//!
//! `cargo bench -p terrain --bench vs_python`; `PYTHON=/path/to/python` picks the interpreter (default `python3`;
//! the Python side needs numpy, scipy, scikit-image, richdem and fastscapelib; without one only its cases lack a
//! Python figure, without numpy only our figures print). richdem 2.3 builds from source on Python ≤ 3.10 only (its
//! bundled pybind11 predates 3.11), so a Python 3.10 holds all five.

use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::Instant;

use terrain::depressions::fill_depressions;
use terrain::morphology::{MorphOp, StructuringElement, apply};
use terrain::watershed::{Connectivity, Drain, flood_watershed, rain_watershed};
use terrain::{FractalParams, HeightMap, generate};

fn time(f: &mut (dyn FnMut() + Send)) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { (v[n / 2 - 1] + v[n / 2]) / 2.0 }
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

/// The Python side: a process that times one named case per line written to it.
struct Python {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
}

impl Python {
    fn start(big: &std::path::Path, small: &std::path::Path) -> Option<Python> {
        let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
        let mut child = Command::new(&python)
            .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/benches/compare.py"))
            .args([big, small])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .ok()?;
        let (stdin, stdout) = (child.stdin.take()?, child.stdout.take()?);
        let mut p = Python { child, stdin, stdout: BufReader::new(stdout) };
        match p.read_line() {
            Some(v) if v.get("ready").is_some() => Some(p),
            _ => None,
        }
    }

    /// The next JSON line; other lines (richdem prints warnings on standard output) are skipped.
    fn read_line(&mut self) -> Option<serde_json::Value> {
        loop {
            let mut line = String::new();
            self.stdout.read_line(&mut line).ok().filter(|n| *n > 0)?;
            if let Ok(v) = serde_json::from_str(&line) {
                return Some(v);
            }
        }
    }

    /// One timing of `name`, or `None` when Python lacks its library (or has gone).
    fn time(&mut self, name: &str) -> Option<f64> {
        writeln!(self.stdin, "{name}").ok()?;
        self.stdin.flush().ok()?;
        self.read_line()?.get(name)?.as_f64()
    }
}

impl Drop for Python {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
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
    let rounds = std::env::var("VS_PYTHON_ROUNDS").ok().and_then(|s| s.parse().ok()).unwrap_or(3usize).max(3);
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let mut python = Python::start(&pb, &ps);

    let square = StructuringElement::Square(3);
    let disc = StructuringElement::Disc(10.0);
    type Case<'a> = (&'a str, Box<dyn FnMut() + Send + 'a>);
    let mut cases: Vec<Case> = vec![
        ("copy_4096", Box::new(|| drop(std::hint::black_box(big.data().to_vec())))),
        ("erosion_3x3_4096", Box::new(|| drop(apply(&big, MorphOp::Erosion, &square).unwrap()))),
        ("erosion_3x3_nodata", Box::new(|| drop(apply(&holed_big, MorphOp::Erosion, &square).unwrap()))),
        ("white_tophat_3x3_4096", Box::new(|| drop(apply(&big, MorphOp::WhiteTopHat, &square).unwrap()))),
        ("erosion_disc10_4096", Box::new(|| drop(apply(&big, MorphOp::Erosion, &disc).unwrap()))),
        ("erosion_3x3_1024", Box::new(|| drop(apply(&small, MorphOp::Erosion, &square).unwrap()))),
        ("flood_watershed_1024", Box::new(|| drop(flood_watershed(&small, None, Connectivity::Eight).unwrap()))),
        ("flood_watershed_4096", Box::new(|| drop(flood_watershed(&big, None, Connectivity::Eight).unwrap()))),
        ("fill_1024", Box::new(|| drop(fill_depressions(&small)))),
        ("fill_4096", Box::new(|| drop(fill_depressions(&big)))),
        ("basins_4096", Box::new(|| drop(rain_watershed(&big, Drain::Steepest)))),
    ];
    // `VS_PYTHON_ONLY=name,name` runs those cases alone.
    if let Ok(only) = std::env::var("VS_PYTHON_ONLY") {
        let names: Vec<&str> = only.split(',').collect();
        cases.retain(|(name, _)| names.contains(name));
    }
    // (ours, ours on one thread, theirs) per case, one entry a round.
    let mut times: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> = vec![Default::default(); cases.len()];
    for _ in 0..rounds {
        for ((name, f), (ours, single, theirs)) in cases.iter_mut().zip(&mut times) {
            ours.push(time(f));
            single.push(one.install(|| time(f)));
            if let Some(t) = python.as_mut().and_then(|p| p.time(name)) {
                theirs.push(t);
            }
        }
    }
    drop(python);
    let threads = rayon::current_num_threads();
    println!(
        "terrain vs Python: medians of {rounds} rounds taking turns (ours on {threads} threads, ours on 1, Python)"
    );
    println!(
        "{:<22} {:>10} {:>10} {:>10} {:>9} {:>9}",
        "", "ours (ms)", "1 thr (ms)", "py (ms)", "speed-up", "1 thread"
    );
    let med: Vec<(f64, f64, Option<f64>)> =
        times.into_iter().map(|(o, s, t)| (median(o), median(s), (!t.is_empty()).then(|| median(t)))).collect();
    for ((name, _), &(o, s, t)) in cases.iter().zip(&med) {
        match t {
            Some(p) => println!(
                "{name:<22} {:>10.1} {:>10.1} {:>10.1} {:>8.2}x {:>8.2}x",
                o * 1e3,
                s * 1e3,
                p * 1e3,
                p / o,
                p / s
            ),
            None => println!("{name:<22} {:>10.1} {:>10.1} {:>10} {:>9} {:>9}", o * 1e3, s * 1e3, "-", "-", "-"),
        }
    }
    if med.iter().all(|m| m.2.is_none()) {
        println!("(no Python with numpy and one of the libraries: set PYTHON to one that has them)");
    }
    if med.len() < 4 {
        let _ = std::fs::remove_dir_all(&dir);
        return;
    }
    let (copy, e3, th) = (med[0], med[1], med[3]);
    println!(
        "the 3×3 erosion takes {:.2}× the time of copying the map ({:.2}× on one thread); the 3×3 white top-hat {:.2}× \
         the erosion's ({:.2}× on one thread)",
        e3.0 / copy.0,
        e3.1 / copy.1,
        th.0 / e3.0,
        th.1 / e3.1
    );
    let _ = std::fs::remove_dir_all(&dir);
}
