//! Lake surfaces as triangles: each lake is flat at its level, over the part of every terrain triangle of its
//! basins that lies below the level, clipped exactly at the contour (every vertex at the level; the shoreline on
//! the terrain's own triangles).
//!
//! The triangles go into one by-reference coordinate array. Each tree of the lake hierarchy (a root and its
//! descendants) gets its own range the first time it holds water, twice what it needs then, so a change rewrites
//! only the ranges of the trees whose lakes changed; unused slots are degenerate. A tree that outgrows its range
//! moves to a new one, twice its new need, at the end (the old range collapsed): the array holds at most about
//! twice the triangles drawn, however large the map — sizing every tree for all it could ever flood took gigabytes
//! on a 8193² map. When the array is too short, [`LakeMesh::write`] says how long it must be (the caller makes a
//! longer one and writes again). The valid vertex count is the end of the last range handed out.

use std::ops::Range;

use terrain::HeightMap;
use terrain::facet::cell_facet;
use terrain::grid::cell_triangles;

use crate::lakes::Lakes;

/// The smallest range a tree is given, in vertices.
const MIN_RANGE: usize = 96;

/// The array is too short for a write: it must hold at least `needed` vertices.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Grow {
    /// The vertices the array must hold.
    pub needed: usize,
}

/// One tree's part of a write: its triangles, its range, and the range it left (when it moved).
struct Plan {
    root: usize,
    tris: Vec<[f32; 3]>,
    range: Range<usize>,
    moved: Option<Range<usize>>,
}

/// The layout of the lakes' triangles in one coordinate array.
#[derive(Clone, Debug)]
pub struct LakeMesh {
    width: usize,
    height: usize,
    /// Per node: its tree's root.
    root: Vec<u32>,
    /// Per root: its range once handed out, and the vertices written in it.
    range: Vec<Option<Range<usize>>>,
    used: Vec<usize>,
    /// The end of the last range handed out.
    end: usize,
    /// Per cell, the pass that last visited it (deduplicates the cells around flooded vertices).
    stamp: Vec<u32>,
    pass: u32,
}

impl LakeMesh {
    /// The layout for the lakes of `lakes` on `map` (no range handed out yet).
    pub fn new(map: &HeightMap, lakes: &Lakes) -> LakeMesh {
        let t = lakes.tree();
        let n = t.len();
        let mut root = vec![0u32; n];
        for k in (0..n).rev() {
            root[k] = match t.parent(k) {
                Some(p) => root[p],
                None => k as u32,
            };
        }
        let (w, h) = (map.width(), map.height());
        LakeMesh {
            width: w,
            height: h,
            root,
            range: vec![None; n],
            used: vec![0; n],
            end: 0,
            stamp: vec![0; (w - 1) * (h - 1)],
            pass: 0,
        }
    }

    /// The vertices drawn: the end of the last range handed out.
    pub fn valid_count(&self) -> usize {
        self.end
    }

    /// Calls `f` with each grid cell around vertex `v` not yet seen in this pass.
    fn around(&mut self, v: usize, mut f: impl FnMut(usize)) {
        let (x, z) = (v % self.width, v / self.width);
        let cw = self.width - 1;
        for cz in z.saturating_sub(1)..=z.min(self.height - 2) {
            for cx in x.saturating_sub(1)..=x.min(self.width - 2) {
                let c = cz * cw + cx;
                if self.stamp[c] != self.pass {
                    self.stamp[c] = self.pass;
                    f(c);
                }
            }
        }
    }

