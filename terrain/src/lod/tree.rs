//! The chunk quadtree: every node covers a square of cells, sampled every `step` cells (a leaf samples every cell),
//! with the largest vertical error its sampled surface makes against the full grid, itself or in its children.

use glam::Vec3;
use scenegraph::GeometryArray;

use crate::error::{Result, TerrainError};
use crate::grid::{ColorRamp, cell_triangles};
use crate::heightmap::HeightMap;

/// One node of the tree.
#[derive(Clone, Debug, PartialEq)]
pub struct ChunkNode {
    /// First vertex column and row it covers.
    pub x0: usize,
    /// First vertex row.
    pub y0: usize,
    /// Cells a side it covers (a power of two; clipped by the map's edge).
    pub cells: usize,
    /// Cells between its samples (1 for a leaf).
    pub step: usize,
    /// The largest vertical distance between its sampled surface and the full grid, over it and its descendants
    /// (so a parent's error is never below a child's).
    pub error: f32,
    /// Lowest and highest data height under it.
    pub min: f32,
    /// Highest data height under it.
    pub max: f32,
    /// Its four children (fewer where the map ends), by index.
    pub children: Vec<u32>,
    /// Its parent.
    pub parent: Option<u32>,
}

/// A quadtree of chunks over a height map (geomipmapping's levels on a tree, chosen per view by screen-space
/// error): the root covers the whole map sampled coarsely, each level halves the cells between samples, the leaves
/// sample every cell.
#[derive(Clone, Debug)]
pub struct ChunkTree {
    nodes: Vec<ChunkNode>,
    chunk: usize,
    width: usize,
    height: usize,
    cell: f32,
}

impl ChunkTree {
    /// The tree of `map` in chunks of `chunk` cells a side (a power of two, at least 2).
    pub fn new(map: &HeightMap, chunk: usize) -> Result<Self> {
        if chunk < 2 || !chunk.is_power_of_two() {
            return Err(TerrainError::InvalidParameter {
                name: "chunk",
                reason: format!("{chunk} cells is not a power of two of at least 2"),
            });
        }
        let (w, h) = (map.width(), map.height());
        if w < 2 || h < 2 {
            return Err(TerrainError::InvalidParameter { name: "map", reason: format!("a {w}×{h} map has no cell") });
        }
        let side = (w - 1).max(h - 1).next_power_of_two().max(chunk);
        let mut tree = ChunkTree { nodes: Vec::new(), chunk, width: w, height: h, cell: map.cell_size() };
        tree.build(map, 0, 0, side, None);
        Ok(tree)
    }

    /// Adds the node over (`x0`, `y0`) of `cells` cells and its subtree; returns its index.
    fn build(&mut self, map: &HeightMap, x0: usize, y0: usize, cells: usize, parent: Option<u32>) -> u32 {
        let id = self.nodes.len() as u32;
        let step = (cells / self.chunk).max(1);
        self.nodes.push(ChunkNode {
            x0,
            y0,
            cells,
            step,
            error: 0.0,
            min: f32::INFINITY,
            max: f32::NEG_INFINITY,
            children: Vec::new(),
            parent,
        });
        let (own, min, max) = self.own_error(map, id as usize);
        let mut error = own;
        let (mut lo, mut hi) = (min, max);
        if step > 1 {
            let half = cells / 2;
            for (dx, dy) in [(0, 0), (half, 0), (0, half), (half, half)] {
                let (cx, cy) = (x0 + dx, y0 + dy);
                if cx < self.width - 1 && cy < self.height - 1 {
                    let c = self.build(map, cx, cy, half, Some(id));
                    let child = &self.nodes[c as usize];
                    error = error.max(child.error);
                    (lo, hi) = (lo.min(child.min), hi.max(child.max));
                    self.nodes[id as usize].children.push(c);
                }
            }
        }
        let n = &mut self.nodes[id as usize];
        (n.error, n.min, n.max) = (error, lo, hi);
        id
    }

    /// The node's sample columns (or rows) from `start` over `cells` cells every `step`, clipped to `limit` (the
    /// last vertex index): the clipped edge is always a sample.
    fn samples(start: usize, cells: usize, step: usize, limit: usize) -> Vec<usize> {
        let end = (start + cells).min(limit);
        let mut s: Vec<usize> = (start..=end).step_by(step).collect();
        if *s.last().expect("start is a sample") != end {
            s.push(end);
        }
        s
    }

