//! The terrain crate's error type.

use std::path::PathBuf;

/// Everything the terrain crate refuses, with what went wrong; no panic on user input.
#[derive(Debug, thiserror::Error)]
pub enum TerrainError {
    /// A map with no cell.
    #[error("the height map is empty ({width}×{height})")]
    Empty {
        /// Width in cells.
        width: usize,
        /// Height in cells.
        height: usize,
    },
    /// A map (or a file's header) with more cells than the limit, or a size that overflows.
    #[error("a {width}×{height} map is larger than the limit of {limit} cells")]
    TooLarge {
        /// Width in cells.
        width: u64,
        /// Height in cells.
        height: u64,
        /// The limit.
        limit: usize,
    },
    /// A NaN or infinite height.
    #[error("non-finite height at column {x}, row {y}")]
    NonFinite {
        /// Column.
        x: usize,
        /// Row.
        y: usize,
    },
    /// A map whose every cell is nodata: nothing to compute on.
    #[error("the {width}×{height} map has no data cell: every cell is nodata")]
    AllNodata {
        /// Width in cells.
        width: usize,
        /// Height in cells.
        height: usize,
    },
    /// Data whose length does not match the dimensions.
    #[error("{len} heights do not fill a {width}×{height} map")]
    SizeMismatch {
        /// Values given.
        len: usize,
        /// Width.
        width: usize,
        /// Height.
        height: usize,
    },
    /// A parameter outside its range.
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Why.
        reason: String,
    },
    /// A file that cannot be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The system error.
        #[source]
        source: std::io::Error,
    },
    /// A file whose contents are not what its extension promises.
    #[error("{path}: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A multi-band image read without choosing a band.
    #[error("{path}: the image has {bands} bands; choose one (--band N, or ReadLimits::band)")]
    MultiBand {
        /// The file.
        path: PathBuf,
        /// How many bands it has.
        bands: u16,
    },
    /// An extension we do not read or write.
    #[error("{path}: unknown file type (use {known})")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
        /// The extensions that would do, for the message (e.g. ".png, .npy or .tif").
        known: &'static str,
    },
}

/// The crate's result type.
pub type Result<T, E = TerrainError> = std::result::Result<T, E>;
