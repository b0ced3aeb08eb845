//! The level-of-detail terrain in the scene graph: a Group whose children are the chunks a view needs, each a
//! detachable BranchGroup holding one Shape3D, kept up to date every frame by a Behavior. Chunks are made when
//! first needed, detached when not (and kept for a while, so moving back is free), and deleted with their geometry
//! past a budget, so memory follows what is in view rather than the map's size.

use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;
use std::sync::Arc;

use glam::{DVec3, Vec3};
use scenegraph::behavior::wakeup::{WakeupCondition, WakeupCriterion};
use scenegraph::{
    Appearance, AppearanceId, Behavior, BehaviorContext, Bounds, Capability, GeometryId, NodeId, ProjectionPolicy,
    SceneGraphError, Texture2D, VirtualUniverse,
};

use super::tree::ChunkTree;
use crate::error::{Result, TerrainError};
use crate::grid::ColorRamp;
use crate::heightmap::HeightMap;

/// Where the chunks' vertex colours come from.
#[derive(Clone, Debug)]
pub enum VertexColors {
    /// A height ramp over the map's height range.
    Ramp(ColorRamp),
    /// One RGB triple a grid vertex, row-major (basin colours, say).
    PerVertex(std::sync::Arc<Vec<f32>>),
}

/// How the terrain chooses its chunks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LodParams {
    /// Cells a side of a chunk (a power of two).
    pub chunk: usize,
    /// The largest height error a chunk may show, in pixels of the viewport (1 by default).
    pub pixel_error: f32,
    /// Chunks kept detached for later beyond those drawn.
    pub cache: usize,
    /// Chunks morph between levels (CDLOD's geomorphing): a chunk just chosen in place of its parent shows the
    /// parent's surface and takes on its own heights as the parent's error, seen from the eye, grows from one to
    /// one and a half times `pixel_error` (CDLOD's morph region, the last third of a level's distance range), in
    /// sixteenths, so that a change of level never pops.
    pub morph: bool,
    /// Normal maps: each chunk carries an object-space normal map of the full grid's vertex normals,
    /// `normal_maps` texels a sample spacing (a chunk sampling every `s` cells is mapped every
    /// `max(1, s / normal_maps)` cells), so that with Phong shading a coarse chunk is lit per pixel as the full
    /// mesh is; 0 for none (the vertex normals alone). 4 by default: 257 × 257 texels at most for 64-cell
    /// chunks. Leaves, whose vertices are the full grid's, have none. (A colour map was tried and dropped: Java3D's
    /// MODULATE tints the specular term, which the full mesh's vertex colours do not, and the detail it adds is
    /// small.)
    pub normal_maps: usize,
}

impl Default for LodParams {
    fn default() -> Self {
        LodParams { chunk: 64, pixel_error: 1.0, cache: 256, morph: true, normal_maps: 4 }
    }
}

/// Morph steps between a chunk's own heights (0) and its parent's surface (`MORPH_STEPS`).
const MORPH_STEPS: u8 = 16;

/// The parent's error seen from the eye, in multiples of the pixel error, past which a chunk shows its own heights.
/// A still view holds the chunks in their morph region part-way between two surfaces, a pixel or so from the full
/// grid's: a narrow region keeps those few (the 513² demo at 1280 × 720: 0.11 % of the pixels more than 8/255 from
/// the full mesh's, against 0.70 % with the region reaching twice the pixel error).
const MORPH_END: f32 = 1.5;

/// What the last update drew and did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LodStats {
    /// Chunks drawn.
    pub chunks: usize,
    /// Their triangles (skirts included).
    pub triangles: usize,
    /// Chunks made so far.
    pub built: usize,
    /// Chunks deleted past the cache budget so far.
    pub evicted: usize,
    /// Chunk heights rewritten for a new morph step so far.
    pub morphed: usize,
}

struct Chunk {
    branch: NodeId,
    geometry: GeometryId,
    /// Its own appearance, holding its normal map (`None`: the terrain's, without one).
    appearance: Option<AppearanceId>,
    /// Its own coordinates (three floats a vertex) and its vertices' heights on its parent's surface (`None`: the
    /// root, or morphing off).
    own: Vec<f32>,
    parent: Option<Vec<f32>>,
    /// The morph step shown (0: its own heights).
    morph: u8,
    triangles: usize,
    attached: bool,
    used: u64,
}

