//! [`PickTool`]: Java3D's picking queries (any, closest, all, all sorted) in BOUNDS or GEOMETRY mode, returning
//! [`PickInfo`]s, over BVHs cached per geometry and a top-level BVH over instance world bounds.

use glam::Vec3;

use super::cache::{GeometryBvh, InstanceCache, MorphBvh};
use super::info::{IntersectionInfo, PickFlags, PickInfo, PickMode, PickRoot};
use super::narrow::{axis_meets_box, dedupe_crossings_by, narrow_phase};
use super::shape::PickShape;
use crate::error::{Result, SceneGraphError};
use crate::graph::{Change, ChangeCursor, Changes, VirtualUniverse};
use crate::handles::{GeometryId, NodeId};
use crate::math::bounds::{BoundingBox, Bounds};
use crate::node::NodeKind;
use crate::traverse::ScenePath;

/// Java3D `PickTool`: a pick shape, a mode, flags and a root, plus the BVH caches that make repeated picks fast.
/// Reuse it: the caches persist across picks (and start afresh when it is used on another universe).
///
/// ```
/// use scenegraph::*;
/// use scenegraph::pick::{PickShape, PickTool};
/// use glam::Vec3;
///
/// let mut u = VirtualUniverse::new();
/// let root = u.new_branch_group();
/// let cube = u.add_geometry(color_cube(1.0));
/// let shape = u.new_shape(&[cube], None)?;
/// u.add_child(root, shape)?;
/// u.add_branch_graph(u.default_locale(), root)?;
///
/// let mut tool = PickTool::new(PickShape::ray(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z)?);
/// let hit = tool.pick_closest(&u)?.expect("the ray meets the cube");
/// assert_eq!(hit.node, Some(shape));
/// assert!((hit.closest_distance.unwrap() - 4.0).abs() < 1e-6);
/// # Ok::<(), SceneGraphError>(())
/// ```
pub struct PickTool {
    shape: PickShape,
    mode: PickMode,
    flags: PickFlags,
    root: PickRoot,
    tolerance: f32,
    /// BVHs per geometry (FxHash: the keys are small slotmap handles, looked up on every pick).
    pub(crate) geometry: rustc_hash::FxHashMap<GeometryId, GeometryBvh>,
    pub(crate) instances: InstanceCache,
    /// Collision detection filters on the collidable flags instead of the pickable ones.
    pub(crate) collision: bool,
    /// Morph nodes' blended geometries and BVHs, dropped when the weights or a geometry change.
    morphs: rustc_hash::FxHashMap<NodeId, MorphBvh>,
    /// The universe the caches belong to.
    universe: u64,
    /// The tool's place in the universe's change feed.
    cursor: Option<ChangeCursor>,
    /// How many times the instances were walked (for tests of the feed's use).
    walks: u64,
    /// The broad phase's candidate list, kept between picks to save its allocation.
    scratch: Vec<(usize, f32)>,
}

impl PickTool {
    /// A tool picking with `shape` in GEOMETRY mode over the whole universe.
    pub fn new(shape: PickShape) -> Self {
        Self {
            shape,
            mode: PickMode::Geometry,
            flags: PickFlags::default(),
            root: PickRoot::Universe,
            tolerance: 1e-3,
            geometry: Default::default(),
            instances: InstanceCache::default(),
            collision: false,
            morphs: Default::default(),
            universe: 0,
            cursor: None,
            walks: 0,
            scratch: Vec::new(),
        }
    }

    /// How many geometry BVHs the tool holds (for tests of its cache).
    #[doc(hidden)]
    pub fn cached_geometry_count(&self) -> usize {
        self.geometry.len()
    }

    /// How many Morph blends the tool holds (for tests of its cache).
    #[doc(hidden)]
    pub fn cached_morph_count(&self) -> usize {
        self.morphs.len()
    }

    /// How many times the tool walked the universe's instances (for tests: a change that cannot move what it
    /// picks, such as the camera's transform, walks nothing).
    #[doc(hidden)]
    pub fn instance_walks(&self) -> u64 {
        self.walks
    }

    /// Replaces the pick shape (the caches stay).
    pub fn set_shape(&mut self, shape: PickShape) {
        self.shape = shape;
    }

    /// The pick shape.
    pub fn shape(&self) -> &PickShape {
        &self.shape
    }

