//! The plane model's step for a drop that crosses one triangle edge within the step, in f32 and eight drops at a
//! time: a piece to the edge (its crossing time from the edge's quadratic), the velocity projected onto the next
//! triangle's plane, and a piece that stays inside that triangle. Only clean cases are taken — the drop starts
//! clearly inside, crosses one edge clearly before any other and moving out, is not turned round by friction in
//! either piece, and ends clearly inside the next triangle, which is on the map and has data — the others go to the
//! general step. The one-drop form runs the same lanes with the drop in every lane, so both answer bit for bit the
//! same.

use wide::f32x8;

use super::RunoffContext;
use super::lanes::{accel, locate_lanes, triangles, turns};
use crate::lane_masks::lane_mask;

/// Start and end of a piece clearly inside an edge, in cells.
const MARGIN: f32 = 1e-4;

/// A triangle edge `e = nu·u + ns·s + d ≤ 0` (inside) in cell-local coordinates, for each half of a cell and each
/// of its edges (0, 1, 2 as `runoff::neighbour` numbers them).
const EDGES: [[(f32, f32, f32); 3]; 2] =
    [[(-1.0, 0.0, 0.0), (0.0, 1.0, -1.0), (1.0, -1.0, 0.0)], [(0.0, -1.0, 0.0), (1.0, 0.0, -1.0), (-1.0, 1.0, 0.0)]];

/// The edge of the next triangle a drop enters by, for each edge it leaves by (the same for both halves).
const ENTRY: [usize; 3] = [1, 0, 2];

/// An edge's function of time over a piece, in cells: `e(t) = e0 + l t + q t²`.
#[derive(Clone, Copy)]
struct EdgeFn {
    e0: f32x8,
    l: f32x8,
    q: f32x8,
}

impl EdgeFn {
    /// Edge `k` of the lanes' triangles for a piece from cell-local (`u`, `s`) with velocity and acceleration in
    /// cells.
    fn new(
        which0: f32x8,
        k: usize,
        (u, s): (f32x8, f32x8),
        (vu, vs): (f32x8, f32x8),
        (au, as_): (f32x8, f32x8),
    ) -> Self {
        let pick = |f: fn(&(f32, f32, f32)) -> f32| {
            which0.select(f32x8::splat(f(&EDGES[0][k])), f32x8::splat(f(&EDGES[1][k])))
        };
        let (nu, ns, d) = (pick(|e| e.0), pick(|e| e.1), pick(|e| e.2));
        EdgeFn { e0: nu * u + ns * s + d, l: nu * vu + ns * vs, q: f32x8::splat(0.5) * (nu * au + ns * as_) }
    }

    fn at(&self, t: f32x8) -> f32x8 {
        self.e0 + (self.l + self.q * t) * t
    }

    /// The first time in (0, ∞) the edge is reached from inside (`e0 < 0`), infinity if never.
    fn first_root(&self) -> f32x8 {
        let (e0, l, q) = (self.e0, self.l, self.q);
        let disc = l * l - 4.0 * q * e0;
        let sq = disc.max(f32x8::ZERO).sqrt();
        let temp = f32x8::splat(-0.5) * (l + l.simd_ge(f32x8::ZERO).select(sq, -sq));
        let (r1, r2) = (temp / q, e0 / temp);
        let inf = f32x8::splat(f32::INFINITY);
        let ok = |r: f32x8| (r.simd_gt(f32x8::ZERO) & r.simd_lt(inf)).select(r, inf);
        disc.simd_ge(f32x8::ZERO).select(ok(r1).min(ok(r2)), inf)
    }

    /// Whether the edge stays at most `-margin` over [0, t]: its larger end plus the most its quadratic bulges.
    fn clear(&self, t: f32x8, margin: f32x8) -> f32x8 {
        (self.e0.max(self.at(t)) + self.q.abs() * t * t * 0.25 + margin).simd_lt(f32x8::ZERO)
    }
}

