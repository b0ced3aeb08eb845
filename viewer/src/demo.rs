//! The demo scene: a generated fractal terrain coloured by height (or by watershed basin), optionally filtered by a
//! grey-scale morphology operation, lit by a sun and the sky, drawn with Phong shading, seen from an orbiting view.
//! Rain falls on it from the water module ([`WaterDemo`]): drops drawn as sprites from one by-reference array,
//! running off into the basins' pits, stepped by a Behavior under [`DemoScene::water_root`].
//!
//! [`DemoScene::apply`] changes a built scene to new [`DemoParams`] in place, as the window's panel does: appearance
//! changes go through the live appearance's capabilities, terrain changes swap the terrain's BranchGroup.
//!
//! ```no_run
//! use viewer::demo::{DemoParams, DemoScene};
//! let mut scene = DemoScene::build(&DemoParams::default())?;
//! scene.apply(&DemoParams { roughness: 0.7, ..DemoParams::default() })?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::cell::RefCell;
use std::rc::Rc;

use glam::Vec3;
use scenegraph::behavior::{KeyNavigatorBehavior, OrbitBehavior};
use scenegraph::interpolate::{Alpha, AlphaMode, MorphInterpolator, RotationInterpolator};
use scenegraph::*;
use terrain::grid::ColorRamp;
use terrain::lod::{ChunkTree, LodParams, TerrainLod, VertexColors};
use terrain::morphology::{MorphOp, StructuringElement};
use terrain::watershed::{Drain, rain_watershed, watershed_lines};
use terrain::{FractalMethod, FractalParams, HeightMap, generate};
use water::scene::{WaterLook, WaterScene};

use crate::prepare::{Job, JobError, Prepared, Progress};
use water::{
    Diameter, Emitter, Intensity, RainEmitter, RunoffModel, Schedule, Simulation, StartHeight, WaterParams, Wind,
};

/// The terrain's width in world units, whatever its resolution.
pub const WORLD_SIZE: f32 = 512.0;

/// The home view's distance from the terrain's centre, in world sizes: the whole terrain (its near corner
/// included) in a 16:9 frame from the home pitch and yaw.
pub const HOME_DISTANCE: f32 = 2.3;

/// What the demo shows; every field is one control of the window's panel.
#[derive(Clone, Debug, PartialEq)]
pub struct DemoParams {
    /// A height-map file to show instead of the generated terrain (any format `terrain` reads: a DEM, a PNG16, an
    /// `.npy`, an `.asc`; nodata cells are holes).
    pub terrain_file: Option<std::path::PathBuf>,
    /// Terrain subdivisions: the map is 2ⁿ + 1 samples square.
    pub iterations: u32,
    /// Roughness of the fractal (0..1: smooth to rough).
    pub roughness: f32,
    /// Seed.
    pub seed: u64,
    /// A morphology operation applied to the generated terrain.
    pub morphology: Option<MorphOp>,
    /// Its structuring element.
    pub element: StructuringElement,
    /// Colour the terrain by rain-watershed basin (with the watershed lines) instead of by height.
    pub basins: bool,
    /// Faces, wireframe or points.
    pub polygon_mode: PolygonMode,
    /// Shading model.
    pub shading: ShadeModel,
    /// Transparency of the terrain (0 opaque).
    pub transparency: f32,
    /// Turn the terrain slowly (one turn a minute).
    pub spin: bool,
    /// Draw the terrain by level of detail (chunks chosen per frame within a pixel of error) instead of as one
    /// full mesh.
    pub lod: bool,
    /// How the fractal is generated (midpoint displacement, the thesis's, or diamond-square).
    pub method: FractalMethod,
    /// How the basins are found for the basin colouring.
    pub watershed: WatershedMethod,
    /// Tint the depressions (where the filled map stands above the terrain: its lakes at the brim) blue.
    pub lakes_tinted: bool,
    /// The height colour ramp (normalised height to colour).
    pub ramp: ColorRamp,
    /// Morph towards a second terrain of this seed (same size, roughness and filter) through the core's Morph.
    pub morph_seed: Option<u64>,
    /// The morph's weight of the second terrain, 0..1.
    pub morph_weight: f32,
    /// The morph runs by itself: the core's MorphInterpolator on an Alpha going 0 → 1 → 0 (the thesis's animated
    /// morph) instead of the weight.
    pub morph_animate: bool,
    /// Seconds of one 0 → 1 → 0 cycle of the animated morph (0.2 to 3600).
    pub morph_period_s: f32,
    /// The rain.
    pub water: WaterDemo,
}

/// The demo's rain: every field is one control of the panel's Water section.
#[derive(Clone, Debug, PartialEq)]
pub struct WaterDemo {
    /// Rain on.
    pub rain: bool,
    /// Rain rate, mm/h.
    pub rate_mm_h: f32,
    /// Drop diameter, mm (for drag), unless Marshall–Palmer.
    pub diameter_mm: f32,
    /// Draw diameters from the Marshall–Palmer distribution.
    pub marshall_palmer: bool,
    /// Start height above the terrain, m.
    pub start_height: f32,
    /// Store capacity, drops.
    pub capacity: usize,
    /// Water per simulated drop, m³ (a drop stands for a parcel of real rain).
    pub parcel_m3: f64,
    /// Lakes: settled drops raise their basin's lake, which fills, spills and merges.
    pub lakes: bool,
    /// Draw the lakes' surfaces.
    pub show_lakes: bool,
    /// Time-lapse of the water: each drop carries this many times its share of the rain (and the rain rate is
    /// as many times the rate shown), so lakes fill in seconds what the rain would fill in minutes, with as many
    /// drops in the air.
    pub time_lapse: f32,
    /// Merging and splitting: drops that touch merge, hard impacts splash ([`water::merge`]).
    pub merge: bool,
    /// The critical Weber number of a splash.
    pub weber_critical: f32,
    /// Drops on the ground interact (Position Based Fluids), with this many constraint passes a step.
    pub interact: Option<u32>,
    /// With the interaction on: drops reaching their pit stay particles and pile up ([`water::LakeMode::Particles`]).
    pub pool_particles: bool,
    /// Pooled particles at rest join the lake model.
    pub convert_at_rest: bool,
    /// Evaporation from the lakes, mm/h (of real time: the time-lapse multiplies it like the rain).
    pub evaporation_mm_h: f32,
    /// Infiltration under flowing drops, mm/h (multiplied by the time-lapse too).
    pub infiltration_mm_h: f32,
    /// Drop shape.
    pub shape: SpriteShape,
    /// Drawn size, m.
    pub size: f32,
    /// Colour the drops by phase (air, ground, resting) instead of one water colour.
    pub color_by_phase: bool,
    /// Draw each drop at the size of its water (merged drops larger).
    pub size_by_volume: bool,
    /// Runoff model.
    pub runoff: RunoffModel,
    /// Friction coefficient.
    pub mu: f32,
    /// Wind speed, m/s.
    pub wind_speed: f32,
    /// Wind direction, degrees (0 = +x).
    pub wind_deg: f32,
    /// Gusts' RMS speed, m/s.
    pub gustiness: f32,
    /// The water's seed.
    pub seed: u64,
    /// Simulated seconds run before the first frame.
    pub warmup_s: f32,
    /// Paused.
    pub paused: bool,
    /// Simulated seconds per second.
    pub time_scale: f32,
    /// The thesis's system: recycled drops, per-axis runoff, boxes.
    pub thesis_mode: bool,
    /// Bumped to rebuild the water (drops and counters cleared).
    pub resets: u32,
    /// Bumped to run one step (also while paused).
    pub single_steps: u32,
}