    /// BOUNDS or GEOMETRY.
    pub fn set_mode(&mut self, mode: PickMode) {
        self.mode = mode;
    }

    /// What to report.
    pub fn set_flags(&mut self, flags: PickFlags) {
        self.flags = flags;
    }

    /// Where to look.
    pub fn set_root(&mut self, root: PickRoot) {
        self.root = root;
    }

    /// How close (world units) a ray, segment or point must pass to a line or point primitive to pick it, and how
    /// close a point pick must be to a surface (default 0.001). Triangles are hit by rays and segments exactly.
    pub fn set_tolerance(&mut self, tolerance: f32) -> Result<()> {
        if !(tolerance.is_finite() && tolerance >= 0.0) {
            return Err(SceneGraphError::InvalidParameter {
                name: "tolerance",
                reason: format!("{tolerance} is not a finite non-negative distance"),
            });
        }
        self.tolerance = tolerance;
        Ok(())
    }

    /// Java3D `pickAny`: some instance the shape meets.
    pub fn pick_any(&mut self, u: &VirtualUniverse) -> Result<Option<PickInfo>> {
        self.run_one(u, Query::Any)
    }

    /// Java3D `pickClosest`: the instance with the closest intersection.
    pub fn pick_closest(&mut self, u: &VirtualUniverse) -> Result<Option<PickInfo>> {
        self.run_one(u, Query::Closest)
    }

    /// Java3D `pickAll`: every instance the shape meets, in traversal order.
    pub fn pick_all(&mut self, u: &VirtualUniverse) -> Result<Vec<PickInfo>> {
        self.run(u, Query::All)
    }

    /// Java3D `pickAllSorted`: every instance, closest first.
    pub fn pick_all_sorted(&mut self, u: &VirtualUniverse) -> Result<Vec<PickInfo>> {
        let mut found: Vec<(f64, usize, Vec<IntersectionInfo>)> = Vec::new();
        self.search(u, Query::All, |ci, hits| {
            let d = hits.iter().map(|h| h.distance).fold(f64::INFINITY, f64::min);
            found.push((d, ci, hits));
            true
        })?;
        // By distance whatever the flags (Java3D forces the distance before sorting), ties by instance.
        found.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        Ok(found.into_iter().map(|(_, ci, hits)| self.info(ci, hits)).collect())
    }

    /// Reads the universe's change feed: drops the caches of what is gone or changed, and notes whether the
    /// instance list must be walked again or only its boxes refreshed.
    fn sync(&mut self, u: &VirtualUniverse) {
        if self.universe != u.id() || self.cursor.is_none() {
            // Handles of two universes can be equal: start the caches afresh.
            self.geometry.clear();
            self.morphs.clear();
            self.instances = InstanceCache::default();
            self.universe = u.id();
            self.cursor = Some(u.change_cursor());
            return;
        }
        let cursor = self.cursor.as_mut().expect("set above");
        match u.changes(cursor) {
            Changes::Lost => {
                self.geometry.retain(|id, _| u.geometry(*id).is_ok());
                self.morphs.clear();
                self.instances.valid = false;
            }
            Changes::Since(list) => {
                for c in list {
                    self.instances.note(c);
                    match c {
                        // A terrain replaced by another, say: its BVH goes with it.
                        Change::GeometryRemoved(g) => {
                            self.geometry.remove(g);
                        }
                        Change::GeometryData { geometry, .. } | Change::GeometryTopology(geometry)
                            if !self.morphs.is_empty() =>
                        {
                            for n in u.geometry_users(*geometry).unwrap_or_default() {
                                self.morphs.remove(n);
                            }
                        }
                        Change::NodeRemoved(n) | Change::MorphWeights(n) | Change::Components(n) => {
                            self.morphs.remove(n);
                        }
                        _ => {}
                    }
                }
            }
        }
    }

    /// A Morph's blended geometry and its BVH, blended and built again only after its weights or geometries
    /// changed.
    pub(crate) fn morph_bvh(&mut self, u: &VirtualUniverse, node: NodeId) -> Result<MorphBvh> {
        if let Some(m) = self.morphs.get(&node) {
            return Ok(m.clone());
        }
        let g = u.blended_geometry(node)?;
        let b = GeometryBvh::build(&g);
        let m = std::sync::Arc::new((g, b));
        self.morphs.insert(node, m.clone());
        Ok(m)
    }

