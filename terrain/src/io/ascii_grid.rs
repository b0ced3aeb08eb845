//! ESRI ASCII grids (`.asc`, Arc/Info ASCII Grid): a header of `ncols`, `nrows`, `xllcorner`|`xllcenter`,
//! `yllcorner`|`yllcenter`, `cellsize` and an optional `NODATA_value`, then `nrows` rows of `ncols` heights from the
//! north edge down. Cells equal to `NODATA_value` (or not finite) are nodata.
//!
//! The header is checked against the limit and against the file's length (each value takes at least two bytes)
//! before the heights are allocated; a count of values other than `ncols × nrows` or a bad number is refused with
//! the line it is on, a map with no data cell with [`crate::TerrainError::AllNodata`].
//!
//! The lower-left corner becomes the map's georeference (a pixel scale and the upper-left tie point, as a GeoTIFF
//! holds them), so a GeoTIFF written from the map is placed where the grid was; writing puts a georeferenced map's
//! corner back (`xllcorner`, `yllcorner`), and a map without one (or with a rotation) at the origin.

use std::io::{BufWriter, Write};
use std::path::Path;

use super::{ReadLimits, format_err, io_err};
use crate::error::Result;
use crate::georeference::Georeference;
use crate::heightmap::HeightMap;

/// A header coordinate and whether it is of the lower-left cell's centre (`xllcenter`) rather than its corner.
type Corner = (f64, bool);

/// The nodata value written when no height equals it (ESRI's customary −9999).
const NODATA: f32 = -9999.0;

pub(super) fn load(path: &Path, limits: &ReadLimits) -> Result<HeightMap> {
    let len = std::fs::metadata(path).map_err(io_err(path))?.len();
    // A value is at least one character and a separator: the file holds at most len / 2 of them.
    if len / 2 > (limits.max_cells as u64).saturating_mul(64) {
        return Err(format_err(path, format!("{len} bytes is beyond what a map within the limit needs")));
    }
    let text = std::fs::read_to_string(path).map_err(io_err(path))?;
    let mut lines = text.lines().enumerate();
    let (mut ncols, mut nrows, mut cell, mut nodata) = (None, None, None, None);
    // The lower-left corner (or the lower-left cell's centre, flagged), in the grid's own coordinates.
    let (mut xll, mut yll): (Option<Corner>, Option<Corner>) = (None, None);
    let mut first_data: Option<(usize, &str)> = None;
    for (n, line) in lines.by_ref() {
        let mut parts = line.split_whitespace();
        let Some(key) = parts.next() else { continue };
        if key.parse::<f64>().is_ok() || key.eq_ignore_ascii_case("nan") {
            first_data = Some((n, line));
            break;
        }
        let value = parts.next().ok_or_else(|| format_err(path, format!("line {}: {key} has no value", n + 1)))?;
        let number = |what: &str| -> Result<f64> {
            value
                .parse::<f64>()
                .map_err(|_| format_err(path, format!("line {}: {what} {value:?} is not a number", n + 1)))
        };
        match key.to_ascii_lowercase().as_str() {
            "ncols" => ncols = Some(count(path, n, "ncols", value)?),
            "nrows" => nrows = Some(count(path, n, "nrows", value)?),
            "cellsize" => cell = Some(number("cellsize")?),
            "nodata_value" => nodata = Some(number("NODATA_value")?),
            "xllcorner" => xll = Some((number(key)?, false)),
            "xllcenter" => xll = Some((number(key)?, true)),
            "yllcorner" => yll = Some((number(key)?, false)),
            "yllcenter" => yll = Some((number(key)?, true)),
            "dx" | "dy" => {
                return Err(format_err(path, format!("line {}: separate dx/dy cell sizes are not supported", n + 1)));
            }
            other => return Err(format_err(path, format!("line {}: unknown header key {other:?}", n + 1))),
        }
    }
    let (Some(w), Some(h)) = (ncols, nrows) else {
        return Err(format_err(path, "the header needs ncols and nrows"));
    };
    let cell = cell.ok_or_else(|| format_err(path, "the header needs cellsize"))?;
    if !(cell.is_finite() && cell > 0.0 && cell <= f32::MAX as f64) {
        return Err(format_err(path, format!("cellsize {cell} is not a positive size")));
    }
    let cells = crate::heightmap::checked_cells(w as u64, h as u64, limits.max_cells)
        .map_err(|e| format_err(path, e.to_string()))?;
    if cells as u64 > len / 2 + 1 {
        return Err(format_err(
            path,
            format!("the header declares {w}×{h} cells but the file holds at most {}", len / 2 + 1),
        ));
    }
    let mut data: Vec<f32> = Vec::with_capacity(cells);
    let mut mask: Vec<bool> = Vec::with_capacity(cells);
    let rows = first_data.into_iter().chain(lines);
    for (n, line) in rows {
        for token in line.split_whitespace() {
            if data.len() == cells {
                return Err(format_err(path, format!("line {}: more than {w}×{h} values", n + 1)));
            }
            let v: f64 =
                token.parse().map_err(|_| format_err(path, format!("line {}: {token:?} is not a number", n + 1)))?;
            let missing = nodata.is_some_and(|d| v == d) || !v.is_finite() || v.abs() > f32::MAX as f64;
            mask.push(missing);
            data.push(if missing { 0.0 } else { v as f32 });
        }
    }
    if data.len() != cells {
        return Err(format_err(path, format!("{} values for {w}×{h} cells", data.len())));
    }
    for (name, v) in [("xll", xll), ("yll", yll)] {
        if let Some((v, _)) = v
            && !v.is_finite()
        {
            return Err(format_err(path, format!("{name} {v} is not a finite coordinate")));
        }
    }
    let map = HeightMap::new(w, h, data, cell as f32)?.with_nodata(mask)?;
    Ok(match (xll, yll) {
        (Some(x), Some(y)) => map.with_georeference(corner_georeference(x, y, cell, h)),
        _ => map,
    })
}

