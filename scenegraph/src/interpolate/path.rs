//! Path interpolators (Java3D `PositionPathInterpolator`, `RotationPathInterpolator`, `RotPosPathInterpolator`,
//! `RotPosScalePathInterpolator`) and a Kochanek–Bartels (TCB) spline path, all over knots from 0 to 1.

use glam::{Mat4, Quat, Vec3};

use super::alpha::Alpha;
use super::interpolators::{Interpolator, TransformCurve};
use crate::error::{Result, SceneGraphError};
use crate::graph::VirtualUniverse;
use crate::handles::NodeId;
use crate::math::transform::Transform3D;
use crate::node::NodeKind;

/// Drives a Morph's weights along a path: at each knot a whole set of weights (one per geometry, summing to 1),
/// blended linearly between knots — glTF's morph weight animations, as Java3D's path interpolators move a
/// transform. Needs `ALLOW_WEIGHTS_WRITE` once live.
///
/// ```
/// use scenegraph::*;
/// use scenegraph::interpolate::{Alpha, MorphWeightsPathInterpolator};
///
/// let mut u = VirtualUniverse::new();
/// let tri = |u: &mut VirtualUniverse, z: f32| {
///     u.add_geometry(
///         GeometryBuilder::new(Primitive::Triangles)
///             .coordinates(vec![0.0, 0.0, z, 1.0, 0.0, z, 0.0, 1.0, z])
///             .build()
///             .unwrap(),
///     )
/// };
/// let (a, b) = (tri(&mut u, 0.0), tri(&mut u, 1.0));
/// let morph = u.new_morph(&[a, b], &[1.0, 0.0], None)?;
/// let path = MorphWeightsPathInterpolator::new(
///     &u,
///     Alpha::new(1, 1000)?,
///     morph,
///     vec![0.0, 0.5, 1.0],
///     vec![vec![1.0, 0.0], vec![0.0, 1.0], vec![1.0, 0.0]],
/// )?;
/// assert_eq!(path.weights_at(0.25), vec![0.5, 0.5]);
/// # Ok::<(), SceneGraphError>(())
/// ```
pub struct MorphWeightsPathInterpolator {
    /// The alpha.
    pub alpha: Alpha,
    target: NodeId,
    knots: Vec<f32>,
    weights: Vec<Vec<f32>>,
    last: Option<f32>,
}

impl MorphWeightsPathInterpolator {
    /// Interpolates the weights of `morph` through `weights` at `knots` (from 0 to 1, never decreasing; one set
    /// of weights a knot, each one weight per geometry of the Morph, finite, summing to 1).
    pub fn new(
        u: &VirtualUniverse,
        alpha: Alpha,
        morph: NodeId,
        knots: Vec<f32>,
        weights: Vec<Vec<f32>>,
    ) -> Result<Self> {
        let count = match &u.node_kind(morph)? {
            NodeKind::Morph(m) => m.geometries.len(),
            other => return Err(SceneGraphError::WrongNodeKind { expected: "Morph", found: other.name() }),
        };
        check_knots(&knots, weights.len())?;
        for w in &weights {
            crate::node::morph::check_weights(w, count)?;
        }
        Ok(Self { alpha, target: morph, knots, weights, last: None })
    }

    /// The Morph driven.
    pub fn target(&self) -> NodeId {
        self.target
    }

    /// The knots.
    pub fn knots(&self) -> &[f32] {
        &self.knots
    }

    /// The weights at `alpha`.
    pub fn weights_at(&self, alpha: f32) -> Vec<f32> {
        let (i, f) = segment(&self.knots, alpha);
        self.weights[i].iter().zip(&self.weights[i + 1]).map(|(a, b)| a + (b - a) * f).collect()
    }
}

super::interpolators::morph_weights_behavior!(MorphWeightsPathInterpolator);

