//! Fuzzing the readers on stable Rust: the seed corpus (`tests/corpus/`: a small valid file of every format and the
//! crafted files of the hostile-input issue) mutated by a seeded generator — bit flips, interesting bytes and
//! words, truncation, splices, insertions — and every mutant loaded under a small [`ReadLimits`]. No input may
//! panic; what loads must be a consistent map within the limit. The structuring-element parser and the command
//! line's argument values are fuzzed the same way.
//!
//! The default run is a few thousand mutants; `TERRAIN_FUZZ_ITERS=1000000 cargo test -p terrain --test
//! integration fuzz_readers` runs longer (and `TERRAIN_FUZZ_SEED` picks another stream).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use terrain::io::{ReadLimits, load_with};
use terrain::morphology::StructuringElement;

fn env(name: &str, default: u64) -> u64 {
    std::env::var(name).ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

fn corpus() -> Vec<(String, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus");
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e != "md"))
        .map(|p| (p.extension().unwrap().to_str().unwrap().to_string(), std::fs::read(&p).unwrap()))
        .collect();
    files.sort();
    assert!(files.len() >= 10, "the corpus is in tests/corpus");
    files
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("terrain-fuzz-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

const INTERESTING_U32: [u32; 10] = [0, 1, 2, 255, 256, 65535, 65536, 0x7fff_ffff, 0x8000_0000, 0xffff_ffff];
const INTERESTING_U8: [u8; 6] = [0, 1, 0x7f, 0x80, 0xfe, 0xff];

/// One to four mutations of `data`.
fn mutate(rng: &mut ChaCha8Rng, data: &mut Vec<u8>, donor: &[u8]) {
    for _ in 0..1 + rng.next_u32() % 4 {
        let len = data.len().max(1);
        let at = rng.next_u32() as usize % len;
        match rng.next_u32() % 8 {
            0 | 1 => {
                if let Some(b) = data.get_mut(at) {
                    *b ^= 1 << (rng.next_u32() % 8);
                }
            }
            2 => {
                if let Some(b) = data.get_mut(at) {
                    *b = INTERESTING_U8[rng.next_u32() as usize % INTERESTING_U8.len()];
                }
            }
            3 => {
                let w = INTERESTING_U32[rng.next_u32() as usize % INTERESTING_U32.len()];
                let bytes = if rng.next_u32().is_multiple_of(2) { w.to_be_bytes() } else { w.to_le_bytes() };
                for (k, b) in bytes.iter().enumerate() {
                    if let Some(d) = data.get_mut(at + k) {
                        *d = *b;
                    }
                }
            }
            4 => data.truncate(at),
            5 => {
                let n = (rng.next_u32() % 16) as usize;
                let bytes: Vec<u8> = (0..n).map(|_| rng.next_u32() as u8).collect();
                data.splice(at.min(data.len())..at.min(data.len()), bytes);
            }
            6 => {
                // A splice of another corpus file.
                if !donor.is_empty() {
                    let from = rng.next_u32() as usize % donor.len();
                    let n = (rng.next_u32() as usize % 64).min(donor.len() - from);
                    let end = (at + n).min(data.len());
                    data.splice(at.min(data.len())..end, donor[from..from + n].iter().copied());
                }
            }
            _ => {
                // Duplicate a chunk (a repeated PNG chunk, a doubled header field).
                let n = (rng.next_u32() as usize % 32).min(data.len().saturating_sub(at));
                let piece = data[at..at + n].to_vec();
                data.splice(at..at, piece);
            }
        }
    }
}

/// Loads `path` under `limits`, checking that a success is a consistent map within them.
fn load_checked(path: &Path, limits: &ReadLimits) -> Result<(), String> {
    match catch_unwind(AssertUnwindSafe(|| load_with(path, limits))) {
        Err(_) => Err("panicked".into()),
        Ok(Err(_)) => Ok(()),
        Ok(Ok(m)) => {
            let cells = m.width() * m.height();
            if cells != m.data().len() || cells > limits.max_cells {
                return Err(format!("{}×{} map with {} heights", m.width(), m.height(), m.data().len()));
            }
            if !(m.cell_size().is_finite() && m.cell_size() > 0.0) {
                return Err(format!("cell size {}", m.cell_size()));
            }
            if let Some(mask) = m.nodata()
                && (mask.len() != cells || mask.iter().all(|b| *b))
            {
                return Err(format!("a mask of {} cells, all nodata: {}", mask.len(), mask.iter().all(|b| *b)));
            }
            Ok(())
        }
    }
}

#[test]
fn every_seed_loads_or_is_refused_without_panicking() {
    let dir = scratch("seeds");
    let limits = ReadLimits { max_cells: 1 << 20, ..ReadLimits::default() };
    for (k, (ext, bytes)) in corpus().iter().enumerate() {
        let p = dir.join(format!("seed{k}.{ext}"));
        std::fs::write(&p, bytes).unwrap();
        load_checked(&p, &limits).unwrap_or_else(|e| panic!("seed {k} ({ext}): {e}"));
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn mutated_files_never_panic_and_what_loads_is_within_the_limit() {
    let files = corpus();
    let iters = env("TERRAIN_FUZZ_ITERS", 3000);
    let mut rng = ChaCha8Rng::seed_from_u64(env("TERRAIN_FUZZ_SEED", 12));
    let dir = scratch("mutants");
    let limits = ReadLimits { max_cells: 1 << 20, ..ReadLimits::default() };
    let silence = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut failures = Vec::new();
    let mut loaded = 0;
    for n in 0..iters {
        let (ext, seed) = &files[rng.next_u32() as usize % files.len()];
        let donor = &files[rng.next_u32() as usize % files.len()].1;
        let mut data = seed.clone();
        mutate(&mut rng, &mut data, donor);
        let p = dir.join(format!("m.{ext}"));
        std::fs::write(&p, &data).unwrap();
        // Every third mutant chooses a band, so multi-band files are read (and their band checked) too.
        let band = (n % 3 == 2).then_some(1 + (n / 3 % 3) as u16);
        match load_checked(&p, &ReadLimits { band, ..limits }) {
            Ok(()) => loaded += 1,
            Err(e) => {
                let keep = dir.join(format!("failure{n}.{ext}"));
                std::fs::write(&keep, &data).unwrap();
                failures.push(format!("mutant {n} ({ext}, kept as {}): {e}", keep.display()));
            }
        }
    }
    std::panic::set_hook(silence);
    assert!(failures.is_empty(), "{} of {iters} mutants failed:\n{}", failures.len(), failures.join("\n"));
    assert!(loaded > 0);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn structuring_element_strings_parse_or_are_refused_and_stay_bounded() {
    let iters = env("TERRAIN_FUZZ_ITERS", 3000);
    let mut rng = ChaCha8Rng::seed_from_u64(env("TERRAIN_FUZZ_SEED", 12) + 1);
    let kinds = ["disc", "square", "ball", "Disc", "", "disc:", ":", "square:3:4"];
    let values = [
        "1",
        "0",
        "-1",
        "1.5",
        "3",
        "1e30",
        "1e-30",
        "NaN",
        "inf",
        "-inf",
        "18446744073709551615",
        "1099511627776",
        "0x10",
        " 2",
        "2 ",
        "",
        "٣",
        "1e309",
        "4294967297",
    ];
    for _ in 0..iters {
        let s = match rng.next_u32() % 3 {
            0 => format!(
                "{}:{}",
                kinds[rng.next_u32() as usize % kinds.len()],
                values[rng.next_u32() as usize % values.len()]
            ),
            1 => (0..rng.next_u32() % 12).map(|_| char::from(32 + (rng.next_u32() % 95) as u8)).collect(),
            _ => {
                let v = f64::from_bits(rng.next_u64());
                format!("{}:{v}", kinds[rng.next_u32() as usize % 3])
            }
        };
        let parsed = catch_unwind(|| s.parse::<StructuringElement>());
        let Ok(parsed) = parsed else { panic!("{s:?} panicked") };
        if let Ok(se) = parsed {
            let offsets =
                catch_unwind(|| se.offsets_within(64, 48)).unwrap_or_else(|_| panic!("{s:?} offsets panicked"));
            if let Ok(o) = offsets {
                assert!(o.len() <= 127 * 95, "{s:?}: {} offsets for a 64×48 map", o.len());
            }
        }
    }
}

#[test]
fn the_command_line_exits_with_an_error_never_a_crash_on_strange_values() {
    let exe = env!("CARGO_BIN_EXE_terrain");
    let dir = scratch("cli");
    let map = dir.join("m.npy");
    let seed = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/small.npy");
    std::fs::copy(seed, &map).unwrap();
    let m = map.to_str().unwrap();
    let out = dir.join("o.npy");
    let o = out.to_str().unwrap();
    let odd = ["0", "-1", "1e30", "NaN", "inf", "18446744073709551616", "4294967297", "", "disc:1e30", "x"];
    let mut cases: Vec<Vec<String>> = Vec::new();
    for v in odd {
        cases.push(vec!["generate".into(), "--size".into(), v.into(), "--out".into(), o.into()]);
        cases.push(vec![
            "generate".into(),
            "--size".into(),
            "9".into(),
            "--roughness".into(),
            v.into(),
            "--out".into(),
            o.into(),
        ]);
        cases.push(vec!["filter".into(), "--se".into(), v.into(), "erosion".into(), m.into(), o.into()]);
        cases.push(vec!["filter".into(), "--se".into(), format!("square:{v}"), "dilation".into(), m.into(), o.into()]);
        cases.push(vec!["info".into(), v.into()]);
        cases.push(vec!["info".into(), "--band".into(), v.into(), m.into()]);
        cases.push(vec!["d8".into(), m.into(), "--out".into(), o.into(), "--encoding".into(), v.into()]);
        cases.push(vec!["d8".into(), m.into(), "--out".into(), format!("{o}.{v}")]);
        cases.push(vec!["accumulation".into(), v.into(), "--out".into(), o.into()]);
    }
    cases.push(vec![
        "filter".into(),
        "--se".into(),
        "disc:1e6".into(),
        "erosion".into(),
        "/nonexistent.npy".into(),
        o.into(),
    ]);
    for args in cases {
        let r = std::process::Command::new(exe).args(&args).output().unwrap();
        let code = r.status.code();
        assert!(
            matches!(code, Some(0..=2)),
            "terrain {args:?} ended with {:?}: {}",
            r.status,
            String::from_utf8_lossy(&r.stderr)
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
