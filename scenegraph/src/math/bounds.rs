//! Bounding volumes: [`BoundingBox`], [`BoundingSphere`], [`BoundingPolytope`] and the [`Bounds`] enum over them.
//!
//! As in Java3D, `combine` keeps the receiver's kind (a box combined with a sphere is the box enclosing both), and
//! `intersects` is exact for box/box, sphere/sphere and box/sphere, and conservative where a polytope takes part
//! (it may report a touch where a separating edge–edge axis exists, never miss a real overlap).

use glam::{Mat4, Vec3, Vec4, Vec4Swizzles};

use crate::error::{Result, SceneGraphError};
use crate::math::transform::normal_matrix;

/// An f64 point clamped into the finite f32 range.
fn saturate(p: glam::DVec3) -> Vec3 {
    p.clamp(glam::DVec3::splat(-f32::MAX as f64), glam::DVec3::splat(f32::MAX as f64)).as_vec3()
}

/// Four f64 terms summed with Neumaier's compensation: the sum and what rounding left out of it.
fn sum2(terms: [f64; 4]) -> (f64, f64) {
    let (mut sum, mut lost) = (0.0f64, 0.0f64);
    for t in terms {
        let next = sum + t;
        lost += if sum.abs() >= t.abs() { (sum - next) + t } else { (t - next) + sum };
        sum = next;
    }
    (sum, lost)
}

/// The largest f32 at most `sum + lost` (from [`sum2`]), saturated to the finite range.
fn round_down((sum, lost): (f64, f64)) -> f32 {
    let f = (sum + lost).clamp(-f32::MAX as f64, f32::MAX as f64) as f32;
    // f − sum is exact (Sterbenz) for any f near the sum; beyond the range the clamp already rounded down.
    if (f as f64 - sum) > lost && f > -f32::MAX { f.next_down() } else { f }
}

/// The smallest f32 at least `sum + lost`, saturated to the finite range.
fn round_up((sum, lost): (f64, f64)) -> f32 {
    let f = (sum + lost).clamp(-f32::MAX as f64, f32::MAX as f64) as f32;
    if (f as f64 - sum) < lost && f < f32::MAX { f.next_up() } else { f }
}

/// An axis-aligned box. It is empty when `lower > upper` on some axis.
///
/// ```
/// use scenegraph::{BoundingBox, Bounds};
/// use glam::Vec3;
///
/// let a = BoundingBox::new(Vec3::ZERO, Vec3::ONE).unwrap();
/// let b = BoundingBox::new(Vec3::splat(0.5), Vec3::splat(2.0)).unwrap();
/// assert!(Bounds::from(a).intersects(&b.into()));
/// assert_eq!(a.combined(&b).upper, Vec3::splat(2.0));
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundingBox {
    /// The corner with the smallest coordinates.
    pub lower: Vec3,
    /// The corner with the largest coordinates.
    pub upper: Vec3,
}

/// A sphere. It is empty when its radius is negative.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundingSphere {
    /// The centre.
    pub center: Vec3,
    /// The radius; negative means empty.
    pub radius: f32,
}

/// A convex region bounded by planes `(a, b, c, d)`; a point is inside when `a·x + b·y + c·z + d ≤ 0` for every plane.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundingPolytope {
    planes: Vec<Vec4>,
    vertices: Vec<Vec3>,
}

/// Any bounding volume.
#[derive(Clone, Debug, PartialEq)]
pub enum Bounds {
    /// An axis-aligned box.
    Box(BoundingBox),
    /// A sphere.
    Sphere(BoundingSphere),
    /// A convex polytope.
    Polytope(BoundingPolytope),
}

impl Default for BoundingBox {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl BoundingBox {
    /// The empty box, the identity of `combine`.
    pub const EMPTY: Self = Self { lower: Vec3::INFINITY, upper: Vec3::NEG_INFINITY };

    /// A box from two corners; NaN or infinite corners are refused. `lower > upper` on an axis gives an empty box.
    pub fn new(lower: Vec3, upper: Vec3) -> Result<Self> {
        if lower.is_finite() && upper.is_finite() {
            Ok(Self { lower, upper })
        } else {
            Err(SceneGraphError::NonFinite { what: "bounding box" })
        }
    }

