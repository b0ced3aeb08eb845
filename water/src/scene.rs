//! The simulation in a scene graph, as the thesis built it (§2.2): the drops' positions are the by-reference
//! coordinate array of one `PointArray`, drawn as world-sized sprites (box, sphere or billboard) by one Shape3D,
//! and a Behavior woken every frame steps the simulation through `update_geometry` — the array is written in place
//! and the changed range recorded, with no other copy of the positions.
//!
//! Coloured by phase ([`WaterLook::color_by_phase`]), the PointArray also holds a by-reference RGB colour per drop
//! (the core's colours are f32: 12 bytes a drop in memory), written in the same update as the positions over the
//! same range; the renderer packs them to 4 bytes a drop on upload.
//!
//! The Behavior runs a fixed-step accumulator on the universe clock (`tick(time_ms)`): the same ticks give the same
//! frames, windowed or headless. At most [`WaterControls::max_substeps`] steps run a frame; a larger backlog is
//! dropped and counted.
//!
//! ```
//! use scenegraph::*;
//! use water::scene::{WaterScene, WaterLook};
//! use water::*;
//!
//! let map = terrain::HeightMap::flat(33, 33, 0.0)?;
//! let mut sim = Simulation::new(&map, WaterParams { capacity: 2000, ..WaterParams::default() })?;
//! sim.add_emitter(Emitter::Rain(RainEmitter::default()))?;
//! let mut u = VirtualUniverse::new();
//! let root = u.new_branch_group();
//! let water = WaterScene::build(&mut u, sim, &WaterLook::default())?;
//! u.add_child(root, water.branch)?;
//! let vp = u.new_view_platform(ViewPlatform::default())?;
//! u.add_child(root, vp)?;
//! u.add_branch_graph(u.default_locale(), root)?;
//! for frame in 0..=60 {
//!     u.tick(frame * 1000 / 60, &[])?;
//! }
//! let run = water.run.borrow();
//! assert!(run.steps >= 59, "a second of 1/60 s steps: {}", run.steps);
//! assert_eq!(run.sim.balance().emitted.drops as f64, (1000.0 * run.sim.time()).floor(), "1000 drops/s");
//! assert_eq!(u.geometry(water.geometry)?.valid_count(), run.sim.live());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::cell::RefCell;
use std::ops::Range;
use std::rc::Rc;
use std::sync::Arc;

use glam::Vec3;
use scenegraph::behavior::{Behavior, BehaviorContext, WakeupCondition, WakeupCriterion};
use scenegraph::*;

use crate::drops::Phase;
use crate::error::{Result, WaterError, check_range};
use crate::lake_mesh::LakeMesh;
use crate::sim::Simulation;

/// The default colours of the phases, indexed by [`Phase`]: air blue-white, ground deep blue, resting orange.
pub const PHASE_COLORS: [Vec3; 3] =
    [Vec3::new(0.85, 0.95, 1.0), Vec3::new(0.1, 0.3, 0.95), Vec3::new(0.95, 0.45, 0.15)];

/// How the drops look.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaterLook {
    /// The mesh drawn per drop.
    pub shape: SpriteShape,
    /// Its size in the map's units (box edge, sphere diameter, billboard side): a one-quantum drop's, with
    /// `size_by_volume`.
    pub size: f32,
    /// Diffuse colour.
    pub color: Vec3,
    /// Texture the drops with the thesis's transparent rounded water image (MODULATE, alpha-tested).
    pub textured: bool,
    /// Colour each drop by its [`Phase`] from `phase_colors` (a per-drop colour array) instead of `color`.
    pub color_by_phase: bool,
    /// RGB colours (0..1) of the phases air, ground and resting.
    pub phase_colors: [Vec3; 3],
    /// Draw each drop at `size × ∛q`, `q` its quanta, so the drawn volume follows the water: a drop that merged
    /// with an equal one is drawn ∛2 larger (the radius law `D = ∛(D_a³ + D_b³)`), a splash's children and a drop
    /// soaking away smaller. Off: every drop at `size`. (The scale per drop is a generic vertex attribute of
    /// the PointArray, [`PointSprite::scale_attr`], written with the positions: 4 bytes a changed drop.)
    pub size_by_volume: bool,
}

