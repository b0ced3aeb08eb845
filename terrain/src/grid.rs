//! The one triangle split of a height grid, shared by the mesh, terrain following and the grid ray cast, so all three
//! agree with each other and with the scene graph's picking.
//!
//! World coordinates: column `x` at `x · cell_size` along +x, row `y` at `y · cell_size` along +z, height along +y.
//! Each cell splits along its diagonal from (x, y) to (x + 1, y + 1) into two counter-clockwise (seen from above)
//! triangles: `[(x, y), (x, y + 1), (x + 1, y + 1)]` (the half where the fraction along z is at least the one along
//! x) and `[(x, y), (x + 1, y + 1), (x + 1, y)]`.

use glam::Vec3;

use crate::heightmap::HeightMap;

/// The two triangles of cell (`x`, `y`) as vertex indices of a `width`-column grid (row-major vertices).
#[inline]
pub fn cell_triangles(x: usize, y: usize, width: usize) -> [[u32; 3]; 2] {
    let v = |c: usize, r: usize| (r * width + c) as u32;
    [[v(x, y), v(x, y + 1), v(x + 1, y + 1)], [v(x, y), v(x + 1, y + 1), v(x + 1, y)]]
}

/// The world position of vertex (`x`, `y`).
#[inline]
pub fn vertex(map: &HeightMap, x: usize, y: usize) -> Vec3 {
    let c = map.cell_size();
    Vec3::new(x as f32 * c, map.at(x, y), y as f32 * c)
}

/// The surface under a point: height, the triangle's normal and its slope angles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    /// Height at the point.
    pub height: f32,
    /// Unit normal of the triangle under the point (pointing up).
    pub normal: Vec3,
    /// Slope angle along x, radians: positive where the ground rises towards +x (the thesis's αx).
    pub slope_x: f32,
    /// Slope angle along z, radians: positive where the ground rises towards +z (the thesis's αz).
    pub slope_z: f32,
    /// The cell (column, row) and which of its two triangles (0 or 1).
    pub cell: (usize, usize, usize),
}

/// Terrain following: the surface at world (`px`, `pz`), on the grid's own split (exact at vertices, continuous
/// across every edge), or `None` outside the map.
///
/// ```
/// use terrain::{HeightMap, grid::surface_at};
///
/// // A 2×2 cell plane rising 1 per unit along x.
/// let m = HeightMap::new(3, 3, vec![0.0, 1.0, 2.0, 0.0, 1.0, 2.0, 0.0, 1.0, 2.0], 1.0).unwrap();
/// let s = surface_at(&m, 0.25, 1.5).unwrap();
/// assert!((s.height - 0.25).abs() < 1e-6);
/// assert!((s.slope_x - std::f32::consts::FRAC_PI_4).abs() < 1e-6 && s.slope_z.abs() < 1e-6);
/// ```
pub fn surface_at(map: &HeightMap, px: f32, pz: f32) -> Option<Surface> {
    let c = map.cell_size();
    let (gx, gz) = (px / c, pz / c);
    let (w, h) = (map.width(), map.height());
    if !(gx >= 0.0 && gz >= 0.0 && gx <= (w - 1) as f32 && gz <= (h - 1) as f32) || w < 2 || h < 2 {
        return None;
    }
    let cx = (gx.floor() as usize).min(w - 2);
    let cz = (gz.floor() as usize).min(h - 2);
    let (fx, fz) = (gx - cx as f32, gz - cz as f32);
    let (h00, h10, h01, h11) = (map.at(cx, cz), map.at(cx + 1, cz), map.at(cx, cz + 1), map.at(cx + 1, cz + 1));
    // A nodata vertex is outside the map: no surface over a triangle that touches one.
    if let Some(mask) = map.nodata() {
        let at = |x: usize, z: usize| mask[z * w + x];
        let third = if fz >= fx { at(cx, cz + 1) } else { at(cx + 1, cz) };
        if at(cx, cz) || at(cx + 1, cz + 1) || third {
            return None;
        }
    }
    // Barycentric weights on the triangle's corners: exact at the vertices, and the same expression on both sides
    // of the diagonal, so the surface has no seam.
    let (which, ax, az, height) = if fz >= fx {
        (0, h11 as f64 - h01 as f64, h01 as f64 - h00 as f64, h00 * (1.0 - fz) + h01 * (fz - fx) + h11 * fx)
    } else {
        (1, h10 as f64 - h00 as f64, h11 as f64 - h10 as f64, h00 * (1.0 - fx) + h10 * (fx - fz) + h11 * fz)
    };
    // The gradient in f64: finite for any finite heights and cell size (f32 overflows on ±3e38 or / 1e-30).
    let (dx, dz) = (ax / c as f64, az / c as f64);
    let n = glam::DVec3::new(-dx, 1.0, -dz);
    let n = if n.is_finite() { n.normalize() } else { glam::DVec3::new(-dx.signum(), 0.0, -dz.signum()).normalize() };
    Some(Surface {
        height,
        normal: n.as_vec3(),
        slope_x: dx.atan() as f32,
        slope_z: dz.atan() as f32,
        cell: (cx, cz, which),
    })
}

/// Height at world (`px`, `pz`), or `None` outside.
pub fn height_at(map: &HeightMap, px: f32, pz: f32) -> Option<f32> {
    surface_at(map, px, pz).map(|s| s.height)
}

