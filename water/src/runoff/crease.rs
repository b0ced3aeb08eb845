//! Runoff along a crease: an edge both of whose triangles slope into it (a valley line of the mesh).
//!
//! A drop on such an edge is pushed across it from either side, so piece by piece it would cross back and forth in
//! pieces of no length until its splits ran out. Held by both planes, it moves along the edge as along an inclined
//! line: with `m` the edge's slope (rise per horizontal metre along its direction `e`) and `v` the horizontal speed
//! along `e`,
//!
//! ```text
//! a = − g (m + µ sign v) / (1 + m²)        moving
//! a = − g (m − µ sign m) / (1 + m²)        at rest with |m| > µ (downhill); at rest with |m| ≤ µ it stays
//! ```
//!
//! the plane model's law with the line's slope for the plane's (gravity along the line, the normal force that of
//! gravity across it). A piece ends at the edge's end vertex (where the drop takes up the general step again, on
//! the triangle it moves into) or where friction stops it.

use terrain::HeightMap;
use terrain::facet::{Facet, locate};

use super::{RunoffContext, Tri, acceleration, edge_functions, exit_time, first_exit, project};
use crate::params::RunoffModel;

/// A grid edge seen as a line: its first vertex (world x, z), unit horizontal direction, horizontal length and slope.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Line {
    origin: [f64; 2],
    dir: [f64; 2],
    len: f64,
    slope: f64,
}

/// Edge `edge` of triangle `tri` (numbered as [`super::exit_time`] numbers them) as a line.
fn edge_line(map: &HeightMap, (cx, cz, which): Tri, edge: usize) -> Line {
    // The edge's ends in cell-local (u along x, s along z).
    let (a, b) = match (which, edge) {
        (0, 0) => ((0, 0), (0, 1)),
        (0, 1) => ((0, 1), (1, 1)),
        (1, 0) => ((0, 0), (1, 0)),
        (1, 1) => ((1, 0), (1, 1)),
        _ => ((0, 0), (1, 1)),
    };
    let (w, c) = (map.width(), map.cell_size() as f64);
    let height = |(u, s): (usize, usize)| map.data()[(cz + s) * w + cx + u] as f64;
    let at = |(u, s): (usize, usize)| [(cx + u) as f64 * c, (cz + s) as f64 * c];
    let (p, q) = (at(a), at(b));
    let d = [q[0] - p[0], q[1] - p[1]];
    let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
    Line { origin: p, dir: [d[0] / len, d[1] / len], len, slope: (height(b) - height(a)) / len }
}

/// How soon a drop that crossed into a crease's far side must come back across for the crossing to count as the
/// crease holding it, seconds. Its speed across the edge carries it into the far triangle and the far plane brings
/// it back, slower, and the near plane again, each bounce shorter (a tenth as long, typically) until it slides
/// along the edge: left to the pieces, that series used up a drop's splits within a thousandth of a second (4,400
/// drops of the 513² demo's 100,000 a step). A bounce this short goes at most `a t²/8` deep, well under a
/// millimetre for any slope, and its speed across the edge (`a t / 2`, a few centimetres a second) is what the
/// series loses anyway.
const CAPTURE_TIME: f64 = 0.01;

/// Whether the drop at `p` that has just crossed edge `edge` of triangle `a` into triangle `b` (velocity `v` on
/// `b`'s plane, `left` seconds of the step to go) is in a crease: `b` sends it back across that edge, at once or
/// within [`CAPTURE_TIME`] (and within the step), and, its speed across the edge spent, both planes push it onto the
/// edge. The plane model without wind shear only.
#[allow(clippy::too_many_arguments)]
pub(super) fn crease(
    ctx: &RunoffContext<'_>,
    (a, fa): (Tri, &Facet),
    (b, fb): (Tri, &Facet),
    edge: usize,
    p: [f64; 2],
    v: [f64; 2],
    left: f64,
) -> Option<Line> {
    if ctx.model != RunoffModel::Plane || ctx.shear != 0.0 {
        return None;
    }
    let (map, c) = (ctx.map, ctx.map.cell_size() as f64);
    let (ga, gb) = ([fa.gx as f64, fa.gz as f64], [fb.gx as f64, fb.gz as f64]);
    let back = shared(a, edge);
    let ab = acceleration(ctx, gb, v, [0.0; 2])?;
    let soon = left.min(CAPTURE_TIME);
    let (t_back, through) = exit_time(b, p, v, ab, c, soon);
    if !(t_back <= soon && through == back) {
        return None;
    }
    // Its speed along the edge only (the same on both planes, which share the edge): held if both planes then
    // push it across the edge, out of each into the other.
    let line = edge_line(map, a, edge);
    let e = line.dir;
    let along = v[0] * e[0] + v[1] * e[1];
    let v = [along * e[0], along * e[1]];
    let ab = acceleration(ctx, gb, v, [0.0; 2])?;
    let aa = acceleration(ctx, ga, project(gb, ga, v), [0.0; 2])?;
    (pushes_across(b, back, ab) && pushes_across(a, edge, aa)).then_some(line)
}

