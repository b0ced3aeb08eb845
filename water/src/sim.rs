//! The simulation: emitters, the drop store and the step that moves every drop through its life —
//! emitted → [`Air`](Phase::Air) (falling with drag and wind) → contact → [`Ground`](Phase::Ground) (runoff) →
//! settled in a pit, or off the map.
//!
//! The positions live outside, in the by-reference coordinate array a renderer draws: [`Simulation::step`] takes
//! it as `&mut [f32]` and writes it in place. Drops are processed in fixed chunks in parallel (rayon); each drop's
//! update depends only on itself, results are gathered in chunk order, and every random number is keyed by the
//! drop's emission, so the same parameters, seed and steps give bit-identical results on any thread count.

use std::sync::Arc;

use rayon::prelude::*;
use terrain::HeightMap;
use terrain::facet::{SegmentContact, Skyline, facet_at, segment_contact};
use terrain::lakes::LakeTree;

use crate::drops::{Drops, Phase};
use crate::emit::{
    Diameter, Draws, Emitter, Intensity, MP_CLASSES, PointSource, RainEmitter, Region, Schedule, StartHeight, Streams,
    mp_class, mp_class_diameter,
};
use crate::error::{Result, WaterError};
use crate::fall::{FallConstants, fall_step};
use crate::grid_hash::NeighbourGrid;
use crate::lakes::Lakes;
use crate::merge::{
    contact_radius, merged_diameter, overlapping_pairs, partition, ring_radius, splash_velocities, weber,
};
use crate::params::{LakeMode, Merge, WaterParams};
use crate::pits::Pits;
use crate::runoff::{RunoffContext, general_step, ground_step};
use crate::stats::{Balance, Event, EventKind, StepReport};
use crate::wind::WindField;

mod interaction;
mod lanes;
mod merging;
mod phase_lists;
mod place_order;
mod pool;

/// Drops per parallel chunk (a fixed size, so the split does not depend on the thread count).
const CHUNK: usize = 4096;
// A chunk's quanta sum fits in u32 (`count_phases`).
const _: () = assert!(CHUNK as u64 * u16::MAX as u64 <= u32::MAX as u64);

/// The random stream of splashes and breaks (emitters use streams 0 to 254).
const SPLASH_STREAM: u64 = 1 << 32;

/// Every this many steps the store is reordered by place, so that neighbouring drops read neighbouring heights.
const SORT_EVERY: u64 = 32;

/// The store is reordered only when at least one drop in this many is on the ground: the grounded drops read the
/// height map every step, the falling ones only near the ground (a store of falling drops gains nothing by it).
const SORT_GROUNDED: u64 = 16;

/// A drop's runtime state of one emitter.
#[derive(Clone, Debug)]
struct Source {
    emitter: Emitter,
    /// Emissions made (the next emission index).
    emitted: u64,
    /// Rate emitters: drops per second.
    rate: f64,
    /// Finite and recycled systems: start times in rising order with their emission index.
    times: Vec<(f32, u32)>,
    next: usize,
    /// Drops to re-create (recycled systems), and how many were re-created so far.
    pending: u64,
    recycled: u64,
    /// The region, clipped to the map.
    region: Region,
    /// First size class of the emitter.
    class0: u8,
}

/// The rain/runoff simulation on one height map.
#[derive(Clone, Debug)]
pub struct Simulation {
    map: HeightMap,
    params: WaterParams,
    sources: Vec<Source>,
    /// Diameter (mm) and terminal velocity of each size class.
    classes: Vec<(f32, f32)>,
    drops: Drops,
    streams: Streams,
    wind: WindField,
    pits: Pits,
    time: f64,
    steps: u64,
    next_id: u32,
    balance: Balance,
    events: Vec<Event>,
    events_dropped: u64,
    map_top: f32,
    skyline: Skyline,
    lakes: Option<Lakes>,
    /// Lake nodes whose level changed since [`Simulation::take_lake_changes`].
    lake_changes: Vec<usize>,
    /// While the removals of a substep run: settled drops' (pit, quanta), poured together after them.
    batch_pours: bool,
    pending_pours: Vec<(usize, u64)>,
    /// The reordering by place, its buffers kept from one reordering to the next: the sort's, a spare store the
    /// fields are gathered into (then exchanged with the store's), and the positions' gather.
    place: (place_order::PlaceOrder, Drops, Vec<[f32; 3]>),
    /// Counts resets: a consumer drawing lakes starts again when it changes.
    epoch: u64,
    /// Substeps taken (keys the splashes' random numbers).
    substeps: u64,
    /// The neighbour grid of merging.
    grid: NeighbourGrid,
    /// The interaction's solver (its buffers kept from step to step), made for the parameters it holds.
    pbf: Option<crate::pbf::Pbf>,
    /// The solver of the pooled particles ([`LakeMode::Particles`]), likewise.
    pool: Option<crate::pbf::Pbf>,
    /// Tests: every drop through the full update, none through the first pass's lanes.
    #[cfg(test)]
    lanes_off: bool,
}

/// What happens to a drop in a step.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Fate {
    Stays,
    Left,
    Settled(usize),
    /// Its last quantum soaked into the ground.
    Infiltrated,
}

/// Everything a drop's update reads.
struct Ctx<'a> {
    map: &'a HeightMap,
    params: &'a WaterParams,
    consts: &'a [FallConstants],
    wind: &'a WindField,
    pits: &'a Pits,
    skyline: &'a Skyline,
    lakes: Option<&'a Lakes>,
    runoff: RunoffContext<'a>,
    time: f64,
    merge: Option<&'a Merge>,
    classes: &'a [(f32, f32)],
    /// [`LakeMode::Particles`]: a drop reaching its pit's minimum, or still long enough, is pooled this far above
    /// the ground (the particle radius) instead of settling.
    pool_radius: Option<f32>,
}

impl Ctx<'_> {
    /// The pit of the lake whose water (x, y, z) is in, if any: the lake flooding the nearest vertex, with (x, z)
    /// below its level.
    #[inline]
    fn lake_under(&self, p: glam::Vec3) -> Option<usize> {
        self.lake_at(self.pits.vertex_near(p.x, p.z)?, p.y)
    }

    /// [`Ctx::lake_under`] for a point at height `y` whose nearest vertex is `v`.
    #[inline]
    fn lake_at(&self, v: usize, y: f32) -> Option<usize> {
        let lakes = self.lakes?;
        if y >= lakes.level_bound() || !lakes.maybe_wet(v) {
            return None;
        }
        let (_, level) = lakes.at_cell(v, self.map.data()[v])?;
        if y < level { self.pits.basin_of(v) } else { None }
    }
}

