//! The lake tree: the depression [`MergeTree`] with, for every node, its volume–level function, its capacity and the
//! saddle its overflow crosses — the hierarchy Fill–Spill–Merge (Barnes, Callaghan & Wickert 2021) fills.
//!
//! Volume uses the cell model of [`crate::depressions::Depression::volume`]: each vertex with data owns a `c × c`
//! column, and node `n`'s lake at level `L` holds
//!
//! ```text
//! V(L) = c² · Σ over the cells k of n's basins with z_k < L of (L − z_k)
//! ```
//!
//! a piecewise-linear function with breakpoints at the cell heights. Every cell of a basin below `L` drains to its
//! pit through cells no higher (the basins are the rain watershed's), so it is under the lake. Each cell belongs to
//! the *own* list of exactly one node, the one whose level range `[start, end)` holds its height (a pit from its
//! bottom to its parent's merge level; a merge from its level to its parent's; a root up to its spill level; cells
//! above a root's spill level can never be flooded and belong to none). So the tree takes O(cells) memory and a
//! volume or level lookup is one binary search.
//!
//! ```
//! use terrain::{HeightMap, lakes::LakeTree};
//! // An L∞ pyramid pit: z = max(|x − 10|, |y − 10|) on 21 × 21 cells of 1 m.
//! let data = (0..21 * 21).map(|i: i32| ((i % 21 - 10).abs().max((i / 21 - 10).abs())) as f32).collect();
//! let map = HeightMap::new(21, 21, data, 1.0)?;
//! let lakes = LakeTree::new(&map);
//! assert_eq!(lakes.volume_at(0, 2.5), 22.5);
//! assert_eq!(lakes.level_for(0, 84.0), 4.0);
//! # Ok::<(), terrain::TerrainError>(())
//! ```

use rayon::prelude::*;

use crate::depressions::{MergeNode, MergeTree, merge_tree};
use crate::heightmap::HeightMap;

/// The lake tree of a map.
#[derive(Clone, Debug)]
pub struct LakeTree {
    tree: MergeTree,
    width: usize,
    cell_area: f64,
    /// Per node, the lowest and highest level of its own lake.
    start: Vec<f32>,
    end: Vec<f32>,
    /// Node `n`'s own cells are `cells[offsets[n]..offsets[n + 1]]`, in rising height (`heights` alike).
    offsets: Vec<usize>,
    cells: Vec<u32>,
    heights: Vec<f32>,
    /// `prefix[k]`: the sum of `heights[..k]`.
    prefix: Vec<f64>,
    /// Per node, the cells of its descendants and the sum of their heights (all below its start).
    below_count: Vec<u64>,
    below_sum: Vec<f64>,
    /// Per node, the deepest pit of its subtree.
    lowest: Vec<usize>,
    /// Per cell, the node whose own list holds it (`u32::MAX` for none).
    owner: Vec<u32>,
}

/// An order-preserving key for f32 heights.
fn key(v: f32) -> u32 {
    let b = v.to_bits();
    if b & 0x8000_0000 != 0 { !b } else { b | 0x8000_0000 }
}

impl LakeTree {
    /// Builds the lake tree of `map` (its merge tree included).
    pub fn new(map: &HeightMap) -> LakeTree {
        Self::from_merge_tree(map, merge_tree(map))
    }

