//! [`PickShape`]: Java3D's pick shapes, checked at construction.

use glam::{DVec3, Vec3};

use crate::error::{Result, SceneGraphError};
use crate::math::bounds::{BoundingBox, Bounds};

/// What to pick with (Java3D `PickRay`, `PickSegment`, `PickPoint`, `PickBounds`, `PickCylinderRay`,
/// `PickCylinderSegment`, `PickConeRay`, `PickConeSegment`). Built through the constructors, which refuse a zero or
/// non-finite direction, a negative radius and a cone angle outside (0, π/2).
///
/// Points and directions are double precision, as Java3D's `Point3d`/`Vector3d` (the constructors take `Vec3` or
/// `DVec3`): rays and segments are moved into a shape's local space in f64, so a ray through a vertex as the graph
/// places it far from the origin still meets that vertex; tubes, cones and points are tested in world space
/// relative to their own origin (the geometry placed in f64, then rounded), so they keep their precision far from
/// the world's origin too.
#[derive(Clone, Debug, PartialEq)]
pub enum PickShape {
    /// A ray from `origin` along the unit `direction`.
    Ray {
        /// Start.
        origin: DVec3,
        /// Unit direction.
        direction: DVec3,
    },
    /// The segment from `start` to `end`.
    Segment {
        /// Start.
        start: DVec3,
        /// End.
        end: DVec3,
    },
    /// A point; geometry within the tool's tolerance of it is picked.
    Point {
        /// The point.
        point: DVec3,
    },
    /// A bounding volume.
    Bounds(Bounds),
    /// A ray with a radius.
    CylinderRay {
        /// Start.
        origin: DVec3,
        /// Unit direction.
        direction: DVec3,
        /// Radius.
        radius: f32,
    },
    /// A segment with a radius.
    CylinderSegment {
        /// Start.
        start: DVec3,
        /// End.
        end: DVec3,
        /// Radius.
        radius: f32,
    },
    /// A cone from its apex along the unit direction.
    ConeRay {
        /// Apex.
        origin: DVec3,
        /// Unit axis direction.
        direction: DVec3,
        /// Half-angle in radians, in (0, π/2).
        half_angle: f32,
    },
    /// A cone from `start` (apex) to `end`.
    ConeSegment {
        /// Apex.
        start: DVec3,
        /// End of the axis.
        end: DVec3,
        /// Half-angle in radians, in (0, π/2).
        half_angle: f32,
    },
}

/// A finite f64 point that f32 can hold too (bounds and the broad phase are f32).
fn finite64(p: DVec3, what: &'static str) -> Result<DVec3> {
    if p.is_finite() && p.as_vec3().is_finite() { Ok(p) } else { Err(SceneGraphError::NonFinite { what }) }
}

fn unit64(direction: DVec3) -> Result<DVec3> {
    if !direction.is_finite() {
        return Err(SceneGraphError::NonFinite { what: "pick direction" });
    }
    direction.try_normalize().ok_or(SceneGraphError::InvalidParameter {
        name: "direction",
        reason: "a pick ray needs a non-zero direction".into(),
    })
}

fn segment64(start: DVec3, end: DVec3) -> Result<(DVec3, DVec3)> {
    let (s, e) = (finite64(start, "segment start")?, finite64(end, "segment end")?);
    let d = e - s;
    if s == e || !d.as_vec3().is_finite() || d.try_normalize().is_none() {
        return Err(SceneGraphError::InvalidParameter {
            name: "segment",
            reason: "start and end must differ by a finite, non-zero vector".into(),
        });
    }
    Ok((s, e))
}

fn radius(r: f32) -> Result<f32> {
    if !r.is_finite() {
        return Err(SceneGraphError::NonFinite { what: "pick radius" });
    }
    if r < 0.0 {
        return Err(SceneGraphError::InvalidParameter { name: "radius", reason: format!("{r} is negative") });
    }
    Ok(r)
}

fn angle(a: f32) -> Result<f32> {
    if a > 0.0 && a < std::f32::consts::FRAC_PI_2 {
        Ok(a)
    } else {
        Err(SceneGraphError::InvalidParameter { name: "half_angle", reason: format!("{a} is outside (0, π/2)") })
    }
}

