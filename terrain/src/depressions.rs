//! Depressions, for the lakes the water module fills: depression filling (equal to a priority flood, Barnes, Lehman,
//! Mulla 2014, and to `richdem.FillDepressions`), every depression's level, spill point, area and volume, the merge
//! tree of depressions, and D8 flow directions and accumulation.

use std::collections::VecDeque;

use rayon::prelude::*;

use crate::heightmap::HeightMap;
use crate::watershed::{Connectivity, Drain, drainage_to, from_order_key, neighbours, order_key};

/// Fills every depression to its spill level (8-connected, no epsilon gradient): the lowest surface above the map
/// that drains every cell to the border, equal to a priority flood from the border (Barnes, Lehman, Mulla 2014;
/// `richdem.FillDepressions(epsilon=False)`). Nodata cells are left as they are and count as border.
///
/// The filled surface is unique, so it is computed on the basins rather than cell by cell: a cell's filled height
/// is the larger of its own and the level at which its basin's lake leaves the map, read off [`merge_tree`] (a cell
/// reaches its pit downhill, so any way out from it costs at least its pit's).
///
/// ```
/// use terrain::{HeightMap, depressions::fill_depressions};
///
/// let m = HeightMap::new(3, 3, vec![5.0, 5.0, 5.0, 5.0, 1.0, 4.0, 5.0, 5.0, 5.0], 1.0).unwrap();
/// assert_eq!(fill_depressions(&m).at(1, 1), 4.0, "the pit fills to its spill point");
/// ```
pub fn fill_depressions(map: &HeightMap) -> HeightMap {
    let tree = merge_tree(map);
    let levels = tree.drain_levels();
    let z: Vec<f32> = map
        .data()
        .par_iter()
        .zip(&tree.labels)
        .map(|(z, l)| match l.checked_sub(1) {
            Some(pit) => z.max(levels[pit as usize]),
            None => *z,
        })
        .collect();
    // Filling only raises cells to heights the map already has: finite, the same size.
    map.with_finite_data(z)
}

/// One depression: a connected (8-neighbour) region that filling raises, with its lake.
#[derive(Clone, Debug, PartialEq)]
pub struct Depression {
    /// The water level when full (the spill elevation).
    pub level: f32,
    /// The lowest original height inside.
    pub bottom: f32,
    /// The cells, (column, row), raster order.
    pub cells: Vec<(usize, usize)>,
    /// The cell next to the lake, at the spill level, over which it overflows (first in raster order).
    pub spill_point: (usize, usize),
    /// Area in squared map units.
    pub area: f64,
    /// Volume of water when full, in cubic map units.
    pub volume: f64,
}

/// Every depression of the map (as [`fill_depressions`] finds them), in raster order of their first cell.
pub fn depressions(map: &HeightMap) -> Vec<Depression> {
    let filled = fill_depressions(map);
    depressions_in(map, &filled).expect("the filled map has the map's size")
}

/// The depressions of `map` given its [`fill_depressions`] result (so a caller that needs both fills once); a
/// `filled` map of another size is refused.
pub fn depressions_in(map: &HeightMap, filled: &HeightMap) -> crate::Result<Vec<Depression>> {
    if (filled.width(), filled.height()) != (map.width(), map.height()) {
        return Err(crate::TerrainError::SizeMismatch {
            len: filled.data().len(),
            width: map.width(),
            height: map.height(),
        });
    }
    let (w, h) = (map.width(), map.height());
    let (f, z) = (map.data(), filled.data());
    // Nodata cells are outside the map: in no depression, and never a spill point (whatever height they hold).
    let nodata = map.nodata();
    let missing = |i: usize| nodata.is_some_and(|m| m[i]);
    let cell_area = (map.cell_size() as f64).powi(2);
    let mut seen = vec![false; w * h];
    let mut out = Vec::new();
    for start in 0..w * h {
        if seen[start] || z[start] <= f[start] || missing(start) {
            continue;
        }
        let level = z[start];
        let mut cells = vec![start];
        let mut queue = VecDeque::from([start]);
        seen[start] = true;
        while let Some(i) = queue.pop_front() {
            for j in neighbours(w, h, i, Connectivity::Eight) {
                if !seen[j] && !missing(j) && z[j] > f[j] && z[j] == level {
                    seen[j] = true;
                    cells.push(j);
                    queue.push_back(j);
                }
            }
        }
        cells.sort_unstable();
        let spill = cells
            .iter()
            .flat_map(|&i| neighbours(w, h, i, Connectivity::Eight))
            // A lake cell is below the level, so a neighbour at the level is outside the lake.
            .filter(|&j| !missing(j) && f[j] == level)
            .min()
            .unwrap_or(cells[0]);
        let volume: f64 = cells.iter().map(|&i| (z[i] - f[i]) as f64).sum::<f64>() * cell_area;
        let bottom = cells.iter().map(|&i| f[i]).fold(f32::INFINITY, f32::min);
        out.push(Depression {
            level,
            bottom,
            spill_point: (spill % w, spill / w),
            area: cells.len() as f64 * cell_area,
            volume,
            cells: cells.iter().map(|&i| (i % w, i / w)).collect(),
        });
    }
    Ok(out)
}

