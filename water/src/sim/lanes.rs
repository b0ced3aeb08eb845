//! The step's first pass over a chunk: the common cases, eight drops at a time.
//!
//! Most drops in a step are in one of two cases: falling far above the ground (the skyline clears their segment),
//! or running off inside one triangle without settling. Both are done here in coordinate lanes, the same
//! operations as the one-drop functions in the same order and without branches
//! ([`fall_step_lanes`](crate::fall::fall_step_lanes), [`Skyline::clears_lanes`](terrain::facet::Skyline),
//! [`plane_piece_lanes`](crate::runoff::plane_piece_lanes)), so every result is bit for bit the one a drop would get
//! alone: which path a drop takes never changes what happens to it. The rest — near the ground, contact, edges,
//! settling, the lanes' other cases — are listed, in index order, for the full update.

use super::{Ctx, Phase};
use crate::fall::{fall_step, fall_step_lanes};
use crate::params::RunoffModel;
use crate::runoff::{held_lanes, plane_piece_lanes};

/// Drops a group.
const N: usize = 8;

/// What the full update still has to do for a drop the first pass did not finish.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Rest {
    /// Everything: [`advance`](super::advance).
    Advance,
    /// Only the settling rules: the runoff of the step is done.
    Settling,
}

/// The first pass over one chunk's drops (`pos` three floats a drop): moves what it can and lists the rest in
/// `slow`, as chunk indices in rising order.
#[allow(clippy::too_many_arguments)]
pub(super) fn first_pass(
    ctx: &Ctx<'_>,
    h: f32,
    pos: &mut [f32],
    vel: &mut [[f32; 3]],
    phase: &[Phase],
    still: &mut [u16],
    class: &[u8],
    slow: &mut Vec<(usize, Rest)>,
) {
    let n = phase.len();
    // Runoff in lanes is the plane model's single piece, with nothing else acting on the drop.
    let lanes_run_off =
        ctx.runoff.model == RunoffModel::Plane && ctx.runoff.shear == 0.0 && ctx.params.infiltration == 0.0 && h > 0.0;
    let gusty = ctx.wind.gusty();
    let w0 = ctx.wind.at(0.0, 0.0);
    let mut j = 0;
    while j + N <= n {
        let group: &[Phase; N] = phase[j..j + N].try_into().expect("a group");
        let bits_of = |f: fn(Phase) -> bool| group.iter().enumerate().fold(0u32, |b, (k, &p)| b | (f(p) as u32) << k);
        let air = bits_of(|p| p == Phase::Air);
        let ground = bits_of(|p| p == Phase::Ground);
        let cell: &mut [f32; 3 * N] = (&mut pos[3 * j..3 * (j + N)]).try_into().expect("a group");
        let speed: &mut [[f32; 3]; N] = (&mut vel[j..j + N]).try_into().expect("a group");
        let mut p: [[f32; N]; 3] = std::array::from_fn(|c| std::array::from_fn(|k| cell[3 * k + c]));
        let mut v: [[f32; N]; 3] = std::array::from_fn(|c| std::array::from_fn(|k| speed[k][c]));
        // Lanes for the full update, and those whose runoff is done but whose settling rules must run.
        let (mut advance, mut settling) = (0u32, 0u32);
        // Falling lanes in another case than the lanes' one: moved one at a time, below.
        let mut alone = 0u32;
        if air != 0 {
            let classes: [u8; N] = class[j..j + N].try_into().expect("a group");
            let consts = if u64::from_ne_bytes(classes) == classes[0] as u64 * 0x0101_0101_0101_0101 {
                [&ctx.consts[classes[0] as usize]; N]
            } else {
                classes.map(|c| &ctx.consts[c as usize])
            };
            let w: [[f32; N]; 2] = if gusty {
                let at: [[f32; 2]; N] = std::array::from_fn(|k| ctx.wind.at(p[0][k], p[2][k]));
                std::array::from_fn(|c| std::array::from_fn(|k| at[k][c]))
            } else {
                [[w0[0]; N], [w0[1]; N]]
            };
            let (v1, d, falls) = fall_step_lanes(consts, v, w);
            let p1: [[f32; N]; 3] = std::array::from_fn(|c| std::array::from_fn(|k| p[c][k] + d[c][k]));
            let clear = ctx.skyline.clears_lanes(p, p1);
            let mut moved = air & falls & clear;
            if let Some(lakes) = ctx.lakes {
                // Ending under a lake's highest level over a vertex that may be flooded: the full update decides
                // (a drop joins a lake where it meets the water).
                let bound = lakes.level_bound();
                let low = lanes(moved).fold(0u32, |b, k| b | ((p1[1][k] < bound) as u32) << k);
                if low != 0 {
                    let (vertex, _, on) = ctx.pits.nearest_lanes(p1[0], p1[2]);
                    for k in lanes(low) {
                        if on >> k & 1 == 0 || lakes.maybe_wet(vertex[k]) {
                            moved &= !(1 << k);
                        }
                    }
                }
            }
            select(moved, &mut p, &p1);
            select(moved, &mut v, &v1);
            advance |= air & falls & !moved;
            alone = air & !falls;
        }
        if ground != 0 {
            let (mut pg, mut vg) = (p, v);
            let ran = if lanes_run_off {
                // Held lanes first, on the drops as they are: a lane the single piece moved must not be taken
                // for one at rest (and the single piece declines the held ones, whose speed is zero).
                let held = held_lanes(&ctx.runoff, &mut pg, &mut vg);
                ground & (held | plane_piece_lanes(&ctx.runoff, &mut pg, &mut vg, h))
            } else {
                0
            };
            select(ran, &mut p, &pg);
            select(ran, &mut v, &vg);
            advance |= ground & !ran;
            if ran != 0 {
                let (vertex, d2, on) = ctx.pits.nearest_lanes(p[0], p[2]);
                let speed = lengths(&v);
                for k in lanes(ran) {
                    let near = (on >> k & 1 == 1).then_some((vertex[k], d2[k]));
                    if !stays(ctx, near, p[1][k], speed[k], h, &mut still[j + k]) {
                        settling |= 1 << k;
                    }
                }
            }
        }
        for k in 0..N {
            for c in 0..3 {
                cell[3 * k + c] = p[c][k];
                speed[k][c] = v[c][k];
            }
        }
        for k in lanes(alone) {
            let i = j + k;
            if !air_alone(ctx, &mut pos[3 * i..3 * i + 3], &mut vel[i], class[i]) {
                advance |= 1 << k;
            }
        }
        for k in lanes(advance | settling) {
            slow.push((j + k, if settling >> k & 1 == 1 { Rest::Settling } else { Rest::Advance }));
        }
        j += N;
    }
    for i in j..n {
        match phase[i] {
            Phase::Air => {
                if !air_alone(ctx, &mut pos[3 * i..3 * i + 3], &mut vel[i], class[i]) {
                    slow.push((i, Rest::Advance));
                }
            }
            Phase::Ground => slow.push((i, Rest::Advance)),
            Phase::Resting => {}
        }
    }
}

