//! The universe: an arena of nodes, geometries and appearances addressed by generational handles, the parent/child
//! and Link edges with their invariants, live and compiled state, and the cached world transforms and bounds.

mod blend;
mod components;
mod edges;
pub mod feed;
mod invariants;
mod live;
mod setters;
mod update;

use glam::{DMat4, DVec3, Mat4};

pub use crate::capability::{Capabilities, Capability};
pub use crate::handles::{AppearanceId, GeometryId, LocaleId, NodeId, ViewId};
use crate::handles::{Arena, SecondaryArena};
pub use feed::{Change, ChangeCursor, Changes, FEED_CAPACITY};

use crate::appearance::Appearance;
use crate::error::{Result, SceneGraphError};
use crate::geometry::array::GeometryArray;
use crate::math::bounds::{BoundingBox, Bounds};
use crate::math::transform::Transform3D;
use crate::node::{
    Background, Fog, Light, Morph, NodeKind, Shape3D, SharedData, View, ViewPlatform, WhichChild, morph::check_weights,
};

/// One node in the arena.
#[derive(Clone, Debug)]
pub(crate) struct Node {
    pub(crate) kind: NodeKind,
    pub(crate) parent: Option<NodeId>,
    /// The locale a root BranchGroup is attached to.
    pub(crate) locale: Option<LocaleId>,
    pub(crate) children: Vec<NodeId>,
    pub(crate) capabilities: Capabilities,
    pub(crate) pickable: bool,
    pub(crate) collidable: bool,
    pub(crate) live: bool,
    pub(crate) compiled: bool,
    /// The nearest TransformGroup above (Java3D's `parentTransformLink`); `None`: the root's frame.
    pub(crate) frame: Option<NodeId>,
    pub(crate) auto_bounds: bool,
    pub(crate) user_bounds: Option<Box<Bounds>>,
    /// Auto-computed bounds in the node's local (parent) frame, valid while `bounds_dirty` is false.
    pub(crate) bounds: BoundingBox,
    pub(crate) bounds_dirty: bool,
}

impl Node {
    fn new(kind: NodeKind) -> Self {
        Self {
            kind,
            parent: None,
            locale: None,
            children: Vec::new(),
            capabilities: Capabilities::default(),
            pickable: true,
            collidable: true,
            live: false,
            compiled: false,
            frame: None,
            auto_bounds: true,
            user_bounds: None,
            bounds: BoundingBox::EMPTY,
            bounds_dirty: true,
        }
    }

    pub(crate) fn live_or_compiled(&self) -> bool {
        self.live || self.compiled
    }
}

/// The cached frame of a TransformGroup: its transform and the local-to-root transform of its children.
#[derive(Clone, Debug)]
pub(crate) struct Frame {
    pub(crate) local: DMat4,
    pub(crate) child_world: DMat4,
    /// This TransformGroup's own frame (nearest TransformGroup above it).
    pub(crate) parent: Option<NodeId>,
    /// TransformGroups whose nearest TransformGroup above is this one (Java3D's `childTransformLinks`).
    pub(crate) children: Vec<NodeId>,
    pub(crate) dirty: bool,
    /// `change_version` when the transform was last set (for transform-change wakeups).
    pub(crate) stamp: u64,
}

/// Java3D `Locale`: a high-resolution origin and the BranchGroups attached there.
#[derive(Clone, Debug, Default)]
pub struct Locale {
    /// Origin in the virtual universe (f64, as Java3D's `HiResCoord` serves).
    pub origin: DVec3,
    pub(crate) branch_graphs: Vec<NodeId>,
}

impl Locale {
    /// The BranchGroups attached (live), in attach order.
    pub fn branch_graphs(&self) -> &[NodeId] {
        &self.branch_graphs
    }
}

