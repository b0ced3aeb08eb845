//! Ready-made geometry, as Java3D's utility `ColorCube`.

use crate::error::{Result, SceneGraphError};
use crate::geometry::array::{GeometryArray, GeometryBuilder, Primitive};

/// Java3D's `ColorCube`: a cube of half-size `scale` centred on the origin, each face a different colour, as a
/// `QuadArray` with per-vertex colours and outward normals, front faces counter-clockwise.
///
/// A non-finite scale is made finite rather than refused: ±∞ becomes ±`f32::MAX` and NaN becomes 0 (a cube
/// collapsed to the origin). [`try_color_cube`] refuses it instead.
pub fn color_cube(scale: f32) -> GeometryArray {
    let s = if scale.is_nan() { 0.0 } else { scale.clamp(-f32::MAX, f32::MAX) };
    try_color_cube(s).unwrap_or_else(|_| unreachable!("a finite scale builds"))
}

/// [`color_cube`], refusing a NaN or infinite scale with [`SceneGraphError::NonFinite`].
pub fn try_color_cube(scale: f32) -> Result<GeometryArray> {
    if !scale.is_finite() {
        return Err(SceneGraphError::NonFinite { what: "colour cube scale" });
    }
    let s = scale;
    // (normal, colour, four corners counter-clockwise seen from outside)
    type Face = ([f32; 3], [f32; 3], [[f32; 3]; 4]);
    let faces: [Face; 6] = [
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [[-s, -s, s], [s, -s, s], [s, s, s], [-s, s, s]]),
        ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [[-s, s, -s], [s, s, -s], [s, -s, -s], [-s, -s, -s]]),
        ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [[s, -s, -s], [s, s, -s], [s, s, s], [s, -s, s]]),
        ([-1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [[-s, -s, s], [-s, s, s], [-s, s, -s], [-s, -s, -s]]),
        ([0.0, 1.0, 0.0], [1.0, 0.0, 1.0], [[s, s, s], [s, s, -s], [-s, s, -s], [-s, s, s]]),
        ([0.0, -1.0, 0.0], [0.0, 1.0, 1.0], [[-s, -s, s], [-s, -s, -s], [s, -s, -s], [s, -s, s]]),
    ];
    let (mut c, mut n, mut col) = (Vec::new(), Vec::new(), Vec::new());
    for (normal, colour, corners) in faces {
        for p in corners {
            c.extend_from_slice(&p);
            n.extend_from_slice(&normal);
            col.extend_from_slice(&colour);
        }
    }
    GeometryBuilder::new(Primitive::Quads).coordinates(c).normals(n).colors3(col).build()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faces_wind_counter_clockwise_outward() {
        let g = color_cube(1.0);
        assert_eq!(g.triangles().len(), 12);
        for [a, b, c] in g.triangles() {
            let d = g.data();
            let (pa, pb, pc) = (d.coordinate(a as usize), d.coordinate(b as usize), d.coordinate(c as usize));
            let n = (pb - pa).cross(pc - pa);
            assert!(n.dot(d.normal(a as usize).unwrap()) > 0.0);
            assert!(n.dot(pa) > 0.0, "faces outward");
        }
    }
}
