//! [`VertexData`]: a geometry's vertex attributes, as separate arrays or one interleaved array.
//!
//! The arrays are the ones the user handed over: by-reference geometry keeps them and gives them back to an updater
//! as mutable slices, so an update copies nothing and cannot change the vertex count.

use glam::{Vec3, Vec4};

use super::format::{ColorFormat, VertexFormat};

/// How the attributes are laid out in memory.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Layout {
    Separate {
        coordinates: Vec<f32>,
        normals: Vec<f32>,
        colors: Vec<f32>,
        tex_coords: Vec<Vec<f32>>,
        vertex_attrs: Vec<Vec<f32>>,
    },
    Interleaved(Vec<f32>),
}

/// The separate attribute arrays of a geometry, given back by [`VertexData::into_separate`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SeparateArrays {
    /// 3 floats a vertex.
    pub coordinates: Vec<f32>,
    /// 3 floats a vertex, or empty.
    pub normals: Vec<f32>,
    /// 3 or 4 floats a vertex, or empty.
    pub colors: Vec<f32>,
    /// One array per texture coordinate set.
    pub tex_coords: Vec<Vec<f32>>,
    /// One array per generic vertex attribute.
    pub vertex_attrs: Vec<Vec<f32>>,
}

/// The vertex attributes of a geometry array.
#[derive(Clone, Debug, PartialEq)]
pub struct VertexData {
    pub(crate) format: VertexFormat,
    pub(crate) vertex_count: usize,
    pub(crate) layout: Layout,
}

impl VertexData {
    /// The vertex format.
    pub fn format(&self) -> VertexFormat {
        self.format
    }