/// The set bits of `bits`, lowest first.
#[inline]
fn lanes(mut bits: u32) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (bits != 0).then(|| {
            let k = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            k
        })
    })
}

/// Takes the lanes of `bits` from `new` into `to`, without branches.
#[inline]
fn select(bits: u32, to: &mut [[f32; N]; 3], new: &[[f32; N]; 3]) {
    use wide::{f32x8, i32x8};
    let lane = i32x8::from([1, 2, 4, 8, 16, 32, 64, 128]);
    let mask: f32x8 = wide::bytemuck::cast((i32x8::splat(bits as i32) & lane).simd_eq(lane));
    for c in 0..3 {
        to[c] = mask.select(f32x8::from(new[c]), f32x8::from(to[c])).to_array();
    }
}

/// Each lane's speed, `|v|` as glam computes it.
#[inline]
fn lengths(v: &[[f32; N]; 3]) -> [f32; N] {
    use wide::f32x8;
    let (x, y, z) = (f32x8::from(v[0]), f32x8::from(v[1]), f32x8::from(v[2]));
    (x * x + y * y + z * z).sqrt().to_array()
}

/// A falling drop far above the ground, alone: moved and `true` when the skyline clears its segment.
#[inline]
fn air_alone(ctx: &Ctx<'_>, pos: &mut [f32], vel: &mut [f32; 3], class: u8) -> bool {
    let c = &ctx.consts[class as usize];
    let p0 = glam::Vec3::from_slice(pos);
    let (v1, d) = fall_step(c, *vel, ctx.wind.at(p0.x, p0.z));
    let p1 = p0 + glam::Vec3::from(d);
    if ctx.skyline.clears(p0, p1) && !may_enter_lake(ctx, p1) {
        pos.copy_from_slice(&p1.to_array());
        *vel = v1;
        true
    } else {
        false
    }
}

/// Whether a falling drop ending at `p` may be in a lake's water: under the highest level, over a vertex that may
/// be flooded (the full update then decides).
#[inline]
fn may_enter_lake(ctx: &Ctx<'_>, p: glam::Vec3) -> bool {
    ctx.lakes.is_some_and(|l| p.y < l.level_bound() && ctx.pits.vertex_near(p.x, p.z).is_none_or(|v| l.maybe_wet(v)))
}

/// Whether the settling rules leave a drop on the ground where it is (updating its still time), given its
/// nearest vertex and squared distance, its height and speed: no lake there, no minimum within the settling
/// radius, and moving, or still for less than the settling time. `false` (still time untouched): the rules must
/// run in full.
#[inline]
fn stays(ctx: &Ctx<'_>, near: Option<(usize, f32)>, y: f32, speed: f32, h: f32, still: &mut u16) -> bool {
    let p = ctx.params;
    let Some((vertex, d2)) = near else { return false };
    if ctx.lake_at(vertex, y).is_some() || ctx.pits.minimum_within(vertex, d2, p.settle_radius).is_some() {
        return false;
    }
    if speed < p.settle_speed {
        let s = still.saturating_add((h * 1000.0).round() as u16);
        if (s as f32) >= p.settle_time * 1000.0 {
            return false;
        }
        *still = s;
    } else {
        *still = 0;
    }
    true
}
