//! Falling with quadratic drag in a (possibly moving) air: `dv/dt = g − k |u| u`, `u = v − w`, `k = g / v_t²`, so
//! that the terminal velocity in still air is exactly `v_t`.
//!
//! The step is exact where the relative velocity is vertical (still air, or a drop that has taken the wind's speed):
//! the speed along gravity follows `v_t tanh` (or `v_t tan` while the drop moves up against the air), and the distance
//! its integral `(v_t² / g) ln(cosh b + σ sinh b)`, `b = g dt / v_t`, `σ = s / v_t`. The horizontal relative
//! velocity decays as `e^(−k |u| dt)`, and the speed along gravity is damped by the extra drag that the horizontal
//! part adds (`e^(−k (|u| − |s|) dt)`). Every factor is at most 1, so the speed approaches `v_t` monotonically and never
//! exceeds it, for any step; in a steady wind the drop tends to `(w_x, −v_t, w_z)` exactly.

use serde::{Deserialize, Serialize};

use crate::error::{Result, WaterError, check_positive};

/// Density of water, kg/m³.
pub const WATER_DENSITY: f32 = 1000.0;
/// Density of air at sea level, kg/m³.
pub const AIR_DENSITY: f32 = 1.225;

/// How a drop's terminal velocity follows from its diameter.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum DragLaw {
    /// Atlas, Srivastava & Sekhon (1973), fitted to Gunn & Kinzer's (1949) measurements:
    /// `v_t(D) = 9.65 − 10.3 e^(−0.6 D)` m/s with D in mm, valid for 0.5–6 mm.
    #[default]
    Atlas,
    /// A rigid sphere with drag coefficient `cd`: `v_t = √(8 r ρ_w g / (3 ρ_air C_d))`.
    Quadratic {
        /// The drag coefficient (0.47 for a sphere).
        cd: f32,
    },
    /// An explicit terminal velocity, m/s, whatever the diameter.
    Terminal {
        /// The terminal velocity.
        vt: f32,
    },
}

impl DragLaw {
    /// The diameters (mm) the law accepts.
    pub fn diameter_range(&self) -> (f32, f32) {
        match self {
            DragLaw::Atlas => (0.5, 6.0),
            DragLaw::Quadratic { .. } | DragLaw::Terminal { .. } => (0.01, 100.0),
        }
    }

    /// Checks the law's own parameters.
    pub fn validate(&self) -> Result<()> {
        match *self {
            DragLaw::Atlas => Ok(()),
            DragLaw::Quadratic { cd } => check_positive("cd", cd, 100.0),
            DragLaw::Terminal { vt } => check_positive("terminal velocity", vt, 1000.0),
        }
    }

    /// The terminal velocity (m/s) of a drop of `diameter_mm` under gravity `g`.
    ///
    /// ```
    /// use water::DragLaw;
    /// let vt = DragLaw::Atlas.terminal_velocity(2.0, 9.81).unwrap();
    /// assert!((vt - 6.548).abs() < 1e-3);
    /// let vt = DragLaw::Quadratic { cd: 0.47 }.terminal_velocity(2.0, 9.81).unwrap();
    /// assert!((vt - 6.741).abs() < 1e-3);
    /// assert!(DragLaw::Atlas.terminal_velocity(7.0, 9.81).is_err());
    /// ```
    pub fn terminal_velocity(&self, diameter_mm: f32, g: f32) -> Result<f32> {
        self.validate()?;
        let (lo, hi) = self.diameter_range();
        if !(diameter_mm.is_finite() && diameter_mm >= lo && diameter_mm <= hi) {
            return Err(WaterError::InvalidParameter {
                name: "diameter",
                reason: format!("{diameter_mm} mm is outside the drag law's range {lo}–{hi} mm"),
            });
        }
        check_positive("gravity", g, 1000.0)?;
        let d = diameter_mm as f64;
        let vt = match *self {
            DragLaw::Atlas => 9.65 - 10.3 * (-0.6 * d).exp(),
            DragLaw::Quadratic { cd } => {
                let r = d * 0.5e-3;
                (8.0 * r * WATER_DENSITY as f64 * g as f64 / (3.0 * AIR_DENSITY as f64 * cd as f64)).sqrt()
            }
            DragLaw::Terminal { vt } => vt as f64,
        };
        Ok(vt as f32)
    }
}

