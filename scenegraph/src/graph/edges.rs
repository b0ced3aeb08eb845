//! Parent/child and Link edges, with Java3D's invariants: one parent per node, no cycles, SharedGroups reached only
//! through Links and free of the leaves Java3D refuses there, only BranchGroups added to or removed from live groups.

use std::collections::HashSet;

use glam::DMat4;

use super::{Capability, Change, LocaleId, NodeId, VirtualUniverse};
use crate::error::{Result, SceneGraphError};
use crate::node::NodeKind;

impl VirtualUniverse {
    fn check_group_capability(&self, parent: NodeId, c: Capability) -> Result<()> {
        let p = self.node(parent)?;
        if !p.kind.is_group() {
            return Err(SceneGraphError::WrongNodeKind { expected: "group", found: p.kind.name() });
        }
        if p.live_or_compiled() && !p.capabilities.contains(c) {
            return Err(SceneGraphError::CapabilityNotSet { capability: c, kind: "node" });
        }
        Ok(())
    }

    /// Every check of attaching `child` below `parent`, before anything changes.
    fn check_attach(&self, parent: NodeId, child: NodeId) -> Result<()> {
        let p = self.node(parent)?;
        let c = self.node(child)?;
        if matches!(c.kind, NodeKind::SharedGroup(_)) {
            return Err(SceneGraphError::SharedGroupAsChild);
        }
        if c.parent.is_some() || c.locale.is_some() {
            return Err(SceneGraphError::MultipleParent);
        }
        if p.live_or_compiled() && !matches!(c.kind, NodeKind::BranchGroup) {
            return Err(SceneGraphError::RestrictedAccess(
                "only a BranchGroup can be added to a live or compiled group",
            ));
        }
        let root = self.root_of(parent)?;
        if root == child {
            return Err(SceneGraphError::Cycle);
        }
        if matches!(self.nodes[root].kind, NodeKind::SharedGroup(_)) {
            if let Some(kind) = self.illegal_leaf_below(child) {
                return Err(SceneGraphError::IllegalSharing { kind });
            }
            if self.reaches_shared_group(child, root) {
                return Err(SceneGraphError::Cycle);
            }
        }
        self.check_world_finite(child, self.frame_for_children(parent), None, None)
    }