    /// Builds the lake tree on a merge tree already made from `map`.
    pub fn from_merge_tree(map: &HeightMap, tree: MergeTree) -> LakeTree {
        let f = map.data();
        let n_nodes = tree.nodes.len();
        let pits = tree.minima.len();
        let labels = &tree.labels;
        // Per pit, its lowest cell with data (the bottom, by total order: the same bits whatever the split) and its
        // number of cells, in a few parallel parts (each with its own per-pit arrays, so at most four).
        let parts = rayon::current_num_threads().clamp(1, 4);
        let part_len = labels.len().div_ceil(parts).max(1);
        let (bottom, sizes) = labels
            .par_chunks(part_len)
            .enumerate()
            .map(|(k, chunk)| {
                let (mut bottom, mut sizes) = (vec![f32::INFINITY; pits], vec![0usize; pits]);
                for (j, &l) in chunk.iter().enumerate() {
                    if l != 0 {
                        let (b, z) = (&mut bottom[l as usize - 1], f[k * part_len + j]);
                        if z.total_cmp(b).is_lt() {
                            *b = z;
                        }
                        sizes[l as usize - 1] += 1;
                    }
                }
                (bottom, sizes)
            })
            .reduce_with(|(mut b0, mut s0), (b1, s1)| {
                for (a, b) in b0.iter_mut().zip(b1) {
                    if b.total_cmp(a).is_lt() {
                        *a = b;
                    }
                }
                for (a, b) in s0.iter_mut().zip(s1) {
                    *a += b;
                }
                (b0, s0)
            })
            .unwrap_or_else(|| (vec![f32::INFINITY; pits], vec![0; pits]));
        let mut start = vec![0.0f32; n_nodes];
        let mut end = vec![0.0f32; n_nodes];
        for (s, node) in start.iter_mut().zip(&tree.nodes) {
            *s = match *node {
                MergeNode::Pit { minimum } => bottom[minimum],
                MergeNode::Merge { level, .. } => level,
            };
        }
        for n in 0..n_nodes {
            end[n] = match tree.parent[n] {
                Some(p) => start[p],
                None => tree.spill_level[n].unwrap_or(start[n]),
            };
            if !start[n].is_finite() {
                // A pit without a cell of data: an empty node.
                (start[n], end[n]) = (0.0, 0.0);
            }
            end[n] = end[n].max(start[n]);
        }
        // The cells by basin (raster order within a basin), each basin's then sorted in rising height: the output
        // split into parts by ranges of basins of about equal cells, each part scanning the labels for its own.
        let mut by_basin_offsets = vec![0usize; pits + 1];
        for k in 0..pits {
            by_basin_offsets[k + 1] = by_basin_offsets[k] + sizes[k];
        }
        drop(sizes);
        let total = by_basin_offsets[pits];
        let mut by_basin = vec![0u32; total];
        let cuts: Vec<usize> =
            (0..=parts).map(|p| by_basin_offsets.partition_point(|&o| o < total * p / parts)).collect();
        let mut outs: Vec<(usize, usize, &mut [u32])> = Vec::with_capacity(parts);
        let mut rest = by_basin.as_mut_slice();
        for p in 0..parts {
            let (lo, hi) = (cuts[p].min(pits), if p + 1 == parts { pits } else { cuts[p + 1].min(pits) });
            let (out, tail) = rest.split_at_mut(by_basin_offsets[hi] - by_basin_offsets[lo]);
            outs.push((lo, hi, out));
            rest = tail;
        }
        outs.into_par_iter().for_each(|(lo, hi, out)| {
            let base = by_basin_offsets[lo];
            let mut fill: Vec<usize> = by_basin_offsets[lo..hi].iter().map(|o| o - base).collect();
            for (i, &l) in labels.iter().enumerate() {
                let b = (l as usize).wrapping_sub(1);
                if (lo..hi).contains(&b) {
                    let s = &mut fill[b - lo];
                    out[*s] = i as u32;
                    *s += 1;
                }
            }
        });
        sort_runs(&mut by_basin, &by_basin_offsets, f);
        // Walk each basin's cells up its pit's path: a cell goes to the node whose range holds its height.
        const NONE: u32 = u32::MAX;
        let mut node_of = vec![NONE; by_basin.len()];
        let mut counts = vec![0usize; n_nodes + 1];
        for b in 0..pits {
            let mut n = Some(b);
            for k in by_basin_offsets[b]..by_basin_offsets[b + 1] {
                let z = f[by_basin[k] as usize];
                while let Some(m) = n {
                    if z < end[m] {
                        break;
                    }
                    n = tree.parent[m];
                }
                let Some(m) = n else { break };
                node_of[k] = m as u32;
                counts[m + 1] += 1;
            }
        }
        for k in 0..n_nodes {
            counts[k + 1] += counts[k];
        }
        let offsets = counts;
        let mut fill = offsets.clone();
        let mut cells = vec![0u32; offsets[n_nodes]];
        let mut owner = vec![NONE; labels.len()];
        for (k, &m) in node_of.iter().enumerate() {
            if m != NONE {
                let s = &mut fill[m as usize];
                cells[*s] = by_basin[k];
                owner[by_basin[k] as usize] = m;
                *s += 1;
            }
        }
        drop(by_basin);
        sort_runs(&mut cells, &offsets, f);
        let heights: Vec<f32> = cells.iter().map(|&c| f[c as usize]).collect();
        let mut prefix = Vec::with_capacity(heights.len() + 1);
        let mut sum = 0.0f64;
        prefix.push(0.0);
        for &z in &heights {
            sum += z as f64;
            prefix.push(sum);
        }
        // Descendants' cells, bottom up (children come before their parents).
        let mut below_count = vec![0u64; n_nodes];
        let mut below_sum = vec![0.0f64; n_nodes];
        let mut lowest: Vec<usize> = (0..n_nodes).collect();
        for n in 0..n_nodes {
            if let MergeNode::Merge { children, .. } = tree.nodes[n] {
                let mut best: Option<usize> = None;
                for c in children {
                    below_count[n] += below_count[c] + (offsets[c + 1] - offsets[c]) as u64;
                    below_sum[n] += below_sum[c] + (prefix[offsets[c + 1]] - prefix[offsets[c]]);
                    let p = lowest[c];
                    if best.is_none_or(|q| start[p].total_cmp(&start[q]).then(p.cmp(&q)).is_lt()) {
                        best = Some(p);
                    }
                }
                lowest[n] = best.expect("two children");
            }
        }
        let c = map.cell_size() as f64;
        LakeTree {
            tree,
            width: map.width(),
            cell_area: c * c,
            start,
            end,
            offsets,
            cells,
            heights,
            prefix,
            below_count,
            below_sum,
            lowest,
            owner,
        }
    }

