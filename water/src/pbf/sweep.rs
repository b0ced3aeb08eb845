//! PBF's neighbours and pair sums, found on the positions each iteration reads. For a particle, the runs of
//! consecutive grid slots that hold its neighbours are tested four at a time (the grid keeps coordinates one array
//! an axis, in slot order, padded with far sentinels), and the slots within h are written, in the runs' order, to
//! its chunk's list; the kernels are then computed on full blocks of eight listed pairs (their square roots and
//! divisions in lanes) and kept for the displacement pass, which reads the same pairs one by one (gathering eight
//! neighbours into lanes cost more than it saved there).
//!
//! Every sum adds in a fixed order (the list's, in fixed lanes, then a fixed reduction), so a result depends only
//! on the positions, never on the thread count or the chunking.

use glam::Vec3;
use wide::{f32x4, f32x8, u32x4};

use super::kernels::Kernels;
use crate::grid_hash::NeighbourGrid;

const LANES: usize = 8;

/// The lanes' indices, to mask off those past a run's end.
const IOTA: [f32; LANES] = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];

/// For each mask of four lanes, the indices of its set lanes in rising order (then zeros): a block's near lanes are
/// written to a list in one vector store, its length moved by the mask's count.
const COMPACT: [[u32; 4]; 16] = {
    let mut table = [[0u32; 4]; 16];
    let mut mask = 0;
    while mask < 16 {
        let (mut lane, mut m) = (0, 0);
        while lane < 4 {
            if mask >> lane & 1 == 1 {
                table[mask][m] = lane as u32;
                m += 1;
            }
            lane += 1;
        }
        mask += 1;
    }
    table
};

/// Four values from slot `k` on (the grid pads its arrays, so `k` may be any slot).
#[inline(always)]
fn load4(a: &[f32], k: usize) -> f32x4 {
    let lanes: [f32; 4] = a[k..k + 4].try_into().expect("the grid pads its arrays by eight");
    f32x4::from(lanes)
}

/// The pairs of a chunk of consecutive slots: slot `c0 + o`'s neighbours are `slots[starts[o]..starts[o + 1]]`
/// (itself included), with each pair's kernel `w` and gradient factor `f` (`∇W(d) = d · f`). The vectors only grow:
/// their lengths are capacity, `starts` says what is in use.
#[derive(Clone, Debug, Default)]
pub(super) struct Pairs {
    pub(super) c0: usize,
    starts: Vec<u32>,
    slots: Vec<u32>,
    w: Vec<f32>,
    f: Vec<f32>,
}

/// Slots a chunk (a fixed size: the chunks, and so the results, do not depend on the thread count).
pub(super) const CHUNK: usize = 512;

impl Pairs {
    /// The pairs of slot `c0 + o`: its neighbours' slots, kernels and gradient factors.
    #[inline]
    pub(super) fn of(&self, o: usize) -> (&[u32], &[f32], &[f32]) {
        let r = self.starts[o] as usize..self.starts[o + 1] as usize;
        (&self.slots[r.clone()], &self.w[r.clone()], &self.f[r])
    }

    /// Room for the kernels of every listed pair (and a block of eight).
    #[inline(always)]
    fn room(&mut self) {
        let need = self.slots.len() + LANES;
        if need > self.w.len() {
            self.w.resize(need, 0.0);
            self.f.resize(need, 0.0);
        }
    }
}

/// Writes the slots of a block's near lanes (bits of `near`, the block of four from slot `s`) to `out` from `len`,
/// in order, in one store (the lanes past them are overwritten next); returns the new length.
#[inline(always)]
fn push_near(out: &mut Vec<u32>, len: usize, s: usize, near: u32) -> usize {
    if len + 4 > out.len() {
        out.resize((2 * out.len()).max(len + 64).max(256), 0);
    }
    let slots = u32x4::from(COMPACT[near as usize]) + u32x4::splat(s as u32);
    out[len..len + 4].copy_from_slice(&slots.to_array());
    len + near.count_ones() as usize
}

