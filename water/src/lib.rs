//! Rain and runoff on a terrain, on the scene graph's by-reference geometry: the particle system of the thesis's
//! chapter 4 with what it got wrong fixed, deterministic on any thread count, counted in integer quanta.
//!
//! One drop's walk through the crate:
//! 1. An [`Emitter`] ([`emit`]) makes it at its keyed random place and time (rain over a region at a rate, a finite
//!    or recycled system, or a point source), in the [`Drops`] store, its position in the caller's positions array
//!    — in a scene, the by-reference coordinate array of a `PointArray` the renderer draws ([`scene`]).
//! 2. It falls with quadratic drag and wind ([`fall`], [`wind`]); each step the segment it travels is tested against
//!    the triangles under it ([`terrain::facet::segment_contact`]), so it lands exactly on the grid's own split.
//! 3. At contact it keeps the tangential part of its velocity and runs off as on an inclined plane with friction
//!    ([`runoff`]), piece by piece across triangle edges, with exact constant-acceleration kinematics.
//! 4. It settles near a regional minimum's vertex, or when it has stayed still long enough, and its quanta are
//!    credited to its pit ([`Pits`]); or it leaves the map and its quanta are counted off the map. The [`Balance`]
//!    accounts for every quantum. (Lakes that turn the pits' water into rising levels are the next stage.)
//! 5. The step reports the changed range, and the renderer uploads just that.
//!
//! ```
//! use water::*;
//! let map = terrain::generate(&terrain::FractalParams::new(5, 7))?;
//! let mut sim = Simulation::new(&map, WaterParams { capacity: 12_000, ..WaterParams::default() })?;
//! sim.add_emitter(Emitter::Rain(RainEmitter {
//!     schedule: Schedule::Rate(Intensity::DropsPerSecond(2000.0)),
//!     ..RainEmitter::default()
//! }))?;
//! let mut positions = sim.new_positions();
//! for _ in 0..300 {
//!     sim.step(&mut positions, 1.0 / 60.0)?;
//! }
//! let b = sim.balance();
//! assert!(b.is_balanced() && b.emitted.drops == 10_000 && b.on_ground.drops > 0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod drops;
pub mod emit;
pub mod error;
pub mod fall;
pub mod grid_hash;
pub mod lake_mesh;
pub mod lakes;
mod lane_masks;
pub mod merge;
pub mod params;
pub mod pbf;
pub mod pits;
pub(crate) mod prefetch;
pub mod runoff;
pub mod scenario;
pub mod scene;
pub mod sim;
pub mod stats;
pub mod wind;

pub use drops::{Drops, Phase};
pub use emit::{Diameter, Emitter, Intensity, PointSource, RainEmitter, Region, Schedule, StartHeight};
pub use error::{Result, WaterError};
pub use fall::DragLaw;
pub use params::{Interaction, LakeMode, MAX_CAPACITY, Merge, RunoffModel, WaterParams, Wind};
pub use pits::Pits;
pub use sim::Simulation;
pub use stats::{Balance, Counter, Event, EventKind, StepReport};