impl Default for WaterDemo {
    fn default() -> Self {
        WaterDemo {
            rain: true,
            rate_mm_h: 40.0,
            diameter_mm: 2.0,
            marshall_palmer: false,
            start_height: 20.0,
            capacity: 60_000,
            parcel_m3: 1e-3,
            lakes: true,
            show_lakes: true,
            time_lapse: 200.0,
            merge: false,
            weber_critical: water::Merge::default().weber_critical,
            interact: None,
            pool_particles: false,
            convert_at_rest: true,
            evaporation_mm_h: 0.0,
            infiltration_mm_h: 0.0,
            shape: SpriteShape::Billboard,
            size: 2.2,
            color_by_phase: false,
            size_by_volume: true,
            runoff: RunoffModel::Plane,
            mu: 0.1,
            wind_speed: 0.0,
            wind_deg: 0.0,
            gustiness: 0.0,
            seed: 1,
            warmup_s: 6.0,
            paused: false,
            time_scale: 1.0,
            thesis_mode: false,
            resets: 0,
            single_steps: 0,
        }
    }
}

impl WaterDemo {
    /// The thesis's preset: its recycled system of boxes running off by the per-axis formula.
    pub fn thesis() -> Self {
        WaterDemo {
            thesis_mode: true,
            lakes: false,
            runoff: RunoffModel::ThesisPerAxis,
            shape: SpriteShape::Box,
            ..Self::default()
        }
    }

    /// What a change of these fields needs: the simulation rebuilt (drops cleared).
    fn rebuild_differs(&self, o: &WaterDemo) -> bool {
        (self.rain, self.rate_mm_h, self.diameter_mm, self.marshall_palmer, self.start_height, self.capacity)
            != (o.rain, o.rate_mm_h, o.diameter_mm, o.marshall_palmer, o.start_height, o.capacity)
            || (self.parcel_m3, self.seed, self.thesis_mode, self.resets, self.lakes, self.time_lapse)
                != (o.parcel_m3, o.seed, o.thesis_mode, o.resets, o.lakes, o.time_lapse)
    }

    /// The simulation's physics.
    pub fn physics(&self) -> WaterParams {
        WaterParams {
            capacity: self.capacity.clamp(1, water::MAX_CAPACITY),
            seed: self.seed,
            friction: self.mu,
            runoff: self.runoff,
            quantum: self.parcel_m3 * self.lapse() as f64,
            lakes: self.lakes && !self.thesis_mode,
            merge: (self.merge && !self.thesis_mode)
                .then_some(water::Merge { weber_critical: self.weber_critical, ..water::Merge::default() }),
            interaction: self
                .interact
                .filter(|_| !self.thesis_mode)
                .map(|iterations| water::Interaction { iterations: iterations.clamp(1, 100) }),
            lake_mode: if self.pool_particles && self.interact.is_some() && !self.thesis_mode {
                water::LakeMode::Particles { convert_at_rest: self.convert_at_rest }
            } else {
                water::LakeMode::Levels
            },
            evaporation: self.evaporation_mm_h / 3.6e6 * self.lapse(),
            infiltration: self.infiltration_mm_h / 3.6e6 * self.lapse(),
            wind: Wind { gustiness: self.gustiness, ..Wind::from_speed_direction(self.wind_speed, self.wind_deg) },
            ..WaterParams::default()
        }
    }

    /// The time-lapse factor in use (1 to 1000).
    fn lapse(&self) -> f32 {
        if self.time_lapse.is_finite() { self.time_lapse.clamp(1.0, 1000.0) } else { 1.0 }
    }

    /// The drops' look.
    pub fn look(&self) -> WaterLook {
        WaterLook {
            shape: self.shape,
            size: self.size,
            color_by_phase: self.color_by_phase,
            size_by_volume: self.size_by_volume,
            ..WaterLook::default()
        }
    }

    /// The simulation of this rain on `map` (on its [`water_window`] when the map is bigger than that).
    pub fn simulation(&self, map: &HeightMap) -> Result<Simulation, water::WaterError> {
        let (x0, z0, w, h) = water_window(map);
        let window;
        let map = if (w, h) == (map.width(), map.height()) {
            map
        } else {
            window = map.window(x0, z0, w, h)?;
            &window
        };
        let mut sim = Simulation::new(map, self.physics())?;
        if self.rain {
            let schedule = if self.thesis_mode {
                Schedule::Recycle { drops: (self.capacity / 2) as u64, seconds: 3.0 }
            } else {
                Schedule::Rate(Intensity::MmPerHour(self.rate_mm_h * self.lapse()))
            };
            let diameter = if self.marshall_palmer {
                Diameter::MarshallPalmer { rate_mm_h: self.rate_mm_h.max(0.1) }
            } else {
                Diameter::Fixed(self.diameter_mm)
            };
            sim.add_emitter(Emitter::Rain(RainEmitter {
                schedule,
                diameter,
                start: StartHeight::AboveTerrain(self.start_height),
                ..RainEmitter::default()
            }))?;
        }
        Ok(sim)
    }
}

/// The most vertices a side the rain and lakes simulate. On a bigger map they run on its central window of this
/// size, the window's border acting as the map's (water that reaches it leaves): the water keeps about 32 bytes a
/// vertex (pits, lake tree, lakes), so a 4097² window holds about 0.5 GB where a whole 16385² map would need 8 GB.
pub const WATER_SIDE_MAX: usize = 4097;

/// The part of `map` the water simulates, as (first column, first row, columns, rows): the whole map up to
/// [`WATER_SIDE_MAX`] vertices a side, else its central window of that size.
pub fn water_window(map: &HeightMap) -> (usize, usize, usize, usize) {
    let (w, h) = (map.width().min(WATER_SIDE_MAX), map.height().min(WATER_SIDE_MAX));
    ((map.width() - w) / 2, (map.height() - h) / 2, w, h)
}

/// The index in the water's own map (its [`water_window`] of `map`) of `map`'s vertex (`x`, `z`), if the window
/// holds it.
pub fn water_cell(map: &HeightMap, x: usize, z: usize) -> Option<usize> {
    let (x0, z0, w, h) = water_window(map);
    let (wx, wz) = (x.checked_sub(x0).filter(|&x| x < w)?, z.checked_sub(z0).filter(|&z| z < h)?);
    Some(wz * w + wx)
}

impl Default for DemoParams {
    fn default() -> Self {
        Self {
            terrain_file: None,
            iterations: 9,
            roughness: 0.55,
            seed: 2008,
            morphology: None,
            element: StructuringElement::Disc(1.5),
            basins: false,
            polygon_mode: PolygonMode::Fill,
            shading: ShadeModel::Phong,
            transparency: 0.0,
            spin: false,
            lod: false,
            method: FractalMethod::Midpoint,
            watershed: WatershedMethod::RainLowest,
            lakes_tinted: false,
            ramp: ColorRamp::default(),
            morph_seed: None,
            morph_weight: 0.5,
            morph_animate: false,
            morph_period_s: 8.0,
            water: WaterDemo::default(),
        }
    }
}

impl DemoParams {
    fn terrain_differs(&self, o: &DemoParams) -> bool {
        (self.iterations, self.roughness, self.seed, self.morphology, &self.element, self.basins, self.lod)
            != (o.iterations, o.roughness, o.seed, o.morphology, &o.element, o.basins, o.lod)
            || (self.method, self.watershed, self.lakes_tinted, self.morph_seed)
                != (o.method, o.watershed, o.lakes_tinted, o.morph_seed)
            || self.terrain_file != o.terrain_file
            || self.ramp != o.ramp
    }
}

/// How the basin colouring finds its basins.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum WatershedMethod {
    /// Rain runs to the lowest neighbour (the thesis's rule).
    #[default]
    RainLowest,
    /// Rain runs down the steepest drop (D8).
    RainSteepest,
    /// Flooding from the regional minima (Meyer's).
    Flooding,
}

