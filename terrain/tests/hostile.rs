//! Hostile input: every case here used to panic, abort on allocation or wrap silently; each is now a typed error
//! or a documented result.

use std::process::Command;

use terrain::depressions::{fill_depressions, merge_tree};
use terrain::grid::surface_at;
use terrain::morphology::{MorphOp, StructuringElement, apply};
use terrain::watershed::watershed_lines;
use terrain::{FractalParams, HeightMap, TerrainError};

fn hills() -> HeightMap {
    let data = (0..17 * 13).map(|i| ((i * 37 % 23) as f32) * 0.5).collect();
    HeightMap::new(17, 13, data, 1.0).unwrap()
}

fn dir() -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("terrain-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn sizes_that_overflow_or_exceed_the_limit_are_refused_before_allocating() {
    assert!(matches!(HeightMap::new(1 << 32, 1 << 32, vec![], 1.0), Err(TerrainError::TooLarge { .. })));
    assert!(matches!(HeightMap::flat(1 << 32, 1 << 32, 0.0), Err(TerrainError::TooLarge { .. })));
    assert!(matches!(HeightMap::flat(200_000, 200_000, 0.0), Err(TerrainError::TooLarge { .. })));
    assert_eq!(FractalParams::new(64, 0).size(), usize::MAX, "saturates instead of overflowing");
    assert!(terrain::generate(&FractalParams::new(64, 0)).is_err());
    let huge = StructuringElement::Footprint { width: usize::MAX, height: 2, mask: vec![true] };
    assert!(huge.validate().is_err());
    assert!(apply(&hills(), MorphOp::Erosion, &huge).is_err());
}

#[test]
fn elements_larger_than_the_map_equal_the_map_sized_one() {
    let m = hills();
    let (lo, hi) = m.min_max();
    for se in [
        StructuringElement::Disc(30_000.0),
        StructuringElement::Disc(1e30),
        StructuringElement::Square(1 << 40),
        StructuringElement::Square(usize::MAX),
    ] {
        let d = apply(&m, MorphOp::Dilation, &se).unwrap();
        assert!(d.data().iter().all(|&v| v == hi), "{se:?}: every cell sees the highest");
        let e = apply(&m, MorphOp::Erosion, &se).unwrap();
        assert!(e.data().iter().all(|&v| v == lo), "{se:?}");
        // And the filled result of it is sane (filling used to panic on the +inf heights a wrapped square gave).
        let f = fill_depressions(&d);
        assert_eq!(f.data(), d.data());
    }
    // The same as the element clipped to the map.
    let big = apply(&m, MorphOp::Closing, &StructuringElement::Disc(1e6)).unwrap();
    let side = apply(&m, MorphOp::Closing, &StructuringElement::Disc(30.0)).unwrap();
    assert_eq!(big.data(), side.data());
    for s in ["disc:nan", "disc:inf", "disc:-1", "square:0", "ball:1e400"] {
        assert!(s.parse::<StructuringElement>().is_err(), "{s}");
    }
    assert!("disc:1e30".parse::<StructuringElement>().is_ok(), "valid; bounded when applied");
    assert!(StructuringElement::Disc(1e30).offsets().is_err(), "too many offsets without a map");
}

#[test]
fn grids_and_trees_give_results_not_panics() {
    let labels = vec![1u32, 1, 2, 2, 1, 2];
    assert_eq!(watershed_lines(&labels, 0), vec![false; 6]);
    assert_eq!(watershed_lines(&labels, 4).len(), 6);
    let t = merge_tree(&hills());
    assert_eq!(t.drain_level(usize::MAX), None);
    assert_eq!(t.drain_level(t.minima.len()), None);
    // Extreme heights and cell sizes: a finite unit normal.
    let m = HeightMap::new(2, 2, vec![-3e38, 3e38, 3e38, -3e38], 1.0).unwrap();
    let s = surface_at(&m, 0.3, 0.6).unwrap();
    assert!(s.normal.is_finite() && (s.normal.length() - 1.0).abs() < 1e-5, "{:?}", s.normal);
    let m = HeightMap::new(2, 2, vec![0.0, 1.0, 2.0, 3.0], 1e-30).unwrap();
    let s = surface_at(&m, 0.3e-30, 0.6e-30).unwrap();
    assert!(s.normal.is_finite() && s.slope_x.is_finite() && s.slope_z.is_finite(), "{s:?}");
}

/// A PNG holding only a signature, an IHDR declaring `w × h` 16-bit grey pixels, and IEND.
fn png_header(w: u32, h: u32) -> Vec<u8> {
    let mut out = vec![0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
    let mut chunk = |kind: &[u8; 4], data: &[u8]| {
        out.extend((data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend(data);
        out.extend(&body);
        out.extend(crc32fast::hash(&body).to_be_bytes());
    };
    let mut ihdr = Vec::new();
    ihdr.extend(w.to_be_bytes());
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([16, 0, 0, 0, 0]);
    chunk(b"IHDR", &ihdr);
    // An empty zlib stream: the decoder gets past the header to the first data.
    chunk(b"IDAT", &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01]);
    chunk(b"IEND", &[]);
    out
}

/// A `.npy` file of `header` (a Python dict literal) and `data` bytes.
fn npy(header: &str, data: &[u8]) -> Vec<u8> {
    let mut h = header.to_string();
    while !(10 + h.len() + 1).is_multiple_of(64) {
        h.push(' ');
    }
    h.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((h.len() as u16).to_le_bytes());
    out.extend(h.as_bytes());
    out.extend(data);
    out
}

#[test]
fn file_headers_are_checked_before_anything_is_allocated() {
    let d = dir();
    for (name, bytes) in [
        ("big.png", png_header(65535, 65535)),
        ("huge.png", png_header(200_000, 200_000)),
        ("wrap.npy", npy("{'descr': '<f4', 'fortran_order': False, 'shape': (4294967296, 4294967296), }", &[0; 16])),
        ("long.npy", npy("{'descr': '<f4', 'fortran_order': False, 'shape': (100000, 100000), }", &[0; 64])),
        ("short.npy", npy("{'descr': '<f8', 'fortran_order': False, 'shape': (3, 3), }", &[0; 64])),
    ] {
        let p = d.join(name);
        std::fs::write(&p, &bytes).unwrap();
        match terrain::io::load(&p) {
            Err(TerrainError::Format { reason, .. }) => assert!(!reason.is_empty()),
            other => panic!("{name}: {other:?}"),
        }
        // The command line says so and exits with its error status (not an abort).
        let out = Command::new(env!("CARGO_BIN_EXE_terrain")).args(["info", p.to_str().unwrap()]).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {err}");
        assert!(err.contains("error") && !err.contains("panicked"), "{name}: {err}");
    }
    // A configurable limit.
    let ok = d.join("ok.npy");
    terrain::io::save(&hills(), &ok).unwrap();
    assert!(terrain::io::load(&ok).is_ok());
    let tight = terrain::io::ReadLimits { max_cells: 100, ..Default::default() };
    assert!(terrain::io::load_with(&ok, &tight).is_err(), "17 × 13 cells are more than 100");
    // A missing input with an enormous element: a clear error, at once.
    let out = Command::new(env!("CARGO_BIN_EXE_terrain"))
        .args(["filter", "dilation", "--se", "disc:1e6", "/nonexistent.npy", "/tmp/x.npy"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    std::fs::remove_dir_all(&d).ok();
}
