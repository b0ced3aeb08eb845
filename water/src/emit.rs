//! Emitters: rain over a region (at a rate, or the thesis's finite and recycled systems) and point sources.
//!
//! Every random number of a drop comes from a ChaCha8 stream keyed by `(seed, emitter, emission index)`: the
//! emitter is the stream number and the emission index the word position (16 words a drop), so a drop's start
//! place, time and size do not depend on what else was emitted, on the step lengths or on the thread count.

use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::{Result, WaterError, check_positive, check_range};

/// An axis-aligned rectangle of the map, world units (x and z).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Region {
    /// Lowest x.
    pub x0: f32,
    /// Lowest z.
    pub z0: f32,
    /// Highest x.
    pub x1: f32,
    /// Highest z.
    pub z1: f32,
}

/// How hard it rains.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Intensity {
    /// A rain rate, mm/h, turned into drops with the parcel volume (quanta × quantum) and the region's area.
    MmPerHour(f32),
    /// Drops per second.
    DropsPerSecond(f32),
}

/// Where drops start.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum StartHeight {
    /// This far above the terrain under the start point, m (the thesis's "short distance over the terrain").
    AboveTerrain(f32),
    /// At this height.
    Absolute(f32),
}

/// Drop diameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Diameter {
    /// Every drop this diameter, mm.
    Fixed(f32),
    /// Marshall–Palmer: `N(D) = N₀ e^(−ΛD)`, `Λ = 4.1 R^(−0.21)` mm⁻¹ for a rain rate R (mm/h), truncated to
    /// 0.5–6 mm and drawn in 0.025 mm classes.
    MarshallPalmer {
        /// The rain rate R of the distribution, mm/h.
        rate_mm_h: f32,
    },
}

/// When a rain emits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Schedule {
    /// An infinite system at a rate: by time t exactly `floor(rate · t)` drops.
    Rate(Intensity),
    /// A finite system: `drops` drops, each at a uniformly random start time in `[0, seconds)`; drops that leave
    /// or settle are gone.
    Finite {
        /// How many.
        drops: u64,
        /// Over how long, s.
        seconds: f32,
    },
    /// The thesis's infinite system: `drops` drops first appearing at random times in `[0, seconds)`, each one
    /// re-created (a new emission) as soon as it leaves the map or settles.
    Recycle {
        /// How many.
        drops: u64,
        /// Over how long they first appear, s.
        seconds: f32,
    },
}

/// Rain over a rectangle of the map.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RainEmitter {
    /// Where (`None`: the whole map).
    pub region: Option<Region>,
    /// When and how much.
    pub schedule: Schedule,
    /// Where drops start.
    pub start: StartHeight,
    /// Their diameters (for drag).
    pub diameter: Diameter,
    /// Quanta per drop (the parcel of real rain a simulated drop stands for).
    pub quanta: u16,
}

impl Default for RainEmitter {
    fn default() -> Self {
        RainEmitter {
            region: None,
            schedule: Schedule::Rate(Intensity::DropsPerSecond(1000.0)),
            start: StartHeight::AboveTerrain(20.0),
            diameter: Diameter::Fixed(2.0),
            quanta: 1,
        }
    }
}

/// A spring or a tap: drops from a point at a rate, with an initial velocity spread in a cone.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointSource {
    /// Where, world units.
    pub position: [f32; 3],
    /// Drops per second.
    pub rate: f32,
    /// Initial velocity, m/s.
    pub velocity: [f32; 3],
    /// Half-angle of the cone the velocity is spread in, degrees.
    pub spread_deg: f32,
    /// Drop diameter, mm.
    pub diameter: f32,
    /// Quanta per drop.
    pub quanta: u16,
}

/// A source of drops.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Emitter {
    /// Rain over a region.
    Rain(RainEmitter),
    /// A point source.
    Point(PointSource),
}

/// The random words of one emission.
pub(crate) struct Draws([u32; 16]);

impl Draws {
    /// Word `k` as a uniform number in [0, 1).
    #[inline]
    pub(crate) fn uniform(&self, k: usize) -> f32 {
        (self.0[k] >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }
}

/// Keyed random streams: one ChaCha8 generator per seed, positioned per (emitter, emission).
#[derive(Clone, Debug)]
pub(crate) struct Streams {
    base: ChaCha8Rng,
}

impl Streams {
    pub(crate) fn new(seed: u64) -> Streams {
        Streams { base: ChaCha8Rng::seed_from_u64(seed) }
    }

    /// The 16 words of emission `index` of stream `stream`.
    pub(crate) fn draws(&self, stream: u64, index: u64) -> Draws {
        self.cursor(stream).draws(index)
    }

