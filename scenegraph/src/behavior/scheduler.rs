//! The behavior scheduler: activation by view-platform volumes, wakeup evaluation, scheduling-interval order, posts.

use std::collections::HashMap;

use glam::Mat4;

use super::wakeup::{ArmedCondition, ArmedCriterion, CollisionArmed, WakeupCondition, WakeupCriterion};
use super::{Behavior, BehaviorContext, BehaviorNode, InputEvent, MAX_SCHEDULING_INTERVAL};
use crate::error::{Result, SceneGraphError};
use crate::graph::VirtualUniverse;
use crate::handles::NodeId;
use crate::math::bounds::{BoundingSphere, Bounds};
use crate::node::NodeKind;
use crate::pick::CollisionDetector;
use crate::traverse::LeafKind;

/// The behavior side of the universe: user code, armed conditions, the clock.
#[derive(Default)]
pub(crate) struct Behaviors {
    pub(crate) order: Vec<NodeId>,
    pub(crate) slots: HashMap<NodeId, Slot>,
    pub(crate) frame: u64,
    pub(crate) time_ms: i64,
    pub(crate) posts: Vec<(NodeId, i32)>,
    pub(crate) collision: Option<CollisionDetector>,
}

impl std::fmt::Debug for Behaviors {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Behaviors")
            .field("count", &self.order.len())
            .field("frame", &self.frame)
            .field("time_ms", &self.time_ms)
            .finish()
    }
}

pub(crate) struct Slot {
    pub(crate) code: Option<Box<dyn Behavior>>,
    pub(crate) armed: Option<ArmedCondition>,
    pub(crate) initialized: bool,
    pub(crate) active: bool,
    /// The activation its conditions have seen (what WakeupOnActivation/Deactivation compare with): false after
    /// initialization and while disabled, so a behavior initialized, or enabled again, inside a volume is activated.
    pub(crate) seen_active: bool,
}

/// What one tick did.
#[derive(Debug, Default)]
pub struct TickReport {
    /// The frame number of the tick.
    pub frame: u64,
    /// Behaviors initialized this tick, in order.
    pub initialized: Vec<NodeId>,
    /// Behaviors whose `process_stimulus` ran, in the order they ran.
    pub processed: Vec<NodeId>,
    /// Errors behaviors reported.
    pub errors: Vec<(NodeId, SceneGraphError)>,
}

impl VirtualUniverse {
    /// A new Behavior leaf running `code`, scheduled where `scheduling_bounds` meet a view platform's activation
    /// volume.
    pub fn new_behavior(&mut self, code: Box<dyn Behavior>, scheduling_bounds: Option<Bounds>) -> Result<NodeId> {
        let id = self.insert_node(NodeKind::Behavior(BehaviorNode {
            scheduling_bounds,
            scheduling_bounding_leaf: None,
            enabled: true,
            scheduling_interval: 4,
        }));
        self.behaviors.order.push(id);
        self.behaviors
            .slots
            .insert(id, Slot { code: Some(code), armed: None, initialized: false, active: false, seen_active: false });
        Ok(id)
    }

    /// Enables or disables a behavior (Java3D `setEnable`); a disabled behavior is not woken.
    pub fn set_behavior_enable(&mut self, id: NodeId, enabled: bool) -> Result<()> {
        self.behavior_data_mut(id)?.enabled = enabled;
        Ok(())
    }

    /// Whether a behavior is enabled (Java3D `getEnable`).
    pub fn behavior_enable(&self, id: NodeId) -> Result<bool> {
        match &self.node(id)?.kind {
            NodeKind::Behavior(b) => Ok(b.enabled),
            other => Err(SceneGraphError::WrongNodeKind { expected: "Behavior", found: other.name() }),
        }
    }

    /// Sets the scheduling bounds.
    pub fn set_scheduling_bounds(&mut self, id: NodeId, bounds: Option<Bounds>) -> Result<()> {
        self.behavior_data_mut(id)?.scheduling_bounds = bounds;
        Ok(())
    }