/// Advances the lanes of `mask` whose step is two clean plane pieces (see the module docs) and returns them as bits;
/// the other lanes are left as they were.
pub fn plane_two_pieces_lanes(
    ctx: &RunoffContext<'_>,
    pos: &mut [[f32; 8]; 3],
    vel: &mut [[f32; 8]; 3],
    dt: f32,
    mask: u32,
) -> u32 {
    let map = ctx.map;
    let (w, h) = (map.width(), map.height());
    let c = map.cell_size();
    let ic = 1.0 / c;
    let (g, mu) = (ctx.g as f32, ctx.mu as f32);
    let zero = f32x8::ZERO;
    let dt8 = f32x8::splat(dt);
    let (px, pz) = (f32x8::from(pos[0]), f32x8::from(pos[2]));
    if mask == 0 {
        return 0;
    }
    // The first triangle, as `plane_piece_lanes` finds it.
    let at = locate_lanes(map, px, pz);
    let (u, s, which0, t1) = (at.u, at.s, at.which0, at.tri);
    let mut ok = mask & at.on_grid & at.data;
    if ok == 0 {
        return 0;
    }
    let (vx, vz) = (f32x8::from(vel[0]), f32x8::from(vel[2]));
    ok &= (vx * vx + vz * vz).simd_ne(zero).to_bitmask();
    let (ax, az) = accel(g, mu, t1.gx, t1.gz, vx, vz);
    ok &= !turns(vx, vz, ax, az, dt8).to_bitmask();
    // The edge crossed first, and when.
    let (vc, ac) = ((vx * ic, vz * ic), (ax * ic, az * ic));
    let edges: [EdgeFn; 3] = std::array::from_fn(|k| EdgeFn::new(which0, k, (u, s), vc, ac));
    let roots = edges.map(|e| e.first_root());
    let t_exit = roots[0].min(roots[1]).min(roots[2]);
    let margin = f32x8::splat(MARGIN);
    for e in &edges {
        ok &= (e.e0 + margin).simd_lt(zero).to_bitmask();
    }
    ok &= (t_exit.simd_gt(zero) & t_exit.simd_lt(dt8)).to_bitmask();
    let first: [u32; 3] = std::array::from_fn(|k| roots[k].simd_eq(t_exit).to_bitmask());
    // One edge only, crossed moving out; the others clear of the path up to then (no corner).
    let exit_edge: [usize; 8] = std::array::from_fn(|k| {
        if first[0] >> k & 1 == 1 {
            0
        } else if first[1] >> k & 1 == 1 {
            1
        } else {
            2
        }
    });
    ok &= !((first[0] & first[1]) | (first[0] & first[2]) | (first[1] & first[2]));
    for (k, e) in edges.iter().enumerate() {
        let other = !first[k];
        ok &= !other | e.clear(t_exit, margin).to_bitmask();
        let slope = e.l + 2.0 * e.q * t_exit;
        ok &= !first[k] | slope.simd_gt(f32x8::splat(1e-3)).to_bitmask();
    }
    if ok == 0 {
        return 0;
    }
    // At the edge.
    let half = f32x8::splat(0.5);
    let (x1, z1) = (px + (vx + half * ax * t_exit) * t_exit, pz + (vz + half * az * t_exit) * t_exit);
    let (wx, wz) = (vx + ax * t_exit, vz + az * t_exit);
    // The next triangle.
    let (cxa, cza, w0) = (t1.cx.to_array(), t1.cz.to_array(), t1.which0);
    let mut next_cx = [0i32; 8];
    let mut next_cz = [0i32; 8];
    let mut next_w0 = 0u32;
    for k in 0..8 {
        let (x, z, half0) = (cxa[k], cza[k], w0 >> k & 1 == 1);
        let (nx, nz, n0) = match (half0, exit_edge[k]) {
            (_, 2) => (x, z, !half0),
            (true, 0) => (x - 1, z, false),
            (true, _) => (x, z + 1, false),
            (false, 0) => (x, z - 1, true),
            (false, _) => (x + 1, z, true),
        };
        if nx < 0 || nz < 0 || nx as usize >= w - 1 || nz as usize >= h - 1 {
            ok &= !(1 << k);
            continue;
        }
        (next_cx[k], next_cz[k]) = (nx, nz);
        next_w0 |= (n0 as u32) << k;
    }
    let (t2, data) = triangles(map, next_cx, next_cz, next_w0);
    ok &= data;
    // The velocity projected onto the next plane (as `runoff::project`), and the second piece.
    let vy = t1.gx * wx + t1.gz * wz;
    let k = (-wx * t2.gx + vy - wz * t2.gz) / (t2.gx * t2.gx + 1.0 + t2.gz * t2.gz);
    let (vx2, vz2) = (wx + k * t2.gx, wz + k * t2.gz);
    ok &= (vx2 * vx2 + vz2 * vz2).simd_ne(zero).to_bitmask();
    let tau = dt8 - t_exit;
    let (bx, bz) = accel(g, mu, t2.gx, t2.gz, vx2, vz2);
    ok &= !turns(vx2, vz2, bx, bz, tau).to_bitmask();
    let (cx2, cz2) = (f32x8::from_i32x8(t2.cx), f32x8::from_i32x8(t2.cz));
    let (u2, s2) = (x1 * ic - cx2, z1 * ic - cz2);
    let which2 = lane_mask(t2.which0);
    let entry: [u32; 3] =
        std::array::from_fn(|j| (0..8).fold(0u32, |b, k| b | ((ENTRY[exit_edge[k]] == j) as u32) << k));
    for (j, &entering) in entry.iter().enumerate() {
        let e = EdgeFn::new(which2, j, (u2, s2), (vx2 * ic, vz2 * ic), (bx * ic, bz * ic));
        // The edge it enters by: on it at the start, moving in, and inside at the end if the path curves back.
        let enters = e.e0.abs().simd_lt(f32x8::splat(1e-3))
            & e.l.simd_lt(f32x8::splat(-1e-3))
            & (e.q.simd_le(zero) | (e.at(tau) + margin).simd_lt(zero));
        let passes = lane_mask(entering).select(enters, e.clear(tau, margin));
        ok &= passes.to_bitmask();
    }
    if ok == 0 {
        return 0;
    }
    let (x2, z2) = (x1 + (vx2 + half * bx * tau) * tau, z1 + (vz2 + half * bz * tau) * tau);
    let (ux, uz) = (vx2 + bx * tau, vz2 + bz * tau);
    let y2 = t2.h00 + t2.gx * (x2 - cx2 * c) + t2.gz * (z2 - cz2 * c);
    let uy = t2.gx * ux + t2.gz * uz;
    let new = [x2, y2, z2, ux, uy, uz].map(|v| v.to_array());
    for k in 0..8 {
        if ok >> k & 1 == 1 {
            for a in 0..3 {
                pos[a][k] = new[a][k];
                vel[a][k] = new[3 + a][k];
            }
        }
    }
    ok
}

