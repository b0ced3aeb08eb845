//! The step's first pass over a chunk: the common cases, eight drops at a time.
//!
//! Most drops in a step are in one of three cases: falling without landing (far above the ground the skyline
//! clears their segment; nearer, the exact contact test finds nothing), running off inside one triangle, or across
//! one edge, without settling. They are done here in coordinate lanes, the same operations as the one-drop
//! functions in the same order and without branches ([`fall_step_x8`](crate::fall::fall_step_x8),
//! [`Skyline::clears_x8`](terrain::facet::Skyline), [`plane_piece_lanes`](crate::runoff::plane_piece_lanes),
//! [`plane_two_pieces_lanes`](crate::runoff::plane_two_pieces_lanes)), so every result is bit for bit the one a drop
//! would get alone: which path a drop takes never changes what happens to it. The rest — landing, contact, corners,
//! stops, settling, the lanes' other cases — are listed, in index order, for the full update. A group of eight
//! neighbours in the store is read and written as blocks, transposed in registers; others one drop at a time.

use super::{CHUNK, Ctx, Phase};
use wide::{f32x4, f32x8};

use crate::fall::{FallLanes, fall_step, fall_step_x8};
use crate::lane_masks::lane_mask;
use crate::params::RunoffModel;
use crate::runoff::{held_lanes, plane_piece_lanes, plane_two_pieces_lanes};

/// Drops a group.
const N: usize = 8;

/// What the full update still has to do for a drop the first pass did not finish.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Rest {
    /// Everything: [`advance`](super::advance).
    Advance,
    /// Only the settling rules: the runoff of the step is done.
    Settling,
    /// A drop on the ground whose step is neither of the f32 paths the lanes tried (one plane piece, two): the
    /// general runoff step, then the settling rules.
    Runoff,
}

/// The first pass over one chunk's drops (`pos` three floats a drop, at most [`CHUNK`] drops): moves what it can
/// and lists the rest in `slow`, as chunk indices in rising order.
///
/// The drops are grouped by phase first (eight falling drops, then eight on the ground, each group in index order),
/// so that a group runs one case's lanes only: in a store reordered by place the phases are interleaved, and groups
/// of neighbours in the store would run both.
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
    assert!(n <= CHUNK, "a chunk holds at most {CHUNK} drops");
    let (pos, _) = pos.as_chunks_mut::<3>();
    INDICES.with_borrow_mut(|(air, ground)| {
        // The chunk indices of each phase, in rising order (written without branches: the phases are mixed).
        let (na, ng) = super::phase_lists::split(phase, &mut air[..], &mut ground[..]);
        by_phase(ctx, h, pos, vel, still, class, (&air[..na], &ground[..ng]), slow);
    });
}

/// A chunk's falling and grounded drops, as chunk indices (with room for a block of eight past the chunk).
type PhaseLists = (Box<[u16; CHUNK + 8]>, Box<[u16; CHUNK + 8]>);

thread_local! {
    /// Each thread's lists of a chunk's drops by phase (kept between chunks: zeroing them cost as much as filling).
    static INDICES: std::cell::RefCell<PhaseLists> =
        std::cell::RefCell::new((Box::new([0; CHUNK + 8]), Box::new([0; CHUNK + 8])));
}

/// [`first_pass`] on the chunk's falling drops `air` and grounded drops `ground` (chunk indices, rising).
#[allow(clippy::too_many_arguments)]
fn by_phase(
    ctx: &Ctx<'_>,
    h: f32,
    pos: &mut [[f32; 3]],
    vel: &mut [[f32; 3]],
    still: &mut [u16],
    class: &[u8],
    (air, ground): (&[u16], &[u16]),
    slow: &mut Vec<(usize, Rest)>,
) {
    // Runoff in lanes is the plane model's single piece, with nothing else acting on the drop.
    let lanes_run_off =
        ctx.runoff.model == RunoffModel::Plane && ctx.runoff.shear == 0.0 && ctx.params.infiltration == 0.0 && h > 0.0;
    let mut air_slow = Vec::new();
    // The last size class splatted into lanes: most groups are of one class, most chunks of one class throughout.
    let mut splatted = None;
    for group in air.chunks(N) {
        air_group(ctx, pos, vel, class, group, &mut splatted, &mut air_slow);
    }
    let (mut ground_slow, mut pending) = (Vec::new(), Vec::new());
    for group in ground.chunks(N) {
        ground_group(ctx, h, lanes_run_off, pos, vel, still, group, &mut ground_slow, &mut pending);
    }
    for group in pending.chunks(N) {
        two_pieces_group(ctx, h, pos, vel, still, group, &mut ground_slow);
    }
    // The grounded drops' list, from both passes, in index order (each drop once).
    ground_slow.sort_unstable_by_key(|&(i, _)| i);
    // Both lists rise: merged, the slow drops in index order.
    slow.reserve(air_slow.len() + ground_slow.len());
    let (mut a, mut g) = (air_slow.into_iter().peekable(), ground_slow.into_iter().peekable());
    while let Some(next) = match (a.peek(), g.peek()) {
        (Some(x), Some(y)) => {
            if x.0 < y.0 {
                a.next()
            } else {
                g.next()
            }
        }
        (Some(_), None) => a.next(),
        (None, _) => g.next(),
    } {
        slow.push(next);
    }
}

