//! The simulation's side of merging and splitting: applying the pairs, splashes and breaks of [`crate::merge`] to
//! the store, with the size classes the new diameters need.

use glam::Vec3;
use terrain::facet::facet_at;

use super::*;

impl Simulation {
    /// The size class of diameter `d` mm: an existing one within 1 %, else a new one while there is room (256), else
    /// the nearest. Terminal velocities outside the drag law's range are those of its nearest end.
    pub(super) fn class_for(&mut self, d: f32) -> u8 {
        if let Some(k) = self.classes.iter().position(|&(c, _)| (c - d).abs() <= 0.01 * d) {
            return k as u8;
        }
        if self.classes.len() < 256 {
            let (lo, hi) = self.params.drag.diameter_range();
            if let Ok(vt) = self.params.drag.terminal_velocity(d.clamp(lo, hi), self.params.gravity) {
                self.classes.push((d, vt));
                return (self.classes.len() - 1) as u8;
            }
        }
        let off = |c: f32| (c / d).ln().abs();
        (0..self.classes.len()).min_by(|&a, &b| off(self.classes[a].0).total_cmp(&off(self.classes[b].0))).unwrap_or(0)
            as u8
    }

    /// Merges every overlapping pair of drops (ascending ids, each drop once), then breaks falling drops above the
    /// largest diameter.
    pub(super) fn merge_pass(&mut self, positions: &mut [f32], m: &Merge) {
        let n = self.drops.len();
        let quantum = self.params.quantum;
        let pairs = {
            let d = &self.drops;
            overlapping_pairs(&mut self.grid, &positions[..3 * n], &d.phase, &d.quanta, &d.id, quantum)
        };
        let mut used = vec![false; n];
        let mut absorbed = Vec::new();
        for pair in pairs {
            let (a, b) = (pair.a as usize, pair.b as usize);
            if used[a] || used[b] {
                continue;
            }
            let d = &self.drops;
            let q = d.quanta[a] as u32 + d.quanta[b] as u32;
            if q > m.max_quanta as u32 {
                continue;
            }
            let (wa, wb) = (d.quanta[a] as f32 / q as f32, d.quanta[b] as f32 / q as f32);
            let pa = Vec3::from_slice(&positions[3 * a..3 * a + 3]);
            let pb = Vec3::from_slice(&positions[3 * b..3 * b + 3]);
            let mut pos = pa * wa + pb * wb;
            let mut vel = Vec3::from(d.velocity[a]) * wa + Vec3::from(d.velocity[b]) * wb;
            if d.phase[a] == Phase::Ground {
                let Some(f) = facet_at(&self.map, pos.x, pos.z) else { continue };
                pos.y = f.height(&self.map, pos.x, pos.z);
                vel.y = f.gx * vel.x + f.gz * vel.z;
            }
            let diameter = merged_diameter(self.classes[d.class[a] as usize].0, self.classes[d.class[b] as usize].0);
            let class = self.class_for(diameter);
            let d = &mut self.drops;
            d.quanta[a] = q as u16;
            d.velocity[a] = vel.to_array();
            d.class[a] = class;
            d.still_ms[a] = 0;
            positions[3 * a..3 * a + 3].copy_from_slice(&pos.to_array());
            used[a] = true;
            used[b] = true;
            absorbed.push(b);
        }
        // Highest index first, so that the drop moved into a freed slot is always one that stays.
        absorbed.sort_unstable_by(|x, y| y.cmp(x));
        for b in absorbed {
            self.credit_recycle(b);
            self.balance.merged.add(0);
            self.drops.swap_remove(b, positions);
        }
        let n = self.drops.len();
        for i in 0..n {
            let d = &self.drops;
            if d.phase[i] == Phase::Air && d.quanta[i] >= 2 && self.classes[d.class[i] as usize].0 > m.max_diameter_mm {
                self.break_in_two(i, positions);
            }
        }
    }

