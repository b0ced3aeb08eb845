//! Lights: ambient, directional, point and spot, each with influencing bounds and a scope.

use glam::Vec3;

use crate::capability::Capability;
use crate::handles::NodeId;
use crate::math::bounds::Bounds;

/// The kind-specific part of a light.
#[derive(Clone, Debug, PartialEq)]
pub enum LightKind {
    /// Java3D `AmbientLight`.
    Ambient,
    /// Java3D `DirectionalLight`: parallel rays along `direction` (default (0, 0, −1)).
    Directional {
        /// Direction the light travels, in the light's local coordinates.
        direction: Vec3,
    },
    /// Java3D `PointLight`.
    Point {
        /// Position in local coordinates.
        position: Vec3,
        /// Constant, linear and quadratic attenuation (default (1, 0, 0)).
        attenuation: Vec3,
    },
    /// Java3D `SpotLight`.
    Spot {
        /// Position in local coordinates.
        position: Vec3,
        /// Constant, linear and quadratic attenuation.
        attenuation: Vec3,
        /// Axis of the cone.
        direction: Vec3,
        /// Half-angle of the cone, 0 to π/2 radians.
        spread_angle: f32,
        /// Focus exponent, 0 to 128.
        concentration: f32,
    },
}

/// A light leaf.
///
/// A light lights the shapes inside its influencing bounds (none: it lights nothing, as in Java3D) and, when its scope
/// is not empty, only those below one of the scope's groups.
#[derive(Clone, Debug, PartialEq)]
pub struct Light {
    /// On or off.
    pub enabled: bool,
    /// Colour.
    pub color: Vec3,
    /// The region it lights, in the light's local coordinates.
    pub influencing_bounds: Option<Bounds>,
    /// Groups whose subgraphs it lights; empty means everything in its bounds.
    pub scope: Vec<NodeId>,
    /// Kind and kind-specific parameters.
    pub kind: LightKind,
}

impl Light {
    fn with_kind(color: Vec3, kind: LightKind) -> Self {
        Self { enabled: true, color, influencing_bounds: None, scope: Vec::new(), kind }
    }

    /// An ambient light.
    pub fn ambient(color: Vec3) -> Self {
        Self::with_kind(color, LightKind::Ambient)
    }

    /// A directional light.
    pub fn directional(color: Vec3, direction: Vec3) -> Self {
        Self::with_kind(color, LightKind::Directional { direction })
    }

    /// A point light with no attenuation.
    pub fn point(color: Vec3, position: Vec3) -> Self {
        Self::with_kind(color, LightKind::Point { position, attenuation: Vec3::X })
    }

    /// A spot light with no attenuation.
    pub fn spot(color: Vec3, position: Vec3, direction: Vec3, spread_angle: f32, concentration: f32) -> Self {
        Self::with_kind(
            color,
            LightKind::Spot { position, attenuation: Vec3::X, direction, spread_angle, concentration },
        )
    }

    /// Sets the influencing bounds (builder style).
    pub fn with_influencing_bounds(mut self, b: impl Into<Bounds>) -> Self {
        self.influencing_bounds = Some(b.into());
        self
    }

    /// The capabilities needed to turn `self` into `new` while live.
    pub(crate) fn capabilities_to_become(&self, new: &Light) -> Vec<Capability> {
        let mut need = Vec::new();
        if self.enabled != new.enabled {
            need.push(Capability::AllowStateWrite);
        }
        if self.color != new.color {
            need.push(Capability::AllowColorWrite);
        }
        if self.influencing_bounds != new.influencing_bounds {
            need.push(Capability::AllowInfluencingBoundsWrite);
        }
        if self.scope != new.scope {
            need.push(Capability::AllowScopeWrite);
        }
        use LightKind::*;
        match (&self.kind, &new.kind) {
            (Ambient, Ambient) => {}
            (Directional { direction: a }, Directional { direction: b }) => {
                if a != b {
                    need.push(Capability::AllowDirectionWrite);
                }
            }
            (Point { position: p0, attenuation: a0 }, Point { position: p1, attenuation: a1 }) => {
                if p0 != p1 {
                    need.push(Capability::AllowPositionWrite);
                }
                if a0 != a1 {
                    need.push(Capability::AllowAttenuationWrite);
                }
            }
            (
                Spot { position: p0, attenuation: a0, direction: d0, spread_angle: s0, concentration: c0 },
                Spot { position: p1, attenuation: a1, direction: d1, spread_angle: s1, concentration: c1 },
            ) => {
                for (changed, c) in [
                    (p0 != p1, Capability::AllowPositionWrite),
                    (a0 != a1, Capability::AllowAttenuationWrite),
                    (d0 != d1, Capability::AllowDirectionWrite),
                    (s0 != s1, Capability::AllowSpreadAngleWrite),
                    (c0 != c1, Capability::AllowConcentrationWrite),
                ] {
                    if changed {
                        need.push(c);
                    }
                }
            }
            _ => need.push(Capability::AllowStateWrite),
        }
        need
    }

    /// Checks values that would corrupt lighting.
    pub(crate) fn validate(&self) -> crate::Result<()> {
        use crate::SceneGraphError::{InvalidParameter, NonFinite};
        let finite = match &self.kind {
            LightKind::Ambient => true,
            LightKind::Directional { direction } => direction.is_finite(),
            LightKind::Point { position, attenuation } => position.is_finite() && attenuation.is_finite(),
            LightKind::Spot { position, attenuation, direction, spread_angle, concentration } => {
                position.is_finite()
                    && attenuation.is_finite()
                    && direction.is_finite()
                    && spread_angle.is_finite()
                    && concentration.is_finite()
            }
        };
        if !finite || !self.color.is_finite() {
            return Err(NonFinite { what: "light" });
        }
        if let LightKind::Spot { spread_angle, concentration, .. } = &self.kind
            && (!(0.0..=std::f32::consts::FRAC_PI_2).contains(spread_angle) || !(0.0..=128.0).contains(concentration))
        {
            return Err(InvalidParameter {
                name: "spot light",
                reason: format!(
                    "spread angle {spread_angle} must be in [0, π/2], concentration {concentration} in [0, 128]"
                ),
            });
        }
        Ok(())
    }
}
