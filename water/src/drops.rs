//! The drop store: structure-of-arrays, live drops compact at the front.
//!
//! The positions are not here: they are the by-reference coordinate array a renderer draws (three floats a drop,
//! the same order), handed to every [`Simulation::step`](crate::Simulation::step). What the store keeps per drop is
//! 25 bytes (velocity 12, phase 1, size class 1, emitter 1, quanta 2, id 4, still time 2, soaked fraction 2);
//! with the 12 bytes of position, 37 bytes a drop.

/// Where a drop is in its life.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[repr(u8)]
pub enum Phase {
    /// Falling through the air.
    #[default]
    Air = 0,
    /// Running off on the terrain.
    Ground = 1,
    /// Pooled: arrived in a pit and kept in the store as a particle of a puddle or lake
    /// ([`LakeMode::Particles`](crate::LakeMode::Particles)); no runoff moves it, the fluid solver does (gravity,
    /// the density constraint, the terrain as the boundary), its centre a particle radius above the ground.
    Resting = 2,
}

/// The store (every array has `len()` live entries; capacity is fixed at creation).
#[derive(Clone, Debug, Default)]
pub struct Drops {
    /// Velocity, m/s. On the ground the vertical part is the one that keeps the drop on its triangle.
    pub velocity: Vec<[f32; 3]>,
    /// Phase.
    pub phase: Vec<Phase>,
    /// Size class (index into the simulation's diameter table).
    pub class: Vec<u8>,
    /// The emitter that made the drop.
    pub source: Vec<u8>,
    /// Volume in quanta.
    pub quanta: Vec<u16>,
    /// Stable id (the emission serial number), kept through the swap-removal that keeps the store compact.
    pub id: Vec<u32>,
    /// How long the drop has been still on the ground, ms (saturating).
    pub still_ms: Vec<u16>,
    /// The fraction of a quantum soaked into the ground and not yet taken, in 1/65536 (infiltration).
    pub soak: Vec<u16>,
    capacity: usize,
}

impl Drops {
    /// An empty store for `capacity` drops (memory reserved at once).
    pub fn with_capacity(capacity: usize) -> Drops {
        Drops {
            velocity: Vec::with_capacity(capacity),
            phase: Vec::with_capacity(capacity),
            class: Vec::with_capacity(capacity),
            source: Vec::with_capacity(capacity),
            quanta: Vec::with_capacity(capacity),
            id: Vec::with_capacity(capacity),
            still_ms: Vec::with_capacity(capacity),
            soak: Vec::with_capacity(capacity),
            capacity,
        }
    }

    /// Live drops.
    pub fn len(&self) -> usize {
        self.phase.len()
    }

    /// Whether no drop is live.
    pub fn is_empty(&self) -> bool {
        self.phase.is_empty()
    }

    /// The fixed capacity.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Bytes resident per drop (store and position).
    pub const BYTES_PER_DROP: usize = 12 + 1 + 1 + 1 + 2 + 4 + 2 + 2 + 12;

    /// Appends a drop (the caller checks capacity and writes its position at the same index).
    pub(crate) fn push(&mut self, velocity: [f32; 3], phase: Phase, class: u8, source: u8, quanta: u16, id: u32) {
        debug_assert!(self.len() < self.capacity);
        self.velocity.push(velocity);
        self.phase.push(phase);
        self.class.push(class);
        self.source.push(source);
        self.quanta.push(quanta);
        self.id.push(id);
        self.still_ms.push(0);
        self.soak.push(0);
    }

    /// Removes drop `i` by moving the last live drop into its place (positions too).
    pub(crate) fn swap_remove(&mut self, i: usize, positions: &mut [f32]) {
        let last = self.len() - 1;
        if i != last {
            positions.copy_within(3 * last..3 * last + 3, 3 * i);
        }
        self.velocity.swap_remove(i);
        self.phase.swap_remove(i);
        self.class.swap_remove(i);
        self.source.swap_remove(i);
        self.quanta.swap_remove(i);
        self.id.swap_remove(i);
        self.still_ms.swap_remove(i);
        self.soak.swap_remove(i);
    }

    /// Empties the store.
    pub fn clear(&mut self) {
        self.velocity.clear();
        self.phase.clear();
        self.class.clear();
        self.source.clear();
        self.quanta.clear();
        self.id.clear();
        self.still_ms.clear();
        self.soak.clear();
    }
}
