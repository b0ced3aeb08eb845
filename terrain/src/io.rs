//! Height-map files, chosen by extension: 16-bit greyscale PNG (default; the height range rides in text chunks so a
//! round trip is exact to 1/65535 of it), 8-bit PNG, any image (colour → luminance), raw little-endian f32 `.r32`
//! (square, NaN = nodata), NumPy `.npy` (2-D f32 or f64, NaN = nodata), GeoTIFF DEMs (any integer or float samples, the GDAL
//! nodata value kept as a mask and the georeference kept on the map; written as float32), ESRI ASCII grids `.asc`
//! (read and written, with their NODATA_value), and the generator's parameters as `.json`.

use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::Path;

mod ascii_grid;
mod geotiff;

use crate::error::{Result, TerrainError};
use crate::generate::{FractalParams, generate};
use crate::heightmap::HeightMap;

const KEY_MIN: &str = "terrain:min";
const KEY_MAX: &str = "terrain:max";
const KEY_CELL: &str = "terrain:cell-size";
/// Present (value "0") when value 0 marks nodata cells and data cells span 1..=65535.
const KEY_NODATA: &str = "terrain:nodata";

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> TerrainError + '_ {
    move |source| TerrainError::Io { path: path.to_path_buf(), source }
}

fn format_err(path: &Path, reason: impl Into<String>) -> TerrainError {
    TerrainError::Format { path: path.to_path_buf(), reason: reason.into() }
}

fn extension(path: &Path) -> String {
    path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase()
}

/// What a reader may allocate, and which band it reads: the most cells a file may declare. A header is checked
/// against it and against the file's length (a compressed image cannot hold more than ~1032 raw bytes per
/// compressed byte) before any buffer is allocated, and refused with the size in the message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReadLimits {
    /// The most cells (width × height) a map may have.
    pub max_cells: usize,
    /// The band (from 1) of a multi-band GeoTIFF to read; `None` refuses a multi-band file with
    /// [`TerrainError::MultiBand`] rather than reading one band silently.
    pub band: Option<u16>,
}

impl Default for ReadLimits {
    fn default() -> Self {
        ReadLimits { max_cells: crate::heightmap::MAX_CELLS, band: None }
    }
}

/// Deflate's largest expansion, raw bytes per compressed byte (with a margin).
const INFLATE_RATIO: u64 = 1100;

/// Refuses a header's `width × height` cells of `bytes_per_cell` raw bytes that overflow, exceed the limit, or
/// need more raw bytes than `max_raw` (what the file can hold).
fn check_header(path: &Path, width: u64, height: u64, bytes_per_cell: u64, max_raw: u64, l: &ReadLimits) -> Result<()> {
    crate::heightmap::checked_cells(width, height, l.max_cells).map_err(|e| format_err(path, e.to_string()))?;
    let raw = width * height * bytes_per_cell;
    if raw > max_raw {
        return Err(format_err(
            path,
            format!("the header declares {width}×{height} cells ({raw} bytes) but the file can hold at most {max_raw}"),
        ));
    }
    Ok(())
}

/// Loads a height map; the format follows the extension (`.png` and other images, `.r32`, `.npy`, `.tif`/`.tiff`,
/// `.asc`, `.json` parameters). Reads within [`ReadLimits::default`].
pub fn load(path: impl AsRef<Path>) -> Result<HeightMap> {
    load_with(path, &ReadLimits::default())
}

/// Loads a height map within `limits`.
pub fn load_with(path: impl AsRef<Path>, limits: &ReadLimits) -> Result<HeightMap> {
    let path = path.as_ref();
    match extension(path).as_str() {
        "png" => load_png(path, limits),
        "jpg" | "jpeg" => load_image(path, limits),
        "r32" => load_r32(path, limits),
        "npy" => load_npy(path, limits),
        "tif" | "tiff" => geotiff::load(path, limits),
        "asc" => ascii_grid::load(path, limits),
        "json" => {
            let p = load_params(path)?;
            let side = p.size() as u64;
            crate::heightmap::checked_cells(side, side, limits.max_cells)?;
            generate(&p)
        }
        _ => Err(TerrainError::UnknownFormat { path: path.to_path_buf(), known: READS }),
    }
}

/// The extensions [`load`] reads, for messages.
pub const READS: &str = ".png, .jpg, .r32, .npy, .tif, .asc or .json";

/// The extensions [`save`] writes, for messages.
pub const WRITES: &str = ".png, .r32, .npy, .tif or .asc";

fn file_len(path: &Path) -> Result<u64> {
    Ok(std::fs::metadata(path).map_err(io_err(path))?.len())
}

