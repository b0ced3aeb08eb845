//! The smoothing kernels of radius h: poly6 for densities, spiky for gradients, and the ground's share of a
//! density as a half-space of fluid at rest.

use glam::Vec3;

/// The poly6 and spiky kernels of radius h.
#[derive(Clone, Copy, Debug)]
pub(super) struct Kernels {
    pub(super) h: f32,
    pub(super) h2: f32,
    pub(super) poly6: f32,
    pub(super) spiky: f32,
}

impl Kernels {
    pub(super) fn new(h: f32) -> Self {
        let pi = std::f32::consts::PI;
        Self { h, h2: h * h, poly6: 315.0 / (64.0 * pi * h.powi(9)), spiky: -45.0 / (pi * h.powi(6)) }
    }

    #[inline]
    pub(super) fn w(&self, r2: f32) -> f32 {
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
    pub(super) fn wall(&self, d: f32, r: f32) -> (f32, f32) {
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
    pub(super) fn grad(&self, r: Vec3) -> Vec3 {
        r * self.grad_factor(r)
    }

    /// The factor `f` of [`Kernels::grad`] = `r · f` (0 beyond h and at the particle itself).
    #[inline]
    pub(super) fn grad_factor(&self, r: Vec3) -> f32 {
        let len = r.length();
        if len >= self.h || len <= 1e-9 * self.h {
            return 0.0;
        }
        let d = self.h - len;
        self.spiky * d * d / len
    }
}