/// Checks knots as Java3D does: the first 0, the last 1 (within 1e-4), never decreasing; one value per knot.
fn check_knots(knots: &[f32], values: usize) -> Result<()> {
    let bad = |reason: String| Err(SceneGraphError::InvalidParameter { name: "knots", reason });
    if knots.len() < 2 {
        return bad(format!("a path needs at least 2 knots, got {}", knots.len()));
    }
    if knots.len() != values {
        return bad(format!("{} knots for {values} values", knots.len()));
    }
    if knots.iter().any(|k| !k.is_finite()) {
        return Err(SceneGraphError::NonFinite { what: "knots" });
    }
    if knots[0].abs() > 1e-4 || (knots[knots.len() - 1] - 1.0).abs() > 1e-4 {
        return bad(format!("knots must run from 0 to 1, got {} .. {}", knots[0], knots[knots.len() - 1]));
    }
    if let Some(w) = knots.windows(2).find(|w| w[1] < w[0]) {
        return bad(format!("knots decrease from {} to {}", w[0], w[1]));
    }
    Ok(())
}

/// Java3D's `computePathInterpolation`: the segment index and the fraction within it.
fn segment(knots: &[f32], alpha: f32) -> (usize, f32) {
    for i in 0..knots.len() {
        if i == 0 && alpha <= knots[0] {
            return (0, 0.0);
        }
        if i > 0 && alpha >= knots[i - 1] && alpha <= knots[i] {
            let span = knots[i] - knots[i - 1];
            let v = if span > 0.0 { (alpha - knots[i - 1]) / span } else { 0.0 };
            return (i - 1, v);
        }
    }
    (knots.len() - 2, 1.0)
}

/// How a path blends the rotations of two knots.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RotationBlend {
    /// Java3D 1.5.2's: flip the second quaternion when their dot product is negative, blend the components
    /// linearly, `q = q0 + (q1 − q0)·t`, and normalise (`RotationPathInterpolator.computeTransform`).
    #[default]
    Java3D,
    /// Spherical linear interpolation along the shorter arc (constant angular speed; our extension).
    Slerp,
}

/// Java3D's blend of two key quaternions, in its float operations: sign flip on a negative dot, component-wise
/// linear blend, `Quat4f.normalize`.
fn java3d_blend(q0: Quat, q1: Quat, t: f32) -> Quat {
    let (a, b) = (glam::Vec4::from(q0), glam::Vec4::from(q1));
    let b = if a.dot(b) < 0.0 { -b } else { b };
    // Component-wise a + (b − a)·t, Java3D's order of operations.
    let [x, y, z, w] = (a + (b - a) * t).to_array();
    let norm = x * x + y * y + z * z + w * w;
    if norm > 0.0 {
        let inv = 1.0 / (norm as f64).sqrt() as f32;
        Quat::from_xyzw(x * inv, y * inv, z * inv, w * inv)
    } else {
        Quat::from_xyzw(0.0, 0.0, 0.0, 0.0)
    }
}

/// Positions, rotations and scales at knots; missing parts are identity.
#[derive(Clone, Debug)]
pub struct PathCurve {
    knots: Vec<f32>,
    positions: Option<Vec<Vec3>>,
    rotations: Option<Vec<Quat>>,
    scales: Option<Vec<Vec3>>,
    blend: RotationBlend,
}

impl PathCurve {
    /// The knots (from 0 to 1).
    pub fn knots(&self) -> &[f32] {
        &self.knots
    }

    fn new(
        knots: Vec<f32>,
        positions: Option<Vec<Vec3>>,
        rotations: Option<Vec<Quat>>,
        scales: Option<Vec<Vec3>>,
    ) -> Result<Self> {
        for len in [positions.as_ref().map(Vec::len), rotations.as_ref().map(Vec::len), scales.as_ref().map(Vec::len)]
            .into_iter()
            .flatten()
        {
            check_knots(&knots, len)?;
        }
        let finite = positions.iter().flatten().all(|p| p.is_finite())
            && rotations.iter().flatten().all(|q| q.is_finite() && q.length_squared() > 0.0)
            && scales.iter().flatten().all(|s| s.is_finite());
        if !finite {
            return Err(SceneGraphError::NonFinite { what: "path values" });
        }
        // The quaternions are kept as given: Java3D blends them unnormalised and normalises the blend.
        Ok(Self { knots, positions, rotations, scales, blend: RotationBlend::default() })
    }