/// Where a ray meets the terrain: walks the cells under the ray's path and tests their two triangles with the
/// scene graph's own watertight test, so it agrees with picking the terrain mesh. Returns the ray parameter (the
/// distance for a unit direction) and the point.
pub fn raycast(map: &HeightMap, origin: Vec3, dir: Vec3) -> Option<(f32, Vec3)> {
    if !(origin.is_finite() && dir.is_finite()) || dir == Vec3::ZERO || map.width() < 2 || map.height() < 2 {
        return None;
    }
    let c = map.cell_size();
    let (w, h) = (map.width() - 1, map.height() - 1);
    let (o, d) = (Vec3::new(origin.x / c, origin.y, origin.z / c), Vec3::new(dir.x / c, dir.y, dir.z / c));
    // The parameter range inside the grid's xz rectangle.
    let mut t0 = 0.0f32;
    let mut t1 = f32::INFINITY;
    for (oo, dd, hi) in [(o.x, d.x, w as f32), (o.z, d.z, h as f32)] {
        if dd == 0.0 {
            if oo < 0.0 || oo > hi {
                return None;
            }
        } else {
            let (a, b) = ((0.0 - oo) / dd, (hi - oo) / dd);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    if t0 > t1 {
        return None;
    }
    let mut best: Option<(f32, Vec3)> = None;
    let test_cell = |cx: isize, cz: isize, best: &mut Option<(f32, Vec3)>| {
        if cx < 0 || cz < 0 || cx as usize >= w || cz as usize >= h {
            return;
        }
        let (cx, cz) = (cx as usize, cz as usize);
        for tri in cell_triangles(cx, cz, map.width()) {
            if map.nodata().is_some_and(|m| tri.iter().any(|&i| m[i as usize])) {
                continue;
            }
            let v = tri.map(|i| vertex(map, i as usize % map.width(), i as usize / map.width()));
            let t_max = best.map_or(f32::INFINITY, |b| b.0);
            if let Some((t, _)) = scenegraph::pick::ray_triangle(origin, dir, v, t_max)
                && best.is_none_or(|b| t < b.0)
            {
                *best = Some((t, origin + dir * t));
            }
        }
    };
    // Walk cells along the projected ray (2-D DDA), testing the cells around each one so that paths along grid lines
    // and through corners never skip a triangle.
    let start = o + d * t0;
    let mut cx = start.x.floor() as isize;
    let mut cz = start.z.floor() as isize;
    let step_x: isize = if d.x > 0.0 { 1 } else { -1 };
    let step_z: isize = if d.z > 0.0 { 1 } else { -1 };
    // Parameter where the ray leaves the cell along one axis.
    let exit = |oo: f32, dd: f32, cell: isize| {
        if dd == 0.0 { f32::INFINITY } else { ((cell + (dd > 0.0) as isize) as f32 - oo) / dd }
    };
    let mut tx = exit(o.x, d.x, cx);
    let mut tz = exit(o.z, d.z, cz);
    let dtx = if d.x == 0.0 { f32::INFINITY } else { 1.0 / d.x.abs() };
    let dtz = if d.z == 0.0 { f32::INFINITY } else { 1.0 / d.z.abs() };
    for _ in 0..(w + h + 4) * 2 {
        for (ex, ez) in [(0, 0), (-1, 0), (0, -1), (-1, -1), (1, 0), (0, 1), (1, 1), (-1, 1), (1, -1)] {
            test_cell(cx + ex, cz + ez, &mut best);
        }
        // Cells further on are entered after the ray leaves this one.
        let leave = tx.min(tz);
        if best.is_some_and(|b| b.0 <= leave) || leave >= t1 {
            break;
        }
        if tx < tz {
            cx += step_x;
            tx += dtx;
        } else {
            cz += step_z;
            tz += dtz;
        }
    }
    best
}

/// A colour ramp over normalised height (0 = lowest, 1 = highest).
#[derive(Clone, Debug, PartialEq)]
pub struct ColorRamp {
    stops: Vec<(f32, Vec3)>,
}

impl Default for ColorRamp {
    /// Lowland green through brown and rock to snow.
    fn default() -> Self {
        Self {
            stops: vec![
                (0.0, Vec3::new(0.13, 0.36, 0.16)),
                (0.35, Vec3::new(0.35, 0.55, 0.22)),
                (0.6, Vec3::new(0.55, 0.45, 0.30)),
                (0.85, Vec3::new(0.55, 0.53, 0.50)),
                (1.0, Vec3::new(0.97, 0.97, 0.98)),
            ],
        }
    }
}

impl ColorRamp {
    /// A ramp through the given stops (positions increasing in 0..=1).
    pub fn new(mut stops: Vec<(f32, Vec3)>) -> crate::Result<Self> {
        if stops.is_empty() || stops.iter().any(|(t, c)| !t.is_finite() || !c.is_finite()) {
            return Err(crate::TerrainError::InvalidParameter { name: "ramp", reason: "needs finite stops".into() });
        }
        stops.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(Self { stops })
    }

    /// The stops, by rising position.
    pub fn stops(&self) -> &[(f32, Vec3)] {
        &self.stops
    }

    /// The colour at normalised height `t`.
    pub fn at(&self, t: f32) -> Vec3 {
        let s = &self.stops;
        if t <= s[0].0 {
            return s[0].1;
        }
        for w in s.windows(2) {
            if t <= w[1].0 {
                let f = (t - w[0].0) / (w[1].0 - w[0].0).max(f32::EPSILON);
                return w[0].1.lerp(w[1].1, f);
            }
        }
        s[s.len() - 1].1
    }
}