    /// Rewrites the trees of the lake nodes in `changed` into `coords` (3 floats a vertex). Returns the vertex
    /// range written (empty if none), or, changing nothing, [`Grow`] when `coords` is too short for the ranges
    /// the write needs: write again into a longer array holding the same first [`LakeMesh::valid_count`] vertices.
    pub fn write(
        &mut self,
        map: &HeightMap,
        lakes: &Lakes,
        changed: &[usize],
        coords: &mut [f32],
    ) -> Result<Range<usize>, Grow> {
        let mut roots: Vec<usize> = changed.iter().filter_map(|&n| self.root.get(n)).map(|&r| r as usize).collect();
        roots.sort_unstable();
        roots.dedup();
        // Plan: every tree's triangles and range (a tree that outgrew its range moves to the end).
        let mut end = self.end;
        let mut plans: Vec<Plan> = Vec::new();
        for r in roots {
            let mut tris = Vec::new();
            self.tree_triangles(map, lakes, r, &mut tris);
            let old = self.range[r].clone();
            let (range, moved) = match old {
                Some(range) if tris.len() <= range.len() => (range, None),
                None if tris.is_empty() => continue,
                old => {
                    let range = end..end + (2 * tris.len()).max(MIN_RANGE);
                    end = range.end;
                    (range, old)
                }
            };
            plans.push(Plan { root: r, tris, range, moved });
        }
        if 3 * end > coords.len() {
            return Err(Grow { needed: end });
        }
        self.end = end;
        let mut span: Option<Range<usize>> = None;
        let mut widen = |written: Range<usize>| {
            span = Some(match span.clone() {
                None => written,
                Some(s) => s.start.min(written.start)..s.end.max(written.end),
            });
        };
        for Plan { root: r, tris, range, moved } in plans {
            let fill = tris.first().copied().unwrap_or([0.0; 3]);
            let mut stale = self.used[r];
            if let Some(old) = moved {
                // The old range collapses onto a point of the new triangles.
                let o = &mut coords[3 * old.start..3 * (old.start + self.used[r])];
                o.chunks_exact_mut(3).for_each(|v| v.copy_from_slice(&fill));
                widen(old.start..old.start + self.used[r]);
                stale = 0;
            }
            self.range[r] = Some(range.clone());
            let n = tris.len();
            let out = &mut coords[3 * range.start..3 * range.end];
            out[..3 * n].copy_from_slice(tris.as_flattened());
            // Collapse what the last write left beyond the new end.
            let stale = stale.max(n);
            for k in n..stale {
                out[3 * k..3 * k + 3].copy_from_slice(&fill);
            }
            self.used[r] = n;
            widen(range.start..range.start + stale);
        }
        Ok(span.unwrap_or(0..0))
    }

    /// Collapses every range (after a reset); returns the range written.
    pub fn clear(&mut self, coords: &mut [f32]) -> Range<usize> {
        let end = self.end;
        coords[..3 * end].iter_mut().for_each(|c| *c = 0.0);
        self.used.iter_mut().for_each(|u| *u = 0);
        0..end
    }

    /// The surface triangles of every lake of root `r`'s tree.
    fn tree_triangles(&mut self, map: &HeightMap, lakes: &Lakes, r: usize, out: &mut Vec<[f32; 3]>) {
        let t = lakes.tree();
        let mut stack = vec![r];
        while let Some(n) = stack.pop() {
            let lake = lakes.lake(n);
            if lake.quanta > 0 && lakes.top(n) == n {
                self.lake_triangles(map, lakes, n, lake.level, out);
            } else if let Some(c) = t.children(n) {
                stack.extend(c);
            }
        }
    }

    /// The triangles of lake node `n` at `level`.
    fn lake_triangles(&mut self, map: &HeightMap, lakes: &Lakes, n: usize, level: f32, out: &mut Vec<[f32; 3]>) {
        self.pass += 1;
        let mut vertices: Vec<u32> = Vec::new();
        lakes.for_each_flooded(n, |v| vertices.push(v));
        let mut cells: Vec<usize> = Vec::new();
        for v in vertices {
            self.around(v as usize, |c| cells.push(c));
        }
        let (w, cw) = (self.width, self.width - 1);
        let c = map.cell_size();
        let d = map.data();
        for cell in cells {
            let (cx, cz) = (cell % cw, cell / cw);
            for (which, tri) in cell_triangles(cx, cz, w).into_iter().enumerate() {
                if cell_facet(map, cx, cz, which as u8).is_none() {
                    continue; // touches nodata: not part of the map
                }
                let p = tri.map(|v| {
                    let v = v as usize;
                    [(v % w) as f32 * c, d[v], (v / w) as f32 * c]
                });
                clip_below(p, level, out);
            }
        }
    }
}

