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

use std::sync::atomic::{AtomicU32, Ordering};

use rayon::prelude::*;

use crate::depressions::{MergeNode, MergeTree, merge_tree};
use crate::heightmap::HeightMap;
use crate::watershed::{from_order_key, order_key};

/// The lake tree of a map.
#[derive(Clone, Debug)]
pub struct LakeTree {
    tree: MergeTree,
    width: usize,
    cell_area: f64,
    /// Per node, its levels, its own cells' place and its descendants' sums: what a volume or level lookup reads,
    /// in one cache line.
    ranges: Vec<NodeRange>,
    /// Node `n`'s own cells in rising height (`heights` alike), from `ranges[n].offset`.
    cells: Vec<u32>,
    heights: Vec<f32>,
    /// `prefix[offset + k]`: the sum of a node's first `k` own heights.
    prefix: Vec<f64>,
    /// Per node, the deepest pit of its subtree.
    lowest: Vec<usize>,
    /// Per cell, the node whose own list holds it, plus one (0 for none).
    owner: Vec<u32>,
}

/// One node's range of levels and sums.
#[derive(Clone, Copy, Debug, Default)]
struct NodeRange {
    /// The lowest and highest level of its own lake.
    start: f32,
    end: f32,
    /// Its own cells: `len` from `offset`, and the sum of their heights.
    offset: usize,
    len: u32,
    own_sum: f64,
    /// Its descendants' cells and the sum of their heights (all below its start).
    below_count: u64,
    below_sum: f64,
}

/// One linear piece of a node's volume–level function: the levels between two own cells' heights (found by
/// [`LakeTree::level_piece`]), enough to give the level of any volume it holds without reading the tree.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelPiece {
    /// The volumes it holds, over the cell area: above `above`, up to `up_to`.
    above: f64,
    up_to: f64,
    /// The flooded cells' height sums (below the node, and its own) and count.
    below_sum: f64,
    own_sum: f64,
    count: f64,
    cell_area: f64,
    /// The heights it lies between, and the node's range.
    low: f32,
    high: f32,
    start: f32,
    end: f32,
}

impl LevelPiece {
    /// A piece that holds no volume (every lookup misses it).
    pub const EMPTY: LevelPiece = LevelPiece {
        above: f64::INFINITY,
        up_to: f64::NEG_INFINITY,
        below_sum: 0.0,
        own_sum: 0.0,
        count: 0.0,
        cell_area: 1.0,
        low: 0.0,
        high: 0.0,
        start: 0.0,
        end: 0.0,
    };

    /// The largest volume it holds.
    #[inline]
    pub fn max_volume(&self) -> f64 {
        self.up_to * self.cell_area
    }