impl PickShape {
    /// Java3D `PickRay` (f32 or f64 points: `Vec3` or `DVec3`).
    pub fn ray(origin: impl Into<DVec3>, direction: impl Into<DVec3>) -> Result<Self> {
        Ok(PickShape::Ray { origin: finite64(origin.into(), "ray origin")?, direction: unit64(direction.into())? })
    }

    /// Java3D `PickSegment` (f32 or f64 points).
    pub fn segment(start: impl Into<DVec3>, end: impl Into<DVec3>) -> Result<Self> {
        let (start, end) = segment64(start.into(), end.into())?;
        Ok(PickShape::Segment { start, end })
    }

    /// Java3D `PickPoint`.
    pub fn point(point: impl Into<DVec3>) -> Result<Self> {
        Ok(PickShape::Point { point: finite64(point.into(), "pick point")? })
    }

    /// Java3D `PickBounds`.
    pub fn bounds(bounds: impl Into<Bounds>) -> Result<Self> {
        let b = bounds.into();
        let ok = match &b {
            Bounds::Box(x) => x.is_empty() || (x.lower.is_finite() && x.upper.is_finite()),
            Bounds::Sphere(s) => s.center.is_finite() && s.radius.is_finite(),
            Bounds::Polytope(p) => p.planes().iter().all(|p| p.is_finite()),
        };
        if ok { Ok(PickShape::Bounds(b)) } else { Err(SceneGraphError::NonFinite { what: "pick bounds" }) }
    }

    /// Java3D `PickCylinderRay`.
    pub fn cylinder_ray(origin: impl Into<DVec3>, direction: impl Into<DVec3>, r: f32) -> Result<Self> {
        Ok(PickShape::CylinderRay {
            origin: finite64(origin.into(), "ray origin")?,
            direction: unit64(direction.into())?,
            radius: radius(r)?,
        })
    }

    /// Java3D `PickCylinderSegment`.
    pub fn cylinder_segment(start: impl Into<DVec3>, end: impl Into<DVec3>, r: f32) -> Result<Self> {
        let (start, end) = segment64(start.into(), end.into())?;
        Ok(PickShape::CylinderSegment { start, end, radius: radius(r)? })
    }

    /// Java3D `PickConeRay`.
    pub fn cone_ray(origin: impl Into<DVec3>, direction: impl Into<DVec3>, half_angle: f32) -> Result<Self> {
        Ok(PickShape::ConeRay {
            origin: finite64(origin.into(), "cone apex")?,
            direction: unit64(direction.into())?,
            half_angle: angle(half_angle)?,
        })
    }

    /// Java3D `PickConeSegment`.
    pub fn cone_segment(start: impl Into<DVec3>, end: impl Into<DVec3>, half_angle: f32) -> Result<Self> {
        let (start, end) = segment64(start.into(), end.into())?;
        Ok(PickShape::ConeSegment { start, end, half_angle: angle(half_angle)? })
    }

    /// Checks a shape however it was made (the enum's fields are public): what the constructors refuse is refused,
    /// and a direction must be of unit length (within 1e-4). Every pick runs this first.
    pub fn validate(&self) -> Result<()> {
        let unit_dir = |d: DVec3| -> Result<()> {
            unit64(d)?;
            if (d.length() - 1.0).abs() > 1e-4 {
                return Err(SceneGraphError::InvalidParameter {
                    name: "direction",
                    reason: format!("{d} is not of unit length (the constructors normalize it)"),
                });
            }
            Ok(())
        };
        match self {
            PickShape::Ray { origin, direction } => {
                finite64(*origin, "ray origin")?;
                unit_dir(*direction)
            }
            PickShape::Segment { start, end } => segment64(*start, *end).map(|_| ()),
            PickShape::Point { point } => finite64(*point, "pick point").map(|_| ()),
            PickShape::Bounds(b) => PickShape::bounds(b.clone()).map(|_| ()),
            PickShape::CylinderRay { origin, direction, radius: r } => {
                finite64(*origin, "ray origin")?;
                unit_dir(*direction)?;
                radius(*r).map(|_| ())
            }
            PickShape::CylinderSegment { start, end, radius: r } => {
                segment64(*start, *end)?;
                radius(*r).map(|_| ())
            }
            PickShape::ConeRay { origin, direction, half_angle } => {
                finite64(*origin, "cone apex")?;
                unit_dir(*direction)?;
                angle(*half_angle).map(|_| ())
            }
            PickShape::ConeSegment { start, end, half_angle } => {
                segment64(*start, *end)?;
                angle(*half_angle).map(|_| ())
            }
        }
    }

