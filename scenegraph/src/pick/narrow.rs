//! The narrow phase: a pick shape against one instance's geometry, in the geometry's local frame through its BVH
//! (rays and segments exactly by the watertight test, cones and cylinders by distance, volumes by overlap), and the
//! broad phase's conservative axis-against-box test.

use glam::{DMat3, DMat4, DVec3, Mat3, Mat4, Vec3, Vec4};

use super::bvh::{SlabRay, prefetch_slice};
use super::cache::GeometryBvh;
use super::info::IntersectionInfo;
use super::intersect::{
    WatertightRay, closest_point_triangle, closest_segment_segment, closest_segment_triangle, segment_box,
    triangle_box_overlap,
};
use super::shape::{Axis, PickShape};
use crate::geometry::array::{GeometryArray, PrimitiveClass};
use crate::math::bounds::{BoundingBox, Bounds};

/// How far past its ends (in its own parameter, 0 to 1) a segment's hit may round and still count: a few units of
/// f32 rounding, as Java3D's `[−EPS, 1 + EPS]` on the unnormalised segment.
const SEGMENT_END_TOLERANCE: f32 = 4.0 * f32::EPSILON;

/// The smallest axis parameter at which the axis's radius tube may reach the box (conservative), if it may.
pub(crate) fn axis_meets_box(axis: &Axis, lo: Vec3, hi: Vec3) -> Option<f32> {
    let far = if axis.len.is_finite() { axis.len } else { far_param(axis, lo, hi) };
    let grow = axis.radius_at(far.max(0.0));
    let g = Vec3::splat(grow * 1.0001 + 1e-6 * (lo.abs().max(hi.abs()).max_element() + 1.0));
    segment_box(axis.origin, axis.dir, axis.len, lo - g, hi + g)
}

/// The largest axis parameter of the box's corners (how far along the axis it reaches).
pub(crate) fn far_param(axis: &Axis, lo: Vec3, hi: Vec3) -> f32 {
    let c = (lo + hi) * 0.5;
    let e = (hi - lo) * 0.5;
    (c - axis.origin).dot(axis.dir) + e.dot(axis.dir.abs())
}