    /// How rotations are blended between knots.
    pub fn rotation_blend(&self) -> RotationBlend {
        self.blend
    }

    /// Chooses how rotations are blended between knots ([`RotationBlend::Java3D`] by default).
    pub fn set_rotation_blend(&mut self, blend: RotationBlend) {
        self.blend = blend;
    }
}

impl TransformCurve for PathCurve {
    fn at(&self, alpha: f32) -> Mat4 {
        let (k, v) = segment(&self.knots, alpha);
        let t = self.positions.as_ref().map_or(Vec3::ZERO, |p| p[k].lerp(p[k + 1], v));
        let r = self.rotations.as_ref().map_or(Quat::IDENTITY, |q| match self.blend {
            RotationBlend::Java3D => java3d_blend(q[k], q[k + 1], v),
            RotationBlend::Slerp => q[k].normalize().slerp(q[k + 1].normalize(), v),
        });
        let s = self.scales.as_ref().map_or(Vec3::ONE, |s| s[k].lerp(s[k + 1], v));
        Mat4::from_scale_rotation_translation(s, r, t)
    }
}

/// Java3D `PositionPathInterpolator`.
pub type PositionPathInterpolator = Interpolator<PathCurve>;
/// Java3D `RotationPathInterpolator`.
pub type RotationPathInterpolator = Interpolator<PathCurve>;
/// Java3D `RotPosPathInterpolator`.
pub type RotPosPathInterpolator = Interpolator<PathCurve>;
/// Java3D `RotPosScalePathInterpolator`.
pub type RotPosScalePathInterpolator = Interpolator<PathCurve>;

impl Interpolator<PathCurve> {
    /// Java3D `PositionPathInterpolator`: linear between positions at knots.
    pub fn position_path(
        alpha: Alpha,
        target: NodeId,
        axis: Transform3D,
        knots: Vec<f32>,
        positions: Vec<Vec3>,
    ) -> Result<Self> {
        Self::with_curve(alpha, target, axis, PathCurve::new(knots, Some(positions), None, None)?)
    }

    /// Java3D `RotationPathInterpolator`: between rotations at knots with Java3D's blend (sign-flipped linear
    /// blend, normalised; [`PathCurve::set_rotation_blend`] chooses slerp instead).
    pub fn rotation_path(
        alpha: Alpha,
        target: NodeId,
        axis: Transform3D,
        knots: Vec<f32>,
        rotations: Vec<Quat>,
    ) -> Result<Self> {
        Self::with_curve(alpha, target, axis, PathCurve::new(knots, None, Some(rotations), None)?)
    }

    /// Java3D `RotPosPathInterpolator`: translation · rotation.
    pub fn rot_pos_path(
        alpha: Alpha,
        target: NodeId,
        axis: Transform3D,
        knots: Vec<f32>,
        rotations: Vec<Quat>,
        positions: Vec<Vec3>,
    ) -> Result<Self> {
        Self::with_curve(alpha, target, axis, PathCurve::new(knots, Some(positions), Some(rotations), None)?)
    }

    /// Java3D `RotPosScalePathInterpolator`: translation · rotation · uniform scale.
    pub fn rot_pos_scale_path(
        alpha: Alpha,
        target: NodeId,
        axis: Transform3D,
        knots: Vec<f32>,
        rotations: Vec<Quat>,
        positions: Vec<Vec3>,
        scales: Vec<f32>,
    ) -> Result<Self> {
        let scales = scales.into_iter().map(Vec3::splat).collect();
        Self::with_curve(alpha, target, axis, PathCurve::new(knots, Some(positions), Some(rotations), Some(scales))?)
    }
}

