//! Alpha and the interpolators: behaviors that map an [`Alpha`] value to a transform, a colour, a transparency, a
//! Switch child or Morph weights, writing their target only when alpha changes.

pub mod alpha;
pub mod interpolators;
pub mod path;

pub use alpha::{Alpha, AlphaBuilder, AlphaMode};
pub use interpolators::{
    ColorInterpolator, Interpolator, MorphInterpolator, PositionInterpolator, RotationInterpolator, ScaleInterpolator,
    SwitchValueInterpolator, TransformCurve, TransparencyInterpolator,
};
pub use path::{
    MorphWeightsPathInterpolator, PathCurve, PositionPathInterpolator, RotPosPathInterpolator,
    RotPosScalePathInterpolator, RotationBlend, RotationPathInterpolator, TcbKeyFrame, TcbSplinePathInterpolator,
};
