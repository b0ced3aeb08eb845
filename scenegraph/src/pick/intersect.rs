//! Exact primitive tests: the watertight ray–triangle test with one tie rule, closest points, and the separating
//! axis tests used by bounds picks and collision.

use glam::{DVec3, Vec3, Vec3A, Vec3Swizzles};

/// A ray prepared for the watertight test of Woop, Benthin and Wald (JCGT 2013): the axes are permuted so that the
/// direction's largest component is z, and a shear maps the ray onto the z axis.
///
/// The permutation and shear are one matrix applied to `v − origin`: each projected coordinate has exactly two
/// non-zero terms (a 1 and a shear factor, or the single `1/d_z`), so it rounds exactly as the paper's
/// `p[kx] − S_x·p[kz]` does; what watertightness needs is only that a vertex projects the same way in every
/// triangle, which any fixed per-ray map gives.
#[derive(Clone, Copy, Debug)]
pub(crate) struct WatertightRay {
    origin: Vec3A,
    /// Columns of the projection: the images of the x, y and z components of `v − origin`.
    columns: [Vec3A; 3],
}

/// A ray–triangle hit: the ray parameter and the barycentric weights of the three vertices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct TriangleHit {
    pub(crate) t: f32,
    pub(crate) weights: [f32; 3],
}

impl WatertightRay {
    /// `dir` must be finite and non-zero.
    pub(crate) fn new(origin: Vec3, dir: Vec3) -> Self {
        let a = dir.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if dir[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        let (sx, sy, sz) = (dir[kx] / dir[kz], dir[ky] / dir[kz], 1.0 / dir[kz]);
        let mut columns = [Vec3A::ZERO; 3];
        columns[kx].x = 1.0;
        columns[kz].x = -sx;
        columns[ky].y = 1.0;
        columns[kz].y = -sy;
        columns[kz].z = sz;
        Self { origin: origin.into(), columns }
    }

    /// The sheared, projected position of a vertex relative to the ray (x, y in the ray's plane, z along it).
    #[inline(always)]
    fn project(&self, v: Vec3) -> Vec3A {
        let p = Vec3A::from(v) - self.origin;
        let [c0, c1, c2] = self.columns;
        c0 * p.x + c1 * p.y + c2 * p.z
    }

    /// Two-sided watertight intersection with `t` in `[t_min, t_max]`.
    ///
    /// The edge functions are evaluated in f64 from the f32 projected vertices, so their signs are exact and a shared
    /// edge has exactly opposite values in its two triangles: a ray never slips between them. A ray exactly through
    /// an edge or a vertex (an edge function exactly zero) counts as inside every triangle it touches; picking then
    /// reports that crossing once (see the tool's tie rule). Degenerate triangles (zero projected area) never hit.
    #[inline(always)]
    pub(crate) fn intersect(&self, v0: Vec3, v1: Vec3, v2: Vec3, t_min: f32, t_max: f32) -> Option<TriangleHit> {
        let (a, b, c) = (self.project(v0), self.project(v1), self.project(v2));
        // Weight of v0 from edge v1→v2, of v1 from v2→v0, of v2 from v0→v1. In f32 first; where a value is within
        // its rounding bound of zero, all three are recomputed in f64, whose products of f32 values are exact, so
        // every sign used below is the exact sign.
        let (p0, q0) = (c.x * b.y, c.y * b.x);
        let (p1, q1) = (a.x * c.y, a.y * c.x);
        let (p2, q2) = (b.x * a.y, b.y * a.x);
        let (mut u, mut v, mut w) = ((p0 - q0) as f64, (p1 - q1) as f64, (p2 - q2) as f64);
        const BOUND: f32 = 4.0 * f32::EPSILON;
        if (u as f32).abs() <= BOUND * (p0.abs() + q0.abs())
            || (v as f32).abs() <= BOUND * (p1.abs() + q1.abs())
            || (w as f32).abs() <= BOUND * (p2.abs() + q2.abs())
        {
            let (a2, b2, c2) = (a.xy().as_dvec2(), b.xy().as_dvec2(), c.xy().as_dvec2());
            u = c2.x * b2.y - c2.y * b2.x;
            v = a2.x * c2.y - a2.y * c2.x;
            w = b2.x * a2.y - b2.y * a2.x;
        }
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 {
            return None;
        }
        let t = (u * a.z as f64 + v * b.z as f64 + w * c.z as f64) / det;
        let t = t as f32;
        if !(t >= t_min && t <= t_max) {
            return None;
        }
        Some(TriangleHit { t, weights: [(u / det) as f32, (v / det) as f32, (w / det) as f32] })
    }
}

/// Closest points between segments `p0 + s·d0` and `p1 + t·d1`, with `s`, `t` in `[0, s_max]`, `[0, t_max]`
/// (infinite maxima give rays). Returns `(s, t)`. In f64: products of dot products of far coordinates overflow f32
/// long before f64.
pub(crate) fn closest_segment_segment(
    p0: DVec3,
    d0: DVec3,
    s_max: f64,
    p1: DVec3,
    d1: DVec3,
    t_max: f64,
) -> (f64, f64) {
    let tiny = f32::EPSILON as f64;
    let r = p0 - p1;
    let a = d0.dot(d0);
    let e = d1.dot(d1);
    let f = d1.dot(r);
    let clamp_t = |t: f64| t.clamp(0.0, t_max);
    let clamp_s = |s: f64| s.clamp(0.0, s_max);
    if a <= tiny && e <= tiny {
        return (0.0, 0.0);
    }
    if a <= tiny {
        return (0.0, clamp_t(f / e));
    }
    let c = d0.dot(r);
    if e <= tiny {
        return (clamp_s(-c / a), 0.0);
    }
    let b = d0.dot(d1);
    let denom = a * e - b * b;
    let mut s = if denom > 0.0 { clamp_s((b * f - c * e) / denom) } else { 0.0 };
    let mut t = (b * s + f) / e;
    if t < 0.0 {
        t = 0.0;
        s = clamp_s(-c / a);
    } else if t > t_max {
        t = t_max;
        s = clamp_s((b * t_max - c) / a);
    }
    (s, t)
}

/// The point of triangle `abc` closest to `p`, with its barycentric weights (Ericson, Real-Time Collision Detection).
/// Computed in f64, so that triangles spanning the f32 range give a finite point on them.
pub(crate) fn closest_point_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> (Vec3, [f32; 3]) {
    let (q, w) = closest_point_triangle_f64(p.as_dvec3(), a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
    (q.as_vec3(), w.map(|w| w as f32))
}

fn closest_point_triangle_f64(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> (DVec3, [f64; 3]) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0]);
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, [1.0 - v, v, 0.0]);
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, [1.0 - w, 0.0, w]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, [0.0, 1.0 - w, w]);
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (a + ab * v + ac * w, [1.0 - v - w, v, w])
}

