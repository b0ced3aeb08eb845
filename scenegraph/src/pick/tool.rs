//! [`PickTool`]: Java3D's picking queries (any, closest, all, all sorted) in BOUNDS or GEOMETRY mode, returning
//! [`PickInfo`]s, over BVHs cached per geometry and a top-level BVH over instance world bounds.

use glam::{DMat3, DMat4, DVec3, Mat3, Mat4, Vec3, Vec4};
use obvhs::aabb::Aabb;

use super::bvh::{PrimitiveBvh, SlabRay, aabb_of, prefetch_slice};
use super::intersect::{
    WatertightRay, closest_point_triangle, closest_segment_segment, closest_segment_triangle, segment_box,
    triangle_box_overlap,
};
use super::shape::{Axis, PickShape};
use crate::error::{Result, SceneGraphError};
use crate::geometry::array::{GeometryArray, PrimitiveClass};
use crate::graph::{Change, ChangeCursor, Changes, GeometryId, LocaleId, NodeId, VirtualUniverse};
use crate::math::bounds::{BoundingBox, Bounds};
use crate::node::NodeKind;
use crate::traverse::{LeafKind, ScenePath};

/// Whether picking tests bounds only or the geometry itself (Java3D `PickInfo.PICK_BOUNDS` / `PICK_GEOMETRY`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PickMode {
    /// The instances' world bounds.
    Bounds,
    /// The primitives (default).
    #[default]
    Geometry,
}

/// Which parts of a [`PickInfo`] to fill (Java3D's `PickInfo` flags). All on by default, but
/// `all_geometry_info`, which lists every intersection instead of only the closest.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PickFlags {
    /// `SCENEGRAPHPATH`.
    pub scene_graph_path: bool,
    /// `NODE`.
    pub node: bool,
    /// `LOCAL_TO_VWORLD`.
    pub local_to_vworld: bool,
    /// `CLOSEST_INTERSECTION_POINT`.
    pub closest_intersection_point: bool,
    /// `CLOSEST_DISTANCE`.
    pub closest_distance: bool,
    /// `CLOSEST_GEOM_INFO`.
    pub closest_geometry_info: bool,
    /// `ALL_GEOM_INFO`.
    pub all_geometry_info: bool,
}

impl Default for PickFlags {
    fn default() -> Self {
        Self {
            scene_graph_path: true,
            node: true,
            local_to_vworld: true,
            closest_intersection_point: true,
            closest_distance: true,
            closest_geometry_info: true,
            all_geometry_info: false,
        }
    }
}

impl PickFlags {
    /// Every flag, all intersections included.
    pub const ALL: PickFlags = PickFlags {
        scene_graph_path: true,
        node: true,
        local_to_vworld: true,
        closest_intersection_point: true,
        closest_distance: true,
        closest_geometry_info: true,
        all_geometry_info: true,
    };
    /// No flag: a pick then only says which instances were hit.
    pub const NONE: PickFlags = PickFlags {
        scene_graph_path: false,
        node: false,
        local_to_vworld: false,
        closest_intersection_point: false,
        closest_distance: false,
        closest_geometry_info: false,
        all_geometry_info: false,
    };
    /// Java3D `SCENEGRAPHPATH` alone.
    pub const SCENEGRAPHPATH: PickFlags = PickFlags { scene_graph_path: true, ..Self::NONE };
    /// Java3D `NODE` alone.
    pub const NODE: PickFlags = PickFlags { node: true, ..Self::NONE };
    /// Java3D `LOCAL_TO_VWORLD` alone.
    pub const LOCAL_TO_VWORLD: PickFlags = PickFlags { local_to_vworld: true, ..Self::NONE };
    /// Java3D `CLOSEST_INTERSECTION_POINT` alone.
    pub const CLOSEST_INTERSECTION_POINT: PickFlags = PickFlags { closest_intersection_point: true, ..Self::NONE };
    /// Java3D `CLOSEST_DISTANCE` alone.
    pub const CLOSEST_DISTANCE: PickFlags = PickFlags { closest_distance: true, ..Self::NONE };
    /// Java3D `CLOSEST_GEOM_INFO` alone.
    pub const CLOSEST_GEOM_INFO: PickFlags = PickFlags { closest_geometry_info: true, ..Self::NONE };
    /// Java3D `ALL_GEOM_INFO` alone.
    pub const ALL_GEOM_INFO: PickFlags = PickFlags { all_geometry_info: true, ..Self::NONE };

