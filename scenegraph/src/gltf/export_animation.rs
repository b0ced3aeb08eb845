//! Interpolators as a glTF animation: each TransformGroup interpolator (position, rotation, scale, the paths and
//! the TCB spline) as translation, rotation and scale channels of its target's node, each Morph weights
//! interpolator as a weights channel of its Morph's node, sampled over one loop of its Alpha.

use glam::{Mat4, Quat, Vec3};

use crate::graph::VirtualUniverse;
use crate::handles::NodeId;
use crate::interpolate::{
    Alpha, AlphaMode, MorphInterpolator, MorphWeightsPathInterpolator, PositionInterpolator,
    RotPosScalePathInterpolator, RotationInterpolator, ScaleInterpolator, TcbSplinePathInterpolator,
};

/// Samples a second of a loop is cut into (at least two a loop, at most [`MAX_SAMPLES`]).
const SAMPLES_PER_SECOND: f64 = 30.0;

/// The most samples one interpolator's loop is written with.
const MAX_SAMPLES: usize = 4096;

/// What an interpolator writes, sampled: key times (seconds from the loop's start) and the values at them.
pub(crate) struct Sampled {
    /// The TransformGroup (transforms) or Morph (weights) it drives.
    pub(crate) target: NodeId,
    pub(crate) times: Vec<f32>,
    pub(crate) values: Values,
}

impl Sampled {
    /// The loop `times` times over, back to back (each later loop without its first key, which would repeat the
    /// time of the loop before's last).
    pub(crate) fn repeat(&mut self, times: usize) {
        let Some(&period) = self.times.last() else { return };
        let n = self.times.len();
        let keys: Vec<usize> = (1..times).flat_map(|_| 1..n).collect();
        let mut t = self.times.clone();
        for (r, k) in (1..times).flat_map(|r| (1..n).map(move |k| (r, k))) {
            t.push(self.times[k] + r as f32 * period);
        }
        self.times = t;
        match &mut self.values {
            Values::Trs(tr, ro, sc) => {
                for &k in &keys {
                    tr.push(tr[k]);
                    ro.push(ro[k]);
                    sc.push(sc[k]);
                }
            }
            Values::Weights(w) => {
                for &k in &keys {
                    w.push(w[k].clone());
                }
            }
        }
    }
}

pub(crate) enum Values {
    /// Translation, rotation and scale of the target's transform at each time.
    Trs(Vec<Vec3>, Vec<Quat>, Vec<Vec3>),
    /// The Morph's weights at each time (all of them, the first the base's).
    Weights(Vec<Vec<f32>>),
}

/// The length of one loop of `alpha` and the time it starts, in milliseconds.
fn one_loop(alpha: &Alpha) -> (i64, i64) {
    let (inc, one) = (alpha.increasing_alpha_duration(), alpha.alpha_at_one_duration());
    let (dec, zero) = (alpha.decreasing_alpha_duration(), alpha.alpha_at_zero_duration());
    let period = match alpha.mode() {
        AlphaMode::Increasing => inc + one,
        AlphaMode::Decreasing => dec + zero,
        AlphaMode::IncreasingDecreasing => inc + one + dec + zero,
    };
    let start = alpha.start_time().saturating_add(alpha.trigger_time()).saturating_add(alpha.phase_delay_duration());
    (period.max(1), start)
}

