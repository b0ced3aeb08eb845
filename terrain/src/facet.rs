//! Lean per-triangle lookups on the grid's one split ([`crate::grid`]), for simulations that query the surface
//! millions of times a step: the triangle under a point with its height and raw gradient (no trig, no square root),
//! and the first contact of a segment with the surface. Nodata is outside the map: a triangle touching a nodata
//! vertex does not exist here.
//!
//! Triangles are numbered `2 · (row · (width − 1) + column) + which`, `which` as in [`crate::grid`]: 0 for the half
//! where the fraction along z is at least the one along x, 1 for the other.

use glam::Vec3;

use crate::heightmap::HeightMap;

/// One triangle of the grid: its cell, which half, and its plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Facet {
    /// Cell column.
    pub cx: usize,
    /// Cell row.
    pub cz: usize,
    /// Which half of the cell (0: fraction along z ≥ fraction along x; 1: the other).
    pub which: u8,
    /// Height of the cell's corner (cx, cz).
    pub h00: f32,
    /// `∂h/∂x` on the triangle (world units; the tangent of the slope along x).
    pub gx: f32,
    /// `∂h/∂z` on the triangle.
    pub gz: f32,
}

impl Facet {
    /// The triangle's number (see the module docs).
    #[inline]
    pub fn id(&self, map: &HeightMap) -> u32 {
        (2 * (self.cz * (map.width() - 1) + self.cx) + self.which as usize) as u32
    }

    /// The plane's height at world (`x`, `z`) (anywhere: the plane extended beyond the triangle).
    #[inline]
    pub fn height(&self, map: &HeightMap, x: f32, z: f32) -> f32 {
        let c = map.cell_size();
        self.h00 + self.gx * (x - self.cx as f32 * c) + self.gz * (z - self.cz as f32 * c)
    }

    /// The upward normal, not normalised: `(−∂h/∂x, 1, −∂h/∂z)`.
    #[inline]
    pub fn normal(&self) -> Vec3 {
        Vec3::new(-self.gx, 1.0, -self.gz)
    }
}

/// Triangle `id` (see the module docs), or `None` when it does not exist or touches a nodata vertex.
#[inline]
pub fn facet(map: &HeightMap, id: u32) -> Option<Facet> {
    let (w, h) = (map.width(), map.height());
    if w < 2 || h < 2 {
        return None;
    }
    let cell = id as usize / 2;
    let (cx, cz) = (cell % (w - 1), cell / (w - 1));
    if cz >= h - 1 {
        return None;
    }
    cell_facet(map, cx, cz, (id & 1) as u8)
}

/// Triangle `which` of cell (`cx`, `cz`), or `None` when it touches a nodata vertex (the cell must be inside).
#[inline(always)]
pub fn cell_facet(map: &HeightMap, cx: usize, cz: usize, which: u8) -> Option<Facet> {
    let w = map.width();
    let d = map.data();
    let i = cz * w + cx;
    let (h00, h10, h01, h11) = (d[i], d[i + 1], d[i + w], d[i + w + 1]);
    if let Some(mask) = map.nodata() {
        let third = if which == 0 { i + w } else { i + 1 };
        if mask[i] || mask[i + w + 1] || mask[third] {
            return None;
        }
    }
    let c = map.cell_size();
    let (ax, az) = if which == 0 { (h11 - h01, h01 - h00) } else { (h10 - h00, h11 - h10) };
    Some(Facet { cx, cz, which, h00, gx: ax / c, gz: az / c })
}

/// Where world (`x`, `z`) falls: the cell and half, with the cell clamped so that the far borders belong to the
/// last cells; `None` outside the grid (or for a grid without cells).
#[inline]
pub fn locate(map: &HeightMap, x: f32, z: f32) -> Option<(usize, usize, u8)> {
    let c = map.cell_size();
    let (gx, gz) = (x / c, z / c);
    let (w, h) = (map.width(), map.height());
    if w < 2 || h < 2 || !(gx >= 0.0 && gz >= 0.0 && gx <= (w - 1) as f32 && gz <= (h - 1) as f32) {
        return None;
    }
    let cx = (gx as usize).min(w - 2);
    let cz = (gz as usize).min(h - 2);
    let which = if gz - cz as f32 >= gx - cx as f32 { 0 } else { 1 };
    Some((cx, cz, which))
}