/// What the demo builds.
pub struct DemoScene {
    /// The universe.
    pub universe: VirtualUniverse,
    /// The scene's BranchGroup (lights, background, view platform, the terrain and the water below it).
    pub root: NodeId,
    /// The terrain's height map (after the morphology operation), shared with a level-of-detail terrain's chunks.
    pub map: std::sync::Arc<HeightMap>,
    /// The rain-watershed basin of each vertex of the map (0: none) for what the hover reports: made with a new
    /// terrain off the frame loop when a worker makes it, otherwise on the first hover (a headless run never makes
    /// it: on a 16385² map it is a gigabyte). See [`DemoScene::basin_labels`].
    pub(crate) basin_labels: std::cell::OnceCell<Vec<u32>>,
    /// The terrain's shape.
    pub terrain: NodeId,
    /// The TransformGroup above the view platform (the orbit behavior drives it).
    pub eye: NodeId,
    /// The orbit behavior (`universe.behavior_mut::<OrbitBehavior>(orbit)` reaches its methods).
    pub orbit: NodeId,
    /// An extendable transform group where the water module's rain and lakes attach, in the terrain's grid
    /// coordinates (x and z in cells, y in height units) moved to the first vertex of the [`water_window`].
    pub water_root: NodeId,
    /// The parameters the scene shows.
    pub params: DemoParams,
    place: NodeId,
    terrain_branch: NodeId,
    appearance: AppearanceId,
    spin: NodeId,
    /// The TransformGroup above the terrain that the spin interpolator turns.
    pub turntable: NodeId,
    /// The rain, attached under `water_root`.
    pub water: Option<WaterScene>,
    /// The terrain's level of detail, when it is drawn so (`terrain` is then the Group of its chunks).
    pub lod: Option<Rc<RefCell<TerrainLod>>>,
    /// The MorphInterpolator of a morphing terrain (enabled while the morph is animated).
    morph_animation: Option<NodeId>,
}

/// Builds the demo scene (shorthand for [`DemoScene::build`]).
pub fn build(params: &DemoParams) -> Result<DemoScene, Box<dyn std::error::Error>> {
    DemoScene::build(params)
}

impl DemoScene {
    /// Builds the demo scene.
    pub fn build(params: &DemoParams) -> Result<DemoScene, Box<dyn std::error::Error>> {
        let mut u = VirtualUniverse::new();
        let root = u.new_branch_group();
        let appearance = u.add_appearance(appearance_for(params));
        for c in [
            Capability::AllowPolygonAttributesWrite,
            Capability::AllowColoringAttributesWrite,
            Capability::AllowTransparencyAttributesWrite,
        ] {
            u.set_appearance_capability(appearance, c)?;
        }
        let (map, mesh) = terrain_mesh(params, &Progress::new(4)).map_err(unsend)?;
        let map = std::sync::Arc::new(map);
        let (terrain_branch, terrain, lod, morph_animation) = terrain_nodes(&mut u, &map, mesh, appearance, params)?;
        let turntable = u.new_transform_group(Transform3D::IDENTITY);
        u.set_capability(turntable, Capability::AllowTransformWrite)?;
        let place = u.new_transform_group(placement(&map, params.terrain_file.is_some())?);
        for c in [Capability::AllowTransformWrite, Capability::AllowChildrenWrite, Capability::AllowChildrenExtend] {
            u.set_capability(place, c)?;
        }
        u.add_child(place, terrain_branch)?;
        u.add_child(turntable, place)?;
        u.add_child(root, turntable)?;
        // A transform: the water's coordinates are its window's (see `water_window`).
        let water_root = u.new_transform_group(Transform3D::IDENTITY);
        for c in [Capability::AllowChildrenExtend, Capability::AllowChildrenWrite, Capability::AllowTransformWrite] {
            u.set_capability(water_root, c)?;
        }
        u.add_child(place, water_root)?;
        let everywhere: Bounds = BoundingSphere::new(Vec3::ZERO, WORLD_SIZE * 10.0)?.into();
        let sun = u.new_light(
            Light::directional(Vec3::splat(0.9), Vec3::new(-0.5, -0.8, -0.3))
                .with_influencing_bounds(everywhere.clone()),
        )?;
        let sky = u.new_light(Light::ambient(Vec3::splat(0.35)).with_influencing_bounds(everywhere.clone()))?;
        let background =
            u.new_background(Background::color(Vec3::new(0.55, 0.7, 0.9)).with_application_bounds(everywhere.clone()))?;
        for n in [sun, sky, background] {
            u.add_child(root, n)?;
        }
        // The camera rig: the keys walk it (the core's KeyNavigatorBehavior on `walk`), the mouse orbits the eye
        // within it (OrbitBehavior on `eye`); Home brings both back to the view that frames the terrain.
        let walk = u.new_transform_group(Transform3D::IDENTITY);
        let eye = u.new_transform_group(Transform3D::IDENTITY);
        for tg in [walk, eye] {
            u.set_capability(tg, Capability::AllowTransformWrite)?;
        }
        let vp = u.new_view_platform(ViewPlatform { activation_radius: WORLD_SIZE * 10.0 })?;
        u.add_child(eye, vp)?;
        u.add_child(walk, eye)?;
        u.add_child(root, walk)?;
        let mut orbit = OrbitBehavior::new(eye, Vec3::new(0.0, -WORLD_SIZE * 0.1, 0.0), WORLD_SIZE * HOME_DISTANCE);
        orbit.pitch = -0.6;
        orbit.yaw = 0.6;
        let mut keys = KeyNavigatorBehavior::new(walk, Vec3::ZERO);
        keys.speed = WORLD_SIZE * 0.25;
        keys.turn_rate = 0.8;
        let orbit = u.new_behavior(Box::new(orbit), Some(everywhere.clone()))?;
        let keys = u.new_behavior(Box::new(keys), Some(everywhere.clone()))?;
        for b in [orbit, keys] {
            u.add_child(root, b)?;
        }
        let turn = RotationInterpolator::new(
            Alpha::new(-1, 60_000)?,
            turntable,
            Transform3D::IDENTITY,
            0.0,
            std::f32::consts::TAU,
        )?;
        let spin = u.new_behavior(Box::new(turn), Some(everywhere))?;
        u.set_behavior_enable(spin, params.spin)?;
        u.add_child(root, spin)?;
        u.add_view(View {
            view_platform: Some(vp),
            front_clip_distance: WORLD_SIZE * 0.01,
            back_clip_distance: WORLD_SIZE * 10.0,
            ..View::default()
        })?;
        u.add_branch_graph(u.default_locale(), root)?;
        let sim = if params.water.rain { Some(params.water.simulation(&map)?) } else { None };
        let water = attach_water(&mut u, water_root, sim, &params.water, &map)?;
        Ok(DemoScene {
            universe: u,
            root,
            basin_labels: std::cell::OnceCell::new(),
            map,
            terrain,
            eye,
            orbit,
            water_root,
            params: params.clone(),
            place,
            terrain_branch,
            appearance,
            spin,
            turntable,
            water,
            lod,
            morph_animation,
        })
    }

    /// The rain-watershed basin of each vertex of the map (0: none), made when first asked for.
    pub fn basin_labels(&self) -> &[u32] {
        self.basin_labels.get_or_init(|| hover_basins(&self.map))
    }

    /// Changes the live scene to `params`: the terrain is rebuilt only when its own parameters changed (the old
    /// geometry is freed), the rain when the terrain or its own parameters changed; appearance and spin changes
    /// are applied in place. The window does the rebuilding part on a worker thread instead (see
    /// [`job`](Self::job) and [`install`](Self::install)); this does all of it here.
    pub fn apply(&mut self, params: &DemoParams) -> Result<(), Box<dyn std::error::Error>> {
        if self.needs_job(params) {
            let job = self.job(params);
            let progress = Progress::new(job.steps());
            let prepared = job.run(&progress).map_err(unsend)?;
            self.install(prepared)
        } else {
            self.apply_in_place(params, false)
        }
    }

    /// Whether `params` need a new terrain or a new rain (what [`job`](Self::job) makes).
    pub fn needs_job(&self, params: &DemoParams) -> bool {
        params.terrain_differs(&self.params) || self.water_differs(params)
    }

    fn water_differs(&self, params: &DemoParams) -> bool {
        let w = &params.water;
        w.rebuild_differs(&self.params.water) || (self.water.is_none() && w.rain)
    }

    /// What a worker needs to make the terrain and rain of `params` (the current map goes with it when the terrain
    /// stays).
    pub fn job(&self, params: &DemoParams) -> Job {
        let terrain = params.terrain_differs(&self.params);
        Job {
            params: params.clone(),
            map: (!terrain).then(|| self.map.clone()),
            water: terrain || self.water_differs(params),
        }
    }