    /// The smallest box holding every finite point of `points` (empty when there is none).
    pub fn from_points(points: impl IntoIterator<Item = Vec3>) -> Self {
        let mut b = Self::EMPTY;
        for p in points {
            if p.is_finite() {
                b.lower = b.lower.min(p);
                b.upper = b.upper.max(p);
            }
        }
        b
    }

    /// Whether the box holds no point.
    pub fn is_empty(&self) -> bool {
        self.lower.cmpgt(self.upper).any()
    }

    /// The centre (meaningless for an empty box).
    pub fn center(&self) -> Vec3 {
        // Halved first: the same value, without overflow for corners near ±f32::MAX.
        self.lower * 0.5 + self.upper * 0.5
    }

    /// Extends the box to hold `p`.
    pub fn extend(&mut self, p: Vec3) {
        self.lower = self.lower.min(p);
        self.upper = self.upper.max(p);
    }

    /// The box enclosing both.
    pub fn combined(&self, other: &BoundingBox) -> BoundingBox {
        BoundingBox { lower: self.lower.min(other.lower), upper: self.upper.max(other.upper) }
    }

    /// The eight corners.
    pub fn corners(&self) -> [Vec3; 8] {
        let (l, u) = (self.lower, self.upper);
        [
            Vec3::new(l.x, l.y, l.z),
            Vec3::new(u.x, l.y, l.z),
            Vec3::new(l.x, u.y, l.z),
            Vec3::new(u.x, u.y, l.z),
            Vec3::new(l.x, l.y, u.z),
            Vec3::new(u.x, l.y, u.z),
            Vec3::new(l.x, u.y, u.z),
            Vec3::new(u.x, u.y, u.z),
        ]
    }

    /// The axis-aligned box enclosing this box moved by `m` (an affine matrix).
    pub fn transformed(&self, m: &Mat4) -> BoundingBox {
        if self.is_empty() {
            return *self;
        }
        // Arvo's method, per output axis the smallest and largest contribution of every input axis, summed in f64
        // (each product of two f32 is exact there) and rounded outward to f32: the box holds the exact image of
        // every corner, even where the box is huge beside the translation.
        let m = m.as_dmat4();
        let (lo, hi) = (self.lower.as_dvec3(), self.upper.as_dvec3());
        let cols = [m.x_axis.xyz(), m.y_axis.xyz(), m.z_axis.xyz()];
        let mut lower = Vec3::ZERO;
        let mut upper = Vec3::ZERO;
        for i in 0..3 {
            let (mut small, mut large) = ([m.w_axis[i]; 4], [m.w_axis[i]; 4]);
            for (j, col) in cols.iter().enumerate() {
                let (a, b) = (col[i] * lo[j], col[i] * hi[j]);
                (small[j + 1], large[j + 1]) = (a.min(b), a.max(b));
            }
            lower[i] = round_down(sum2(small));
            upper[i] = round_up(sum2(large));
        }
        BoundingBox { lower, upper }
    }

    /// The overlap of two boxes (empty when they do not meet).
    pub fn intersection(&self, o: &BoundingBox) -> BoundingBox {
        BoundingBox { lower: self.lower.max(o.lower), upper: self.upper.min(o.upper) }
    }

    /// Whether the boxes overlap (touching counts).
    pub fn intersects_box(&self, o: &BoundingBox) -> bool {
        !self.is_empty() && !o.is_empty() && self.lower.cmple(o.upper).all() && o.lower.cmple(self.upper).all()
    }

    /// The distance from `p` to the box (0 inside); infinite for an empty box.
    pub fn distance_to_point(&self, p: Vec3) -> f32 {
        if self.is_empty() {
            return f32::INFINITY;
        }
        (p.clamp(self.lower, self.upper) - p).length()
    }