/// D8 flow directions of a map (run it on a filled map so every cell reaches the border): for each cell the index it
/// drains to (steepest drop per distance; flats drain towards their lower border or the map's border by distance),
/// itself where water leaves the map or stops.
///
/// Nodata cells are outside the map (richdem's and pyflwdir's convention): a nodata cell has no direction and points
/// to itself; flow never enters a nodata cell; a data cell with a nodata neighbour and no lower data neighbour drains
/// off the map, as a border cell does (the outlets [`fill_depressions`] fills towards).
pub fn d8_directions(map: &HeightMap) -> Vec<usize> {
    drainage_to(map, Drain::Steepest, true).into_iter().map(|j| j as usize).collect()
}

/// Flow accumulation over D8 directions: how many data cells (itself included) drain through each cell; 0 at nodata
/// cells. On a filled map the accumulations of the outlets (cells that point to themselves) add up to the number
/// of data cells.
pub fn flow_accumulation(map: &HeightMap) -> Vec<u32> {
    accumulate(&d8_directions(map), map.nodata()).expect("D8 directions of the map point into it")
}

/// Flow accumulation over any directions `to` (each cell's downstream cell, itself for an outlet or pit), for
/// instance D8 grids from another tool: how many data cells drain through each cell, itself included, 0 at the
/// `nodata` cells (which must not be downstream of a data cell). Cells on a cycle are not counted downstream of it.
/// A direction outside the grid, a mask of another length, or a data cell draining into nodata is refused.
pub fn accumulate(to: &[usize], nodata: Option<&[bool]>) -> crate::Result<Vec<u32>> {
    let n = to.len();
    let bad = |reason: String| Err(crate::TerrainError::InvalidParameter { name: "directions", reason });
    if let Some(m) = nodata
        && m.len() != n
    {
        return bad(format!("a mask of {} cells for {n} directions", m.len()));
    }
    let missing = |i: usize| nodata.is_some_and(|m| m[i]);
    let mut indegree = vec![0u32; n];
    for (i, &t) in to.iter().enumerate() {
        if t >= n {
            return bad(format!("cell {i} drains to {t}, outside the {n} cells"));
        }
        if t != i {
            if missing(t) && !missing(i) {
                return bad(format!("data cell {i} drains into nodata cell {t}"));
            }
            indegree[t] += 1;
        }
    }
    let mut acc: Vec<u32> = (0..n).map(|i| u32::from(!missing(i))).collect();
    let mut queue: VecDeque<usize> = (0..n).filter(|&i| indegree[i] == 0).collect();
    while let Some(i) = queue.pop_front() {
        let t = to[i];
        if t != i {
            acc[t] += acc[i];
            indegree[t] -= 1;
            if indegree[t] == 0 {
                queue.push_back(t);
            }
        }
    }
    Ok(acc)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The crossings as first written: every crossing as a tuple, all sorted at once by (pair, height, cells).
    fn lowest_crossings_reference(map: &HeightMap, labels: &[u32], ocean: usize) -> Vec<Edge> {
        let (w, h, f) = (map.width(), map.height(), map.data());
        let missing = |i: usize| map.nodata().is_some_and(|m| m[i]);
        let mut all: Vec<Edge> = Vec::new();
        let mut note = |a: usize, b: usize, s: f32, ca: usize, cb: usize| {
            all.push(if a < b { ((a, b), (s, ca, cb)) } else { ((b, a), (s, cb, ca)) });
        };
        for i in (0..w * h).filter(|&i| !missing(i)) {
            let (x, y) = (i % w, i / w);
            let a = labels[i] as usize - 1;
            if x == 0 || y == 0 || x == w - 1 || y == h - 1 {
                note(a, ocean, f[i], i, usize::MAX);
            }
            for j in neighbours(w, h, i, Connectivity::Eight) {
                if missing(j) {
                    note(a, ocean, f[i], i, usize::MAX);
                } else if labels[j] as usize - 1 != a && j > i {
                    note(a, labels[j] as usize - 1, f[i].max(f[j]), i, j);
                }
            }
        }
        all.sort_by(|x, y| x.0.cmp(&y.0).then(x.1.0.total_cmp(&y.1.0)).then((x.1.1, x.1.2).cmp(&(y.1.1, y.1.2))));
        all.dedup_by_key(|c| c.0);
        all.sort_by(|x, y| x.1.0.total_cmp(&y.1.0).then(x.0.cmp(&y.0)));
        all
    }

    #[test]
    fn packed_crossings_are_the_plain_sorts_lowest() {
        // Flats (3 levels), distinct heights and negative ones, with and without nodata, across several bands of
        // rows (the bands keep their own lowest first).
        let mut s = 7u64;
        let mut rnd = move || {
            s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            s >> 33
        };
        for &(w, h) in &[(1, 1), (1, 40), (3, 2), (37, 70), (80, 65)] {
            for levels in [3u64, 1000] {
                let data: Vec<f32> = (0..w * h).map(|_| (rnd() % levels) as f32 - 1.5).collect();
                let nodata: Vec<bool> = (0..w * h).map(|_| rnd() % 9 == 0).collect();
                let plain = HeightMap::new(w, h, data, 1.0).unwrap();
                let holed = plain.clone().with_nodata(nodata).ok();
                for map in std::iter::once(plain).chain(holed) {
                    let (mut labels, minima) = crate::watershed::rain_watershed(&map, Drain::Lowest);
                    for (l, m) in labels.iter_mut().zip(map.nodata().unwrap_or(&[])) {
                        if *m {
                            *l = 0;
                        }
                    }
                    let want = lowest_crossings_reference(&map, &labels, minima.len());
                    let got = lowest_crossings(&map, &labels, minima.len());
                    assert_eq!(got.len(), want.len(), "{w}×{h}");
                    for (g, e) in got.iter().zip(&want) {
                        assert_eq!((g.0, g.1.0.to_bits(), g.1.1, g.1.2), (e.0, e.1.0.to_bits(), e.1.1, e.1.2));
                    }
                }
            }
        }
    }

    #[test]
    fn depressions_of_a_given_fill_equal_a_fresh_one_and_sizes_must_match() {
        let m = crate::generate(&crate::FractalParams { amplitude: 20.0, ..crate::FractalParams::new(5, 9) }).unwrap();
        let filled = fill_depressions(&m);
        let given = depressions_in(&m, &filled).unwrap();
        let fresh = depressions(&m);
        assert!(!fresh.is_empty());
        assert_eq!(given.len(), fresh.len());
        assert!(
            given.iter().zip(&fresh).all(|(a, b)| a.cells == b.cells && a.level == b.level && a.volume == b.volume)
        );
        let other = HeightMap::flat(5, 5, 0.0).unwrap();
        assert!(depressions_in(&m, &other).is_err());
    }

    /// The priority flood `fill_depressions` replaced (Barnes, Lehman, Mulla 2014), kept as its reference.
    fn priority_flood(map: &HeightMap) -> Vec<f32> {
        use std::cmp::Reverse;
        use std::collections::{BinaryHeap, VecDeque};
        let (w, h) = (map.width(), map.height());
        let nodata = map.nodata();
        let missing = |i: usize| nodata.is_some_and(|m| m[i]);
        let mut z = map.data().to_vec();
        let mut done = vec![false; w * h];
        let mut open: BinaryHeap<Reverse<(u32, usize)>> = BinaryHeap::new();
        let mut pit: VecDeque<usize> = VecDeque::new();
        for i in 0..w * h {
            let (x, y) = (i % w, i / w);
            let edge = x == 0 || y == 0 || x == w - 1 || y == h - 1;
            if missing(i) {
                done[i] = true;
            } else if edge || neighbours(w, h, i, Connectivity::Eight).any(missing) {
                done[i] = true;
                open.push(Reverse((order_key(z[i]), i)));
            }
        }
        while let Some(i) = pit.pop_front().or_else(|| open.pop().map(|Reverse((_, i))| i)) {
            let zi = z[i];
            for j in neighbours(w, h, i, Connectivity::Eight) {
                if !done[j] {
                    done[j] = true;
                    if z[j] <= zi {
                        z[j] = zi;
                        pit.push_back(j);
                    } else {
                        open.push(Reverse((order_key(z[j]), j)));
                    }
                }
            }
        }
        z
    }

    #[test]
    fn filling_by_basins_equals_the_priority_flood() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut compared = 0;
        for (w, h) in [(1, 1), (1, 7), (7, 1), (2, 2), (5, 4), (17, 13), (40, 33), (64, 64)] {
            for levels in [3u64, 20, 1 << 20] {
                for holes in [false, true] {
                    let data: Vec<f32> = (0..w * h).map(|_| (next() % levels) as f32 * 0.5 - 3.0).collect();
                    let mut m = HeightMap::new(w, h, data, 1.0).unwrap();
                    if holes {
                        let mask: Vec<bool> = (0..w * h).map(|_| next() % 7 == 0).collect();
                        if mask.iter().all(|m| *m) {
                            continue;
                        }
                        m = m.with_nodata(mask).unwrap();
                    }
                    let got = fill_depressions(&m);
                    assert_eq!(got.data(), &priority_flood(&m)[..], "{w}×{h}, {levels} levels, holes {holes}");
                    compared += 1;
                }
            }
        }
        assert!(compared > 40, "{compared}");
    }

    #[test]
    fn a_pit_and_its_lake() {
        #[rustfmt::skip]
        let m = HeightMap::new(5, 4, vec![
            9.0, 9.0, 9.0, 9.0, 9.0,
            9.0, 2.0, 3.0, 6.0, 9.0,
            9.0, 4.0, 5.0, 9.0, 9.0,
            9.0, 9.0, 9.0, 9.0, 9.0,
        ], 2.0).unwrap();
        let mut m = m;
        m.set(3, 0, 6.0).unwrap(); // the outlet at the border
        let d = depressions(&m);
        assert_eq!(d.len(), 1);
        let lake = &d[0];
        assert_eq!(lake.level, 6.0);
        assert_eq!(lake.bottom, 2.0);
        assert_eq!(lake.cells, vec![(1, 1), (2, 1), (1, 2), (2, 2)]);
        assert_eq!(lake.area, 16.0);
        assert_eq!(lake.volume, ((6.0 - 2.0) + (6.0 - 3.0) + (6.0 - 4.0) + (6.0 - 5.0)) * 4.0);
        assert_eq!(lake.spill_point, (3, 0));
        let filled = fill_depressions(&m);
        let acc = flow_accumulation(&filled);
        assert_eq!(acc.iter().copied().max(), Some(acc[3]), "everything inside leaves through the outlet");
    }
}

