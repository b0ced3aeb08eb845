//! Particle–particle interaction: Position Based Fluids (Macklin & Müller, *Position Based Fluids*, ACM TOG 32(4),
//! 2013) on the crate's neighbour grid, with a height field as the boundary. Drops occupy space: they pile up and
//! settle into a body with a flat top in a pit, the thesis's §2.3 picture it could not draw.
//!
//! One step: predict `x* = x + Δt (v + Δt g)`; then `iterations` Jacobi passes of the density constraint
//! `Cᵢ = ρᵢ/ρ₀ − 1` (poly6 density, spiky gradients, the multiplier `λᵢ = −Cᵢ / (Σₖ|∇ₖCᵢ|² + ε)`, the correction
//! `Δxᵢ = (ω/ρ₀) Σⱼ (λᵢ + λⱼ + s_corr) ∇W`, with the artificial pressure `s_corr = −k (W/W(Δq))ⁿ`), each followed by
//! the boundary projection; then `v = (x* − x)/Δt` and XSPH viscosity. Passes read the previous iterate only, so
//! results are bit-identical for any thread count.
//!
//! Neighbours are found again for every iteration, on the positions it reads (the grid rebuilt, the pairs found
//! by the `sweep` module); XSPH reads the last iteration's pairs. In a dam break the constraint moves particles by
//! up to a kernel radius within one step, and lists found once on the predicted positions (as Macklin & Müller do)
//! miss the pairs it brings them into: the 97 336-particle dam break then ended a second 6.5 % denser than the
//! rest lattice, where the solver counted 2.8 %. `ω` over-relaxes the Jacobi correction (Macklin et al., *Unified
//! Particle Physics for Real-Time Applications*, 2014, §4.2): with neighbours found each iteration, three passes
//! leave that block 3.2 % dense with ω = 1 and 1.4 % with the default 1.4.
//!
//! Found once a step (`NeighbourSearch::OncePerStep`), the pairs are those within `h (1 + search_skin)` of the
//! predicted positions, Verlet lists: a pair the passes bring within h still counts, as long as it came from no
//! farther than the skin (kernels are zero past h, so the wider lists change no sum otherwise). On the dam-break
//! bench (two threads) a step took 68.6 ms with a skin of 0.1 h against 78.6 ms found every pass, step by step in
//! turns; the block ended 0.91 % dense against 0.43 % (with no skin: 55 ms and 1.57 %, a separate run).
//!
//! The constraint is unilateral (`Cᵢ = max(ρᵢ/ρ₀ − 1, 0)`): particles resist compression but a free surface does not
//! pull them together into clumps; `ρ₀` is the poly6 density of a particle inside a cubic lattice of the rest
//! spacing `2r`. A settled body does not keep that lattice: at ρ₀ it holds 7–21 % more particles per `(2r)³`
//! (measured in a pit 3 to 12 layers deep; its packing's kernel sums are lower than a lattice's), so its surface
//! lies below the level its volume would fill.
//!
//! ```
//! use glam::Vec3;
//! use water::pbf::{Pbf, PbfParams};
//!
//! // A 6 × 6 × 3 block dropped into a flat-bottomed box 0.3 m wide.
//! let params = PbfParams { radius: 0.025, ..PbfParams::default() };
//! let mut pbf = Pbf::new(params).unwrap();
//! let mut x: Vec<Vec3> = (0..108).map(|k| Vec3::new((k % 6) as f32, (k / 36) as f32, (k / 6 % 6) as f32) * 0.05
//!     + Vec3::new(-0.125, 0.1, -0.125)).collect();
//! let mut v = vec![Vec3::ZERO; x.len()];
//! let ground = |p: Vec3| {
//!     let wall = (p.x.abs().max(p.z.abs()) - 0.15).max(0.0) * 20.0; // a steep wall, normal taken as up
//!     Some((wall, Vec3::Y))
//! };
//! for _ in 0..120 {
//!     pbf.step(&mut x, &mut v, 1.0 / 60.0, &ground).unwrap();
//! }
//! assert!(x.iter().all(|p| p.y >= 0.025 - 1e-4 && p.is_finite()), "on the floor, none through it");
//! ```

use glam::Vec3;
use rayon::prelude::*;

use crate::error::{Result, WaterError, check_count, check_positive, check_range};
use crate::grid_hash::NeighbourGrid;

mod kernels;
mod sweep;

