//! `compile()`: Java3D's optimiser, for real. Static TransformGroups (no capability set) are folded into the
//! geometry below them, and the static shapes that share an appearance, vertex format and primitive class under one
//! dynamic ancestor are merged into one indexed geometry. What renders and what picks do not change: the world-space
//! primitives, their attributes, winding and appearance stay the same; only the node count drops.

use std::collections::HashMap;

use glam::Mat4;

use crate::error::{Result, SceneGraphError};
use crate::geometry::array::{GeometryArray, GeometryBuilder, Primitive, PrimitiveClass};
use crate::geometry::format::VertexFormat;
use crate::graph::VirtualUniverse;
use crate::handles::{AppearanceId, NodeId};
use crate::math::transform::normal_matrix;
use crate::node::NodeKind;

/// What `compile` did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CompileStats {
    /// Shapes merged away.
    pub shapes_merged: usize,
    /// Merged shapes created.
    pub shapes_created: usize,
    /// Static groups removed once empty.
    pub groups_removed: usize,
}

type MergeKey = (Option<AppearanceId>, VertexFormat, PrimitiveClass);

impl VirtualUniverse {
    /// Java3D `BranchGroup.compile`: optimises the subgraph and marks it (and its components) compiled, after which
    /// changes need capabilities as if it were live. Refused on a live BranchGroup; a second call does nothing.
    pub fn compile(&mut self, bg: NodeId) -> Result<CompileStats> {
        let n = self.expect_kind(bg, "BranchGroup", |k| matches!(k, NodeKind::BranchGroup))?;
        if n.live {
            return Err(SceneGraphError::RestrictedAccess("compile a BranchGroup before it goes live"));
        }
        if n.compiled {
            return Ok(CompileStats::default());
        }
        self.update();
        let stats = self.merge_static_shapes(bg)?;
        self.set_compiled_subtree(bg);
        self.update();
        Ok(stats)
    }

    fn foldable_group(&self, id: NodeId) -> bool {
        let n = &self.nodes[id];
        matches!(n.kind, NodeKind::Group | NodeKind::TransformGroup(_))
            && n.capabilities.is_empty()
            && n.auto_bounds
            && n.pickable
            && n.collidable
            && !n.compiled
    }

    fn mergeable_shape(&self, id: NodeId) -> Option<MergeKey> {
        let n = &self.nodes[id];
        let NodeKind::Shape3D(s) = &n.kind else { return None };
        if !n.capabilities.is_empty()
            || !n.auto_bounds
            || !n.pickable
            || !n.collidable
            || n.compiled
            || s.geometries.len() != 1
        {
            return None;
        }
        let g = self.geometries.get(s.geometries[0])?;
        if g.is_by_reference() || !g.capabilities.is_empty() {
            return None;
        }
        Some((s.appearance, g.format(), g.primitive().class()))
    }

    fn merge_static_shapes(&mut self, top: NodeId) -> Result<CompileStats> {
        let mut stats = CompileStats::default();
        let mut anchors = vec![top];
        while let Some(anchor) = anchors.pop() {
            let a = &self.nodes[anchor];
            if matches!(a.kind, NodeKind::Switch(_) | NodeKind::OrderedGroup(_)) {
                // Child indices matter here: keep the children, optimise inside each.
                anchors.extend(a.children.iter().copied().filter(|c| self.nodes[*c].kind.is_group()));
                continue;
            }
            let mut groups: HashMap<MergeKey, Vec<(NodeId, Mat4)>> = HashMap::new();
            let mut order: Vec<MergeKey> = Vec::new();
            let mut stack: Vec<(NodeId, Mat4)> = a.children.iter().rev().map(|c| (*c, Mat4::IDENTITY)).collect();
            while let Some((n, rel)) = stack.pop() {
                if self.foldable_group(n) {
                    let rel = match &self.nodes[n].kind {
                        NodeKind::TransformGroup(t) => rel * t.matrix(),
                        _ => rel,
                    };
                    stack.extend(self.nodes[n].children.iter().rev().map(|c| (*c, rel)));
                } else if let Some(key) = self.mergeable_shape(n) {
                    let list = groups.entry(key).or_default();
                    if list.is_empty() {
                        order.push(key);
                    }
                    list.push((n, rel));
                } else if self.nodes[n].kind.is_group() {
                    anchors.push(n);
                }
            }
            for key in order {
                let members = &groups[&key];
                if members.len() < 2 {
                    continue;
                }
                let merged = self.merged_geometry(members, key.2)?;
                let gid = self.add_geometry(merged);
                let shape = self.new_shape(&[gid], key.0)?;
                self.add_child(anchor, shape)?;
                for &(old, _) in members {
                    let parent = self.nodes[old].parent.expect("a member has a parent");
                    self.delete_subgraph(old)?;
                    stats.groups_removed += self.prune_empty(parent, anchor)?;
                }
                stats.shapes_merged += members.len();
                stats.shapes_created += 1;
            }
        }
        Ok(stats)
    }

