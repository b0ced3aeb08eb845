//! GeoTIFF DEMs: read as any integer or float sample type (one band, or the band [`ReadLimits::band`] chooses), with
//! the GDAL nodata value (tag 42113) kept as the nodata mask and the georeference tags kept on the map; written as
//! float32 with the GDAL nodata tag and the map's georeference (or its cell size as the pixel scale).
//!
//! A geographic raster (pixel scale in degrees: GTModelTypeGeoKey geographic, or GeographicTypeGeoKey such as
//! EPSG:4326 without a projected system) gets its cell size in metres: the mean of the east–west and north–south
//! lengths of one cell at the raster's centre latitude (WGS 84); its georeference keeps the degrees.

use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::Path;

use tiff::decoder::{Decoder, DecodingResult};
use tiff::encoder::{TiffEncoder, colortype::Gray32Float};
use tiff::tags::Tag;

use super::{INFLATE_RATIO, ReadLimits, check_header, file_len, format_err, io_err};
use crate::error::{Result, TerrainError};
use crate::georeference::{Georeference, metres_per_degree};
use crate::heightmap::HeightMap;

/// The nodata value written when no height equals it (GDAL's customary −9999).
const NODATA: f32 = -9999.0;

pub(super) fn load(path: &Path, limits: &ReadLimits) -> Result<HeightMap> {
    let terr = |e: tiff::TiffError| format_err(path, e.to_string());
    let file = File::open(path).map_err(io_err(path))?;
    let mut dec = Decoder::new(BufReader::new(file)).map_err(terr)?;
    let (w, h) = dec.dimensions().map_err(terr)?;
    let bands: u16 = dec.find_tag_unsigned(Tag::SamplesPerPixel).ok().flatten().unwrap_or(1).max(1);
    // Strips may be compressed: the raw samples (at least a byte each) must fit what the file can inflate to.
    check_header(path, w as u64, h as u64, bands as u64, file_len(path)?.saturating_mul(INFLATE_RATIO), limits)?;
    let band = match (bands, limits.band) {
        (1, None | Some(1)) => 0,
        (n, None) => return Err(TerrainError::MultiBand { path: path.to_path_buf(), bands: n }),
        (n, Some(b)) if b == 0 || b > n => {
            return Err(TerrainError::InvalidParameter {
                name: "band",
                reason: format!("{}: band {b} of a {n}-band image (bands count from 1)", path.display()),
            });
        }
        (_, Some(b)) => (b - 1) as usize,
    };
    let planar = dec.find_tag_unsigned::<u16>(Tag::PlanarConfiguration).ok().flatten() == Some(2);
    let nodata: Option<f64> =
        dec.get_tag_ascii_string(Tag::GdalNodata).ok().and_then(|s| s.trim().trim_end_matches('\0').parse().ok());
    let georeference = read_georeference(&mut dec);
    let mut result = DecodingResult::U8(Vec::new());
    dec.read_image_to_buffer(&mut result).map_err(terr)?;
    let values = samples(path, result)?;
    let cells = (w as usize).checked_mul(h as usize).ok_or_else(|| format_err(path, "the image is too large"))?;
    let n = bands as usize;
    let values: Vec<f64> = if n == 1 {
        values
    } else if planar {
        // Planes one after the other; the decoder reads them all only when they fit its buffer (else only the first).
        if values.len() < cells.saturating_mul(n) {
            return Err(format_err(path, format!("the {n} planes of the image do not fit the decoder's buffer")));
        }
        values[band * cells..(band + 1) * cells].to_vec()
    } else {
        values.iter().skip(band).step_by(n).copied().collect()
    };
    if values.len() != cells {
        return Err(format_err(path, format!("{} samples for {w}×{h} cells", values.len())));
    }
    let mask: Vec<bool> = values.iter().map(|v| nodata.is_some_and(|n| *v == n) || !v.is_finite()).collect();
    // A height beyond f32's range becomes infinite, which HeightMap::new refuses with its cell.
    let data: Vec<f32> = values.iter().zip(&mask).map(|(v, m)| if *m { 0.0 } else { *v as f32 }).collect();
    let cell = cell_size(&georeference, h as usize);
    let map = HeightMap::new(w as usize, h as usize, data, cell)?.with_nodata(mask)?;
    Ok(match georeference {
        Some(g) => map.with_georeference(g),
        None => map,
    })
}

