//! The cached local-to-world transforms (per TransformGroup frame) and the lazily propagated bounds.
//!
//! A changed TransformGroup is only flagged; [`VirtualUniverse::update`] then recomputes the frames below it, and
//! nothing else: the cost of a change near a leaf does not grow with the graph. Bounds are flagged up the parent
//! chain (and through SharedGroups to their Links) and recombined on `update`, only along flagged paths.

use glam::{DMat4, Mat4, Vec3};

use super::{NodeId, VirtualUniverse};
use crate::error::{Result, SceneGraphError};
use crate::math::bounds::{BoundingBox, Bounds};
use crate::node::NodeKind;
use crate::traverse::ScenePath;

impl VirtualUniverse {
    pub(crate) fn mark_frame_dirty(&mut self, tg: NodeId) {
        if let Some(f) = self.frames.get_mut(tg)
            && !f.dirty
        {
            f.dirty = true;
            self.dirty_frames.push(tg);
        }
    }

    /// Flags `n` and everything whose bounds contain it: ancestors, and through a SharedGroup every Link to it.
    pub(crate) fn mark_bounds_dirty(&mut self, n: NodeId) {
        self.change_version += 1;
        let mut stack = vec![n];
        while let Some(start) = stack.pop() {
            let mut cur = start;
            while let Some(node) = self.nodes.get_mut(cur) {
                if node.bounds_dirty && cur != start {
                    break;
                }
                node.bounds_dirty = true;
                match node.parent {
                    Some(p) => cur = p,
                    None => {
                        self.dirty_bounds.push(cur);
                        if let NodeKind::SharedGroup(d) = &node.kind {
                            stack.extend(d.links.iter().copied());
                        }
                        break;
                    }
                }
            }
        }
    }

    /// Whether caches wait for [`update`](Self::update).
    pub fn needs_update(&self) -> bool {
        !self.dirty_frames.is_empty() || !self.dirty_bounds.is_empty()
    }

    /// Brings the cached world transforms and bounds up to date, recomputing only what changed. Queries stay
    /// correct without it (they compute what is stale on the fly), only slower.
    pub fn update(&mut self) {
        self.update_transforms();
        self.update_bounds();
    }

    /// Brings only the cached world transforms up to date: the frames below each changed TransformGroup.
    pub fn update_transforms(&mut self) {
        let dirty = std::mem::take(&mut self.dirty_frames);
        for tg in dirty {
            let Some(f) = self.frames.get(tg) else { continue };
            if !f.dirty {
                continue;
            }
            // A dirty frame above recomputes this one when its turn comes.
            let mut above = f.parent;
            let mut covered = false;
            while let Some(p) = above {
                let pf = &self.frames[p];
                if pf.dirty {
                    covered = true;
                    break;
                }
                above = pf.parent;
            }
            if !covered {
                self.recompute_frames_from(tg);
            }
        }
    }

    fn recompute_frames_from(&mut self, tg: NodeId) {
        let mut stack = vec![tg];
        while let Some(t) = stack.pop() {
            let parent_world = match self.frames[t].parent {
                Some(p) => self.frames[p].child_world,
                None => DMat4::IDENTITY,
            };
            let f = &mut self.frames[t];
            f.child_world = parent_world * f.local;
            f.dirty = false;
            stack.extend_from_slice(&f.children);
        }
    }

    /// The local-to-root transform of the frame `frame` (identity for the root's frame).
    #[inline]
    pub(crate) fn frame_world(&self, frame: Option<NodeId>) -> DMat4 {
        let Some(f) = frame else { return DMat4::IDENTITY };
        if self.dirty_frames.is_empty() {
            return self.frames[f].child_world;
        }
        // Stale cache: multiply up the frame chain.
        let mut m = DMat4::IDENTITY;
        let mut cur = Some(f);
        let mut chain = Vec::new();
        while let Some(c) = cur {
            chain.push(c);
            cur = self.frames[c].parent;
        }
        for c in chain.into_iter().rev() {
            m *= self.frames[c].local;
        }
        m
    }

    pub(crate) fn locale_matrix(&self, root: NodeId) -> DMat4 {
        match self.nodes[root].locale.and_then(|l| self.locales.get(l)) {
            Some(l) => DMat4::from_translation(l.origin),
            None => DMat4::IDENTITY,
        }
    }

    /// Java3D `getLocalToVworld`: the transform from the node's local coordinates (those it lives in, so excluding a
    /// TransformGroup's own transform) to the virtual world, through its locale's origin. A node not attached
    /// anywhere gets the transform to its subgraph's root. A node inside a SharedGroup has one transform per
    /// instance: ask [`local_to_vworld_path`](Self::local_to_vworld_path) instead. Rounded to f32; see
    /// [`local_to_vworld_f64`](Self::local_to_vworld_f64) for the double-precision transform.
    pub fn local_to_vworld(&self, id: NodeId) -> Result<Mat4> {
        self.local_to_vworld_f64(id).map(|m| m.as_mat4())
    }