/// A node of the depression merge tree.
#[derive(Clone, Debug, PartialEq)]
pub enum MergeNode {
    /// A pit: the basin of regional minimum `minimum` (index into the minima of [`merge_tree`]).
    Pit {
        /// The minimum's index.
        minimum: usize,
    },
    /// Two depressions that fill up to `level` and join into one lake.
    Merge {
        /// The node indices joined.
        children: [usize; 2],
        /// The saddle height where their waters meet.
        level: f32,
    },
}

/// Where a node's overflow leaves it: the pair of 8-neighbour cells of its lowest saddle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Outlet {
    /// The cell on the node's side (raster index).
    pub inside: usize,
    /// The cell across the saddle (raster index): in the sibling's basins for a merged child, in the basin the
    /// root spills into, or `None` where the water leaves the map (the border or a nodata cell).
    pub outside: Option<usize>,
}

/// The merge tree of depressions: which lake overflows into which, at which level. Leaves are the pits (one per
/// regional minimum); a `Merge` joins two lakes when the water reaches the saddle between them; a tree's root spills
/// off the map at `spill_level` (the level its water escapes at, over the border or into nodata).
///
/// Nodata cells are outside the map: they belong to no basin, and a basin next to one spills there as over the
/// border.
#[derive(Clone, Debug, PartialEq)]
pub struct MergeTree {
    /// The regional minima (8-connected), the pits' order.
    pub minima: Vec<crate::watershed::Minimum>,
    /// Nodes: the pits first (node `k` is minimum `k`), then merges in rising level.
    pub nodes: Vec<MergeNode>,
    /// Each node's parent (`None` for a root).
    pub parent: Vec<Option<usize>>,
    /// For each root, the level at which it spills out of its lake: over the border, or into a neighbouring lake
    /// that already drains off the map. `None` for a pit with no cell of data.
    pub spill_level: Vec<Option<f32>>,
    /// For each root, the pit (minimum index) whose basin its water overflows into; `None` when it leaves the map
    /// directly.
    pub spills_into: Vec<Option<usize>>,
    /// For each node, the saddle its overflow crosses (into its sibling, or for a root where it spills).
    pub outlets: Vec<Option<Outlet>>,
    /// Per cell, its basin: the pit (minimum index) + 1, or 0 for a nodata cell.
    pub labels: Vec<u32>,
}

