//! Changing nodes: every change checks the capability Java3D asks for once the node is live or compiled.

use super::{AppearanceId, Capability, Change, GeometryId, NodeId, VirtualUniverse};
use crate::error::{Result, SceneGraphError};
use crate::math::bounds::Bounds;
use crate::math::transform::Transform3D;
use crate::node::{Background, Fog, Light, NodeKind, ViewPlatform, WhichChild, morph::check_weights};

impl VirtualUniverse {
    fn check_node_capability(&self, id: NodeId, c: Capability) -> Result<()> {
        let n = self.node(id)?;
        if n.live_or_compiled() && !n.capabilities.contains(c) {
            Err(SceneGraphError::CapabilityNotSet { capability: c, kind: "node" })
        } else {
            Ok(())
        }
    }

    /// Sets a capability bit; refused on a live or compiled node (Java3D `RestrictedAccessException`).
    pub fn set_capability(&mut self, id: NodeId, c: Capability) -> Result<()> {
        let n = self.node_mut(id)?;
        if n.live_or_compiled() {
            return Err(SceneGraphError::RestrictedAccess("capabilities cannot change on a live or compiled node"));
        }
        n.capabilities.insert(c);
        Ok(())
    }

    /// Clears a capability bit; refused on a live or compiled node.
    pub fn clear_capability(&mut self, id: NodeId, c: Capability) -> Result<()> {
        let n = self.node_mut(id)?;
        if n.live_or_compiled() {
            return Err(SceneGraphError::RestrictedAccess("capabilities cannot change on a live or compiled node"));
        }
        n.capabilities.remove(c);
        Ok(())
    }

    /// Sets every capability bit of a node (a fully dynamic node; compile then leaves it alone).
    pub fn set_all_capabilities(&mut self, id: NodeId) -> Result<()> {
        let n = self.node_mut(id)?;
        if n.live_or_compiled() {
            return Err(SceneGraphError::RestrictedAccess("capabilities cannot change on a live or compiled node"));
        }
        n.capabilities = super::Capabilities::ALL;
        Ok(())
    }

    /// Replaces a TransformGroup's transform; needs `ALLOW_TRANSFORM_WRITE` when live or compiled. Non-affine
    /// transforms are refused (Java3D `BadTransformException`). Only the frames below are recomputed, on `update`.
    pub fn set_transform(&mut self, id: NodeId, t: Transform3D) -> Result<()> {
        self.expect_kind(id, "TransformGroup", |k| matches!(k, NodeKind::TransformGroup(_)))?;
        self.check_node_capability(id, Capability::AllowTransformWrite)?;
        if !t.is_finite() {
            return Err(SceneGraphError::NonFinite { what: "transform" });
        }
        if !t.is_affine() {
            return Err(SceneGraphError::NotAffine);
        }
        self.check_world_finite(id, self.nodes[id].frame, Some((id, t.matrix_f64())), None)?;
        self.nodes[id].kind = NodeKind::TransformGroup(t);
        self.frames[id].local = t.matrix_f64();
        self.mark_frame_dirty(id);
        self.mark_bounds_dirty(id);
        self.frames[id].stamp = self.change_version;
        self.record(Change::Transform(id));
        Ok(())
    }

    /// Chooses a Switch's drawn children; needs `ALLOW_SWITCH_WRITE` when live or compiled.
    pub fn set_which_child(&mut self, id: NodeId, which: WhichChild) -> Result<()> {
        self.expect_kind(id, "Switch", |k| matches!(k, NodeKind::Switch(_)))?;
        self.check_node_capability(id, Capability::AllowSwitchWrite)?;
        self.structure_version += 1;
        self.nodes[id].kind = NodeKind::Switch(which);
        self.mark_bounds_dirty(id);
        self.record(Change::Selection(id));
        Ok(())
    }

    /// A Switch's selection.
    pub fn which_child(&self, id: NodeId) -> Result<&WhichChild> {
        match &self.node(id)?.kind {
            NodeKind::Switch(w) => Ok(w),
            other => Err(SceneGraphError::WrongNodeKind { expected: "Switch", found: other.name() }),
        }
    }

