//! A uniform neighbour grid over drop positions: cells of one size numbered linearly over the drops' bounding box
//! (x fastest, then z, then y) and folded into a power-of-two table, filled by a counting sort of the cells' keys
//! (count, prefix sum, scatter in index order), so a build allocates nothing once warmed up and the order in which
//! neighbours are visited is fixed (bucket, then drop index) — the same on every run and thread count.
//!
//! The linear numbering makes the cells of a row consecutive buckets (one range to read), and puts a
//! cell's neighbour rows at fixed bucket offsets: queries made in bucket order ([`NeighbourGrid::order`]) read nine
//! sliding windows of the table rather than 27 random places.
//!
//! (Neighbour search crates here do not fit: salva's `HGrid` is a `HashMap` of `Vec`s, splashsurf_lib returns
//! `Vec<Vec<usize>>`, kd-trees and R-trees are rebuilt every step.)
//!
//! ```
//! use water::grid_hash::NeighbourGrid;
//! let positions = [0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 3.0, 0.0, 0.0];
//! let mut grid = NeighbourGrid::default();
//! grid.build(&positions, 3, |_| true, 1.0);
//! let mut near = Vec::new();
//! grid.for_each_near(glam::Vec3::ZERO, 1.0, |j| near.push(j));
//! near.sort();
//! assert_eq!(near, vec![0, 1], "the drop at x = 3 is not within 1 m");
//! ```

use glam::Vec3;

pub(crate) mod runs;

/// The grid: `items[starts[b]..starts[b + 1]]` are the drops in bucket `b`, rising index.
#[derive(Clone, Debug, Default)]
pub struct NeighbourGrid {
    /// Cells along each axis per search radius, less one (0: cells of the radius, 27 around a point; 1: half the
    /// radius, 125 around a point, fewer candidates in a dense body).
    split: u8,
    inv_cell: f32,
    /// How many buckets; with `layers > 0` the buckets number the box's cells, x fastest, then z, then y modulo
    /// `layers` (the box's own layers when they fit: then one cell a bucket); with `layers == 0` (a box too
    /// large) the linear number wraps, masked to a power of two.
    table: u32,
    layers: u32,
    /// The cell numbered 0 (`reach` below the bounding box's corner), and the bucket strides of z and y.
    origin: [i32; 3],
    stride_z: u32,
    stride_y: u32,
    starts: Vec<u32>,
    items: Vec<u32>,
    /// (drop << 32 | bucket), sorted by bucket, and the radix sort's other buffer.
    keys: Vec<u64>,
    swap: Vec<u64>,
    /// Each selected drop's cell and position (one array a coordinate, for the distance tests' vector lanes), in
    /// bucket order with `items` (a bucket may hold several cells).
    cells: Vec<[i32; 3]>,
    xs: Vec<f32>,
    ys: Vec<f32>,
    zs: Vec<f32>,
    scratch: Vec<([i32; 3], bool)>,
    /// The bounding box's cells (the selected drops' lowest and highest cell).
    lo: [i32; 3],
    hi: [i32; 3],
}

/// The integer cell of a coordinate (saturating far outside; NaN gives 0). Truncation then a step down for
/// negative fractions: the same integer as `floor`, without the library call `floor` is on x86-64's baseline.
#[inline]
fn cell(v: f32, inv: f32) -> i32 {
    let t = v * inv;
    let i = t as i32;
    i.saturating_sub((t < i as f32) as i32)
}

/// Sentinel coordinates past the last drop: farther than any search radius from any finite point.
const FAR: f32 = 1e30;

/// How many sentinels: a read of eight lanes from the last drop's slot stays inside the arrays.
pub(crate) const PAD: usize = 8;

/// Drops a parallel task takes at least (fewer run on the calling thread).
const PAR_MIN: usize = 8192;

/// Bits of bucket per radix pass.
const RADIX_BITS: u32 = 11;

/// One stable counting-sort pass of `from` into `to` by bits `shift..shift + RADIX_BITS` of the low word.
fn radix_pass(from: &mut [u64], to: &mut Vec<u64>, shift: u32) {
    let digit = |k: u64| ((k as u32 >> shift) & ((1 << RADIX_BITS) - 1)) as usize;
    let mut count = [0u32; 1 << RADIX_BITS];
    for &k in from.iter() {
        count[digit(k)] += 1;
    }
    let mut sum = 0;
    for c in count.iter_mut() {
        let n = *c;
        *c = sum;
        sum += n;
    }
    to.clear();
    to.resize(from.len(), 0);
    for &k in from.iter() {
        let d = digit(k);
        to[count[d] as usize] = k;
        count[d] += 1;
    }
}