impl MergeTree {
    /// The level at which pit `minimum`'s water leaves the map (its filled height), or `None` for an index that is
    /// not a pit or a pit with no cell of data.
    pub fn drain_level(&self, minimum: usize) -> Option<f32> {
        if minimum >= self.minima.len() {
            return None;
        }
        self.spill_level[self.root(minimum)]
    }

    /// Every pit's [`drain_level`](Self::drain_level) at once, by pit (minimum index): one pass down the trees
    /// (a parent comes after its children). A pit with no cell of data gets −∞.
    pub fn drain_levels(&self) -> Vec<f32> {
        let mut level = vec![f32::NEG_INFINITY; self.nodes.len()];
        for n in (0..self.nodes.len()).rev() {
            level[n] = match self.parent[n] {
                Some(p) => level[p],
                None => self.spill_level[n].unwrap_or(f32::NEG_INFINITY),
            };
        }
        level.truncate(self.minima.len());
        level
    }

    /// The root of node `n`'s tree.
    pub fn root(&self, mut n: usize) -> usize {
        while let Some(p) = self.parent.get(n).copied().flatten() {
            n = p;
        }
        n
    }

    /// The other child of node `n`'s parent.
    pub fn sibling(&self, n: usize) -> Option<usize> {
        let p = self.parent.get(n).copied().flatten()?;
        match self.nodes[p] {
            MergeNode::Merge { children: [a, b], .. } => Some(if a == n { b } else { a }),
            MergeNode::Pit { .. } => None,
        }
    }
}

