//! Meyer's flooding watershed from the regional minima, without a priority queue.
//!
//! When every regional minimum is a marker (scikit-image's default markers), no cell is ever queued below the
//! level being flooded: a cell lower than that level lies in a component of lower cells, which holds a minimum and
//! was flooded from it first. So every queued cell's key is its own height and its arrival order, and a cell is
//! labelled by the neighbour that leaves the queue first: the lowest, or among equally low ones the one that
//! arrived first. That neighbour (its *parent*) is found for every cell at once, rows in parallel, where it is the
//! only lowest neighbour; the rare ties compare arrival orders through the parents (the cell whose parent left the
//! queue first arrived first; of one parent's neighbours, the earlier in the neighbour order), and the labels
//! follow the parents down to the minima like the rain watershed's.
//!
//! One order is not known without running scikit-image's binary heap: that of markers of one height and different
//! labels, which its structure decides. Where a tie comes down to such a pair, [`flood`] gives up (`None`) and the
//! caller runs the heap.

use std::cmp::Ordering;

use rayon::prelude::*;

use super::{Connectivity, EQUAL, LABEL, LOWER, MISSING, follow_labels, minima_of, neighbours};
use crate::heightmap::HeightMap;

/// A cell whose lowest data neighbours tie (its parent found after the parallel pass).
const TIED: u32 = u32::MAX;

/// How far a comparison may walk up two chains of parents of equal heights, how deep the resolution of tied
/// parents may recurse, and how many steps all comparisons may take per cell of the map, before giving up (long
/// flats; the heap handles them).
const WALK_LIMIT: usize = 1 << 12;
const DEPTH_LIMIT: usize = 64;
const STEPS_PER_CELL: usize = 16;

/// The flooding watershed from the regional minima under `c` (their labels as [`super::regional_minima`] numbers them),
/// equal to scikit-image's with its default markers; `None` when a tie between markers of different labels at one
/// height decides a label (or a flat is too long to walk), or when the map has no minimum.
pub(super) fn flood(map: &HeightMap, c: Connectivity) -> Option<Vec<u32>> {
    let (w, h, f) = (map.width(), map.height(), map.data());
    let nodata = map.nodata();
    let missing = |i: usize| nodata.is_some_and(|m| m[i]);
    let offsets: Vec<isize> = c.offsets().iter().map(|&(dx, dy)| dy * w as isize + dx).collect();
    // One pass, rows in parallel, compares each cell with its neighbours once: its parent where it has a single
    // lowest data neighbour (else `TIED`; nodata gets its label, 0, tagged), and the minima's bits.
    let mut to = vec![0u32; w * h];
    let mut state = vec![0u8; w * h];
    to.par_chunks_mut(w.max(1)).zip(state.par_chunks_mut(w.max(1))).enumerate().for_each(|(y, (row, bits))| {
        for (x, (t, b)) in row.iter_mut().zip(bits.iter_mut()).enumerate() {
            let i = y * w + x;
            if missing(i) {
                (*t, *b) = (LABEL, MISSING);
                continue;
            }
            let z = f[i];
            let (parent, count, low, equal) = if x > 0 && y > 0 && x + 1 < w && y + 1 < h && nodata.is_none() {
                // Inner cells without branches on the heights: the lowest value, how many hold it, the last one.
                let n: [usize; 8] = std::array::from_fn(|k| (i as isize + offsets[k % offsets.len()]) as usize);
                let v: [f32; 8] = std::array::from_fn(|k| f[n[k]]);
                let low = v.iter().copied().fold(f32::INFINITY, f32::min);
                let (mut at, mut count, mut equal) = (0, 0u32, false);
                for k in 0..offsets.len() {
                    let hit = v[k] == low;
                    count += hit as u32;
                    at = if hit { n[k] } else { at };
                    equal |= v[k] == z;
                }
                (at, count, low, equal)
            } else {
                let (mut at, mut count, mut low, mut equal) = (i, 0u32, f32::INFINITY, false);
                for j in neighbours(w, h, i, c).filter(|&j| !missing(j)) {
                    let v = f[j];
                    if v < low {
                        (at, count, low) = (j, 1, v);
                    } else if v == low {
                        count += 1;
                    }
                    equal |= v == z;
                }
                (at, count, low, equal)
            };
            *b = if low < z { LOWER } else { 0 } | if equal { EQUAL } else { 0 };
            // Cells of minima are labelled below; any other data cell has a data neighbour no higher than itself.
            *t = if count == 1 { parent as u32 } else { TIED };
        }
    });
    // The minima's cells get their labels, tagged (the markers), over their parents.
    let minima = minima_of(map, &mut state, c, &mut to, LABEL);
    drop(state);
    if minima.is_empty() {
        return None;
    }
    let mut tied: Vec<u32> = (0..w * h).into_par_iter().filter(|&i| to[i] == TIED).map(|i| i as u32).collect();
    // Lower cells first: their parents are then mostly resolved when a higher cell asks.
    tied.sort_unstable_by(|a, b| f[*a as usize].total_cmp(&f[*b as usize]).then(a.cmp(b)));
    let budget = STEPS_PER_CELL.saturating_mul(w * h).saturating_add(WALK_LIMIT);
    let mut ties = Ties { map, c, to: &mut to, budget };
    for &i in &tied {
        ties.resolve(i as usize, 0)?;
    }
    follow_labels(&mut to, w);
    Some(to)
}

