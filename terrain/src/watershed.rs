//! Regional minima, the thesis's watershed by rain simulation (arrowing), watershed lines, and Meyer's flooding
//! watershed (equal to `skimage.segmentation.watershed`).

use std::collections::VecDeque;

use crate::error::{Result, TerrainError};
use crate::heightmap::HeightMap;

mod from_minima;

/// Neighbourhoods.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Connectivity {
    /// The 4 edge neighbours.
    Four,
    /// The 8 edge and corner neighbours (default).
    #[default]
    Eight,
}

/// Neighbour offsets (dx, dy) in the fixed order every algorithm here uses for ties: N, W, E, S, then NW, NE, SW, SE
/// (skimage's order: by distance, then raster order).
pub const NEIGHBOURS: [(isize, isize); 8] = [(0, -1), (-1, 0), (1, 0), (0, 1), (-1, -1), (1, -1), (-1, 1), (1, 1)];

impl Connectivity {
    fn offsets(self) -> &'static [(isize, isize)] {
        match self {
            Connectivity::Four => &NEIGHBOURS[..4],
            Connectivity::Eight => &NEIGHBOURS,
        }
    }
}

pub(crate) fn neighbours(w: usize, h: usize, i: usize, c: Connectivity) -> impl Iterator<Item = usize> {
    let (x, y) = ((i % w) as isize, (i / w) as isize);
    c.offsets().iter().filter_map(move |&(dx, dy)| {
        let (xx, yy) = (x + dx, y + dy);
        (xx >= 0 && yy >= 0 && xx < w as isize && yy < h as isize).then(|| yy as usize * w + xx as usize)
    })
}

/// A regional minimum: a connected flat region with no lower neighbour.
#[derive(Clone, Debug, PartialEq)]
pub struct Minimum {
    /// Its height.
    pub height: f32,
    /// Its cells as (column, row), in raster order.
    pub cells: Vec<(usize, usize)>,
}

/// Every regional minimum (connectivity `c` both for the flat region and its neighbours), numbered in raster order of
/// their first cell, and the label image (0 outside minima, minimum `k` labelled `k + 1`).
///
/// Nodata cells are outside the map: they belong to no minimum (label 0) and, like cells beyond the border, are
/// neither lower nor higher than a data cell, so a flat of data cells whose data neighbours are all higher is a
/// minimum even where it touches nodata (equal to `skimage.morphology.local_minima` with nodata cells at +∞).
pub fn regional_minima(map: &HeightMap, c: Connectivity) -> (Vec<Minimum>, Vec<u32>) {
    // Each cell's neighbours compared once, rows in parallel: most cells have a lower neighbour and no equal one,
    // and are settled without a flood.
    let mut state = neighbour_flags(map.data(), map.width(), map.height(), map.nodata(), c);
    let mut labels = vec![0u32; map.width() * map.height()];
    let minima = minima_of(map, &mut state, c, &mut labels, 0);
    (minima, labels)
}

/// [`neighbour_flags`] and [`drain_pass`]: a data neighbour is strictly lower.
const LOWER: u8 = 1;
/// [`neighbour_flags`] and [`drain_pass`]: a data neighbour has the same height.
const EQUAL: u8 = 2;

/// Per cell, whether a data neighbour under `c` is lower ([`LOWER`]) or as high ([`EQUAL`]), or [`MISSING`] for a
/// nodata cell; rows in parallel.
fn neighbour_flags(f: &[f32], w: usize, h: usize, nodata: Option<&[bool]>, c: Connectivity) -> Vec<u8> {
    use rayon::prelude::*;
    let mut flags = vec![0u8; w * h];
    let offsets = c.offsets();
    flags.par_chunks_mut(w.max(1)).enumerate().for_each(|(y, row)| {
        for (x, out) in row.iter_mut().enumerate() {
            let i = y * w + x;
            if nodata.is_some_and(|m| m[i]) {
                *out = MISSING;
                continue;
            }
            let v = f[i];
            let mut bits = 0u8;
            if nodata.is_none() && x > 0 && y > 0 && x + 1 < w && y + 1 < h {
                // Inside the map without nodata: fixed offsets, no bounds tests.
                let all = [i - w, i - 1, i + 1, i + w, i - w - 1, i - w + 1, i + w - 1, i + w + 1];
                for &j in &all[..offsets.len()] {
                    let u = f[j];
                    bits |= ((u < v) as u8 * LOWER) | ((u == v) as u8 * EQUAL);
                }
                *out = bits;
                continue;
            }
            for &(dx, dy) in offsets {
                let (xx, yy) = (x as isize + dx, y as isize + dy);
                if xx < 0 || yy < 0 || xx >= w as isize || yy >= h as isize {
                    continue;
                }
                let j = yy as usize * w + xx as usize;
                if nodata.is_some_and(|m| m[j]) {
                    continue;
                }
                let u = f[j];
                bits |= ((u < v) as u8 * LOWER) | ((u == v) as u8 * EQUAL);
            }
            *out = bits;
        }
    });
    flags
}

/// How a cell picks where rain runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Drain {
    /// To its lowest neighbour (the thesis's rule).
    #[default]
    Lowest,
    /// To the steepest drop per distance (D8: diagonal neighbours are √2 cells away).
    Steepest,
}