/// A GeoTIFF-style georeference for a grid whose lower-left corner (or lower-left cell centre) is at (x, y): the
/// pixel scale and the tie point of the raster's upper-left corner (pixel-is-area, as GeoTIFF's default).
fn corner_georeference(x: Corner, y: Corner, cell: f64, rows: usize) -> Georeference {
    let corner = |(v, centre): Corner| if centre { v - 0.5 * cell } else { v };
    let (x0, y0) = (corner(x), corner(y) + rows as f64 * cell);
    Georeference {
        pixel_scale: Some(vec![cell, cell, 0.0]),
        tiepoints: Some(vec![0.0, 0.0, 0.0, x0, y0, 0.0]),
        ..Georeference::default()
    }
}

/// The lower-left corner a georeference puts the map at, where it is an axis-aligned grid of square cells (a
/// pixel scale and a tie point, or a transformation without rotation); `None` otherwise.
fn lower_left(g: &Georeference, rows: usize, cell: f64) -> Option<(f64, f64)> {
    let (sx, sy) = match (&g.pixel_scale, &g.transformation) {
        (Some(s), _) if s.len() >= 2 => (s[0], s[1]),
        (None, Some(t)) if t.len() == 16 && t[1] == 0.0 && t[4] == 0.0 => (t[0], -t[5]),
        _ => return None,
    };
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1.0);
    if !(same(sx, cell) && same(sy, cell)) {
        return None;
    }
    let (x0, y0) = match (&g.tiepoints, &g.transformation) {
        (Some(t), _) if t.len() >= 6 => (t[3] - t[0] * sx, t[4] + t[1] * sy),
        (_, Some(t)) if t.len() == 16 => (t[3], t[7]),
        _ => return None,
    };
    let (x, y) = (x0, y0 - rows as f64 * sy);
    (x.is_finite() && y.is_finite()).then_some((x, y))
}

fn count(path: &Path, line: usize, what: &str, value: &str) -> Result<usize> {
    match value.parse::<u64>() {
        Ok(v) if v > 0 && v <= u32::MAX as u64 => Ok(v as usize),
        _ => Err(format_err(path, format!("line {}: {what} {value:?} is not a positive whole number", line + 1))),
    }
}