    /// A new BoundingLeaf of `region` (in its local coordinates).
    pub fn new_bounding_leaf(&mut self, region: Bounds) -> Result<NodeId> {
        if region.to_box().lower.is_nan() || region.to_box().upper.is_nan() {
            return Err(SceneGraphError::NonFinite { what: "bounding leaf region" });
        }
        Ok(self.insert_node(NodeKind::BoundingLeaf(region)))
    }

    /// Makes a BoundingLeaf's region (moving with the leaf) the behavior's scheduling region; `None` goes back to
    /// the scheduling bounds.
    pub fn set_scheduling_bounding_leaf(&mut self, id: NodeId, leaf: Option<NodeId>) -> Result<()> {
        if let Some(l) = leaf {
            self.expect_kind(l, "BoundingLeaf", |k| matches!(k, NodeKind::BoundingLeaf(_)))?;
        }
        self.behavior_data_mut(id)?.scheduling_bounding_leaf = leaf;
        Ok(())
    }

    /// The world region where a behavior is scheduled: its bounding leaf's region, else its scheduling bounds.
    fn scheduling_region(&self, id: NodeId, data: &BehaviorNode) -> Option<Bounds> {
        if let Some(leaf) = data.scheduling_bounding_leaf
            && let Some(NodeKind::BoundingLeaf(b)) = self.nodes.get(leaf).map(|n| &n.kind)
        {
            let m = self.local_to_vworld(leaf).ok()?;
            return Some(b.transformed(&m));
        }
        let m = self.local_to_vworld(id).unwrap_or(Mat4::IDENTITY);
        data.scheduling_bounds.as_ref().map(|b| b.transformed(&m))
    }

    /// Sets the scheduling interval (0..=9).
    pub fn set_scheduling_interval(&mut self, id: NodeId, interval: u8) -> Result<()> {
        if interval > MAX_SCHEDULING_INTERVAL {
            return Err(SceneGraphError::InvalidParameter {
                name: "scheduling_interval",
                reason: format!("{interval} is above {MAX_SCHEDULING_INTERVAL}"),
            });
        }
        self.behavior_data_mut(id)?.scheduling_interval = interval;
        Ok(())
    }

    fn behavior_data_mut(&mut self, id: NodeId) -> Result<&mut BehaviorNode> {
        match &mut self.node_mut(id)?.kind {
            NodeKind::Behavior(b) => Ok(b),
            other => Err(SceneGraphError::WrongNodeKind { expected: "Behavior", found: other.name() }),
        }
    }

    /// The clock of the last tick, in milliseconds.
    pub fn time_ms(&self) -> i64 {
        self.behaviors.time_ms
    }

    /// Java3D `Alpha.pause()`: pauses the Alpha of an interpolator behavior at the universe's clock (the time of
    /// the last tick; Java3D reads its own clock), so its target holds still until
    /// [`resume_alpha`](Self::resume_alpha). An error for a behavior without an Alpha, or before the first tick
    /// (Java3D refuses a pause time ≤ 0).
    pub fn pause_alpha(&mut self, id: NodeId) -> Result<()> {
        let now = self.behaviors.time_ms;
        self.behavior_alpha(id)?.pause(now)
    }

    /// Java3D `Alpha.resume()`: resumes a paused Alpha at the universe's clock; its start time moves by the
    /// paused interval, so the motion continues where it stopped.
    pub fn resume_alpha(&mut self, id: NodeId) -> Result<()> {
        let now = self.behaviors.time_ms;
        self.behavior_alpha(id)?.resume(now)
    }

    /// Whether the behavior's Alpha is paused (Java3D `Alpha.isPaused()`).
    pub fn is_alpha_paused(&mut self, id: NodeId) -> Result<bool> {
        Ok(self.behavior_alpha(id)?.is_paused())
    }