/// Saves a height map; `.png` is 16-bit with the range stored (value 0 reserved for nodata when the map has some),
/// `.r32` needs a square map, `.r32` and `.npy` are f32 with NaN at nodata cells, `.tif` a float32 GeoTIFF
/// with the GDAL nodata tag and the map's georeference, `.asc` an ESRI grid with its NODATA_value.
pub fn save(map: &HeightMap, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    match extension(path).as_str() {
        "png" => save_png16(map, path),
        "r32" => save_r32(map, path),
        "npy" => save_npy(map, path),
        "asc" => ascii_grid::save(map, path),
        "tif" | "tiff" => geotiff::save(map, path),
        _ => Err(TerrainError::UnknownFormat { path: path.to_path_buf(), known: WRITES }),
    }
}

/// Writes a 16-bit greyscale PNG: heights scaled to 0..65535 over their range, which text chunks record. A map with
/// nodata cells writes them as 0 and its data cells over 1..65535, with a `terrain:nodata` text chunk saying 0 is
/// nodata.
pub fn save_png16(map: &HeightMap, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    let (lo, hi) = map.min_max();
    let span = if hi > lo { hi - lo } else { 1.0 };
    let mask = map.nodata();
    // With nodata, data cells take 1..=65535 and 0 marks nodata.
    let (base, steps) = if mask.is_some() { (1.0, 65534.0) } else { (0.0, 65535.0) };
    let mut bytes = Vec::with_capacity(map.data().len() * 2);
    for (i, h) in map.data().iter().enumerate() {
        let v = if mask.is_some_and(|m| m[i]) {
            0
        } else {
            (base + ((h - lo) / span * steps).round()).clamp(base, 65535.0) as u16
        };
        bytes.extend_from_slice(&v.to_be_bytes());
    }
    let file = File::create(path).map_err(io_err(path))?;
    let mut enc = png::Encoder::new(BufWriter::new(file), map.width() as u32, map.height() as u32);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Sixteen);
    let png_err = |e: png::EncodingError| format_err(path, e.to_string());
    // Full precision of the range: 9 significant digits round-trip any f32.
    enc.add_text_chunk(KEY_MIN.into(), format!("{lo:.9e}")).map_err(png_err)?;
    enc.add_text_chunk(KEY_MAX.into(), format!("{hi:.9e}")).map_err(png_err)?;
    enc.add_text_chunk(KEY_CELL.into(), format!("{:.9e}", map.cell_size())).map_err(png_err)?;
    if mask.is_some() {
        enc.add_text_chunk(KEY_NODATA.into(), "0".into()).map_err(png_err)?;
    }
    let mut w = enc.write_header().map_err(png_err)?;
    w.write_image_data(&bytes).map_err(png_err)?;
    w.finish().map_err(png_err)
}

/// Writes an 8-bit greyscale PNG over the height range (the thesis's height-map images); lossy, no range stored.
pub fn save_png8(map: &HeightMap, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    let (lo, hi) = map.min_max();
    let span = if hi > lo { hi - lo } else { 1.0 };
    let px: Vec<u8> = map.data().iter().map(|h| (((h - lo) / span) * 255.0).round().clamp(0.0, 255.0) as u8).collect();
    let img = image::GrayImage::from_raw(map.width() as u32, map.height() as u32, px).expect("sized to the map");
    img.save(path).map_err(|e| format_err(path, e.to_string()))
}

fn load_png(path: &Path, limits: &ReadLimits) -> Result<HeightMap> {
    let file = File::open(path).map_err(io_err(path))?;
    let len = file_len(path)?;
    let dec = png::Decoder::new(BufReader::new(file));
    let reader = dec.read_info().map_err(|e| format_err(path, e.to_string()))?;
    let info = reader.info();
    check_header(path, info.width as u64, info.height as u64, 1, len.saturating_mul(INFLATE_RATIO), limits)?;
    let text = |k: &str| {
        info.uncompressed_latin1_text.iter().find(|t| t.keyword == k).and_then(|t| t.text.trim().parse::<f32>().ok())
    };
    let (lo, hi, cell) = (text(KEY_MIN), text(KEY_MAX), text(KEY_CELL));
    let masked = text(KEY_NODATA) == Some(0.0);
    let ours = info.color_type == png::ColorType::Grayscale
        && info.bit_depth == png::BitDepth::Sixteen
        && lo.is_some()
        && hi.is_some();
    if !ours {
        drop(reader);
        return load_image(path, limits);
    }
    let (w, h) = (info.width as usize, info.height as usize);
    let mut reader = reader;
    let mut buf = vec![0u8; reader.output_buffer_size().ok_or_else(|| format_err(path, "image too large"))?];
    reader.next_frame(&mut buf).map_err(|e| format_err(path, e.to_string()))?;
    let (lo, hi) = (lo.unwrap_or(0.0), hi.unwrap_or(1.0));
    let span = if hi > lo { hi - lo } else { 0.0 };
    let cell = cell.filter(|c| *c > 0.0).unwrap_or(1.0);
    let values = buf.chunks_exact(2).take(w * h).map(|b| u16::from_be_bytes([b[0], b[1]]));
    if !masked {
        let data = values.map(|v| lo + v as f32 / 65535.0 * span).collect();
        return HeightMap::new(w, h, data, cell);
    }
    let (data, mask): (Vec<f32>, Vec<bool>) =
        values.map(|v| if v == 0 { (0.0, true) } else { (lo + (v - 1) as f32 / 65534.0 * span, false) }).unzip();
    HeightMap::new(w, h, data, cell)?.with_nodata(mask)
}

