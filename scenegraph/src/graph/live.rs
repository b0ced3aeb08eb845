//! Live and compiled state, and the frame links (nearest TransformGroup above) kept as subgraphs move.

use super::{NodeId, VirtualUniverse};
use crate::node::NodeKind;

impl VirtualUniverse {
    /// The frame the children of `parent` live in: `parent` itself if it is a TransformGroup, else its frame.
    pub(crate) fn frame_for_children(&self, parent: NodeId) -> Option<NodeId> {
        let p = &self.nodes[parent];
        if matches!(p.kind, NodeKind::TransformGroup(_)) { Some(parent) } else { p.frame }
    }

    /// Points every node of `top`'s subgraph that had its frame above `top` at `new_frame`. The walk stops at
    /// TransformGroups: below one, frames do not change. Moved TransformGroups are marked dirty.
    pub(crate) fn reframe(&mut self, top: NodeId, new_frame: Option<NodeId>) {
        let mut stack = vec![top];
        while let Some(n) = stack.pop() {
            let node = &mut self.nodes[n];
            node.frame = new_frame;
            if matches!(node.kind, NodeKind::TransformGroup(_)) {
                let old = self.frames[n].parent;
                if old != new_frame {
                    if let Some(o) = old
                        && let Some(f) = self.frames.get_mut(o)
                        && let Some(pos) = f.children.iter().position(|c| *c == n)
                    {
                        f.children.swap_remove(pos);
                    }
                    if let Some(nf) = new_frame {
                        self.frames[nf].children.push(n);
                    }
                    self.frames[n].parent = new_frame;
                }
                self.mark_frame_dirty(n);
            } else {
                stack.extend(node.children.iter().copied());
            }
        }
    }

    /// Makes `top`'s subgraph live (or not), following Links into SharedGroups: a SharedGroup is live while at
    /// least one live Link references it. Components count their live users.
    pub(crate) fn set_live_subtree(&mut self, top: NodeId, live: bool) {
        let delta = if live { 1 } else { -1 };
        let mut stack = vec![top];
        while let Some(n) = stack.pop() {
            let node = &mut self.nodes[n];
            if node.live == live {
                continue;
            }
            node.live = live;
            stack.extend(node.children.iter().copied());
            match &node.kind {
                NodeKind::Shape3D(s) => {
                    let (g, a) = (s.geometries.clone(), s.appearance);
                    self.component_liveness(&g, a, delta);
                }
                NodeKind::Morph(m) => {
                    let (g, a) = (m.geometries.clone(), m.appearance);
                    self.component_liveness(&g, a, delta);
                }
                NodeKind::Link(Some(sg)) => {
                    let sg = *sg;
                    if self.link_liveness(sg, live) {
                        // The SharedGroup's own flag is set by the walk; pretend it had the old state.
                        self.nodes[sg].live = !live;
                        stack.push(sg);
                    }
                }
                _ => {}
            }
        }
    }

    /// Counts a Link going live or not on its SharedGroup; returns whether the SharedGroup changes state.
    pub(crate) fn link_liveness(&mut self, sg: NodeId, live: bool) -> bool {
        let Ok(data) = self.shared_data_mut(sg) else { return false };
        if live {
            data.live_links += 1;
            data.live_links == 1
        } else {
            data.live_links = data.live_links.saturating_sub(1);
            data.live_links == 0
        }
    }

    /// Marks `top`'s subgraph (following Links) and its components compiled.
    pub(crate) fn set_compiled_subtree(&mut self, top: NodeId) {
        let mut stack = vec![top];
        while let Some(n) = stack.pop() {
            let node = &mut self.nodes[n];
            if node.compiled {
                continue;
            }
            node.compiled = true;
            stack.extend(node.children.iter().copied());
            let (geoms, app) = match &node.kind {
                NodeKind::Shape3D(s) => (s.geometries.clone(), s.appearance),
                NodeKind::Morph(m) => (m.geometries.clone(), m.appearance),
                NodeKind::Link(Some(sg)) => {
                    stack.push(*sg);
                    continue;
                }
                _ => continue,
            };
            for g in geoms {
                if let Some(geom) = self.geometries.get_mut(g) {
                    geom.compiled = true;
                }
            }
            if let Some(a) = app
                && let Some(a) = self.appearances.get_mut(a)
            {
                a.compiled = true;
            }
        }
    }
}