/// A terrain drawn by level of detail (see the module's docs): shared between its Behavior and the application,
/// which tells it the viewport's size.
pub struct TerrainLod {
    /// Shared with whoever else holds the map (a viewer's scene): chunks are cut from it as they are needed.
    map: Arc<HeightMap>,
    tree: ChunkTree,
    colors: VertexColors,
    range: (f32, f32),
    params: LodParams,
    group: NodeId,
    appearance: AppearanceId,
    chunks: HashMap<u32, Chunk>,
    viewport: (u32, u32),
    selected: Vec<u32>,
    stats: LodStats,
    /// The terrain's appearance as the chunks' own appearances last copied it.
    look: Option<Appearance>,
}

impl TerrainLod {
    /// Puts the LOD terrain of `map` (its `tree`) in `u`: returns the shared state, the Group holding the chunks
    /// (in the map's coordinates, as the full mesh) and the Behavior (under the Group, scheduled within
    /// `scheduling`). Nothing is drawn until the Behavior first runs.
    pub fn attach(
        u: &mut VirtualUniverse,
        map: impl Into<Arc<HeightMap>>,
        tree: ChunkTree,
        colors: VertexColors,
        appearance: AppearanceId,
        params: LodParams,
        scheduling: Bounds,
    ) -> Result<(Rc<RefCell<TerrainLod>>, NodeId, NodeId)> {
        let map = map.into();
        if let VertexColors::PerVertex(c) = &colors
            && Some(c.len()) != map.width().checked_mul(map.height()).and_then(|n| n.checked_mul(3))
        {
            return Err(TerrainError::InvalidParameter {
                name: "colors",
                reason: format!("{} colour values for a {}×{} map (3 a vertex)", c.len(), map.width(), map.height()),
            });
        }
        if tree.chunk().checked_mul(params.normal_maps).is_none_or(|side| side > super::tree::MAX_MAP_SIDE) {
            return Err(TerrainError::InvalidParameter {
                name: "normal_maps",
                reason: format!(
                    "{} texels a sample of {}-cell chunks is over {} a side",
                    params.normal_maps,
                    tree.chunk(),
                    super::tree::MAX_MAP_SIDE
                ),
            });
        }
        if !(params.pixel_error.is_finite() && params.pixel_error > 0.0) {
            return Err(TerrainError::InvalidParameter {
                name: "pixel_error",
                reason: format!("{} is not a positive number of pixels", params.pixel_error),
            });
        }
        let group = u.new_group();
        let caps = [Capability::AllowChildrenExtend, Capability::AllowChildrenWrite];
        for c in caps {
            u.set_capability(group, c).map_err(scene)?;
        }
        let range = map.min_max();
        let range = if range.0.is_finite() { range } else { (0.0, 1.0) };
        let lod = Rc::new(RefCell::new(TerrainLod {
            map,
            tree,
            colors,
            range,
            params,
            group,
            appearance,
            chunks: HashMap::new(),
            viewport: (1280, 720),
            selected: Vec::new(),
            stats: LodStats::default(),
            look: None,
        }));
        let behavior = u.new_behavior(Box::new(LodBehavior { lod: lod.clone() }), Some(scheduling)).map_err(scene)?;
        // The last scheduling interval: in each frame it runs after the behaviors that move the view.
        u.set_scheduling_interval(behavior, 9).map_err(scene)?;
        u.add_child(group, behavior).map_err(scene)?;
        Ok((lod, group, behavior))
    }

    /// The viewport the error is measured in, pixels.
    pub fn set_viewport(&mut self, width: u32, height: u32) {
        self.viewport = (width.max(1), height.max(1));
    }

    /// What the last update drew.
    pub fn stats(&self) -> LodStats {
        self.stats
    }

    /// The height map.
    pub fn map(&self) -> &HeightMap {
        &self.map
    }

    /// The chunk tree.
    pub fn tree(&self) -> &ChunkTree {
        &self.tree
    }

    /// The nodes drawn since the last update.
    pub fn selected(&self) -> &[u32] {
        &self.selected
    }