use kernels::Kernels;
use sweep::{CHUNK, Pairs};

/// When the solver finds each particle's neighbours.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum NeighbourSearch {
    /// Before every constraint pass, on the positions it reads: the pairs a correction brings together count at
    /// the next pass.
    #[default]
    EveryPass,
    /// Once a step, on the predicted positions, as Macklin & Müller do (with no skin): a third of the searches,
    /// the lists reaching `PbfParams::search_skin` past h.
    OncePerStep,
}

/// The parameters of the interaction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PbfParams {
    /// Particle radius r (m); the rest spacing is 2r.
    pub radius: f32,
    /// Kernel radius h as a multiple of r (default 4, as the issue's dam break: h = 4r).
    pub kernel_scale: f32,
    /// Constraint passes per step (1 to 100; default 3).
    pub iterations: u32,
    /// Relaxation ε of the multiplier's denominator, relative to a lattice particle's Σ|∇C|² (default 0.01).
    pub relaxation: f32,
    /// Artificial pressure: strength k (0.1), exponent n (4) and Δq as a fraction of h (0.2; 0.1 to 0.3).
    pub s_corr_k: f32,
    /// See `s_corr_k`.
    pub s_corr_n: i32,
    /// See `s_corr_k`.
    pub s_corr_dq: f32,
    /// Over-relaxation ω of the Jacobi correction (1 is Macklin & Müller's PBF; 1 to 1.9, default 1.4).
    pub over_relaxation: f32,
    /// When each particle's neighbours are found (default: before every pass).
    pub search: NeighbourSearch,
    /// With `NeighbourSearch::OncePerStep`, how far past h the step's lists reach, as a fraction of h (0 to 1;
    /// default 0.1): pairs the passes bring within h from that far still count. Unused when found every pass.
    pub search_skin: f32,
    /// XSPH viscosity c (0.01).
    pub xsph: f32,
    /// Friction on the ground: the fraction of a projected particle's tangential displacement removed (0 to 1).
    pub friction: f32,
    /// Gravity (m/s²).
    pub gravity: Vec3,
}

impl Default for PbfParams {
    fn default() -> Self {
        Self {
            radius: 0.05,
            kernel_scale: 4.0,
            iterations: 3,
            relaxation: 0.01,
            s_corr_k: 0.1,
            s_corr_n: 4,
            s_corr_dq: 0.2,
            over_relaxation: 1.4,
            search: NeighbourSearch::EveryPass,
            search_skin: 0.1,
            xsph: 0.01,
            friction: 0.1,
            gravity: Vec3::new(0.0, -9.81, 0.0),
        }
    }
}

impl PbfParams {
    /// Checks every parameter (typed errors, never a panic later).
    pub fn validate(&self) -> Result<()> {
        check_positive("pbf radius", self.radius, 1e3)?;
        check_range("pbf kernel scale", self.kernel_scale, 2.0, 8.0)?;
        check_count("pbf iterations", self.iterations, 1, 100)?;
        check_positive("pbf relaxation", self.relaxation, 1e6)?;
        check_range("pbf s_corr k", self.s_corr_k, 0.0, 1.0)?;
        check_count("pbf s_corr n", self.s_corr_n, 1, 8)?;
        check_range("pbf s_corr dq", self.s_corr_dq, 0.1, 0.3)?;
        check_range("pbf over-relaxation", self.over_relaxation, 1.0, 1.9)?;
        check_range("pbf search skin", self.search_skin, 0.0, 1.0)?;
        check_range("pbf xsph", self.xsph, 0.0, 1.0)?;
        check_range("pbf friction", self.friction, 0.0, 1.0)?;
        if !self.gravity.is_finite() || self.gravity.length() > 1e3 {
            return Err(WaterError::InvalidParameter { name: "gravity", reason: format!("{}", self.gravity) });
        }
        Ok(())
    }

    /// The kernel radius h (m).
    pub fn h(&self) -> f32 {
        self.radius * self.kernel_scale
    }

    /// The radius pairs are found within, and the neighbour grid's cells: h, or h (1 + skin) found once a step.
    fn reach(&self) -> f32 {
        match self.search {
            NeighbourSearch::EveryPass => self.h(),
            NeighbourSearch::OncePerStep => self.h() * (1.0 + self.search_skin),
        }
    }
}