/// A group of up to eight drops, by chunk index (rising): the lane `k` of a short group's missing lanes repeat
/// its last drop and are masked out (`valid`).
#[inline(always)]
fn group_of(idx: &[u16]) -> ([usize; N], u32) {
    let len = idx.len();
    debug_assert!((1..=N).contains(&len));
    (std::array::from_fn(|k| idx[k.min(len - 1)] as usize), (1u32 << len) - 1)
}

/// Gathers the group's positions and velocities into coordinate lanes.
#[inline(always)]
fn gather(pos: &[[f32; 3]], vel: &[[f32; 3]], ix: &[usize; N]) -> ([[f32; N]; 3], [[f32; N]; 3]) {
    match run_of(ix, pos.len()) {
        Some(d) => (
            load_run(pos.as_flattened(), d).map(|l| l.to_array()),
            load_run(vel.as_flattened(), d).map(|l| l.to_array()),
        ),
        None => gather_lanes(pos, vel, ix),
    }
}

/// [`gather`] into SIMD lanes.
#[inline(always)]
fn gather_x8(pos: &[[f32; 3]], vel: &[[f32; 3]], ix: &[usize; N]) -> ([f32x8; 3], [f32x8; 3]) {
    match run_of(ix, pos.len()) {
        // Eight neighbours in the store, with one more float after them: transposed in registers.
        Some(d) => (load_run(pos.as_flattened(), d), load_run(vel.as_flattened(), d)),
        None => {
            let (p, v) = gather_lanes(pos, vel, ix);
            (p.map(f32x8::from), v.map(f32x8::from))
        }
    }
}

/// Reads eight lanes one drop at a time.
#[inline(always)]
fn gather_lanes(pos: &[[f32; 3]], vel: &[[f32; 3]], ix: &[usize; N]) -> ([[f32; N]; 3], [[f32; N]; 3]) {
    let p = std::array::from_fn(|c| std::array::from_fn(|k| pos[ix[k]][c]));
    let v = std::array::from_fn(|c| std::array::from_fn(|k| vel[ix[k]][c]));
    (p, v)
}

/// The group's first drop when the group is eight neighbours in the store and a drop follows them (of `len`). The
/// indices rise, and a short group repeats its last one, so eight neighbours are the eight lanes spanning seven
/// with no repeat at the end.
#[inline(always)]
fn run_of(ix: &[usize; N], len: usize) -> Option<usize> {
    (ix[N - 1] == ix[0] + (N - 1) && ix[N - 2] != ix[N - 1] && ix[N - 1] + 1 < len).then_some(ix[0])
}

/// Drops `d..d + 8` of a flat store of three floats a drop, as three lanes: each drop's three floats and the next
/// float are loaded as one vector, four such transposed at once.
#[inline(always)]
fn load_run(a: &[f32], d: usize) -> [f32x8; 3] {
    let a = &a[3 * d..3 * d + 3 * N + 1];
    let window = |k: usize| f32x4::from(<[f32; 4]>::try_from(&a[3 * k..3 * k + 4]).expect("four"));
    let [x0, y0, z0, _] = f32x4::transpose([window(0), window(1), window(2), window(3)]);
    let [x1, y1, z1, _] = f32x4::transpose([window(4), window(5), window(6), window(7)]);
    [[x0, x1], [y0, y1], [z0, z1]].map(wide::bytemuck::cast::<[f32x4; 2], f32x8>)
}

