//! Regional minima, the thesis's watershed by rain simulation (arrowing), watershed lines, and Meyer's flooding
//! watershed (equal to `skimage.segmentation.watershed`).

use std::collections::VecDeque;

use crate::error::{Result, TerrainError};
use crate::heightmap::HeightMap;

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
    let (w, h, f) = (map.width(), map.height(), map.data());
    let nodata = map.nodata();
    let mut seen = nodata.map_or_else(|| vec![false; w * h], <[bool]>::to_vec);
    let mut labels = vec![0u32; w * h];
    let mut minima = Vec::new();
    for start in 0..w * h {
        if seen[start] {
            continue;
        }
        // Flood the flat region of `start`, noting whether any neighbour is lower.
        let v = f[start];
        let mut region = vec![start];
        let mut queue = VecDeque::from([start]);
        seen[start] = true;
        let mut minimum = true;
        while let Some(i) = queue.pop_front() {
            for j in neighbours(w, h, i, c) {
                if nodata.is_some_and(|m| m[j]) {
                    continue;
                }
                if f[j] < v {
                    minimum = false;
                } else if f[j] == v && !seen[j] {
                    seen[j] = true;
                    region.push(j);
                    queue.push_back(j);
                }
            }
        }
        if minimum {
            region.sort_unstable();
            let k = minima.len() as u32 + 1;
            for &i in &region {
                labels[i] = k;
            }
            minima.push(Minimum { height: v, cells: region.iter().map(|i| (i % w, i / w)).collect() });
        }
    }
    (minima, labels)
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
    drainage_to(map, rule, false)
}

/// [`drainage`], optionally with the map's border as an outlet: border cells with no lower neighbour drain off the
/// map (they point to themselves) and the flats around them drain towards them. Nodata cells are outside the map:
/// they point to themselves, no cell drains into one, and with border outlets a data cell with a nodata neighbour
/// (8-connected) is a border cell (as [`crate::depressions::fill_depressions`] treats it).
pub(crate) fn drainage_to(map: &HeightMap, rule: Drain, border_outlets: bool) -> Vec<usize> {
    let (w, h, f) = (map.width(), map.height(), map.data());
    let nodata = map.nodata();
    let missing = |i: usize| nodata.is_some_and(|m| m[i]);
    let mut to: Vec<usize> = (0..w * h).collect();
    // Nodata cells are resolved from the start (to themselves) and never enter the queue.
    let mut resolved = nodata.map_or_else(|| vec![false; w * h], <[bool]>::to_vec);
    let mut queue = VecDeque::new();
    for i in 0..w * h {
        if missing(i) {
            continue;
        }
        let (x, y) = ((i % w) as isize, (i / w) as isize);
        let mut best: Option<(f32, usize)> = None;
        let mut beside_nodata = false;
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
                continue;
            }
            let score = match rule {
                Drain::Lowest => f[j],
                Drain::Steepest => -(f[i] - f[j]) / if dx != 0 && dy != 0 { std::f32::consts::SQRT_2 } else { 1.0 },
            };
            if best.is_none_or(|b| score < b.0) {
                best = Some((score, j));
            }
        }
        if let Some((_, j)) = best {
            to[i] = j;
            resolved[i] = true;
            queue.push_back(i);
        } else if border_outlets && (beside_nodata || x == 0 || y == 0 || x == w as isize - 1 || y == h as isize - 1) {
            resolved[i] = true;
            queue.push_back(i);
        }
    }
    // Flats: breadth first from resolved cells into equal-height unresolved neighbours.
    while let Some(i) = queue.pop_front() {
        for j in neighbours(w, h, i, Connectivity::Eight) {
            if !resolved[j] && f[j] == f[i] {
                resolved[j] = true;
                to[j] = i;
                queue.push_back(j);
            }
        }
    }
    to
}