/// Java3D `VirtualUniverse`: owns every node, geometry, appearance, locale and view.
///
/// Nodes are created here (not live), assembled into subgraphs, and go live when their BranchGroup is attached to a
/// locale. Handles are generational: a handle to a deleted object is refused with
/// [`SceneGraphError::StaleHandle`], never another object.
///
/// ```
/// use scenegraph::*;
/// use glam::Vec3;
///
/// let mut u = VirtualUniverse::new();
/// let root = u.new_branch_group();
/// let tg = u.new_transform_group(Transform3D::rot_y(0.5));
/// u.set_capability(tg, Capability::AllowTransformWrite).unwrap();
/// let cube = u.add_geometry(color_cube(0.4));
/// let shape = u.new_shape(&[cube], None).unwrap();
/// u.add_child(tg, shape).unwrap();
/// u.add_child(root, tg).unwrap();
/// u.add_branch_graph(u.default_locale(), root).unwrap();
/// assert!(u.is_live(shape).unwrap());
/// // Live: the transform may change because its capability was set; the children may not.
/// u.set_transform(tg, Transform3D::rot_x(0.2)).unwrap();
/// let other = u.new_group();
/// assert!(u.add_child(tg, other).is_err());
/// ```
#[derive(Debug)]
pub struct VirtualUniverse {
    pub(crate) nodes: Arena<NodeId, Node>,
    pub(crate) frames: SecondaryArena<NodeId, Frame>,
    pub(crate) dirty_frames: Vec<NodeId>,
    pub(crate) dirty_bounds: Vec<NodeId>,
    pub(crate) geometries: Arena<GeometryId, GeometryArray>,
    pub(crate) geometry_users: SecondaryArena<GeometryId, Vec<NodeId>>,
    pub(crate) appearances: Arena<AppearanceId, Appearance>,
    pub(crate) appearance_users: SecondaryArena<AppearanceId, Vec<NodeId>>,
    pub(crate) locales: Arena<LocaleId, Locale>,
    pub(crate) views: Arena<ViewId, View>,
    default_locale: LocaleId,
    /// Bumped when what the traversal meets changes (edges, Links, Switch selections, pickable flags, geometry lists).
    pub(crate) structure_version: u64,
    /// Bumped when a transform, bounds or geometry changes.
    pub(crate) change_version: u64,
    /// Bumped when a geometry, an appearance or a node is removed (caches keyed by handles drop theirs).
    pub(crate) removal_version: u64,
    /// What changed, for the caches that follow the graph (see [`feed`](self::feed)).
    pub(crate) feed: feed::ChangeFeed,
    /// Behavior code, armed wakeups and the clock.
    pub(crate) behaviors: crate::behavior::scheduler::Behaviors,
    /// Distinguishes universes, so caches keyed by handles (a renderer's, a pick tool's) never mix two of them.
    id: u64,
}

static NEXT_UNIVERSE_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

impl Default for VirtualUniverse {
    fn default() -> Self {
        Self::new()
    }
}

impl VirtualUniverse {
    /// A universe with one locale at the origin.
    pub fn new() -> Self {
        let id = NEXT_UNIVERSE_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let mut locales = Arena::new(id);
        let default_locale = locales.insert(Locale::default());
        Self {
            nodes: Arena::new(id),
            frames: SecondaryArena::new(id),
            dirty_frames: Vec::new(),
            dirty_bounds: Vec::new(),
            geometries: Arena::new(id),
            geometry_users: SecondaryArena::new(id),
            appearances: Arena::new(id),
            appearance_users: SecondaryArena::new(id),
            locales,
            views: Arena::new(id),
            default_locale,
            structure_version: 0,
            change_version: 0,
            removal_version: 0,
            feed: Default::default(),
            behaviors: Default::default(),
            id,
        }
    }

    /// A number unique to this universe in the process. Every handle carries it, so a handle of another universe
    /// is refused (`StaleHandle`); caches shared between universes may still key (or reset) by it.
    pub fn id(&self) -> u64 {
        self.id
    }

