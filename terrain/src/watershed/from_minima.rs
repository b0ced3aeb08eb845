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

use super::{Connectivity, LABEL, follow_labels, neighbours, regional_minima};
use crate::heightmap::HeightMap;

/// A cell whose lowest data neighbours tie (its parent found after the parallel pass).
const TIED: u32 = u32::MAX;

/// How far a comparison may walk up two chains of parents of equal heights, how deep the resolution of tied
/// parents may recurse, and how many steps all comparisons may take per cell of the map, before giving up (long
/// flats; the heap handles them).
const WALK_LIMIT: usize = 1 << 12;
const DEPTH_LIMIT: usize = 64;
const STEPS_PER_CELL: usize = 16;

/// The flooding watershed from the regional minima under `c` (their labels as [`regional_minima`] numbers them),
/// equal to scikit-image's with its default markers; `None` when a tie between markers of different labels at one
/// height decides a label (or a flat is too long to walk), or when the map has no minimum.
pub(super) fn flood(map: &HeightMap, c: Connectivity) -> Option<Vec<u32>> {
    let (w, h, f) = (map.width(), map.height(), map.data());
    let (minima, markers) = regional_minima(map, c);
    if minima.is_empty() {
        return None;
    }
    let nodata = map.nodata();
    let missing = |i: usize| nodata.is_some_and(|m| m[i]);
    let offsets: Vec<isize> = c.offsets().iter().map(|&(dx, dy)| dy * w as isize + dx).collect();
    // Each cell's parent (or its label, tagged, for markers and nodata), rows in parallel.
    let mut to = vec![0u32; w * h];
    to.par_chunks_mut(w.max(1)).enumerate().for_each(|(y, row)| {
        for (x, t) in row.iter_mut().enumerate() {
            let i = y * w + x;
            *t = if missing(i) {
                LABEL
            } else if markers[i] != 0 {
                LABEL | markers[i]
            } else {
                let (mut best, mut low, mut ties) = (i, f32::INFINITY, 0u32);
                let mut consider = |j: usize| {
                    let v = f[j];
                    if v < low {
                        (best, low, ties) = (j, v, 1);
                    } else if v == low {
                        ties += 1;
                    }
                };
                if x > 0 && y > 0 && x + 1 < w && y + 1 < h && nodata.is_none() {
                    for &o in &offsets {
                        consider((i as isize + o) as usize);
                    }
                } else {
                    for j in neighbours(w, h, i, c).filter(|&j| !missing(j)) {
                        consider(j);
                    }
                }
                // A data cell that is no minimum has a data neighbour no higher than itself.
                if ties == 1 { best as u32 } else { TIED }
            };
        }
    });
    let mut tied: Vec<u32> = (0..w * h).into_par_iter().filter(|&i| to[i] == TIED).map(|i| i as u32).collect();
    // Lower cells first: their parents are then mostly resolved when a higher cell asks.
    tied.sort_unstable_by(|a, b| f[*a as usize].total_cmp(&f[*b as usize]).then(a.cmp(b)));
    let budget = STEPS_PER_CELL.saturating_mul(w * h).saturating_add(WALK_LIMIT);
    let mut ties = Ties { map, c, markers: &markers, to: &mut to, budget };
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
    markers: &'a [u32],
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
            match (self.markers[a], self.markers[b]) {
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
