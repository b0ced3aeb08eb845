//! The wind field `w(x, t) = w₀ + gustiness · G(x, t)`: G is a sum of four seeded travelling waves with random
//! directions, wavelengths around the gust length and periods around the gust period, each of mean square ½ per
//! amplitude unit so that `E|G|² = 1`; its mean over space and time is zero. Each step samples G on a coarse grid over
//! the map (an eighth of the gust length apart) and drops read it bilinearly.

use crate::emit::Streams;
use crate::params::Wind;

const WAVES: usize = 4;

/// One travelling wave: `amplitude · direction · sin(k · x − ω t + φ)`.
#[derive(Clone, Copy, Debug)]
struct Wave {
    direction: [f32; 2],
    k: [f32; 2],
    omega: f32,
    phase: f32,
}

/// The wind of one simulation, sampled per step.
#[derive(Clone, Debug)]
pub struct WindField {
    wind: Wind,
    waves: [Wave; WAVES],
    /// The sampling grid: origin, spacing and size.
    spacing: f32,
    nx: usize,
    nz: usize,
    samples: Vec<[f32; 2]>,
}

impl WindField {
    /// The field of `wind` over a map `extent` world units wide (x and z), its gusts keyed by `streams`.
    pub(crate) fn new(wind: Wind, extent: [f32; 2], streams: &Streams) -> WindField {
        let d = streams.draws(u64::MAX, 0);
        let tau = std::f32::consts::TAU;
        let waves = std::array::from_fn(|i| {
            let a = d.uniform(4 * i) * tau;
            let b = d.uniform(4 * i + 1) * tau;
            let len = wind.gust_length * (0.5 + d.uniform(4 * i + 2));
            let period = wind.gust_period * (0.5 + d.uniform(4 * i + 3));
            Wave {
                direction: [a.cos(), a.sin()],
                k: [tau / len * b.cos(), tau / len * b.sin()],
                omega: tau / period,
                phase: (a + b) % tau,
            }
        });
        let spacing = (wind.gust_length / 8.0).max(extent[0].max(extent[1]) / 256.0).max(1e-3);
        let nx = ((extent[0] / spacing).ceil() as usize + 2).min(259);
        let nz = ((extent[1] / spacing).ceil() as usize + 2).min(259);
        WindField { wind, waves, spacing, nx, nz, samples: vec![[0.0; 2]; nx * nz] }
    }

    /// The wind parameters.
    pub fn wind(&self) -> &Wind {
        &self.wind
    }

    /// Whether the wind has gusts.
    #[inline]
    pub fn gusty(&self) -> bool {
        self.wind.gustiness > 0.0
    }

    /// The wind everywhere when it has no gusts.
    #[inline]
    pub fn steady(&self) -> Option<[f32; 2]> {
        (!self.gusty()).then_some(self.wind.velocity)
    }

    /// The gust field G at (x, z) and time t, evaluated exactly.
    pub fn gust(&self, x: f32, z: f32, t: f64) -> [f32; 2] {
        let amplitude = std::f32::consts::FRAC_1_SQRT_2;
        let mut g = [0.0f32; 2];
        for w in &self.waves {
            let arg = (w.k[0] * x + w.k[1] * z) as f64 - w.omega as f64 * t + w.phase as f64;
            let s = amplitude * arg.sin() as f32;
            g[0] += s * w.direction[0];
            g[1] += s * w.direction[1];
        }
        g
    }

    /// Samples the gusts for time `t` (once a step).
    pub(crate) fn sample(&mut self, t: f64) {
        if !self.gusty() {
            return;
        }
        for j in 0..self.nz {
            for i in 0..self.nx {
                self.samples[j * self.nx + i] = self.gust(i as f32 * self.spacing, j as f32 * self.spacing, t);
            }
        }
    }

    /// The wind at (x, z) for the sampled time: steady part plus bilinearly read gusts.
    #[inline]
    pub fn at(&self, x: f32, z: f32) -> [f32; 2] {
        let w0 = self.wind.velocity;
        if !self.gusty() {
            return w0;
        }
        let gx = (x / self.spacing).clamp(0.0, (self.nx - 1) as f32);
        let gz = (z / self.spacing).clamp(0.0, (self.nz - 1) as f32);
        let (i, j) = ((gx as usize).min(self.nx - 2), (gz as usize).min(self.nz - 2));
        let (fx, fz) = (gx - i as f32, gz - j as f32);
        let s = |a: usize, b: usize| self.samples[b * self.nx + a];
        let (a, b, c, d) = (s(i, j), s(i + 1, j), s(i, j + 1), s(i + 1, j + 1));
        let lerp2 = |k: usize| {
            let top = a[k] + (b[k] - a[k]) * fx;
            let bottom = c[k] + (d[k] - c[k]) * fx;
            top + (bottom - top) * fz
        };
        let g = self.wind.gustiness;
        [w0[0] + g * lerp2(0), w0[1] + g * lerp2(1)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gusts_have_zero_mean_and_unit_mean_square() {
        let wind = Wind { gustiness: 2.0, ..Wind::default() };
        let f = WindField::new(wind, [500.0, 500.0], &Streams::new(3));
        let (mut sum, mut sq, mut n) = ([0.0f64; 2], 0.0f64, 0);
        for i in 0..40 {
            for j in 0..40 {
                for k in 0..40 {
                    let g = f.gust(i as f32 * 37.0, j as f32 * 41.0, k as f64 * 1.3);
                    sum[0] += g[0] as f64;
                    sum[1] += g[1] as f64;
                    sq += (g[0] * g[0] + g[1] * g[1]) as f64;
                    n += 1;
                }
            }
        }
        let n = n as f64;
        assert!((sum[0] / n).abs() < 0.05 && (sum[1] / n).abs() < 0.05, "{sum:?}");
        assert!((sq / n - 1.0).abs() < 0.25, "{}", sq / n);
    }

    #[test]
    fn sampled_field_follows_the_exact_one() {
        let wind = Wind { velocity: [1.0, 0.5], gustiness: 3.0, ..Wind::default() };
        let mut f = WindField::new(wind, [256.0, 256.0], &Streams::new(9));
        f.sample(2.0);
        let w = f.at(100.0, 37.5);
        let g = f.gust(100.0, 37.5, 2.0);
        assert!((w[0] - 1.0 - 3.0 * g[0]).abs() < 0.3 && (w[1] - 0.5 - 3.0 * g[1]).abs() < 0.3);
        let calm = WindField::new(Wind { velocity: [2.0, -1.0], ..Wind::default() }, [10.0, 10.0], &Streams::new(1));
        assert_eq!(calm.at(3.0, 4.0), [2.0, -1.0]);
    }
}
