//! Runoff on the grid's triangles: each triangle is an inclined plane with friction.
//!
//! **Plane model** (default). On a triangle with gradient `G = (∂h/∂x, ∂h/∂z)` the horizontal acceleration is
//!
//! ```text
//! a_h = − g G / (1 + |G|²)  −  µ g / √(1 + |G|²) · v_h / |v₃|,   |v₃| = √(|v_h|² + (G · v_h)²)   (moving)
//! at rest: stays if |G| ≤ µ (static friction); otherwise a_h = − g (|G| − µ) / (1 + |G|²) · G / |G|
//! ```
//!
//! **Thesis model** ([`RunoffModel::ThesisPerAxis`]): per axis `a_x = −g [G_x + µ sign(v_x)] / (1 + G_x²)`, which is
//! `[sin α cos α − µ cos² α] g` downhill, friction opposing each axis's own velocity, static where `|G_x| ≤ µ`.
//!
//! Within a step the acceleration is held over *pieces*: a piece ends where the drop crosses a triangle edge (the
//! crossing time solved from the quadratic `p + v t + ½ a t²`), or where friction would turn the motion round (the
//! drop stops exactly there); the kinematics of each piece are exact for its constant acceleration
//! (`p ← p + v t + ½ a t²`, `v ← v + a t`, not the thesis's double-counting scheme). At an edge the velocity is
//! projected onto the next triangle's plane. A drop stays on the surface (a film: no take-off over convex edges).
//! On an edge both of whose triangles slope into it (a crease: a valley line of the mesh) the drop runs along the
//! edge as on an inclined line (`runoff/crease.rs`) rather than crossing it back and forth in pieces of no length.
//! Leaving through the map's border, or onto a triangle touching nodata, ends the drop's run at the crossing time.

use terrain::HeightMap;
use terrain::facet::{Facet, cell_facet, locate};

use crate::params::RunoffModel;

mod crease;
mod lanes;
mod two_pieces;
pub use two_pieces::{plane_two_pieces, plane_two_pieces_lanes};

/// What runoff needs besides the drop.
#[derive(Clone, Copy, Debug)]
pub struct RunoffContext<'a> {
    /// The terrain.
    pub map: &'a HeightMap,
    /// Gravity, m/s².
    pub g: f64,
    /// Friction coefficient µ.
    pub mu: f64,
    /// The model.
    pub model: RunoffModel,
    /// Most pieces split off per step (crossings at no time count apart: at most six).
    pub max_splits: u32,
    /// Wind drag on the ground, 1/s.
    pub shear: f64,
}

/// The outcome of a ground step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundStep {
    /// `Some(t)`: the drop left the map `t` seconds into the step.
    pub left_after: Option<f32>,
    /// The drop used up its splits and finished the step on one triangle.
    pub capped: bool,
}

/// A triangle's place: cell and half.
type Tri = (usize, usize, u8);

/// Most crossings at no time a step ([`general_step`]): once round the six triangles of a vertex.
const MAX_STALLS: u32 = 6;

/// Advances a drop on the ground by `dt`: horizontal position `p` (x, z), horizontal velocity `v`, the triangle it is
/// on (`None`: located from the position); writes the height and the vertical velocity that keep it on the surface.
pub fn ground_step(
    ctx: &RunoffContext<'_>,
    pos: &mut [f32; 3],
    vel: &mut [f32; 3],
    wind: [f32; 2],
    dt: f32,
    start: Option<Tri>,
) -> GroundStep {
    if start.is_none()
        && ctx.model == RunoffModel::Plane
        && (ctx.shear == 0.0 || wind == [0.0, 0.0])
        && (plane_piece(ctx, pos, vel, dt) || plane_two_pieces(ctx, pos, vel, dt))
    {
        return GroundStep { left_after: None, capped: false };
    }
    general_step(ctx, pos, vel, wind, dt, start)
}

