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

/// The most generic vertex attributes one geometry carries.
pub const MAX_VERTEX_ATTRS: usize = 8;

/// Java3D's `VERTEX_ATTRIBUTES` with its `vertexAttrSizes`: generic per-vertex float attributes (1 to 4 floats
/// each), numbered from 0, for whatever a renderer or an application reads from them — here, for instance, a point
/// sprite's per-point scale ([`PointSprite::scale_attr`](crate::PointSprite::scale_attr)). As in Java3D they live
/// in separate arrays only: an interleaved geometry cannot have them.
///
/// ```
/// use scenegraph::VertexAttrs;
/// let a = VertexAttrs::new(&[1, 3]).unwrap();
/// assert_eq!((a.count(), a.size(0), a.size(1), a.size(2)), (2, 1, 3, 0));
/// assert!(VertexAttrs::new(&[5]).is_none() && VertexAttrs::new(&[0]).is_none());
/// assert_eq!(VertexAttrs::NONE.count(), 0);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct VertexAttrs([u8; MAX_VERTEX_ATTRS]);

impl VertexAttrs {
    /// No generic attribute.
    pub const NONE: Self = Self([0; MAX_VERTEX_ATTRS]);

    /// Attributes of these sizes (each 1 to 4 floats, at most [`MAX_VERTEX_ATTRS`] of them); `None` otherwise.
    pub fn new(sizes: &[u8]) -> Option<Self> {
        if sizes.len() > MAX_VERTEX_ATTRS || sizes.iter().any(|s| !(1..=4).contains(s)) {
            return None;
        }
        let mut a = [0; MAX_VERTEX_ATTRS];
        a[..sizes.len()].copy_from_slice(sizes);
        Some(Self(a))
    }

    /// How many (Java3D `getVertexAttrCount`).
    pub fn count(&self) -> usize {
        self.0.iter().take_while(|s| **s != 0).count()
    }

    /// Floats per vertex of attribute `k` (0 where there is none).
    pub fn size(&self, k: usize) -> usize {
        self.0.get(k).map_or(0, |s| *s as usize)
    }
}

/// The vertex attributes of a geometry array. Coordinates are always present.
///
/// Java3D's `COORDINATES | NORMALS | COLOR_3 | TEXTURE_COORDINATE_2` is
/// `VertexFormat { normals: true, color: ColorFormat::Rgb, tex_coord_dim: 2, tex_coord_sets: 1, ..COORDINATES }`.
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
    /// Generic vertex attributes (Java3D `VERTEX_ATTRIBUTES`; separate arrays only).
    pub vertex_attrs: VertexAttrs,
}

impl VertexFormat {
    /// Coordinates only.
    pub const COORDINATES: Self = Self {
        normals: false,
        color: ColorFormat::None,
        tex_coord_dim: 0,
        tex_coord_sets: 0,
        vertex_attrs: VertexAttrs::NONE,
    };

    /// Floats per vertex in an interleaved array (which holds no generic vertex attribute).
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
        let f = VertexFormat {
            normals: true,
            color: ColorFormat::Rgba,
            tex_coord_dim: 2,
            tex_coord_sets: 2,
            ..VertexFormat::COORDINATES
        };
        assert_eq!(f.tex_coord_offset(1), 2);
        assert_eq!(f.color_offset(), 4);
        assert_eq!(f.normal_offset(), 8);
        assert_eq!(f.coordinate_offset(), 11);
        assert_eq!(f.stride(), 14);
        assert_eq!(VertexFormat::COORDINATES.stride(), 3);
    }
}