    /// Sets an OrderedGroup's drawing order: a permutation of its child indices (`None`: index order). Needs
    /// `ALLOW_CHILD_INDEX_ORDER_WRITE` when live or compiled.
    pub fn set_child_index_order(&mut self, id: NodeId, order: Option<Vec<usize>>) -> Result<()> {
        let n = self.expect_kind(id, "OrderedGroup", |k| matches!(k, NodeKind::OrderedGroup(_)))?;
        if let Some(o) = &order {
            let mut seen = vec![false; n.children.len()];
            let ok = o.len() == n.children.len()
                && o.iter().all(|&i| i < seen.len() && !std::mem::replace(&mut seen[i], true));
            if !ok {
                return Err(SceneGraphError::InvalidParameter {
                    name: "child index order",
                    reason: format!("{o:?} is not a permutation of 0..{}", n.children.len()),
                });
            }
        }
        self.check_node_capability(id, Capability::AllowChildIndexOrderWrite)?;
        self.structure_version += 1;
        self.nodes[id].kind = NodeKind::OrderedGroup(order);
        self.record(Change::Selection(id));
        Ok(())
    }

    /// Sets a node's bounds by hand and turns auto-computation off (Java3D `setBounds` +
    /// `setBoundsAutoCompute(false)`); `None` goes back to auto-computed bounds. Needs `ALLOW_BOUNDS_WRITE`.
    pub fn set_bounds(&mut self, id: NodeId, bounds: Option<Bounds>) -> Result<()> {
        self.check_node_capability(id, Capability::AllowBoundsWrite)?;
        if let Some(b) = &bounds {
            let finite = match b {
                Bounds::Box(b) => b.is_empty() || (b.lower.is_finite() && b.upper.is_finite()),
                Bounds::Sphere(s) => s.center.is_finite() && s.radius.is_finite(),
                Bounds::Polytope(p) => p.planes().iter().all(|p| p.is_finite()),
            };
            if !finite {
                return Err(SceneGraphError::NonFinite { what: "bounds" });
            }
        }
        let n = &mut self.nodes[id];
        n.auto_bounds = bounds.is_none();
        n.user_bounds = bounds.map(Box::new);
        self.mark_bounds_dirty(id);
        self.record(Change::Bounds(id));
        Ok(())
    }

    /// Turns bounds auto-computation on or off (Java3D `setBoundsAutoCompute`); needs
    /// `ALLOW_AUTO_COMPUTE_BOUNDS_WRITE` when live or compiled.
    pub fn set_bounds_auto_compute(&mut self, id: NodeId, auto: bool) -> Result<()> {
        self.check_node_capability(id, Capability::AllowAutoComputeBoundsWrite)?;
        self.nodes[id].auto_bounds = auto;
        self.mark_bounds_dirty(id);
        self.record(Change::Bounds(id));
        Ok(())
    }

    /// Whether the node's bounds are auto-computed.
    pub fn bounds_auto_compute(&self, id: NodeId) -> Result<bool> {
        Ok(self.node(id)?.auto_bounds)
    }

    /// Makes a node (and its subgraph) pickable or not; needs `ALLOW_PICKABLE_WRITE` when live or compiled.
    pub fn set_pickable(&mut self, id: NodeId, pickable: bool) -> Result<()> {
        self.check_node_capability(id, Capability::AllowPickableWrite)?;
        self.structure_version += 1;
        self.nodes[id].pickable = pickable;
        self.record(Change::Flags(id));
        Ok(())
    }

    /// Makes a node (and its subgraph) collidable or not; needs `ALLOW_COLLIDABLE_WRITE` when live or compiled.
    pub fn set_collidable(&mut self, id: NodeId, collidable: bool) -> Result<()> {
        self.check_node_capability(id, Capability::AllowCollidableWrite)?;
        self.structure_version += 1;
        self.nodes[id].collidable = collidable;
        self.record(Change::Flags(id));
        Ok(())
    }