    /// The parameter interval `[t_enter, t_exit]` of the ray `origin + t·dir` inside the box (slab test), if any.
    pub fn ray_interval(&self, origin: Vec3, dir: Vec3) -> Option<(f32, f32)> {
        if self.is_empty() {
            return None;
        }
        let inv = dir.recip();
        let t0 = (self.lower - origin) * inv;
        let t1 = (self.upper - origin) * inv;
        // NaN (0 × ∞ on a slab's face) is dropped by min/max, which keeps the test conservative.
        let tmin = t0.min(t1).max_element();
        let tmax = t0.max(t1).min_element();
        (tmax >= tmin.max(0.0)).then_some((tmin.max(0.0), tmax))
    }
}

impl BoundingSphere {
    /// The empty sphere.
    pub const EMPTY: Self = Self { center: Vec3::ZERO, radius: -1.0 };

    /// A sphere; NaN or infinite values are refused, a negative radius gives an empty sphere.
    pub fn new(center: Vec3, radius: f32) -> Result<Self> {
        if center.is_finite() && radius.is_finite() {
            Ok(Self { center, radius })
        } else {
            Err(SceneGraphError::NonFinite { what: "bounding sphere" })
        }
    }

    /// Whether the sphere holds no point.
    pub fn is_empty(&self) -> bool {
        self.radius < 0.0
    }

    /// The sphere enclosing a box.
    pub fn from_box(b: &BoundingBox) -> Self {
        if b.is_empty() { Self::EMPTY } else { Self { center: b.center(), radius: (b.upper - b.lower).length() * 0.5 } }
    }

    /// The box enclosing the sphere.
    pub fn to_box(&self) -> BoundingBox {
        if self.is_empty() {
            BoundingBox::EMPTY
        } else {
            BoundingBox {
                lower: (self.center - self.radius).max(Vec3::splat(-f32::MAX)),
                upper: (self.center + self.radius).min(Vec3::splat(f32::MAX)),
            }
        }
    }

    /// The smallest sphere enclosing both spheres.
    pub fn combined(&self, o: &BoundingSphere) -> BoundingSphere {
        if self.is_empty() {
            return *o;
        }
        if o.is_empty() {
            return *self;
        }
        let d = o.center - self.center;
        let dist = d.length();
        if dist + o.radius <= self.radius {
            return *self;
        }
        if dist + self.radius <= o.radius {
            return *o;
        }
        let radius = (dist + self.radius + o.radius) * 0.5;
        let center = self.center + d * ((radius - self.radius) / dist);
        BoundingSphere { center, radius }
    }

    /// The sphere enclosing this sphere moved by `m`: the centre moves, the radius grows by the largest scale.
    pub fn transformed(&self, m: &Mat4) -> BoundingSphere {
        if self.is_empty() {
            return *self;
        }
        // In f64, the centre rounded to f32 and the radius grown by that rounding, rounded up: the sphere holds the
        // exact image of the one it moves.
        let m = m.as_dmat4();
        let exact = m.transform_point3(self.center.as_dvec3());
        let center = saturate(exact);
        let s = m.x_axis.xyz().length().max(m.y_axis.xyz().length()).max(m.z_axis.xyz().length());
        let radius = self.radius as f64 * s + (exact - center.as_dvec3()).length();
        BoundingSphere { center, radius: round_up((radius * (1.0 + 4.0 * f64::EPSILON), 0.0)) }
    }

    /// The distance from `p` to the sphere (0 inside).
    pub fn distance_to_point(&self, p: Vec3) -> f32 {
        if self.is_empty() { f32::INFINITY } else { ((p - self.center).length() - self.radius).max(0.0) }
    }
}

impl BoundingPolytope {
    /// A polytope from planes `(a, b, c, d)`, inside where `a·x + b·y + c·z + d ≤ 0`. Normals are normalised; a
    /// zero normal, a non-finite value or fewer than four planes are refused (Java3D needs at least four).
    pub fn new(planes: Vec<Vec4>) -> Result<Self> {
        if planes.len() < 4 {
            return Err(SceneGraphError::InvalidParameter {
                name: "planes",
                reason: format!("a polytope needs at least 4 planes, got {}", planes.len()),
            });
        }
        let mut normalized = Vec::with_capacity(planes.len());
        for p in planes {
            if !p.is_finite() {
                return Err(SceneGraphError::NonFinite { what: "polytope plane" });
            }
            let len = p.xyz().length();
            if len == 0.0 {
                return Err(SceneGraphError::InvalidParameter {
                    name: "planes",
                    reason: "a plane has a zero normal".into(),
                });
            }
            normalized.push(p / len);
        }
        Ok(Self::from_normalized(normalized))
    }

