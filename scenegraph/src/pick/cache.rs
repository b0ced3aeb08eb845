//! The caches a [`PickTool`](super::PickTool) keeps between picks: a BVH per geometry (refitted over the changed
//! range, rebuilt when the topology changes), a Morph's blend with its BVH, and the instance list with its top-level
//! BVH, patched from the universe's change feed where instances moved and walked again when the graph's structure
//! changed.

use glam::{DMat4, Vec3};
use obvhs::aabb::Aabb;

use super::bvh::{PrimitiveBvh, aabb_of};
use super::info::PickRoot;
use crate::error::Result;
use crate::geometry::array::{GeometryArray, PrimitiveClass};
use crate::graph::{Change, VirtualUniverse};
use crate::handles::{GeometryId, LocaleId, NodeId};
use crate::math::bounds::BoundingBox;
use crate::node::NodeKind;
use crate::traverse::{LeafKind, ScenePath};

#[derive(Clone)]
pub(crate) struct GeometryBvh {
    version: u64,
    topology: u64,
    /// The primitives left out of the BVH (a non-finite corner, a zero-area triangle): when this set changes, the
    /// BVH is rebuilt rather than refitted.
    excluded: Vec<u32>,
    pub(crate) class: PrimitiveClass,
    pub(crate) prims: Vec<u32>,
    pub(crate) bvh: PrimitiveBvh,
    /// Triangle corners in BVH slot order, so a leaf's triangles sit side by side in memory.
    pub(crate) slot_triangles: Vec<[Vec3; 3]>,
}

impl GeometryBvh {
    pub(crate) fn arity(&self) -> usize {
        match self.class {
            PrimitiveClass::Triangles => 3,
            PrimitiveClass::Lines => 2,
            PrimitiveClass::Points => 1,
        }
    }

    pub(crate) fn build(g: &GeometryArray) -> Self {
        let class = g.primitive().class();
        let prims = primitive_indices(g, class);
        let boxes = primitive_boxes(g, &prims, class);
        let mut me = Self {
            version: g.version(),
            topology: g.topology_version(),
            excluded: excluded(&boxes),
            class,
            bvh: PrimitiveBvh::build(&boxes),
            prims,
            slot_triangles: Vec::new(),
        };
        me.fill_slots(g);
        me
    }

    /// Refits the primitives with a corner in the vertex range `changed`; false (nothing changed) when one of
    /// them became or stopped being pickable, which a refit cannot follow.
    fn refit_range(&mut self, g: &GeometryArray, changed: std::ops::Range<usize>) -> bool {
        let arity = self.arity();
        let (lo, hi) = (changed.start as u32, changed.end as u32);
        let moved: Vec<u32> = self
            .prims
            .chunks_exact(arity)
            .enumerate()
            .filter(|(_, p)| p.iter().any(|v| (lo..hi).contains(v)))
            .map(|(k, _)| k as u32)
            .collect();
        let d = g.data();
        let prims = &self.prims;
        let box_of = |p: u32| primitive_box(d, &prims[arity * p as usize..arity * (p as usize + 1)]);
        if !self.bvh.refit_primitives(&moved, box_of) {
            return false;
        }
        if self.class == PrimitiveClass::Triangles {
            for &p in &moved {
                if let Some(slot) = self.bvh.slot_of(p) {
                    let v = &self.prims[3 * p as usize..3 * p as usize + 3];
                    self.slot_triangles[slot] =
                        [d.coordinate(v[0] as usize), d.coordinate(v[1] as usize), d.coordinate(v[2] as usize)];
                }
            }
        }
        true
    }

    fn fill_slots(&mut self, g: &GeometryArray) {
        if self.class != PrimitiveClass::Triangles {
            return;
        }
        let d = g.data();
        let prims = &self.prims;
        self.slot_triangles = self
            .bvh
            .slot_primitives()
            .iter()
            .map(|&p| {
                let v = &prims[3 * p as usize..3 * p as usize + 3];
                [d.coordinate(v[0] as usize), d.coordinate(v[1] as usize), d.coordinate(v[2] as usize)]
            })
            .collect();
    }

    /// Brings the BVH in step with the geometry: nothing, a refit (vertices moved), or a rebuild. A change of a
    /// small vertex range refits only the primitives with a corner in it (and the nodes above them).
    pub(crate) fn refresh(&mut self, g: &GeometryArray) {
        if g.topology_version() != self.topology || g.primitive().class() != self.class {
            *self = Self::build(g);
        } else if g.version() != self.version {
            let n = g.vertex_count();
            let range = g.changes_since(self.version).unwrap_or(0..n);
            if range.len().saturating_mul(PARTIAL_REFIT_SHARE) < n && self.refit_range(g, range) {
                self.version = g.version();
                return;
            }
            let boxes = primitive_boxes(g, &self.prims, self.class);
            if excluded(&boxes) != self.excluded {
                // A primitive became pickable or stopped being: a refit cannot add or drop it.
                *self = Self::build(g);
                return;
            }
            self.bvh.refit(&boxes);
            self.fill_slots(g);
            self.version = g.version();
        }
    }
}