    /// Chooses the chunks for the universe's first view and attaches them (making the missing ones), detaching
    /// the rest; deletes the least recently used detached chunks past the cache budget.
    pub fn update(&mut self, u: &mut VirtualUniverse, frame: u64) -> Result<()> {
        self.follow_appearance(u)?;
        let Some((_, view)) = u.views().next() else { return Ok(()) };
        let view = view.clone();
        let eye_world = match view.view_platform {
            Some(vp) => u.local_to_vworld_f64(vp).map_err(scene)?.transform_point3(DVec3::ZERO),
            None => DVec3::ZERO,
        };
        let to_map = u.local_to_vworld_f64(self.group).map_err(scene)?.inverse();
        let eye = to_map.transform_point3(eye_world);
        let width = self.viewport.0 as f32;
        let half = (view.field_of_view * 0.5).tan().max(1e-6);
        let (eye, pixels_per_radian) = match view.projection_policy {
            ProjectionPolicy::Perspective => (eye.as_vec3(), width / (2.0 * half)),
            // A parallel view sees every chunk at the distance whose perspective would show its width.
            ProjectionPolicy::Parallel => {
                let scale = to_map.transform_vector3(DVec3::X).length() as f32;
                let d = view.parallel_half_width * scale / half;
                (glam::Vec3::new(f32::NAN, f32::NAN, f32::NAN), width / (2.0 * half) / d.max(1e-6))
            }
        };
        let mut selected = std::mem::take(&mut self.selected);
        if eye.is_finite() {
            self.tree.select(eye, pixels_per_radian, self.params.pixel_error, &mut selected);
        } else {
            // Parallel: distance 1 with the scaled pixels.
            self.tree.select_flat(pixels_per_radian, self.params.pixel_error, &mut selected);
        }
        let mut drawn = 0;
        for &id in &selected {
            if !self.chunks.contains_key(&id) {
                let chunk = self.build(u, id, frame)?;
                self.chunks.insert(id, chunk);
            }
            let chunk = self.chunks.get_mut(&id).expect("made above");
            chunk.used = frame;
            // Geomorphing: towards the parent's surface while the parent's own error would still nearly do.
            let step = match (&chunk.parent, self.tree.parent_pixels(id, eye, pixels_per_radian)) {
                (Some(_), Some(e)) => {
                    let k = ((MORPH_END - e / self.params.pixel_error) / (MORPH_END - 1.0)).clamp(0.0, 1.0);
                    (k * MORPH_STEPS as f32).round() as u8
                }
                _ => 0,
            };
            if step != chunk.morph
                && let Some(parent) = &chunk.parent
            {
                let k = step as f32 / MORPH_STEPS as f32;
                let mut coords = chunk.own.clone();
                for (y, target) in coords.iter_mut().skip(1).step_by(3).zip(parent) {
                    *y += (target - *y) * k;
                }
                u.set_coordinates(chunk.geometry, 0, &coords).map_err(scene)?;
                chunk.morph = step;
                self.stats.morphed += 1;
            }
            if !chunk.attached {
                u.add_child(self.group, chunk.branch).map_err(scene)?;
                chunk.attached = true;
            }
            drawn += chunk.triangles;
        }
        let keep: std::collections::HashSet<u32> = selected.iter().copied().collect();
        for (id, chunk) in self.chunks.iter_mut() {
            if chunk.attached && !keep.contains(id) {
                u.detach(chunk.branch).map_err(scene)?;
                chunk.attached = false;
            }
        }
        let detached = self.chunks.len() - selected.len();
        if detached > self.params.cache {
            let mut old: Vec<(u64, u32)> =
                self.chunks.iter().filter(|(_, c)| !c.attached).map(|(id, c)| (c.used, *id)).collect();
            old.sort_unstable();
            for (_, id) in old.into_iter().take(detached - self.params.cache) {
                let c = self.chunks.remove(&id).expect("listed");
                delete(u, c)?;
                self.stats.evicted += 1;
            }
        }
        self.stats.chunks = selected.len();
        self.stats.triangles = drawn;
        self.selected = selected;
        Ok(())
    }