/// The lowest crossing of a pair of basins.
type Edge = ((usize, usize), (f32, usize, usize));

/// A crossing between basins `a < b` packed into one integer whose order is (a, b, pass height, the cell on `a`'s
/// side, the cell on `b`'s side): `a` and `b` in 31 bits each (the ocean, one past the last pit, included), the
/// height's order key in 32, `a`'s cell in 30 (a map has at most 2³⁰ cells) and the direction to `b`'s cell in 4,
/// ranked by that cell's raster index (the ocean's `usize::MAX` last).
mod crossing {
    /// (dx, dy) from the first cell to the second, in the order of the second cell's raster index.
    const DIRS: [(isize, isize); 8] = [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)];
    /// The direction code of a crossing into the ocean.
    const OCEAN: u128 = 8;

    pub(super) fn pack(a: usize, b: usize, pass: u32, first: usize, dir: u128) -> u128 {
        ((a as u128) << 97) | ((b as u128) << 66) | ((pass as u128) << 34) | ((first as u128) << 4) | dir
    }

    /// The code of the step `(dx, dy)` to an 8-neighbour (its rank in [`DIRS`]), or the ocean's for `None`.
    pub(super) fn dir(step: Option<(isize, isize)>) -> u128 {
        match step {
            None => OCEAN,
            Some((dx, dy)) => {
                let t = ((dy + 1) * 3 + dx + 1) as u128;
                t - (t > 4) as u128
            }
        }
    }

    /// The key reordered to (pass height, a, b, cells): the pass's 32 bits moved above the pair's 62.
    pub(super) fn pass_first(k: u128) -> u128 {
        let low = k & ((1u128 << 34) - 1);
        let pass = (k >> 34) & 0xffff_ffff;
        (pass << 96) | ((k >> 66) << 34) | low
    }

    /// The inverse of [`pass_first`].
    pub(super) fn pair_first(k: u128) -> u128 {
        let low = k & ((1u128 << 34) - 1);
        let pair = (k >> 34) & ((1u128 << 62) - 1);
        (pair << 66) | ((k >> 96) << 34) | low
    }

    /// The basin pair, for grouping.
    pub(super) fn pair(k: u128) -> u64 {
        (k >> 66) as u64
    }

    /// (a, b, pass key, a's cell, b's cell or `usize::MAX`).
    pub(super) fn unpack(k: u128, w: usize) -> (usize, usize, u32, usize, usize) {
        let mask = |bits: u32| (1u128 << bits) - 1;
        let (a, b) = ((k >> 97) as usize, ((k >> 66) & mask(31)) as usize);
        let pass = ((k >> 34) & mask(32)) as u32;
        let first = ((k >> 4) & mask(30)) as usize;
        let dir = (k & mask(4)) as usize;
        let second = if dir as u128 == OCEAN {
            usize::MAX
        } else {
            let (dx, dy) = DIRS[dir];
            ((first / w) as isize + dy) as usize * w + ((first % w) as isize + dx) as usize
        };
        (a, b, pass, first, second)
    }

    /// The lowest crossing seen of each pair, through a direct-mapped table (a boundary between two basins gives
    /// the same pair over and over): what a slot's new pair evicts goes to a list, which keeps the lowest of every
    /// pair among its entries and the table's.
    pub(super) struct Lowest {
        /// The last pair noted, before the table (a cell's crossings and the next cell's often share a pair).
        last: u128,
        slots: Vec<u128>,
        spilled: Vec<u128>,
    }

    impl Lowest {
        const EMPTY: u128 = u128::MAX;
        const BITS: u32 = 12;

        pub(super) fn new() -> Self {
            Lowest { last: Self::EMPTY, slots: vec![Self::EMPTY; 1 << Self::BITS], spilled: Vec::new() }
        }

        #[inline]
        pub(super) fn note(&mut self, k: u128) {
            if pair(k) == pair(self.last) {
                self.last = self.last.min(k);
            } else {
                let last = std::mem::replace(&mut self.last, k);
                if last != Self::EMPTY {
                    self.keep(last);
                }
            }
        }

        fn keep(&mut self, k: u128) {
            let p = pair(k);
            let slot = &mut self.slots[(p.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> (64 - Self::BITS)) as usize];
            if *slot == Self::EMPTY || pair(*slot) == p {
                *slot = (*slot).min(k);
            } else {
                self.spilled.push(std::mem::replace(slot, k));
            }
        }

        /// Every crossing kept, unsorted.
        pub(super) fn finish(mut self) -> Vec<u128> {
            if self.last != Self::EMPTY {
                self.keep(self.last);
            }
            self.spilled.extend(self.slots.into_iter().filter(|k| *k != Self::EMPTY));
            self.spilled
        }
    }

    /// Keeps the first (lowest) crossing of each basin pair of a sorted run.
    pub(super) fn lowest_per_pair(v: &mut Vec<u128>) {
        v.dedup_by_key(|k| pair(*k));
    }
}

