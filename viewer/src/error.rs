//! The viewer's error type.

/// What can go wrong while rendering.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    /// No GPU adapter (hardware or software) is available.
    #[error("no graphics adapter found (install a Vulkan driver, e.g. Debian's mesa-vulkan-drivers): {0}")]
    NoAdapter(String),
    /// The device could not be created.
    #[error("cannot create the graphics device: {0}")]
    Device(String),
    /// A shader or pipeline failed to build, with the backend's message.
    #[error("shader or pipeline error: {0}")]
    Pipeline(String),
    /// Reading the frame back failed.
    #[error("cannot read the frame back: {0}")]
    Readback(String),
    /// A size of zero or beyond the device's limits.
    #[error("invalid frame size {0}×{1}")]
    Size(u32, u32),
    /// The scene graph refused a query.
    #[error(transparent)]
    Scene(#[from] scenegraph::SceneGraphError),
    /// Writing an image failed.
    #[error("cannot write {path}: {reason}")]
    Write {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        reason: String,
    },
}