impl Interpolator<PathCurve> {
    /// translation · rotation · non-uniform scale at knots, rotations blended as `blend` says: glTF's node
    /// animation (translation, rotation and scale channels sampled at common knots) in Java3D's path model. Not a
    /// Java3D class: `RotPosScalePathInterpolator` scales uniformly.
    ///
    /// ```
    /// use scenegraph::interpolate::{Alpha, RotPosScalePathInterpolator, RotationBlend};
    /// use scenegraph::{Transform3D, VirtualUniverse};
    /// use glam::{Quat, Vec3};
    ///
    /// let mut u = VirtualUniverse::new();
    /// let tg = u.new_transform_group(Transform3D::IDENTITY);
    /// let (knots, t, r) = (vec![0.0, 1.0], vec![Vec3::ZERO, Vec3::X], vec![Quat::IDENTITY; 2]);
    /// let s = vec![Vec3::ONE, Vec3::new(1.0, 3.0, 1.0)];
    /// let i = RotPosScalePathInterpolator::trs_path(Alpha::new(-1, 1000)?, tg, Transform3D::IDENTITY, knots, t, r, s,
    ///     RotationBlend::Slerp)?;
    /// assert_eq!(i.transform_at(0.5).transform_point3(Vec3::Y), Vec3::new(0.5, 2.0, 0.0));
    /// # Ok::<(), scenegraph::SceneGraphError>(())
    /// ```
    #[allow(clippy::too_many_arguments)]
    pub fn trs_path(
        alpha: Alpha,
        target: NodeId,
        axis: Transform3D,
        knots: Vec<f32>,
        positions: Vec<Vec3>,
        rotations: Vec<Quat>,
        scales: Vec<Vec3>,
        blend: RotationBlend,
    ) -> Result<Self> {
        let mut curve = PathCurve::new(knots, Some(positions), Some(rotations), Some(scales))?;
        curve.set_rotation_blend(blend);
        Self::with_curve(alpha, target, axis, curve)
    }
}

/// A key frame of a TCB spline (Java3D utils' `TCBKeyFrame`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TcbKeyFrame {
    /// Where on the 0..1 alpha range the key sits.
    pub knot: f32,
    /// Position.
    pub position: Vec3,
    /// Orientation.
    pub rotation: Quat,
    /// Per-axis scale.
    pub scale: Vec3,
    /// Tension in [−1, 1]: 1 tightens the curve.
    pub tension: f32,
    /// Continuity in [−1, 1].
    pub continuity: f32,
    /// Bias in [−1, 1]: the tangent leans towards the previous (−1) or next (1) key.
    pub bias: f32,
}

impl TcbKeyFrame {
    /// A key with zero tension, continuity and bias (a Catmull–Rom key).
    pub fn new(knot: f32, position: Vec3, rotation: Quat, scale: Vec3) -> Self {
        Self { knot, position, rotation, scale, tension: 0.0, continuity: 0.0, bias: 0.0 }
    }
}

/// A Kochanek–Bartels spline through key frames: positions and scales on cubic Hermite segments with TCB tangents
/// (end keys repeated), rotations by spherical interpolation between keys.
#[derive(Clone, Debug)]
pub struct TcbCurve {
    keys: Vec<TcbKeyFrame>,
    knots: Vec<f32>,
}

