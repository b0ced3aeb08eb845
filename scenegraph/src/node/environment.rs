//! Background and Fog leaves.

use std::sync::Arc;

use glam::Vec3;

use crate::appearance::Texture2D;
use crate::capability::Capability;
use crate::handles::NodeId;
use crate::math::bounds::Bounds;

/// Java3D `Background`: a colour or an image behind everything, where the view is inside the application bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct Background {
    /// The clear colour.
    pub color: Vec3,
    /// An image drawn over the whole viewport instead of the colour.
    pub image: Option<Arc<Texture2D>>,
    /// Where it applies (none: nowhere, as in Java3D).
    pub application_bounds: Option<Bounds>,
}

impl Background {
    /// A colour background.
    pub fn color(color: Vec3) -> Self {
        Self { color, image: None, application_bounds: None }
    }

    /// Sets the application bounds (builder style).
    pub fn with_application_bounds(mut self, b: impl Into<Bounds>) -> Self {
        self.application_bounds = Some(b.into());
        self
    }

    pub(crate) fn capabilities_to_become(&self, new: &Background) -> Vec<Capability> {
        let mut need = Vec::new();
        if self.color != new.color {
            need.push(Capability::AllowColorWrite);
        }
        if self.image != new.image {
            need.push(Capability::AllowImageWrite);
        }
        if self.application_bounds != new.application_bounds {
            need.push(Capability::AllowApplicationBoundsWrite);
        }
        need
    }
}

/// How fog thickens with distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FogKind {
    /// Java3D `LinearFog`: none before `front`, full after `back` (eye-space distances).
    Linear {
        /// Distance where fog starts.
        front: f32,
        /// Distance where fog is complete.
        back: f32,
    },
    /// Java3D `ExponentialFog`: `f = exp(−density · z)`.
    Exponential {
        /// Density.
        density: f32,
    },
}

/// A fog leaf.
#[derive(Clone, Debug, PartialEq)]
pub struct Fog {
    /// Fog colour.
    pub color: Vec3,
    /// Linear or exponential.
    pub kind: FogKind,
    /// Where it applies (none: nowhere).
    pub influencing_bounds: Option<Bounds>,
    /// Groups it applies to; empty means everything.
    pub scope: Vec<NodeId>,
}

impl Fog {
    /// A linear fog.
    pub fn linear(color: Vec3, front: f32, back: f32) -> Self {
        Self { color, kind: FogKind::Linear { front, back }, influencing_bounds: None, scope: Vec::new() }
    }

    /// An exponential fog.
    pub fn exponential(color: Vec3, density: f32) -> Self {
        Self { color, kind: FogKind::Exponential { density }, influencing_bounds: None, scope: Vec::new() }
    }

    /// Sets the influencing bounds (builder style).
    pub fn with_influencing_bounds(mut self, b: impl Into<Bounds>) -> Self {
        self.influencing_bounds = Some(b.into());
        self
    }

    pub(crate) fn validate(&self) -> crate::Result<()> {
        let ok = match self.kind {
            FogKind::Linear { front, back } => front.is_finite() && back.is_finite() && front <= back,
            FogKind::Exponential { density } => density.is_finite() && density >= 0.0,
        };
        if ok && self.color.is_finite() {
            Ok(())
        } else {
            Err(crate::SceneGraphError::InvalidParameter {
                name: "fog",
                reason: format!("need finite values, front ≤ back and density ≥ 0, got {:?}", self.kind),
            })
        }
    }

    pub(crate) fn capabilities_to_become(&self, new: &Fog) -> Vec<Capability> {
        let mut need = Vec::new();
        if self.color != new.color {
            need.push(Capability::AllowColorWrite);
        }
        match (self.kind, new.kind) {
            (a, b) if a == b => {}
            (FogKind::Linear { .. }, FogKind::Linear { .. }) => need.push(Capability::AllowDistanceWrite),
            (FogKind::Exponential { .. }, FogKind::Exponential { .. }) => need.push(Capability::AllowDensityWrite),
            _ => {
                need.push(Capability::AllowDistanceWrite);
                need.push(Capability::AllowDensityWrite);
            }
        }
        if self.influencing_bounds != new.influencing_bounds {
            need.push(Capability::AllowInfluencingBoundsWrite);
        }
        if self.scope != new.scope {
            need.push(Capability::AllowScopeWrite);
        }
        need
    }
}