/// Writes three lanes back as drops `d..d + 8` of a flat store: a drop's three floats and one more are stored as
/// one vector, in rising order, so that each later store overwrites the extra float; the last one writes back
/// the float that follows the drops as it was.
#[inline(always)]
fn store_run(a: &mut [f32], d: usize, l: &[f32x8; 3]) {
    let a = &mut a[3 * d..3 * d + 3 * N + 1];
    let halves = l.map(wide::bytemuck::cast::<f32x8, [f32x4; 2]>);
    let after = [f32x4::splat(halves[0][1].to_array()[0]), f32x4::splat(a[3 * N])];
    for half in 0..2 {
        let rows = f32x4::transpose([halves[0][half], halves[1][half], halves[2][half], after[half]]);
        for (k, row) in rows.iter().enumerate() {
            let at = 3 * (4 * half + k);
            a[at..at + 4].copy_from_slice(&row.to_array());
        }
    }
}

/// Writes the group's first `len` lanes back (without branches: the lanes a path did not move hold the drops as
/// gathered).
#[inline(always)]
fn scatter(
    pos: &mut [[f32; 3]],
    vel: &mut [[f32; 3]],
    ix: &[usize; N],
    len: usize,
    p: &[[f32; N]; 3],
    v: &[[f32; N]; 3],
) {
    debug_assert!((1..=N).contains(&len) && ix[len..].iter().all(|&i| i == ix[len - 1]));
    if let Some(d) = run_of(ix, pos.len()) {
        store_run(pos.as_flattened_mut(), d, &p.map(f32x8::from));
        store_run(vel.as_flattened_mut(), d, &v.map(f32x8::from));
        return;
    }
    scatter_lanes(pos, vel, ix, p, v);
}

/// [`scatter`] from SIMD lanes.
#[inline(always)]
fn scatter_x8(pos: &mut [[f32; 3]], vel: &mut [[f32; 3]], ix: &[usize; N], len: usize, p: &[f32x8; 3], v: &[f32x8; 3]) {
    debug_assert!((1..=N).contains(&len) && ix[len..].iter().all(|&i| i == ix[len - 1]));
    if let Some(d) = run_of(ix, pos.len()) {
        store_run(pos.as_flattened_mut(), d, p);
        store_run(vel.as_flattened_mut(), d, v);
        return;
    }
    scatter_lanes(pos, vel, ix, &p.map(|l| l.to_array()), &v.map(|l| l.to_array()));
}

/// Writes eight lanes back one drop at a time.
#[inline(always)]
fn scatter_lanes(pos: &mut [[f32; 3]], vel: &mut [[f32; 3]], ix: &[usize; N], p: &[[f32; N]; 3], v: &[[f32; N]; 3]) {
    // All eight lanes, last first: a short group's missing lanes repeat its last drop (as gathered, or moved alike
    // when valid), so that drop's own lane, written after them, has the last word (a fixed count unrolls).
    for k in (0..N).rev() {
        pos[ix[k]] = [p[0][k], p[1][k], p[2][k]];
        vel[ix[k]] = [v[0][k], v[1][k], v[2][k]];
    }
}