/// Every sample as f64, whatever the sample type.
fn samples(path: &Path, r: DecodingResult) -> Result<Vec<f64>> {
    Ok(match r {
        DecodingResult::U8(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U64(v) => v.into_iter().map(|x| x as f64).collect(),
        DecodingResult::I8(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I64(v) => v.into_iter().map(|x| x as f64).collect(),
        DecodingResult::F16(v) => v.into_iter().map(|x| x.to_f64()).collect(),
        DecodingResult::F32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::F64(v) => v,
    })
    .and_then(|v: Vec<f64>| if v.is_empty() { Err(format_err(path, "the image has no samples")) } else { Ok(v) })
}

fn read_georeference<R: std::io::Read + std::io::Seek>(dec: &mut Decoder<R>) -> Option<Georeference> {
    let f64s = |dec: &mut Decoder<R>, tag| dec.find_tag(tag).ok().flatten().and_then(|v| v.into_f64_vec().ok());
    let g = Georeference {
        pixel_scale: f64s(dec, Tag::ModelPixelScaleTag),
        tiepoints: f64s(dec, Tag::ModelTiepointTag),
        transformation: f64s(dec, Tag::ModelTransformationTag),
        geo_keys: dec.find_tag(Tag::GeoKeyDirectoryTag).ok().flatten().and_then(|v| v.into_u16_vec().ok()),
        geo_doubles: f64s(dec, Tag::GeoDoubleParamsTag),
        geo_ascii: dec.get_tag_ascii_string(Tag::GeoAsciiParamsTag).ok(),
    };
    (g != Georeference::default()).then_some(g)
}

/// The cell size: the pixel scale along x, in metres at the centre latitude for a geographic raster; 1 without a
/// usable scale.
fn cell_size(g: &Option<Georeference>, height: usize) -> f32 {
    let Some(g) = g else { return 1.0 };
    let scale = g.pixel_scale.as_deref().unwrap_or(&[]);
    let (sx, sy) = (scale.first().copied().unwrap_or(1.0), scale.get(1).copied().unwrap_or(1.0));
    let size = match g.centre_latitude(height) {
        Some(lat) if g.is_geographic() => {
            let (lon_m, lat_m) = metres_per_degree(lat);
            (sx * lon_m + sy * lat_m) / 2.0
        }
        _ => sx,
    };
    if size.is_finite() && size > 0.0 && size <= f32::MAX as f64 && size as f32 > 0.0 { size as f32 } else { 1.0 }
}

pub(super) fn save(map: &HeightMap, path: &Path) -> Result<()> {
    let terr = |e: tiff::TiffError| format_err(path, e.to_string());
    let (w, h) = (map.width(), map.height());
    let (Ok(tw), Ok(th)) = (u32::try_from(w), u32::try_from(h)) else {
        return Err(format_err(path, format!("a {w}×{h} map is larger than a TIFF holds")));
    };
    let mask = map.nodata();
    let is_nodata = |i: usize| mask.is_some_and(|m| m[i]);
    // A nodata value no data cell holds.
    let mut nodata = NODATA;
    while map.data().iter().enumerate().any(|(i, v)| !is_nodata(i) && *v == nodata) {
        nodata = nodata * 10.0 - 9.0;
    }
    let values: Vec<f32> = map.data().iter().enumerate().map(|(i, v)| if is_nodata(i) { nodata } else { *v }).collect();
    let file = BufWriter::new(File::create(path).map_err(io_err(path))?);
    let mut enc = TiffEncoder::new(file).map_err(terr)?;
    let mut image = enc.new_image::<Gray32Float>(tw, th).map_err(terr)?;
    let dir = image.encoder();
    if mask.is_some() {
        dir.write_tag(Tag::GdalNodata, nodata.to_string().as_str()).map_err(terr)?;
    }
    let cell = map.cell_size() as f64;
    let default_scale = [cell, cell, 0.0];
    let g = map.georeference();
    let scale = g.and_then(|g| g.pixel_scale.as_deref()).unwrap_or(&default_scale);
    dir.write_tag(Tag::ModelPixelScaleTag, scale).map_err(terr)?;
    if let Some(g) = g {
        if let Some(t) = &g.tiepoints {
            dir.write_tag(Tag::ModelTiepointTag, &t[..]).map_err(terr)?;
        }
        if let Some(t) = &g.transformation {
            dir.write_tag(Tag::ModelTransformationTag, &t[..]).map_err(terr)?;
        }
        if let Some(k) = &g.geo_keys {
            dir.write_tag(Tag::GeoKeyDirectoryTag, &k[..]).map_err(terr)?;
        }
        if let Some(d) = &g.geo_doubles {
            dir.write_tag(Tag::GeoDoubleParamsTag, &d[..]).map_err(terr)?;
        }
        if let Some(a) = g.geo_ascii.as_deref().filter(|a| a.is_ascii() && !a.contains('\0')) {
            dir.write_tag(Tag::GeoAsciiParamsTag, a).map_err(terr)?;
        }
    }
    image.write_data(&values).map_err(terr)
}