    fn sample_grid(&self, n: &ChunkNode) -> (Vec<usize>, Vec<usize>) {
        (Self::samples(n.x0, n.cells, n.step, self.width - 1), Self::samples(n.y0, n.cells, n.step, self.height - 1))
    }

    /// The largest |full − sampled| height over the node's own vertices, and their data height range.
    fn own_error(&self, map: &HeightMap, id: usize) -> (f32, f32, f32) {
        let n = &self.nodes[id];
        let (xs, ys) = self.sample_grid(n);
        let nodata = map.nodata();
        let bad = |x: usize, y: usize| nodata.is_some_and(|m| m[y * self.width + x]);
        let (mut error, mut lo, mut hi) = (0.0f32, f32::INFINITY, f32::NEG_INFINITY);
        for (j, pair_y) in ys.windows(2).enumerate() {
            for (i, pair_x) in xs.windows(2).enumerate() {
                let (ax, bx, ay, by) = (pair_x[0], pair_x[1], pair_y[0], pair_y[1]);
                let corner = [(ax, ay), (bx, ay), (ax, by), (bx, by)];
                if corner.iter().any(|&(x, y)| bad(x, y)) {
                    continue;
                }
                let corners = corner.map(|(x, y)| map.at(x, y));
                // Every full vertex of the sampled cell (its right and bottom edges belong to the next cells, except
                // at the node's end).
                let x_end = if i + 2 == xs.len() { bx } else { bx - 1 };
                let y_end = if j + 2 == ys.len() { by } else { by - 1 };
                for y in ay..=y_end {
                    for x in ax..=x_end {
                        if bad(x, y) {
                            continue;
                        }
                        let z = map.at(x, y);
                        (lo, hi) = (lo.min(z), hi.max(z));
                        if n.step == 1 {
                            continue;
                        }
                        let s = split_height(corners, (ax, bx, ay, by), x, y);
                        error = error.max((z - s).abs());
                    }
                }
            }
        }
        (error, lo, hi)
    }

    /// The nodes (index 0 is the root).
    pub fn nodes(&self) -> &[ChunkNode] {
        &self.nodes
    }

    /// Cells a side of a chunk.
    pub fn chunk(&self) -> usize {
        self.chunk
    }

    /// The nodes to draw for an eye at `eye` (the map's coordinates: x and z in map units, y height): the coarsest
    /// whose error, seen from the eye, stays within `max_pixels`, given `pixels_per_radian` (the viewport's width
    /// over 2 tan(½ horizontal field of view)). A node's vertical error is seen at its largest anywhere in its box
    /// (`e sin θ / d` radians, `θ` the view ray's angle from the vertical). Together they cover every cell once.
    pub fn select(&self, eye: Vec3, pixels_per_radian: f32, max_pixels: f32, out: &mut Vec<u32>) {
        out.clear();
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = vec![0u32];
        while let Some(id) = stack.pop() {
            let n = &self.nodes[id as usize];
            let enough = n.children.is_empty() || n.error * pixels_per_radian * self.reach(n, eye) <= max_pixels;
            if enough {
                out.push(id);
            } else {
                stack.extend(n.children.iter().rev());
            }
        }
    }

    /// [`select`](Self::select) for a parallel view: every node seen from the same distance, `pixels_per_unit`
    /// pixels a height unit.
    pub fn select_flat(&self, pixels_per_unit: f32, max_pixels: f32, out: &mut Vec<u32>) {
        out.clear();
        let mut stack = if self.nodes.is_empty() { vec![] } else { vec![0u32] };
        while let Some(id) = stack.pop() {
            let n = &self.nodes[id as usize];
            if n.children.is_empty() || n.error * pixels_per_unit <= max_pixels {
                out.push(id);
            } else {
                stack.extend(n.children.iter().rev());
            }
        }
    }