    /// The level of `volume`, the same as [`LakeTree::level_for`]'s; `None` when the volume is beyond this piece.
    #[inline]
    pub fn level(&self, volume: f64) -> Option<f32> {
        if volume.is_nan() || volume <= 0.0 {
            return (self.up_to >= self.above).then_some(self.start);
        }
        let t = volume / self.cell_area;
        if !(t > self.above && t <= self.up_to) {
            return None;
        }
        if self.count == 0.0 {
            return Some(self.start);
        }
        let level = (t + self.below_sum + self.own_sum) / self.count;
        Some((level as f32).max(self.low).min(self.high).clamp(self.start, self.end))
    }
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
        // Each pit's bottom is its regional minimum (every cell of a basin drains to it through cells no lower), by
        // total order over the minimum's cells so that the bits do not depend on which cell is read.
        let mut start = vec![0.0f32; n_nodes];
        let mut end = vec![0.0f32; n_nodes];
        for (s, node) in start.iter_mut().zip(&tree.nodes) {
            *s = match *node {
                MergeNode::Pit { minimum } => tree.minima[minimum]
                    .cells
                    .iter()
                    .map(|&(x, y)| f[y * map.width() + x])
                    .min_by(f32::total_cmp)
                    .unwrap_or(f32::INFINITY),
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
        // Each cell's owner: the first node up from its pit whose range reaches above its height (the ends rise up
        // the tree), found through skew-binary jump pointers in O(log depth); counted per node in each part.
        let owners = Owners::new(&tree.parent, &end);
        let parts = rayon::current_num_threads().clamp(1, 8);
        let part_len = f.len().div_ceil(parts).max(1);
        // Owners + 1 (0 for none): a zeroed allocation, its pages first touched by the parallel parts.
        let mut owner = vec![0u32; f.len()];
        let counts: Vec<Vec<u32>> = owner
            .par_chunks_mut(part_len)
            .zip(tree.labels.par_chunks(part_len))
            .zip(f.par_chunks(part_len))
            .map(|((out, labels), heights)| {
                let mut counts = vec![0u32; n_nodes];
                // The last cell's answer holds for a cell of the same basin within the heights it held for
                // (neighbours in raster order mostly share a basin and an owner).
                let mut last = (0u32, f32::INFINITY, f32::NEG_INFINITY, None);
                for ((o, &l), &z) in out.iter_mut().zip(labels).zip(heights) {
                    if l == 0 {
                        continue;
                    }
                    let (basin, low, high, owner) = last;
                    let m = if basin == l && low <= z && z < high {
                        owner
                    } else {
                        let (m, low, high) = owners.of(l as usize - 1, z);
                        last = (l, low, high, m);
                        m
                    };
                    if let Some(m) = m {
                        *o = m as u32 + 1;
                        counts[m] += 1;
                    }
                }
                counts
            })
            .collect();
        let mut offsets = vec![0usize; n_nodes + 1];
        for n in 0..n_nodes {
            offsets[n + 1] = offsets[n] + counts.iter().map(|c| c[n] as usize).sum::<usize>();
        }
        // Cells by owner, in raster order within a node: each part writes its cells after the earlier parts'.
        let cells: Vec<AtomicU32> = (0..offsets[n_nodes]).map(|_| AtomicU32::new(0)).collect();
        let mut next: Vec<usize> = offsets[..n_nodes].to_vec();
        let fills: Vec<Vec<usize>> = counts
            .iter()
            .map(|c| {
                let fill = next.clone();
                for (s, &k) in next.iter_mut().zip(c) {
                    *s += k as usize;
                }
                fill
            })
            .collect();
        drop(counts);
        owner.par_chunks(part_len).zip(fills).enumerate().for_each(|(p, (chunk, mut fill))| {
            for (j, &m) in chunk.iter().enumerate() {
                if m != 0 {
                    let s = &mut fill[m as usize - 1];
                    cells[*s].store((p * part_len + j) as u32, Ordering::Relaxed);
                    *s += 1;
                }
            }
        });
        let mut cells: Vec<u32> = cells.into_iter().map(AtomicU32::into_inner).collect();
        let (heights, prefix, own_sum) = sort_runs(&mut cells, &offsets, f);
        // Descendants' cells, bottom up (children come before their parents).
        let mut below_count = vec![0u64; n_nodes];
        let mut below_sum = vec![0.0f64; n_nodes];
        let mut lowest: Vec<usize> = (0..n_nodes).collect();
        for n in 0..n_nodes {
            if let MergeNode::Merge { children, .. } = tree.nodes[n] {
                let mut best: Option<usize> = None;
                for c in children {
                    below_count[n] += below_count[c] + (offsets[c + 1] - offsets[c]) as u64;
                    below_sum[n] += below_sum[c] + own_sum[c];
                    let p = lowest[c];
                    if best.is_none_or(|q| start[p].total_cmp(&start[q]).then(p.cmp(&q)).is_lt()) {
                        best = Some(p);
                    }
                }
                lowest[n] = best.expect("two children");
            }
        }
        let ranges = (0..n_nodes)
            .map(|n| NodeRange {
                start: start[n],
                end: end[n],
                offset: offsets[n],
                len: (offsets[n + 1] - offsets[n]) as u32,
                own_sum: own_sum[n],
                below_count: below_count[n],
                below_sum: below_sum[n],
            })
            .collect();
        let c = map.cell_size() as f64;
        LakeTree { tree, width: map.width(), cell_area: c * c, ranges, cells, heights, prefix, lowest, owner }
    }

    /// The node whose own list holds `cell` (a raster index): the node a lake must reach to flood it. `None` for
    /// nodata and for cells above every spill level.
    #[inline]
    pub fn owner(&self, cell: usize) -> Option<usize> {
        let o = *self.owner.get(cell)?;
        o.checked_sub(1).map(|o| o as usize)
    }

    /// The vertices of its map (the raster's cells, nodata included).
    pub fn vertices(&self) -> usize {
        self.owner.len()
    }

    /// The merge tree this lake tree is built on (its basins in `labels`).
    pub fn merge_tree(&self) -> &MergeTree {
        &self.tree
    }

    /// The number of nodes (pits first, then merges in rising level).
    #[inline]
    pub fn len(&self) -> usize {
        self.ranges.len()
    }

    /// Whether the tree has no node (a map without a pit).
    pub fn is_empty(&self) -> bool {
        self.ranges.is_empty()
    }

    /// The number of pits (regional minima).
    #[inline]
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
    #[inline]
    pub fn parent(&self, n: usize) -> Option<usize> {
        self.tree.parent[n]
    }

    /// Node `n`'s children (`None` for a pit).
    #[inline]
    pub fn children(&self, n: usize) -> Option<[usize; 2]> {
        match self.tree.nodes[n] {
            MergeNode::Merge { children, .. } => Some(children),
            MergeNode::Pit { .. } => None,
        }
    }

    /// The level node `n`'s own lake starts at: a pit's bottom, a merge's saddle.
    #[inline]
    pub fn start_level(&self, n: usize) -> f32 {
        self.ranges[n].start
    }

    /// The level at which node `n` is full: its parent's merge level, or a root's spill level.
    #[inline]
    pub fn end_level(&self, n: usize) -> f32 {
        self.ranges[n].end
    }

    /// Node `n`'s own cells (raster indices), in rising height.
    #[inline]
    pub fn own_cells(&self, n: usize) -> &[u32] {
        let r = &self.ranges[n];
        &self.cells[r.offset..r.offset + r.len as usize]
    }

    /// The heights of node `n`'s own cells, rising.
    #[inline]
    pub fn own_heights(&self, n: usize) -> &[f32] {
        let r = &self.ranges[n];
        &self.heights[r.offset..r.offset + r.len as usize]
    }

    /// How many of node `n`'s own cells lie below `level` (are flooded by a lake at that level).
    #[inline]
    pub fn own_cells_below(&self, n: usize, level: f32) -> usize {
        self.own_heights(n).partition_point(|&z| z < level)
    }

    /// [`LakeTree::own_cells_below`] searched out from `from` (galloping, then halving): the same count, in steps
    /// of the distance to it rather than of the node's size — for a level that moved a little since the count
    /// `from` was found.
    #[inline]
    pub fn own_cells_below_from(&self, n: usize, level: f32, from: usize) -> usize {
        let hs = self.own_heights(n);
        let from = from.min(hs.len());
        if from == hs.len() || hs[from] >= level {
            // At or below `from`: out from it downwards.
            let mut step = 1;
            let mut lo = 0;
            let mut hi = from;
            while step <= from {
                if hs[from - step] < level {
                    lo = from - step + 1;
                    break;
                }
                hi = from - step;
                step *= 2;
            }
            return lo + hs[lo..hi].partition_point(|&z| z < level);
        }
        let mut step = 1;
        let (mut lo, mut hi) = (from + 1, hs.len());
        while from + step < hs.len() {
            if hs[from + step] >= level {
                hi = from + step;
                break;
            }
            lo = from + step + 1;
            step *= 2;
        }
        lo + hs[lo..hi].partition_point(|&z| z < level)
    }

    /// The sum of node `n`'s first `k` own heights (`k` up to their number).
    #[inline]
    fn own_sum_to(&self, n: usize, k: usize) -> f64 {
        let r = &self.ranges[n];
        if k == r.len as usize { r.own_sum } else { self.prefix[r.offset + k] }
    }

    /// The cells a lake at node `n` covers when at `level` (its descendants' cells and its own below the level).
    pub fn cells_below(&self, n: usize, level: f32) -> u64 {
        self.ranges[n].below_count + self.own_cells_below(n, level) as u64
    }

    /// The volume of node `n`'s lake at `level` (clamped to the node's range), cubic map units.
    pub fn volume_at(&self, n: usize, level: f32) -> f64 {
        let r = &self.ranges[n];
        let l = level.clamp(r.start, r.end);
        let k = self.own_cells_below(n, l);
        let count = r.below_count + k as u64;
        let sum = r.below_sum + self.own_sum_to(n, k);
        ((count as f64 * l as f64 - sum) * self.cell_area).max(0.0)
    }

    /// Node `n`'s capacity: the volume at which it is full.
    pub fn capacity(&self, n: usize) -> f64 {
        self.volume_at(n, self.ranges[n].end)
    }

    /// The level of node `n`'s lake holding `volume` (the inverse of [`LakeTree::volume_at`], within the node's
    /// range).
    pub fn level_for(&self, n: usize, volume: f64) -> f32 {
        self.level_from(n, volume, &mut 0)
    }

    /// [`LakeTree::level_for`], its search started from `cursor`: the number of own cells flooded that an earlier
    /// call for the same node left there (and this one updates). A lake whose water changed a little since finds
    /// its level in a step or two; any cursor gives the same level.
    pub fn level_from(&self, n: usize, volume: f64, cursor: &mut u32) -> f32 {
        if volume.is_nan() || volume <= 0.0 {
            return self.ranges[n].start;
        }
        self.level_piece(n, volume, cursor).level(volume).expect("a piece holds the volume it was found for")
    }

    /// The piece of node `n`'s volume–level function that holds `volume` (searched from `cursor`, as
    /// [`LakeTree::level_from`] does): while a lake's water stays within it, [`LevelPiece::level`] gives the same
    /// level as [`LakeTree::level_for`] without reading the tree.
    pub fn level_piece(&self, n: usize, volume: f64, cursor: &mut u32) -> LevelPiece {
        let r = &self.ranges[n];
        let t = volume / self.cell_area;
        let (o, len) = (r.offset, r.len as usize);
        let (hs, pre) = (&self.heights[o..o + len], &self.prefix[o..o + len]);
        let (bc, bs) = (r.below_count as f64, r.below_sum);
        // The own cells the level passes: those where the volume at their height is below the target (the volume
        // at the k-th cell's height is non-decreasing in k; tied cells add nothing). Every k below `lo` passes, none
        // from `hi` on: galloping out from the cursor, then halving.
        let volume_at_cell = |k: usize| (bc + k as f64) * hs[k] as f64 - (bs + pre[k]);
        let c = (*cursor as usize).min(len);
        let (mut lo, mut hi);
        let mut step = 1;
        if c < len && volume_at_cell(c) < t {
            (lo, hi) = (c + 1, len);
            while c + step < len {
                if volume_at_cell(c + step) >= t {
                    hi = c + step;
                    break;
                }
                lo = c + step + 1;
                step *= 2;
            }
        } else {
            (lo, hi) = (0, c);
            while step <= c {
                if volume_at_cell(c - step) < t {
                    lo = c - step + 1;
                    break;
                }
                hi = c - step;
                step *= 2;
            }
        }
        while lo < hi {
            let mid = (lo + hi) / 2;
            if volume_at_cell(mid) < t {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        let j = lo;
        *cursor = j as u32;
        LevelPiece {
            above: if j > 0 { volume_at_cell(j - 1) } else { f64::NEG_INFINITY },
            up_to: if j < len { volume_at_cell(j) } else { f64::INFINITY },
            below_sum: bs,
            own_sum: if j == len { r.own_sum } else { pre[j] },
            count: bc + j as f64,
            cell_area: self.cell_area,
            low: if j > 0 { hs[j - 1] } else { f32::NEG_INFINITY },
            high: if j < len { hs[j] } else { f32::INFINITY },
            start: r.start,
            end: r.end,
        }
    }

    /// Node `n`'s entry in the tree's table of nodes: what a level search or a count of its cells reads first.
    /// For reading ahead (a prefetch hint) only: the value is opaque.
    #[inline]
    pub fn level_entry(&self, n: usize) -> &impl Sized {
        &self.ranges[n]
    }

    /// Node `n`'s own cell `k` (rising): its height, the prefix sum of the heights below it and its raster index, as
    /// references to read ahead what a level search from `k` reads; `None` past its cells.
    #[inline]
    pub fn level_cell(&self, n: usize, k: usize) -> Option<(&f32, &f64, &u32)> {
        let r = &self.ranges[n];
        (k < r.len as usize)
            .then(|| (&self.heights[r.offset + k], &self.prefix[r.offset + k], &self.cells[r.offset + k]))
    }

    /// The pit whose basin holds `cell` (a raster index), `None` for nodata.
    #[inline]
    pub fn basin(&self, cell: usize) -> Option<usize> {
        let l = *self.tree.labels.get(cell)?;
        (l != 0).then(|| l as usize - 1)
    }

    /// The pit where node `n`'s overflow enters: across its saddle into its sibling's basins, or for a root the
    /// pit it spills into; `None` where the overflow leaves the map.
    #[inline]
    pub fn entry_pit(&self, n: usize) -> Option<usize> {
        match self.tree.parent[n] {
            Some(_) => self.tree.outlets[n].and_then(|o| o.outside).and_then(|c| self.basin(c)),
            None => self.tree.spills_into[n],
        }
    }

    /// The deepest pit of node `n`'s subtree.
    #[inline]
    pub fn lowest_pit(&self, n: usize) -> usize {
        self.lowest[n]
    }
}

/// Sorts each run `v[offsets[k]..offsets[k + 1]]` of cell indices by height (then index), in parallel, and gives
/// their heights, each run's prefix sums of them (from 0 at its start) and each run's sum.
fn sort_runs(v: &mut [u32], offsets: &[usize], f: &[f32]) -> (Vec<f32>, Vec<f64>, Vec<f64>) {
    let runs = offsets.len().saturating_sub(1);
    let mut heights = vec![0.0f32; v.len()];
    let mut prefix = vec![0.0f64; v.len()];
    let mut sums = vec![0.0f64; runs];
    let mut parts = Vec::with_capacity(runs);
    let (mut rv, mut rh, mut rp) = (&mut *v, heights.as_mut_slice(), prefix.as_mut_slice());
    for (k, sum) in sums.iter_mut().enumerate() {
        let len = offsets[k + 1] - offsets[k];
        let (a, ta) = rv.split_at_mut(len);
        let (b, tb) = rh.split_at_mut(len);
        let (c, tc) = rp.split_at_mut(len);
        if len > 0 {
            parts.push((a, b, c, sum));
        }
        (rv, rh, rp) = (ta, tb, tc);
    }
    // Each run's keys gathered once into a scratch buffer and sorted there (a comparison reads no height; the
    // height is read back from the key).
    parts.par_iter_mut().with_min_len(64).for_each_init(Vec::new, |keys: &mut Vec<u64>, (cells, hs, pre, sum)| {
        keys.clear();
        keys.extend(cells.iter().map(|&c| ((order_key(f[c as usize]) as u64) << 32) | c as u64));
        keys.sort_unstable();
        let mut s = 0.0f64;
        for (((c, h), p), &k) in cells.iter_mut().zip(hs.iter_mut()).zip(pre.iter_mut()).zip(keys.iter()) {
            *c = k as u32;
            *h = from_order_key((k >> 32) as u32);
            *p = s;
            s += *h as f64;
        }
        **sum = s;
    });
    (heights, prefix, sums)
}

/// Finds a cell's owner: the first node up from its pit whose end is above the cell's height. The ends never fall
/// going up, so a skew-binary jump pointer (Myers 1983) skips every node it passes when its own end is low enough.
struct Owners {
    links: Vec<Link>,
}

/// A node's end, jump pointer and parent ([`u32::MAX`] for a root), read together.
#[derive(Clone, Copy)]
struct Link {
    end: f32,
    jump: u32,
    parent: u32,
}

impl Owners {
    fn new(parent: &[Option<usize>], end: &[f32]) -> Owners {
        let n = parent.len();
        let mut links: Vec<Link> = (0..n)
            .map(|k| Link { end: end[k], jump: k as u32, parent: parent[k].map_or(u32::MAX, |p| p as u32) })
            .collect();
        let mut depth = vec![0u32; n];
        // Parents come after their children: top down is in falling index.
        for k in (0..n).rev() {
            if let Some(p) = parent[k] {
                debug_assert!(p > k, "a merge comes after its children");
                let j = links[p].jump as usize;
                let jj = links[j].jump as usize;
                depth[k] = depth[p] + 1;
                links[k].jump = if depth[p] - depth[j] == depth[j] - depth[jj] { jj as u32 } else { p as u32 };
            }
        }
        Owners { links }
    }

    /// The owner of a cell of height `z` in pit `pit`'s basin (`None` above every end), and the heights from
    /// `low` up to `high` for which that answer holds in this basin.
    #[inline]
    fn of(&self, pit: usize, z: f32) -> (Option<usize>, f32, f32) {
        let (mut n, mut low) = (pit, f32::NEG_INFINITY);
        let mut link = self.links[n];
        while z >= link.end {
            let j = link.jump as usize;
            if j != n && z >= self.links[j].end {
                n = j;
            } else {
                low = link.end;
                if link.parent == u32::MAX {
                    return (None, low, f32::INFINITY);
                }
                n = link.parent as usize;
            }
            link = self.links[n];
        }
        (Some(n), low, link.end)
    }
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
    fn counting_out_from_a_start_gives_the_full_search_count() {
        use rand_core::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        // Ties (heights in quarter metres) and nodes of many sizes.
        let data = (0..40 * 40).map(|_| (rng.next_u32() % 24) as f32 * 0.25).collect();
        let t = LakeTree::new(&HeightMap::new(40, 40, data, 1.0).unwrap());
        for n in 0..t.len() {
            let len = t.own_heights(n).len();
            for _ in 0..8 {
                let level = (rng.next_u32() % 30) as f32 * 0.25 - 0.5 + (rng.next_u32() % 2) as f32 * 0.1;
                let from = rng.next_u32() as usize % (len + 2);
                assert_eq!(t.own_cells_below_from(n, level, from), t.own_cells_below(n, level), "node {n}");
            }
        }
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
                    let len = t.own_cells(n).len() as u32;
                    for mut cursor in [0, 1, len / 3, len / 2, len.saturating_sub(1), len, u32::MAX] {
                        let from = t.level_from(n, v, &mut cursor);
                        assert_eq!(from.to_bits(), back.to_bits(), "node {n}, volume {v}, cursor {cursor}");
                        assert_eq!(t.level_from(n, v, &mut cursor).to_bits(), back.to_bits(), "from where it ended");
                    }
                    if v > 0.0 {
                        let piece = t.level_piece(n, v, &mut 0);
                        assert_eq!(
                            piece.level(v).map(f32::to_bits),
                            Some(back.to_bits()),
                            "node {n}: the piece of {v}"
                        );
                        for w in [v * 0.999, v * 0.99, v * 1.001, v * 1.01, v + 1.0, piece.max_volume()] {
                            if let Some(l) = piece.level(w) {
                                assert_eq!(
                                    l.to_bits(),
                                    t.level_for(n, w).to_bits(),
                                    "node {n}: {w} in the piece of {v}"
                                );
                            }
                        }
                    }
                }
                if let Some([a, b]) = t.children(n) {
                    let joined = t.capacity(a) + t.capacity(b);
                    assert!((t.volume_at(n, s) - joined).abs() < 1e-6 * (1.0 + joined), "a merge starts full");
                }
            }
        }
    }

