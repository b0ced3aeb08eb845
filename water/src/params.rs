//! Every parameter of a simulation, validated once into [`WaterError`].

use serde::{Deserialize, Serialize};

use crate::error::{Result, WaterError, check_positive, check_range};
use crate::fall::DragLaw;

/// The largest store: 2²⁴ drops.
pub const MAX_CAPACITY: usize = 1 << 24;

/// How drops run off the terrain.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum RunoffModel {
    /// The inclined plane with Coulomb friction on each triangle: gravity along the fall line, friction `µ N`
    /// against the motion, static friction where `tan θ ≤ µ` (see [`crate::runoff`]).
    #[default]
    Plane,
    /// The thesis's per-axis formula `a_x = [sin α_x cos α_x − µ cos² α_x] g` (and the same for z), with friction
    /// opposing each axis's velocity and static where `|tan α| ≤ µ` (the literal formula's uphill pull on gentle
    /// slopes is not reproduced).
    ThesisPerAxis,
}

/// Wind: a steady horizontal vector plus seeded, smooth gusts of zero mean (see [`crate::wind`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wind {
    /// The steady wind (x, z), m/s.
    pub velocity: [f32; 2],
    /// The gusts' root-mean-square speed, m/s (0: no gusts).
    pub gustiness: f32,
    /// The gusts' typical wavelength, m.
    pub gust_length: f32,
    /// The gusts' typical period, s.
    pub gust_period: f32,
    /// Drag of the wind on drops on the ground (1/s; 0, the default, leaves them alone).
    pub ground_shear: f32,
}

impl Default for Wind {
    fn default() -> Self {
        Wind { velocity: [0.0, 0.0], gustiness: 0.0, gust_length: 60.0, gust_period: 5.0, ground_shear: 0.0 }
    }
}

impl Wind {
    /// A steady wind of `speed` m/s blowing towards `degrees` (0 = +x, 90 = +z).
    pub fn from_speed_direction(speed: f32, degrees: f32) -> Wind {
        let a = degrees.to_radians();
        Wind { velocity: [speed * a.cos(), speed * a.sin()], ..Wind::default() }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check_range("wind x", self.velocity[0], -200.0, 200.0)?;
        check_range("wind z", self.velocity[1], -200.0, 200.0)?;
        check_range("gustiness", self.gustiness, 0.0, 100.0)?;
        check_positive("gust length", self.gust_length, 1e6)?;
        check_positive("gust period", self.gust_period, 1e6)?;
        check_range("ground shear", self.ground_shear, 0.0, 100.0)
    }
}

/// The physics and the store of a simulation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WaterParams {
    /// Gravity, m/s².
    pub gravity: f32,
    /// The longest step integrated at once, s; longer steps are split into equal substeps.
    pub dt_max: f32,
    /// The drag law (terminal velocity from diameter).
    pub drag: DragLaw,
    /// The runoff model.
    pub runoff: RunoffModel,
    /// Coefficient of friction µ on the ground.
    pub friction: f32,
    /// Restitution of the normal velocity at contact (0: it is lost and the drop starts running off).
    pub restitution: f32,
    /// Wind.
    pub wind: Wind,
    /// Speed below which a drop on the ground counts as still, m/s.
    pub settle_speed: f32,
    /// How long a drop must stay still to settle, s.
    pub settle_time: f32,
    /// A drop within this distance (in cells) of a vertex of a regional minimum settles there.
    pub settle_radius: f32,
    /// The most triangle-edge crossings (and friction stops) one drop resolves in one step; past it the step ends
    /// on the last triangle and the drop is counted in `capped`. Crossings at no time into a piece (a drop at a
    /// vertex taking its triangles in turn) count apart, at most six a step.
    pub max_splits: u32,
    /// The volume of one quantum of water, m³ (each drop carries a whole number of quanta).
    pub quantum: f64,
    /// The store's capacity in drops (1 to 2²⁴); emission beyond it is counted as refused.
    pub capacity: usize,
    /// The seed of every random number (emission, sizes, gusts).
    pub seed: u64,
    /// The most impact events kept per step (the rest are counted).
    pub max_events: usize,
    /// Lakes: settled drops and drops reaching a lake's water raise the lake of their basin, which fills, spills
    /// and merges ([`crate::lakes`]). Off: settled water is only tallied per pit (the thesis's recycling).
    #[serde(default = "yes")]
    pub lakes: bool,
    /// Merging and splitting ([`crate::merge`]): drops of one phase whose contact spheres overlap merge, falling
    /// drops above [`Merge::max_diameter_mm`] break in two, and hard impacts splash a drop into several. Off by
    /// default (the thesis's drops pass through each other).
    #[serde(default)]
    pub merge: Option<Merge>,
    /// Evaporation from the lakes, m/s over each lake's flooded area (0, the default: none; 5 mm a day is about
    /// 5.8e-8). Taken in whole quanta with each lake's fraction carried, counted in the balance's `evaporated`.
    #[serde(default)]
    pub evaporation: f32,
    /// Infiltration into the ground, m/s over each flowing drop's footprint (the disc of its contact sphere,
    /// [`crate::merge::contact_radius`]); 0, the default: none. Each drop carries its fraction of a quantum; a drop
    /// whose last quantum soaks in is gone, counted in `infiltrated`.
    #[serde(default)]
    pub infiltration: f32,
    /// Particle–particle interaction of the drops on the ground ([`crate::pbf`]): each step, after runoff, their
    /// positions are relaxed by Position Based Fluids' density constraint, so drops occupy space instead of passing
    /// through each other. Off by default.
    #[serde(default)]
    pub interaction: Option<Interaction>,
    /// Whether drops arriving in a pit become lake volume ([`LakeMode::Levels`], the default) or stay particles
    /// that pile up ([`LakeMode::Particles`], which needs `interaction`).
    #[serde(default)]
    pub lake_mode: LakeMode,
}