/// [`ground_step`] without its first tries, the single piece and the two pieces in f32: for a drop that
/// [`plane_piece_lanes`] and [`plane_two_pieces_lanes`] declined already.
pub(crate) fn general_step(
    ctx: &RunoffContext<'_>,
    pos: &mut [f32; 3],
    vel: &mut [f32; 3],
    wind: [f32; 2],
    dt: f32,
    start: Option<Tri>,
) -> GroundStep {
    let map = ctx.map;
    let Some(mut tri) = start.or_else(|| locate(map, pos[0], pos[2])) else {
        return GroundStep { left_after: Some(0.0), capped: false };
    };
    let Some(mut f) = cell_facet(map, tri.0, tri.1, tri.2) else {
        return GroundStep { left_after: Some(0.0), capped: false };
    };
    let c = map.cell_size() as f64;
    let mut p = [pos[0] as f64, pos[2] as f64];
    let mut v = [vel[0] as f64, vel[2] as f64];
    let w = [wind[0] as f64, wind[1] as f64];
    let mut left = dt as f64;
    let mut splits = 0u32;
    // Crossings at no time into the step (a drop at a vertex or on an edge, taking the triangles round it in turn):
    // not pieces, but bounded.
    let mut stalls = 0u32;
    let mut capped = false;
    // The last piece (start, velocity, acceleration, start time in the step), to time a border crossing past the
    // split budget.
    let mut last_piece = None;
    while left > 0.0 {
        let gr = [f.gx as f64, f.gz as f64];
        let Some(a) = acceleration(ctx, gr, v, w) else {
            v = [0.0, 0.0];
            break;
        };
        let splitting = splits < ctx.max_splits && stalls < MAX_STALLS;
        let (t_edge, edge) = if splitting { exit_time(tri, p, v, a, c, left) } else { (f64::INFINITY, 0) };
        let t_stop = if splitting { stop_time(ctx.model, v, a) } else { f64::INFINITY };
        let tau = left.min(t_edge).min(t_stop);
        let (p0, v0) = (p, v);
        last_piece = Some((p0, v0, a, dt as f64 - left));
        for k in 0..2 {
            p[k] += v[k] * tau + 0.5 * a[k] * tau * tau;
            v[k] += a[k] * tau;
        }
        left -= tau;
        if tau == t_stop && t_stop < t_edge {
            splits += 1;
            match ctx.model {
                RunoffModel::Plane => {
                    if comes_to_rest(v0, a, t_stop) {
                        v = [0.0, 0.0];
                    }
                }
                RunoffModel::ThesisPerAxis => {
                    // The axes whose motion friction would reverse at this time stop exactly.
                    for k in 0..2 {
                        if v0[k] * a[k] < 0.0 && -v0[k] / a[k] <= tau * (1.0 + 1e-12) {
                            v[k] = 0.0;
                        }
                    }
                }
            }
            continue;
        }
        if tau == t_edge {
            if tau > 0.0 {
                splits += 1;
            } else {
                stalls += 1;
            }
            let Some((next, nf)) = neighbour(map, tri, edge).and_then(|n| Some((n, cell_facet(map, n.0, n.1, n.2)?)))
            else {
                return finish_left(&f, pos, vel, p, v, dt as f64 - left);
            };
            v = project(gr, [nf.gx as f64, nf.gz as f64], v);
            if splits < ctx.max_splits
                && stalls < MAX_STALLS
                && let Some(line) = crease::crease(ctx, (tri, &f), (next, &nf), edge, p, v, left)
            {
                // Both planes push it back across: it runs along the edge.
                let from = [nf.gx as f64, nf.gz as f64];
                match crease::slide(ctx, &line, from, &mut p, &mut v, &mut left, &mut splits) {
                    crease::SlideEnd::Rest => {
                        v = [0.0, 0.0];
                        break;
                    }
                    crease::SlideEnd::Time => break,
                    crease::SlideEnd::Capped => {
                        capped = true;
                        break;
                    }
                    crease::SlideEnd::Vertex { heading } => {
                        let Some((t, tf)) =
                            crease::entered(map, p, heading).and_then(|t| Some((t, cell_facet(map, t.0, t.1, t.2)?)))
                        else {
                            return finish_left(&f, pos, vel, p, v, dt as f64 - left);
                        };
                        v = project(from, [tf.gx as f64, tf.gz as f64], v);
                        tri = t;
                        f = tf;
                        last_piece = None;
                        continue;
                    }
                }
            }
            tri = next;
            f = nf;
            continue;
        }
        if !splitting {
            capped = true;
            // Friction never turns the motion round, even past the split budget.
            if v[0] * v0[0] + v[1] * v0[1] < 0.0 {
                v = [0.0, 0.0];
            }
        }
    }
    if capped {
        // The last piece may have run beyond its triangle: find where the drop is now, and when it crossed the
        // border if it left.
        match locate(map, p[0] as f32, p[1] as f32).and_then(|t| cell_facet(map, t.0, t.1, t.2)) {
            Some(nf) => f = nf,
            None => {
                // Where and how fast it crossed the border, from the last piece's own kinematics.
                let Some((p0, v0, a, t0)) = last_piece else { return finish_left(&f, pos, vel, p, v, dt as f64) };
                let extent = [c * (map.width() - 1) as f64, c * (map.height() - 1) as f64];
                let tau = border_time(p0, v0, a, extent, dt as f64 - t0).unwrap_or(dt as f64 - t0);
                let at = |k: usize| p0[k] + v0[k] * tau + 0.5 * a[k] * tau * tau;
                let p = [at(0), at(1)];
                let v = [v0[0] + a[0] * tau, v0[1] + a[1] * tau];
                return finish_left(&f, pos, vel, p, v, t0 + tau);
            }
        }
    }
    write_back(&f, map, pos, vel, p, v);
    GroundStep { left_after: None, capped }
}

/// The common case of a plane-model step, in f32 and without loops: a moving drop whose one piece stays strictly
/// inside its triangle and in which friction does not turn the motion round. Writes the drop and returns `true`;
/// `false` (nothing written) sends the drop through the general step, which gives the same kinematics in f64.
#[inline]
fn plane_piece(ctx: &RunoffContext<'_>, pos: &mut [f32; 3], vel: &mut [f32; 3], dt: f32) -> bool {
    let map = ctx.map;
    let (w, h) = (map.width(), map.height());
    let c = map.cell_size();
    let ic = 1.0 / c;
    let (gu, gs) = (pos[0] * ic, pos[2] * ic);
    // Strictly inside the grid (the far borders and beyond go the general way).
    if !(gu >= 0.0 && gs >= 0.0 && gu < (w - 1) as f32 && gs < (h - 1) as f32) {
        return false;
    }
    let (cx, cz) = (gu as usize, gs as usize);
    let (u, s) = (gu - cx as f32, gs - cz as f32);
    let which = if s >= u { 0 } else { 1 };
    let Some(f) = cell_facet(map, cx, cz, which) else { return false };
    let (vx, vz) = (vel[0], vel[2]);
    let speed2 = vx * vx + vz * vz;
    if speed2 == 0.0 {
        return false;
    }
    // The plane model's acceleration (see the module docs), as `acceleration` computes it in f64.
    let (g, mu) = (ctx.g as f32, ctx.mu as f32);
    let (gx, gz) = (f.gx, f.gz);
    let n2 = 1.0 + gx * gx + gz * gz;
    let along = gx * vx + gz * vz;
    let fr = mu * g / (n2 * (speed2 + along * along)).sqrt();
    let gn = g / n2;
    let (ax, az) = (-gn * gx - fr * vx, -gn * gz - fr * vz);
    // Friction would turn the motion round within the step: the general step stops it exactly there.
    let va = vx * ax + vz * az;
    if va < 0.0 && -va < dt * (ax * ax + az * az) {
        return false;
    }
    let (x1, z1) = (pos[0] + vx * dt + 0.5 * ax * dt * dt, pos[2] + vz * dt + 0.5 * az * dt * dt);
    // Inside the triangle all along: each edge function e(t) = e0 + l t + q t² is at most the larger of its
    // ends plus |q| dt²/4 over the step (cell units); a margin keeps rounding away from the edges.
    let (u1, s1) = (x1 * ic - cx as f32, z1 * ic - cz as f32);
    let bulge = 0.125 * (ax.abs() + az.abs()) * ic * dt * dt + 1e-5;
    let inside = |e0: f32, e1: f32| e0.max(e1) + bulge < 0.0;
    let ok = if which == 0 {
        inside(-u, -u1) && inside(s - 1.0, s1 - 1.0) && inside(u - s, u1 - s1)
    } else {
        inside(-s, -s1) && inside(u - 1.0, u1 - 1.0) && inside(s - u, s1 - u1)
    };
    if !ok {
        return false;
    }
    let (vx1, vz1) = (vx + ax * dt, vz + az * dt);
    *pos = [x1, f.height(map, x1, z1), z1];
    *vel = [vx1, gx * vx1 + gz * vz1, vz1];
    true
}