/// Any image the `image` crate decodes: converted to 16-bit luminance, heights in 0..1.
fn load_image(path: &Path, limits: &ReadLimits) -> Result<HeightMap> {
    let bad = |e: image::ImageError| format_err(path, format!("not a readable image: {e}"));
    let mut reader =
        image::ImageReader::open(path).map_err(io_err(path))?.with_guessed_format().map_err(io_err(path))?;
    let (w, h) = reader.into_dimensions().map_err(bad)?;
    check_header(path, w as u64, h as u64, 1, file_len(path)?.saturating_mul(INFLATE_RATIO), limits)?;
    reader = image::ImageReader::open(path).map_err(io_err(path))?.with_guessed_format().map_err(io_err(path))?;
    let mut l = image::Limits::default();
    // The decoded image (up to 4 channels of 16 bits) and its 16-bit luminance.
    l.max_alloc = Some((limits.max_cells as u64).saturating_mul(10));
    reader.limits(l);
    let img = reader.decode().map_err(bad)?;
    let luma = img.to_luma16();
    let (w, h) = (luma.width() as usize, luma.height() as usize);
    let data = luma.into_raw().into_iter().map(|v| v as f32 / 65535.0).collect();
    HeightMap::new(w, h, data, 1.0)
}

fn load_r32(path: &Path, limits: &ReadLimits) -> Result<HeightMap> {
    let len = file_len(path)?;
    if len / 4 > limits.max_cells as u64 {
        return Err(format_err(path, format!("{} values exceed the limit of {} cells", len / 4, limits.max_cells)));
    }
    let mut bytes = Vec::new();
    File::open(path).map_err(io_err(path))?.read_to_end(&mut bytes).map_err(io_err(path))?;
    if bytes.len() % 4 != 0 {
        return Err(format_err(path, format!("{} bytes is not a whole number of f32 values", bytes.len())));
    }
    let n = bytes.len() / 4;
    let side = (n as f64).sqrt().round() as usize;
    if side * side != n || n == 0 {
        return Err(format_err(path, format!("{n} values is not a square map")));
    }
    let mut data: Vec<f32> = bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    match nan_as_nodata(&mut data) {
        None => HeightMap::new(side, side, data, 1.0),
        Some(mask) => HeightMap::new(side, side, data, 1.0)?.with_nodata(mask),
    }
}

/// Takes NaN heights as nodata (as the `.npy` and `.r32` writers mark them): the mask, if any is NaN, with those
/// heights set to 0. Infinite heights stay, for [`HeightMap::new`] to refuse.
fn nan_as_nodata(data: &mut [f32]) -> Option<Vec<bool>> {
    if !data.iter().any(|v| v.is_nan()) {
        return None;
    }
    let mask: Vec<bool> = data.iter().map(|v| v.is_nan()).collect();
    for v in data.iter_mut().filter(|v| v.is_nan()) {
        *v = 0.0;
    }
    Some(mask)
}

/// The heights to write, NaN at nodata cells.
fn with_nan_at_nodata(map: &HeightMap) -> impl Iterator<Item = f32> + '_ {
    let mask = map.nodata();
    map.data().iter().enumerate().map(move |(i, h)| if mask.is_some_and(|m| m[i]) { f32::NAN } else { *h })
}

fn save_r32(map: &HeightMap, path: &Path) -> Result<()> {
    if map.width() != map.height() {
        return Err(TerrainError::InvalidParameter {
            name: "map",
            reason: format!(".r32 holds square maps only, this one is {}×{}", map.width(), map.height()),
        });
    }
    let mut w = BufWriter::new(File::create(path).map_err(io_err(path))?);
    for h in with_nan_at_nodata(map) {
        w.write_all(&h.to_le_bytes()).map_err(io_err(path))?;
    }
    w.flush().map_err(io_err(path))
}

