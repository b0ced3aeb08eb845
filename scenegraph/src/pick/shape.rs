//! [`PickShape`]: Java3D's pick shapes, checked at construction.

use glam::Vec3;

use crate::error::{Result, SceneGraphError};
use crate::math::bounds::{BoundingBox, Bounds};

/// What to pick with (Java3D `PickRay`, `PickSegment`, `PickPoint`, `PickBounds`, `PickCylinderRay`,
/// `PickCylinderSegment`, `PickConeRay`, `PickConeSegment`). Built through the constructors, which refuse a zero or
/// non-finite direction, a negative radius and a cone angle outside (0, π/2).
#[derive(Clone, Debug, PartialEq)]
pub enum PickShape {
    /// A ray from `origin` along the unit `direction`.
    Ray {
        /// Start.
        origin: Vec3,
        /// Unit direction.
        direction: Vec3,
    },
    /// The segment from `start` to `end`.
    Segment {
        /// Start.
        start: Vec3,
        /// End.
        end: Vec3,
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
    /// Java3D `PickRay`.
    pub fn ray(origin: Vec3, direction: Vec3) -> Result<Self> {
        Ok(PickShape::Ray { origin: finite(origin, "ray origin")?, direction: unit(direction)? })
    }

    /// Java3D `PickSegment`.
    pub fn segment(start: Vec3, end: Vec3) -> Result<Self> {
        let (start, end) = segment(start, end)?;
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
                finite(*origin, "ray origin")?;
                unit_dir(*direction)
            }
            PickShape::Segment { start, end } => segment(*start, *end).map(|_| ()),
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
            PickShape::Ray { origin, direction } => {
                Axis { origin, dir: direction, len: f32::INFINITY, r0: tolerance, slope: 0.0, exact: true, end: None }
            }
            PickShape::Segment { start, end } => {
                let (dir, len) = seg(start, end);
                Axis { origin: start, dir, len, r0: tolerance, slope: 0.0, exact: true, end: Some(end) }
            }
            PickShape::CylinderRay { origin, direction, radius } => {
                Axis { origin, dir: direction, len: f32::INFINITY, r0: radius, slope: 0.0, exact: false, end: None }
            }
            PickShape::CylinderSegment { start, end, radius } => {
                let (dir, len) = seg(start, end);
                Axis { origin: start, dir, len, r0: radius, slope: 0.0, exact: false, end: Some(end) }
            }
            PickShape::ConeRay { origin, direction, half_angle } => {
                let slope = half_angle.tan();
                Axis { origin, dir: direction, len: f32::INFINITY, r0: 0.0, slope, exact: false, end: None }
            }
            PickShape::ConeSegment { start, end, half_angle } => {
                let (dir, len) = seg(start, end);
                Axis { origin: start, dir, len, r0: 0.0, slope: half_angle.tan(), exact: false, end: Some(end) }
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
    /// The end point of a segment, as given (`origin + dir·len` rounds).
    pub(crate) end: Option<Vec3>,
}

impl Axis {
    pub(crate) fn radius_at(&self, s: f32) -> f32 {
        self.r0 + self.slope * s
    }

    pub(crate) fn at(&self, s: f32) -> Vec3 {
        self.origin + self.dir * s
    }
}