/// What becomes of a drop on the ground that reaches a pit (the minimum's vertex, or still long enough): see
/// [`WaterParams::lake_mode`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum LakeMode {
    /// The drop's quanta join the lake model on arrival (the lake of its pit rises; with lakes off, its pit's tally).
    #[default]
    Levels,
    /// The drop stays a particle ([`Phase::Resting`](crate::Phase::Resting)): the fluid solver (Position Based
    /// Fluids with gravity, the terrain as the boundary) piles the pit's particles into a body with a flat top.
    /// Needs [`WaterParams::interaction`].
    Particles {
        /// A pooled particle that stays still for the settle time (below the settle speed), or whose centre is
        /// under a lake's level, hands its quanta to the lake model and leaves the store, so the particle count
        /// stays bounded while the lake rises.
        convert_at_rest: bool,
    },
}

/// The interaction of the drops on the ground: Position Based Fluids with particles of the quantum's volume
/// (rest spacing `∛quantum`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interaction {
    /// Constraint passes per step (1 to 100).
    pub iterations: u32,
}

impl Default for Interaction {
    fn default() -> Self {
        Self { iterations: 3 }
    }
}

impl Interaction {
    /// The solver's parameters for a quantum of `quantum` m³ (the drops on the ground: no gravity, the runoff
    /// moves them).
    pub fn pbf(&self, quantum: f64) -> crate::pbf::PbfParams {
        crate::pbf::PbfParams {
            radius: (quantum.cbrt() / 2.0) as f32,
            iterations: self.iterations,
            gravity: glam::Vec3::ZERO,
            // Not over-relaxed: this relaxation of positions alone runs every substep, and an over-relaxed
            // correction overshoots, so the drops it moves never come to rest. Neighbours found once a relaxation:
            // sparse drops a step apart rarely meet new ones within it, and three searches made the rain with
            // the interaction 1.5× slower.
            over_relaxation: 1.0,
            search: crate::pbf::NeighbourSearch::OncePerStep,
            // Lists of h, no skin: for the same reason.
            search_skin: 0.0,
            ..Default::default()
        }
    }

    /// The solver's parameters for pooled particles ([`LakeMode::Particles`]): gravity `g` down and a little
    /// friction on the ground (2 % of the tangential displacement a projection makes: enough to stop a lone
    /// particle rocking in a bowl for ever, too little to jam a body's top: a liquid at rest holds no shear).
    pub fn pool(&self, quantum: f64, g: f32) -> crate::pbf::PbfParams {
        crate::pbf::PbfParams {
            gravity: glam::Vec3::new(0.0, -g, 0.0),
            friction: 0.02,
            over_relaxation: crate::pbf::PbfParams::default().over_relaxation,
            search: crate::pbf::NeighbourSearch::EveryPass,
            ..self.pbf(quantum)
        }
    }
}

/// The parameters of merging and splitting (see [`crate::merge`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Merge {
    /// The critical Weber number `We_c` of a splash: a falling drop whose impact has `We = ρ v_n² D / σ` above it
    /// splits (σ = 0.0728 N/m, ρ = 1000 kg/m³).
    pub weber_critical: f32,
    /// The most quanta one drop may hold (`q_max`): a merge that would pass it does not happen.
    pub max_quanta: u16,
    /// A falling drop whose diameter passes this (mm) breaks in two.
    pub max_diameter_mm: f32,
    /// The most drops one splash makes (`k_max`, 2 to 16).
    pub max_children: u8,
    /// The splash speed along the plane as a fraction of the impact's normal speed (0 to 1).
    pub splash_speed: f32,
}

