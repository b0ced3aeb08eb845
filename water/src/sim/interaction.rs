//! The simulation's side of particle–particle interaction: the drops on the ground relaxed by Position Based
//! Fluids' density constraint after each substep's runoff ([`crate::pbf`]), kept on the terrain.

use glam::Vec3;
use terrain::facet::facet_at;

use super::*;
use crate::pbf::Pbf;

impl Simulation {
    /// Moves the drops on the ground apart where they crowd closer than their rest spacing (`∛quantum`), their
    /// centres kept on the surface; drops in the air or at rest are untouched, and nothing but positions changes
    /// (quanta, velocities and the balance stay).
    pub(super) fn interaction_pass(&mut self, positions: &mut [f32], interaction: &crate::params::Interaction) {
        let on_ground: Vec<usize> = (0..self.drops.len()).filter(|&i| self.drops.phase[i] == Phase::Ground).collect();
        if on_ground.len() < 2 {
            return;
        }
        let wanted = interaction.pbf(self.params.quantum);
        if self.pbf.as_ref().is_none_or(|p| *p.params() != wanted) {
            let Ok(pbf) = Pbf::new(wanted) else { return };
            self.pbf = Some(pbf);
        }
        let Some(pbf) = self.pbf.as_mut() else { return };
        let r = pbf.params().radius;
        let map = &self.map;
        // The ground a radius below the surface: a drop's centre on the surface is a radius from it.
        let ground = |p: Vec3| -> Option<(f32, Vec3)> {
            let f = facet_at(map, p.x, p.z)?;
            Some((f.height(map, p.x, p.z) - r, Vec3::new(-f.gx, 1.0, -f.gz).normalize()))
        };
        let mut x: Vec<Vec3> = on_ground.iter().map(|&i| Vec3::from_slice(&positions[3 * i..3 * i + 3])).collect();
        if pbf.relax(&mut x, &ground).is_err() {
            return;
        }
        for (&i, q) in on_ground.iter().zip(&x) {
            // Back onto the surface where it moved to (off the map it stays where the constraint put it: the next
            // substep's runoff takes it off).
            let y = facet_at(map, q.x, q.z).map_or(q.y, |f| f.height(map, q.x, q.z));
            if q.is_finite() && y.is_finite() {
                positions[3 * i..3 * i + 3].copy_from_slice(&[q.x, y, q.z]);
            }
        }
    }
}