/// The constants of one drop size for one step length: what the per-drop update needs, computed once a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FallConstants {
    /// Terminal velocity, m/s.
    pub vt: f32,
    /// `1 / v_t`.
    pub inv_vt: f32,
    /// Drag constant `k = g / v_t²`, 1/m.
    pub k: f32,
    /// `tanh(g dt / v_t)`.
    pub tanh_b: f32,
    /// `ln cosh(g dt / v_t)` (in f64, then rounded: the f32 logarithm of a number this close to 1 would not be).
    pub ln_cosh_b: f32,
    /// `v_t² / g`.
    pub length: f32,
    /// The step, s.
    pub dt: f32,
    /// Gravity, m/s².
    pub g: f32,
}

impl FallConstants {
    /// The constants for terminal velocity `vt`, gravity `g` and step `dt`.
    pub fn new(vt: f32, g: f32, dt: f32) -> Self {
        let b = (g as f64 * dt as f64 / vt as f64).min(40.0);
        FallConstants {
            vt,
            inv_vt: 1.0 / vt,
            k: g / (vt * vt),
            tanh_b: b.tanh() as f32,
            ln_cosh_b: b.cosh().ln() as f32,
            length: vt * vt / g,
            dt,
            g,
        }
    }
}

/// One falling step: the new velocity and the displacement over `c.dt`, for velocity `v` in wind `w` (horizontal;
/// gravity along −y).
#[inline]
pub fn fall_step(c: &FallConstants, v: [f32; 3], w: [f32; 2]) -> ([f32; 3], [f32; 3]) {
    // Relative velocity: horizontal part h, speed along gravity s (positive downwards).
    let (hx, hz) = (v[0] - w[0], v[2] - w[1]);
    let s0 = -v[1];
    let h2 = hx * hx + hz * hz;
    let speed = (h2 + s0 * s0).sqrt();
    let (s1, dy_down) = if s0 >= 0.0 {
        let sigma = s0 * c.inv_vt;
        // v_t (σ + T)/(1 + σT), written as an increment of the exact difference v_t − s so that it keeps
        // converging in f32 down to a few ulps of v_t.
        let s1 = s0 + (c.vt - s0) * (1.0 + sigma) * c.tanh_b / (1.0 + sigma * c.tanh_b);
        // ln(cosh b + σ sinh b) = ln cosh b + ln(1 + σ tanh b).
        (s1, c.length * (c.ln_cosh_b + ln_1p(sigma * c.tanh_b)))
    } else {
        rising(c, s0)
    };
    let moving_across = hx != 0.0 || hz != 0.0;
    let (s1, dy_down, decay) = if moving_across {
        // The horizontal relative speed adds drag on both parts: the horizontal decays, the vertical is damped by
        // the excess of |u| over |s|.
        let decay = (-c.k * speed * c.dt).exp();
        let extra = (-c.k * (speed - s0.abs()) * c.dt).exp();
        (s1 * extra, dy_down * (0.5 + 0.5 * extra), decay)
    } else {
        (s1, dy_down, 1.0)
    };
    // Horizontal displacement: the wind's plus the decaying relative part's integral.
    let travel = if moving_across {
        let rate = c.k * speed;
        if rate * c.dt > 1e-6 { (1.0 - decay) / rate } else { c.dt }
    } else {
        0.0
    };
    // A relative speed within a few ulps of the wind is the wind's own: without this the decay stalls where
    // `w + h·decay` rounds back to `w + h`.
    let settle = |h: f32, w: f32| {
        let h1 = h * decay;
        if h1.abs() <= 1e-6 + 64.0 * f32::EPSILON * w.abs() { 0.0 } else { h1 }
    };
    let v1 = [w[0] + settle(hx, w[0]), -s1, w[1] + settle(hz, w[1])];
    let d = [w[0] * c.dt + hx * travel, -dy_down, w[1] * c.dt + hz * travel];
    (v1, d)
}

/// [`FallConstants`] of eight drops, as lanes (what [`fall_step_x8`] reads).
#[derive(Clone, Copy, Debug)]
pub struct FallLanes {
    vt: wide::f32x8,
    inv_vt: wide::f32x8,
    tanh_b: wide::f32x8,
    length: wide::f32x8,
    ln_cosh_b: wide::f32x8,
    dt: wide::f32x8,
}

