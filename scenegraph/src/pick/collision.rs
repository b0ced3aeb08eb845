//! Collision detection between an armed node (or a volume) and the rest of the scene, by bounds or by geometry
//! (triangle–triangle), through the same BVHs picking uses. Behaviors' collision wakeups ask these queries.

use glam::Vec3;

use super::cache::{GeometryBvh, MorphBvh, path_contains};
use super::info::PickMode;
use super::intersect::triangles_intersect;
use super::shape::PickShape;
use super::tool::PickTool;
use crate::error::Result;
use crate::geometry::array::{GeometryArray, PrimitiveClass};
use crate::graph::VirtualUniverse;
use crate::handles::{GeometryId, NodeId};
use crate::math::bounds::{BoundingBox, Bounds};
use crate::node::NodeKind;
use crate::traverse::ScenePath;

/// Java3D's `USE_BOUNDS` / `USE_GEOMETRY`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CollisionMode {
    /// World bounds overlap.
    #[default]
    Bounds,
    /// Triangles overlap (bounds first, then triangle–triangle tests).
    Geometry,
}

/// Finds what collides with an armed node or volume. Keep one per universe: it caches BVHs.
///
/// ```
/// use scenegraph::*;
/// use scenegraph::pick::{CollisionDetector, CollisionMode};
/// use glam::Vec3;
///
/// let mut u = VirtualUniverse::new();
/// let root = u.new_branch_group();
/// let cube = u.add_geometry(color_cube(1.0));
/// let a = u.new_shape(&[cube], None)?;
/// let moved = u.new_transform_group(Transform3D::from_translation(Vec3::new(1.5, 0.0, 0.0))?);
/// let b = u.new_shape(&[cube], None)?;
/// u.add_child(moved, b)?;
/// u.add_child(root, a)?;
/// u.add_child(root, moved)?;
/// u.add_branch_graph(u.default_locale(), root)?;
/// let mut detector = CollisionDetector::new();
/// let hits = detector.colliding_with_node(&u, a, CollisionMode::Geometry)?;
/// assert_eq!(hits.len(), 1);
/// assert_eq!(hits[0].node, b);
/// # Ok::<(), SceneGraphError>(())
/// ```
pub struct CollisionDetector {
    tool: PickTool,
}

impl Default for CollisionDetector {
    fn default() -> Self {
        Self::new()
    }
}

impl CollisionDetector {
    /// A detector with empty caches.
    pub fn new() -> Self {
        let mut tool = PickTool::new(PickShape::Point { point: glam::DVec3::ZERO });
        tool.collision = true;
        Self { tool }
    }

    /// Instances (collidable shapes and morphs) colliding with the volume `bounds` (world coordinates).
    pub fn colliding_with_bounds(
        &mut self,
        u: &VirtualUniverse,
        bounds: &Bounds,
        mode: CollisionMode,
    ) -> Result<Vec<ScenePath>> {
        self.tool.set_shape(PickShape::bounds(bounds.clone())?);
        self.tool.set_mode(match mode {
            CollisionMode::Bounds => PickMode::Bounds,
            CollisionMode::Geometry => PickMode::Geometry,
        });
        Ok(self.tool.pick_all(u)?.into_iter().filter_map(|p| p.path).collect())
    }

    /// Instances colliding with the armed node (its shapes, every instance of them), outside the armed node's own
    /// subgraph.
    pub fn colliding_with_node(
        &mut self,
        u: &VirtualUniverse,
        armed: NodeId,
        mode: CollisionMode,
    ) -> Result<Vec<ScenePath>> {
        u.node_kind(armed)?;
        self.tool.refresh_instances(u)?;
        let cands = &self.tool.instances.candidates;
        let (armed_set, others): (Vec<usize>, Vec<usize>) =
            (0..cands.len()).partition(|&i| path_contains(u, cands[i].node, &cands[i].links, armed));
        let boxes: Vec<BoundingBox> = cands.iter().map(|c| c.world_box).collect();
        let mut out = Vec::new();
        for &o in &others {
            let ob = boxes[o];
            let mut hit = false;
            for &a in &armed_set {
                let ab = boxes[a];
                if !ab.intersects_box(&ob) {
                    continue;
                }
                if mode == CollisionMode::Bounds || self.geometry_overlap(u, a, o)? {
                    hit = true;
                    break;
                }
            }
            if hit {
                let c = &self.tool.instances.candidates[o];
                out.push(ScenePath { locale: Some(c.locale), links: c.links.clone(), node: c.node });
            }
        }
        Ok(out)
    }