    fn behavior_alpha(&mut self, id: NodeId) -> Result<&mut crate::interpolate::Alpha> {
        self.behavior_data_mut(id)?;
        let slot = self.behaviors.slots.get_mut(&id);
        slot.and_then(|s| s.code.as_mut()).and_then(|c| c.alpha_mut()).ok_or_else(|| {
            SceneGraphError::InvalidParameter {
                name: "behavior",
                reason: "the behavior has no Alpha (or is running)".into(),
            }
        })
    }

    /// The code of behavior `id` as its own type, to call its methods once the universe owns it (Java3D code keeps
    /// a reference to call, say, `OrbitBehavior.setRotationCenter`). An error when the node is not a behavior, the
    /// code is of another type, or it is running (from inside its own `process_stimulus`).
    ///
    /// ```
    /// use glam::Vec3;
    /// use scenegraph::*;
    /// use scenegraph::behavior::navigation::OrbitBehavior;
    ///
    /// let mut u = VirtualUniverse::new();
    /// let eye = u.new_transform_group(Transform3D::IDENTITY);
    /// let orbit = u.new_behavior(Box::new(OrbitBehavior::new(eye, Vec3::ZERO, 10.0)), None)?;
    /// u.behavior_mut::<OrbitBehavior>(orbit)?.distance = 20.0;
    /// assert_eq!(u.behavior::<OrbitBehavior>(orbit)?.distance, 20.0);
    /// # Ok::<(), SceneGraphError>(())
    /// ```
    pub fn behavior_mut<T: Behavior>(&mut self, id: NodeId) -> Result<&mut T> {
        self.behavior_data_mut(id)?;
        let code = self.behaviors.slots.get_mut(&id).and_then(|s| s.code.as_mut());
        let any: Option<&mut dyn std::any::Any> = code.map(|c| &mut **c as &mut dyn std::any::Any);
        any.and_then(|c| c.downcast_mut::<T>()).ok_or_else(|| wrong_behavior::<T>())
    }

    /// The code of behavior `id` as its own type (see [`behavior_mut`](Self::behavior_mut)).
    pub fn behavior<T: Behavior>(&self, id: NodeId) -> Result<&T> {
        match &self.node(id)?.kind {
            NodeKind::Behavior(_) => {}
            other => return Err(SceneGraphError::WrongNodeKind { expected: "Behavior", found: other.name() }),
        }
        let code = self.behaviors.slots.get(&id).and_then(|s| s.code.as_ref());
        let any: Option<&dyn std::any::Any> = code.map(|c| &**c as &dyn std::any::Any);
        any.and_then(|c| c.downcast_ref::<T>()).ok_or_else(|| wrong_behavior::<T>())
    }

    /// The frame number of the last tick.
    pub fn frame(&self) -> u64 {
        self.behaviors.frame
    }

    /// Whether a behavior was active (its scheduling bounds met a view platform's activation volume) at the last
    /// tick.
    pub fn is_behavior_active(&self, id: NodeId) -> Result<bool> {
        self.node(id)?;
        Ok(self.behaviors.slots.get(&id).is_some_and(|s| s.active))
    }