    /// Takes in what a job made: swaps the terrain (freeing the old geometry) and the rain, then applies the rest
    /// of its parameters in place.
    pub fn install(&mut self, prepared: Prepared) -> Result<(), Box<dyn std::error::Error>> {
        let Prepared { params, terrain, water } = prepared;
        let u = &mut self.universe;
        if let Some((map, mesh, basins)) = terrain {
            let (branch, shape, lod, morph_animation) = terrain_nodes(u, &map, mesh, self.appearance, &params)?;
            if let Some(old) = self.lod.take() {
                old.borrow_mut().remove(u)?;
            }
            let old_geometries = match u.node_kind(self.terrain)? {
                NodeKind::Shape3D(s) => s.geometries.clone(),
                NodeKind::Morph(m) => m.geometries.clone(),
                _ => Vec::new(),
            };
            u.delete_subgraph(self.terrain_branch)?;
            for g in old_geometries {
                u.remove_geometry(g)?;
            }
            u.add_child(self.place, branch)?;
            u.set_transform(self.place, placement(&map, params.terrain_file.is_some())?)?;
            self.map = map;
            self.basin_labels = std::cell::OnceCell::from(basins);
            self.terrain_branch = branch;
            self.terrain = shape;
            self.lod = lod;
            self.morph_animation = morph_animation;
        }
        let rebuilt = water.is_some();
        if let Some(sim) = water {
            // The water follows the terrain: rebuilt (drops and counters cleared).
            if let Some(old) = self.water.take() {
                detach_water(u, &old)?;
            }
            self.water = attach_water(u, self.water_root, sim, &params.water, &self.map)?;
        }
        self.apply_in_place(&params, rebuilt)
    }

    /// Applies what changes in place: the rain's physics, look and controls (unless it was just `rebuilt` with
    /// them), the terrain's appearance and the spin.
    fn apply_in_place(&mut self, params: &DemoParams, rebuilt: bool) -> Result<(), Box<dyn std::error::Error>> {
        let u = &mut self.universe;
        let w = &params.water;
        if let Some(water) = self.water.as_ref().filter(|_| !rebuilt) {
            if w.physics() != self.params.water.physics() {
                water.run.borrow_mut().sim.set_physics(w.physics())?;
            }
            if w.look() != self.params.water.look() {
                water.set_look(u, &w.look())?;
            }
            if w.show_lakes != self.params.water.show_lakes {
                water.show_lakes(u, w.show_lakes)?;
            }
        }
        if let Some(water) = &self.water {
            let mut run = water.run.borrow_mut();
            run.controls.paused = w.paused;
            run.controls.time_scale = w.time_scale.clamp(0.1, 10.0);
            if w.single_steps != self.params.water.single_steps {
                run.controls.single_step = true;
            }
        }
        let app = appearance_for(params);
        u.update_appearance(self.appearance, |a| {
            a.polygon = app.polygon;
            a.coloring = app.coloring;
            a.transparency = app.transparency;
        })?;
        u.set_behavior_enable(self.spin, params.spin)?;
        if let Some(b) = self.morph_animation {
            if params.morph_period_s != self.params.morph_period_s {
                u.behavior_mut::<MorphInterpolator>(b)?.alpha = morph_alpha(params.morph_period_s)?;
            }
            u.set_behavior_enable(b, params.morph_animate)?;
        }
        let stopped = self.params.morph_animate && !params.morph_animate;
        if (params.morph_weight != self.params.morph_weight || stopped)
            && !params.morph_animate
            && matches!(u.node_kind(self.terrain)?, NodeKind::Morph(_))
        {
            let w = params.morph_weight.clamp(0.0, 1.0);
            u.set_morph_weights(self.terrain, &[1.0 - w, w])?;
        }
        self.params = params.clone();
        Ok(())
    }
}

impl DemoScene {
    /// Tells the terrain's level of detail the viewport's size (its pixel error is measured there).
    pub fn set_viewport(&self, width: u32, height: u32) {
        if let Some(lod) = &self.lod {
            lod.borrow_mut().set_viewport(width, height);
        }
    }

    /// The detachable BranchGroup holding the terrain's shape (a pick root for the terrain alone).
    pub fn terrain_branch(&self) -> NodeId {
        self.terrain_branch
    }

    /// The water's live figures, when it rains.
    pub fn water_status(&self) -> Option<crate::panel::WaterStatus> {
        self.water_status_reusing(None)
    }

    /// [`DemoScene::water_status`], with the lakes' figures `lakes` (counted earlier) taken as they are where lakes
    /// are on: counting the lakes reads every wet layer of the tree (tens of milliseconds on a 4097² map under
    /// water), too much to redo every frame.
    pub fn water_status_reusing(&self, lakes: Option<(usize, usize, f32, f64)>) -> Option<crate::panel::WaterStatus> {
        let w = self.water.as_ref()?;
        let run = w.run.borrow();
        let sim = &run.sim;
        Some(crate::panel::WaterStatus {
            balance: *sim.balance(),
            quantum: sim.params().quantum,
            time: sim.time(),
            step_ms: run.last_step_ms,
            live: sim.live(),
            pits: (sim.pits().len(), sim.pits().quanta.iter().filter(|q| **q > 0).count()),
            lakes: sim.lakes().map(|l| {
                lakes.unwrap_or_else(|| {
                    let all = l.lakes();
                    let highest = all.iter().map(|k| k.level).fold(f32::NAN, f32::max);
                    let largest = all.iter().map(|k| k.area).fold(0.0, f64::max);
                    (all.len(), all.iter().filter(|k| k.full).count(), highest, largest)
                })
            }),
            dropped_steps: run.dropped_steps,
            error: run.last_error.clone(),
            window: {
                let (_, _, w, h) = water_window(&self.map);
                ((w, h) != (self.map.width(), self.map.height())).then_some((w, h))
            },
        })
    }
}

/// A worker's error as the scene's.
fn unsend(e: JobError) -> Box<dyn std::error::Error> {
    e
}

/// Puts the rain of `sim` under `root` (a transform group, set to place the water's window on `map`), warmed up;
/// `None` when there is no rain.
fn attach_water(
    u: &mut VirtualUniverse,
    root: NodeId,
    sim: Option<Simulation>,
    w: &WaterDemo,
    map: &HeightMap,
) -> Result<Option<WaterScene>, Box<dyn std::error::Error>> {
    let Some(sim) = sim else { return Ok(None) };
    let (x0, z0, ..) = water_window(map);
    let c = map.cell_size();
    u.set_transform(root, Transform3D::from_translation(Vec3::new(x0 as f32 * c, 0.0, z0 as f32 * c))?)?;
    // With the colour array, so that the panel switches colouring by phase live.
    let water = WaterScene::build_with_phase_colors(u, sim, &w.look())?;
    {
        let mut run = water.run.borrow_mut();
        run.controls.paused = w.paused;
        run.controls.time_scale = w.time_scale.clamp(0.1, 10.0);
    }
    water.show_lakes(u, w.show_lakes)?;
    water.advance(u, w.warmup_s)?;
    u.add_child(root, water.branch)?;
    Ok(Some(water))
}

/// Removes the rain's nodes, geometry and appearance.
fn detach_water(u: &mut VirtualUniverse, w: &WaterScene) -> Result<(), Box<dyn std::error::Error>> {
    u.delete_subgraph(w.branch)?;
    u.remove_geometry(w.geometry)?;
    u.remove_appearance(w.appearance)?;
    if let (Some((_, a)), Some(g)) = (w.lakes, w.lake_geometry()) {
        u.remove_geometry(g)?;
        u.remove_appearance(a)?;
    }
    Ok(())
}