/// Where each cell's rain runs: the index of the neighbour it drains to, or itself for cells of a regional minimum.
/// Ties go to the first neighbour in [`NEIGHBOURS`] order. Cells of a flat region that is not a minimum drain towards
/// the region's lower border by distance (breadth first from the cells that have a lower neighbour), never by scan
/// order. Nodata cells are outside the map: no cell drains into one, and each points to itself (it has no
/// direction; [`regional_minima`] gives it no label).
pub fn drainage(map: &HeightMap, rule: Drain) -> Vec<usize> {
    drainage_to(map, rule, false).into_iter().map(|j| j as usize).collect()
}

/// [`drainage`], optionally with the map's border as an outlet: border cells with no lower neighbour drain off the
/// map (they point to themselves) and the flats around them drain towards them. Nodata cells are outside the map:
/// they point to themselves, no cell drains into one, and with border outlets a data cell with a nodata neighbour
/// (8-connected) is a border cell (as [`crate::depressions::fill_depressions`] treats it).
///
/// Indices are u32 (a map has at most 2³⁰ cells), with one byte of state a cell.
pub(crate) fn drainage_to(map: &HeightMap, rule: Drain, border_outlets: bool) -> Vec<u32> {
    let (mut to, mut state) = drain_pass(map, rule, border_outlets);
    drain_flats(map, &mut to, &mut state);
    to
}

/// [`drain_pass`]: a border outlet with no lower neighbour (with border outlets only).
const OUTLET: u8 = 4;
/// [`neighbour_flags`] and [`drain_pass`]: a nodata cell.
const MISSING: u8 = 8;
/// Set once a cell's direction is known (a lower neighbour, an outlet, nodata, or reached across its flat).
const RESOLVED: u8 = 16;
/// [`minima_of`]: the cell's flat region has been explored.
const SEEN: u8 = 32;

/// Every cell's first direction and state, rows in parallel (each cell's eight neighbours compared once): where it
/// drains by `rule` when a data neighbour is lower (else itself), and its [`LOWER`], [`EQUAL`], [`OUTLET`],
/// [`MISSING`] and [`RESOLVED`] bits. Cells of flats that are not minima are left for [`drain_flats`].
fn drain_pass(map: &HeightMap, rule: Drain, border_outlets: bool) -> (Vec<u32>, Vec<u8>) {
    use rayon::prelude::*;
    let (w, h, f) = (map.width(), map.height(), map.data());
    let nodata = map.nodata();
    debug_assert!(w * h <= u32::MAX as usize, "HeightMap::MAX_CELLS keeps indices in u32");
    let mut to: Vec<u32> = vec![0; w * h];
    let mut state = vec![0u8; w * h];
    let row = w.max(1);
    to.par_chunks_mut(row).zip(state.par_chunks_mut(row)).enumerate().for_each(|(y, (to, state))| {
        // One loop per rule, so that the rule's test leaves the inner loop.
        match rule {
            Drain::Lowest => drain_row::<false>(f, nodata, w, h, y, border_outlets, to, state),
            Drain::Steepest => drain_row::<true>(f, nodata, w, h, y, border_outlets, to, state),
        }
    });
    (to, state)
}

/// [`drain_cell`] for every cell of row `y`.
#[allow(clippy::too_many_arguments)]
fn drain_row<const STEEPEST: bool>(
    f: &[f32],
    nodata: Option<&[bool]>,
    w: usize,
    h: usize,
    y: usize,
    border_outlets: bool,
    to: &mut [u32],
    state: &mut [u8],
) {
    for (x, (to, state)) in to.iter_mut().zip(state.iter_mut()).enumerate() {
        (*to, *state) = drain_cell::<STEEPEST>(f, nodata, w, h, x, y, border_outlets);
    }
}

/// Where cell `(x, y)` drains (itself when no data neighbour is lower) and its state bits, by
/// [`Drain::Steepest`] when `STEEPEST`, else [`Drain::Lowest`]. Ties go to the first neighbour in [`NEIGHBOURS`]
/// order.
#[inline(always)]
fn drain_cell<const STEEPEST: bool>(
    f: &[f32],
    nodata: Option<&[bool]>,
    w: usize,
    h: usize,
    x: usize,
    y: usize,
    border_outlets: bool,
) -> (u32, u8) {
    let i = y * w + x;
    // The score to beat: lower neighbours score below the cell's own height (lowest) or below 0 (steepest: the
    // drop over the distance, negative; a smaller finite height difference never rounds to 0 here).
    let score_of = |k: usize, u: f32, v: f32| {
        if STEEPEST { (u - v) / if k < 4 { 1.0 } else { std::f32::consts::SQRT_2 } } else { u }
    };
    let border = x == 0 || y == 0 || x + 1 == w || y + 1 == h;
    if !border && nodata.is_none() {
        // Inside the map without nodata: the eight neighbours by fixed offsets (the general loop below, unrolled
        // without its bounds and nodata tests: the hot loop of every rain watershed).
        let v = f[i];
        let n = [i - w, i - 1, i + 1, i + w, i - w - 1, i - w + 1, i + w - 1, i + w + 1];
        let (mut best, mut score, mut equal) = (i, if STEEPEST { 0.0 } else { v }, false);
        for (k, j) in n.into_iter().enumerate() {
            let u = f[j];
            equal |= u == v;
            let s = score_of(k, u, v);
            if s < score {
                (best, score) = (j, s);
            }
        }
        let bits = if equal { EQUAL } else { 0 };
        return if best != i { (best as u32, bits | LOWER | RESOLVED) } else { (i as u32, bits) };
    }
    if nodata.is_some_and(|m| m[i]) {
        return (i as u32, MISSING | RESOLVED);
    }
    let v = f[i];
    let (mut best, mut score) = (i, if STEEPEST { 0.0 } else { v });
    let (mut beside_nodata, mut equal) = (false, false);
    for (k, &(dx, dy)) in NEIGHBOURS.iter().enumerate() {
        let (xx, yy) = (x as isize + dx, y as isize + dy);
        if xx < 0 || yy < 0 || xx >= w as isize || yy >= h as isize {
            continue;
        }
        let j = (yy as usize) * w + xx as usize;
        if nodata.is_some_and(|m| m[j]) {
            beside_nodata = true;
            continue;
        }
        let u = f[j];
        equal |= u == v;
        let s = score_of(k, u, v);
        if s < score {
            (best, score) = (j, s);
        }
    }
    let bits = if equal { EQUAL } else { 0 };
    if best != i {
        (best as u32, bits | LOWER | RESOLVED)
    } else if border_outlets && (beside_nodata || border) {
        (i as u32, bits | OUTLET | RESOLVED)
    } else {
        (i as u32, bits)
    }
}

