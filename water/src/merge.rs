//! Merging and splitting drops (on with [`WaterParams::merge`](crate::WaterParams::merge)).
//!
//! - **Merging.** A drop is a parcel of `q` quanta; its contact sphere holds that volume,
//!   `r = ∛(3 q V_quantum / 4π)` ([`contact_radius`]). Two drops of the same phase (both falling, or both on the
//!   ground) whose spheres overlap merge: quanta add, momentum is kept (`v = (q_a v_a + q_b v_b)/(q_a + q_b)`), the
//!   position is the quanta-weighted mean (on the ground, put back on the surface) and the diameter grows with the
//!   volume, `D = ∛(D_a³ + D_b³)` ([`merged_diameter`]). The pairs are found on a [`NeighbourGrid`] with cells twice
//!   the largest contact radius and taken in ascending order of their drops' ids, each drop merging at most once a
//!   substep, the lower id surviving — so the result does not depend on the store's order or the thread count. A
//!   merge that would pass [`Merge::max_quanta`] does not happen.
//! - **Breaking.** A falling drop whose diameter passes [`Merge::max_diameter_mm`] breaks in two halves of its
//!   quanta, side by side, with its velocity.
//! - **Splashing.** A falling drop that hits the ground with a Weber number `We = ρ v_n² D / σ` ([`weber`]) above
//!   [`Merge::weber_critical`] and at least 2 quanta becomes `k = min(q, k_max)` drops ([`partition`]) thrown along
//!   the plane from a seeded angle at a fraction of the impact speed, placed without overlap, their splash
//!   velocities' quanta-weighted sum zero ([`splash_velocities`]): the children's mean velocity is the parent's
//!   along the plane.
//!
//! Quanta are conserved exactly; the [`Balance`](crate::Balance) counts merged-away drops in `merged` and the drops
//! splits made in `split`.
//!
//! [`Merge`]: crate::Merge
//! [`Merge::max_quanta`]: crate::Merge::max_quanta
//! [`Merge::max_diameter_mm`]: crate::Merge::max_diameter_mm
//! [`Merge::weber_critical`]: crate::Merge::weber_critical

use glam::Vec3;
use rayon::prelude::*;

use crate::drops::Phase;
use crate::grid_hash::NeighbourGrid;

/// Surface tension of water, N/m.
pub const SURFACE_TENSION: f32 = 0.0728;

/// Density of water, kg/m³.
pub const WATER_DENSITY: f32 = 1000.0;

/// The Weber number of an impact at normal speed `v_n` (m/s) of a drop of diameter `d_mm` (mm).
///
/// ```
/// let we = water::merge::weber(6.5, 2.0);
/// assert!((we - 1160.7).abs() < 0.1, "{we}");
/// assert!((water::merge::weber(2.0, 0.5) - 27.47).abs() < 0.01);
/// ```
pub fn weber(v_n: f32, d_mm: f32) -> f32 {
    WATER_DENSITY * v_n * v_n * (d_mm * 1e-3) / SURFACE_TENSION
}

/// The diameter of the drop two drops make: `∛(D_a³ + D_b³)` (two equal drops: × ∛2).
///
/// ```
/// let d = water::merge::merged_diameter(2.0, 2.0);
/// assert!((d - 2.0 * 2f32.cbrt()).abs() < 1e-6);
/// ```
pub fn merged_diameter(a: f32, b: f32) -> f32 {
    (a * a * a + b * b * b).cbrt()
}

/// The radius (m) of the sphere holding `q` quanta of `quantum` m³ each.
///
/// ```
/// let r = water::merge::contact_radius(1, 4.0 / 3.0 * std::f64::consts::PI * 1e-6);
/// assert!((r - 0.01).abs() < 1e-7, "a 1 cm sphere: {r}");
/// ```
pub fn contact_radius(q: u16, quantum: f64) -> f32 {
    (3.0 * q as f64 * quantum / (4.0 * std::f64::consts::PI)).cbrt() as f32
}

/// An integer partition of `q` quanta into `k` parts as equal as they can be (the first `q mod k` one larger).
///
/// ```
/// assert_eq!(water::merge::partition(7, 3), vec![3, 2, 2]);
/// assert_eq!(water::merge::partition(4, 4), vec![1, 1, 1, 1]);
/// ```
pub fn partition(q: u16, k: u16) -> Vec<u16> {
    let k = k.clamp(1, q.max(1));
    (0..k).map(|j| q / k + u16::from(j < q % k)).collect()
}