    /// The node whose own list holds `cell` (a raster index): the node a lake must reach to flood it. `None` for
    /// nodata and for cells above every spill level.
    #[inline]
    pub fn owner(&self, cell: usize) -> Option<usize> {
        let o = *self.owner.get(cell)?;
        (o != u32::MAX).then_some(o as usize)
    }

    /// The merge tree this lake tree is built on (its basins in `labels`).
    pub fn merge_tree(&self) -> &MergeTree {
        &self.tree
    }

    /// The number of nodes (pits first, then merges in rising level).
    pub fn len(&self) -> usize {
        self.start.len()
    }

    /// Whether the tree has no node (a map without a pit).
    pub fn is_empty(&self) -> bool {
        self.start.is_empty()
    }

    /// The number of pits (regional minima).
    pub fn pits(&self) -> usize {
        self.tree.minima.len()
    }

    /// The map's width in vertices (cells are raster indices).
    pub fn width(&self) -> usize {
        self.width
    }

    /// The area each vertex's column covers, squared map units.
    pub fn cell_area(&self) -> f64 {
        self.cell_area
    }

    /// Node `n`'s parent.
    pub fn parent(&self, n: usize) -> Option<usize> {
        self.tree.parent[n]
    }

    /// Node `n`'s children (`None` for a pit).
    pub fn children(&self, n: usize) -> Option<[usize; 2]> {
        match self.tree.nodes[n] {
            MergeNode::Merge { children, .. } => Some(children),
            MergeNode::Pit { .. } => None,
        }
    }

    /// The level node `n`'s own lake starts at: a pit's bottom, a merge's saddle.
    pub fn start_level(&self, n: usize) -> f32 {
        self.start[n]
    }

    /// The level at which node `n` is full: its parent's merge level, or a root's spill level.
    pub fn end_level(&self, n: usize) -> f32 {
        self.end[n]
    }

    /// Node `n`'s own cells (raster indices), in rising height.
    pub fn own_cells(&self, n: usize) -> &[u32] {
        &self.cells[self.offsets[n]..self.offsets[n + 1]]
    }

    /// The heights of node `n`'s own cells, rising.
    pub fn own_heights(&self, n: usize) -> &[f32] {
        &self.heights[self.offsets[n]..self.offsets[n + 1]]
    }

    /// How many of node `n`'s own cells lie below `level` (are flooded by a lake at that level).
    pub fn own_cells_below(&self, n: usize, level: f32) -> usize {
        self.own_heights(n).partition_point(|&z| z < level)
    }

    /// The cells a lake at node `n` covers when at `level` (its descendants' cells and its own below the level).
    pub fn cells_below(&self, n: usize, level: f32) -> u64 {
        self.below_count[n] + self.own_cells_below(n, level) as u64
    }