/// The number, in the triangle across it, of edge `edge` of triangle `tri` (the diagonal is 2 in both halves; the
/// cell's sides are 0 and 1 in one half and the other).
fn shared((_, _, which): Tri, edge: usize) -> usize {
    match (which, edge) {
        (_, 2) => 2,
        (0, 0) => 1,
        (0, _) => 0,
        (_, 0) => 1,
        _ => 0,
    }
}

/// Whether acceleration `a` (horizontal) points out of triangle `tri` across its edge `edge`.
fn pushes_across((_, _, which): Tri, edge: usize, a: [f64; 2]) -> bool {
    let (nu, ns, _) = edge_functions(which)[edge];
    nu * a[0] + ns * a[1] > 0.0
}

/// How a slide along a line ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum SlideEnd {
    /// At the step's end, on the line.
    Time,
    /// Held at rest by static friction.
    Rest,
    /// At an end vertex, heading along `heading` (horizontal; the way it moves, or from rest the way it starts):
    /// the general step takes up from there.
    Vertex {
        /// The way on.
        heading: [f64; 2],
    },
    /// Out of splits: the rest of the step was one piece, kept within the line.
    Capped,
}

/// Slides a drop along `line` from `p` with horizontal velocity `v` (on the plane of gradient `from`, which holds
/// the line) for up to `left` seconds, counting each piece in `splits`; writes the new position and velocity (along
/// the line) and the time left.
#[allow(clippy::too_many_arguments)]
pub(super) fn slide(
    ctx: &RunoffContext<'_>,
    line: &Line,
    from: [f64; 2],
    p: &mut [f64; 2],
    v: &mut [f64; 2],
    left: &mut f64,
    splits: &mut u32,
) -> SlideEnd {
    let (g, mu, m) = (ctx.g, ctx.mu, line.slope);
    let n2 = 1.0 + m * m;
    let e = line.dir;
    let mut lambda = ((p[0] - line.origin[0]) * e[0] + (p[1] - line.origin[1]) * e[1]).clamp(0.0, line.len);
    // The 3-D velocity projected on the line, as its horizontal speed along `e`.
    let along = v[0] * e[0] + v[1] * e[1];
    let mut s = (along + m * (from[0] * v[0] + from[1] * v[1])) / n2;
    let s_start = s;
    let mut end = SlideEnd::Time;
    while *left > 0.0 {
        let a: f64 = if s != 0.0 {
            -g * (m + mu * s.signum()) / n2
        } else if m.abs() <= mu {
            end = SlideEnd::Rest;
            break;
        } else {
            -g * (m - mu * m.signum()) / n2
        };
        if *splits >= ctx.max_splits {
            // One piece for the rest of the step, kept on the line, friction never turning the motion round.
            let t = *left;
            lambda = (lambda + s * t + 0.5 * a * t * t).clamp(0.0, line.len);
            s = if (s + a * t) * s_start < 0.0 { 0.0 } else { s + a * t };
            *left = 0.0;
            end = SlideEnd::Capped;
            break;
        }
        let t_end = [first_exit(-0.5 * a, -s, -lambda, *left), first_exit(0.5 * a, s, lambda - line.len, *left)]
            .into_iter()
            .flatten()
            .fold(f64::INFINITY, f64::min);
        let t_stop = if s * a < 0.0 { -s / a } else { f64::INFINITY };
        let tau = left.min(t_end).min(t_stop);
        lambda += s * tau + 0.5 * a * tau * tau;
        s += a * tau;
        *left -= tau;
        if tau == t_stop && t_stop <= t_end {
            *splits += 1;
            s = 0.0;
            continue;
        }
        if tau == t_end {
            if tau > 0.0 {
                *splits += 1;
            }
            // The end reached: the upper one moving up the line (or starting up it from rest), else the lower.
            let up = if s != 0.0 { s > 0.0 } else { a > 0.0 };
            lambda = if up { line.len } else { 0.0 };
            let sign = if up { 1.0 } else { -1.0 };
            end = SlideEnd::Vertex { heading: [sign * e[0], sign * e[1]] };
            break;
        }
    }
    let lambda = lambda.clamp(0.0, line.len);
    *p = [line.origin[0] + lambda * e[0], line.origin[1] + lambda * e[1]];
    *v = if end == SlideEnd::Rest { [0.0, 0.0] } else { [s * e[0], s * e[1]] };
    end
}

/// The triangle a drop at a vertex `p` heading along `heading` (unit, horizontal) moves into (a thousandth of a cell
/// along its way), if on the map.
pub(super) fn entered(map: &HeightMap, p: [f64; 2], heading: [f64; 2]) -> Option<Tri> {
    let k = 1e-3 * map.cell_size() as f64;
    locate(map, (p[0] + heading[0] * k) as f32, (p[1] + heading[1] * k) as f32)
}