impl Default for Merge {
    fn default() -> Self {
        Merge { weber_critical: 100.0, max_quanta: 4096, max_diameter_mm: 6.0, max_children: 4, splash_speed: 0.3 }
    }
}

impl Merge {
    /// Checks every field.
    ///
    /// ```
    /// use water::Merge;
    /// assert!(Merge::default().validate().is_ok());
    /// assert!(Merge { weber_critical: 0.0, ..Merge::default() }.validate().is_err());
    /// assert!(Merge { max_children: 1, ..Merge::default() }.validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<()> {
        check_positive("We_c", self.weber_critical, 1e9)?;
        check_positive("max diameter", self.max_diameter_mm, 100.0)?;
        check_range("splash speed", self.splash_speed, 0.0, 1.0)?;
        if self.max_quanta == 0 {
            return Err(WaterError::InvalidParameter { name: "max_quanta", reason: "0 holds no water".into() });
        }
        if !(2..=16).contains(&self.max_children) {
            return Err(WaterError::InvalidParameter {
                name: "max_children",
                reason: format!("{} is not in 2..=16", self.max_children),
            });
        }
        Ok(())
    }
}

fn yes() -> bool {
    true
}

impl Default for WaterParams {
    fn default() -> Self {
        WaterParams {
            gravity: 9.81,
            dt_max: 1.0 / 60.0,
            drag: DragLaw::Atlas,
            runoff: RunoffModel::Plane,
            friction: 0.1,
            restitution: 0.0,
            wind: Wind::default(),
            settle_speed: 0.01,
            settle_time: 0.5,
            settle_radius: 0.1,
            max_splits: 4,
            quantum: 1e-6,
            capacity: 100_000,
            seed: 1,
            max_events: 4096,
            lakes: true,
            merge: None,
            evaporation: 0.0,
            infiltration: 0.0,
            interaction: None,
            lake_mode: LakeMode::Levels,
        }
    }
}

impl WaterParams {
    /// Checks every field, naming the first one out of range.
    ///
    /// ```
    /// use water::{Interaction, LakeMode, WaterParams};
    /// assert!(WaterParams::default().validate().is_ok());
    /// assert!(WaterParams { friction: -0.1, ..WaterParams::default() }.validate().is_err());
    /// assert!(WaterParams { capacity: 0, ..WaterParams::default() }.validate().is_err());
    /// let pooled = LakeMode::Particles { convert_at_rest: true };
    /// assert!(WaterParams { lake_mode: pooled, ..WaterParams::default() }.validate().is_err(), "needs interaction");
    /// let interaction = Some(Interaction::default());
    /// assert!(WaterParams { lake_mode: pooled, interaction, ..WaterParams::default() }.validate().is_ok());
    /// ```
    pub fn validate(&self) -> Result<()> {
        check_positive("gravity", self.gravity, 1000.0)?;
        check_positive("dt_max", self.dt_max, 1.0)?;
        self.drag.validate()?;
        check_range("friction", self.friction, 0.0, 100.0)?;
        check_range("restitution", self.restitution, 0.0, 1.0)?;
        self.wind.validate()?;
        check_range("settle speed", self.settle_speed, 0.0, 100.0)?;
        check_range("settle time", self.settle_time, 0.0, 60.0)?;
        check_range("settle radius", self.settle_radius, 0.0, 0.5)?;
        if let Some(i) = &self.interaction {
            i.pbf(self.quantum).validate()?;
        }
        if matches!(self.lake_mode, LakeMode::Particles { .. }) && self.interaction.is_none() {
            return Err(WaterError::InvalidParameter {
                name: "lake mode",
                reason: "particles pile up only with the interaction on (Position Based Fluids)".into(),
            });
        }
        if let Some(m) = &self.merge {
            m.validate()?;
        }
        check_range("evaporation", self.evaporation, 0.0, 1.0)?;
        check_range("infiltration", self.infiltration, 0.0, 1.0)?;
        if self.max_splits > 64 {
            return Err(WaterError::InvalidParameter {
                name: "max_splits",
                reason: format!("{} is above 64", self.max_splits),
            });
        }
        if !(self.quantum.is_finite() && self.quantum > 0.0 && self.quantum < 1e9) {
            return Err(WaterError::InvalidParameter {
                name: "quantum",
                reason: format!("{} m³ is not a positive volume", self.quantum),
            });
        }
        if self.capacity == 0 || self.capacity > MAX_CAPACITY {
            return Err(WaterError::InvalidParameter {
                name: "capacity",
                reason: format!("{} is not in 1..=2²⁴", self.capacity),
            });
        }
        if self.max_events > 1 << 24 {
            return Err(WaterError::InvalidParameter {
                name: "max_events",
                reason: format!("{} is above 2²⁴", self.max_events),
            });
        }
        Ok(())
    }
}
