//! What a simulation reports: the water balance in integer quanta, impact events, and per-step figures.

use std::ops::Range;

use serde::{Deserialize, Serialize};

/// A count of drops and of the quanta they carry.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counter {
    /// Drops.
    pub drops: u64,
    /// Quanta.
    pub quanta: u64,
}

impl Counter {
    pub(crate) fn add(&mut self, quanta: u64) {
        self.drops += 1;
        self.quanta += quanta;
    }

    pub(crate) fn set(&mut self, drops: u64, quanta: u64) {
        self.drops = drops;
        self.quanta = quanta;
    }
}

/// Where the water is. Emitted water is in the air, on the ground, resting, settled in a pit, in a lake or off the
/// map, to the quantum: [`Balance::is_balanced`] checks it exactly. Refused drops (beyond the store's capacity) were never
/// emitted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Balance {
    /// Every drop that entered the store.
    pub emitted: Counter,
    /// Falling now.
    pub in_air: Counter,
    /// Running off now.
    pub on_ground: Counter,
    /// Kept at rest in the store now.
    pub resting: Counter,
    /// Settled into pits with lakes off (each pit's share in [`crate::Pits::quanta`]).
    pub settled: Counter,
    /// Drops that joined a lake, and the quanta in lakes now (lakes on; what lakes spill off the map is counted
    /// in `off_map`'s quanta).
    pub in_lakes: Counter,
    /// Left the map (over its border or onto nodata).
    pub off_map: Counter,
    /// Drops the full store could not take.
    pub refused: Counter,
    /// Drops that merged into another (their quanta went with them: the count is of drops only).
    #[serde(default)]
    pub merged: Counter,
    /// Drops that splits made (breaking and splashing; drops only, their quanta came from their parents).
    #[serde(default)]
    pub split: Counter,
    /// Quanta evaporated from the lakes (no drops).
    #[serde(default)]
    pub evaporated: Counter,
    /// Quanta soaked into the ground, and the drops that soaked in whole.
    #[serde(default)]
    pub infiltrated: Counter,
}

impl Balance {
    /// Whether every emitted quantum is accounted for, exactly, and every drop: emitted and split-off drops are
    /// held, settled, in lakes, off the map or merged into another.
    pub fn is_balanced(&self) -> bool {
        let held = self.in_air.quanta + self.on_ground.quanta + self.resting.quanta;
        let gone = self.off_map.quanta + self.evaporated.quanta + self.infiltrated.quanta;
        self.emitted.quanta == held + self.settled.quanta + self.in_lakes.quanta + gone
            && self.merged.quanta == 0
            && self.evaporated.drops == 0
            && self.split.quanta == 0
            && self.emitted.drops + self.split.drops
                == self.merged.drops
                    + self.infiltrated.drops
                    + self.in_air.drops
                    + self.on_ground.drops
                    + self.resting.drops
                    + self.settled.drops
                    + self.in_lakes.drops
                    + self.off_map.drops
    }

    /// Every counter, in a fixed order.
    pub fn counters(&self) -> [Counter; 12] {
        [
            self.emitted,
            self.in_air,
            self.on_ground,
            self.resting,
            self.settled,
            self.in_lakes,
            self.off_map,
            self.refused,
            self.merged,
            self.split,
            self.evaporated,
            self.infiltrated,
        ]
    }
}

/// What happened to a drop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum EventKind {
    /// It reached the ground.
    Contact,
    /// It settled in a pit.
    Settle,
    /// It left the map.
    Leave,
}

/// An impact event.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// What.
    pub kind: EventKind,
    /// The drop's id.
    pub id: u32,
    /// Where (on the surface for contacts).
    pub position: [f32; 3],
    /// The drop's speed then, m/s.
    pub speed: f32,
    /// When, simulated seconds.
    pub time: f64,
}

/// What one step did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepReport {
    /// Live drops after the step.
    pub live: usize,
    /// The drop (vertex) range whose positions changed.
    pub changed: Range<usize>,
    /// Substeps taken.
    pub substeps: u32,
    /// Drops that used up their edge splits in a substep.
    pub capped: u64,
    /// Wall-clock time of the step, s.
    pub seconds: f64,
}
