//! The interpolators of Java3D: Position, Rotation, Scale (through one [`Interpolator`] over a [`TransformCurve`]),
//! Color, Transparency, SwitchValue, and Morph weights.

use glam::{Mat4, Vec3};

use super::alpha::Alpha;
use crate::appearance::{ColorTarget, Material, TransparencyAttributes, TransparencyMode};
use crate::behavior::{Behavior, BehaviorContext, WakeupCondition, WakeupCriterion};
use crate::error::{Result, SceneGraphError};
use crate::graph::VirtualUniverse;
use crate::handles::{AppearanceId, NodeId};
use crate::math::transform::Transform3D;
use crate::node::{NodeKind, WhichChild};

pub(super) fn every_frame() -> Option<WakeupCondition> {
    Some(WakeupCriterion::ElapsedFrames(0).into())
}

/// The alpha value if it changed since the last call (Java3D's `prevAlphaValue` check).
pub(super) fn changed(alpha: &Alpha, last: &mut Option<f32>, now: i64) -> Option<f32> {
    let v = alpha.value_now(now);
    if *last == Some(v) {
        None
    } else {
        *last = Some(v);
        Some(v)
    }
}

/// A transform as a function of alpha, in the frame of the interpolator's axis.
pub trait TransformCurve: 'static {
    /// The transform at `alpha`.
    fn at(&self, alpha: f32) -> Mat4;
}

/// A TransformGroup interpolator: writes `axis · curve(alpha) · axis⁻¹` to its target whenever alpha changes.
/// The target needs `ALLOW_TRANSFORM_WRITE` once live.
pub struct Interpolator<C> {
    /// The alpha.
    pub alpha: Alpha,
    target: NodeId,
    axis: Mat4,
    axis_inverse: Mat4,
    /// The curve.
    pub curve: C,
    last: Option<f32>,
}

impl<C: TransformCurve> Interpolator<C> {
    /// An interpolator of `target` along `curve`, in the frame of `axis` (Java3D's `axisOfTransform`).
    pub fn with_curve(alpha: Alpha, target: NodeId, axis: Transform3D, curve: C) -> Result<Self> {
        let axis_inverse = axis.invert()?.matrix();
        Ok(Self { alpha, target, axis: axis.matrix(), axis_inverse, curve, last: None })
    }

    /// The transform written at `alpha`.
    pub fn transform_at(&self, alpha: f32) -> Mat4 {
        self.axis * self.curve.at(alpha) * self.axis_inverse
    }

    /// The target TransformGroup.
    pub fn target(&self) -> NodeId {
        self.target
    }
}

impl<C: TransformCurve> Behavior for Interpolator<C> {
    fn alpha_mut(&mut self) -> Option<&mut Alpha> {
        Some(&mut self.alpha)
    }

    fn initialize(&mut self, _: &mut BehaviorContext<'_>) -> Option<WakeupCondition> {
        every_frame()
    }

    fn process_stimulus(&mut self, ctx: &mut BehaviorContext<'_>, _: &[WakeupCriterion]) -> Option<WakeupCondition> {
        if let Some(a) = changed(&self.alpha, &mut self.last, ctx.time_ms) {
            let r =
                Transform3D::from_mat4(self.transform_at(a)).and_then(|t| ctx.universe.set_transform(self.target, t));
            ctx.check(r);
        }
        every_frame()
    }
}

/// Translation along x from `start` to `end` (Java3D `PositionInterpolator`).
#[derive(Clone, Copy, Debug)]
pub struct Translation {
    /// Position at alpha 0.
    pub start: f32,
    /// Position at alpha 1.
    pub end: f32,
}

impl TransformCurve for Translation {
    fn at(&self, a: f32) -> Mat4 {
        Mat4::from_translation(Vec3::new((1.0 - a) * self.start + a * self.end, 0.0, 0.0))
    }
}

/// Rotation about y from `min` to `max` radians (Java3D `RotationInterpolator`).
#[derive(Clone, Copy, Debug)]
pub struct Rotation {
    /// Angle at alpha 0.
    pub min: f32,
    /// Angle at alpha 1.
    pub max: f32,
}

impl TransformCurve for Rotation {
    fn at(&self, a: f32) -> Mat4 {
        Mat4::from_rotation_y((1.0 - a) * self.min + a * self.max)
    }
}

/// Uniform scale from `min` to `max` (Java3D `ScaleInterpolator`).
#[derive(Clone, Copy, Debug)]
pub struct Scale {
    /// Scale at alpha 0.
    pub min: f32,
    /// Scale at alpha 1.
    pub max: f32,
}