    /// The shape as an axis (origin, unit direction, length) with a radius growing along it, for the ray-like kinds.
    pub(crate) fn axis(&self, tolerance: f32) -> Option<Axis> {
        Some(match *self {
            PickShape::Ray { origin, direction } => Axis::new(origin, direction, None, tolerance, 0.0, true),
            PickShape::Segment { start, end } => Axis::new(start, end - start, Some(end), tolerance, 0.0, true),
            PickShape::CylinderRay { origin, direction, radius } => {
                Axis::new(origin, direction, None, radius, 0.0, false)
            }
            PickShape::CylinderSegment { start, end, radius } => {
                Axis::new(start, end - start, Some(end), radius, 0.0, false)
            }
            PickShape::ConeRay { origin, direction, half_angle } => {
                Axis::new(origin, direction, None, 0.0, half_angle.tan(), false)
            }
            PickShape::ConeSegment { start, end, half_angle } => {
                Axis::new(start, end - start, Some(end), 0.0, half_angle.tan(), false)
            }
            PickShape::Point { .. } | PickShape::Bounds(_) => return None,
        })
    }

    /// The world box a volume-like shape covers (a point grows by the tolerance).
    pub(crate) fn volume_box(&self, tolerance: f32) -> Option<BoundingBox> {
        match self {
            PickShape::Point { point } => {
                // Grown by the point's rounding to f32, so the f32 box holds the f64 point's neighbourhood.
                let p = point.as_vec3();
                let r = tolerance + p.abs().max_element() * f32::EPSILON;
                Some(BoundingBox { lower: p - r, upper: p + r })
            }
            PickShape::Bounds(b) => Some(b.to_box()),
            _ => None,
        }
    }
}

/// A ray-like pick shape: points `origin + s·dir`, `s` in `[0, len]`, with radius `r0 + slope·s` around them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Axis {
    pub(crate) origin: Vec3,
    pub(crate) dir: Vec3,
    pub(crate) len: f32,
    pub(crate) r0: f32,
    pub(crate) slope: f32,
    /// A plain ray or segment: triangles use the exact watertight test.
    pub(crate) exact: bool,
    /// The axis in double precision, as the shape gives it, with a segment's end as given (`origin + dir·len`
    /// rounds); the exact ray and segment tests use it.
    pub(crate) precise: Precise,
}

/// An axis in f64: origin, unit direction, the segment's end and length (infinite for a ray).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Precise {
    pub(crate) origin: DVec3,
    pub(crate) dir: DVec3,
    pub(crate) end: Option<DVec3>,
    pub(crate) len: f64,
}

impl Axis {
    /// The axis from `origin` along `d` (to `end` for a segment), in f64 and rounded to f32 for the broad phase
    /// (a unit f32 direction even where the f32 ends of a short segment would coincide).
    fn new(origin: DVec3, d: DVec3, end: Option<DVec3>, r0: f32, slope: f32, exact: bool) -> Axis {
        let dir = d.normalize();
        let len = if end.is_some() { d.length() } else { f64::INFINITY };
        Axis {
            origin: origin.as_vec3(),
            dir: dir.as_vec3().normalize(),
            len: len as f32,
            r0,
            slope,
            exact,
            precise: Precise { origin, dir, end, len },
        }
    }

    pub(crate) fn radius_at(&self, s: f32) -> f32 {
        self.r0 + self.slope * s
    }

    pub(crate) fn at(&self, s: f32) -> Vec3 {
        self.origin + self.dir * s
    }
}
