//! Particle–particle interaction: Position Based Fluids (Macklin & Müller, *Position Based Fluids*, ACM TOG 32(4),
//! 2013) on the crate's neighbour grid, with a height field as the boundary. Drops occupy space: they pile up and
//! settle into a body with a flat top in a pit, the thesis's §2.3 picture it could not draw.
//!
//! One step: predict `x* = x + Δt (v + Δt g)`; find each particle's neighbours within the kernel radius h once (the
//! grid, in a fixed order); then `iterations` Jacobi passes of the density constraint `Cᵢ = ρᵢ/ρ₀ − 1` (poly6
//! density, spiky gradients, the multiplier `λᵢ = −Cᵢ / (Σₖ|∇ₖCᵢ|² + ε)`, the correction
//! `Δxᵢ = (1/ρ₀) Σⱼ (λᵢ + λⱼ + s_corr) ∇W`, with the artificial pressure `s_corr = −k (W/W(Δq))ⁿ`), each followed by the
//! boundary projection; then `v = (x* − x)/Δt` and XSPH viscosity. Passes read the previous iterate only, so results
//! are bit-identical for any thread count.
//!
//! The constraint is unilateral (`Cᵢ = max(ρᵢ/ρ₀ − 1, 0)`): particles resist compression but a free surface does not
//! pull them together into clumps; `ρ₀` is the poly6 density of a particle inside a cubic lattice of the rest
//! spacing `2r`, so a body at rest has one particle per `(2r)³`.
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

use crate::error::{Result, WaterError, check_positive, check_range};
use crate::grid_hash::NeighbourGrid;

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
        if !(1..=100).contains(&self.iterations) {
            return Err(WaterError::InvalidParameter {
                name: "pbf iterations",
                reason: format!("{} is not in 1..=100", self.iterations),
            });
        }
        check_positive("pbf relaxation", self.relaxation, 1e6)?;
        check_range("pbf s_corr k", self.s_corr_k, 0.0, 1.0)?;
        if !(1..=8).contains(&self.s_corr_n) {
            return Err(WaterError::InvalidParameter {
                name: "pbf s_corr n",
                reason: format!("{} is not in 1..=8", self.s_corr_n),
            });
        }
        check_range("pbf s_corr dq", self.s_corr_dq, 0.1, 0.3)?;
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
}

/// The poly6 and spiky kernels of radius h.
#[derive(Clone, Copy, Debug)]
struct Kernels {
    h: f32,
    h2: f32,
    poly6: f32,
    spiky: f32,
}

impl Kernels {
    fn new(h: f32) -> Self {
        let pi = std::f32::consts::PI;
        Self { h, h2: h * h, poly6: 315.0 / (64.0 * pi * h.powi(9)), spiky: -45.0 / (pi * h.powi(6)) }
    }

    #[inline]
    fn w(&self, r2: f32) -> f32 {
        if r2 >= self.h2 {
            return 0.0;
        }
        let d = self.h2 - r2;
        self.poly6 * d * d * d
    }

    /// The density a solid half-space adds at height `d` above its surface, and its derivative in `d`: the
    /// ground counted as the rest lattice continued below it (layers at −r, −3r, …, each of 1/s² particles per
    /// area, the poly6 kernel integrated over each layer's plane: `(π/4)·poly6·(h² − z²)⁴`).
    #[inline]
    fn wall(&self, d: f32, r: f32) -> (f32, f32) {
        let s = 2.0 * r;
        let per_area = std::f32::consts::FRAC_PI_4 * self.poly6 / (s * s);
        let (mut rho, mut slope) = (0.0f32, 0.0f32);
        let mut y = -r;
        while d - y < self.h {
            let z = d - y;
            let a = self.h2 - z * z;
            rho += per_area * a * a * a * a;
            slope += per_area * 4.0 * a * a * a * (-2.0 * z);
            y -= s;
        }
        (rho, slope)
    }

    /// ∇W at `r` (spiky), pointing from the particle towards the neighbour's side negated: `∇ᵢ W(xᵢ − xⱼ)`.
    #[inline]
    fn grad(&self, r: Vec3) -> Vec3 {
        r * self.grad_factor(r)
    }