/// Closest points between the segment `p + s·d` (`s` in `[0, s_max]`) and triangle `abc`: `(s, point on triangle,
/// weights)`. Exact where the segment crosses the triangle (distance 0).
pub(crate) fn closest_segment_triangle(p: Vec3, d: Vec3, s_max: f32, tri: [Vec3; 3]) -> (f32, Vec3, [f32; 3]) {
    let [a, b, c] = tri;
    if d.length_squared() > 0.0 {
        let wr = WatertightRay::new(p, d);
        if let Some(h) = wr.intersect(a, b, c, 0.0, s_max) {
            let [wa, wb, wc] = h.weights.map(|w| w as f64);
            let q = a.as_dvec3() * wa + b.as_dvec3() * wb + c.as_dvec3() * wc;
            return (h.t, q.as_vec3(), h.weights);
        }
    }
    // The closest of the edges' and the ends' candidates, distances in f64 (far vertices overflow f32 squares);
    // the first candidate stands when every distance is NaN, so the answer is always a point of the triangle.
    let mut best: Option<(f64, f32, Vec3, [f32; 3])> = None;
    let mut consider = |s: f32, q: Vec3, wts: [f32; 3]| {
        let dist = (p.as_dvec3() + d.as_dvec3() * s as f64 - q.as_dvec3()).length_squared();
        if best.is_none_or(|b| dist < b.0) {
            best = Some((dist, s, q, wts));
        }
    };
    for (i, (e0, e1)) in [(a, b), (b, c), (c, a)].into_iter().enumerate() {
        let (e0, e1) = (e0.as_dvec3(), e1.as_dvec3());
        let (s, t) = closest_segment_segment(p.as_dvec3(), d.as_dvec3(), s_max as f64, e0, e1 - e0, 1.0);
        let mut wts = [0.0; 3];
        wts[i] = (1.0 - t) as f32;
        wts[(i + 1) % 3] = t as f32;
        consider(s as f32, (e0 + (e1 - e0) * t).as_vec3(), wts);
    }
    for s in [0.0, s_max] {
        if s.is_finite() {
            let (q, wts) = closest_point_triangle((p.as_dvec3() + d.as_dvec3() * s as f64).as_vec3(), a, b, c);
            consider(s, q, wts);
        }
    }
    let (_, s, q, w) = best.expect("three edge candidates");
    (s, q, w)
}