/// `plane_piece` for eight drops at once, in coordinate lanes (`pos[0][k]` is drop `k`'s x): the same operations
/// in the same order, in SIMD lanes, so each lane's answer and writes are bit for bit the one-drop function's.
/// Returns which lanes it advanced as bits (bit `k`: drop `k`); the others are left as they were, for the general
/// step.
#[inline]
pub fn plane_piece_lanes(ctx: &RunoffContext<'_>, pos: &mut [[f32; 8]; 3], vel: &mut [[f32; 8]; 3], dt: f32) -> u32 {
    use wide::f32x8;
    let map = ctx.map;
    let c = map.cell_size();
    let ic = 1.0 / c;
    let (g, mu) = (ctx.g as f32, ctx.mu as f32);
    let zero = f32x8::ZERO;
    let (px, pz) = (f32x8::from(pos[0]), f32x8::from(pos[2]));
    let at = lanes::locate_lanes(map, px, pz);
    let (u, s, which0) = (at.u, at.s, at.which0);
    let (cxf, czf) = (f32x8::from_i32x8(at.tri.cx), f32x8::from_i32x8(at.tri.cz));
    let (gx, gz, h00) = (at.tri.gx, at.tri.gz, at.tri.h00);
    let usable = at.on_grid & at.data;
    let (vx, vz) = (f32x8::from(vel[0]), f32x8::from(vel[2]));
    let speed2 = vx * vx + vz * vz;
    let (ax, az) = lanes::accel(g, mu, gx, gz, vx, vz);
    let turns = lanes::turns(vx, vz, ax, az, f32x8::splat(dt));
    let (x1, z1) = (px + vx * dt + 0.5 * ax * dt * dt, pz + vz * dt + 0.5 * az * dt * dt);
    let (u1, s1) = (x1 * ic - cxf, z1 * ic - czf);
    let bulge = 0.125 * (ax.abs() + az.abs()) * ic * dt * dt + 1e-5;
    let inside = |e0: f32x8, e1: f32x8| (e0.max(e1) + bulge).simd_lt(zero);
    let one = f32x8::splat(1.0);
    let stays0 = inside(-u, -u1) & inside(s - one, s1 - one) & inside(u - s, u1 - s1);
    let stays1 = inside(-s, -s1) & inside(u - one, u1 - one) & inside(s - u, s1 - u1);
    let stays = which0.select(stays0, stays1);
    let done = usable & speed2.simd_ne(zero).to_bitmask() & !turns.to_bitmask() & stays.to_bitmask();
    let (vx1, vz1) = (vx + ax * dt, vz + az * dt);
    let y1 = h00 + gx * (x1 - cxf * c) + gz * (z1 - czf * c);
    let vy1 = gx * vx1 + gz * vz1;
    let new = [x1, y1, z1, vx1, vy1, vz1].map(|v| v.to_array());
    for k in 0..8 {
        if done >> k & 1 == 1 {
            for a in 0..3 {
                pos[a][k] = new[a][k];
                vel[a][k] = new[3 + a][k];
            }
        }
    }
    done
}