    /// The most a vertical height error of one unit anywhere in the node's box can span seen from `eye`, in
    /// radians: a vertical segment of length `e` at distance `d`, seen along a ray at angle `θ` from the vertical,
    /// spans `e sin θ / d` (a drop seen from straight above does not move on the screen). With `ρ` the horizontal
    /// and `Δy` the vertical distance of a point of the box from the eye, `sin θ / d = ρ / (ρ² + Δy²)`, which is
    /// largest at the box's smallest `Δy` and at `ρ = Δy` clamped to the box's range of `ρ` — an exact bound,
    /// never above `1 / distance`.
    fn reach(&self, n: &ChunkNode, eye: Vec3) -> f32 {
        let c = self.cell;
        let (x0, z0) = (n.x0 as f32 * c, n.y0 as f32 * c);
        let x1 = ((n.x0 + n.cells).min(self.width - 1)) as f32 * c;
        let z1 = ((n.y0 + n.cells).min(self.height - 1)) as f32 * c;
        let (lo, hi) = if n.min.is_finite() { (n.min, n.max) } else { (0.0, 0.0) };
        let dy = (lo - eye.y).max(eye.y - hi).max(0.0);
        let near = glam::Vec2::new((x0 - eye.x).max(eye.x - x1).max(0.0), (z0 - eye.z).max(eye.z - z1).max(0.0));
        let far =
            glam::Vec2::new((eye.x - x0).abs().max((x1 - eye.x).abs()), (eye.z - z0).abs().max((z1 - eye.z).abs()));
        let rho = dy.clamp(near.length(), far.length());
        let d2 = rho * rho + dy * dy;
        if d2 < 1e-12 { 1e6 } else { rho / d2 }
    }

    /// The node's geometry: its samples as an indexed triangle array on the grid's split, with the full grid's
    /// vertex normals and the ramp's colours (heights `lo..hi` spanning the ramp), and a skirt of `skirt` height
    /// units hanging from its edges inside the map, which hides the cracks beside coarser or finer neighbours.
    pub fn geometry(
        &self,
        map: &HeightMap,
        id: u32,
        ramp: &ColorRamp,
        lo: f32,
        hi: f32,
        skirt: f32,
    ) -> Result<GeometryArray> {
        let span = if hi > lo { hi - lo } else { 1.0 };
        self.geometry_with(map, id, &|_, _, z| ramp.at((z - lo) / span), lo, skirt)
    }

    /// [`geometry`](Self::geometry) with each vertex's colour from `color(x, y, height)` (basin colours, say);
    /// nodata vertices sit at `lo`.
    pub fn geometry_with(
        &self,
        map: &HeightMap,
        id: u32,
        color: &dyn Fn(usize, usize, f32) -> Vec3,
        lo: f32,
        skirt: f32,
    ) -> Result<GeometryArray> {
        self.geometry_mapped(map, id, color, lo, skirt, 0)
    }