/// Drains the flats that are not minima: breadth first, in raster order of the seeds (resolved data cells beside a
/// cell of their own height), into equal-height unresolved neighbours, each pointing to the cell it was reached
/// from (so by distance to the flat's lower border, never by scan order).
fn drain_flats(map: &HeightMap, to: &mut [u32], state: &mut [u8]) {
    use rayon::prelude::*;
    let (w, h, f) = (map.width(), map.height(), map.data());
    let seed = |s: u8| s & (RESOLVED | EQUAL | MISSING) == RESOLVED | EQUAL;
    let mut queue: VecDeque<u32> =
        (0..w * h).into_par_iter().filter(|&i| seed(state[i])).map(|i| i as u32).collect::<Vec<_>>().into();
    while let Some(i) = queue.pop_front() {
        let i = i as usize;
        for j in neighbours(w, h, i, Connectivity::Eight) {
            if state[j] & RESOLVED == 0 && f[j] == f[i] {
                state[j] |= RESOLVED;
                to[j] = i as u32;
                queue.push_back(j as u32);
            }
        }
    }
}

/// The regional minima under `c` from each cell's [`LOWER`], [`EQUAL`] and [`MISSING`] bits under `c` (numbered in
/// raster order of their first cell), each minimum's cells labelled `tag | k` in `labels` (`k` its 1-based number):
/// only the cells with no lower neighbour are visited (a minimum's first cell is one), and a flat region is explored
/// once (marked [`SEEN`]).
fn minima_of(map: &HeightMap, state: &mut [u8], c: Connectivity, labels: &mut [u32], tag: u32) -> Vec<Minimum> {
    use rayon::prelude::*;
    let (w, h, f) = (map.width(), map.height(), map.data());
    let mut minima = Vec::new();
    let candidates: Vec<u32> =
        (0..w * h).into_par_iter().filter(|&i| state[i] & (LOWER | MISSING) == 0).map(|i| i as u32).collect();
    let (mut region, mut queue) = (Vec::new(), VecDeque::new());
    for start in candidates {
        let start = start as usize;
        if state[start] & SEEN != 0 {
            continue;
        }
        state[start] |= SEEN;
        let v = f[start];
        if state[start] & EQUAL == 0 {
            minima.push(Minimum { height: v, cells: vec![(start % w, start / w)] });
            labels[start] = tag | minima.len() as u32;
            continue;
        }
        // Flood the flat region of `start`, noting whether any of its cells has a lower neighbour.
        region.clear();
        region.push(start);
        queue.clear();
        queue.push_back(start);
        let mut minimum = true;
        while let Some(i) = queue.pop_front() {
            minimum &= state[i] & LOWER == 0;
            if state[i] & EQUAL == 0 {
                continue;
            }
            for j in neighbours(w, h, i, c) {
                if state[j] & (MISSING | SEEN) == 0 && f[j] == v {
                    state[j] |= SEEN;
                    region.push(j);
                    queue.push_back(j);
                }
            }
        }
        if minimum {
            region.sort_unstable();
            minima.push(Minimum { height: v, cells: region.iter().map(|i| (i % w, i / w)).collect() });
            let k = tag | minima.len() as u32;
            for &i in &region {
                labels[i] = k;
            }
        }
    }
    minima
}

/// The watershed by rain simulation: every cell gets the label (1-based) of the regional minimum (8-connected) its
/// rain reaches by following [`drainage`]; nodata cells get 0 (every data cell reaches a minimum of data cells).
/// Returns the labels and the minima.
///
/// One parallel pass compares each cell with its neighbours for both the minima and the directions; the minima
/// are found from the cells with no lower neighbour, and each cell's label by following its path down to a
/// labelled cell, labelling the path on the way back, over the directions' own array (5 bytes a cell in all).
pub fn rain_watershed(map: &HeightMap, rule: Drain) -> (Vec<u32>, Vec<Minimum>) {
    use rayon::prelude::*;
    let (mut to, mut state) = drain_pass(map, rule, false);
    // The labels are written over the directions, tagged, as they become known: the minima's now, nodata's 0.
    let minima = minima_of(map, &mut state, Connectivity::Eight, &mut to, LABEL);
    drain_flats(map, &mut to, &mut state);
    if map.nodata().is_some() {
        to.par_iter_mut().zip(&state).filter(|(_, s)| **s & MISSING != 0).for_each(|(t, _)| *t = LABEL);
    }
    drop(state);
    follow_labels(&mut to, map.width());
    (to, minima)
}

