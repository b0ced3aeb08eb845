//! Real files: the Jacksboro DEM as .npy and as GeoTIFF (float32 and int16 with nodata), and the command-line tool.

use std::path::{Path, PathBuf};
use std::process::Command;

fn here(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

#[test]
fn the_real_dem_loads() {
    let m = terrain::io::load(here("tests/data/jacksboro_fault_dem.npy")).unwrap();
    assert_eq!((m.width(), m.height()), (403, 344));
    assert_eq!(m.min_max(), (236.0, 1076.0));
}

#[test]
fn geotiffs_keep_nodata_as_a_mask() {
    let npy = terrain::io::load(here("tests/data/jacksboro_fault_dem.npy")).unwrap();
    for f in ["tests/fixtures/dem_f32.tif", "tests/fixtures/dem_i16.tif"] {
        let m = terrain::io::load(here(f)).unwrap();
        assert_eq!((m.width(), m.height()), (50, 40), "{f}");
        assert_eq!(m.cell_size(), 30.0);
        let mask = m.nodata().expect("nodata cells");
        assert_eq!(mask.iter().filter(|b| **b).count(), 2);
        assert!(mask[0] && mask[5 * 50 + 7]);
        for y in 0..40 {
            for x in 0..50 {
                if !mask[y * 50 + x] {
                    assert_eq!(m.at(x, y), npy.at(x, y), "{f} at ({x}, {y})");
                }
            }
        }
        let (lo, _) = m.min_max();
        assert!(lo > 0.0, "nodata is not a height");
    }
}

#[test]
fn the_command_line_tool() {
    let bin = env!("CARGO_BIN_EXE_terrain");
    let dir = std::env::temp_dir().join(format!("terrain-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let map = dir.join("t.npy");
    let ok = |args: &[&str]| {
        let out = Command::new(bin).args(args).output().unwrap();
        assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8(out.stdout).unwrap()
    };
    ok(&["generate", "--size", "33", "--seed", "5", "--method", "diamond-square", "--out", map.to_str().unwrap()]);
    let info = ok(&["info", map.to_str().unwrap()]);
    assert!(info.contains("33×33"), "{info}");
    let filtered = dir.join("f.r32");
    ok(&["filter", "gradient", "--se", "square:3", map.to_str().unwrap(), filtered.to_str().unwrap()]);
    let g = terrain::io::load(&filtered).unwrap();
    let want = terrain::morphology::apply(
        &terrain::io::load(&map).unwrap(),
        terrain::morphology::MorphOp::Gradient,
        &terrain::morphology::StructuringElement::Square(3),
    )
    .unwrap();
    assert_eq!(g.data(), want.data());
    ok(&["mesh", map.to_str().unwrap(), "--out", dir.join("m.obj").to_str().unwrap()]);
    let glb = dir.join("m.glb");
    ok(&["mesh", map.to_str().unwrap(), "--out", glb.to_str().unwrap()]);
    let bytes = std::fs::read(&glb).unwrap();
    let doc = gltf::Gltf::from_slice(&bytes).unwrap();
    let blob = doc.blob.clone().unwrap();
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    let reader = prim.reader(|_| Some(&blob[..]));
    let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    assert_eq!(positions.len(), 33 * 33);
    let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
    assert_eq!(indices.len(), 32 * 32 * 6);
    let src = terrain::io::load(&map).unwrap();
    assert_eq!(positions[34][1], src.at(1, 1), "heights survive the round trip");
    let ws = ok(&[
        "watershed",
        map.to_str().unwrap(),
        "--out",
        dir.join("w.npy").to_str().unwrap(),
        "--lines",
        dir.join("l.npy").to_str().unwrap(),
    ]);
    assert!(ws.contains("basins"), "{ws}");
    let flood =
        ok(&["watershed", map.to_str().unwrap(), "--method", "flood", "--out", dir.join("f.npy").to_str().unwrap()]);
    assert!(flood.contains("basins"), "{flood}");
    let fill = ok(&["fill", map.to_str().unwrap(), "--out", dir.join("filled.npy").to_str().unwrap()]);
    assert!(fill.contains("depressions"), "{fill}");
    let out = Command::new(bin)
        .args(["filter", "erosion", "--se", "disc:-1", map.to_str().unwrap(), "x.npy"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("structuring element"));
    let out = Command::new(bin).args(["generate", "--size", "30", "--out", "x.png"]).output().unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("2^n + 1"));
}
