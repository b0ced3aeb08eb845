//! PBF's neighbours and pair sums, found on the positions each iteration reads. The grid's cells are of the
//! kernel radius h, so a particle's neighbours lie in nine runs of consecutive slots (rows of three cells along x),
//! the same for every particle of its cell. Those runs are tested eight candidates at a time (the grid keeps
//! coordinates one array an axis, in slot order, padded with far sentinels), two particles of a cell against each
//! block, and the slots within h are written in rising order to the chunk's list. The kernel sums then gather
//! eight listed neighbours into lanes at a time (a 16-byte point each, transposed four at a time; square roots and
//! divisions in lanes); the displacement pass computes the same kernels again from its own gathers rather than
//! storing them (half the pass's memory traffic in a dam break, whose lists outgrow the caches). The finding
//! itself is the grid's (`grid_hash::runs`).
//!
//! Every sum adds in a fixed order (the list's, in fixed lanes, then a fixed reduction), so a result depends only
//! on the positions, never on the thread count or the chunking.

use glam::Vec3;
use wide::{f32x4, f32x8};

use super::kernels::Kernels;
use crate::grid_hash::NeighbourGrid;
use crate::grid_hash::runs::{LANES, find, find_in_runs, find2_in_runs};

/// The lanes' indices, to mask off those past a run's end.
const IOTA: [f32; LANES] = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];

/// The pairs of a chunk of consecutive slots: slot `c0 + o`'s neighbours are `slots[starts[o]..starts[o + 1]]`
/// (itself included), in rising slot order. `slots` only grows: its length is capacity, `starts` says what is in
/// use. The pairs' kernels are not kept: the displacement pass computes them again from the positions it gathers
/// anyway, which costs less than writing and reading two more floats a pair (a dam break's pairs outgrow the
/// caches).
#[derive(Clone, Debug, Default)]
pub(super) struct Pairs {
    pub(super) c0: usize,
    starts: Vec<u32>,
    slots: Vec<u32>,
}

/// Slots a chunk (a fixed size: the chunks, and so the results, do not depend on the thread count).
pub(super) const CHUNK: usize = 512;

impl Pairs {
    /// The neighbours' slots of slot `c0 + o`.
    #[inline]
    pub(super) fn of(&self, o: usize) -> &[u32] {
        &self.slots[self.starts[o] as usize..self.starts[o + 1] as usize]
    }
}

/// The particles' positions in the grid's slot order, a 16-byte point each (x, y, z, and for the displacement
/// pass the particle's multiplier λ): a neighbour's coordinates are one load, transposed into lanes four
/// neighbours at a time.
pub(super) type Positions<'a> = &'a [[f32; 4]];

/// The four coordinates of eight points, one vector each.
#[inline(always)]
fn gather_points(at: Positions, j: &[usize; LANES]) -> [f32x8; 4] {
    let four = |o: usize| {
        f32x4::transpose([
            f32x4::from(at[j[o]]),
            f32x4::from(at[j[o + 1]]),
            f32x4::from(at[j[o + 2]]),
            f32x4::from(at[j[o + 3]]),
        ])
    };
    let ([x0, y0, z0, w0], [x1, y1, z1, w1]) = (four(0), four(4));
    [[x0, x1], [y0, y1], [z0, z1], [w0, w1]].map(bytemuck::cast::<[f32x4; 2], f32x8>)
}