/// The interval of `pts` projected on `axis`, and a bound of the rounding of those projections.
fn project_interval(axis: DVec3, pts: &[DVec3]) -> (f64, f64, f64) {
    let abs = axis.abs();
    pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY, 0.0), |(lo, hi, err), p| {
        let d = axis.dot(*p);
        (lo.min(d), hi.max(d), err.max(abs.dot(p.abs())))
    })
}

/// Whether the projections of `a` and `b` on `axis` are apart by more than their rounding: any non-zero axis may
/// separate, however short (only parallel edges give a zero one), and within rounding the sets count as touching,
/// so a test across scales (a 1e38 triangle, a 1 m box) errs towards a hit, never a miss.
fn separated_on(axis: DVec3, a: &[DVec3], b: &[DVec3]) -> bool {
    if axis == DVec3::ZERO {
        return false;
    }
    let (a0, a1, ea) = project_interval(axis, a);
    let (b0, b1, eb) = project_interval(axis, b);
    let slack = (ea + eb) * (4.0 * f64::EPSILON);
    a1 + slack < b0 || b1 + slack < a0
}

/// Whether two triangles share a point (separating axis test over both normals and the nine edge cross products).
/// In f64: edges of f32 triangles are exact there, and coordinates across the f32 range do not overflow.
pub(crate) fn triangles_intersect(t0: [Vec3; 3], t1: [Vec3; 3]) -> bool {
    let (t0, t1) = (t0.map(Vec3::as_dvec3), t1.map(Vec3::as_dvec3));
    let e0 = [t0[1] - t0[0], t0[2] - t0[1], t0[0] - t0[2]];
    let e1 = [t1[1] - t1[0], t1[2] - t1[1], t1[0] - t1[2]];
    let n0 = e0[0].cross(e0[1]);
    let n1 = e1[0].cross(e1[1]);
    if n0 == DVec3::ZERO || n1 == DVec3::ZERO {
        return false;
    }
    if separated_on(n0, &t0, &t1) || separated_on(n1, &t0, &t1) {
        return false;
    }
    for a in e0 {
        for b in e1 {
            if separated_on(a.cross(b), &t0, &t1) {
                return false;
            }
        }
    }
    // Coplanar triangles: the in-plane edge normals decide.
    if n0.cross(n1).length_squared() <= 1e-12 * n0.length_squared() * n1.length_squared() {
        for e in e0.iter().chain(e1.iter()) {
            if separated_on(n0.cross(*e), &t0, &t1) {
                return false;
            }
        }
    }
    true
}

/// Whether triangle `tri` overlaps the box `[lo, hi]` (Akenine-Möller's separating axis test), in f64 as
/// [`triangles_intersect`] is.
pub(crate) fn triangle_box_overlap(tri: [Vec3; 3], lo: Vec3, hi: Vec3) -> bool {
    let corners = crate::math::bounds::BoundingBox { lower: lo, upper: hi }.corners().map(Vec3::as_dvec3);
    let tri = tri.map(Vec3::as_dvec3);
    for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
        if separated_on(axis, &tri, &corners) {
            return false;
        }
    }
    let e = [tri[1] - tri[0], tri[2] - tri[1], tri[0] - tri[2]];
    if separated_on(e[0].cross(e[1]), &tri, &corners) {
        return false;
    }
    for edge in e {
        for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
            if separated_on(edge.cross(axis), &tri, &corners) {
                return false;
            }
        }
    }
    true
}