    /// The volume of node `n`'s lake at `level` (clamped to the node's range), cubic map units.
    pub fn volume_at(&self, n: usize, level: f32) -> f64 {
        let l = level.clamp(self.start[n], self.end[n]);
        let k = self.own_cells_below(n, l);
        let count = self.below_count[n] + k as u64;
        let sum = self.below_sum[n] + (self.prefix[self.offsets[n] + k] - self.prefix[self.offsets[n]]);
        ((count as f64 * l as f64 - sum) * self.cell_area).max(0.0)
    }

    /// Node `n`'s capacity: the volume at which it is full.
    pub fn capacity(&self, n: usize) -> f64 {
        self.volume_at(n, self.end[n])
    }

    /// The level of node `n`'s lake holding `volume` (the inverse of [`LakeTree::volume_at`], within the node's
    /// range).
    pub fn level_for(&self, n: usize, volume: f64) -> f32 {
        let (s, e) = (self.start[n], self.end[n]);
        if volume.is_nan() || volume <= 0.0 {
            return s;
        }
        let t = volume / self.cell_area;
        let hs = self.own_heights(n);
        let o = self.offsets[n];
        let (bc, bs) = (self.below_count[n] as f64, self.below_sum[n]);
        // The own cells the level passes: those where the volume at their height is below the target (the volume
        // at the k-th cell's height is non-decreasing in k; tied cells add nothing).
        let volume_at_cell = |k: usize| (bc + k as f64) * hs[k] as f64 - (bs + self.prefix[o + k] - self.prefix[o]);
        let (mut lo, mut hi) = (0, hs.len());
        while lo < hi {
            let mid = (lo + hi) / 2;
            if volume_at_cell(mid) < t {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        let j = lo;
        let count = bc + j as f64;
        if count == 0.0 {
            return s;
        }
        let level = (t + bs + self.prefix[o + j] - self.prefix[o]) / count;
        let mut l = level as f32;
        if j > 0 {
            l = l.max(hs[j - 1]);
        }
        if j < hs.len() {
            l = l.min(hs[j]);
        }
        l.clamp(s, e)
    }

    /// The pit whose basin holds `cell` (a raster index), `None` for nodata.
    pub fn basin(&self, cell: usize) -> Option<usize> {
        let l = *self.tree.labels.get(cell)?;
        (l != 0).then(|| l as usize - 1)
    }

    /// The pit where node `n`'s overflow enters: across its saddle into its sibling's basins, or for a root the
    /// pit it spills into; `None` where the overflow leaves the map.
    pub fn entry_pit(&self, n: usize) -> Option<usize> {
        match self.tree.parent[n] {
            Some(_) => self.tree.outlets[n].and_then(|o| o.outside).and_then(|c| self.basin(c)),
            None => self.tree.spills_into[n],
        }
    }

    /// The deepest pit of node `n`'s subtree.
    pub fn lowest_pit(&self, n: usize) -> usize {
        self.lowest[n]
    }
}

/// Sorts each run `v[offsets[k]..offsets[k + 1]]` of cell indices by height (then index), in parallel.
fn sort_runs(v: &mut [u32], offsets: &[usize], f: &[f32]) {
    let mut runs: Vec<&mut [u32]> = Vec::with_capacity(offsets.len());
    let mut rest = v;
    for k in 0..offsets.len().saturating_sub(1) {
        let (run, tail) = rest.split_at_mut(offsets[k + 1] - offsets[k]);
        if run.len() > 1 {
            runs.push(run);
        }
        rest = tail;
    }
    // Each run's keys gathered once into a scratch buffer and sorted there (a comparison reads no height).
    runs.par_iter_mut().for_each_init(Vec::new, |keys: &mut Vec<u64>, r| {
        keys.clear();
        keys.extend(r.iter().map(|&c| ((key(f[c as usize]) as u64) << 32) | c as u64));
        keys.sort_unstable();
        for (c, k) in r.iter_mut().zip(keys.iter()) {
            *c = *k as u32;
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pyramid() -> HeightMap {
        let data = (0..21 * 21).map(|i: i32| ((i % 21 - 10).abs().max((i / 21 - 10).abs())) as f32).collect();
        HeightMap::new(21, 21, data, 1.0).unwrap()
    }

    #[test]
    fn the_pyramid_pit_holds_the_known_volumes() {
        let t = LakeTree::new(&pyramid());
        assert_eq!(t.pits(), 1);
        assert_eq!((t.start_level(0), t.end_level(0)), (0.0, 10.0));
        for (l, v) in [(1.0, 1.0), (2.5, 22.5), (3.5, 59.5), (4.0, 84.0)] {
            assert_eq!(t.volume_at(0, l), v, "V({l})");
            assert!((t.level_for(0, v) - l).abs() < 1e-6, "level for {v}: {}", t.level_for(0, v));
        }
        assert_eq!(t.level_for(0, 0.0), 0.0);
        assert_eq!(t.level_for(0, 1e12), 10.0, "a full pit stays at its spill level");
        assert_eq!(t.cells_below(0, 2.5), 25);
    }

    /// Brute force: the volume below `level` of every cell in the basins of the pits under node `n`.
    fn brute(t: &LakeTree, map: &HeightMap, n: usize, level: f32) -> f64 {
        let mut pits = vec![false; t.pits()];
        let mut stack = vec![n];
        while let Some(m) = stack.pop() {
            match t.children(m) {
                Some(c) => stack.extend(c),
                None => pits[m] = true,
            }
        }
        let l = level.clamp(t.start_level(n), t.end_level(n));
        (0..map.data().len())
            .filter(|&i| t.basin(i).is_some_and(|p| pits[p]) && map.data()[i] < l)
            .map(|i| (l - map.data()[i]) as f64)
            .sum::<f64>()
            * t.cell_area()
    }

    #[test]
    fn volumes_equal_the_brute_force_sum_on_random_maps() {
        use rand_core::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..6 {
            let (w, h) = (12 + (rng.next_u32() % 9) as usize, 10 + (rng.next_u32() % 9) as usize);
            let data = (0..w * h).map(|_| (rng.next_u32() % 40) as f32 * 0.25).collect();
            let map = HeightMap::new(w, h, data, 2.0).unwrap();
            let t = LakeTree::new(&map);
            let owned: usize = (0..t.len()).map(|n| t.own_cells(n).len()).sum();
            assert!(owned <= w * h);
            for n in 0..t.len() {
                let (s, e) = (t.start_level(n), t.end_level(n));
                for k in 0..=8 {
                    let l = s + (e - s) * k as f32 / 8.0;
                    let (v, b) = (t.volume_at(n, l), brute(&t, &map, n, l));
                    assert!((v - b).abs() < 1e-6 * (1.0 + b), "node {n} at {l}: {v} vs {b}");
                    let back = t.level_for(n, v);
                    assert!((t.volume_at(n, back) - v).abs() < 1e-4 * (1.0 + v), "node {n}: level {back} for {v}");
                }
                if let Some([a, b]) = t.children(n) {
                    let joined = t.capacity(a) + t.capacity(b);
                    assert!((t.volume_at(n, s) - joined).abs() < 1e-6 * (1.0 + joined), "a merge starts full");
                }
            }
        }
    }

    #[test]
    fn nodata_is_outside_every_basin() {
        // Two pits; the right one next to a nodata cell drains there, at once.
        #[rustfmt::skip]
        let m = HeightMap::new(7, 3, vec![
            9.0, 9.0, 9.0, 9.0, 9.0, 9.0, 9.0,
            9.0, 1.0, 5.0, 9.0, 2.0, 9.0, 9.0,
            9.0, 9.0, 9.0, 9.0, 9.0, 0.0, 9.0,
        ], 1.0).unwrap();
        let mut mask = vec![false; 21];
        mask[2 * 7 + 5] = true;
        let m = m.with_nodata(mask).unwrap();
        let t = LakeTree::new(&m);
        assert_eq!(t.basin(2 * 7 + 5), None);
        let right = t.basin(7 + 4).unwrap();
        assert_eq!(t.capacity(right), 0.0, "its water leaves through the nodata cell");
        assert_eq!(t.entry_pit(right), None);
        let left = t.basin(7 + 1).unwrap();
        assert_eq!(t.end_level(left), 9.0, "the left pit's rim is 9 m high all round");
        assert_eq!(t.capacity(left), (9.0 - 1.0) + (9.0 - 5.0));
    }
}