/// The solver: parameters, the rest density of its lattice, and the buffers it reuses step after step.
#[derive(Clone, Debug)]
pub struct Pbf {
    params: PbfParams,
    kernels: Kernels,
    /// ρ₀: the poly6 sum of a particle inside the rest lattice (unit masses).
    rest_density: f32,
    /// ε in absolute units.
    epsilon: f32,
    /// W(Δq) of the artificial pressure.
    w_dq: f32,
    /// A lattice particle's Σ|∇C|²: the artificial pressure, a constraint value, is divided by it to be a λ.
    lattice: f32,
    grid: NeighbourGrid,
    predicted: Vec<Vec3>,
    flat: Vec<f32>,
    /// Per chunk of the grid's slots, their neighbour pairs; per slot (the grid's order): the multipliers, the
    /// ground's share of each density and gradient, the positions after a pass, the velocities before XSPH.
    pairs: Vec<Pairs>,
    lambda: Vec<f32>,
    walls: Vec<(f32, Vec3)>,
    /// The ground's shares at the positions the last projection made (in the particles' order after the
    /// prediction, then in the last pass's slots).
    shares: Vec<(f32, Vec3)>,
    moved: Vec<Vec3>,
    /// Each slot's particle (after the first pass, the grid is built on the last pass's slots), and the last
    /// pass's.
    ids: Vec<u32>,
    last_ids: Vec<u32>,
    /// The positions a pass reads, in its slots' order, a 16-byte point each.
    points: Vec<[f32; 4]>,
    velocity: Vec<Vec3>,
    /// The ground's share of each particle's density at the last step's end.
    ground_density: Vec<f32>,
}

impl Pbf {
    /// A solver with validated parameters.
    pub fn new(params: PbfParams) -> Result<Self> {
        params.validate()?;
        let h = params.h();
        let kernels = Kernels::new(h);
        let spacing = 2.0 * params.radius;
        // The lattice neighbourhood of one particle: density and Σ|∇C|².
        let reach = (h / spacing).ceil() as i32;
        let (mut rho, mut grad_sum, mut grad_sq) = (0.0f32, Vec3::ZERO, 0.0f32);
        let mut offsets = Vec::new();
        for x in -reach..=reach {
            for y in -reach..=reach {
                for z in -reach..=reach {
                    offsets.push(Vec3::new(x as f32, y as f32, z as f32) * spacing);
                }
            }
        }
        for r in &offsets {
            rho += kernels.w(r.length_squared());
        }
        for r in &offsets {
            let g = kernels.grad(*r) / rho;
            grad_sum += g;
            grad_sq += g.length_squared();
        }
        let lattice = grad_sq + grad_sum.length_squared();
        let w_dq = kernels.w((params.s_corr_dq * h).powi(2));
        Ok(Self {
            params,
            kernels,
            rest_density: rho,
            epsilon: params.relaxation * lattice,
            w_dq,
            lattice,
            grid: NeighbourGrid::default(),
            predicted: Vec::new(),
            flat: Vec::new(),
            pairs: Vec::new(),
            lambda: Vec::new(),
            walls: Vec::new(),
            shares: Vec::new(),
            moved: Vec::new(),
            ids: Vec::new(),
            last_ids: Vec::new(),
            points: Vec::new(),
            velocity: Vec::new(),
            ground_density: Vec::new(),
        })
    }

    /// Relaxes positions only: the density constraint's passes on `x` as they are (no prediction, no gravity, no
    /// velocities), for particles another model moves (the rain's drops on the ground).
    pub fn relax(&mut self, x: &mut [Vec3], ground: &(impl Fn(Vec3) -> Option<(f32, Vec3)> + Sync)) -> Result<()> {
        let gravity = std::mem::replace(&mut self.params.gravity, Vec3::ZERO);
        let mut v = vec![Vec3::ZERO; x.len()];
        let result = self.step(x, &mut v, 1.0, ground);
        self.params.gravity = gravity;
        result
    }

    /// The parameters.
    pub fn params(&self) -> &PbfParams {
        &self.params
    }

    /// The rest density ρ₀ (of unit-mass particles on the rest lattice).
    pub fn rest_density(&self) -> f32 {
        self.rest_density
    }