    /// Deletes `from` and its ancestors up to (not including) `anchor` while they are empty static groups.
    fn prune_empty(&mut self, from: NodeId, anchor: NodeId) -> Result<usize> {
        let mut removed = 0;
        let mut cur = from;
        while cur != anchor && self.foldable_group(cur) && self.nodes[cur].children.is_empty() {
            let parent = self.nodes[cur].parent;
            self.delete_subgraph(cur)?;
            removed += 1;
            match parent {
                Some(p) => cur = p,
                None => break,
            }
        }
        Ok(removed)
    }

    /// One indexed geometry holding every member's primitives moved into the anchor's frame.
    fn merged_geometry(&self, members: &[(NodeId, Mat4)], class: PrimitiveClass) -> Result<GeometryArray> {
        let first = self.shape_geometry(members[0].0);
        let format = first.format();
        let (mut coords, mut normals, mut colors) = (Vec::new(), Vec::new(), Vec::new());
        let mut tex: Vec<Vec<f32>> = vec![Vec::new(); format.tex_coord_sets as usize];
        let mut attrs: Vec<Vec<f32>> = vec![Vec::new(); format.vertex_attrs.count()];
        let mut indices = Vec::new();
        for &(shape, rel) in members {
            let g = self.shape_geometry(shape);
            let d = g.data();
            let base = (coords.len() / 3) as u32;
            let nm = normal_matrix(rel);
            for i in 0..g.vertex_count() {
                coords.extend_from_slice(&rel.transform_point3(d.coordinate(i)).to_array());
                if let Some(n) = d.normal(i) {
                    let n = nm.map_or(n, |m| (m * n).normalize_or_zero());
                    normals.extend_from_slice(&n.to_array());
                }
                if let Some(c) = d.color(i) {
                    colors.extend_from_slice(&c.to_array()[..format.color.components()]);
                }
                for (set, t) in tex.iter_mut().enumerate() {
                    let tc = d.tex_coord(set, i).unwrap_or_default();
                    t.extend_from_slice(&tc.to_array()[..format.tex_coord_dim as usize]);
                }
                for (k, a) in attrs.iter_mut().enumerate() {
                    a.extend_from_slice(d.vertex_attr(k, i).unwrap_or_default());
                }
            }
            let mirrored = rel.determinant() < 0.0;
            match class {
                PrimitiveClass::Triangles => g.for_each_triangle(|[a, b, c]| {
                    if mirrored {
                        indices.extend_from_slice(&[base + a, base + c, base + b]);
                    } else {
                        indices.extend_from_slice(&[base + a, base + b, base + c]);
                    }
                }),
                PrimitiveClass::Lines => g.for_each_line(|[a, b]| indices.extend_from_slice(&[base + a, base + b])),
                PrimitiveClass::Points => g.for_each_point(|a| indices.push(base + a)),
            }
        }
        let primitive = match class {
            PrimitiveClass::Triangles => Primitive::Triangles,
            PrimitiveClass::Lines => Primitive::Lines,
            PrimitiveClass::Points => Primitive::Points,
        };
        let mut b = GeometryBuilder::new(primitive).coordinates(coords).indices(indices);
        if format.normals {
            b = b.normals(normals);
        }
        match format.color.components() {
            3 => b = b.colors3(colors),
            4 => b = b.colors4(colors),
            _ => {}
        }
        for t in tex {
            b = if format.tex_coord_dim == 2 { b.tex_coords2(t) } else { b.tex_coords3(t) };
        }
        for (k, a) in attrs.into_iter().enumerate() {
            b = b.vertex_attr(format.vertex_attrs.size(k) as u8, a);
        }
        b.build()
    }

    fn shape_geometry(&self, shape: NodeId) -> &GeometryArray {
        let NodeKind::Shape3D(s) = &self.nodes[shape].kind else { unreachable!("members are shapes") };
        &self.geometries[s.geometries[0]]
    }
}