    /// [`geometry_with`](Self::geometry_with) with texture coordinates onto the node's
    /// [`normal_map`](Self::normal_map) of `maps` texels a sample spacing (none for 0).
    pub fn geometry_mapped(
        &self,
        map: &HeightMap,
        id: u32,
        color: &dyn Fn(usize, usize, f32) -> Vec3,
        lo: f32,
        skirt: f32,
        maps: usize,
    ) -> Result<GeometryArray> {
        let n = self.node(id)?;
        let (xs, ys) = self.sample_grid(n);
        let (cols, rows) = (xs.len(), ys.len());
        let nodata = map.nodata();
        let w = self.width;
        let bad = |x: usize, y: usize| nodata.is_some_and(|m| m[y * w + x]);
        let c = self.cell;
        let (mut coords, mut normals, mut colors) = (Vec::new(), Vec::new(), Vec::new());
        let push =
            |coords: &mut Vec<f32>, normals: &mut Vec<f32>, colors: &mut Vec<f32>, x: usize, y: usize, dy: f32| {
                let z = if bad(x, y) { lo } else { map.at(x, y) };
                coords.extend_from_slice(&[x as f32 * c, z - dy, y as f32 * c]);
                normals.extend_from_slice(&vertex_normal(map, x, y).to_array());
                colors.extend_from_slice(&color(x, y, z).to_array());
            };
        for &y in &ys {
            for &x in &xs {
                push(&mut coords, &mut normals, &mut colors, x, y, 0.0);
            }
        }
        let mut indices = Vec::new();
        for j in 0..rows - 1 {
            for i in 0..cols - 1 {
                for t in cell_triangles(i, j, cols) {
                    let at = |k: u32| (xs[k as usize % cols], ys[k as usize / cols]);
                    if t.iter().any(|&k| {
                        let (x, y) = at(k);
                        bad(x, y)
                    }) {
                        continue;
                    }
                    indices.extend_from_slice(&t);
                }
            }
        }
        // Skirts on the edges that meet another chunk (not the map's own border), each walked so that its
        // triangles face out of the chunk (counter-clockwise seen from beside it): with back faces culled the skirt
        // that shows through a crack is the far chunk's, the one facing the eye.
        if skirt > 0.0 {
            let edges: [(bool, Vec<usize>); 4] = [
                (n.y0 > 0, (0..cols).collect()),
                (ys[rows - 1] < self.height - 1, (0..cols).rev().map(|i| (rows - 1) * cols + i).collect()),
                (n.x0 > 0, (0..rows).rev().map(|j| j * cols).collect()),
                (xs[cols - 1] < self.width - 1, (0..rows).map(|j| j * cols + cols - 1).collect()),
            ];
            for (inner, edge) in edges {
                if !inner {
                    continue;
                }
                let first = (coords.len() / 3) as u32;
                for &k in &edge {
                    push(&mut coords, &mut normals, &mut colors, xs[k % cols], ys[k / cols], skirt);
                }
                for (e, pair) in edge.windows(2).enumerate() {
                    let (a, b) = (pair[0] as u32, pair[1] as u32);
                    let (a2, b2) = (first + e as u32, first + e as u32 + 1);
                    let (xa, ya) = (xs[pair[0] % cols], ys[pair[0] / cols]);
                    let (xb, yb) = (xs[pair[1] % cols], ys[pair[1] / cols]);
                    if bad(xa, ya) || bad(xb, yb) {
                        continue;
                    }
                    indices.extend_from_slice(&[a, b, b2, a, b2, a2]);
                }
            }
        }
        if indices.is_empty() {
            return Err(TerrainError::InvalidParameter {
                name: "chunk",
                reason: "no triangle has data at all three corners".into(),
            });
        }
        let texels = if maps > 0 { Some(self.texels(n, maps)?) } else { None };
        let uv = texels.map(|t| {
            coords
                .chunks_exact(3)
                .flat_map(|p| {
                    let (x, y) = (p[0] / c - n.x0 as f32, p[2] / c - n.y0 as f32);
                    // Java3D's t grows upwards in the image: row 0 (the node's first row) is at the top.
                    let s = (x / t.spacing as f32 + 0.5) / t.columns as f32;
                    [s, 1.0 - (y / t.spacing as f32 + 0.5) / t.rows as f32]
                })
                .collect()
        });
        crate::mesh::indexed_triangles(coords, normals, colors, indices, uv, "chunk")
    }

    fn node(&self, id: u32) -> Result<&ChunkNode> {
        self.nodes
            .get(id as usize)
            .ok_or(TerrainError::InvalidParameter { name: "chunk", reason: format!("no node {id}") })
    }

    /// The texel grid of a node's normal map: every `max(1, step / maps)` cells from its first vertex, the last
    /// texel clamped to the map's edge. Refused past [`MAX_MAP_SIDE`] texels a side (`chunk × maps`).
    fn texels(&self, n: &ChunkNode, maps: usize) -> Result<Texels> {
        if self.chunk.checked_mul(maps).is_none_or(|side| side > MAX_MAP_SIDE) {
            return Err(TerrainError::InvalidParameter {
                name: "normal_maps",
                reason: format!("{maps} texels a sample of {}-cell chunks is over {MAX_MAP_SIDE} a side", self.chunk),
            });
        }
        let spacing = (n.step / maps.max(1)).max(1);
        let span = |start: usize, limit: usize| (n.cells.min(limit - start)).div_ceil(spacing) + 1;
        Ok(Texels { spacing, columns: span(n.x0, self.width - 1), rows: span(n.y0, self.height - 1) })
    }