    /// The owners by jump pointers against the plain walk up the tree, on maps deep enough for long jumps (a
    /// staircase of pits along a valley), with nodata holes; the own lists in rising height with their sums.
    #[test]
    fn owners_are_the_first_node_up_whose_range_holds_the_height() {
        use rand_core::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for round in 0..8 {
            let (w, h) = (40 + (rng.next_u32() % 30) as usize, 30 + (rng.next_u32() % 30) as usize);
            let data = (0..w * h)
                .map(|i| {
                    let (x, y) = ((i % w) as f32, (i / w) as f32);
                    // A tilted valley with bumps: pits in a chain, each spilling into the next.
                    let bump = (rng.next_u32() % 16) as f32 * if round % 2 == 0 { 0.25 } else { 0.37 };
                    0.05 * x + (y - h as f32 / 2.0).abs() * 0.3 + bump
                })
                .collect();
            let mut map = HeightMap::new(w, h, data, 1.5).unwrap();
            if round >= 4 {
                let mask = (0..w * h).map(|_| rng.next_u32() % 23 == 0).collect();
                map = map.with_nodata(mask).unwrap();
            }
            let t = LakeTree::new(&map);
            let f = map.data();
            for (i, &z) in f.iter().enumerate() {
                let expected = t.basin(i).and_then(|pit| {
                    let mut n = Some(pit);
                    while let Some(m) = n {
                        if z < t.end_level(m) {
                            break;
                        }
                        n = t.parent(m);
                    }
                    n
                });
                assert_eq!(t.owner(i), expected, "round {round}, cell {i}");
            }
            let mut owned = 0;
            for n in 0..t.len() {
                let (cells, hs) = (t.own_cells(n), t.own_heights(n));
                owned += cells.len();
                assert!(cells.iter().all(|&c| t.owner(c as usize) == Some(n)));
                assert!(cells.windows(2).all(|p| (f[p[0] as usize], p[0]) < (f[p[1] as usize], p[1])));
                assert!(cells.iter().zip(hs).all(|(&c, &z)| f[c as usize].to_bits() == z.to_bits()));
                let sum: f64 = hs.iter().map(|&z| z as f64).sum();
                assert_eq!(t.own_sum_to(n, hs.len()), sum);
            }
            assert_eq!(owned, (0..w * h).filter(|&i| t.owner(i).is_some()).count());
            let depth = |mut n: usize| {
                let mut d = 0;
                while let Some(p) = t.parent(n) {
                    (n, d) = (p, d + 1);
                }
                d
            };
            if round == 0 {
                assert!((0..t.pits()).map(depth).max().unwrap() >= 8, "a deep enough tree");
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