    /// Advances the clock to `time_ms` (never backwards) and runs one frame of behaviors: live, uninitialized ones
    /// are initialized; activation is recomputed from the view platforms; every enabled, active behavior whose
    /// wakeup condition holds runs, lower scheduling intervals first, then in creation order. Posts made now wake
    /// their listeners on the next tick. Deterministic: the same calls give the same frames.
    ///
    /// Behaviors may change the graph from `initialize` and `process_stimulus`, deleting or detaching any branch,
    /// their own included: a behavior deleted or no longer live by then is skipped for the rest of the tick.
    pub fn tick(&mut self, time_ms: i64, events: &[InputEvent]) -> Result<TickReport> {
        if time_ms < self.behaviors.time_ms {
            return Err(SceneGraphError::InvalidParameter {
                name: "time_ms",
                reason: format!("the clock cannot go back from {} to {time_ms}", self.behaviors.time_ms),
            });
        }
        self.update();
        self.behaviors.frame += 1;
        self.behaviors.time_ms = time_ms;
        let frame = self.behaviors.frame;
        let mut report = TickReport { frame, ..TickReport::default() };
        let incoming_posts = std::mem::take(&mut self.behaviors.posts);
        let mut new_posts = Vec::new();

        // A behavior no longer live loses its wakeup condition and is initialized again when it is live again
        // (Java3D clears it on removal).
        for id in &self.behaviors.order {
            if !self.nodes.get(*id).is_some_and(|n| n.live)
                && let Some(slot) = self.behaviors.slots.get_mut(id)
                && slot.initialized
            {
                slot.initialized = false;
                slot.armed = None;
                slot.active = false;
                slot.seen_active = false;
            }
        }

        // Activation volumes of the live view platforms, scaled with them (Java3D transforms the scheduling sphere
        // by the platform's local-to-vworld: the radius by its largest scale).
        let mut volumes: Vec<BoundingSphere> = Vec::new();
        self.for_each_instance(|i| {
            if i.leaf == LeafKind::ViewPlatform
                && let NodeKind::ViewPlatform(vp) = &self.nodes[i.node].kind
            {
                let scale = crate::math::transform::distance_scale(glam::DMat3::from_mat4(i.local_to_vworld_f64));
                volumes.push(BoundingSphere {
                    center: i.local_to_vworld_f64.transform_point3(glam::DVec3::ZERO).as_vec3(),
                    radius: (vp.activation_radius as f64 * scale).min(f32::MAX as f64) as f32,
                });
            }
        });
        let platforms: Vec<glam::Vec3> = volumes.iter().map(|s| s.center).collect();

        // Live behaviors in scheduling order.
        let mut live: Vec<(u8, usize, NodeId)> = Vec::new();
        for (k, &id) in self.behaviors.order.iter().enumerate() {
            if let Some(n) = self.nodes.get(id)
                && n.live
                && let NodeKind::Behavior(b) = &n.kind
            {
                live.push((b.scheduling_interval, k, id));
            }
        }
        live.sort_unstable();

        for &(_, _, id) in &live {
            // A behavior run earlier in this tick may have deleted or detached this one: then it does not run.
            let Some(NodeKind::Behavior(data)) = self.nodes.get(id).filter(|n| n.live).map(|n| n.kind.clone()) else {
                continue;
            };
            let Some(was_active) = self.behaviors.slots.get(&id).map(|s| s.active) else { continue };
            let active = self
                .scheduling_region(id, &data)
                .is_some_and(|wb| volumes.iter().any(|v| wb.intersects(&Bounds::Sphere(*v))));
            if let Some(slot) = self.behaviors.slots.get_mut(&id) {
                slot.active = active;
            }
            // Initialize once live, enabled or not (as Java3D does at go-live).
            if self.behaviors.slots.get(&id).is_some_and(|s| !s.initialized) {
                let cond = self.run_code(id, events, &[], &mut new_posts, &mut report.errors, None);
                report.initialized.push(id);
                // The code may have deleted its own behavior: then its slot is gone.
                if self.behaviors.slots.contains_key(&id) {
                    let armed = cond.map(|c| self.arm(c, &platforms));
                    if let Some(slot) = self.behaviors.slots.get_mut(&id) {
                        slot.initialized = true;
                        slot.armed = armed;
                        slot.seen_active = false;
                    }
                }
                continue;
            }
            if !data.enabled {
                // Not scheduled; enabled again, it is activated afresh.
                if let Some(slot) = self.behaviors.slots.get_mut(&id) {
                    slot.seen_active = false;
                }
                continue;
            }
            let seen_active = self.behaviors.slots.get(&id).is_some_and(|s| s.seen_active);
            let Some(mut armed) = self.behaviors.slots.get_mut(&id).and_then(|s| s.armed.take()) else { continue };
            if active && !was_active {
                // Back in range: elapsed waits start over (Java3D does not count time spent inactive).
                for c in &mut armed.criteria {
                    if matches!(c.criterion, WakeupCriterion::ElapsedTime(_) | WakeupCriterion::ElapsedFrames(_)) {
                        c.time = time_ms;
                        c.frame = frame;
                    }
                }
            }
            self.evaluate(&mut armed, id, seen_active, active, &platforms, &incoming_posts, events, frame, time_ms);
            if !active {
                // Conditions met while inactive are dropped, not remembered.
                for c in &mut armed.criteria {
                    c.triggered &= c.criterion == WakeupCriterion::Deactivation;
                }
            }
            if let Some(slot) = self.behaviors.slots.get_mut(&id) {
                slot.seen_active = active;
            }
            let triggered: Vec<bool> = armed.criteria.iter().map(|c| c.triggered).collect();
            let deactivation =
                armed.criteria.iter().any(|c| c.triggered && c.criterion == WakeupCriterion::Deactivation);
            let next = if (active || deactivation) && armed.condition.holds(&triggered) {
                let fired: Vec<WakeupCriterion> =
                    armed.criteria.iter().filter(|c| c.triggered).map(|c| c.criterion.clone()).collect();
                let fired_events: Vec<InputEvent> =
                    armed.criteria.iter().flat_map(|c| c.events.iter().copied()).collect();
                report.processed.push(id);
                let next = self.run_code(id, events, &fired_events, &mut new_posts, &mut report.errors, Some(&fired));
                if !self.behaviors.slots.contains_key(&id) {
                    continue;
                }
                next.map(|c| self.arm(c, &platforms))
            } else {
                Some(armed)
            };
            if let Some(slot) = self.behaviors.slots.get_mut(&id) {
                slot.armed = next;
            }
        }
        self.behaviors.posts = new_posts;
        self.update();
        Ok(report)
    }