/// The plane model's step for drops at rest that static friction holds (`|G| ≤ µ`, no wind shear), eight at a
/// time: what [`ground_step`] does for them (the triangle located as [`locate`] does, the drop put back on its
/// plane, its velocity zero), bit for bit. Returns which lanes it settled that way (bit `k`: drop `k`); the others
/// are left as they were.
#[inline]
pub fn held_lanes(ctx: &RunoffContext<'_>, pos: &mut [[f32; 8]; 3], vel: &mut [[f32; 8]; 3]) -> u32 {
    use wide::f32x8;
    let map = ctx.map;
    let (w, h) = (map.width(), map.height());
    let c = map.cell_size();
    let zero = f32x8::ZERO;
    let (vx, vz) = (f32x8::from(vel[0]), f32x8::from(vel[2]));
    let still = (vx.simd_eq(zero) & vz.simd_eq(zero)).to_bitmask();
    if still == 0 || ctx.model != RunoffModel::Plane || ctx.shear != 0.0 {
        return 0;
    }
    let (px, pz) = (f32x8::from(pos[0]), f32x8::from(pos[2]));
    // As `locate`: by division, strictly inside (so that its clamp to the last cells changes nothing).
    let (gu, gs) = (px / c, pz / c);
    // Sides are below 2³⁰ vertices (`terrain::heightmap::MAX_CELLS`): through u32 the conversion is one instruction.
    let inside = gu.simd_ge(zero)
        & gs.simd_ge(zero)
        & gu.simd_lt(f32x8::splat((w - 1) as u32 as f32))
        & gs.simd_lt(f32x8::splat((h - 1) as u32 as f32));
    let (gu, gs) = (inside.select(gu, zero), inside.select(gs, zero));
    let (cx, cz) = (gu.fast_trunc_int(), gs.fast_trunc_int());
    let (cxf, czf) = (f32x8::from_i32x8(cx), f32x8::from_i32x8(cz));
    let which0 = (gs - czf).simd_ge(gu - cxf).to_bitmask();
    let (cx, cz) = (cx.to_array(), cz.to_array());
    let mut held = still & inside.to_bitmask();
    for k in 0..8 {
        if held >> k & 1 == 0 {
            continue;
        }
        let which = if which0 >> k & 1 == 1 { 0 } else { 1 };
        let f = cell_facet(map, cx[k] as usize, cz[k] as usize, which)
            .filter(|f| (f.gx as f64 * f.gx as f64 + f.gz as f64 * f.gz as f64).sqrt() <= ctx.mu);
        match f {
            Some(f) => {
                pos[1][k] = f.height(map, pos[0][k], pos[2][k]);
                vel[0][k] = 0.0;
                vel[1][k] = f.gx * 0.0 + f.gz * 0.0;
                vel[2][k] = 0.0;
            }
            None => held &= !(1 << k),
        }
    }
    held
}

/// When a piece starting at `p` first crosses the map's border (within `t_max`).
fn border_time(p: [f64; 2], v: [f64; 2], a: [f64; 2], extent: [f64; 2], t_max: f64) -> Option<f64> {
    (0..2)
        .flat_map(|k| {
            [first_exit(-0.5 * a[k], -v[k], -p[k], t_max), first_exit(0.5 * a[k], v[k], p[k] - extent[k], t_max)]
        })
        .flatten()
        .min_by(f64::total_cmp)
}

/// The drop left the map at `p` with velocity `v`, `after` seconds into the step, last on triangle `f`.
fn finish_left(f: &Facet, pos: &mut [f32; 3], vel: &mut [f32; 3], p: [f64; 2], v: [f64; 2], after: f64) -> GroundStep {
    let (x, z) = (p[0] as f32, p[1] as f32);
    let (vx, vz) = (v[0] as f32, v[1] as f32);
    *pos = [x, pos[1] + f.gx * (x - pos[0]) + f.gz * (z - pos[2]), z];
    *vel = [vx, f.gx * vx + f.gz * vz, vz];
    GroundStep { left_after: Some(after.max(0.0) as f32), capped: false }
}

fn write_back(f: &Facet, map: &HeightMap, pos: &mut [f32; 3], vel: &mut [f32; 3], p: [f64; 2], v: [f64; 2]) {
    // Inside its triangle up to rounding: keep it on the map.
    let c = map.cell_size();
    let x = (p[0] as f32).clamp(0.0, c * (map.width() - 1) as f32);
    let z = (p[1] as f32).clamp(0.0, c * (map.height() - 1) as f32);
    *pos = [x, f.height(map, x, z), z];
    let (vx, vz) = (v[0] as f32, v[1] as f32);
    *vel = [vx, f.gx * vx + f.gz * vz, vz];
}

/// The horizontal acceleration on a triangle of gradient `gr`, or `None` for a drop held at rest by static
/// friction.
#[inline]
pub fn acceleration(ctx: &RunoffContext<'_>, gr: [f64; 2], v: [f64; 2], w: [f64; 2]) -> Option<[f64; 2]> {
    let (g, mu) = (ctx.g, ctx.mu);
    let shear = [ctx.shear * (w[0] - v[0]), ctx.shear * (w[1] - v[1])];
    let shearing = ctx.shear > 0.0 && (w[0] != 0.0 || w[1] != 0.0);
    match ctx.model {
        RunoffModel::Plane => {
            let g2 = gr[0] * gr[0] + gr[1] * gr[1];
            let n2 = 1.0 + g2;
            let speed2 = v[0] * v[0] + v[1] * v[1];
            if speed2 == 0.0 {
                let slope = g2.sqrt();
                if slope <= mu && !shearing {
                    return None;
                }
                if slope <= mu {
                    return Some(shear);
                }
                let m = -g * (slope - mu) / (n2 * slope);
                return Some([m * gr[0] + shear[0], m * gr[1] + shear[1]]);
            }
            let along = gr[0] * v[0] + gr[1] * v[1];
            let v3 = (speed2 + along * along).sqrt();
            let fr = mu * g / (n2.sqrt() * v3);
            let gn = g / n2;
            Some([-gn * gr[0] - fr * v[0] + shear[0], -gn * gr[1] - fr * v[1] + shear[1]])
        }
        RunoffModel::ThesisPerAxis => {
            let mut a = [0.0; 2];
            let mut resting = true;
            for k in 0..2 {
                let n2 = 1.0 + gr[k] * gr[k];
                a[k] = if v[k] != 0.0 {
                    resting = false;
                    -g * (gr[k] + mu * v[k].signum()) / n2
                } else if gr[k].abs() <= mu {
                    0.0
                } else {
                    resting = false;
                    -g * (gr[k].abs() - mu) * gr[k].signum() / n2
                };
                a[k] += shear[k];
            }
            if resting && !shearing { None } else { Some(a) }
        }
    }
}