/// The lowest crossing of every pair of neighbouring basins (`labels`: basin + 1 a data cell, 0 for nodata) and of
/// every basin with the `ocean` (border cells, cells beside nodata), in the order Kruskal's pass takes them: by
/// pass height, then basin pair.
fn lowest_crossings(map: &HeightMap, labels: &[u32], ocean: usize) -> Vec<Edge> {
    let (w, h) = (map.width(), map.height());
    let nodata = map.nodata();
    // Every crossing between two basins (or a basin and the ocean), in bands of rows in parallel; each band keeps
    // the lowest crossing of each pair it saw (a sort of its packed keys), then the bands' survivors are sorted
    // together and the lowest of each pair kept: the same crossings as sorting them all at once.
    let band = 32usize;
    let bands: Vec<Vec<u128>> = (0..h.div_ceil(band))
        .into_par_iter()
        .map(|band_index| {
            let mut out = crossing::Lowest::new();
            let rows = band_index * band..((band_index + 1) * band).min(h);
            match nodata {
                None => band_crossings::<false>(map, &[], labels, ocean, rows, &mut out),
                Some(mask) => band_crossings::<true>(map, mask, labels, ocean, rows, &mut out),
            }
            let mut out = out.finish();
            out.sort_unstable();
            crossing::lowest_per_pair(&mut out);
            out
        })
        .collect();
    let mut crossings: Vec<u128> = bands.into_iter().flatten().collect();
    crossings.par_sort_unstable();
    crossing::lowest_per_pair(&mut crossings);
    // Kruskal's order, (pass height, pair), is the same keys with the height moved first.
    crossings.par_iter_mut().for_each(|k| *k = crossing::pass_first(*k));
    crossings.par_sort_unstable();
    crossings
        .into_par_iter()
        .map(|k| {
            let (a, b, pass, ca, cb) = crossing::unpack(crossing::pair_first(k), w);
            ((a, b), (from_order_key(pass), ca, cb))
        })
        .collect()
}