/// Every primitive hit of one geometry of one instance.
pub(crate) fn narrow_phase(
    shape: &PickShape,
    tolerance: f32,
    world64: &DMat4,
    inverse64: &DMat4,
    g: &GeometryArray,
    bvh: &GeometryBvh,
    all: bool,
) -> Vec<IntersectionInfo> {
    let mut out = Vec::new();
    let (world, inv) = (&world64.as_mat4(), inverse64.as_mat4());
    let d = g.data();
    let n = bvh.arity();
    let mut normal_m: Option<Option<Mat3>> = None;
    let mut push = |prim: usize, weights: Vec<f32>, point: DVec3, distance: f64| {
        let normal_m = *normal_m.get_or_insert_with(|| {
            if d.format().normals { crate::math::transform::normal_matrix(*world) } else { None }
        });
        let idx: Vec<u32> = bvh.prims[prim * n..prim * n + n].to_vec();
        let lerp3 = |f: &dyn Fn(usize) -> Option<Vec4>| -> Option<Vec4> {
            let mut acc = Vec4::ZERO;
            for (k, &i) in idx.iter().enumerate() {
                acc += f(i as usize)? * weights[k];
            }
            Some(acc)
        };
        let normal = lerp3(&|i| d.normal(i).map(|v| v.extend(0.0)))
            .map(|v| normal_m.map_or(v.truncate(), |m: Mat3| m * v.truncate()).normalize_or_zero());
        let color = lerp3(&|i| d.color(i));
        let tex_coord = lerp3(&|i| d.tex_coord(0, i).map(|v| v.extend(0.0))).map(|v| v.truncate());
        out.push(IntersectionInfo {
            geometry_index: 0,
            geometry: None,
            primitive_index: prim,
            vertex_indices: idx,
            weights,
            point,
            distance,
            normal,
            color,
            tex_coord,
        });
    };
    if let Some(axis) = shape.axis(tolerance) {
        if axis.exact && bvh.class == PrimitiveClass::Triangles {
            // Ray or segment against triangles: the watertight test in local space. The shape is moved there in
            // f64 (components within the rounding of that move of zero are zero, so a ray through a border vertex
            // or edge as the graph places it lies on it), then rounded to f32 for the test. A ray's local direction
            // keeps the world's parameter, so t is the world distance. A segment runs from its local start to its
            // local end (unnormalised, as Java3D's), t in [0, 1] with ends inclusive to the rounding of its set-up,
            // so a segment ending or starting exactly on the surface hits it. Hits' distances are recomputed in f64
            // on the local triangle's plane.
            let p = axis.precise;
            let o64 = snap_point(inverse64, p.origin);
            let (dir64, t_min, mut t_max) = match p.end {
                Some(end) => (snap_point(inverse64, end) - o64, -SEGMENT_END_TOLERANCE, 1.0 + SEGMENT_END_TOLERANCE),
                None => (snap_vector(inverse64, p.dir), 0.0, axis.len),
            };
            let (o, dir) = (o64.as_vec3(), dir64.as_vec3());
            let wr = WatertightRay::new(o, dir);
            let slab = SlabRay::new(o, dir);
            // Closest: only the last hit matters (the range shrinks to each), so no list is kept.
            let mut found: Vec<(usize, f32, [f32; 3])> = Vec::new();
            let mut closest: Option<(usize, f32, [f32; 3])> = None;
            let prefetch = |first: usize, count: usize| {
                if let Some(tris) = bvh.slot_triangles.get(first..first + count) {
                    prefetch_slice(tris);
                }
            };
            bvh.bvh.ray(&slab, t_min, &mut t_max, prefetch, |slot, t_max| {
                let [a, b, c] = bvh.slot_triangles[slot];
                if let Some(h) = wr.intersect(a, b, c, t_min, *t_max) {
                    if all {
                        found.push((slot, h.t, h.weights));
                    } else {
                        *t_max = h.t;
                        closest = Some((slot, h.t, h.weights));
                    }
                }
                true
            });
            let slots = bvh.bvh.slot_primitives();
            for (slot, t32, w) in found.into_iter().chain(closest) {
                let [a, b, c] = bvh.slot_triangles[slot].map(|v| v.as_dvec3());
                let n = (b - a).cross(c - a);
                let denom = n.dot(dir64);
                let t = if denom != 0.0 { n.dot(a - o64) / denom } else { t32 as f64 };
                let t = if t.is_finite() { t } else { t32 as f64 };
                let (point, s) = match p.end {
                    Some(end) => {
                        let u = t.clamp(0.0, 1.0);
                        (if u >= 1.0 { end } else { p.origin + (end - p.origin) * u }, u * p.len)
                    }
                    None => {
                        let s = t.max(0.0);
                        (p.origin + p.dir * s, s)
                    }
                };
                push(slots[slot] as usize, w.to_vec(), point, s);
            }
            if all {
                dedupe_crossings(&mut out, d);
            }
            return out;
        }
        // Tubes and cones (and rays against lines and points): world-space tests on the candidates of a local box
        // query, the box grown by a bound of the local radius. The tests run relative to the axis's origin: the
        // geometry is placed in f64 and rounded after the origin is taken off, so they keep their precision far
        // from the world's origin.
        let base = axis.precise.origin;
        let rel64 = |i: u32| world64.transform_point3(d.coordinate(i as usize).as_dvec3()) - base;
        let rel = |i: u32| rel64(i).as_vec3();
        let axis_rel = Axis { origin: Vec3::ZERO, ..axis };
        let o = inverse64.transform_point3(base).as_vec3();
        let dir = inverse64.transform_vector3(axis.precise.dir).as_vec3();
        let scale = Mat3::from_mat4(inv).to_cols_array().iter().map(|x| x * x).sum::<f32>().sqrt();
        let cand = bvh.bvh.collect(|lo, hi| {
            let far = if axis.len.is_finite() {
                axis.len
            } else {
                let (wlo, whi) = world_box(world, lo, hi);
                far_param(&axis, wlo, whi)
            };
            let r = axis.radius_at(far.max(0.0)) * scale;
            let g = Vec3::splat(r * 1.0001 + 1e-6 * (lo.abs().max(hi.abs()).max_element() + 1.0));
            segment_box(o, dir, axis.len, lo - g, hi + g).is_some()
        });
        let at = |q: Vec3| base + q.as_dvec3();
        for prim in cand {
            let v = &bvh.prims[prim * n..prim * n + n];
            match bvh.class {
                PrimitiveClass::Triangles => {
                    let tri = [rel(v[0]), rel(v[1]), rel(v[2])];
                    if !tri.iter().all(|p| p.is_finite()) {
                        continue; // beyond f32 from the axis: as a non-finite corner, met by nothing
                    }
                    let (s, q, w) = closest_segment_triangle(Vec3::ZERO, axis.dir, axis.len, tri);
                    if (axis_rel.at(s) - q).length() <= axis.radius_at(s) {
                        push(prim, w.to_vec(), at(q), s as f64);
                    }
                }
                PrimitiveClass::Lines => {
                    let (a, b) = (rel64(v[0]), rel64(v[1]));
                    let (dir, len) = (axis.dir.as_dvec3(), axis.len as f64);
                    let (s, t) = closest_segment_segment(DVec3::ZERO, dir, len, a, b - a, 1.0);
                    let q = a + (b - a) * t;
                    if (axis_rel.at(s as f32).as_dvec3() - q).length() <= axis.radius_at(s as f32).max(tolerance) as f64
                    {
                        push(prim, vec![(1.0 - t) as f32, t as f32], base + q, s);
                    }
                }
                PrimitiveClass::Points => {
                    let q = rel(v[0]);
                    let s = q.dot(axis.dir).clamp(0.0, axis.len);
                    if (axis_rel.at(s) - q).length() <= axis.radius_at(s).max(tolerance) {
                        push(prim, vec![1.0], at(q), s as f64);
                    }
                }
            }
        }
        return out;
    }
    // Volumes: a box query in local space, exact tests in world space (a pick point's relative to itself, in f64).
    let Some(q) = shape.volume_box(tolerance) else { return out };
    let (base, vol) = match shape {
        PickShape::Bounds(b) => (DVec3::ZERO, b.clone()),
        PickShape::Point { point } => {
            (*point, Bounds::Sphere(crate::math::bounds::BoundingSphere { center: Vec3::ZERO, radius: tolerance }))
        }
        _ => unreachable!("axis shapes handled above"),
    };
    let rel64 = |i: u32| world64.transform_point3(d.coordinate(i as usize).as_dvec3()) - base;
    let rel = |i: u32| rel64(i).as_vec3();
    let at = |q: Vec3| base + q.as_dvec3();
    let center = vol.center();
    let local_q = box_to_local(&q, inverse64);
    let cand = bvh.bvh.collect(|lo, hi| local_q.intersects_box(&BoundingBox { lower: lo, upper: hi }));
    for prim in cand {
        let v = &bvh.prims[prim * n..prim * n + n];
        match bvh.class {
            PrimitiveClass::Triangles => {
                let tri = [rel(v[0]), rel(v[1]), rel(v[2])];
                if tri.iter().all(|p| p.is_finite()) && volume_meets_triangle(&vol, tri) {
                    let (p, w) = closest_point_triangle(center, tri[0], tri[1], tri[2]);
                    push(prim, w.to_vec(), at(p), p.as_dvec3().distance(center.as_dvec3()));
                }
            }
            PrimitiveClass::Lines => {
                // In f64: the segment's ends and direction may not be finite in f32.
                let (a, b) = (rel64(v[0]), rel64(v[1]));
                if let Some(t) = volume_meets_segment(&vol, a, b) {
                    let (d, c) = (b - a, center.as_dvec3());
                    let (_, t_closest) = closest_segment_segment(c, DVec3::ZERO, 0.0, a, d, 1.0);
                    let t = if vol.contains_point((a + d * t_closest).as_vec3()) { t_closest } else { t };
                    let p = a + d * t;
                    push(prim, vec![(1.0 - t) as f32, t as f32], base + p, p.distance(c));
                }
            }
            PrimitiveClass::Points => {
                let p = rel(v[0]);
                if vol.contains_point(p) {
                    push(prim, vec![1.0], at(p), p.as_dvec3().distance(center.as_dvec3()));
                }
            }
        }
    }
    out
}