/// [`plane_two_pieces_lanes`] for one drop: the drop in every lane, lane 0's answer.
pub fn plane_two_pieces(ctx: &RunoffContext<'_>, pos: &mut [f32; 3], vel: &mut [f32; 3], dt: f32) -> bool {
    let mut p = [[pos[0]; 8], [pos[1]; 8], [pos[2]; 8]];
    let mut v = [[vel[0]; 8], [vel[1]; 8], [vel[2]; 8]];
    if plane_two_pieces_lanes(ctx, &mut p, &mut v, dt, 1) & 1 == 0 {
        return false;
    }
    *pos = [p[0][0], p[1][0], p[2][0]];
    *vel = [v[0][0], v[1][0], v[2][0]];
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RunoffModel;
    use crate::runoff::{GroundStep, general_step};
    use terrain::HeightMap;
    use terrain::facet::{facet_at, locate};

    fn hash(i: u64) -> f32 {
        ((i.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 40) as f32) / (1u64 << 24) as f32
    }

    /// A rough map (hash heights, half a metre cells, some nodata) and its runoff context.
    fn rough(nodata: bool) -> HeightMap {
        let (w, h) = (33, 33);
        let map = HeightMap::new(w, h, (0..w * h).map(|i| 3.0 * hash(i as u64)).collect(), 0.5).unwrap();
        if nodata { map.with_nodata((0..w * h).map(|i| i % 97 == 5).collect()).unwrap() } else { map }
    }

    fn drop(k: u64, speed: f32) -> ([f32; 3], [f32; 3]) {
        let p0 = [15.9 * hash(3 * k + 1), 0.0, 15.9 * hash(3 * k + 2)];
        let (s, dir) = (speed * hash(3 * k + 3), std::f32::consts::TAU * hash(7 * k + 5));
        (p0, [s * dir.cos(), 0.0, s * dir.sin()])
    }

    /// Where the two-piece path takes a drop, the general step (in f64, from the same triangle) gives the same
    /// place and velocity to f32 rounding, and the drop ends on the next triangle's plane; where it declines, it
    /// writes nothing.
    #[test]
    fn two_pieces_agree_with_the_general_step() {
        for nodata in [false, true] {
            let map = rough(nodata);
            let c = RunoffContext { map: &map, g: 9.81, mu: 0.1, model: RunoffModel::Plane, max_splits: 4, shear: 0.0 };
            let (mut taken, mut declined) = (0, 0);
            for k in 0..30_000u64 {
                let (p0, v0) = drop(k, 8.0);
                let (mut pa, mut va) = (p0, v0);
                if !plane_two_pieces(&c, &mut pa, &mut va, 1.0 / 60.0) {
                    declined += 1;
                    assert_eq!((pa, va), (p0, v0), "nothing written when declined");
                    continue;
                }
                taken += 1;
                let (mut pb, mut vb) = (p0, v0);
                let s = general_step(&c, &mut pb, &mut vb, [0.0, 0.0], 1.0 / 60.0, locate(&map, p0[0], p0[2]));
                assert_eq!(s, GroundStep { left_after: None, capped: false });
                for i in 0..3 {
                    assert!((pa[i] - pb[i]).abs() < 5e-5, "{k}: position {pa:?} vs {pb:?}");
                    assert!((va[i] - vb[i]).abs() < 5e-4 * (1.0 + vb[i].abs()), "{k}: velocity {va:?} vs {vb:?}");
                }
                let f = facet_at(&map, pa[0], pa[2]).expect("on the map, with data");
                assert!((f.height(&map, pa[0], pa[2]) - pa[1]).abs() < 1e-4, "{k}: on the surface");
                assert_ne!(locate(&map, pa[0], pa[2]), locate(&map, p0[0], p0[2]), "{k}: another triangle");
            }
            assert!(taken > 3_000 && declined > 3_000, "both exercised: {taken} taken, {declined} declined");
        }
    }

    /// The lanes answer each drop as the one-drop form does, whatever the other lanes hold.
    #[test]
    fn the_lanes_answer_as_one_drop_at_a_time() {
        let map = rough(true);
        let c = RunoffContext { map: &map, g: 9.81, mu: 0.3, model: RunoffModel::Plane, max_splits: 4, shear: 0.0 };
        for g in 0..3_000u64 {
            let drops: [([f32; 3], [f32; 3]); 8] = std::array::from_fn(|k| drop(8 * g + k as u64, 6.0));
            let mut p = std::array::from_fn(|a| std::array::from_fn(|k| drops[k].0[a]));
            let mut v = std::array::from_fn(|a| std::array::from_fn(|k| drops[k].1[a]));
            let mask = (g as u32).wrapping_mul(2_654_435_761) >> 24;
            let done = plane_two_pieces_lanes(&c, &mut p, &mut v, 1.0 / 60.0, mask);
            assert_eq!(done & !mask, 0, "only lanes of the mask");
            for (k, &(p0, v0)) in drops.iter().enumerate() {
                let (mut pk, mut vk) = (p0, v0);
                let alone = mask >> k & 1 == 1 && plane_two_pieces(&c, &mut pk, &mut vk, 1.0 / 60.0);
                assert_eq!(done >> k & 1 == 1, alone, "{g}/{k}");
                let lane = |a: &[[f32; 8]; 3]| [a[0][k], a[1][k], a[2][k]];
                assert_eq!(
                    (lane(&p).map(f32::to_bits), lane(&v).map(f32::to_bits)),
                    (pk.map(f32::to_bits), vk.map(f32::to_bits)),
                    "{g}/{k}"
                );
            }
        }
    }
}