    fn from_normalized(planes: Vec<Vec4>) -> Self {
        let vertices = polytope_vertices(&planes);
        Self { planes, vertices }
    }

    /// The six planes of a box.
    pub fn from_box(b: &BoundingBox) -> Self {
        let (l, u) = (b.lower, b.upper);
        Self::from_normalized(vec![
            Vec4::new(1.0, 0.0, 0.0, -u.x),
            Vec4::new(-1.0, 0.0, 0.0, l.x),
            Vec4::new(0.0, 1.0, 0.0, -u.y),
            Vec4::new(0.0, -1.0, 0.0, l.y),
            Vec4::new(0.0, 0.0, 1.0, -u.z),
            Vec4::new(0.0, 0.0, -1.0, l.z),
        ])
    }

    /// The planes, normalised.
    pub fn planes(&self) -> &[Vec4] {
        &self.planes
    }

    /// The corners (intersections of three planes that lie inside all others).
    pub fn vertices(&self) -> &[Vec3] {
        &self.vertices
    }

    /// Whether the polytope holds no point (its planes leave no common corner).
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// Whether `p` lies inside every plane.
    pub fn contains_point(&self, p: Vec3) -> bool {
        self.planes.iter().all(|pl| pl.xyz().dot(p) + pl.w <= 1e-6)
    }

    /// The box enclosing the polytope's corners.
    pub fn to_box(&self) -> BoundingBox {
        BoundingBox::from_points(self.vertices.iter().copied())
    }

    /// The polytope moved by `m`: planes transform by the inverse transpose.
    pub fn transformed(&self, m: &Mat4) -> BoundingPolytope {
        let Some(_) = normal_matrix(*m) else {
            // A singular transform flattens the polytope: its image lies inside the image of its box.
            return Self::from_box(&self.to_box().transformed(m));
        };
        // In f64: the inverse of a large scale times a far plane offset stays finite there.
        let it = m.as_dmat4().inverse().transpose();
        let planes: Vec<Vec4> = self
            .planes
            .iter()
            .map(|p| {
                let q = it * p.as_dvec4();
                (q / q.xyz().length()).as_vec4()
            })
            .collect();
        if planes.iter().any(|p| !p.is_finite()) {
            return Self::from_box(&self.to_box().transformed(m));
        }
        Self::from_normalized(planes)
    }

    fn all_outside_some_plane(&self, points: &[Vec3]) -> bool {
        self.planes.iter().any(|pl| points.iter().all(|p| pl.xyz().dot(*p) + pl.w > 1e-6))
    }

    /// The distance from `p` to the polytope (0 inside): the largest plane distance, a lower bound of the true
    /// distance that is exact near faces.
    pub fn distance_to_point(&self, p: Vec3) -> f32 {
        if self.is_empty() {
            return f32::INFINITY;
        }
        self.planes.iter().map(|pl| pl.xyz().dot(p) + pl.w).fold(0.0, f32::max)
    }
}

fn polytope_vertices(planes: &[Vec4]) -> Vec<Vec3> {
    let mut out: Vec<Vec3> = Vec::new();
    let n = planes.len();
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let (a, b, c) = (planes[i], planes[j], planes[k]);
                let m = glam::Mat3::from_cols(a.xyz(), b.xyz(), c.xyz()).transpose();
                let det = m.determinant();
                if det.abs() < 1e-9 {
                    continue;
                }
                let p = m.inverse() * -Vec3::new(a.w, b.w, c.w);
                let scale = 1e-5 * p.abs().max_element().max(1.0);
                if planes.iter().all(|pl| pl.xyz().dot(p) + pl.w <= scale)
                    && !out.iter().any(|q| (*q - p).length() <= scale)
                {
                    out.push(p);
                }
            }
        }
    }
    out
}