    fn bits(self) -> u8 {
        [
            self.scene_graph_path,
            self.node,
            self.local_to_vworld,
            self.closest_intersection_point,
            self.closest_distance,
            self.closest_geometry_info,
            self.all_geometry_info,
        ]
        .iter()
        .enumerate()
        .fold(0, |b, (k, on)| b | (u8::from(*on) << k))
    }

    fn from_bits(b: u8) -> PickFlags {
        let on = |k: u8| b & (1 << k) != 0;
        PickFlags {
            scene_graph_path: on(0),
            node: on(1),
            local_to_vworld: on(2),
            closest_intersection_point: on(3),
            closest_distance: on(4),
            closest_geometry_info: on(5),
            all_geometry_info: on(6),
        }
    }

    /// Whether every flag of `other` is set here.
    ///
    /// ```
    /// use scenegraph::pick::PickFlags;
    /// let f = PickFlags::NODE | PickFlags::CLOSEST_DISTANCE;
    /// assert!(f.contains(PickFlags::NODE) && !f.contains(PickFlags::SCENEGRAPHPATH));
    /// assert_eq!(f & PickFlags::NODE, PickFlags::NODE);
    /// assert_eq!(PickFlags::ALL - PickFlags::ALL_GEOM_INFO, PickFlags::default());
    /// ```
    pub fn contains(self, other: PickFlags) -> bool {
        self.bits() & other.bits() == other.bits()
    }
}

impl std::ops::BitOr for PickFlags {
    type Output = PickFlags;
    fn bitor(self, rhs: PickFlags) -> PickFlags {
        PickFlags::from_bits(self.bits() | rhs.bits())
    }
}

impl std::ops::BitOrAssign for PickFlags {
    fn bitor_assign(&mut self, rhs: PickFlags) {
        *self = *self | rhs;
    }
}

impl std::ops::BitAnd for PickFlags {
    type Output = PickFlags;
    fn bitand(self, rhs: PickFlags) -> PickFlags {
        PickFlags::from_bits(self.bits() & rhs.bits())
    }
}

impl std::ops::Sub for PickFlags {
    type Output = PickFlags;
    /// The flags of `self` not in `rhs`.
    fn sub(self, rhs: PickFlags) -> PickFlags {
        PickFlags::from_bits(self.bits() & !rhs.bits())
    }
}

/// One intersection with a primitive (Java3D `PickInfo.IntersectionInfo`).
#[derive(Clone, Debug, PartialEq)]
pub struct IntersectionInfo {
    /// Which of the shape's geometries (index in its list).
    pub geometry_index: usize,
    /// The geometry (`None` for a Morph's blended geometry).
    pub geometry: Option<GeometryId>,
    /// The primitive's index in drawing order (triangles as `GeometryArray::for_each_triangle` yields them).
    pub primitive_index: usize,
    /// The primitive's vertex indices (3 for a triangle, 2 for a segment, 1 for a point).
    pub vertex_indices: Vec<u32>,
    /// Barycentric weights of those vertices at the intersection.
    pub weights: Vec<f32>,
    /// The intersection point in world coordinates (f64, as Java3D's `Point3d`).
    pub point: DVec3,
    /// Distance from the pick shape's origin (the start of a ray or segment, the apex of a cone, the centre of
    /// bounds or the pick point), in f64: exact rays and segments compute it in f64 from the local geometry.
    pub distance: f64,
    /// The interpolated normal in world coordinates, if the geometry has normals.
    pub normal: Option<Vec3>,
    /// The interpolated colour, if the geometry has colours.
    pub color: Option<Vec4>,
    /// The interpolated first texture coordinate, if the geometry has one.
    pub tex_coord: Option<Vec3>,
}