impl NeighbourGrid {
    /// A grid whose cells are half the search radius: a search reads 25 rows of five cells, about 0.58 of the
    /// volume of 27 cells of the radius, and skips rows farther than the radius (for dense bodies such as PBF's).
    pub fn with_half_cells() -> Self {
        NeighbourGrid { split: 1, ..Default::default() }
    }

    /// Whether the table numbers the box's cells without folding x and z, and folds y by at least a search's
    /// layers: then a query inside the box reads each row's buckets once, whole, and only cells `layers` apart
    /// share them (the distance test alone sorts those out).
    #[inline]
    fn exact(&self) -> bool {
        self.layers > 0
    }

    /// How many cells a search reaches on each side of its own.
    #[inline]
    fn reach(&self) -> i32 {
        self.split as i32 + 1
    }

    /// The bucket of cell `c`: its number over the bounding box (y modulo the table's layers), wrapping far
    /// outside it; consecutive cells along x have consecutive buckets, modulo the table.
    #[inline]
    fn bucket(&self, c: [i32; 3]) -> u32 {
        let [x, y, z] = [0, 1, 2].map(|k| c[k] as i64 - self.origin[k] as i64);
        if self.layers == 0 {
            let [x, y, z] = [x as u32, y as u32, z as u32];
            return x.wrapping_add(z.wrapping_mul(self.stride_z)).wrapping_add(y.wrapping_mul(self.stride_y))
                & (self.table - 1);
        }
        let layers = self.layers as i64;
        let y = if (0..layers).contains(&y) { y } else { y.rem_euclid(layers) };
        let linear = x + z * self.stride_z as i64 + y * self.stride_y as i64;
        let table = self.table as i64;
        (if (0..table).contains(&linear) { linear } else { linear.rem_euclid(table) }) as u32
    }