    /// A reader of stream `stream` for emissions in rising order (what emitters ask for): a run of consecutive
    /// emissions reads on where the last one ended (a test checks the words against fresh positionings).
    pub(crate) fn cursor(&self, stream: u64) -> Cursor {
        let mut rng = self.base.clone();
        rng.set_stream(stream);
        Cursor { rng, next: None }
    }
}

/// A stream read emission by emission: the next emission's words follow the last one's, so a run of consecutive
/// emissions costs one positioning of the generator (each costs a fresh block of four otherwise).
pub(crate) struct Cursor {
    rng: ChaCha8Rng,
    /// The emission the generator stands at.
    next: Option<u64>,
}

impl Cursor {
    /// The 16 words of emission `index` (as [`Streams::draws`]).
    pub(crate) fn draws(&mut self, index: u64) -> Draws {
        if self.next != Some(index) {
            self.rng.set_word_pos(index as u128 * 16);
        }
        let mut w = [0u32; 16];
        for x in &mut w {
            *x = self.rng.next_u32();
        }
        self.next = index.checked_add(1);
        Draws(w)
    }
}

/// Marshall–Palmer diameter classes: 0.5 to 6 mm in 0.025 mm steps.
pub(crate) const MP_CLASSES: usize = 221;

/// The diameter (mm) of Marshall–Palmer class `i`.
pub(crate) fn mp_class_diameter(i: usize) -> f32 {
    0.5 + 0.025 * i as f32
}

/// A diameter drawn from the truncated Marshall–Palmer distribution for rain rate `r` (mm/h), as its class.
pub(crate) fn mp_class(r: f32, u: f32) -> usize {
    let lambda = 4.1 * (r as f64).powf(-0.21);
    let span = 5.5;
    let d = -(1.0 - u as f64 * (1.0 - (-lambda * span).exp())).ln() / lambda;
    ((d / 0.025).round() as usize).min(MP_CLASSES - 1)
}

impl RainEmitter {
    /// Checks the emitter's own fields (the region against the map is checked when it is added).
    pub fn validate(&self) -> Result<()> {
        match self.schedule {
            Schedule::Rate(Intensity::MmPerHour(r)) => check_range("rain rate (mm/h)", r, 0.0, 1e6)?,
            Schedule::Rate(Intensity::DropsPerSecond(r)) => check_range("drops per second", r, 0.0, 1e9)?,
            Schedule::Finite { drops, seconds } | Schedule::Recycle { drops, seconds } => {
                if drops > crate::params::MAX_CAPACITY as u64 * 4 {
                    return Err(WaterError::InvalidParameter {
                        name: "drops",
                        reason: format!("{drops} is above 2²⁶"),
                    });
                }
                check_positive("seconds", seconds, 1e7)?;
            }
        }
        match self.start {
            StartHeight::AboveTerrain(h) => check_range("start height", h, 0.0, 1e5)?,
            StartHeight::Absolute(h) => check_range("start height", h, -1e6, 1e6)?,
        }
        if let Diameter::MarshallPalmer { rate_mm_h } = self.diameter {
            check_positive("Marshall–Palmer rain rate", rate_mm_h, 1e4)?;
        }
        if self.quanta == 0 {
            return Err(WaterError::InvalidParameter { name: "quanta", reason: "a drop carries at least 1".into() });
        }
        Ok(())
    }
}

impl PointSource {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [("position", self.position), ("velocity", self.velocity)] {
            if !v.iter().all(|c| c.is_finite() && c.abs() < 1e7) {
                return Err(WaterError::InvalidParameter { name, reason: format!("{v:?} is not finite") });
            }
        }
        check_range("rate", self.rate, 0.0, 1e9)?;
        check_range("spread", self.spread_deg, 0.0, 180.0)?;
        if self.quanta == 0 {
            return Err(WaterError::InvalidParameter { name: "quanta", reason: "a drop carries at least 1".into() });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keyed_streams_do_not_depend_on_order() {
        let s = Streams::new(7);
        // A cursor reads the same words, in runs and across jumps.
        let mut c = s.cursor(1);
        for k in [0u64, 1, 2, 3, 4, 9, 10, 11, 5, 6, 100_000, 100_001] {
            assert_eq!(c.draws(k).0, s.draws(1, k).0, "emission {k}");
        }
        let a = s.draws(0, 1000).0;
        let _ = s.draws(1, 3);
        assert_eq!(s.draws(0, 1000).0, a);
        assert_ne!(s.draws(0, 1001).0, a);
        assert_ne!(s.draws(1, 1000).0, a);
        assert_ne!(Streams::new(8).draws(0, 1000).0, a);
    }

    #[test]
    fn marshall_palmer_mean() {
        // Truncated exponential on [0.5, 6]: the mean of D − 0.5 is 1/Λ − 5.5 e^(−5.5Λ)/(1 − e^(−5.5Λ)).
        let r = 10.0f32;
        let lambda = 4.1 * (r as f64).powf(-0.21);
        let tail = (-5.5 * lambda).exp();
        let expect = 0.5 + 1.0 / lambda - 5.5 * tail / (1.0 - tail);
        let n = 100_000;
        let mean: f64 =
            (0..n).map(|i| mp_class_diameter(mp_class(r, (i as f32 + 0.5) / n as f32)) as f64).sum::<f64>() / n as f64;
        assert!((mean - expect).abs() < 0.01, "{mean} vs {expect}");
    }
}