    /// [`local_to_vworld`](Self::local_to_vworld) in double precision, as Java3D composes it (the locale's f64
    /// origin included).
    pub fn local_to_vworld_f64(&self, id: NodeId) -> Result<DMat4> {
        let root = self.root_of(id)?;
        if matches!(self.nodes[root].kind, NodeKind::SharedGroup(_)) {
            return Err(SceneGraphError::RestrictedAccess(
                "the node is in a shared subgraph: ask local_to_vworld_path for one instance",
            ));
        }
        Ok(self.locale_matrix(root) * self.frame_world(self.nodes[id].frame))
    }

    /// The local-to-world transform of one instance of a node, given the Links its path goes through.
    pub fn local_to_vworld_path(&self, path: &ScenePath) -> Result<Mat4> {
        self.local_to_vworld_path_f64(path).map(|m| m.as_mat4())
    }

    /// [`local_to_vworld_path`](Self::local_to_vworld_path) in double precision.
    pub fn local_to_vworld_path_f64(&self, path: &ScenePath) -> Result<DMat4> {
        let mut m = DMat4::IDENTITY;
        let mut next = path.node;
        // Walk from the node up: each Link in the path (last first) lifts us out of one SharedGroup.
        let mut links = path.links.iter().rev();
        loop {
            let root = self.root_of(next)?;
            m = self.frame_world(self.nodes[next].frame) * m;
            match &self.nodes[root].kind {
                NodeKind::SharedGroup(d) => {
                    let link = *links
                        .next()
                        .ok_or(SceneGraphError::InvalidPath("the path is missing the Link into a SharedGroup"))?;
                    if !d.links.contains(&link) {
                        return Err(SceneGraphError::InvalidPath(
                            "a Link in the path does not reference that SharedGroup",
                        ));
                    }
                    next = link;
                }
                _ => {
                    if links.next().is_some() {
                        return Err(SceneGraphError::InvalidPath("the path has Links the node is not below"));
                    }
                    return Ok(self.locale_matrix(root) * m);
                }
            }
        }
    }

    /// Brings only the cached bounds up to date, recombining along the flagged paths.
    pub fn update_bounds(&mut self) {
        let roots = std::mem::take(&mut self.dirty_bounds);
        for r in roots {
            if self.nodes.get(r).is_some_and(|n| n.bounds_dirty) {
                self.refresh_bounds(r);
            }
        }
    }

    /// Post-order recomputation of every flagged node below (and through Links from) `top`.
    fn refresh_bounds(&mut self, top: NodeId) {
        let mut stack = vec![(top, false)];
        while let Some((n, expanded)) = stack.pop() {
            let node = &self.nodes[n];
            if !node.bounds_dirty {
                continue;
            }
            if !expanded {
                stack.push((n, true));
                for &c in &node.children {
                    if self.nodes[c].bounds_dirty {
                        stack.push((c, false));
                    }
                }
                if let NodeKind::Link(Some(sg)) = node.kind
                    && self.nodes[sg].bounds_dirty
                {
                    stack.push((sg, false));
                }
                continue;
            }
            let b = self.compute_local_bounds(n, &|c| self.cached_reported_bounds(c));
            let node = &mut self.nodes[n];
            node.bounds = b;
            node.bounds_dirty = false;
        }
    }

    fn cached_reported_bounds(&self, n: NodeId) -> Bounds {
        let node = &self.nodes[n];
        match (&node.user_bounds, node.auto_bounds) {
            (Some(b), false) => (**b).clone(),
            (None, false) => Bounds::Box(BoundingBox::EMPTY),
            _ => Bounds::Box(node.bounds),
        }
    }

    /// The bounds a node reports, from already known bounds of its children.
    fn compute_local_bounds(&self, n: NodeId, child: &dyn Fn(NodeId) -> Bounds) -> BoundingBox {
        let node = &self.nodes[n];
        let union = |ids: &mut dyn Iterator<Item = NodeId>| {
            let mut b = BoundingBox::EMPTY;
            for c in ids {
                b = b.combined(&child(c).to_box());
            }
            b
        };
        match &node.kind {
            NodeKind::Shape3D(s) => {
                let mut b = BoundingBox::EMPTY;
                for g in &s.geometries {
                    if let Some(g) = self.geometries.get(*g) {
                        b = b.combined(&g.bounds());
                    }
                }
                b
            }
            NodeKind::Morph(_) => self.blended_geometry(n).map_or(BoundingBox::EMPTY, |g| g.bounds()),
            NodeKind::Group | NodeKind::BranchGroup | NodeKind::OrderedGroup(_) | NodeKind::SharedGroup(_) => {
                union(&mut node.children.iter().copied())
            }
            NodeKind::Switch(w) => {
                union(&mut node.children.iter().enumerate().filter(|(i, _)| w.selects(*i)).map(|(_, c)| *c))
            }
            NodeKind::TransformGroup(t) => union(&mut node.children.iter().copied()).transformed(&t.matrix()),
            NodeKind::Link(Some(sg)) => child(*sg).to_box(),
            _ => BoundingBox::EMPTY,
        }
    }