impl TcbCurve {
    /// Checks the keys: knots 0 to 1 never decreasing, parameters in [−1, 1], finite values.
    pub fn new(keys: Vec<TcbKeyFrame>) -> Result<Self> {
        let knots: Vec<f32> = keys.iter().map(|k| k.knot).collect();
        check_knots(&knots, keys.len())?;
        for k in &keys {
            if !(k.position.is_finite() && k.rotation.is_finite() && k.scale.is_finite()) {
                return Err(SceneGraphError::NonFinite { what: "TCB key frame" });
            }
            for (v, name) in [(k.tension, "tension"), (k.continuity, "continuity"), (k.bias, "bias")] {
                if !(-1.0..=1.0).contains(&v) {
                    return Err(SceneGraphError::InvalidParameter {
                        name, reason: format!("{v} is outside [−1, 1]")
                    });
                }
            }
        }
        let keys = keys.into_iter().map(|k| TcbKeyFrame { rotation: k.rotation.normalize(), ..k }).collect();
        Ok(Self { keys, knots })
    }

    /// Outgoing (`out` true) or incoming tangent of key `i` for a value picked by `f`.
    fn tangent(&self, i: usize, out: bool, f: impl Fn(&TcbKeyFrame) -> Vec3) -> Vec3 {
        let n = self.keys.len();
        let k = &self.keys[i];
        let prev = f(&self.keys[i.saturating_sub(1)]);
        let next = f(&self.keys[(i + 1).min(n - 1)]);
        let p = f(k);
        let (t, c, b) = (k.tension, k.continuity, k.bias);
        let (a, bb) = if out {
            ((1.0 - t) * (1.0 + c) * (1.0 + b) / 2.0, (1.0 - t) * (1.0 - c) * (1.0 - b) / 2.0)
        } else {
            ((1.0 - t) * (1.0 - c) * (1.0 + b) / 2.0, (1.0 - t) * (1.0 + c) * (1.0 - b) / 2.0)
        };
        (p - prev) * a + (next - p) * bb
    }

    fn hermite(&self, k: usize, u: f32, f: impl Fn(&TcbKeyFrame) -> Vec3 + Copy) -> Vec3 {
        let (p0, p1) = (f(&self.keys[k]), f(&self.keys[k + 1]));
        let (m0, m1) = (self.tangent(k, true, f), self.tangent(k + 1, false, f));
        let (u2, u3) = (u * u, u * u * u);
        p0 * (2.0 * u3 - 3.0 * u2 + 1.0) + m0 * (u3 - 2.0 * u2 + u) + p1 * (-2.0 * u3 + 3.0 * u2) + m1 * (u3 - u2)
    }
}

impl TransformCurve for TcbCurve {
    fn at(&self, alpha: f32) -> Mat4 {
        let (k, u) = segment(&self.knots, alpha);
        let t = self.hermite(k, u, |x| x.position);
        let s = self.hermite(k, u, |x| x.scale);
        let r = self.keys[k].rotation.slerp(self.keys[k + 1].rotation, u);
        Mat4::from_scale_rotation_translation(s, r, t)
    }
}

/// A TCB (Kochanek–Bartels) spline path interpolator (Java3D utils' `RotPosScaleTCBSplinePathInterpolator`).
pub type TcbSplinePathInterpolator = Interpolator<TcbCurve>;