    /// Node `id`'s normal map, `maps` texels a sample spacing (a node sampling every `s` cells is mapped every
    /// `max(1, s / maps)` cells of the full grid): the full grid's vertex normals in the map's coordinates
    /// (RGB = (n + 1) / 2), point-sampled at the texels' vertices, row 0 at the node's first row. With it a coarse
    /// chunk is lit per pixel as the full mesh is.
    pub fn normal_map(&self, map: &HeightMap, id: u32, maps: usize) -> Result<image::RgbaImage> {
        let n = self.node(id)?;
        let t = self.texels(n, maps)?;
        let (w, h) = (t.columns as u32, t.rows as u32);
        let at = |i: u32, j: u32| {
            ((n.x0 + i as usize * t.spacing).min(self.width - 1), (n.y0 + j as usize * t.spacing).min(self.height - 1))
        };
        let byte = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
        Ok(image::RgbaImage::from_fn(w, h, |i, j| {
            let (x, y) = at(i, j);
            let v = vertex_normal(map, x, y) * 0.5 + Vec3::splat(0.5);
            image::Rgba([byte(v.x), byte(v.y), byte(v.z), 255])
        }))
    }

    /// The heights the vertices of `geometry` (node `id`'s, as [`geometry`](Self::geometry) made it) take on the
    /// node's parent's sampled surface, skirts keeping their depth: what a chunk morphs to as the view nears the
    /// distance where its parent takes its place, so that a change of level does not pop. `None` for the root; a
    /// vertex whose parent cell touches nodata keeps its own height.
    pub fn parent_heights(&self, map: &HeightMap, id: u32, lo: f32, geometry: &GeometryArray) -> Option<Vec<f32>> {
        let n = self.nodes.get(id as usize)?;
        let parent = &self.nodes[n.parent? as usize];
        let (pxs, pys) = self.sample_grid(parent);
        let nodata = map.nodata();
        let w = self.width;
        let bad = |x: usize, y: usize| nodata.is_some_and(|m| m[y * w + x]);
        let own = |x: usize, y: usize| if bad(x, y) { lo } else { map.at(x, y) };
        // The parent's sample interval holding `v` (its samples number at least two).
        let interval = |s: &[usize], v: usize| {
            let k = s.partition_point(|&a| a <= v).saturating_sub(1).min(s.len() - 2);
            (s[k], s[k + 1])
        };
        let d = geometry.data();
        let c = self.cell;
        let heights = (0..geometry.vertex_count())
            .map(|i| {
                let p = d.coordinate(i);
                let (x, y) =
                    (((p.x / c).round() as usize).min(w - 1), ((p.z / c).round() as usize).min(self.height - 1));
                let ((ax, bx), (ay, by)) = (interval(&pxs, x), interval(&pys, y));
                if [(ax, ay), (bx, ay), (ax, by), (bx, by), (x, y)].iter().any(|&(x, y)| bad(x, y)) {
                    return p.y;
                }
                let corners = [map.at(ax, ay), map.at(bx, ay), map.at(ax, by), map.at(bx, by)];
                let surface = split_height(corners, (ax, bx, ay, by), x, y);
                // A skirt vertex hangs below its edge vertex: it keeps that depth.
                surface - (own(x, y) - p.y)
            })
            .collect();
        Some(heights)
    }

    /// The error of node `id`'s parent seen from `eye` (pixels, as [`select`](Self::select) measures it; for a
    /// parallel view, `eye` not finite and `pixels_per_radian` pixels a height unit); `None` for the root.
    pub fn parent_pixels(&self, id: u32, eye: Vec3, pixels_per_radian: f32) -> Option<f32> {
        let parent = &self.nodes[self.nodes.get(id as usize)?.parent? as usize];
        Some(if eye.is_finite() {
            parent.error * pixels_per_radian * self.reach(parent, eye)
        } else {
            parent.error * pixels_per_radian
        })
    }

    /// How deep a node's skirt hangs: its grandparent's error (the coarsest neighbour a view's selection puts beside
    /// it is rarely more than two levels up), at least its own and a hundredth of a cell.
    pub fn skirt(&self, id: u32) -> f32 {
        let mut n = &self.nodes[id as usize];
        let own = n.error;
        for _ in 0..2 {
            if let Some(p) = n.parent {
                n = &self.nodes[p as usize];
            }
        }
        n.error.max(own).max(0.01 * self.cell)
    }
}