/// The terrain appearance of some parameters: filled and opaque, its back faces culled (Java3D's default
/// `CULL_BACK`: the slopes turned away from the eye, hidden behind the ones facing it, cost a software rasteriser
/// their set-up for nothing); drawn as lines or points, or see-through, both sides.
fn appearance_for(p: &DemoParams) -> Appearance {
    let opaque_fill = p.polygon_mode == PolygonMode::Fill && p.transparency <= 0.0;
    let cull_face = if opaque_fill { CullFace::Back } else { CullFace::None };
    let mut a = Appearance::new()
        .with_material(Material { specular: Vec3::splat(0.15), shininess: 24.0, ..Material::default() })
        .with_coloring(ColoringAttributes { color: Vec3::ONE, shade_model: p.shading })
        .with_polygon(PolygonAttributes { mode: p.polygon_mode, cull_face, ..Default::default() });
    a.transparency = Some(TransparencyAttributes {
        mode: if p.transparency > 0.0 { TransparencyMode::Blended } else { TransparencyMode::None },
        transparency: p.transparency.clamp(0.0, 1.0),
    });
    a
}

/// Centres the terrain on the origin and scales its longer side to [`WORLD_SIZE`] (heights by the same factor); a
/// terrain from a file (a DEM's heights are above sea level, not about 0) also has its lowest point put at 0.
fn placement(map: &HeightMap, from_file: bool) -> scenegraph::Result<Transform3D> {
    let c = map.cell_size();
    let (wx, wz) = ((map.width() - 1) as f32 * c, (map.height() - 1) as f32 * c);
    let s = WORLD_SIZE / wx.max(wz);
    let base = if from_file { map.min_max().0 } else { 0.0 };
    let base = if base.is_finite() { base } else { 0.0 };
    Transform3D::from_mat4(
        glam::Mat4::from_scale(Vec3::splat(s)) * glam::Mat4::from_translation(Vec3::new(-wx / 2.0, -base, -wz / 2.0)),
    )
}

/// Makes the terrain of `p` — generated or read, filtered, meshed and coloured — reporting each step to
/// `progress` (this runs on a worker thread for the window).
pub(crate) fn terrain_mesh(p: &DemoParams, progress: &Progress) -> Result<(HeightMap, TerrainMesh), JobError> {
    let map = terrain_map(p, p.seed, progress)?;
    let colors = vertex_colors(&map, p, progress)?;
    if p.lod && p.morph_seed.is_none() {
        progress.begin("level-of-detail tree")?;
        let tree = ChunkTree::new(&map, LodParams::default().chunk)?;
        let colors = match colors {
            Some(c) => VertexColors::PerVertex(std::sync::Arc::new(c)),
            None => VertexColors::Ramp(p.ramp.clone()),
        };
        return Ok((map, TerrainMesh::Lod(tree, colors)));
    }
    progress.begin("mesh")?;
    let mut g = terrain::mesh::terrain_geometry(&map, &p.ramp)?;
    if let Some(c) = &colors {
        g.set_colors(0, c)?;
    }
    if let Some(seed) = p.morph_seed {
        // The second terrain: the same size, roughness and filter from another seed (the thesis's morphing).
        let other = terrain_map(p, seed, progress)?;
        if (other.width(), other.height()) != (map.width(), map.height()) {
            return Err("the terrain to morph to has another size".into());
        }
        let colors = vertex_colors(&other, p, progress)?;
        let mut h = terrain::mesh::terrain_geometry(&other, &p.ramp)?;
        if let Some(c) = &colors {
            h.set_colors(0, c)?;
        }
        return Ok((map, TerrainMesh::Morph(Box::new(g), Box::new(h))));
    }
    Ok((map, TerrainMesh::Full(Box::new(g))))
}

/// The height map of `p` for `seed`: generated (by `p.method`) or read, then filtered.
fn terrain_map(p: &DemoParams, seed: u64, progress: &Progress) -> Result<HeightMap, JobError> {
    let size = (1usize << p.iterations.clamp(1, 12)) as f32;
    let fp = FractalParams {
        roughness: p.roughness,
        amplitude: size * 0.12,
        cell_size: 1.0,
        method: p.method,
        ..FractalParams::new(p.iterations, seed)
    };
    let mut map = match &p.terrain_file {
        Some(path) => {
            progress.begin("reading the terrain")?;
            terrain::io::load(path)?
        }
        None => {
            progress.begin("generating the terrain")?;
            generate(&fp)?
        }
    };
    if map.width() < 2 || map.height() < 2 {
        return Err(format!("a {}×{} map has no cell to draw", map.width(), map.height()).into());
    }
    if let Some(op) = p.morphology {
        progress.begin("morphology")?;
        map = terrain::morphology::apply(&map, op, &p.element)?;
    }
    let (lo, hi) = map.min_max();
    let reach = lo.abs().max(hi.abs());
    if reach.is_finite() && reach > MAX_HEIGHT {
        return Err(format!(
            "heights reach {reach:e} m: the viewer draws heights within ±{MAX_HEIGHT:e} m (its vertices are f32, a metre \
             apart there); the terrain and water tools take the map as it is"
        )
        .into());
    }
    Ok(map)
}

/// The largest height magnitude the viewer draws (m): past it f32 vertices are more than a metre apart (64 m at
/// 10⁹ m), and the framing fails long before f32's limit (before this check a map at 10¹⁰ m drew nothing, one of
/// 10¹² m relief on 64 cells nothing either, and 3 × 10³⁸ m stopped with "non-finite value in transform").
const MAX_HEIGHT: f32 = 1e7;

/// The vertex colours when they are not the plain height ramp: the basins', and the depressions tinted.
fn vertex_colors(map: &HeightMap, p: &DemoParams, progress: &Progress) -> Result<Option<Vec<f32>>, JobError> {
    if !p.basins && !p.lakes_tinted {
        return Ok(None);
    }
    let mut colors = if p.basins {
        progress.begin("watershed basins")?;
        basin_colors(map, p.watershed)?
    } else {
        let (lo, hi) = map.min_max();
        let span = if hi > lo { hi - lo } else { 1.0 };
        map.data().iter().flat_map(|v| p.ramp.at((v - lo) / span).to_array()).collect()
    };
    if p.lakes_tinted {
        progress.begin("depressions")?;
        let filled = terrain::depressions::fill_depressions(map);
        let depth: Vec<f32> = filled.data().iter().zip(map.data()).map(|(f, h)| (f - h).max(0.0)).collect();
        let deepest = depth.iter().copied().fold(0.0f32, f32::max);
        let water = Vec3::new(0.12, 0.32, 0.78);
        for (k, d) in depth.iter().enumerate() {
            if *d > 0.0 && deepest > 0.0 {
                let c = Vec3::from_slice(&colors[3 * k..3 * k + 3]).lerp(water, 0.45 + 0.45 * d / deepest);
                colors[3 * k..3 * k + 3].copy_from_slice(&c.to_array());
            }
        }
    }
    Ok(Some(colors))
}

/// A terrain's drawing, made off the frame loop: one full mesh, or the chunk tree of its level of detail.
pub enum TerrainMesh {
    /// The whole grid as one indexed triangle array.
    Full(Box<GeometryArray>),
    /// Chunks made as the view needs them, and their colours.
    Lod(ChunkTree, VertexColors),
    /// A Morph between two terrains' meshes (the second weighted by `morph_weight`).
    Morph(Box<GeometryArray>, Box<GeometryArray>),
}

/// The animated morph's Alpha: 0 → 1 over half of `period_s` seconds, back to 0 over the other half, for ever.
fn morph_alpha(period_s: f32) -> Result<Alpha, SceneGraphError> {
    let period = if period_s.is_finite() { period_s.clamp(0.2, 3600.0) } else { 8.0 };
    let half = (period * 500.0).round() as i64;
    Alpha::builder()
        .loop_count(-1)
        .mode(AlphaMode::IncreasingDecreasing)
        .increasing(half, 0)
        .decreasing(half, 0)
        .build()
}