/// Whether the segment `p + s·d`, `s` in `[0, s_max]`, meets the box; returns the entry parameter.
pub(crate) fn segment_box(p: Vec3, d: Vec3, s_max: f32, lo: Vec3, hi: Vec3) -> Option<f32> {
    let mut t0 = 0.0f32;
    let mut t1 = s_max;
    for k in 0..3 {
        if d[k] == 0.0 {
            if p[k] < lo[k] || p[k] > hi[k] {
                return None;
            }
        } else {
            let inv = 1.0 / d[k];
            let (mut a, mut b) = ((lo[k] - p[k]) * inv, (hi[k] - p[k]) * inv);
            if a > b {
                std::mem::swap(&mut a, &mut b);
            }
            t0 = t0.max(a);
            t1 = t1.min(b);
            if t0 > t1 {
                return None;
            }
        }
    }
    Some(t0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_segment_beside_a_far_triangle_gets_a_point_of_the_triangle() {
        // Squared distances overflowed f32: no candidate won and the origin came back as the triangle's point.
        let m = f32::MAX;
        let tri = [Vec3::new(-m, m, -m), Vec3::new(m, m, -m), Vec3::new(m, m, m)];
        let (s, q, w) = closest_segment_triangle(Vec3::ZERO, Vec3::NEG_Z, 10.0, tri);
        let on = tri[0].as_dvec3() * w[0] as f64 + tri[1].as_dvec3() * w[1] as f64 + tri[2].as_dvec3() * w[2] as f64;
        assert!((0.0..=10.0).contains(&s) && q.y == m, "{s} {q:?}");
        assert!(on.distance(q.as_dvec3()) <= 1e-6 * m as f64, "{q:?} {w:?}");
    }

    #[test]
    fn separating_axes_hold_at_every_scale() {
        // A tilted triangle (plane z = x + y) and a box above its middle: only the normal separates them.
        let tri = |s: f32| [Vec3::ZERO, Vec3::new(s, 0.0, s), Vec3::new(0.0, s, s)];
        for s in [1e-6f32, 1.0, 1e30] {
            let (c, h) = (Vec3::new(0.25, 0.25, 0.8) * s, Vec3::splat(0.05 * s));
            assert!(!triangle_box_overlap(tri(s), c - h, c + h), "scale {s}");
            let on = Vec3::new(0.25, 0.25, 0.5) * s;
            assert!(triangle_box_overlap(tri(s), on - h, on + h), "scale {s}");
        }
        // Edges that overflow f32: the origin lies on the edge ab, (0, 1e37, -1e37) far off the plane.
        let huge = [Vec3::splat(-3e38), Vec3::splat(3e38), Vec3::new(3e38, -3e38, 0.0)];
        assert!(triangle_box_overlap(huge, Vec3::splat(-5.0), Vec3::splat(5.0)));
        let off = Vec3::new(0.0, 1e37, -1e37);
        assert!(!triangle_box_overlap(huge, off - 1.0, off + 1.0));
        let small = [Vec3::new(-1.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 1.0)];
        assert!(triangles_intersect(huge, small) && !triangles_intersect(huge, small.map(|p| p + off)));
    }

    #[test]
    fn closest_points_on_triangles_spanning_the_f32_range_are_finite() {
        let (a, b, c) = (Vec3::splat(-3e38), Vec3::splat(3e38), Vec3::new(3e38, -3e38, 0.0));
        let (q, w) = closest_point_triangle(Vec3::ZERO, a, b, c);
        assert!(q.is_finite() && w.iter().all(|w| w.is_finite()), "{q:?} {w:?}");
        assert!(q.length() < 1e34, "the origin lies on the edge ab: {q:?}");
        let (s, t) = closest_segment_segment(
            DVec3::splat(-3e38),
            DVec3::splat(6e37),
            10.0,
            DVec3::new(3e38, -3e38, 0.0),
            DVec3::new(-6e37, 6e37, 0.0),
            10.0,
        );
        assert!(s.is_finite() && t.is_finite() && (s - 5.0).abs() < 1e-3 && (t - 5.0).abs() < 1e-3, "{s} {t}");
    }

    #[test]
    fn watertight_hits_inside_and_misses_outside() {
        let r = WatertightRay::new(Vec3::new(0.25, 0.25, 1.0), -Vec3::Z);
        let h = r.intersect(Vec3::ZERO, Vec3::X, Vec3::Y, 0.0, f32::INFINITY).unwrap();
        assert!((h.t - 1.0).abs() < 1e-6);
        assert!((h.weights[0] - 0.5).abs() < 1e-6 && (h.weights[1] - 0.25).abs() < 1e-6);
        // Back face too (two-sided).
        assert!(r.intersect(Vec3::ZERO, Vec3::Y, Vec3::X, 0.0, f32::INFINITY).is_some());
        let miss = WatertightRay::new(Vec3::new(0.75, 0.75, 1.0), -Vec3::Z);
        assert!(miss.intersect(Vec3::ZERO, Vec3::X, Vec3::Y, 0.0, f32::INFINITY).is_none());
        // Degenerate triangle never hits.
        assert!(r.intersect(Vec3::ZERO, Vec3::X, Vec3::X * 2.0, 0.0, f32::INFINITY).is_none());
        // t range.
        assert!(r.intersect(Vec3::ZERO, Vec3::X, Vec3::Y, 0.0, 0.5).is_none());
    }

    #[test]
    fn a_ray_through_a_shared_edge_or_vertex_never_slips_through() {
        // A fan of 6 triangles around the origin, and a square split along its diagonal.
        let mut fan = Vec::new();
        for i in 0..6 {
            let a0 = i as f32 * std::f32::consts::TAU / 6.0;
            let a1 = (i + 1) as f32 * std::f32::consts::TAU / 6.0;
            fan.push([Vec3::ZERO, Vec3::new(a0.cos(), a0.sin(), 0.0), Vec3::new(a1.cos(), a1.sin(), 0.0)]);
        }
        let square = [[Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0)], [Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0), Vec3::Y]];
        for dir in [-Vec3::Z, Vec3::Z, Vec3::new(0.3, -0.2, -1.0), Vec3::new(-0.5, 0.7, 1.0)] {
            for (tris, target) in [(&fan[..], Vec3::ZERO), (&square[..], Vec3::splat(0.5).with_z(0.0))] {
                let origin = target - dir * 2.0;
                let r = WatertightRay::new(origin, dir);
                let hits: Vec<TriangleHit> =
                    tris.iter().filter_map(|t| r.intersect(t[0], t[1], t[2], 0.0, f32::INFINITY)).collect();
                // Never a crack. A ray exactly through the point (axis-aligned here, so the origin is exact) is
                // reported by every triangle touching it, with a zero weight (the tool merges them into one
                // crossing); a slanted ray's rounded origin passes just beside it, through exactly one triangle.
                let exact = dir.x == 0.0 && dir.y == 0.0;
                let touching = if target == Vec3::ZERO { 6 } else { 2 };
                if exact {
                    assert_eq!(hits.len(), touching, "dir {dir:?} target {target:?}");
                    assert!(hits.iter().all(|h| h.weights.contains(&0.0)));
                } else {
                    assert!(!hits.is_empty(), "dir {dir:?} target {target:?}");
                    assert!(hits.len() == 1 || hits.iter().all(|h| h.weights.contains(&0.0)));
                }
            }
        }
    }

    #[test]
    fn closest_points_and_sat() {
        let (s, t) = closest_segment_segment(
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::X,
            2.0,
            DVec3::new(1.0, -1.0, 0.0),
            DVec3::Y,
            2.0,
        );
        assert!((s - 1.0).abs() < 1e-6 && (t - 1.0).abs() < 1e-6);
        let (q, w) = closest_point_triangle(Vec3::new(0.2, 0.2, 3.0), Vec3::ZERO, Vec3::X, Vec3::Y);
        assert!((q - Vec3::new(0.2, 0.2, 0.0)).length() < 1e-6 && (w[0] - 0.6).abs() < 1e-6);
        let t0 = [Vec3::ZERO, Vec3::X, Vec3::Y];
        assert!(triangles_intersect(
            t0,
            [Vec3::new(0.2, 0.2, -1.0), Vec3::new(0.2, 0.2, 1.0), Vec3::new(0.3, 0.9, 1.0)]
        ));
        assert!(!triangles_intersect(
            t0,
            [Vec3::new(0.2, 0.2, 0.1), Vec3::new(0.9, 0.2, 1.0), Vec3::new(0.3, 0.9, 1.0)]
        ));
        assert!(triangle_box_overlap(t0, Vec3::new(0.1, 0.1, -0.1), Vec3::new(0.2, 0.2, 0.1)));
        assert!(!triangle_box_overlap(t0, Vec3::splat(0.1), Vec3::splat(0.2)));
        assert!(!triangle_box_overlap(t0, Vec3::splat(0.6), Vec3::splat(0.7)));
        assert_eq!(segment_box(Vec3::new(-1.0, 0.5, 0.5), Vec3::X, 5.0, Vec3::ZERO, Vec3::ONE), Some(1.0));
    }
}