/// Notes in `out` every crossing from the cells of `rows`: into the ocean at border cells and cells beside nodata
/// (`mask`, read only when `HOLES`), and to each later 8-neighbour (right, and the row below) of another basin.
/// Inner cells take fixed offsets, without bounds tests.
fn band_crossings<const HOLES: bool>(
    map: &HeightMap,
    mask: &[bool],
    labels: &[u32],
    ocean: usize,
    rows: std::ops::Range<usize>,
    out: &mut crossing::Lowest,
) {
    let (w, h, f) = (map.width(), map.height(), map.data());
    let missing = |i: usize| HOLES && mask[i];
    let mut note = |a: usize, b: usize, s: f32, ca: usize, step: Option<(isize, isize)>| {
        out.note(if a < b {
            crossing::pack(a, b, order_key(s), ca, crossing::dir(step))
        } else {
            // Seen from the other side: the neighbour's cell first, the step reversed.
            let (dx, dy) = step.expect("the ocean is the last basin");
            let cb = (ca as isize + dy * w as isize + dx) as usize;
            crossing::pack(b, a, order_key(s), cb, crossing::dir(Some((-dx, -dy))))
        });
    };
    // Each unordered pair of cells once, from its first cell in raster order.
    const LATER: [(isize, isize); 4] = [(1, 0), (-1, 1), (0, 1), (1, 1)];
    for y in rows {
        for x in 0..w {
            let i = y * w + x;
            if missing(i) {
                continue;
            }
            let la = labels[i];
            let border = x == 0 || y == 0 || x == w - 1 || y == h - 1;
            // Off the map: over the border, or into a nodata neighbour (one crossing either way).
            if border || HOLES && neighbours(w, h, i, Connectivity::Eight).any(missing) {
                note(la as usize - 1, ocean, f[i], i, None);
            }
            if x > 0 && x + 1 < w && y + 1 < h {
                for (dx, dy) in LATER {
                    let j = (i as isize + dy * w as isize + dx) as usize;
                    let lb = labels[j];
                    if lb != la && !missing(j) {
                        note(la as usize - 1, lb as usize - 1, f[i].max(f[j]), i, Some((dx, dy)));
                    }
                }
                continue;
            }
            for (dx, dy) in LATER {
                let (xx, yy) = (x as isize + dx, y as isize + dy);
                if xx < 0 || xx >= w as isize || yy >= h as isize {
                    continue;
                }
                let j = yy as usize * w + xx as usize;
                let lb = labels[j];
                if lb != la && !missing(j) {
                    note(la as usize - 1, lb as usize - 1, f[i].max(f[j]), i, Some((dx, dy)));
                }
            }
        }
    }
}

