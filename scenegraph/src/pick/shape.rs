//! [`PickShape`]: Java3D's pick shapes, checked at construction.

use glam::{DVec3, Vec3};

use crate::error::{Result, SceneGraphError};
use crate::math::bounds::{BoundingBox, Bounds};

/// What to pick with (Java3D `PickRay`, `PickSegment`, `PickPoint`, `PickBounds`, `PickCylinderRay`,
/// `PickCylinderSegment`, `PickConeRay`, `PickConeSegment`). Built through the constructors, which refuse a zero or
/// non-finite direction, a negative radius and a cone angle outside (0, π/2).
///
/// Rays and segments are double precision, as Java3D's `Point3d`/`Vector3d` (their constructors take `Vec3` or
/// `DVec3`): they are moved into a shape's local space in f64, so a ray through a vertex as the graph places it far
/// from the origin still meets that vertex.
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
        point: Vec3,
    },
    /// A bounding volume.
    Bounds(Bounds),
    /// A ray with a radius.
    CylinderRay {
        /// Start.
        origin: Vec3,
        /// Unit direction.
        direction: Vec3,
        /// Radius.
        radius: f32,
    },
    /// A segment with a radius.
    CylinderSegment {
        /// Start.
        start: Vec3,
        /// End.
        end: Vec3,
        /// Radius.
        radius: f32,
    },
    /// A cone from its apex along the unit direction.
    ConeRay {
        /// Apex.
        origin: Vec3,
        /// Unit axis direction.
        direction: Vec3,
        /// Half-angle in radians, in (0, π/2).
        half_angle: f32,
    },
    /// A cone from `start` (apex) to `end`.
    ConeSegment {
        /// Apex.
        start: Vec3,
        /// End of the axis.
        end: Vec3,
        /// Half-angle in radians, in (0, π/2).
        half_angle: f32,
    },
}

fn unit(direction: Vec3) -> Result<Vec3> {
    if !direction.is_finite() {
        return Err(SceneGraphError::NonFinite { what: "pick direction" });
    }
    direction.try_normalize().ok_or(SceneGraphError::InvalidParameter {
        name: "direction",
        reason: "a pick ray needs a non-zero direction".into(),
    })
}