    /// Replaces a Shape3D's or Morph's geometries; needs `ALLOW_GEOMETRY_WRITE` when live or compiled. A Morph's
    /// weights must be reset alongside when the count changes: use [`set_morph`](Self::set_morph) for that.
    pub fn set_geometries(&mut self, id: NodeId, geometries: &[GeometryId]) -> Result<()> {
        let n = self.expect_kind(id, "Shape3D or Morph", |k| matches!(k, NodeKind::Shape3D(_) | NodeKind::Morph(_)))?;
        let morph = matches!(n.kind, NodeKind::Morph(_));
        self.check_node_capability(id, Capability::AllowGeometryWrite)?;
        self.check_geometry_list(geometries, morph)?;
        if let NodeKind::Morph(m) = &self.nodes[id].kind
            && m.weights.len() != geometries.len()
        {
            return Err(SceneGraphError::InvalidParameter {
                name: "geometries",
                reason: "a Morph keeps one weight per geometry: use set_morph to change the count".into(),
            });
        }
        self.replace_components(id, Some(geometries), None)
    }

    /// Replaces a Shape3D's or Morph's appearance; needs `ALLOW_APPEARANCE_WRITE` when live or compiled.
    pub fn set_appearance(&mut self, id: NodeId, appearance: Option<AppearanceId>) -> Result<()> {
        self.expect_kind(id, "Shape3D or Morph", |k| matches!(k, NodeKind::Shape3D(_) | NodeKind::Morph(_)))?;
        self.check_node_capability(id, Capability::AllowAppearanceWrite)?;
        if let Some(a) = appearance {
            self.appearance(a)?.validate()?;
        }
        self.replace_components(id, None, Some(appearance))
    }

    fn replace_components(
        &mut self,
        id: NodeId,
        geometries: Option<&[GeometryId]>,
        appearance: Option<Option<AppearanceId>>,
    ) -> Result<()> {
        let (old_g, old_a) = match &self.nodes[id].kind {
            NodeKind::Shape3D(s) => (s.geometries.clone(), s.appearance),
            NodeKind::Morph(m) => (m.geometries.clone(), m.appearance),
            _ => unreachable!("checked by the callers"),
        };
        let new_g = geometries.map_or_else(|| old_g.clone(), <[GeometryId]>::to_vec);
        let new_a = appearance.unwrap_or(old_a);
        let live = self.nodes[id].live;
        self.structure_version += 1;
        self.unregister_users(id, &old_g, old_a);
        if live {
            self.component_liveness(&old_g, old_a, -1);
            self.component_liveness(&new_g, new_a, 1);
        }
        self.register_users(id, &new_g, new_a);
        match &mut self.nodes[id].kind {
            NodeKind::Shape3D(s) => {
                s.geometries = new_g;
                s.appearance = new_a;
            }
            NodeKind::Morph(m) => {
                m.geometries = new_g;
                m.appearance = new_a;
            }
            _ => unreachable!(),
        }
        self.mark_bounds_dirty(id);
        self.record(Change::Components(id));
        Ok(())
    }

    /// Sets a Morph's weights (one per geometry, summing to 1); needs `ALLOW_WEIGHTS_WRITE` when live or compiled.
    pub fn set_morph_weights(&mut self, id: NodeId, weights: &[f32]) -> Result<()> {
        let n = self.expect_kind(id, "Morph", |k| matches!(k, NodeKind::Morph(_)))?;
        let NodeKind::Morph(m) = &n.kind else { unreachable!() };
        check_weights(weights, m.geometries.len())?;
        self.check_node_capability(id, Capability::AllowWeightsWrite)?;
        if let NodeKind::Morph(m) = &mut self.nodes[id].kind {
            m.weights = weights.to_vec();
        }
        self.mark_bounds_dirty(id);
        self.record(Change::MorphWeights(id));
        Ok(())
    }