fn load_npy(path: &Path, limits: &ReadLimits) -> Result<HeightMap> {
    let len = file_len(path)?;
    if len > (limits.max_cells as u64).saturating_mul(8).saturating_add(1 << 20) {
        return Err(format_err(path, format!("{len} bytes exceed the limit of {} cells", limits.max_cells)));
    }
    let bytes = std::fs::read(path).map_err(io_err(path))?;
    npy_shape_precheck(path, &bytes, limits)?;
    let npy = npyz::NpyFile::new(&bytes[..]).map_err(|e| format_err(path, e.to_string()))?;
    let shape = npy.shape().to_vec();
    let [rows, cols] = shape[..] else {
        return Err(format_err(path, format!("expected a 2-D array, got shape {shape:?}")));
    };
    let fortran = npy.order() == npyz::Order::Fortran;
    let type_str = npy.dtype().descr();
    let size = if type_str.contains("f8") { 8 } else { 4 };
    check_header(path, rows, cols, size, len, limits)?;
    let data: Vec<f32> = if type_str.contains("f4") {
        npy.into_vec::<f32>().map_err(|e| format_err(path, e.to_string()))?
    } else if type_str.contains("f8") {
        npy.into_vec::<f64>().map_err(|e| format_err(path, e.to_string()))?.into_iter().map(|v| v as f32).collect()
    } else {
        return Err(format_err(path, format!("dtype {type_str} is not float32 or float64")));
    };
    let (rows, cols) = (rows as usize, cols as usize);
    let mut data: Vec<f32> =
        if fortran { (0..rows * cols).map(|i| data[(i % cols) * rows + i / cols]).collect() } else { data };
    // NaN marks a nodata cell (as [`save`] writes them); an infinite height is still refused.
    match nan_as_nodata(&mut data) {
        None => HeightMap::new(cols, rows, data, 1.0),
        Some(mask) => HeightMap::new(cols, rows, data, 1.0)?.with_nodata(mask),
    }
}

/// Refuses a `.npy` header whose shape overflows or exceeds the limit before npyz reads it: npyz 0.9 multiplies the
/// shape's dimensions unchecked (it panics with overflow checks on, and wraps without them).
fn npy_shape_precheck(path: &Path, bytes: &[u8], limits: &ReadLimits) -> Result<()> {
    let bad = |reason: String| Err(format_err(path, reason));
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return bad("not a .npy file".into());
    }
    let (len, start): (usize, usize) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        _ if bytes.len() >= 12 => (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12),
        _ => return bad("a truncated .npy header".into()),
    };
    let Some(header) = bytes.get(start..start.saturating_add(len)) else {
        return bad("a truncated .npy header".into());
    };
    let text = String::from_utf8_lossy(header);
    let Some(shape) =
        text.split_once("'shape'").and_then(|(_, r)| r.split_once('(')).and_then(|(_, r)| r.split_once(')'))
    else {
        return bad("the .npy header has no shape".into());
    };
    let mut cells: u64 = 1;
    for dim in shape.0.split(',').map(str::trim).filter(|d| !d.is_empty()) {
        let Ok(d) = dim.trim_end_matches('L').parse::<u64>() else {
            return bad(format!("shape dimension {dim:?} is not a size"));
        };
        cells = match cells.checked_mul(d) {
            Some(c) if c <= limits.max_cells as u64 => c,
            _ => return bad(format!("shape ({}) exceeds the limit of {} cells", shape.0, limits.max_cells)),
        };
    }
    Ok(())
}

fn save_npy(map: &HeightMap, path: &Path) -> Result<()> {
    use npyz::WriterBuilder;
    let file = BufWriter::new(File::create(path).map_err(io_err(path))?);
    let shape = [map.height() as u64, map.width() as u64];
    let mut w =
        npyz::WriteOptions::new().default_dtype().shape(&shape).writer(file).begin_nd().map_err(io_err(path))?;
    // Nodata cells are written as NaN, which [`load`] reads back as nodata.
    w.extend(with_nan_at_nodata(map)).map_err(io_err(path))?;
    w.finish().map_err(io_err(path))
}