/// A world box carried into local space in f64 (its eight corners), rounded outwards to f32.
pub(crate) fn box_to_local(b: &BoundingBox, inverse64: &DMat4) -> BoundingBox {
    if b.is_empty() {
        return *b;
    }
    let (lo, hi) = (b.lower.as_dvec3(), b.upper.as_dvec3());
    let mut min = DVec3::splat(f64::INFINITY);
    let mut max = DVec3::splat(f64::NEG_INFINITY);
    for k in 0..8 {
        let c = DVec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        );
        let p = inverse64.transform_point3(c);
        min = min.min(p);
        max = max.max(p);
    }
    let pad = (max - min).max(min.abs().max(max.abs())) * 1e-6;
    BoundingBox { lower: (min - pad).as_vec3(), upper: (max + pad).as_vec3() }
}

/// The tie rule: a ray exactly through an edge or a vertex is accepted by every triangle there (so it never slips
/// through a crack, also on a mesh's border), and those reports name the same edge or vertex. A ray meets one edge or
/// vertex at most once, so hits whose non-zero-weight vertices have the same positions are one crossing: keep the
/// first. Positions, not indices, so meshes with split vertices (per-face normals) count once too.
pub(crate) fn dedupe_crossings(hits: &mut Vec<IntersectionInfo>, d: &crate::geometry::vertex_data::VertexData) {
    dedupe_crossings_by(hits, |_, i| d.coordinate(i));
}