/// For each slot of chunk `pairs.c0 ..`: finds its neighbours within `reach` (h or more: the grid's cells) on the
/// grid's positions (or, with `fresh` false, keeps the pairs found last), computes the pairs' kernels at `at`
/// (zero past h), and calls `f(o, Σ W, Σ ∇W, Σ |∇W|²)` (itself included, with no gradient).
pub(super) fn density(
    grid: &NeighbourGrid,
    k: &Kernels,
    pairs: &mut Pairs,
    (fresh, at, reach): (bool, Positions, f32),
    mut f: impl FnMut(usize, f32, Vec3, f32),
) {
    let (items, xs, ys, zs) = grid.slots();
    let c0 = pairs.c0;
    let c1 = (c0 + CHUNK).min(items.len());
    if !fresh {
        for s in c0..c1 {
            let (a, b) = (pairs.starts[s - c0] as usize, pairs.starts[s - c0 + 1] as usize);
            let (rho, grad, sq) = kernel_sums(at, k, &pairs.slots[a..b], s);
            f(s - c0, rho, grad, sq);
        }
        return;
    }
    pairs.starts.clear();
    pairs.starts.push(0);
    let mut len = 0;
    // The runs of the last slot's cell: consecutive slots mostly share a cell.
    let mut cell = None;
    let mut runs = None;
    let mut s = c0;
    while s < c1 {
        let here = grid.slot_cell(s);
        if here != cell {
            (cell, runs) = (here, grid.cell_runs(s));
        }
        let p = Vec3::new(xs[s], ys[s], zs[s]);
        let Some(runs) = &runs else {
            let end = find(grid, reach, p, &mut pairs.slots, len);
            pairs.starts.push(end as u32);
            let (rho, grad, sq) = kernel_sums(at, k, &pairs.slots[len..end], s);
            f(s - c0, rho, grad, sq);
            (len, s) = (end, s + 1);
            continue;
        };
        let most = runs.iter().map(|&(a, b)| (b - a) as usize).sum::<usize>() + LANES;
        if pairs.slots.len() < len + 2 * most {
            pairs.slots.resize((2 * pairs.slots.len()).max(len + 2 * most), 0);
        }
        // Two particles of one cell at a time: one read of the candidates serves both. The second's list is
        // written a full list further on, then moved down behind the first's.
        let (ends, done) = if s + 1 < c1 && grid.slot_cell(s + 1) == here {
            let q = Vec3::new(xs[s + 1], ys[s + 1], zs[s + 1]);
            let (a, b) = find2_in_runs(grid, reach, [p, q], runs, &mut pairs.slots, [len, len + most]);
            pairs.slots.copy_within(len + most..b, a);
            ([a, a + (b - len - most)], 2)
        } else {
            ([find_in_runs::<false>(grid, reach, p, runs, &mut pairs.slots, len), 0], 1)
        };
        for (o, &end) in ends.iter().enumerate().take(done) {
            pairs.starts.push(end as u32);
            let (rho, grad, sq) = kernel_sums(at, k, &pairs.slots[len..end], s + o);
            f(s + o - c0, rho, grad, sq);
            len = end;
        }
        s += done;
    }
}

/// A block of up to eight pairs of the particle at `p`: the offsets `p − xⱼ`, the neighbours' fourth
/// coordinates, each pair's kernel `W` and gradient factor `f` (`∇W = (p − xⱼ) f`), zero in the lanes past the
/// list's end.
struct Block {
    d: [f32x8; 3],
    fourth: f32x8,
    w: f32x8,
    f: f32x8,
}

impl Block {
    #[inline(always)]
    fn new(at: Positions, k: &Kernels, p: [f32x8; 3], slots: &[u32]) -> Self {
        let count = slots.len().min(LANES);
        let j: [usize; LANES] = std::array::from_fn(|l| slots[if l < count { l } else { 0 }] as usize);
        let zero = f32x8::ZERO;
        let (h, h2) = (f32x8::splat(k.h), f32x8::splat(k.h2));
        let [x, y, z, fourth] = gather_points(at, &j);
        let d = [p[0] - x, p[1] - y, p[2] - z];
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let live = f32x8::from(IOTA).simd_lt(f32x8::splat(count as f32)) & r2.simd_lt(h2);
        let a = h2 - r2;
        let w = live.select(f32x8::splat(k.poly6) * a * a * a, zero);
        let len = r2.sqrt();
        let e = h - len;
        let f = (live & len.simd_gt(f32x8::splat(1e-9 * k.h))).select(f32x8::splat(k.spiky) * e * e / len, zero);
        Block { d, fourth, w, f }
    }
}