impl Interpolator<TcbCurve> {
    /// Moves `target` along a TCB spline through `keys`.
    pub fn tcb_spline(alpha: Alpha, target: NodeId, axis: Transform3D, keys: Vec<TcbKeyFrame>) -> Result<Self> {
        Self::with_curve(alpha, target, axis, TcbCurve::new(keys)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_weights_path_refuses_what_a_morph_cannot_take() {
        use crate::geometry::array::{GeometryBuilder, Primitive};
        let mut u = VirtualUniverse::new();
        let g = |u: &mut VirtualUniverse| {
            u.add_geometry(GeometryBuilder::new(Primitive::Points).coordinates(vec![0.0; 3]).build().expect("a point"))
        };
        let (a, b) = (g(&mut u), g(&mut u));
        let morph = u.new_morph(&[a, b], &[1.0, 0.0], None).unwrap();
        let group = u.new_group();
        let alpha = || Alpha::new(1, 1000).unwrap();
        let make = |k: Vec<f32>, w: Vec<Vec<f32>>| MorphWeightsPathInterpolator::new(&u, alpha(), morph, k, w);
        assert!(make(vec![0.0, 1.0], vec![vec![1.0, 0.0], vec![0.25, 0.75]]).is_ok());
        assert!(make(vec![0.0, 1.0], vec![vec![1.0, 0.0], vec![0.5, 0.6]]).is_err(), "not summing to 1");
        assert!(make(vec![0.0, 1.0], vec![vec![1.0], vec![1.0]]).is_err(), "one weight for two geometries");
        assert!(make(vec![0.0, f32::NAN], vec![vec![1.0, 0.0], vec![1.0, 0.0]]).is_err());
        assert!(make(vec![0.0, 1.0], vec![vec![f32::NAN, 1.0], vec![1.0, 0.0]]).is_err());
        assert!(make(vec![0.0, 0.5], vec![vec![1.0, 0.0], vec![1.0, 0.0]]).is_err(), "knots end at 1");
        assert!(MorphWeightsPathInterpolator::new(&u, alpha(), group, vec![0.0, 1.0], vec![vec![1.0]; 2]).is_err());
        let p = make(vec![0.0, 1.0], vec![vec![1.0, 0.0], vec![0.0, 1.0]]).unwrap();
        assert_eq!(p.weights_at(0.5), vec![0.5, 0.5]);
        assert_eq!(p.weights_at(2.0), vec![0.0, 1.0]);
    }

    #[test]
    fn segments_follow_java3d() {
        let k = [0.0, 0.25, 1.0];
        assert_eq!(segment(&k, 0.0), (0, 0.0));
        assert_eq!(segment(&k, 0.125), (0, 0.5));
        assert_eq!(segment(&k, 0.25), (0, 1.0));
        assert_eq!(segment(&k, 0.625), (1, 0.5));
        assert_eq!(segment(&k, 1.0), (1, 1.0));
    }

    #[test]
    fn bad_knots_are_refused() {
        assert!(check_knots(&[0.0, 0.6, 0.5, 1.0], 4).is_err());
        assert!(check_knots(&[0.1, 1.0], 2).is_err());
        assert!(check_knots(&[0.0, 0.9], 2).is_err());
        assert!(check_knots(&[0.0, 1.0], 3).is_err());
        assert!(check_knots(&[0.0], 1).is_err());
        assert!(check_knots(&[0.0, 0.5, 0.5, 1.0], 4).is_ok());
    }

    #[test]
    fn tcb_passes_through_its_keys_and_tension_one_is_linear() {
        let keys = vec![
            TcbKeyFrame::new(0.0, Vec3::ZERO, Quat::IDENTITY, Vec3::ONE),
            TcbKeyFrame::new(0.5, Vec3::new(1.0, 2.0, 0.0), Quat::from_rotation_y(1.0), Vec3::ONE),
            TcbKeyFrame::new(1.0, Vec3::new(3.0, 0.0, 0.0), Quat::from_rotation_y(2.0), Vec3::splat(2.0)),
        ];
        let c = TcbCurve::new(keys.clone()).unwrap();
        for k in &keys {
            let m = c.at(k.knot);
            assert!((m.transform_point3(Vec3::ZERO) - k.position).length() < 1e-5);
        }
        // Catmull–Rom overshoots the straight line between keys; tension 1 gives zero tangents (smoothstep).
        let mid = c.at(0.25).transform_point3(Vec3::ZERO);
        assert!(mid.y > 1.0, "{mid:?}");
        let tight = TcbCurve::new(keys.iter().map(|k| TcbKeyFrame { tension: 1.0, ..*k }).collect()).unwrap();
        let mid = tight.at(0.25).transform_point3(Vec3::ZERO);
        assert!((mid - Vec3::new(0.5, 1.0, 0.0)).length() < 1e-5, "{mid:?}");
        assert!(TcbCurve::new(vec![TcbKeyFrame { bias: 2.0, ..keys[0] }, keys[2]]).is_err());
    }
}
