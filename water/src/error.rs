//! The water crate's error type.

use std::path::PathBuf;

/// Everything the water crate refuses, with what went wrong; no panic on user input.
#[derive(Debug, thiserror::Error)]
pub enum WaterError {
    /// A parameter outside its range (NaN, infinite, negative, zero where it must be positive, too large).
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Why it is refused.
        reason: String,
    },
    /// A step longer than one second (longer steps would hide the simulation's own sub-stepping).
    #[error("a step of {dt} s is longer than 1 s")]
    StepTooLong {
        /// The step asked for.
        dt: f32,
    },
    /// A positions array too short for the store's capacity.
    #[error("the positions array holds {len} floats; the store needs {needed}")]
    PositionsTooShort {
        /// Floats given.
        len: usize,
        /// Floats needed (3 × capacity).
        needed: usize,
    },
    /// An error of the terrain crate (a map that cannot be read, a map too small).
    #[error(transparent)]
    Terrain(#[from] terrain::TerrainError),
    /// An error of the scene graph (capabilities, handles).
    #[error(transparent)]
    SceneGraph(#[from] scenegraph::SceneGraphError),
    /// A file that cannot be written or read.
    #[error("{path}: {reason}")]
    File {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
}

/// The crate's result type.
pub type Result<T, E = WaterError> = std::result::Result<T, E>;

/// Refuses a non-finite value or one outside `lo..=hi`.
pub(crate) fn check_range(name: &'static str, v: f32, lo: f32, hi: f32) -> Result<()> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(WaterError::InvalidParameter { name, reason: format!("{v} is not in [{lo}, {hi}]") })
    }
}

/// Refuses a count outside `lo..=hi`.
pub(crate) fn check_count<T: PartialOrd + std::fmt::Display>(name: &'static str, v: T, lo: T, hi: T) -> Result<()> {
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err(WaterError::InvalidParameter { name, reason: format!("{v} is not in {lo}..={hi}") })
    }
}

/// Refuses a value that is not finite and strictly positive (at most `hi`).
pub(crate) fn check_positive(name: &'static str, v: f32, hi: f32) -> Result<()> {
    if v.is_finite() && v > 0.0 && v <= hi {
        Ok(())
    } else {
        Err(WaterError::InvalidParameter { name, reason: format!("{v} is not in (0, {hi}]") })
    }
}
