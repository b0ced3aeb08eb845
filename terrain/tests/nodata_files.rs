//! Files keep the nodata mask: .npy (NaN), 16-bit PNG (value 0 reserved), GeoTIFF (GDAL nodata tag, georeference
//! kept) and .asc round trips, `terrain info` of a written file, maps with no data refused with a typed error; TIFF
//! sample types, bands and geographic rasters (fixtures by `tests/fixtures/make_tiff_sample_fixtures.py`).

use std::path::{Path, PathBuf};
use std::process::Command;

use terrain::georeference::metres_per_degree;
use terrain::io::{ReadLimits, load, load_with, save};
use terrain::{HeightMap, TerrainError};

fn here(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("terrain-nodata-files-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// The nodata fixture: a Jacksboro crop with a ragged nodata border and holes.
fn holed() -> HeightMap {
    load(here("tests/fixtures/nodata/dem.input.npy")).unwrap()
}

fn count(m: &HeightMap) -> usize {
    m.nodata().map_or(0, |k| k.iter().filter(|b| **b).count())
}

#[test]
fn every_writer_keeps_the_mask() {
    // Square, for .r32.
    let full = holed();
    let side = full.height().min(full.width());
    let (data, mask): (Vec<f32>, Vec<bool>) = (0..side * side)
        .map(|i| (full.at(i % side, i / side), full.nodata().unwrap()[(i / side) * full.width() + i % side]))
        .unzip();
    let m = HeightMap::new(side, side, data, 1.0).unwrap().with_nodata(mask).unwrap();
    let mask = m.nodata().unwrap();
    assert!(count(&m) > 100);
    let (lo, hi) = m.min_max();
    for ext in ["npy", "tif", "asc", "png", "r32"] {
        let p = tmp(&format!("holed.{ext}"));
        save(&m, &p).unwrap();
        let back = load(&p).unwrap();
        assert_eq!(back.nodata(), Some(mask), "{ext}: the mask survives");
        let tol = if ext == "png" { (hi - lo) / 65534.0 * 0.5 + 1e-3 } else { 0.0 };
        for i in (0..mask.len()).filter(|&i| !mask[i]) {
            assert!((back.data()[i] - m.data()[i]).abs() <= tol, "{ext}: cell {i}");
        }
        assert_eq!(back.min_max().0, lo, "{ext}: the lowest data cell is data");
    }
    // The .npy holds NaN exactly at the nodata cells.
    let bytes = std::fs::read(tmp("holed.npy")).unwrap();
    let npy = npyz::NpyFile::new(&bytes[..]).unwrap();
    let raw: Vec<f32> = npy.into_vec().unwrap();
    assert!(raw.iter().zip(mask).all(|(v, m)| v.is_nan() == *m));
    // A map without nodata writes a PNG over the whole 0..65535 and no nodata chunk.
    let plain = load(here("tests/fixtures/watershed/dem.input.npy")).unwrap();
    let p = tmp("plain.png");
    save(&plain, &p).unwrap();
    let back = load(&p).unwrap();
    assert!(back.nodata().is_none());
    assert_eq!(back.min_max(), plain.min_max());
}

#[test]
fn geotiffs_keep_their_georeference_and_nodata() {
    let src = here("tests/fixtures/dem_f32.tif");
    let m = load(&src).unwrap();
    let g = m.georeference().expect("a GeoTIFF's tags").clone();
    assert_eq!(g.pixel_scale.as_deref(), Some(&[30.0, 30.0, 0.0][..]));
    // A filtered map keeps the georeference, and writes it.
    let eroded = terrain::morphology::apply(
        &m,
        terrain::morphology::MorphOp::Erosion,
        &terrain::morphology::StructuringElement::Disc(1.5),
    )
    .unwrap();
    assert_eq!(eroded.georeference(), Some(&g));
    let p = tmp("eroded.tif");
    save(&eroded, &p).unwrap();
    let back = load(&p).unwrap();
    assert_eq!(back.georeference(), Some(&g));
    assert_eq!((back.nodata(), back.data(), back.cell_size()), (eroded.nodata(), eroded.data(), 30.0));
    // A geographic raster: the tags (degrees) are written back as read.
    let geo = load(here("tests/fixtures/geographic_i16.tif")).unwrap();
    let p = tmp("geo.tif");
    save(&geo, &p).unwrap();
    let back = load(&p).unwrap();
    assert_eq!(back.georeference(), geo.georeference());
    assert_eq!(back.cell_size(), geo.cell_size());
    // A map with no georeference writes its cell size as the pixel scale.
    let plain = HeightMap::new(3, 2, vec![1.0, 2.0, 3.0, 4.0, 5.0, -9999.0], 2.5).unwrap();
    let p = tmp("plain.tif");
    save(&plain, &p).unwrap();
    let back = load(&p).unwrap();
    assert_eq!((back.data(), back.cell_size()), (plain.data(), 2.5));
    assert!(back.nodata().is_none(), "-9999 is a height here: no nodata tag is written");
}

#[test]
fn a_map_with_no_data_is_a_typed_error() {
    let all_nan = HeightMap::flat(4, 3, 1.0).unwrap();
    let q = tmp("nan.npy");
    save(&all_nan, &q).unwrap();
    // Overwrite every value with NaN.
    let mut bytes = std::fs::read(&q).unwrap();
    let n = bytes.len();
    for c in bytes[n - 48..].chunks_exact_mut(4) {
        c.copy_from_slice(&f32::NAN.to_le_bytes());
    }
    std::fs::write(&q, &bytes).unwrap();
    let e = load(&q).unwrap_err();
    assert!(matches!(e, TerrainError::AllNodata { width: 4, height: 3 }), "{e}");
    assert!(e.to_string().contains("no data cell"), "{e}");
    let asc = tmp("nodata.asc");
    std::fs::write(&asc, "ncols 2\nnrows 1\ncellsize 1\nNODATA_value -1\n-1 -1\n").unwrap();
    assert!(matches!(load(&asc), Err(TerrainError::AllNodata { .. })));
    assert!(matches!(
        HeightMap::flat(2, 2, 0.0).unwrap().with_nodata(vec![true; 4]),
        Err(TerrainError::AllNodata { .. })
    ));
}

#[test]
fn tiffs_of_every_integer_sample_type() {
    let dem = load(here("tests/data/jacksboro_fault_dem.npy")).unwrap();
    type Expect = fn(f32) -> f32;
    let cases: [(&str, Expect); 3] =
        [("dem_u8.tif", |h| (h - 200.0).clamp(1.0, 255.0)), ("dem_u16.tif", |h| h), ("dem_i32.tif", |h| h * 1000.0)];
    for (f, want) in cases {
        let m = load(here(&format!("tests/fixtures/{f}"))).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!((m.width(), m.height(), m.cell_size()), (16, 12, 30.0), "{f}");
        let mask = m.nodata().expect("nodata cells");
        assert_eq!(count(&m), 2, "{f}");
        assert!(mask[0] && mask[3 * 16 + 5], "{f}");
        for y in 0..12 {
            for x in 0..16 {
                if !mask[y * 16 + x] {
                    assert_eq!(m.at(x, y), want(dem.at(x, y)), "{f} at ({x}, {y})");
                }
            }
        }
    }
}

#[test]
fn a_multi_band_tiff_needs_a_band() {
    let dem = load(here("tests/data/jacksboro_fault_dem.npy")).unwrap();
    for f in ["bands_chunky_u8.tif", "bands_planar_u16.tif"] {
        let p = here(&format!("tests/fixtures/{f}"));
        let e = load(&p).unwrap_err();
        assert!(matches!(e, TerrainError::MultiBand { bands: 3, .. }), "{f}: {e}");
        assert!(e.to_string().contains("3 bands"), "{e}");
        let band = |b| load_with(&p, &ReadLimits { band: Some(b), ..ReadLimits::default() });
        let (b1, b2, b3) = (band(1).unwrap(), band(2).unwrap(), band(3).unwrap());
        assert!(b3.data().iter().all(|v| *v == 7.0), "{f}: band 3");
        for y in 0..12 {
            for x in 0..16 {
                let h = dem.at(x, y);
                assert_eq!(b1.at(x, y), (h - 200.0).clamp(0.0, 255.0), "{f}: band 1 at ({x}, {y})");
                assert_eq!(b2.at(x, y), (h / 2.0).floor().min(255.0), "{f}: band 2 at ({x}, {y})");
            }
        }
        for b in [0, 4] {
            assert!(matches!(band(b), Err(TerrainError::InvalidParameter { name: "band", .. })), "{f}: band {b}");
        }
    }
    let bin = env!("CARGO_BIN_EXE_terrain");
    let planar = here("tests/fixtures/bands_planar_u16.tif");
    let out = Command::new(bin).arg("info").arg(&planar).output().unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("3 bands"));
    let out = Command::new(bin).args(["info", "--band", "3"]).arg(&planar).output().unwrap();
    assert!(out.status.success() && String::from_utf8_lossy(&out.stdout).contains("heights 7 .. 7"));
    // A band of a single-band file: only band 1 exists.
    let single = here("tests/fixtures/dem_u16.tif");
    assert!(load_with(&single, &ReadLimits { band: Some(1), ..ReadLimits::default() }).is_ok());
    assert!(load_with(&single, &ReadLimits { band: Some(2), ..ReadLimits::default() }).is_err());
}

#[test]
fn a_geographic_raster_gets_metres() {
    let m = load(here("tests/fixtures/geographic_i16.tif")).unwrap();
    let g = m.georeference().unwrap();
    assert!(g.is_geographic());
    let lat = 33.25 - 6.0 / 3600.0;
    assert!((g.centre_latitude(m.height()).unwrap() - lat).abs() < 1e-12);
    let (lon_m, lat_m) = metres_per_degree(lat);
    let want = ((lon_m + lat_m) / 2.0 / 3600.0) as f32;
    assert_eq!(m.cell_size(), want);
    assert!((28.0..29.0).contains(&m.cell_size()), "{}", m.cell_size());
    assert_eq!(count(&m), 1);
    let bin = env!("CARGO_BIN_EXE_terrain");
    let out = Command::new(bin).arg("info").arg(here("tests/fixtures/geographic_i16.tif")).output().unwrap();
    let info = String::from_utf8_lossy(&out.stdout);
    assert!(info.contains("geographic") && info.contains("33.2483"), "{info}");
    // A projected raster keeps its pixel scale.
    assert_eq!(load(here("tests/fixtures/dem_u16.tif")).unwrap().cell_size(), 30.0);
}

#[test]
fn the_command_line_keeps_nodata_and_writes_flow() {
    let bin = env!("CARGO_BIN_EXE_terrain");
    let run = |args: &[&str]| Command::new(bin).args(args).output().unwrap();
    let ok = |args: &[&str]| {
        let out = run(args);
        assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8(out.stdout).unwrap()
    };
    let input = here("tests/fixtures/nodata/dem.input.npy");
    let input = input.to_str().unwrap();
    let nodata = count(&holed());
    let want = format!("{nodata} nodata cells");
    assert!(ok(&["info", input]).contains(&want));
    for ext in ["npy", "tif", "png", "asc"] {
        let out = tmp(&format!("cli-eroded.{ext}"));
        ok(&["filter", "erosion", "--se", "disc:1.5", input, out.to_str().unwrap()]);
        let info = ok(&["info", out.to_str().unwrap()]);
        assert!(info.contains(&want), "{ext}: {info}");
    }
    // Fill, then D8 and accumulation on the filled map.
    let filled = tmp("cli-filled.npy");
    ok(&["fill", input, "--out", filled.to_str().unwrap()]);
    let f = load(&filled).unwrap();
    let to = terrain::depressions::d8_directions(&f);
    for (encoding, esri) in [("esri", true), ("richdem", false)] {
        let dirs = tmp(&format!("cli-d8-{encoding}.npy"));
        ok(&["d8", filled.to_str().unwrap(), "--out", dirs.to_str().unwrap(), "--encoding", encoding]);
        let d = load(&dirs).unwrap();
        assert_eq!(d.nodata(), f.nodata());
        let enc = if esri { terrain::d8_codes::D8Encoding::Esri } else { terrain::d8_codes::D8Encoding::Richdem };
        let codes = terrain::d8_codes::d8_codes(&to, f.width(), enc).unwrap();
        let mask = f.nodata().unwrap();
        assert!((0..mask.len()).all(|i| mask[i] || d.data()[i] == codes[i] as f32), "{encoding}");
        let allowed: &[f32] =
            if esri { &[0., 1., 2., 4., 8., 16., 32., 64., 128.] } else { &[0., 1., 2., 3., 4., 5., 6., 7., 8.] };
        assert!((0..mask.len()).all(|i| mask[i] || allowed.contains(&d.data()[i])), "{encoding}");
    }
    let acc = tmp("cli-acc.npy");
    ok(&["accumulation", filled.to_str().unwrap(), "--out", acc.to_str().unwrap()]);
    let a = load(&acc).unwrap();
    assert_eq!(a.nodata(), f.nodata());
    let want = terrain::depressions::flow_accumulation(&f);
    let mask = f.nodata().unwrap();
    assert!((0..mask.len()).all(|i| mask[i] || a.data()[i] == want[i] as f32));
    let out = run(&["d8", input, "--out", "x.npy", "--encoding", "arcgis"]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("esri or richdem"));
    // Unknown extensions: each command names what it can write.
    let out = run(&["filter", "erosion", "--se", "disc:1", input, "x.xyz"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains(".tif") && err.contains(".asc") && !err.contains(".json"), "{err}");
    let out = run(&["mesh", input, "--out", "x.stl"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains(".obj or .glb"), "{err}");
    let out = run(&["generate", "--size", "5", "--out", "x.xyz"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains(".json"), "{err}");
}