/// The most cells × texels a sample a chunk's normal map may span a side (its texture then has at most 4097 texels
/// a side, below every adapter's 8192 limit).
pub const MAX_MAP_SIDE: usize = 4096;

/// Where a node's normal map samples the grid.
struct Texels {
    spacing: usize,
    columns: usize,
    rows: usize,
}

/// The height at vertex (`x`, `y`) of a sampled cell from (`ax`, `ay`) to (`bx`, `by`) with corner heights
/// `[h00, h10, h01, h11]`, on the grid's split: the diagonal from (ax, ay) to (bx, by), as `cell_triangles`.
fn split_height(
    [h00, h10, h01, h11]: [f32; 4],
    (ax, bx, ay, by): (usize, usize, usize, usize),
    x: usize,
    y: usize,
) -> f32 {
    let fx = (x - ax) as f32 / (bx - ax) as f32;
    let fz = (y - ay) as f32 / (by - ay) as f32;
    if fz >= fx { h00 * (1.0 - fz) + h01 * (fz - fx) + h11 * fx } else { h00 * (1.0 - fx) + h10 * (fx - fz) + h11 * fz }
}

/// The full grid's vertex normal at (`x`, `y`): the sum of the face normals of its triangles with data (as
/// [`terrain_geometry`](crate::mesh::terrain_geometry) makes it), normalized.
pub fn vertex_normal(map: &HeightMap, x: usize, y: usize) -> Vec3 {
    let (w, h) = (map.width(), map.height());
    let nodata = map.nodata();
    let me = (y * w + x) as u32;
    let mut n = Vec3::ZERO;
    for cy in y.saturating_sub(1)..=y.min(h - 2) {
        for cx in x.saturating_sub(1)..=x.min(w - 2) {
            for t in cell_triangles(cx, cy, w) {
                if !t.contains(&me) || nodata.is_some_and(|m| t.iter().any(|&i| m[i as usize])) {
                    continue;
                }
                let p = t.map(|i| crate::grid::vertex(map, i as usize % w, i as usize / w));
                n += (p[1] - p[0]).cross(p[2] - p[0]);
            }
        }
    }
    n.normalize_or(Vec3::Y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `reach` bounds `sin θ / d` over the node's box from above, and is attained: brute force over a dense
    /// sampling of the box from eyes above, beside, below and inside it.
    #[test]
    fn reach_is_the_largest_angle_a_unit_of_height_spans_over_the_box() {
        let map = crate::generate(&crate::FractalParams::new(5, 3)).unwrap();
        let tree = ChunkTree::new(&map, 8).unwrap();
        let mut seed = 7u64;
        let mut uniform = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        for n in tree.nodes().iter().step_by(5) {
            let (lo, hi) = (n.min, n.max);
            for _ in 0..8 {
                let eye = Vec3::new(
                    (uniform() * 60.0 - 14.0) * tree.cell,
                    lo + (uniform() * 3.0 - 1.0) * (hi - lo + 4.0),
                    (uniform() * 60.0 - 14.0) * tree.cell,
                );
                let bound = tree.reach(n, eye);
                let mut best = 0.0f32;
                let k = 24;
                for (i, j, l) in (0..=k).flat_map(|i| (0..=k).flat_map(move |j| (0..=k).map(move |l| (i, j, l)))) {
                    let t = |a: usize| a as f32 / k as f32;
                    let c = tree.cell;
                    let (x0, z0) = (n.x0 as f32 * c, n.y0 as f32 * c);
                    let x1 = (n.x0 + n.cells).min(tree.width - 1) as f32 * c;
                    let z1 = (n.y0 + n.cells).min(tree.height - 1) as f32 * c;
                    let p = Vec3::new(x0 + t(i) * (x1 - x0), lo + t(j) * (hi - lo), z0 + t(l) * (z1 - z0));
                    let v = p - eye;
                    let d = v.length();
                    if d > 1e-3 {
                        best = best.max(glam::Vec2::new(v.x, v.z).length() / (d * d));
                    }
                }
                assert!(best <= bound * 1.0001, "a point of the box sees {best}, above the bound {bound}");
                // Inside the box (or its column at its height range) points beside the eye span any angle.
                assert!(bound >= 1e6 || best >= bound * 0.9, "the bound {bound} is loose: the box's best is {best}");
            }
        }
    }
}