/// Writes to `out` from `len` the slots within h of `p` (in the runs' order); returns the new length.
fn find(grid: &NeighbourGrid, h: f32, p: Vec3, out: &mut Vec<u32>, mut len: usize) -> usize {
    let (_, xs, ys, zs) = grid.slots();
    // Blocks of four: a run holds four candidates on average, so wider blocks would mostly test lanes past it.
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

/// The particles' positions one array an axis, in the grid's slot order.
pub(super) type Positions<'a> = [&'a [f32]; 3];

/// For each slot of chunk `pairs.c0 ..`: finds its neighbours within h on the grid's positions (or, with `find`
/// false, keeps the pairs found last), computes and keeps each pair's kernel and gradient factor at `at`, and
/// calls `f(o, Σ W, Σ ∇W, Σ |∇W|²)` (itself included, with no gradient).
pub(super) fn density(
    grid: &NeighbourGrid,
    k: &Kernels,
    pairs: &mut Pairs,
    (fresh, at): (bool, Positions),
    mut f: impl FnMut(usize, f32, Vec3, f32),
) {
    let (items, xs, ys, zs) = grid.slots();
    let c0 = pairs.c0;
    let c1 = (c0 + CHUNK).min(items.len());
    if fresh {
        pairs.starts.clear();
        pairs.starts.push(0);
    }
    let mut len = 0;
    for s in c0..c1 {
        let end = if fresh {
            let end = find(grid, k.h, Vec3::new(xs[s], ys[s], zs[s]), &mut pairs.slots, len);
            pairs.starts.push(end as u32);
            pairs.room();
            end
        } else {
            pairs.starts[s - c0 + 1] as usize
        };
        let (rho, grad, sq) = kernel_sums(at, k, pairs, s, len..end);
        len = end;
        f(s - c0, rho, grad, sq);
    }
}

/// Slot `s`'s sums over its pairs `range`: `Σ W`, `Σ ∇W`, `Σ |∇W|²`, keeping each pair's `W` and gradient factor.
#[inline]
fn kernel_sums(
    [xs, ys, zs]: Positions,
    k: &Kernels,
    pairs: &mut Pairs,
    s: usize,
    range: std::ops::Range<usize>,
) -> (f32, Vec3, f32) {
    let zero = f32x8::ZERO;
    let (h, h2, poly6, spiky) = (f32x8::splat(k.h), f32x8::splat(k.h2), f32x8::splat(k.poly6), f32x8::splat(k.spiky));
    let (iota, tiny) = (f32x8::from(IOTA), f32x8::splat(1e-9 * k.h));
    let (px, py, pz) = (f32x8::splat(xs[s]), f32x8::splat(ys[s]), f32x8::splat(zs[s]));
    let (mut rho, mut gx, mut gy, mut gz, mut sq) = (zero, zero, zero, zero, zero);
    let mut b = range.start;
    while b < range.end {
        let count = (range.end - b).min(LANES);
        // The block's neighbours (past the list's end, this slot again, masked off).
        let j: [usize; LANES] = std::array::from_fn(|l| if l < count { pairs.slots[b + l] as usize } else { s });
        let (dx, dy, dz) = (
            px - f32x8::from(j.map(|j| xs[j])),
            py - f32x8::from(j.map(|j| ys[j])),
            pz - f32x8::from(j.map(|j| zs[j])),
        );
        let r2 = dx * dx + dy * dy + dz * dz;
        let live = iota.simd_lt(f32x8::splat(count as f32)) & r2.simd_lt(h2);
        let d = h2 - r2;
        let w = live.select(poly6 * d * d * d, zero);
        let len = r2.sqrt();
        let e = h - len;
        let g = (live & len.simd_gt(tiny)).select(spiky * e * e / len, zero);
        pairs.w[b..b + LANES].copy_from_slice(&w.to_array());
        pairs.f[b..b + LANES].copy_from_slice(&g.to_array());
        rho += w;
        let (x, y, z) = (dx * g, dy * g, dz * g);
        gx += x;
        gy += y;
        gz += z;
        sq += x * x + y * y + z * z;
        b += count;
    }
    (rho.reduce_add(), Vec3::new(gx.reduce_add(), gy.reduce_add(), gz.reduce_add()), sq.reduce_add())
}

