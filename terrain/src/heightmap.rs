//! [`HeightMap`]: a grid of f32 heights with a cell size.

use crate::error::{Result, TerrainError};
use crate::georeference::Georeference;

/// The most cells a map may have (2³⁰, 4 GiB of heights): larger sizes are refused before anything is allocated.
pub const MAX_CELLS: usize = 1 << 30;

/// The cell count of a `width × height` map, refused when it overflows or exceeds `limit`.
pub fn checked_cells(width: u64, height: u64, limit: usize) -> Result<usize> {
    match width.checked_mul(height) {
        Some(n) if n <= limit as u64 => Ok(n as usize),
        _ => Err(TerrainError::TooLarge { width, height, limit }),
    }
}

/// A grid of heights, row-major: `height(x, y)` is column `x`, row `y`. Any width × height, not only 2ⁿ + 1.
/// Cells may be masked out as nodata (from a GeoTIFF); their heights are kept as read. A map read from a GeoTIFF
/// carries its georeference, which maps derived from it keep.
#[derive(Clone, Debug, PartialEq)]
pub struct HeightMap {
    width: usize,
    height: usize,
    cell_size: f32,
    data: Vec<f32>,
    nodata: Option<Vec<bool>>,
    georeference: Option<Box<Georeference>>,
}