impl Default for WaterLook {
    fn default() -> Self {
        WaterLook {
            shape: SpriteShape::Billboard,
            size: 1.5,
            color: Vec3::new(0.55, 0.72, 1.0),
            textured: true,
            color_by_phase: false,
            phase_colors: PHASE_COLORS,
            size_by_volume: true,
        }
    }
}

/// What the application controls while the water runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaterControls {
    /// The fixed simulation step, s.
    pub dt: f32,
    /// At most this many steps per frame; more backlog is dropped.
    pub max_substeps: u32,
    /// Simulated seconds per clock second (0.1 to 10).
    pub time_scale: f32,
    /// Paused: the clock runs, the water does not.
    pub paused: bool,
    /// Run exactly one step on the next frame (while paused too).
    pub single_step: bool,
}

impl Default for WaterControls {
    fn default() -> Self {
        WaterControls { dt: 1.0 / 60.0, max_substeps: 4, time_scale: 1.0, paused: false, single_step: false }
    }
}

/// The running simulation, shared by the Behavior and the application.
#[derive(Debug)]
pub struct WaterRun {
    /// The simulation.
    pub sim: Simulation,
    /// The controls.
    pub controls: WaterControls,
    /// Steps run.
    pub steps: u64,
    /// Steps dropped from the backlog (frames slower than `max_substeps × dt`).
    pub dropped_steps: u64,
    /// Wall time of the last frame's steps, ms.
    pub last_step_ms: f64,
    /// The last error a step reported (the behavior also reports it to the tick).
    pub last_error: Option<String>,
    accumulator: f64,
    last_ms: Option<i64>,
    lakes: Option<LakeSurfaces>,
    /// The phase colours written with the positions, while colouring by phase.
    palette: Option<[Vec3; 3]>,
    /// Whether the drops' scales are written with the positions (drawing by volume).
    sized: bool,
}

/// The vertices of the lakes' first array (it doubles, at least, when the lakes need more).
const LAKE_START: usize = 3 * 1024;

/// The lakes' surfaces in the scene: the layout of their triangles, their shape and the geometry holding them.
#[derive(Debug)]
struct LakeSurfaces {
    mesh: LakeMesh,
    shape: NodeId,
    geometry: GeometryId,
    epoch: u64,
}

/// The water's nodes in a universe.
#[derive(Clone, Debug)]
pub struct WaterScene {
    /// The BranchGroup holding the drops' shape and the behavior (detachable).
    pub branch: NodeId,
    /// The Shape3D drawing the drops.
    pub shape: NodeId,
    /// The by-reference PointArray of drop positions (and, with [`Self::phase_colors`], colours).
    pub geometry: GeometryId,
    /// Whether the PointArray holds a colour per drop (colouring by phase can be switched on live).
    pub phase_colors: bool,
    /// The drops' appearance (its point sprite and material may change while live).
    pub appearance: AppearanceId,
    /// The stepping Behavior.
    pub behavior: NodeId,
    /// The Shape3D drawing the lakes' surfaces (with lakes on and a map that can hold any) and its appearance;
    /// its by-reference TriangleArray is [`WaterScene::lake_geometry`] (replaced by a longer one as lakes grow).
    pub lakes: Option<(NodeId, AppearanceId)>,
    /// The simulation and its controls.
    pub run: Rc<RefCell<WaterRun>>,
}

impl WaterScene {
    /// Builds the drops' geometry, shape, appearance and behavior for `sim` under a new detachable BranchGroup
    /// (not yet attached). The shape is not pickable. The geometry holds colours when `look.color_by_phase`.
    pub fn build(u: &mut VirtualUniverse, sim: Simulation, look: &WaterLook) -> Result<WaterScene> {
        Self::build_inner(u, sim, look, look.color_by_phase)
    }

    /// [`build`](Self::build) with the colour array whatever the look, so that [`set_look`](Self::set_look) can
    /// switch colouring by phase on and off live (12 bytes a drop of capacity more).
    pub fn build_with_phase_colors(u: &mut VirtualUniverse, sim: Simulation, look: &WaterLook) -> Result<WaterScene> {
        Self::build_inner(u, sim, look, true)
    }