    /// The factor `f` of [`Kernels::grad`] = `r · f` (0 beyond h and at the particle itself).
    #[inline]
    fn grad_factor(&self, r: Vec3) -> f32 {
        let len = r.length();
        if len >= self.h || len <= 1e-9 * self.h {
            return 0.0;
        }
        let d = self.h - len;
        self.spiky * d * d / len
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
    starts: Vec<u32>,
    neighbours: Vec<u32>,
    lambda: Vec<f32>,
    delta: Vec<Vec3>,
    density: Vec<f32>,
    /// Per neighbour pair of an iteration (in the lists' order): the kernel W and the factor of the gradient,
    /// `∇W(d) = d · factor`, found by the λ pass and read again by the displacement pass.
    pair_w: Vec<f32>,
    pair_grad: Vec<f32>,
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
            grid: NeighbourGrid::with_half_cells(),
            predicted: Vec::new(),
            flat: Vec::new(),
            starts: Vec::new(),
            neighbours: Vec::new(),
            lambda: Vec::new(),
            delta: Vec::new(),
            density: Vec::new(),
            pair_w: Vec::new(),
            pair_grad: Vec::new(),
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

    /// The densities of the last step's final positions, relative to ρ₀ (1 at rest inside a body).
    pub fn relative_densities(&self) -> Vec<f32> {
        self.density.iter().map(|d| d / self.rest_density).collect()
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
        // Out of the ground: at least r from the tangent planes of the height field under the particle and a
        // radius away on each side (so a steep wall pushes before the particle's centre is over it), pushed along
        // their normals; then friction on the tangential displacement made meanwhile.
        let project = |q: Vec3, from: Vec3| -> Vec3 {
            let mut out = q;
            let mut floor = None;
            for (k, (ox, oz)) in [(0.0, 0.0), (r, 0.0), (-r, 0.0), (0.0, r), (0.0, -r)].into_iter().enumerate() {
                let at = Vec3::new(out.x + ox, out.y, out.z + oz);
                let Some((g, normal)) = ground(at) else { continue };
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
            out
        };
        // Predict.
        self.predicted.clear();
        self.predicted.extend(x.iter().zip(v.iter()).map(|(xi, vi)| {
            let vi = *vi + p.gravity * dt;
            *xi + vi * dt
        }));
        let predicted = std::mem::take(&mut self.predicted);
        let mut predicted: Vec<Vec3> = predicted.par_iter().zip(x.par_iter()).map(|(q, xi)| project(*q, *xi)).collect();
        // Neighbours within h (themselves included), in the grid's fixed order.
        let h = self.kernels.h;
        self.flat.clear();
        self.flat.extend(predicted.iter().flat_map(|q| q.to_array()));
        self.grid.build(&self.flat, n, |_| true, h);
        self.grid.neighbour_lists(&predicted, h, &mut self.starts, &mut self.neighbours);
        let (starts, nbrs) = (&self.starts, &self.neighbours);
        let k = self.kernels;
        let (rho0, eps, w_dq, lattice) = (self.rest_density, self.epsilon, self.w_dq, self.lattice);
        let near = |i: usize| &nbrs[starts[i] as usize..starts[i + 1] as usize];
        // The ground's share of a particle's density and its gradient (the ground as fluid at rest below it), so
        // particles on the ground are not packed tighter than inside the body.
        let wall = |q: Vec3| -> (f32, Vec3) {
            match ground(q) {
                Some((g, normal)) if normal.y > 0.0 && g.is_finite() => {
                    let d = (q - Vec3::new(q.x, g, q.z)).dot(normal).max(0.0);
                    let (rho, slope) = k.wall(d, r);
                    (rho, normal * slope)
                }
                _ => (0.0, Vec3::ZERO),
            }
        };
        // Macklin's s_corr is a constraint value: as a multiplier it is divided by Σ|∇C|².
        let (s_corr_scale, inv_w_dq) = (-p.s_corr_k / lattice, 1.0 / w_dq);
        for _ in 0..p.iterations {
            // λ from the previous iterate.
            let q = &predicted;
            let walls: Vec<(f32, Vec3)> = q.par_iter().map(|qi| wall(*qi)).collect();
            // Chunks of particles with their pairs' slots, so that the λ pass writes each pair's W and gradient
            // factor once for the displacement pass.
            let pairs = nbrs.len();
            self.pair_w.resize(pairs, 0.0);
            self.pair_grad.resize(pairs, 0.0);
            self.lambda.resize(n, 0.0);
            let mut jobs = Vec::with_capacity(n.div_ceil(PAIR_CHUNK));
            let (mut ws, mut gs, mut ls) = (&mut self.pair_w[..], &mut self.pair_grad[..], &mut self.lambda[..]);
            for c0 in (0..n).step_by(PAIR_CHUNK) {
                let c1 = (c0 + PAIR_CHUNK).min(n);
                let len = (starts[c1] - starts[c0]) as usize;
                let (w_here, w_rest) = std::mem::take(&mut ws).split_at_mut(len);
                let (g_here, g_rest) = std::mem::take(&mut gs).split_at_mut(len);
                let (l_here, l_rest) = std::mem::take(&mut ls).split_at_mut(c1 - c0);
                (ws, gs, ls) = (w_rest, g_rest, l_rest);
                jobs.push((c0, w_here, g_here, l_here));
            }
            jobs.into_par_iter().for_each(|(c0, w_out, g_out, l_out)| {
                let base = starts[c0] as usize;
                for (o, lambda) in l_out.iter_mut().enumerate() {
                    let i = c0 + o;
                    let (mut rho, mut gi, mut sq) = (walls[i].0, walls[i].1 / rho0, 0.0f32);
                    let (from, qi) = (starts[i] as usize - base, q[i]);
                    let slots = w_out[from..].iter_mut().zip(&mut g_out[from..]);
                    for (&j, (w_slot, g_slot)) in near(i).iter().zip(slots) {
                        let d = qi - q[j as usize];
                        let w = k.w(d.length_squared());
                        let f = k.grad_factor(d);
                        *w_slot = w;
                        *g_slot = f;
                        rho += w;
                        let g = d * f / rho0;
                        gi += g;
                        sq += g.length_squared();
                    }
                    let c = (rho / rho0 - 1.0).max(0.0);
                    *lambda = -c / (sq + gi.length_squared() + eps);
                }
            });
            let lambda = &self.lambda;
            let (pair_w, pair_grad) = (&self.pair_w, &self.pair_grad);
            self.delta = (0..n)
                .into_par_iter()
                .map(|i| {
                    // The ground moves nothing: its term carries this particle's multiplier only.
                    let (li, qi) = (lambda[i], q[i]);
                    let mut dx = walls[i].1 * li;
                    let from = starts[i] as usize;
                    for ((&j, &w), &f) in near(i).iter().zip(&pair_w[from..]).zip(&pair_grad[from..]) {
                        let j = j as usize;
                        if j == i {
                            continue;
                        }
                        let d = qi - q[j];
                        let s = s_corr_scale * int_pow(w * inv_w_dq, p.s_corr_n);
                        dx += d * f * (li + lambda[j] + s);
                    }
                    dx / rho0
                })
                .collect();
            let delta = &self.delta;
            predicted = (0..n).into_par_iter().map(|i| project(q[i] + delta[i], x[i])).collect();
        }
        // Velocities, XSPH viscosity (from the new velocities of the neighbours), positions; final densities.
        let q = &predicted;
        let raw: Vec<Vec3> = (0..n).into_par_iter().map(|i| (q[i] - x[i]) / dt).collect();
        let (visc, density): (Vec<Vec3>, Vec<f32>) = (0..n)
            .into_par_iter()
            .map(|i| {
                let (qi, vi) = (q[i], raw[i]);
                let (mut dv, mut rho) = (Vec3::ZERO, wall(qi).0);
                for &j in near(i) {
                    let j = j as usize;
                    let w = k.w((qi - q[j]).length_squared());
                    rho += w;
                    dv += (raw[j] - vi) * w;
                }
                (vi + dv * (p.xsph / rho0), rho)
            })
            .unzip();
        self.density = density;
        for i in 0..n {
            x[i] = q[i];
            v[i] = if visc[i].is_finite() { visc[i] } else { Vec3::ZERO };
        }
        self.predicted = predicted;
        Ok(())
    }
}

/// Particles a job of the λ pass (a fixed size: the split does not depend on the thread count).
const PAIR_CHUNK: usize = 1024;

/// `x` to the small positive power `n` by multiplications (`powi` with a runtime exponent is a library call).
#[inline]
fn int_pow(x: f32, n: i32) -> f32 {
    match n {
        4 => {
            let x2 = x * x;
            x2 * x2
        }
        _ => (1..n).fold(x, |acc, _| acc * x),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_powers_by_multiplication_equal_powi() {
        for n in 1..=8 {
            for x in [0.0f32, 0.3, 1.0, 1.7] {
                let (a, b) = (int_pow(x, n), x.powi(n));
                assert!((a - b).abs() <= 1e-6 * b.abs().max(1.0), "{x}^{n}: {a} against {b}");
            }
        }
    }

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