impl TransformCurve for Scale {
    fn at(&self, a: f32) -> Mat4 {
        Mat4::from_scale(Vec3::splat((1.0 - a) * self.min + a * self.max))
    }
}

/// Java3D `PositionInterpolator`.
pub type PositionInterpolator = Interpolator<Translation>;
/// Java3D `RotationInterpolator`.
pub type RotationInterpolator = Interpolator<Rotation>;
/// Java3D `ScaleInterpolator`.
pub type ScaleInterpolator = Interpolator<Scale>;

impl PositionInterpolator {
    /// Java3D `PositionInterpolator(alpha, target)`: along x from 0 to 1, identity axis.
    pub fn with_defaults(alpha: Alpha, target: NodeId) -> Self {
        Self::with_curve(alpha, target, Transform3D::IDENTITY, Translation { start: 0.0, end: 1.0 })
            .expect("the identity inverts")
    }

    /// Moves `target` along the axis's x from `start` to `end`.
    pub fn new(alpha: Alpha, target: NodeId, axis: Transform3D, start: f32, end: f32) -> Result<Self> {
        finite(&[start, end], "position interpolator")?;
        Self::with_curve(alpha, target, axis, Translation { start, end })
    }
}

impl RotationInterpolator {
    /// Java3D `RotationInterpolator(alpha, target)`: about y from 0 to 2π, identity axis.
    pub fn with_defaults(alpha: Alpha, target: NodeId) -> Self {
        let curve = Rotation { min: 0.0, max: 2.0 * std::f32::consts::PI };
        Self::with_curve(alpha, target, Transform3D::IDENTITY, curve).expect("the identity inverts")
    }

    /// Turns `target` about the axis's y from `min_angle` to `max_angle` (radians); Java3D's defaults are 0 and 2π.
    ///
    /// ```
    /// use scenegraph::*;
    /// use scenegraph::interpolate::{Alpha, RotationInterpolator};
    ///
    /// let mut u = VirtualUniverse::new();
    /// let spin = u.new_transform_group(Transform3D::IDENTITY);
    /// let r = RotationInterpolator::new(Alpha::new(-1, 4000)?, spin, Transform3D::IDENTITY, 0.0, std::f32::consts::TAU)?;
    /// let quarter = r.transform_at(0.25);
    /// assert!((quarter.transform_vector3(glam::Vec3::X) - -glam::Vec3::Z).length() < 1e-6);
    /// # Ok::<(), SceneGraphError>(())
    /// ```
    pub fn new(alpha: Alpha, target: NodeId, axis: Transform3D, min_angle: f32, max_angle: f32) -> Result<Self> {
        finite(&[min_angle, max_angle], "rotation interpolator")?;
        Self::with_curve(alpha, target, axis, Rotation { min: min_angle, max: max_angle })
    }
}

impl ScaleInterpolator {
    /// Java3D `ScaleInterpolator(alpha, target)`: from 0.1 to 1, identity axis.
    pub fn with_defaults(alpha: Alpha, target: NodeId) -> Self {
        Self::with_curve(alpha, target, Transform3D::IDENTITY, Scale { min: 0.1, max: 1.0 })
            .expect("the identity inverts")
    }

    /// Scales `target` from `min` to `max`.
    pub fn new(alpha: Alpha, target: NodeId, axis: Transform3D, min: f32, max: f32) -> Result<Self> {
        finite(&[min, max], "scale interpolator")?;
        Self::with_curve(alpha, target, axis, Scale { min, max })
    }
}

pub(crate) fn finite(v: &[f32], what: &'static str) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) { Ok(()) } else { Err(SceneGraphError::NonFinite { what }) }
}

/// Java3D `ColorInterpolator`: the material's colour named by its [`ColorTarget`] (diffuse unless chosen) from
/// `start` to `end`. The appearance needs `ALLOW_MATERIAL_WRITE` once live; one without a material gets Java3D's
/// default material.
pub struct ColorInterpolator {
    /// The alpha.
    pub alpha: Alpha,
    target: AppearanceId,
    start: Vec3,
    end: Vec3,
    last: Option<f32>,
}

impl ColorInterpolator {
    /// Java3D `ColorInterpolator(alpha, target)`: from black to white.
    pub fn with_defaults(alpha: Alpha, target: AppearanceId) -> Self {
        Self { alpha, target, start: Vec3::ZERO, end: Vec3::ONE, last: None }
    }

    /// Interpolates the colour of `target`'s material named by its colour target.
    pub fn new(alpha: Alpha, target: AppearanceId, start: Vec3, end: Vec3) -> Result<Self> {
        if !(start.is_finite() && end.is_finite()) {
            return Err(SceneGraphError::NonFinite { what: "colour interpolator" });
        }
        Ok(Self { alpha, target, start, end, last: None })
    }