/// [`follow_labels`]: the entry is a label (in the low bits), no longer a direction.
const LABEL: u32 = 1 << 30;
/// [`follow_labels`]: the entry is the cell (in the low bits) its path leaves its band to.
const NOTED: u32 = 1 << 31;

/// Turns every entry of `to` into a label: an entry is a [`LABEL`]-tagged label or the cell its rain runs to (paths
/// end at labelled cells; cells and labels are below 2³⁰). In bands of rows in parallel, each band follows its paths
/// while they stay inside it and labels them on the way back, or, for a path that leaves the band, notes the cell it
/// leaves to ([`NOTED`]; always in the first or last row of the next band); then the noted cells of those rows are
/// resolved band to band, and every noted cell takes its target's label. Labels the same as following each path to
/// its end, whatever the bands.
fn follow_labels(to: &mut [u32], w: usize) {
    use rayon::prelude::*;
    let n = to.len();
    if n == 0 || w == 0 {
        return;
    }
    let h = n / w;
    let done = |e: u32| e & (LABEL | NOTED) != 0;
    let band = h.div_ceil(rayon::current_num_threads() * 8).clamp(2, 256);
    to.par_chunks_mut(band * w).enumerate().for_each(|(b, chunk)| {
        let (start, end) = (b * band * w, b * band * w + chunk.len());
        let mut path = Vec::new();
        for first in start..end {
            let e = chunk[first - start];
            if done(e) {
                continue;
            }
            // Most cells drain to a neighbour already labelled.
            let j = e as usize;
            if (start..end).contains(&j) && done(chunk[j - start]) {
                chunk[first - start] = chunk[j - start];
                continue;
            }
            let mut i = first;
            let value = loop {
                let e = chunk[i - start];
                if done(e) {
                    break e;
                }
                path.push(i);
                let j = e as usize;
                if !(start..end).contains(&j) {
                    break NOTED | j as u32;
                }
                i = j;
                if path.len() > n {
                    break LABEL; // cannot happen: drainage strictly descends or crosses a flat towards its outlet
                }
            };
            for p in path.drain(..) {
                chunk[p - start] = value;
            }
        }
    });
    // The rows that paths leave to: each band's first and last, two rows a band in `edges`.
    let slot = |cell: usize| ((cell / w) / band * 2 + !(cell / w).is_multiple_of(band) as usize) * w + cell % w;
    let mut edges = vec![0u32; if band < h { h.div_ceil(band) * 2 * w } else { 0 }];
    if band < h {
        for y in (0..h).filter(|y| y % band == 0 || y % band == band - 1) {
            let (a, e) = (y * w, slot(y * w));
            edges[e..e + w].copy_from_slice(&to[a..a + w]);
        }
        let mut chain = Vec::new();
        for e in 0..edges.len() {
            let mut k = e;
            while edges[k] & NOTED != 0 {
                chain.push(k);
                k = slot((edges[k] & !NOTED) as usize);
            }
            let l = edges[k];
            for c in chain.drain(..) {
                edges[c] = l;
            }
        }
    }
    to.par_iter_mut().for_each(|e| {
        let l = if *e & NOTED != 0 { edges[slot((*e & !NOTED) as usize)] } else { *e };
        *e = l & !LABEL;
    });
}

/// Watershed lines: cells with a 4-neighbour of a smaller label (one cell thick, on the higher-labelled side). Label
/// 0 (nodata, or a cell no marker reached) is no basin: a basin's edge against it is not a line. Only whole rows of
/// `width` labels form the grid: with a width of 0, or for a trailing partial row, no line.
pub fn watershed_lines(labels: &[u32], width: usize) -> Vec<bool> {
    if width == 0 {
        return vec![false; labels.len()];
    }
    let h = labels.len() / width;
    let whole = width * h;
    (0..labels.len())
        .map(|i| {
            i < whole && neighbours(width, h, i, Connectivity::Four).any(|j| labels[j] != 0 && labels[j] < labels[i])
        })
        .collect()
}