/// [`dedupe_crossings`] over hits of several geometries: `coordinate(hit, vertex)` reads the hit's own geometry.
pub(crate) fn dedupe_crossings_by(
    hits: &mut Vec<IntersectionInfo>,
    coordinate: impl Fn(&IntersectionInfo, usize) -> Vec3,
) {
    let mut seen: Vec<Vec<[u32; 3]>> = Vec::new();
    hits.retain(|h| {
        if !h.weights.contains(&0.0) {
            return true;
        }
        let mut key: Vec<[u32; 3]> = h
            .vertex_indices
            .iter()
            .zip(&h.weights)
            .filter(|(_, w)| **w != 0.0)
            .map(|(i, _)| coordinate(h, *i as usize).to_array().map(f32::to_bits))
            .collect();
        key.sort_unstable();
        if seen.contains(&key) {
            false
        } else {
            seen.push(key);
            true
        }
    });
}

/// The rounding bound of moving `p` by `m` in f64, per component (a generous multiple of the unit roundoff).
pub(crate) fn rounding_bound(m: &DMat4, p: DVec3, w: f64) -> DVec3 {
    let a = DMat3::from_mat4(*m);
    let abs = DMat3::from_cols(a.x_axis.abs(), a.y_axis.abs(), a.z_axis.abs());
    (abs * p.abs() + m.w_axis.truncate().abs() * w) * (32.0 * f64::EPSILON)
}

/// `m · p` in f64, with the components that lie within the rounding of that product of zero set to zero.
pub(crate) fn snap_point(m: &DMat4, p: DVec3) -> DVec3 {
    let q = m.transform_point3(p);
    let bound = rounding_bound(m, p, 1.0);
    DVec3::select(q.abs().cmple(bound), DVec3::ZERO, q)
}

/// `m · v` (a direction) in f64, components within its rounding of zero set to zero.
pub(crate) fn snap_vector(m: &DMat4, v: DVec3) -> DVec3 {
    let q = m.transform_vector3(v);
    let bound = rounding_bound(m, v, 0.0);
    DVec3::select(q.abs().cmple(bound), DVec3::ZERO, q)
}

pub(crate) fn world_box(world: &Mat4, lo: Vec3, hi: Vec3) -> (Vec3, Vec3) {
    let b = BoundingBox { lower: lo, upper: hi }.transformed(world);
    (b.lower, b.upper)
}

/// Whether a bounding volume meets a triangle: exact for boxes and spheres, conservative for polytopes (no plane
/// of the polytope has the triangle wholly outside, and the triangle's plane does not have the polytope wholly on
/// one side).
pub(crate) fn volume_meets_triangle(vol: &Bounds, tri: [Vec3; 3]) -> bool {
    match vol {
        Bounds::Box(b) => !b.is_empty() && triangle_box_overlap(tri, b.lower, b.upper),
        Bounds::Sphere(s) => {
            !s.is_empty()
                && (closest_point_triangle(s.center, tri[0], tri[1], tri[2]).0 - s.center).length() <= s.radius
        }
        Bounds::Polytope(p) => {
            if p.is_empty() {
                return false;
            }
            let outside = p.planes().iter().any(|pl| tri.iter().all(|v| pl.truncate().dot(*v) + pl.w > 0.0));
            let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
            let side = |v: &Vec3| n.dot(*v - tri[0]);
            let all_pos = p.vertices().iter().all(|v| side(v) > 0.0);
            let all_neg = p.vertices().iter().all(|v| side(v) < 0.0);
            !outside && !all_pos && !all_neg
        }
    }
}

/// The parameter where a segment enters a bounding volume, if it does, in f64 (a segment between vertices near
/// ±f32::MAX has no finite f32 direction).
pub(crate) fn volume_meets_segment(vol: &Bounds, a: DVec3, b: DVec3) -> Option<f64> {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    // Clips [t0, t1] to `n·(a + t d) + w ≤ 0`; false when nothing is left.
    let mut clip = |n: DVec3, w: f64| {
        let (da, dd) = (n.dot(a) + w, n.dot(d));
        if dd == 0.0 {
            return da <= 0.0;
        }
        let t = -da / dd;
        if dd > 0.0 {
            t1 = t1.min(t);
        } else {
            t0 = t0.max(t);
        }
        t0 <= t1
    };
    let met = match vol {
        Bounds::Box(bx) => {
            let (lo, hi) = (bx.lower.as_dvec3(), bx.upper.as_dvec3());
            [DVec3::X, DVec3::Y, DVec3::Z].into_iter().enumerate().all(|(k, n)| clip(n, -hi[k]) && clip(-n, lo[k]))
        }
        Bounds::Sphere(s) => {
            let c = s.center.as_dvec3();
            let (_, t) = closest_segment_segment(c, DVec3::ZERO, 0.0, a, d, 1.0);
            t0 = t;
            (a + d * t - c).length() <= s.radius as f64
        }
        Bounds::Polytope(p) => p.planes().iter().all(|pl| clip(pl.truncate().as_dvec3(), pl.w as f64)),
    };
    met.then_some(t0)
}