    fn geometries(&mut self, u: &VirtualUniverse, node: NodeId) -> Result<Vec<Geom>> {
        Ok(match u.node_kind(node)? {
            NodeKind::Shape3D(s) => {
                for &id in &s.geometries {
                    let g = u.geometry(id)?;
                    self.tool.geometry.entry(id).or_insert_with(|| GeometryBvh::build(g)).refresh(g);
                }
                s.geometries.iter().map(|&id| Geom::Cached(id)).collect()
            }
            NodeKind::Morph(_) => vec![Geom::Morph(self.tool.morph_bvh(u, node)?)],
            _ => Vec::new(),
        })
    }

    /// Whether any triangle of instance `a` overlaps any triangle of instance `b`.
    fn geometry_overlap(&mut self, u: &VirtualUniverse, a: usize, b: usize) -> Result<bool> {
        let (na, wa) = (self.tool.instances.candidates[a].node, self.tool.instances.candidates[a].world);
        let (nb, wb) = (self.tool.instances.candidates[b].node, self.tool.instances.candidates[b].world);
        let ga = self.geometries(u, na)?;
        let gb = self.geometries(u, nb)?;
        let Some(inv_b) = invert(wb) else { return Ok(false) };
        let Some(inv_a) = invert(wa) else { return Ok(false) };
        // Composed in f64, rounded once (instances far from the origin keep their relative placement).
        let (a_to_b, inv_a) = ((inv_b * wa).as_mat4(), inv_a.as_mat4());
        let overlap =
            self.tool.instances.candidates[a].world_box.intersection(&self.tool.instances.candidates[b].world_box);
        for x in &ga {
            let (geom_a, bvh_a) = x.get(self, u)?;
            if bvh_a.class != PrimitiveClass::Triangles {
                continue;
            }
            let local_overlap_a = overlap.transformed(&inv_a);
            let tris_a =
                bvh_a.bvh.collect(|lo, hi| local_overlap_a.intersects_box(&BoundingBox { lower: lo, upper: hi }));
            for y in &gb {
                let (geom_b, bvh_b) = y.get(self, u)?;
                if bvh_b.class != PrimitiveClass::Triangles {
                    continue;
                }
                for &p in &tris_a {
                    let t = triangle(geom_a, &bvh_a.prims, p).map(|v| a_to_b.transform_point3(v));
                    let tb = BoundingBox::from_points(t);
                    let mut found = false;
                    bvh_b.bvh.query(
                        |lo, hi| tb.intersects_box(&BoundingBox { lower: lo, upper: hi }),
                        |q| {
                            if triangles_intersect(t, triangle(geom_b, &bvh_b.prims, q)) {
                                found = true;
                                return false;
                            }
                            true
                        },
                    );
                    if found {
                        return Ok(true);
                    }
                }
            }
        }
        Ok(false)
    }
}

enum Geom {
    Cached(GeometryId),
    Morph(MorphBvh),
}

impl Geom {
    fn get<'a>(
        &'a self,
        d: &'a CollisionDetector,
        u: &'a VirtualUniverse,
    ) -> Result<(&'a GeometryArray, &'a GeometryBvh)> {
        Ok(match self {
            Geom::Cached(id) => (u.geometry(*id)?, &d.tool.geometry[id]),
            Geom::Morph(b) => (&b.0, &b.1),
        })
    }
}

fn triangle(g: &GeometryArray, prims: &[u32], p: usize) -> [Vec3; 3] {
    let d = g.data();
    [
        d.coordinate(prims[3 * p] as usize),
        d.coordinate(prims[3 * p + 1] as usize),
        d.coordinate(prims[3 * p + 2] as usize),
    ]
}

fn invert(m: glam::DMat4) -> Option<glam::DMat4> {
    crate::Transform3D::from_dmat4(m).ok()?.invert().ok().map(|t| t.matrix_f64())
}