pub(super) fn save(map: &HeightMap, path: &Path) -> Result<()> {
    let mask = map.nodata();
    let is_nodata = |i: usize| mask.is_some_and(|m| m[i]);
    // A nodata value no data cell holds.
    let mut nodata = NODATA;
    while map.data().iter().enumerate().any(|(i, h)| !is_nodata(i) && *h == nodata) {
        nodata = nodata * 10.0 - 9.0;
    }
    let mut w = BufWriter::new(std::fs::File::create(path).map_err(io_err(path))?);
    let io = |e| io_err(path)(e);
    writeln!(w, "ncols {}", map.width()).map_err(io)?;
    writeln!(w, "nrows {}", map.height()).map_err(io)?;
    // Where the map's georeference places it (a map without one, or with a rotation, at the origin).
    let (xll, yll) =
        map.georeference().and_then(|g| lower_left(g, map.height(), map.cell_size() as f64)).unwrap_or((0.0, 0.0));
    writeln!(w, "xllcorner {xll}").map_err(io)?;
    writeln!(w, "yllcorner {yll}").map_err(io)?;
    writeln!(w, "cellsize {}", map.cell_size()).map_err(io)?;
    writeln!(w, "NODATA_value {nodata}").map_err(io)?;
    for (y, row) in map.data().chunks_exact(map.width()).enumerate() {
        let mut line = String::with_capacity(row.len() * 10);
        for (x, h) in row.iter().enumerate() {
            if x > 0 {
                line.push(' ');
            }
            // Rust's shortest round-trip form: the heights read back exactly.
            let v = if is_nodata(y * map.width() + x) { nodata } else { *h };
            line.push_str(&v.to_string());
        }
        writeln!(w, "{line}").map_err(io)?;
    }
    w.flush().map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str, text: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("terrain-asc-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn reads_a_grid_with_nodata_and_round_trips_it() {
        let p = tmp(
            "a.asc",
            "NCOLS 3\nnrows 2\nxllcenter 500000.5\nyllcenter 4100000\ncellsize 30\nNODATA_value -9999\n\
             1.5 2 -9999\n4 5.25 6\n",
        );
        let m = load(&p, &ReadLimits::default()).unwrap();
        assert_eq!((m.width(), m.height(), m.cell_size()), (3, 2, 30.0));
        assert_eq!(m.data(), &[1.5, 2.0, 0.0, 4.0, 5.25, 6.0]);
        assert_eq!(m.nodata().unwrap(), &[false, false, true, false, false, false]);
        let q = p.with_file_name("b.asc");
        save(&m, &q).unwrap();
        let back = load(&q, &ReadLimits::default()).unwrap();
        assert_eq!((back.data(), back.nodata(), back.cell_size()), (m.data(), m.nodata(), 30.0));
        // A height equal to −9999 is data: the writer picks another nodata value.
        let odd = HeightMap::new(2, 1, vec![-9999.0, 1.0], 1.0).unwrap();
        save(&odd, &q).unwrap();
        let back = load(&q, &ReadLimits::default()).unwrap();
        assert!(back.nodata().is_none_or(|m| !m.iter().any(|b| *b)));
        assert_eq!(back.data(), &[-9999.0, 1.0]);
    }

    #[test]
    fn the_lower_left_corner_is_kept_through_asc_and_geotiff() {
        let p = tmp("geo.asc", "ncols 3\nnrows 2\nxllcenter 500015\nyllcenter 4100015\ncellsize 30\n1 2 3\n4 5 6\n");
        let m = load(&p, &ReadLimits::default()).unwrap();
        // Centre of the lower-left cell at (500015, 4100015): its corner at (500000, 4100000), the upper-left
        // corner 2 rows of 30 higher.
        let g = m.georeference().unwrap();
        assert_eq!(g.pixel_scale.as_deref(), Some(&[30.0, 30.0, 0.0][..]));
        assert_eq!(g.tiepoints.as_deref(), Some(&[0.0, 0.0, 0.0, 500000.0, 4100060.0, 0.0][..]));
        let q = p.with_file_name("geo2.asc");
        save(&m, &q).unwrap();
        let text = std::fs::read_to_string(&q).unwrap();
        assert!(text.contains("xllcorner 500000\nyllcorner 4100000\n"), "{text}");
        // Through a GeoTIFF and back.
        let t = p.with_file_name("geo.tif");
        crate::io::save(&m, &t).unwrap();
        let back = crate::io::load(&t).unwrap();
        save(&back, &q).unwrap();
        assert!(std::fs::read_to_string(&q).unwrap().contains("xllcorner 500000\nyllcorner 4100000\n"));
        // A map without a georeference is written at the origin; a non-finite corner is refused.
        save(&HeightMap::flat(2, 2, 1.0).unwrap(), &q).unwrap();
        assert!(std::fs::read_to_string(&q).unwrap().contains("xllcorner 0\nyllcorner 0\n"));
        let bad = tmp("nan.asc", "ncols 1\nnrows 1\nxllcorner nan\nyllcorner 0\ncellsize 1\n1\n");
        assert!(load(&bad, &ReadLimits::default()).unwrap_err().to_string().contains("finite"));
    }

    #[test]
    fn bad_grids_are_refused_before_allocating() {
        let l = ReadLimits::default();
        for (text, want) in [
            ("nrows 2\ncellsize 1\n1 2\n3 4\n", "ncols and nrows"),
            ("ncols 2\nnrows 2\n1 2\n3 4\n", "cellsize"),
            ("ncols 2\nnrows 2\ncellsize 0\n1 2\n3 4\n", "positive size"),
            ("ncols 2\nnrows 2\ncellsize 1\n1 2\n3\n", "3 values"),
            ("ncols 2\nnrows 2\ncellsize 1\n1 2\n3 4 5\n", "more than"),
            ("ncols 2\nnrows 2\ncellsize 1\n1 x\n3 4\n", "not a number"),
            ("ncols -2\nnrows 2\ncellsize 1\n1 2\n", "positive whole"),
            ("ncols 4294967295\nnrows 4294967295\ncellsize 1\n1 2\n", "cells"),
            ("ncols 30000\nnrows 30000\ncellsize 1\n1 2\n", "holds at most"),
            ("ncols 1\nnrows 2\ncellsize 1\nNODATA_value 7\n7\n7\n", "no data"),
            ("ncols 2\nnrows 1\nfoo 3\ncellsize 1\n1 2\n", "unknown header"),
        ] {
            let p = tmp("bad.asc", text);
            let e = load(&p, &l).unwrap_err().to_string();
            assert!(e.contains(want), "{text:?}: {e}");
        }
    }
}