/// Meyer's flooding watershed, equal to `skimage.segmentation.watershed(image, markers, connectivity)`: a priority
/// queue by (height, arrival order), seeded with the markers in raster order, labelling each cell as it is first
/// reached. Without markers, the regional minima of the same connectivity are the markers. Every entry's key is
/// unique but among markers of one height, which scikit-image's binary heap orders by its structure: the flood runs
/// the same heap (same sift rules) until the last such tie has been popped, so even those ties resolve identically,
/// then goes on with a bucket queue over the heights' ranks (a radix sort once; first in, first out in a bucket is
/// arrival order), which pops the remaining keys in the same order.
///
/// Without markers no queue is needed as a rule: from every minimum, no cell is ever queued below the level being
/// flooded, so each cell takes the label of its lowest neighbour, or among equally low ones of the one that
/// arrived first, found for all cells at once in parallel (the `from_minima` module). Where that order comes down
/// to markers of one height and different labels, the heap above runs.
///
/// Nodata cells are outside the map, as scikit-image's `mask=valid`: markers on them are dropped, the flood never
/// enters them, and they keep label 0 (as do data cells that no marker reaches through data cells). Markers all on
/// nodata are refused like no marker. Without markers, the minima are [`regional_minima`]'s, which ignore nodata
/// heights (scikit-image's own default markers would compare data cells with the heights nodata cells hold).
pub fn flood_watershed(map: &HeightMap, markers: Option<&[u32]>, c: Connectivity) -> Result<Vec<u32>> {
    // From the minima no cell is queued below the flood's level: each cell's label is its first neighbour out of
    // the queue, found without one unless markers of one height and different labels must be ordered.
    if markers.is_none()
        && let Some(labels) = from_minima::flood(map, c)
    {
        return Ok(labels);
    }
    let (w, h, f) = (map.width(), map.height(), map.data());
    let mut out = match markers {
        Some(m) if m.len() == w * h => m.to_vec(),
        Some(m) => return Err(TerrainError::SizeMismatch { len: m.len(), width: w, height: h }),
        None => regional_minima(map, c).1,
    };
    // Nodata cells are marked taken for the flood (label u32::MAX, reserved on a map with nodata), cleared to 0 at
    // the end: the flood's inner loop stays as without nodata.
    let nodata = map.nodata();
    if let Some(mask) = nodata {
        if out.contains(&OUTSIDE) {
            return Err(TerrainError::InvalidParameter {
                name: "markers",
                reason: format!("label {OUTSIDE} is reserved on a map with nodata"),
            });
        }
        for (l, m) in out.iter_mut().zip(mask) {
            if *m {
                *l = 0;
            }
        }
    }
    if out.iter().all(|l| *l == 0) {
        return Err(TerrainError::InvalidParameter { name: "markers", reason: "no marker to flood from".into() });
    }
    if let Some(mask) = nodata {
        for (l, m) in out.iter_mut().zip(mask) {
            if *m {
                *l = OUTSIDE;
            }
        }
    }
    // The heap's order is its keys' order except among markers of one height (all age 0), which its structure
    // orders. Ties among markers of one label do not change the labels: such a tie pops as one block (no other key
    // falls between), each of its cells labels the same neighbours with the same label whatever the order, and the
    // entries they queue (same cells, same heights) differ only in arrival order within a block of arrivals, which
    // again holds one label, and so on. So the heap runs until the last tie between markers of different labels
    // has been popped, then a bucket queue takes over.
    let marker = |l: u32| l != 0 && (nodata.is_none() || l != OUTSIDE);
    let mut marker_keys: Vec<(u32, u32)> =
        out.iter().zip(f).filter(|(l, _)| marker(**l)).map(|(l, v)| (order_key(*v), *l)).collect();
    marker_keys.sort_unstable();
    let last_tie =
        marker_keys.windows(2).rev().find(|p| p[0].0 == p[1].0 && p[0].1 != p[1].1).map(|p| (p[0].0 as u64) << 32);
    flood(f, &mut out, w, h, c, nodata.is_some(), last_tie);
    if nodata.is_some() {
        for l in out.iter_mut().filter(|l| **l == OUTSIDE) {
            *l = 0;
        }
    }
    Ok(out)
}

/// Label `OUTSIDE` marks nodata cells during the flood.
const OUTSIDE: u32 = u32::MAX;

/// Floods `out` (markers non-zero, nodata `OUTSIDE` where `outside`, else `OUTSIDE` is a marker's label like any
/// other) from its markers: scikit-image's heap while its top key is at most `heap_until` (`None`: not at all), then
/// the bucket queue, which pops in key order (all keys left unique).
fn flood(f: &[f32], out: &mut [u32], w: usize, h: usize, c: Connectivity, outside: bool, heap_until: Option<u64>) {
    let offsets: Vec<isize> = c.offsets().iter().map(|&(dx, dy)| dy * w as isize + dx).collect();
    let interior = |i: usize| {
        let (x, y) = (i % w, i / w);
        x > 0 && y > 0 && x + 1 < w && y + 1 < h
    };
    let mut heap = SkHeap::default();
    for (i, l) in out.iter().enumerate() {
        if *l != 0 && !(outside && *l == OUTSIDE) {
            heap.push(Item::new(f[i], 0, i));
        }
    }
    let mut age = 1u32;
    while let Some(until) = heap_until
        && heap.data.first().is_some_and(|t| t.key <= until)
    {
        let e = heap.pop().expect("non-empty");
        let i = e.index as usize;
        let value = e.height();
        let mut visit = |j: usize, out: &mut [u32], heap: &mut SkHeap| {
            if out[j] == 0 {
                age += 1;
                out[j] = out[i];
                heap.push(Item::new(f[j].max(value), age, j));
            }
        };
        if interior(i) {
            for &o in &offsets {
                visit((i as isize + o) as usize, out, &mut heap);
            }
        } else {
            for j in neighbours(w, h, i, c) {
                visit(j, out, &mut heap);
            }
        }
    }
    let mut rest = std::mem::take(&mut heap.data);
    if rest.is_empty() {
        return;
    }
    rest.sort_unstable_by_key(|e| e.key);
    let (rank, heights) = ranks(f);
    let mut queue = Buckets::new(heights.len(), f.len());
    for e in rest {
        let r = heights.binary_search(&((e.key >> 32) as u32)).expect("a height of the map");
        queue.push(e.index, r as u32);
    }
    while let Some((i, r)) = queue.pop() {
        let visit = |j: usize, out: &mut [u32], queue: &mut Buckets| {
            if out[j] == 0 {
                out[j] = out[i];
                queue.push(j as u32, rank[j].max(r));
            }
        };
        if interior(i) {
            for &o in &offsets {
                visit((i as isize + o) as usize, out, &mut queue);
            }
        } else {
            for j in neighbours(w, h, i, c) {
                visit(j, out, &mut queue);
            }
        }
    }
}