    /// The colour at `alpha`.
    pub fn color_at(&self, a: f32) -> Vec3 {
        self.start * (1.0 - a) + self.end * a
    }
}

impl Behavior for ColorInterpolator {
    fn alpha_mut(&mut self) -> Option<&mut Alpha> {
        Some(&mut self.alpha)
    }

    fn initialize(&mut self, _: &mut BehaviorContext<'_>) -> Option<WakeupCondition> {
        every_frame()
    }

    fn process_stimulus(&mut self, ctx: &mut BehaviorContext<'_>, _: &[WakeupCriterion]) -> Option<WakeupCondition> {
        if let Some(a) = changed(&self.alpha, &mut self.last, ctx.time_ms) {
            let c = self.color_at(a);
            let r = ctx.universe.update_appearance(self.target, |app| {
                let m = app.material.get_or_insert_with(Material::default);
                match m.color_target {
                    ColorTarget::Ambient => m.ambient = c,
                    ColorTarget::Emissive => m.emissive = c,
                    ColorTarget::Diffuse => m.diffuse = c,
                    ColorTarget::Specular => m.specular = c,
                    ColorTarget::AmbientAndDiffuse => {
                        m.ambient = c;
                        m.diffuse = c;
                    }
                }
            });
            ctx.check(r);
        }
        every_frame()
    }
}

/// Java3D `TransparencyInterpolator`: the transparency value from `min` to `max` (the mode stays; an appearance
/// without transparency attributes gets BLENDED ones). Needs `ALLOW_TRANSPARENCY_ATTRIBUTES_WRITE` once live.
pub struct TransparencyInterpolator {
    /// The alpha.
    pub alpha: Alpha,
    target: AppearanceId,
    min: f32,
    max: f32,
    last: Option<f32>,
}

impl TransparencyInterpolator {
    /// Interpolates the transparency of `target`; values must lie in [0, 1].
    pub fn new(alpha: Alpha, target: AppearanceId, min: f32, max: f32) -> Result<Self> {
        if !((0.0..=1.0).contains(&min) && (0.0..=1.0).contains(&max)) {
            return Err(SceneGraphError::InvalidParameter {
                name: "transparency",
                reason: format!("{min} and {max} must lie in [0, 1]"),
            });
        }
        Ok(Self { alpha, target, min, max, last: None })
    }

    /// The transparency at `alpha`.
    pub fn value_at(&self, a: f32) -> f32 {
        (1.0 - a) * self.min + a * self.max
    }
}

impl Behavior for TransparencyInterpolator {
    fn alpha_mut(&mut self) -> Option<&mut Alpha> {
        Some(&mut self.alpha)
    }

    fn initialize(&mut self, _: &mut BehaviorContext<'_>) -> Option<WakeupCondition> {
        every_frame()
    }

    fn process_stimulus(&mut self, ctx: &mut BehaviorContext<'_>, _: &[WakeupCriterion]) -> Option<WakeupCondition> {
        if let Some(a) = changed(&self.alpha, &mut self.last, ctx.time_ms) {
            let v = self.value_at(a);
            let r = ctx.universe.update_appearance(self.target, |app| {
                app.transparency
                    .get_or_insert(TransparencyAttributes { mode: TransparencyMode::Blended, transparency: 0.0 })
                    .transparency = v;
            });
            ctx.check(r);
        }
        every_frame()
    }
}

/// Java3D `SwitchValueInterpolator`: selects one child of a Switch, from `first` to `last` (either order), with
/// Java3D's rounding: `first ± (int)(alpha·(count − 1) + 0.49999999999f)`, where that float literal is 0.5.
pub struct SwitchValueInterpolator {
    /// The alpha.
    pub alpha: Alpha,
    target: NodeId,
    first: usize,
    last_index: usize,
    last: Option<f32>,
}

impl SwitchValueInterpolator {
    /// Java3D `SwitchValueInterpolator(alpha, target)`: over every current child, first to last (a Switch without
    /// children is refused: Java3D would index −1).
    pub fn with_defaults(u: &VirtualUniverse, alpha: Alpha, switch: NodeId) -> Result<Self> {
        let n = u.expect_kind(switch, "Switch", |k| matches!(k, NodeKind::Switch(_)))?.children.len();
        if n == 0 {
            return Err(SceneGraphError::InvalidParameter { name: "switch", reason: "it has no children".into() });
        }
        Self::new(u, alpha, switch, 0, n - 1)
    }

