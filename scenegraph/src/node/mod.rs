//! Node kinds, one file per family, and [`NodeKind`] over them.

pub mod environment;
pub mod group;
pub mod light;
pub mod morph;
pub mod shape;
pub mod view;

use crate::handles::NodeId;
use crate::math::transform::Transform3D;

pub use environment::{Background, Fog, FogKind};
pub use group::WhichChild;
pub use light::{Light, LightKind};
pub use morph::Morph;
pub use shape::Shape3D;
pub use view::{ProjectionPolicy, View, ViewPlatform};

/// SharedGroup data: the Links that reference it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SharedData {
    pub(crate) links: Vec<NodeId>,
    pub(crate) live_links: u32,
}

impl SharedData {
    /// The Links that reference this SharedGroup.
    pub fn links(&self) -> &[NodeId] {
        &self.links
    }
}

/// What a node is, with its kind-specific data.
#[derive(Clone, Debug, PartialEq)]
pub enum NodeKind {
    /// Java3D `Group`.
    Group,
    /// Java3D `BranchGroup`: the unit attached to a locale, detached, and compiled.
    BranchGroup,
    /// Java3D `TransformGroup`.
    TransformGroup(Transform3D),
    /// Java3D `Switch`.
    Switch(WhichChild),
    /// Java3D `OrderedGroup`: children drawn in order (`None`: index order).
    OrderedGroup(Option<Vec<usize>>),
    /// Java3D `SharedGroup`: a subgraph reached through Links only.
    SharedGroup(SharedData),
    /// Java3D `Link`: an instance of a SharedGroup.
    Link(Option<NodeId>),
    /// Java3D `Shape3D`.
    Shape3D(Shape3D),
    /// Java3D `Morph`.
    Morph(Morph),
    /// A light.
    Light(Light),
    /// Java3D `Background`.
    Background(Background),
    /// A fog.
    Fog(Fog),
    /// Java3D `ViewPlatform`.
    ViewPlatform(ViewPlatform),
    /// Java3D `Behavior` (its code lives in the universe's scheduler).
    Behavior(crate::behavior::BehaviorNode),
    /// Java3D `BoundingLeaf`: a region in its own local coordinates that moves with the graph, for scheduling
    /// bounds that follow an object.
    BoundingLeaf(crate::math::bounds::Bounds),
}

impl NodeKind {
    /// Java3D's class name for the kind.
    pub fn name(&self) -> &'static str {
        match self {
            NodeKind::Group => "Group",
            NodeKind::BranchGroup => "BranchGroup",
            NodeKind::TransformGroup(_) => "TransformGroup",
            NodeKind::Switch(_) => "Switch",
            NodeKind::OrderedGroup(_) => "OrderedGroup",
            NodeKind::SharedGroup(_) => "SharedGroup",
            NodeKind::Link(_) => "Link",
            NodeKind::Shape3D(_) => "Shape3D",
            NodeKind::Morph(_) => "Morph",
            NodeKind::Light(l) => match l.kind {
                LightKind::Ambient => "AmbientLight",
                LightKind::Directional { .. } => "DirectionalLight",
                LightKind::Point { .. } => "PointLight",
                LightKind::Spot { .. } => "SpotLight",
            },
            NodeKind::Background(_) => "Background",
            NodeKind::Fog(f) => match f.kind {
                FogKind::Linear { .. } => "LinearFog",
                FogKind::Exponential { .. } => "ExponentialFog",
            },
            NodeKind::ViewPlatform(_) => "ViewPlatform",
            NodeKind::Behavior(_) => "Behavior",
            NodeKind::BoundingLeaf(_) => "BoundingLeaf",
        }
    }

    /// Whether it can have children.
    pub fn is_group(&self) -> bool {
        matches!(
            self,
            NodeKind::Group
                | NodeKind::BranchGroup
                | NodeKind::TransformGroup(_)
                | NodeKind::Switch(_)
                | NodeKind::OrderedGroup(_)
                | NodeKind::SharedGroup(_)
        )
    }

    /// Whether Java3D refuses it below a SharedGroup.
    pub fn illegal_in_shared_group(&self) -> bool {
        matches!(
            self,
            NodeKind::Background(_)
                | NodeKind::Fog(_)
                | NodeKind::ViewPlatform(_)
                | NodeKind::Behavior(_)
                | NodeKind::BoundingLeaf(_)
        )
    }
}