    fn build_inner(u: &mut VirtualUniverse, sim: Simulation, look: &WaterLook, colors: bool) -> Result<WaterScene> {
        let positions = sim.new_positions();
        let mut builder = GeometryBuilder::new(Primitive::Points).coordinates(positions);
        if colors {
            builder = builder.colors3(vec![0.0; 3 * sim.params().capacity]);
        }
        // Vertex attribute 0: each drop's drawn scale (see `WaterLook::size_by_volume`).
        builder = builder.vertex_attr(1, vec![1.0; sim.params().capacity]);
        let mut g = builder.by_reference().build()?;
        g.set_capability(Capability::AllowRefDataWrite)?;
        g.set_capability(Capability::AllowCountWrite)?;
        g.set_valid_count(sim.live())?;
        let geometry = u.add_geometry(g);
        let appearance = u.add_appearance(appearance_for(look)?);
        let caps = [
            Capability::AllowPointAttributesWrite,
            Capability::AllowMaterialWrite,
            Capability::AllowRenderingAttributesWrite,
        ];
        for c in caps {
            u.set_appearance_capability(appearance, c)?;
        }
        let shape = u.new_shape(&[geometry], Some(appearance))?;
        u.set_pickable(shape, false)?;
        let mut surfaces = None;
        let mut lakes = None;
        if let Some(l) = sim.lakes().filter(|l| !l.tree().is_empty()) {
            let mesh = LakeMesh::new(sim.map(), l);
            let geometry = u.add_geometry(lake_geometry(LAKE_START, Vec::new())?);
            let appearance = u.add_appearance(lake_appearance());
            u.set_appearance_capability(appearance, Capability::AllowRenderingAttributesWrite)?;
            let shape = u.new_shape(&[geometry], Some(appearance))?;
            u.set_pickable(shape, false)?;
            // The array grows with the lakes: a longer geometry replaces it.
            u.set_capability(shape, Capability::AllowGeometryWrite)?;
            surfaces = Some(LakeSurfaces { mesh, shape, geometry, epoch: sim.epoch() });
            lakes = Some((shape, appearance));
        }
        let run = Rc::new(RefCell::new(WaterRun {
            sim,
            controls: WaterControls::default(),
            steps: 0,
            dropped_steps: 0,
            last_step_ms: 0.0,
            last_error: None,
            accumulator: 0.0,
            last_ms: None,
            lakes: surfaces,
            palette: (colors && look.color_by_phase).then_some(look.phase_colors),
            sized: look.size_by_volume,
        }));
        let bounds = BoundingSphere::new(Vec3::ZERO, f32::MAX.sqrt())?;
        let behavior = u.new_behavior(Box::new(StepBehavior { run: run.clone(), geometry }), Some(bounds.into()))?;
        let branch = u.new_branch_group();
        u.set_capability(branch, Capability::AllowDetach)?;
        u.add_child(branch, shape)?;
        if let Some((lake_shape, ..)) = lakes {
            u.add_child(branch, lake_shape)?;
        }
        u.add_child(branch, behavior)?;
        let scene = WaterScene { branch, shape, geometry, phase_colors: colors, appearance, behavior, lakes, run };
        // Lakes poured before the scene was built, and the colours of drops placed before.
        redraw_lakes(u, &mut scene.run.borrow_mut())?;
        recolor(u, geometry, &scene.run.borrow())?;
        rescale(u, geometry, &scene.run.borrow())?;
        Ok(scene)
    }

    /// The lakes' by-reference TriangleArray now (each lake flat at its level; see [`crate::lake_mesh`]).
    pub fn lake_geometry(&self) -> Option<GeometryId> {
        self.run.borrow().lakes.as_ref().map(|s| s.geometry)
    }

    /// Shows or hides the lakes' surfaces (the water stays in them).
    pub fn show_lakes(&self, u: &mut VirtualUniverse, visible: bool) -> Result<()> {
        if let Some((_, appearance)) = self.lakes {
            u.update_appearance(appearance, |a| {
                a.rendering.get_or_insert_with(RenderingAttributes::default).visible = visible;
            })?;
        }
        Ok(())
    }

    /// Changes the drops' look on a live scene (not its texture). Colouring by phase needs a scene built with the
    /// colour array; switched on, every live drop's colour is written at once.
    pub fn set_look(&self, u: &mut VirtualUniverse, look: &WaterLook) -> Result<()> {
        if look.color_by_phase && !self.phase_colors {
            return Err(WaterError::InvalidParameter {
                name: "color_by_phase",
                reason: "the scene was built without a colour array (build it with colouring by phase)".into(),
            });
        }
        let a = appearance_for(look)?;
        u.update_appearance(self.appearance, |live| {
            live.point = a.point;
            live.material = a.material;
            live.rendering.get_or_insert_with(RenderingAttributes::default).ignore_vertex_colors = !look.color_by_phase;
        })?;
        let mut run = self.run.borrow_mut();
        let palette = look.color_by_phase.then_some(look.phase_colors);
        if run.palette != palette {
            run.palette = palette;
            recolor(u, self.geometry, &run)?;
        }
        if run.sized != look.size_by_volume {
            run.sized = look.size_by_volume;
            rescale(u, self.geometry, &run)?;
        }
        Ok(())
    }
}

