//! Morph: a weighted blend of several geometries of one format.

use crate::handles::{AppearanceId, GeometryId};

/// Java3D `Morph`: draws the per-vertex weighted sum of its geometries (same kind, format and vertex count).
/// The weights sum to 1.
#[derive(Clone, Debug, PartialEq)]
pub struct Morph {
    /// The geometries blended.
    pub geometries: Vec<GeometryId>,
    /// One weight per geometry, summing to 1.
    pub weights: Vec<f32>,
    /// The appearance.
    pub appearance: Option<AppearanceId>,
}

pub(crate) fn check_weights(weights: &[f32], count: usize) -> crate::Result<()> {
    use crate::SceneGraphError::InvalidParameter;
    if weights.len() != count {
        return Err(InvalidParameter {
            name: "weights",
            reason: format!("{} weights for {count} geometries", weights.len()),
        });
    }
    if weights.iter().any(|w| !w.is_finite()) {
        return Err(crate::SceneGraphError::NonFinite { what: "morph weights" });
    }
    let sum: f32 = weights.iter().sum();
    if (sum - 1.0).abs() > 1e-4 {
        return Err(InvalidParameter { name: "weights", reason: format!("weights sum to {sum}, not 1") });
    }
    Ok(())
}