/// The displacement sum of slot `s` (at `p`, multiplier `li`) over its pairs: `Σ (λᵢ + λⱼ + s_corr(W)) ∇W`, the
/// multipliers `lambda` in slot order and the artificial pressure `s_corr = scale · (W / W(Δq))ⁿ`.
#[inline]
pub(super) fn displacement(
    [xs, ys, zs]: Positions,
    pairs: (&[u32], &[f32], &[f32]),
    p: Vec3,
    li: f32,
    lambda: &[f32],
    s_corr: (f32, f32, i32),
) -> Vec3 {
    let (scale, inv_w_dq, n) = s_corr;
    let mut sum = Vec3::ZERO;
    for ((&j, &w), &f) in pairs.0.iter().zip(pairs.1).zip(pairs.2) {
        let j = j as usize;
        let d = p - Vec3::new(xs[j], ys[j], zs[j]);
        let r = w * inv_w_dq;
        let pow = match n {
            4 => {
                let r2 = r * r;
                r2 * r2
            }
            _ => (1..n).fold(r, |acc, _| acc * r),
        };
        sum += d * (f * (li + lambda[j] + scale * pow));
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pairs and their sums against the same sums over every pair, on a jittered block with two particles at
    /// the same point, in half cells and in cells of h.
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
        for mut grid in [NeighbourGrid::with_half_cells(), NeighbourGrid::default()] {
            grid.build(&flat, pts.len(), |_| true, k.h);
            let (items, ..) = grid.slots();
            let m = items.len();
            let lambda: Vec<f32> = (0..m).map(|s| -(s as f32 % 13.0) * 1e-3).collect();
            let mut checked = 0;
            for c0 in (0..m).step_by(CHUNK) {
                let mut pairs = Pairs { c0, ..Default::default() };
                let mut sums = Vec::new();
                let (_, xs, ys, zs) = grid.slots();
                density(&grid, &k, &mut pairs, (true, [xs, ys, zs]), |o, rho, grad, sq| sums.push((o, rho, grad, sq)));
                for (o, rho, grad, sq) in sums.into_iter().step_by(5) {
                    let s = c0 + o;
                    let p = pts[items[s] as usize];
                    let dx = displacement([xs, ys, zs], pairs.of(o), p, lambda[s], &lambda, (-0.01, 3.0, 4));
                    let (mut want_rho, mut want_grad, mut want_sq, mut want_dx) =
                        (0.0f64, Vec3::ZERO, 0.0f64, Vec3::ZERO);
                    let mut near = 0;
                    for (t, &j) in items.iter().enumerate() {
                        let d = p - pts[j as usize];
                        let w = k.w(d.length_squared());
                        let g = k.grad(d);
                        near += (d.length_squared() < k.h2) as usize;
                        want_rho += w as f64;
                        want_grad += g;
                        want_sq += g.length_squared() as f64;
                        want_dx += g * (lambda[s] + lambda[t] - 0.01 * (w * 3.0).powi(4));
                    }
                    assert_eq!(pairs.of(o).0.len(), near, "the pairs of slot {s}");
                    let close = |a: f32, b: f32, scale: f32| (a - b).abs() <= 1e-4 * scale.max(1.0);
                    let (gs, ds) = (want_grad.length().max(1e3), want_dx.length().max(1e3));
                    assert!(close(rho, want_rho as f32, rho), "ρ {rho} {want_rho}");
                    assert!(close(sq, want_sq as f32, sq), "Σ|∇W|² {sq} {want_sq}");
                    for a in 0..3 {
                        assert!(close(grad[a], want_grad[a], gs), "∇ {grad} {want_grad}");
                        assert!(close(dx[a], want_dx[a], ds), "Δx {dx} {want_dx}");
                    }
                    checked += 1;
                }
            }
            assert!(checked > 100);
        }
    }
}