/// A detachable BranchGroup holding the terrain: the shape of a full mesh, the Morph of two (with its
/// MorphInterpolator, enabled when the morph is animated), or the Group of a level-of-detail terrain's chunks (with
/// its Behavior); returns the branch, the shape, Morph or Group, the level of detail and the interpolator.
#[allow(clippy::type_complexity)]
fn terrain_nodes(
    u: &mut VirtualUniverse,
    map: &std::sync::Arc<HeightMap>,
    mesh: TerrainMesh,
    appearance: AppearanceId,
    params: &DemoParams,
) -> Result<(NodeId, NodeId, Option<Rc<RefCell<TerrainLod>>>, Option<NodeId>), Box<dyn std::error::Error>> {
    let weight = params.morph_weight;
    let mut animation = None;
    let branch = u.new_branch_group();
    u.set_capability(branch, Capability::AllowDetach)?;
    let (node, lod) = match mesh {
        TerrainMesh::Full(geometry) => {
            let g = u.add_geometry(*geometry);
            (u.new_shape(&[g], Some(appearance))?, None)
        }
        TerrainMesh::Morph(a, b) => {
            let (ga, gb) = (u.add_geometry(*a), u.add_geometry(*b));
            let w = weight.clamp(0.0, 1.0);
            let m = u.new_morph(&[ga, gb], &[1.0 - w, w], Some(appearance))?;
            u.set_capability(m, Capability::AllowWeightsWrite)?;
            let everywhere: Bounds = BoundingSphere::new(Vec3::ZERO, f32::MAX.sqrt())?.into();
            let interpolator = MorphInterpolator::new(u, morph_alpha(params.morph_period_s)?, m)?;
            let b = u.new_behavior(Box::new(interpolator), Some(everywhere))?;
            u.set_behavior_enable(b, params.morph_animate)?;
            u.add_child(branch, b)?;
            animation = Some(b);
            (m, None)
        }
        TerrainMesh::Lod(tree, colors) => {
            let everywhere: Bounds = BoundingSphere::new(Vec3::ZERO, f32::MAX.sqrt())?.into();
            let (lod, group, _) =
                TerrainLod::attach(u, map.clone(), tree, colors, appearance, LodParams::default(), everywhere)?;
            (group, Some(lod))
        }
    };
    u.add_child(branch, node)?;
    Ok((branch, node, lod, animation))
}

/// The rain-watershed basins (lowest-neighbour drainage) the hover reports, one label a vertex.
pub(crate) fn hover_basins(map: &HeightMap) -> Vec<u32> {
    rain_watershed(map, Drain::Lowest).0
}

/// Per-vertex RGB colours of the watershed basins: one hue per basin, shaded by height, watershed lines dark.
fn basin_colors(map: &HeightMap, method: WatershedMethod) -> Result<Vec<f32>, JobError> {
    let labels = match method {
        WatershedMethod::RainLowest => rain_watershed(map, Drain::Lowest).0,
        WatershedMethod::RainSteepest => rain_watershed(map, Drain::Steepest).0,
        WatershedMethod::Flooding => {
            terrain::watershed::flood_watershed(map, None, terrain::watershed::Connectivity::Eight)?
        }
    };
    let lines = watershed_lines(&labels, map.width());
    let (lo, hi) = map.min_max();
    let span = if hi > lo { hi - lo } else { 1.0 };
    Ok(labels
        .iter()
        .zip(&lines)
        .zip(map.data())
        .flat_map(|((&l, &line), &h)| {
            let c = if line { Vec3::splat(0.08) } else { hue(l) * (0.55 + 0.45 * (h - lo) / span) };
            c.to_array()
        })
        .collect())
}

