//! Random fractal terrains: the thesis's spatial subdivision (midpoint displacement of the five new vertices of each
//! square) and the diamond-square variant, deterministic per seed on every machine.

use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::{Result, TerrainError};
use crate::heightmap::HeightMap;

/// Which subdivision.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FractalMethod {
    /// The thesis's spatial subdivision: each square splits into 2×2, its four edge midpoints and its centre are set
    /// to the mean of their parents plus a random perturbation.
    #[default]
    Midpoint,
    /// Diamond-square: centres from the four corners (diamond step), then edge points from their up to four
    /// neighbours (square step).
    DiamondSquare,
}

/// The generator's parameters; saved as JSON they rebuild the same terrain.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FractalParams {
    /// Midpoint or diamond-square.
    #[serde(default)]
    pub method: FractalMethod,
    /// Subdivisions: the map is 2ⁿ + 1 cells square (1 to 14).
    pub iterations: u32,
    /// Each iteration multiplies the perturbation by this (0 < r ≤ 1): smaller is smoother.
    pub roughness: f32,
    /// Perturbation of the first iteration: heights move by up to ± this.
    pub amplitude: f32,
    /// The seed of the ChaCha8 stream.
    pub seed: u64,
    /// Corner heights (top-left, top-right, bottom-left, bottom-right); zero when absent.
    #[serde(default)]
    pub corners: Option<[f32; 4]>,
    /// Cell size of the result.
    #[serde(default = "one")]
    pub cell_size: f32,
}

fn one() -> f32 {
    1.0
}

impl FractalParams {
    /// Parameters for a map of `iterations` subdivisions, roughness 0.5, amplitude 1 and the given seed.
    pub fn new(iterations: u32, seed: u64) -> Self {
        Self {
            method: FractalMethod::Midpoint,
            iterations,
            roughness: 0.5,
            amplitude: 1.0,
            seed,
            corners: None,
            cell_size: 1.0,
        }
    }

    /// The side of the generated map, 2ⁿ + 1.
    pub fn size(&self) -> usize {
        // Saturates for iteration counts no map can have (`check` refuses them).
        1usize.checked_shl(self.iterations).and_then(|s| s.checked_add(1)).unwrap_or(usize::MAX)
    }

    fn check(&self) -> Result<()> {
        let bad = |name, reason: String| Err(TerrainError::InvalidParameter { name, reason });
        if !(1..=14).contains(&self.iterations) {
            return bad("iterations", format!("{} is outside 1..=14", self.iterations));
        }
        if !(self.roughness > 0.0 && self.roughness <= 1.0) {
            return bad("roughness", format!("{} is outside (0, 1]", self.roughness));
        }
        if !(self.amplitude.is_finite() && self.amplitude >= 0.0) {
            return bad("amplitude", format!("{} is not a finite non-negative height", self.amplitude));
        }
        if self.corners.is_some_and(|c| c.iter().any(|v| !v.is_finite())) {
            return bad("corners", "corner heights must be finite".into());
        }
        if !(self.cell_size.is_finite() && self.cell_size > 0.0) {
            return bad("cell_size", format!("{} is not positive", self.cell_size));
        }
        Ok(())
    }
}

/// A uniform value in [−1, 1) from the top 24 bits of the next word: the same on every machine.
fn uniform(rng: &mut ChaCha8Rng) -> f32 {
    (rng.next_u32() >> 8) as f32 * (2.0 / 16_777_216.0) - 1.0
}

/// Generates a fractal terrain of `params.size()`² cells.
///
/// ```
/// use terrain::{FractalParams, FractalMethod, generate};
///
/// let p = FractalParams { roughness: 0.6, ..FractalParams::new(5, 42) };
/// let a = generate(&p).unwrap();
/// assert_eq!((a.width(), a.height()), (33, 33));
/// assert_eq!(a, generate(&p).unwrap(), "the same seed, the same terrain");
/// let d = generate(&FractalParams { method: FractalMethod::DiamondSquare, ..p }).unwrap();
/// assert_ne!(a, d);
/// ```
pub fn generate(params: &FractalParams) -> Result<HeightMap> {
    generate_with_progress(params, &mut |_, _| {})
}