impl Bounds {
    /// Whether the volume holds no point.
    pub fn is_empty(&self) -> bool {
        match self {
            Bounds::Box(b) => b.is_empty(),
            Bounds::Sphere(s) => s.is_empty(),
            Bounds::Polytope(p) => p.is_empty(),
        }
    }

    /// The axis-aligned box enclosing the volume.
    pub fn to_box(&self) -> BoundingBox {
        match self {
            Bounds::Box(b) => *b,
            Bounds::Sphere(s) => s.to_box(),
            Bounds::Polytope(p) => p.to_box(),
        }
    }

    /// The sphere enclosing the volume.
    pub fn to_sphere(&self) -> BoundingSphere {
        match self {
            Bounds::Sphere(s) => *s,
            other => BoundingSphere::from_box(&other.to_box()),
        }
    }

    /// The volume moved by the affine matrix `m`, of the same kind.
    pub fn transformed(&self, m: &Mat4) -> Bounds {
        match self {
            Bounds::Box(b) => Bounds::Box(b.transformed(m)),
            Bounds::Sphere(s) => Bounds::Sphere(s.transformed(m)),
            Bounds::Polytope(p) => Bounds::Polytope(p.transformed(m)),
        }
    }

    /// A volume of this one's kind that encloses both (Java3D `combine`).
    pub fn combined(&self, other: &Bounds) -> Bounds {
        if other.is_empty() {
            return self.clone();
        }
        match self {
            Bounds::Box(b) => Bounds::Box(b.combined(&other.to_box())),
            Bounds::Sphere(s) => {
                let o = match other {
                    Bounds::Sphere(o) => *o,
                    _ => other.to_sphere(),
                };
                Bounds::Sphere(s.combined(&o))
            }
            Bounds::Polytope(p) => {
                if p.is_empty() {
                    return Bounds::Polytope(BoundingPolytope::from_box(&other.to_box()));
                }
                Bounds::Polytope(BoundingPolytope::from_box(&p.to_box().combined(&other.to_box())))
            }
        }
    }

    /// Whether the two volumes share a point (conservative where a polytope takes part).
    pub fn intersects(&self, other: &Bounds) -> bool {
        if self.is_empty() || other.is_empty() {
            return false;
        }
        use Bounds::*;
        match (self, other) {
            (Box(a), Box(b)) => a.intersects_box(b),
            (Sphere(a), Sphere(b)) => (a.center - b.center).length() <= a.radius + b.radius,
            (Box(b), Sphere(s)) | (Sphere(s), Box(b)) => b.distance_to_point(s.center) <= s.radius,
            (Polytope(p), Sphere(s)) | (Sphere(s), Polytope(p)) => {
                p.planes.iter().all(|pl| pl.xyz().dot(s.center) + pl.w <= s.radius)
            }
            (Polytope(p), Box(b)) | (Box(b), Polytope(p)) => {
                let q = BoundingPolytope::from_box(b);
                !p.all_outside_some_plane(&b.corners()) && !q.all_outside_some_plane(&p.vertices)
            }
            (Polytope(a), Polytope(b)) => {
                !a.all_outside_some_plane(&b.vertices) && !b.all_outside_some_plane(&a.vertices)
            }
        }
    }

    /// Whether `p` lies in the volume.
    pub fn contains_point(&self, p: Vec3) -> bool {
        match self {
            Bounds::Box(b) => !b.is_empty() && p.cmpge(b.lower).all() && p.cmple(b.upper).all(),
            Bounds::Sphere(s) => !s.is_empty() && (p - s.center).length() <= s.radius,
            Bounds::Polytope(t) => !t.is_empty() && t.contains_point(p),
        }
    }

    /// The distance from `p` to the volume, 0 inside (for a polytope, the largest plane distance).
    pub fn distance_to_point(&self, p: Vec3) -> f32 {
        match self {
            Bounds::Box(b) => b.distance_to_point(p),
            Bounds::Sphere(s) => s.distance_to_point(p),
            Bounds::Polytope(t) => t.distance_to_point(p),
        }
    }