    /// The locale made with the universe.
    pub fn default_locale(&self) -> LocaleId {
        self.default_locale
    }

    /// Adds a locale at a high-resolution origin.
    pub fn add_locale(&mut self, origin: DVec3) -> Result<LocaleId> {
        // World transforms are f32: the origin must be one too.
        if !origin.is_finite() || !origin.as_vec3().is_finite() {
            return Err(SceneGraphError::NonFinite { what: "locale origin" });
        }
        Ok(self.locales.insert(Locale { origin, branch_graphs: Vec::new() }))
    }

    /// A locale.
    pub fn locale(&self, id: LocaleId) -> Result<&Locale> {
        self.locales.get(id).ok_or(SceneGraphError::StaleHandle { kind: "locale" })
    }

    /// Every locale.
    pub fn locales(&self) -> impl Iterator<Item = (LocaleId, &Locale)> {
        self.locales.iter()
    }

    /// A counter bumped whenever the set of instances a traversal meets may have changed (children, Links, Switch
    /// selections, pickable and collidable flags, a shape's geometry list). Caches such as picking's top-level BVH
    /// rebuild when it moves.
    pub fn structure_version(&self) -> u64 {
        self.structure_version
    }

    /// A counter bumped whenever a geometry, an appearance or a node is removed: caches keyed by handles (a
    /// renderer's meshes, a pick tool's BVHs) drop the entries of what is gone when it moves.
    pub fn removal_version(&self) -> u64 {
        self.removal_version
    }

    /// A counter bumped whenever transforms, bounds or geometry change; caches refit when it moves.
    pub fn change_version(&self) -> u64 {
        self.change_version
    }