/// Writes `values`, one a cell of `map` (raster order), as a float64 `.npy` with NaN at `map`'s nodata cells: for
/// values a float32 cannot hold exactly, such as flow accumulation counts above 2²⁴ (richdem's accumulation is
/// float64 too). A `values` of another length than the map's cells is refused.
pub fn save_npy_f64(map: &HeightMap, values: &[f64], path: impl AsRef<Path>) -> Result<()> {
    use npyz::WriterBuilder;
    let path = path.as_ref();
    if values.len() != map.data().len() {
        return Err(TerrainError::SizeMismatch { len: values.len(), width: map.width(), height: map.height() });
    }
    let file = BufWriter::new(File::create(path).map_err(io_err(path))?);
    let shape = [map.height() as u64, map.width() as u64];
    let mut w =
        npyz::WriteOptions::new().default_dtype().shape(&shape).writer(file).begin_nd().map_err(io_err(path))?;
    let mask = map.nodata();
    w.extend(values.iter().enumerate().map(|(i, v)| if mask.is_some_and(|m| m[i]) { f64::NAN } else { *v }))
        .map_err(io_err(path))?;
    w.finish().map_err(io_err(path))
}

/// Reads generator parameters from JSON.
pub fn load_params(path: impl AsRef<Path>) -> Result<FractalParams> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(io_err(path))?;
    serde_json::from_str(&text).map_err(|e| format_err(path, format!("bad parameters: {e}")))
}

/// Writes generator parameters as JSON (they rebuild the same terrain).
pub fn save_params(params: &FractalParams, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    let text = serde_json::to_string_pretty(params).expect("parameters serialise");
    std::fs::write(path, text).map_err(io_err(path))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::FractalParams;

    fn tmp(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("terrain-io-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }

    #[test]
    fn float64_npy_keeps_counts_above_two_to_the_24() {
        let m = HeightMap::new(3, 1, vec![0.0; 3], 1.0).unwrap().with_nodata(vec![false, true, false]).unwrap();
        let big = (1u64 << 24) as f64 + 1.0; // 16 777 217: an f32 holds 16 777 216
        let p = tmp("counts.npy");
        save_npy_f64(&m, &[big, 5.0, 3.0], &p).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let back: Vec<f64> = npyz::NpyFile::new(&bytes[..]).unwrap().into_vec().unwrap();
        assert_eq!(back[0], big);
        assert!(back[1].is_nan(), "nodata is NaN");
        assert_eq!(back[2], 3.0);
        assert!(save_npy_f64(&m, &[1.0], &p).is_err(), "one value a cell");
        // Read back as a map: the nodata cell is nodata again.
        assert_eq!(load(&p).unwrap().nodata(), Some(&[false, true, false][..]));
    }

    #[test]
    fn round_trips() {
        let m = generate(&FractalParams { amplitude: 50.0, ..FractalParams::new(5, 3) }).unwrap();
        let (lo, hi) = m.min_max();
        let p = tmp("a.png");
        save(&m, &p).unwrap();
        let back = load(&p).unwrap();
        let tol = (hi - lo) / 65535.0 * 0.5 + 1e-4;
        assert!(m.data().iter().zip(back.data()).all(|(a, b)| (a - b).abs() <= tol));
        for ext in ["r32", "npy"] {
            let p = tmp(&format!("a.{ext}"));
            save(&m, &p).unwrap();
            assert_eq!(load(&p).unwrap().data(), m.data(), "{ext} is exact");
        }
        let params = FractalParams::new(4, 11);
        let p = tmp("p.json");
        save_params(&params, &p).unwrap();
        assert_eq!(load(&p).unwrap(), generate(&params).unwrap());
        let p8 = tmp("a8.png");
        save_png8(&m, &p8).unwrap();
        let l = load(&p8).unwrap();
        assert_eq!((l.width(), l.height()), (33, 33));
        assert!(l.data().iter().all(|v| (0.0..=1.0).contains(v)));
    }

    #[test]
    fn bad_files_are_typed_errors() {
        let p = tmp("bad.r32");
        std::fs::write(&p, [0u8; 12]).unwrap();
        assert!(matches!(load(&p), Err(TerrainError::Format { .. })), "3 values is not a square");
        let p = tmp("bad.png");
        std::fs::write(&p, b"not a png").unwrap();
        let e = load(&p).unwrap_err();
        assert!(e.to_string().contains("bad.png"), "{e}");
        assert!(matches!(load(tmp("x.xyz")), Err(TerrainError::UnknownFormat { .. })));
        assert!(matches!(load(tmp("missing.npy")), Err(TerrainError::Io { .. })));
        let rect = HeightMap::flat(3, 2, 0.0).unwrap();
        assert!(save(&rect, tmp("rect.r32")).is_err());
        let p = tmp("bad.json");
        std::fs::write(&p, "{\"iterations\": 3}").unwrap();
        assert!(matches!(load(&p), Err(TerrainError::Format { .. })));
    }
}