/// What a pick found on one instance of a node (Java3D `PickInfo`); fields the flags leave out are `None`.
#[derive(Clone, Debug, PartialEq)]
pub struct PickInfo {
    /// The path to the instance, through its Links.
    pub path: Option<ScenePath>,
    /// The picked node.
    pub node: Option<NodeId>,
    /// The instance's local-to-world transform (f64, as composed).
    pub local_to_vworld: Option<DMat4>,
    /// The closest intersection point, in world coordinates.
    pub closest_point: Option<DVec3>,
    /// The distance to it.
    pub closest_distance: Option<f64>,
    /// The closest intersection, or all of them (sorted by distance) with `all_geometry_info`.
    pub intersections: Vec<IntersectionInfo>,
}

/// Where a pick looks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PickRoot {
    /// Everything live in the universe.
    Universe,
    /// The BranchGroups attached to one locale.
    Locale(LocaleId),
    /// Instances below one BranchGroup (or any group).
    Branch(NodeId),
}

/// How far past its ends (in its own parameter, 0 to 1) a segment's hit may round and still count: a few units of
/// f32 rounding, as Java3D's `[−EPS, 1 + EPS]` on the unnormalised segment.
const SEGMENT_END_TOLERANCE: f32 = 4.0 * f32::EPSILON;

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
    slot_triangles: Vec<[Vec3; 3]>,
}