/// Falling drops (`idx`: chunk indices, rising): those far above the ground moved in lanes, the others listed.
/// `splatted` keeps the last size class whose constants filled every lane, for the next group of that class.
fn air_group(
    ctx: &Ctx<'_>,
    pos: &mut [[f32; 3]],
    vel: &mut [[f32; 3]],
    class: &[u8],
    idx: &[u16],
    splatted: &mut Option<(u8, FallLanes)>,
    slow: &mut Vec<(usize, Rest)>,
) {
    let (ix, valid) = group_of(idx);
    let (p, v) = gather_x8(pos, vel, &ix);
    let classes: [u8; N] = match run_of(&ix, class.len()) {
        Some(d) => class[d..d + N].try_into().expect("eight"),
        None => std::array::from_fn(|k| class[ix[k]]),
    };
    let consts = if u64::from_ne_bytes(classes) == classes[0] as u64 * 0x0101_0101_0101_0101 {
        match *splatted {
            Some((c, lanes)) if c == classes[0] => lanes,
            _ => {
                let lanes = FallLanes::splat(&ctx.consts[classes[0] as usize]);
                *splatted = Some((classes[0], lanes));
                lanes
            }
        }
    } else {
        FallLanes::of(classes.map(|c| &ctx.consts[c as usize]))
    };
    let w: [f32x8; 2] = match ctx.wind.steady() {
        Some(w) => w.map(f32x8::splat),
        None => {
            let (x, z) = (p[0].to_array(), p[2].to_array());
            let at: [[f32; 2]; N] = std::array::from_fn(|k| ctx.wind.at(x[k], z[k]));
            std::array::from_fn(|c| f32x8::from(std::array::from_fn::<f32, N, _>(|k| at[k][c])))
        }
    };
    let (v1, d, falls) = fall_step_x8(&consts, v, w);
    let p1 = [p[0] + d[0], p[1] + d[1], p[2] + d[2]];
    let mut clear = ctx.skyline.clears_x8(p, p1);
    // Near the ground (below the skyline): the exact contact test the full update would make, one lane at a time;
    // a segment that meets nothing is moved here, one that lands goes through the full update.
    let near = valid & falls & !clear;
    if near != 0 {
        let (a, b) = (p.map(|l| l.to_array()), p1.map(|l| l.to_array()));
        for k in lanes(near) {
            let end = |p: &[[f32; N]; 3]| glam::Vec3::new(p[0][k], p[1][k], p[2][k]);
            if terrain::facet::segment_contact(ctx.map, end(&a), end(&b)) == terrain::facet::SegmentContact::Clear {
                clear |= 1 << k;
            }
        }
    }
    let mut moved = valid & falls & clear;
    if let Some(lakes) = ctx.lakes {
        // Ending under a lake's highest level over a vertex that may be flooded: in the water, the full update
        // settles it (a drop joins a lake where it meets the water); above it, it moves here as the full update
        // would move it.
        let low = moved & p1[1].simd_lt(f32x8::splat(lakes.level_bound())).to_bitmask();
        if low != 0 {
            // Without branches: the lanes' vertices are random, so a test a lane would be mispredicted often.
            let (vertex, _, on) = ctx.pits.nearest_lanes(p1[0].to_array(), p1[2].to_array());
            let wet = (0..N).fold(0u32, |b, k| b | (lakes.maybe_wet(vertex[k]) as u32) << k);
            let y = p1[1].to_array();
            let in_water =
                lanes(low & wet & on).fold(0, |b, k| b | (ctx.lake_at(vertex[k], y[k]).is_some() as u32) << k);
            moved &= !(low & (in_water | !on));
        }
    }
    let mask = lane_mask(moved);
    let p = std::array::from_fn(|c| mask.select(p1[c], p[c]));
    let v = std::array::from_fn(|c| mask.select(v1[c], v[c]));
    scatter_x8(pos, vel, &ix, idx.len(), &p, &v);
    // Lanes for the full update; falling lanes in another case than the lanes' one are moved one at a time.
    let mut advance = valid & falls & !moved;
    for k in lanes(valid & !falls) {
        let i = ix[k];
        if !air_alone(ctx, &mut pos[i], &mut vel[i], class[i]) {
            advance |= 1 << k;
        }
    }
    slow.extend(lanes(advance).map(|k| (ix[k], Rest::Advance)));
}

/// Drops on the ground (`idx`: chunk indices, rising): those whose step is one plane piece, or held by static
/// friction, moved in lanes and their settling rules checked; with the lanes' runoff on, those the single piece
/// declined are added to `pending` (for [`two_pieces_group`]), the others listed.
#[allow(clippy::too_many_arguments)]
fn ground_group(
    ctx: &Ctx<'_>,
    h: f32,
    lanes_run_off: bool,
    pos: &mut [[f32; 3]],
    vel: &mut [[f32; 3]],
    still: &mut [u16],
    idx: &[u16],
    slow: &mut Vec<(usize, Rest)>,
    pending: &mut Vec<u16>,
) {
    let (ix, valid) = group_of(idx);
    let (mut p, mut v) = gather(pos, vel, &ix);
    // Each lane path writes only the lanes it moves.
    let ran = if lanes_run_off {
        // Held lanes first, on the drops as they are: a lane the single piece moved must not be taken for one at
        // rest (and the single piece declines the held ones, whose speed is zero).
        let held = held_lanes(&ctx.runoff, &mut p, &mut v);
        valid & (held | plane_piece_lanes(&ctx.runoff, &mut p, &mut v, h))
    } else {
        0
    };
    if lanes_run_off {
        pending.extend(lanes(valid & !ran).map(|k| ix[k] as u16));
    } else {
        slow.extend(lanes(valid).map(|k| (ix[k], Rest::Advance)));
    }
    finish_ran(ctx, h, pos, vel, still, (&ix, idx.len()), (&p, &v), ran, slow);
}