/// One drop's mutable fields.
struct DropRef<'a> {
    pos: &'a mut [f32; 3],
    vel: &'a mut [f32; 3],
    phase: &'a mut Phase,
    still_ms: &'a mut u16,
    id: u32,
    class: u8,
    quanta: &'a mut u16,
    soak: &'a mut u16,
}

/// What one chunk's pass produced.
#[derive(Default)]
struct ChunkOut {
    removed: Vec<(usize, Fate)>,
    events: Vec<Event>,
    capped: u64,
    /// The normal impact speed of a splash the drop being advanced owes (taken by the caller).
    splash: Option<f32>,
    /// Drops that splash, with their normal impact speed, in index order.
    splashes: Vec<(usize, f32)>,
    /// Quanta soaked into the ground.
    infiltrated: u64,
}

impl Simulation {
    /// A simulation on `map` (at least 2 × 2 vertices) with `params` and no emitter yet.
    ///
    /// ```
    /// use water::*;
    /// let map = terrain::HeightMap::flat(33, 33, 0.0)?;
    /// let mut sim = Simulation::new(&map, WaterParams { capacity: 1000, ..WaterParams::default() })?;
    /// sim.add_emitter(Emitter::Rain(RainEmitter {
    ///     schedule: Schedule::Rate(Intensity::DropsPerSecond(600.0)),
    ///     ..RainEmitter::default()
    /// }))?;
    /// let mut positions = sim.new_positions();
    /// for _ in 0..60 {
    ///     sim.step(&mut positions, 1.0 / 60.0)?;
    /// }
    /// assert_eq!(sim.balance().emitted.drops, 600, "floor(rate · t) drops by t = 1 s");
    /// assert!(sim.balance().is_balanced());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(map: &HeightMap, params: WaterParams) -> Result<Simulation> {
        params.validate()?;
        if map.width() < 2 || map.height() < 2 {
            return Err(WaterError::Terrain(terrain::TerrainError::InvalidParameter {
                name: "map",
                reason: format!("a {}×{} map has no cell; water needs at least 2×2", map.width(), map.height()),
            }));
        }
        let streams = Streams::new(params.seed);
        let c = map.cell_size();
        let extent = [c * (map.width() - 1) as f32, c * (map.height() - 1) as f32];
        let wind = WindField::new(params.wind, extent, &streams);
        let lakes = params.lakes.then(|| Lakes::new(Arc::new(LakeTree::new(map)), params.quantum));
        // The pits from the lake tree's watershed when there is one (the same rain watershed).
        let pits = match &lakes {
            Some(l) => {
                let m = l.tree().merge_tree();
                Pits::from_watershed(map, m.labels.clone(), &m.minima)
            }
            None => Pits::new(map),
        };
        Ok(Simulation {
            lakes,
            lake_changes: Vec::new(),
            batch_pours: false,
            pending_pours: Vec::new(),
            place: Default::default(),
            epoch: 0,
            substeps: 0,
            grid: NeighbourGrid::default(),
            pbf: None,
            pool: None,
            #[cfg(test)]
            lanes_off: false,
            pits,
            map_top: map.min_max().1,
            map: map.clone(),
            drops: Drops::with_capacity(params.capacity),
            params,
            sources: Vec::new(),
            classes: Vec::new(),
            streams,
            wind,
            time: 0.0,
            steps: 0,
            next_id: 0,
            balance: Balance::default(),
            events: Vec::new(),
            events_dropped: 0,
            skyline: Skyline::new(map, 2),
        })
    }

    /// Adds an emitter (at most 255); its region is clipped to the map and must keep some area.
    pub fn add_emitter(&mut self, emitter: Emitter) -> Result<usize> {
        if self.sources.len() >= 255 {
            return Err(WaterError::InvalidParameter { name: "emitters", reason: "at most 255".into() });
        }
        let c = self.map.cell_size();
        let extent = [c * (self.map.width() - 1) as f32, c * (self.map.height() - 1) as f32];
        let whole = Region { x0: 0.0, z0: 0.0, x1: extent[0], z1: extent[1] };
        let (diameters, region, rate) = match &emitter {
            Emitter::Rain(r) => {
                r.validate()?;
                let region = clip_region(r.region.unwrap_or(whole), extent)?;
                let diameters: Vec<f32> = match r.diameter {
                    Diameter::Fixed(d) => vec![d],
                    Diameter::MarshallPalmer { .. } => (0..MP_CLASSES).map(mp_class_diameter).collect(),
                };
                let area = ((region.x1 - region.x0) as f64) * ((region.z1 - region.z0) as f64);
                let parcel = r.quanta as f64 * self.params.quantum;
                let rate = match r.schedule {
                    Schedule::Rate(Intensity::MmPerHour(mm)) => mm as f64 / 3.6e6 * area / parcel,
                    Schedule::Rate(Intensity::DropsPerSecond(n)) => n as f64,
                    _ => 0.0,
                };
                (diameters, region, rate)
            }
            Emitter::Point(p) => {
                p.validate()?;
                (vec![p.diameter], whole, p.rate as f64)
            }
        };
        if !rate.is_finite() || rate > 1e9 {
            return Err(WaterError::InvalidParameter {
                name: "rate",
                reason: format!("{rate} drops per second (check the parcel volume: quanta × quantum)"),
            });
        }
        if self.classes.len() + diameters.len() > 256 {
            return Err(WaterError::InvalidParameter { name: "diameter", reason: "more than 256 size classes".into() });
        }
        let class0 = self.classes.len() as u8;
        for d in diameters {
            let vt = self.params.drag.terminal_velocity(d, self.params.gravity)?;
            self.classes.push((d, vt));
        }
        let index = self.sources.len() as u64;
        let times = match &emitter {
            Emitter::Rain(RainEmitter {
                schedule: Schedule::Finite { drops, seconds } | Schedule::Recycle { drops, seconds },
                ..
            }) => {
                if *drops > crate::params::MAX_CAPACITY as u64 {
                    return Err(WaterError::InvalidParameter {
                        name: "drops",
                        reason: format!("{drops} is above 2²⁴ for one finite system"),
                    });
                }
                let mut c = self.streams.cursor(index);
                let mut t: Vec<(f32, u32)> = (0..*drops).map(|k| (c.draws(k).uniform(0) * seconds, k as u32)).collect();
                t.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                t
            }
            _ => Vec::new(),
        };
        self.sources.push(Source {
            emitter,
            emitted: 0,
            rate,
            times,
            next: 0,
            pending: 0,
            recycled: 0,
            region,
            class0,
        });
        Ok(self.sources.len() - 1)
    }

    /// The parameters.
    pub fn params(&self) -> &WaterParams {
        &self.params
    }

    /// The height map.
    pub fn map(&self) -> &HeightMap {
        &self.map
    }

    /// The drop store (live drops at the front).
    pub fn drops(&self) -> &Drops {
        &self.drops
    }

    /// Live drops.
    pub fn live(&self) -> usize {
        self.drops.len()
    }

    /// The simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The water balance so far (drops and quanta by where they are).
    pub fn balance(&self) -> &Balance {
        &self.balance
    }

    /// The pits and the quanta settled in each.
    pub fn pits(&self) -> &Pits {
        &self.pits
    }

    /// The lakes (with lakes on).
    pub fn lakes(&self) -> Option<&Lakes> {
        self.lakes.as_ref()
    }

    fn active_lakes_mut(&mut self) -> Option<&mut Lakes> {
        self.lakes.as_mut().filter(|_| self.params.lakes)
    }

    /// The lake nodes whose level changed since the last call (each once, rising node order), for a consumer that
    /// redraws them.
    pub fn take_lake_changes(&mut self) -> Vec<usize> {
        let mut c = std::mem::take(&mut self.lake_changes);
        c.sort_unstable();
        c.dedup();
        c
    }

    /// How many times the simulation was reset (a consumer of lake changes starts again when it changes).
    pub fn epoch(&self) -> u64 {
        self.epoch
    }

    /// Pours `quanta` of water straight into the lake of pit `pit` (lakes on), counted as emitted and then in
    /// lakes (or off the map for what spills out): for filling lakes without drops, as Fill–Spill–Merge's
    /// examples do.
    pub fn pour(&mut self, pit: usize, quanta: u64) -> Result<()> {
        let Some(lakes) = self.lakes.as_mut() else {
            return Err(WaterError::InvalidParameter { name: "lakes", reason: "lakes are off".into() });
        };
        if pit >= lakes.tree().pits() {
            return Err(WaterError::InvalidParameter {
                name: "pit",
                reason: format!("{pit} is not one of the {} pits", lakes.tree().pits()),
            });
        }
        let out = lakes.pour(pit, quanta);
        self.balance.emitted.quanta += quanta;
        self.balance.off_map.quanta += out;
        self.lake_changes.extend(lakes.refresh());
        self.balance.in_lakes.quanta = lakes.stored();
        Ok(())
    }

    /// The impact events of the last step (contacts, settles, departures), at most `max_events`.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// Events of the last step left out by the cap.
    pub fn events_dropped(&self) -> u64 {
        self.events_dropped
    }

    /// The size classes: diameter (mm) and terminal velocity (m/s).
    pub fn classes(&self) -> &[(f32, f32)] {
        &self.classes
    }

    /// A positions array for this simulation's capacity (3 floats a drop).
    pub fn new_positions(&self) -> Vec<f32> {
        vec![0.0; 3 * self.params.capacity]
    }

    /// Changes the physics (friction, wind, runoff model, settling, …) without touching the drops. The capacity
    /// and the seed stay as they are.
    pub fn set_physics(&mut self, params: WaterParams) -> Result<()> {
        let params = WaterParams {
            capacity: self.params.capacity,
            seed: self.params.seed,
            quantum: self.params.quantum,
            ..params
        };
        params.validate()?;
        for (d, vt) in &mut self.classes {
            *vt = params.drag.terminal_velocity(*d, params.gravity)?;
        }
        if params.lakes && self.lakes.is_none() {
            self.lakes = Some(Lakes::new(Arc::new(LakeTree::new(&self.map)), self.params.quantum));
        }
        if params.wind != self.params.wind {
            let c = self.map.cell_size();
            let extent = [c * (self.map.width() - 1) as f32, c * (self.map.height() - 1) as f32];
            self.wind = WindField::new(params.wind, extent, &self.streams);
        }
        self.params = params;
        Ok(())
    }

    /// Advances the simulation by `dt` seconds (split into equal substeps of at most `dt_max`), writing the drops'
    /// positions in `positions` (which must hold 3 × capacity floats and be the array of the previous steps).
    /// Returns the live count and the changed vertex range. A step longer than 1 s, or not positive and finite,
    /// is refused.
    pub fn step(&mut self, positions: &mut [f32], dt: f32) -> Result<StepReport> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(WaterError::InvalidParameter { name: "dt", reason: format!("{dt} is not a positive time") });
        }
        if dt > 1.0 {
            return Err(WaterError::StepTooLong { dt });
        }
        let needed = 3 * self.params.capacity;
        if positions.len() < needed {
            return Err(WaterError::PositionsTooShort { len: positions.len(), needed });
        }
        let started = std::time::Instant::now();
        let substeps = (dt / self.params.dt_max).ceil().max(1.0) as u32;
        let h = dt / substeps as f32;
        self.events.clear();
        self.events_dropped = 0;
        let mut report = StepReport { substeps, ..StepReport::default() };
        for _ in 0..substeps {
            report.capped += self.substep(positions, h);
        }
        self.count_phases();
        let evaporation = self.params.evaporation as f64;
        if let Some(l) = self.active_lakes_mut() {
            let q = l.evaporate(evaporation, dt as f64);
            self.balance.evaporated.quanta += q;
        }
        if let Some(l) = &mut self.lakes {
            let changed = l.refresh();
            self.lake_changes.extend(changed);
            self.balance.in_lakes.quanta = l.stored();
        }
        self.steps += 1;
        let grounded = self.balance.on_ground.drops + self.balance.resting.drops;
        if self.steps.is_multiple_of(SORT_EVERY)
            && self.drops.len() > 2 * CHUNK
            && grounded * SORT_GROUNDED >= self.drops.len() as u64
        {
            self.sort_by_place(positions);
        }
        report.live = self.drops.len();
        // Every live drop may have moved, and removals moved drops into freed slots.
        report.changed = 0..report.live;
        report.seconds = started.elapsed().as_secs_f64();
        Ok(report)
    }

    /// One substep of length `h`; returns how many drops used up their splits.
    fn substep(&mut self, positions: &mut [f32], h: f32) -> u64 {
        let t0 = self.time;
        self.wind.sample(t0);
        let consts: Vec<FallConstants> =
            self.classes.iter().map(|&(_, vt)| FallConstants::new(vt, self.params.gravity, h)).collect();
        let n = self.drops.len();
        let outs: Vec<ChunkOut> = {
            let ctx = Ctx {
                map: &self.map,
                params: &self.params,
                consts: &consts,
                wind: &self.wind,
                pits: &self.pits,
                skyline: &self.skyline,
                lakes: self.lakes.as_ref().filter(|_| self.params.lakes),
                runoff: runoff_context(&self.map, &self.params),
                time: t0,
                merge: self.params.merge.as_ref(),
                classes: &self.classes,
                pool_radius: self.pool_radius(),
            };
            #[cfg(test)]
            let lanes_off = self.lanes_off;
            let Drops { velocity, phase, class, id, still_ms, quanta, soak, .. } = &mut self.drops;
            let (class, id) = (&class[..], &id[..]);
            positions[..3 * n]
                .par_chunks_mut(3 * CHUNK)
                .zip(velocity.par_chunks_mut(CHUNK))
                .zip(phase.par_chunks_mut(CHUNK))
                .zip(still_ms.par_chunks_mut(CHUNK))
                .zip(quanta.par_chunks_mut(CHUNK).zip(soak.par_chunks_mut(CHUNK)))
                .enumerate()
                .map(|(k, ((((pos, vel), phase), still), (quanta, soak)))| {
                    let base = k * CHUNK;
                    let mut out = ChunkOut::default();
                    // First pass: the common cases in lanes; the rest — near the ground, on it — go through the
                    // full update after.
                    let mut slow: Vec<(usize, lanes::Rest)> = Vec::new();
                    #[cfg(test)]
                    let lanes_on = !lanes_off;
                    #[cfg(not(test))]
                    let lanes_on = true;
                    if lanes_on {
                        lanes::first_pass(&ctx, h, pos, vel, phase, still, &class[base..base + phase.len()], &mut slow);
                    } else {
                        slow.extend(
                            (0..phase.len()).filter(|&j| phase[j] != Phase::Resting).map(|j| (j, lanes::Rest::Advance)),
                        );
                    }
                    for (j, rest) in slow {
                        let i = base + j;
                        let p: &mut [f32; 3] = (&mut pos[3 * j..3 * j + 3]).try_into().expect("three floats");
                        let mut r = DropRef {
                            pos: p,
                            vel: &mut vel[j],
                            phase: &mut phase[j],
                            still_ms: &mut still[j],
                            id: id[i],
                            class: class[i],
                            quanta: &mut quanta[j],
                            soak: &mut soak[j],
                        };
                        let fate = match rest {
                            lanes::Rest::Advance => advance(&ctx, &mut r, h, None, &mut out),
                            lanes::Rest::Settling => settling(&ctx, &mut r, h, &mut out),
                            lanes::Rest::Runoff => ground_from(&ctx, &mut r, h, None, true, &mut out),
                        };
                        if fate != Fate::Stays {
                            out.removed.push((i, fate));
                        } else if let Some(v_n) = out.splash.take() {
                            out.splashes.push((i, v_n));
                        }
                        out.splash = None;
                    }
                    // Removals in index order (the slow pass visits indices in order already).
                    out
                })
                .collect()
        };
        let mut capped = 0;
        for out in &outs {
            capped += out.capped;
            self.balance.infiltrated.quanta += out.infiltrated;
            self.take_events(&out.events);
        }
        // Splashes append their children after the live drops, before the removals below move any.
        if let Some(m) = self.params.merge {
            for out in &outs {
                for &(i, v_n) in &out.splashes {
                    self.splash(i, v_n, positions, &m);
                }
            }
        }
        // Removals, highest index first, so that the drop moved into a freed slot is always one that stays. Nothing
        // reads the lakes meanwhile, so the settled drops' water is poured once they are all known, in their order
        // (the same result, the tree's memory read ahead).
        self.batch_pours = true;
        for out in outs.iter().rev() {
            for &(i, fate) in out.removed.iter().rev() {
                self.retire(i, fate, positions);
            }
        }
        self.batch_pours = false;
        if !self.pending_pours.is_empty()
            && let Some(lakes) = self.lakes.as_mut()
        {
            let out = lakes.pour_many(&self.pending_pours);
            self.balance.in_lakes.quanta = lakes.stored();
            self.balance.off_map.quanta += out;
        }
        self.pending_pours.clear();
        if let Some(m) = self.params.merge {
            self.merge_pass(positions, &m);
        }
        if let Some(i) = self.params.interaction {
            self.interaction_pass(positions, &i);
            if let LakeMode::Particles { convert_at_rest } = self.params.lake_mode {
                self.pool_pass(positions, &i, h, convert_at_rest);
            }
        }
        if self.pool_radius().is_none() && self.balance.resting.drops > 0 {
            self.dissolve_pool(positions);
        }
        self.substeps += 1;
        self.time = t0 + h as f64;
        self.emit(positions, t0, self.time, &consts);
        capped
    }

    fn take_events(&mut self, events: &[Event]) {
        let room = self.params.max_events.saturating_sub(self.events.len());
        let take = room.min(events.len());
        self.events.extend_from_slice(&events[..take]);
        self.events_dropped += (events.len() - take) as u64;
    }

    /// Emits what every source owes by `t1`, each new drop advanced from its birth time to `t1`.
    fn emit(&mut self, positions: &mut [f32], t0: f64, t1: f64, consts: &[FallConstants]) {
        for s in 0..self.sources.len() {
            let src = &self.sources[s];
            let mut births: Vec<(u64, f64)> = Vec::new();
            match &src.emitter {
                Emitter::Rain(RainEmitter { schedule: Schedule::Rate(_), .. }) | Emitter::Point(_) => {
                    if src.rate > 0.0 {
                        let target = (src.rate * t1).floor() as u64;
                        births.extend((src.emitted..target).map(|k| (k, (k + 1) as f64 / src.rate)));
                    }
                }
                Emitter::Rain(RainEmitter { schedule: Schedule::Finite { .. } | Schedule::Recycle { .. }, .. }) => {
                    let mut next = src.next;
                    while next < src.times.len() && (src.times[next].0 as f64) < t1 {
                        let (t, k) = src.times[next];
                        births.push((k as u64, (t as f64).max(t0)));
                        next += 1;
                    }
                    let first = src.times.len() as u64 + src.recycled;
                    births.extend((0..src.pending).map(|r| (first + r, t1)));
                    let src = &mut self.sources[s];
                    src.recycled += src.pending;
                    src.next = next;
                    src.pending = 0;
                }
            }
            // Emissions in rising order mostly (re-creations are consecutive): one stream read along them.
            let mut stream = self.streams.cursor(s as u64);
            for (k, birth) in births {
                let d = stream.draws(k);
                self.emit_one(positions, s, d, birth, t1, consts);
            }
        }
    }

    /// Emits one drop of source `s` from its emission's random words `d`.
    fn emit_one(&mut self, positions: &mut [f32], s: usize, d: Draws, birth: f64, t1: f64, consts: &[FallConstants]) {
        let src = &self.sources[s];
        let (quanta, class, pos, vel) = match &src.emitter {
            Emitter::Rain(r) => {
                let reg = src.region;
                let x = reg.x0 + (reg.x1 - reg.x0) * d.uniform(1);
                let z = reg.z0 + (reg.z1 - reg.z0) * d.uniform(2);
                let y = match r.start {
                    StartHeight::Absolute(y) => y,
                    StartHeight::AboveTerrain(above) => {
                        facet_at(&self.map, x, z).map_or(self.map_top, |f| f.height(&self.map, x, z)) + above
                    }
                };
                let class = match r.diameter {
                    Diameter::Fixed(_) => src.class0,
                    Diameter::MarshallPalmer { rate_mm_h } => src.class0 + mp_class(rate_mm_h, d.uniform(3)) as u8,
                };
                (r.quanta, class, [x, y, z], [0.0; 3])
            }
            Emitter::Point(p) => (p.quanta, src.class0, p.position, spread(p, d.uniform(4), d.uniform(5))),
        };
        self.sources[s].emitted += 1;
        if self.drops.len() >= self.drops.capacity() {
            self.balance.refused.add(quanta as u64);
            return;
        }
        let id = self.next_id;
        self.next_id = self.next_id.wrapping_add(1);
        self.balance.emitted.add(quanta as u64);
        let i = self.drops.len();
        self.drops.push(vel, Phase::Air, class, s as u8, quanta, id);
        positions[3 * i..3 * i + 3].copy_from_slice(&pos);
        let rest = (t1 - birth) as f32;
        if rest <= 0.0 {
            return;
        }
        // The partial first step, with constants for its own length.
        let (_, vt) = self.classes[class as usize];
        let own = [FallConstants::new(vt, self.params.gravity, rest)];
        let mut out = ChunkOut::default();
        let fate = {
            let ctx = Ctx {
                map: &self.map,
                params: &self.params,
                consts,
                wind: &self.wind,
                pits: &self.pits,
                skyline: &self.skyline,
                lakes: self.lakes.as_ref().filter(|_| self.params.lakes),
                runoff: runoff_context(&self.map, &self.params),
                time: birth,
                merge: self.params.merge.as_ref(),
                classes: &self.classes,
                pool_radius: self.pool_radius(),
            };
            let p: &mut [f32; 3] = (&mut positions[3 * i..3 * i + 3]).try_into().expect("three floats");
            let mut r = DropRef {
                pos: p,
                vel: &mut self.drops.velocity[i],
                phase: &mut self.drops.phase[i],
                still_ms: &mut self.drops.still_ms[i],
                id,
                class,
                quanta: &mut self.drops.quanta[i],
                soak: &mut self.drops.soak[i],
            };
            advance(&ctx, &mut r, rest, Some(&own[0]), &mut out)
        };
        self.balance.infiltrated.quanta += out.infiltrated;
        self.take_events(&out.events);
        if fate != Fate::Stays {
            self.retire(i, fate, positions);
        } else if let (Some(v_n), Some(m)) = (out.splash, self.params.merge) {
            self.splash(i, v_n, positions, &m);
        }
    }

    /// Removes drop `i` that left or settled: its quanta to the off-map count or its pit, a re-creation owed by a
    /// recycled system, and the last live drop moved into its slot.
    fn retire(&mut self, i: usize, fate: Fate, positions: &mut [f32]) {
        let q = self.drops.quanta[i] as u64;
        match fate {
            Fate::Left => self.balance.off_map.add(q),
            Fate::Infiltrated => self.balance.infiltrated.add(q),
            Fate::Settled(pit) if self.batch_pours && self.params.lakes && self.lakes.is_some() => {
                self.balance.in_lakes.add(0);
                self.pending_pours.push((pit, q));
            }
            Fate::Settled(pit) => match self.active_lakes_mut() {
                Some(lakes) => {
                    let out = lakes.pour(pit, q);
                    let stored = lakes.stored();
                    self.balance.in_lakes.add(0);
                    self.balance.in_lakes.quanta = stored;
                    self.balance.off_map.quanta += out;
                }
                None => {
                    self.balance.settled.add(q);
                    if let Some(p) = self.pits.quanta.get_mut(pit) {
                        *p += q;
                    }
                }
            },
            Fate::Stays => return,
        }
        self.credit_recycle(i);
        self.drops.swap_remove(i, positions);
    }

    /// A recycled system owes a re-creation for drop `i`, which is leaving the store.
    fn credit_recycle(&mut self, i: usize) {
        if let Some(Source {
            emitter: Emitter::Rain(RainEmitter { schedule: Schedule::Recycle { .. }, .. }),
            pending,
            ..
        }) = self.sources.get_mut(self.drops.source[i] as usize)
        {
            *pending += 1;
        }
    }

    /// Places one drop by hand at `position` with `velocity`, in the air or on the ground (its height then taken
    /// from the surface), carrying `quanta`; it counts as emitted (by no emitter). Returns its id, or `None` when the
    /// store is full (counted as refused).
    pub fn place_drop(
        &mut self,
        positions: &mut [f32],
        position: [f32; 3],
        velocity: [f32; 3],
        on_ground: bool,
        quanta: u16,
    ) -> Result<Option<u32>> {
        if !position.iter().chain(&velocity).all(|v| v.is_finite()) || quanta == 0 {
            return Err(WaterError::InvalidParameter {
                name: "drop",
                reason: format!("position {position:?}, velocity {velocity:?} and {quanta} quanta"),
            });
        }
        if positions.len() < 3 * self.params.capacity {
            return Err(WaterError::PositionsTooShort { len: positions.len(), needed: 3 * self.params.capacity });
        }
        if self.classes.is_empty() {
            // Placed drops use class 0: a 2 mm drop unless an emitter defined it first.
            let vt = self.params.drag.terminal_velocity(2.0, self.params.gravity)?;
            self.classes.push((2.0, vt));
        }
        if self.drops.len() >= self.drops.capacity() {
            self.balance.refused.add(quanta as u64);
            return Ok(None);
        }
        let mut pos = position;
        let mut vel = velocity;
        let phase = if on_ground {
            let Some(f) = facet_at(&self.map, pos[0], pos[2]) else {
                return Err(WaterError::InvalidParameter {
                    name: "drop",
                    reason: format!("({}, {}) is not over the map's data", pos[0], pos[2]),
                });
            };
            pos[1] = f.height(&self.map, pos[0], pos[2]);
            vel[1] = f.gx * vel[0] + f.gz * vel[2];
            Phase::Ground
        } else {
            Phase::Air
        };
        let id = self.next_id;
        self.next_id = self.next_id.wrapping_add(1);
        self.balance.emitted.add(quanta as u64);
        let i = self.drops.len();
        self.drops.push(vel, phase, 0, u8::MAX, quanta, id);
        positions[3 * i..3 * i + 3].copy_from_slice(&pos);
        match phase {
            Phase::Air => self.balance.in_air.add(quanta as u64),
            Phase::Ground => self.balance.on_ground.add(quanta as u64),
            Phase::Resting => self.balance.resting.add(quanta as u64),
        }
        Ok(Some(id))
    }

    /// Reorders the live drops by the 16 × 16-cell tile they are over (stable: the drops of a tile keep their
    /// order; [`place_order`]), so that a chunk's drops read a small part of the height map. Ids stay with their
    /// drops.
    fn sort_by_place(&mut self, positions: &mut [f32]) {
        let n = self.drops.len();
        let inv = 1.0 / self.map.cell_size();
        let (w, h) = (self.map.width() as u32, self.map.height() as u32);
        let tiles_x = w.div_ceil(16);
        let tiles = tiles_x as usize * h.div_ceil(16) as usize;
        let Self { place: (order, spare, triples), drops: d, .. } = self;
        let order = order.sort(n, tiles, |i| {
            let p = &positions[3 * i..3 * i + 3];
            let x = ((p[0] * inv).max(0.0) as u32).min(w - 1);
            let z = ((p[2] * inv).max(0.0) as u32).min(h - 1);
            (z >> 4) * tiles_x + (x >> 4)
        });
        // Each field gathered into the spare store's, then the two exchanged (both keep the store's capacity).
        if spare.capacity() != d.capacity() {
            *spare = Drops::with_capacity(d.capacity());
        }
        permute(&mut d.velocity, order, &mut spare.velocity);
        permute(&mut d.phase, order, &mut spare.phase);
        permute(&mut d.class, order, &mut spare.class);
        permute(&mut d.source, order, &mut spare.source);
        permute(&mut d.quanta, order, &mut spare.quanta);
        permute(&mut d.id, order, &mut spare.id);
        permute(&mut d.still_ms, order, &mut spare.still_ms);
        permute(&mut d.soak, order, &mut spare.soak);
        // The positions are the caller's: gathered, then copied back.
        let (positions, _) = positions[..3 * n].as_chunks_mut::<3>();
        order.par_iter().map(|&i| positions[i as usize]).collect_into_vec(triples);
        positions.copy_from_slice(triples);
    }

    /// Recounts the drops and quanta in each phase (parallel, exact integer sums).
    fn count_phases(&mut self) {
        let d = &self.drops;
        let sums = d
            .phase
            .par_chunks(CHUNK)
            .zip(d.quanta.par_chunks(CHUNK))
            .map(|(ph, q)| {
                // Counts per phase without indexing by it (a chain through memory), so that the loop vectorises:
                // a chunk's sums fit in u32 (4096 drops of at most 65535 quanta).
                let (mut ground, mut resting, mut q_ground, mut q_resting, mut q_all) = (0u32, 0u32, 0u32, 0u32, 0u32);
                for (&p, &q) in ph.iter().zip(q) {
                    let (g, r, q) = ((p == Phase::Ground) as u32, (p == Phase::Resting) as u32, q as u32);
                    ground += g;
                    resting += r;
                    q_ground += g * q;
                    q_resting += r * q;
                    q_all += q;
                }
                let (ground, resting) = (ground as u64, resting as u64);
                let air = ph.len() as u64 - ground - resting;
                let q_air = q_all as u64 - q_ground as u64 - q_resting as u64;
                [[air, q_air], [ground, q_ground as u64], [resting, q_resting as u64]]
            })
            .reduce(|| [[0u64; 2]; 3], |a, b| std::array::from_fn(|k| [a[k][0] + b[k][0], a[k][1] + b[k][1]]));
        self.balance.in_air.set(sums[0][0], sums[0][1]);
        self.balance.on_ground.set(sums[1][0], sums[1][1]);
        self.balance.resting.set(sums[2][0], sums[2][1]);
    }

    /// A hash of the whole state (drop arrays, pits, balance, clock): equal states hash equal on every machine.
    pub fn state_hash(&self, positions: &[f32]) -> u64 {
        let mut h = Fnv::default();
        let n = self.drops.len();
        h.u64(n as u64);
        h.u64(self.time.to_bits());
        for x in &positions[..3 * n] {
            h.u32(x.to_bits());
        }
        for v in &self.drops.velocity {
            v.iter().for_each(|c| h.u32(c.to_bits()));
        }
        for k in 0..n {
            h.u32(self.drops.phase[k] as u32 | (self.drops.class[k] as u32) << 8 | (self.drops.source[k] as u32) << 16);
            h.u32(self.drops.quanta[k] as u32 | (self.drops.still_ms[k] as u32) << 16);
            h.u32(self.drops.id[k] ^ (self.drops.soak[k] as u32) << 7);
        }
        self.pits.quanta.iter().for_each(|q| h.u64(*q));
        if let Some(l) = &self.lakes {
            l.own_water().for_each(|q| h.u64(q));
        }
        for c in self.balance.counters() {
            h.u64(c.drops);
            h.u64(c.quanta);
        }
        h.0
    }

    /// Clears every drop, the pits' water and the counters; the emitters start again from time 0.
    pub fn reset(&mut self) {
        self.drops.clear();
        if let Some(l) = &mut self.lakes {
            l.clear();
        }
        self.lake_changes.clear();
        self.epoch += 1;
        self.pits.quanta.iter_mut().for_each(|q| *q = 0);
        self.balance = Balance::default();
        self.time = 0.0;
        self.steps = 0;
        self.substeps = 0;
        self.next_id = 0;
        self.events.clear();
        for s in &mut self.sources {
            s.emitted = 0;
            s.next = 0;
            s.pending = 0;
            s.recycled = 0;
        }
    }
}