/// The splash velocities of `parts` drops thrown along the plane spanned by `e1`, `e2` (unit, orthogonal) at
/// `speed`, the first at `angle0` and the rest evenly around; the quanta-weighted mean is subtracted, so
/// `Σ q_j w_j = 0` (to f32 rounding). Returns the directions (unit) and the velocities.
///
/// ```
/// use glam::Vec3;
/// let (dirs, w) = water::merge::splash_velocities(&[3, 2, 2], Vec3::X, Vec3::Z, 1.5, 0.3);
/// assert_eq!(dirs.len(), 3);
/// let sum: Vec3 = w.iter().zip([3.0, 2.0, 2.0]).map(|(w, q)| *w * q).sum();
/// assert!(sum.length() < 1e-5);
/// ```
pub fn splash_velocities(parts: &[u16], e1: Vec3, e2: Vec3, speed: f32, angle0: f32) -> (Vec<Vec3>, Vec<Vec3>) {
    let k = parts.len().max(1) as f32;
    let dirs: Vec<Vec3> = (0..parts.len())
        .map(|j| {
            let a = angle0 + std::f32::consts::TAU * j as f32 / k;
            e1 * a.cos() + e2 * a.sin()
        })
        .collect();
    let total: f32 = parts.iter().map(|&q| q as f32).sum();
    let mean = dirs.iter().zip(parts).map(|(d, &q)| *d * (speed * q as f32)).sum::<Vec3>() / total.max(1.0);
    let w = dirs.iter().map(|d| *d * speed - mean).collect();
    (dirs, w)
}

/// The distance from the centre at which `k` drops of contact radius `r` sit evenly around a circle without
/// overlapping (neighbours 2 % further apart than touching).
pub fn ring_radius(k: usize, r: f32) -> f32 {
    let k = k.max(2) as f32;
    1.02 * r / (std::f32::consts::PI / k).sin()
}

/// A pair of overlapping drops: ids (lower first) and store indices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct Pair {
    pub id_a: u32,
    pub id_b: u32,
    pub a: u32,
    pub b: u32,
}

/// Every pair of drops of one phase (falling or on the ground) whose contact spheres overlap, in ascending id
/// order, found on `grid` (rebuilt here over the first `n` positions).
pub(crate) fn overlapping_pairs(
    grid: &mut NeighbourGrid,
    positions: &[f32],
    phase: &[Phase],
    quanta: &[u16],
    id: &[u32],
    quantum: f64,
) -> Vec<Pair> {
    let n = phase.len();
    let moving = |i: usize| phase[i] != Phase::Resting;
    let q_max = (0..n).filter(|&i| moving(i)).map(|i| quanta[i]).max().unwrap_or(0);
    if q_max == 0 {
        return Vec::new();
    }
    let reach = 2.0 * contact_radius(q_max, quantum);
    grid.build(positions, n, moving, reach);
    let radius: Vec<f32> = quanta.par_iter().with_min_len(4096).map(|&q| contact_radius(q, quantum)).collect();
    let grid = &*grid;
    let mut pairs: Vec<Pair> = grid
        .order()
        .par_iter()
        .with_min_len(1024)
        .flat_map_iter(|&i| {
            let i = i as usize;
            let p = Vec3::from_slice(&positions[3 * i..3 * i + 3]);
            let mut found = Vec::new();
            grid.for_each_near(p, reach, |j| {
                if phase[j] == phase[i] && id[i] < id[j] {
                    let q = Vec3::from_slice(&positions[3 * j..3 * j + 3]);
                    let r = radius[i] + radius[j];
                    if p.distance_squared(q) < r * r {
                        found.push(Pair { id_a: id[i], id_b: id[j], a: i as u32, b: j as u32 });
                    }
                }
            });
            found.into_iter()
        })
        .collect();
    pairs.par_sort_unstable();
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partitions_conserve_quanta() {
        for q in 1..200u16 {
            for k in 1..=16u16 {
                let p = partition(q, k);
                assert_eq!(p.iter().map(|&x| x as u32).sum::<u32>(), q as u32);
                assert_eq!(p.len(), k.min(q) as usize);
                assert!(p.iter().all(|&x| x >= 1));
                assert!(p.iter().max().unwrap() - p.iter().min().unwrap() <= 1);
            }
        }
    }

    #[test]
    fn ring_neighbours_do_not_overlap() {
        for k in 2..=16 {
            let r = 0.01;
            let big_r = ring_radius(k, r);
            let a = Vec3::new(big_r, 0.0, 0.0);
            let t = std::f32::consts::TAU / k as f32;
            let b = Vec3::new(big_r * t.cos(), 0.0, big_r * t.sin());
            assert!(a.distance(b) > 2.0 * r, "k = {k}");
        }
    }

    #[test]
    fn pairs_are_the_overlapping_ones_of_one_phase() {
        // Drops of 1 quantum, radius 0.1: 0–1 overlap (0.15 apart), 1–2 do not (0.25), 3 is on the ground.
        let quantum = 4.0 / 3.0 * std::f64::consts::PI * 1e-3;
        let pos = [0.0, 0.0, 0.0, 0.15, 0.0, 0.0, 0.40, 0.0, 0.0, 0.05, 0.0, 0.0];
        let phase = [Phase::Air, Phase::Air, Phase::Air, Phase::Ground];
        let mut g = NeighbourGrid::default();
        let pairs = overlapping_pairs(&mut g, &pos, &phase, &[1, 1, 1, 1], &[7, 3, 9, 1], quantum);
        assert_eq!(pairs, vec![Pair { id_a: 3, id_b: 7, a: 1, b: 0 }]);
    }
}
