//! Wakeup criteria and conditions (Java3D `WakeupOn*`, `WakeupOr`, `WakeupAnd`, `WakeupAndOfOrs`, `WakeupOrOfAnds`),
//! and their armed state.

use glam::Mat4;

use super::input::{InputEvent, InputMask};
use crate::handles::NodeId;
use crate::math::bounds::Bounds;
use crate::pick::CollisionMode;

/// What a collision wakeup watches: a node's geometry or bounds, or a fixed volume.
#[derive(Clone, Debug, PartialEq)]
pub enum CollisionArmed {
    /// A node (group or shape) of the scene.
    Node(NodeId),
    /// A volume in world coordinates.
    Bounds(Bounds),
}

/// One wakeup criterion.
#[derive(Clone, Debug, PartialEq)]
pub enum WakeupCriterion {
    /// Java3D `WakeupOnElapsedFrames(n)`: after `n` more frames (0: the next frame).
    ElapsedFrames(u32),
    /// Java3D `WakeupOnElapsedTime(ms)`: once `ms` milliseconds of the universe's clock have passed.
    ElapsedTime(i64),
    /// Java3D `WakeupOnActivation`: the scheduling bounds start meeting a view platform's activation volume.
    Activation,
    /// Java3D `WakeupOnDeactivation`: they stop meeting it.
    Deactivation,
    /// Java3D `WakeupOnBehaviorPost`: a post from `behavior` (any when `None`) with `id` (any when 0).
    BehaviorPost {
        /// The posting behavior, or any.
        behavior: Option<NodeId>,
        /// The id, or 0 for any.
        id: i32,
    },
    /// Java3D `WakeupOnTransformChange`: the TransformGroup's transform was set.
    TransformChange(NodeId),
    /// Java3D `WakeupOnViewPlatformEntry`: a view platform moves into the region (world coordinates).
    ViewPlatformEntry(Bounds),
    /// Java3D `WakeupOnViewPlatformExit`.
    ViewPlatformExit(Bounds),
    /// Java3D `WakeupOnCollisionEntry`: the armed object starts colliding with something.
    CollisionEntry(CollisionArmed, CollisionMode),
    /// Java3D `WakeupOnCollisionExit`: it stops colliding.
    CollisionExit(CollisionArmed, CollisionMode),
    /// Java3D `WakeupOnCollisionMovement`: it moves while colliding.
    CollisionMovement(CollisionArmed, CollisionMode),
    /// Java3D `WakeupOnAWTEvent`: input of the masked kinds arrived.
    Input(InputMask),
}

impl WakeupCriterion {
    /// Java3D `WakeupOnElapsedTime(ms)`, refusing `ms <= 0` as Java3D does (its constructor throws).
    ///
    /// ```
    /// use scenegraph::behavior::WakeupCriterion;
    /// assert!(WakeupCriterion::elapsed_time(250).is_ok());
    /// assert!(WakeupCriterion::elapsed_time(0).is_err());
    /// ```
    pub fn elapsed_time(ms: i64) -> crate::Result<Self> {
        let c = WakeupCriterion::ElapsedTime(ms);
        c.validate()?;
        Ok(c)
    }

    /// Checks what Java3D's constructors check: an elapsed time of at least 1 ms.
    pub fn validate(&self) -> crate::Result<()> {
        match self {
            WakeupCriterion::ElapsedTime(ms) if *ms <= 0 => Err(crate::SceneGraphError::InvalidParameter {
                name: "WakeupOnElapsedTime",
                reason: format!("{ms} ms: the wait must be at least 1 ms"),
            }),
            _ => Ok(()),
        }
    }
}

/// A condition over criteria.
#[derive(Clone, Debug, PartialEq)]
pub enum WakeupCondition {
    /// A single criterion.
    On(WakeupCriterion),
    /// Java3D `WakeupOr`: any of them.
    Or(Vec<WakeupCriterion>),
    /// Java3D `WakeupAnd`: all of them (each remembered once triggered).
    And(Vec<WakeupCriterion>),
    /// Java3D `WakeupAndOfOrs`: every group has one triggered.
    AndOfOrs(Vec<Vec<WakeupCriterion>>),
    /// Java3D `WakeupOrOfAnds`: some group has all triggered.
    OrOfAnds(Vec<Vec<WakeupCriterion>>),
}

impl From<WakeupCriterion> for WakeupCondition {
    fn from(c: WakeupCriterion) -> Self {
        WakeupCondition::On(c)
    }
}

impl WakeupCondition {
    /// Every criterion, in order.
    /// Checks every criterion ([`WakeupCriterion::validate`]).
    pub fn validate(&self) -> crate::Result<()> {
        self.criteria().iter().try_for_each(WakeupCriterion::validate)
    }

    pub(crate) fn criteria(&self) -> Vec<WakeupCriterion> {
        match self {
            WakeupCondition::On(c) => vec![c.clone()],
            WakeupCondition::Or(v) | WakeupCondition::And(v) => v.clone(),
            WakeupCondition::AndOfOrs(g) | WakeupCondition::OrOfAnds(g) => g.iter().flatten().cloned().collect(),
        }
    }

    /// Whether the condition holds, given which criteria (in `criteria()` order) have triggered.
    pub(crate) fn holds(&self, triggered: &[bool]) -> bool {
        match self {
            WakeupCondition::On(_) => triggered[0],
            WakeupCondition::Or(_) => triggered.iter().any(|t| *t),
            WakeupCondition::And(_) => !triggered.is_empty() && triggered.iter().all(|t| *t),
            WakeupCondition::AndOfOrs(groups) => {
                let mut k = 0;
                groups.iter().all(|g| {
                    let any = triggered[k..k + g.len()].iter().any(|t| *t);
                    k += g.len();
                    any
                })
            }
            WakeupCondition::OrOfAnds(groups) => {
                let mut k = 0;
                groups.iter().any(|g| {
                    let all = !g.is_empty() && triggered[k..k + g.len()].iter().all(|t| *t);
                    k += g.len();
                    all
                })
            }
        }
    }
}

/// A criterion's state since it was armed.
#[derive(Clone, Debug)]
pub(crate) struct ArmedCriterion {
    pub(crate) criterion: WakeupCriterion,
    pub(crate) frame: u64,
    pub(crate) time: i64,
    /// Transform stamp at arming (TransformChange).
    pub(crate) stamp: u64,
    /// Inside / colliding at the last check (view platform and collision criteria).
    pub(crate) inside: bool,
    /// The armed node's world transform at the last check (CollisionMovement).
    pub(crate) world: Option<Mat4>,
    pub(crate) triggered: bool,
    pub(crate) events: Vec<InputEvent>,
}

/// An armed condition.
#[derive(Clone, Debug)]
pub(crate) struct ArmedCondition {
    pub(crate) condition: WakeupCondition,
    pub(crate) criteria: Vec<ArmedCriterion>,
}