/// [`generate`], telling `progress` how far it is after each row of each level: `progress(done, total)` in units
/// of the squares (midpoint) or points (diamond-square) a level sets, `done` rising to `total` (a progress bar's
/// position and length). The terrain is the same as `generate`'s.
pub fn generate_with_progress(params: &FractalParams, progress: &mut dyn FnMut(u64, u64)) -> Result<HeightMap> {
    params.check()?;
    let n = params.size();
    let mut h = vec![0.0f32; n * n];
    let c = params.corners.unwrap_or([0.0; 4]);
    h[0] = c[0];
    h[n - 1] = c[1];
    h[(n - 1) * n] = c[2];
    h[n * n - 1] = c[3];
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let total = work(n, params.method);
    let mut done = 0u64;
    let mut tick = |units: u64| {
        done += units;
        progress(done, total);
    };
    match params.method {
        FractalMethod::Midpoint => midpoint(&mut h, n, params, &mut rng, &mut tick),
        FractalMethod::DiamondSquare => diamond_square(&mut h, n, params, &mut rng, &mut tick),
    }
    HeightMap::new(n, n, h, params.cell_size)
}

/// The units of work `generate_with_progress` reports for a map of side `n`: per level, the squares (midpoint) or
/// the points set by both steps (diamond-square).
fn work(n: usize, method: FractalMethod) -> u64 {
    let mut total = 0u64;
    let mut side = n - 1;
    while side > 1 {
        let half = side / 2;
        let across = ((n - 1) / side) as u64;
        total += across * across;
        if method == FractalMethod::DiamondSquare {
            total += (0..n).step_by(half).map(|y| square_row_points(n, y, half, side) as u64).sum::<u64>();
        }
        side = half;
    }
    total
}

/// The points of row `y` of a diamond-square level's square step.
fn square_row_points(n: usize, y: usize, half: usize, side: usize) -> usize {
    let start = if (y / half).is_multiple_of(2) { half } else { 0 };
    (start..n).step_by(side).len()
}

fn midpoint(h: &mut [f32], n: usize, p: &FractalParams, rng: &mut ChaCha8Rng, tick: &mut dyn FnMut(u64)) {
    let mut set = vec![false; n * n];
    for i in [0, n - 1, (n - 1) * n, n * n - 1] {
        set[i] = true;
    }
    let mut amp = p.amplitude;
    let mut side = n - 1;
    while side > 1 {
        let half = side / 2;
        for y in (0..n - 1).step_by(side) {
            for x in (0..n - 1).step_by(side) {
                let (tl, tr, bl, br) =
                    (h[y * n + x], h[y * n + x + side], h[(y + side) * n + x], h[(y + side) * n + x + side]);
                // The five new vertices in a fixed order; an edge midpoint a neighbour already set keeps its value.
                for (px, py, mean) in [
                    (x + half, y, (tl + tr) * 0.5),
                    (x, y + half, (tl + bl) * 0.5),
                    (x + half, y + half, (tl + tr + bl + br) * 0.25),
                    (x + side, y + half, (tr + br) * 0.5),
                    (x + half, y + side, (bl + br) * 0.5),
                ] {
                    let i = py * n + px;
                    if !set[i] {
                        h[i] = mean + uniform(rng) * amp;
                        set[i] = true;
                    }
                }
            }
            tick(((n - 1) / side) as u64);
        }
        amp *= p.roughness;
        side = half;
    }
}