/// Grounded drops the single piece declined (`idx`: chunk indices, rising): those that cross one edge cleanly
/// moved in lanes ([`plane_two_pieces_lanes`]) and their settling rules checked, the others listed for the general
/// runoff step (eight such drops from across the chunk share one call).
#[allow(clippy::too_many_arguments)]
fn two_pieces_group(
    ctx: &Ctx<'_>,
    h: f32,
    pos: &mut [[f32; 3]],
    vel: &mut [[f32; 3]],
    still: &mut [u16],
    idx: &[u16],
    slow: &mut Vec<(usize, Rest)>,
) {
    let (ix, valid) = group_of(idx);
    let (mut p, mut v) = gather(pos, vel, &ix);
    let ran = plane_two_pieces_lanes(&ctx.runoff, &mut p, &mut v, h, valid);
    // The lanes tried both f32 paths: the full update need not try them again.
    slow.extend(lanes(valid & !ran).map(|k| (ix[k], Rest::Runoff)));
    finish_ran(ctx, h, pos, vel, still, (&ix, idx.len()), (&p, &v), ran, slow);
}

/// Writes the lanes of `ran` (moved in `p`, `v`) back to the store and checks their settling rules, listing those
/// whose rules must run in full.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn finish_ran(
    ctx: &Ctx<'_>,
    h: f32,
    pos: &mut [[f32; 3]],
    vel: &mut [[f32; 3]],
    still: &mut [u16],
    (ix, len): (&[usize; N], usize),
    (p, v): (&[[f32; N]; 3], &[[f32; N]; 3]),
    ran: u32,
    slow: &mut Vec<(usize, Rest)>,
) {
    if ran == 0 {
        return;
    }
    scatter(pos, vel, ix, len, p, v);
    let (vertex, d2, on) = ctx.pits.nearest_lanes(p[0], p[2]);
    let speed = lengths(v);
    for k in lanes(ran) {
        let near = (on >> k & 1 == 1).then_some((vertex[k], d2[k]));
        if !stays(ctx, near, p[1][k], speed[k], h, &mut still[ix[k]]) {
            slow.push((ix[k], Rest::Settling));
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

/// Each lane's speed, `|v|` as glam computes it.
#[inline]
fn lengths(v: &[[f32; N]; 3]) -> [f32; N] {
    use wide::f32x8;
    let (x, y, z) = (f32x8::from(v[0]), f32x8::from(v[1]), f32x8::from(v[2]));
    (x * x + y * y + z * z).sqrt().to_array()
}

/// A falling drop far above the ground, alone: moved and `true` when the skyline clears its segment.
#[inline]
fn air_alone(ctx: &Ctx<'_>, pos: &mut [f32; 3], vel: &mut [f32; 3], class: u8) -> bool {
    let c = &ctx.consts[class as usize];
    let p0 = glam::Vec3::from_array(*pos);
    let (v1, d) = fall_step(c, *vel, ctx.wind.at(p0.x, p0.z));
    let p1 = p0 + glam::Vec3::from(d);
    if ctx.skyline.clears(p0, p1) && !may_enter_lake(ctx, p1) {
        *pos = p1.to_array();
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_of_eight_is_gathered_and_written_back_as_one_drop_at_a_time() {
        let store: Vec<[f32; 3]> = (0..20).map(|i| [i as f32, 100.0 + i as f32, 200.0 + i as f32]).collect();
        let ix: [usize; N] = std::array::from_fn(|k| 5 + k);
        let (p, v) = gather(&store, &store, &ix);
        for k in 0..N {
            assert_eq!([p[0][k], p[1][k], p[2][k]], store[5 + k]);
            assert_eq!([v[0][k], v[1][k], v[2][k]], store[5 + k]);
        }
        // A short group spanning seven is no run: [5, 12] repeats 12 in its last six lanes.
        let short: [usize; N] = std::array::from_fn(|k| if k == 0 { 5 } else { 12 });
        assert_eq!(run_of(&short, store.len()), None);
        assert_eq!(run_of(&ix, store.len()), Some(5));
        assert_eq!(run_of(&ix, 13), None, "no float after the run");
        let (mut a, mut b) = (store.clone(), store.clone());
        let q: [[f32; N]; 3] = std::array::from_fn(|c| std::array::from_fn(|k| -((10 * c + k) as f32)));
        scatter(&mut a, &mut b, &ix, N, &q, &q);
        for (i, (x, y)) in a.iter().zip(&b).enumerate() {
            let want =
                if (5..13).contains(&i) { std::array::from_fn(|c| -((10 * c + i - 5) as f32)) } else { store[i] };
            assert_eq!((*x, *y), (want, want), "{i}");
        }
    }
}
