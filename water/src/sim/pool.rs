//! The pooled particles of [`LakeMode::Particles`]: drops that reached their pit stay in the store
//! ([`Phase::Resting`]) and are moved, each substep, by Position Based Fluids with gravity and the terrain as the
//! boundary ([`crate::pbf::Pbf::step`]), so a pit's water is a body of particles with a flat top — the thesis's
//! §2.3 picture. Particles pushed over a saddle slide on under gravity into the next pit; over no data (off the map,
//! onto nodata) they leave. Drops on the ground that touch the body join it. With `convert_at_rest`, a pooled
//! particle still for the settle time (slower than a rest spacing in that time), or under a lake's level, hands its
//! quanta to the lake model and leaves the store.

use glam::Vec3;
use terrain::facet::facet_at;

use super::*;
use crate::params::Interaction;
use crate::pbf::Pbf;

impl Simulation {
    /// The radius above the ground at which an arriving drop is pooled, while particles are kept.
    pub(super) fn pool_radius(&self) -> Option<f32> {
        match (self.params.lake_mode, &self.params.interaction) {
            (LakeMode::Particles { .. }, Some(i)) => Some(i.pbf(self.params.quantum).radius),
            _ => None,
        }
    }

    /// One substep of length `h` of the pooled particles: the fluid step, then who leaves (over no data) and who
    /// converts (at rest, or under a lake's level, when `convert` is on). Quanta move only to `off_map` and to the
    /// lakes (or the pits' tallies), through [`Simulation::retire`], so the balance stays exact.
    pub(super) fn pool_pass(&mut self, positions: &mut [f32], interaction: &Interaction, h: f32, convert: bool) {
        self.join_pool(positions, interaction.pbf(self.params.quantum).radius);
        let pooled: Vec<usize> = (0..self.drops.len()).filter(|&i| self.drops.phase[i] == Phase::Resting).collect();
        if pooled.is_empty() {
            return;
        }
        let wanted = interaction.pool(self.params.quantum, self.params.gravity);
        if self.pool.as_ref().is_none_or(|p| *p.params() != wanted) {
            let Ok(pbf) = Pbf::new(wanted) else { return };
            self.pool = Some(pbf);
        }
        let Some(pbf) = self.pool.as_mut() else { return };
        let map = &self.map;
        let ground = |p: Vec3| -> Option<(f32, Vec3)> {
            let f = facet_at(map, p.x, p.z)?;
            Some((f.height(map, p.x, p.z), f.normal().normalize()))
        };
        let mut x: Vec<Vec3> = pooled.iter().map(|&i| Vec3::from_slice(&positions[3 * i..3 * i + 3])).collect();
        let mut v: Vec<Vec3> = pooled.iter().map(|&i| Vec3::from(self.drops.velocity[i])).collect();
        if pbf.step(&mut x, &mut v, h, &ground).is_err() {
            return;
        }
        let r = pbf.params().radius;
        let lakes = self.lakes.as_ref().filter(|_| self.params.lakes);
        // Still: slower than one rest spacing in the settle time (the solver's jitter in a body at rest is a few
        // hundredths of a metre a second), or than the settle speed where that is larger.
        let wait = self.params.settle_time * 1000.0;
        let speed = self.params.settle_speed.max(2.0 * r / self.params.settle_time.max(1e-3));
        let step_ms = (h * 1000.0).round() as u16;
        let mut fates: Vec<(usize, Fate)> = Vec::new();
        for ((&i, q), w) in pooled.iter().zip(&x).zip(&v) {
            if !(q.is_finite() && w.is_finite()) {
                // The solver gave up on it (it never has in the tests): it keeps its last state.
                continue;
            }
            positions[3 * i..3 * i + 3].copy_from_slice(&q.to_array());
            self.drops.velocity[i] = w.to_array();
            let Some(f) = facet_at(map, q.x, q.z) else {
                fates.push((i, Fate::Left));
                continue;
            };
            if !convert {
                continue;
            }
            let Some(v) = self.pits.vertex_near(q.x, q.z) else { continue };
            let pit = self.pits.basin_of(v).unwrap_or(0);
            // Under the lake's level (the centre a radius above its own bottom): it joins the lake.
            let under = lakes
                .and_then(|l| l.at_cell(v, map.data()[v]))
                .is_some_and(|(_, level)| q.y - r < level && f.height(map, q.x, q.z) < level);
            let still = &mut self.drops.still_ms[i];
            if w.length() < speed {
                *still = still.saturating_add(step_ms);
            } else {
                *still = 0;
            }
            if under || *still as f32 >= wait {
                fates.push((i, Fate::Settled(pit)));
            }
        }
        for &(i, fate) in fates.iter().rev() {
            let p = Vec3::from_slice(&positions[3 * i..3 * i + 3]);
            let kind = if fate == Fate::Left { EventKind::Leave } else { EventKind::Settle };
            let speed = Vec3::from(self.drops.velocity[i]).length();
            let mut out = ChunkOut::default();
            event(&mut out, kind, self.drops.id[i], p, speed, self.time + h as f64);
            self.take_events(&out.events);
            self.retire(i, fate, positions);
        }
    }

    /// Drops on the ground that touch the pool (a pooled particle within one rest spacing of where the drop's centre
    /// would be, a radius above the ground) join it. Decided on the positions before any joins, in index order.
    fn join_pool(&mut self, positions: &mut [f32], r: f32) {
        let n = self.drops.len();
        let phase = &self.drops.phase;
        if !phase.contains(&Phase::Resting) {
            return;
        }
        let reach = 2.0 * r;
        self.grid.build(positions, n, |i| phase[i] == Phase::Resting, reach);
        let grid = &self.grid;
        let joining: Vec<usize> = (0..n)
            .into_par_iter()
            .with_min_len(1024)
            .filter(|&i| {
                if phase[i] != Phase::Ground {
                    return false;
                }
                let p = Vec3::new(positions[3 * i], positions[3 * i + 1] + r, positions[3 * i + 2]);
                let mut touches = false;
                grid.for_each_near(p, reach, |j| {
                    touches |= p.distance_squared(Vec3::from_slice(&positions[3 * j..3 * j + 3])) < reach * reach;
                });
                touches
            })
            .collect();
        for i in joining {
            self.drops.phase[i] = Phase::Resting;
            self.drops.still_ms[i] = 0;
            positions[3 * i + 1] += r;
        }
    }

    /// Pooled particles left when particles are no longer kept (the mode or the interaction switched off): each
    /// settles into its pit's lake (or tally) at once.
    pub(super) fn dissolve_pool(&mut self, positions: &mut [f32]) {
        for i in (0..self.drops.len()).rev() {
            if self.drops.phase[i] != Phase::Resting {
                continue;
            }
            let pit = self
                .pits
                .vertex_near(positions[3 * i], positions[3 * i + 2])
                .and_then(|v| self.pits.basin_of(v))
                .unwrap_or(0);
            self.retire(i, Fate::Settled(pit), positions);
        }
    }
}