fn runoff_context<'a>(map: &'a HeightMap, params: &WaterParams) -> RunoffContext<'a> {
    RunoffContext {
        map,
        g: params.gravity as f64,
        mu: params.friction as f64,
        model: params.runoff,
        max_splits: params.max_splits,
        shear: params.wind.ground_shear as f64,
    }
}

/// FNV-1a, 64 bits.
struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    fn u32(&mut self, v: u32) {
        for b in v.to_le_bytes() {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn u64(&mut self, v: u64) {
        self.u32(v as u32);
        self.u32((v >> 32) as u32);
    }
}

/// The point source's velocity turned by a random direction within its cone (uniform over the cap).
fn spread(p: &PointSource, u: f32, w: f32) -> [f32; 3] {
    let v = glam::Vec3::from(p.velocity);
    let speed = v.length();
    if speed == 0.0 || p.spread_deg == 0.0 {
        return p.velocity;
    }
    let axis = v / speed;
    let cos_max = p.spread_deg.to_radians().cos();
    let cos_t = 1.0 - u * (1.0 - cos_max);
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = w * std::f32::consts::TAU;
    let (a, b) = axis.any_orthonormal_pair();
    (speed * (axis * cos_t + (a * phi.cos() + b * phi.sin()) * sin_t)).to_array()
}

/// Clips a region to the map; refuses one outside the map, empty or not finite.
fn clip_region(r: Region, extent: [f32; 2]) -> Result<Region> {
    let finite = [r.x0, r.z0, r.x1, r.z1].iter().all(|v| v.is_finite());
    let c = Region { x0: r.x0.max(0.0), z0: r.z0.max(0.0), x1: r.x1.min(extent[0]), z1: r.z1.min(extent[1]) };
    if !(finite && c.x1 > c.x0 && c.z1 > c.z0) {
        return Err(WaterError::InvalidParameter {
            name: "region",
            reason: format!("{r:?} does not cover any of the map (0..{}, 0..{})", extent[0], extent[1]),
        });
    }
    Ok(c)
}

/// Advances one drop by `h`: falls (and lands), runs off, settles or leaves. `own` replaces the class constants
/// for a step of another length (a new drop's partial first step).
fn advance(ctx: &Ctx<'_>, d: &mut DropRef<'_>, h: f32, own: Option<&FallConstants>, out: &mut ChunkOut) -> Fate {
    let map = ctx.map;
    match *d.phase {
        Phase::Resting => Fate::Stays,
        Phase::Air => {
            let c = own.unwrap_or(&ctx.consts[d.class as usize]);
            let p0 = glam::Vec3::from(*d.pos);
            let w = ctx.wind.at(p0.x, p0.z);
            let (v1, disp) = fall_step(c, *d.vel, w);
            let p1 = p0 + glam::Vec3::from(disp);
            let contact = if ctx.skyline.clears(p0, p1) { SegmentContact::Clear } else { segment_contact(map, p0, p1) };
            match contact {
                SegmentContact::Clear => {
                    *d.pos = p1.to_array();
                    *d.vel = v1;
                    match ctx.lake_under(p1) {
                        // It fell into a lake.
                        Some(pit) => {
                            let speed = glam::Vec3::from(v1).length();
                            event(out, EventKind::Settle, d.id, p1, speed, ctx.time + h as f64);
                            Fate::Settled(pit)
                        }
                        None => Fate::Stays,
                    }
                }
                SegmentContact::Leaves { t } => {
                    let p = terrain::facet::along(p0, p1, t);
                    *d.pos = p.to_array();
                    event(out, EventKind::Leave, d.id, p, glam::Vec3::from(v1).length(), ctx.time + (t * h) as f64);
                    Fate::Left
                }
                SegmentContact::Hit { t, point, facet } => {
                    let v0 = glam::Vec3::from(*d.vel);
                    let vc = terrain::facet::along(v0, glam::Vec3::from(v1), t);
                    let n = facet.normal();
                    let vn = vc.dot(n) / n.length_squared();
                    let tangential = vc - n * vn;
                    let when = ctx.time + (t * h) as f64;
                    event(out, EventKind::Contact, d.id, point, vc.length(), when);
                    if let Some(pit) = ctx.lake_under(point) {
                        // The ground it hit is under a lake: it joins the lake.
                        *d.pos = point.to_array();
                        event(out, EventKind::Settle, d.id, point, vc.length(), when);
                        return Fate::Settled(pit);
                    }
                    let e = ctx.params.restitution;
                    if e > 0.0 && (-vn * n.length() * e) > 0.05 {
                        // Bounces: the normal part reflected, scaled by the restitution.
                        *d.vel = (tangential - n * (vn * e)).to_array();
                        *d.pos = (point + n.normalize() * 1e-4).to_array();
                        return Fate::Stays;
                    }
                    if let Some(m) = ctx.merge {
                        let v_n = (vn * n.length()).abs();
                        let diameter = ctx.classes.get(d.class as usize).map_or(0.0, |c| c.0);
                        if *d.quanta >= 2 && weber(v_n, diameter) > m.weber_critical {
                            out.splash = Some(v_n);
                        }
                    }
                    *d.pos = point.to_array();
                    *d.vel = tangential.to_array();
                    *d.phase = Phase::Ground;
                    *d.still_ms = 0;
                    let rest = h * (1.0 - t);
                    ground(ctx, d, rest, Some((facet.cx, facet.cz, facet.which)), out)
                }
            }
        }
        Phase::Ground => ground(ctx, d, h, None, out),
    }
}

/// The ground part of a step, with the settling rules.
fn ground(ctx: &Ctx<'_>, d: &mut DropRef<'_>, h: f32, tri: Option<(usize, usize, u8)>, out: &mut ChunkOut) -> Fate {
    ground_from(ctx, d, h, tri, false, out)
}

/// [`ground`]; `declined`: the first pass's lanes tried the single piece already (and it did not apply), so the
/// general step runs at once.
fn ground_from(
    ctx: &Ctx<'_>,
    d: &mut DropRef<'_>,
    h: f32,
    tri: Option<(usize, usize, u8)>,
    declined: bool,
    out: &mut ChunkOut,
) -> Fate {
    let p = ctx.params;
    let w = if ctx.runoff.shear > 0.0 { ctx.wind.at(d.pos[0], d.pos[2]) } else { [0.0, 0.0] };
    if h > 0.0 {
        let s = if declined {
            general_step(&ctx.runoff, d.pos, d.vel, w, h, tri)
        } else {
            ground_step(&ctx.runoff, d.pos, d.vel, w, h, tri)
        };
        out.capped += s.capped as u64;
        if let Some(after) = s.left_after {
            let v = glam::Vec3::from(*d.vel).length();
            event(out, EventKind::Leave, d.id, glam::Vec3::from(*d.pos), v, ctx.time + after as f64);
            return Fate::Left;
        }
    }
    if p.infiltration > 0.0 && h > 0.0 {
        // Over the footprint of the drop's contact sphere, in whole quanta with the fraction carried.
        let r = crate::merge::contact_radius(*d.quanta, p.quantum) as f64;
        let owed =
            p.infiltration as f64 * std::f64::consts::PI * r * r * h as f64 / p.quantum + *d.soak as f64 / 65536.0;
        let k = (owed.floor() as u64).min(*d.quanta as u64);
        *d.soak = ((owed - k as f64) * 65536.0).clamp(0.0, 65535.0) as u16;
        *d.quanta -= k as u16;
        out.infiltrated += k;
        if *d.quanta == 0 {
            return Fate::Infiltrated;
        }
    }
    settling(ctx, d, h, out)
}

/// The settling rules for a drop on the ground after its runoff of `h` seconds: it runs into a lake, arrives at
/// its pit's minimum, or has been still long enough.
fn settling(ctx: &Ctx<'_>, d: &mut DropRef<'_>, h: f32, out: &mut ChunkOut) -> Fate {
    let p = ctx.params;
    let pos = glam::Vec3::from(*d.pos);
    let speed = glam::Vec3::from(*d.vel).length();
    let id = d.id;
    let settle = |pit: usize, out: &mut ChunkOut| {
        event(out, EventKind::Settle, id, pos, speed, ctx.time + h as f64);
        Fate::Settled(pit)
    };
    // Arrived in its pit: settles, or (particles kept) is pooled a radius above the ground.
    let arrive = |pit: usize, d: &mut DropRef<'_>, out: &mut ChunkOut| match ctx.pool_radius {
        Some(r) => {
            event(out, EventKind::Settle, id, pos, speed, ctx.time + h as f64);
            *d.phase = Phase::Resting;
            *d.still_ms = 0;
            d.pos[1] += r;
            Fate::Stays
        }
        None => settle(pit, out),
    };
    // The nearest vertex, once for the three tests.
    let near = ctx.pits.nearest(pos.x, pos.z);
    if let Some((v, d2)) = near {
        if let Some(pit) = ctx.lake_at(v, pos.y) {
            // It ran into a lake.
            return settle(pit, out);
        }
        if let Some(pit) = ctx.pits.minimum_within(v, d2, p.settle_radius) {
            return arrive(pit, d, out);
        }
    }
    if speed < p.settle_speed {
        *d.still_ms = d.still_ms.saturating_add((h * 1000.0).round() as u16);
        if *d.still_ms as f32 >= p.settle_time * 1000.0 {
            return arrive(near.and_then(|(v, _)| ctx.pits.basin_of(v)).unwrap_or(0), d, out);
        }
    } else {
        *d.still_ms = 0;
    }
    Fate::Stays
}