    pub(crate) fn refresh_instances(&mut self, u: &VirtualUniverse) -> Result<()> {
        self.sync(u);
        let c = &mut self.instances;
        let same_structure = c.valid && c.root == Some(self.root) && c.bvh.is_some();
        if same_structure && c.update_moved(u)? {
            return Ok(());
        }
        c.moved.clear();
        self.walks += 1;
        self.instances.walk(u, self.root, self.collision, same_structure)
    }

    /// Candidate instances whose world box the shape may meet, with a lower bound of the distance to them.
    fn broad_phase(&self, out: &mut Vec<(usize, f32)>) {
        out.clear();
        let Some(bvh) = &self.instances.bvh else { return };
        if let Some(axis) = self.shape.axis(self.tolerance) {
            bvh.query(
                |lo, hi| axis_meets_box(&axis, lo, hi).is_some(),
                |i| {
                    let b = &self.instances.candidates[i].world_box;
                    if let Some(t) = axis_meets_box(&axis, b.lower, b.upper) {
                        out.push((i, t));
                    }
                    true
                },
            );
        } else {
            let q = self.shape.volume_box(self.tolerance).unwrap_or(BoundingBox::EMPTY);
            let exact = self.volume_bounds();
            bvh.query(
                |lo, hi| q.intersects_box(&BoundingBox { lower: lo, upper: hi }),
                |i| {
                    let b = &self.instances.candidates[i].world_box;
                    if exact.intersects(&Bounds::Box(*b)) {
                        out.push((i, exact.distance_to_point(b.center()).min(0.0)));
                    }
                    true
                },
            );
        }
        out.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    }

    fn volume_bounds(&self) -> Bounds {
        match &self.shape {
            PickShape::Bounds(b) => b.clone(),
            // Grown by the point's rounding to f32 (the narrow phase tests the f64 point exactly).
            PickShape::Point { point } => Bounds::Sphere(crate::math::bounds::BoundingSphere {
                center: point.as_vec3(),
                radius: self.tolerance + point.as_vec3().abs().max_element() * f32::EPSILON,
            }),
            _ => Bounds::Box(BoundingBox::EMPTY),
        }
    }

    fn run(&mut self, u: &VirtualUniverse, query: Query) -> Result<Vec<PickInfo>> {
        let mut found: Vec<(usize, Vec<IntersectionInfo>)> = Vec::new();
        self.search(u, query, |ci, hits| {
            found.push((ci, hits));
            query != Query::Any
        })?;
        if query == Query::All {
            found.sort_by_key(|(ci, _)| *ci);
        }
        Ok(found.into_iter().map(|(ci, hits)| self.info(ci, hits)).collect())
    }

    /// `run` for the queries that answer one instance (no list kept).
    fn run_one(&mut self, u: &VirtualUniverse, query: Query) -> Result<Option<PickInfo>> {
        let mut best: Option<(usize, Vec<IntersectionInfo>)> = None;
        self.search(u, query, |ci, hits| {
            best = Some((ci, hits));
            query != Query::Any
        })?;
        Ok(best.map(|(ci, hits)| self.info(ci, hits)))
    }

    /// Visits the instances hit, in broad-phase order (nearest first); for `Closest`, only those nearer than every
    /// one visited before, so the last visited is the answer. `found` returns `false` to stop.
    fn search(
        &mut self,
        u: &VirtualUniverse,
        query: Query,
        mut found: impl FnMut(usize, Vec<IntersectionInfo>) -> bool,
    ) -> Result<()> {
        self.shape.validate()?;
        self.refresh_instances(u)?;
        let mut cands = std::mem::take(&mut self.scratch);
        self.broad_phase(&mut cands);
        let mut best = f64::INFINITY;
        let mut result = Ok(());
        for &(ci, lower_bound) in &cands {
            // The broad phase's bound is f32 and conservative: compare with a margin of its rounding.
            if query == Query::Closest && (lower_bound as f64) > best * (1.0 + 1e-6) + 1e-6 {
                break;
            }
            let hits = match self.mode {
                PickMode::Bounds => self.bounds_hit(ci).into_iter().collect::<Vec<_>>(),
                PickMode::Geometry => match self.geometry_hits(u, ci, query) {
                    Ok(h) => h,
                    Err(e) => {
                        result = Err(e);
                        break;
                    }
                },
            };
            if hits.is_empty() {
                continue;
            }
            if query == Query::Closest {
                let d = hits.iter().map(|h| h.distance).fold(f64::INFINITY, f64::min);
                if d >= best {
                    continue;
                }
                best = d;
            }
            if !found(ci, hits) {
                break;
            }
        }
        self.scratch = cands;
        result
    }