impl GeometryBvh {
    fn arity(&self) -> usize {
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
fn zero_area(a: Vec3, b: Vec3, c: Vec3) -> bool {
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
    valid: bool,
    /// Candidates whose world box may have moved (a transform above them, their geometry, bounds or weights).
    moved: Vec<u32>,
    root: Option<PickRoot>,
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
    fn note(&mut self, c: &Change) {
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

    /// Brings the moved candidates' transforms and boxes up to date and refits the top-level BVH above them
    /// only. False when that cannot be done in place (a box became empty, or most of the scene moved): walk then.
    fn update_moved(&mut self, u: &VirtualUniverse) -> Result<bool> {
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
        let c = &mut self.instances;
        let mut cands = Vec::new();
        let root = self.root;
        let collision = self.collision;
        if let PickRoot::Branch(b) = root {
            u.node_kind(b)?;
        }
        if let PickRoot::Locale(l) = root {
            u.locale(l)?;
        }
        c.below.clear();
        c.drawn.clear();
        c.empty.clear();
        c.empty_drawn.clear();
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
                c.empty.insert(i.node);
                c.empty_drawn.extend(geometries.iter().copied());
                return;
            }
            // What may move this candidate: every node on its path, its geometries.
            let index = cands.len() as u32;
            path_nodes(u, i.node, i.links, |n| {
                c.below.entry(n).or_default().push(index);
                true
            });
            for g in geometries {
                c.drawn.entry(*g).or_default().push(index);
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
        let same_list = same_structure && c.candidates.len() == cands.len();
        match (&mut c.bvh, same_list) {
            (Some(bvh), true) => bvh.refit(&boxes),
            _ => c.bvh = Some(PrimitiveBvh::build(&boxes)),
        }
        c.candidates = cands;
        c.valid = true;
        c.root = Some(root);
        Ok(())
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
fn path_nodes(u: &VirtualUniverse, node: NodeId, links: &[NodeId], mut visit: impl FnMut(NodeId) -> bool) {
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

/// The smallest axis parameter at which the axis's radius tube may reach the box (conservative), if it may.
fn axis_meets_box(axis: &Axis, lo: Vec3, hi: Vec3) -> Option<f32> {
    let far = if axis.len.is_finite() { axis.len } else { far_param(axis, lo, hi) };
    let grow = axis.radius_at(far.max(0.0));
    let g = Vec3::splat(grow * 1.0001 + 1e-6 * (lo.abs().max(hi.abs()).max_element() + 1.0));
    segment_box(axis.origin, axis.dir, axis.len, lo - g, hi + g)
}

/// The largest axis parameter of the box's corners (how far along the axis it reaches).
fn far_param(axis: &Axis, lo: Vec3, hi: Vec3) -> f32 {
    let c = (lo + hi) * 0.5;
    let e = (hi - lo) * 0.5;
    (c - axis.origin).dot(axis.dir) + e.dot(axis.dir.abs())
}

/// Every primitive hit of one geometry of one instance.
fn narrow_phase(
    shape: &PickShape,
    tolerance: f32,
    world64: &DMat4,
    inverse64: &DMat4,
    g: &GeometryArray,
    bvh: &GeometryBvh,
    all: bool,
) -> Vec<IntersectionInfo> {
    let mut out = Vec::new();
    let (world, inv) = (&world64.as_mat4(), inverse64.as_mat4());
    let d = g.data();
    let n = bvh.arity();
    let mut normal_m: Option<Option<Mat3>> = None;
    let mut push = |prim: usize, weights: Vec<f32>, point: DVec3, distance: f64| {
        let normal_m = *normal_m.get_or_insert_with(|| {
            if d.format().normals { crate::math::transform::normal_matrix(*world) } else { None }
        });
        let idx: Vec<u32> = bvh.prims[prim * n..prim * n + n].to_vec();
        let lerp3 = |f: &dyn Fn(usize) -> Option<Vec4>| -> Option<Vec4> {
            let mut acc = Vec4::ZERO;
            for (k, &i) in idx.iter().enumerate() {
                acc += f(i as usize)? * weights[k];
            }
            Some(acc)
        };
        let normal = lerp3(&|i| d.normal(i).map(|v| v.extend(0.0)))
            .map(|v| normal_m.map_or(v.truncate(), |m: Mat3| m * v.truncate()).normalize_or_zero());
        let color = lerp3(&|i| d.color(i));
        let tex_coord = lerp3(&|i| d.tex_coord(0, i).map(|v| v.extend(0.0))).map(|v| v.truncate());
        out.push(IntersectionInfo {
            geometry_index: 0,
            geometry: None,
            primitive_index: prim,
            vertex_indices: idx,
            weights,
            point,
            distance,
            normal,
            color,
            tex_coord,
        });
    };
    if let Some(axis) = shape.axis(tolerance) {
        if axis.exact && bvh.class == PrimitiveClass::Triangles {
            // Ray or segment against triangles: the watertight test in local space. The shape is moved there in
            // f64 (components within the rounding of that move of zero are zero, so a ray through a border vertex
            // or edge as the graph places it lies on it), then rounded to f32 for the test. A ray's local direction
            // keeps the world's parameter, so t is the world distance. A segment runs from its local start to its
            // local end (unnormalised, as Java3D's), t in [0, 1] with ends inclusive to the rounding of its set-up,
            // so a segment ending or starting exactly on the surface hits it. Hits' distances are recomputed in f64
            // on the local triangle's plane.
            let p = axis.precise;
            let o64 = snap_point(inverse64, p.origin);
            let (dir64, t_min, mut t_max) = match p.end {
                Some(end) => (snap_point(inverse64, end) - o64, -SEGMENT_END_TOLERANCE, 1.0 + SEGMENT_END_TOLERANCE),
                None => (snap_vector(inverse64, p.dir), 0.0, axis.len),
            };
            let (o, dir) = (o64.as_vec3(), dir64.as_vec3());
            let wr = WatertightRay::new(o, dir);
            let slab = SlabRay::new(o, dir);
            // Closest: only the last hit matters (the range shrinks to each), so no list is kept.
            let mut found: Vec<(usize, f32, [f32; 3])> = Vec::new();
            let mut closest: Option<(usize, f32, [f32; 3])> = None;
            let prefetch = |first: usize, count: usize| {
                if let Some(tris) = bvh.slot_triangles.get(first..first + count) {
                    prefetch_slice(tris);
                }
            };
            bvh.bvh.ray(&slab, t_min, &mut t_max, prefetch, |slot, t_max| {
                let [a, b, c] = bvh.slot_triangles[slot];
                if let Some(h) = wr.intersect(a, b, c, t_min, *t_max) {
                    if all {
                        found.push((slot, h.t, h.weights));
                    } else {
                        *t_max = h.t;
                        closest = Some((slot, h.t, h.weights));
                    }
                }
                true
            });
            let slots = bvh.bvh.slot_primitives();
            for (slot, t32, w) in found.into_iter().chain(closest) {
                let [a, b, c] = bvh.slot_triangles[slot].map(|v| v.as_dvec3());
                let n = (b - a).cross(c - a);
                let denom = n.dot(dir64);
                let t = if denom != 0.0 { n.dot(a - o64) / denom } else { t32 as f64 };
                let t = if t.is_finite() { t } else { t32 as f64 };
                let (point, s) = match p.end {
                    Some(end) => {
                        let u = t.clamp(0.0, 1.0);
                        (if u >= 1.0 { end } else { p.origin + (end - p.origin) * u }, u * p.len)
                    }
                    None => {
                        let s = t.max(0.0);
                        (p.origin + p.dir * s, s)
                    }
                };
                push(slots[slot] as usize, w.to_vec(), point, s);
            }
            if all {
                dedupe_crossings(&mut out, d);
            }
            return out;
        }
        // Tubes and cones (and rays against lines and points): world-space tests on the candidates of a local box
        // query, the box grown by a bound of the local radius. The tests run relative to the axis's origin: the
        // geometry is placed in f64 and rounded after the origin is taken off, so they keep their precision far
        // from the world's origin.
        let base = axis.precise.origin;
        let rel = |i: u32| (world64.transform_point3(d.coordinate(i as usize).as_dvec3()) - base).as_vec3();
        let axis_rel = Axis { origin: Vec3::ZERO, ..axis };
        let o = inverse64.transform_point3(base).as_vec3();
        let dir = inverse64.transform_vector3(axis.precise.dir).as_vec3();
        let scale = Mat3::from_mat4(inv).to_cols_array().iter().map(|x| x * x).sum::<f32>().sqrt();
        let cand = bvh.bvh.collect(|lo, hi| {
            let far = if axis.len.is_finite() {
                axis.len
            } else {
                let (wlo, whi) = world_box(world, lo, hi);
                far_param(&axis, wlo, whi)
            };
            let r = axis.radius_at(far.max(0.0)) * scale;
            let g = Vec3::splat(r * 1.0001 + 1e-6 * (lo.abs().max(hi.abs()).max_element() + 1.0));
            segment_box(o, dir, axis.len, lo - g, hi + g).is_some()
        });
        let at = |q: Vec3| base + q.as_dvec3();
        for prim in cand {
            let v = &bvh.prims[prim * n..prim * n + n];
            match bvh.class {
                PrimitiveClass::Triangles => {
                    let tri = [rel(v[0]), rel(v[1]), rel(v[2])];
                    let (s, q, w) = closest_segment_triangle(Vec3::ZERO, axis.dir, axis.len, tri);
                    if (axis_rel.at(s) - q).length() <= axis.radius_at(s) {
                        push(prim, w.to_vec(), at(q), s as f64);
                    }
                }
                PrimitiveClass::Lines => {
                    let (a, b) = (rel(v[0]), rel(v[1]));
                    let (s, t) = closest_segment_segment(Vec3::ZERO, axis.dir, axis.len, a, b - a, 1.0);
                    let q = a + (b - a) * t;
                    if (axis_rel.at(s) - q).length() <= axis.radius_at(s).max(tolerance) {
                        push(prim, vec![1.0 - t, t], at(q), s as f64);
                    }
                }
                PrimitiveClass::Points => {
                    let q = rel(v[0]);
                    let s = q.dot(axis.dir).clamp(0.0, axis.len);
                    if (axis_rel.at(s) - q).length() <= axis.radius_at(s).max(tolerance) {
                        push(prim, vec![1.0], at(q), s as f64);
                    }
                }
            }
        }
        return out;
    }
    // Volumes: a box query in local space, exact tests in world space (a pick point's relative to itself, in f64).
    let Some(q) = shape.volume_box(tolerance) else { return out };
    let (base, vol) = match shape {
        PickShape::Bounds(b) => (DVec3::ZERO, b.clone()),
        PickShape::Point { point } => {
            (*point, Bounds::Sphere(crate::math::bounds::BoundingSphere { center: Vec3::ZERO, radius: tolerance }))
        }
        _ => unreachable!("axis shapes handled above"),
    };
    let rel = |i: u32| (world64.transform_point3(d.coordinate(i as usize).as_dvec3()) - base).as_vec3();
    let at = |q: Vec3| base + q.as_dvec3();
    let center = vol.center();
    let local_q = box_to_local(&q, inverse64);
    let cand = bvh.bvh.collect(|lo, hi| local_q.intersects_box(&BoundingBox { lower: lo, upper: hi }));
    for prim in cand {
        let v = &bvh.prims[prim * n..prim * n + n];
        match bvh.class {
            PrimitiveClass::Triangles => {
                let tri = [rel(v[0]), rel(v[1]), rel(v[2])];
                if volume_meets_triangle(&vol, tri) {
                    let (p, w) = closest_point_triangle(center, tri[0], tri[1], tri[2]);
                    push(prim, w.to_vec(), at(p), (p - center).length() as f64);
                }
            }
            PrimitiveClass::Lines => {
                let (a, b) = (rel(v[0]), rel(v[1]));
                if let Some(t) = volume_meets_segment(&vol, a, b) {
                    let (_, t_closest) = closest_segment_segment(center, Vec3::ZERO, 0.0, a, b - a, 1.0);
                    let t = if vol.contains_point(a + (b - a) * t_closest) { t_closest } else { t };
                    let p = a + (b - a) * t;
                    push(prim, vec![1.0 - t, t], at(p), (p - center).length() as f64);
                }
            }
            PrimitiveClass::Points => {
                let p = rel(v[0]);
                if vol.contains_point(p) {
                    push(prim, vec![1.0], at(p), (p - center).length() as f64);
                }
            }
        }
    }
    out
}

/// A world box carried into local space in f64 (its eight corners), rounded outwards to f32.
fn box_to_local(b: &BoundingBox, inverse64: &DMat4) -> BoundingBox {
    if b.is_empty() {
        return *b;
    }
    let (lo, hi) = (b.lower.as_dvec3(), b.upper.as_dvec3());
    let mut min = DVec3::splat(f64::INFINITY);
    let mut max = DVec3::splat(f64::NEG_INFINITY);
    for k in 0..8 {
        let c = DVec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        );
        let p = inverse64.transform_point3(c);
        min = min.min(p);
        max = max.max(p);
    }
    let pad = (max - min).max(min.abs().max(max.abs())) * 1e-6;
    BoundingBox { lower: (min - pad).as_vec3(), upper: (max + pad).as_vec3() }
}

/// The tie rule: a ray exactly through an edge or a vertex is accepted by every triangle there (so it never slips
/// through a crack, also on a mesh's border), and those reports name the same edge or vertex. A ray meets one edge or
/// vertex at most once, so hits whose non-zero-weight vertices have the same positions are one crossing: keep the
/// first. Positions, not indices, so meshes with split vertices (per-face normals) count once too.
fn dedupe_crossings(hits: &mut Vec<IntersectionInfo>, d: &crate::geometry::vertex_data::VertexData) {
    dedupe_crossings_by(hits, |_, i| d.coordinate(i));
}

/// [`dedupe_crossings`] over hits of several geometries: `coordinate(hit, vertex)` reads the hit's own geometry.
fn dedupe_crossings_by(hits: &mut Vec<IntersectionInfo>, coordinate: impl Fn(&IntersectionInfo, usize) -> Vec3) {
    let mut seen: Vec<Vec<[u32; 3]>> = Vec::new();
    hits.retain(|h| {
        if !h.weights.contains(&0.0) {
            return true;
        }
        let mut key: Vec<[u32; 3]> = h
            .vertex_indices
            .iter()
            .zip(&h.weights)
            .filter(|(_, w)| **w != 0.0)
            .map(|(i, _)| coordinate(h, *i as usize).to_array().map(f32::to_bits))
            .collect();
        key.sort_unstable();
        if seen.contains(&key) {
            false
        } else {
            seen.push(key);
            true
        }
    });
}

/// The rounding bound of moving `p` by `m` in f64, per component (a generous multiple of the unit roundoff).
fn rounding_bound(m: &DMat4, p: DVec3, w: f64) -> DVec3 {
    let a = DMat3::from_mat4(*m);
    let abs = DMat3::from_cols(a.x_axis.abs(), a.y_axis.abs(), a.z_axis.abs());
    (abs * p.abs() + m.w_axis.truncate().abs() * w) * (32.0 * f64::EPSILON)
}

/// `m · p` in f64, with the components that lie within the rounding of that product of zero set to zero.
fn snap_point(m: &DMat4, p: DVec3) -> DVec3 {
    let q = m.transform_point3(p);
    let bound = rounding_bound(m, p, 1.0);
    DVec3::select(q.abs().cmple(bound), DVec3::ZERO, q)
}

/// `m · v` (a direction) in f64, components within its rounding of zero set to zero.
fn snap_vector(m: &DMat4, v: DVec3) -> DVec3 {
    let q = m.transform_vector3(v);
    let bound = rounding_bound(m, v, 0.0);
    DVec3::select(q.abs().cmple(bound), DVec3::ZERO, q)
}

fn world_box(world: &Mat4, lo: Vec3, hi: Vec3) -> (Vec3, Vec3) {
    let b = BoundingBox { lower: lo, upper: hi }.transformed(world);
    (b.lower, b.upper)
}

/// Whether a bounding volume meets a triangle: exact for boxes and spheres, conservative for polytopes (no plane
/// of the polytope has the triangle wholly outside, and the triangle's plane does not have the polytope wholly on
/// one side).
fn volume_meets_triangle(vol: &Bounds, tri: [Vec3; 3]) -> bool {
    match vol {
        Bounds::Box(b) => !b.is_empty() && triangle_box_overlap(tri, b.lower, b.upper),
        Bounds::Sphere(s) => {
            !s.is_empty()
                && (closest_point_triangle(s.center, tri[0], tri[1], tri[2]).0 - s.center).length() <= s.radius
        }
        Bounds::Polytope(p) => {
            if p.is_empty() {
                return false;
            }
            let outside = p.planes().iter().any(|pl| tri.iter().all(|v| pl.truncate().dot(*v) + pl.w > 0.0));
            let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
            let side = |v: &Vec3| n.dot(*v - tri[0]);
            let all_pos = p.vertices().iter().all(|v| side(v) > 0.0);
            let all_neg = p.vertices().iter().all(|v| side(v) < 0.0);
            !outside && !all_pos && !all_neg
        }
    }
}

/// The parameter where a segment enters a bounding volume, if it does.
fn volume_meets_segment(vol: &Bounds, a: Vec3, b: Vec3) -> Option<f32> {
    match vol {
        Bounds::Box(bx) => segment_box(a, b - a, 1.0, bx.lower, bx.upper),
        Bounds::Sphere(s) => {
            let (_, t) = closest_segment_segment(s.center, Vec3::ZERO, 0.0, a, b - a, 1.0);
            ((a + (b - a) * t - s.center).length() <= s.radius).then_some(t)
        }
        Bounds::Polytope(p) => {
            let (mut t0, mut t1) = (0.0f32, 1.0f32);
            let d = b - a;
            for pl in p.planes() {
                let n = pl.truncate();
                let (da, dd) = (n.dot(a) + pl.w, n.dot(d));
                if dd == 0.0 {
                    if da > 0.0 {
                        return None;
                    }
                } else {
                    let t = -da / dd;
                    if dd > 0.0 {
                        t1 = t1.min(t);
                    } else {
                        t0 = t0.max(t);
                    }
                }
                if t0 > t1 {
                    return None;
                }
            }
            Some(t0)
        }
    }
}