    fn uncached_reported_bounds(&self, n: NodeId) -> Bounds {
        let node = &self.nodes[n];
        if !node.auto_bounds || !node.bounds_dirty {
            return self.cached_reported_bounds(n);
        }
        Bounds::Box(self.compute_local_bounds(n, &|c| self.uncached_reported_bounds(c)))
    }

    /// Java3D `getBounds`: the node's bounds in its local coordinates (a TransformGroup's include its transform).
    /// Auto-computed bounds are boxes; bounds set by hand are returned as set.
    pub fn bounds(&self, id: NodeId) -> Result<Bounds> {
        self.node(id)?;
        Ok(self.uncached_reported_bounds(id))
    }

    /// The bounds of a node moved into world coordinates by a local-to-world transform.
    pub fn world_bounds(&self, id: NodeId, local_to_vworld: &Mat4) -> Result<Bounds> {
        Ok(self.bounds(id)?.transformed(local_to_vworld))
    }

    /// The centre of a node's bounds in world coordinates (for nodes outside shared subgraphs).
    pub fn world_center(&self, id: NodeId) -> Result<Vec3> {
        let m = self.local_to_vworld(id)?;
        Ok(m.transform_point3(self.bounds(id)?.center()))
    }
}

impl VirtualUniverse {
    /// The transforms from the root frame of `n`'s tree to the world, one per instance: the locale's translation
    /// for a tree (identity when not attached), and for a shared subgraph each Link's world frame, recursively.
    fn instance_bases(&self, n: NodeId) -> Vec<DMat4> {
        let root = self.root_of(n).unwrap_or(n);
        match &self.nodes[root].kind {
            NodeKind::SharedGroup(d) => d
                .links
                .iter()
                .flat_map(|&l| {
                    let local = self.frame_world(self.nodes[l].frame);
                    self.instance_bases(l).into_iter().map(move |b| b * local)
                })
                .collect(),
            _ => vec![self.locale_matrix(root)],
        }
    }

    /// Refuses ([`SceneGraphError::NonFinite`]) a change that would give some TransformGroup in `top`'s subgraph
    /// (through Links) a non-finite local-to-root or local-to-world transform. `frame` is the frame `top` lives
    /// in (its root-relative transform is recomputed, as the cache does); `replace` is a TransformGroup's transform
    /// about to be set; `link` checks `top` (a SharedGroup) as the new target of that Link.
    pub(crate) fn check_world_finite(
        &self,
        top: NodeId,
        frame: Option<NodeId>,
        replace: Option<(NodeId, DMat4)>,
        link: Option<NodeId>,
    ) -> Result<()> {
        let (start, bases) = match link {
            Some(l) => {
                let local = self.frame_world(self.nodes[l].frame);
                (DMat4::IDENTITY, self.instance_bases(l).into_iter().map(|b| b * local).collect())
            }
            None => (self.frame_world(frame), self.instance_bases(top)),
        };
        self.walk_world_finite(top, start, &bases, replace)
    }

    pub(crate) fn walk_world_finite(
        &self,
        top: NodeId,
        start: DMat4,
        bases: &[DMat4],
        replace: Option<(NodeId, DMat4)>,
    ) -> Result<()> {
        let mut stack = vec![(top, start)];
        while let Some((n, m)) = stack.pop() {
            let node = &self.nodes[n];
            let m = match (&node.kind, replace) {
                (NodeKind::TransformGroup(_), Some((tg, t))) if tg == n => m * t,
                (NodeKind::TransformGroup(t), _) => m * t.matrix_f64(),
                _ => m,
            };
            if matches!(node.kind, NodeKind::TransformGroup(_))
                && (!finite32(&m) || bases.iter().any(|b| !finite32(&(*b * m))))
            {
                return Err(SceneGraphError::NonFinite { what: "local-to-world transform" });
            }
            if let NodeKind::Link(Some(sg)) = node.kind {
                let inner: Vec<DMat4> = bases.iter().map(|b| *b * m).collect();
                self.walk_world_finite(sg, DMat4::IDENTITY, &inner, replace)?;
            }
            stack.extend(node.children.iter().map(|&c| (c, m)));
        }
        Ok(())
    }
}

/// Whether a world transform stays finite once rounded to f32 (bounds and renderers use f32).
pub(crate) fn finite32(m: &DMat4) -> bool {
    m.as_mat4().is_finite()
}
