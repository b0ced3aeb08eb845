//! Shape3D: geometry plus appearance.

use crate::handles::{AppearanceId, GeometryId};

/// Java3D `Shape3D`: a list of geometries of one kind, drawn with one appearance.
#[derive(Clone, Debug, PartialEq)]
pub struct Shape3D {
    /// The geometries (all points, all lines or all triangle kinds).
    pub geometries: Vec<GeometryId>,
    /// The appearance; `None` draws white, unlit.
    pub appearance: Option<AppearanceId>,
}
