//! The instance traversal: every leaf reached from the locales, once per path through Links, with its
//! local-to-world transform, honouring Switch selections and OrderedGroup order. Renderers, picking and behaviors
//! all reuse this one walk.

use glam::{DMat4, Mat4};

use crate::error::{Result, SceneGraphError};
use crate::graph::VirtualUniverse;
use crate::handles::{LocaleId, NodeId};
use crate::node::NodeKind;

/// Java3D `SceneGraphPath`, compactly: the locale, the Links passed through (outermost first) and the node. The
/// nodes in between follow from parents, since a node has at most one.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct ScenePath {
    /// The locale the path starts at (`None` for a subgraph that is not attached).
    pub locale: Option<LocaleId>,
    /// The Links passed through, outermost first.
    pub links: Vec<NodeId>,
    /// The node at the end.
    pub node: NodeId,
}

impl ScenePath {
    /// Every node from the root BranchGroup down to the node, through the Links (and their SharedGroups).
    pub fn nodes(&self, u: &VirtualUniverse) -> Result<Vec<NodeId>> {
        let mut out = Vec::new();
        let mut segment_end = self.node;
        let mut links = self.links.iter().rev();
        loop {
            let mut seg = Vec::new();
            let mut cur = Some(segment_end);
            while let Some(c) = cur {
                seg.push(c);
                cur = u.parent(c)?;
            }
            seg.reverse();
            let top = seg[0];
            out.splice(0..0, seg);
            if matches!(u.node_kind(top)?, NodeKind::SharedGroup(_)) {
                let link = *links.next().ok_or(SceneGraphError::InvalidPath("path is missing a Link"))?;
                segment_end = link;
            } else {
                return Ok(out);
            }
        }
    }
}

/// The kind of leaf an instance is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LeafKind {
    /// A Shape3D.
    Shape,
    /// A Morph.
    Morph,
    /// A light.
    Light,
    /// A Background.
    Background,
    /// A Fog.
    Fog,
    /// A ViewPlatform.
    ViewPlatform,
}

/// One leaf instance met by [`VirtualUniverse::for_each_instance`].
#[derive(Clone, Copy, Debug)]
pub struct InstanceRef<'a> {
    /// The leaf.
    pub node: NodeId,
    /// What it is.
    pub leaf: LeafKind,
    /// The locale.
    pub locale: LocaleId,
    /// The Links passed through, outermost first.
    pub links: &'a [NodeId],
    /// Local-to-world transform of this instance, rounded to f32.
    pub local_to_vworld: Mat4,
    /// Local-to-world transform of this instance in double precision (as composed).
    pub local_to_vworld_f64: DMat4,
    /// Whether every node on the path is pickable.
    pub pickable: bool,
    /// Whether every node on the path is collidable.
    pub collidable: bool,
    /// Whether the path passes an OrderedGroup (drawing order then matters).
    pub ordered: bool,
}

/// An owned instance, as [`VirtualUniverse::instances`] returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Instance {
    /// The path to the leaf.
    pub path: ScenePath,
    /// What it is.
    pub leaf: LeafKind,
    /// Local-to-world transform of this instance, rounded to f32.
    pub local_to_vworld: Mat4,
    /// Local-to-world transform of this instance in double precision.
    pub local_to_vworld_f64: DMat4,
    /// Whether every node on the path is pickable.
    pub pickable: bool,
    /// Whether every node on the path is collidable.
    pub collidable: bool,
    /// Whether the path passes an OrderedGroup.
    pub ordered: bool,
}

enum Work {
    Visit { node: NodeId, pickable: bool, collidable: bool, ordered: bool },
    PopLink,
}

impl VirtualUniverse {
    /// Calls `f` with every visible leaf instance in drawing order: depth first, children in index order (an
    /// OrderedGroup's in its child index order), only the selected children of a Switch, and the subgraph of a
    /// SharedGroup once per Link path. Uses the cached transforms (call [`update`](Self::update) first for speed;
    /// results are right either way).
    pub fn for_each_instance(&self, mut f: impl FnMut(&InstanceRef<'_>)) {
        let mut links: Vec<NodeId> = Vec::new();
        let mut link_worlds: Vec<DMat4> = Vec::new();
        let mut stack: Vec<Work> = Vec::new();
        for (locale_id, locale) in self.locales.iter() {
            let base = DMat4::from_translation(locale.origin);
            for &bg in &locale.branch_graphs {
                link_worlds.clear();
                link_worlds.push(base);
                stack.push(Work::Visit { node: bg, pickable: true, collidable: true, ordered: false });
                while let Some(w) = stack.pop() {
                    let (id, pickable, collidable, ordered) = match w {
                        Work::PopLink => {
                            links.pop();
                            link_worlds.pop();
                            continue;
                        }
                        Work::Visit { node, pickable, collidable, ordered } => (node, pickable, collidable, ordered),
                    };
                    let node = &self.nodes[id];
                    let pickable = pickable && node.pickable;
                    let collidable = collidable && node.collidable;
                    let leaf = match &node.kind {
                        NodeKind::Shape3D(_) => Some(LeafKind::Shape),
                        NodeKind::Morph(_) => Some(LeafKind::Morph),
                        NodeKind::Light(_) => Some(LeafKind::Light),
                        NodeKind::Background(_) => Some(LeafKind::Background),
                        NodeKind::Fog(_) => Some(LeafKind::Fog),
                        NodeKind::ViewPlatform(_) => Some(LeafKind::ViewPlatform),
                        _ => None,
                    };
                    if let Some(leaf) = leaf {
                        let m = *link_worlds.last().expect("base") * self.frame_world(node.frame);
                        f(&InstanceRef {
                            node: id,
                            leaf,
                            locale: locale_id,
                            links: &links,
                            local_to_vworld: m.as_mat4(),
                            local_to_vworld_f64: m,
                            pickable,
                            collidable,
                            ordered,
                        });
                        continue;
                    }
                    let visit = |c: NodeId, ordered: bool| Work::Visit { node: c, pickable, collidable, ordered };
                    match &node.kind {
                        NodeKind::Link(Some(sg)) => {
                            let m = *link_worlds.last().expect("base") * self.frame_world(node.frame);
                            links.push(id);
                            link_worlds.push(m);
                            stack.push(Work::PopLink);
                            stack.push(visit(*sg, ordered));
                        }
                        NodeKind::Link(None) => {}
                        NodeKind::Switch(w) => {
                            for (i, &c) in node.children.iter().enumerate().rev() {
                                if w.selects(i) {
                                    stack.push(visit(c, ordered));
                                }
                            }
                        }
                        NodeKind::OrderedGroup(order) => match order {
                            Some(o) => stack.extend(o.iter().rev().map(|&i| visit(node.children[i], true))),
                            None => stack.extend(node.children.iter().rev().map(|&c| visit(c, true))),
                        },
                        _ => stack.extend(node.children.iter().rev().map(|&c| visit(c, ordered))),
                    }
                }
            }
        }
    }

    /// Every visible leaf instance (see [`for_each_instance`](Self::for_each_instance)), after bringing the caches
    /// up to date.
    pub fn instances(&mut self) -> Vec<Instance> {
        self.update();
        let mut out = Vec::new();
        self.for_each_instance(|i| {
            out.push(Instance {
                path: ScenePath { locale: Some(i.locale), links: i.links.to_vec(), node: i.node },
                leaf: i.leaf,
                local_to_vworld: i.local_to_vworld,
                local_to_vworld_f64: i.local_to_vworld_f64,
                pickable: i.pickable,
                collidable: i.collidable,
                ordered: i.ordered,
            })
        });
        out
    }
}
