//! [`DistanceLod`]: Java3D's `DistanceLOD`, a behavior that picks each of its Switches' child by the viewer's
//! distance.

use glam::{DMat3, DVec3, Vec3};

use super::wakeup::{WakeupCondition, WakeupCriterion};
use super::{Behavior, BehaviorContext};
use crate::error::{Result, SceneGraphError};
use crate::handles::NodeId;
use crate::node::WhichChild;

/// Java3D `DistanceLOD`: every frame, the distance from the first view's platform (the first live platform when no
/// view names one) to `position` (in the behavior's
/// local coordinates, carried to the world and divided back by the world transform's distance scale, as Java3D does)
/// selects child `i` of every Switch, where `i` is the first level with `distance ≤ distances[i]`, or
/// `distances.len()` beyond the last. Switches need `AllowSwitchWrite` once live; a Switch already showing that
/// child is not written.
///
/// ```
/// use scenegraph::*;
/// use scenegraph::behavior::DistanceLod;
/// use glam::Vec3;
///
/// let mut u = VirtualUniverse::new();
/// let sw = u.new_switch(WhichChild::None);
/// let lod = DistanceLod::new(vec![10.0, 50.0], Vec3::ZERO, vec![sw]).unwrap();
/// assert_eq!(lod.level(5.0), 0);
/// assert_eq!(lod.level(20.0), 1);
/// assert_eq!(lod.level(80.0), 2);
/// ```
#[derive(Clone, Debug)]
pub struct DistanceLod {
    distances: Vec<f32>,
    position: Vec3,
    switches: Vec<NodeId>,
}

impl DistanceLod {
    /// A level-of-detail behavior over `switches` (Java3D `DistanceLOD(float[], Point3f)` plus `addSwitch`):
    /// `distances` must be finite, non-negative and ascending, `position` finite.
    pub fn new(distances: Vec<f32>, position: Vec3, switches: Vec<NodeId>) -> Result<Self> {
        if distances.is_empty() || !distances.iter().all(|d| d.is_finite() && *d >= 0.0) {
            return Err(SceneGraphError::InvalidParameter {
                name: "distances",
                reason: "a DistanceLOD needs at least one finite, non-negative distance".into(),
            });
        }
        if distances.windows(2).any(|w| w[1] < w[0]) {
            return Err(SceneGraphError::InvalidParameter {
                name: "distances",
                reason: "the distances must ascend".into(),
            });
        }
        if !position.is_finite() {
            return Err(SceneGraphError::NonFinite { what: "DistanceLOD position" });
        }
        Ok(Self { distances, position, switches })
    }

    /// The level (child index) a distance selects, Java3D's rule.
    pub fn level(&self, distance: f64) -> usize {
        self.distances.iter().position(|&d| distance <= d as f64).unwrap_or(self.distances.len())
    }

    /// The Switches it drives (Java3D `getSwitch`).
    pub fn switches(&self) -> &[NodeId] {
        &self.switches
    }

    /// The distances (Java3D `getDistances`).
    pub fn distances(&self) -> &[f32] {
        &self.distances
    }
}

fn every_frame() -> Option<WakeupCondition> {
    Some(WakeupCriterion::ElapsedFrames(0).into())
}

impl Behavior for DistanceLod {
    fn initialize(&mut self, _: &mut BehaviorContext<'_>) -> Option<WakeupCondition> {
        every_frame()
    }

    fn process_stimulus(&mut self, ctx: &mut BehaviorContext<'_>, _: &[WakeupCriterion]) -> Option<WakeupCondition> {
        let u = &mut *ctx.universe;
        // The first view's platform (Java3D: the behavior's view), else the first live platform.
        let eye = match u.views().next().and_then(|(_, v)| v.view_platform) {
            Some(vp) => u.local_to_vworld_f64(vp).ok(),
            None => {
                let mut first = None;
                u.for_each_instance(|i| {
                    if first.is_none() && i.leaf == crate::traverse::LeafKind::ViewPlatform {
                        first = Some(i.local_to_vworld_f64);
                    }
                });
                first
            }
        };
        let (Ok(here), Some(eye)) = (u.local_to_vworld_f64(ctx.node), eye) else { return every_frame() };
        let centre = here.transform_point3(self.position.as_dvec3());
        let scale = crate::math::transform::distance_scale(DMat3::from_mat4(here));
        let distance = centre.distance(eye.transform_point3(DVec3::ZERO)) / if scale > 0.0 { scale } else { 1.0 };
        let level = self.level(distance);
        let mut errors = Vec::new();
        for &sw in &self.switches {
            match u.which_child(sw) {
                Ok(WhichChild::Index(k)) if *k == level => {}
                Ok(_) => {
                    if let Err(e) = u.set_which_child(sw, WhichChild::Index(level)) {
                        errors.push(e);
                    }
                }
                Err(e) => errors.push(e),
            }
        }
        for e in errors {
            ctx.report(e);
        }
        every_frame()
    }
}