    /// The name of the first leaf below `top` that Java3D refuses in a SharedGroup.
    fn illegal_leaf_below(&self, top: NodeId) -> Option<&'static str> {
        let mut stack = vec![top];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n];
            if node.kind.illegal_in_shared_group() {
                return Some(node.kind.name());
            }
            stack.extend(node.children.iter().copied());
        }
        None
    }

    /// Whether a Link in `top`'s subgraph (or in a SharedGroup reached from it) references `target`.
    pub(crate) fn reaches_shared_group(&self, top: NodeId, target: NodeId) -> bool {
        let mut seen = HashSet::new();
        let mut stack = vec![top];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n];
            if let NodeKind::Link(Some(sg)) = node.kind {
                if sg == target {
                    return true;
                }
                if seen.insert(sg) {
                    stack.push(sg);
                }
            }
            stack.extend(node.children.iter().copied());
        }
        false
    }

    fn attach(&mut self, parent: NodeId, index: usize, child: NodeId) {
        self.structure_version += 1;
        let p = &mut self.nodes[parent];
        p.children.insert(index, child);
        if let NodeKind::OrderedGroup(Some(order)) = &mut p.kind {
            // The new child is drawn last; indices at or after it shift up.
            for o in order.iter_mut() {
                if *o >= index {
                    *o += 1;
                }
            }
            order.push(index);
        }
        self.nodes[child].parent = Some(parent);
        let frame = self.frame_for_children(parent);
        self.reframe(child, frame);
        if self.nodes[parent].live {
            self.set_live_subtree(child, true);
        }
        self.mark_bounds_dirty(parent);
        self.record(Change::Attached { parent: Some(parent), child });
    }

    fn check_detach_child(&self, parent: NodeId, index: usize) -> Result<NodeId> {
        self.check_group_capability(parent, Capability::AllowChildrenWrite)?;
        let p = &self.nodes[parent];
        let child =
            *p.children.get(index).ok_or(SceneGraphError::ChildIndexOutOfRange { index, len: p.children.len() })?;
        // Java3D `Group.removeChild`: on a live or compiled group, only a BranchGroup with ALLOW_DETACH.
        if p.live_or_compiled() {
            let c = &self.nodes[child];
            if !matches!(c.kind, NodeKind::BranchGroup) {
                return Err(SceneGraphError::RestrictedAccess(
                    "only a BranchGroup can be removed from a live or compiled group",
                ));
            }
            if !c.capabilities.contains(Capability::AllowDetach) {
                return Err(SceneGraphError::CapabilityNotSet { capability: Capability::AllowDetach, kind: "node" });
            }
        }
        Ok(child)
    }

    fn detach_child(&mut self, parent: NodeId, index: usize) -> NodeId {
        self.structure_version += 1;
        let p = &mut self.nodes[parent];
        let child = p.children.remove(index);
        if let NodeKind::OrderedGroup(Some(order)) = &mut p.kind {
            order.retain(|o| *o != index);
            for o in order.iter_mut() {
                if *o > index {
                    *o -= 1;
                }
            }
        }
        self.nodes[child].parent = None;
        self.reframe(child, None);
        if self.nodes[child].live {
            self.set_live_subtree(child, false);
        }
        self.mark_bounds_dirty(parent);
        self.record(Change::Detached { parent: Some(parent), child });
        child
    }

    /// Appends `child` to `parent`'s children (Java3D `addChild`). The child must have no parent, must not be a
    /// SharedGroup, and must not close a cycle; a live or compiled parent needs `ALLOW_CHILDREN_EXTEND` and
    /// takes only BranchGroups.
    pub fn add_child(&mut self, parent: NodeId, child: NodeId) -> Result<()> {
        self.check_group_capability(parent, Capability::AllowChildrenExtend)?;
        self.check_attach(parent, child)?;
        let index = self.nodes[parent].children.len();
        self.attach(parent, index, child);
        Ok(())
    }

    /// Inserts `child` at `index` (Java3D `insertChild`); needs `ALLOW_CHILDREN_WRITE` when live.
    pub fn insert_child(&mut self, parent: NodeId, index: usize, child: NodeId) -> Result<()> {
        self.check_group_capability(parent, Capability::AllowChildrenWrite)?;
        let len = self.nodes[parent].children.len();
        if index > len {
            return Err(SceneGraphError::ChildIndexOutOfRange { index, len });
        }
        self.check_attach(parent, child)?;
        self.attach(parent, index, child);
        Ok(())
    }

    /// Replaces the child at `index` (Java3D `setChild`), returning the one removed (now a detached subgraph).
    pub fn set_child(&mut self, parent: NodeId, index: usize, child: NodeId) -> Result<NodeId> {
        let old = self.check_detach_child(parent, index)?;
        if old == child {
            return Ok(old);
        }
        self.check_attach(parent, child)?;
        let old = self.detach_child(parent, index);
        self.attach(parent, index, child);
        Ok(old)
    }

    /// Removes the child at `index` (Java3D `removeChild`): its whole subgraph is detached and stays valid, as a
    /// subgraph of its own. A live parent needs `ALLOW_CHILDREN_WRITE`, and the child must be a BranchGroup with
    /// `ALLOW_DETACH`.
    pub fn remove_child(&mut self, parent: NodeId, index: usize) -> Result<NodeId> {
        self.check_detach_child(parent, index)?;
        Ok(self.detach_child(parent, index))
    }

    /// Removes `child` from `parent` (Java3D `removeChild(Node)`).
    pub fn remove_child_node(&mut self, parent: NodeId, child: NodeId) -> Result<()> {
        let index =
            self.node(parent)?.children.iter().position(|c| *c == child).ok_or(SceneGraphError::InvalidParameter {
                name: "child",
                reason: "not a child of this group".into(),
            })?;
        self.remove_child(parent, index).map(|_| ())
    }

    /// Removes every child (Java3D `removeAllChildren`), checking all of them before removing any.
    pub fn remove_all_children(&mut self, parent: NodeId) -> Result<Vec<NodeId>> {
        let len = self.node(parent)?.children.len();
        for i in 0..len {
            self.check_detach_child(parent, i)?;
        }
        Ok((0..len).map(|_| self.detach_child(parent, 0)).collect())
    }

    /// Attaches a BranchGroup to a locale: its subgraph goes live (Java3D `Locale.addBranchGraph`).
    pub fn add_branch_graph(&mut self, locale: LocaleId, bg: NodeId) -> Result<()> {
        self.locale(locale)?;
        let n = self.expect_kind(bg, "BranchGroup", |k| matches!(k, NodeKind::BranchGroup))?;
        if n.parent.is_some() || n.locale.is_some() {
            return Err(SceneGraphError::MultipleParent);
        }
        let origin = DMat4::from_translation(self.locales[locale].origin);
        self.walk_world_finite(bg, DMat4::IDENTITY, &[origin], None)?;
        self.structure_version += 1;
        self.nodes[bg].locale = Some(locale);
        self.locales[locale].branch_graphs.push(bg);
        self.set_live_subtree(bg, true);
        self.record(Change::Attached { parent: None, child: bg });
        Ok(())
    }

    /// Detaches a BranchGroup from its parent or locale (Java3D `BranchGroup.detach`); a live or compiled one
    /// needs `ALLOW_DETACH`, and its parent, if any, `ALLOW_CHILDREN_WRITE` (as `remove_child`). Its subgraph stays
    /// intact and is no longer live.
    pub fn detach(&mut self, bg: NodeId) -> Result<()> {
        let n = self.expect_kind(bg, "BranchGroup", |k| matches!(k, NodeKind::BranchGroup))?;
        if n.live_or_compiled() {
            if !n.capabilities.contains(Capability::AllowDetach) {
                return Err(SceneGraphError::CapabilityNotSet { capability: Capability::AllowDetach, kind: "node" });
            }
            if let Some(p) = n.parent
                && !self.nodes[p].capabilities.contains(Capability::AllowChildrenWrite)
            {
                return Err(SceneGraphError::CapabilityNotSet {
                    capability: Capability::AllowChildrenWrite,
                    kind: "node",
                });
            }
        }
        let n = &self.nodes[bg];
        if let Some(p) = n.parent {
            let index = self.nodes[p].children.iter().position(|c| *c == bg).expect("child of its parent");
            self.detach_child(p, index);
        } else if let Some(l) = n.locale {
            self.structure_version += 1;
            self.locales[l].branch_graphs.retain(|b| *b != bg);
            self.nodes[bg].locale = None;
            self.set_live_subtree(bg, false);
            self.record(Change::Detached { parent: None, child: bg });
        }
        Ok(())
    }

    /// Java3D `Locale.removeBranchGraph`.
    pub fn remove_branch_graph(&mut self, locale: LocaleId, bg: NodeId) -> Result<()> {
        if self.node(bg)?.locale != Some(locale) {
            return Err(SceneGraphError::InvalidParameter {
                name: "branch graph",
                reason: "not attached to this locale".into(),
            });
        }
        self.detach(bg)
    }

    /// Points a Link at another SharedGroup (or none); a live one needs `ALLOW_SHARED_GROUP_WRITE`.
    pub fn set_link_target(&mut self, link: NodeId, shared: Option<NodeId>) -> Result<()> {
        let n = self.expect_kind(link, "Link", |k| matches!(k, NodeKind::Link(_)))?;
        if n.live_or_compiled() && !n.capabilities.contains(Capability::AllowSharedGroupWrite) {
            return Err(SceneGraphError::CapabilityNotSet {
                capability: Capability::AllowSharedGroupWrite,
                kind: "node",
            });
        }
        let NodeKind::Link(old) = n.kind else { unreachable!() };
        let live = n.live;
        if old == shared {
            return Ok(());
        }
        if let Some(sg) = shared {
            self.expect_shared(sg)?;
            let root = self.root_of(link)?;
            if matches!(self.nodes[root].kind, NodeKind::SharedGroup(_))
                && (sg == root || self.reaches_shared_group(sg, root))
            {
                return Err(SceneGraphError::Cycle);
            }
            self.check_world_finite(sg, None, None, Some(link))?;
        }
        if let Some(o) = old {
            self.shared_data_mut(o)?.links.retain(|l| *l != link);
            if live && self.link_liveness(o, false) {
                self.set_live_subtree(o, false);
            }
        }
        self.structure_version += 1;
        self.nodes[link].kind = NodeKind::Link(shared);
        if let Some(sg) = shared {
            self.shared_data_mut(sg)?.links.push(link);
            if live && self.link_liveness(sg, true) {
                self.set_live_subtree(sg, true);
            }
        }
        self.mark_bounds_dirty(link);
        self.record(Change::Link(link));
        Ok(())
    }

    /// Deletes `top` and its whole subgraph from the universe (detaching it first, with the same checks as
    /// `remove_child`/`detach`); their handles become stale. A SharedGroup still referenced by Links is refused.
    pub fn delete_subgraph(&mut self, top: NodeId) -> Result<()> {
        let n = self.node(top)?;
        if let NodeKind::SharedGroup(d) = &n.kind
            && !d.links.is_empty()
        {
            return Err(SceneGraphError::SharedGroupInUse { links: d.links.len() });
        }
        if let Some(p) = n.parent {
            let index = self.nodes[p].children.iter().position(|c| *c == top).expect("child of its parent");
            self.remove_child(p, index)?;
        } else if n.locale.is_some() {
            self.detach(top)?;
        }
        let mut stack = vec![top];
        while let Some(id) = stack.pop() {
            let node = self.nodes.remove(id).expect("node of the subgraph");
            self.record(Change::NodeRemoved(id));
            stack.extend(node.children.iter().copied());
            match &node.kind {
                NodeKind::Link(Some(sg)) => {
                    if let Ok(d) = self.shared_data_mut(*sg) {
                        d.links.retain(|l| *l != id);
                    }
                }
                NodeKind::Shape3D(s) => self.unregister_users(id, &s.geometries, s.appearance),
                NodeKind::Morph(m) => self.unregister_users(id, &m.geometries, m.appearance),
                NodeKind::TransformGroup(_) => {
                    self.frames.remove(id);
                }
                NodeKind::Behavior(_) => {
                    self.behaviors.slots.remove(&id);
                    self.behaviors.order.retain(|b| *b != id);
                }
                _ => {}
            }
        }
        self.removal_version += 1;
        Ok(())
    }
}