/// Builds the merge tree: basins by rain (lowest neighbour), saddles between neighbouring basins (the lowest pass
/// `max(a, b)` over adjacent cells of two basins) and off the map at border cells and cells next to nodata, then
/// Kruskal's order of saddles (ties broken by basin and cell indices, so the tree is deterministic).
pub fn merge_tree(map: &HeightMap) -> MergeTree {
    use crate::watershed::rain_watershed;
    let nodata = map.nodata();
    let missing = |i: usize| nodata.is_some_and(|m| m[i]);
    let (mut labels, minima) = rain_watershed(map, Drain::Lowest);
    for (i, l) in labels.iter_mut().enumerate() {
        if missing(i) {
            *l = 0;
        }
    }
    let pits = minima.len();
    let ocean = pits; // a virtual basin outside the map
    let edges = lowest_crossings(map, &labels, ocean);
    // Union-find over basins; each set remembers its tree node and whether it reaches the ocean.
    let mut uf: Vec<usize> = (0..=pits).collect();
    fn find(uf: &mut [usize], mut i: usize) -> usize {
        while uf[i] != i {
            uf[i] = uf[uf[i]];
            i = uf[i];
        }
        i
    }
    let cell = |c: usize| (c != usize::MAX).then_some(c);
    let mut node_of: Vec<usize> = (0..=pits).collect();
    let mut nodes: Vec<MergeNode> = (0..pits).map(|m| MergeNode::Pit { minimum: m }).collect();
    let mut parent: Vec<Option<usize>> = vec![None; pits];
    let mut spill: Vec<Option<f32>> = vec![None; pits];
    let mut into: Vec<Option<usize>> = vec![None; pits];
    let mut outlets: Vec<Option<Outlet>> = vec![None; pits];
    for ((a, b), (s, ca, cb)) in edges {
        let (ra, rb) = (find(&mut uf, a), find(&mut uf, b));
        if ra == rb {
            continue;
        }
        let ro = find(&mut uf, ocean);
        if ro == ra || ro == rb {
            // A lake reaches the ocean: it spills off the map at this level.
            let (other, inside, outside, far) = if ro == ra { (rb, cb, ca, a) } else { (ra, ca, cb, b) };
            let n = node_of[other];
            spill[n] = Some(s);
            into[n] = (far != ocean).then_some(far);
            outlets[n] = Some(Outlet { inside, outside: cell(outside) });
            uf[other] = ro;
            continue;
        }
        let m = nodes.len();
        let (na, nb) = (node_of[ra], node_of[rb]);
        nodes.push(MergeNode::Merge { children: [na, nb], level: s });
        parent.push(None);
        spill.push(None);
        into.push(None);
        outlets.push(None);
        parent[na] = Some(m);
        parent[nb] = Some(m);
        outlets[na] = Some(Outlet { inside: ca, outside: Some(cb) });
        outlets[nb] = Some(Outlet { inside: cb, outside: Some(ca) });
        uf[rb] = ra;
        node_of[ra] = m;
    }
    MergeTree { minima, nodes, parent, spill_level: spill, spills_into: into, outlets, labels }
}
