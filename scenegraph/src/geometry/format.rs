//! [`VertexFormat`]: which attributes a vertex carries, and the interleaved layout Java3D uses.

/// The colour attribute of a vertex format (Java3D `COLOR_3` / `COLOR_4`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ColorFormat {
    /// No per-vertex colour.
    #[default]
    None,
    /// RGB.
    Rgb,
    /// RGBA.
    Rgba,
}

impl ColorFormat {
    /// Floats per vertex.
    pub fn components(self) -> usize {
        match self {
            ColorFormat::None => 0,
            ColorFormat::Rgb => 3,
            ColorFormat::Rgba => 4,
        }
    }
}

/// The vertex attributes of a geometry array. Coordinates are always present.
///
/// Java3D's `COORDINATES | NORMALS | COLOR_3 | TEXTURE_COORDINATE_2` is
/// `VertexFormat { normals: true, color: ColorFormat::Rgb, tex_coord_dim: 2, tex_coord_sets: 1 }`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct VertexFormat {
    /// Per-vertex normals (3 floats).
    pub normals: bool,
    /// Per-vertex colour.
    pub color: ColorFormat,
    /// Texture coordinate dimension: 0 (none), 2 or 3.
    pub tex_coord_dim: u8,
    /// Number of texture coordinate sets (0 when `tex_coord_dim` is 0).
    pub tex_coord_sets: u8,
}

impl VertexFormat {
    /// Coordinates only.
    pub const COORDINATES: Self =
        Self { normals: false, color: ColorFormat::None, tex_coord_dim: 0, tex_coord_sets: 0 };

    /// Floats per vertex in an interleaved array.
    pub fn stride(&self) -> usize {
        self.tex_coord_offset_end() + self.color.components() + if self.normals { 3 } else { 0 } + 3
    }

    fn tex_coord_offset_end(&self) -> usize {
        self.tex_coord_dim as usize * self.tex_coord_sets as usize
    }

    /// Offset of texture coordinate set `set` in an interleaved vertex (Java3D order: T, C, N, V).
    pub fn tex_coord_offset(&self, set: usize) -> usize {
        set * self.tex_coord_dim as usize
    }

    /// Offset of the colour in an interleaved vertex.
    pub fn color_offset(&self) -> usize {
        self.tex_coord_offset_end()
    }

    /// Offset of the normal in an interleaved vertex.
    pub fn normal_offset(&self) -> usize {
        self.color_offset() + self.color.components()
    }

    /// Offset of the coordinate in an interleaved vertex.
    pub fn coordinate_offset(&self) -> usize {
        self.normal_offset() + if self.normals { 3 } else { 0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interleaved_layout_is_t_c_n_v() {
        let f = VertexFormat { normals: true, color: ColorFormat::Rgba, tex_coord_dim: 2, tex_coord_sets: 2 };
        assert_eq!(f.tex_coord_offset(1), 2);
        assert_eq!(f.color_offset(), 4);
        assert_eq!(f.normal_offset(), 8);
        assert_eq!(f.coordinate_offset(), 11);
        assert_eq!(f.stride(), 14);
        assert_eq!(VertexFormat::COORDINATES.stride(), 3);
    }
}
