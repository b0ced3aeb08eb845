//! Behaviors: leaves owning user code, woken by conditions, run by a scheduler the application advances with an
//! explicit clock (`universe.tick(time_ms, events)`), so the same inputs give the same frames.

pub mod input;
pub mod lod;
pub mod navigation;
pub(crate) mod scheduler;
pub mod wakeup;

pub use input::{InputEvent, InputMask, Key, MouseButton};
pub use lod::DistanceLod;
pub use navigation::{KeyNavigatorBehavior, OrbitBehavior};
pub use scheduler::TickReport;
pub use wakeup::{CollisionArmed, WakeupCondition, WakeupCriterion};

use crate::error::SceneGraphError;
use crate::graph::VirtualUniverse;
use crate::handles::NodeId;
use crate::math::bounds::Bounds;

/// User code of a Behavior leaf (Java3D's `Behavior` subclass).
///
/// `initialize` runs once, the first tick the behavior is live; each returns the condition to wait for next
/// (Java3D's `wakeupOn`), or `None` to sleep until re-armed by nothing (for good).
///
/// ```
/// use scenegraph::*;
/// use scenegraph::behavior::*;
///
/// /// Counts frames and posts id 7 every third one.
/// struct Counter(u32);
/// impl Behavior for Counter {
///     fn initialize(&mut self, _: &mut BehaviorContext<'_>) -> Option<WakeupCondition> {
///         Some(WakeupCriterion::ElapsedFrames(0).into())
///     }
///     fn process_stimulus(&mut self, ctx: &mut BehaviorContext<'_>, _: &[WakeupCriterion]) -> Option<WakeupCondition> {
///         self.0 += 1;
///         if self.0 % 3 == 0 {
///             ctx.post_id(7);
///         }
///         Some(WakeupCriterion::ElapsedFrames(0).into())
///     }
/// }
///
/// let mut u = VirtualUniverse::new();
/// let root = u.new_branch_group();
/// let b = u.new_behavior(Box::new(Counter(0)), Some(BoundingSphere::new(glam::Vec3::ZERO, 100.0)?.into()))?;
/// let vp = u.new_view_platform(ViewPlatform::default())?;
/// u.add_child(root, b)?;
/// u.add_child(root, vp)?;
/// u.add_branch_graph(u.default_locale(), root)?;
/// let mut ran = 0;
/// for frame in 0..4 {
///     ran += u.tick(frame * 16, &[])?.processed.len();
/// }
/// assert_eq!(ran, 3, "initialized on the first tick, then run every frame after it");
/// # Ok::<(), SceneGraphError>(())
/// ```
pub trait Behavior: std::any::Any {
    /// Called once when the behavior first ticks live; returns the first wakeup condition.
    fn initialize(&mut self, ctx: &mut BehaviorContext<'_>) -> Option<WakeupCondition>;

    /// Called when the wakeup condition holds, with the criteria that triggered; returns the next condition.
    fn process_stimulus(
        &mut self,
        ctx: &mut BehaviorContext<'_>,
        triggered: &[WakeupCriterion],
    ) -> Option<WakeupCondition>;

    /// The [`Alpha`](crate::interpolate::Alpha) that drives this behavior, if it has one (the interpolators do), so
    /// [`VirtualUniverse::pause_alpha`](crate::VirtualUniverse::pause_alpha) can pause it on the universe's clock.
    fn alpha_mut(&mut self) -> Option<&mut crate::interpolate::Alpha> {
        None
    }
}

/// What a behavior sees while it runs: the universe (mutable), its own node, the clock, the input of this tick.
pub struct BehaviorContext<'a> {
    /// The universe; changes go through its capability checks as any other change does.
    pub universe: &'a mut VirtualUniverse,
    /// The behavior's own node.
    pub node: NodeId,
    /// The clock, in milliseconds.
    pub time_ms: i64,
    /// The frame number of this tick.
    pub frame: u64,
    /// Input events delivered with this tick.
    pub events: &'a [InputEvent],
    /// Events of the criteria that triggered (for `Input` criteria).
    pub triggered_events: &'a [InputEvent],
    pub(crate) posts: &'a mut Vec<(NodeId, i32)>,
    pub(crate) errors: &'a mut Vec<(NodeId, SceneGraphError)>,
}

impl BehaviorContext<'_> {
    /// Java3D `postId`: wakes behaviors waiting on a post from this behavior with this id, next tick.
    pub fn post_id(&mut self, id: i32) {
        self.posts.push((self.node, id));
    }

    /// Records an error; `tick` returns them in its report instead of stopping other behaviors.
    pub fn report(&mut self, e: SceneGraphError) {
        self.errors.push((self.node, e));
    }

    /// Records the error of a result, if any.
    pub fn check<T>(&mut self, r: crate::Result<T>) -> Option<T> {
        match r {
            Ok(v) => Some(v),
            Err(e) => {
                self.report(e);
                None
            }
        }
    }
}

/// The node data of a Behavior leaf.
#[derive(Clone, Debug, PartialEq)]
pub struct BehaviorNode {
    /// Where it is scheduled: it runs only while these bounds (in its local coordinates) meet a view platform's
    /// activation volume. `None`: never scheduled, as in Java3D.
    pub scheduling_bounds: Option<Bounds>,
    /// A BoundingLeaf whose region replaces the scheduling bounds (Java3D `setSchedulingBoundingLeaf`).
    pub scheduling_bounding_leaf: Option<NodeId>,
    /// Enabled.
    pub enabled: bool,
    /// Java3D's scheduling interval 0..=9: lower intervals run first within a tick.
    pub scheduling_interval: u8,
}

/// The highest scheduling interval (Java3D `getNumSchedulingIntervals() − 1`).
pub const MAX_SCHEDULING_INTERVAL: u8 = 9;