/// When friction would turn the motion round within the piece (infinity: never). The thesis model's axes stop
/// there; the plane model's drop stops there when [`comes_to_rest`], or else only changes direction, after which
/// the acceleration must be evaluated again.
fn stop_time(model: RunoffModel, v: [f64; 2], a: [f64; 2]) -> f64 {
    match model {
        RunoffModel::Plane => {
            let va = v[0] * a[0] + v[1] * a[1];
            let aa = a[0] * a[0] + a[1] * a[1];
            if va >= 0.0 || aa == 0.0 {
                return f64::INFINITY;
            }
            -va / aa
        }
        RunoffModel::ThesisPerAxis => {
            let mut best = f64::INFINITY;
            for k in 0..2 {
                if v[k] != 0.0 && v[k] * a[k] < 0.0 {
                    best = best.min(-v[k] / a[k]);
                }
            }
            best
        }
    }
}

/// Whether a plane-model drop starting with `v` under `a` is at rest at its [`stop_time`] `t` (its speed there
/// nil up to rounding).
fn comes_to_rest(v: [f64; 2], a: [f64; 2], t: f64) -> bool {
    let r = [v[0] + a[0] * t, v[1] + a[1] * t];
    (r[0] * r[0] + r[1] * r[1]).sqrt() <= 1e-9 + 1e-6 * (v[0] * v[0] + v[1] * v[1]).sqrt()
}

/// The first time the drop leaves triangle `tri` within `t_max`, and through which edge (0, 1 or 2; see
/// [`neighbour`]).
fn exit_time(tri: Tri, p: [f64; 2], v: [f64; 2], a: [f64; 2], c: f64, t_max: f64) -> (f64, usize) {
    let (cx, cz, which) = tri;
    // Cell-local coordinates u (along x) and s (along z), in cells.
    let ic = 1.0 / c;
    let (u, s) = (p[0] * ic - cx as f64, p[1] * ic - cz as f64);
    let (vu, vs, au, as_) = (v[0] * ic, v[1] * ic, a[0] * ic, a[1] * ic);
    let edges = edge_functions(which);
    // How far (L1, in cells) the drop can move within t_max: edges farther than that cannot be crossed, and their
    // quadratic is not solved (most drops move a fraction of a cell a step).
    let reach = (vu.abs() + vs.abs()) * t_max + 0.5 * (au.abs() + as_.abs()) * t_max * t_max;
    let mut best = (f64::INFINITY, 0);
    for (k, (nu, ns, d)) in edges.into_iter().enumerate() {
        let e0 = nu * u + ns * s + d;
        if e0 < -reach {
            continue;
        }
        let l = nu * vu + ns * vs;
        let q = 0.5 * (nu * au + ns * as_);
        if let Some(t) = first_exit(q, l, e0, t_max)
            && t < best.0
        {
            best = (t, k);
        }
    }
    best
}

/// Each edge of a triangle of half `which` as `e = nu·u + ns·s + d`, at most 0 inside (u, s cell-local, in cells),
/// numbered as [`neighbour`] numbers them.
fn edge_functions(which: u8) -> [(f64, f64, f64); 3] {
    if which == 0 {
        [(-1.0, 0.0, 0.0), (0.0, 1.0, -1.0), (1.0, -1.0, 0.0)]
    } else {
        [(0.0, -1.0, 0.0), (1.0, 0.0, -1.0), (-1.0, 1.0, 0.0)]
    }
}

/// The smallest t in [0, t_max] where `q t² + l t + e0` reaches 0 going outwards, for a point inside
/// (`e0 ≤ 0`; a point slightly outside from rounding counts as on the edge).
fn first_exit(q: f64, l: f64, e0: f64, t_max: f64) -> Option<f64> {
    let e0 = e0.min(0.0);
    let within = |t: f64| (t >= 0.0 && t <= t_max).then_some(t);
    if e0 == 0.0 {
        if l > 0.0 || (l == 0.0 && q > 0.0) {
            return Some(0.0);
        }
        return if q > 0.0 { within(-l / q) } else { None };
    }
    if q == 0.0 {
        return if l > 0.0 { within(-e0 / l) } else { None };
    }
    let disc = l * l - 4.0 * q * e0;
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    let temp = -0.5 * (l + if l >= 0.0 { sq } else { -sq });
    let mut best: Option<f64> = None;
    let mut consider = |t: f64| {
        if t.is_finite() && t >= 0.0 && t <= t_max && best.is_none_or(|b| t < b) {
            best = Some(t);
        }
    };
    if temp != 0.0 {
        consider(temp / q);
        consider(e0 / temp);
    }
    best
}

/// The triangle across edge `edge` of `tri`, if it is inside the grid.
fn neighbour(map: &HeightMap, tri: Tri, edge: usize) -> Option<Tri> {
    let (cx, cz, which) = tri;
    let (cw, ch) = (map.width() - 1, map.height() - 1);
    match (which, edge) {
        (_, 2) => Some((cx, cz, 1 - which)),
        (0, 0) => (cx > 0).then(|| (cx - 1, cz, 1)),
        (0, _) => (cz + 1 < ch).then(|| (cx, cz + 1, 1)),
        (_, 0) => (cz > 0).then(|| (cx, cz - 1, 0)),
        _ => (cx + 1 < cw).then(|| (cx + 1, cz, 0)),
    }
}