impl FallLanes {
    /// One drop size's constants in every lane.
    #[inline]
    pub fn splat(c: &FallConstants) -> Self {
        use wide::f32x8;
        FallLanes {
            vt: f32x8::splat(c.vt),
            inv_vt: f32x8::splat(c.inv_vt),
            tanh_b: f32x8::splat(c.tanh_b),
            length: f32x8::splat(c.length),
            ln_cosh_b: f32x8::splat(c.ln_cosh_b),
            dt: f32x8::splat(c.dt),
        }
    }

    /// Lane `k` with drop `k`'s constants (one splat when they are all the same).
    #[inline]
    pub fn of(c: [&FallConstants; 8]) -> Self {
        use wide::f32x8;
        if c.iter().all(|x| std::ptr::eq(*x, c[0])) {
            return FallLanes::splat(c[0]);
        }
        let lanes = |f: fn(&FallConstants) -> f32| f32x8::from(c.map(f));
        FallLanes {
            vt: lanes(|c| c.vt),
            inv_vt: lanes(|c| c.inv_vt),
            tanh_b: lanes(|c| c.tanh_b),
            length: lanes(|c| c.length),
            ln_cosh_b: lanes(|c| c.ln_cosh_b),
            dt: lanes(|c| c.dt),
        }
    }
}

/// [`fall_step`] for eight drops at once, in coordinate lanes (`v[0]` holds the drops' x velocities, lane `k`
/// drop `k`), for the common case: falling (`v_y ≤ 0`), moving with the air across (no horizontal relative
/// velocity), a step short enough for the series of `ln(1 + x)`. Each lane's result is bit for bit
/// [`fall_step`]'s (the same operations in the same order, in SIMD lanes); the returned bits say which lanes are
/// in that case (bit `k`: drop `k`), the others' results are to be ignored.
#[inline]
pub fn fall_step_x8(
    c: &FallLanes,
    [vx, vy, vz]: [wide::f32x8; 3],
    [wx, wz]: [wide::f32x8; 2],
) -> ([wide::f32x8; 3], [wide::f32x8; 3], u32) {
    use wide::f32x8;
    let (zero, one) = (f32x8::ZERO, f32x8::ONE);
    let (hx, hz) = (vx - wx, vz - wz);
    let s0 = -vy;
    let sigma = s0 * c.inv_vt;
    let s1 = s0 + (c.vt - s0) * (one + sigma) * c.tanh_b / (one + sigma * c.tanh_b);
    let x = sigma * c.tanh_b;
    let series = x
        * (one
            - x * (f32x8::splat(0.5)
                - x * (f32x8::splat(1.0 / 3.0) - x * (f32x8::splat(0.25) - x * f32x8::splat(0.2)))));
    let dy_down = c.length * (c.ln_cosh_b + series);
    let ok = s0.simd_ge(zero) & x.abs().simd_lt(f32x8::splat(0.05)) & hx.simd_eq(zero) & hz.simd_eq(zero);
    // As `fall_step` with no relative motion across: decay 1, travel 0, the relative parts settled to 0.
    let v1 = [wx + zero, -s1, wz + zero];
    let d = [wx * c.dt + hx * zero, -dy_down, wz * c.dt + hz * zero];
    (v1, d, ok.to_bitmask())
}

/// [`fall_step_x8`] on plain arrays, each drop's constants its own.
#[inline]
pub fn fall_step_lanes(
    c: [&FallConstants; 8],
    v: [[f32; 8]; 3],
    w: [[f32; 8]; 2],
) -> ([[f32; 8]; 3], [[f32; 8]; 3], u32) {
    let (v1, d, ok) = fall_step_x8(&FallLanes::of(c), v.map(wide::f32x8::from), w.map(wide::f32x8::from));
    (v1.map(|l| l.to_array()), d.map(|l| l.to_array()), ok)
}

/// The five terms of `ln(1 + x)`'s series [`ln_1p`] uses for |x| < 0.05.
#[inline]
fn ln_1p_series(x: f32) -> f32 {
    x * (1.0 - x * (0.5 - x * (1.0 / 3.0 - x * (0.25 - x * 0.2))))
}

/// `ln(1 + x)`: five terms of its series where they are exact to f32 (|x| < 0.05, a step of 1/60 s gives
/// x ≈ 0.025), the library function elsewhere.
#[inline]
fn ln_1p(x: f32) -> f32 {
    if x.abs() < 0.05 { ln_1p_series(x) } else { x.ln_1p() }
}