/// The times at which `alpha` is sampled (seconds from the loop's start), and its value at each: at the curve's
/// `keys` (alpha values) when alpha rises linearly (INCREASING without a ramp; a hold at one adds a last key), so
/// that a path's keys are written as they are; else 30 times a second.
fn alpha_samples(alpha: &Alpha, keys: Option<Vec<f32>>) -> (Vec<f32>, Vec<f32>) {
    let linear = alpha.mode() == AlphaMode::Increasing && alpha.increasing_alpha_ramp_duration() == 0;
    if let (true, Some(keys)) = (linear, keys) {
        let inc = alpha.increasing_alpha_duration().max(1) as f32 / 1000.0;
        let mut times: Vec<f32> = keys.iter().map(|k| k * inc).collect();
        let mut values = keys;
        let hold = alpha.alpha_at_one_duration();
        if hold > 0 {
            times.push(inc + hold as f32 / 1000.0);
            values.push(1.0);
        }
        // glTF's key times rise strictly: a step (two equal knots) becomes a tenth of a millisecond's ramp.
        for k in 1..times.len() {
            if times[k] <= times[k - 1] {
                times[k] = times[k - 1] + 1e-4;
            }
        }
        return (times, values);
    }
    let (period, start) = one_loop(alpha);
    let n = ((period as f64 / 1000.0 * SAMPLES_PER_SECOND).ceil() as usize).clamp(2, MAX_SAMPLES);
    let times: Vec<f64> = (0..=n).map(|k| period as f64 * k as f64 / n as f64).collect();
    // Just inside the loop's end, so that the last sample is the loop's last value, not the next loop's first.
    let at = |k: usize, t: f64| if k == n { start + period - 1 } else { start + t.round() as i64 };
    let values = times.iter().enumerate().map(|(k, &t)| alpha.value(at(k, t))).collect();
    (times.iter().map(|&t| (t / 1000.0) as f32).collect(), values)
}

/// The interpolator of behavior `id`, sampled, if it is one glTF can hold; and whether its Alpha loops for ever.
pub(crate) fn sample(u: &VirtualUniverse, id: NodeId) -> Option<(Sampled, bool)> {
    let trs = |alpha: &Alpha, target: NodeId, keys: Option<Vec<f32>>, at: &dyn Fn(f32) -> Mat4| {
        let (times, alphas) = alpha_samples(alpha, keys);
        let (mut t, mut r, mut s) = (Vec::new(), Vec::new(), Vec::new());
        for a in alphas {
            let (scale, rotation, translation) = at(a).to_scale_rotation_translation();
            t.push(translation);
            r.push(rotation);
            s.push(scale);
        }
        (Sampled { target, times, values: Values::Trs(t, r, s) }, alpha.loop_count() == -1)
    };
    let weights = |alpha: &Alpha, target: NodeId, keys: Option<Vec<f32>>, at: &dyn Fn(f32) -> Vec<f32>| {
        let (times, alphas) = alpha_samples(alpha, keys);
        let w = alphas.into_iter().map(at).collect();
        (Sampled { target, times, values: Values::Weights(w) }, alpha.loop_count() == -1)
    };
    // Linear in alpha (a position or a scale from start to end): its two ends are its keys. A rotation's angle is
    // linear but glTF blends quaternions the short way, so it is sampled.
    let ends = || Some(vec![0.0, 1.0]);
    if let Ok(i) = u.behavior::<PositionInterpolator>(id) {
        return Some(trs(&i.alpha, i.target(), ends(), &|a| i.transform_at(a)));
    }
    if let Ok(i) = u.behavior::<RotationInterpolator>(id) {
        return Some(trs(&i.alpha, i.target(), None, &|a| i.transform_at(a)));
    }
    if let Ok(i) = u.behavior::<ScaleInterpolator>(id) {
        return Some(trs(&i.alpha, i.target(), ends(), &|a| i.transform_at(a)));
    }
    if let Ok(i) = u.behavior::<RotPosScalePathInterpolator>(id) {
        // Positions and scales are linear between knots; rotations too where neighbouring keys are within a
        // half turn (glTF's slerp and the path's blend then agree at the keys and nearly between).
        return Some(trs(&i.alpha, i.target(), Some(i.curve.knots().to_vec()), &|a| i.transform_at(a)));
    }
    if let Ok(i) = u.behavior::<TcbSplinePathInterpolator>(id) {
        return Some(trs(&i.alpha, i.target(), None, &|a| i.transform_at(a)));
    }
    if let Ok(i) = u.behavior::<MorphInterpolator>(id) {
        let n = i.weights_at(0.0).len().max(2);
        let keys = (0..n).map(|k| k as f32 / (n - 1) as f32).collect();
        return Some(weights(&i.alpha, i.target(), Some(keys), &|a| i.weights_at(a)));
    }
    if let Ok(i) = u.behavior::<MorphWeightsPathInterpolator>(id) {
        return Some(weights(&i.alpha, i.target(), Some(i.knots().to_vec()), &|a| i.weights_at(a)));
    }
    None
}