    /// The centre of the enclosing box.
    pub fn center(&self) -> Vec3 {
        match self {
            Bounds::Sphere(s) => s.center,
            other => other.to_box().center(),
        }
    }

    /// Of `candidates`, the index of the one that intersects this volume and whose centre is closest to this
    /// volume's centre (Java3D `closestIntersection`).
    pub fn closest_intersection(&self, candidates: &[Bounds]) -> Option<usize> {
        let c = self.center();
        candidates
            .iter()
            .enumerate()
            .filter(|(_, b)| self.intersects(b))
            .map(|(i, b)| (i, (b.center() - c).length_squared()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }
}

impl From<BoundingBox> for Bounds {
    fn from(b: BoundingBox) -> Self {
        Bounds::Box(b)
    }
}

impl From<BoundingSphere> for Bounds {
    fn from(s: BoundingSphere) -> Self {
        Bounds::Sphere(s)
    }
}

impl From<BoundingPolytope> for Bounds {
    fn from(p: BoundingPolytope) -> Self {
        Bounds::Polytope(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    fn unit_box() -> BoundingBox {
        BoundingBox::new(Vec3::splat(-1.0), Vec3::splat(1.0)).unwrap()
    }

    #[test]
    fn box_sphere_intersections_are_exact() {
        let b: Bounds = unit_box().into();
        let near: Bounds = BoundingSphere::new(Vec3::new(2.0, 0.0, 0.0), 1.0).unwrap().into();
        let corner_miss: Bounds = BoundingSphere::new(Vec3::splat(2.0), 1.7).unwrap().into();
        let corner_hit: Bounds = BoundingSphere::new(Vec3::splat(2.0), 1.75).unwrap().into();
        assert!(b.intersects(&near));
        assert!(!b.intersects(&corner_miss));
        assert!(b.intersects(&corner_hit));
        assert!(!b.intersects(&Bounds::Box(BoundingBox::EMPTY)));
    }

    #[test]
    fn polytope_from_planes_finds_its_corners() {
        let p = BoundingPolytope::from_box(&unit_box());
        assert_eq!(p.vertices().len(), 8);
        assert_eq!(p.to_box(), unit_box());
        // A tetrahedron.
        let t = BoundingPolytope::new(vec![
            Vec4::new(-1.0, 0.0, 0.0, 0.0),
            Vec4::new(0.0, -1.0, 0.0, 0.0),
            Vec4::new(0.0, 0.0, -1.0, 0.0),
            Vec4::new(1.0, 1.0, 1.0, -1.0),
        ])
        .unwrap();
        assert_eq!(t.vertices().len(), 4);
        let tb: Bounds = t.clone().into();
        assert!(tb.contains_point(Vec3::splat(0.2)));
        assert!(!tb.contains_point(Vec3::splat(0.4)));
        let far_box: Bounds = BoundingBox::new(Vec3::splat(0.6), Vec3::splat(1.0)).unwrap().into();
        assert!(!tb.intersects(&far_box));
        let near_box: Bounds = BoundingBox::new(Vec3::splat(0.3), Vec3::splat(1.0)).unwrap().into();
        assert!(tb.intersects(&near_box));
        assert!(BoundingPolytope::new(vec![Vec4::X; 3]).is_err());
        assert!(BoundingPolytope::new(vec![Vec4::ZERO; 4]).is_err());
    }

    #[test]
    fn a_huge_box_moved_a_little_still_holds_its_corners() {
        // Centre and half-extent in f32 put the lower x at 0: the translation is below an ulp of 5e19.
        let b = BoundingBox::new(Vec3::ZERO, Vec3::splat(1e20)).unwrap();
        let m = Mat4::from_translation(Vec3::new(-41709.0, 1.0, 2.0));
        let tb = b.transformed(&m);
        assert!(tb.lower.x <= -41709.0 && tb.lower.y <= 1.0 && tb.lower.z <= 2.0, "{tb:?}");
        let r = Mat4::from_rotation_z(0.3) * m;
        let tb = b.transformed(&r);
        for c in b.corners() {
            let p = r.as_dmat4().transform_point3(c.as_dvec3());
            assert!(tb.lower.as_dvec3().cmple(p).all() && p.cmple(tb.upper.as_dvec3()).all(), "{p:?} {tb:?}");
        }
        // Exact where f32 is exact: a unit box moved by one stays on the integers.
        let tb = unit_box().transformed(&Mat4::from_translation(Vec3::ONE));
        assert_eq!((tb.lower, tb.upper), (unit_box().lower + 1.0, unit_box().upper + 1.0));
        let s =
            BoundingSphere::new(Vec3::splat(1e10), 1.0).unwrap().transformed(&Mat4::from_translation(Vec3::X * 0.3));
        let exact = glam::DVec3::splat(1e10) + glam::DVec3::X * 0.3f32 as f64;
        assert!(exact.distance(s.center.as_dvec3()) + 1.0 <= s.radius as f64, "{s:?}");
    }

    #[test]
    fn transform_keeps_contents_inside() {
        let m = Mat4::from_scale_rotation_translation(Vec3::new(2.0, 1.0, 0.5), Quat::from_rotation_z(0.7), Vec3::X);
        let b = unit_box();
        let tb = b.transformed(&m);
        for c in b.corners() {
            let p = m.transform_point3(c);
            assert!(Bounds::Box(tb).contains_point(p + (tb.center() - p) * 1e-5));
        }
        let s = BoundingSphere::new(Vec3::ONE, 1.0).unwrap().transformed(&m);
        assert!((s.radius - 2.0).abs() < 1e-6);
        let p = BoundingPolytope::from_box(&b).transformed(&m);
        for c in b.corners() {
            let q = m.transform_point3(c);
            assert!(p.contains_point(q + (m.transform_point3(Vec3::ZERO) - q) * 1e-4));
        }
    }

    #[test]
    fn combine_keeps_the_receiver_kind() {
        let b: Bounds = unit_box().into();
        let s: Bounds = BoundingSphere::new(Vec3::new(3.0, 0.0, 0.0), 1.0).unwrap().into();
        match b.combined(&s) {
            Bounds::Box(bb) => assert_eq!(bb.upper, Vec3::new(4.0, 1.0, 1.0)),
            other => panic!("{other:?}"),
        }
        match s.combined(&b) {
            Bounds::Sphere(ss) => {
                assert!(ss.radius >= 2.0);
                assert!(Bounds::Sphere(ss).contains_point(Vec3::splat(-0.999)));
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn distances_and_closest_intersection() {
        let b: Bounds = unit_box().into();
        assert_eq!(b.distance_to_point(Vec3::ZERO), 0.0);
        assert!((b.distance_to_point(Vec3::new(4.0, 0.0, 0.0)) - 3.0).abs() < 1e-6);
        let cands = vec![
            Bounds::Sphere(BoundingSphere::new(Vec3::new(10.0, 0.0, 0.0), 1.0).unwrap()),
            Bounds::Sphere(BoundingSphere::new(Vec3::new(1.5, 0.0, 0.0), 1.0).unwrap()),
            Bounds::Sphere(BoundingSphere::new(Vec3::new(0.5, 0.0, 0.0), 0.1).unwrap()),
        ];
        assert_eq!(b.closest_intersection(&cands), Some(2));
        assert_eq!(b.closest_intersection(&cands[..1]), None);
    }

    #[test]
    fn ray_slab() {
        let b = unit_box();
        assert_eq!(b.ray_interval(Vec3::new(-3.0, 0.0, 0.0), Vec3::X), Some((2.0, 4.0)));
        assert_eq!(b.ray_interval(Vec3::new(-3.0, 2.0, 0.0), Vec3::X), None);
    }

    #[test]
    fn non_finite_is_refused() {
        assert!(BoundingBox::new(Vec3::NAN, Vec3::ONE).is_err());
        assert!(BoundingSphere::new(Vec3::ZERO, f32::INFINITY).is_err());
    }
}