/// Slot `s`'s sums over its neighbours `slots`: `Σ W`, `Σ ∇W`, `Σ |∇W|²`.
#[inline]
fn kernel_sums(at: Positions, k: &Kernels, slots: &[u32], s: usize) -> (f32, Vec3, f32) {
    let zero = f32x8::ZERO;
    let p = [f32x8::splat(at[s][0]), f32x8::splat(at[s][1]), f32x8::splat(at[s][2])];
    let (mut rho, mut gx, mut gy, mut gz, mut sq) = (zero, zero, zero, zero, zero);
    let mut b = 0;
    while b < slots.len() {
        let Block { d: [dx, dy, dz], w, f: g, .. } = Block::new(at, k, p, &slots[b..]);
        rho += w;
        let (x, y, z) = (dx * g, dy * g, dz * g);
        gx += x;
        gy += y;
        gz += z;
        sq += x * x + y * y + z * z;
        b += LANES;
    }
    (rho.reduce_add(), Vec3::new(gx.reduce_add(), gy.reduce_add(), gz.reduce_add()), sq.reduce_add())
}

/// The displacement sum of slot `s` (at `p`, multiplier `li`) over its neighbours `slots`:
/// `Σ (λᵢ + λⱼ + s_corr(W)) ∇W`, the multipliers λⱼ the points' fourth coordinates and the artificial pressure
/// `s_corr = scale · (W / W(Δq))ⁿ`; eight pairs a block, as [`kernel_sums`] computes them.
#[inline]
pub(super) fn displacement(
    at: Positions,
    k: &Kernels,
    slots: &[u32],
    p: Vec3,
    li: f32,
    s_corr: (f32, f32, i32),
) -> Vec3 {
    let (scale, inv_w_dq, n) = s_corr;
    let zero = f32x8::ZERO;
    let p = p.to_array().map(f32x8::splat);
    let (li, scale, inv_w_dq) = (f32x8::splat(li), f32x8::splat(scale), f32x8::splat(inv_w_dq));
    let (mut sx, mut sy, mut sz) = (zero, zero, zero);
    let mut b = 0;
    while b < slots.len() {
        let Block { d: [dx, dy, dz], fourth: lambda, w, f } = Block::new(at, k, p, &slots[b..]);
        let r = w * inv_w_dq;
        let pow = match n {
            4 => {
                let r2 = r * r;
                r2 * r2
            }
            _ => (1..n).fold(r, |acc, _| acc * r),
        };
        // f is zero past the end: those lanes add nothing.
        let c = f * (li + lambda + scale * pow);
        sx += dx * c;
        sy += dy * c;
        sz += dz * c;
        b += LANES;
    }
    Vec3::new(sx.reduce_add(), sy.reduce_add(), sz.reduce_add())
}