    fn info(&self, ci: usize, mut hits: Vec<IntersectionInfo>) -> PickInfo {
        let c = &self.instances.candidates[ci];
        if hits.len() > 1 {
            hits.sort_by(|a, b| a.distance.total_cmp(&b.distance));
        }
        let f = self.flags;
        let closest = hits.first().map(|h| (h.point, h.distance));
        if !f.all_geometry_info {
            hits.truncate(usize::from(f.closest_geometry_info));
        }
        PickInfo {
            path: f.scene_graph_path.then(|| ScenePath {
                locale: Some(c.locale),
                links: c.links.clone(),
                node: c.node,
            }),
            node: f.node.then_some(c.node),
            local_to_vworld: f.local_to_vworld.then_some(c.world),
            closest_point: closest.filter(|_| f.closest_intersection_point).map(|h| h.0),
            closest_distance: closest.filter(|_| f.closest_distance).map(|h| h.1),
            intersections: hits,
        }
    }

    fn bounds_hit(&self, ci: usize) -> Option<IntersectionInfo> {
        let b = self.instances.candidates[ci].world_box;
        let (point, distance) = match self.shape.axis(self.tolerance) {
            Some(axis) => {
                let s = axis_meets_box(&axis, b.lower, b.upper)?;
                (axis.at(s).as_dvec3(), s as f64)
            }
            None => {
                let v = self.volume_bounds();
                let c = v.center();
                let p = c.clamp(b.lower, b.upper);
                (p.as_dvec3(), (p - c).length() as f64)
            }
        };
        Some(IntersectionInfo {
            geometry_index: 0,
            geometry: None,
            primitive_index: 0,
            vertex_indices: Vec::new(),
            weights: Vec::new(),
            point,
            distance,
            normal: None,
            color: None,
            tex_coord: None,
        })
    }

    fn geometry_hits(&mut self, u: &VirtualUniverse, ci: usize, query: Query) -> Result<Vec<IntersectionInfo>> {
        let c = &self.instances.candidates[ci];
        let (node, world) = (c.node, c.world);
        let Some(inverse) = c.inverse else { return Ok(Vec::new()) };
        let all = query == Query::All || self.flags.all_geometry_info;
        let mut out = Vec::new();
        match u.node_kind(node)? {
            NodeKind::Shape3D(s) => {
                for (gi, &id) in s.geometries.iter().enumerate() {
                    let g = u.geometry(id)?;
                    let bvh = self.geometry.entry(id).or_insert_with(|| GeometryBvh::build(g));
                    bvh.refresh(g);
                    let mut hits = narrow_phase(&self.shape, self.tolerance, &world, &inverse, g, bvh, all);
                    for h in &mut hits {
                        h.geometry_index = gi;
                        h.geometry = Some(id);
                    }
                    if out.is_empty() {
                        out = hits;
                    } else {
                        out.append(&mut hits);
                    }
                }
                if all && s.geometries.len() > 1 && self.shape.axis(0.0).is_some_and(|a| a.exact) {
                    // The exactly-once rule across the shape's geometries: an edge or vertex two of them share
                    // (by position) is one crossing.
                    let data: Vec<_> = s.geometries.iter().map(|&id| u.geometry(id).map(|g| g.data())).collect();
                    dedupe_crossings_by(&mut out, |h, i| match &data[h.geometry_index] {
                        Ok(d) => d.coordinate(i),
                        Err(_) => Vec3::NAN,
                    });
                }
            }
            NodeKind::Morph(_) => {
                let m = self.morph_bvh(u, node)?;
                out = narrow_phase(&self.shape, self.tolerance, &world, &inverse, &m.0, &m.1, all);
            }
            _ => {}
        }
        Ok(out)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Query {
    Any,
    Closest,
    All,
}