    fn run_code(
        &mut self,
        id: NodeId,
        events: &[InputEvent],
        triggered_events: &[InputEvent],
        posts: &mut Vec<(NodeId, i32)>,
        errors: &mut Vec<(NodeId, SceneGraphError)>,
        fired: Option<&[WakeupCriterion]>,
    ) -> Option<WakeupCondition> {
        let mut code = self.behaviors.slots.get_mut(&id)?.code.take()?;
        let (time_ms, frame) = (self.behaviors.time_ms, self.behaviors.frame);
        let mut ctx =
            BehaviorContext { universe: self, node: id, time_ms, frame, events, triggered_events, posts, errors };
        let next = match fired {
            None => code.initialize(&mut ctx),
            Some(f) => code.process_stimulus(&mut ctx, f),
        };
        // Java3D refuses a bad criterion where it is made (WakeupOnElapsedTime throws for ms <= 0): a condition
        // holding one is reported and not armed, so the behavior waits for nothing, as after an exception.
        let next = match next.map(|c| c.validate().map(|()| c)) {
            Some(Err(e)) => {
                errors.push((id, e));
                None
            }
            other => other.and_then(Result::ok),
        };
        if let Some(slot) = self.behaviors.slots.get_mut(&id) {
            slot.code = Some(code);
        }
        next
    }

    fn arm(&mut self, condition: WakeupCondition, platforms: &[glam::Vec3]) -> ArmedCondition {
        let criteria = condition
            .criteria()
            .into_iter()
            .map(|criterion| {
                let stamp = match &criterion {
                    WakeupCriterion::TransformChange(tg) => self.frames.get(*tg).map_or(0, |f| f.stamp),
                    _ => 0,
                };
                let (inside, world) = self.criterion_state(&criterion, platforms);
                ArmedCriterion {
                    criterion,
                    frame: self.behaviors.frame,
                    time: self.behaviors.time_ms,
                    stamp,
                    inside,
                    world,
                    triggered: false,
                    events: Vec::new(),
                }
            })
            .collect();
        ArmedCondition { condition, criteria }
    }

