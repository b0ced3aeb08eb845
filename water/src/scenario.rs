//! Analytic scenarios: a drop on an inclined plane, with the closed forms the simulation must reproduce, and the
//! thesis's Table 4.2 ("time to leave the terrain" for α_z = 45°, α_x ∈ {30°, 45°}, µ ∈ {0.1, 0.25, 0.5}).

use terrain::HeightMap;

use crate::error::{Result, WaterError};
use crate::params::{RunoffModel, WaterParams};
use crate::sim::Simulation;
use crate::stats::EventKind;

/// A plane `h = x tan α_x + z tan α_z` on a `width × height` grid of 1 m cells.
pub fn plane_map(alpha_x_deg: f64, alpha_z_deg: f64, width: usize, height: usize) -> Result<HeightMap> {
    let (tx, tz) = (alpha_x_deg.to_radians().tan(), alpha_z_deg.to_radians().tan());
    let data = (0..width * height).map(|i| ((i % width) as f64 * tx + (i / width) as f64 * tz) as f32).collect();
    Ok(HeightMap::new(width, height, data, 1.0)?)
}

/// The closed-form time for a drop released at rest at horizontal distance `x0` from the plane's low edge x = 0
/// to reach it, or `None` when static friction holds it (`|G| ≤ µ`, per axis in the thesis model).
///
/// Plane model: the drop runs straight down the fall line with horizontal acceleration
/// `A = g (|G| − µ) / (1 + |G|²)` and `t = √(2 · x0 · |G| / (A tan α_x))`. Thesis model: `t = √(2 x0 / a_x)`,
/// `a_x = g (sin α_x cos α_x − µ cos² α_x)`.
///
/// ```
/// use water::{RunoffModel, scenario::closed_form_exit};
/// let t = closed_form_exit(RunoffModel::Plane, 30.0, 0.0, 0.1, 9.81, 10.0).unwrap();
/// assert!((t - 2.3863).abs() < 1e-4);
/// assert!(closed_form_exit(RunoffModel::Plane, 20.0, 0.0, 0.5, 9.81, 10.0).is_none());
/// ```
pub fn closed_form_exit(
    model: RunoffModel,
    alpha_x_deg: f64,
    alpha_z_deg: f64,
    mu: f64,
    g: f64,
    x0: f64,
) -> Option<f64> {
    let (tx, tz) = (alpha_x_deg.to_radians().tan(), alpha_z_deg.to_radians().tan());
    match model {
        RunoffModel::Plane => {
            let slope = tx.hypot(tz);
            if slope <= mu || tx <= 0.0 {
                return None;
            }
            let a = g * (slope - mu) / (1.0 + slope * slope);
            Some((2.0 * x0 * slope / (a * tx)).sqrt())
        }
        RunoffModel::ThesisPerAxis => {
            if tx <= mu {
                return None;
            }
            let a = g * (tx - mu) / (1.0 + tx * tx);
            Some((2.0 * x0 / a).sqrt())
        }
    }
}

/// The most steps one run may take: 10⁸ (a million simulated seconds at 60 steps a second is 6 × 10⁷).
pub const MAX_STEPS: u64 = 100_000_000;

/// The number of steps of `dt` nearest to `seconds` (at least one), or a typed error when `dt` is not a positive
/// time, `seconds` not a finite duration, or the count passes [`MAX_STEPS`] (a run that would not end).
///
/// ```
/// assert_eq!(water::scenario::steps_for(1.0, 0.25).unwrap(), 4);
/// assert!(water::scenario::steps_for(1.0, 1e-12).is_err());
/// ```
pub fn steps_for(seconds: f64, dt: f32) -> Result<u64> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(WaterError::InvalidParameter { name: "dt", reason: format!("{dt} is not a positive time") });
    }
    if !(seconds.is_finite() && seconds >= 0.0) {
        return Err(WaterError::InvalidParameter { name: "seconds", reason: format!("{seconds} is not a duration") });
    }
    let steps = (seconds / dt as f64).round().max(1.0);
    if steps > MAX_STEPS as f64 {
        return Err(WaterError::InvalidParameter {
            name: "dt",
            reason: format!("{seconds} s in steps of {dt} s is more than {MAX_STEPS} steps"),
        });
    }
    Ok(steps as u64)
}