/// `∛q` for every quanta count a drop can carry (u16), made once.
fn cube_roots() -> &'static [f32] {
    static TABLE: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| (0..=u16::MAX as u32).map(|q| (q as f32).cbrt()).collect())
}

/// Writes the drawn scales `∛q` of drops `range` (`scales`: one float a drop); returns the range written.
pub fn write_scales(scales: &mut [f32], sim: &Simulation, range: Range<usize>) -> Range<usize> {
    let d = sim.drops();
    let end = range.end.min(d.len()).min(scales.len());
    let start = range.start.min(end);
    let roots = cube_roots();
    for (s, q) in scales[start..end].iter_mut().zip(&d.quanta[start..end]) {
        *s = roots[*q as usize];
    }
    start..end
}

/// Writes every live drop's scale (drawing by volume on), in one update.
fn rescale(u: &mut VirtualUniverse, geometry: GeometryId, run: &WaterRun) -> Result<(), SceneGraphError> {
    if !run.sized {
        return Ok(());
    }
    u.update_geometry(geometry, &mut |data: &mut VertexData| match data.vertex_attrs_mut(0) {
        Some(scales) => write_scales(scales, &run.sim, 0..run.sim.live()),
        None => 0..0,
    })?;
    Ok(())
}

/// Writes the colours of drops `range` from their phases (`colors`: 3 floats a drop); returns the range written.
pub fn write_phase_colors(
    colors: &mut [f32],
    phases: &[Phase],
    range: Range<usize>,
    palette: &[Vec3; 3],
) -> Range<usize> {
    let end = range.end.min(phases.len()).min(colors.len() / 3);
    let start = range.start.min(end);
    for (c, p) in colors[3 * start..3 * end].chunks_exact_mut(3).zip(&phases[start..end]) {
        c.copy_from_slice(&palette[*p as usize].to_array());
    }
    start..end
}

/// Writes every live drop's colour (colouring by phase on), in one update.
fn recolor(u: &mut VirtualUniverse, geometry: GeometryId, run: &WaterRun) -> Result<(), SceneGraphError> {
    let Some(palette) = run.palette else { return Ok(()) };
    let phases = &run.sim.drops().phase;
    u.update_geometry(geometry, &mut |data: &mut VertexData| match data.colors_mut() {
        Some(colors) => write_phase_colors(colors, phases, 0..phases.len(), &palette),
        None => 0..0,
    })?;
    Ok(())
}

/// The appearance of drops: a sprite per point, a lit material, optionally the rounded water texture.
/// Coloured by phase, the material is white (the drops' colours replace its diffuse colour) and the geometry's
/// colours are used; otherwise they are ignored.
pub fn appearance_for(look: &WaterLook) -> Result<Appearance> {
    let sprite =
        PointSprite { scale_attr: look.size_by_volume.then_some(0), ..PointSprite::new(look.shape, look.size) };
    sprite.validate()?;
    for (name, c) in [("color", look.color)].into_iter().chain(look.phase_colors.map(|c| ("phase_colors", c))) {
        for v in c.to_array() {
            check_range(name, v, 0.0, 1.0)?;
        }
    }
    let tint = if look.color_by_phase { Vec3::ONE } else { look.color };
    let mut a = Appearance::new();
    a.point = Some(PointAttributes { sprite: Some(sprite), ..PointAttributes::default() });
    a.material = Some(Material {
        ambient: tint * 0.6,
        diffuse: tint,
        specular: Vec3::splat(0.6),
        shininess: 48.0,
        ..Material::default()
    });
    if look.textured {
        a.texture = Some(Arc::new(drop_texture()?));
        a.texture_attributes = Some(TextureAttributes { mode: TextureMode::Modulate, ..TextureAttributes::default() });
    }
    a.rendering = Some(RenderingAttributes {
        alpha_test_value: if look.textured { 0.35 } else { 0.0 },
        ignore_vertex_colors: !look.color_by_phase,
        ..RenderingAttributes::default()
    });
    Ok(a)
}