fn primitive_indices(g: &GeometryArray, class: PrimitiveClass) -> Vec<u32> {
    let mut v = Vec::new();
    match class {
        PrimitiveClass::Triangles => g.for_each_triangle(|t| v.extend_from_slice(&t)),
        PrimitiveClass::Lines => g.for_each_line(|l| v.extend_from_slice(&l)),
        PrimitiveClass::Points => g.for_each_point(|p| v.push(p)),
    }
    v
}

/// A vertex range at most this fraction (1/N) of the array is refitted primitive by primitive.
const PARTIAL_REFIT_SHARE: usize = 4;

fn primitive_boxes(g: &GeometryArray, prims: &[u32], class: PrimitiveClass) -> Vec<Aabb> {
    let n = match class {
        PrimitiveClass::Triangles => 3,
        PrimitiveClass::Lines => 2,
        PrimitiveClass::Points => 1,
    };
    let d = g.data();
    prims.chunks_exact(n).map(|p| primitive_box(d, p)).collect()
}

/// The box of one primitive (its vertex indices). A primitive with a non-finite corner, or a triangle of zero
/// area, gets an empty box: the BVH leaves it out, so it is never reported.
fn primitive_box(d: &crate::geometry::vertex_data::VertexData, p: &[u32]) -> Aabb {
    let mut pts = [Vec3::ZERO; 3];
    let mut finite = true;
    for (k, &i) in p.iter().enumerate().take(3) {
        pts[k] = d.coordinate(i as usize);
        finite &= pts[k].is_finite();
    }
    let corners = &pts[..p.len().min(3)];
    let degenerate = p.len() == 3 && zero_area(pts[0], pts[1], pts[2]);
    if finite && !degenerate { aabb_of(corners) } else { Aabb::empty() }
}

/// Whether a triangle's corners are collinear (or coincide), in f64: differences and products of f32 values are
/// exact there for coordinates of like magnitude.
pub(crate) fn zero_area(a: Vec3, b: Vec3, c: Vec3) -> bool {
    let (a, b, c) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
    (b - a).cross(c - a) == glam::DVec3::ZERO
}

/// The primitives whose box is empty (left out of the BVH).
fn excluded(boxes: &[Aabb]) -> Vec<u32> {
    boxes.iter().enumerate().filter(|(_, b)| !b.min.cmple(b.max).all()).map(|(k, _)| k as u32).collect()
}

/// A candidate instance for the narrow phase.
#[derive(Clone, Debug)]
pub(crate) struct Candidate {
    pub(crate) node: NodeId,
    pub(crate) locale: LocaleId,
    pub(crate) links: Vec<NodeId>,
    pub(crate) world: DMat4,
    pub(crate) inverse: Option<DMat4>,
    pub(crate) world_box: BoundingBox,
}

/// The instances a tool may pick, kept in step with the universe through its change feed.
#[derive(Default)]
pub(crate) struct InstanceCache {
    /// False when the list must be walked again (an edge, a Switch, a flag, a shape's components changed, or an
    /// empty instance may have become pickable).
    pub(crate) valid: bool,
    /// Candidates whose world box may have moved (a transform above them, their geometry, bounds or weights).
    pub(crate) moved: Vec<u32>,
    pub(crate) root: Option<PickRoot>,
    pub(crate) candidates: Vec<Candidate>,
    pub(crate) bvh: Option<PrimitiveBvh>,
    /// For every node on an instance's path (the instance, its ancestors, the Links above it), the candidates
    /// below it: a transform change elsewhere (the camera's platform, say) moves nothing.
    below: rustc_hash::FxHashMap<NodeId, Vec<u32>>,
    /// For every geometry the candidates draw (a Morph's too), the candidates drawing it.
    drawn: rustc_hash::FxHashMap<GeometryId, Vec<u32>>,
    /// Instances left out for an empty box, and the geometries they draw: data written later may make one
    /// pickable.
    empty: rustc_hash::FxHashSet<NodeId>,
    empty_drawn: rustc_hash::FxHashSet<GeometryId>,
}

impl InstanceCache {
    /// Notes one change of the universe.
    pub(crate) fn note(&mut self, c: &Change) {
        if c.is_structural() {
            self.valid = false;
            return;
        }
        // A transform moves what is below; it cannot make an empty instance pickable.
        let (list, appears) = match c {
            Change::Transform(n) => (self.below.get(n), false),
            Change::Bounds(n) | Change::MorphWeights(n) => (self.below.get(n), self.empty.contains(n)),
            Change::GeometryData { geometry, .. } | Change::GeometryTopology(geometry) => {
                (self.drawn.get(geometry), self.empty_drawn.contains(geometry))
            }
            _ => (None, false),
        };
        if appears {
            self.valid = false;
        }
        if let Some(l) = list {
            self.moved.extend_from_slice(l);
        }
    }

