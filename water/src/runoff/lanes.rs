//! What the runoff's lane paths share: the triangles under eight drops, with their gradients and nodata, and the
//! plane model's acceleration and friction stop in lanes.

use terrain::HeightMap;
use wide::{f32x8, i32x8};

use crate::lane_masks::lane_mask;

/// Eight lanes' triangles: each cell's corner index and half, gradient and corner height.
pub(super) struct Tri8 {
    pub(super) cx: i32x8,
    pub(super) cz: i32x8,
    /// Lanes in the half 0 (fraction along z ≥ fraction along x).
    pub(super) which0: u32,
    pub(super) gx: f32x8,
    pub(super) gz: f32x8,
    pub(super) h00: f32x8,
}

/// The triangles under eight drops, as `terrain::facet::locate` finds them one at a time.
pub(super) struct Located {
    /// Lanes strictly inside the grid (the others read cell (0, 0): their results are not to be written).
    pub(super) on_grid: u32,
    /// Lanes whose triangle has no nodata vertex.
    pub(super) data: u32,
    /// Cell-local coordinates, in cells.
    pub(super) u: f32x8,
    pub(super) s: f32x8,
    /// The half 0 as a lane mask.
    pub(super) which0: f32x8,
    pub(super) tri: Tri8,
}

/// The triangles under world (`px`, `pz`), eight lanes.
#[inline]
pub(super) fn locate_lanes(map: &HeightMap, px: f32x8, pz: f32x8) -> Located {
    let (w, h) = (map.width(), map.height());
    let ic = 1.0 / map.cell_size();
    let zero = f32x8::ZERO;
    let (gu, gs) = (px * ic, pz * ic);
    // Sides are below 2³⁰ vertices (`terrain::heightmap::MAX_CELLS`): through u32 the conversion is one instruction.
    let on_grid = gu.simd_ge(zero)
        & gs.simd_ge(zero)
        & gu.simd_lt(f32x8::splat((w - 1) as u32 as f32))
        & gs.simd_lt(f32x8::splat((h - 1) as u32 as f32));
    let (gu0, gs0) = (on_grid.select(gu, zero), on_grid.select(gs, zero));
    let (cx, cz) = (gu0.fast_trunc_int(), gs0.fast_trunc_int());
    let (u, s) = (gu - f32x8::from_i32x8(cx), gs - f32x8::from_i32x8(cz));
    let which0 = s.simd_ge(u);
    let (tri, data) = triangles(map, cx.to_array(), cz.to_array(), which0.to_bitmask());
    Located { on_grid: on_grid.to_bitmask(), data, u, s, which0, tri }
}

/// The triangles of the lanes' cells (`cx`, `cz` inside the grid) and halves, and which have no nodata vertex.
#[inline]
pub(super) fn triangles(map: &HeightMap, cx: [i32; 8], cz: [i32; 8], which0: u32) -> (Tri8, u32) {
    let (w, d, c) = (map.width(), map.data(), map.cell_size());
    let cell: [usize; 8] = std::array::from_fn(|k| cz[k] as usize * w + cx[k] as usize);
    // The four corners of each lane's cell, gathered one lane at a time (from a slice of the cell's two rows, so
    // that one bounds check a lane covers its four reads).
    // A plain loop: `array::from_fn` with a fallible slice inside was left as a call a lane.
    let mut corners = [[0.0f32; 4]; 8];
    for (corner, &i) in corners.iter_mut().zip(&cell) {
        let rows = &d[i..i + w + 2];
        *corner = [rows[0], rows[1], rows[w], rows[w + 1]];
    }
    let corner = |i: usize| f32x8::from(std::array::from_fn::<f32, 8, _>(|k| corners[k][i]));
    let (h00, h10, h01, h11) = (corner(0), corner(1), corner(2), corner(3));
    let mut data = 0xff;
    if let Some(mask) = map.nodata() {
        for (k, &i) in cell.iter().enumerate() {
            let third = if which0 >> k & 1 == 1 { i + w } else { i + 1 };
            if mask[i] || mask[i + w + 1] || mask[third] {
                data &= !(1 << k);
            }
        }
    }
    let m0 = lane_mask(which0);
    let gx = m0.select(h11 - h01, h10 - h00) / c;
    let gz = m0.select(h01 - h00, h11 - h10) / c;
    (Tri8 { cx: i32x8::from(cx), cz: i32x8::from(cz), which0, gx, gz, h00 }, data)
}

/// The plane model's acceleration of a moving drop on gradient (`gx`, `gz`), as `plane_piece` computes it.
#[inline]
pub(super) fn accel(g: f32, mu: f32, gx: f32x8, gz: f32x8, vx: f32x8, vz: f32x8) -> (f32x8, f32x8) {
    let n2 = 1.0 + gx * gx + gz * gz;
    let along = gx * vx + gz * vz;
    let fr = f32x8::splat(mu * g) / (n2 * (vx * vx + vz * vz + along * along)).sqrt();
    let gn = f32x8::splat(g) / n2;
    (-gn * gx - fr * vx, -gn * gz - fr * vz)
}

/// Lanes where friction would turn the motion round within `t`.
#[inline]
pub(super) fn turns(vx: f32x8, vz: f32x8, ax: f32x8, az: f32x8, t: f32x8) -> f32x8 {
    let va = vx * ax + vz * az;
    va.simd_lt(f32x8::ZERO) & (-va).simd_lt(t * (ax * ax + az * az))
}