/// The lakes' look: a transparent blue, lit (flat normals up), blended.
pub fn lake_appearance() -> Appearance {
    let mut a = Appearance::new();
    let blue = Vec3::new(0.12, 0.33, 0.62);
    a.material = Some(Material {
        ambient: blue * 0.7,
        diffuse: blue,
        specular: Vec3::splat(0.8),
        shininess: 96.0,
        ..Material::default()
    });
    a.transparency = Some(TransparencyAttributes { mode: TransparencyMode::Blended, transparency: 0.3 });
    a.rendering = Some(RenderingAttributes::default());
    a
}

/// Writes the lakes whose level changed into their geometry (all of them again after a reset).
fn redraw_lakes(u: &mut VirtualUniverse, run: &mut WaterRun) -> Result<(), SceneGraphError> {
    let Some(s) = run.lakes.as_mut() else { return Ok(()) };
    let mut changed = run.sim.take_lake_changes();
    let reset = s.epoch != run.sim.epoch();
    if changed.is_empty() && !reset {
        return Ok(());
    }
    if reset {
        s.epoch = run.sim.epoch();
        changed = (0..run.sim.lakes().map_or(0, |l| l.tree().len())).collect();
    }
    let Some(lakes) = run.sim.lakes() else { return Ok(()) };
    loop {
        let (mesh, map) = (&mut s.mesh, run.sim.map());
        let mut grow = None;
        u.update_geometry(s.geometry, &mut |data: &mut VertexData| {
            let Some(coords) = data.coordinates_mut() else { return 0..0 };
            let cleared = if reset { mesh.clear(coords) } else { 0..0 };
            let written = match mesh.write(map, lakes, &changed, coords) {
                Ok(r) => r,
                Err(g) => {
                    grow = Some(g.needed);
                    0..0
                }
            };
            match (cleared.is_empty(), written.is_empty()) {
                (true, _) => written,
                (false, true) => cleared,
                (false, false) => cleared.start.min(written.start)..cleared.end.max(written.end),
            }
        })?;
        let Some(needed) = grow else { break };
        // A longer array (at least twice as long) holding what the old one drew, in place of it.
        let old = u.geometry(s.geometry)?;
        let keep = s.mesh.valid_count();
        let coords = old.data().coordinates().map(|c| c[..3 * keep].to_vec()).unwrap_or_default();
        let length = needed.max(2 * old.vertex_count());
        let geometry = u.add_geometry(lake_geometry(length, coords)?);
        u.set_geometries(s.shape, &[geometry])?;
        u.remove_geometry(s.geometry)?;
        s.geometry = geometry;
        u.set_valid_count(geometry, keep)?;
        // Written again in full below (the cleared part, if any, is cleared again).
    }
    if u.geometry(s.geometry)?.valid_count() != s.mesh.valid_count() {
        u.set_valid_count(s.geometry, s.mesh.valid_count())?;
    }
    Ok(())
}

/// A by-reference TriangleArray of `length` vertices for lake surfaces (normals up), starting with `coords`.
fn lake_geometry(length: usize, mut c: Vec<f32>) -> Result<GeometryArray, SceneGraphError> {
    c.resize(3 * length, 0.0);
    let normals: Vec<f32> = (0..length).flat_map(|_| [0.0, 1.0, 0.0]).collect();
    let mut g = GeometryBuilder::new(Primitive::Triangles).coordinates(c).normals(normals).by_reference().build()?;
    g.set_capability(Capability::AllowRefDataWrite)?;
    g.set_capability(Capability::AllowCountWrite)?;
    g.set_valid_count(0)?;
    Ok(g)
}

/// The thesis's "single transparent rounded image": white, opaque in a disc, fading to transparent at its rim.
pub fn drop_texture() -> Result<Texture2D> {
    let n = 32u32;
    let img = image::RgbaImage::from_fn(n, n, |x, y| {
        let (u, v) = ((x as f32 + 0.5) / n as f32 * 2.0 - 1.0, (y as f32 + 0.5) / n as f32 * 2.0 - 1.0);
        let r = (u * u + v * v).sqrt();
        let alpha = (1.0 - ((r - 0.75) / 0.25).clamp(0.0, 1.0)) * 255.0;
        // A highlight towards the upper left, as a lit sphere.
        let shade = (235.0 + 20.0 * (1.0 - ((u + 0.35).powi(2) + (v + 0.35).powi(2)).sqrt()).max(0.0)).min(255.0);
        image::Rgba([shade as u8, shade as u8, 255, alpha as u8])
    });
    Ok(Texture2D::from_image(img)?)
}

