//! Finding a particle's neighbours within h among the grid's slots, in rising slot order. With cells of h a
//! particle's candidates are its cell's nine runs of slots ([`NeighbourGrid::cell_runs`]), tested eight at a time
//! from the grid's coordinate arrays (padded with far sentinels, so a block may read past a run's end), the near
//! lanes written to the list in one store from a table of lane masks and the length moved by the mask's count.
//! Elsewhere (a folded table, a point outside the drops' box) the grid's own runs, four at a time.

use glam::Vec3;
use wide::{f32x4, f32x8, u32x4, u32x8};

use super::NeighbourGrid;
use crate::lane_masks::COUNT8;

/// Candidates a block.
pub(crate) const LANES: usize = 8;

/// Four values from slot `k` on (the grid pads its arrays, so `k` may be any slot).
#[inline(always)]
fn load4(a: &[f32], k: usize) -> f32x4 {
    let lanes: [f32; 4] = a[k..k + 4].try_into().expect("the grid pads its arrays by eight");
    f32x4::from(lanes)
}

/// Writes the slots of a block's near lanes (bits of `near`, the block of four from slot `s`) to `out` from `len`,
/// in order, in one store (the lanes past them are overwritten next); returns the new length.
#[inline(always)]
fn push_near(out: &mut Vec<u32>, len: usize, s: usize, near: u32) -> usize {
    if len + 4 > out.len() {
        out.resize((2 * out.len()).max(len + 64).max(256), 0);
    }
    // A mask of four lanes indexes the eight-lane table's first sixteen rows, whose set lanes are among the first
    // four.
    let row = &COMPACT8[near as usize];
    let slots = u32x4::from([row[0], row[1], row[2], row[3]]) + u32x4::splat(s as u32);
    out[len..len + 4].copy_from_slice(&slots.to_array());
    len + COUNT8[near as usize] as usize
}

/// Writes to `out` from `len` the slots within h of `p` (in the runs' order); returns the new length.
pub(crate) fn find(grid: &NeighbourGrid, h: f32, p: Vec3, out: &mut Vec<u32>, mut len: usize) -> usize {
    let (_, xs, ys, zs) = grid.slots();
    // Blocks of four: these runs are short (single slots where the grid tests its cells), so wider blocks would
    // mostly test lanes past them.
    let (px, py, pz) = (f32x4::splat(p.x), f32x4::splat(p.y), f32x4::splat(p.z));
    let h2 = f32x4::splat(h * h);
    grid.for_each_run(p, h, |start, end| {
        let mut s = start;
        while s < end {
            let count = (end - s).min(4);
            let (dx, dy, dz) = (px - load4(xs, s), py - load4(ys, s), pz - load4(zs, s));
            let r2 = dx * dx + dy * dy + dz * dz;
            let near = r2.simd_lt(h2).to_bitmask() & ((1 << count) - 1);
            len = push_near(out, len, s, near);
            s += count;
        }
    });
    len
}

/// Eight values from slot `k` on (the grid pads its arrays by eight, so `k` may be any slot).
#[inline(always)]
fn load8(a: &[f32], k: usize) -> f32x8 {
    let lanes: [f32; LANES] = a[k..k + LANES].try_into().expect("the grid pads its arrays by eight");
    f32x8::from(lanes)
}

/// For each mask of eight lanes, the indices of its set lanes in rising order (then zeros): a block's near lanes
/// are written to a list in one vector store, its length moved by the mask's count.
const COMPACT8: [[u32; LANES]; 256] = crate::lane_masks::compact_table!(u32);

/// Writes to `out` from `len` the slots closer than h to `p` (with `AT_H`, those at h too) among `runs` (in their
/// order: rising slots), eight candidates a block; returns the new length. `out` has room for every candidate and a block more. The runs are
/// a cell's ([`NeighbourGrid::cell_runs`]), the same for every particle in it, so the blocks' branches repeat
/// from one particle to the next. (Skipping the runs' cells farther than h, about a quarter, cost more in
/// mispredicted branches than it saved.)
pub(crate) fn find_in_runs<const AT_H: bool>(
    grid: &NeighbourGrid,
    h: f32,
    p: Vec3,
    runs: &[(u32, u32); 9],
    out: &mut [u32],
    len: usize,
) -> usize {
    let (_, xs, ys, zs) = grid.slots();
    let (px, py, pz) = (f32x8::splat(p.x), f32x8::splat(p.y), f32x8::splat(p.z));
    let h2 = f32x8::splat(h * h);
    let mut len = len;
    for &(start, end) in runs {
        let (mut s, end) = (start as usize, end as usize);
        while s < end {
            let (dx, dy, dz) = (px - load8(xs, s), py - load8(ys, s), pz - load8(zs, s));
            let r2 = dx * dx + dy * dy + dz * dz;
            // The block's lanes inside the run.
            let own = 255usize >> (LANES - (end - s).min(LANES));
            let near = if AT_H { r2.simd_le(h2) } else { r2.simd_lt(h2) }.to_bitmask() as usize & own;
            let slots = u32x8::from(COMPACT8[near]) + u32x8::splat(s as u32);
            out[len..len + LANES].copy_from_slice(&slots.to_array());
            len += COUNT8[near] as usize;
            s += LANES;
        }
    }
    len
}

/// As [`find_in_runs`] for two particles of one cell, their lists written from `len[0]` and `len[1]`; returns
/// their ends.
pub(crate) fn find2_in_runs(
    grid: &NeighbourGrid,
    h: f32,
    [p, q]: [Vec3; 2],
    runs: &[(u32, u32); 9],
    out: &mut [u32],
    [mut la, mut lb]: [usize; 2],
) -> (usize, usize) {
    let (_, xs, ys, zs) = grid.slots();
    let (px, py, pz) = (f32x8::splat(p.x), f32x8::splat(p.y), f32x8::splat(p.z));
    let (qx, qy, qz) = (f32x8::splat(q.x), f32x8::splat(q.y), f32x8::splat(q.z));
    let h2 = f32x8::splat(h * h);
    for &(start, end) in runs {
        let (mut s, end) = (start as usize, end as usize);
        while s < end {
            let (x, y, z) = (load8(xs, s), load8(ys, s), load8(zs, s));
            let (dx, dy, dz) = (px - x, py - y, pz - z);
            let (ex, ey, ez) = (qx - x, qy - y, qz - z);
            let near_p = (dx * dx + dy * dy + dz * dz).simd_lt(h2).to_bitmask() as usize;
            let near_q = (ex * ex + ey * ey + ez * ez).simd_lt(h2).to_bitmask() as usize;
            let own = 255usize >> (LANES - (end - s).min(LANES));
            let base = u32x8::splat(s as u32);
            let (np, nq) = (near_p & own, near_q & own);
            out[la..la + LANES].copy_from_slice(&(u32x8::from(COMPACT8[np]) + base).to_array());
            out[lb..lb + LANES].copy_from_slice(&(u32x8::from(COMPACT8[nq]) + base).to_array());
            la += COUNT8[np] as usize;
            lb += COUNT8[nq] as usize;
            s += LANES;
        }
    }
    (la, lb)
}