/// XSPH's velocity sum of slot `s` over its neighbours `slots`: `Σ (vⱼ − vᵢ) W(qᵢ − qⱼ)`, positions `q` and
/// velocities `v` in slot order; eight pairs a block.
#[inline]
pub(super) fn xsph(q: &[Vec3], v: &[Vec3], k: &Kernels, slots: &[u32], s: usize) -> Vec3 {
    let zero = f32x8::ZERO;
    let (p, vi) = (q[s], v[s]);
    let (h2, poly6, iota) = (f32x8::splat(k.h2), f32x8::splat(k.poly6), f32x8::from(IOTA));
    let (mut sx, mut sy, mut sz) = (zero, zero, zero);
    let mut b = 0;
    while b < slots.len() {
        let count = (slots.len() - b).min(LANES);
        let j: [usize; LANES] = std::array::from_fn(|l| slots[b + if l < count { l } else { 0 }] as usize);
        let axis = |a: &[Vec3], c: usize, at: f32| {
            let g = |l: usize| a[j[l]][c];
            f32x8::from([g(0), g(1), g(2), g(3), g(4), g(5), g(6), g(7)]) - f32x8::splat(at)
        };
        let (dx, dy, dz) = (axis(q, 0, p.x), axis(q, 1, p.y), axis(q, 2, p.z));
        let r2 = dx * dx + dy * dy + dz * dz;
        let a = h2 - r2;
        let w = (iota.simd_lt(f32x8::splat(count as f32)) & r2.simd_lt(h2)).select(poly6 * a * a * a, zero);
        sx += axis(v, 0, vi.x) * w;
        sy += axis(v, 1, vi.y) * w;
        sz += axis(v, 2, vi.z) * w;
        b += LANES;
    }
    Vec3::new(sx.reduce_add(), sy.reduce_add(), sz.reduce_add())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pairs and their sums against the same sums over every pair, on a jittered block with two particles at
    /// the same point, in half cells, in cells of h, and in lists reaching past h (the sums unchanged).
    #[test]
    fn the_lanes_sum_what_every_pair_sums() {
        let k = Kernels::new(0.2);
        let mut pts = Vec::new();
        for i in 0..600u32 {
            let j = |m: u32| ((i.wrapping_mul(m) % 97) as f32 / 97.0 - 0.5) * 0.04;
            let lattice = Vec3::new((i % 10) as f32, (i / 100) as f32, (i / 10 % 10) as f32) * 0.1;
            pts.push(lattice + Vec3::new(j(31), j(17), j(7)));
        }
        pts.push(pts[5]);
        let flat: Vec<f32> = pts.iter().flat_map(|p| p.to_array()).collect();
        // Half cells, cells of h, and cells of 1.1 h with lists reaching as far (a skin past h).
        for (mut grid, reach) in [
            (NeighbourGrid::with_half_cells(), k.h),
            (NeighbourGrid::default(), k.h),
            (NeighbourGrid::default(), 1.1 * k.h),
        ] {
            grid.build(&flat, pts.len(), |_| true, reach);
            let (items, ..) = grid.slots();
            let m = items.len();
            let lambda: Vec<f32> = (0..m).map(|s| -(s as f32 % 13.0) * 1e-3).collect();
            // Positions and velocities in slot order, for XSPH.
            let q: Vec<Vec3> = items.iter().map(|&i| pts[i as usize]).collect();
            let v: Vec<Vec3> =
                (0..m).map(|s| Vec3::new((s % 7) as f32, (s % 5) as f32 - 2.0, (s % 3) as f32)).collect();
            let mut checked = 0;
            for c0 in (0..m).step_by(CHUNK) {
                let mut pairs = Pairs { c0, ..Default::default() };
                let mut sums = Vec::new();
                let (_, xs, ys, zs) = grid.slots();
                let at: Vec<[f32; 4]> = (0..m).map(|s| [xs[s], ys[s], zs[s], lambda[s]]).collect();
                density(&grid, &k, &mut pairs, (true, &at, reach), |o, rho, grad, sq| sums.push((o, rho, grad, sq)));
                for (o, rho, grad, sq) in sums.into_iter().step_by(3) {
                    let s = c0 + o;
                    let p = pts[items[s] as usize];
                    let dx = displacement(&at, &k, pairs.of(o), p, lambda[s], (-0.01, 3.0, 4));
                    let visc = xsph(&q, &v, &k, pairs.of(o), s);
                    let (mut want_rho, mut want_grad, mut want_sq, mut want_dx, mut want_visc) =
                        (0.0f64, Vec3::ZERO, 0.0f64, Vec3::ZERO, Vec3::ZERO);
                    let mut near = Vec::new();
                    for (t, &j) in items.iter().enumerate() {
                        let d = p - pts[j as usize];
                        let w = k.w(d.length_squared());
                        let g = k.grad(d);
                        if d.length_squared() < reach * reach {
                            near.push(t as u32);
                        }
                        want_rho += w as f64;
                        want_grad += g;
                        want_sq += g.length_squared() as f64;
                        want_dx += g * (lambda[s] + lambda[t] - 0.01 * (w * 3.0).powi(4));
                        want_visc += (v[t] - v[s]) * w;
                    }
                    assert_eq!(pairs.of(o), &near[..], "the pairs of slot {s}, in rising order");
                    let close = |a: f32, b: f32, scale: f32| (a - b).abs() <= 1e-4 * scale.max(1.0);
                    let (gs, ds) = (want_grad.length().max(1e3), want_dx.length().max(1e3));
                    assert!(close(rho, want_rho as f32, rho), "ρ {rho} {want_rho}");
                    assert!(close(sq, want_sq as f32, sq), "Σ|∇W|² {sq} {want_sq}");
                    let vs = want_visc.length().max(1e3);
                    for a in 0..3 {
                        assert!(close(grad[a], want_grad[a], gs), "∇ {grad} {want_grad}");
                        assert!(close(dx[a], want_dx[a], ds), "Δx {dx} {want_dx}");
                        assert!(close(visc[a], want_visc[a], vs), "XSPH {visc} {want_visc}");
                    }
                    checked += 1;
                }
            }
            assert!(checked > 100);
        }
    }
}