/// The tie resolution's view of the map and the parents found so far.
struct Ties<'a> {
    map: &'a HeightMap,
    c: Connectivity,
    /// Parents, `TIED`, or labels tagged [`LABEL`] (markers; nodata's 0).
    to: &'a mut [u32],
    /// Comparison steps left.
    budget: usize,
}

/// How two cells' departures from the queue compare.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Departure {
    Before,
    After,
    /// Unknown, but both cells carry one label: either may go first without changing a label.
    EitherOfOneLabel,
}

impl Ties<'_> {
    /// The marker label of cell `i`, or 0 for a cell that is no marker.
    fn marker(&self, i: usize) -> u32 {
        let t = self.to[i];
        if t != TIED && t & LABEL != 0 { t & !LABEL } else { 0 }
    }

    /// The parent of data cell `i` (not a marker), resolving its tie first if it has one.
    fn parent(&mut self, i: usize, depth: usize) -> Option<usize> {
        if self.to[i] == TIED {
            self.resolve(i, depth + 1)?;
        }
        Some(self.to[i] as usize)
    }

    /// Sets the parent of tied cell `i`: of its lowest data neighbours, the first to leave the queue.
    fn resolve(&mut self, i: usize, depth: usize) -> Option<()> {
        if self.to[i] != TIED {
            return Some(());
        }
        if depth > DEPTH_LIMIT {
            return None;
        }
        let (w, h, f) = (self.map.width(), self.map.height(), self.map.data());
        let nodata = self.map.nodata();
        let low = neighbours(w, h, i, self.c)
            .filter(|&j| !nodata.is_some_and(|m| m[j]))
            .map(|j| f[j])
            .fold(f32::INFINITY, f32::min);
        let candidates: Vec<usize> =
            neighbours(w, h, i, self.c).filter(|&j| !nodata.is_some_and(|m| m[j]) && f[j] == low).collect();
        let &first = candidates.first()?;
        let mut best = first;
        for &j in &candidates[1..] {
            if self.departs(j, best, depth)? == Departure::Before {
                best = j;
            }
        }
        self.to[i] = best as u32;
        Some(())
    }

    /// Whether cell `a` leaves the queue before cell `b` (both of one height): markers first (all arrive at once);
    /// else whichever arrived first, that is whose parent left first, or of one parent's neighbours the earlier in
    /// the neighbour order. `None` when it comes down to markers of one height and different labels.
    fn departs(&mut self, mut a: usize, mut b: usize, depth: usize) -> Option<Departure> {
        let f = self.map.data();
        for _ in 0..WALK_LIMIT {
            self.budget = self.budget.checked_sub(1)?;
            if a == b {
                return Some(Departure::EitherOfOneLabel);
            }
            match f[a].partial_cmp(&f[b]) {
                Some(Ordering::Less) => return Some(Departure::Before),
                Some(Ordering::Greater) => return Some(Departure::After),
                _ => {}
            }
            match (self.marker(a), self.marker(b)) {
                (0, 0) => {}
                (la, lb) if la != 0 && lb != 0 => {
                    return (la == lb).then_some(Departure::EitherOfOneLabel);
                }
                (0, _) => return Some(Departure::After),
                _ => return Some(Departure::Before),
            }
            let (pa, pb) = (self.parent(a, depth)?, self.parent(b, depth)?);
            if pa == pb {
                let w = self.map.width();
                let rank = |p: usize, q: usize| {
                    let step = ((q % w) as isize - (p % w) as isize, (q / w) as isize - (p / w) as isize);
                    self.c.offsets().iter().position(|&o| o == step)
                };
                return Some(if rank(pa, a) < rank(pa, b) { Departure::Before } else { Departure::After });
            }
            (a, b) = (pa, pb);
        }
        None
    }
}