    /// The densities of the last step's final positions, relative to ρ₀ (1 at rest inside a body): each
    /// particle's neighbours within h found afresh on those positions, the ground's share included.
    pub fn relative_densities(&self) -> Vec<f32> {
        let q = &self.predicted;
        let flat: Vec<f32> = q.iter().flat_map(|q| q.to_array()).collect();
        let mut grid = NeighbourGrid::with_half_cells();
        grid.build(&flat, q.len(), |_| true, self.kernels.h);
        let k = self.kernels;
        (0..q.len())
            .into_par_iter()
            .map(|i| {
                let mut rho = self.ground_density.get(i).copied().unwrap_or(0.0);
                grid.for_each_near(q[i], k.h, |j| rho += k.w(q[i].distance_squared(q[j])));
                rho / self.rest_density
            })
            .collect()
    }

    /// Advances particles `x` with velocities `v` by `dt` seconds. `ground(p)` gives the height of the boundary
    /// below p's (x, z) and its unit normal there (None: no ground, the particle falls freely); a particle is kept at
    /// least its radius from the tangent plane, pushed out along the normal. Errors: lengths that differ, a non-finite or non-positive `dt`.
    pub fn step(
        &mut self,
        x: &mut [Vec3],
        v: &mut [Vec3],
        dt: f32,
        ground: &(impl Fn(Vec3) -> Option<(f32, Vec3)> + Sync),
    ) -> Result<()> {
        if x.len() != v.len() {
            return Err(WaterError::InvalidParameter {
                name: "particles",
                reason: format!("{} positions but {} velocities", x.len(), v.len()),
            });
        }
        check_positive("pbf dt", dt, 10.0)?;
        let n = x.len();
        if n == 0 {
            return Ok(());
        }
        let p = self.params;
        let r = p.radius;
        let k = self.kernels;
        // The ground's share of a particle's density and its gradient (the ground as fluid at rest below it), so
        // particles on the ground are not packed tighter than inside the body; from the ground's sample under q.
        let wall = |q: Vec3, sample: Option<(f32, Vec3)>| -> (f32, Vec3) {
            match sample {
                Some((g, normal)) if normal.y > 0.0 && g.is_finite() => {
                    let d = (q - Vec3::new(q.x, g, q.z)).dot(normal).max(0.0);
                    let (rho, slope) = k.wall(d, r);
                    (rho, normal * slope)
                }
                _ => (0.0, Vec3::ZERO),
            }
        };
        // Out of the ground: at least r from the tangent planes of the height field under the particle and a
        // radius away on each side (so a steep wall pushes before the particle's centre is over it), pushed along
        // their normals; then friction on the tangential displacement made meanwhile. With the ground's share of
        // the density at the result, for the next pass: from the sample under the particle where nothing moved it.
        let project = |q: Vec3, from: Vec3| -> (Vec3, (f32, Vec3)) {
            let mut out = q;
            let mut floor = None;
            let mut under = None;
            for (k, (ox, oz)) in [(0.0, 0.0), (r, 0.0), (-r, 0.0), (0.0, r), (0.0, -r)].into_iter().enumerate() {
                let at = Vec3::new(out.x + ox, out.y, out.z + oz);
                let sample = ground(at);
                if k == 0 {
                    under = sample;
                }
                let Some((g, normal)) = sample else { continue };
                if !(normal.y > 0.0 && g.is_finite()) {
                    continue;
                }
                let d = (out - Vec3::new(at.x, g, at.z)).dot(normal);
                if d < r {
                    out += normal * (r - d);
                    if k == 0 || floor.is_none() {
                        floor = Some(normal);
                    }
                }
            }
            if let Some(normal) = floor {
                let moved = out - from;
                out -= (moved - normal * moved.dot(normal)) * p.friction;
            }
            if out != q {
                under = ground(out);
            }
            (out, wall(out, under))
        };
        // Predict.
        let mut predicted = std::mem::take(&mut self.predicted);
        let mut shares = std::mem::take(&mut self.shares);
        predicted.resize(n, Vec3::ZERO);
        predicted
            .par_iter_mut()
            .zip(x.par_iter().zip(v.par_iter()))
            .map(|(q, (xi, vi))| {
                let (out, share) = project(*xi + (*vi + p.gravity * dt) * dt, *xi);
                *q = out;
                share
            })
            .collect_into_vec(&mut shares);
        let (rho0, eps, w_dq, lattice) = (self.rest_density, self.epsilon, self.w_dq, self.lattice);
        // Macklin's s_corr is a constraint value: as a multiplier it is divided by Σ|∇C|².
        let s_corr = (-p.s_corr_k / lattice, 1.0 / w_dq, p.s_corr_n);
        let relax = p.over_relaxation / rho0;
        // No correction moves a particle more than a kernel radius a pass: particles stacked on one point, whose
        // multipliers are huge, push their neighbours apart rather than throwing them hundreds of metres a second
        // (a test). The dam break's largest corrections pass half a radius (bounding them there left it 2.1 %
        // dense instead of 1.4 %), not a whole one.
        let max_move = k.h;
        for pass in 0..p.iterations {
            // The grid on this iterate, its pairs found afresh; or, once a step, the first pass's pairs and slots
            // with this iterate's positions.
            let fresh = pass == 0 || p.search == NeighbourSearch::EveryPass;
            if pass == 0 {
                self.rebuild(&predicted);
                self.ids.clear();
                self.ids.extend_from_slice(self.grid.slots().0);
            } else if fresh {
                // On the last pass's positions, in its slots' order: nearly the new order already, so the sort
                // reads and writes in sequence; the new slots' particles through the last pass's.
                let moved = std::mem::take(&mut self.moved);
                self.rebuild(&moved);
                self.moved = moved;
                let Self { grid, ids, last_ids, .. } = self;
                std::mem::swap(ids, last_ids);
                grid.slots().0.par_iter().map(|&k| last_ids[k as usize]).collect_into_vec(ids);
            }
            // This iterate's positions in slot order, a 16-byte point each (for the pairs' gathers): the grid's,
            // or once a step the last pass's in the first pass's slots.
            if fresh {
                let (_, xs, ys, zs) = self.grid.slots();
                let m = self.ids.len();
                (0..m).into_par_iter().map(|s| [xs[s], ys[s], zs[s], 0.0]).collect_into_vec(&mut self.points);
            } else {
                self.moved.par_iter().map(|q| [q.x, q.y, q.z, 0.0]).collect_into_vec(&mut self.points);
            }
            let reach = self.params.reach();
            let Self { grid, pairs, lambda, walls, moved, points, ids, .. } = self;
            // The ground's shares at this iterate, from the projection that made it (in the particles' order
            // before the first pass, then in the last pass's slots).
            let from = &shares;
            if pass == 0 {
                ids.par_iter().map(|&i| from[i as usize]).collect_into_vec(walls);
            } else if fresh {
                grid.slots().0.par_iter().map(|&k| from[k as usize]).collect_into_vec(walls);
            } else {
                // The same slots: the shares are this pass's walls as they are (the pass writes new shares).
                std::mem::swap(walls, &mut shares);
            }
            let items = &ids[..];
            let m = items.len();
            let chunks = m.div_ceil(CHUNK);
            if pairs.len() < chunks {
                pairs.resize_with(chunks, Pairs::default);
            }
            let pairs = &mut pairs[..chunks];
            let walls = &*walls;
            // λ from this iterate, each chunk finding and keeping its pairs.
            lambda.resize(m, 0.0);
            pairs.par_iter_mut().zip(lambda.par_chunks_mut(CHUNK)).enumerate().for_each(|(c, (pairs, out))| {
                pairs.c0 = c * CHUNK;
                sweep::density(grid, &k, pairs, (fresh, &points[..], reach), |o, rho, grad, sq| {
                    let s = c * CHUNK + o;
                    let (rho, gi) = (rho + walls[s].0, (walls[s].1 + grad) / rho0);
                    let c = (rho / rho0 - 1.0).max(0.0);
                    out[o] = -c / (sq / (rho0 * rho0) + gi.length_squared() + eps);
                });
            });
            // The correction (the ground moves nothing: its term carries this particle's multiplier only), then
            // the boundary.
            // Each point carries its multiplier for its neighbours' displacements.
            points.par_iter_mut().zip(lambda.par_iter()).for_each(|(p, &l)| p[3] = l);
            let (lambda, points) = (&*lambda, &points[..]);
            let at = |s: usize| Vec3::from_slice(&points[s][..3]);
            moved.resize(m, Vec3::ZERO);
            shares.resize(m, (0.0, Vec3::ZERO));
            pairs.par_iter().zip(moved.par_chunks_mut(CHUNK).zip(shares.par_chunks_mut(CHUNK))).for_each(
                |(pairs, (out, share))| {
                    for (o, (out, share)) in out.iter_mut().zip(share).enumerate() {
                        let s = pairs.c0 + o;
                        let (q, li) = (at(s), lambda[s]);
                        let dx = walls[s].1 * li + sweep::displacement(points, &k, pairs.of(o), q, li, s_corr);
                        (*out, *share) = project(q + (dx * relax).clamp_length_max(max_move), x[items[s] as usize]);
                    }
                },
            );
        }
        // The last pass's positions, in the particles' order.
        for (s, &i) in self.ids.iter().enumerate() {
            predicted[i as usize] = self.moved[s];
        }
        // Velocities, then XSPH viscosity from the new velocities of the neighbours, over the last pass's pairs
        // (in its slots) at the final positions.
        let Self { pairs, velocity, moved, ground_density, ids, .. } = self;
        let items = &ids[..];
        let m = items.len();
        let q = &*moved;
        (0..m).into_par_iter().map(|s| (q[s] - x[items[s] as usize]) / dt).collect_into_vec(velocity);
        let velocity = &*velocity;
        let visc: Vec<(Vec3, f32)> = (0..m)
            .into_par_iter()
            .map(|s| {
                let dv = sweep::xsph(q, velocity, &k, pairs[s / CHUNK].of(s % CHUNK), s);
                (velocity[s] + dv * (p.xsph / rho0), shares[s].0)
            })
            .collect();
        // Particles outside the grid (not finite) keep their predicted positions, at rest.
        ground_density.clear();
        ground_density.resize(n, 0.0);
        x.par_iter_mut().zip(predicted.par_iter()).for_each(|(x, q)| *x = *q);
        v.par_iter_mut().for_each(|v| *v = Vec3::ZERO);
        for (s, &i) in items.iter().enumerate() {
            let (vel, rho) = visc[s];
            v[i as usize] = if vel.is_finite() { vel } else { Vec3::ZERO };
            ground_density[i as usize] = rho;
        }
        self.predicted = predicted;
        self.shares = shares;
        Ok(())
    }