    /// Interpolates the child index of `switch` between `first` and `last`, both within its current children.
    pub fn new(u: &VirtualUniverse, alpha: Alpha, switch: NodeId, first: usize, last: usize) -> Result<Self> {
        let n = u.expect_kind(switch, "Switch", |k| matches!(k, NodeKind::Switch(_)))?.children.len();
        if first >= n || last >= n {
            return Err(SceneGraphError::InvalidParameter {
                name: "switch range",
                reason: format!("{first}..={last} is outside the Switch's {n} children"),
            });
        }
        Ok(Self { alpha, target: switch, first, last_index: last, last: None })
    }

    /// The child index at `alpha`.
    pub fn child_at(&self, a: f32) -> usize {
        let count = self.first.abs_diff(self.last_index) + 1;
        #[allow(clippy::excessive_precision)]
        let step = (a * (count - 1) as f32 + 0.49999999999f32) as usize;
        if self.last_index > self.first { self.first + step } else { self.first - step }
    }
}

impl Behavior for SwitchValueInterpolator {
    fn alpha_mut(&mut self) -> Option<&mut Alpha> {
        Some(&mut self.alpha)
    }

    fn initialize(&mut self, _: &mut BehaviorContext<'_>) -> Option<WakeupCondition> {
        every_frame()
    }

    fn process_stimulus(&mut self, ctx: &mut BehaviorContext<'_>, _: &[WakeupCriterion]) -> Option<WakeupCondition> {
        if let Some(a) = changed(&self.alpha, &mut self.last, ctx.time_ms) {
            let r = ctx.universe.set_which_child(self.target, WhichChild::Index(self.child_at(a)));
            ctx.check(r);
        }
        every_frame()
    }
}

/// Drives a Morph's weights along its geometries: alpha 0 shows the first, 1 the last, in between two neighbours
/// are blended (the thesis morphs one terrain into another this way). Needs `ALLOW_WEIGHTS_WRITE` once live.
pub struct MorphInterpolator {
    /// The alpha.
    pub alpha: Alpha,
    target: NodeId,
    count: usize,
    last: Option<f32>,
}

impl MorphInterpolator {
    /// Interpolates the weights of `morph`.
    pub fn new(u: &VirtualUniverse, alpha: Alpha, morph: NodeId) -> Result<Self> {
        let n = match &u.expect_kind(morph, "Morph", |k| matches!(k, NodeKind::Morph(_)))?.kind {
            NodeKind::Morph(m) => m.geometries.len(),
            _ => unreachable!(),
        };
        Ok(Self { alpha, target: morph, count: n, last: None })
    }

    /// The Morph driven.
    pub fn target(&self) -> NodeId {
        self.target
    }

    /// The weights at `alpha`.
    pub fn weights_at(&self, a: f32) -> Vec<f32> {
        let mut w = vec![0.0; self.count];
        if self.count == 1 {
            w[0] = 1.0;
            return w;
        }
        let s = a.clamp(0.0, 1.0) * (self.count - 1) as f32;
        let k = (s.floor() as usize).min(self.count - 2);
        let f = s - k as f32;
        w[k] = 1.0 - f;
        w[k + 1] = f;
        w
    }
}

/// The Behavior of a Morph weights interpolator: a type with `alpha`, `last`, `target` fields and a
/// `weights_at(alpha)` method writes the weights whenever alpha changes.
macro_rules! morph_weights_behavior {
    ($t:ty) => {
        impl $crate::behavior::Behavior for $t {
            fn alpha_mut(&mut self) -> Option<&mut $crate::interpolate::Alpha> {
                Some(&mut self.alpha)
            }

            fn initialize(
                &mut self,
                _: &mut $crate::behavior::BehaviorContext<'_>,
            ) -> Option<$crate::behavior::WakeupCondition> {
                $crate::interpolate::interpolators::every_frame()
            }

            fn process_stimulus(
                &mut self,
                ctx: &mut $crate::behavior::BehaviorContext<'_>,
                _: &[$crate::behavior::WakeupCriterion],
            ) -> Option<$crate::behavior::WakeupCondition> {
                let a = $crate::interpolate::interpolators::changed(&self.alpha, &mut self.last, ctx.time_ms);
                $crate::interpolate::interpolators::write_weights(ctx, self.target, a.map(|a| self.weights_at(a)))
            }
        }
    };
}
pub(super) use morph_weights_behavior;

morph_weights_behavior!(MorphInterpolator);

/// Writes a Morph's new weights, if any (an error is the behavior's, through `ctx.check`), and waits a frame.
pub(super) fn write_weights(
    ctx: &mut BehaviorContext<'_>,
    morph: NodeId,
    weights: Option<Vec<f32>>,
) -> Option<WakeupCondition> {
    if let Some(w) = weights {
        let r = ctx.universe.set_morph_weights(morph, &w);
        ctx.check(r);
    }
    every_frame()
}