/// Each cell's rank among the map's distinct heights (in [`order_key`] order) and those heights' keys, ascending:
/// an LSD radix sort of (key, cell) in three passes of 11 bits.
fn ranks(f: &[f32]) -> (Vec<u32>, Vec<u32>) {
    let n = f.len();
    let mut a: Vec<u64> = f.iter().enumerate().map(|(i, v)| ((order_key(*v) as u64) << 32) | i as u64).collect();
    let mut b = vec![0u64; n];
    for shift in [32u32, 43, 54] {
        let mut start = vec![0usize; 2048];
        for x in &a {
            start[((x >> shift) & 2047) as usize] += 1;
        }
        let mut sum = 0;
        for s in start.iter_mut() {
            (*s, sum) = (sum, sum + *s);
        }
        for x in &a {
            let d = ((x >> shift) & 2047) as usize;
            b[start[d]] = *x;
            start[d] += 1;
        }
        std::mem::swap(&mut a, &mut b);
    }
    let mut rank = vec![0u32; n];
    let mut heights: Vec<u32> = Vec::new();
    for x in &a {
        let k = (x >> 32) as u32;
        if heights.last() != Some(&k) {
            heights.push(k);
        }
        rank[(x & 0xffff_ffff) as usize] = heights.len() as u32 - 1;
    }
    (rank, heights)
}

/// A monotone bucket queue over height ranks, first in first out within a bucket; each cell is queued at most once
/// (the flood labels a cell as it queues it), so one `next` link a cell chains the buckets.
struct Buckets {
    head: Vec<u32>,
    tail: Vec<u32>,
    next: Vec<u32>,
    current: usize,
}

impl Buckets {
    const NONE: u32 = u32::MAX;

    fn new(ranks: usize, cells: usize) -> Self {
        Buckets {
            head: vec![Self::NONE; ranks],
            tail: vec![Self::NONE; ranks],
            next: vec![Self::NONE; cells],
            current: 0,
        }
    }

    /// Queues `cell` at `rank`, never below the rank last popped.
    fn push(&mut self, cell: u32, rank: u32) {
        let r = rank as usize;
        debug_assert!(r >= self.current);
        self.next[cell as usize] = Self::NONE;
        if self.head[r] == Self::NONE {
            self.head[r] = cell;
        } else {
            self.next[self.tail[r] as usize] = cell;
        }
        self.tail[r] = cell;
    }

    /// The first cell of the lowest non-empty bucket, with its rank.
    fn pop(&mut self) -> Option<(usize, u32)> {
        while self.current < self.head.len() {
            let c = self.head[self.current];
            if c != Self::NONE {
                self.head[self.current] = self.next[c as usize];
                return Some((c as usize, self.current as u32));
            }
            self.current += 1;
        }
        None
    }
}

/// A heap entry: height and arrival order packed into one key (the height's order-preserving bits high, the age
/// low), so comparing two entries is one integer comparison, exactly scikit-image's (value, age) order.
#[derive(Clone, Copy, Debug)]
struct Item {
    key: u64,
    index: u32,
}

pub(crate) fn order_key(v: f32) -> u32 {
    let b = v.to_bits();
    if b & 0x8000_0000 != 0 { !b } else { b | 0x8000_0000 }
}

pub(crate) fn from_order_key(k: u32) -> f32 {
    f32::from_bits(if k & 0x8000_0000 != 0 { k & 0x7fff_ffff } else { !k })
}

impl Item {
    fn new(height: f32, age: u32, index: usize) -> Self {
        Self { key: ((order_key(height) as u64) << 32) | age as u64, index: index as u32 }
    }

    fn height(&self) -> f32 {
        from_order_key((self.key >> 32) as u32)
    }

    #[inline(always)]
    fn smaller(&self, o: &Item) -> bool {
        self.key < o.key
    }
}

/// scikit-image's watershed heap: push sifts up while strictly smaller than the parent; pop moves the last item to
/// the root and sifts down to the smaller child (left first).
#[derive(Default)]
struct SkHeap {
    data: Vec<Item>,
}

impl SkHeap {
    fn push(&mut self, item: Item) {
        let mut child = self.data.len();
        self.data.push(item);
        while child > 0 {
            let parent = child.div_ceil(2) - 1;
            if self.data[child].smaller(&self.data[parent]) {
                self.data.swap(parent, child);
                child = parent;
            } else {
                break;
            }
        }
    }

