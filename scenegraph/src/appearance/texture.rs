//! [`Texture2D`]: an RGBA image with sampling settings, loaded with the `image` crate.

use std::path::Path;
use std::sync::Arc;

use crate::error::{Result, SceneGraphError};

/// What happens outside texture coordinates 0..1.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum BoundaryMode {
    /// Repeat (Java3D `WRAP`, the default).
    #[default]
    Wrap,
    /// Clamp to the edge (Java3D `CLAMP`).
    Clamp,
}

/// Texture filtering.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Filter {
    /// Nearest texel.
    Nearest,
    /// Bilinear (default).
    #[default]
    Linear,
}

/// Java3D `Texture2D`: one RGBA8 image; shared between appearances through `Arc`.
///
/// ```no_run
/// use scenegraph::Texture2D;
/// let t = Texture2D::from_file("grass.png")?;
/// assert!(t.width() > 0);
/// # Ok::<(), scenegraph::SceneGraphError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Texture2D {
    image: Arc<image::RgbaImage>,
    /// Behaviour outside 0..1 along s.
    pub boundary_s: BoundaryMode,
    /// Behaviour outside 0..1 along t.
    pub boundary_t: BoundaryMode,
    /// Magnification filter.
    pub mag_filter: Filter,
    /// Minification filter.
    pub min_filter: Filter,
    /// Whether mipmaps are generated.
    pub mipmaps: bool,
}

impl Texture2D {
    /// A texture of an image already in memory.
    pub fn from_image(image: image::RgbaImage) -> Result<Self> {
        if image.width() == 0 || image.height() == 0 {
            return Err(SceneGraphError::InvalidParameter { name: "image", reason: "the image is empty".into() });
        }
        Ok(Self {
            image: Arc::new(image),
            boundary_s: BoundaryMode::Wrap,
            boundary_t: BoundaryMode::Wrap,
            mag_filter: Filter::Linear,
            min_filter: Filter::Linear,
            mipmaps: false,
        })
    }

    /// Loads an image file (PNG or JPEG); a file that fails to open or decode is an error naming it.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let img = image::open(path).map_err(|source| SceneGraphError::Image { path: path.to_path_buf(), source })?;
        Self::from_image(img.to_rgba8())
    }

    /// Decodes an encoded image held in memory; `name` is used in the error.
    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Self> {
        let img =
            image::load_from_memory(bytes).map_err(|source| SceneGraphError::Image { path: name.into(), source })?;
        Self::from_image(img.to_rgba8())
    }

    /// The image.
    pub fn image(&self) -> &image::RgbaImage {
        &self.image
    }

    /// Width in texels.
    pub fn width(&self) -> u32 {
        self.image.width()
    }

    /// Height in texels.
    pub fn height(&self) -> u32 {
        self.image.height()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decode_errors_name_the_file() {
        let e = Texture2D::from_bytes(b"not a png", "broken.png").unwrap_err();
        assert!(e.to_string().contains("broken.png"), "{e}");
        let e = Texture2D::from_file("/nonexistent/x.png").unwrap_err();
        assert!(e.to_string().contains("/nonexistent/x.png"), "{e}");
    }

    #[test]
    fn png_round_trip() {
        let img = image::RgbaImage::from_pixel(2, 3, image::Rgba([10, 20, 30, 255]));
        let mut bytes = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png).unwrap();
        let t = Texture2D::from_bytes(&bytes, "mem.png").unwrap();
        assert_eq!((t.width(), t.height()), (2, 3));
        assert_eq!(t.image().get_pixel(1, 2).0, [10, 20, 30, 255]);
    }
}