/// Runs `steps` fixed steps of the simulation on its geometry: each writes the by-reference positions in place
/// through `update_geometry` (recording the changed range) and sets the valid count to the live drops.
fn run_steps(
    u: &mut VirtualUniverse,
    geometry: GeometryId,
    run: &mut WaterRun,
    steps: u32,
) -> Result<(), SceneGraphError> {
    let dt = run.controls.dt.clamp(1e-4, 1.0);
    for _ in 0..steps {
        let mut result = Ok(0);
        u.update_geometry(geometry, &mut |data: &mut VertexData| {
            let Some(coords) = data.coordinates_mut() else {
                return 0..0;
            };
            match run.sim.step(coords, dt) {
                Ok(r) => {
                    result = Ok(r.live);
                    // The colours of the same drops, in the same update.
                    if let (Some(palette), Some(colors)) = (run.palette, data.colors_mut()) {
                        write_phase_colors(colors, &run.sim.drops().phase, r.changed.clone(), &palette);
                    }
                    // And their scales.
                    if let (true, Some(scales)) = (run.sized, data.vertex_attrs_mut(0)) {
                        write_scales(scales, &run.sim, r.changed.clone());
                    }
                    r.changed
                }
                Err(e) => {
                    result = Err(e);
                    0..0
                }
            }
        })?;
        match result {
            Ok(live) => {
                run.steps += 1;
                u.set_valid_count(geometry, live)?;
            }
            Err(e) => {
                run.last_error = Some(e.to_string());
                break;
            }
        }
    }
    redraw_lakes(u, run)
}

impl WaterScene {
    /// Runs the simulation `seconds` ahead at once (in fixed steps), outside the frame loop: a warm-up, or a
    /// headless jump.
    pub fn advance(&self, u: &mut VirtualUniverse, seconds: f32) -> Result<()> {
        let mut run = self.run.borrow_mut();
        let steps = (seconds.max(0.0) / run.controls.dt.clamp(1e-4, 1.0)).round() as u32;
        run_steps(u, self.geometry, &mut run, steps)?;
        Ok(())
    }
}

/// The Behavior that steps the water every frame.
struct StepBehavior {
    run: Rc<RefCell<WaterRun>>,
    geometry: GeometryId,
}

impl Behavior for StepBehavior {
    fn initialize(&mut self, ctx: &mut BehaviorContext<'_>) -> Option<WakeupCondition> {
        // The clock starts here: the first frame after this one steps the time since.
        self.run.borrow_mut().last_ms = Some(ctx.time_ms);
        Some(WakeupCriterion::ElapsedFrames(0).into())
    }

    fn process_stimulus(&mut self, ctx: &mut BehaviorContext<'_>, _: &[WakeupCriterion]) -> Option<WakeupCondition> {
        let mut run = self.run.borrow_mut();
        let run = &mut *run;
        let elapsed = run.last_ms.map_or(0, |t| ctx.time_ms - t).max(0);
        run.last_ms = Some(ctx.time_ms);
        let c = run.controls;
        let dt = c.dt.clamp(1e-4, 1.0);
        let mut steps = 0u32;
        if c.single_step {
            steps = 1;
            run.controls.single_step = false;
            run.accumulator = 0.0;
        } else if !c.paused {
            run.accumulator += elapsed as f64 / 1000.0 * c.time_scale.clamp(0.1, 10.0) as f64;
            let due = (run.accumulator / dt as f64).floor() as u64;
            steps = due.min(c.max_substeps.max(1) as u64) as u32;
            run.dropped_steps += due - steps as u64;
            run.accumulator -= due as f64 * dt as f64;
        }
        let started = std::time::Instant::now();
        if let Err(e) = run_steps(ctx.universe, self.geometry, run, steps) {
            ctx.report(e);
        }
        run.last_step_ms = started.elapsed().as_secs_f64() * 1e3;
        Some(WakeupCriterion::ElapsedFrames(0).into())
    }
}
