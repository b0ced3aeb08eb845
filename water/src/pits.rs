//! The pits drops settle in: the terrain's regional minima (8-connected, plateaus included) and the basin of every
//! vertex (the thesis's rain watershed, lowest neighbour), with the water each pit has received. A drop settles on
//! coming near a vertex of an interior minimum, or of a sink of the mesh (a vertex below the six it shares triangles
//! with, which no drop can leave), into its basin's pit; minima touching the border or nodata drain off the map, so
//! drops run out through them instead (they still settle there if they stop). A later stage turns these accounts
//! into lakes.

use terrain::HeightMap;
use terrain::watershed::{Drain, rain_watershed};

/// Regional minima, basins and the quanta settled in each pit.
#[derive(Clone, Debug)]
pub struct Pits {
    width: usize,
    height: usize,
    cell: f32,
    /// Per vertex: its basin (minimum index + 1; 0 where the watershed gives none).
    basin: Vec<u32>,
    /// One bit a vertex: whether it belongs to a regional minimum away from the border and from nodata, or is a
    /// sink of the mesh there (its pit is then its basin's). A bit, not a pit index, a vertex: on a 16385² map that
    /// is 34 MB, not a gigabyte.
    minimum: Vec<u64>,
    /// The lowest vertex of each minimum (column, row).
    pub bottoms: Vec<(usize, usize)>,
    /// Quanta settled in each pit.
    pub quanta: Vec<u64>,
}

impl Pits {
    /// The pits of `map`.
    pub fn new(map: &HeightMap) -> Pits {
        let (labels, minima) = rain_watershed(map, Drain::Lowest);
        Self::from_watershed(map, labels, &minima)
    }

    /// The pits of `map` from its rain watershed (lowest neighbour) made elsewhere — the lake tree's merge tree
    /// holds it (`MergeTree::labels`, `minima`), so a simulation with lakes runs the watershed once.
    pub fn from_watershed(map: &HeightMap, labels: Vec<u32>, minima: &[terrain::watershed::Minimum]) -> Pits {
        let mut minimum = vec![0u64; labels.len().div_ceil(64)];
        let (w, h) = (map.width(), map.height());
        let nodata = map.nodata();
        // Outside the map: beyond the border or a nodata cell (the terrain crate's rule for every algorithm).
        let outside = |x: usize, y: usize| {
            let on_border = x == 0 || y == 0 || x == w - 1 || y == h - 1;
            on_border
                || nodata.is_some_and(|mask| (y - 1..=y + 1).any(|yy| (x - 1..=x + 1).any(|xx| mask[yy * w + xx])))
        };
        for (k, m) in minima.iter().enumerate() {
            // A minimum on the border or beside nodata drains off the map: drops run out through it rather than
            // settle at it.
            if m.cells.iter().any(|&(x, y)| outside(x, y)) {
                continue;
            }
            for &(x, y) in &m.cells {
                let v = y * w + x;
                debug_assert_eq!(labels[v] as usize, k + 1, "a minimum's cells are its own basin");
                minimum[v / 64] |= 1 << (v % 64);
            }
        }
        // Sinks of the mesh that are no regional minimum: a vertex below its six neighbours on the grid's split
        // (the cell diagonals run from (x, y) to (x + 1, y + 1)) but not below its other two diagonal ones. The
        // triangles round it all slope into it, so a drop there cannot leave (it went round and round its vertex,
        // a few pieces a step, for ever); it settles there into its basin's pit, where the lake model's steepest
        // descent takes the water of that vertex.
        let z = map.data();
        for y in 1..h.saturating_sub(1) {
            for x in 1..w.saturating_sub(1) {
                let v = y * w + x;
                if outside(x, y) || minimum[v / 64] >> (v % 64) & 1 == 1 {
                    continue;
                }
                let around = [v - 1, v + 1, v - w, v + w, v + w + 1, v - w - 1];
                if around.iter().all(|&n| z[n] > z[v]) {
                    minimum[v / 64] |= 1 << (v % 64);
                }
            }
        }
        Pits {
            width: w,
            height: map.height(),
            cell: map.cell_size(),
            basin: labels,
            bottoms: minima.iter().map(|m| m.cells[0]).collect(),
            quanta: vec![0; minima.len()],
            minimum,
        }
    }

    /// The number of pits.
    pub fn len(&self) -> usize {
        self.quanta.len()
    }

    /// Whether the map has no pit.
    pub fn is_empty(&self) -> bool {
        self.quanta.is_empty()
    }

    /// The vertex nearest to world (x, z) (a raster index) and the squared distance to it in cells, if over the
    /// grid.
    #[inline]
    pub fn nearest(&self, x: f32, z: f32) -> Option<(usize, f32)> {
        let (gx, gz) = (x / self.cell + 0.5, z / self.cell + 0.5);
        if !(gx >= 0.0 && gz >= 0.0) {
            return None;
        }
        // Non-negative: truncation of g + ½ rounds to the nearest vertex.
        let (ix, iz) = (gx as usize, gz as usize);
        if ix >= self.width || iz >= self.height {
            return None;
        }
        let (dx, dz) = (gx - 0.5 - ix as f32, gz - 0.5 - iz as f32);
        Some((iz * self.width + ix, dx * dx + dz * dz))
    }

