//! A full consistency check of the universe, for tests: every cached or redundant fact recomputed from scratch.

use std::collections::{HashMap, HashSet};

use glam::DMat4;

use super::{NodeId, VirtualUniverse};
use crate::node::NodeKind;

impl VirtualUniverse {
    /// Recomputes every invariant and cache from scratch and reports the first disagreement: parent/child
    /// symmetry, SharedGroups without parents and with exact Link lists, no cycles, live flags and component
    /// live counts, frame links, and (when no update is pending) cached world transforms and bounds.
    /// Meant for tests; it costs a full walk.
    pub fn check_invariants(&self) -> Result<(), String> {
        for (id, n) in &self.nodes {
            for &c in &n.children {
                let cn = self.nodes.get(c).ok_or_else(|| format!("{id:?} has a stale child {c:?}"))?;
                if cn.parent != Some(id) {
                    return Err(format!("child {c:?} of {id:?} names parent {:?}", cn.parent));
                }
            }
            if let Some(p) = n.parent {
                let pn = self.nodes.get(p).ok_or_else(|| format!("{id:?} has a stale parent"))?;
                if pn.children.iter().filter(|c| **c == id).count() != 1 {
                    return Err(format!("{id:?} is not exactly once among its parent's children"));
                }
            }
            match &n.kind {
                NodeKind::SharedGroup(d) => {
                    if n.parent.is_some() {
                        return Err(format!("SharedGroup {id:?} has a parent"));
                    }
                    for l in &d.links {
                        if self.nodes.get(*l).map(|x| &x.kind) != Some(&NodeKind::Link(Some(id))) {
                            return Err(format!("SharedGroup {id:?} lists {l:?}, which does not link to it"));
                        }
                    }
                }
                NodeKind::Link(Some(sg)) => match self.nodes.get(*sg).map(|x| &x.kind) {
                    Some(NodeKind::SharedGroup(d)) if d.links.iter().filter(|l| **l == id).count() == 1 => {}
                    _ => return Err(format!("Link {id:?} is not listed once by its SharedGroup")),
                },
                NodeKind::OrderedGroup(Some(o)) => {
                    let mut s: Vec<usize> = o.clone();
                    s.sort_unstable();
                    if s != (0..n.children.len()).collect::<Vec<_>>() {
                        return Err(format!("OrderedGroup {id:?} order {o:?} is not a permutation"));
                    }
                }
                _ => {}
            }
            // Frames.
            let mut expect = None;
            let mut cur = n.parent;
            while let Some(p) = cur {
                if matches!(self.nodes[p].kind, NodeKind::TransformGroup(_)) {
                    expect = Some(p);
                    break;
                }
                cur = self.nodes[p].parent;
            }
            if n.frame != expect {
                return Err(format!("{id:?} has frame {:?}, expected {expect:?}", n.frame));
            }
            if let NodeKind::TransformGroup(t) = &n.kind {
                let f = self.frames.get(id).ok_or_else(|| format!("TransformGroup {id:?} has no frame"))?;
                if f.parent != expect || f.local != t.matrix_f64() {
                    return Err(format!("frame of {id:?} is out of step"));
                }
                if let Some(p) = expect
                    && !self.frames[p].children.contains(&id)
                {
                    return Err(format!("frame {p:?} does not list {id:?}"));
                }
            }
        }
        // Cycles: walking Links from any SharedGroup never comes back to it.
        for (id, n) in &self.nodes {
            if matches!(n.kind, NodeKind::SharedGroup(_)) && self.reaches_shared_group(id, id) {
                return Err(format!("SharedGroup {id:?} reaches itself"));
            }
        }
        // Live flags: exactly what the locales reach.
        let mut live = HashSet::new();
        let mut stack: Vec<NodeId> = self.locales.values().flat_map(|l| l.branch_graphs.iter().copied()).collect();
        while let Some(n) = stack.pop() {
            if !live.insert(n) {
                continue;
            }
            let node = &self.nodes[n];
            stack.extend(node.children.iter().copied());
            if let NodeKind::Link(Some(sg)) = node.kind {
                stack.push(sg);
            }
        }
        let mut geom_live: HashMap<_, u32> = HashMap::new();
        let mut app_live: HashMap<_, u32> = HashMap::new();
        for (id, n) in &self.nodes {
            if n.live != live.contains(&id) {
                return Err(format!(
                    "{id:?} ({}) live flag is {}, reachability says {}",
                    n.kind.name(),
                    n.live,
                    !n.live
                ));
            }
            let (g, a) = match &n.kind {
                NodeKind::Shape3D(s) => (&s.geometries, s.appearance),
                NodeKind::Morph(m) => (&m.geometries, m.appearance),
                _ => continue,
            };
            if n.live {
                for g in g {
                    *geom_live.entry(*g).or_default() += 1;
                }
                if let Some(a) = a {
                    *app_live.entry(a).or_default() += 1;
                }
            }
        }
        for (g, geom) in &self.geometries {
            if geom.live_users != geom_live.get(&g).copied().unwrap_or(0) {
                return Err(format!("geometry {g:?} counts {} live users", geom.live_users));
            }
        }
        for (a, app) in &self.appearances {
            if app.live_users != app_live.get(&a).copied().unwrap_or(0) {
                return Err(format!("appearance {a:?} counts {} live users", app.live_users));
            }
        }
        if self.needs_update() {
            return Ok(());
        }
        for (id, f) in &self.frames {
            let mut m = DMat4::IDENTITY;
            let mut chain = vec![id];
            let mut cur = f.parent;
            while let Some(c) = cur {
                chain.push(c);
                cur = self.frames[c].parent;
            }
            for c in chain.into_iter().rev() {
                m *= self.frames[c].local;
            }
            if !m.abs_diff_eq(
                f.child_world,
                1e-4 * (1.0 + m.abs().to_cols_array().iter().fold(0.0f64, |a, b| a.max(*b))),
            ) {
                return Err(format!("cached world of {id:?} is stale"));
            }
        }
        for (id, n) in &self.nodes {
            if n.bounds_dirty {
                return Err(format!("{id:?} still has dirty bounds after update"));
            }
        }
        Ok(())
    }
}