fn finite(p: Vec3, what: &'static str) -> Result<Vec3> {
    if p.is_finite() { Ok(p) } else { Err(SceneGraphError::NonFinite { what }) }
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

fn segment(start: Vec3, end: Vec3) -> Result<(Vec3, Vec3)> {
    let (s, e) = (finite(start, "segment start")?, finite(end, "segment end")?);
    // Equal ends, or ends so close or so far apart that the axis has no finite unit direction.
    let d = e - s;
    if s == e || !d.is_finite() || d.try_normalize().is_none() {
        return Err(SceneGraphError::InvalidParameter {
            name: "segment",
            reason: "start and end must differ by a finite, non-zero vector".into(),
        });
    }
    Ok((s, e))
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
    pub fn point(point: Vec3) -> Result<Self> {
        Ok(PickShape::Point { point: finite(point, "pick point")? })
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
    pub fn cylinder_ray(origin: Vec3, direction: Vec3, r: f32) -> Result<Self> {
        Ok(PickShape::CylinderRay {
            origin: finite(origin, "ray origin")?,
            direction: unit(direction)?,
            radius: radius(r)?,
        })
    }

    /// Java3D `PickCylinderSegment`.
    pub fn cylinder_segment(start: Vec3, end: Vec3, r: f32) -> Result<Self> {
        let (start, end) = segment(start, end)?;
        Ok(PickShape::CylinderSegment { start, end, radius: radius(r)? })
    }

    /// Java3D `PickConeRay`.
    pub fn cone_ray(origin: Vec3, direction: Vec3, half_angle: f32) -> Result<Self> {
        Ok(PickShape::ConeRay {
            origin: finite(origin, "cone apex")?,
            direction: unit(direction)?,
            half_angle: angle(half_angle)?,
        })
    }

    /// Java3D `PickConeSegment`.
    pub fn cone_segment(start: Vec3, end: Vec3, half_angle: f32) -> Result<Self> {
        let (start, end) = segment(start, end)?;
        Ok(PickShape::ConeSegment { start, end, half_angle: angle(half_angle)? })
    }

    /// Checks a shape however it was made (the enum's fields are public): what the constructors refuse is refused,
    /// and a direction must be of unit length (within 1e-4). Every pick runs this first.
    pub fn validate(&self) -> Result<()> {
        let unit_dir = |d: Vec3| -> Result<()> {
            unit(d)?;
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
                let d = unit64(*direction)?;
                if (direction.length() - 1.0).abs() > 1e-4 {
                    return Err(SceneGraphError::InvalidParameter {
                        name: "direction",
                        reason: format!("{d} is not of unit length (the constructors normalize it)"),
                    });
                }
                Ok(())
            }
            PickShape::Segment { start, end } => segment64(*start, *end).map(|_| ()),
            PickShape::Point { point } => finite(*point, "pick point").map(|_| ()),
            PickShape::Bounds(b) => PickShape::bounds(b.clone()).map(|_| ()),
            PickShape::CylinderRay { origin, direction, radius: r } => {
                finite(*origin, "ray origin")?;
                unit_dir(*direction)?;
                radius(*r).map(|_| ())
            }
            PickShape::CylinderSegment { start, end, radius: r } => {
                segment(*start, *end)?;
                radius(*r).map(|_| ())
            }
            PickShape::ConeRay { origin, direction, half_angle } => {
                finite(*origin, "cone apex")?;
                unit_dir(*direction)?;
                angle(*half_angle).map(|_| ())
            }
            PickShape::ConeSegment { start, end, half_angle } => {
                segment(*start, *end)?;
                angle(*half_angle).map(|_| ())
            }
        }
    }

    /// The shape as an axis (origin, unit direction, length) with a radius growing along it, for the ray-like kinds.
    pub(crate) fn axis(&self, tolerance: f32) -> Option<Axis> {
        let seg = |s: Vec3, e: Vec3| ((e - s).normalize(), (e - s).length());
        Some(match *self {
            PickShape::Ray { origin, direction } => Axis {
                origin: origin.as_vec3(),
                dir: direction.as_vec3().normalize(),
                len: f32::INFINITY,
                r0: tolerance,
                slope: 0.0,
                exact: true,
                precise: Precise { origin, dir: direction, end: None, len: f64::INFINITY },
            },
            PickShape::Segment { start, end } => {
                let d = end - start;
                // The f32 axis (broad phase) from the f64 one: a unit direction even where f32 ends would coincide.
                let (dir, len) = (d.normalize().as_vec3().normalize(), d.length() as f32);
                Axis {
                    origin: start.as_vec3(),
                    dir,
                    len,
                    r0: tolerance,
                    slope: 0.0,
                    exact: true,
                    precise: Precise { origin: start, dir: d.normalize(), end: Some(end), len: d.length() },
                }
            }
            PickShape::CylinderRay { origin, direction, radius } => {
                Axis::from_f32(origin, direction, f32::INFINITY, radius, 0.0, None)
            }
            PickShape::CylinderSegment { start, end, radius } => {
                let (dir, len) = seg(start, end);
                Axis::from_f32(start, dir, len, radius, 0.0, Some(end))
            }
            PickShape::ConeRay { origin, direction, half_angle } => {
                let slope = half_angle.tan();
                Axis::from_f32(origin, direction, f32::INFINITY, 0.0, slope, None)
            }
            PickShape::ConeSegment { start, end, half_angle } => {
                let (dir, len) = seg(start, end);
                Axis::from_f32(start, dir, len, 0.0, half_angle.tan(), Some(end))
            }
            PickShape::Point { .. } | PickShape::Bounds(_) => return None,
        })
    }

    /// The world box a volume-like shape covers (a point grows by the tolerance).
    pub(crate) fn volume_box(&self, tolerance: f32) -> Option<BoundingBox> {
        match self {
            PickShape::Point { point } => Some(BoundingBox { lower: *point - tolerance, upper: *point + tolerance }),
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
    /// A tube or cone axis (not exact), its f64 form widened from f32.
    fn from_f32(origin: Vec3, dir: Vec3, len: f32, r0: f32, slope: f32, end: Option<Vec3>) -> Axis {
        let precise =
            Precise { origin: origin.as_dvec3(), dir: dir.as_dvec3(), end: end.map(|e| e.as_dvec3()), len: len as f64 };
        Axis { origin, dir, len, r0, slope, exact: false, precise }
    }

    pub(crate) fn radius_at(&self, s: f32) -> f32 {
        self.r0 + self.slope * s
    }

    pub(crate) fn at(&self, s: f32) -> Vec3 {
        self.origin + self.dir * s
    }
}