    /// The number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.vertex_count
    }

    /// Whether the attributes are interleaved in one array.
    pub fn is_interleaved(&self) -> bool {
        matches!(self.layout, Layout::Interleaved(_))
    }

    /// Vertex `i`'s coordinate.
    pub fn coordinate(&self, i: usize) -> Vec3 {
        match &self.layout {
            Layout::Separate { coordinates, .. } => Vec3::from_slice(&coordinates[3 * i..3 * i + 3]),
            Layout::Interleaved(d) => {
                let o = i * self.format.stride() + self.format.coordinate_offset();
                Vec3::from_slice(&d[o..o + 3])
            }
        }
    }

    /// Vertex `i`'s normal, if the format has normals.
    pub fn normal(&self, i: usize) -> Option<Vec3> {
        if !self.format.normals {
            return None;
        }
        Some(match &self.layout {
            Layout::Separate { normals, .. } => Vec3::from_slice(&normals[3 * i..3 * i + 3]),
            Layout::Interleaved(d) => {
                let o = i * self.format.stride() + self.format.normal_offset();
                Vec3::from_slice(&d[o..o + 3])
            }
        })
    }

    /// Vertex `i`'s colour as RGBA (alpha 1 for an RGB format), if the format has colours.
    pub fn color(&self, i: usize) -> Option<Vec4> {
        let n = self.format.color.components();
        if n == 0 {
            return None;
        }
        let s = match &self.layout {
            Layout::Separate { colors, .. } => &colors[n * i..n * i + n],
            Layout::Interleaved(d) => {
                let o = i * self.format.stride() + self.format.color_offset();
                &d[o..o + n]
            }
        };
        Some(if n == 3 { Vec3::from_slice(s).extend(1.0) } else { Vec4::from_slice(s) })
    }

    /// Vertex `i`'s texture coordinate of set `set` (z = 0 for 2-D coordinates), if there is one.
    pub fn tex_coord(&self, set: usize, i: usize) -> Option<Vec3> {
        let dim = self.format.tex_coord_dim as usize;
        if dim == 0 || set >= self.format.tex_coord_sets as usize {
            return None;
        }
        let s = match &self.layout {
            Layout::Separate { tex_coords, .. } => &tex_coords[set][dim * i..dim * i + dim],
            Layout::Interleaved(d) => {
                let o = i * self.format.stride() + self.format.tex_coord_offset(set);
                &d[o..o + dim]
            }
        };
        Some(Vec3::new(s[0], s[1], if dim == 3 { s[2] } else { 0.0 }))
    }

    /// Vertex `i`'s generic attribute `k` (its 1 to 4 floats), if the format has it.
    pub fn vertex_attr(&self, k: usize, i: usize) -> Option<&[f32]> {
        let n = self.format.vertex_attrs.size(k);
        match &self.layout {
            Layout::Separate { vertex_attrs, .. } if n > 0 => {
                let start = n.checked_mul(i)?;
                vertex_attrs.get(k)?.get(start..start.checked_add(n)?)
            }
            _ => None,
        }
    }

    /// Generic attribute `k`'s whole array (its size in floats a vertex), if the format has it.
    pub fn vertex_attrs(&self, k: usize) -> Option<&[f32]> {
        match &self.layout {
            Layout::Separate { vertex_attrs, .. } => vertex_attrs.get(k).map(Vec::as_slice),
            Layout::Interleaved(_) => None,
        }
    }

    /// Generic attribute `k`'s array, mutable (the by-reference buffer itself).
    pub fn vertex_attrs_mut(&mut self, k: usize) -> Option<&mut [f32]> {
        match &mut self.layout {
            Layout::Separate { vertex_attrs, .. } => vertex_attrs.get_mut(k).map(Vec::as_mut_slice),
            Layout::Interleaved(_) => None,
        }
    }

    /// Replaces vertex `i`'s coordinate (any layout).
    pub fn set_coordinate(&mut self, i: usize, p: Vec3) {
        let (stride, off) = (self.format.stride(), self.format.coordinate_offset());
        let s = match &mut self.layout {
            Layout::Separate { coordinates, .. } => &mut coordinates[3 * i..3 * i + 3],
            Layout::Interleaved(d) => &mut d[i * stride + off..i * stride + off + 3],
        };
        s.copy_from_slice(&p.to_array());
    }

    /// Replaces vertex `i`'s normal; does nothing where the format has none.
    pub fn set_normal(&mut self, i: usize, n: Vec3) {
        if !self.format.normals {
            return;
        }
        let (stride, off) = (self.format.stride(), self.format.normal_offset());
        let s = match &mut self.layout {
            Layout::Separate { normals, .. } => &mut normals[3 * i..3 * i + 3],
            Layout::Interleaved(d) => &mut d[i * stride + off..i * stride + off + 3],
        };
        s.copy_from_slice(&n.to_array());
    }

    /// Replaces vertex `i`'s colour (the alpha is dropped for an RGB format); does nothing where there is none.
    pub fn set_color(&mut self, i: usize, c: Vec4) {
        let n = self.format.color.components();
        if n == 0 {
            return;
        }
        let (stride, off) = (self.format.stride(), self.format.color_offset());
        let s = match &mut self.layout {
            Layout::Separate { colors, .. } => &mut colors[n * i..n * i + n],
            Layout::Interleaved(d) => &mut d[i * stride + off..i * stride + off + n],
        };
        s.copy_from_slice(&c.to_array()[..n]);
    }

    /// The coordinate array (3 floats a vertex) of separate-array data; `None` for interleaved data.
    pub fn coordinates(&self) -> Option<&[f32]> {
        match &self.layout {
            Layout::Separate { coordinates, .. } => Some(coordinates),
            Layout::Interleaved(_) => None,
        }
    }

    /// Mutable coordinates of separate-array data (the by-reference buffer itself).
    pub fn coordinates_mut(&mut self) -> Option<&mut [f32]> {
        match &mut self.layout {
            Layout::Separate { coordinates, .. } => Some(coordinates),
            Layout::Interleaved(_) => None,
        }
    }

    /// The normal array of separate-array data, if the format has normals.
    pub fn normals(&self) -> Option<&[f32]> {
        match &self.layout {
            Layout::Separate { normals, .. } if self.format.normals => Some(normals),
            _ => None,
        }
    }

    /// Mutable normals of separate-array data.
    pub fn normals_mut(&mut self) -> Option<&mut [f32]> {
        let has = self.format.normals;
        match &mut self.layout {
            Layout::Separate { normals, .. } if has => Some(normals),
            _ => None,
        }
    }

    /// The colour array of separate-array data (3 or 4 floats a vertex).
    pub fn colors(&self) -> Option<&[f32]> {
        match &self.layout {
            Layout::Separate { colors, .. } if self.format.color != ColorFormat::None => Some(colors),
            _ => None,
        }
    }

    /// Mutable colours of separate-array data.
    pub fn colors_mut(&mut self) -> Option<&mut [f32]> {
        let has = self.format.color != ColorFormat::None;
        match &mut self.layout {
            Layout::Separate { colors, .. } if has => Some(colors),
            _ => None,
        }
    }

    /// Texture coordinate set `set` of separate-array data.
    pub fn tex_coords(&self, set: usize) -> Option<&[f32]> {
        match &self.layout {
            Layout::Separate { tex_coords, .. } => tex_coords.get(set).map(Vec::as_slice),
            Layout::Interleaved(_) => None,
        }
    }

    /// Mutable texture coordinate set `set` of separate-array data.
    pub fn tex_coords_mut(&mut self, set: usize) -> Option<&mut [f32]> {
        match &mut self.layout {
            Layout::Separate { tex_coords, .. } => tex_coords.get_mut(set).map(Vec::as_mut_slice),
            Layout::Interleaved(_) => None,
        }
    }

    /// The interleaved array (`format().stride()` floats a vertex, Java3D's T/C/N/V order).
    pub fn interleaved(&self) -> Option<&[f32]> {
        match &self.layout {
            Layout::Interleaved(d) => Some(d),
            Layout::Separate { .. } => None,
        }
    }

    /// The mutable interleaved array.
    pub fn interleaved_mut(&mut self) -> Option<&mut [f32]> {
        match &mut self.layout {
            Layout::Interleaved(d) => Some(d),
            Layout::Separate { .. } => None,
        }
    }

    /// Zeroed arrays of `n` vertices of `format`, interleaved or separate.
    pub(crate) fn zeroed(format: VertexFormat, n: usize, interleaved: bool) -> Self {
        let layout = if interleaved {
            Layout::Interleaved(vec![0.0; n * format.stride()])
        } else {
            Layout::Separate {
                coordinates: vec![0.0; 3 * n],
                normals: if format.normals { vec![0.0; 3 * n] } else { Vec::new() },
                colors: vec![0.0; format.color.components() * n],
                tex_coords: vec![vec![0.0; format.tex_coord_dim as usize * n]; format.tex_coord_sets as usize],
                vertex_attrs: (0..format.vertex_attrs.count())
                    .map(|k| vec![0.0; format.vertex_attrs.size(k) * n])
                    .collect(),
            }
        };
        Self { format, vertex_count: n, layout }
    }

    /// The address of the coordinate (or interleaved) buffer: changes when the data is replaced, not when written.
    pub(crate) fn buffer_ptr(&self) -> *const f32 {
        match &self.layout {
            Layout::Separate { coordinates, .. } => coordinates.as_ptr(),
            Layout::Interleaved(d) => d.as_ptr(),
        }
    }

    /// The first vertex in `range` whose coordinate is not finite.
    pub(crate) fn first_non_finite(&self, range: std::ops::Range<usize>) -> Option<usize> {
        match &self.layout {
            // One pass over the floats themselves: a by-reference update of many points checks them at memory speed.
            Layout::Separate { coordinates, .. } => {
                let c = &coordinates[3 * range.start..3 * range.end];
                // The whole range in one vectorized pass; only a failing range is searched, block by block.
                if all_finite(c) {
                    return None;
                }
                let block = c.chunks(768).position(|b| !all_finite(b))?;
                let k = c[768 * block..].iter().position(|x| !x.is_finite())?;
                Some(range.start + (768 * block + k) / 3)
            }
            Layout::Interleaved(_) => range.into_iter().find(|&i| !self.coordinate(i).is_finite()),
        }
    }

    /// Gives the arrays back to the user (separate layout), as they were handed over.
    pub fn into_separate(self) -> Option<SeparateArrays> {
        match self.layout {
            Layout::Separate { coordinates, normals, colors, tex_coords, vertex_attrs } => {
                Some(SeparateArrays { coordinates, normals, colors, tex_coords, vertex_attrs })
            }
            Layout::Interleaved(_) => None,
        }
    }

    /// Gives the interleaved array back to the user.
    pub fn into_interleaved(self) -> Option<Vec<f32>> {
        match self.layout {
            Layout::Interleaved(d) => Some(d),
            Layout::Separate { .. } => None,
        }
    }
}