    /// [`Pits::nearest`] for eight points at once (`x[k]`, `z[k]`): the vertices, their squared distances in
    /// cells, and which lanes are on the map (bit `k`), bit for bit the one-point answers.
    #[inline]
    pub fn nearest_lanes(&self, x: [f32; 8], z: [f32; 8]) -> ([usize; 8], [f32; 8], u32) {
        use wide::f32x8;
        let (half, zero) = (f32x8::splat(0.5), f32x8::ZERO);
        let (gx, gz) = (f32x8::from(x) / self.cell + half, f32x8::from(z) / self.cell + half);
        // Sides are below 2³⁰ vertices (`terrain::heightmap::MAX_CELLS`): through u32 the conversion is one instruction.
        let on = gx.simd_ge(zero)
            & gz.simd_ge(zero)
            & gx.simd_lt(f32x8::splat(self.width as u32 as f32))
            & gz.simd_lt(f32x8::splat(self.height as u32 as f32));
        let (gx, gz) = (on.select(gx, zero), on.select(gz, zero));
        let (ix, iz) = (gx.fast_trunc_int(), gz.fast_trunc_int());
        let (dx, dz) = (gx - half - f32x8::from_i32x8(ix), gz - half - f32x8::from_i32x8(iz));
        let d2 = (dx * dx + dz * dz).to_array();
        let (ix, iz) = (ix.to_array(), iz.to_array());
        (std::array::from_fn(|k| iz[k] as usize * self.width + ix[k] as usize), d2, on.to_bitmask())
    }

    /// The vertex nearest to world (x, z) (a raster index), if over the grid.
    #[inline]
    pub fn vertex_near(&self, x: f32, z: f32) -> Option<usize> {
        self.nearest(x, z).map(|(v, _)| v)
    }

    /// The pit whose basin holds vertex `v`.
    #[inline]
    pub fn basin_of(&self, v: usize) -> Option<usize> {
        let b = *self.basin.get(v)?;
        (b != 0).then(|| b as usize - 1)
    }

    /// The pit whose minimum has a vertex within `radius` cells of (x, z).
    #[inline]
    pub fn minimum_near(&self, x: f32, z: f32, radius: f32) -> Option<usize> {
        let (v, d2) = self.nearest(x, z)?;
        self.minimum_within(v, d2, radius)
    }

    /// [`Pits::minimum_near`] given the nearest vertex `v` and the squared distance `d2` to it, in cells.
    #[inline]
    pub fn minimum_within(&self, v: usize, d2: f32, radius: f32) -> Option<usize> {
        let at = self.minimum.get(v / 64).is_some_and(|b| b >> (v % 64) & 1 == 1);
        if at && d2 <= radius * radius { self.basin_of(v) } else { None }
    }

    /// The pit whose basin holds (x, z) (by its nearest vertex).
    #[inline]
    pub fn basin_at(&self, x: f32, z: f32) -> Option<usize> {
        let (v, _) = self.nearest(x, z)?;
        let b = self.basin[v];
        (b != 0).then(|| b as usize - 1)
    }

    /// All quanta settled.
    pub fn total(&self) -> u64 {
        self.quanta.iter().sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_vertices_in_lanes_are_the_nearest_one_at_a_time() {
        let map = HeightMap::new(13, 9, (0..13 * 9).map(|i| ((i * 7) % 11) as f32).collect(), 0.7).unwrap();
        let pits = Pits::new(&map);
        let hash = |i: u64| ((i.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 40) as f32) / (1u64 << 24) as f32;
        for g in 0..2000u64 {
            let x: [f32; 8] = std::array::from_fn(|k| 10.0 * hash(16 * g + k as u64) - 1.0);
            let z: [f32; 8] = std::array::from_fn(|k| 7.0 * hash(16 * g + 8 + k as u64) - 1.0);
            let (v, d2, on) = pits.nearest_lanes(x, z);
            for k in 0..8 {
                let lanes = (on >> k & 1 == 1).then(|| (v[k], d2[k].to_bits()));
                assert_eq!(lanes, pits.nearest(x[k], z[k]).map(|(v, d)| (v, d.to_bits())), "{} {}", x[k], z[k]);
            }
        }
    }

    #[test]
    fn a_minimum_beside_nodata_drains_off_the_map_like_one_on_the_border() {
        // Two pits in a 9 × 5 map: one in the middle of the left half, one beside a nodata cell on the right.
        let (w, h) = (9, 5);
        let mut data = vec![5.0f32; w * h];
        data[2 * w + 2] = 1.0;
        data[2 * w + 6] = 1.0;
        let mut mask = vec![false; w * h];
        mask[2 * w + 7] = true;
        let map = HeightMap::new(w, h, data, 1.0).unwrap().with_nodata(mask).unwrap();
        let pits = Pits::new(&map);
        assert!(pits.minimum_near(2.0, 2.0, 0.1).is_some(), "the interior pit holds water");
        assert!(pits.minimum_near(6.0, 2.0, 0.1).is_none(), "the pit beside nodata drains off the map");
    }

    #[test]
    fn the_lake_trees_watershed_gives_the_same_pits() {
        let map =
            terrain::generate(&terrain::FractalParams { amplitude: 8.0, ..terrain::FractalParams::new(6, 9) }).unwrap();
        let mask: Vec<bool> = (0..map.width() * map.height()).map(|k| k % 97 == 5).collect();
        let map = map.with_nodata(mask).unwrap();
        let (a, t) = (Pits::new(&map), terrain::lakes::LakeTree::new(&map));
        let m = t.merge_tree();
        let b = Pits::from_watershed(&map, m.labels.clone(), &m.minima);
        assert_eq!((a.basin, a.minimum, a.bottoms), (b.basin, b.minimum, b.bottoms));
    }
}