/// The triangle under world (`x`, `z`): `None` outside the map or over a triangle touching nodata. Agrees with
/// [`crate::grid::surface_at`] (same split, same height) where there is data.
///
/// ```
/// use terrain::{HeightMap, facet::facet_at};
/// let m = HeightMap::new(3, 3, vec![0.0, 1.0, 2.0, 0.0, 1.0, 2.0, 0.0, 1.0, 2.0], 1.0).unwrap();
/// let f = facet_at(&m, 0.25, 1.5).unwrap();
/// assert_eq!((f.gx, f.gz), (1.0, 0.0));
/// assert!((f.height(&m, 0.25, 1.5) - 0.25).abs() < 1e-6);
/// ```
#[inline]
pub fn facet_at(map: &HeightMap, x: f32, z: f32) -> Option<Facet> {
    let (cx, cz, which) = locate(map, x, z)?;
    cell_facet(map, cx, cz, which)
}

/// The highest height over square tiles of cells: a segment above its tiles' heights cannot meet the surface, so a
/// falling particle far above the ground is answered without reading the height map. Tiles touching nodata count
/// as infinitely high (a segment over them must be walked: it may leave the map there).
#[derive(Clone, Debug)]
pub struct Skyline {
    inv_tile: f32,
    extent: [f32; 2],
    columns: usize,
    rows: usize,
    /// The last tile's column and row, as floats (what the lanes clamp to).
    last: [f32; 2],
    max: Vec<f32>,
    /// The highest tile (infinite when a tile is NaN or touches nodata): a segment above it clears at once.
    top: f32,
}

impl Skyline {
    /// The skyline of `map` over tiles of `cells` × `cells` cells (at least 1).
    pub fn new(map: &HeightMap, cells: usize) -> Skyline {
        let cells = cells.max(1);
        let (w, h) = (map.width(), map.height());
        let columns = (w.saturating_sub(1)).div_ceil(cells).max(1);
        let rows = (h.saturating_sub(1)).div_ceil(cells).max(1);
        let mut max = vec![f32::NEG_INFINITY; columns * rows];
        let mask = map.nodata();
        for y in 0..h {
            for x in 0..w {
                let v = if mask.is_some_and(|m| m[y * w + x]) { f32::INFINITY } else { map.at(x, y) };
                // A vertex on a tile border belongs to the tiles on both sides.
                for ty in [y.saturating_sub(1) / cells, (y / cells).min(rows - 1)] {
                    for tx in [x.saturating_sub(1) / cells, (x / cells).min(columns - 1)] {
                        let m = &mut max[ty * columns + tx];
                        *m = m.max(v);
                    }
                }
            }
        }
        let c = map.cell_size();
        let extent = [c * w.saturating_sub(1) as f32, c * h.saturating_sub(1) as f32];
        let last = [(columns - 1) as f32, (rows - 1) as f32];
        let top =
            max.iter().try_fold(f32::NEG_INFINITY, |t, &m| (!m.is_nan()).then(|| t.max(m))).unwrap_or(f32::INFINITY);
        Skyline { inv_tile: 1.0 / (cells as f32 * c), extent, columns, rows, last, max, top }
    }

    /// Whether the segment `p0 → p1` stays above every tile its horizontal bounding box touches (and so cannot
    /// meet the surface); `false` when unsure, or when an end is off the grid.
    #[inline]
    pub fn clears(&self, p0: Vec3, p1: Vec3) -> bool {
        let inside = |p: Vec3| p.x >= 0.0 && p.z >= 0.0 && p.x <= self.extent[0] && p.z <= self.extent[1];
        if !(inside(p0) && inside(p1)) {
            return false;
        }
        let low = p0.y.min(p1.y);
        if low > self.top {
            return true;
        }
        // Both ends are inside (non-negative), so truncation is the floor.
        let cell = |v: f32, n: usize| ((v * self.inv_tile) as usize).min(n - 1);
        let (ax, bx) = (cell(p0.x.min(p1.x), self.columns), cell(p0.x.max(p1.x), self.columns));
        let (az, bz) = (cell(p0.z.min(p1.z), self.rows), cell(p0.z.max(p1.z), self.rows));
        if (bx.saturating_sub(ax) + 1) * (bz.saturating_sub(az) + 1) > 16 {
            return false;
        }
        (az..=bz).all(|z| (ax..=bx).all(|x| low > self.max[z * self.columns + x]))
    }