    /// Rebuilds the grid over the first `n` positions (3 floats each; at most those `positions` holds) for which
    /// `select(i)` holds, with cells of `cell_size` (at least the largest search radius, so a search visits the 27
    /// cells around a point; with [`NeighbourGrid::with_half_cells`], cells of half that, 125 around a point).
    pub fn build(&mut self, positions: &[f32], n: usize, select: impl Fn(usize) -> bool + Sync, cell_size: f32) {
        use rayon::prelude::*;
        let cell_size = if cell_size.is_finite() && cell_size > 0.0 { cell_size } else { 1.0 };
        let inv = self.reach() as f32 / cell_size;
        self.inv_cell = inv;
        // At most the drops the slice holds.
        let n = n.min(positions.len() / 3);
        let positions = &positions[..3 * n];
        // Cells and the bounding box (in parallel: each drop's cell is its own, and min and max are exact in any
        // order).
        self.scratch.resize(n, ([0; 3], false));
        let none = ([i32::MAX; 3], [i32::MIN; 3]);
        let join = |(mut lo, mut hi): ([i32; 3], [i32; 3]), (l, h): ([i32; 3], [i32; 3])| {
            for k in 0..3 {
                lo[k] = lo[k].min(l[k]);
                hi[k] = hi[k].max(h[k]);
            }
            (lo, hi)
        };
        let (mut lo, mut hi) = self
            .scratch
            .par_chunks_mut(PAR_MIN)
            .zip(positions.par_chunks(3 * PAR_MIN))
            .enumerate()
            .map(|(chunk, (out, at))| {
                let mut bounds = none;
                for (k, (out, p)) in out.iter_mut().zip(at.chunks_exact(3)).enumerate() {
                    let p = Vec3::from_slice(p);
                    let c = [cell(p.x, inv), cell(p.y, inv), cell(p.z, inv)];
                    let keep = select(chunk * PAR_MIN + k) && p.is_finite();
                    if keep {
                        bounds = join(bounds, (c, c));
                    }
                    *out = (c, keep);
                }
                bounds
            })
            .reduce(|| none, join);
        if lo[0] > hi[0] {
            (lo, hi) = ([0; 3], [0; 3]);
        }
        let reach = self.reach();
        self.origin = lo.map(|v| v.wrapping_sub(reach));
        (self.lo, self.hi) = (lo, hi);
        // The box's extent in cells, with a search's reach on each side.
        let extent = |k: usize| hi[k] as i64 - lo[k] as i64 + 2 * reach as i64 + 1;
        let (width, depth, height) = (extent(0), extent(2), extent(1));
        // As many buckets as the box has cells when that is at most sixteen a drop (so that a body spread over
        // its box keeps one cell a bucket), else the box's columns with its layers folded to what fits (at least
        // a search's); a box too wide for that wraps into two buckets a drop.
        let cap = (16 * n as i64).clamp(64, 1 << 24);
        let span = 2 * reach as i64 + 1;
        let columns = width.saturating_mul(depth);
        let (table, layers) = if columns.saturating_mul(height) <= cap {
            (columns * height, height)
        } else if columns.saturating_mul(span) <= cap {
            let layers = cap / columns;
            (columns * layers, layers)
        } else {
            ((2 * n).next_power_of_two().max(64) as i64, 0)
        };
        let table = table.max(1) as usize;
        self.table = table as u32;
        self.layers = layers as u32;
        // Strides of the folded numbering (only their low bits matter once wrapped).
        self.stride_z = width as u32;
        self.stride_y = (width as u32).wrapping_mul(depth as u32);
        // Sort (bucket, drop) by bucket: least-significant-digit radix passes of 11 bits, each a counting sort
        // that writes 2048 sequential streams (a single counting sort over the table would write at random).
        // Drops left out get the bucket past the last, so the sort puts them at the end, where they are cut off.
        let mut keys = std::mem::take(&mut self.keys);
        let grid = &*self;
        grid.scratch
            .par_iter()
            .with_min_len(PAR_MIN)
            .enumerate()
            .map(|(i, &(c, keep))| (i as u64) << 32 | if keep { grid.bucket(c) } else { table as u32 } as u64)
            .collect_into_vec(&mut keys);
        let m = self.scratch.iter().filter(|(_, keep)| *keep).count();
        let bits = if m < n { table + 1 } else { table }.next_power_of_two().trailing_zeros();
        let mut shift = 0;
        while shift < bits {
            radix_pass(&mut keys, &mut self.swap, shift);
            std::mem::swap(&mut keys, &mut self.swap);
            shift += RADIX_BITS;
        }
        keys.truncate(m);
        self.keys = keys;
        self.starts.clear();
        self.starts.resize(table + 1, 0);
        for &k in &self.keys {
            self.starts[k as u32 as usize + 1] += 1;
        }
        // The slots' drops, cells and coordinates, gathered in parallel.
        let (keys, scratch) = (&self.keys, &self.scratch);
        self.items.resize(m, 0);
        self.cells.resize(m, [0; 3]);
        for axis in [&mut self.xs, &mut self.ys, &mut self.zs] {
            axis.resize(m, 0.0);
        }
        keys.par_chunks(PAR_MIN)
            .zip(self.items.par_chunks_mut(PAR_MIN))
            .zip(self.cells.par_chunks_mut(PAR_MIN))
            .zip(
                self.xs
                    .par_chunks_mut(PAR_MIN)
                    .zip(self.ys.par_chunks_mut(PAR_MIN))
                    .zip(self.zs.par_chunks_mut(PAR_MIN)),
            )
            .for_each(|(((keys, items), cells), ((xs, ys), zs))| {
                for (k, &key) in keys.iter().enumerate() {
                    let i = (key >> 32) as usize;
                    items[k] = i as u32;
                    cells[k] = scratch[i].0;
                    (xs[k], ys[k], zs[k]) = (positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]);
                }
            });
        // Far sentinels past the end, so that eight lanes can be read from any drop's slot.
        for a in [&mut self.xs, &mut self.ys, &mut self.zs] {
            a.extend([FAR; PAD]);
        }
        for b in 0..table {
            self.starts[b + 1] += self.starts[b];
        }
        debug_assert_eq!(self.starts[table] as usize, m);
    }

    /// Calls `f` with every selected drop within `radius` of `p` (`radius` at most the cell size), in a fixed
    /// order; a drop at `p` itself is included.
    pub fn for_each_near(&self, p: Vec3, radius: f32, mut f: impl FnMut(usize)) {
        self.for_each_near_slot(p, radius, |k| f(self.items[k] as usize));
    }

    /// As [`NeighbourGrid::for_each_near`], with each drop's slot in bucket order (its index in
    /// [`NeighbourGrid::slots`]) rather than the drop.
    pub(crate) fn for_each_near_slot(&self, p: Vec3, radius: f32, mut f: impl FnMut(usize)) {
        if self.items.is_empty() || !p.is_finite() {
            return;
        }
        let inv = self.inv_cell;
        let (cx, cy, cz) = (cell(p.x, inv), cell(p.y, inv), cell(p.z, inv));
        let r2 = radius * radius;
        let reach = self.reach();
        let x0 = cx.wrapping_sub(reach);
        let table = self.table as usize;
        if let Some((rows, count)) = self.exact_rows([cx, cy, cz], p, r2) {
            for range in rows.into_iter().take(count) {
                for k in range {
                    if self.distance_squared(k, p) <= r2 {
                        f(k);
                    }
                }
            }
            return;
        }
        for dy in -reach..=reach {
            for dz in -reach..=reach {
                let (y, z) = (cy.wrapping_add(dy), cz.wrapping_add(dz));
                let b0 = self.bucket([x0, y, z]) as usize;
                // The row's buckets, one range unless it wraps around the table's end.
                let b1 = b0 + 2 * reach as usize + 1;
                let ranges = if b1 <= table {
                    [self.starts[b0] as usize..self.starts[b1] as usize, 0..0]
                } else {
                    [self.starts[b0] as usize..self.starts[table] as usize, 0..self.starts[b1 - table] as usize]
                };
                for range in ranges {
                    // Buckets may hold other rows' cells too: only this row's, so each drop is visited once.
                    for k in range {
                        let c = self.cells[k];
                        if c[1] == y
                            && c[2] == z
                            && (c[0].wrapping_sub(x0) as u32) <= 2 * reach as u32
                            && self.distance_squared(k, p) <= r2
                        {
                            f(k);
                        }
                    }
                }
            }
        }
    }

    /// The squared distance from the `k`-th drop in bucket order to `p`, summed as `Vec3::distance_squared` does.
    #[inline]
    fn distance_squared(&self, k: usize, p: Vec3) -> f32 {
        let (dx, dy, dz) = (self.xs[k] - p.x, self.ys[k] - p.y, self.zs[k] - p.z);
        dx * dx + dy * dy + dz * dz
    }

    /// Inside the box of an unfolded table a row's buckets hold exactly its cells: the rows around cell `c` (of
    /// point `p`) that may hold a point within `r2` (squared) of it, as ranges of bucket order, and how many; `None`
    /// where the cells must be tested.
    #[inline]
    fn exact_rows(&self, c: [i32; 3], p: Vec3, r2: f32) -> Option<([std::ops::Range<usize>; 25], usize)> {
        let mut rows: [std::ops::Range<usize>; 25] = std::array::from_fn(|_| 0..0);
        let mut count = 0;
        self.rows(c, p, r2, |a, b| {
            rows[count] = a..b;
            count += 1;
        })
        .then_some((rows, count))
    }

    /// How far `p` (in cell `c`) is from the rows of cells around it, along y and along z: entry `d` for the cells
    /// `d − reach` away (0 for its own; with a margin for rounding). A row farther than the radius holds no point
    /// within it.
    #[inline]
    fn row_gaps(&self, c: [i32; 3], p: Vec3) -> ([f32; 5], [f32; 5]) {
        let reach = self.reach();
        let size = 1.0 / self.inv_cell;
        let gap = |v: f32, cell: i32, d: i32| {
            let slack = 8.0 * f32::EPSILON * (v.abs() + size * (cell.unsigned_abs() as f32 + 3.0));
            // In i64: a saturated cell (a coordinate far outside i32's cells) must not overflow.
            let (cell, d) = (cell as i64, d as i64);
            let g = match d {
                0 => 0.0,
                d if d > 0 => (cell + d) as f32 * size - v,
                d => v - (cell + d + 1) as f32 * size,
            };
            (g - slack).max(0.0)
        };
        (
            std::array::from_fn(|k| gap(p.y, c[1], k as i32 - reach)),
            std::array::from_fn(|k| gap(p.z, c[2], k as i32 - reach)),
        )
    }

    /// Calls `f(start, end)` for each of [`NeighbourGrid::exact_rows`]'s ranges, in the same order; `false`
    /// (and no call) where the cells must be tested.
    #[inline]
    fn rows(&self, c: [i32; 3], p: Vec3, r2: f32, mut f: impl FnMut(usize, usize)) -> bool {
        let inside = (0..3).all(|k| c[k] >= self.lo[k] && c[k] <= self.hi[k]);
        if !(self.exact() && inside) {
            return false;
        }
        let span = 2 * self.reach() as usize + 1;
        let (gy, gz) = self.row_gaps(c, p);
        self.each_row(c, |dy, dz, b0| {
            if !(span > 3 && gy[dy] * gy[dy] + gz[dz] * gz[dz] > r2 * 1.0001) {
                f(self.starts[b0] as usize, self.starts[b0 + span] as usize);
            }
        });
        true
    }

    /// Inside the box of an unfolded table: calls `f(dy, dz, b0)` for the rows of cells around cell `c` (`dy`, `dz`
    /// from 0, a search's reach below `c`, to twice the reach), with each row's first bucket `b0`: the corner
    /// column's plus whole z strides, plus its layer (modulo the table's layers) in y strides.
    #[inline(always)]
    fn each_row(&self, c: [i32; 3], mut f: impl FnMut(usize, usize, usize)) {
        let reach = self.reach();
        let span = 2 * reach as usize + 1;
        // The cells from the row's first on, counted from the origin (`reach` below the box: no overflow even for
        // a saturated cell).
        let from = |a: usize| c[a].wrapping_sub(reach).wrapping_sub(self.origin[a]) as u32;
        let corner = from(0) as usize + from(2) as usize * self.stride_z as usize;
        let mut layer = from(1) % self.layers;
        for dy in 0..span {
            let row = corner + layer as usize * self.stride_y as usize;
            for dz in 0..span {
                f(dy, dz, row + dz * self.stride_z as usize);
            }
            layer += 1;
            if layer == self.layers {
                layer = 0;
            }
        }
    }

    /// With cells of the search radius ([`NeighbourGrid::default`]) inside an unfolded table: the nine rows of
    /// three cells along x around slot `k`'s cell, as runs of slots, which together hold every drop within the
    /// radius of any point in that cell (and, where y folds, drops of cells `layers` apart, farther than it). The
    /// same for every drop of the cell, so a caller finds them once for the cell's run of slots. `None` where the
    /// cells must be tested.
    #[inline]
    pub(crate) fn cell_runs(&self, k: usize) -> Option<[(u32, u32); 9]> {
        self.runs_of_cell(*self.cells.get(k)?)
    }

    /// [`NeighbourGrid::cell_runs`] of cell `c`.
    #[inline]
    fn runs_of_cell(&self, c: [i32; 3]) -> Option<[(u32, u32); 9]> {
        let inside = (0..3).all(|a| c[a] >= self.lo[a] && c[a] <= self.hi[a]);
        if self.split != 0 || !self.exact() || !inside {
            return None;
        }
        let mut runs = [(0, 0); 9];
        self.each_row(c, |dy, dz, b0| runs[3 * dy + dz] = (self.starts[b0], self.starts[b0 + 3]));
        Some(runs)
    }

    /// The cell of the drop in slot `k` (`None` past the last slot).
    #[inline]
    pub(crate) fn slot_cell(&self, k: usize) -> Option<[i32; 3]> {
        self.cells.get(k).copied()
    }

    /// Where the table wraps (a box too large, `layers == 0`): the rows around cell `c` as runs of their buckets,
    /// when no two rows share a bucket — then each drop is read once, and those of other cells that share the
    /// rows' buckets lie farther than the radius (the distance test sorts them out). `false` (and no call) when two
    /// rows' buckets meet: then the cells must be tested.
    fn hashed_rows(&self, c: [i32; 3], p: Vec3, r2: f32, mut f: impl FnMut(usize, usize)) -> bool {
        if self.layers != 0 {
            return false;
        }
        let reach = self.reach();
        let span = 2 * reach as usize + 1;
        let table = self.table as usize;
        let (gy, gz) = self.row_gaps(c, p);
        let mut first = [0usize; 25];
        let mut count = 0;
        for (dy, gy) in gy.iter().enumerate().take(span) {
            for (dz, gz) in gz.iter().enumerate().take(span) {
                if reach > 1 && gy * gy + gz * gz > r2 * 1.0001 {
                    continue;
                }
                let row = [
                    c[0].wrapping_sub(reach),
                    c[1].wrapping_add(dy as i32 - reach),
                    c[2].wrapping_add(dz as i32 - reach),
                ];
                first[count] = self.bucket(row) as usize;
                count += 1;
            }
        }
        // The rows' bucket ranges, in rising order, must not meet (nor across the table's end).
        let mut sorted = first;
        let sorted = &mut sorted[..count];
        sorted.sort_unstable();
        let apart = sorted.windows(2).all(|w| w[1] - w[0] >= span)
            && sorted.first().zip(sorted.last()).is_none_or(|(a, b)| count < 2 || a + table - b >= span);
        if !apart || span > table {
            return false;
        }
        for &b0 in &first[..count] {
            let b1 = b0 + span;
            if b1 <= table {
                f(self.starts[b0] as usize, self.starts[b1] as usize);
            } else {
                f(self.starts[b0] as usize, self.starts[table] as usize);
                f(0, self.starts[b1 - table] as usize);
            }
        }
        true
    }

    /// Calls `f(start, end)` for runs of consecutive slots (indices into [`NeighbourGrid::slots`]) that together
    /// hold every drop within `radius` of `p`, and others; where the table folds or `p` lies outside the drops'
    /// box, a run of one slot for each drop within `radius` (as [`NeighbourGrid::for_each_near`] finds them).
    #[inline]
    pub(crate) fn for_each_run(&self, p: Vec3, radius: f32, mut f: impl FnMut(usize, usize)) {
        if self.items.is_empty() || !p.is_finite() {
            return;
        }
        let inv = self.inv_cell;
        let c = [cell(p.x, inv), cell(p.y, inv), cell(p.z, inv)];
        let r2 = radius * radius;
        if !self.rows(c, p, r2, &mut f) && !self.hashed_rows(c, p, r2, &mut f) {
            self.for_each_near_slot(p, radius, |k| f(k, k + 1));
        }
    }

    /// Appends to `out` the drops within `r2` (squared) of `p`, as [`NeighbourGrid::for_each_near`] would: inside
    /// an unfolded table without a branch a candidate (each is written, and the length moves past it when near).
    fn push_near(&self, p: Vec3, radius: f32, out: &mut Vec<u32>) {
        if self.items.is_empty() || !p.is_finite() {
            return;
        }
        let inv = self.inv_cell;
        let r2 = radius * radius;
        let Some((rows, count)) = self.exact_rows([cell(p.x, inv), cell(p.y, inv), cell(p.z, inv)], p, r2) else {
            self.for_each_near(p, radius, |j| out.push(j as u32));
            return;
        };
        // Room for every candidate at once (each is written; the length moves past it when near), cut back after.
        let rows = &rows[..count];
        let len = out.len();
        out.resize(len + rows.iter().map(|r| r.len()).sum::<usize>(), 0);
        let dst = &mut out[len..];
        let near = |x: f32, y: f32, z: f32| {
            let (dx, dy, dz) = (x - p.x, y - p.y, z - p.z);
            dx * dx + dy * dy + dz * dz <= r2
        };
        // Eight candidates at a time, their tests in vector lanes: a row's last block reads past its end into
        // the next drops (where the arrays go on) and keeps only its own lanes.
        const LANES: usize = 8;
        let total = self.items.len();
        let mut m = 0;
        for range in rows {
            let mut k = range.start;
            while k < range.end {
                let own = (range.end - k).min(LANES);
                if k + LANES <= total {
                    let (x, y, z) = (&self.xs[k..k + LANES], &self.ys[k..k + LANES], &self.zs[k..k + LANES]);
                    let hit: [bool; LANES] = std::array::from_fn(|l| near(x[l], y[l], z[l]));
                    for (l, &h) in hit.iter().enumerate().take(own) {
                        dst[m] = self.items[k + l];
                        m += h as usize;
                    }
                } else {
                    for l in k..k + own {
                        dst[m] = self.items[l];
                        m += near(self.xs[l], self.ys[l], self.zs[l]) as usize;
                    }
                }
                k += own;
            }
        }
        out.truncate(len + m);
    }

    /// Every query's neighbours within `radius` as one flat list in compressed rows (query `i`'s are
    /// `neighbours[starts[i]..starts[i + 1]]`, itself included when it is a drop of the grid), each in
    /// [`NeighbourGrid::for_each_near`]'s order. Parallel over chunks of queries, one list a chunk joined in
    /// order: the same result on every thread count.
    pub fn neighbour_lists(&self, queries: &[Vec3], radius: f32, starts: &mut Vec<u32>, neighbours: &mut Vec<u32>) {
        use rayon::prelude::*;
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = queries
            .par_chunks(1024)
            .map(|chunk| {
                let (mut near, mut counts) = (Vec::new(), Vec::with_capacity(chunk.len()));
                for q in chunk {
                    let before = near.len();
                    // With cells of the radius inside the box: the cell's nine runs, eight candidates at a time.
                    let inv = self.inv_cell;
                    let runs = (radius <= 1.0 / inv && q.is_finite())
                        .then(|| self.runs_of_cell([cell(q.x, inv), cell(q.y, inv), cell(q.z, inv)]))
                        .flatten();
                    if let Some(runs) = runs {
                        let most = runs.iter().map(|&(a, b)| (b - a) as usize).sum::<usize>() + runs::LANES;
                        near.resize(before + most, 0);
                        let end = runs::find_in_runs::<true>(self, radius, *q, &runs, &mut near, before);
                        near.truncate(end);
                        for k in &mut near[before..] {
                            *k = self.items[*k as usize];
                        }
                    } else {
                        self.push_near(*q, radius, &mut near);
                    }
                    counts.push((near.len() - before) as u32);
                }
                (near, counts)
            })
            .collect();
        starts.clear();
        starts.push(0);
        neighbours.clear();
        for (near, counts) in &chunks {
            neighbours.extend_from_slice(near);
            for &c in counts {
                let last = *starts.last().unwrap_or(&0);
                starts.push(last + c);
            }
        }
    }

    /// The drops in bucket order and their coordinates, one array a coordinate (each [`PAD`] sentinels longer
    /// than the drops, far from everything): slot `k` holds drop `items[k]` at `(xs[k], ys[k], zs[k])`.
    pub(crate) fn slots(&self) -> (&[u32], &[f32], &[f32], &[f32]) {
        (&self.items, &self.xs, &self.ys, &self.zs)
    }

    /// The selected drops in bucket order: visiting them in this order, neighbouring queries read neighbouring
    /// memory.
    pub fn order(&self) -> &[u32] {
        &self.items
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_are_the_floor() {
        let mut values = vec![0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 2.999_999, -2.999_999, 1e9, -1e9, 3e9, -3e9];
        values.extend([f32::MAX, f32::MIN, f32::INFINITY, f32::NEG_INFINITY, f32::NAN, 2147483520.0, -2147483648.0]);
        values.extend((0..2000).map(|k| (k as f32 - 1000.0) * 0.37));
        for v in values {
            assert_eq!(cell(v, 1.0), v.floor() as i32, "{v}");
            assert_eq!(cell(v, 7.5), (v * 7.5).floor() as i32, "{v} × 7.5");
        }
    }

    /// By brute force: the drops `keep` admits among the first `count` of `positions` within 0.3 of `p`, rising.
    fn within(positions: &[f32], count: usize, p: Vec3, keep: impl Fn(usize) -> bool) -> Vec<usize> {
        (0..count)
            .filter(|&j| keep(j) && Vec3::from_slice(&positions[3 * j..3 * j + 3]).distance_squared(p) <= 0.09)
            .collect()
    }

    /// The drops within 0.3 of `p` found by `for_each_near`, rising, checked to be those `push_near` lists (in the
    /// same order).
    fn near_both_ways(g: &NeighbourGrid, p: Vec3) -> Vec<usize> {
        let mut got = Vec::new();
        g.for_each_near(p, 0.3, |j| got.push(j));
        let mut pushed = Vec::new();
        g.push_near(p, 0.3, &mut pushed);
        assert_eq!(pushed.iter().map(|j| *j as usize).collect::<Vec<_>>(), got, "the lists' path");
        got.sort();
        got
    }

    /// The flat lists hold for each query the drops `for_each_near` visits, in its order: in a dense block (whose
    /// cells of the radius take the nine-run path), a tall column (y folded), a wide spread (the table wrapped),
    /// with queries on drops, around them, outside the box and not finite, at the cell size and below it.
    #[test]
    fn the_flat_lists_are_the_searches_lists() {
        use rand_core::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let dense: Vec<f32> = (0..3 * 2000).map(|_| (rng.next_u32() % 1000) as f32 * 0.001).collect();
        let tall: Vec<f32> =
            (0..3 * 2000).map(|k| (rng.next_u32() % 1000) as f32 * if k % 3 == 1 { 0.5 } else { 0.001 }).collect();
        let wide: Vec<f32> =
            (0..3 * 2000).map(|k| (rng.next_u32() % 100_000) as f32 * if k % 3 == 1 { 0.001 } else { 0.01 }).collect();
        let mut checked = 0;
        for positions in [&dense, &tall, &wide] {
            let mut queries: Vec<Vec3> = positions.chunks(3).map(Vec3::from_slice).collect();
            let jittered: Vec<Vec3> = queries.iter().step_by(3).map(|q| *q + Vec3::new(0.07, -0.11, 0.05)).collect();
            queries.extend(jittered);
            queries.extend([Vec3::splat(-5.0), Vec3::splat(1e6), Vec3::NAN, Vec3::new(0.5, f32::INFINITY, 0.5)]);
            for (mut g, radius) in [
                (NeighbourGrid::default(), 0.3),
                (NeighbourGrid::default(), 0.17),
                (NeighbourGrid::with_half_cells(), 0.3),
            ] {
                g.build(positions, 2000, |i| i % 5 != 0, 0.3);
                let (mut starts, mut near) = (Vec::new(), Vec::new());
                g.neighbour_lists(&queries, radius, &mut starts, &mut near);
                assert_eq!(starts.len(), queries.len() + 1);
                for (k, q) in queries.iter().enumerate() {
                    let mut want = Vec::new();
                    g.for_each_near(*q, radius, |j| want.push(j as u32));
                    assert_eq!(&near[starts[k] as usize..starts[k + 1] as usize], &want[..], "query {q}");
                    checked += want.len();
                }
            }
        }
        assert!(checked > 10_000, "{checked} pairs");
    }

    #[test]
    fn finds_exactly_the_drops_within_the_radius() {
        use rand_core::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let n = 3000;
        let pos: Vec<f32> = (0..3 * n).map(|_| (rng.next_u32() % 10_000) as f32 * 0.002).collect();
        let mut g = NeighbourGrid::default();
        g.build(&pos, n, |i| i % 7 != 0, 0.3);
        for i in (0..n).step_by(37) {
            let p = Vec3::new(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
            let mut got = Vec::new();
            g.for_each_near(p, 0.3, |j| got.push(j));
            got.sort();
            let want = within(&pos, n, p, |j| j % 7 != 0);
            assert_eq!(got, want, "around drop {i}");
        }
        // A dense block, where the table numbers every cell without folding (the fast path), and queries around it.
        let dense: Vec<f32> = (0..3 * 1000).map(|_| (rng.next_u32() % 1000) as f32 * 0.001).collect();
        let mut d = NeighbourGrid::default();
        d.build(&dense, 1000, |_| true, 0.3);
        assert!(d.exact());
        for i in 0..1000 {
            let p = Vec3::from_slice(&dense[3 * (i % 1000)..3 * (i % 1000) + 3]) + Vec3::splat((i / 500) as f32 * 0.2);
            let mut got = Vec::new();
            d.for_each_near(p, 0.3, |j| got.push(j));
            got.sort();
            let want = within(&dense, 1000, p, |_| true);
            assert_eq!(got, want, "dense, around {p}");
        }
        // A tall column (more layers than fit): x and z numbered exactly, y folded, the same drops.
        let tall: Vec<f32> =
            (0..3 * 1000).map(|k| (rng.next_u32() % 1000) as f32 * if k % 3 == 1 { 0.5 } else { 0.001 }).collect();
        for mut t in [NeighbourGrid::default(), NeighbourGrid::with_half_cells()] {
            t.build(&tall, 1000, |_| true, 0.3);
            assert!(t.exact() && (t.layers as usize) < 1000, "{} layers", t.layers);
            for i in 0..1000 {
                let p = Vec3::from_slice(&tall[3 * i..3 * i + 3]) + Vec3::new(0.0, 0.1 * (i % 4) as f32, 0.0);
                let got = near_both_ways(&t, p);
                let want = within(&tall, 1000, p, |_| true);
                assert_eq!(got, want, "tall, around {p}");
            }
        }
        // Runs (what PBF reads) hold every drop within the radius once, in every kind of table: unfolded, y
        // folded, and wrapped (drops spread far wider than the cells, where rows' buckets are read whole when
        // they do not meet).
        let wide: Vec<f32> =
            (0..3 * 3000).map(|k| (rng.next_u32() % 100_000) as f32 * if k % 3 == 1 { 0.001 } else { 0.01 }).collect();
        for (positions, count) in [(&pos, n), (&dense, 1000), (&tall, 1000), (&wide, 3000)] {
            for mut g in [NeighbourGrid::default(), NeighbourGrid::with_half_cells()] {
                g.build(positions, count, |i| i % 7 != 0, 0.3);
                if std::ptr::eq(positions, &wide) {
                    assert_eq!(g.layers, 0, "a wrapped table");
                }
                let (items, xs, ys, zs) = g.slots();
                for i in (0..count).step_by(3) {
                    let p = Vec3::from_slice(&positions[3 * i..3 * i + 3]) + Vec3::splat(0.05 * (i % 3) as f32);
                    let mut got = Vec::new();
                    g.for_each_run(p, 0.3, |a, b| {
                        for k in a..b {
                            if Vec3::new(xs[k], ys[k], zs[k]).distance_squared(p) <= 0.09 {
                                got.push(items[k] as usize);
                            }
                        }
                    });
                    got.sort();
                    let want = within(positions, count, p, |j| j % 7 != 0);
                    assert_eq!(got, want, "runs around {p}");
                }
            }
        }
        // Half cells: the same drops, in the wrapping table and the unfolded one.
        for (positions, count) in [(&pos, n), (&dense, 1000)] {
            let mut f = NeighbourGrid::with_half_cells();
            f.build(positions, count, |i| i % 7 != 0, 0.3);
            for i in (0..count).step_by(13) {
                let p = Vec3::from_slice(&positions[3 * i..3 * i + 3]) + Vec3::splat(0.01 * (i % 5) as f32);
                let got = near_both_ways(&f, p);
                let want = within(positions, count, p, |j| j % 7 != 0);
                assert_eq!(got, want, "half cells, around {p}");
            }
        }
        // Outside the drops' box (where buckets wrap) nothing is found; non-finite positions are never selected.
        let mut none = 0;
        g.for_each_near(Vec3::new(-1e6, 3.0, 7e5), 0.3, |_| none += 1);
        g.for_each_near(Vec3::NAN, 0.3, |_| none += 1);
        // Far outside i32's cells (saturated cells): no overflow, in any kind of table.
        for far in [Vec3::splat(1e30), Vec3::new(f32::MAX, -f32::MAX, 3e38), Vec3::new(-1e30, 0.0, 1e30)] {
            let mut w = NeighbourGrid::with_half_cells();
            w.build(&wide, 3000, |_| true, 0.3);
            for grid in [&g, &w] {
                grid.for_each_near(far, 0.3, |_| none += 1);
                let (_, xs, ys, zs) = grid.slots();
                let near = |k: usize| Vec3::new(xs[k], ys[k], zs[k]).distance_squared(far) <= 0.09;
                grid.for_each_run(far, 0.3, |a, b| none += (a..b).filter(|&k| near(k)).count());
            }
        }
        assert_eq!(none, 0);
        let mut bad = pos.clone();
        bad[0] = f32::NAN;
        g.build(&bad, n, |_| true, 0.3);
        assert!(!g.order().contains(&0));
        // A count past the slice's end: the drops it holds, no panic.
        g.build(&pos[..30], n, |_| true, 0.3);
        assert_eq!(g.order().len(), 10);
    }
}