    /// The number of nodes in the arena.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    pub(crate) fn node(&self, id: NodeId) -> Result<&Node> {
        self.nodes.get(id).ok_or(SceneGraphError::StaleHandle { kind: "node" })
    }

    pub(crate) fn node_mut(&mut self, id: NodeId) -> Result<&mut Node> {
        self.nodes.get_mut(id).ok_or(SceneGraphError::StaleHandle { kind: "node" })
    }

    /// Whether the handle still addresses a node.
    pub fn contains(&self, id: NodeId) -> bool {
        self.nodes.contains_key(id)
    }

    // ---- creation -------------------------------------------------------------------------------------------------

    pub(crate) fn insert_node(&mut self, kind: NodeKind) -> NodeId {
        self.insert(kind)
    }

    fn insert(&mut self, kind: NodeKind) -> NodeId {
        let is_tg = matches!(kind, NodeKind::TransformGroup(_));
        let local = match &kind {
            NodeKind::TransformGroup(t) => t.matrix_f64(),
            _ => DMat4::IDENTITY,
        };
        let id = self.nodes.insert(Node::new(kind));
        // A new node is a root with bounds still to compute.
        self.dirty_bounds.push(id);
        if is_tg {
            self.frames.insert(
                id,
                Frame { local, child_world: local, parent: None, children: Vec::new(), dirty: false, stamp: 0 },
            );
        }
        id
    }

    /// A new Group.
    pub fn new_group(&mut self) -> NodeId {
        self.insert(NodeKind::Group)
    }

    /// A new BranchGroup.
    pub fn new_branch_group(&mut self) -> NodeId {
        self.insert(NodeKind::BranchGroup)
    }

    /// A new TransformGroup. Java3D's transforms are affine and stored transforms are finite: a projective or
    /// non-finite one (a NaN angle, an overflowed product) is replaced by the identity here;
    /// [`try_new_transform_group`](Self::try_new_transform_group) refuses it instead.
    pub fn new_transform_group(&mut self, t: Transform3D) -> NodeId {
        let t = if t.is_affine() && t.is_finite() { t } else { Transform3D::IDENTITY };
        self.insert(NodeKind::TransformGroup(t))
    }

    /// A new TransformGroup, refusing a non-finite ([`SceneGraphError::NonFinite`]) or non-affine transform
    /// (Java3D `BadTransformException`).
    pub fn try_new_transform_group(&mut self, t: Transform3D) -> Result<NodeId> {
        if !t.is_finite() {
            return Err(SceneGraphError::NonFinite { what: "transform" });
        }
        if !t.is_affine() {
            return Err(SceneGraphError::NotAffine);
        }
        Ok(self.insert(NodeKind::TransformGroup(t)))
    }

    /// A new Switch.
    pub fn new_switch(&mut self, which: WhichChild) -> NodeId {
        self.insert(NodeKind::Switch(which))
    }

    /// A new OrderedGroup drawing its children in index order.
    pub fn new_ordered_group(&mut self) -> NodeId {
        self.insert(NodeKind::OrderedGroup(None))
    }

    /// A new SharedGroup.
    pub fn new_shared_group(&mut self) -> NodeId {
        self.insert(NodeKind::SharedGroup(SharedData::default()))
    }

    /// A new Link to `shared` (a SharedGroup) or to nothing.
    pub fn new_link(&mut self, shared: Option<NodeId>) -> Result<NodeId> {
        if let Some(sg) = shared {
            self.expect_shared(sg)?;
        }
        let id = self.insert(NodeKind::Link(shared));
        if let Some(sg) = shared {
            self.shared_data_mut(sg)?.links.push(id);
        }
        Ok(id)
    }

    /// A new Shape3D of the given geometries (all points, all lines or all triangle kinds) and appearance.
    pub fn new_shape(&mut self, geometries: &[GeometryId], appearance: Option<AppearanceId>) -> Result<NodeId> {
        self.check_geometry_list(geometries, false)?;
        if let Some(a) = appearance {
            self.appearance(a)?.validate()?;
        }
        let id = self.insert(NodeKind::Shape3D(Shape3D { geometries: geometries.to_vec(), appearance }));
        self.register_users(id, geometries, appearance);
        Ok(id)
    }

    /// A new Morph of geometries of one kind, format and vertex count, blended by `weights` (summing to 1).
    pub fn new_morph(
        &mut self,
        geometries: &[GeometryId],
        weights: &[f32],
        appearance: Option<AppearanceId>,
    ) -> Result<NodeId> {
        self.check_geometry_list(geometries, true)?;
        check_weights(weights, geometries.len())?;
        if let Some(a) = appearance {
            self.appearance(a)?.validate()?;
        }
        let morph = Morph { geometries: geometries.to_vec(), weights: weights.to_vec(), appearance };
        let id = self.insert(NodeKind::Morph(morph));
        self.register_users(id, geometries, appearance);
        Ok(id)
    }

    /// A new light.
    pub fn new_light(&mut self, light: Light) -> Result<NodeId> {
        light.validate()?;
        self.check_scope(&light.scope)?;
        Ok(self.insert(NodeKind::Light(light)))
    }

    /// A new Background.
    pub fn new_background(&mut self, background: Background) -> Result<NodeId> {
        if !background.color.is_finite() {
            return Err(SceneGraphError::NonFinite { what: "background colour" });
        }
        Ok(self.insert(NodeKind::Background(background)))
    }

    /// A new Fog.
    pub fn new_fog(&mut self, fog: Fog) -> Result<NodeId> {
        fog.validate()?;
        self.check_scope(&fog.scope)?;
        Ok(self.insert(NodeKind::Fog(fog)))
    }

    /// A new ViewPlatform.
    pub fn new_view_platform(&mut self, vp: ViewPlatform) -> Result<NodeId> {
        if !(vp.activation_radius.is_finite() && vp.activation_radius >= 0.0) {
            return Err(SceneGraphError::InvalidParameter {
                name: "activation_radius",
                reason: format!("{} is not a finite non-negative radius", vp.activation_radius),
            });
        }
        Ok(self.insert(NodeKind::ViewPlatform(vp)))
    }

    // ---- views ----------------------------------------------------------------------------------------------------

    /// Adds a view; its platform, if any, must be a ViewPlatform node.
    pub fn add_view(&mut self, view: View) -> Result<ViewId> {
        view.validate()?;
        if let Some(vp) = view.view_platform {
            self.expect_kind(vp, "ViewPlatform", |k| matches!(k, NodeKind::ViewPlatform(_)))?;
        }
        Ok(self.views.insert(view))
    }

    /// A view.
    pub fn view(&self, id: ViewId) -> Result<&View> {
        self.views.get(id).ok_or(SceneGraphError::StaleHandle { kind: "view" })
    }

    /// Replaces a view's parameters.
    pub fn set_view(&mut self, id: ViewId, view: View) -> Result<()> {
        view.validate()?;
        if let Some(vp) = view.view_platform {
            self.expect_kind(vp, "ViewPlatform", |k| matches!(k, NodeKind::ViewPlatform(_)))?;
        }
        *self.views.get_mut(id).ok_or(SceneGraphError::StaleHandle { kind: "view" })? = view;
        Ok(())
    }

    /// Removes a view (its platform node stays).
    pub fn remove_view(&mut self, id: ViewId) -> Result<View> {
        self.views.remove(id).ok_or(SceneGraphError::StaleHandle { kind: "view" })
    }

    /// Every view.
    pub fn views(&self) -> impl Iterator<Item = (ViewId, &View)> {
        self.views.iter()
    }

    /// The world-to-eye matrix of a view: the inverse of its platform's local-to-world transform. A view without a
    /// platform looks from the origin down −z.
    pub fn view_matrix(&self, id: ViewId) -> Result<Mat4> {
        self.view_matrix_f64(id).map(|m| m.as_mat4())
    }

    /// [`view_matrix`](Self::view_matrix) in double precision: with the f64 world transforms, a renderer can draw
    /// relative to the eye (camera-relative rendering) so that scenes far from the origin do not jitter in f32.
    pub fn view_matrix_f64(&self, id: ViewId) -> Result<DMat4> {
        let view = self.view(id)?;
        match view.view_platform {
            None => Ok(DMat4::IDENTITY),
            Some(vp) => {
                let m = self.local_to_vworld_f64(vp)?;
                Transform3D::from_dmat4(m)?.invert().map(|t| t.matrix_f64())
            }
        }
    }

    // ---- reading --------------------------------------------------------------------------------------------------

    /// What a node is, with its data.
    pub fn node_kind(&self, id: NodeId) -> Result<&NodeKind> {
        Ok(&self.node(id)?.kind)
    }

    /// A node's parent (`None` for a root or a SharedGroup).
    pub fn parent(&self, id: NodeId) -> Result<Option<NodeId>> {
        Ok(self.node(id)?.parent)
    }

    /// A group's children in index order (empty for leaves).
    pub fn children(&self, id: NodeId) -> Result<&[NodeId]> {
        Ok(&self.node(id)?.children)
    }

    /// Whether the node is live (part of a graph attached to a locale, directly or through Links).
    pub fn is_live(&self, id: NodeId) -> Result<bool> {
        Ok(self.node(id)?.live)
    }

    /// Whether the node belongs to a compiled BranchGroup.
    pub fn is_compiled(&self, id: NodeId) -> Result<bool> {
        Ok(self.node(id)?.compiled)
    }

    /// Whether a capability bit is set.
    pub fn capability(&self, id: NodeId, c: Capability) -> Result<bool> {
        Ok(self.node(id)?.capabilities.contains(c))
    }

    /// Whether the node (and so its subgraph) can be picked.
    pub fn is_pickable(&self, id: NodeId) -> Result<bool> {
        Ok(self.node(id)?.pickable)
    }

    /// Whether the node (and so its subgraph) takes part in collision detection.
    pub fn is_collidable(&self, id: NodeId) -> Result<bool> {
        Ok(self.node(id)?.collidable)
    }

    /// The locale a root BranchGroup is attached to.
    pub fn attached_locale(&self, id: NodeId) -> Result<Option<LocaleId>> {
        Ok(self.node(id)?.locale)
    }

    /// The root of the tree holding `id` (following parents, not Links): a BranchGroup, a SharedGroup, or any
    /// node with no parent.
    pub fn root_of(&self, id: NodeId) -> Result<NodeId> {
        let mut cur = id;
        let mut node = self.node(id)?;
        while let Some(p) = node.parent {
            cur = p;
            node = &self.nodes[p];
        }
        Ok(cur)
    }

    /// A TransformGroup's transform.
    pub fn transform(&self, id: NodeId) -> Result<Transform3D> {
        match &self.node(id)?.kind {
            NodeKind::TransformGroup(t) => Ok(*t),
            other => Err(SceneGraphError::WrongNodeKind { expected: "TransformGroup", found: other.name() }),
        }
    }

    /// The Links referencing a SharedGroup.
    pub fn links_of(&self, shared: NodeId) -> Result<&[NodeId]> {
        match &self.node(shared)?.kind {
            NodeKind::SharedGroup(d) => Ok(&d.links),
            other => Err(SceneGraphError::WrongNodeKind { expected: "SharedGroup", found: other.name() }),
        }
    }

    // ---- helpers --------------------------------------------------------------------------------------------------

    pub(crate) fn expect_kind(
        &self,
        id: NodeId,
        expected: &'static str,
        ok: impl Fn(&NodeKind) -> bool,
    ) -> Result<&Node> {
        let n = self.node(id)?;
        if ok(&n.kind) { Ok(n) } else { Err(SceneGraphError::WrongNodeKind { expected, found: n.kind.name() }) }
    }

    pub(crate) fn expect_shared(&self, id: NodeId) -> Result<&Node> {
        self.expect_kind(id, "SharedGroup", |k| matches!(k, NodeKind::SharedGroup(_)))
    }

    pub(crate) fn shared_data_mut(&mut self, id: NodeId) -> Result<&mut SharedData> {
        match &mut self.node_mut(id)?.kind {
            NodeKind::SharedGroup(d) => Ok(d),
            other => Err(SceneGraphError::WrongNodeKind { expected: "SharedGroup", found: other.name() }),
        }
    }

    fn check_scope(&self, scope: &[NodeId]) -> Result<()> {
        for &g in scope {
            if !self.node(g)?.kind.is_group() {
                return Err(SceneGraphError::WrongNodeKind {
                    expected: "Group (in a scope)",
                    found: self.node(g)?.kind.name(),
                });
            }
        }
        Ok(())
    }

    /// Every geometry exists and they are of one primitive class (and, for a Morph, one format, kind and count).
    pub(crate) fn check_geometry_list(&self, geometries: &[GeometryId], morph: bool) -> Result<()> {
        let mut first: Option<&GeometryArray> = None;
        for &g in geometries {
            let geom = self.geometry(g)?;
            if let Some(f) = first {
                if f.primitive().class() != geom.primitive().class() {
                    return Err(SceneGraphError::GeometryMismatch(
                        "a shape's geometries must all be points, all lines or all triangles".into(),
                    ));
                }
                if morph
                    && (f.format() != geom.format()
                        || f.vertex_count() != geom.vertex_count()
                        || f.primitive() != geom.primitive()
                        || f.indices() != geom.indices())
                {
                    return Err(SceneGraphError::GeometryMismatch(
                        "a Morph's geometries must share kind, format, vertex count and indices".into(),
                    ));
                }
            } else {
                first = Some(geom);
            }
        }
        if morph && geometries.is_empty() {
            return Err(SceneGraphError::GeometryMismatch("a Morph needs at least one geometry".into()));
        }
        Ok(())
    }
}