    /// [`Skyline::clears`] for eight segments at once, their ends given as coordinate lanes (`[x, y, z]`, lane `k`
    /// segment `k`): the answers as bits (bit `k` set: segment `k` clears), the same as one at a time. Where a
    /// segment's box lies in one tile (a falling drop's step, nearly always) it is answered in SIMD lanes, the
    /// others by [`Skyline::clears`].
    ///
    /// ```
    /// use terrain::{HeightMap, facet::Skyline};
    /// let sky = Skyline::new(&HeightMap::flat(33, 33, 1.0).unwrap(), 8);
    /// let x = [1.0, 20.0, 40.0, 5.0, 1.0, 1.0, 1.0, 1.0];
    /// let p0 = [x, [5.0, 0.5, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0], [1.0, 3.0, 3.0, 9.0, 1.0, 1.0, 1.0, 1.0]];
    /// let mut p1 = p0;
    /// p1[1] = [4.0; 8];
    /// p1[0][3] = 15.0;
    /// p1[2][3] = 19.0;
    /// assert_eq!(sky.clears_lanes(p0, p1), 0b1111_1001);
    /// ```
    #[inline]
    pub fn clears_lanes(&self, p0: [[f32; 8]; 3], p1: [[f32; 8]; 3]) -> u32 {
        self.clears_x8(p0.map(wide::f32x8::from), p1.map(wide::f32x8::from))
    }

    /// [`Skyline::clears_lanes`] on SIMD lanes.
    #[inline]
    pub fn clears_x8(&self, p0: [wide::f32x8; 3], p1: [wide::f32x8; 3]) -> u32 {
        use wide::f32x8;
        let ([x0, y0, z0], [x1, y1, z1]) = (p0, p1);
        let zero = f32x8::ZERO;
        let (ex, ez) = (f32x8::splat(self.extent[0]), f32x8::splat(self.extent[1]));
        let inside = |x: f32x8, z: f32x8| x.simd_ge(zero) & z.simd_ge(zero) & x.simd_le(ex) & z.simd_le(ez);
        let both_inside = (inside(x0, z0) & inside(x1, z1)).to_bitmask();
        let low = y0.min(y1);
        let above_all = low.simd_gt(f32x8::splat(self.top)).to_bitmask() & both_inside;
        if above_all == 0xff {
            // Every lane above the highest tile: no tile read.
            return above_all;
        }
        let inv = f32x8::splat(self.inv_tile);
        // Inside the map the coordinates are finite and the products non-negative, so clamping to the last tile
        // and truncating is the scalar cast and clamp; other lanes' tiles are not read.
        let (last_x, last_z) = (f32x8::splat(self.last[0]), f32x8::splat(self.last[1]));
        let tile = |v: f32x8, last: f32x8| (v * inv).fast_min(last).fast_trunc_int();
        let (ax, bx) = (tile(x0.fast_min(x1), last_x), tile(x0.fast_max(x1), last_x));
        let (az, bz) = (tile(z0.fast_min(z1), last_z), tile(z0.fast_max(z1), last_z));
        let one_tile = (ax.simd_eq(bx) & az.simd_eq(bz)).to_bitmask();
        let single = both_inside & one_tile;
        let (ax, az) = (ax.to_array(), az.to_array());
        if single == 0xff {
            // Every lane in one tile inside the map (a falling drop's step, nearly always): one compare.
            let max = f32x8::from(std::array::from_fn::<f32, 8, _>(|k| {
                self.max[az[k] as usize * self.columns + ax[k] as usize]
            }));
            return low.simd_gt(max).to_bitmask();
        }
        let low = low.to_array();
        let (p0, p1) = (p0.map(|l| l.to_array()), p1.map(|l| l.to_array()));
        let mut clear = 0;
        for k in 0..8 {
            let yes = if above_all >> k & 1 == 1 {
                true
            } else if single >> k & 1 == 1 {
                low[k] > self.max[az[k] as usize * self.columns + ax[k] as usize]
            } else {
                let end = |p: &[[f32; 8]; 3]| Vec3::new(p[0][k], p[1][k], p[2][k]);
                self.clears(end(&p0), end(&p1))
            };
            clear |= (yes as u32) << k;
        }
        clear
    }
}