/// Simulates one drop released at (x0, z0) — at rest on the plane, or `drop_height` above it — and returns the
/// simulated time at which it leaves the map (`None` if it is still there after `max_seconds`), and its exit speed.
pub fn simulate_exit(
    map: &HeightMap,
    params: &WaterParams,
    x0: f32,
    z0: f32,
    drop_height: Option<f32>,
    dt: f32,
    max_seconds: f32,
) -> Result<Option<(f64, f32)>> {
    let params = WaterParams { capacity: 1, settle_time: 60.0, ..params.clone() };
    let mut sim = Simulation::new(map, params)?;
    let mut pos = sim.new_positions();
    match drop_height {
        None => sim.place_drop(&mut pos, [x0, 0.0, z0], [0.0; 3], true, 1)?,
        Some(h) => {
            let y = terrain::facet::facet_at(map, x0, z0).map_or(0.0, |f| f.height(map, x0, z0)) + h;
            sim.place_drop(&mut pos, [x0, y, z0], [0.0; 3], false, 1)?
        }
    };
    for _ in 0..steps_for(max_seconds as f64, dt)? {
        sim.step(&mut pos, dt)?;
        if let Some(e) = sim.events().iter().find(|e| e.kind == EventKind::Leave) {
            return Ok(Some((e.time, e.speed)));
        }
        if sim.live() == 0 {
            return Ok(None);
        }
    }
    Ok(None)
}

/// One row of Table 4.2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Table42Row {
    /// α_x, degrees.
    pub alpha_x: f64,
    /// µ.
    pub mu: f64,
    /// The model.
    pub model: RunoffModel,
    /// Simulated exit time, s.
    pub simulated: Option<f64>,
    /// Closed form, s (released at rest only).
    pub closed_form: Option<f64>,
}

/// Table 4.2's scenario: a plane with α_z = 45° on a 33 × 257 grid of 1 m cells, the drop released at
/// (30.5, 200) — at rest, or from `drop_height` above — leaving through x = 0; both models, six cases each.
pub fn table42(dt: f32, drop_height: Option<f32>) -> Result<Vec<Table42Row>> {
    let mut rows = Vec::new();
    for model in [RunoffModel::Plane, RunoffModel::ThesisPerAxis] {
        for alpha_x in [30.0, 45.0] {
            let map = plane_map(alpha_x, 45.0, 33, 257)?;
            for mu in [0.1, 0.25, 0.5] {
                let params = WaterParams { friction: mu as f32, runoff: model, ..WaterParams::default() };
                let simulated = simulate_exit(&map, &params, 30.5, 200.0, drop_height, dt, 60.0)?.map(|r| r.0);
                let closed_form = match drop_height {
                    None => closed_form_exit(model, alpha_x, 45.0, mu, 9.81, 30.5),
                    Some(_) => None,
                };
                rows.push(Table42Row { alpha_x, mu, model, simulated, closed_form });
            }
        }
    }
    Ok(rows)
}

/// The thesis's claim on a table: within each model, the time grows with µ (at each α_x) and falls with α_x (at
/// each µ).
pub fn table42_ordering_holds(rows: &[Table42Row]) -> bool {
    let t = |m: RunoffModel, a: f64, mu: f64| {
        rows.iter().find(|r| r.model == m && r.alpha_x == a && r.mu == mu).and_then(|r| r.simulated)
    };
    [RunoffModel::Plane, RunoffModel::ThesisPerAxis].iter().all(|&m| {
        let grows_with_mu = [30.0, 45.0].iter().all(
            |&a| matches!((t(m, a, 0.1), t(m, a, 0.25), t(m, a, 0.5)), (Some(x), Some(y), Some(z)) if x < y && y < z),
        );
        let falls_with_alpha =
            [0.1, 0.25, 0.5].iter().all(|&mu| matches!((t(m, 30.0, mu), t(m, 45.0, mu)), (Some(x), Some(y)) if y < x));
        grows_with_mu && falls_with_alpha
    })
}