    fn pop(&mut self) -> Option<Item> {
        if self.data.is_empty() {
            return None;
        }
        let top = self.data[0];
        let last = self.data.pop().expect("non-empty");
        if self.data.is_empty() {
            return Some(top);
        }
        self.data[0] = last;
        let n = self.data.len();
        let mut i = 0;
        loop {
            let (l, r) = (2 * i + 1, 2 * i + 2);
            let mut smallest = i;
            if l < n {
                if self.data[l].smaller(&self.data[i]) {
                    smallest = l;
                }
                if r < n && self.data[r].smaller(&self.data[smallest]) {
                    smallest = r;
                }
            } else {
                break;
            }
            if smallest == i {
                break;
            }
            self.data.swap(i, smallest);
            i = smallest;
        }
        Some(top)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The flood on scikit-image's heap alone, as before the bucket queue.
    fn heap_only(map: &HeightMap, markers: &[u32], c: Connectivity) -> Vec<u32> {
        let mut out = markers.to_vec();
        if let Some(mask) = map.nodata() {
            out.iter_mut().zip(mask).filter(|(_, m)| **m).for_each(|(l, _)| *l = OUTSIDE);
        }
        flood(map.data(), &mut out, map.width(), map.height(), c, map.nodata().is_some(), Some(u64::MAX));
        out.iter().map(|l| if map.nodata().is_some() && *l == OUTSIDE { 0 } else { *l }).collect()
    }

    #[test]
    fn the_bucket_queue_floods_as_the_heap_does() {
        // Quantised noise full of ties (3, 20 or 1000 levels) and distinct heights, markers from the minima and sparse
        // random ones (many at one height, few labels), with and without nodata, on odd sizes, 1×N and N×1.
        let mut s = 12_345u64;
        let mut rnd = move || {
            s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            s >> 33
        };
        let (mut checked, mut without_queue, mut gave_up) = (0, 0, 0);
        for &(w, h) in &[(1, 1), (1, 37), (41, 1), (23, 17), (64, 48)] {
            for levels in [3u64, 20, 1000, 0] {
                let n = w * h;
                let data: Vec<f32> = (0..n)
                    .map(|i| if levels == 0 { ((i * 7919) % n) as f32 } else { (rnd() % levels) as f32 * 0.5 })
                    .collect();
                let nodata: Vec<bool> = (0..n).map(|_| rnd() % 7 == 0).collect();
                let plain = HeightMap::new(w, h, data, 1.0).unwrap();
                let holed = plain.clone().with_nodata(nodata).ok();
                for map in std::iter::once(plain).chain(holed) {
                    for c in [Connectivity::Four, Connectivity::Eight] {
                        let random: Vec<u32> =
                            (0..n).map(|_| if rnd() % 9 == 0 { (rnd() % 5 + 1) as u32 } else { 0 }).collect();
                        // One label per height: ties only within a label, so no heap at all.
                        let by_height: Vec<u32> = (0..n)
                            .map(|i| if rnd() % 6 == 0 { (map.data()[i] * 2.0) as u32 % 4 + 1 } else { 0 })
                            .collect();
                        // The minima's own path (no queue) as the heap from the minima, where it does not give up.
                        let minima = regional_minima(&map, c).1;
                        if minima.iter().any(|l| *l != 0) {
                            let want = heap_only(&map, &minima, c);
                            match from_minima::flood(&map, c) {
                                Some(fast) => {
                                    assert_eq!(fast, want, "{w}×{h}, {levels} levels, {c:?}, from the minima");
                                    without_queue += 1;
                                }
                                None => gave_up += 1,
                            }
                            assert_eq!(flood_watershed(&map, None, c).unwrap(), want);
                        }
                        for markers in [regional_minima(&map, c).1, random, by_height] {
                            let Ok(fast) = flood_watershed(&map, Some(&markers), c) else { continue };
                            assert_eq!(fast, heap_only(&map, &markers, c), "{w}×{h}, {levels} levels, {c:?}");
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert!(checked > 100, "{checked} floods compared");
        assert!(without_queue > 20, "{without_queue} floods from the minima without a queue, {gave_up} gave up");
        eprintln!("{without_queue} floods from the minima without a queue, {gave_up} gave up");
    }

    #[test]
    fn ties_between_markers_of_different_labels_keep_the_heaps_order() {
        // Three markers at height 0, pushed in raster order: the heap pops the first, then the last (moved to the
        // root), then the middle one, so the cell between the middle and the last marker goes to the last.
        let m = HeightMap::new(5, 1, vec![0.0, 9.0, 0.0, 9.0, 0.0], 1.0).unwrap();
        let got = flood_watershed(&m, Some(&[1, 0, 2, 0, 3]), Connectivity::Four).unwrap();
        assert_eq!(got, vec![1, 1, 2, 3, 3]);
        assert_eq!(got, heap_only(&m, &[1, 0, 2, 0, 3], Connectivity::Four));
    }

    #[test]
    fn a_marker_may_be_labelled_u32_max_without_nodata() {
        let m = HeightMap::new(3, 1, vec![0.0, 1.0, 0.5], 1.0).unwrap();
        let got = flood_watershed(&m, Some(&[u32::MAX, 0, 0]), Connectivity::Four).unwrap();
        assert_eq!(got, vec![u32::MAX; 3]);
    }

    /// Drainage as the plain per-cell loop it replaced: every neighbour by bounds tests, flats breadth first.
    fn drainage_reference(map: &HeightMap, rule: Drain, border_outlets: bool) -> Vec<u32> {
        let (w, h, f) = (map.width(), map.height(), map.data());
        let missing = |i: usize| map.nodata().is_some_and(|m| m[i]);
        let mut to: Vec<u32> = (0..(w * h) as u32).collect();
        let mut resolved: Vec<bool> = (0..w * h).map(missing).collect();
        let mut queue = VecDeque::new();
        for i in (0..w * h).filter(|&i| !missing(i)) {
            let (x, y) = ((i % w) as isize, (i / w) as isize);
            let (mut best, mut beside_nodata, mut beside_equal) = (None::<(f32, usize)>, false, false);
            for &(dx, dy) in &NEIGHBOURS {
                let (xx, yy) = (x + dx, y + dy);
                if xx < 0 || yy < 0 || xx >= w as isize || yy >= h as isize {
                    continue;
                }
                let j = yy as usize * w + xx as usize;
                if missing(j) {
                    beside_nodata = true;
                    continue;
                }
                if f[j] >= f[i] {
                    beside_equal |= f[j] == f[i];
                    continue;
                }
                let d = if dx != 0 && dy != 0 { std::f32::consts::SQRT_2 } else { 1.0 };
                let score = if rule == Drain::Lowest { f[j] } else { -(f[i] - f[j]) / d };
                if best.is_none_or(|b| score < b.0) {
                    best = Some((score, j));
                }
            }
            let border = x == 0 || y == 0 || x == w as isize - 1 || y == h as isize - 1;
            if let Some((_, j)) = best {
                to[i] = j as u32;
            }
            if best.is_some() || (border_outlets && (beside_nodata || border)) {
                resolved[i] = true;
                if beside_equal {
                    queue.push_back(i);
                }
            }
        }
        while let Some(i) = queue.pop_front() {
            for j in neighbours(w, h, i, Connectivity::Eight) {
                if !resolved[j] && f[j] == f[i] {
                    resolved[j] = true;
                    to[j] = i as u32;
                    queue.push_back(j);
                }
            }
        }
        to
    }

    #[test]
    fn the_fused_pass_drains_and_finds_minima_as_the_plain_loops() {
        // Quantised noise full of flats (3 or 20 levels), distinct heights and tiny differences near 0, with and
        // without nodata, on odd sizes, 1×N and N×1; both rules, with and without border outlets.
        let mut s = 99u64;
        let mut rnd = move || {
            s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            s >> 33
        };
        for &(w, h) in &[(1, 1), (1, 29), (31, 1), (2, 2), (23, 17), (64, 48)] {
            for levels in [3u64, 20, 0, 1] {
                let n = w * h;
                let data: Vec<f32> = (0..n)
                    .map(|i| match levels {
                        0 => ((i * 7919) % n) as f32,
                        1 => (rnd() % 5) as f32 * 1e-38,
                        l => (rnd() % l) as f32 * 0.5,
                    })
                    .collect();
                let nodata: Vec<bool> = (0..n).map(|_| rnd() % 7 == 0).collect();
                let plain = HeightMap::new(w, h, data, 1.0).unwrap();
                let holed = plain.clone().with_nodata(nodata).ok();
                for map in std::iter::once(plain).chain(holed) {
                    for rule in [Drain::Lowest, Drain::Steepest] {
                        for outlets in [false, true] {
                            let want = drainage_reference(&map, rule, outlets);
                            assert_eq!(drainage_to(&map, rule, outlets), want, "{w}×{h}, {levels}, {rule:?}");
                        }
                        let (labels, minima) = rain_watershed(&map, rule);
                        let (want_minima, want_labels) = regional_minima(&map, Connectivity::Eight);
                        assert_eq!(minima, want_minima, "{w}×{h}, {levels} levels");
                        // Every data cell carries its path's minimum.
                        let to = drainage_reference(&map, rule, false);
                        for (i, l) in labels.iter().enumerate() {
                            if map.nodata().is_some_and(|m| m[i]) {
                                assert_eq!(*l, 0);
                                continue;
                            }
                            let mut j = i;
                            while want_labels[j] == 0 {
                                j = to[j] as usize;
                            }
                            assert_eq!(*l, want_labels[j], "cell {i} of {w}×{h}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn two_valleys_split_at_the_ridge() {
        // Two pits at x = 1 and x = 5 with a ridge at x = 3, and a plateau at x = 6..7 draining west.
        let row = [3.0, 1.0, 2.0, 4.0, 2.0, 0.5, 2.0, 2.0];
        let data: Vec<f32> = (0..3).flat_map(|_| row).collect();
        let m = HeightMap::new(8, 3, data, 1.0).unwrap();
        let (minima, _) = regional_minima(&m, Connectivity::Eight);
        assert_eq!(minima.len(), 2);
        assert_eq!(minima[0].cells.len(), 3, "a 1-wide valley 3 rows long is one minimum");
        let (labels, _) = rain_watershed(&m, Drain::Lowest);
        assert_eq!(&labels[..8], &[1, 1, 1, labels[3], 2, 2, 2, 2]);
        let flood = flood_watershed(&m, None, Connectivity::Eight).unwrap();
        assert_eq!(flood[0], 1);
        assert_eq!(flood[7], 2);
        let lines = watershed_lines(&labels, 8);
        assert!(lines.iter().any(|l| *l));
        assert_eq!(watershed_lines(&labels, 0), vec![false; 24], "no grid, no line");
        assert_eq!(watershed_lines(&labels[..20], 8).len(), 20, "a partial row has no line");
        assert!(flood_watershed(&m, Some(&[0; 24]), Connectivity::Four).is_err());
    }
}