/// What a segment meets first.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SegmentContact {
    /// It reaches the surface at parameter `t` (0 at the start, 1 at the end), at `point`, on `facet`.
    Hit {
        /// The segment parameter of the contact.
        t: f32,
        /// The contact point, on the surface.
        point: Vec3,
        /// The triangle met.
        facet: Facet,
    },
    /// Its horizontal projection leaves the map (the border, or a triangle touching nodata) at parameter `t`
    /// before it meets the surface.
    Leaves {
        /// The segment parameter where it leaves.
        t: f32,
    },
    /// It stays above the surface and over the map.
    Clear,
}

/// The first contact of the segment `p0 → p1` with the surface, walking only the triangles its horizontal
/// projection crosses. A segment that starts at or below the surface meets it at `t = 0` (at the surface point
/// under `p0`). Exact on the shared split: over vertices, edges and diagonals there is no gap, and a segment
/// cannot pass through a ridge between two steps.
///
/// ```
/// use glam::Vec3;
/// use terrain::{HeightMap, facet::{segment_contact, SegmentContact}};
/// let m = HeightMap::flat(5, 5, 1.0).unwrap();
/// // Straight down over a vertex.
/// match segment_contact(&m, Vec3::new(2.0, 3.0, 2.0), Vec3::new(2.0, -1.0, 2.0)) {
///     SegmentContact::Hit { t, point, .. } => { assert_eq!(t, 0.5); assert_eq!(point, Vec3::new(2.0, 1.0, 2.0)); }
///     other => panic!("{other:?}"),
/// }
/// ```
pub fn segment_contact(map: &HeightMap, p0: Vec3, p1: Vec3) -> SegmentContact {
    if !(p0.is_finite() && p1.is_finite()) {
        return SegmentContact::Leaves { t: 0.0 };
    }
    let start = locate(map, p0.x, p0.z);
    let end = locate(map, p1.x, p1.z);
    // Fast path: both ends over the same triangle, where the height above the surface is linear in t.
    if let (Some(a), Some(b)) = (start, end)
        && a == b
    {
        let Some(f) = cell_facet(map, a.0, a.1, a.2) else { return SegmentContact::Leaves { t: 0.0 } };
        let d0 = p0.y - f.height(map, p0.x, p0.z);
        let d1 = p1.y - f.height(map, p1.x, p1.z);
        return hit_on_piece(map, &f, p0, p1, 0.0, 1.0, d0, d1).unwrap_or(SegmentContact::Clear);
    }
    walk(map, p0, p1)
}

/// The contact inside one piece `[ta, tb]` of the segment over facet `f`, given the heights above the surface at
/// both ends.
#[allow(clippy::too_many_arguments)]
#[inline]
fn hit_on_piece(
    map: &HeightMap,
    f: &Facet,
    p0: Vec3,
    p1: Vec3,
    ta: f32,
    tb: f32,
    da: f32,
    db: f32,
) -> Option<SegmentContact> {
    if da <= 0.0 {
        let p = along(p0, p1, ta);
        return Some(SegmentContact::Hit { t: ta, point: Vec3::new(p.x, f.height(map, p.x, p.z), p.z), facet: *f });
    }
    if db > 0.0 {
        return None;
    }
    // Linear in t over the piece: da > 0 ≥ db.
    let s = (da / (da - db)).clamp(0.0, 1.0);
    let t = ta + (tb - ta) * s;
    let p = along(p0, p1, t);
    Some(SegmentContact::Hit { t, point: Vec3::new(p.x, f.height(map, p.x, p.z), p.z), facet: *f })
}