    /// The neighbour grid on positions `q`, cells of the search's reach.
    fn rebuild(&mut self, q: &[Vec3]) {
        self.flat.resize(3 * q.len(), 0.0);
        self.flat.par_chunks_exact_mut(3).zip(q).for_each(|(f, q)| f.copy_from_slice(&q.to_array()));
        self.grid.build(&self.flat, q.len(), |_| true, self.params.reach());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rest_lattice_has_the_rest_density_and_the_kernels_their_shape() {
        let pbf = Pbf::new(PbfParams::default()).unwrap();
        let k = pbf.kernels;
        assert!(k.w(0.0) > k.w(0.01 * k.h2) && k.w(k.h2) == 0.0);
        let g = k.grad(Vec3::new(0.5 * k.h, 0.0, 0.0));
        assert!(g.x < 0.0 && g.y == 0.0, "∇ᵢW points against xᵢ − xⱼ: {g}");
        assert!(pbf.rest_density() > k.w(0.0));
        for bad in [
            PbfParams { iterations: 0, ..Default::default() },
            PbfParams { iterations: 101, ..Default::default() },
            PbfParams { radius: 0.0, ..Default::default() },
            PbfParams { radius: f32::NAN, ..Default::default() },
            PbfParams { kernel_scale: 1.0, ..Default::default() },
            PbfParams { s_corr_dq: 0.5, ..Default::default() },
            PbfParams { relaxation: -1.0, ..Default::default() },
            PbfParams { over_relaxation: 0.5, ..Default::default() },
            PbfParams { over_relaxation: 2.0, ..Default::default() },
            PbfParams { over_relaxation: f32::NAN, ..Default::default() },
            PbfParams { search_skin: -0.1, ..Default::default() },
            PbfParams { search_skin: 1.5, ..Default::default() },
            PbfParams { search_skin: f32::NAN, ..Default::default() },
        ] {
            assert!(Pbf::new(bad).is_err(), "{bad:?}");
        }
        let mut pbf = pbf;
        let (mut x, mut v) = (vec![Vec3::ZERO; 2], vec![Vec3::ZERO; 3]);
        assert!(pbf.step(&mut x, &mut v, 0.01, &|_| None).is_err(), "lengths differ");
        v.pop();
        assert!(pbf.step(&mut x, &mut v, 0.0, &|_| None).is_err());
        assert!(pbf.step(&mut x, &mut v, f32::NAN, &|_| None).is_err());
    }
}