    /// Inside / colliding now, and the armed node's world transform, for region and collision criteria.
    fn criterion_state(&mut self, c: &WakeupCriterion, platforms: &[glam::Vec3]) -> (bool, Option<Mat4>) {
        match c {
            WakeupCriterion::ViewPlatformEntry(b) | WakeupCriterion::ViewPlatformExit(b) => {
                (platforms.iter().any(|p| b.contains_point(*p)), None)
            }
            WakeupCriterion::CollisionEntry(armed, mode)
            | WakeupCriterion::CollisionExit(armed, mode)
            | WakeupCriterion::CollisionMovement(armed, mode) => {
                let mut det = self.behaviors.collision.take().unwrap_or_default();
                let hits = match armed {
                    CollisionArmed::Node(n) => det.colliding_with_node(self, *n, *mode),
                    CollisionArmed::Bounds(b) => det.colliding_with_bounds(self, b, *mode),
                };
                self.behaviors.collision = Some(det);
                let world = match armed {
                    CollisionArmed::Node(n) => self.local_to_vworld(*n).ok(),
                    CollisionArmed::Bounds(_) => None,
                };
                (hits.map(|h| !h.is_empty()).unwrap_or(false), world)
            }
            _ => (false, None),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn evaluate(
        &mut self,
        armed: &mut ArmedCondition,
        id: NodeId,
        was_active: bool,
        active: bool,
        platforms: &[glam::Vec3],
        posts: &[(NodeId, i32)],
        events: &[InputEvent],
        frame: u64,
        time_ms: i64,
    ) {
        for c in &mut armed.criteria {
            let fired = match &c.criterion {
                WakeupCriterion::ElapsedFrames(n) => frame > c.frame.saturating_add(*n as u64),
                // Saturating: a wait past the end of the clock never fires.
                WakeupCriterion::ElapsedTime(ms) => {
                    frame > c.frame && c.time.checked_add(*ms).is_some_and(|due| time_ms >= due)
                }
                WakeupCriterion::Activation => active && !was_active,
                WakeupCriterion::Deactivation => was_active && !active,
                WakeupCriterion::BehaviorPost { behavior, id: want } => {
                    posts.iter().any(|(from, pid)| behavior.is_none_or(|b| b == *from) && (*want == 0 || *want == *pid))
                }
                WakeupCriterion::TransformChange(tg) => self.frames.get(*tg).is_some_and(|f| f.stamp > c.stamp),
                WakeupCriterion::Input(mask) => {
                    let mine: Vec<InputEvent> = events.iter().filter(|e| mask.matches(e)).copied().collect();
                    let any = !mine.is_empty();
                    c.events = mine;
                    any
                }
                region @ (WakeupCriterion::ViewPlatformEntry(_) | WakeupCriterion::ViewPlatformExit(_)) => {
                    let (now, _) = self.criterion_state(&region.clone(), platforms);
                    let was = std::mem::replace(&mut c.inside, now);
                    if matches!(region, WakeupCriterion::ViewPlatformEntry(_)) { now && !was } else { was && !now }
                }
                coll @ (WakeupCriterion::CollisionEntry(..)
                | WakeupCriterion::CollisionExit(..)
                | WakeupCriterion::CollisionMovement(..)) => {
                    let (now, world) = self.criterion_state(&coll.clone(), platforms);
                    let was = std::mem::replace(&mut c.inside, now);
                    let moved = world != c.world;
                    c.world = world;
                    match coll {
                        WakeupCriterion::CollisionEntry(..) => now && !was,
                        WakeupCriterion::CollisionExit(..) => was && !now,
                        _ => now && was && moved,
                    }
                }
            };
            let _ = id;
            c.triggered |= fired;
        }
    }
}

fn wrong_behavior<T>() -> SceneGraphError {
    SceneGraphError::InvalidParameter {
        name: "behavior",
        reason: format!("the behavior is not a {} (or is running)", std::any::type_name::<T>()),
    }
}