/// The point at parameter `t` of the segment, exact where the two ends share a coordinate (a vertical segment
/// keeps its x and z to the bit, unlike `Vec3::lerp`).
#[inline]
pub fn along(p0: Vec3, p1: Vec3, t: f32) -> Vec3 {
    p0 + (p1 - p0) * t
}

/// The general case: the segment's parameter is cut where its projection crosses a grid line or a cell diagonal;
/// each piece lies over one triangle.
fn walk(map: &HeightMap, p0: Vec3, p1: Vec3) -> SegmentContact {
    let c = map.cell_size() as f64;
    let (w, h) = ((map.width() - 1) as f64, (map.height() - 1) as f64);
    if w < 1.0 || h < 1.0 {
        return SegmentContact::Leaves { t: 0.0 };
    }
    let (x0, z0) = (p0.x as f64 / c, p0.z as f64 / c);
    let (dx, dz) = (p1.x as f64 / c - x0, p1.z as f64 / c - z0);
    // The parameter range over the grid's rectangle.
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for (o, d, max) in [(x0, dx, w), (z0, dz, h)] {
        if d == 0.0 {
            if o < 0.0 || o > max {
                return SegmentContact::Leaves { t: 0.0 };
            }
        } else {
            let (a, b) = ((0.0 - o) / d, (max - o) / d);
            lo = lo.max(a.min(b));
            hi = hi.min(a.max(b));
        }
    }
    if lo > 0.0 || lo > hi {
        // The start is outside the map.
        return SegmentContact::Leaves { t: 0.0 };
    }
    let mut cuts: Vec<f64> = vec![0.0, hi];
    let mut crossings = |o: f64, d: f64| {
        if d == 0.0 {
            return;
        }
        let (a, b) = (o, o + d * hi);
        let (from, to) = (a.min(b).ceil() as i64, a.max(b).floor() as i64);
        for k in from..=to.min(from + 1_000_000) {
            let t = (k as f64 - o) / d;
            if t > 0.0 && t < hi {
                cuts.push(t);
            }
        }
    };
    crossings(x0, dx);
    crossings(z0, dz);
    crossings(z0 - x0, dz - dx);
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let point = |t: f64| along(p0, p1, t as f32);
    for pair in cuts.windows(2) {
        let (ta, tb) = (pair[0], pair[1]);
        if tb <= ta {
            continue;
        }
        // The triangle of the piece, from its midpoint (exactly inside one triangle).
        let tm = 0.5 * (ta + tb);
        let (gx, gz) = ((x0 + dx * tm).clamp(0.0, w), (z0 + dz * tm).clamp(0.0, h));
        let cx = (gx.floor() as usize).min(w as usize - 1);
        let cz = (gz.floor() as usize).min(h as usize - 1);
        let which = if gz - cz as f64 >= gx - cx as f64 { 0 } else { 1 };
        let Some(f) = cell_facet(map, cx, cz, which) else {
            return SegmentContact::Leaves { t: ta as f32 };
        };
        let (pa, pb) = (point(ta), point(tb));
        let da = pa.y - f.height(map, pa.x, pa.z);
        let db = pb.y - f.height(map, pb.x, pb.z);
        if let Some(hit) = hit_on_piece(map, &f, p0, p1, ta as f32, tb as f32, da, db) {
            return hit;
        }
    }
    if hi < 1.0 { SegmentContact::Leaves { t: hi as f32 } } else { SegmentContact::Clear }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{raycast, surface_at};

    /// Uniform numbers in [0, 1) from a seeded linear congruential generator.
    fn uniform(seed: u64) -> impl FnMut() -> f32 {
        let mut state = seed;
        move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    fn bumpy(n: usize) -> HeightMap {
        let data = (0..n * n)
            .map(|i| {
                let (x, z) = ((i % n) as f32, (i / n) as f32);
                (x * 0.7).sin() * 3.0 + (z * 0.45).cos() * 2.0 + ((i * 7919) % 13) as f32 * 0.1
            })
            .collect();
        HeightMap::new(n, n, data, 1.5).unwrap()
    }

    #[test]
    fn facet_agrees_with_surface_at() {
        let m = bumpy(17);
        for k in 0..2000 {
            let x = (k as f32 * 0.37) % 24.0;
            let z = (k as f32 * 0.61) % 24.0;
            let s = surface_at(&m, x, z).unwrap();
            let f = facet_at(&m, x, z).unwrap();
            assert!((s.height - f.height(&m, x, z)).abs() < 1e-4, "{x} {z}");
            assert_eq!((s.cell.0, s.cell.1, s.cell.2), (f.cx, f.cz, f.which as usize));
            assert!((s.slope_x - f.gx.atan()).abs() < 1e-5 && (s.slope_z - f.gz.atan()).abs() < 1e-5);
            assert_eq!(facet(&m, f.id(&m)), Some(f));
        }
        assert!(facet_at(&m, -0.1, 3.0).is_none() && facet_at(&m, 3.0, 24.01).is_none());
        assert!(facet_at(&m, 24.0, 24.0).is_some(), "the far corner belongs to the last cell");
    }

    #[test]
    fn nodata_is_outside() {
        let mut mask = vec![false; 9];
        mask[4] = true;
        let m = HeightMap::flat(3, 3, 0.0).unwrap().with_nodata(mask).unwrap();
        // Triangles touching the centre vertex do not exist; the two corner triangles that miss it do.
        for (x, z) in [(0.2, 0.7), (0.7, 0.2), (1.5, 1.5), (1.1, 0.9), (0.9, 1.1)] {
            assert!(facet_at(&m, x, z).is_none(), "({x}, {z})");
        }
        assert!(facet_at(&m, 1.9, 0.1).is_some() && facet_at(&m, 0.1, 1.9).is_some());
        assert_eq!(
            segment_contact(&m, Vec3::new(0.5, 1.0, 0.6), Vec3::new(0.5, -1.0, 0.6)),
            SegmentContact::Leaves { t: 0.0 }
        );
    }

    #[test]
    fn contact_equals_raycast_on_random_segments() {
        let m = bumpy(33);
        let mut rnd = uniform(12345);
        let mut hits = 0;
        let top = m.min_max().1;
        for _ in 0..3000 {
            let p0 = Vec3::new(rnd() * 48.0, top + 0.01 + rnd() * 4.0, rnd() * 48.0);
            let p1 = p0 + Vec3::new(rnd() * 10.0 - 5.0, -rnd() * 12.0, rnd() * 10.0 - 5.0);
            let ours = segment_contact(&m, p0, p1);
            let d = p1 - p0;
            let theirs = raycast(&m, p0, d).filter(|(t, _)| *t <= 1.0);
            match (ours, theirs) {
                (SegmentContact::Hit { point, .. }, Some((_, q))) => {
                    assert!(point.distance(q) < 1e-3, "{p0} {p1}: {point} vs {q}");
                    hits += 1;
                }
                (SegmentContact::Leaves { .. }, None) | (SegmentContact::Clear, None) => {}
                (a, b) => {
                    // A grazing end point may round either way.
                    let e = p1.y - surface_at(&m, p1.x, p1.z).map_or(f32::NAN, |s| s.height);
                    assert!(e.abs() < 1e-3, "{p0} {p1}: {a:?} vs {b:?}");
                }
            }
        }
        assert!(hits > 1000, "{hits}");
    }

    #[test]
    fn vertical_segments_over_vertices_edges_and_diagonals_land() {
        let m = bumpy(9);
        let c = m.cell_size();
        for i in 0..=16 {
            for j in 0..=16 {
                let (x, z) = (i as f32 * 0.5 * c, j as f32 * 0.5 * c);
                match segment_contact(&m, Vec3::new(x, 50.0, z), Vec3::new(x, -50.0, z)) {
                    SegmentContact::Hit { point, .. } => {
                        let s = surface_at(&m, x, z).unwrap();
                        assert!((point.y - s.height).abs() < 1e-4);
                    }
                    other => panic!("({x}, {z}): {other:?}"),
                }
            }
        }
    }

    #[test]
    fn a_segment_above_the_highest_tile_clears_however_far_it_reaches_but_not_over_nodata() {
        let m = bumpy(33);
        let sky = Skyline::new(&m, 2);
        let top = m.data().iter().fold(f32::NEG_INFINITY, |t, &h| t.max(h));
        // Corner to corner, 16 tiles each way: more than the tile walk would read.
        let (a, b) = (Vec3::new(0.0, top + 0.01, 0.0), Vec3::new(48.0, top + 0.02, 48.0));
        assert!(sky.clears(a, b));
        assert_eq!(
            sky.clears_lanes([[0.0; 8], [top + 0.01; 8], [0.0; 8]], [[48.0; 8], [top + 0.02; 8], [48.0; 8]]),
            0xff
        );
        // At the top it does not (the highest vertex is touched), nor off the map.
        assert!(!sky.clears(Vec3::new(0.0, top, 0.0), b));
        assert!(!sky.clears(a, Vec3::new(49.0, top + 1.0, 48.0)));
        // With a nodata cell the top is unknown: the walk decides, and a long one declines.
        let mut mask = vec![false; 33 * 33];
        mask[33 * 16 + 16] = true;
        let holed = m.clone().with_nodata(mask).unwrap();
        assert!(!Skyline::new(&holed, 2).clears(a, b));
        assert!(Skyline::new(&holed, 2).clears(a, Vec3::new(1.0, top + 0.02, 1.0)));
    }

    #[test]
    fn the_skyline_in_lanes_answers_as_one_at_a_time() {
        let m = bumpy(33);
        let sky = Skyline::new(&m, 4);
        let mut rnd = uniform(7);
        let mut cleared = 0;
        for _ in 0..4000 {
            let mut p0 = [[0.0f32; 8]; 3];
            let mut p1 = [[0.0f32; 8]; 3];
            for k in 0..8 {
                // Mostly short steps inside the map, some long ones, some off it.
                let reach = if rnd() < 0.2 { 12.0 } else { 0.5 };
                for (c, span) in [(0, 40.0), (1, 14.0), (2, 40.0)] {
                    p0[c][k] = rnd() * span - if c == 1 { 2.0 } else { 4.0 };
                    p1[c][k] = p0[c][k] + (rnd() - 0.5) * reach;
                }
            }
            let lanes = sky.clears_lanes(p0, p1);
            for k in 0..8 {
                let end = |p: &[[f32; 8]; 3]| Vec3::new(p[0][k], p[1][k], p[2][k]);
                let one = lanes >> k & 1 == 1;
                assert_eq!(one, sky.clears(end(&p0), end(&p1)));
                cleared += one as u32;
            }
        }
        assert!(cleared > 2000, "{cleared}");
    }

    #[test]
    fn the_skyline_never_clears_a_segment_that_meets_the_surface() {
        let m = bumpy(33);
        let sky = Skyline::new(&m, 4);
        let mut rnd = uniform(99);
        let (mut cleared, mut hits) = (0, 0);
        for _ in 0..20_000 {
            let p0 = Vec3::new(rnd() * 48.0, rnd() * 12.0 - 2.0, rnd() * 48.0);
            let p1 = p0 + Vec3::new(rnd() * 4.0 - 2.0, -rnd() * 3.0, rnd() * 4.0 - 2.0);
            let hit = matches!(segment_contact(&m, p0, p1), SegmentContact::Hit { .. });
            hits += hit as u32;
            if sky.clears(p0, p1) {
                cleared += 1;
                assert!(!hit, "{p0} {p1}");
            }
        }
        assert!(cleared > 1000 && hits > 1000, "{cleared} {hits}");
    }

    #[test]
    fn no_tunnelling_through_a_ridge() {
        // A ridge at x = 2 between two valleys: a long flat segment above both valleys but below the ridge.
        let mut data = vec![0.0; 25];
        for z in 0..5 {
            data[z * 5 + 2] = 10.0;
        }
        let m = HeightMap::new(5, 5, data, 1.0).unwrap();
        match segment_contact(&m, Vec3::new(0.5, 5.0, 2.0), Vec3::new(3.5, 5.0, 2.0)) {
            SegmentContact::Hit { point, .. } => assert!((point.x - 1.5).abs() < 1e-5, "{point}"),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            segment_contact(&m, Vec3::new(3.5, 5.0, 2.0), Vec3::new(5.5, 5.0, 2.0)),
            SegmentContact::Leaves { t: 0.25 }
        );
    }
}