/// A drop moving up against gravity and drag (`s < 0`): `s = v_t tan(θ)` rises to 0, then falls as `tanh`.
fn rising(c: &FallConstants, s0: f32) -> (f32, f32) {
    let (vt, g, dt) = (c.vt as f64, c.g as f64, c.dt as f64);
    let theta0 = (s0 as f64 / vt).atan();
    let theta1 = theta0 + g * dt / vt;
    if theta1 <= 0.0 {
        // Still rising: the displacement downwards is −(v_t²/g) ln(cos θ0 / cos θ1).
        let d = (vt * vt / g) * (theta0.cos() / theta1.cos()).ln();
        ((vt * theta1.tan()) as f32, d as f32)
    } else {
        let up = (vt * vt / g) * theta0.cos().ln();
        let rest = theta1 * vt / g;
        let b = g * rest / vt;
        let s1 = vt * b.tanh();
        let down = (vt * vt / g) * b.cosh().ln();
        (s1 as f32, (up + down) as f32)
    }
}

/// Still-air closed forms from rest: velocity `v_t tanh(g t / v_t)` and fallen distance
/// `(v_t² / g) ln cosh(g t / v_t)`.
pub fn closed_form_fall(vt: f64, g: f64, t: f64) -> (f64, f64) {
    let b = g * t / vt;
    (vt * b.tanh(), vt * vt / g * b.cosh().ln())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lanes_fall_bit_for_bit_as_one_drop_at_a_time() {
        // Two drop sizes, steps of 1/60 and 1/2 s; drops falling, rising, at rest, blown across or with the wind.
        let hash = |i: u64| ((i.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 40) as f32) / (1u64 << 24) as f32;
        let consts = [FallConstants::new(6.548, 9.81, 1.0 / 60.0), FallConstants::new(9.137, 9.81, 1.0 / 60.0)];
        let long = FallConstants::new(6.548, 9.81, 0.5);
        let (mut inside, mut outside) = (0, 0);
        for g in 0..4000u64 {
            let c: [&FallConstants; 8] = std::array::from_fn(|k| {
                let i = 8 * g + k as u64;
                if g % 5 == 0 { &long } else { &consts[(hash(3 * i) * 2.0) as usize % 2] }
            });
            let mut v = [[0.0f32; 8]; 3];
            let mut w = [[0.0f32; 8]; 2];
            for k in 0..8 {
                let i = 8 * g + k as u64;
                v[1][k] = 12.0 * hash(11 * i) - 10.0;
                w[0][k] = if g % 3 == 0 { 4.0 * hash(13 * i) - 2.0 } else { 0.0 };
                v[0][k] = if hash(17 * i) < 0.2 { 1.5 } else { w[0][k] };
                v[2][k] = w[1][k];
            }
            let (v1, d, ok) = fall_step_lanes(c, v, w);
            for k in 0..8 {
                let (vo, dout) = fall_step(c[k], [v[0][k], v[1][k], v[2][k]], [w[0][k], w[1][k]]);
                let case = v[1][k] <= 0.0 && v[0][k] == w[0][k] && v[2][k] == w[1][k];
                let series = (-v[1][k] * c[k].inv_vt * c[k].tanh_b).abs() < 0.05;
                assert_eq!(ok >> k & 1 == 1, case && series, "group {g} lane {k}");
                if ok >> k & 1 == 1 {
                    inside += 1;
                    let lane = |a: &[[f32; 8]; 3]| [a[0][k], a[1][k], a[2][k]].map(f32::to_bits);
                    assert_eq!((lane(&v1), lane(&d)), (vo.map(f32::to_bits), dout.map(f32::to_bits)), "{g} {k}");
                } else {
                    outside += 1;
                }
            }
        }
        assert!(inside > 10_000 && outside > 5_000, "{inside} in the lanes' case, {outside} not");
    }

    #[test]
    fn the_short_logarithm_series_is_exact_to_f32() {
        for k in -1000..=1000 {
            let x = k as f32 * 1e-4;
            let exact = (x as f64).ln_1p();
            let got = ln_1p(x) as f64;
            assert!((got - exact).abs() <= 2e-7 * exact.abs() + 1e-12, "{x}: {got} vs {exact}");
        }
        assert!((ln_1p(0.5) - 0.5f32.ln_1p()).abs() < 1e-7);
    }

    fn run(vt: f32, dt: f32, seconds: f32, w: [f32; 2]) -> ([f32; 3], [f32; 3], f32) {
        let c = FallConstants::new(vt, 9.81, dt);
        let (mut v, mut p, mut max_down) = ([0.0f32; 3], [0.0f32; 3], 0.0f32);
        let steps = (seconds / dt).round() as usize;
        for _ in 0..steps {
            let (v1, d) = fall_step(&c, v, w);
            for k in 0..3 {
                p[k] += d[k];
            }
            v = v1;
            max_down = max_down.max(-v[1]);
        }
        (v, p, max_down)
    }

    #[test]
    fn terminal_velocities() {
        let g = 9.81;
        assert!((DragLaw::Atlas.terminal_velocity(2.0, g).unwrap() - 6.548).abs() < 1e-3);
        assert!((DragLaw::Atlas.terminal_velocity(5.0, g).unwrap() - 9.137).abs() < 1e-3);
        assert!((DragLaw::Quadratic { cd: 0.47 }.terminal_velocity(2.0, g).unwrap() - 6.741).abs() < 1e-3);
        assert_eq!(DragLaw::Terminal { vt: 4.0 }.terminal_velocity(1.0, g).unwrap(), 4.0);
        assert!(DragLaw::Atlas.terminal_velocity(0.4, g).is_err());
        assert!(DragLaw::Atlas.terminal_velocity(f32::NAN, g).is_err());
        assert!(DragLaw::Quadratic { cd: -1.0 }.terminal_velocity(2.0, g).is_err());
        assert!(DragLaw::Atlas.terminal_velocity(2.0, 0.0).is_err());
    }

    #[test]
    fn still_air_matches_the_tanh_profile() {
        let vt = 6.548;
        for (dt, tol) in [(1.0 / 60.0, 1e-3), (0.1, 1e-2)] {
            for seconds in [0.5f32, 1.0, 3.0] {
                let (v, p, _) = run(vt, dt, seconds, [0.0, 0.0]);
                let t = (seconds / dt).round() as f64 * dt as f64;
                let (cv, cy) = closed_form_fall(vt as f64, 9.81, t);
                assert!(((-v[1]) as f64 - cv).abs() / cv < tol, "dt {dt} t {t}: v {} vs {cv}", -v[1]);
                assert!(((-p[1]) as f64 - cy).abs() / cy < tol, "dt {dt} t {t}: y {} vs {cy}", -p[1]);
            }
        }
    }

    #[test]
    fn never_exceeds_terminal_velocity_and_rises_monotonically() {
        for dt in [0.001, 0.0166, 0.1, 0.5, 1.0] {
            let c = FallConstants::new(6.548, 9.81, dt);
            let mut v = [0.0f32; 3];
            let mut last = 0.0;
            for _ in 0..200 {
                v = fall_step(&c, v, [0.0, 0.0]).0;
                assert!(-v[1] <= c.vt * (1.0 + 1e-6) && -v[1] >= last, "dt {dt}: {}", -v[1]);
                last = -v[1];
            }
        }
    }

    #[test]
    fn steady_wind_is_reached_exactly() {
        let (v, _, max_down) = run(6.548, 1.0 / 60.0, 120.0, [3.0, -2.0]);
        assert_eq!(v[0], 3.0);
        assert_eq!(v[2], -2.0);
        assert!((v[1] + 6.548).abs() < 1e-5 && max_down <= 6.548 * (1.0 + 1e-6), "{v:?} {max_down}");
    }

    #[test]
    fn a_drop_thrown_up_comes_back_down() {
        let c = FallConstants::new(6.548, 9.81, 0.05);
        let mut v = [0.0, 5.0, 0.0];
        let mut y = 0.0;
        let mut top = 0.0f32;
        for _ in 0..100 {
            let (v1, d) = fall_step(&c, v, [0.0, 0.0]);
            v = v1;
            y += d[1];
            top = top.max(y);
        }
        // Rise height with quadratic drag: (v_t²/2g) ln(1 + v0²/v_t²).
        let expect = 6.548f32.powi(2) / (2.0 * 9.81) * (1.0 + 25.0 / 6.548f32.powi(2)).ln();
        assert!((top - expect).abs() < 0.05, "{top} vs {expect}");
        assert!(y < 0.0 && (v[1] + 6.548).abs() < 1e-3);
    }
}