    fn build(&mut self, u: &mut VirtualUniverse, id: u32, frame: u64) -> Result<Chunk> {
        let (lo, hi) = self.range;
        let skirt = self.tree.skirt(id);
        let span = if hi > lo { hi - lo } else { 1.0 };
        let w = self.map.width();
        let color: Box<dyn Fn(usize, usize, f32) -> Vec3> = match &self.colors {
            VertexColors::Ramp(ramp) => Box::new(move |_, _, z| ramp.at((z - lo) / span)),
            VertexColors::PerVertex(c) => {
                Box::new(move |x, y, _| Vec3::from_slice(&c[3 * (y * w + x)..3 * (y * w + x) + 3]))
            }
        };
        // A leaf's vertices are the full grid's already.
        let maps = if self.tree.nodes()[id as usize].step > 1 { self.params.normal_maps } else { 0 };
        let g = self.tree.geometry_mapped(&self.map, id, &*color, lo, skirt, maps)?;
        let appearance = if maps > 0 {
            let normals = self.tree.normal_map(&self.map, id, maps)?;
            let mut a = u.appearance(self.appearance).map_err(scene)?.clone();
            a.normal_map = Some(Arc::new(Texture2D::from_image(normals).map_err(scene)?));
            Some(u.add_appearance(a))
        } else {
            None
        };
        let triangles = g.indices().map_or(0, |i| i.len() / 3);
        let parent = if self.params.morph { self.tree.parent_heights(&self.map, id, lo, &g) } else { None };
        let own =
            if parent.is_some() { g.data().coordinates().map(<[f32]>::to_vec).unwrap_or_default() } else { Vec::new() };
        let parent = parent.filter(|_| own.len() == 3 * g.vertex_count());
        let mut g = g;
        if parent.is_some() {
            g.set_capability(Capability::AllowCoordinateWrite).map_err(scene)?;
        }
        let geometry = u.add_geometry(g);
        let shape = u.new_shape(&[geometry], Some(appearance.unwrap_or(self.appearance))).map_err(scene)?;
        let branch = u.new_branch_group();
        u.set_capability(branch, Capability::AllowDetach).map_err(scene)?;
        u.add_child(branch, shape).map_err(scene)?;
        self.stats.built += 1;
        Ok(Chunk { branch, geometry, appearance, own, parent, morph: 0, triangles, attached: false, used: frame })
    }

    /// Copies a change of the terrain's appearance (a panel switching the shade model, the polygon mode, the
    /// transparency) to the chunks' own appearances, which keep their normal maps.
    fn follow_appearance(&mut self, u: &mut VirtualUniverse) -> Result<()> {
        let base = u.appearance(self.appearance).map_err(scene)?;
        if self.look.as_ref().is_some_and(|l| l.draws_like(base)) {
            return Ok(());
        }
        let base = base.clone();
        for a in self.chunks.values().filter_map(|c| c.appearance) {
            u.update_appearance(a, |own| {
                let normal_map = own.normal_map.take();
                *own = base.clone();
                own.normal_map = normal_map;
            })
            .map_err(scene)?;
        }
        self.look = Some(base);
        Ok(())
    }

    /// Deletes every chunk and its geometry (before the terrain is replaced).
    pub fn remove(&mut self, u: &mut VirtualUniverse) -> Result<()> {
        for (_, c) in self.chunks.drain() {
            delete(u, c)?;
        }
        self.selected.clear();
        Ok(())
    }
}

/// Deletes a chunk's nodes, geometry and own appearance.
fn delete(u: &mut VirtualUniverse, c: Chunk) -> Result<()> {
    u.delete_subgraph(c.branch).map_err(scene)?;
    u.remove_geometry(c.geometry).map_err(scene)?;
    if let Some(a) = c.appearance {
        u.remove_appearance(a).map_err(scene)?;
    }
    Ok(())
}

fn scene(e: SceneGraphError) -> TerrainError {
    TerrainError::InvalidParameter { name: "scene", reason: e.to_string() }
}

/// Updates the chunks every frame.
struct LodBehavior {
    lod: Rc<RefCell<TerrainLod>>,
}

impl Behavior for LodBehavior {
    fn initialize(&mut self, ctx: &mut BehaviorContext<'_>) -> Option<WakeupCondition> {
        let r = self.lod.borrow_mut().update(ctx.universe, ctx.frame);
        ctx.check(r.map_err(|e| SceneGraphError::InvalidParameter { name: "terrain LOD", reason: e.to_string() }));
        Some(WakeupCriterion::ElapsedFrames(0).into())
    }

    fn process_stimulus(&mut self, ctx: &mut BehaviorContext<'_>, _: &[WakeupCriterion]) -> Option<WakeupCondition> {
        let r = self.lod.borrow_mut().update(ctx.universe, ctx.frame);
        ctx.check(r.map_err(|e| SceneGraphError::InvalidParameter { name: "terrain LOD", reason: e.to_string() }));
        Some(WakeupCriterion::ElapsedFrames(0).into())
    }
}