/// Whether every float is finite, at about the speed of reading them.
pub(crate) fn all_finite(c: &[f32]) -> bool {
    // A sum is finite when every term is (an infinity or a NaN never cancels back to a finite number), so a plain sum
    // (one add a float, thirty-two independent lanes to hide the adds' latency) answers at once in the usual case.
    // Only a sum that is not finite — a bad float, or huge finite ones that overflowed — is checked float by float.
    const LANES: usize = 32;
    let mut lanes = [0.0f32; LANES];
    let mut chunks = c.chunks_exact(LANES);
    for chunk in &mut chunks {
        for (s, x) in lanes.iter_mut().zip(chunk) {
            *s += *x;
        }
    }
    let rest: f32 = chunks.remainder().iter().sum();
    (lanes.iter().sum::<f32>() + rest).is_finite() || c.iter().all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::all_finite;

    #[test]
    fn a_bad_float_anywhere_is_found_and_huge_finite_ones_are_not_bad() {
        for n in [0usize, 1, 31, 32, 33, 100, 1000] {
            let good: Vec<f32> = (0..n).map(|i| i as f32 * 0.5 - 7.0).collect();
            assert!(all_finite(&good), "{n} finite floats");
            for at in 0..n {
                for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
                    let mut v = good.clone();
                    v[at] = bad;
                    assert!(!all_finite(&v), "{bad} at {at} of {n}");
                }
            }
        }
        // Finite floats whose sum overflows, and infinities that would cancel in a careless check.
        assert!(all_finite(&vec![f32::MAX; 100]));
        assert!(all_finite(&[f32::MAX, f32::MAX, -f32::MAX, f32::MIN_POSITIVE]));
        let mut v = vec![f32::MAX; 64];
        v[40] = f32::NEG_INFINITY;
        assert!(!all_finite(&v));
        assert!(!all_finite(&[f32::INFINITY, f32::NEG_INFINITY]));
    }
}
