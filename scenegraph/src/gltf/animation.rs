//! glTF node animations as path interpolators: each animated node's translation, rotation and scale channels
//! sampled at the union of their key times, one looping [`RotPosScalePathInterpolator::trs_path`] per node, and
//! its morph target weights as a [`MorphWeightsPathInterpolator`] per Morph of its mesh.
//!
//! [`RotPosScalePathInterpolator::trs_path`]: crate::interpolate::RotPosScalePathInterpolator::trs_path
//! [`MorphWeightsPathInterpolator`]: crate::interpolate::MorphWeightsPathInterpolator

use std::collections::{BTreeMap, HashMap};

use glam::{Quat, Vec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::animation::{Interpolation, Property};

use super::error::GltfError;

/// One node's animation, sampled at common knots (0 to 1 over the animation's duration).
#[derive(Clone, Debug)]
pub(crate) struct Track {
    pub(crate) node: usize,
    pub(crate) knots: Vec<f32>,
    pub(crate) positions: Vec<Vec3>,
    pub(crate) rotations: Vec<Quat>,
    pub(crate) scales: Vec<Vec3>,
    /// Whether a translation, rotation or scale channel animates the node (else only its weights do).
    pub(crate) moves: bool,
    /// The morph target weights at each knot, when a channel animates them.
    pub(crate) weights: Option<Vec<Vec<f32>>>,
}

/// An animation ready to become interpolators.
#[derive(Clone, Debug)]
pub(crate) struct Planned {
    pub(crate) duration_ms: i64,
    pub(crate) tracks: Vec<Track>,
}

/// A node's static translation, rotation (xyzw) and scale.
type Trs = ([f32; 3], [f32; 4], [f32; 3]);

/// Key times and values of one channel.
type Keys<T> = (Vec<f32>, Vec<T>);

#[derive(Default)]
struct NodeChannels {
    translation: Option<Keys<Vec3>>,
    rotation: Option<Keys<Quat>>,
    scale: Option<Keys<Vec3>>,
    weights: Option<Keys<Vec<f32>>>,
}

/// The quaternion at unit length; the identity for a zero or non-finite one.
fn unit(q: Quat) -> Quat {
    let len = q.length();
    if len > 0.0 && len.is_finite() { q / len } else { Quat::IDENTITY }
}

/// The value at time `t`: `mix` between the keys around it, the first or last key outside them.
fn sample<T: Copy>(keys: &Keys<T>, t: f32, mix: impl Fn(T, T, f32) -> T) -> T {
    sample_with(keys, t, mix)
}

/// [`sample`] for values that are not `Copy` (weight vectors).
fn sample_with<T: Clone>(keys: &Keys<T>, t: f32, mix: impl Fn(T, T, f32) -> T) -> T {
    let (times, values) = keys;
    let i = times.partition_point(|&x| x <= t);
    if i == 0 {
        values[0].clone()
    } else if i >= times.len() {
        values[times.len() - 1].clone()
    } else {
        let (t0, t1) = (times[i - 1], times[i]);
        let f = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
        mix(values[i - 1].clone(), values[i].clone(), f)
    }
}

pub(crate) fn read(
    anim: &gltf::Animation,
    buffers: &super::import::Buffers,
    warnings: &mut Vec<String>,
) -> Result<Planned, GltfError> {
    let a = anim.index();
    let bad = |reason: String| GltfError::BadAnimation { animation: a, reason };
    let mut per_node: BTreeMap<usize, NodeChannels> = BTreeMap::new();
    let mut base: HashMap<usize, Trs> = HashMap::new();
    let mut duration = 0.0f32;
    for ch in anim.channels() {
        let c = ch.index();
        let node = ch.target().node();
        let property = ch.target().property();
        let sampler = ch.sampler();
        let (input, output) = (sampler.input(), sampler.output());
        if input.dimensions() != Dimensions::Scalar || input.data_type() != DataType::F32 {
            return Err(bad(format!("channel {c}: key times must be float scalars")));
        }
        let ok_output = match property {
            Property::Rotation => {
                output.dimensions() == Dimensions::Vec4
                    && (output.data_type() == DataType::F32
                        || (output.normalized()
                            && matches!(
                                output.data_type(),
                                DataType::I8 | DataType::U8 | DataType::I16 | DataType::U16
                            )))
            }
            Property::MorphTargetWeights => {
                output.dimensions() == Dimensions::Scalar
                    && (output.data_type() == DataType::F32
                        || (output.normalized()
                            && matches!(
                                output.data_type(),
                                DataType::I8 | DataType::U8 | DataType::I16 | DataType::U16
                            )))
            }
            _ => output.dimensions() == Dimensions::Vec3 && output.data_type() == DataType::F32,
        };
        if !ok_output {
            return Err(bad(format!(
                "channel {c}: {property:?} values of {:?} {:?}",
                output.dimensions(),
                output.data_type()
            )));
        }
        let reader = ch.reader(|b| buffers.get(b.index()));
        let times: Vec<f32> = reader.read_inputs().ok_or_else(|| bad(format!("channel {c}: no key times")))?.collect();
        if times.iter().any(|t| !t.is_finite() || *t < 0.0) || times.windows(2).any(|w| w[1] < w[0]) {
            return Err(bad(format!("channel {c}: key times must be finite, non-negative and increasing")));
        }
        let per_key = match sampler.interpolation() {
            Interpolation::Linear => 1,
            Interpolation::Step => {
                warnings.push(format!("animation {a} channel {c}: STEP keys blended linearly"));
                1
            }
            Interpolation::CubicSpline => {
                warnings.push(format!("animation {a} channel {c}: CUBICSPLINE tangents ignored (blended linearly)"));
                3
            }
        };
        let want = times.len().checked_mul(per_key).ok_or_else(|| bad(format!("channel {c}: too many keys")))?;
        // Weights: one value a morph target at each key (and tangent).
        let targets = if property == Property::MorphTargetWeights {
            if want == 0 || output.count() % want != 0 || output.count() / want == 0 {
                return Err(bad(format!("channel {c}: {} weights for {} key times", output.count(), times.len())));
            }
            output.count() / want
        } else {
            1
        };
        if output.count() != want * targets {
            return Err(bad(format!("channel {c}: {} values for {} key times", output.count(), times.len())));
        }
        // For CUBICSPLINE each key is (in-tangent, value, out-tangent): keep the values.
        let pick = |k: usize| per_key == 1 || k % 3 == 1;
        let outputs = reader.read_outputs().ok_or_else(|| bad(format!("channel {c}: no values")))?;
        duration = duration.max(times.last().copied().unwrap_or(0.0));
        let entry = per_node.entry(node.index()).or_default();
        base.entry(node.index()).or_insert_with(|| node.transform().decomposed());
        let taken = match outputs {
            gltf::animation::util::ReadOutputs::Translations(v) => entry
                .translation
                .replace((times, v.enumerate().filter(|(k, _)| pick(*k)).map(|(_, x)| Vec3::from(x)).collect()))
                .is_some(),
            gltf::animation::util::ReadOutputs::Scales(v) => entry
                .scale
                .replace((times, v.enumerate().filter(|(k, _)| pick(*k)).map(|(_, x)| Vec3::from(x)).collect()))
                .is_some(),
            gltf::animation::util::ReadOutputs::Rotations(v) => {
                let q: Vec<Quat> = v
                    .into_f32()
                    .enumerate()
                    .filter(|(k, _)| pick(*k))
                    .map(|(_, x)| unit(Quat::from_array(x)))
                    .collect();
                entry.rotation.replace((times, q)).is_some()
            }
            gltf::animation::util::ReadOutputs::MorphTargetWeights(v) => {
                let all: Vec<f32> = v.into_f32().collect();
                if all.iter().any(|w| !w.is_finite()) {
                    return Err(bad(format!("channel {c}: a weight is not finite")));
                }
                // Each key's group of `targets` weights; for CUBICSPLINE the middle of its three groups.
                let keys: Vec<Vec<f32>> =
                    all.chunks_exact(targets).enumerate().filter(|(k, _)| pick(*k)).map(|(_, w)| w.to_vec()).collect();
                entry.weights.replace((times, keys)).is_some()
            }
        };
        if taken {
            return Err(bad(format!("channel {c}: node {} has two {property:?} channels", node.index())));
        }
    }
    if duration <= 0.0 {
        return Err(bad("its keys span no time".into()));
    }
    let duration_ms = (f64::from(duration) * 1000.0).round().max(1.0) as i64;
    let mut tracks = Vec::new();
    for (node, ch) in per_node {
        let (t, r, s) = base[&node];
        let mut times: Vec<f32> = vec![0.0, duration];
        for keys in
            [ch.translation.as_ref().map(|k| &k.0), ch.rotation.as_ref().map(|k| &k.0), ch.scale.as_ref().map(|k| &k.0)]
                .into_iter()
                .flatten()
        {
            times.extend_from_slice(keys);
        }
        times.sort_by(f32::total_cmp);
        times.dedup();
        let positions = times
            .iter()
            .map(|&x| ch.translation.as_ref().map_or(Vec3::from(t), |k| sample(k, x, |a, b, f| a.lerp(b, f))))
            .collect();
        let rotations = times
            .iter()
            .map(|&x| ch.rotation.as_ref().map_or(unit(Quat::from_array(r)), |k| sample(k, x, |a, b, f| a.slerp(b, f))))
            .collect();
        let scales = times
            .iter()
            .map(|&x| ch.scale.as_ref().map_or(Vec3::from(s), |k| sample(k, x, |a, b, f| a.lerp(b, f))))
            .collect();
        let weights = ch.weights.as_ref().map(|k| {
            let blend = |a: Vec<f32>, b: Vec<f32>, f: f32| a.iter().zip(&b).map(|(x, y)| x + (y - x) * f).collect();
            times.iter().map(|&x| sample_with(k, x, blend)).collect()
        });
        let mut knots: Vec<f32> = times.iter().map(|x| x / duration).collect();
        knots[0] = 0.0;
        if let Some(last) = knots.last_mut() {
            *last = 1.0;
        }
        let moves = ch.translation.is_some() || ch.rotation.is_some() || ch.scale.is_some();
        tracks.push(Track { node, knots, positions, rotations, scales, moves, weights });
    }
    Ok(Planned { duration_ms, tracks })
}