    /// Walks the universe's instances under `root` (pickable, or collidable for collision detection) into the
    /// candidate list, noting what may move each, and builds the top-level BVH (refits it when the list kept its
    /// structure and length).
    pub(crate) fn walk(
        &mut self,
        u: &VirtualUniverse,
        root: PickRoot,
        collision: bool,
        same_structure: bool,
    ) -> Result<()> {
        if let PickRoot::Branch(b) = root {
            u.node_kind(b)?;
        }
        if let PickRoot::Locale(l) = root {
            u.locale(l)?;
        }
        let mut cands = Vec::new();
        self.below.clear();
        self.drawn.clear();
        self.empty.clear();
        self.empty_drawn.clear();
        u.for_each_instance(|i| {
            let selected = if collision { i.collidable } else { i.pickable };
            if !selected || !matches!(i.leaf, LeafKind::Shape | LeafKind::Morph) {
                return;
            }
            let inside = match root {
                PickRoot::Universe => true,
                PickRoot::Locale(l) => i.locale == l,
                PickRoot::Branch(b) => path_contains(u, i.node, i.links, b),
            };
            if !inside {
                return;
            }
            let local = u.bounds(i.node).map(|b| b.to_box()).unwrap_or(BoundingBox::EMPTY);
            let geometries = match u.node_kind(i.node) {
                Ok(NodeKind::Shape3D(s)) => s.geometries.as_slice(),
                Ok(NodeKind::Morph(m)) => m.geometries.as_slice(),
                _ => &[],
            };
            if local.is_empty() {
                self.empty.insert(i.node);
                self.empty_drawn.extend(geometries.iter().copied());
                return;
            }
            // What may move this candidate: every node on its path, its geometries.
            let index = cands.len() as u32;
            path_nodes(u, i.node, i.links, |n| {
                self.below.entry(n).or_default().push(index);
                true
            });
            for g in geometries {
                self.drawn.entry(*g).or_default().push(index);
            }
            cands.push(Candidate {
                node: i.node,
                locale: i.locale,
                links: i.links.to_vec(),
                world: i.local_to_vworld_f64,
                inverse: crate::Transform3D::from_dmat4(i.local_to_vworld_f64)
                    .ok()
                    .and_then(|t| t.invert().ok())
                    .map(|t| t.matrix_f64()),
                world_box: local.transformed(&i.local_to_vworld),
            });
        });
        let boxes: Vec<Aabb> = cands.iter().map(|c| aabb_of(&[c.world_box.lower, c.world_box.upper])).collect();
        let same_list = same_structure && self.candidates.len() == cands.len();
        match (&mut self.bvh, same_list) {
            (Some(bvh), true) => bvh.refit(&boxes),
            _ => self.bvh = Some(PrimitiveBvh::build(&boxes)),
        }
        self.candidates = cands;
        self.valid = true;
        self.root = Some(root);
        Ok(())
    }

    /// Brings the moved candidates' transforms and boxes up to date and refits the top-level BVH above them
    /// only. False when that cannot be done in place (a box became empty, or most of the scene moved): walk then.
    pub(crate) fn update_moved(&mut self, u: &VirtualUniverse) -> Result<bool> {
        let mut moved = std::mem::take(&mut self.moved);
        moved.sort_unstable();
        moved.dedup();
        if moved.is_empty() {
            return Ok(true);
        }
        if moved.len() * 2 > self.candidates.len() {
            return Ok(false);
        }
        for &k in &moved {
            let c = &mut self.candidates[k as usize];
            let path = ScenePath { locale: Some(c.locale), links: c.links.clone(), node: c.node };
            let world = u.local_to_vworld_path_f64(&path)?;
            let local = u.bounds(c.node)?.to_box();
            if local.is_empty() {
                return Ok(false);
            }
            c.world = world;
            c.inverse =
                crate::Transform3D::from_dmat4(world).ok().and_then(|t| t.invert().ok()).map(|t| t.matrix_f64());
            c.world_box = local.transformed(&world.as_mat4());
        }
        let candidates = &self.candidates;
        let refitted = self.bvh.as_mut().is_some_and(|bvh| {
            bvh.refit_primitives(&moved, |k| {
                let b = &candidates[k as usize].world_box;
                aabb_of(&[b.lower, b.upper])
            })
        });
        Ok(refitted)
    }
}

/// A Morph's blended geometry with its BVH, shared with the queries that use it.
pub(crate) type MorphBvh = std::sync::Arc<(GeometryArray, GeometryBvh)>;

pub(crate) fn path_contains(u: &VirtualUniverse, node: NodeId, links: &[NodeId], target: NodeId) -> bool {
    let mut found = false;
    path_nodes(u, node, links, |n| {
        found = n == target;
        !found
    });
    found
}

/// Visits every node on an instance's path, from the leaf up: its ancestors and, above a SharedGroup, the Link
/// that reaches it (innermost first) and that Link's ancestors. `visit` returns false to stop.
pub(crate) fn path_nodes(u: &VirtualUniverse, node: NodeId, links: &[NodeId], mut visit: impl FnMut(NodeId) -> bool) {
    let mut cur = Some(node);
    let mut links = links.iter().rev();
    while let Some(n) = cur {
        if !visit(n) {
            return;
        }
        cur = match u.parent(n) {
            Ok(Some(p)) => Some(p),
            _ => links.next().copied(),
        };
    }
}