fn event(out: &mut ChunkOut, kind: EventKind, id: u32, position: glam::Vec3, speed: f32, time: f64) {
    out.events.push(Event { kind, id, position: position.to_array(), speed, time });
}

/// Reorders `v` as `order` says (the old indices, in the new order): gathered into `spare`, then exchanged with it.
fn permute<T: Copy + Send + Sync>(v: &mut Vec<T>, order: &[u32], spare: &mut Vec<T>) {
    order.par_iter().map(|&i| v[i as usize]).collect_into_vec(spare);
    std::mem::swap(v, spare);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{RunoffModel, Wind};
    use terrain::{FractalParams, generate};

    /// The state hash after a storm on a fractal map, with the first pass's lanes or with every drop through the
    /// full update.
    fn storm(map: &HeightMap, params: &WaterParams, lanes_off: bool) -> (u64, Balance) {
        let mut sim = Simulation::new(map, params.clone()).unwrap();
        sim.lanes_off = lanes_off;
        sim.add_emitter(Emitter::Rain(RainEmitter {
            schedule: Schedule::Rate(Intensity::DropsPerSecond(15_000.0)),
            diameter: Diameter::MarshallPalmer { rate_mm_h: 10.0 },
            start: StartHeight::AboveTerrain(3.0),
            ..RainEmitter::default()
        }))
        .unwrap();
        let mut pos = sim.new_positions();
        for k in 0..150 {
            sim.step(&mut pos, if k % 9 == 0 { 0.05 } else { 1.0 / 60.0 }).unwrap();
        }
        assert!(sim.live() > 3 * CHUNK, "several chunks: {}", sim.live());
        assert!(sim.balance().on_ground.drops > 1000 && sim.balance().in_air.drops > 1000, "both phases");
        (sim.state_hash(&pos), *sim.balance())
    }

    /// Which path a drop takes never changes what happens to it: the lanes (grouped by phase, eight at a time)
    /// give the state the full update gives drop by drop, bit for bit — calm or gusty, with lakes or pits only,
    /// the plane model (runoff in lanes) or the thesis's (falling only in lanes).
    #[test]
    fn the_lanes_leave_the_state_the_full_update_leaves() {
        let fractal = generate(&FractalParams { amplitude: 25.0, ..FractalParams::new(6, 11) }).unwrap();
        // A bowl whose lake grows fast under the rain: drops fall onto its water.
        let bowl = HeightMap::new(
            65,
            65,
            (0..65 * 65i32).map(|i| 0.01 * ((i % 65 - 32).pow(2) + (i / 65 - 32).pow(2)) as f32).collect(),
            1.0,
        )
        .unwrap();
        let base = WaterParams { capacity: 40_000, seed: 7, ..WaterParams::default() };
        let cases = [
            (&bowl, WaterParams { quantum: 0.01, ..base.clone() }),
            (&fractal, base.clone()),
            (
                &fractal,
                WaterParams { wind: Wind { velocity: [2.0, -1.0], gustiness: 1.5, ..Wind::default() }, ..base.clone() },
            ),
            (&fractal, WaterParams { lakes: false, ..base.clone() }),
            (&fractal, WaterParams { runoff: RunoffModel::ThesisPerAxis, ..base }),
        ];
        for (k, (map, params)) in cases.into_iter().enumerate() {
            let (lanes, b) = storm(map, &params, false);
            let (full, b_full) = storm(map, &params, true);
            assert_eq!(lanes, full, "case {k}: {b:?} against {b_full:?}");
            assert!(b.is_balanced());
        }
    }
}