impl HeightMap {
    /// A map from row-major heights; refuses empty maps, a length that does not match, non-finite heights and a
    /// non-positive cell size.
    pub fn new(width: usize, height: usize, data: Vec<f32>, cell_size: f32) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(TerrainError::Empty { width, height });
        }
        let cells = checked_cells(width as u64, height as u64, MAX_CELLS)?;
        if data.len() != cells {
            return Err(TerrainError::SizeMismatch { len: data.len(), width, height });
        }
        if !(cell_size.is_finite() && cell_size > 0.0) {
            return Err(TerrainError::InvalidParameter {
                name: "cell_size",
                reason: format!("{cell_size} is not a positive size"),
            });
        }
        if let Some(i) = data.iter().position(|h| !h.is_finite()) {
            return Err(TerrainError::NonFinite { x: i % width, y: i / width });
        }
        Ok(Self { width, height, cell_size, data, nodata: None, georeference: None })
    }

    /// A flat map (its size checked before anything is allocated).
    pub fn flat(width: usize, height: usize, value: f32) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(TerrainError::Empty { width, height });
        }
        let cells = checked_cells(width as u64, height as u64, MAX_CELLS)?;
        let mut data = Vec::new();
        data.try_reserve_exact(cells).map_err(|_| TerrainError::TooLarge {
            width: width as u64,
            height: height as u64,
            limit: MAX_CELLS,
        })?;
        data.resize(cells, value);
        Self::new(width, height, data, 1.0)
    }

    /// Marks nodata cells (`true` = no data); the mask must cover the map and leave at least one data cell (a map
    /// with no data is refused with [`TerrainError::AllNodata`]).
    pub fn with_nodata(mut self, mask: Vec<bool>) -> Result<Self> {
        if mask.len() != self.data.len() {
            return Err(TerrainError::SizeMismatch { len: mask.len(), width: self.width, height: self.height });
        }
        if mask.iter().all(|m| *m) {
            return Err(TerrainError::AllNodata { width: self.width, height: self.height });
        }
        self.nodata = mask.iter().any(|m| *m).then_some(mask);
        Ok(self)
    }

    /// Attaches a georeference (the GeoTIFF tags that place the map).
    pub fn with_georeference(mut self, georeference: Georeference) -> Self {
        self.georeference = Some(Box::new(georeference));
        self
    }

    /// The georeference, for a map read from a GeoTIFF (or derived from one).
    pub fn georeference(&self) -> Option<&Georeference> {
        self.georeference.as_deref()
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Distance between neighbouring cells.
    pub fn cell_size(&self) -> f32 {
        self.cell_size
    }

    /// Row-major heights.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// Gives the heights back.
    pub fn into_data(self) -> Vec<f32> {
        self.data
    }

    /// The nodata mask, if any cell has no data.
    pub fn nodata(&self) -> Option<&[bool]> {
        self.nodata.as_deref()
    }

    /// Height at column `x`, row `y` (panics out of range, like slice indexing; use [`get`](Self::get) otherwise).
    #[inline]
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    /// Height at column `x`, row `y`, if inside.
    pub fn get(&self, x: usize, y: usize) -> Option<f32> {
        (x < self.width && y < self.height).then(|| self.data[y * self.width + x])
    }

    /// Sets one height (refusing non-finite values).
    pub fn set(&mut self, x: usize, y: usize, h: f32) -> Result<()> {
        if !h.is_finite() {
            return Err(TerrainError::NonFinite { x, y });
        }
        if x >= self.width || y >= self.height {
            return Err(TerrainError::InvalidParameter {
                name: "cell",
                reason: format!("({x}, {y}) is outside the {}×{} map", self.width, self.height),
            });
        }
        self.data[y * self.width + x] = h;
        Ok(())
    }

    /// The lowest and highest heights (of cells with data).
    pub fn min_max(&self) -> (f32, f32) {
        let mut lo = f32::INFINITY;
        let mut hi = f32::NEG_INFINITY;
        for (i, h) in self.data.iter().enumerate() {
            if self.nodata.as_ref().is_some_and(|m| m[i]) {
                continue;
            }
            lo = lo.min(*h);
            hi = hi.max(*h);
        }
        (lo, hi)
    }

    /// Same size and cell size, heights known to be finite (extrema of finite heights): no scan.
    pub(crate) fn with_finite_data(&self, data: Vec<f32>) -> HeightMap {
        debug_assert_eq!(data.len(), self.data.len());
        HeightMap {
            width: self.width,
            height: self.height,
            cell_size: self.cell_size,
            data,
            nodata: self.nodata.clone(),
            georeference: self.georeference.clone(),
        }
    }

    /// A map of the same size and cell size with other heights (length checked).
    pub fn with_data(&self, data: Vec<f32>) -> Result<HeightMap> {
        let mut m = HeightMap::new(self.width, self.height, data, self.cell_size)?;
        m.nodata = self.nodata.clone();
        m.georeference = self.georeference.clone();
        Ok(m)
    }

    /// The `width × height` part of the map whose first vertex is column `x0`, row `y0`: the same cell size, the
    /// nodata mask cut likewise, the georeference moved to the window's first vertex. A window outside the map,
    /// empty, or of nodata only is refused.
    ///
    /// ```
    /// use terrain::HeightMap;
    /// let m = HeightMap::new(4, 3, (0..12).map(|i| i as f32).collect(), 2.0)?;
    /// let w = m.window(1, 1, 2, 2)?;
    /// assert_eq!((w.width(), w.height(), w.cell_size()), (2, 2, 2.0));
    /// assert_eq!(w.data(), &[5.0, 6.0, 9.0, 10.0]);
    /// assert!(m.window(3, 0, 2, 1).is_err(), "past the last column");
    /// # Ok::<(), terrain::TerrainError>(())
    /// ```
    pub fn window(&self, x0: usize, y0: usize, width: usize, height: usize) -> Result<HeightMap> {
        let fits = |start: usize, len: usize, size: usize| start.checked_add(len).is_some_and(|end| end <= size);
        if !(fits(x0, width, self.width) && fits(y0, height, self.height)) {
            return Err(TerrainError::InvalidParameter {
                name: "window",
                reason: format!(
                    "{width}×{height} from ({x0}, {y0}) is not inside the {}×{} map",
                    self.width, self.height
                ),
            });
        }
        let cut = |v: &[f32]| -> Vec<f32> {
            (y0..y0 + height)
                .flat_map(|y| v[y * self.width + x0..y * self.width + x0 + width].iter().copied())
                .collect()
        };
        let mut m = HeightMap::new(width, height, cut(&self.data), self.cell_size)?;
        if let Some(mask) = &self.nodata {
            let mask: Vec<bool> = (y0..y0 + height)
                .flat_map(|y| mask[y * self.width + x0..y * self.width + x0 + width].iter().copied())
                .collect();
            m = m.with_nodata(mask)?;
        }
        m.georeference = self.georeference.as_deref().map(|g| Box::new(g.shifted(x0 as f64, y0 as f64)));
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_window_cuts_heights_and_mask_and_refuses_what_is_not_inside() {
        let m = HeightMap::new(5, 4, (0..20).map(|i| i as f32).collect(), 0.5).unwrap();
        let mask: Vec<bool> = (0..20).map(|i| i == 7 || i == 13).collect();
        let m = m.with_nodata(mask).unwrap();
        let w = m.window(1, 1, 3, 2).unwrap();
        assert_eq!(w.data(), &[6.0, 7.0, 8.0, 11.0, 12.0, 13.0]);
        assert_eq!(w.nodata().unwrap(), &[false, true, false, false, false, true]);
        assert_eq!(w.cell_size(), 0.5);
        assert_eq!(m.window(0, 0, 5, 4).unwrap(), m, "the whole map");
        assert!(m.window(0, 0, 0, 2).is_err(), "empty");
        assert!(m.window(4, 0, 2, 1).is_err() && m.window(0, 3, 1, 2).is_err(), "past the border");
        assert!(m.window(usize::MAX, 0, 2, 1).is_err(), "an offset that overflows");
        assert!(matches!(m.window(2, 1, 1, 1), Err(TerrainError::AllNodata { .. })), "nodata only");
        let unmasked = m.window(0, 0, 2, 2).unwrap();
        assert!(unmasked.nodata().is_none(), "a window with no nodata cell has no mask");
    }

    #[test]
    fn construction_checks() {
        assert!(matches!(HeightMap::new(0, 3, vec![], 1.0), Err(TerrainError::Empty { .. })));
        assert!(matches!(HeightMap::new(2, 2, vec![0.0; 3], 1.0), Err(TerrainError::SizeMismatch { .. })));
        assert!(matches!(HeightMap::new(2, 1, vec![0.0, f32::NAN], 1.0), Err(TerrainError::NonFinite { x: 1, y: 0 })));
        assert!(HeightMap::new(1, 1, vec![0.0], 0.0).is_err());
        let mut m = HeightMap::new(3, 2, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 2.0).unwrap();
        assert_eq!(m.at(2, 1), 6.0);
        assert_eq!(m.get(3, 0), None);
        assert_eq!(m.min_max(), (1.0, 6.0));
        assert!(m.set(0, 0, f32::INFINITY).is_err());
        // Sizes that overflow or exceed the limit are refused before any allocation.
        assert!(matches!(HeightMap::new(1 << 32, 1 << 32, vec![], 1.0), Err(TerrainError::TooLarge { .. })));
        assert!(matches!(HeightMap::flat(1 << 32, 1 << 32, 0.0), Err(TerrainError::TooLarge { .. })));
        assert!(matches!(HeightMap::flat(1 << 20, 1 << 20, 0.0), Err(TerrainError::TooLarge { .. })));
        assert!(matches!(HeightMap::flat(usize::MAX, 2, 0.0), Err(TerrainError::TooLarge { .. })));
        assert!(matches!(m.clone().with_nodata(vec![true; 6]), Err(TerrainError::AllNodata { width: 3, height: 2 })));
        let m = m.clone().with_nodata(vec![false, false, false, false, false, true]).unwrap();
        assert_eq!(m.min_max(), (1.0, 5.0));
    }
}