/// A well-spread colour for a label (golden-ratio hues at full saturation).
fn hue(label: u32) -> Vec3 {
    let h = (label as f32 * 0.618_034).fract() * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    match h as u32 {
        0 => Vec3::new(1.0, x, 0.0),
        1 => Vec3::new(x, 1.0, 0.0),
        2 => Vec3::new(0.0, 1.0, x),
        3 => Vec3::new(0.0, x, 1.0),
        4 => Vec3::new(x, 0.0, 1.0),
        _ => Vec3::new(1.0, 0.0, x),
    }
    .lerp(Vec3::ONE, 0.25)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> DemoParams {
        DemoParams { iterations: 5, ..DemoParams::default() }
    }

    #[test]
    fn an_edited_colour_ramp_recolours_the_terrain() {
        let mut s = DemoScene::build(&small()).unwrap();
        let before = terrain_geometry(&s).data().color(0).unwrap();
        let red = ColorRamp::new(vec![(0.0, Vec3::X), (1.0, Vec3::X)]).unwrap();
        let p = DemoParams { ramp: red, ..small() };
        assert!(s.needs_job(&p), "a new ramp is a new terrain mesh");
        s.apply(&p).unwrap();
        let g = terrain_geometry(&s);
        assert!((0..g.vertex_count()).all(|i| g.data().color(i).unwrap().truncate() == Vec3::X));
        assert_ne!(before.truncate(), Vec3::X);
    }

    #[test]
    fn an_opaque_filled_terrain_culls_its_back_faces_and_others_show_both_sides() {
        let cull = |p: &DemoParams| appearance_for(p).polygon.map(|a| a.cull_face);
        assert_eq!(cull(&small()), Some(CullFace::Back));
        assert_eq!(cull(&DemoParams { transparency: 0.5, ..small() }), Some(CullFace::None));
        assert_eq!(cull(&DemoParams { polygon_mode: PolygonMode::Line, ..small() }), Some(CullFace::None));
    }

    fn terrain_geometry(s: &DemoScene) -> &GeometryArray {
        let NodeKind::Shape3D(shape) = s.universe.node_kind(s.terrain).unwrap() else { panic!("not a shape") };
        s.universe.geometry(shape.geometries[0]).unwrap()
    }

    #[test]
    fn a_dem_file_replaces_the_generated_terrain() {
        let dem =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../terrain/tests/data/jacksboro_fault_dem.npy");
        let s = DemoScene::build(&DemoParams { terrain_file: Some(dem.clone()), ..small() }).unwrap();
        assert_eq!((s.map.width(), s.map.height()), (403, 344), "the DEM, not a 33 × 33 fractal");
        assert_eq!(terrain_geometry(&s).vertex_count(), 403 * 344);
        let missing = DemoParams { terrain_file: Some(dem.with_file_name("missing.npy")), ..small() };
        assert!(DemoScene::build(&missing).is_err(), "a missing file is an error, not a panic");
    }

    /// Heights past what f32 vertices draw are refused with the reason; the largest drawn are drawn.
    #[test]
    fn heights_past_the_drawable_range_are_an_error() {
        let relief = |i: usize| (i % 7) as f32;
        for (base, ok) in [(-MAX_HEIGHT + 10.0, true), (1e10, false), (-3e38, false)] {
            let map = HeightMap::new(9, 9, (0..81).map(|i| base + relief(i)).collect(), 1.0).unwrap();
            let path = std::env::temp_dir().join(format!("viewer-heights-{}-{base}.npy", std::process::id()));
            terrain::io::save(&map, &path).unwrap();
            let water = WaterDemo { warmup_s: 0.1, capacity: 100, ..WaterDemo::default() };
            let built = DemoScene::build(&DemoParams { terrain_file: Some(path.clone()), water, ..small() });
            std::fs::remove_file(&path).unwrap();
            match built {
                Ok(_) => assert!(ok, "{base} m drawn"),
                Err(e) => {
                    assert!(!ok, "{base} m: {e}");
                    assert!(e.to_string().contains("the viewer draws heights within"), "{e}");
                }
            }
        }
    }

    #[test]
    fn on_a_map_wider_than_the_water_holds_it_rains_on_the_central_window() {
        // 4105 × 9 vertices: a valley along z, so that drops run into lakes on the window's middle row.
        let (w, h) = (WATER_SIDE_MAX + 8, 9);
        let heights = (0..w * h).map(|i| ((i / w) as f32 - 4.0).abs() + 0.001 * (i % w) as f32).collect();
        let map = HeightMap::new(w, h, heights, 1.0).unwrap();
        assert_eq!(water_window(&map), (4, 0, WATER_SIDE_MAX, 9));
        assert_eq!(water_cell(&map, 4, 0), Some(0));
        assert_eq!(water_cell(&map, 5, 2), Some(2 * WATER_SIDE_MAX + 1));
        assert_eq!(water_cell(&map, 3, 0), None, "left of the window");
        assert_eq!(water_cell(&map, 4 + WATER_SIDE_MAX, 0), None, "right of it");
        let small_map = HeightMap::flat(65, 33, 0.0).unwrap();
        assert_eq!(water_window(&small_map), (0, 0, 65, 33), "a map the water holds is simulated whole");
        let path = std::env::temp_dir().join(format!("viewer-wide-{}.npy", std::process::id()));
        terrain::io::save(&map, &path).unwrap();
        let water = WaterDemo { warmup_s: 1.0, capacity: 2000, ..WaterDemo::default() };
        let s = DemoScene::build(&DemoParams { terrain_file: Some(path.clone()), water, ..small() }).unwrap();
        std::fs::remove_file(&path).unwrap();
        let run = s.water.as_ref().unwrap().run.borrow();
        assert_eq!((run.sim.map().width(), run.sim.map().height()), (WATER_SIDE_MAX, 9));
        assert_eq!(run.sim.map().data()[0], map.at(4, 0), "the window's first vertex");
        let NodeKind::TransformGroup(t) = s.universe.node_kind(s.water_root).unwrap() else { panic!("a transform") };
        assert_eq!(t.translation(), Vec3::new(4.0, 0.0, 0.0), "the water placed on its window");
        assert!(run.sim.balance().emitted.drops > 0 && run.sim.balance().is_balanced());
        drop(run);
        assert_eq!(s.water_status().unwrap().window, Some((WATER_SIDE_MAX, 9)));
    }

    #[test]
    fn appearance_changes_apply_in_place() {
        let mut s = DemoScene::build(&small()).unwrap();
        let before = s.terrain;
        let p = DemoParams {
            polygon_mode: PolygonMode::Line,
            shading: ShadeModel::Gouraud,
            transparency: 0.4,
            spin: true,
            ..small()
        };
        s.apply(&p).unwrap();
        assert_eq!(s.terrain, before, "the terrain is kept");
        let a = s.universe.appearance(s.appearance).unwrap();
        assert_eq!(a.polygon.unwrap().mode, PolygonMode::Line);
        assert_eq!(a.coloring.unwrap().shade_model, ShadeModel::Gouraud);
        assert_eq!(a.transparency.unwrap().transparency, 0.4);
    }

    #[test]
    fn terrain_changes_swap_the_terrain_and_free_the_old_geometry() {
        let mut s = DemoScene::build(&small()).unwrap();
        let NodeKind::Shape3D(old) = s.universe.node_kind(s.terrain).unwrap().clone() else { panic!() };
        let heights = s.map.data().to_vec();
        s.apply(&DemoParams { iterations: 6, ..small() }).unwrap();
        assert_eq!(s.map.width(), 65);
        assert_eq!(terrain_geometry(&s).vertex_count(), 65 * 65);
        assert!(s.universe.geometry(old.geometries[0]).is_err(), "the old geometry was removed");
        s.universe.check_invariants().unwrap();
        let water = s.water.as_ref().expect("it rains");
        assert_eq!(water.run.borrow().sim.map().width(), 65, "the water was rebuilt on the new terrain");
        s.apply(&DemoParams { morphology: Some(MorphOp::Erosion), ..small() }).unwrap();
        assert!(s.map.data().iter().zip(&heights).all(|(e, h)| e <= h), "erosion lowers or keeps every height");
        assert!(s.map.data() != heights.as_slice());
    }

    #[test]
    fn the_terrain_by_level_of_detail_draws_chunks_picks_and_swaps_cleanly() {
        let lod = DemoParams { lod: true, iterations: 7, ..small() };
        let mut s = DemoScene::build(&lod).unwrap();
        s.set_viewport(320, 180);
        s.universe.tick(0, &[]).unwrap();
        let stats = s.lod.as_ref().expect("drawn by level of detail").borrow().stats();
        assert!(stats.chunks > 0 && stats.triangles > 0, "{stats:?}");
        // The cursor over the middle reads the full grid's height there, through the chunks.
        let info = crate::hover::Hover::default().probe(&s, (320, 180), (160.0, 90.0)).unwrap().unwrap();
        let surface = terrain::grid::surface_at(&s.map, info.map.0, info.map.1).unwrap();
        assert!((info.height - surface.height).abs() < 1e-4);
        // Basins colour the chunks too.
        s.apply(&DemoParams { basins: true, ..lod.clone() }).unwrap();
        s.universe.tick(20, &[]).unwrap();
        assert!(s.lod.is_some());
        // Back to the full mesh: every chunk and its geometry is gone.
        let chunks = s.universe.children(s.terrain).unwrap().to_vec();
        s.apply(&DemoParams { lod: false, ..small() }).unwrap();
        assert!(s.lod.is_none() && chunks.iter().all(|c| s.universe.node_kind(*c).is_err()));
        assert_eq!(terrain_geometry(&s).vertex_count(), 33 * 33);
        s.universe.check_invariants().unwrap();
    }

    #[test]
    fn an_animated_morph_follows_its_alpha_and_stops_at_the_slider() {
        let p = DemoParams { iterations: 5, morph_seed: Some(7), morph_animate: true, morph_period_s: 2.0, ..small() };
        let mut s = DemoScene::build(&p).unwrap();
        let weights = |s: &DemoScene| match s.universe.node_kind(s.terrain).unwrap() {
            NodeKind::Morph(m) => m.weights.clone(),
            _ => panic!("a Morph"),
        };
        let close = |a: Vec<f32>, b: [f32; 2]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-3);
        s.universe.tick(0, &[]).unwrap();
        s.universe.tick(16, &[]).unwrap();
        // 0 → 1 over one second, back over the next.
        for (t, w) in [(500, [0.5, 0.5]), (1000, [0.0, 1.0]), (1500, [0.5, 0.5]), (2250, [0.75, 0.25])] {
            s.universe.tick(t, &[]).unwrap();
            assert!(close(weights(&s), w), "at {t} ms: {:?}, not {w:?}", weights(&s));
        }
        // Stopped: the slider's weight, and the clock no longer moves it.
        s.apply(&DemoParams { morph_animate: false, morph_weight: 0.1, ..p.clone() }).unwrap();
        s.universe.tick(2500, &[]).unwrap();
        assert!(close(weights(&s), [0.9, 0.1]), "{:?}", weights(&s));
        // Again, with another period (on the same clock): 3 s into a 4 s cycle is half-way down.
        s.apply(&DemoParams { morph_period_s: 4.0, ..p.clone() }).unwrap();
        s.universe.tick(2750, &[]).unwrap();
        s.universe.tick(3000, &[]).unwrap();
        assert!(close(weights(&s), [0.5, 0.5]), "{:?}", weights(&s));
        s.universe.check_invariants().unwrap();
    }

    #[test]
    fn the_thesis_tools_generate_colour_and_morph() {
        let base = DemoParams { iterations: 6, ..small() };
        let mut s = DemoScene::build(&base).unwrap();
        let midpoint = s.map.data().to_vec();
        s.apply(&DemoParams { method: FractalMethod::DiamondSquare, ..base.clone() }).unwrap();
        assert_ne!(s.map.data(), midpoint.as_slice(), "diamond-square makes another terrain");
        // Basins by each method: the scene's colours are that method's basins.
        let colours = |s: &DemoScene| terrain_geometry(s).data().colors().unwrap().to_vec();
        for method in [WatershedMethod::RainLowest, WatershedMethod::RainSteepest, WatershedMethod::Flooding] {
            s.apply(&DemoParams { basins: true, watershed: method, ..base.clone() }).unwrap();
            let want = basin_colors(&s.map, method).unwrap();
            let got = colours(&s);
            let stride = got.len() / s.map.data().len();
            let same = (0..s.map.data().len()).all(|k| got[stride * k..stride * k + 3] == want[3 * k..3 * k + 3]);
            assert!(same, "{method:?}: the scene shows that method's basins");
        }
        // Depressions tinted: the vertices under the filled map's lakes turn bluer, the others keep the ramp.
        s.apply(&base).unwrap();
        let plain = colours(&s);
        s.apply(&DemoParams { lakes_tinted: true, ..base.clone() }).unwrap();
        let tinted = colours(&s);
        let filled = terrain::depressions::fill_depressions(&s.map);
        let wet: Vec<bool> = filled.data().iter().zip(s.map.data()).map(|(f, h)| f > h).collect();
        assert!(wet.iter().any(|w| *w), "a fractal has depressions");
        let stride = plain.len() / wet.len();
        for (k, w) in wet.iter().enumerate() {
            let (a, b) = (&plain[stride * k..stride * k + 3], &tinted[stride * k..stride * k + 3]);
            if *w {
                assert!(b[2] - b[0] > a[2] - a[0], "vertex {k} is bluer");
            } else {
                assert!(a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6), "vertex {k} keeps its colour");
            }
        }
        // Morphing: a Morph of the two terrains; the weight changes in place.
        let morph = DemoParams { morph_seed: Some(7), morph_weight: 0.25, ..base.clone() };
        s.apply(&morph).unwrap();
        let NodeKind::Morph(m) = s.universe.node_kind(s.terrain).unwrap().clone() else { panic!("a Morph") };
        assert_eq!((m.geometries.len(), m.weights.clone()), (2, vec![0.75, 0.25]));
        let half = DemoParams { morph_weight: 0.5, ..morph.clone() };
        assert!(!s.needs_job(&half), "a weight is set in place");
        s.apply(&half).unwrap();
        let NodeKind::Morph(m) = s.universe.node_kind(s.terrain).unwrap() else { panic!() };
        assert_eq!(m.weights, vec![0.5, 0.5]);
        s.apply(&base).unwrap();
        assert!(matches!(s.universe.node_kind(s.terrain).unwrap(), NodeKind::Shape3D(_)));
        s.universe.check_invariants().unwrap();
    }

    #[test]
    fn the_water_runs_on_the_clock_and_follows_the_panel() {
        let mut s = DemoScene::build(&small()).unwrap();
        let warm = s.water_status().unwrap();
        assert!(warm.live > 0 && warm.balance.is_balanced() && (warm.time - 6.0).abs() < 1e-3, "{warm:?}");
        for f in 0..=30 {
            s.universe.tick(f * 1000 / 30, &[]).unwrap();
        }
        let run = s.water_status().unwrap();
        assert!((run.time - 7.0).abs() < 0.02 + 1e-9, "a second of the clock is a second of rain: {}", run.time);
        // Lake figures counted earlier are taken as they are (the window counts them a few times a second); the
        // rest is this frame's.
        let counted = run.lakes.expect("lakes on");
        let kept = s.water_status_reusing(Some((7, 1, 2.5, 9.0))).unwrap();
        assert_eq!((kept.lakes, kept.balance, kept.time), (Some((7, 1, 2.5, 9.0)), run.balance, run.time));
        assert_eq!(s.water_status_reusing(None).unwrap().lakes, Some(counted), "counted again");
        let g = s.water.as_ref().unwrap().geometry;
        assert_eq!(s.universe.geometry(g).unwrap().valid_count(), run.live);
        // Physics change in place; pause stops it; a reset clears it.
        let mut p = s.params.clone();
        p.water.mu = 0.4;
        p.water.paused = true;
        s.apply(&p).unwrap();
        assert_eq!(s.water.as_ref().unwrap().run.borrow().sim.params().friction, 0.4);
        // The drops' interaction switches on in place, the water kept.
        let before = s.water_status().unwrap().balance.emitted.drops;
        p.water.interact = Some(4);
        assert!(!s.needs_job(&p));
        s.apply(&p).unwrap();
        {
            let run = s.water.as_ref().unwrap().run.borrow();
            assert_eq!(run.sim.params().interaction, Some(water::Interaction { iterations: 4 }));
            assert_eq!(run.sim.balance().emitted.drops, before, "nothing was cleared");
        }
        // Lakes of particles likewise.
        p.water.pool_particles = true;
        s.apply(&p).unwrap();
        assert_eq!(
            s.water.as_ref().unwrap().run.borrow().sim.params().lake_mode,
            water::LakeMode::Particles { convert_at_rest: true }
        );
        for f in 31..=60 {
            s.universe.tick(f * 1000 / 30, &[]).unwrap();
        }
        assert_eq!(s.water_status().unwrap().time, run.time, "paused");
        p.water.resets += 1;
        p.water.paused = false;
        p.water.warmup_s = 0.0;
        s.apply(&p).unwrap();
        assert_eq!(s.water_status().unwrap().balance.emitted.drops, 0, "reset");
        p.water.rain = false;
        s.apply(&p).unwrap();
        assert!(s.water.is_none());
        s.universe.check_invariants().unwrap();
    }

    #[test]
    fn colour_by_phase_switches_live_without_clearing_the_water() {
        let mut s = DemoScene::build(&small()).unwrap();
        let emitted = s.water_status().unwrap().balance.emitted.drops;
        let mut p = s.params.clone();
        p.water.color_by_phase = true;
        s.apply(&p).unwrap();
        assert_eq!(s.water_status().unwrap().balance.emitted.drops, emitted, "the same drops");
        let w = s.water.as_ref().unwrap();
        let run = w.run.borrow();
        let g = s.universe.geometry(w.geometry).unwrap();
        let colors = g.data().colors().unwrap();
        for (i, phase) in run.sim.drops().phase.iter().enumerate() {
            assert_eq!(colors[3 * i..3 * i + 3], water::scene::PHASE_COLORS[*phase as usize].to_array());
        }
        assert!(!s.universe.appearance(w.appearance).unwrap().rendering.unwrap().ignore_vertex_colors);
    }

    #[test]
    fn basin_colouring_paints_basins_and_lines() {
        let s = DemoScene::build(&DemoParams { basins: true, ..small() }).unwrap();
        let g = terrain_geometry(&s);
        let colors: std::collections::HashSet<[u32; 3]> =
            (0..g.vertex_count()).map(|i| g.data().color(i).unwrap().truncate().to_array().map(f32::to_bits)).collect();
        let (labels, minima) = rain_watershed(&s.map, Drain::Lowest);
        assert!(minima.len() > 1, "a fractal has several basins");
        assert!(colors.len() > minima.len(), "shaded hues per basin");
        let lines = watershed_lines(&labels, s.map.width());
        let i = lines.iter().position(|l| *l).unwrap();
        assert_eq!(g.data().color(i).unwrap().truncate(), Vec3::splat(0.08));
    }

    #[test]
    fn spin_turns_the_terrain_a_quarter_in_fifteen_seconds() {
        let mut s = DemoScene::build(&DemoParams { spin: true, ..small() }).unwrap();
        s.universe.tick(0, &[]).unwrap();
        s.universe.tick(15_000, &[]).unwrap();
        let x = s.universe.transform(s.turntable).unwrap().matrix().transform_vector3(Vec3::X);
        assert!((x - Vec3::new(0.0, 0.0, -1.0)).length() < 1e-3, "x axis turned to {x}");
        s.apply(&small()).unwrap();
        s.universe.tick(30_000, &[]).unwrap();
        let y = s.universe.transform(s.turntable).unwrap().matrix().transform_vector3(Vec3::X);
        assert!((y - x).length() < 1e-6, "stopped spinning when switched off");
    }

    #[test]
    fn the_terrain_is_world_sized_at_every_resolution() {
        for it in [4, 6] {
            let s = DemoScene::build(&DemoParams { iterations: it, ..DemoParams::default() }).unwrap();
            let mut u = s.universe;
            u.update();
            let b = u.bounds(s.terrain).unwrap();
            let world = b.transformed(&u.local_to_vworld(s.terrain).unwrap()).to_box();
            assert!((world.upper.x - world.lower.x - WORLD_SIZE).abs() < 1e-2, "{world:?}");
        }
    }
}