/// The horizontal velocity after projecting the 3-D velocity on the plane of gradient `from` onto the plane of
/// gradient `to`.
fn project(from: [f64; 2], to: [f64; 2], v: [f64; 2]) -> [f64; 2] {
    let v3 = [v[0], from[0] * v[0] + from[1] * v[1], v[1]];
    let n = [-to[0], 1.0, -to[1]];
    let k = (v3[0] * n[0] + v3[1] * n[1] + v3[2] * n[2]) / (n[0] * n[0] + 1.0 + n[2] * n[2]);
    [v3[0] - k * n[0], v3[2] - k * n[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(w: usize, h: usize, gx: f32, gz: f32) -> HeightMap {
        let data = (0..w * h).map(|i| (i % w) as f32 * gx + (i / w) as f32 * gz).collect();
        HeightMap::new(w, h, data, 1.0).unwrap()
    }

    fn ctx(map: &HeightMap, mu: f64, model: RunoffModel) -> RunoffContext<'_> {
        RunoffContext { map, g: 9.81, mu, model, max_splits: 4, shear: 0.0 }
    }

    /// Runs a drop from rest until it leaves; returns the exit time.
    fn exit_time_of(c: &RunoffContext<'_>, x0: f32, z0: f32, dt: f32) -> Option<f64> {
        let mut pos = [x0, 0.0, z0];
        let mut vel = [0.0f32; 3];
        for k in 0..100_000 {
            let s = ground_step(c, &mut pos, &mut vel, [0.0, 0.0], dt, None);
            if let Some(after) = s.left_after {
                return Some(k as f64 * dt as f64 + after as f64);
            }
        }
        None
    }

    #[test]
    fn one_way_slope_exit_time_is_independent_of_dt() {
        for (deg, mu) in [(30.0f64, 0.1f64), (45.0, 0.25), (35.0, 0.5)] {
            let t = deg.to_radians().tan();
            let map = plane(41, 5, t as f32, 0.0);
            let c = ctx(&map, mu, RunoffModel::Plane);
            let a = 9.81 * (deg.to_radians().sin() * deg.to_radians().cos() - mu * deg.to_radians().cos().powi(2));
            let expect = (2.0 * 10.0 / a).sqrt();
            for dt in [1.0 / 60.0, 0.05, 0.1] {
                let got = exit_time_of(&c, 10.0, 2.0, dt).unwrap();
                assert!((got - expect).abs() < 1e-3, "{deg}° µ {mu} dt {dt}: {got} vs {expect}");
            }
        }
    }

    /// A valley of two planes meeting along the grid line x = 8, which descends along −z with slope b.
    fn valley(k: f32, b: f32) -> HeightMap {
        let (w, h) = (17, 41);
        let data = (0..w * h).map(|i| k * ((i % w) as f32 - 8.0).abs() + b * (i / w) as f32).collect();
        HeightMap::new(w, h, data, 1.0).unwrap()
    }

    #[test]
    fn a_drop_in_a_crease_slides_along_it_as_on_an_inclined_line() {
        // Both faces slope into the crease (across it at 0.5), which falls at b along −z: a drop on it runs down the
        // line with the inclined plane's law along the line's own slope, a = g (b − µ) / (1 + b²) horizontally,
        // staying on the crease, whatever the step.
        let (b, mu) = (0.3f64, 0.1f64);
        let map = valley(0.5, b as f32);
        let c = ctx(&map, mu, RunoffModel::Plane);
        for dt in [1.0f32 / 60.0, 0.05] {
            let mut pos = [8.0, 0.0, 30.0];
            let mut vel = [0.0f32; 3];
            let steps = (1.0 / dt).round() as usize;
            for _ in 0..steps {
                let s = ground_step(&c, &mut pos, &mut vel, [0.0, 0.0], dt, None);
                assert_eq!(s.left_after, None);
                assert!((pos[0] - 8.0).abs() < 1e-4, "dt {dt}: off the crease at x = {}", pos[0]);
            }
            let t = steps as f64 * dt as f64;
            let a = 9.81 * (b - mu) / (1.0 + b * b);
            let travelled = 30.0 - pos[2] as f64;
            assert!((travelled - 0.5 * a * t * t).abs() < 1e-3, "dt {dt}: {travelled} m, not {}", 0.5 * a * t * t);
            assert!((pos[1] as f64 - b * pos[2] as f64).abs() < 1e-4, "on the surface");
            assert!((vel[2] as f64 + a * t).abs() < 1e-3 && vel[0].abs() < 1e-4, "{vel:?}");
        }
        // Less steep than µ, the crease holds a drop at rest.
        let flat = valley(0.5, 0.05);
        let c = ctx(&flat, mu, RunoffModel::Plane);
        let mut pos = [8.0, 0.0, 30.0];
        let mut vel = [0.0f32; 3];
        ground_step(&c, &mut pos, &mut vel, [0.0, 0.0], 0.1, None);
        assert_eq!((pos[0], pos[2], vel), (8.0, 30.0, [0.0; 3]));
    }

    #[test]
    fn creases_hold_drops_along_diagonals_and_catch_those_running_down_a_face() {
        let mu = 0.1f64;
        // A valley along the cells' diagonals x = z, falling towards the origin: h = k |x − z| + b (x + z) / 2, the
        // line's slope b / √2 a horizontal metre.
        let (w, b) = (33usize, 0.4f32);
        let data = (0..w * w)
            .map(|i| {
                let (x, z) = ((i % w) as f32, (i / w) as f32);
                0.5 * (x - z).abs() + b * (x + z) / 2.0
            })
            .collect();
        let map = HeightMap::new(w, w, data, 1.0).unwrap();
        let c = ctx(&map, mu, RunoffModel::Plane);
        let (mut pos, mut vel) = ([20.0f32, 0.0, 20.0], [0.0f32; 3]);
        for _ in 0..60 {
            ground_step(&c, &mut pos, &mut vel, [0.0, 0.0], 1.0 / 60.0, None);
            assert!((pos[0] - pos[2]).abs() < 1e-4, "off the diagonal: {pos:?}");
        }
        let m = b as f64 / 2f64.sqrt();
        let a = 9.81 * (m - mu) / (1.0 + m * m);
        let travelled = (20.0 - pos[0] as f64) * 2f64.sqrt();
        assert!((travelled - 0.5 * a).abs() < 1e-3, "{travelled} m along the diagonal, not {}", 0.5 * a);
        // Let go on a face, a drop runs into the valley and down it, swinging across the crease less each time
        // (each crossing keeps only the motion along the next plane) without climbing back out.
        let map = valley(0.5, 0.3);
        let c = ctx(&map, mu, RunoffModel::Plane);
        let (mut pos, mut vel) = ([10.5f32, 0.0, 36.0], [0.0f32; 3]);
        let mut swing = [0.0f32; 4];
        for k in 0..240 {
            ground_step(&c, &mut pos, &mut vel, [0.0, 0.0], 1.0 / 60.0, None);
            assert!(pos[0] > 6.0 && pos[0] <= 10.5, "it stays in the valley: {pos:?}");
            swing[k / 60] = swing[k / 60].max((pos[0] - 8.0).abs());
        }
        assert!(swing[1] > swing[2] && swing[2] > swing[3] && swing[3] < 0.3, "the swings across: {swing:?}");
        assert!(vel[2] < -5.0, "running down the valley: {vel:?}");
    }

    #[test]
    fn a_drop_crossing_a_crease_slowly_is_held_by_it_not_bounced_until_its_splits_run_out() {
        // Just off the crease at x = 8 on its +x face, running down the valley with a little speed across the crease:
        // the far face sends it back within a thousandth of a second, the near one again, each bounce shorter (left
        // to the pieces, all the step's splits went into that series). The crease takes it: it slides down the line.
        let (b, mu) = (0.3f64, 0.1f64);
        let map = valley(0.5, b as f32);
        let c = ctx(&map, mu, RunoffModel::Plane);
        let mut pos = [8.0001f32, 0.0, 30.0];
        pos[1] = map.at(8, 30) + 0.00005;
        let mut vel = [0.0f32, 0.0, -2.0];
        for k in 0..30 {
            let s = ground_step(&c, &mut pos, &mut vel, [0.0, 0.0], 1.0 / 60.0, None);
            assert!(!s.capped && s.left_after.is_none(), "step {k}: {s:?}");
            if k > 1 {
                assert!((pos[0] - 8.0).abs() < 1e-5 && vel[0].abs() < 1e-5, "step {k}: off the crease {pos:?} {vel:?}");
            }
        }
        assert!(vel[2] < -2.0, "down the valley, faster: {vel:?}");
    }

    #[test]
    fn static_friction_holds_and_nothing_runs_uphill() {
        let t = 20f32.to_radians().tan();
        let map = plane(9, 9, t, 0.0);
        let c = ctx(&map, 0.5, RunoffModel::Plane);
        let mut pos = [4.0, 0.0, 4.0];
        let mut vel = [0.0f32; 3];
        ground_step(&c, &mut pos, &mut vel, [0.0, 0.0], 0.1, None);
        assert_eq!((pos[0], pos[2], vel), (4.0, 4.0, [0.0; 3]));
        // Thrown uphill it slows, stops where its speed reaches zero, and stays.
        let mut vel = [1.0f32, 0.0, 0.0];
        let mut last = pos[0];
        for _ in 0..30 {
            ground_step(&c, &mut pos, &mut vel, [0.0, 0.0], 0.1, None);
            assert!(pos[0] >= last - 1e-6, "never back down");
            last = pos[0];
        }
        assert_eq!(vel, [0.0; 3]);
        // Deceleration g (sin + µ cos) cos along x: stopping distance v²/(2a).
        let a = 9.81 * (20f64.to_radians().sin() + 0.5 * 20f64.to_radians().cos()) * 20f64.to_radians().cos();
        assert!(((pos[0] - 4.0) as f64 - 1.0 / (2.0 * a)).abs() < 1e-4, "{}", pos[0]);
        let thesis = ctx(&map, 0.5, RunoffModel::ThesisPerAxis);
        let mut vel = [0.0f32; 3];
        ground_step(&thesis, &mut pos, &mut vel, [0.0, 0.0], 0.1, None);
        assert_eq!(vel, [0.0; 3]);
    }

    #[test]
    fn the_plane_model_follows_the_fall_line_on_a_two_way_slope() {
        let map = plane(65, 65, 0.3, 0.4);
        let c = ctx(&map, 0.1, RunoffModel::Plane);
        let mut pos = [40.0, 0.0, 40.0];
        let mut vel = [0.0f32; 3];
        for _ in 0..20 {
            ground_step(&c, &mut pos, &mut vel, [0.0, 0.0], 1.0 / 60.0, None);
        }
        // Straight down the gradient: (dx, dz) ∥ −(0.3, 0.4).
        let (dx, dz) = (pos[0] - 40.0, pos[2] - 40.0);
        assert!(dx < 0.0 && (dx * 0.4 - dz * 0.3).abs() < 1e-4, "{dx} {dz}");
        let expect_y = 0.3 * pos[0] + 0.4 * pos[2];
        assert!((pos[1] - expect_y).abs() < 1e-4);
        // Horizontal acceleration g(|G| − µ)/(1 + |G|²) along the fall line.
        let t = 20.0 / 60.0;
        let a = 9.81 * (0.5 - 0.1) / 1.25;
        assert!(((dx * dx + dz * dz).sqrt() as f64 - 0.5 * a * t * t).abs() < 1e-4);
    }

    #[test]
    fn the_f32_single_piece_path_agrees_with_the_general_step() {
        // A rough map (hash heights) and moving drops everywhere: where the single-piece path takes a drop, the
        // general step (forced by naming the triangle) gives the same place and velocity to f32 rounding.
        let (w, h) = (33, 33);
        let hash = |i: u64| ((i.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 40) as f32) / (1u64 << 24) as f32;
        let data = (0..w * h).map(|i| 3.0 * hash(i as u64)).collect();
        let map = HeightMap::new(w, h, data, 0.5).unwrap();
        let c = ctx(&map, 0.1, RunoffModel::Plane);
        let (mut fast, mut general) = (0, 0);
        for k in 0..20_000u64 {
            let p0 = [15.9 * hash(3 * k + 1), 0.0, 15.9 * hash(3 * k + 2)];
            let speed = 4.0 * hash(3 * k + 3);
            let dir = std::f32::consts::TAU * hash(7 * k + 5);
            let v0 = [speed * dir.cos(), 0.0, speed * dir.sin()];
            let (mut pa, mut va) = (p0, v0);
            if !plane_piece(&c, &mut pa, &mut va, 1.0 / 60.0) {
                general += 1;
                assert_eq!((pa, va), (p0, v0), "nothing written when declined");
                continue;
            }
            fast += 1;
            let tri = locate(&map, p0[0], p0[2]);
            let (mut pb, mut vb) = (p0, v0);
            let s = ground_step(&c, &mut pb, &mut vb, [0.0, 0.0], 1.0 / 60.0, tri);
            assert_eq!(s, GroundStep { left_after: None, capped: false });
            for i in 0..3 {
                assert!((pa[i] - pb[i]).abs() < 2e-5, "{k}: position {pa:?} vs {pb:?}");
                assert!((va[i] - vb[i]).abs() < 2e-4 * (1.0 + vb[i].abs()), "{k}: velocity {va:?} vs {vb:?}");
            }
            assert_eq!(locate(&map, pa[0], pa[2]), tri, "{k}: it stayed on its triangle");
        }
        assert!(fast > 5_000 && general > 1_000, "both paths exercised: {fast} single-piece, {general} general");
    }

    #[test]
    fn the_lanes_answer_bit_for_bit_as_one_drop_at_a_time() {
        // Maps of hashed heights with and without nodata, cells of 0.5 and 1.3 m; drops moving, at rest on gentle and steep
        // triangles, and off the grid, eight at a time against `plane_piece` and `ground_step` one by one.
        let hash = |i: u64| ((i.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 40) as f32) / (1u64 << 24) as f32;
        let (mut moved, mut held, mut declined) = (0, 0, 0);
        for (cell, holes) in [(0.5f32, false), (1.3, true)] {
            let (w, h) = (33, 29);
            let data = (0..w * h).map(|i| 0.3 * hash(i as u64 + 99)).collect();
            let mut map = HeightMap::new(w, h, data, cell).unwrap();
            if holes {
                let mask = (0..w * h).map(|i| hash(i as u64 + 7) < 0.05).collect();
                map = map.with_nodata(mask).unwrap();
            }
            let c = ctx(&map, 0.3, RunoffModel::Plane);
            let extent = [cell * (w - 1) as f32, cell * (h - 1) as f32];
            for g in 0..3000u64 {
                let mut pos = [[0.0f32; 8]; 3];
                let mut vel = [[0.0f32; 8]; 3];
                for k in 0..8 {
                    let i = 8 * g + k as u64;
                    pos[0][k] = (1.1 * hash(5 * i) - 0.05) * extent[0];
                    pos[2][k] = (1.1 * hash(5 * i + 1) - 0.05) * extent[1];
                    pos[1][k] = hash(5 * i + 2);
                    if hash(5 * i + 3) < 0.7 {
                        let (speed, dir) = (3.0 * hash(5 * i + 4), std::f32::consts::TAU * hash(7 * i));
                        vel[0][k] = speed * dir.cos();
                        vel[2][k] = speed * dir.sin();
                    }
                }
                let (mut pl, mut vl) = (pos, vel);
                let ran = plane_piece_lanes(&c, &mut pl, &mut vl, 1.0 / 60.0);
                let (mut ph, mut vh) = (pos, vel);
                let rest = held_lanes(&c, &mut ph, &mut vh);
                assert_eq!(ran & rest, 0, "moving and held lanes are apart");
                for k in 0..8 {
                    let lane = |p: &[[f32; 8]; 3]| [p[0][k], p[1][k], p[2][k]];
                    let (mut p1, mut v1) = (lane(&pos), lane(&vel));
                    let one = plane_piece(&c, &mut p1, &mut v1, 1.0 / 60.0);
                    assert_eq!(ran >> k & 1 == 1, one, "group {g} lane {k}");
                    let bits = |a: [f32; 3]| a.map(f32::to_bits);
                    assert_eq!((bits(lane(&pl)), bits(lane(&vl))), (bits(p1), bits(v1)), "group {g} lane {k}");
                    if rest >> k & 1 == 1 {
                        let (mut p2, mut v2) = (lane(&pos), lane(&vel));
                        let s = ground_step(&c, &mut p2, &mut v2, [0.0, 0.0], 1.0 / 60.0, None);
                        assert_eq!(s, GroundStep { left_after: None, capped: false });
                        assert_eq!((bits(lane(&ph)), bits(lane(&vh))), (bits(p2), bits(v2)), "group {g} lane {k}");
                        held += 1;
                    } else {
                        assert_eq!((lane(&ph), lane(&vh)), (lane(&pos), lane(&vel)), "untouched");
                    }
                    moved += one as u32;
                    declined += (!one && rest >> k & 1 == 0) as u32;
                }
            }
        }
        assert!(moved > 10_000 && held > 1_000 && declined > 3_000, "{moved} moved, {held} held, {declined} declined");
    }

    #[test]
    fn roots() {
        assert_eq!(first_exit(0.0, 1.0, -0.5, 1.0), Some(0.5));
        assert_eq!(first_exit(0.0, -1.0, -0.5, 1.0), None);
        assert_eq!(first_exit(0.5, 0.0, -0.5, 2.0), Some(1.0));
        assert_eq!(first_exit(0.0, 1.0, 1e-9, 1.0), Some(0.0));
        assert_eq!(first_exit(1.0, -1.0, 0.0, 2.0), Some(1.0));
        assert!(first_exit(-1.0, 1.0, -0.5, 2.0).is_none(), "decelerates before the edge");
    }
}