    /// Replaces a Morph's geometries and weights together (`ALLOW_GEOMETRY_WRITE` and `ALLOW_WEIGHTS_WRITE`).
    pub fn set_morph(&mut self, id: NodeId, geometries: &[GeometryId], weights: &[f32]) -> Result<()> {
        self.expect_kind(id, "Morph", |k| matches!(k, NodeKind::Morph(_)))?;
        self.check_node_capability(id, Capability::AllowGeometryWrite)?;
        self.check_node_capability(id, Capability::AllowWeightsWrite)?;
        self.check_geometry_list(geometries, true)?;
        check_weights(weights, geometries.len())?;
        if let NodeKind::Morph(m) = &mut self.nodes[id].kind {
            m.weights = weights.to_vec();
        }
        self.replace_components(id, Some(geometries), None)
    }

    /// Changes a light through `f`; each changed parameter needs its capability while live or compiled, and the
    /// light is left as it was when one is missing or a value is invalid.
    pub fn update_light(&mut self, id: NodeId, f: impl FnOnce(&mut Light)) -> Result<()> {
        let n = self.expect_kind(id, "light", |k| matches!(k, NodeKind::Light(_)))?;
        let NodeKind::Light(old) = &n.kind else { unreachable!() };
        let mut new = old.clone();
        f(&mut new);
        new.validate()?;
        for g in &new.scope {
            if !self.node(*g)?.kind.is_group() {
                return Err(SceneGraphError::WrongNodeKind {
                    expected: "Group (in a scope)",
                    found: self.nodes[*g].kind.name(),
                });
            }
        }
        for c in old.capabilities_to_become(&new) {
            self.check_node_capability(id, c)?;
        }
        self.nodes[id].kind = NodeKind::Light(new);
        self.record(Change::Leaf(id));
        Ok(())
    }

    /// Changes a fog through `f`, as [`update_light`](Self::update_light) does for lights.
    pub fn update_fog(&mut self, id: NodeId, f: impl FnOnce(&mut Fog)) -> Result<()> {
        let n = self.expect_kind(id, "Fog", |k| matches!(k, NodeKind::Fog(_)))?;
        let NodeKind::Fog(old) = &n.kind else { unreachable!() };
        let mut new = old.clone();
        f(&mut new);
        new.validate()?;
        for c in old.capabilities_to_become(&new) {
            self.check_node_capability(id, c)?;
        }
        self.nodes[id].kind = NodeKind::Fog(new);
        self.record(Change::Leaf(id));
        Ok(())
    }

    /// Changes a background through `f`, as [`update_light`](Self::update_light) does for lights.
    pub fn update_background(&mut self, id: NodeId, f: impl FnOnce(&mut Background)) -> Result<()> {
        let n = self.expect_kind(id, "Background", |k| matches!(k, NodeKind::Background(_)))?;
        let NodeKind::Background(old) = &n.kind else { unreachable!() };
        let mut new = old.clone();
        f(&mut new);
        if !new.color.is_finite() {
            return Err(SceneGraphError::NonFinite { what: "background colour" });
        }
        for c in old.capabilities_to_become(&new) {
            self.check_node_capability(id, c)?;
        }
        self.nodes[id].kind = NodeKind::Background(new);
        self.record(Change::Leaf(id));
        Ok(())
    }

    /// Changes a view platform (`ALLOW_POLICY_WRITE` while live or compiled).
    pub fn set_view_platform(&mut self, id: NodeId, vp: ViewPlatform) -> Result<()> {
        self.expect_kind(id, "ViewPlatform", |k| matches!(k, NodeKind::ViewPlatform(_)))?;
        if !(vp.activation_radius.is_finite() && vp.activation_radius >= 0.0) {
            return Err(SceneGraphError::InvalidParameter {
                name: "activation_radius",
                reason: format!("{} is not a finite non-negative radius", vp.activation_radius),
            });
        }
        self.check_node_capability(id, Capability::AllowPolicyWrite)?;
        self.nodes[id].kind = NodeKind::ViewPlatform(vp);
        self.record(Change::Leaf(id));
        Ok(())
    }
}