fn diamond_square(h: &mut [f32], n: usize, p: &FractalParams, rng: &mut ChaCha8Rng, tick: &mut dyn FnMut(u64)) {
    let mut amp = p.amplitude;
    let mut side = n - 1;
    while side > 1 {
        let half = side / 2;
        for y in (half..n).step_by(side) {
            for x in (half..n).step_by(side) {
                let mean = (h[(y - half) * n + x - half]
                    + h[(y - half) * n + x + half]
                    + h[(y + half) * n + x - half]
                    + h[(y + half) * n + x + half])
                    * 0.25;
                h[y * n + x] = mean + uniform(rng) * amp;
            }
            tick(((n - 1) / side) as u64);
        }
        for y in (0..n).step_by(half) {
            let start = if (y / half).is_multiple_of(2) { half } else { 0 };
            for x in (start..n).step_by(side) {
                let mut sum = 0.0;
                let mut count = 0.0;
                if y >= half {
                    sum += h[(y - half) * n + x];
                    count += 1.0;
                }
                if y + half < n {
                    sum += h[(y + half) * n + x];
                    count += 1.0;
                }
                if x >= half {
                    sum += h[y * n + x - half];
                    count += 1.0;
                }
                if x + half < n {
                    sum += h[y * n + x + half];
                    count += 1.0;
                }
                h[y * n + x] = sum / count + uniform(rng) * amp;
            }
            tick(square_row_points(n, y, half, side) as u64);
        }
        amp *= p.roughness;
        side = half;
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn progress_rises_to_its_total_and_the_terrain_is_the_same() {
        for method in [FractalMethod::Midpoint, FractalMethod::DiamondSquare] {
            let p = FractalParams { method, ..FractalParams::new(6, 3) };
            let mut seen: Vec<(u64, u64)> = Vec::new();
            let map = generate_with_progress(&p, &mut |d, t| seen.push((d, t))).unwrap();
            assert_eq!(map, generate(&p).unwrap(), "{method:?}");
            let total = seen[0].1;
            assert!(seen.len() > 6, "{method:?}: reported row by row ({} times)", seen.len());
            assert!(seen.windows(2).all(|w| w[0].0 < w[1].0 && w[1].1 == total), "{method:?}: rising");
            assert_eq!(seen.last().unwrap().0, total, "{method:?}: ends at its total");
        }
    }
    use super::*;

    #[test]
    fn every_cell_is_set_and_corners_are_kept() {
        for method in [FractalMethod::Midpoint, FractalMethod::DiamondSquare] {
            let p = FractalParams {
                method,
                corners: Some([1.0, 2.0, 3.0, 4.0]),
                amplitude: 0.0,
                ..FractalParams::new(3, 1)
            };
            let m = generate(&p).unwrap();
            assert_eq!((m.at(0, 0), m.at(8, 0), m.at(0, 8), m.at(8, 8)), (1.0, 2.0, 3.0, 4.0));
            // Zero amplitude: a bilinear-ish smooth surface between the corners, no cell left at 0 in the middle.
            assert!(m.data().iter().all(|h| (1.0..=4.0).contains(h)), "{method:?}: {:?}", m.data());
        }
    }

    #[test]
    fn roughness_shrinks_the_detail_and_parameters_are_checked() {
        let smooth = generate(&FractalParams { roughness: 0.3, amplitude: 10.0, ..FractalParams::new(6, 9) }).unwrap();
        let rough = generate(&FractalParams { roughness: 0.9, amplitude: 10.0, ..FractalParams::new(6, 9) }).unwrap();
        let bumpiness = |m: &HeightMap| m.data().windows(2).map(|w| (w[1] - w[0]).abs()).sum::<f32>();
        assert!(bumpiness(&rough) > 2.0 * bumpiness(&smooth));
        assert!(generate(&FractalParams::new(0, 1)).is_err());
        assert!(generate(&FractalParams { roughness: 0.0, ..FractalParams::new(3, 1) }).is_err());
        assert!(generate(&FractalParams { amplitude: f32::NAN, ..FractalParams::new(3, 1) }).is_err());
    }

    #[test]
    fn the_stream_is_pinned() {
        // The same numbers on every machine and build: a change here changes every saved terrain.
        let m = generate(&FractalParams::new(2, 7)).unwrap();
        let bits: Vec<u32> = m.data().iter().map(|h| h.to_bits()).collect();
        assert_eq!(
            bits,
            [
                0, 3189732660, 3208139130, 3175672816, 0, 3209583731, 3197178066, 3213732572, 3206891217, 3205957871,
                3207542106, 3205436264, 3206728110, 3213398030, 3207200078, 3205901219, 3183743812, 3207606426,
                3202657951, 1042399416, 0, 3199933388, 3203100076, 3196851558, 0
            ]
        );
    }
}