/// The watershed by rain simulation: every cell gets the label (1-based) of the regional minimum (8-connected) its
/// rain reaches by following [`drainage`]; nodata cells get 0 (every data cell reaches a minimum of data cells).
/// Returns the labels and the minima.
pub fn rain_watershed(map: &HeightMap, rule: Drain) -> (Vec<u32>, Vec<Minimum>) {
    let (minima, min_labels) = regional_minima(map, Connectivity::Eight);
    let to = drainage(map, rule);
    let n = to.len();
    let nodata = map.nodata();
    let mut label = min_labels.clone();
    let mut path = Vec::new();
    for start in 0..n {
        if nodata.is_some_and(|m| m[start]) {
            continue;
        }
        let mut i = start;
        while label[i] == 0 {
            path.push(i);
            i = to[i];
            if path.len() > n {
                break; // cannot happen: drainage strictly descends or crosses a flat towards its outlet
            }
        }
        let l = label[i];
        for p in path.drain(..) {
            label[p] = l;
        }
    }
    (label, minima)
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
/// reached. Without markers, the regional minima of the same connectivity are the markers. The queue is the same
/// binary heap as scikit-image's (same sift rules), so even ties between markers resolve identically.
///
/// Nodata cells are outside the map, as scikit-image's `mask=valid`: markers on them are dropped, the flood never
/// enters them, and they keep label 0 (as do data cells that no marker reaches through data cells). Markers all on
/// nodata are refused like no marker. Without markers, the minima are [`regional_minima`]'s, which ignore nodata
/// heights (scikit-image's own default markers would compare data cells with the heights nodata cells hold).
pub fn flood_watershed(map: &HeightMap, markers: Option<&[u32]>, c: Connectivity) -> Result<Vec<u32>> {
    let (w, h, f) = (map.width(), map.height(), map.data());
    let mut out = match markers {
        Some(m) if m.len() == w * h => m.to_vec(),
        Some(m) => return Err(TerrainError::SizeMismatch { len: m.len(), width: w, height: h }),
        None => regional_minima(map, c).1,
    };
    // Nodata cells are marked taken for the flood (label u32::MAX, reserved on a map with nodata), cleared to 0 at
    // the end: the flood's inner loop stays as without nodata.
    const OUTSIDE: u32 = u32::MAX;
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
    let mut heap = SkHeap::default();
    for (i, l) in out.iter().enumerate() {
        if *l != 0 {
            heap.push(Item::new(f[i], 0, i));
        }
    }
    if let Some(mask) = nodata {
        for (l, m) in out.iter_mut().zip(mask) {
            if *m {
                *l = OUTSIDE;
            }
        }
    }
    let offsets: Vec<isize> = c.offsets().iter().map(|&(dx, dy)| dy * w as isize + dx).collect();
    let mut age = 1u32;
    while let Some(e) = heap.pop() {
        let i = e.index as usize;
        let (x, y) = (i % w, i / w);
        let value = e.height();
        let mut visit = |j: usize, out: &mut Vec<u32>, heap: &mut SkHeap| {
            if out[j] == 0 {
                age += 1;
                out[j] = out[i];
                heap.push(Item::new(f[j].max(value), age, j));
            }
        };
        if x > 0 && y > 0 && x + 1 < w && y + 1 < h {
            for &o in &offsets {
                visit((i as isize + o) as usize, &mut out, &mut heap);
            }
        } else {
            for j in neighbours(w, h, i, c) {
                visit(j, &mut out, &mut heap);
            }
        }
    }
    if nodata.is_some() {
        for l in out.iter_mut().filter(|l| **l == OUTSIDE) {
            *l = 0;
        }
    }
    Ok(out)
}

/// A heap entry: height and arrival order packed into one key (the height's order-preserving bits high, the age
/// low), so comparing two entries is one integer comparison, exactly scikit-image's (value, age) order.
#[derive(Clone, Copy, Debug)]
struct Item {
    key: u64,
    index: u32,
}

fn order_key(v: f32) -> u32 {
    let b = v.to_bits();
    if b & 0x8000_0000 != 0 { !b } else { b | 0x8000_0000 }
}

fn from_order_key(k: u32) -> f32 {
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