/// Appends the part of triangle `p` below `level`, flattened to the level, as triangles (same winding).
fn clip_below(p: [[f32; 3]; 3], level: f32, out: &mut Vec<[f32; 3]>) {
    let below = p.map(|v| v[1] < level);
    if !below.iter().any(|b| *b) {
        return;
    }
    let mut poly: Vec<[f32; 3]> = Vec::with_capacity(4);
    for k in 0..3 {
        let (a, b) = (p[k], p[(k + 1) % 3]);
        if below[k] {
            poly.push([a[0], level, a[2]]);
        }
        if below[k] != below[(k + 1) % 3] {
            // The contour crosses this edge where the height equals the level.
            let t = ((level - a[1]) / (b[1] - a[1])).clamp(0.0, 1.0);
            poly.push([a[0] + (b[0] - a[0]) * t, level, a[2] + (b[2] - a[2]) * t]);
        }
    }
    for k in 1..poly.len() - 1 {
        out.extend([poly[0], poly[k], poly[k + 1]]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;
    use terrain::lakes::LakeTree;

    #[test]
    fn a_lake_is_flat_at_its_level_and_inside_its_triangles() {
        let data = (0..21 * 21).map(|i: i32| ((i % 21 - 10).abs().max((i / 21 - 10).abs())) as f32).collect();
        let map = HeightMap::new(21, 21, data, 1.0).unwrap();
        let mut lakes = Lakes::new(Arc::new(LakeTree::new(&map)), 1.0 / 64.0);
        lakes.pour(0, 22 * 64 + 32); // 22.5 m³: level 2.5
        let changed = lakes.refresh();
        let mut mesh = LakeMesh::new(&map, &lakes);
        let mut coords = vec![f32::NAN; 3 * 4];
        let Err(Grow { needed }) = mesh.write(&map, &lakes, &changed, &mut coords) else {
            panic!("four vertices cannot hold a lake")
        };
        assert_eq!(mesh.valid_count(), 0, "a write that cannot fit changes nothing");
        coords = vec![f32::NAN; 3 * needed];
        let written = mesh.write(&map, &lakes, &changed, &mut coords).unwrap();
        assert_eq!(written.start, 0);
        let n = mesh.valid_count();
        assert!(written.end <= n && n <= needed);
        let tris: Vec<[f32; 3]> = coords[..3 * written.end].chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
        let mut area = 0.0;
        for t in tris.chunks(3) {
            for v in t {
                assert_eq!(v[1], 2.5, "every vertex at the level");
                // On the terrain where it is at or below the level.
                let ground = terrain::grid::height_at(&map, v[0], v[2]).unwrap();
                assert!(ground <= 2.5 + 1e-5, "{v:?} over ground {ground}");
            }
            let (a, b, c) = (glam::Vec3::from(t[0]), glam::Vec3::from(t[1]), glam::Vec3::from(t[2]));
            let cross = (b - a).cross(c - a);
            assert!(cross.y >= -1e-6, "faces up");
            area += cross.y as f64 / 2.0;
        }
        // The area where the triangulated terrain is below 2.5 (about the L∞ pyramid's 5 × 5 m square), sampled.
        let k = 1200;
        let step = 12.0 / k as f32;
        let mut inside = 0;
        for i in 0..k {
            for j in 0..k {
                let (x, z) = (4.0 + (i as f32 + 0.5) * step, 4.0 + (j as f32 + 0.5) * step);
                inside += (terrain::grid::height_at(&map, x, z).unwrap() < 2.5) as u32;
            }
        }
        let sampled = inside as f64 * (step * step) as f64;
        assert!((area - sampled).abs() < 0.05, "area {area}, sampled {sampled}");
        // Rising a little rewrites the same range; the stale tail collapses.
        lakes.pour(0, 64);
        let changed = lakes.refresh();
        let again = mesh.write(&map, &lakes, &changed, &mut coords).unwrap();
        assert_eq!(again.start, 0);
        assert_eq!(mesh.valid_count(), n, "the tree keeps its range");
        // Rising far moves the tree to a new, longer range at the end; the old one collapses to a point.
        let before = written.end;
        lakes.pour(0, 200 * 64);
        let changed = lakes.refresh();
        let needed = match mesh.write(&map, &lakes, &changed, &mut coords) {
            Err(Grow { needed }) => needed,
            Ok(_) => panic!("the risen lake needs more room"),
        };
        let mut longer = coords.clone();
        longer.resize(3 * needed, 0.0);
        let moved = mesh.write(&map, &lakes, &changed, &mut longer).unwrap();
        assert_eq!(moved.start, 0, "the old range is rewritten (collapsed)");
        let p = longer[..3].to_vec();
        assert!(longer[..3 * before].chunks(3).all(|v| v == p), "collapsed onto one point");
        // The new range starts where the old layout ended, flat at the new level.
        let level = lakes.lake(0).level;
        assert!(moved.end > n && longer[3 * n..3 * moved.end].chunks(3).all(|v| v[1] == level));
        assert!(mesh.valid_count() <= n + 2 * (moved.end - n), "twice the need at most");
    }
}