    /// Breaks falling drop `i` into two halves of its quanta side by side (their centre of mass where it was), with
    /// its velocity; nothing when the store is full.
    fn break_in_two(&mut self, i: usize, positions: &mut [f32]) {
        if self.drops.len() >= self.drops.capacity() {
            return;
        }
        let d = &self.drops;
        let q = d.quanta[i];
        let parts = partition(q, 2);
        let quantum = self.params.quantum;
        let gap = 1.02 * (contact_radius(parts[0], quantum) + contact_radius(parts[1], quantum));
        let a = std::f32::consts::TAU
            * self.streams.draws(SPLASH_STREAM + 1, self.substeps << 32 | d.id[i] as u64).uniform(0);
        let dir = Vec3::new(a.cos(), 0.0, a.sin());
        let p = Vec3::from_slice(&positions[3 * i..3 * i + 3]);
        let (q0, q1) = (parts[0] as f32 / q as f32, parts[1] as f32 / q as f32);
        let diameter = self.classes[d.class[i] as usize].0;
        let vel = d.velocity[i];
        let (c0, c1) = (self.class_for(diameter * q0.cbrt()), self.class_for(diameter * q1.cbrt()));
        positions[3 * i..3 * i + 3].copy_from_slice(&(p + dir * (gap * q1)).to_array());
        self.drops.quanta[i] = parts[0];
        self.drops.class[i] = c0;
        let id = self.next_id;
        self.next_id = self.next_id.wrapping_add(1);
        let j = self.drops.len();
        self.drops.push(vel, Phase::Air, c1, u8::MAX, parts[1], id);
        positions[3 * j..3 * j + 3].copy_from_slice(&(p - dir * (gap * q0)).to_array());
        self.balance.split.add(0);
    }

    /// Splashes drop `i`, which has just hit the ground with normal speed `v_n`, into `min(q, k_max)` drops on a
    /// ring around it (the store's room permitting; nothing if a child would be off the map's data).
    pub(super) fn splash(&mut self, i: usize, v_n: f32, positions: &mut [f32], m: &Merge) {
        let q = self.drops.quanta[i];
        let room = self.drops.capacity() - self.drops.len();
        let k = (q as usize).min(m.max_children as usize).min(room + 1);
        if k < 2 || self.drops.phase[i] != Phase::Ground {
            return;
        }
        let p = Vec3::from_slice(&positions[3 * i..3 * i + 3]);
        let Some(f) = facet_at(&self.map, p.x, p.z) else { return };
        let n = f.normal().normalize();
        let e1 = (Vec3::X - n * n.x).normalize();
        let e2 = n.cross(e1);
        let parts = partition(q, k as u16);
        let big_r = ring_radius(k, contact_radius(parts[0], self.params.quantum));
        let angle0 = std::f32::consts::TAU
            * self.streams.draws(SPLASH_STREAM, self.substeps << 32 | self.drops.id[i] as u64).uniform(0);
        let (dirs, splash) = splash_velocities(&parts, e1, e2, m.splash_speed * v_n, angle0);
        let mut placed = Vec::with_capacity(k);
        for dir in &dirs {
            let c = p + *dir * big_r;
            let Some(fc) = facet_at(&self.map, c.x, c.z) else { return };
            placed.push((Vec3::new(c.x, fc.height(&self.map, c.x, c.z), c.z), fc));
        }
        let v = Vec3::from(self.drops.velocity[i]);
        let diameter = self.classes[self.drops.class[i] as usize].0;
        for (j, ((c, fc), w)) in placed.into_iter().zip(splash).enumerate() {
            let mut vel = v + w;
            vel.y = fc.gx * vel.x + fc.gz * vel.z;
            let class = self.class_for(diameter * (parts[j] as f32 / q as f32).cbrt());
            let slot = if j == 0 {
                self.drops.quanta[i] = parts[0];
                self.drops.velocity[i] = vel.to_array();
                self.drops.class[i] = class;
                self.drops.still_ms[i] = 0;
                i
            } else {
                let id = self.next_id;
                self.next_id = self.next_id.wrapping_add(1);
                self.drops.push(vel.to_array(), Phase::Ground, class, u8::MAX, parts[j], id);
                self.balance.split.add(0);
                self.drops.len() - 1
            };
            positions[3 * slot..3 * slot + 3].copy_from_slice(&c.to_array());
        }
    }
}
